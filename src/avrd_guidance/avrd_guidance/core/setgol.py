"""SETGOL: translational goal on the docking axis with anticipation and safety margins (§VI.B).

Report: the target attitude is predicted t_a = min(0.2 s per metre of range, 20 s) ahead with RK2
(torque-free, from the attitude estimate q, L); the goal is on the docking axis, standing off at least
the two docking fixtures' lengths, plus (1) beyond 12 m, twice the standard deviation of the position
estimate from P's diagonal, (2) a misalignment allowance growing from 0 to 19.5 m.

Choices (seed unclear, documented):

* Range is the estimated distance from the chase CoM to the target centre, |x̂| (as in DOCK's lens test).
* RK2 is Heun's method of eq [3]–[6] with k₂ evaluated at the trial attitude q_t (the printed [5] puts q̂
  in front; the standard form is used), in sub-steps of at most ``max_step`` s so 20 s at 4000 deg/h
  stays accurate.
* σ for the safety margin is sqrt(P₁₁ + P₂₂ + P₃₃): the rms 3-D position error, so the margin covers the
  (large) along-boresight variance whatever the geometry.
* Misalignment μ is the angle between the chase x axis and the target's −x (docking) axis: zero when the
  two docking axes coincide, ~180° behind the target. The allowance is linear in μ from 0 at
  ``misalign_start_deg`` to 19.5 m at ``misalign_full_deg`` (clipped beyond). Phase 3 only: the old
  system headed for the port itself (it docked > 15° misaligned at 1000 deg/h, §IV), and with its
  lagging, non-anticipating goal an allowance that starts at a few degrees never falls to zero, so the
  chase circled the port at a 1–2 m standoff until the time limit.
* "Fixture lengths": the goal is the chase CoM position at which the chase fixture tip touches the target
  fixture tip when aligned, i.e. A_tᵀ h_dt + n (|h_dc| + margins), n the docking axis in the primary frame.
  The report's "chase vehicle's docking axis" coincides with the target's when aligned; the target's is used.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb

from ..config import GuidanceConfig
from .rpy import target_body_rate

X_AXIS = np.array([1.0, 0.0, 0.0])


@dataclass
class Goal:
    """SETGOL output, primary frame."""

    position: np.ndarray  # goal for the chase CoM, m
    velocity: np.ndarray  # velocity of that goal point if it stayed fixed in the target, m/s
    axis: np.ndarray  # docking axis (target +x) at the predicted attitude
    tip: np.ndarray  # target fixture tip at the predicted attitude
    anticipation_s: float
    standoff_m: float  # beyond the touching point (sum of the margins below)
    sigma_margin_m: float
    misalign_allowance_m: float
    misalignment_deg: float


def anticipation_time(range_m: float, config: GuidanceConfig) -> float:
    """t_a = min(0.2 s/m × range, 20 s)."""
    return float(min(config.anticipation_s_per_m * max(range_m, 0.0), config.anticipation_max_s))


def predict_attitude_rk2(
    q: np.ndarray, l_primary: np.ndarray, inv_inertia_diag: np.ndarray, horizon: float, max_step: float = 2.0
) -> np.ndarray:
    """Torque-free attitude ``horizon`` s ahead by RK2 (Heun, eq [3]–[6]), L constant in the primary frame."""
    return rb.predict_attitude(q, l_primary, inv_inertia_diag, horizon, max_step)


def sigma_margin(pos_cov: np.ndarray, range_m: float, config: GuidanceConfig) -> float:
    """Safety margin k·σ beyond ``sigma_margin_range_m``, σ = sqrt(trace of the position block of P)."""
    if range_m <= config.sigma_margin_range_m:
        return 0.0
    tr = float(np.trace(np.asarray(pos_cov, dtype=float)[:3, :3]))
    return config.sigma_margin_k * float(np.sqrt(max(tr, 0.0)))


def misalignment_deg(a_c: np.ndarray, axis: np.ndarray) -> float:
    """Angle (deg) between the chase x axis and −(target docking axis), both in the primary frame."""
    chase_x = np.asarray(a_c, dtype=float).T @ X_AXIS
    return float(np.degrees(np.arccos(np.clip(-chase_x @ axis / qt.norm(axis), -1.0, 1.0))))


def misalignment_allowance(mu_deg: float, config: GuidanceConfig) -> float:
    """0 m below ``misalign_start_deg``, rising linearly to ``misalign_allowance_max_m`` at ``misalign_full_deg``."""
    frac = (mu_deg - config.misalign_start_deg) / (config.misalign_full_deg - config.misalign_start_deg)
    return config.misalign_allowance_max_m * float(np.clip(frac, 0.0, 1.0))


def set_goal(
    chase_pos: np.ndarray,
    a_c: np.ndarray,
    q_t: np.ndarray,
    l_primary: np.ndarray,
    pos_cov: np.ndarray,
    h_dt: np.ndarray,
    h_dc: np.ndarray,
    config: GuidanceConfig,
    anticipate: bool = True,
    rate_body: np.ndarray | None = None,
    misalign_margin: bool = True,
) -> Goal:
    """SETGOL: the goal for the chase CoM (primary frame) from the estimates.

    ``anticipate=False`` (phase 2, the oracle) uses the present target attitude (t_a = 0). ``rate_body``
    (the oracle's true target body rate) replaces I⁻¹ A_t L for the goal velocity when t_a = 0.
    ``misalign_margin=False`` (phase 2) adds no misalignment allowance: the goal is the port itself.
    """
    chase_pos = np.asarray(chase_pos, dtype=float)
    inv_i = 1.0 / np.asarray(config.target_inertia_diag, dtype=float)
    rng = float(qt.norm(chase_pos))
    t_a = anticipation_time(rng, config) if anticipate else 0.0
    q_pred = predict_attitude_rk2(q_t, l_primary, inv_i, t_a)
    a_t = qt.dcm(q_pred)
    axis = a_t.T @ X_AXIS
    tip = a_t.T @ np.asarray(h_dt, dtype=float)
    sig = sigma_margin(pos_cov, rng, config)
    mu = misalignment_deg(a_c, axis)
    allow = misalignment_allowance(mu, config) if misalign_margin else 0.0
    standoff = config.standoff_extra_m + sig + allow
    position = tip + axis * (float(qt.norm(h_dc)) + standoff)
    w_body = target_body_rate(q_pred, l_primary, inv_i) if rate_body is None or t_a > 0.0 else rate_body
    w_primary = a_t.T @ np.asarray(w_body, dtype=float)
    return Goal(position, qt.cross(w_primary, position), axis, tip, t_a, standoff, sig, allow, mu)
