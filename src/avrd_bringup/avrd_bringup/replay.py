"""Replay a recorded bag into fresh instances of some nodes, in lockstep, and record a new bag (``./avrd replay``).

Why: to re-run a filter (or vision, or guidance) on the data of a recorded run — another gate, another Q — and see
what it changes, without rerunning the truth. The bag carries the scenario it ran (``scenario.json`` next to the
``.mcap``, written by the runner through :func:`write_scenario`), so the replayed nodes are built exactly as in the
run; ``--set`` overrides apply on top and are validated like any scenario (:mod:`avrd_bringup.scenario`).

How: one executor holds the replayed nodes, a player and a :class:`~avrd_bringup.recorder.Recorder` for the new bag.
The player publishes cycle k's recorded messages — the raw CDR bytes of every graph topic of the bag except the
topics the replayed nodes publish themselves — then waits until every replayed node has answered cycle k before it
publishes cycle k+1: the lockstep the sim imposes in a run. The nodes gate their inputs by cycle number as always,
so with unchanged parameters their outputs are bit-identical to the recorded ones (same bytes in, same stage, same
bytes out; a test checks it). An output of one replayed node feeds another replayed node live (filters and guidance
close their loop through the command); everything else comes from the bag. The replay is open loop: the truth and
the nodes not replayed keep their recorded behaviour, so a different estimate does not move the chase.

The new bag is complete (truth, transforms, markers, images: the same Foxglove layout works) with the replayed
nodes' outputs in place of the recorded ones, and its own ``scenario.json`` (overrides applied), so it can be
replayed in turn. Bad input (not a bag, truncated, wrong topics or types, no scenario, a node that is not replayable)
is refused with :class:`BadBag` / ``ConfigError`` before anything is written.
"""
from __future__ import annotations

import bisect
import contextlib
import datetime as dt
import importlib
import json
import math
import os
import pathlib
import re
import signal
import threading
import time
from collections import Counter, defaultdict
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from avrd_common import topics as tp
from avrd_common.schema import ConfigError
from avrd_common.wiring import Wiring

from .assembly import node_parameter
from .scenario import Scenario, from_mapping

SCENARIO_FILE = "scenario.json"
SCENARIO_FORMAT = "avrd-scenario/1"
PLAYER = "replay_player"

REPLAYABLE = {"vision": tp.VISION, "position_filter": tp.POSITION, "attitude_filter": tp.ATTITUDE,
              "guidance": tp.GUIDANCE}
"""``--nodes`` names → ROS node names. The sim is not replayable: it makes the truth the bag records."""

LOCKSTEP_OUTPUT = {tp.VISION: tp.MEASUREMENT, tp.POSITION: tp.POSITION_ESTIMATE, tp.ATTITUDE: tp.ATTITUDE_ESTIMATE,
                   tp.GUIDANCE: tp.THRUSTER_COMMAND}
"""The topic each node answers every cycle on: the player waits for it before the next cycle."""

LOCKSTEP_TOPICS = (tp.CYCLE_TRUTH, tp.MEASUREMENT, tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE, tp.THRUSTER_COMMAND)
"""Topics with exactly one message per cycle, cycles 0, 1, 2, ... in order (checked on every bag)."""

ARRIVAL_STAMPED = {tp.MARKERS}
"""Topics without a header: the recorder logs them at the latest stamp it has seen, so the player lets each reach the
recorder before it publishes the next message (the markers keep log time 0, as in the run)."""

_GATE_TOPIC = {  # a node's gate input name → (topic, shift): the message of cycle c feeds cycle c + shift
    "truth": (tp.CYCLE_TRUTH, 0), "meas": (tp.MEASUREMENT, 0), "pos": (tp.POSITION_ESTIMATE, 0),
    "att": (tp.ATTITUDE_ESTIMATE, 0), "prior": (tp.ATTITUDE_ESTIMATE, 1), "pos_prior": (tp.POSITION_ESTIMATE, 1),
    "cmd": (tp.THRUSTER_COMMAND, 1), "rf": (tp.RF, 0), "accel": (tp.ACCELEROMETER, 0),
}

