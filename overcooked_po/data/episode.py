"""The episode file: one participant-round as JSON Lines (optionally gzip-compressed).

Records, one JSON object per line (``"type"`` says which), in this order:

``header`` (line 1)
    ``format`` (``"overcooked_po.episode"``), ``version``, ``participant``, ``layout`` (a name
    for :func:`overcooked_po.layouts.load`), ``layout_settings`` (what differs from that
    built-in layout, see :func:`layout_to_json`), ``seed``, ``views`` and ``agents`` (agent id
    -> view spec / policy name), ``fps`` (ticks per second), ``snapshot_every`` (ticks),
    ``created`` (ISO 8601 time) and a free ``meta`` object.
``state``
    The full state after ``t`` ticks: ``state_to_dict(state, layout, include_ids=True)`` plus
    ``next_id``. One at ``t = 0``, then at least every ``snapshot_every`` ticks, and one after
    the last tick, so any tick is restored from the nearest earlier snapshot.
``tick``
    Tick ``t`` (0, 1, 2, ...): the joint ``actions`` applied to the state after ``t`` ticks (one
    index 0..5 per agent, in agent order) and the tick's ``events``, each
    ``[kind, agent, object_id, [x, y], other_id, sparse, shaped]``.
``sa``
    A situation-awareness answer given at tick ``t`` (after ``t`` ticks): ``question`` id,
    ``variant``, ``options``, the ``answer`` (one of the options, or null), ``response_time_s``
    (seconds) and ``respondent`` (agent index), plus an optional ``meta`` object.
``end``
    ``t`` (ticks played), ``score`` (the team's sparse reward) and ``reason`` (``horizon``,
    ``no_more_soup`` or ``interrupted``). Only ``sa`` records may follow it.

``schema/episode.schema.json`` holds the same rules as a JSON Schema (draft 2020-12).

A file whose records are all sound but which has no end record (or whose gzip stream or last
line is cut off) still loads, with ``Episode.truncated`` set and a warning in
``Episode.problems``. Anything else wrong (invalid JSON, a bad or misplaced record, another
format version) makes :func:`read_episode` raise :class:`DataError` naming the file and line.
"""

from __future__ import annotations

import bisect
import gzip
import json
import os
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..compat.overcooked_ai import state_from_dict, state_to_dict
from ..core.errors import LayoutError, OvercookedPOError, StateError
from ..core.layout import Item, Layout
from ..core.rules import EVENT_KINDS, N_ACTIONS, Event, check_joint_action, deliverable_soups, step
from ..core.state import GameState

FORMAT = "overcooked_po.episode"
VERSION = 1
SUPPORTED_VERSIONS = (1,)
RECORD_TYPES = ("header", "state", "tick", "sa", "end")
END_REASONS = ("horizon", "no_more_soup", "interrupted")
EPISODE_SUFFIXES = (".jsonl", ".jsonl.gz")


class DataError(OvercookedPOError):
    """An episode file or study folder that cannot be read; names the file and line."""

    def __init__(self, message: str, file: str | os.PathLike | None = None,
                 line: int | None = None) -> None:
        super().__init__(message, file, line)
        self.message = message
        self.file = None if file is None else str(file)
        self.line = line

    def __str__(self) -> str:
        if self.file is None:
            return self.message
        where = self.file if self.line is None else f"{self.file}, line {self.line}"
        return f"{where}: {self.message}"

    @property
    def problem(self) -> Problem:
        """This error as a :class:`Problem`."""
        return Problem(self.file or "", self.line, self.message, "error")


class Problem(NamedTuple):
    """Something wrong in a file: ``severity`` is ``"error"`` (the file is unusable) or
    ``"warning"`` (it still loads, e.g. truncated). ``line`` is 1-based, None for the whole
    file."""

    file: str
    line: int | None
    message: str
    severity: str = "error"

    def __str__(self) -> str:
        where = self.file if self.line is None else f"{self.file}:{self.line}"
        return f"{where}: {self.severity}: {self.message}"


