"""Run one docking as a ROS 2 graph, in one process (one executor) or one process per node, recorded to MCAP.

The sim owns /clock and advances a decision cycle only when guidance has answered it (lockstep), so the
same scenario and seed give the same run in either mode. The runner only starts, watches and stops: it
leases a ROS domain (isolation), hosts the recorder, notices a dead or silent node (outcome ``aborted``
with its name, never a hang) and always closes the bag, on Ctrl-C too.
"""
from __future__ import annotations

import contextlib
import datetime as dt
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
from dataclasses import dataclass
from typing import Any

from avrd_common import topics as tp
from avrd_common.profile import has_attitude_filter

from .isolation import domain_lease, ros_env
from .scenario import Scenario

ROOT = pathlib.Path(os.environ.get("AVRD_ROOT", pathlib.Path.cwd()))


@dataclass(frozen=True)
class NodeSpec:
    name: str
    module: str
    cls: str


def node_specs(sc: dict[str, Any]) -> list[NodeSpec]:
    specs = [
        NodeSpec(tp.SIM, "avrd_sim.node", "SimNode"),
        NodeSpec(tp.VISION, "avrd_vision.node", "VisionNode"),
        NodeSpec(tp.POSITION, "avrd_estimation.position_node", "PositionFilterNode"),
    ]
    if has_attitude_filter(sc["profile"]):
        specs.append(NodeSpec(tp.ATTITUDE, "avrd_estimation.attitude_node", "AttitudeFilterNode"))
    specs.append(NodeSpec(tp.GUIDANCE, "avrd_guidance.node", "GuidanceNode"))
    return specs


def expected_graph(sc: dict[str, Any]) -> dict[str, list[int]]:
    """Endpoints the sim waits to see before cycle 0: (publishers, subscribers) per lockstep topic."""
    oracle = sc["guidance_mode"] == "oracle"
    att = has_attitude_filter(sc["profile"])
    g = 0 if oracle else 1
    graph = {
        tp.CYCLE_TRUTH: [1, 2 + (1 if oracle else 0)],
        tp.MEASUREMENT: [1, 3 + (1 if att else 0) + g],
        tp.POSITION_ESTIMATE: [1, 2 + g],
        tp.THRUSTER_COMMAND: [1, 3 + (1 if att else 0)],
        tp.RUN_STATUS: [1, 1],
    }
    if att:
        graph[tp.ATTITUDE_ESTIMATE] = [1, 3 + g]  # + vision (pose prior)
    return graph


def runtime_scenario(scenario: Scenario) -> dict[str, Any]:
    sc = scenario.as_dict()
    sc["_graph"] = expected_graph(sc)
    return sc


def default_bag_dir(scenario: Scenario) -> pathlib.Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return ROOT / "bags" / f"{scenario.name}-seed{scenario.seed}-{stamp}"


def _make_node(spec: NodeSpec, sc: dict[str, Any], context):
    cls = getattr(importlib.import_module(spec.module), spec.cls)
    return cls(sc, context=context)


_INTERRUPTED = {"flag": False}


@contextlib.contextmanager
def _interrupt_flag():
    """Ctrl-C / SIGTERM set a flag that the spin loops check, instead of raising KeyboardInterrupt at a random
    point (inside rclpy's C++ code it surfaces as an unrelated RuntimeError). Main thread only."""
    import threading

    _INTERRUPTED["flag"] = False
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        _INTERRUPTED["flag"] = True

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def _check_interrupt() -> None:
    if _INTERRUPTED["flag"]:
        raise KeyboardInterrupt


