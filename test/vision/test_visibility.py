"""Lamp visibility: behind, out of view, facing away, occluded by the target cylinder."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from avrd_common.quaternion import from_ypr_deg
from avrd_vision.core.camera import make_camera
from avrd_vision.core.visibility import lamp_visibility, segment_hits_cylinder
from avrd_vision.scenes import pointing_attitude

IDENT = np.array([0.0, 0.0, 0.0, 1.0])


def _vis(geometry, config, x, q_c, q_t, lens="long"):
    cam = make_camera(config, lens)
    return lamp_visibility([1, 2, 3], np.asarray(x, float), q_c, q_t, geometry, cam, config.fov_margin_px)


def test_facing_chase_sees_all(geometry, config):
    x = np.array([60.0, 0.0, 1.0])
    vis, col, row, reasons, _ = _vis(geometry, config, x, pointing_attitude(-x, 0.0), IDENT)
    assert vis.all(), reasons
    assert col[0] < col[2]  # lamp 1 is on the left of the image for an aligned chase


def test_behind_and_out_of_view(geometry, config):
    x = np.array([60.0, 0.0, 1.0])
    vis, *_, reasons, _ = _vis(geometry, config, x, pointing_attitude(x, 0.0), IDENT)  # looking away
    assert not vis.any() and set(reasons) == {"lamp behind camera"}
    q_side = pointing_attitude(np.array([-1.0, 0.3, 0.0]), 0.0)  # ~17° off: outside the 10° long lens
    vis, *_, reasons, _ = _vis(geometry, config, x, q_side, IDENT)
    assert not vis.any() and set(reasons) == {"out of view"}
    vis, *_ = _vis(geometry, config, x, q_side, IDENT, lens="short")  # 80° lens still sees them
    assert vis.all()


def test_aid_rolls_out_of_sight(geometry, config):
    x = np.array([60.0, 0.0, 1.0])
    q_c = pointing_attitude(-x, 0.0)
    seen = [bool(_vis(geometry, config, x, q_c, from_ypr_deg(yaw, 0, 0))[0].all()) for yaw in (0, 60, 75, 85, 120)]
    assert seen == [True, True, True, False, False]
    _, _, _, reasons, _ = _vis(geometry, config, x, q_c, from_ypr_deg(120.0, 0, 0))
    assert "facing away" in reasons


def test_segment_cylinder_cases():
    hits = segment_hits_cylinder(
        np.array([[-10.0, 0, 0], [-10.0, 3, 0], [0.0, 5, 0], [0.0, 0, 0], [10.0, 0, 0]]),
        np.array([[10.0, 0, 0], [10.0, 3, 0], [0.0, -5, 0], [0.0, 0, 5], [6.0, 0, 0]]),
        half_length=4.55, radius=2.15,
    )
    assert hits.tolist() == [True, False, True, True, False]


def test_occluded_by_target(geometry, config):
    # a lamp on the far (-x) side of the cylinder, visible from anywhere by its facing test, is hidden
    geo = replace(geometry, lamps=geometry.lamps * np.array([-1.0, 1.0, 1.0]), aid_half_angle_deg=180.0)
    x = np.array([60.0, 0.0, 1.0])
    vis, *_, reasons, _ = _vis(geo, config, x, pointing_attitude(-x, 0.0), IDENT)
    assert not vis.any() and set(reasons) == {"occluded by target"}
