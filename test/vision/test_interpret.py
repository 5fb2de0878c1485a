"""ATITUD and MPROVE: Jacobian, Newton convergence, solvePnP cross-check, degenerate inputs."""
from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from conftest import random_scene
from scipy.spatial.transform import Rotation

from avrd_common.quaternion import angle_between_deg, dcm, qmul
from avrd_vision.core.camera import make_camera
from avrd_vision.core.interpret import atitud, interpret, jacobian, mprove, predict


def _uv(x, q_c, q_t, geometry, f):
    meas, _ = predict(x, q_t, dcm(q_c), geometry, f)
    return np.column_stack([meas[:3], meas[3:]])


def _scene(range_m, geometry, seed):
    rng = np.random.default_rng(seed)
    lens = "long" if range_m > 15 else "short"
    return random_scene(range_m, geometry, rng), lens


def test_jacobian_matches_finite_differences(geometry, config):
    (x, q_c, q_t), lens = _scene(30.0, geometry, 1)
    f = make_camera(config, lens).focal_m
    a_c = dcm(q_c)
    _, r = predict(x, q_t, a_c, geometry, f)
    h = jacobian(r, q_t, a_c, geometry, f)
    num = np.zeros((6, 6))
    eps = 1e-5

    def at(d):
        q = qmul(q_t, np.concatenate([d[3:], [np.sqrt(1 - d[3:] @ d[3:])]]))
        return predict(x + d[:3], q, a_c, geometry, f)[0]

    for j in range(6):
        d = np.zeros(6)
        d[j] = eps
        num[:, j] = (at(d) - at(-d)) / (2 * eps)  # central differences
    np.testing.assert_allclose(h, num, rtol=1e-6, atol=1e-9 * np.abs(h).max())


@pytest.mark.parametrize("range_m", [8.0, 40.0, 250.0])
def test_newton_converges_from_perturbed_start(geometry, config, range_m):
    (x, q_c, q_t), lens = _scene(range_m, geometry, 2)
    cam = make_camera(config, lens)
    uv = _uv(x, q_c, q_t, geometry, cam.focal_m)
    rng = np.random.default_rng(3)
    x0 = x + rng.normal(0, 0.02 * range_m, 3)
    q0 = (Rotation.from_quat(q_t) * Rotation.from_rotvec(np.radians(3.0) * rng.normal(size=3))).as_quat()
    errors = []
    for passes in range(4):
        res = mprove(uv, q_c, x0, q0, geometry, cam.focal_m, cam.pixel_m, passes, passes, tol_px=1e9)
        errors.append(np.linalg.norm(res.chase_position - x) + range_m * np.radians(
            angle_between_deg(res.target_attitude, q_t)))
    assert errors[1] < errors[0] / 5 and errors[2] < errors[1] / 10  # the report: ~10× per pass
    assert errors[3] < 1e-6 * range_m


@pytest.mark.parametrize("range_m", [10.0, 50.0, 286.0])
def test_interpretation_noiseless_is_exact(geometry, config, range_m):
    for seed in range(6):
        (x, q_c, q_t), lens = _scene(range_m, geometry, 10 + seed)
        cam = make_camera(config, lens)
        uv = _uv(x, q_c, q_t, geometry, cam.focal_m)
        res = interpret(uv, q_c, geometry, cam.focal_m, cam.pixel_m, prior_attitude=q_t)
        assert res.valid, res.reason
        assert np.linalg.norm(res.chase_position - x) < 1e-5 * range_m
        assert angle_between_deg(res.target_attitude, q_t) < 1e-4


def test_atitud_is_close_at_long_range(geometry, config):
    (x, q_c, q_t), lens = _scene(250.0, geometry, 4)
    f = make_camera(config, lens).focal_m
    starts, why = atitud(_uv(x, q_c, q_t, geometry, f), q_c, geometry, f)
    assert why == "" and len(starts) == 2
    best = min(starts, key=lambda s: angle_between_deg(s[1], q_t))
    assert np.linalg.norm(best[0] - x) < 0.01 * 250.0  # weak perspective is good far away
    assert angle_between_deg(best[1], q_t) < 2.0


