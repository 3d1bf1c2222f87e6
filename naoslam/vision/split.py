"""Splitting a rejected region into vertical parts (an addition to the paper's pipeline).

An upright landmark merged in the image with a lying green object in front of
its foot, or with a sphere beside it, fails the shape tests as a whole: the
paper's pipeline has no answer to merged regions. :func:`split_vertical`
keeps the columns of a region whose runs are long enough, and
:func:`part_accepted` is the one rule for a part to be the landmark.
"""
from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from .config import RecognizerConfig
from .detection import Verdict, shape_verdict
from .features import ShapeFeatures, shape_features
from .profile import LandmarkProfile

__all__ = ["region_mask", "split_vertical", "vertical_parts", "vertical_opening", "opening_parts", "part_tests",
           "part_accepted", "landmark_shaped", "column_spans", "step_jumps", "step_cuts", "split_at_steps"]


def region_mask(contour: np.ndarray, bbox) -> np.ndarray:
    """The filled region of `contour` in its bbox: uint8 (h, w), 255 inside (one drawing for every split of it)."""
    x, y, w, h = bbox
    m = np.zeros((h, w), np.uint8)
    cv2.drawContours(m, [contour], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
    return m


@lru_cache(maxsize=256)
def _line(rows: int, cols: int) -> np.ndarray:
    """A rows × cols structuring element of ones (the same few for every region: made once each)."""
    k = np.ones((rows, cols), np.uint8)
    k.setflags(write=False)
    return k


def split_vertical(contour: np.ndarray, bbox, min_run_frac: float = 0.35, run_px: int | None = None,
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
    run = max(3, int(min_run_frac * bbox[3]) if run_px is None else int(run_px))
    return vertical_parts(region_mask(contour, bbox), bbox, run, erode_px, within)


def vertical_parts(region: np.ndarray, bbox, run_px: int, erode_px: int = 0,
                   within: np.ndarray | None = None) -> list[np.ndarray]:
    """:func:`split_vertical` of a region's filled mask in its `bbox` (:func:`region_mask`, not modified),
    with an opening line of `run_px` (at least 3) px."""
    return opening_parts(vertical_opening(region, run_px, erode_px, within), bbox)


def vertical_opening(region: np.ndarray, run_px: int, erode_px: int = 0,
                     within: np.ndarray | None = None) -> np.ndarray:
    """The mask :func:`vertical_parts` takes the parts of: `region` (a filled mask, not modified) opened
    by a vertical line of `run_px` (at least 3) px, then by a 5 px horizontal one."""
    m = region
    if within is not None:
        m = cv2.bitwise_and(m, within)
    if erode_px > 0:
        m = cv2.erode(m, np.ones((2 * erode_px + 1, 2 * erode_px + 1), np.uint8))
    opened = cv2.morphologyEx(m, cv2.MORPH_OPEN, _line(max(3, int(run_px)), 1))
    # A narrow horizontal opening then cuts the one- or two-pixel bridges the first one leaves.
    return cv2.morphologyEx(opened, cv2.MORPH_OPEN, _line(1, 5))


def opening_parts(opened: np.ndarray, bbox) -> list[np.ndarray]:
    """The parts (external contours, in frame coordinates) of an opened region mask in its `bbox`."""
    parts, _ = cv2.findContours(opened, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(bbox[0], bbox[1]))
    return list(parts)


def part_tests(part_bbox, shape: ShapeFeatures, region_bbox, p: LandmarkProfile,
               cfg: RecognizerConfig) -> dict[str, tuple[float, float, bool]]:
    """The split's own tests of one part: ``{name: (quantity, limit, lower)}``.

    `lower`: the test is ``quantity >= limit`` (else ``<=``). The landmark is
    the part spanning the region's height (``split_min_height``); shorter parts
    are the remains of the lying or round objects it merged with. A part nearly
    as wide as the region is no separate object but the core of a round one
    (``split_max_width``); a part must also be clearly upright
    (``split_part_elongation`` times the profile's ``min_elongation``) and
    clearly rectangular (``split_part_extent`` times its ``min_extent``): the
    opening keeps a landmark's columns whole, a near rectangle, where the core
    of one tapering object (a plant between its leaves) keeps the outline the
    opening carved. `shape` is the part's :class:`~naoslam.vision.features.ShapeFeatures`.
    """
    (_, _, pw, ph), (_, _, rw, rh) = part_bbox, region_bbox
    return {"part height": (ph / rh, cfg.split_min_height, True),
            "part width": (pw / rw, cfg.split_max_width, False),
            "part nu02/nu20": (shape.elongation, cfg.split_part_elongation * p.min_elongation, True),
            "part extent": (shape.extent, cfg.split_part_extent * p.min_extent, True)}


def part_accepted(part_bbox, shape: ShapeFeatures, region_bbox, p: LandmarkProfile, cfg: RecognizerConfig) -> bool:
    """Whether a part passing the landmark's own tests also passes the split's (:func:`part_tests`)."""
    (_, _, pw, ph), (_, _, rw, rh) = part_bbox, region_bbox
    # The same limits as part_tests, compared as products (no division at a limit).
    return (ph >= cfg.split_min_height * rh and pw <= cfg.split_max_width * rw
            and shape.elongation >= cfg.split_part_elongation * p.min_elongation
            and shape.extent >= cfg.split_part_extent * p.min_extent)


def landmark_shaped(parts, region_bbox, p: LandmarkProfile, cfg: RecognizerConfig, min_area: float,
                    w: int, h: int) -> int:
    """How many split parts pass the shape tests and the split's own (colour aside)."""
    out = 0
    for c in parts:
        m = cv2.moments(c)
        if m["m00"] < min_area:
            continue
        shape = shape_features(c, m)
        if (shape_verdict(shape, m["m00"] / (w * h), p)[0] is Verdict.LANDMARK
                and part_accepted(cv2.boundingRect(c), shape, region_bbox, p, cfg)):
            out += 1
    return out


def column_spans(contour: np.ndarray, bbox) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The filled region's mask in its bbox, and per column its top and bottom row [px, in the bbox]."""
    h = bbox[3]
    m = region_mask(contour, bbox)
    on = m > 0
    any_on = on.any(axis=0)
    top = np.where(any_on, on.argmax(axis=0), h).astype(np.float64)
    bottom = np.where(any_on, h - 1 - on[::-1].argmax(axis=0), -1).astype(np.float64)
    return m, top, bottom


def step_jumps(top: np.ndarray, bottom: np.ndarray, k: int = 3) -> np.ndarray:
    """Per column c, the nested jump of a region's span there [px]: ``min(|Δtop|, |Δbottom|)``, 0 if not nested.

    The jump compares the medians of the `k` columns on either side of c (a
    blurred edge spreads over a few columns). Nested: one side's span holds
    the other's (going into the far side, the top moves down and the bottom
    up), as when a landmark is seen beside a nearer one, whose foot is lower
    and top higher in the image. A ball or a box in front of a landmark's foot
    moves only the bottom; a taller object behind moves top and bottom the
    same way: neither is a nested step.

    Columns within ``2k`` of the region's sides get no jump (the rim). Where
    the frame cuts both sides' tops (or bottoms) there is no nested step: the
    bottom's jump alone is also what an occluder in front of a landmark's foot
    makes, so such a pair stays one region.
    """
    w = top.size
    jumps = np.zeros(w)
    # Not within 2k columns of the region's sides: its rounded rim narrows it there (a nested
    # "step" of a few columns), and a part narrower than that is no landmark's.
    c = np.arange(2 * k, w - 2 * k + 1)
    if c.size == 0:
        return jumps
    # med[i]: the median of columns i .. i+k-1; the left window of column c starts at c-k, the right at c.
    mt, mb = _window_medians(top, k), _window_medians(bottom, k)
    tl, tr, bl, br = mt[c - k], mt[c], mb[c - k], mb[c]
    dt, db = tr - tl, br - bl
    jumps[c] = np.where(dt * db < 0, np.minimum(np.abs(dt), np.abs(db)), 0.0)
    return jumps


def _window_medians(a: np.ndarray, k: int) -> np.ndarray:
    """``np.median`` of each window ``a[i:i + k]`` (i = 0 .. n−k), the same values: the middle one of the
    sorted window, or the mean of the two middle ones for an even `k` (sorting k rows of n−k+1, not
    n−k+1 windows of k one by one)."""
    n = a.size - k + 1
    s = np.sort(np.stack([a[i:i + n] for i in range(k)]), axis=0)
    return s[k // 2] if k % 2 else (s[k // 2 - 1] + s[k // 2]) / 2.0


def step_cuts(jumps: np.ndarray, min_jump: float) -> list[int]:
    """The columns to cut: every column whose jump is at least `min_jump`.

    A step's run of such columns straddles the boundary (the median windows
    see it from a few columns away): cutting the whole run leaves neither side
    a column of the other.
    """
    return [int(c) for c in np.nonzero(jumps >= min_jump)[0]]


def split_at_steps(contour: np.ndarray, bbox, cfg: RecognizerConfig) -> tuple[list[np.ndarray], float]:
    """Parts of a region cut at its nested steps (:func:`step_jumps`), [] when it has none; and how near
    a step comes to the threshold [px] (the smallest ``|jump − threshold|`` of each run of jumping
    columns' largest jump, inf when none).

    The threshold is ``max(step_min_px, step_frac · height)`` (an extension of
    the paper's pipeline, which has no answer to merged regions).
    """
    x, y, w, h = bbox
    m, top, bottom = column_spans(contour, bbox)
    thr = max(cfg.step_min_px, cfg.step_frac * h)
    jumps = step_jumps(top, bottom)
    # Whether a cut exists depends on each run of jumping columns' largest jump (the flanks of a
    # blurred step only widen its cut by a column, which moves the parts' figures, tested as theirs).
    on = np.zeros(jumps.size + 1, np.int8)
    on[1:] = jumps > 0
    starts = np.flatnonzero(np.diff(on) == 1)
    # Each run's largest jump: the maximum from its start to the next run's (the columns between
    # runs have no jump, 0, and every jump in a run is above it).
    peaks = np.maximum.reduceat(jumps, starts) if starts.size else starts
    nearest = float(np.min(np.abs(peaks - thr))) if peaks.size else float("inf")
    cuts = step_cuts(jumps, thr)
    if not cuts:
        return [], nearest
    for c in cuts:
        m[:, c] = 0
    parts, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x, y))
    return (list(parts) if len(parts) > 1 else []), nearest
