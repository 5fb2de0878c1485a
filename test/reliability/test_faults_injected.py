"""Injected faults (issue 12 §1) end to end: the ``faults`` section is validated like every other, a section at its
defaults is the fault-free run bit for bit, every fault ends in a clean outcome, the run summary and a campaign row
say which faults were injected, and a graph run with faults is the pure run with the same faults, recorded in the
bag. The fault models themselves are tested in test/sim/test_sim_faults.py and test/vision/test_faults.py."""
from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from avrd_bringup import pipeline, scenario
from avrd_common.faults import FaultsConfig, active_faults, fault_overrides
from avrd_common.outcomes import Outcome
from avrd_common.schema import ConfigError, to_dict

ROOT = pathlib.Path(__file__).resolve().parents[2]

BAD = [
    ("faults.dead_lamps=[4]", "faults.dead_lamps"),
    ("faults.dead_lamps=[0]", "faults.dead_lamps"),
    ("faults.dead_lamps=2", "faults.dead_lamps"),
    ("faults.dead_lamps=[1,1]", "faults.dead_lamps"),
    ("faults.dim_lamps_factor=1.5", "faults.dim_lamps_factor"),
    ("faults.dim_lamps_factor=[0.5,0.5]", "faults.dim_lamps_factor"),
    ("faults.frame_drop_probability=-0.1", "faults.frame_drop_probability"),
    ("faults.frame_drop_probability=.nan", "faults.frame_drop_probability"),
    ("faults.camera_blackout_s=[30]", "faults.camera_blackout_s"),
    ("faults.camera_blackout_s=[30,10]", "faults.camera_blackout_s"),
    ("faults.stuck_off_thrusters=[15]", "faults.stuck_off_thrusters"),
    ("faults.stuck_on_thrusters=[2.5]", "faults.stuck_on_thrusters"),
    ("faults.stuck_on_duration_s=-1", "faults.stuck_on_duration_s"),
    ("faults.thrust_bias=-1.5", "faults.thrust_bias"),
    ("faults.thrust_bias=[0.1,0.2]", "faults.thrust_bias"),
    ("faults.imu_rate_bias_deg_s=[1,2]", "faults.imu_rate_bias_deg_s"),
    ("faults.imu_rate_bias_deg_s=[100,0,0]", "faults.imu_rate_bias_deg_s"),
    ("faults.start_s=-5", "faults.start_s"),
    ("faults.lamp_on_fire=true", "faults.lamp_on_fire"),
    ("faults=3", "faults"),
]


@pytest.mark.parametrize("item, field", BAD)
def test_bad_fault_values_are_refused_naming_the_field(item, field):
    with pytest.raises(ConfigError) as err:
        scenario.load("nominal", [item])
    assert str(err.value).startswith(field) and "\n" not in str(err.value), str(err.value)  # field or field[i]


def test_a_stuck_thruster_cannot_be_both_on_and_off():
    with pytest.raises(ConfigError, match="faults.stuck_on_thrusters: thruster 3 is also in stuck_off"):
        scenario.load("nominal", ["faults.stuck_off_thrusters=[3]", "faults.stuck_on_thrusters=[3,4]"])


def test_good_fault_values_and_what_the_summary_lists():
    bias = "faults.thrust_bias=[" + ",".join(["-0.1"] * 14) + "]"
    s = scenario.load("nominal", ["faults.dead_lamps=[2]", bias, "faults.stuck_on_thrusters=[7]", "faults.start_s=30",
                                  "faults.camera_blackout_s=[40,50]"])
    assert s.faults.dead_lamps == (2,) and s.faults.thrust_bias == (-0.1,) * 14
    listed = active_faults(s.faults)
    assert listed[0] == "start_s=30.0" and "dead_lamps=[2]" in listed and "stuck_on_duration_s=5.0" in listed
    assert active_faults(FaultsConfig()) == [] and active_faults(FaultsConfig(start_s=9.0)) == []
    assert not s.faults.started(29.0) and s.faults.started(30.0) and s.faults.stuck_on_window() == (30.0, 35.0)
    assert s.faults.blacked_out(45.0) and not s.faults.blacked_out(39.0)
    assert scenario.load("nominal", ["faults.camera_blackout_s=[10,20]", "faults.start_s=15"]).faults.blacked_out(
        12.0) is False  # the window acts from start_s on too
    assert fault_overrides(["dead_lamps=[2]", "faults.start_s=3"]) == ["faults.dead_lamps=[2]", "faults.start_s=3"]
    with pytest.raises(ConfigError):
        fault_overrides(["dead_lamps"])


