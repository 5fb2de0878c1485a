"""``./avrd measure-errors`` (Table IV-1), ``./avrd filter-check`` (filter consistency) and ``./avrd batch``.

Each prints a human table and, with ``--json``, one JSON object on the last line. The numbers come from
the pure cores (vision, filters) or from full graph runs (batch); none is copied from the paper except the
columns labelled "paper".
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import time
from typing import Any

import numpy as np


def _json_safe(o: Any) -> Any:
    if isinstance(o, dict):
        return {k: _json_safe(v) for k, v in o.items() if not k.endswith("_per_cycle")}
    if isinstance(o, (list, tuple)):
        return [_json_safe(v) for v in o]
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return o


# --- Table IV-1 --------------------------------------------------------------------------------
def cmd_measure_errors(args) -> int:
    from avrd_vision.core.table_iv1 import measure_errors

    if args.trials < 2:
        print("avrd: bad input: --trials must be ≥ 2 (a standard deviation needs two samples)", file=sys.stderr)
        return 2
    t = time.perf_counter()
    rows = measure_errors(camera=args.camera, trials=args.trials, seed=args.seed)
    wall = time.perf_counter() - t
    if args.json:
        print(
            json.dumps(
                _json_safe(
                    {"camera": args.camera, "trials": args.trials, "seed": args.seed, "wall_time_s": wall, "rows": rows}
                )
            )
        )
        return 0
    print(
        f"Table IV-1, measurement errors (1σ), camera {args.camera}, {args.trials} trials per range, seed {args.seed}"
    )
    print(
        f"{'range m':>8s} | {'x ours':>8s} {'paper':>7s} {'ratio':>6s} | {'y/z ours':>8s} {'paper':>7s} {'ratio':>6s}"
        f" | {'att° ours':>9s} {'paper':>6s} {'ratio':>6s} | valid"
    )
    for r in rows:

        def ratio(a, b):
            return a / b if b else math.nan

        print(
            f"{r['range_m']:8.0f} | {r['x_sigma_m']:8.4f} {r['paper_x_sigma_m']:7.3f} "
            f"{ratio(r['x_sigma_m'], r['paper_x_sigma_m']):6.2f} | {r['yz_sigma_m']:8.4f} {r['paper_yz_sigma_m']:7.4f} "
            f"{ratio(r['yz_sigma_m'], r['paper_yz_sigma_m']):6.2f} | {r['attitude_sigma_deg']:9.4f} "
            f"{r['paper_attitude_sigma_deg']:6.3f} {ratio(r['attitude_sigma_deg'], r['paper_attitude_sigma_deg']):6.2f}"
            f" | {r['valid_fraction']:.2f}"
        )
    print(f"({wall:.1f} s; ratio < 1: better than the paper)")
    return 0


# --- filter consistency --------------------------------------------------------------------------
def cmd_filter_check(args) -> int:
    from avrd_estimation.core.consistency import run_filter_check

    if args.runs < 2 or args.cycles < 20:
        print("avrd: bad input: --runs must be ≥ 2 and --cycles ≥ 20", file=sys.stderr)
        return 2
    t = time.perf_counter()
    out = run_filter_check(runs=args.runs, seed=args.seed, cycles=args.cycles)
    out = _json_safe(out)
    out["wall_time_s"] = time.perf_counter() - t
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"Filter consistency over {args.runs} seeded runs × {args.cycles} cycles (seed {args.seed})")
    for key in sorted(k for k in out if k.endswith("_in_band") and "_frac_cycles" not in k):
        name = key[: -len("_in_band")]
        lo, hi = out.get(f"{name}_band", (math.nan, math.nan))
        print(
            f"  {name:14s} mean {out.get(name, math.nan):7.3f}  95 % band [{lo:.3f}, {hi:.3f}]  "
            f"{'in band' if out[key] else 'OUT OF BAND'}"
        )
    for key in sorted(k for k in out if k.endswith("_dr_ok")):
        name = key[: -len("_dr_ok")]
        lo, hi = out[f"{name}_dr_inside_3sigma_ci"]
        print(
            f"  {name} dead reckoning ({out[f'{name}_dr_steps']} steps): covariance grows monotonically: "
            f"{out[f'{name}_dr_trace_monotonic']}; truth inside 3σ in {100 * out[f'{name}_dr_inside_3sigma']:.2f} % "
            f"({out[f'{name}_dr_outside_steps']} outside, in {out[f'{name}_dr_runs_outside']} runs; 95 % CI over "
            f"runs [{100 * lo:.2f}, {100 * hi:.2f}] %; ≥ 99 %: {out[f'{name}_dr_meets_99']})"
        )
    print(
        f"  angular momentum: σ_L below 10 / 5 / 3 % of its prior by cycle {out.get('att_L_sigma_10pct_cycle')} / "
        f"{out.get('att_L_sigma_5pct_cycle')} / {out.get('att_L_sigma_3pct_cycle')}; relative error below 50 / 30 % "
        f"by cycle {out.get('att_L_rel_error_50pct_cycle')} / {out.get('att_L_rel_error_30pct_cycle')}"
    )
    print(
        f"  time per cycle: position filter {1e3 * out['pos_time_per_cycle_s']:.3f} ms, "
        f"attitude filter {1e3 * out['att_time_per_cycle_s']:.3f} ms   ({out['wall_time_s']:.1f} s)"
    )
    return 0


# --- batch -------------------------------------------------------------------------------------
def parse_list(text: str, kind, name: str, allowed=None) -> list:
    items = [s.strip() for s in str(text).split(",") if s.strip()]
    if not items:
        raise ValueError(f"--{name}: empty list")
    out = []
    for s in items:
        try:
            v = kind(s)
        except ValueError:
            raise ValueError(f"--{name}: {s!r} is not a {kind.__name__}") from None
        if allowed is not None and v not in allowed:
            raise ValueError(f"--{name}: {s!r} is not one of {', '.join(map(str, allowed))}")
        if isinstance(v, float) and (not math.isfinite(v) or v < 0):
            raise ValueError(f"--{name}: {s!r} must be a finite, non-negative number")
        out.append(v)
    return out


def batch_cells(rows: list[dict]) -> list[dict]:
    cells: dict[tuple, list[dict]] = {}
    for r in rows:
        cells.setdefault((r["profile"], r["axis"], r["rate_deg_h"]), []).append(r)
    out = []
    for (profile, axis, rate), rs in cells.items():
        docked = [r for r in rs if r["outcome"] == "docked"]
        out.append(
            {
                "profile": profile,
                "axis": axis,
                "rate_deg_h": rate,
                "runs": len(rs),
                "success_rate": len(docked) / len(rs),
                "crashed": sum(r["outcome"] == "crashed" for r in rs),
                "median_time_s": statistics.median(r["sim_time_s"] for r in docked) if docked else None,
                "median_fuel_kg": statistics.median(r["fuel_used_kg"] for r in docked) if docked else None,
                "outcomes": {o: sum(r["outcome"] == o for r in rs) for o in sorted({r["outcome"] for r in rs})},
            }
        )
    return out


def cmd_batch(args) -> int:
    from avrd_common.seeds import derive_seed

    from . import pipeline, runner
    from .cli import _load

    try:
        rates = parse_list(args.rates, float, "rates")
        axes = parse_list(args.axes, str, "axes", allowed=("yaw", "pitch", "roll"))
        if args.runs < 1:
            raise ValueError("--runs must be ≥ 1")
    except ValueError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2
    base_overrides = list(args.overrides)
    plan = [(axis, rate, k) for axis in axes for rate in rates for k in range(args.runs)]
    # validate every cell before running anything
    scenarios = []
    for axis, rate, k in plan:
        seed = derive_seed(args.seed if args.seed is not None else 0, args.profile or "phase3", axis, rate, k)
        args_k = type(args)(
            **{
                **vars(args),
                "seed": seed,
                "overrides": base_overrides + [f"target.tumble_axis={axis}", f"target.tumble_rate_deg_h={rate}"],
            }
        )
        scenarios.append((axis, rate, k, _load(args_k)))
    rows = []
    from rich.progress import Progress

    with Progress(transient=True, console=_stderr()) as prog:
        task = prog.add_task("batch", total=len(scenarios))
        for axis, rate, k, sc in scenarios:
            if args.engine == "pure":
                r = pipeline.run_pure(sc)
            else:
                import tempfile

                with tempfile.TemporaryDirectory() as tmp:
                    r = runner.run(sc, mode="single", bag_dir=f"{tmp}/bag")
            rows.append(
                {
                    "profile": sc.profile,
                    "axis": axis,
                    "rate_deg_h": rate,
                    "index": k,
                    "seed": sc.seed,
                    "outcome": r["outcome"],
                    "sim_time_s": r.get("sim_time_s"),
                    "fuel_used_kg": r.get("fuel_used_kg"),
                    "misalignment_deg": r.get("misalignment_deg"),
                }
            )
            docked = sum(x["outcome"] == "docked" for x in rows)
            prog.update(task, advance=1, description=f"{len(rows)}/{len(scenarios)} runs, {docked} docked")
    cells = batch_cells(rows)
    if args.json:
        print(json.dumps(_json_safe({"cells": cells, "runs": rows})))
        return 0
    print(
        f"{'profile':8s} {'axis':6s} {'rate':>6s} {'runs':>5s} {'success':>8s} {'crashed':>8s} {'med time s':>11s}"
        f" {'med fuel kg':>12s}  outcomes"
    )
    for c in cells:
        mt = "—" if c["median_time_s"] is None else f"{c['median_time_s']:.1f}"
        mf = "—" if c["median_fuel_kg"] is None else f"{c['median_fuel_kg']:.2f}"
        print(
            f"{c['profile']:8s} {c['axis']:6s} {c['rate_deg_h']:6.0f} {c['runs']:5d} {c['success_rate']:8.0%} "
            f"{c['crashed']:8d} {mt:>11s} {mf:>12s}  {c['outcomes']}"
        )
    return 0


def _stderr():
    from rich.console import Console

    return Console(stderr=True)
