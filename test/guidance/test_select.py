"""SELECT / TABLE2 rebuilt on the project layout: each ternary request gives the wanted force and torque signs."""
from itertools import product

import numpy as np
import pytest

from avrd_common.geometry import thruster_layout
from avrd_guidance.core.allocate import impulse_durations
from avrd_guidance.core.channels import net_force_torque
from avrd_guidance.core.table2_reference import FORCE_CASES, force_case_index, select_thrusters, table2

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
