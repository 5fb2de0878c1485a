"""Watch it live (issue 14 §3): ``./avrd run --live [--pace X]`` serves the run to Foxglove over its WebSocket
protocol on 127.0.0.1, paced, without changing the run.

A WebSocket client (the ``websockets`` package, speaking the Foxglove protocol as the app does: subscribe to the
advertised channels, read the binary message frames) receives the run's topics with their ``ros2msg`` schemas and
``cdr`` payloads, the final RunStatus decodes, and the latched scene reaches a client that connects late; a paced
run has the outcome and the trajectory of the unpaced one, bit for bit, in one process and in many, and is never
faster than its pace; a busy port and a bad pace are bad input (exit 2, one line, nothing written).
"""
from __future__ import annotations

import json
import os
import queue
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros


def _cli(tmp_path, *args) -> subprocess.Popen:
    env = dict(os.environ, AVRD_ROOT=str(tmp_path))
    return subprocess.Popen([sys.executable, "-m", "avrd_bringup.cli", "run", *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _first_line(proc: subprocess.Popen, prefix: str, timeout: float = 60.0) -> str:
    q: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: q.put(proc.stdout.readline()), daemon=True).start()
    line = q.get(timeout=timeout)
    assert line.startswith(prefix), line
    return line.strip()


def _watch(port: int, timeout: float = 120.0) -> tuple[dict[str, dict], dict[str, list[bytes]], int]:
    """Connect as Foxglove does, subscribe to every channel advertised, collect until the server closes."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    channels: dict[int, dict] = {}
    by_sub: dict[int, str] = {}
    received: dict[str, list[bytes]] = {}
    times = 0
    end = time.monotonic() + timeout
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                 max_size=None) as ws:
        while time.monotonic() < end:
            try:
                frame = ws.recv(timeout=1.0)
            except TimeoutError:
                continue
            except ConnectionClosed:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "advertise":
                    subs = []
                    for ch in msg["channels"]:
                        channels[ch["id"]] = ch
                        sub_id = len(by_sub) + 1
                        by_sub[sub_id] = ch["topic"]
                        subs.append({"id": sub_id, "channelId": ch["id"]})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == 0x01:  # message data: subscription id, log time (ns), payload
                sub_id, _log_ns = struct.unpack_from("<IQ", frame, 1)
                received.setdefault(by_sub[sub_id], []).append(bytes(frame[13:]))
            elif frame[0] == 0x02:  # server time
                times += 1
    return {ch["topic"]: ch for ch in channels.values()}, received, times


@pytest.mark.slow
def test_a_websocket_client_receives_the_runs_topics(tmp_path):
    from rclpy.serialization import deserialize_message

    from avrd_msgs.msg import RunStatus

    proc = _cli(tmp_path, "--scenario", "short_oracle", "--set", "run.time_limit_s=40", "--live", "--port", "0",
                "--pace", "15", "--json", "--bag", str(tmp_path / "bag"))
    try:
        line = _first_line(proc, "live: ws://127.0.0.1:")
        port = int(line.split("ws://127.0.0.1:")[1].split()[0])
        time.sleep(1.0)  # a viewer connecting after the start still gets the scene (latched topics re-sent)
        channels, received, times = _watch(port)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-2000:]
    result = json.loads(stdout.strip().splitlines()[-1])
    assert result["state"] == "finished", result
    for topic in (tp.CYCLE_TRUTH, tp.MEASUREMENT, tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE, tp.THRUSTER_COMMAND,
                  tp.RUN_STATUS, tp.CLOCK, tp.MARKERS, tp.TF_CHASE, "/tf", "/tf_static", tp.CAMERA_IMAGE):
        assert received.get(topic), f"{topic}: nothing received (got {sorted(received)})"
        assert channels[topic]["encoding"] == "cdr" and channels[topic]["schemaEncoding"] == "ros2msg"
    assert channels[tp.RUN_STATUS]["schemaName"] == "avrd_msgs/msg/RunStatus"
    assert "MSG: std_msgs/Header" in channels[tp.RUN_STATUS]["schema"]
    final = deserialize_message(received[tp.RUN_STATUS][-1], RunStatus)
    assert final.state == "finished" and final.outcome == result["outcome"] and final.sim_time == result["sim_time_s"]
    assert times > 0, "the server broadcasts the sim time"
    # the live view is the bag: the cycles received are the bag's last ones, byte for byte
    from avrd_bringup.bagread import read_bag

    bag = read_bag(tmp_path / "bag")
    assert len(received[tp.RUN_STATUS]) <= len(bag[tp.RUN_STATUS])
    assert deserialize_message(received[tp.RUN_STATUS][-2], RunStatus).cycle == bag[tp.RUN_STATUS][-2][1].cycle


def _truth(bag_dir) -> np.ndarray:
    from avrd_bringup.bagread import read_bag

    bag = read_bag(bag_dir)
    return np.array([[m.position.x, m.position.y, m.position.z, m.velocity.x, m.mass] for _, m in bag[tp.CHASE_TRUTH]])


@pytest.mark.slow
def test_pacing_never_changes_the_result(tmp_path):
    """Unpaced, paced in one process and paced in one process per node: the same run; and paced is never faster
    than its pace (a lower bound on the loop's wall time, so a loaded machine cannot fail it)."""
    from avrd_bringup import runner, scenario

    sc = scenario.load("short_oracle", ["run.time_limit_s=60"])
    free = runner.run(sc, bag_dir=tmp_path / "free")
    paced = runner.run(sc, bag_dir=tmp_path / "paced", pace=25.0)
    paced_multi = runner.run(sc, mode="multi", bag_dir=tmp_path / "paced_multi", pace=40.0)
    assert free.state == paced.state == paced_multi.state == "finished"
    assert free.outcome == paced.outcome == paced_multi.outcome
    assert free.sim_time_s == paced.sim_time_s == paced_multi.sim_time_s
    assert free.fuel_used_kg == paced.fuel_used_kg == paced_multi.fuel_used_kg
    a = _truth(tmp_path / "free")
    assert np.array_equal(a, _truth(tmp_path / "paced")) and np.array_equal(a, _truth(tmp_path / "paced_multi"))
    span = (paced.cycles - 1) * 37.0 / 30.0  # sim time from cycle 0's status to the last cycle's
    assert paced.loop_wall_s >= 0.95 * span / 25.0, (paced.loop_wall_s, span)
    assert paced_multi.loop_wall_s >= 0.95 * span / 40.0, (paced_multi.loop_wall_s, span)
    print(f"pace 25: {span / paced.loop_wall_s:.1f}x real time over the loop; pace 40 (multi): "
          f"{span / paced_multi.loop_wall_s:.1f}x; unpaced {span / free.loop_wall_s:.1f}x")


def test_a_busy_port_is_bad_input(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "avrd_bringup.cli", "run", "--live", "--port", str(port)],
                           capture_output=True, text=True, env=dict(os.environ, AVRD_ROOT=str(tmp_path)), timeout=60)
    assert r.returncode == 2, r.stderr
    assert "--port" in r.stderr and "in use" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "bags").exists()


@pytest.mark.parametrize("args, field", [
    (["--live", "--pace", "0"], "--pace"),
    (["--pace", "nan"], "--pace"),
    (["--port", "8765"], "--port"),
])
def test_bad_live_options_exit_2_and_write_nothing(tmp_path, args, field):
    r = subprocess.run([sys.executable, "-m", "avrd_bringup.cli", "run", *args], capture_output=True, text=True,
                       env=dict(os.environ, AVRD_ROOT=str(tmp_path)), timeout=60)
    assert r.returncode == 2, r.stderr
    assert field in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "bags").exists()
