"""The truth model both the sim node and the no-ROS pipeline drive: DOCK's truth side, explicit in/out.

One decision cycle (DOCK, 400; docs/seed-digest.md §2), t₀ = first flash:

* :meth:`TruthModel.begin_cycle` records the truth at the four flashes t₀ + k/30 (lamps 2, 1, 3, 2), samples
  the IMU at the 4th flash (the measurement epoch), then advances to the thruster command change
  t₀ + 22/30 with the previous command's thrust still on (DOCK steps 1–9);
* the graph (vision, filters, guidance) computes a :class:`ThrusterCommand`;
* :meth:`TruthModel.end_cycle` applies it and advances 0.5 s to the next first flash (DOCK step 17), so a
  cycle lasts 37/30 s.

Propagation (PROPTR, 420): one flat state (chase STATE(14) then the target quaternion; the target's
momentum is constant), classical RK4 sub-steps of ``step``, split exactly at every thruster switch-off and
at fuel exhaustion so thrust is constant within a sub-step; quaternions re-normalised after each sub-step;
the outcome (:mod:`.outcome`) checked after every sub-step (docked, crashed, then fuel_exhausted, then
time_limit: propagation never passes ``time_limit``). Once an outcome is set the state freezes: later
calls return at once and ``begin_cycle`` reports the frozen truth at every flash (callers check
``outcome`` after each call). Inside ``advance`` the state is a plain list of floats (list arithmetic beats
numpy's per-call overhead on 18 numbers) stepped by :func:`.truth_rk4.truth_rk4_step` (the RK4 of :mod:`.rk4` on
:meth:`TruthModel._deriv`, fused into one function, bit for bit); dataclasses are built only at the API boundary.

Randomness (INIPAR's RANFN): ``np.random.SeedSequence(seed).spawn(3)`` gives independent streams for the
initial state, the thrust errors and the IMU. Same seed and commands ⇒ bit-identical trajectory.

Choices: every command draws 14 thrust errors (one per thruster, used by those that fire), so the stream
does not depend on which thrusters fire; a firing's magnitude factor 1 + ε is clipped at 0. A thruster
commanded on while the tank is empty ends the run as ``fuel_exhausted``.

Faults (the ``faults`` section, :mod:`avrd_common.faults`; all act from ``faults.start_s``): a stuck-off thruster
gives no thrust whatever is commanded, a stuck-on one fires at full force (its firing's 1 + ε) from ``start_s``
for ``stuck_on_duration_s`` whatever is commanded; both switch exactly at those times (the sub-steps are split
there, as at a commanded switch-off). ``thrust_bias`` scales the force and the fuel flow of every firing commanded
from ``start_s`` on; ``imu_rate_bias_deg_s`` is added to the IMU's rate (:mod:`.imu`). The faults draw no random
number, so every stream is the same as without them, and a section at its defaults runs the fault-free code.

Accelerometers (issue 13 §3, ``accelerometer=True``): the thrust's specific force is integrated from one
measurement epoch to the next as it is applied (per sub-step the body force turned by the mean of the sub-step's
end attitudes, over the mean mass; Δv = Σ a h, Δp = Σ a h (t_b − t_mid)) and kept as ``epoch_increment`` (interval
start, Δp, Δv) at each 4th flash, for :class:`avrd_sim.core.aux_sensors.Accelerometer`. Off, nothing is computed.
"""
from __future__ import annotations

import math
from typing import cast

import numpy as np

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.constants import N_THRUSTERS
from avrd_common.faults import NO_FAULTS, FaultsConfig
from avrd_common.geometry import Geometry, ThrusterLayout
from avrd_common.outcomes import Outcome
from avrd_common.types import ChaseTruth, CycleInput, EndState, FlashTruth, Lens, TargetTruth, ThrusterCommand
from avrd_sim.config import ChaseConfig, ImuConfig, TargetConfig, Vec3

