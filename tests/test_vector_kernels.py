"""The batched engine's compiled kernels (numba) against its numpy code, tick for tick.

The numpy code is held to the scalar engine by tests/test_vector.py; here two engines, one per
backend, take the same actions (the batched greedy cook in both seats, a fifth of its actions
replaced by random ones, games restarted now and then) and must agree after every tick on every
state array, reward, event count and observation.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from overcooked_po import layouts
from overcooked_po.core import LayoutError, OvercookedPOError, make_layout
from overcooked_po.vector import OvercookedPOVectorParallelEnv, VectorEngine, engine, kernels
from overcooked_po.vector.greedy import GreedyPartner

pytestmark = pytest.mark.skipif(not kernels.available(), reason="numba is not installed")

STATE = ("pos", "ori", "held", "grid", "timestep", "next_id", "_layer")
MODELS = ("paper", "strict", {"agents": "in_view"}, {"held": "in_view", "pots": "always"})


def _same(a: VectorEngine, b: VectorEngine, where: str) -> None:
    for name in STATE:
        assert np.array_equal(getattr(a, name), getattr(b, name)), f"{name} differs {where}"


def _lockstep(layout, views, observation, n_games: int, ticks: int, seed: int) -> np.ndarray:
    """Step a numpy and a numba engine side by side; returns the events by kind."""
    ref = VectorEngine(layout, n_games, views=views, observation=observation, backend="numpy")
    fast = VectorEngine(layout, n_games, views=views, observation=observation, backend="numba")
    assert (ref.backend, fast.backend) == ("numpy", "numba")
    rng = np.random.default_rng(seed)
    cooks = [GreedyPartner(seed + k) for k in range(ref.n_players)]
    totals = np.zeros(7, np.int64)
    half = np.arange(0, n_games, 2)
    for t in range(ticks):
        joint = np.stack([c.act_batch(None, ref, k) for k, c in enumerate(cooks)], axis=1)
        noise = rng.random(joint.shape) < 0.2
        joint[noise] = rng.integers(0, 6, int(noise.sum()))
        a, b = ref.step(joint), fast.step(joint)
        for name in ("sparse", "shaped", "event_counts"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), f"{name} at tick {t}"
        totals += a.event_counts.sum(0)
        _same(ref, fast, f"at tick {t}")
        assert np.array_equal(ref.observe_all(), fast.observe_all()), f"observations at {t}"
        assert np.array_equal(ref.observe(1, half), fast.observe(1, half))
        restart = rng.random(n_games) < 0.01
        ref.reset(restart)
        fast.reset(restart)
    return totals


@pytest.mark.parametrize("name", ["cramped_room", "counter_circuit_o_1order", "RSMM3"])
def test_compiled_tick_and_observations_equal_numpy(name):
    """Kitchens with dispensers and a study kitchen with items lying out: every state array,
    reward, event count and both agents' observations, under the `strict` model."""
    totals = _lockstep(name, {"agent_0": "V3", "agent_1": "D4+los"}, "strict", 8, 250, seed=1)
    assert totals[[0, 1, 2]].min() > 0, totals  # pickups, drops and potting happened
    if name != "RSMM3":
        assert totals[6] > 0, totals  # soups were served


@pytest.mark.slow
@pytest.mark.parametrize("observation", MODELS, ids=str)
@pytest.mark.parametrize("name", layouts.names())
def test_compiled_equals_numpy_on_every_kitchen_and_model(name, observation):
    """Every built-in kitchen under every combination of the observation model's parts."""
    _lockstep(name, {"agent_0": "O4", "agent_1": "V5"}, observation, 12, 400, seed=2)


def test_compiled_equals_numpy_on_rule_variants():
    """Settings the built-in kitchens leave out: interact-to-cook against auto cook, tomatoes,
    recipe values and times, shaping, three players and soups lying out or half cooked."""
    rows = ["XXPXXPX", "O T  1X", "X   2 D", "X3    S", "XXoXdXX"]
    start = (("soup", (2, 0), ("onion",), -1), ("soup", (5, 0), ("onion", "tomato"), -1),
             ("soup", (0, 0), ("onion",), 0, 2))
    variants = [
        dict(recipe_values=[[["onion"], 4], [["onion", "tomato"], 9]],
             recipe_times=[[["onion"], 2], [["tomato"], 3]], max_ingredients=4),
        dict(auto_cook=True, onion_value=3, tomato_value=5, onion_time=2, tomato_time=1,
             shaping={"PLACEMENT_IN_POT_REW": 1.5, "SOUP_PICKUP_REWARD": 2,
                      "DISH_PICKUP_REWARD": 0.5}),
    ]
    for settings in variants:
        layout = make_layout("variant", rows, horizon=120, start_items=start, **settings)
        ref = VectorEngine(layout, 16, views="V3", observation="strict", backend="numpy")
        fast = VectorEngine(layout, 16, views="V3", observation="strict", backend="numba")
        rng = np.random.default_rng(3)
        for t in range(300):
            joint = rng.choice(6, size=(16, 3), p=[0.14, 0.14, 0.14, 0.14, 0.04, 0.4])
            a, b = ref.step(joint), fast.step(joint)
            assert np.array_equal(a.shaped, b.shaped) and np.array_equal(a.sparse, b.sparse)
            assert np.array_equal(a.event_counts, b.event_counts)
            _same(ref, fast, f"at tick {t}")
            assert np.array_equal(ref.observe_all(), fast.observe_all())
            if t % 97 == 96:
                ref.reset()
                fast.reset()


