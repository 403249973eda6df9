"""Overcooked-AI interop: its layout files, its state dicts, and its transition function.

Everything runs on this package's engine; Overcooked-AI itself is never imported. State dicts
follow ``overcooked-ai==1.1.0``'s ``OvercookedState.to_dict()`` field for field.
"""

from __future__ import annotations

import ast
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..core.errors import ActionError, LayoutError, StateError
from ..core.layout import DEFAULT_SHAPING, Item, Layout, all_recipes, make_layout, recipe
from ..core.rules import Event, rewards_by_agent, step
from ..core.state import INGREDIENTS, ORIENTATIONS, GameState, Obj, Player

#: Keys an Overcooked-AI layout dict may have, with what they mean here.
LAYOUT_KEYS = {
    "grid": "terrain rows with start digits",
    "start_all_orders": "the orders (empty: every recipe)",
    "start_bonus_orders": "orders worth order_bonus times their value",
    "rew_shaping_params": "shaped reward values (None: Overcooked-AI's defaults)",
    "order_bonus": "multiplier of a bonus order's value",
    "num_items_for_soup": "accepted for compatibility; soups hold at most 3 ingredients",
    "max_num_ingredients": "ingredients a soup holds at most",
    "cook_time": "flat cook time in ticks",
    "delivery_reward": "flat value of any delivered order",
    "recipe_values": "values aligned with start_all_orders",
    "recipe_times": "cook times aligned with start_all_orders",
    "onion_value": "value per onion",
    "tomato_value": "value per tomato",
    "onion_time": "cook ticks per onion",
    "tomato_time": "cook ticks per tomato",
    "old_dynamics": "cooking starts by itself at 3 ingredients",
    "start_state": "an OvercookedState dict to start from",
    "layout_name": "the layout's name",
}
#: Settings of this package's Layout that may also be given as overrides.
EXTRA_KEYS = ("horizon", "fps", "study", "description", "aliases", "auto_cook")

ACTION_FORMS = {(0, -1): 0, (0, 1): 1, (1, 0): 2, (-1, 0): 3, (0, 0): 4, "interact": 5}
INDEX_TO_ACTION = [(0, -1), (0, 1), (1, 0), (-1, 0), (0, 0), "interact"]

_LAYOUT_DIR = Path(__file__).resolve().parent.parent / "layouts"


def read_layout_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read an Overcooked-AI ``.layout`` file (a Python dict literal) without ``eval``."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise LayoutError(f"cannot read layout file {str(path)!r}: {e.strerror}") from None
    try:
        data = ast.literal_eval(text)
    except (SyntaxError, ValueError) as e:
        raise LayoutError(f"layout file {str(path)!r} is not a Python dict literal: {e}") from None
    if not isinstance(data, dict):
        raise LayoutError(f"layout file {str(path)!r} holds a {type(data).__name__}, not a dict")
    data.setdefault("layout_name", path.stem)
    return data


def load_layout(source: str | os.PathLike | Mapping[str, Any], **overrides: Any) -> Layout:
    """Build a layout from a ``.layout`` path, a layout dict, or a classic layout name.

    ``overrides`` are layout-dict keys (e.g. ``old_dynamics=True``, ``cook_time=10``) or this
    package's settings (``horizon``, ``fps``).
    """
    if isinstance(source, Mapping):
        data = dict(source)
    else:
        path = Path(source)
        if not path.suffix and not path.exists():
            path = _LAYOUT_DIR / f"{source}.layout"
            if not path.exists():
                known = sorted(p.stem for p in _LAYOUT_DIR.glob("*.layout"))
                raise LayoutError(
                    f"unknown Overcooked-AI layout {str(source)!r}; known: {', '.join(known)} "
                    "(or give a path to a .layout file)"
                )
        data = read_layout_file(path)
    data.update(overrides)
    return layout_from_dict(data)


