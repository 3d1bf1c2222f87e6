"""What the recogniser measures of a candidate: colour features (Eq. 9, Eq. 10), shape, and their
comparison with a landmark profile."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..validate import frozen_array

if TYPE_CHECKING:
    from .profile import LandmarkProfile

__all__ = ["ColorFeatures", "ShapeFeatures", "color_features", "shape_features", "compare_features",
           "smooth_histogram", "interior", "median_of_counts", "CHANNEL_RANGE"]

#: Value ranges of OpenCV 8-bit HSV: H in 0..179, S and V in 0..255.
CHANNEL_RANGE = (180.0, 256.0, 256.0)
_LEVELS = tuple(int(r) for r in CHANNEL_RANGE)


@dataclass(frozen=True)
class ColorFeatures:
    """Colour features of a set of pixels in OpenCV 8-bit HSV.

    Attributes
    ----------
    histogram : (3, L) float64
        Eq. 9, one 1-D histogram per channel (H, S, V): ``H(k) = n_k / N``, L
        equal bins over each channel's range (H 0–180, S and V 0–256); each
        row sums to 1.
    moments : (3, 3) float64
        Eq. 10, rows H, S, V; columns mean μ, standard deviation σ and
        skewness ``s = cbrt(mean((p - μ)³))`` (signed), in channel units.
        Hue is circular: its moments are taken on the hue turned so that
        `hue_centre` sits mid-scale (no wrap for a red landmark), and the
        reported mean is turned back to the 0–180 scale.
    n_pixels : int
        N, the number of pixels described.
    """

    histogram: np.ndarray
    moments: np.ndarray
    n_pixels: int

    def __post_init__(self):
        object.__setattr__(self, "histogram", frozen_array(self.histogram))
        object.__setattr__(self, "moments", frozen_array(self.moments))
        if self.histogram.ndim != 2 or self.histogram.shape[0] != 3:
            raise ValueError(f"histogram must be (3, bins), got {self.histogram.shape}")
        if self.moments.shape != (3, 3):
            raise ValueError(f"moments must be (3, 3), got {self.moments.shape}")

    def as_dict(self) -> dict:
        return {"histogram": self.histogram.tolist(), "moments": self.moments.tolist(), "n_pixels": self.n_pixels}


@lru_cache(maxsize=64)
def _level_tables(bins: int, shift: int) -> tuple[np.ndarray, np.ndarray]:
    """(level → bin one-hot (3, 256, bins), value of each level for the moments (3, 256)), read-only.

    Rows H, S, V; hue has 180 levels (its rows past 179 are zero). The same arrays for every
    candidate of every frame: built once, not per candidate and channel.
    """
    onehot = np.zeros((3, 256, bins))
    val = np.zeros((3, 256))
    for c, levels in enumerate(_LEVELS):
        k = np.arange(levels)
        onehot[c, k, (k * bins) // levels] = 1.0
        # Hue turned so that hue_centre sits at 90: a red blob's moments do not straddle the wrap.
        val[c, :levels] = np.mod(k + shift, 180) if c == 0 else k
    onehot.setflags(write=False)
    val.setflags(write=False)
    return onehot, val


def color_features(hsv: np.ndarray, mask: np.ndarray | None = None, bins: int = 16,
                   hue_centre: float = 90.0) -> ColorFeatures:
    """Colour histogram (Eq. 9) and colour moments (Eq. 10) of the masked pixels.

    Parameters
    ----------
    hsv : (H, W, 3) uint8
        OpenCV HSV image (H 0–179).
    mask : (H, W) uint8 or bool, optional
        Pixels to describe (non-zero); all when None.
    bins : int
        L, bins per channel.
    hue_centre : float
        Hue [OpenCV units] around which hue moments are taken (the profile's
        hue centre), so that a hue range crossing 0/180 has a sensible mean.
    """
    if hsv.ndim != 3 or hsv.shape[2] != 3 or hsv.dtype != np.uint8:
        raise ValueError(f"hsv must be H×W×3 uint8, got {hsv.shape} {hsv.dtype}")
    if bins < 2:
        raise ValueError(f"bins must be >= 2, got {bins}")
    if mask is not None:
        mask = np.asarray(mask)
        if mask.shape != hsv.shape[:2]:
            raise ValueError(f"mask must be {hsv.shape[:2]}, got {mask.shape}")
        mask = (mask != 0).astype(np.uint8) if mask.dtype != np.uint8 else mask
    # Exact per-level counts (cv2.calcHist, fast) give both Eq. 9 (by regrouping
    # the levels into L bins) and Eq. 10 (moments of the level distribution).
    counts = np.zeros((3, 256))
    for c, levels in enumerate(_LEVELS):
        counts[c, :levels] = cv2.calcHist([hsv], [c], mask, [levels], [0, levels]).ravel()
    n = counts[0].sum()  # every channel counts the same pixels
    if n == 0:
        raise ValueError("mask selects no pixel")
    shift = int(round(90.0 - hue_centre))
    onehot, val = _level_tables(bins, shift)
    # Sums of integer counts (times integer levels) are exact in float64 in any order: the bins
    # and the means of all channels at once.
    hist = np.matmul(counts[:, np.newaxis, :], onehot)[:, 0, :] / n
    mu = (counts * val).sum(axis=1) / n
    d = val - mu[:, np.newaxis]
    d2 = d**2
    # The cube (a pow per element, slow) only where there are pixels: a level without any adds
    # 0 to the sum below either way.
    present = counts > 0
    d3 = np.zeros_like(d)
    d3[present] = d[present] ** 3
    # The central moments are rounded sums: one dot product per channel over its own levels.
    var = np.array([np.dot(counts[c, :k], d2[c, :k]) for c, k in enumerate(_LEVELS)]) / n
    third = np.array([np.dot(counts[c, :k], d3[c, :k]) for c, k in enumerate(_LEVELS)]) / n
    mom = np.empty((3, 3))
    mom[:, 0] = mu
    mom[0, 0] = np.mod(mu[0] - shift, 180.0)
    mom[:, 1] = np.sqrt(np.maximum(var, 0.0))
    mom[:, 2] = np.cbrt(third)
    return ColorFeatures(hist, mom, int(n))


@dataclass(frozen=True)
class ShapeFeatures:
    """Shape of a candidate's contour.

    Attributes
    ----------
    compactness : float
        area / perimeter² (dimensionless; 1/(4π) ≈ 0.080 for a disc, 1/16 for a
        square, less for elongated or ragged outlines).
    nu20, nu02 : float
        Normalised second-order central moments along x (image columns) and y
        (rows); ``nu02 > nu20`` for an upright object.
    elongation : float
        ``nu02 / nu20`` (≈ aspect² for a rectangle; > 1 upright, < 1 lying).
    extent : float
        Contour area / area of its minimum-area rectangle (1 for a rectangle,
        π/4 for a disc).
    """

    compactness: float
    nu20: float
    nu02: float
    elongation: float
    extent: float

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def shape_features(contour: np.ndarray, moments: dict | None = None) -> ShapeFeatures:
    """Shape figures of one OpenCV contour ((n, 1, 2) int32)."""
    m = cv2.moments(contour) if moments is None else moments
    area = float(m["m00"])
    perim = float(cv2.arcLength(contour, True))
    compactness = area / perim**2 if perim > 0 else 0.0
    nu20, nu02 = float(m["nu20"]), float(m["nu02"])
    elongation = nu02 / nu20 if nu20 > 0 else (math.inf if nu02 > 0 else 1.0)
    (_, _), (rw, rh), _ = cv2.minAreaRect(contour)
    extent = area / (rw * rh) if rw * rh > 0 else 0.0
    return ShapeFeatures(compactness, nu20, nu02, float(elongation), float(min(extent, 1.0)))


# ---------------------------------------------------------------------------
def smooth_histogram(h: np.ndarray) -> np.ndarray:
    """The (3, L) Eq. 9 histograms `h` as :func:`compare_features` compares them: each row blurred
    by one bin (circularly for hue) and normalised to sum 1."""
    # One-bin triangular blur, circular for hue: a hue shift of a few units from
    # lighting must not move all mass across a bin edge and zero the overlap.
    # One padded copy (hue wrapped, saturation and value edge-extended) and one
    # expression for all channels: a per-candidate cost.
    p = np.empty((h.shape[0], h.shape[1] + 2), dtype=h.dtype)
    p[:, 1:-1] = h
    p[0, 0], p[0, -1] = h[0, -1], h[0, 0]
    p[1:, 0], p[1:, -1] = h[1:, 0], h[1:, -1]
    out = 0.25 * p[:, :-2] + 0.5 * p[:, 1:-1] + 0.25 * p[:, 2:]
    return out / out.sum(axis=1, keepdims=True)


def compare_features(feat: ColorFeatures, profile: "LandmarkProfile") -> tuple[float, float, float]:
    """Colour score of a candidate against a profile: ``(score, hist_sim, moment_sim)``, all in 0..1.

    ``hist_sim`` is the channel-weighted Bhattacharyya coefficient
    ``Σ_k sqrt(H(k)·H_ref(k))`` of the (lightly smoothed) Eq. 9 histograms;
    ``moment_sim = exp(-½ · Σ_c w_c · mean_m z_cm² / Σ w)`` with
    ``z = (moment − ref) / tol`` over the Eq. 10 moments (hue difference taken
    circularly); ``score = sqrt(hist_sim · moment_sim)``.
    """
    if feat.histogram.shape != profile.hist_ref.shape:
        raise ValueError(f"features have {feat.histogram.shape[1]} bins, the profile {profile.hist_bins}")
    w, ref = profile.comparison_reference()
    bc = np.sqrt(smooth_histogram(feat.histogram) * ref).sum(axis=1)
    hist_sim = float(np.clip(w @ bc, 0.0, 1.0))
    diff = feat.moments - profile.moment_ref
    diff[0, 0] = (diff[0, 0] + 90.0) % 180.0 - 90.0
    z2 = (diff / profile.moment_tol) ** 2
    moment_sim = float(math.exp(-0.5 * float(w @ z2.mean(axis=1))))
    return math.sqrt(hist_sim * moment_sim), hist_sim, moment_sim


def interior(mask: np.ndarray) -> np.ndarray:
    """`mask` less a 2 px rim when enough is left (else 1 px, else all of it).

    The rim's pixels are mixed with the background by blur and, at a reduced
    pyramid level, the mask is about a pixel wider: describing a candidate's
    surface by its interior keeps the colour features (and so the decisions)
    the same at every level, and for a thin far landmark as for a near one.
    """
    n = cv2.countNonZero(mask)
    for k in (5, 3):
        inner = cv2.erode(mask, np.ones((k, k), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0)
        if cv2.countNonZero(inner) >= 0.25 * n:
            return inner
    return mask


def median_of_counts(counts: np.ndarray) -> float:
    """``np.median`` of the integers 0, 1, ... taken ``counts[v]`` times each (the mean of the two middle
    ones for an even count): the median of small integers (8-bit pixel values) without sorting them."""
    cum = np.cumsum(counts)
    n = int(cum[-1])

    def kth(k: int) -> int:  # the k-th smallest (from 0): the first value whose running count exceeds k
        return int(np.searchsorted(cum, k, side="right"))

    return float(kth(n // 2)) if n % 2 else (kth(n // 2 - 1) + kth(n // 2)) / 2.0
