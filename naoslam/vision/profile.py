"""A landmark profile: everything that describes one kind of landmark to the recogniser, and its TOML file.

Profiles. :class:`LandmarkProfile` holds the HSV thresholds, shape limits and
the colour-feature reference of one kind of landmark; it is read from and
written to a small TOML file, and :func:`naoslam.vision.learn_profile`
derives one from sample images (the paper's semi-autonomous learning), so a
landmark of another colour needs no code change. The default profile,
``naoslam/green_landmark.toml``, is the paper's green.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from importlib.resources import files
from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..validate import frozen_array
from .features import CHANNEL_RANGE, smooth_histogram

__all__ = ["LandmarkProfile", "default_profile", "FieldError", "check_number", "check_array"]


class FieldError(ValueError):
    """A bad profile field: `key`, `value`, `problem` (re-raised as FormatError when from a file)."""

    def __init__(self, key, value, problem):
        self.key, self.value, self.problem = key, _compact(value), problem
        super().__init__(f"{key} = {self.value!r}: {problem}")


def _compact(value):
    """Arrays as (one-line) nested lists, so that an error message stays one line."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def check_number(key, value, lo=-math.inf, hi=math.inf, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise FieldError(key, value, "must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise FieldError(key, value, "must be finite")
    if integer and v != round(v):
        raise FieldError(key, value, "must be an integer")
    if not lo <= v <= hi:
        raise FieldError(key, value, f"must be in [{lo}, {hi}]")
    return int(round(v)) if integer else v


