"""The belief benchmark: every tracker and ``pred`` model with the controls and the ceiling, by
robot view, for every population of simulated participants (:mod:`agents.populations`) under
the strict observation model, and for the default population under the paper's too
(docs/rules.md#observation-models), written to ``docs/belief_benchmark.md``.

One command does everything: for ``lp-noisy`` under ``paper`` it scores the built-in synthetic
study; for every other run it first simulates the same protocol (same settings and seed) with
that population, the participants themselves playing under that observation model, into
``OUT/study-<population>-<observation>`` (kept and reused while its settings match), then
scores it under that model too. The scoring, controls, means, bootstrap intervals, paired
and equivalence tests and informative-probe marks are evaluate.py's
(:func:`overcooked_po.evaluation.run_sweep`, :func:`overcooked_po.evaluation.summarize`,
:mod:`overcooked_po.evaluation.probes`); its detail CSVs go beside the document.

    python scripts/belief_benchmark.py                  # the full benchmark into docs/
    python scripts/belief_benchmark.py --quick --out /tmp/bb --doc /tmp/bb/benchmark.md

``--quick`` (a short simulated study of 3 participants under each observation model, robot
views O9, D4 and V3) is for tests: well under a minute.
"""

from __future__ import annotations

import argparse
import datetime
import io
import math
import os
import shlex
import sys
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from overcooked_po.core.errors import OvercookedPOError  # noqa: E402
from overcooked_po.data import load_study  # noqa: E402
from overcooked_po.data.simulate import (  # noqa: E402
    DEFAULT_CREATED,
    DEFAULT_SETTINGS,
    MANIFEST,
    default_study,
    play_summary,
    simulate_study,
)
from overcooked_po.evaluation import SweepConfig, run_sweep, summarize  # noqa: E402
from overcooked_po.evaluation.fit import FitResult, fit_study, report_lines  # noqa: E402
from overcooked_po.evaluation.output import write_atomic  # noqa: E402
from overcooked_po.evaluation.probes import (  # noqa: E402
    PROBES_CSV,
    informative_rows,
    probe_marks,
    write_probes,
)
from overcooked_po.evaluation.report import (  # noqa: E402
    MIXED_CSV,
    base_rate_flag,
    data_source,
    mixed_lines,
    view_differences_figure,
    write_csvs,
)
from overcooked_po.evaluation.stats import (  # noqa: E402
    EQUIVALENCE_MARGIN,
    PairedTest,
    Stat,
    Summary,
)
from overcooked_po.sa.memory import MEMORY_MODEL  # noqa: E402
from overcooked_po.visibility import PAPER_ROBOT_VIEWS, View  # noqa: E402

#: The runs, ``(population, observation model)``: every population under ``strict``, the
#: default one under ``paper`` too.
RUNS = (("lp-noisy", "paper"), ("lp-noisy", "strict"), ("actr-store", "strict"),
        ("interference", "strict"))
#: The robot views of the benchmark (``--views`` for others): the reference, a mid-size
#: view and the paper's narrowest.
VIEWS = ("O9", "D4", "V3")
#: Trackers, each also a ``pred`` model (its pred belief answered by its rules; ``btom``: lp
#: with the evidence of the participant's steps); then ``lp``'s pred seen through a human
#: memory with default parameters. The memory's fitted variant, ``lp-memory-fit``, is scored
#: on held-out participants only.
MODELS = ("paper-lp", "lp", "bayes", "btom", MEMORY_MODEL)
#: Folds of the fit, by participant (``--quick``: one participant per fold).
FOLDS = 5
#: ``--quick``: a short study of its own under each observation model (the first question
#: pause only, at tick 300), three views.
QUICK_SETTINGS = {"n_participants": 3, "layouts": ["RSMM3", "RSMM4"], "horizon": 310}
QUICK_VIEWS = ("O9", "D4", "V3")
DOC = ROOT / "docs" / "belief_benchmark.md"
OUT = ROOT / "results" / "belief_benchmark"


def _f(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:.3f}"


def _ci(s: Stat) -> str:
    return "n/a" if math.isnan(s.mean) else f"{s.mean:.3f} [{s.lo:.3f}, {s.hi:.3f}]"


def _p(x: float) -> str:
    return "n/a" if math.isnan(x) else ("<0.001" if x < 0.001 else f"{x:.3f}")


