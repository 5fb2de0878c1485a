"""``./avrd soak``: runs back to back in both modes with random kills, then a check that nothing is left behind."""
from __future__ import annotations

import argparse
import json
import sys


def add_parser(sub) -> None:
    p = sub.add_parser("soak", help="runs back to back (both modes) with random kills; checks leftovers and bags")
    p.add_argument("--runs", type=int, default=50, help="runs after the solo ones (default 50)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random actions and delays")
    p.add_argument("--scenario", default="short_oracle", help="scenario of every run (a short one)")
    p.add_argument("--out", default=None, help="directory for the bags and the runs' TMPDIR (default: temporary, "
                                               "removed when the soak passes)")
    p.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    p.set_defaults(func=cmd_soak)


def cmd_soak(args: argparse.Namespace) -> int:
    """0: every check passed; 1: a problem was found (listed); 2: bad input."""
    from ..soak import print_summary, soak
    from .args import caller_path

    if args.runs < 1:
        print("avrd: bad input: --runs must be >= 1", file=sys.stderr)
        return 2

    def show(run) -> None:
        when = "" if run.action == "none" else f" after {run.delay_s:4.1f} s" + ("" if run.acted else " (had ended)")
        print(f"  run {run.index:3d} {run.mode:6s} {run.action:7s}{when}: {run.outcome} {run.detail[:70]}"
              f"{'  PROBLEM ' + '; '.join(run.problems) if run.problems else ''}", file=sys.stderr)

    summary = soak(runs=args.runs, seed=args.seed, scenario=args.scenario,
                   out_dir=caller_path(args.out) if args.out else None, progress=show)
    print_summary(summary, file=sys.stderr if args.json else sys.stdout)
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "runs_detail"}))
    return 0 if summary["ok"] else 1
