"""``./avrd replay BAG``: feed a bag's recorded inputs to fresh nodes, record a new bag, say what changed.

Everything about the bag and the scenario is checked before anything is written (exit 2, one line); a replay that
starts and cannot finish (a node raised or stopped answering, Ctrl-C) keeps its bag and exits 1.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def add_parser(sub) -> None:
    p = sub.add_parser("replay", help="feed a bag's recorded inputs to fresh filter/vision/guidance nodes; a new bag "
                                      "and what changed")
    p.add_argument("bag", metavar="BAG", help="a bag directory written by ./avrd run (or the .mcap in it); relative "
                                              "paths are taken from where you are")
    p.add_argument("--nodes", default=None, metavar="A,B",
                   help="nodes to replay: position_filter, attitude_filter, vision, guidance (default: the filters "
                        "of the bag's run)")
    p.add_argument("--bag", dest="out", default=None, metavar="OUT",
                   help="the new bag directory (must not exist; default bags/<BAG name>-replay-<time>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of the bag's scenario, e.g. estimation.position.gate_probability=0.99 "
                        "(repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    p.set_defaults(func=cmd_replay)


def cmd_replay(args: argparse.Namespace) -> int:
    from avrd_common.wiring import Wiring

    from .. import replay as rp
    from .. import runner
    from ..assembly import node_parameter
    from .args import caller_path

    bag = rp.load_bag(caller_path(args.bag))
    scenario, doc, notes = rp.read_scenario(bag, args.overrides)
    nodes = rp.parse_nodes(args.nodes, Wiring.of(node_parameter(scenario)))
    plan = rp.make_plan(bag, scenario, nodes, args.overrides, doc, notes)
    out = caller_path(args.out) if args.out else rp.default_out_dir(bag)
    runner.check_bag_dir(out)  # exists, or cannot be created: refused before any ROS context
    result = rp.replay(plan, out)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print_summary(result)
    if result.failed:
        print(f"avrd: replay failed: {result.error} (partial bag kept: {result.out})", file=sys.stderr)
    return 1 if result.failed else 0


def _g(v: Any, unit: str = "") -> str:
    return "—" if v is None or (isinstance(v, float) and v != v) else f"{v:.4g}{unit}"


def _pair(v: list, unit: str = "") -> str:
    return f"{_g(v[0], unit)} → {_g(v[1], unit)}"


def topic_line(topic: str, e: dict[str, Any]) -> str:
    """One line per replayed output: how many messages are bit-identical, then (lockstep outputs) what changed."""
    head = f"{topic}: {e['replayed']} messages ({e['recorded']} recorded), {e['identical']} bit-identical"
    if e["bit_identical"]:
        return head + " — the whole topic equals the recorded one"
    if not e["recorded"]:
        return head + " — the bag recorded none to compare with"
    parts = []
    if "mean_abs_delta_position_m" in e and "max_abs_delta_position_m" in e:
        parts.append(f"mean |Δ position| {_g(e['mean_abs_delta_position_m'], ' m')} (max "
                     f"{_g(e['max_abs_delta_position_m'], ' m')}), mean |Δ velocity| "
                     f"{_g(e['mean_abs_delta_velocity_mps'], ' m/s')}")
    if "mean_abs_delta_attitude_deg" in e:
        parts.append(f"mean |Δ attitude| {_g(e['mean_abs_delta_attitude_deg'], '°')} (max "
                     f"{_g(e['max_abs_delta_attitude_deg'], '°')}), mean |Δ L| {_g(e['mean_abs_delta_momentum_nms'])}"
                     " N·m·s")
    if "nis_mean" in e:
        parts.append(f"NIS mean {_pair(e['nis_mean'])}; measurements used {_pair(e['measurements_used'])}; "
                     f"refused {_pair(e['rejected_total'])}")
    if "rms_error_vs_truth_m" in e:
        parts.append(f"RMS error vs truth {_pair(e['rms_error_vs_truth_m'], ' m')}")
    if "rms_error_vs_truth_deg" in e:
        parts.append(f"RMS error vs truth {_pair(e['rms_error_vs_truth_deg'], '°')}")
    if "valid" in e:
        parts.append(f"valid {_pair(e['valid'])}; mean |Δ position| (both valid) "
                     f"{_g(e['mean_abs_delta_position_m'], ' m')}")
    if "commands_changed" in e:
        parts.append(f"{e['commands_changed']} commands changed; thrust-seconds {_pair(e['thrust_seconds'], ' s')}")
    return head + ("\n    " + "\n    ".join(parts) if parts else "")


def verdict(r) -> str:
    if r.bit_identical:
        return "bit-identical to the recorded outputs"
    if all(e["bit_identical"] or not e["recorded"] for e in r.topics.values()):
        return "new outputs only (the bag recorded none of them to compare with)"
    return "differs from the recorded outputs (see above)"


def print_summary(r) -> None:
    print(f"replayed           {', '.join(r.nodes)} on {r.bag}")
    print(f"                   ({r.cycles} cycles, scenario {r.scenario}, seed {r.seed}; fed the recorded inputs, "
          "open loop)")
    print(f"overrides          {' '.join(r.overrides) if r.overrides else 'none'}")
    for note in r.notes:
        print(f"note               {note}")
    for topic, e in r.topics.items():
        print(topic_line(topic, e))
    if r.topics:
        print("verdict            " + verdict(r))
    print(f"new bag            {r.mcap or r.out}   (Foxglove: layout src/avrd_bringup/foxglove/avrd-layout.json)")
    print(f"wall time          {r.wall_time_s:.2f} s")
