"""Guidance's float fast paths give the old array code's results to the last bit: the attitude law, the pulse
allocation, the FDI on-times and the covariance check (references: the array code as it stood before)."""
import numpy as np

from avrd_common.geometry import thruster_layout
from avrd_common.types import ThrusterCommand
from avrd_guidance.config import GuidanceConfig
from avrd_guidance.core import allocate, conlaw, thruster_fdi
from avrd_guidance.core.channels import ROLL_MINUS, ROLL_PLUS, X_MINUS, X_PLUS, Y_YAW, Z_PITCH
from avrd_guidance.core.guidance import _pd


def _ref_attitude_control(errors, error_rates, inertia_diag, config, rate_max=None, time_constant_s=None):
    e, ed = np.asarray(errors, dtype=float), np.asarray(error_rates, dtype=float)
    db_e, db_r = np.radians(config.att_deadband_deg), np.radians(config.att_rate_deadband_deg_s)
    w_max = np.radians(config.att_rate_max_deg_s) if rate_max is None else np.asarray(rate_max, dtype=float)
    tau = config.att_time_constant_s if time_constant_s is None else float(time_constant_s)
    outside = np.abs(e) > db_e
    w_cmd = np.where(outside, -np.clip(e / tau, -w_max, w_max), 0.0)
    dw = w_cmd - ed
    quiet = (~outside & (np.abs(ed) <= db_r)) | (np.abs(dw) <= db_r)
    return np.asarray(inertia_diag, dtype=float) * np.where(quiet, 0.0, dw)


def _ref_channel(table, layout, axis_f, axis_t, jf, ht):
    j_pp = table[(1, 1)]
    force, torque = float(layout.force_matrix[axis_f, j_pp]), float(layout.torque_matrix[axis_t, j_pp])
    u, w = jf / force, ht / torque
    alpha, beta = 0.5 * (u + w), 0.5 * (u - w)
    return {table[(1, 1)] if alpha >= 0 else table[(-1, -1)]: abs(alpha),
            table[(1, -1)] if beta >= 0 else table[(-1, 1)]: abs(beta)}


def _ref_impulse_durations(jf, ht, layout, max_pulse, min_pulse):
    jf, ht = np.asarray(jf, dtype=float).reshape(3), np.asarray(ht, dtype=float).reshape(3)
    d = np.zeros(14)
    if not (np.all(np.isfinite(jf)) and np.all(np.isfinite(ht))) or max_pulse <= 0.0:
        return d
    channels = []
    fx_plus, fx_minus = float(layout.force_matrix[0, X_PLUS]), -float(layout.force_matrix[0, X_MINUS])
    if jf[0] > 0 and fx_plus > 0:
        channels.append({X_PLUS: jf[0] / fx_plus})
    elif jf[0] < 0 and fx_minus > 0:
        channels.append({X_MINUS: -jf[0] / fx_minus})
    channels.append(_ref_channel(Y_YAW, layout, 1, 2, jf[1], ht[2]))
    channels.append(_ref_channel(Z_PITCH, layout, 2, 1, jf[2], ht[1]))
    pair = ROLL_PLUS if ht[0] > 0 else ROLL_MINUS
    couple = abs(float(layout.torque_matrix[0, pair[0]] + layout.torque_matrix[0, pair[1]]))
    if ht[0] != 0.0 and couple > 0.0:
        t = abs(ht[0]) / couple
        channels.append({pair[0]: t, pair[1]: t})
    for ch in channels:
        longest = max(ch.values())
        scale = min(1.0, max_pulse / longest) if longest > 0 else 0.0
        for j, t in ch.items():
            d[j] += t * scale
    d[d < min_pulse] = 0.0
    return np.clip(d, 0.0, max_pulse)


