"""INCORP / KALGAN / UPDCOV / PROPES and the position-filter stage."""
import dataclasses
import math

import numpy as np
import pytest
from scipy.stats import chi2

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import thruster_layout
from avrd_common.noise_models import position_cov as estcov
from avrd_common.types import ImuSample, NavMeasurement, ThrusterCommand
from avrd_estimation.config import PositionFilterConfig
from avrd_estimation.core import propes
from avrd_estimation.core.position_filter import PositionFilterStage, gate_threshold, incorp

T0 = 0.1
LAYOUT = thruster_layout()
DELAY = c.COMMAND_OFFSET - c.MEASUREMENT_OFFSET
NO_GG = PositionFilterConfig(gravity_gradient=False)


def _imu(t, q=qt.IDENTITY):
    return ImuSample(t=t, attitude=np.asarray(q, float), rate_body=np.zeros(3))


def _meas(t, z=(-300.0, 0.0, 0.0), r=None, valid=True, q=qt.IDENTITY, cycle=0):
    return NavMeasurement(cycle=cycle, t=t, valid=valid, chase_position=np.asarray(z, float),
                          position_cov=np.eye(3) * 4.0 if r is None else r, imu=_imu(t, q))


def _cmd(t, on=None):
    d = np.zeros(14)
    for j, dur in (on or {}).items():
        d[j] = dur
    return ThrusterCommand(cycle=0, t=t, durations=d)


def test_gate_threshold_is_the_chi2_quantile():
    assert math.isclose(gate_threshold(0.999), chi2.ppf(0.999, 3))
    assert 16.0 < gate_threshold(0.999) < 16.5


def test_incorp_is_the_textbook_kalman_update():
    rng = np.random.default_rng(30)
    a = rng.normal(size=(6, 6))
    p = a @ a.T + np.eye(6)
    x = rng.normal(size=6)
    z = x[:3] + rng.normal(size=3)
    r = np.diag([2.0, 0.5, 0.5])
    res = incorp(x, p, z, r, gate=None)
    h = np.hstack([np.eye(3), np.zeros((3, 3))])
    k = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
    assert res.accepted
    assert np.allclose(res.x, x + k @ (z - x[:3]))
    assert np.allclose(res.p, (np.eye(6) - k @ h) @ p)
    assert math.isclose(res.nis, (z - x[:3]) @ np.linalg.solve(p[:3, :3] + r, z - x[:3]))


def test_gate_uses_p_plus_r_and_counts_rejections():
    f = PositionFilterStage(dataclasses.replace(NO_GG, initial_cov_diag=(0.01,) * 3 + (1e-4,) * 3), LAYOUT, 2000.0, T0)
    # innovation 2 m: 20σ of P_rr alone (P-only test would reject) but 1σ of P + R with R = 4 m²
    est = f.update(_meas(T0, (-298.0, 0.0, 0.0)))
    assert est.measurement_used and est.nis < 2.0
    f.propagate(_cmd(T0 + DELAY), T0 + c.CYCLE_DT)
    x0, p0 = f.state, f.cov
    est = f.update(_meas(T0 + c.CYCLE_DT, (-250.0, 0.0, 0.0)))  # 25σ of S: ridiculous
    assert not est.measurement_used and "gated" in est.reason and est.rejected_total == 1
    assert est.nis > gate_threshold(0.999)
    assert np.array_equal(f.state, x0) and np.array_equal(f.cov, p0)


def test_free_drift_is_phi_p_phit_plus_q():
    cfg = dataclasses.replace(NO_GG, initial_state=(-100.0, 5.0, 0.0, 0.2, -0.1, 0.05))
    f = PositionFilterStage(cfg, LAYOUT, 2000.0, T0)
    p0 = f.cov
    f.propagate(_cmd(T0 + DELAY), T0 + 2.0)
    phi = np.eye(6)
    phi[:3, 3:] = 2.0 * np.eye(3)
    q = np.diag([cfg.q_position_m2] * 3 + [cfg.q_velocity_m2s2] * 3) * (2.0 / c.CYCLE_DT)
    assert np.allclose(f.state, phi @ np.array(cfg.initial_state))
    assert np.allclose(f.cov, phi @ p0 @ phi.T + q)


