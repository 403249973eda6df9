"""Compiled kernels of :class:`~overcooked_po.vector.VectorEngine` (the ``fast`` extra, numba).

The same tick and grid observations as the engine's numpy code, written as loops over games
that numba compiles once per machine (cached beside this file, else in the user's cache
folder): one call advances every game a tick, one call writes the grid observations of every
agent asked for in every game. Numpy code pays a fixed cost per
array operation whatever N is (about 300 of them a tick); these pay per game, so they are
faster at every N. The engine uses them when numba is installed and no event lists are asked
for (``VectorEngine(backend=...)``); ``tests/test_vector_kernels.py`` holds them equal to the
numpy code tick for tick.

Array layouts are the engine's (module docstring of :mod:`overcooked_po.vector.engine`).
"""

from __future__ import annotations

import importlib.util
from types import SimpleNamespace

import numpy as np

# The codes of the engine's arrays (it imports them from here; plain ints for the compiled
# code): object kinds, record fields, terrain, event kinds, the INTERACT action.
NONE, ONION, TOMATO, DISH, SOUP = range(5)
KIND, ID, ONIONS, TOMATOES, TICK, TIME = range(6)
FLOOR, COUNTER, POT, STATION, DISPENSER = range(5)
PICKUP, DROP, POTTED, COOK_START, READY, PLATED, DELIVERED = range(7)
INTERACT = 5
#: Flags of ``rules`` (int64): the dish-pickup reward rule, auto cook, most ingredients a pot
#: takes; of ``rewards`` (float64): placement, dish pickup, soup pickup, longest cook (ticks).
DISH_RULE, AUTO_COOK, MAX_INGREDIENTS = range(3)
PLACEMENT, DISH_REWARD, SOUP_REWARD, MAX_TIME = range(4)


def available() -> bool:
    """Whether numba is installed, so that the kernels can run."""
    return importlib.util.find_spec("numba") is not None


def _empty(rec) -> None:
    rec[KIND] = NONE
    rec[ID] = -1
    rec[ONIONS] = 0
    rec[TOMATOES] = 0
    rec[TICK] = -1
    rec[TIME] = -1


def _write_channels(layer, g, cell, rec, in_pot, max_time) -> None:
    """The 9 object channels of game ``g``'s ``cell`` holding record ``rec`` (as
    ``VectorEngine._channels``)."""
    kind, on, tm, tick = rec[KIND], rec[ONIONS], rec[TOMATOES], rec[TICK]
    left = rec[TIME] - tick
    soup = kind == SOUP
    idle = soup and in_pot and tick < 0
    other = soup and not idle
    cooking = soup and in_pot and tick >= 0
    layer[g, 0, cell] = on if idle else 0
    layer[g, 1, cell] = tm if idle else 0
    layer[g, 2, cell] = on if other else 0
    layer[g, 3, cell] = tm if other else 0
    layer[g, 4, cell] = min(max(left, 0), max_time) if cooking else 0
    layer[g, 5, cell] = 1 if (cooking and left <= 0) or (soup and not in_pot) else 0
    layer[g, 6, cell] = 1 if kind == DISH else 0
    layer[g, 7, cell] = 1 if kind == ONION else 0
    layer[g, 8, cell] = 1 if kind == TOMATO else 0


def _pot(g, i, target, hk, held, grid, next_id, layer, shaped, counts, times, rules,
         rewards) -> None:
    """Player ``i`` of game ``g`` interacts with the pot at ``target`` holding kind ``hk``."""
    soup = grid[g, target]
    present = soup[KIND] == SOUP
    idle = soup[TICK] < 0
    on, tm = soup[ONIONS], soup[TOMATOES]
    max_time = rewards[MAX_TIME]
    if rules[AUTO_COOK] == 0 and hk == NONE and present and idle and on + tm > 0:
        soup[TICK] = 0
        soup[TIME] = times[on, tm]
        counts[g, COOK_START] += 1
        _write_channels(layer, g, target, soup, True, max_time)
    elif hk == DISH and present and not idle and soup[TICK] >= soup[TIME]:
        held[g, i] = soup
        _empty(soup)
        shaped[g, i] += rewards[SOUP_REWARD]
        counts[g, PLATED] += 1
        _write_channels(layer, g, target, soup, True, max_time)
    elif hk == ONION or hk == TOMATO:
        sid = soup[ID]
        if not present:  # an empty pot: a new soup takes the next id
            on, tm, sid, idle = 0, 0, next_id[g], True
            next_id[g] += 1
        if idle and on + tm < rules[MAX_INGREDIENTS]:
            soup[KIND] = SOUP
            soup[ID] = sid
            soup[ONIONS] = on + (hk == ONION)
            soup[TOMATOES] = tm + (hk == TOMATO)
            soup[TICK] = -1
            soup[TIME] = -1
            _empty(held[g, i])
            shaped[g, i] += rewards[PLACEMENT]
            counts[g, POTTED] += 1
            _write_channels(layer, g, target, soup, True, max_time)


