"""The bag's writing half: rosbags' MCAP writer, in a process of its own (default) or in the caller's.

Why a process of its own: in a single-process run the recorder hears every message inside its publisher's call
(avrd_ros.intra_process taps), and writing it there — the log-time stamp, the ``/tf`` re-pack, rosbags' MCAP
record — was ~0.3 ms a cycle of the lockstep's critical path, on the one core the graph runs on. ``ros2 bag record``
is a process of its own for the same reason. Here the recorder appends each message (topic, raw CDR) to a buffer and
hands the cycle's messages to :class:`WriterProcess` at the cycle's end (the RunStatus), one write to a pipe; the
child (``python -m avrd_bringup.bag_writer BAG_DIR``, no rclpy) writes them with :class:`BagWriter`, the very
writer an inline recorder uses, on the other core. The bag is the same, byte for byte, either way (tested).

* **Order and log times** are the recorder's: the messages reach the child in the order the recorder heard them,
  and the child stamps them (:func:`stamp_ns`) as an inline writer would.
* **Nothing lost**: the child reads until the pipe closes, so it finishes and closes the bag (``metadata.yaml``
  included) even when the runner is killed outright; what the runner had not yet handed over is at most its
  current cycle. It runs in a session of its own, so a Ctrl-C in the terminal reaches the runner only, which then
  writes its verdict and closes the pipe.
* **Errors are the runner's**: a child that stopped (disk full, a bad directory) makes the next hand-over, or
  ``close()``, raise :class:`BagWriterError` with the child's last words (its stderr, kept in an anonymous file).
* ``AVRD_BAG_WRITER=inline`` writes in the recorder's process instead (to compare); so does a recorder with a live
  tee (``./avrd run --live``: the tee must see each message as it is written).
"""
from __future__ import annotations

import fcntl
import functools
import json
import os
import pathlib
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import BinaryIO

from avrd_common import topics as tp

from .tfpack import transform_stamped_to_tf_message

FLUSH_EVERY_S = 1.0
"""Wall time between two flushes of the bag (each one adds a chunk: about 1 kB of index)."""
TF_TOPICS = {tp.TF_TARGET, tp.TF_CHASE}
TF_STATIC_TOPICS = {tp.TF_CAMERA}
TF_TYPE = "tf2_msgs/msg/TFMessage"
TOPIC_NAMES = tuple(t.name for t in tp.GRAPH)
"""The graph's topics in a fixed order: a frame names its topic by index in this tuple."""
_FRAME = struct.Struct("<HI")  # topic index, CDR length
SEND_BYTES = 1 << 16
SEND_EVERY_S = 0.25
"""The recorder hands its buffer over at a cycle's end once it holds this much, or this long after the last hand-over:
the child then wakes every ten cycles or so, not every cycle (each wake-up, on a 2-core machine, is felt by the
graph), and a killed runner loses at most that much (the child itself writes to disk every :data:`FLUSH_EVERY_S`)."""
PIPE_BYTES = 1 << 20
"""Pipe capacity asked for (Linux's default ceiling): ~150 cycles of messages, so a child still starting up or
busy for a moment never holds the lockstep back."""


def inline_requested() -> bool:
    """True when ``AVRD_BAG_WRITER=inline``: write the bag in the recorder's own process."""
    return os.environ.get("AVRD_BAG_WRITER", "process") == "inline"


def stamp_ns(topic: str, raw: bytes) -> int | None:
    """A message's log time: its sim-time stamp, read from the first 8 bytes after the CDR encapsulation header
    (every graph topic but the MarkerArray starts with a std_msgs/Header or, /clock, a Time); None for a message
    without one (it is logged at the latest stamp seen)."""
    if topic == tp.MARKERS or len(raw) < 12:
        return None
    sec, nsec = struct.unpack_from("<iI" if raw[1] == 1 else ">iI", raw, 4)
    return sec * 1_000_000_000 + nsec


class LogClock:
    """The log time the bag gives each message — its sim-time stamp (:func:`stamp_ns`), or, for one without (the
    scene), the latest stamp so far — and that latest stamp: one bookkeeping for the writer and for the recorder,
    which keeps the log times of the messages it keeps."""

    def __init__(self) -> None:
        self.last_ns = 0

    def log_time(self, topic: str, raw: bytes) -> tuple[int, bool]:
        """(log time in ns, whether it is the message's own stamp)."""
        ns = stamp_ns(topic, raw)
        if ns is None:
            return self.last_ns, False
        self.last_ns = max(ns, self.last_ns)
        return ns, True


