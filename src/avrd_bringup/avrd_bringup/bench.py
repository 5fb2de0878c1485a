"""``./avrd bench``: how fast the graph runs against the pure cores, measured in one go on this machine.

Prints, for one scenario (nominal by default): the real-time factor (sim s per wall s) of the pure cores
(no ROS), of the graph in one process and in one process per node — for the whole run and for the
lockstep loop alone (start-up and shutdown excluded) — the wall time per cycle by stage, and the graph's
overhead as a ratio to the pure cores. Ratios come from one run each, in the same process, so they compare
like with like. Targets (issue 2): ≥ 100× single, ≥ 60× multi, graph ≤ 2× the pure-core time.
"""
from __future__ import annotations

import tempfile
from typing import Any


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
    return out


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
    print("targets: RTF ≥ 100 single, ≥ 60 multi; graph ≤ 2.0 × pure")
    c = m.get("campaign")
    if c:
        print("campaign throughput (graph engine, short_oracle runs, 2 workers): "
              + ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}" for k, v in c.items()
                          if not isinstance(v, (dict, list))))
