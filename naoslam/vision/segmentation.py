"""Steps 1–3 of the paper's §3.1 pipeline: mean-shift, HSV thresholds, median filter.

Mean-shift at full VGA is the expensive step (about 90 ms of CPU on one core
here on realistic frames; the paper needed 3 s per recognition on the robot).
:class:`~naoslam.vision.RecognizerConfig` therefore thresholds the raw image
(``meanshift`` off, the default): mean-shift runs where a decision is
marginal, in the reference steps that re-decide it
(:mod:`naoslam.vision.recheck`). At a pyramid level above 0 the steps run on
the reduced image and the binary mask is mapped back to full resolution
(:func:`upsample`). With ``meanshift`` on at a reduced level or with ``roi``,
mean-shift runs at that level (the spatial radius scaled accordingly) and
only inside the boxes where the raw image is near the thresholds (mean-shift
moves a colour by about its colour radius, so nothing else can pass them,
:func:`candidate_boxes`).
"""
from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from .config import RecognizerConfig
from .frames import check_bgr
from .profile import LandmarkProfile

__all__ = ["threshold_hsv", "binary_median", "segment", "reduced", "meanshift", "candidate_boxes", "upsample", "effective_level"]


def threshold_hsv(hsv: np.ndarray, profile: LandmarkProfile) -> np.ndarray:
    """Step 2's binary image: 255 where all three channels are inside the profile's bounds."""
    lo_sv = (profile.s_min, profile.v_min)
    hi_sv = (profile.s_max, profile.v_max)
    if profile.h_min <= profile.h_max:
        return cv2.inRange(hsv, (profile.h_min, *lo_sv), (profile.h_max, *hi_sv))
    # Hue range through 0 (red): the union of [h_min, 179] and [0, h_max].
    return cv2.bitwise_or(cv2.inRange(hsv, (profile.h_min, *lo_sv), (179, *hi_sv)),
                          cv2.inRange(hsv, (0, *lo_sv), (profile.h_max, *hi_sv)))


def binary_median(mask: np.ndarray, k: int) -> np.ndarray:
    """``cv2.medianBlur(mask, k)`` of a binary uint8 mask (0/255 only), by counting.

    The median of a k×k window of 0s and 255s is 255 exactly when more than
    half its pixels are: a box sum (``BORDER_REPLICATE``, medianBlur's border)
    and a threshold give the same image bit for bit. OpenCV's medianBlur above
    k = 5 is its per-pixel histogram path (about 4 ms on 300 VGA rows, one
    core), the sum about 0.3 ms; at k = 5 its sorting network took 281 µs
    a call on candidates' masks here, the sum 25 µs.
    """
    if k <= 1:
        return mask.copy()
    # Sums are multiples of 255: above (k²//2)·255 + 127 means at least k²//2 + 1 of 255. Up to
    # k = 15 they fit 16 bits (255·k² < 2^16), the cheaper sum; compare gives the 0/255 image itself.
    depth = cv2.CV_16U if 255 * k * k < 2**16 else cv2.CV_32F
    total = cv2.boxFilter(mask, depth, (k, k), normalize=False, borderType=cv2.BORDER_REPLICATE)
    return cv2.compare(total, (k * k // 2) * 255 + 127, cv2.CMP_GT)


def effective_level(shape, level: int) -> int:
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


def candidate_boxes(small: np.ndarray, profile: LandmarkProfile, config: RecognizerConfig, sp: float,
                    exclude_small: np.ndarray | None = None):
    """Boxes (x0, y0, x1, y1) of the reduced image where mean-shift can matter.

    Mean-shift moves a pixel's colour by at most about the colour radius, so a
    pixel far outside the thresholds on the raw image cannot end up inside them:
    the raw image thresholded with widened bounds, dilated by the spatial
    radius, bounds every region the full segmentation could find. Pixels
    `exclude_small` (reduced, 255: the floor's colour, see
    :func:`naoslam.vision.ground.floor_exclusion`) are out of the mask whatever
    mean-shift makes of them, so they start no box.
    """
    wide = _widened(profile, config.roi_hue_margin, config.roi_sv_margin)
    coarse = threshold_hsv(cv2.cvtColor(small, cv2.COLOR_BGR2HSV), wide)
    if exclude_small is not None:
        coarse = cv2.bitwise_and(coarse, cv2.bitwise_not(exclude_small))
    coarse = cv2.medianBlur(coarse, 3)
    r = int(math.ceil(2 * sp))
    coarse = cv2.dilate(coarse, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * r + 1, 2 * r + 1)))
    n, _, stats, _ = cv2.connectedComponentsWithStats(coarse, connectivity=8)
    boxes = [(int(x), int(y), int(x + w), int(y + h)) for x, y, w, h, _ in stats[1:]]
    return boxes, coarse


