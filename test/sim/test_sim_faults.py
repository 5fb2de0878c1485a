"""Faults of the truth model (issue 12 §1): stuck-off and stuck-on thrusters, thrust bias, the IMU's rate bias.

Pure (no ROS). Each fault is checked against a healthy twin with the same seed and commands: the fault changes
what it breaks and nothing else (the random streams stay aligned), and a section at its defaults changes nothing.
"""
import dataclasses

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common.faults import FaultsConfig
from avrd_common.geometry import Geometry, thruster_layout
from avrd_common.types import ThrusterCommand
from avrd_sim.config import ChaseConfig, ImuConfig, TargetConfig
from avrd_sim.core.imu import imu_sample
from avrd_sim.core.truth import TruthModel

LAYOUT = thruster_layout()
EXACT = ChaseConfig(thrust_error_sigma=0.0, initial_velocity_sigma_mps=(0.0, 0.0, 0.0))
AXIAL_FUEL_RATE = c.FUEL_PER_IMPULSE * c.AXIAL_THRUST  # kg/s of thruster 1 (or 14)


def _model(faults: FaultsConfig | None = None, chase: ChaseConfig = EXACT, seed: int = 3) -> TruthModel:
    return TruthModel(TargetConfig(), chase, ImuConfig(), LAYOUT, Geometry(), seed=seed, faults=faults)


def _fire(m: TruthModel, durations, cycles: int = 1) -> list:
    """``cycles`` decision cycles with the same command; the cycle inputs."""
    out = []
    for _ in range(cycles):
        ci = m.begin_cycle()
        out.append(ci)
        m.end_cycle(ThrusterCommand(cycle=ci.cycle, t=m.t, durations=np.asarray(durations, float), lens="long"))
    return out


def _axial(seconds: float) -> np.ndarray:
    d = np.zeros(14)
    d[0] = seconds
    return d


def _body_dv(m: TruthModel, healthy: TruthModel) -> np.ndarray:
    return m.chase_truth().velocity - healthy.chase_truth().velocity


def test_faults_at_their_defaults_change_nothing_bit_for_bit():
    pattern = [_axial(0.4), np.r_[np.zeros(5), 0.3, 0.0, 0.0, 0.3, np.zeros(5)], np.full(14, 0.05)]
    runs = []
    for faults in (None, FaultsConfig()):
        m = _model(faults, chase=ChaseConfig(), seed=11)
        imus = []
        for d in pattern * 3:
            imu = _fire(m, d)[0].imu
            imus.append(np.r_[imu.attitude, imu.rate_body])
        runs.append((m.state_vector(), np.array(imus), m.fuel_used))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2] > 0.0


def test_a_stuck_off_thruster_never_fires_and_the_others_do():
    healthy, broken = _model(), _model(FaultsConfig(stuck_off_thrusters=(1,)))
    both = _axial(0.5)
    both[5] = 0.5  # thruster 6 (+z) works
    for m in (healthy, broken):
        _fire(m, both, cycles=2)
    side_rate = c.FUEL_PER_IMPULSE * c.SIDE_THRUST_PHASE3
    assert healthy.fuel_used == pytest.approx(1.0 * (AXIAL_FUEL_RATE + side_rate), rel=1e-9)
    assert broken.fuel_used == pytest.approx(1.0 * side_rate, rel=1e-9)  # only thruster 6 burnt fuel
    dv = _body_dv(healthy, broken)
    assert np.linalg.norm(dv) == pytest.approx(360.0 * 1.0 / 2000.0, rel=0.01)  # the missing 1 s of 360 N


def test_stuck_off_from_start_s_cuts_a_firing_exactly_there():
    start = 0.9  # inside the first firing (commanded at 22/30 s for 1 s)
    broken = _model(FaultsConfig(stuck_off_thrusters=(1,), start_s=start))
    _fire(broken, _axial(1.0), cycles=2)
    assert broken.fuel_used == pytest.approx((start - c.COMMAND_OFFSET) * AXIAL_FUEL_RATE, rel=1e-9)