def _ref_on_times(commands, t1, t2):
    on, moment = np.zeros(14), np.zeros(14)
    for cmd in commands:
        d = np.asarray(cmd.durations, dtype=float)
        start = np.full(14, max(float(cmd.t), t1))
        end = np.minimum(float(cmd.t) + d, t2)
        dt = np.clip(end - start, 0.0, None)
        on += dt
        moment += dt * 0.5 * (start + end)
    return on, np.where(on > 0.0, moment / np.where(on > 0.0, on, 1.0), t1)


def test_attitude_control_is_the_array_law():
    cfg = GuidanceConfig()
    rng = np.random.default_rng(3)
    inertia = np.array([1200.0, 1500.0, 1400.0])
    for i in range(20000):
        e = rng.standard_normal(3) * rng.choice([1e-4, 1e-2, 0.3, 3.0])
        ed = rng.standard_normal(3) * rng.choice([1e-5, 1e-3, 0.05])
        if i % 7 == 0:
            e[rng.integers(3)] = rng.choice([0.0, -0.0, np.nan])
        if i % 11 == 0:
            ed[rng.integers(3)] = rng.choice([0.0, -0.0, np.nan])
        tc = None if i % 3 else float(rng.choice([0.1, 1.0, 5.0]))
        rm = None if i % 5 else float(rng.choice([0.0, 0.01]))
        got = conlaw.attitude_control(e, ed, inertia, cfg, rm, tc)
        assert got.tobytes() == _ref_attitude_control(e, ed, inertia, cfg, rm, tc).tobytes()


def test_impulse_durations_is_the_array_rule():
    layout = thruster_layout()
    rng = np.random.default_rng(8)
    for i in range(5000):
        jf = rng.standard_normal(3) * rng.choice([0.0, 1.0, 50.0, 500.0])
        ht = rng.standard_normal(3) * rng.choice([0.0, 1.0, 30.0, 300.0])
        if i % 13 == 0:
            jf[rng.integers(3)] = rng.choice([0.0, -0.0, np.inf])
        max_pulse, min_pulse = float(rng.choice([1.2333, 0.5, 0.0])), float(rng.choice([0.0, 0.01]))
        got = allocate.impulse_durations(jf, ht, layout, max_pulse, min_pulse)
        assert got.tobytes() == _ref_impulse_durations(jf, ht, layout, max_pulse, min_pulse).tobytes()


def test_fdi_on_times_skips_only_what_adds_nothing():
    rng = np.random.default_rng(9)
    for _ in range(3000):
        t1 = float(rng.uniform(0.0, 500.0))
        t2 = t1 + 1.2333
        cmds = [ThrusterCommand(k, t1 + 0.6333 + 1.2333 * k,
                                np.where(rng.random(14) < 0.4, rng.uniform(0.0, 1.2333, 14), 0.0), "long", "approach")
                for k in range(-3, 1)]
        if rng.random() < 0.1:
            cmds.append(ThrusterCommand(9, float(rng.choice([np.nan, np.inf, -np.inf])), np.zeros(14), "long", "hold"))
        with np.errstate(invalid="ignore"):
            got, ref = thruster_fdi.on_times(cmds, t1, t2), _ref_on_times(cmds, t1, t2)
        assert got[0].tobytes() == ref[0].tobytes() and got[1].tobytes() == ref[1].tobytes()


def test_pd_check_is_allclose():
    rng = np.random.default_rng(10)
    for i in range(3000):
        a = rng.standard_normal((6, 6))
        p = a @ a.T * float(rng.choice([1e-6, 1.0, 1e4]))
        if i % 2:
            p[rng.integers(6), rng.integers(6)] *= 1.0 + float(rng.choice([1e-9, 1e-7, 1e-5]))
        ok = np.allclose(p, p.T, rtol=1e-6, atol=1e-9 * max(1.0, float(np.abs(p).max())))
        try:
            np.linalg.cholesky(0.5 * (p + p.T))
        except np.linalg.LinAlgError:
            ok = False
        assert (_pd(p, 6) is not None) == ok
