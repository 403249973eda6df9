"""Paired statistics of the evaluation against hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from overcooked_po.evaluation.stats import holm, paired_test, summarize

A = {"P1": 0.5, "P2": 0.6, "P3": 0.7, "P4": 0.4}
B = {"P1": 0.6, "P2": 0.8, "P3": 0.7, "P4": 0.7}  # differences 0.1, 0.2, 0.0, 0.3


def test_paired_test_matches_hand_computation():
    r = paired_test("O9", A, "V3", B, seed=1)
    sd = math.sqrt((0.05**2 + 0.05**2 + 0.15**2 + 0.15**2) / 3)
    assert r.n == 4
    assert r.diff == pytest.approx(0.15)
    assert r.dz == pytest.approx(0.15 / sd)
    t = 0.15 / (sd / 2)
    assert r.t == pytest.approx(t)
    assert r.p_t == pytest.approx(2 * stats.t.sf(t, df=3))
    # signed ranks: the zero difference is dropped, 0.1, 0.2, 0.3 all positive: W = 0 and
    # the exact two-sided p is 2 / 2**3
    assert r.w == 0 and r.p_w == pytest.approx(0.25)
    assert r.lo <= 0.15 <= r.hi and 0.0 <= r.lo and r.hi <= 0.3
    assert not r.degenerate


def test_paired_test_pairs_by_participant_not_by_position():
    shuffled = dict(reversed(list(B.items())))
    extra = {**A, "P9": 0.0}
    assert paired_test("a", extra, "b", shuffled, seed=1) == paired_test("a", A, "b", B, seed=1)


@pytest.mark.slow
def test_bootstrap_interval_is_seeded():
    d = {f"P{i}": float(i % 3) / 3 for i in range(12)}
    e = {k: v + (0.1 if int(k[1:]) % 2 else 0.0) for k, v in d.items()}
    assert paired_test("a", d, "b", e, seed=3)[:8] == paired_test("a", d, "b", e, seed=3)[:8]
    assert paired_test("a", d, "b", e, seed=3).lo != paired_test("a", d, "b", e, seed=4).lo


def test_all_zero_differences_are_degenerate_not_p_one():
    r = paired_test("O9", A, "V3", dict(A))
    assert r.degenerate and r.diff == 0
    assert math.isnan(r.p_t) and math.isnan(r.p_w) and math.isnan(r.dz)
    assert not r.significant


def test_holm_by_hand():
    # sorted 0.01, 0.03, 0.04 over m = 3: 0.03, 0.06, max(0.06, 0.04) = 0.06
    got = holm([0.01, 0.04, 0.03, math.nan])
    assert got[:3] == pytest.approx([0.03, 0.06, 0.06])
    assert math.isnan(got[3])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])


def _rows(scores: dict[str, dict[str, float]]) -> list[list]:
    """pred_vs_participant rows of tracker lp: ``scores[view][participant]``."""
    out = []
    for v, by_p in scores.items():
        for p, s in by_p.items():
            out.append([p, "RSMM3", 30, 0, "soups_remaining", "", "1", v, "lp", "",
                        "pred_vs_participant", s, "", ""])
    return out


def test_summary_holm_family_is_the_reduced_views_and_skips_degenerate():
    rng = np.random.default_rng(0)
    base = {f"P{i}": float(x) for i, x in enumerate(rng.uniform(0.4, 0.8, 10))}
    lower = {p: x - 0.1 - 0.01 * i for i, (p, x) in enumerate(base.items())}
    noisy = {p: x + float(rng.normal(0, 0.05)) for p, x in base.items()}
    s = summarize(_rows({"O9": base, "D4": lower, "V3": noisy, "O4": dict(base)}))
    tests = {t.b: t for label, t in s.paired_view_tests if label == "pred (lp) vs participant"}
    assert set(tests) == {"D4", "V3", "O4"}
    assert tests["O4"].degenerate and math.isnan(tests["O4"].p_t_holm)
    raw = sorted([tests["D4"].p_t, tests["V3"].p_t])
    # two real tests in the family: the smaller p is doubled
    assert min(tests["D4"].p_t_holm, tests["V3"].p_t_holm) == pytest.approx(min(1, 2 * raw[0]))
    assert tests["D4"].diff < 0 and tests["D4"].significant
    # the paper's unpaired test is still there, for reproduction
    assert {t.b for label, t in s.view_tests} == {"D4", "V3", "O4"}


# -- equivalence, power and the mixed model, against hand computation -----------------------


def test_tost_is_the_larger_one_sided_p_by_hand():
    from scipy import stats as sps

    from overcooked_po.evaluation.stats import tost_paired

    d = np.array([0.01, 0.02, -0.01, 0.03, 0.0, 0.015])
    n, mean, se = len(d), d.mean(), d.std(ddof=1) / np.sqrt(len(d))
    p_low = 1 - sps.t.cdf((mean + 0.05) / se, n - 1)  # H0: diff <= -0.05
    p_high = sps.t.cdf((mean - 0.05) / se, n - 1)  # H0: diff >= +0.05
    assert tost_paired(d, 0.05) == pytest.approx(max(p_low, p_high), rel=1e-9)
    assert tost_paired(d, 0.05) < 0.05  # small, tight differences: equivalent
    assert tost_paired(d + 0.04, 0.05) > 0.05  # near the margin: not shown equivalent
    assert math.isnan(tost_paired([0.01]))


def test_paired_test_carries_tost_and_holm_keeps_raw_p():
    from overcooked_po.evaluation.stats import holm_adjust, paired_test

    a = {f"P{i}": 0.5 for i in range(12)}
    near = {k: v + (0.01 if i % 2 else -0.005) for i, (k, v) in enumerate(a.items())}
    far = {k: v - 0.2 + 0.01 * i for i, (k, v) in enumerate(a.items())}
    same = dict(a)
    tests = holm_adjust([paired_test("O9", a, "D4", near), paired_test("O9", a, "V3", far),
                         paired_test("O9", a, "O6", same)])
    eq, drop, deg = tests
    assert eq.equivalent and not eq.significant and eq.p_tost_holm == pytest.approx(
        min(1, 2 * eq.p_tost))  # two testable members in the Holm family
    assert drop.significant and not drop.equivalent and drop.p_t <= drop.p_t_holm
    assert deg.degenerate and deg.equivalent and math.isnan(deg.p_t_holm)


def test_minimum_detectable_dz_has_80_percent_power_by_hand():
    from scipy import stats as sps

    from overcooked_po.evaluation.stats import min_detectable_dz

    n, family = 30, 13
    dz = min_detectable_dz(n, family)
    alpha = 0.05 / family
    crit = sps.t.ppf(1 - alpha / 2, n - 1)
    nc = dz * math.sqrt(n)
    power = 1 - sps.nct.cdf(crit, n - 1, nc) + sps.nct.cdf(-crit, n - 1, nc)
    assert power == pytest.approx(0.8, abs=1e-4)
    assert min_detectable_dz(n, 1) < dz  # a bigger family needs a bigger effect
    assert 0.7 < dz < 0.8  # the "n = 30 detects only dz >= 0.74 after Holm"


def test_mixed_model_effect_is_the_mean_difference_on_a_balanced_design():
    from overcooked_po.evaluation.stats import mixed_view_model

    rng = np.random.default_rng(0)
    answers = []
    for i in range(12):
        person = rng.normal(0, 0.1)
        slope = rng.normal(0, 0.03)
        for layout in ("RSMM3", "RSMM4"):
            for q in ("pot_status", "soups_remaining"):
                for reduced in (0.0, 1.0):
                    for _ in range(3):
                        score = 0.6 + person + (slope - 0.1) * reduced + rng.normal(0, 0.2)
                        answers.append((f"P{i}", layout, q, reduced, score))
    fit = mixed_view_model(answers, "O9", "V3")
    scores = np.array([a[4] for a in answers])
    reduced = np.array([a[3] for a in answers])
    by_hand = scores[reduced == 1].mean() - scores[reduced == 0].mean()
    assert fit.effect == pytest.approx(by_hand, abs=1e-6)  # balanced: GLS = difference of means
    assert fit.lo < fit.effect < fit.hi and fit.n_participants == 12
    assert fit.verdict() == "lower" and fit.effect < -0.05
    assert {t[0] for t in fit.terms} >= {"Intercept", "reduced"}
    assert mixed_view_model(answers[:10], "O9", "V3") is None  # one participant


def test_view_narrowing_is_zero_at_the_reference_and_one_at_the_narrowest_view():
    from overcooked_po.evaluation.stats import view_area, view_narrowing

    # O9, D4 and V3 cover 253, 29 and 10 cells of open floor (counted by View.covers)
    assert [view_area(v, 10) for v in ("O9", "D4", "V3")] == [253, 29, 10]
    scale = view_narrowing(["O9", "D4", "V3"], "O9")
    assert scale["O9"] == 0.0 and scale["V3"] == 1.0
    assert scale["D4"] == pytest.approx((253 - 29) / (253 - 10))
    assert view_narrowing(["O9"], "O9") == {}  # nothing narrower: no slope to fit
    assert view_narrowing(["full", "O9"], "full")["O9"] == 1.0


def test_mixed_model_uses_every_view_and_recovers_a_linear_slope():
    """Three views at narrowing 0, 0.5 and 1 on a balanced design: the fixed slope equals the
    least-squares slope of score on narrowing over all answers (layouts and questions are
    balanced, so orthogonal to it), which no fit on two views could know."""
    from overcooked_po.evaluation.stats import mixed_view_model

    rng = np.random.default_rng(1)
    answers = []
    for i in range(10):
        person, slope = rng.normal(0, 0.1), rng.normal(0, 0.03)
        for layout in ("RSMM3", "RSMM4"):
            for reduced in (0.0, 0.5, 1.0):
                for _ in range(4):
                    score = 0.7 + person + (slope - 0.2) * reduced + rng.normal(0, 0.1)
                    answers.append((f"P{i}", layout, "pot_status", reduced, score))
    fit = mixed_view_model(answers, "O9", "V3")
    x = np.array([a[3] for a in answers])
    y = np.array([a[4] for a in answers])
    assert fit.effect == pytest.approx(np.polyfit(x, y, 1)[0], abs=1e-6)
    assert fit.n_answers == len(answers) and fit.verdict() == "lower"