def test_thrust_is_rotated_by_the_imu_attitude_and_uses_mass():
    q_yaw90 = qt.from_ypr_deg(90.0, 0.0, 0.0)  # chase +x along primary +y
    cfg = dataclasses.replace(NO_GG, initial_state=(-100.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    f = PositionFilterStage(cfg, LAYOUT, 2000.0, T0)
    f.update(_meas(T0, (-100.0, 0.0, 0.0), valid=False, q=q_yaw90))
    p_before = f.cov
    f.propagate(_cmd(T0 + DELAY, {0: 0.5}), T0 + c.CYCLE_DT)  # thruster 1: +x body, 360 N
    dv = 360.0 * 0.5 / (2000.0 - 0.5 * c.FUEL_PER_IMPULSE * 360.0 * 0.5)
    assert np.allclose(f.state[3:], [0.0, dv, 0.0], atol=1e-9)
    t_after = c.CYCLE_DT - DELAY - 0.5  # coasting after the burn
    assert math.isclose(f.state[1], dv * (0.25 + t_after), rel_tol=1e-9)
    assert math.isclose(f.mass, 2000.0 - c.FUEL_PER_IMPULSE * 360.0 * 0.5)
    # thrust uncertainty: magnitude error along the firing direction only (primary y)
    dp = f.cov - p_before
    dq = NO_GG.q_velocity_m2s2 * 1.0
    assert math.isclose(dp[4, 4] - dq, (0.03 * 360.0 * 0.5 / 2000.0) ** 2, rel_tol=1e-3)
    # across it: the chase attitude's uncertainty at mid-firing, σ_θ² = σ_q² + (σ_ω τ)² (rotation-aware PROPES)
    tau = DELAY + 0.25
    s_th2 = math.radians(NO_GG.imu_attitude_sigma_deg) ** 2 + (math.radians(NO_GG.imu_rate_sigma_deg_s) * tau) ** 2
    for axis in (3, 5):
        assert math.isclose(dp[axis, axis] - dq, (360.0 * 0.5 / 2000.0) ** 2 * s_th2, rel_tol=1e-2)


def test_the_one_attitude_model_adds_nothing_across_the_thrust():
    """``rotation_aware: false`` (the listing's PROPES): no cross-axis term without a misalignment."""
    cfg = dataclasses.replace(NO_GG, rotation_aware=False, initial_state=(-100.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    f = PositionFilterStage(cfg, LAYOUT, 2000.0, T0)
    f.update(_meas(T0, (-100.0, 0.0, 0.0), valid=False, q=qt.from_ypr_deg(90.0, 0.0, 0.0)))
    p_before = f.cov
    f.propagate(_cmd(T0 + DELAY, {0: 0.5}), T0 + c.CYCLE_DT)
    dp, dq = f.cov - p_before, NO_GG.q_velocity_m2s2
    assert abs(dp[3, 3] - dq) < 1e-12 and abs(dp[5, 5] - dq) < 1e-12


def test_a_rotating_chase_turns_its_thrust_through_the_firing():
    """IMU rate about z: the velocity increment is the thrust integrated along the turning body x, not the
    start attitude's (what the one-attitude model would give)."""
    rate = math.radians(2.0)  # 2 deg/s, as close in
    imu = ImuSample(t=T0, attitude=np.asarray(qt.IDENTITY, float), rate_body=np.array([0.0, 0.0, rate]))
    out = {}
    for aware in (True, False):
        cfg = dataclasses.replace(NO_GG, rotation_aware=aware, initial_state=(-100.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        f = PositionFilterStage(cfg, LAYOUT, 2000.0, T0)
        f.update(NavMeasurement(cycle=0, t=T0, valid=False, imu=imu))
        f.propagate(_cmd(T0 + DELAY, {0: 0.5}), T0 + c.CYCLE_DT)
        out[aware] = f.state[3:].copy()
    a0, a1 = rate * DELAY, rate * (DELAY + 0.5)  # body x angle at the start and end of the burn
    dv = np.linalg.norm(out[False])
    expected = dv * np.array([np.sin(a1) - np.sin(a0), np.cos(a0) - np.cos(a1), 0.0]) / (a1 - a0)
    assert np.allclose(out[True], expected, rtol=1e-3, atol=1e-7)
    assert out[False][1] == pytest.approx(0.0, abs=1e-12)


def test_a_firing_straddling_two_intervals_is_integrated_and_correlated():
    f = PositionFilterStage(NO_GG, LAYOUT, 2000.0, T0)
    f.update(_meas(T0, valid=False))
    f.propagate(_cmd(T0 + DELAY, {13: 1.2}), T0 + c.CYCLE_DT)  # thruster 14 (−x) fires 1.2 s
    assert len(f._aug) == 1  # its error is carried into the next interval
    f.update(_meas(T0 + c.CYCLE_DT, valid=False))
    f.propagate(_cmd(T0 + c.CYCLE_DT + DELAY), T0 + 2 * c.CYCLE_DT)
    assert f._aug == []
    m_mean = 2000.0 - 0.5 * c.FUEL_PER_IMPULSE * 360.0 * 1.2
    assert math.isclose(f.state[3], -360.0 * 1.2 / m_mean, rel_tol=1e-6)
    # one random constant over 1.2 s: velocity variance grows with (σ F t / m)², not the sum of the pieces
    dq = 2 * NO_GG.q_velocity_m2s2
    full = (0.03 * 360.0 * 1.2 / m_mean) ** 2
    assert math.isclose(f.cov[3, 3] - 0.03 - dq, full, rel_tol=1e-3)


def test_propes_covariance_matches_monte_carlo():
    cfg = PositionFilterConfig(q_position_m2=0.0, q_velocity_m2s2=0.0, initial_cov_diag=(1e-10,) * 6,
                               thrust_rel_sigma=0.1, thrust_misalignment_sigma_deg=3.0)
    q_c = qt.from_ypr_deg(20.0, 10.0, 5.0)
    cmds = [{0: 1.2, 5: 0.9, 2: 0.3}, {13: 1.0, 5: 0.2}]
    f = PositionFilterStage(cfg, LAYOUT, 2000.0, T0)
    for k in range(2):
        tk = T0 + k * c.CYCLE_DT
        f.update(_meas(tk, valid=False, q=q_c))
        f.propagate(_cmd(tk + DELAY, cmds[k]), tk + c.CYCLE_DT)
    rng = np.random.default_rng(31)
    rot = qt.dcm(q_c).T
    sig, mis = cfg.thrust_sigmas(), math.radians(3.0)
    xs = []
    for _ in range(1500):
        x, m, fir = np.array(cfg.initial_state), 2000.0, []
        for k in range(2):
            tk = T0 + k * c.CYCLE_DT
            for j, d in cmds[k].items():
                f_nom = LAYOUT.force_matrix[:, j]
                cov = propes.firing_error_cov(f_nom, sig[j], mis)
                fir.append(propes.Firing((k, j), tk + DELAY, tk + DELAY + d,
                                         f_nom + rng.multivariate_normal(np.zeros(3), cov), np.linalg.norm(f_nom), cov))
            res = propes.propagate(x, tk, tk + c.CYCLE_DT, fir, rot, m, cfg.fuel_per_impulse, 1800.0,
                                   cfg.mean_motion, 0.0)
            x, m = res.x, res.mass
        xs.append(x)
    xs = np.array(xs)
    s = np.cov(xs.T)
    ratio = np.diag(s) / np.diag(f.cov)
    assert np.all(np.abs(ratio - 1.0) < 0.12), ratio  # 1500 samples: σ of a variance ratio ≈ 3.7 %
    corr = f.cov / np.sqrt(np.outer(np.diag(f.cov), np.diag(f.cov)))
    corr_mc = s / np.sqrt(np.outer(np.diag(s), np.diag(s)))
    assert np.allclose(corr, corr_mc, atol=0.1)


def test_gravity_gradient_in_the_mean():
    n = c.MEAN_MOTION
    cfg = PositionFilterConfig(initial_state=(0.0, 0.0, 100.0, 0.0, 0.0, 0.0), orbit_epoch_s=T0)
    f = PositionFilterStage(cfg, LAYOUT, 2000.0, T0)
    f.propagate(_cmd(T0 + DELAY), T0 + 10.0)
    # radial offset: a = 2 n² z outward (t ≪ 1/n): z(t) ≈ z0 (1 + n² t²)
    assert math.isclose(f.state[2], 100.0 * (1.0 + n * n * 100.0), rel_tol=1e-6)
    assert math.isclose(f.state[5], 100.0 * 2 * n * n * 10.0, rel_tol=1e-3)
    g = propes.gravity_gradient_matrix(0.0, n)
    assert np.allclose(g @ [0, 0, 1.0], [0, 0, 2 * n * n]) and np.allclose(g @ [0, 1.0, 0], [0, -n * n, 0])


def test_filter_converges_on_consistent_measurements():
    rng = np.random.default_rng(32)
    f = PositionFilterStage(PositionFilterConfig(), LAYOUT, 2000.0, T0)
    truth = np.array([-280.0, 15.0, -10.0])
    for k in range(40):
        t = T0 + k * c.CYCLE_DT
        r = estcov(np.linalg.norm(truth), qt.IDENTITY)
        z = truth + np.linalg.cholesky(r) @ rng.normal(size=3)
        est = f.update(_meas(t, z, r, cycle=k))
        f.propagate(_cmd(t + DELAY), t + c.CYCLE_DT)
    e = est.state[:3] - truth
    assert e @ np.linalg.solve(est.cov[:3, :3], e) < chi2.ppf(0.999, 3)
    assert np.sqrt(est.cov[1, 1]) < 0.5 * np.sqrt(r[1, 1]) and est.rejected_total == 0  # it averages


def _bad_measurements():
    r = np.eye(3)
    asym = r.copy()
    asym[0, 2] = 0.5
    return [
        ("nan position", _meas(T0, (np.nan, 0.0, 0.0), r)),
        ("wrong-length position", NavMeasurement(0, T0, True, chase_position=np.zeros(2), position_cov=r)),
        ("nan covariance", _meas(T0, r=np.full((3, 3), np.nan))),
        ("asymmetric covariance", _meas(T0, r=asym)),
        ("indefinite covariance", _meas(T0, r=np.diag([1.0, -1.0, 1.0]))),
        ("stamp before epoch", _meas(T0 - 0.5)),
        ("stamp after epoch", _meas(T0 + 0.5)),
    ]


@pytest.mark.parametrize("label, meas", _bad_measurements(), ids=[b[0] for b in _bad_measurements()])
def test_bad_measurements_are_refused_counted_and_leave_the_state(label, meas):
    f = PositionFilterStage(PositionFilterConfig(), LAYOUT, 2000.0, T0)
    x0, p0 = f.state, f.cov
    est = f.update(meas)
    assert not est.measurement_used and est.rejected_total == 1 and "rejected" in est.reason
    assert np.array_equal(f.state, x0) and np.array_equal(f.cov, p0)


def test_bad_imu_is_refused_and_the_last_attitude_kept():
    f = PositionFilterStage(NO_GG, LAYOUT, 2000.0, T0)
    q = qt.from_ypr_deg(90.0, 0.0, 0.0)
    f.update(_meas(T0, valid=False, q=q))
    f.propagate(_cmd(T0 + DELAY), T0 + c.CYCLE_DT)
    est = f.update(_meas(T0 + c.CYCLE_DT, valid=False, q=q * 1.1))  # non-unit
    assert est.rejected_total == 1 and "IMU refused" in est.reason
    f.propagate(_cmd(T0 + c.CYCLE_DT + DELAY, {0: 0.5}), T0 + 2 * c.CYCLE_DT)
    assert f.state[4] > 0.08 and abs(f.state[3]) < 1e-12  # still thrusting along primary +y


@pytest.mark.parametrize(
    "durations, t_cmd",
    [(np.full(14, np.nan), T0 + DELAY), (-np.ones(14), T0 + DELAY), (np.zeros(13), T0 + DELAY),
     (np.ones(14) * 0.1, T0 - 1.0), (np.ones(14) * 0.1, float("nan"))],
)
def test_bad_commands_are_refused_but_time_still_moves(durations, t_cmd):
    f = PositionFilterStage(NO_GG, LAYOUT, 2000.0, T0)
    f.update(_meas(T0, valid=False))
    f.propagate(ThrusterCommand(cycle=0, t=t_cmd, durations=durations), T0 + c.CYCLE_DT)
    assert f.rejected_total == 1 and f.epoch == T0 + c.CYCLE_DT
    assert f.mass == 2000.0 and np.allclose(f.state, NO_GG.initial_state)  # nothing fired
    est = f.update(_meas(T0 + c.CYCLE_DT, valid=False))
    assert "command refused" in est.reason


def test_bad_next_epoch_and_duplicates_leave_the_state():
    f = PositionFilterStage(PositionFilterConfig(), LAYOUT, 2000.0, T0)
    f.update(_meas(T0))
    x0, p0 = f.state, f.cov
    assert "duplicate" in f.update(_meas(T0)).reason
    f.propagate(_cmd(T0 + DELAY), T0)
    f.propagate(_cmd(T0 + DELAY), float("inf"))
    assert f.rejected_total == 3 and f.epoch == T0
    assert np.array_equal(f.state, x0) and np.array_equal(f.cov, p0)


def test_dead_reckoning_grows_the_covariance():
    f = PositionFilterStage(PositionFilterConfig(), LAYOUT, 2000.0, T0)
    traces = []
    for k in range(5):
        t = T0 + k * c.CYCLE_DT
        est = f.update(_meas(t, valid=k == 0))
        traces.append(np.trace(est.cov))
        f.propagate(_cmd(t + DELAY, {6: 0.4}), t + c.CYCLE_DT)
    assert np.all(np.diff(traces) > 0) and "dead reckoning" in est.reason


def test_constructor_refuses_bad_arguments():
    with pytest.raises(ValueError):
        PositionFilterStage(PositionFilterConfig(), LAYOUT, -1.0, T0)
    with pytest.raises(ValueError):
        PositionFilterStage(PositionFilterConfig(), LAYOUT, 2000.0, float("nan"))


def test_firing_before_any_imu_sample_adds_isotropic_uncertainty_and_no_mean():
    f = PositionFilterStage(NO_GG, LAYOUT, 2000.0, T0)
    p0 = f.cov
    f.propagate(_cmd(T0 + DELAY, {0: 0.5}), T0 + c.CYCLE_DT)
    assert np.allclose(f.state[3:], 0.0)
    dv = np.diag(f.cov - p0)[3:] - NO_GG.q_velocity_m2s2
    assert np.allclose(dv, dv[0]) and dv[0] > (360.0 * 0.5 / 2000.0) ** 2 * 0.99
