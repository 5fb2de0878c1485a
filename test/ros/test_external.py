"""Bring your own node (issue 14 §1): ``./avrd run --external NODE`` leaves a slot to a process the user starts.

End to end through the command line and the printed ``join:`` line: the standalone example guidance
(examples/minimal_guidance.py) completes a run in the guidance slot; a slot nobody fills, and a node that stops
answering, end the run ``aborted`` naming the external node, without hanging; the sim slot filled by our own sim
node, started from outside, gives the very run the runner gives (lockstep: bit-identical truth).
"""
from __future__ import annotations

import ast
import json
import os
import pathlib
import queue
import shlex
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "minimal_guidance.py"
JOIN_VARS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION", "FASTRTPS_DEFAULT_PROFILES_FILE",
             "FASTDDS_DEFAULT_PROFILES_FILE")
SCENARIO = ["--scenario", "short_oracle", "--guidance", "paper"]  # still target 25 m out; estimates drive guidance


def _cli(tmp_path, *args) -> subprocess.Popen:
    env = dict(os.environ, AVRD_ROOT=str(tmp_path))
    return subprocess.Popen([sys.executable, "-m", "avrd_bringup.cli", "run", *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


class _Lines:
    """A process's stdout, line by line, with a timeout (a reader thread)."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.q: queue.Queue[str | None] = queue.Queue()
        self.lines: list[str] = []

        def pump():
            for line in proc.stdout:
                self.q.put(line.rstrip("\n"))
            self.q.put(None)

        threading.Thread(target=pump, daemon=True).start()

    def wait_for(self, prefix: str, timeout: float = 60.0) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.q.get(timeout=max(0.01, end - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                break
            self.lines.append(line)
            if line.startswith(prefix):
                return line
        raise AssertionError(f"no line starting {prefix!r} within {timeout} s: {self.lines[-5:]}")

    def rest(self, timeout: float = 120.0) -> list[str]:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            line = self.q.get(timeout=max(0.01, end - time.monotonic()))
            if line is None:
                return self.lines
            self.lines.append(line)
        raise AssertionError("the process did not finish")


def _join_env(join_line: str) -> dict[str, str]:
    """The test's environment without any ROS/DDS variable of its own, plus exactly what the join line says."""
    assert join_line.startswith("join: ROS_DOMAIN_ID="), join_line
    pairs = dict(item.split("=", 1) for item in shlex.split(join_line[len("join: "):]))
    assert set(pairs) == set(JOIN_VARS), pairs
    assert pathlib.Path(pairs["FASTRTPS_DEFAULT_PROFILES_FILE"]).is_file()
    env = {k: v for k, v in os.environ.items() if k not in JOIN_VARS}
    return dict(env, **pairs)


def _start_example(join_line: str, *args: str) -> subprocess.Popen:
    """``env <join line> python examples/minimal_guidance.py``, literally through env(1)."""
    rest = shlex.split(join_line[len("join: "):])
    env = {k: v for k, v in os.environ.items() if k not in JOIN_VARS}
    return subprocess.Popen(["env", *rest, sys.executable, str(EXAMPLE), "--idle-timeout", "30", *args], env=env,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGCONT)
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)


def test_the_example_keeps_to_rclpy_and_the_messages():
    """One file, no project module: what it imports is the standard library, rclpy and avrd_msgs."""
    tree = ast.parse(EXAMPLE.read_text())
    roots = {(n.module or "").split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    roots |= {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert roots - set(sys.stdlib_module_names) == {"rclpy", "avrd_msgs"}, roots


def test_the_examples_quaternion_convention_is_the_projects():
    import importlib.util

    from avrd_common import quaternion as qt

    spec = importlib.util.spec_from_file_location("minimal_guidance", EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        assert np.allclose(example.dcm(tuple(q)), qt.dcm(q), atol=1e-12)


@pytest.mark.slow
def test_the_example_guidance_completes_a_run_through_the_join_line(tmp_path):
    from avrd_bringup.bagread import read_bag

    runner = _cli(tmp_path, *SCENARIO, "--external", "guidance", "--json", "--bag", str(tmp_path / "bag"))
    out = _Lines(runner)
    example = None
    try:
        join = out.wait_for("join: ")
        _join_env(join)  # exactly the run's variables
        example = _start_example(join)
        ex_out, _ = example.communicate(timeout=120)
        lines = out.rest()
        assert runner.wait(timeout=30) == 0, runner.stderr.read()[-2000:]
    finally:
        if example is not None:
            _stop(example)
        if runner.poll() is None:
            runner.kill()
    result = json.loads(lines[-1])
    assert result["state"] == "finished" and result["outcome"] != "aborted", result
    assert example.returncode == 0 and "run finished" in ex_out, ex_out[-2000:]
    bag = read_bag(tmp_path / "bag")
    commands = bag[tp.THRUSTER_COMMAND]
    assert {m.mode for _, m in commands} == {"minimal"}, "every command came from the example"
    assert [m.cycle for _, m in commands] == list(range(len(commands))), "one command per cycle, in order"
    assert len(commands) >= result["cycles"]
    print(f"example guidance: {result['outcome']} after {result['sim_time_s']:.1f} s, fuel "
          f"{result['fuel_used_kg']:.2f} kg, lateral miss {result['lateral_miss_m']}")


@pytest.mark.slow
def test_a_slot_nobody_fills_aborts_the_run_naming_it(tmp_path):
    from avrd_bringup.bagread import read_bag

    started = time.monotonic()
    runner = _cli(tmp_path, *SCENARIO, "--external", "guidance", "--set", "run.discovery_timeout_s=2", "--json",
                  "--bag", str(tmp_path / "bag"))
    stdout, stderr = runner.communicate(timeout=60)
    assert runner.returncode == 1, stderr[-2000:]
    lines = stdout.strip().splitlines()
    assert lines[0].startswith("join: ROS_DOMAIN_ID=")
    result = json.loads(lines[-1])
    assert result["outcome"] == "aborted"
    assert result["detail"].startswith("guidance_node (external) did not join: discovery"), result["detail"]
    assert time.monotonic() - started < 30
    assert read_bag(tmp_path / "bag")[tp.RUN_STATUS][-1][1].state == "aborted"


@pytest.mark.slow
def test_an_external_node_that_stops_answering_aborts_the_run_naming_it(tmp_path):
    """The example answers a few cycles, then is stopped (SIGSTOP): the sim's node timeout names it."""
    from avrd_bringup import runner, scenario

    sc = scenario.load("short_oracle", ["run.node_timeout_s=2", "run.time_limit_s=2000"], guidance_mode="paper")
    procs: list[subprocess.Popen] = []

    def on_status(status):
        if status["cycle"] == 5 and procs and procs[0].poll() is None:
            os.killpg(procs[0].pid, signal.SIGSTOP)

    try:
        result = runner.run(sc, bag_dir=tmp_path / "bag", external=["guidance"], on_status=on_status,
                            on_join=lambda line: procs.append(_start_example(line)))
    finally:
        for p in procs:
            _stop(p)
    assert result.outcome == "aborted"
    assert "guidance_node (external) did not answer cycle" in result.detail, result.detail
    assert result.wall_time_s < 60


@pytest.mark.slow
def test_the_sim_slot_filled_from_outside_gives_the_same_run(tmp_path):
    """Our own sim node, started by hand in the join environment: the runner follows the run through the recorder,
    and the lockstep makes it the run the runner gives with its own sim, bit for bit."""
    from avrd_bringup import runner, scenario
    from avrd_bringup.assembly import node_parameter
    from avrd_bringup.bagread import read_bag

    sc = scenario.load("short_oracle", ["run.time_limit_s=60"])
    payload = json.dumps(node_parameter(sc))
    procs: list[subprocess.Popen] = []

    def start_sim(line: str) -> None:
        env = _join_env(line)
        env.pop("AVRD_PARENT_PID", None)
        p = subprocess.Popen([sys.executable, "-m", "avrd_sim.node", "-", env["ROS_DOMAIN_ID"]], env=env, text=True,
                             stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
        p.stdin.write(payload)
        p.stdin.close()
        procs.append(p)

    try:
        outside = runner.run(sc, bag_dir=tmp_path / "outside", external=["sim"], on_join=start_sim)
    finally:
        for p in procs:
            _stop(p)
    inside = runner.run(sc, bag_dir=tmp_path / "inside")
    assert outside.state == inside.state == "finished", (outside.detail, inside.detail)
    assert outside.outcome == inside.outcome and outside.sim_time_s == inside.sim_time_s

    def track(bag):
        return np.array([[m.position.x, m.position.y, m.position.z, m.mass] for _, m in bag[tp.CHASE_TRUTH]])

    assert np.array_equal(track(read_bag(tmp_path / "outside")), track(read_bag(tmp_path / "inside")))


@pytest.mark.parametrize("args, field", [
    (["--external", "attitude_filter", "--profile", "phase2"], "--external"),
    (["--external", "sim", "--pace", "2"], "--pace"),
])
def test_bad_external_requests_exit_2_and_write_nothing(tmp_path, args, field):
    r = subprocess.run([sys.executable, "-m", "avrd_bringup.cli", "run", *args], capture_output=True, text=True,
                       env=dict(os.environ, AVRD_ROOT=str(tmp_path)), timeout=60)
    assert r.returncode == 2, r.stderr
    assert field in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "bags").exists()
