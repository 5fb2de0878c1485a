"""TruthModel: cycle timing, determinism, initial state, outcomes through the public API, bad input."""

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry, thruster_layout
from avrd_common.outcomes import Outcome
from avrd_common.types import ThrusterCommand
from avrd_sim.config import ChaseConfig, ImuConfig, TargetConfig
from avrd_sim.core.truth import TruthModel

LAYOUT = thruster_layout()


def _model(seed=1, target=None, chase=None, **kw) -> TruthModel:
    return TruthModel(target or TargetConfig(tumble_axis=(0.2, 1.0, 0.4), tumble_rate_deg_h=3000.0),
                      chase or ChaseConfig(), ImuConfig(), LAYOUT, Geometry(), seed=seed, **kw)


def _command(ci, t, pattern, lens="long"):
    return ThrusterCommand(cycle=ci.cycle, t=t, durations=np.asarray(pattern, dtype=float), lens=lens)


def _pattern(k: int) -> np.ndarray:
    """A varied but reproducible command sequence (couples, side and axial burns)."""
    d = np.zeros(14)
    d[k % 14] = 0.1 + 0.05 * (k % 7)
    d[(3 * k + 5) % 14] = 0.4
    return d


def test_cycle_timing_lamps_imu_and_lens():
    m = _model()
    ci = m.begin_cycle()
    assert ci.cycle == 0 and ci.t0 == 0.0 and ci.lens == "long"
    assert [f.lamp for f in ci.flashes] == [2, 1, 3, 2] and [f.index for f in ci.flashes] == [0, 1, 2, 3]
    assert np.allclose([f.chase.t for f in ci.flashes], np.arange(4) / 30.0, atol=1e-12)
    assert np.allclose([f.target.t for f in ci.flashes], np.arange(4) / 30.0, atol=1e-12)
    assert ci.imu.t == pytest.approx(0.1, abs=1e-12)
    assert m.t == pytest.approx(22.0 / 30.0, abs=1e-12)
    m.end_cycle(_command(ci, m.t, np.zeros(14), lens="short"))
    assert m.t == pytest.approx(37.0 / 30.0, abs=1e-12) and m.cycle == 1
    ci2 = m.begin_cycle()
    assert ci2.cycle == 1 and ci2.t0 == pytest.approx(37.0 / 30.0, abs=1e-12) and ci2.lens == "short"
    # the truth really moves between flashes (the target tumbles, the chase drifts)
    assert qt.angle_between_deg(ci2.flashes[0].target.attitude, ci2.flashes[3].target.attitude) > 0.05
    assert not np.array_equal(ci2.flashes[0].chase.position, ci2.flashes[3].chase.position)


def test_same_seed_same_commands_bit_identical():
    runs = []
    for _ in range(2):
        m = _model(seed=42, chase=ChaseConfig(thrust_error_sigma=0.05))
        imus = []
        for k in range(12):
            ci = m.begin_cycle()
            imus.append(np.concatenate([ci.imu.attitude, ci.imu.rate_body]))
            m.end_cycle(_command(ci, m.t, _pattern(k)))
        runs.append((m.state_vector(), np.array(imus), m.fuel_used))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2] > 0.0
    other = _model(seed=43)
    assert not np.array_equal(other.state_vector(), _model(seed=42).state_vector())


def test_initial_state_draw_and_pointing():
    cfg = ChaseConfig()
    starts = np.array([_model(seed=s).chase_truth().position for s in range(60)])
    assert np.allclose(starts.mean(axis=0), cfg.initial_position_m, atol=3 * 20.0 / np.sqrt(60) + 1)
    assert np.allclose(starts.std(axis=0), cfg.initial_position_sigma_m, rtol=0.35)
    ct = _model(seed=5).chase_truth()
    x_b = qt.rotate_to_primary(ct.attitude, [1, 0, 0])
    z_b = qt.rotate_to_primary(ct.attitude, [0, 0, 1])
    assert np.allclose(x_b, -ct.position / np.linalg.norm(ct.position), atol=1e-12)
    # z as close as possible to primary +z: the remaining freedom (roll about x) maximises z_b·ẑ
    best = np.array([0, 0, 1.0]) - x_b[2] * x_b
    assert z_b @ [0, 0, 1] == pytest.approx(np.linalg.norm(best), abs=1e-12)
    assert np.allclose(ct.rate_body, 0.0) and ct.mass == c.EMPTY_MASS + cfg.fuel_kg
    ypr = _model(chase=ChaseConfig(point_at_target=False, initial_ypr_deg=(30.0, 0.0, 0.0))).chase_truth()
    assert qt.angle_between_deg(ypr.attitude, qt.from_ypr_deg(30.0, 0.0, 0.0)) < 1e-9


