"""What the recogniser reports: a :class:`Detection` per candidate, with its :class:`Verdict`."""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Sequence

import cv2
import numpy as np

from .features import ColorFeatures, ShapeFeatures
from .profile import LandmarkProfile

__all__ = ["Verdict", "Detection", "Recognition", "shape_verdict", "render_debug"]


class Verdict(Enum):
    """A candidate's decision: the landmark, or the first test it failed (in the order they run)."""

    LANDMARK = "landmark"
    #: Step 4: area below the profile's ``min_area_frac``.
    TOO_SMALL = "too small"
    #: Step 4: area above ``max_area_frac``.
    TOO_LARGE = "too large"
    #: Step 4: area / perimeter² outside the profile's limits.
    COMPACTNESS = "area/perimeter"
    #: Step 5: ``nu02 <= min_elongation · nu20``.
    NOT_UPRIGHT = "not upright"
    #: Step 5: contour area / min-area rectangle below ``min_extent``.
    NOT_RECTANGULAR = "not rectangular"
    #: Ground-plane prior: its foot is at or above the horizon, on no floor (a poster, a shelf).
    FLOATING = "floating"
    #: Ground-plane prior: less tall than the profile's landmark, so lying on the floor (a ball, a mat, the floor).
    TOO_LOW = "too low"
    #: Ground-plane prior: wider than the profile's landmark at the range its foot gives.
    TOO_WIDE = "too wide"
    #: Touches the frame's left or right border and is not clearly upright (or those are rejected).
    SIDE_BORDER = "cut by the side border"
    #: Step 7: colour score below the profile's ``min_score``.
    COLOUR = "colour"
    #: A part of a region split into vertical parts that is not the landmark's.
    SPLIT_PART = "split part"

    @property
    def is_area(self) -> bool:
        """Rejected for its area (no split or re-decision can make it a landmark of the same region)."""
        return self in (Verdict.TOO_SMALL, Verdict.TOO_LARGE)

    @property
    def is_shape(self) -> bool:
        """Rejected by a shape test that splitting a merged region can undo."""
        return self in (Verdict.COMPACTNESS, Verdict.NOT_UPRIGHT, Verdict.NOT_RECTANGULAR, Verdict.SIDE_BORDER)


def shape_verdict(shape: ShapeFeatures, area_frac: float, p: LandmarkProfile) -> tuple[Verdict, str]:
    """Steps 4–5 on one candidate: ``(verdict, reason)``; ``(Verdict.LANDMARK, "")`` when all pass."""
    if area_frac < p.min_area_frac:
        return Verdict.TOO_SMALL, f"area {area_frac:.2e} of the image below min_area_frac {p.min_area_frac:.2e}"
    if area_frac > p.max_area_frac:
        return Verdict.TOO_LARGE, f"area {area_frac:.3f} of the image above max_area_frac {p.max_area_frac:.3f}"
    if not p.min_compactness <= shape.compactness <= p.max_compactness:
        return Verdict.COMPACTNESS, (f"area/perimeter² {shape.compactness:.4f} outside "
                                     f"[{p.min_compactness:.4f}, {p.max_compactness:.4f}]")
    if not shape.nu02 > p.min_elongation * shape.nu20:
        return Verdict.NOT_UPRIGHT, f"not upright: nu02/nu20 = {shape.elongation:.2f} <= {p.min_elongation:.2f}"
    if shape.extent < p.min_extent:
        return Verdict.NOT_RECTANGULAR, f"not rectangular: extent {shape.extent:.2f} < {p.min_extent:.2f}"
    return Verdict.LANDMARK, ""


