"""Torque-free target: conservation laws, the seed's constant spin, and an independent Euler-equation solve."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_sim.config import TargetConfig
from avrd_sim.core.target import initial_target_state, propagate_target, rate_body, tumble_axis_body

ASYM = (20000.0, 28000.0, 35000.0)


def _trajectory(cfg: TargetConfig, t_end: float, dt: float):
    tr = initial_target_state(cfg)
    out = [tr]
    for _ in range(round(t_end / dt)):
        tr = propagate_target(tr, dt, cfg.inertia_diag)
        out.append(tr)
    return out


def _rate_from_attitudes(q_prev, q_next, dt):
    """Body rate from the attitude history alone: ω ≈ 2 vec(q⁻¹ ⊙ q̇) by central difference."""
    q_mid = qt.normalize(q_prev + q_next)
    qdot = (q_next - q_prev) / (2 * dt)
    return 2.0 * qt.qmul(qt.conj(q_mid), qdot)[:3]


def test_initial_state_units_and_axis():
    cfg = TargetConfig(initial_ypr_deg=(30.0, -10.0, 5.0), tumble_axis="yaw", tumble_rate_deg_h=2000.0)
    tr = initial_target_state(cfg)
    w = 2000.0 * np.pi / 180 / 3600
    assert np.allclose(tr.rate_body, [0, 0, w])
    assert np.allclose(qt.rotate_to_body(tr.attitude, tr.angular_momentum), np.array(cfg.inertia_diag) * [0, 0, w])
    assert np.allclose(rate_body(tr.attitude, tr.angular_momentum, cfg.inertia_diag), tr.rate_body)


@pytest.mark.parametrize(
    "cfg",
    [
        TargetConfig(initial_ypr_deg=(10.0, 20.0, -30.0), tumble_axis="pitch", tumble_rate_deg_h=4000.0),
        TargetConfig(initial_ypr_deg=(0.0, 45.0, 0.0), tumble_axis=(1.0, 0.6, 0.3), tumble_rate_deg_h=4000.0),
        TargetConfig(tumble_axis=(0.3, 1.0, 0.8), tumble_rate_deg_h=4000.0, inertia_diag=ASYM),
    ],
    ids=["principal", "non-principal-axisymmetric", "non-principal-asymmetric"],
)
def test_momentum_and_energy_conserved_over_300_s(cfg):
    dt = 0.5
    traj = _trajectory(cfg, 300.0, dt)
    inertia = np.array(cfg.inertia_diag)
    L0 = traj[0].angular_momentum
    E0 = 0.5 * traj[0].rate_body @ (inertia * traj[0].rate_body)
    for tr in traj[::60]:
        # body rate from the attitude history alone (central difference over 2 × 0.01 s), not from the state's L
        a, b, m = tr, propagate_target(tr, 0.02, cfg.inertia_diag), propagate_target(tr, 0.01, cfg.inertia_diag)
        w = _rate_from_attitudes(a.attitude, b.attitude, 0.01)
        h_body = inertia * w
        assert np.linalg.norm(h_body) == pytest.approx(np.linalg.norm(L0), rel=1e-6)
        assert np.allclose(qt.rotate_to_primary(m.attitude, h_body), L0, rtol=0, atol=1e-6 * np.linalg.norm(L0))
        assert 0.5 * w @ (inertia * w) == pytest.approx(E0, rel=1e-6)
    # the non-principal bodies really move their rate in body axes (nutation), the principal one does not
    drift = np.linalg.norm(traj[-1].rate_body - traj[0].rate_body) / np.linalg.norm(traj[0].rate_body)
    assert (drift < 1e-9) if isinstance(cfg.tumble_axis, str) else (drift > 1e-2)


def test_principal_spin_is_the_seeds_constant_rate_rotation():
    cfg = TargetConfig(initial_ypr_deg=(5.0, 10.0, 15.0), tumble_axis="yaw", tumble_rate_deg_h=3000.0)
    tr = propagate_target(initial_target_state(cfg), 300.0, cfg.inertia_diag)
    w = 3000.0 * c.DEG_H_TO_RAD_S
    expected = qt.integrate_body_rate(qt.from_ypr_deg(5.0, 10.0, 15.0), [0, 0, w], 300.0)  # TRGATT
    assert qt.angle_between_deg(tr.attitude, expected) < 1e-8


def test_matches_independent_euler_equation_solution():
    cfg = TargetConfig(tumble_axis=(0.3, 1.0, 0.8), tumble_rate_deg_h=4000.0, inertia_diag=ASYM)
    tr0 = initial_target_state(cfg)
    inertia = np.array(ASYM)

    def euler(_t, s):  # ω̇ = I⁻¹(Iω × ω), q̇ = ½ q ⊙ ω: body-rate form, no angular-momentum state
        w, q = s[:3], s[3:]
        return np.concatenate([np.cross(inertia * w, w) / inertia, 0.5 * qt.qmul(q, np.append(w, 0.0))])

    sol = solve_ivp(euler, (0.0, 300.0), np.concatenate([tr0.rate_body, tr0.attitude]), rtol=1e-11, atol=1e-13)
    tr = propagate_target(tr0, 300.0, ASYM)
    assert qt.angle_between_deg(tr.attitude, sol.y[3:, -1]) < 1e-6
    assert np.allclose(tr.rate_body, sol.y[:3, -1], rtol=0, atol=1e-9)


@pytest.mark.parametrize("axis", ["spin", (0.0, 0.0, 0.0), (1.0, float("nan"), 0.0)])
def test_bad_axis_raises(axis):
    with pytest.raises(ValueError):
        tumble_axis_body(axis)