class SARecord(NamedTuple):
    """One situation-awareness answer: asked after ``t`` ticks; ``response_time_s`` in seconds
    (None if not timed); ``answer`` one of ``options`` or None (no answer)."""

    t: int
    question: str
    variant: str | None
    options: tuple[str, ...]
    answer: str | None
    response_time_s: float | None
    respondent: int
    meta: dict[str, Any] | None = None


# -- layouts, states and events as JSON ------------------------------------------------------
def _pairs(v: Any) -> tuple[tuple[int, int], ...]:
    return tuple((int(x), int(y)) for x, y in v)


def _recipes(v: Any) -> tuple[tuple[str, ...], ...]:
    return tuple(tuple(r) for r in v)


def _recipe_map(v: Any) -> dict[tuple[str, ...], float] | None:
    return None if v is None else {tuple(r): value for r, value in v}


def _items(v: Any) -> tuple[Item, ...]:
    return tuple(Item(k, (int(p[0]), int(p[1])), tuple(i), int(c), h) for k, p, i, c, h in v)


_DECODE: dict[str, Callable[[Any], Any]] = {
    "terrain": tuple,
    "start_positions": _pairs,
    "start_orientations": _pairs,
    "start_items": _items,
    "recipe_values": _recipe_map,
    "recipe_times": _recipe_map,
    "all_orders": _recipes,
    "bonus_orders": _recipes,
    "aliases": tuple,
}


def _encode_setting(key: str, value: Any) -> Any:
    if key in ("recipe_values", "recipe_times"):
        return None if value is None else [[list(r), v] for r, v in sorted(value.items())]
    if key == "shaping":
        return dict(value)
    return json.loads(json.dumps(value))


def layout_to_json(layout: Layout) -> tuple[str, dict[str, Any]]:
    """``(name, settings)`` such that :func:`layout_from_json` rebuilds this layout.

    For a built-in layout the settings are only those that differ from it (e.g.
    ``{"horizon": 400}``); for any other layout they are every setting, grid included.
    """
    from .. import layouts

    fields = [f for f in Layout.__dataclass_fields__ if f != "name"]
    mine = {f: _encode_setting(f, getattr(layout, f)) for f in fields}
    try:
        base = layouts.load(layout.name)
    except LayoutError:
        return layout.name, mine
    if base.name != layout.name:
        return layout.name, mine
    return layout.name, {
        f: v for f, v in mine.items() if v != _encode_setting(f, getattr(base, f))
    }


def layout_from_json(name: str, settings: Mapping[str, Any]) -> Layout:
    """The layout named ``name`` with ``settings`` (as written by :func:`layout_to_json`)."""
    from .. import layouts

    decoded = {k: _DECODE.get(k, lambda v: v)(v) for k, v in settings.items()}
    try:
        base = layouts.load(name)
    except LayoutError:
        base = None
    if base is not None and base.name == name:
        return base.replace(**decoded)
    try:
        return Layout(name=name, **decoded)
    except TypeError as e:
        raise LayoutError(f"layout {name!r} is not built in and its settings do not define it: "
                          f"{e}") from None


def state_to_json(state: GameState, layout: Layout) -> dict[str, Any]:
    """The state as stored in a ``state`` record: the Overcooked-AI dict with ids + next_id."""
    d = state_to_dict(state, layout, include_ids=True)
    d["next_id"] = state.next_id
    return d


def state_from_json(d: Mapping[str, Any], layout: Layout) -> GameState:
    """Restore a state stored by :func:`state_to_json`, object ids and ``next_id`` included."""
    state = state_from_dict(d, layout)
    state.next_id = int(d["next_id"])
    return state


def event_to_json(e: Event) -> list[Any]:
    """``[kind, agent, object_id, [x, y], other_id, sparse, shaped]``."""
    return [e.kind, e.agent, e.object_id, list(e.position), e.other_id, e.sparse, e.shaped]


