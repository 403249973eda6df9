"""Generate golden transition cases from the Overcooked-AI reference implementation.

Run with the reference virtual environment (see README.md beside this file), never with the
project's own environment::

    ~/overcooked-ai-ref/bin/python benchmarks/reference/make_overcooked_ai_goldens.py

It writes ``tests/data/overcooked_ai_golden.json.gz``: gzip-compressed JSON of the form::

    {"generator": {...}, "cases": [{"name", "how", "layout", "old_dynamics", "state",
                                    "joint_action", "next_state",
                                    "sparse_reward_by_agent", "shaped_reward_by_agent"}, ...]}

``state`` / ``next_state`` are ``OvercookedState.to_dict()`` of overcooked-ai 1.1.0 passed through
JSON, so every tuple (positions, orientations, recipe ingredient tuples) is a JSON list.
``OvercookedState.from_dict`` accepts those lists back; the script checks this by re-loading the
written file and replaying every case (``--check`` only re-runs that check).

``layout`` is either a classic layout name or a dict ``{"grid": [rows...], <mdp params>}`` whose
params are passed to ``OvercookedGridworld.from_grid(grid, params_to_overwrite=params)``.

``old_dynamics``: overcooked-ai 1.1.0 (the newest release on PyPI) has no ``old_dynamics`` switch;
upstream added it after the release. Cases with ``old_dynamics: true`` are produced by
``OldDynamicsGridworld`` below, which re-creates upstream's documented semantics on top of the
1.1.0 API: (a) an empty-handed INTERACT on a pot never starts cooking; (b) during the
environment-effects phase of every step, any idle soup with exactly 3 ingredients begins cooking
and is then cooked once in that same phase, so ``cooking_tick`` is 1 right after the step in which
the third ingredient went in; (c) every allowed order must have 3 ingredients.

Only Overcooked-AI's public API is called; no Overcooked-AI source is copied.
"""

from __future__ import annotations

import argparse
import copy
import gzip
import json
import os
import platform
import sys
from pathlib import Path

import numpy as np
import overcooked_ai_py  # noqa: F401  (registers the gym env, prints gym's deprecation banner)
from overcooked_ai_py.mdp.actions import Action
from overcooked_ai_py.mdp.overcooked_mdp import OvercookedGridworld, OvercookedState

try:
    from importlib.metadata import version as _pkg_version

    OVERCOOKED_AI_VERSION = _pkg_version("overcooked-ai")
except Exception:  # pragma: no cover
    OVERCOOKED_AI_VERSION = "unknown"

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_OUT = REPO_ROOT / "tests" / "data" / "overcooked_ai_golden.json.gz"

CLASSIC_LAYOUTS = [
    "cramped_room",
    "asymmetric_advantages",
    "coordination_ring",
    "forced_coordination",
    "counter_circuit_o_1order",
]

# ---------------------------------------------------------------------------------------------
# Old ("auto start") dynamics on top of overcooked-ai 1.1.0
# ---------------------------------------------------------------------------------------------


class OldDynamicsGridworld(OvercookedGridworld):
    """OvercookedGridworld with upstream's ``old_dynamics=True`` behaviour (see module docstring).

    Instances are made by :func:`make_mdp`, which builds a normal 1.1.0 gridworld and switches its
    class, because 1.1.0's ``from_grid`` / ``from_layout_name`` always instantiate the base class.
    """

    old_dynamics = True

    def soup_to_be_cooked_at_location(self, state, pos):
        # 1.1.0 consults this only for an empty-handed INTERACT on a pot: never start by hand.
        return False

    def step_environment_effects(self, state):
        # Auto-start idle 3-ingredient soups, then let the base class advance time and cook.
        for obj in state.objects.values():
            if obj.name == "soup" and obj.is_idle and len(obj.ingredients) == 3:
                obj.begin_cooking()
        super().step_environment_effects(state)


def make_mdp(layout, old_dynamics: bool = False) -> OvercookedGridworld:
    """Build an OvercookedGridworld from a classic layout name or a ``{"grid": rows, ...}`` dict.

    Also (re)configures Overcooked-AI's global ``Recipe`` class, so build the mdp right before
    using states of it.
    """
    if isinstance(layout, str):
        mdp = OvercookedGridworld.from_layout_name(layout)
    else:
        params = copy.deepcopy(dict(layout))
        grid = params.pop("grid")
        mdp = OvercookedGridworld.from_grid(list(grid), params_to_overwrite=params)
    if old_dynamics:
        bad = [o for o in mdp.start_all_orders if len(o["ingredients"]) != 3]
        if bad:
            raise ValueError(f"old dynamics only accept orders with 3 ingredients, got {bad!r}")
        mdp.__class__ = OldDynamicsGridworld
    mdp.old_dynamics = bool(old_dynamics)
    return mdp


def to_json_obj(x):
    """Normalise a to_dict() value the way JSON does (tuples -> lists)."""
    return json.loads(json.dumps(x))


def action_to_json(a):
    return a if a == Action.INTERACT else [int(a[0]), int(a[1])]


def action_from_json(a):
    return a if a == Action.INTERACT else tuple(a)


# ---------------------------------------------------------------------------------------------
# Hand-built scenarios
# ---------------------------------------------------------------------------------------------

N, S, E, W, STAY, I = (0, -1), (0, 1), (1, 0), (-1, 0), (0, 0), "interact"  # noqa: E741

OOO = {"ingredients": ["onion", "onion", "onion"]}
TTT = {"ingredients": ["tomato", "tomato", "tomato"]}
OOT = {"ingredients": ["onion", "onion", "tomato"]}
OTT = {"ingredients": ["onion", "tomato", "tomato"]}
OT = {"ingredients": ["onion", "tomato"]}

# Test kitchen G (x to the right, y down):
#   y0  X X P X P X X      pots (2,0) and (4,0) on the top wall
#   y1  O 1 . . . . T      onion dispenser (0,1), tomato dispenser (6,1)
#   y2  X . X P . . D      island counter (2,2), island pot (3,2), dish dispenser (6,2)
#   y3  X 2 . . . . S      serving station (6,3)
#   y4  X X X X X X X
# Island counter (2,2) is reached from (1,2) facing E, (2,1) facing S, (2,3) facing N.
# Island pot (3,2) is reached from (3,1) facing S, (4,2) facing W, (3,3) facing N.
G = ["XXPXPXX", "O1    T", "X XP  D", "X2    S", "XXXXXXX"]
G_PARAMS = {"start_all_orders": [OOO], "start_bonus_orders": []}

