"""Thruster fault detection and isolation (FDI) from the IMU: is each torque-producing thruster doing what it is told?

The report has no fault-detection step (its SELECT/TABLE2 keeps commanding a dead thruster; MCR-84-502 is silent on
failures). This is a project addition (issue 12 §1), and guidance learns of a failure only through its effects: the
chase's angular momentum between two IMU samples changes by exactly the torque impulses of the thrusters that fired
(the truth has no external torque: STPRIM integrates L̇ = A(q)ᵀ τ_body only, avrd_sim/core/chase.py), so

    y = A(q₂)ᵀ I ω₂ − A(q₁)ᵀ I ω₁ = Σ_j e_j · A(q_j)ᵀ τ_j · on_j + noise

with ω, q the IMU's rate and attitude at the two measurement epochs, I = I(m) from guidance's own mass
bookkeeping, τ_j thruster j's body torque (the layout's torque matrix), on_j its on-time inside the window and
q_j the attitude at the middle of that on-time (q₁ carried with the mean IMU rate). The momentum form (rather than
Δω = I⁻¹ Σ τ_j T_j) keeps the gyroscopic term ω × Iω out of the residual exactly. e_j is thruster j's
*effectiveness*: 1 healthy, 0 stuck off.

Timing (DOCK: command change t₀ + 0.7333 s, measurement epoch t₀ + 0.1 s; a firing lasts up to one interval): a
command's firing starts after its cycle's epoch and may run past the next one, so the window between the epochs of
cycles k−1 and k holds the tail of command k−2 and the head of command k−1. Both are modelled exactly: on_j is the
overlap of each recorded command's [t, t + d_j] with the window. Only windows whose every firing has been
commanded (both ends are real IMU samples, consecutive and fresh) are used, so nothing is counted before it
completes.

Estimation: weighted, accumulated least squares with a weak prior e ~ N(1, PRIOR_SIGMA²) per thruster (so an
unexcited or never-separated thruster stays near 1 with a large σ and is never declared) and exponential
forgetting of the data (``FORGETTING`` per window: a memory of ~20 cycles ≈ 25 s, so a failure that starts late
is not diluted by the healthy history). Each window's residual covariance is

    C = σ_ω² (A₁ᵀ I² A₁ + A₂ᵀ I² A₂) + σ_θ² (|L₁|² + |L₂|²) 1 + σ_e² Σ_j m_j m_jᵀ,

the IMU rate noise at both ends, the IMU attitude noise turning L, and each firing's magnitude error (the truth
draws 1 + ε, ε ~ N(0, 3 %), per firing) plus a 2 % model allowance (σ_e = 3.6 %) on each column m_j.

Thresholds (the scenario's IMU: σ_ω = 0.001 deg/s, σ_θ = 0.01 deg per axis, ``imu.*``; guidance's copy is
``RATE_NOISE_DEG_S`` / ``ATTITUDE_NOISE_DEG``): with I ≈ 1300 kg·m², the momentum noise of one window is
√2 σ_ω I ≈ 0.03 N·m·s against 1.2 N·m·s for the shortest pulse (10 ms × 160 N × 0.75 m): one minimum pulse
measures e to σ ≈ 0.03, one 0.1 s pulse to ≈ 0.04 (the 3 % thrust error then dominates). Thruster j is declared
failed when

* its posterior σ_j < ``SIGMA_MAX`` = 0.1 (excited enough *and* separated from the thrusters it fires with: the
  roll couples 10+11 and 12+13 always fire in equal pairs and never separate in fault-free flight, σ ≈ 0.7), and
* ê_j < ``E_FAIL`` = 0.3 (a healthy thruster sits at 1 ± 0.04; a −50 % ``thrust_bias`` on every firing, 0.5, is a
  weak thruster, not a dead one) and (1 − ê_j) > ``K_SIGMA`` σ_j with ``K_SIGMA`` = 7,

for ``PERSIST`` = 2 consecutive windows, none of the last ``HOLDOFF`` = 20 windows showing an uncommanded torque.
A healthy thruster needs a > 17σ excursion (0.7/0.04): never in the
fault-free Monte Carlo (test/guidance/test_thruster_fdi.py; /tmp/notes/12-fdi.md). Declarations latch (a stuck-off
valve does not recover) and the declared thruster is dropped from the regression (it is never commanded again).

Stuck on: a stuck-on thruster adds a torque nothing commanded, and the thrusters guidance fires against it then
look weak; a stuck-off explanation cannot produce it (a dead thruster only takes torque away, and a counter-firing
gives at most the stuck thruster's torque for part of the window). So each window's residual under "all healthy"
is fitted by deficits only (δ_j ∈ [0, 1] of each fired column, bounded least squares); a whitened misfit above
``EXCESS_CHI2`` = 30 (χ²₃, P ≈ 10⁻⁶ from noise) marks an uncommanded torque: that window and the next ``HOLDOFF``
= 20 are left out of the regression and no declaration is made (``anomalies`` counts them). When guidance fights
the stuck thruster with whole-window pulses, a window alone cannot tell "2 stuck on" from "its counter, 3, dead";
across windows the fit then shows an effectiveness no thruster has (ê_j > 1 + ``E_EXCESS`` = 1.3 by more than
7σ, against 1 ± 0.04 healthy): the same restart (data forgotten, hold-off). The stuck-on thruster
itself is not isolated (2 and 5, say, give the same torque: only the translation tells them apart).

Not covered: the axial thrusters 1 and 14 give no torque and are not isolated by this test (their failure shows only
in the translation, through the position filter's innovations); the roll-couple thrusters are detected only as a
couple (see above), not isolated.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.constants import N_THRUSTERS
from avrd_common.geometry import ThrusterLayout
from avrd_common.types import ImuSample, ThrusterCommand

RATE_NOISE_DEG_S = 0.001
"""Guidance's model of the IMU rate noise, 1σ per axis (the scenario's ``imu.rate_noise_deg_s`` default)."""
ATTITUDE_NOISE_DEG = 0.01
"""Guidance's model of the IMU attitude noise, 1σ per axis (the scenario's ``imu.attitude_noise_deg`` default)."""
THRUST_SIGMA = 0.036
"""Relative error per column: the 3 % per-firing magnitude error and a 2 % model allowance, in quadrature."""
PRIOR_SIGMA = 1.0
"""Prior 1σ of each effectiveness around 1 (weak: one minimum pulse outweighs it 1000×)."""
FORGETTING = 0.95
"""Per-window weight of the past data (memory ≈ 1/(1 − λ) = 20 windows ≈ 25 s)."""
SIGMA_MAX = 0.1
E_FAIL = 0.3
K_SIGMA = 7.0
PERSIST = 2
EXCESS_CHI2 = 30.0
"""Whitened χ² (3 axes) of a window's torque that deficits cannot explain: an uncommanded torque (P ≈ 1e-6 noise)."""
HOLDOFF = 20
"""Windows without regression and declarations after an uncommanded torque (the forgetting memory)."""
E_EXCESS = 0.3
"""An effectiveness above 1 + this (and 7σ) is an uncommanded torque fitted to the thrusters, not a thruster."""
_I3 = np.eye(3)


