"""``./avrd bench``: how fast the graph runs against the pure cores, measured in one go on this machine.

Prints, for one scenario (nominal by default): the real-time factor (sim s per wall s) of the pure cores
(no ROS), of the graph in one process and in one process per node — for the whole run and for the
lockstep loop alone (start-up and shutdown excluded) — the wall time per cycle by stage, and the graph's
overhead as a ratio to the pure cores. Ratios come from one run each, in the same process, so they compare
like with like. Targets (issue 2): ≥ 100× single, ≥ 60× multi, graph ≤ 2× the pure-core time.

``--json`` prints the whole measurement with, first, the headline figures flat (:data:`HEADLINE`) so a script or a
CI check reads them without knowing the nested layout: ``startup_multi_s`` is the multi run's wall time minus its
lockstep loop (starting the node processes, discovery, and the shutdown after the final status).
"""
from __future__ import annotations

import math
import tempfile
from typing import Any

HEADLINE = ("rtf_pure", "rtf_single_full", "rtf_multi_full", "rtf_single_loop", "rtf_multi_loop",
            "graph_over_pure_single", "graph_over_pure_multi", "startup_single_s", "startup_multi_s",
            "campaign_runs_per_min")
"""The flat fields of ``./avrd bench --json`` (RTF = sim s per wall s; graph ÷ pure by loop time)."""


def measure(scenario, repeats: int = 3) -> dict[str, Any]:
    from . import pipeline, runner

    pipeline.run_pure(scenario)  # warm-up: imports, caches (the same code then runs in the graph)
    pure = pipeline.run_pure(scenario)
    out: dict[str, Any] = {
        "scenario": scenario.name, "seed": scenario.seed, "outcome": pure.outcome.value, "sim_time_s": pure.sim_time_s,
        "cycles": pure.cycles, "pure": {"wall_s": pure.wall_time_s, "rtf": pure.realtime_factor,
                                        "per_cycle_ms": dict(pure.busy_per_cycle_ms_by_stage)},
    }
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ("single", "multi"):
            runs = [runner.run(scenario, mode=mode, bag_dir=f"{tmp}/{mode}{i}") for i in range(repeats)]
            # the median run by loop time: 2 cores shared by up to 6 processes make single figures noisy
            runs.sort(key=lambda r: r.loop_wall_s or float("inf"))
            r = runs[len(runs) // 2]
            loop = r.loop_wall_s or float("nan")
            out[mode] = {
                "outcome": r.outcome.value, "wall_s": r.wall_time_s, "loop_wall_s": loop,
                "rtf_full_run": r.sim_time_s / r.wall_time_s, "rtf_loop": r.sim_time_s / loop,
                "loop_per_cycle_ms": 1e3 * loop / max(r.cycles or 1, 1),
                "graph_over_pure": loop / pure.wall_time_s,
                "same_fuel_as_pure": r.fuel_used_kg == pure.fuel_used_kg,
                "repeats": repeats,
                "loop_wall_s_all": [x.loop_wall_s for x in runs],
                "wall_s_all": sorted(x.wall_time_s for x in runs),
            }
            if r.busy_per_cycle_ms_by_stage:
                out[mode]["busy_per_cycle_ms_by_node"] = r.busy_per_cycle_ms_by_stage
    from .campaign import throughput

    out["campaign"] = throughput(runs=4, workers=2)
    return {**headline(out), **out}


def headline(m: dict[str, Any]) -> dict[str, Any]:
    """The :data:`HEADLINE` figures from a measurement (None where a figure could not be measured)."""

    def num(v: Any) -> float | None:
        return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None

    def outside_loop(r: dict[str, Any]) -> float | None:
        wall, loop = num(r.get("wall_s")), num(r.get("loop_wall_s"))
        return round(wall - loop, 3) if wall is not None and loop is not None else None

    single, multi = m["single"], m["multi"]
    return {
        "rtf_pure": num(m["pure"]["rtf"]),
        "rtf_single_full": num(single["rtf_full_run"]), "rtf_multi_full": num(multi["rtf_full_run"]),
        "rtf_single_loop": num(single["rtf_loop"]), "rtf_multi_loop": num(multi["rtf_loop"]),
        "graph_over_pure_single": num(single["graph_over_pure"]),
        "graph_over_pure_multi": num(multi["graph_over_pure"]),
        "startup_single_s": outside_loop(single), "startup_multi_s": outside_loop(multi),
        "campaign_runs_per_min": num((m.get("campaign") or {}).get("runs_per_minute")),
    }


def print_table(m: dict[str, Any]) -> None:
    print(f"scenario {m['scenario']} seed {m['seed']}: {m['outcome']} after {m['sim_time_s']:.1f} s sim, "
          f"{m['cycles']} cycles")
    p = m["pure"]
    print(f"{'':14s}{'wall s':>9s}{'RTF full':>10s}{'loop s':>9s}{'RTF loop':>10s}{'ms/cycle':>10s}{'÷ pure':>8s}")
    print(f"{'pure cores':14s}{p['wall_s']:9.2f}{p['rtf']:10.1f}{p['wall_s']:9.2f}{p['rtf']:10.1f}"
          f"{1e3 * p['wall_s'] / m['cycles']:10.2f}{1.0:8.2f}")
    for mode in ("single", "multi"):
        r = m[mode]
        print(f"{'graph ' + mode:14s}{r['wall_s']:9.2f}{r['rtf_full_run']:10.1f}{r['loop_wall_s']:9.2f}"
              f"{r['rtf_loop']:10.1f}{r['loop_per_cycle_ms']:10.2f}{r['graph_over_pure']:8.2f}")
    print(f"graph rows: the median of {m['single']['repeats']} runs by loop time (loop s, all runs: single "
          f"{m['single']['loop_wall_s_all']}, multi {m['multi']['loop_wall_s_all']})")
    print("pure-core wall time per cycle by stage (ms): "
          + ", ".join(f"{k} {v:.2f}" for k, v in p["per_cycle_ms"].items()))
    busy = m["single"].get("busy_per_cycle_ms_by_node")
    if busy:
        print("graph (single) wall time per cycle inside each node's callbacks (ms): "
              + ", ".join(f"{k} {v:.2f}" for k, v in busy.items()))
    print(f"outside the lockstep loop (start-up, discovery, shutdown): single {m['startup_single_s']} s, "
          f"multi {m['startup_multi_s']} s of {m['multi']['wall_s']:.2f} s")
    print("targets: RTF ≥ 100 single, ≥ 60 multi; graph ≤ 2.0 × pure")
    c = m.get("campaign")
    if c:
        print("campaign throughput (graph engine, short_oracle runs, 2 workers): "
              + ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}" for k, v in c.items()
                          if not isinstance(v, (dict, list))))