def _p_eq(x: float) -> str:
    """``= 0.012`` or ``< 0.001``."""
    text = _p(x)
    return text.replace("<", "< ") if text.startswith("<") else f"= {text}"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|---|" + "---:|" * (len(header) - 1)]
    return out + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


# -- the studies -------------------------------------------------------------------------------


def _settings(population: str, observation: str, quick: bool) -> dict[str, Any]:
    """The built-in study's settings (``--quick``: with :data:`QUICK_SETTINGS`) with
    ``population`` under ``observation``, as the simulator's manifest writes them."""
    settings = dict(DEFAULT_SETTINGS, **(QUICK_SETTINGS if quick else {}))
    settings["population"] = population
    if observation != "paper":
        settings["observation"] = observation
    return settings


def _matches(folder: Path, settings: dict[str, Any]) -> bool:
    """Whether ``folder`` holds a complete study simulated with ``settings``."""
    import json

    from overcooked_po import __version__

    try:
        manifest = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    return (manifest.get("version") == __version__ and manifest.get("settings") == settings
            and all((folder / f).is_file() for f in manifest.get("files", ())))


def study_folder(population: str, observation: str, quick: bool, out: Path, workers: int
                 ) -> tuple[Path, bool]:
    """The study of one run: the built-in one for ``lp-noisy`` under ``paper``, else the
    same protocol (same settings and seed) simulated with ``population`` playing under
    ``observation``, into ``out/study-<population>-<observation>`` (reused while its settings
    match); with ``quick``, a short study for each. Also whether it was simulated now."""
    if (population, observation) == RUNS[0] and not quick:
        return default_study(workers=workers, progress=False), False
    settings = _settings(population, observation, quick)
    folder = out / f"study-{population}-{observation}"
    if _matches(folder, settings):
        return folder, False
    kwargs = {k: settings[k] for k in ("robot", "robot_view", "user_view", "horizon",
                                       "population", "probes")}
    simulate_study(settings["n_participants"], settings["layouts"], settings["seed"], folder,
                   workers=workers, progress=False, created=DEFAULT_CREATED, overwrite=True,
                   observation=observation, **kwargs)
    return folder, True


# -- scoring ------------------------------------------------------------------------------------


def score(study_path: Path, observation: str, views: Sequence[str], models: Sequence[str],
          out: Path, details: Path, workers: int, seed: int, folds: int
          ) -> tuple[Summary, FitResult, float]:
    """evaluate's sweep of one study under one observation model (its parts in ``out``), its
    fit of ``lp-memory`` (``folds``-fold by participant; the held-out rows join the sweep's as
    ``lp-memory-fit``; ``fit.json`` into ``details``) and the summary of both; seconds."""
    study = load_study(study_path, verify=False)
    start = time.perf_counter()
    config = SweepConfig(tuple(models), tuple(views), observation=observation)
    result = run_sweep(study, config, out, workers, progress=False)
    if result.failed:
        raise SystemExit(f"{len(result.failed)} participant-rounds of {study_path} failed: "
                         + "; ".join(str(p) for t in result.failed for p in t.problems))
    fit, held_out = fit_study(study, config, MEMORY_MODEL, details, folds, seed, workers,
                              simulated=True)
    rows = result.rows + held_out
    summary = summarize(rows, seed)
    marks = probe_marks(study)
    write_probes(marks, study, details / PROBES_CSV)
    summary.probe_reasons = dict(Counter(marks.values()))
    kept = informative_rows(rows, marks)
    if kept:
        summary.informative = summarize(kept, seed)
    return summary, fit, time.perf_counter() - start


# -- what the document says ------------------------------------------------------------------


def _model_tests(s: Summary) -> list[tuple[str, PairedTest]]:
    """Belief model against belief model at one view (Holm across the views of the pair);
    not the controls."""
    return [(v, t) for v, t in s.paired_model_tests
            if t.a in s.belief_models and t.b in s.belief_models]


def _view_tests(s: Summary, model: str) -> list[PairedTest]:
    """A model's reference view against each reduced view (Holm across the reduced views)."""
    return [t for label, t in s.paired_view_tests if label == f"model {model} vs participant"]


def smallest_significant(tests: Sequence[tuple[str, PairedTest]]) -> tuple[str, PairedTest] | None:
    """The significant test (Holm-adjusted paired t p < 0.05) with the smallest absolute
    difference, with its label."""
    sig = [(k, t) for k, t in tests if t.significant]
    return min(sig, key=lambda kt: abs(kt[1].diff)) if sig else None


