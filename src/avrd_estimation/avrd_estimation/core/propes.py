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
* **The chase turns while it fires** (``AttitudeTrack``): the firings start 0.63 s after the epoch's IMU sample
  and last up to 1.23 s while attitude control turns the chase (1.5–2.7 deg/s close in), so one attitude for
  the whole interval misdirects the thrust by several degrees. The track starts from the IMU's attitude q₀ and
  body rate ω₀ at the epoch and integrates ω̇ = I(m)⁻¹ τ(t), τ the commanded torque of the firings on at t
  (gyroscopic ω × Iω neglected: < 1e-4 of the thruster torques at these rates), piecewise exactly in ω (τ is
  constant between switch times) and by the midpoint rotation exp(½(ω_a + ω_b)h) in attitude; each piece's
  thrust uses the attitude at its mid-time. The attitude is then uncertain by the IMU's attitude noise σ_q and
  by its rate noise σ_ω integrated over the lead time τ = t − t_epoch, σ_θ²(τ) = σ_q² + σ_ω² τ² per axis; a force
  F along d applied with a small isotropic attitude error δθ errs by δθ × F, of covariance F² σ_θ² (I − d dᵀ):
  the cross-axis term each firing's error covariance gets, at the firing's mid-time (:func:`firing_error_cov`).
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

from avrd_common import quaternion as qt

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
    torque_body: np.ndarray | None = None  # (3,) N·m, body axes (the attitude track)


def firing_error_cov(force_body: np.ndarray, rel_sigma: float, misalignment_rad: float,
                     attitude_sigma_rad: float = 0.0) -> np.ndarray:
    """F² [σ² d dᵀ + (σ_mis² + σ_θ²) (I − d dᵀ)]: covariance of one firing's constant force error, body axes.

    σ_mis: the thruster's own direction error; σ_θ: the chase attitude's uncertainty while it fires.
    """
    f = qt.norm(force_body)
    if f == 0.0:
        return np.zeros((3, 3))
    d = force_body / f
    dd = np.outer(d, d)
    return f * f * (rel_sigma**2 * dd + (misalignment_rad**2 + attitude_sigma_rad**2) * (I3 - dd))


def attitude_sigma(lead_time_s: float, attitude_sigma_rad: float, rate_sigma_rad_s: float) -> float:
    """σ_θ(τ) = √(σ_q² + σ_ω² τ²): the chase attitude's 1σ per axis τ s after the IMU sample."""
    return math.sqrt(attitude_sigma_rad**2 + (rate_sigma_rad_s * max(lead_time_s, 0.0)) ** 2)


class AttitudeTrack:
    """The chase attitude over an interval, from the IMU at the epoch and the commanded torques (module docstring)."""

    def __init__(self, t0: float, q0: np.ndarray, rate0: np.ndarray, inertia_diag: np.ndarray,
                 firings: Sequence[Firing], t_end: float) -> None:
        self.t0 = float(t0)
        inv_i = 1.0 / np.asarray(inertia_diag, dtype=float)
        cuts = sorted({self.t0, float(t_end)} | {s for f in firings for s in (f.t_start, f.t_end)
                                                  if self.t0 < s < t_end})
        self._knots: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []  # (t, q, ω, α) at each knot
        q = qt.normalize(q0)
        w = np.asarray(rate0, dtype=float).copy()
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            tau = np.zeros(3)
            for f in firings:
                if f.torque_body is not None and f.t_start <= a + 1e-12 and f.t_end >= b - 1e-12:
                    tau = tau + f.torque_body
            alpha = inv_i * tau
            self._knots.append((a, q, w, alpha))
            w_b = w + alpha * (b - a)
            q = np.array(qt.normalize_floats(qt.integrate_body_rate_floats(q, 0.5 * (w + w_b), b - a)))
            w = w_b
        self._knots.append((cuts[-1], q, w, np.zeros(3)))

    def attitude(self, t: float) -> np.ndarray:
        """q(t), t within the interval (held beyond its ends)."""
        return np.array(self._attitude_floats(t))

    def _attitude_floats(self, t: float) -> list[float]:
        """:meth:`attitude` as four floats (the same arithmetic: quaternion.integrate_body_rate_floats)."""
        k = max(i for i, kn in enumerate(self._knots) if kn[0] <= t + 1e-12) if t >= self.t0 else 0
        ta, q, w, alpha = self._knots[k]
        h = max(t - ta, 0.0) if k < len(self._knots) - 1 else 0.0
        return qt.normalize_floats(qt.integrate_body_rate_floats(q, w + 0.5 * alpha * h, h))

    def rotation(self, t: float) -> np.ndarray:
        """A_cᵀ(t): primary-from-body."""
        return qt.dcm_of(*self._attitude_floats(t)).T


