"""Kitchens: terrain, start cells, objects lying out at the start, recipe and reward settings.

A :class:`Layout` is immutable and precomputes the tables the engine needs every tick (moves,
interaction targets, recipe values and cook times), so ``step`` does lookups only.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from .errors import LayoutError
from .state import INGREDIENTS, NORTH, ORIENTATIONS, SOUTH, GameState, Obj, Player, Pos

TERRAIN = {
    " ": "floor",
    "X": "counter",
    "P": "pot",
    "S": "serving station",
    "O": "onion dispenser",
    "T": "tomato dispenser",
    "D": "dish dispenser",
}
ITEM_SYMBOLS = {"o": "onion", "t": "tomato", "d": "dish"}
DISPENSED = {"O": "onion", "T": "tomato", "D": "dish"}

#: Overcooked-AI's default shaped rewards (the distance terms are unused by the engine).
DEFAULT_SHAPING = {
    "PLACEMENT_IN_POT_REW": 3,
    "DISH_PICKUP_REWARD": 3,
    "SOUP_PICKUP_REWARD": 5,
    "DISH_DISP_DISTANCE_REW": 0,
    "POT_DISTANCE_REW": 0,
    "SOUP_DISTANCE_REW": 0,
}

Recipe = tuple[str, ...]


class Item(NamedTuple):
    """An object present at the start: on a counter, in a pot (soups), or held (``holder``)."""

    kind: str
    position: Pos
    ingredients: tuple[str, ...] = ()
    cooking_tick: int = -1
    holder: int | None = None


def all_recipes(max_ingredients: int = 3) -> tuple[Recipe, ...]:
    """Every soup of 1..max ingredients, each a sorted tuple of ingredient names."""
    out = []
    for n in range(1, max_ingredients + 1):
        out.extend(itertools.combinations_with_replacement(sorted(INGREDIENTS), n))
    return tuple(out)


def recipe(ingredients: Sequence[str]) -> Recipe:
    """The canonical (sorted) form of a list of ingredients."""
    return tuple(sorted(ingredients))


@dataclass(frozen=True, eq=False)
class Layout:
    """A kitchen and its game settings.

    ``terrain`` rows use the symbols of :data:`TERRAIN` (start digits and item letters are
    already removed). Times are in ticks; ``fps`` converts ticks to seconds (study: 10).
    Recipe values and times follow Overcooked-AI's precedence: a flat ``delivery_reward`` /
    ``cook_time`` wins, else ``recipe_values`` / ``recipe_times``, else
    ``onion_value * n_onions + tomato_value * n_tomatoes`` (and the ``*_time`` pair), else 20.
    ``all_orders`` empty means every recipe is an order. ``auto_cook`` is the old rule (cooking
    starts by itself at ``max_ingredients``); otherwise an empty-handed INTERACT starts it.
    """

    name: str
    terrain: tuple[str, ...]
    start_positions: tuple[Pos, ...]
    start_orientations: tuple[Pos, ...] = ()
    start_items: tuple[Item, ...] = ()
    auto_cook: bool = False
    cook_time: int | None = None
    delivery_reward: float | None = None
    recipe_values: Mapping[Recipe, float] | None = None
    recipe_times: Mapping[Recipe, int] | None = None
    onion_value: float | None = None
    tomato_value: float | None = None
    onion_time: int | None = None
    tomato_time: int | None = None
    all_orders: tuple[Recipe, ...] = ()
    bonus_orders: tuple[Recipe, ...] = ()
    order_bonus: float = 2
    max_ingredients: int = 3
    shaping: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_SHAPING))
    fps: int = 10
    horizon: int = 400
    study: bool = False
    description: str = ""
    aliases: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        s = object.__setattr__
        terrain = tuple(self.terrain)
        _check_terrain(self.name, terrain)
        s(self, "terrain", terrain)
        s(self, "height", len(terrain))
        s(self, "width", len(terrain[0]))
        n = len(self.start_positions)
        if n < 1:
            raise LayoutError(f"layout {self.name!r} has no player start cells (digits 1-9)")
        for i, pos in enumerate(self.start_positions):
            if self.terrain_at(pos) != " ":
                raise LayoutError(
                    f"layout {self.name!r}: start cell {pos} of player {i + 1} is not floor"
                )
        orients = tuple(self.start_orientations) or (NORTH,) * n
        if len(orients) != n or any(o not in ORIENTATIONS for o in orients):
            raise LayoutError(
                f"layout {self.name!r}: start_orientations {self.start_orientations!r} must give "
                f"one of {ORIENTATIONS} for each of the {n} players"
            )
        s(self, "start_orientations", orients)
        cells = {c: [] for c in TERRAIN}
        for y, row in enumerate(terrain):
            for x, ch in enumerate(row):
                cells[ch].append((x, y))
        s(self, "pot_positions", tuple(cells["P"]))
        s(self, "_pot_set", frozenset(cells["P"]))
        if not self.pot_positions:
            raise LayoutError(f"layout {self.name!r} has no pot ('P'): no soup can be cooked")
        s(self, "serving_positions", tuple(cells["S"]))
        s(self, "counter_positions", tuple(cells["X"]))
        s(self, "dispensers", {p: DISPENSED[c] for c in "OTD" for p in cells[c]})
        s(self, "floor", frozenset(cells[" "]))
        s(self, "shaping", {**DEFAULT_SHAPING, **dict(self.shaping)})
        _check_items(self)
        s(self, "all_orders", tuple(recipe(r) for r in self.all_orders))
        s(self, "bonus_orders", tuple(recipe(r) for r in self.bonus_orders))
        s(self, "order_set", frozenset(self.all_orders or all_recipes(self.max_ingredients)))
        s(self, "bonus_set", frozenset(self.bonus_orders))
        values, times = {}, {}
        for r in all_recipes(self.max_ingredients):
            values[r] = self._recipe_value(r)
            times[r] = self._recipe_time(r)
        s(self, "_values", values)
        s(self, "_times", times)
        # Engine tables: destination of each move (blocked moves stay), the faced cell.
        moves, faced = {}, {}
        for pos in self.floor:
            for a, d in enumerate(ORIENTATIONS):
                dest = (pos[0] + d[0], pos[1] + d[1])
                moves[pos, a] = dest if dest in self.floor else pos
                faced[pos, d] = dest
        s(self, "_moves", moves)
        s(self, "_faced", faced)

    # -- geometry ---------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)`` in cells, like the numpy arrays indexed ``[y, x]``."""
        return (self.height, self.width)

    @property
    def n_players(self) -> int:
        """Number of players (start cells)."""
        return len(self.start_positions)

    def terrain_at(self, pos: Pos) -> str:
        """The terrain symbol at a cell (``' '`` floor); cells off the board read as ``'X'``."""
        x, y = pos
        if 0 <= y < self.height and 0 <= x < self.width:
            return self.terrain[y][x]
        return "X"

    def is_walkable(self, pos: Pos) -> bool:
        """True for a floor cell."""
        return pos in self.floor

    # -- recipes ----------------------------------------------------------------------------
    def _recipe_value(self, r: Recipe) -> float:
        if self.delivery_reward:
            return self.delivery_reward
        if self.recipe_values and r in self.recipe_values:
            return self.recipe_values[r]
        if self.onion_value and self.tomato_value:
            return self.onion_value * r.count("onion") + self.tomato_value * r.count("tomato")
        return 20

    def _recipe_time(self, r: Recipe) -> int:
        if self.cook_time:
            return self.cook_time
        if self.recipe_times and r in self.recipe_times:
            return self.recipe_times[r]
        if self.onion_time and self.tomato_time:
            return self.onion_time * r.count("onion") + self.tomato_time * r.count("tomato")
        return 20

    def recipe_time(self, ingredients: Sequence[str]) -> int:
        """Cook time in ticks of a soup with these ingredients."""
        return self._times[recipe(ingredients)]

    def recipe_value(self, ingredients: Sequence[str]) -> float:
        """Points a delivered soup with these ingredients earns (0 if it is not an order)."""
        r = recipe(ingredients)
        if r not in self.order_set:
            return 0
        value = self._values[r]
        return value * self.order_bonus if r in self.bonus_set else value

    # -- states -----------------------------------------------------------------------------
    def initial_state(self) -> GameState:
        """The start state: players on their start cells, the start items laid out."""
        held: list[Obj | None] = [None] * self.n_players
        objects: dict[Pos, Obj] = {}
        for i, item in enumerate(self.start_items):
            obj = _item_object(self, i, item)
            if item.holder is not None:
                held[item.holder] = obj
            else:
                objects[item.position] = obj
        players = tuple(
            Player(p, o, h)
            for p, o, h in zip(self.start_positions, self.start_orientations, held, strict=True)
        )
        return GameState(players, objects, 0, len(self.start_items))

    def replace(self, **changes: Any) -> Layout:
        """A copy of this layout with some settings changed (validated like a new layout)."""
        fields = {f: getattr(self, f) for f in self.__dataclass_fields__}
        unknown = set(changes) - set(fields)
        if unknown:
            raise LayoutError(
                f"unknown layout setting(s) {sorted(unknown)}; known: {sorted(fields)}"
            )
        fields.update(changes)
        return Layout(**fields)

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, {self.width}x{self.height}, players={self.n_players})"


