"""Belief channels of the JAX env (``make(..., belief=True)``, ``overcooked_po.jax.memory``):
against a plain-numpy replay of the last-seen rule over the inner env's own observations."""

from __future__ import annotations

import numpy as np
import pytest

from overcooked_po.core import ObservationError

jax = pytest.importorskip("jax")
jnp = jax.numpy

from overcooked_po.jax import MemoryEnv, make  # noqa: E402
from overcooked_po.jax.memory import BELIEF_CHANNELS, OBJECT_CHANNELS  # noqa: E402

WEIGHTS = [0.14, 0.14, 0.14, 0.14, 0.04, 0.4]


def _replay(layout, view, observation, n_games, steps, horizon, seed):
    """Steps the belief env and, beside it, the inner env's observations through a numpy
    last-seen memory; returns how many belief cells were out of view but remembered."""
    env = make(layout, views=view, observation=observation, obs_type="grid", horizon=horizon,
               belief=True)
    inner = env.inner
    c = inner.obs_shape[0]
    assert env.obs_shape == (c + BELIEF_CHANNELS, *inner.obs_shape[1:])
    obs, state = jax.vmap(env.reset)(jax.random.split(jax.random.key(seed), n_games))
    step = jax.jit(jax.vmap(env.step, in_axes=(None, 0, 0)))
    rng = np.random.default_rng(seed)
    objects = slice(c - 2 - OBJECT_CHANNELS, c - 2)

    def look(plain, memory, seen):
        mask = plain[:, :, -1:] > 0
        return np.where(mask, plain[:, :, objects], memory), np.maximum(seen, mask)

    plain = np.asarray(obs[:, :, :c])
    memory, seen = look(plain, np.zeros_like(plain[:, :, objects]),
                        np.zeros_like(plain[:, :, -1:]))
    remembered = 0
    for _ in range(steps):
        acts = rng.choice(6, size=(n_games, inner.n_agents), p=WEIGHTS)
        obs, state, _, done, _ = step(jax.random.key(0), state, jnp.asarray(acts, jnp.int32))
        obs, done = np.asarray(obs), np.asarray(done)
        plain = obs[:, :, :c]
        memory[done], seen[done] = 0.0, 0.0  # a new episode starts a new belief
        memory, seen = look(plain, memory, seen)
        np.testing.assert_array_equal(obs[:, :, c:c + OBJECT_CHANNELS], memory)
        np.testing.assert_array_equal(obs[:, :, -1:], seen)
        out_of_view = (plain[:, :, -1:] == 0) & (memory != 0)
        remembered += int(out_of_view.sum())
    return remembered


def test_belief_channels_keep_what_each_agent_last_saw_through_autoresets():
    # V3 under strict on a kitchen of 5x4: most cells are out of view most of the time;
    # a horizon of 40 ticks makes the games restart 3 times
    remembered = _replay("cramped_room", "V3", "strict", 4, 100, 40, 0)
    assert remembered > 0  # objects out of view are remembered, not just copied from view


@pytest.mark.slow
def test_belief_channels_on_a_wider_kitchen_under_paper():
    assert _replay("counter_circuit_o_1order", "D4", "paper", 4, 200, 60, 1) > 0


@pytest.mark.slow
def test_a_full_view_belief_is_the_observation():
    env = make("cramped_room", views="full", obs_type="grid", belief=True)
    obs, state = env.reset(jax.random.key(0))
    c = env.inner.obs_shape[0]
    for a in ([5, 5], [1, 3], [5, 5]):
        obs, state, *_ = env.step(jax.random.key(0), state, jnp.asarray(a, jnp.int32))
    obs = np.asarray(obs)
    np.testing.assert_array_equal(obs[:, c:c + OBJECT_CHANNELS], obs[:, c - 11:c - 2])
    assert (obs[:, -1] == 1).all()


def test_belief_channels_need_grid_observations_and_a_bool():
    with pytest.raises(ObservationError, match="belief channels need obs_type='grid'"):
        make("cramped_room", obs_type="features", views="full", belief=True)
    with pytest.raises(ObservationError, match="belief='yes' is invalid"):
        make("cramped_room", belief="yes")
    assert isinstance(make("cramped_room", belief=True), MemoryEnv)
