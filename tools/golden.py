#!/usr/bin/env python3
"""Golden trajectories: record a fixed set of runs (pure, single, multi) and compare two recordings.

A refactor proves itself by identical outputs. This records, for each case below, the per-cycle truth
(chase position, velocity, attitude, rate, mass; target attitude), the measurement (validity, chase
position, target attitude, covariances), both filter estimates (state, covariance, NIS) and the thruster
command (durations), as float64 arrays, plus the run's outcome, sim time and fuel; then one SHA-256 per
case over all of them.

    ./avrd exec python tools/golden.py record DIR [--modes pure,single,multi]
    ./avrd exec python tools/golden.py compare OLD_DIR NEW_DIR

``compare`` prints, per case and array, "identical" or the largest relative difference, and exits 1 when
any case differs. Only public entry points are used (scenario.load, pipeline.run_pure, runner.run, the bag
reader), so the same script records before and after a refactor.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import sys
import tempfile

import numpy as np

CASES: list[tuple[str, str, list[str], dict]] = [
    # (case name, scenario, overrides, top-level keys)
    ("p3-nominal-s1", "nominal", [], {"seed": 1}),
    ("p3-nominal-s2", "nominal", [], {"seed": 2}),
    ("p3-nominal-s3", "nominal", [], {"seed": 3}),
    ("p2-nominal-s1", "nominal", [], {"seed": 1, "profile": "phase2"}),
    ("p2-nominal-s2", "nominal", [], {"seed": 2, "profile": "phase2"}),
    ("p3-yaw3000-s5", "nominal", ["target.tumble_axis=yaw", "target.tumble_rate_deg_h=3000",
                                  "run.time_limit_s=400"], {"seed": 5}),
    ("p2-pitch2000-s4", "nominal", ["target.tumble_rate_deg_h=2000", "run.time_limit_s=300"],
     {"seed": 4, "profile": "phase2"}),
    ("p3-oracle-s1", "nominal", [], {"seed": 1, "guidance_mode": "oracle"}),
    ("p3-slow-s1", "slow_tumble", [], {"seed": 1}),
]
GRAPH_CASES = {"single": ["p3-nominal-s1", "p3-nominal-s2", "p2-nominal-s1", "p3-yaw3000-s5", "p3-oracle-s1"],
               "multi": ["p3-nominal-s1", "p2-nominal-s1"]}


def _v(x) -> list[float]:
    return [float(x.x), float(x.y), float(x.z)]


def _q(x) -> list[float]:
    return [float(x.x), float(x.y), float(x.z), float(x.w)]


def _arr(rows: list) -> np.ndarray:
    return np.asarray(rows, dtype=float)


def _entry(h) -> dict:
    """A history entry as a dict, from the old dict form or a CycleRecord."""
    if isinstance(h, dict):
        return h
    return {"truth": h.truth, "meas": h.measurement, "pos": h.position, "att": h.attitude, "cmd": h.command}


def _get(r, key: str):
    return r.get(key) if isinstance(r, dict) else getattr(r, key)


def from_history(history: list) -> dict[str, np.ndarray]:
    rows: dict[str, list] = {k: [] for k in ("truth", "target", "meas", "pos", "att", "cmd")}
    for h in map(_entry, history):
        c, t = h["truth"].chase, h["truth"].target
        rows["truth"].append([*c.position, *c.velocity, *c.attitude, *c.rate_body, c.mass])
        rows["target"].append([*t.attitude])
        m = h["meas"]
        rows["meas"].append([float(m.valid), *m.chase_position, *m.target_attitude,
                             *np.asarray(m.position_cov).ravel(), *np.asarray(m.attitude_cov).ravel()])
        p = h["pos"]
        rows["pos"].append([*p.state, *np.asarray(p.cov).ravel(), p.nis, float(p.measurement_used)])
        a = h["att"]
        rows["att"].append([] if a is None else [*a.state, *np.asarray(a.cov).ravel(), a.nis,
                                                 float(a.measurement_used)])
        rows["cmd"].append([*h["cmd"].durations])
    out = {k: _arr(v) for k, v in rows.items()}
    if out["att"].size == 0:
        out["att"] = np.zeros((len(history), 0))
    return out


def from_bag(bag_dir: pathlib.Path) -> dict[str, np.ndarray]:
    from avrd_bringup.bagread import read_bag
    from avrd_common import topics as tp

    bag = read_bag(bag_dir)

    def by_cycle(topic: str) -> dict[int, object]:
        out: dict[int, object] = {}
        for _t, m in bag.get(topic, []):
            out.setdefault(int(m.cycle), m)
        return out

    chase, target = by_cycle(tp.CHASE_TRUTH), by_cycle(tp.TARGET_TRUTH)
    meas, pos, att, cmd = (by_cycle(tp.MEASUREMENT), by_cycle(tp.POSITION_ESTIMATE),
                           by_cycle(tp.ATTITUDE_ESTIMATE), by_cycle(tp.THRUSTER_COMMAND))
    cycles = sorted(cmd)  # cycles that closed (the terminal cycle's truth has no command)
    rows: dict[str, list] = {k: [] for k in ("truth", "target", "meas", "pos", "att", "cmd")}
    for k in cycles:
        c, t = chase[k], target[k]
        rows["truth"].append([*_v(c.position), *_v(c.velocity), *_q(c.attitude), *_v(c.angular_rate), c.mass])
        rows["target"].append(_q(t.attitude))
        m = meas[k]
        rows["meas"].append([float(m.valid), *_v(m.chase_position), *_q(m.target_attitude),
                             *m.position_covariance, *m.attitude_covariance])
        p = pos[k]
        rows["pos"].append([*p.state, *p.covariance, p.nis, float(p.measurement_used)])
        a = att.get(k)
        rows["att"].append([] if a is None else [*a.state, *a.covariance, a.nis, float(a.measurement_used)])
        rows["cmd"].append(list(cmd[k].durations))
    out = {k: _arr(v) for k, v in rows.items()}
    if out["att"].size == 0:
        out["att"] = np.zeros((len(cycles), 0))
    return out


def digest(arrays: dict[str, np.ndarray], summary: dict) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k], dtype=np.float64)
        h.update(k.encode() + str(a.shape).encode() + a.tobytes())
    h.update(json.dumps(summary, sort_keys=True).encode())
    return h.hexdigest()


def _summary(r) -> dict:
    return {"outcome": str(_get(r, "outcome")), "sim_time_s": float(_get(r, "sim_time_s") or 0.0),
            "fuel_used_kg": float(_get(r, "fuel_used_kg") or 0.0)}


def record(out: pathlib.Path, modes: list[str]) -> int:
    from avrd_bringup import pipeline, runner
    from avrd_bringup.scenario import load

    out.mkdir(parents=True, exist_ok=True)
    hashes: dict[str, str] = {}
    for mode in modes:
        names = [c[0] for c in CASES] if mode == "pure" else GRAPH_CASES[mode]
        for name, scen, overrides, top in CASES:
            if name not in names:
                continue
            sc = load(scen, overrides, **top)
            if mode == "pure":
                r = pipeline.run_pure(sc, record=True)
                arrays = from_history(_get(r, "history"))
            else:
                with tempfile.TemporaryDirectory() as tmp:
                    r = runner.run(sc, mode=mode, bag_dir=pathlib.Path(tmp) / "bag")
                    arrays = from_bag(pathlib.Path(tmp) / "bag")
            key = f"{mode}/{name}"
            summary = _summary(r)
            hashes[key] = digest(arrays, summary)
            np.savez(out / f"{mode}-{name}.npz", **arrays, summary=np.array(json.dumps(summary)))
            print(f"{key:28s} {summary['outcome']:14s} {summary['sim_time_s']:7.1f} s "
                  f"{summary['fuel_used_kg']:6.2f} kg  {hashes[key][:16]}", flush=True)
    (out / "hashes.json").write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
    return 0


def compare(old: pathlib.Path, new: pathlib.Path) -> int:
    h_old = json.loads((old / "hashes.json").read_text())
    h_new = json.loads((new / "hashes.json").read_text())
    bad = 0
    for key in sorted(set(h_old) | set(h_new)):
        if key not in h_old or key not in h_new:
            print(f"{key:28s} only in {'new' if key in h_new else 'old'}")
            continue
        if h_old[key] == h_new[key]:
            print(f"{key:28s} identical")
            continue
        bad += 1
        fname = key.replace("/", "-") + ".npz"
        a, b = np.load(old / fname), np.load(new / fname)
        print(f"{key:28s} DIFFERS: {a['summary']} -> {b['summary']}")
        for k in sorted(set(a.files) - {"summary"}):
            x, y = a[k], b[k]
            if x.shape != y.shape:
                print(f"    {k:8s} shape {x.shape} -> {y.shape}")
                continue
            with np.errstate(invalid="ignore", divide="ignore"):
                same = (x == y) | (np.isnan(x) & np.isnan(y))
                rel = np.nanmax(np.where(same, 0.0, np.abs(x - y) / np.maximum(np.abs(x), 1e-300))) if x.size else 0
            print(f"    {k:8s} {'identical' if same.all() else f'max rel diff {rel:.3g}'}")
    print(f"{bad} case(s) differ" if bad else "all identical")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("dir")
    r.add_argument("--modes", default="pure,single,multi")
    c = sub.add_parser("compare")
    c.add_argument("old")
    c.add_argument("new")
    args = ap.parse_args(argv)
    if args.cmd == "record":
        return record(pathlib.Path(args.dir), args.modes.split(","))
    return compare(pathlib.Path(args.old), pathlib.Path(args.new))


if __name__ == "__main__":
    sys.exit(main())
