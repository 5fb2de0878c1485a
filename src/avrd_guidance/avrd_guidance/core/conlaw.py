"""CONLAW: translational and attitude control laws producing body impulses (the seed has no CONLAW body).

Report (§IV, §VI.B, DOCK's variable list): CONLAW drives the chase into a goal "box" with upper and
lower limits within a desired time; the new (Phase 3) law uses a widened deadband, the largest single
fuel saver against slowly tumbling targets; attitude is controlled on RPY's yaw, pitch and roll errors;
the guidance must back away when confidence in the position estimate decays (§II, dead reckoning).

Design (choices, documented):

* Translation: the goal box is centred on the goal with half-width max(box_min, frac × tip distance)
  per chase axis (frac widened in phase 3). Outside the box the velocity command is (goal − x)/T_d
  relative to the goal's own velocity, capped at clip(tip distance / τ_cap, v_contact, v_max); on the
  aligned final approach a closing-speed floor ``contact_speed_mps`` keeps the chase moving to contact.
  The velocity error is zeroed per axis inside a deadband (widened in phase 3), and the impulse is
  m Δv: a deadbeat bang-bang pulse sized from the velocity error, mass and thrust by
  :func:`avrd_guidance.core.allocate.impulse_durations`.
* Back-away: when k·σ of the position estimate exceeds the chase's clearance to the target surface,
  the velocity command is radially away from the target at ``backaway_speed_mps``.
* Blind back-away: also after ``aid_loss_backaway_cycles`` consecutive cycles without a valid measurement
  inside ``aid_loss_backaway_range_m`` (dead reckoning close to a tumbling body is trusted only briefly).
* Attitude, per axis: no action inside the error and rate deadbands; otherwise a rate command
  −clip(e/τ, ±ω_max) (zero inside the error deadband), and an angular impulse I (ω_cmd − ė).
* Chase inertia: INERCV + FULDIS (m − MEMPTV) (INIPAR, docs/seed-digest.md §3.2).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb

from ..config import GuidanceConfig

Profile = Literal["phase3", "phase2"]


def chase_inertia_diag(mass: float) -> np.ndarray:
    """Chase principal inertia (kg·m²) for the current mass: INERCV + FULDIS·(m − MEMPTV) (rigid_body)."""
    return rb.chase_inertia_diag(mass)


def deadbands(config: GuidanceConfig, profile: Profile) -> tuple[float, float]:
    """(goal-box fraction of range, velocity deadband m/s): widened for phase 3, narrow for phase 2."""
    if profile == "phase2":
        return config.box_frac_phase2, config.dv_deadband_phase2_mps
    return config.box_frac_phase3, config.dv_deadband_phase3_mps


def speed_cap(tip_distance: float, config: GuidanceConfig) -> float:
    """Closing-speed cap: tip distance / τ_cap, between the contact speed and the long-range maximum."""
    cap = min(tip_distance / config.speed_cap_time_s, config.speed_max_mps)
    return float(max(cap, config.contact_speed_mps))


@dataclass
class TranslationCommand:
    """CONLAW translation output."""

    impulse_body: np.ndarray  # N·s, chase axes
    v_cmd: np.ndarray  # commanded velocity relative to the goal, primary frame
    dv_body: np.ndarray  # velocity change asked for (after the deadband), chase axes
    in_box: bool
    backing_away: bool


def translation_control(
    chase_pos: np.ndarray,
    chase_vel: np.ndarray,
    goal: np.ndarray,
    goal_vel: np.ndarray,
    a_c: np.ndarray,
    mass: float,
    tip_distance: float,
    config: GuidanceConfig,
    profile: Profile = "phase3",
    final_approach: bool = False,
    backaway_dir: np.ndarray | None = None,
    contact_speed_mps: float | None = None,
) -> TranslationCommand:
    """Velocity command toward the goal box (or away, when ``backaway_dir`` is given) → body impulse.

    ``contact_speed_mps`` overrides the configured closing-speed floor of the final approach (the whole-interval
    allocation needs one above half its axial quantum, or the chase would stop short: nothing smaller fires).
    """
    floor = config.contact_speed_mps if contact_speed_mps is None else float(contact_speed_mps)
    frac, dv_db = deadbands(config, profile)
    a_c = np.asarray(a_c, dtype=float)
    err = np.asarray(goal, dtype=float) - np.asarray(chase_pos, dtype=float)
    box = max(config.box_min_m, frac * tip_distance)
    err_b = a_c @ err
    in_box = bool(np.all(np.abs(err_b) <= box))
    goal_vel = np.asarray(goal_vel, dtype=float)
    if backaway_dir is not None:
        v_cmd = np.asarray(backaway_dir, dtype=float) * config.backaway_speed_mps
        v_des = v_cmd
    else:
        err_b = np.where(np.abs(err_b) > box, err_b, 0.0)
        v_cmd = a_c.T @ (err_b / config.desired_time_s)
        speed = qt.norm(v_cmd)
        wanted = min(speed, speed_cap(tip_distance, config))
        if final_approach:
            wanted = max(wanted, floor)
        if speed > 0.0:
            v_cmd *= wanted / speed
        v_des = goal_vel + v_cmd
    dv_b = a_c @ (v_des - np.asarray(chase_vel, dtype=float))
    dv_b = np.where(np.abs(dv_b) >= dv_db, dv_b, 0.0)
    return TranslationCommand(float(mass) * dv_b, v_cmd, dv_b, in_box, backaway_dir is not None)


def needs_backaway(sigma: float, clearance: float, config: GuidanceConfig) -> bool:
    """Dead-reckoning back-away test: k·σ of the position estimate larger than the clearance to the target."""
    return bool(config.backaway_sigma_k * sigma > clearance)


def aid_loss_backaway(aid_lost_cycles: int, range_m: float, config: GuidanceConfig) -> bool:
    """Dead-reckoning time limit: back away after too many cycles without the aid, close to the target.

    The filter's σ understates its error while it dead-reckons close in (its error grows ~3× faster), so
    the σ test of :func:`needs_backaway` fires too late; a blind spell longer than
    ``aid_loss_backaway_cycles`` within ``aid_loss_backaway_range_m`` of estimated range backs away instead.
    ``aid_loss_backaway_cycles`` = 0 disables the rule.
    """
    n = int(config.aid_loss_backaway_cycles)
    return bool(n > 0 and aid_lost_cycles >= n and range_m < config.aid_loss_backaway_range_m)


def attitude_control(
    errors: np.ndarray, error_rates: np.ndarray, inertia_diag: np.ndarray, config: GuidanceConfig,
    rate_max: np.ndarray | None = None, time_constant_s: float | None = None,
) -> np.ndarray:
    """Angular impulse (N·m·s, chase axes) from (roll, pitch, yaw) errors and their rates (rad, rad/s).

    ``rate_max`` (rad/s per axis) and ``time_constant_s`` override the configured cap and time constant: the
    whole-interval (``table2``) allocation sizes them to its quanta (one thruster's rate change per interval, the
    interval itself), so the request is whole quanta or nothing.
    """
    e = np.asarray(errors, dtype=float)
    ed = np.asarray(error_rates, dtype=float)
    db_e = np.radians(config.att_deadband_deg)
    db_r = np.radians(config.att_rate_deadband_deg_s)
    w_max = np.radians(config.att_rate_max_deg_s) if rate_max is None else np.asarray(rate_max, dtype=float)
    tau = config.att_time_constant_s if time_constant_s is None else float(time_constant_s)
    if e.shape == ed.shape == (3,) and np.ndim(w_max) == 0:  # per axis on floats: the same bits, a third the time
        lim = float(w_max)
        out = []
        for ei, edi in zip(e.tolist(), ed.tolist(), strict=True):
            outside = abs(ei) > db_e
            w_cmd = -_clip(ei / tau, -lim, lim) if outside else 0.0
            dwi = w_cmd - edi
            quiet = (not outside and abs(edi) <= db_r) or abs(dwi) <= db_r
            out.append(0.0 if quiet else dwi)
        return np.asarray(inertia_diag, dtype=float) * np.array(out)
    outside_a = np.abs(e) > db_e
    w_cmd_a = np.where(outside_a, -np.clip(e / tau, -w_max, w_max), 0.0)
    dw = w_cmd_a - ed
    quiet_a = (~outside_a & (np.abs(ed) <= db_r)) | (np.abs(dw) <= db_r)
    dw = np.where(quiet_a, 0.0, dw)
    return np.asarray(inertia_diag, dtype=float) * dw


def _clip(x: float, lo: float, hi: float) -> float:
    """``np.clip`` of one float, as numpy's float loop does it (NaN kept; max(x, lo) then min(·, hi), each keeping
    its second operand on a tie, so signed zeros come out as numpy's)."""
    if x != x:
        return x
    y = x if x > lo else lo
    if y != y:
        return y
    return y if y < hi else hi


