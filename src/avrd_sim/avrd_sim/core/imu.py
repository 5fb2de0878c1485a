"""The chase IMU (IMU, 490): measured attitude relative to primary and body rates.

The seed's IMU is perfect: it forms GP = T(GO)ᵀ·STATE(10:13) (the attitude relative to the primary frame)
and the body rate by ANGVEC from the true angular momentum (docs/seed-digest.md §4.8). Our truth attitude is already
relative to the primary frame, so GO drops out. We add small white noise (:class:`ImuConfig`): the
attitude is perturbed by a body-frame rotation vector δθ ~ N(0, σ_att²) per axis, q_meas = q ⊙ exp(½δθ),
and each rate axis gets N(0, σ_rate²). Zero sigmas reproduce the perfect IMU exactly. The generator is
the IMU's own stream, so changing the noise does not change the initial state or the thrust errors.

Fault (``faults.imu_rate_bias_deg_s``, avrd_common.faults): a constant bias added to the measured rate once the
faults act; the attitude channel (the report's platform gimbal angles) is not affected. The noise is drawn as
without the fault, so the bias is the only difference.
"""
from __future__ import annotations

import numpy as np

from avrd_common import quaternion as qt
from avrd_common.types import ChaseTruth, ImuSample
from avrd_sim.config import ImuConfig


def imu_sample(chase: ChaseTruth, cfg: ImuConfig, rng: np.random.Generator,
               rate_bias_rad_s: np.ndarray | None = None) -> ImuSample:
    """One IMU reading of ``chase`` (always draws 6 normals, so the stream stays aligned); ``rate_bias_rad_s``:
    the rate channel's fault bias (None: a healthy IMU)."""
    noise = rng.standard_normal(6)
    dtheta = np.radians(cfg.attitude_noise_deg) * noise[:3]
    att = qt.canonical(qt.integrate_body_rate(chase.attitude, dtheta, 1.0))
    rate = np.asarray(chase.rate_body, dtype=float) + np.radians(cfg.rate_noise_deg_s) * noise[3:]
    if rate_bias_rad_s is not None:
        rate = rate + rate_bias_rad_s
    return ImuSample(t=chase.t, attitude=att, rate_body=rate)
