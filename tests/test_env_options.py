"""Env options: legal action masks, small infos, masks in Dict observations, new kitchens per
reset."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import overcooked_po
from agents import AStarRobot
from overcooked_po import layouts
from overcooked_po.core import step
from overcooked_po.core.errors import LayoutError, ObservationError, OvercookedPOError
from overcooked_po.core.state import GameState, Obj
from overcooked_po.envs.masks import action_mask
from overcooked_po.visibility import observe

STAY = 4


def random_states(layout, n: int, seed: int):
    """States from play that mixes the A* robot (planning on the truth) with random actions."""
    rng = np.random.default_rng(seed)
    bots = [AStarRobot(plan_on="truth", view=None, seed=i) for i in range(layout.n_players)]
    state = layout.initial_state()
    out = []
    for _ in range(n):
        info = {"layout": layout, "state": state}
        joint = tuple(
            int(rng.integers(6)) if rng.random() < 0.4
            else bot.act(None, {**info, "agent_index": i})
            for i, bot in enumerate(bots)
        )
        state, _ = step(layout, state, joint)
        out.append(state)
    return out


def outcome(layout, state, joint):
    new, events = step(layout, state, joint)
    return new, events


@pytest.mark.parametrize("name", layouts.names())
def test_masked_actions_change_nothing_and_unmasked_ones_do(name):
    layout = layouts.load(name)
    masked_seen = unmasked_seen = 0
    for state in random_states(layout, 150, seed=len(name))[::3]:
        for i in range(2):
            mask = action_mask(layout, state, i)
            assert mask.dtype == np.int8 and mask.shape == (6,) and mask[STAY] == 1
            for a in (0, 1, 2, 3, 5):
                changes = []
                for b in range(6):
                    joint = (a, b) if i == 0 else (b, a)
                    still = (STAY, b) if i == 0 else (b, STAY)
                    changes.append(outcome(layout, state, joint) != outcome(layout, state, still))
                if mask[a]:
                    unmasked_seen += 1
                    assert any(changes), (name, state, i, a)
                else:
                    masked_seen += 1
                    assert not any(changes), (name, state, i, a)
    assert masked_seen > 0 and unmasked_seen > 0


def test_a_move_that_only_turns_is_allowed():
    layout = layouts.load("cramped_room")
    state = layout.initial_state()  # A0 at (1, 2) facing N, a counter to its W
    assert layout.terrain_at((0, 2)) == "X"
    mask = action_mask(layout, state, 0)
    assert mask[3] == 1  # turns to face the counter
    turned, _ = step(layout, state, (3, STAY))
    assert action_mask(layout, turned, 0)[3] == 0  # facing it already: nothing changes
    assert action_mask(layout, turned, 0)[5] == 0  # an empty counter, empty hands


def test_legal_masks_reach_infos_and_dict_observations():
    env = overcooked_po.parallel_env(layout="cramped_room", action_mask_in_obs=True)
    obs, infos = env.reset(seed=0)
    for agent in env.agents:
        space = env.observation_space(agent)
        assert isinstance(space, gym.spaces.Dict) and space.contains(obs[agent])
        expected = action_mask(env.layout, env.game_state, env.agents.index(agent))
        assert obs[agent]["action_mask"].tolist() == expected.tolist()
        assert infos[agent]["action_mask"].tolist() == expected.tolist()
    legal = overcooked_po.parallel_env(layout="cramped_room", action_mask="legal")
    _, infos = legal.reset(seed=0)
    assert infos["agent_0"]["action_mask"].tolist() != [1] * 6
    ones = overcooked_po.parallel_env(layout="cramped_room")
    assert ones.reset(seed=0)[1]["agent_0"]["action_mask"].tolist() == [1] * 6
    with pytest.raises(OvercookedPOError, match="unknown action_mask 'all'"):
        overcooked_po.parallel_env(action_mask="all")


def test_small_infos_hold_plain_numbers_and_the_same_game():
    small = overcooked_po.parallel_env(layout="RSMM3", infos="small", action_mask="legal")
    full = overcooked_po.parallel_env(layout="RSMM3", action_mask="legal")
    o1, i1 = small.reset(seed=0)
    o2, i2 = full.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        actions = {a: int(rng.integers(6)) for a in small.agents}
        o1, r1, _, _, i1 = small.step(actions)
        o2, r2, _, _, i2 = full.step(actions)
        assert r1 == r2 and all(np.array_equal(o1[a], o2[a]) for a in o1)
        for agent, info in i1.items():
            assert set(info) == {"action_mask", "agent_index", "timestep", "sparse_reward",
                                 "shaped_reward"}
            assert all(isinstance(v, (int, float, np.ndarray)) for v in info.values())
            for key, value in info.items():
                assert np.array_equal(value, i2[agent].get(key, small.game_state.timestep))
    with pytest.raises(OvercookedPOError, match="unknown infos 'tiny'"):
        overcooked_po.parallel_env(infos="tiny")


def test_small_infos_in_the_gym_env_keep_partners_working():
    runs = {}
    for infos in ("full", "small"):
        env = gym.make("OvercookedPO-v0", layout="RSMM3", infos=infos, partner="astar")
        obs, info = env.reset(seed=0)
        assert ("state" in info) == (infos == "full")
        trace = []
        for _ in range(300):
            obs, reward, terminated, truncated, info = env.step(STAY)
            trace.append((reward, info["partner_action"]))
        runs[infos] = trace
    assert runs["small"] == runs["full"]  # the A* partner still sees its full info
    assert sum(r for r, _ in runs["small"]) >= 1


def test_new_kitchen_at_every_reset_with_fixed_spaces():
    env = overcooked_po.parallel_env(layout="random:width=7,height=5", resample_layout=True)
    space = env.observation_space("agent_0")
    kitchens = []
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        kitchens.append(env.layout)
        assert env.layout.shape == (5, 7) and space.contains(obs["agent_0"])
        env.step({a: 0 for a in env.agents})
    assert len(set(kitchens)) == 6
    again = overcooked_po.parallel_env(layout="random:width=7,height=5", resample_layout=True)
    again.reset(seed=3)
    assert again.layout == kitchens[3]  # the reset seed fixes the kitchen
    sampler = overcooked_po.parallel_env(
        layout="cramped_room", layout_sampler=lambda rng: "random:width=5,height=4,seed="
        + str(int(rng.integers(100))))
    sampler.reset(seed=0)
    assert sampler.layout.name.startswith("random:")
    wrong = overcooked_po.parallel_env(layout="cramped_room",
                                       layout_sampler=lambda rng: "random:width=6,height=4")
    with pytest.raises(LayoutError, match="must be 5x4"):
        wrong.reset(seed=0)
    assert wrong.layout.name == "cramped_room" and not wrong.agents  # nothing changed


def test_gym_env_draws_kitchens_and_the_partner_follows():
    env = gym.make("OvercookedPO-v0", layout="random:width=7,height=5", resample_layout=True,
                   partner="astar")
    names = set()
    for seed in range(3):
        env.reset(seed=seed)
        names.add(env.unwrapped.layout.name)
        for _ in range(20):
            env.step(STAY)
    assert len(names) == 3


def test_bad_resample_options():
    with pytest.raises(LayoutError, match="needs a generated kitchen spec"):
        overcooked_po.parallel_env(layout="RSMM3", resample_layout=True)
    with pytest.raises(ObservationError, match="need obs_type='grid'"):
        overcooked_po.parallel_env(layout="random", resample_layout=True, obs_type="symbolic")
    with pytest.raises(LayoutError, match="must be a callable"):
        overcooked_po.parallel_env(layout="random", layout_sampler=3)


def test_api_checks_pass_with_the_new_options():
    from gymnasium.utils.env_checker import check_env
    from pettingzoo.test import parallel_api_test

    parallel_api_test(overcooked_po.parallel_env(layout="cramped_room", infos="small",
                                                 action_mask_in_obs=True), num_cycles=60)
    parallel_api_test(overcooked_po.parallel_env(layout="random:width=6,height=5",
                                                 resample_layout=True), num_cycles=60)
    env = gym.make("OvercookedPO-v0", layout="random:width=6,height=5", resample_layout=True,
                   infos="small", action_mask_in_obs=True, partner="random")
    check_env(env.unwrapped, skip_render_check=True)


def test_agent_id_channel_tells_the_seats_apart():
    plain = overcooked_po.parallel_env(layout="cramped_room")
    env = overcooked_po.parallel_env(layout="cramped_room", agent_id_channel=True,
                                     action_mask_in_obs=True)
    base, _ = plain.reset(seed=0)
    obs, _ = env.reset(seed=0)
    for i, agent in enumerate(env.agents):
        grid = obs[agent]["observation"]
        assert env.observation_space(agent).contains(obs[agent])
        assert grid.shape == (base[agent].shape[0] + 1, 4, 5)
        assert np.array_equal(grid[:-1], base[agent]) and (grid[-1] == i).all()
    with pytest.raises(ObservationError, match="agent_id_channel needs obs_type='grid'"):
        overcooked_po.parallel_env(agent_id_channel=True, obs_type="symbolic")


# A0 (index 0) faces S into A1, who stands in a dead end and cannot leave it.
DEAD_END = """name: dead_end
start_facing: S N
grid:
XXXPX
O  1X
XXX2X
XDXSX
"""
# A1 faces S onto an empty counter; A0 faces the same counter from behind it, out of A1's
# sight under line of sight.
ACROSS = """name: across
start_facing: N S
grid:
XXXPXX
O  2 X
XXXXXX
D  1 S
XXXXXX
"""


def test_a_hidden_teammate_does_not_mask_a_move_into_it():
    layout = layouts.parse_kitchen(DEAD_END)
    state = layout.initial_state()
    south = 1
    assert action_mask(layout, state, 0)[south] == 0  # the truth: A1 cannot make way
    for model, view, allowed in (("paper", "O0", 0), ("strict", "O0", 1), ("strict", "O1", 0)):
        seen = observe(layout, state, 0, view, model)
        assert (seen.players[1] is None) == bool(allowed)
        assert action_mask(layout, state, 0, seen)[south] == allowed, (model, view)


def test_interact_is_judged_from_what_the_agent_sees_of_earlier_players():
    layout = layouts.parse_kitchen(ACROSS)
    empty = layout.initial_state()
    a0 = empty.players[0]
    holding = GameState((a0._replace(held=Obj(9, "onion")), empty.players[1]), {})
    interact = 5
    # Empty hands before an empty counter: only A0 placing its onion first makes INTERACT do
    # something, and A1 sees A0 (and its onion) only where the model says so.
    cases = (
        ("paper", holding, 1),
        ("paper", empty, 0),
        ("strict+los", holding, 0),  # A0 hidden behind the counter: counts as absent
        ("strict", holding, 1),  # no line of sight: A0 is in view
        ("agents=always,held=in_view+los", holding, 1),  # A0 seen, its hands not
        ("agents=always,held=in_view+los", empty, 1),
    )
    for model, state, allowed in cases:
        seen = observe(layout, state, 1, "D4", model)
        assert action_mask(layout, state, 1, seen)[interact] == allowed, (model, state)
        env = overcooked_po.parallel_env(layout=layout, views="D4", observation=model,
                                         action_mask="legal")
        _, infos = env.reset(seed=0, options={"state": state})
        assert infos["agent_1"]["action_mask"][interact] == allowed, (model, state)


def test_legal_masks_under_a_model_do_not_depend_on_hidden_teammates():
    layout = layouts.parse_kitchen(ACROSS)
    a0, a1 = layout.initial_state().players
    masks, hidden = set(), 0
    for cell in sorted(layout.floor - {a1.position}):
        for facing in ((0, -1), (0, 1), (1, 0), (-1, 0)):
            for held in (None, Obj(9, "onion"), Obj(9, "dish")):
                state = GameState((a0._replace(position=cell, orientation=facing, held=held),
                                   a1), {})
                seen = observe(layout, state, 1, "D4", "strict+los")
                if seen.players[0] is None:
                    hidden += 1
                    masks.add(tuple(action_mask(layout, state, 1, seen)))
    assert hidden >= 12 and len(masks) == 1  # A0 behind the counter, facing it or not


def test_legal_masks_under_paper_with_line_of_sight_are_the_states():
    layout = layouts.load("RSMM3")
    for state in random_states(layout, 120, seed=3)[::4]:
        for i in range(2):
            seen = observe(layout, state, i, "D4", "paper+los")  # sees every agent
            assert (action_mask(layout, state, i, seen).tolist()
                    == action_mask(layout, state, i).tolist())
