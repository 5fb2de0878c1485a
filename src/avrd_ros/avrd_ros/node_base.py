"""Small pieces every AVRD node shares (ROS shell only): QoS, the scenario parameter, typed sections, main().

A node is a thin adapter: it takes the validated scenario (one JSON parameter), builds its stage from the
typed sections it owns (:func:`section`; every default lives in the schema, none here), gates its inputs by
cycle number (avrd_common.cycle_gate), converts messages (msg_convert) and calls the stage's ``step``.
"""
from __future__ import annotations

import json
import os
import signal
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
import rclpy.executors
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from avrd_common.schema import build

T = TypeVar("T")

LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    # a message published before a late subscriber matched is still delivered to it on matching
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Every lockstep topic: reliable and transient-local with a history of 1000 messages (one per cycle: a whole
run, 1000 cycles = 20 min of sim time), so a subscriber that matches late — the recorder in another process,
say — still receives everything published before it matched. Nothing is lost to discovery timing."""


def node_options(scenario: dict[str, Any]) -> dict[str, Any]:
    """Keyword arguments for ``Node(...)``: sim time on, the scenario as one JSON parameter."""
    return {
        "parameter_overrides": [
            Parameter("use_sim_time", Parameter.Type.BOOL, True),
            Parameter("scenario", Parameter.Type.STRING, json.dumps(scenario)),
        ],
        "automatically_declare_parameters_from_overrides": True,
    }


def section(scenario: dict[str, Any], path: str, cls: type[T]) -> T:
    """The typed section ``path`` (dotted, e.g. ``estimation.position``) of a validated scenario mapping."""
    value: Any = scenario
    for key in path.split("."):
        value = value[key]
    return build(cls, value, path)


def make_executor(context):
    """The executor every AVRD process spins: rclpy's EventsExecutor (about 20 % less overhead per message than
    the SingleThreadedExecutor here, same results); ``AVRD_EXECUTOR=single`` selects the classic one."""
    if os.environ.get("AVRD_EXECUTOR", "events") == "single":
        return rclpy.executors.SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def run_standalone(make_node: Callable[..., Node], argv: list[str] | None = None) -> int:
    """``main()`` of a node in its own process (``--mode multi``): ``python -m pkg.node SCENARIO.json DOMAIN``."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m <node module> SCENARIO.json DOMAIN_ID", file=sys.stderr)
        return 2
    with open(argv[0]) as fh:
        scenario = json.load(fh)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(argv[1]))
    node = make_node(scenario, context=ctx)
    executor = make_executor(ctx)
    executor.add_node(node)
    stop = {"flag": False}

    def _stop(*_):
        stop["flag"] = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    try:
        while not stop["flag"] and ctx.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        node.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    return 0
