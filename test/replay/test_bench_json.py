"""``./avrd bench --json``: the headline figures come first and flat, from the nested measurement, as strict JSON.

A unit test on a made-up measurement (the bench itself takes a minute): no ROS needed, so not marked ``ros``.
"""
from __future__ import annotations

import json
import math


def _measurement() -> dict:
    return {
        "pure": {"wall_s": 1.0, "rtf": 240.0, "per_cycle_ms": {"sim": 1.0}},
        "single": {"wall_s": 2.5, "loop_wall_s": 2.0, "rtf_full_run": 96.0, "rtf_loop": 120.0,
                   "graph_over_pure": 2.0},
        "multi": {"wall_s": 8.0, "loop_wall_s": float("nan"), "rtf_full_run": 30.0, "rtf_loop": float("nan"),
                  "graph_over_pure": float("nan")},
        "campaign": {"runs_per_minute": 42.0},
    }


def test_headline_figures_are_flat_and_startup_is_wall_minus_loop():
    from avrd_bringup.bench import HEADLINE, headline

    h = headline(_measurement())
    assert tuple(h) == HEADLINE
    assert h["rtf_pure"] == 240.0 and h["rtf_single_full"] == 96.0 and h["rtf_multi_full"] == 30.0
    assert h["graph_over_pure_single"] == 2.0 and h["campaign_runs_per_min"] == 42.0
    assert h["startup_single_s"] == 0.5, "wall time minus the lockstep loop"
    assert h["startup_multi_s"] is None and h["graph_over_pure_multi"] is None, "no loop measured: None, not NaN"
    for key in ("rtf_single_full", "rtf_multi_full", "rtf_pure", "graph_over_pure_single", "graph_over_pure_multi",
                "startup_multi_s", "campaign_runs_per_min"):  # the list
        assert key in h


def test_bench_json_is_strict_json():
    from avrd_bringup.cli.bench import _strict

    text = json.dumps(_strict(_measurement()))
    assert "NaN" not in text and json.loads(text)["multi"]["loop_wall_s"] is None
    assert not any(isinstance(v, float) and math.isnan(v) for v in json.loads(text)["single"].values())


def test_every_target_is_judged_and_each_missed_one_says_what_bounds_it():
    from avrd_bringup.bench import TARGETS, headline, judge

    m = _measurement()
    m.update(cycles=100, sim_time_s=240.0, vision_parts_ms_per_cycle={"camera": 1.0, "centroids": 0.5,
                                                                       "interpretation": 1.5, "total": 3.0},
             campaign_nominal={"runs_per_minute": 70.0, "workers": 2, "mean_run_wall_s": 1.6, "engine": "graph"})
    m["single"].update(loop_per_cycle_ms=20.0, busy_per_cycle_ms_by_node={"sim_node": 3.0, "vision_node": 5.0})
    m["single"]["messaging_per_cycle_ms"] = {"build_serialise": 1.25, "publish": 0.5, "record": 0.5}
    h = headline(m)
    m["pure"]["per_cycle_ms"]["vision"] = 3.0  # the pure run's own vision time (the parts come from another run)
    h = headline(m)
    assert h["vision_pure_ms_per_cycle"] == 3.0 and h["campaign_nominal_runs_per_min"] == 70.0
    targets, bounds = judge(h, m)
    assert set(targets) == set(TARGETS)
    assert targets["campaign_nominal_runs_per_min"]["met"] and "campaign_nominal_runs_per_min" not in bounds
    missed = {k for k, t in targets.items() if not t["met"]}
    assert missed == {"single_rtf_full", "single_over_pure", "multi_rtf_full", "vision_ms_per_cycle"}
    assert set(bounds) == missed and all(isinstance(v, str) and v for v in bounds.values())
    assert "interpretation 1.50" in bounds["vision_ms_per_cycle"]
    # loop 20 ms/cycle, pure 1 s / 100 cycles = 10 ms, callbacks 8 ms: 12 ms/cycle outside the callbacks
    assert "12.00 ms/cycle outside them" in bounds["single_over_pure"]
    # 1.3x of 10 ms/cycle leaves 3 ms/cycle; what the run's messages took (measured in the run) is quoted beside it
    assert "leaves 3.00 ms/cycle" in bounds["single_over_pure"]
    assert "messages 1.25" in bounds["single_over_pure"] and "alone take 1.75" in bounds["single_over_pure"]
    assert targets["multi_rtf_full"]["measured"] == 30.0


def test_an_environment_ab_interleaves_its_pairs_and_restores_the_variable(monkeypatch):
    """bench.env_ab (the in-process and bag-writer A/Bs): pairs in ABBA order, each run with its own value of the
    variable, the ratio within each pair and of the medians, and the variable as it was afterwards."""
    import os
    from types import SimpleNamespace

    from avrd_bringup import bench, runner

    seen = []
    loop = {"inline": 2.0, "process": 1.5}

    def fake_run(scenario, mode, bag_dir):
        value = os.environ["AVRD_BAG_WRITER"]
        seen.append(value)
        return SimpleNamespace(loop_wall_s=loop[value] * (1 + len(seen) / 100))  # a drift over the runs

    monkeypatch.setattr(runner, "run", fake_run)
    monkeypatch.setenv("AVRD_BAG_WRITER", "before")
    ab = bench.bag_writer_ab(None, "/nonexistent", pairs=4)
    assert seen == ["inline", "process", "process", "inline"] * 2
    assert os.environ["AVRD_BAG_WRITER"] == "before"
    assert ab["pairs"] == 4 and len(ab["process_over_inline_each_pair"]) == 4
    assert all(0.7 < r < 0.8 for r in ab["process_over_inline_each_pair"])
    assert 0.7 < ab["process_over_inline"] < 0.8 and ab["inline_loop_s"] > ab["process_loop_s"]
