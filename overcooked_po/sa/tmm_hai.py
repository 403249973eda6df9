"""The authors' grader answer rules (``gt-cec/tmm-hai`` ``grader.py``; RULES.md section 10).

``answer(query, belief, respondent, rules="tmm-hai")`` dispatches here. With every defect on
(:class:`~overcooked_po.belief.tmm_hai.TmmHaiDefects`, the default):

* "Where are YOU?", "What are YOU doing?" and the "nearest" distance use A0; the TEAMMATE
  questions use A1 (*defect* ``respondent_a0``; off: the respondent and the other agent);
* nearest available ingredient: the closest believed one of the kind by squared distance,
  consumed (not existing) ones included (*defect* ``consumed_available``), held ones included;
  ties go to the first in belief order; "None available" when there is none;
* available: whether an existing believed ingredient of the kind (loose or held) exists;
* pots: the first existing object on the leftmost / rightmost pot's cell, its ingredients
  counted (an object without any counts 1); ready -> "Finished cooking", cooking -> "Cooking";
* activity from what is held only (*defect* ``goal_collapse``): a soup -> getting dish for
  soup, anything else or nothing -> getting ingredient for pot (off: the package's rule);
* soups remaining = floor(existing ingredients / 3 + ingredients in existing soups / 3).

Regions use the grader's fixed bands (rows y < 2 top, y > 2 bottom; columns x < 3 left,
3-4 center-left, 5 center, 6-7 center-right, x > 7 right).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..belief.belief import Belief
from ..belief.tmm_hai import TmmHaiDefects, as_defects
from ..core.errors import QuestionError
from ..core.state import INGREDIENTS, Pos
from .answers import (
    ActivityFact,
    Answer,
    AvailabilityFact,
    LocationFact,
    PotFact,
    SoupsFact,
    _agent_activity,
    _Summary,
    _tables,
    agent_location_option,
    ingredient_location_option,
    pot_fullness_option,
    soups_option,
)
from .questions import ACTIVITIES, POT_STATUS_OPTIONS, Query
from .regions import Region

__all__ = ["answer", "grader_response"]

GETTING_INGREDIENT, GETTING_DISH, BRINGING_SOUP, IDLING = ACTIVITIES
_GOAL_OPTION = {"ingredient_for_pot": GETTING_INGREDIENT, "dish_for_soup": GETTING_DISH,
                "soup_to_station": BRINGING_SOUP, "idle": IDLING}


def grader_region(cell: Pos) -> Region:
    """The grader's region of cell ``(x, y)`` (its fixed 11x5 bands)."""
    x, y = cell
    v = "top" if y < 2 else "bottom" if y > 2 else "center"
    h = ("left" if x < 3 else "center-left" if x < 5 else "right" if x > 7
         else "center-right" if x > 5 else "center")
    return Region(h, v)


def _check(belief: Belief, respondent: int) -> None:
    n = len(belief.agents)
    if isinstance(respondent, bool) or not isinstance(respondent, int) or not 0 <= respondent < n:
        raise QuestionError(f"respondent {respondent!r} is not an agent of this belief; "
                            f"valid: {list(range(n))}")
    if n != 2:
        raise QuestionError(f"the tmm-hai rules need a belief with 2 agents, this one has {n}")


def _subject(variant: str, respondent: int, d: TmmHaiDefects) -> int:
    if d.respondent_a0:
        return 0 if variant == "you" else 1
    return respondent if variant == "you" else 1 - respondent


def _pot(belief: Belief, variant: str) -> tuple[PotFact, int, str | None]:
    t = _tables(belief.layout)
    pot = t.leftmost if variant == "leftmost" else t.rightmost
    for o in belief.objects.values():
        if o.exists and o.position == pot:
            cook = o.cook_state if o.kind == "soup" else None
            return PotFact(pot, o.ingredients, cook), max(1, len(o.ingredients)), cook
    return PotFact(pot, (), None), 0, None


def answer(query: Query, belief: Belief, respondent: int,
           defects: TmmHaiDefects | Mapping[str, bool] | None = None) -> Answer:
    """The grader's answer of ``belief`` to ``query`` asked of agent ``respondent``."""
    d = as_defects(defects)
    _check(belief, respondent)
    qid, variant = query.question_id, query.variant
    agents = belief.agents
    if qid == "ingredient_location":
        origin = agents[0 if d.respondent_a0 else respondent].position
        best, best_d = None, math.inf
        for o in belief.objects.values():
            if o.kind != variant or not (o.exists or d.consumed_available):
                continue
            dist = (o.position[0] - origin[0]) ** 2 + (o.position[1] - origin[1]) ** 2
            if dist < best_d:
                best, best_d = o.position, dist
        if best is None:
            return Answer(qid, variant, "None available", LocationFact(None, None))
        region = grader_region(best)
        return Answer(qid, variant, ingredient_location_option(region),
                      LocationFact(best, region))
    if qid == "ingredient_available":
        count = sum(1 for o in belief.objects.values() if o.exists and variant in o.kind)
        return Answer(qid, variant, "Definite YES" if count else "Definite NO",
                      AvailabilityFact(count > 0, count))
    if qid == "agent_location":
        cell = agents[_subject(variant, respondent, d)].position
        region = grader_region(cell)
        return Answer(qid, variant, agent_location_option(region), LocationFact(cell, region))
    if qid in ("pot_fullness", "pot_status"):
        fact, n, cook = _pot(belief, variant)
        if qid == "pot_fullness":
            return Answer(qid, variant, pot_fullness_option(PotFact(fact.pot, ("?",) * n, None)),
                          fact)
        finished, cooking, partial, empty = POT_STATUS_OPTIONS[:4]
        option = empty if n == 0 else finished if cook == "ready" else \
            cooking if cook == "cooking" else partial
        return Answer(qid, variant, option, fact)
    if qid == "agent_activity":
        i = _subject(variant, respondent, d)
        if not d.goal_collapse:
            activity, fact = _agent_activity(_Summary(belief, i), "you")
            return Answer(qid, variant, activity, fact)
        held = belief.held_by(i)
        kind = None if held is None else held.kind
        activity = GETTING_DISH if kind == "soup" else GETTING_INGREDIENT
        return Answer(qid, variant, activity, ActivityFact(activity, kind))
    if qid == "soups_remaining":
        loose = sum(1 for o in belief.objects.values() if o.exists and o.kind in INGREDIENTS)
        potted = sum(len(o.ingredients) for o in belief.objects.values()
                     if o.exists and o.kind == "soup")
        count = int(loose / 3 + potted / 3)
        return Answer(qid, variant, soups_option(count),
                      SoupsFact(count, 0, count, math.inf))
    raise QuestionError(f"question {qid!r} has no tmm-hai rule")


def grader_response(a: Answer) -> str:
    """An answer as the grader's scorer reads it, lower case: ``"top center-left"`` for a
    location (``"none available"`` when there is none), ``"true"`` / ``"false"`` for
    availability, the option for every other question."""
    if a.question_id in ("ingredient_location", "agent_location"):
        region = a.fact.region
        return "none available" if region is None else f"{region.v} {region.h}"
    if a.question_id == "ingredient_available":
        return "true" if a.fact.available else "false"
    return a.option.lower()
