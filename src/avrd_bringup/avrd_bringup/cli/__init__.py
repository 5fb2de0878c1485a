"""``./avrd`` commands. The bootstrap script sets up the environment, then calls :func:`main`.

Exit status: 0 done (whatever the outcome of the docking), 2 bad input (nothing started, nothing written),
1 the run could not be carried out (aborted). Each command is a module with ``add_parser(subparsers)``; the
analyses and the bench take plain arguments and a Scenario, never argparse objects, so nothing imports back.
"""
from __future__ import annotations

import argparse
import sys

from avrd_common.schema import ConfigError

from ..stop_signals import stop_signals_interrupt
from . import analysis, bench, campaign, replay, run, scenarios, soak


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="avrd", description="Autonomous video rendezvous and docking (MCR-84-502).")
    sub = ap.add_subparsers(dest="command", required=True)
    for module in (run, scenarios, bench, analysis, campaign, replay, soak):
        module.add_parser(sub)
    sub.add_parser("test", help="the whole test suite (handled by the ./avrd script: pytest)")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        with stop_signals_interrupt():
            return args.func(args)
    except ConfigError as exc:
        print(f"avrd: bad input: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before or after a run (a run itself stops cleanly on Ctrl-C): no traceback
        print("\navrd: interrupted", file=sys.stderr)
        return 1