def attitude_control_quanta(errors: np.ndarray, error_rates: np.ndarray, inertia_diag: np.ndarray,
                            rate_quanta: np.ndarray, interval_s: float, latency_s: float,
                            config: GuidanceConfig) -> np.ndarray:
    """Angular impulse (N·m·s, chase axes) for whole-interval firing (``allocation: table2``): bang-bang in whole
    rate quanta q (one thruster's rate change over an interval, :func:`.select.rate_quanta`).

    Per axis the wanted rate is one quantum toward zero error while the error is larger than what stopping costs
    — q (Δt/2 + latency): the travel during the stopping interval and the command latency — plus the error
    deadband, and zero inside; the impulse asks for the rate change, which SELECT rounds to whole quanta. So a
    correction is a fire-coast-stop sequence and the limit cycle stays about one quantum's travel wide (≈ 5°
    with 160 N at 0.75 m on the chase), instead of the overshoot a proportional law gives with such quanta.
    """
    e = np.asarray(errors, dtype=float)
    ed = np.asarray(error_rates, dtype=float)
    q = np.asarray(rate_quanta, dtype=float)
    stop = q * (0.5 * interval_s + latency_s) + np.radians(config.att_deadband_deg)
    w_cmd = np.where(np.abs(e) > stop, -np.sign(e) * q, 0.0)
    return np.asarray(inertia_diag, dtype=float) * (w_cmd - ed)