def layout_from_dict(data: Mapping[str, Any]) -> Layout:
    """Build a layout from an Overcooked-AI layout dict (see :data:`LAYOUT_KEYS`)."""
    data = dict(data)
    name = str(data.pop("layout_name", "unnamed_layout"))
    unknown = set(data) - set(LAYOUT_KEYS) - set(EXTRA_KEYS)
    if unknown:
        raise LayoutError(
            f"layout {name!r}: unknown key(s) {sorted(unknown)}; known: "
            f"{sorted(set(LAYOUT_KEYS) | set(EXTRA_KEYS))}"
        )
    if "grid" not in data:
        raise LayoutError(f"layout {name!r} has no 'grid'")
    grid = data.pop("grid")
    rows = [r.strip() for r in grid.strip().split("\n")] if isinstance(grid, str) else list(grid)
    orders = [_order(name, o) for o in data.pop("start_all_orders", None) or []]
    settings: dict[str, Any] = {
        "all_orders": tuple(orders),
        "bonus_orders": tuple(_order(name, o) for o in data.pop("start_bonus_orders", None) or []),
        "shaping": {**DEFAULT_SHAPING, **(data.pop("rew_shaping_params", None) or {})},
        "auto_cook": bool(data.pop("old_dynamics", False)),
    }
    data.pop("num_items_for_soup", None)
    if "max_num_ingredients" in data:
        settings["max_ingredients"] = int(data.pop("max_num_ingredients"))
    for key in ("recipe_values", "recipe_times"):
        if key in data:
            values = data.pop(key)
            if len(values) != len(orders):
                raise LayoutError(
                    f"layout {name!r}: {key} has {len(values)} entries but start_all_orders has "
                    f"{len(orders)}; they are matched one to one"
                )
            settings[key] = dict(zip(orders, values, strict=False))
    start_state = data.pop("start_state", None)
    if "auto_cook" in data:
        settings["auto_cook"] = bool(data.pop("auto_cook"))
    settings.update(data)
    if settings["auto_cook"] and orders and any(len(o) != 3 for o in orders):
        raise LayoutError(
            f"layout {name!r}: old_dynamics needs every order to have 3 ingredients, got {orders}"
        )
    layout = make_layout(name, rows, **settings)
    if start_state is not None:
        layout = _with_start_state(layout, start_state)
    return layout


def _order(name: str, order: Any) -> tuple[str, ...]:
    try:
        ingredients = order["ingredients"]
    except (TypeError, KeyError):
        raise LayoutError(
            f"layout {name!r}: order {order!r} must be a dict like {{'ingredients': [...]}}"
        ) from None
    bad = [i for i in ingredients if i not in INGREDIENTS]
    if bad:
        raise LayoutError(f"layout {name!r}: order {order!r} has unknown ingredients {bad}")
    return recipe(ingredients)


def _with_start_state(layout: Layout, d: Mapping[str, Any]) -> Layout:
    state = state_from_dict(d, layout)
    items = []
    for pos, obj, holder in state.all_objects():
        items.append(Item(obj.kind, pos, obj.ingredients, obj.cooking_tick, holder))
    return layout.replace(
        start_positions=tuple(p.position for p in state.players),
        start_orientations=tuple(p.orientation for p in state.players),
        start_items=tuple(items),
    )


# -- state dicts ------------------------------------------------------------------------------
def state_to_dict(state: GameState, layout: Layout, include_ids: bool = False) -> dict[str, Any]:
    """The state as ``OvercookedState.to_dict()`` writes it (positions as tuples).

    ``include_ids`` adds each object's stable id under ``"object_id"`` (Overcooked-AI itself
    does not accept that key).
    """
    objects = [_object_dict(obj, pos, include_ids) for pos, obj in state.objects.items()]
    players = [
        {
            "position": p.position,
            "orientation": p.orientation,
            "held_object": (
                None if p.held is None else _object_dict(p.held, p.position, include_ids)
            ),
        }
        for p in state.players
    ]
    orders = layout.all_orders or all_recipes(layout.max_ingredients)
    return {
        "players": players,
        "objects": objects,
        "bonus_orders": [{"ingredients": list(r)} for r in layout.bonus_orders],
        "all_orders": [{"ingredients": list(r)} for r in orders],
        "timestep": state.timestep,
    }


