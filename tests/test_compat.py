"""Overcooked-AI interop: state dicts, layout files, and transitions against recorded goldens.

The goldens in tests/data/overcooked_ai_golden.json.gz were produced by
benchmarks/reference/make_overcooked_ai_goldens.py, run in a separate virtual environment with
overcooked-ai==1.1.0 (benchmarks/reference/README.md says how): every case is a state built by
hand (or reached by seeded random play from a classic layout's start), one joint action, and
the next state and per-agent rewards that Overcooked-AI's get_state_transition returned.
"""

import gzip
import json
from pathlib import Path

import pytest

from overcooked_po.compat.overcooked_ai import (
    load_layout,
    state_from_dict,
    state_to_dict,
    to_action_index,
    transition,
)
from overcooked_po.core import ActionError, LayoutError, StateError
from overcooked_po.layouts import CLASSIC

GOLDEN = Path(__file__).parent / "data" / "overcooked_ai_golden.json.gz"
CASES = json.loads(gzip.open(GOLDEN).read())["cases"]


def normalized(d):
    """JSON form, objects sorted by position, soup ingredients as sorted multisets.

    Overcooked-AI lists a soup's ingredients in the order they went in; a soup's recipe is the
    multiset, so the order carries no meaning and is compared sorted.
    """
    d = json.loads(json.dumps(d))

    def obj(o):
        if o is None:
            return None
        o = {k: v for k, v in o.items() if k != "object_id"}
        if "_ingredients" in o:
            o["_ingredients"] = sorted(o["_ingredients"], key=lambda i: i["name"])
        return o

    return {
        "players": [{**p, "held_object": obj(p["held_object"])} for p in d["players"]],
        "objects": sorted((obj(o) for o in d["objects"]), key=lambda o: o["position"]),
        "bonus_orders": sorted(d["bonus_orders"], key=str),
        "all_orders": sorted(d["all_orders"], key=str),
        "timestep": d["timestep"],
    }


def case_layout(case):
    source = case["layout"]
    return load_layout(source, old_dynamics=case["old_dynamics"])


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_transition_matches_overcooked_ai(case):
    layout = case_layout(case)
    before = json.dumps(case["state"])
    next_state, info = transition(layout, case["state"], case["joint_action"])
    assert json.dumps(case["state"]) == before  # the input is untouched
    assert normalized(next_state) == normalized(case["next_state"]), case["how"]
    assert info["sparse_reward_by_agent"] == case["sparse_reward_by_agent"], case["how"]
    assert info["shaped_reward_by_agent"] == case["shaped_reward_by_agent"], case["how"]


def test_goldens_cover_both_cook_rules_and_random_play():
    kinds = {(c["old_dynamics"], c.get("category")) for c in CASES}
    assert {(False, "hand"), (True, "hand")} <= kinds
    assert any(c.get("category") != "hand" for c in CASES)
    assert len({c["name"] for c in CASES if c.get("category") == "hand"}) >= 60


@pytest.mark.parametrize("name", CLASSIC)
def test_state_dict_round_trip(name):
    layout = load_layout(name)
    state = layout.initial_state()
    d = state_to_dict(state, layout, include_ids=True)
    assert state_from_dict(d, layout) == state
    assert set(d) == {"players", "objects", "bonus_orders", "all_orders", "timestep"}


def test_transition_on_game_states_leaves_input_untouched_and_runs_past_400_ticks():
    layout = load_layout("cramped_room")
    state = layout.initial_state()
    state.timestep = 10_000
    before = state.copy()
    new, info = transition(layout, state, [(0, 1), "interact"])
    assert state == before and new.timestep == 10_001
    assert set(info) >= {"sparse_reward_by_agent", "shaped_reward_by_agent", "events"}


def test_layout_files_load_without_eval(tmp_path):
    path = tmp_path / "mine.layout"
    path.write_text('{"grid": """XXPXX\nO1 2D\nXXSXX""", "cook_time": 7, "onion_value": 3, '
                    '"tomato_value": 2, "rew_shaping_params": None}')
    layout = load_layout(path)
    assert layout.name == "mine" and layout.recipe_time(("onion",)) == 7
    assert layout.recipe_value(("onion", "onion", "tomato")) == 8
    evil = tmp_path / "evil.layout"
    evil.write_text('__import__("os").system("echo pwned")')
    with pytest.raises(LayoutError, match="not a Python dict literal"):
        load_layout(evil)


def test_layout_start_state_is_used():
    layout = load_layout("cramped_room")
    d = state_to_dict(layout.initial_state(), layout)
    d["objects"] = [{"name": "onion", "position": (0, 0)}]
    custom = load_layout({"grid": "XXPXX\nO  2O\nX1  X\nXDXSX", "start_state": d,
                          "start_all_orders": [{"ingredients": ["onion"] * 3}]})
    assert [o.kind for o in custom.initial_state().objects.values()] == ["onion"]


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d["players"].pop(), "players"),
        (lambda d: d["players"][0].update(position=(0, 0)), "not a floor cell"),
        (lambda d: d["players"][0].update(orientation=(1, 1)), "orientation"),
        (lambda d: d["objects"].append({"name": "cake", "position": (0, 1)}), "cake"),
        (lambda d: d["objects"].append({"name": "onion", "position": (1, 1)}), "lies on"),
        (lambda d: d.update(all_orders=[{"ingredients": ["tomato"]}]), "orders"),
    ],
)
def test_bad_state_dicts(mutate, match):
    layout = load_layout("cramped_room")
    d = json.loads(json.dumps(state_to_dict(layout.initial_state(), layout)))
    mutate(d)
    with pytest.raises(StateError, match=match):
        state_from_dict(d, layout)


def test_actions_in_overcooked_ai_forms():
    assert [to_action_index(a) for a in [(0, -1), [0, 1], (1, 0), (-1, 0), (0, 0), "interact"]] \
        == [0, 1, 2, 3, 4, 5]
    with pytest.raises(ActionError, match="agent 1"):
        transition(load_layout("cramped_room"), load_layout("cramped_room").initial_state(),
                   [(0, 0), "jump"])


def test_unknown_classic_layout_and_keys():
    with pytest.raises(LayoutError, match="cramped_room"):
        load_layout("no_such_kitchen")
    with pytest.raises(LayoutError, match="unknown key"):
        load_layout({"grid": "XXPXX\nO1 2D\nXXSXX", "colour": "red"})