@functools.cache
def connection_schemas() -> list[tuple[str, str, str, str]]:
    """Every topic the bag gets — the graph's, ``/tf``, ``/tf_static`` — as (topic, type, message definition,
    RIHS01 hash), from the nodes' typestore (:func:`avrd_ros.cdr.typestore`): what the writer needs for a connection,
    so the writer's process needs no typestore of its own (building one, and importing every ROS distribution's
    types, would double its start-up)."""
    from avrd_ros import cdr

    store = cdr.typestore()
    topics = [(t.name, t.type) for t in tp.GRAPH] + [("/tf", TF_TYPE), ("/tf_static", TF_TYPE)]
    return [(name, msgtype, store.generate_msgdef(msgtype, ros_version=2)[0], store.hash_rihs01(msgtype))
            for name, msgtype in topics]


class BagWriter:
    """Graph messages (topic, raw CDR) into a new rosbag2 directory with MCAP storage, as the recorder hears them.

    Log time is the message's stamp (:func:`stamp_ns`), so Foxglove's timeline is sim time; ``/tf`` and
    ``/tf_static`` (tf2_msgs/TFMessage) are re-packed from the TransformStamped topics; the pending chunk goes to disk
    once every :data:`FLUSH_EVERY_S` of wall time at a cycle's end (:meth:`cycle_end`): the MCAP writer keeps up to
    1 MiB in memory — a whole default run — before it writes a chunk, so a killed writer loses at most that much."""

    def __init__(self, bag_dir: pathlib.Path | str, tee=None, warn: Callable[[str], None] = print,
                 schemas: list[tuple[str, str, str, str]] | None = None) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        schemas = connection_schemas() if schemas is None else schemas
        self.writer = Writer(pathlib.Path(bag_dir), version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        conns = {topic: self.writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=rihs01)
                 for topic, msgtype, msgdef, rihs01 in schemas}
        self._conn = {t.name: conns[t.name] for t in tp.GRAPH}
        self._tf, self._tf_static = conns["/tf"], conns["/tf_static"]
        self._static_done = False
        self._flushed = time.monotonic()
        self.clock = LogClock()
        self._warn = warn
        self._tee = tee
        if tee is not None:
            from avrd_ros import cdr

            tee.open(cdr.typestore(), {c.topic: c.msgtype for c in conns.values()})

    def write(self, topic: str, raw: bytes) -> int:
        """Write one message; returns its log time (ns)."""
        ns, stamped = self.clock.log_time(topic, raw)
        if stamped and topic in TF_TOPICS:
            self._emit(self._tf, ns, transform_stamped_to_tf_message(raw))
        elif stamped and topic in TF_STATIC_TOPICS and not self._static_done:
            self._static_done = True
            self._emit(self._tf_static, ns, transform_stamped_to_tf_message(raw))
        self._emit(self._conn[topic], ns, raw)
        return ns

    def _emit(self, conn, ns: int, data: bytes) -> None:
        """Write one message to the bag, and to the tee if there is one."""
        self.writer.write(conn, ns, data)
        if self._tee is not None:
            try:
                self._tee.log(conn.topic, data, ns)
            except Exception as exc:  # noqa: BLE001 - the live view is an extra: the bag must not suffer from it
                self._warn(f"live view stopped: {type(exc).__name__}: {exc}")
                self._tee = None

    def cycle_end(self) -> None:
        """A cycle's end: :meth:`flush` once every :data:`FLUSH_EVERY_S`."""
        if time.monotonic() - self._flushed > FLUSH_EVERY_S:
            self.flush()

    def flush(self) -> None:
        """Write the pending chunk and flush the file (rosbags' MCAP storage; a no-op if its layout changes)."""
        self._flushed = time.monotonic()
        storage = getattr(self.writer, "storage", None)
        chunk = getattr(storage, "chunk", None)
        if chunk is None or not hasattr(storage, "close_chunk") or not chunk.bio.tell():
            return
        storage.close_chunk()
        storage.bio.flush()

    def close(self) -> None:
        self.writer.close()


class BagWriterError(RuntimeError):
    """The bag writer's process stopped before the recording was complete."""


