"""Oracle guidance closes the loop: docks from 50 m and 300 m, static and tumbling, without touching the body."""
import dataclasses

import numpy as np
import pytest
from guidance_harness import TruthFed, cycle_input, guidance_config, pointing_attitude, run

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry, thruster_layout
from avrd_common.types import ChaseTruth, GuidanceInput, TargetTruth
from avrd_guidance.config import GuidanceConfig
from avrd_guidance.core.oracle import OracleGuidance

LAYOUT, GEOM = thruster_layout(), Geometry()
FACING = qt.from_ypr_deg(180.0, 0.0, 0.0)  # docking face (+x target) toward a chase on primary −x


def _oracle(allocation: str = "modern") -> OracleGuidance:
    """The oracle with proportional pulses (``modern``; the docking laws' own tests) or SELECT/TABLE2's
    whole-interval firing (``table2``, the report's)."""
    return OracleGuidance(guidance_config(GuidanceConfig(allocation=allocation)), GEOM)


def _step(cycle, t_cmd, chase, target):
    """One oracle command for the truth (chase, target) as the 4th flash of a cycle commanding at t_cmd."""
    return _oracle().step(GuidanceInput(truth=cycle_input(cycle, t_cmd, chase, target))).command


def _check_docked(res, t_limit):
    assert res.docked and not res.crashed, res
    assert res.durations_ok
    assert res.t < t_limit
    assert res.contact_speed < 0.12
    assert res.misalignment_deg < 10.0
    assert res.min_clearance > 0.0


@pytest.mark.parametrize(
    ("start", "rate_deg_h", "t_limit"),
    [((-50.0, 0.0, 0.0), 0.0, 150.0), ((-50.0, 0.0, 0.0), 1000.0, 150.0),
     ((-300.0, 0.0, 0.0), 0.0, 280.0), ((-300.0, 0.0, 0.0), 1000.0, 280.0), ((-300.0, 0.0, 0.0), 100.0, 300.0)],
)
def test_docks_with_static_and_pitch_tumbling_target(start, rate_deg_h, t_limit):
    res = run(TruthFed(_oracle()).step, LAYOUT, GEOM, np.array(start), FACING, (0.0, rate_deg_h, 0.0), t_max=t_limit)
    _check_docked(res, t_limit)
    assert res.fuel < 20.0


def test_goes_around_when_starting_behind_the_target():
    """Docking face pointing away: MODGOL's circular detour, then the axial approach, and no collision."""
    res = run(TruthFed(_oracle()).step, LAYOUT, GEOM, np.array([-50.0, 0.0, 0.0]), qt.IDENTITY, t_max=280.0)
    _check_docked(res, 280.0)
    assert "detour" in res.modes


def test_off_axis_start_with_fast_tumble():
    res = run(TruthFed(_oracle()).step, LAYOUT, GEOM, np.array([-50.0, 20.0, 0.0]), qt.from_ypr_deg(150.0, 0.0, 0.0),
              (0.0, 1000.0, 0.0), t_max=280.0)
    _check_docked(res, 280.0)


def _truth(pos, vel=(0.0, 0.0, 0.0), q_t=FACING, w_t=(0.0, 0.0, 0.0)):
    pos = np.asarray(pos, dtype=float)
    chase = ChaseTruth(0.0, pos, np.asarray(vel, dtype=float), pointing_attitude(pos), np.zeros(3), 2000.0)
    w_t = np.asarray(w_t, dtype=float)
    target = TargetTruth(0.0, q_t, qt.dcm(q_t).T @ (np.asarray(c.TARGET_INERTIA_DIAG) * w_t), w_t)
    return chase, target


def test_on_axis_at_rest_fires_forward_only_and_picks_the_lens():
    far = _step(0, 0.7, *_truth([-30.0, 0.0, 0.0]))
    assert far.lens == "long" and far.hold_reason == ""
    assert far.durations[0] > 0.0 and np.count_nonzero(far.durations) == 1  # thruster 1: +x body
    assert far.durations.max() <= c.CYCLE_DT
    near = _step(0, 0.7, *_truth([-12.0, 0.0, 0.0]))
    assert near.lens == "short"


