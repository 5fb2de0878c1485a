"""``./avrd fit-sensor-models``: calibrate the paper sensor to Table IV-1 and fit the modern sensor's R.

Two fits, both through the whole vision stage (render → centroids → P3P/MPROVE) in the Table IV-1 harness
(avrd_bringup.analysis.measurement_errors):

* **paper**: three of the image-plane error modes of the 1984 video chain (avrd_vision.core.video_errors:
  tracker, sync, scale; the fourth, the camera mount, has a fixed size) are sized at each of Table IV-1's ranges
  so that the harness reproduces the table's x, y/z and attitude columns there (its robust 1σ). Per range the
  three errors respond to the three modes' variances nearly linearly (σ² = σ₀² + Σ_m A_cm s_m²), so A is
  measured with each mode alone at a unit size, the non-negative least-squares solution for the s_m² (columns
  weighted by 1/target², i.e. relative errors) is taken and refined twice with A re-measured around the
  current sizes, and a damped fixed point then scales each mode by (target / got)^0.9 of the column it chiefly
  moves (large errors are not linear) until every column is within 5 %. Common random numbers (the same
  placements and noise per trial) keep the steps smooth. Result: ``avrd_vision/data/paper_sensor.json``.
* **modern**: the sub-pixel camera's errors are measured on a dense range grid, each lens on its side of the
  15 m switch, and the curves of eq [30]-[33] fitted to them per lens by least squares on log σ (relative
  errors): V₁ = a₁ r⁴ + c₁ (r₀ = 0), V₂ = a₂ r³ + c₂, v = a₃ r³ + c₃, all coefficients > 0 (v: the angle's
  variance). The same trials give the centroid σ that makes the errors consistent with the solution's own
  geometric covariance σ² (HᵀH)⁻¹ (avrd_vision.core.interpretation.covariance; 6-dof NEES = 6 at the true
  pose), per lens and range, for ``vision.reported_noise: geometric``. Result: ``avrd_common/data/noise_modern.json``.

Both results are committed with a report (``docs/results/sensor-models/fit.md``) and its figure.
"""
from __future__ import annotations

import datetime as dt
import json
import math
import pathlib
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.optimize import nnls

from avrd_common.constants import LENS_SWITCH_RANGE
from avrd_common.noise_models import MODERN_FILE, CentroidNoise, NoiseCurves, NoiseModel, save_model
from avrd_vision.core.video_errors import CALIBRATION_FILE, VideoErrorModes, save_modes

from .measurement_errors import PAPER, measure_errors

COLUMNS = ("x_sigma_m", "yz_sigma_m", "attitude_sigma_deg")
MODES = ("tracker_px", "sync_px", "scale")
UNIT = {"tracker_px": 1.0, "sync_px": 5.0, "scale": 0.01}
"""Unit sizes at which each mode's sensitivity is measured (roughly where it matters)."""
SHORT_RANGES = (4.0, 6.0, 8.0, 10.0, 12.0, 14.0)
LONG_RANGES = (16.0, 20.0, 25.0, 35.0, 50.0, 70.0, 100.0, 140.0, 200.0, 286.0)
Progress = Callable[[str], None]
MIN_VALID_FOR_CENTROID = 0.3
"""A range's centroid σ enters the geometric R's table only if this share of its trials measured (fewer:
the aid is mostly outside the field of view there, and the few that remain are the favourable views)."""


def _row(range_m: float, sizes: dict[str, float], trials: int, seed: int, camera: str = "broadcast") -> np.ndarray:
    """RMS (x, y/z, attitude) at one range with the paper model's modes at ``sizes`` (other ranges irrelevant)."""
    modes = VideoErrorModes((range_m,), (sizes["tracker_px"],), (sizes["sync_px"],), (sizes["scale"],))
    r = measure_errors(camera, trials, seed, (range_m,), sensor="paper", video_modes=modes)[0]
    return np.array([r[c] for c in COLUMNS])


MAX_SIZE = {"tracker_px": 10.0, "sync_px": 300.0, "scale": 0.6}
"""Physical bounds of each mode (px, px, relative): beyond 0.6 the scale mode's range factor 1 + ε is clamped
(video_errors.MIN_RANGE_FACTOR) so often that the x error stops growing with it and the fit would run away."""
MAX_STEP = 3.0
"""A fit step changes a mode's size by at most this factor (the linearisation fails for large errors)."""


