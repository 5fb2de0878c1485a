"""Several docking aids (issue 13 §1): the presets, the flight software's choice of the aid to flash, the camera
drawing only the commanded aid, the pose of any aid in the target frame, a dead lamp on the docking-face aid.

Pure (no ROS)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import facing_scene

from avrd_common.aids import AID_SETS, DOCKING_FACE_AID, AidSpec, aid_geometries, aids_of, resolve_aids
from avrd_common.constants import CYCLE_DT
from avrd_common.faults import FaultsConfig
from avrd_common.geometry import LAMPS, Geometry
from avrd_common.quaternion import angle_between_deg, dcm
from avrd_common.schema import ConfigError, build
from avrd_common.types import VisionInput
from avrd_vision.core.camera import make_camera
from avrd_vision.core.interpretation import interpret
from avrd_vision.core.interpretation.projection import predict
from avrd_vision.core.measure import AID_RETRY_CYCLES, PoseMeasurer, choose_aid, facing_cosines
from avrd_vision.core.pipeline import VisionStage
from avrd_vision.core.sensor import CameraSensor
from avrd_vision.scenes import pointing_attitude, static_cycle

LDEF = aid_geometries(Geometry(), AID_SETS["ldef"])


def test_the_docking_face_aid_is_todays_lamps_and_every_aid_a_rigid_copy_of_them():
    g = Geometry()
    assert aid_geometries(g, (DOCKING_FACE_AID,))[0] is g  # the single system computes exactly what it did
    np.testing.assert_allclose(DOCKING_FACE_AID.lamps(), LAMPS, atol=1e-12)
    d0 = [np.linalg.norm(LAMPS[i] - LAMPS[j]) for i, j in itertools.combinations(range(3), 2)]
    for a in LDEF:
        d = [np.linalg.norm(a.lamps[i] - a.lamps[j]) for i, j in itertools.combinations(range(3), 2)]
        np.testing.assert_allclose(d, d0, atol=1e-12)
        # the same handedness (a rotation, no mirror image: P3P's solutions keep their meaning)
        e0 = np.linalg.det(np.vstack([LAMPS[1] - LAMPS[0], LAMPS[2] - LAMPS[0], [1.0, 0.0, 0.0]]))
        e = np.linalg.det(np.vstack([a.lamps[1] - a.lamps[0], a.lamps[2] - a.lamps[0], a.aid_normal]))
        assert np.sign(e) == np.sign(e0)
        # every lamp outside the cylinder (nothing of the target hides a lamp seen along its normal)
        h = a.lamps
        outside = (np.abs(h[:, 0]) > g.target_half_length) | (np.hypot(h[:, 1], h[:, 2]) > g.target_radius)
        assert outside.all()


def test_aid_sets_and_explicit_aids_resolve_and_are_validated():
    assert resolve_aids("single") == (DOCKING_FACE_AID,)
    assert len(resolve_aids("ldef")) == 7
    mine = (AidSpec(centre_m=(-4.55, 0.0, 0.0), normal=(-1.0, 0.0, 0.0)),)
    assert resolve_aids("ldef", mine) == mine
    assert aids_of({"aid_set": "single", "aids": [{"centre_m": [-4.55, 0, 0], "normal": [-1, 0, 0]}]}) == mine
    assert aids_of({"aid_set": "single", "aids": []}) == (DOCKING_FACE_AID,)
    with pytest.raises(ConfigError, match="normal"):
        build(AidSpec, {"normal": [0, 0, 0]}, "target.aids.0")
    with pytest.raises(ConfigError, match="up"):
        build(AidSpec, {"normal": [0, 0, 2], "up": [0, 0, 1]}, "target.aids.0")


@pytest.mark.parametrize(("chase", "expected"), [
    ((300.0, 0.0, 0.0), 0), ((-300.0, 0.0, 0.0), 2), ((0.0, 0.0, 300.0), 3), ((0.0, 0.0, -300.0), 4),
    ((0.0, 300.0, 0.0), 5), ((0.0, -300.0, 0.0), 6), ((200.0, 0.0, 150.0), 0), ((100.0, 0.0, 250.0), 3),
])
def test_the_aid_most_squarely_facing_the_chase_is_chosen(chase, expected):
    q_t = np.array([0.0, 0.0, 0.0, 1.0])
    assert choose_aid(LDEF, q_t, np.array(chase), 10, {}) == expected
    # the same in another attitude of the target: turned 90° about y (pitch), its +z side faces primary +x
    q_y = np.array([0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)])
    assert choose_aid(LDEF, q_y, np.array([300.0, 0.0, 0.0]), 10, {}) == 3
    assert facing_cosines(LDEF, q_t, np.array([300.0, 0.0, 1.2]))[0] > 0.999


def test_a_failed_aid_waits_while_another_visible_aid_can_be_tried():
    q_t = np.array([0.0, 0.0, 0.0, 1.0])
    x = np.array([300.0, 0.0, 0.0])
    assert choose_aid(LDEF, q_t, x, 10, {0: 9}) == 1  # the lower docking-face aid
    assert choose_aid(LDEF, q_t, x, 10, {0: 9, 1: 9}) == 0  # nothing else visible: the best again
    assert choose_aid(LDEF, q_t, x, 9 + AID_RETRY_CYCLES + 1, {0: 9}) == 0  # retried after AID_RETRY_CYCLES


def test_without_a_prior_the_aids_take_turns_and_one_aid_is_always_aid_0(config):
    m = PoseMeasurer(config, Geometry(), aids=LDEF)
    assert [m.select_aid(k, k * CYCLE_DT) for k in range(9)] == [0, 1, 2, 3, 4, 5, 6, 0, 1]
    single = PoseMeasurer(config, Geometry())
    assert {single.select_aid(k, k * CYCLE_DT) for k in range(9)} == {0}


def _side_scene(range_m: float = 60.0):
    """Chase above the target's +z side (the target turned 40° about x and 20° about z), camera on aid 3."""
    from scipy.spatial.transform import Rotation

    q_t = Rotation.from_euler("xz", [40.0, 20.0], degrees=True).as_quat()
    a_t = dcm(q_t)
    aid = a_t.T @ LDEF[3].lamps.mean(axis=0)
    n = a_t.T @ LDEF[3].aid_normal
    x = aid + range_m * n
    q_c = pointing_attitude(aid - x, 0.3)
    cam_p = x + dcm(q_c).T @ Geometry().camera_offset
    q_c = pointing_attitude(aid - cam_p, 0.3)
    return x, q_c, q_t


