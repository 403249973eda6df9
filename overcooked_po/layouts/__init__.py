"""Built-in kitchens and the loaders for kitchen files.

Two file formats load:

* ``.kitchen``, this package's own text format: ``key: value`` settings lines, then ``grid:``
  and the grid rows. Grid symbols: ``X`` counter, ``P`` pot, ``S`` serving station, ``O`` / ``T``
  / ``D`` onion / tomato / dish dispensers, space floor, ``o`` / ``t`` / ``d`` a counter with an
  onion / tomato / dish lying on it, digits ``1``..``9`` the players' start cells. ``#`` starts a
  comment line. Values are JSON (``true``, ``50``, ``[["onion", "onion", "onion"]]``) or plain
  text; ``aliases`` is comma-separated and ``start_facing`` lists one of N/S/E/W per player.
* ``.layout``, Overcooked-AI's format (a Python dict literal, read without ``eval``).
"""

from __future__ import annotations

import json
import os
from functools import cache
from pathlib import Path
from typing import Any

from ..core.errors import LayoutError
from ..core.layout import Layout, make_layout
from ..core.state import EAST, NORTH, SOUTH, WEST

LAYOUT_DIR = Path(__file__).resolve().parent
FACINGS = {"N": NORTH, "S": SOUTH, "E": EAST, "W": WEST}

#: The study's four graded kitchens, in the order they were played.
GRADED = ("RSMM3", "RSMM4", "RSMM5", "RSMM6")
#: Overcooked-AI's classic kitchens.
CLASSIC = (
    "cramped_room",
    "asymmetric_advantages",
    "coordination_ring",
    "forced_coordination",
    "counter_circuit_o_1order",
)


def parse_kitchen(text: str, source: str = "<string>") -> Layout:
    """Parse the ``.kitchen`` text format (see the module docstring)."""
    settings: dict[str, Any] = {}
    rows: list[str] | None = None
    name = Path(source).stem if source != "<string>" else "custom"
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.rstrip("\n")
        if rows is not None:
            if line.strip():
                rows.append(line.rstrip())
            continue
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        key, sep, value = line.partition(":")
        key, value = key.strip(), value.strip()
        if not sep:
            raise LayoutError(f"{source}, line {lineno}: expected 'key: value' or 'grid:', got "
                              f"{line!r}")
        if key == "grid":
            rows = []
        elif key == "name":
            name = value
        elif key == "aliases":
            settings["aliases"] = tuple(a.strip() for a in value.split(",") if a.strip())
        elif key == "start_facing":
            try:
                settings["start_orientations"] = tuple(FACINGS[f.upper()] for f in value.split())
            except KeyError:
                raise LayoutError(f"{source}, line {lineno}: start_facing {value!r} must list "
                                  "N, S, E or W for each player") from None
        else:
            settings[key] = _value(value)
    if not rows:
        raise LayoutError(f"{source}: no 'grid:' section with rows")
    for key in ("all_orders", "bonus_orders"):
        if key in settings:
            settings[key] = tuple(tuple(r) for r in settings[key])
    return make_layout(name, rows, **settings)


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


@cache
def _builtin_files() -> dict[str, Path]:
    return {p.stem: p for p in sorted(LAYOUT_DIR.iterdir()) if p.suffix in (".kitchen", ".layout")}


@cache
def aliases() -> dict[str, str]:
    """Alias -> built-in name (e.g. ``study_round1`` -> ``RSMM3``)."""
    out = {}
    for name in _builtin_files():
        for alias in _load_builtin(_builtin_files()[name]).aliases:
            out[alias] = name
    return out


def names() -> list[str]:
    """The built-in layout names: the study kitchens, then the classic kitchens."""
    files = _builtin_files()
    return [n for n in files if n.startswith("RSMM")] + [n for n in CLASSIC if n in files]


def _read_file(path: Path) -> Layout:
    if path.suffix == ".layout":
        from ..compat.overcooked_ai import load_layout

        return load_layout(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise LayoutError(f"cannot read kitchen file {str(path)!r}: {e.strerror}") from None
    return parse_kitchen(text, str(path))


#: Built-in layouts are read once; a user's file is read again on every load (it may change).
_load_builtin = cache(_read_file)


def load(name_or_path: str | os.PathLike | Layout, **overrides: Any) -> Layout:
    """A layout by built-in name, alias, or path to a ``.kitchen`` / ``.layout`` file.

    ``overrides`` change settings (``horizon=400``, ``auto_cook=True``, ``cook_time=20``, ...).
    An unknown name raises ``LayoutError`` listing the known ones.
    """
    if isinstance(name_or_path, Layout):
        layout = name_or_path
    else:
        key = str(name_or_path)
        files = _builtin_files()
        name = aliases().get(key, key)
        if name not in files:
            lowered = {n.lower(): n for n in [*files, *aliases()]}
            name = aliases().get(lowered.get(key.lower(), ""), lowered.get(key.lower(), name))
        if name in files:
            layout = _load_builtin(files[name])
        else:
            path = Path(key)
            if path.suffix in (".kitchen", ".layout") and path.exists():
                layout = _read_file(path)
            else:
                known = ", ".join(names())
                alias_list = ", ".join(f"{a} ({n})" for a, n in aliases().items())
                raise LayoutError(
                    f"unknown layout {key!r}; built-in layouts: {known}; aliases: {alias_list}; "
                    "or give a path to a .kitchen or .layout file"
                )
    return layout.replace(**overrides) if overrides else layout


__all__ = ["CLASSIC", "GRADED", "LAYOUT_DIR", "aliases", "load", "names", "parse_kitchen"]