def test_cross_check_with_opencv_p3p(geometry, config):
    for seed in range(5):
        (x, q_c, q_t), lens = _scene(40.0, geometry, 20 + seed)
        cam = make_camera(config, lens)
        uv = _uv(x, q_c, q_t, geometry, cam.focal_m)
        ours = interpret(uv, q_c, geometry, cam.focal_m, cam.pixel_m, prior_attitude=None)
        assert ours.valid, ours.reason
        # OpenCV camera: x right (= u), y down (= -v), z forward (= camera x)
        col, row = cam.uv_to_pixel(uv[:, 0], uv[:, 1])
        k = np.array([[cam.focal_m / cam.pitch_x_m, 0, cam.cx], [0, cam.focal_m / cam.pitch_y_m, cam.cy], [0, 0, 1]])
        pix = np.column_stack([col, row]).astype(np.float64)
        n, rvecs, tvecs = cv2.solveP3P(geometry.lamps.astype(np.float64), pix, k, None, flags=cv2.SOLVEPNP_P3P)
        assert n >= 1
        cv_to_cam = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
        a_c = dcm(q_c)
        poses = []
        for rv, tv in zip(rvecs, tvecs, strict=True):
            r_cam = cv_to_cam @ cv2.Rodrigues(rv)[0]  # target → camera axes
            t_cam = cv_to_cam @ tv.ravel()
            a_t = r_cam.T @ a_c
            poses.append((-a_c.T @ (t_cam + geometry.camera_offset), Rotation.from_matrix(a_t.T).as_quat()))
        pos, q = min(poses, key=lambda p: angle_between_deg(p[1], ours.target_attitude))
        assert np.linalg.norm(pos - ours.chase_position) < 1e-3  # noise at 40 m is ~1 cm
        assert angle_between_deg(q, ours.target_attitude) < 0.01


def test_degenerate_inputs(geometry, config):
    (x, q_c, q_t), lens = _scene(50.0, geometry, 5)
    cam = make_camera(config, lens)
    f, px = cam.focal_m, cam.pixel_m
    uv = _uv(x, q_c, q_t, geometry, f)
    bad = uv.copy()
    bad[1] = np.nan
    assert interpret(bad, q_c, geometry, f, px).reason == "non-finite lamp image"
    line = np.column_stack([np.array([-1e-3, 0.0, 1e-3]), np.array([2e-4, 2e-4, 2e-4])])
    assert interpret(line, q_c, geometry, f, px).reason == "collinear lamp images"
    flat = replace(geometry, lamps=np.array([[5.0, -1, 1], [5.0, 0, 1], [5.0, 1, 1]]))
    assert interpret(uv, q_c, flat, f, px).reason == "collinear lamps (aid model)"
    assert interpret(uv, np.array([0.0, 0, 0, 0]), geometry, f, px).reason == "invalid chase attitude"
    assert interpret(uv, np.array([np.nan, 0, 0, 1]), geometry, f, px).reason == "invalid chase attitude"
    behind = mprove(uv, q_c, -x, q_t, geometry, f, px)  # start on the wrong side of the target
    assert not behind.valid and behind.reason == "lamp behind camera"
    stuck = mprove(uv, q_c, x * 1.3, q_t, geometry, f, px, passes=0, max_passes=1, tol_px=1e-6, damped_passes=0)
    assert not stuck.valid and stuck.reason == "Newton not converging"
    noisy = uv + np.random.default_rng(0).normal(0, 50 * px, uv.shape)  # 50-pixel errors: no consistent pose
    res = interpret(noisy, q_c, geometry, f, px)
    assert res.valid is False or np.isfinite(res.residual_px)  # never raises
