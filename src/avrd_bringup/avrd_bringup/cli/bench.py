"""``./avrd bench``: real-time factors of the pure cores and the graph, time per cycle by stage."""
from __future__ import annotations

import argparse
import json

from .args import add_scenario_args, scenario_from_args


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="real-time factor single/multi/pure, wall time per cycle by stage")
    add_scenario_args(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    from ..bench import measure, print_table

    m = measure(scenario_from_args(args))
    if args.json:
        print(json.dumps(m, default=float))
    else:
        print_table(m)
    return 0
