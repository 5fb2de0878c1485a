"""PROPES (430): propagation of the chase position/velocity estimate over one decision interval.

The seed names the error sources (§V.C.2: velocity error growing into position, thrust not exactly known,
gravity gradient, model/numerical error) but gives no formulas (docs/seed-digest.md §4.4, §8). This module
supplies them:

* **Dynamics** ṙ = v, v̇ = G(t) r + A_cᵀ F_body(t) / m(t), piecewise constant between firing start/end times.
  F_body = Σ of the firing thrusters' ``layout.force_matrix`` columns; A_c from the latest IMU sample (the IMU at
  the measurement epoch, DOCK step 14); m = m0 − AK Σ F t, evaluated at each piece's mid-time.
* **Gravity gradient** (choice: *included in the mean*, switchable): the sim's truth has it (linearised tidal
  acceleration of a 300 km circular orbit in the non-rotating primary frame), and at 300 m it is ~1e-3 m/s²,
  i.e. metres of position error within a minute of dead reckoning — far more than a "small constant Q" could
  honestly cover. G(t) = n²(3R̂R̂ᵀ − I), R̂(t) = cos(n t') ẑ + sin(n t') x̂, t' = t − orbit_epoch, evaluated at
  each piece's mid-time. With it off, Φ is exactly the [[I, ΔtI], [0, I]] of the brief.
* **Transition** of each piece (exact for constant G): Φ = [[C, S], [G S, C]], Γ = [[∫S], [∫C]] with
  C = I + G h²/2 + G² h⁴/24, S = h I + G h³/6 + G² h⁵/120 (the series is truncated where ‖G‖h² ≈ 1e-5 makes the
  next term < 1e-15 relative).
* **Thrust uncertainty**: each firing has one random constant force error e_j (body axes, N) with covariance
  F_j² [σ_j² d dᵀ + σ_mis² (I − d dᵀ)] (relative magnitude σ_j per thruster, optional misalignment). Its effect
  on the state over an interval is S_j e_j with S_j = Σ_pieces Φ(t_b, s₁) Γ_piece A_cᵀ / m (6×3), so one firing
  is fully correlated over its duration, and — because the position filter carries e_j as a Schmidt "consider"
  state while the firing lasts — also across the two intervals a firing can straddle.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

I3 = np.eye(3)


@dataclass
class Firing:
    """One thruster's firing from one command: [t_start, t_end], its body force and error covariance."""

    key: tuple[int, int]  # (command serial, thruster index 0..13)
    t_start: float
    t_end: float
    force_body: np.ndarray  # (3,) N, body axes
    magnitude: float  # |F|, N (fuel use)
    err_cov: np.ndarray  # (3, 3) N²: body axes if attitude_known, else primary axes
    attitude_known: bool = True


def firing_error_cov(force_body: np.ndarray, rel_sigma: float, misalignment_rad: float) -> np.ndarray:
    """F² [σ² d dᵀ + σ_mis² (I − d dᵀ)]: covariance of one firing's constant force error, body axes."""
    f = float(np.linalg.norm(force_body))
    if f == 0.0:
        return np.zeros((3, 3))
    d = force_body / f
    dd = np.outer(d, d)
    return f * f * (rel_sigma**2 * dd + misalignment_rad**2 * (I3 - dd))


def gravity_gradient_matrix(t: float, mean_motion: float, orbit_epoch: float = 0.0) -> np.ndarray:
    """G(t) = n² (3 R̂ R̂ᵀ − I), R̂(t) = cos(n t') ẑ + sin(n t') x̂: a_gg = G r (primary frame)."""
    ang = mean_motion * (t - orbit_epoch)
    r_hat = np.array([math.sin(ang), 0.0, math.cos(ang)])
    return mean_motion**2 * (3.0 * np.outer(r_hat, r_hat) - I3)


