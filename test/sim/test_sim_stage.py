"""SimStage (the truth stage): one step closes cycle k and opens k+1; a lost target ends the run first."""
import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common.outcomes import Outcome
from avrd_common.run_config import RunConfig
from avrd_common.types import NavMeasurement, SimInput, ThrusterCommand
from avrd_sim.config import ChaseConfig, ImuConfig, TargetConfig, thruster_layout_of
from avrd_sim.core.sim_stage import SimStage
from avrd_sim.stage import make_sim

EXACT = ChaseConfig(thrust_error_sigma=0.0)


def _stage(run=None, chase=EXACT, seed=3) -> SimStage:
    return make_sim(TargetConfig(), chase, ImuConfig(), run or RunConfig(), seed)


def _burn(ci, seconds=0.5, lens="long"):
    d = np.zeros(14)
    d[0] = seconds  # thruster 1 (+x, 360 N)
    return ThrusterCommand(cycle=ci.cycle, t=ci.t0 + c.COMMAND_OFFSET, durations=d, lens=lens)


def _meas(ci, valid):
    return NavMeasurement(cycle=ci.cycle, t=ci.t0 + c.MEASUREMENT_OFFSET, valid=valid,
                          reason="" if valid else "lamp 2 (flash 0) invalid: no blob")


def test_first_step_opens_cycle_0_and_later_steps_close_and_open():
    stage = _stage()
    out = stage.step(SimInput())
    ci = out.cycle
    assert out.end is None and out.fuel_used_kg == 0.0
    assert ci.cycle == 0 and ci.t0 == 0.0 and len(ci.flashes) == 4 and stage.cycle == 0
    assert stage.truth.t == pytest.approx(c.COMMAND_OFFSET)  # the truth waits at the command change
    out = stage.step(SimInput(_burn(ci, lens="short"), _meas(ci, True)))
    assert out.end is None and out.cycle.cycle == 1 and stage.cycle == 1
    assert out.cycle.t0 == pytest.approx(c.CYCLE_DT) and out.cycle.lens == "short"
    assert out.fuel_used_kg == pytest.approx(c.FUEL_PER_IMPULSE * 360.0 * 0.5, rel=1e-9)


def test_step_matches_the_truth_model_driven_by_hand():
    """step = end_cycle(command) then begin_cycle(), the order the lockstep graph runs."""
    stage, twin = _stage(), _stage()
    ci = stage.step(SimInput()).cycle
    ci_twin = twin.truth.begin_cycle()
    for _ in range(3):
        ci = stage.step(SimInput(_burn(ci, 0.3), _meas(ci, True))).cycle
        twin.truth.end_cycle(_burn(ci_twin, 0.3))
        ci_twin = twin.truth.begin_cycle()
        assert ci.cycle == ci_twin.cycle and ci.t0 == ci_twin.t0
        assert np.array_equal(ci.flashes[-1].chase.position, ci_twin.flashes[-1].chase.position)
    assert np.array_equal(stage.truth.state_vector(), twin.truth.state_vector())


def test_lost_target_ends_the_run_before_the_command_is_applied():
    run = RunConfig(lost_target_after_s=2.0)
    stage, seen = _stage(run), _stage(run)
    ci = stage.step(SimInput()).cycle
    ci_seen = seen.step(SimInput()).cycle
    for _ in range(2):  # invalid at 0.1 s and 1.33 s: 1.23 s without the aid, not yet lost
        out = stage.step(SimInput(_burn(ci), _meas(ci, False)))
        assert out.end is None
        ci = out.cycle
        ci_seen = seen.step(SimInput(_burn(ci_seen), _meas(ci_seen, True))).cycle
    t_before, fuel_before, state = stage.truth.t, stage.truth.fuel_used, stage.truth.state_vector()
    out = stage.step(SimInput(_burn(ci, 1.0, lens="short"), _meas(ci, False)))  # 2.47 s blind: lost
    assert out.cycle is None and out.end is not None and out.end.outcome is Outcome.TARGET_LOST
    assert stage.truth.outcome is out.end
    # the command was never applied: no thrust, no time, no cycle, no lens change
    assert out.end.t == t_before and stage.truth.t == t_before and stage.cycle == ci.cycle
    assert out.fuel_used_kg == fuel_before == out.end.fuel_used_kg
    assert np.array_equal(stage.truth.state_vector(), state) and stage.truth.lens == "long"
    # the same cycle with a valid measurement: the command acts and the run goes on
    out_seen = seen.step(SimInput(_burn(ci_seen, 1.0, lens="short"), _meas(ci_seen, True)))
    assert out_seen.end is None and out_seen.cycle.lens == "short" and out_seen.fuel_used_kg > fuel_before


