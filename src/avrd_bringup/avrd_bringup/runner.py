"""Run one docking as a ROS 2 graph, in one process (one executor) or one process per node, recorded to MCAP.

The sim owns /clock and advances a decision cycle only when guidance has answered it (lockstep), so the
same scenario and seed give the same run in either mode. The runner only starts, watches and stops: it
leases a ROS domain (isolation), hosts the recorder, notices a dead or silent node (outcome ``aborted``
with its name, never a hang) and always closes the bag, on Ctrl-C, SIGTERM and SIGHUP (terminal closed) too
(the detail names the signal).

What a run leaves behind, and why (issue 12):

* nothing but its bag when it succeeds. A multi-process run writes no scratch directory: each node reads the
  scenario from an anonymous file on stdin and logs to another (``tempfile.TemporaryFile``, no name on disk), so
  even a SIGKILLed runner leaves no file. Only when a node fails (dies, hangs, never matches) are the logs and the
  scenario copied to a new ``$TMPDIR/avrd-run-*`` directory, named in the detail (``node logs in ...``).
* no process: node processes die with the runner (``avrd_ros.node_base.die_with_parent``: PR_SET_PDEATHSIG plus
  a parent check) and hold the domain lease (its descriptor is passed to them), so the domain is not handed to
  another run while any of them lives.
* nothing at all for bad input: :func:`check_bag_dir` refuses a bag directory that cannot be created before any
  ROS context exists (``ConfigError``: exit status 2 in the CLI).

Bring your own node (``external``, ``./avrd run --external NODE``): the runner starts every node but those, and
reports the environment an outside process needs to join the run's domain (``on_join``, the ``join:`` line: the
domain and the loopback-only DDS profile of :func:`avrd_bringup.isolation.join_env`). Nothing else changes: the sim
waits for the graph to match (``run.discovery_timeout_s``; the external node must have the endpoints its slot
has, docs/node-contract.md), then runs the lockstep; a slot that never joins or stops answering ends the run
``aborted`` with the sim's usual detail, the node marked ``(external)``. When the sim itself is external the
runner watches the run through the recorder (the final RunStatus, or silence past the timeouts), as it does for
``--mode multi``.

In a single-process run, what the nodes of the process publish reaches the others in-process
(avrd_ros.intra_process, as rclcpp's intra-process communication does for composed nodes; issue 14 §4): the
recorder through taps (the bytes each publisher hands to rmw, in its publish call), the nodes' inputs through
in-process subscriptions that the spin loop below drains, instead of Fast DDS delivering each message to each reader
and the executor calling back per message (together ~1 ms a cycle). Publications still go to rmw for other
processes; the topics of an ``--external`` node come through DDS, and with an external sim (which counts DDS
subscribers) everything does, as in ``--mode multi``. ``AVRD_INTRA_PROCESS=0``: everything through DDS.

Live (``live``, ``pace``): the recorder tees every message to a :class:`avrd_bringup.live.LiveServer`, and the
sim delays its next cycle in wall time to ``pace`` times real time (``SimNode``); neither touches a stage.
"""
from __future__ import annotations

import contextlib
import datetime as dt
import errno
import importlib
import json
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import IO, Any

from avrd_common import topics as tp
from avrd_common.faults import active_faults
from avrd_common.outcomes import Outcome
from avrd_common.schema import ConfigError
from avrd_common.wiring import Wiring

from .assembly import node_parameter
from .isolation import domain_lease, join_line, ros_env
from .replay import write_scenario
from .results import RunResult
from .scenario import Scenario

ROOT = pathlib.Path(os.environ.get("AVRD_ROOT", pathlib.Path.cwd()))


NODE_MODULES: dict[str, tuple[str, str]] = {  # node name: (module, class)
    tp.SIM: ("avrd_sim.node", "SimNode"),
    tp.VISION: ("avrd_vision.node", "VisionNode"),
    tp.POSITION: ("avrd_estimation.position_node", "PositionFilterNode"),
    tp.ATTITUDE: ("avrd_estimation.attitude_node", "AttitudeFilterNode"),
    tp.GUIDANCE: ("avrd_guidance.node", "GuidanceNode"),
}
"""Where each node lives; ``python -m <module> SCENARIO.json DOMAIN`` runs one in its own process."""

