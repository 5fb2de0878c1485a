"""Gravity gradient in the non-rotating primary frame agrees with the analytic Clohessy–Wiltshire solution."""
import numpy as np
from scipy.linalg import expm

from avrd_common import constants as c
from avrd_common.geometry import Geometry, thruster_layout
from avrd_sim.config import ChaseConfig, ImuConfig, TargetConfig
from avrd_sim.core import orbit
from avrd_sim.core.chase import chase_derivative
from avrd_sim.core.rk4 import rk4_step_floats
from avrd_sim.core.truth import TruthModel

N = c.MEAN_MOTION
STATE0 = np.array([-300.0, 25.0, 40.0, 0.12, -0.08, 0.05])


def test_cw_matrix_matches_matrix_exponential_of_hill_equations():
    # LVLH x along-track, y normal, z radial: ẍ = −2n ż, ÿ = −n² y, z̈ = 3n² z + 2n ẋ
    a = np.zeros((6, 6))
    a[:3, 3:] = np.eye(3)
    a[3, 5] = -2 * N
    a[4, 1] = -N * N
    a[5, 2] = 3 * N * N
    a[5, 3] = 2 * N
    for dt in (10.0, 300.0, 2000.0):
        assert np.allclose(orbit.cw_matrix(dt), expm(a * dt), rtol=1e-9, atol=1e-9)


def test_frame_transforms_round_trip_and_rotate_with_the_orbit():
    for t in (0.0, 123.0, 4000.0):
        back = orbit.lvlh_to_primary(t, orbit.primary_to_lvlh(t, STATE0))
        assert np.allclose(back, STATE0, atol=1e-12)
    # the radial axis of LVLH is R̂(t); a point fixed in LVLH moves in primary with velocity ω × r
    t = 500.0
    lv = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    prim = orbit.lvlh_to_primary(t, lv)
    assert np.allclose(prim[:3], 10.0 * orbit.radial_unit(t))
    assert np.allclose(prim[3:], np.cross([0.0, N, 0.0], prim[:3]))


def test_gravity_gradient_vectorises_and_pulls_radially_apart():
    r = np.array([[0.0, 0.0, 100.0], [100.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
    a = orbit.gravity_gradient(0.0, r)
    assert np.allclose(a, [orbit.gravity_gradient(0.0, ri) for ri in r])
    assert np.allclose(a[0], [0, 0, 2 * N * N * 100])  # radial: +2n²z
    # in a non-rotating frame a horizontal offset is pulled back (−n² r); CW's along-track freedom comes
    # from the rotating frame's centrifugal term, not from gravity
    assert np.allclose(a[1], [-N * N * 100, 0, 0]) and np.allclose(a[2], [0, -N * N * 100, 0])
    # a quarter orbit later the radial direction is primary +x
    assert np.allclose(orbit.gravity_gradient(np.pi / (2 * N), r[1]), [2 * N * N * 100, 0, 0])


def _coast_chase_derivative(state0: np.ndarray, t_end: float, h: float) -> np.ndarray:
    y = list(state0) + [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, c.EMPTY_MASS + 100.0]
    t = 0.0
    for _ in range(round(t_end / h)):
        y = rk4_step_floats(lambda tt, yy: chase_derivative(tt, yy, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0), t, y, h)
        t += h
    return np.array(y[:6])


def test_coasting_chase_matches_cw_over_300_s():
    got = _coast_chase_derivative(STATE0, 300.0, c.FLASH_DT)
    cw = orbit.cw_propagate_primary(0.0, STATE0, 300.0)
    straight = np.concatenate([STATE0[:3] + 300.0 * STATE0[3:], STATE0[3:]])
    assert np.linalg.norm(cw[:3] - straight[:3]) > 5.0  # the gradient matters at this range
    assert np.allclose(got[:3], cw[:3], atol=1e-6)
    assert np.allclose(got[3:], cw[3:], atol=1e-8)


def test_truth_model_coast_matches_cw_from_a_late_start():
    cfg = ChaseConfig(initial_position_m=tuple(STATE0[:3]), initial_velocity_mps=tuple(STATE0[3:]),
                      initial_position_sigma_m=(0.0, 0.0, 0.0), initial_velocity_sigma_mps=(0.0, 0.0, 0.0))
    m = TruthModel(TargetConfig(), cfg, ImuConfig(), thruster_layout(), Geometry(), seed=3, time_limit=2000.0)
    m.advance(900.0)  # so the 300 s window starts with the radial axis well away from primary z
    s0 = np.concatenate([m.chase_truth().position, m.chase_truth().velocity])
    m.advance(300.0)
    s1 = np.concatenate([m.chase_truth().position, m.chase_truth().velocity])
    cw = orbit.cw_propagate_primary(900.0, s0, 300.0)
    assert m.outcome is None and m.t == 1200.0
    assert np.allclose(s1[:3], cw[:3], atol=1e-6) and np.allclose(s1[3:], cw[3:], atol=1e-8)
