"""SELECT / TABLE2 rebuilt on the project layout: each ternary request gives the wanted force and torque signs."""
from itertools import product

import numpy as np
import pytest

from avrd_common.geometry import thruster_layout
from avrd_guidance.core.allocate import impulse_durations
from avrd_guidance.core.channels import net_force_torque
from avrd_guidance.core.select import FORCE_CASES, force_case_index, select_thrusters, table2

LAYOUT = thruster_layout()
TOL = 1e-9


def test_there_are_26_distinct_force_cases():
    assert len(FORCE_CASES) == 26 and len(set(FORCE_CASES)) == 26
    assert sorted(force_case_index(c) for c in FORCE_CASES) == list(range(1, 27))


@pytest.mark.parametrize("force_dir", FORCE_CASES)
def test_every_force_case_gives_force_in_wanted_octant_and_no_torque(force_dir):
    on = select_thrusters(force_dir, (0, 0, 0))
    assert set(np.unique(on)) <= {0.0, 1.0}
    force, torque = net_force_torque(on, LAYOUT)
    assert np.allclose(torque, 0.0, atol=TOL)
    for want, got in zip(force_dir, force, strict=True):
        if want == 0:
            assert abs(got) < TOL
        else:
            assert np.sign(got) == want and abs(got) > 100.0
    assert np.array_equal(table2(force_case_index(force_dir)), on)


@pytest.mark.parametrize("torque_dir", [c for c in product((-1, 0, 1), repeat=3) if c != (0, 0, 0)])
def test_every_torque_case_gives_wanted_torque_sign_and_no_force(torque_dir):
    on = select_thrusters((0, 0, 0), torque_dir)
    force, torque = net_force_torque(on, LAYOUT)
    assert np.allclose(force, 0.0, atol=TOL)
    for want, got in zip(torque_dir, torque, strict=True):
        assert (abs(got) < TOL) if want == 0 else (np.sign(got) == want and abs(got) > 50.0)


def test_combined_requests_have_the_wanted_signs_everywhere():
    for f in product((-1, 0, 1), repeat=3):
        for t in product((-1, 0, 1), repeat=3):
            force, torque = net_force_torque(select_thrusters(f, t), LAYOUT)
            assert np.array_equal(np.sign(np.round(force, 9)), f)
            assert np.array_equal(np.sign(np.round(torque, 9)), t)


def test_single_thruster_for_force_plus_torque_on_one_channel():
    on = select_thrusters((0, 1, 0), (0, 0, 1))
    assert np.flatnonzero(on).tolist() == [1]  # thruster 2 alone: +y force, +z torque


@pytest.mark.parametrize("bad", [(2, 0, 0), (0.5, 0, 0), (0, 0), ("a", 0, 0), (np.nan, 0, 0)])
def test_bad_requests_raise_value_error(bad):
    with pytest.raises(ValueError):
        select_thrusters(bad, (0, 0, 0))


def test_impulse_durations_deliver_random_requests_at_least_cost():
    rng = np.random.default_rng(3)
    for layout in (LAYOUT, thruster_layout(side_thrust=45.0)):
        for _ in range(200):
            jf = rng.normal(scale=40.0, size=3)
            ht = rng.normal(scale=30.0, size=3)
            d = impulse_durations(jf, ht, layout, max_pulse=10.0)
            assert np.all(d >= 0.0)
            force, torque = net_force_torque(d, layout)
            assert np.allclose(force, jf, atol=1e-9) and np.allclose(torque, ht, atol=1e-9)
            # y channel: minimum firing time is max(|u|, |w|) seconds of one thruster
            side = layout.forces[1]
            assert d[1:5].sum() == pytest.approx(max(abs(jf[1]) / side, abs(ht[2]) / (0.75 * side)))


def test_impulse_durations_cap_keeps_direction_and_garbage_gives_zero():
    jf, ht = np.array([0.0, 1000.0, 0.0]), np.array([0.0, 0.0, 300.0])
    d = impulse_durations(jf, ht, LAYOUT, max_pulse=1.0)
    assert d.max() == pytest.approx(1.0)
    force, torque = net_force_torque(d, LAYOUT)
    assert force[1] / torque[2] == pytest.approx(1000.0 / 300.0)
    assert not impulse_durations([np.nan, 0, 0], [0, 0, 0], LAYOUT).any()
    assert not impulse_durations([1e-3, 0, 0], [0, 0, 0], LAYOUT, min_pulse=0.01).any()


