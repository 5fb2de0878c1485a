"""A killed or stopped run leaves nothing behind (issue 12 §2): node processes die with their runner and hold
its domain until then, SIGHUP and SIGTERM stop a run cleanly and are named, and a run keeps a scratch directory
only when a node failed (named in the detail)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time

import psutil
import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros

NODE_MODULES = ("avrd_sim.node", "avrd_vision.node", "avrd_estimation.position_node",
                "avrd_estimation.attitude_node", "avrd_guidance.node")


def _start_run(tmp_path, *args: str) -> subprocess.Popen:
    env = dict(os.environ, AVRD_ROOT=str(tmp_path))
    return subprocess.Popen([sys.executable, "-m", "avrd_bringup.cli", "run", "--json", "--bag", str(tmp_path / "bag"),
                             "--set", "run.time_limit_s=5000", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_running(tmp_path, proc: subprocess.Popen, nodes: int = 0, timeout: float = 60) -> list[psutil.Process]:
    """Wait until ``nodes`` node processes of the runner are up and the bag has cycles on disk (the recorder
    flushes once a second)."""
    deadline = time.monotonic() + timeout
    kids: list[psutil.Process] = []
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        kids = [k for k in psutil.Process(proc.pid).children() if any(m in " ".join(k.cmdline()) for m in NODE_MODULES)]
        mcap = list((tmp_path / "bag").glob("*.mcap"))
        if mcap and mcap[0].stat().st_size > 20_000 and len(kids) >= nodes:
            return kids
        time.sleep(0.1)
    raise AssertionError("the run did not start")


def _lock_files_held(pid: int) -> list[str]:
    from avrd_bringup import isolation

    out = []
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith(str(isolation.LOCK_DIR)) and target.endswith(".lock"):
            out.append(target)
    return out


def test_nodes_die_with_a_sigkilled_multi_runner_and_hold_its_domain_until_then(tmp_path):
    """Before: the five nodes (each in its own session) kept running and publishing after ``kill -9`` of the
    runner, while the runner's lock was gone — the next run on that domain recorded two commands per cycle."""
    from avrd_bringup import isolation

    proc = _start_run(tmp_path, "--mode", "multi")
    nodes: list[psutil.Process] = []
    try:
        nodes = _wait_running(tmp_path, proc, nodes=5)
        assert len(nodes) == 5
        runner_locks = _lock_files_held(proc.pid)
        assert len(runner_locks) == 1
        domain = int(os.path.basename(runner_locks[0]).split(".")[0])
        for node in nodes:  # every node holds the same lease, so the domain stays taken while any of them lives
            assert _lock_files_held(node.pid) == runner_locks, node.cmdline()
        proc.kill()
        proc.wait()
        _, alive = psutil.wait_procs(nodes, timeout=5.0)
        assert not alive, f"node processes outlived their runner: {[p.cmdline()[2] for p in alive]}"
        assert domain not in isolation.held_domains(), "the domain is free once the last process of the run is gone"
    finally:
        for p in [*nodes, psutil.Process(proc.pid) if proc.poll() is None else None]:
            if p is not None:
                try:
                    p.kill()
                except psutil.Error:
                    pass
    from avrd_bringup.bagread import stream_read

    assert stream_read(tmp_path / "bag")["messages"] > 0, "the cut bag is readable by the streaming reader"


@pytest.mark.parametrize("sig, mode, named", [
    (signal.SIGHUP, "multi", "interrupted (SIGHUP, terminal closed)"),
    (signal.SIGTERM, "single", "interrupted (SIGTERM)"),
    (signal.SIGINT, "single", "interrupted (SIGINT, Ctrl-C)"),
])
def test_sighup_and_sigterm_stop_a_run_cleanly_and_are_named(tmp_path, sig, mode, named):
    """Before: SIGHUP killed the runner (no result, no metadata.yaml) and SIGTERM was reported as "Ctrl-C"."""
    from avrd_bringup.bagread import read_bag

    proc = _start_run(tmp_path, "--mode", mode)
    nodes = _wait_running(tmp_path, proc, nodes=5 if mode == "multi" else 0)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err[-2000:]
    result = json.loads(out.strip().splitlines()[-1])
    assert result["outcome"] == "aborted" and result["detail"] == named, result["detail"]
    assert result["node_logs"] is None, "an interruption is not a failure: no log directory kept"
    assert (tmp_path / "bag" / "metadata.yaml").exists()
    final = read_bag(tmp_path / "bag", {tp.RUN_STATUS})[tp.RUN_STATUS][-1][1]
    assert final.state == "aborted" and final.detail == named
    _, alive = psutil.wait_procs(nodes, timeout=5.0)
    assert not alive


