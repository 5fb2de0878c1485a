"""Scenario sections owned by the truth model: target, chase, IMU (validated by avrd_common.schema).

These describe the world as it is. What flight software assumes about it (the filters' start distribution,
initial mass and thrust; guidance's mass) are keys of the estimation and guidance sections, which the
scenario layer fills from these when they are left unset (avrd_bringup.scenario).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Union

from avrd_common import constants as c
from avrd_common.geometry import ThrusterLayout, thruster_layout
from avrd_common.schema import ConfigError

Vec3 = tuple[float, float, float]
TumbleAxis = Union[Literal["yaw", "pitch", "roll"], Vec3]


@dataclass(frozen=True)
class TargetConfig:
    """LDEF truth (INIPAR's run inputs: three initial angles, tumble axis ITUMBL, tumble rate)."""

    initial_ypr_deg: Vec3 = field(
        default=(180.0, 0.0, 0.0),
        metadata={
            "doc": "initial yaw, pitch, roll (3-2-1), deg; yaw 180 turns the docking face (+x) toward the chase at -x"
        },
    )
    tumble_axis: TumbleAxis = field(
        default="pitch", metadata={"doc": "yaw | pitch | roll, or a body-axis vector [x, y, z] (non-principal tumble)"}
    )
    tumble_rate_deg_h: float = field(default=1000.0, metadata={"min": 0.0, "doc": "tumble rate, deg/h"})
    inertia_diag: Vec3 = field(default=c.TARGET_INERTIA_DIAG, metadata={"min": 1e-9, "doc": "kg·m² (ININV⁻¹)"})

    def validate(self, path: str) -> None:
        if not isinstance(self.tumble_axis, str) and sum(v * v for v in self.tumble_axis) == 0.0:
            raise ConfigError(f"{path}.tumble_axis", "a tumble axis vector must not be zero")


@dataclass(frozen=True)
class ChaseConfig:
    """Chase truth: initial state drawn as in INIPAR (STATE = RANFN(ESTATE, sqrt(P))), mass, thrusters."""

    initial_position_m: Vec3 = field(
        default=(-300.0, 0.0, 0.0), metadata={"doc": "mean initial position (ESTATE), primary frame"}
    )
    initial_position_sigma_m: Vec3 = field(
        default=(20.0, 19.05, 19.05),
        metadata={"min": 0.0, "doc": "1σ of the initial position draw (sqrt of P diag 400, 363, 363)"},
    )
    initial_velocity_mps: Vec3 = field(
        default=(0.0, 0.0, 0.0), metadata={"doc": "mean initial velocity, primary frame"}
    )
    initial_velocity_sigma_mps: Vec3 = field(
        default=(0.1732, 0.1732, 0.1732), metadata={"min": 0.0, "doc": "1σ of the initial velocity draw (sqrt .03)"}
    )
    point_at_target: bool = field(
        default=True, metadata={"doc": "start with the boresight on the target (else use initial_ypr_deg)"}
    )
    initial_ypr_deg: Vec3 = field(default=(0.0, 0.0, 0.0), metadata={"doc": "initial chase yaw, pitch, roll, deg"})
    fuel_kg: float = field(default=c.INITIAL_FUEL, metadata={"min": 0.0, "doc": "initial fuel load, kg"})
    thrust_error_sigma: float = field(
        default=0.03, metadata={"min": 0.0, "max": 0.5, "doc": "1σ relative thrust-magnitude error, drawn per firing"}
    )
    side_thrust_n: float = field(
        default=c.SIDE_THRUST_PHASE3,
        metadata={"min": 0.0, "doc": "side thruster force, N (phase3 160, the phase2 profile 45: the old 8:1)"},
    )
    axial_thrust_n: float = field(default=c.AXIAL_THRUST, metadata={"min": 0.0, "doc": "fore/aft thruster force, N"})


@dataclass(frozen=True)
class ImuConfig:
    """The chase IMU (the report's is perfect; small white noise by default)."""

    attitude_noise_deg: float = field(default=0.01, metadata={"min": 0.0, "doc": "1σ per axis, deg"})
    rate_noise_deg_s: float = field(default=0.001, metadata={"min": 0.0, "doc": "1σ per axis, deg/s"})


def thruster_layout_of(chase: ChaseConfig) -> ThrusterLayout:
    """The true 14-thruster layout of the chase (forces from the chase section)."""
    return thruster_layout(chase.side_thrust_n, chase.axial_thrust_n)