def test_closing_too_fast_brakes_with_the_aft_facing_thruster():
    cmd = _step(0, 0.7, *_truth([-10.0, 0.0, 0.0], vel=(1.0, 0.0, 0.0)))
    assert cmd.durations[13] > 0.0 and cmd.durations[0] == 0.0  # thruster 14: −x body


def test_non_finite_truth_holds():
    chase, target = _truth([-30.0, 0.0, 0.0])
    chase.position = np.array([np.nan, 0.0, 0.0])
    out = _oracle().step(GuidanceInput(truth=cycle_input(3, 1.0, chase, target)))
    cmd = out.command
    assert cmd.hold_reason and not cmd.durations.any() and cmd.cycle == 3
    assert out.status.mode == "hold" and out.status.hold_reason == cmd.hold_reason and out.status.cycle == 3


def test_docks_when_fed_the_4th_flash_truth_like_the_node():
    """The node hands over the truth at the measurement epoch, 0.6333 s before the command time."""
    oracle, epoch = TruthFed(_oracle()), {}

    def step(cycle, t_cmd, chase, target):
        ch, tg = epoch.get("truth", (chase, target))
        assert ch.t <= t_cmd
        return oracle.step(cycle, t_cmd, ch, tg)

    res = run(step, LAYOUT, GEOM, np.array([-50.0, 10.0, 0.0]), FACING, (0.0, 1000.0, 0.0), t_max=200.0,
              on_epoch=lambda ch, tg: epoch.__setitem__("truth", (ch, tg)))
    _check_docked(res, 200.0)


def test_cycle_time_and_truth_come_from_the_cycle_input():
    """The oracle commands at t0 + COMMAND_OFFSET, for the cycle's number, from its 4th flash's truth."""
    chase, target = _truth([-30.0, 0.0, 0.0])
    ci = cycle_input(5, 0.0, chase, target)
    ci.t0 = 5 * c.CYCLE_DT
    bad = dataclasses.replace(chase, position=np.array([np.nan, 0.0, 0.0]))
    ci.flashes[0] = dataclasses.replace(ci.flashes[0], chase=bad)  # earlier flashes are not read
    out = _oracle().step(GuidanceInput(truth=ci))
    assert out.command.cycle == out.status.cycle == 5 and out.command.hold_reason == ""
    assert out.command.t == out.status.t == pytest.approx(5 * c.CYCLE_DT + c.COMMAND_OFFSET, abs=1e-12)
    assert out.status.profile == "oracle" and out.status.mass_kg == chase.mass
    assert out.status.range_m == pytest.approx(30.0)  # at rest: the 4th flash's position, carried to t_cmd
    with pytest.raises(ValueError):
        _oracle().step(GuidanceInput())  # no truth


def test_reset_forgets_the_previous_command():
    chase, target = _truth([-30.0, 0.0, 0.0])
    o = _oracle()
    fresh = o.step(GuidanceInput(truth=cycle_input(0, 0.7, chase, target))).command
    o.step(GuidanceInput(truth=cycle_input(1, 0.7 + c.CYCLE_DT, chase, target)))  # its pulse is "unseen" next
    o.reset()
    again = o.step(GuidanceInput(truth=cycle_input(0, 0.7, chase, target))).command
    assert np.array_equal(fresh.durations, again.durations)


@pytest.mark.parametrize("rate_deg_h", [0.0, 1000.0])
def test_whole_interval_firing_docks_in_whole_quanta(rate_deg_h):
    """SELECT/TABLE2 on the run path: every thruster on for the whole interval or off; it still docks from 50 m,
    touching at about one axial quantum (0.22 m/s)."""
    seen = []
    oracle = TruthFed(_oracle("table2"))

    def step(cycle, t, chase, target):
        cmd = oracle.step(cycle, t, chase, target)
        seen.append(cmd.durations.copy())
        return cmd

    res = run(step, LAYOUT, GEOM, np.array([-50.0, 0.0, 0.0]), FACING, (0.0, rate_deg_h, 0.0), t_max=280.0)
    assert res.docked and not res.crashed and res.durations_ok, res
    assert res.contact_speed < 0.25 and res.min_clearance > 0.0
    assert all(set(np.unique(d)) <= {0.0, c.CYCLE_DT} for d in seen)  # on/off for the whole interval

