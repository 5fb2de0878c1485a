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
