"""The report's PNG figures (matplotlib Agg, no pyplot state): trajectories, time histories, the summary.

Trajectories in the style of MCR-84-502 Figs IV-1..IV-6, per-run time histories, and the success / fuel / time
summary against Table IV-2. The report's figures are perspective 3-D drawings of "only the last 60 m of the
flight" with "60 m cubes" for depth cues (MCR-84-502 §IV, Figs IV-1..IV-5); MCR-84-502 gives no axes or scale.
Choices:

* "last 60 m" = the cycles whose chase position is within 60 m of the target centre (the primary-frame origin);
  cycles outside break the line, so a back-away and return shows as two pieces.
* The cube has 60 m sides, centred on the target (±30 m); the plot limits are ±60 m so the whole leg is shown.
* The target (LDEF cylinder, radius 2.15 m, half-length 4.55 m, along target x) is drawn as a wireframe at its
  final attitude; the docking-port path is the target docking tip ``A(q_t)ᵀ·TARGET_DOCKING_TIP`` over the same
  cycles (:func:`avrd_common.quaternion.rotate_to_primary`, vectorised through scipy's Rotation, which is the
  same map under the project's convention).
* Panel titles are coloured by outcome (:data:`OUTCOME_COLOURS`, one colour per
  :class:`avrd_common.outcomes.Outcome`).

Figures are bounded (:data:`MAX_FIGURES`, dpi :data:`DPI`) so a full campaign's report builds in well under a
minute: one trajectory figure per profile × rate (up to :data:`MAX_PANELS` runs, spread over the tumble axes),
one time-history figure per profile × axis × rate, one summary figure.
"""
from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from avrd_common import geometry
from avrd_common import rigid_body as rb
from avrd_common.constants import N_THRUSTERS, TIME_LIMIT
from avrd_common.outcomes import Outcome

from .stats import POOLED
from .tables import PROFILE_LABEL

DPI = 110
MAX_FIGURES = 30
MAX_PANELS = 6
LEG_RANGE_M = 60.0
"""Only the last 60 m of the flight is drawn (Figs IV-1..IV-5)."""
CUBE_SIDE_M = 60.0
"""The depth-cue box of Figs IV-1..IV-5."""
OUTCOME_COLOURS: dict[Outcome, str] = {
    Outcome.DOCKED: "tab:green", Outcome.CRASHED: "tab:red", Outcome.FUEL_EXHAUSTED: "tab:orange",
    Outcome.TIME_LIMIT: "tab:purple", Outcome.TARGET_LOST: "tab:olive", Outcome.ABORTED: "tab:gray",
}
"""Panel-title colour per outcome (looked up with the row's plain string; anything else is black)."""
PROFILE_COLOURS = {"phase2": "tab:blue", "phase3": "tab:red", "modern": "tab:green",
                   # the ablation variants of modern (avrd_common.profile.VARIANTS)
                   "modern-aids": "tab:orange", "modern-rf": "tab:purple", "modern-accel": "tab:brown",
                   "modern-guidance": "tab:pink", "modern-choice": "tab:olive"}

Array = NDArray[np.float64]


# --------------------------------------------------------------------------------------------- data
@dataclass(frozen=True)
class Trajectory:
    """One run's per-cycle record (``traj/<run_id>.npz``); fields absent or malformed in the file are None."""

    t: Array
    chase_pos: Array | None = None
    target_q: Array | None = None
    est_pos: Array | None = None
    est_pos_cov: Array | None = None
    meas_valid: NDArray[np.bool_] | None = None
    fuel_used: Array | None = None
    firing: Array | None = None
    tip_range: Array | None = None
    outcome: str = ""


def load_trajectory(path: pathlib.Path) -> tuple[Trajectory | None, str]:
    """Read and check one ``.npz`` (no pickles); ``(None, reason)`` when it is unusable."""
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        return None, f"{path.name}: file missing"
    except Exception as exc:  # a truncated or foreign file must not stop the report
        return None, f"{path.name}: unreadable ({type(exc).__name__}: {exc})"
    t = data.get("t")
    if t is None or t.ndim != 1 or t.size < 2 or not np.issubdtype(t.dtype, np.number):
        return None, f"{path.name}: no usable time vector 't'"
    n = t.size
    shapes = {"chase_pos": (n, 3), "target_q": (n, 4), "est_pos": (n, 3), "est_pos_cov": (n, 3, 3),
              "meas_valid": (n,), "fuel_used": (n,), "firing": (n, N_THRUSTERS), "tip_range": (n,)}
    fields: dict[str, Any] = {}
    for name, shape in shapes.items():
        a = data.get(name)
        if a is None or a.shape != shape:
            fields[name] = None
        elif name == "meas_valid":
            fields[name] = a.astype(bool)
        else:
            fields[name] = a.astype(float) if np.issubdtype(a.dtype, np.number) else None
    outcome = data.get("outcome")
    return Trajectory(t=t.astype(float), outcome=str(outcome) if outcome is not None else "", **fields), ""