def _difference(t: PairedTest) -> str:
    return (f"{t.b} - {t.a} = {t.diff:+.3f} [95% CI {t.lo:+.3f}, {t.hi:+.3f}], dz = "
            f"{t.dz:.2f}, Holm-adjusted p {_p_eq(t.p_t_holm)} (paired t, n = {t.n})")


def view_effects(s: Summary) -> list[str]:
    """A table: per model, its model agreement at the reference view, its lowest reduced view with
    the paired difference there, and how many reduced views are significantly lower or
    higher (paired t, Holm across the reduced views) or not testable."""
    ref = s.reference
    rows = []
    for m in s.belief_models:
        tests = _view_tests(s, m)
        lowest = min(tests, key=lambda t: t.mean_b, default=None)
        rows.append([
            f"`{m}`", _f(s.model_stat(ref, m).mean),
            "n/a" if lowest is None else "the same at every view"
            if all(t.degenerate for t in tests) else f"{lowest.b}: {_f(lowest.mean_b)}",
            "n/a" if lowest is None or lowest.degenerate else
            f"{lowest.diff:+.3f} [{lowest.lo:+.3f}, {lowest.hi:+.3f}]",
            f"{sum(t.significant and t.diff < 0 for t in tests)} / "
            f"{sum(t.significant and t.diff > 0 for t in tests)}",
            str(sum(t.degenerate for t in tests))])
    n = len(s.views) - 1
    return [f"Model agreement against {ref}, paired per participant ({n} reduced views; lower / "
            "higher: paired t, Holm p < 0.05; not testable: every participant scores the same "
            f"as at {ref}):", ""] + _table(
        ["model", ref, "lowest view", f"lowest - {ref} [95% CI]", "lower / higher",
         "not testable"], rows)


def ranges(s: Summary) -> list[str]:
    """Two sentences: per tracker its robot-vs-truth accuracy and per model its model agreement, at
    the reference view and at its lowest view."""
    ref = s.reference

    def span(name: str, stats: dict[str, Stat]) -> str:
        known = {v: st.mean for v, st in stats.items() if not math.isnan(st.mean)}
        if not known:
            return f"`{name}` n/a"
        low = min(known, key=known.get)
        if max(known.values()) - known[low] < 1e-9:
            return f"`{name}` {_f(known[low])} at every view"
        return f"`{name}` {_f(stats[ref].mean)} -> {_f(known[low])} ({low})"

    robot = [span(t, {v: s.stat("robot_vs_true", v, t) for v in s.views}) for t in s.trackers]
    agree = [span(m, {v: s.model_stat(v, m) for v in s.views}) for m in s.models]
    return [f"Robot accuracy, {ref} -> lowest view: {'; '.join(robot)}.",
            f"Model agreement, {ref} -> lowest view: {'; '.join(agree)}."]


def separation(s: Summary) -> list[str]:
    """How many model pairs differ, and the smallest significant differences between models
    and between views, one sentence each."""
    falls = [m for m in s.belief_models
             if any(t.significant and t.diff < 0 for t in _view_tests(s, m))]
    tests = [t for m in s.belief_models for t in _view_tests(s, m)]
    same = sum(not t.significant and t.equivalent for t in tests)
    named = f" ({', '.join(f'`{m}`' for m in falls)})" if falls else ""
    out = [f"Model agreement is significantly lower than at {s.reference} at some reduced view for "
           f"{len(falls)} of {len(s.belief_models)} models{named}. Equivalent to {s.reference} "
           f"within +/-{EQUIVALENCE_MARGIN:.2f} (TOST, Holm p < 0.05): {same} of {len(tests)} "
           "model-view pairs; any other pair is neither shown lower nor shown the same."]
    views = smallest_significant([(m, t) for m in s.belief_models for t in _view_tests(s, m)])
    models = smallest_significant(_model_tests(s))
    n_pairs = len(_model_tests(s))
    n_sig = sum(t.significant for _, t in _model_tests(s))
    out.append(f"Models separated: {n_sig} of {n_pairs} comparisons (each pair of the "
               f"{len(s.belief_models)} models at each of the {len(s.views)} views) differ "
               "significantly (paired t, Holm across the views of each pair).")
    same: dict[tuple[str, str], list[bool]] = {}
    for _, t in _model_tests(s):
        same.setdefault((t.a, t.b), []).append(t.degenerate)
    twins = [f"`{a}` and `{b}`" for (a, b), deg in same.items() if all(deg)]
    if twins:
        out.append(f"Indistinguishable (the same score for every participant at every view): "
                   f"{'; '.join(twins)}.")
    if models is None:
        out.append("Smallest significant difference between models: none; at this sample no "
                   "pair of models differs significantly at any view.")
    else:
        v, t = models
        out.append(f"Smallest significant difference between models: `{t.b}` vs `{t.a}` at "
                   f"{v}: {_difference(t)}.")
    if views is None:
        out.append("Smallest significant difference between views: none.")
    else:
        m, t = views
        out.append(f"Smallest significant difference between views: `{m}` at {t.b} vs "
                   f"{t.a}: {_difference(t)}.")
    return out


