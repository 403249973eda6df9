"""A policy driven by a person: actions come from a callable or a queue (manual control)."""

from __future__ import annotations

import queue
from collections.abc import Callable, Mapping
from typing import Any

from overcooked_po.core.errors import ActionError
from overcooked_po.core.rules import N_ACTIONS, STAY


class KeyboardAgent:
    """Plays the actions a person enters.

    ``source`` is a callable returning the next action index (or None for STAY), or a
    ``queue.Queue`` of action indices filled by a key handler (empty: STAY). Without a source
    the agent owns a queue: ``push(action)`` adds to it.
    """

    def __init__(self, source: Callable[[], int | None] | queue.Queue | None = None) -> None:
        self.source = queue.Queue() if source is None else source
        if not (callable(self.source) or isinstance(self.source, queue.Queue)):
            raise ActionError(f"source {source!r} must be a callable or a queue.Queue")

    def reset(self, seed: int | None = None) -> None:
        """Drop actions queued during the previous episode."""
        if isinstance(self.source, queue.Queue):
            while not self.source.empty():
                self.source.get_nowait()

    def push(self, action: int) -> None:
        """Queue an action (only for a queue source)."""
        self.source.put(_check(action))

    def act(self, observation: Any, info: Mapping[str, Any]) -> int:
        """The next entered action, STAY when none is waiting."""
        if isinstance(self.source, queue.Queue):
            try:
                action = self.source.get_nowait()
            except queue.Empty:
                return STAY
        else:
            action = self.source()
        return STAY if action is None else _check(action)


def _check(action: Any) -> int:
    if isinstance(action, bool) or not isinstance(action, int) or not 0 <= action < N_ACTIONS:
        raise ActionError(
            f"keyboard action {action!r} is invalid; valid actions are the integers 0..5 "
            "(0 N, 1 S, 2 E, 3 W, 4 STAY, 5 INTERACT)"
        )
    return action
