"""Intra-process delivery: in one process, a publication reaches the listeners of that process without DDS.

Why (issue 14 §4): in ``--mode single`` every node and the runner's recorder share one process, and Fast DDS
delivered each publication to each of them (in the publisher's call), queued an executor event per reader and
called back into Python: ~1 ms a cycle of the graph's overhead over the pure cores. rclcpp has intra-process
communication for nodes composed in one process; rclpy has not, so this module does the same for AVRD's nodes:

* **taps** (:func:`add`): a listener that hears the very bytes the publisher hands to rmw, in the publisher's call:
  the recorder, which must see every message as it is published;
* **in-process subscriptions** (:func:`subscribe`): a node's input whose publisher runs in the same process
  (:func:`deliver_in_process` names those topics, the runner does it before it creates the nodes): the bytes are
  queued at publication and handed to the subscription's callback when the process's spin loop calls
  :func:`drain` (never inside the publisher's call: a cycle's chain of answers would nest without end). Cycle
  gating makes the order of deliveries irrelevant, and the run is the DDS-delivered run bit for bit (goldens).

A publication still goes to rmw as well, for every subscriber outside the process (a node in another process,
Foxglove, a user's ``--external`` node); when no node is external, only while a DDS reader has matched the
publisher (``skip_unheard``, :func:`deliver_in_process`: rclcpp's rule for intra-process publishers). A message
built by ``msg_convert.wire`` reaches the in-process subscriptions as the object it was encoded from
(``cdr.Encoded``: no decoding), and each node's sim time follows ``/clock`` in-process when the sim runs in the
process (:func:`sim_time_in_process`). A tap or an in-process subscription counts as a subscriber of its topic
(:func:`count`), so the sim's graph check (every topic matched before cycle 0) sees the graph whichever way its
parts listen; an outside process cannot see them (``ros2 topic info`` lists DDS endpoints only), so the runner
uses none of this when the sim is external (docs/node-contract.md). Everything belongs to an rclpy Context (one
run's graph): runs in one process, one after the other or side by side, never hear each other. (:data:`RMW_SPENT`,
a timing figure, is per process: it describes a run only when the run is alone in its process, as in
``./avrd bench``.) ``AVRD_INTRA_PROCESS=0`` in the environment turns it all off (every message through DDS);
``AVRD_RMW_UNHEARD=1`` only the skipping (every publication to rmw as well).
"""
from __future__ import annotations

import math
import os
import time
import weakref
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

Tap = Callable[[str, bytes], None]
"""``tap(topic, cdr_bytes)``: called in the publisher's thread, inside its ``publish``."""

RMW_SPENT = [0.0]
"""Wall time (s) in rclpy's ``publish`` (rmw, and Fast DDS's delivery to the readers in this process) since the
process started: ``./avrd bench`` reads what a run adds (``RunResult.messaging_per_cycle_ms``)."""


def enabled() -> bool:
    """False when ``AVRD_INTRA_PROCESS=0``: every message through DDS, for comparison."""
    return os.environ.get("AVRD_INTRA_PROCESS", "1") != "0"


def enabled_skip_unheard() -> bool:
    """False when ``AVRD_RMW_UNHEARD=1``: every publication also goes to rmw, heard or not, for comparison."""
    return os.environ.get("AVRD_RMW_UNHEARD", "0") != "1"


class _Graph:
    """One context's in-process listeners and the deliveries waiting for :func:`drain`."""

    def __init__(self) -> None:
        self.taps: dict[str, list[Tap]] = {}
        self.local_topics: frozenset[str] = frozenset()
        self.rmw_always: frozenset[str] = frozenset()  # local topics published to rmw even when no DDS reader
        self.skip_unheard = False
        self.subscribers: dict[str, list[Callable[[bytes], None]]] = {}
        self.queue: deque[tuple[Callable[[bytes], None], bytes]] = deque()


_GRAPHS: weakref.WeakKeyDictionary[Any, _Graph] = weakref.WeakKeyDictionary()


def _of(context) -> _Graph:
    graph = _GRAPHS.get(context)
    if graph is None:
        graph = _GRAPHS[context] = _Graph()
    return graph


