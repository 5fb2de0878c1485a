"""The command line: bad input is refused before anything starts; --json prints one object on the last line."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros


def _cli(tmp_path, *args, timeout=120):
    env = dict(os.environ, AVRD_ROOT=str(tmp_path))
    return subprocess.run([sys.executable, "-m", "avrd_bringup.cli", *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("args, field", [
    (["--set", "target.tumble_rate=3"], "target.tumble_rate"),
    (["--set", "target.tumble_rate_deg_h=-5"], "target.tumble_rate_deg_h"),
    (["--set", "target.tumble_rate_deg_h=.nan"], "target.tumble_rate_deg_h"),
    (["--set", "target.tumble_axis=sideways"], "target.tumble_axis"),
    (["--set", "chase.fuel_kg=lots"], "chase.fuel_kg"),
    (["--set", "vision.camera=webcam"], "vision.camera"),
    (["--scenario", "no_such_scenario"], "scenario"),
])
def test_bad_input_exits_2_naming_the_field_and_writes_nothing(tmp_path, args, field):
    r = _cli(tmp_path, "run", *args)
    assert r.returncode == 2, r.stderr
    assert field in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "bags").exists()


def test_bad_scenario_file_is_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("target:\n  tumble_axis: [0, 0, 0]\n")
    r = _cli(tmp_path, "run", "--scenario", str(bad))
    assert r.returncode == 2 and "target.tumble_axis" in r.stderr
    bad.write_text("target: [unclosed\n")
    r = _cli(tmp_path, "run", "--scenario", str(bad))
    assert r.returncode == 2 and "YAML" in r.stderr


def test_run_json_last_line(tmp_path):
    r = _cli(tmp_path, "run", "--scenario", "short_oracle", "--json")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("outcome", "sim_time_s", "fuel_used_kg", "misalignment_deg", "closing_speed_mps", "bag", "wall_time_s"):
        assert key in out
    assert out["outcome"] == "docked" and out["bag"].startswith(str(tmp_path / "bags"))


def test_ctrl_c_closes_the_bag(tmp_path):
    """SIGINT in the middle of a run: the runner stops, says so, and the bag is complete and readable."""
    import signal
    import time

    from avrd_bringup.bagread import read_bag

    env = dict(os.environ, AVRD_ROOT=str(tmp_path))
    p = subprocess.Popen([sys.executable, "-m", "avrd_bringup.cli", "run", "--json", "--bag", str(tmp_path / "bag"),
                          "--set", "run.time_limit_s=5000", "--pace", "50"],  # paced: >= 9 s, still running at 1.5
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list((tmp_path / "bag").glob("*.mcap")) and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    result = json.loads(out.strip().splitlines()[-1])
    assert result["outcome"] == "aborted" and "interrupted" in result["detail"], (result, err[-500:])
    bag = read_bag(tmp_path / "bag")
    assert bag["/avrd/run/status"][-1][1].state == "aborted"
    assert (tmp_path / "bag" / "metadata.yaml").exists()
