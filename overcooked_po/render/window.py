"""A pygame window that shows rendered frames and reads the keyboard (the ``render`` extra)."""

from __future__ import annotations

import os
from types import ModuleType
from typing import Any

import numpy as np

from overcooked_po.core.errors import OvercookedPOError

__all__ = ["HumanWindow", "PygameMissingError", "import_pygame"]

INSTALL_HINT = 'pip install "overcooked_po[render]"'


class PygameMissingError(OvercookedPOError, ModuleNotFoundError):
    """pygame (the ``render`` extra) is needed, e.g. for ``render_mode="human"``, but missing."""


def import_pygame() -> ModuleType:
    """The pygame module; raises :class:`PygameMissingError` (an ``ImportError``) saying how to
    install it when it is missing."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as e:
        raise PygameMissingError(
            "human rendering (HumanWindow, render_mode='human') needs pygame, which is not "
            f"installed; install it with {INSTALL_HINT}"
        ) from e
    return pygame


class HumanWindow:
    """Shows RGB frames in a pygame window and collects key presses.

    ``scale`` enlarges each frame (1.0 = one screen pixel per image pixel). ``fps`` (frames per
    second), when given, makes :meth:`show` wait so that frames appear at that rate (real time:
    the layout's ticks per second). ``key_repeat`` is ``(delay, interval)`` in milliseconds for
    a held key to repeat (None: no repeat).
    The window opens on the first :meth:`show`. Requires pygame (``pip install
    "overcooked_po[render]"``); with ``SDL_VIDEODRIVER=dummy`` it runs without a display.
    """

    def __init__(
        self,
        title: str = "overcooked_po",
        scale: float = 1.0,
        fps: float | None = None,
        key_repeat: tuple[int, int] | None = (200, 100),
    ) -> None:
        if not scale > 0:
            raise OvercookedPOError(f"window scale {scale!r} must be > 0")
        if fps is not None and not fps > 0:
            raise OvercookedPOError(f"window fps {fps!r} must be > 0 (or None: no waiting)")
        self._pg = import_pygame()
        self._pg.display.init()
        self.title = title
        self.scale = float(scale)
        self.fps = fps
        self.key_repeat = key_repeat
        self._screen: Any = None
        self._clock = self._pg.time.Clock()
        self.closed = False

    def show(self, frame: np.ndarray) -> None:
        """Draw an ``(h, w, 3)`` uint8 RGB frame and update the window (after waiting for the
        next frame time when ``fps`` is set)."""
        if self.closed:
            raise OvercookedPOError("the window is closed")
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise OvercookedPOError(
                f"frame must be an (h, w, 3) uint8 array, got {frame.shape} {frame.dtype}"
            )
        pg = self._pg
        size = (round(frame.shape[1] * self.scale), round(frame.shape[0] * self.scale))
        if self._screen is None or self._screen.get_size() != size:
            self._screen = pg.display.set_mode(size)
            pg.display.set_caption(self.title)
            if self.key_repeat is not None:
                pg.key.set_repeat(*self.key_repeat)
        surface = pg.surfarray.make_surface(frame.swapaxes(0, 1))
        if size != surface.get_size():
            surface = pg.transform.scale(surface, size)
        if self.fps is not None:
            self._clock.tick(self.fps)
        self._screen.blit(surface, (0, 0))
        pg.display.flip()

    def poll_keys(self) -> list[str]:
        """Keys pressed since the last call, oldest first, as pygame key names (``"left"``,
        ``"w"``, ``"space"``, ``"escape"``, ...); ``"quit"`` when the window was closed."""
        if self.closed:
            return ["quit"]
        pg = self._pg
        keys = []
        for event in pg.event.get():
            if event.type == pg.QUIT:
                keys.append("quit")
            elif event.type == pg.KEYDOWN:
                keys.append(pg.key.name(event.key))
        return keys

    def close(self) -> None:
        """Close the window (calling it again does nothing)."""
        if not self.closed:
            self._pg.display.quit()
            self.closed = True

    def __enter__(self) -> HumanWindow:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
