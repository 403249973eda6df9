"""One participant-round, without the network: the kitchen, the robot (A0), the participant's
key queue (A1), the SAGAT pauses and the recording. The server calls :meth:`GameRound.step`
at ``tick_hz`` and feeds it the browser's messages; times are ticks unless named ``_s``.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from .. import layouts
from ..core.rules import Event, deliverable_soups, step
from ..envs.encoding import GridEncoder
from ..sa import Query, Schedule
from ..visibility import observe, observer_mask
from .config import StageConfig, StudyConfig
from .protocol import KEYS, ProtocolError, blank_frame, frame_json, kitchen_json
from .recorder import RoundRecorder

STAY = 4
#: Most key presses waiting to be applied; more are dropped.
MAX_QUEUED_KEYS = 10
#: Most option clicks kept per question.
MAX_CLICKS = 200


#: Options of an attention check: the participant is told which one to choose.
ATTENTION_OPTIONS = ("Onion", "Tomato", "Dish", "Soup", "Nothing")


class AttentionCheck:
    """A question that only checks attention ("choose X"); its answer goes to the database,
    not to the episode file (it is not a SAGAT question)."""

    question_id = "attention_check"
    variant = None

    def __init__(self, rng: np.random.Generator) -> None:
        self.options = tuple(rng.permutation(ATTENTION_OPTIONS).tolist())
        self.answer = str(rng.choice(self.options))
        self.text = f"Attention check: please choose \u201c{self.answer}\u201d."


def round_seeds(seed: int) -> tuple[int, int, int]:
    """``(human, robot, schedule)`` seeds of a round, split from its seed as the simulated
    study splits them (the human seed is unused by a real participant)."""
    return tuple(int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(3))


def assist_options(stage: StageConfig) -> dict[str, Any]:
    """The keyword settings of the robot ``astar-assist`` a stage asks for: telling, helping
    and its message budget (messages per minute)."""
    return {"telling": stage.robot_telling, "helping": stage.robot_helping,
            "budget_per_min": stage.robot_messages_per_min}


def stage_layout(config: StudyConfig, stage: StageConfig):
    """The stage's kitchen, its horizon set to the stage's seconds of play."""
    hz = config.tick_hz
    return layouts.load(stage.kitchen).replace(horizon=int(round(stage.seconds * hz)), fps=hz)


#: Seconds the robot's speech bubble stays on the participant's screen (a message of at most
#: 8 words is read in about two).
BUBBLE_S = 3.0

class GameRound:
    """A participant-round being played; ``now`` arguments are ``time.monotonic()`` seconds."""

    def __init__(self, config: StudyConfig, stage_index: int, participant: str,
                 episodes: Path, seed: int, *, condition: str | None = None, row: int = 0,
                 test: bool = False, resume: dict[str, Any] | None = None) -> None:
        """A new round, or with ``resume`` (what marks the interruption in the file's header)
        the round whose running file a crash or a stop left: its state, score, robot and SAGAT
        progress restored from the last recorded tick."""
        from ..policies import make_policy

        self.config = config
        self.stage_index = stage_index
        self.condition = condition
        self.stage = stage = config.stage(stage_index, condition, row)
        self.participant = participant
        self.seed = seed
        self.layout = layout = stage_layout(config, stage)
        _, robot_seed, schedule_seed = round_seeds(seed)
        if stage.robot == "astar":
            self.robot = make_policy("astar", act_every=stage.robot_act_every, plan_on="truth",
                                     view=stage.robot_view, seed=robot_seed)
            robot_meta: dict[str, Any] = {"name": "astar", "act_every": stage.robot_act_every,
                                          "plan_on": "truth"}
            self._encoder = None
        elif stage.robot == "astar-assist":  # the A* robot that tells and helps
            self.robot = make_policy("astar-assist", act_every=stage.robot_act_every,
                                     plan_on="belief", view=stage.robot_view, seed=robot_seed,
                                     **assist_options(stage))
            robot_meta = {"name": "astar-assist", "act_every": stage.robot_act_every,
                          "plan_on": "belief", "telling": self.robot.telling,
                          "helping": self.robot.helping,
                          "budget_per_min": self.robot.budget_per_min,
                          "bubble_s": BUBBLE_S}
            self._encoder = None
        else:
            self.robot = make_policy(stage.robot)
            self.robot.reset(robot_seed)
            robot_meta = {"name": stage.robot, "act_every": stage.robot_act_every}
            self._encoder = GridEncoder(layout, layout.horizon)
        self.schedule = None
        if stage.questions:
            self.schedule = Schedule.for_layout(layout, every_s=config.sagat_interval_s,
                                                n_questions=config.sagat_questions,
                                                seed=schedule_seed)
        self.state = layout.initial_state()
        #: What the robot said and not yet recorded, and the speech bubble shown: ``(text,
        #: tick said)``.
        self._said: list[tuple[int, str, tuple]] = []
        self.bubble: tuple[str, int] | None = None
        self._replaying = False
        self.events: list[Event] = []
        self.score: float = 0
        self.keys: deque[int] = deque()
        self.dropped_keys = 0
        self.ended: str | None = None
        self._asked: set[int] = set()
        self._queries: list[Query] = []
        self._q = 0
        self._shown_at: float | None = None
        self._clicks: list[dict[str, Any]] = []
        self.resumed_at_tick: int | None = None
        self._timer_restarted = False
        #: Attention checks answered in this round (by this process), oldest first.
        self.attention: list[dict[str, Any]] = []
        self.paused_s = 0.0
        self._pause_started = 0.0
        meta = {
            "server": "overcooked_po.study",
            "version": _version(),
            "stage": stage.name,
            "stage_index": stage_index,
            "graded": stage.graded,
            "robot": robot_meta,
            "sagat": {"every_s": config.sagat_interval_s, "n_questions": config.sagat_questions,
                      "seed": schedule_seed, "enabled": stage.questions,
                      "min_answer_s": config.min_answer_s},
            "tick_hz": config.tick_hz,
            "condition": condition,
            "latin_square_row": row,
            "test": test,
            "sagat_display": stage.sagat_display,
        }
        if resume is not None:
            self.recorder, episode = RoundRecorder.resume(episodes, participant, layout.name,
                                                          resume)
            self._restore(episode)
            return
        self.recorder = RoundRecorder(
            episodes, layout, self.state, participant=participant, seed=seed,
            views={"agent_0": stage.robot_view, "agent_1": stage.participant_view},
            agents={"agent_0": stage.robot, "agent_1": "participant"}, meta=meta,
            flush_every=config.tick_hz)

    def _restore(self, episode: Any) -> None:
        """Replay the recorded ticks: the robot sees what it saw (its plans and random draws
        come back as they were; each of its recorded actions is checked), the state and score
        are those after the last tick, and SAGAT pauses already held are not asked again (a
        pause cut off mid-way goes on with its first unanswered question)."""
        from ..data import DataError

        n = episode.n_ticks
        state, events = None, []
        self._replaying = True  # what the robot says again is in the file already
        for t, state, events in episode.replay():
            if t == n:
                break
            a = self._robot_action(state, events)
            if a != int(episode.actions[t, 0]):
                raise DataError(f"the robot does not replay: tick {t} recorded action "
                                f"{int(episode.actions[t, 0])}, replayed {a}", episode.path)
        self._replaying = False
        self.state, self.events = state, events
        self.score = episode.score
        self.resumed_at_tick = n
        if self.schedule is None:
            return
        answered: dict[int, int] = {}
        for s in episode.sa:
            answered[s.t] = answered.get(s.t, 0) + 1
        self._asked = {t for t in range(n) if self.schedule.is_pause(t)}
        if self.schedule.is_pause(n) and answered.get(n):
            self._asked.add(n)
            queries = list(dict.fromkeys(self.schedule.queries_at(n)))
            if answered[n] < len(queries):
                self._queries, self._q = queries, answered[n]

    # -- what the browser is told ------------------------------------------------------------
    @property
    def time_left_s(self) -> float:
        return (self.layout.horizon - self.state.timestep) / self.config.tick_hz

    def round_message(self) -> dict[str, Any]:
        return {"type": "round", "stage_index": self.stage_index, "stage": self.stage.public(),
                "kitchen": kitchen_json(self.layout), "agent_index": 1}

    def frame(self) -> dict[str, Any]:
        """The participant's frame now: during a pause nothing (``sagat_display`` blank) or
        the kitchen and chefs without items (faded)."""
        if self.in_pause and self.stage.sagat_display == "blank":
            return blank_frame(self.state.timestep)
        p = self.state.players[1]
        mask = observer_mask(self.layout, self.stage.participant_view, p.position,
                             p.orientation)
        frame = frame_json(self.state, mask, self.score, self.time_left_s, paused=self.in_pause)
        if self.bubble is not None and not self.in_pause:
            text, said = self.bubble
            if self.state.timestep - said < BUBBLE_S * self.config.tick_hz:
                frame["robot_says"] = text
        return frame

    # -- keys -------------------------------------------------------------------------------
    def push_key(self, key: str) -> bool:
        """Queue a key press; False (and counted in ``dropped_keys``) when the queue is full."""
        if len(self.keys) >= MAX_QUEUED_KEYS:
            self.dropped_keys += 1
            return False
        self.keys.append(KEYS[key])
        return True

    # -- SAGAT ------------------------------------------------------------------------------
    @property
    def in_pause(self) -> bool:
        return bool(self._queries)

    def pause_due(self) -> bool:
        """Whether the next tick starts with a SAGAT pause not yet held."""
        t = self.state.timestep
        return (self.schedule is not None and t not in self._asked
                and self.schedule.is_pause(t) and self.ended is None)

    def start_pause(self, now: float) -> dict[str, Any]:
        """Start the pause due now; returns the first ``sa`` message."""
        t = self.state.timestep
        self._asked.add(t)
        self._queries = []
        for q in self.schedule.queries_at(t):
            if q not in self._queries:  # the study's draw can repeat a question in a pause
                self._queries.append(q)
        if len(self._asked) <= self.config.attention_checks:
            rng = np.random.default_rng([self.seed, t])
            self._queries.append(AttentionCheck(rng))
        self._q = 0
        self._pause_started = now
        self.keys.clear()
        return self._show(now)

    def _show(self, now: float) -> dict[str, Any]:
        self._shown_at = now
        self._clicks = []
        self._timer_restarted = False
        return self.question_message(now)

    def question_message(self, now: float) -> dict[str, Any]:
        """The ``sa`` message of the question being asked: ``shown_s`` seconds since it was
        first shown, ``clicks`` so far (a reloaded page picks up where it was)."""
        q = self._queries[self._q]
        return {"type": "sa", "question_index": self._q, "count": len(self._queries),
                "question": {"id": q.question_id, "variant": q.variant, "text": q.text,
                             "options": list(q.options)},
                "min_answer_s": self.config.min_answer_s,
                "shown_s": round(now - self._shown_at, 3),
                "clicks": [c["option"] for c in self._clicks]}

    def _check_answer(self, index: int, option: str) -> Query:
        if not self.in_pause:
            raise ProtocolError("no question is being asked")
        if index != self._q:
            raise ProtocolError(f"question_index {index} is not the question being asked "
                                f"({self._q})")
        q = self._queries[self._q]
        if option not in q.options:
            raise ProtocolError(f"option {option[:60]!r} is not an option of this question")
        return q

    def select(self, index: int, option: str, t_ms: float, now: float) -> None:
        """A click on an option (kept for the record)."""
        self._check_answer(index, option)
        if len(self._clicks) < MAX_CLICKS:
            self._clicks.append({"option": option, "t_ms": t_ms,
                                 "server_ms": round((now - self._shown_at) * 1000, 1)})

    def submit(self, index: int, option: str, t_ms: float, now: float
               ) -> dict[str, Any] | None:
        """Submit an answer: recorded at once; returns the next question's message, or None
        when the pause is over (the round then goes on)."""
        q = self._check_answer(index, option)
        waited = now - self._shown_at
        if waited < self.config.min_answer_s:
            raise ProtocolError(f"submitted after {waited:.2f} s; answers are accepted after "
                                f"{self.config.min_answer_s} s")
        meta = {"question_index": index, "stage": self.stage.name, "clicks": self._clicks,
                "submit_t_ms": t_ms, "response_time_ms": round(waited * 1000, 1),
                "text": q.text}
        if self._timer_restarted:
            meta["timer_restarted_by_server_restart"] = True
        if isinstance(q, AttentionCheck):
            self.attention.append({"tick": self.state.timestep, "asked": q.answer,
                                   "chosen": option, "passed": option == q.answer,
                                   "response_time_s": round(waited, 4)})
        else:
            self.recorder.sa(self.state.timestep, q.question_id, q.variant, list(q.options),
                             option, round(waited, 4), meta)
        self._q += 1
        if self._q < len(self._queries):
            return self._show(now)
        self._queries = []
        self.paused_s += now - self._pause_started
        return None

    def reshow(self, now: float) -> dict[str, Any]:
        """The question being asked, shown again after a reconnection: its response time
        still counts from its first display and its clicks are kept. A question cut off by a
        server restart starts its time at this display (its record says so)."""
        if self._shown_at is None:
            self._pause_started = now
            self._shown_at = now
            self._clicks = []
            self._timer_restarted = True
        return self.question_message(now)

    # -- ticks ------------------------------------------------------------------------------
    def step(self) -> str | None:
        """Play one tick: the next queued key (else STAY) for A1, the robot for A0. Returns
        the end reason when the round is over (``horizon`` or ``no_more_soup``)."""
        layout, state = self.layout, self.state
        human = self.keys.popleft() if self.keys else STAY
        joint = (self._robot_action(state, self.events), human)
        self.state, self.events = step(layout, state, joint)
        self.recorder.tick(joint, self.events, self.state)
        for t, text, about in self._said:  # said during this tick, delivered after it
            self.recorder.message(t, text, about)
        self._said = []
        self.score += sum(e.sparse for e in self.events)
        if self.state.timestep >= layout.horizon:
            self.ended = "horizon"
        elif deliverable_soups(layout, self.state) == 0:
            self.ended = "no_more_soup"
        return self.ended

    def _robot_action(self, state: Any, events: list[Event]) -> int:
        """A0's action in ``state`` (``events``: those of the tick before)."""
        layout = self.layout
        info: dict[str, Any] = {"layout": layout, "state": state, "agent_index": 0,
                                "events": events}
        if self._encoder is None and self.stage.robot == "astar":
            return int(self.robot.act(None, info))
        seen = observe(layout, state, 0, self.stage.robot_view)
        info.update(symbolic=seen, visible_mask=seen.mask)
        if self._encoder is None:  # astar-assist: it decides on its own ticks and may speak
            a = int(self.robot.act(None, info))
            for text, about in self.robot.pop_messages():
                if not self._replaying:
                    self._said.append((state.timestep, text, about))
                    self.bubble = (text, state.timestep)
            return a
        robot = int(self.robot.act(self._encoder.encode(seen, 0), info))
        return STAY if state.timestep % self.stage.robot_act_every else robot

    def finish(self, reason: str | None = None) -> Path:
        """Close the recording (``reason`` defaults to how the round ended, else
        ``interrupted``) and return the finished file."""
        return self.recorder.finish(reason or self.ended or "interrupted")


def warm_up(config: StudyConfig) -> None:
    """Load the robot policies and build the per-kitchen tables of every stage once, so that
    the first round of a participant does not hold up the others' game loops."""
    from ..policies import make_policy

    for stage in config.stages:
        layout = stage_layout(config, stage)
        state = layout.initial_state()
        p = state.players[1]
        observer_mask(layout, stage.participant_view, p.position, p.orientation)
        if stage.robot == "astar":
            robot = make_policy("astar", act_every=stage.robot_act_every, plan_on="truth",
                                view=stage.robot_view, seed=0)
            robot.act(None, {"layout": layout, "state": state, "agent_index": 0,
                             "events": []})
        elif stage.robot == "astar-assist":
            robot = make_policy("astar-assist", view=stage.robot_view, seed=0,
                                **assist_options(stage))
            robot.act(None, {"layout": layout, "state": state, "agent_index": 0, "events": [],
                             "symbolic": observe(layout, state, 0, stage.robot_view)})
        else:
            make_policy(stage.robot)


def _version() -> str:
    from .. import __version__

    return __version__