POT_L, POT_R, POT_I = (2, 0), (4, 0), (3, 2)
ISLAND = (2, 2)
WALL_W = (0, 2)  # counter reached from (1,2) facing W
B_IDLE = ((1, 3), S)  # a parking spot for a player that just stays


def lay(**params):
    d = {"grid": list(G)}
    d.update(copy.deepcopy(G_PARAMS))
    d.update(copy.deepcopy(params))
    return d


def obj(name, pos):
    return {"name": name, "position": list(pos)}


def soup(pos, ingredients, tick=-1):
    return {
        "name": "soup",
        "position": list(pos),
        "_ingredients": [obj(i, pos) for i in ingredients],
        "cooking_tick": tick,
    }


def player(pos, ori, held=None):
    """held: None, an ingredient/dish name, or a soup() dict (its position is fixed here)."""
    if isinstance(held, str):
        held = obj(held, pos)
    elif isinstance(held, dict):
        held = soup(pos, [i["name"] for i in held["_ingredients"]], held["cooking_tick"])
    return {"position": list(pos), "orientation": list(ori), "held_object": held}


def ready(ingredients=("onion",) * 3, t=20):
    return soup((0, 0), list(ingredients), t)


SCENARIOS = []  # (name, how, layout, players, objects, joint_action, timestep, dynamics)


def sc(
    name,
    how,
    players,
    joint,
    objects=(),
    layout=None,
    timestep=3,
    dynamics=("current", "old"),
    **extra,
):
    SCENARIOS.append(
        dict(
            name=name,
            how=how,
            layout=layout if layout is not None else lay(),
            players=players,
            objects=list(objects),
            joint=joint,
            timestep=timestep,
            dynamics=dynamics,
            **extra,
        )
    )


