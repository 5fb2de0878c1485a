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
    except ImportError as exc:
        if not _interrupted(exc):
            raise
        # Ctrl-C (or SIGTERM/SIGHUP) while a compiled module was initialising: pybind11 and numpy turn the
        # KeyboardInterrupt into "ImportError: initialization failed" (soak, run 7 of a test soak: SIGINT during
        # scipy's import); it is the same interruption, before the run started
        print("\navrd: interrupted", file=sys.stderr)
        return 1


def _interrupted(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt is among ``exc``'s causes (``raise ... from`` or raised while handling one)."""
    seen: set[int] = set()
    cur: BaseException | None = exc
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt):
            return True
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return False
