"""The Dask campaign runner: results rows, restart without loss or duplicates, failures, timeouts, bad input."""
from __future__ import annotations

import argparse
import json
import pathlib
import shlex
import tempfile

import numpy as np
import pytest

from avrd_common.seeds import derive_seed

ROW_KEYS = {"run_id", "profile", "axis", "rate_deg_h", "index", "seed", "status", "error", "outcome", "sim_time_s",
            "fuel_used_kg", "misalignment_deg", "closing_speed_mps", "lateral_miss_m", "wall_time_s", "trajectory",
            "worker_pid", "worker_rss_mb", "replay"}
QUICK = {"profiles": ["phase3"], "rates": [1000], "axes": ["pitch"], "time_limit_s": 30.0, "engine": "pure",
         "progress": False}


def _lines(out_dir) -> list[dict]:
    return [json.loads(line) for line in (out_dir / "results.jsonl").read_text().splitlines()]


def _replay(row: dict):
    """Run a row's replay command through the pure pipeline (the same scenario as the graph would run)."""
    from avrd_bringup import pipeline, scenario

    argv = shlex.split(row["replay"])
    assert argv[:2] == ["./avrd", "run"]
    opts = {"--scenario": "nominal", "--profile": None, "--seed": None}
    sets = []
    for flag, value in zip(argv[2::2], argv[3::2], strict=True):
        if flag == "--set":
            sets.append(value)
        else:
            opts[flag] = value
    sc = scenario.load(opts["--scenario"], sets, seed=int(opts["--seed"]), profile=opts["--profile"])
    return pipeline.run_pure(sc)


def test_tiny_campaign_on_a_local_cluster_writes_rows_trajectories_and_campaign_json(tmp_path):
    from avrd_bringup import campaign
    from avrd_bringup import trajectory as tj

    out = tmp_path / "c"
    r = campaign.run_campaign(runs=3, out_dir=out, workers=2, campaign_seed=11, **dict(QUICK, time_limit_s=60.0))
    rows = _lines(out)
    assert r["total"] == r["ran"] == 3 and r["skipped"] == 0 and r["status"]["ok"] == 3
    assert sorted(x["run_id"] for x in rows) == [f"phase3-pitch-1000-00{i}" for i in range(3)]
    assert len({x["worker_pid"] for x in rows}) <= 2
    for row in rows:
        assert ROW_KEYS <= set(row), ROW_KEYS - set(row)
        assert row["status"] == "ok" and row["error"] == ""
        assert row["seed"] == derive_seed(11, "phase3", "pitch", 1000.0, row["index"])
        assert row["outcome"] == "time_limit" and row["sim_time_s"] == pytest.approx(60.0)  # 300 m out, 60 s
        assert row["worker_rss_mb"] > 50 and row["wall_time_s"] > 0
        traj = tj.load(out / row["trajectory"])
        assert tj.check(traj) == [] and traj["seed"] == row["seed"] and traj["outcome"] == "time_limit"
        assert traj["t"][-1] < 60.0 < traj["t"][-1] + 1.3
    assert len({x["fuel_used_kg"] for x in rows}) == 3, "different seeds, different runs"
    # the replay command repeats the run exactly
    again = _replay(rows[0])
    assert again.fuel_used_kg == rows[0]["fuel_used_kg"] and again.outcome == rows[0]["outcome"]
    meta = json.loads((out / "campaign.json").read_text())
    assert meta["runs"] == 3 and meta["campaign_seed"] == 11 and meta["rates"] == [1000.0]
    assert meta["finished"] is not None and meta["wall_time_s"] > 0 and meta["machine"]["cores"] >= 1
    assert meta["command"].startswith("./avrd campaign ") and "--seed 11" in meta["command"]
    assert r["cells"] == [{"profile": "phase3", "axis": "pitch", "rate_deg_h": 1000.0, "total": 3, "docked": 0,
                           "failed": 0, "timeout": 0}]


