"""Landmark recognition from the NAO camera (Wen et al. 2017, §3.1).

The paper's pipeline, step by step, for one BGR frame:

1. mean-shift segmentation (``cv2.pyrMeanShiftFiltering``), which flattens
   texture and noise so that one object is one colour;
2. BGR → HSV (``cv2.cvtColor``) and per-channel thresholds (the paper's green:
   H 35–70 on OpenCV's 0–180 hue scale; S and V bounds separate the landmark
   from the background and from shadow);
3. the binary mask is median filtered (removes isolated noise points);
4. external contours (``cv2.findContours``); each is rejected by its area and
   by area / perimeter² (a ragged background region has a long perimeter);
5. moments (``cv2.moments``): the landmark is upright and roughly rectangular,
   so its normalised central moment ``nu02`` exceeds ``nu20``;
6. the centroid ``u = m10/m00, v = m01/m00`` (Eq. 11–12);
7. the colour histogram (Eq. 9) and colour moments (Eq. 10: mean, standard
   deviation, skewness of each channel) of the candidate's pixels are compared
   with the landmark's learned :class:`LandmarkProfile` to confirm it.

Speed. Mean-shift at full VGA is the expensive step (about 90 ms of CPU on
one core here; the paper needed 3 s per recognition on the robot).
:class:`RecognizerConfig` therefore runs steps 1–2 at a reduced pyramid level
(default 1: 320×240 for VGA, the spatial radius scaled accordingly) and only
inside the boxes where the raw image is near the thresholds (mean-shift moves
a colour by about its colour radius, so nothing else can pass them); the
binary mask is mapped back to full resolution and steps 3–7 run there, on the
original pixels, so centroids, areas and colour features are full-resolution
figures. ``RecognizerConfig.reference()`` is the straightforward
full-resolution pipeline; the ``vision`` benchmark compares the two.

The reduced mask's rim is about one reduced pixel off the full-resolution
one, which moves a candidate's figures by a few per cent (more for a thin
one), so a candidate right at a limit could be decided otherwise. Each
candidate's decision is therefore classed (:func:`_robustness`): every
tested quantity (area fraction, area/perimeter², nu02/nu20, extent, the
side-border elongation, the colour score; for a split candidate, its parts'
and the split's own ratios) is compared with its limit with a relative margin
(``RecognizerConfig.recheck_margin``, default 0.25); a decision no quantity
within the margin can change (all clearly pass; or one clearly fails, and no
split part is marginal) stands. A split is also marginal when its own
thresholds may fall otherwise: a longer or shorter opening line, a region
thinned by a pixel or two, or one restricted to the raw pixels' threshold
(which keeps the thin dark seams the reduced level blurs away) changes how
many parts have a landmark's shape. A *marginal* candidate, or a clear reject
that a k×k opening (k = 2·2^level + 1) splits into two landmark-sized regions
(a bridge the wider rim may have made), is re-decided by the reference steps
1–7 run inside its bounding box, padded beyond mean-shift's reach and snapped to
mean-shift's pyramid grid; every region of the two masks' union holding such
a candidate must lie in the box's exact part (else the box grows), and all
the reduced pipeline's candidates in it are replaced by the reference's. So a
marginal decision, and its centroid and figures, are the reference's (up to
OpenCV's mean-shift working in float image coordinates, which can move an
isolated pixel of a box by one colour unit). The margin shrinks with a
candidate's size (:func:`_margin`): a rim offset moves a large region's
figures less. See ``naoslam bench --suite vision`` / ``vision-emulator`` for
the measured agreement and speed.

Two additions to the paper: colour features are taken on a candidate's
interior (its rim is mixed with the background), and a candidate that fails
the shape tests is tried once more split into vertical parts, which frees an
upright landmark merged in the image with a lying green object in front of
its foot or a sphere beside it (``split_merged``). A candidate touching the
left or right border of the frame is a part of something: it is taken for
the landmark only when clearly upright (``side_border_min_elongation``; or
never, with ``reject_side_border``).

Geometry. A detection's bearing is that of the ray through its centroid,
expressed in the robot frame from the image's intrinsics and camera pose
(:class:`naoslam.robot.CameraImage`). A bare BGR array has neither: it is
taken to come from :func:`default_camera`, a NAO camera of 60.9° horizontal
field of view with the principal point at the image centre and the identity
pose (camera frame = robot frame), so a bearing is always a finite number.

Profiles. :class:`LandmarkProfile` holds everything that describes one kind of
landmark (HSV thresholds, shape limits, the colour-feature reference); it is
read from and written to a small TOML file, and :func:`learn_profile` derives
one from sample images (the paper's semi-autonomous learning), so a landmark
of another colour needs no code change. The default profile,
``naoslam/green_landmark.toml``, is the paper's green.
"""
from __future__ import annotations

import logging
import math
import tomllib
from dataclasses import dataclass, fields, replace
from importlib.resources import files
from pathlib import Path
from typing import Iterable, Sequence

import cv2
import numpy as np

from .errors import FormatError
from .robot import CameraImage, Pose3D
from .validate import frozen_array

__all__ = [
    "DEFAULT_HFOV_RAD",
    "ColorFeatures",
    "ShapeFeatures",
    "Detection",
    "LandmarkProfile",
    "RecognizerConfig",
    "Recognition",
    "LandmarkRecognizer",
    "default_camera",
    "default_profile",
    "learn_profile",
    "color_features",
    "shape_features",
    "compare_features",
    "threshold_hsv",
    "segment",
    "render_debug",
]

log = logging.getLogger(__name__)

#: Horizontal field of view of the NAO V5 cameras [rad] (Aldebaran: 60.9°).
DEFAULT_HFOV_RAD = math.radians(60.9)

_CHANNELS = ("h", "s", "v")
_MOMENTS = ("mean", "std", "skew")
_CHANNEL_RANGE = (180.0, 256.0, 256.0)  # OpenCV 8-bit HSV: H in 0..179, S and V in 0..255


# ---------------------------------------------------------------------------
# Input checking
# ---------------------------------------------------------------------------
def default_camera(bgr: np.ndarray, stamp_s: float = 0.0) -> CameraImage:
    """Wrap a bare BGR array as a frame of the documented default NAO camera.

    Pinhole intrinsics for a 60.9° horizontal field of view,
    ``fx = fy = (W/2) / tan(HFOV/2)``, principal point ``(W/2, H/2)``, and the
    identity camera pose (so bearings are relative to the optical axis).
    """
    img = _check_bgr(bgr, "image")
    h, w = img.shape[:2]
    f = (w / 2.0) / math.tan(DEFAULT_HFOV_RAD / 2.0)
    return CameraImage(img, stamp_s, "top", f, f, w / 2.0, h / 2.0, Pose3D())


def _check_bgr(image, name: str = "image") -> np.ndarray:
    if image is None:
        raise ValueError(f"{name} is None: expected an H×W×3 uint8 BGR array or a CameraImage")
    if not isinstance(image, np.ndarray):
        raise ValueError(f"{name} must be a numpy BGR array or a CameraImage, got {type(image).__name__}")
    if image.size == 0:
        raise ValueError(f"{name} is empty (shape {image.shape})")
    if image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 1):
        raise ValueError(f"{name} is grayscale (shape {image.shape}): colour recognition needs H×W×3 BGR")
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"{name} must be H×W×3 BGR, got shape {image.shape}")
    if image.dtype != np.uint8:
        raise ValueError(f"{name} must be uint8 (8-bit BGR), got dtype {image.dtype}")
    return image


def _as_camera_image(image) -> CameraImage:
    if isinstance(image, CameraImage):
        return image
    return default_camera(image)


