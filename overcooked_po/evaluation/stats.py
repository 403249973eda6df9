"""Summaries and significance tests of a sweep's rows.

The unit of every mean, confidence interval and t-test is the participant: a participant's
score in a condition is the mean over all their scored answers in it (all layouts), so each
participant counts once whatever the number of questions they answered. Confidence intervals
are 95 % percentile bootstraps over participants (seeded); t-tests are two-sample t-tests
(``scipy.stats.ttest_ind``, equal variances, two-sided) as in the paper.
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
from .sweep import COLUMNS

__all__ = [
    "PAPER",
    "Stat",
    "Summary",
    "TTest",
    "bootstrap_ci",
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

#: What the paper reports (RULES.md section 8), for the report to compare against.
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

    ``per_participant[(comparison, view, tracker, model)]`` maps participant -> mean score;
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
    confusion: dict[tuple[str, str], dict[tuple[str, str], int]] = field(default_factory=dict)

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

    def round_scores(self, comparison: str, layout: str, view: str = "", tracker: str = "",
                     model: str = "") -> list[float]:
        """Per-participant scores of one condition on one layout."""
        d = self.per_round.get((comparison, view, tracker, model), {})
        return [d[p, layout] for p in self.participants if (p, layout) in d]


def summarize(rows: Sequence[Sequence[Any]], seed: int = 0) -> Summary:
    """Means, intervals, t-tests and confusion counts of a sweep's rows."""
    sums: dict[tuple, dict[Any, list[float]]] = defaultdict(lambda: defaultdict(list))
    rounds: dict[tuple, dict[Any, list[float]]] = defaultdict(lambda: defaultdict(list))
    confusion: dict[tuple[str, str], dict[tuple[str, str], int]] = defaultdict(
        lambda: defaultdict(int))
    participants = _first_seen(r[P] for r in rows)
    layouts = _first_seen(r[L] for r in rows)
    views = _first_seen(r[VIEW] for r in rows)
    trackers = _first_seen(r[TRACKER] for r in rows)
    models = _first_seen(r[MODEL] for r in rows)
    reference = reference_view(views)
    n_answers = 0
    for r in rows:
        key = (r[CMP], r[VIEW], r[TRACKER], r[MODEL])
        s = float(r[SCORE])
        sums[key][r[P]].append(s)
        rounds[key][r[P], r[L]].append(s)
        cmp = r[CMP]
        if cmp == "participant_vs_true":
            n_answers += 1
            confusion["true", r[Q]][r[PO] or "(no answer)", r[REF]] += 1
        elif cmp == "model_vs_participant" and r[VIEW] == reference:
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
    return summary


def _tests(s: Summary) -> None:
    ref = s.reference
    if ref is None:
        return
    conditions = []
    for t in s.trackers:
        conditions.append((f"pred ({t}) vs participant", "pred_vs_participant", t, ""))
    for m in s.models:
        conditions.append((f"model {m} vs participant", "model_vs_participant",
                           s.model_trackers[m], m))
    for label, cmp, tracker, model in conditions:
        a = s.scores(cmp, ref, tracker, model)
        for v in s.views:
            if v != ref:
                s.view_tests.append((label, ttest(ref, a, v, s.scores(cmp, v, tracker, model))))
    for v in s.views:
        for i, m1 in enumerate(s.models):
            for m2 in s.models[i + 1:]:
                s.model_tests.append((v, ttest(
                    m1, s.model_scores(v, m1), m2, s.model_scores(v, m2))))
        for i, t1 in enumerate(s.trackers):
            for t2 in s.trackers[i + 1:]:
                s.tracker_tests.append((v, ttest(
                    t1, s.scores("pred_vs_participant", v, t1),
                    t2, s.scores("pred_vs_participant", v, t2))))