def add(context, topic: str, tap: Tap) -> None:
    """Have ``tap`` hear every publication on ``topic`` by a :class:`TappedPublisher` of ``context``."""
    _of(context).taps.setdefault(topic, []).append(tap)


def remove(context, tap: Tap) -> None:
    """Stop ``tap`` hearing anything of ``context`` (no error if it was not added)."""
    for fns in _of(context).taps.values():
        while tap in fns:
            fns.remove(tap)


def deliver_in_process(context, topics: Iterable[str], *, skip_unheard: bool = False,
                       rmw_always: Iterable[str] = ()) -> None:
    """Declare the topics whose publishers run in this process: a node of ``context`` created afterwards subscribes
    to them in-process (:func:`in_process`), not through DDS.

    ``skip_unheard``: a publication on one of them goes to rmw only while a DDS reader has matched the publisher
    (rclcpp's rule for intra-process publishers: ``get_subscription_count() > get_intra_process_subscription_count()``)
    — except on the ``rmw_always`` topics. For a run whose every subscriber by design is in this process (the runner
    sets it when no node is ``--external``): nobody outside the process hears the topic unless it subscribed, and a
    reader that matches later gets what is published from then on (from :data:`HEARD_RECHECK_S` after it matched
    at most), not the transient-local history (as with rclcpp: docs/node-contract.md). Saves rmw's publish (~20 µs)
    on every message no one outside the process listens to."""
    graph = _of(context)
    graph.local_topics = frozenset(topics)
    graph.skip_unheard = bool(skip_unheard) and enabled_skip_unheard()
    graph.rmw_always = frozenset(rmw_always)


def in_process(context, topic: str) -> bool:
    """Whether a subscription to ``topic`` in ``context`` is served in-process."""
    return topic in _of(context).local_topics


def subscribe(context, topic: str, callback: Callable[[bytes], None]) -> None:
    """An in-process subscription: ``callback(cdr_bytes)`` for every publication on ``topic`` in ``context``, at the
    next :func:`drain`."""
    _of(context).subscribers.setdefault(topic, []).append(callback)


CLOCK_TOPIC = "/clock"


def sim_time_in_process(node) -> bool:
    """Have ``node``'s sim time (rclpy's TimeSource, ``use_sim_time``) follow ``/clock`` in-process when the sim
    publishing it runs in this process (:func:`in_process`); returns whether it does.

    rclpy's TimeSource subscribes every node to ``/clock`` through DDS; in one process that is one more DDS delivery
    per node and cycle, each decoded by rclpy into a generated message. This replaces that subscription by an
    in-process one that hands the same time to the TimeSource's own callback (``clock_callback``): the node's clock
    reads what it read before, as soon as the spin loop delivers (the nodes use sim time for nothing the lockstep
    depends on: their stamps come from the messages). Uses two attributes of rclpy's Node and TimeSource
    (``_time_source``, ``_clock_sub``; rclpy is pinned): without them the node keeps its DDS subscription."""
    source = getattr(node, "_time_source", None)
    dds_sub = getattr(source, "_clock_sub", None)
    if dds_sub is None or not in_process(node.context, CLOCK_TOPIC):
        return False
    from types import SimpleNamespace

    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    from .cdr import decoder

    decode = decoder(Clock)

    def on_clock(raw: bytes) -> None:
        message = decode(raw)
        clock = getattr(message, "_avrd_clock", None)  # the nodes of the process share the decoded message ...
        if clock is None:  # ... and the generated one the TimeSource takes (read only there): built once
            stamp = message.clock
            clock = message._avrd_clock = SimpleNamespace(clock=Time(sec=stamp.sec, nanosec=stamp.nanosec))
        source.clock_callback(clock)

    node.destroy_subscription(dds_sub)
    source._clock_sub = None
    subscribe(node.context, CLOCK_TOPIC, on_clock)
    return True


def count(context, topic: str) -> int:
    """How many taps and in-process subscriptions hear ``topic`` in ``context`` (each one a subscriber, for a graph
    check)."""
    graph = _of(context)
    return len(graph.taps.get(topic, ())) + len(graph.subscribers.get(topic, ()))


def pending(context) -> bool:
    """Whether deliveries wait for :func:`drain`."""
    graph = _GRAPHS.get(context)
    return bool(graph is not None and graph.queue)


