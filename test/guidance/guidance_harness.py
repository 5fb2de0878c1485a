"""Minimal closed-loop truth harness for guidance tests (not the project's sim).

Point-mass chase + rigid-body attitude with the report's timing: a command decided at t0 + 0.7333 s acts
from then until the next command (DOCK steps 16–17); thrusters fire from the command time for their
durations. The target is torque-free about a principal axis (constant body rate). Integration is
semi-implicit Euler in ~0.1 s sub-steps (one boundary at the 4th flash), with each thruster's
impulse over a sub-step exact.

The guidance stages take one ``GuidanceInput`` per cycle: :class:`TruthFed` hands a guidance (the oracle) the
truth as a cycle's 4th flash, :class:`PerfectEstimates` hands a PaperGuidance the truth dressed as filter
outputs. :func:`guidance_config` resolves the vehicle model guidance assumes (the scenario layer's job).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry, ThrusterLayout
from avrd_common.types import (
    AttitudeEstimate,
    ChaseTruth,
    CycleInput,
    FlashTruth,
    GuidanceInput,
    GuidanceStatus,
    ImuSample,
    NavMeasurement,
    PositionEstimate,
    TargetTruth,
    ThrusterCommand,
)
from avrd_common.vehicle import VehicleModel
from avrd_guidance.config import GuidanceConfig
from avrd_guidance.core.conlaw import chase_inertia_diag
from avrd_guidance.core.modgol import cylinder_distance

StepFn = Callable[[int, float, ChaseTruth, TargetTruth], ThrusterCommand]
CHASE_BOUND = float(np.sqrt(3.0))  # bounding sphere of the 2 m cube


def guidance_config(config: GuidanceConfig | None = None, side_thrust: float = c.SIDE_THRUST_PHASE3,
                    mass: float = c.EMPTY_MASS + c.INITIAL_FUEL) -> GuidanceConfig:
    """``config`` with the vehicle model resolved as the scenario layer would. Default: GuidanceConfig with the
    proportional-pulse allocation (``modern``), which the control laws' own tests are about; SELECT/TABLE2's
    whole-interval firing (the report's, the profiles' default) has its own tests."""
    return dataclasses.replace(config or GuidanceConfig(allocation="modern"),
                               vehicle=VehicleModel(mass, side_thrust, c.AXIAL_THRUST))


def cycle_input(cycle: int, t_cmd: float, chase: ChaseTruth, target: TargetTruth) -> CycleInput:
    """A cycle whose command time is ``t_cmd`` and whose 4th-flash truth is (``chase``, ``target``)."""
    flashes = [FlashTruth(k, lamp, chase, target) for k, lamp in enumerate(c.FLASH_SEQUENCE)]
    imu = ImuSample(chase.t, chase.attitude.copy(), chase.rate_body.copy())
    return CycleInput(cycle=cycle, t0=t_cmd - c.COMMAND_OFFSET, flashes=flashes, imu=imu, lens="long")


class TruthFed:
    """A truth-fed guidance (the oracle) as a harness step: the truth handed over as the cycle's 4th flash."""

    def __init__(self, guidance) -> None:
        self.guidance = guidance
        self.statuses: list[GuidanceStatus] = []

    def step(self, cycle: int, t_cmd: float, chase: ChaseTruth, target: TargetTruth) -> ThrusterCommand:
        out = self.guidance.step(GuidanceInput(truth=cycle_input(cycle, t_cmd, chase, target)))
        self.statuses.append(out.status)
        return out.command


@dataclass
class RunResult:
    docked: bool = False
    crashed: bool = False
    t: float = 0.0
    fuel: float = 0.0
    min_clearance: float = float("inf")
    contact_speed: float = float("nan")
    misalignment_deg: float = float("nan")
    final_tip_distance: float = float("nan")
    modes: list[str] = field(default_factory=list)
    durations_ok: bool = True