def event_from_json(v: Sequence[Any]) -> Event:
    """The :class:`Event` stored by :func:`event_to_json`."""
    kind, agent, oid, (x, y), other, sparse, shaped = v
    return Event(kind, agent, oid, (x, y), other, sparse, shaped)


# -- writing ---------------------------------------------------------------------------------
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
        first = _dumps(header, "header") + self._state_line(initial_state)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        mode = "wb" if overwrite else "xb"
        if compress is None:
            compress = self.path.suffix == ".gz"
        try:
            self._raw = open(self.path, mode)
            self._file = self._raw
            if compress:
                self._file = gzip.GzipFile(filename="", mode="wb", fileobj=self._raw, mtime=0)
        except FileExistsError:
            raise DataError("episode file exists already; choose another path or pass "
                            "overwrite=True", self.path) from None
        except OSError as e:
            raise DataError(f"cannot write: {e.strerror}", self.path) from None
        self._file.write(first)
        self._file.flush()
        self._last_state = initial_state
        self._last_snapshot = 0

    def _state_line(self, state: GameState) -> bytes:
        record = {"type": "state", "t": self.t, "state": state_to_json(state, self.layout)}
        return _dumps(record, "state")

    def _write(self, data: bytes) -> None:
        if self._file.closed:
            raise DataError("the episode file is closed", self.path)
        self._file.write(data)

    def tick(self, actions: Sequence[int], events: Sequence[Event], state: GameState) -> None:
        """Record one tick: the joint action, its events, and the state after it."""
        if self.ended:
            raise DataError(f"tick after the end record (t={self.t})", self.path)
        record = {
            "type": "tick",
            "t": self.t,
            "actions": list(check_joint_action(self.layout, actions)),
            "events": [event_to_json(e) for e in events],
        }
        self._write(_dumps(record, "tick"))
        self.score += sum(e.sparse for e in events)
        self.t += 1
        self._last_state = state
        if self.t - self._last_snapshot >= self.snapshot_every:
            self._write(self._state_line(state))
            self._last_snapshot = self.t
            self._file.flush()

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
            record["meta"] = dict(meta)
        self._write(_dumps(record, "sa"))
        self._file.flush()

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
        if self._last_snapshot != self.t:
            self._write(self._state_line(self._last_state))
            self._last_snapshot = self.t
        score = self.score if score is None else score
        self._write(_dumps({"type": "end", "t": self.t, "score": score, "reason": reason}, "end"))
        self._file.flush()
        self.ended = True

    def close(self, reason: str | None = None, score: float | None = None) -> None:
        """Write the end record unless written already (see :meth:`end`), then close."""
        if self._file.closed:
            return
        try:
            self.end(reason, score)
        finally:
            self._file.close()
            self._raw.close()

    def __enter__(self) -> EpisodeWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close("interrupted" if exc_type is not None else None)


