"""Rendering: the world as an RGB array (numpy only), a pygame window, belief pictures.

``draw_world`` and ``draw_frame`` never import pygame or matplotlib and never touches a display.
``HumanWindow`` needs the ``render`` extra (pygame); ``draw_belief_panels`` needs the
``plots`` extra (matplotlib); ``draw_belief_overlay`` is numpy only. These modules load on
first use.
"""

from __future__ import annotations

from typing import Any

from .kitchen import (
    AGENT_COLORS,
    DEFAULT_COLORS,
    VIEW_ALPHA,
    agent_color,
    draw_frame,
    draw_world,
    save_png,
)

__all__ = [
    "AGENT_COLORS",
    "DEFAULT_COLORS",
    "VIEW_ALPHA",
    "FalseBeliefs",
    "HumanWindow",
    "agent_color",
    "draw_belief_overlay",
    "draw_belief_panels",
    "draw_frame",
    "draw_world",
    "false_beliefs",
    "save_png",
]

_LAZY = {
    "HumanWindow": "window",
    "FalseBeliefs": "beliefs",
    "draw_belief_overlay": "beliefs",
    "draw_belief_panels": "beliefs",
    "false_beliefs": "beliefs",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