DRAIN_BUDGET_S = 0.05
"""How long one :func:`drain` may deliver: in one process every answer of the lockstep is an in-process delivery, so
an unbounded drain would run the whole docking inside one call; the spin loop gets control back this often (its
signal checks, progress, the executor's timers: the sim's own ticks every 20 ms, its timeouts are seconds). 50 ms
rather than 10: each return to the executor costs a ``spin_once`` (~0.1–0.3 ms here); a nominal run spins ~35
times instead of ~165."""


def drain(context, budget_s: float = DRAIN_BUDGET_S) -> int:
    """Hand waiting publications to their in-process subscriptions, in publication order, including those the
    callbacks publish meanwhile, until none waits or ``budget_s`` of wall time has gone; returns how many. A
    callback's exception propagates (the run stops with it, as from the executor)."""
    graph = _GRAPHS.get(context)
    if graph is None:
        return 0
    queue, n = graph.queue, 0
    deadline = time.perf_counter() + budget_s
    while queue:
        callback, data = queue.popleft()
        n += 1
        callback(data)
        if time.perf_counter() > deadline:
            break
    return n


class TappedPublisher:
    """An rclpy publisher whose publications also reach the taps and in-process subscriptions of its context and
    topic.

    ``publish`` takes the serialised message (``avrd_ros.msg_convert.wire``) or a generated one; a generated message
    is serialised here (:func:`serialised`) so that DDS and the in-process listeners get the same bytes.
    """

    def __init__(self, node, msg_type, topic: str, qos) -> None:
        self.topic = topic
        self.publisher = node.create_publisher(msg_type, topic, qos)
        self._graph = graph = _of(node.context)
        self._only_if_heard = (graph.skip_unheard and topic in graph.local_topics
                               and topic not in graph.rmw_always)
        """Publish to rmw only while a DDS reader has matched (:func:`deliver_in_process`)."""
        self._heard, self._heard_asked = False, -math.inf

    def publish(self, msg: Any) -> None:
        # bytes as they are (cdr.Encoded: they carry their message for the in-process subscriptions)
        data = msg if isinstance(msg, bytes) else bytes(msg) if isinstance(msg, bytearray) else serialised(msg)
        started = time.perf_counter()
        if not self._only_if_heard or self._heard_at(started):
            self.publisher.publish(data)
        RMW_SPENT[0] += time.perf_counter() - started
        graph = self._graph
        for tap in graph.taps.get(self.topic, ()):
            tap(self.topic, data)
        for callback in graph.subscribers.get(self.topic, ()):
            graph.queue.append((callback, data))

    def _heard_at(self, now: float) -> bool:
        """Whether a DDS reader has matched, as rmw said at most :data:`HEARD_RECHECK_S` ago (asking costs ~1.5 µs a
        publication, ~0.04 ms a cycle)."""
        if now - self._heard_asked >= HEARD_RECHECK_S:
            self._heard, self._heard_asked = self.publisher.get_subscription_count() > 0, now
        return self._heard

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()


HEARD_RECHECK_S = 0.1
"""How long a skipping publisher (:func:`deliver_in_process`) goes by rmw's last answer to "has a DDS reader
matched?": a reader that matches gets what is published from at most this long after it matched (DDS discovery
itself takes about as long), and after the last one leaves, rmw gets the publications for at most this long. Each
publisher publishes about once a cycle, a cycle takes ~7 ms unpaced: a tenth of a second spares ~14 of 15 asks."""


def serialised(msg: Any) -> bytes:
    """A generated message as CDR with its alignment padding zeroed: rclpy's ``serialize_message`` leaves the padding
    as it found the buffer, so the same message could give other bytes each time (and a bag other bytes per run);
    rosbags reads those bytes back and writes them again with zeros (:mod:`avrd_ros.cdr`). For the few generated
    messages still published (none of the nodes' own; a message built elsewhere, the runner's own final status).
    Counted in ``msg_convert.WIRE_SPENT`` with the messages built for the wire."""
    from rclpy.serialization import serialize_message

    from . import cdr
    from .msg_convert import WIRE_SPENT

    started = time.perf_counter()
    data = cdr.encode(cdr.decoder(type(msg))(serialize_message(msg)))
    WIRE_SPENT[0] += time.perf_counter() - started
    WIRE_SPENT[1] += 1
    return data
