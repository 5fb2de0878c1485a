"""The renderer's visibility test (one lamp, plain-float occlusion test, lazy facing and occlusion tests) gives what
the array form gave, bit for bit: the same reasons, pixel positions and camera-axis vectors."""
import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm
from avrd_vision.config import VisionConfig
from avrd_vision.core.camera import Camera, lamps_in_camera, make_camera, project
from avrd_vision.core.visibility import MIN_DEPTH_M, _hits_cylinder_1, lamp_visibility, segment_hits_cylinder
from avrd_vision.scenes import pointing_attitude


def _reference(lamps, chase_position, chase_attitude, target_attitude, geometry: Geometry, camera: Camera,
               fov_margin_px):
    """lamp_visibility as it was: every test on every lamp, in arrays."""
    idx = np.asarray(lamps, dtype=int) - 1
    h_t = geometry.lamps[idx]
    r = lamps_in_camera(h_t, chase_position, chase_attitude, target_attitude, geometry.camera_offset)
    u, v = project(r, camera.focal_m)
    col, row = camera.uv_to_pixel(u, v)
    front = r[:, 0] > MIN_DEPTH_M
    in_fov = front & camera.in_frame(np.nan_to_num(col, nan=-1e9), np.nan_to_num(row, nan=-1e9), fov_margin_px)
    a_t = dcm(target_attitude)
    cam_p = np.asarray(chase_position, dtype=float) + dcm(chase_attitude).T @ geometry.camera_offset
    cam_t = a_t @ cam_p
    to_cam = cam_t - h_t
    n = geometry.aid_normal / np.linalg.norm(geometry.aid_normal)
    cos_view = (to_cam @ n) / np.maximum(np.linalg.norm(to_cam, axis=1), 1e-12)
    facing = cos_view >= np.cos(np.radians(geometry.aid_half_angle_deg))
    hidden = segment_hits_cylinder(
        np.repeat(cam_t[None, :], len(h_t), axis=0), h_t, geometry.target_half_length, geometry.target_radius
    )
    reasons = []
    for i in range(len(idx)):
        if not front[i]:
            reasons.append("lamp behind camera")
        elif not in_fov[i]:
            reasons.append("out of view")
        elif not facing[i]:
            reasons.append("facing away")
        elif hidden[i]:
            reasons.append("occluded by target")
        else:
            reasons.append("")
    visible = np.array([s == "" for s in reasons])
    return visible, col, row, reasons, r


def _random_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_scalar_occlusion_test_is_the_array_one():
    rng = np.random.default_rng(5)
    starts = np.concatenate([rng.normal(0.0, 6.0, (3000, 3)), rng.uniform(-5.0, 5.0, (1000, 3))])
    ends = np.concatenate([rng.normal(0.0, 6.0, (3000, 3)), rng.uniform(-5.0, 5.0, (1000, 3))])
    ends[::7, 0] = starts[::7, 0]  # parallel to the end faces
    ends[1::11, 1:] = starts[1::11, 1:]  # along the axis
    ends[2::13] = starts[2::13]  # zero length
    for hl, rad in ((4.55, 2.15), (1.0, 3.0)):
        ref = segment_hits_cylinder(starts, ends, hl, rad)
        got = [_hits_cylinder_1(*p.tolist(), *e.tolist(), hl, rad) for p, e in zip(starts, ends, strict=True)]
        assert got == ref.tolist()


def _same(a, b):
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
        else:
            assert x == y


def test_visibility_is_the_array_form_bit_for_bit():
    rng = np.random.default_rng(11)
    config = VisionConfig()
    geometries = (Geometry(), Geometry(aid_half_angle_deg=180.0, lamps=Geometry().lamps * np.array([-1.0, 1.0, 1.0])))
    reasons = set()
    for trial in range(1500):
        geometry = geometries[trial % 2]
        cam = make_camera(config, ("long", "short")[trial % 3 == 0])
        x = rng.normal(0.0, 1.0, 3) * rng.choice([3.0, 20.0, 200.0]) + np.array([rng.choice([-1, 1]) * 30.0, 0, 0])
        aim = rng.normal(0.0, rng.choice([0.5, 5.0]), 3)
        q_c = pointing_attitude(aim - x, float(rng.uniform(-180, 180))) if trial % 5 else _random_quat(rng)
        q_t = _random_quat(rng) if trial % 4 else np.array([0.0, 0.0, 0.0, 1.0])
        lamps = [[1], [2], [3], [1, 2, 3]][trial % 4]
        ref = _reference(lamps, x, q_c, q_t, geometry, cam, config.fov_margin_px)
        _same(lamp_visibility(lamps, x, q_c, q_t, geometry, cam, config.fov_margin_px), ref)
        _same(lamp_visibility(lamps, x, q_c, q_t, geometry, cam, config.fov_margin_px, dcm(q_c), dcm(q_t)), ref)
        reasons.update(ref[3])
    assert reasons == {"", "lamp behind camera", "out of view", "facing away", "occluded by target"}


def test_pixels_of_is_project_then_uv_to_pixel():
    from avrd_vision.core.camera import pixels_of

    rng = np.random.default_rng(4)
    for lens in ("long", "short"):
        cam = make_camera(VisionConfig(), lens)
        r = rng.normal(0.0, 5.0, (500, 3))
        r[::9, 0] = 0.0
        r[1::9, 0] = -np.abs(r[1::9, 0])
        u, v = project(r, cam.focal_m)
        col, row = cam.uv_to_pixel(u, v)
        got = np.array(pixels_of(r, cam))
        assert got[:, 0].tobytes() == col.tobytes() and got[:, 1].tobytes() == row.tobytes()
