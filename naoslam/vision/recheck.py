"""Keeping the reduced pipeline's decisions those of the full-resolution reference.

The reduced mask's rim is about one reduced pixel off the full-resolution
one, which moves a candidate's figures by a few per cent (more for a thin
one), so a candidate right at a limit could be decided otherwise. Each
candidate's decision is therefore classed (:func:`robustness`): every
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
(a bridge the wider rim may have made, :func:`maybe_merged`), is re-decided by
the reference steps 1–7 run inside its bounding box (:func:`recheck`), padded
beyond mean-shift's reach and snapped to mean-shift's pyramid grid; every
region of the two masks' union holding such a candidate must lie in the box's
exact part (else the box grows), and all the reduced pipeline's candidates in
it are replaced by the reference's. So a marginal decision, and its centroid
and figures, are the reference's (up to OpenCV's mean-shift working in float
image coordinates, which can move an isolated pixel of a box by one colour
unit). The margin shrinks with a candidate's size (:func:`margin`): a rim
offset moves a large region's figures less.
"""
from __future__ import annotations

import functools
import logging
import math
from dataclasses import replace
from enum import Enum

import cv2
import numpy as np

from .config import RecognizerConfig
from .detection import Detection, Verdict
from .profile import LandmarkProfile
from .segmentation import binary_median, segment, threshold_hsv
from .split import part_tests, region_mask

__all__ = ["Robustness", "robustness", "part_robustness", "maybe_merged", "raw_apart", "opened", "thin_ends", "recheck", "band",
           "margin", "rim_unit", "held_boxes"]

log = logging.getLogger(__name__)


class Robustness(Enum):
    """Whether a reduced-pipeline decision can differ from the reference's (:func:`robustness`)."""

    #: No tested quantity within the margin can change it.
    ROBUST = "robust"
    #: A quantity is within the margin of its limit: re-decide with the reference steps.
    MARGINAL = "marginal"
    #: Clearly rejected as a whole; its split parts decide.
    SPLIT = "split"
    #: Rejected by the ground prior with every part of it, at every probed rim: whatever its shape tests
    #: and whatever regions the full-resolution mask makes of it, no landmark
    #: (:func:`naoslam.vision.ground.parts_rejected`). Its verdict's reason is the fast pipeline's.
    SETTLED = "settled"


def recheck_pad(cfg: RecognizerConfig) -> int:
    """Padding [px] of a re-decision box: twice mean-shift's window at its coarsest level.

    A pixel's full-resolution mean-shift result depended on pixels at most
    15 px away on the labelled sets (``sp`` = 8, ``maxLevel`` = 1); the pad
    (32 px there) is twice that.
    """
    return 2 * int(math.ceil(cfg.spatial_radius_px)) * 2**cfg.meanshift_max_level


def merge_boxes(boxes, align: int, w: int, h: int) -> list[tuple[int, int, int, int]]:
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


def region_labels(bgr, mask, box, profile: LandmarkProfile, ref_cfg: RecognizerConfig, exclude=None):
    """The reference mask in `box` and the 8-connected regions of its union with the fast `mask`."""
    x0, y0, x1, y1 = box
    excl = None if exclude is None else np.ascontiguousarray(exclude[y0:y1, x0:x1])
    ref, _, _ = segment(np.ascontiguousarray(bgr[y0:y1, x0:x1]), profile, ref_cfg, excl)
    union = cv2.bitwise_or(ref, mask[y0:y1, x0:x1])
    _, labels, stats, _ = cv2.connectedComponentsWithStats(union, connectivity=8)
    return ref, labels, stats


def seed_labels(entries, marginal, box, labels) -> set:
    """Labels of the union regions holding a marginal candidate inside `box`."""
    x0, y0, x1, y1 = box
    seeds = set()
    for i in marginal:
        px, py = (int(t) for t in entries[i][0][0, 0])
        if x0 <= px < x1 and y0 <= py < y1:
            seeds.add(int(labels[py - y0, px - x0]))
    seeds.discard(0)
    return seeds