# -- reading ---------------------------------------------------------------------------------
@dataclass(eq=False)
class Episode:
    """One recorded participant-round, as read by :func:`read_episode`.

    ``actions``: int8 array ``(ticks, agents)``; ``events[t]``: the events of tick ``t``;
    ``state_dicts[t]``: the stored snapshot after ``t`` ticks; ``sa``: the SA answers in file
    order; ``end``: the end record (None when the file is truncated); ``truncated``: whether
    the file was cut off (no end record, a cut last line or gzip stream); ``problems``: warnings.
    """

    path: Path
    header: dict[str, Any]
    actions: np.ndarray
    events: list[list[Event]]
    state_dicts: dict[int, dict[str, Any]]
    sa: list[SARecord]
    end: dict[str, Any] | None
    truncated: bool = False
    problems: list[Problem] = field(default_factory=list)
    _lines: dict[tuple[str, int], int] = field(default_factory=dict, repr=False)
    _layout: Layout | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        return (f"Episode({str(self.path)!r}, participant={self.participant!r}, "
                f"layout={self.layout_name!r}, ticks={self.n_ticks}, sa={len(self.sa)}, "
                f"truncated={self.truncated})")

    @property
    def participant(self) -> str:
        return self.header["participant"]

    @property
    def layout_name(self) -> str:
        return self.header["layout"]

    @property
    def n_ticks(self) -> int:
        """Ticks recorded."""
        return len(self.actions)

    @property
    def score(self) -> float:
        """The end record's score, or the recorded sparse rewards of a truncated file."""
        if self.end is not None:
            return self.end["score"]
        return sum(e.sparse for tick in self.events for e in tick)

    @property
    def layout(self) -> Layout:
        """The layout, rebuilt from the header (or the one given to :func:`read_episode`)."""
        if self._layout is None:
            try:
                self._layout = layout_from_json(self.layout_name, self.header["layout_settings"])
            except (TypeError, ValueError) as e:
                raise DataError(f"cannot rebuild the layout: {e}; pass layout= to read_episode",
                                self.path, 1) from None
        return self._layout

    @cached_property
    def states(self) -> dict[int, GameState]:
        """The stored snapshots as states, by tick."""
        out = {}
        layout = self.layout
        for t, d in self.state_dicts.items():
            try:
                out[t] = state_from_json(d, layout)
            except (StateError, KeyError, TypeError, ValueError) as e:
                raise DataError(f"state at t={t} does not fit layout {self.layout_name!r}: {e}",
                                self.path, self._lines.get(("state", t))) from None
        return out

    def state_at(self, t: int) -> GameState:
        """The state after ``t`` ticks: the nearest earlier snapshot, replayed forward."""
        if not 0 <= t <= self.n_ticks:
            raise DataError(f"tick {t} is out of range; this episode has ticks 0..{self.n_ticks}",
                            self.path)
        ticks = sorted(self.state_dicts)
        start = ticks[bisect.bisect_right(ticks, t) - 1]
        state = self.states[start].copy()
        for k, a in enumerate(self.actions[start:t].tolist(), start):
            state, _ = self._step(k, state, a)
        return state

    def _step(self, t: int, state: GameState, actions: list[int]) -> tuple[GameState, list]:
        try:
            return step(self.layout, state, actions)
        except OvercookedPOError as e:
            raise DataError(f"tick {t} cannot be replayed: {e}", self.path,
                            self._lines.get(("tick", t))) from None

    def replay(self) -> Iterator[tuple[int, GameState, list[Event]]]:
        """Yield ``(t, state after t ticks, events of tick t - 1)`` for t = 0..n_ticks, by
        replaying every action through the engine from the first snapshot (events ``[]`` at
        t = 0)."""
        state = self.states[0].copy()
        yield 0, state, []
        for t, a in enumerate(self.actions.tolist()):
            state, events = self._step(t, state, a)
            yield t + 1, state, events

    def verify(self) -> list[Problem]:
        """Replay the whole episode; a problem for every stored state or event list that the
        replay does not reproduce exactly, and for a score that differs from the events'."""
        problems = []
        file = str(self.path)
        score = 0
        for t, state, events in self.replay():
            if t > 0:
                score += sum(e.sparse for e in events)
                if events != self.events[t - 1]:
                    problems.append(Problem(
                        file, self._lines.get(("tick", t - 1)),
                        f"events of tick {t - 1} differ from the replay: stored "
                        f"{self.events[t - 1]}, replayed {events}"))
            stored = self.states.get(t)
            if stored is not None and stored != state:
                problems.append(Problem(
                    file, self._lines.get(("state", t)),
                    f"state at t={t} differs from the replay: {_difference(stored, state)}"))
        if self.end is not None and abs(self.end["score"] - score) > 1e-9:
            problems.append(Problem(file, self._lines.get(("end", 0)),
                                    f"end score {self.end['score']} differs from the "
                                    f"replayed sparse reward {score}"))
        return problems


def _difference(stored: GameState, replayed: GameState) -> str:
    for what in ("timestep", "next_id", "players"):
        a, b = getattr(stored, what), getattr(replayed, what)
        if a != b:
            return f"{what}: stored {a!r}, replayed {b!r}"
    return f"objects: stored {stored.objects!r}, replayed {replayed.objects!r}"