def gravity_gradient_matrix(t: float, mean_motion: float, orbit_epoch: float = 0.0) -> np.ndarray:
    """G(t) = n² (3 R̂ R̂ᵀ − I), R̂(t) = cos(n t') ẑ + sin(n t') x̂: a_gg = G r (primary frame)."""
    ang = mean_motion * (t - orbit_epoch)
    r_hat = (math.sin(ang), 0.0, math.cos(ang))
    n2 = mean_motion**2
    # n² (3 (r̂ r̂ᵀ)_ij − δ_ij) element by element: numpy's outer product, scaling and difference are elementwise, so
    # floats give the same bits (signed zeros included) without five temporary arrays (≈ 4 pieces a cycle)
    return np.array([[n2 * (3.0 * (ri * rj) - (1.0 if i == j else 0.0)) for j, rj in enumerate(r_hat)]
                     for i, ri in enumerate(r_hat)])


def discretize(h: float, g: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Φ (6×6) and Γ (6×3, response to a constant acceleration) of ṙ = v, v̇ = G r + a over h."""
    if g is None:
        phi = np.eye(6)
        gam = np.zeros((6, 3))
        phi[:3, 3:] = h * I3
        gam[:3] = 0.5 * h * h * I3
        gam[3:] = h * I3
        return phi, gam
    # C = I + G h²/2 + G² h⁴/24, S = h I + G h³/6 + G² h⁵/120, ∫S = I h²/2 + G h⁴/24 + G² h⁶/720, element by element
    # on floats (the array expressions are elementwise: the same bits); the products G G and G S stay numpy's
    c2, c3, c4, c5, c6 = h**2 / 2, h**3 / 6, h**4 / 24, h**5 / 120, h**6 / 720
    gl, g2l = g.tolist(), (g @ g).tolist()
    eye = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    cm = [[e + a * c2 + b * c4 for e, a, b in zip(er, gr, g2r, strict=True)]
          for er, gr, g2r in zip(eye, gl, g2l, strict=True)]
    sm = [[h * e + a * c3 + b * c5 for e, a, b in zip(er, gr, g2r, strict=True)]
          for er, gr, g2r in zip(eye, gl, g2l, strict=True)]
    gs = (g @ np.array(sm)).tolist()
    top = [[c2 * e + a * c4 + b * c6 for e, a, b in zip(er, gr, g2r, strict=True)]
           for er, gr, g2r in zip(eye, gl, g2l, strict=True)]
    phi = np.array([cm[0] + sm[0], cm[1] + sm[1], cm[2] + sm[2], gs[0] + cm[0], gs[1] + cm[1], gs[2] + cm[2]])
    return phi, np.array(top + sm)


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
    rot: np.ndarray | AttitudeTrack | None,
    mass: float,
    fuel_per_impulse: float,
    min_mass: float = 0.0,
    mean_motion: float | None = None,
    orbit_epoch: float = 0.0,
    force_scale: Sequence[float] | None = None,
) -> PropesResult:
    """Propagate the state from t_a to t_b integrating every firing segment overlapping [t_a, t_b].

    ``rot`` = A_cᵀ (primary-from-body) from the latest IMU attitude, an :class:`AttitudeTrack` (the attitude
    at each piece's mid-time), or None if unknown (then the firings contribute no mean acceleration; their
    uncertainty is carried in primary axes). ``mean_motion`` None disables the gravity gradient.
    ``force_scale`` (per firing, default 1) lets a truth model apply the actual per-firing magnitude factors
    1 + ε with the same integrator.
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
        r_piece = rot.rotation(0.5 * (s0 + s1)) if isinstance(rot, AttitudeTrack) else rot
        f_known = np.zeros(3)
        for i in active:
            if firings[i].attitude_known and r_piece is not None:
                f_known += scale[i] * firings[i].force_body
        a = (r_piece @ f_known if r_piece is not None else f_known) / m_mid
        x = phi @ x + gam @ a
        for i in range(len(firings)):
            sens[i] = phi @ sens[i]
        for i in active:
            r_i = r_piece if (firings[i].attitude_known and r_piece is not None) else I3
            sens[i] += gam @ r_i / m_mid
        phi_tot = phi @ phi_tot
        fuel += flow * h
        m = max(m - flow * h, min_mass)
    return PropesResult(x=x, phi=phi_tot, sens=sens, mass=m, fuel_used=fuel)