@dataclass(frozen=True)
class Detection:
    """One candidate region: the landmark or a rejected look-alike.

    Attributes
    ----------
    centroid_px : (float, float)
        (u, v) [px], Eq. 11–12: ``u = m10/m00``, ``v = m01/m00`` of the contour.
    bbox : (int, int, int, int)
        (x, y, w, h) [px], the contour's upright bounding box.
    area_px : float
        Contour area m00 [px²].
    bearing_rad : float
        Bearing of the centroid's ray in the robot frame [rad], counter-clockwise
        from x (from the camera's intrinsics and pose; :func:`default_camera` for
        a bare array). Seen from the camera's origin, not the robot's.
    angular_width_rad : float
        Angle [rad] between the rays through the bbox's left and right edges at
        the centroid's row: the candidate's angular size seen from the camera.
    verdict : Verdict
        The decision: :attr:`Verdict.LANDMARK`, or the first test the
        candidate failed (``is_landmark`` is ``verdict is Verdict.LANDMARK``).
    score : float
        Colour score (0..1) against the profile (:func:`compare_features`);
        NaN when the candidate was rejected before the colour test and not
        described (``RecognizerConfig.describe_rejected`` off, the default).
    features : ColorFeatures or None
        The Eq. 9 histogram and Eq. 10 moments of the candidate's pixels; None
        when not described (as `score`).
    shape : ShapeFeatures
    reason : str
        The verdict in words, with the figure and the limit that decided it
        ("" for a landmark); for people and logs, never matched by code.
    """

    centroid_px: tuple[float, float]
    bbox: tuple[int, int, int, int]
    area_px: float
    bearing_rad: float
    angular_width_rad: float
    verdict: "Verdict"
    score: float
    features: ColorFeatures | None
    shape: ShapeFeatures
    reason: str = ""

    @property
    def is_landmark(self) -> bool:
        """Passed every shape test and the colour comparison."""
        return self.verdict is Verdict.LANDMARK

    @property
    def described(self) -> bool:
        """Whether it has its colour features and score (every landmark has)."""
        return self.features is not None

    def as_dict(self, full: bool = False) -> dict:
        """JSON-ready summary (the CLI's schema); `full` adds geometry, shape and features.

        A candidate not described in colour has ``score`` and ``features`` null (JSON has no NaN).
        """
        d = {
            "centroid": [round(self.centroid_px[0], 2), round(self.centroid_px[1], 2)],
            "bbox": list(self.bbox),
            "area": round(self.area_px, 1),
            "is_landmark": self.is_landmark,
            "verdict": self.verdict.value,
            "score": round(self.score, 4) if self.described else None,
        }
        if full:
            d.update(bearing_rad=self.bearing_rad, angular_width_rad=self.angular_width_rad,
                     reason=self.reason, shape=self.shape.as_dict(),
                     features=self.features.as_dict() if self.described else None)
        return d


@dataclass(frozen=True)
class Recognition:
    """The result of :meth:`LandmarkRecognizer.recognize`: detections and, on request, debug images.

    ``mask`` is the binary image of step 3 (the paper's Fig. 10a, left);
    ``segmented`` the mean-shift result (Fig. 4); ``overlay`` the frame with
    every candidate's contour, centroid and verdict drawn (Fig. 5 / 10a, right).
    The images are None unless debug output was asked for; ``mask`` and
    ``segmented`` are the configured pipeline's (the boxes it re-decided with
    the reference steps are not pasted in).
    """

    detections: tuple[Detection, ...]
    width: int
    height: int
    mask: np.ndarray | None = None
    segmented: np.ndarray | None = None
    overlay: np.ndarray | None = None

    @property
    def landmarks(self) -> tuple[Detection, ...]:
        return tuple(d for d in self.detections if d.is_landmark)

def render_debug(bgr: np.ndarray, dets: Sequence[Detection], contours: Sequence[np.ndarray]) -> np.ndarray:
    """The frame with each candidate's contour (green: landmark, red: rejected), centroid and score."""
    out = np.ascontiguousarray(bgr).copy()
    for d, c in zip(dets, contours):
        colour = (0, 255, 0) if d.is_landmark else (0, 0, 255)
        cv2.drawContours(out, [c], -1, colour, 2)
        u, v = (int(round(t)) for t in d.centroid_px)
        cv2.drawMarker(out, (u, v), colour, cv2.MARKER_CROSS, 12, 2)
        label = f"{'LM' if d.is_landmark else 'no'}" + (f" {d.score:.2f}" if d.described else "")
        cv2.putText(out, label, (d.bbox[0], max(12, d.bbox[1] - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1,
                    cv2.LINE_AA)
    return out


# ---------------------------------------------------------------------------
