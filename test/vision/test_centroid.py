"""Centroiding: sub-pixel accuracy against noise, the invalid cases, motion compensation."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.special import erf

from avrd_common.types import LampCentroid
from avrd_vision.core.camera import make_camera
from avrd_vision.core.centroid import compensate_motion, find_centroid


def spot(shape, col, row, peak, sigma=0.8, bg=8.0, noise=0.0, rng=None):
    """Independent spot model: pixel-integrated Gaussian, Gaussian noise, 8-bit."""
    def axis(n, c):
        e = np.arange(n + 1) - 0.5
        return 0.5 * np.diff(erf((e - c) / (np.sqrt(2) * sigma)))
    img = bg + peak * 2 * np.pi * sigma**2 * np.outer(axis(shape[0], row), axis(shape[1], col))
    if noise:
        img = img + noise * rng.standard_normal(shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _errors(config, peak, noise, n=150, seed=0):
    cam = make_camera(config, "long")
    rng = np.random.default_rng(seed)
    err = []
    for _ in range(n):
        c, r = rng.uniform(100, 500), rng.uniform(100, 380)
        res = find_centroid(spot((480, 640), c, r, peak, noise=noise, rng=rng), 1, cam, config)
        assert res.valid, res.reason
        err.append([res.col - c, res.row - r])
    return np.sqrt(np.mean(np.square(err)))


def test_subpixel_accuracy_and_noise_effect(config):
    quiet = _errors(config, peak=150.0, noise=0.0)
    faint_noisy = _errors(config, peak=45.0, noise=3.0)
    assert quiet < 0.03  # quantisation only
    assert faint_noisy < 0.15  # far lamp at the brightness floor
    assert faint_noisy > quiet  # noise does degrade it


def test_uv_consistent_with_pixels(config):
    cam = make_camera(config, "long")
    res = find_centroid(spot((480, 640), 400.3, 100.7, 120.0), 2, cam, config)
    assert res.u == pytest.approx((res.col - cam.cx) * cam.pitch_x_m)
    assert res.v == pytest.approx((cam.cy - res.row) * cam.pitch_y_m)
    assert res.u > 0 and res.v > 0  # right of and above the centre


@pytest.mark.parametrize(
    "image, reason",
    [
        (None, "empty image"),
        (np.zeros((0, 0), np.uint8), "empty image"),
        (np.full((480, 640), np.nan), "empty image"),
        (np.full((480, 640), 255, np.uint8), "all white"),
        (np.full((480, 640), 8, np.uint8), "no blob"),
    ],
)
def test_invalid_frames(config, image, reason):
    res = find_centroid(image, 1, make_camera(config, "long"), config)
    assert not res.valid and res.reason == reason


def test_several_blobs_and_saturation(config):
    cam = make_camera(config, "long")
    two = np.maximum(spot((480, 640), 100.2, 100.4, 100.0), spot((480, 640), 300.6, 200.1, 100.0))
    assert find_centroid(two, 1, cam, config).reason == "several blobs"
    mild = spot((480, 640), 200.3, 200.2, 600.0)  # a few clipped core pixels: still fine
    res = find_centroid(mild, 1, cam, config)
    assert res.valid and abs(res.col - 200.3) < 0.1 and abs(res.row - 200.2) < 0.1
    burnt = spot((480, 640), 200.3, 200.2, 60000.0, sigma=1.5)
    assert find_centroid(burnt, 1, cam, config).reason == "saturated"
    lenient = replace(config, max_saturated_px=10_000)
    assert find_centroid(burnt, 1, cam, lenient).reason != "saturated"  # the rule is the configured count


def test_spot_on_textured_silhouette(config):
    cam = make_camera(config, "long")
    yy, xx = np.mgrid[0:480, 0:640]
    grey = 8 + (xx > 250) * (30 + 6 * np.sin(xx / 13.0) * np.cos(yy / 11.0))  # lit body, edge at col 250
    img = np.clip(np.rint(grey + spot((480, 640), 260.4, 240.6, 60.0, bg=0.0)), 0, 255).astype(np.uint8)
    res = find_centroid(img, 3, cam, config)
    assert res.valid, res.reason
    assert abs(res.col - 260.4) < 0.2 and abs(res.row - 240.6) < 0.2


def test_motion_compensation_linear_drift():
    # lamp images drifting at a constant rate: flash i at t = i/30; compensation refers all to i = 3
    rate = np.array([3e-4, -1.5e-4])  # m of focal plane per flash
    base = {1: np.array([-1e-3, 0.0]), 2: np.array([0.0, 5e-4]), 3: np.array([1e-3, 0.0])}
    flashes = [2, 1, 3, 2]
    cents = [LampCentroid(lamp, True, *(base[lamp] + i * rate)) for i, lamp in enumerate(flashes)]
    uv = compensate_motion(cents)
    for lamp in (1, 2, 3):
        np.testing.assert_allclose(uv[lamp - 1], base[lamp] + 3 * rate, atol=1e-15)
    raw = compensate_motion(cents, enabled=False)
    assert np.linalg.norm(raw[0] - (base[1] + 3 * rate)) > 1e-4