def torque_thrusters(layout: ThrusterLayout) -> np.ndarray:
    """0-based indices of the thrusters that produce a torque (2–13 in the project layout; 1 and 14 do not)."""
    return np.flatnonzero(np.linalg.norm(layout.torque_matrix, axis=0) > 1e-9)


def on_times(commands: Sequence[ThrusterCommand], t1: float, t2: float) -> tuple[np.ndarray, np.ndarray]:
    """(on-time (14,) s, mean time (14,) of that on-time) of the commanded firings inside [t1, t2].

    Each command fires thruster j over [t, t + d_j]; overlapping commands cannot occur (d ≤ one interval), but
    their overlaps with the window are summed all the same. The mean time is t1 where a thruster did not fire.
    """
    on = np.zeros(N_THRUSTERS)
    moment = np.zeros(N_THRUSTERS)
    for cmd in commands:
        d = np.asarray(cmd.durations, dtype=float)
        t = float(cmd.t)
        if math.isfinite(t) and t + float(d.max()) < t1:
            # over before the window (finite, every end < t1): each overlap is max(negative, 0) = +0.0, which adds
            # nothing to ``on`` or ``moment``; skipped (half the kept commands are)
            continue
        start = max(t, t1)  # the same for every thruster: a scalar, broadcast as the array of it was
        end = np.minimum(t + d, t2)
        dt = np.clip(end - start, 0.0, None)
        on += dt
        moment += dt * 0.5 * (start + end)
    mid = np.where(on > 0.0, moment / np.where(on > 0.0, on, 1.0), t1)
    return on, mid


