"""``./avrd scenarios``: the scenario files, or (``--reference``) every scenario key as a markdown table."""
from __future__ import annotations

import argparse
import json


def add_parser(sub) -> None:
    p = sub.add_parser("scenarios", help="list the scenario files (--reference: every key, as a markdown table)")
    p.add_argument("--reference", action="store_true")
    p.set_defaults(func=cmd_scenarios)


def reference_table() -> str:
    """The markdown table of every scenario key (docs/scenario-reference.md is this, checked by a test)."""
    from avrd_common.schema import field_docs

    from ..scenario import Scenario

    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    lines = ["| key | default | meaning |", "|---|---|---|"]
    for name, doc, default in field_docs(Scenario):
        lines.append(f"| `{name}` | `{cell(json.dumps(default))}` | {cell(doc)} |")
    return "\n".join(lines)


def cmd_scenarios(args: argparse.Namespace) -> int:
    from ..scenario import available, load

    if args.reference:
        print(reference_table())
        return 0
    for name in available():
        s = load(name)
        print(f"{name:20s} profile={s.profile} axis={s.target.tumble_axis} rate={s.target.tumble_rate_deg_h} deg/h")
    return 0