def figure(s: Summary, caption: str, path: Path) -> Path:
    """Robot accuracy and pred agreement per tracker and model agreement per model, each
    reduced view minus the reference view, paired per participant (the report's
    ``views.png``, :func:`overcooked_po.evaluation.report.view_differences_figure`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys([*s.trackers, *s.belief_models]))  # one colour per name
    palette = plt.get_cmap("tab10").colors
    colors = {n: palette[k % len(palette)] for k, n in enumerate(names)}
    written = []

    def save(fig, _name: str) -> None:
        fig.suptitle(caption, fontsize=9)
        png = io.BytesIO()
        fig.savefig(png, dpi=200, format="png")
        plt.close(fig)
        written.append(write_atomic(path, png.getvalue()))

    rc = {"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "xtick.labelsize": 8,
          "ytick.labelsize": 8, "legend.fontsize": 8}
    with plt.rc_context(rc):
        view_differences_figure(s, colors, save)
    return written[0]


def _label(population: str, observation: str) -> str:
    return f"{population}-{observation}"


def _informative_table(s: Summary) -> list[str]:
    """Every model, control and the ceiling at every view on informative probes, with the
    all-probes mean beside."""
    inf = s.informative
    if inf is None:
        return ["No informative probe in this study.", ""]
    kept, total = s.probe_reasons.get("", 0), sum(s.probe_reasons.values())
    why = ", ".join(f"{n} {r}" for r, n in s.probe_reasons.items() if r)
    L = [f"On **informative probes** ({kept} of {total} SA answers; trivial: {why or 'none'}; "
         "rule in `overcooked_po.evaluation.probes`), mean over participants with 95% CI, "
         "all probes in brackets; models flagged where they do not beat `base-rate`:", ""]
    rows = []
    for v in s.views:
        cells = [v]
        for m in s.models:
            text = f"{_ci(inf.model_stat(v, m))} ({_f(s.model_stat(v, m).mean)})"
            if base_rate_flag(inf, m, v):
                text += " **≤ base-rate**" if inf.model_stat(v, m).mean <= inf.model_stat(
                    v, "base-rate").mean else " **not above base-rate**"
            cells.append(text)
        rows.append(cells)
    return L + _table(["view", *s.models], rows) + [""]


def section(s: Summary, fit: FitResult, population: str, observation: str, source: str,
            figure_name: str, details: str) -> list[str]:
    """The document's part on one run (population and observation model)."""
    ref = s.reference
    L = [f"## Population `{population}`, observation model `{observation}`", "",
         f"Data: {source}; {len(s.participants)} participants, {len(s.layouts)} kitchens, "
         f"{s.n_answers} SA answers. Reference view {ref}.", ""]
    L += _informative_table(s)
    L += [f"- {line}" for line in ranges(s) + separation(s)] + [""]
    L += ["Robot belief vs truth (the robot tracker's answers against the true belief's; mean "
          "over participants, 95% bootstrap CI):", ""]
    L += _table(["view", *s.trackers],
                [[v, *[_ci(s.stat("robot_vs_true", v, t)) for t in s.trackers]]
                 for v in s.views])
    L += ["", "Model agreement of the `pred` models, controls and ceiling on all probes "
          "(the option against the participant's, `option_score`; mean over participants, "
          "95% bootstrap CI):", ""]
    L += _table(["view", *s.models],
                [[v, *[_ci(s.model_stat(v, m)) for m in s.models]] for v in s.views])
    L += ["", f"![{population} under {observation}]({figure_name})", ""]
    L += view_effects(s)
    if s.mixed:
        L += ["", "Answer-level mixed model over every view (score ~ view narrowing + layout + "
              "question category, random intercept and narrowing slope per participant; "
              "narrowing 0 at "
              f"{ref}, 1 at the narrowest view, linear in cells lost; `{MIXED_CSV}`):", ""]
        L += mixed_lines(s)
    L += ["", f"Every paired, equivalence and unpaired test, the means per view and the probe "
          f"marks: `{details}`.", ""]
    fitted = report_lines(fit, simulated=True)
    return L + ["#" + fitted[0], *fitted[1:], ""]


