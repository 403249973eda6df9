"""The study configuration: a TOML file (or the paper's protocol, docs/rules.md#study-protocol)
read into a :class:`StudyConfig`.

Top-level keys: ``consent_text``, ``sagat_interval_s`` (seconds of play between pauses),
``sagat_questions`` (questions per pause), ``min_answer_s`` (seconds before Submit works),
``reconnect_grace_s`` (seconds a lost connection may take to resume), ``tick_hz`` (ticks per
second), and a ``[[stages]]`` table per round with ``name``, ``kitchen``, ``seconds``,
``questions``, ``graded``, ``participant_view``, ``robot``, ``robot_view`` and
``robot_act_every`` (ticks). Every key is checked when the file loads; a bad one raises
:class:`ConfigError` naming the file, the key and what would be valid. ``robot =
"astar-assist"`` plays the robot that corrects the participant's false beliefs
(:mod:`agents.assist`): it speaks in a bubble by the robot for a few seconds, and each message
is recorded in the episode file with its tick. Its means are set per stage (or condition) by
``robot_telling`` and ``robot_helping`` (true or false) and ``robot_messages_per_min`` (its
message budget), keys that only an ``astar-assist`` stage takes.
"""

from __future__ import annotations

import os
import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from ..core.errors import OvercookedPOError

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - Python 3.10
    pass

DEFAULT_CONSENT = (
    "You are invited to take part in a research study on how people and robots work together. "
    "You will play a cooking game with a robot teammate for about ten minutes; the game stops "
    "now and then to ask what you know about the kitchen. Your moves and answers are recorded "
    "under the participant id you gave, with no other personal data. Taking part is voluntary "
    "and you may stop at any time by closing the page."
)
#: Most stages a study may have, and the longest round and text accepted.
MAX_STAGES = 50
MAX_SECONDS = 3600
MAX_TEXT = 20_000


class ConfigError(OvercookedPOError):
    """A study configuration that cannot be used; names the file and key."""


@dataclass(frozen=True)
class StageConfig:
    """One round of the study: ``seconds`` of play on ``kitchen``; ``robot_act_every`` in
    ticks."""

    name: str
    kitchen: str
    seconds: float
    questions: bool = True
    graded: bool = True
    participant_view: str = "D4"
    robot: str = "astar"
    robot_view: str = "O9"
    robot_act_every: int = 5
    sagat_display: str = "blank"
    robot_telling: bool = True
    robot_helping: bool = True
    robot_messages_per_min: float = 4.0

    def public(self) -> dict[str, Any]:
        """What the client is told about the stage."""
        return {"name": self.name, "kitchen": self.kitchen, "seconds": self.seconds,
                "questions": self.questions, "graded": self.graded,
                "participant_view": self.participant_view, "sagat_display": self.sagat_display}


@dataclass(frozen=True)
class QuizQuestion:
    """One comprehension question shown after the instructions: every one must be answered
    with its ``answer`` (one of ``options``) before the first round."""

    question: str
    options: tuple[str, ...]
    answer: str


@dataclass(frozen=True)
class ConditionConfig:
    """One between-participants condition: stage settings it changes in every stage
    (``settings``), and the order of the graded stages' kitchens: ``kitchen_order`` a list of
    kitchens, ``"latin_square"`` (rotated per participant) or None (as the stages say)."""

    name: str
    settings: tuple[tuple[str, Any], ...] = ()
    kitchen_order: tuple[str, ...] | str | None = None


