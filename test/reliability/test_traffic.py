"""Traffic and files (issue 12 §4): DDS sockets on loopback only, and a path marker whose bag size is linear in
the run's length."""
from __future__ import annotations

import ipaddress
import os
import subprocess
import sys
import time

import psutil
import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros


def _sockets(pid: int) -> list[tuple[str, str, int]]:
    out = []
    for c in psutil.Process(pid).net_connections(kind="inet"):
        out.append(("udp" if c.type == 2 else "tcp", c.laddr.ip, c.laddr.port))
    return out


def _shm_segments(pid: int) -> list[str]:
    with open(f"/proc/{pid}/maps") as fh:
        return sorted({line.split()[-1] for line in fh if "/dev/shm/fastrtps" in line})


def _not_loopback(socks) -> list:
    return [s for s in socks if not ipaddress.ip_address(s[1]).is_loopback]


@pytest.mark.parametrize("mode", ["multi", "single"])
def test_every_process_of_a_run_binds_its_sockets_to_loopback_only(tmp_path, mode):
    """Before: each node had UDP sockets on 0.0.0.0 and on the external interface, although discovery was
    localhost-only. Listed from outside while the run is in its lockstep loop: runner and nodes."""
    # the test session selects the profile for its own participants: the run under test must select it itself
    drop = {"FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE", "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    env = {k: v for k, v in os.environ.items() if k not in drop} | {"AVRD_ROOT": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, "-m", "avrd_bringup.cli", "run", "--json", "--mode", mode, "--bag",
                             str(tmp_path / "bag"), "--set", "run.time_limit_s=5000"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        expected = 6 if mode == "multi" else 1
        deadline = time.monotonic() + 60
        procs: list[psutil.Process] = []
        while time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            runner = psutil.Process(proc.pid)
            kids = runner.children()
            writers = [k for k in kids if "avrd_bringup.bag_writer" in " ".join(k.cmdline())]  # no DDS: a pipe
            procs = [runner, *(k for k in kids if k not in writers)]
            mcap = list((tmp_path / "bag").glob("*.mcap"))
            if len(procs) >= expected and mcap and mcap[0].stat().st_size > 20_000:  # cycles are being recorded
                break
            time.sleep(0.2)
        else:
            raise AssertionError("the run did not get going")
        report = {p.pid: _sockets(p.pid) for p in procs}
        writer_sockets = [_sockets(w.pid) for w in writers]
        shm = {p.pid: _shm_segments(p.pid) for p in procs}
    finally:
        proc.terminate()
        proc.communicate(timeout=60)
    assert all(report.values()), f"every DDS participant has sockets: {report}"
    assert not any(writer_sockets), f"the bag's writer process has no sockets at all: {writer_sockets}"
    bad = {pid: _not_loopback(s) for pid, s in report.items() if _not_loopback(s)}
    assert not bad, f"sockets bound to 0.0.0.0 or an external address: {bad}"
    assert not any(shm.values()), f"no shared-memory transport (a killed node would leave it in /dev/shm): {shm}"


def test_the_path_marker_is_sent_in_segments_and_whole_once_at_the_end(tmp_path):
    """Before: the whole path every 5 cycles (points sent ~ n²/10: 14.4 of 29.7 MB of a 3000 s bag). Now each
    message is the newest segment under a fresh id, and the last one the whole path (Foxglove draws them all)."""
    from avrd_bringup import runner, scenario
    from avrd_bringup.bagread import read_bag

    result = runner.run(scenario.load("short_oracle"), mode="single", bag_dir=tmp_path / "bag")
    bag = read_bag(tmp_path / "bag", {tp.PATH_MARKER, tp.CHASE_TRUTH})
    truth = [(m.position.x, m.position.y, m.position.z) for _, m in bag[tp.CHASE_TRUTH]]
    paths = [m for _, m in bag[tp.PATH_MARKER]]
    n = len(truth)
    assert n > 50 and result.outcome == "docked", (n, result.outcome)
    sent = sum(len(m.points) for m in paths)
    assert sent <= 3 * n, f"{sent} path points sent for {n} cycles: not linear"
    *segments, whole = paths
    assert whole.id == 0 and [(p.x, p.y, p.z) for p in whole.points] == truth, "the last message: the whole path"
    assert len({m.id for m in segments}) == len(segments) and 0 not in {m.id for m in segments}
    joined = [(p.x, p.y, p.z) for p in segments[0].points]
    for a, b in zip(segments, segments[1:], strict=False):
        assert (b.points[0].x, b.points[0].y, b.points[0].z) == (a.points[-1].x, a.points[-1].y, a.points[-1].z)
        joined += [(p.x, p.y, p.z) for p in b.points[1:]]
    assert joined == truth[: len(joined)] and len(joined) > n - 6, "the segments together are the path so far"
    assert all(m.ns == "path" and m.header.frame_id == "primary" for m in paths)