def test_restart_skips_done_runs_redoes_a_truncated_line_and_never_duplicates(tmp_path, scheduler):
    from avrd_bringup import campaign

    out = tmp_path / "c"
    first = campaign.run_campaign(runs=2, out_dir=out, scheduler=scheduler, **QUICK)
    assert first["ran"] == 2
    before = (out / "results.jsonl").read_bytes()
    # a crash while writing run 002's row: a half line, no newline
    with open(out / "results.jsonl", "ab") as fh:
        fh.write(b'{"run_id": "phase3-pitch-1000-002", "status": "o')
    second = campaign.run_campaign(runs=3, out_dir=out, scheduler=scheduler, **QUICK)
    assert (second["skipped"], second["ran"], second["total"]) == (2, 1, 3)
    data = (out / "results.jsonl").read_bytes()
    assert data.startswith(before), "finished rows are never rewritten"
    ids = [x["run_id"] for x in _lines(out)]  # every line parses: the half line is gone
    assert sorted(ids) == [f"phase3-pitch-1000-00{i}" for i in range(3)] and len(ids) == len(set(ids))
    third = campaign.run_campaign(runs=3, out_dir=out, scheduler=scheduler, **QUICK)
    assert third["ran"] == 0 and (out / "results.jsonl").read_bytes() == data
    assert json.loads((out / "campaign.json").read_text())["skipped_runs"] == 3
    # another campaign seed in the same directory would give the same run_ids other seeds: refused
    with pytest.raises(ValueError, match="campaign_seed"):
        campaign.run_campaign(runs=3, out_dir=out, scheduler=scheduler, campaign_seed=1, **QUICK)


def test_a_failing_run_is_recorded_with_its_seed_and_the_others_complete(tmp_path, scheduler):
    from avrd_bringup import campaign

    out = tmp_path / "c"
    bad = "phase3-pitch-1000-001"
    r = campaign.run_campaign(runs=3, out_dir=out, scheduler=scheduler, fail_run_ids=[bad], **QUICK)
    rows = {x["run_id"]: x for x in _lines(out)}
    assert len(rows) == 3 and r["status"] == {"ok": 2, "failed": 1, "timeout": 0}
    failed = rows[bad]
    assert failed["status"] == "failed" and failed["outcome"] is None and failed["trajectory"] is None
    assert "RuntimeError" in failed["error"] and "fail_run_ids" in failed["error"]
    assert failed["seed"] == derive_seed(0, "phase3", "pitch", 1000.0, 1) and "--seed" in failed["replay"]
    assert all(x["status"] == "ok" and x["outcome"] for k, x in rows.items() if k != bad)
    assert not (out / "traj" / f"{bad}.npz").exists()


def test_a_run_over_its_wall_time_is_recorded_as_timeout_and_the_campaign_goes_on(tmp_path, scheduler):
    from avrd_bringup import campaign

    out = tmp_path / "c"
    r = campaign.run_campaign(runs=2, out_dir=out, scheduler=scheduler, run_timeout_s=0.2,
                              **dict(QUICK, time_limit_s=120.0))
    rows = _lines(out)
    assert r["status"]["timeout"] == 2 and len(rows) == 2
    for row in rows:
        assert row["status"] == "timeout" and row["outcome"] is None and "run_timeout_s" in row["error"]
        assert row["wall_time_s"] < 5.0, "stopped near the timeout, not at the end of the run"


@pytest.mark.parametrize("kwargs, option", [
    ({"profiles": ["phase4"]}, "profiles"),
    ({"profiles": []}, "profiles"),
    ({"axes": ["sideways"]}, "axes"),
    ({"rates": []}, "rates"),
    ({"rates": [-5.0]}, "rates"),
    ({"rates": ["fast"]}, "rates"),
    ({"rates": "1000,abc"}, "rates"),
    ({"runs": 0}, "runs"),
    ({"workers": 0}, "workers"),
    ({"engine": "warp"}, "engine"),
    ({"time_limit_s": -1.0}, "time_limit_s"),
])
def test_bad_input_is_refused_before_anything_is_written(tmp_path, kwargs, option):
    from avrd_bringup import campaign

    args = dict(profiles=["phase3"], rates=[1000], axes=["pitch"], runs=1, out_dir=tmp_path / "c", engine="pure",
                progress=False)
    args.update(kwargs)
    with pytest.raises(ValueError, match=rf"^{option}:"):
        campaign.run_campaign(**args)
    assert not (tmp_path / "c").exists()


def test_an_unreachable_scheduler_is_refused_before_anything_is_written(tmp_path):
    from avrd_bringup import campaign

    with pytest.raises(ValueError, match="^scheduler:"):
        campaign.run_campaign(["phase3"], [1000], ["pitch"], 1, tmp_path / "c", scheduler="tcp://127.0.0.1:9",
                              engine="pure", progress=False)
    assert not (tmp_path / "c").exists()


