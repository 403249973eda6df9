"""Figures (PNG, matplotlib's Agg backend), ``report.md`` and the terminal summary of a sweep.

Figures written to the output folder:

* ``participants_vs_true.png``: participants' scores against the truth per layout (box plot
  with one dot per participant);
* ``pred_vs_participants.png``: ``pred`` against the participants per layout, per tracker, at
  the full view;
* ``views.png``: each reduced robot view minus the reference view, paired per participant
  (mean, 95 % bootstrap interval): robot accuracy and pred agreement per tracker, model
  agreement in one panel per model with ``base-rate`` and ``ceiling`` as bands; views grouped
  by shape (O, D, V) and ordered by radius, as on every view axis, lines only within a shape;
* ``models.png``: each model's model agreement minus the reference model's
  (:func:`reference_model`), per robot view, paired per participant;
* ``confusion_<source>.png``: per question category, the participants' options against the
  truth's or a model's (at the full view), as heatmaps of counts with a colour bar;
* ``tmm_hai_views.png`` (with the ``tmm-hai-shared`` model): model agreement by robot view
  of the study software, each defect fixed alone, and the LP models;
* ``calibration.png`` and ``calibration.csv`` (with a tracker that states probabilities, such
  as ``bayes``): written by :mod:`overcooked_po.evaluation.calibration`, whose section the
  report embeds.

``report.md`` opens with where the data came from; its detail tables are CSV files beside it
(:data:`CSV_FILES`: means per view, every paired and unpaired test, confusion counts).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..files import open_regular, read_json
from ..sa import QUESTIONS
from .output import write_atomic
from .stats import (
    EQUIVALENCE_MARGIN,
    GRADER,
    PAPER,
    PairedTest,
    Stat,
    Summary,
    category_options,
    holm_adjust,
    min_detectable_dz,
    paired_test,
    ttest,
)

__all__ = [
    "CSV_FILES", "FIGURES", "data_source", "headline", "terminal_summary", "tmm_hai_section",
    "write_figures", "write_report",
]

#: The figures every report has (confusion tables come one per source on top).
FIGURES = ("participants_vs_true.png", "pred_vs_participants.png", "views.png", "models.png")
#: The detail tables written beside ``report.md``.
CSV_FILES = ("views.csv", "tests_paired.csv", "tests_paper.csv", "confusion.csv")
#: The mixed model's fixed effects, written when a model could be fitted.
MIXED_CSV = "mixed_model.csv"


def _f(x: float, digits: int = 3) -> str:
    return "n/a" if x is None or math.isnan(x) else f"{x:.{digits}f}"


def _p(x: float) -> str:
    if math.isnan(x):
        return "n/a"
    return "<0.001" if x < 0.001 else f"{x:.3f}"


def _ci(s: Stat) -> str:
    if math.isnan(s.mean):
        return "n/a"
    return f"{s.mean:.3f} [{s.lo:.3f}, {s.hi:.3f}]"


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


# -- figures ----------------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _boxes(ax, groups: Sequence[Sequence[float]], positions: Sequence[float], width: float,
           color: str, seed: int) -> None:
    data = [list(g) if len(g) else [math.nan] for g in groups]
    ax.boxplot(data, positions=positions, widths=width, patch_artist=True, showfliers=False,
               boxprops={"facecolor": color, "alpha": 0.35}, medianprops={"color": "black"})
    rng = np.random.default_rng(seed)
    for x, g in zip(positions, groups, strict=True):
        if len(g):
            ax.scatter(x + rng.uniform(-width / 4, width / 4, len(g)), g, s=10, color=color,
                       zorder=3)


def view_positions(views: Sequence[str]) -> tuple[list[str], np.ndarray]:
    """The views grouped by shape (full, O, D, V, others) and ordered by radius, and their x
    positions (a gap of one slot between shape groups)."""
    def key(v: str) -> tuple:
        m = re.fullmatch(r"([ODV])(\d+)(.*)", v)
        if v == "full":
            return (0, 0, "")
        return (1 + "ODV".index(m[1]), int(m[2]), m[3]) if m else (4, 0, v)

    order = sorted(views, key=key)
    x, pos, last = 0.0, [], None
    for v in order:
        group = key(v)[0]
        if last is not None and group != last:
            x += 1.0
        pos.append(x)
        x, last = x + 1.0, group
    return order, np.array(pos)


def _rc() -> dict[str, Any]:
    return {"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "xtick.labelsize": 8,
            "ytick.labelsize": 8, "legend.fontsize": 8}


_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:olive")


def write_figures(s: Summary, out: str | Path, observation: str = "paper",
                  population: str | None = None) -> list[Path]:
    """Write the figures (see the module docstring) into ``out``, each atomically; their
    paths. Every figure of the robot's beliefs names the ``observation`` model they were
    scored under when it is not ``paper`` (docs/rules.md#observation-models). Legends sit outside
    the axes, and one name has one colour in every figure. Raises
    :class:`~overcooked_po.evaluation.output.WriteError`
    when a write fails."""
    plt = _plt()
    from matplotlib.ticker import MaxNLocator

    out = Path(out)
    paths = []

    names = list(dict.fromkeys([*s.trackers, *s.models]))
    color = {name: _COLORS[k % len(_COLORS)] for k, name in enumerate(names)}

    def save(fig, name: str) -> None:
        # the participants against the truth hold no robot belief
        parts = []
        if population:
            parts.append(f"simulated participants, population {population}")
        if observation != "paper" and name != FIGURES[0]:
            parts.append(f"observation model: {observation}")
        if parts:
            fig.suptitle("; ".join(parts), fontsize=8)
        png = io.BytesIO()
        fig.savefig(png, dpi=200, format="png")
        plt.close(fig)
        paths.append(write_atomic(out / name, png.getvalue()))

    x = np.arange(len(s.layouts))
    fig, ax = plt.subplots(figsize=(1.6 * len(s.layouts) + 2, 3.6), layout="constrained")
    _boxes(ax, [s.round_scores("participant_vs_true", lay) for lay in s.layouts], x, 0.5,
           _COLORS[0], s.seed)
    ax.set_xticks(x, s.layouts)
    ax.set_xlabel("kitchen (layout)")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("mean SA score per participant")
    ax.set_title("Participants vs truth")
    save(fig, FIGURES[0])

    fig, ax = plt.subplots(figsize=(1.6 * len(s.layouts) + 2, 3.6), layout="constrained")
    n = max(len(s.trackers), 1)
    width = 0.8 / n
    for k, t in enumerate(s.trackers):
        pos = x - 0.4 + width * (k + 0.5)
        _boxes(ax, [s.round_scores("pred_vs_participant", lay, s.reference, t)
                    for lay in s.layouts], pos, width * 0.9, color[t], s.seed + k)
        ax.plot([], [], color=color[t], lw=6, alpha=0.5, label=t)
    ax.set_xticks(x, s.layouts)
    ax.set_xlabel("kitchen (layout)")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("mean SA score per participant")
    ax.set_title(f"pred agreement (robot view {s.reference})")
    if s.trackers:
        fig.legend(title="tracker", fontsize=8, loc="outside right upper")
    save(fig, FIGURES[1])

    views, xv = view_positions(s.views)
    slots = xv[-1] + 1 if len(xv) else 1
    with plt.rc_context(_rc()):
        view_differences_figure(s, color, save)
        _models_figure(plt, s, color, save, slots)

        for source in ["true", *s.belief_models]:
            categories = [q.id for q in QUESTIONS if (source, q.id) in s.confusion]
            if not categories:
                continue
            cols = min(2, len(categories))
            rows = math.ceil(len(categories) / cols)
            fig, axes = plt.subplots(rows, cols, figsize=(4.3 * cols, 3.7 * rows),
                                     squeeze=False, layout="constrained")
            for ax in axes.flat[len(categories):]:
                fig.delaxes(ax)
            for ax, qid in zip(axes.flat, categories, strict=False):
                labels, matrix = confusion_matrix(s, source, qid)
                im = ax.imshow(matrix, cmap="Blues")
                for (i, j), c in np.ndenumerate(matrix):
                    if c:
                        ax.text(j, i, str(c), ha="center", va="center", fontsize=8,
                                color="white" if c > matrix.max() / 2 else "black")
                ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right")
                ax.set_yticks(range(len(labels)), labels)
                ax.set_title(qid)
                ax.set_ylabel("participant's option")
                ax.set_xlabel("truth's option" if source == "true"
                              else f"{source}'s option (robot view {s.reference})")
                fig.colorbar(im, ax=ax, shrink=0.8, label="answers",
                             ticks=MaxNLocator(integer=True))  # counts
            save(fig, f"confusion_{_slug(source)}.png")
    return paths


def paired_difference(s: Summary, a: tuple[str, str, str, str],
                      b: tuple[str, str, str, str]) -> PairedTest:
    """Condition ``b`` minus condition ``a`` (keys ``(comparison, view, tracker, model)``)
    paired per participant: :func:`~overcooked_po.evaluation.stats.paired_test`'s mean
    difference with its 95 % bootstrap interval over the ``n`` participants scored in both."""
    return paired_test(a[1], s.per_participant.get(a, {}), b[1], s.per_participant.get(b, {}),
                       s.seed)


def _shape(view: str) -> str:
    m = re.fullmatch(r"([ODV])\d+.*", view)
    return m[1] if m else view


def _draw_differences(ax: Any, x: np.ndarray, views: Sequence[str],
                      tests: Sequence[PairedTest], color: str, shift: float) -> Any:
    """Paired differences with their intervals at ``x`` (see :func:`_draw_intervals`)."""
    return _draw_intervals(ax, x, views, [(t.diff, t.lo, t.hi) for t in tests], color, shift)


def _draw_intervals(ax: Any, x: np.ndarray, views: Sequence[str],
                    values: Sequence[tuple[float, float, float]], color: str,
                    shift: float) -> Any:
    """Means with their intervals (``(mean, lo, hi)`` per view) at ``x``; a line joins views
    of one shape only. The handle for the legend."""
    mean = np.array([v[0] for v in values])
    err = np.array([[v[0] - v[1] for v in values], [v[2] - v[0] for v in values]])
    handle = ax.errorbar(x + shift, mean, yerr=err, fmt="o", ms=3, capsize=1.5,
                         elinewidth=0.8, color=color)
    shapes = [_shape(v) for v in views]
    for shape in dict.fromkeys(shapes):
        idx = [k for k, sh in enumerate(shapes) if sh == shape]
        if len(idx) > 1:
            ax.plot(x[idx] + shift, mean[idx], lw=1.0, color=color)
    return handle


def view_differences_figure(s: Summary, color: dict[str, str], save: Any,
                            name: str = FIGURES[2]) -> None:
    """Draw ``views.png``: per metric (robot accuracy and pred agreement per tracker) and per
    model (model agreement), each reduced view minus the reference view, paired per
    participant; ``color`` maps each tracker and model to its colour and ``save(fig, name)``
    writes the figure."""
    plt = _plt()
    ref = s.reference
    reduced = [v for v in s.views if v != ref]
    views, x = view_positions(reduced)
    panels: list[tuple[str, list[tuple[str, tuple, list[PairedTest]]]]] = []
    for title, cmp in (("robot accuracy\n(per tracker)", "robot_vs_true"),
                       ("pred agreement\n(per tracker)", "pred_vs_participant")):
        panels.append((title, [(t, (cmp, ref, t, ""), [paired_difference(
            s, (cmp, ref, t, ""), (cmp, v, t, "")) for v in views]) for t in s.trackers]))
    for m in s.belief_models:
        key = ("model_vs_participant", ref, s.model_trackers[m], m)
        panels.append((f"model agreement\n{m}", [(m, key, [paired_difference(
            s, key, (key[0], v, *key[2:])) for v in views])]))
    panels = [(title, [ln for ln in lines if any(not math.isnan(t.diff) for t in ln[2])])
              for title, lines in panels]
    panels = [p for p in panels if p[1]]
    n = max((t.n for _, lines in panels for ln in lines for t in ln[2]), default=0)
    cols = min(3, max(len(panels), 1))
    rows = max(1, math.ceil(len(panels) / cols))
    fig, axes = plt.subplots(rows, cols, squeeze=False, sharey=True,
                             figsize=(min(7.0, 1.0 + 2.0 * cols + 0.1 * len(views) * cols),
                                      1.6 + 2.2 * rows), layout="constrained")
    for ax in axes.flat[len(panels):]:
        fig.delaxes(ax)
    handles: dict[str, Any] = {}
    for ax, (title, lines) in zip(axes.flat, panels, strict=False):
        ax.axhline(0.0, color="black", lw=0.8)
        for k, (label, base, tests) in enumerate(lines):
            shift = 0.15 * (k - (len(lines) - 1) / 2)
            handles.setdefault(label, _draw_differences(ax, x, views, tests, color[label],
                                                         shift))
            if base[0] == "model_vs_participant":
                _control_levels(ax, s, base, handles)
        ax.set_title(title)
        ax.set_xticks(x, views, rotation=90)
        ax.grid(alpha=0.3)
    if not panels:
        ax = axes[0][0]
        ax.text(0.5, 0.5, "no reduced robot view scored", transform=ax.transAxes, ha="center")
        ax.axhline(0.0, color="black", lw=0.8)
    for ax in axes[:, 0]:
        ax.set_ylabel(f"score at the view minus at {ref}")
    caption = (f"robot view (grouped by shape, radius in cells); paired per participant, mean "
               f"and 95 % bootstrap CI;\nn = {n} participants; metrics: docs/rules.md#metrics"
               + ("; a control's band: the control minus the model at "
                  f"{ref}, paired" if any(k.endswith("level") for k in handles) else ""))
    fig.legend(handles.values(), handles.keys(), loc="outside lower center",
               ncols=min(max(len(handles), 1), 3), frameon=False, title=caption,
               title_fontsize=8)
    save(fig, name)


def _control_levels(ax: Any, s: Summary, base: tuple[str, str, str, str],
                    handles: dict[str, Any]) -> None:
    """On a paired-difference panel of a model: where ``base-rate`` and ``ceiling`` lie
    relative to the model at the reference view (control minus model, paired per
    participant, mean and 95 % CI), as bands."""
    for name, colour in BANDS.items():
        if name not in s.models:
            continue
        t = paired_difference(s, base, ("model_vs_participant", base[1],
                                        s.model_trackers[name], name))
        if math.isnan(t.diff):
            continue
        patch = ax.axhspan(t.lo, t.hi, color=colour, alpha=0.18, lw=0, zorder=0)
        ax.axhline(t.diff, color=colour, lw=0.8, ls="--", zorder=0)
        label = f"{name} (control) level"
        patch.set_label(label)
        handles.setdefault(label, patch)


def reference_model(s: Summary) -> str | None:
    """The model the others are compared with in ``models.png``: ``paper-lp`` when scored,
    else the first belief model (None without one)."""
    models = s.belief_models
    return "paper-lp" if "paper-lp" in models else (models[0] if models else None)


def _models_figure(plt: Any, s: Summary, color: dict[str, str], save: Any,
                   slots: float) -> None:
    """``models.png``: each belief model's model agreement minus the reference model's, per
    robot view, paired per participant."""
    ref = reference_model(s)
    others = [m for m in s.belief_models if m != ref]
    views, x = view_positions(s.views)
    fig, ax = plt.subplots(figsize=(min(7.0, max(4.8, 1.5 + 0.12 * slots * max(len(others),
                                                                                1))), 3.6),
                           layout="constrained")
    ax.axhline(0.0, color="black", lw=0.8)
    n = 0
    for k, m in enumerate(others):
        tests = [paired_difference(s, ("model_vs_participant", v, s.model_trackers[ref], ref),
                                   ("model_vs_participant", v, s.model_trackers[m], m))
                 for v in views]
        n = max([n, *(t.n for t in tests)])
        handle = _draw_differences(ax, x, views, tests, color[m],
                                   0.15 * (k - (len(others) - 1) / 2))
        handle.set_label(m)
    ax.set_xticks(x, views, rotation=90)
    ax.grid(alpha=0.3)
    ax.set_ylabel(f"model agreement minus {ref}'s" if ref else "model agreement difference")
    ax.set_title(f"Models against {ref}, per robot view" if ref else "Models per robot view")
    if not others:
        ax.text(0.5, 0.5, "no second model scored", transform=ax.transAxes, ha="center")
    fig.legend(loc="outside lower center", frameon=False, ncols=min(max(len(others), 1), 4),
               title=f"robot view (grouped by shape, radius in cells); paired per participant,"
               f"\nmean and 95 % bootstrap CI; n = {n} participants", title_fontsize=8)
    save(fig, FIGURES[3])


#: The controls drawn as bands (mean and 95 % CI over participants) on the view figures.
BANDS = {"base-rate": "#888888", "ceiling": "#2a9d8f"}


def confusion_matrix(s: Summary, source: str, question_id: str) -> tuple[list[str], np.ndarray]:
    """The option labels and the counts matrix [participant option, source option]."""
    counts = s.confusion.get((source, question_id), {})
    labels = category_options(question_id)
    extra = sorted({o for pair in counts for o in pair} - set(labels))
    labels += extra
    index = {o: i for i, o in enumerate(labels)}
    m = np.zeros((len(labels), len(labels)), dtype=int)
    for (a, b), c in counts.items():
        m[index[a], index[b]] = c
    return labels, m


# -- text ------------------------------------------------------------------------------------


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out


def _plain(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    cells = [list(map(str, header))] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    return ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
            for r in cells]


def view_table(s: Summary) -> tuple[list[str], list[list[str]]]:
    """Per robot view: robot accuracy and pred agreement per tracker, then each model's model
    agreement (the column names stay those of ``views.csv``)."""
    header = ["view"] + [f"robot~true {t}" for t in s.trackers] + \
        [f"pred~part. {t}" for t in s.trackers] + [f"{m}~part." for m in s.models]
    rows = []
    for v in s.views:
        rows.append([v] + [_f(s.stat("robot_vs_true", v, t).mean) for t in s.trackers]
                    + [_f(s.stat("pred_vs_participant", v, t).mean) for t in s.trackers]
                    + [_f(s.model_stat(v, m).mean) for m in s.models])
    return header, rows


_PAIRED_HEADER = ["mean a", "mean b", "b - a [95% CI]", "dz", "p t raw / Holm",
                  "p W raw / Holm", "TOST p raw / Holm", "n"]


def _paired_cells(t: PairedTest) -> list[str]:
    if t.degenerate:
        return [_f(t.mean_a), _f(t.mean_b), "0 (all pairs equal)", "-", "not testable",
                "not testable", "equal", str(t.n)]
    return [_f(t.mean_a), _f(t.mean_b), f"{t.diff:+.3f} [{t.lo:+.3f}, {t.hi:+.3f}]",
            _f(t.dz, 2), f"{_p(t.p_t)} / {_p(t.p_t_holm)}", f"{_p(t.p_w)} / {_p(t.p_w_holm)}",
            f"{_p(t.p_tost)} / {_p(t.p_tost_holm)}", str(t.n)]


def power_statement(tests: Sequence[PairedTest]) -> str:
    """The smallest effect a family of paired tests could detect (80 % power, two-sided,
    at the strictest Holm threshold), and the largest effect observed."""
    real = [t for t in tests if not t.degenerate and not math.isnan(t.dz)]
    if not real:
        return "no testable comparison"
    n = min(t.n for t in real)
    mdz = min_detectable_dz(n, len(real))
    big = max(real, key=lambda t: abs(t.dz))
    return (f"with n = {n} and {len(real)} tests (Holm) a paired t-test detects |dz| >= "
            f"{mdz:.2f} with 80 % power; the largest observed is dz = {big.dz:+.2f} ({big.b})")


def _smallest(tests: Sequence[PairedTest]) -> PairedTest | None:
    real = [t for t in tests if not math.isnan(t.p_t_holm)]
    return min(real, key=lambda t: (t.p_t_holm, t.p_t)) if real else None


def _paired_verdict(tests: Sequence[PairedTest], ref: str) -> str:
    """One clause on a family of paired view tests."""
    n_deg = sum(t.degenerate for t in tests)
    n_sig = sum(t.significant for t in tests)
    low = _smallest(tests)
    text = f"{n_sig} of {len(tests)} reduced views differ from {ref} (paired t, Holm p < 0.05)"
    if low is not None:
        text += (f"; smallest p = {_p(low.p_t)} raw, {_p(low.p_t_holm)} Holm at {low.b} "
                 f"(b - a = {low.diff:+.3f}, dz = {_f(low.dz, 2)})")
    if n_deg:
        text += f"; {n_deg} identical to {ref} for every participant (not testable)"
    rest = [t for t in tests if not t.significant]
    if rest:
        margin = next((t.margin for t in tests if not math.isnan(t.margin)), math.nan)
        n_eq = sum(t.equivalent for t in rest)
        text += (f"; of the {len(rest)} not significantly different, {n_eq} are shown "
                 f"equivalent within +/-{margin:.2f} (TOST, Holm p < 0.05) and "
                 f"{len(rest) - n_eq} are inconclusive")
    return text + f"; power: {power_statement(tests)}"


def headline(s: Summary) -> list[str]:
    """The headline numbers, one sentence each."""
    ref = s.reference
    lines = []
    pt = s.stat("participant_vs_true")
    lines.append(f"Participants vs truth: {_ci(pt)} over {pt.n} participants "
                 f"({s.n_answers} SA answers).")
    for t in s.trackers:
        st = s.stat("pred_vs_participant", ref, t)
        lines.append(f"pred agreement ({t}) at {ref}: {_ci(st)}.")
    for t in s.trackers:
        tests = [x for label, x in s.paired_view_tests if label == f"pred ({t}) vs participant"]
        if tests:
            lines.append(f"pred agreement ({t}): {_paired_verdict(tests, ref)}.")
    for m in s.models:
        st = s.model_stat(ref, m)
        flag = base_rate_flag(s, m, ref)
        lines.append(f"model agreement of {m} at {ref}: {_ci(st)}"
                     f"{'; ' + flag if flag else ''}.")
    return lines


def informative_lines(s: Summary) -> list[str]:
    """The headline on informative probes (:mod:`overcooked_po.evaluation.probes`), every
    model and control at the reference view; empty when the probes were not marked."""
    if not s.probe_reasons:
        return []
    total = sum(s.probe_reasons.values())
    kept = s.probe_reasons.get("", 0)
    why = ", ".join(f"{n} {r}" for r, n in s.probe_reasons.items() if r)
    lines = [f"Informative probes: {kept} of {total} SA answers (trivial: {why or 'none'}; "
             "rule in `overcooked_po.evaluation.probes`, marks in `probes.csv`)."]
    inf = s.informative
    if inf is None:
        return lines + ["No informative probe: nothing to headline."]
    ref = inf.reference
    for m in inf.models:
        st = inf.model_stat(ref, m)
        flag = base_rate_flag(inf, m, ref)
        lines.append(f"On informative probes, model agreement of {m} at {ref}: {_ci(st)}"
                     f" (all probes: {_f(s.model_stat(ref, m).mean)})"
                     f"{'; ' + flag if flag else ''}.")
    return lines


def base_rate_flag(s: Summary, model: str, view: str) -> str:
    """"AT OR BELOW BASE-RATE" / "NOT ABOVE BASE-RATE (...)" for a belief model that does not
    beat the ``base-rate`` control at a view (paired t, Holm across views), else ""."""
    if "base-rate" not in s.models or model in s.controls:
        return ""
    mean, base = s.model_stat(view, model).mean, s.model_stat(view, "base-rate").mean
    if math.isnan(mean) or math.isnan(base):
        return ""
    if mean <= base:
        return f"AT OR BELOW BASE-RATE ({_f(base)})"
    test = next((t for v, t in s.paired_model_tests if v == view
                 and {t.a, t.b} == {model, "base-rate"}), None)
    if test is not None and not test.significant:
        return (f"NOT ABOVE BASE-RATE ({_f(base)}; paired t p = {_p(test.p_t)} raw, "
                f"{_p(test.p_t_holm)} Holm)")
    return ""


def controls_section(s: Summary, study: str = "") -> list[str]:
    """The section on the controls and the ceiling: every model beside them at every view,
    with flags for models that do not beat ``base-rate``."""
    if not s.controls:
        return []
    L = ["## Controls and ceiling", "",
         "What a belief model must beat and what none can pass, scored like the models "
         "(option against the participant's option): `no-idea` (always \"No idea\": 0 by "
         "construction), `random` (a uniform option, seeded), `base-rate` (the most common "
         "answer of the other participants to the same question at the same probe: no state "
         "at all) and `ceiling` (the participant's own belief without response noise; "
         "`overcooked_po.evaluation.controls`). A model at or below `base-rate` is flagged.",
         ""]
    if "ceiling" not in s.controls:
        L += ["- No ceiling: this study records no participant's belief without response "
              "noise, and no repeated question allows a test-retest estimate.", ""]
    header = ["view", *s.models]
    rows = [[v, *[_f(s.model_stat(v, m).mean) for m in s.models]] for v in s.views]
    L += _table(header, rows) + [""]
    flags = [(m, v, f) for m in s.belief_models for v in s.views
             if (f := base_rate_flag(s, m, v))]
    if flags:
        L += [f"- `{m}` at {v}: {f}." for m, v, f in flags] + [""]
    elif s.belief_models and "base-rate" in s.models:
        L += ["- Every model beats `base-rate` at every view (paired t, Holm p < 0.05).", ""]
    return L


def terminal_summary(s: Summary, problems: Sequence[Any] = (), usage: dict | None = None,
                     timing: str = "") -> str:
    """The plain-text summary printed at the end of a run."""
    out = ["", "== Participants vs truth, per layout (mean of per-participant scores) =="]
    out += _plain(["layout", "mean", "median", "n"], [
        [lay, _f(_mean(v := s.round_scores("participant_vs_true", lay))),
         _f(_median(v)), len(v)] for lay in s.layouts])
    out += ["", f"== Scores per robot view (full view: {s.reference}) =="]
    header, rows = view_table(s)
    out += _plain(header, rows)
    if s.paired_view_tests:
        out += ["", f"== paired tests: {s.reference} (a) vs each reduced view (b) =="]
        out += _plain(["condition", "view", *_PAIRED_HEADER],
                      [[label, t.b, *_paired_cells(t)] for label, t in s.paired_view_tests])
    if s.paired_model_tests:
        out += ["", "== paired tests between models, per view =="]
        out += _plain(["view", "a", "b", *_PAIRED_HEADER],
                      [[v, t.a, t.b, *_paired_cells(t)] for v, t in s.paired_model_tests])
    if usage:
        out += ["", "== LLM usage =="]
        for model, u in usage.items():
            out.append(f"{model}: {_usage_text(u)}")
    out += ["", "== Headline =="] + informative_lines(s) + headline(s)
    if timing:
        out += ["", timing]
    if problems:
        out += ["", f"== {len(problems)} problem(s) =="] + [str(p) for p in problems]
    return "\n".join(out)


def _mean(v: Sequence[float]) -> float:
    return float(np.mean(v)) if len(v) else math.nan


def _median(v: Sequence[float]) -> float:
    return float(np.median(v)) if len(v) else math.nan


def _usage_text(u: dict[str, float]) -> str:
    n = {k: int(u.get(k, 0)) for k in ("answers", "unparseable", "sent", "cached", "resumed",
                                       "prompt_tokens", "completion_tokens")}
    return (f"{n['answers']} answers ({n['unparseable']} unparseable): {n['sent']} sent this "
            f"run, {n['cached']} from the cache, {n['resumed']} from parts an earlier run "
            f"finished; {n['prompt_tokens']} prompt + {n['completion_tokens']} completion "
            f"tokens sent this run; {u.get('latency_s', 0):.1f} s summed request latency")


def data_source(study: str, settings: dict[str, Any] | None = None) -> str:
    """Where a study's data came from, from the manifest beside its files: ``study.json``
    (simulated by this package), ``import.json`` (imported logs), else recorded episodes."""
    folder = Path(study)
    for name in ("study.json", "import.json"):
        try:
            meta = read_json(folder / name, "study manifest", max_bytes=16 << 20, allow_nan=True)
        except (OSError, ValueError):
            continue
        if not isinstance(meta, dict):
            continue
        if name == "import.json":
            return f"imported from `{meta.get('source', '?')}` (`{name}`)"
        cfg = meta.get("settings") or {}
        return (f"simulated by this package (`{meta.get('simulator', '?')}` "
                f"{meta.get('version', '')}): robot `{cfg.get('robot', '?')}` as A0 with view "
                f"{cfg.get('robot_view', '?')}, simulated participants as A1 with view "
                f"{cfg.get('user_view', '?')}{_played_under(cfg)}, population "
                f"`{population_name(folder) or '?'}`{_summary(meta)} "
                f"(`{meta.get('population', '?')}`), seed {cfg.get('seed', '?')} (`{name}`)")
    if study.startswith("tmm-hai:"):
        return f"imported from the tmm-hai logs `{study.removeprefix('tmm-hai:')}`"
    header = _first_header(folder)
    meta = header.get("meta") if isinstance(header.get("meta"), dict) else {}
    if meta.get("server") == "overcooked_po.study":
        robot = meta.get("robot") if isinstance(meta.get("robot"), dict) else {}
        views = header.get("views") if isinstance(header.get("views"), dict) else {}
        return (f"recorded with the browser study (`overcooked_po.study` "
                f"{meta.get('version', '')}): robot `{robot.get('name', '?')}` as A0 with view "
                f"{views.get('agent_0', '?')}, people as A1 with view "
                f"{views.get('agent_1', '?')} (from the episode headers)")
    return ("recorded episodes (`overcooked_po.data.Recorder` or another recorder; the folder "
            "has no `study.json` or `import.json` and its episodes are not from the browser "
            "study)")


def population_name(study: str | Path) -> str | None:
    """The population spec (``NAME[:key=value,...]``) of a simulated study, from its
    ``study.json`` (``lp-noisy`` for studies made before populations had names); None for a
    study that was not simulated by this package."""
    try:
        meta = json.loads((Path(study) / "study.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(meta, dict):
        return None
    cfg = meta.get("settings") if isinstance(meta.get("settings"), dict) else {}
    return str(cfg.get("population") or "lp-noisy")


def _summary(meta: dict[str, Any]) -> str:
    text = meta.get("population_summary")
    return f" ({text})" if isinstance(text, str) and text else ""


def _played_under(settings: dict[str, Any]) -> str:
    """The clause ", playing under observation model X" when a study's settings name one."""
    obs = settings.get("observation")
    if obs is None:
        return ""
    text = obs if isinstance(obs, str) else json.dumps(obs, sort_keys=True)
    return f", playing under observation model `{text}`"


def _played_differently(study: str, observation: str) -> str:
    """The clause "; the study itself was played under `X`" when a simulated study's manifest
    (``study.json``; no entry: ``paper``) names another observation model than the one the
    evaluation used."""
    try:
        meta = read_json(Path(study) / "study.json", "study manifest", max_bytes=16 << 20,
                         allow_nan=True)
    except (OSError, ValueError):
        return ""
    cfg = meta.get("settings") if isinstance(meta, dict) else None
    played = (cfg.get("observation") if isinstance(cfg, dict) else None) or "paper"
    if played == observation:
        return ""
    return f"; the study itself was played under `{played}`"


def _first_header(folder: Path) -> dict[str, Any]:
    """The header (first line) of the first episode file under ``folder``; {} if none can be
    read."""
    import gzip

    from ..data.study import episode_files

    try:
        files = episode_files(folder) if folder.is_dir() else []
        if not files:
            return {}
        with open_regular(files[0], "episode file") as raw:  # a FIFO would block open()
            f = gzip.GzipFile(fileobj=raw) if files[0].name.endswith(".gz") else raw
            header = json.loads(f.readline(1 << 20))
    except (OSError, ValueError, EOFError):
        return {}
    return header if isinstance(header, dict) else {}


def _csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return write_atomic(path, buf.getvalue())


def _num(x: float) -> str:
    return "" if x is None or math.isnan(x) else f"{x:.6g}"


def write_csvs(s: Summary, out: str | Path) -> list[Path]:
    """The detail tables (:data:`CSV_FILES`) beside ``report.md``, each atomically."""
    out = Path(out)
    paths = []
    header, rows = view_table(s)
    paths.append(_csv(out / CSV_FILES[0], header, rows))
    paired = [("view", label, t) for label, t in s.paired_view_tests]
    paired += [("model", v, t) for v, t in s.paired_model_tests]
    paired += [("tracker", v, t) for v, t in s.paired_tracker_tests]
    paths.append(_csv(out / CSV_FILES[1], [
        "family", "condition_or_view", "a", "b", "n", "mean_a", "mean_b", "diff_b_minus_a",
        "diff_ci_lo", "diff_ci_hi", "dz", "t", "p_t", "p_t_holm", "w", "p_w", "p_w_holm",
        "degenerate", "tost_margin", "p_tost", "p_tost_holm"], [
        [fam, key, t.a, t.b, t.n, _num(t.mean_a), _num(t.mean_b), _num(t.diff), _num(t.lo),
         _num(t.hi), _num(t.dz), _num(t.t), _num(t.p_t), _num(t.p_t_holm), _num(t.w),
         _num(t.p_w), _num(t.p_w_holm), int(t.degenerate), _num(t.margin), _num(t.p_tost),
         _num(t.p_tost_holm)] for fam, key, t in paired]))
    unpaired = [("view", label, t) for label, t in s.view_tests]
    unpaired += [("model", v, t) for v, t in s.model_tests]
    unpaired += [("tracker", v, t) for v, t in s.tracker_tests]
    paths.append(_csv(out / CSV_FILES[2], [
        "family", "condition_or_view", "a", "b", "n_a", "n_b", "mean_a", "mean_b", "t", "p"], [
        [fam, key, t.a, t.b, t.n_a, t.n_b, _num(t.mean_a), _num(t.mean_b), _num(t.t),
         _num(t.p)] for fam, key, t in unpaired]))
    rows = []
    for source in ["true", *s.models]:
        for q in QUESTIONS:
            if (source, q.id) in s.confusion:
                labels, m = confusion_matrix(s, source, q.id)
                rows += [[source, q.id, labels[i], labels[j], int(m[i, j])]
                         for i, j in zip(*np.nonzero(m), strict=True)]
    paths.append(_csv(out / CSV_FILES[3], ["source", "question_id", "participant_option",
                                           "source_option", "count"], rows))
    fits = [(m, f) for m, f in s.mixed.items() if f is not None]
    if fits:
        paths.append(_csv(out / MIXED_CSV, [
            "model", "view_a", "view_b", "term", "estimate", "se", "ci_lo", "ci_hi", "p",
            "n_answers", "n_participants", "converged"], [
            [m, f.a, f.b, name, _num(est), _num(se), _num(lo), _num(hi), _num(p), f.n_answers,
             f.n_participants, int(f.converged)]
            for m, f in fits for name, est, se, lo, hi, p in f.terms]))
    return paths


def mixed_lines(s: Summary) -> list[str]:
    """The mixed model's verdict per belief model (see
    :class:`overcooked_po.evaluation.stats.MixedResult`)."""
    out = []
    for m, f in s.mixed.items():
        if f is None:
            out.append(f"- `{m}`: not fitted (the same score at every view for every "
                       "participant, or too few data).")
            continue
        p_text = "p < 0.001" if f.p < 0.001 else f"p = {_p(f.p)}"
        out.append(f"- `{m}`, {f.a} to {f.b}: {f.effect:+.3f} [{f.lo:+.3f}, {f.hi:+.3f}] "
                   f"({p_text}, {f.n_answers} answers of {f.n_participants} "
                   f"participants{'' if f.converged else ', did not converge'}): "
                   f"**{f.verdict()}** (equivalence margin +/-{EQUIVALENCE_MARGIN:.2f}).")
    return out


def write_report(s: Summary, out: str | Path, figures: Sequence[Path], *,
                 study: str, settings: dict[str, Any], problems: Sequence[Any] = (),
                 usage: dict | None = None, timing: str = "",
                 calibration: Sequence[str] = ()) -> Path:
    """Write ``report.md`` into ``out`` (figures embedded by relative path) and the detail
    tables :data:`CSV_FILES` beside it, atomically; the report's path. ``calibration``: the
    lines of the calibration section (:func:`overcooked_po.evaluation.calibration.
    write_calibration`), placed after the study software's section."""
    out = Path(out)
    ref = s.reference
    write_csvs(s, out)
    observation = settings.get("observation") or "paper"
    L = [f"# Belief-model evaluation on `{study}`", ""]
    L += ["## Data", "",
          f"- Source: {data_source(study, settings)}.",
          f"- {len(s.participants)} participants, {len(s.layouts)} layouts "
          f"({', '.join(s.layouts)}), {s.n_answers} scored SA answers.",
          f"- Observation model: `{observation}`{_played_differently(study, observation)}.",
          f"- Compared: trackers {', '.join(f'`{t}`' for t in s.trackers) or 'none'}; models "
          f"{', '.join(f'`{m}`' for m in s.models) or 'none'}; robot views "
          f"{', '.join(s.views)} (reference **{ref}**); user view "
          f"{settings.get('user_view')}.",
          "- Statistics: every mean is over participants (each participant's mean over their "
          f"answers in that condition); brackets are 95 % bootstrap intervals (seed {s.seed}). "
          "Views, trackers and models are compared within participants: paired t-test and "
          "Wilcoxon signed-rank test, Holm-corrected across the views compared, with Cohen's "
          "dz and the paired difference b - a. A comparison where every participant scores "
          "the same in both conditions is reported as not testable.",
          "- Metrics ([rules](docs/rules.md#metrics)): **pred agreement** scores the "
          "participant's option against the fact behind `pred`'s LP answer "
          "([rules](docs/rules.md#answers)), `pred_vs_participant` rows; **model agreement** "
          "scores a model's option against the participant's option "
          "(`overcooked_po.evaluation.models.option_score`), `model_vs_participant` rows; "
          "**robot accuracy** is `robot` against the truth.",
          f"- Details beside this file: {', '.join(f'`{c}`' for c in CSV_FILES)} and "
          "`scores.csv`.", ""]
    population = population_name(study)
    L += ["## Headline", ""]
    if population:
        L += [f"On simulated participants (population `{population}`"
              f"{', calibrated to the paper' if population == 'lp-noisy' else ''}), not "
              "people:", ""]
    L += [f"- {line}" for line in informative_lines(s)]
    L += [f"- {line}" for line in headline(s)] + [""]
    L += controls_section(s, study)

    L += ["## Participants vs truth", ""]
    medians = {lay: _median(s.round_scores("participant_vs_true", lay)) for lay in s.layouts}
    L += _table(["layout", "mean", "median", "min", "max", "n"], [
        [lay, _f(_mean(v)), _f(medians[lay]), _f(min(v) if v else math.nan),
         _f(max(v) if v else math.nan), len(v)]
        for lay in s.layouts for v in [s.round_scores("participant_vs_true", lay)]])
    L += ["", f"![participants vs truth]({FIGURES[0]})", ""]
    known = [m for m in medians.values() if not math.isnan(m)]
    if known:
        easiest = max(medians, key=lambda k: -1 if math.isnan(medians[k]) else medians[k])
        L += [f"The paper saw broad distributions with similar medians, the third graded layout "
              f"looking easier. Here the medians range from {_f(min(known))} to "
              f"{_f(max(known))}, highest on {easiest}.", ""]

    L += ["## H1: does a full-view LP model agree with the participants?", ""]
    lo, hi = PAPER["lp_full_vs_users"]
    for t in s.trackers:
        st = s.stat("pred_vs_participant", ref, t)
        where = "inside" if lo <= st.mean <= hi else "outside"
        L.append(f"- pred agreement ({t}) at {ref}: {_ci(st)}, {where} the paper's "
                 f"B^LP range of {lo:.0%}-{hi:.0%}.")
        L.append(f"  `pred` vs truth at {ref}: {_ci(s.stat('pred_vs_true', ref, t))}; "
                 f"participants vs truth: {_ci(s.stat('participant_vs_true'))}.")
    L += ["", f"![pred agreement]({FIGURES[1]})", ""]
    L += _histogram(s)

    L += ["## H2: does pred agreement drop with the robot's view?", ""]
    for t in s.trackers:
        for cmp, what in (("robot_vs_true", "robot accuracy"),
                          ("pred_vs_participant", "pred agreement")):
            means = {v: s.stat(cmp, v, t).mean for v in s.views}
            known = {v: m for v, m in means.items() if not math.isnan(m)}
            if not known:
                continue
            lo_v, hi_v = min(known, key=known.get), max(known, key=known.get)
            spread = known[hi_v] - known[lo_v]
            L.append(f"- {what} ({t}): " + (
                f"the same at every robot view ({_f(known[hi_v])})" if spread < 1e-9 else
                f"from {_f(known[lo_v])} ({lo_v}) to {_f(known[hi_v])} ({hi_v})") + ".")
    for t in s.trackers:
        tests = [x for label, x in s.paired_view_tests if label == f"pred ({t}) vs participant"]
        if tests:
            L.append(f"- pred agreement ({t}): {_paired_verdict(tests, ref)}.")
    L += ["", f"![scores across views]({FIGURES[2]})", ""]
    if s.paired_view_tests:
        L += [f"Paired tests per participant, {ref} (a) against each reduced view (b); the "
              f"means per view are in `{CSV_FILES[0]}`:", ""]
        L += _table(["condition", "view", *_PAIRED_HEADER],
                    [[label, t.b, *_paired_cells(t)] for label, t in s.paired_view_tests])
        L.append("")
    if s.mixed:
        L += ["Answer-level linear mixed model over every view (statsmodels `MixedLM`: score "
              "~ view narrowing + layout + question category, random intercept and narrowing "
              "slope per "
              "participant; narrowing is 0 at the reference view and 1 at the narrowest, "
              "linear in the cells of open floor lost between; estimates in "
              f"`{MIXED_CSV}`), the modelled change from {ref} to the narrowest view; **lower** / "
              "**higher** when the 95 % interval excludes 0, **equivalent** when it lies "
              "inside the margin, else **inconclusive**:", ""]
        L += mixed_lines(s) + [""]
    if s.view_tests:
        for t in s.trackers:
            tests = [x for label, x in s.view_tests if label == f"pred ({t}) vs participant"]
            below = [x.b for x in tests if not math.isnan(x.p) and x.p <= PAPER["view_drop_p"]]
            L.append(f"- As in the paper (two-sample `scipy.stats.ttest_ind`, unpaired), "
                     f"pred agreement ({t}): p <= {PAPER['view_drop_p']} for {len(below)} of "
                     f"{len(tests)} reduced views"
                     f"{' (' + ', '.join(below) + ')' if below else ''}; the paper found no "
                     f"significant drop from full to low view (p > {PAPER['view_drop_p']}).")
        L += [f"  Every unpaired test is in `{CSV_FILES[2]}`.", ""]

    if len(s.trackers) > 1 or len(s.models) > 1:
        L += ["## Models compared", ""]
        if s.paired_model_tests:
            L += ["Model agreement, model against model, paired per "
                  "participant, Holm-corrected across views:", ""]
            L += _table(["view", "a", "b", *_PAIRED_HEADER],
                        [[v, t.a, t.b, *_paired_cells(t)] for v, t in s.paired_model_tests])
            L.append("")
        L += _tracker_verdict(s)
        L += [f"![models per view]({FIGURES[3]})", ""]

    llm = [m for m in s.models if m == "llm"]
    if llm:
        L += ["## B^LP+LLM", ""]
        for v, anchor in (("O9", PAPER["llm_o9"]), ("O4", PAPER["llm_o4"])):
            if v in s.views:
                st = s.model_stat(v, "llm")
                L.append(f"- llm at {v}: {_ci(st)} over {st.answers} answers (paper: "
                         f"{anchor} over n = {PAPER['llm_n']} answers).")
        if usage and "llm" in usage:
            L.append(f"- usage: {_usage_text(usage['llm'])}.")
        L.append("")

    L += tmm_hai_section(s, out, population)
    L += list(calibration)

    confusions = [(source, f"confusion_{_slug(source)}.png")
                  for source in ["true", *s.belief_models]]
    confusions = [(src, name) for src, name in confusions if any(p.name == name for p in figures)]
    if confusions:
        L += ["## Confusion matrices", "",
              f"Participant's option (rows) against the truth's or a model's at {ref}; the "
              f"counts are in `{CSV_FILES[3]}`.", ""]
        for source, name in confusions:
            L += [f"![confusion {source}]({name})", ""]

    if timing:
        L += ["## Run", "", timing, ""]
    L += ["## Problems", ""]
    L += [f"- {p}" for p in problems] if problems else ["None: every file was scored."]
    L.append("")
    return write_atomic(out / "report.md", "\n".join(L))


#: The study software as it ran, and the figure of the defects section.
STUDY_MODEL = "tmm-hai-shared"
TMM_HAI_FIGURE = "tmm_hai_views.png"


class _Drop(NamedTuple):
    """Whether a model's model agreement drops from the reference view (paired tests, Holm across
    the reduced views) and what the paper's unpaired test says."""

    verdict: str  # "it drops", "no significant drop" or "not testable"
    drop: float  # reference mean - lowest reduced-view mean
    worst: str | None  # that view
    below: int  # reduced views significantly below the reference, paired t, Holm p < 0.05
    below_paper: int  # the same with the paper's unpaired t-test, p < 0.05
    tested: int  # reduced views scored
    lowest: PairedTest | None  # the paired test with the smallest Holm p


def _view_drop(s: Summary, model: str) -> _Drop:
    """A model's drop in model agreement from the reference view (see :class:`_Drop`)."""
    ref = s.reference
    tests = [t for label, t in s.paired_view_tests if label == f"model {model} vs participant"
             and not math.isnan(t.mean_b)]
    base = s.model_scores(ref, model)
    worst = min(tests, key=lambda t: t.mean_b, default=None)
    below = sum(t.significant and t.diff < 0 for t in tests)
    paper = [ttest(ref, base, t.b, s.model_scores(t.b, model)) for t in tests]
    below_paper = sum(t.significant and t.mean_b < t.mean_a for t in paper)
    if below:
        verdict = "it drops"
    elif tests and all(t.degenerate for t in tests):
        verdict = "not testable"
    else:
        verdict = "no significant drop"
    drop = s.model_stat(ref, model).mean - worst.mean_b if worst else math.nan
    return _Drop(verdict, drop, worst.b if worst else None, below, below_paper, len(tests),
                 _smallest(tests))


def tmm_hai_section(s: Summary, out: str | Path, population: str | None = None) -> list[str]:
    """The report section on the study software (``tmm-hai-*`` models): does its model
    agreement drop with the robot's view (H2: paired tests per
    participant, Holm-corrected across the reduced views; the paper's unpaired t-test beside
    them), and which defect, fixed alone, changes that answer; draws ``tmm_hai_views.png``
    into ``out``. Empty without the ``tmm-hai-shared`` model or with fewer than two views."""
    if STUDY_MODEL not in s.models or len(s.views) < 2 or s.reference is None:
        return []
    fixes = [m for m in s.models if m.startswith("tmm-hai-fix-")]
    # tmm-hai is tmm-hai-fix-shared-belief under another name
    same = "tmm-hai-fix-shared-belief" in fixes
    others = [m for m in ("tmm-hai", "paper-lp", "lp") if m in s.models
              and not (m == "tmm-hai" and same)]
    ref = s.reference
    drops = {m: _view_drop(s, m) for m in [STUDY_MODEL, *fixes, *others]}

    def text(m: str) -> str:
        d = drops[m]
        if d.worst is None:
            return "no reduced view scored"
        out = (f"from {_f(s.model_stat(ref, m).mean)} at {ref} to "
               f"{_f(s.model_stat(d.worst, m).mean)} at {d.worst} (a drop of {d.drop:.3f}); "
               f"significantly lower at {d.below} of {d.tested} reduced views (paired t, "
               f"Holm p < 0.05")
        if d.lowest is not None:
            out += (f"; smallest Holm p = {_p(d.lowest.p_t_holm)} at {d.lowest.b}, b - a = "
                    f"{d.lowest.diff:+.3f} [{d.lowest.lo:+.3f}, {d.lowest.hi:+.3f}], dz = "
                    f"{_f(d.lowest.dz, 2)}")
        elif d.verdict == "not testable":
            out += "; every participant scores the same at every view: not testable"
        return out + f"; as in the paper, unpaired t: {d.below_paper})"

    base = drops[STUDY_MODEL]
    L = ["## The study software and its defects", "",
         f"`{STUDY_MODEL}` is the authors' study software as it ran "
         "([rules](docs/rules.md#authors-software): its three-model chain with one shared "
         "robot/pred belief and its grader's answer rules); each "
         "`tmm-hai-fix-<defect>` is the same with one defect fixed, `tmm-hai` with independent "
         "beliefs. Model agreement ([rules](docs/rules.md#metrics)) is each model's option "
         "against the participant's; views are "
         f"compared with {ref} within participants.", "",
         f"- H2 with the study software as it was: model agreement {text(STUDY_MODEL)}: "
         f"**{base.verdict}** with the robot's view."]
    for m in fixes:
        d = drops[m]
        change = "changes the answer" if d.verdict != base.verdict else "keeps the answer"
        L.append(f"- `{m}` {change} ({d.verdict}): {text(m)}; the drop changes by "
                 f"{d.drop - base.drop:+.3f}.")
    L += ["", f"Reduced views below {ref}, out of {base.tested}: paired t-test with Holm "
          "correction (the verdict) and, as in the paper, the unpaired `scipy.stats.ttest_ind` "
          "(p < 0.05, uncorrected):", ""]
    L += _table(["model", "verdict", "paired (Holm)", "as in the paper (unpaired)"],
                [[f"`{k}`", d.verdict, d.below, d.below_paper] for k, d in drops.items()])
    header = ["view", STUDY_MODEL, *fixes, *others]
    rows = [[v] + [_f(s.model_stat(v, m).mean) for m in header[1:]] for v in s.views]
    L += [""] + _table(header, rows) + ["", f"![study software by view]({TMM_HAI_FIGURE})", ""]
    L += _grader_lines(s, [m for m in header[1:] if m.startswith("tmm-hai")])
    _tmm_hai_figure(s, out, fixes, others, population)
    return L


def _tmm_hai_figure(s: Summary, out: str | Path, fixes: Sequence[str], others: Sequence[str],
                    population: str | None) -> None:
    """``tmm_hai_views.png``: model agreement (the option score) of the study software, each
    defect fixed alone and the LP models by robot view, with 95 % intervals, over the
    ``base-rate`` and ``ceiling`` controls as bands."""
    plt = _plt()
    views, x = view_positions(s.views)
    study = [s.model_stat(v, STUDY_MODEL).mean for v in views]
    series = []
    for m in fixes:
        y = [s.model_stat(v, m).mean for v in views]
        series.append((m, f"study, {m.removeprefix('tmm-hai-fix-')} fixed" + (
            " (= study)" if np.allclose(y, study, equal_nan=True) else ""), None))
    series += [(m, m, None) for m in others]
    series.append((STUDY_MODEL, f"study software ({STUDY_MODEL})", "black"))
    n = max(s.model_stat(v, m).n for m, _, _ in series for v in views)
    with plt.rc_context(_rc()):
        fig, ax = plt.subplots(figsize=(7.0, 4.6), layout="constrained")
        for k, (m, label, colour) in enumerate(series):
            values = [(st.mean, st.lo, st.hi) for st in (s.model_stat(v, m) for v in views)]
            colour = colour or _COLORS[k % len(_COLORS)]
            handle = _draw_intervals(ax, x, views, values, colour,
                                     0.08 * (k - (len(series) - 1) / 2))
            handle.set_label(label)
        for name, colour in BANDS.items():  # the controls use no view: one level each
            st = s.model_stat(s.reference, name) if name in s.models else None
            if st is None or math.isnan(st.mean):
                continue
            ax.axhspan(st.lo, st.hi, color=colour, alpha=0.18, lw=0, zorder=0,
                       label=f"{name} (control): mean and 95 % CI")
            ax.axhline(st.mean, color=colour, lw=0.8, ls="--", zorder=0)
        ax.set_xticks(x, views)
        ax.set_ylim(0, 1)
        ax.set_ylabel("model agreement (option score)")
        ax.set_title("Model agreement of the study software by robot view"
                     + (",\neach defect fixed alone" if fixes else "")
                     + (", and the LP models" if any(m != "tmm-hai" for m in others) else ""))
        ax.grid(axis="y", alpha=0.3)
        who = (f"simulated participants, population {population}" if population
               else "participants")
        ax.set_xlabel("robot view (grouped by shape, radius in cells)")
        fig.legend(loc="outside lower center", frameon=False, ncols=2, title_fontsize=8,
                   title=f"mean over n = {n} {who}, 95 % bootstrap CI;\nscore: the option "
                   "score of every model (the grader's score is in the report's table)")
    png = io.BytesIO()
    fig.savefig(png, dpi=200, format="png", bbox_inches="tight")
    plt.close(fig)
    write_atomic(Path(out) / TMM_HAI_FIGURE, png.getvalue())


def _grader_lines(s: Summary, models: Sequence[str]) -> list[str]:
    """The study software's models scored as the authors' grader scored them (the
    ``grader_score`` column) beside the option score, by view, and H2 under that scoring."""
    ref = s.reference
    models = [m for m in models if not math.isnan(s.grader_stat(ref, m).mean)]
    if not models:
        return []
    header = ["view"] + [f"{m} ({k})" for m in models for k in ("option", "grader")]
    rows = [[v] + [_f(st.mean) for m in models for st in (s.model_stat(v, m),
                                                           s.grader_stat(v, m))]
            for v in s.views]
    L = ["Scored as the authors' grader scored them (`grader_score`: its `score_response`, "
         "which reads a location by its fine region and never credits \"None available\"; "
         "`sa.tmm_hai.grader_score`) beside the option score used for every model:", ""]
    L += _table(header, rows) + [""]
    if STUDY_MODEL in models:
        key = (GRADER, s.model_trackers[STUDY_MODEL], STUDY_MODEL)
        base = s.per_participant.get((key[0], ref, *key[1:]), {})
        tests = holm_adjust([paired_test(ref, base, v, s.per_participant.get(
            (key[0], v, *key[1:]), {}), s.seed) for v in s.views if v != ref])
        below = sum(t.significant and t.diff < 0 for t in tests)
        L += [f"- H2 under the grader's scoring: `{STUDY_MODEL}` is significantly lower at "
              f"{below} of {len(tests)} reduced views (paired t, Holm p < 0.05).", ""]
    return L


def _tracker_verdict(s: Summary) -> list[str]:
    pairs = [(v, t) for v, t in s.paired_tracker_tests if {t.a, t.b} == {"lp", "paper-lp"}]
    if not pairs:
        return []
    diff = [t.diff * (1 if t.b == "lp" else -1) for _, t in pairs if not math.isnan(t.diff)]
    if not diff:
        return []
    sig = [v for v, t in pairs if t.significant]
    same = [v for v, t in pairs if t.degenerate]
    return [f"- `lp` minus `paper-lp` (pred agreement, paired per participant): "
            f"mean difference {np.mean(diff):+.3f} across views (from {min(diff):+.3f} to "
            f"{max(diff):+.3f}); significant (paired t, Holm p < 0.05) at {len(sig)} of "
            f"{len(pairs)} views{' (' + ', '.join(sig) + ')' if sig else ''}"
            f"{'; identical for every participant at ' + ', '.join(same) if same else ''}; "
            f"per view in `{CSV_FILES[1]}`.", ""]


def _histogram(s: Summary) -> list[str]:
    tracker = "paper-lp" if "paper-lp" in s.trackers else (s.trackers[0] if s.trackers else None)
    if tracker is None:
        return []
    scores = s.scores("pred_vs_participant", s.reference, tracker)
    bins = [(round(b / 10, 1), round(b / 10 + 0.1, 1)) for b in range(10)]
    ours = {b: sum(b[0] <= x < b[1] or (b[1] == 1.0 and x == 1.0) for x in scores)
            for b in bins}
    rows = [[f"{a:.1f}-{b:.1f}", PAPER["user_histogram"].get((a, b), 0), ours[a, b]]
            for a, b in bins]
    return [f"Per-participant pred agreement ({tracker}, {s.reference}; "
            f"{len(scores)} participants; the paper: 29 users):", ""] + \
        _table(["score", "paper (users)", "here (participants)"], rows) + [""]
