"""PRPESA: eq [18]'s F is the Jacobian of the dynamics; RK2 propagation matches an independent integration."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_estimation.core import attitude_dynamics as dyn

I_DIAG = np.array(c.TARGET_INERTIA_DIAG)
I_INV = np.diag(1.0 / I_DIAG)


def _fd_jacobian(x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    j = np.zeros((7, 7))
    for i in range(7):
        step = h * max(1.0, abs(x[i]))
        dx = np.zeros(7)
        dx[i] = step
        j[:, i] = (dyn.attitude_rate(x + dx, I_INV) - dyn.attitude_rate(x - dx, I_INV)) / (2 * step)
    return j


@pytest.mark.parametrize("unit", [True, False])
def test_jacobian_eq18_matches_finite_differences(unit):
    rng = np.random.default_rng(10)
    for _ in range(20):
        q = rng.normal(size=4)
        q = qt.normalize(q) if unit else q * rng.uniform(0.5, 1.5) / np.linalg.norm(q)
        x = np.concatenate([q, rng.normal(scale=500.0, size=3)])
        f = dyn.jacobian(x, I_INV)
        fd = _fd_jacobian(x)
        assert np.allclose(f, fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())
        assert np.all(f[4:] == 0.0)


def test_omega_matrix_and_d_matrices_are_the_stated_identities():
    rng = np.random.default_rng(11)
    q = qt.normalize(rng.normal(size=4))
    w = rng.normal(size=3)
    assert np.allclose(dyn.omega_matrix(w) @ q, qt.qmul(q, np.append(w, 0.0)))
    cm, d = dyn.cmpcd(q)
    assert np.allclose(cm @ w, qt.qmul(q, np.append(w, 0.0)))
    for i in range(4):  # D_i = ½ ∂A/∂q_i
        e = np.zeros(4)
        e[i] = 1e-6
        assert np.allclose(d[i], 0.5 * (qt.dcm(q + e) - qt.dcm(q - e)) / 2e-6, atol=1e-8)


def _reference(q0: np.ndarray, w0: np.ndarray, t_end: float) -> np.ndarray:
    """Independent: Euler's equations in body axes plus q̇ = ½ q ⊙ ω, DOP853 at rtol 1e-10."""

    def f(_t, y):
        q, w = y[:4], y[4:]
        return np.concatenate([0.5 * qt.qmul(q, np.append(w, 0.0)), np.cross(I_DIAG * w, w) / I_DIAG])

    sol = solve_ivp(f, (0.0, t_end), np.concatenate([q0, w0]), method="DOP853", rtol=1e-10, atol=1e-12)
    return qt.normalize(sol.y[:4, -1])


def _propagate(q0, L, t_end, max_step, form="heun"):
    n = int(round(t_end / c.CYCLE_DT))
    x, p = np.concatenate([q0, L]), np.eye(7)
    for _ in range(n):
        x, p = dyn.prpesa(x, p, t_end / n, I_INV, np.zeros(7), max_step, form)
    return x


@pytest.mark.parametrize("axis", [(0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.3, 1.0, 0.5), (1.0, 0.2, 0.1)])
def test_torque_free_propagation_matches_solve_ivp_over_300s(axis):
    ax = np.array(axis) / np.linalg.norm(axis)
    w0 = ax * 4000.0 * c.DEG_H_TO_RAD_S
    q0 = qt.from_ypr_deg(30.0, -20.0, 10.0)
    L = qt.dcm(q0).T @ (I_DIAG * w0)
    ref = _reference(q0, w0, 300.0)
    err_cycle = np.radians(qt.angle_between_deg(_propagate(q0, L, 300.0, 1.25)[:4], ref))
    err_sub = np.radians(qt.angle_between_deg(_propagate(q0, L, 300.0, 0.25)[:4], ref))
    err_printed = np.radians(qt.angle_between_deg(_propagate(q0, L, 300.0, 1.25, "as_printed")[:4], ref))
    assert err_cycle < 2e-4  # one step per cycle: far below any measurement error
    assert err_sub < 5e-6
    assert err_sub < err_cycle / 10  # second order: (1.23/0.25)² ≈ 24
    assert err_cycle < err_printed  # the Heun reading of eq [5] is the more accurate one


def _phi_error(x: np.ndarray, h: float) -> tuple[float, float]:
    """Φ of eq [2] minus the finite-difference Jacobian of one RK2 step, on the tangent directions."""

    def step(xx):
        return np.concatenate([dyn.rk2_step(xx[:4], xx[4:], I_INV, h), xx[4:]])

    fd = np.zeros((7, 7))
    for i in range(7):
        dx = np.zeros(7)
        dx[i] = 1e-7 * max(1.0, abs(x[i]))
        fd[:, i] = (step(x + dx) - step(x - dx)) / (2 * dx[i])
    phi = dyn.transition(dyn.jacobian(x, I_INV), h)

    def proj(q):  # RK2 renormalises (removes the norm direction), Φ does not
        m = np.eye(7)
        m[:4, :4] -= np.outer(q, q)
        return m

    d = proj(step(x)[:4]) @ (phi - fd) @ proj(x[:4])
    return float(np.abs(d[:, :4]).max()), float(np.abs(d[:, 4:]).max() / np.abs(fd[:, 4:]).max())


def test_phi_of_eq2_approximates_the_rk2_map_jacobian():
    rng = np.random.default_rng(12)
    x = np.concatenate([qt.normalize(rng.normal(size=4)), I_DIAG * [0.01, 0.015, -0.005]])
    e_q, e_l = _phi_error(x, c.CYCLE_DT)
    # eq [2] freezes F over the step: the residual is ½Δt²·dF/dt ~ (ωΔt)², ≈ 1e-4 here (a wrong F gives ~1e-2)
    assert e_q < 3e-4 and e_l < 1e-5
    e_q4, _ = _phi_error(x, c.CYCLE_DT / 4)
    assert e_q4 < e_q / 8  # and it shrinks as Δt²