def test_memory_profile_reports_growth_and_slope_per_worker():
    from avrd_bringup import campaign

    rows = [{"worker_pid": 1, "worker_rss_mb": 100.0 + (40.0 if k else 0.0) + 2.0 * k} for k in range(6)]
    rows += [{"worker_pid": 2, "worker_rss_mb": 150.0} for _ in range(4)]
    rows.insert(3, {"worker_pid": None, "worker_rss_mb": None})  # a row from a task that never ran
    m = campaign.memory_profile(rows)
    w1, w2 = m["workers"]["1"], m["workers"]["2"]
    assert w1["runs"] == 6 and w1["first_mb"] == 100.0 and w1["last_mb"] == 150.0 and w1["growth_mb"] == 50.0
    assert w1["slope_mb_per_run"] == pytest.approx(2.0), "the warm-up jump of the first run is left out"
    assert w2["slope_mb_per_run"] == pytest.approx(0.0) and w2["growth_mb"] == 0.0
    assert m["flat"] is False and campaign.memory_profile(rows, flat_mb_per_run=3.0)["flat"] is True
    assert campaign.memory_profile([])["flat"] is None


def test_repair_results_keeps_a_complete_last_line_without_newline(tmp_path):
    from avrd_bringup import campaign

    p = tmp_path / "results.jsonl"
    p.write_text('{"run_id": "a"}\n{"run_id": "b"}')
    campaign.repair_results(p)
    assert p.read_text() == '{"run_id": "a"}\n{"run_id": "b"}\n'
    assert [r["run_id"] for r in campaign.read_results(p)] == ["a", "b"]


def test_main_prints_the_summary_and_one_json_object_last(tmp_path, scheduler, capsys):
    from avrd_bringup import campaign

    args = argparse.Namespace(profiles="phase3", rates="1000", axes="pitch", runs=1, workers=2, scheduler=scheduler,
                              out=str(tmp_path / "c"), seed=3, time_limit=20.0, engine="pure", keep_bags=False,
                              json=True, no_progress=True)
    assert campaign.main(args) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out.strip().splitlines()[-1])
    assert result["total"] == 1 and result["cells"][0]["total"] == 1
    assert "docked/total" in captured.err
    bad = argparse.Namespace(**dict(vars(args), axes="pitch,upside"))
    assert campaign.main(bad) == 2 and "axes" in capsys.readouterr().err


def _worker_scratch(scheduler: str) -> set[str]:
    """Every ``avrd-*`` entry in the temporary directories of the cluster's workers (where a graph run's scratch
    bag goes): the workers' own, not this process's, and not the shared /tmp (issue 12 §5)."""
    from distributed import Client

    with Client(scheduler, set_as_default=False) as client:
        tmpdirs = set(client.run(tempfile.gettempdir).values())
    return {str(p) for d in tmpdirs for p in pathlib.Path(d).glob("avrd-*")}


@pytest.mark.ros
def test_graph_engine_runs_the_ros_graph_and_matches_the_pure_pipeline(tmp_path, scheduler):
    from avrd_bringup import campaign, pipeline, scenario
    from avrd_bringup import trajectory as tj

    out = tmp_path / "g"
    before = _worker_scratch(scheduler)
    r = campaign.run_campaign(["phase3"], [1000], ["pitch"], 2, out, scheduler=scheduler, time_limit_s=25.0,
                              engine="graph", progress=False, phase="faceon")
    rows = _lines(out)
    assert r["status"]["ok"] == 2, rows
    assert not (out / "bags").exists()
    assert _worker_scratch(scheduler) == before, "each run's scratch bag is deleted after extraction"
    for row in rows:
        assert row["outcome"] == "time_limit" and row["engine"] == "graph"
        graph = tj.load(out / row["trajectory"])
        sc = scenario.load("nominal", ["target.tumble_axis=pitch", "target.tumble_rate_deg_h=1000",
                                       "run.time_limit_s=25"], seed=row["seed"], profile="phase3")
        pure_run = pipeline.run_pure(sc, record=True)
        pure = tj.from_history(pure_run.history, dict(graph))
        assert len(graph["t"]) == len(pure["t"]) > 10
        for key in ("t", "chase_pos", "chase_q", "target_q", "est_pos", "fuel_used", "firing", "tip_range"):
            np.testing.assert_allclose(graph[key], pure[key], atol=1e-6, err_msg=key)
        np.testing.assert_array_equal(graph["meas_valid"], pure["meas_valid"])
        assert row["fuel_used_kg"] == pytest.approx(pure_run.fuel_used_kg, abs=1e-6)