def held_boxes(entries, box, labels, lab) -> list[tuple[int, int, int, int]]:
    """Boxes (x0, y0, x1, y1) of the fast candidates whose region is part of union region `lab` in `box`.

    The union of the two masks holds every fast region whole, so a fast
    candidate with one contour point in the region is in it entirely.
    """
    x0, y0, x1, y1 = box
    out = []
    for c, _, _ in entries:
        pts = c[:, 0, :]
        inside = (pts[:, 0] >= x0) & (pts[:, 0] < x1) & (pts[:, 1] >= y0) & (pts[:, 1] < y1)
        if inside.any():
            q = pts[inside]
            if np.any(labels[q[:, 1] - y0, q[:, 0] - x0] == lab):
                bx, by, bw, bh = cv2.boundingRect(c)
                out.append((bx, by, bx + bw, by + bh))
    return out


def band(q: float, limit: float, lower: bool, m: float) -> int:
    """+1 when `q` passes its `limit` by more than the relative margin `m`, -1 when it fails by more, else 0.

    `lower`: the test is ``q >= limit`` (else ``q <= limit``).
    """
    if lower and limit <= 0:
        return 1
    if math.isinf(q):
        return 1 if lower else -1
    r = q / limit - 1.0 if lower else 1.0 - q / limit
    return 1 if r > m else (-1 if r < -m else 0)


def rim_unit(level: int, cfg: RecognizerConfig) -> int:
    """The unit [px] of the fast mask's rim uncertainty: a pixel of its pyramid `level`, at least 2 px without
    mean-shift.

    Every margin of the re-decision is scaled by it (the rim offset
    ``recheck_rim_px`` units, the side border's uncertainty, the bridges
    :func:`maybe_merged` opens). Thresholding the raw image puts the rim
    within 1–3 px of full-resolution mean-shift's (the 99th percentile of its
    bounding-box sides' offsets, labelled sets), as level-1 mean-shift did:
    its margins stay those of level 1.
    """
    unit = 2**level
    return unit if cfg.meanshift else max(unit, 2)


def margin(d: Detection, m: float, cfg: RecognizerConfig, edge_px: int) -> float:
    """A candidate's relative margin: `m`, or less for a large candidate.

    An offset of the mask's rim by δ px moves an area-based figure by about
    δ · perimeter / area (the perimeter from area/perimeter²); on the labelled
    sets the two pipelines' figures differed by at most 4.3 px of such an
    offset (nu02/nu20; area 3.7, extent 2.2), δ = ``recheck_rim_px`` reduced
    pixels (2.5, so 5 px at level 1) covers them.
    """
    rim = cfg.recheck_rim_px * edge_px / math.sqrt(max(d.area_px * d.shape.compactness, 1e-12))
    return min(m, rim)


