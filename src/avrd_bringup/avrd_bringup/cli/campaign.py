"""``./avrd campaign`` and ``./avrd report``: the argument parsers (the work is in avrd_bringup.campaign/report)."""
from __future__ import annotations

import argparse
import sys


def add_parser(sub) -> None:
    from ..campaign import add_arguments
    from ..campaign import main as campaign_main

    p = sub.add_parser("campaign", help="Monte Carlo campaign over profiles x rates x axes x seeds, on Dask")
    add_arguments(p)
    p.set_defaults(func=campaign_main)
    p = sub.add_parser("report", help="markdown report with PNG figures from a campaign directory")
    p.add_argument("dir", help="campaign output directory (holds results.jsonl; relative to where you are)")
    p.set_defaults(func=cmd_report)


def cmd_report(args: argparse.Namespace) -> int:
    from ..report import build_report
    from .args import caller_path

    try:
        path = build_report(caller_path(args.dir))
    except ValueError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0