def test_threaded_tick_and_observations_equal_one_thread(monkeypatch):
    """Ticks and observation blocks cut among threads (forced here with thresholds of 8
    games and 1 byte) are those of the numpy code, for all games and for a subset in any
    order."""
    ref = VectorEngine("cramped_room", 64, views="V3", observation="strict", backend="numpy")
    fast = VectorEngine("cramped_room", 64, views="V3", observation="strict", backend="numba")
    monkeypatch.setattr(engine, "THREADS", 3)
    monkeypatch.setattr(engine, "THREAD_GAMES", 8)
    monkeypatch.setattr(engine, "THREAD_BYTES", 1)
    rng = np.random.default_rng(0)
    cook = GreedyPartner(0)
    for t in range(120):
        joint = np.stack([cook.act_batch(None, ref, 0), rng.integers(0, 6, 64)], axis=1)
        a, b = ref.step(joint), fast.step(joint)
        assert np.array_equal(a.shaped, b.shaped) and np.array_equal(a.event_counts,
                                                                     b.event_counts)
        _same(ref, fast, f"at tick {t}")
    games = rng.permutation(64)[:37]
    assert np.array_equal(fast.observe_all(), ref.observe_all())
    assert np.array_equal(fast.observe_all(games), ref.observe_all(games))
    assert np.array_equal(fast.observe(0, games), ref.observe(0, games))


FORK_SCRIPT = """
import multiprocessing, sys
from overcooked_po.vector import VectorEngine, engine
engine.THREADS, engine.THREAD_BYTES = 2, 1
expected = VectorEngine("cramped_room", 8, backend="numba").observe_all().sum()  # makes the pool

def child(conn):
    conn.send(VectorEngine("cramped_room", 8, backend="numba").observe_all().sum())

ctx = multiprocessing.get_context("fork")
parent, end = ctx.Pipe()
proc = ctx.Process(target=child, args=(end,))
proc.start()
ok = parent.poll(60) and parent.recv() == expected
proc.kill()
sys.exit(0 if ok else 1)
"""


@pytest.mark.slow
def test_threaded_observations_work_in_a_forked_child():
    """The engine's threads are made anew in a forked child: it does not wait forever on
    the parent's pool (in a fresh interpreter, with no other library's threads around)."""
    done = subprocess.run([sys.executable, "-c", FORK_SCRIPT], timeout=300)
    assert done.returncode == 0, "the forked child hung or observed something else"


def test_backend_choice_is_checked(monkeypatch):
    """An unknown backend names the valid ones; asking for numba without it says how to get
    it; ``auto`` falls back to numpy."""
    with pytest.raises(LayoutError, match=r"backend 'jax' is not one of \['auto', 'numba'"):
        VectorEngine("cramped_room", 2, backend="jax")
    monkeypatch.setattr(kernels, "available", lambda: False)
    with pytest.raises(LayoutError, match=r"overcooked_po\[fast\]"):
        VectorEngine("cramped_room", 2, backend="numba")
    assert VectorEngine("cramped_room", 2).backend == "numpy"


def test_bad_indices_are_refused_before_the_compiled_code():
    """Out-of-range game indices and agents that are not indices raise a package error
    (the compiled code reads no memory outside the arrays)."""
    fast = VectorEngine("cramped_room", 4, backend="numba")
    with pytest.raises(OvercookedPOError, match="game index 9 is not in 0..3"):
        fast.observe(0, [1, 9])
    with pytest.raises(OvercookedPOError, match="game index -1"):
        fast.observe_all([-1])
    for agent in (2, -1, 0.5, True):
        with pytest.raises(OvercookedPOError, match=f"agent {agent!r} is not an index 0..1"):
            fast.observe(agent)


@pytest.mark.parametrize("threads", [False, True], ids=["one call", "threaded"])
def test_bad_action_in_a_late_game_changes_no_game(monkeypatch, threads):
    """The compiled tick checks every action before it moves any game: an action out of range
    in the last game leaves the games before it untouched, one call or cut among threads."""
    if threads:
        monkeypatch.setattr(engine, "THREAD_GAMES", 2)
        monkeypatch.setattr(engine, "THREADS", 2)
    fast = VectorEngine("cramped_room", 4, backend="numba")
    fast.step(np.full((4, 2), 5))  # a tick in, so state arrays are not the start's
    before = {name: getattr(fast, name).copy() for name in STATE}
    joint = np.ones((4, 2), np.int64)
    joint[3, 0] = -1
    with pytest.raises(OvercookedPOError, match="action -1 for agent 0 of game 3 is invalid"):
        fast.step(joint)
    for name, value in before.items():
        assert np.array_equal(getattr(fast, name), value), f"{name} changed"
    assert fast.step(np.ones((4, 2), np.int64)).sparse.shape == (4, 2)


def test_parallel_env_observations_from_the_compiled_code():
    """The self-play vector env on the compiled engine: each agent's block is that agent's
    observation of every game, and a bad action still names the agent."""
    env = OvercookedPOVectorParallelEnv(4, "cramped_room", views="V3")
    assert env.engine.backend == "numba"
    obs, _ = env.reset(seed=0)
    for k, agent in enumerate(env.possible_agents):
        assert np.array_equal(obs[agent], env.engine.observe(k))
    with pytest.raises(OvercookedPOError, match="actions\\['agent_1'\\] must be 4 integers 0..5"):
        env.step({"agent_0": np.zeros(4, int), "agent_1": np.array([0, 1, 6, 2])})