def test_a_stuck_on_thruster_fires_uncommanded_for_its_duration_then_works_again():
    start, duration = 2.0, 1.5
    m = _model(FaultsConfig(stuck_on_thrusters=(1,), start_s=start, stuck_on_duration_s=duration))
    _fire(m, np.zeros(14), cycles=5)  # nothing commanded, 6.2 s
    assert m.fuel_used == pytest.approx(duration * AXIAL_FUEL_RATE, rel=1e-9)
    healthy = _model()
    _fire(healthy, np.zeros(14), cycles=5)
    assert np.linalg.norm(_body_dv(m, healthy)) == pytest.approx(360.0 * duration / 2000.0, rel=0.01)
    used = m.fuel_used
    _fire(m, _axial(0.5))  # afterwards it obeys the commands again
    assert m.fuel_used == pytest.approx(used + 0.5 * AXIAL_FUEL_RATE, rel=1e-9)


def test_a_thruster_stuck_on_for_good_empties_the_tank():
    m = _model(FaultsConfig(stuck_on_thrusters=(14,), stuck_on_duration_s=1e6),
               chase=dataclasses.replace(EXACT, fuel_kg=0.5))
    for _ in range(10):
        _fire(m, np.zeros(14))
        if m.outcome is not None:
            break
    assert m.outcome is not None and m.outcome.outcome.value == "fuel_exhausted"
    assert m.outcome.t == pytest.approx(0.5 / AXIAL_FUEL_RATE, rel=1e-6) and m.fuel == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("bias", [-0.25, 0.1, tuple([-0.5] + [0.0] * 13)])
def test_thrust_bias_scales_force_and_fuel_flow(bias):
    factor = 1.0 + (bias[0] if isinstance(bias, tuple) else bias)
    healthy, biased = _model(), _model(FaultsConfig(thrust_bias=bias))
    for m in (healthy, biased):
        _fire(m, _axial(0.5), cycles=2)
    assert biased.fuel_used == pytest.approx(factor * healthy.fuel_used, rel=1e-9)
    rest = _model()
    _fire(rest, np.zeros(14), cycles=2)
    dv_h, dv_b = _body_dv(healthy, rest), _body_dv(biased, rest)
    assert np.linalg.norm(dv_b) == pytest.approx(factor * np.linalg.norm(dv_h), rel=1e-3)


def test_thrust_bias_acts_on_firings_commanded_from_start_s():
    healthy, biased = _model(), _model(FaultsConfig(thrust_bias=-0.5, start_s=2.0))
    for m in (healthy, biased):
        _fire(m, _axial(0.2), cycles=2)  # commanded at 0.73 s and 1.97 s: before start_s, full thrust
    assert biased.fuel_used == healthy.fuel_used
    for m in (healthy, biased):
        _fire(m, _axial(0.2))  # commanded at 3.2 s: half thrust
    assert biased.fuel_used == pytest.approx(healthy.fuel_used - 0.5 * 0.2 * AXIAL_FUEL_RATE, rel=1e-9)


def test_imu_rate_bias_adds_to_the_rate_only_and_keeps_the_noise_stream():
    bias_deg = (0.1, -0.2, 0.05)
    healthy = _model(chase=ChaseConfig(), seed=5)
    biased = _model(FaultsConfig(imu_rate_bias_deg_s=bias_deg, start_s=1.0), chase=ChaseConfig(), seed=5)
    for _ in range(4):
        a, b = _fire(healthy, np.full(14, 0.05))[0].imu, _fire(biased, np.full(14, 0.05))[0].imu
        assert np.array_equal(a.attitude, b.attitude)
        expected = np.zeros(3) if a.t < 1.0 else np.radians(bias_deg)  # cycle 0's IMU is at 0.1 s: before start_s
        np.testing.assert_allclose(b.rate_body - a.rate_body, expected, atol=1e-15)
    assert np.array_equal(healthy.state_vector(), biased.state_vector())  # the truth is not affected


def test_imu_sample_bias_argument():
    from avrd_common.types import ChaseTruth

    truth = ChaseTruth(t=1.0, position=np.zeros(3), velocity=np.zeros(3), attitude=np.array([0.0, 0.0, 0.0, 1.0]),
                       rate_body=np.array([0.01, 0.0, 0.0]), mass=1900.0)
    s = imu_sample(truth, ImuConfig(0.0, 0.0), np.random.default_rng(0), np.array([0.0, 0.001, 0.0]))
    np.testing.assert_array_equal(s.rate_body, [0.01, 0.001, 0.0])
