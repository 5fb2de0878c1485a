"""The bag's writer process (avrd_bringup.bag_writer): the same bag as an inline writer, errors that reach the
runner, and a bag that is closed even when the runner is killed outright."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros


def _messages(bag_dir) -> list[tuple[str, int, bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(bag_dir) as reader:
        return [(conn.topic, ts, bytes(raw)) for conn, ts, raw in reader.messages()]


def _sample(n_cycles: int = 3) -> list[tuple[str, bytes]]:
    """A few cycles of real messages: the ones a short run records."""
    from avrd_ros import msg_convert as mc
    from avrd_ros.intra_process import serialised

    out = []
    for cycle in range(n_cycles):
        t = 10.0 + 1.2333 * cycle
        out.append((tp.TF_CHASE, mc.wire(mc.transform_to_msg, t, "primary", "chase", (1.0, 2.0, 3.0), (0, 0, 0, 1))))
        out.append((tp.TF_CAMERA, mc.wire(mc.transform_to_msg, t, "chase", "camera", (0.1, 0, 0), (0, 0, 0, 1))))
        out.append((tp.CLOCK, mc.wire(mc.clock_to_msg, t)))
        out.append((tp.RUN_STATUS, serialised(_status(t, cycle))))
    return out


def _status(t: float, cycle: int):
    from avrd_msgs.msg import RunStatus
    from avrd_ros.msg_convert import header

    return RunStatus(header=header(t), cycle=cycle, state="running", sim_time=t)


def test_the_writer_process_writes_the_bag_an_inline_writer_writes(tmp_path):
    """Same messages, same order, same log times (the /tf re-pack and the once-only /tf_static included)."""
    from avrd_bringup.bag_writer import BagWriter, WriterProcess

    sample = _sample()
    inline, child = BagWriter(tmp_path / "inline"), WriterProcess(tmp_path / "child")
    for topic, raw in sample:
        inline.write(topic, raw)
        child.write(topic, raw)
        if topic == tp.RUN_STATUS:
            child.send()
    inline.close()
    child.close()
    got = _messages(tmp_path / "child")
    assert got == _messages(tmp_path / "inline")
    topics = [m[0] for m in got]
    assert topics.count("/tf") == 3 and topics.count("/tf_static") == 1 and len(got) == len(sample) + 4
    assert (tmp_path / "child" / "metadata.yaml").exists()


def test_a_writer_that_cannot_write_is_an_error_with_its_reason(tmp_path):
    from avrd_bringup.bag_writer import BagWriterError, WriterProcess

    (tmp_path / "taken").mkdir()
    child = WriterProcess(tmp_path / "taken")  # rosbags refuses an existing directory
    for topic, raw in _sample(1):
        child.write(topic, raw)
    with pytest.raises(BagWriterError, match="exists already"):
        child.close()
    child.close()  # idempotent: the error was given once


def test_a_killed_runner_still_gets_its_bag_closed(tmp_path):
    """The runner is SIGKILLed after handing over two cycles: the writer reads to the end of the pipe and closes the
    bag (metadata.yaml, every message handed over), where an inline writer would leave an unclosed file."""
    script = textwrap.dedent(f"""
        import os, signal, sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        from test_bag_writer import _sample
        from avrd_bringup.bag_writer import WriterProcess
        child = WriterProcess({str(tmp_path / 'bag')!r})
        print(child.proc.pid, flush=True)
        for topic, raw in _sample(2):
            child.write(topic, raw)
        child.send()
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    writer_pid = int(proc.stdout.split()[0])
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and _alive(writer_pid):
        time.sleep(0.05)
    assert not _alive(writer_pid), "the writer exits once the pipe is closed"
    assert (tmp_path / "bag" / "metadata.yaml").exists()
    assert [m[0] for m in _messages(tmp_path / "bag")].count(tp.RUN_STATUS) == 2


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_a_single_process_run_records_the_same_bag_either_way(tmp_path):
    """The runner's default for one process (a writer process) against ``inline_bag=True``: the same messages with
    the same log times, in the same order per topic (the order across topics is the taps' order: the same too)."""
    from avrd_bringup import runner, scenario

    sc = scenario.load("short_oracle")
    a = runner.run(sc, mode="single", bag_dir=tmp_path / "process")
    b = runner.run(sc, mode="single", bag_dir=tmp_path / "inline", inline_bag=True)
    assert a.outcome == b.outcome == "docked"
    assert a.recorded_messages == b.recorded_messages
    assert _messages(tmp_path / "process") == _messages(tmp_path / "inline")


def test_a_run_whose_writer_dies_is_aborted_and_says_why(tmp_path):
    """The writer process is killed in the middle of a run: the next hand-over fails, the run ends ``aborted`` with
    the writer named, and the runner returns (no hang, no second error from closing)."""
    import psutil

    from avrd_bringup import runner, scenario

    killed = []

    def kill_the_writer(status):
        if status["cycle"] >= 5 and not killed:  # on_status comes once per spin, not every cycle
            for child in psutil.Process().children():
                if "avrd_bringup.bag_writer" in " ".join(child.cmdline()):
                    child.kill()  # not waited for here: its parent, the recorder, reaps it
                    killed.append(child.pid)

    result = runner.run(scenario.load("short_oracle"), mode="single", bag_dir=tmp_path / "bag",
                        on_status=kill_the_writer)
    assert killed, "the writer process was found and killed"
    assert result.outcome == "aborted" and "BagWriterError" in result.detail and "killed by SIGKILL" in result.detail, \
        result.detail
