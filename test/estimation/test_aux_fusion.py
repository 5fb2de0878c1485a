"""The position filter with the auxiliary sensors (issue 13 §2, §3): the RF range/direction update and PROPES with
the accelerometer increments in place of the commanded thrust."""
import dataclasses

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.faults import FaultsConfig
from avrd_common.noise_models import position_cov
from avrd_common.run_config import RunConfig
from avrd_common.sensor_types import VelocityIncrement
from avrd_common.types import FilterInput, ImuSample, NavMeasurement, SimInput, ThrusterCommand
from avrd_estimation.config import PositionFilterConfig
from avrd_estimation.core.position_filter import PositionFilterStage, incorp, rf_measurement
from avrd_sim.config import (
    AccelerometerConfig,
    ChaseConfig,
    ImuConfig,
    RfConfig,
    SensorsConfig,
    TargetConfig,
    thruster_layout_of,
)
from avrd_sim.core.aux_sensors import RfSensor
from avrd_sim.stage import make_sim


def _chase(pos, q):
    from avrd_common.types import ChaseTruth
    return ChaseTruth(t=7.0, position=np.asarray(pos, dtype=float), velocity=np.zeros(3), attitude=q,
                      rate_body=np.zeros(3), mass=2000.0)


@pytest.mark.parametrize("pos", [(-250.0, 30.0, -10.0), (-20.0, 2.0, 3.0)])
def test_rf_update_is_consistent_against_a_matched_model(pos):
    """NEES of the RF measurement against its R, and of the updated estimate against its P: both χ²₃ (mean 3)."""
    rng = np.random.default_rng(4)
    sensor = RfSensor(RfConfig(enabled=True), 11)
    q = qt.from_ypr_deg(20.0, 5.0, -3.0)
    x_true = np.concatenate([pos, [0.1, -0.05, 0.0]])
    p0 = np.diag([25.0, 25.0, 25.0, 0.01, 0.01, 0.01])
    l0 = np.linalg.cholesky(p0)
    nees_z, nees_x = [], []
    for k in range(2000):
        m = sensor.measure(k, _chase(pos, q))
        z, r = rf_measurement(m, qt.dcm(q).T)
        e = z - x_true[:3]
        nees_z.append(float(e @ np.linalg.solve(r, e)))
        x0 = x_true + l0 @ rng.standard_normal(6)
        res = incorp(x0, p0, z, r, None)
        d = res.x - x_true
        nees_x.append(float(d @ np.linalg.solve(res.p, d)))
        assert np.all(np.diag(res.p)[:3] < np.diag(p0)[:3])
    assert np.mean(nees_z) == pytest.approx(3.0, abs=0.2)
    assert np.mean(nees_x) == pytest.approx(6.0, abs=0.35)  # 6 states: the velocity is untouched (mean 3 + 3)


def _meas(k, t, valid, imu_q):
    return NavMeasurement(cycle=k, t=t, valid=valid, reason="" if valid else "lamp lost",
                          chase_position=np.array([-100.0, 1.0, 0.0]), position_cov=position_cov(100.0, qt.IDENTITY),
                          imu=ImuSample(t, imu_q, np.zeros(3)))


@pytest.mark.parametrize("policy", ["no_video", "always"])
def test_rf_is_fused_when_the_video_is_not_used(policy):
    cfg = PositionFilterConfig(gravity_gradient=False, initial_state=(-100.0, 1.0, 0.0, 0.0, 0.0, 0.0),
                               rf_fusion=policy)
    f = PositionFilterStage(cfg, thruster_layout_of(ChaseConfig()), 2000.0)
    rf = RfSensor(RfConfig(enabled=True), 2).measure(0, _chase([-100.0, 1.0, 0.0], qt.IDENTITY.copy()))
    rf = dataclasses.replace(rf, t=0.1)
    est = f.step(FilterInput(_meas(0, 0.1, False, qt.IDENTITY.copy())), rf, None)
    assert est.measurement_used and est.reason.startswith("rf range/direction used")
    assert "lamp lost" in est.reason
    assert np.trace(est.cov[:3, :3]) < sum(cfg.initial_cov_diag[:3])
    g = PositionFilterStage(cfg, thruster_layout_of(ChaseConfig()), 2000.0)
    est = g.step(FilterInput(_meas(0, 0.1, True, qt.IDENTITY.copy())), rf, None)
    assert est.measurement_used and (est.reason.startswith("rf") == (policy == "always"))


def test_a_bad_rf_sample_is_refused_and_counted():
    f = PositionFilterStage(PositionFilterConfig(), thruster_layout_of(ChaseConfig()), 2000.0)
    rf = RfSensor(RfConfig(enabled=True), 2).measure(0, _chase([-300.0, 1.0, 0.0], qt.IDENTITY.copy()))
    rf = dataclasses.replace(rf, t=0.1, range_m=float("nan"))
    est = f.step(FilterInput(_meas(0, 0.1, False, qt.IDENTITY.copy())), rf, None)
    assert not est.measurement_used and est.rejected_total == 1 and "rf refused" in est.reason


