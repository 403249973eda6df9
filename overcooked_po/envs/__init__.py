"""Environments: the PettingZoo ParallelEnv and the single-agent Gymnasium env."""

from .encoding import (
    GridEncoder,
    SymbolicEncoder,
    grid_channel_names,
    max_visible_objects,
    symbolic_space,
)
from .features import feature_space, featurize
from .gym_env import DEFAULT_PARTNER, OvercookedPOEnv
from .parallel import OvercookedPOParallelEnv, env, parallel_env

__all__ = [
    "DEFAULT_PARTNER",
    "GridEncoder",
    "OvercookedPOEnv",
    "OvercookedPOParallelEnv",
    "SymbolicEncoder",
    "env",
    "feature_space",
    "featurize",
    "grid_channel_names",
    "max_visible_objects",
    "parallel_env",
    "symbolic_space",
]
