"""The region-limited top-hat equals OpenCV's full-frame top-hat on any frame (flat, spotted or all noise), and the
centroid with its shortcuts (threshold in the top-hat's box, the counts at 250 and 255 skipped below 250) equals
the full-frame computation."""
import dataclasses

import cv2
import numpy as np

from avrd_common.types import LampCentroid
from avrd_vision.config import VisionConfig
from avrd_vision.core.camera import make_camera
from avrd_vision.core.centroid import RIVAL_FLUX_FRACTION, _as_uint8, _kernel, _tophat, find_centroid


def _frames(rng, n=120, shape=(120, 160)):
    for trial in range(n):
        img = np.full(shape, rng.integers(0, 30), np.uint8)
        for _ in range(rng.integers(0, 4)):
            y, x = rng.integers(0, shape[0] - 5), rng.integers(0, shape[1] - 5)
            img[y : y + rng.integers(1, 12), x : x + rng.integers(1, 12)] = rng.integers(0, 256)
        if trial % 10 == 0:
            img = rng.integers(0, 256, img.shape).astype(np.uint8)
        if trial % 17 == 3:
            img[:] = 255
        yield trial, img


def test_roi_tophat_is_exactly_the_full_frame_tophat():
    for trial, img in _frames(np.random.default_rng(0)):
        for k in (5, 9):
            diff, (x0, y0, x1, y1) = _tophat(img, k)
            assert np.array_equal(diff, cv2.morphologyEx(img, cv2.MORPH_TOPHAT, _kernel(k))), trial
            outside = diff.copy()
            outside[y0:y1, x0:x1] = 0
            assert not outside.any(), trial


def _reference_centroid(image, lamp, camera, config):
    """find_centroid as it was before the shortcuts: every test and the threshold on the whole frame."""
    img = _as_uint8(image)
    if img is None:
        return LampCentroid(lamp, False, reason="empty image")
    if np.count_nonzero(img >= 250) > 0.5 * img.size:
        return LampCentroid(lamp, False, reason="all white")
    if np.count_nonzero(img == 255) > config.max_saturated_px:  # before the top-hat hollows a big spot out
        return LampCentroid(lamp, False, reason="saturated")

    k = config.background_kernel_px
    diff = cv2.morphologyEx(img, cv2.MORPH_TOPHAT, _kernel(k))
    step = max(min(img.shape) // 32, 1)
    sample = diff[::step, ::step].astype(np.float32)
    med = float(np.median(sample))
    sigma = 1.4826 * float(np.median(np.abs(sample - med)))
    thr = max(config.threshold_dn, med + config.threshold_sigma * sigma)
    _, binary = cv2.threshold(diff, min(thr, 254.0), 255, cv2.THRESH_BINARY)
    points = cv2.findNonZero(binary)
    if points is None:
        return LampCentroid(lamp, False, reason="no blob")
    # label only the bounding box of all candidate pixels: same components, far cheaper than the frame
    rx, ry, rw, rh = cv2.boundingRect(points)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary[ry : ry + rh, rx : rx + rw], connectivity=8)
    blobs = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= config.min_blob_area_px]
    if not blobs:
        return LampCentroid(lamp, False, reason="no blob")
    if len(blobs) > 1:
        # slivers of a lit silhouette's edge survive the top-hat; only blobs with a comparable flux compete
        flux = np.bincount(labels.ravel(), weights=diff[ry : ry + rh, rx : rx + rw].ravel(), minlength=n)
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


def test_centroid_shortcuts_change_nothing():
    camera = make_camera(VisionConfig(), "long")
    for config in (VisionConfig(), dataclasses.replace(VisionConfig(), threshold_dn=-5.0, threshold_sigma=0.0),
                   dataclasses.replace(VisionConfig(), max_saturated_px=-1)):
        for trial, img in _frames(np.random.default_rng(1), shape=(480, 640), n=60):
            assert find_centroid(img, 2, camera, config) == _reference_centroid(img, 2, camera, config), trial


def test_noise_statistics_from_the_box_are_the_sampled_medians():
    from avrd_vision.core.centroid import _noise_stats

    rng = np.random.default_rng(2)
    for trial in range(400):
        h, w = (int(rng.integers(20, 140)), int(rng.integers(20, 180)))
        step = int(rng.integers(1, 6))
        x0, y0 = int(rng.integers(0, w - 1)), int(rng.integers(0, h - 1))
        x1, y1 = int(rng.integers(x0 + 1, w + 1)), int(rng.integers(y0 + 1, h + 1))
        if trial % 3 == 0:  # a box covering most of the frame, densely lit: the medians need the sample
            x0, y0, x1, y1 = 0, 0, w, h
        density = rng.choice([0.05, 0.5, 0.9, 1.0])
        lit = rng.random((y1 - y0, x1 - x0)) < density
        window = (rng.integers(1, 256, (y1 - y0, x1 - x0)) * lit).astype(np.uint8)
        diff = np.zeros((h, w), np.uint8)
        diff[y0:y1, x0:x1] = window
        sample = diff[::step, ::step].astype(np.float32)
        med = float(np.median(sample))
        ref = (med, 1.4826 * float(np.median(np.abs(sample - med))))
        assert _noise_stats(window, (x0, y0, x1, y1), (h, w), step) == ref, trial
    assert _noise_stats(None, (0, 0, 0, 0), (48, 64), 3) == (0.0, 0.0)