class WriterProcess:
    """:class:`BagWriter` in a child process, fed through a pipe: :meth:`write` buffers a message, :meth:`send` hands
    the buffer over (the recorder calls it at each cycle's end), :meth:`close` sends the rest and waits for the bag
    to be closed."""

    def __init__(self, bag_dir: pathlib.Path | str) -> None:
        self._stderr = tempfile.TemporaryFile()  # anonymous: nothing left on disk
        self.proc = subprocess.Popen([sys.executable, "-m", "avrd_bringup.bag_writer", str(bag_dir)],
                                     stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._stderr,
                                     start_new_session=True)
        assert self.proc.stdin is not None
        self._fd = self.proc.stdin.fileno()
        try:
            fcntl.fcntl(self._fd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        except (OSError, AttributeError):  # not Linux, or above the system's ceiling: the default pipe works too
            pass
        self._index = {name: i for i, name in enumerate(TOPIC_NAMES)}
        self.clock = LogClock()  # the child gives each message the same log time (its own BagWriter's clock)
        self._pending = bytearray(json.dumps(connection_schemas()).encode() + b"\n")  # the header: the schemas
        self._sent = time.monotonic()
        self._closed = False
        self._failed = False  # a hand-over raised BagWriterError already: nothing raises it again

    def write(self, topic: str, raw: bytes) -> int:
        """Buffer one message; returns the log time (ns) the child will give it."""
        self._pending += _FRAME.pack(self._index[topic], len(raw))
        self._pending += raw
        return self.clock.log_time(topic, raw)[0]

    def cycle_end(self) -> None:
        """:meth:`send`, if :data:`SEND_BYTES` are waiting or :data:`SEND_EVERY_S` have passed since the last."""
        if len(self._pending) >= SEND_BYTES or time.monotonic() - self._sent >= SEND_EVERY_S:
            self.send()

    def send(self) -> None:
        """Hand the buffered messages to the child (blocks only while the pipe is full). After a failed hand-over
        (reported once, by the :class:`BagWriterError` it raised) messages are dropped: the child is gone."""
        self._sent = time.monotonic()
        if self._failed:
            self._pending.clear()
            return
        view, sent = memoryview(self._pending), 0
        try:
            while sent < len(view):
                sent += os.write(self._fd, view[sent:])
        except OSError as exc:  # BrokenPipeError: the child is gone
            self._failed = True
            raise BagWriterError(self._failure(f"{type(exc).__name__}: {exc}")) from None
        finally:
            view.release()
        del self._pending[:sent]

    def close(self, timeout_s: float = 60.0) -> None:
        """Send what is left, close the pipe, wait for the child to close the bag; raises if it did not (unless a
        hand-over has raised that already)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.send()
        finally:
            try:
                self.proc.stdin.close()  # type: ignore[union-attr]
            except OSError:
                pass
            try:
                code = self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                code = None
        failure = None
        if code != 0 and not self._failed:
            failure = self._failure("did not finish" if code is None else "at the end of the run")
        self._stderr.close()
        if failure is not None:
            raise BagWriterError(failure)

    def _failure(self, what: str) -> str:
        """What became of the child — how it ended, its last stderr line — for the error message."""
        try:
            code = self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            code = None
        how = ("still running" if code is None else
               f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit code {code}")
        self._stderr.seek(0)
        lines = self._stderr.read().decode(errors="replace").strip().splitlines()
        last = lines[-1] if lines else "no message"
        return f"the bag writer (pid {self.proc.pid}) stopped ({what}; {how}): {last}"


def serve(bag_dir: str, stream: BinaryIO) -> int:
    """The child's loop: the schemas (one JSON line: :func:`connection_schemas`), then frames from ``stream`` into a
    :class:`BagWriter` until the stream ends; then close the bag."""
    schemas = [tuple(x) for x in json.loads(stream.readline())]
    writer = BagWriter(bag_dir, warn=lambda text: print(text, file=sys.stderr), schemas=schemas)  # type: ignore[arg-type]
    try:
        read = stream.read
        while True:
            head = read(_FRAME.size)
            if len(head) < _FRAME.size:
                break  # the runner closed the pipe (or is gone): finish the bag
            index, n = _FRAME.unpack(head)
            raw = read(n)
            if len(raw) < n:
                break
            topic = TOPIC_NAMES[index]
            writer.write(topic, raw)
            if topic == tp.RUN_STATUS:
                writer.cycle_end()
    finally:
        writer.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m avrd_bringup.bag_writer BAG_DIR  (frames on stdin)", file=sys.stderr)
        return 2
    code = serve(argv[0], sys.stdin.buffer)
    sys.stderr.flush()
    os._exit(code)  # the bag is closed: skip the interpreter's teardown, which the runner would wait for


if __name__ == "__main__":
    raise SystemExit(main())
