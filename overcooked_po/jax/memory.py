"""Belief channels for the JAX env: each agent's grid observation with what it last saw.

:class:`MemoryEnv` wraps a grid-observation :class:`~overcooked_po.jax.env.JaxEnv` and adds
to every agent's observation 10 channels, its belief about the objects of every cell: the 9
object channels (ingredients, soups, cooking time left, ready soups, dishes, onions,
tomatoes) of each cell as the agent last saw it, and one channel that is 1 where the agent
has seen the cell this episode. A cell in view shows its contents now; a cell out of view
keeps its contents at the last tick it was in view; a cell never seen is 0. This is the
last-seen rule of the paper's belief update (docs/rules.md#beliefs) for loose objects
and pots, without its inference rules: nothing changes out of view, so a pot seen cooking
keeps the cooking time it had then. An item in a seen agent's hands counts at that agent's
cell, as in the observation.

The belief is computed from the observations alone (their view-mask channel says what was
seen), lives in :class:`MemoryState` beside the game's state and starts again with every
episode (autoreset included), so ``reset`` and ``step`` stay pure and jit/vmap/scan-able.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from ..core.errors import ObservationError

#: Object channels of a grid observation (they end 2 channels before the last) and the
#: channels the belief adds.
OBJECT_CHANNELS = 9
BELIEF_CHANNELS = OBJECT_CHANNELS + 1


class MemoryState(NamedTuple):
    """A game and its agents' beliefs: ``env`` the game's :class:`State`; ``memory`` float32
    ``(n_agents, 9, height, width)`` the object channels as last seen; ``seen`` float32
    ``(n_agents, 1, height, width)`` 1 where the cell was seen this episode."""

    env: Any  # the game's overcooked_po.jax.State
    memory: jax.Array
    seen: jax.Array


class MemoryEnv:
    """A grid-observation :class:`JaxEnv` whose observations carry belief channels (see the
    module docstring): ``obs_shape`` has :data:`BELIEF_CHANNELS` more channels than the
    inner env's. ``reset``, ``step``, ``step_env`` and ``central`` as :class:`JaxEnv`'s, on a
    :class:`MemoryState`; every other attribute is the inner env's."""

    def __init__(self, env: Any) -> None:
        """``env``: a grid-observation :class:`~overcooked_po.jax.env.JaxEnv`."""
        if env.obs_type != "grid":
            raise ObservationError(f"belief channels need obs_type='grid', got "
                                   f"{env.obs_type!r}")
        self.inner = env
        c, h, w = env.obs_shape
        self._objects = slice(c - 2 - OBJECT_CHANNELS, c - 2)
        self.obs_shape = (c + BELIEF_CHANNELS, h, w)
        self.central_shape = env.central_shape

    def __getattr__(self, name: str) -> Any:
        if name == "inner":  # not set yet
            raise AttributeError(name)
        return getattr(self.inner, name)

    def _remember(self, obs: jax.Array, memory: jax.Array, seen: jax.Array
                  ) -> tuple[jax.Array, jax.Array, jax.Array]:
        """The observation with the belief channels, and the belief after it."""
        mask = obs[:, -1:] > 0  # (p, 1, h, w): the cells each agent sees now
        memory = jnp.where(mask, obs[:, self._objects], memory)
        seen = jnp.maximum(seen, mask.astype(jnp.float32))
        return jnp.concatenate([obs, memory, seen], axis=1), memory, seen

    def _start(self, obs: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        p, _, h, w = obs.shape
        return self._remember(
            obs, jnp.zeros((p, OBJECT_CHANNELS, h, w), jnp.float32),
            jnp.zeros((p, 1, h, w), jnp.float32))

    def reset(self, key: jax.Array) -> tuple[jax.Array, MemoryState]:
        """``(obs, state)`` at the start, the belief being the first observation."""
        obs, env_state = self.inner.reset(key)
        out, memory, seen = self._start(obs)
        return out, MemoryState(env_state, memory, seen)

    def step(self, key: jax.Array, state: MemoryState, actions: jax.Array):
        """:meth:`JaxEnv.step` (with autoreset); the belief takes in the new observation,
        and starts again from it when the game ended."""
        obs, env_state, rewards, done, infos = self.inner.step(key, state.env, actions)
        keep = ~done  # a new episode forgets the old one's belief before its first look
        out, memory, seen = self._remember(obs, state.memory * keep, state.seen * keep)
        return out, MemoryState(env_state, memory, seen), rewards, done, infos

    def step_env(self, key: jax.Array, state: MemoryState, actions: jax.Array):
        """:meth:`JaxEnv.step_env` (no autoreset): the belief after the tick."""
        obs, env_state, rewards, done, infos = self.inner.step_env(key, state.env, actions)
        out, memory, seen = self._remember(obs, state.memory, state.seen)
        return out, MemoryState(env_state, memory, seen), rewards, done, infos

    def central(self, state: MemoryState) -> jax.Array:
        """The inner env's :meth:`JaxEnv.central` of the game."""
        return self.inner.central(state.env)

    def __repr__(self) -> str:
        return f"MemoryEnv({self.inner!r})"
