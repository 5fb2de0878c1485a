"""FilterStage.step (both filters): the first measurement starts the filter at its epoch; each later one comes
after the propagation with the previous command; reset() is the same run again; the stage factories."""
import dataclasses

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import thruster_layout
from avrd_common.noise_models import attitude_cov, position_cov
from avrd_common.types import FilterInput, ImuSample, NavMeasurement, ThrusterCommand
from avrd_common.vehicle import VehicleModel
from avrd_estimation.config import AttitudeFilterConfig, EstimationConfig, PositionFilterConfig
from avrd_estimation.core.attitude_filter import AttitudeFilterStage
from avrd_estimation.core.filter_base import FilterStage
from avrd_estimation.core.position_filter import PositionFilterStage
from avrd_estimation.stage import make_attitude_filter, make_position_filter

T_FIRST = 5.1  # an epoch that is not the configuration's: the first measurement sets it
DELAY = c.COMMAND_OFFSET - c.MEASUREMENT_OFFSET


def _meas(k, valid=True, t0=T_FIRST):
    t = t0 + k * c.CYCLE_DT
    q_t = qt.from_ypr_deg(180.0 + 2.0 * k, 0.0, 0.0)
    return NavMeasurement(cycle=k, t=t, valid=valid, chase_position=np.array([-300.0 + k, 1.0, -2.0]),
                          position_cov=position_cov(300.0, qt.IDENTITY), target_attitude=q_t,
                          attitude_cov=attitude_cov(300.0), imu=ImuSample(t, qt.IDENTITY.copy(), np.zeros(3)))


def _cmd(k, t0=T_FIRST):
    d = np.zeros(14)
    d[[0, 5]] = (0.4, 0.2)
    return ThrusterCommand(cycle=k, t=t0 + k * c.CYCLE_DT + DELAY, durations=d)


def _position(t0=None):
    return PositionFilterStage(PositionFilterConfig(gravity_gradient=False), thruster_layout(), 2000.0, t0)


def _attitude(t0=None):
    return AttitudeFilterStage(AttitudeFilterConfig(), t0)


FILTERS = {"position": _position, "attitude": _attitude}


@pytest.mark.parametrize("make", FILTERS.values(), ids=FILTERS.keys())
def test_first_measurement_starts_the_filter_at_its_epoch(make):
    f = make()
    assert isinstance(f, FilterStage)
    with pytest.raises(RuntimeError):
        f.epoch  # noqa: B018 - no epoch before the first measurement
    x0, p0 = f.state, f.cov
    est = f.step(FilterInput(_meas(0), _cmd(0)))  # a command with the first measurement is not propagated
    assert f.epoch == est.t == T_FIRST and est.cycle == 0 and est.measurement_used
    assert est.valid == isinstance(f, PositionFilterStage)  # the attitude filter is valid once converged
    twin = make()
    twin.start(T_FIRST)
    assert np.array_equal(twin.state, x0) and np.array_equal(twin.cov, p0)  # start() leaves the state alone
    ref = twin.update(_meas(0))
    assert np.array_equal(est.state, ref.state) and np.array_equal(est.cov, ref.cov)


@pytest.mark.parametrize("make", FILTERS.values(), ids=FILTERS.keys())
def test_later_measurements_come_after_the_propagation_with_the_command(make):
    f, twin = make(), make()
    f.step(FilterInput(_meas(0)))
    twin.start(T_FIRST)
    twin.update(_meas(0))
    for k in range(1, 5):
        valid = k != 3  # one dead-reckoning cycle in the middle
        est = f.step(FilterInput(_meas(k, valid), _cmd(k - 1)))
        twin.propagate(_cmd(k - 1), _meas(k).t)
        ref = twin.update(_meas(k, valid))
        assert est.t == f.epoch == pytest.approx(T_FIRST + k * c.CYCLE_DT) and est.cycle == k
        assert est.measurement_used == valid and est.rejected_total == 0
        assert np.array_equal(est.state, ref.state) and np.array_equal(est.cov, ref.cov)


def test_position_step_uses_the_command_fired_between_the_epochs():
    f, coast = _position(), _position()
    for g in (f, coast):
        g.step(FilterInput(_meas(0, valid=False)))
    burn = f.step(FilterInput(_meas(1, valid=False), _cmd(0)))
    drift = coast.step(FilterInput(_meas(1, valid=False), ThrusterCommand(0, _cmd(0).t, np.zeros(14))))
    assert burn.state[3] - drift.state[3] == pytest.approx(360.0 * 0.4 / 2000.0, rel=1e-2)  # thruster 1, +x
    assert f.mass < coast.mass == 2000.0


@pytest.mark.parametrize("make", FILTERS.values(), ids=FILTERS.keys())
def test_constructor_t0_is_the_first_epoch(make):
    f = make(T_FIRST)
    assert f.epoch == T_FIRST
    est = f.step(FilterInput(_meas(0)))
    assert est.measurement_used and f.epoch == T_FIRST
    late = make(T_FIRST)  # with t0 set, the first step propagates like any later one
    est = late.step(FilterInput(_meas(1), _cmd(0)))
    assert est.measurement_used and late.epoch == pytest.approx(T_FIRST + c.CYCLE_DT)


@pytest.mark.parametrize("make", FILTERS.values(), ids=FILTERS.keys())
def test_reset_is_the_same_run_again(make):
    f = make()

    def run():
        out = [f.step(FilterInput(_meas(0)))]
        out += [f.step(FilterInput(_meas(k, k % 2 == 0), _cmd(k - 1))) for k in range(1, 4)]
        out.append(f.update(_meas(3)))  # a duplicate: refused and counted
        return out

    first = run()
    assert first[-1].rejected_total == 1
    f.reset()
    assert f.rejected_total == 0
    with pytest.raises(RuntimeError):
        f.epoch  # noqa: B018 - back to no epoch
    again = run()
    for a, b in zip(first, again, strict=True):
        assert a.t == b.t and a.reason == b.reason and a.rejected_total == b.rejected_total
        assert np.array_equal(a.state, b.state) and np.array_equal(a.cov, b.cov)


def test_factories_take_the_sections_and_the_vehicle_model():
    vehicle = VehicleModel(1950.0, c.SIDE_THRUST_PHASE2, c.AXIAL_THRUST)
    pf = make_position_filter(dataclasses.replace(EstimationConfig(), vehicle=vehicle))
    assert isinstance(pf, PositionFilterStage) and pf.mass == 1950.0
    assert np.array_equal(pf.layout.forces, thruster_layout(c.SIDE_THRUST_PHASE2).forces)
    with pytest.raises(RuntimeError):
        pf.epoch  # noqa: B018 - it starts at its first measurement
    with pytest.raises(ValueError, match="not resolved"):
        make_position_filter(EstimationConfig())  # the scenario layer must fill the vehicle model first
    af = make_attitude_filter(AttitudeFilterConfig(max_step_s=0.25))
    assert isinstance(af, AttitudeFilterStage) and af.config.max_step_s == 0.25
    with pytest.raises(RuntimeError):
        af.epoch  # noqa: B018
