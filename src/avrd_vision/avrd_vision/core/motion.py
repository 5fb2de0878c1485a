"""Predicted motion compensation: each lamp's image moved from its own flash to the 4th-flash epoch.

The three lamps are imaged at different times (FLASH_SEQUENCE: lamp 1 2/30 s and lamp 3 1/30 s before the
epoch), while the chase closes, translates and turns and the target tumbles. DOCK's compensation
(:func:`.centroid.compensate_motion`, the ``centre_lamp`` model) shifts lamps 1 and 3 by the centre lamp's
drift, interpolated in time: a shift common to the whole pattern. It cannot see the pattern *growing* as the
chase closes: at 1–2 m/s a lamp imaged 2/30 s early was 0.07–0.13 m farther away, so the triangle looks too
small and the range comes out long by 1.6 ṙ × 1/30 s (0.04 m closing at 0.8 m/s at 25 m, 0.11 m at 2 m/s
at 60 m: several times the modern camera's σ, and the same sign every cycle).

The ``predicted`` model adds what the flight software knows: a first solution (with the centre-lamp
compensation) gives each lamp's position in the camera; the position filter's velocity, the IMU rate and the
attitude filter's target rate say how that position moved during the lag. The model's image shift of lamp k
is its projection at the epoch minus its projection ``lag_k`` earlier (eq [37]-[38]). Only the part of it
the centre lamp cannot measure is added to the centre-lamp compensation: the shift minus the model's own
centre-lamp drift interpolated the same way. The common part (the chase turning, thrust during the flashes,
IMU rate noise) stays measured, not predicted; what is predicted is the pattern's growth and distortion,
which depends on the velocity estimate only through ṙ/R (errors of cm/s against a closing speed of m/s).
"""
from __future__ import annotations

import numpy as np

from avrd_common import quaternion as qt
from avrd_common.constants import FLASH_DT, FLASH_SEQUENCE
from avrd_common.geometry import Geometry

from .camera import lamps_in_camera, project

LAMP_LAGS_S = {lamp: (len(FLASH_SEQUENCE) - 1 - i) * FLASH_DT for i, lamp in enumerate(FLASH_SEQUENCE) if i > 0}
"""Time from each lamp's (last) flash to the epoch, s: lamp 1 2/30, lamp 3 1/30, lamp 2 0."""


def image_shifts(chase_position: np.ndarray, target_attitude: np.ndarray, chase_attitude: np.ndarray,
                 chase_rate_body: np.ndarray, chase_velocity: np.ndarray, target_rate_body: np.ndarray,
                 geometry: Geometry, focal_m: float) -> np.ndarray:
    """(3, 2) image-plane shift [u, v] of lamps 1-3 from their flash to the epoch under the stated motion, less
    the centre lamp's drift interpolated to that flash (what :func:`.centroid.compensate_motion` already adds)."""
    x = np.asarray(chase_position, dtype=float)
    q_t = qt.normalize(np.asarray(target_attitude, dtype=float))
    q_c = qt.normalize(np.asarray(chase_attitude, dtype=float))
    v = np.asarray(chase_velocity, dtype=float)
    w_c = np.asarray(chase_rate_body, dtype=float)
    w_t = np.asarray(target_rate_body, dtype=float)

    def shift(lamp: int, lag: float) -> np.ndarray:
        h = geometry.lamps[lamp - 1][None, :]
        now = project(lamps_in_camera(h, x, q_c, q_t, geometry.camera_offset), focal_m)
        then = project(lamps_in_camera(h, x - v * lag, qt.integrate_body_rate(q_c, w_c, -lag),
                                       qt.integrate_body_rate(q_t, w_t, -lag), geometry.camera_offset), focal_m)
        return np.array([now[0][0] - then[0][0], now[1][0] - then[1][0]])

    span = (len(FLASH_SEQUENCE) - 1) * FLASH_DT
    centre_drift = shift(FLASH_SEQUENCE[0], span)  # what the centre-lamp model measures, per the same motion
    out = np.zeros((3, 2))
    for lamp in (1, 2, 3):
        lag = LAMP_LAGS_S[lamp]
        if lag > 0.0:
            out[lamp - 1] = shift(lamp, lag) - centre_drift * lag / span
    return np.nan_to_num(out)


def compensate_predicted(centre_lamp_uv: np.ndarray, shifts: np.ndarray) -> np.ndarray:
    """Lamp image coordinates (3, 2) of lamps 1-3 at the epoch: the centre-lamp compensation plus the part of
    the predicted shift it cannot see (:func:`image_shifts`)."""
    return np.asarray(centre_lamp_uv, dtype=float) + shifts
