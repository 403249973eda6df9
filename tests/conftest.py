"""Fixtures shared by several test modules."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest


@pytest.fixture()
def study_server(tmp_path: Path) -> Iterator:
    """The browser tests' shortened study (study_browser_common.CONFIG) served on a free
    loopback port, writing under ``tmp_path/data``."""
    from study_browser_common import CONFIG

    from overcooked_po.study.config import load_config
    from overcooked_po.study.server import run_in_thread

    path = tmp_path / "study.toml"
    path.write_text(CONFIG)
    handle = run_in_thread(load_config(path), tmp_path / "data")
    yield handle
    handle.stop()