@dataclass(frozen=True)
class StudyConfig:
    """The whole study; times in seconds unless named ``_ticks``."""

    stages: tuple[StageConfig, ...]
    consent_text: str = DEFAULT_CONSENT
    sagat_interval_s: float = 30
    sagat_questions: int = 2
    min_answer_s: float = 5
    reconnect_grace_s: float = 60
    tick_hz: int = 10
    sagat_display: str = "blank"
    on_interrupt: str = "resume"
    completion_url: str | None = None
    attention_checks: int = 0
    quiz: tuple[QuizQuestion, ...] = ()
    conditions: tuple[ConditionConfig, ...] = ()
    source: str = field(default="<paper protocol>", compare=False)

    def to_json(self) -> dict[str, Any]:
        """The configuration as plain JSON (as a TOML file would give it)."""
        d = asdict(self)
        d.pop("source")
        d["stages"] = [asdict(s) for s in self.stages]
        d["quiz"] = [asdict(q) for q in self.quiz]
        d["conditions"] = [{"name": c.name, **dict(c.settings),
                            "kitchen_order": (list(c.kitchen_order)
                                              if isinstance(c.kitchen_order, tuple)
                                              else c.kitchen_order)}
                           for c in self.conditions]
        return d

    def completion_address(self, code: str) -> str | None:
        """Where a participant who finished is sent: ``completion_url`` with ``{code}``
        replaced by their completion code, else the code appended as ``cc``."""
        if not self.completion_url:
            return None
        from urllib.parse import quote

        if "{code}" in self.completion_url:
            return self.completion_url.replace("{code}", quote(code))
        return f"{self.completion_url}{'&' if '?' in self.completion_url else '?'}cc={quote(code)}"

    def condition(self, name: str | None) -> ConditionConfig | None:
        """The condition called ``name`` (None: no condition)."""
        if name is None:
            return None
        for c in self.conditions:
            if c.name == name:
                return c
        raise ConfigError(f"condition {name!r} is not in the study config; known: "
                          f"{', '.join(c.name for c in self.conditions) or 'none'}")

    def stages_for(self, condition: str | None = None, row: int = 0) -> tuple[StageConfig, ...]:
        """The stages a participant of ``condition`` plays; ``row``: their row of the Latin
        square when the condition rotates the graded kitchens."""
        c = self.condition(condition)
        if c is None:
            return self.stages
        stages = [replace(s, **dict(c.settings)) for s in self.stages]
        graded = [i for i, s in enumerate(stages) if s.graded]
        order = c.kitchen_order
        if order == "latin_square":
            kitchens = [stages[i].kitchen for i in graded]
            n = len(kitchens)
            order = tuple(kitchens[(row + k) % n] for k in range(n))
        if order:
            for i, k in zip(graded, order, strict=True):
                stages[i] = replace(stages[i], kitchen=k)
        return tuple(stages)

    def stage(self, index: int, condition: str | None = None, row: int = 0) -> StageConfig:
        """Stage ``index`` as a participant of ``condition`` (Latin-square ``row``) plays it."""
        return self.stages_for(condition, row)[index]


PAPER_STAGES = (
    StageConfig("intro", "RSMM1", 60, questions=False, graded=False),
    StageConfig("practice", "RSMM2", 93, questions=True, graded=False),
    *(StageConfig(f"round{i}", f"RSMM{i + 2}", 93) for i in range(1, 5)),
)

_TOP = {
    "consent_text": str, "sagat_interval_s": float, "sagat_questions": int,
    "min_answer_s": float, "reconnect_grace_s": float, "tick_hz": int, "stages": list,
    "sagat_display": str, "on_interrupt": str, "completion_url": str, "conditions": list,
    "attention_checks": int, "quiz": list,
}
#: How a paused board is shown: nothing at all, or the kitchen faded (the authors' page).
SAGAT_DISPLAYS = ("blank", "faded")
#: What a round cut off by a crash or a stop does when the server starts again.
ON_INTERRUPT = ("resume", "restart_round")
#: The deepest nesting a study TOML may have (tables in tables).
MAX_TOML_DEPTH = 8
_STAGE_REQUIRED = ("name", "kitchen", "seconds")
_STAGE = {
    "name": str, "kitchen": str, "seconds": float, "questions": bool, "graded": bool,
    "participant_view": str, "robot": str, "robot_view": str, "robot_act_every": int,
    "sagat_display": str, "robot_telling": bool, "robot_helping": bool,
    "robot_messages_per_min": float,
}
#: The settings of the robot ``astar-assist`` (:class:`agents.assist.AStarAssist`), by stage
#: key: telling, helping, its message budget.
ASSIST_SETTINGS = ("robot_telling", "robot_helping", "robot_messages_per_min")
#: The most messages per minute a stage may allow.
MAX_MESSAGES_PER_MIN = 600
#: Stage settings a condition may change.
_CONDITION_SETTINGS = ("participant_view", "robot", "robot_view", "robot_act_every",
                       "sagat_display", "questions", *ASSIST_SETTINGS)


def paper_config() -> StudyConfig:
    """The paper's protocol (docs/rules.md#study-protocol): intro RSMM1 60 s without questions,
    practice RSMM2 93 s with questions, RSMM3..RSMM6 93 s graded; 2 questions every 30 s; D4
    participant."""
    return StudyConfig(PAPER_STAGES)


