"""The soak (issue 12 §6), short: 10 runs back to back in both modes with random kills (node, runner, SIGINT,
SIGTERM, SIGHUP); afterwards no process, lock or temporary file of theirs is left, every bag is readable and every
run that finished is its solo run exactly. ``./avrd soak --runs 50`` is the long one (README, Results)."""
from __future__ import annotations

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_ten_runs_with_random_kills_leave_nothing_behind(tmp_path):
    from avrd_bringup.soak import soak

    s = soak(runs=10, seed=12, out_dir=tmp_path / "soak")
    assert s["ok"], "\n".join(s["problems"])
    assert s["modes"] == {"single": 5, "multi": 5}
    assert sum(s["acted"].values()) >= 3, f"the kills must land on live runs: {s['actions']} -> {s['acted']}"
    assert s["finished"] >= 2 and s["finished_identical_to_solo"] == s["finished"]
    assert s["leftovers"] == {"processes": [], "locks": {}, "tmp": []}
