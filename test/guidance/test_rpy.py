"""RPY eq [39]–[42] on hand-computed geometries, the Euler prediction, and the error-rate signs."""
import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import CAMERA_OFFSET, LAMPS, TARGET_DOCKING_TIP
from avrd_guidance.core.rpy import (
    aid_centering_errors,
    euler_target_attitude,
    predicted_rpy_errors,
    rpy_error_rates,
    rpy_errors,
)

I3 = np.eye(3)
FACING = qt.from_ypr_deg(180.0, 0.0, 0.0)  # target x = primary −x: tip at (−5.15, 0, 0)
TIP_X = -TARGET_DOCKING_TIP[0]


def test_aligned_on_axis_gives_zero_errors():
    e = rpy_errors([-10.0, 0.0, 0.0], I3, qt.dcm(FACING), TARGET_DOCKING_TIP)
    assert np.allclose(e, 0.0, atol=1e-12)


def test_old_rpy_centres_the_lights_in_the_image():
    """Phase 2 (§V.A): yaw/pitch errors are the angles of the lamp pattern's centre from the boresight."""
    a_t = qt.dcm(FACING)
    # aligned on the axis: the camera (1.2 m up) looks straight at the lamps' centre (1.2 m up): no error
    assert np.allclose(aid_centering_errors([-20.0, 0.0, 0.0], I3, a_t, LAMPS, CAMERA_OFFSET), 0.0, atol=1e-12)
    # chase 2 m to the primary +y side: the lights are to the camera's left, as the fixture tip is
    x = np.array([-20.0, 2.0, 0.0])
    e = aid_centering_errors(x, I3, a_t, LAMPS, CAMERA_OFFSET)
    p = a_t.T @ LAMPS.mean(axis=0) - x - CAMERA_OFFSET  # camera → lamps' centre (chase axes = primary)
    assert e[2] == pytest.approx(np.arctan2(-p[1], p[0])) and e[1] == pytest.approx(0.0, abs=1e-12)
    assert np.sign(e[2]) == np.sign(rpy_errors(x, I3, a_t, TARGET_DOCKING_TIP)[2])
    # centring the lights is not aligning the fixtures: close in and off the axis the two goals differ
    x_near = np.array([-7.0, 1.5, 0.0])
    diff = aid_centering_errors(x_near, I3, a_t, LAMPS, CAMERA_OFFSET) - rpy_errors(x_near, I3, a_t, TARGET_DOCKING_TIP)
    assert np.degrees(abs(diff[2])) > 5.0
    # roll is eq [42] in both
    a_c = qt.dcm(qt.from_ypr_deg(0.0, 0.0, 30.0))
    assert aid_centering_errors([-20.0, 0.0, 0.0], a_c, a_t, LAMPS, CAMERA_OFFSET)[0] == pytest.approx(np.radians(30))


def test_same_attitude_is_half_a_turn_of_roll():
    """Docked alignment is chase y = −target y: a chase with the target's own attitude is 180° off in roll."""
    e = rpy_errors([-10.0, 0.0, 0.0], I3, I3, TARGET_DOCKING_TIP)
    assert abs(abs(e[0]) - np.pi) < 1e-12


def test_yaw_and_pitch_errors_of_offset_tip():
    d = -10.0 - TIP_X  # tip is 4.85 m ahead of the chase
    e_yaw = rpy_errors([-10.0, d, 0.0], I3, qt.dcm(FACING), TARGET_DOCKING_TIP)  # tip 4.85 m to the left
    assert e_yaw[2] == pytest.approx(np.radians(-45.0)) and e_yaw[1] == pytest.approx(0.0, abs=1e-12)
    e_pitch = rpy_errors([-10.0, 0.0, d], I3, qt.dcm(FACING), TARGET_DOCKING_TIP)  # tip 4.85 m above
    assert e_pitch[1] == pytest.approx(np.radians(45.0)) and e_pitch[2] == pytest.approx(0.0, abs=1e-12)


def test_roll_error_equals_chase_roll():
    a_c = qt.dcm(qt.from_ypr_deg(0.0, 0.0, 30.0))
    e = rpy_errors([-10.0, 0.0, 0.0], a_c, qt.dcm(FACING), TARGET_DOCKING_TIP)
    assert e[0] == pytest.approx(np.radians(30.0))


def test_prediction_moves_the_chase_one_cycle_with_thrusters_off():
    e = predicted_rpy_errors(np.array([-10.0, 0, 0, 0, 1.0, 0]), I3, FACING, np.zeros(3), TARGET_DOCKING_TIP)
    assert e[2] == pytest.approx(np.arctan2(c.CYCLE_DT, TIP_X + 10.0))


def test_euler_target_step_matches_hand_formula():
    w = np.array([0.0, 0.02, 0.0])
    q1 = euler_target_attitude(qt.IDENTITY, w, 2.0)
    hand = np.array([0.0, 0.5 * 0.02 * 2.0, 0.0, 1.0])
    assert np.allclose(q1, hand / np.linalg.norm(hand))


def test_error_rates_follow_chase_rotation():
    pos = np.array([-30.0, 0, 0, 0, 0, 0])
    for axis, idx in ((0, 0), (1, 1), (2, 2)):
        w = np.zeros(3)
        w[axis] = 0.01
        rates = rpy_error_rates(pos, qt.IDENTITY, w, FACING, np.zeros(3), TARGET_DOCKING_TIP)
        assert rates[idx] == pytest.approx(0.01, rel=0.02)
        assert np.allclose(np.delete(rates, idx), 0.0, atol=1e-4)
