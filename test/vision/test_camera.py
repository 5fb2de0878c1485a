"""Projection (eq [36]-[38]) and camera profiles against hand-computed numbers."""
from __future__ import annotations

import numpy as np
import pytest

from avrd_common.quaternion import from_ypr_deg
from avrd_vision.core.camera import PROFILES, lamps_in_camera, make_camera, project


def test_projection_hand_computed_identity(geometry):
    # chase at (-10, 0, 0), all attitudes identity: r = h_t - x - h_c
    r = lamps_in_camera(geometry.lamps, np.array([-10.0, 0, 0]), np.array([0, 0, 0, 1.0]),
                        np.array([0, 0, 0, 1.0]), geometry.camera_offset)
    np.testing.assert_allclose(r[0], [14.6 - 1.0, -1.0, 1.0 - 1.2])
    np.testing.assert_allclose(r[1], [15.1 - 1.0, 0.0, 1.6 - 1.2])
    u, v = project(r, 0.05)
    np.testing.assert_allclose(u, [0.05 * 1.0 / 13.6, 0.0, -0.05 * 1.0 / 13.6])  # u = -f r2/r1
    np.testing.assert_allclose(v, [0.05 * -0.2 / 13.6, 0.05 * 0.4 / 14.1, 0.05 * -0.2 / 13.6])  # v = f r3/r1


def test_projection_hand_computed_yawed_chase(geometry):
    # chase at (0, -20, 0) yawed +90 deg: body x = primary +y, body y = primary -x, body z = z
    q_c = from_ypr_deg(90.0, 0.0, 0.0)
    r = lamps_in_camera(geometry.lamps[2], np.array([0.0, -20.0, 0.0]), q_c, np.array([0, 0, 0, 1.0]),
                        geometry.camera_offset)[0]
    # lamp 3 at (4.6, 1, 1) primary; relative (4.6, 21, 1) → body (21, -4.6, 1) → minus h_c
    np.testing.assert_allclose(r, [20.0, -4.6, -0.2], atol=1e-12)
    u, v = project(r[None, :], 0.01)
    assert u[0] == pytest.approx(0.01 * 4.6 / 20.0)
    assert v[0] == pytest.approx(-0.01 * 0.2 / 20.0)


def test_behind_camera_projects_to_nan():
    u, v = project(np.array([[-1.0, 0.2, 0.3]]), 0.05)
    assert np.isnan(u[0]) and np.isnan(v[0])


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_fov_and_pixels(config, profile):
    from dataclasses import replace

    cfg = replace(config, camera=profile)
    long, short = make_camera(cfg, "long"), make_camera(cfg, "short")
    assert (long.width_px, long.height_px) == PROFILES[profile]
    assert 8.0 < 2 * long.half_fov_h_deg < 12.0  # ≈ 10° full horizontal at range
    assert 70.0 < 2 * short.half_fov_h_deg < 90.0  # ≈ 80° close in
    col, row = long.uv_to_pixel(1e-3, -2e-3)
    u, v = long.pixel_to_uv(col, row)
    assert (u, v) == pytest.approx((1e-3, -2e-3))
    assert col > long.cx and row > long.cy  # right and down


def test_unknown_lens(config):
    with pytest.raises(ValueError):
        make_camera(config, "zoom")  # type: ignore[arg-type]
