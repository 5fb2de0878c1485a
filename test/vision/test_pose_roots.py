"""The pose solver's candidate set is complete in every geometry, and the chosen pose is the true one.

Noiseless images of random target attitudes, the camera on the aid's normal swept 0–60° in and out of the
aid's mirror plane (the plane through lamp 2 and the target x axis, about which lamps 1 and 3 are mirror
images), at 10, 25 and 100 m. On the docking axis the camera lies in that plane and Grunert's linear step is
0/0 for the true root (the old solver dropped it and returned a pose 68–79° wrong as valid).
"""
from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from avrd_common.geometry import Geometry
from avrd_common.quaternion import angle_between_deg, dcm
from avrd_vision.core.interpretation import (
    AMBIGUITY_SEPARATION_DEG,
    PosePrior,
    interpret,
    mprove,
    opencv_p3p,
    p3p,
    predict,
)
from avrd_vision.scenes import pointing_attitude

GEOM = Geometry()
FOCAL = {10.0: 0.0052, 25.0: 0.050, 100.0: 0.050}
PIXEL_M = 13.75e-6


def _view(range_m: float, angle_deg: float, in_plane: bool, rng: np.random.Generator):
    """(uv, chase position, chase attitude, target attitude): the camera on the aid normal turned by ``angle_deg``
    about target y (in the mirror plane) or target z (out of it), chase boresight on the aid centre."""
    q_t = Rotation.random(random_state=rng).as_quat()
    a_t = dcm(q_t)
    axis = np.array([0.0, 1.0, 0.0]) if in_plane else np.array([0.0, 0.0, 1.0])
    view_t = Rotation.from_rotvec(np.radians(angle_deg) * axis).apply(GEOM.aid_normal)
    aid_t = GEOM.lamps.mean(axis=0)
    if in_plane:  # keep the camera exactly in the mirror plane y = 0 of the target
        aid_t = np.array([aid_t[0], 0.0, aid_t[2]])
    cam_p = a_t.T @ (aid_t + range_m * view_t)
    q_c = pointing_attitude(a_t.T @ aid_t - cam_p, rng.uniform(-np.pi, np.pi))
    x = cam_p - dcm(q_c).T @ GEOM.camera_offset
    meas, _ = predict(x, q_t, dcm(q_c), GEOM, FOCAL[range_m])
    return np.column_stack([meas[:3], meas[3:]]), x, q_c, q_t


CASES = [(r, a, plane) for r in FOCAL for a in (0.0, 5.0, 20.0, 40.0, 60.0) for plane in (True, False)]


@pytest.mark.parametrize("range_m, angle_deg, in_plane", CASES)
def test_the_true_pose_is_always_a_candidate_and_the_one_chosen(range_m, angle_deg, in_plane):
    rng = np.random.default_rng([int(range_m), int(angle_deg), int(in_plane)])
    for _ in range(6):
        uv, x, q_c, q_t = _view(range_m, angle_deg, in_plane, rng)
        f = FOCAL[range_m]
        starts = p3p(uv, q_c, GEOM, f) + opencv_p3p(uv, q_c, GEOM, f)
        polished = [mprove(uv, q_c, p, q, GEOM, f, PIXEL_M, 1, 6, 1e-6) for p, q in starts]
        assert any(r.valid and angle_between_deg(r.target_attitude, q_t) < 1e-4
                   and np.linalg.norm(r.chase_position - x) < 1e-5 for r in polished), "true pose not a candidate"
        # the filters' prediction, about as good as in closed loop: 2° per axis in attitude, 0.05 m + 0.2 % of
        # range per axis in position; its error drawn from its own covariance
        s_att, s_pos = np.radians(2.0), 0.05 + 2e-3 * range_m
        q_pred = (Rotation.from_quat(q_t) * Rotation.from_rotvec(s_att * rng.standard_normal(3))).as_quat()
        prior = PosePrior(q_pred, (s_att**2) * np.eye(3), x + s_pos * rng.standard_normal(3), (s_pos**2) * np.eye(3))
        res = interpret(uv, q_c, GEOM, f, PIXEL_M, prior=prior)
        if range_m <= 10.0:  # noiseless at 10 m: exact
            assert res.valid, res.reason
            assert np.linalg.norm(res.chase_position - x) < 1e-3
            assert angle_between_deg(res.target_attitude, q_t) < 0.01
        elif res.valid:  # farther out, near a critical view, exact twins within a few degrees exist: either will do
            assert angle_between_deg(res.target_attitude, q_t) < AMBIGUITY_SEPARATION_DEG
        else:  # ... or the prediction cannot tell them apart: invalid, never a wrong pose
            assert res.reason.startswith("ambiguous pose"), res.reason