def _history(run) -> dict[str, np.ndarray]:
    rows = [(h.truth.chase.position, h.truth.chase.velocity, h.truth.chase.attitude, [h.truth.chase.mass],
             h.measurement.chase_position, [float(h.measurement.valid)], h.position.state, h.command.durations)
            for h in run.history]
    return {"all": np.array([np.concatenate([np.asarray(x, dtype=float) for x in r]) for r in rows])}


def test_a_faults_section_at_its_defaults_is_the_fault_free_run_bit_for_bit():
    explicit = to_dict(FaultsConfig())  # every key written out, at its default
    data = scenario.read_scenario_file(scenario.resolve_path("nominal"))
    with_section = scenario.from_mapping({**data, "faults": explicit}, ["run.time_limit_s=80"])
    without = scenario.load("nominal", ["run.time_limit_s=80"])
    a, b = pipeline.run_pure(without, record=True), pipeline.run_pure(with_section, record=True)
    assert a.faults == b.faults == []
    assert a.outcome == b.outcome and a.sim_time_s == b.sim_time_s and a.fuel_used_kg == b.fuel_used_kg
    ha, hb = _history(a)["all"], _history(b)["all"]
    assert ha.shape == hb.shape and ha.tobytes() == hb.tobytes()


FAULTS = [
    ["faults.dead_lamps=[2]", "run.lost_target_after_s=100"],
    ["faults.dim_lamps_factor=0.3"],
    ["faults.frame_drop_probability=0.3", "faults.start_s=10"],
    ["faults.camera_blackout_s=[20,40]"],
    ["faults.stuck_off_thrusters=[6]"],
    ["faults.stuck_on_thrusters=[2]", "faults.start_s=20"],
    ["faults.stuck_on_thrusters=[1]", "faults.stuck_on_duration_s=1e6", "faults.start_s=20"],
    ["faults.thrust_bias=-0.3"],
    ["faults.imu_rate_bias_deg_s=[0.1,0,0]"],
]


@pytest.mark.slow
@pytest.mark.parametrize("sets", FAULTS, ids=[s[0].split("=")[0].removeprefix("faults.") for s in FAULTS])
def test_every_fault_ends_in_a_clean_outcome_that_names_it(sets):
    """A finished run with an outcome of the truth (never aborted, never a hang), the faults in its summary; docked
    only with the fixture tips really together (the truth decides), and the lost aid reported as such."""
    s = scenario.load("nominal", [*sets, "run.time_limit_s=300"])
    r = pipeline.run_pure(s)
    assert r.state == "finished" and r.outcome in (Outcome.DOCKED, Outcome.TARGET_LOST, Outcome.TIME_LIMIT,
                                                   Outcome.FUEL_EXHAUSTED, Outcome.CRASHED), r
    assert r.faults == active_faults(s.faults) and r.faults
    if r.outcome is Outcome.DOCKED:
        assert r.final_range_m is not None and r.final_range_m <= s.run.docking_radius_m
    if sets[0] == "faults.dead_lamps=[2]":  # no measurement is ever valid: the aid is reported lost, nothing else
        assert r.outcome is Outcome.TARGET_LOST and r.sim_time_s == pytest.approx(s.run.lost_target_after_s, abs=2.0)


# --- the command line -------------------------------------------------------------------------------------

def _cli(*args: str, timeout: float = 60):
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "avrd_bringup.cli", *args], env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


@pytest.mark.ros
@pytest.mark.parametrize("args, field", [
    (["run", "--scenario", "short_oracle", "--set", "faults.dead_lamps=[4]"], "faults.dead_lamps"),
    (["run", "--scenario", "short_oracle", "--set", "faults.thrust_bias=[1,2,3]"], "faults.thrust_bias"),
    (["batch", "--engine", "pure", "--runs", "1", "--set", "faults.frame_drop_probability=2"],
     "faults.frame_drop_probability"),
    (["campaign", "--engine", "pure", "--runs", "1", "--faults", "stuck_off_thrusters=[0]"],
     "scenario: faults.stuck_off_thrusters"),
    (["campaign", "--engine", "pure", "--runs", "1", "--faults", "imu_rate_bias_deg_s"], "faults: imu_rate_bias"),
])
def test_bad_fault_values_exit_2_with_one_line_and_start_nothing(tmp_path, args, field):
    if args[0] == "campaign":
        args = [*args, "--out", str(tmp_path / "c")]
    r = _cli(*args)
    assert r.returncode == 2 and r.stderr.startswith(f"avrd: bad input: {field}") and r.stderr.count("\n") == 1, \
        (r.returncode, r.stderr[-600:])
    assert not (tmp_path / "c").exists()


