"""In-process taps: a listener in a node's own process hears its publications directly, not through DDS.

Why (issue 14 §4): in ``--mode single`` the runner's recorder shares the process with every node. As a DDS
subscriber of every topic it doubled the graph's deliveries: each publication was delivered to it by Fast DDS (in
the publisher's call), queued as an executor event and called back in Python: the taps took ~0.5 ms a cycle off
the graph's overhead over the pure cores (README "Targets of the issues"). A tap receives the very bytes the
publisher hands to rmw, in the same call, as rclcpp's intra-process communication hands a message to a
subscription in the same process; the publication still goes to DDS for everyone else (a node in another process,
Foxglove, a user's ``--external`` node).

What is tapped is the listener's choice (the recorder: the topics whose publisher runs in its process); a tap
counts as a subscriber of its topic (:func:`count`), so the sim's graph check (every topic matched before cycle 0)
sees the recorder whichever way it listens. Taps belong to an rclpy Context (one run's graph): runs in one process,
one after the other or side by side, never hear each other. (:data:`RMW_SPENT`, a timing figure, is per process: it
describes a run only when the run is alone in its process, as in ``./avrd bench``.)
"""
from __future__ import annotations

import time
import weakref
from collections.abc import Callable
from typing import Any

Tap = Callable[[str, bytes], None]
"""``tap(topic, cdr_bytes)``: called in the publisher's thread, inside its ``publish``."""

RMW_SPENT = [0.0]
"""Wall time (s) in rclpy's ``publish`` (rmw, and Fast DDS's delivery to the readers in this process) since the
process started: ``./avrd bench`` reads what a run adds (``RunResult.messaging_per_cycle_ms``)."""

_TAPS: weakref.WeakKeyDictionary[Any, dict[str, list[Tap]]] = weakref.WeakKeyDictionary()


def _of(context) -> dict[str, list[Tap]]:
    taps = _TAPS.get(context)
    if taps is None:
        taps = _TAPS[context] = {}
    return taps


def add(context, topic: str, tap: Tap) -> None:
    """Have ``tap`` hear every publication on ``topic`` by a :class:`TappedPublisher` of ``context``."""
    _of(context).setdefault(topic, []).append(tap)


def remove(context, tap: Tap) -> None:
    """Stop ``tap`` hearing anything of ``context`` (no error if it was not added)."""
    for fns in _of(context).values():
        while tap in fns:
            fns.remove(tap)


def count(context, topic: str) -> int:
    """How many taps hear ``topic`` in ``context`` (each one a subscriber, for a graph check)."""
    return len(_of(context).get(topic, ()))


class TappedPublisher:
    """An rclpy publisher whose publications also reach the taps of its context and topic.

    ``publish`` takes the serialised message (``avrd_ros.msg_convert.wire``) or a generated one; a generated message
    is serialised here (:func:`serialised`) so that DDS and the taps get the same bytes.
    """

    def __init__(self, node, msg_type, topic: str, qos) -> None:
        self.topic = topic
        self.publisher = node.create_publisher(msg_type, topic, qos)
        self._taps = _of(node.context)

    def publish(self, msg: Any) -> None:
        data = bytes(msg) if isinstance(msg, (bytes, bytearray)) else serialised(msg)
        started = time.perf_counter()
        self.publisher.publish(data)
        RMW_SPENT[0] += time.perf_counter() - started
        for tap in self._taps.get(self.topic, ()):
            tap(self.topic, data)

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()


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