SLOTS: dict[str, str] = {"sim": tp.SIM, "vision": tp.VISION, "position_filter": tp.POSITION,
                         "attitude_filter": tp.ATTITUDE, "guidance": tp.GUIDANCE}
"""``--external`` names → node names."""

SIGNAL_TEXT = {signal.SIGINT: "SIGINT, Ctrl-C", signal.SIGTERM: "SIGTERM", signal.SIGHUP: "SIGHUP, terminal closed"}
"""The signals a run stops on (cleanly: final status, bag closed with its metadata) and how the detail names them."""


def default_bag_dir(scenario: Scenario) -> pathlib.Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return ROOT / "bags" / f"{scenario.name}-seed{scenario.seed}-{stamp}"


def _make_node(name: str, sc: dict[str, Any], context, pace: float | None = None):
    module, cls = NODE_MODULES[name]
    kwargs = {"pace": pace} if name == tp.SIM and pace is not None else {}
    return getattr(importlib.import_module(module), cls)(sc, context=context, **kwargs)


def external_nodes(scenario: Scenario, names: list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """The node names of ``--external`` slots (``guidance`` → ``guidance_node``), in graph order; ``ConfigError``
    for an unknown slot or one this scenario does not run (the attitude filter of phase2)."""
    wanted = []
    for name in names:
        node = SLOTS.get(name, name if name in SLOTS.values() else None)
        if node is None:
            raise ConfigError("--external", f"unknown node {name!r} (one of {', '.join(SLOTS)})")
        wanted.append(node)
    graph = Wiring.of(node_parameter(scenario)).nodes()
    for node in wanted:
        if node not in graph:
            raise ConfigError("--external", f"{node} does not run in this scenario (estimation.attitude.enabled "
                                            "is false)")
    return tuple(n for n in graph if n in wanted)


def check_pace(pace: float | None, external: tuple[str, ...] = ()) -> float | None:
    """``pace`` validated (a positive number, or None); ``ConfigError`` if it is not, or if the sim is external
    (its pace is then its own)."""
    if pace is None:
        return None
    from avrd_sim.node import check_pace as sim_check

    try:
        pace = sim_check(pace)
    except ValueError as exc:
        raise ConfigError("--pace", str(exc)) from None
    if tp.SIM in external:
        raise ConfigError("--pace", "the sim is external: pacing is the sim's (run yours paced)")
    return pace


def _mark_external(result: RunResult, external: tuple[str, ...]) -> None:
    """Say which node named in the detail was the user's: ``guidance_node (external) did not answer ...``; for a
    graph that never matched, ``guidance_node (external) did not join: discovery: ...`` when the slot's own topic
    has no publisher, else a hint that an external node must subscribe to what its slot does."""
    if not external or not result.detail:
        return
    detail = result.detail
    if detail.startswith("discovery:"):
        absent = [n for n in external if f"no publisher: {n}" in detail]
        if absent:
            detail = f"{', '.join(f'{n} (external)' for n in absent)} did not join: {detail}"
        else:
            detail = (f"{detail} (external: {', '.join(external)}; a node in a slot must subscribe to what the "
                      "slot's node does, docs/node-contract.md)")
    else:
        for node in external:
            if node in detail:
                detail = detail.replace(node, f"{node} (external)", 1)
    result.detail = detail


_INTERRUPTED: dict[str, Any] = {"flag": False, "signal": None}


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal; ``str()`` names it (``interrupted (SIGTERM)``)."""


@contextlib.contextmanager
def _interrupt_flag():
    """Ctrl-C, SIGTERM and SIGHUP set a flag that the spin loops check, instead of raising KeyboardInterrupt at a
    random point (inside rclpy's C++ code it surfaces as an unrelated RuntimeError), or, for SIGTERM and SIGHUP,
    killing the process with the bag unfinished (no metadata.yaml). Main thread only."""
    import threading

    _INTERRUPTED.update(flag=False, signal=None)
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        _INTERRUPTED["flag"] = True
        _INTERRUPTED["signal"] = _INTERRUPTED["signal"] or signum  # the first one names the interruption

    old = {sig: signal.signal(sig, handler) for sig in SIGNAL_TEXT}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def _check_interrupt() -> None:
    if _INTERRUPTED["flag"]:
        sig = _INTERRUPTED["signal"]
        raise Interrupted(f"interrupted ({SIGNAL_TEXT.get(sig, 'signal')})")


def check_bag_dir(bag_dir: pathlib.Path) -> None:
    """Refuse, before anything starts, a bag directory that exists or cannot be created (``ConfigError``).

    Probed by creating it and its missing parents and removing them again, so every reason the kernel has (a file
    in the path, a read-only or virtual filesystem such as /proc, a name too long, no permission) is found here
    and not after the ROS context is up; nothing is left behind.
    """
    bag_dir = pathlib.Path(bag_dir)
    if os.path.lexists(bag_dir):
        raise ConfigError("--bag", f"{_short_path(bag_dir)} already exists (a bag directory must be new)")
    created: list[pathlib.Path] = []
    missing = bag_dir
    while not os.path.lexists(missing) and missing != missing.parent:
        created.append(missing)
        missing = missing.parent
    if not missing.is_dir():
        raise ConfigError("--bag", f"cannot create {_short_path(bag_dir)}: {_short_path(missing)} is not a directory")
    try:
        for d in reversed(created):
            os.mkdir(d)
    except OSError as exc:
        raise ConfigError("--bag", f"cannot create {_short_path(bag_dir)}: "
                                   f"{exc.strerror or errno.errorcode.get(exc.errno or 0, exc)}") from None
    finally:
        for d in created:
            with contextlib.suppress(OSError):
                os.rmdir(d)


def _short_path(p: pathlib.Path, limit: int = 200) -> str:
    text = str(p)
    return text if len(text) <= limit else f"{text[:limit // 2]}...{text[-limit // 2:]} ({len(text)} characters)"


def _aborted(detail: str, **known: Any) -> RunResult:
    return RunResult(state="aborted", outcome=Outcome.ABORTED, detail=detail, **known)


def run(
    scenario: Scenario,
    mode: str = "single",
    bag_dir: pathlib.Path | None = None,
    on_status: Callable[[dict[str, Any]], None] | None = None,
    kill_node: tuple[str, float, int] | None = None,
    external: tuple[str, ...] | list[str] = (),
    on_join: Callable[[str], None] | None = None,
    live=None,
    pace: float | None = None,
    inline_bag: bool | None = None,
) -> RunResult:
    """Run the graph to an outcome; returns the summary (``RunResult.to_json()`` is the ``--json`` object).

    ``kill_node=(name, after_cycles, signal)`` (multi mode, for fault tests): send that node's process ``signal``
    (SIGKILL: it dies; SIGSTOP: it stops answering) once ``after_cycles`` cycles have run.
    ``external``: slots (``guidance`` or ``guidance_node``, ...) left to processes the user starts; ``on_join`` gets
    the ``join: VAR=value ...`` line they need, once the domain is leased. ``live``: a
    :class:`avrd_bringup.live.LiveServer` the recorder also feeds. ``pace``: publish cycles at most that many
    times real time (None: as fast as the graph answers). ``inline_bag``: write the bag in this process (True) or in
    a writer process of its own (False; avrd_bringup.bag_writer); None: a process of its own for a single-process
    run, whose lockstep then does not wait on the writing (unless ``AVRD_BAG_WRITER=inline`` or ``live``), inline for
    ``multi``, whose node processes already share the cores (and start up with the writer's ~0.2 s of CPU).
    """
    if mode not in ("single", "multi"):
        raise ValueError(f"mode must be 'single' or 'multi', got {mode!r}")
    external = external_nodes(scenario, list(external))
    pace = check_pace(pace, external)
    sc = node_parameter(scenario)
    bag_dir = pathlib.Path(bag_dir) if bag_dir else default_bag_dir(scenario)
    check_bag_dir(bag_dir)
    bag_dir.parent.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    with _interrupt_flag():  # through the post-processing too: a signal then no longer stops anything
        with domain_lease() as domain:
            from avrd_ros.dds import REMOVED_VARS

            for var in REMOVED_VARS:  # they would override the loopback-only profile ros_env selects
                os.environ.pop(var, None)
            os.environ.update(ros_env(domain))
            if external and on_join:
                on_join(join_line(domain))
            recorded: dict[str, list] = {}  # what the recorder wrote of the topics the figures need, decoded
            inline = mode == "multi" if inline_bag is None else bool(inline_bag)
            if mode == "single":
                result = _run_single(sc, int(domain), bag_dir, on_status, external, live, pace, recorded, inline)
            else:
                result = _run_multi(sc, domain, bag_dir, on_status, kill_node, external, live, pace, recorded,
                                    inline)
            _mark_external(result, external)
        write_scenario(bag_dir, scenario)  # the scenario travels with the bag (./avrd replay rebuilds nodes from it)
        if result.state == "finished":  # the closed-loop consistency figures, from what the graph recorded
            try:
                result.set_consistency(_consistency(bag_dir, scenario, recorded))
            except Exception as exc:  # noqa: BLE001 - a figure missing must not lose the run's result
                result.detail = (result.detail + "; " if result.detail else "") + f"consistency not computed: {exc}"
    result.bag, result.engine, result.domain = str(bag_dir), mode, int(domain)
    result.wall_time_s = round(time.monotonic() - started, 3)
    result.scenario, result.seed, result.profile = scenario.name, scenario.seed, scenario.profile
    result.guidance = scenario.guidance_mode
    result.faults = active_faults(scenario.faults)
    sim_t = result.sim_time_s or 0.0
    result.realtime_factor = round(sim_t / result.wall_time_s, 2) if result.wall_time_s > 0 else None
    return result


def _consistency(bag_dir: pathlib.Path, scenario: Scenario, recorded: dict[str, list]) -> dict[str, float | None]:
    """``pipeline.consistency_of_bag``, from the messages the recorder wrote to the bag (``recorded``: decoded, the
    same values the bag reader gives) instead of reading the bag back (~0.15 s a run); the bag when none were kept."""
    from .pipeline import consistency_of_bag

    return consistency_of_bag(bag_dir, scenario, bag=recorded or None)


def _final_result(recorder) -> RunResult | None:
    """The sim's own verdict, from the final RunStatus the recorder saw."""
    from avrd_ros.msg_convert import run_status_fields

    msg = getattr(recorder, "final_status", None)
    return None if msg is None else RunResult(**run_status_fields(msg))


def _run_single(sc, domain, bag_dir, on_status, external=(), live=None, pace=None,
                recorded: dict[str, list] | None = None, inline_bag: bool = False) -> RunResult:
    import rclpy

    from avrd_ros.node_base import make_executor

    from .recorder import Recorder

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    nodes: list = []
    recorder = sim = None
    result = _aborted("the graph did not start")
    executor = make_executor(ctx)
    from avrd_ros import intra_process
    from avrd_ros.intra_process import RMW_SPENT
    from avrd_ros.msg_convert import WIRE_SPENT

    wire_before, rmw_before = WIRE_SPENT[0], RMW_SPENT[0]
    try:
        local = [name for name in Wiring.of(sc).nodes() if name not in external]
        in_process = _in_process_topics(local)
        # before the nodes subscribe; with every node here, rmw only for what a DDS reader hears (the scene always)
        intra_process.deliver_in_process(ctx, in_process, skip_unheard=not external, rmw_always=(tp.MARKERS,))
        recorder = Recorder(bag_dir, context=ctx, tee=live, keep=_kept_topics(recorded), tapped=in_process,
                            inline=inline_bag)
        executor.add_node(recorder)
        for name in local:
            node = _make_node(name, sc, ctx, pace)
            intra_process.sim_time_in_process(node)  # its /clock in-process too, when the sim runs here
            nodes.append(node)
            executor.add_node(node)
        sim = nodes[0] if tp.SIM not in external else None
        last_cycle = -2
        try:
            if sim is None:  # the user's sim: follow the run through what the recorder sees
                result = _watch_recorder(executor, recorder, sc, on_status, {})
            else:
                while not sim.done:
                    executor.spin_once(timeout_sec=0.0 if intra_process.pending(ctx) else 0.05)
                    intra_process.drain(ctx)
                    _check_interrupt()
                    if on_status and sim.cycle != last_cycle:
                        last_cycle = sim.cycle
                        on_status({"cycle": sim.cycle, "sim_time_s": sim.truth.t,
                                   "fuel_used_kg": sim.truth.fuel_used})
                from avrd_ros.msg_convert import run_status_fields

                result = RunResult(**run_status_fields(sim.final_status))
                _drain(executor, recorder, 5.0, quiet=0.1, settled=0.01, image_every=sim.run_config.image_every_cycles)
        except Interrupted as exc:
            result = _aborted(str(exc))
        except KeyboardInterrupt:  # raised by a callback (e.g. an on_status that wants the run to stop)
            result = _aborted("interrupted (KeyboardInterrupt)")
        except Exception as exc:  # a node's callback raised: the run stops with its reason, bag kept
            result = _aborted(f"{type(exc).__name__}: {exc}")
        result.wall_per_cycle_s = _mean(getattr(sim, "wall_per_cycle", [])) if sim is not None else None
        cycles = max((sim.cycle if sim is not None else (result.cycles or 0)) + 1, 1)
        result.busy_per_cycle_ms_by_stage = {
            n.get_name(): round(1e3 * (n.busy_s if hasattr(n, "busy_s") else n.gate.busy_s) / cycles, 3)
            for n in nodes if hasattr(n, "busy_s") or hasattr(n, "gate")
        }
        if recorder is not None:
            result.messaging_per_cycle_ms = {
                "build_serialise": round(1e3 * (WIRE_SPENT[0] - wire_before) / cycles, 3),
                "publish": round(1e3 * (RMW_SPENT[0] - rmw_before) / cycles, 3),
                "record": round(1e3 * recorder.busy_s / cycles, 3)}
    finally:
        _close_graph(ctx, executor, recorder, nodes, result, recorded)
    return result


def _in_process_topics(local_nodes: list[str]) -> frozenset[str]:
    """The topics a single-process run delivers in-process (avrd_ros.intra_process): those whose publisher is one of
    ``local_nodes``; an ``--external`` node's topics come through DDS. Nothing when the sim is external (the user's
    sim counts the DDS subscribers of every topic, docs/node-contract.md, and only this process's sim knows to count
    an in-process one) or with ``AVRD_INTRA_PROCESS=0``."""
    from avrd_ros import intra_process

    if tp.SIM not in local_nodes or not intra_process.enabled():
        return frozenset()
    return frozenset(t.name for t in tp.GRAPH if t.publisher in local_nodes)


def _kept_topics(recorded: dict | None) -> frozenset[str]:
    """The topics the recorder keeps in memory for ``recorded`` (those the run's figures are computed from)."""
    if recorded is None:
        return frozenset()
    from .trajectory import BAG_TOPICS

    return frozenset(BAG_TOPICS)


def _close_graph(ctx, executor, recorder, nodes: list, result: RunResult, recorded: dict | None = None) -> None:
    """Teardown both modes share: the runner's verdict into the bag if the sim could not write one, close the
    bag, stop the executor, destroy this process's nodes, shut the context down; then the recording counts (and,
    for a finished run, the kept messages into ``recorded``)."""
    import rclpy

    if recorder is not None:
        if result.aborted and not recorder.final_status_seen:
            _write_status(recorder, result)
        recorder.close()
    executor.shutdown()
    for node in nodes + ([recorder] if recorder else []):
        with contextlib.suppress(Exception):
            node.destroy_node()
    if ctx.ok():
        rclpy.shutdown(context=ctx)
    result.recorded_messages = sum(recorder.counts.values()) if recorder else 0
    result.loop_wall_s = _loop_wall(recorder)
    if recorded is not None and recorder is not None and result.state == "finished":
        recorded.update(recorder.decoded())


def _loop_wall(recorder) -> float | None:
    """Wall time from cycle 0 to the final status: the run without start-up and shutdown."""
    first, last = recorder.status_wall if recorder else (None, None)
    return round(last - first, 3) if first is not None and last is not None else None


def _drain(executor, recorder, timeout: float, quiet: float = 0.25, settled: float | None = None,
           image_every: int = 0) -> None:
    """Spin until the recorder has the final RunStatus and then nothing new for ``quiet`` s (bounded in time).

    ``settled``: a shorter quiet that is enough once every answer of the last cycle that follows the lockstep
    one is in (:func:`_answers_in`: the centroids with the measurement, the guidance status with the command,
    the image and camera info of an image cycle); a node that never sends them only costs the full ``quiet``."""
    from avrd_ros import intra_process

    end = time.monotonic() + timeout
    last_total, last_change = -1, time.monotonic()
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01 if settled is not None else 0.02)
        intra_process.drain(recorder.context)  # the last cycle's in-process deliveries (single-process run)
        total = sum(recorder.counts.values())
        now = time.monotonic()
        if total != last_total:
            last_total, last_change = total, now
        elif recorder.final_status_seen and (now - last_change > quiet or (
                settled is not None and now - last_change > settled and _answers_in(recorder.counts, image_every))):
            return


def _answers_in(counts: dict[str, int], image_every: int) -> bool:
    """Every message a cycle's stages publish after their lockstep answer is in: as many centroids as measurements,
    guidance statuses as commands, and an image and a camera info per image cycle (``run.image_every_cycles``)."""
    meas = counts.get(tp.MEASUREMENT, 0)
    images = (meas - 1) // image_every + 1 if image_every > 0 and meas > 0 else 0
    return (counts.get(tp.CENTROIDS, 0) >= meas
            and counts.get(tp.GUIDANCE_STATUS, 0) >= counts.get(tp.THRUSTER_COMMAND, 0)
            and counts.get(tp.CAMERA_IMAGE, 0) >= images and counts.get(tp.CAMERA_INFO, 0) >= images)


def _write_status(recorder, result: RunResult) -> None:
    """Put the runner's own verdict in the bag when the sim could not (it died or hung)."""
    from avrd_msgs.msg import RunStatus
    from avrd_ros.intra_process import serialised
    from avrd_ros.msg_convert import header

    t = float(result.sim_time_s or recorder.last_ns / 1e9)
    if result.sim_time_s is None:
        result.sim_time_s = t
    msg = RunStatus(header=header(t), state="aborted", outcome=Outcome.ABORTED.value, sim_time=t,
                    detail=result.detail)
    msg.fuel_used = msg.misalignment_deg = msg.closing_speed = msg.lateral_miss = msg.range = float("nan")
    recorder.write(tp.RUN_STATUS, serialised(msg))


def _mean(xs):
    return round(sum(xs) / len(xs), 6) if xs else None


def _run_multi(sc, domain, bag_dir, on_status, kill_node, external=(), live=None, pace=None,
               recorded: dict[str, list] | None = None, inline_bag: bool = True) -> RunResult:
    """One process per node. Each gets the scenario on stdin and logs to an anonymous file (nothing named on disk
    unless a node fails), the domain lease's descriptor (the domain stays leased while it lives) and
    ``AVRD_PARENT_PID`` (it dies with this process). The node processes are started from the calling thread,
    which stays in this function until they are stopped (PR_SET_PDEATHSIG follows the thread that forked)."""
    import rclpy

    from avrd_ros.node_base import PARENT_PID_VAR, make_executor
    from avrd_sim.node import PACE_VAR

    from .recorder import Recorder

    payload = json.dumps(sc).encode()
    lease_fd = getattr(domain, "fd", None)
    node_env = dict(ros_env(domain), **{PARENT_PID_VAR: str(os.getpid())})
    node_env.pop(PACE_VAR, None)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(domain))
    executor = make_executor(ctx)
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, IO[bytes]] = {}
    recorder = None
    interrupted = False
    result = _aborted("the graph did not start")
    try:
        recorder = Recorder(bag_dir, context=ctx, tee=live, keep=_kept_topics(recorded),  # every topic through DDS
                            inline=inline_bag)
        executor.add_node(recorder)
        for name in Wiring.of(sc).nodes():
            if name in external:
                continue
            env = dict(node_env, **{PACE_VAR: repr(pace)}) if name == tp.SIM and pace is not None else node_env
            logs[name] = tempfile.TemporaryFile(prefix=f"avrd-{name}-")
            with tempfile.TemporaryFile(prefix="avrd-scenario-") as scenario_in:
                scenario_in.write(payload)
                scenario_in.seek(0)
                procs[name] = subprocess.Popen(
                    [sys.executable, "-m", NODE_MODULES[name][0], "-", str(int(domain))],
                    env=env, stdout=logs[name], stderr=subprocess.STDOUT, stdin=scenario_in,
                    start_new_session=True, pass_fds=(lease_fd,) if lease_fd is not None else (),
                )
        try:
            result = _watch_recorder(executor, recorder, sc, on_status, procs, logs, kill_node, pace)
        except Interrupted as exc:
            result = _aborted(str(exc))
            interrupted = True
    finally:
        _stop_all(procs)
        if result.aborted and not interrupted and procs:  # a node failed: keep what explains it, say where
            kept = _keep_logs(sc, logs)
            if kept is not None:
                result.node_logs = str(kept)
                result.detail = f"{result.detail} (node logs in {kept})"
        for fh in logs.values():
            fh.close()
        _close_graph(ctx, executor, recorder, [], result, recorded)
    return result