READS = {
    tp.VISION: ("vision", "run.image_every_cycles", "seed"),
    tp.POSITION: ("estimation.position", "estimation.vehicle"),
    tp.ATTITUDE: ("estimation.attitude",),
    tp.GUIDANCE: ("guidance", "guidance_mode", "profile"),
}
"""The assembled scenario keys each node builds its stage from (to tell a ``--set`` that reaches none of them)."""
WIRING_KEYS = ("guidance_mode", "estimation.attitude.enabled", "sensors.rf.enabled", "sensors.accelerometer.enabled")


def node_inputs(node: str, wiring: Wiring) -> dict[str, int]:
    """The topics ``node`` gates a cycle on, with their shift — the same inputs as the node's own CycleGate
    (avrd_common.wiring for vision, the position filter and guidance; the attitude filter waits for measurement k and
    command k−1; the position filter also for the RF and accelerometer samples of cycle k when they run)."""
    gates = {tp.POSITION: wiring.position_filter_inputs(), tp.ATTITUDE: {"meas", "cmd"},
             tp.VISION: wiring.vision_inputs(),
             tp.GUIDANCE: wiring.guidance_inputs()}[node]
    unknown = sorted(gates - _GATE_TOPIC.keys())
    if unknown:  # the wiring grew an input this module does not know: say so rather than replay something else
        raise NotImplementedError(f"replay does not know {node}'s input {unknown[0]!r} (add it to "
                                  "avrd_bringup.replay._GATE_TOPIC)")
    return dict(_GATE_TOPIC[g] for g in sorted(gates))


def node_outputs(node: str) -> list[str]:
    return [t.name for t in tp.GRAPH if t.publisher == node]


class BadBag(ConfigError):
    """A bag that cannot be replayed (not a bag, truncated, wrong topics or types, no scenario): exit status 2."""

    def __init__(self, bag: pathlib.Path | str, message: str) -> None:
        super().__init__(str(bag), message)


def _one_line(text: object, limit: int = 160) -> str:
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 1] + "…"


# --- the scenario that travels with the bag -------------------------------------------------------------------


