"""End to end (pure pipeline): a stuck-off z thruster is declared failed by guidance's FDI from the IMU alone and is
no longer commanded; fault-free, nothing is declared."""
from __future__ import annotations

import numpy as np

from avrd_bringup import scenario as sc
from avrd_bringup.pipeline import run_pure


def _history(overrides: list[str]):
    result = run_pure(sc.load("nominal", ["run.time_limit_s=40", *overrides], seed=1), record=True)
    assert result.history is not None
    return result.history


def test_a_stuck_off_z_thruster_is_declared_and_no_longer_commanded():
    history = _history(["faults.stuck_off_thrusters=[6]"])
    declared = [h for h in history if h.status.failed_thrusters]
    assert declared, "thruster 6 was never declared failed"
    first = declared[0]
    assert first.status.t < 30.0
    assert all(h.status.failed_thrusters == (6,) for h in history[history.index(first):])
    assert all(h.command.durations[5] == 0.0 for h in history[history.index(first):])
    assert any(np.any(h.command.durations[[9, 12]] > 0.0) for h in declared)  # the couples stand in for it


def test_fault_free_declares_nothing():
    assert not any(h.status.failed_thrusters for h in _history([]))


def test_fault_detection_off_keeps_commanding_the_dead_thruster():
    history = _history(["faults.stuck_off_thrusters=[6]", "guidance.fault_detection=false"])
    assert not any(h.status.failed_thrusters for h in history)
    assert any(h.command.durations[5] > 0.0 for h in history[20:])