def ranking(s: Summary, view: str) -> list[str]:
    """The belief models by model agreement on informative probes at ``view``, best first."""
    inf = s.informative or s
    known = [m for m in s.belief_models if not math.isnan(inf.model_stat(view, m).mean)]
    return sorted(known, key=lambda m: -inf.model_stat(view, m).mean)


def robust_orders(runs: dict[str, dict[str, Any]], view: str) -> tuple[list[str], list[str]]:
    """Pairwise orders of the belief models at ``view`` on informative probes: those that
    hold in every run (``a > b`` with a Holm-significant paired difference in each), and
    those whose direction changes with the run."""
    summaries = [r["summary"] for r in runs.values()]
    models = summaries[0].belief_models
    robust, flips = [], []
    for i, a in enumerate(models):
        for b in models[i + 1:]:
            signs = []
            for s in summaries:
                inf = s.informative or s
                t = next((t for v, t in inf.paired_model_tests if v == view
                          and {t.a, t.b} == {a, b}), None)
                if t is None or t.degenerate or math.isnan(t.diff):
                    signs.append(0)
                    continue
                d = t.diff if (t.a, t.b) == (a, b) else -t.diff  # b - a
                signs.append(0 if not t.significant else (1 if d < 0 else -1))
            if all(x == 1 for x in signs):
                robust.append(f"`{a}` > `{b}`")
            elif all(x == -1 for x in signs):
                robust.append(f"`{b}` > `{a}`")
            elif 1 in signs and -1 in signs:
                flips.append(f"`{a}` vs `{b}`")
    return robust, flips


def headline(runs: dict[str, dict[str, Any]], view: str) -> list[str]:
    """Per population under ``strict`` at ``view``: each model's model agreement on informative
    probes, the base rate and the ceiling; which ranking holds in every population."""
    strict = {k: r for k, r in runs.items() if r["observation"] == "strict"}
    if not strict:
        return []
    first = next(iter(strict.values()))["summary"]
    if view not in first.views:
        return []
    names = first.models
    L = [f"Model agreement ([rules](rules.md#metrics)) on **informative probes** under `strict` at "
         f"{view}, per population (mean over participants, 95% CI; `base-rate` and `ceiling` "
         "are controls, not models):", ""]
    rows = []
    for m in names:
        cells = [f"`{m}`"]
        for r in strict.values():
            inf = r["summary"].informative or r["summary"]
            cells.append(_ci(inf.model_stat(view, m)))
        rows.append(cells)
    L += _table(["model", *[f"`{r['population']}`" for r in strict.values()]], rows) + [""]
    for r in strict.values():
        order = " > ".join(f"`{m}`" for m in ranking(r["summary"], view))
        L.append(f"- `{r['population']}`: {order} (by mean; ties and overlaps are in the "
                 "paired tests).")
    robust, flips = robust_orders(strict, view)
    L.append(f"- Holds in every population (paired t, Holm p < 0.05 in each): "
             f"{'; '.join(robust) if robust else 'no pairwise order'}.")
    if flips:
        L.append(f"- Reverses with the population: {'; '.join(flips)}.")
    below = [f"`{m}` ({r['population']})" for r in strict.values()
             for m in r["summary"].belief_models
             if base_rate_flag(r["summary"].informative or r["summary"], m, view)]
    L.append("- Not above `base-rate`: " + (", ".join(below) if below else "none") + ".")
    return L + [""] + reading_actions(strict, view)


