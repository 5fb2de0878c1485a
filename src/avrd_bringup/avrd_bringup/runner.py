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
from typing import Any

from avrd_common import topics as tp
from avrd_common.outcomes import Outcome
from avrd_common.wiring import Wiring

from .assembly import node_parameter
from .isolation import domain_lease, ros_env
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


def default_bag_dir(scenario: Scenario) -> pathlib.Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return ROOT / "bags" / f"{scenario.name}-seed{scenario.seed}-{stamp}"


def _make_node(name: str, sc: dict[str, Any], context):
    module, cls = NODE_MODULES[name]
    return getattr(importlib.import_module(module), cls)(sc, context=context)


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


def _aborted(detail: str, **known: Any) -> RunResult:
    return RunResult(state="aborted", outcome=Outcome.ABORTED, detail=detail, **known)


def run(
    scenario: Scenario,
    mode: str = "single",
    bag_dir: pathlib.Path | None = None,
    on_status: Callable[[dict[str, Any]], None] | None = None,
    kill_node: tuple[str, float, int] | None = None,
) -> RunResult:
    """Run the graph to an outcome; returns the summary (``RunResult.to_json()`` is the ``--json`` object).

    ``kill_node=(name, after_cycles, signal)`` (multi mode, for fault tests): send that node's process ``signal``
    (SIGKILL: it dies; SIGSTOP: it stops answering) once ``after_cycles`` cycles have run.
    """
    if mode not in ("single", "multi"):
        raise ValueError(f"mode must be 'single' or 'multi', got {mode!r}")
    sc = node_parameter(scenario)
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
    result.bag, result.engine, result.domain = str(bag_dir), mode, domain
    result.wall_time_s = round(time.monotonic() - started, 3)
    result.scenario, result.seed, result.profile = scenario.name, scenario.seed, scenario.profile
    result.guidance = scenario.guidance_mode
    sim_t = result.sim_time_s or 0.0
    result.realtime_factor = round(sim_t / result.wall_time_s, 2) if result.wall_time_s > 0 else None
    return result


def _final_result(recorder) -> RunResult | None:
    """The sim's own verdict, from the final RunStatus the recorder saw."""
    from avrd_ros.msg_convert import run_status_fields

    msg = getattr(recorder, "final_status", None)
    return None if msg is None else RunResult(**run_status_fields(msg))


def _run_single(sc, domain, bag_dir, on_status) -> RunResult:
    import rclpy

    from avrd_ros.node_base import make_executor

    from .recorder import Recorder

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    nodes: list = []
    recorder = None
    result = _aborted("the graph did not start")
    executor = make_executor(ctx)
    try:
        recorder = Recorder(bag_dir, context=ctx)
        executor.add_node(recorder)
        for name in Wiring.of(sc).nodes():
            node = _make_node(name, sc, ctx)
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
            from avrd_ros.msg_convert import run_status_fields

            result = RunResult(**run_status_fields(sim.final_status))
            _drain(executor, recorder, 5.0, quiet=0.1)
        except KeyboardInterrupt:
            result = _aborted("interrupted (Ctrl-C)")
        except Exception as exc:  # a node's callback raised: the run stops with its reason, bag kept
            result = _aborted(f"{type(exc).__name__}: {exc}")
        result.wall_per_cycle_s = _mean(getattr(sim, "wall_per_cycle", [])) if nodes else None
        cycles = max(getattr(sim, "cycle", 0) + 1, 1) if nodes else 1
        result.busy_per_cycle_ms_by_stage = {
            n.get_name(): round(1e3 * (n.busy_s if hasattr(n, "busy_s") else n.gate.busy_s) / cycles, 3)
            for n in nodes if hasattr(n, "busy_s") or hasattr(n, "gate")
        }
    finally:
        _close_graph(ctx, executor, recorder, nodes, result)
    return result


def _close_graph(ctx, executor, recorder, nodes: list, result: RunResult) -> None:
    """Teardown both modes share: the runner's verdict into the bag if the sim could not write one, close the
    bag, stop the executor, destroy this process's nodes, shut the context down; then the recording counts."""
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


def _write_status(recorder, result: RunResult) -> None:
    """Put the runner's own verdict in the bag when the sim could not (it died or hung)."""
    from rclpy.serialization import serialize_message

    from avrd_msgs.msg import RunStatus
    from avrd_ros.msg_convert import header

    t = float(result.sim_time_s or getattr(recorder, "_last_ns", 0) / 1e9)
    if result.sim_time_s is None:
        result.sim_time_s = t
    msg = RunStatus(header=header(t), state="aborted", outcome=Outcome.ABORTED.value, sim_time=t,
                    detail=result.detail)
    msg.fuel_used = msg.misalignment_deg = msg.closing_speed = msg.lateral_miss = msg.range = float("nan")
    recorder.write(tp.RUN_STATUS, serialize_message(msg))


def _mean(xs):
    return round(sum(xs) / len(xs), 6) if xs else None


def _run_multi(sc, domain, bag_dir, on_status, kill_node) -> RunResult:
    import rclpy

    from avrd_common.run_config import RunConfig
    from avrd_common.schema import build
    from avrd_ros.node_base import make_executor

    from .recorder import Recorder

    run_cfg = build(RunConfig, sc["run"], "run")
    run_dir = pathlib.Path(tempfile.mkdtemp(prefix="avrd-run-"))
    scenario_file = run_dir / "scenario.json"
    scenario_file.write_text(json.dumps(sc))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    executor = make_executor(ctx)
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Any] = {}
    recorder = None
    result = _aborted("the graph did not start")
    try:
        recorder = Recorder(bag_dir, context=ctx)
        executor.add_node(recorder)
        for name in Wiring.of(sc).nodes():
            logs[name] = open(run_dir / f"{name}.log", "w")
            procs[name] = subprocess.Popen(
                [sys.executable, "-m", NODE_MODULES[name][0], str(scenario_file), str(domain)],
                env=ros_env(domain), stdout=logs[name], stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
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
                    result = _final_result(recorder) or _aborted("no final status")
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
                    result = _aborted(f"{name} exited with code {rc}: {_tail(run_dir / f'{name}.log')}")
                    break
                limit = run_cfg.discovery_timeout_s + 5.0 if last_seen == 0 else run_cfg.node_timeout_s + 5.0
                if now - last_progress > limit:
                    result = _aborted(f"{tp.SIM} stopped reporting for {now - last_progress:.1f} s")
                    break
        except KeyboardInterrupt:
            result = _aborted("interrupted (Ctrl-C)")
    finally:
        _stop_all(procs)
        for fh in logs.values():
            fh.close()
        _close_graph(ctx, executor, recorder, [], result)
    result.node_logs = str(run_dir)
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
