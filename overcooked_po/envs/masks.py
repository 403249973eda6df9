"""Action masks: which of the 6 actions can change the game for a player.

An action is masked (0) when it changes nothing whatever the other players do, i.e. it has
the same effect as STAY:

* a move into a counter, appliance or other non-floor cell the player already faces (a move
  that only turns the player counts as a change: facing decides what INTERACT uses and what
  the player sees);
* a move the player already faces into a teammate's cell when that teammate cannot leave it
  (two-player kitchens; with more players such a move stays allowed);
* INTERACT when the faced cell gives nothing to do with what the player holds (an empty
  counter with empty hands, a full counter with full hands, a pot that takes nothing, a
  station without a soup in hand), unless a player acting earlier in the tick faces the same
  cell and its interaction would make this one do something.

STAY is always allowed. Masks are int8 arrays of 6 (``0 N, 1 S, 2 E, 3 W, 4 STAY, 5
INTERACT``).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from ..core.layout import Layout
from ..core.state import ORIENTATIONS, GameState, Obj

_INGREDIENTS = ("onion", "tomato")


def action_mask(layout: Layout, state: GameState, i: int) -> np.ndarray:
    """The int8 (6,) mask of player ``i`` in ``state`` (see the module docstring)."""
    players = state.players
    p = players[i]
    pos, facing = p.position, p.orientation
    mask = np.ones(6, np.int8)
    floor = layout.floor
    for a, d in enumerate(ORIENTATIONS):
        if d != facing:
            continue  # turning changes something
        dest = (pos[0] + d[0], pos[1] + d[1])
        if dest not in floor:
            mask[a] = 0
        elif len(players) == 2:
            other = players[1 - i]
            if other.position == dest and not any(
                (dest[0] + e[0], dest[1] + e[1]) in floor
                and (dest[0] + e[0], dest[1] + e[1]) != pos
                for e in ORIENTATIONS
            ):
                mask[a] = 0
    target = layout._faced[pos, facing]
    here = state.objects.get(target)
    if not _does_something(layout, target, p.held, here):
        earlier = [j for j in range(i) if _faces(layout, players[j], target)]
        found = False
        for n in range(1, len(earlier) + 1):
            for group in combinations(earlier, n):
                content = here
                for j in group:
                    content = _after(layout, target, players[j].held, content)
                if _does_something(layout, target, p.held, content):
                    found = True
                    break
            if found:
                break
        if not found:
            mask[5] = 0
    return mask


def _faces(layout: Layout, player: object, target: tuple[int, int]) -> bool:
    return layout._faced[player.position, player.orientation] == target


def _does_something(layout: Layout, target: tuple[int, int], held: Obj | None,
                    here: Obj | None) -> bool:
    """True when INTERACT on ``target`` changes the game (RULES §1, step 1)."""
    t = layout.terrain_at(target)
    if t == "X":
        return (held is None) != (here is None)
    if t in "OTD":
        return held is None
    if t == "P":
        if held is None:
            return (not layout.auto_cook and here is not None and here.cooking_tick < 0
                    and bool(here.ingredients))
        if held.kind == "dish":
            return here is not None and here.is_ready
        if held.kind in _INGREDIENTS:
            return here is None or (here.cooking_tick < 0
                                    and len(here.ingredients) < layout.max_ingredients)
        return False
    if t == "S":
        return held is not None and held.kind == "soup"
    return False


def _after(layout: Layout, target: tuple[int, int], held: Obj | None,
           here: Obj | None) -> Obj | None:
    """What lies on ``target`` after a player holding ``held`` interacts with it."""
    if not _does_something(layout, target, held, here):
        return here
    t = layout.terrain_at(target)
    if t == "X":
        return held if here is None else None
    if t == "P":
        if held is None:
            return Obj(here.id, "soup", here.ingredients, 0, layout.recipe_time(here.ingredients))
        if held.kind == "dish":
            return None
        ingredients = (*here.ingredients, held.kind) if here is not None else (held.kind,)
        return Obj(here.id if here is not None else -1, "soup", tuple(sorted(ingredients)))
    return here
