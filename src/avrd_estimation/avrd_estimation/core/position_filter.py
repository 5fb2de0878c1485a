"""Position filter: INCORP (450) with its gate, KALGAN (433), UPDSTA (434), UPDCOV, PROPES (430), and the stage.

State: chase position and velocity in the primary frame (ESTATE(6), P(6,6)); measurement CVPOS (chase position,
primary) with R already rotated into primary by the vision stage (ESTCOV, eq [30]-[33]); G = [I₃ 0].

Choices where the seed is unclear (docs/seed-digest.md §4.4, §9):

* **Gate** ("check for ridiculous value"): the listing tests eᵀ P_rr⁻¹ e ≤ 1.60. Both the number and the matrix are
  replaced: the innovation e = CVPOS − r̂ has covariance S = P_rr + R, not P_rr (R is never small here — at 300 m
  √V1 ≈ 70 m — and once the filter has converged P_rr ≪ R, so a P-only test would reject nearly every good
  measurement and freeze the filter on its own prediction). The threshold is χ²₃(p), p = 0.999 by default (16.27,
  close to the "16.0" the misplaced decimal point suggests). Rejections are counted.
* **UPDCOV** P ← (I − KG)P is computed in Joseph form (same value for the optimal K, stays symmetric PSD).
* **Firing errors as consider states**: while a firing lasts its constant force error e_j (see :mod:`.propes`) is
  carried as a Schmidt–Kalman consider parameter: the filter keeps P_xe and P_ee but never corrects e_j's mean
  (K_e = 0). This is what makes a firing that straddles two intervals correlated across them, at the cost of
  a (6+3m)-square covariance with m ≤ the number of firings in progress (≤ 14 at an epoch).
* **Mass**: m = m0 − AK Σ F t with the commanded on-times (no fuel gauge in the seed), never below ``empty_mass``.
* **Attitude for thrust**: the IMU sample of the latest measurement (valid or not), carried through the interval
  with its body rate and the commanded torques (``rotation_aware``, :class:`propes.AttitudeTrack`), or held
  (the one-attitude model); before any IMU sample the firing direction is unknown: no mean acceleration and an
  isotropic F² per-axis uncertainty.

The auxiliary sensors (issue 13 §2, §3; the report's §III.B: "an auxiliary RF guidance system that could provide
at least range and direction to the target when the docking aid is out of view", "precision accelerometers …
slowing the growth of estimation error"), passed to :meth:`PositionFilterStage.step` with cycle k's inputs:

* **RF range/direction** (:func:`rf_measurement`): range ρ and unit line of sight u (chase body) to the target
  centre at the primary origin, so h(x) = (|r|, −A_c r/|r|). Linearised about the measurement it is a position
  measurement z = −ρ A_cᵀ u with H = [I₃ 0] and R = σ_ρ² d dᵀ + ρ² (σ_u² + σ_q²)(I − d dᵀ), d = A_cᵀ u (σ_q the
  IMU attitude noise the filter assumes: A_c is the IMU's); the error of the linearisation is O(σ_u²) relative,
  below 1e-5 here. It goes through INCORP and its gate like the video. ``rf_fusion: no_video`` (default) fuses it
  only in the cycles whose video measurement was not used, as the report proposes the aid; ``always`` after
  every video update too (its errors are independent of the camera's).
* **Accelerometers** (``step(…, accel=…)``): the increments z = (Δp, Δv) of the measured specific force over the
  interval from the previous epoch to this one (covariance R, as the sensor states it) are combined with the
  commanded thrust: PROPES runs as without them, giving x_c, P_c and Q_t (the part of P_c due to the firings'
  thrust errors, Σ S_j P_ej S_jᵀ); y = z − d_c (d_c the commanded thrust's effect, x_c minus the thrust-free
  propagation) measures the thrust error, so x ← x_c + K y, P ← P_c − K Q_t with K = Q_t (Q_t + R)⁻¹: the sensor
  takes over where its R is below the thrust uncertainty (a long firing: 3 % of 0.1 m/s against 3.5e-4 m/s)
  and the commanded model where it is not (the 10 ms pulses of the modern allocation). When y is not
  consistent with Q_t + R (χ²₆ beyond ``gate_probability``: a thrust fault) or nothing was commanded but the
  measured Δv is ``accelerometer_detect_sigma`` σ from zero (a stuck-on thruster), the accelerometers alone:
  x ← x_c + y, P ← P_c − Q_t + R. Either way the consider states are marginalised out (this interval's thrust
  was measured; a firing going on past the epoch is measured in the next interval, as a new firing). Coasting
  intervals are left to the (thrust-free) propagation, so the accelerometers' bias and noise do not enter
  them, as Apollo's average-g navigation used its accelerometers only in powered flight. The cross-covariance
  between the carried consider states and the state is left out of Q_t (an approximation, at firings that
  straddle an epoch). The timing: command k−1 is computed at epoch k−1, fires from 19/30 s later, and the sample
  of cycle k reports what actually fired over [epoch k−1, epoch k].
  The mass bookkeeping stays the commanded one.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.constants import N_THRUSTERS
from avrd_common.geometry import ThrusterLayout
from avrd_common.rigid_body import chase_inertia_diag
from avrd_common.sensor_types import RangeDirection, VelocityIncrement
from avrd_common.stats import chi2_ppf
from avrd_common.types import FilterInput, NavMeasurement, PositionEstimate, ThrusterCommand

from ..config import PositionFilterConfig
from . import propes
from .filter_base import FilterStage
from .validation import check_spd, check_unit_quaternion, check_vector


@dataclass
class UpdateResult:
    """Outcome of one INCORP call (pure function)."""

    x: np.ndarray
    p: np.ndarray  # augmented covariance (6+3m)
    nis: float
    accepted: bool
    reason: str = ""


def gate_threshold(probability: float, dof: int = 3) -> float:
    """χ² quantile used by the INCORP gate."""
    return chi2_ppf(probability, dof)


def kalgan(p: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, tuple]:
    """KALGAN: K = P Gᵀ (R + G P Gᵀ)⁻¹ with G = [I₃ 0 …] (any augmented size). Returns K and S's Cholesky."""
    s = r + p[:3, :3]
    cho = linalg.cho_factor(0.5 * (s + s.T))
    return linalg.cho_solve(cho, p[:3, :]).T, cho


