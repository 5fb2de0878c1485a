"""What a profile (the report's "old" Phase 2 or "new" Phase 3 system, or ``modern``) changes, in one place.

A profile is a set of scenario defaults: the same nodes run all of them. ``PROFILE_DEFAULTS`` are merged *under*
the scenario's own values, so an explicit setting always wins.

``modern`` is the Phase 3 system with this project's improvements, each a named option that can be switched
back one by one (the side-by-side tables say what each buys):

* ``vision.sensor_model: modern`` — today's sub-pixel camera instead of the 1984 video chain, with a 50 mm long
  lens (10°) and a 5.2 mm short one (80°) instead of DOCK's 30 and 25 mm (the wide short lens keeps the aid in
  view to contact);
* ``vision.reported_noise: geometric`` — each measurement's R from its own geometry, σ² (HᵀH)⁻¹ with the fitted
  centroid σ (avrd_vision.core.interpretation.covariance), instead of range-only curves;
* ``vision.frontal_choice: refuse`` — with no prior at all, two mirror poses of an obliquely seen aid are refused
  instead of taking the more frontal one (a coin flip): the next cycle's prior, the position the RF aid holds,
  tells them apart by where each puts the target (avrd_vision.core.interpretation.choice; a start on the wrong
  mirror crashed one of 80 uniform-phase runs);
* ``vision.motion_model: predicted`` — the lamps referred to the 4th-flash epoch with the estimated motion
  (avrd_vision.core.motion), which removes the range-closing bias of DOCK's centre-lamp compensation;
* ``guidance.allocation: modern`` — proportional pulses of 10 ms to one interval instead of SELECT/TABLE2's
  whole-interval on/off firing;
* the filters' state noise **derived** from what their models leave out, instead of the report's constants
  (which cover a 1984 truth model's simplifications): the attitude filter's RK2 over 1.23 s against a
  torque-free truth has a local error ≈ (ω Δt)³/12 ≤ 1.2e-6 rad at 4000 deg/h, so Q_q = 1e-12 per cycle
  (quaternion²) and Q_L = 1e-6 (N·m·s)² (a numerical floor: L is exactly constant); the position filter's
  linear differential gravity and per-firing thrust model are the truth's own, and what is left
  (quadratic gravity terms ~1e-10 m/s² at 300 m, the mass bookkeeping) is far below Q_r = 1e-8 m² and
  Q_v = 1e-9 (m/s)² per cycle;
* ``sensors.rf.enabled``, ``sensors.accelerometer.enabled`` — the report's §III.B auxiliary RF range/direction
  aid and precision accelerometers (issue 13 §2, §3; avrd_sim.core.aux_sensors), fused by the position filter;
* ``target.aid_set: ldef`` — the report's §III.B multiple docking aids (issue 13 §1; avrd_common.aids): seven aids,
  the flight software commanding the one most squarely facing the camera each cycle (``single``: the docking-face
  aid alone).
* the approach the better knowledge affords (:data:`MODERN_GUIDANCE`; ``guidance.*``, each switchable): a faster
  transit (``speed_max_mps`` 3 instead of 2, ``speed_cap_time_s`` 15 instead of 25: the phase 3 values were set for
  an estimate that doubts itself near a turning aid); no misalignment allowance below 6° instead of 3°
  (``misalign_start_deg``: with the widened deadband the chase rides a few decimetres off the docking axis, which
  reads as 4–6° of misalignment, and a 3° start kept it hovering a metre short of contact for minutes at
  2000 deg/h); and acquisition that closes to 60 m along the line of sight instead of holding where it is
  (``acquire_close_to_m``: at 290 m an aid seen obliquely gives two poses no prior separates; one uniform start
  held there for 124 s).
"""
from __future__ import annotations

from typing import Any, Literal

from . import constants as c

MODERN_GUIDANCE: dict[str, float] = {"speed_max_mps": 3.0, "speed_cap_time_s": 15.0, "misalign_start_deg": 6.0,
                                     "acquire_close_to_m": 60.0}