def reduced(bgr: np.ndarray, config: RecognizerConfig) -> tuple[np.ndarray, int]:
    """`bgr` at the configured pyramid level (``cv2.pyrDown`` repeated) and the level used."""
    lvl = effective_level(bgr.shape, config.pyramid_level)
    small = bgr
    for _ in range(lvl):
        small = cv2.pyrDown(small)
    return small, lvl


def meanshift(bgr: np.ndarray, config: RecognizerConfig, profile: LandmarkProfile | None = None,
              exclude: np.ndarray | None = None):
    """Step 1 at the configured pyramid level: (segmented reduced image, level used, ROI mask or None).

    With `profile` and ``config.roi``, only the candidate boxes are segmented
    (padded so each window sees its whole neighbourhood); the rest of the
    returned image is the raw reduced image and the ROI mask is 0 there.
    """
    small, lvl = reduced(bgr, config)
    sp = max(1.0, config.spatial_radius_px / 2**lvl)
    sr = config.color_radius
    if profile is None or not config.roi:
        return cv2.pyrMeanShiftFiltering(small, sp, sr, maxLevel=config.meanshift_max_level), lvl, None
    excl_small = None
    if exclude is not None:
        # A reduced pixel is excluded only when its whole neighbourhood at full resolution is.
        k = 2 ** (lvl + 1) + 1
        excl_small = np.ascontiguousarray(cv2.erode(exclude, np.ones((k, k), np.uint8))[::2**lvl, ::2**lvl])
        excl_small = excl_small[:small.shape[0], :small.shape[1]]
    boxes, _ = candidate_boxes(small, profile, config, sp, excl_small)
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


def upsample(img: np.ndarray, lvl: int, size: tuple[int, int]) -> np.ndarray:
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


def segment(bgr: np.ndarray, profile: LandmarkProfile, config: RecognizerConfig = RecognizerConfig(),
            exclude: np.ndarray | None = None, hsv: np.ndarray | None = None):
    """Steps 1–3: ``(mask, segmented, level)``.

    ``mask`` is the full-resolution binary image (uint8 0/255) after the
    median filter; ``segmented`` the image thresholded, at the pyramid
    `level` it was made at (``2**level`` times smaller than `bgr`): the
    mean-shift result (outside the ROI boxes, when those are used, the raw
    reduced image), or without ``config.meanshift`` the image at the level
    as it is. `exclude` (uint8, 255 where excluded, the frame's size) is taken
    out of the mask before the median filter: the floor's own colour
    (:mod:`naoslam.vision.ground`). `hsv`: `bgr` in HSV when the caller has it
    (thresholded as it is at level 0 without mean-shift).
    """
    bgr = check_bgr(bgr, "bgr")
    h, w = bgr.shape[:2]
    if config.meanshift:
        seg, lvl, roi = meanshift(bgr, config, profile, exclude)
    else:
        (seg, lvl), roi = reduced(bgr, config), None
    if hsv is None or seg is not bgr:
        hsv = cv2.cvtColor(seg, cv2.COLOR_BGR2HSV)
    mask = threshold_hsv(hsv, profile)
    if roi is not None:
        mask = cv2.bitwise_and(mask, roi)
    if lvl > 0:
        mask = upsample(mask, lvl, (w, h))
        cv2.threshold(mask, 127, 255, cv2.THRESH_BINARY, dst=mask)
    if exclude is not None:
        # mask AND NOT exclude, in one pass: on 0/255 images the saturating difference is that.
        mask = cv2.subtract(mask, exclude)
    if config.median_ksize > 1:
        mask = binary_median(mask, config.median_ksize)
    return mask, seg, lvl
