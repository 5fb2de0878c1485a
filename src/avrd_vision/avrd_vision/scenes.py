"""Still scenes for the vision stage: a cycle with both bodies at rest, a chase placed to look at the aid.

What the tests and the Table IV-1 harness (avrd_bringup.analysis.measurement_errors) image: truth inputs
built by hand, so the camera and the interpretation can be exercised without the truth model.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from avrd_common.constants import FLASH_DT, FLASH_SEQUENCE
from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm
from avrd_common.types import ChaseTruth, CycleInput, FlashTruth, ImuSample, Lens, TargetTruth


def static_cycle(
    chase_position: np.ndarray,
    chase_attitude: np.ndarray,
    target_attitude: np.ndarray,
    lens: Lens,
    t0: float = 0.0,
    cycle: int = 0,
) -> CycleInput:
    """A CycleInput with both bodies still during the four flashes (tests and Table IV-1)."""
    flashes = []
    for i, lamp in enumerate(FLASH_SEQUENCE):
        t = t0 + i * FLASH_DT
        chase = ChaseTruth(t, np.array(chase_position, float), np.zeros(3), np.array(chase_attitude, float),
                           np.zeros(3), 1900.0)
        target = TargetTruth(t, np.array(target_attitude, float), np.zeros(3), np.zeros(3))
        flashes.append(FlashTruth(i, lamp, chase, target))
    imu = ImuSample(t0 + 3 * FLASH_DT, np.array(chase_attitude, float), np.zeros(3))
    return CycleInput(cycle, t0, flashes, imu, lens)


def pointing_attitude(direction: np.ndarray, roll_rad: float) -> np.ndarray:
    """Chase quaternion with body x along ``direction`` (primary) and the given roll about it."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    ref = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(ref, d)
    y /= np.linalg.norm(y)
    body_to_primary = np.column_stack([d, y, np.cross(d, y)])
    return (Rotation.from_matrix(body_to_primary) * Rotation.from_rotvec([roll_rad, 0.0, 0.0])).as_quat()


def _random_in_cone(axis: np.ndarray, half_angle_rad: float, rng: np.random.Generator) -> np.ndarray:
    """Unit vector uniform in solid angle within ``half_angle_rad`` of ``axis``."""
    cos_t = rng.uniform(np.cos(half_angle_rad), 1.0)
    phi = rng.uniform(0.0, 2.0 * np.pi)
    sin_t = np.sqrt(1.0 - cos_t * cos_t)
    a = axis / np.linalg.norm(axis)
    p = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    p /= np.linalg.norm(p)
    q = np.cross(a, p)
    return cos_t * a + sin_t * (np.cos(phi) * p + np.sin(phi) * q)


def place_chase(
    range_m: float, geometry: Geometry, camera_half_fov_rad: float, pointing_sigma_frac: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(chase position, chase attitude, target attitude) for one Table IV-1 trial (analysis.measurement_errors)."""
    q_t = Rotation.random(random_state=rng).as_quat()
    a_t = dcm(q_t)
    aid_p = a_t.T @ geometry.lamps.mean(axis=0)
    w_p = a_t.T @ _random_in_cone(geometry.aid_normal, np.radians(geometry.aid_half_angle_deg), rng)
    roll = rng.uniform(-np.pi, np.pi)
    # the camera (h_c from the chase centre: 1.6 m, up to 9° of view angle at 10 m) is on the ray aid + s w,
    # looking back along it; the chase centre at ``range`` from the target centre: |c + s w| = range with
    # c = aid − A_cᵀ h_c  →  s² + 2 s (c·w) + |c|² − range² = 0
    q_c = pointing_attitude(-w_p, roll)
    c = aid_p - dcm(q_c).T @ geometry.camera_offset
    b = c @ w_p
    s = -b + np.sqrt(max(b * b - (c @ c - range_m**2), 0.0))
    x = c + s * w_p
    err = rng.normal(0.0, pointing_sigma_frac * camera_half_fov_rad, size=2)
    q_c = (Rotation.from_quat(q_c) * Rotation.from_rotvec([0.0, err[0], err[1]])).as_quat()
    return x, q_c, q_t