def _item_object(layout: Layout, i: int, item: Item) -> Obj:
    if item.kind != "soup":
        return Obj(i, item.kind)
    ingredients = recipe(item.ingredients)
    cook_time = layout.recipe_time(ingredients) if item.cooking_tick >= 0 else -1
    return Obj(i, "soup", ingredients, item.cooking_tick, cook_time)


def _check_terrain(name: str, terrain: tuple[str, ...]) -> None:
    if not terrain:
        raise LayoutError(f"layout {name!r} has an empty grid")
    width = len(terrain[0])
    for y, row in enumerate(terrain):
        if len(row) != width:
            raise LayoutError(
                f"layout {name!r}: row {y} has {len(row)} cells, row 0 has {width}; "
                "every row must be the same length"
            )
        for x, ch in enumerate(row):
            if ch not in TERRAIN:
                raise LayoutError(
                    f"layout {name!r}: unknown symbol {ch!r} at row {y}, column {x}; "
                    f"allowed: {sorted(TERRAIN)}"
                )
            border = y in (0, len(terrain) - 1) or x in (0, width - 1)
            if border and ch == " ":
                raise LayoutError(
                    f"layout {name!r}: floor on the border at row {y}, column {x}; "
                    "the border must be counters or appliances"
                )


def _check_items(layout: Layout) -> None:
    seen: set[Pos] = set()
    for item in layout.start_items:
        where = layout.terrain_at(item.position)
        if item.holder is not None:
            if not 0 <= item.holder < layout.n_players:
                raise LayoutError(f"layout {layout.name!r}: item {item} held by unknown player")
            continue
        if item.kind == "soup":
            if where not in "PX":
                raise LayoutError(
                    f"layout {layout.name!r}: soup at {item.position} is not on a pot or counter"
                )
        elif item.kind in ("onion", "tomato", "dish"):
            if where != "X":
                raise LayoutError(
                    f"layout {layout.name!r}: {item.kind} at {item.position} is not on a counter"
                )
        else:
            raise LayoutError(
                f"layout {layout.name!r}: unknown object kind {item.kind!r}; "
                "known: onion, tomato, dish, soup"
            )
        if item.position in seen:
            raise LayoutError(f"layout {layout.name!r}: two objects at {item.position}")
        seen.add(item.position)


