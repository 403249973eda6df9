"""Recorded episodes and studies: the episode file format, its writer, reader and replay, the
Recorder env wrapper, study loading and the validator (see :mod:`.episode` for the format)."""

from .episode import (
    END_REASONS,
    FORMAT,
    SUPPORTED_VERSIONS,
    VERSION,
    DataError,
    Episode,
    EpisodeWriter,
    Problem,
    SARecord,
    layout_from_json,
    layout_to_json,
    read_episode,
    state_from_json,
    state_to_json,
)
from .recorder import Recorder
from .study import Study, episode_files, load_study


def __getattr__(name: str):
    # The validator loads on first use, so that ``python -m overcooked_po.data.validate`` runs
    # the module once.
    if name in ("load_schema", "validate_file"):
        from . import validate

        return getattr(validate, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DataError",
    "END_REASONS",
    "Episode",
    "EpisodeWriter",
    "FORMAT",
    "Problem",
    "Recorder",
    "SARecord",
    "SUPPORTED_VERSIONS",
    "Study",
    "VERSION",
    "episode_files",
    "layout_from_json",
    "layout_to_json",
    "load_schema",
    "load_study",
    "read_episode",
    "state_from_json",
    "state_to_json",
    "validate_file",
]