def test_whole_interval_firing_rounds_to_the_nearest_on_off_set():
    """Each thruster on for the whole interval or off; the set nearest in quanta to the wanted impulses."""
    from avrd_common.constants import CYCLE_DT
    from avrd_common.geometry import thruster_layout
    from avrd_guidance.core.channels import net_force_torque
    from avrd_guidance.core.select import whole_interval_firing

    layout = thruster_layout()
    t = CYCLE_DT
    q_x, q_f, q_t = 360.0 * t, 160.0 * t, 120.0 * t  # one thruster's whole-interval impulses
    none = whole_interval_firing(np.array([0.4 * q_x, 0.4 * q_f, 0.0]), np.array([0.0, 0.0, 0.4 * q_t]), layout, t)
    assert not none.any()  # below half a quantum: nothing
    d = whole_interval_firing(np.array([0.7 * q_x, 0.0, 0.0]), np.zeros(3), layout, t)
    assert set(np.flatnonzero(d)) == {0} and d[0] == pytest.approx(t)
    both = whole_interval_firing(np.array([0.0, q_f, 0.0]), np.array([0.0, 0.0, q_t]), layout, t)
    assert np.count_nonzero(both) == 1  # +y force and +yaw torque: one thruster (SELECT)
    j, h = net_force_torque(both, layout)
    assert j[1] == pytest.approx(q_f) and h[2] == pytest.approx(q_t)
    pair = whole_interval_firing(np.array([0.0, 1.8 * q_f, 0.0]), np.zeros(3), layout, t)
    j, h = net_force_torque(pair, layout)
    assert np.count_nonzero(pair) == 2 and j[1] == pytest.approx(2 * q_f) and abs(h[2]) < 1e-9
    assert set(np.unique(pair)) <= {0.0, t}
    assert not whole_interval_firing(np.array([np.nan, 0, 0]), np.zeros(3), layout, t).any()


def test_the_attitude_law_of_table2_asks_for_whole_quanta():
    """With the rate cap at one thruster's rate change and the interval as time constant, a large error asks for
    about one quantum (fired), a small one for none."""
    from avrd_common.constants import CYCLE_DT
    from avrd_common.geometry import thruster_layout
    from avrd_common.rigid_body import chase_inertia_diag
    from avrd_guidance.config import GuidanceConfig
    from avrd_guidance.core.conlaw import attitude_control
    from avrd_guidance.core.select import rate_quanta, whole_interval_firing

    layout, inertia = thruster_layout(), chase_inertia_diag(2000.0)
    q = rate_quanta(layout, inertia, CYCLE_DT)
    assert np.degrees(q[1]) == pytest.approx(120.0 * CYCLE_DT / inertia[1] * 180 / np.pi, rel=1e-9)
    cfg = GuidanceConfig()
    big = attitude_control(np.radians([0.0, 20.0, 0.0]), np.zeros(3), inertia, cfg, q, CYCLE_DT)
    assert whole_interval_firing(np.zeros(3), big, layout, CYCLE_DT).any()
    small = attitude_control(np.radians([0.0, 1.5, 0.0]), np.zeros(3), inertia, cfg, q, CYCLE_DT)
    assert not whole_interval_firing(np.zeros(3), small, layout, CYCLE_DT).any()


def test_the_unseen_part_of_a_whole_interval_firing_is_added_to_the_imu_rate():
    """The IMU's rate is sampled at the 4th flash; a firing from the previous command time goes on to the new one:
    its torque over [t_imu, t_cmd] is the rate change guidance must add, at a mean lag of half that span."""
    from avrd_common.constants import CYCLE_DT, N_THRUSTERS
    from avrd_common.geometry import thruster_layout
    from avrd_common.rigid_body import chase_inertia_diag
    from avrd_common.types import ThrusterCommand
    from avrd_guidance.core.thrust import unseen_rate

    layout, inertia = thruster_layout(), chase_inertia_diag(2000.0)
    d = np.zeros(N_THRUSTERS)
    d[1] = CYCLE_DT  # thruster 2: +y force, +yaw torque, for the whole interval
    last = ThrusterCommand(cycle=0, t=0.733, durations=d)
    t_imu, t_cmd = 0.733 + 0.6, 0.733 + CYCLE_DT
    dw, lag = unseen_rate(last, layout, t_imu, t_cmd, inertia)
    assert dw[2] == pytest.approx(120.0 * (t_cmd - t_imu) / inertia[2]) and dw[0] == dw[1] == 0.0
    assert lag == pytest.approx(0.5 * (t_cmd - t_imu))
    assert not unseen_rate(None, layout, t_imu, t_cmd, inertia)[0].any()


def test_the_whole_interval_attitude_law_is_bang_bang_in_quanta():
    from avrd_common.constants import COMMAND_OFFSET, CYCLE_DT, MEASUREMENT_OFFSET
    from avrd_common.geometry import thruster_layout
    from avrd_common.rigid_body import chase_inertia_diag
    from avrd_guidance.config import GuidanceConfig
    from avrd_guidance.core.conlaw import attitude_control_quanta
    from avrd_guidance.core.select import rate_quanta
    from avrd_guidance.core.thrust import centres_aid

    layout, inertia = thruster_layout(), chase_inertia_diag(2000.0)
    q = rate_quanta(layout, inertia, CYCLE_DT)
    cfg = GuidanceConfig(allocation="table2")
    latency = COMMAND_OFFSET - MEASUREMENT_OFFSET
    far = attitude_control_quanta(np.radians([0.0, 20.0, 0.0]), np.zeros(3), inertia, q, CYCLE_DT, latency, cfg)
    assert far[1] == pytest.approx(-inertia[1] * q[1])  # one quantum toward zero error
    near = attitude_control_quanta(np.radians([0.0, 2.0, 0.0]), np.array([0.0, q[1], 0.0]), inertia, q, CYCLE_DT,
                                   latency, cfg)
    assert near[1] == pytest.approx(-inertia[1] * q[1])  # inside the stopping distance: stop the rotation
    assert centres_aid(100.0, cfg) and not centres_aid(10.0, cfg) and not centres_aid(100.0, GuidanceConfig())
