"""Thruster FDI (core/thruster_fdi.py) on a synthetic chase: a dead torque thruster is declared within a few cycles,
a healthy (or uniformly weak) set never is, over many seeds of IMU noise and thrust errors."""
from __future__ import annotations

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.geometry import thruster_layout
from avrd_common.types import ImuSample, ThrusterCommand
from avrd_guidance.core.allocate import impulse_durations
from avrd_guidance.core.thruster_fdi import ThrusterFdi, on_times, torque_thrusters

LAYOUT = thruster_layout()
MASS = 2000.0
EPOCH = c.MEASUREMENT_OFFSET  # the 4th flash, after the cycle's first
CMD = c.COMMAND_OFFSET  # the thruster command change


def _fly(seed: int, cycles: int, gain: np.ndarray, dead: tuple[int, ...] = (), stuck_on: int | None = None,
         stuck_cycles: range = range(0)) -> tuple[ThrusterFdi, list[int | None]]:
    """Closed-loop-free flight: random force/torque requests allocated by the channel rule (the declared thrusters
    excluded), fired with the truth's timing (a command from t₀ + 0.7333 s for up to one interval, so past the next
    epoch), per-firing magnitude errors of 3 %, the momentum integrated exactly per constant-thrust segment; the IMU
    at each epoch with the scenario's noise (0.001 deg/s, 0.01 deg); ``stuck_on`` (0-based) fires whatever is
    commanded during ``stuck_cycles``. Returns the FDI and, per cycle, the first
    declared thruster (1-based) or None."""
    rng = np.random.default_rng(seed)
    inertia = rb.chase_inertia_diag(MASS)
    fdi = ThrusterFdi(LAYOUT)
    q = qt.from_ypr_deg(*rng.uniform(-180, 180, 3))
    mom = qt.dcm(q).T @ (inertia * np.radians(rng.normal(0.0, 0.3, 3)))
    first: list[int | None] = []
    firing: ThrusterCommand | None = None
    eff = np.ones(14)
    t = 0.0
    for k in range(cycles):
        t0 = k * c.CYCLE_DT
        # to the epoch (the previous command still firing), sample the IMU
        for t_to in (t0 + EPOCH, t0 + CMD):
            stuck = np.zeros(14, dtype=bool)
            if stuck_on is not None and k in stuck_cycles:
                stuck[stuck_on] = True
            q, mom, t = _propagate(q, mom, t, t_to, firing, eff, inertia, stuck)
            if t_to == t0 + EPOCH:
                w = inertia ** -1 * (qt.dcm(q) @ mom)
                imu = ImuSample(t, qt.integrate_body_rate(q, np.radians(0.01) * rng.standard_normal(3), 1.0),
                                w + np.radians(0.001) * rng.standard_normal(3))
                fdi.observe(imu, MASS)
                first.append(fdi.state().failed[0] if fdi.failed else None)
        force = rng.normal(0.0, 25.0, 3) * (rng.random(3) < 0.6)
        torque = rng.normal(0.0, 15.0, 3) * (rng.random(3) < 0.7)
        d = impulse_durations(force, torque, LAYOUT, c.CYCLE_DT, 0.01, fdi.failed)
        firing = ThrusterCommand(k, t, d)
        fdi.command(firing)
        eff = gain * np.maximum(1.0 + 0.03 * rng.standard_normal(14), 0.0)
        eff[list(dead)] = 0.0
    return fdi, first


def _propagate(q, mom, t, t_to, cmd, eff, inertia, stuck):
    """Exact momentum (torques in body axes turned by the attitude at each ≤ 1/30 s sub-step's middle)."""
    events = [t_to]
    if cmd is not None:
        events += [float(cmd.t + dj) for dj in cmd.durations if t < cmd.t + dj < t_to]
    for te in sorted(set(events)):
        while te - t > 1e-12:
            h = min(1.0 / 30.0, te - t)
            on = np.zeros(14, dtype=bool) if cmd is None else (cmd.t + np.asarray(cmd.durations)) > t + 1e-12
            on = (on | stuck).astype(float)
            w = inertia ** -1 * (qt.dcm(q) @ mom)
            q_mid = qt.integrate_body_rate(q, w, 0.5 * h)
            mom = mom + qt.dcm(q_mid).T @ (LAYOUT.torque_matrix @ (on * eff)) * h
            w2 = inertia ** -1 * (qt.dcm(q_mid) @ mom)
            q = qt.normalize(qt.integrate_body_rate(q, 0.5 * (w + w2), h))
            t += h
    return q, mom, t


