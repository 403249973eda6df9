"""The SAGAT question bank of RULES.md section 5.

A :class:`Question` is a category (``ingredient_location``, ...) with one or more variants (the
ingredient, the pot, the agent asked about); a :class:`Query` is one question asked in one
variant, with its text and options. Question texts and options are exactly the study's.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..core.errors import QuestionError

NO_IDEA = "No idea"
NONE_AVAILABLE = "None available"
LEVELS = ("L1", "L2")

INGREDIENT_LOCATION_OPTIONS = ("Left half", "Right half", "Center-ish", NONE_AVAILABLE, NO_IDEA)
INGREDIENT_AVAILABLE_OPTIONS = (
    "Definite YES", "Likely YES", NO_IDEA, "Likely NO", "Definite NO",
)
AGENT_LOCATION_OPTIONS = (
    "Top Left", "Top Right", "Bottom Left", "Bottom Right", "Center or In-Between", NO_IDEA,
)
POT_FULLNESS_OPTIONS = ("Empty", "1-2 ingredients", "3 ingredients (full/cooking)", NO_IDEA)
POT_STATUS_OPTIONS = ("Finished cooking", "Cooking", "1-2 ingredients", "Empty", NO_IDEA)
ACTIVITIES = (
    "Getting ingredient for pot",
    "Getting dish for soup",
    "Bringing soup to station",
    "Idling - all soups complete",
)
SOUPS_REMAINING_OPTIONS = ("No soups", "1-2 soups", "3-4 soups", "5+ soups", NO_IDEA)


@dataclass(frozen=True)
class Question:
    """One question category of the bank.

    ``text`` is a template whose ``{}`` takes the variant's phrase (``phrases``, aligned with
    ``variants``); ``options`` holds each variant's options, aligned the same way. A question
    with a single variant has the variant ``None``.
    """

    id: str
    level: str
    text: str
    variants: tuple[str | None, ...]
    phrases: tuple[str, ...]
    options: tuple[tuple[str, ...], ...]

    def _index(self, variant: str | None) -> int:
        try:
            return self.variants.index(variant)
        except ValueError:
            raise QuestionError(
                f"question {self.id!r} has no variant {variant!r}; valid: {list(self.variants)}"
            ) from None

    def text_for(self, variant: str | None = None) -> str:
        """The question as put to the respondent, in one variant."""
        return self.text.format(self.phrases[self._index(variant)])

    def options_for(self, variant: str | None = None) -> tuple[str, ...]:
        """The options offered in one variant, in the study's order."""
        return self.options[self._index(variant)]

    def queries(self) -> tuple[Query, ...]:
        """This question asked in each of its variants."""
        return tuple(Query(self.id, v) for v in self.variants)


def _question(
    id: str,
    level: str,
    text: str,
    variants: dict[str | None, str],
    options: tuple[str, ...] | dict[str | None, tuple[str, ...]],
) -> Question:
    per_variant = (
        tuple(options[v] for v in variants)
        if isinstance(options, dict)
        else (options,) * len(variants)
    )
    return Question(id, level, text, tuple(variants), tuple(variants.values()), per_variant)


AGENTS = {"teammate": "is your TEAMMATE", "you": "are YOU"}

#: The bank, in the order of RULES.md section 5.
QUESTIONS: tuple[Question, ...] = (
    _question(
        "ingredient_location", "L1", "Where is the nearest available {}?",
        {"onion": "Onion", "tomato": "Tomato"}, INGREDIENT_LOCATION_OPTIONS,
    ),
    _question(
        "ingredient_available", "L1", "Is there at least one available {}?",
        {"onion": "Onion", "tomato": "Tomato"}, INGREDIENT_AVAILABLE_OPTIONS,
    ),
    _question("agent_location", "L1", "Where {}?", AGENTS, AGENT_LOCATION_OPTIONS),
    _question(
        "pot_fullness", "L1", "How full is the {} pot?",
        {"leftmost": "leftmost", "rightmost": "rightmost"}, POT_FULLNESS_OPTIONS,
    ),
    _question(
        "pot_status", "L2", "What is the {} pot's status?",
        {"leftmost": "leftmost", "rightmost": "rightmost"}, POT_STATUS_OPTIONS,
    ),
    _question(
        "agent_activity", "L2", "What {} doing now?", AGENTS,
        {"teammate": ACTIVITIES + (NO_IDEA,), "you": ACTIVITIES},
    ),
    _question(
        "soups_remaining", "L2",
        "How many more soups can be made/delivered, including soups in progress?{}",
        {None: ""}, SOUPS_REMAINING_OPTIONS,
    ),
)
_BY_ID = {q.id: q for q in QUESTIONS}
QUESTION_IDS: tuple[str, ...] = tuple(_BY_ID)


def get_question(question_id: str) -> Question:
    """The question with this id; :class:`QuestionError` lists the known ids."""
    try:
        return _BY_ID[question_id]
    except (KeyError, TypeError):
        raise QuestionError(
            f"unknown question id {question_id!r}; known: {list(QUESTION_IDS)}"
        ) from None


@dataclass(frozen=True)
class Query:
    """One question asked in one variant (``None`` for a question with a single variant).

    Constructing a query checks the id and the variant (:class:`QuestionError` otherwise).
    """

    question_id: str
    variant: str | None = None

    def __post_init__(self) -> None:
        get_question(self.question_id)._index(self.variant)

    @property
    def question(self) -> Question:
        """The question category."""
        return _BY_ID[self.question_id]

    @property
    def level(self) -> str:
        """``"L1"`` (world state) or ``"L2"`` (context)."""
        return self.question.level

    @property
    def text(self) -> str:
        """The question as put to the respondent."""
        return self.question.text_for(self.variant)

    @property
    def options(self) -> tuple[str, ...]:
        """The options offered, in the study's order."""
        return self.question.options_for(self.variant)

    def check_option(self, option: str) -> str:
        """Return ``option`` if it is one of this query's options, else raise QuestionError."""
        if option not in self.options:
            raise QuestionError(
                f"{option!r} is not an option of {self.question_id!r}"
                f"{'' if self.variant is None else f' ({self.variant})'}; "
                f"valid: {list(self.options)}"
            )
        return option


#: Every question in every variant: the whole bank as queries, in bank order.
ALL_QUERIES: tuple[Query, ...] = tuple(q for question in QUESTIONS for q in question.queries())

QueryLike = Query | tuple[str, str | None] | str


def as_query(question: QueryLike) -> Query:
    """A :class:`Query` from a query, an ``(id, variant)`` pair, or an id of a question with a
    single variant."""
    if isinstance(question, Query):
        return question
    if isinstance(question, str):
        q = get_question(question)
        if len(q.variants) != 1:
            raise QuestionError(
                f"question {question!r} has variants {list(q.variants)}; name one, "
                f"e.g. ({question!r}, {q.variants[0]!r})"
            )
        return Query(question, q.variants[0])
    if isinstance(question, tuple) and len(question) == 2:
        return Query(*question)
    raise QuestionError(
        f"cannot read {question!r} as a question; give a Query, an (id, variant) pair or an id"
    )
