"""build_report on the fixed campaign of conftest.py: table values, figures, missing and partial input."""
from __future__ import annotations

import json
import re

import cv2
import numpy as np
import pytest
from report_campaign import ROWS, write_campaign

from avrd_bringup.report import build_report, wilson_interval

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _table_row(md: str, *first_cells: str) -> list[str]:
    """Cells of the first markdown table row starting with the given cells."""
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[: len(first_cells)] == list(first_cells):
            return cells
    raise AssertionError(f"no table row starting with {first_cells}")


def test_table_iv2_values(built):
    """Counted as the report counted: time, fuel and success over runs docked within 280 s; any time second."""
    md = (built / "report.md").read_text()
    ok = [r for r in ROWS if r["profile"] == "phase3" and r["rate_deg_h"] == 1000.0 and r["status"] == "ok"]
    docked = [r for r in ok if r["outcome"] == "docked"]
    in_time = [r for r in docked if r["sim_time_s"] <= 280.0]
    t = [r["sim_time_s"] for r in in_time]
    f = [r["fuel_used_kg"] for r in in_time]
    lo, hi = wilson_interval(len(in_time), len(ok))
    cells = _table_row(md, "new (Phase 3)", "1000")
    assert cells[2] == "192" and cells[4] == "28.4"  # the paper's (project reading)
    p25, p75 = np.percentile(t, [25, 75])
    assert cells[3] == f"{np.median(t):.1f} [{p25:.1f}, {p75:.1f}]"
    p25, p75 = np.percentile(f, [25, 75])
    assert cells[5] == f"{np.median(f):.2f} [{p25:.2f}, {p75:.2f}]"
    assert cells[6] == f"{len(in_time)}/{len(ok)} {100 * len(in_time) / len(ok):.1f} % [{100 * lo:.1f} %, " \
                       f"{100 * hi:.1f} %]"
    assert cells[7] == f"{len(docked)}/{len(ok)} ({100 * len(docked) / len(ok):.1f} %)"
    assert cells[8] == str(sum(r["outcome"] == "crashed" for r in ok))
    assert cells[13] == "1/0"  # one failed, no timeout
    old = _table_row(md, "old (Phase 2)", "2000")
    assert old[2] == "∞ (no chance in 280 s)" and old[4] == "∞ (no chance in 280 s)"
    assert old[3] == "— (none docked)" and old[12] == "∞ / ∞"
    # paper cells we have no runs for are still shown
    assert _table_row(md, "new (Phase 3)", "3000")[3] == "no runs"


def test_report_sections_and_missing_things(built):
    md = (built / "report.md").read_text()
    assert "| runs recorded / runs per minute | 13 / 2.00 |" in md  # 13 rows in 390 s
    assert "phase3 / pitch / 3000 deg/h: no runs" in md
    assert "table_iv1.json not present" in md
    assert "RuntimeError: estimator diverged" in md and "./avrd run --profile phase3 --seed 1003" in md
    diffs = md.split("## Differences from the paper")[1]
    ratio = np.median([r["fuel_used_kg"] for r in ROWS if r["profile"] == "phase3" and r["rate_deg_h"] == 1000.0
                       and r["outcome"] == "docked"]) / 28.4
    assert f"(ratio {ratio:.2f})" in diffs
    assert "old (Phase 2) at 2000 deg/h: paper ∞ (no chance in 280 s); ours also ∞" in diffs
    assert "new (Phase 3) at 2000 deg/h: paper reports a finite median, but ours is ∞ paper-style" in diffs


def test_figures_are_valid_pngs(built):
    md = (built / "report.md").read_text()
    linked = re.findall(r"!\[[^\]]*\]\((figures/[^)]+\.png)\)", md)
    names = {p.split("/")[-1] for p in linked}
    assert {"summary.png", "traj-phase3-1000.png", "history-phase3-pitch-1000.png",
            "history-phase3-yaw-1000.png"} <= names
    for rel in linked:
        data = (built / rel).read_bytes()
        assert data[:8] == PNG_MAGIC
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        assert img is not None and img.shape[0] > 200 and img.shape[1] > 300
        assert img.std() > 5.0  # something was drawn
    assert len(list((built / "figures").glob("*.png"))) <= 30


def test_missing_results_raises(tmp_path):
    (tmp_path / "campaign.json").write_text("{}")
    with pytest.raises(ValueError, match="results.jsonl"):
        build_report(tmp_path)
    with pytest.raises(ValueError):
        build_report(tmp_path / "does-not-exist")