def read_episode(path: str | os.PathLike, layout: Layout | None = None) -> Episode:
    """Read an episode file (plain or gzip JSON Lines).

    ``layout`` replaces the layout rebuilt from the header (for a layout that is not
    built in). Raises :class:`DataError` naming the file and line for a file that cannot be
    used; a truncated file loads with warnings in ``Episode.problems``.
    """
    episode, _ = _parse(Path(path), collect=False)
    episode._layout = layout
    return episode


def _read_lines(path: Path) -> tuple[list[bytes], bool, bool]:
    """The file's lines, whether the last one lacks its newline, whether a gzip stream ends
    early."""
    if not path.exists():
        raise DataError("no such episode file", path)
    if not path.is_file():
        raise DataError("not a file", path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise DataError(f"cannot read: {e.strerror}", path) from None
    complete = True
    if raw[:2] == b"\x1f\x8b":
        raw, complete = _gunzip(raw, path)
    elif path.suffix == ".gz":
        raise DataError("not a gzip file, although its name ends with .gz", path)
    lines = raw.split(b"\n")
    cut = lines[-1] != b""
    if not cut:
        lines.pop()
    return lines, cut, not complete


def _gunzip(raw: bytes, path: Path) -> tuple[bytes, bool]:
    out = []
    while raw:
        d = zlib.decompressobj(wbits=31)
        try:
            out.append(d.decompress(raw))
        except zlib.error as e:
            raise DataError(f"corrupt gzip data: {e}", path) from None
        if not d.eof:
            return b"".join(out), False
        raw = d.unused_data.lstrip(b"\x00")
    return b"".join(out), True


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_str_map(v: Any) -> bool:
    return isinstance(v, dict) and all(isinstance(x, str) for x in v.values())


_HEADER_FIELDS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "participant": (lambda v: isinstance(v, str), "a string"),
    "layout": (lambda v: isinstance(v, str), "a layout name"),
    "layout_settings": (lambda v: isinstance(v, dict), "an object"),
    "seed": (lambda v: v is None or _is_int(v), "an integer or null"),
    "views": (_is_str_map, "an object of view specs"),
    "agents": (_is_str_map, "an object of policy names"),
    "fps": (lambda v: _is_int(v) and v > 0, "a positive integer"),
    "snapshot_every": (lambda v: _is_int(v) and v > 0, "a positive integer (ticks)"),
    "created": (lambda v: isinstance(v, str), "an ISO 8601 time"),
    "meta": (lambda v: isinstance(v, dict), "an object"),
}


def _check_header(rec: dict[str, Any]) -> str | None:
    if rec.get("format") != FORMAT:
        return (f"not an {FORMAT} file: the header's format is {rec.get('format')!r}, "
                f"expected {FORMAT!r}")
    version = rec.get("version")
    if version not in SUPPORTED_VERSIONS:
        supported = ", ".join(str(v) for v in SUPPORTED_VERSIONS)
        return (f"format version {version!r} is not supported; this version of overcooked_po "
                f"reads version {supported}")
    for key, (ok, what) in _HEADER_FIELDS.items():
        if key not in rec:
            return f"header has no {key!r}"
        if not ok(rec[key]):
            return f"header {key!r} is {rec[key]!r}, expected {what}"
    return None


def _check_event(v: Any) -> bool:
    return (
        isinstance(v, list) and len(v) == 7 and v[0] in EVENT_KINDS
        and (v[1] is None or _is_int(v[1])) and _is_int(v[2])
        and isinstance(v[3], list) and len(v[3]) == 2 and all(_is_int(c) for c in v[3])
        and (v[4] is None or _is_int(v[4])) and _is_num(v[5]) and _is_num(v[6])
    )


