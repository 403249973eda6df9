"""Batched games: :class:`VectorEngine` (N games of one kitchen on numpy arrays), the vector
envs on it and batch partners. The SB3 adapter is :mod:`overcooked_po.vector.sb3` (the ``rl``
extra), the JAX engine :mod:`overcooked_po.vector.jax_engine` (the ``jax`` extra)."""

from .engine import StepResult, VectorEngine
from .envs import OvercookedPOVectorEnv, OvercookedPOVectorParallelEnv
from .partners import GreedyPartner, PolicyPartner, RandomPartner, StayPartner, make_partner

__all__ = [
    "GreedyPartner", "OvercookedPOVectorEnv", "OvercookedPOVectorParallelEnv", "PolicyPartner",
    "RandomPartner", "StayPartner", "StepResult", "VectorEngine", "make_partner",
]