def _dead_reckon(use_accel: bool, bias: float, cycles: int = 8, accel_cfg: AccelerometerConfig | None = None,
                 durations=(0.6, 0.3, 0.3), full: bool = False):
    """Truth with a thrust-bias fault and accelerometers, the filter dead-reckoning from the exact start: the
    velocity error and NEES at the end."""
    sensors = SensorsConfig(accelerometer=accel_cfg or AccelerometerConfig(enabled=True))
    chase = ChaseConfig()
    sim = make_sim(TargetConfig(), chase, ImuConfig(), RunConfig(), 9, faults=FaultsConfig(thrust_bias=bias),
                   sensors=sensors)
    out = sim.step(SimInput())
    epoch = out.cycle.flashes[-1].chase
    x0 = np.concatenate([epoch.position, epoch.velocity])
    cfg = PositionFilterConfig(initial_state=tuple(x0), initial_cov_diag=(1e-6,) * 3 + (1e-8,) * 3)
    f = PositionFilterStage(cfg, thruster_layout_of(chase), float(epoch.mass))
    cmd = None
    for _ in range(cycles):
        ci = out.cycle
        t = ci.flashes[-1].chase.t
        meas = NavMeasurement(cycle=ci.cycle, t=t, valid=False, reason="aid out of view", imu=ci.imu)
        est = f.step(FilterInput(meas, cmd), None, sim.accel if use_accel else None)
        d = np.zeros(14)
        d[[0, 1, 2]] = durations  # +x and +y firings every cycle
        cmd = ThrusterCommand(cycle=ci.cycle, t=ci.t0 + c.COMMAND_OFFSET, durations=d)
        out = sim.step(SimInput(cmd, meas))
    truth = out.cycle.flashes[-1].chase
    ci = out.cycle
    est = f.step(FilterInput(NavMeasurement(cycle=ci.cycle, t=truth.t, valid=False, imu=ci.imu), cmd), None,
                 sim.accel if use_accel else None)
    e = est.state - np.concatenate([truth.position, truth.velocity])
    if full:
        return est
    return float(np.linalg.norm(e[3:])), float(e @ np.linalg.solve(est.cov, e))


def test_accelerometers_replace_the_commanded_thrust_under_a_thrust_bias():
    err_cmd, nees_cmd = _dead_reckon(False, 0.2)
    err_acc, nees_acc = _dead_reckon(True, 0.2)
    assert err_cmd > 0.05  # 20 % strong thrusters, 8 cycles of firings: the commanded propagation is off
    assert err_acc < 0.02 * err_cmd
    assert nees_cmd > 100.0 and nees_acc < 30.0  # and the accelerometer-based covariance still covers the error


def test_accelerometers_without_a_fault_are_consistent_and_better():
    err_cmd, _ = _dead_reckon(False, 0.0)
    errs, nees = zip(*(_dead_reckon(True, 0.0, cycles=6) for _ in range(1)), strict=True)
    assert errs[0] < err_cmd and nees[0] < 30.0


def test_a_mismatched_accelerometer_interval_is_refused_and_the_command_used():
    sensors = SensorsConfig(accelerometer=AccelerometerConfig(enabled=True))
    cfg = PositionFilterConfig(gravity_gradient=False)
    f = PositionFilterStage(cfg, thruster_layout_of(ChaseConfig()), 2000.0)
    q = qt.IDENTITY.copy()
    f.step(FilterInput(_meas(0, 0.1, False, q)))
    d = np.zeros(14)
    d[0] = 0.5
    cmd = ThrusterCommand(cycle=0, t=0.1 + c.COMMAND_OFFSET - c.MEASUREMENT_OFFSET, durations=d)
    bad = VelocityIncrement(1, 0.1 + c.CYCLE_DT, True, 0.0, np.zeros(3), np.zeros(3), np.eye(6) * 1e-6)
    est = f.step(FilterInput(_meas(1, 0.1 + c.CYCLE_DT, False, q), cmd), None, bad)
    assert est.rejected_total == 1 and "accelerometer refused" in est.reason
    assert est.state[3] > 0.05  # the commanded +x burn was propagated
    assert sensors.accelerometer.enabled


def test_short_pulses_keep_the_commanded_model_where_it_knows_better():
    """10 ms pulses: the commanded thrust's error (3 % of 1e-3 m/s) is far below the accelerometers' noise, so the
    combination stays with the command: its velocity covariance is no larger than the commanded one's."""
    pulses = (0.0, 0.01, 0.01)
    cmd = _dead_reckon(False, 0.0, durations=pulses, full=True)
    fused = _dead_reckon(True, 0.0, durations=pulses, full=True)
    assert np.trace(fused.cov[3:, 3:]) <= np.trace(cmd.cov[3:, 3:]) * (1 + 1e-9)
    assert np.allclose(fused.state, cmd.state, atol=1e-4)
