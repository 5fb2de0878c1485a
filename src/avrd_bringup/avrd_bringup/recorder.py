"""Recorder: every topic of the graph, raw CDR, into a rosbag2 directory with MCAP storage.

Written with rosbags (there is no rosbag2 wheel), by :mod:`avrd_bringup.bag_writer`: in a process of its own by
default (the recorder hands it the messages at a cycle's end, every ~0.25 s; the writing is off the lockstep's path),
in this one with ``AVRD_BAG_WRITER=inline`` or a live tee. Schemas are ``ros2msg`` with ``cdr`` encoding, which is
what Foxglove and ``mcap-ros2-support`` read; the avrd_msgs definitions are registered from the installed
``.msg`` files. Besides the graph's own topics the bag gets ``/tf`` (tf2_msgs/TFMessage) and ``/tf_static``,
re-packed from the TransformStamped topics, so any tf-aware viewer shows the frames.
The writer is closed on completion, on error and on Ctrl-C (``close()`` is idempotent).

A ``tee`` (``./avrd run --live``: :class:`avrd_bringup.live.LiveServer`) gets every message exactly as it goes into
the bag (topic, raw CDR, sim-time log time, the re-packed ``/tf`` and ``/tf_static`` included), so what is served
live is what is recorded; a failing tee is dropped with a warning, never the recording.

A runner killed outright (SIGKILL, power cut) cannot close its bag itself. The writer's process then still closes
it with everything handed over (all but the last ~0.25 s). An inline writer leaves whatever it had flushed: the MCAP
writer keeps up to 1 MiB of messages in memory before it writes a chunk — the whole of a default run — so it closes
the chunk and flushes the file at the end of a cycle once every ``bag_writer.FLUSH_EVERY_S`` of wall time: a killed
run loses at most that much, and its ``.mcap`` (no summary, no ``metadata.yaml``) is read by a streaming reader
(``bagread.stream_read``).
"""
from __future__ import annotations

import contextlib
import pathlib
import threading
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile

from avrd_common import topics as tp
from avrd_ros import cdr, intra_process
from avrd_ros.node_base import LOCKSTEP_QOS

from .bag_writer import BagWriter, WriterProcess, inline_requested
from .tfpack import run_status_state


def avrd_typestore():
    """The Jazzy typestore plus avrd_msgs, from the installed interface definitions: the one the nodes (de)serialise
    their messages with (:func:`avrd_ros.cdr.typestore`, built once per process)."""
    return cdr.typestore()


def _import_type(name: str):
    pkg, _, cls = name.split("/")
    module = __import__(f"{pkg}.msg", fromlist=[cls])
    return getattr(module, cls)


class Recorder(Node):
    """Subscribes (raw) to every topic in avrd_common.topics.GRAPH and records each message as it arrives; the
    ``tapped`` topics it hears through in-process taps instead (``--mode single``: their publishers share its
    process; avrd_ros.intra_process), the very bytes handed to rmw, in the publisher's call.

    ``inline=False``: hand the messages to a writer process (:class:`~avrd_bringup.bag_writer.WriterProcess`) instead
    of writing the bag in this process (:class:`~avrd_bringup.bag_writer.BagWriter`): not with a tee, nor with
    ``AVRD_BAG_WRITER=inline``."""

    def __init__(self, bag_dir: pathlib.Path, context=None, node_name: str = tp.RECORDER, tee=None,
                 keep: set[str] | frozenset[str] = frozenset(),
                 tapped: set[str] | frozenset[str] = frozenset(), inline: bool = True) -> None:
        super().__init__(node_name, context=context)
        self._tapped = frozenset(tapped)
        """Topics heard through in-process taps (avrd_ros.intra_process: their publishers run in this process)
        instead of a DDS subscription; every other topic of the graph is subscribed to."""
        self._keep = frozenset(keep)
        self.kept: dict[str, list[tuple[int, bytes]]] = {t: [] for t in self._keep}
        """The messages of the ``keep`` topics as written to the bag, ``(log time ns, raw CDR)``: the runner computes
        the run's figures from them instead of reading the bag back."""
        self.bag_dir = pathlib.Path(bag_dir)
        self.store = avrd_typestore()
        self.inline = inline or tee is not None or inline_requested()
        self._sink: BagWriter | WriterProcess = (
            BagWriter(self.bag_dir, tee=tee, warn=lambda text: self.get_logger().warn(text)) if self.inline
            else WriterProcess(self.bag_dir))
        self._lock = threading.Lock()
        self._closed = False
        self.counts: dict[str, int] = {}
        self.busy_s = 0.0  # wall time in write(): for a single-process run, inside the publishers' calls
        self.final_status_seen = False
        self.status_wall: tuple[float | None, float | None] = (None, None)  # first, last RunStatus (wall)
        try:
            self._connect()
        except BaseException:
            intra_process.remove(self.context, self.write)  # a tap left behind would keep this recorder alive
            with contextlib.suppress(Exception):  # the error that matters is the one being raised
                self._sink.close()
            raise

    def _connect(self) -> None:
        """Each topic's DDS subscription or tap."""
        for topic in tp.GRAPH:
            if topic.name in self._tapped:
                intra_process.add(self.context, topic.name, self.write)
                continue
            qos = LOCKSTEP_QOS if topic.name != tp.CLOCK else QoSProfile(depth=50)
            self.create_subscription(_import_type(topic.type), topic.name, self._make_cb(topic.name), qos, raw=True)

    def _make_cb(self, topic: str):
        def cb(raw: bytes) -> None:
            self.write(topic, raw)

        return cb

    def write(self, topic: str, raw: bytes) -> None:
        started = time.perf_counter()
        with self._lock:
            if self._closed:
                return
            ns = self._sink.write(topic, raw)  # copied there (the pipe's buffer, or the MCAP chunk); its log time
            if topic in self._keep:
                self.kept[topic].append((ns, bytes(raw)))  # plain bytes: an in-process tap's carry their message
            self.counts[topic] = self.counts.get(topic, 0) + 1
            if topic == tp.RUN_STATUS:
                self._on_status(raw)
            self.busy_s += time.perf_counter() - started

    @property
    def last_ns(self) -> int:
        """The latest stamp recorded (ns): the sim time the recording reached."""
        return self._sink.clock.last_ns

    def _on_status(self, raw: bytes) -> None:
        """A cycle's end: note the wall time and a final status; the bag writer's ``cycle_end``."""
        now = time.monotonic()
        self.status_wall = (self.status_wall[0] or now, now)
        if run_status_state(raw) in ("finished", "aborted"):
            self.final_status = self.store.deserialize_cdr(raw, tp.BY_NAME[tp.RUN_STATUS].type)
            self.final_status_seen = True
        self._sink.cycle_end()

    def decoded(self) -> dict[str, list]:
        """The kept messages decoded by rosbags (its message objects), in log-time order per topic, as
        :func:`avrd_bringup.bagread.read_bag` returns them from the bag: ``{topic: [(ns, message), ...]}``."""
        out: dict[str, list] = {}
        for topic, items in self.kept.items():
            if items:
                msgtype = tp.BY_NAME[topic].type
                out[topic] = [(ns, self.store.deserialize_cdr(raw, msgtype))
                              for ns, raw in sorted(items, key=lambda x: x[0])]
        return out

    def close(self) -> None:
        """Stop hearing, close the bag (a writer process: hand over the rest and wait for it); idempotent."""
        with self._lock:
            if not self._closed:
                self._closed = True
                intra_process.remove(self.context, self.write)
                self._sink.close()