def test_partial_campaign_still_builds(tmp_path):
    rows = [ROWS[3], ROWS[0], dict(ROWS[2], trajectory="traj/missing.npz")]
    d = write_campaign(tmp_path, rows=rows, campaign=None, trajectories=False)
    (d / "traj").mkdir()
    (d / "traj" / "phase3-pitch-1000-000.npz").write_bytes(b"not a zip file")
    with open(d / "results.jsonl", "a") as fh:
        fh.write('{"run_id": "phase3-pitch-1000-009", "profile": "pha')  # a line still being appended
    report = build_report(d)
    md = report.read_text()
    assert report == d / "report.md"
    assert "campaign.json is missing" in md
    assert "line 4: unreadable JSON" in md
    assert "missing.npz: file missing" in md and "phase3-pitch-1000-000.npz: unreadable" in md
    assert "new (Phase 3) at 1000 deg/h: median time ours 190.0 s vs paper 192 s" in md
    assert (d / "figures" / "summary.png").read_bytes()[:8] == PNG_MAGIC


def test_empty_and_duplicate_rows(tmp_path):
    d = write_campaign(tmp_path / "empty", rows=[], trajectories=False)
    md = build_report(d).read_text()
    assert "no usable run yet" in md and "no runs" in md
    # a resumed campaign re-appends a run: the last line wins
    redo = dict(ROWS[1], outcome="crashed")
    d = write_campaign(tmp_path / "dup", rows=[ROWS[0], ROWS[1], redo], trajectories=False)
    md = build_report(d).read_text()
    assert "1 repeated run_id line(s)" in md
    assert _table_row(md, "new (Phase 3)", "1000")[7].startswith("1/2")


def test_table_iv1_ratios(tmp_path):
    d = write_campaign(tmp_path, rows=ROWS[:3], trajectories=False)
    table = {"camera": "broadcast", "rows": [
        {"range_m": 10.0, "x_sigma_m": 0.2, "yz_sigma_m": 0.05, "attitude_sigma_deg": 0.5, "valid_fraction": 1.0,
         "paper_x_sigma_m": 0.141, "paper_yz_sigma_m": 0.100, "paper_attitude_sigma_deg": 0.362},
        {"range_m": 286.0, "x_sigma_m": 100.0, "yz_sigma_m": None, "attitude_sigma_deg": 9.0,
         "valid_fraction": 0.9}]}  # no paper_* fields: Table IV-1 is filled in
    (d / "table_iv1.json").write_text("progress line\n" + json.dumps(table) + "\n")
    md = build_report(d).read_text()
    r10 = _table_row(md, "10")
    assert r10[1:4] == ["0.200", "0.141", f"{0.2 / 0.141:.2f}"]
    assert r10[4:7] == ["0.050", "0.100", "0.50"]
    r286 = _table_row(md, "286")
    assert r286[2] == "117.000" and r286[3] == f"{100 / 117:.2f}" and r286[4] == "—" and r286[6] == "—"
    assert f"Table IV-1 at 10 m: ours / paper = x {0.2 / 0.141:.2f}" in md


def test_the_ablation_section_pairs_each_variant_with_its_profile():
    from avrd_bringup.report.sections import _section_ablation
    from avrd_bringup.report.stats import clean_row

    def row(profile, rate, outcome, t, fuel=9.0):  # a results row as the report reads it (clean_row, as build does)
        clean, problem = clean_row({"run_id": f"{profile}-{t}", "profile": profile, "rate_deg_h": rate,
                                    "status": "ok", "outcome": outcome, "sim_time_s": t, "fuel_used_kg": fuel})
        assert clean is not None, problem
        return clean

    rows = [row("modern", 1000.0, "docked", 160.0), row("modern", 1000.0, "docked", 170.0),
            row("modern-rf", 1000.0, "docked", 200.0), row("modern-rf", 1000.0, "docked", 300.0),  # late: not ≤ 280
            row("modern-aids", 1000.0, "crashed", 100.0), row("modern-aids", 1000.0, "docked", 150.0)]
    text = "\n".join(_section_ablation(rows))
    assert "## Ablation" in text
    lines = {ln.split(" | ")[0].strip("| "): ln for ln in text.splitlines() if ln.startswith("| modern")}
    assert "| 2/2 |" in lines["modern (Phase 3 improved)"] and "| 165.0 |" in lines["modern (Phase 3 improved)"]
    assert "| 1/2 | -50 pp | 200.0 |" in lines["modern-rf"] and "sensors.rf.enabled=false" in lines["modern-rf"]
    assert lines["modern-aids"].rstrip(" |").endswith("1")  # one crash
    assert _section_ablation([row("modern", 1000.0, "docked", 160.0)]) == []  # no variant: no section
