"""Plain data passed between the pure cores: the Python twins of the avrd_msgs messages.

Each stage (sim, vision, position filter, attitude filter, guidance) takes and returns these; a ROS
node only converts them to and from messages, and the no-ROS pipeline passes them directly. All
vectors are numpy float arrays in SI units; frames and quaternion order as in
:mod:`avrd_common.quaternion` and :mod:`avrd_common.geometry`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .outcomes import Outcome

Lens = Literal["long", "short"]


@dataclass
class ChaseTruth:
    """Chase truth at one instant (the report's STATE(14))."""

    t: float
    position: np.ndarray  # (3,) primary frame, m
    velocity: np.ndarray  # (3,) primary frame, m/s
    attitude: np.ndarray  # (4,) quaternion x,y,z,w: chase body relative to primary
    rate_body: np.ndarray  # (3,) body angular rate, rad/s
    mass: float  # kg


@dataclass
class TargetTruth:
    """Target truth at one instant."""

    t: float
    attitude: np.ndarray  # (4,) target body relative to primary
    angular_momentum: np.ndarray  # (3,) primary frame, N·m·s (constant when torque-free)
    rate_body: np.ndarray  # (3,) rad/s


@dataclass
class ImuSample:
    """IMU output: measured chase attitude (relative to primary) and body rates."""

    t: float
    attitude: np.ndarray  # (4,)
    rate_body: np.ndarray  # (3,)


@dataclass
class FlashTruth:
    """What the camera needs at one flash: which lamp flashes, and both bodies' truth then."""

    index: int  # 0..3 within the cycle
    lamp: int  # 1, 2 or 3 (FLASH_SEQUENCE)
    chase: ChaseTruth
    target: TargetTruth


@dataclass
class CycleInput:
    """Everything the sim hands the graph at the start of a decision cycle."""

    cycle: int
    t0: float  # first flash time
    flashes: list[FlashTruth]  # 4, in FLASH_SEQUENCE order
    imu: ImuSample  # IMU at the measurement epoch (4th flash)
    lens: Lens  # lens in use for these flashes (from the previous guidance command)


@dataclass
class LampCentroid:
    """One flash's lamp image: image-plane coordinates (m on the focal plane, eq [36]-[38] u, v) and pixels."""

    lamp: int
    valid: bool
    u: float = float("nan")  # focal-plane horizontal coordinate, m (u = −f r2/r1)
    v: float = float("nan")  # focal-plane vertical coordinate, m (v = +f r3/r1)
    col: float = float("nan")  # pixel column (sub-pixel)
    row: float = float("nan")  # pixel row (sub-pixel)
    intensity: float = 0.0
    reason: str = ""  # why invalid: "no blob", "several blobs", "saturated", "out of view", ...


@dataclass
class NavMeasurement:
    """Image interpretation output (ATITUD + MPROVE) at the measurement epoch."""

    cycle: int
    t: float  # measurement epoch (4th flash)
    valid: bool
    reason: str = ""
    chase_position: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))  # CVPOS, primary frame
    position_cov: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))  # eq [30]-[33]
    target_attitude: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))  # QMEAS
    attitude_cov: np.ndarray = field(default_factory=lambda: np.full((4, 4), np.nan))  # eq [19]-[20]
    centroids: list[LampCentroid] = field(default_factory=list)  # the 4 flashes
    imu: ImuSample | None = None  # the IMU sample used (A_c for the covariances)
    lens: Lens = "long"
    aid: int = 0  # which docking aid was commanded and measured (avrd_common.aids; 0: the docking-face aid)


@dataclass
class ThrusterCommand:
    """Guidance output for one cycle: which thrusters fire, for how long, from the command time."""

    cycle: int
    t: float  # time the command takes effect (thruster command change)
    durations: np.ndarray  # (14,) s, 0 = off; each ≤ CYCLE_DT
    lens: Lens = "long"  # lens for the next cycle's flashes
    mode: str = ""
    hold_reason: str = ""  # non-empty when guidance holds (no thrust) because its inputs are unusable


@dataclass
class PositionEstimate:
    """Position-filter output: chase position and velocity in the primary frame, with covariance."""

    cycle: int
    t: float  # epoch of the estimate
    state: np.ndarray  # (6,)
    cov: np.ndarray  # (6, 6)
    measurement_used: bool = False
    rejected_total: int = 0
    nis: float = float("nan")
    valid: bool = True
    reason: str = ""
    recovered: bool = False  # this cycle re-initialised the filter after consistent rejections (lock-out)
    recoveries_total: int = 0


@dataclass
class AttitudeEstimate:
    """Attitude-filter output: target quaternion and angular momentum (primary frame), with covariance."""

    cycle: int
    t: float
    state: np.ndarray  # (7,) q (x,y,z,w), L (N·m·s)
    cov: np.ndarray  # (7, 7)
    measurement_used: bool = False
    rejected_total: int = 0
    nis: float = float("nan")
    valid: bool = True  # converged (AttitudeFilterConfig.valid_*): guidance plans only on a valid estimate
    reason: str = ""
    recovered: bool = False
    recoveries_total: int = 0