from . import chase as ch
from .imu import imu_sample
from .outcome import DockingMetrics, detect, docking_metrics, tip_distance
from .target import initial_target_state, target_derivative
from .target import rate_body as target_rate_body
from .truth_rk4 import Trig, truth_params, truth_rk4_step

_EPS_T = 1e-12


class TruthModel:
    """Chase and target truth with thrusters, IMU and outcome detection (see the module docstring)."""

    def __init__(self, target: TargetConfig, chase: ChaseConfig, imu: ImuConfig, layout: ThrusterLayout,
                 geometry: Geometry, seed: int, step: float = c.FLASH_DT, time_limit: float = 600.0,
                 docking_radius: float = c.DOCKING_RADIUS, faults: FaultsConfig | None = None,
                 accelerometer: bool = False) -> None:
        if not (math.isfinite(step) and step > 0.0):
            raise ValueError(f"TruthModel: step must be positive and finite, got {step!r}")
        if not (math.isfinite(time_limit) and time_limit > 0.0):
            raise ValueError(f"TruthModel: time_limit must be positive and finite, got {time_limit!r}")
        if not (math.isfinite(docking_radius) and docking_radius >= 0.0):
            raise ValueError(f"TruthModel: docking_radius must be >= 0, got {docking_radius!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"TruthModel: seed must be a non-negative integer, got {seed!r}")
        self._step, self._time_limit, self._docking_radius = float(step), float(time_limit), float(docking_radius)
        self._geometry, self._imu_cfg = geometry, imu
        self._dock_reach = (float(np.linalg.norm(geometry.chase_docking_tip))
                            + float(np.linalg.norm(geometry.target_docking_tip)) + self._docking_radius)
        self._clear_range = max(self._dock_reach, float(np.linalg.norm(geometry.chase_half_size))
                                + math.hypot(geometry.target_half_length, geometry.target_radius) + 0.01)
        self._sigma_thrust = float(chase.thrust_error_sigma)
        self._layout = layout
        self._thrust_matrices = (layout.force_matrix, layout.torque_matrix)  # properties that rebuild them each time
        self._seed = int(seed)
        self._target_cfg, self._chase_cfg = target, chase
        self.faults = faults if faults is not None else NO_FAULTS
        f = self.faults
        self._thruster_faults = f.thruster_faults()
        self._stuck_off = np.isin(np.arange(1, N_THRUSTERS + 1), f.stuck_off_thrusters)
        self._stuck_on = np.isin(np.arange(1, N_THRUSTERS + 1), f.stuck_on_thrusters)
        self._thrust_factor = np.array(f.thrust_factors()) if any(v != 1.0 for v in f.thrust_factors()) else None
        self._fault_events = sorted({f.start_s, *(f.stuck_on_window() if f.stuck_on_thrusters else ())})
        self._imu_bias = np.radians(np.asarray(f.imu_rate_bias_deg_s, dtype=float)) if f.imu_faults() else None
        self._accel_on = bool(accelerometer)
        self.reset()

    def reset(self) -> None:
        """Back to t = 0: the initial state drawn again from the same seed (INIPAR), no thrust, no outcome."""
        target, chase = self._target_cfg, self._chase_cfg
        s_init, s_thrust, s_imu = np.random.SeedSequence(self._seed).spawn(3)
        self._rng_init = np.random.default_rng(s_init)
        self._rng_thrust = np.random.default_rng(s_thrust)
        self._rng_imu = np.random.default_rng(s_imu)

        tt = initial_target_state(target)
        self._target_inertia = cast(Vec3, tuple(float(v) for v in target.inertia_diag))
        self._target_L = cast(Vec3, tuple(float(v) for v in tt.angular_momentum))  # a 3-vector

        pos = self._rng_init.normal(chase.initial_position_m, chase.initial_position_sigma_m)
        vel = self._rng_init.normal(chase.initial_velocity_mps, chase.initial_velocity_sigma_mps)
        att = ch.pointing_attitude(pos) if chase.point_at_target else None
        if att is None:
            att = qt.from_ypr_deg(*chase.initial_ypr_deg)
        self._initial_fuel = float(chase.fuel_kg)
        # flat state as plain floats inside advance (fast); numpy arrays only at the API boundary
        self._y: list[float] = np.concatenate(
            [ch.pack_state(pos, vel, np.zeros(3), att, c.EMPTY_MASS + chase.fuel_kg), tt.attitude]).tolist()
        self._t = 0.0
        self._trig: Trig | None = None  # sin, cos of the gravity gradient at the last sub-step's end
        self.cycle = 0
        self.outcome: EndState | None = None
        self._lens: Lens = "long"
        self._off_time = np.full(N_THRUSTERS, -np.inf)  # absolute switch-off time of each thruster
        self._gain = np.ones(N_THRUSTERS)  # 1 + ε of the current firing
        self._force = (0.0, 0.0, 0.0)
        self._torque = (0.0, 0.0, 0.0)
        self._mdot = 0.0
        self._params = truth_params(self._force, self._torque, self._mdot, self._target_L, self._target_inertia)
        self._any_on = False
        self._next_change = -math.inf if self._thruster_faults else math.inf  # a stuck thruster may act at once
        self._acc_sv = [0.0, 0.0, 0.0]  # Σ a h since the last epoch (accelerometer)
        self._acc_sm = [0.0, 0.0, 0.0]  # Σ a h t_mid
        self._acc_start: float | None = None
        self.epoch_increment: tuple[float, np.ndarray, np.ndarray] | None = None

    # --- state at the API boundary ------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._t

    @property
    def fuel(self) -> float:
        return self._y[ch.MASS] - c.EMPTY_MASS

    @property
    def fuel_used(self) -> float:
        return self._initial_fuel - self.fuel

    @property
    def lens(self) -> Lens:
        return self._lens

    def state_vector(self) -> np.ndarray:
        """Copy of the flat truth state (STATE(14) then the target quaternion), for logging and tests."""
        return np.array(self._y)

    def chase_truth(self) -> ChaseTruth:
        return ch.to_truth(self._t, self._y[:ch.STATE_SIZE])

    def target_truth(self) -> TargetTruth:
        q = np.array(self._y[ch.STATE_SIZE:])
        return TargetTruth(t=self._t, attitude=q, angular_momentum=np.array(self._target_L),
                           rate_body=target_rate_body(q, self._target_L, self._target_inertia))

    def tip_distance(self) -> float:
        """Chase fixture tip (HDC) to target fixture tip (HDT) now, m: what DOKCHK compares with DOKRAD and
        RunStatus.range reports, from the state itself (no ChaseTruth/TargetTruth copies, whose body rates the
        range does not need: ~40 µs a cycle in the sim node)."""
        y = self._y
        return tip_distance(y[ch.POS], y[ch.ATT], y[ch.STATE_SIZE:], self._geometry)

    # --- the cycle ------------------------------------------------------------------------------
    def begin_cycle(self) -> CycleInput:
        """Flashes at t₀ + k/30, IMU at the 4th, then advance to the command change t₀ + 22/30."""
        t0 = self._t
        flashes: list[FlashTruth] = []
        for k, lamp in enumerate(c.FLASH_SEQUENCE):
            if k:
                self._advance_to(t0 + k * c.FLASH_DT)
            flashes.append(FlashTruth(index=k, lamp=lamp, chase=self.chase_truth(), target=self.target_truth()))
        bias = self._imu_bias if self._imu_bias is not None and self.faults.started(flashes[-1].chase.t) else None
        imu = imu_sample(flashes[-1].chase, self._imu_cfg, self._rng_imu, bias)
        if self._accel_on:
            self._take_increment(self._t)
        lens = self._lens
        self._advance_to(t0 + c.COMMAND_OFFSET)
        return CycleInput(cycle=self.cycle, t0=t0, flashes=flashes, imu=imu, lens=lens)

    def end_cycle(self, command: ThrusterCommand) -> None:
        """Apply ``command`` (durations in s from now, lens) and advance POST_COMMAND_DT.

        Raises ValueError when the durations are not 14 finite non-negative numbers or the lens is unknown.
        """
        d = np.asarray(command.durations, dtype=float)
        if d.shape != (N_THRUSTERS,) or not np.all(np.isfinite(d)) or np.any(d < 0.0):
            raise ValueError(f"ThrusterCommand.durations must be {N_THRUSTERS} finite values >= 0, "
                             f"got {command.durations!r}")
        if command.lens not in ("long", "short"):
            raise ValueError(f"ThrusterCommand.lens must be 'long' or 'short', got {command.lens!r}")
        self._lens = command.lens
        eps = self._rng_thrust.standard_normal(N_THRUSTERS) * self._sigma_thrust
        self._gain = np.maximum(1.0 + eps, 0.0)
        if self._thrust_factor is not None and self.faults.started(self._t):
            self._gain = self._gain * self._thrust_factor
        self._off_time = np.where(d > 0.0, self._t + d, -np.inf)
        self._next_change = -math.inf  # re-evaluate the thrust at the next sub-step
        self.cycle += 1
        self._advance_to(self._t + c.POST_COMMAND_DT)

    def _take_increment(self, t_b: float) -> None:
        """``epoch_increment`` for the interval ending at ``t_b`` (None at the first epoch); start the next."""
        if self._acc_start is None:
            self.epoch_increment = None
        else:
            sv = np.array(self._acc_sv)
            self.epoch_increment = (self._acc_start, t_b * sv - np.array(self._acc_sm), sv)
        self._acc_start = t_b
        self._acc_sv = [0.0, 0.0, 0.0]
        self._acc_sm = [0.0, 0.0, 0.0]

    def _accumulate(self, y0: list[float], y1: list[float], t: float, h: float) -> None:
        f_body = np.array(self._force)
        a = 0.5 * (qt.dcm(np.array(y0[9:13])).T @ f_body + qt.dcm(np.array(y1[9:13])).T @ f_body)
        a = a / (0.5 * (y0[ch.MASS] + y1[ch.MASS]))
        t_mid = t + 0.5 * h
        for i in range(3):
            self._acc_sv[i] += float(a[i]) * h
            self._acc_sm[i] += float(a[i]) * h * t_mid

    def advance(self, dt: float) -> None:
        """Propagate both bodies by ``dt`` s (ValueError when dt is negative or not finite)."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"advance: dt must be finite and >= 0, got {dt!r}")
        self._advance_to(self._t + dt)

    # --- propagation ------------------------------------------------------------------------------
    def _deriv(self, t: float, y: list[float]) -> list[float]:
        """d(state)/dt (the reference form; ``_advance_to`` steps with :func:`.truth_rk4.truth_rk4_step`, the same
        arithmetic fused)."""
        return (ch.chase_derivative(t, y[:ch.STATE_SIZE], self._force, self._torque, self._mdot)
                + target_derivative(y[ch.STATE_SIZE:], self._target_L, self._target_inertia))

    def _update_thrust(self, t: float) -> None:
        """Force, torque and ṁ of the thrusters still on at t, and the next switch-off time."""
        on = self._off_time > t + _EPS_T
        if self._thruster_faults:
            on, self._next_change = self._stuck(on, t)
            self._any_on = bool(on.any())
        else:
            self._any_on = bool(on.any())
            self._next_change = float(self._off_time[on].min()) if self._any_on else math.inf
        force, torque, self._mdot = ch.thrust_effects(self._layout, np.where(on, self._gain, 0.0),
                                                      self._thrust_matrices)
        self._force, self._torque = tuple(force.tolist()), tuple(torque.tolist())
        self._params = truth_params(self._force, self._torque, self._mdot, self._target_L, self._target_inertia)

    def _stuck(self, on: np.ndarray, t: float) -> tuple[np.ndarray, float]:
        """The thrusters really on at ``t`` (the commanded ones, less the stuck-off, plus the stuck-on while they
        are stuck) and the next time that can change (a commanded switch-off or a fault's start or end)."""
        later = [e for e in self._fault_events if e > t + _EPS_T]
        next_change = min([float(self._off_time[on].min()) if on.any() else math.inf, *later])
        if self.faults.started(t):
            on = on & ~self._stuck_off
            if t + _EPS_T < self.faults.stuck_on_window()[1]:
                on = on | self._stuck_on
        return on, next_change

    def _advance_to(self, t_end: float) -> None:
        if self.outcome is not None:
            return
        t_end = min(t_end, self._time_limit)
        while t_end - self._t > _EPS_T:
            t = self._t
            if t >= self._next_change - _EPS_T:
                self._update_thrust(t)
            h = min(self._step, t_end - t, self._next_change - t)
            exhausted = False
            if self._any_on:
                fuel = self._y[ch.MASS] - c.EMPTY_MASS
                if fuel <= 0.0:
                    self._finish(Outcome.FUEL_EXHAUSTED)
                    return
                if -self._mdot * h >= fuel:
                    h = fuel / -self._mdot
                    exhausted = True
            y, self._trig = truth_rk4_step(t, self._y, h, self._params, self._trig)
            nc = 1.0 / math.sqrt(y[9] * y[9] + y[10] * y[10] + y[11] * y[11] + y[12] * y[12])
            tq = y[ch.STATE_SIZE:]
            nt = 1.0 / math.sqrt(tq[0] * tq[0] + tq[1] * tq[1] + tq[2] * tq[2] + tq[3] * tq[3])
            y[9:13] = [v * nc for v in y[9:13]]
            y[ch.STATE_SIZE:] = [v * nt for v in tq]
            if exhausted:
                y[ch.MASS] = c.EMPTY_MASS
            if self._accel_on and self._any_on:
                self._accumulate(self._y, y, t, h)
            self._y = y
            self._t = t + h if t_end - (t + h) > _EPS_T else t_end
            kind = self._check()
            if kind is None and exhausted:
                kind = Outcome.FUEL_EXHAUSTED
            if kind is None and self._t >= self._time_limit - _EPS_T:
                kind = Outcome.TIME_LIMIT
            if kind is not None:
                self._finish(kind)
                return
        if self._t >= self._time_limit - _EPS_T:
            self._finish(Outcome.TIME_LIMIT)

    def _metrics(self) -> DockingMetrics:
        ct, tt = self.chase_truth(), self.target_truth()
        return docking_metrics(ct.position, ct.velocity, ct.attitude, ct.rate_body, tt.attitude, tt.rate_body,
                               self._geometry)

    def _check(self) -> Outcome | None:
        """docked (tips within the radius) before crashed (bodies touch); None while the run goes on."""
        y = self._y
        rng = math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
        if rng > self._clear_range:  # neither tip reach nor bounding spheres: nothing can happen
            return None
        return detect(y[ch.POS], y[ch.ATT], y[ch.STATE_SIZE:], self._geometry, self._docking_radius)

    def stop(self, outcome: Outcome) -> None:
        """End the run from outside the truth (``target_lost``: the camera has not seen the aid for too long)."""
        if self.outcome is None:
            self._finish(outcome)

    def _finish(self, outcome: Outcome) -> None:
        m = self._metrics()
        self.outcome = EndState(outcome=outcome, t=self._t, closing_speed_mps=m.closing_speed_mps,
                                lateral_miss_m=m.lateral_miss_m, misalignment_deg=m.misalignment_deg,
                                fuel_used_kg=self.fuel_used, tip_distance_m=m.tip_distance_m)