def last_leg_mask(chase_pos: Array, radius: float = LEG_RANGE_M) -> NDArray[np.bool_]:
    """Cycles within ``radius`` of the target centre (the primary-frame origin)."""
    r = np.linalg.norm(chase_pos, axis=1)
    return np.isfinite(r) & (r <= radius)


def docking_tip_path(target_q: Array) -> Array:
    """Target docking tip in primary coordinates, ``A(q)ᵀ·HDT`` per row (NaN rows where q is not usable)."""
    q = np.asarray(target_q, dtype=float)
    norm = np.linalg.norm(q, axis=1)
    good = np.isfinite(norm) & (norm > 1e-9)
    out = np.full((q.shape[0], 3), np.nan)
    if good.any():
        out[good] = rb.rotate_to_primary_many(q[good] / norm[good, None], geometry.TARGET_DOCKING_TIP)
    return out


def cube_edges(side: float = CUBE_SIDE_M) -> Array:
    """The 12 edges of an axis-aligned cube centred on the origin, shape (12, 2, 3)."""
    h = side / 2.0
    corners = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)])
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.count_nonzero(corners[i] != corners[j]) == 1]
    return np.array([[corners[i], corners[j]] for i, j in edges])


def cylinder_mesh(q: Array | None, n_theta: int = 16) -> tuple[Array, Array, Array]:
    """LDEF cylinder surface (radius, half-length from :mod:`avrd_common.geometry`) at attitude q, primary frame."""
    theta = np.linspace(0.0, 2.0 * np.pi, n_theta)
    x = np.array([-geometry.TARGET_HALF_LENGTH, geometry.TARGET_HALF_LENGTH])
    tt, xx = np.meshgrid(theta, x)
    body = np.stack([xx, geometry.TARGET_RADIUS * np.cos(tt), geometry.TARGET_RADIUS * np.sin(tt)], axis=-1)
    if q is not None and np.all(np.isfinite(q)) and np.linalg.norm(q) > 1e-9:
        body = Rotation.from_quat(q).apply(body.reshape(-1, 3)).reshape(body.shape)
    return body[..., 0], body[..., 1], body[..., 2]


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """[start, stop) index pairs of the True runs of a boolean vector."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


# --------------------------------------------------------------------------------------------- figures
def _panel_title(row: Mapping[str, Any], letter: str) -> tuple[str, str]:
    outcome = row.get("outcome") or "?"
    parts = [f"({letter}) {row.get('axis', '?')} #{row.get('index', '?')}: {outcome}"]
    if row.get("sim_time_s") is not None:
        parts.append(f"{row['sim_time_s']:.0f} s")
    if row.get("fuel_used_kg") is not None:
        parts.append(f"{row['fuel_used_kg']:.1f} kg")
    if outcome == Outcome.DOCKED and row.get("misalignment_deg") is not None:
        parts.append(f"{row['misalignment_deg']:.0f}°")
    return ", ".join(parts), OUTCOME_COLOURS.get(outcome, "black")


def trajectory_figure(panels: Sequence[tuple[Mapping[str, Any], Trajectory]], title: str,
                      path: pathlib.Path) -> pathlib.Path:
    """Figs IV-1..IV-6 style: one 3-D panel per run (last 60 m, 60 m cube, target, docking-port path)."""
    n = len(panels)
    cols = min(3, max(n, 1))
    rows = max(1, math.ceil(n / cols))
    fig = Figure(figsize=(4.4 * cols, 4.2 * rows + 0.6), dpi=DPI)
    fig.suptitle(title, fontsize=12)
    edges = cube_edges()
    for i, (row, traj) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        for e in edges:
            ax.plot(e[:, 0], e[:, 1], e[:, 2], color="0.75", lw=0.6)
        if traj.chase_pos is not None:
            mask = last_leg_mask(traj.chase_pos)
            pos = np.where(mask[:, None], traj.chase_pos, np.nan)
            ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], color="tab:blue", lw=1.2, label="chase")
            if mask.any():
                last = np.flatnonzero(mask)[-1]
                ax.scatter(*traj.chase_pos[last], color="tab:blue", s=12)
                if traj.target_q is not None:
                    tip = docking_tip_path(traj.target_q)
                    tip[~mask] = np.nan
                    ax.plot(tip[:, 0], tip[:, 1], tip[:, 2], color="tab:orange", lw=0.9, label="docking port")
                    if np.all(np.isfinite(tip[last])):
                        ax.scatter(*tip[last], color="tab:orange", s=10)
            else:
                ax.text2D(0.5, 0.5, "never within 60 m", transform=ax.transAxes, ha="center")
        q_final = traj.target_q[-1] if traj.target_q is not None else None
        xs, ys, zs = cylinder_mesh(q_final)
        ax.plot_wireframe(xs, ys, zs, color="0.3", lw=0.5)
        lim = LEG_RANGE_M
        ax.set(xlim=(-lim, lim), ylim=(-lim, lim), zlim=(-lim, lim), xlabel="x (m)", ylabel="y (m)",
               zlabel="z (m)")
        ax.set_box_aspect((1, 1, 1))
        ax.tick_params(labelsize=7)
        text, colour = _panel_title(row, "abcdefghijklmnopqrstuvwxyz"[i % 26])
        ax.set_title(text, color=colour, fontsize=9)
        if i == 0:
            ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


def time_history_figure(row: Mapping[str, Any], traj: Trajectory, path: pathlib.Path) -> pathlib.Path:
    """Range, position-estimate error with its 2σ band, fuel and thruster firings vs time; aid-visible shaded."""
    fig = Figure(figsize=(9.0, 10.5), dpi=DPI)
    axes = fig.subplots(5, 1, sharex=True)
    t = traj.t
    fig.suptitle(f"{row.get('run_id', '?')}: {row.get('outcome') or '?'} "
                 f"(seed {row.get('seed', '?')}); shaded: docking aid visible", fontsize=11)

    def shade(ax) -> None:
        if traj.meas_valid is not None:
            for a, b in _runs(traj.meas_valid):
                ax.axvspan(t[a], t[min(b, t.size - 1)], color="tab:green", alpha=0.12, lw=0)

    ax = axes[0]
    if traj.tip_range is not None:
        ax.plot(t, traj.tip_range, color="tab:blue")
        ax.set_yscale("log" if np.nanmin(traj.tip_range) > 0 else "linear")
    ax.set(ylabel="tip range (m)", title="range between docking fixtures")
    ax = axes[1]
    if traj.est_pos is not None and traj.chase_pos is not None:
        err = np.linalg.norm(traj.est_pos - traj.chase_pos, axis=1)
        ax.plot(t, err, color="tab:red", label="|est − true|")
        if traj.est_pos_cov is not None:
            two_sigma = 2.0 * np.sqrt(np.clip(np.trace(traj.est_pos_cov, axis1=1, axis2=2), 0.0, None))
            ax.plot(t, two_sigma, color="tab:red", lw=0.6, ls="--")
            ax.fill_between(t, 0.0, two_sigma, color="tab:red", alpha=0.15, label="2·√trace(P)")
        finite = err[np.isfinite(err)]
        if finite.size and finite.min() > 0.0 and finite.max() > 20.0 * finite.min():
            ax.set_yscale("log")  # the error spans decades between 300 m and docking
        ax.legend(fontsize=8, loc="upper right")
    ax.set(ylabel="error (m)", title="position estimate error")
    ax = axes[2]
    if traj.fuel_used is not None:
        ax.plot(t, traj.fuel_used, color="tab:brown")
    ax.set(ylabel="fuel used (kg)", title="fuel")
    ax = axes[3]
    if traj.firing is not None:
        ax.step(t, traj.firing.sum(axis=1), where="post", color="k", lw=0.8)
    ax.set(ylabel="Σ durations (s)", title="thruster firing per cycle")
    ax = axes[4]
    if traj.firing is not None:
        im = ax.imshow(traj.firing.T, aspect="auto", interpolation="nearest", cmap="viridis", origin="lower",
                       extent=(t[0], t[-1], 0.5, N_THRUSTERS + 0.5))
        # an inset colour bar keeps this panel as wide as the others (shared time axis)
        bar = fig.colorbar(im, cax=ax.inset_axes((0.80, 1.03, 0.2, 0.06)), orientation="horizontal")
        bar.ax.xaxis.set_ticks_position("top")
        bar.ax.tick_params(labelsize=7, pad=1)
    ax.set(ylabel="thruster", xlabel="time (s)")
    ax.set_title(f"firing matrix ({N_THRUSTERS} × N), colour = duration (s)", loc="left")
    for ax in axes[:4]:
        shade(ax)
        ax.grid(alpha=0.3)
    missing = [n for n in ("tip_range", "est_pos", "est_pos_cov", "meas_valid", "fuel_used", "firing")
               if getattr(traj, n) is None]
    if missing:
        fig.text(0.01, 0.005, "not in the trajectory file: " + ", ".join(missing), fontsize=8, color="tab:red")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


def summary_figure(summary: Sequence[Mapping[str, Any]], paper: Mapping[tuple[str, float], tuple[float, float]],
                   path: pathlib.Path) -> pathlib.Path:
    """Success rate (Wilson 95 %) and median fuel / time of docked runs (IQR bars) vs rate, paper overlaid."""
    fig = Figure(figsize=(14.0, 4.6), dpi=DPI)
    ax_s, ax_f, ax_t = fig.subplots(1, 3)
    pooled = [s for s in summary if s["axis"] == POOLED]
    profiles = sorted({s["profile"] for s in pooled} | {k[0] for k in paper})
    rates = [s["rate_deg_h"] for s in pooled] + [k[1] for k in paper]
    dodge = 0.01 * (max(rates) - min(rates) if rates else 0.0)  # side by side, so error bars do not overlap
    for i, p in enumerate(profiles):
        colour = PROFILE_COLOURS.get(p, None)
        label = PROFILE_LABEL.get(p, p)
        shift = (i - (len(profiles) - 1) / 2.0) * dodge
        cells = sorted((s for s in pooled if s["profile"] == p), key=lambda s: s["rate_deg_h"])
        sr = [s for s in cells if s.get("success_280") is not None]
        if sr:
            x = np.array([s["rate_deg_h"] for s in sr]) + shift
            y = np.array([s["success_280"] for s in sr])
            err = np.array([y - [s["success_280_lo"] for s in sr], [s["success_280_hi"] for s in sr] - y])
            ax_s.errorbar(x, 100 * y, yerr=100 * err, marker="o", capsize=4, color=colour, label=f"ours {label}")
        for ax, key in ((ax_f, "fuel"), (ax_t, "time")):
            unit = "kg" if key == "fuel" else "s"
            med = [s for s in cells if s.get(f"{key}_280_median_{unit}") is not None]
            if med:
                x = np.array([s["rate_deg_h"] for s in med]) + shift
                y = np.array([s[f"{key}_280_median_{unit}"] for s in med])
                err = np.array([y - [s[f"{key}_280_p25_{unit}"] for s in med],
                                [s[f"{key}_280_p75_{unit}"] for s in med] - y])
                ax.errorbar(x, y, yerr=err, marker="o", capsize=4, color=colour, label=f"ours {label} (docked)")
            pts = sorted((k[1], v[0 if key == "time" else 1]) for k, v in paper.items() if k[0] == p)
            fin = [(r, v) for r, v in pts if math.isfinite(v)]
            inf = [r for r, v in pts if not math.isfinite(v)]
            if fin:
                ax.plot(*zip(*fin, strict=True), ls="none", marker="s", mfc="none", ms=9, color=colour,
                        label=f"paper {label}")
            if inf:
                ax.plot(inf, [1.0] * len(inf), ls="none", marker="^", mfc="none", ms=9, color=colour,
                        transform=ax.get_xaxis_transform(), clip_on=False, label=f"paper {label}: ∞")
    ax_t.axhline(TIME_LIMIT, color="0.5", ls="--", lw=0.8, label="280 s limit")
    ax_s.set(xlabel="tumble rate (deg/h)", ylabel="success rate (%)", ylim=(-5, 105),
             title="docked within 280 s / completed runs, 95 % Wilson")
    ax_f.set(xlabel="tumble rate (deg/h)", ylabel="fuel (kg)", title="median fuel (IQR), Table IV-2")
    ax_t.set(xlabel="tumble rate (deg/h)", ylabel="time (s)", title="median time of flight (IQR), Table IV-2")
    handles: dict[str, Any] = {}
    for ax in (ax_s, ax_f, ax_t):
        ax.grid(alpha=0.3)
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab.replace(" (docked)", ""), h)
    if handles:  # one legend under the panels, so no data is hidden
        fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=min(len(handles), 6), fontsize=8)
    fig.suptitle("Campaign summary vs MCR-84-502 Table IV-2 (∞ = no chance of docking in 280 s; "
                 "ours: runs docked within 280 s, bars = IQR)")
    fig.tight_layout(rect=(0.0, 0.08, 1.0, 1.0))
    fig.savefig(path, dpi=DPI)
    return path


def distributions_figure(rows: Sequence[Mapping[str, Any]], path: pathlib.Path) -> pathlib.Path:
    """Per profile and rate, the distributions behind Table IV-2: misalignment at docking and the fuel split
    (runs docked within 280 s), and the time without a valid measurement (all completed runs)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    in_time = [r for r in ok if r.get("outcome") == Outcome.DOCKED and (r.get("sim_time_s") or 0.0) <= TIME_LIMIT]
    profiles = sorted({str(r["profile"]) for r in ok}, key=lambda p: (p != "phase2", p != "phase3", p))
    rates = sorted({float(r["rate_deg_h"]) for r in ok})
    fig = Figure(figsize=(15.0, 4.4), dpi=DPI)
    panels = [("misalignment_deg", in_time, "misalignment at docking (deg)"),
              ("time_hidden_s", ok, "time without the aid (s)"),
              ("fuel_translation_kg", in_time, "fuel for translation (kg)"),
              ("fuel_attitude_kg", in_time, "fuel for attitude (kg)")]
    width = 0.8 / max(len(profiles), 1)
    for ax, (key, pool, title) in zip(fig.subplots(1, len(panels)), panels, strict=True):
        for i, p in enumerate(profiles):
            data = [[float(r[key]) for r in pool if r["profile"] == p and float(r["rate_deg_h"]) == rate
                     and r.get(key) is not None] for rate in rates]
            pos = [j + (i - (len(profiles) - 1) / 2.0) * width for j in range(len(rates))]
            keep = [(d, x) for d, x in zip(data, pos, strict=True) if d]
            if keep:
                bp = ax.boxplot([d for d, _ in keep], positions=[x for _, x in keep], widths=0.9 * width,
                                patch_artist=True, manage_ticks=False)
                for box in bp["boxes"]:
                    box.set_facecolor(PROFILE_COLOURS.get(p, "0.7"))
                    box.set_alpha(0.6)
            ax.plot([], [], color=PROFILE_COLOURS.get(p, "0.7"), lw=6, alpha=0.6, label=PROFILE_LABEL.get(p, p))
        ax.set_xticks(range(len(rates)), [_rate_text(r) for r in rates])
        ax.set(xlabel="tumble rate (deg/h)", title=title)
        ax.grid(alpha=0.3, axis="y")
    fig.axes[0].legend(fontsize=8)
    fig.suptitle("Distributions per rate (boxes: quartiles; whiskers 1.5 IQR)")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


