"""Summaries and significance tests of a sweep's rows.

The unit of every mean, confidence interval and t-test is the participant: a participant's
score in a condition is the mean over all their scored answers in it (all layouts), so each
participant counts once whatever the number of questions they answered. Confidence intervals
are 95 % percentile bootstraps over participants (seeded).

Robot views, trackers and models are within-participant factors, so the main tests are paired
by participant (:func:`paired_test`): a paired t-test (``scipy.stats.ttest_rel``) and a
Wilcoxon signed-rank test (``scipy.stats.wilcoxon``), both two-sided, Holm-corrected across
the views compared (:func:`holm`), with Cohen's dz and the mean paired difference with its
95 % bootstrap interval. A comparison whose paired differences are all zero is degenerate: it
has no p-value and is left out of the Holm family. The paper's two-sample t-tests
(``scipy.stats.ttest_ind``, equal variances, two-sided) are kept for reproduction ("as in the
paper").
"""

from __future__ import annotations

import math
import warnings
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..sa import QUESTIONS
from ..visibility import View
from .controls import CONTROL_TRACKER, is_control
from .sweep import COLUMNS

__all__ = [
    "PAPER",
    "PairedTest",
    "Stat",
    "Summary",
    "TTest",
    "EQUIVALENCE_MARGIN",
    "bootstrap_ci",
    "holm",
    "min_detectable_dz",
    "tost_paired",
    "paired_test",
    "reference_view",
    "summarize",
    "ttest",
]

_C = {c: i for i, c in enumerate(COLUMNS)}
P, L, Q, PO, VIEW, TRACKER, MODEL, CMP, SCORE, OPT, REF = (
    _C["participant"], _C["layout"], _C["question_id"], _C["participant_option"],
    _C["robot_view"], _C["tracker"], _C["model"], _C["comparison"], _C["score"], _C["option"],
    _C["reference_option"],
)
GS = _C["grader_score"]
#: The summary key (in place of a comparison) of the ``grader_score`` of model rows.
GRADER = "grader_vs_participant"

#: What the paper reports (docs/rules.md#paper-figures), for the report to compare against.
PAPER = {
    "lp_full_vs_users": (0.55, 0.75),
    "view_drop_p": 0.1,
    "llm_o9": 0.75,
    "llm_o4": 0.575,
    "llm_n": 40,
    "user_histogram": {
        (0.2, 0.3): 1, (0.3, 0.4): 3, (0.4, 0.5): 2, (0.5, 0.6): 10, (0.6, 0.7): 9,
        (0.7, 0.8): 2, (0.8, 0.9): 2,
    },
}


class Stat(NamedTuple):
    """A mean over participants with its 95 % bootstrap interval; ``n`` participants and
    ``answers`` scored answers behind it."""

    mean: float
    lo: float
    hi: float
    n: int
    answers: int


class TTest(NamedTuple):
    """A two-sample t-test of per-participant scores: ``a`` against ``b``."""

    a: str
    b: str
    mean_a: float
    mean_b: float
    t: float
    p: float
    n_a: int
    n_b: int

    @property
    def significant(self) -> bool:
        """p < 0.05."""
        return not math.isnan(self.p) and self.p < 0.05


