"""scripts/belief_benchmark.py: the one command behind docs/belief_benchmark.md."""

from __future__ import annotations

import csv
import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from overcooked_po.evaluation.stats import summarize

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "belief_benchmark.py"


def _script():
    spec = importlib.util.spec_from_file_location("belief_benchmark", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rows(scores: dict[str, dict[str, dict[str, float]]]) -> list[list]:
    """model_vs_participant rows: ``scores[model][view][participant]``."""
    return [[p, "RSMM3", 30, 0, "soups_remaining", "", "No soups", v, m, m,
             "model_vs_participant", x, "No soups", ""]
            for m, by_view in scores.items() for v, by_p in by_view.items()
            for p, x in by_p.items()]


@pytest.mark.slow
def test_smallest_significant_difference_is_the_smallest_of_the_significant_ones():
    bench = _script()
    base = {f"P{i}": 0.3 + 0.03 * i for i in range(12)}

    def plus(d: float, jitter: float = 0.004) -> dict[str, float]:
        return {p: x + d + jitter * (i % 3) for i, (p, x) in enumerate(base.items())}

    views = ("O9", "V3")
    s = summarize(_rows({
        "a": {v: dict(base) for v in views},
        "b": {v: plus(0.1) for v in views},  # a steady 0.1 above a
        "c": {v: plus(0.3) for v in views},  # 0.3 above a, 0.2 above b
        # 0.02 above a on average, but far up and down: differs significantly only from c
        "d": {v: {p: x + (0.32 if i % 2 else -0.28) for i, (p, x) in enumerate(base.items())}
              for v in views},
    }))
    view, t = bench.smallest_significant(s.paired_model_tests)
    assert {t.a, t.b} == {"a", "b"} and abs(t.diff) == pytest.approx(0.104, abs=1e-3)
    assert t.significant and t.lo <= t.diff <= t.hi
    lines = bench.separation(s)
    line = next(ln for ln in lines if ln.startswith("Smallest significant difference between "
                                                    "models"))
    assert "`b` vs `a`" in line and "+0.104" in line and "Holm-adjusted p" in line
    # every model is flat across views: nothing significant there, and said so
    assert "Smallest significant difference between views: none." in lines
    assert bench.smallest_significant([]) is None


@pytest.mark.slow
def test_quick_run_writes_the_document_for_every_population(tmp_path):
    doc = tmp_path / "docs" / "bench.md"
    run = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--out", str(tmp_path / "work"), "--doc",
         str(doc), "--workers", "1"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    text = doc.read_text()
    assert "--quick" in text and re.search(r"\d+ s wall time", text)
    assert "load average" in text and "on simulated participants" in text
    runs = [("lp-noisy", "paper"), ("lp-noisy", "strict"), ("actr-store", "strict"),
            ("interference", "strict")]
    for pop, obs in runs:
        label = f"{pop}-{obs}"
        assert f"## Population `{pop}`, observation model `{obs}`" in text
        figure = tmp_path / "docs" / "bench" / f"{label}.png"
        assert figure.stat().st_size > 20_000
        assert f"](bench/{label}.png)" in text
        with open(tmp_path / "docs" / "bench" / label / "tests_paired.csv") as f:
            assert len(f.readlines()) > 1
        with open(tmp_path / "docs" / "bench" / label / "probes.csv") as f:
            assert f.readline().startswith("participant,layout,tick,sa_index")
        manifest = json.loads((tmp_path / "work" / f"study-{label}" / "study.json").read_text())
        assert manifest["settings"]["n_participants"] == 3
        assert manifest["settings"]["population"] == pop
        assert manifest["settings"].get("observation", "paper") == obs
    head = text[text.index("## Headline"):text.index("## Population")]
    # per population under strict at V3: every model, the base rate and the ceiling
    assert "**informative probes** under `strict` at V3" in head
    for name in ("`paper-lp`", "`lp`", "`bayes`", "`btom`", "`base-rate`", "`ceiling`",
                 "`random`"):
        assert re.search(rf"^\| {re.escape(name)} \| \d\.\d{{3}} \[", head, re.M), name
    assert "Holds in every population" in head and "Not above `base-rate`" in head
    # btom against its prior lp, per strict population, with the false-belief play beside it
    reading = head[head.index("Reading actions (`btom`"):]
    assert len(re.findall(r"^- `[a-z-]+`: `btom` - `lp` = [+-]\d\.\d{3} \[95% CI", reading,
                          re.M)) == 3
    assert "acted on a false belief for" in reading
    strict = text[text.index("## Population `lp-noisy`, observation model `strict`"):]
    assert "simulated by this package" in strict and "playing under observation model `strict`" \
        in strict
    # the fitted memory is scored on held-out participants, its split written beside the doc
    assert "lp-memory-fit" in strict and "3-fold by participant" in strict
    fit = json.loads((tmp_path / "docs" / "bench" / "lp-noisy-strict" / "fit.json").read_text())
    assert sorted(p for f in fit["folds"] for p in f["held_out"]) == ["P1", "P2", "P3"]
    # the mixed model is fitted over every view, O9 (narrowing 0) to V3 (narrowing 1)
    assert "Answer-level mixed model over every view" in strict
    with open(tmp_path / "docs" / "bench" / "lp-noisy-strict" / "mixed_model.csv") as f:
        mixed = list(csv.DictReader(f))
    assert {(r["view_a"], r["view_b"]) for r in mixed} == {("O9", "V3")}
    # no "no drop" claim without its equivalence test
    assert "no drop" not in text and "(TOST, Holm p < 0.05)" in strict
    # rows: one per robot view of the quick run, a column per tracker
    assert re.search(r"^\| V3 \| \d\.\d{3} \[", text, re.M)
