"""ATITUD, P3P and MPROVE: Jacobian, Newton convergence, solvePnP cross-check, degenerate inputs, near-critical
views (damped refinement, ambiguous pose)."""
from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from conftest import facing_scene, random_scene
from scipy.spatial.transform import Rotation

from avrd_common.quaternion import angle_between_deg, dcm, qmul
from avrd_vision.core.camera import lamps_in_camera, make_camera, project
from avrd_vision.core.interpretation import interpret
from avrd_vision.core.interpretation.atitud import atitud
from avrd_vision.core.interpretation.mprove import mprove
from avrd_vision.core.interpretation.p3p import p3p
from avrd_vision.core.interpretation.projection import jacobian, predict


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
        # the prior is the truth itself: no margin is needed to trust it (a 10 m scene has a rival 9° away)
        res = interpret(uv, q_c, geometry, cam.focal_m, cam.pixel_m, prior_attitude=q_t, ambiguity_margin_deg=0.0)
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


@pytest.mark.parametrize("range_m", [8.0, 10.0, 40.0, 286.0])
def test_p3p_finds_every_opencv_solution(geometry, config, range_m):
    for seed in range(8):
        (x, q_c, q_t), lens = _scene(range_m, geometry, 40 + seed)
        cam = make_camera(config, lens)
        uv = _uv(x, q_c, q_t, geometry, cam.focal_m)
        ours = p3p(uv, q_c, geometry, cam.focal_m)
        assert min(angle_between_deg(q, q_t) for _, q in ours) < 1e-3
        col, row = cam.uv_to_pixel(uv[:, 0], uv[:, 1])
        k = np.array([[cam.focal_m / cam.pitch_x_m, 0, cam.cx], [0, cam.focal_m / cam.pitch_y_m, cam.cy], [0, 0, 1]])
        pix = np.column_stack([col, row]).astype(np.float64)
        n, rvecs, _ = cv2.solveP3P(geometry.lamps.astype(np.float64), pix, k, None, flags=cv2.SOLVEPNP_P3P)
        cv_to_cam = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
        for rv in rvecs:
            a_t = (cv_to_cam @ cv2.Rodrigues(rv)[0]).T @ dcm(q_c)
            q_cv = Rotation.from_matrix(a_t.T).as_quat()
            assert min(angle_between_deg(q, q_cv) for _, q in ours) < 0.05  # OpenCV's is less accurate


# Table IV-1 trial (broadcast, seed 1, 10 m, trial 7): a near-critical view. Two P3P solutions near the truth
# have merged into a complex pair under the image noise; Newton from the ATITUD start crawls (0.26 px after
# its 6 passes: "not converging") and the only solution left was the mirror one, 28.6° off.
NEAR_CRITICAL = {
    "uv": [[-0.0005303287280532263, -0.0010999372404318238], [9.339298825257004e-05, -0.0003051349118942729],
           [0.001034719490949402, -0.0006998007472681378]],
    "q_c": [-0.5144810807304947, 0.5363602569708446, -0.10464657114685325, 0.6608146392595723],
    "x": [-0.9374836686010486, 9.277607156331001, 3.612081093206806],
    "q_t": [-0.7235136210040091, -0.5213207561173597, -0.2628218889100381, -0.3683440839387146],
    "prior": [-0.7739291500141227, -0.48746833263043265, -0.24738088923104, -0.31970453716546404],
    "focal_m": 0.0052,
}
# Table IV-1 trial (broadcast, seed 0, 100 m, trial 88): two exact solutions 16° apart, 9° and 13° from a prior
# that is itself 12.6° off; the nearest-to-prior rule took the wrong one (15.6° error).
AMBIGUOUS = {
    "uv": [[0.00021406979897741624, 0.0006987123942543141], [0.0007414070512820515, 0.0003113493589743592],
           [0.0004990511754087528, -0.00029597764993679454]],
    "q_c": [-0.282022920145288, 0.8619491375574398, 0.39553909445384927, 0.14510541525159978],
    "x": [81.73446523824268, 35.10790280143363, 45.68273583207986],
    "q_t": [-0.9622216685993823, -0.05266391332560089, 0.10420391284298924, -0.24596243058496742],
    "prior": [-0.9571934488722055, -0.12607702411571858, 0.023683226730269777, -0.25946943981498044],
    "focal_m": 0.05,
}
PIXEL_M = 1.375e-05


def _case(c):
    return (np.array(c["uv"]), np.array(c["q_c"]), np.array(c["x"]), np.array(c["q_t"]), np.array(c["prior"]),
            c["focal_m"])