def build_scenarios():
    A = lambda pos, ori, held=None: player(pos, ori, held)  # noqa: E731
    B_idle = player(*B_IDLE)

    # ---- counters --------------------------------------------------------------------------
    for kind in ("onion", "tomato", "dish"):
        sc(
            f"counter_put_down_{kind}",
            f"P0 holds a {kind}, faces the empty wall counter (0,2) and interacts.",
            [A((1, 2), W, kind), B_idle],
            [I, STAY],
        )
        sc(
            f"counter_pick_up_{kind}",
            f"P0 has empty hands, faces a {kind} lying on counter (0,2) and interacts.",
            [A((1, 2), W), B_idle],
            [I, STAY],
            [obj(kind, WALL_W)],
        )
    sc(
        "counter_put_down_soup",
        "P0 holds a ready 3-onion soup, faces the empty counter (0,2) and interacts.",
        [A((1, 2), W, ready()), B_idle],
        [I, STAY],
    )
    sc(
        "counter_pick_up_soup",
        "P0 has empty hands and picks up a ready 3-onion soup lying on counter (0,2).",
        [A((1, 2), W), B_idle],
        [I, STAY],
        [soup(WALL_W, ["onion"] * 3, 20)],
    )
    sc(
        "counter_occupied_while_holding",
        "P0 holds an onion and interacts with counter (0,2) that already has a dish: nothing happens.",
        [A((1, 2), W, "onion"), B_idle],
        [I, STAY],
        [obj("dish", WALL_W)],
    )
    sc(
        "counter_empty_hands_empty_counter",
        "P0 has empty hands and interacts with the empty counter (0,2): nothing happens.",
        [A((1, 2), W), B_idle],
        [I, STAY],
    )

    # ---- dispensers ------------------------------------------------------------------------
    sc(
        "onion_dispenser_empty_hands",
        "P0 faces the onion dispenser (0,1) with empty hands and interacts.",
        [A((1, 1), W), B_idle],
        [I, STAY],
    )
    sc(
        "onion_dispenser_full_hands",
        "P0 holds a dish, faces the onion dispenser and interacts: nothing happens.",
        [A((1, 1), W, "dish"), B_idle],
        [I, STAY],
    )
    sc(
        "tomato_dispenser_empty_hands",
        "P0 faces the tomato dispenser (6,1) with empty hands and interacts.",
        [A((5, 1), E), B_idle],
        [I, STAY],
    )
    sc(
        "tomato_dispenser_full_hands",
        "P0 holds an onion, faces the tomato dispenser and interacts: nothing happens.",
        [A((5, 1), E, "onion"), B_idle],
        [I, STAY],
    )
    sc(
        "dish_dispenser_empty_hands_all_pots_empty",
        "P0 takes a dish from the dispenser (6,2) while every pot is empty: no shaped reward.",
        [A((5, 2), E), B_idle],
        [I, STAY],
    )
    sc(
        "dish_dispenser_full_hands",
        "P0 holds an onion, faces the dish dispenser and interacts: nothing happens.",
        [A((5, 2), E, "onion"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 4)],
    )

    # ---- dish pickup usefulness ------------------------------------------------------------
    d = lambda: A((5, 2), E)  # noqa: E731
    sc(
        "dish_useful_pot_cooking",
        "P0 takes a dish while one pot is cooking and nobody holds a dish: +3 shaped.",
        [d(), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 4)],
    )
    sc(
        "dish_useful_pot_ready",
        "P0 takes a dish while one pot holds a ready soup: +3 shaped.",
        [d(), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 20)],
    )
    sc(
        "dish_useful_pot_partial",
        "P0 takes a dish while one pot is idle with 1 onion (partly filled): +3 shaped.",
        [d(), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"])],
    )
    sc(
        "dish_useful_pot_partial_two",
        "P0 takes a dish while one pot is idle with 2 onions: +3 shaped.",
        [d(), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 2)],
    )
    sc(
        "dish_not_useful_pot_idle_full",
        "P0 takes a dish while the only non-empty pot is idle with 3 onions (full, not cooking): not counted, 0 shaped (under old dynamics that pot then auto-starts).",
        [d(), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3)],
    )
    sc(
        "dish_not_useful_dish_on_counter",
        "P0 takes a dish while a pot cooks but a dish already lies on counter (0,2): 0 shaped.",
        [d(), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 4), obj("dish", WALL_W)],
    )
    sc(
        "dish_not_useful_other_holds_dish",
        "P0 takes a dish while one pot cooks and P1 already holds a dish: 0 shaped.",
        [d(), player((1, 3), S, "dish")],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 4)],
    )
    sc(
        "dish_useful_two_pots_other_holds_dish",
        "P0 takes a dish while two pots cook and P1 holds one dish (1 < 2): +3 shaped.",
        [d(), player((1, 3), S, "dish")],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 4), soup(POT_R, ["onion"] * 3, 9)],
    )
    sc(
        "dish_not_useful_soup_on_counter_only",
        "P0 takes a dish while the only soup is a plated one on a counter (no pot busy): 0 shaped.",
        [d(), B_idle],
        [I, STAY],
        [soup(WALL_W, ["onion"] * 3, 20)],
    )
    sc(
        "dish_same_tick_p0_drops_dish_p1_takes",
        "Same tick: P0 puts a dish on counter (0,2), then P1 takes a dish with a cooking pot: the fresh counter dish makes P1's pickup not useful.",
        [A((1, 2), W, "dish"), player((5, 2), E)],
        [I, I],
        [soup(POT_L, ["onion"] * 3, 4)],
    )
    two_cooking = [soup(POT_L, ["onion"] * 3, 4), soup(POT_R, ["onion"] * 3, 9)]
    sc(
        "dish_same_tick_p0_drops_dish_p1_takes_two_pots",
        "Same tick, two cooking pots: P0 puts its dish on counter (0,2), then P1 takes a dish: the fresh counter dish makes P1's pickup not useful (0).",
        [A((1, 2), W, "dish"), player((5, 2), E)],
        [I, I],
        two_cooking,
    )
    sc(
        "dish_same_tick_p1_drops_dish_p0_takes_two_pots",
        "Same tick, two cooking pots: P0 takes a dish while P1 still holds the dish it puts on counter (0,2) afterwards: 1 held dish < 2 busy pots and no counter dish yet, so P0 gets +3.",
        [d(), player((1, 2), W, "dish")],
        [I, I],
        two_cooking,
    )
    sc(
        "dish_same_tick_p1_drops_dish_p0_takes_one_pot",
        "Same tick, one cooking pot: P0 takes a dish while P1 still holds the dish it then puts down: 1 held dish is not < 1 busy pot, so 0.",
        [d(), player((1, 2), W, "dish")],
        [I, I],
        [soup(POT_L, ["onion"] * 3, 4)],
    )
    sc(
        "dish_same_tick_p0_pots_first_onion_p1_takes",
        "Same tick: P0 puts the first onion into the empty pot (2,0) and P1 takes a dish: pot states are taken before the tick's interactions, so P1's pickup is not useful.",
        [A((2, 1), N, "onion"), player((5, 2), E)],
        [I, I],
    )
    sc(
        "dish_same_tick_p0_plates_p1_takes",
        "Same tick: P0 plates the only ready soup with its dish, then P1 takes a dish: the pot still counts as ready and P0 no longer holds a dish, so P1 gets +3.",
        [A((2, 1), N, "dish"), player((5, 2), E)],
        [I, I],
        [soup(POT_L, ["onion"] * 3, 20)],
    )

    # ---- pots: ingredients -----------------------------------------------------------------
    p = lambda held: A((2, 1), N, held)  # noqa: E731  P0 under pot (2,0)
    sc(
        "pot_onion_into_empty",
        "P0 puts an onion into the empty pot (2,0): a 1-onion idle soup appears, +3 shaped.",
        [p("onion"), B_idle],
        [I, STAY],
    )
    sc(
        "pot_tomato_into_empty",
        "P0 puts a tomato into the empty pot (2,0).",
        [p("tomato"), B_idle],
        [I, STAY],
        layout=lay(start_all_orders=[OOO, TTT, OOT]),
    )
    sc(
        "pot_onion_into_partial_one",
        "P0 puts an onion into pot (2,0) holding 1 onion.",
        [p("onion"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"])],
    )
    sc(
        "pot_tomato_into_partial_two",
        "P0 puts a tomato into pot (2,0) holding 2 onions (third ingredient, mixed).",
        [p("tomato"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 2)],
        layout=lay(start_all_orders=[OOO, TTT, OOT]),
    )
    sc(
        "pot_third_onion",
        "P0 puts the third onion into pot (2,0): current rules leave it idle; old rules auto-start it (cooking_tick 1 after the step).",
        [p("onion"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 2)],
    )
    sc(
        "pot_ingredient_into_full_idle",
        "P0 holds an onion and interacts with pot (2,0) that is idle with 3 onions: rejected, P0 keeps the onion.",
        [p("onion"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3)],
    )
    sc(
        "pot_ingredient_into_cooking",
        "P0 holds an onion and interacts with a cooking pot: rejected.",
        [p("onion"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 7)],
    )
    sc(
        "pot_ingredient_into_ready",
        "P0 holds an onion and interacts with a pot holding a ready soup: rejected.",
        [p("onion"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 20)],
    )
    sc(
        "pot_soup_on_pot",
        "P0 holds a ready soup and interacts with an empty pot: nothing happens.",
        [p(ready()), B_idle],
        [I, STAY],
    )

    # ---- pots: empty-handed interact (cook start) ------------------------------------------
    for n in (1, 2, 3):
        sc(
            f"pot_empty_hands_idle_{n}",
            f"P0 with empty hands interacts with pot (2,0) idle with {n} onion(s): current rules start cooking (tick 1 after the step); old rules do nothing by hand.",
            [p(None), B_idle],
            [I, STAY],
            [soup(POT_L, ["onion"] * n)],
        )
    sc(
        "pot_empty_hands_empty_pot",
        "P0 with empty hands interacts with the empty pot (2,0): nothing happens.",
        [p(None), B_idle],
        [I, STAY],
    )
    sc(
        "pot_empty_hands_cooking",
        "P0 with empty hands interacts with a cooking pot: nothing happens besides the normal tick.",
        [p(None), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 7)],
    )
    sc(
        "pot_empty_hands_ready",
        "P0 with empty hands interacts with a pot holding a ready soup: nothing happens.",
        [p(None), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 20)],
    )

    # ---- pots: dishes ----------------------------------------------------------------------
    sc(
        "pot_dish_on_ready",
        "P0 holds a dish and interacts with a ready pot: P0 now holds the soup, +5 shaped.",
        [p("dish"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 20)],
    )
    sc(
        "pot_dish_on_cooking",
        "P0 holds a dish and interacts with a cooking pot: nothing happens.",
        [p("dish"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 7)],
    )
    sc(
        "pot_dish_on_idle_partial",
        "P0 holds a dish and interacts with an idle 2-onion pot: nothing happens.",
        [p("dish"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 2)],
    )
    sc(
        "pot_dish_on_empty",
        "P0 holds a dish and interacts with an empty pot: nothing happens.",
        [p("dish"), B_idle],
        [I, STAY],
    )

    # ---- pots: two players in one tick (island pot (3,2)) ----------------------------------
    top, side = ((3, 1), S), ((4, 2), W)
    sc(
        "pot_two_players_third_and_fourth",
        "Same tick: P0 adds the third onion to island pot (3,2) holding 2, then P1's onion is rejected because the pot is full.",
        [player(*top, "onion"), player(*side, "onion")],
        [I, I],
        [soup(POT_I, ["onion"] * 2)],
    )
    sc(
        "pot_two_players_fill_to_three",
        "Same tick: P0 and P1 both add an onion to island pot (3,2) holding 1: both accepted (3 onions).",
        [player(*top, "onion"), player(*side, "onion")],
        [I, I],
        [soup(POT_I, ["onion"])],
    )
    sc(
        "pot_two_players_into_empty",
        "Same tick: P0 and P1 both add an onion to the empty island pot (3,2).",
        [player(*top, "onion"), player(*side, "onion")],
        [I, I],
    )
    sc(
        "pot_two_players_p0_starts_p1_adds",
        "Same tick: P0 (empty hands) starts the 1-onion island pot, then P1's onion is rejected because it is cooking (current); old rules: P0 does nothing and P1's onion goes in.",
        [player(*top), player(*side, "onion")],
        [I, I],
        [soup(POT_I, ["onion"])],
    )
    sc(
        "pot_two_players_p0_adds_p1_starts",
        "Same tick: P0 adds an onion to the 1-onion island pot, then P1 (empty hands) starts it cooking with 2 onions (current); old: no start.",
        [player(*top, "onion"), player(*side)],
        [I, I],
        [soup(POT_I, ["onion"])],
    )
    sc(
        "pot_two_players_plate_then_refill",
        "Same tick: P0 plates the ready soup of island pot (3,2), then P1's onion goes into the now empty pot.",
        [player(*top, "dish"), player(*side, "onion")],
        [I, I],
        [soup(POT_I, ["onion"] * 3, 20)],
    )
    sc(
        "pot_two_players_start_and_dish",
        "Same tick: P0 starts the idle 3-onion island pot, P1 holds a dish on it: the soup is not ready, P1 keeps the dish.",
        [player(*top), player(*side, "dish")],
        [I, I],
        [soup(POT_I, ["onion"] * 3)],
    )

    # ---- serving ---------------------------------------------------------------------------
    srv = lambda held: A((5, 3), E, held)  # noqa: E731
    B_up = player((1, 1), N)
    sc(
        "serve_valid_order",
        "P0 delivers a ready 3-onion soup (a valid order) at station (6,3): 20 sparse.",
        [srv(ready()), B_up],
        [I, STAY],
    )
    sc(
        "serve_by_player_1",
        "P1 delivers a ready 3-onion soup while P0 stays: the sparse reward is P1's.",
        [player((1, 1), N), player((5, 3), E, ready())],
        [STAY, I],
    )
    sc(
        "serve_not_in_orders",
        "P0 delivers a ready 3-tomato soup while only 3-onion soups are ordered: 0 reward, the soup is gone.",
        [srv(ready(["tomato"] * 3)), B_up],
        [I, STAY],
    )
    sc(
        "serve_bonus_order",
        "P0 delivers a 3-onion soup that is also a bonus order (order_bonus 2): 40.",
        [srv(ready()), B_up],
        [I, STAY],
        layout=lay(start_bonus_orders=[OOO]),
    )
    sc(
        "serve_bonus_order_custom_factor",
        "P0 delivers a bonus 3-onion soup with order_bonus 3: 60.",
        [srv(ready()), B_up],
        [I, STAY],
        layout=lay(start_bonus_orders=[OOO], order_bonus=3),
    )
    sc(
        "serve_non_bonus_with_bonus_list",
        "P0 delivers a 3-onion soup while the bonus order is 3-tomato: plain value 20.",
        [srv(ready()), B_up],
        [I, STAY],
        layout=lay(start_all_orders=[OOO, TTT], start_bonus_orders=[TTT]),
    )
    sc(
        "serve_onion_held",
        "P0 holds an onion and interacts with the station: nothing happens.",
        [srv("onion"), B_up],
        [I, STAY],
    )
    sc(
        "serve_dish_held",
        "P0 holds an empty dish and interacts with the station: nothing happens.",
        [srv("dish"), B_up],
        [I, STAY],
    )
    sc(
        "serve_empty_hands",
        "P0 with empty hands interacts with the station: nothing happens.",
        [srv(None), B_up],
        [I, STAY],
    )

    # ingredient values / times (like cramped_room_tomato)
    ing = lay(
        start_all_orders=[OOO, TTT, OOT],
        onion_value=15,
        tomato_value=10,
        onion_time=10,
        tomato_time=7,
    )
    sc(
        "serve_ingredient_values_tomato",
        "onion_value 15 / tomato_value 10: P0 delivers a 3-tomato soup: 30.",
        [srv(ready(["tomato"] * 3, 21)), B_up],
        [I, STAY],
        layout=ing,
    )
    sc(
        "serve_ingredient_values_mixed",
        "onion_value 15 / tomato_value 10: P0 delivers an onion-onion-tomato soup: 40.",
        [srv(ready(["onion", "onion", "tomato"], 27)), B_up],
        [I, STAY],
        layout=ing,
    )
    sc(
        "cook_ingredient_times_mixed_to_ready",
        "onion_time 10 / tomato_time 7: an onion-onion-tomato soup (cook time 27) at tick 26 becomes ready at 27.",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_L, ["onion", "onion", "tomato"], 26)],
        layout=ing,
    )
    sc(
        "cook_ingredient_times_tomato_cooking",
        "onion_time 10 / tomato_time 7: a 3-tomato soup (cook time 21) at tick 3 ticks to 4; to_dict reports cook_time 21.",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_L, ["tomato"] * 3, 3)],
        layout=ing,
    )
    sc(
        "pot_third_tomato_ingredient_times",
        "onion_time 10 / tomato_time 7: P0 puts the third tomato into a 2-tomato pot (old rules auto-start it).",
        [p("tomato"), B_idle],
        [I, STAY],
        [soup(POT_L, ["tomato"] * 2)],
        layout=ing,
    )
    sc(
        "pot_start_mixed_ingredient_times",
        "onion_time 10 / tomato_time 7: P0 starts an idle onion-tomato-tomato pot by hand (current rules), cook time 24.",
        [p(None), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion", "tomato", "tomato"])],
        layout=lay(
            start_all_orders=[OOO, TTT, OTT],
            onion_value=15,
            tomato_value=10,
            onion_time=10,
            tomato_time=7,
        ),
    )

    # flat delivery reward / cook time
    flat = lay(start_all_orders=[OOO, TTT], delivery_reward=7, cook_time=5)
    sc(
        "serve_flat_delivery_reward",
        "delivery_reward 7: P0 delivers a 3-tomato soup: 7.",
        [srv(ready(["tomato"] * 3, 5)), B_up],
        [I, STAY],
        layout=flat,
    )
    sc(
        "cook_flat_cook_time_to_ready",
        "cook_time 5: a 3-onion soup at tick 4 becomes ready at tick 5.",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_L, ["onion"] * 3, 4)],
        layout=flat,
    )
    sc(
        "pot_third_onion_flat_cook_time",
        "cook_time 5: P0 puts the third onion in (old rules auto-start it; to_dict cook_time 5).",
        [p("onion"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 2)],
        layout=flat,
    )

    # per-recipe values / times (like bonus_order_test)
    rv = lay(
        start_all_orders=[OOO, TTT, OT],
        start_bonus_orders=[OT, TTT],
        recipe_values=[10, 20, 15],
        recipe_times=[20, 15, 10],
    )
    sc(
        "serve_recipe_values_bonus_two_ingredient",
        "recipe_values/times with bonus orders: P0 delivers a ready onion-tomato soup (value 15, bonus x2): 30.",
        [srv(ready(["onion", "tomato"], 10)), B_up],
        [I, STAY],
        layout=rv,
        dynamics=("current",),
    )
    sc(
        "serve_recipe_values_plain",
        "recipe_values/times: P0 delivers a ready 3-onion soup (value 10, not a bonus order): 10.",
        [srv(ready(["onion"] * 3, 20)), B_up],
        [I, STAY],
        layout=rv,
        dynamics=("current",),
    )
    sc(
        "serve_recipe_values_not_ordered",
        "recipe_values/times: P0 delivers a ready onion-onion-tomato soup that is not an order: 0.",
        [srv(ready(["onion", "onion", "tomato"], 20)), B_up],
        [I, STAY],
        layout=rv,
        dynamics=("current",),
    )
    sc(
        "cook_recipe_times_two_ingredient",
        "recipe_times: a cooking onion-tomato soup (time 10) at tick 9 becomes ready.",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_L, ["onion", "tomato"], 9)],
        layout=rv,
        dynamics=("current",),
    )
    rv3 = lay(
        start_all_orders=[OOO, TTT],
        start_bonus_orders=[TTT],
        recipe_values=[10, 25],
        recipe_times=[20, 15],
    )
    sc(
        "serve_recipe_values_bonus_three_tomato",
        "recipe_values [10, 25] with 3-tomato a bonus order: P0 delivers a ready 3-tomato soup: 50.",
        [srv(ready(["tomato"] * 3, 15)), B_up],
        [I, STAY],
        layout=rv3,
    )
    sc(
        "pot_third_tomato_recipe_times",
        "recipe_times [20, 15]: P0 puts the third tomato in (old rules auto-start it; to_dict cook_time 15).",
        [p("tomato"), B_idle],
        [I, STAY],
        [soup(POT_L, ["tomato"] * 2)],
        layout=rv3,
    )

    # default values with every recipe allowed (start_all_orders empty): current rules only
    allr = {"grid": list(G)}
    sc(
        "serve_all_recipes_default_value",
        "No orders given (every recipe allowed), no recipe values: P0 delivers a ready 1-onion soup: 20.",
        [srv(ready(["onion"], 20)), B_up],
        [I, STAY],
        layout=allr,
        dynamics=("current",),
    )
    sc(
        "pot_start_all_recipes_one_tomato",
        "No orders given: P0 starts an idle 1-tomato pot by hand; default cook time 20.",
        [p(None), B_idle],
        [I, STAY],
        [soup(POT_L, ["tomato"])],
        layout=allr,
        dynamics=("current",),
    )

    # quirks of 1.1.0's recipe precedence (falsy values fall through)
    sc(
        "quirk_zero_tomato_value_falls_back_to_20",
        "QUIRK: onion_value 5 / tomato_value 0: Overcooked-AI's truthiness test skips per-ingredient values, so a 3-onion soup pays the default 20, not 15.",
        [srv(ready(["onion"] * 3, 20)), B_up],
        [I, STAY],
        layout=lay(onion_value=5, tomato_value=0),
        quirk=True,
    )
    sc(
        "quirk_zero_delivery_reward_falls_back_to_20",
        "QUIRK: delivery_reward 0 is falsy, so a 3-onion soup pays the default 20.",
        [srv(ready(["onion"] * 3, 20)), B_up],
        [I, STAY],
        layout=lay(delivery_reward=0),
        quirk=True,
    )

    # ---- cooking progress ------------------------------------------------------------------
    sc(
        "cook_tick_advances",
        "A cooking 3-onion soup at tick 5 ticks to 6 while both players stay.",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_L, ["onion"] * 3, 5)],
    )
    sc(
        "cook_tick_to_ready",
        "A cooking 3-onion soup at tick 19 (cook time 20) becomes ready at tick 20.",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_L, ["onion"] * 3, 19)],
    )
    sc(
        "cook_ready_stays_at_cook_time",
        "A ready soup at tick 20 stays at 20 (ticking stops at the cook time).",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_L, ["onion"] * 3, 20)],
    )
    sc(
        "cook_two_pots_and_idle",
        "Two cooking pots tick, an idle 2-onion pot stays idle (both rules) and an idle 3-onion pot auto-starts only under old rules.",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_L, ["onion"] * 3, 0), soup(POT_R, ["onion"] * 3, 12), soup(POT_I, ["onion"] * 2)],
    )
    sc(
        "cook_idle_full_untouched",
        "An idle 3-onion pot with nobody interacting: current rules leave it idle; old rules start it in the environment phase (tick 1).",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(POT_I, ["onion"] * 3)],
    )
    sc(
        "cook_soup_on_counter_ready_no_tick",
        "A ready soup lying on a counter does not change.",
        [A((1, 1), N), B_idle],
        [STAY, STAY],
        [soup(ISLAND, ["onion"] * 3, 20)],
    )

    # ---- two players, same counter, same tick ----------------------------------------------
    left, up = ((1, 2), E), ((2, 1), S)
    sc(
        "counter_both_reach_same_object",
        "Same tick: P0 (from the west) and P1 (from the north) both reach for the onion on island counter (2,2): P0 gets it, P1 gets nothing.",
        [player(*left), player(*up)],
        [I, I],
        [obj("onion", ISLAND)],
    )
    sc(
        "counter_both_reach_same_object_p1_only_free",
        "Same tick: P0 holds a dish and P1 has empty hands, both interact with island counter (2,2) holding an onion: P0's drop fails (occupied), P1 picks the onion.",
        [player(*left, "dish"), player(*up)],
        [I, I],
        [obj("onion", ISLAND)],
    )
    sc(
        "counter_both_put_down_same",
        "Same tick: P0 (onion) and P1 (dish) both try to put on the empty island counter: P0's onion lands, P1 keeps its dish.",
        [player(*left, "onion"), player(*up, "dish")],
        [I, I],
    )
    sc(
        "counter_pick_then_put_same_tick",
        "Same tick: P0 picks the onion from island counter (2,2), then P1 puts its dish onto the now empty counter.",
        [player(*left), player(*up, "dish")],
        [I, I],
        [obj("onion", ISLAND)],
    )
    sc(
        "counter_hand_over_soup",
        "Same tick: P0 puts a ready soup on island counter (2,2) and P1 (empty hands) picks it up at once.",
        [player(*left, ready()), player(*up)],
        [I, I],
    )

    # ---- movement --------------------------------------------------------------------------
    sc(
        "move_into_counter",
        "P0 faces S at (1,1) and moves N into counter (1,0): blocked, but turns N.",
        [A((1, 1), S), B_idle],
        [N, STAY],
    )
    sc(
        "move_into_dispenser",
        "P0 at (5,2) faces W and moves E into the dish dispenser: blocked, turns E.",
        [A((5, 2), W), B_idle],
        [E, STAY],
    )
    sc(
        "move_into_pot_holding",
        "P0 holds an onion at (2,1) and moves N into pot (2,0): blocked, turns N (still holding).",
        [A((2, 1), S, "onion"), B_idle],
        [N, STAY],
    )
    sc(
        "move_free_both",
        "P0 moves E and P1 moves N, into free cells; held objects move with them.",
        [A((2, 1), S, "onion"), player((4, 3), W, "dish")],
        [E, N],
    )
    sc(
        "move_same_target",
        "P0 at (2,1) moves E and P1 at (4,1) moves W: both aim at (3,1), both stay, facings change.",
        [A((2, 1), N), player((4, 1), N)],
        [E, W],
    )
    sc(
        "move_swap",
        "P0 at (2,1) moves E and P1 at (3,1) moves W (a swap): both stay, facings change.",
        [A((2, 1), N), player((3, 1), N)],
        [E, W],
    )
    sc(
        "move_follow_into_vacated",
        "P0 at (2,1) moves E into (3,1) while P1 leaves (3,1) to the east: both move.",
        [A((2, 1), N), player((3, 1), N)],
        [E, E],
    )
    sc(
        "move_follow_into_vacated_reverse_order",
        "P1 at (2,1) follows P0 who leaves (3,1) eastwards: both move.",
        [A((3, 1), N), player((2, 1), N)],
        [E, E],
    )
    sc(
        "move_blocked_other_moves_into_its_cell",
        "P0 at (5,1) walks E into the tomato dispenser (blocked) while P1 at (4,1) walks E into (5,1): both stay.",
        [A((5, 1), N), player((4, 1), N)],
        [E, E],
    )
    sc(
        "move_into_staying_player",
        "P0 walks E into (3,1) where P1 stays: both stay, P0 turns E, P1 keeps facing.",
        [A((2, 1), N), player((3, 1), S)],
        [E, STAY],
    )
    sc(
        "move_into_interacting_player",
        "P1 walks W into P0's cell while P0 interacts with the onion dispenser: P0 takes an onion, nobody moves.",
        [A((1, 1), W), player((2, 1), S)],
        [I, W],
    )
    sc(
        "move_stay_keeps_orientation",
        "Both players STAY: positions and facings unchanged, timestep advances.",
        [A((2, 1), E), player((4, 3), W)],
        [STAY, STAY],
    )
    sc(
        "move_and_interact",
        "P0 takes an onion from the dispenser while P1 walks S from (4,1) to (4,2).",
        [A((1, 1), W), player((4, 1), N)],
        [I, S],
    )
    sc(
        "move_collision_while_p0_interacts_other_moves",
        "P0 puts an onion into pot (2,0) while P1 collides with a counter: both rewards and facings recorded.",
        [A((2, 1), N, "onion"), player((1, 3), E)],
        [I, W],
    )

    # ---- interact on nothing ---------------------------------------------------------------
    sc(
        "interact_facing_floor_holding",
        "P0 holds an onion and interacts facing the floor cell (3,1): nothing happens.",
        [A((2, 1), E, "onion"), B_idle],
        [I, STAY],
    )
    sc(
        "interact_facing_floor_empty",
        "P0 with empty hands interacts facing floor: nothing happens.",
        [A((2, 1), E), B_idle],
        [I, STAY],
    )
    sc(
        "interact_facing_other_player",
        "P0 holds an onion and interacts facing P1 who stands on (3,1): nothing happens (no hand-over).",
        [A((2, 1), E, "onion"), player((3, 1), W)],
        [I, I],
    )

    # ---- custom shaping --------------------------------------------------------------------
    rs = {
        "PLACEMENT_IN_POT_REW": 1,
        "DISH_PICKUP_REWARD": 2,
        "SOUP_PICKUP_REWARD": 7,
        "DISH_DISP_DISTANCE_REW": 0,
        "POT_DISTANCE_REW": 0,
        "SOUP_DISTANCE_REW": 0,
    }
    sc(
        "shaping_custom_pot_and_dish",
        "Custom rew_shaping_params: P0 puts an onion in a 1-onion pot (+1) while P1 takes a useful dish (+2).",
        [A((2, 1), N, "onion"), player((5, 2), E)],
        [I, I],
        [soup(POT_L, ["onion"])],
        layout=lay(rew_shaping_params=rs),
    )
    sc(
        "shaping_custom_soup_pickup",
        "Custom rew_shaping_params: P0 plates a ready soup (+7).",
        [A((2, 1), N, "dish"), B_idle],
        [I, STAY],
        [soup(POT_L, ["onion"] * 3, 20)],
        layout=lay(rew_shaping_params=rs),
    )
    sc(
        "shaping_both_pot_same_tick",
        "Default shaping: P0 puts an onion into pot (2,0) and P1 one into island pot (3,2) in the same tick: +3 each.",
        [A((2, 1), N, "onion"), player((3, 3), N, "onion")],
        [I, I],
    )

    # ---- classic layouts -------------------------------------------------------------------
    sc(
        "classic_cramped_room_start_both_move",
        "cramped_room start state: P0 moves S, P1 moves W.",
        None,
        [S, W],
        layout="cramped_room",
        timestep=0,
    )
    sc(
        "classic_cramped_room_third_onion",
        "cramped_room: P0 at (2,1) facing N puts the third onion into pot (2,0) (old rules auto-start).",
        [player((2, 1), N, "onion"), player((3, 1), S)],
        [I, STAY],
        [soup((2, 0), ["onion"] * 2)],
        layout="cramped_room",
    )
    sc(
        "classic_cramped_room_serve",
        "cramped_room: P1 at (3,2) facing S delivers a ready 3-onion soup at (3,3).",
        [player((1, 2), N), player((3, 2), S, ready())],
        [STAY, I],
        layout="cramped_room",
    )
    sc(
        "classic_asymmetric_double_delivery",
        "asymmetric_advantages: both players deliver a ready soup in the same tick at the two stations (3,1) and (8,1).",
        [player((3, 2), N, ready()), player((7, 1), E, ready())],
        [I, I],
        layout="asymmetric_advantages",
    )
    sc(
        "classic_asymmetric_two_pots_dish",
        "asymmetric_advantages: P0 takes a dish at (5,4) with one pot cooking and one ready, P1 holds a dish: +3.",
        [player((5, 3), S), player((2, 3), N, "dish")],
        [I, STAY],
        [soup((4, 2), ["onion"] * 3, 3), soup((4, 3), ["onion"] * 3, 20)],
        layout="asymmetric_advantages",
    )
    sc(
        "classic_coordination_ring_counter_handover",
        "coordination_ring: P0 puts an onion on the centre counter (2,2) from the north.",
        [player((2, 1), S, "onion"), player((1, 2), E)],
        [I, STAY],
        layout="coordination_ring",
    )
    sc(
        "classic_forced_coordination_pass",
        "forced_coordination: P1 puts an onion on the dividing counter (2,2) while P0 waits.",
        [player((3, 1), S), player((1, 2), E, "onion")],
        [STAY, I],
        layout="forced_coordination",
    )
    sc(
        "classic_counter_circuit_two_pots",
        "counter_circuit_o_1order: P1 fills pot (3,0) with a third onion while pot (4,0) cooks.",
        [player((3, 3), N), player((3, 1), N, "onion")],
        [STAY, I],
        [soup((3, 0), ["onion"] * 2), soup((4, 0), ["onion"] * 3, 10)],
        layout="counter_circuit_o_1order",
    )


