"""The lockstep graph end to end: it docks, it records everything, and it is the same in one process or many."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from avrd_common import topics as tp

try:
    from avrd_bringup.bagread import read_bag
except ImportError:  # skipped below without ROS
    read_bag = None


pytestmark = pytest.mark.ros


def _scenario(**overrides):
    from avrd_bringup import scenario

    return scenario.load("short_oracle", [f"{k}={v}" for k, v in overrides.items()])


def _truth_track(bag) -> np.ndarray:
    return np.array([[m.position.x, m.position.y, m.position.z, m.velocity.x, m.mass] for _, m in bag[tp.CHASE_TRUTH]])


def test_single_process_run_docks_and_bag_decodes_every_message(bag_path):
    from avrd_bringup import runner

    result = runner.run(_scenario(), mode="single", bag_dir=bag_path)
    assert result.outcome == "docked", result
    assert result.fuel_used_kg > 0 and result.misalignment_deg < 10
    bag = read_bag(bag_path)
    # every graph topic is there, custom types decoded field by field
    for topic in (tp.CYCLE_TRUTH, tp.MEASUREMENT, tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE, tp.THRUSTER_COMMAND,
                  tp.GUIDANCE_STATUS, tp.RUN_STATUS, tp.CLOCK, tp.TF_CHASE, tp.MARKERS, "/tf", "/tf_static"):
        assert topic in bag, f"{topic} missing from the bag"
    cycles = [m.cycle for _, m in bag[tp.CYCLE_TRUTH]]
    assert cycles == list(range(len(cycles))), "cycles recorded once each, in order"
    n = len(cycles)
    for topic in (tp.MEASUREMENT, tp.POSITION_ESTIMATE, tp.THRUSTER_COMMAND):
        assert len(bag[topic]) >= n - 1, f"{topic}: {len(bag[topic])} messages for {n} cycles"
    assert len(bag[tp.CYCLE_TRUTH][0][1].flashes) == 4
    final = bag[tp.RUN_STATUS][-1][1]
    assert final.state == "finished" and final.outcome == "docked"
    assert final.sim_time == pytest.approx(result.sim_time_s)
    # sim-time log times, monotone on the clock topic
    clock_ns = [t for t, _ in bag[tp.CLOCK]]
    assert clock_ns == sorted(clock_ns) and clock_ns[-1] / 1e9 == pytest.approx(result.sim_time_s, abs=1.3)
    assert sum(len(v) for v in bag.values()) == result.recorded_messages + len(bag["/tf"]) + len(bag["/tf_static"])


def test_single_and_multi_process_give_the_same_truth_trajectory(tmp_path):
    from avrd_bringup import pipeline, runner

    sc = _scenario()
    single = runner.run(sc, mode="single", bag_dir=tmp_path / "single")
    multi = runner.run(sc, mode="multi", bag_dir=tmp_path / "multi")
    assert single.outcome == multi.outcome == "docked"
    a, b = _truth_track(read_bag(tmp_path / "single")), _truth_track(read_bag(tmp_path / "multi"))
    assert a.shape == b.shape
    assert np.array_equal(a, b), "bit-identical truth in one process and in one process per node"
    assert single.fuel_used_kg == multi.fuel_used_kg
    # the pure cores without ROS follow the same trajectory, bit for bit (the wire's ns stamps included)
    pure = pipeline.run_pure(sc, record=True)
    assert pure.outcome == "docked" and pure.sim_time_s == single.sim_time_s
    assert pure.fuel_used_kg == single.fuel_used_kg
    p = np.array([[*h.truth.chase.position, *h.truth.chase.velocity[:1], h.truth.chase.mass] for h in pure.history])
    assert np.array_equal(p, a[: len(p)]) and len(a) - len(p) in (0, 1), "the graph answers the terminal cycle too"


def test_two_runs_at_once_do_not_see_each_other(tmp_path):
    """Two runs started together in separate processes, different seeds: each bag holds only its own run."""
    env = dict(os.environ)
    procs = []
    for seed in (11, 12):
        code = (
            "import json,sys; from avrd_bringup import scenario, runner; "
            f"r = runner.run(scenario.load('short_oracle', seed={seed}), mode='single', bag_dir=sys.argv[1]); "
            "print(json.dumps({'domain': r.domain, 'outcome': r.outcome}))"
        )
        procs.append(subprocess.Popen([sys.executable, "-c", code, str(tmp_path / f"run{seed}")], env=env,
                                      stdout=subprocess.PIPE, text=True))
    outs = [json.loads(p.communicate(timeout=120)[0].strip().splitlines()[-1]) for p in procs]
    assert outs[0]["domain"] != outs[1]["domain"]
    tracks = []
    for seed in (11, 12):
        bag = read_bag(tmp_path / f"run{seed}")
        cycles = [m.cycle for _, m in bag[tp.CYCLE_TRUTH]]
        assert cycles == list(range(len(cycles))), "a foreign run's messages would repeat cycle numbers"
        assert len(bag[tp.MARKERS]) == 1 and len([m for _, m in bag[tp.RUN_STATUS] if m.state != "running"]) == 1
        tracks.append(_truth_track(bag))
    assert not np.allclose(tracks[0][0], tracks[1][0]), "different seeds start at different places"


@pytest.mark.parametrize("victim, sig, expect, timeout", [
    ("vision_node", signal.SIGKILL, "vision_node exited", 10.0),  # a death is seen at once: no tight timeout needed
    ("guidance_node", signal.SIGSTOP, "guidance_node did not answer", 2.0),
])
def test_multi_process_run_aborts_when_a_node_dies_or_hangs(tmp_path, victim, sig, expect, timeout):
    """(The dead-node case had a 2 s node timeout too, which a loaded 2-core machine could hit before the kill.)"""
    from avrd_bringup import runner

    sc = _scenario(**{"run.node_timeout_s": timeout, "run.time_limit_s": 2000,
                      "chase.initial_position_m": "[-300, 0, 0]"})
    result = runner.run(sc, mode="multi", bag_dir=tmp_path / "bag", kill_node=(victim, 5, sig))
    assert result.outcome == "aborted"
    assert expect in result.detail, result.detail
    assert result.wall_time_s < 60
    bag = read_bag(tmp_path / "bag")  # closed and readable
    final = bag[tp.RUN_STATUS][-1][1]
    assert final.state == "aborted" and victim in final.detail
