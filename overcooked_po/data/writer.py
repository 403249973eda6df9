"""Writing episode files: :class:`EpisodeWriter`."""

from __future__ import annotations

import errno
import gzip
import json
import numbers
import os
from collections.abc import Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any

from ..core.layout import Layout
from ..core.rules import Event, check_joint_action, deliverable_soups
from ..core.state import GameState
from ..files import temp_file_beside
from .format import (
    END_REASONS,
    FORMAT,
    MAX_DEPTH,
    VERSION,
    DataError,
    event_to_json,
    layout_to_json,
    state_to_json,
)
from .schema import check_message_record, check_sa, is_num, sa_identity, too_deep


def _dumps(record: Mapping[str, Any], what: str) -> bytes:
    try:
        return (json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n").encode()
    except (TypeError, ValueError) as e:
        raise DataError(f"cannot write the {what} record as JSON: {e}") from None


class EpisodeWriter:
    """Writes one episode file (gzip-compressed when the path ends with ``.gz``, or as
    ``compress`` says).

    The header and the snapshot at ``t = 0`` are written at once; then call :meth:`tick` once
    per tick with the joint action, the tick's events and the state after it, :meth:`sa` for
    situation-awareness answers, and :meth:`close` at the end (a ``with`` block closes it; an
    episode left unfinished is closed with reason ``interrupted``). Snapshots are written every
    ``snapshot_every`` ticks and after the last tick. An existing file is only replaced with
    ``overwrite=True``. ``created`` (ISO 8601) is the header's time (default: now); the gzip
    stream carries no time, so equal inputs and ``created`` give byte-identical files.

    By default the file is written where it will stay and flushed as it grows (a recording
    that a crash cuts short keeps what was flushed). With ``atomic=True`` it is written to a
    temporary file beside ``path`` that replaces ``path`` only when :meth:`close` completes
    (see :func:`overcooked_po.files.atomic_write`). ``file``: write into this binary file
    object instead (e.g. one staged by :meth:`overcooked_po.files.OutputFolder.batch`); ``path``
    then only names the episode in messages. A failed write (a full disk) raises
    :class:`DataError` naming the file; an atomic or staged file is then left unwritten.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        layout: Layout,
        initial_state: GameState,
        *,
        participant: str,
        seed: int | None = None,
        views: Mapping[str, Any] | None = None,
        agents: Mapping[str, Any] | None = None,
        snapshot_every: int = 50,
        meta: Mapping[str, Any] | None = None,
        overwrite: bool = False,
        created: str | None = None,
        compress: bool | None = None,
        atomic: bool = False,
        file: IO[bytes] | None = None,
    ) -> None:
        if isinstance(snapshot_every, bool) or not isinstance(snapshot_every, int) \
                or snapshot_every < 1:
            raise DataError(f"snapshot_every={snapshot_every!r} must be a whole number of ticks "
                            ">= 1")
        self.path = Path(path)
        self.layout = layout
        self.snapshot_every = snapshot_every
        self.t = 0
        self.score: float = 0
        self.ended = False
        name, settings = layout_to_json(layout)
        header = {
            "type": "header",
            "format": FORMAT,
            "version": VERSION,
            "participant": str(participant),
            "layout": name,
            "layout_settings": settings,
            "seed": None if seed is None else int(seed),
            "views": {str(k): str(v) for k, v in (views or {}).items()},
            "agents": {str(k): str(v) for k, v in (agents or {}).items()},
            "fps": layout.fps,
            "snapshot_every": snapshot_every,
            "created": created or datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "meta": dict(meta or {}),
        }
        if too_deep(json.loads(_dumps(header["meta"], "header's meta"))):
            raise DataError(f"meta is nested more than {MAX_DEPTH} deep")
        first = _dumps(header, "header") + self._state_line(initial_state)
        self._sa_seen: set[tuple[int, str, str | None, int]] = set()
        if compress is None:
            compress = self.path.suffix == ".gz"
        self._tmp: Path | None = None
        self._owned = file is None
        try:
            if file is not None:
                self._raw = file
            else:
                if not overwrite and os.path.lexists(self.path):
                    raise FileExistsError
                self.path.parent.mkdir(parents=True, exist_ok=True)
                if atomic:
                    fd, self._tmp = temp_file_beside(self.path)
                    self._raw = open(fd, "wb")
                else:
                    self._raw = open(self.path, "wb" if overwrite else "xb")
            self._file = self._raw
            if compress:
                self._file = gzip.GzipFile(filename="", mode="wb", fileobj=self._raw, mtime=0)
        except FileExistsError:
            raise DataError("episode file exists already; choose another path or pass "
                            "overwrite=True", self.path) from None
        except OSError as e:
            raise DataError(f"cannot write: {e.strerror}", self.path) from None
        self._write(first)
        self._flush()
        self._last_state = initial_state
        self._last_snapshot = 0

    @classmethod
    def append(cls, episode: Any) -> EpisodeWriter:
        """Go on writing an unfinished, uncompressed episode file (an
        :class:`~overcooked_po.data.Episode` as :func:`read_episode` loaded it): later ticks
        follow its last recorded tick. The file must end with a complete line; a snapshot of
        the state after its last tick is added unless stored."""
        path = Path(episode.path)
        if episode.end is not None:
            raise DataError("the episode has an end record already; it is never appended to",
                            path)
        with open(path, "rb") as f:
            if f.read(2) == b"\x1f\x8b":
                raise DataError("a compressed episode file cannot be appended to", path)
            f.seek(0, os.SEEK_END)
            if f.tell():
                f.seek(-1, os.SEEK_END)
                if f.read(1) != b"\n":
                    raise DataError("the episode file ends in a cut line; cut it off first",
                                    path)
        self = cls.__new__(cls)
        self.path = path
        self.layout = episode.layout
        self.snapshot_every = episode.header["snapshot_every"]
        self.t = episode.n_ticks
        self.score = episode.score
        self.ended = False
        self._sa_seen = {sa_identity(s._asdict()) for s in episode.sa}
        self._tmp = None  # appended in place: the file is already under its final name
        self._owned = True
        self._raw = open(path, "ab")
        self._file = self._raw
        self._last_state = episode.state_at(self.t)
        self._last_snapshot = self.t
        if self.t not in episode.states:
            self._write(self._state_line(self._last_state))
            self._file.flush()
        return self

    def flush(self) -> None:
        """Hand everything written so far to the operating system."""
        if not self._file.closed:
            self._file.flush()

    def _state_line(self, state: GameState) -> bytes:
        record = {"type": "state", "t": self.t, "state": state_to_json(state, self.layout)}
        return _dumps(record, "state")

    def _write(self, data: bytes) -> None:
        if self._file.closed:
            raise DataError("the episode file is closed", self.path)
        try:
            self._file.write(data)
        except OSError as e:
            self._fail(e)

    def _flush(self) -> None:
        try:
            self._file.flush()
        except OSError as e:
            self._fail(e)

    def _fail(self, e: OSError) -> None:
        """Give up on the file after a failed write: close it, remove a temporary file, and
        raise DataError naming it."""
        full = " (disk full)" if e.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", 0)) else ""
        kept = "" if self._tmp is None and self._owned else \
            "; nothing of this episode is kept under its name"
        self._abandon()
        raise DataError(f"cannot write: {e.strerror or e}{full}{kept}", self.path) from None

    def _abandon(self) -> None:
        for f in (self._file, self._raw if self._owned else None):
            try:
                if f is not None:
                    f.close()
            except OSError:
                pass
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
            self._tmp = None

    def tick(self, actions: Sequence[int] | None, events: Sequence[Event],
             state: GameState) -> None:
        """Record one tick: the joint action (None: not known; the state after it is then
        stored), its events, and the state after it."""
        if self.ended:
            raise DataError(f"tick after the end record (t={self.t})", self.path)
        record = {
            "type": "tick",
            "t": self.t,
            "actions": None if actions is None else list(check_joint_action(self.layout,
                                                                            actions)),
            "events": [event_to_json(e) for e in events],
        }
        self._write(_dumps(record, "tick"))
        self.score += sum(e.sparse for e in events)
        self.t += 1
        self._last_state = state
        if actions is None or self.t - self._last_snapshot >= self.snapshot_every:
            self._write(self._state_line(state))
            self._last_snapshot = self.t
            self._flush()

    def sa(
        self,
        t: int,
        question: str,
        variant: str | None,
        options: Sequence[str],
        answer: str | None,
        response_time_s: float | None,
        respondent: int,
        meta: Mapping[str, Any] | None = None,
    ) -> None:
        """Record a situation-awareness answer asked after ``t`` ticks (``t`` <= ticks so far).

        ``answer`` must be one of ``options`` or None; ``response_time_s`` is in seconds.
        """
        for what, v in (("t", t), ("respondent", respondent)):
            if isinstance(v, bool) or not isinstance(v, numbers.Integral):
                raise DataError(f"SA record: {what} {v!r} must be a whole number", self.path)
        if response_time_s is not None and (isinstance(response_time_s, bool)
                                            or not isinstance(response_time_s, numbers.Real)):
            raise DataError(f"SA record at t={t}: response_time_s {response_time_s!r} must be "
                            "seconds or None", self.path)
        if not isinstance(options, (list, tuple)):
            raise DataError(f"SA record at t={t}: options {options!r} must be a list of strings",
                            self.path)
        options = [str(o) for o in options]
        if not 0 <= int(t) <= self.t:
            raise DataError(f"SA record at t={t}: only ticks 0..{self.t} are recorded", self.path)
        if answer is not None and answer not in options:
            raise DataError(f"SA answer {answer!r} is not one of the options {options}",
                            self.path)
        record = {
            "type": "sa",
            "t": int(t),
            "question": str(question),
            "variant": None if variant is None else str(variant),
            "options": options,
            "answer": answer,
            "response_time_s": None if response_time_s is None else float(response_time_s),
            "respondent": int(respondent),
        }
        if meta:
            record["meta"] = json.loads(_dumps(dict(meta), "sa record's meta"))
        message = check_sa(record, self.layout.n_players)
        identity = sa_identity(record)
        if message is None and identity in self._sa_seen:
            message = (f"SA record at t={t}: question {question!r} ({variant}) is answered twice "
                       f"by agent {respondent} at this tick")
        if message:
            raise DataError(message, self.path)
        self._sa_seen.add(identity)
        self._write(_dumps(record, "sa"))
        self._flush()

    def message(self, t: int, sender: int, text: str, about: Sequence[Any] = ()) -> None:
        """Record a message agent ``sender`` said during tick ``t`` (``t`` < ticks so far;
        ``about``: the fact it states, :mod:`overcooked_po.envs.messages`)."""
        if self.ended:
            raise DataError(f"message after the end record (t={self.t})", self.path)
        for what, v in (("t", t), ("sender", sender)):
            if isinstance(v, bool) or not isinstance(v, numbers.Integral):
                raise DataError(f"message record: {what} {v!r} must be a whole number",
                                self.path)
        if not 0 <= int(t) < max(1, self.t):
            raise DataError(f"message record at t={t}: only ticks 0..{self.t - 1} are recorded",
                            self.path)
        record = {"type": "message", "t": int(t), "sender": int(sender), "text": text,
                  "about": list(about) if isinstance(about, (list, tuple)) else about}
        problem = check_message_record(record, self.layout.n_players)
        if problem:
            raise DataError(problem, self.path)
        self._write(_dumps(record, "message"))

    def end(self, reason: str | None = None, score: float | None = None) -> None:
        """Write the end record (and the final snapshot); the file stays open for late SA
        records. ``reason`` defaults to ``horizon`` when the layout's horizon is reached,
        ``no_more_soup`` when no soup can be delivered any more, else ``interrupted``;
        ``score`` defaults to the sum of the sparse rewards recorded."""
        if self.ended:
            return
        if reason is None:
            if self.t >= self.layout.horizon:
                reason = "horizon"
            elif deliverable_soups(self.layout, self._last_state) == 0:
                reason = "no_more_soup"
            else:
                reason = "interrupted"
        if reason not in END_REASONS:
            raise DataError(f"end reason {reason!r} is not one of {END_REASONS}", self.path)
        score = self.score if score is None else score
        if isinstance(score, numbers.Real) and not isinstance(score, bool):
            score = int(score) if isinstance(score, numbers.Integral) else float(score)
        if not is_num(score):
            raise DataError(f"end score {score!r} must be a finite number (of at most 2**53 if a "
                            "whole number)", self.path)
        if self._last_snapshot != self.t:
            self._write(self._state_line(self._last_state))
            self._last_snapshot = self.t
        self._write(_dumps({"type": "end", "t": self.t, "score": score, "reason": reason}, "end"))
        self._flush()
        self.ended = True

    def close(self, reason: str | None = None, score: float | None = None) -> None:
        """Write the end record unless written already (see :meth:`end`), then close."""
        if self._file.closed:
            return
        try:
            self.end(reason, score)
            if self._file is not self._raw:
                self._file.close()  # the gzip trailer
            if self._owned:
                self._raw.flush()
                if self._tmp is not None:
                    os.fsync(self._raw.fileno())
                self._raw.close()
            if self._tmp is not None:
                os.replace(self._tmp, self.path)
                self._tmp = None
        except OSError as e:
            self._fail(e)
        finally:
            if not self._file.closed or (self._owned and not self._raw.closed) \
                    or self._tmp is not None:
                self._abandon()

    def __enter__(self) -> EpisodeWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None and self._tmp is not None:
            self._abandon()  # an atomic episode is complete or not written at all
            return
        self.close("interrupted" if exc_type is not None else None)
