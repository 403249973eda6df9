"""scripts/rl_baselines.py: the partial-observability table's comparisons, on hand-built
returns."""

from __future__ import annotations

import importlib.util
import json
import os
import sys
from pathlib import Path

import pytest

pytest.importorskip("jax")
pytest.importorskip("flax")

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("rl_baselines", ROOT / "scripts" /
                                                  "rl_baselines.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["rl_baselines"] = module
    spec.loader.exec_module(module)
    return module


def test_po_tests_name_only_the_differences_that_survive_holm():
    rl = _script()
    same = [10.0, 12.0, 11.0]
    po = {(v, m, p): {"self_play": list(same)} for v in ("full", "V3") for m in ("paper",)
          for p in ("ff", "ff-belief")}
    po["V3", "paper", "ff"] = {"self_play": [0.0, 0.5, 1.0]}  # V3 costs the feed-forward policy
    lines = rl.po_tests(po)
    views, policies, caveat = lines
    # Welch's t on (10, 12, 11) against (0, 0.5, 1): p about 0.003, Holm over 2 comparisons
    assert views.startswith("- Views compared (2 comparisons, Welch's t over 3 seeds, Holm): "
                            "V3 vs full, paper, feed-forward (-10.5, Holm p = 0.0")
    assert "feed-forward + belief" not in views  # no difference there: not named
    assert "feed-forward + belief vs feed-forward, V3 paper (+10.5" in policies
    assert "no equivalence is claimed" in caveat
    assert rl._p_below(0.0497) == "0.0497" and rl._p_below(0.027) == "0.027"
    flat = {k: {"self_play": list(same)} for k in po}
    assert "none differs significantly" in rl.po_tests(flat)[0]


def test_views_that_see_the_same_cells_are_named_with_their_identical_rows():
    rl = _script()
    # on cramped_room (5 x 4 cells) D4 and D6 see the same cells from every pose; V3 does not
    assert rl._same_views("cramped_room", ["full", "D6", "D4", "V3"]) == [["D6", "D4"]]
    po = {(v, m, "ff"): {"self_play": [1.0, 2.0]} for v in ("full", "D6", "D4")
          for m in ("paper", "strict")}
    text = rl._same_observations(po)[0]
    assert "the views D6 and D4 see the same cells" in text and "end identical" in text
    po["full", "strict", "ff"] = {"self_play": [3.0, 2.0]}
    assert "yet end differently" in rl._same_observations(po)[0]


def test_ppo_bc_comparison_averages_both_seats_and_names_holm_survivors():
    rl = _script()
    flat = [10.0, 11.0, 12.0]
    cls = {k: {"bc_human": list(flat), "bc_human_seat1": list(flat),
               "ppo_bc": {"bc_human": list(flat), "bc_human_seat1": list(flat)}}
           for k in ("cramped_room", "coordination_ring")}
    # PPO_BC well ahead on cramped_room in both seats; on coordination_ring ahead in seat 0
    # only and behind by as much in seat 1, which the mean over both seats cancels
    cls["cramped_room"]["ppo_bc"] = {"bc_human": [30.0, 31.0, 32.0],
                                     "bc_human_seat1": [30.0, 31.0, 32.0]}
    cls["coordination_ring"]["ppo_bc"] = {"bc_human": [40.0, 41.0, 42.0],
                                          "bc_human_seat1": [-20.0, -19.0, -18.0]}
    first, caveat = rl.beside_bc(cls)
    # Welch's t on (30, 31, 32) against (10, 11, 12): p about 1e-4, Holm over 2 kitchens
    assert first.startswith("- Beside `bc-human` (both seats), PPO_BC against self-play PPO "
                            "(2 kitchens, Welch's t over seeds, Holm): higher on cramped_room "
                            "(+20.0, Holm p = 0.")
    assert "coordination_ring" not in first and "lower on" not in first
    assert "training partner" in caveat
    cls["cramped_room"]["ppo_bc"] = {"bc_human": [0.0, 0.5, 1.0],
                                     "bc_human_seat1": [0.0, 0.5, 1.0]}
    assert "higher on none, lower on cramped_room (-10.5" in rl.beside_bc(cls)[0]
    # the same comparison beside the held-out proxy reads the proxy's returns
    for r in cls.values():
        r["proxy"], r["proxy_seat1"] = r.pop("bc_human"), r.pop("bc_human_seat1")
        b = r["ppo_bc"]
        b["proxy"], b["proxy_seat1"] = b.pop("bc_human"), b.pop("bc_human_seat1")
    first, caveat = rl.beside_bc(cls, "proxy")
    assert first.startswith("- Beside the held-out human proxy (both seats)")
    assert "lower on cramped_room (-10.5" in first and "no equivalence test" in caveat


def test_po_cells_count_the_seeds_that_cook():
    rl = _script()
    # half a soup per episode counts as cooking: 10 points on a classic kitchen (a soup is
    # 20), 0.5 in the study's (a soup is 1)
    assert rl._cooks([0.0, 9.9, 10.0, 95.0], "cramped_room").endswith("(2/4)")
    assert rl._cooks([0.0, 9.9, 10.0, 95.0], "cramped_room").startswith("28.7 ± ")
    assert rl._cooks([0.0, 0.49, 0.5, 2.5], "RSMM3").endswith("(2/4)")


def test_study_kitchen_cells_train_under_the_study_rules(tmp_path):
    """The study kitchen's table trains on its own rules (no 2019 override) and 930-tick
    rounds, and the page names the study kitchens left untrained."""
    rl = _script()
    seen = []
    rl._train = lambda cfg, folder, seeds, train=True: seen.append(cfg) or [
        {"final_return": 1.0, "steps_per_second": 1.0, "seed": s} for s in seeds]
    args = rl.argparse.Namespace(po_steps=1000, full=False, views=list(rl.PO_VIEWS),
                                 models=list(rl.PO_MODELS), policies=list(rl.POLICY_NAMES),
                                 num_envs=8, num_steps=16, shaping_steps=None,
                                 no_train=False, train_only=False, runs=Path("unused"),
                                 results={}, results_file=tmp_path / "results.json",
                                 out=Path("docs/rl_baselines.md"))
    po = rl.partial_observability(args, [0], "RSMM3")
    assert seen and all(not cfg.old_dynamics and cfg.horizon is None for cfg in seen)
    assert rl.jax_ppo.make_env(seen[0]).horizon == 930
    section = "\n".join(rl._po_section(po, "RSMM3", args))
    assert "(RSMM3, study rules)" in section and "half a soup per episode, 0.5 points" in section
    assert "at most 5 soups, 5 points a round" in section  # its stock: 15 ingredients
    assert rl.ceiling("cramped_room") == ""  # dispensers never run out
    assert [cfg.layout for cfg in seen] == ["RSMM3"] * len(rl.PO_MORE["RSMM3"]["cells"])


def _summaries(cfg, seeds) -> list[dict]:
    """What ``_train`` returns for a finished run, the return made up from the view."""
    return [{"final_return": 40.0 + 10 * s - 5 * (cfg.view != "full"), "seed": s,
             "steps_per_second": 1000.0, "steps_per_cpu_second": 900.0,
             "load_average": [1.0, 1.0, 1.0]} for s in seeds]


def _evaluation(args, folder, seeds) -> dict:
    n = len(seeds)
    return {"self_play": [100.0 + s for s in seeds], "cross_play": [90.0] * n,
            "bc_human": [50.0] * n, "bc_human_seat1": [51.0] * n, "proxy": [40.0] * n,
            "proxy_seat1": [41.0] * n, "greedy": [120.0] * n,
            "matrix": [[100.0] * (n + len(_script().PARTNERS))] * n}


def _tables(tmp_path, rl, monkeypatch, *extra: str) -> list[str]:
    """A regeneration of cramped_room's classic row and four cells of its
    partial-observability table, training faked."""
    argv = ["--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "docs" / "rl.md"),
            "--kitchens", "cramped_room", "--seeds", "0", "1", "--po-seeds", "0", "1",
            "--po-kitchens", "cramped_room", "--views", "full", "V3", "--models", "paper",
            "--policies", "ff", "ff-belief", *extra]
    monkeypatch.setattr(rl, "_curve", lambda folder: ([4096, 8192], [None, 20.0]))
    return argv


def test_the_page_is_rewritten_from_its_results_file_alone(tmp_path, monkeypatch, capsys):
    """Every run's settings, summaries and evaluation go into the results file beside the
    page; ``--no-train`` with no runs folder at all writes the same page and figures from the
    file, training and evaluating nothing, on any machine; a recorded run asked for with other
    settings stops the script unless ``--replace``."""
    rl = _script()
    trained = []
    monkeypatch.setattr(rl, "_train", lambda cfg, folder, seeds, train=True: trained.append(
        folder.name) or _summaries(cfg, seeds))
    monkeypatch.setattr(rl, "_evaluate_classic", _evaluation)
    argv = _tables(tmp_path, rl, monkeypatch)
    assert rl.main(argv) == 0
    page = (tmp_path / "docs" / "rl.md").read_text()
    results = json.loads((tmp_path / "docs" / "rl" / "results.json").read_text())
    assert sorted(trained) == sorted(results["runs"]) == [
        "classic_cramped_room", "po_V3_paper_ff", "po_V3_paper_ff-belief",
        "po_full_paper_ff", "po_full_paper_ff-belief", "ppo_bc_cramped_room"]
    run = results["runs"]["po_V3_paper_ff"]
    assert run["seeds"] == [0, 1] and run["config"]["view"] == "V3"
    assert "seed" not in run["config"] and run["config"]["obs_type"] == "grid"
    assert run["trained_on"]["cpus"] == os.cpu_count()  # the page names the machine trained on
    assert results["runs"]["classic_cramped_room"]["episodes"] == 16
    assert results["runs"]["classic_cramped_room"]["curves"] == [[[4096, 8192], [None, 20.0]]] * 2
    assert "| V3 | paper | 40.0 ± 63.5 (2/2) | 40.0 ± 63.5 (2/2) |" in page  # 35 and 45
    assert "| cramped_room | 100.5 ± 6.4 | 90.0 ± 0.0 | 120.0 ± 0.0 | 50.0 ± 0.0 |" in page
    assert "](rl/po.png)" in page and "`rl/results.json`" in page
    assert "--runs" not in page and "--out" not in page  # the page names what makes it
    figures = {p.name: p.read_bytes() for p in (tmp_path / "docs" / "rl").glob("*.png")}
    assert sorted(figures) == ["crossplay.png", "curves.png", "po.png"]

    def refuse(*a, **k):
        raise AssertionError("nothing is to be trained or evaluated")

    monkeypatch.setattr(rl, "_train", refuse)
    monkeypatch.setattr(rl, "_evaluate_classic", refuse)
    monkeypatch.setattr(rl.platform, "python_version", lambda: "3.99.0")  # another machine:
    monkeypatch.setattr(rl.os, "cpu_count", lambda: 64)  # the page names the one trained on
    (tmp_path / "docs" / "rl.md").unlink()
    for png in (tmp_path / "docs" / "rl").glob("*.png"):
        png.unlink()
    assert rl.main([*argv, "--no-train"]) == 0
    assert (tmp_path / "docs" / "rl.md").read_text() == page
    assert {p.name for p in (tmp_path / "docs" / "rl").glob("*.png")} == set(figures)
    assert not any((tmp_path / "runs").iterdir())  # no run was ever written there
    # other settings (another budget) stop the script before any training, naming the run
    # and what changed: the recorded run is not lost to a trial with other settings
    before = (tmp_path / "docs" / "rl" / "results.json").read_bytes()
    with pytest.raises(SystemExit) as stop:
        rl.main([*argv, "--po-steps", "1000", "--only", "po"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "run 'po_full_paper_ff' is recorded in" in err and "steps 500000 -> 1000" in err
    assert "pass --replace" in err
    assert (tmp_path / "docs" / "rl" / "results.json").read_bytes() == before
    assert (tmp_path / "docs" / "rl.md").read_text() == page
    # with --replace, those runs train anew and their entries are replaced
    monkeypatch.setattr(rl, "_train", lambda cfg, folder, seeds, train=True: trained.append(
        folder.name) or _summaries(cfg, seeds))
    trained.clear()
    assert rl.main([*argv, "--po-steps", "1000", "--only", "po", "--replace"]) == 0
    assert sorted(trained) == ["po_V3_paper_ff", "po_V3_paper_ff-belief", "po_full_paper_ff",
                               "po_full_paper_ff-belief"]
    runs = json.loads((tmp_path / "docs" / "rl" / "results.json").read_text())["runs"]
    assert runs["po_V3_paper_ff"]["config"]["steps"] == 1000
    assert runs["classic_cramped_room"] == results["runs"]["classic_cramped_room"]
    # --no-train of settings no run has: nothing to write, the page left as it was
    monkeypatch.setattr(rl, "_train", lambda cfg, folder, seeds, train=True: None)
    page = (tmp_path / "docs" / "rl.md").read_text()
    with pytest.raises(SystemExit) as stop:
        rl.main([*argv, "--no-train", "--po-steps", "2000", "--only", "po", "--replace"])
    assert stop.value.code == 2
    assert "nothing to write: no run asked for is in" in capsys.readouterr().err
    assert (tmp_path / "docs" / "rl.md").read_text() == page


def test_a_regeneration_cut_off_keeps_every_run_it_finished(tmp_path, monkeypatch):
    """Each run is recorded as soon as it is evaluated: a regeneration that dies in the
    second run's evaluation leaves the first in the results file, and the next one trains
    and evaluates only what is missing."""
    rl = _script()
    trained, evaluated = [], []
    monkeypatch.setattr(rl, "_train", lambda cfg, folder, seeds, train=True: trained.append(
        folder.name) or _summaries(cfg, seeds))

    def dies_on_ppo_bc(args, folder, seeds):
        if folder.name.startswith("ppo_bc"):
            raise KeyboardInterrupt
        evaluated.append(folder.name)
        return _evaluation(args, folder, seeds)

    monkeypatch.setattr(rl, "_evaluate_classic", dies_on_ppo_bc)
    argv = _tables(tmp_path, rl, monkeypatch, "--only", "classic")
    with pytest.raises(KeyboardInterrupt):
        rl.main(argv)
    path = tmp_path / "docs" / "rl" / "results.json"
    assert list(json.loads(path.read_text())["runs"]) == ["classic_cramped_room"]
    assert not (tmp_path / "docs" / "rl.md").exists()
    assert not list((tmp_path / "docs" / "rl").glob(".*"))  # no lock or temporary file left
    trained.clear()
    evaluated.clear()
    monkeypatch.setattr(rl, "_evaluate_classic", lambda args, folder, seeds: evaluated.append(
        folder.name) or _evaluation(args, folder, seeds))
    assert rl.main(argv) == 0
    assert trained == evaluated == ["ppo_bc_cramped_room"]
    assert sorted(json.loads(path.read_text())["runs"]) == ["classic_cramped_room",
                                                            "ppo_bc_cramped_room"]


@pytest.mark.parametrize("text, why", [
    ("{not json", "not JSON"),
    ('{"format": 2, "runs": {}}', "is not a results file of format 1"),
    ('{"format": 1, "runs": {"po_full_paper_ff": {"config": {"lr2": 1}, "seeds": [0], '
     '"summaries": []}}}', "run 'po_full_paper_ff' has settings that are not a run's"),
    ('{"format": 1, "runs": {"po_full_paper_ff": {"config": {"policy": "lstm"}, "seeds": [0], '
     '"summaries": []}}}', "policy 'lstm' is invalid"),
    ('{"format": 1, "runs": {"po_full_paper_ff": {"config": {}, "seeds": [0, 1], '
     '"summaries": [{}]}}}', "one summary object per seed in 'summaries'; got seeds [0, 1] "
     "and 1 summaries"),
    ('{"format": 1, "runs": {"po_full_paper_ff": {"config": {}, "seeds": "0", '
     '"summaries": 5}}}', "got seeds '0' and summaries 5"),
    ('{"format": 1, "runs": {"classic_cramped_room": {"config": {}, "seeds": [0], '
     '"summaries": [{}], "evaluation": {"self_play": [1]}}}}',
     "has an 'evaluation' without ['bc_human', 'bc_human_seat1', 'cross_play', 'greedy', "),
    ('{"format": 1, "runs": {"po_full_paper_ff": {"seeds": [0]}}}', "each run with its"),
    ("[1, 2]", "is not a results file"),
])
def test_a_results_file_that_is_not_one_is_refused_by_name(tmp_path, monkeypatch, capsys,
                                                           text, why):
    """A damaged results file stops the script before any work, naming the file and what
    to do; the file is left as it was and no page is written."""
    rl = _script()
    monkeypatch.setattr(rl, "_train", lambda *a, **k: pytest.fail("trained"))
    path = tmp_path / "docs" / "rl" / "results.json"
    path.parent.mkdir(parents=True)
    path.write_text(text)
    with pytest.raises(SystemExit) as stop:
        rl.main(_tables(tmp_path, rl, monkeypatch))
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"results file {str(path)!r}" in err and why in err and "git checkout" in err
    assert path.read_text() == text and not (tmp_path / "docs" / "rl.md").exists()


def test_the_page_must_be_markdown(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        _script().main(["--out", str(tmp_path / "page.txt"), "--no-train"])
    assert stop.value.code == 2
    assert f"--out {str(tmp_path / 'page.txt')!r} must name a markdown page (.md)" in \
        capsys.readouterr().err
    (tmp_path / "page").write_text("a file where the page's figures would go")
    with pytest.raises(SystemExit) as stop:
        _script().main(["--out", str(tmp_path / "page.md"), "--no-train"])
    assert stop.value.code == 2
    assert f"in {str(tmp_path / 'page')!r}, which is a file" in capsys.readouterr().err


@pytest.mark.slow
def test_a_real_regeneration_is_rewritten_from_its_results_file(tmp_path):
    """Short real runs (training and evaluation): the page written from the results file
    alone, after the runs folder is gone, is the page the training wrote, byte for byte."""
    rl = _script()
    out = tmp_path / "docs" / "rl.md"
    argv = ["--runs", str(tmp_path / "runs"), "--out", str(out), "--kitchens", "cramped_room",
            "--seeds", "0", "--steps", "4096", "--episodes", "1", "--po-seeds", "0",
            "--po-steps", "4096", "--po-kitchens", "cramped_room", "--views", "V3",
            "--models", "strict", "--policies", "ff", "--num-envs", "8", "--num-steps", "16"]
    assert rl.main(argv) == 0
    page, results = out.read_text(), (out.parent / "rl" / "results.json").read_bytes()
    assert "| V3 | strict |" in page and "| cramped_room |" in page
    import shutil

    shutil.rmtree(tmp_path / "runs")
    out.unlink()
    assert rl.main([*argv, "--no-train"]) == 0
    assert out.read_text() == page
    assert (out.parent / "rl" / "results.json").read_bytes() == results


def _cells_of(page: str) -> dict[tuple[str, str, str, str], str]:
    """Every cell of the page's markdown tables by (section heading, row, column header),
    the row named by its first cell (and its second where that column is the model)."""
    cells, heading, header = {}, "", None
    for line in page.splitlines():
        if line.startswith("#"):
            heading, header = line.lstrip("# "), None
        elif not line.startswith("|"):
            header = None
        elif header is None:
            header = [c.strip() for c in line.strip("|").split("|")]
        elif not line.startswith("|---"):
            row = [c.strip() for c in line.strip("|").split("|")]
            keys = 2 if header[1] == "model" else 1
            name = " ".join(row[:keys])
            for column, value in zip(header[keys:], row[keys:], strict=True):
                cells[heading, name, column] = value
    return cells


def test_every_number_of_the_results_file_is_the_one_the_page_shows(tmp_path):
    """The page written from the committed results file alone (``--no-train``) shows, in
    every table cell it fills, what the committed ``docs/rl_baselines.md`` shows there: the
    recorded runs are the page's runs. It fills at least the classic kitchens' tables, the
    cross-play matrix and cramped_room's partial-observability table."""
    import shutil

    (tmp_path / "rl_baselines").mkdir()
    shutil.copy(ROOT / "docs" / "rl_baselines" / "results.json", tmp_path / "rl_baselines")
    out = tmp_path / "rl_baselines.md"
    assert _script().main(["--no-train", "--runs", str(tmp_path / "runs"), "--out",
                           str(out)]) == 0
    written = {k: v for k, v in _cells_of(out.read_text()).items() if v != "-"}
    committed = _cells_of((ROOT / "docs" / "rl_baselines.md").read_text())
    assert {k: committed.get(k) for k in written} == written
    sections = {k[0] for k in written}
    assert {"The classic kitchens (2019 rules)", "PPO beside bc-human (PPO_BC)",
            "Beside the held-out human proxy", "Cross-play on cramped_room",
            "What partial observability costs (cramped_room, 2019 rules)"} <= sections
    po = [k for k in committed if k[0].endswith("(cramped_room, 2019 rules)")]
    assert len(po) == 24 and all(k in written for k in po)