def _bounded(mode: str, size: float, previous: float | None) -> float:
    """``size`` held within MAX_SIZE and within MAX_STEP of ``previous`` (when there is one and it is > 0)."""
    if previous is not None and previous > 0.0:
        size = min(max(size, previous / MAX_STEP), previous * MAX_STEP)
    return min(max(size, 0.0), MAX_SIZE[mode])


DOMINANT = {"tracker_px": 2, "sync_px": 1, "scale": 0}
"""The column each mode chiefly moves: tracker → attitude, sync → y/z, scale → x (the fixed-point refinement)."""


def calibrate_paper(trials: int = 200, seed: int = 11, iterations: int = 2, refinements: int = 10,
                    progress: Progress | None = None) -> tuple[VideoErrorModes, list[dict[str, Any]]]:
    """The mode sizes at each Table IV-1 range (module docstring), and the per-range fit record."""
    say = progress or (lambda _m: None)
    ranges = sorted(PAPER)
    sizes_all: dict[str, list[float]] = {m: [] for m in MODES}
    record = []
    for r in ranges:
        target = np.array(PAPER[r], dtype=float)
        zero = {m: 0.0 for m in MODES}
        base = _row(r, zero, trials, seed)
        current = dict(zero)
        for it in range(iterations + 1):
            here = _row(r, current, trials, seed) if it else base
            a = np.zeros((3, 3))
            for j, m in enumerate(MODES):  # sensitivity of the variances to each mode's variance, at ``current``
                bumped = dict(current, **{m: math.sqrt(current[m] ** 2 + UNIT[m] ** 2)})
                a[:, j] = np.maximum(_row(r, bumped, trials, seed) ** 2 - here**2, 1e-12) / UNIT[m] ** 2
            w = 1.0 / target**2
            need = target**2 - here**2 + a @ np.array([current[m] ** 2 for m in MODES])
            s2, _ = nnls(a * w[:, None], need * w)
            current = {m: _bounded(m, float(math.sqrt(max(v, 0.0))), current[m] if it else None)
                       for m, v in zip(MODES, s2, strict=True)}
            say(f"paper {r:5.0f} m, step {it}: " + ", ".join(f"{m} {current[m]:.4g}" for m in MODES))
        # then a damped fixed point on each mode's dominant column (the linearisation fails for large errors)
        got = _row(r, current, trials, seed)
        for it in range(refinements):
            if np.all(np.abs(got / target - 1.0) < 0.05):
                break
            for m in MODES:
                ratio = target[DOMINANT[m]] / max(got[DOMINANT[m]], 1e-12)
                current[m] = _bounded(m, max(current[m], 0.1 * UNIT[m]) * ratio**0.9, current[m])
            got = _row(r, current, trials, seed)
            say(f"paper {r:5.0f} m, refine {it}: " + ", ".join(f"{m} {current[m]:.4g}" for m in MODES)
                + " → ratios " + ", ".join(f"{v:.2f}" for v in got / target))
        record.append({"range_m": float(r), **current, "target": target.tolist(), "fitted": got.tolist(),
                       "ratio": (got / target).tolist(), "no_errors": base.tolist()})
        for m in MODES:
            sizes_all[m].append(current[m])
    modes = VideoErrorModes(tuple(float(r) for r in ranges), *(tuple(sizes_all[m]) for m in MODES))
    return modes, record


def _fit_curve(r: np.ndarray, sigma: np.ndarray, power: int) -> tuple[float, float]:
    """(a, c) ≥ 0 of σ² = a rᵖ + c: least squares on log σ (relative errors, under- and over-estimates alike)."""
    from scipy.optimize import least_squares

    ok = np.isfinite(sigma) & (sigma > 0)
    r, var = r[ok], sigma[ok] ** 2
    a0, _ = nnls(np.column_stack([r**power, np.ones_like(r)]) / var[:, None], np.ones_like(r))
    p0 = np.log(np.maximum(a0, 1e-30))

    def resid(p: np.ndarray) -> np.ndarray:
        return 0.5 * np.log((np.exp(p[0]) * r**power + np.exp(p[1])) / var)

    fit = least_squares(resid, p0)
    return float(np.exp(fit.x[0])), float(np.exp(fit.x[1]))


