"""THRUST: one decision cycle's strategy (SETGOL → MODGOL → CONLAW → SELECT) from what guidance knows.

The report's THRUST (DOCK step 16) turns the estimates and RPY's errors into thruster forces through
STRAT, SETGOL, MODGOL, CONLAW and SELECT (docs/seed-digest.md §7; no bodies in the seed). Here the same chain serves
both the truth-fed oracle and the paper guidance: each builds a :class:`Knowledge` (truth or estimates,
all at the command time) and calls :func:`plan`.

Choices: the clearance used by the back-away test is the distance from the chase CoM to the target
cylinder (:func:`avrd_guidance.core.modgol.cylinder_distance`). Dead reckoning close in is also bounded by
time: after ``aid_loss_backaway_cycles`` consecutive cycles without a valid measurement of the aid inside
``aid_loss_backaway_range_m`` of estimated range, the chase backs away (radially, at ``backaway_speed_mps``)
until the aid is seen again (:func:`avrd_guidance.core.conlaw.aid_loss_backaway`). The position filter's σ
grows far slower than its true error while it dead-reckons beside a tumbling target (Monte Carlo, phase 3,
yaw 3000 deg/h: 6.5 m error against σ = 1.9 m after 60 blind cycles), so the σ test alone lets the chase
keep closing on a goal it believes it holds while the body sweeps into it. 40 cycles (~50 s) is a Monte
Carlo choice: docked runs at 1000–2000 deg/h are blind at most ~13 cycles inside 20 m, some 4000 deg/h
dockings ride out 35–65 blind cycles, and 20 cycles turned those into time limits.
The goal MODGOL substitutes is fixed in the primary frame (its velocity is zero); the aligned final
approach (contact-speed floor) is when the
straight path is clear, no misalignment allowance is added, and the fixture tips are within
``final_approach_m``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry, ThrusterLayout
from avrd_common.types import GuidanceStatus, Lens, ThrusterCommand

from ..config import GuidanceConfig
from .allocate import impulse_durations
from .conlaw import (
    Profile,
    aid_loss_backaway,
    attitude_control,
    attitude_control_quanta,
    chase_inertia_diag,
    needs_backaway,
    translation_control,
)
from .modgol import cylinder_distance, modify_goal
from .rpy import rpy_error_rates, rpy_errors
from .select import rate_quanta, whole_interval_firing
from .setgol import set_goal


@dataclass
class Knowledge:
    """What the strategy works from, at the command time (primary frame, SI)."""

    chase_pos: np.ndarray  # (3,)
    chase_vel: np.ndarray  # (3,)
    q_c: np.ndarray  # chase attitude (IMU)
    w_c_body: np.ndarray  # chase body rate (IMU)
    mass: float
    q_t: np.ndarray  # target attitude
    l_t: np.ndarray  # target angular momentum, primary frame
    w_t_body: np.ndarray  # target body rate used for the goal velocity and error rates
    pos_cov: np.ndarray  # (3, 3) position covariance (zeros for the oracle)
    aid_lost_cycles: int = 0  # consecutive cycles without a valid measurement of the aid (0 for the oracle)
    failed_thrusters: tuple[int, ...] = ()  # 0-based, declared failed by the FDI: the allocation avoids them


def plan(
    k: Knowledge,
    config: GuidanceConfig,
    layout: ThrusterLayout,
    geometry: Geometry,
    profile: Profile = "phase3",
    anticipate: bool = True,
    errors: np.ndarray | None = None,
) -> tuple[np.ndarray, GuidanceStatus]:
    """Durations (14,) and the status (cycle and time left to the caller) for one cycle.

    ``errors``: RPY's (roll, pitch, yaw), else computed now.
    """
    a_c, a_t = qt.dcm(k.q_c), qt.dcm(k.q_t)
    h_dt, h_dc = geometry.target_docking_tip, geometry.chase_docking_tip
    pos_state = np.concatenate([k.chase_pos, k.chase_vel])
    if errors is None:
        errors = rpy_errors(k.chase_pos, a_c, a_t, h_dt)
    # the old system (phase 2) steers its attitude to centre the lights in the image (§V.A); so does the
    # whole-interval allocation far out (centres_aid)
    centre = profile == "phase2" or centres_aid(float(qt.norm(k.chase_pos)), config)
    aid = (geometry.lamps, geometry.camera_offset) if centre else None
    rates = rpy_error_rates(pos_state, k.q_c, k.w_c_body, k.q_t, k.w_t_body, h_dt, aid=aid)

    goal_config = config
    if config.allocation == "table2":  # no allowance inside the attitude limit cycle whole quanta leave
        cycle_deg = float(np.degrees(np.max(_table2_stop(layout, k.mass, config)[1:])))
        goal_config = dataclasses.replace(config, misalign_start_deg=max(config.misalign_start_deg, cycle_deg),
                                          misalign_full_deg=max(config.misalign_full_deg, cycle_deg + 1.0))
    goal = set_goal(k.chase_pos, a_c, k.q_t, k.l_t, k.pos_cov, h_dt, h_dc, goal_config, anticipate,
                    rate_body=k.w_t_body, misalign_margin=profile == "phase3")
    mod = modify_goal(k.chase_pos, goal.position, config.safe_radius_m, config.detour_step_deg)
    goal_pos, goal_vel = mod.goal, (np.zeros(3) if mod.modified else goal.velocity)

    chase_tip = k.chase_pos + a_c.T @ h_dc
    tip_distance = float(qt.norm(chase_tip - goal.tip))
    clearance = float(cylinder_distance(a_t @ k.chase_pos, geometry.target_half_length, geometry.target_radius))
    sigma = float(np.sqrt(max(float(np.trace(k.pos_cov)), 0.0)))
    rng = float(qt.norm(k.chase_pos))
    back = needs_backaway(sigma, clearance, config) or aid_loss_backaway(k.aid_lost_cycles, rng, config)
    away = k.chase_pos / rng if back and rng > 0.0 else None
    final = (not mod.modified) and goal.misalign_allowance_m == 0.0 and tip_distance < config.final_approach_m
    floor = None
    if config.allocation == "table2":  # above half the axial whole-interval quantum, so it always fires
        floor = max(config.contact_speed_mps, 0.55 * float(layout.matrices[0][0, 0]) * c.CYCLE_DT / k.mass)
    tc = translation_control(
        k.chase_pos, k.chase_vel, goal_pos, goal_vel, a_c, k.mass, tip_distance, config, profile, final, away,
        floor,
    )
    torque_impulse, durations, fuel_trans = _allocate(tc.impulse_body, errors, rates, k.mass, config, layout,
                                                      k.failed_thrusters)

    mode = "box" if tc.in_box else "approach"
    mode = "backaway" if back else "detour" if mod.modified else "final" if final else mode
    status = GuidanceStatus(
        cycle=-1, t=float("nan"), mode=mode, goal=goal_pos, setgol_goal=goal.position, goal_velocity=goal_vel,
        range_m=rng, tip_distance_m=tip_distance, rpy_errors=np.asarray(errors, dtype=float),
        rpy_error_rates=np.asarray(rates, dtype=float), anticipation_s=goal.anticipation_s,
        standoff_m=goal.standoff_m, sigma_margin_m=goal.sigma_margin_m,
        misalign_allowance_m=goal.misalign_allowance_m, misalignment_deg=goal.misalignment_deg,
        modgol_closest_m=mod.closest_approach, clearance_m=clearance, sigma_m=sigma,
        aid_lost_cycles=int(k.aid_lost_cycles), dv_body=tc.dv_body, torque_impulse=torque_impulse,
    )
    _book_fuel(status, durations, fuel_trans, layout)
    return durations, status


def centres_aid(range_m: float, config: GuidanceConfig) -> bool:
    """Whether the attitude law centres the aid in the image rather than aligning with the docking axis: with
    whole-interval firing (``table2``) beyond ``table2_centre_aid_beyond_m``."""
    beyond = config.table2_centre_aid_beyond_m
    return config.allocation == "table2" and beyond > 0.0 and range_m > beyond


def _table2_stop(layout: ThrusterLayout, mass: float, config: GuidanceConfig) -> np.ndarray:
    """Per axis, the error (rad) inside which the whole-interval attitude law stops rather than turns: the travel
    while stopping plus the command latency, plus the deadband (:func:`.conlaw.attitude_control_quanta`)."""
    q = rate_quanta(layout, chase_inertia_diag(mass), c.CYCLE_DT)
    return q * (0.5 * c.CYCLE_DT + c.COMMAND_OFFSET - c.MEASUREMENT_OFFSET) + np.radians(config.att_deadband_deg)


def _allocate(impulse_body: np.ndarray, errors: np.ndarray, rates: np.ndarray, mass: float, config: GuidanceConfig,
              layout: ThrusterLayout, excluded: tuple[int, ...] = ()) -> tuple[np.ndarray, np.ndarray, float]:
    """(torque impulse asked for, durations, the fuel the translation alone would use) per ``config.allocation``.

    ``table2``: the attitude law's rate cap is one thruster's whole-interval rate change and its time constant the
    interval, and SELECT fires the nearest whole-interval set (:func:`.select.whole_interval_firing`); ``modern``:
    the configured law and proportional pulses (:func:`.allocate.impulse_durations`), around the ``excluded``
    (declared failed) thrusters; table2 ignores them (SELECT has no fault detection). The translation-only fuel
    (the same allocation with no torque asked) splits the cycle's fuel into translation and attitude.
    """
    inertia = chase_inertia_diag(mass)
    if config.allocation == "table2":
        t = c.CYCLE_DT
        latency = c.COMMAND_OFFSET - c.MEASUREMENT_OFFSET
        torque = attitude_control_quanta(errors, rates, inertia, rate_quanta(layout, inertia, t), t, latency, config)
        durations = whole_interval_firing(impulse_body, torque, layout, t, config.table2_torque_weight)
        trans_only = whole_interval_firing(impulse_body, np.zeros(3), layout, t, config.table2_torque_weight)
    else:
        torque = attitude_control(errors, rates, inertia, config)
        durations = impulse_durations(impulse_body, torque, layout, config.max_pulse_s, config.min_pulse_s, excluded)
        trans_only = impulse_durations(impulse_body, np.zeros(3), layout, config.max_pulse_s, config.min_pulse_s,
                                       excluded)
    return torque, durations, c.FUEL_PER_IMPULSE * float(layout.forces @ trans_only)


def _book_fuel(status: GuidanceStatus, durations: np.ndarray, fuel_translation: float, layout: ThrusterLayout) -> None:
    """The cycle's commanded fuel, split: translation (what the force request alone would use, at most the total)
    and attitude (the rest)."""
    total = c.FUEL_PER_IMPULSE * float(layout.forces @ np.asarray(durations, dtype=float))
    status.fuel_translation_kg = min(fuel_translation, total)
    status.fuel_attitude_kg = total - status.fuel_translation_kg


def unseen_dv(
    last: ThrusterCommand | None, layout: ThrusterLayout, t_from: float, t_to: float, a_c: np.ndarray, mass: float
) -> np.ndarray:
    """Velocity change (primary) from the part of the previous command fired between t_from and t_to.

    The estimate (or the oracle's truth) refers to the 4th flash; the previous command keeps firing after it
    until the new command time (docs/seed-digest.md §2), and neither the estimate nor the truth at the epoch
    contains it.
    """
    if last is None or not t_to > t_from:
        return np.zeros(3)
    on = np.clip(np.minimum(last.t + last.durations, t_to) - max(last.t, t_from), 0.0, None)
    return np.asarray(a_c, dtype=float).T @ (layout.matrices[0] @ on) / mass


def unseen_rate(last: ThrusterCommand | None, layout: ThrusterLayout, t_from: float, t_to: float,
                inertia_diag: np.ndarray) -> tuple[np.ndarray, float]:
    """(body-rate change, rad/s; its mean lag, s) from the part of the previous command fired between t_from and
    t_to: the IMU's rate refers to the 4th flash, and a whole-interval firing is still turning the chase until the
    new command time (half of it is unseen). The lag is when, on average, that change happened before t_to."""
    if last is None or not t_to > t_from:
        return np.zeros(3), 0.0
    start = np.maximum(last.t, t_from)
    end = np.minimum(last.t + np.asarray(last.durations, dtype=float), t_to)
    on = np.clip(end - start, 0.0, None)
    dw = (layout.matrices[1] @ on) / np.asarray(inertia_diag, dtype=float)
    total = float(on.sum())
    lag = float(np.sum(on * (t_to - 0.5 * (start + end)))) / total if total > 0.0 else 0.0
    return dw, lag


def lens_for_range(range_m: float, config: GuidanceConfig) -> Lens:
    """DOCK's lens switch: "long" beyond ``lens_switch_range_m`` of (estimated) range, "short" inside."""
    return "long" if range_m > config.lens_switch_range_m else "short"


def line_of_sight_errors(chase_pos: np.ndarray, q_c: np.ndarray, camera_offset: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) errors that point the camera at the target centre (eq [40]-[41] on the line of sight;
    no roll error: with the attitude unknown there is no aid to line the camera up with)."""
    p = qt.dcm(q_c) @ (-np.asarray(chase_pos, dtype=float)) - np.asarray(camera_offset, dtype=float)
    return np.array([0.0, np.arctan2(p[2], p[0]), np.arctan2(-p[1], p[0])])


def acquire(k: Knowledge, config: GuidanceConfig, layout: ThrusterLayout, geometry: Geometry,
            profile: Profile = "phase3") -> tuple[np.ndarray, GuidanceStatus]:
    """Acquisition, while the target's attitude is unknown (no valid estimate yet, or lost): hold a safe standoff
    (at least ``acquire_standoff_m``, never closer than now) with the relative velocity nulled, and point the
    camera at the target so the aid is imaged as soon as it turns into view; approach resumes when it is.

    With ``acquire_close_to_m`` > 0 (``modern``) the chase instead closes along the line of sight to that range
    (still never inside ``acquire_standoff_m``): far out an aid seen obliquely gives two poses that neither the
    image nor a weak prior tells apart (weak perspective), and from closer the rival pose no longer fits. The
    position estimate it flies on is valid (guidance holds otherwise), so closing is as safe as holding."""
    rng = float(np.linalg.norm(k.chase_pos))
    standoff = max(config.acquire_standoff_m, rng)
    if config.acquire_close_to_m > 0.0:
        standoff = max(config.acquire_standoff_m, min(rng, config.acquire_close_to_m))
    goal = k.chase_pos / rng * standoff if rng > 1e-6 else k.chase_pos.copy()
    a_c = qt.dcm(k.q_c)
    errors = line_of_sight_errors(k.chase_pos, k.q_c, geometry.camera_offset)
    dt = 0.5
    later = line_of_sight_errors(k.chase_pos + k.chase_vel * dt, qt.integrate_body_rate(k.q_c, k.w_c_body, dt),
                                 geometry.camera_offset)
    rates = np.arctan2(np.sin(later - errors), np.cos(later - errors)) / dt
    tc = translation_control(k.chase_pos, k.chase_vel, goal, np.zeros(3), a_c, k.mass, rng, config, profile)
    torque_impulse, durations, fuel_trans = _allocate(tc.impulse_body, errors, rates, k.mass, config, layout,
                                                      k.failed_thrusters)
    status = GuidanceStatus(cycle=-1, t=float("nan"), mode="acquire", goal=goal, setgol_goal=goal,
                            goal_velocity=np.zeros(3), range_m=rng, rpy_errors=errors, rpy_error_rates=rates,
                            aid_lost_cycles=int(k.aid_lost_cycles), dv_body=tc.dv_body, torque_impulse=torque_impulse)
    _book_fuel(status, durations, fuel_trans, layout)
    return durations, status
