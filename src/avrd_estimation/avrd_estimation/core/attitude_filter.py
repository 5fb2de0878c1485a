"""Target-attitude filter: INCRPA (eq [19]-[29]), XFORM ("4D1"), and the stage the nodes call.

The update is the report's EKF linearised in the *estimated target body frame* (§V.B.3):

1. P* = X(T)ᵀ P X(T) with X(T) = blockdiag(T, I₃), T = T(q̂) of eq [22] (eq [21], XFORM);
2. q' = Tᵀ q_meas = q̂* ⊙ q_meas (eq [25]), innovation ν = sign(q'₄) q'₁…₃ (the sign trick: q ≡ −q);
3. K = P* Gᵀ (R₃ + G P* Gᵀ)⁻¹ with G = [I₃ 0] applied by slicing (eq [23], [24]);
4. x* = [0,0,0,1, L̂] + K ν (eq [26]); P* ← (I − KG) P* (eq [27], in Joseph form for symmetry/PSD);
5. q̂ ← T q*, P ← X(T) P* X(T)ᵀ (eq [28], [29]).

Choices where the seed is unclear (docs/seed-digest.md §4.3, §9):

* **R 4×4 vs G 3×7**: G has three rows, so only the upper-left 3×3 of the reported R (eq [19]) is used: it is the
  covariance of the vector part of the measurement error quaternion in target axes. R₄₄ = v/100 says the scalar
  part is nearly exact, which is the unit-norm constraint; it has no row of G to act on, so it is dropped.
* **The cube in eq [20]**: R comes from the vision stage (NavMeasurement.attitude_cov); the formula with
  r³ is :func:`avrd_common.noise_models.attitude_cov`.
* **Renormalisation after the update** (not stated in the seed): q* is rebuilt as [v, +√(1 − |v|²)] with v = x*₁…₃
  (the same reconstruction MPROVE uses for its 3-element error quaternion). Dividing x* by its norm instead would
  shrink a large first correction (a 90° innovation against the uninformative PA = 10 becomes 70°); for small
  corrections the two agree to first order. Beyond |v| > 0.995 it falls back to x*/|x*|. **Covariance**: the
  same map is applied to P* to first order, P* ← N P* Nᵀ with N = ∂q*/∂x* = [[I₃, 0], [−vᵀ/q*₄, 0]] (block-diag
  with I₃ for L), which removes the unobservable norm direction; a tiny variance ``norm_variance_floor`` is put
  back along q* so P stays positive definite (Q re-inflates it at the next propagation anyway).
* **Gate**: the report has none for this filter; an optional χ² gate is available (off by default).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy import linalg

from avrd_common import quaternion as qt
from avrd_common.stats import chi2_ppf
from avrd_common.types import AttitudeEstimate, NavMeasurement, ThrusterCommand

from ..config import AttitudeFilterConfig
from . import attitude_dynamics as dyn
from .filter_base import FilterStage
from .validation import check_spd, check_unit_quaternion

_REBUILD_LIMIT = 0.995


def xform(p: np.ndarray, t: np.ndarray, inverse: bool = False) -> np.ndarray:
    """XFORM: P* = X(T)ᵀ P X(T) (eq [21]) or, with ``inverse``, P = X(T) P* X(T)ᵀ (eq [29])."""
    x = np.eye(7)
    x[:4, :4] = t
    out = x @ p @ x.T if inverse else x.T @ p @ x
    return 0.5 * (out + out.T)


def _renormalise(xs_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit q* from the updated body-frame quaternion and the 4×4 Jacobian N of that map."""
    v = xs_q[:3]
    nv = qt.norm(v)
    if nv <= _REBUILD_LIMIT:
        q4 = math.sqrt(1.0 - nv * nv)
        n = np.zeros((4, 4))
        n[:3, :3] = np.eye(3)
        n[3, :3] = -v / q4
        return np.append(v, q4), n
    norm = qt.norm(xs_q)
    q = xs_q / norm
    return q, (np.eye(4) - np.outer(q, q)) / norm


