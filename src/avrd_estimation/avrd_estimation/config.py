"""Scenario sections owned by the estimation stage: the position filter and the target-attitude filter.

Validated by :mod:`avrd_common.schema` (frozen dataclasses, ``min``/``max``/``doc`` metadata, ``validate``).
Defaults are the report's INIPAR / PRPESA values (docs/seed-digest.md §3.4) where the seed gives them, and the project's
documented choices where it does not (docs/seed-digest.md §8: PROPES and the position-filter Q are not in the seed).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from avrd_common import constants as c
from avrd_common.constants import N_THRUSTERS
from avrd_common.schema import ConfigError
from avrd_common.vehicle import VehicleModel

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]
Vec7 = tuple[float, float, float, float, float, float, float]



@dataclass(frozen=True)
class PositionFilterConfig:
    """Position filter (INCORP, ESTCOV, KALGAN, UPDSTA, UPDCOV, PROPES; docs/seed-digest.md §3.4, §4.4).

    ``initial_state`` velocity is 0, not the listing's raw ``ESTATE(4..6)=1``: a 1 m/s prior mean along every
    axis with σ = 0.17 m/s (P = .03) would be a 5.8σ claim; the OCR regularly drops leading digits/decimals and the
    truth is drawn around ESTATE (INIPAR), so 0 is the self-consistent reading.
    """

    initial_state: Vec6 = field(
        default=(-300.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        metadata={"doc": "ESTATE: chase position (m) and velocity (m/s), primary frame (velocity 0, not raw 1)"},
    )
    initial_cov_diag: Vec6 = field(
        default=(400.0, 363.0, 363.0, 0.03, 0.03, 0.03),
        metadata={"min": 1e-12, "doc": "diagonal of the initial P (INIPAR), m² and (m/s)²"},
    )
    initial_from_scenario: bool = field(
        default=True,
        metadata={"doc": "set ESTATE and P from the chase section's initial mean and σ² when the scenario is "
                         "assembled (INIPAR draws the truth from N(ESTATE, P): they are one thing, so a scenario "
                         "that moves the start moves both)"},
    )
    gate_enabled: bool = field(default=True, metadata={"doc": "INCORP 'ridiculous value' test on/off"})
    gate_probability: float = field(
        default=0.999,
        metadata={"min": 0.5, "max": 0.999999999, "doc": "χ²(3) acceptance of the gate on (CVPOS−r̂)ᵀ(P_rr+R)⁻¹(·)"},
    )
    recovery_after: int = field(
        default=3,
        metadata={"min": 0, "max": 100, "doc": "this many mutually consistent gated measurements re-initialise the "
                                               "position from them (lock-out recovery; 0: never)"},
    )
    recovery_probability: float = field(
        default=0.99, metadata={"min": 0.5, "max": 0.999999, "doc": "χ² acceptance of their agreement"}
    )
    thrust_rel_sigma: float = field(
        default=0.03, metadata={"min": 0.0, "max": 0.5, "doc": "1σ relative thrust-magnitude error per firing (PROPES)"}
    )
    thrust_rel_sigma_per_thruster: tuple[float, ...] | None = field(
        default=None,
        metadata={"min": 0.0, "max": 0.5, "doc": "optional 14 per-thruster relative σ (overrides the above)"}
    )
    thrust_misalignment_sigma_deg: float = field(
        default=0.0, metadata={"min": 0.0, "max": 30.0, "doc": "1σ thrust-direction error per firing, deg (cross-axis)"}
    )
    thrust_error_model: Literal["directional", "isotropic"] = field(
        default="directional",
        metadata={"doc": "directional: each firing's error is its magnitude σ along the thrust plus the cross-axis "
                         "terms (Phase 3: 'unequal, correlated directions', digest §4.4) | isotropic: F²σ² on every "
                         "axis (the old system's, before that change)"},
    )
    rotation_aware: bool = field(
        default=True,
        metadata={"doc": "PROPES turns the thrust with the chase attitude through each firing (IMU rate + commanded "
                         "torque) and adds the attitude's uncertainty across the thrust; false: one IMU attitude for "
                         "the whole interval"},
    )
    rf_fusion: Literal["no_video", "always"] = field(
        default="no_video",
        metadata={"doc": "when the RF range/direction aid (sensors.rf) is fused: no_video — in the cycles whose video "
                         "measurement was not used (invalid, gated or refused: the report's 'when the docking aid is "
                         "out of view') | always — after every video update too"},
    )
    accelerometer_detect_sigma: float = field(
        default=5.0, metadata={"min": 0.0, "doc": "an interval with no commanded firing still propagates with the "
                                                  "accelerometer increments when their Δv is this many σ from 0 "
                                                  "(a firing nobody commanded: a stuck thruster)"},
    )
    imu_attitude_sigma_deg: float = field(
        default=0.01, metadata={"min": 0.0, "doc": "IMU attitude noise the filter assumes, 1σ per axis, deg"}
    )
    imu_rate_sigma_deg_s: float = field(
        default=0.001, metadata={"min": 0.0, "doc": "IMU rate noise the filter assumes, 1σ per axis, deg/s"}
    )
    q_position_m2: float = field(
        default=1e-4,
        metadata={"min": 0.0, "doc": "constant diagonal Q on position per CYCLE_DT (model/numerical error)"}
    )
    q_velocity_m2s2: float = field(
        default=1e-6,
        metadata={"min": 0.0, "doc": "constant diagonal Q on velocity per CYCLE_DT (gravity-model residual)"}
    )
    gravity_gradient: bool = field(
        default=True,
        metadata={"doc": "include the known gravity gradient n²(3(R̂·r)R̂ − r) in the propagated mean and Φ"}
    )
    mean_motion: float = field(default=c.MEAN_MOTION, metadata={"min": 0.0, "doc": "orbital mean motion n, rad/s"})
    orbit_epoch_s: float = field(default=0.0, metadata={"doc": "time at which R̂ = +z (primary axes defined), s"})
    fuel_per_impulse: float = field(
        default=c.FUEL_PER_IMPULSE, metadata={"min": 0.0, "doc": "AK, kg/(N·s): estimated m = m0 − AK Σ F t"}
    )
    empty_mass: float = field(
        default=c.EMPTY_MASS, metadata={"min": 0.0, "doc": "estimated mass never drops below this"}
    )
    epoch_tolerance_s: float = field(
        default=1e-6,
        metadata={"min": 0.0, "max": 0.1, "doc": "a measurement stamp must equal the filter epoch to this"}
    )
    quaternion_norm_tolerance: float = field(
        default=1e-3, metadata={"min": 0.0, "max": 0.5, "doc": "IMU quaternion refused if | |q| − 1 | exceeds this"}
    )

    def validate(self, path: str) -> None:
        s = self.thrust_rel_sigma_per_thruster
        if s is not None and len(s) != N_THRUSTERS:
            raise ConfigError(f"{path}.thrust_rel_sigma_per_thruster" if path else "thrust_rel_sigma_per_thruster",
                              f"expected {N_THRUSTERS} values, got {len(s)}")

    def thrust_sigmas(self) -> tuple[float, ...]:
        """Relative thrust σ of each of the 14 thrusters."""
        if self.thrust_rel_sigma_per_thruster is not None:
            return tuple(self.thrust_rel_sigma_per_thruster)
        return (self.thrust_rel_sigma,) * N_THRUSTERS


@dataclass(frozen=True)
class AttitudeFilterConfig:
    """Target-attitude filter (PRPESA, INCRPA, ATMCOV, XFORM; docs/seed-digest.md §3.4, §4.2, §4.3).

    ``initial_state`` = ESTA = (0,0,0,1, 0,0,0): the raw listing sets all seven to 0, but q4 must be 1 for a unit
    quaternion. ``q_diag`` is the PRPESA DATA statement read as diag(5e-5 ×4, 4 ×3) *per propagation of CYCLE_DT*;
    a propagation of another length adds Q·Δt/CYCLE_DT (so sub-stepping does not change the noise per cycle).
    """

    initial_state: Vec7 = field(
        default=(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
        metadata={"doc": "ESTA: target quaternion (x,y,z,w) and angular momentum (N·m·s), primary frame"},
    )
    initial_cov_diag: Vec7 = field(
        default=(10.0, 10.0, 10.0, 10.0, 4e6, 4e6, 4e6), metadata={"min": 1e-12, "doc": "diagonal of the initial PA"}
    )
    q_diag: Vec7 = field(
        default=(5e-5, 5e-5, 5e-5, 5e-5, 4.0, 4.0, 4.0),
        metadata={"min": 0.0, "doc": "PRPESA state noise Q per CYCLE_DT (quaternion², (N·m·s)²)"},
    )
    inertia_diag: Vec3 = field(
        default=c.TARGET_INERTIA_DIAG, metadata={"min": 1e-9, "doc": "target principal inertia, kg·m² (ININV⁻¹)"}
    )
    max_step_s: float = field(
        default=1.25,
        metadata={"min": 1e-3, "max": 10.0, "doc": "largest RK2 sub-step of PRPESA, s (1.25: one per cycle)"}
    )
    rk2_form: Literal["heun", "as_printed"] = field(
        default="heun",
        metadata={"doc": "'heun' (q_t ⊙ in k2, 2nd order) or 'as_printed' (q̂ ⊙ in k2, eq [5] as OCR'd)"}
    )
    norm_variance_floor: float = field(
        default=1e-10, metadata={"min": 0.0, "max": 1.0, "doc": "variance kept along q after renormalisation"}
    )
    gate_enabled: bool = field(
        default=True, metadata={"doc": "χ² gate on the attitude innovation (not in the report: off for phase2)"}
    )
    recovery_after: int = field(
        default=3,
        metadata={"min": 0, "max": 100, "doc": "this many mutually consistent gated measurements re-initialise the "
                                               "attitude from them (lock-out recovery; 0: never)"},
    )
    recovery_probability: float = field(
        default=0.99, metadata={"min": 0.5, "max": 0.999999, "doc": "χ² acceptance of their agreement"}
    )
    valid_after_updates: int = field(
        default=3, metadata={"min": 1, "doc": "the estimate is valid (converged) once this many updates were used..."}
    )
    valid_sigma_deg: float = field(
        default=10.0, metadata={"min": 0.0, "doc": "... and while its attitude 1σ (largest axis) is below this, deg"}
    )
    enabled: bool = field(
        default=True, metadata={"doc": "run the target-attitude filter (the Phase 2 system had none: phase2 false)"}
    )
    gate_probability: float = field(default=0.999, metadata={"min": 0.5, "max": 0.999999999, "doc": "χ²(3) acceptance"})
    epoch_tolerance_s: float = field(
        default=1e-6,
        metadata={"min": 0.0, "max": 0.1, "doc": "a measurement stamp must equal the filter epoch to this"}
    )
    quaternion_norm_tolerance: float = field(
        default=1e-3,
        metadata={"min": 0.0, "max": 0.5, "doc": "measured quaternion refused if | |q| − 1 | exceeds this"}
    )

    def validate(self, path: str) -> None:
        def name(f: str) -> str:
            return f"{path}.{f}" if path else f

        n = math.sqrt(sum(v * v for v in self.initial_state[:4]))
        if abs(n - 1.0) > 1e-6:
            raise ConfigError(name("initial_state"), f"quaternion part must have unit norm, got |q| = {n:.6g}")


@dataclass(frozen=True)
class EstimationConfig:
    """Both filters of the estimation stage."""

    position: PositionFilterConfig = field(default_factory=PositionFilterConfig)
    attitude: AttitudeFilterConfig = field(default_factory=AttitudeFilterConfig)
    vehicle: VehicleModel = field(default_factory=VehicleModel)
