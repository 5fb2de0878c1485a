"""The truth's fused RK4 sub-step is the reference scheme (rk4_step_floats on chase_derivative + target_derivative)
to the last bit, on random states, thrusts and step sizes."""
import math

import numpy as np

from avrd_common import constants as c
from avrd_sim.core import chase as ch
from avrd_sim.core.rk4 import rk4_step_floats
from avrd_sim.core.target import target_derivative
from avrd_sim.core.truth_rk4 import trig_at, truth_derivative, truth_params, truth_rk4_step


def _random_case(rng):
    y = [*rng.normal(0.0, 100.0, 3), *rng.normal(0.0, 1.0, 3), *rng.normal(0.0, 50.0, 3), *rng.normal(0.0, 1.0, 4),
         c.EMPTY_MASS + rng.uniform(0.0, 200.0), *rng.normal(0.0, 1.0, 4)]
    y = [float(v) for v in y]
    force = tuple(float(v) for v in rng.normal(0.0, 300.0, 3)) if rng.random() < 0.7 else (0.0, 0.0, 0.0)
    torque = tuple(float(v) for v in rng.normal(0.0, 200.0, 3)) if rng.random() < 0.7 else (-0.0, 0.0, -0.0)
    mdot = -float(rng.uniform(0.0, 0.2)) if rng.random() < 0.7 else 0.0
    L = tuple(float(v) for v in rng.normal(0.0, 1000.0, 3))
    inertia = tuple(float(v) for v in rng.uniform(1e4, 3e4, 3))
    return y, force, torque, mdot, L, inertia


def _bits(values):
    return np.asarray(values, dtype=float).tobytes()


def test_fused_step_is_the_reference_step_bit_for_bit():
    rng = np.random.default_rng(7)
    for _ in range(400):
        y, force, torque, mdot, L, inertia = _random_case(rng)
        t = float(rng.uniform(0.0, 600.0))
        h = float(rng.choice([c.FLASH_DT, rng.uniform(1e-6, c.FLASH_DT)]))

        def deriv(tt, yy, force=force, torque=torque, mdot=mdot, L=L, inertia=inertia):
            return ch.chase_derivative(tt, yy[:ch.STATE_SIZE], force, torque, mdot) + target_derivative(
                yy[ch.STATE_SIZE:], L, inertia)

        ref = rk4_step_floats(deriv, t, y, h)
        p = truth_params(force, torque, mdot, L, inertia)
        got, end = truth_rk4_step(t, y, h, p)
        assert _bits(got) == _bits(ref)
        again, _ = truth_rk4_step(t, y, h, p, start=trig_at(t))  # reused trigonometry
        assert _bits(again) == _bits(ref)
        assert end == trig_at(t + h)
        _, sn, cn = trig_at(t)
        assert _bits(truth_derivative(y, sn, cn, p)) == _bits(deriv(t, y))


def test_trigonometry_of_another_time_is_not_reused():
    rng = np.random.default_rng(3)
    y, force, torque, mdot, L, inertia = _random_case(rng)
    p = truth_params(force, torque, mdot, L, inertia)
    ref, _ = truth_rk4_step(10.0, y, 0.02, p)
    got, _ = truth_rk4_step(10.0, y, 0.02, p, start=(9.0, math.sin(1.0), 0.5))
    assert _bits(got) == _bits(ref)
