"""Scenario sections owned by the truth model: target, chase, IMU (validated by avrd_common.schema).

These describe the world as it is. What flight software assumes about it (the filters' start distribution,
initial mass and thrust; guidance's mass) are keys of the estimation and guidance sections, which the
scenario layer fills from these when they are left unset (avrd_bringup.scenario).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Union

from avrd_common import constants as c
from avrd_common.aids import AID_SETS, AidSetName, AidSpec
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
    aid_set: AidSetName = field(default="single", metadata={
        "doc": f"docking aids on the target (avrd_common.aids): {' | '.join(AID_SETS)} (single: the docking-face "
               "aid only; ldef: 7 aids, both end faces and round the side; the modern profile's)"})
    aids: tuple[AidSpec, ...] = field(default=(), metadata={
        "doc": "explicit aids (each centre_m, normal, up, pattern), replacing aid_set when not empty; aid 0 is the "
               "one the lamp faults hit"})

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


@dataclass(frozen=True)
class RfConfig:
    """The RF range/direction aid (issue 13 §2; the report's §III.B "auxiliary RF guidance system"): a transponder
    at the target centre, ranged and direction-found from the chase once per decision cycle, at the measurement
    epoch. Range error N(0, (a + b·range)²), direction error a small rotation N(0, σ_θ²) per axis across the line of
    sight, both white; no measurement beyond ``max_range_m``. Its own random stream (derived from the run seed), so
    enabling it changes no other stream."""

    enabled: bool = field(default=False, metadata={"doc": "publish the RF aid and fuse it in the position filter"})
    range_sigma_m: float = field(default=0.1, metadata={"min": 0.0, "doc": "a of the range 1σ = a + b·range, m"})
    range_sigma_rel: float = field(default=0.002, metadata={"min": 0.0, "max": 0.5,
                                                            "doc": "b of the range 1σ = a + b·range"})
    direction_sigma_deg: float = field(default=0.2, metadata={"min": 0.0, "max": 30.0,
                                                              "doc": "1σ direction error per axis across the line of "
                                                                     "sight, deg"})
    max_range_m: float = field(default=1000.0, metadata={"min": 0.0, "doc": "no measurement beyond this range, m"})


@dataclass(frozen=True)
class AccelerometerConfig:
    """Precision accelerometers (issue 13 §3; §III.B "precision accelerometers"): a body-mounted triad measuring the
    specific force (the thrust; gravity is not felt), integrated from one measurement epoch to the next. Per axis:
    a constant bias b ~ N(0, σ_b²) and scale-factor error s ~ N(0, σ_s²), drawn once per run, and white noise of
    velocity random walk σ_w (m/s/√s); the body increments are rotated to the primary frame with the true attitude
    of each integration step (the strapdown's attitude error is the IMU's, already in the filter's model). Its own
    random stream, derived from the run seed."""

    enabled: bool = field(default=False, metadata={"doc": "publish the accelerometer increments; the position filter "
                                                          "combines them with the commanded thrust over the "
                                                          "intervals that fire"})
    bias_sigma_mps2: float = field(default=1e-4, metadata={"min": 0.0, "doc": "1σ constant bias per axis, m/s² "
                                                                              "(1e-4 ≈ 10 µg)"})
    scale_factor_sigma: float = field(default=1e-4, metadata={"min": 0.0, "max": 0.1,
                                                              "doc": "1σ scale-factor error per axis (1e-4 = 100 ppm)"})
    velocity_random_walk: float = field(default=3e-4, metadata={"min": 0.0, "doc": "white-noise 1σ of Δv over 1 s, "
                                                                                   "m/s/√s"})


@dataclass(frozen=True)
class SensorsConfig:
    """The auxiliary sensors beyond the report's (issue 13): both off by default; the ``modern`` profile turns both
    on."""

    rf: RfConfig = field(default_factory=RfConfig)
    accelerometer: AccelerometerConfig = field(default_factory=AccelerometerConfig)


def thruster_layout_of(chase: ChaseConfig) -> ThrusterLayout:
    """The true 14-thruster layout of the chase (forces from the chase section)."""
    return thruster_layout(chase.side_thrust_n, chase.axial_thrust_n)