def _watch_recorder(executor, recorder, sc, on_status, procs: dict[str, subprocess.Popen],
                    logs: dict[str, IO[bytes]] | None = None, kill_node=None, pace: float | None = None) -> RunResult:
    """Spin until the sim's final RunStatus reaches the recorder, when the sim is not in this process (its own
    process, or the user's): a node process that exits, or a sim silent for longer than the run's timeouts (plus
    5 s of grace, plus a paced cycle), ends the run ``aborted`` naming it. Raises :class:`Interrupted` on a signal."""
    from avrd_common import constants as c
    from avrd_common.run_config import RunConfig
    from avrd_common.schema import build

    run_cfg = build(RunConfig, sc["run"], "run")
    paced_cycle = c.CYCLE_DT / pace if pace else 0.0
    last_progress = time.monotonic()
    last_seen = 0
    killed = False
    while True:
        executor.spin_once(timeout_sec=0.05)
        _check_interrupt()
        now = time.monotonic()
        if recorder.final_status_seen:
            result = _final_result(recorder) or _aborted("no final status")
            _drain(executor, recorder, 10.0, settled=0.05, image_every=int(run_cfg.image_every_cycles))
            return result
        n = recorder.counts.get(tp.RUN_STATUS, 0)
        if n != last_seen:
            last_seen, last_progress = n, now
            if on_status:
                on_status({"cycle": n - 1})
        if kill_node and not killed and n > kill_node[1]:
            procs[kill_node[0]].send_signal(kill_node[2])
            killed = True
        dead = [(name, p.returncode) for name, p in procs.items() if p.poll() is not None]
        if dead:
            name, rc = dead[0]
            return _aborted(f"{name} exited with code {rc}: {_tail(logs[name]) if logs else ''}")
        if last_seen == 0:
            limit = run_cfg.discovery_timeout_s + 5.0
            if now - last_progress > limit:
                return _aborted(f"{tp.SIM} did not start the run within {limit:.0f} s (no RunStatus)")
        elif now - last_progress > run_cfg.node_timeout_s + 5.0 + paced_cycle:
            return _aborted(f"{tp.SIM} stopped reporting for {now - last_progress:.1f} s")


