"""The silhouette blended in a band of rows is the full-frame blend, bit for bit (hulls of every size and place,
partly or wholly off the frame, and two PSF widths)."""
import cv2
import numpy as np

from avrd_vision.config import VisionConfig
from avrd_vision.core.camera import make_camera
from avrd_vision.core.render import _add_silhouette, make_texture


def _full_frame(image, texture, hull, sigma):
    mask = np.zeros(image.shape, dtype=np.uint8)
    cv2.fillConvexPoly(mask, hull, 255, lineType=cv2.LINE_AA, shift=4)
    mask = cv2.GaussianBlur(mask, (0, 0), sigma)
    lit = cv2.multiply(cv2.subtract(texture, image), mask, scale=1.0 / 255.0)
    return cv2.add(image, lit)


def test_band_blend_is_the_full_frame_blend():
    config = VisionConfig()
    cam = make_camera(config, "long")
    texture = make_texture(cam, config, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    h, w = cam.height_px, cam.width_px
    for trial in range(300):
        centre = rng.uniform([-100, -100], [w + 100, h + 100])
        size = rng.choice([0.5, 3.0, 30.0, 300.0, 3000.0])
        pts = centre + rng.normal(0.0, size, (rng.integers(3, 24), 2))
        hull = cv2.convexHull(np.rint(np.clip(pts, -4 * (w + h), 4 * (w + h)) * 16).astype(np.int32))
        sigma = (0.8, 2.3)[trial % 2]
        image = np.full((h, w), 8, dtype=np.uint8)
        image[rng.integers(0, h), rng.integers(0, w)] = 200
        ref = _full_frame(image.copy(), texture, hull, sigma)
        assert np.array_equal(_add_silhouette(image.copy(), texture, hull, sigma), ref), trial