def write_scenario(bag_dir: pathlib.Path | str, scenario: Scenario, extra: dict[str, Any] | None = None) -> None:
    """Store the run's scenario next to the ``.mcap`` (``scenario.json``): what ``./avrd replay`` rebuilds nodes from.

    Both forms go in: ``scenario`` as loaded (profile defaults merged, derived keys unset), which replay loads with
    the ``--set`` overrides on top so derived keys follow them, and ``assembled``, the exact mapping the nodes were
    given (replay checks that this checkout still assembles the former into the latter). Written atomically after
    the bag is closed; a run that never created its bag directory gets none.
    """
    bag_dir = pathlib.Path(bag_dir)
    if not bag_dir.is_dir():
        return
    doc = {"format": SCENARIO_FORMAT, "scenario": scenario.as_dict(), "assembled": node_parameter(scenario),
           **(extra or {})}
    tmp = bag_dir / f".{SCENARIO_FILE}.tmp"
    tmp.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    tmp.replace(bag_dir / SCENARIO_FILE)


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _changed_keys(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    fa, fb = _flatten(json.loads(json.dumps(a))), _flatten(json.loads(json.dumps(b)))
    return sorted(k for k in fa.keys() | fb.keys() if fa.get(k) != fb.get(k))


def read_scenario(bag: RecordedBag, overrides: list[str]) -> tuple[Scenario, dict[str, Any], list[str]]:
    """The bag's scenario with ``overrides`` applied and validated; the stored document; notes for the user."""
    path = bag.dir / SCENARIO_FILE
    if not path.is_file():
        raise BadBag(bag.dir, f"no {SCENARIO_FILE} next to the .mcap, so the scenario to rebuild the nodes from is "
                              "unknown (bags recorded before replay existed lack it: rerun with ./avrd run)")
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise BadBag(bag.dir, f"{SCENARIO_FILE} is not readable JSON ({_one_line(exc)})") from None
    if not isinstance(doc, dict) or doc.get("format") != SCENARIO_FORMAT or not isinstance(doc.get("scenario"), dict):
        raise BadBag(bag.dir, f"{SCENARIO_FILE} is not an AVRD scenario record (format {SCENARIO_FORMAT!r})")
    try:
        recorded = from_mapping(doc["scenario"])
    except ConfigError as exc:
        raise BadBag(bag.dir, f"its {SCENARIO_FILE} does not validate with this checkout ({exc})") from None
    notes = []
    if isinstance(doc.get("assembled"), dict):
        diff = _changed_keys(node_parameter(recorded), doc["assembled"])
        if diff:
            notes.append(f"this checkout assembles the bag's scenario differently from the recording ({diff[0]}"
                         f"{f' and {len(diff) - 1} more' if len(diff) > 1 else ''}): outputs may differ")
    return from_mapping(doc["scenario"], overrides), doc, notes


def _unreached_overrides(doc: dict[str, Any], overrides: list[str], nodes: list[str]) -> list[str]:
    """Notes for each ``--set`` that changes nothing the replayed nodes read (the truth is recorded: a new tumble
    rate, say, changes nothing in a filter replay)."""
    reads = [p for n in nodes for p in READS[n]] + list(WIRING_KEYS)
    base = node_parameter(from_mapping(doc["scenario"]))
    notes = []
    for item in overrides:
        keys = _changed_keys(base, node_parameter(from_mapping(doc["scenario"], [item])))
        if not any(k == p or k.startswith(p + ".") for k in keys for p in reads):
            why = "it is the recorded value" if not keys else "the truth and the other nodes' outputs come from the bag"
            notes.append(f"--set {item} changes nothing the replayed nodes read ({why})")
    return notes


# --- reading a bag --------------------------------------------------------------------------------------------


@dataclass
class Message:
    topic: str
    log_time: int
    data: bytes
    cycle: int  # the message's cycle field, or (no such field) the cycle whose truth last preceded it


@dataclass
class RecordedBag:
    dir: pathlib.Path
    mcap: pathlib.Path
    messages: list[Message]  # file order: the order the recorder received them
    by_topic: dict[str, list[Message]] = field(default_factory=dict)

    def topic(self, name: str) -> list[Message]:
        return self.by_topic.get(name, [])

    @property
    def cycles(self) -> int:
        return len(self.topic(tp.CYCLE_TRUTH))

    @property
    def steps(self) -> int:
        return max(m.cycle for m in self.messages) + 1


def msg_class(type_name: str):
    pkg, _, cls = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)


def _normalized_msgdef(text: str) -> list[str]:
    """A message definition without comments and spacing, so a cosmetic difference is not a different type."""
    lines = (re.sub(r"#.*", "", line).split() for line in text.splitlines())
    return [" ".join(words) for words in lines if words]


