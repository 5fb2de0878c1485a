"""Scenario section owned by guidance: deadbands, gains, caps and margins (validated by avrd_common.schema).

The seed gives the structure (SETGOL's anticipation 0.2 s/m up to 20 s, 2σ margin beyond 12 m, 0–19.5 m
misalignment allowance, CONLAW's goal box and widened deadband, the 15 m lens switch) but none of the
CONLAW/SELECT/THRUST values (docs/seed-digest.md §4.7, §8); every other default below is a documented choice.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from avrd_common import constants as c
from avrd_common.schema import ConfigError
from avrd_common.vehicle import VehicleModel

Vec3 = tuple[float, float, float]


def _f(default: Any, doc: str, lo: float | None = None, hi: float | None = None) -> Any:
    """A schema field: default, doc and optional bounds (``metadata`` min/max/doc of avrd_common.schema)."""
    meta: dict[str, Any] = {"doc": doc}
    if lo is not None:
        meta["min"] = lo
    if hi is not None:
        meta["max"] = hi
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class GuidanceConfig:
    """Guidance parameters shared by the oracle and the paper guidance (THRUST, SETGOL, MODGOL, CONLAW)."""

    # --- attitude control (CONLAW, on RPY's errors) ----------------------------------------------
    att_deadband_deg: float = _f(1.0, "yaw/pitch/roll error deadband, deg", 0.0, 30.0)
    att_rate_deadband_deg_s: float = _f(0.08, "attitude rate error deadband, deg/s", 0.0, 5.0)
    att_time_constant_s: float = _f(4.0, "rate command = −error / this time constant, s", 0.5, 100.0)
    att_rate_max_deg_s: float = _f(2.0, "attitude rate command cap, deg/s", 0.01, 20.0)
    # --- translation control (CONLAW) ------------------------------------------------------------
    desired_time_s: float = _f(10.0, "CONLAW desired time to reach the goal box, s", 1.0, 300.0)
    speed_max_mps: float = _f(2.0, "closing speed cap at long range, m/s", 0.01, 20.0)
    speed_cap_time_s: float = _f(25.0, "speed cap = fixture-tip distance / this, s (0.2 m/s at 5 m)", 1.0, 1000.0)
    contact_speed_mps: float = _f(0.06, "minimum closing speed on the aligned final approach, m/s", 0.0, 0.5)
    final_approach_m: float = _f(3.0, "tip distance inside which the contact-speed floor applies, m", 0.0, 50.0)
    box_min_m: float = _f(0.05, "goal box half-width floor, m", 0.0, 10.0)
    box_frac_phase3: float = _f(0.05, "phase3 (widened) goal box half-width per metre of tip distance", 0.0, 1.0)
    box_frac_phase2: float = _f(0.01, "phase2 (narrow) goal box half-width per metre of tip distance", 0.0, 1.0)
    dv_deadband_phase3_mps: float = _f(0.03, "phase3 (widened) velocity-error deadband per axis, m/s", 0.0, 1.0)
    dv_deadband_phase2_mps: float = _f(0.01, "phase2 (narrow) velocity-error deadband per axis, m/s", 0.0, 1.0)
    # --- goal selection (SETGOL) -----------------------------------------------------------------
    anticipation_s_per_m: float = _f(0.2, "SETGOL anticipation per metre of range, s/m", 0.0, 10.0)
    anticipation_max_s: float = _f(20.0, "SETGOL anticipation cap, s", 0.0, 600.0)
    standoff_extra_m: float = _f(0.0, "standoff added to the fixture lengths, m", 0.0, 50.0)
    sigma_margin_range_m: float = _f(12.0, "range beyond which the 2σ safety margin applies, m", 0.0, 1000.0)
    sigma_margin_k: float = _f(2.0, "safety margin in σ of the position estimate", 0.0, 10.0)
    misalign_allowance_max_m: float = _f(19.5, "misalignment allowance at full misalignment, m", 0.0, 100.0)
    misalign_start_deg: float = _f(3.0, "misalignment below which no allowance is added, deg", 0.0, 180.0)
    misalign_full_deg: float = _f(45.0, "misalignment at which the full allowance applies, deg", 0.0, 180.0)
    # --- path modification (MODGOL) --------------------------------------------------------------
    safe_radius_m: float = _f(12.0, "MODGOL safe radius around the target centre, m", 1.0, 500.0)
    detour_step_deg: float = _f(20.0, "minimum advance of the MODGOL goal along the circle, deg", 1.0, 90.0)
    # --- dead reckoning (CONLAW back-away) -------------------------------------------------------
    backaway_sigma_k: float = _f(2.0, "back away when this many σ exceed the clearance to the target", 0.0, 10.0)
    backaway_speed_mps: float = _f(0.3, "back-away speed, m/s", 0.0, 5.0)
    aid_loss_backaway_cycles: int = _f(
        40, "back away after this many consecutive cycles without a valid aid measurement (0: never)", 0, 10000
    )
    aid_loss_backaway_range_m: float = _f(
        20.0, "the blind back-away applies inside this estimated range, m", 0.0, 1000.0
    )
    # --- acquisition (the target's attitude unknown) ---------------------------------------------
    acquire_standoff_m: float = _f(
        25.0, "while the target's attitude is unknown (estimate not valid) hold at least this far, pointing at it, m",
        0.0, 1000.0)
    acquire_close_to_m: float = _f(
        0.0, "while the target's attitude is unknown, close to this range (never nearer than acquire_standoff_m) "
             "instead of holding where the chase is: a far aid seen obliquely gives two poses the prior cannot tell "
             "apart (0: hold, the default)", 0.0, 1000.0)
    table2_att_cycles: float = _f(
        2.0, "table2: the attitude law's time constant in decision intervals (its rate cap is one thruster's "
             "whole-interval rate change)", 0.5, 20.0)
    table2_centre_aid_beyond_m: float = _f(
        25.0, "table2: beyond this estimated range the attitude law centres the aid in the image (as the old system "
              "always did) instead of aligning with the docking axis: whole-quanta limit cycles leave no room for "
              "the aid's offset in the field of view (0: never)", 0.0, 1000.0)
    table2_torque_weight: float = _f(
        1.0, "table2: weight of a torque error against a force error (in quanta) when SELECT's set is chosen", 0.0,
        100.0)
    # --- thrusters, lens, bookkeeping ------------------------------------------------------------
    allocation: Literal["table2", "modern"] = field(
        default="modern",
        metadata={"doc": "modern: proportional pulses of 10 ms to one interval (core/allocate.py) | table2: the "
                         "report's SELECT/TABLE2, each thruster on or off for the whole decision interval (CONLAW's "
                         "impulses rounded to whole quanta; core/select.py). The profiles fly modern: with our CONLAW "
                         "(the report's is not in the seed) whole-interval firing loses the aid too often (README)"},
    )
    fault_detection: bool = field(
        default=True,
        metadata={"doc": "modern allocation: detect and isolate a failed (stuck-off) torque thruster from the IMU "
                         "rates (core/thruster_fdi.py) and allocate around it (a project addition; changes nothing "
                         "until a thruster is declared failed) | false: keep commanding it. table2 (SELECT) has no "
                         "fault detection"},
    )
    min_pulse_s: float = _f(0.01, "shortest thruster pulse, s", 0.0, 0.5)
    max_pulse_s: float = _f(c.CYCLE_DT, "longest pulse (≤ the decision cycle), s", 0.0, c.CYCLE_DT)
    lens_switch_range_m: float = _f(c.LENS_SWITCH_RANGE, "long lens beyond this estimated range, short inside, m", 0.0)
    target_inertia_diag: Vec3 = _f(c.TARGET_INERTIA_DIAG, "target inertia assumed by guidance (ININV⁻¹), kg·m²", 1e-9)
    vehicle: VehicleModel = field(default_factory=VehicleModel)

    def validate(self, path: str) -> None:
        def name(key: str) -> str:
            return f"{path}.{key}" if path else key

        if self.misalign_full_deg <= self.misalign_start_deg:
            raise ConfigError(name("misalign_full_deg"), "must exceed misalign_start_deg")
        if self.min_pulse_s > self.max_pulse_s:
            raise ConfigError(name("min_pulse_s"), "must not exceed max_pulse_s")
