"""The scenario options every command shares, the scenario they describe, and where relative paths start.

``./avrd`` changes to the checkout before it hands over (the virtual environment and the workspace live there),
so the directory the user typed the command in comes through ``$AVRD_CALLER_CWD``: every path argument
(``--scenario FILE``, ``--bag``, ``--out``, ``report DIR``) is taken relative to it, as any command-line tool would.
"""
from __future__ import annotations

import argparse
import os
import pathlib

from avrd_common.profile import PROFILES

from ..scenario import Scenario, load

CALLER_CWD_VAR = "AVRD_CALLER_CWD"


def caller_cwd() -> pathlib.Path:
    """The directory the user called ``./avrd`` from (the process's own when started otherwise)."""
    return pathlib.Path(os.environ.get(CALLER_CWD_VAR) or os.getcwd())


def caller_path(text: str | os.PathLike[str]) -> pathlib.Path:
    """A path argument as the user meant it: ``~`` expanded, a relative one taken from :func:`caller_cwd`."""
    p = pathlib.Path(text).expanduser()
    return p if p.is_absolute() else caller_cwd() / p


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="nominal", help="scenario name (in the scenarios folder) or a YAML file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario key, e.g. --set target.tumble_rate_deg_h=2000 (repeatable)")
    p.add_argument("--seed", type=int, default=None, help="the run's seed (overrides the scenario's)")
    p.add_argument("--guidance", choices=["paper", "oracle"], default=None,
                   help="paper: estimates drive guidance; oracle: truth-fed reference guidance")
    p.add_argument("--profile", choices=PROFILES, default=None,
                   help="new (phase3) or old (phase2) system of the report, or modern (phase3 improved)")


def scenario_from_args(args: argparse.Namespace, extra_overrides: list[str] | None = None,
                       seed: int | None = None) -> Scenario:
    """The validated scenario of ``--scenario``, ``--set``, ``--seed``, ``--guidance``, ``--profile``."""
    return load(args.scenario, list(args.overrides) + list(extra_overrides or []), cwd=caller_cwd(),
                seed=args.seed if seed is None else seed, guidance_mode=args.guidance, profile=args.profile)