def _check_body(rec: dict[str, Any], n_agents: int | None) -> str | None:
    kind = rec["type"]
    t = rec.get("t")
    if not _is_int(t) or t < 0:
        return f"{kind} record: 't' is {t!r}, expected a tick index >= 0"
    if kind == "tick":
        actions = rec.get("actions")
        if not isinstance(actions, list) or not all(
                _is_int(a) and 0 <= a < N_ACTIONS for a in actions) or not actions:
            return f"tick {t}: actions {actions!r} must be a list of action indices 0..5"
        if n_agents is not None and len(actions) != n_agents:
            return f"tick {t}: {len(actions)} actions, expected {n_agents} (one per agent)"
        events = rec.get("events")
        if not isinstance(events, list):
            return f"tick {t}: events {events!r} must be a list"
        for e in events:
            if not _check_event(e):
                return (f"tick {t}: event {e!r} is not [kind, agent, object_id, [x, y], "
                        f"other_id, sparse, shaped] with kind one of {EVENT_KINDS}")
    elif kind == "state":
        state = rec.get("state")
        if not isinstance(state, dict) or not isinstance(state.get("players"), list) \
                or not _is_int(state.get("next_id")):
            return f"state at t={t}: 'state' must be a state dict with 'players' and 'next_id'"
    elif kind == "sa":
        return _check_sa(rec, n_agents)
    elif kind == "end":
        if not _is_num(rec.get("score")):
            return f"end record: score {rec.get('score')!r} is not a number"
        if rec.get("reason") not in END_REASONS:
            return f"end record: reason {rec.get('reason')!r} is not one of {END_REASONS}"
    return None


_SA_KEYS = ("question", "variant", "options", "answer", "response_time_s", "respondent")


def _check_sa(rec: dict[str, Any], n_agents: int | None) -> str | None:
    t = rec["t"]
    missing = [k for k in _SA_KEYS if k not in rec]
    if missing:
        return f"SA record at t={t} has no {', '.join(map(repr, missing))}"
    if not isinstance(rec.get("question"), str):
        return f"SA record at t={t}: question {rec.get('question')!r} is not a question id"
    if rec.get("variant") is not None and not isinstance(rec["variant"], str):
        return f"SA record at t={t}: variant {rec['variant']!r} is not a string or null"
    options = rec.get("options")
    if not isinstance(options, list) or not all(isinstance(o, str) for o in options):
        return f"SA record at t={t}: options {options!r} must be a list of strings"
    if rec["answer"] is not None and rec["answer"] not in options:
        return f"SA record at t={t}: answer {rec.get('answer')!r} is not one of {options} or null"
    rt = rec.get("response_time_s")
    if rt is not None and not (_is_num(rt) and rt >= 0):
        return f"SA record at t={t}: response_time_s {rt!r} must be seconds >= 0 or null"
    who = rec.get("respondent")
    if not _is_int(who) or who < 0 or (n_agents is not None and who >= n_agents):
        return f"SA record at t={t}: respondent {who!r} is not an agent index"
    if not isinstance(rec.get("meta", {}), dict):
        return f"SA record at t={t}: meta must be an object"
    return None


