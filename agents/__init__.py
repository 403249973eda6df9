"""Policies that play overcooked_po: the A* robot, greedy and random agents, simulated humans.

Every policy has ``reset(seed)`` and ``act(observation, info) -> action``; find one by name
with :func:`make_policy` (``"random"``, ``"stay"``, ...) or by ``"package.module:Class"``.
"""

from .base import Policy
from .registry import make_policy, names, register
from .simple import RandomAgent, StayAgent

register("random", RandomAgent)
register("stay", StayAgent)

__all__ = ["Policy", "RandomAgent", "StayAgent", "make_policy", "names", "register"]
