"""The auxiliary sensors (issue 13 §2, §3): the RF aid and the accelerometers, truth → measurement.

Their errors match the covariance they state; the accelerometers' noise-free increments are the thrust the truth
applied; and switching either on changes no other random stream (the truth trajectory stays bit-identical).
"""
import math

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.run_config import RunConfig
from avrd_common.sensor_types import RangeDirection, VelocityIncrement, through_wire
from avrd_common.types import ChaseTruth, NavMeasurement, SimInput, ThrusterCommand
from avrd_sim.config import AccelerometerConfig, ChaseConfig, ImuConfig, RfConfig, SensorsConfig, TargetConfig
from avrd_sim.core.aux_sensors import Accelerometer, RfSensor
from avrd_sim.stage import make_sim

ON = SensorsConfig(rf=RfConfig(enabled=True), accelerometer=AccelerometerConfig(enabled=True))


def _chase(pos, q=None):
    return ChaseTruth(t=12.3, position=np.asarray(pos, dtype=float), velocity=np.zeros(3),
                      attitude=qt.IDENTITY.copy() if q is None else q, rate_body=np.zeros(3), mass=2000.0)


def test_rf_errors_match_the_stated_sigmas():
    cfg = RfConfig(enabled=True, range_sigma_m=0.2, range_sigma_rel=0.003, direction_sigma_deg=0.5)
    rf = RfSensor(cfg, 7)
    q = qt.from_ypr_deg(30.0, -10.0, 5.0)
    pos = np.array([-150.0, 20.0, -40.0])
    rho = float(np.linalg.norm(pos))
    u_true = qt.dcm(q) @ (-pos / rho)
    z_r, z_d = [], []
    for k in range(4000):
        m = rf.measure(k, _chase(pos, q))
        assert m.valid and m.range_sigma_m == pytest.approx(0.2 + 0.003 * rho)
        assert m.direction_sigma_rad == pytest.approx(math.radians(0.5))
        assert np.linalg.norm(m.direction_body) == pytest.approx(1.0)
        z_r.append((m.range_m - rho) / m.range_sigma_m)
        err = np.cross(u_true, m.direction_body)  # small rotation across the line of sight
        z_d.append(np.linalg.norm(err) ** 2 / m.direction_sigma_rad ** 2)
    assert abs(np.mean(z_r)) < 0.05 and np.var(z_r) == pytest.approx(1.0, abs=0.07)
    assert np.mean(z_d) == pytest.approx(2.0, abs=0.1)  # two axes across the line of sight


def test_rf_out_of_range_is_invalid_and_keeps_its_stream():
    a, b = RfSensor(RfConfig(enabled=True, max_range_m=100.0), 3), RfSensor(RfConfig(enabled=True), 3)
    far = a.measure(0, _chase([-300.0, 0.0, 0.0]))
    assert not far.valid and "out of range" in far.reason
    b.measure(0, _chase([-300.0, 0.0, 0.0]))
    near_a, near_b = a.measure(1, _chase([-50.0, 1.0, 0.0])), b.measure(1, _chase([-50.0, 1.0, 0.0]))
    assert near_a.range_m == near_b.range_m  # the same draws whatever happened before


def test_accelerometer_errors_match_the_stated_covariance():
    cfg = AccelerometerConfig(enabled=True, bias_sigma_mps2=2e-4, scale_factor_sigma=1e-3, velocity_random_walk=5e-4)
    q = qt.from_ypr_deg(10.0, 20.0, -30.0)
    dv = np.array([0.05, -0.02, 0.01])
    dp = 0.4 * dv
    nees = []
    for k in range(3000):
        acc = Accelerometer(cfg, 1000 + k)  # a new run: bias and scale factor drawn again
        m = acc.measure(1, _chase([-50.0, 0.0, 0.0], q), (12.3 - c.CYCLE_DT, dp, dv))
        assert m.valid and m.t_start == pytest.approx(12.3 - c.CYCLE_DT)
        e = np.concatenate([m.delta_p - dp, m.delta_v - dv])
        nees.append(float(e @ np.linalg.solve(m.cov, e)))
    assert np.mean(nees) == pytest.approx(6.0, abs=0.3)
    assert not Accelerometer(cfg, 1).measure(0, _chase([-50.0, 0.0, 0.0]), None).valid