def load_bag(path: pathlib.Path | str) -> RecordedBag:
    """Every message of an AVRD bag, raw, with its cycle; refuses what cannot be replayed (:class:`BadBag`)."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from .recorder import avrd_typestore

    given = pathlib.Path(path)
    bag_dir = given.parent if given.is_file() and given.suffix == ".mcap" else given
    if not given.exists():
        raise BadBag(given, "no such bag directory")
    if not bag_dir.is_dir():
        raise BadBag(given, "not a bag: expected the directory ./avrd run records (metadata.yaml + one .mcap)")
    mcaps = [given] if given.suffix == ".mcap" else sorted(bag_dir.glob("*.mcap"))
    if len(mcaps) != 1:
        raise BadBag(given, f"not a bag: expected one .mcap file in it, found {len(mcaps)}")
    mcap = mcaps[0]
    try:
        with open(mcap, "rb") as fh:
            reader = make_reader(fh)
            header, summary = reader.get_header(), reader.get_summary()
            if summary is None:
                raise BadBag(given, f"{mcap.name} has no summary: the recording was not closed (truncated?)")
            rows = [(summary.schemas.get(ch.schema_id), ch, m)
                    for _s, ch, m in reader.iter_messages(log_time_order=False)]
    except BadBag:
        raise
    except Exception as exc:  # the mcap reader raises many kinds of error on a cut or damaged file
        raise BadBag(given, f"truncated or corrupt MCAP {mcap.name} ({type(exc).__name__}: {_one_line(exc)})") from None
    if header.profile != "ros2":
        raise BadBag(given, f"not a ROS 2 bag (MCAP profile {header.profile!r})")
    store, checked = avrd_typestore(), set()
    messages: list[Message] = []
    has_cycle: dict[str, Any] = {}
    for schema, ch, m in rows:
        if ch.topic not in tp.BY_NAME:
            continue  # /tf and /tf_static: the recorder derives them from the transform topics
        want = tp.BY_NAME[ch.topic].type
        if ch.topic not in checked:
            checked.add(ch.topic)
            if schema is None or schema.name != want or ch.message_encoding != "cdr":
                got = schema.name if schema is not None else "no schema"
                raise BadBag(given, f"{ch.topic} has type {got} ({ch.message_encoding}), expected {want} (cdr)")
            installed = store.generate_msgdef(want, ros_version=2)[0]
            if _normalized_msgdef(schema.data.decode(errors="replace")) != _normalized_msgdef(installed):
                raise BadBag(given, f"{ch.topic} was recorded with another {want} definition than the installed one")
            cls = msg_class(want)
            has_cycle[ch.topic] = cls if "cycle" in cls.get_fields_and_field_types() else None
        cls = has_cycle[ch.topic]
        try:
            cycle = int(deserialize_message(bytes(m.data), cls).cycle) if cls is not None else -1
        except Exception as exc:  # a message that does not decode makes the bag unusable
            raise BadBag(given, f"a {ch.topic} message does not decode ({_one_line(exc)})") from None
        messages.append(Message(ch.topic, m.log_time, bytes(m.data), cycle))
    bag = RecordedBag(bag_dir, mcap, messages)
    for msg in messages:
        bag.by_topic.setdefault(msg.topic, []).append(msg)
    truth = bag.topic(tp.CYCLE_TRUTH)
    if not truth:
        raise BadBag(given, f"no {tp.CYCLE_TRUTH} messages: not the bag of an AVRD run")
    for topic in LOCKSTEP_TOPICS:
        cycles = [x.cycle for x in bag.topic(topic)]
        if cycles != list(range(len(cycles))):
            bad = next(i for i, c in enumerate(cycles) if c != i)
            raise BadBag(given, f"{topic} does not hold one message per cycle in order (cycle {bad} expected, "
                                f"{cycles[bad]} found)")
    starts = [x.log_time for x in truth]  # cycle k spans [truth k, truth k+1) in sim time
    for msg in messages:
        if msg.cycle < 0:
            msg.cycle = max(bisect.bisect_right(starts, msg.log_time) - 1, 0)
    return bag


# --- what to replay -------------------------------------------------------------------------------------------


@dataclass
class ReplayPlan:
    bag: RecordedBag
    scenario: Scenario
    nodes: list[str]  # ROS node names, in graph order
    inputs: dict[str, dict[str, int]]  # node → {topic: shift}
    answers: dict[str, set[int]]  # node → the cycles it will answer
    passthrough: list[str]  # the bag's topics the player publishes (all but the replayed nodes' outputs)
    overrides: list[str]
    notes: list[str]


def parse_nodes(text: str | None, wiring: Wiring) -> list[str]:
    """``--nodes a,b`` → ROS node names in graph order; default: the filters of the bag's graph."""
    if text is None:
        return [n for n in wiring.nodes() if n in (tp.POSITION, tp.ATTITUDE)]
    names = []
    for raw in (s.strip() for s in text.split(",") if s.strip()):
        short = raw.removesuffix("_node")
        if short == "sim":
            raise ConfigError("--nodes", "sim cannot be replayed: it makes the truth the bag records "
                                         "(./avrd run reruns the whole graph)")
        if short not in REPLAYABLE:
            raise ConfigError("--nodes", f"unknown node {raw!r} (replayable: {', '.join(REPLAYABLE)})")
        names.append(REPLAYABLE[short])
    if not names:
        raise ConfigError("--nodes", "name at least one node")
    return [n for n in (tp.VISION, tp.POSITION, tp.ATTITUDE, tp.GUIDANCE) if n in names]