def _parse(
    path: Path,
    collect: bool,
    check: Callable[[dict[str, Any]], str | None] | None = None,
) -> tuple[Episode | None, list[Problem]]:
    """Read a file. ``collect=False``: raise at the first error; ``True``: list every problem
    (and return no episode if there were errors). ``check`` is an extra per-record check."""
    file = str(path)
    lines, cut, gzip_cut = _read_lines(path)
    problems: list[Problem] = []
    errors = 0
    truncated = gzip_cut

    def report(line: int | None, message: str, severity: str = "error") -> None:
        nonlocal errors
        if severity == "error":
            if not collect:
                raise DataError(message, path, line)
            errors += 1
        problems.append(Problem(file, line, message, severity))

    if gzip_cut:
        report(None, "the gzip stream ends early (file truncated)", "warning")

    header = None
    actions: list[list[int]] = []
    events: list[list[Event]] = []
    state_dicts: dict[int, dict[str, Any]] = {}
    sa: list[SARecord] = []
    end = None
    where: dict[tuple[str, int], int] = {}
    n_agents = None
    n = 0  # the tick the next tick record should have
    last_snapshot = 0
    resync = False
    for lineno, raw in enumerate(lines, 1):
        if not raw.strip():
            continue
        try:
            rec = json.loads(raw)
        except ValueError as e:
            if cut and lineno == len(lines):
                report(lineno, "the last line is cut off (file truncated)", "warning")
                truncated = True
                break
            detail = f"{e.msg} at column {e.colno}" if isinstance(e, json.JSONDecodeError) \
                else str(e)
            report(lineno, f"invalid JSON ({detail})")
            resync = True
            continue
        kind = rec.get("type") if isinstance(rec, dict) else None
        if kind not in RECORD_TYPES:
            report(lineno, f"not an episode record: expected an object whose 'type' is one of "
                           f"{RECORD_TYPES}, got {raw[:60].decode(errors='replace')!r}")
            if header is None:
                break
            resync = True
            continue
        if header is None:
            if kind != "header":
                report(lineno, f"missing header: the file starts with a {kind!r} record, not a "
                               "header")
                break
            message = _check_header(rec) or (check(rec) if check else None)
            if message:
                report(lineno, message)
                break
            header = rec
            where["header", 0] = lineno
            n_agents = len(rec["agents"]) or None
            continue
        message = ("a second header" if kind == "header" else _check_body(rec, n_agents)) \
            or (check(rec) if check else None)
        if message:
            report(lineno, message)
            resync = True
            continue
        t = rec["t"]
        if end is not None and kind != "sa":
            report(lineno, f"a {kind} record after the end record")
            continue
        if resync and kind in ("tick", "state"):
            n = t
            resync = False
        if kind == "tick":
            if t != n:
                report(lineno, f"tick {t} out of order: expected tick {n}")
            if t - last_snapshot > header["snapshot_every"]:
                report(lineno, f"no state snapshot in the {t - last_snapshot} ticks before tick "
                               f"{t} (snapshot_every={header['snapshot_every']})", "warning")
                last_snapshot = t
            n = t + 1
            n_agents = len(rec["actions"])
            actions.append(rec["actions"])
            events.append([event_from_json(e) for e in rec["events"]])
            where["tick", t] = lineno
        elif kind == "state":
            if t != n:
                report(lineno, f"state at t={t} out of order: {n} ticks recorded so far")
            elif t in state_dicts:
                report(lineno, f"a second state record at t={t}")
            state_dicts[t] = rec["state"]
            where["state", t] = lineno
            last_snapshot = t
        elif kind == "sa":
            if t > n:
                report(lineno, f"SA record at t={t} refers to a tick not recorded yet ({n} "
                               "ticks so far)")
            sa.append(SARecord(t, rec["question"], rec["variant"], tuple(rec["options"]),
                               rec["answer"], rec["response_time_s"], rec["respondent"],
                               rec.get("meta", {})))
        else:
            if t != n:
                report(lineno, f"end record says t={t}, but {n} ticks are recorded")
            end = rec
            where["end", 0] = lineno
    if header is None:
        if not errors:
            report(None, "empty file: no header")
        return None, problems
    if 0 not in state_dicts:
        report(None, "no state snapshot at t=0")
    elif end is None:
        report(None, f"no end record: the episode stops after {len(actions)} ticks "
                     "(file truncated)", "warning")
        truncated = True
    if errors:
        return None, problems
    width = n_agents or len(header["agents"])
    array = np.array(actions, dtype=np.int8).reshape(len(actions), width)
    episode = Episode(path, header, array, events, state_dicts, sa, end, truncated, problems,
                      where)
    return episode, problems


__all__ = [
    "DataError",
    "END_REASONS",
    "EPISODE_SUFFIXES",
    "Episode",
    "EpisodeWriter",
    "FORMAT",
    "Problem",
    "SARecord",
    "SUPPORTED_VERSIONS",
    "VERSION",
    "event_from_json",
    "event_to_json",
    "layout_from_json",
    "layout_to_json",
    "read_episode",
    "state_from_json",
    "state_to_json",
]