def _tick(actions, pos, ori, held, grid, timestep, next_id, layer, sparse, shaped, counts,
          faced, moves, terrain, dispensed, pots, values, times, rules, rewards) -> int:
    """One tick of every game (as ``VectorEngine.step``): interactions in player order,
    movement with collisions, cooking; adds each player's rewards to ``sparse`` / ``shaped``
    and the events by kind to ``counts``. Returns -1, or the flat index of the first action
    outside 0..5, found before anything changes."""
    n, p = actions.shape
    for g in range(n):
        for i in range(p):
            if not 0 <= actions[g, i] <= INTERACT:
                return g * p + i
    max_time = rewards[MAX_TIME]
    new = np.empty(p, np.int64)
    for g in range(n):
        busy = 0  # pots cooking, ready or partly filled at the start of the tick
        if rules[DISH_RULE]:
            for k in range(pots.size):
                pot = grid[g, pots[k]]
                n_in = pot[ONIONS] + pot[TOMATOES]
                if pot[KIND] == SOUP and (
                        pot[TICK] >= 0 or (n_in > 0 and n_in < rules[MAX_INGREDIENTS])):
                    busy += 1
        for i in range(p):
            if actions[g, i] != INTERACT:
                continue
            target = faced[pos[g, i], ori[g, i]]
            tt = terrain[target]
            hk = held[g, i, KIND]
            if tt == COUNTER:
                here = grid[g, target, KIND]
                if hk != NONE and here == NONE:
                    grid[g, target] = held[g, i]
                    _empty(held[g, i])
                    counts[g, DROP] += 1
                    _write_channels(layer, g, target, grid[g, target], False, max_time)
                elif hk == NONE and here != NONE:
                    held[g, i] = grid[g, target]
                    _empty(grid[g, target])
                    counts[g, PICKUP] += 1
                    _write_channels(layer, g, target, grid[g, target], False, max_time)
            elif tt == DISPENSER and hk == NONE:
                kind = dispensed[target]
                bonus = 0.0
                if rules[DISH_RULE] and kind == DISH:
                    loose = False
                    for c in range(grid.shape[1]):
                        loose = loose or grid[g, c, KIND] == DISH
                    holding = 0
                    for j in range(p):
                        if held[g, j, KIND] == DISH:
                            holding += 1
                    if not loose and holding < busy:
                        bonus = rewards[DISH_REWARD]
                rec = held[g, i]
                _empty(rec)
                rec[KIND] = kind
                rec[ID] = next_id[g]
                next_id[g] += 1
                shaped[g, i] += bonus
                counts[g, PICKUP] += 1
            elif tt == POT:
                _pot(g, i, target, hk, held, grid, next_id, layer, shaped, counts, times, rules,
                     rewards)
            elif tt == STATION and hk == SOUP:
                sparse[g, i] += values[held[g, i, ONIONS], held[g, i, TOMATOES]]
                _empty(held[g, i])
                counts[g, DELIVERED] += 1
        collide = False
        for i in range(p):
            a = actions[g, i]
            new[i] = moves[pos[g, i], a] if a < 4 else pos[g, i]
        for i in range(p):
            for j in range(i + 1, p):
                if new[i] == new[j] or (new[i] == pos[g, j] and new[j] == pos[g, i]):
                    collide = True
        for i in range(p):
            a = actions[g, i]
            if a < 4:
                ori[g, i] = a
                if not collide:
                    pos[g, i] = new[i]
        for k in range(pots.size):
            pot = grid[g, pots[k]]
            if pot[KIND] != SOUP:
                continue
            changed = False
            if rules[AUTO_COOK] and pot[TICK] < 0 and (
                    pot[ONIONS] + pot[TOMATOES] == rules[MAX_INGREDIENTS]):
                pot[TICK] = 0
                pot[TIME] = times[pot[ONIONS], pot[TOMATOES]]
                counts[g, COOK_START] += 1
                changed = True
            if 0 <= pot[TICK] < pot[TIME]:
                pot[TICK] += 1
                changed = True
                if pot[TICK] >= pot[TIME]:
                    counts[g, READY] += 1
            if changed:
                _write_channels(layer, g, pots[k], pot, True, max_time)
        timestep[g] += 1
    return -1