def _scenario_state(mdp, spec):
    if spec["players"] is None:
        st = mdp.get_standard_start_state().deepcopy()
        st.timestep = spec["timestep"]
        return st
    d = {
        "players": copy.deepcopy(spec["players"]),
        "objects": copy.deepcopy(spec["objects"]),
        "bonus_orders": copy.deepcopy(mdp.start_bonus_orders),
        "all_orders": copy.deepcopy(mdp.start_all_orders),
        "timestep": spec["timestep"],
    }
    return OvercookedState.from_dict(d)


def transition_case(name, how, layout, old_dynamics, mdp, state, joint_action, **extra):
    """Run one transition and return the golden case dict (JSON-normalised)."""
    joint_action = tuple(joint_action)
    state_d = to_json_obj(state.to_dict())
    new_state, info = mdp.get_state_transition(state, joint_action)
    case = {
        "name": name,
        "how": how,
        "layout": copy.deepcopy(layout),
        "old_dynamics": bool(old_dynamics),
        "state": state_d,
        "joint_action": [action_to_json(a) for a in joint_action],
        "next_state": to_json_obj(new_state.to_dict()),
        "sparse_reward_by_agent": [int(r) for r in info["sparse_reward_by_agent"]],
        "shaped_reward_by_agent": [int(r) for r in info["shaped_reward_by_agent"]],
    }
    case.update(extra)
    return case, new_state