@pytest.mark.ros
def test_graph_engine_keeps_bags_when_asked(tmp_path, scheduler):
    from avrd_bringup import campaign
    from avrd_bringup.bagread import read_bag

    out = tmp_path / "g"
    campaign.run_campaign(["phase3"], [0], ["roll"], 1, out, scheduler=scheduler, time_limit_s=10.0,
                          engine="graph", keep_bags=True, progress=False)
    (row,) = _lines(out)
    assert row["status"] == "ok"
    bag = read_bag(out / "bags" / row["run_id"])
    assert bag["/avrd/run/status"][-1][1].outcome == row["outcome"]


@pytest.mark.ros
def test_graph_run_over_its_wall_time_is_stopped_and_recorded_as_timeout(tmp_path, scheduler):
    from avrd_bringup import campaign

    out = tmp_path / "g"
    campaign.run_campaign(["phase3"], [1000], ["pitch"], 1, out, scheduler=scheduler, time_limit_s=300.0,
                          engine="graph", run_timeout_s=0.5, progress=False)
    (row,) = _lines(out)
    assert row["status"] == "timeout" and row["outcome"] is None and "run_timeout_s" in row["error"]
    assert row["sim_time_s"] is not None and row["sim_time_s"] < 300.0
    assert row["wall_time_s"] < 10.0


def test_uniform_phases_are_drawn_per_run_shared_by_the_profiles_and_recorded():
    from avrd_bringup.campaign.plan import phase_ypr_text, plan

    specs = plan(["phase2", "phase3"], [1000.0], ["pitch", "yaw"], 3, 7, phase="uniform")
    by = {(s.profile, s.axis, s.index): s for s in specs}
    phases = [s.phase_deg for s in specs]
    assert all(p is not None and 0.0 <= p < 360.0 for p in phases) and len(set(phases)) > 3
    assert by[("phase2", "pitch", 1)].phase_deg == by[("phase3", "pitch", 1)].phase_deg  # paired starts
    pitch = by[("phase3", "pitch", 0)]
    assert f"target.initial_ypr_deg={phase_ypr_text('pitch', pitch.phase_deg)}" in pitch.overrides()
    assert phase_ypr_text("yaw", 30.0) == "[210,0,0]" and phase_ypr_text("pitch", 30.0) == "[180,30,0]"
    faceon = plan(["phase3"], [1000.0], ["pitch"], 2, 7, phase="faceon")
    assert all(s.phase_deg is None for s in faceon)
    assert not any(o.startswith("target.initial_ypr_deg") for o in faceon[0].overrides())


def test_an_ablation_variant_is_its_profile_with_one_addition_off_on_the_same_seeds():
    """``modern-rf`` etc. (avrd_common.profile.VARIANTS): the same seed and start as the profile's own run (paired),
    the variant's overrides in the scenario and in the replay command, which names the real profile."""
    from avrd_bringup import scenario
    from avrd_bringup.campaign.plan import plan
    from avrd_common.profile import VARIANTS

    specs = plan(["modern", *VARIANTS], [1000.0], ["pitch"], 2, 5, phase="uniform", sets=("run.time_limit_s=50",))
    by = {(s.profile, s.index): s for s in specs}
    for v, (base, sets) in VARIANTS.items():
        for i in range(2):
            s, b = by[(v, i)], by[(base, i)]
            assert (s.seed, s.phase_deg) == (b.seed, b.phase_deg) and s.run_id != b.run_id
            assert s.base_profile == base and set(sets) <= set(s.overrides())
            assert s.overrides()[-1] == "run.time_limit_s=50"  # --set comes last: it wins
            assert f"--profile {base} " in s.replay() and all(x in s.replay() for x in sets)
    off = scenario.load("nominal", by[("modern-rf", 0)].overrides(), profile="modern")
    on = scenario.load("nominal", by[("modern", 0)].overrides(), profile="modern")
    assert on.sensors.rf.enabled and not off.sensors.rf.enabled and off.run.time_limit_s == 50.0


@pytest.mark.parametrize("bad", ["guidance.speed_max_mps", "=3", "no_such.key=1"])
def test_a_bad_set_is_refused_before_anything_runs(tmp_path, bad):
    from avrd_bringup import campaign

    with pytest.raises(ValueError, match="set|scenario"):
        campaign.run_campaign(runs=1, out_dir=tmp_path / "c", workers=1, sets=[bad], **QUICK)
    assert not (tmp_path / "c").exists()
