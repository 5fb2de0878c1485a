"""The per-cycle trajectory file: keys, shapes, meaning of each array, cycle selection from a bag."""
from __future__ import annotations

from types import SimpleNamespace as NS

import numpy as np
import pytest

from avrd_common import constants as c
from avrd_common import geometry as geo
from avrd_common import topics as tp
from avrd_common.quaternion import rotate_to_primary

META = {"outcome": "time_limit", "profile": "phase3", "axis": "pitch", "rate_deg_h": 1000.0, "seed": 42}


@pytest.fixture(scope="module")
def pure_run():
    from avrd_bringup import pipeline, scenario

    sc = scenario.load("nominal", ["run.time_limit_s=20"], seed=7)
    return pipeline.run_pure(sc, record=True)


def test_from_history_has_documented_keys_shapes_and_values(pure_run, tmp_path):
    from avrd_bringup import trajectory as tj

    hist = pure_run.history
    traj = tj.from_history(hist, dict(META, outcome=pure_run.outcome))
    assert tj.check(traj) == []
    n = len(hist)
    assert n > 5 and traj["firing"].shape == (n, c.N_THRUSTERS) and traj["est_pos_cov"].shape == (n, 3, 3)
    # one row per cycle at the measurement epoch: t0 + 3/30, cycles 37/30 s apart
    assert traj["t"][0] == pytest.approx(c.MEASUREMENT_OFFSET)
    np.testing.assert_allclose(np.diff(traj["t"]), c.CYCLE_DT, atol=1e-9)
    # rows are the history's objects, in order
    k = n // 2
    np.testing.assert_array_equal(traj["chase_pos"][k], hist[k].truth.chase.position)
    np.testing.assert_array_equal(traj["est_pos"][k], hist[k].position.state[:3])
    np.testing.assert_array_equal(traj["firing"][k], hist[k].command.durations)
    assert traj["meas_valid"].dtype == bool and traj["meas_valid"][k] == hist[k].measurement.valid
    # fuel: zero before the first command, never decreasing, below the run's final total
    assert traj["fuel_used"][0] == 0.0 and np.all(np.diff(traj["fuel_used"]) >= -1e-12)
    assert 0.0 < traj["fuel_used"][-1] <= pure_run.fuel_used_kg + 1e-12
    assert np.all((traj["firing"] >= 0.0) & (traj["firing"] <= c.CYCLE_DT))
    # tip range against the one-vector convention (A(q)ᵀ tip)
    for j in (0, k, n - 1):
        tip_c = traj["chase_pos"][j] + rotate_to_primary(traj["chase_q"][j], geo.CHASE_DOCKING_TIP)
        tip_t = rotate_to_primary(traj["target_q"][j], geo.TARGET_DOCKING_TIP)
        assert traj["tip_range"][j] == pytest.approx(np.linalg.norm(tip_c - tip_t), rel=1e-12)
    # saved and loaded without pickle, scalars back as Python values
    path = tj.save(tmp_path / "sub" / "run.npz", traj)
    back = tj.load(path)
    assert back["outcome"] == pure_run.outcome and back["seed"] == 42 and back["rate_deg_h"] == 1000.0
    for key in tj.ARRAY_KEYS:
        np.testing.assert_array_equal(back[key], traj[key])
    assert [p.name for p in path.parent.iterdir()] == ["run.npz"], "no temporary file left behind"


def test_check_reports_a_wrong_shape_and_missing_key(pure_run):
    from avrd_bringup import trajectory as tj

    traj = tj.from_history(pure_run.history[:4], META)
    traj["firing"] = traj["firing"][:, :13]
    del traj["axis"]
    problems = tj.check(traj)
    assert any(p.startswith("firing") for p in problems) and "missing axis" in problems


def test_empty_history_gives_empty_arrays():
    from avrd_bringup import trajectory as tj

    traj = tj.from_history([], META)
    assert tj.check(traj) == [] and traj["chase_q"].shape == (0, 4) and traj["tip_range"].shape == (0,)


def _stamp(t: float):
    sec = int(t)
    return NS(sec=sec, nanosec=int(round((t - sec) * 1e9)))


def _fake_bag(n_cycles: int, final_t: float, outcome: str, state: str = "finished") -> dict:
    """A decoded bag with only what from_bag reads: chase/target truth per cycle and the final status."""
    chase, target, status = [], [], []
    for k in range(n_cycles):
        te = k * c.CYCLE_DT + c.MEASUREMENT_OFFSET
        v3 = NS(x=float(k), y=0.0, z=0.0)
        q = NS(x=0.0, y=0.0, z=0.0, w=1.0)
        chase.append((0, NS(cycle=k, header=NS(stamp=_stamp(te)), position=v3, velocity=v3, attitude=q,
                            mass=100.0 - k)))
        target.append((0, NS(cycle=k, attitude=q, angular_momentum=NS(x=0.0, y=1.0, z=0.0))))
        status.append((0, NS(state="running", outcome="", sim_time=te + 19 / 30)))
    status.append((0, NS(state=state, outcome=outcome, sim_time=final_t)))
    return {tp.CHASE_TRUTH: chase, tp.TARGET_TRUTH: target, tp.RUN_STATUS: status}


@pytest.mark.parametrize("final_t, outcome, state, kept", [
    (4 * c.CYCLE_DT + 1.0, "docked", "finished", 5),  # ended after cycle 4's command: all 5 cycles are real
    (4 * c.CYCLE_DT + 0.05, "crashed", "finished", 4),  # ended during cycle 4's flashes: pure never records it
    (4 * c.CYCLE_DT + 22 / 30, "time_limit", "finished", 4),  # limit exactly at the command change: not recorded
    (4 * c.CYCLE_DT + 22 / 30, "aborted", "aborted", 5),  # a node stopped answering cycle 4: keep its truth
])
def test_from_bag_keeps_the_cycles_the_pure_pipeline_records(final_t, outcome, state, kept):
    from avrd_bringup import trajectory as tj

    traj = tj.from_bag("unused", META, bag=_fake_bag(5, final_t, outcome, state))
    assert tj.check(traj) == [] and len(traj["t"]) == kept
    np.testing.assert_array_equal(traj["chase_pos"][:, 0], np.arange(kept))
    np.testing.assert_allclose(traj["fuel_used"], np.arange(kept))  # mass 100 − k
    # no estimate, measurement or command in this bag: NaN estimates, invalid, no firing
    assert np.isnan(traj["est_pos"]).all() and not traj["meas_valid"].any() and not traj["firing"].any()
