"""What the browser tests share: a study shortened to two 4 s rounds, and checks of the drawn
canvas and the written files (the server fixture, ``study_server``, is in conftest.py)."""

from __future__ import annotations

from pathlib import Path

MIN_ANSWER_S = 0.5
CONFIG = f"""
consent_text = "Test consent: you agree to play two short rounds."
sagat_interval_s = 2
sagat_questions = 2
min_answer_s = {MIN_ANSWER_S}
reconnect_grace_s = 30
tick_hz = 10

[[stages]]
name = "practice"
kitchen = "RSMM2"
seconds = 4
questions = true
graded = false

[[stages]]
name = "graded"
kitchen = "RSMM3"
seconds = 4
questions = true
graded = true
"""


def is_tomato_red(rgb: list[int]) -> bool:
    """True for the red of a drawn tomato (RGB 0..255)."""
    r, g, b = rgb
    return r > 180 and g < 110 and b < 110


def episode_file(data: Path, participant: str, kitchen: str) -> Path:
    """The one episode file of a participant's round under ``data/episodes``."""
    files = sorted((data / "episodes").glob(f"{participant}_{kitchen}.jsonl*"))
    assert len(files) == 1, files
    return files[0]
