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

import numpy as np
import pytest

from overcooked_po.compat.overcooked_ai import (
    INDEX_TO_ACTION,
    load_layout,
    state_from_dict,
    state_to_dict,
    to_action_index,
    transition,
)
from overcooked_po.core import ActionError, LayoutError, StateError
from overcooked_po.core.rules import rewards_by_agent, step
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


# -- transition against step, and bad input ---------------------------------------------------


def _trajectory(layout, seed, n=300):
    """(state, index joint action) pairs of seeded random play from the start state."""
    rng = np.random.default_rng(seed)
    state, out = layout.initial_state(), []
    for a in rng.integers(6, size=(n, layout.n_players)).tolist():
        out.append((state, tuple(a)))
        state, _ = step(layout, state, tuple(a))
    return out


@pytest.mark.parametrize("name", CLASSIC)
def test_transition_gives_exactly_what_step_gives(name):
    layout = load_layout(name)
    for state, joint in _trajectory(layout, seed=len(name)):
        before = state.copy()
        want, events = step(layout, state, joint)
        sparse, shaped = rewards_by_agent(events, layout.n_players)
        for form in (joint, tuple(INDEX_TO_ACTION[i] for i in joint), list(joint)):
            got, info = transition(layout, state, form)
            assert got == want and info["events"] == events
            assert info["sparse_reward_by_agent"] == sparse
            assert info["shaped_reward_by_agent"] == shaped
            assert state == before
        as_dict, info = transition(layout, state_to_dict(state, layout, include_ids=True), joint)
        assert as_dict == state_to_dict(want, layout) and info["events"] == events


GOOD_ACTIONS = [
    (0, 0), (5, 5), (np.int64(3), 3), (np.int8(0), 0), (np.array(2), 2), ((0, -1), 0),
    ([0, 1], 1), ((1, 0), 2), ((-1, 0), 3), ((0, 0), 4), ("interact", 5), ("INTERACT", 5),
    ("Interact", 5), (np.array([1, 0]), 2), ((np.int64(-1), np.int64(0)), 3), ((1.0, 0), 2),
]
BAD_ACTIONS = [
    True, False, np.bool_(True), 1.0, 2.5, np.float64(1.0), float("nan"), -1, 6, 10**30,
    "jump", "", "5", b"interact", None, (1, 1), (1.5, 0), ("1", 0), (0, 1, 0), (0,), [0], [],
    ([1], 0), np.array([1, 1]), np.array(2.5), np.array([]), np.array([[0, 1]]), {"a": 1},
    object(), {0, 1},
]


@pytest.mark.parametrize("action, index", GOOD_ACTIONS, ids=repr)
def test_overcooked_ai_action_forms(action, index):
    layout = load_layout("cramped_room")
    state = layout.initial_state()
    assert to_action_index(action) == index
    for _ in range(2):  # the second call takes the cached path
        got, _ = transition(layout, state, (action, 4))
        assert got == step(layout, state, (index, 4))[0]


@pytest.mark.parametrize("action", BAD_ACTIONS, ids=repr)
@pytest.mark.parametrize("agent", [0, 1])
def test_bad_actions_name_the_agent_and_change_nothing(action, agent):
    layout = load_layout("cramped_room")
    state = layout.initial_state()
    before = state.copy()
    for good in ((1, 4), ((0, 1), (0, 0)), ("interact", "interact")):
        transition(layout, state, good)  # warm the cache with valid look-alikes
        joint = list(good)
        joint[agent] = action
        for form in (tuple(joint), joint):
            with pytest.raises(ActionError, match=rf"for agent {agent}\b.*valid"):
                transition(layout, state, form)
            with pytest.raises(ActionError, match=rf"for agent {agent}\b"):
                transition(layout, state_to_dict(state, layout), form)
    with pytest.raises(ActionError, match=f"agent {agent}"):
        to_action_index(action, agent)
    assert state == before


@pytest.mark.parametrize(
    "joint, match",
    [
        ("ab", "must be a sequence"), (b"\x01\x05", "must be a sequence"), (5, "sequence"),
        (None, "sequence"), ({0: 1, 1: 5}, "sequence"), ({1, 5}, "sequence"),
        (np.array(3), "sequence"), ((1,), "has 1 actions"), ((1, 2, 3), "has 3 actions"),
        ([], "has 0 actions"), (np.array([1, 2, 3]), "has 3 actions"),
        (((0, 1),), "has 1 actions"),
    ],
    ids=repr,
)
def test_bad_joint_actions(joint, match):
    layout = load_layout("cramped_room")
    state = layout.initial_state()
    with pytest.raises(ActionError, match=match):
        transition(layout, state, joint)
    assert state == layout.initial_state()


def test_numpy_joint_actions():
    layout = load_layout("cramped_room")
    state = layout.initial_state()
    want = step(layout, state, (2, 5))[0]
    assert transition(layout, state, np.array([2, 5]))[0] == want
    directions = np.array([[1, 0], [0, 0]])
    assert transition(layout, state, directions)[0] == step(layout, state, (2, 4))[0]


