"""Thresholds that follow the frame's exposure (an addition to the paper's §3.1 step 2).

The profile's ``v_min`` (35 for the green landmark) keeps shadows and dark
surfaces out of the mask in a well-exposed frame. In a dark frame — dim light
with the camera's auto-exposure at its limit, or a bright window the
auto-exposure darkens the room for — the landmark itself falls below it: on
the realistic set (``naoslam bench --suite vision-real-scenes``) dim frames
showed the landmark at V 23–33 with S above 200, and every landmark had at
least 0.66 of the frame's median V. So the frame's median V (on a 4×4
subsample: an exposure estimate, not a scene statistic) sets the V threshold:

``v_min' = clip(exposure_v_frac · median V, exposure_v_floor, v_min)``

A well-exposed frame (median V ≥ 70 with the defaults) keeps the profile's
``v_min``; only darker ones lower it, never under the floor below which
sensor noise alone gives a hue. The S threshold stays (hue is only defined
with colour), so a dark grey floor stays out; a dark green floor is the floor
colour model's (:mod:`naoslam.vision.ground`). Cost: a median of 19 200
values per VGA frame (counted, not sorted: about 0.05 ms).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .config import RecognizerConfig
from .features import median_of_counts
from .profile import LandmarkProfile

__all__ = ["exposure_v_min", "adapt_to_exposure"]


def exposure_v_min(hsv: np.ndarray, p: LandmarkProfile, cfg: RecognizerConfig) -> int:
    """The V threshold [8-bit] for this frame (see the module): the profile's, or lower in a dark frame."""
    if not cfg.exposure_adapt:
        return p.v_min
    # The median of 8-bit values from their counts: np.median's value without sorting them.
    median_v = median_of_counts(np.bincount(hsv[::4, ::4, 2].ravel(), minlength=256))
    return int(min(p.v_min, max(cfg.exposure_v_floor, round(cfg.exposure_v_frac * median_v))))


def adapt_to_exposure(hsv: np.ndarray, p: LandmarkProfile, cfg: RecognizerConfig) -> LandmarkProfile:
    """`p` with its V threshold for this frame (:func:`exposure_v_min`); `p` itself when unchanged."""
    v_min = exposure_v_min(hsv, p, cfg)
    return p if v_min == p.v_min else replace(p, v_min=v_min)
