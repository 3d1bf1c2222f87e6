"""The recogniser: the paper's §3.1 pipeline on one frame, steps 4–7 and the decision.

Steps 1–3 are :func:`naoslam.vision.segmentation.segment`; here each external
contour of the mask is a candidate (step 4), tested for its area and
area/perimeter², its uprightness and rectangularity (step 5), located by its
centroid (step 6, Eq. 11–12) and compared in colour with the profile (step 7,
Eq. 9–10). A candidate failing a shape test is tried again split into
vertical parts (:mod:`naoslam.vision.split`), and the reduced pipeline's
marginal decisions are re-decided by the reference steps
(:mod:`naoslam.vision.recheck`).
"""
from __future__ import annotations

import functools
import logging
import math
from dataclasses import replace
from typing import NamedTuple

import cv2
import numpy as np

from ..robot import CameraImage
from .config import RecognizerConfig
from .detection import Detection, Recognition, Verdict, render_debug, shape_verdict
from .exposure import adapt_to_exposure, exposure_v_min
from .features import color_features, compare_features, interior, shape_features
from .frames import as_camera_image
from .ground import GroundPrior, camera_height, floor_exclusion, foot_in_floor, ground_verdict
from .profile import LandmarkProfile, default_profile
from .recheck import Robustness, maybe_merged, part_robustness, raw_apart, recheck, rim_unit, robustness
from .segmentation import binary_median, segment, threshold_hsv, upsample
from .split import landmark_shaped, opening_parts, part_accepted, region_mask, split_at_steps, vertical_opening

__all__ = ["LandmarkRecognizer"]

log = logging.getLogger(__name__)


