"""SETGOL (anticipation, RK2, margins, goal) and MODGOL (detour, clearance) on hand-computed cases."""
import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import CHASE_DOCKING_TIP, TARGET_DOCKING_TIP
from avrd_guidance.config import GuidanceConfig
from avrd_guidance.core.modgol import closest_interior_approach, cylinder_distance, modify_goal
from avrd_guidance.core.setgol import (
    anticipation_time,
    misalignment_allowance,
    predict_attitude_rk2,
    set_goal,
    sigma_margin,
)

CFG = GuidanceConfig()
FACING = qt.from_ypr_deg(180.0, 0.0, 0.0)
INV_I = 1.0 / np.asarray(c.TARGET_INERTIA_DIAG)


def test_anticipation_is_point_two_seconds_per_metre_capped_at_twenty():
    assert anticipation_time(50.0, CFG) == pytest.approx(10.0)
    assert anticipation_time(150.0, CFG) == pytest.approx(20.0)
    assert anticipation_time(0.0, CFG) == 0.0


def test_rk2_prediction_matches_exact_principal_tumble():
    w = np.array([0.0, 4000.0 * c.DEG_H_TO_RAD_S, 0.0])
    q0 = qt.from_ypr_deg(30.0, 10.0, 5.0)
    l_primary = qt.dcm(q0).T @ (np.asarray(c.TARGET_INERTIA_DIAG) * w)
    q = predict_attitude_rk2(q0, l_primary, INV_I, 20.0)
    assert qt.angle_between_deg(q, qt.integrate_body_rate(q0, w, 20.0)) < 1e-3
    assert qt.angle_between_deg(q, q0) > 20.0  # it really moved (22° in 20 s)


def test_sigma_margin_uses_trace_beyond_twelve_metres():
    cov = np.diag([1.0, 4.0, 4.0])
    assert sigma_margin(cov, 50.0, CFG) == pytest.approx(2.0 * 3.0)
    assert sigma_margin(cov, 10.0, CFG) == 0.0


def test_misalignment_allowance_ramp():
    assert misalignment_allowance(CFG.misalign_start_deg, CFG) == 0.0
    mid = 0.5 * (CFG.misalign_start_deg + CFG.misalign_full_deg)
    assert misalignment_allowance(mid, CFG) == pytest.approx(19.5 / 2)
    assert misalignment_allowance(170.0, CFG) == pytest.approx(19.5)


def test_goal_is_on_the_axis_at_fixture_length_plus_margins():
    args = (np.array([-30.0, 0, 0]), np.eye(3), FACING, np.zeros(3))
    g = set_goal(*args, np.zeros((3, 3)), TARGET_DOCKING_TIP, CHASE_DOCKING_TIP, CFG)
    assert np.allclose(g.position, [-TARGET_DOCKING_TIP[0] - CHASE_DOCKING_TIP[0], 0, 0])
    assert g.misalignment_deg == pytest.approx(0.0, abs=1e-6) and np.allclose(g.velocity, 0.0)
    g2 = set_goal(*args, np.diag([1.0, 4.0, 4.0]), TARGET_DOCKING_TIP, CHASE_DOCKING_TIP, CFG)
    assert g2.position[0] == pytest.approx(g.position[0] - 6.0)


def test_old_system_goal_has_no_misalignment_allowance():
    """Phase 2 heads for the port itself: the misalignment allowance is one of Phase 3's SETGOL margins."""
    a_c = qt.dcm(qt.from_ypr_deg(90.0, 0.0, 0.0))  # 90° misaligned
    args = (np.array([-30.0, 0, 0]), a_c, FACING, np.zeros(3), np.zeros((3, 3)), TARGET_DOCKING_TIP, CHASE_DOCKING_TIP)
    old = set_goal(*args, CFG, anticipate=False, misalign_margin=False)
    new = set_goal(*args, CFG, anticipate=False)
    assert old.misalign_allowance_m == 0.0 and new.misalign_allowance_m == pytest.approx(19.5)
    assert np.allclose(old.position, [-TARGET_DOCKING_TIP[0] - CHASE_DOCKING_TIP[0], 0, 0])
    assert old.misalignment_deg == pytest.approx(90.0)


def test_misaligned_chase_gets_the_allowance_and_anticipated_tumbling_goal_moves():
    w = np.array([0.0, 0.0, 1000.0 * c.DEG_H_TO_RAD_S])
    l_primary = qt.dcm(FACING).T @ (np.asarray(c.TARGET_INERTIA_DIAG) * w)
    a_c = qt.dcm(qt.from_ypr_deg(90.0, 0.0, 0.0))  # chase x along primary +y: 90° misaligned
    g = set_goal(np.array([-30.0, 0, 0]), a_c, FACING, l_primary, np.zeros((3, 3)),
                 TARGET_DOCKING_TIP, CHASE_DOCKING_TIP, CFG)
    # misalignment is measured against the anticipated axis (turned by ω t_a = 1.67°)
    assert g.misalignment_deg == pytest.approx(90.0 - np.degrees(w[2] * 6.0), rel=1e-4)
    assert g.misalign_allowance_m == pytest.approx(19.5)
    assert g.anticipation_s == pytest.approx(6.0)
    # the axis has turned by ω t_a about z, and the goal velocity is ω × goal
    assert np.degrees(np.arccos(-g.axis[0])) == pytest.approx(np.degrees(w[2] * 6.0), rel=1e-3)
    assert np.allclose(g.velocity, np.cross([0, 0, w[2]], g.position), atol=1e-9)


def test_modgol_keeps_a_clear_goal():
    m = modify_goal(np.array([-30.0, 0, 0]), np.array([-6.65, 0, 0]), 12.0)
    assert not m.modified and np.allclose(m.goal, [-6.65, 0, 0])


def test_modgol_far_side_goal_goes_to_the_tangent_point():
    start = np.array([-30.0, 0, 0])
    m = modify_goal(start, np.array([20.0, 0.0, 0.0]), 12.0, step_deg=20.0)
    assert m.modified and m.closest_approach == pytest.approx(0.0)
    assert np.linalg.norm(m.goal) == pytest.approx(12.0)
    assert (m.goal - start) @ m.goal == pytest.approx(0.0, abs=1e-9)  # tangent from the chase
    ang = np.degrees(np.arccos(m.goal @ start / (12.0 * 30.0)))
    assert ang == pytest.approx(np.degrees(np.arccos(12.0 / 30.0)))


def test_modgol_inside_safe_radius_backs_out_on_the_circle():
    start = np.array([-8.0, 0.0, 0.0])
    m = modify_goal(start, np.array([20.0, 1.0, 0.0]), 12.0, step_deg=20.0)
    assert m.modified and np.linalg.norm(m.goal) == pytest.approx(12.0)
    assert np.degrees(np.arccos(m.goal @ start / (12.0 * 8.0))) == pytest.approx(20.0)
    assert m.goal[1] > 0.0  # turned toward the goal's side


def test_closest_interior_approach_and_cylinder_distance():
    assert closest_interior_approach(np.array([-10.0, 5, 0]), np.array([10.0, 5, 0]), np.zeros(3)) == pytest.approx(5.0)
    assert closest_interior_approach(np.array([-10.0, 0, 0]), np.array([-5.0, 0, 0]), np.zeros(3)) == np.inf
    pts = np.array([[10.0, 0, 0], [0, 5.0, 0], [6.0, 4.0, 0], [0, 0, 0]])
    assert np.allclose(cylinder_distance(pts, 4.55, 2.15), [5.45, 2.85, np.hypot(1.45, 1.85), -2.15])
