"""Paper guidance closes the loop through vision and both filters (single process, one executor)."""
from __future__ import annotations

import pytest

from avrd_common import topics as tp

try:
    from avrd_bringup.bagread import read_bag
except ImportError:
    read_bag = None

pytestmark = pytest.mark.ros


def test_paper_guidance_docks_with_a_still_target_from_50_m(tmp_path):
    from avrd_bringup import runner, scenario

    sc = scenario.load("nominal", ["target.tumble_rate_deg_h=0", "chase.initial_position_m=[-50, 0, 0]",
                                   "chase.initial_position_sigma_m=[2, 2, 2]", "run.time_limit_s=300"], seed=5)
    assert sc.guidance_mode == "paper"
    result = runner.run(sc, mode="single", bag_dir=tmp_path / "bag")
    assert result.outcome == "docked", result
    assert result.closing_speed_mps < 0.3 and result.lateral_miss_m < 0.4
    bag = read_bag(tmp_path / "bag", topics={tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE, tp.MEASUREMENT})
    used = sum(m.measurement_used for _, m in bag[tp.POSITION_ESTIMATE])
    valid = sum(m.valid for _, m in bag[tp.MEASUREMENT])
    # (with DOCK's 20° short lens the whole aid no longer fits the field in the last metres: those are blind)
    assert valid > 20 and used > 0.8 * valid, "the position filter took most of the valid measurements"


def test_guidance_answers_every_cycle_when_no_measurement_is_valid(tmp_path):
    """Docking face turned away (yaw 0: the aid faces +x, the chase is at -x): every measurement is invalid,
    the filters dead-reckon, and guidance still answers each cycle — the run ends on its time limit."""
    from avrd_bringup import runner, scenario

    sc = scenario.load("nominal", ["target.initial_ypr_deg=[0, 0, 0]", "target.tumble_rate_deg_h=0",
                                   "run.time_limit_s=40"], seed=2)
    result = runner.run(sc, mode="single", bag_dir=tmp_path / "bag")
    assert result.outcome == "time_limit", result
    bag = read_bag(tmp_path / "bag")
    meas = [m for _, m in bag[tp.MEASUREMENT]]
    cmds = [m for _, m in bag[tp.THRUSTER_COMMAND]]
    assert meas and not any(m.valid for m in meas)
    assert all(m.reason for m in meas), "every invalid measurement says why"
    assert [c.cycle for c in cmds] == [m.cycle for m in meas], "one command per cycle"
    pos = [m for _, m in bag[tp.POSITION_ESTIMATE]]
    var = [m.covariance[0] for m in pos]
    assert all(b >= a for a, b in zip(var, var[1:], strict=False)), "dead reckoning: the variance only grows"


def test_a_target_out_of_sight_for_too_long_ends_the_run_as_target_lost(tmp_path):
    from avrd_bringup import pipeline, runner, scenario

    sc = scenario.load("nominal", ["target.initial_ypr_deg=[0, 0, 0]", "target.tumble_rate_deg_h=0",
                                   "run.time_limit_s=100", "run.lost_target_after_s=20"], seed=2)
    result = runner.run(sc, mode="single", bag_dir=tmp_path / "bag")
    assert result.outcome == "target_lost", result
    assert 20 < result.sim_time_s < 24
    pure = pipeline.run_pure(sc)
    assert pure.outcome == "target_lost" and pure.sim_time_s == pytest.approx(result.sim_time_s)
