"""The simplest partners: uniformly random actions, or standing still."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from overcooked_po.core.rules import N_ACTIONS, STAY


class RandomAgent:
    """Uniformly random actions from its own seeded generator."""

    def __init__(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        """Reseed (None keeps the current generator)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)

    def act(self, observation: Any, info: Mapping[str, Any]) -> int:
        """A random action index 0..5."""
        return int(self._rng.integers(N_ACTIONS))


class StayAgent:
    """Always STAY: a teammate who does nothing (e.g. "robot alone")."""

    def reset(self, seed: int | None = None) -> None:
        """Nothing to reset."""

    def act(self, observation: Any, info: Mapping[str, Any]) -> int:
        """Always STAY (4)."""
        return STAY