def _object_dict(obj: Obj, pos, include_ids: bool) -> dict[str, Any]:
    d: dict[str, Any] = {"name": obj.kind, "position": pos}
    if obj.kind == "soup":
        d["_ingredients"] = [{"name": i, "position": pos} for i in obj.ingredients]
        d["cooking_tick"] = obj.cooking_tick
        d["is_cooking"] = obj.is_cooking
        d["is_ready"] = obj.is_ready
        d["is_idle"] = obj.is_idle
        d["cook_time"] = -1 if obj.is_idle else obj.cook_time
        d["_cooking_tick"] = obj.cooking_tick
    if include_ids:
        d["object_id"] = obj.id
    return d


def state_from_dict(d: Mapping[str, Any], layout: Layout) -> GameState:
    """Build a state from an ``OvercookedState.to_dict()``-style dict (lists or tuples).

    Objects get the ids stored under ``"object_id"`` when present, else fresh ids in order.
    Raises ``StateError`` when the dict does not fit the layout.
    """
    try:
        player_dicts = list(d["players"])
        object_dicts = list(d.get("objects", []))
        timestep = int(d.get("timestep", 0))
    except (KeyError, TypeError) as e:
        raise StateError(f"state dict needs 'players' (and 'objects', 'timestep'): {e}") from None
    if len(player_dicts) != layout.n_players:
        raise StateError(
            f"state dict has {len(player_dicts)} players; layout {layout.name!r} has "
            f"{layout.n_players}"
        )
    counter = iter(range(10**9))
    used = {o.get("object_id") for o in object_dicts if isinstance(o, Mapping)}
    for p in player_dicts:
        if isinstance(p, Mapping):
            used.add((p.get("held_object") or {}).get("object_id"))

    def fresh_id(od: Mapping[str, Any]) -> int:
        if od.get("object_id") is not None:
            return int(od["object_id"])
        i = next(counter)
        while i in used:
            i = next(counter)
        return i

    players = []
    for i, pd in enumerate(player_dicts):
        pos = _pos(pd.get("position"), f"player {i} position")
        orient = _pos(pd.get("orientation"), f"player {i} orientation")
        if orient not in ORIENTATIONS:
            raise StateError(f"player {i} orientation {orient} is not one of {ORIENTATIONS}")
        if not layout.is_walkable(pos):
            raise StateError(f"player {i} position {pos} is not a floor cell of {layout.name!r}")
        held = pd.get("held_object")
        obj = None if held is None else _object(held, layout, fresh_id(held), f"player {i} held")
        players.append(Player(pos, orient, obj))
    objects = {}
    for od in object_dicts:
        pos = _pos(od.get("position"), "object position")
        obj = _object(od, layout, fresh_id(od), f"object at {pos}")
        t = layout.terrain_at(pos)
        if not (t == "X" or (t == "P" and obj.kind == "soup")):
            raise StateError(
                f"{obj.kind} at {pos} lies on {t!r}; objects lie on counters ('X'), soups also "
                "in pots ('P')"
            )
        if pos in objects:
            raise StateError(f"two objects at {pos}")
        objects[pos] = obj
    positions = [p.position for p in players]
    if len(set(positions)) != len(positions):
        raise StateError(f"two players share a cell: {positions}")
    _check_orders(d, layout)
    return GameState(tuple(players), objects, timestep)


def _check_orders(d: Mapping[str, Any], layout: Layout) -> None:
    if "all_orders" not in d:
        return
    given = {_order(layout.name, o) for o in d["all_orders"]} or set(all_recipes())
    if given != set(layout.order_set):
        raise StateError(
            f"state dict orders {sorted(given)} differ from layout {layout.name!r}'s "
            f"{sorted(layout.order_set)}; load the layout with matching start_all_orders"
        )


