"""The split of core/interpret.py into core/interpretation/ (ATITUD, P3P, MPROVE, choice) is bit-identical.

``data/interpretation_split.npz`` holds 56 scenes (inputs: lamp images, chase attitude, prior, ambiguity margin,
focal length, pixel pitch; see ``make_scenes``) and, per scene, every output field of ``interpret()`` together
with the P3P and ATITUD starts, recorded from the unsplit module (git blob 375df94 of
src/avrd_vision/avrd_vision/core/interpret.py, 471 lines) before any code was moved, with ``record_fixture``
below (not called by the tests):

    cd /work/main && PYTHONPATH=src/avrd_common:src/avrd_vision:test/vision \\
        .venv/bin/python -c "import test_interpretation_split as t; t.record_fixture()"

(``avrd_vision.core.interpret`` is now the compatibility module, so re-running this records the split code: do
it only for a deliberate numerical change.) The tests run the split package on the recorded inputs and compare
every field bit for bit (``==`` on the float64 bit patterns, so NaN and −0.0 count too), not approximately. The
inputs are stored rather than regenerated so that changes to the scene generators (conftest, table_iv1) cannot
break the comparison.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm
from avrd_vision.config import VisionConfig
from avrd_vision.core import interpretation
from avrd_vision.core.camera import make_camera
from avrd_vision.core.interpretation import Interpretation, atitud, interpret, p3p

FIXTURE = Path(__file__).parent / "data" / "interpretation_split.npz"
OLD_PUBLIC_NAMES = (
    "AMBIGUITY_MARGIN_DEG", "AMBIGUITY_SEPARATION_DEG", "ATITUD_FACING_SLACK", "COLLINEAR_SIN", "FACING_SLACK",
    "LAMBDA_MIN", "MAX_COND", "MAX_DAMPING_TRIES", "NEAR_REAL", "SAME_SOLUTION_DEG", "STALL_RATIO", "Interpretation",
    "atitud", "facing_cosines", "image_check", "interpret", "jacobian", "mprove", "p3p", "position_for_attitude",
    "predict", "quat_from_dcm",
)
"""Every public name of the unsplit module (its imports Geometry, dataclass, np and the quaternion helpers aside)."""


def _bits(a: np.ndarray) -> np.ndarray:
    """The array as compared bit for bit: float64 as its uint64 bit patterns, anything else as it is."""
    return a.view(np.uint64) if a.dtype == np.float64 else a


@pytest.fixture(scope="module")
def recorded() -> dict[str, np.ndarray]:
    with np.load(FIXTURE, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def rerun(recorded: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    scenes = {k: recorded[k] for k in ("uv", "q_c", "prior", "margin_deg", "focal_m", "pixel_m")}
    return run_scenes(scenes, interpret, p3p, atitud)


def test_fixture_covers_the_branches(recorded: dict[str, np.ndarray]) -> None:
    reasons = {str(r).split(":")[0] for r in recorded["reason"]}
    assert {"", "ambiguous pose", "solution has the aid facing away", "Newton not converging", "lamp behind camera",
            "collinear lamp images", "non-finite lamp image", "invalid chase attitude"} <= reasons
    assert set(recorded["candidates"][recorded["valid"]]) == {1, 2, 3, 4}
    assert np.any(recorded["passes"] > 1)  # the damped refinement
    assert np.any((recorded["p3p_count"] == 0) & (recorded["atitud_reason"] == ""))  # the ATITUD + prior starts
    assert np.any(np.isnan(recorded["prior"][:, 0]) & recorded["valid"])  # the frontal choice


@pytest.mark.parametrize("field", ["valid", "reason", "has_position", "chase_position", "has_attitude",
                                   "target_attitude", "residual_px", "passes", "candidates", "p3p_count", "p3p",
                                   "atitud_reason", "atitud"])
def test_split_is_bit_identical(recorded: dict[str, np.ndarray], rerun: dict[str, np.ndarray], field: str) -> None:
    old, new = recorded[field], rerun[field]
    assert new.dtype == old.dtype and new.shape == old.shape
    same = _bits(new) == _bits(old)
    assert np.all(same), f"{field} differs in scenes {sorted(set(np.nonzero(~same)[0].tolist()))}"


def test_the_package_exports_every_public_name_of_the_old_module() -> None:
    for name in OLD_PUBLIC_NAMES:
        assert hasattr(interpretation, name), name


# --- the recording (run once, before the split; kept for the record, not called by the tests) -------------------

POOL_RANGES_M = (8.0, 10.0, 12.0, 15.0, 25.0, 40.0, 100.0, 286.0)
NOISE_PX = (0.3, 1.0, 3.0)
N_REAL, N_UNPHYSICAL = 44, 6


def _category(res: Interpretation, n_prior: int) -> tuple[object, ...]:
    return (n_prior, res.reason[:14], res.passes > 1, res.candidates)


def _stratified(pool: list[tuple[tuple[object, ...], dict[str, np.ndarray]]], n: int) -> list[dict[str, np.ndarray]]:
    """n scenes of the pool, round-robin over the outcome categories (so rare branches are kept)."""
    by_cat: dict[tuple[object, ...], list[dict[str, np.ndarray]]] = {}
    for cat, scene in pool:
        by_cat.setdefault(cat, []).append(scene)
    cats = sorted(by_cat, key=repr)
    chosen: list[dict[str, np.ndarray]] = []
    while len(chosen) < n:
        for cat in cats:
            if by_cat[cat] and len(chosen) < n:
                chosen.append(by_cat[cat].pop(0))
    return chosen


def make_scenes(seed: int = 502) -> dict[str, np.ndarray]:
    """The inputs (recorded with the outputs, so the test does not depend on the scene generators).

    - 44 real noisy scenes: conftest.random_scene (Table IV-1 placement), eq [36]-[38] projection plus
      0.3/1/3-pixel Gaussian image noise, prior none / 5° per axis / 15° per axis, ambiguity margin 10° or 5°;
      picked round-robin over the outcome (valid with 1-4 candidates, ambiguous, aid facing away, damped
      refinement) from a pool of 900, so the rare branches are in;
    - 6 unphysical images (uniform on the short-lens focal plane, random chase attitude and prior): P3P has
      no solution, so these take the ATITUD + prior (position_for_attitude) branch;
    - the two near-critical Table IV-1 trials of test_interpret.py, with their priors;
    - 4 degenerate inputs: non-finite image, collinear images, invalid chase attitude, 50-pixel noise.
    """
    from conftest import random_scene
    from scipy.spatial.transform import Rotation
    from test_interpret import AMBIGUOUS, NEAR_CRITICAL, PIXEL_M

    from avrd_vision.core.interpretation import image_check, interpret, p3p, predict

    geometry = Geometry()
    rng = np.random.default_rng(seed)
    real: list[tuple[tuple[object, ...], dict[str, np.ndarray]]] = []
    for i in range(900):
        range_m = POOL_RANGES_M[i % len(POOL_RANGES_M)]
        x, q_c, q_t = random_scene(range_m, geometry, rng)
        cam = make_camera(VisionConfig(), "long" if range_m > 15 else "short")
        meas, _ = predict(x, q_t, dcm(q_c), geometry, cam.focal_m)
        uv = np.column_stack([meas[:3], meas[3:]]) + rng.normal(0.0, NOISE_PX[i % 3] * cam.pixel_m, (3, 2))
        prior_sigma = (None, 5.0, 15.0)[(i // 3) % 3]
        prior = np.full(4, np.nan) if prior_sigma is None else (
            Rotation.from_quat(q_t) * Rotation.from_rotvec(np.radians(rng.normal(0.0, prior_sigma, 3)))).as_quat()
        margin = 5.0 if i % 4 == 3 else 10.0
        res = interpret(uv, q_c, geometry, cam.focal_m, cam.pixel_m,
                        prior_attitude=None if prior_sigma is None else prior, ambiguity_margin_deg=margin)
        scene = {"uv": uv, "q_c": q_c, "prior": prior, "margin_deg": margin, "focal_m": cam.focal_m,
                 "pixel_m": cam.pixel_m}
        real.append((_category(res, (i // 3) % 3), scene))
    unphysical: list[tuple[tuple[object, ...], dict[str, np.ndarray]]] = []
    cam = make_camera(VisionConfig(), "short")
    while len(unphysical) < 200:
        uv = rng.uniform(-1.0, 1.0, (3, 2)) * [cam.width_px * cam.pitch_x_m / 2, cam.height_px * cam.pitch_y_m / 2]
        q_c, prior = Rotation.random(2, random_state=rng).as_quat()
        if image_check(uv, geometry, cam.focal_m) or p3p(uv, q_c, geometry, cam.focal_m):
            continue
        res = interpret(uv, q_c, geometry, cam.focal_m, cam.pixel_m, prior_attitude=prior)
        scene = {"uv": uv, "q_c": q_c, "prior": prior, "margin_deg": 10.0, "focal_m": cam.focal_m,
                 "pixel_m": cam.pixel_m}
        unphysical.append((_category(res, 1), scene))
    scenes = _stratified(real, N_REAL) + _stratified(unphysical, N_UNPHYSICAL)
    for case in (NEAR_CRITICAL, AMBIGUOUS):
        scenes.append({"uv": np.array(case["uv"]), "q_c": np.array(case["q_c"]), "prior": np.array(case["prior"]),
                       "margin_deg": 10.0, "focal_m": case["focal_m"], "pixel_m": PIXEL_M})
    last = scenes[N_REAL - 1]
    bad = last["uv"].copy()
    bad[1] = np.nan
    line = np.column_stack([np.array([-1e-3, 0.0, 1e-3]), np.array([2e-4, 2e-4, 2e-4])])
    noisy = last["uv"] + rng.normal(0.0, 50.0 * last["pixel_m"], (3, 2))
    for uv, q_c in ((bad, last["q_c"]), (line, last["q_c"]), (last["uv"], np.zeros(4)), (noisy, last["q_c"])):
        scenes.append({**last, "uv": uv, "q_c": q_c, "prior": np.full(4, np.nan), "margin_deg": 10.0})
    return {k: np.array([s[k] for s in scenes], dtype=float) for k in scenes[0]}


def run_scenes(scenes: dict[str, np.ndarray], interpret: Callable[..., Interpretation],
               p3p: Callable[..., list[tuple[np.ndarray, np.ndarray]]],
               atitud: Callable[..., tuple[list[tuple[np.ndarray, np.ndarray]], str]]) -> dict[str, np.ndarray]:
    """Every output field of interpret() (None → NaN and a flag), and the P3P and ATITUD starts, per scene."""
    geometry = Geometry()
    out: dict[str, list[object]] = {k: [] for k in (
        "valid", "reason", "has_position", "chase_position", "has_attitude", "target_attitude", "residual_px",
        "passes", "candidates", "p3p_count", "p3p", "atitud_reason", "atitud")}
    for uv, q_c, prior, margin, f, px in zip(scenes["uv"], scenes["q_c"], scenes["prior"], scenes["margin_deg"],
                                             scenes["focal_m"], scenes["pixel_m"], strict=True):
        res = interpret(uv, q_c, geometry, float(f), float(px),
                        prior_attitude=None if np.all(np.isnan(prior)) else prior, ambiguity_margin_deg=float(margin))
        out["valid"].append(res.valid)
        out["reason"].append(res.reason)
        out["has_position"].append(res.chase_position is not None)
        out["chase_position"].append(np.full(3, np.nan) if res.chase_position is None else res.chase_position)
        out["has_attitude"].append(res.target_attitude is not None)
        out["target_attitude"].append(np.full(4, np.nan) if res.target_attitude is None else res.target_attitude)
        out["residual_px"].append(res.residual_px)
        out["passes"].append(res.passes)
        out["candidates"].append(res.candidates)
        ok = bool(np.all(np.isfinite(uv)) and np.any(q_c != 0.0))
        sols = p3p(uv, q_c, geometry, float(f)) if ok else []
        out["p3p_count"].append(len(sols))
        out["p3p"].append(np.array([np.concatenate(s) for s in sols] + [np.full(7, np.nan)] * (4 - len(sols))))
        weak, why = atitud(uv, q_c, geometry, float(f)) if ok else ([], "skipped")
        out["atitud_reason"].append(why)
        out["atitud"].append(np.array([np.concatenate(s) for s in weak] + [np.full(7, np.nan)] * (2 - len(weak))))
    return {k: np.array(v) for k, v in out.items()}


def record_fixture(path: Path = FIXTURE) -> None:
    """Write the fixture (it was run once, from the unsplit module, before the split; test/vision on sys.path)."""
    from avrd_vision.core.interpretation import atitud, interpret, p3p

    scenes = make_scenes()
    np.savez_compressed(path, **scenes, **run_scenes(scenes, interpret, p3p, atitud))