def robustness(d: Detection, w: int, h: int, p: LandmarkProfile, cfg: RecognizerConfig, m: float,
               edge_px: int, ground=None, contour: np.ndarray | None = None) -> tuple["Robustness", str]:
    """Whether a candidate's decision can differ from the full-resolution pipeline's: ``(verdict, why)``.

    Every tested quantity is compared with its limit with the relative margin
    `m` (``recheck_margin``): it clearly passes, clearly fails, or is
    marginal. The decision is robust (``ROBUST``) when all clearly pass, when
    the area clearly fails, or when the shape tests pass and the colour score
    clearly fails. A clear failure of another shape test rejects the
    candidate whatever the others, but its split parts are then decided
    (``SPLIT``: see :func:`part_robustness`). Touching a side border is
    uncertain within `edge_px` (a reduced pixel) of it. The ground-plane
    prior (a :class:`~naoslam.vision.ground.GroundPrior`, None when it does
    not apply) is probed with the box's top and foot moved by the rim offset
    and (given the candidate's `contour`) to where the region's thin parts end
    (:func:`thin_ends`): when it rejects the candidate and every part of it at
    every probe, the decision is settled (``SETTLED``, the shape tests
    aside); when its verdict changes between probes it is marginal.
    Otherwise the verdict is ``MARGINAL`` and `why` names the first marginal
    quantity.
    """
    s = d.shape
    a = d.area_px / float(w * h)
    m = margin(d, m, cfg, edge_px)
    area = min(band(a, p.min_area_frac, True, m), band(a, p.max_area_frac, False, m))
    if area < 0:
        return Robustness.ROBUST, ""
    if ground is not None:
        delta = cfg.recheck_rim_px * edge_px
        rim_probes = [(dt, df) for dt in (-delta, 0.0, delta) for df in (-delta, 0.0, delta)]

        @functools.cache
        def probes() -> list[tuple[float, float]]:
            # The rim probes and, given the contour, those at its thin parts' ends: an opening
            # (a region mask and a morphology pass), computed only when a verdict needs it.
            if contour is None:
                return rim_probes
            # A rim offset of delta on each side takes away parts up to 2·delta wide.
            dt, df = thin_ends(contour, d.bbox, 2 * int(math.ceil(delta)) + 1)
            dts, dfs = {-delta, 0.0, delta, dt}, {-delta, 0.0, delta, df}
            return [(a, b) for a in dts for b in dfs]

        # GroundPrior memoises its answers: the rim probes are not computed again in probes().
        if (all(ground.parts_rejected(dt, df) for dt, df in rim_probes)
                and all(ground.parts_rejected(dt, df) for dt, df in probes())):
            return Robustness.SETTLED, ""
    tests = {
        "area/perimeter²": min(band(s.compactness, p.min_compactness, True, m),
                               band(s.compactness, p.max_compactness, False, m)),
        "nu02/nu20": band(s.elongation, p.min_elongation, True, m),
        "extent": band(s.extent, p.min_extent, True, m),
    }
    x, bw = d.bbox[0], d.bbox[2]
    if x <= edge_px or x + bw >= w - edge_px:
        touching = x <= 0 or x + bw >= w
        if cfg.reject_side_border:
            side = -1 if touching else 0
        else:
            side = band(s.elongation, cfg.side_border_min_elongation, True, m)
            if not touching and side < 1:
                side = 0
        tests["side border"] = side
    if any(v < 0 for v in tests.values()):
        # Rejected; its parts decide, unless the area, tested first, may reject it unsplit.
        return (Robustness.MARGINAL, "area") if area == 0 else (Robustness.SPLIT, "")
    weak = (["area"] if area == 0 else []) + [k for k, v in tests.items() if v == 0]
    if weak:
        return Robustness.MARGINAL, weak[0]
    if ground is not None:
        verdicts = {ground(dt, df) for dt, df in probes()}
        if len(verdicts) > 1:
            return Robustness.MARGINAL, "ground"
        if verdicts != {Verdict.LANDMARK}:
            return Robustness.ROBUST, ""  # clearly not standing on the floor as a landmark: colour aside
    if band(d.score, p.min_score, True, m) == 0:
        return Robustness.MARGINAL, "colour score"
    return Robustness.ROBUST, ""


def part_robustness(contour: np.ndarray, pd: Detection, region: Detection, w: int, h: int, p: LandmarkProfile,
                     cfg: RecognizerConfig, m: float, edge_px: int, ground=None) -> str:
    """What makes a split part's decision marginal ("" when nothing).

    A part clearly failing the split's own tests (as tall as the region, not
    as wide, clearly upright) is no landmark whatever its other figures; else
    its own tests (:func:`robustness`), then the split's, decide.
    """
    # A ratio of two extents moves by about δ/a + δ/b for a rim offset δ.
    rim = cfg.recheck_rim_px * edge_px
    (_, _, pw, ph), (_, _, rw, rh) = pd.bbox, region.bbox
    area_based = margin(pd, m, cfg, edge_px)  # the part's moments and extent move with its rim as a region's do
    margins = {"part height": min(m, rim * (1.0 / ph + 1.0 / rh)), "part width": min(m, rim * (1.0 / pw + 1.0 / rw)),
               "part nu02/nu20": area_based, "part extent": area_based}
    bands = {k: band(q, lim, lower, margins[k])
             for k, (q, lim, lower) in part_tests(pd.bbox, pd.shape, region.bbox, p, cfg).items()}
    if any(v < 0 for v in bands.values()):
        return ""
    verdict, why = robustness(pd, w, h, p, cfg, m, edge_px, ground, contour)
    if verdict is Robustness.SETTLED:
        return ""
    if verdict is Robustness.MARGINAL:
        return why
    if verdict is Robustness.SPLIT or not pd.is_landmark:
        # Clearly rejected (parts are not split again), unless the opening left a bridge
        # that the full-resolution mask, a little narrower, does not have.
        if not pd.verdict.is_area and maybe_merged(contour, pd.bbox, 2 * edge_px + 1,
                                                   (1.0 - m) * p.min_area_frac * w * h):
            return "possibly merged"
        return ""
    return next((k for k, v in bands.items() if v == 0), "")