def _burn(ci, seconds=0.5):
    d = np.zeros(14)
    d[0] = seconds  # thruster 1 (+x, 360 N)
    return ThrusterCommand(cycle=ci.cycle, t=ci.t0 + c.COMMAND_OFFSET, durations=d)


def _meas(ci):
    return NavMeasurement(cycle=ci.cycle, t=ci.t0 + c.MEASUREMENT_OFFSET, valid=True)


def _fly(sensors, chase=None, cycles=5):
    stage = make_sim(TargetConfig(), chase or ChaseConfig(), ImuConfig(), RunConfig(), 5, sensors=sensors)
    out = stage.step(SimInput())
    states, samples = [stage.truth.state_vector()], [(stage.rf, stage.accel, out.cycle)]
    for _ in range(cycles):
        ci = out.cycle
        out = stage.step(SimInput(_burn(ci), _meas(ci)))
        states.append(stage.truth.state_vector())
        samples.append((stage.rf, stage.accel, out.cycle))
    return states, samples


def test_switching_the_sensors_on_changes_no_other_stream():
    off, _ = _fly(None)
    on, samples = _fly(ON)
    assert all(np.array_equal(a, b) for a, b in zip(off, on, strict=True))
    rf, accel, ci = samples[0]
    assert rf.valid and not accel.valid and rf.cycle == accel.cycle == ci.cycle == 0
    assert all(s[1].valid and s[1].cycle == s[2].cycle for s in samples[1:])


def test_noise_free_accelerometer_reports_the_fired_thrust():
    quiet = SensorsConfig(accelerometer=AccelerometerConfig(enabled=True, bias_sigma_mps2=0.0, scale_factor_sigma=0.0,
                                                            velocity_random_walk=0.0))
    _, samples = _fly(quiet, ChaseConfig(thrust_error_sigma=0.0), cycles=3)
    for _, acc, ci in samples[1:]:
        epoch = ci.flashes[-1].chase
        assert acc.t == epoch.t and acc.t_start == pytest.approx(epoch.t - c.CYCLE_DT)
        # the 0.5 s burn from the command change: 360 N / ~2000 kg along the chase's +x, all inside the interval
        along = qt.dcm(epoch.attitude).T @ np.array([1.0, 0.0, 0.0])
        assert float(acc.delta_v @ along) == pytest.approx(c.AXIAL_THRUST * 0.5 / epoch.mass, rel=2e-3)
        # its effect on position at the epoch: Δv times the time from the burn's middle to the epoch
        lever = c.CYCLE_DT - (c.COMMAND_OFFSET - c.MEASUREMENT_OFFSET) - 0.25
        assert float(acc.delta_p @ along) == pytest.approx(float(acc.delta_v @ along) * lever, rel=5e-3)


def test_through_wire_keeps_every_field():
    rf = RangeDirection(3, 1.0 / 3.0, True, 12.5, np.array([0.6, 0.8, 0.0]), 0.1, 0.003, "")
    w = through_wire(rf)
    assert w.t == pytest.approx(1.0 / 3.0, abs=1e-9) and w.range_m == 12.5 and np.array_equal(w.direction_body,
                                                                                           rf.direction_body)
    acc = VelocityIncrement(3, 2.0, True, 0.7, np.ones(3), np.ones(3), np.eye(6))
    wa = through_wire(acc)
    assert wa.t_start == pytest.approx(0.7, abs=1e-9) and np.array_equal(wa.cov, np.eye(6))