def test_the_quartic_alone_finds_every_solution_opencv_finds_away_from_critical_views():
    """Grunert's quartic with the degenerate-root fix, on its own, against cv2.solveP3P (SOLVEPNP_P3P and AP3P)
    + cv2.solvePnPRefineLM on the same views (near a critical view the quartic's roots lose accuracy and
    OpenCV's are added as starts: the test above)."""
    rng = np.random.default_rng(7)
    found = 0
    for range_m, angle, plane in [(c[0], c[1], c[2]) for c in CASES]:
        uv, x, q_c, q_t = _view(range_m, angle, plane, rng)
        f = FOCAL[range_m]
        a_c = dcm(q_c)
        # OpenCV's camera: x right, y down, z forward; ours: x forward, u = −f r₂/r₁, v = f r₃/r₁
        cv_from_cam = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
        img = np.column_stack([uv[:, 0], -uv[:, 1]]) / f  # normalised image coordinates
        k = np.eye(3)
        ours = [mprove(uv, q_c, p, q, GEOM, f, PIXEL_M, 2, 6, 1e-6) for p, q in p3p(uv, q_c, GEOM, f)]
        cv_solutions = []
        for flag in (cv2.SOLVEPNP_P3P, cv2.SOLVEPNP_AP3P):
            n, rvecs, tvecs = cv2.solveP3P(GEOM.lamps.astype(np.float64), img.astype(np.float64), k, None, flags=flag)
            cv_solutions += list(zip(rvecs, tvecs, strict=False))
        quats = [Rotation.from_matrix((cv_from_cam.T @ cv2.Rodrigues(rv)[0]).T @ a_c).as_quat()
                 for rv, _ in cv_solutions]
        if any(1e-3 < angle_between_deg(p, q) < AMBIGUITY_SEPARATION_DEG for p in quats for q in quats):
            continue  # a critical view: distinct solutions within a few degrees (the other test covers it)
        for rv, tv in cv_solutions:
            rv, tv = cv2.solvePnPRefineLM(GEOM.lamps.astype(np.float64), img.astype(np.float64), k, None, rv, tv)
            r_cv = cv2.Rodrigues(rv)[0]  # target → OpenCV camera
            r_cam = cv_from_cam.T @ r_cv  # target → our camera axes
            t_cam = cv_from_cam.T @ tv.ravel()
            pos = -a_c.T @ (t_cam + GEOM.camera_offset)
            q = Rotation.from_matrix((r_cam.T @ a_c).T).as_quat()
            if np.linalg.norm(pos) < 1.0:  # a degenerate OpenCV solution (behind the camera etc.)
                continue
            match = [r for r in ours if r.valid and angle_between_deg(r.target_attitude, q) < 1e-3
                     and np.linalg.norm(r.chase_position - pos) < 1e-3 * max(1.0, range_m / 10)]
            facing = np.all((GEOM.lamps - (r_cam.T @ (-t_cam)))[:, 0] < 0)  # lamps face a camera beyond +x
            assert match or not facing, f"OpenCV found a facing solution we lack ({range_m} m, {angle}°)"
            found += bool(match)
    assert found >= len(CASES) // 2, found
