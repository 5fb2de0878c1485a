"""The general allocation (core/allocate.py general_durations) around an excluded thruster, and against the channel
rule when nothing is excluded."""
from __future__ import annotations

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common.geometry import thruster_layout
from avrd_guidance.core.allocate import general_durations, impulse_durations

LAYOUT = thruster_layout()
F, T = LAYOUT.force_matrix, LAYOUT.torque_matrix


def _fuel(d: np.ndarray) -> float:
    return float(LAYOUT.forces @ d)


def _requests(seed: int, n: int, scale: float = 1.0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (rng.normal(0.0, 20.0 * scale, 3) * (rng.random(3) < 0.6),
               rng.normal(0.0, 15.0 * scale, 3) * (rng.random(3) < 0.6))


@pytest.mark.parametrize("channel", ["x", "y_yaw", "z_pitch", "roll"])
def test_fuel_optimal_matches_the_channel_rule_within_one_channel(channel):
    rng = np.random.default_rng(1)
    for _ in range(30):
        jf, ht = np.zeros(3), np.zeros(3)
        if channel == "x":
            jf[0] = rng.normal(0, 100)
        elif channel == "y_yaw":
            jf[1], ht[2] = rng.normal(0, 30, 2)
        elif channel == "z_pitch":
            jf[2], ht[1] = rng.normal(0, 30, 2)
        else:
            ht[0] = rng.normal(0, 30)
        d_rule = impulse_durations(jf, ht, LAYOUT)
        d_lp = general_durations(jf, ht, LAYOUT)
        assert _fuel(d_lp) == pytest.approx(_fuel(d_rule), rel=1e-7, abs=1e-9)
        assert np.allclose(F @ d_lp, jf, atol=1e-6) and np.allclose(T @ d_lp, ht, atol=1e-6)


def test_fuel_optimal_never_costs_more_than_the_channel_rule():
    for jf, ht in _requests(2, 60):
        d_rule = impulse_durations(jf, ht, LAYOUT)
        d_lp = general_durations(jf, ht, LAYOUT)
        assert np.allclose(F @ d_lp, F @ d_rule, atol=1e-6) and np.allclose(T @ d_lp, T @ d_rule, atol=1e-6)
        assert _fuel(d_lp) <= _fuel(d_rule) + 1e-6


def test_nothing_excluded_is_the_channel_rule_bit_for_bit():
    for jf, ht in _requests(3, 20):
        assert np.array_equal(impulse_durations(jf, ht, LAYOUT, c.CYCLE_DT, 0.01, ()),
                              impulse_durations(jf, ht, LAYOUT, c.CYCLE_DT, 0.01))


@pytest.mark.parametrize("dead", [6, 7, 8, 9])
def test_without_a_z_thruster_the_wanted_impulse_is_met(dead):
    """The roll couples are the spare: 10+13 a pure +z force, 11+12 a pure −z force."""
    for jf, ht in _requests(4 + dead, 40):
        d = impulse_durations(jf, ht, LAYOUT, c.CYCLE_DT, 0.0, (dead - 1,))
        assert d[dead - 1] == 0.0
        assert np.all(d >= 0.0) and np.all(d <= c.CYCLE_DT)
        assert np.allclose(F @ d, jf, atol=1e-6) and np.allclose(T @ d, ht, atol=1e-6)


def test_without_thruster_6_a_pure_minus_pitch_torque_uses_9_and_the_couples():
    d = impulse_durations(np.zeros(3), np.array([0.0, -12.0, 0.0]), LAYOUT, excluded=(5,))
    assert set(np.flatnonzero(d) + 1) == {9, 10, 13}
    assert np.allclose(F @ d, 0.0, atol=1e-9) and np.allclose(T @ d, [0.0, -12.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("dead", [2, 3, 4, 5])
def test_a_y_thruster_has_no_spare(dead):
    """Only 2–5 give a yaw torque: without one, the pure yaw torque it gave is infeasible; the least squares
    delivers part of it (right sign) with a y force, and never fires the dead thruster."""
    sign = np.sign(T[2, dead - 1])
    ht = np.array([0.0, 0.0, 10.0 * sign])
    d = impulse_durations(np.zeros(3), ht, LAYOUT, excluded=(dead - 1,))
    assert d[dead - 1] == 0.0
    got_f, got_t = F @ d, T @ d
    assert 0.0 < got_t[2] * sign < 10.0 and abs(got_f[1]) > 1.0


def test_an_infeasibly_large_request_is_bounded():
    jf, ht = np.array([0.0, 0.0, 2000.0]), np.array([0.0, -800.0, 0.0])
    d = impulse_durations(jf, ht, LAYOUT, 0.5, 0.01, (5,))
    assert d[5] == 0.0 and np.all(d <= 0.5) and np.all((d == 0.0) | (d >= 0.01))
    got = np.concatenate([F @ d, T @ d])
    assert got[2] > 0.0 and got[4] < 0.0


def test_garbage_and_empty_requests_fire_nothing():
    assert not np.any(impulse_durations(np.array([np.nan, 0, 0]), np.zeros(3), LAYOUT, excluded=(5,)))
    assert not np.any(impulse_durations(np.zeros(3), np.zeros(3), LAYOUT, excluded=(5,)))


def test_the_guidance_stage_imports_without_scipy_optimize_which_only_the_general_allocation_loads():
    """``scipy.optimize`` is two thirds of the guidance node's start-up (~0.45 s): the stage and a run with every
    thruster well never import it; the general allocation (a thruster excluded) does, when first called."""
    import os
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from avrd_guidance import stage\n"
            "from avrd_guidance.core import allocate\n"
            "from avrd_common.geometry import thruster_layout\n"
            "assert 'scipy.optimize' not in sys.modules, 'imported with the stage'\n"
            "layout = thruster_layout()\n"
            "allocate.impulse_durations(np.array([1.0, 0.0, 0.0]), np.zeros(3), layout)\n"
            "assert 'scipy.optimize' not in sys.modules, 'imported by the channel rule'\n"
            "d = allocate.impulse_durations(np.array([0.0, 0.0, 5.0]), np.zeros(3), layout, excluded={5})\n"
            "assert 'scipy.optimize' in sys.modules and d.any()\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}  # the packages as this test sees them
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
