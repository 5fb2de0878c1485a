"""A campaign stopped by Ctrl-C says so in one line (no traceback, its processes gone, its rows kept), and a bad
``--scheduler`` is refused at once (issue 12 §3)."""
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

from avrd_bringup.campaign import CampaignInputError, run_campaign


def _group(pgid: int) -> list[int]:
    pids = []
    for p in psutil.process_iter(["pid"]):
        try:
            if os.getpgid(p.pid) == pgid and p.status() != psutil.STATUS_ZOMBIE:
                pids.append(p.pid)
        except (ProcessLookupError, psutil.Error):
            continue
    return pids


@pytest.mark.ros  # starts ./avrd's entry point in a subprocess: needs the built workspace on the path
def test_ctrl_c_stops_a_campaign_with_one_line_and_no_traceback(tmp_path):
    """Ctrl-C signals the terminal's whole process group: the driver and the local cluster's workers. Before: a
    27-line traceback (the driver's and a worker's)."""
    out = tmp_path / "c"
    args = [sys.executable, "-m", "avrd_bringup.cli", "campaign", "--profiles", "phase3", "--rates", "1000",
            "--axes", "pitch", "--runs", "40", "--engine", "pure", "--time-limit", "300", "--workers", "2",
            "--out", str(out)]
    # as from a terminal: SIGINT at its default in the child whatever this test process inherited (a suite started in
    # the background of a non-interactive shell runs with SIGINT ignored, and an ignored SIGINT is inherited across
    # exec, so Python would install no KeyboardInterrupt handler: the campaign rightly keeps running, as under nohup)
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            if (out / "results.jsonl").exists() and (out / "results.jsonl").read_text().count("\n") >= 2:
                break
            time.sleep(0.2)
        else:
            raise AssertionError("no row written in 120 s")
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 1, err[-3000:]
    assert "Traceback" not in err, err[-3000:]
    lines = [line for line in err.splitlines() if line.startswith("avrd:")]
    assert len(lines) == 1 and "campaign interrupted (Ctrl-C)" in lines[0] and "resume" in lines[0], err[-2000:]
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(rows) >= 2 and f"{len(rows)} runs recorded" in lines[0]
    deadline = time.monotonic() + 15
    while _group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _group(proc.pid) == [], "the cluster's processes are gone"
    assert [p for p in os.listdir(tempfile.gettempdir()) if p.startswith(("avrd-", "dask-"))] == []


@pytest.mark.parametrize("address, why", [
    ("nonsense", "expected an address"),
    ("tcp://127.0.0.1", "a host and a port"),
    ("tcp://127.0.0.1:99999", "a host and a port"),
    ("http://127.0.0.1:8786", "scheme"),
    ("tcp://127.0.0.1:9", "cannot reach"),  # nothing listens: refused at once
    ("   ", "expected an address"),
])
def test_a_bad_scheduler_is_refused_at_once_and_nothing_is_written(tmp_path, address, why):
    """Before: "nonsense" hung 10 s and printed a traceback, an unreachable port took 5 s."""
    t = time.monotonic()
    with pytest.raises(CampaignInputError, match=why) as err:
        run_campaign(["phase3"], [1000], ["pitch"], 1, tmp_path / "c", scheduler=address, engine="pure",
                     progress=False)
    assert time.monotonic() - t < 3.0
    assert str(err.value).startswith("scheduler:") and "\n" not in str(err.value)
    assert not (tmp_path / "c").exists()


@pytest.mark.ros  # the same subprocess entry point
def test_the_command_refuses_a_bad_scheduler_in_one_line(tmp_path):
    t = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "avrd_bringup.cli", "campaign", "--engine", "pure", "--runs", "1",
                        "--scheduler", "nonsense", "--out", str(tmp_path / "c")], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and r.stderr.startswith("avrd: bad input: scheduler:") and r.stderr.count("\n") == 1, \
        r.stderr[-2000:]
    assert time.monotonic() - t < 15 and not (tmp_path / "c").exists()
