"""``./avrd bench``: real-time factors of the pure cores and the graph, time per cycle by stage."""
from __future__ import annotations

import argparse
import json
import math

from .args import add_scenario_args, scenario_from_args


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="real-time factor single/multi/pure, wall time per cycle by stage")
    add_scenario_args(p)
    p.add_argument("--json", action="store_true",
                   help="one JSON object: the headline figures (rtf_*, graph_over_pure_*, startup_*_s, "
                        "campaign_runs_per_min) first, then the full measurement")
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    from ..bench import measure, print_table

    m = measure(scenario_from_args(args))
    if args.json:  # one strict JSON object: a figure that could not be measured (NaN) is null
        print(json.dumps(_strict(m), default=float))
    else:
        print_table(m)
    return 0


def _strict(v):
    """NaN and infinities → None (numpy floats are floats; other numpy scalars go through ``default=float``)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _strict(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_strict(x) for x in v]
    return v