#: Settings of the study variant (RULES §2): any 3-ingredient soup is worth 1 point.
STUDY_SETTINGS: dict[str, Any] = {
    "auto_cook": True,
    "cook_time": 50,
    "delivery_reward": 1,
    "all_orders": tuple(r for r in all_recipes(3) if len(r) == 3),
    "fps": 10,
    "horizon": 930,
    "study": True,
}


def parse_grid(
    name: str, rows: Sequence[str]
) -> tuple[tuple[str, ...], tuple[Pos, ...], tuple[Item, ...]]:
    """Split a grid with start digits and item letters into terrain, starts and items.

    Item letters ``o`` / ``t`` / ``d`` stand for a counter with that object on it; digits
    ``1``..``9`` are floor cells where that player starts. Errors name the row and column.
    """
    terrain, starts, items = [], {}, []
    for y, row in enumerate(rows):
        out = []
        for x, ch in enumerate(row):
            if ch.isdigit() and ch != "0":
                if int(ch) in starts:
                    raise LayoutError(
                        f"layout {name!r}: player {ch} starts twice (row {y}, column {x})"
                    )
                starts[int(ch)] = (x, y)
                out.append(" ")
            elif ch in ITEM_SYMBOLS:
                items.append(Item(ITEM_SYMBOLS[ch], (x, y)))
                out.append("X")
            elif ch in TERRAIN:
                out.append(ch)
            else:
                raise LayoutError(
                    f"layout {name!r}: unknown symbol {ch!r} at row {y}, column {x}; allowed: "
                    f"{sorted(TERRAIN)}, items {sorted(ITEM_SYMBOLS)}, start digits 1-9"
                )
        terrain.append("".join(out))
    order = sorted(starts)
    if order != list(range(1, len(order) + 1)):
        raise LayoutError(f"layout {name!r}: start digits must be 1..n without gaps, got {order}")
    return tuple(terrain), tuple(starts[k] for k in order), tuple(items)


def make_layout(name: str, rows: Sequence[str], **settings: Any) -> Layout:
    """Build a layout from grid rows (terrain, item letters, start digits) and settings.

    ``study=True`` applies :data:`STUDY_SETTINGS` (explicit settings still win).
    """
    terrain, starts, items = parse_grid(name, rows)
    if settings.get("study"):
        settings = {**STUDY_SETTINGS, "start_orientations": (SOUTH,) * len(starts), **settings}
    if "start_positions" in settings:
        starts = tuple(tuple(p) for p in settings.pop("start_positions"))
    items = items + tuple(settings.pop("start_items", ()))
    try:
        return Layout(name, terrain, starts, start_items=items, **settings)
    except TypeError as e:
        known = sorted(Layout.__dataclass_fields__)
        raise LayoutError(f"layout {name!r}: {e}; known settings: {known}") from None