def opened(contour: np.ndarray, bbox, k: int) -> np.ndarray:
    """The region of `contour` (filled, in its bounding box `bbox`) under a k×k opening: without its parts
    narrower than `k` px."""
    m = region_mask(contour, bbox)
    # Outside the box is outside the region (OpenCV's default border would let the erosion keep
    # every part that touches the box, and the region touches all four of its sides).
    return cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((k, k), np.uint8), borderType=cv2.BORDER_CONSTANT,
                            borderValue=0)


def thin_ends(contour: np.ndarray, bbox, k: int) -> tuple[float, float]:
    """How far [px] the region's top and foot move (down positive) when its parts narrower than `k` px go.

    A thin part (a sliver of a landmark beside an occluder, a stalk) may be
    joined to the region in one mask and apart, or gone, in the other: at
    level 1 the reduced mask kept 11 px of a landmark's 4 px wide sliver below
    a box hiding its foot that the full-resolution mask had cut off, and the
    ground prior's foot moved with it (a 7×7 opening removes that sliver). ``(0, 0)`` when the opening leaves
    nothing (the whole region is thin).
    """
    rows = np.flatnonzero(opened(contour, bbox, k).any(axis=1))
    if rows.size == 0:
        return 0.0, 0.0
    return float(rows[0]), float(rows[-1] + 1 - bbox[3])


def raw_apart(contour: np.ndarray, bbox, hsv: np.ndarray, profile: LandmarkProfile, cfg: RecognizerConfig,
              min_px: float) -> bool:
    """Whether the region's own full-resolution pixels, thresholded and median-filtered as in steps 2–3 but
    not smoothed, fall into two parts of at least `min_px`.

    The reduced image's smoothing mixes two green objects' colours across a
    narrow dark seam between them (a landmark standing on a ball, two
    landmarks side by side), which the full-resolution pipeline keeps: its
    mask has two regions where the reduced one has one, and each is decided
    on its own. The raw pixels keep the seam; when they part the region into
    two candidate-sized pieces the decision is re-decided.

    The recogniser probes it only when its mask was thresholded from a
    smoothed image (mean-shift, a reduced level). At level 0 without
    mean-shift the mask is this very threshold (less the floor's colour,
    before the same median), so a region is one connected piece of it but
    for the box border's median: the probe returned False on all 1,275
    clear decisions of five labelled sets, 0.3 ms a landmark.
    """
    x, y, bw, bh = bbox
    region = region_mask(contour, bbox)
    raw = threshold_hsv(np.ascontiguousarray(hsv[y:y + bh, x:x + bw]), profile)
    if cfg.median_ksize > 1:
        raw = binary_median(raw, cfg.median_ksize)
    _, _, stats, _ = cv2.connectedComponentsWithStats(cv2.bitwise_and(raw, region), connectivity=8)
    return int(np.count_nonzero(stats[1:, cv2.CC_STAT_AREA] >= min_px)) >= 2


def maybe_merged(contour: np.ndarray, bbox, k: int, min_px: float) -> bool:
    """Whether a region falls apart into two of at least `min_px` under a k×k opening.

    The reduced pipeline's mask is about a reduced pixel wider than the
    full-resolution one, so a bridge narrower than `k` px may be absent there:
    the full-resolution pipeline may see two candidates (and a landmark) where
    the reduced one sees one.
    """
    _, _, stats, _ = cv2.connectedComponentsWithStats(opened(contour, bbox, k), connectivity=8)
    return int(np.count_nonzero(stats[1:, cv2.CC_STAT_AREA] >= min_px)) >= 2