def hand_built_cases():
    SCENARIOS.clear()
    build_scenarios()
    cases = []
    seen = set()
    for spec in SCENARIOS:
        assert spec["name"] not in seen, spec["name"]
        seen.add(spec["name"])
        for dyn in spec["dynamics"]:
            old = dyn == "old"
            mdp = make_mdp(spec["layout"], old)
            state = _scenario_state(mdp, spec)
            extra = {"category": "hand"}
            if spec.get("quirk"):
                extra["quirk"] = True
            case, _ = transition_case(
                f"{spec['name']}__{dyn}",
                spec["how"],
                spec["layout"],
                old,
                mdp,
                state,
                spec["joint"],
                **extra,
            )
            cases.append(case)
    return cases


def random_cases(n_steps=150, seed=2024):
    cases = []
    for li, layout in enumerate(CLASSIC_LAYOUTS):
        for old in (False, True):
            rng = np.random.default_rng([seed, li, int(old)])
            mdp = make_mdp(layout, old)
            state = mdp.get_standard_start_state().deepcopy()
            dyn = "old" if old else "current"
            for t in range(n_steps):
                idx = rng.integers(0, len(Action.ALL_ACTIONS), size=2)
                joint = tuple(Action.INDEX_TO_ACTION[int(i)] for i in idx)
                case, state = transition_case(
                    f"random_{layout}_{dyn}_{t:03d}",
                    f"Step {t} of a {n_steps}-step trajectory on {layout} from the standard start state with "
                    f"uniformly random joint actions (numpy default_rng([{seed}, {li}, {int(old)}]), "
                    f"rng.integers(0, 6, size=2) per step, indices in Overcooked-AI order).",
                    layout,
                    old,
                    mdp,
                    state,
                    joint,
                    category="random",
                    trajectory=f"{layout}__{dyn}",
                    step=t,
                )
                cases.append(case)
    return cases


