"""``./avrd`` commands. The bootstrap script sets up the environment, then calls :func:`main`.

Exit status: 0 done (whatever the outcome of the docking), 2 bad input (nothing started, nothing written),
1 the run could not be carried out (aborted).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
from typing import Any

from avrd_common.schema import ConfigError


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="nominal", help="scenario name (in the scenarios folder) or a YAML file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario key, e.g. --set target.tumble_rate_deg_h=2000 (repeatable)")
    p.add_argument("--seed", type=int, default=None, help="the run's seed (overrides the scenario's)")
    p.add_argument("--guidance", choices=["paper", "oracle"], default=None,
                   help="paper: estimates drive guidance; oracle: truth-fed reference guidance")
    p.add_argument("--profile", choices=["phase3", "phase2"], default=None, help="new (phase3) or old (phase2) system")


def _load(args) -> Any:
    from .scenario import load

    return load(args.scenario, args.overrides, seed=args.seed, guidance_mode=args.guidance, profile=args.profile)


def cmd_run(args) -> int:
    from . import runner

    scenario = _load(args)
    bag = pathlib.Path(args.bag) if args.bag else None
    if bag is not None and bag.exists():
        raise ConfigError("--bag", f"{bag} already exists (a bag directory must be new)")
    progress = None if args.json else _Progress(scenario)
    try:
        result = runner.run(scenario, mode=args.mode, bag_dir=bag, on_status=progress.update if progress else None)
    finally:
        if progress:
            progress.close()
    if args.json:
        print(json.dumps(result, default=float))
    else:
        print_summary(result)
    return 1 if result.get("outcome") == "aborted" else 0


class _Progress:
    """A one-line live view of the run (sim time, cycle) on stderr."""

    def __init__(self, scenario) -> None:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        self.limit = scenario.run.time_limit_s
        self.p = Progress(TextColumn("[bold]docking[/] {task.description}"), BarColumn(), TimeElapsedColumn(),
                          transient=True, console=_stderr_console())
        self.task = self.p.add_task("starting", total=self.limit)
        self.p.start()

    def update(self, status: dict[str, Any]) -> None:
        t = status.get("sim_time_s")
        desc = f"cycle {status.get('cycle')}" + (f", t = {t:6.1f} s, fuel {status.get('fuel_used_kg', 0):5.1f} kg"
                                                 if t is not None else "")
        self.p.update(self.task, completed=min(t or 0.0, self.limit), description=desc)

    def close(self) -> None:
        self.p.stop()


def _stderr_console():
    from rich.console import Console

    return Console(stderr=True)


def print_summary(r: dict[str, Any]) -> None:
    def f(key: str, unit: str = "", fmt: str = "{:.3f}") -> str:
        v = r.get(key)
        return "—" if v is None or (isinstance(v, float) and v != v) else fmt.format(v) + unit

    print(f"outcome            {r.get('outcome')}" + (f"  ({r['detail']})" if r.get("detail") else ""))
    print(f"sim time           {f('sim_time_s', ' s', '{:.1f}')}   ({r.get('cycles')} cycles)")
    print(f"fuel used          {f('fuel_used_kg', ' kg', '{:.2f}')}")
    print(f"misalignment       {f('misalignment_deg', ' deg', '{:.2f}')}")
    print(f"lateral miss       {f('lateral_miss_m', ' m')}")
    print(f"closing speed      {f('closing_speed_mps', ' m/s')}")
    print(f"wall time          {f('wall_time_s', ' s', '{:.2f}')}   (real-time factor {r.get('realtime_factor')}, "
          f"mode {r.get('mode')}, guidance {r.get('guidance')}, profile {r.get('profile')})")
    print(f"bag                {r.get('bag')}   (Foxglove: layout src/avrd_bringup/foxglove/avrd-layout.json)")


def cmd_scenarios(args) -> int:
    from .scenario import Scenario, available, load

    if args.reference:
        from avrd_common.schema import field_docs

        print("| key | default | meaning |\n|---|---|---|")
        for name, doc, default in field_docs(Scenario):
            print(f"| `{name}` | `{json.dumps(default)}` | {doc} |")
        return 0
    for name in available():
        s = load(name)
        print(f"{name:20s} profile={s.profile} axis={s.target.tumble_axis} rate={s.target.tumble_rate_deg_h} deg/h")
    return 0


def cmd_bench(args) -> int:
    from .bench import main as bench_main

    return bench_main(args)


def _analysis(name: str, args) -> int:
    from . import analysis

    return getattr(analysis, name)(args)


def _campaign(args) -> int:
    from .campaign import main as campaign_main

    return campaign_main(args)


def _report(args) -> int:
    from .report import build_report

    try:
        path = build_report(pathlib.Path(args.dir))
    except ValueError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="avrd", description="Autonomous video rendezvous and docking (MCR-84-502).")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="one docking run, recorded to an MCAP bag under bags/")
    _add_scenario_args(p)
    p.add_argument("--mode", choices=["single", "multi"], default="single",
                   help="single: all nodes on one executor; multi: one process per node")
    p.add_argument("--bag", default=None, help="bag directory to write (must not exist; default bags/<name>-...)")
    p.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("scenarios", help="list the scenario files (--reference: every key, as a markdown table)")
    p.add_argument("--reference", action="store_true")
    p.set_defaults(func=cmd_scenarios)
    p = sub.add_parser("bench", help="real-time factor single/multi/pure, wall time per cycle by stage")
    _add_scenario_args(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bench)
    p = sub.add_parser("measure-errors", help="Table IV-1: image-interpretation errors at 10-286 m vs the paper")
    p.add_argument("--camera", choices=["broadcast", "line128"], default="broadcast")
    p.add_argument("--trials", type=int, default=200, help="random placements per range")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=lambda a: _analysis("cmd_measure_errors", a))
    p = sub.add_parser("filter-check", help="NEES/NIS consistency of both filters over seeded runs")
    p.add_argument("--runs", type=int, default=100, help="seeded runs (at least 50)")
    p.add_argument("--cycles", type=int, default=120)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=lambda a: _analysis("cmd_filter_check", a))
    p = sub.add_parser("batch", help="seeded runs one after another over rates x axes; success, median time, fuel")
    _add_scenario_args(p)
    p.add_argument("--rates", default="0,500,1000", help="tumble rates, deg/h, comma-separated")
    p.add_argument("--axes", default="pitch,yaw", help="tumble axes, comma-separated (yaw, pitch, roll)")
    p.add_argument("--runs", type=int, default=10, help="runs per cell")
    p.add_argument("--engine", choices=["graph", "pure"], default="graph",
                   help="graph: the ROS graph in one process (recorded to a temporary bag); pure: the cores only")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=lambda a: _analysis("cmd_batch", a))
    p = sub.add_parser("campaign", help="Monte Carlo campaign over profiles x rates x axes x seeds, on Dask")
    from .campaign import add_arguments

    add_arguments(p)
    p.set_defaults(func=_campaign)
    p = sub.add_parser("report", help="markdown report with PNG figures from a campaign directory")
    p.add_argument("dir", help="campaign output directory (holds results.jsonl)")
    p.set_defaults(func=_report)
    p = sub.add_parser("test", help="the whole test suite (handled by the ./avrd script: pytest)")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
