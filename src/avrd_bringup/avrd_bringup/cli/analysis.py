"""``./avrd measure-errors`` (Table IV-1), ``./avrd filter-check`` (filter consistency) and ``./avrd batch``.

Each prints a human table and, with ``--json``, one JSON object on the last line. The numbers come from
the pure cores (vision, filters) or from full graph runs (batch); none is copied from the paper except the
columns labelled "paper".
"""
from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import sys
import time
from typing import Any

import numpy as np

from avrd_common.profile import PROFILES

from .args import add_scenario_args, scenario_from_args


def add_parser(sub) -> None:
    p = sub.add_parser("measure-errors", help="Table IV-1: image-interpretation errors at 10-286 m vs the paper")
    p.add_argument("--camera", choices=["broadcast", "line128"], default="broadcast")
    p.add_argument("--sensor", choices=["paper", "modern"], default="paper",
                   help="paper: the 1984 video chain calibrated to Table IV-1; modern: the sub-pixel camera")
    p.add_argument("--trials", type=int, default=200, help="random placements per range")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="vision.KEY=VALUE",
                   help="a vision setting, e.g. vision.interpretation=closed_form (repeatable)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_measure_errors)
    p = sub.add_parser("fit-sensor-models", help="calibrate the paper sensor to Table IV-1, fit the modern sensor's R")
    p.add_argument("--trials", type=int, default=200, help="random placements per range")
    p.add_argument("--only", choices=["paper", "modern"], default=None, help="fit one model only")
    p.add_argument("--out", default="docs/results/sensor-models", help="report directory (fit.md, fit.png)")
    p.set_defaults(func=cmd_fit_sensor_models)
    p = sub.add_parser("filter-check", help="NEES/NIS consistency of both filters: matched Monte Carlo, or closed loop")
    p.add_argument("--closed-loop", dest="closed_loop", action="store_true",
                   help="judge the filters in closed loop: real dockings with the real sensor (estimate vs truth)")
    p.add_argument("--runs", type=int, default=None,
                   help="seeded runs (matched check: at least 50, default 100; closed loop: per cell, default 3)")
    p.add_argument("--cycles", type=int, default=120, help="matched check: cycles per run")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--profile", choices=PROFILES, default="phase3", help="closed loop: the system")
    p.add_argument("--rates", default="1000,3000", help="closed loop: tumble rates, deg/h")
    p.add_argument("--axes", default="pitch,yaw", help="closed loop: tumble axes")
    p.add_argument("--sensor", choices=["paper", "modern"], default=None, help="closed loop: vision.sensor_model")
    p.add_argument("--engine", choices=["pure", "graph"], default="pure", help="closed loop: pure cores or ROS graph")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="closed loop: a scenario override (repeatable)")
    p.add_argument("--bags", nargs="+", default=None, metavar="BAG",
                   help="closed loop: judge these recorded runs (bag directories, any version) instead of new ones")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_filter_check)
    p = sub.add_parser("batch", help="seeded runs one after another over rates x axes; success, median time, fuel")
    add_scenario_args(p)
    p.add_argument("--rates", default="0,500,1000", help="tumble rates, deg/h, comma-separated")
    p.add_argument("--axes", default="pitch,yaw", help="tumble axes, comma-separated (yaw, pitch, roll)")
    p.add_argument("--runs", type=int, default=10, help="runs per cell")
    p.add_argument("--engine", choices=["graph", "pure"], default="graph",
                   help="graph: the ROS graph in one process (recorded to a temporary bag); pure: the cores only")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_batch)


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
def cmd_measure_errors(args: argparse.Namespace) -> int:
    from ..analysis.measurement_errors import measure_errors

    if args.trials < 2:
        print("avrd: bad input: --trials must be ≥ 2 (a standard deviation needs two samples)", file=sys.stderr)
        return 2
    config = None
    if args.overrides:
        from avrd_common.schema import ConfigError

        from ..scenario import from_mapping

        if any(not o.startswith("vision.") for o in args.overrides):
            print("avrd: bad input: --set takes vision.* keys here", file=sys.stderr)
            return 2
        try:
            profile = "modern" if args.sensor == "modern" else "phase3"  # the lenses that fly this sensor
            config = from_mapping({}, args.overrides, profile=profile).vision
        except (ConfigError, ValueError) as exc:
            print(f"avrd: bad input: {exc}", file=sys.stderr)
            return 2
    t = time.perf_counter()
    rows = measure_errors(camera=args.camera, trials=args.trials, seed=args.seed, sensor=args.sensor, config=config)
    wall = time.perf_counter() - t
    if args.json:
        print(
            json.dumps(
                _json_safe(
                    {"camera": args.camera, "sensor": args.sensor, "trials": args.trials, "seed": args.seed,
                     "wall_time_s": wall, "rows": rows}
                )
            )
        )
        return 0
    print(
        f"Table IV-1, measurement errors (1σ), camera {args.camera}, sensor {args.sensor}, {args.trials} trials per "
        f"range, seed {args.seed}"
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
def cmd_filter_check(args: argparse.Namespace) -> int:
    if args.bags:
        return _bags_check(args)
    if args.closed_loop:
        return _closed_loop_check(args)
    from ..analysis.filter_check import run_filter_check

    args.runs = 100 if args.runs is None else args.runs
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


def _bags_check(args: argparse.Namespace) -> int:
    """The closed-loop figures of recorded runs (their bags: estimate, covariance and truth of every cycle)."""
    from ..analysis.consistency import cycle_statistics, summarise
    from ..trajectory import from_bag

    stats, rows = [], []
    for given in args.bags:
        path = pathlib.Path(os.environ.get("AVRD_CALLER_CWD", ".")) / given
        try:
            traj = from_bag(path, {"outcome": None, "profile": "", "axis": "", "rate_deg_h": float("nan"), "seed": 0})
        except Exception as exc:  # noqa: BLE001 - any unreadable bag is the user's input: one line, exit 2
            print(f"avrd: bad input: {given}: {exc}", file=sys.stderr)
            return 2
        st = cycle_statistics(traj)
        stats.append(st)
        one = summarise([st])
        rows.append({"bag": str(given), "cycles": int(len(traj["t"])), **{k: one[k] for k in (
            "pos_nees", "pos_nis", "att_nees", "att_nis", "pos_inside_3sigma", "att_inside_3sigma")}})
    out = _json_safe({"pooled": summarise(stats), "runs": rows})
    if args.json:
        print(json.dumps(out))
        return 0
    p = out["pooled"]
    print(f"Closed-loop consistency of {len(rows)} recorded run(s):")
    for key in ("pos_nis", "att_nis", "pos_nees", "att_nees"):
        v, band = p.get(key), p.get(f"{key}_band")
        print(f"  {key:9s} {'—' if v is None else f'{v:.3f}'}" + ("" if band is None else
                                                                  f"  band [{band[0]:.2f}, {band[1]:.2f}]"))
    for key in ("pos_inside_3sigma", "att_inside_3sigma"):
        v = p.get(key)
        print(f"  {key:18s} {'—' if v is None else f'{100 * v:.1f} %'}")
    return 0


def _closed_loop_check(args: argparse.Namespace) -> int:
    from avrd_common.seeds import derive_seed

    from ..analysis.consistency import closed_loop_check
    from ..campaign.plan import AXES, CampaignInputError, parse_names, parse_rates
    from ..scenario import load

    runs = 3 if args.runs is None else args.runs
    try:
        rates, axes = parse_rates(args.rates), parse_names(args.axes, AXES, "axes")
        if runs < 1:
            raise CampaignInputError("runs: must be >= 1")
    except CampaignInputError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2
    sets = list(args.overrides) + ([f"vision.sensor_model={args.sensor}"] if args.sensor else [])
    cells = [({"profile": args.profile, "axis": a, "rate_deg_h": r},
              load("nominal", sets + [f"target.tumble_axis={a}", f"target.tumble_rate_deg_h={r}",
                                      "run.time_limit_s=400"],
                   seed=derive_seed(args.seed, "closed-loop", args.profile, a, r, k), profile=args.profile))
             for a in axes for r in rates for k in range(runs)]  # every scenario validated before any runs
    t = time.perf_counter()
    def show(row: dict) -> None:
        inside = row["inside_3sigma_fraction"]
        print(f"  {row['axis']:5s} {row['rate_deg_h']:6.0f} seed {row['seed']}: {row['outcome']}, inside 3σ "
              f"{'—' if inside is None else f'{100 * inside:.1f} %'}, mean NIS position {row['mean_nis_position']}",
              file=sys.stderr, flush=True)

    out = closed_loop_check(cells, args.engine, progress=show)
    out = _json_safe(out)
    out["wall_time_s"] = time.perf_counter() - t
    out["settings"] = {"profile": args.profile, "rates": rates, "axes": axes, "runs": runs, "engine": args.engine,
                       "sensor": args.sensor, "overrides": args.overrides, "seed": args.seed}
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"Closed-loop consistency, profile {args.profile}, sensor {args.sensor or '(profile default)'}, "
          f"{len(cells)} runs ({args.engine} engine)")
    for name, block in [("pooled", out["pooled"])] + [(f"{c['axis']} {c['rate_deg_h']:.0f} deg/h", c)
                                                       for c in out["cells"]]:
        line = [f"  {name:18s}"]
        for key in ("pos_nis", "att_nis", "pos_nees", "att_nees"):
            v, band = block.get(key), block.get(f"{key}_band")
            line.append(f"{key} {'—' if v is None else f'{v:.2f}'}"
                        + ("" if band is None else f" [{band[0]:.2f}, {band[1]:.2f}]"))
        pin = block.get("pos_inside_3sigma")
        line.append(f"inside 3σ {'—' if pin is None else f'{100 * pin:.1f} %'}")
        print("  ".join(line))
    return 0


