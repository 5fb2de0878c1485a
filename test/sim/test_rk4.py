"""RK4 (PROPTR's scheme) is really fourth order and lands on the end time."""
import numpy as np
import pytest

from avrd_sim.core.rk4 import rk4_integrate, rk4_step_floats

# damped oscillator y'' + 0.2 y' + 4 y = 0 as a first-order system, with its closed-form solution
A = np.array([[0.0, 1.0], [-4.0, -0.2]])


def exact(t: float) -> np.ndarray:
    from scipy.linalg import expm

    return expm(A * t) @ np.array([1.0, 0.5])


def f(_t, y):
    return A @ y


def test_fourth_order_convergence():
    errs = [np.linalg.norm(rk4_integrate(f, 0.0, np.array([1.0, 0.5]), 5.0, h) - exact(5.0)) for h in (0.1, 0.05)]
    ratio = errs[0] / errs[1]
    assert 13.0 < ratio < 19.0, ratio  # 2⁴ = 16


def test_float_variant_is_the_same_scheme_and_time_dependent_rhs():
    # y' = cos t · y, y = exp(sin t): time enters the stages (t + h/2, t + h)
    def g(t, y):
        return [np.cos(t) * y[0]]

    def run(h, n):
        y, t = [1.0], 0.0
        for _ in range(n):
            y = rk4_step_floats(g, t, y, h)
            t += h
        return abs(y[0] - np.exp(np.sin(t)))

    e1, e2 = run(0.2, 20), run(0.1, 40)
    assert 13.0 < e1 / e2 < 19.0
    y_np = rk4_integrate(lambda t, y: np.cos(t) * y, 0.0, np.array([1.0]), 4.0, 0.2)
    y_fl = [1.0]
    for i in range(20):
        y_fl = rk4_step_floats(g, i * 0.2, y_fl, 0.2)
    assert y_np[0] == pytest.approx(y_fl[0], rel=1e-12)


def test_last_step_is_shortened_to_land_on_t1():
    y = rk4_integrate(f, 0.0, np.array([1.0, 0.5]), 1.03, 0.1)  # 10 full steps + one of 0.03
    assert np.allclose(y, exact(1.03), atol=1e-4)  # RK4 error at h = 0.1 is ≈ 2e-5
    assert np.linalg.norm(y - exact(1.0)) > 1e-2 and np.linalg.norm(y - exact(1.1)) > 1e-2


@pytest.mark.parametrize("step", [0.0, -0.1, float("nan")])
def test_bad_step_raises(step):
    with pytest.raises(ValueError):
        rk4_integrate(f, 0.0, np.array([1.0, 0.5]), 1.0, step)
