"""The paper's guidance (THRUST with RPY, SETGOL, MODGOL, CONLAW) on the filters' estimates.

Profiles:

* ``"phase3"`` (the report's new system): position estimate + attitude/momentum estimate; RPY anticipates
  one decision interval (eq [39]–[42]), SETGOL anticipates min(0.2 s/m × range, 20 s) with RK2 and
  feeds the port's velocity forward; widened deadband.
* ``"phase2"`` (the old system, §II, §V.A, §VI): no attitude filter: the raw measured target attitude
  (``meas.target_attitude``; the last valid one is kept while measurements are invalid) with no rate
  knowledge, so the chase heads for the instantaneous port position (no anticipation, no port velocity,
  and no misalignment allowance: that margin is one of Phase 3's SETGOL changes; the old system docked
  > 15° misaligned at 1000 deg/h, which a 0–19.5 m allowance would forbid); narrow deadband. Attitude
  control centres the light pattern in the image (§V.A) instead of pointing the fixture at the tip: from
  the measured chase position when the measurement is valid (the imagery), else from the position
  estimate (the original ESTRPY), with the raw or last raw target attitude.

Choices (seed unclear, documented):

* The estimates are brought to the command time by Euler propagation (thrusters off) plus the part of
  the previous command's impulse fired after the estimate epoch, which the filter has not yet seen
  (the thrust changes 0.6333 s after the 4th flash, docs/seed-digest.md §2). The position covariance is carried with
  Φ = [[I, Δt I], [0, I]].
* RPY (phase 3) propagates the estimates CYCLE_DT beyond the estimate epoch (the end of the decision
  interval); phase 2 uses the errors at the command time (chase attitude from the IMU at that time).
* The chase attitude and rate come from ``meas.imu`` (the last sample is kept if a measurement has none),
  propagated to the command time with the IMU rate.
* Guidance books its own fuel: mass = ``initial_mass_kg`` − Σ AK·F·duration of its commands.
* Bad input (non-finite state, non-positive-definite covariance, no IMU yet) ⇒ hold: all durations 0 and
  ``hold_reason`` set. An invalid measurement is not bad input: guidance still answers.
* Guidance never plans on an attitude it does not know: without a valid (converged) attitude estimate —
  phase 3 — or before the first valid measurement — phase 2 — it acquires (:func:`.thrust.acquire`: hold a
  safe standoff, point the camera at the target) and says why in ``hold_reason``.
* Blind cycles: the count of consecutive cycles whose measurement is invalid (held cycles included) goes to
  THRUST's blind back-away (:func:`avrd_guidance.core.conlaw.aid_loss_backaway`).
* Several docking aids (issue 13 §1): guidance plans in the target frame, so any valid measurement, whichever aid
  it names, counts as seeing the target (the blind count, acquisition, the approach); nothing waits for the
  docking-face aid. The one law tied to an aid's lamps, centring the pattern in the image (phase 2, and ``table2``
  far out), centres the aid of the last valid measurement (``NavMeasurement.aid``), not the docking face's.
* Lens: "long" beyond 15 m of estimated range (DOCK), "short" inside.
* Thruster faults (a project addition; the report has none): with ``fault_detection`` and the ``modern``
  allocation, every fresh IMU sample and every issued command go to :class:`.thruster_fdi.ThrusterFdi`, which
  compares the momentum change the IMU shows with the one the commanded torque impulses predict; a thruster it
  declares failed is excluded from the allocation from the next command on (:func:`.allocate.general_durations`)
  and listed in ``GuidanceStatus.failed_thrusters``. Until a declaration nothing changes (fault-free runs are
  bit-identical with it on or off). ``table2`` (the report's SELECT) has no fault detection.
"""
from __future__ import annotations

from typing import Literal

import numpy as np

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.constants import N_THRUSTERS
from avrd_common.geometry import Geometry, ThrusterLayout
from avrd_common.types import (
    AttitudeEstimate,
    GuidanceInput,
    GuidanceOutput,
    GuidanceStatus,
    ImuSample,
    Lens,
    NavMeasurement,
    ThrusterCommand,
)

from ..config import GuidanceConfig
from .conlaw import chase_inertia_diag
from .rpy import aid_centering_errors, predicted_rpy_errors, target_body_rate
from .setgol import predict_attitude_rk2
from .thrust import Knowledge, acquire, centres_aid, lens_for_range, plan, unseen_dv, unseen_rate
from .thruster_fdi import ThrusterFdi


def _finite_array(x: object, shape: tuple[int, ...]) -> np.ndarray | None:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None
    return a if a.shape == shape and bool(np.isfinite(a).all()) else None