# ---------------------------------------------------------------------------
# Features (Eq. 9, Eq. 10) and shape
# ---------------------------------------------------------------------------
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
    hist = np.empty((3, bins))
    mom = np.empty((3, 3))
    n = 0
    shift = int(round(90.0 - hue_centre))
    for c in range(3):
        levels = int(_CHANNEL_RANGE[c])
        counts = cv2.calcHist([hsv], [c], mask, [levels], [0, levels]).ravel().astype(np.float64)
        n = counts.sum()
        if n == 0:
            raise ValueError("mask selects no pixel")
        k = np.arange(levels)
        hist[c] = np.bincount((k * bins) // levels, weights=counts, minlength=bins)[:bins] / n
        # Hue turned so that hue_centre sits at 90: a red blob's moments do not straddle the wrap.
        val = np.mod(k + shift, 180).astype(np.float64) if c == 0 else k.astype(np.float64)
        mu = counts @ val / n
        d = val - mu
        sigma = math.sqrt(max(counts @ d**2 / n, 0.0))
        skew = float(np.cbrt(counts @ d**3 / n))
        mom[c] = (np.mod(mu - shift, 180.0) if c == 0 else mu, sigma, skew)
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
# Profile
# ---------------------------------------------------------------------------
class _FieldError(ValueError):
    """A bad profile field: `key`, `value`, `problem` (re-raised as FormatError when from a file)."""

    def __init__(self, key, value, problem):
        self.key, self.value, self.problem = key, _compact(value), problem
        super().__init__(f"{key} = {self.value!r}: {problem}")


def _compact(value):
    """Arrays as (one-line) nested lists, so that an error message stays one line."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def _num(key, value, lo=-math.inf, hi=math.inf, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise _FieldError(key, value, "must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise _FieldError(key, value, "must be finite")
    if integer and v != round(v):
        raise _FieldError(key, value, "must be an integer")
    if not lo <= v <= hi:
        raise _FieldError(key, value, f"must be in [{lo}, {hi}]")
    return int(round(v)) if integer else v


def _arr(key, value, shape, lo=-math.inf, hi=math.inf):
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise _FieldError(key, value, "must be an array of numbers") from None
    if a.shape != shape:
        raise _FieldError(key, value, f"must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise _FieldError(key, value, "must be finite")
    if np.any(a < lo) or np.any(a > hi):
        raise _FieldError(key, value, f"values must be in [{lo}, {hi}]")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LandmarkProfile:
    """Everything that describes one kind of landmark to the recogniser.

    Thresholds are in OpenCV 8-bit HSV (H 0–179, S and V 0–255) and inclusive.
    ``h_min > h_max`` means a hue range through 0 (red: e.g. 170–10).

    Attributes
    ----------
    name : str
    h_min, h_max, s_min, s_max, v_min, v_max : int
        Step 2's per-channel thresholds.
    min_area_frac, max_area_frac : float
        Step 4's area limits, as fractions of the image area (so a profile is
        resolution independent). The default minimum, 1e-3 (307 px at VGA),
        is a 0.1 × 0.9 m landmark about 9 m away; smaller regions in the
        emulator's labelled set were fragments (the sliver of a landmark
        showing beside an occluder: a second, false detection of it).
    min_compactness, max_compactness : float
        Step 4's area / perimeter² limits.
    min_elongation : float
        Step 5: ``nu02 > min_elongation · nu20`` (≥ 1; 1 is the paper's bare
        ``nu02 > nu20``).
    min_extent : float
        Step 5's "roughly rectangular": contour area / min-area-rectangle area.
    hist_bins : int
        L of Eq. 9.
    hist_ref : (3, hist_bins) float
        Reference histogram (H, S, V rows, each summing to 1).
    moment_ref, moment_tol : (3, 3) float
        Reference colour moments (Eq. 10, rows H, S, V; columns mean, std,
        skew) and the tolerance (one "sigma") of each.
    channel_weights : (3,) float
        Weights of H, S, V in the comparison (hue is the most lighting invariant).
    min_score : float
        The colour score (0..1) a candidate must reach to be the landmark.
    """

    name: str = "green-landmark"
    h_min: int = 35
    h_max: int = 70
    s_min: int = 70
    s_max: int = 255
    v_min: int = 35
    v_max: int = 255
    min_area_frac: float = 1e-3
    max_area_frac: float = 0.8
    min_compactness: float = 0.008
    max_compactness: float = 0.075
    min_elongation: float = 1.5
    min_extent: float = 0.6
    hist_bins: int = 16
    hist_ref: np.ndarray = None
    moment_ref: np.ndarray = None
    moment_tol: np.ndarray = None
    channel_weights: np.ndarray = None
    min_score: float = 0.5

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise _FieldError("name", self.name, "must be a non-empty string")
        for k in ("h_min", "h_max"):
            object.__setattr__(self, k, _num(k, getattr(self, k), 0, 179, integer=True))
        for k in ("s_min", "s_max", "v_min", "v_max"):
            object.__setattr__(self, k, _num(k, getattr(self, k), 0, 255, integer=True))
        if self.s_min > self.s_max:
            raise _FieldError("s_min", self.s_min, f"must not exceed s_max = {self.s_max}")
        if self.v_min > self.v_max:
            raise _FieldError("v_min", self.v_min, f"must not exceed v_max = {self.v_max}")
        for k in ("min_area_frac", "max_area_frac"):
            object.__setattr__(self, k, _num(k, getattr(self, k), 0.0, 1.0))
        if self.min_area_frac >= self.max_area_frac:
            raise _FieldError("min_area_frac", self.min_area_frac, f"must be below max_area_frac = {self.max_area_frac}")
        for k in ("min_compactness", "max_compactness"):
            object.__setattr__(self, k, _num(k, getattr(self, k), 0.0, 1.0 / (4.0 * math.pi) + 1e-9))
        if self.min_compactness >= self.max_compactness:
            raise _FieldError("min_compactness", self.min_compactness,
                              f"must be below max_compactness = {self.max_compactness}")
        object.__setattr__(self, "min_elongation", _num("min_elongation", self.min_elongation, 1.0, 1e6))
        object.__setattr__(self, "min_extent", _num("min_extent", self.min_extent, 0.0, 1.0))
        bins = _num("hist_bins", self.hist_bins, 2, 256, integer=True)
        object.__setattr__(self, "hist_bins", bins)
        if self.hist_ref is None:
            object.__setattr__(self, "hist_ref", frozen_array(self._range_histogram()))
        hist = _arr("hist_ref", self.hist_ref, (3, bins), 0.0, 1.0)
        sums = hist.sum(axis=1)
        if np.any(np.abs(sums - 1.0) > 1e-3):
            raise _FieldError("hist_ref", self.hist_ref, f"each row must sum to 1, got {np.round(sums, 4).tolist()}")
        object.__setattr__(self, "hist_ref", hist)
        if self.moment_ref is None:
            object.__setattr__(self, "moment_ref", frozen_array(self._range_moments()))
        object.__setattr__(self, "moment_ref", _arr("moment_ref", self.moment_ref, (3, 3), -256.0, 256.0))
        if self.moment_tol is None:
            object.__setattr__(self, "moment_tol", frozen_array([[10.0, 8.0, 10.0], [50.0, 25.0, 30.0], [70.0, 30.0, 40.0]]))
        tol = _arr("moment_tol", self.moment_tol, (3, 3), 0.0, 256.0)
        if np.any(tol <= 0):
            raise _FieldError("moment_tol", self.moment_tol, "tolerances must be positive")
        object.__setattr__(self, "moment_tol", tol)
        if self.channel_weights is None:
            object.__setattr__(self, "channel_weights", frozen_array([0.6, 0.25, 0.15]))
        w = _arr("channel_weights", self.channel_weights, (3,), 0.0, 1e6)
        if w.sum() <= 0:
            raise _FieldError("channel_weights", self.channel_weights, "must not all be zero")
        object.__setattr__(self, "channel_weights", w)
        object.__setattr__(self, "min_score", _num("min_score", self.min_score, 0.0, 1.0))

    # -- derived --------------------------------------------------------------
    @property
    def hue_centre(self) -> float:
        """Centre of the hue range [OpenCV units], through 0 when the range wraps."""
        width = (self.h_max - self.h_min) % 180
        return float((self.h_min + width / 2.0) % 180)

    def _range_histogram(self) -> np.ndarray:
        # Without learned samples: uniform over each threshold range (a neutral reference).
        bins = int(self.hist_bins)
        hist = np.zeros((3, bins))
        for c, (lo, hi) in enumerate(((self.h_min, self.h_max), (self.s_min, self.s_max), (self.v_min, self.v_max))):
            vals = np.arange(int(_CHANNEL_RANGE[c]))
            inside = (vals >= lo) & (vals <= hi) if lo <= hi else (vals >= lo) | (vals <= hi)
            counts = np.bincount((vals[inside] * bins) // int(_CHANNEL_RANGE[c]), minlength=bins)
            hist[c] = counts / counts.sum()
        return hist

    def _range_moments(self) -> np.ndarray:
        return np.array([[self.hue_centre, 6.0, 0.0],
                         [(self.s_min + self.s_max) / 2.0, 25.0, 0.0],
                         [(self.v_min + self.v_max) / 2.0, 30.0, 0.0]])

    # -- TOML -------------------------------------------------------------------
    @classmethod
    def load(cls, path) -> "LandmarkProfile":
        """Read a profile TOML file; a malformed one raises :class:`FormatError` naming the key."""
        path = Path(path)
        try:
            with open(path, "rb") as fh:
                data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as e:
            raise FormatError(path, None, None, f"not valid TOML: {e}") from None
        except OSError as e:
            raise FormatError(path, None, None, f"cannot read: {e.strerror or e}") from None
        return cls.from_dict(data, path)

    @classmethod
    def from_dict(cls, data: dict, path=None) -> "LandmarkProfile":
        """Build from a mapping laid out as the TOML file (``[thresholds]``, ``[shape]``, ``[color]``)."""
        layout = _toml_layout()
        flat = {}
        if not isinstance(data, dict):
            raise FormatError(path, None, data, "a profile must be a table")
        for key, value in data.items():
            if key in layout[""]:
                flat[key] = value
            elif key in layout:
                if not isinstance(value, dict):
                    raise FormatError(path, key, value, "must be a table")
                for sub, v in value.items():
                    if sub not in layout[key]:
                        raise FormatError(path, f"{key}.{sub}", v, f"unknown key (known: {', '.join(layout[key])})")
                    flat[sub] = v
            else:
                raise FormatError(path, key, value, "unknown key")
        if data.get("format") not in (None, 1):
            raise FormatError(path, "format", data.get("format"), "unsupported profile format (expected 1)")
        flat.pop("format", None)
        section = {k: s for s, ks in layout.items() for k in ks}
        try:
            return cls(**flat)
        except _FieldError as e:
            where = f"{section[e.key]}.{e.key}" if section.get(e.key) else e.key
            raise FormatError(path, where, e.value, e.problem) from None

    def save(self, path) -> None:
        """Write the profile as TOML (read back by :meth:`load`)."""
        Path(path).write_text(self.to_toml(), encoding="utf-8")

    def to_toml(self) -> str:
        def fmt(v):
            if isinstance(v, str):
                return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
            if isinstance(v, np.ndarray):
                v = v.tolist()
            if isinstance(v, list):
                return "[" + ", ".join(fmt(x) for x in v) + "]"
            if isinstance(v, (int, np.integer)):
                return str(int(v))
            return repr(float(v))

        out = ["# naoslam landmark profile (see naoslam.vision.LandmarkProfile); HSV in OpenCV 8-bit units",
               "format = 1", f"name = {fmt(self.name)}"]
        for sect, keys in _toml_layout().items():
            if not sect:
                continue
            out.append(f"\n[{sect}]")
            out.extend(f"{k} = {fmt(getattr(self, k))}" for k in keys)
        return "\n".join(out) + "\n"

    def __eq__(self, other):
        if not isinstance(other, LandmarkProfile):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None


def _toml_layout() -> dict[str, tuple[str, ...]]:
    return {
        "": ("format", "name"),
        "thresholds": ("h_min", "h_max", "s_min", "s_max", "v_min", "v_max"),
        "shape": ("min_area_frac", "max_area_frac", "min_compactness", "max_compactness",
                  "min_elongation", "min_extent"),
        "color": ("hist_bins", "hist_ref", "moment_ref", "moment_tol", "channel_weights", "min_score"),
    }


def default_profile() -> LandmarkProfile:
    """The shipped profile of the paper's green landmark (``naoslam/green_landmark.toml``).

    Thresholds H 35–70 (the paper's), S ≥ 70 and V ≥ 35 (against grey
    surfaces and shadow). Its colour reference is neutral, not learned from one
    camera: histograms uniform over the threshold ranges and moments at their
    centres with wide tolerances, so it accepts any green in the band. Learn a
    profile from your robot's images (:func:`learn_profile`) for a sharper one.
    """
    res = files("naoslam").joinpath("green_landmark.toml")
    with res.open("rb") as fh:
        data = tomllib.load(fh)
    return LandmarkProfile.from_dict(data, "naoslam/green_landmark.toml")


# ---------------------------------------------------------------------------
# Comparison with the profile
# ---------------------------------------------------------------------------
def _smooth_hist(h: np.ndarray) -> np.ndarray:
    # One-bin triangular blur, circular for hue: a hue shift of a few units from
    # lighting must not move all mass across a bin edge and zero the overlap.
    out = np.empty_like(h)
    out[0] = 0.25 * np.roll(h[0], 1) + 0.5 * h[0] + 0.25 * np.roll(h[0], -1)
    for c in (1, 2):
        p = np.pad(h[c], 1, mode="edge")
        out[c] = 0.25 * p[:-2] + 0.5 * p[1:-1] + 0.25 * p[2:]
    return out / out.sum(axis=1, keepdims=True)


def compare_features(feat: ColorFeatures, profile: LandmarkProfile) -> tuple[float, float, float]:
    """Colour score of a candidate against a profile: ``(score, hist_sim, moment_sim)``, all in 0..1.

    ``hist_sim`` is the channel-weighted Bhattacharyya coefficient
    ``Σ_k sqrt(H(k)·H_ref(k))`` of the (lightly smoothed) Eq. 9 histograms;
    ``moment_sim = exp(-½ · Σ_c w_c · mean_m z_cm² / Σ w)`` with
    ``z = (moment − ref) / tol`` over the Eq. 10 moments (hue difference taken
    circularly); ``score = sqrt(hist_sim · moment_sim)``.
    """
    if feat.histogram.shape != profile.hist_ref.shape:
        raise ValueError(f"features have {feat.histogram.shape[1]} bins, the profile {profile.hist_bins}")
    w = profile.channel_weights / profile.channel_weights.sum()
    bc = np.sqrt(_smooth_hist(feat.histogram) * _smooth_hist(profile.hist_ref)).sum(axis=1)
    hist_sim = float(np.clip(w @ bc, 0.0, 1.0))
    diff = feat.moments - profile.moment_ref
    diff[0, 0] = (diff[0, 0] + 90.0) % 180.0 - 90.0
    z2 = (diff / profile.moment_tol) ** 2
    moment_sim = float(math.exp(-0.5 * float(w @ z2.mean(axis=1))))
    return math.sqrt(hist_sim * moment_sim), hist_sim, moment_sim


# ---------------------------------------------------------------------------
# Segmentation (steps 1–3)
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class RecognizerConfig:
    """How the pipeline runs (as opposed to what it looks for, the profile).

    Attributes
    ----------
    pyramid_level : int
        Mean-shift and thresholding run on the image reduced by ``2**level``
        (``cv2.pyrDown``); 0 is full resolution. Lowered automatically for
        images too small for it (the reduced image keeps at least 32 px a side).
    spatial_radius_px : float
        Mean-shift spatial window radius at full resolution [px] (scaled by the level).
    color_radius : float
        Mean-shift colour window radius [8-bit colour units].
    meanshift_max_level : int
        ``maxLevel`` of ``cv2.pyrMeanShiftFiltering`` (its own internal pyramid).
    median_ksize : int
        Median filter aperture on the full-resolution mask [px], odd.
    min_candidate_area_px : float
        Contours smaller than this [px at full resolution] are noise, not
        candidates: they are dropped without being reported.
    roi : bool
        Mean-shift only the boxes where the raw image is near the thresholds
        (see :func:`_candidate_boxes`); False segments the whole frame.
    roi_hue_margin, roi_sv_margin : int
        How much wider than the profile's the ROI proxy's thresholds are
        (hue units; S and V units).
    reject_side_border : bool
        A candidate touching the left or right border of the frame is not
        taken for the landmark (its shape and bearing are those of a part).
        Off by default: in the paper's §4.2 scene the landmark is cut by the
        frame's side at the start, and must be seen.
    side_border_min_elongation : float
        When `reject_side_border` is off, a candidate touching the left or
        right border must have ``nu02/nu20`` of at least this (rather than the
        profile's `min_elongation`). Half a green ball at the frame's edge is
        taller than wide (``nu02/nu20`` 1.7–1.9) and was the commonest false
        alarm on the emulator's labelled set (``bench/bench_vision_emulator.py``);
        a landmark, cut or not, is a strip, far more elongated (the least
        elongated landmark found there, 0.34 m away, had 3.7).
    split_merged : bool
        Try to split a candidate that fails the shape tests into vertical
        parts (an upright landmark merged in the image with a lying green
        object or a neighbour), see :func:`_split_vertical`.
    recheck : bool
        Re-decide the reduced pipeline's *marginal* candidates with the
        reference steps (full-resolution mean-shift, thresholds, median,
        contours, tests) inside their padded boxes, so that they are decided
        as :meth:`reference` decides them (see the module's speed section and
        :func:`_robustness`). No effect when the pipeline already is the
        reference (level 0 without ROI).
    recheck_margin : float
        The largest relative margin [1] that makes a tested quantity
        marginal: within ``limit · (1 ± margin)`` of its limit (area fraction,
        area/perimeter², nu02/nu20 and its side-border limit, extent, colour
        score; a split part's height and width ratios and elongation). The
        reduced mask's rim is about one reduced pixel off the full-resolution
        one: on the two labelled sets the 99th percentile of the relative
        difference between the two pipelines' figures of one candidate was
        0.27 (area), 0.24 (area/perimeter²), 0.39 (nu02/nu20), 0.11 (extent),
        0.04 (score), the largest values on thin candidates.
    recheck_rim_px : float
        The rim offset [reduced px] a candidate's margin is scaled with: its
        margin is ``min(recheck_margin, δ · perimeter / area)`` with
        ``δ = recheck_rim_px · 2**level`` (:func:`_margin`), so that a large
        candidate, whose figures a rim offset hardly moves, is re-decided only
        when really near a limit. 2.5 (5 px at level 1) covers the largest
        difference measured on the labelled sets (4.3 px, nu02/nu20). With the
        defaults, 53 boxes were re-decided over the 500 synthetic frames (on
        average 1.9 % of a frame's area) and 38 over the emulator's 500 (1.1 %).
    """

    pyramid_level: int = 1
    spatial_radius_px: float = 8.0
    color_radius: float = 20.0
    meanshift_max_level: int = 1
    median_ksize: int = 5
    min_candidate_area_px: float = 25.0
    roi: bool = True
    roi_hue_margin: int = 10
    roi_sv_margin: int = 30
    split_merged: bool = True
    reject_side_border: bool = False
    side_border_min_elongation: float = 3.0
    recheck: bool = True
    recheck_margin: float = 0.25
    recheck_rim_px: float = 2.5

    def __post_init__(self):
        object.__setattr__(self, "pyramid_level", _num("pyramid_level", self.pyramid_level, 0, 4, integer=True))
        object.__setattr__(self, "spatial_radius_px", _num("spatial_radius_px", self.spatial_radius_px, 1.0, 100.0))
        object.__setattr__(self, "color_radius", _num("color_radius", self.color_radius, 1.0, 255.0))
        object.__setattr__(self, "meanshift_max_level",
                           _num("meanshift_max_level", self.meanshift_max_level, 0, 4, integer=True))
        k = _num("median_ksize", self.median_ksize, 1, 31, integer=True)
        if k % 2 == 0:
            raise ValueError(f"median_ksize must be odd, got {k}")
        object.__setattr__(self, "median_ksize", k)
        object.__setattr__(self, "min_candidate_area_px",
                           _num("min_candidate_area_px", self.min_candidate_area_px, 0.0, 1e9))
        object.__setattr__(self, "side_border_min_elongation",
                           _num("side_border_min_elongation", self.side_border_min_elongation, 1.0, 1e6))
        object.__setattr__(self, "recheck_margin", _num("recheck_margin", self.recheck_margin, 0.0, 1.0))
        object.__setattr__(self, "recheck_rim_px", _num("recheck_rim_px", self.recheck_rim_px, 0.0, 100.0))
        for k in ("roi", "split_merged", "reject_side_border", "recheck"):
            if not isinstance(getattr(self, k), bool):
                raise ValueError(f"{k} must be a bool, got {getattr(self, k)!r}")
        object.__setattr__(self, "roi_hue_margin", _num("roi_hue_margin", self.roi_hue_margin, 0, 90, integer=True))
        object.__setattr__(self, "roi_sv_margin", _num("roi_sv_margin", self.roi_sv_margin, 0, 255, integer=True))

    @classmethod
    def reference(cls) -> "RecognizerConfig":
        """The straightforward full-resolution pipeline (the benchmark's baseline)."""
        return cls(pyramid_level=0, roi=False)


def threshold_hsv(hsv: np.ndarray, profile: LandmarkProfile) -> np.ndarray:
    """Step 2's binary image: 255 where all three channels are inside the profile's bounds."""
    lo_sv = (profile.s_min, profile.v_min)
    hi_sv = (profile.s_max, profile.v_max)
    if profile.h_min <= profile.h_max:
        return cv2.inRange(hsv, (profile.h_min, *lo_sv), (profile.h_max, *hi_sv))
    # Hue range through 0 (red): the union of [h_min, 179] and [0, h_max].
    return cv2.bitwise_or(cv2.inRange(hsv, (profile.h_min, *lo_sv), (179, *hi_sv)),
                          cv2.inRange(hsv, (0, *lo_sv), (profile.h_max, *hi_sv)))


def _effective_level(shape, level: int) -> int:
    lvl = level
    while lvl > 0 and min(shape[:2]) / 2**lvl < 32:
        lvl -= 1
    return lvl


def _widened(profile: LandmarkProfile, hue_margin: int, sv_margin: int) -> LandmarkProfile:
    """`profile` with its thresholds widened (for the ROI proxy on raw pixels)."""
    if (profile.h_max - profile.h_min) % 180 + 2 * hue_margin >= 179:
        h_min, h_max = 0, 179
    else:
        h_min, h_max = (profile.h_min - hue_margin) % 180, (profile.h_max + hue_margin) % 180
    return replace(profile, h_min=h_min, h_max=h_max, s_min=max(0, profile.s_min - sv_margin),
                   v_min=max(0, profile.v_min - sv_margin))


def _candidate_boxes(small: np.ndarray, profile: LandmarkProfile, config: RecognizerConfig, sp: float):
    """Boxes (x0, y0, x1, y1) of the reduced image where mean-shift can matter.

    Mean-shift moves a pixel's colour by at most about the colour radius, so a
    pixel far outside the thresholds on the raw image cannot end up inside them:
    the raw image thresholded with widened bounds, dilated by the spatial
    radius, bounds every region the full segmentation could find.
    """
    wide = _widened(profile, config.roi_hue_margin, config.roi_sv_margin)
    coarse = cv2.medianBlur(threshold_hsv(cv2.cvtColor(small, cv2.COLOR_BGR2HSV), wide), 3)
    r = int(math.ceil(2 * sp))
    coarse = cv2.dilate(coarse, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * r + 1, 2 * r + 1)))
    n, _, stats, _ = cv2.connectedComponentsWithStats(coarse, connectivity=8)
    boxes = [(int(x), int(y), int(x + w), int(y + h)) for x, y, w, h, _ in stats[1:]]
    return boxes, coarse


def _meanshift(bgr: np.ndarray, config: RecognizerConfig, profile: LandmarkProfile | None = None):
    """Step 1 at the configured pyramid level: (segmented reduced image, level used, ROI mask or None).

    With `profile` and ``config.roi``, only the candidate boxes are segmented
    (padded so each window sees its whole neighbourhood); the rest of the
    returned image is the raw reduced image and the ROI mask is 0 there.
    """
    lvl = _effective_level(bgr.shape, config.pyramid_level)
    small = bgr
    for _ in range(lvl):
        small = cv2.pyrDown(small)
    sp = max(1.0, config.spatial_radius_px / 2**lvl)
    sr = config.color_radius
    if profile is None or not config.roi:
        return cv2.pyrMeanShiftFiltering(small, sp, sr, maxLevel=config.meanshift_max_level), lvl, None
    boxes, _ = _candidate_boxes(small, profile, config, sp)
    seg = small.copy()
    roi = np.zeros(small.shape[:2], np.uint8)
    h, w = small.shape[:2]
    # Mean-shift windows (radius sp at each of its internal levels) drift by about a radius.
    pad = int(math.ceil(2 * sp)) * 2**config.meanshift_max_level
    for x0, y0, x1, y1 in boxes:
        px0, py0, px1, py1 = max(0, x0 - pad), max(0, y0 - pad), min(w, x1 + pad), min(h, y1 + pad)
        part = cv2.pyrMeanShiftFiltering(np.ascontiguousarray(small[py0:py1, px0:px1]), sp, sr,
                                         maxLevel=config.meanshift_max_level)
        seg[y0:y1, x0:x1] = part[y0 - py0:y1 - py0, x0 - px0:x1 - px0]
        roi[y0:y1, x0:x1] = 255
    return seg, lvl, roi


def _upsample(img: np.ndarray, lvl: int, size: tuple[int, int]) -> np.ndarray:
    """Back to full resolution from pyramid level `lvl`, bilinearly.

    ``cv2.pyrDown`` keeps the even samples (reduced pixel i is centred on full
    pixel 2i, not 2i + 0.5 as ``cv2.resize`` assumes), so the exact inverse is
    the affine map x_full = 2^lvl · x_reduced; linear interpolation then a 50 %
    cut (for a mask) gives sub-pixel-smooth edges rather than 2^lvl blocks.
    """
    k = 2.0**-lvl
    m = np.array([[k, 0.0, 0.0], [0.0, k, 0.0]])
    return cv2.warpAffine(img, m, size, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)


def segment(bgr: np.ndarray, profile: LandmarkProfile, config: RecognizerConfig = RecognizerConfig()):
    """Steps 1–3: ``(mask, segmented, level)``.

    ``mask`` is the full-resolution binary image (uint8 0/255) after the
    median filter; ``segmented`` the mean-shift result at the pyramid `level`
    it ran at (``2**level`` times smaller than `bgr`; outside the ROI boxes,
    when those are used, the raw reduced image).
    """
    bgr = _check_bgr(bgr, "bgr")
    h, w = bgr.shape[:2]
    seg, lvl, roi = _meanshift(bgr, config, profile)
    mask = threshold_hsv(cv2.cvtColor(seg, cv2.COLOR_BGR2HSV), profile)
    if roi is not None:
        mask = cv2.bitwise_and(mask, roi)
    if lvl > 0:
        mask = _upsample(mask, lvl, (w, h))
        cv2.threshold(mask, 127, 255, cv2.THRESH_BINARY, dst=mask)
    if config.median_ksize > 1:
        mask = cv2.medianBlur(mask, config.median_ksize)
    return mask, seg, lvl


# ---------------------------------------------------------------------------
# Detections
# ---------------------------------------------------------------------------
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
    is_landmark : bool
        Passed every shape test and the colour comparison.
    score : float
        Colour score (0..1) against the profile (:func:`compare_features`).
    features : ColorFeatures
        The Eq. 9 histogram and Eq. 10 moments of the candidate's pixels.
    shape : ShapeFeatures
    reason : str
        Why it is not the landmark ("" when it is).
    """

    centroid_px: tuple[float, float]
    bbox: tuple[int, int, int, int]
    area_px: float
    bearing_rad: float
    angular_width_rad: float
    is_landmark: bool
    score: float
    features: ColorFeatures
    shape: ShapeFeatures
    reason: str = ""

    def as_dict(self, full: bool = False) -> dict:
        """JSON-ready summary (the CLI's schema); `full` adds geometry, shape and features."""
        d = {
            "centroid": [round(self.centroid_px[0], 2), round(self.centroid_px[1], 2)],
            "bbox": list(self.bbox),
            "area": round(self.area_px, 1),
            "is_landmark": self.is_landmark,
            "score": round(self.score, 4),
        }
        if full:
            d.update(bearing_rad=self.bearing_rad, angular_width_rad=self.angular_width_rad,
                     reason=self.reason, shape=self.shape.as_dict(), features=self.features.as_dict())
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


def _rays(cam: CameraImage, uv: np.ndarray) -> np.ndarray:
    """Unit rays in the robot frame through pixels (n, 2)."""
    d_opt = np.column_stack(((uv[:, 0] - cam.cx) / cam.fx, (uv[:, 1] - cam.cy) / cam.fy, np.ones(len(uv))))
    d = d_opt @ (cam.camera_pose.rotation() @ CameraImage.optical_rotation()).T
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _interior(mask: np.ndarray) -> np.ndarray:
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


def _shape_verdict(shape: ShapeFeatures, area_frac: float, p: LandmarkProfile) -> str:
    if area_frac < p.min_area_frac:
        return f"area {area_frac:.2e} of the image below min_area_frac {p.min_area_frac:.2e}"
    if area_frac > p.max_area_frac:
        return f"area {area_frac:.3f} of the image above max_area_frac {p.max_area_frac:.3f}"
    if not p.min_compactness <= shape.compactness <= p.max_compactness:
        return (f"area/perimeter² {shape.compactness:.4f} outside "
                f"[{p.min_compactness:.4f}, {p.max_compactness:.4f}]")
    if not shape.nu02 > p.min_elongation * shape.nu20:
        return f"not upright: nu02/nu20 = {shape.elongation:.2f} <= {p.min_elongation:.2f}"
    if shape.extent < p.min_extent:
        return f"not rectangular: extent {shape.extent:.2f} < {p.min_extent:.2f}"
    return ""


class LandmarkRecognizer:
    """The paper's §3.1 recogniser for one landmark profile.

    Parameters
    ----------
    profile : LandmarkProfile, optional
        What to look for; the shipped green profile (:func:`default_profile`) when None.
    config : RecognizerConfig, optional
        How to run the pipeline (pyramid level, mean-shift radii, median filter).
    """

    def __init__(self, profile: LandmarkProfile | None = None, config: RecognizerConfig | None = None):
        if profile is not None and not isinstance(profile, LandmarkProfile):
            raise ValueError(f"profile must be a LandmarkProfile, got {type(profile).__name__}")
        if config is not None and not isinstance(config, RecognizerConfig):
            raise ValueError(f"config must be a RecognizerConfig, got {type(config).__name__}")
        self.profile = profile if profile is not None else default_profile()
        self.config = config if config is not None else RecognizerConfig()

    def detect(self, image) -> list[Detection]:
        """Every candidate in `image` (a :class:`CameraImage` or an H×W×3 uint8 BGR array),
        landmark or not, largest first."""
        return list(self.recognize(image).detections)

    def recognize(self, image, debug: bool = False) -> Recognition:
        """:meth:`detect` with the image size and, when `debug`, the mask/segmentation/overlay images."""
        cam = _as_camera_image(image)
        bgr = cam.bgr
        h, w = bgr.shape[:2]
        mask, seg, lvl = segment(bgr, self.profile, self.config)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        min_area = max(self.config.min_candidate_area_px, 1e-9)
        # The reduced pipeline (a pyramid level or ROI boxes) re-decides its marginal candidates.
        reduced = lvl > 0 or self.config.roi
        margin = self.config.recheck_margin if self.config.recheck and reduced else None
        entries = self._decide(contours, hsv, cam, min_area, margin, 2**lvl)
        if margin is not None and any(why for _, _, why in entries):
            entries = self._recheck(bgr, hsv, cam, mask, entries, min_area)
        dets, kept = [], []
        for _, parts, _ in entries:
            for p, pd in parts:
                dets.append(pd)
                kept.append(p)
        order = sorted(range(len(dets)), key=lambda i: -dets[i].area_px)
        dets = [dets[i] for i in order]
        rec = Recognition(tuple(dets), w, h)
        if debug:
            if lvl > 0:
                seg = _upsample(seg, lvl, (w, h))
            rec = replace(rec, mask=mask, segmented=seg, overlay=render_debug(bgr, dets, [kept[i] for i in order]))
        log.debug("%d candidates, %d landmarks", len(dets), sum(d.is_landmark for d in dets))
        return rec

    def _decide(self, contours, hsv, cam, min_area, margin, edge_px):
        """Per candidate contour: ``(contour, [(contour, Detection)], why)``.

        The list holds the candidate's detection, or the parts it was split
        into; `why` names the quantity that makes the decision marginal
        (:func:`_robustness`), "" when it is not or `margin` is None.
        """
        h, w = hsv.shape[:2]
        out = []
        for c in contours:
            m = cv2.moments(c)
            if float(m["m00"]) < min_area:
                continue
            d = self._candidate(c, m, hsv, cam)
            pdets, split_why = None, ""
            if self.config.split_merged:
                pdets, split_why = self._split(c, d, hsv, cam, min_area, margin, edge_px)
            if pdets:
                log.debug("split a rejected candidate at %s into %d parts", d.bbox, len(pdets))
            why = ""
            if margin is not None:
                verdict, why = _robustness(d, w, h, self.profile, self.config, margin, edge_px)
                if verdict == "split":
                    why = split_why
                if not why and not pdets and not d.is_landmark and not d.reason.startswith("area"):
                    # A clear reject may be two regions the reduced mask's wider rim bridged.
                    min_px = (1.0 - margin) * self.profile.min_area_frac * w * h
                    if _maybe_merged(c, d.bbox, 2 * edge_px + 1, min_px):
                        why = "possibly merged"
            out.append((c, pdets if pdets else [(c, d)], why))
        return out

    def _split(self, contour, d: Detection, hsv, cam, min_area, margin=None, edge_px=1):
        """Parts of a candidate rejected for its shape, when one of them is the landmark, else None;
        and what makes a part's decision marginal ("" when nothing does or `margin` is None)."""
        if not (d.reason and d.reason.startswith(_SHAPE_REASONS)):
            return None, ""
        h, w = hsv.shape[:2]
        raw = None
        if margin is not None:
            # The raw pixels' threshold keeps the thin dark seams (between a ball and the box
            # it sits on) that full-resolution mean-shift keeps and the reduced level blurs away.
            x, y, bw, bh = d.bbox
            raw = threshold_hsv(np.ascontiguousarray(hsv[y:y + bh, x:x + bw]), self.profile)
            if self.config.median_ksize > 1:
                raw = cv2.medianBlur(raw, self.config.median_ksize)
        # Ever taller vertical openings: the first that frees a landmark wins.
        for frac in _SPLIT_RUNS:
            parts = [(p, cv2.moments(p)) for p in _split_vertical(contour, d.bbox, frac)]
            pdets = [(p, self._candidate(p, pm, hsv, cam)) for p, pm in parts if pm["m00"] >= min_area]
            why = ""
            if margin is not None:
                # The split's own thresholds (the line's length, the bridges the narrow opening
                # cuts) meet a mask a rim offset wider than the full-resolution one: the split
                # is marginal when a longer or shorter line, or a thinner region, changes how
                # many parts have a landmark's shape.
                run = max(3, int(frac * d.bbox[3]))
                delta = int(math.ceil(self.config.recheck_rim_px * edge_px))
                variants = ((run, 0, None), (max(3, run - delta), 0, None), (run + delta, 0, None), (run, 1, None),
                            (run, 2, None), (run, 0, raw))
                shaped = {_landmark_shaped(_split_vertical(contour, d.bbox, frac, r, erode_px=e, within=wm), d.bbox,
                                           self.profile, min_area, w, h) for r, e, wm in variants}
                if len(shaped) > 1:
                    why = "a split threshold"
                for p, pd in pdets:
                    why = why or _part_robustness(p, pd, d, w, h, self.profile, self.config, margin, edge_px)
            # The landmark is the part spanning the region's height; shorter parts are the
            # remains of the lying or round objects it merged with. A part nearly as wide as
            # the region is no separate object but the core of a round one (a sphere's
            # middle columns are its tallest); a part must also be clearly upright.
            pdets = [(p, pd if not pd.is_landmark or (pd.bbox[3] >= _SPLIT_MIN_HEIGHT * d.bbox[3]
                                                      and pd.bbox[2] <= _SPLIT_MAX_WIDTH * d.bbox[2]
                                                      and pd.shape.elongation >= 2.0 * self.profile.min_elongation)
                      else
                      replace(pd, is_landmark=False, reason=f"a part of a region split at {d.bbox}"))
                     for p, pd in pdets]
            found = any(pd.is_landmark for _, pd in pdets)
            if why:
                return (pdets if found else None), f"split part: {why}"
            if found:
                return pdets, ""
        return None, ""

    def _recheck(self, bgr, hsv, cam, mask, entries, min_area):
        """`entries` with the marginal candidates' decisions replaced by the reference pipeline's.

        The reference steps 1–3 run in boxes around the marginal candidates,
        padded by more than mean-shift's reach; every region of the union of
        the two masks that holds a marginal candidate must lie inside its
        box's exact part (else the box grows), and all the fast candidates in
        such a region are replaced by all the reference's.
        """
        h, w = bgr.shape[:2]
        cfg = self.config
        ref_cfg = replace(cfg, pyramid_level=0, roi=False)
        # pyrMeanShiftFiltering's internal pyramid: boxes on a 2^(maxLevel+1) grid keep its
        # samples those of the whole frame.
        align = 2 ** (cfg.meanshift_max_level + 1)
        pad = _recheck_pad(cfg)
        marginal = [i for i, (_, _, why) in enumerate(entries) if why]
        boxes = []
        for i in marginal:
            x, y, bw, bh = cv2.boundingRect(entries[i][0])
            boxes.append((x - pad, y - pad, x + bw + pad, y + bh + pad))
        refs: dict = {}
        for _ in range(8):
            boxes = _merge_boxes(boxes, align, w, h)
            if sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in boxes) > _RECHECK_FULL_FRAC * w * h:
                boxes = [(0, 0, w, h)]
            grown, done = [], True
            for b in boxes:
                if b not in refs:
                    refs[b] = _region_labels(bgr, mask, b, self.profile, ref_cfg)
                ref, labels, stats = refs[b]
                x0, y0, x1, y1 = b
                vx0, vy0 = (x0 + pad if x0 > 0 else 0), (y0 + pad if y0 > 0 else 0)
                vx1, vy1 = (x1 - pad if x1 < w else w), (y1 - pad if y1 < h else h)
                nb = list(b)
                for lab in _seed_labels(entries, marginal, b, labels):
                    sx, sy, sw, sh = (int(t) for t in stats[lab, :4])
                    sx, sy = sx + x0, sy + y0
                    if sx < vx0 or sy < vy0 or sx + sw > vx1 or sy + sh > vy1:
                        nb = [min(nb[0], sx - pad), min(nb[1], sy - pad), max(nb[2], sx + sw + pad),
                              max(nb[3], sy + sh + pad)]
                        done = False
                grown.append(tuple(nb))
            if done:
                break
            boxes = grown
        else:
            boxes = [(0, 0, w, h)]
            refs[boxes[0]] = _region_labels(bgr, mask, boxes[0], self.profile, ref_cfg)
        replaced, added = set(), []
        for b in boxes:
            ref, labels, _ = refs[b]
            x0, y0, x1, y1 = b
            seeds = _seed_labels(entries, marginal, b, labels)
            for i, (c, _, _) in enumerate(entries):
                px, py = (int(t) for t in c[0, 0])
                if x0 <= px < x1 and y0 <= py < y1 and labels[py - y0, px - x0] in seeds:
                    replaced.add(i)
            rc, _ = cv2.findContours(ref, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x0, y0))
            rc = [c for c in rc if labels[int(c[0, 0, 1]) - y0, int(c[0, 0, 0]) - x0] in seeds]
            added.extend(self._decide(rc, hsv, cam, min_area, None, 1))
            log.debug("re-decided %d candidates in %s with the reference steps: %d candidates",
                      sum(1 for i in replaced), b, len(rc))
        return [e for i, e in enumerate(entries) if i not in replaced] + added

    def _candidate(self, contour, m, hsv, cam: CameraImage) -> Detection:
        h, w = hsv.shape[:2]
        area = float(m["m00"])
        u, v = m["m10"] / area, m["m01"] / area  # Eq. 11, Eq. 12
        x, y, bw, bh = (int(t) for t in cv2.boundingRect(contour))
        shape = shape_features(contour, m)
        # Colour features on the original pixels inside the contour, computed in
        # the bbox only (cheap), not on the mean-shifted image (which flattens σ).
        roi_mask = np.zeros((bh, bw), np.uint8)
        cv2.drawContours(roi_mask, [contour], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
        roi_mask = _interior(roi_mask)
        feat = color_features(hsv[y:y + bh, x:x + bw], roi_mask, self.profile.hist_bins, self.profile.hue_centre)
        score, _, _ = compare_features(feat, self.profile)
        reason = _shape_verdict(shape, area / (w * h), self.profile)
        if not reason and (x <= 0 or x + bw >= w):
            # Cut by the frame's side: the visible part's shape and centroid (so the
            # bearing given to the laser fusion) are not the landmark's.
            if self.config.reject_side_border:
                reason = "cut by the image's side border"
            elif shape.elongation < self.config.side_border_min_elongation:
                reason = (f"cut by the image's side border and not clearly upright: nu02/nu20 = "
                          f"{shape.elongation:.2f} < {self.config.side_border_min_elongation:.2f}")
        if not reason and score < self.profile.min_score:
            reason = f"colour score {score:.2f} below min_score {self.profile.min_score:.2f}"
        rays = _rays(cam, np.array([[u, v], [x, v], [x + bw, v]], dtype=float))
        bearing = math.atan2(rays[0, 1], rays[0, 0])
        width = math.acos(float(np.clip(rays[1] @ rays[2], -1.0, 1.0)))
        return Detection((float(u), float(v)), (x, y, bw, bh), area, float(bearing), float(width),
                         not reason, float(score), feat, shape, reason)


_RECHECK_FULL_FRAC = 0.6  # re-decision boxes covering more of the frame: the whole frame instead


def _recheck_pad(cfg: RecognizerConfig) -> int:
    """Padding [px] of a re-decision box: twice mean-shift's window at its coarsest level.

    A pixel's full-resolution mean-shift result depended on pixels at most
    15 px away on the labelled sets (``sp`` = 8, ``maxLevel`` = 1); the pad
    (32 px there) is twice that.
    """
    return 2 * int(math.ceil(cfg.spatial_radius_px)) * 2**cfg.meanshift_max_level


def _merge_boxes(boxes, align: int, w: int, h: int) -> list[tuple[int, int, int, int]]:
    """Boxes (x0, y0, x1, y1) snapped outwards to the `align` grid, clipped to the frame, overlaps merged."""
    out = [(max(0, x0 // align * align), max(0, y0 // align * align),
            min(w, -(-x1 // align) * align), min(h, -(-y1 // align) * align)) for x0, y0, x1, y1 in boxes]
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                    out[i] = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out


def _region_labels(bgr, mask, box, profile: LandmarkProfile, ref_cfg: RecognizerConfig):
    """The reference mask in `box` and the 8-connected regions of its union with the fast `mask`."""
    x0, y0, x1, y1 = box
    ref, _, _ = segment(np.ascontiguousarray(bgr[y0:y1, x0:x1]), profile, ref_cfg)
    union = cv2.bitwise_or(ref, mask[y0:y1, x0:x1])
    _, labels, stats, _ = cv2.connectedComponentsWithStats(union, connectivity=8)
    return ref, labels, stats


def _seed_labels(entries, marginal, box, labels) -> set:
    """Labels of the union regions holding a marginal candidate inside `box`."""
    x0, y0, x1, y1 = box
    seeds = set()
    for i in marginal:
        px, py = (int(t) for t in entries[i][0][0, 0])
        if x0 <= px < x1 and y0 <= py < y1:
            seeds.add(int(labels[py - y0, px - x0]))
    seeds.discard(0)
    return seeds


def _band(q: float, limit: float, lower: bool, m: float) -> int:
    """+1 when `q` passes its `limit` by more than the relative margin `m`, -1 when it fails by more, else 0.

    `lower`: the test is ``q >= limit`` (else ``q <= limit``).
    """
    if lower and limit <= 0:
        return 1
    if math.isinf(q):
        return 1 if lower else -1
    r = q / limit - 1.0 if lower else 1.0 - q / limit
    return 1 if r > m else (-1 if r < -m else 0)


def _margin(d: Detection, m: float, cfg: RecognizerConfig, edge_px: int) -> float:
    """A candidate's relative margin: `m`, or less for a large candidate.

    An offset of the mask's rim by δ px moves an area-based figure by about
    δ · perimeter / area (the perimeter from area/perimeter²); on the labelled
    sets the two pipelines' figures differed by at most 4.3 px of such an
    offset (nu02/nu20; area 3.7, extent 2.2), δ = ``recheck_rim_px`` reduced
    pixels (2.5, so 5 px at level 1) covers them.
    """
    rim = cfg.recheck_rim_px * edge_px / math.sqrt(max(d.area_px * d.shape.compactness, 1e-12))
    return min(m, rim)


def _robustness(d: Detection, w: int, h: int, p: LandmarkProfile, cfg: RecognizerConfig, m: float,
                edge_px: int) -> tuple[str, str]:
    """Whether a candidate's decision can differ from the full-resolution pipeline's: ``(verdict, why)``.

    Every tested quantity is compared with its limit with the relative margin
    `m` (``recheck_margin``): it clearly passes, clearly fails, or is
    marginal. The decision is robust ("robust") when all clearly pass, when
    the area clearly fails, or when the shape tests pass and the colour score
    clearly fails. A clear failure of another shape test rejects the
    candidate whatever the others, but its split parts are then decided
    ("split": see :func:`_part_robustness`). Touching a side border is
    uncertain within `edge_px` (a reduced pixel) of it. Otherwise the verdict
    is "marginal" and `why` names the first marginal quantity.
    """
    s = d.shape
    a = d.area_px / float(w * h)
    m = _margin(d, m, cfg, edge_px)
    area = min(_band(a, p.min_area_frac, True, m), _band(a, p.max_area_frac, False, m))
    if area < 0:
        return "robust", ""
    tests = {
        "area/perimeter²": min(_band(s.compactness, p.min_compactness, True, m),
                               _band(s.compactness, p.max_compactness, False, m)),
        "nu02/nu20": _band(s.elongation, p.min_elongation, True, m),
        "extent": _band(s.extent, p.min_extent, True, m),
    }
    x, bw = d.bbox[0], d.bbox[2]
    if x <= edge_px or x + bw >= w - edge_px:
        touching = x <= 0 or x + bw >= w
        if cfg.reject_side_border:
            side = -1 if touching else 0
        else:
            side = _band(s.elongation, cfg.side_border_min_elongation, True, m)
            if not touching and side < 1:
                side = 0
        tests["side border"] = side
    if any(v < 0 for v in tests.values()):
        # Rejected; its parts decide, unless the area, tested first, may reject it unsplit.
        return ("marginal", "area") if area == 0 else ("split", "")
    weak = (["area"] if area == 0 else []) + [k for k, v in tests.items() if v == 0]
    if weak:
        return "marginal", weak[0]
    if _band(d.score, p.min_score, True, m) == 0:
        return "marginal", "colour score"
    return "robust", ""


def _part_robustness(contour: np.ndarray, pd: Detection, region: Detection, w: int, h: int, p: LandmarkProfile,
                     cfg: RecognizerConfig, m: float, edge_px: int) -> str:
    """What makes a split part's decision marginal ("" when nothing).

    A part clearly failing the split's own tests (as tall as the region, not
    as wide, clearly upright) is no landmark whatever its other figures; else
    its own tests (:func:`_robustness`), then the split's, decide.
    """
    # A ratio of two extents moves by about δ/a + δ/b for a rim offset δ.
    rim = cfg.recheck_rim_px * edge_px
    (_, _, pw, ph), (_, _, rw, rh) = pd.bbox, region.bbox
    bands = {"part height": _band(ph / rh, _SPLIT_MIN_HEIGHT, True, min(m, rim * (1.0 / ph + 1.0 / rh))),
             "part width": _band(pw / rw, _SPLIT_MAX_WIDTH, False, min(m, rim * (1.0 / pw + 1.0 / rw))),
             "part nu02/nu20": _band(pd.shape.elongation, 2.0 * p.min_elongation, True, _margin(pd, m, cfg, edge_px))}
    if any(v < 0 for v in bands.values()):
        return ""
    verdict, why = _robustness(pd, w, h, p, cfg, m, edge_px)
    if verdict == "marginal":
        return why
    if verdict == "split" or not pd.is_landmark:
        # Clearly rejected (parts are not split again), unless the opening left a bridge
        # that the full-resolution mask, a little narrower, does not have.
        if not pd.reason.startswith("area") and _maybe_merged(contour, pd.bbox, 2 * edge_px + 1,
                                                              (1.0 - m) * p.min_area_frac * w * h):
            return "possibly merged"
        return ""
    return next((k for k, v in bands.items() if v == 0), "")


def _maybe_merged(contour: np.ndarray, bbox, k: int, min_px: float) -> bool:
    """Whether a region falls apart into two of at least `min_px` under a k×k opening.

    The reduced pipeline's mask is about a reduced pixel wider than the
    full-resolution one, so a bridge narrower than `k` px may be absent there:
    the full-resolution pipeline may see two candidates (and a landmark) where
    the reduced one sees one.
    """
    x, y, bw, bh = bbox
    m = np.zeros((bh, bw), np.uint8)
    cv2.drawContours(m, [contour], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
    opened = cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((k, k), np.uint8))
    _, _, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
    return int(np.count_nonzero(stats[1:, cv2.CC_STAT_AREA] >= min_px)) >= 2


_SHAPE_REASONS = ("area/perimeter", "not upright", "not rectangular", "cut by")
_SPLIT_MIN_HEIGHT = 0.85  # a split part must be this tall (fraction of the region) to be the landmark
_SPLIT_MAX_WIDTH = 0.75  # ... and at most this wide (fraction of the region)
_SPLIT_RUNS = (0.35, 0.55)  # vertical opening lengths tried, as fractions of the region's height


def _split_vertical(contour: np.ndarray, bbox, min_run_frac: float = 0.35, run_px: int | None = None,
                    erode_px: int = 0, within: np.ndarray | None = None) -> list[np.ndarray]:
    """Vertical parts of a region: the columns' runs at least `min_run_frac` of its height.

    An upright landmark merged in the image with a lying green object (in front
    of its foot, or behind it) fails the shape tests as a whole; a morphological
    opening with a vertical line as tall as a third of the region keeps the
    landmark's columns and drops the lying object's shorter ones (the caller
    tries longer lines when a round neighbour survives the first). (An extension
    of the paper's pipeline, which has no answer to merged regions.)

    `run_px` overrides the line's length, `erode_px` first thins the region
    and `within` (a bbox-sized mask) restricts it (to probe how marginal a
    split is, see ``RecognizerConfig.recheck``).
    """
    x, y, w, h = bbox
    m = np.zeros((h, w), np.uint8)
    cv2.drawContours(m, [contour], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
    if within is not None:
        m = cv2.bitwise_and(m, within)
    if erode_px > 0:
        m = cv2.erode(m, np.ones((2 * erode_px + 1, 2 * erode_px + 1), np.uint8))
    run = max(3, int(min_run_frac * h) if run_px is None else int(run_px))
    opened = cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((run, 1), np.uint8))
    # A narrow horizontal opening then cuts the one- or two-pixel bridges the first one leaves.
    opened = cv2.morphologyEx(opened, cv2.MORPH_OPEN, np.ones((1, 5), np.uint8))
    parts, _ = cv2.findContours(opened, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x, y))
    return list(parts)


def _landmark_shaped(parts, region_bbox, p: LandmarkProfile, min_area: float, w: int, h: int) -> int:
    """How many split parts pass the shape tests and the split's own (colour aside)."""
    out = 0
    for c in parts:
        m = cv2.moments(c)
        if m["m00"] < min_area:
            continue
        shape = shape_features(c, m)
        bx, by, bw, bh = cv2.boundingRect(c)
        if (not _shape_verdict(shape, m["m00"] / (w * h), p) and bh >= _SPLIT_MIN_HEIGHT * region_bbox[3]
                and bw <= _SPLIT_MAX_WIDTH * region_bbox[2] and shape.elongation >= 2.0 * p.min_elongation):
            out += 1
    return out


def render_debug(bgr: np.ndarray, dets: Sequence[Detection], contours: Sequence[np.ndarray]) -> np.ndarray:
    """The frame with each candidate's contour (green: landmark, red: rejected), centroid and score."""
    out = np.ascontiguousarray(bgr).copy()
    for d, c in zip(dets, contours):
        colour = (0, 255, 0) if d.is_landmark else (0, 0, 255)
        cv2.drawContours(out, [c], -1, colour, 2)
        u, v = (int(round(t)) for t in d.centroid_px)
        cv2.drawMarker(out, (u, v), colour, cv2.MARKER_CROSS, 12, 2)
        label = f"{'LM' if d.is_landmark else 'no'} {d.score:.2f}"
        cv2.putText(out, label, (d.bbox[0], max(12, d.bbox[1] - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1,
                    cv2.LINE_AA)
    return out


# ---------------------------------------------------------------------------
# Semi-autonomous learning (§3.1)
# ---------------------------------------------------------------------------
def _largest_component(mask: np.ndarray) -> np.ndarray | None:
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return (labels == k).astype(np.uint8) * 255


def _object_mask(bgr: np.ndarray, roi, config: RecognizerConfig, min_area_frac: float) -> np.ndarray:
    """Pixels of the sample's landmark: the saturated blob in `roi`, or the image's most saturated blob."""
    h, w = bgr.shape[:2]
    seg, lvl, _ = _meanshift(bgr, config)
    sat = cv2.cvtColor(seg, cv2.COLOR_BGR2HSV)[:, :, 1]
    if lvl > 0:
        sat = _upsample(sat, lvl, (w, h))
    full = np.zeros((h, w), np.uint8)
    if roi is not None:
        x, y, rw, rh = roi
        sub = np.ascontiguousarray(sat[y:y + rh, x:x + rw])
        # Otsu splits the ROI into the saturated landmark and the greyer surround it was drawn around.
        t, _ = cv2.threshold(sub, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        blob = _largest_component(cv2.medianBlur(np.where(sub > max(t, 30), 255, 0).astype(np.uint8), 5))
        if blob is None:
            raise ValueError(f"roi {roi} holds no saturated region to learn from")
        full[y:y + rh, x:x + rw] = blob
        return full
    t, _ = cv2.threshold(sat, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    cand = cv2.medianBlur(np.where(sat > max(t, 50), 255, 0).astype(np.uint8), 5)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(cand, connectivity=8)
    best, best_s = None, -1.0
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < min_area_frac * h * w:
            continue
        s = float(sat[labels == k].mean())
        if s > best_s:
            best, best_s = k, s
    if best is None:
        raise ValueError("no saturated blob found: give the landmark's roi")
    return (labels == best).astype(np.uint8) * 255


def _circular_hue_stats(hue: np.ndarray) -> tuple[float, np.ndarray]:
    ang = hue.astype(np.float64) * (2.0 * math.pi / 180.0)
    centre = (math.atan2(np.sin(ang).mean(), np.cos(ang).mean()) * 180.0 / (2.0 * math.pi)) % 180.0
    turned = np.mod(hue - centre + 90.0, 180.0) - 90.0  # hue relative to the centre, in -90..90
    return centre, turned


def learn_profile(images: Iterable, rois: Sequence | None = None, name: str = "learned-landmark",
                  config: RecognizerConfig | None = None, base: LandmarkProfile | None = None) -> LandmarkProfile:
    """Learn a landmark profile from sample images (the paper's semi-autonomous learning).

    In each sample the landmark is the saturated region inside its ROI, or,
    without one, the image's most saturated blob. From the pooled pixels:
    the hue band (circular 0.5–99.5 % percentiles widened by 6 units), the S
    and V floors (their 1 % percentiles with room for dimmer light), shape
    limits loosened around the samples' shapes (distance and viewpoint change
    them), and the colour reference: the mean Eq. 9 histogram and Eq. 10
    moments, the tolerance being 3× their spread across samples or a floor.

    Parameters
    ----------
    images : iterable of BGR arrays or CameraImage
    rois : sequence of (x, y, w, h) or None, optional
        One ROI for every image, one per image, or None (find the blob).
    name : str
        The profile's name.
    config : RecognizerConfig, optional
        Segmentation settings (those the recogniser will use).
    base : LandmarkProfile, optional
        Source of the settings that are not learned (area limits, bins, weights, min_score).
    """
    config = config if config is not None else RecognizerConfig()
    base = base if base is not None else LandmarkProfile()
    imgs = [(_as_camera_image(im).bgr) for im in images]
    if not imgs:
        raise ValueError("images is empty: need at least one sample")
    if rois is None:
        rois = [None] * len(imgs)
    else:
        rois = [tuple(int(t) for t in r) if r is not None else None for r in rois]
        if len(rois) == 1:
            rois = rois * len(imgs)
        if len(rois) != len(imgs):
            raise ValueError(f"rois must be one for all or one per image: {len(rois)} for {len(imgs)} images")
    pix, masks = [], []
    shapes = []
    for i, (bgr, roi) in enumerate(zip(imgs, rois)):
        if roi is not None:
            x, y, rw, rh = roi
            H, W = bgr.shape[:2]
            if rw <= 0 or rh <= 0 or x < 0 or y < 0 or x + rw > W or y + rh > H:
                raise ValueError(f"roi {roi} of image {i} is not inside its {W}×{H} frame")
        mask = _object_mask(bgr, roi, config, base.min_area_frac)
        masks.append(mask)
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        pix.append(hsv[mask > 0])
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        blob = max(contours, key=cv2.contourArea)
        shape = shape_features(blob)
        if not shape.elongation > 1.2:
            # The recogniser only accepts upright landmarks (and learns nu02/nu20 > 1.2 at
            # least): a lying or round sample is another object.
            raise ValueError(f"image {i}: the {'region in the roi' if roi else 'most saturated blob'} at "
                             f"{tuple(int(t) for t in cv2.boundingRect(blob))} is not upright "
                             f"(nu02/nu20 = {shape.elongation:.2f}): give the landmark's roi")
        shapes.append(shape)
    allpix = np.concatenate(pix)
    centre, turned = _circular_hue_stats(allpix[:, 0].astype(np.float64))
    lo, hi = np.percentile(turned, [0.5, 99.5])
    h_min = int(math.floor(centre + lo - 6.0)) % 180
    h_max = int(math.ceil(centre + hi + 6.0)) % 180
    if hi - lo + 12.0 >= 179.0:
        raise ValueError("the samples' hues span the whole circle: not one colour")
    s1, v1 = np.percentile(allpix[:, 1], 1.0), np.percentile(allpix[:, 2], 1.0)
    s_min = int(np.clip(0.6 * s1, 30, 255))  # S drops under glare and low light; keep above grey surfaces
    v_min = int(np.clip(0.4 * v1, 20, 255))  # V follows the illumination: allow much dimmer light
    elong = min(s.elongation for s in shapes)
    comp = [s.compactness for s in shapes]
    profile = replace(
        base, name=name, h_min=h_min, h_max=h_max, s_min=s_min, s_max=255, v_min=v_min, v_max=255,
        min_compactness=float(min(0.5 * min(comp), base.min_compactness)),
        max_compactness=float(min(1.0 / (4.0 * math.pi), max(1.3 * max(comp), base.max_compactness))),
        min_elongation=float(np.clip(0.25 * elong, 1.2, 2.0)),
        min_extent=float(np.clip(min(s.extent for s in shapes) - 0.15, 0.5, base.min_extent)),
        hist_ref=None, moment_ref=None, moment_tol=None,
    )
    feats = []
    for bgr, mask in zip(imgs, masks):
        # The interior, as the recogniser describes a candidate (see _interior).
        feats.append(color_features(cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV), _interior(mask), profile.hist_bins,
                                    profile.hue_centre))
    hist = np.mean([f.histogram for f in feats], axis=0)
    mom = np.array([f.moments for f in feats])
    ref = mom.mean(axis=0)
    hue_means = mom[:, 0, 0]
    ref[0, 0] = (profile.hue_centre + np.mean((hue_means - profile.hue_centre + 90.0) % 180.0 - 90.0)) % 180.0
    floor = np.array([[8.0, 5.0, 8.0], [40.0, 20.0, 25.0], [60.0, 25.0, 35.0]])
    turned = mom.copy()
    turned[:, 0, 0] = (hue_means - ref[0, 0] + 90.0) % 180.0 - 90.0  # hue spread taken circularly
    spread = turned.std(axis=0) if len(feats) > 1 else np.zeros((3, 3))
    tol = np.maximum(3.0 * spread, floor)
    log.info("learned %s: H %d-%d S>=%d V>=%d from %d samples (%d px)", name, h_min, h_max, s_min, v_min,
             len(imgs), allpix.shape[0])
    return replace(profile, hist_ref=hist / hist.sum(axis=1, keepdims=True), moment_ref=ref, moment_tol=tol)