def incrpa(
    x: np.ndarray, p: np.ndarray, q_meas: ArrayLike, r: np.ndarray, norm_floor: float = 1e-10
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """INCRPA: one attitude measurement update. Returns (x, P, NIS, innovation ν); inputs are not modified.

    ``r`` is the 4×4 of eq [19] or its 3×3 vector block. Raises ``np.linalg.LinAlgError`` if the innovation
    covariance is not positive definite (the stage turns that into a refusal).
    """
    q_hat = qt.normalize(x[:4])
    t = qt.tmat(q_hat)  # [22]
    ps = xform(p, t)  # [21]
    q_prime = t.T @ qt.normalize(q_meas)  # [25]
    s = 1.0 if q_prime[3] >= 0.0 else -1.0
    nu = s * q_prime[:3]  # predicted error quaternion is the identity
    r3 = np.asarray(r, dtype=float)[:3, :3]
    s_mat = r3 + ps[:3, :3]
    cho = linalg.cho_factor(s_mat)
    k = linalg.cho_solve(cho, ps[:3, :]).T  # [23]: P* Gᵀ S⁻¹ (7×3)
    nis = float(nu @ linalg.cho_solve(cho, nu))
    xs = np.concatenate([qt.IDENTITY, x[4:]]) + k @ nu  # [26]
    ikg = np.eye(7)
    ikg[:, :3] -= k
    ps = ikg @ ps @ ikg.T + k @ r3 @ k.T  # [27], Joseph form
    qs, n = _renormalise(xs[:4])
    m = np.eye(7)
    m[:4, :4] = n
    ps = m @ ps @ m.T
    ps[:4, :4] += norm_floor * np.outer(qs, qs)
    x_new = np.concatenate([t @ qs, xs[4:]])  # [28]
    return x_new, xform(ps, t, inverse=True), nis, nu  # [29]


def attitude_error(
    state: ArrayLike, cov: np.ndarray, q_true: ArrayLike, l_true: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Estimation error in the filter's own update coordinates, for NEES: (e (6,), P (6×6)).

    e = [vector part of q̂* ⊙ q_true (scalar made ≥ 0), L_true − L̂]; P is the matching block of X(T)ᵀ P X(T).
    The fourth quaternion direction (the norm) carries no attitude information and is left out.
    """
    state = np.asarray(state, dtype=float)
    q_hat = qt.normalize(state[:4])
    t = qt.tmat(q_hat)
    d = qt.canonical(t.T @ qt.normalize(q_true))
    e = np.concatenate([d[:3], np.asarray(l_true, dtype=float) - state[4:]])
    idx = [0, 1, 2, 4, 5, 6]
    ps = xform(np.asarray(cov, dtype=float), t)
    return e, ps[np.ix_(idx, idx)]


class AttitudeFilterStage(FilterStage[AttitudeEstimate]):
    """The attitude-filter stage: INCRPA at each measurement epoch, PRPESA to the next (DOCK steps 13, 19).

    ``rejected_total`` counts refused inputs (bad measurement content or stamp, bad ``next_epoch``, gated
    innovations). A refused input never changes the state.
    """

    estimate_type = AttitudeEstimate

    def __init__(self, config: AttitudeFilterConfig, t0: float | None = None) -> None:
        self.config = config
        self._inertia_inv = np.diag(1.0 / np.asarray(config.inertia_diag, dtype=float))
        self._q = np.asarray(config.q_diag, dtype=float)
        self._gate = chi2_ppf(config.gate_probability, 3)
        super().__init__(config.epoch_tolerance_s, t0, config.recovery_after, config.recovery_probability)

    def _reset_state(self) -> None:
        self._used = 0
        self._x = np.asarray(self.config.initial_state, dtype=float).copy()
        self._x[:4] = qt.normalize(self._x[:4])
        self._p = np.diag(np.asarray(self.config.initial_cov_diag, dtype=float))

    # --- read-only views -------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        return self._x.copy()

    @property
    def cov(self) -> np.ndarray:
        return self._p.copy()

    def _state_and_cov(self) -> tuple[np.ndarray, np.ndarray]:
        return self._x.copy(), self._p.copy()

    # --- the two equations -----------------------------------------------------------------
    def update(self, meas: NavMeasurement) -> AttitudeEstimate:
        """INCRPA at ``meas.t`` (== the filter epoch), or dead reckoning if the measurement is invalid."""
        cfg = self.config
        refused = self._admit(meas)
        if refused is not None:
            return refused
        if not getattr(meas, "valid", False):
            return self._dead_reckoning(meas)
        reason = check_unit_quaternion(meas.target_attitude, cfg.quaternion_norm_tolerance, "target_attitude")
        if not reason:
            try:
                r = np.asarray(getattr(meas, "attitude_cov", None), dtype=float)
            except (TypeError, ValueError):
                r = np.full((4, 4), np.nan)
            reason = check_spd(r, 3 if r.shape == (3, 3) else 4, "attitude_cov")
        if reason:
            return self._refuse(meas, reason)
        try:
            x, p, nis, _ = incrpa(self._x, self._p, meas.target_attitude, r, cfg.norm_variance_floor)
        except (np.linalg.LinAlgError, ValueError) as exc:
            return self._refuse(meas, f"update failed ({exc})")
        if not (np.isfinite(x).all() and np.isfinite(p).all()):
            return self._refuse(meas, "update produced non-finite values")
        if cfg.gate_enabled and nis > self._gate:
            if self._gated(self._innovation_vector(meas.target_attitude), r[:3, :3]):
                return self._estimate(self._cycle_of(meas), False, nis,
                                      f"recovered: attitude re-initialised from {self._rejections.needed} consistent "
                                      f"gated measurements (last NIS {nis:.3g})")
            return self._refuse(meas, f"gate (NIS {nis:.3g} > {self._gate:.3g})", nis)
        self._x, self._p = x, p
        self._used += 1
        self._accepted()
        return self._estimate(self._cycle_of(meas), True, nis, "")

    def _innovation_vector(self, q_meas: np.ndarray) -> np.ndarray:
        """ν = sign(q'₄) q'₁…₃ of eq [25]-[26], q' = q̂* ⊙ q_meas: the body-frame error quaternion's vector part.

        Recorded in the frame of the estimate at its epoch; between consecutive rejections the estimate is only
        propagated, so their innovations are comparable (an offset plus a drift of the error quaternion).
        """
        q_prime = qt.tmat(qt.normalize(self._x[:4])).T @ qt.normalize(q_meas)
        return (1.0 if q_prime[3] >= 0.0 else -1.0) * q_prime[:3]

    def _recover(self, offset: np.ndarray, offset_cov: np.ndarray, drift: np.ndarray, drift_cov: np.ndarray) -> None:
        """Lock-out recovery: q ← q̂ ⊙ [a, √(1 − |a|²)] (a: the fitted error quaternion at this epoch) with the latest
        measurement's R on its vector part; L kept, its covariance inflated by the drift the fit found
        (ω error ≈ 2 ȧ, so δL ≈ I A(q)ᵀ 2ȧ) and the cross terms dropped."""
        r_latest = self._rejections.r[-1]
        a = offset if float(offset @ offset) < 1.0 else offset / (1.0 + 1e-9) / np.linalg.norm(offset)
        q_hat = qt.normalize(self._x[:4])
        self._x[:4] = qt.normalize(qt.qmul(q_hat, np.append(a, np.sqrt(max(1.0 - float(a @ a), 0.0)))))
        tm = qt.tmat(self._x[:4])
        p = self._p.copy()
        p[:4, :] = 0.0
        p[:, :4] = 0.0
        body = np.zeros((4, 4))
        body[:3, :3] = r_latest
        body[3, 3] = 1e-8
        p[:4, :4] = tm @ body @ tm.T
        inertia = np.asarray(self.config.inertia_diag, dtype=float)
        jl = qt.dcm(self._x[:4]).T @ np.diag(2.0 * inertia)  # δL per unit drift of the error vector
        p[4:, 4:] = self._p[4:, 4:] + jl @ (drift_cov + np.outer(drift, drift)) @ jl.T
        self._p = 0.5 * (p + p.T)
        self._used = 0  # converged again only after fresh updates

    def _converged(self) -> bool:
        """Valid = at least ``valid_after_updates`` updates used and the attitude 1σ (largest axis) below
        ``valid_sigma_deg``: before that the state is the uninformative start, and guidance must not plan on it."""
        if self._used < self.config.valid_after_updates:
            return False
        tm = qt.tmat(qt.normalize(self._x[:4]))
        var = np.linalg.eigvalsh(4.0 * (tm.T @ self._p[:4, :4] @ tm)[:3, :3])  # rotation vector = 2 × vector part
        return bool(np.sqrt(max(float(var.max()), 0.0)) <= np.radians(self.config.valid_sigma_deg))

    def propagate(self, command: ThrusterCommand, next_epoch: float) -> None:
        """PRPESA to ``next_epoch`` (the target is torque-free: the command is not needed)."""
        te = self._next_epoch(next_epoch)
        if te is None:
            return
        x, p = dyn.prpesa(
            self._x, self._p, te - self.epoch, self._inertia_inv, self._q, self.config.max_step_s, self.config.rk2_form
        )
        if np.isfinite(x).all() and np.isfinite(p).all():
            self._x, self._p = x, p
        else:  # cannot happen with finite inputs; keep the state and say so
            self._rejected += 1
            self._add_note("propagation produced non-finite values; state kept")
        self._moved_to(te)