@pytest.mark.parametrize("range_m", [12.0, 60.0, 250.0])
def test_a_side_aid_gives_the_target_frame_pose(config, range_m):
    x, q_c, q_t = _side_scene(range_m)
    cam = make_camera(config, "long" if range_m > 15 else "short")
    meas, _ = predict(x, q_t, dcm(q_c), LDEF[3], cam.focal_m)
    uv = np.column_stack([meas[:3], meas[3:]])
    res = interpret(uv, q_c, LDEF[3], cam.focal_m, cam.pixel_m, prior_attitude=q_t)
    assert res.valid, res.reason
    assert np.linalg.norm(res.chase_position - x) < 1e-3
    assert angle_between_deg(res.target_attitude, q_t) < 0.01
    # the docking-face aid's lamps cannot explain the image as the same pose
    wrong = interpret(uv, q_c, LDEF[0], cam.focal_m, cam.pixel_m, prior_attitude=q_t)
    assert not wrong.valid or np.linalg.norm(wrong.chase_position - x) > 0.1


def test_the_camera_draws_only_the_commanded_aid_and_the_measurement_names_it(config):
    geometry = Geometry()
    cycle = facing_scene(60.0, geometry)  # the +x face: both docking-face aids in the field
    images = {}
    for aid in (0, 1):
        sensor = CameraSensor(config, geometry, seed=3, aids=LDEF)
        frames, _ = sensor.step(cycle, aid)
        assert frames.aid == aid
        images[aid] = frames.images
        meas = PoseMeasurer(config, geometry, aids=LDEF).step(frames)
        assert meas.valid and meas.aid == aid
        x = np.asarray(cycle.flashes[-1].chase.position)
        assert np.linalg.norm(meas.chase_position - x) < 0.5
        assert angle_between_deg(meas.target_attitude, cycle.flashes[-1].target.attitude) < 1.0
    cam = make_camera(config, "long")
    # lamp 1's frame (flash 2): the commanded aid's lamp is bright where it projects, the other aid's is dark
    for aid, other in ((0, 1), (1, 0)):
        f = cycle.flashes[1]
        peak = {}
        for g in (LDEF[aid], LDEF[other]):
            meas, _ = predict(f.chase.position, f.target.attitude, dcm(f.chase.attitude), g, cam.focal_m)
            col, row = (int(round(float(v))) for v in cam.uv_to_pixel(meas[0], meas[3]))
            peak[g is LDEF[aid]] = int(images[aid][1][row - 2:row + 3, col - 2:col + 3].max())
        assert peak[True] > 2 * peak[False], peak