@dataclass
class FdiState:
    """What the FDI says after a window (for the guidance status and the tests)."""

    effectiveness: np.ndarray  # (14,) posterior mean (1 for the thrusters not estimated)
    sigma: np.ndarray  # (14,) posterior 1σ (inf for the thrusters not estimated)
    failed: tuple[int, ...]  # declared failed, thruster numbers (1-based), in declaration order


class ThrusterFdi:
    """Accumulated weighted least squares of each torque thruster's effectiveness; one :meth:`observe` per cycle."""

    def __init__(self, layout: ThrusterLayout, rate_noise_deg_s: float = RATE_NOISE_DEG_S,
                 attitude_noise_deg: float = ATTITUDE_NOISE_DEG) -> None:
        self.layout = layout
        self._tau = np.asarray(layout.torque_matrix, dtype=float)
        self._idx = torque_thrusters(layout)
        self._idx_list: list[int] = self._idx.tolist()
        n = self._idx.size
        self._prior_info = 1.0 / PRIOR_SIGMA ** 2 * np.eye(n)  # lam0 · I and lam0 · 1 of the posterior, built once
        self._prior_rhs = 1.0 / PRIOR_SIGMA ** 2 * np.ones(n)
        self._all_live = np.ones(n, dtype=bool)
        self._sr = float(np.radians(rate_noise_deg_s))
        self._sa = float(np.radians(attitude_noise_deg))
        self.reset()

    def reset(self) -> None:
        n = self._idx.size
        self._info = np.zeros((n, n))
        self._rhs = np.zeros(n)
        self._prev: tuple[ImuSample, np.ndarray] | None = None  # (sample, inertia diag) of the last epoch
        self._commands: list[ThrusterCommand] = []
        self._streak = np.zeros(N_THRUSTERS, dtype=int)
        self._failed: list[int] = []  # 0-based
        self._mean = np.ones(n)
        self._sig = np.full(n, PRIOR_SIGMA)
        self._holdoff = 0  # windows left without regression or declaration after an uncommanded torque
        self.anomalies = 0  # windows that showed an uncommanded torque (a stuck-on thruster, or unmodelled)

    # --- inputs -------------------------------------------------------------------------------------------
    def command(self, cmd: ThrusterCommand) -> None:
        """Record a command guidance issued (keeps the last few: a window needs at most the two before it)."""
        self._commands.append(cmd)
        del self._commands[:-4]

    def observe(self, imu: ImuSample | None, mass: float) -> None:
        """Take the IMU sample of a new measurement epoch (before this cycle's command is issued)."""
        if imu is None:
            self._prev = None
            return
        w2 = np.asarray(imu.rate_body, dtype=float)
        q2 = np.asarray(imu.attitude, dtype=float)
        if w2.shape != (3,) or q2.shape != (4,) or not (np.all(np.isfinite(w2)) and np.all(np.isfinite(q2))) \
                or qt.norm(q2) == 0.0 or not np.isfinite(imu.t) or not np.isfinite(mass):
            self._prev = None
            return
        inertia = rb.chase_inertia_diag(mass)
        prev, self._prev = self._prev, (imu, inertia)
        if prev is None or not imu.t > prev[0].t:
            return
        self._update(prev[0], prev[1], imu, inertia)

    # --- the regression -----------------------------------------------------------------------------------
    def _update(self, s1: ImuSample, i1: np.ndarray, s2: ImuSample, i2: np.ndarray) -> None:
        t1, t2 = float(s1.t), float(s2.t)
        q1, q2 = qt.normalize(s1.attitude), qt.normalize(s2.attitude)
        w1, w2 = np.asarray(s1.rate_body, dtype=float), np.asarray(s2.rate_body, dtype=float)
        a1, a2 = qt.dcm(q1), qt.dcm(q2)
        l1, l2 = a1.T @ (i1 * w1), a2.T @ (i2 * w2)
        on_a, mid_a = on_times(self._commands, t1, t2)
        on, mid = on_a.tolist(), mid_a.tolist()
        cols = np.zeros((3, self._idx.size))
        w_mean = 0.5 * (w1 + w2)
        rotations: dict[float, np.ndarray] = {}  # A(q_j) by lead time: thrusters fired together share theirs
        for k, j in enumerate(self._idx_list):
            if on[j] > 0.0 and j not in self._failed:
                lead = mid[j] - t1
                a_j = rotations.get(lead)
                if a_j is None:
                    a_j = rotations[lead] = qt.dcm_of(*qt.integrate_body_rate_floats(q1, w_mean, lead))
                cols[:, k] = a_j.T @ self._tau[:, j] * on[j]
        cov = (self._sr ** 2 * (a1.T @ np.diag(i1 ** 2) @ a1 + a2.T @ np.diag(i2 ** 2) @ a2)
               + self._sa ** 2 * (float(l1 @ l1) + float(l2 @ l2)) * _I3
               + THRUST_SIGMA ** 2 * cols @ cols.T)
        chol = np.linalg.cholesky(cov)
        mw = np.linalg.solve(chol, cols)
        yw = np.linalg.solve(chol, l2 - l1)
        if self._uncommanded(mw, yw):
            self.anomalies += 1
            self._restart()
        if self._holdoff > 0:  # an uncommanded torque now or lately: the window would blame the thrusters fighting it
            self._holdoff -= 1
            self._streak[:] = 0
            return
        self._info = FORGETTING * self._info + mw.T @ mw
        self._rhs = FORGETTING * self._rhs + mw.T @ yw
        post = self._info + self._prior_info
        p = np.linalg.inv(post)
        self._mean = p @ (self._rhs + self._prior_rhs)
        self._sig = np.sqrt(np.clip(np.diag(p), 0.0, None))
        live = np.array([j not in self._failed for j in self._idx_list]) if self._failed else self._all_live
        strong = live & (self._sig < SIGMA_MAX) & (self._mean > 1.0 + E_EXCESS) \
            & (self._mean - 1.0 > K_SIGMA * self._sig)
        if strong.any():  # more torque than any thruster can give: an uncommanded torque has been fitted
            self.anomalies += 1
            self._restart()
            return
        means, sigmas = self._mean.tolist(), self._sig.tolist()
        for k, j in enumerate(self._idx_list):
            if j in self._failed:
                continue
            e, s = means[k], sigmas[k]
            suspect = s < SIGMA_MAX and e < E_FAIL and (1.0 - e) > K_SIGMA * s
            self._streak[j] = self._streak[j] + 1 if suspect else 0
            if self._streak[j] >= PERSIST:
                self._failed.append(j)
                self._drop(k)

    def _restart(self) -> None:
        """After an uncommanded torque: forget the data (it blames the thrusters that fought it) and hold off."""
        self._info[:] = 0.0
        self._rhs[:] = 0.0
        self._mean[:] = 1.0
        self._sig[:] = PRIOR_SIGMA
        self._streak[:] = 0
        self._holdoff = HOLDOFF

    @staticmethod
    def _uncommanded(mw: np.ndarray, yw: np.ndarray) -> bool:
        """Whether the window shows a torque no stuck-off thruster explains: the whitened residual of "all healthy"
        (y − Σ m_j) fitted by deficits only, −Σ δ_j m_j with δ_j ∈ [0, 1], still exceeds ``EXCESS_CHI2``. A dead
        thruster only takes torque away; an uncommanded one (stuck on) adds one, up to a whole window's worth,
        more than its counter-firing (at most the same thrust for part of the window) can cancel."""
        r = yw - mw.sum(axis=1)
        if float(r @ r) <= EXCESS_CHI2:
            return False
        fired = np.flatnonzero(np.any(mw != 0.0, axis=0))
        if fired.size == 0:
            return True
        from scipy.optimize import lsq_linear  # only here, and only once a window looks wrong (allocate._linprog)

        fit = lsq_linear(-mw[:, fired], r, bounds=(0.0, 1.0), method="bvls")
        miss = r + mw[:, fired] @ fit.x
        return float(miss @ miss) > EXCESS_CHI2

    def _drop(self, k: int) -> None:
        """Take a declared thruster out of the regression: its effectiveness is known (0) and it never fires again,
        so the others' estimates are conditioned on e_k = 0."""
        self._info[k, :] = 0.0
        self._info[:, k] = 0.0
        self._rhs[k] = 0.0

    # --- outputs ------------------------------------------------------------------------------------------
    @property
    def failed(self) -> tuple[int, ...]:
        """0-based indices of the thrusters declared failed (for the allocation)."""
        return tuple(self._failed)

    def state(self) -> FdiState:
        e = np.ones(N_THRUSTERS)
        s = np.full(N_THRUSTERS, np.inf)
        e[self._idx], s[self._idx] = self._mean, self._sig
        for j in self._failed:
            e[j], s[j] = 0.0, 0.0
        return FdiState(e, s, tuple(j + 1 for j in self._failed))
