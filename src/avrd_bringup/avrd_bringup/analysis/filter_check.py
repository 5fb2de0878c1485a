"""``./avrd filter-check``: Monte-Carlo consistency of both filters (NEES / NIS vs χ² bands; Bar-Shalom §5.4).

Scenario (fixed geometry, lockstep DOCK timing):

* **Chase**: starts at (−range, 0, 0) drawn from the position filter's P0 around its initial estimate, fixed
  attitude (a random few-degree offset from the primary axes, IMU perfect), drifting under the gravity gradient
  and firing random thrusters (probability ``fire_probability`` per cycle, 1–3 thrusters, 0.1 s … CYCLE_DT) at
  t_k + 0.6333 s. Each firing's true force is F_j + e_j, e_j drawn from the filter's per-firing error model.
* **Target**: torque-free tumble at ``tumble_rate_deg_h`` about a random (non-principal) body axis from a random
  attitude, integrated by RK4 (4 sub-steps per cycle, error < 1e-12 at these rates).
* **Measurements** drawn from the R the vision stage reports at the *true* range: position noise from ESTCOV
  eq [30]-[33] (A_c from the IMU), attitude noise q_meas = q ⊙ [δ, √(1−|δ|²)], δ ~ N(0, v I₃), v of eq [19]-[20].
* ``truth_process_noise`` (default True) adds to the truth, once per cycle, the noise the filters' Q claims
  (position Q; attitude: q ← normalise(q + w), w ~ N(0, Q_q), L += N(0, Q_L)). This is the *matched* check of the
  filter equations. With it off the report's Q is much larger than anything in a noise-free torque-free truth,
  so the filters are conservative (50 runs × 120 cycles: attitude NEES ≈ 1.8, position ≈ 4.7, band [5.1, 7.0])
  — a property of the report's Q, not a defect of the equations; the L estimate then converges much faster.

Statistics (definitions):

* NEES per filter per cycle: position e = x − x̂ (6 dof); attitude e = [vector part of q̂*⊙q, L − L̂] with the
  matching block of the body-frame covariance (6 dof, :func:`attitude_error`). NIS: 3 dof, as computed by the
  filters (position d² of INCORP; attitude νᵀS⁻¹ν). Averages over ``runs`` and over cycles ≥ ``burn_in``.
* Band: two-sided 95 % χ² band for an average over ``runs`` samples, [χ²(0.025, N·n), χ²(0.975, N·n)] / N.
  ``*_in_band`` is True if the cycle-averaged mean lies in that band.
* ``att_L_converged_cycle``: first cycle from which the filter's σ_L = √(mean over runs of trace P_LL) stays
  within 10 % of its steady value (the value at the last cycle before the dead-reckoning stretch). In the matched
  check NEES is in band, so σ_L is also the honest error level; ``att_L_rel_rms_error_steady`` gives that level
  as RMS‖L̂ − L‖ / RMS‖L‖. ``att_L_within_fraction_cycle``: first cycle from which that relative RMS error stays
  ≤ ``l_converged_fraction`` (None if never: with the report's Q_L the truth's L random-walks too fast).
* Angular-momentum milestones that do not depend on the DR window: ``att_L_sigma_{10,5,3}pct_cycle``, the first
  cycle with σ_L ≤ that share of σ_L(0), and ``att_L_rel_error_{50,30}pct_cycle``, the first cycle with
  RMS‖L̂ − L‖/RMS‖L‖ ≤ that share (None if never).
  (``att_L_converged_cycle`` is relative to the value just before the stretch, and σ_L is still falling
  slowly there — ~1 %/cycle at cycle 50 — so it moves with ``dr_start``.)
* Dead-reckoning stretch [dr_start, dr_start + dr_length): every measurement invalid (the IMU still arrives).
  ``*_dr_trace_monotonic``: trace(P) increases at every step of the stretch in every run. ``*_dr_inside_3sigma``:
  share of (run, step) with 6-dof NEES ≤ χ²₆(0.9973) — the truth inside the 3σ-probability ellipsoid; a
  consistent filter has expectation 0.9973 (``dr_inside_3sigma_expected``). Reported with ``*_dr_steps``,
  ``*_dr_outside_steps``, ``*_dr_runs_outside`` and two 95 % intervals (:func:`share_ci`): ``*_ci_iid``
  (steps independent) and ``*_ci`` (runs as clusters). Only the cluster one is honest: a run whose error is
  large when the stretch begins stays outside for ~5 of the 15 steps (design effect 6–9).
  ``*_dr_meets_99``: share ≥ 0.99 (point value). ``*_dr_ok``: monotonic and the share is not significantly
  below 0.99 (upper end of ``*_ci`` ≥ 0.99).

``return_samples=True`` adds ``samples``: the raw (runs × cycles) NEES / NIS / trace arrays and the position
error, covariance and measurement-used flag, for diagnosis.

Why ``*_dr_ok`` is not the point value (measured, default scenario, 60 batches of 50 runs, seeds 100–129 with
fire_probability 0.5 and 1.0): the position filter is linear-Gaussian and its truth is matched term by term
(same Φ and gravity gradient, same firing-error covariance, same Q, R at the true range), and pooled over 1500
runs the DR share is 0.9965, cluster 95 % CI [0.9934, 0.9981] ∋ 0.9973; mean NEES 6.02 ± 0.05; switching the
INCORP gate off changes nothing (paired seeds). Yet 8 of the 60 batches of 50 runs fall below 0.99 (0.968 at
worst), because 1 run in ~100 carries a ≥ 3σ velocity error into the stretch and spends most of it outside.
The point criterion "≥ 99 % over 50 runs" therefore fails ~13 % of seeds for a filter that is exactly
consistent; none of those 60 batches is significantly below 0.99, and 0.9973 lies outside the cluster CI in 3
of 60 (5 %, as a 95 % interval should).
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from scipy.spatial.transform import Rotation

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.geometry import thruster_layout
from avrd_common.noise_models import attitude_cov, attitude_variance, position_cov
from avrd_common.stats import chi2_band as _chi2_band
from avrd_common.stats import chi2_ppf, wilson_from_share
from avrd_common.types import ImuSample, NavMeasurement, ThrusterCommand
from avrd_estimation.config import AttitudeFilterConfig, PositionFilterConfig
from avrd_estimation.core import propes
from avrd_estimation.core.attitude_filter import AttitudeFilterStage, attitude_error
from avrd_estimation.core.position_filter import PositionFilterStage

P_3SIGMA = math.erf(3.0 / math.sqrt(2.0))  # 0.9973


def chi2_band(runs: int, dof: int, level: float = 0.95) -> tuple[float, float]:
    """Two-sided χ² band for the average of ``runs`` independent χ²(dof) samples."""
    return _chi2_band(runs, dof, level)


def share_ci(inside: np.ndarray, level: float = 0.95) -> dict:
    """Share of True in ``inside`` (runs × steps) with two confidence intervals.

    * ``ci_iid``: Wilson interval treating every (run, step) as independent — too narrow here, because a run
      whose error is large at the start of a dead-reckoning stretch stays outside for several steps.
    * ``ci``: Wilson interval on the effective sample size N / deff, deff = the design effect of runs as
      clusters (ratio-estimator variance / binomial variance, clipped to [1, steps per run]; with no step
      outside it cannot be estimated and the worst case, steps per run, is used).
    """
    a = np.asarray(inside, dtype=bool)
    runs, m = a.shape
    n = a.size
    k_out = int(n - a.sum())
    p = 1.0 - k_out / n if n else float("nan")
    z = chi2_ppf(level, 1) ** 0.5

    def wilson(nn: float) -> tuple[float, float]:
        return wilson_from_share(p, nn, z)

    if 0 < k_out < n and runs > 1:
        y = (~a).sum(axis=1)
        var_cl = runs / (runs - 1) * float(np.sum((y - (1 - p) * m) ** 2)) / n**2
        deff = min(max(var_cl / (p * (1 - p) / n), 1.0), float(m))
    else:
        deff = float(m)
    return {
        "share": p, "steps": n, "outside": k_out, "runs_outside": int(np.sum(~a.all(axis=1))),
        "ci_iid": wilson(n), "design_effect": deff, "n_eff": n / deff, "ci": wilson(n / deff),
    }


def _nees(e: np.ndarray, p: np.ndarray) -> float:
    return float(e @ np.linalg.solve(p, e))


def run_filter_check(
    runs: int = 50,
    seed: int = 0,
    cycles: int = 120,
    *,
    range_m: float = 50.0,
    tumble_rate_deg_h: float = 2000.0,
    burn_in: int = 10,
    dr_start: int | None = None,
    dr_length: int | None = None,
    fire_probability: float = 0.5,
    truth_process_noise: bool = True,
    l_converged_fraction: float = 0.1,
    position_config: PositionFilterConfig | None = None,
    attitude_config: AttitudeFilterConfig | None = None,
    return_samples: bool = False,
) -> dict:
    """Run ``runs`` Monte-Carlo runs of ``cycles`` decision cycles and return the statistics (module docstring)."""
    if runs < 1 or cycles < 2:
        raise ValueError("need runs ≥ 1 and cycles ≥ 2")
    dr_start = cycles // 2 if dr_start is None else dr_start
    dr_length = max(1, cycles // 8) if dr_length is None else dr_length
    burn_in = min(burn_in, cycles - 1)
    pcfg = dataclasses.replace(
        position_config or PositionFilterConfig(), initial_state=(-float(range_m), 0.0, 0.0, 0.0, 0.0, 0.0)
    )
    acfg = attitude_config or AttitudeFilterConfig()
    layout = thruster_layout()
    i_diag = np.asarray(acfg.inertia_diag, dtype=float)
    q_pos = np.diag([pcfg.q_position_m2] * 3 + [pcfg.q_velocity_m2s2] * 3)
    q_att = np.asarray(acfg.q_diag, dtype=float)
    sig = np.asarray(pcfg.thrust_sigmas())
    mis = math.radians(pcfg.thrust_misalignment_sigma_deg)
    n_gg = pcfg.mean_motion if pcfg.gravity_gradient else None
    t0 = c.MEASUREMENT_OFFSET
    cmd_delay = c.COMMAND_OFFSET - c.MEASUREMENT_OFFSET
    mass0 = c.EMPTY_MASS + c.INITIAL_FUEL

    shape = (runs, cycles)
    pos_nees, att_nees = np.full(shape, np.nan), np.full(shape, np.nan)
    pos_nis, att_nis = np.full(shape, np.nan), np.full(shape, np.nan)
    pos_tr, att_tr = np.full(shape, np.nan), np.full(shape, np.nan)
    l_err2, l_norm2, att_l_var = np.full(shape, np.nan), np.full(shape, np.nan), np.full(shape, np.nan)
    pos_rejected = np.zeros(runs, dtype=int)
    pos_err, pos_cov = np.full(shape + (6,), np.nan), np.full(shape + (6, 6), np.nan)
    pos_used = np.zeros(shape, dtype=bool)
    t_pos = t_att = 0.0

    for run, ss in enumerate(np.random.SeedSequence(seed).spawn(runs)):
        rng = np.random.default_rng(ss)
        x_true = np.asarray(pcfg.initial_state) + np.sqrt(np.asarray(pcfg.initial_cov_diag)) * rng.normal(size=6)
        q_c = qt.from_ypr_deg(*rng.uniform(-10.0, 10.0, 3))
        rot = qt.dcm(q_c).T
        m_true = mass0
        q_t = Rotation.random(rng=rng).as_quat()
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        l_true = qt.dcm(q_t).T @ (i_diag * axis * tumble_rate_deg_h * c.DEG_H_TO_RAD_S)
        pf = PositionFilterStage(pcfg, layout, mass0, t0)
        af = AttitudeFilterStage(acfg, t0)
        truth_firings: list[propes.Firing] = []
        for k in range(cycles):
            tk = t0 + k * c.CYCLE_DT
            rng_true = float(np.linalg.norm(x_true[:3]))
            valid = not (dr_start <= k < dr_start + dr_length)
            r_pos = position_cov(rng_true, q_c)
            z = x_true[:3] + np.linalg.cholesky(r_pos) @ rng.normal(size=3)
            delta = math.sqrt(attitude_variance(rng_true)) * rng.normal(size=3)
            q_meas = qt.qmul(q_t, np.append(delta, math.sqrt(max(0.0, 1.0 - delta @ delta))))
            meas = NavMeasurement(
                cycle=k, t=tk, valid=valid, reason="" if valid else "docking aid out of view",
                chase_position=z, position_cov=r_pos, target_attitude=q_meas, attitude_cov=attitude_cov(rng_true),
                imu=ImuSample(tk, q_c.copy(), np.zeros(3)),
            )
            s = time.perf_counter()
            pe = pf.update(meas)
            t_pos += time.perf_counter() - s
            s = time.perf_counter()
            ae = af.update(meas)
            t_att += time.perf_counter() - s
            pos_nees[run, k] = _nees(x_true - pe.state, pe.cov)
            pos_err[run, k], pos_cov[run, k], pos_used[run, k] = x_true - pe.state, pe.cov, pe.measurement_used
            e, p6 = attitude_error(ae.state, ae.cov, q_t, l_true)
            att_nees[run, k] = _nees(e, p6)
            pos_nis[run, k] = pe.nis
            att_nis[run, k] = ae.nis
            pos_tr[run, k] = np.trace(pe.cov)
            att_tr[run, k] = np.trace(ae.cov)
            l_err2[run, k] = float(np.sum((ae.state[4:] - l_true) ** 2))
            l_norm2[run, k] = float(l_true @ l_true)
            att_l_var[run, k] = float(np.trace(ae.cov[4:, 4:]))

            durations = np.zeros(c.N_THRUSTERS)
            if rng.random() < fire_probability:
                on = rng.choice(c.N_THRUSTERS, size=int(rng.integers(1, 4)), replace=False)
                durations[on] = rng.uniform(0.1, c.CYCLE_DT, size=on.size)
            t_cmd = tk + cmd_delay
            cmd = ThrusterCommand(cycle=k, t=t_cmd, durations=durations)
            s = time.perf_counter()
            pf.propagate(cmd, tk + c.CYCLE_DT)
            t_pos += time.perf_counter() - s
            s = time.perf_counter()
            af.propagate(cmd, tk + c.CYCLE_DT)
            t_att += time.perf_counter() - s

            # truth: the same thrust schedule with each firing's actual force F_j + e_j
            for j in np.flatnonzero(durations):
                f_nom = layout.force_matrix[:, j]
                cov = propes.firing_error_cov(f_nom, float(sig[j]), mis)
                f_true = f_nom + rng.multivariate_normal(np.zeros(3), cov)
                truth_firings.append(
                    propes.Firing((k, int(j)), t_cmd, t_cmd + durations[j], f_true, float(np.linalg.norm(f_true)), cov)
                )
            res = propes.propagate(
                x_true, tk, tk + c.CYCLE_DT, truth_firings, rot, m_true, pcfg.fuel_per_impulse,
                min(pcfg.empty_mass, mass0), n_gg, pcfg.orbit_epoch_s,
            )
            x_true, m_true = res.x, res.mass
            truth_firings = [f for f in truth_firings if f.t_end > tk + c.CYCLE_DT]
            q_t = rb.propagate_torque_free_rk4(q_t, l_true, i_diag, c.CYCLE_DT, c.CYCLE_DT / 4)
            if truth_process_noise:
                x_true = x_true + np.sqrt(np.diag(q_pos)) * rng.normal(size=6)
                q_t = qt.normalize(q_t + np.sqrt(q_att[:4]) * rng.normal(size=4))
                l_true = l_true + np.sqrt(q_att[4:]) * rng.normal(size=3)
        pos_rejected[run] = pf.rejected_total

    ev = slice(burn_in, cycles)
    out: dict = {"runs": runs, "cycles": cycles, "burn_in": burn_in, "dr_start": dr_start, "dr_length": dr_length}
    for name, arr, dof in (
        ("pos_nees", pos_nees, 6), ("pos_nis", pos_nis, 3), ("att_nees", att_nees, 6), ("att_nis", att_nis, 3)
    ):
        finite = np.isfinite(arr)
        count = finite.sum(axis=0)
        per_cycle = np.where(count > 0, np.where(finite, arr, 0.0).sum(axis=0) / np.maximum(count, 1), np.nan)
        sel = per_cycle[ev]
        sel = sel[np.isfinite(sel)]
        lo, hi = chi2_band(runs, dof)
        mean = float(np.mean(sel)) if sel.size else float("nan")
        out[name] = mean
        out[f"{name}_band"] = (lo, hi)
        out[f"{name}_in_band"] = bool(lo <= mean <= hi)
        out[f"{name}_frac_cycles_in_band"] = float(np.mean((sel >= lo) & (sel <= hi))) if sel.size else 0.0
        out[f"{name}_per_cycle"] = per_cycle

    ratio = np.sqrt(np.mean(l_err2, axis=0) / np.mean(l_norm2, axis=0))
    out["att_L_rel_rms_error_per_cycle"] = ratio
    bad = np.flatnonzero(ratio > l_converged_fraction)
    conv = 0 if bad.size == 0 else int(bad[-1]) + 1
    out["att_L_within_fraction_cycle"] = conv if conv < cycles else None
    # settling of the filter's own σ_L (meaningful whatever Q is): within 10 % of its pre-DR steady value
    steady_end = min(dr_start, cycles) - 1
    sig_l = np.sqrt(np.mean(att_l_var, axis=0))
    out["att_L_sigma_per_cycle"] = sig_l
    conv = None
    if steady_end >= 1:
        ref = sig_l[steady_end]
        bad = np.flatnonzero(np.abs(sig_l[: steady_end + 1] - ref) > 0.1 * ref)
        conv = 0 if bad.size == 0 else int(bad[-1]) + 1
    out["att_L_converged_cycle"] = conv
    out["att_L_rel_rms_error_steady"] = float(ratio[steady_end]) if steady_end >= 0 else float("nan")
    # window-independent milestones (first cycle at which the level is reached, None if never)
    def first(mask: np.ndarray) -> int | None:
        hit = np.flatnonzero(mask)
        return int(hit[0]) if hit.size else None

    for pct in (10, 5, 3):
        out[f"att_L_sigma_{pct}pct_cycle"] = first(sig_l <= 0.01 * pct * sig_l[0])
    for pct in (50, 30):
        out[f"att_L_rel_error_{pct}pct_cycle"] = first(ratio <= 0.01 * pct)

    dr = range(max(dr_start, 1), min(dr_start + dr_length, cycles))
    for name, tr, nees in (("pos", pos_tr, pos_nees), ("att", att_tr, att_nees)):
        if len(dr):
            inc = bool(np.all([tr[:, k] > tr[:, k - 1] for k in dr]))
            st = share_ci(nees[:, dr.start : dr.stop] <= chi2_ppf(P_3SIGMA, 6))
        else:
            inc, st = False, {"share": float("nan"), "steps": 0, "outside": 0, "runs_outside": 0,
                              "ci_iid": (float("nan"),) * 2, "design_effect": float("nan"), "n_eff": 0.0,
                              "ci": (float("nan"),) * 2}
        out[f"{name}_dr_trace_monotonic"] = inc
        out[f"{name}_dr_inside_3sigma"] = st["share"]
        out[f"{name}_dr_steps"] = st["steps"]
        out[f"{name}_dr_outside_steps"] = st["outside"]
        out[f"{name}_dr_runs_outside"] = st["runs_outside"]
        out[f"{name}_dr_inside_3sigma_ci"] = st["ci"]
        out[f"{name}_dr_inside_3sigma_ci_iid"] = st["ci_iid"]
        out[f"{name}_dr_design_effect"] = st["design_effect"]
        out[f"{name}_dr_meets_99"] = bool(st["share"] >= 0.99)
        out[f"{name}_dr_below_99_significant"] = bool(st["ci"][1] < 0.99)
        out[f"{name}_dr_ok"] = bool(inc and not out[f"{name}_dr_below_99_significant"])
    out["dr_inside_3sigma_expected"] = P_3SIGMA
    if return_samples:
        out["samples"] = {"pos_nees": pos_nees, "att_nees": att_nees, "pos_nis": pos_nis, "att_nis": att_nis,
                          "pos_tr": pos_tr, "att_tr": att_tr,
                          "pos_err": pos_err, "pos_cov": pos_cov, "pos_used": pos_used}
    out["pos_rejected_mean"] = float(np.mean(pos_rejected))
    out["pos_time_per_cycle_s"] = t_pos / (runs * cycles)
    out["att_time_per_cycle_s"] = t_att / (runs * cycles)
    return out
