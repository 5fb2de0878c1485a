"""Recorder: every topic of the graph, raw CDR, into a rosbag2 directory with MCAP storage.

Written with rosbags (there is no rosbag2 wheel). Schemas are ``ros2msg`` with ``cdr`` encoding, which is
what Foxglove and ``mcap-ros2-support`` read; the avrd_msgs definitions are registered from the installed
``.msg`` files. Besides the graph's own topics the bag gets ``/tf`` (tf2_msgs/TFMessage) and ``/tf_static``,
re-packed from the TransformStamped topics, so any tf-aware viewer shows the frames.
The writer is closed on completion, on error and on Ctrl-C (``close()`` is idempotent).

A ``tee`` (``./avrd run --live``: :class:`avrd_bringup.live.LiveServer`) gets every message exactly as it goes into
the bag (topic, raw CDR, sim-time log time, the re-packed ``/tf`` and ``/tf_static`` included), so what is served
live is what is recorded; a failing tee is dropped with a warning, never the recording.

A runner killed outright (SIGKILL, power cut) cannot close its bag; what is on disk is then whatever the writer
had flushed. The MCAP writer keeps up to 1 MiB of messages in memory before it writes a chunk — the whole of a
default run — so the recorder closes the chunk and flushes the file at the end of a cycle once every
:data:`FLUSH_EVERY_S` of wall time: a killed run loses at most that much, and its ``.mcap`` (no summary, no
``metadata.yaml``) is read by a streaming reader (``bagread.stream_read``).
"""
from __future__ import annotations

import pathlib
import struct
import threading
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosbags.rosbag2 import StoragePlugin, Writer

from avrd_common import topics as tp
from avrd_ros import cdr, intra_process
from avrd_ros.node_base import LOCKSTEP_QOS

from .tfpack import run_status_state, transform_stamped_to_tf_message

FLUSH_EVERY_S = 1.0
"""Wall time between two flushes of the bag (each one adds a chunk: about 1 kB of index)."""
TF_TOPICS = {tp.TF_TARGET, tp.TF_CHASE}
TF_STATIC_TOPICS = {tp.TF_CAMERA}


def avrd_typestore():
    """The Jazzy typestore plus avrd_msgs, from the installed interface definitions: the one the nodes (de)serialise
    their messages with (:func:`avrd_ros.cdr.typestore`, built once per process)."""
    return cdr.typestore()


def _import_type(name: str):
    pkg, _, cls = name.split("/")
    module = __import__(f"{pkg}.msg", fromlist=[cls])
    return getattr(module, cls)


