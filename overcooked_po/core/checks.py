"""Checks for values that come from outside the engine: game states against their kitchen,
numeric settings against their range."""

from __future__ import annotations

import math
from typing import Any

from .errors import OvercookedPOError, StateError
from .layout import Layout
from .state import INGREDIENTS, OBJECT_KINDS, ORIENTATIONS, GameState, Obj


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_cell(v: Any) -> bool:
    return isinstance(v, tuple) and len(v) == 2 and all(_is_int(c) for c in v)


def _check_object(obj: Any, layout: Layout, where: str) -> None:
    if not isinstance(obj, Obj):
        raise StateError(f"{where}: {obj!r} is not an Obj")
    if not _is_int(obj.id) or obj.id < 0:
        raise StateError(f"{where}: object id {obj.id!r} must be a whole number >= 0")
    if obj.kind not in OBJECT_KINDS:
        raise StateError(f"{where}: unknown object kind {obj.kind!r}; known: {OBJECT_KINDS}")
    if obj.kind != "soup":
        if obj.ingredients or obj.cooking_tick != -1 or obj.cook_time != -1:
            raise StateError(f"{where}: a {obj.kind} has no ingredients or cook state")
        return
    bad = [i for i in obj.ingredients if i not in INGREDIENTS]
    if bad:
        raise StateError(f"{where}: unknown ingredient(s) {bad}; known: {INGREDIENTS}")
    if len(obj.ingredients) > layout.max_ingredients:
        raise StateError(
            f"{where}: soup has {len(obj.ingredients)} ingredients; layout {layout.name!r} "
            f"allows at most {layout.max_ingredients}"
        )
    if not _is_int(obj.cooking_tick) or obj.cooking_tick < -1:
        raise StateError(f"{where}: cooking_tick {obj.cooking_tick!r} must be -1 (idle) or >= 0")
    if obj.cooking_tick >= 0:
        if not obj.ingredients:
            raise StateError(f"{where}: a soup without ingredients cannot be cooking")
        if not _is_int(obj.cook_time) or obj.cook_time < 1:
            raise StateError(f"{where}: cooking soup needs cook_time >= 1, got {obj.cook_time!r}")
    elif obj.cook_time != -1:
        raise StateError(f"{where}: an idle soup has cook_time -1, got {obj.cook_time!r}")


def check_state(layout: Layout, state: Any) -> None:
    """Raise ``StateError`` unless ``state`` is a :class:`GameState` that fits ``layout``.

    Checks: one player per start cell of the layout, each on a floor cell of its own, facing
    N/S/E/W; objects on counters (soups also in pots), known kinds and ingredients, soups
    within ``max_ingredients``, unique object ids below ``next_id``; ``timestep >= 0`` ticks.
    """
    if not isinstance(state, GameState):
        raise StateError(f"state {type(state).__name__} is not a GameState")
    if not _is_int(state.timestep) or state.timestep < 0:
        raise StateError(f"state timestep {state.timestep!r} must be a whole number >= 0")
    if len(state.players) != layout.n_players:
        raise StateError(
            f"state has {len(state.players)} players; layout {layout.name!r} has "
            f"{layout.n_players}"
        )
    ids: dict[int, str] = {}

    def claim(obj: Obj, where: str) -> None:
        if obj.id in ids:
            raise StateError(f"object id {obj.id} is used twice: {ids[obj.id]} and {where}")
        ids[obj.id] = where

    cells = set()
    for i, p in enumerate(state.players):
        if not _is_cell(p.position) or not layout.is_walkable(p.position):
            raise StateError(
                f"player {i} position {p.position!r} is not a floor cell of {layout.name!r}"
            )
        if p.position in cells:
            raise StateError(f"two players share the cell {p.position}")
        cells.add(p.position)
        if p.orientation not in ORIENTATIONS:
            raise StateError(
                f"player {i} orientation {p.orientation!r} is not one of {ORIENTATIONS}"
            )
        if p.held is not None:
            where = f"object held by player {i}"
            _check_object(p.held, layout, where)
            claim(p.held, where)
    for pos, obj in state.objects.items():
        where = f"object at {pos!r}"
        if not _is_cell(pos) or not (0 <= pos[0] < layout.width and 0 <= pos[1] < layout.height):
            raise StateError(f"{where} is off the {layout.width}x{layout.height} board")
        _check_object(obj, layout, where)
        terrain = layout.terrain_at(pos)
        if not (terrain == "X" or (terrain == "P" and obj.kind == "soup")):
            raise StateError(
                f"{obj.kind} {where} lies on {terrain!r}; objects lie on counters ('X'), soups "
                "also in pots ('P')"
            )
        claim(obj, where)
    if not _is_int(state.next_id) or (ids and state.next_id <= max(ids)):
        raise StateError(
            f"state next_id {state.next_id!r} must be a whole number above every object id "
            f"(largest: {max(ids, default=-1)})"
        )


def check_number(
    owner: str, name: str, value: Any, low: float, high: float, *, integer: bool = False,
    open_low: bool = False, unit: str = "",
) -> None:
    """Raise naming ``<owner>.<name>`` unless ``value`` is a number in ``[low, high]``
    (``(low, high]`` with ``open_low``; a whole number or inf with ``integer``; ``unit`` is
    printed after the kind, e.g. ``" of seconds"``)."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) \
        and not math.isnan(value)
    if ok and integer and not math.isinf(value):
        ok = float(value).is_integer()
    if ok:
        ok = (low < value if open_low else low <= value) and value <= high
    if not ok:
        what = "a whole number" if integer else "a number"
        bracket = "(" if open_low else "["
        raise OvercookedPOError(
            f"{owner}.{name}={value!r} is invalid: expected {what}{unit} in "
            f"{bracket}{low}, {high}]"
        )