def _nan3() -> np.ndarray:
    return np.full(3, np.nan)


@dataclass
class GuidanceStatus:
    """What guidance decided in one cycle and why (THRUST: SETGOL, MODGOL, CONLAW), for the bag and the tests.

    Angles in rad unless the name says deg; vectors in the primary frame unless the name says body.
    """

    cycle: int
    t: float  # command time
    mode: str = "hold"  # hold | approach | box | final | detour | backaway
    hold_reason: str = ""  # why guidance holds (all thrusters off), when it does
    profile: str = ""
    measurement_valid: bool = False
    goal: np.ndarray = field(default_factory=_nan3)  # goal after MODGOL, m
    setgol_goal: np.ndarray = field(default_factory=_nan3)  # goal before MODGOL, m
    goal_velocity: np.ndarray = field(default_factory=_nan3)  # m/s
    range_m: float = float("nan")  # estimated chase CoM → target centre, m
    tip_distance_m: float = float("nan")  # chase fixture tip → goal's target tip, m
    rpy_errors: np.ndarray = field(default_factory=_nan3)  # (roll, pitch, yaw) errors, rad (eq [40]-[42])
    rpy_error_rates: np.ndarray = field(default_factory=_nan3)  # rad/s
    anticipation_s: float = float("nan")  # SETGOL anticipation time
    standoff_m: float = float("nan")  # sum of the SETGOL margins
    sigma_margin_m: float = float("nan")  # 2σ safety margin beyond 12 m
    misalign_allowance_m: float = float("nan")  # 0–19.5 m misalignment allowance
    misalignment_deg: float = float("nan")
    modgol_closest_m: float = float("nan")  # closest approach of the straight path to the target centre
    clearance_m: float = float("nan")  # chase CoM to the target cylinder
    sigma_m: float = float("nan")  # rms position σ used by the back-away test
    aid_lost_cycles: int = 0  # consecutive cycles without a valid measurement
    dv_body: np.ndarray = field(default_factory=_nan3)  # velocity change asked for, chase axes, m/s
    torque_impulse: np.ndarray = field(default_factory=_nan3)  # chase axes, N·m·s
    mass_kg: float = float("nan")  # guidance's own mass bookkeeping
    fuel_translation_kg: float = 0.0  # this cycle's commanded fuel for translation (what the force alone uses)
    fuel_attitude_kg: float = 0.0  # this cycle's commanded fuel for attitude (the rest)
    # thrusters guidance's fault detection has declared failed (1-based, in declaration order; avrd_guidance
    # core/thruster_fdi.py) and no longer commands; empty when none is, or fault detection is off
    failed_thrusters: tuple[int, ...] = ()


@dataclass
class EndState:
    """How the run ended (DOKCHK, the crash test, the limits), with the docking metrics at that instant."""

    outcome: Outcome
    t: float
    closing_speed_mps: float
    lateral_miss_m: float
    misalignment_deg: float
    fuel_used_kg: float
    tip_distance_m: float = float("nan")


# --- stage inputs and outputs (one ``step`` per cycle; see avrd_common.lifecycle) -------------------------
@dataclass
class SimInput:
    """What the truth stage takes to close cycle k and open k+1: guidance's command k and measurement k.

    Both None to open cycle 0. The measurement's validity feeds the "target lost" monitor, which can end the
    run before the command is applied.
    """

    command: ThrusterCommand | None = None
    measurement: NavMeasurement | None = None


@dataclass
class SimOutput:
    """The truth of the new cycle (for the camera, and the oracle), and the end of the run once there is one."""

    cycle: CycleInput | None
    end: EndState | None = None
    fuel_used_kg: float = 0.0


@dataclass
class VisionInput:
    """Cycle k's flash truth (for the camera model only) and the filters' estimates of cycle k−1 (the prior)."""

    cycle: CycleInput
    prior: AttitudeEstimate | None = None
    position_prior: PositionEstimate | None = None


@dataclass
class VisionOutput:
    """The measurement, and (every ``run.image_every_cycles`` cycles) the 4th flash's frame to record."""

    measurement: NavMeasurement
    image: np.ndarray | None = None


@dataclass
class FilterInput:
    """Measurement k and command k−1 (None before the first command): a filter's inputs for cycle k."""

    measurement: NavMeasurement
    command: ThrusterCommand | None = None


@dataclass
class GuidanceInput:
    """Everything guidance may use in cycle k; the paper guidance reads the estimates, the oracle the truth."""

    measurement: NavMeasurement | None = None
    position: PositionEstimate | None = None
    attitude: AttitudeEstimate | None = None
    truth: CycleInput | None = None


@dataclass
class GuidanceOutput:
    command: ThrusterCommand
    status: GuidanceStatus
