"""The written-down conventions hold: dcm(q) is the report's A(q), qmul is eq [22]'s T(p) r."""
import numpy as np
from scipy.spatial.transform import Rotation

from avrd_common import quaternion as qt


def test_dcm_is_transpose_of_scipy_matrix_and_paper_formula():
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = qt.normalize(rng.normal(size=4))
        assert np.allclose(qt.dcm(q), Rotation.from_quat(q).as_matrix().T, atol=1e-12)


def test_qmul_matches_tmat_and_scipy_composition():
    rng = np.random.default_rng(2)
    for _ in range(20):
        p, r = qt.normalize(rng.normal(size=4)), qt.normalize(rng.normal(size=4))
        assert np.allclose(qt.qmul(p, r), qt.tmat(p) @ r)
        assert np.allclose(
            qt.canonical(qt.qmul(p, r)), qt.canonical((Rotation.from_quat(p) * Rotation.from_quat(r)).as_quat())
        )


def test_ypr_sequence_and_round_trip():
    q = qt.from_ypr_deg(90.0, 0.0, 0.0)
    # a body yawed 90°: its x axis points along primary +y
    assert np.allclose(qt.rotate_to_primary(q, [1, 0, 0]), [0, 1, 0], atol=1e-12)
    assert np.allclose(qt.from_dcm(qt.dcm(q)), q)


def test_body_rate_integration_matches_kinematics():
    q = qt.from_ypr_deg(10, 20, 30)
    w = np.array([0.1, -0.2, 0.3])
    dt = 1e-6
    qdot = 0.5 * qt.qmul(q, np.append(w, 0.0))
    assert np.allclose((qt.integrate_body_rate(q, w, dt) - q) / dt, qdot, atol=1e-6)