def test_near_critical_view_converges_with_damping(geometry):
    uv, q_c, x, q_t, prior, f = _case(NEAR_CRITICAL)
    starts, _ = atitud(uv, q_c, geometry, f)
    near = min(starts, key=lambda s: angle_between_deg(s[1], q_t))
    # plain eq [34], six full Newton steps: still far from converged
    x_n, q_n = near[0].copy(), near[1].copy()
    meas = np.concatenate([uv[:, 0], uv[:, 1]])
    for _ in range(6):
        pred, r = predict(x_n, q_n, dcm(q_c), geometry, f)
        dx = np.linalg.solve(jacobian(r, q_n, dcm(q_c), geometry, f), meas - pred)
        x_n, q_n = x_n + dx[:3], qmul(q_n, np.concatenate([dx[3:], [np.sqrt(1 - dx[3:] @ dx[3:])]]))
    pred, _ = predict(x_n, q_n, dcm(q_c), geometry, f)
    assert np.sqrt(np.mean(((meas - pred) / PIXEL_M) ** 2)) > 0.1
    damped = mprove(uv, q_c, *near, geometry, f, PIXEL_M)
    assert damped.valid and damped.residual_px < 0.05
    assert angle_between_deg(damped.target_attitude, q_t) < 5.0  # the basin of the truth, not the mirror (28.6°)
    # the complete P3P set now holds the near-truth least-squares pose; another solution is 14° from this 9°-off
    # prior, so with the default 10° margin the choice is called ambiguous (it was a silent 28.6° error)
    res = interpret(uv, q_c, geometry, f, PIXEL_M, prior_attitude=prior)
    assert not res.valid and res.reason.startswith("ambiguous pose"), res.reason
    assert angle_between_deg(res.target_attitude, q_t) < 1.0  # the nearest candidate is the right one
    res = interpret(uv, q_c, geometry, f, PIXEL_M, prior_attitude=prior, ambiguity_margin_deg=5.0)
    assert res.valid, res.reason
    assert angle_between_deg(res.target_attitude, q_t) < 1.0
    assert np.linalg.norm(res.chase_position - x) < 0.1


def test_ambiguous_pose_is_invalid_not_a_guess(geometry):
    uv, q_c, x, q_t, prior, f = _case(AMBIGUOUS)
    res = interpret(uv, q_c, geometry, f, PIXEL_M, prior_attitude=prior)
    assert not res.valid and res.reason.startswith("ambiguous pose")
    assert res.candidates >= 2
    # with a prior good to a few degrees the same images are interpreted, and correctly
    good_prior = interpret(uv, q_c, geometry, f, PIXEL_M, prior_attitude=q_t, ambiguity_margin_deg=3.0)
    assert good_prior.valid and angle_between_deg(good_prior.target_attitude, q_t) < 1.0


def test_noiseless_rival_solution_is_ambiguous_for_a_poor_prior(geometry, config):
    (x, q_c, q_t), lens = _scene(10.0, geometry, 14)  # a rival exact solution 9° from the truth
    cam = make_camera(config, lens)
    uv = _uv(x, q_c, q_t, geometry, cam.focal_m)
    assert len(p3p(uv, q_c, geometry, cam.focal_m)) >= 3  # (a near-degenerate root adds its quadratic twin)
    res = interpret(uv, q_c, geometry, cam.focal_m, cam.pixel_m, prior_attitude=q_t)  # default margin 10°
    assert not res.valid and res.reason.startswith("ambiguous pose")


def test_the_old_systems_closed_form_interpretation_is_weak_perspective(geometry, config):
    """ATITUD alone (phase 2): right far away, biased close in where perspective matters, and MPROVE removes it."""
    from avrd_vision.core.interpretation import interpret, interpret_closed_form

    for range_m, tol_m in ((200.0, 0.05), (10.0, 0.5)):
        cycle = facing_scene(range_m, geometry, lens="long" if range_m > 15 else "short")
        cam = make_camera(config, cycle.lens)
        x, q_c, q_t = cycle.flashes[3].chase.position, cycle.flashes[3].chase.attitude, cycle.flashes[3].target.attitude
        u, v = project(lamps_in_camera(geometry.lamps, x, q_c, q_t, geometry.camera_offset), cam.focal_m)
        uv = np.column_stack([u, v])
        cf = interpret_closed_form(uv, q_c, geometry, cam.focal_m, cam.pixel_m, q_t)
        full = interpret(uv, q_c, geometry, cam.focal_m, cam.pixel_m, prior_attitude=q_t)
        assert cf.valid and full.valid and cf.passes == 0
        assert np.linalg.norm(cf.chase_position - x) < tol_m * range_m / 10.0
        assert np.linalg.norm(full.chase_position - x) < 1e-6 * range_m


def test_with_no_prior_the_frontal_rule_takes_a_pose_and_refusing_waits_for_one(geometry):
    """``vision.frontal_choice``: with no prior at all, ``take`` (the report's rule) returns the most frontal of the
    distinct solutions; ``refuse`` returns the measurement invalid instead; a position-only prior (what the RF aid
    holds) then chooses, and chooses the truth, since the rival puts the chase about a metre elsewhere."""
    from avrd_vision.core.interpretation.result import PosePrior

    uv, q_c, x, q_t, _prior, f = _case(AMBIGUOUS)
    taken = interpret(uv, q_c, geometry, f, PIXEL_M)
    assert taken.valid and taken.candidates >= 2
    refused = interpret(uv, q_c, geometry, f, PIXEL_M, refuse_frontal=True)
    assert not refused.valid and refused.reason == f"ambiguous pose: {refused.candidates} solutions and no prior to " \
                                                  "choose"
    held = interpret(uv, q_c, geometry, f, PIXEL_M, prior=PosePrior(position=x + 0.05, position_cov=0.01 * np.eye(3)),
                     refuse_frontal=True)
    assert held.valid and angle_between_deg(held.target_attitude, q_t) < 1.0