def test_no_measurement_skips_the_monitor_but_a_command_is_required():
    stage = _stage(RunConfig(lost_target_after_s=0.5))
    ci = stage.step(SimInput()).cycle
    for _ in range(3):  # no measurement: nothing to feed the lost-target monitor
        out = stage.step(SimInput(_burn(ci, 0.0)))
        assert out.end is None
        ci = out.cycle
    with pytest.raises(ValueError, match="command"):
        stage.step(SimInput(None, _meas(ci, True)))


def test_truth_outcome_ends_the_run_with_no_new_cycle():
    stage = _stage(RunConfig(time_limit_s=2.0))
    ci = stage.step(SimInput()).cycle
    out = stage.step(SimInput(_burn(ci, 0.0), _meas(ci, True)))  # 1.23 s: opens cycle 1 (ends at 1.97 s)
    assert out.end is None
    out = stage.step(SimInput(_burn(out.cycle, 0.0), _meas(out.cycle, True)))
    assert out.cycle is None and out.end.outcome is Outcome.TIME_LIMIT and out.end.t == 2.0


def test_reset_is_the_same_run_again():
    stage = _stage(RunConfig(lost_target_after_s=2.0), chase=ChaseConfig(thrust_error_sigma=0.05))

    def fly():
        outs = [stage.step(SimInput())]
        while outs[-1].end is None:
            ci = outs[-1].cycle
            outs.append(stage.step(SimInput(_burn(ci, 0.2), _meas(ci, False))))
        return outs

    first = fly()
    assert first[-1].end.outcome is Outcome.TARGET_LOST
    stage.reset()
    assert stage.truth.outcome is None and stage.truth.t == 0.0 and stage.cycle == 0
    again = fly()
    assert len(again) == len(first) and again[-1].end == first[-1].end
    for a, b in zip(first[:-1], again[:-1], strict=True):
        assert np.array_equal(a.cycle.flashes[-1].chase.position, b.cycle.flashes[-1].chase.position)
        assert np.array_equal(a.cycle.imu.attitude, b.cycle.imu.attitude)


def test_make_sim_flies_the_chase_sections_thrusters():
    phase2 = ChaseConfig(side_thrust_n=c.SIDE_THRUST_PHASE2, thrust_error_sigma=0.0)
    assert thruster_layout_of(phase2).forces.tolist() == [360.0] + [45.0] * 12 + [360.0]
    for chase, side in ((phase2, c.SIDE_THRUST_PHASE2), (EXACT, c.SIDE_THRUST_PHASE3)):
        stage = _stage(chase=chase)
        ci = stage.step(SimInput()).cycle
        d = np.zeros(14)
        d[[1, 2]] = 0.5  # thrusters 2 + 3: a pure +y side force
        out = stage.step(SimInput(ThrusterCommand(ci.cycle, ci.t0 + c.COMMAND_OFFSET, d), _meas(ci, True)))
        assert out.fuel_used_kg == pytest.approx(c.FUEL_PER_IMPULSE * 2 * side * 0.5, rel=1e-9)