def reading_actions(runs: dict[str, dict[str, Any]], view: str, model: str = "btom",
                    prior: str = "lp") -> list[str]:
    """What reading the participant's moves adds: per run, ``model`` against its
    perspective-taking ``prior`` on informative probes at ``view`` (paired difference, Holm p,
    TOST), beside how long the participants acted on a false belief, the only ticks whose
    moves can tell a false belief from a true one."""
    out = []
    for r in runs.values():
        inf = r["summary"].informative or r["summary"]
        t = next((t for v, t in inf.paired_model_tests if v == view and {t.a, t.b} ==
                  {model, prior}), None)
        if t is None:
            continue
        d = t.diff if (t.a, t.b) == (prior, model) else -t.diff  # model - prior
        lo, hi = sorted((t.lo, t.hi) if (t.a, t.b) == (prior, model) else (-t.hi, -t.lo))
        verdict = ("the same score for every participant" if t.degenerate else
                   ("higher" if d > 0 else "lower") if t.significant else
                   f"equivalent within +/-{EQUIVALENCE_MARGIN:.2f} (TOST Holm p "
                   f"{_p_eq(t.p_tost_holm)})" if t.equivalent else
                   "neither shown different nor shown equivalent")
        play = r.get("play") or {}
        acted = (f"; participants acted on a false belief for "
                 f"{play['false_belief_ticks']:.1f} of {play['planned_ticks']:.0f} planned "
                 "ticks per round" if play.get("planned_ticks") else "")
        out.append(f"- `{r['population']}`: `{model}` - `{prior}` = {d:+.3f} [95% CI "
                   f"{lo:+.3f}, {hi:+.3f}], Holm p {_p_eq(t.p_t_holm)}: **{verdict}**{acted}.")
    if not out:
        return []
    return [f"Reading actions (`{model}`, whose prior is `{prior}`, against `{prior}`) on "
            f"informative probes under `strict` at {view}: moves can only reveal a belief "
            "that differs from what the participant saw when the participant acts on it, so "
            f"`{model}` can gain only as much as the participants' false-belief play allows:",
            "", *out, ""]


def write_doc(doc: Path, runs: dict[str, dict[str, Any]], command: str, wall_s: float,
              load: tuple[tuple[float, ...], tuple[float, ...]], views: Sequence[str],
              quick: bool) -> Path:
    """Write the benchmark document (and its figures beside it)."""
    first = next(iter(runs.values()))["summary"]
    models = first.belief_models
    trackers = list(first.trackers)
    started, ended = load
    now = datetime.datetime.now(datetime.timezone.utc)
    if tuple(views) == PAPER_ROBOT_VIEWS:
        views_text = "the paper's 14 robot views"
    elif set(views) < set(PAPER_ROBOT_VIEWS):
        views_text = f"{len(views)} of the paper's 14 robot views ({', '.join(views)})"
    else:
        views_text = "robot views " + ", ".join(views)
    L = ["# Belief benchmark: models, controls and ceiling by population, view and "
         "observation model", "",
         f"Generated by `{command}` on {now:%Y-%m-%d %H:%M} UTC: {wall_s:.0f} s wall time "
         f"on {os.cpu_count()} cores, load average "
         f"{', '.join(f'{x:.1f}' for x in started)} at the start and "
         f"{', '.join(f'{x:.1f}' for x in ended)} at the end (1, 5, 15 min)"
         + (" (`--quick`: a smoke test, not the benchmark)" if quick else "") + ".", "",
         "**Every number here is on simulated participants**, not people, from three "
         "generating processes (`agents.populations`): `lp-noisy` (an LP tracker with noise, "
         "calibrated to the paper's spread of scores: the `lp` models are favoured by "
         "construction), `actr-store` (sightings without inference, ACT-R memory at literature "
         "values) and `interference` (perfect perception, forgetting by interference). All "
         "play on their own beliefs. A ranking is called robust only where it holds in every "
         "population.", "",
         f"- Compared: trackers {', '.join(f'`{t}`' for t in trackers)} (robot belief vs "
         f"truth) and `pred` models {', '.join(f'`{m}`' for m in models)} (model agreement "
         f"with the participants), beside the controls `no-idea`, `random`, `base-rate` and the "
         f"`ceiling` (`overcooked_po.evaluation.controls`), at {views_text}; the "
         "participant's view is D4.",
         "- [Observation models](rules.md#observation-models): `paper`, where every agent and "
         "every held item is always seen, and `strict`, where other agents, what they hold, "
         "and pot contents and cooking are seen only inside the view. The participants "
         "themselves played under the model they are scored under.",
         "- Statistics are evaluate.py's: each participant's mean over their answers in a "
         "condition; means over participants with 95% percentile bootstrap intervals; views "
         "and models compared within participants by paired t-tests (Wilcoxon and TOST "
         "equivalence within +/-0.05 beside them in the CSV), Holm-corrected across the views "
         "compared; a comparison where every participant scores the same is not testable.",
         "- Probes: the SAGAT pauses stop once the kitchen is finished; a probe whose answer "
         "stays fixed for the rest of the round, or is the same for every participant asked "
         "it there, is trivial (`overcooked_po.evaluation.probes`). The headline is on "
         "informative probes.",
         f"- `{MEMORY_MODEL}-fit` is `{MEMORY_MODEL}` with its parameters fitted on training "
         "participants and scored on held-out ones only (k-fold by participant, each fitted "
         "memory section says which split); every other model has no fitted parameters, so "
         "its scores on held-out participants are its scores on all of them.", ""]
    L += ["## Headline", ""]
    L += headline(runs, views[-1])
    for run in runs.values():
        L += section(run["summary"], run["fit"], run["population"], run["observation"],
                     run["source"], run["figure"], run["details"])
        L.append(f"Scored in {run['seconds']:.0f} s" + (
            f" after simulating the study in {run['simulated_s']:.0f} s."
            if run.get("simulated_s") else "."))
        L.append("")
    return write_atomic(doc, "\n".join(L))