def incorp(
    x: np.ndarray, p: np.ndarray, z: np.ndarray, r: np.ndarray, gate: float | None, n_state: int = 6
) -> UpdateResult:
    """INCORP: gate, then UPDSTA / UPDCOV on the first ``n_state`` states; the rest are consider states.

    Raises ``np.linalg.LinAlgError`` if P_rr + R is not positive definite.
    """
    e = np.asarray(z, dtype=float) - x[:3]
    k, cho = kalgan(p, r)
    nis = float(e @ linalg.cho_solve(cho, e))
    if gate is not None and nis > gate:
        return UpdateResult(x, p, nis, False, f"gated: innovation d² {nis:.3g} > {gate:.3g}")
    k[n_state:] = 0.0  # Schmidt: consider states are not corrected
    x_new = x.copy()
    x_new[:n_state] += k[:n_state] @ e  # UPDSTA (434)
    a = np.eye(p.shape[0])
    a[:, :3] -= k
    p_new = a @ p @ a.T + k @ r @ k.T  # UPDCOV, Joseph form
    n = n_state
    p_new[n:, n:] = p[n:, n:]  # consider block untouched (exact for K_e = 0; removes round-off)
    return UpdateResult(x_new, 0.5 * (p_new + p_new.T), nis, True)


def rf_measurement(rf: RangeDirection, rot_primary_from_body: np.ndarray,
                   attitude_sigma_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The RF aid as a chase-position measurement (module docstring): z = −ρ A_cᵀ u and its R (primary frame)."""
    u = np.asarray(rf.direction_body, dtype=float)
    d = rot_primary_from_body @ (u / qt.norm(u))
    rho = float(rf.range_m)
    dd = np.outer(d, d)
    r = rf.range_sigma_m**2 * dd + rho * rho * (rf.direction_sigma_rad**2 + attitude_sigma_rad**2) * (np.eye(3) - dd)
    return -rho * d, 0.5 * (r + r.T)


class PositionFilterStage(FilterStage[PositionEstimate]):
    """The position-filter stage: INCORP at each measurement epoch, PROPES to the next (DOCK steps 12, 18).

    ``rejected_total`` counts refused inputs: measurements with bad content or stamp, gated measurements,
    refused IMU samples and thruster commands, and a bad ``next_epoch``. A refused input never changes the state.
    """

    estimate_type = PositionEstimate

    def __init__(self, config: PositionFilterConfig, layout: ThrusterLayout, initial_mass: float,
                 t0: float | None = None) -> None:
        if not isinstance(initial_mass, (int, float)) or not math.isfinite(initial_mass) or initial_mass <= 0:
            raise ValueError(f"initial_mass must be a positive finite mass, got {initial_mass!r}")
        fm = np.asarray(layout.force_matrix, dtype=float)
        if fm.shape != (3, N_THRUSTERS) or not np.isfinite(fm).all():
            raise ValueError(f"layout.force_matrix must be a finite (3, {N_THRUSTERS}) array, got {fm.shape}")
        self.config = config
        self.layout = layout
        self._force = fm
        self._initial_mass = float(initial_mass)
        self._sigmas = np.asarray(config.thrust_sigmas(), dtype=float)
        self._mis = math.radians(config.thrust_misalignment_sigma_deg)
        self._gate = gate_threshold(config.gate_probability) if config.gate_enabled else None
        self._qc = np.diag([config.q_position_m2] * 3 + [config.q_velocity_m2s2] * 3)
        super().__init__(config.epoch_tolerance_s, t0, config.recovery_after, config.recovery_probability)

    def _reset_state(self) -> None:
        config = self.config
        self._x = np.asarray(config.initial_state, dtype=float).copy()
        self._p = np.diag(np.asarray(config.initial_cov_diag, dtype=float))
        self._aug: list[tuple[int, int]] = []  # firing keys carried as consider states, in P order
        self._firings: list[propes.Firing] = []  # known firings not yet finished
        self._mass = self._initial_mass
        self._min_mass = min(config.empty_mass, self._initial_mass)
        self._rot: np.ndarray | None = None  # A_cᵀ from the latest IMU sample
        self._imu: tuple[float, np.ndarray, np.ndarray] | None = None  # (t, q, body rate) of that sample
        self._serial = 0
        self._accel_in: VelocityIncrement | None = None  # this cycle's accelerometer sample, during step

    # --- read-only views -------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        return self._x.copy()

    @property
    def cov(self) -> np.ndarray:
        return self._p[:6, :6].copy()

    @property
    def mass(self) -> float:
        """Estimated chase mass, kg (m0 − AK Σ F t)."""
        return self._mass

    def _state_and_cov(self) -> tuple[np.ndarray, np.ndarray]:
        return self._x.copy(), self._p[:6, :6].copy()

    # --- one cycle -------------------------------------------------------------------------
    def step(self, inputs: FilterInput, rf: RangeDirection | None = None,
             accel: VelocityIncrement | None = None) -> PositionEstimate:
        """Cycle k (:meth:`FilterStage.step`), with the auxiliary sensors' cycle-k samples when they run: the
        accelerometer increments in the propagation, the RF aid after the video update (module docstring)."""
        self._accel_in = accel
        try:
            est = super().step(inputs)
        finally:
            self._accel_in = None
        if rf is None or not est.valid:  # the measurement's stamp was refused: nothing more this cycle
            return est
        if not getattr(rf, "valid", False) or (self.config.rf_fusion == "no_video" and est.measurement_used):
            return est
        return self._rf_update(rf, est)

    def _rf_update(self, rf: RangeDirection, video: PositionEstimate) -> PositionEstimate:
        tol = self.config.epoch_tolerance_s
        why = f"video: {video.reason}" if video.reason else ""
        cycle = int(video.cycle)
        try:
            t = float(rf.t)
            rho, s_r, s_d = float(rf.range_m), float(rf.range_sigma_m), float(rf.direction_sigma_rad)
        except (TypeError, ValueError):
            t = rho = s_r = s_d = float("nan")
        reason = check_vector(getattr(rf, "direction_body", None), 3, "rf direction")
        if not reason and not all(math.isfinite(v) for v in (t, rho, s_r, s_d)):
            reason = "rf: non-finite value"
        elif not reason and abs(t - self.epoch) > tol:
            reason = f"rf: stamp {t:.6f} s is not the epoch {self.epoch:.6f} s"
        elif not reason and (rho <= 0.0 or s_r <= 0.0 or s_d < 0.0
                             or qt.norm(rf.direction_body) == 0.0):
            reason = "rf: range, sigmas or direction out of range"
        elif not reason and self._imu is None:
            reason = "rf: no IMU attitude yet"
        if reason:
            self._rejected += 1
            return dataclasses.replace(video, rejected_total=self._rejected,
                                       reason=f"{video.reason}; rf refused: {reason}" if video.reason else
                                       f"rf refused: {reason}")
        assert self._imu is not None
        z, r = rf_measurement(rf, qt.dcm(self._imu[1]).T, math.radians(self.config.imu_attitude_sigma_deg))
        try:
            res = incorp(self._x, self._p, z, r, self._gate)
        except (np.linalg.LinAlgError, ValueError) as exc:
            res = UpdateResult(self._x, self._p, float("nan"), False, f"update failed ({exc})")
        if not res.accepted or not (np.isfinite(res.x).all() and np.isfinite(res.p).all()):
            self._rejected += 1
            note = f"rf rejected: {res.reason or 'non-finite values'}"
            return dataclasses.replace(video, rejected_total=self._rejected,
                                       reason=f"{video.reason}; {note}" if video.reason else note)
        self._x, self._p = res.x, res.p
        return self._estimate(cycle, True, res.nis, f"rf range/direction used; {why}" if why else
                              "rf range/direction used")

    # --- the two equations -----------------------------------------------------------------
    def update(self, meas: NavMeasurement) -> PositionEstimate:
        """INCORP at ``meas.t`` (== the filter epoch), or dead reckoning if the measurement is invalid."""
        refused = self._admit(meas)
        if refused is not None:
            return refused
        self._take_imu(getattr(meas, "imu", None))
        if not getattr(meas, "valid", False):
            return self._dead_reckoning(meas)
        reason = check_vector(getattr(meas, "chase_position", None), 3, "chase_position") or check_spd(
            getattr(meas, "position_cov", None), 3, "position_cov"
        )
        if reason:
            return self._refuse(meas, reason)
        z = np.asarray(meas.chase_position, dtype=float)
        r = np.asarray(meas.position_cov, dtype=float)
        try:
            res = incorp(self._x, self._p, z, 0.5 * (r + r.T), self._gate)
        except (np.linalg.LinAlgError, ValueError) as exc:
            return self._refuse(meas, f"update failed ({exc})")
        if not res.accepted:
            if self._gated(z - self._x[:3], 0.5 * (r + r.T)):
                return self._estimate(self._cycle_of(meas), False, res.nis,
                                      f"recovered: position re-initialised from {self._rejections.needed} consistent "
                                      f"gated measurements (last {res.reason})")
            return self._refuse(meas, res.reason, res.nis)
        if not (np.isfinite(res.x).all() and np.isfinite(res.p).all()):
            return self._refuse(meas, "update produced non-finite values", res.nis)
        self._x, self._p = res.x, res.p
        self._accepted()
        return self._estimate(self._cycle_of(meas), True, res.nis, "")

    def _recover(self, offset: np.ndarray, offset_cov: np.ndarray, drift: np.ndarray, drift_cov: np.ndarray) -> None:
        """Lock-out recovery: position ← the rejections' fitted offset at this epoch (P_rr = the latest R). The
        drift b of the rejections (covariance P_b) is fused with the velocity as one more measurement of it,
        K = P_vv (P_vv + P_b)⁻¹, v ← v + K b, and P_vv ← λ (I − K) P_vv with λ ≥ 1 the factor by which the
        rejections say the filter was overconfident (their mean NIS against P_rr + R, over 3). Whether P or R
        was too small the rejections cannot tell, so the gain is not sharpened by λ (an R that understates the
        sensor, as the report's does beyond 100 m, would otherwise make a noise drift of tens of m/s look
        significant); the inflated P_vv lets the measurements that now pass the gate finish the job. Cross
        terms are dropped."""
        rej = self._rejections
        r_latest = rej.r[-1]
        p_rr = self._p[:3, :3]
        nis = []
        for e, r in zip(rej.e, rej.r, strict=True):
            try:
                nis.append(float(e @ np.linalg.solve(p_rr + r, e)))
            except np.linalg.LinAlgError:
                pass
        lam = max(1.0, float(np.mean(nis)) / 3.0) if nis else 1.0
        p_vv = self._p[3:6, 3:6]
        try:
            k = p_vv @ np.linalg.inv(p_vv + drift_cov)
        except np.linalg.LinAlgError:
            k = np.zeros((3, 3))
        self._x[:3] = self._x[:3] + offset
        self._x[3:6] = self._x[3:6] + k @ drift
        p = self._p.copy()
        p[:6, :] = 0.0
        p[:, :6] = 0.0
        p[:3, :3] = r_latest
        p[3:6, 3:6] = lam * (np.eye(3) - k) @ p_vv
        self._p = 0.5 * (p + p.T)

    def propagate(self, command: ThrusterCommand, next_epoch: float) -> None:
        """PROPES from the filter epoch to ``next_epoch`` with every firing overlapping that interval.

        A refused command (bad shape, NaN or negative durations, stamp before the epoch) is counted and left
        out; the propagation still happens. A bad ``next_epoch`` (not finite, not after the epoch) refuses the
        whole call and leaves the state untouched.
        """
        te = self._next_epoch(next_epoch)
        if te is None:
            return
        firings = list(self._firings)
        reason = self._check_command(command)
        if reason:
            self._rejected += 1
            self._add_note(f"command refused: {reason}")
        else:
            firings += self._new_firings(command)
        self._propagate(firings, te)

    # --- internals -------------------------------------------------------------------------
    def _take_imu(self, imu: object) -> None:
        if imu is None:
            return
        reason = check_unit_quaternion(getattr(imu, "attitude", None), self.config.quaternion_norm_tolerance, "imu")
        if reason:
            self._rejected += 1
            self._add_note(f"IMU refused: {reason}")
            return
        q = qt.normalize(imu.attitude)  # type: ignore[attr-defined]
        self._rot = qt.dcm(q).T
        rate = np.asarray(getattr(imu, "rate_body", np.zeros(3)), dtype=float)
        t = float(getattr(imu, "t", self.epoch))
        self._imu = (t, q, rate if rate.shape == (3,) and np.isfinite(rate).all() else np.zeros(3))

    def _check_command(self, command: ThrusterCommand) -> str:
        reason = check_vector(getattr(command, "durations", None), N_THRUSTERS, "durations")
        if reason:
            return reason
        if (np.asarray(command.durations, dtype=float) < 0.0).any():
            return "negative duration"
        try:
            t = float(command.t)
        except (TypeError, ValueError):
            return "command time is not a number"
        if not math.isfinite(t):
            return "command time is not finite"
        if t < self.epoch - self.config.epoch_tolerance_s:
            return f"command time {t:.6f} s is before the filter epoch {self.epoch:.6f} s"
        return ""

    def _new_firings(self, command: ThrusterCommand) -> list[propes.Firing]:
        self._serial += 1
        out = []
        t = max(float(command.t), self.epoch)
        cfg = self.config
        for j, d in enumerate(np.asarray(command.durations, dtype=float)):
            if d <= 0.0:
                continue
            f_body = self._force[:, j].copy()
            mag = qt.norm(f_body)
            if self._rot is not None:
                s_att = 0.0
                if cfg.rotation_aware and self._imu is not None:  # the attitude's uncertainty at mid-firing
                    s_att = propes.attitude_sigma(t + 0.5 * float(d) - self._imu[0],
                                                  math.radians(cfg.imu_attitude_sigma_deg),
                                                  math.radians(cfg.imu_rate_sigma_deg_s))
                if cfg.thrust_error_model == "isotropic":  # the old system: equal, uncorrelated directions
                    cov, known = (mag * float(self._sigmas[j])) ** 2 * np.eye(3), True
                else:
                    cov, known = propes.firing_error_cov(f_body, float(self._sigmas[j]), self._mis, s_att), True
            else:
                cov, known = mag * mag * (1.0 + self._sigmas[j] ** 2) * np.eye(3), False
            out.append(propes.Firing((self._serial, j), t, t + float(d), f_body, mag, cov, known,
                                     self.layout.matrices[1][:, j].copy()))
        return out

    def _propagate(self, firings: list[propes.Firing], te: float) -> None:
        cfg = self.config
        ta = self.epoch
        overlapping = [f for f in firings if f.t_start < te and f.t_end > ta]
        carried = {k: i for i, k in enumerate(self._aug)}
        new = [f for f in overlapping if f.key not in carried]
        # augmented covariance: existing consider states first, then the firings that start now
        keys = self._aug + [f.key for f in new]
        n_old = self._p.shape[0]
        p = np.zeros((n_old + 3 * len(new),) * 2)
        p[:n_old, :n_old] = self._p
        for i, f in enumerate(new):
            s = n_old + 3 * i
            p[s : s + 3, s : s + 3] = f.err_cov
        by_key = {f.key: f for f in firings}
        aug_firings = [by_key[k] for k in keys if k in by_key]
        rot: np.ndarray | propes.AttitudeTrack | None = self._rot
        if cfg.rotation_aware and self._imu is not None:
            rot = propes.AttitudeTrack(self._imu[0], self._imu[1], self._imu[2], chase_inertia_diag(self._mass),
                                       aug_firings, te)
        res = propes.propagate(
            self._x,
            ta,
            te,
            aug_firings,
            rot,
            self._mass,
            cfg.fuel_per_impulse,
            self._min_mass,
            cfg.mean_motion if cfg.gravity_gradient else None,
            cfg.orbit_epoch_s,
        )
        use_accel = self._use_accel(overlapping, ta, te)
        m = np.eye(p.shape[0])
        m[:6, :6] = res.phi
        sens = {f.key: s for f, s in zip(aug_firings, res.sens, strict=True)}
        q_thrust = np.zeros((6, 6))  # the commanded thrust's error covariance over this interval (accelerometers)
        for i, k in enumerate(keys):
            if k in sens:
                m[:6, 6 + 3 * i : 9 + 3 * i] = sens[k]
                if use_accel:
                    q_thrust += sens[k] @ p[6 + 3 * i : 9 + 3 * i, 6 + 3 * i : 9 + 3 * i] @ sens[k].T
        p = m @ p @ m.T
        p[:6, :6] += self._qc * ((te - ta) / c.CYCLE_DT)
        # firings that are over leave the consider set (marginalisation: drop their rows and columns)
        tol = cfg.epoch_tolerance_s
        keep = [i for i, k in enumerate(keys) if k in by_key and by_key[k].t_end > te + tol]
        x = res.x
        if use_accel:  # what was fired is measured: fuse it, and no consider state is left (module docstring)
            x, p = self._fuse_accel(res.x, p[:6, :6], q_thrust, ta, te)
            keep = []
        idx = list(range(6)) + [6 + 3 * i + d for i in keep for d in range(3)]
        p = p[idx][:, idx]  # p[np.ix_(idx, idx)], the same copy, without ix_'s ~10 µs
        if not (np.isfinite(x).all() and np.isfinite(p).all()):
            self._rejected += 1
            self._add_note("propagation produced non-finite values; state kept")
            return
        self._x = x
        self._p = 0.5 * (p + p.T)
        self._aug = [keys[i] for i in keep]
        self._firings = [f for f in firings if f.t_end > te + tol]
        self._mass = res.mass
        self._moved_to(te)

    def _fuse_accel(self, x_cmd: np.ndarray, p_cmd: np.ndarray, q_thrust: np.ndarray, ta: float,
                    te: float) -> tuple[np.ndarray, np.ndarray]:
        """The commanded propagation (x_cmd, P_cmd, of which Q_t is the thrust errors' part) combined with the
        accelerometers' increments z (covariance R): y = z − d_cmd measures the thrust error, K = Q_t (Q_t + R)⁻¹,
        x ← x_cmd + K y, P ← P_cmd − K Q_t; when y is not consistent with Q_t + R (χ²₆ beyond the gate: the
        thrusters did not do what was commanded) or nothing was commanded, the accelerometers alone: K = I,
        P ← P_cmd − Q_t + R."""
        cfg = self.config
        acc = self._accel_in
        assert acc is not None
        free = propes.propagate(self._x, ta, te, [], None, self._mass, cfg.fuel_per_impulse, self._min_mass,
                                cfg.mean_motion if cfg.gravity_gradient else None, cfg.orbit_epoch_s)
        z = np.concatenate([np.asarray(acc.delta_p, dtype=float), np.asarray(acc.delta_v, dtype=float)])
        r = np.asarray(acc.cov, dtype=float)
        r = 0.5 * (r + r.T)
        y = z - (x_cmd - free.x)
        s = q_thrust + r
        try:
            k = np.linalg.solve(s, q_thrust).T  # Q_t S⁻¹ (both symmetric)
            d2 = float(y @ np.linalg.solve(s, y))
        except np.linalg.LinAlgError:
            k, d2 = np.eye(6), math.inf
        if not np.any(q_thrust) or d2 > chi2_ppf(cfg.gate_probability, 6):
            if np.any(q_thrust):
                self._add_note(f"accelerometers disagree with the commanded thrust (d² {d2:.3g}): used alone")
            return x_cmd + y, p_cmd - q_thrust + r
        p = p_cmd - k @ q_thrust
        return x_cmd + k @ y, 0.5 * (p + p.T)

    def _use_accel(self, commanded: list[propes.Firing], ta: float, te: float) -> bool:
        """Whether this interval propagates with the accelerometer sample (module docstring); a bad sample is
        refused (counted, noted) and the commanded thrust used."""
        acc = self._accel_in
        if acc is None or not getattr(acc, "valid", False):
            return False
        tol = self.config.epoch_tolerance_s
        reason = (check_vector(getattr(acc, "delta_p", None), 3, "accelerometer delta_p")
                  or check_vector(getattr(acc, "delta_v", None), 3, "accelerometer delta_v")
                  or check_spd(getattr(acc, "cov", None), 6, "accelerometer covariance"))
        if not reason:
            try:
                t_a, t_b = float(acc.t_start), float(acc.t)
            except (TypeError, ValueError):
                t_a = t_b = float("nan")
            if not (abs(t_a - ta) <= tol and abs(t_b - te) <= tol):
                reason = f"accelerometer interval [{t_a:.6f}, {t_b:.6f}] s is not [{ta:.6f}, {te:.6f}] s"
        if reason:
            self._rejected += 1
            self._add_note(f"accelerometer refused: {reason}")
            return False
        if commanded:
            return True
        dv = np.asarray(acc.delta_v, dtype=float)
        cov_v = np.asarray(acc.cov, dtype=float)[3:, 3:]
        k = self.config.accelerometer_detect_sigma
        return float(dv @ np.linalg.solve(cov_v, dv)) > k * k