def cmd_fit_sensor_models(args: argparse.Namespace) -> int:
    import pathlib

    from ..analysis.sensor_fit import run

    if args.trials < 20:
        print("avrd: bad input: --trials must be ≥ 20", file=sys.stderr)
        return 2
    which = (args.only,) if args.only else ("paper", "modern")
    path = run(args.trials, pathlib.Path(args.out), which, progress=lambda m: print(m, file=sys.stderr, flush=True))
    print(path)
    return 0


# --- batch -------------------------------------------------------------------------------------
def cmd_batch(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import Progress

    from ..analysis.batch import batch_seed, run_batch, summarise
    from ..campaign.plan import AXES, CampaignInputError, parse_names, parse_rates

    try:
        rates = parse_rates(args.rates)
        axes = parse_names(args.axes, AXES, "axes")
        if args.runs < 1:
            raise CampaignInputError("runs: must be >= 1")
    except CampaignInputError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2
    base = args.seed if args.seed is not None else 0
    profile = args.profile or "phase3"
    def cell(axis: str, rate: float, k: int):
        sets = [f"target.tumble_axis={axis}", f"target.tumble_rate_deg_h={rate}"]
        return axis, rate, k, scenario_from_args(args, sets, seed=batch_seed(base, profile, axis, rate, k))

    cells = [cell(axis, rate, k) for axis in axes for rate in rates for k in range(args.runs)]  # all validated first
    with Progress(transient=True, console=Console(stderr=True)) as prog:
        task = prog.add_task("batch", total=len(cells))

        def show(rows: list[dict], total: int) -> None:
            docked = sum(x["outcome"] == "docked" for x in rows)
            prog.update(task, advance=1, description=f"{len(rows)}/{total} runs, {docked} docked")

        rows = run_batch(cells, args.engine, show)
    stats = summarise(rows)
    if args.json:
        print(json.dumps(_json_safe({"cells": stats, "runs": rows})))
        return 0
    print(f"{'profile':8s} {'axis':6s} {'rate':>6s} {'runs':>5s} {'success':>8s} {'crashed':>8s} {'med time s':>11s}"
          f" {'med fuel kg':>12s}  outcomes")
    for c in stats:
        mt = "—" if c["time_median_s"] is None else f"{c['time_median_s']:.1f}"
        mf = "—" if c["fuel_median_kg"] is None else f"{c['fuel_median_kg']:.2f}"
        print(f"{c['profile']:8s} {c['axis']:6s} {c['rate_deg_h']:6.0f} {c['runs']:5d} {c['success_rate']:8.0%} "
              f"{c['crashed']:8d} {mt:>11s} {mf:>12s}  {c['outcomes']}")
    return 0