def test_thrust_from_the_previous_command_acts_through_begin_cycle():
    exact = ChaseConfig(thrust_error_sigma=0.0)
    m = _model(chase=exact)
    ci = m.begin_cycle()
    d = np.zeros(14)
    d[0] = 1.0  # 1 s from the command: 0.5 s now, 0.5 s into the next begin_cycle
    m.end_cycle(_command(ci, m.t, d))
    rate = c.FUEL_PER_IMPULSE * 360.0
    assert m.fuel_used == pytest.approx(0.5 * rate, rel=1e-9)
    m.begin_cycle()
    assert m.fuel_used == pytest.approx(1.0 * rate, rel=1e-9)
    m.end_cycle(_command(ci, m.t, np.zeros(14)))  # a new command switches everything off
    assert m.fuel_used == pytest.approx(1.0 * rate, rel=1e-9)


def test_time_limit_and_freeze():
    m = _model(time_limit=2.0)
    for _ in range(2):  # 0 → 37/30 → 1.967 s (second begin_cycle) → 2.0 s, clamped inside the second end_cycle
        ci = m.begin_cycle()
        assert m.outcome is None
        m.end_cycle(_command(ci, m.t, np.zeros(14)))
    assert m.outcome is not None and m.outcome.outcome is Outcome.TIME_LIMIT and m.t == 2.0 and m.outcome.t == 2.0
    state = m.state_vector()
    ci = m.begin_cycle()  # frozen: the flashes all see the final state
    assert m.t == 2.0 and all(f.chase.t == 2.0 for f in ci.flashes)
    assert np.array_equal(m.state_vector(), state)


def test_docking_through_the_api():
    g = Geometry()
    facing = (180.0, 0.0, 0.0)  # chase x along target −x
    start = g.target_docking_tip + [g.chase_docking_tip[0] + 0.6, 0.0, 0.0]  # tips 0.6 m apart, on the axis
    chase = ChaseConfig(initial_position_m=tuple(start), initial_velocity_mps=(-0.1, 0.0, 0.0),
                        initial_position_sigma_m=(0.0, 0.0, 0.0), initial_velocity_sigma_mps=(0.0, 0.0, 0.0),
                        point_at_target=False, initial_ypr_deg=facing)
    m = _model(target=TargetConfig(initial_ypr_deg=(0.0, 0.0, 0.0), tumble_rate_deg_h=0.0), chase=chase)
    assert m.tip_distance() == pytest.approx(0.6, abs=1e-9)  # what RunStatus.range reports
    m.advance(5.0)
    o = m.outcome
    assert o is not None and o.outcome is Outcome.DOCKED
    assert o.t == pytest.approx(2.0, abs=1.5 / 30)  # 0.2 m to go at 0.1 m/s, detected within a sub-step
    assert o.tip_distance_m <= 0.4 and o.closing_speed_mps == pytest.approx(0.1, abs=1e-3)
    assert o.misalignment_deg < 1e-6 and o.lateral_miss_m < 1e-6 and o.fuel_used_kg == 0.0


def test_tip_distance_is_the_one_of_the_boundary_truths():
    """``tip_distance()`` reads the state itself; it is the same float as from the ChaseTruth/TargetTruth copies."""
    from avrd_sim.core.outcome import tip_distance

    m = _model(seed=3)
    for k in range(3):
        ci = m.begin_cycle()
        ct, tt = m.chase_truth(), m.target_truth()
        assert m.tip_distance() == tip_distance(ct.position, ct.attitude, tt.attitude, Geometry())
        m.end_cycle(_command(ci, ci.t0, _pattern(k)))


def test_crash_through_the_api():
    chase = ChaseConfig(initial_position_m=(0.0, 0.0, 4.0), initial_velocity_mps=(0.0, 0.0, -0.5),
                        initial_position_sigma_m=(0.0, 0.0, 0.0), initial_velocity_sigma_mps=(0.0, 0.0, 0.0))
    m = _model(target=TargetConfig(initial_ypr_deg=(0.0, 0.0, 0.0), tumble_rate_deg_h=0.0), chase=chase)
    m.advance(5.0)
    assert m.outcome is not None and m.outcome.outcome is Outcome.CRASHED
    assert m.outcome.t == pytest.approx(1.7, abs=1.5 / 30)  # box bottom 3.0 m → cylinder top 2.15 m at 0.5 m/s


@pytest.mark.parametrize(
    "durations, lens",
    [(np.zeros(13), "long"), (np.full(14, -0.1), "long"), (np.full(14, np.nan), "long"), (np.zeros(14), "wide")],
)
def test_bad_command_raises_clearly(durations, lens):
    m = _model()
    ci = m.begin_cycle()
    with pytest.raises(ValueError):
        m.end_cycle(ThrusterCommand(cycle=ci.cycle, t=m.t, durations=durations, lens=lens))


@pytest.mark.parametrize("kw", [dict(seed=-1), dict(step=0.0), dict(time_limit=float("nan")), dict(docking_radius=-1)])
def test_bad_construction_raises(kw):
    with pytest.raises(ValueError):
        _model(**kw)


def test_a_300_s_run_of_firings_ends_exactly_at_its_time_limit():
    m = _model(time_limit=300.0, chase=ChaseConfig(thrust_error_sigma=0.03))
    k = 0
    while m.outcome is None:
        ci = m.begin_cycle()
        m.end_cycle(_command(ci, m.t, _pattern(k)))
        k += 1
    assert m.outcome.outcome is Outcome.TIME_LIMIT and m.t == 300.0