def run(
    scenario: Scenario,
    mode: str = "single",
    bag_dir: pathlib.Path | None = None,
    on_status: Callable[[dict[str, Any]], None] | None = None,
    kill_node: tuple[str, float, int] | None = None,
) -> dict[str, Any]:
    """Run the graph to an outcome; returns the summary (the ``--json`` object).

    ``kill_node=(name, after_cycles, signal)`` (multi mode, for fault tests): send that node's process ``signal``
    (SIGKILL: it dies; SIGSTOP: it stops answering) once ``after_cycles`` cycles have run.
    """
    if mode not in ("single", "multi"):
        raise ValueError(f"mode must be 'single' or 'multi', got {mode!r}")
    sc = runtime_scenario(scenario)
    bag_dir = pathlib.Path(bag_dir) if bag_dir else default_bag_dir(scenario)
    if bag_dir.exists():
        raise FileExistsError(f"bag directory {bag_dir} already exists")
    bag_dir.parent.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    with domain_lease() as domain, _interrupt_flag():
        os.environ.update(ros_env(domain))
        os.environ.pop("ROS_LOCALHOST_ONLY", None)
        if mode == "single":
            result = _run_single(sc, domain, bag_dir, on_status)
        else:
            result = _run_multi(sc, domain, bag_dir, on_status, kill_node)
    result.update(
        bag=str(bag_dir), mode=mode, domain=domain, wall_time_s=round(time.monotonic() - started, 3),
        scenario=scenario.name, seed=scenario.seed, profile=scenario.profile, guidance=scenario.guidance_mode,
    )
    sim_t = result.get("sim_time_s") or 0.0
    result["realtime_factor"] = round(sim_t / result["wall_time_s"], 2) if result["wall_time_s"] > 0 else None
    return result


def _status_of(recorder) -> dict[str, Any] | None:
    msg = getattr(recorder, "final_status", None)
    if msg is None:
        return None
    from avrd_sim.node import status_dict

    return status_dict(msg)


def _run_single(sc, domain, bag_dir, on_status) -> dict[str, Any]:
    import rclpy

    from avrd_common.ros_node import make_executor

    from .recorder import Recorder

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    nodes: list = []
    recorder = None
    result: dict[str, Any] = {}
    executor = make_executor(ctx)
    try:
        recorder = Recorder(bag_dir, context=ctx)
        executor.add_node(recorder)
        for spec in node_specs(sc):
            node = _make_node(spec, sc, ctx)
            nodes.append(node)
            executor.add_node(node)
        sim = nodes[0]
        last_cycle = -2
        try:
            while not sim.done:
                executor.spin_once(timeout_sec=0.05)
                _check_interrupt()
                if on_status and sim.cycle != last_cycle:
                    last_cycle = sim.cycle
                    on_status({"cycle": sim.cycle, "sim_time_s": sim.truth.t, "fuel_used_kg": sim.truth.fuel_used})
            result = dict(sim.result)
            _drain(executor, recorder, 5.0, quiet=0.1)
        except KeyboardInterrupt:
            result = {"state": "aborted", "outcome": "aborted", "detail": "interrupted (Ctrl-C)"}
        except Exception as exc:  # a node's callback raised: the run stops with its reason, bag kept
            result = {"state": "aborted", "outcome": "aborted", "detail": f"{type(exc).__name__}: {exc}"}
        result["wall_per_cycle_s"] = _mean(getattr(sim, "wall_per_cycle", [])) if nodes else None
        cycles = max(getattr(sim, "cycle", 0) + 1, 1) if nodes else 1
        result["busy_per_cycle_ms_by_node"] = {
            n.get_name(): round(1e3 * (n.busy_s if hasattr(n, "busy_s") else n.gate.busy_s) / cycles, 3)
            for n in nodes if hasattr(n, "busy_s") or hasattr(n, "gate")
        }
    finally:
        _close_graph(ctx, executor, recorder, nodes, result)
    result.setdefault("cycles", None)
    return result


def _close_graph(ctx, executor, recorder, nodes: list, result: dict[str, Any]) -> None:
    """Teardown both modes share: the runner's verdict into the bag if the sim could not write one, close the
    bag, stop the executor, destroy this process's nodes, shut the context down; then the recording counts."""
    import rclpy

    if recorder is not None:
        if result.get("state") == "aborted" and not recorder.final_status_seen:
            _write_status(recorder, result)
        recorder.close()
    executor.shutdown()
    for node in nodes + ([recorder] if recorder else []):
        with contextlib.suppress(Exception):
            node.destroy_node()
    if ctx.ok():
        rclpy.shutdown(context=ctx)
    result["recorded_messages"] = sum(recorder.counts.values()) if recorder else 0
    result["loop_wall_s"] = _loop_wall(recorder)


