"""The chase IMU (IMU, 490): measured attitude relative to primary and body rates.

The seed's IMU is perfect: it forms GP = T(GO)ᵀ·STATE(10:13) (the attitude relative to the primary frame)
and the body rate by ANGVEC from the true angular momentum (docs/seed-digest.md §4.8). Our truth attitude is already
relative to the primary frame, so GO drops out. We add small white noise (:class:`ImuConfig`): the
attitude is perturbed by a body-frame rotation vector δθ ~ N(0, σ_att²) per axis, q_meas = q ⊙ exp(½δθ),
and each rate axis gets N(0, σ_rate²). Zero sigmas reproduce the perfect IMU exactly. The generator is
the IMU's own stream, so changing the noise does not change the initial state or the thrust errors.
"""
from __future__ import annotations

import numpy as np

from avrd_common import quaternion as qt
from avrd_common.types import ChaseTruth, ImuSample
from avrd_sim.config import ImuConfig


def imu_sample(chase: ChaseTruth, cfg: ImuConfig, rng: np.random.Generator) -> ImuSample:
    """One IMU reading of ``chase`` (always draws 6 normals, so the stream stays aligned)."""
    noise = rng.standard_normal(6)
    dtheta = np.radians(cfg.attitude_noise_deg) * noise[:3]
    att = qt.canonical(qt.integrate_body_rate(chase.attitude, dtheta, 1.0))
    rate = np.asarray(chase.rate_body, dtype=float) + np.radians(cfg.rate_noise_deg_s) * noise[3:]
    return ImuSample(t=chase.t, attitude=att, rate_body=rate)