# --------------------------------------------------------------------------------------------- plan
def _slug(*parts: Any) -> str:
    return "-".join(str(p).replace(".", "_").replace("/", "_").replace(" ", "_") for p in parts)


def _rate_text(rate: float) -> str:
    return f"{rate:g}"


def pick_panels(rows: Sequence[Mapping[str, Any]], limit: int = MAX_PANELS) -> list[Mapping[str, Any]]:
    """Up to ``limit`` runs spread over the tumble axes (round robin), each axis's distinct outcomes first."""
    by_axis: dict[str, list[Mapping[str, Any]]] = {}
    for r in sorted(rows, key=lambda r: (str(r.get("axis")), _index(r))):
        by_axis.setdefault(str(r.get("axis")), []).append(r)
    queues = []
    for runs in by_axis.values():
        seen: set[Any] = set()
        first, rest = [], []
        for r in runs:
            (rest if r.get("outcome") in seen else first).append(r)
            seen.add(r.get("outcome"))
        queues.append(first + rest)
    out: list[Mapping[str, Any]] = []
    while len(out) < limit and any(queues):
        for q in queues:
            if q and len(out) < limit:
                out.append(q.pop(0))
    return out


def _index(r: Mapping[str, Any]) -> int:
    i = r.get("index")
    return i if isinstance(i, int) and not isinstance(i, bool) else 10**9


