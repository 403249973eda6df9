"""overcooked_po: partially observable Overcooked for studying what a teammate knows."""

from . import layouts
from .core import GameState, Layout, step

__version__ = "0.1.0"

__all__ = ["GameState", "Layout", "__version__", "layouts", "step"]