def biased_random_cases(n_steps=150, seed=2024, p_interact=0.4):
    """Extra trajectories (category "random_biased"): INTERACT with probability p_interact, else a
    uniformly random one of the other five actions, so that pots, soups and deliveries occur."""
    cases = []
    probs = np.full(len(Action.ALL_ACTIONS), (1.0 - p_interact) / (len(Action.ALL_ACTIONS) - 1))
    probs[Action.ACTION_TO_INDEX[Action.INTERACT]] = p_interact
    for li, layout in enumerate(CLASSIC_LAYOUTS):
        for old in (False, True):
            rng = np.random.default_rng([seed, li, int(old), 1])
            mdp = make_mdp(layout, old)
            state = mdp.get_standard_start_state().deepcopy()
            dyn = "old" if old else "current"
            for t in range(n_steps):
                idx = rng.choice(len(Action.ALL_ACTIONS), size=2, p=probs)
                joint = tuple(Action.INDEX_TO_ACTION[int(i)] for i in idx)
                case, state = transition_case(
                    f"biased_{layout}_{dyn}_{t:03d}",
                    f"Step {t} of a {n_steps}-step trajectory on {layout} from the standard start state; each "
                    f"player INTERACTs with probability {p_interact}, else takes one of the other 5 actions "
                    f"uniformly (numpy default_rng([{seed}, {li}, {int(old)}, 1]).choice(6, size=2, p=...)).",
                    layout,
                    old,
                    mdp,
                    state,
                    joint,
                    category="random_biased",
                    trajectory=f"biased_{layout}__{dyn}",
                    step=t,
                )
                cases.append(case)
    return cases


