"""Vehicle geometry: frames, docking fixtures, the three-lamp docking aid, the camera mount and the
14 thrusters. The seed gives none of the positions (docs/seed-digest.md §8); these are the project's choices.

Frames (REP-103, right-handed, metres):

* **Primary frame** (the report's navigation frame): non-rotating, origin at the target's centre of
  mass. At t = 0: x along the orbital velocity, z radially outward (zenith), y = z × x (orbit normal).
  The chase starts near (−300, 0, 0): behind the target along its orbit.
* **Target body frame**: x along the LDEF cylinder axis and the **docking axis** (the docking fixture is
  on the +x end face), z "up" on that face, y = z × x. Tumble axes: roll = x, pitch = y, yaw = z.
* **Chase body frame**: x forward along the docking fixture and the camera boresight, y left, z up.
  When docked and aligned: chase x = −target x, chase y = −target y, chase z = target z.
* **Camera frame** = chase axes translated by ``CAMERA_OFFSET`` (h_c). Image coordinates follow eq
  [36]-[38]: u = −f·r₂/r₁ (positive to the right of the image), v = +f·r₃/r₁ (positive up).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from . import constants as c

# --- target (LDEF, ~9.1 m long, 4.3 m across: a cylinder) -----------------------------------
TARGET_HALF_LENGTH = 4.55
TARGET_RADIUS = 2.15
TARGET_DOCKING_TIP = np.array([TARGET_HALF_LENGTH + 0.60, 0.0, 0.0])
"""HDT: tip of the target docking fixture, target axes (a 0.6 m probe on the +x end face)."""
LAMPS = np.array(
    [
        [TARGET_HALF_LENGTH + 0.05, -1.00, 1.00],  # lamp 1: left as seen by an aligned chase
        [TARGET_HALF_LENGTH + 0.55, 0.00, 1.60],  # lamp 2: centre, raised 0.5 m out of the plane
        [TARGET_HALF_LENGTH + 0.05, 1.00, 1.00],  # lamp 3: right as seen by an aligned chase
    ]
)
"""h_t of lamps 1, 2, 3 (row i-1 is lamp i), target axes. Left/right follow the listing (1 = left,
2 = centre, 3 = right); an aligned chase looks along −x_target, so its left is target −y."""
AID_NORMAL = np.array([1.0, 0.0, 0.0])
"""The docking aid faces +x_target: a lamp is visible only from the half-space it faces."""
AID_HALF_ANGLE_DEG = 80.0
"""(choice) Lamps are visible within 80° of the aid normal (they are recessed in the end face)."""

# --- chase -----------------------------------------------------------------------------------
CHASE_HALF_SIZE = np.array([1.0, 1.0, 1.0])
"""Chase body as a 2 m cube (half sizes, chase axes) for the collision test."""
CHASE_DOCKING_TIP = np.array([1.50, 0.0, 0.0])
"""HDC: tip of the chase docking fixture, chase axes."""
CAMERA_OFFSET = np.array([1.00, 0.0, 1.20])
"""h_c: camera position in chase axes (boresight along chase x)."""


@dataclass(frozen=True)
class ThrusterLayout:
    """14 thrusters (the report's F1, AK2, AK3): unit force directions, positions, forces (chase axes).

    Numbering (the seed's signs and indices are lost, docs/seed-digest.md §3.3; a self-consistent layout):

    * 1: +x (aft, fires forward) and 14: −x, axial, on the centre line (no torque).
    * 2–5: y thrusters: 2 = +y front, 3 = +y rear, 4 = −y front, 5 = −y rear (front/rear at x = ±0.75):
      a pair 2+3 is pure +y force, 2+5 pure +z (yaw) torque.
    * 6–9: z thrusters: 6 = +z front, 7 = +z rear, 8 = −z front, 9 = −z rear: 6+9 pure −y (pitch) torque.
    * 10–13: roll couples at y = ±0.75: 10 = +z at +y, 11 = −z at −y (10+11: +x torque), 12 = −z at +y,
      13 = +z at −y (12+13: −x torque).
    """

    directions: np.ndarray  # (14, 3) unit vectors
    positions: np.ndarray  # (14, 3) application points relative to the centre of mass
    forces: np.ndarray  # (14,) N

    @property
    def force_matrix(self) -> np.ndarray:
        """(3, 14): body force per unit on/off (AK2 · F1). A fresh array at each access (the caller may write it)."""
        return self.matrices[0].T.copy().T  # (14, 3) rows copied, returned transposed: the layout it always had

    @property
    def torque_matrix(self) -> np.ndarray:
        """(3, 14): body torque per unit on/off (AK3 · F1). A fresh array at each access (the caller may write it)."""
        return self.matrices[1].T.copy().T

    @functools.cached_property
    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(force matrix, torque matrix), each (3, 14), computed once and read-only: for the hot paths (guidance
        allocates and the filters propagate with them every cycle; ``np.cross`` alone costs ~10 µs a call).

        The same values and memory layout (the transpose of a C-ordered (14, 3) array) as :attr:`force_matrix`
        and :attr:`torque_matrix`, so a matrix product with either gives the same bits. The layout is frozen and
        its arrays are never written after construction."""
        f_rows = self.directions * self.forces[:, None]
        t_rows = np.cross(self.positions, f_rows)
        f_rows.flags.writeable = False
        t_rows.flags.writeable = False
        return f_rows.T, t_rows.T


def thruster_layout(side_thrust: float = c.SIDE_THRUST_PHASE3, axial_thrust: float = c.AXIAL_THRUST) -> ThrusterLayout:
    """The 14-thruster layout with the given side and axial forces (Phase 3: 160/360 N; Phase 2: 45/360 N)."""
    a = c.THRUSTER_ARM
    x, y, z = np.eye(3)
    dirs = [x, y, y, -y, -y, z, z, -z, -z, z, -z, -z, z, -x]
    pos = [
        [-a, 0, 0],
        [a, 0, 0], [-a, 0, 0], [a, 0, 0], [-a, 0, 0],
        [a, 0, 0], [-a, 0, 0], [a, 0, 0], [-a, 0, 0],
        [0, a, 0], [0, -a, 0], [0, a, 0], [0, -a, 0],
        [a, 0, 0],
    ]
    forces = np.full(c.N_THRUSTERS, side_thrust)
    forces[[0, 13]] = axial_thrust
    return ThrusterLayout(np.array(dirs, dtype=float), np.array(pos, dtype=float), forces)


@dataclass(frozen=True)
class Geometry:
    """Everything about the two bodies a module needs; one object passed around instead of globals."""

    lamps: np.ndarray = field(default_factory=lambda: LAMPS.copy())
    aid_normal: np.ndarray = field(default_factory=lambda: AID_NORMAL.copy())
    aid_half_angle_deg: float = AID_HALF_ANGLE_DEG
    target_docking_tip: np.ndarray = field(default_factory=lambda: TARGET_DOCKING_TIP.copy())
    target_half_length: float = TARGET_HALF_LENGTH
    target_radius: float = TARGET_RADIUS
    chase_docking_tip: np.ndarray = field(default_factory=lambda: CHASE_DOCKING_TIP.copy())
    chase_half_size: np.ndarray = field(default_factory=lambda: CHASE_HALF_SIZE.copy())
    camera_offset: np.ndarray = field(default_factory=lambda: CAMERA_OFFSET.copy())
