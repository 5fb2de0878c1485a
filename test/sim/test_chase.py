"""Chase dynamics: a known burn's Δv and fuel, a pure couple, variable inertia, thrust errors, fuel exhaustion."""
import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry, thruster_layout
from avrd_common.outcomes import Outcome
from avrd_common.types import ThrusterCommand
from avrd_sim.config import ChaseConfig, ImuConfig, TargetConfig
from avrd_sim.core import chase as ch
from avrd_sim.core.rk4 import rk4_step_floats
from avrd_sim.core.truth import TruthModel

LAYOUT = thruster_layout()
EXACT = dict(initial_position_sigma_m=(0.0, 0.0, 0.0), initial_velocity_sigma_mps=(0.0, 0.0, 0.0),
             thrust_error_sigma=0.0)


def _model(seed=7, **kw) -> TruthModel:
    cfg = ChaseConfig(**{**EXACT, **kw})
    return TruthModel(TargetConfig(tumble_rate_deg_h=0.0), cfg, ImuConfig(), LAYOUT, Geometry(), seed=seed)


def _fire(model: TruthModel, durations: dict[int, float]) -> None:
    """One cycle with thrusters (1-based numbers) firing for the given seconds from the command time."""
    ci = model.begin_cycle()
    d = np.zeros(14)
    for j, s in durations.items():
        d[j - 1] = s
    model.end_cycle(ThrusterCommand(cycle=ci.cycle, t=model.t, durations=d))


def test_burn_at_origin_matches_rocket_equation_and_fuel_rate():
    q = qt.from_ypr_deg(40.0, 10.0, 0.0)
    e = np.zeros(14)
    e[0] = 1.0  # thruster 1: +x, 360 N
    force, torque, mdot = ch.thrust_effects(LAYOUT, e)
    assert np.allclose(force, [360.0, 0, 0]) and np.allclose(torque, 0.0)
    assert mdot == pytest.approx(-c.FUEL_PER_IMPULSE * 360.0)
    y = ch.pack_state(np.zeros(3), np.zeros(3), np.zeros(3), q, 1900.0).tolist()
    t, h = 0.0, 0.05
    for _ in range(20):  # 1 s
        y = rk4_step_floats(lambda tt, yy: ch.chase_derivative(tt, yy, tuple(force), tuple(torque), mdot), t, y, h)
        t += h
    m1 = 1900.0 + mdot
    dv = 360.0 / -mdot * np.log(1900.0 / m1)  # rocket equation (≈ F t / m)
    assert y[13] == pytest.approx(m1, rel=1e-12)
    assert np.allclose(y[3:6], dv * qt.rotate_to_primary(q, [1, 0, 0]), atol=1e-9)
    assert dv == pytest.approx(360.0 / 1900.0, rel=1e-3)


def test_truth_burn_delta_v_and_fuel_against_a_coasting_twin():
    burn, coast = _model(), _model()
    _fire(burn, {1: 0.31})  # 0.31 s: not a multiple of the 1/30 s sub-step
    _fire(coast, {})
    used = c.FUEL_PER_IMPULSE * 360.0 * 0.31
    assert burn.fuel_used == pytest.approx(used, rel=1e-12)
    assert coast.fuel_used == 0.0
    x_body = qt.rotate_to_primary(burn.chase_truth().attitude, [1, 0, 0])
    dv = burn.chase_truth().velocity - coast.chase_truth().velocity
    assert np.allclose(dv, 360.0 * 0.31 / (c.EMPTY_MASS + c.INITIAL_FUEL - used / 2) * x_body, rtol=1e-5, atol=1e-7)


