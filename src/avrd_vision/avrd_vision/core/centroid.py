"""Lamp centroid from one frame, and motion compensation with the repeated centre flash (FLASH 410, DOCK 400).

Centroiding (the seed gives none; OpenCV does the work):

1. Background difference: a morphological top-hat (frame minus its grey opening with a
   ``background_kernel_px`` disc) removes black sky, the sunlit silhouette and its slow texture but
   keeps spots smaller than the kernel.
2. Threshold at ``max(threshold_dn, m + threshold_sigma · σ̂)``, m and σ̂ the median and robust (MAD)
   noise of the difference image sampled on a sparse grid (noise over the whole frame raises it).
3. ``cv2.connectedComponentsWithStats`` (8-connected); components smaller than ``min_blob_area_px`` are
   noise. None left → "no blob"; a second blob with at least RIVAL_FLUX_FRACTION of the brightest one's
   flux → "several blobs" (one lamp flashes per frame, so the flash order identifies the lamp:
   FLASH_SEQUENCE; faint slivers left by a lit silhouette's edges do not count).
4. Saturation rule (choice): more than ``max_saturated_px`` pixels at 255 in the frame → "saturated"
   (tested first: only a lamp can clip, and the top-hat would hollow out a large flat top). A few clipped
   pixels at the core of a symmetric spot leave the centroid unbiased; a large flat top does not.
5. Sub-pixel centroid: intensity-weighted mean over the blob's bounding box grown by one pixel, weights
   = frame minus the local background (median of a ring two pixels outside the box), clipped at zero.

Frames that cannot hold a lamp image: zero-size, non-2-D or non-finite → "empty image"; more than half
of the pixels at ≥ 250 → "all white" (sun in the field of view, blooming).
"""
from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from avrd_common.constants import FLASH_SEQUENCE
from avrd_common.types import LampCentroid

from ..config import VisionConfig
from .camera import Camera

RIVAL_FLUX_FRACTION = 0.35
"""A second blob with at least this fraction of the brightest blob's flux makes the frame ambiguous."""
_KERNELS: dict[int, np.ndarray] = {}


def _kernel(size: int) -> np.ndarray:
    if size not in _KERNELS:
        _KERNELS[size] = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    return _KERNELS[size]


def _as_uint8(image: object) -> np.ndarray | None:
    """The frame as a 2-D uint8 array, or None when it cannot be a frame."""
    if image is None:
        return None
    arr = np.asarray(image)
    if arr.ndim != 2 or arr.size == 0 or arr.shape[0] < 3 or arr.shape[1] < 3:
        return None
    if arr.dtype == np.uint8:
        return arr
    if not np.issubdtype(arr.dtype, np.number) or not np.all(np.isfinite(arr)):
        return None
    return np.clip(np.rint(arr), 0, 255).astype(np.uint8)


