"""RecognizerConfig.describe_rejected: candidates rejected before the colour test are described only on request."""
import json
import math

import numpy as np

from naoslam.vision import LandmarkRecognizer, RecognizerConfig, Verdict
from tests.test_vision import background, upright


def _scene():
    img = background(3)
    upright(img, 300, 120, 40, 160)  # the landmark
    upright(img, 100, 300, 60, 14, shade=False)  # lying: not upright
    upright(img, 500, 100, 8, 8, shade=False)  # a speck: too small
    return img


def test_rejected_candidates_are_undescribed_by_default_and_decided_the_same():
    img = _scene()
    fast = LandmarkRecognizer().detect(img)
    full = LandmarkRecognizer(config=RecognizerConfig(describe_rejected=True)).detect(img)
    assert [(d.verdict, d.bbox, d.centroid_px) for d in fast] == [(d.verdict, d.bbox, d.centroid_px) for d in full]
    verdicts = {d.verdict for d in fast}
    assert {Verdict.LANDMARK, Verdict.NOT_UPRIGHT, Verdict.TOO_SMALL} <= verdicts
    for d, e in zip(fast, full):
        assert e.described and 0.0 <= e.score <= 1.0
        if d.is_landmark:
            assert d.described and d.score == e.score and np.array_equal(d.features.histogram, e.features.histogram)
        else:
            # Rejected by a shape test before the colour test: its colour did not decide it.
            assert not d.described and d.features is None and math.isnan(d.score)
            out = d.as_dict(full=True)
            assert out["score"] is None and out["features"] is None
            json.dumps(out, allow_nan=False)  # JSON, no NaN in it