def make_plan(bag: RecordedBag, scenario: Scenario, nodes: list[str], overrides: list[str], doc: dict[str, Any],
              notes: list[str]) -> ReplayPlan:
    """Check that the bag feeds every replayed node and work out, cycle by cycle, which nodes answer."""
    wiring = Wiring.of(node_parameter(scenario))
    for n in nodes:
        if n not in wiring.nodes():
            raise ConfigError("--nodes", f"{n.removesuffix('_node')} is not in this scenario's graph "
                                         "(estimation.attitude.enabled is false)")
    produced = {t: n for n in nodes for t in node_outputs(n)}
    inputs = {n: node_inputs(n, wiring) for n in nodes}
    for n in nodes:
        for topic in inputs[n]:
            if topic not in produced and not bag.topic(topic):
                producer = tp.BY_NAME[topic].publisher.removesuffix("_node")
                hint = f" (replay {producer} too)" if producer in REPLAYABLE else ""
                raise BadBag(bag.dir, f"no {topic} messages, which {n} needs{hint}")
    recorded = {t: {m.cycle for m in bag.topic(t)} for t in bag.by_topic}
    answers: dict[str, set[int]] = {n: set() for n in nodes}
    stopped: set[str] = set()
    for k in range(bag.steps):  # a gate runs cycles in order, so a node stops at its first missing input
        for n in nodes:
            if n in stopped:
                continue
            ready = all(k - shift < 0 or (k - shift in answers[produced[topic]] if topic in produced
                                          else k - shift in recorded.get(topic, ()))
                        for topic, shift in inputs[n].items())
            if ready:
                answers[n].add(k)
            else:
                stopped.add(n)
    for n in nodes:
        if not answers[n]:
            raise BadBag(bag.dir, f"{n} would answer no cycle: the bag has no cycle-0 inputs for it")
    passthrough = [t for t in bag.by_topic if t not in produced]
    return ReplayPlan(bag, scenario, nodes, inputs, answers, passthrough, list(overrides),
                      notes + _unreached_overrides(doc, overrides, nodes))


# --- the replay itself (ROS) ----------------------------------------------------------------------------------


@dataclass
class ReplayResult:
    bag: str
    out: str
    mcap: str | None
    nodes: list[str]
    overrides: list[str]
    cycles: int
    scenario: str
    seed: int
    wall_time_s: float
    error: str = ""
    notes: list[str] = field(default_factory=list)
    topics: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        return bool(self.error)

    @property
    def bit_identical(self) -> bool:
        return not self.failed and all(v["bit_identical"] for v in self.topics.values())

    def to_json(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in ("bag", "out", "mcap", "nodes", "overrides", "cycles", "scenario", "seed",
                                             "wall_time_s", "error", "notes", "topics")}
        out["bit_identical"] = self.bit_identical
        return _json_safe(out)


def _json_safe(v: Any) -> Any:
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    return v


def default_out_dir(bag: RecordedBag) -> pathlib.Path:
    from .runner import ROOT

    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return ROOT / "bags" / f"{bag.dir.name}-replay-{stamp}"


class _Interrupted(Exception):
    pass


@contextlib.contextmanager
def _interrupt_flag() -> Iterator[dict[str, Any]]:
    """Ctrl-C, SIGTERM and SIGHUP set a flag the player checks between spins (a KeyboardInterrupt raised inside
    rclpy's C++ code surfaces as an unrelated error); the bag is then closed as on any other ending. Main thread
    only. The same signals as a run's (avrd_bringup.runner), handled here so the two stay independent."""
    flag: dict[str, Any] = {"set": False}
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        flag["set"] = True
        flag.setdefault("signal", signal.Signals(signum).name)  # the first signal names the interruption

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        yield flag
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