def _observe(agents, games, pos, ori, held, timestep, layer, masks, view_of, base, pots, ranks,
             held_channel, steps_left, pots_always, filter_held, hide_agents, out) -> None:
    """The grid observations of ``agents`` in ``games`` into ``out`` (``(agents, games,
    channels * cells)``, rows in ``games`` order), as ``VectorEngine.observe``. ``layer``: the
    object channels ``(n_games, 9 * cells)``; ``masks[view_of[i]]``: agent i's view table
    ``(cells * 4, 9 * cells)``; ``ranks[i]``: agent i's rank of each player; ``base``: the
    channels before the objects, flat; ``steps_left``: the tick after which the urgency
    channel is on (``horizon - URGENCY_TICKS``)."""
    n_cells = masks.shape[2] // 9
    n_base = base.size
    var = n_base // n_cells
    p = pos.shape[1]
    for a in range(agents.size):
        agent = agents[a]
        mask = masks[view_of[agent]]
        rank = ranks[agent]
        for r in range(games.size):
            g = games[r]
            o = out[a, r]
            here = pos[g, agent]
            seen = mask[here * 4 + ori[g, agent]]
            objects = layer[g]
            # loops over slices, not offsets into ``o``: they compile to vector code
            for k in range(n_base):
                o[k] = base[k]
            shown = o[n_base:]
            for k in range(9 * n_cells):
                shown[k] = objects[k] * seen[k]
            if pots_always:
                for k in range(pots.size):
                    for ch in range(9):
                        shown[ch * n_cells + pots[k]] = objects[ch * n_cells + pots[k]]
            urgency = o[(var + 9) * n_cells:]
            view = o[(var + 10) * n_cells:]
            urgent = 1.0 if timestep[g] > steps_left else 0.0
            for c in range(n_cells):
                urgency[c] = urgent
                view[c] = seen[c]
            for j in range(p):
                cell = pos[g, j]
                if hide_agents and j != agent and not seen[cell] > 0:
                    continue
                o[rank[j] * n_cells + cell] = 1
                o[(p + 4 * rank[j] + ori[g, j]) * n_cells + cell] = 1
            for j in range(p):
                kind = held[g, j, KIND]
                cell = pos[g, j]
                if kind == NONE or (filter_held and cell != here and not seen[cell] > 0):
                    continue
                if kind == SOUP:
                    o[(var + 2) * n_cells + cell] = held[g, j, ONIONS]
                    o[(var + 3) * n_cells + cell] = held[g, j, TOMATOES]
                    o[(var + 5) * n_cells + cell] = 1
                else:
                    o[(var + held_channel[kind]) * n_cells + cell] = 1


_COMPILED: SimpleNamespace | None = None


def compiled() -> SimpleNamespace:
    """``.tick`` and ``.observe`` compiled (numba is imported on first use: it takes a
    while; the machine code is cached on disk after the first run)."""
    global _COMPILED, _empty, _write_channels, _pot
    if _COMPILED is None:
        import numba

        def jit(fn):
            try:
                return numba.njit(cache=True, nogil=True)(fn)
            except RuntimeError:  # no folder to cache in: compile in every process
                return numba.njit(nogil=True)(fn)

        # the helpers first: the kernels call what these module names hold when compiled
        _empty, _write_channels, _pot = jit(_empty), jit(_write_channels), jit(_pot)
        _COMPILED = SimpleNamespace(tick=jit(_tick), observe=jit(_observe))
    return _COMPILED