def test_torque_thrusters_are_2_to_13():
    assert list(torque_thrusters(LAYOUT) + 1) == list(range(2, 14))


def test_on_times_split_a_firing_at_the_epoch():
    d = np.zeros(14)
    d[5] = 1.0
    cmd = ThrusterCommand(0, 0.7333, d)
    on1, _ = on_times([cmd], 0.1, 1.3333)
    on2, mid2 = on_times([cmd], 1.3333, 2.5667)
    assert on1[5] == pytest.approx(0.6) and on2[5] == pytest.approx(0.4)
    assert mid2[5] == pytest.approx(1.3333 + 0.2)
    assert np.count_nonzero(on1) == 1


@pytest.mark.parametrize("dead", [2, 3, 4, 5, 6, 7, 8, 9])
def test_a_dead_side_thruster_is_declared_within_20_cycles(dead):
    """Random requests separate each side thruster from those it fires with in 4–16 cycles (6 seeds measured)."""
    for seed in range(3):
        fdi, first = _fly(seed, 20, np.ones(14), (dead - 1,))
        assert fdi.state().failed == (dead,), (seed, fdi.state())
        assert first[-1] == dead
        k = first.index(dead)
        assert all(f is None for f in first[:k]) and all(f == dead for f in first[k:])


def test_a_roll_couple_thruster_is_not_isolated():
    """10 and 11 always fire together (the channel rule's couple): their sum is known, not each one."""
    fdi, _ = _fly(1, 30, np.ones(14), (9,))
    st = fdi.state()
    assert st.failed == ()
    assert st.sigma[9] > 0.3 and st.effectiveness[9] + st.effectiveness[10] == pytest.approx(1.0, abs=0.1)


@pytest.mark.parametrize("seed", range(25))
def test_no_declaration_on_healthy_thrusters(seed):
    fdi, _ = _fly(100 + seed, 50, np.ones(14))
    st = fdi.state()
    assert st.failed == () and fdi.anomalies == 0
    excited = st.sigma < 0.1
    assert np.all(np.abs(st.effectiveness[excited] - 1.0) < 0.2)


def test_uniformly_weak_thrusters_are_not_failed():
    fdi, _ = _fly(7, 40, np.full(14, 0.5))  # thrust_bias −0.5 on every firing: weak, not dead
    st = fdi.state()
    assert st.failed == ()
    excited = st.sigma < 0.1
    assert np.any(excited) and np.all(np.abs(st.effectiveness[excited] - 0.5) < 0.2)


def test_an_axial_thruster_is_not_isolated():
    fdi, _ = _fly(3, 30, np.ones(14), (0,))
    assert fdi.failed == ()
    assert fdi.state().sigma[0] == np.inf


def test_bad_imu_samples_are_skipped():
    fdi = ThrusterFdi(LAYOUT)
    fdi.observe(ImuSample(0.1, np.array([0.0, 0.0, 0.0, 1.0]), np.array([np.nan, 0.0, 0.0])), MASS)
    fdi.observe(None, MASS)
    fdi.observe(ImuSample(1.3, np.zeros(4), np.zeros(3)), MASS)
    assert fdi.failed == () and np.all(fdi.state().effectiveness == 1.0)


@pytest.mark.parametrize("stuck", [2, 3, 6, 9])
def test_a_stuck_on_thruster_is_an_uncommanded_torque_not_a_failed_one(stuck):
    """4 cycles stuck on (the scenario's 5 s): noticed as an uncommanded torque, nothing declared failed."""
    for seed in range(3):
        fdi, _ = _fly(seed, 40, np.ones(14), stuck_on=stuck - 1, stuck_cycles=range(15, 19))
        assert fdi.failed == () and fdi.anomalies > 0, seed


def test_a_dead_thruster_after_a_stuck_on_spell_is_still_declared():
    fdi, first = _fly(4, 60, np.ones(14), dead=(6,), stuck_on=1, stuck_cycles=range(2, 6))
    assert fdi.anomalies > 0 and fdi.state().failed == (7,)