class _Player:
    """Publishes the bag's messages cycle by cycle and waits, each cycle, for the replayed nodes' answers."""

    def __init__(self, plan: ReplayPlan, context, stop: dict[str, Any]) -> None:
        import rclpy
        from rclpy.qos import QoSProfile

        from avrd_ros.node_base import LOCKSTEP_QOS

        self.plan, self.stop = plan, stop
        self.node = rclpy.create_node(PLAYER, context=context)
        self.pubs = {t: self.node.create_publisher(msg_class(tp.BY_NAME[t].type), t,
                                                   QoSProfile(depth=10) if t == tp.CLOCK else LOCKSTEP_QOS)
                     for t in plan.passthrough}
        self.published: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.answered: dict[str, set[int]] = defaultdict(set)
        for n in plan.nodes:
            for t in node_outputs(n):
                self.node.create_subscription(msg_class(tp.BY_NAME[t].type), t, self._make_cb(t), LOCKSTEP_QOS)
        self.steps: list[list[Message]] = [[] for _ in range(plan.bag.steps)]
        for m in plan.bag.messages:
            if m.topic in self.pubs:
                self.steps[m.cycle].append(m)

    def _make_cb(self, topic: str):
        def cb(msg) -> None:
            self.received[topic] += 1
            if hasattr(msg, "cycle"):
                self.answered[topic].add(int(msg.cycle))

        return cb

    def _spin(self, executor) -> None:
        executor.spin_once(timeout_sec=0.02)
        if self.stop["set"]:
            raise _Interrupted

    def wait_matched(self, executor, timeout: float) -> str:
        """Every publisher of the player reaches the recorder and each replayed node that reads it (the clock: all
        nodes, sim time) before cycle 0 — the clock is volatile, the lockstep topics would not even need it."""
        def readers(topic: str) -> int:
            if topic == tp.CLOCK:
                return len(self.plan.nodes)
            return sum(topic in self.plan.inputs[n] for n in self.plan.nodes)

        want = {t: 1 + readers(t) for t in self.pubs}  # + 1: the recorder
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            short = {t: (p.get_subscription_count(), want[t]) for t, p in self.pubs.items()
                     if p.get_subscription_count() < want[t]}
            if not short:
                return ""
            self._spin(executor)
        t, (have, need) = next(iter(short.items()))
        return f"the replay graph did not match within {timeout:.0f} s ({t}: {have} of {need} subscribers)"

    def play(self, executor, recorder) -> str:
        """Play every cycle; '' when done, else why the replay stopped."""
        run = self.plan.scenario.run
        error = self.wait_matched(executor, run.discovery_timeout_s)
        if error:
            return error
        for k, batch in enumerate(self.steps):
            limit = run.discovery_timeout_s if k == 0 else run.node_timeout_s
            end = time.monotonic() + limit
            for m in batch:
                self.pubs[m.topic].publish(m.data)
                self.published[m.topic] += 1
                while m.topic in ARRIVAL_STAMPED and recorder.counts.get(m.topic, 0) < self.published[m.topic]:
                    if time.monotonic() > end:
                        return f"the recorder did not receive {m.topic} within {limit:.1f} s"
                    self._spin(executor)
            waiting = [n for n in self.plan.nodes if k in self.plan.answers[n]]
            while True:
                late = [n for n in waiting if k not in self.answered[LOCKSTEP_OUTPUT[n]]]
                if not late:
                    break
                if time.monotonic() > end:
                    return f"{late[0]} did not answer cycle {k} within {limit:.1f} s"
                self._spin(executor)
        return ""

    def drain(self, executor, recorder, timeout: float = 5.0, quiet: float = 0.1) -> str:
        """Spin until the recorder holds everything the player published and received, then nothing new for
        ``quiet`` s (images come after a node's lockstep answer); '' then, else what the recorder misses."""
        end = time.monotonic() + timeout
        last, since = None, time.monotonic()
        missing: dict[str, int] = {}
        while time.monotonic() < end:
            self._spin(executor)
            seen = (sum(recorder.counts.values()), sum(self.received.values()))
            now = time.monotonic()
            if seen != last:
                last, since = seen, now
                continue
            missing = {t: n - recorder.counts.get(t, 0) for t, n in (self.published + self.received).items()
                       if recorder.counts.get(t, 0) < n}
            if not missing and now - since > quiet:
                return ""
        if not missing:
            return f"the recording did not settle within {timeout:.0f} s"
        return "the recorder is missing " + ", ".join(f"{n} {t} message(s)" for t, n in missing.items())