@pytest.mark.parametrize("bad", [5, None, "state", [1, 2], (1, 2), 2.5])
def test_transition_refuses_a_state_that_is_neither_form(bad):
    with pytest.raises(StateError, match=type(bad).__name__):
        transition(load_layout("cramped_room"), bad, (4, 4))


def _soup(**fields):
    return {"name": "soup", "position": [2, 0], "_ingredients": [{"name": "onion"}], **fields}


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d.update(players=5), r"players is 5, not a list"),
        (lambda d: d.pop("players"), r"no 'players'"),
        (lambda d: d["players"].__setitem__(0, 5), r"player 0 is 5, not a dict"),
        (lambda d: d["players"][1].update(position=[1.5, 1]), r"player 1 position \[1.5, 1\]"),
        (lambda d: d["players"][0].update(position=[True, 2]), r"position \[True, 2\]"),
        (lambda d: d["players"][0].update(position=["1", "2"]), r"\['1', '2'\]"),
        (lambda d: d["players"][0].update(position=[1, 2, 3]), r"\[1, 2, 3\]"),
        (lambda d: d["players"][0].update(position=[10**400, 1]),
         r"position \(10+\.\.\.0+, 1\) is not a floor"),
        (lambda d: d["players"][0].update(position=[3, 1]), r"two players share"),
        (lambda d: d["players"][0].update(held_object=5), r"held_object is 5"),
        (lambda d: d["players"][0].update(held_object={"name": "cake"}), r"'cake'"),
        (lambda d: d.update(objects={"a": 1}), r"objects is \{'a': 1\}, not a list"),
        (lambda d: d["objects"].append(7), r"objects\[0\] is 7"),
        (lambda d: d["objects"].append({"name": "onion", "position": [99, 0]}), r"\(99, 0\).*off"),
        (lambda d: d["objects"].append({"name": "onion", "position": [-1, 0]}), r"\(-1, 0\).*off"),
        (lambda d: d["objects"].append({"name": "onion", "position": [0, 0.5]}), r"\[0, 0.5\]"),
        (lambda d: d["objects"].extend([{"name": "onion", "position": [0, 0], "object_id": 3},
                                        {"name": "dish", "position": [4, 0], "object_id": 3}]),
         r"object id 3 is used twice"),
        (lambda d: d["objects"].append({"name": "onion", "position": [0, 0], "object_id": -3}),
         r"id -3"),
        (lambda d: d["objects"].append({"name": "onion", "position": [0, 0], "object_id": True}),
         r"object_id True"),
        (lambda d: d["objects"].append({"name": "onion", "position": [0, 0], "object_id": "7"}),
         r"object_id '7'"),
        (lambda d: d["objects"].append({"name": "onion", "position": [0, 0]})
         or d["objects"].append({"name": "dish", "position": [0, 0]}), r"two objects at \(0, 0\)"),
        (lambda d: d["objects"].append({"name": "soup", "position": [1, 1]}), r"lies on ' '"),
        (lambda d: d["objects"].append(_soup(cooking_tick="a")), r"cooking_tick 'a'"),
        (lambda d: d["objects"].append(_soup(cooking_tick=-5)), r"cooking_tick -5"),
        (lambda d: d["objects"].append(_soup(cooking_tick=1.5)), r"cooking_tick 1.5"),
        (lambda d: d["objects"].append(_soup(cooking_tick=2, cook_time=2.5)), r"cook_time 2.5"),
        (lambda d: d["objects"].append(_soup(_ingredients=5)), r"ingredients is 5"),
        (lambda d: d["objects"].append(_soup(_ingredients=[{"name": []}])), r"ingredient \[\]"),
        (lambda d: d["objects"].append(_soup(_ingredients=["onion"] * 4)), r"4 ingredients"),
        (lambda d: d["objects"].append(_soup(_ingredients=[], cooking_tick=3)), r"without ingred"),
        (lambda d: d.update(timestep=-5), r"timestep -5"),
        (lambda d: d.update(timestep=2.7), r"timestep 2.7"),
        (lambda d: d.update(timestep="x"), r"timestep 'x'"),
        (lambda d: d.update(timestep=None), r"timestep None"),
        (lambda d: d.update(all_orders=5), r"all_orders is 5"),
        (lambda d: d.update(all_orders=[5]), r"order 5"),
        (lambda d: d.update(all_orders=[{"ingredients": ["cake"]}]), r"cake"),
    ],
)
def test_malformed_state_dicts_name_the_field_and_value(mutate, match):
    layout = load_layout("cramped_room")
    d = json.loads(json.dumps(state_to_dict(layout.initial_state(), layout)))
    mutate(d)
    before = json.dumps(d)
    with pytest.raises(StateError, match=match):
        state_from_dict(d, layout)
    with pytest.raises(StateError, match=match):
        transition(layout, d, (4, 4))
    assert json.dumps(d) == before


@pytest.mark.parametrize("bad", [[1, 2], "state", 5, None])
def test_state_from_dict_needs_a_dict(bad):
    with pytest.raises(StateError, match="not a dict"):
        state_from_dict(bad, load_layout("cramped_room"))
