"""INCRPA / XFORM and the attitude-filter stage: update algebra, sign trick, renormalisation, bad input."""
import math

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.noise_models import attitude_cov as atmcov
from avrd_common.types import NavMeasurement, ThrusterCommand
from avrd_estimation.config import AttitudeFilterConfig
from avrd_estimation.core.attitude_dynamics import prpesa
from avrd_estimation.core.attitude_filter import AttitudeFilterStage, attitude_error, incrpa, xform

T0 = 0.1
I_DIAG = np.array(c.TARGET_INERTIA_DIAG)


def _meas(t, q, r=None, valid=True, cycle=0):
    return NavMeasurement(cycle=cycle, t=t, valid=valid, target_attitude=np.asarray(q, float),
                          attitude_cov=atmcov(50.0) if r is None else r)


def _cmd(t):
    return ThrusterCommand(cycle=0, t=t, durations=np.zeros(14))


def test_xform_round_trip_and_identity_at_identity():
    rng = np.random.default_rng(20)
    a = rng.normal(size=(7, 7))
    p = a @ a.T
    t = qt.tmat(qt.normalize(rng.normal(size=4)))
    assert np.allclose(xform(xform(p, t), t, inverse=True), p)
    assert np.allclose(xform(p, qt.tmat(qt.IDENTITY)), p)


def test_first_update_with_uninformative_prior_takes_the_measurement():
    """PA = 10 on q: a 90° measurement must come out ≈ 90° (dividing by the norm would give ~70°)."""
    f = AttitudeFilterStage(AttitudeFilterConfig(), T0)
    q_m = qt.from_ypr_deg(0.0, 90.0, 0.0)
    est = f.update(_meas(T0, q_m))
    assert est.measurement_used and not est.valid  # one update is not yet "converged" (valid_after_updates)
    assert qt.angle_between_deg(est.state[:4], q_m) < 0.2
    assert abs(np.linalg.norm(est.state[:4]) - 1.0) < 1e-12
    e, p6 = attitude_error(est.state, est.cov, q_m, np.zeros(3))
    assert np.all(np.linalg.eigvalsh(est.cov) > 0)  # still positive definite after renormalisation
    assert p6[0, 0] < 2 * atmcov(50.0)[0, 0]  # the posterior attitude variance is about R


def test_incrpa_matches_a_plain_kalman_update_for_small_errors():
    rng = np.random.default_rng(21)
    q_hat = qt.normalize(rng.normal(size=4))
    x = np.concatenate([q_hat, [100.0, -50.0, 20.0]])
    a = rng.normal(size=(7, 7)) * 0.01
    p = a @ a.T + np.diag([1e-4] * 4 + [100.0] * 3)
    delta = np.array([0.003, -0.002, 0.001])
    q_m = qt.qmul(q_hat, np.append(delta, math.sqrt(1 - delta @ delta)))
    r = np.diag([1e-4, 1e-4, 1e-4, 1e-6])
    x_new, p_new, nis, nu = incrpa(x, p, q_m, r)
    # reference: linear KF on the body-frame error state with H = [I3 0]
    t = qt.tmat(q_hat)
    ps = xform(p, t)
    s = r[:3, :3] + ps[:3, :3]
    k = ps[:, :3] @ np.linalg.inv(s)
    assert np.allclose(nu, delta)
    assert math.isclose(nis, float(delta @ np.linalg.solve(s, delta)), rel_tol=1e-10)
    assert np.allclose(x_new[4:], x[4:] + k[4:] @ delta)
    dq = qt.qmul(qt.conj(q_hat), x_new[:4])
    assert np.allclose(dq[:3], k[:3] @ delta, atol=1e-9)
    p_ref = ps - k @ ps[:3, :]
    ps_new = xform(p_new, t)
    idx = [0, 1, 2, 4, 5, 6]
    assert np.allclose(ps_new[np.ix_(idx, idx)], p_ref[np.ix_(idx, idx)], rtol=1e-6, atol=1e-12)


def test_sign_trick_minus_q_is_the_same_measurement():
    rng = np.random.default_rng(22)
    x = np.concatenate([qt.normalize(rng.normal(size=4)), [10.0, 0.0, 0.0]])
    p = np.diag([1e-3] * 4 + [100.0] * 3)
    q_m = qt.normalize(x[:4] + 0.01 * rng.normal(size=4))
    r = atmcov(30.0)
    a = incrpa(x, p, q_m, r)
    b = incrpa(x, p, -q_m, r)
    assert np.allclose(a[0], b[0]) and np.allclose(a[1], b[1]) and math.isclose(a[2], b[2])


