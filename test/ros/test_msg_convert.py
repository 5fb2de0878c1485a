"""Stage data survive the trip through their messages unchanged (what the nodes rely on)."""
import numpy as np
import pytest

pytestmark = pytest.mark.ros


def test_estimates_round_trip():
    from avrd_common import types as ty
    from avrd_ros import msg_convert as mc

    rng = np.random.default_rng(0)
    p = ty.PositionEstimate(4, 5.1, rng.normal(size=6), rng.normal(size=(6, 6)), True, 3, 1.5, True, "")
    a = ty.AttitudeEstimate(4, 5.1, rng.normal(size=7), rng.normal(size=(7, 7)), False, 1, float("nan"), False, "x")
    p2 = mc.position_from_msg(mc.position_to_msg(p))
    a2 = mc.attitude_from_msg(mc.attitude_to_msg(a))
    assert np.array_equal(p2.state, p.state) and np.array_equal(p2.cov, p.cov) and p2.t == p.t
    assert (p2.cycle, p2.measurement_used, p2.rejected_total, p2.nis, p2.valid) == (4, True, 3, 1.5, True)
    assert np.array_equal(a2.cov, a.cov) and np.isnan(a2.nis) and a2.reason == "x" and not a2.valid


def test_cycle_truth_and_command_round_trip():
    from avrd_bringup import scenario
    from avrd_ros import msg_convert as mc
    from avrd_sim.stage import make_truth

    truth = make_truth(scenario.load("nominal").as_dict())
    ci = truth.begin_cycle()
    back = mc.cycle_from_msg(mc.cycle_to_msg(ci))
    assert back.cycle == ci.cycle and back.lens == ci.lens and len(back.flashes) == 4
    for f, g in zip(ci.flashes, back.flashes, strict=True):
        assert f.lamp == g.lamp and np.array_equal(f.chase.position, g.chase.position)
        assert np.array_equal(f.target.attitude, g.target.attitude) and abs(f.chase.t - g.chase.t) < 1e-9
    from avrd_common.types import ThrusterCommand

    cmd = ThrusterCommand(3, 4.5, np.linspace(0, 1.2, 14), "short", "approach", "")
    c2 = mc.command_from_msg(mc.command_to_msg(cmd))
    assert np.array_equal(c2.durations, cmd.durations) and c2.lens == "short" and c2.mode == "approach"