def discretize(h: float, g: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Φ (6×6) and Γ (6×3, response to a constant acceleration) of ṙ = v, v̇ = G r + a over h."""
    phi = np.eye(6)
    gam = np.zeros((6, 3))
    if g is None:
        phi[:3, 3:] = h * I3
        gam[:3] = 0.5 * h * h * I3
        gam[3:] = h * I3
        return phi, gam
    g2 = g @ g
    cm = I3 + g * (h**2 / 2) + g2 * (h**4 / 24)
    sm = h * I3 + g * (h**3 / 6) + g2 * (h**5 / 120)
    phi[:3, :3] = cm
    phi[:3, 3:] = sm
    phi[3:, :3] = g @ sm
    phi[3:, 3:] = cm
    gam[:3] = (h**2 / 2) * I3 + g * (h**4 / 24) + g2 * (h**6 / 720)
    gam[3:] = sm
    return phi, gam


@dataclass
class PropesResult:
    x: np.ndarray  # (6,) state at t_b
    phi: np.ndarray  # (6, 6) transition t_a → t_b
    sens: list[np.ndarray]  # per firing: (6, 3) effect of its force error on the state at t_b
    mass: float  # estimated mass at t_b
    fuel_used: float


def propagate(
    x: np.ndarray,
    t_a: float,
    t_b: float,
    firings: Sequence[Firing],
    rot: np.ndarray | None,
    mass: float,
    fuel_per_impulse: float,
    min_mass: float = 0.0,
    mean_motion: float | None = None,
    orbit_epoch: float = 0.0,
    force_scale: Sequence[float] | None = None,
) -> PropesResult:
    """Propagate the state from t_a to t_b integrating every firing segment overlapping [t_a, t_b].

    ``rot`` = A_cᵀ (primary-from-body) from the latest IMU attitude, or None if unknown (then the firings
    contribute no mean acceleration; their uncertainty is carried in primary axes). ``mean_motion`` None
    disables the gravity gradient. ``force_scale`` (per firing, default 1) lets a truth model apply the actual
    per-firing magnitude factors 1 + ε with the same integrator.
    """
    x = np.array(x, dtype=float)
    phi_tot = np.eye(6)
    sens = [np.zeros((6, 3)) for _ in firings]
    scale = np.ones(len(firings)) if force_scale is None else np.asarray(force_scale, dtype=float)
    eps = 1e-12
    cuts = {t_a, t_b}
    for f in firings:
        for s in (f.t_start, f.t_end):
            if t_a < s < t_b:
                cuts.add(s)
    times = sorted(cuts)
    m = float(mass)
    fuel = 0.0
    for s0, s1 in zip(times[:-1], times[1:], strict=True):
        h = s1 - s0
        if h <= 0.0:
            continue
        active = [i for i, f in enumerate(firings) if f.t_start <= s0 + eps and f.t_end >= s1 - eps]
        flow = fuel_per_impulse * sum(scale[i] * firings[i].magnitude for i in active)
        m_mid = max(m - 0.5 * flow * h, min_mass, 1e-9)
        g = None if mean_motion is None else gravity_gradient_matrix(0.5 * (s0 + s1), mean_motion, orbit_epoch)
        phi, gam = discretize(h, g)
        f_known = np.zeros(3)
        for i in active:
            if firings[i].attitude_known and rot is not None:
                f_known += scale[i] * firings[i].force_body
        a = (rot @ f_known if rot is not None else f_known) / m_mid
        x = phi @ x + gam @ a
        for i in range(len(firings)):
            sens[i] = phi @ sens[i]
        for i in active:
            r_i = rot if (firings[i].attitude_known and rot is not None) else I3
            sens[i] += gam @ r_i / m_mid
        phi_tot = phi @ phi_tot
        fuel += flow * h
        m = max(m - flow * h, min_mass)
    return PropesResult(x=x, phi=phi_tot, sens=sens, mass=m, fuel_used=fuel)