def fit_modern(trials: int = 200, seed: int = 12, progress: Progress | None = None
               ) -> tuple[NoiseModel, list[dict[str, Any]]]:
    """Per lens, eq [30]-[33]-shaped curves fitted to the modern camera's measured errors (module docstring)."""
    say = progress or (lambda _m: None)
    curves: dict[str, NoiseCurves] = {}
    centroids: dict[str, CentroidNoise] = {}
    measured: list[dict[str, Any]] = []
    for lens, ranges in (("short", SHORT_RANGES), ("long", LONG_RANGES)):
        rows = measure_errors("broadcast", trials, seed, ranges, sensor="modern")
        for row in rows:
            row["lens"] = lens
        measured += rows
        r = np.array([row["range_m"] for row in rows])
        x = np.array([row["x_sigma_m"] for row in rows])
        yz = np.array([row["yz_sigma_m"] for row in rows])
        att = np.radians(np.array([row["attitude_sigma_deg"] for row in rows]))
        a1, c1 = _fit_curve(r, x, 4)
        a2, c2 = _fit_curve(r, yz, 3)
        a3, c3 = _fit_curve(r, att, 3)
        curves[lens] = NoiseCurves(a1, 0.0, c1, a2, c2, a3, c3)
        say(f"modern {lens}: V1 = {a1:.3g} r^4 + {c1:.3g}, V2 = {a2:.3g} r^3 + {c2:.3g}, v = {a3:.3g} r^3 + {c3:.3g}")
        sig = np.array([row["centroid_sigma_px"] for row in rows])
        ok = np.isfinite(sig) & (np.array([row["valid_fraction"] for row in rows]) >= MIN_VALID_FOR_CENTROID)
        centroids[lens] = CentroidNoise(tuple(float(v) for v in r[ok]), tuple(float(v) for v in sig[ok]))
        say(f"modern {lens}: centroid σ " + ", ".join(f"{a:g} m {b:.3f} px" for a, b in zip(r[ok], sig[ok],
                                                                                          strict=True)))
    return NoiseModel("modern", curves["long"], curves["short"], "angle", centroids["long"],
                      centroids["short"]), measured


def model_sigmas(model: NoiseModel, range_m: float) -> tuple[float, float, float]:
    """(x m, y/z m, attitude deg) 1σ of a model at a range, with the lens the 15 m rule picks."""
    lens = "long" if range_m > LENS_SWITCH_RANGE else "short"
    v1, v2 = model.curves(lens).position_variances(range_m)
    return math.sqrt(v1), math.sqrt(v2), math.degrees(math.sqrt(model.rotation_variance(range_m, lens)))