def load_config(path: str | os.PathLike | None = None) -> StudyConfig:
    """Read a study TOML file (None: :func:`paper_config`); raises :class:`ConfigError`."""
    if path is None:
        return paper_config()
    from .. import files

    p = Path(path)
    try:
        data = files.read_toml(p, "study config", max_bytes=4 * MAX_TEXT,
                               max_depth=MAX_TOML_DEPTH)
    except files.ReadError as e:
        raise ConfigError(str(e)) from None
    return parse_config(data, str(p))



def _kind(t: type) -> str:
    return {str: "a string", float: "a number", int: "a whole number", bool: "true or false",
            list: "a list of tables"}[t]


def _value(where: str, key: str, v: Any, t: type) -> Any:
    ok = (isinstance(v, t) if t is not float else isinstance(v, (int, float)))
    if isinstance(v, bool) and t is not bool:
        ok = False
    if not ok:
        raise ConfigError(f"{where}: key {key!r} = {v!r} must be {_kind(t)}")
    return float(v) if t is float else v


def _range(where: str, key: str, v: float, lo: float, hi: float, what: str) -> None:
    if not lo <= v <= hi:
        raise ConfigError(f"{where}: key {key!r} = {v!r} must be {what} ({lo:g} to {hi:g})")


def _check_assist(where: str, settings: dict[str, Any], robots: set[str]) -> None:
    """The ``astar-assist`` keys of a stage or condition: refused unless one of the ``robots``
    they would reach is ``astar-assist`` (a condition's reach every stage; they apply to its
    ``astar-assist`` stages only)."""
    given = [k for k in ASSIST_SETTINGS if k in settings]
    if given and "astar-assist" not in robots:
        raise ConfigError(f"{where}: key {given[0]!r} applies only to robot = "
                          f"\"astar-assist\", not {', '.join(map(repr, sorted(robots)))}; set "
                          "robot = \"astar-assist\" with it or remove it")
    if "robot_messages_per_min" in settings:
        _range(where, "robot_messages_per_min", settings["robot_messages_per_min"], 0,
               MAX_MESSAGES_PER_MIN, "messages per minute")


