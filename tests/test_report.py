"""report.md, its CSV files and figures, from hand-made sweep rows (no replay)."""

from __future__ import annotations

import csv
import json

import numpy as np

from overcooked_po.evaluation.report import (
    CSV_FILES,
    FIGURES,
    view_positions,
    write_figures,
    write_report,
)
from overcooked_po.evaluation.stats import summarize


def _rows() -> list[list]:
    """pred_vs_participant (tracker lp) and model_vs_participant (models a, b) rows: lp is
    the same at every view, model a drops at V3, b equals a plus 0.1."""
    rng = np.random.default_rng(0)
    out = []
    for i in range(8):
        p, base = f"P{i}", float(rng.uniform(0.4, 0.7))
        for v in ("O9", "D4", "V3"):
            drop = 0.2 + 0.02 * i if v == "V3" else 0.0
            out.append([p, "RSMM3", 30, 0, "soups_remaining", "", "No soups", v, "lp", "",
                        "pred_vs_participant", base, "", ""])
            for m, extra in (("a", 0.0), ("b", 0.1)):
                out.append([p, "RSMM3", 30, 0, "soups_remaining", "", "No soups", v, "lp", m,
                            "model_vs_participant", base - drop + extra, "No soups", ""])
        out.append([p, "RSMM3", 30, 0, "soups_remaining", "", "No soups", "", "", "",
                    "participant_vs_true", 1.0, "", "No soups"])
    return out


def test_report_opens_with_the_data_source_and_uses_paired_tests(tmp_path):
    study = tmp_path / "study"
    study.mkdir()
    (study / "study.json").write_text(json.dumps({
        "simulator": "overcooked_po.data.simulate", "version": "9",
        "settings": {"robot": "greedy", "robot_view": "O9", "user_view": "D4", "seed": 3},
        "population": "HumanPopulation(seed=3)"}))
    s = summarize(_rows())
    figures = write_figures(s, tmp_path)
    report = write_report(s, tmp_path, figures, study=str(study),
                          settings={"user_view": "D4"}).read_text()
    lines = report.splitlines()
    assert lines[2] == "## Data"
    assert "simulated by this package" in report and "robot `greedy`" in report
    assert "HumanPopulation(seed=3)" in report and "Observation model: `paper`" in report
    assert len(lines) < 200
    tables = [ln for ln in lines if ln.startswith("| ") and lines[lines.index(ln) + 1]
              .startswith("|---")]
    assert len(tables) == len(set(tables))  # no table twice
    # lp never changes with the view: not testable, never "p = 1.000"
    lp_rows = [ln for ln in lines if ln.startswith("| pred (lp) vs participant |")]
    assert lp_rows and all("not testable" in ln for ln in lp_rows)
    assert "1.000" not in "".join(lp_rows)
    # model a drops at V3 in every participant: significant after Holm
    v3 = next(ln for ln in lines if ln.startswith("| model a vs participant | V3 |"))
    cells = [c.strip() for c in v3.split("|")]
    assert cells[5].startswith("-0.2") and float(cells[7].lstrip("<")) < 0.05
    assert "as in the paper" in report.lower() and "ttest_ind" in report
    for name in CSV_FILES:
        with open(tmp_path / name, newline="") as f:
            assert len(list(csv.reader(f))) > 1, name
    with open(tmp_path / "tests_paired.csv", newline="") as f:
        paired = list(csv.DictReader(f))
    deg = [r for r in paired if r["condition_or_view"] == "pred (lp) vs participant"]
    assert deg and all(r["degenerate"] == "1" and r["p_t"] == "" for r in deg)
    for name in FIGURES:
        assert (tmp_path / name).stat().st_size > 5000


def test_data_source_without_a_manifest_and_for_imported_logs(tmp_path):
    from overcooked_po.evaluation.report import data_source

    assert "recorded episodes" in data_source(str(tmp_path))
    (tmp_path / "import.json").write_text(json.dumps({"source": "logs.zip"}))
    assert data_source(str(tmp_path)).startswith("imported from `logs.zip`")


def test_views_are_grouped_by_shape_and_ordered_by_radius():
    order, x = view_positions(["V3", "O9", "D4", "O4", "full", "D9", "V6", "D4+los"])
    assert order == ["full", "O4", "O9", "D4", "D4+los", "D9", "V3", "V6"]
    # a one-slot gap between shape groups
    assert list(x) == [0, 2, 3, 5, 6, 7, 9, 10]
