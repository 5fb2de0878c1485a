"""The scenario options every command shares, and the scenario they describe."""
from __future__ import annotations

import argparse

from ..scenario import Scenario, load


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="nominal", help="scenario name (in the scenarios folder) or a YAML file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario key, e.g. --set target.tumble_rate_deg_h=2000 (repeatable)")
    p.add_argument("--seed", type=int, default=None, help="the run's seed (overrides the scenario's)")
    p.add_argument("--guidance", choices=["paper", "oracle"], default=None,
                   help="paper: estimates drive guidance; oracle: truth-fed reference guidance")
    p.add_argument("--profile", choices=["phase3", "phase2"], default=None, help="new (phase3) or old (phase2) system")


def scenario_from_args(args: argparse.Namespace, extra_overrides: list[str] | None = None,
                       seed: int | None = None) -> Scenario:
    """The validated scenario of ``--scenario``, ``--set``, ``--seed``, ``--guidance``, ``--profile``."""
    return load(args.scenario, list(args.overrides) + list(extra_overrides or []),
                seed=args.seed if seed is None else seed, guidance_mode=args.guidance, profile=args.profile)