"""The ``modern`` profile's guidance settings beyond the allocation (module docstring); each is a ``guidance.*``
key, so ``--set guidance.KEY=VALUE`` switches it back (the phase 3 values: 2.0, 25.0, 3.0 and 0)."""

PROFILE_DEFAULTS: dict[str, dict[str, Any]] = {
    # new system: broadcast camera, 2.25:1 thrusters, attitude filter, anticipating guidance (§I, §III)
    "phase3": {"vision": {"camera": "broadcast"}},
    # old system: 128-line camera, 8:1 fore/aft to side thrust, no target-attitude filter (§II, §III.D-E), and none
    # of what the report lists as Phase 3 additions: no MPROVE (closed-form interpretation), the old R (equal,
    # uncorrelated axes) and the old thrust uncertainty (larger, equal in every direction; digest §4.4)
    "phase2": {
        "vision": {"camera": "line128", "interpretation": "closed_form", "reported_noise": "paper_old"},
        "chase": {"side_thrust_n": c.SIDE_THRUST_PHASE2},
        "estimation": {"attitude": {"enabled": False},
                       "position": {"thrust_error_model": "isotropic", "thrust_rel_sigma": 0.06,
                                    "rotation_aware": False}},
    },
    # phase 3 with this project's improvements (module docstring)
    "modern": {
        "vision": {"camera": "broadcast", "sensor_model": "modern", "reported_noise": "geometric",
                   "motion_model": "predicted", "focal_long_m": 0.050, "focal_short_m": 0.0052,
                   "frontal_choice": "refuse"},
        "estimation": {
            "attitude": {"q_diag": (1e-12, 1e-12, 1e-12, 1e-12, 1e-6, 1e-6, 1e-6)},
            "position": {"q_position_m2": 1e-8, "q_velocity_m2s2": 1e-9},
        },
        "guidance": {"allocation": "modern", **MODERN_GUIDANCE},
        "sensors": {"rf": {"enabled": True}, "accelerometer": {"enabled": True}},
        "target": {"aid_set": "ldef"},
    },
}
PROFILES: tuple[str, ...] = tuple(PROFILE_DEFAULTS)

VARIANTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "modern-aids": ("modern", ("target.aid_set=single",)),
    "modern-rf": ("modern", ("sensors.rf.enabled=false",)),
    "modern-accel": ("modern", ("sensors.accelerometer.enabled=false",)),
    "modern-guidance": ("modern", ("guidance.speed_max_mps=2", "guidance.speed_cap_time_s=25",
                                   "guidance.misalign_start_deg=3", "guidance.acquire_close_to_m=0")),
    "modern-choice": ("modern", ("vision.frontal_choice=take",)),
}
"""The ablation of ``modern`` (issue 13 §4: "modern minus each addition"): name → (profile, ``--set`` overrides that
switch one addition back to Phase 3's). A campaign takes these names as profiles (``./avrd campaign --profiles
modern,modern-aids,...``); a run of one is the profile with those overrides, paired with the profile's own runs
(the same seeds and starts), so the difference is what the addition buys."""


def split_variant(name: str) -> tuple[str, tuple[str, ...]]:
    """(profile, overrides) of a profile or :data:`VARIANTS` name; ValueError for anything else."""
    if name in PROFILE_DEFAULTS:
        return name, ()
    if name in VARIANTS:
        return VARIANTS[name]
    raise ValueError(f"unknown profile {name!r} (known: {', '.join((*PROFILES, *VARIANTS))})")
GuidanceSystem = Literal["phase3", "phase2"]
GUIDANCE_SYSTEM: dict[str, GuidanceSystem] = {"phase3": "phase3", "phase2": "phase2", "modern": "phase3"}
"""Which of the report's guidance laws a profile flies (its deadbands, anticipation, attitude source)."""


def guidance_system(profile: str) -> GuidanceSystem:
    """The report's guidance law of ``profile`` (ValueError for an unknown profile)."""
    try:
        return GUIDANCE_SYSTEM[profile]
    except KeyError:
        raise ValueError(f"unknown profile {profile!r} (known: {', '.join(PROFILES)})") from None