class Recorder(Node):
    """Subscribes (raw) to every topic in avrd_common.topics.GRAPH and writes each message as it arrives; the
    ``tapped`` topics it hears through in-process taps instead (``--mode single``: their publishers share its
    process; avrd_ros.intra_process), the very bytes handed to rmw, in the publisher's call."""

    def __init__(self, bag_dir: pathlib.Path, context=None, node_name: str = tp.RECORDER, tee=None,
                 keep: set[str] | frozenset[str] = frozenset(),
                 tapped: set[str] | frozenset[str] = frozenset()) -> None:
        super().__init__(node_name, context=context)
        self._tapped = frozenset(tapped)
        """Topics heard through in-process taps (avrd_ros.intra_process: their publishers run in this process)
        instead of a DDS subscription; every other topic of the graph is subscribed to."""
        self._tee = tee
        self._keep = frozenset(keep)
        self.kept: dict[str, list[tuple[int, bytes]]] = {t: [] for t in self._keep}
        """The messages of the ``keep`` topics as written to the bag, ``(log time ns, raw CDR)``: the runner computes
        the run's figures from them instead of reading the bag back."""
        self.bag_dir = pathlib.Path(bag_dir)
        self.store = avrd_typestore()
        self.writer = Writer(self.bag_dir, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self._lock = threading.Lock()
        self._closed = False
        self.counts: dict[str, int] = {}
        self.busy_s = 0.0  # wall time in write(): for a single-process run, inside the publishers' calls
        self.final_status_seen = False
        self.status_wall: tuple[float | None, float | None] = (None, None)  # first, last RunStatus (wall)
        self._conn = {}
        try:
            self._connect()
        except BaseException:
            intra_process.remove(self.context, self.write)  # a tap left behind would keep this recorder alive
            raise

    def _connect(self) -> None:
        """Each topic's bag connection and its DDS subscription or tap; /tf, /tf_static; the tee."""
        for topic in tp.GRAPH:
            self._conn[topic.name] = self.writer.add_connection(topic.name, topic.type, typestore=self.store)
            if topic.name in self._tapped:
                intra_process.add(self.context, topic.name, self.write)
                continue
            qos = LOCKSTEP_QOS if topic.name != tp.CLOCK else QoSProfile(depth=50)
            self.create_subscription(_import_type(topic.type), topic.name, self._make_cb(topic.name), qos, raw=True)
        self._tf = self.writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=self.store)
        self._tf_static = self.writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=self.store)
        self._static_done = False
        self._flushed = time.monotonic()
        if self._tee is not None:
            self._tee.open(self.store, {c.topic: c.msgtype for c in (*self._conn.values(), self._tf, self._tf_static)})

    def _emit(self, conn, ns: int, data: bytes) -> None:
        """Write one message to the bag, and to the tee if there is one."""
        self.writer.write(conn, ns, data)
        if self._tee is not None:
            try:
                self._tee.log(conn.topic, data, ns)
            except Exception as exc:  # noqa: BLE001 - the live view is an extra: the bag must not suffer from it
                self.get_logger().warn(f"live view stopped: {type(exc).__name__}: {exc}")
                self._tee = None

    def _make_cb(self, topic: str):
        def cb(raw: bytes) -> None:
            self.write(topic, raw)

        return cb

    def _stamp_ns(self, topic: str, raw: bytes) -> int:
        """Log time = the message's sim-time stamp, so Foxglove's timeline is sim time.

        Every graph topic but the MarkerArray starts with a std_msgs/Header (or, /clock, a Time), so the stamp
        is read straight from the first 8 bytes after the CDR encapsulation header: no full decode per message.
        """
        last = getattr(self, "_last_ns", 0)
        if topic == tp.MARKERS or len(raw) < 12:
            return last
        sec, nsec = struct.unpack_from("<iI" if raw[1] == 1 else ">iI", raw, 4)
        ns = sec * 1_000_000_000 + nsec
        if topic in TF_TOPICS or (topic in TF_STATIC_TOPICS and not self._static_done):
            self._write_tf(topic, transform_stamped_to_tf_message(raw), ns)
        if topic == tp.RUN_STATUS:
            now = time.monotonic()
            self.status_wall = (self.status_wall[0] or now, now)
            if run_status_state(raw) in ("finished", "aborted"):
                self.final_status = self.store.deserialize_cdr(raw, self._conn[topic].msgtype)
                self.final_status_seen = True
        return ns

    def _write_tf(self, topic: str, data: bytes, ns: int) -> None:
        if topic in TF_STATIC_TOPICS:
            if self._static_done:
                return
            self._static_done = True
            self._emit(self._tf_static, ns, data)
        else:
            self._emit(self._tf, ns, data)

    def write(self, topic: str, raw: bytes) -> None:
        started = time.perf_counter()
        with self._lock:
            if self._closed:
                return
            raw = bytes(raw)
            ns = self._stamp_ns(topic, raw)
            self._last_ns = max(ns, getattr(self, "_last_ns", 0))
            self._emit(self._conn[topic], ns, raw)
            if topic in self._keep:
                self.kept[topic].append((ns, raw))
            self.counts[topic] = self.counts.get(topic, 0) + 1
            if topic == tp.RUN_STATUS and time.monotonic() - self._flushed > FLUSH_EVERY_S:
                self._flush()
            self.busy_s += time.perf_counter() - started

    def _flush(self) -> None:
        """Write the pending chunk and flush the file (rosbags' MCAP storage; a no-op if its layout changes)."""
        self._flushed = time.monotonic()
        storage = getattr(self.writer, "storage", None)
        chunk = getattr(storage, "chunk", None)
        if chunk is None or not hasattr(storage, "close_chunk") or not chunk.bio.tell():
            return
        storage.close_chunk()
        storage.bio.flush()

    def decoded(self) -> dict[str, list]:
        """The kept messages decoded by rosbags (its message objects), in log-time order per topic, as
        :func:`avrd_bringup.bagread.read_bag` returns them from the bag: ``{topic: [(ns, message), ...]}``."""
        out: dict[str, list] = {}
        for topic, items in self.kept.items():
            if items:
                msgtype = self._conn[topic].msgtype
                out[topic] = [(ns, self.store.deserialize_cdr(raw, msgtype))
                              for ns, raw in sorted(items, key=lambda x: x[0])]
        return out

    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._closed = True
                intra_process.remove(self.context, self.write)
                self.writer.close()