def _loop_wall(recorder) -> float | None:
    """Wall time from cycle 0 to the final status: the run without start-up and shutdown."""
    first, last = recorder.status_wall if recorder else (None, None)
    return round(last - first, 3) if first is not None and last is not None else None


def _drain(executor, recorder, timeout: float, quiet: float = 0.25) -> None:
    """Spin until the recorder has the final RunStatus and then nothing new for ``quiet`` s (bounded in time)."""
    end = time.monotonic() + timeout
    last_total, last_change = -1, time.monotonic()
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
        total = sum(recorder.counts.values())
        now = time.monotonic()
        if total != last_total:
            last_total, last_change = total, now
        elif recorder.final_status_seen and now - last_change > quiet:
            return


def _write_status(recorder, result: dict[str, Any]) -> None:
    """Put the runner's own verdict in the bag when the sim could not (it died or hung)."""
    from rclpy.serialization import serialize_message

    from avrd_common.msg_convert import header
    from avrd_msgs.msg import RunStatus

    t = float(result.get("sim_time_s") or getattr(recorder, "_last_ns", 0) / 1e9)
    result.setdefault("sim_time_s", t)
    msg = RunStatus(header=header(t), state="aborted", outcome="aborted", sim_time=t, detail=result.get("detail", ""))
    msg.fuel_used = msg.misalignment_deg = msg.closing_speed = msg.lateral_miss = msg.range = float("nan")
    recorder.write(tp.RUN_STATUS, serialize_message(msg))


def _mean(xs):
    return round(sum(xs) / len(xs), 6) if xs else None


def _run_multi(sc, domain, bag_dir, on_status, kill_node) -> dict[str, Any]:
    import rclpy

    from avrd_common.ros_node import make_executor

    from .recorder import Recorder

    run_dir = pathlib.Path(tempfile.mkdtemp(prefix="avrd-run-"))
    scenario_file = run_dir / "scenario.json"
    scenario_file.write_text(json.dumps(sc))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    executor = make_executor(ctx)
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Any] = {}
    recorder = None
    result: dict[str, Any] = {}
    node_timeout = float(sc["run"]["node_timeout_s"])
    discovery_timeout = float(sc["run"]["discovery_timeout_s"])
    try:
        recorder = Recorder(bag_dir, context=ctx)
        executor.add_node(recorder)
        for spec in node_specs(sc):
            logs[spec.name] = open(run_dir / f"{spec.name}.log", "w")
            procs[spec.name] = subprocess.Popen(
                [sys.executable, "-m", spec.module, str(scenario_file), str(domain)],
                env=ros_env(domain), stdout=logs[spec.name], stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        started = time.monotonic()
        last_progress = started
        last_seen = 0
        killed = False
        try:
            while True:
                executor.spin_once(timeout_sec=0.05)
                _check_interrupt()
                now = time.monotonic()
                if recorder.final_status_seen:
                    result = _status_of(recorder) or {}
                    _drain(executor, recorder, 10.0)
                    break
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
                    result = {"state": "aborted", "outcome": "aborted",
                              "detail": f"{name} exited with code {rc}: {_tail(run_dir / f'{name}.log')}"}
                    break
                limit = discovery_timeout + 5.0 if last_seen == 0 else node_timeout + 5.0
                if now - last_progress > limit:
                    result = {"state": "aborted", "outcome": "aborted",
                              "detail": f"{tp.SIM} stopped reporting for {now - last_progress:.1f} s"}
                    break
        except KeyboardInterrupt:
            result = {"state": "aborted", "outcome": "aborted", "detail": "interrupted (Ctrl-C)"}
    finally:
        _stop_all(procs)
        for fh in logs.values():
            fh.close()
        _close_graph(ctx, executor, recorder, [], result)
    result["node_logs"] = str(run_dir)
    return result


def _tail(path: pathlib.Path, n: int = 300) -> str:
    try:
        return path.read_text(errors="replace")[-n:].strip().replace("\n", " | ")
    except OSError:
        return ""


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