def write_report(out_dir: pathlib.Path, modes: VideoErrorModes, paper_record: list[dict],
                 modern: NoiseModel, modern_rows: list[dict], meta: dict[str, Any]) -> pathlib.Path:
    """fit.md and fit.png: Table IV-1, the calibrated paper sensor, the report's R and the modern fit."""
    from matplotlib.figure import Figure

    from avrd_common.noise_models import PAPER as PAPER_R

    out_dir.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(13.0, 4.2), dpi=110)
    grid = np.geomspace(4.0, 300.0, 200)
    names = ("x (boresight), m", "y/z, m", "attitude, deg")
    for j in range(3):
        ax = fig.add_subplot(1, 3, j + 1)
        ax.loglog([p["range_m"] for p in paper_record], [PAPER[int(p["range_m"])][j] for p in paper_record], "ks",
                  mfc="none", ms=8, label="Table IV-1")
        ax.loglog([p["range_m"] for p in paper_record], [p["fitted"][j] for p in paper_record], "rx", ms=8,
                  label="paper sensor (calibrated)")
        ax.loglog(grid, [model_sigmas(PAPER_R, r)[j] for r in grid], "k--", lw=1, label="paper R, eq [19]-[33]")
        ax.loglog([r["range_m"] for r in modern_rows], [r[COLUMNS[j]] for r in modern_rows], "b.",
                  label="modern sensor (measured)")
        ax.loglog(grid, [model_sigmas(modern, r)[j] for r in grid], "b-", lw=1, label="modern R (fitted)")
        ax.axvline(LENS_SWITCH_RANGE, color="0.7", lw=0.8)
        ax.set_xlabel("range, m")
        ax.set_title(f"1σ error: {names[j]}")
        ax.grid(True, which="both", alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "fit.png")
    lines = [f"# Sensor models: the paper sensor's calibration and the modern sensor's R ({meta['date']})", "",
             f"Command: `{meta['command']}` ({meta['trials']} trials per range; module "
             "`avrd_bringup.analysis.sensor_fit`).", "", "![fit](fit.png)", "",
             "## Paper sensor: image-plane error modes calibrated to Table IV-1", "",
             "| range m | tracker px | sync px | scale | x: ours / paper | y/z: ours / paper "
             "| attitude: ours / paper |",
             "|---|---|---|---|---|---|---|"]
    for p in paper_record:
        cells = [f"{p['fitted'][j]:.4g} / {p['target'][j]:.4g} ({p['ratio'][j]:.2f})" for j in range(3)]
        lines.append(f"| {p['range_m']:.0f} | {p['tracker_px']:.3g} | {p['sync_px']:.3g} | {p['scale']:.3g} | "
                     + " | ".join(cells) + " |")
    lines += ["", "## Modern sensor: R fitted per lens (curves of eq [30]-[33])", "",
              "| lens | V₁ = a₁ r⁴ + c₁ | V₂ = a₂ r³ + c₂ | v = a₃ r³ + c₃ |", "|---|---|---|---|"]
    for lens in ("short", "long"):
        c = modern.curves(lens)
        lines.append(f"| {lens} | {c.v1_coeff:.3g} r⁴ + {c.v1_const:.3g} | {c.v2_coeff:.3g} r³ + {c.v2_const:.3g} | "
                     f"{c.att_coeff:.3g} r³ + {c.att_const:.3g} |")
    lines += ["", "| range m | lens | x m (fit) | y/z m (fit) | attitude deg (fit) | centroid σ px (geometric R) "
              "| valid |", "|---|---|---|---|---|---|---|"]
    for r in modern_rows:
        fx, fy, fa = model_sigmas(modern, r["range_m"])
        cen = modern.centroid(r["lens"])
        used = cen is not None and r["range_m"] in cen.ranges_m
        lines.append(f"| {r['range_m']:.0f} | {r['lens']} | {r['x_sigma_m']:.3g} ({fx:.3g}) | {r['yz_sigma_m']:.3g} "
                     f"({fy:.3g}) | {r['attitude_sigma_deg']:.3g} ({fa:.3g}) | "
                     f"{r.get('centroid_sigma_px', float('nan')):.3f}{'' if used else ' (not used)'} | "
                     f"{r['valid_fraction']:.2f} |")
    lines += ["", "The curves are range-only, as the report's; the modern camera's real errors depend on the view "
              "(tilt across the line of sight 2-4× worse than roll about it, worse range obliquely), which the "
              "geometric R follows with one centroid σ: that is the R the `modern` profile uses."]
    path = out_dir / "fit.md"
    path.write_text("\n".join(lines) + "\n")
    (out_dir / "fit.json").write_text(json.dumps({"paper": paper_record, "modern": modern_rows, **meta}, indent=1))
    return path


def run(trials: int, out_dir: pathlib.Path, which: Sequence[str] = ("paper", "modern"),
        progress: Progress | None = None) -> pathlib.Path:
    """Fit, write both data files (the committed calibration) and the report."""
    from avrd_common.noise_models import noise_model
    from avrd_vision.core.video_errors import calibrated_modes

    meta = {"date": dt.date.today().isoformat(), "trials": trials,
            "command": f"./avrd fit-sensor-models --trials {trials}"}
    if "paper" in which:
        modes, paper_record = calibrate_paper(trials, progress=progress)
        save_modes(modes, CALIBRATION_FILE, {**meta, "fit": paper_record})
    else:
        modes = calibrated_modes()
        paper_record = json.loads(CALIBRATION_FILE.read_text())["provenance"]["fit"]
    if "modern" in which:
        modern, modern_rows = fit_modern(trials, progress=progress)
        save_model(modern, MODERN_FILE, {**meta, "measured": modern_rows})
    else:
        modern = noise_model("modern")
        modern_rows = json.loads(MODERN_FILE.read_text())["provenance"]["measured"]
    return write_report(out_dir, modes, paper_record, modern, modern_rows, meta)


