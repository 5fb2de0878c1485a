"""The figure helpers: geometry against the project's conventions, run selection, bad trajectory files, the cap."""
from __future__ import annotations

import numpy as np
import pytest
from report_campaign import ROWS, synthetic_trajectory
from scipy.spatial.transform import Rotation

from avrd_bringup.report import PAPER_TABLE_IV2, clean_row, figures, summarise
from avrd_common import geometry
from avrd_common.constants import N_THRUSTERS
from avrd_common.quaternion import rotate_to_primary


def test_docking_tip_path_is_rotate_to_primary():
    q = Rotation.random(7, random_state=3).as_quat()
    q[2] = 0.0  # an unusable quaternion gives a NaN row, not a crash
    tip = figures.docking_tip_path(q)
    assert np.all(np.isnan(tip[2]))
    for i in (0, 1, 3, 4, 5, 6):
        np.testing.assert_allclose(tip[i], rotate_to_primary(q[i], geometry.TARGET_DOCKING_TIP), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(tip[[0, 1, 3]], axis=1), np.linalg.norm(geometry.TARGET_DOCKING_TIP))


def test_cube_cylinder_and_leg_mask():
    edges = figures.cube_edges(60.0)
    assert edges.shape == (12, 2, 3)
    np.testing.assert_allclose(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1), 60.0)
    assert np.abs(edges).max() == pytest.approx(30.0)
    q = Rotation.from_euler("z", 90, degrees=True).as_quat()  # target x axis turned onto primary y
    x, y, z = figures.cylinder_mesh(q)
    assert np.abs(y).max() == pytest.approx(geometry.TARGET_HALF_LENGTH)
    assert np.abs(x).max() == pytest.approx(geometry.TARGET_RADIUS, rel=1e-3)
    pos = np.array([[-100.0, 0, 0], [-59.9, 0, 0], [0, 60.0, 0], [np.nan, 0, 0], [70.0, 0, 0], [3.0, 4.0, 0.0]])
    assert figures.last_leg_mask(pos).tolist() == [False, True, True, False, False, True]


def test_pick_panels_spreads_axes_and_outcomes():
    rows = [{"axis": a, "index": i, "outcome": o} for a in ("pitch", "yaw")
            for i, o in enumerate(["docked", "docked", "docked", "crashed", "time_limit"])]
    chosen = figures.pick_panels(rows, limit=6)
    assert len(chosen) == 6
    assert [r["axis"] for r in chosen] == ["pitch", "yaw"] * 3
    assert {r["outcome"] for r in chosen if r["axis"] == "pitch"} == {"docked", "crashed", "time_limit"}
    assert len(figures.pick_panels(rows[:2], limit=6)) == 2


def test_load_trajectory_tolerates_bad_files(tmp_path):
    good = tmp_path / "good.npz"
    synthetic_trajectory(good, "docked", n=12)
    traj, why = figures.load_trajectory(good)
    assert why == "" and traj.t.shape == (12,) and traj.firing.shape == (12, N_THRUSTERS) and traj.outcome == "docked"
    bad_shape = tmp_path / "bad_shape.npz"
    np.savez(bad_shape, t=np.arange(5.0), chase_pos=np.zeros((4, 3)), firing=np.zeros((5, 3)))
    traj, why = figures.load_trajectory(bad_shape)
    assert traj is not None and traj.chase_pos is None and traj.firing is None
    no_t = tmp_path / "no_t.npz"
    np.savez(no_t, chase_pos=np.zeros((4, 3)))
    assert figures.load_trajectory(no_t)[0] is None
    assert "missing" in figures.load_trajectory(tmp_path / "none.npz")[1]
    (tmp_path / "junk.npz").write_bytes(b"junk")
    assert "unreadable" in figures.load_trajectory(tmp_path / "junk.npz")[1]


def test_build_figures_respects_the_cap(tmp_path):
    (tmp_path / "traj").mkdir()
    synthetic_trajectory(tmp_path / "traj" / "phase3-pitch-1000-000.npz", "docked", n=10)
    rows = [c for c in (clean_row(r)[0] for r in ROWS) if c is not None]
    made, notes = figures.build_figures(tmp_path, rows, summarise(rows), tmp_path / "figs", PAPER_TABLE_IV2,
                                        max_figures=2)
    assert len(made) == 2 and all(p.exists() for _, p in made)
    assert any("figure cap (2) reached" in n for n in notes)
    assert any("phase3-yaw-1000-002.npz: file missing" in n for n in notes)
