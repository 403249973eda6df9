"""The Recorder wrapper: writes every episode of a PettingZoo parallel env to an episode file."""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from ..core.rules import step as core_step
from .episode import EPISODE_SUFFIXES, DataError, EpisodeWriter


class Recorder(BaseParallelWrapper):
    """Record each episode of ``env`` (an ``overcooked_po.parallel_env`` or any parallel env
    whose ``infos[agent]`` carry ``"state"``, ``"layout"`` and ``"events"``) to one file.

    ``path_or_dir`` is either a file name ending in ``.jsonl`` or ``.jsonl.gz`` (episodes after
    the first get ``-1``, ``-2``, ... before the suffix) or a folder, where episode ``k`` goes to
    ``<participant>_<layout>_<k:03d>.jsonl`` (``.jsonl.gz`` with ``compress=True``). Existing
    files are never replaced unless ``overwrite=True``.

    An episode's file is opened by ``reset`` and gets its end record when every agent is
    terminated (reason ``no_more_soup``) or truncated (``horizon``); it stays open for late
    :meth:`record_sa` calls until the next ``reset`` or ``close``. An episode cut short by a
    new ``reset`` or by ``close`` ends with reason ``interrupted``.

    ``views`` and ``agent_names`` (agent id -> view spec / policy name) go into the header;
    ``views`` defaults to the env's ``views``. With ``check_actions`` (default) every tick is
    replayed through the engine and a :class:`DataError` is raised if the env did not apply
    the actions it was given, since such a recording could not be replayed.

    To record the single-agent Gymnasium env, wrap the parallel env inside it:
    ``env.unwrapped.par = Recorder(env.unwrapped.par, ...)``.
    """

    def __init__(
        self,
        env: Any,
        path_or_dir: str | os.PathLike,
        *,
        participant: str = "anonymous",
        snapshot_every: int = 50,
        views: Mapping[str, Any] | None = None,
        agent_names: Mapping[str, str] | None = None,
        meta: Mapping[str, Any] | None = None,
        compress: bool = False,
        overwrite: bool = False,
        check_actions: bool = True,
    ) -> None:
        super().__init__(env)
        target = Path(path_or_dir)
        self._file = target if target.name.endswith(EPISODE_SUFFIXES) else None
        self._dir = None if self._file is not None else target
        self.participant = str(participant)
        self.snapshot_every = snapshot_every
        self._views = views
        self._agent_names = agent_names
        self._meta = dict(meta or {})
        self._compress = compress
        self._overwrite = overwrite
        self._check = check_actions
        self._writer: EpisodeWriter | None = None
        self._state = None
        self._layout = None
        self.episode_index = 0
        #: The files written so far, in order.
        self.paths: list[Path] = []

    @property
    def writer(self) -> EpisodeWriter | None:
        """The writer of the episode being recorded (None before the first ``reset``)."""
        return self._writer

    def _next_path(self, layout_name: str) -> Path:
        k = self.episode_index
        if self._file is not None:
            if k == 0:
                return self._file
            name = self._file.name
            suffix = next(s for s in sorted(EPISODE_SUFFIXES, key=len, reverse=True)
                          if name.endswith(s))
            return self._file.with_name(f"{name[: -len(suffix)]}-{k}{suffix}")
        safe = re.sub(r"[^A-Za-z0-9_.-]", "_", f"{self.participant}_{layout_name}")
        suffix = ".jsonl.gz" if self._compress else ".jsonl"
        return self._dir / f"{safe}_{k:03d}{suffix}"

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        """Reset the env and start a new episode file (ending an unfinished one as
        ``interrupted``)."""
        self._close_writer()
        obs, infos = self.env.reset(seed=seed, options=options)
        info = _first_info(infos)
        self._state, self._layout = info["state"], info["layout"]
        agents = list(self.env.possible_agents)
        views = self._views if self._views is not None else getattr(self.env, "views", None)
        names = self._agent_names or {}
        meta = dict(self._meta)
        if options:
            meta.setdefault("reset_options", sorted(options))
        path = self._next_path(self._layout.name)
        self._writer = EpisodeWriter(
            path,
            self._layout,
            self._state,
            participant=self.participant,
            seed=seed,
            views=views if isinstance(views, Mapping) else {},
            agents={a: names.get(a, "unknown") for a in agents},
            snapshot_every=self.snapshot_every,
            meta=meta,
            overwrite=self._overwrite,
        )
        self.paths.append(path)
        self.episode_index += 1
        return obs, infos

    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Step the env and record the tick (joint action in ``possible_agents`` order)."""
        result = self.env.step(actions)
        writer = self._writer
        if writer is None or writer.ended:
            return result
        _, _, terminations, truncations, infos = result
        info = _first_info(infos)
        state, events = info["state"], info["events"]
        joint = [int(np.asarray(actions[a]).item()) for a in self.env.possible_agents]
        if self._check:
            expected, _ = core_step(self._layout, self._state, joint)
            if expected != state:
                raise DataError(
                    f"the env did not apply the joint action {joint} at tick {writer.t} as given "
                    "(its state differs from the engine's); wrap the env that applies the "
                    "actions, or pass check_actions=False",
                    writer.path,
                )
        writer.tick(joint, events, state)
        self._state = state
        done = bool(terminations) and all(
            terminations[a] or truncations.get(a, False) for a in terminations
        )
        if done or not self.env.agents:
            reason = "horizon" if any(truncations.values()) else (
                "no_more_soup" if any(terminations.values()) else None
            )
            writer.end(reason)
        return result

    def record_sa(
        self,
        tick: int,
        question: str,
        variant: str | None,
        options: Sequence[str],
        answer: str | None,
        response_time_s: float | None,
        respondent: int,
        meta: Mapping[str, Any] | None = None,
    ) -> None:
        """Add an SA answer to the current episode: asked after ``tick`` ticks, ``answer`` one
        of ``options`` (or None), ``response_time_s`` in seconds, ``respondent`` an agent
        index."""
        if self._writer is None:
            raise DataError("no episode is being recorded; call reset() first")
        self._writer.sa(tick, question, variant, options, answer, response_time_s, respondent,
                        meta)

    def _close_writer(self) -> None:
        if self._writer is not None:
            self._writer.close("interrupted")

    def close(self) -> None:
        """Close the episode file (an unfinished episode ends as ``interrupted``) and the env."""
        self._close_writer()
        self.env.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()


def _first_info(infos: Mapping[str, Mapping[str, Any]]) -> Mapping[str, Any]:
    info = next(iter(infos.values()), None) if isinstance(infos, Mapping) else None
    if not isinstance(info, Mapping) or not all(k in info for k in ("state", "layout", "events")):
        raise DataError(
            "the env's infos must carry 'state', 'layout' and 'events' for at least one agent "
            "(as overcooked_po.parallel_env does)"
        )
    return info