class _Frame(NamedTuple):
    """What every candidate of one frame is decided with: the image, the floor's exclusion mask (or None),
    the profile with its thresholds for this frame's exposure, and whether the mask was thresholded from a
    smoothed image (mean-shift or a reduced level) rather than the raw pixels."""

    cam: CameraImage
    exclude: np.ndarray | None
    profile: LandmarkProfile
    smoothed: bool = True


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
        # The profile's exposure-adapted copies by V threshold (see _exposure_profile).
        self._adapted: tuple[LandmarkProfile, dict[int, LandmarkProfile]] = (self.profile, {})

    def detect(self, image) -> list[Detection]:
        """Every candidate in `image` (a :class:`CameraImage` or an H×W×3 uint8 BGR array),
        landmark or not, largest first."""
        return list(self.recognize(image).detections)

    def recognize(self, image, debug: bool = False) -> Recognition:
        """:meth:`detect` with the image size and, when `debug`, the mask/segmentation/overlay images."""
        cam = as_camera_image(image)
        bgr = cam.bgr
        h, w = bgr.shape[:2]
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        prof = self._exposure_profile(hsv)
        exclude = None
        if self.config.floor_model and camera_height(cam, self.config) is not None:
            exclude = floor_exclusion(hsv, cam, prof, self.config)
        mask, seg, lvl = segment(bgr, prof, self.config, exclude, hsv)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        min_area = max(self.config.min_candidate_area_px, 1e-9)
        # The fast pipeline (no mean-shift, a pyramid level or ROI boxes) re-decides its marginal candidates.
        fast = lvl > 0 or self.config.roi or not self.config.meanshift
        margin = self.config.recheck_margin if self.config.recheck and fast else None
        frame = _Frame(cam, exclude, prof, smoothed=lvl > 0 or self.config.meanshift)
        entries = self._decide(contours, hsv, frame, min_area, margin, rim_unit(lvl, self.config))
        if margin is not None and any(why for _, _, why in entries):
            entries = recheck(bgr, mask, entries, prof, self.config,
                              lambda rc: self._decide(rc, hsv, frame, min_area, None, 1), exclude)
        dets, kept = [], []
        for _, parts, _ in entries:
            for p, pd in parts:
                dets.append(self._coloured(p, pd, hsv, frame) if self.config.describe_rejected else pd)
                kept.append(p)
        order = sorted(range(len(dets)), key=lambda i: -dets[i].area_px)
        dets = [dets[i] for i in order]
        rec = Recognition(tuple(dets), w, h)
        if debug:
            if lvl > 0:
                seg = upsample(seg, lvl, (w, h))
            rec = replace(rec, mask=mask, segmented=seg, overlay=render_debug(bgr, dets, [kept[i] for i in order]))
        log.debug("%d candidates, %d landmarks", len(dets), sum(d.is_landmark for d in dets))
        return rec

    def _exposure_profile(self, hsv) -> LandmarkProfile:
        """The profile with this frame's V threshold (:func:`~naoslam.vision.exposure.adapt_to_exposure`).

        The copy for each threshold is kept and reused: a frame's exposure estimate costs less than a
        new profile's validation, and a kept copy keeps what it computed once
        (``LandmarkProfile.comparison_reference``).
        """
        base, copies = self._adapted
        if base is not self.profile:  # the profile was replaced: its copies go
            base, copies = self.profile, {}
            self._adapted = (base, copies)
        v_min = exposure_v_min(hsv, base, self.config)
        if v_min == base.v_min:
            return base
        if v_min not in copies:
            copies[v_min] = adapt_to_exposure(hsv, base, self.config)
        return copies[v_min]

    def _decide(self, contours, hsv, frame: "_Frame", min_area, margin, edge_px):
        """Per candidate contour: ``(contour, [(contour, Detection)], why)``.

        The list holds the candidate's detection, or the parts it was split
        into; `why` names the quantity that makes the decision marginal
        (:func:`~naoslam.vision.recheck.robustness`), "" when it is not or `margin` is None.
        """
        h, w = hsv.shape[:2]
        out = []
        for c in contours:
            m = cv2.moments(c)
            if float(m["m00"]) < min_area:
                continue
            # Without its colour when it fails an earlier test (the colour test can only reject):
            # most candidates of a textured floor are specks too small to be a landmark.
            d = self._candidate(c, m, hsv, frame, colour=False)
            verdict, why = Robustness.ROBUST, ""
            if margin is not None:
                d, verdict, why = self._robustness(c, d, hsv, frame, margin, edge_px)
                if verdict is Robustness.MARGINAL:
                    # Re-decided whole by the reference steps (recheck replaces every detection of a
                    # marginal candidate's region): the parts it splits into here would be dropped.
                    out.append((c, [(c, d)], why))
                    continue
            # A settled candidate's parts are rejected as it is: no split of it can keep them.
            settled = verdict is Robustness.SETTLED
            pdets, split_why = None, ""
            if self.config.split_merged and not settled:
                pdets, split_why = self._split(c, d, hsv, frame, min_area, margin, edge_px)
            step_why = ""
            x, _, bw, _ = d.bbox
            # Not a region cut by the frame's side: its span there is the frame's, not an object's.
            if (not pdets and self.config.step_split and not settled and not d.verdict.is_area and x > 0
                    and x + bw < w):
                pdets, step_why = self._step_split(c, d, hsv, frame, min_area, margin, edge_px)
            if pdets:
                log.debug("split a candidate at %s into %d parts", d.bbox, len(pdets))
            if margin is not None and not settled:
                if verdict is Robustness.SPLIT:
                    why = split_why
                why = why or step_why
                if not why and not pdets and not d.verdict.is_area:
                    # A clear decision may be on two regions the reduced mask's wider rim, or its
                    # smoothing across a dark seam, bridged (no smoothing: the mask is the raw threshold,
                    # which raw_apart cannot part).
                    min_px = (1.0 - margin) * frame.profile.min_area_frac * w * h
                    if ((not d.is_landmark and maybe_merged(c, d.bbox, 2 * edge_px + 1, min_px))
                            or (frame.smoothed and raw_apart(c, d.bbox, hsv, frame.profile, self.config, min_px))):
                        why = "possibly merged"
            out.append((c, pdets if pdets else [(c, d)], why))
        return out

    def _split(self, contour, d: Detection, hsv, frame: "_Frame", min_area, margin=None, edge_px=1):
        """Parts of a candidate rejected for its shape, when one of them is the landmark, else None;
        and what makes a part's decision marginal ("" when nothing does or `margin` is None)."""
        if not d.verdict.is_shape:
            return None, ""
        h, w = hsv.shape[:2]
        x, y, bw, bh = d.bbox
        region = region_mask(contour, d.bbox)

        @functools.cache
        def raw() -> np.ndarray:
            # The raw pixels' threshold keeps the thin dark seams (between a ball and the box
            # it sits on) that full-resolution mean-shift keeps and the reduced level blurs away.
            m = threshold_hsv(np.ascontiguousarray(hsv[y:y + bh, x:x + bw]), frame.profile)
            return binary_median(m, self.config.median_ksize) if self.config.median_ksize > 1 else m

        # Ever taller vertical openings: the first that frees a landmark wins.
        for frac in self.config.split_runs:
            run = max(3, int(frac * bh))
            opened = vertical_opening(region, run)
            parts = opening_parts(opened, d.bbox)
            pdets = self._parts(parts, hsv, frame, min_area)
            why = ""
            if margin is not None:
                if self._split_threshold_marginal(region, raw, opened, parts, run, d, hsv, frame, min_area, edge_px):
                    why = "a split threshold"
                for i, (p, pd) in enumerate(pdets):
                    if why:
                        break
                    why = part_robustness(p, pd, d, w, h, frame.profile, self.config, margin, edge_px,
                                          self._ground(frame, pd))
                    if why and pd.features is None:
                        # Marginal without its colour (a NaN score is never a clear pass): decided
                        # again with it. Without a why its colour did not matter.
                        pdets[i] = p, pd = p, self._coloured(p, pd, hsv, frame)
                        why = part_robustness(p, pd, d, w, h, frame.profile, self.config, margin, edge_px,
                                              self._ground(frame, pd))
            # A part that passes its own tests is the landmark only if it passes the split's too.
            pdets = [(p, pd if not pd.is_landmark or part_accepted(pd.bbox, pd.shape, d.bbox,
                                                                    frame.profile, self.config)
                      else replace(pd, verdict=Verdict.SPLIT_PART, reason=f"a part of a region split at {d.bbox}"))
                     for p, pd in pdets]
            found = any(pd.is_landmark for _, pd in pdets)
            if why:
                return (self._all_coloured(pdets, hsv, frame) if found else None), f"split part: {why}"
            if found:
                return self._all_coloured(pdets, hsv, frame), ""
        return None, ""

    def _parts(self, parts, hsv, frame: "_Frame", min_area) -> list:
        """``[(contour, Detection)]`` of a split's parts of at least `min_area`, decided without their
        colour where it cannot change their verdict (:meth:`_candidate`): most parts of most splits are
        dropped, their colour features unused; the kept ones get theirs (:meth:`_all_coloured`)."""
        return [(p, self._candidate(p, pm, hsv, frame, colour=False)) for p, pm in ((p, cv2.moments(p)) for p in parts)
                if pm["m00"] >= min_area]

    def _coloured(self, contour, d: Detection, hsv, frame: "_Frame") -> Detection:
        """`d` of a part with its colour features and score (itself when it has them)."""
        return d if d.features is not None else self._candidate(contour, cv2.moments(contour), hsv, frame)

    def _all_coloured(self, pdets, hsv, frame: "_Frame") -> list:
        return [(p, self._coloured(p, pd, hsv, frame)) for p, pd in pdets]

    def _split_threshold_marginal(self, region, raw, opened, parts, run: int, d: Detection, hsv, frame: "_Frame",
                                  min_area, edge_px) -> bool:
        """Whether the split of `region` (:func:`~naoslam.vision.split.region_mask` of `d`) by a `run` px line
        (the mask `opened`) into `parts` is marginal; ``raw()`` gives the raw pixels' threshold in `d`'s box.

        The split's own thresholds (the line's length, the bridges the narrow opening cuts) meet a mask a
        rim offset wider than the full-resolution one: the split is marginal when a longer or shorter line,
        or a thinner region, or the region restricted to the raw pixels' threshold, changes how many parts
        have a landmark's shape. The variants are tried until one does (the answer is then known); a
        variant whose opened mask is the split's own has its parts, so its count.
        """
        h, w = hsv.shape[:2]
        cfg = self.config
        n = landmark_shaped(parts, d.bbox, frame.profile, cfg, min_area, w, h)

        def differs(o: np.ndarray) -> bool:
            return not np.array_equal(o, opened) and landmark_shaped(
                opening_parts(o, d.bbox), d.bbox, frame.profile, cfg, min_area, w, h) != n

        def restricted() -> np.ndarray:
            m = cv2.bitwise_and(region, raw())
            # A raw threshold covering the whole region leaves it as it is: the split's own opening.
            return opened if np.array_equal(m, region) else vertical_opening(m, run)

        delta = int(math.ceil(cfg.recheck_rim_px * edge_px))
        variants = (lambda: vertical_opening(region, max(3, run - delta)),
                    lambda: vertical_opening(region, run + delta),
                    lambda: vertical_opening(region, run, erode_px=1),
                    lambda: vertical_opening(region, run, erode_px=2),
                    restricted)
        return any(differs(v()) for v in variants)

    def _step_split(self, contour, d: Detection, hsv, frame: "_Frame", min_area, margin=None, edge_px=1):
        """Parts of a candidate cut at its nested steps (:func:`naoslam.vision.split.split_at_steps`) when one
        of them is the landmark, else None; and what makes the cut marginal ("" when nothing or `margin` is None)."""
        h, w = hsv.shape[:2]
        parts, nearest = split_at_steps(contour, d.bbox, self.config)
        why = ""
        if margin is not None and nearest <= self.config.recheck_rim_px * edge_px:
            why = "a step's jump"
        if not parts:
            return None, why
        pdets = self._parts(parts, hsv, frame, min_area)
        if margin is not None:
            for i, (p, pd) in enumerate(pdets):
                pd, verdict, pwhy = self._robustness(p, pd, hsv, frame, margin, edge_px)
                pdets[i] = p, pd
                why = why or (pwhy if verdict is Robustness.MARGINAL else "")
        # The cut explains the region only as landmarks side by side: two of its parts are, or every
        # part of a landmark's size is one (a plant or a bush cut into strips is not: it stays one
        # rejected region). The other parts (slivers of the rim) keep their own verdicts.
        min_px = frame.profile.min_area_frac * w * h
        big = [pd for _, pd in pdets if pd.area_px >= min_px]
        found = sum(pd.is_landmark for _, pd in pdets)
        # Which rejected parts are landmark-sized matters only when fewer than two parts are landmarks
        # (a landmark part near the area limit is marginal by its own robustness above).
        if margin is not None and found < 2 and any(abs(pd.area_px / min_px - 1.0) <= margin
                                                    for _, pd in pdets if not pd.is_landmark):
            why = why or "a step part's area"
        if not (found >= 2 or (big and all(pd.is_landmark for pd in big))):
            return None, why and f"step part: {why}"
        return self._all_coloured(pdets, hsv, frame), why and f"step part: {why}"

    def _robustness(self, contour, d: Detection, hsv, frame: "_Frame", margin, edge_px):
        """``(d, verdict, why)`` of :func:`~naoslam.vision.recheck.robustness` on a candidate or part; one found
        marginal without its colour (a NaN score is never a clear pass) is classed again with it, and `d` is
        then the coloured detection. The ground prior (its memoised probes) serves both."""
        h, w = hsv.shape[:2]
        ground = self._ground(frame, d)
        verdict, why = robustness(d, w, h, frame.profile, self.config, margin, edge_px, ground, contour)
        if verdict is Robustness.MARGINAL and d.features is None:
            d = self._coloured(contour, d, hsv, frame)
            verdict, why = robustness(d, w, h, frame.profile, self.config, margin, edge_px, ground, contour)
        return d, verdict, why

    def _ground(self, frame: "_Frame", d: Detection):
        """The ground-plane prior of `d` (a :class:`~naoslam.vision.ground.GroundPrior`), or None when it does not apply."""
        z_c = camera_height(frame.cam, self.config) if self.config.ground_prior else None
        if z_c is None:
            return None
        return GroundPrior(frame.cam, d.bbox, d.centroid_px[0], d.angular_width_rad, z_c, frame.profile, self.config,
                           foot_in_floor(frame.exclude, d.bbox))

    def _candidate(self, contour, m, hsv, frame: "_Frame", colour: bool = True) -> Detection:
        """The detection of one contour (with its moments `m`): steps 4–7 and the additions' tests.

        The colour comparison is the last test (it can only reject a candidate that passed the
        others): with `colour` False, a candidate that failed an earlier one gets no colour features
        (``features`` None, ``score`` NaN), its verdict being the same with them.
        """
        cam = frame.cam
        h, w = hsv.shape[:2]
        area = float(m["m00"])
        u, v = m["m10"] / area, m["m01"] / area  # Eq. 11, Eq. 12
        x, y, bw, bh = (int(t) for t in cv2.boundingRect(contour))
        shape = shape_features(contour, m)
        verdict, reason = shape_verdict(shape, area / (w * h), frame.profile)
        r = cam.pixel_ray_robot(u, v)
        bearing = math.atan2(r[1], r[0])
        left, right = cam.pixel_ray_robot(float(x), v), cam.pixel_ray_robot(float(x + bw), v)
        width = math.acos(min(1.0, max(-1.0, float(left @ right))))
        z_c = camera_height(cam, self.config) if self.config.ground_prior else None
        if verdict is Verdict.LANDMARK and z_c is not None:
            verdict, reason = ground_verdict(cam, (x, y, bw, bh), float(u), width, z_c, frame.profile, self.config,
                                             foot_hidden=foot_in_floor(frame.exclude, (x, y, bw, bh)))
        if verdict is Verdict.LANDMARK and (x <= 0 or x + bw >= w):
            # Cut by the frame's side: the visible part's shape and centroid (so the
            # bearing given to the laser fusion) are not the landmark's.
            if self.config.reject_side_border:
                verdict, reason = Verdict.SIDE_BORDER, "cut by the image's side border"
            elif shape.elongation < self.config.side_border_min_elongation:
                verdict, reason = Verdict.SIDE_BORDER, (
                    f"cut by the image's side border and not clearly upright: nu02/nu20 = "
                    f"{shape.elongation:.2f} < {self.config.side_border_min_elongation:.2f}")
        if verdict is not Verdict.LANDMARK and not colour:
            return Detection((float(u), float(v)), (x, y, bw, bh), area, float(bearing), float(width),
                             verdict, math.nan, None, shape, reason)
        # Colour features on the original pixels inside the contour, computed in
        # the bbox only (cheap), not on the mean-shifted image (which flattens σ).
        roi_mask = np.zeros((bh, bw), np.uint8)
        cv2.drawContours(roi_mask, [contour], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
        roi_mask = interior(roi_mask)
        feat = color_features(hsv[y:y + bh, x:x + bw], roi_mask, frame.profile.hist_bins, frame.profile.hue_centre)
        score, _, _ = compare_features(feat, frame.profile)
        if verdict is Verdict.LANDMARK and score < frame.profile.min_score:
            verdict, reason = Verdict.COLOUR, f"colour score {score:.2f} below min_score {frame.profile.min_score:.2f}"
        return Detection((float(u), float(v)), (x, y, bw, bh), area, float(bearing), float(width),
                         verdict, float(score), feat, shape, reason)
