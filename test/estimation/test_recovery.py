"""Lock-out recovery: mutually consistent gated measurements re-initialise a filter; outliers never do."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import thruster_layout
from avrd_common.noise_models import attitude_cov
from avrd_common.types import ImuSample, NavMeasurement, ThrusterCommand
from avrd_estimation.config import AttitudeFilterConfig, PositionFilterConfig
from avrd_estimation.core.attitude_filter import AttitudeFilterStage
from avrd_estimation.core.filter_base import ConsistentRejections
from avrd_estimation.core.position_filter import PositionFilterStage

T0 = 0.1
R_POS = np.eye(3) * 0.01  # 10 cm
NO_GG = PositionFilterConfig(gravity_gradient=False, initial_state=(-50.0, 0.0, 0.0, 0.0, 0.0, 0.0))


def _cmd(t: float) -> ThrusterCommand:
    return ThrusterCommand(cycle=0, t=t, durations=np.zeros(14))


def _pos_meas(k: int, z) -> NavMeasurement:
    t = T0 + k * c.CYCLE_DT
    imu = ImuSample(t=t, attitude=np.asarray(qt.IDENTITY, float), rate_body=np.zeros(3))
    return NavMeasurement(cycle=k, t=t, valid=True, chase_position=np.asarray(z, float), position_cov=R_POS, imu=imu)


def test_the_fit_finds_offset_and_drift_and_tells_agreement_from_outliers():
    rej = ConsistentRejections(needed=4, probability=0.99)
    a, b = np.array([2.0, -1.0, 0.5]), np.array([0.1, 0.0, -0.05])
    r = np.eye(3) * 1e-4
    for k in range(6):  # only the latest 4 count
        rej.add(float(k), a + b * (k - 5.0), r)
    assert len(rej.t) == 4
    fit = rej.consistent()
    assert fit is not None
    assert np.allclose(fit[0], a) and np.allclose(fit[2], b)
    rej.clear()
    rng = np.random.default_rng(1)
    for k in range(4):  # scattered outliers: metres apart with centimetre noise
        rej.add(float(k), rng.normal(scale=3.0, size=3), r)
    assert rej.consistent() is None
    assert ConsistentRejections(needed=0, probability=0.99).fit() is None  # recovery off


def _converged_position_filter(cfg: PositionFilterConfig, n: int = 6) -> tuple[PositionFilterStage, int]:
    f = PositionFilterStage(cfg, thruster_layout(), 2000.0, T0)
    for k in range(n):
        if k:
            f.propagate(_cmd(T0 + (k - 1) * c.CYCLE_DT + 0.6), T0 + k * c.CYCLE_DT)
        est = f.update(_pos_meas(k, (-50.0, 0.0, 0.0)))
        assert est.measurement_used
    return f, n


def test_a_drifted_position_filter_recovers_from_consistent_measurements():
    """The truth jumps 3 m (what a long dead-reckoning leg does to the estimate): the gate rejects it, and after
    ``recovery_after`` consistent rejections the filter takes it, says so, and P_rr becomes R."""
    cfg = NO_GG
    f, k = _converged_position_filter(cfg)
    est = None
    for i in range(cfg.recovery_after):
        f.propagate(_cmd(T0 + (k - 1) * c.CYCLE_DT + 0.6), T0 + k * c.CYCLE_DT)
        est = f.update(_pos_meas(k, (-50.0, 3.0, 0.0)))
        k += 1
        if i < cfg.recovery_after - 1:
            assert not est.measurement_used and not est.recovered
    assert est is not None and est.recovered and est.recoveries_total == 1
    assert np.allclose(est.state[:3], (-50.0, 3.0, 0.0), atol=1e-6)
    assert np.allclose(est.cov[:3, :3], R_POS)
    f.propagate(_cmd(T0 + (k - 1) * c.CYCLE_DT + 0.6), T0 + k * c.CYCLE_DT)
    after = f.update(_pos_meas(k, (-50.0, 3.0, 0.0)))
    assert after.measurement_used and not after.recovered and after.recoveries_total == 1


def test_outliers_never_trigger_a_recovery_and_recovery_can_be_off():
    for cfg, offsets in ((NO_GG, [(0, 4, 0), (0, -4, 0), (4, 0, 3), (0, 0, -5), (-4, 4, 0)]),
                         (dataclasses.replace(NO_GG, recovery_after=0), [(0, 3, 0)] * 5)):
        f, k = _converged_position_filter(cfg)
        for d in offsets:
            f.propagate(_cmd(T0 + (k - 1) * c.CYCLE_DT + 0.6), T0 + k * c.CYCLE_DT)
            est = f.update(_pos_meas(k, np.array([-50.0, 0.0, 0.0]) + d))
            k += 1
            assert not est.measurement_used and not est.recovered and est.recoveries_total == 0
        assert np.allclose(est.state[:3], (-50.0, 0.0, 0.0), atol=0.05)


def _att_meas(k: int, q) -> NavMeasurement:
    return NavMeasurement(cycle=k, t=T0 + k * c.CYCLE_DT, valid=True, target_attitude=np.asarray(q, float),
                          attitude_cov=attitude_cov(30.0))


@pytest.mark.parametrize("consistent", [True, False])
def test_the_attitude_gate_rejects_a_wrong_branch_and_recovers_only_from_agreement(consistent):
    """Gate on by default: a 60° measurement after convergence is refused; three that agree re-initialise q
    (and the estimate is not valid again until it has re-converged)."""
    cfg = AttitudeFilterConfig()
    assert cfg.gate_enabled
    f = AttitudeFilterStage(cfg, T0)
    k = 0
    for k in range(6):
        if k:
            f.propagate(_cmd(T0 + k * c.CYCLE_DT - 0.6), T0 + k * c.CYCLE_DT)
        assert f.update(_att_meas(k, qt.IDENTITY)).valid == (k + 1 >= cfg.valid_after_updates)
    wrong = [qt.from_ypr_deg(60.0, 0.0, 0.0)] * 3 if consistent else \
        [qt.from_ypr_deg(60.0, 0.0, 0.0), qt.from_ypr_deg(0.0, -50.0, 0.0), qt.from_ypr_deg(0.0, 0.0, 70.0)]
    for i, q in enumerate(wrong):
        k += 1
        f.propagate(_cmd(T0 + k * c.CYCLE_DT - 0.6), T0 + k * c.CYCLE_DT)
        est = f.update(_att_meas(k, q))
        if i < 2 or not consistent:
            assert not est.measurement_used and not est.recovered and est.valid  # the estimate stands
    if consistent:
        assert est.recovered and est.recoveries_total == 1 and not est.valid
        assert qt.angle_between_deg(est.state[:4], wrong[0]) < 1.0
    else:
        assert est.recoveries_total == 0 and qt.angle_between_deg(est.state[:4], qt.IDENTITY) < 1.0


@pytest.mark.parametrize("precise", [True, False])
def test_the_recovery_takes_a_drift_only_as_far_as_the_measurements_can_tell_it(precise):
    """Three consistent rejections moving 0.5 m/s: after precise ones (R 10 cm) the velocity is free to follow
    and the measurements that follow bring it in; ones of R σ 100 m (the paper sensor at 250 m), whose drift's σ is
    ~60 m/s, hardly move it."""
    sigma = 0.1 if precise else 100.0
    r = np.eye(3) * sigma**2
    cfg = NO_GG
    f = PositionFilterStage(cfg, thruster_layout(), 2000.0, T0)
    for k in range(8):  # converged with measurements of the same R
        if k:
            f.propagate(_cmd(T0 + (k - 1) * c.CYCLE_DT + 0.6), T0 + k * c.CYCLE_DT)
        f.update(dataclasses.replace(_pos_meas(k, (-50.0, 0.0, 0.0)), position_cov=r))
    jump = 8.0 * sigma
    est = None
    for i in range(cfg.recovery_after):
        k = 8 + i
        f.propagate(_cmd(T0 + (k - 1) * c.CYCLE_DT + 0.6), T0 + k * c.CYCLE_DT)
        z = (-50.0, jump + 0.5 * i * c.CYCLE_DT, 0.0)
        est = f.update(dataclasses.replace(_pos_meas(k, z), position_cov=r))
    assert est is not None and est.recovered
    if precise:  # P_vv inflated: the measurements the gate passes again bring the velocity in
        assert est.cov[4, 4] > 1e-4
        for i in range(4):
            k = 8 + cfg.recovery_after + i
            f.propagate(_cmd(T0 + (k - 1) * c.CYCLE_DT + 0.6), T0 + k * c.CYCLE_DT)
            z = (-50.0, jump + 0.5 * (cfg.recovery_after + i) * c.CYCLE_DT, 0.0)
            est = f.update(dataclasses.replace(_pos_meas(k, z), position_cov=r))
            assert est.measurement_used
        assert est.state[4] == pytest.approx(0.5, abs=0.1)
    else:
        assert abs(est.state[4]) < 0.2
