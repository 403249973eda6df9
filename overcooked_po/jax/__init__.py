"""The game as pure JAX functions for compiled training loops (the ``jax`` extra):
``overcooked_po.jax.make(layout, views=..., observation=..., obs_type=...)`` returns a
:class:`JaxEnv` with ``reset(key) -> (obs, state)`` and ``step(key, state, actions) -> (obs,
state, rewards, done, infos)`` (autoreset inside ``step``), identical to the numpy batched
engine tick for tick; ``belief=True`` adds each agent's belief channels (what it last saw of
every cell, :class:`MemoryEnv`)."""

from .env import OBS_TYPES, JaxEnv, State, make
from .memory import MemoryEnv, MemoryState

__all__ = ["OBS_TYPES", "JaxEnv", "MemoryEnv", "MemoryState", "State", "make"]
