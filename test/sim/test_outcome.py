"""DOKCHK and the crash test on hand-placed geometries; the docking metrics."""
import numpy as np
import pytest

from avrd_common import quaternion as qt
from avrd_common.geometry import Geometry
from avrd_common.outcomes import Outcome
from avrd_sim.core.outcome import _project_cylinder, body_distance, detect, docking_metrics

G = Geometry()
Q0 = qt.IDENTITY
FACING = qt.from_ypr_deg(180.0, 0.0, 0.0)  # chase +x along target −x: aligned for docking
DOCKED_CENTRE = G.target_docking_tip + np.array([G.chase_docking_tip[0], 0.0, 0.0])  # chase tip on target tip


def test_aligned_tips_dock():
    assert detect(DOCKED_CENTRE, FACING, Q0, G, 0.4) is Outcome.DOCKED
    assert detect(DOCKED_CENTRE + [0.0, 0.3, 0.2], FACING, Q0, G, 0.4) is Outcome.DOCKED  # 0.36 m off
    assert detect(DOCKED_CENTRE + [0.0, 0.3, 0.3], FACING, Q0, G, 0.4) is None  # 0.42 m off, bodies clear


def test_docking_follows_a_rotated_target():
    qt_ = qt.from_ypr_deg(0.0, 90.0, 0.0)  # target x now points to primary −z
    tip = qt.rotate_to_primary(qt_, G.target_docking_tip)
    chase_att = qt.from_dcm(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float))  # chase x = primary +z
    assert np.allclose(qt.rotate_to_primary(chase_att, [1, 0, 0]), [0, 0, 1])
    centre = tip - qt.rotate_to_primary(chase_att, G.chase_docking_tip)
    assert detect(centre, chase_att, qt_, G, 0.4) is Outcome.DOCKED
    assert detect(centre, chase_att, Q0, G, 0.4) is not Outcome.DOCKED


@pytest.mark.parametrize(
    "centre, att",
    [
        ([5.0, 0.0, 0.0], qt.from_ypr_deg(90.0, 0.0, 0.0)),  # box overlaps the +x end face, tip sideways
        ([0.0, 0.0, 3.0], Q0),  # box bottom at 2.0 m, cylinder radius 2.15
        ([-4.0, 2.5, 0.0], qt.from_ypr_deg(45.0, 0.0, 0.0)),  # a box edge into the side near the −x rim
        ([1.0, 0.5, -0.3], Q0),  # centre inside the target
    ],
)
def test_crashes(centre, att):
    assert detect(np.array(centre), att, Q0, G, 0.4) is Outcome.CRASHED


def test_clear_and_exact_distances():
    assert detect(np.array([0.0, 0.0, 3.2]), Q0, Q0, G, 0.4) is None
    assert body_distance(np.array([0.0, 0.0, 3.2]), Q0, Q0, G) == pytest.approx(0.05, abs=1e-4)
    assert body_distance(np.array([6.0, 0.0, 0.0]), Q0, Q0, G) == pytest.approx(0.45, abs=1e-4)
    far = body_distance(np.array([-300.0, 0.0, 0.0]), Q0, Q0, G)
    assert 0.0 < far <= 300.0 - 4.55 - 1.0  # a lower bound far away


def test_distance_matches_brute_force_sampling():
    rng = np.random.default_rng(11)
    g = np.linspace(-1.0, 1.0, 21)
    cube = np.array(np.meshgrid(g, g, g)).reshape(3, -1).T
    surface = cube[np.abs(cube).max(axis=1) == 1.0] * G.chase_half_size
    for _ in range(12):
        qc, qtg = qt.normalize(rng.normal(size=4)), qt.normalize(rng.normal(size=4))
        centre = rng.normal(size=3)
        centre *= rng.uniform(3.0, 6.0) / np.linalg.norm(centre)
        pts = centre + surface @ qt.dcm(qc)  # box surface points in primary
        axes_t = qt.dcm(qtg)
        brute = min(np.linalg.norm(p - _project_cylinder(p, axes_t, G.target_half_length, G.target_radius))
                    for p in pts)
        inside = any(np.linalg.norm(p - _project_cylinder(p, axes_t, G.target_half_length, G.target_radius)) == 0
                     for p in pts)
        d = body_distance(centre, qc, qtg, G)
        if inside:
            assert d < 1e-3
        else:
            assert d <= brute + 1e-9 and d > brute - 0.02  # the 0.1 m grid over-estimates the true distance


def test_docked_takes_precedence_over_touching_bodies():
    flush = Geometry(chase_docking_tip=np.array([1.0, 0.0, 0.0]), target_docking_tip=np.array([4.55, 0.0, 0.0]))
    centre = np.array([5.55, 0.0, 0.0])  # chase front face on the target end face
    assert body_distance(centre, FACING, Q0, flush) < 1e-3
    assert detect(centre, FACING, Q0, flush, 0.4) is Outcome.DOCKED
    assert detect(centre, FACING, Q0, flush, 0.0) in (Outcome.DOCKED, Outcome.CRASHED)


def test_metrics_closing_speed_lateral_miss_and_misalignment():
    centre = DOCKED_CENTRE + [1.0, 0.2, 0.0]  # 1 m short of the tip along the axis, 0.2 m to the side
    att = qt.from_ypr_deg(190.0, 0.0, 0.0)  # 10° yaw misalignment
    m = docking_metrics(centre, [-0.1, 0.0, 0.0], att, np.zeros(3), Q0, np.zeros(3), G)
    tip_c = centre + qt.rotate_to_primary(att, G.chase_docking_tip)
    assert m.lateral_miss_m == pytest.approx(abs(tip_c[1]), abs=1e-12)
    assert m.misalignment_deg == pytest.approx(10.0, abs=1e-9)
    sep = G.target_docking_tip - tip_c
    assert m.tip_distance_m == pytest.approx(np.linalg.norm(sep))
    assert m.closing_speed_mps == pytest.approx(-0.1 * sep[0] / np.linalg.norm(sep), rel=1e-12)
    assert m.closing_speed_mps > 0
    # a target spinning about its z carries its tip sideways: it adds to the relative velocity
    spin = docking_metrics(centre, [-0.1, 0.0, 0.0], att, np.zeros(3), Q0, [0.0, 0.0, 0.01], G)
    assert spin.closing_speed_mps != pytest.approx(m.closing_speed_mps)