@pytest.mark.slow
def test_a_campaign_with_faults_records_them_per_row_and_in_the_replay_command(tmp_path):
    from avrd_bringup.campaign import run_campaign
    from avrd_bringup.campaign.store import read_results

    out = tmp_path / "c"
    r = run_campaign(["phase3"], [0.0], ["pitch"], 1, out, workers=1, time_limit_s=40.0, engine="pure",
                     progress=False, scenario="short_oracle", faults=["thrust_bias=-0.2", "faults.start_s=5"])
    assert r["total"] == 1
    (row,) = read_results(out / "results.jsonl")
    assert row["status"] == "ok" and row["faults"] == ["thrust_bias=-0.2", "start_s=5"]
    assert "--set faults.thrust_bias=-0.2 --set faults.start_s=5" in row["replay"]
    meta = json.loads((out / "campaign.json").read_text())
    assert meta["faults"] == ["faults.thrust_bias=-0.2", "faults.start_s=5"]
    assert "--faults thrust_bias=-0.2 --faults start_s=5" in meta["command"]
    with pytest.raises(ValueError, match="faults"):  # the same directory with other faults is another campaign
        run_campaign(["phase3"], [0.0], ["pitch"], 1, out, workers=1, time_limit_s=40.0, engine="pure",
                     progress=False, scenario="short_oracle", faults=["thrust_bias=-0.3"])


# --- the graph ----------------------------------------------------------------------------------------------

@pytest.mark.ros
def test_a_graph_run_with_faults_is_the_pure_run_and_its_bag_shows_them(tmp_path):
    from avrd_bringup import runner
    from avrd_bringup.bagread import read_bag
    from avrd_common import topics as tp

    sets = ["faults.frame_drop_probability=0.3", "faults.stuck_off_thrusters=[6]", "faults.thrust_bias=-0.1",
            "faults.imu_rate_bias_deg_s=[0,0.02,0]", "faults.start_s=3"]
    sc = scenario.load("short_oracle", sets)
    graph = runner.run(sc, mode="single", bag_dir=tmp_path / "bag")
    pure = pipeline.run_pure(sc, record=True)
    assert graph.state == "finished" and graph.outcome == pure.outcome and graph.sim_time_s == pure.sim_time_s
    assert graph.fuel_used_kg == pure.fuel_used_kg
    bag = read_bag(tmp_path / "bag")
    track = np.array([[m.position.x, m.position.y, m.position.z, m.mass] for _, m in bag[tp.CHASE_TRUTH]])
    p = np.array([[*h.truth.chase.position, h.truth.chase.mass] for h in pure.history])
    assert np.array_equal(p, track[: len(p)]), "the faults act the same in the graph and in the pure pipeline"
    reasons = [c.reason for _, m in bag[tp.CENTROIDS] for c in m.flashes if not c.valid]
    assert any("frame lost (fault)" in why for why in reasons), reasons[:5]
    first = min(m.cycle for _, m in bag[tp.CENTROIDS] if any("(fault)" in c.reason for c in m.flashes))
    assert first >= 2, "nothing is lost before start_s (cycle 2 starts at 2.47 s)"
    recorded = json.loads((tmp_path / "bag" / "scenario.json").read_text())
    assert recorded["scenario"]["faults"]["stuck_off_thrusters"] == [6]
    assert pure.faults == active_faults(sc.faults)


def test_the_human_run_summary_lists_the_injected_faults(capsys):
    from avrd_bringup.cli.run import print_summary
    from avrd_bringup.results import RunResult
    from avrd_common.outcomes import Outcome

    print_summary(RunResult(state="finished", outcome=Outcome.TARGET_LOST, faults=["dead_lamps=[2]", "start_s=30"]))
    assert "injected faults    dead_lamps=[2]  start_s=30" in capsys.readouterr().out
    print_summary(RunResult(state="finished", outcome=Outcome.DOCKED, faults=[]))
    assert "injected faults" not in capsys.readouterr().out
