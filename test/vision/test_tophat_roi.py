"""The region-limited top-hat equals OpenCV's full-frame top-hat on any frame (flat, spotted or all noise)."""
import cv2
import numpy as np

from avrd_vision.core.centroid import _kernel, _tophat


def test_roi_tophat_is_exactly_the_full_frame_tophat():
    rng = np.random.default_rng(0)
    for trial in range(120):
        img = np.full((120, 160), rng.integers(0, 30), np.uint8)
        for _ in range(rng.integers(0, 4)):
            y, x = rng.integers(0, 115), rng.integers(0, 155)
            img[y : y + rng.integers(1, 12), x : x + rng.integers(1, 12)] = rng.integers(0, 256)
        if trial % 10 == 0:
            img = rng.integers(0, 256, img.shape).astype(np.uint8)
        for k in (5, 9):
            assert np.array_equal(_tophat(img, k), cv2.morphologyEx(img, cv2.MORPH_TOPHAT, _kernel(k))), trial