def pointing_attitude(chase_pos: np.ndarray) -> np.ndarray:
    """Chase attitude with +x at the target centre and z as near primary +z as possible."""
    x = -np.asarray(chase_pos, dtype=float) / np.linalg.norm(chase_pos)
    up = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y = np.cross(up, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    return qt.from_dcm(np.vstack([x, y, z]))  # rows: body axes in primary = A(q)


def run(
    step: StepFn,
    layout: ThrusterLayout,
    geometry: Geometry,
    chase_pos: np.ndarray,
    target_q0: np.ndarray,
    target_rate_deg_h: np.ndarray = (0.0, 0.0, 0.0),
    chase_vel: np.ndarray = (0.0, 0.0, 0.0),
    chase_q: np.ndarray | None = None,
    mass: float = c.EMPTY_MASS + c.INITIAL_FUEL,
    t_max: float = c.TIME_LIMIT,
    on_epoch: Callable[[ChaseTruth, TargetTruth], None] | None = None,
) -> RunResult:
    """Fly ``step`` until docking, a collision or ``t_max``; ``on_epoch`` gets the truth at each 4th flash."""
    r = np.asarray(chase_pos, dtype=float).copy()
    v = np.asarray(chase_vel, dtype=float).copy()
    q = pointing_attitude(r) if chase_q is None else np.asarray(chase_q, dtype=float)
    w = np.zeros(3)
    w_t = np.asarray(target_rate_deg_h, dtype=float) * c.DEG_H_TO_RAD_S
    inertia_t = np.asarray(c.TARGET_INERTIA_DIAG)
    m0 = mass
    fm, tm = layout.force_matrix, layout.torque_matrix
    res = RunResult()
    t = c.COMMAND_OFFSET
    # sub-step boundaries from the command time: 6 steps to the next 4th flash (0.6 s), 6 to the next command
    to_epoch = c.CYCLE_DT - c.COMMAND_OFFSET + c.MEASUREMENT_OFFSET
    edges = np.concatenate([np.linspace(0.0, to_epoch, 7), np.linspace(to_epoch, c.CYCLE_DT, 7)[1:]])
    cycle = 0

    def target_at(tt: float) -> TargetTruth:
        q_t = qt.integrate_body_rate(target_q0, w_t, tt)
        return TargetTruth(tt, q_t, qt.dcm(q_t).T @ (inertia_t * w_t), w_t.copy())

    while t < t_max:
        tgt = target_at(t)
        cmd = step(cycle, t, ChaseTruth(t, r.copy(), v.copy(), q.copy(), w.copy(), mass), tgt)
        d = np.asarray(cmd.durations, dtype=float)
        res.durations_ok &= bool(d.shape == (14,) and np.all((d >= 0) & (d <= c.CYCLE_DT + 1e-12)))
        res.modes.append(cmd.mode)
        for i in range(len(edges) - 1):
            ts, dt = t + edges[i], edges[i + 1] - edges[i]
            frac = np.clip(np.minimum(d, edges[i + 1]) - edges[i], 0.0, dt) / dt
            inertia = chase_inertia_diag(mass)
            a = qt.dcm(q).T @ (fm @ frac) / mass
            r = r + v * dt + 0.5 * a * dt * dt
            v = v + a * dt
            w = w + (tm @ frac - np.cross(w, inertia * w)) / inertia * dt
            q = qt.integrate_body_rate(q, w, dt)
            mass -= c.FUEL_PER_IMPULSE * float(layout.forces @ frac) * dt
            tgt = target_at(ts + dt)
            a_t = qt.dcm(tgt.attitude)
            clear = float(cylinder_distance(a_t @ r, geometry.target_half_length, geometry.target_radius))
            res.min_clearance = min(res.min_clearance, clear - CHASE_BOUND)
            if clear < CHASE_BOUND:
                res.crashed = True
            tip_t = a_t.T @ geometry.target_docking_tip
            tip_c = r + qt.dcm(q).T @ geometry.chase_docking_tip
            if np.linalg.norm(tip_c - tip_t) < c.DOCKING_RADIUS:
                w_prim = a_t.T @ w_t
                v_tip_t = np.cross(w_prim, tip_t)
                v_tip_c = v + np.cross(qt.dcm(q).T @ w, tip_c - r)
                res.docked = True
                res.t = ts + dt
                res.contact_speed = float(np.linalg.norm(v_tip_c - v_tip_t))
                res.final_tip_distance = float(np.linalg.norm(tip_c - tip_t))
                chase_x = qt.dcm(q).T @ np.array([1.0, 0, 0])
                res.misalignment_deg = float(np.degrees(np.arccos(np.clip(-chase_x @ (a_t.T @ [1.0, 0, 0]), -1, 1))))
                res.fuel = m0 - mass
                return res
            if res.crashed:
                res.t, res.fuel = ts + dt, m0 - mass
                return res
            if on_epoch is not None and i == 5:
                on_epoch(ChaseTruth(ts + dt, r.copy(), v.copy(), q.copy(), w.copy(), mass), tgt)
        t += c.CYCLE_DT
        cycle += 1
    res.t, res.fuel = t, m0 - mass
    return res


class PerfectEstimates:
    """Feeds a PaperGuidance with the truth at each 4th flash dressed as filter outputs (tiny covariances).

    The measurement epoch is put 0.1 s after the cycle's first flash, so guidance's command time is ``t_cmd``.
    """

    def __init__(self, guidance, pos_sigma: float = 0.02, drop_attitude: bool = False) -> None:
        self.guidance = guidance
        self.pos_sigma = pos_sigma
        self.drop_attitude = drop_attitude
        self.epoch: tuple[ChaseTruth, TargetTruth] | None = None
        self.statuses: list[GuidanceStatus] = []

    def on_epoch(self, chase: ChaseTruth, target: TargetTruth) -> None:
        self.epoch = (chase, target)

    def step(self, cycle: int, t_cmd: float, chase: ChaseTruth, target: TargetTruth) -> ThrusterCommand:
        ch, tg = self.epoch if self.epoch is not None else (chase, target)
        cov = np.diag([self.pos_sigma**2] * 3 + [1e-6] * 3)
        pos = PositionEstimate(cycle, ch.t, np.concatenate([ch.position, ch.velocity]), cov)
        att = AttitudeEstimate(cycle, tg.t, np.concatenate([tg.attitude, tg.angular_momentum]), np.eye(7) * 1e-6)
        imu = ImuSample(ch.t, ch.attitude, ch.rate_body)
        t_meas = t_cmd - c.COMMAND_OFFSET + c.MEASUREMENT_OFFSET
        meas = NavMeasurement(cycle, t_meas, True, target_attitude=tg.attitude.copy(), imu=imu)
        out = self.guidance.step(GuidanceInput(meas, pos, None if self.drop_attitude else att))
        self.statuses.append(out.status)
        return out.command
