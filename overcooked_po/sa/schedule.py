"""SAGAT timing (RULES.md section 5): when the game pauses and which questions it asks.

The game pauses every ``every_s`` seconds of play, i.e. at ticks ``k * every_s * fps`` for
k = 1, 2, ... strictly before the end of the round (``play_ticks``): 300, 600 and 900 in a
930-tick study round. Each pause asks ``n_questions`` different question categories, drawn
without replacement from the bank until all are used, then from a refilled bank (a refill in
the middle of a pause never repeats a category of that pause); each category's variant is drawn
uniformly. All draws come from a numpy ``Generator`` seeded by ``reset(seed)``, in pause order,
so the questions at a tick depend only on the seed and the tick.
"""

from __future__ import annotations

from collections.abc import Iterator
from itertools import count

import numpy as np

from ..core.errors import OvercookedPOError, QuestionError
from ..core.layout import Layout
from .questions import QUESTION_IDS, Query, get_question


class Schedule:
    """The SAGAT plan of one round.

    ``fps`` ticks per second, pauses every ``every_s`` seconds of play (``every_s * fps`` must
    be a whole number of ticks), ``n_questions`` per pause, ``play_ticks`` the round's length
    in ticks (None: unbounded). ``seed`` seeds the generator as ``reset(seed)`` does.
    """

    def __init__(
        self,
        fps: float = 10,
        every_s: float = 30,
        n_questions: int = 2,
        seed: int | None = None,
        play_ticks: int | None = None,
    ) -> None:
        period = every_s * fps
        if period <= 0 or period != int(period):
            raise OvercookedPOError(
                f"every_s * fps = {every_s} * {fps} = {period} ticks; the pause period must be "
                "a positive whole number of ticks"
            )
        if not 1 <= n_questions <= len(QUESTION_IDS):
            raise QuestionError(
                f"n_questions={n_questions!r}; a pause asks 1..{len(QUESTION_IDS)} different "
                "question categories"
            )
        if play_ticks is not None and play_ticks < 0:
            raise OvercookedPOError(f"play_ticks={play_ticks!r} must be >= 0 ticks or None")
        self.fps, self.every_s, self.n_questions = fps, every_s, n_questions
        self.play_ticks = play_ticks
        self.period = int(period)
        self._rng = np.random.default_rng(seed)
        self._pool: list[str] = []
        self._plan: list[list[Query]] = []

    @classmethod
    def for_layout(cls, layout: Layout, **kwargs: object) -> Schedule:
        """A schedule at the layout's fps for a round of its horizon (in ticks)."""
        kwargs.setdefault("fps", layout.fps)
        kwargs.setdefault("play_ticks", layout.horizon)
        return cls(**kwargs)

    def reset(self, seed: int | None = None) -> None:
        """Start a new round: a fresh generator from ``seed``, or the current generator
        continued when ``seed`` is None."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._pool = []
        self._plan = []

    @property
    def ticks(self) -> tuple[int, ...]:
        """Every pause tick of the round (needs ``play_ticks``)."""
        if self.play_ticks is None:
            raise OvercookedPOError("an unbounded schedule (play_ticks=None) has no last pause")
        return tuple(range(self.period, self.play_ticks, self.period))

    def is_pause(self, tick: int) -> bool:
        """True when the game pauses for questions at this tick."""
        return (
            tick > 0
            and tick % self.period == 0
            and (self.play_ticks is None or tick < self.play_ticks)
        )

    def queries_at(self, tick: int) -> list[Query]:
        """The queries asked at this tick (empty when it is not a pause)."""
        if not self.is_pause(tick):
            return []
        k = tick // self.period - 1
        while len(self._plan) <= k:
            self._plan.append(self._draw())
        return list(self._plan[k])

    def __iter__(self) -> Iterator[tuple[int, list[Query]]]:
        """``(tick, queries)`` for every pause in order (endless when ``play_ticks`` is None)."""
        ticks = count(self.period, self.period) if self.play_ticks is None else self.ticks
        for tick in ticks:
            yield tick, self.queries_at(tick)

    def _draw(self) -> list[Query]:
        chosen: list[str] = []
        while len(chosen) < self.n_questions:
            candidates = [q for q in self._pool if q not in chosen]
            if not candidates:
                self._pool = list(QUESTION_IDS)
                continue
            qid = candidates[int(self._rng.integers(len(candidates)))]
            self._pool.remove(qid)
            chosen.append(qid)
        out = []
        for qid in chosen:
            variants = get_question(qid).variants
            out.append(Query(qid, variants[int(self._rng.integers(len(variants)))]))
        return out