def _tophat_box(img: np.ndarray, k: int, img_max: int | None = None) -> tuple[np.ndarray | None,
                                                                             tuple[int, int, int, int]]:
    """White top-hat of the frame, computed only where the frame is not flat: (the top-hat inside the box, the box
    (x0, y0, x1, y1) outside which it is 0); (None, (0, 0, 0, 0)) for a flat frame, whose top-hat is 0 everywhere.

    Exactly the full-frame ``cv2.morphologyEx(img, MORPH_TOPHAT, disc k)`` (see :func:`_tophat`): outside the
    bounding box of the pixels that differ from the (sampled) background level, the frame is constant, so its
    top-hat is 0 there and the box grown by k sees only that constant beyond its border (which is what the
    replicated border supplies). A frame whose minimum is its maximum (``img_max``, if the caller has it) is flat:
    no pixel differs from any background level. Saves ~0.5 ms a frame on a 640×480 image with a small spot.
    """
    h, w = img.shape
    if int(img.min()) == (int(img.max()) if img_max is None else img_max):
        return None, (0, 0, 0, 0)
    step = max(min(h, w) // 32, 1)
    background = int(np.bincount(img[::step, ::step].ravel(), minlength=256).argmax())
    # OpenCV takes a Python scalar as src2 (a per-channel Scalar); its stubs accept only arrays
    points = cv2.findNonZero(cv2.absdiff(img, background))  # type: ignore[call-overload]
    if points is None:  # not reached (the frame is not flat), kept for safety
        return None, (0, 0, 0, 0)
    x, y, bw, bh = cv2.boundingRect(points)
    if bw * bh > 0.25 * h * w:  # most of the frame has structure: no saving to be had
        return cv2.morphologyEx(img, cv2.MORPH_TOPHAT, _kernel(k)), (0, 0, w, h)
    x0, y0, x1, y1 = max(x - k, 0), max(y - k, 0), min(x + bw + k, w), min(y + bh + k, h)
    window = cv2.morphologyEx(np.ascontiguousarray(img[y0:y1, x0:x1]), cv2.MORPH_TOPHAT, _kernel(k))
    return window, (x0, y0, x1, y1)


def _tophat(img: np.ndarray, k: int) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """White top-hat of the whole frame (0 outside the returned box (x0, y0, x1, y1)), by :func:`_tophat_box`."""
    window, (x0, y0, x1, y1) = _tophat_box(img, k)
    if window is not None and (x1 - x0, y1 - y0) == (img.shape[1], img.shape[0]):
        return window, (x0, y0, x1, y1)
    diff = np.zeros_like(img)
    if window is not None:
        diff[y0:y1, x0:x1] = window
    return diff, (x0, y0, x1, y1)


def _noise_stats(window: np.ndarray | None, box: tuple[int, int, int, int], shape: tuple[int, int],
                 step: int) -> tuple[float, float]:
    """(median, robust σ) of the top-hat sampled on the grid of every ``step``-th row and column.

    The top-hat is 0 outside ``box`` (and ≥ 0): when zeros are more than half of the grid both medians are 0, so only
    the grid points inside the box are counted; otherwise the sample is built and the medians taken as they are.
    """
    h, w = shape
    ny, nx = -(-h // step), -(-w // step)
    x0, y0, x1, y1 = box
    sub = None if window is None else window[(-y0) % step :: step, (-x0) % step :: step]
    nonzero = 0 if sub is None else int(np.count_nonzero(sub))
    if ny * nx - nonzero >= (ny * nx) // 2 + 1:  # both middle elements of the sorted sample are 0
        return 0.0, 0.0
    sample = np.zeros((ny, nx), dtype=np.float32)
    if sub is not None:
        iy, ix = -(-y0 // step), -(-x0 // step)
        sample[iy : iy + sub.shape[0], ix : ix + sub.shape[1]] = sub
    med = float(np.median(sample))
    return med, 1.4826 * float(np.median(np.abs(sample - med)))


def _candidates(window: np.ndarray, x0: int, y0: int, thr: float) -> tuple[np.ndarray, int, int] | None:
    """The thresholded top-hat ``window > thr`` (the window's origin (x0, y0) in the frame) cut to the bounding box of
    its set pixels, with that box's origin (col, row) in the frame; None when no pixel is set.

    Exactly ``cv2.threshold`` of the whole frame then ``findNonZero``/``boundingRect`` when the top-hat is 0 outside
    the window and ``thr`` ≥ 0: 0 never passes the threshold (OpenCV compares 8-bit pixels with ⌊thr⌋), so only the
    window is thresholded (two fewer passes over the frame)."""
    _, binary = cv2.threshold(window, thr, 255, cv2.THRESH_BINARY)
    points = cv2.findNonZero(binary)
    if points is None:
        return None
    rx, ry, rw, rh = cv2.boundingRect(points)
    return binary[ry : ry + rh, rx : rx + rw], x0 + rx, y0 + ry


def find_centroid(image: np.ndarray | None, lamp: int, camera: Camera, config: VisionConfig) -> LampCentroid:
    """Find the single lamp spot in ``image`` and return its sub-pixel centroid (never raises)."""
    img = _as_uint8(image)
    if img is None:
        return LampCentroid(lamp, False, reason="empty image")
    # no pixel at 250 or more (one pass for the maximum): neither count below can exceed its limit
    img_max = int(img.max())
    if img_max >= 250 or config.max_saturated_px < 0:
        if np.count_nonzero(img >= 250) > 0.5 * img.size:
            return LampCentroid(lamp, False, reason="all white")
        if np.count_nonzero(img == 255) > config.max_saturated_px:  # before the top-hat hollows a big spot out
            return LampCentroid(lamp, False, reason="saturated")

    k = config.background_kernel_px
    window, (bx0, by0, bx1, by1) = _tophat_box(img, k, img_max)
    step = max(min(img.shape) // 32, 1)
    med, sigma = _noise_stats(window, (bx0, by0, bx1, by1), img.shape, step)
    thr = max(config.threshold_dn, med + config.threshold_sigma * sigma)
    thr = min(thr, 254.0)
    if thr < 0.0:  # every 0 passes: the whole frame is thresholded
        diff = np.zeros_like(img)
        if window is not None:
            diff[by0:by1, bx0:bx1] = window
        window, bx0, by0 = diff, 0, 0
    if window is None or window.size == 0:
        return LampCentroid(lamp, False, reason="no blob")
    found = _candidates(window, bx0, by0, thr)
    if found is None:
        return LampCentroid(lamp, False, reason="no blob")
    # label only the bounding box of all candidate pixels: same components, far cheaper than the frame
    candidates, rx, ry = found
    rw, rh = candidates.shape[1], candidates.shape[0]
    n, labels, stats, _ = cv2.connectedComponentsWithStats(candidates, connectivity=8)
    blobs = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= config.min_blob_area_px]
    if not blobs:
        return LampCentroid(lamp, False, reason="no blob")
    if len(blobs) > 1:
        # slivers of a lit silhouette's edge survive the top-hat; only blobs with a comparable flux compete
        flux = np.bincount(labels.ravel(), weights=window[ry - by0 : ry - by0 + rh, rx - bx0 : rx - bx0 + rw].ravel(),
                           minlength=n)
        best = max(blobs, key=lambda j: flux[j])
        blobs = [j for j in blobs if flux[j] >= RIVAL_FLUX_FRACTION * flux[best]]
        if len(blobs) > 1:
            return LampCentroid(lamp, False, reason="several blobs")
    i = blobs[0]
    lx, ly = int(stats[i, cv2.CC_STAT_LEFT]), int(stats[i, cv2.CC_STAT_TOP])
    bw, bh = int(stats[i, cv2.CC_STAT_WIDTH]), int(stats[i, cv2.CC_STAT_HEIGHT])
    x0, y0 = rx + lx, ry + ly
    h, w = img.shape

    # local background from a ring two pixels outside the box, weights inside the box grown by one
    ring_lo_x, ring_hi_x = max(x0 - 2, 0), min(x0 + bw + 2, w)
    ring_lo_y, ring_hi_y = max(y0 - 2, 0), min(y0 + bh + 2, h)
    outer = img[ring_lo_y:ring_hi_y, ring_lo_x:ring_hi_x]
    inner_mask = np.zeros(outer.shape, dtype=bool)
    inner_mask[max(y0 - 1, 0) - ring_lo_y : min(y0 + bh + 1, h) - ring_lo_y,
               max(x0 - 1, 0) - ring_lo_x : min(x0 + bw + 1, w) - ring_lo_x] = True
    ring = outer[~inner_mask]
    local_bg = float(np.median(ring)) if ring.size else float(np.median(img))
    ys, xs = max(y0 - 1, 0), max(x0 - 1, 0)
    box = img[ys : min(y0 + bh + 1, h), xs : min(x0 + bw + 1, w)].astype(float) - local_bg
    weights = np.maximum(box, 0.0)
    total = float(weights.sum())
    if not total > 0.0:
        return LampCentroid(lamp, False, reason="no blob")
    col = xs + float(weights.sum(axis=0) @ np.arange(weights.shape[1])) / total
    row = ys + float(weights.sum(axis=1) @ np.arange(weights.shape[0])) / total
    u, v = camera.pixel_to_uv(col, row)
    return LampCentroid(lamp, True, u=float(u), v=float(v), col=col, row=row, intensity=total)


def compensate_motion(centroids: Sequence[LampCentroid], enabled: bool = True) -> np.ndarray:
    """Lamp image coordinates (3, 2) [u, v] of lamps 1, 2, 3 referred to the 4th-flash epoch (DOCK 400).

    Flashes come 1/30 s apart in FLASH_SEQUENCE order (2, 1, 3, 2). The drift of the twice-imaged centre
    lamp between t0 and t0 + 0.1 s is interpolated linearly and lamp k imaged at flash i is shifted by
    drift·(3 − i)/3 (2/3 for lamp 1, 1/3 for lamp 3); lamp 2 is taken from the 4th flash. The caller
    ensures all four centroids are valid. Pixel positions are not changed (only u, v are returned).
    """
    if len(centroids) != len(FLASH_SEQUENCE):
        raise ValueError(f"expected {len(FLASH_SEQUENCE)} centroids, got {len(centroids)}")
    drift = np.array([centroids[3].u - centroids[0].u, centroids[3].v - centroids[0].v]) if enabled else np.zeros(2)
    uv = np.full((3, 2), np.nan)
    for i in (1, 2, 3):
        c = centroids[i]
        uv[c.lamp - 1] = [c.u, c.v] + drift * (3 - i) / 3.0
    return uv