def recheck(bgr, mask, entries, profile: LandmarkProfile, cfg: RecognizerConfig, decide, exclude=None) -> list:
    """`entries` with the marginal candidates' decisions replaced by the reference pipeline's.

    `entries` are the recogniser's ``(contour, [(contour, Detection)], why)``
    per candidate (`why` non-empty: marginal); ``decide(contours)`` makes
    entries of the reference's contours, decided without margins.

    The reference steps 1–3 run in boxes around the marginal candidates,
    padded by more than mean-shift's reach; every region of the union of
    the two masks that holds a marginal candidate must lie inside its
    box's exact part (else the box grows), and all the fast candidates in
    such a region are replaced by all the reference's.
    """
    h, w = bgr.shape[:2]
    ref_cfg = replace(cfg, pyramid_level=0, roi=False, meanshift=True)
    # pyrMeanShiftFiltering's internal pyramid: boxes on a 2^(maxLevel+1) grid keep its
    # samples those of the whole frame.
    align = 2 ** (cfg.meanshift_max_level + 1)
    pad = recheck_pad(cfg)
    marginal = [i for i, (_, _, why) in enumerate(entries) if why]
    boxes = []
    for i in marginal:
        x, y, bw, bh = cv2.boundingRect(entries[i][0])
        boxes.append((x - pad, y - pad, x + bw + pad, y + bh + pad))
    refs: dict = {}
    for _ in range(8):
        boxes = merge_boxes(boxes, align, w, h)
        if sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in boxes) > cfg.recheck_full_frac * w * h:
            boxes = [(0, 0, w, h)]
        grown, done = [], True
        for b in boxes:
            if b not in refs:
                refs[b] = region_labels(bgr, mask, b, profile, ref_cfg, exclude)
            ref, labels, stats = refs[b]
            x0, y0, x1, y1 = b
            vx0, vy0 = (x0 + pad if x0 > 0 else 0), (y0 + pad if y0 > 0 else 0)
            vx1, vy1 = (x1 - pad if x1 < w else w), (y1 - pad if y1 < h else h)
            nb = list(b)
            for lab in seed_labels(entries, marginal, b, labels):
                sx, sy, sw, sh = (int(t) for t in stats[lab, :4])
                sx, sy = sx + x0, sy + y0
                if sx < vx0 or sy < vy0 or sx + sw > vx1 or sy + sh > vy1:
                    # The region leaves the box's exact part: take in all of it that is known,
                    # the whole of every fast candidate it holds (the box would otherwise grow by
                    # a pad at a time along a large region, each step a reference run).
                    for fx0, fy0, fx1, fy1 in [(sx, sy, sx + sw, sy + sh)] + held_boxes(entries, b, labels, lab):
                        nb = [min(nb[0], fx0 - pad), min(nb[1], fy0 - pad), max(nb[2], fx1 + pad),
                              max(nb[3], fy1 + pad)]
                    done = False
            grown.append(tuple(nb))
        if done:
            break
        boxes = grown
    else:
        boxes = [(0, 0, w, h)]
        refs[boxes[0]] = region_labels(bgr, mask, boxes[0], profile, ref_cfg, exclude)
    replaced, added = set(), []
    for b in boxes:
        ref, labels, _ = refs[b]
        x0, y0, x1, y1 = b
        seeds = seed_labels(entries, marginal, b, labels)
        for i, (c, _, _) in enumerate(entries):
            px, py = (int(t) for t in c[0, 0])
            if x0 <= px < x1 and y0 <= py < y1 and labels[py - y0, px - x0] in seeds:
                replaced.add(i)
        rc, _ = cv2.findContours(ref, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x0, y0))
        rc = [c for c in rc if labels[int(c[0, 0, 1]) - y0, int(c[0, 0, 0]) - x0] in seeds]
        added.extend(decide(rc))
        log.debug("re-decided %d candidates in %s with the reference steps: %d candidates",
                  sum(1 for i in replaced), b, len(rc))
    return [e for i, e in enumerate(entries) if i not in replaced] + added