def _read_log(fh: IO[bytes], limit: int | None = None) -> bytes:
    """A node's log so far (its last ``limit`` bytes), read with pread: the node shares the file offset."""
    try:
        size = os.fstat(fh.fileno()).st_size
        start = 0 if limit is None else max(0, size - limit)
        return os.pread(fh.fileno(), size - start, start)
    except (OSError, ValueError):
        return b""


def _tail(fh: IO[bytes], n: int = 300) -> str:
    return _read_log(fh, 4 * n).decode(errors="replace")[-n:].strip().replace("\n", " | ")


def _keep_logs(sc: dict[str, Any], logs: dict[str, IO[bytes]]) -> pathlib.Path | None:
    """Copy the nodes' logs and the scenario into a new ``$TMPDIR/avrd-run-*`` (the one thing a failed run keeps)."""
    try:
        kept = pathlib.Path(tempfile.mkdtemp(prefix="avrd-run-"))
        (kept / "scenario.json").write_text(json.dumps(sc))
        for name, fh in logs.items():
            (kept / f"{name}.log").write_bytes(_read_log(fh))
        return kept
    except OSError:
        return None


def _stop_all(procs: dict[str, subprocess.Popen], grace: float = 3.0) -> None:
    for p in procs.values():
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGCONT)  # a stopped node must be able to take the SIGTERM
                os.killpg(p.pid, signal.SIGTERM)
    end = time.monotonic() + grace
    for p in procs.values():
        try:
            p.wait(timeout=max(0.0, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()
