"""PROPES's gravity gradient and piece transition on floats are the array expressions to the last bit, and the
attitude track's rotation is the old normalize(integrate_body_rate) → dcm path."""
import math

import numpy as np

from avrd_common import quaternion as qt
from avrd_estimation.core import propes

I3 = np.eye(3)


def _ref_gravity(t, n, epoch=0.0):
    ang = n * (t - epoch)
    r = np.array([math.sin(ang), 0.0, math.cos(ang)])
    return n**2 * (3.0 * np.outer(r, r) - I3)


def _ref_discretize(h, g):
    phi, gam = np.eye(6), np.zeros((6, 3))
    g2 = g @ g
    cm = I3 + g * (h**2 / 2) + g2 * (h**4 / 24)
    sm = h * I3 + g * (h**3 / 6) + g2 * (h**5 / 120)
    phi[:3, :3], phi[:3, 3:], phi[3:, :3], phi[3:, 3:] = cm, sm, g @ sm, cm
    gam[:3] = (h**2 / 2) * I3 + g * (h**4 / 24) + g2 * (h**6 / 720)
    gam[3:] = sm
    return phi, gam


def _same(a, b):
    return a.shape == b.shape and a.strides == b.strides and a.tobytes() == b.tobytes()


def test_gravity_and_discretize_are_the_array_expressions():
    rng = np.random.default_rng(5)
    for i in range(3000):
        t, n = float(rng.uniform(-100.0, 5000.0)), float(rng.uniform(5e-4, 2e-3))
        g = propes.gravity_gradient_matrix(t, n, 3.0)
        assert _same(g, _ref_gravity(t, n, 3.0))
        h = float(rng.choice([0.0, 1e-4, 0.01, 0.6333, 1.2333, rng.uniform(0.0, 2.0)]))
        gg = g if i % 4 else rng.standard_normal((3, 3)) * 1e-3
        for got, ref in zip(propes.discretize(h, gg), _ref_discretize(h, gg), strict=True):
            assert _same(got, ref)


def test_attitude_track_rotation_is_the_array_path():
    rng = np.random.default_rng(6)
    for _ in range(200):
        q0 = qt.normalize(rng.standard_normal(4))
        w0 = rng.standard_normal(3) * 0.02
        firings = [propes.Firing((1, j), float(rng.uniform(0.0, 0.6)), float(rng.uniform(0.6, 1.2)), np.zeros(3), 160.0,
                                 np.eye(3), True, rng.standard_normal(3) * 100.0) for j in range(3)]
        track = propes.AttitudeTrack(0.0, q0, w0, np.array([1200.0, 1500.0, 1400.0]), firings, 1.2333)
        for t in rng.uniform(-0.1, 1.3, 5):
            k = max(i for i, kn in enumerate(track._knots) if kn[0] <= t + 1e-12) if t >= track.t0 else 0
            ta, q, w, alpha = track._knots[k]
            h = max(t - ta, 0.0) if k < len(track._knots) - 1 else 0.0
            ref = qt.normalize(np.array(qt.integrate_body_rate(q, w + 0.5 * alpha * h, h)))
            assert track.attitude(float(t)).tobytes() == ref.tobytes()
            assert _same(track.rotation(float(t)), qt.dcm(ref).T)