def _views(text: str) -> tuple[str, ...]:
    try:
        views = tuple(dict.fromkeys(str(View.parse(v.strip())) for v in text.split(",")
                                    if v.strip()))
    except OvercookedPOError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    if len(views) < 2:
        raise argparse.ArgumentTypeError(f"{text!r}: need at least two robot views")
    return views


def _load() -> tuple[float, ...]:
    return os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and write the document; 0 when done."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--quick", action="store_true",
                    help=f"a smoke test of well under a minute: a short simulated study "
                    f"({QUICK_SETTINGS['n_participants']} participants, "
                    f"{QUICK_SETTINGS['horizon']} ticks on {', '.join(QUICK_SETTINGS['layouts'])})"
                    f" under each observation model, views {', '.join(QUICK_VIEWS)}")
    ap.add_argument("--out", type=Path, default=OUT,
                    help="working folder: the simulated strict study and the sweeps' parts "
                    "(default: results/belief_benchmark)")
    ap.add_argument("--doc", type=Path, default=DOC,
                    help="the document to write; figures and CSVs go into a folder of the same "
                    "name beside it (default: docs/belief_benchmark.md)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="processes (default: all cores)")
    ap.add_argument("--views", type=_views, default=None,
                    help=f"comma-separated robot views (default: {','.join(VIEWS)}; --quick: "
                    f"{','.join(QUICK_VIEWS)})")
    ap.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error(f"--workers {args.workers}: need at least 1")
    command = "python scripts/belief_benchmark.py" + (
        " " + shlex.join(argv if argv is not None else sys.argv[1:])
        if (argv if argv is not None else sys.argv[1:]) else "")
    start, load_start = time.perf_counter(), _load()
    views = args.views or (QUICK_VIEWS if args.quick else VIEWS)
    assets = args.doc.with_suffix("")
    runs = {}
    for population, obs in RUNS:
        label = _label(population, obs)
        t0 = time.perf_counter()
        folder, simulated = study_folder(population, obs, args.quick, args.out, args.workers)
        simulated_s = time.perf_counter() - t0 if simulated else None
        print(f"{label}: scoring {folder}", file=sys.stderr)
        details = assets / label
        details.mkdir(parents=True, exist_ok=True)
        summary, fit, seconds = score(folder, obs, views, MODELS, args.out / label, details,
                                      args.workers, args.seed,
                                      QUICK_SETTINGS["n_participants"] if args.quick else FOLDS)
        write_csvs(summary, details)
        caption = (f"simulated participants, population {population}"
                   f"{' (calibrated to the paper)' if population == 'lp-noisy' else ''}; "
                   f"observation model {obs}")
        fig = figure(summary, caption, assets / f"{label}.png")
        runs[label] = {"summary": summary, "fit": fit, "source": data_source(str(folder)),
                       "figure": os.path.relpath(fig, args.doc.parent),
                       "details": os.path.relpath(details, args.doc.parent) + "/",
                       "seconds": seconds, "simulated_s": simulated_s,
                       "population": population, "observation": obs,
                       "play": play_summary(folder)}
    doc = write_doc(args.doc, runs, command, time.perf_counter() - start, (load_start, _load()),
                    views, args.quick)
    print(f"wrote {doc}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    from overcooked_po.commands import run_command

    sys.exit(run_command(main, 'scripts/belief_benchmark.py'))
