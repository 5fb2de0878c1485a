"""A graph run's scratch bag (``$TMPDIR/avrd-<run_id>-*``) is removed once its trajectory is extracted, and kept
— named in the row's error — when the run fails after writing it (issue 12 §2)."""
from __future__ import annotations

import os
import pathlib
import tempfile

import pytest

pytestmark = pytest.mark.ros


def _spec(tmp_path):
    from avrd_bringup.campaign import plan

    (spec,) = plan(["phase3"], [0.0], ["pitch"], 1, 0, time_limit_s=10.0, engine="graph", out_dir=str(tmp_path / "c"))
    return spec


def test_a_run_that_fails_after_its_bag_keeps_the_bag_and_names_it(tmp_path, monkeypatch):
    from avrd_bringup import trajectory
    from avrd_bringup.campaign import execute

    def broken(*args, **kwargs):
        raise ValueError("cannot extract the trajectory")

    monkeypatch.setattr(trajectory, "from_bag", broken)
    row = execute(_spec(tmp_path))
    assert row["status"] == "failed" and "cannot extract the trajectory" in row["error"]
    kept = [p for p in os.listdir(tempfile.gettempdir()) if p.startswith(f"avrd-{row['run_id']}-")]
    assert len(kept) == 1, kept
    path = pathlib.Path(tempfile.gettempdir()) / kept[0]
    assert f"bag kept in {path}" in row["error"] and list((path / "bag").glob("*.mcap"))


def test_a_run_that_succeeds_leaves_no_scratch(tmp_path):
    from avrd_bringup.campaign import execute

    row = execute(_spec(tmp_path))
    assert row["status"] == "ok", row["error"]
    assert os.listdir(tempfile.gettempdir()) == []
