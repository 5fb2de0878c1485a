"""``./avrd run --live``: serve the run to Foxglove over its WebSocket protocol while it is recorded.

Why here and how:

* **The bag's bytes, live.** The recorder already receives every topic raw (CDR) with its sim-time log time and
  re-packs ``/tf`` and ``/tf_static``; each message it writes to the bag is also handed to :class:`LiveServer`
  (its ``tee``), which logs it unchanged on a Foxglove channel of the same topic, schema (``ros2msg``, the
  definition the bag's MCAP schema holds) and encoding (``cdr``). So the layout made for the bag
  (``src/avrd_bringup/foxglove/avrd-layout.json``) works on the live connection as it is, and nothing in the graph
  knows it is watched.
* **Sim time.** The server advertises the ``time`` capability and broadcasts the sim time of every cycle
  (``/clock``), so Foxglove's timeline is the bag's: message log times are sim time there too.
* **Latched topics.** Foxglove's protocol has no transient-local: a client that connects after the start would
  never see the scene markers (published once) or ``/tf_static``. The last message of those topics is kept and
  logged again when a client subscribes to them.
* **Pacing is not here.** Watching at X times real time is the sim's business (``SimNode(pace=X)``: it delays its
  next cycle in wall time); this module only forwards what the graph produced, so it cannot change a result.
* **Loopback only, checked first.** The server binds 127.0.0.1 (nothing leaves the machine, as with DDS); the CLI
  starts it before the bag directory is created, so a busy port is bad input (exit 2, one line, nothing written).

The Foxglove SDK (``foxglove-sdk``, a Rust core) runs the server in its own threads; logging is thread-safe.
"""
from __future__ import annotations

import threading
import time
from typing import Any

from foxglove.websocket import ServerListener

from avrd_common import topics as tp
from avrd_common.schema import ConfigError

HOST = "127.0.0.1"
DEFAULT_PORT = 8765
"""Foxglove's default WebSocket port (what its "Open connection" dialog proposes)."""
LATCHED_TOPICS = frozenset({tp.MARKERS, "/tf_static", tp.TF_CAMERA})
"""Topics published once (or rarely) that a late client must still get: re-sent when it subscribes."""
BACKLOG = 4096
"""Messages buffered per client before the oldest is dropped (an unpaced run sends ~20 per cycle)."""
LINGER_S = 1.0
"""Wall time the server stays up after the run, so the final messages reach the clients before it closes."""


class LiveServer:
    """A Foxglove WebSocket server on 127.0.0.1 that mirrors what the recorder writes to the bag."""

    def __init__(self, port: int = DEFAULT_PORT, name: str = "avrd") -> None:
        import foxglove
        from foxglove.websocket import Capability

        self._foxglove = foxglove
        self._context = foxglove.Context()
        self._lock = threading.Lock()
        self._channels: dict[str, Any] = {}
        self._topic_of_id: dict[int, str] = {}
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._closed = False
        try:
            self._server = foxglove.start_server(name=name, host=HOST, port=int(port), context=self._context,
                                                 capabilities=[Capability.Time], server_listener=_Listener(self),
                                                 message_backlog_size=BACKLOG)
        except RuntimeError as exc:  # FoxgloveError: Failed to bind port: Address already in use (os error 98)
            reason = str(exc).split(": ", 1)[-1] if ": " in str(exc) else str(exc)
            raise ConfigError("--port", f"cannot serve on {HOST}:{port}: {reason}") from None
        self.port = int(self._server.port)

    @property
    def url(self) -> str:
        return f"ws://{HOST}:{self.port}"

    def open(self, store, msgtypes: dict[str, str]) -> None:
        """Advertise one channel per recorded topic (``msgtypes``: topic → ROS type), schemas from ``store``."""
        schema_cls = self._foxglove.Schema
        with self._lock:
            for topic, msgtype in msgtypes.items():
                if topic in self._channels:
                    continue
                msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
                channel = self._foxglove.Channel(
                    topic, schema=schema_cls(name=msgtype, encoding="ros2msg", data=msgdef.encode()),
                    message_encoding="cdr", context=self._context)
                self._channels[topic] = channel
                self._topic_of_id[channel.id()] = topic

    def log(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Forward one recorded message (raw CDR, sim-time log time); the sim time goes out with ``/clock``."""
        channel = self._channels.get(topic)
        if channel is None or self._closed:
            return
        if topic in LATCHED_TOPICS:
            self._latched[topic] = (data, log_time_ns)
        channel.log(data, log_time=int(log_time_ns))
        if topic == tp.CLOCK:
            self._server.broadcast_time(int(log_time_ns))

    def resend_latched(self, channel_id: int) -> None:
        """A client subscribed: give it the latched message of that channel again (the others see a repeat)."""
        topic = self._topic_of_id.get(channel_id)
        kept = self._latched.get(topic) if topic else None
        if kept is not None and not self._closed:
            self._channels[topic].log(kept[0], log_time=kept[1])

    def close(self, linger_s: float = LINGER_S) -> None:
        """Stop serving after ``linger_s`` (idempotent); clients see the connection close."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        time.sleep(max(0.0, linger_s))
        for channel in self._channels.values():
            channel.close()
        self._server.stop()


class _Listener(ServerListener):
    """The SDK's ServerListener (its other callbacks keep the protocol's defaults): only subscriptions matter here
    (latched topics)."""

    def __init__(self, live: LiveServer) -> None:
        self._live = live

    def on_subscribe(self, client, channel) -> None:
        self._live.resend_latched(int(channel.id))