def parse_config(data: dict[str, Any], source: str = "<config>") -> StudyConfig:
    """A :class:`StudyConfig` from TOML data, every key checked (``source`` names the file in
    messages)."""
    from .. import layouts
    from ..core.errors import ViewError
    from ..policies import names as policy_names
    from ..sa import Schedule
    from ..visibility import View

    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the study config must be a TOML table")
    unknown = sorted(set(data) - set(_TOP))
    if unknown:
        raise ConfigError(f"{source}: unknown key {unknown[0]!r}; known keys: "
                          f"{', '.join(_TOP)}")
    top = {k: _value(source, k, v, _TOP[k]) for k, v in data.items() if k != "stages"}
    if "consent_text" in top and not 0 < len(top["consent_text"].strip()) <= MAX_TEXT:
        raise ConfigError(f"{source}: key 'consent_text' must be 1 to {MAX_TEXT} characters")
    if "tick_hz" in top:
        _range(source, "tick_hz", top["tick_hz"], 1, 60, "ticks per second")
    if "sagat_interval_s" in top:
        _range(source, "sagat_interval_s", top["sagat_interval_s"], 0.1, MAX_SECONDS, "seconds")
    if "min_answer_s" in top:
        _range(source, "min_answer_s", top["min_answer_s"], 0, 600, "seconds")
    if "reconnect_grace_s" in top:
        _range(source, "reconnect_grace_s", top["reconnect_grace_s"], 0, 86_400, "seconds")
    for key, allowed in (("sagat_display", SAGAT_DISPLAYS), ("on_interrupt", ON_INTERRUPT)):
        if key in top and top[key] not in allowed:
            raise ConfigError(f"{source}: key {key!r} = {top[key]!r} must be one of "
                              f"{', '.join(map(repr, allowed))}")
    if "completion_url" in top and not top["completion_url"].startswith(("https://",
                                                                          "http://")):
        raise ConfigError(f"{source}: key 'completion_url' = {top['completion_url'][:80]!r} "
                          "must be an http(s) address, e.g. https://app.prolific.com/submissions"
                          "/complete?cc=CODE")
    if "attention_checks" in top:
        _range(source, "attention_checks", top["attention_checks"], 0, 100,
               "pauses per round with an attention check")
    if "quiz" in data:
        top["quiz"] = _quiz(source, data["quiz"])
    hz = top.get("tick_hz", 10)
    interval = top.get("sagat_interval_s", 30.0)
    if abs(interval * hz - round(interval * hz)) > 1e-9:
        raise ConfigError(f"{source}: key 'sagat_interval_s' = {interval!r} must be a whole "
                          f"number of ticks at tick_hz = {hz}")
    try:
        Schedule(fps=hz, every_s=interval, n_questions=top.get("sagat_questions", 2))
    except OvercookedPOError as e:
        raise ConfigError(f"{source}: key 'sagat_questions' = "
                          f"{top.get('sagat_questions')!r}: {e}") from None
    if "stages" in data:
        raw_stages = _value(source, "stages", data["stages"], list)
        if not 1 <= len(raw_stages) <= MAX_STAGES:
            raise ConfigError(f"{source}: 'stages' must hold 1 to {MAX_STAGES} [[stages]] tables")
        stages = []
        known_layouts = layouts.names()
        known_policies = policy_names()
        for i, st in enumerate(raw_stages):
            where = f"{source}: stages[{i}]"
            if not isinstance(st, dict):
                raise ConfigError(f"{where} must be a [[stages]] table")
            bad = sorted(set(st) - set(_STAGE))
            if bad:
                raise ConfigError(f"{where}: unknown key {bad[0]!r}; known keys: "
                                  f"{', '.join(_STAGE)}")
            missing = [k for k in _STAGE_REQUIRED if k not in st]
            if missing:
                raise ConfigError(f"{where}: key {missing[0]!r} is missing (each stage needs "
                                  f"{', '.join(_STAGE_REQUIRED)})")
            s = {k: _value(where, k, v, _STAGE[k]) for k, v in st.items()}
            if not s["name"] or len(s["name"]) > 64:
                raise ConfigError(f"{where}: key 'name' must be 1 to 64 characters")
            if s["kitchen"] not in known_layouts:
                raise ConfigError(f"{where}: key 'kitchen' = {s['kitchen']!r} is not a built-in "
                                  f"kitchen; known: {', '.join(known_layouts)}")
            _range(where, "seconds", s["seconds"], 1 / hz, MAX_SECONDS, "seconds of play")
            if abs(s["seconds"] * hz - round(s["seconds"] * hz)) > 1e-9:
                raise ConfigError(f"{where}: key 'seconds' = {s['seconds']!r} must be a whole "
                                  f"number of ticks at tick_hz = {hz}")
            for key in ("participant_view", "robot_view"):
                if key in s:
                    try:
                        s[key] = str(View.parse(s[key]))
                    except ViewError as e:
                        raise ConfigError(f"{where}: key {key!r}: {e}") from None
            if "robot" in s and s["robot"] not in known_policies:
                raise ConfigError(f"{where}: key 'robot' = {s['robot']!r} is not a registered "
                                  f"policy; known: {', '.join(known_policies)}")
            if "robot_act_every" in s:
                _range(where, "robot_act_every", s["robot_act_every"], 1, 1000, "ticks")
            _check_assist(where, s, {s.get("robot", "astar")})
            s.setdefault("sagat_display", top.get("sagat_display", "blank"))
            if s["sagat_display"] not in SAGAT_DISPLAYS:
                raise ConfigError(f"{where}: key 'sagat_display' = {s['sagat_display']!r} must "
                                  f"be one of {', '.join(map(repr, SAGAT_DISPLAYS))}")
            if s.get("seconds", 0) and s["seconds"] == int(s["seconds"]):
                s["seconds"] = int(s["seconds"])
            stages.append(StageConfig(**s))
        for what in ("name", "kitchen"):
            seen: dict[str, int] = {}
            for i, st in enumerate(stages):
                v = getattr(st, what)
                if v in seen:
                    raise ConfigError(
                        f"{source}: stages[{i}]: {what} {v!r} is used by stages[{seen[v]}] "
                        f"already; each stage needs its own {what} (one episode per "
                        "participant and kitchen)")
                seen[v] = i
        top["stages"] = tuple(stages)
    else:
        top["stages"] = tuple(replace(st, sagat_display=top.get("sagat_display", "blank"))
                              for st in PAPER_STAGES)
    if "conditions" in data:
        top["conditions"] = _conditions(source, data["conditions"], top["stages"],
                                        set(layouts.names()), set(policy_names()))
    for key in ("sagat_interval_s", "min_answer_s", "reconnect_grace_s"):
        if key in top and top[key] == int(top[key]):
            top[key] = int(top[key])
    return StudyConfig(**top, source=source)