def replay(plan: ReplayPlan, out_dir: pathlib.Path) -> ReplayResult:
    """Run the replay into ``out_dir`` (new) and compare its outputs with the recorded ones.

    The bag is closed and kept whatever happens (a failed replay says why in ``error``: a node that raised or did
    not answer in ``run.node_timeout_s``, or Ctrl-C).
    """
    import rclpy

    from avrd_ros.dds import REMOVED_VARS
    from avrd_ros.node_base import make_executor

    from .isolation import domain_lease, ros_env
    from .recorder import Recorder
    from .runner import NODE_MODULES

    sc = node_parameter(plan.scenario)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    error = "the replay graph did not start"
    with domain_lease() as domain, _interrupt_flag() as stop:
        # the process set-up of a run (avrd_bringup.runner.run): the run's own domain, loopback-only DDS
        for var in REMOVED_VARS:
            os.environ.pop(var, None)
        os.environ.update(ros_env(domain))
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=int(domain))
        executor = make_executor(ctx)
        nodes: list = []
        recorder = player = None
        try:
            recorder = Recorder(out_dir, context=ctx)
            executor.add_node(recorder)
            for name in plan.nodes:
                module, cls = NODE_MODULES[name]
                nodes.append(getattr(importlib.import_module(module), cls)(sc, context=ctx))
                executor.add_node(nodes[-1])
            player = _Player(plan, ctx, stop)
            executor.add_node(player.node)
            error = player.play(executor, recorder)
            if not error:
                error = player.drain(executor, recorder)
        except _Interrupted:
            error = f"interrupted ({stop.get('signal', 'signal')})"
        except Exception as exc:  # a replayed node's callback raised: stop, say why, keep the bag
            error = f"{type(exc).__name__}: {_one_line(exc, 300)}"
        finally:
            if recorder is not None:
                recorder.close()
            executor.shutdown()
            for node in nodes + [n for n in (recorder, player and player.node) if n is not None]:
                with contextlib.suppress(Exception):
                    node.destroy_node()
            if ctx.ok():
                rclpy.shutdown(context=ctx)
    write_scenario(out_dir, plan.scenario, extra={"replay": {
        "of": str(plan.bag.dir), "nodes": plan.nodes, "overrides": plan.overrides}})
    result = ReplayResult(
        bag=str(plan.bag.dir), out=str(out_dir), mcap=None, nodes=plan.nodes, overrides=plan.overrides,
        cycles=plan.bag.cycles, scenario=plan.scenario.name, seed=plan.scenario.seed,
        wall_time_s=round(time.monotonic() - started, 3), error=error, notes=plan.notes)
    mcaps = sorted(out_dir.glob("*.mcap"))
    result.mcap = str(mcaps[0]) if mcaps else None
    if not error:
        try:
            result.topics = compare(plan.bag, load_bag(out_dir), plan.nodes)
        except BadBag as exc:  # our own bag: not the user's bad input but a failed replay
            result.error = f"the new bag does not read back ({exc})"
    return result


# --- recorded against replayed --------------------------------------------------------------------------------


def _decoded(bag: RecordedBag, topic: str) -> dict[int, Any]:
    from rclpy.serialization import deserialize_message

    cls = msg_class(tp.BY_NAME[topic].type)
    return {m.cycle: deserialize_message(m.data, cls) for m in bag.topic(topic)}


def _mean(xs: list[float]) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return sum(xs) / len(xs) if xs else float("nan")


def _norm(v) -> float:
    return math.sqrt(sum(x * x for x in v))


def _vec(m) -> list[float]:
    return [m.x, m.y, m.z]


def _angle_deg(q1, q2) -> float:
    """The rotation angle between two attitude quaternions (either sign), degrees."""
    n1, n2 = _norm(q1), _norm(q2)
    if not (n1 > 0 and n2 > 0):
        return float("nan")
    dot = min(1.0, abs(sum(a * b for a, b in zip(q1, q2, strict=True))) / (n1 * n2))
    return math.degrees(2.0 * math.acos(dot))