def _representative(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any]:
    """The docked run whose fuel is nearest the cell median; else the first run (by index)."""
    docked = [r for r in rows if r.get("outcome") == Outcome.DOCKED and r.get("fuel_used_kg") is not None]
    if docked:
        med = float(np.median([r["fuel_used_kg"] for r in docked]))
        return min(docked, key=lambda r: (abs(r["fuel_used_kg"] - med), _index(r)))
    return min(rows, key=_index)


def build_figures(campaign_dir: pathlib.Path, rows: Sequence[Mapping[str, Any]],
                  summary: Sequence[Mapping[str, Any]], fig_dir: pathlib.Path,
                  paper: Mapping[tuple[str, float], tuple[float, float]],
                  max_figures: int = MAX_FIGURES) -> tuple[list[tuple[str, pathlib.Path]], list[str]]:
    """Draw every figure of the report into ``fig_dir``; return ``[(title, png path)]`` and notes on what failed.

    ``rows`` are cleaned results rows (:func:`avrd_bringup.report.stats.clean_row`). Never raises for bad data: a
    figure that cannot be drawn becomes a note.
    """
    fig_dir.mkdir(parents=True, exist_ok=True)
    made: list[tuple[str, pathlib.Path]] = []
    notes: list[str] = []
    cache: dict[str, tuple[Trajectory | None, str]] = {}

    def traj_of(r: Mapping[str, Any]) -> Trajectory | None:
        rel = r.get("trajectory")
        if not rel:
            return None
        if rel not in cache:
            cache[rel] = load_trajectory(campaign_dir / rel)
            if cache[rel][0] is None:
                notes.append(f"run {r.get('run_id')}: trajectory {cache[rel][1]}")
        return cache[rel][0]

    def attempt(title: str, draw, *args) -> None:
        if len(made) >= max_figures:
            notes.append(f"figure cap ({max_figures}) reached: '{title}' not drawn")
            return
        try:
            made.append((title, draw(*args)))
        except Exception as exc:  # one bad figure must not lose the report
            notes.append(f"'{title}' failed: {type(exc).__name__}: {exc}")

    attempt("Summary: success rate, median fuel and time vs tumble rate", summary_figure, summary, paper,
            fig_dir / "summary.png")
    attempt("Distributions per rate: misalignment, time without the aid, fuel for translation and attitude",
            distributions_figure, rows, fig_dir / "distributions.png")

    ok = [r for r in rows if r.get("status") == "ok"]
    cells: dict[tuple[str, float], list[Mapping[str, Any]]] = {}
    for r in ok:
        cells.setdefault((r["profile"], r["rate_deg_h"]), []).append(r)
    order = sorted(cells, key=lambda k: (k[0] != "phase2", k[0] != "phase3", k[0], k[1]))
    if not any(r.get("trajectory") for r in ok):
        notes.append("no completed run has a trajectory file: trajectory and time-history figures skipped")
        return made, notes

    for key in order:
        with_traj = [(r, traj_of(r)) for r in cells[key] if r.get("trajectory")]
        usable = [r for r, tr in with_traj if tr is not None and tr.chase_pos is not None]
        label = f"{PROFILE_LABEL.get(key[0], key[0])}, {_rate_text(key[1])} deg/h"
        if not usable:
            notes.append(f"{label}: no usable trajectory, no trajectory figure")
            continue
        chosen = pick_panels(usable)
        panels = [(r, traj_of(r)) for r in chosen]
        axes = ", ".join(sorted({str(r.get("axis")) for r in chosen}))
        attempt(f"Trajectories, last 60 m: {label} ({axes})", trajectory_figure, panels,
                f"{label}: last 60 m of the flight (60 m cube), cf. Figs IV-1..IV-5",
                fig_dir / f"traj-{_slug(key[0], _rate_text(key[1]))}.png")

    for key in order:
        by_axis: dict[str, list[Mapping[str, Any]]] = {}
        for r in cells[key]:
            if r.get("trajectory") and traj_of(r) is not None:
                by_axis.setdefault(str(r.get("axis")), []).append(r)
        for axis in sorted(by_axis):
            r = _representative(by_axis[axis])
            label = f"{PROFILE_LABEL.get(key[0], key[0])}, {axis}, {_rate_text(key[1])} deg/h"
            attempt(f"Time history: {label}, run {r.get('run_id')}", time_history_figure, r, traj_of(r),
                    fig_dir / f"history-{_slug(key[0], axis, _rate_text(key[1]))}.png")
    return made, notes