def _conditions(source: str, raw: Any, stages: tuple[StageConfig, ...], known_layouts: set[str],
                known_policies: set[str]) -> tuple[ConditionConfig, ...]:
    """The ``[[conditions]]`` tables, each checked (by building every stage it gives)."""
    from ..core.errors import ViewError
    from ..visibility import View

    raw = _value(source, "conditions", raw, list)
    if not 1 <= len(raw) <= MAX_STAGES:
        raise ConfigError(f"{source}: 'conditions' must hold 1 to {MAX_STAGES} tables")
    out: list[ConditionConfig] = []
    graded = [s.kitchen for s in stages if s.graded]
    for i, c in enumerate(raw):
        where = f"{source}: conditions[{i}]"
        if not isinstance(c, dict):
            raise ConfigError(f"{where} must be a [[conditions]] table")
        known = ("name", "kitchen_order", *_CONDITION_SETTINGS)
        bad = sorted(set(c) - set(known))
        if bad:
            raise ConfigError(f"{where}: unknown key {bad[0]!r}; known keys: {', '.join(known)}")
        name = c.get("name")
        if not isinstance(name, str) or not 1 <= len(name) <= 64 \
                or not name.replace("_", "").replace("-", "").isalnum():
            raise ConfigError(f"{where}: key 'name' = {name!r} must be 1 to 64 letters, digits, "
                              "'_' or '-'")
        if any(o.name == name for o in out):
            raise ConfigError(f"{where}: condition name {name!r} is used twice")
        settings = {k: _value(where, k, c[k], _STAGE[k]) for k in _CONDITION_SETTINGS if k in c}
        for key in ("participant_view", "robot_view"):
            if key in settings:
                try:
                    settings[key] = str(View.parse(settings[key]))
                except ViewError as e:
                    raise ConfigError(f"{where}: key {key!r}: {e}") from None
        if settings.get("robot", "astar") not in known_policies:
            raise ConfigError(f"{where}: key 'robot' = {settings['robot']!r} is not a "
                              f"registered policy; known: {', '.join(sorted(known_policies))}")
        if "robot_act_every" in settings:
            _range(where, "robot_act_every", settings["robot_act_every"], 1, 1000, "ticks")
        _check_assist(where, settings, {settings["robot"]} if "robot" in settings
                      else {s.robot for s in stages})
        if settings.get("sagat_display", "blank") not in SAGAT_DISPLAYS:
            raise ConfigError(f"{where}: key 'sagat_display' = {settings['sagat_display']!r} "
                              f"must be one of {', '.join(map(repr, SAGAT_DISPLAYS))}")
        order = c.get("kitchen_order")
        if isinstance(order, list):
            if sorted(order) != sorted(graded) or not all(isinstance(k, str) for k in order):
                raise ConfigError(f"{where}: key 'kitchen_order' = {order!r} must order the "
                                  f"graded stages' kitchens {graded}")
            order = tuple(order)
        elif order not in (None, "latin_square"):
            raise ConfigError(f"{where}: key 'kitchen_order' = {order!r} must be a list of the "
                              f"graded kitchens {graded} or \"latin_square\"")
        out.append(ConditionConfig(name, tuple(sorted(settings.items())), order))
    return tuple(out)


def _quiz(source: str, raw: Any) -> tuple[QuizQuestion, ...]:
    """The ``[[quiz]]`` tables: ``question``, ``options`` (2 to 8 strings), ``answer``."""
    raw = _value(source, "quiz", raw, list)
    if len(raw) > MAX_STAGES:
        raise ConfigError(f"{source}: 'quiz' holds at most {MAX_STAGES} questions")
    out = []
    for i, q in enumerate(raw):
        where = f"{source}: quiz[{i}]"
        if not isinstance(q, dict) or set(q) != {"question", "options", "answer"}:
            raise ConfigError(f"{where} must be a [[quiz]] table with exactly the keys "
                              "question, options, answer")
        options = q["options"]
        if not isinstance(options, list) or not 2 <= len(options) <= 8 or not all(
                isinstance(o, str) and 0 < len(o) <= 200 for o in options) \
                or len(set(options)) != len(options):
            raise ConfigError(f"{where}: key 'options' must be 2 to 8 different strings")
        if not isinstance(q["question"], str) or not 0 < len(q["question"]) <= 1000:
            raise ConfigError(f"{where}: key 'question' must be 1 to 1000 characters")
        if q["answer"] not in options:
            raise ConfigError(f"{where}: key 'answer' = {str(q['answer'])[:80]!r} must be one of "
                              f"the options {options}")
        out.append(QuizQuestion(q["question"], tuple(options), q["answer"]))
    return tuple(out)
