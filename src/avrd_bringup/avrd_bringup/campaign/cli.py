"""``./avrd campaign``: its options, the command (run, report, print) and its exit status.

Exit status: 0 done (whatever the outcomes), 2 bad input (nothing started), 1 interrupted (Ctrl-C, SIGTERM or SIGHUP:
one line saying how many runs are recorded and how to resume; no traceback).
"""
from __future__ import annotations

import datetime as dt
import json
import pathlib
import sys

from ..stop_signals import stop_signals_interrupt
from .driver import run_campaign
from .plan import DEFAULT_ENGINE, ENGINES, PHASES, CampaignInputError
from .summary import print_summary


def add_arguments(p) -> None:
    """The ``./avrd campaign`` options (for cli.build_parser: ``campaign.add_arguments(p)``)."""
    p.add_argument("--profiles", default="phase2,phase3",
                   help="comma-separated: phase3,phase2,modern, or an ablation variant of modern (modern-aids, "
                        "modern-rf, modern-accel, modern-guidance, modern-choice: modern with that addition switched "
                        "off)")
    p.add_argument("--rates", default="500,1000,2000,3000,4000", help="comma-separated tumble rates, deg/h")
    p.add_argument("--axes", default="pitch,yaw", help="comma-separated tumble axes: yaw,pitch,roll")
    p.add_argument("--runs", type=int, default=10, help="runs per cell (profile × axis × rate)")
    p.add_argument("--workers", type=int, default=2, help="Dask worker processes of the local cluster")
    p.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (default: local cluster)")
    p.add_argument("--out", default=None, help="campaign directory (default campaigns/<time>); rerun to resume")
    p.add_argument("--seed", type=int, default=0, help="campaign seed (each run's seed is derived from it)")
    p.add_argument("--time-limit", dest="time_limit", type=float, default=400.0, help="sim time limit per run, s")
    p.add_argument("--engine", choices=ENGINES, default=DEFAULT_ENGINE,
                   help="pure (default): the cores without ROS, bit-identical to the graph; graph: the ROS graph per "
                        "run")
    p.add_argument("--keep-bags", dest="keep_bags", action="store_true", help="keep each run's bag in DIR/bags")
    p.add_argument("--run-timeout", dest="run_timeout", type=float, default=300.0, help="wall s per run")
    p.add_argument("--faults", action="append", default=[], metavar="KEY=VALUE",
                   help="inject a fault in every run (a key of the scenario's faults section, e.g. "
                        "frame_drop_probability=0.3; repeatable)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario override of every run (as ./avrd run --set; repeatable)")
    p.add_argument("--phase", choices=PHASES, default="uniform",
                   help="the target's initial tumble phase: uniform (drawn per run, recorded per row) or faceon "
                        "(docking face toward the chase)")
    p.add_argument("--json", action="store_true", help="print one JSON object on the last line")


def _recorded(out: pathlib.Path) -> int:
    try:
        return sum(1 for line in (out / "results.jsonl").read_text().splitlines() if line.strip())
    except OSError:
        return 0


def main(args) -> int:
    """``./avrd campaign``: 0 done (whatever the outcomes), 2 bad input (nothing started), 1 interrupted."""
    from ..cli.args import caller_path

    out = caller_path(args.out) if getattr(args, "out", None) else \
        pathlib.Path("campaigns") / dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    try:
        with stop_signals_interrupt():
            result = _run(args, out)
    except CampaignInputError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        how = str(exc) or "Ctrl-C"
        print(f"\navrd: campaign interrupted ({how}): {_recorded(out)} runs recorded in {out / 'results.jsonl'}; "
              "run the same command again to resume", file=sys.stderr)
        return 1
    result["report"] = _build_report(result["out_dir"])
    print_summary(result, file=sys.stderr if args.json else sys.stdout)
    if args.json:
        print(json.dumps(result, default=str))
    return 0


def _run(args, out: pathlib.Path) -> dict:
    return run_campaign(
        args.profiles, args.rates, args.axes, args.runs, out, workers=args.workers,
        scheduler=getattr(args, "scheduler", None), campaign_seed=getattr(args, "seed", 0) or 0,
        time_limit_s=getattr(args, "time_limit", 400.0), engine=getattr(args, "engine", DEFAULT_ENGINE),
        keep_bags=bool(getattr(args, "keep_bags", False)),
        run_timeout_s=getattr(args, "run_timeout", None) or 300.0,
        progress=not getattr(args, "no_progress", False), faults=getattr(args, "faults", None) or (),
        sets=getattr(args, "sets", None) or (),
        phase=getattr(args, "phase", "uniform"))


def _build_report(out_dir: str) -> str | None:
    """Call ``avrd_bringup.report.build_report(out_dir)`` when that package exists; its failure is reported."""
    try:
        from ..report import build_report
    except ImportError:
        return None
    try:
        r = build_report(out_dir)
        return str(r) if r is not None else "built"
    except Exception as exc:  # the campaign's results stay valid whatever the report does
        print(f"avrd: report failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return f"failed: {type(exc).__name__}: {exc}"