def _pos(v: Any, what: str) -> tuple[int, int]:
    try:
        x, y = v
        return (int(x), int(y))
    except (TypeError, ValueError):
        raise StateError(f"{what} {v!r} is not an (x, y) pair") from None


def _object(od: Mapping[str, Any], layout: Layout, oid: int, what: str) -> Obj:
    kind = od.get("name")
    if kind in ("onion", "tomato", "dish"):
        return Obj(oid, kind)
    if kind != "soup":
        raise StateError(f"{what}: unknown object name {kind!r}; known: onion, tomato, dish, soup")
    ingredients = []
    for ing in od.get("_ingredients", od.get("ingredients", [])):
        name = ing.get("name") if isinstance(ing, Mapping) else ing
        if name not in INGREDIENTS:
            raise StateError(f"{what}: unknown ingredient {name!r}; known: {INGREDIENTS}")
        ingredients.append(name)
    if len(ingredients) > layout.max_ingredients:
        raise StateError(f"{what}: soup has {len(ingredients)} ingredients, more than allowed")
    tick = int(od.get("cooking_tick", od.get("_cooking_tick", -1)))
    ingredients = recipe(ingredients)
    cook_time = -1
    if tick >= 0:
        if not ingredients:
            raise StateError(f"{what}: a soup without ingredients cannot be cooking")
        given = int(od.get("cook_time", -1))
        cook_time = given if given > 0 else layout.recipe_time(ingredients)
    return Obj(oid, "soup", ingredients, tick, cook_time)


# -- transitions ------------------------------------------------------------------------------
def to_action_index(action: Any, agent: int = 0) -> int:
    """Map an Overcooked-AI action (``(0, -1)``, ``"interact"``, a list, or an index) to 0..5."""
    if isinstance(action, str):
        if action.lower() == "interact":
            return 5
    elif isinstance(action, (tuple, list)):
        try:
            return ACTION_FORMS[tuple(int(a) for a in action)]
        except (KeyError, TypeError, ValueError):
            pass
    elif hasattr(action, "__index__") and not isinstance(action, bool):
        if 0 <= action.__index__() < 6:
            return action.__index__()
    raise ActionError(
        f"action {action!r} for agent {agent} is not an Overcooked-AI action; valid: "
        "(0, -1), (0, 1), (1, 0), (-1, 0), (0, 0), 'interact', or an index 0..5"
    )


def transition(
    layout: Layout | str | Mapping[str, Any],
    state: GameState | Mapping[str, Any],
    joint_action: Sequence[Any],
) -> tuple[GameState | dict[str, Any], dict[str, Any]]:
    """One Overcooked-AI style ``get_state_transition`` on this package's engine.

    Accepts a :class:`GameState` or a state dict (and then returns a dict). The input is left
    untouched and no horizon is enforced. ``info`` has ``sparse_reward_by_agent``,
    ``shaped_reward_by_agent`` and ``events`` (this package's :class:`Event` list).
    """
    if not isinstance(layout, Layout):
        layout = load_layout(layout)
    as_dict = isinstance(state, Mapping)
    game_state = state_from_dict(state, layout) if as_dict else state
    if isinstance(joint_action, (str, bytes)) or not isinstance(joint_action, Sequence):
        raise ActionError(f"joint action {joint_action!r} must be a sequence of actions")
    actions = [to_action_index(a, i) for i, a in enumerate(joint_action)]
    next_state, events = step(layout, game_state, actions)
    sparse, shaped = rewards_by_agent(events, layout.n_players)
    info = {"sparse_reward_by_agent": sparse, "shaped_reward_by_agent": shaped, "events": events}
    if as_dict:
        return state_to_dict(next_state, layout), info
    return next_state, info


__all__ = [
    "Event",
    "INDEX_TO_ACTION",
    "LAYOUT_KEYS",
    "layout_from_dict",
    "load_layout",
    "read_layout_file",
    "state_from_dict",
    "state_to_dict",
    "to_action_index",
    "transition",
]