def test_couple_gives_torque_without_force():
    e = np.zeros(14)
    e[[1, 4]] = 1.0  # 2 (+y front) + 5 (−y rear): yaw couple
    force, torque, _ = ch.thrust_effects(LAYOUT, e)
    assert np.allclose(force, 0.0) and np.allclose(torque, [0, 0, 2 * 160.0 * 0.75])
    tilted = dict(point_at_target=False, initial_ypr_deg=(30.0, 20.0, 10.0))  # no identity-attitude shortcuts
    burn, coast = _model(**tilted), _model(**tilted)
    _fire(burn, {2: 0.5, 5: 0.5})
    _fire(coast, {})
    b, k = burn.chase_truth(), coast.chase_truth()
    assert np.allclose(b.velocity, k.velocity, atol=1e-12) and np.allclose(b.position, k.position, atol=1e-12)
    # yaw rate from the momentum kick: τ t / I_z (about the body z axis, which the yaw does not move)
    assert b.rate_body[2] == pytest.approx(240.0 * 0.5 / ch.inertia_diag(b.mass)[2], rel=1e-3)
    assert abs(b.rate_body[0]) < 1e-9 and abs(b.rate_body[1]) < 1e-9
    roll = _model(**tilted)
    q0 = roll.chase_truth().attitude
    _fire(roll, {10: 0.5, 11: 0.5})  # roll couple about +x, the axis whose inertia changes most with fuel
    r = roll.chase_truth()
    i_x = ch.inertia_diag(r.mass)[0]
    assert r.rate_body[0] == pytest.approx(240.0 * 0.5 / i_x, rel=1e-3)
    assert abs(r.rate_body[1]) < 1e-9 and abs(r.rate_body[2]) < 1e-9
    # the attitude turned by ∫ω = τ t²/(2 I_x) about body x during the 0.5 s burn (it ends with the cycle)
    expected = qt.integrate_body_rate(q0, [240.0 * 0.25 / (2 * i_x), 0.0, 0.0], 1.0)
    assert qt.angle_between_deg(r.attitude, expected) < 1e-4
    assert np.allclose(r.velocity, k.velocity, atol=1e-12)


def test_inertia_grows_with_fuel():
    assert np.allclose(ch.inertia_diag(c.EMPTY_MASS), c.EMPTY_INERTIA_DIAG)
    assert np.allclose(ch.inertia_diag(c.EMPTY_MASS + 100.0),
                       np.array(c.EMPTY_INERTIA_DIAG) + 100.0 * np.array(c.FUEL_INERTIA_PER_KG_DIAG))


def test_thrust_errors_drawn_per_firing_change_the_burn():
    nominal = c.FUEL_PER_IMPULSE * 360.0 * 1.5  # 0.5 s + 0.5 s (first firing, into begin_cycle) + 0.5 s (second)
    exact = _model()
    _fire(exact, {1: 1.0})
    _fire(exact, {1: 1.0})
    assert exact.fuel_used == pytest.approx(nominal, rel=1e-9)
    used = []
    for _ in range(2):  # same seed: the same errors
        m = _model(thrust_error_sigma=0.05)
        _fire(m, {1: 1.0})
        _fire(m, {1: 1.0})
        used.append(m.fuel_used)
    assert used[0] == used[1]
    assert abs(used[0] / nominal - 1.0) > 1e-4 and abs(used[0] / nominal - 1.0) < 0.25
    other = _model(seed=8, thrust_error_sigma=0.05)
    _fire(other, {1: 1.0})
    _fire(other, {1: 1.0})
    assert other.fuel_used != used[0]


def test_fuel_exhaustion_ends_the_run_at_the_right_time():
    m = _model(fuel_kg=0.05)
    ci = m.begin_cycle()
    t_cmd = m.t
    d = np.zeros(14)
    d[0] = 1.2
    m.end_cycle(ThrusterCommand(cycle=ci.cycle, t=t_cmd, durations=d))
    assert m.outcome is not None and m.outcome.outcome is Outcome.FUEL_EXHAUSTED
    assert m.outcome.t == pytest.approx(t_cmd + 0.05 / (c.FUEL_PER_IMPULSE * 360.0), abs=1e-9)
    assert m.fuel == 0.0 and m.outcome.fuel_used_kg == pytest.approx(0.05)
    t_end = m.t
    m.advance(5.0)  # frozen after an outcome
    assert m.t == t_end


def test_empty_tank_fires_nothing():
    m, coast = _model(fuel_kg=0.0), _model(fuel_kg=0.0)
    coast.begin_cycle()
    _fire(m, {1: 0.5})
    assert m.outcome is not None and m.outcome.outcome is Outcome.FUEL_EXHAUSTED
    assert m.t == pytest.approx(c.COMMAND_OFFSET)  # the run ends when the burn is commanded
    assert np.array_equal(m.chase_truth().velocity, coast.chase_truth().velocity)