def _metrics(topic: str, old: RecordedBag, new: RecordedBag, cycles: list[int]) -> dict[str, Any]:
    """What changed in a replayed node's lockstep output: mean |Δ| per cycle, and [recorded, replayed] figures.

    The error against the bag's truth leaves out cycle 0, the filters' start (the attitude filter's first estimate
    is still half-way from its prior, and one such outlier would mask any change elsewhere in an RMS).
    """
    a, b = _decoded(old, topic), _decoded(new, topic)
    out: dict[str, Any] = {}
    if topic in (tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE):
        truth = _decoded(old, tp.CHASE_TRUTH if topic == tp.POSITION_ESTIMATE else tp.TARGET_TRUTH)
        if topic == tp.POSITION_ESTIMATE:
            d1 = [_norm([x - y for x, y in zip(a[c].state[:3], b[c].state[:3], strict=True)]) for c in cycles]
            d2 = [_norm([x - y for x, y in zip(a[c].state[3:], b[c].state[3:], strict=True)]) for c in cycles]
            out.update(mean_abs_delta_position_m=_mean(d1), max_abs_delta_position_m=max(d1, default=0.0),
                       mean_abs_delta_velocity_mps=_mean(d2))

            def err(m, c):
                return _norm([x - y for x, y in zip(m.state[:3], _vec(truth[c].position), strict=True)])
            label = "rms_error_vs_truth_m"
        else:
            d1 = [_angle_deg(a[c].state[:4], b[c].state[:4]) for c in cycles]
            d2 = [_norm([x - y for x, y in zip(a[c].state[4:], b[c].state[4:], strict=True)]) for c in cycles]
            out.update(mean_abs_delta_attitude_deg=_mean(d1), max_abs_delta_attitude_deg=max(d1, default=0.0),
                       mean_abs_delta_momentum_nms=_mean(d2))

            def err(m, c):
                q = truth[c].attitude
                return _angle_deg(m.state[:4], [q.x, q.y, q.z, q.w])
            label = "rms_error_vs_truth_deg"
        figures = {
            "nis_mean": lambda m: _mean([m[c].nis for c in cycles if m[c].measurement_used]),
            "measurements_used": lambda m: sum(bool(m[c].measurement_used) for c in cycles),
            "rejected_total": lambda m: int(m[cycles[-1]].rejected_total),
            label: lambda m: math.sqrt(_mean([err(m[c], c) ** 2 for c in cycles if c in truth and c >= 1])),
        }
        for name, get in figures.items():
            out[name] = [get(a), get(b)]  # [recorded, replayed]
    elif topic == tp.MEASUREMENT:
        truth = _decoded(old, tp.CHASE_TRUTH)
        both = [c for c in cycles if a[c].valid and b[c].valid]
        out["mean_abs_delta_position_m"] = _mean(
            [_norm([x - y for x, y in zip(_vec(a[c].chase_position), _vec(b[c].chase_position), strict=True)])
             for c in both])
        out["valid"] = [sum(bool(m[c].valid) for c in cycles) for m in (a, b)]
        out["rms_error_vs_truth_m"] = [math.sqrt(_mean([
            _norm([x - y for x, y in zip(_vec(m[c].chase_position), _vec(truth[c].position), strict=True)]) ** 2
            for c in cycles if m[c].valid and c in truth])) for m in (a, b)]
    elif topic == tp.THRUSTER_COMMAND:
        out["commands_changed"] = sum(list(a[c].durations) != list(b[c].durations) for c in cycles)
        out["thrust_seconds"] = [sum(sum(m[c].durations) for c in cycles) for m in (a, b)]
    return out


def compare(old: RecordedBag, new: RecordedBag, nodes: list[str]) -> dict[str, dict[str, Any]]:
    """Per output topic of the replayed nodes: messages recorded and replayed, how many are bit-identical (paired by
    cycle), whether the whole topic is, and for the lockstep outputs what changed (:func:`_metrics`)."""
    out: dict[str, dict[str, Any]] = {}
    for n in nodes:
        for topic in node_outputs(n):
            a, b = old.topic(topic), new.topic(topic)
            if not a and not b:
                continue
            ra, rb = {m.cycle: m.data for m in a}, {m.cycle: m.data for m in b}
            common = sorted(ra.keys() & rb.keys())
            entry: dict[str, Any] = {
                "recorded": len(a), "replayed": len(b), "identical": sum(ra[c] == rb[c] for c in common),
                "bit_identical": [m.data for m in a] == [m.data for m in b]}
            if topic == LOCKSTEP_OUTPUT[n] and common:
                entry.update(_metrics(topic, old, new, common))
            out[topic] = entry
    return out
