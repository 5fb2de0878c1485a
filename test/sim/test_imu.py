"""IMU: exact with zero noise, the configured noise otherwise, from its own generator."""
import numpy as np

from avrd_common import quaternion as qt
from avrd_common.types import ChaseTruth
from avrd_sim.config import ImuConfig
from avrd_sim.core.imu import imu_sample

TRUTH = ChaseTruth(t=3.0, position=np.zeros(3), velocity=np.zeros(3), attitude=qt.from_ypr_deg(20, -30, 40),
                   rate_body=np.array([0.01, -0.02, 0.003]), mass=1900.0)


def test_zero_noise_is_the_perfect_imu():
    s = imu_sample(TRUTH, ImuConfig(0.0, 0.0), np.random.default_rng(0))
    assert s.t == 3.0 and qt.angle_between_deg(s.attitude, TRUTH.attitude) < 1e-9
    assert np.array_equal(s.rate_body, TRUTH.rate_body)


def test_noise_statistics_match_the_config():
    cfg = ImuConfig(attitude_noise_deg=0.05, rate_noise_deg_s=0.002)
    rng = np.random.default_rng(5)
    samples = [imu_sample(TRUTH, cfg, rng) for _ in range(2000)]
    errs = np.array([qt.qmul(qt.conj(TRUTH.attitude), s.attitude) for s in samples])
    errs *= np.sign(errs[:, 3:4])
    dtheta = np.degrees(2 * errs[:, :3])  # small-angle body rotation vector
    assert np.allclose(dtheta.std(axis=0), 0.05, rtol=0.1) and np.allclose(dtheta.mean(axis=0), 0, atol=0.01)
    rate_err = np.degrees(np.array([s.rate_body for s in samples]) - TRUTH.rate_body)
    assert np.allclose(rate_err.std(axis=0), 0.002, rtol=0.1)