def check_array(key, value, shape, lo=-math.inf, hi=math.inf):
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise FieldError(key, value, "must be an array of numbers") from None
    if a.shape != shape:
        raise FieldError(key, value, f"must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise FieldError(key, value, "must be finite")
    if np.any(a < lo) or np.any(a > hi):
        raise FieldError(key, value, f"values must be in [{lo}, {hi}]")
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
    height_m, width_m : float or None
        The landmark's size [m], for the ground-plane prior
        (:mod:`naoslam.vision.ground`); None: not tested. Default (and the
        shipped green profile): 0.9 × 0.1 m, the shipped worlds' landmarks.
        :func:`~naoslam.vision.learn_profile` takes them from its `base`.
    min_height_ratio : float
        A candidate standing on the floor less tall than this times
        `height_m` is lying on the floor (0.6: 0.54 m for the green landmark,
        above a NAO's camera, which every floor region lies below).
    max_height_ratio : float
        Above this times `height_m` the range from the foot is taken as wrong
        (an occluder in front of the foot) and the width is not tested.
    max_width_ratio : float
        A candidate wider than this times `width_m` at its foot's range is
        another object (3: a box seen across its diagonal shows 1.4 widths,
        blur and a shaded side face add some).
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
    height_m: float | None = 0.9
    width_m: float | None = 0.1
    min_height_ratio: float = 0.6
    max_height_ratio: float = 1.6
    max_width_ratio: float = 3.0

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise FieldError("name", self.name, "must be a non-empty string")
        for k in ("h_min", "h_max"):
            object.__setattr__(self, k, check_number(k, getattr(self, k), 0, 179, integer=True))
        for k in ("s_min", "s_max", "v_min", "v_max"):
            object.__setattr__(self, k, check_number(k, getattr(self, k), 0, 255, integer=True))
        if self.s_min > self.s_max:
            raise FieldError("s_min", self.s_min, f"must not exceed s_max = {self.s_max}")
        if self.v_min > self.v_max:
            raise FieldError("v_min", self.v_min, f"must not exceed v_max = {self.v_max}")
        for k in ("min_area_frac", "max_area_frac"):
            object.__setattr__(self, k, check_number(k, getattr(self, k), 0.0, 1.0))
        if self.min_area_frac >= self.max_area_frac:
            raise FieldError("min_area_frac", self.min_area_frac, f"must be below max_area_frac = {self.max_area_frac}")
        for k in ("min_compactness", "max_compactness"):
            object.__setattr__(self, k, check_number(k, getattr(self, k), 0.0, 1.0 / (4.0 * math.pi) + 1e-9))
        if self.min_compactness >= self.max_compactness:
            raise FieldError("min_compactness", self.min_compactness,
                              f"must be below max_compactness = {self.max_compactness}")
        object.__setattr__(self, "min_elongation", check_number("min_elongation", self.min_elongation, 1.0, 1e6))
        object.__setattr__(self, "min_extent", check_number("min_extent", self.min_extent, 0.0, 1.0))
        bins = check_number("hist_bins", self.hist_bins, 2, 256, integer=True)
        object.__setattr__(self, "hist_bins", bins)
        if self.hist_ref is None:
            object.__setattr__(self, "hist_ref", frozen_array(self._range_histogram()))
        hist = check_array("hist_ref", self.hist_ref, (3, bins), 0.0, 1.0)
        sums = hist.sum(axis=1)
        if np.any(np.abs(sums - 1.0) > 1e-3):
            raise FieldError("hist_ref", self.hist_ref, f"each row must sum to 1, got {np.round(sums, 4).tolist()}")
        object.__setattr__(self, "hist_ref", hist)
        if self.moment_ref is None:
            object.__setattr__(self, "moment_ref", frozen_array(self._range_moments()))
        object.__setattr__(self, "moment_ref", check_array("moment_ref", self.moment_ref, (3, 3), -256.0, 256.0))
        if self.moment_tol is None:
            object.__setattr__(self, "moment_tol", frozen_array([[10.0, 8.0, 10.0], [50.0, 25.0, 30.0], [70.0, 30.0, 40.0]]))
        tol = check_array("moment_tol", self.moment_tol, (3, 3), 0.0, 256.0)
        if np.any(tol <= 0):
            raise FieldError("moment_tol", self.moment_tol, "tolerances must be positive")
        object.__setattr__(self, "moment_tol", tol)
        if self.channel_weights is None:
            object.__setattr__(self, "channel_weights", frozen_array([0.6, 0.25, 0.15]))
        w = check_array("channel_weights", self.channel_weights, (3,), 0.0, 1e6)
        if w.sum() <= 0:
            raise FieldError("channel_weights", self.channel_weights, "must not all be zero")
        object.__setattr__(self, "channel_weights", w)
        object.__setattr__(self, "min_score", check_number("min_score", self.min_score, 0.0, 1.0))
        for k in ("height_m", "width_m"):
            if getattr(self, k) is not None:
                v = check_number(k, getattr(self, k), 0.0, 100.0)
                object.__setattr__(self, k, v if v > 0 else None)  # 0 (as TOML writes None): not tested
        for k in ("min_height_ratio", "max_height_ratio", "max_width_ratio"):
            object.__setattr__(self, k, check_number(k, getattr(self, k), 0.0, 100.0))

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
            vals = np.arange(int(CHANNEL_RANGE[c]))
            inside = (vals >= lo) & (vals <= hi) if lo <= hi else (vals >= lo) | (vals <= hi)
            counts = np.bincount((vals[inside] * bins) // int(CHANNEL_RANGE[c]), minlength=bins)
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
        except FieldError as e:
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
            out.extend(f"{k} = {fmt(0.0 if getattr(self, k) is None else getattr(self, k))}" for k in keys)
        return "\n".join(out) + "\n"

    def comparison_reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(channel weights normalised to sum 1, the reference histogram smoothed as
        :func:`~naoslam.vision.features.compare_features` compares it), read-only.

        The same for every candidate compared with this profile: computed once and kept (in the
        instance's ``__dict__``, not a field: eq, repr and replace ignore it; a replaced copy,
        such as a frame's exposure-adapted profile, computes its own).
        """
        ref = self.__dict__.get("_comparison_reference")
        if ref is None:
            w = self.channel_weights / self.channel_weights.sum()
            hist = smooth_histogram(self.hist_ref)
            w.setflags(write=False)
            hist.setflags(write=False)
            ref = (w, hist)
            object.__setattr__(self, "_comparison_reference", ref)
        return ref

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
        "size": ("height_m", "width_m", "min_height_ratio", "max_height_ratio", "max_width_ratio"),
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