def test_filter_tracks_a_tumbling_target_and_learns_L():
    rng = np.random.default_rng(23)
    f = AttitudeFilterStage(AttitudeFilterConfig(), T0)
    q = qt.from_ypr_deg(20.0, 30.0, -40.0)
    w = np.array([0.2, 1.0, 0.3]) / np.linalg.norm([0.2, 1.0, 0.3]) * 2000 * c.DEG_H_TO_RAD_S
    L = qt.dcm(q).T @ (I_DIAG * w)
    i_inv = np.diag(1 / I_DIAG)
    t = T0
    v = atmcov(30.0)[0, 0]
    errs = []
    for k in range(80):
        d = math.sqrt(v) * rng.normal(size=3)
        est = f.update(_meas(t, qt.qmul(q, np.append(d, math.sqrt(1 - d @ d))), atmcov(30.0), cycle=k))
        assert est.measurement_used
        errs.append(np.linalg.norm(est.state[4:] - L) / np.linalg.norm(L))
        f.propagate(_cmd(t + 0.6333), t + c.CYCLE_DT)
        q = prpesa(np.concatenate([q, L]), np.eye(7), c.CYCLE_DT, i_inv, np.zeros(7), 0.1)[0][:4]
        t += c.CYCLE_DT
    assert errs[-1] < 0.5 * errs[5]
    assert qt.angle_between_deg(f.state[:4], q) < 5.0  # after the last propagation, same epoch as q
    e, p6 = attitude_error(f.state, f.cov, q, L)
    assert e @ np.linalg.solve(p6, e) < 30.0  # within a χ²₆ tail


def test_valid_means_converged_and_stays_while_dead_reckoning_is_short():
    """Valid after ``valid_after_updates`` used measurements; a short dead-reckoning leg keeps it."""
    cfg = AttitudeFilterConfig()
    f = AttitudeFilterStage(cfg, T0)
    t = T0
    for k in range(cfg.valid_after_updates):
        est = f.update(_meas(t, qt.IDENTITY, cycle=k))
        assert est.measurement_used and est.valid == (k + 1 >= cfg.valid_after_updates)
        f.propagate(_cmd(t + 0.6), t + c.CYCLE_DT)
        t += c.CYCLE_DT
    est = f.update(NavMeasurement(cycle=cfg.valid_after_updates, t=t, valid=False, reason="aid out of view"))
    assert not est.measurement_used and est.valid and "dead reckoning" in est.reason


def test_a_never_updated_filter_is_not_valid():
    f = AttitudeFilterStage(AttitudeFilterConfig(), T0)
    f.start(T0)
    est = f.update(NavMeasurement(cycle=0, t=T0, valid=False, reason="lamp 1 dead"))
    assert not est.valid and not est.measurement_used


def test_dead_reckoning_propagates_and_grows_the_covariance():
    f = AttitudeFilterStage(AttitudeFilterConfig(), T0)
    f.update(_meas(T0, qt.IDENTITY))
    f.propagate(_cmd(T0 + 0.6), T0 + c.CYCLE_DT)
    tr0 = np.trace(f.cov)
    est = f.update(NavMeasurement(cycle=1, t=T0 + c.CYCLE_DT, valid=False, reason="aid out of view"))
    assert not est.measurement_used and not est.valid and "dead reckoning" in est.reason  # never converged
    assert est.rejected_total == 0
    f.propagate(_cmd(T0 + c.CYCLE_DT + 0.6), T0 + 2 * c.CYCLE_DT)
    assert np.trace(f.cov) > tr0


def _bad_inputs():
    q = qt.from_ypr_deg(10, 0, 0)
    r = atmcov(50.0)
    asym = r.copy()
    asym[0, 1] = 1e-3
    neg = r.copy()
    neg[1, 1] = -1e-3
    return [
        ("nan quaternion", _meas(T0, [np.nan, 0, 0, 1], r)),
        ("non-unit quaternion", _meas(T0, q * 1.01, r)),
        ("covariance with NaN", _meas(T0, q, np.full((4, 4), np.nan))),
        ("asymmetric covariance", _meas(T0, q, asym)),
        ("indefinite covariance", _meas(T0, q, neg)),
        ("wrong-shape covariance", _meas(T0, q, np.eye(2))),
        ("stamp before epoch", _meas(T0 - 1.0, q, r)),
        ("stamp after epoch", _meas(T0 + 0.5, q, r)),
        ("nan stamp", _meas(float("nan"), q, r)),
    ]


@pytest.mark.parametrize("label, meas", _bad_inputs(), ids=[b[0] for b in _bad_inputs()])
def test_bad_measurements_are_refused_counted_and_leave_the_state(label, meas):
    f = AttitudeFilterStage(AttitudeFilterConfig(), T0)
    x0, p0 = f.state, f.cov
    est = f.update(meas)
    assert not est.measurement_used
    assert est.rejected_total == 1 and "rejected" in est.reason
    assert np.array_equal(f.state, x0) and np.array_equal(f.cov, p0)


def test_duplicate_measurement_and_bad_next_epoch_are_refused():
    f = AttitudeFilterStage(AttitudeFilterConfig(), T0)
    f.update(_meas(T0, qt.IDENTITY))
    x0, p0 = f.state, f.cov
    est = f.update(_meas(T0, qt.from_ypr_deg(30, 0, 0)))
    assert est.rejected_total == 1 and "duplicate" in est.reason
    f.propagate(_cmd(T0), T0 - 1.0)
    f.propagate(_cmd(T0), float("nan"))
    assert f.rejected_total == 3 and f.epoch == T0
    assert np.array_equal(f.state, x0) and np.array_equal(f.cov, p0)


def test_constructor_refuses_a_bad_t0():
    with pytest.raises(ValueError):
        AttitudeFilterStage(AttitudeFilterConfig(), float("nan"))
