"""Small pieces every AVRD node shares (ROS shell only): QoS, the scenario parameter, typed sections, main().

A node is a thin adapter: it takes the validated scenario (one JSON parameter), builds its stage from the
typed sections it owns (:func:`section`; every default lives in the schema, none here), gates its inputs by
cycle number (avrd_common.cycle_gate), converts messages (msg_convert) and calls the stage's ``step``.

A node in its own process (``--mode multi``) dies with its runner: :func:`die_with_parent` asks the kernel for
SIGKILL when the runner goes (``PR_SET_PDEATHSIG``; SIGKILL because a stopped or stuck node must go too, and a
node holds nothing worth saving: the bag is the runner's), and the spin loop also stops as soon as the parent
is no longer the runner (the runner may have died before the request was made, or on a system without prctl).
Before this a SIGKILLed runner left its five nodes publishing, and the next run on that domain recorded them.
"""
from __future__ import annotations

import ctypes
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


FAST_DECODE = os.environ.get("AVRD_FAST_DECODE", "1") != "0"
"""Nodes decode their inputs with rosbags' serde (:mod:`avrd_ros.cdr`; ``AVRD_FAST_DECODE=0``: rclpy's own messages,
to compare)."""


def subscribe(node: Node, msg_type, topic: str, callback: Callable[[Any], None], qos=LOCKSTEP_QOS):
    """``node.create_subscription`` for a node's input: the message arrives serialised and is decoded by rosbags
    (:func:`avrd_ros.cdr.decoder`: the same field values, without rclpy building every nested default first:
    ~0.2 ms a cycle less for the CycleTruth alone); ``callback`` gets rosbags' message object (the message's
    attributes; numeric arrays as numpy arrays). A topic whose publisher runs in this process
    (:func:`avrd_ros.intra_process.in_process`) is subscribed to in-process, not through DDS."""
    from . import intra_process

    if not FAST_DECODE:
        return node.create_subscription(msg_type, topic, callback, qos)
    from .cdr import decoder

    decode = decoder(msg_type)  # in-process, bytes from mc.wire give back the message they were encoded from
    if intra_process.in_process(node.context, topic):  # its publisher runs in this process (--mode single)
        return intra_process.subscribe(node.context, topic, lambda raw: callback(decode(raw)))
    return node.create_subscription(msg_type, topic, lambda raw: callback(decode(raw)), qos, raw=True)


def advertise(node: Node, msg_type, topic: str, qos=LOCKSTEP_QOS):
    """``node.create_publisher`` for a node's output, through :class:`avrd_ros.intra_process.TappedPublisher`: the
    same rclpy publisher, whose publications also reach the in-process listeners of the topic (``--mode single``:
    the recorder's tap, the other nodes' in-process subscriptions)."""
    from .intra_process import TappedPublisher

    return TappedPublisher(node, msg_type, topic, qos)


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


PARENT_PID_VAR = "AVRD_PARENT_PID"
"""Set by the runner in a node process's environment: the pid the node must die with."""
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
SPIN_PERIOD_S = 0.05  # a node in its own process notices a stop request or a dead runner within this


def die_with_parent() -> int | None:
    """Arrange to be SIGKILLed when the runner (``$AVRD_PARENT_PID``) dies; return its pid (None: no runner).

    Exits at once if the runner is already gone (it died between starting us and this call, so no signal
    would ever come).
    """
    raw = os.environ.get(PARENT_PID_VAR)
    if not raw:
        return None
    parent = int(raw)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the spin loop's parent check still stops the node
        pass
    if os.getppid() != parent:
        os._exit(1)
    return parent


def parent_alive(parent: int | None) -> bool:
    """False once the runner has gone (the node was re-parented); always True for a node without a runner."""
    return parent is None or os.getppid() == parent


def run_standalone(make_node: Callable[..., Node], argv: list[str] | None = None) -> int:
    """``main()`` of a node in its own process (``--mode multi``): ``python -m pkg.node SCENARIO.json DOMAIN``
    (``-`` for SCENARIO.json: read it from stdin, which is how the runner passes it, leaving no file behind)."""
    parent = die_with_parent()
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m <node module> SCENARIO.json|- DOMAIN_ID", file=sys.stderr)
        return 2
    if argv[0] == "-":
        scenario = json.load(sys.stdin)
    else:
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

    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, _stop)
    try:
        while not stop["flag"] and ctx.ok() and parent_alive(parent):
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    finally:
        executor.shutdown()
        node.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    if parent is not None:  # started by a runner, which waits for this exit: skip the interpreter's teardown
        _quick_exit(0)
    return 0


def _quick_exit(code: int) -> None:
    """Exit now, after the ROS shutdown above: flush what Python buffered, then ``os._exit`` (no module teardown,
    no C++ static destructors: they took ~0.4 s per node process, the runner waiting on them; a node holds
    nothing else worth saving)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)