# ---------------------------------------------------------------------------------------------
# Checking
# ---------------------------------------------------------------------------------------------


def _canon_state(d):
    d = copy.deepcopy(d)
    d["objects"] = sorted(d["objects"], key=lambda o: (tuple(o["position"]), o["name"]))
    return d


def check_file(path) -> int:
    """Re-load the golden file and replay every case through Overcooked-AI. Returns #cases."""
    with gzip.open(path, "rt", encoding="utf-8") as f:
        data = json.load(f)
    for case in data["cases"]:
        mdp = make_mdp(case["layout"], case["old_dynamics"])
        state = OvercookedState.from_dict(case["state"])  # JSON lists accepted back
        # from_dict -> to_dict is the identity on JSON-normalised dicts
        assert _canon_state(to_json_obj(state.to_dict())) == _canon_state(case["state"]), case[
            "name"
        ]
        joint = tuple(action_from_json(a) for a in case["joint_action"])
        new_state, info = mdp.get_state_transition(state, joint)
        got = _canon_state(to_json_obj(new_state.to_dict()))
        assert got == _canon_state(case["next_state"]), case["name"]
        assert list(info["sparse_reward_by_agent"]) == case["sparse_reward_by_agent"], case["name"]
        assert list(info["shaped_reward_by_agent"]) == case["shaped_reward_by_agent"], case["name"]
        # the parsed next_state equals the transition's result as an OvercookedState too
        assert OvercookedState.from_dict(case["next_state"]) == new_state, case["name"]
    return len(data["cases"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument(
        "--steps", type=int, default=150, help="random-trajectory length per layout and dynamics"
    )
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--check", action="store_true", help="only replay an existing file")
    args = ap.parse_args(argv)

    if not args.check:
        cases = (
            hand_built_cases()
            + random_cases(args.steps, args.seed)
            + biased_random_cases(args.steps, args.seed)
        )
        data = {
            "generator": {
                "command": "~/overcooked-ai-ref/bin/python benchmarks/reference/make_overcooked_ai_goldens.py"
                + ("" if args.steps == 150 else f" --steps {args.steps}")
                + ("" if args.seed == 2024 else f" --seed {args.seed}"),
                "overcooked_ai_version": OVERCOOKED_AI_VERSION,
                "numpy_version": np.__version__,
                "python_version": platform.python_version(),
                "old_dynamics": "overcooked-ai 1.1.0 has no old_dynamics flag; old_dynamics=true cases emulate "
                "upstream's later flag: no cook start by hand, and any idle 3-ingredient soup begins cooking in "
                "the environment phase of a step and is cooked once in it (cooking_tick 1 after that step).",
                "json_note": "states are OvercookedState.to_dict() passed through JSON: tuples are lists.",
                "joint_action_format": "Overcooked-AI JSON: [0,-1] N, [0,1] S, [1,0] E, [-1,0] W, [0,0] STAY, "
                "'interact'",
            },
            "cases": cases,
        }
        args.out.parent.mkdir(parents=True, exist_ok=True)
        raw = json.dumps(data, separators=(",", ":"), sort_keys=False).encode("utf-8")
        with open(args.out, "wb") as f:
            # mtime=0 and no file name in the header: byte-identical output for identical input
            with gzip.GzipFile(filename="", mode="wb", fileobj=f, mtime=0, compresslevel=9) as gz:
                gz.write(raw)
        by_cat = {}
        for c in cases:
            by_cat[c["category"]] = by_cat.get(c["category"], 0) + 1
        print(
            f"wrote {args.out} ({os.path.getsize(args.out)} bytes gz, {len(raw)} bytes raw): "
            f"{len(cases)} cases {by_cat}",
            file=sys.stderr,
        )
    n = check_file(args.out)
    print(f"checked {n} cases: JSON round-trip and replay OK", file=sys.stderr)


if __name__ == "__main__":
    main()
