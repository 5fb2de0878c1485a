"""The float fast paths of quaternion, rigid_body and geometry give the old array code's results to the last bit.

Each reference below is the array code as it stood before the fast paths (matrix products and norms numpy's, the
elementwise arithmetic on arrays), run on random inputs that include zero rates, tiny angles and non-unit
quaternions. Bits are compared (``tobytes``), so signed zeros count.
"""
import math

import numpy as np
import pytest

from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.geometry import thruster_layout


def _bits(a):
    return np.asarray(a, dtype=float).tobytes()


def _ref_normalize(q):
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def _ref_qmul(p, r):
    p1, p2, p3, p4 = (float(x) for x in np.asarray(p, dtype=float).reshape(4))
    r1, r2, r3, r4 = (float(x) for x in np.asarray(r, dtype=float).reshape(4))
    return np.array([p4 * r1 + r4 * p1 + p2 * r3 - p3 * r2, p4 * r2 + r4 * p2 + p3 * r1 - p1 * r3,
                     p4 * r3 + r4 * p3 + p1 * r2 - p2 * r1, p4 * r4 - p1 * r1 - p2 * r2 - p3 * r3])


def _ref_integrate(q, w, dt):
    w = np.asarray(w, dtype=float)
    angle = np.linalg.norm(w) * dt
    if abs(angle) < 1e-15:
        dq = np.array([0.0, 0.0, 0.0, 1.0])
    else:
        axis = w / np.linalg.norm(w)
        dq = np.concatenate([axis * np.sin(angle / 2.0), [np.cos(angle / 2.0)]])
    return _ref_qmul(q, dq)


def _ref_body_rate(q, L, inv):
    return np.asarray(inv, dtype=float) * (qt.dcm(q) @ np.asarray(L, dtype=float))


def _ref_rk2(q, L, inv, dt, form="heun"):
    q = np.asarray(q, dtype=float)
    k1 = _ref_qmul(q, np.append(0.5 * _ref_body_rate(q, L, inv), 0.0)) * dt
    q_t = _ref_normalize(q + k1)
    front = q_t if form == "heun" else q
    k2 = _ref_qmul(front, np.append(0.5 * _ref_body_rate(q_t, L, inv) * dt, 0.0))
    return _ref_normalize(q + 0.5 * (k1 + k2))


def _ref_predict(q, L, inv, horizon, max_step=2.0):
    q = _ref_normalize(q)
    if horizon <= 0.0:
        return q
    n = max(1, math.ceil(horizon / max_step))
    for _ in range(n):
        q = _ref_rk2(q, L, inv, horizon / n)
    return q


def _cases(seed, n):
    rng = np.random.default_rng(seed)
    for i in range(n):
        q = rng.standard_normal(4) * rng.choice([1e-3, 1.0, 3.0])
        w = rng.standard_normal(3) * rng.choice([0.0, 1e-18, 1e-3, 0.05, 2.0])
        if i % 9 == 0:
            w[rng.integers(3)] = rng.choice([0.0, -0.0])
        dt = float(rng.choice([0.0, 0.01, 0.5, 1.2333, rng.uniform(0.0, 3.0)]))
        L = rng.standard_normal(3) * 3000.0
        inv = 1.0 / rng.uniform(1e4, 9e4, 3)
        yield rng, q, w, dt, L, inv


def test_norm_normalize_qmul_dcm_cross_are_numpys():
    for rng, q, w, _dt, _L, _inv in _cases(1, 3000):
        assert qt.norm(w) == np.linalg.norm(w)
        assert qt.norm(q) == np.linalg.norm(q)
        m = rng.standard_normal((3, 3))
        assert qt.norm(m) == np.linalg.norm(m)
        assert _bits(qt.normalize(q)) == _bits(_ref_normalize(q))
        assert _bits(qt.normalize_floats(q.tolist())) == _bits(_ref_normalize(q))
        assert _bits(qt.qmul(q, [*w, 0.3])) == _bits(_ref_qmul(q, [*w, 0.3]))
        assert _bits(qt.dcm_of(*q.tolist())) == _bits(qt.dcm(q))
        a, b = rng.standard_normal(3) * 100.0, rng.standard_normal(3)
        assert _bits(qt.cross(a, b)) == _bits(np.cross(a, b))
    with pytest.raises(ValueError):
        qt.normalize_floats([0.0, 0.0, 0.0, 0.0])


def test_integrate_body_rate_is_the_array_form():
    for _rng, q, w, dt, _L, _inv in _cases(2, 5000):
        assert _bits(qt.integrate_body_rate(q, w, dt)) == _bits(_ref_integrate(q, w, dt))
        assert _bits(qt.integrate_body_rate_floats(q, w, dt)) == _bits(_ref_integrate(q, w, dt))
    with np.errstate(invalid="ignore"):
        for w in ([np.inf, 0.0, 0.0], [np.nan, 0.0, 0.0]):
            assert _bits(qt.integrate_body_rate([0.0, 0.0, 0.0, 1.0], w, 1.0)) == _bits(
                _ref_integrate([0.0, 0.0, 0.0, 1.0], w, 1.0))


def test_rk2_step_and_prediction_are_the_array_form():
    for rng, q, _w, dt, L, inv in _cases(3, 3000):
        for form in ("heun", "as_printed"):
            assert _bits(rb.rk2_attitude_step(q, L, inv, dt, form)) == _bits(_ref_rk2(q, L, inv, dt, form))
        diag_view = np.diag(np.diag(inv))  # the attitude filter passes I⁻¹ as the diagonal of a matrix
        assert _bits(rb.rk2_attitude_step(q, L, diag_view, dt)) == _bits(_ref_rk2(q, L, diag_view, dt))
        horizon = float(rng.choice([0.0, 1.2333, rng.uniform(0.0, 20.0), 20.0]))
        assert _bits(rb.predict_attitude(q, L, inv, horizon)) == _bits(_ref_predict(q, L, inv, horizon))
        assert _bits(rb.predict_attitude(q, L, inv, horizon, 1.25)) == _bits(_ref_predict(q, L, inv, horizon, 1.25))


def test_layout_matrices_cached_same_values_and_layout_fresh_copies():
    layout = thruster_layout()
    ref_f = (layout.directions * layout.forces[:, None]).T
    ref_t = np.cross(layout.positions, layout.directions * layout.forces[:, None]).T
    for got, ref in ((layout.force_matrix, ref_f), (layout.torque_matrix, ref_t), (layout.matrices[0], ref_f),
                     (layout.matrices[1], ref_t)):
        assert got.shape == ref.shape and got.strides == ref.strides and _bits(got) == _bits(ref)
    assert not layout.matrices[0].flags.writeable and not layout.matrices[1].flags.writeable
    fm = layout.force_matrix
    fm[0, 0] = 123.0  # a caller may write the property's array: it is its own
    assert layout.force_matrix[0, 0] == ref_f[0, 0] and layout.matrices[0][0, 0] == ref_f[0, 0]
    on = np.random.default_rng(4).uniform(0.0, 1.2, 14)
    assert _bits(layout.matrices[1] @ on) == _bits(ref_t @ on)