def test_a_multi_run_leaves_no_scratch_and_a_failed_one_keeps_its_logs_and_says_where(tmp_path):
    """Before: every multi run left ``$TMPDIR/avrd-run-*`` (the scenario and five logs), success or not."""
    from avrd_bringup import runner, scenario

    tmp = tempfile.gettempdir()
    assert os.listdir(tmp) == []
    sc = scenario.load("short_oracle")
    ok = runner.run(sc, mode="multi", bag_dir=tmp_path / "ok")
    assert ok.outcome == "docked" and ok.node_logs is None
    assert os.listdir(tmp) == [], "a successful multi run leaves nothing in $TMPDIR"

    sc = scenario.load("short_oracle", ["run.time_limit_s=2000"])
    bad = runner.run(sc, mode="multi", bag_dir=tmp_path / "bad", kill_node=("vision_node", 3, signal.SIGKILL))
    assert bad.outcome == "aborted" and "vision_node exited" in bad.detail
    kept = [os.path.join(tmp, d) for d in os.listdir(tmp)]
    assert kept == [bad.node_logs] and os.path.basename(bad.node_logs).startswith("avrd-run-")
    assert f"(node logs in {bad.node_logs})" in bad.detail
    assert sorted(os.listdir(bad.node_logs)) == sorted(["scenario.json", *(f"{n}.log" for n in (
        tp.SIM, tp.VISION, tp.POSITION, tp.ATTITUDE, tp.GUIDANCE))])
    assert json.loads(open(os.path.join(bad.node_logs, "scenario.json")).read())["seed"] == sc.seed


def test_closing_the_terminal_stops_a_multi_run_cleanly(tmp_path):
    """The real thing behind SIGHUP: ``./avrd run`` on a terminal (a pty, progress bar drawn on it) whose
    terminal goes away. The kernel hangs up the session; the run stops, closes its bag with its metadata, and
    its nodes go; writing the summary to the dead terminal does not turn into a traceback."""
    import pty
    import select

    from avrd_bringup.bagread import read_bag

    env = dict(os.environ, AVRD_ROOT=str(tmp_path))
    argv = [sys.executable, "-m", "avrd_bringup.cli", "run", "--mode", "multi", "--bag", str(tmp_path / "bag"),
            "--set", "run.time_limit_s=5000"]
    pid, master = pty.fork()
    if pid == 0:  # the child: session leader on the pty, as a shell would start it
        try:
            os.execvpe(argv[0], argv, env)
        finally:
            os._exit(127)  # never back into pytest
    mcap = tmp_path / "bag" / "bag.mcap"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if select.select([master], [], [], 0.1)[0]:
                try:
                    os.read(master, 65536)  # drain the progress bar
                except OSError:
                    break
            if mcap.exists() and mcap.stat().st_size > 20_000:
                break
        nodes = [k for k in psutil.Process(pid).children() if any(m in " ".join(k.cmdline()) for m in NODE_MODULES)]
        assert len(nodes) == 5
    finally:
        os.close(master)  # the terminal is closed
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 1, status
    assert (tmp_path / "bag" / "metadata.yaml").exists()
    final = read_bag(tmp_path / "bag", {tp.RUN_STATUS})[tp.RUN_STATUS][-1][1]
    assert final.state == "aborted" and final.detail == "interrupted (SIGHUP, terminal closed)"
    _, alive = psutil.wait_procs(nodes, timeout=5.0)
    assert not alive