def _pd(cov: object, n: int) -> np.ndarray | None:
    """The covariance if finite, (nearly) symmetric and positive definite, else None.

    Symmetric: ``np.allclose(p, p.T, rtol=1e-6, atol=1e-9 max(1, max|p|))``, written as the test it makes on finite
    values, |p − pᵀ| ≤ atol + rtol |pᵀ| everywhere (the same verdict without allclose's ~25 µs of argument handling;
    it runs twice a cycle)."""
    p = _finite_array(cov, (n, n))
    if p is None:
        return None
    pt = p.T
    if not bool((np.abs(p - pt) <= 1e-9 * max(1.0, float(np.abs(p).max())) + 1e-6 * np.abs(pt)).all()):
        return None
    try:
        np.linalg.cholesky(0.5 * (p + p.T))
    except np.linalg.LinAlgError:
        return None
    return p


class PaperGuidance:
    """The report's guidance for one profile; one :meth:`step` per decision cycle."""

    def __init__(self, config: GuidanceConfig, profile: Literal["phase3", "phase2"], geometry: Geometry,
                 aids: tuple[Geometry, ...] | None = None) -> None:
        """``aids``: each docking aid's geometry (None: ``geometry``'s own, the docking-face aid alone)."""
        if profile not in ("phase3", "phase2"):
            raise ValueError(f"profile must be 'phase3' or 'phase2', got {profile!r}")
        self.config = config
        self.profile = profile
        self.layout: ThrusterLayout = config.vehicle.layout()
        self.geometry = geometry
        self.aids = aids if aids else (geometry,)
        self._inv_i_t = 1.0 / np.asarray(config.target_inertia_diag, dtype=float)
        self._fdi = ThrusterFdi(self.layout) if config.fault_detection and config.allocation == "modern" else None
        self.reset()

    def reset(self) -> None:
        self.mass = self.config.vehicle.mass()
        self._imu: ImuSample | None = None
        self._raw_q_t: np.ndarray | None = None
        self._last: ThrusterCommand | None = None
        self._aid_lost = 0  # consecutive cycles without a valid measurement
        self._aid = 0  # the aid of the last valid measurement (the one the centring law centres)
        if self._fdi is not None:
            self._fdi.reset()

    def _failed(self) -> tuple[int, ...]:
        """0-based thrusters declared failed (none without fault detection)."""
        return self._fdi.failed if self._fdi is not None else ()

    def _issue(self, cmd: ThrusterCommand, status: GuidanceStatus) -> GuidanceOutput:
        """The command (recorded for the unseen-firing corrections and the FDI) and its status."""
        self._last = cmd
        if self._fdi is not None:
            self._fdi.command(cmd)
        status.failed_thrusters = tuple(j + 1 for j in self._failed())
        return GuidanceOutput(cmd, status)

    # --- helpers ----------------------------------------------------------------------------------
    def _hold(self, cycle: int, t_cmd: float, reason: str, lens: Lens = "long") -> GuidanceOutput:
        cmd = ThrusterCommand(cycle, t_cmd, np.zeros(N_THRUSTERS), lens, "hold", reason)
        return self._issue(cmd, GuidanceStatus(cycle, t_cmd, "hold", reason, self.profile))

    def _target(self, att: AttitudeEstimate | None, meas: NavMeasurement) -> tuple[np.ndarray, np.ndarray, float] | str:
        """(q_t, L, epoch) or a hold reason."""
        if self.profile == "phase2":
            q_raw = _finite_array(meas.target_attitude, (4,))
            if meas.valid and q_raw is not None and qt.norm(q_raw) > 0.0:
                self._raw_q_t = q_raw / qt.norm(q_raw)
            if self._raw_q_t is None:
                return "no valid target attitude measurement yet"
            return self._raw_q_t, np.zeros(3), float("nan")
        if att is None:
            return "no attitude estimate (phase3 needs the attitude filter)"
        x = _finite_array(att.state, (7,))
        if x is None or qt.norm(x[:4]) == 0.0:
            return "attitude estimate is not finite"
        if _pd(att.cov, 7) is None:
            return "attitude covariance is not positive definite"
        if not att.valid:
            return f"attitude estimate invalid: {att.reason}"
        return x[:4] / qt.norm(x[:4]), x[4:], float(att.t)

    # --- one decision cycle -----------------------------------------------------------------------
    def step(self, inputs: GuidanceInput) -> GuidanceOutput:
        """Thruster command for the cycle of ``inputs.measurement`` and the guidance status.

        The command takes effect at the thruster command change, COMMAND_OFFSET after the cycle's first flash,
        i.e. COMMAND_OFFSET − MEASUREMENT_OFFSET after the measurement epoch (DOCK, docs/seed-digest.md §2).
        """
        meas, pos, att = inputs.measurement, inputs.position, inputs.attitude
        if meas is None or pos is None:
            raise ValueError("paper guidance needs the measurement and the position estimate of the cycle")
        cycle = int(meas.cycle)
        t_cmd = meas.t - c.MEASUREMENT_OFFSET + c.COMMAND_OFFSET
        self._aid_lost = 0 if meas.valid else self._aid_lost + 1
        if meas.valid and 0 <= int(meas.aid) < len(self.aids):
            self._aid = int(meas.aid)
        geo = self.aids[self._aid]  # the docking-face aid's is self.geometry itself
        if self._fdi is not None:  # the rate change since the last epoch against the commands fired in between
            self._fdi.observe(meas.imu, self.mass)
        state = _finite_array(pos.state, (6,))
        if state is None:
            return self._hold(cycle, t_cmd, "position estimate is not finite")
        p = _pd(pos.cov, 6)
        if p is None:
            return self._hold(cycle, t_cmd, "position covariance is not positive definite")
        lens = lens_for_range(float(qt.norm(state[:3])), self.config)
        if not pos.valid:
            return self._hold(cycle, t_cmd, f"position estimate invalid: {pos.reason}", lens)
        if not np.isfinite(t_cmd) or not np.isfinite(pos.t):
            return self._hold(cycle, t_cmd, "non-finite time", lens)
        if meas.imu is not None and _finite_array(meas.imu.attitude, (4,)) is not None \
                and _finite_array(meas.imu.rate_body, (3,)) is not None and qt.norm(meas.imu.attitude) > 0:
            self._imu = meas.imu
        if self._imu is None:
            return self._hold(cycle, t_cmd, "no IMU sample yet", lens)
        tgt = self._target(att, meas)

        w_imu = np.asarray(self._imu.rate_body, dtype=float)
        # the chase's rate and attitude at the command time: the IMU's, plus what the previous command's firing
        # still did after the IMU sample (a whole-interval firing is half unseen at the epoch)
        dt_imu = max(t_cmd - self._imu.t, 0.0)
        dw, lag = unseen_rate(self._last, self.layout, self._imu.t, t_cmd, chase_inertia_diag(self.mass))
        w_c = w_imu + dw
        q_c = qt.integrate_body_rate(qt.normalize(self._imu.attitude), w_imu + dw * (lag / dt_imu if dt_imu else 0.0),
                                     dt_imu)
        a_c = qt.dcm(q_c)
        dt = max(t_cmd - pos.t, 0.0)
        dv = unseen_dv(self._last, self.layout, pos.t, t_cmd, a_c, self.mass)
        x_cmd = state[:3] + state[3:] * dt + 0.5 * dv * dt
        v_cmd = state[3:] + dv
        phi = np.eye(6)  # [[I, Δt I], [0, I]], as np.block built it (same values, C order), for a tenth of the time
        phi[:3, 3:] = dt * np.eye(3)
        p_cmd = (phi @ p @ phi.T)[:3, :3]
        if isinstance(tgt, str):  # the target's attitude is not known (well enough): acquisition, never a guess
            know = Knowledge(x_cmd, v_cmd, q_c, w_c, self.mass, qt.IDENTITY, np.zeros(3), np.zeros(3), p_cmd,
                             self._aid_lost, self._failed())
            durations, status = acquire(know, self.config, self.layout, geo, self.profile)
            status.hold_reason = tgt
            return self._command(cycle, t_cmd, durations, status, meas, x_cmd)
        q_t, l_t, t_att = tgt

        centre = self.profile == "phase2" or centres_aid(float(qt.norm(x_cmd)), self.config)
        if self.profile == "phase3":
            q_t_epoch = predict_attitude_rk2(q_t, l_t, self._inv_i_t, pos.t - t_att) if pos.t > t_att else q_t
            w_t_epoch = target_body_rate(q_t_epoch, l_t, self._inv_i_t)
            pos_state = np.concatenate([state[:3], state[3:] + dv])
            errors = predicted_rpy_errors(pos_state, a_c, q_t_epoch, w_t_epoch, self.geometry.target_docking_tip)
            q_t_cmd = predict_attitude_rk2(q_t, l_t, self._inv_i_t, max(t_cmd - t_att, 0.0))
            w_t = target_body_rate(q_t_cmd, l_t, self._inv_i_t)
        else:
            q_t_cmd, w_t = q_t, np.zeros(3)
        if centre:
            x_img = _finite_array(meas.chase_position, (3,)) if meas.valid else None
            errors = aid_centering_errors(x_cmd if x_img is None else x_img, a_c, qt.dcm(q_t_cmd),
                                          geo.lamps, geo.camera_offset)

        know = Knowledge(x_cmd, v_cmd, q_c, w_c, self.mass, q_t_cmd, l_t, w_t, p_cmd, self._aid_lost,
                         self._failed())
        durations, status = plan(
            know, self.config, self.layout, geo, self.profile, self.profile == "phase3", errors
        )
        return self._command(cycle, t_cmd, durations, status, meas, x_cmd)

    def _command(self, cycle: int, t_cmd: float, durations: np.ndarray, status: GuidanceStatus,
                 meas: NavMeasurement, x_cmd: np.ndarray) -> GuidanceOutput:
        durations = np.clip(durations, 0.0, c.CYCLE_DT)
        self.mass -= c.FUEL_PER_IMPULSE * float(self.layout.forces @ durations)
        lens = lens_for_range(float(qt.norm(x_cmd)), self.config)
        cmd = ThrusterCommand(cycle, t_cmd, durations, lens, status.mode)
        status.cycle, status.t, status.profile = cycle, t_cmd, self.profile
        status.measurement_valid, status.mass_kg = bool(meas.valid), self.mass
        return self._issue(cmd, status)