def bootstrap_ci(values: Sequence[float], seed: int = 0, n: int = 2000) -> tuple[float, float]:
    """The 95 % percentile bootstrap interval of the mean (NaN for no values)."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1:
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(n, len(x)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def ttest(a_label: str, a: Sequence[float], b_label: str, b: Sequence[float]) -> TTest:
    """``scipy.stats.ttest_ind`` of two samples (NaN t and p when either has < 2 values or
    both are constant)."""
    from scipy import stats

    mean_a = float(np.mean(a)) if len(a) else math.nan
    mean_b = float(np.mean(b)) if len(b) else math.nan
    if len(a) < 2 or len(b) < 2:
        return TTest(a_label, b_label, mean_a, mean_b, math.nan, math.nan, len(a), len(b))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = stats.ttest_ind(a, b)
    return TTest(a_label, b_label, mean_a, mean_b, float(res.statistic), float(res.pvalue),
                 len(a), len(b))


class PairedTest(NamedTuple):
    """A paired comparison of per-participant scores, ``b`` minus ``a`` over the ``n``
    participants scored in both.

    ``diff`` is the mean paired difference with its 95 % bootstrap interval ``lo``..``hi``;
    ``dz`` is Cohen's dz (mean difference / SD of the differences, ddof 1); ``t``/``p_t`` the
    paired t-test, ``w``/``p_w`` the Wilcoxon signed-rank test; ``p_t_holm``/``p_w_holm``
    the Holm-adjusted p-values within the test's family (NaN until :func:`holm_adjust`).
    ``degenerate``: every difference is zero, so there is nothing to test (all p NaN).
    ``p_tost`` is the equivalence test (two one-sided paired t-tests, TOST) of
    ``|b - a| < margin`` (``margin`` in score units, :data:`EQUIVALENCE_MARGIN` by default);
    ``p_tost_holm`` its Holm-adjusted value within the family. A degenerate comparison (all
    differences zero) is equivalent by construction (``p_tost`` 0).
    """

    a: str
    b: str
    mean_a: float
    mean_b: float
    n: int
    diff: float
    lo: float
    hi: float
    dz: float
    t: float
    p_t: float
    w: float
    p_w: float
    degenerate: bool
    p_t_holm: float = math.nan
    p_w_holm: float = math.nan
    margin: float = math.nan
    p_tost: float = math.nan
    p_tost_holm: float = math.nan

    @property
    def p(self) -> float:
        """The Holm-adjusted paired t-test p-value."""
        return self.p_t_holm

    @property
    def significant(self) -> bool:
        """Holm-adjusted paired t-test p < 0.05."""
        return not math.isnan(self.p_t_holm) and self.p_t_holm < 0.05

    @property
    def equivalent(self) -> bool:
        """Holm-adjusted TOST p < 0.05: the difference lies within +/- ``margin``."""
        return self.degenerate or (not math.isnan(self.p_tost_holm)
                                   and self.p_tost_holm < 0.05)


#: The default equivalence margin of the TOST (score units: a mean SA score in 0..1).
EQUIVALENCE_MARGIN = 0.05


def tost_paired(d: Sequence[float], margin: float = EQUIVALENCE_MARGIN) -> float:
    """The TOST p-value (the larger of the two one-sided paired t-test p-values) for the
    paired differences ``d`` lying within ``(-margin, +margin)``; NaN with fewer than 2
    differences or no spread."""
    from statsmodels.stats.weightstats import ttost_paired

    d = np.asarray(d, dtype=float)
    if len(d) < 2 or float(d.std(ddof=1)) < 1e-12:
        return math.nan
    return float(ttost_paired(d, np.zeros_like(d), -margin, margin)[0])


def min_detectable_dz(n: int, family: int, alpha: float = 0.05, power: float = 0.8) -> float:
    """The smallest effect (Cohen's dz) a two-sided paired t-test over ``n`` participants
    detects with probability ``power`` at the strictest Holm threshold of a family of
    ``family`` tests (``alpha / family``); statsmodels' ``TTestPower``. NaN for n < 2."""
    from statsmodels.stats.power import TTestPower

    if n < 2 or family < 1:
        return math.nan
    return float(TTestPower().solve_power(effect_size=None, nobs=n, alpha=alpha / family,
                                          power=power, alternative="two-sided"))


def paired_test(a_label: str, a: dict[str, float], b_label: str, b: dict[str, float],
                seed: int = 0, margin: float = EQUIVALENCE_MARGIN) -> PairedTest:
    """Paired t-test, Wilcoxon signed-rank test, dz and bootstrap interval of ``b - a``
    over the participants (keys) present in both. Fewer than 2 pairs give NaN statistics."""
    from scipy import stats

    keys = [k for k in a if k in b]
    x = np.array([a[k] for k in keys], dtype=float)
    y = np.array([b[k] for k in keys], dtype=float)
    d = y - x
    n = len(d)
    mean_a = float(x.mean()) if n else math.nan
    mean_b = float(y.mean()) if n else math.nan
    diff = float(d.mean()) if n else math.nan
    lo, hi = bootstrap_ci(d, seed)
    nan = math.nan
    degenerate = n > 0 and bool(np.all(np.abs(d) < 1e-12))
    if n < 2 or degenerate:
        return PairedTest(a_label, b_label, mean_a, mean_b, n, diff, lo, hi, nan, nan, nan,
                          nan, nan, degenerate, margin=margin, p_tost=0.0 if degenerate else nan)
    sd = float(d.std(ddof=1))
    dz = diff / sd if sd > 1e-12 else math.copysign(math.inf, diff)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rt = stats.ttest_rel(y, x)
        rw = stats.wilcoxon(y, x)
    return PairedTest(a_label, b_label, mean_a, mean_b, n, diff, lo, hi, float(dz),
                      float(rt.statistic), float(rt.pvalue), float(rw.statistic),
                      float(rw.pvalue), False, margin=margin, p_tost=tost_paired(d, margin))


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values, in input order; NaN entries stay NaN and are not
    counted in the family."""
    idx = [i for i, p in enumerate(pvalues) if not math.isnan(p)]
    m = len(idx)
    out = [math.nan] * len(pvalues)
    running = 0.0
    for rank, i in enumerate(sorted(idx, key=lambda i: pvalues[i])):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        out[i] = running
    return out


def holm_adjust(tests: Sequence[PairedTest]) -> list[PairedTest]:
    """The tests with ``p_t_holm``, ``p_w_holm`` and ``p_tost_holm`` set, the tests forming
    one family (a degenerate test keeps ``p_tost_holm`` 0)."""
    pt = holm([t.p_t for t in tests])
    pw = holm([t.p_w for t in tests])
    pe = holm([math.nan if t.degenerate else t.p_tost for t in tests])
    return [t._replace(p_t_holm=a, p_w_holm=b, p_tost_holm=0.0 if t.degenerate else e)
            for t, a, b, e in zip(tests, pt, pw, pe, strict=True)]


def reference_view(views: Sequence[str]) -> str | None:
    """The full-view condition the reduced views are tested against: ``full`` if swept, else
    ``O9`` (the paper's "full" on an 11x5 board), else the first view."""
    for v in ("full", "O9"):
        if v in views:
            return v
    return views[0] if views else None


def _first_seen(values: Iterable[Any]) -> list[Any]:
    return list(dict.fromkeys(v for v in values if v != ""))


def category_options(question_id: str) -> list[str]:
    """Every option of a question category over its variants, in the bank's order."""
    q = next(q for q in QUESTIONS if q.id == question_id)
    return list(dict.fromkeys(o for v in q.variants for o in q.options_for(v)))


@dataclass
class Summary:
    """What the report needs from the rows (see the module docstring for the statistics).

    ``per_participant[(comparison, view, tracker, model)]`` maps participant -> mean score
    (comparison :data:`GRADER` for the ``grader_score`` of the study software's models);
    ``per_round[...]`` the same per ``(participant, layout)``; ``stats`` holds the
    :class:`Stat` of every such key.
    """

    participants: list[str]
    layouts: list[str]
    views: list[str]
    trackers: list[str]
    models: list[str]
    n_answers: int
    reference: str | None
    seed: int
    model_trackers: dict[str, str] = field(default_factory=dict)
    per_participant: dict[tuple, dict[str, float]] = field(default_factory=dict)
    per_round: dict[tuple, dict[tuple[str, str], float]] = field(default_factory=dict)
    answers: dict[tuple, int] = field(default_factory=dict)
    stats: dict[tuple, Stat] = field(default_factory=dict)
    view_tests: list[tuple[str, TTest]] = field(default_factory=list)
    model_tests: list[tuple[str, TTest]] = field(default_factory=list)
    tracker_tests: list[tuple[str, TTest]] = field(default_factory=list)
    paired_view_tests: list[tuple[str, PairedTest]] = field(default_factory=list)
    paired_model_tests: list[tuple[str, PairedTest]] = field(default_factory=list)
    paired_tracker_tests: list[tuple[str, PairedTest]] = field(default_factory=list)
    confusion: dict[tuple[str, str], dict[tuple[str, str], int]] = field(default_factory=dict)
    #: Per belief model, the answer-level mixed model of the reference against the last view
    #: (:func:`mixed_view_model`); None where it cannot be fitted.
    mixed: dict[str, MixedResult | None] = field(default_factory=dict)
    #: The same summary over the informative probes only
    #: (:mod:`overcooked_po.evaluation.probes`), when the probes were marked.
    informative: Summary | None = None
    #: How many SA records were marked with each reason ("" informative).
    probe_reasons: dict[str, int] = field(default_factory=dict)

    @property
    def belief_models(self) -> list[str]:
        """The models that are not controls, in order."""
        return [m for m in self.models if not is_control(m)]

    @property
    def controls(self) -> list[str]:
        """The controls scored (:mod:`overcooked_po.evaluation.controls`), in order."""
        return [m for m in self.models if is_control(m)]

    def stat(self, comparison: str, view: str = "", tracker: str = "", model: str = "") -> Stat:
        """The :class:`Stat` of one condition (NaN mean when it has no rows)."""
        return self.stats.get((comparison, view, tracker, model),
                              Stat(math.nan, math.nan, math.nan, 0, 0))

    def scores(self, comparison: str, view: str = "", tracker: str = "",
               model: str = "") -> list[float]:
        """Per-participant scores of one condition, in participant order."""
        d = self.per_participant.get((comparison, view, tracker, model), {})
        return [d[p] for p in self.participants if p in d]

    def stats_over(self, comparison: str, tracker: str = "", model: str = "") -> list[Stat]:
        """The :class:`Stat` of a condition at every robot view, in view order."""
        return [self.stat(comparison, v, tracker, model) for v in self.views]

    def model_scores(self, view: str, model: str) -> list[float]:
        """Per-participant ``model_vs_participant`` scores of a model at a view."""
        return self.scores("model_vs_participant", view, self.model_trackers[model], model)

    def model_stat(self, view: str, model: str) -> Stat:
        """The :class:`Stat` of a model against the participants at a view."""
        return self.stat("model_vs_participant", view, self.model_trackers[model], model)

    def grader_stat(self, view: str, model: str) -> Stat:
        """The :class:`Stat` of a model's ``grader_score`` (the authors' grader's scoring) at
        a view (NaN mean for a model without one)."""
        return self.stat(GRADER, view, self.model_trackers.get(model, ""), model)

    def round_scores(self, comparison: str, layout: str, view: str = "", tracker: str = "",
                     model: str = "") -> list[float]:
        """Per-participant scores of one condition on one layout."""
        d = self.per_round.get((comparison, view, tracker, model), {})
        return [d[p, layout] for p in self.participants if (p, layout) in d]


def summarize(rows: Sequence[Sequence[Any]], seed: int = 0) -> Summary:
    """Means, intervals, paired and unpaired tests, and confusion counts of a sweep's
    rows."""
    sums: dict[tuple, dict[Any, list[float]]] = defaultdict(lambda: defaultdict(list))
    rounds: dict[tuple, dict[Any, list[float]]] = defaultdict(lambda: defaultdict(list))
    confusion: dict[tuple[str, str], dict[tuple[str, str], int]] = defaultdict(
        lambda: defaultdict(int))
    participants = _first_seen(r[P] for r in rows)
    layouts = _first_seen(r[L] for r in rows)
    views = _first_seen(r[VIEW] for r in rows)
    trackers = [t for t in _first_seen(r[TRACKER] for r in rows) if t != CONTROL_TRACKER]
    models = _first_seen(r[MODEL] for r in rows)
    reference = reference_view(views)
    n_answers = 0
    for r in rows:
        key = (r[CMP], r[VIEW], r[TRACKER], r[MODEL])
        s = float(r[SCORE])
        sums[key][r[P]].append(s)
        rounds[key][r[P], r[L]].append(s)
        if len(r) > GS and r[GS] not in ("", None):
            graded = (GRADER, r[VIEW], r[TRACKER], r[MODEL])
            sums[graded][r[P]].append(float(r[GS]))
            rounds[graded][r[P], r[L]].append(float(r[GS]))
        cmp = r[CMP]
        if cmp == "participant_vs_true":
            n_answers += 1
            confusion["true", r[Q]][r[PO] or "(no answer)", r[REF]] += 1
        elif cmp == "model_vs_participant" and r[VIEW] == reference \
                and r[TRACKER] != CONTROL_TRACKER:
            confusion[r[MODEL], r[Q]][r[PO] or "(no answer)", r[OPT] or "(unparsed)"] += 1
    summary = Summary(participants, layouts, views, trackers, models, n_answers, reference, seed)
    summary.model_trackers = {k[3]: k[2] for k in sums if k[0] == "model_vs_participant"}
    for key, by_p in sums.items():
        means = {p: float(np.mean(v)) for p, v in by_p.items()}
        summary.per_participant[key] = means
        summary.per_round[key] = {k: float(np.mean(v)) for k, v in rounds[key].items()}
        summary.answers[key] = sum(len(v) for v in by_p.values())
        values = [means[p] for p in participants if p in means]
        lo, hi = bootstrap_ci(values, seed)
        summary.stats[key] = Stat(float(np.mean(values)), lo, hi, len(values),
                                  summary.answers[key])
    summary.confusion = {k: dict(v) for k, v in confusion.items()}
    _tests(summary)
    _paired_tests(summary)
    if reference is not None and len(views) > 1:
        scale = view_narrowing(views, reference)
        for m in summary.belief_models:
            tests = [t for label, t in summary.paired_view_tests
                     if label == f"model {m} vs participant"]
            if tests and all(t.degenerate for t in tests):
                summary.mixed[m] = None  # every participant scores the same at every view
                continue
            answers = [(r[P], r[L], r[Q], scale[r[VIEW]], float(r[SCORE]))
                       for r in rows if r[CMP] == "model_vs_participant" and r[MODEL] == m
                       and r[VIEW] in scale]
            summary.mixed[m] = mixed_view_model(answers, reference,
                                                max(scale, key=scale.__getitem__))
    return summary


class MixedResult(NamedTuple):
    """An answer-level linear mixed model of the score over every view (statsmodels
    ``MixedLM``, REML): ``score ~ reduced + C(layout) + C(question)`` with a random intercept
    and a random ``reduced`` slope per participant. ``reduced`` is a view's narrowing
    (:func:`view_narrowing`): 0 at the reference view ``a``, 1 at the narrowest view ``b``,
    linear in the cells lost between. ``effect`` is the fixed effect of ``reduced``, the
    modelled change in score from ``a`` to ``b`` (score units), with its standard error, 95 %
    Wald interval ``lo``..``hi`` and p; ``terms`` every fixed effect as ``(name, estimate,
    se, lo, hi, p)``; ``n_answers`` and ``n_participants`` the data; ``converged``."""

    a: str
    b: str
    effect: float
    se: float
    lo: float
    hi: float
    p: float
    terms: list[tuple[str, float, float, float, float, float]]
    n_answers: int
    n_participants: int
    converged: bool

    def verdict(self, margin: float = EQUIVALENCE_MARGIN) -> str:
        """"lower" / "higher" (95 % interval excludes 0), "equivalent" (interval inside
        +/- ``margin``) or "inconclusive"."""
        if self.hi < 0:
            return "lower"
        if self.lo > 0:
            return "higher"
        if -margin < self.lo and self.hi < margin:
            return "equivalent"
        return "inconclusive"


def view_area(view: str, window: int) -> int:
    """Cells a view covers on open floor (no walls) around an agent facing north, within
    ``window`` cells of it in each direction; ``full`` covers the whole window."""
    v = View.parse(view)
    if v.kind == "full":
        return (2 * window + 1) ** 2
    span = range(-window, window + 1)
    return sum(v.covers(dx, dy, (0, -1)) for dx in span for dy in span)


def view_narrowing(views: Sequence[str], reference: str) -> dict[str, float]:
    """Each view's narrowing, the mixed model's ``reduced``: the cells it loses against
    ``reference`` on open floor (:func:`view_area`) over those the narrowest view loses, so
    0 at the reference, 1 at the narrowest view; views no narrower than the reference are
    left out. Empty when no view is narrower."""
    radii = [View.parse(v).radius or 0 for v in (*views, reference)]
    window = max(radii) + 1
    area = {v: view_area(v, window) for v in dict.fromkeys((reference, *views))}
    lost = {v: area[reference] - a for v, a in area.items() if a <= area[reference]}
    most = max(lost.values())
    if most <= 0:
        return {}
    return {v: d / most for v, d in lost.items()}


def mixed_view_model(answers: Sequence[tuple[str, str, str, float, float]], a: str, b: str
                     ) -> MixedResult | None:
    """Fit :class:`MixedResult` to ``(participant, layout, question, reduced, score)``
    answers (``reduced`` from :func:`view_narrowing`); ``a`` and ``b`` name the views at
    ``reduced`` 0 and 1. None with fewer than 3 participants, a single value of ``reduced``,
    or a fit that fails."""
    import pandas as pd
    import statsmodels.formula.api as smf

    df = pd.DataFrame(answers, columns=["participant", "layout", "question", "reduced",
                                        "score"])
    if df.empty or df["participant"].nunique() < 3 or df["reduced"].nunique() < 2:
        return None
    terms = ["reduced"]
    for col in ("layout", "question"):
        if df[col].nunique() > 1:
            terms.append(f"C({col})")
    formula = f"score ~ {' + '.join(terms)}"
    fit = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for method in ("lbfgs", "powell", "nm"):
            try:
                fit = smf.mixedlm(formula, df, groups=df["participant"],
                                  re_formula="~reduced").fit(reml=True, method=method)
            except (ValueError, np.linalg.LinAlgError):
                continue
            if fit.converged:
                break
    if fit is None:
        return None
    ci = fit.conf_int()
    names = [n for n in fit.fe_params.index]
    rows = [(n, float(fit.fe_params[n]), float(fit.bse_fe[n]), float(ci.loc[n, 0]),
             float(ci.loc[n, 1]), float(fit.pvalues[n])) for n in names]
    _, est, se, lo, hi, p = next(r for r in rows if r[0] == "reduced")
    return MixedResult(a, b, est, se, lo, hi, p, rows, len(df), int(df["participant"].nunique()),
                       bool(fit.converged))


def _paired_tests(s: Summary) -> None:
    """Holm families: each condition's reduced views against the reference; each pair of
    models (trackers) across the views."""
    ref = s.reference
    if ref is None:
        return
    for label, cmp, tracker, model in _conditions(s):
        base = s.per_participant.get((cmp, ref, tracker, model), {})
        family = [paired_test(ref, base, v, s.per_participant.get((cmp, v, tracker, model), {}),
                              s.seed) for v in s.views if v != ref]
        s.paired_view_tests += [(label, t) for t in holm_adjust(family)]
    pairs = [("model_vs_participant", s.model_trackers.get(m1, ""), m1,
              s.model_trackers.get(m2, ""), m2, s.paired_model_tests)
             for i, m1 in enumerate(s.models) for m2 in s.models[i + 1:]
             if not (is_control(m1) and is_control(m2))]
    pairs += [("pred_vs_participant", t1, t1, t2, t2, s.paired_tracker_tests)
              for i, t1 in enumerate(s.trackers) for t2 in s.trackers[i + 1:]]
    for cmp, t1, n1, t2, n2, into in pairs:
        m1 = n1 if cmp == "model_vs_participant" else ""
        m2 = n2 if cmp == "model_vs_participant" else ""
        family = [paired_test(n1, s.per_participant.get((cmp, v, t1, m1), {}),
                              n2, s.per_participant.get((cmp, v, t2, m2), {}), s.seed)
                  for v in s.views]
        into += list(zip(s.views, holm_adjust(family), strict=True))


def _conditions(s: Summary) -> list[tuple[str, str, str, str]]:
    """The conditions tested across views (not the controls: they use no view)."""
    out = [(f"pred ({t}) vs participant", "pred_vs_participant", t, "") for t in s.trackers]
    out += [(f"model {m} vs participant", "model_vs_participant", s.model_trackers[m], m)
            for m in s.belief_models]
    return out


def _tests(s: Summary) -> None:
    ref = s.reference
    if ref is None:
        return
    for label, cmp, tracker, model in _conditions(s):
        a = s.scores(cmp, ref, tracker, model)
        for v in s.views:
            if v != ref:
                s.view_tests.append((label, ttest(ref, a, v, s.scores(cmp, v, tracker, model))))
    for v in s.views:
        for i, m1 in enumerate(s.belief_models):
            for m2 in s.belief_models[i + 1:]:
                s.model_tests.append((v, ttest(
                    m1, s.model_scores(v, m1), m2, s.model_scores(v, m2))))
        for i, t1 in enumerate(s.trackers):
            for t2 in s.trackers[i + 1:]:
                s.tracker_tests.append((v, ttest(
                    t1, s.scores("pred_vs_participant", v, t1),
                    t2, s.scores("pred_vs_participant", v, t2))))
