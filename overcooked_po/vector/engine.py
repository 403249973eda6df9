"""The batched engine: N games of one kitchen stepped together on numpy arrays.

Each game follows ``core.step`` exactly (docs/rules.md#game-rules): same interactions in player
order, movement with collisions, cooking, object ids, events, sparse and shaped rewards. The state
of all games lives in a few arrays. Two codes run the tick and the grid observations on them:
numpy array operations (a fixed number a tick whatever N is; a Python loop runs over players and
pots, never over games) and, where numba is installed, the compiled loops over games of
:mod:`overcooked_po.vector.kernels` (the ``backend`` argument).

State arrays (``n`` games, ``p`` players, ``c = height * width`` cells, cells flat ``y * w + x``):

- ``pos`` (n, p): each player's cell; ``ori`` (n, p): facing index 0 N, 1 S, 2 E, 3 W;
- ``held`` (n, p, 6) and ``grid`` (n, c, 6): object records ``(kind, id, onions, tomatoes,
  cooking_tick, cook_time)``; kind 0 is no object, then 1 onion, 2 tomato, 3 dish, 4 soup
  (``envs.encoding.KIND_CODES``); objects lie in ``grid`` on counters and pots;
- ``timestep`` (n,) ticks and ``next_id`` (n,), as in ``GameState``.

Object ids are the scalar engine's: ``get_state(i)`` gives the very ``GameState`` that
``core.step`` reaches from the same start and actions. The engine keeps the object channels of
the observations up to date as objects change, so read the arrays freely but change games only
through ``step``, ``reset`` and ``set_state``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import numpy as np

from ..core.checks import check_state
from ..core.errors import ActionError, LayoutError, ObservationError, StateError, ViewError
from ..core.layout import Layout
from ..core.rules import EVENT_KINDS, Event
from ..core.state import ORIENTATIONS, GameState, Obj, Player
from ..envs.encoding import URGENCY_TICKS, grid_channel_names, longest_cook_time
from ..layouts import load
from ..visibility import (
    PAPER,
    USER_VIEW,
    ObservationLike,
    ObservationModel,
    View,
    ViewLike,
    mask_table,
)
from . import kernels
from .kernels import (
    COOK_START,
    COUNTER,
    DELIVERED,
    DISH,
    DISPENSER,
    DROP,
    FLOOR,
    ID,
    INTERACT,
    KIND,
    NONE,
    ONION,
    ONIONS,
    PICKUP,
    PLATED,
    POT,
    POTTED,
    READY,
    SOUP,
    STATION,
    TICK,
    TIME,
    TOMATO,
    TOMATOES,
)

KINDS = (None, "onion", "tomato", "dish", "soup")
#: The record of an empty slot.
EMPTY = np.array([NONE, -1, 0, 0, -1, -1], np.int64)
_TERRAIN_CODE = {" ": FLOOR, "X": COUNTER, "P": POT, "S": STATION, "O": DISPENSER,
                 "T": DISPENSER, "D": DISPENSER}
_DISPENSED = {"O": ONION, "T": TOMATO, "D": DISH}
assert EVENT_KINDS == ("pickup", "drop", "potted", "cook_start", "ready", "plated", "delivered")
#: Largest view-mask table (bytes) built per view: 144 * floor cells * cells.
MASK_BUDGET = 256 * 2**20
#: ``backend`` values of :class:`VectorEngine`.
BACKENDS = ("auto", "numba", "numpy")
#: The compiled code cuts its work by games among threads (it releases the GIL), one part
#: per this many bytes of observations or this many games of a tick ...
THREAD_BYTES, THREAD_GAMES = 8 * 2**20, 1024
#: ... into at most this many parts (the CPUs this process may use, up to 4).
THREADS = min(4, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
              else os.cpu_count() or 1)
_POOL: tuple[int, ThreadPoolExecutor] | None = None


def _in_parts(run: Any, size: int, parts: int) -> None:
    """``run(lo, hi)`` over ``parts`` consecutive slices of ``range(size)`` at once: the
    last in this thread, the others in a pool made anew in a forked child (whose copy of
    the parent's pool has no threads)."""
    global _POOL
    if parts < 2:
        run(0, size)
        return
    if _POOL is None or _POOL[0] != os.getpid():
        _POOL = os.getpid(), ThreadPoolExecutor(THREADS - 1, thread_name_prefix="engine")
    cuts = np.linspace(0, size, parts + 1).astype(int).tolist()
    jobs = [_POOL[1].submit(run, lo, hi) for lo, hi in zip(cuts[:-2], cuts[1:-1], strict=True)]
    try:
        run(cuts[-2], cuts[-1])
    finally:
        for job in jobs:
            job.result()


#: Object channel (counted from ``onions_in_pot``) of each non-soup kind code.
_HELD_CHANNEL = np.array([0, 7, 8, 6, 0], np.int64)


class StepResult(NamedTuple):
    """What one batched tick returned.

    ``sparse`` / ``shaped`` (n_games, n_players) float64: each agent's rewards of the tick
    (``core.rewards_by_agent``); ``event_counts`` (n_games, 7) int64: events by kind in
    ``core.EVENT_KINDS`` order; ``events``: one list of ``core.Event`` per game when asked
    for, else None.
    """

    sparse: np.ndarray
    shaped: np.ndarray
    event_counts: np.ndarray
    events: list[list[Event]] | None


class VectorEngine:
    """``n_games`` games of one kitchen, stepped together (see the module docstring).

    ``layout``: a built-in name, a kitchen file or a ``Layout``; ``horizon`` (ticks, default the
    layout's) only sets when the ``urgency`` channel switches on and what :meth:`truncated`
    reports: games are never stopped by the engine. ``views``: one view per agent for
    :meth:`observe` (a dict ``agent_<k>`` -> view, one view for all, or None for ``"D4"``).
    ``observation``: the observation model of every agent's :meth:`observe`
    (docs/rules.md#observation-models; ``"paper"``, ``"strict"``, parts or an ``ObservationModel``;
    default ``"paper"``). ``backend``: ``"numba"`` runs the tick and the grid observations as
    compiled loops over games (:mod:`overcooked_po.vector.kernels`, the ``fast`` extra; a tick
    that asks for event lists still runs the numpy code), ``"numpy"`` as array operations
    only, ``"auto"`` (default) numba where it is installed. Both give the same games.
    All games start from the layout's start state.
    """

    def __init__(
        self,
        layout: str | os.PathLike | Layout,
        n_games: int,
        horizon: int | None = None,
        views: Mapping[str, ViewLike] | ViewLike | None = None,
        observation: ObservationLike = "paper",
        backend: str = "auto",
    ) -> None:
        if backend not in BACKENDS:
            raise LayoutError(f"backend {backend!r} is not one of {list(BACKENDS)}")
        if backend == "numba" and not kernels.available():
            raise LayoutError('backend "numba" needs numba: pip install "overcooked_po[fast]"')
        #: ``"numba"`` or ``"numpy"``: the code that runs the tick and the grid observations.
        self.backend: str = "numba" if backend != "numpy" and kernels.available() else "numpy"
        self.observation: ObservationModel = ObservationModel.parse(observation)
        base = load(layout)
        if horizon is not None:
            base = base.replace(horizon=horizon)  # checked like every layout setting
        if isinstance(n_games, bool) or not isinstance(n_games, (int, np.integer)) or n_games < 1:
            raise LayoutError(f"n_games {n_games!r} must be a whole number of games >= 1")
        self.layout: Layout = base
        self.horizon: int = base.horizon
        self.n_games: int = int(n_games)
        self.n_players: int = base.n_players
        h, w = base.shape
        per_game = game_bytes(h * w, base.n_players, len(grid_channel_names(base.n_players)))
        check_memory(self.n_games, per_game)
        try:
            self._allocate(base, views)
        except MemoryError:
            raise LayoutError(
                f"n_games {self.n_games} needs about {_size(self.n_games * per_game)} "
                f"({_size(per_game)} a game), more memory than the system gave; use fewer "
                "games") from None

    def _allocate(self, base: Layout, views: Mapping[str, ViewLike] | ViewLike | None) -> None:
        self._tables(base)
        n, p, c = self.n_games, self.n_players, self.n_cells
        self.pos = np.empty((n, p), np.int64)
        self.ori = np.empty((n, p), np.int64)
        self.held = np.empty((n, p, 6), np.int64)
        self.grid = np.empty((n, c, 6), np.int64)
        self.timestep = np.empty(n, np.int64)
        self.next_id = np.empty(n, np.int64)
        # the object channels of the loose objects, kept up to date by every change
        self._layer = np.zeros((n, 9, c), np.float32)
        self._flat_layer = self._layer.reshape(n, 9 * c)  # the same memory
        self._held_cache: tuple[int, tuple[np.ndarray, ...]] | None = None
        self._version = 0
        self._start = self._records(base.initial_state())
        self.set_views(views)
        self.reset()

    # -- tables ---------------------------------------------------------------------------------
    def _tables(self, layout: Layout) -> None:
        h, w = layout.shape
        c = h * w
        self.width, self.height, self.n_cells = w, h, c
        rows = "".join(layout.terrain)
        self._terrain = np.array([_TERRAIN_CODE[ch] for ch in rows], np.int64)
        self._dispensed = np.array([_DISPENSED.get(ch, NONE) for ch in rows], np.int64)
        self._pots = np.array([y * w + x for x, y in layout.pot_positions], np.int64)
        self._in_pot = self._terrain == POT
        faced = np.zeros((c, 4), np.int64)
        moves = np.tile(np.arange(c)[:, None], (1, 4))
        floor = {y * w + x for x, y in layout.floor}
        for cell in floor:
            x, y = cell % w, cell // w
            for k, (dx, dy) in enumerate(ORIENTATIONS):
                dest = (y + dy) * w + x + dx
                faced[cell, k] = dest
                if dest in floor:
                    moves[cell, k] = dest
        self._faced, self._moves = faced, moves
        self._floor = np.array(sorted(floor), np.int64)
        k = layout.max_ingredients
        values = np.zeros((k + 1, k + 1), np.float64)
        times = np.zeros((k + 1, k + 1), np.int64)
        for on in range(k + 1):
            for tm in range(k + 1 - on):
                r = ("onion",) * on + ("tomato",) * tm
                values[on, tm] = layout.recipe_value(r)
                if r:
                    times[on, tm] = layout.recipe_time(r)
        self._values, self._times = values, times
        shaping = layout.shaping
        self._placement = shaping["PLACEMENT_IN_POT_REW"]
        self._dish_reward = shaping["DISH_PICKUP_REWARD"]
        self._soup_reward = shaping["SOUP_PICKUP_REWARD"]
        self._dish_rule = self.n_players == 2 and "dish" in layout.dispensers.values()
        dispensed = set(layout.dispensers.values())
        self._finite_ingredients = not (dispensed & {"onion", "tomato"})
        self._finite_dishes = "dish" not in dispensed
        self._per_soup = k if layout.auto_cook else 1
        self._rules = np.array([self._dish_rule, layout.auto_cook, k], np.int64)
        # grid encoding
        n = self.n_players
        self.channels = grid_channel_names(n)
        self.n_channels = len(self.channels)
        self._var = 5 * n + 6
        cells = np.frombuffer(rows.encode(), np.uint8)
        template = np.stack([cells == ord(ch) for ch in "PXOTDS"]).astype(np.float32)
        # the channels before the objects: players (zeros) and terrain
        self._base = np.zeros((self._var, c), np.float32)
        self._base[5 * n : self._var] = template
        self._flat_base = self._base.reshape(-1)
        self._max_time = longest_cook_time(layout)
        self._rewards = np.array([self._placement, self._dish_reward, self._soup_reward,
                                  self._max_time], np.float64)
        self._tick_tables = (self._faced, self._moves, self._terrain, self._dispensed,
                             self._pots, self._values, self._times, self._rules, self._rewards)
        self._every = np.arange(self.n_games)
        #: offsets of the pot cells in each of the 9 object channels (flat ``channel * c + cell``)
        self._pot_offsets = (np.arange(9)[:, None] * c + self._pots).reshape(-1)
        self._ranks = np.array([[0 if j == i else 1 + j - (j > i) for j in range(n)]
                                for i in range(n)], np.int64)

    def set_views(self, views: Mapping[str, ViewLike] | ViewLike | None) -> None:
        """Set each agent's view for :meth:`observe` (a dict ``agent_<k>`` -> view, one view
        for all, or None for ``"D4"``); raises ``ViewError`` and keeps the old views on bad
        input."""
        agents = [f"agent_{i}" for i in range(self.n_players)]
        if views is None or isinstance(views, (str, View)):
            specs = [USER_VIEW if views is None else views] * self.n_players
        elif isinstance(views, Mapping):
            unknown = [a for a in views if a not in agents]
            if unknown:
                raise ViewError(f"views given for unknown agent(s) {unknown}; agents: {agents}")
            specs = [views.get(a, USER_VIEW) for a in agents]
        else:
            specs = [views] * self.n_players
        parsed = [self.observation.view(s) for s in specs]
        layout, c = self.layout, self.n_cells
        need = 144 * len(self._floor) * c
        if need > MASK_BUDGET:
            raise ViewError(
                f"the view masks of a {self.width}x{self.height} kitchen take {need:,} bytes per "
                f"agent, above the budget of {MASK_BUDGET:,}; use a smaller kitchen"
            )
        masks = []
        cache: dict[View, np.ndarray] = {}
        for v in parsed:
            if v not in cache:
                table = mask_table(v, layout.shape, layout.terrain if v.line_of_sight else None)
                m = np.zeros((c, 4, c), np.float32)
                for cell in self._floor.tolist():
                    xy = (cell % self.width, cell // self.width)
                    for k, o in enumerate(ORIENTATIONS):
                        m[cell, k] = table.mask(xy, o).reshape(-1)
                # the mask once per object channel, to mask the object layer in one product
                cache[v] = np.tile(m, (1, 1, 9))
            masks.append(cache[v])
        unique = list(cache)
        self.views: list[View] = parsed
        self._masks = masks
        # the distinct tables stacked, and each agent's, for the compiled observations
        self._mask_stack = np.stack([cache[v].reshape(4 * c, 9 * c) for v in unique])
        self._view_of = np.array([unique.index(v) for v in parsed], np.int64)

    def _records(self, state: GameState) -> tuple[np.ndarray, ...]:
        """``(pos, ori, held, grid, timestep, next_id)`` of one scalar state."""
        w = self.width
        pos = np.array([y * w + x for x, y in (p.position for p in state.players)], np.int64)
        ori = np.array([ORIENTATIONS.index(p.orientation) for p in state.players], np.int64)
        held = np.tile(EMPTY, (self.n_players, 1))
        for i, p in enumerate(state.players):
            if p.held is not None:
                held[i] = _record(p.held)
        grid = np.tile(EMPTY, (self.n_cells, 1))
        for (x, y), obj in state.objects.items():
            grid[y * w + x] = _record(obj)
        return pos, ori, held, grid, np.int64(state.timestep), np.int64(state.next_id)

    # -- states ---------------------------------------------------------------------------------
    def _games(self, games: Any) -> np.ndarray:
        """Game indices (int64) from None (all), a bool mask of length n_games, or indices."""
        if games is None:
            return self._every
        a = np.asarray(games)
        if a.dtype == bool:
            if a.shape != (self.n_games,):
                raise StateError(
                    f"a game mask must have shape ({self.n_games},), got {a.shape}"
                )
            return np.flatnonzero(a)
        if a.dtype.kind not in "iu" or a.ndim > 1:
            raise StateError(f"games {games!r} must be None, a bool mask or game indices")
        a = a.reshape(-1).astype(np.int64)
        bad = a[(a < 0) | (a >= self.n_games)]
        if bad.size:
            raise StateError(f"game index {int(bad[0])} is not in 0..{self.n_games - 1}")
        return a

    def reset(self, games: Any = None) -> None:
        """Put ``games`` (None: all; a bool mask; indices) back to the layout's start state."""
        g = self._games(games)
        pos, ori, held, grid, t, next_id = self._start
        self.pos[g] = pos
        self.ori[g] = ori
        self.held[g] = held
        self.grid[g] = grid
        self.timestep[g] = t
        self.next_id[g] = next_id
        self._refresh_games(g)
        self._version += 1

    def get_state(self, i: int) -> GameState:
        """Game ``i`` as a scalar ``GameState`` (same object ids as ``core.step`` gives)."""
        i = int(self._games([i])[0])
        w = self.width
        players = tuple(
            Player((int(c) % w, int(c) // w), ORIENTATIONS[int(o)], _obj(h))
            for c, o, h in zip(self.pos[i].tolist(), self.ori[i].tolist(), self.held[i].tolist(),
                               strict=True)
        )
        grid = self.grid[i]
        objects = {
            (int(c) % w, int(c) // w): _obj(grid[c].tolist())
            for c in np.flatnonzero(grid[:, KIND]).tolist()
        }
        return GameState(players, objects, int(self.timestep[i]), int(self.next_id[i]))

    def set_state(self, i: int, state: GameState) -> None:
        """Make game ``i`` the scalar ``state`` (checked by ``core.checks.check_state``; a
        refused state changes nothing)."""
        i = int(self._games([i])[0])
        check_state(self.layout, state)
        pos, ori, held, grid, t, next_id = self._records(state)
        self.pos[i], self.ori[i], self.held[i], self.grid[i] = pos, ori, held, grid
        self.timestep[i], self.next_id[i] = t, next_id
        self._refresh_games(np.array([i]))
        self._version += 1

    # -- the tick -------------------------------------------------------------------------------
    def check_actions(self, actions: Any) -> np.ndarray:
        """``actions`` as an int64 ``(n_games, n_players)`` array; raises ``ActionError`` naming
        the game and agent of the first action outside 0..5."""
        a = self._action_array(actions)
        bad = (a < 0) | (a > 5)
        if bad.any():
            g, i = np.argwhere(bad)[0]
            raise self._bad_action(a, int(g), int(i))
        return a

    def _action_array(self, actions: Any) -> np.ndarray:
        """``actions`` as a C-contiguous int64 ``(n_games, n_players)`` array, values
        unchecked."""
        a = np.asarray(actions)
        shape = (self.n_games, self.n_players)
        if a.shape != shape or a.dtype.kind not in "iu":
            raise ActionError(
                f"actions must be an integer array of shape {shape} (games, agents) with values "
                f"0..5, got {a.dtype} {a.shape}"
            )
        return np.ascontiguousarray(a, np.int64)

    @staticmethod
    def _bad_action(a: np.ndarray, g: int, i: int) -> ActionError:
        return ActionError(
            f"action {int(a[g, i])} for agent {i} of game {g} is invalid; valid actions are "
            "the integers 0..5 (0 N, 1 S, 2 E, 3 W, 4 STAY, 5 INTERACT)"
        )

    def step(self, actions: Any, events: bool = False) -> StepResult:
        """Advance every game one tick with ``actions`` (n_games, n_players) indices 0..5.

        ``events=True`` also builds each game's ``core.Event`` list. An invalid action raises
        ``ActionError`` and changes nothing.
        """
        n, p = self.n_games, self.n_players
        compiled = self.backend == "numba" and not events
        parts = min(THREADS, n // THREAD_GAMES) if compiled else 1
        # one compiled call checks the actions itself; parts and the numpy code check first
        a = self._action_array(actions) if compiled and parts < 2 else self.check_actions(actions)
        sparse = np.zeros((n, p), np.float64)
        shaped = np.zeros((n, p), np.float64)
        counts = np.zeros((n, 7), np.int64)
        if compiled:
            tick = kernels.compiled().tick
            tables = self._tick_tables
            if parts < 2:
                bad = tick(a, self.pos, self.ori, self.held, self.grid, self.timestep,
                           self.next_id, self._layer, sparse, shaped, counts, *tables)
                if bad >= 0:
                    raise self._bad_action(a, *divmod(bad, p))
            else:
                def run(lo: int, hi: int) -> None:
                    tick(a[lo:hi], self.pos[lo:hi], self.ori[lo:hi], self.held[lo:hi],
                         self.grid[lo:hi], self.timestep[lo:hi], self.next_id[lo:hi],
                         self._layer[lo:hi], sparse[lo:hi], shaped[lo:hi], counts[lo:hi],
                         *tables)

                _in_parts(run, n, parts)
            self._version += 1
            return StepResult(sparse, shaped, counts, None)
        log: list | None = [] if events else None
        interact = a == INTERACT
        if interact.any():
            self._interact(interact, sparse, shaped, counts, log)
        self._move(a)
        self._cook(counts, log)
        self.timestep += 1
        self._version += 1
        return StepResult(sparse, shaped, counts, None if log is None else self._events(log))

    def _interact(self, interact, sparse, shaped, counts, log) -> None:
        pos, ori, held, grid, next_id = self.pos, self.ori, self.held, self.grid, self.next_id
        terrain = self._terrain
        busy = None
        if self._dish_rule:
            # pots that are cooking, ready or partly filled, at the start of the tick
            pots = grid[:, self._pots]
            n_in = pots[..., ONIONS] + pots[..., TOMATOES]
            busy = ((pots[..., KIND] == SOUP) & (
                (pots[..., TICK] >= 0) | ((n_in > 0) & (n_in < self.layout.max_ingredients))
            )).sum(1)
        touched: list[tuple[np.ndarray, np.ndarray]] = []  # (games, cells) whose object changed
        for i in range(self.n_players):
            g = np.flatnonzero(interact[:, i])
            if g.size == 0:
                continue
            target = self._faced[pos[g, i], ori[g, i]]
            tt = terrain[target]
            hk = held[g, i, KIND]
            m = tt == COUNTER
            if m.any():
                gg, cc, hh = g[m], target[m], hk[m]
                here = grid[gg, cc, KIND]
                d = (hh != NONE) & (here == NONE)
                if d.any():
                    gd, cd = gg[d], cc[d]
                    grid[gd, cd] = held[gd, i]
                    held[gd, i] = EMPTY
                    touched.append((gd, cd))
                    counts[gd, DROP] += 1
                    if log is not None:
                        log.append((DROP, i, gd, grid[gd, cd, ID], cd, None, None, None))
                u = (hh == NONE) & (here != NONE)
                if u.any():
                    gu, cu = gg[u], cc[u]
                    held[gu, i] = grid[gu, cu]
                    grid[gu, cu] = EMPTY
                    touched.append((gu, cu))
                    counts[gu, PICKUP] += 1
                    if log is not None:
                        log.append((PICKUP, i, gu, held[gu, i, ID], cu, None, None, None))
            m = (tt == DISPENSER) & (hk == NONE)
            if m.any():
                gg, cc = g[m], target[m]
                kind = self._dispensed[cc]
                bonus = np.zeros(gg.size, np.float64)
                if busy is not None:
                    dish = kind == DISH
                    if dish.any():
                        gd = gg[dish]
                        no_loose = ~(grid[gd, :, KIND] == DISH).any(1)
                        held_dishes = (held[gd, :, KIND] == DISH).sum(1)
                        useful = no_loose & (held_dishes < busy[gd])
                        bonus[dish] = np.where(useful, self._dish_reward, 0)
                rec = np.tile(EMPTY, (gg.size, 1))
                rec[:, KIND] = kind
                rec[:, ID] = next_id[gg]
                next_id[gg] += 1
                held[gg, i] = rec
                shaped[gg, i] += bonus
                counts[gg, PICKUP] += 1
                if log is not None:
                    log.append((PICKUP, i, gg, rec[:, ID], cc, None, None, bonus))
            m = tt == POT
            if m.any():
                self._pot(i, g[m], target[m], hk[m], shaped, counts, log, touched)
            m = (tt == STATION) & (hk == SOUP)
            if m.any():
                gs = g[m]
                h = held[gs, i]
                value = self._values[h[:, ONIONS], h[:, TOMATOES]]
                sparse[gs, i] += value
                held[gs, i] = EMPTY
                counts[gs, DELIVERED] += 1
                if log is not None:
                    log.append((DELIVERED, i, gs, h[:, ID], target[m], None, value, None))
        if touched:
            g = np.concatenate([t[0] for t in touched])
            cells = np.concatenate([t[1] for t in touched])
            self._layer[g, :, cells] = self._channels(self.grid[g, cells], self._in_pot[cells])

    def _pot(self, i, g, cell, hk, shaped, counts, log, touched) -> None:
        held, grid = self.held, self.grid
        soup = grid[g, cell]
        present = soup[:, KIND] == SOUP
        idle = soup[:, TICK] < 0
        if not self.layout.auto_cook:
            s = (hk == NONE) & present & idle & (soup[:, ONIONS] + soup[:, TOMATOES] > 0)
            if s.any():
                gs, cs = g[s], cell[s]
                grid[gs, cs, TICK] = 0
                grid[gs, cs, TIME] = self._times[soup[s, ONIONS], soup[s, TOMATOES]]
                touched.append((gs, cs))
                counts[gs, COOK_START] += 1
                if log is not None:
                    log.append((COOK_START, i, gs, soup[s, ID], cs, None, None, None))
        r = (hk == DISH) & present & ~idle & (soup[:, TICK] >= soup[:, TIME])
        if r.any():
            gr, cr = g[r], cell[r]
            dish_id = held[gr, i, ID]
            held[gr, i] = soup[r]
            grid[gr, cr] = EMPTY
            touched.append((gr, cr))
            shaped[gr, i] += self._soup_reward
            counts[gr, PLATED] += 1
            if log is not None:
                log.append((PLATED, i, gr, soup[r, ID], cr, dish_id, None, self._soup_reward))
        ing = (hk == ONION) | (hk == TOMATO)
        if ing.any():
            new = ing & ~present
            if new.any():
                gn = g[new]
                soup[new] = EMPTY
                soup[new, KIND] = SOUP
                soup[new, ID] = self.next_id[gn]
                self.next_id[gn] += 1
                idle = idle | new
            ok = ing & idle & (soup[:, ONIONS] + soup[:, TOMATOES] < self.layout.max_ingredients)
            if ok.any():
                go, co, ko = g[ok], cell[ok], hk[ok]
                rec = soup[ok]
                rec[:, ONIONS] += ko == ONION
                rec[:, TOMATOES] += ko == TOMATO
                rec[:, TICK] = -1
                rec[:, TIME] = -1
                grid[go, co] = rec
                touched.append((go, co))
                ingredient = held[go, i, ID]
                held[go, i] = EMPTY
                shaped[go, i] += self._placement
                counts[go, POTTED] += 1
                if log is not None:
                    log.append((POTTED, i, go, rec[:, ID], co, ingredient, None, self._placement))

    def _move(self, a: np.ndarray) -> None:
        moving = a < 4
        if not moving.any():
            return
        old = self.pos
        new = np.where(moving, self._moves[old, np.where(moving, a, 0)], old)
        p = self.n_players
        collide = np.zeros(self.n_games, bool)
        for i in range(p):
            for j in range(i + 1, p):
                collide |= (new[:, i] == new[:, j]) | (
                    (new[:, i] == old[:, j]) & (new[:, j] == old[:, i])
                )
        if collide.any():
            new[collide] = old[collide]
        self.pos = new
        np.copyto(self.ori, a, where=moving)

    def _cook(self, counts, log) -> None:
        pots = self._pots
        if pots.size == 0:
            return
        sub = self.grid[:, pots]
        soup = sub[..., KIND] == SOUP
        tick, time = sub[..., TICK], sub[..., TIME]
        changed = False
        start = None
        if self.layout.auto_cook:
            full = sub[..., ONIONS] + sub[..., TOMATOES] == self.layout.max_ingredients
            start = soup & (tick < 0) & full
            if start.any():
                tick[start] = 0
                time[start] = self._times[sub[..., ONIONS][start], sub[..., TOMATOES][start]]
                counts[:, COOK_START] += start.sum(1)
                changed = True
            else:
                start = None
        cooking = soup & (tick >= 0) & (tick < time)
        ready = None
        if cooking.any():
            tick += cooking
            ready = cooking & (tick >= time)
            counts[:, READY] += ready.sum(1)
            changed = True
        if changed:
            self.grid[:, pots] = sub
            moved = cooking if start is None else cooking | start
            g = np.flatnonzero(moved.any(1))
            self._layer[g[:, None], :, pots] = self._channels(sub[g], self._in_pot[pots])
        if log is not None:
            for k in range(pots.size):
                for mask, kind in ((start, COOK_START), (ready, READY)):
                    if mask is None or not mask[:, k].any():
                        continue
                    gk = np.flatnonzero(mask[:, k])
                    cells = np.full(gk.size, pots[k])
                    log.append((kind, -1 - 2 * k - (kind == READY), gk, sub[gk, k, ID], cells,
                                None, None, None))

    def _events(self, log: list) -> list[list[Event]]:
        """Per-game ``Event`` lists from the tick's log, in ``core.step``'s order."""
        out: list[list[Event]] = [[] for _ in range(self.n_games)]
        if not log:
            return out
        rows = []
        w = self.width
        for kind, key, g, oid, cell, other, sp, sh in log:
            name = EVENT_KINDS[kind]
            agent = key if key >= 0 else None
            order = key if key >= 0 else self.n_players - key
            for j, gi in enumerate(g.tolist()):
                c = int(cell[j])
                rows.append((gi, order, Event(
                    name, agent, int(oid[j]), (c % w, c // w),
                    None if other is None else int(other[j]),
                    0 if sp is None else _number(sp[j]),
                    0 if sh is None else _number(sh if np.ndim(sh) == 0 else sh[j]),
                )))
        rows.sort(key=lambda r: (r[0], r[1]))
        for gi, _, e in rows:
            out[gi].append(e)
        return out

    # -- episode ends ---------------------------------------------------------------------------
    def deliverable(self) -> np.ndarray:
        """Per game (float64, ``inf`` with dispensers): how many more soups can still be
        delivered, as ``core.rules.deliverable_soups`` counts them."""
        grid, held = self.grid, self.held
        kinds, hk = grid[..., KIND], held[..., KIND]
        soup = kinds == SOUP
        plated = (soup & ~self._in_pot).sum(1) + (hk == SOUP).sum(1)
        if self._finite_ingredients:
            in_pot = soup & self._in_pot
            tick = grid[..., TICK]
            cooked = (in_pot & (tick >= 0)).sum(1)
            loose = ((kinds == ONION) | (kinds == TOMATO)).sum(1)
            loose += ((hk == ONION) | (hk == TOMATO)).sum(1)
            potted = np.where(in_pot & (tick < 0), grid[..., ONIONS] + grid[..., TOMATOES], 0)
            cookable = (cooked + (loose + potted.sum(1)) // self._per_soup).astype(np.float64)
        else:
            cookable = np.full(self.n_games, np.inf)
        if self._finite_dishes:
            dishes = ((kinds == DISH).sum(1) + (hk == DISH).sum(1)).astype(np.float64)
        else:
            dishes = np.full(self.n_games, np.inf)
        return plated + np.minimum(cookable, dishes)

    def terminated(self) -> np.ndarray:
        """Bool per game: no more soup can be delivered (the scalar envs' termination)."""
        if not (self._finite_ingredients or self._finite_dishes):
            return np.zeros(self.n_games, bool)
        return self.deliverable() == 0

    def truncated(self) -> np.ndarray:
        """Bool per game: the game has reached the horizon (ticks)."""
        return self.timestep >= self.horizon

    # -- observations ---------------------------------------------------------------------------
    def _channels(self, rec: np.ndarray, in_pot: np.ndarray) -> np.ndarray:
        """The 9 object channels (``onions_in_pot`` .. ``tomatoes``) of object records
        ``rec`` (``(..., 6)``; ``in_pot`` broadcasts over its leading axes): float32
        ``(..., 9)``, as ``envs.encoding.GridEncoder`` writes objects."""
        kind, on, tm = rec[..., KIND], rec[..., ONIONS], rec[..., TOMATOES]
        tick, left = rec[..., TICK], rec[..., TIME] - rec[..., TICK]
        soup = kind == SOUP
        idle = soup & in_pot & (tick < 0)
        other = soup & ~idle
        cooking = soup & in_pot & (tick >= 0)
        out = np.empty((*kind.shape, 9), np.float32)
        out[..., 0] = on * idle
        out[..., 1] = tm * idle
        out[..., 2] = on * other
        out[..., 3] = tm * other
        out[..., 4] = np.minimum(np.maximum(left, 0), self._max_time) * cooking
        out[..., 5] = (cooking & (left <= 0)) | (soup & ~in_pot)
        out[..., 6] = kind == DISH
        out[..., 7] = kind == ONION
        out[..., 8] = kind == TOMATO
        return out

    def _refresh_games(self, g: np.ndarray) -> None:
        """Recompute the object channels of whole games."""
        self._layer[g] = self._channels(self.grid[g], self._in_pot).transpose(0, 2, 1)

    def _held_entries(self, games: np.ndarray | None) -> tuple[np.ndarray, ...]:
        """``(rows, offsets, values)``: the channel values of the held objects, written at
        the holder's cell (flat offset ``channel * cells + cell`` in row ``rows`` of
        ``games``); cached for all games until the next change."""
        if games is None and self._held_cache is not None and (
            self._held_cache[0] == self._version
        ):
            return self._held_cache[1]
        held = self.held if games is None else self.held[games]
        pos = self.pos if games is None else self.pos[games]
        rows, j = np.nonzero(held[..., KIND] != NONE)
        rec, cells = held[rows, j], pos[rows, j]
        kind = rec[:, KIND]
        c, var = self.n_cells, self._var
        soup = kind == SOUP
        plain = ~soup
        parts = [(rows[plain], (var + _HELD_CHANNEL[kind[plain]]) * c + cells[plain],
                  np.ones(int(plain.sum()), np.float32))]
        if soup.any():
            rs, cs, r = rows[soup], cells[soup], rec[soup]
            ones = np.ones(rs.size, np.float32)
            parts += [(rs, (var + 2) * c + cs, r[:, ONIONS]), (rs, (var + 3) * c + cs,
                      r[:, TOMATOES]), (rs, (var + 5) * c + cs, ones)]
        entries = tuple(np.concatenate([q[k] for q in parts]) for k in range(3))
        if games is None:
            self._held_cache = (self._version, entries)
        return entries

    def visible(self, agent: int, games: np.ndarray | None = None) -> np.ndarray:
        """Bool ``(games, height, width)``: the cells ``agent`` sees in each game."""
        pos, ori = self.pos[:, agent], self.ori[:, agent]
        if games is not None:
            pos, ori = pos[games], ori[games]
        return self._masks[agent][pos, ori, : self.n_cells].reshape(-1, self.height,
                                                                    self.width) > 0

    def observe(
        self, agent: int, games: np.ndarray | None = None, out: np.ndarray | None = None
    ) -> np.ndarray:
        """Grid observations of ``agent`` in ``games`` (None: all): a float32 array
        ``(games, channels, height, width)``, each equal to ``parallel_env``'s observation of
        that game. ``out``: a C-contiguous float32 array of that shape to fill (every value
        is written) instead of a fresh one; reusing memory saves the page faults of fresh
        memory, a large part of the cost at large N."""
        if isinstance(agent, bool) or not isinstance(agent, (int, np.integer)) or not (
                0 <= agent < self.n_players):
            raise ActionError(f"agent {agent!r} is not an index 0..{self.n_players - 1}")
        idx = self._games(games)
        n, c, p, var = idx.size, self.n_cells, self.n_players, self._var
        shape = (n, self.n_channels, self.height, self.width)
        if out is None:
            out = fresh((n, self.n_channels, c))
        elif out.shape != shape or out.dtype != np.float32 or not out.flags.c_contiguous:
            raise ObservationError(
                f"out must be a C-contiguous float32 array of shape {shape}, got {out.dtype} "
                f"{out.shape}"
            )
        else:
            out = out.reshape(n, self.n_channels, c)
        if self.backend == "numba":
            self._compiled_observe(np.array([agent], np.int64), idx, out.reshape(1, n, -1))
            return out.reshape(shape)
        model = self.observation
        filter_held = model is not PAPER and (model.hides_agents or model.hides_held)
        pos, ori = self.pos[idx], self.ori[idx]
        mask = self._masks[agent][pos[:, agent], ori[:, agent]]  # (n, 9 * cells)
        objects_mask = mask
        if model.pots_always and self._pots.size:
            objects_mask = mask.copy()
            objects_mask[:, self._pot_offsets] = 1
        out[:, :var] = self._base
        layer = self._layer if games is None else self._layer[idx]
        objects = out[:, var : var + 9].reshape(n, 9 * c)
        np.multiply(layer.reshape(n, 9 * c), objects_mask, out=objects)
        urgent = self.horizon - self.timestep[idx] < URGENCY_TICKS
        out[:, var + 9] = urgent[:, None]
        out[:, var + 10] = mask[:, :c]
        flat = out.reshape(n, -1)
        rank = self._ranks[agent]
        every = np.arange(n)[:, None]
        cells = np.concatenate((rank * c + pos, (p + 4 * rank + ori) * c + pos), axis=1)
        rows, offsets, values = self._held_entries(None if games is None else idx)
        if not filter_held:
            flat[every, cells] = 1
            flat[rows, offsets] = values
            return out.reshape(shape)
        # other agents outside the view: hidden (agents), or only what they hold (held)
        seen = (mask[every, pos] > 0) | (np.arange(p) == agent)
        if model.hides_agents:
            keep = np.concatenate((seen, seen), axis=1)
            flat[np.broadcast_to(every, keep.shape)[keep], cells[keep]] = 1
        else:
            flat[every, cells] = 1
        holder = offsets % c
        shown = (holder == pos[rows, agent]) | (mask[rows, holder] > 0)
        flat[rows[shown], offsets[shown]] = values[shown]
        return out.reshape(shape)

    def observe_all(self, games: Any = None, out: np.ndarray | None = None) -> np.ndarray:
        """Every agent's grid observations of ``games`` (None: all): float32 ``(agents, games,
        channels, height, width)``, ``[k]`` equal to :meth:`observe` of agent k; ``out``: an
        array of that shape to fill, as in :meth:`observe`."""
        idx = self._games(games)
        p, n = self.n_players, idx.size
        shape = (p, n, self.n_channels, self.height, self.width)
        if out is None:
            out = fresh(shape)
        elif out.shape != shape or out.dtype != np.float32 or not out.flags.c_contiguous:
            raise ObservationError(
                f"out must be a C-contiguous float32 array of shape {shape}, got {out.dtype} "
                f"{out.shape}"
            )
        if self.backend == "numba":
            self._compiled_observe(np.arange(p), idx, out.reshape(p, n, -1))
        else:
            for k in range(p):  # all games: the held objects' entries are cached
                self.observe(k, None if games is None else idx, out=out[k])
        return out

    def _compiled_observe(self, agents: np.ndarray, idx: np.ndarray, out: np.ndarray) -> None:
        """The compiled observations into ``out`` ``(agents, games, channels * cells)``; a block of
        :data:`THREAD_BYTES` or more is cut by games among :data:`THREADS` threads (the
        kernel releases the GIL), since one core cannot write such a block at full speed."""
        model = self.observation
        filter_held = model is not PAPER and (model.hides_agents or model.hides_held)
        state = (self.pos, self.ori, self.held, self.timestep, self._flat_layer,
                 self._mask_stack, self._view_of, self._flat_base, self._pots, self._ranks,
                 _HELD_CHANNEL, self.horizon - URGENCY_TICKS, model.pots_always, filter_held,
                 filter_held and model.hides_agents)
        observe = kernels.compiled().observe
        if min(THREADS, out.nbytes // THREAD_BYTES, idx.size) < 2:
            observe(agents, idx, *state, out)  # in one piece: one compiled signature less
            return
        _in_parts(lambda lo, hi: observe(agents, idx[lo:hi], *state, out[:, lo:hi]), idx.size,
                  min(THREADS, out.nbytes // THREAD_BYTES, idx.size))

    @property
    def nbytes(self) -> int:
        """Bytes of the games' arrays (all games): the state and the kept object channels."""
        return sum(a.nbytes for a in (self.pos, self.ori, self.held, self.grid, self.timestep,
                                      self.next_id, self._layer))

    def __repr__(self) -> str:
        views = ", ".join(str(v) for v in self.views)
        return f"VectorEngine({self.layout.name!r}, n_games={self.n_games}, views=[{views}])"


def game_bytes(cells: int, players: int, channels: int) -> int:
    """An estimate of the bytes one game takes in a batch: its state arrays (int64 records
    of the players and of every cell), the kept object channels, and the float32 grid
    observations of every player with room for a tick's temporaries (twice over)."""
    state = 8 * (players * 8 + cells * 6 + 2) + 4 * 9 * cells
    observations = 4 * channels * cells * players
    return state + 2 * observations


def available_memory() -> int | None:
    """The memory the system can still give this process, in bytes (``MemAvailable`` of
    ``/proc/meminfo``, else the physical memory; None where neither is known)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def _size(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError  # pragma: no cover


def check_memory(n_games: int, per_game: int, available: int | None = None) -> int:
    """The estimated bytes of ``n_games`` games of ``per_game`` bytes each (see
    :func:`game_bytes`); :class:`LayoutError` with the estimate when it exceeds the memory
    available (``available`` bytes; default :func:`available_memory`)."""
    need = n_games * per_game
    free = available_memory() if available is None else available
    if free is not None and need > free:
        raise LayoutError(
            f"n_games {n_games} needs about {_size(need)} ({_size(per_game)} a game), more "
            f"than the {_size(free)} of memory available; use at most {free // per_game} "
            "games, or fewer views and players")
    return need


def fresh(shape: tuple[int, ...]) -> np.ndarray:
    """A new float32 array. Between 128 KiB and 4 MiB it is cut from a 4 MiB block: numpy asks
    the kernel for huge pages from 4 MiB on, and fresh small pages cost far more (page faults
    and unmapping on every tick) than the unused part of the block."""
    size = math.prod(shape)
    if _SMALL <= 4 * size < _HUGE:
        return np.empty(_HUGE // 4, np.float32)[:size].reshape(shape)
    return np.empty(shape, np.float32)


_SMALL, _HUGE = 128 * 2**10, 4 * 2**20


def _record(obj: Obj) -> np.ndarray:
    on = obj.ingredients.count("onion")
    return np.array(
        [KINDS.index(obj.kind), obj.id, on, len(obj.ingredients) - on, obj.cooking_tick,
         obj.cook_time], np.int64,
    )


def _obj(rec: Sequence[int]) -> Obj | None:
    kind, oid, on, tm, tick, time = rec
    if kind == NONE:
        return None
    if kind != SOUP:
        return Obj(oid, KINDS[kind])
    return Obj(oid, "soup", ("onion",) * on + ("tomato",) * tm, tick, time)


def _number(v: Any) -> int | float:
    f = float(v)
    return int(f) if f.is_integer() else f