def test_one_aid_is_the_single_system_bit_for_bit(config):
    geometry = Geometry()
    a = VisionStage(config, geometry, seed=5)
    b = VisionStage(config, geometry, seed=5, aids=(DOCKING_FACE_AID,))
    for k in range(4):
        ci = facing_scene(150.0, geometry, cycle=k, t0=k * CYCLE_DT)
        ma, mb = a.step(VisionInput(ci)).measurement, b.step(VisionInput(ci)).measurement
        assert ma.valid and mb.valid and mb.aid == 0
        assert np.array_equal(ma.chase_position, mb.chase_position)
        assert np.array_equal(ma.target_attitude, mb.target_attitude)
        assert np.array_equal(ma.position_cov, mb.position_cov)


def test_dead_lamp_1_on_the_docking_face_aid_is_measured_through_another_aid(config):
    geometry = Geometry()
    faults = FaultsConfig(dead_lamps=(1,))
    single = VisionStage(config, geometry, seed=5, faults=faults)
    multi = VisionStage(config, geometry, seed=5, faults=faults, aids=AID_SETS["ldef"])
    got = []
    for k in range(6):
        ci = facing_scene(100.0, geometry, cycle=k, t0=k * CYCLE_DT)
        assert not single.step(VisionInput(ci)).measurement.valid  # lamp 1 of the only aid is dead
        got.append(multi.step(VisionInput(ci)).measurement)
    assert not got[0].valid and got[0].aid == 0  # the docking-face aid first: its lamp 1 is dead
    assert all(m.valid and m.aid == 1 for m in got[1:])  # then the other docking-face aid, and it stays
    x = np.asarray(facing_scene(100.0, geometry).flashes[-1].chase.position)
    assert np.linalg.norm(got[-1].chase_position - x) < 1.0


def test_a_static_side_view_is_measured_through_the_side_aid(config):
    geometry = Geometry()
    x, q_c, q_t = _side_scene(60.0)
    stage = VisionStage(config, geometry, seed=2, aids=AID_SETS["ldef"])
    got = [stage.step(VisionInput(static_cycle(x, q_c, q_t, "long", t0=k * CYCLE_DT, cycle=k))).measurement
           for k in range(9)]
    valid = [m for m in got if m.valid]
    assert valid and {m.aid for m in valid} == {3}
    assert got[-1].valid and got[-1].aid == 3  # found by taking turns, then kept
    assert np.linalg.norm(valid[-1].chase_position - x) < 1.0


def test_the_modern_profile_flies_the_ldef_aids_and_can_switch_them_off():
    from avrd_bringup import scenario
    from avrd_bringup.assembly import build_stages

    assert scenario.load("nominal").target.aid_set == "single"
    modern = scenario.load("nominal", profile="modern")
    assert modern.target.aid_set == "ldef"
    assert len(build_stages(modern).vision.measurer.aids) == 7
    off = scenario.load("nominal", ["target.aid_set=single"], profile="modern")
    assert len(build_stages(off).vision.measurer.aids) == 1
    with pytest.raises(ConfigError, match="target.aid_set"):
        scenario.load("nominal", ["target.aid_set=many"])


def test_an_aid_predicted_outside_the_camera_field_yields_to_one_inside_it(config):
    """Close in, guidance points the camera at the docking port: a side aid facing the chase more squarely but
    outside the 10° field gives way to the docking-face aid inside it."""
    q_t = np.array([0.0, 0.0, 0.0, 1.0])
    x = np.array([30.0, 0.0, 40.0])  # 53° above the docking axis: the +z side aid faces more squarely
    assert choose_aid(LDEF, q_t, x, 10, {}) == 3
    port = Geometry().target_docking_tip
    q_c = pointing_attitude(port - (x + np.array([0.0, 0.0, 1.2])), 0.0)
    cam = make_camera(config, "long")
    assert choose_aid(LDEF, q_t, x, 10, {}, (q_c, cam)) == 0
