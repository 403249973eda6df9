"""The LLM answerer: prompt, reply parsing, and the real openai client against a loopback server.

Every backend test talks HTTP to ``tests/llm_server.py`` on 127.0.0.1 through the official
``openai`` client, so retries, timeouts and errors are the client's real behaviour.
"""

from __future__ import annotations

import importlib.util
import json
import socket
import time
from pathlib import Path

import pytest
from llm_server import FakeLLMServer

from overcooked_po import layouts
from overcooked_po.belief import Belief, BelievedAgent, BelievedObject
from overcooked_po.core import EAST, NORTH, ORIENTATIONS, SOUTH, WEST, QuestionError
from overcooked_po.sa import ALL_QUERIES, Query, answer
from overcooked_po.sa.llm import (
    LLMAnswerer,
    build_prompt,
    parse_option,
    prompt_text,
    scene_features,
    usage,
)
from overcooked_po.sa.llm_backends import (
    LLMCacheMiss,
    LLMError,
    OpenAIChat,
    ResponseCache,
)

DATA = Path(__file__).parent / "data"
GOLDEN = DATA / "golden_prompt.txt"
POT_STATUS = Query("pot_status", "leftmost")
needs_openai = pytest.mark.skipif(
    importlib.util.find_spec("openai") is None, reason="the llm extra (openai) is not installed"
)


def golden_belief() -> Belief:
    """A hand-built belief of RSMM3, 40 ticks in: A1 has put an onion (2, 0), a tomato (4, 0)
    and an onion (1, 4) into the pot, where the soup cooks (20 of 50 ticks), and now holds the
    tomato from (0, 3); A0 holds the dish from (3, 0)."""
    layout = layouts.load("RSMM3")
    state = layout.initial_state()
    objects = {o.id: BelievedObject(o.id, o.kind, pos) for pos, o, _ in state.all_objects()}
    at = {o.position: o for o in objects.values()}
    for cell in ((2, 0), (4, 0), (1, 4)):
        at[cell].exists = False
    at[(3, 0)].holder, at[(3, 0)].position = 0, (2, 1)
    at[(0, 3)].holder, at[(0, 3)].position = 1, (1, 3)
    soup = BelievedObject(100, "soup", (1, 0), None, ("onion", "onion", "tomato"), "cooking",
                          20, 50, last_seen=40)
    objects[soup.id] = soup
    agents = [BelievedAgent((2, 1), NORTH, at[(3, 0)].id), BelievedAgent((1, 3), WEST,
                                                                         at[(0, 3)].id)]
    return Belief(layout, 40, objects, agents, 101)


# -- the prompt ------------------------------------------------------------------------------


def test_prompt_matches_reviewed_golden() -> None:
    # tests/data/golden_prompt.txt was written once by
    #   prompt_text(golden_belief(), Query("ingredient_location", "onion"))
    # and read line by line against RULES.md section 6 before it was committed.
    text = prompt_text(golden_belief(), Query("ingredient_location", "onion"))
    assert text == GOLDEN.read_text(encoding="utf-8")


def test_prompt_states_the_game_the_belief_and_the_question() -> None:
    text = prompt_text(golden_belief(), POT_STATUS)
    assert "11 cells wide and 5 cells high" in text
    assert "(0, 0) is the top-left cell" in text
    assert "50 ticks (5 seconds at 10 ticks per second)" in text
    assert "- soup at (1, 0), in the pot: 3 ingredients (onion, onion, tomato), cooking" in text
    assert "- pot at (1, 0): holds a soup" in text
    assert "- A0 (your teammate) at (2, 1), facing north (up), holding a dish" in text
    assert "- A1 (you) at (1, 3), facing west (left), holding a tomato" in text
    assert "onion at (2, 0)" not in text  # consumed objects are gone
    assert "You are A1.\nQuestion: What is the leftmost pot's status?\nOptions:\n" in text
    for option in POT_STATUS.options:
        assert f"\n- {option}\n" in text
    system, user = build_prompt(golden_belief(), POT_STATUS)
    assert system["role"] == "system" and user["role"] == "user"


@pytest.mark.parametrize(
    "facing, word",
    [(NORTH, "north (up)"), (SOUTH, "south (down)"), (EAST, "east (right)"),
     (WEST, "west (left)")],
)
def test_facing_words(facing, word) -> None:
    assert set(ORIENTATIONS) == {NORTH, SOUTH, EAST, WEST}
    belief = golden_belief()
    belief.agents[1].orientation = facing
    lines = prompt_text(belief, POT_STATUS).splitlines()
    assert f"- A1 (you) at (1, 3), facing {word}, holding a tomato" in lines
    graph = json.loads(build_prompt(belief, POT_STATUS, serializer="json")[1]["content"]
                       .split("\n\n")[-2].splitlines()[-1])
    a1 = next(n for n in graph["nodes"] if n["id"] == "A1")
    assert a1["facing"] == word.split()[0]


def test_respondent_is_named() -> None:
    text = prompt_text(golden_belief(), Query("agent_location", "you"), respondent=0)
    assert "- A0 (you) at (2, 1)" in text and "- A1 (your teammate) at (1, 3)" in text
    assert "You are A0." in text


def test_json_serializer_gives_the_scene_graph() -> None:
    user = build_prompt(golden_belief(), POT_STATUS, serializer="json")[1]["content"]
    graph = json.loads(user.split("\n\n")[-2].splitlines()[-1])
    nodes = {n["id"]: n for n in graph["nodes"]}
    assert nodes["soup_100"]["ingredients"] == ["onion", "onion", "tomato"]
    assert nodes["soup_100"]["cook_state"] == "cooking"
    assert nodes["A0"]["holding"] == "dish" and "goal" not in nodes["A0"]
    assert {"source": "A1", "target": "tomato_10", "relation": "holds"} in graph["edges"]
    assert "Question: What is the leftmost pot's status?" in user


def test_bad_prompt_input() -> None:
    with pytest.raises(QuestionError, match="serializer 'yaml'"):
        build_prompt(golden_belief(), POT_STATUS, serializer="yaml")
    with pytest.raises(QuestionError, match="respondent 2"):
        build_prompt(golden_belief(), POT_STATUS, respondent=2)


# -- parsing the reply -------------------------------------------------------------------------

STATUS = ("Finished cooking", "Cooking", "1-2 ingredients", "Empty", "No idea")
AVAILABLE = ("Definite YES", "Likely YES", "No idea", "Likely NO", "Definite NO")
FULLNESS = ("Empty", "1-2 ingredients", "3 ingredients (full/cooking)", "No idea")


@pytest.mark.parametrize(
    "reply, options, expected",
    [
        ("Cooking", STATUS, "Cooking"),
        ("  'cooking'. ", STATUS, "Cooking"),
        ("**Finished cooking**", STATUS, "Finished cooking"),
        ("The answer is: Cooking.", STATUS, "Cooking"),
        ("The soup has finished cooking, so: Finished cooking", STATUS, "Finished cooking"),
        ("Likely YES", AVAILABLE, "Likely YES"),
        ("definite yes", AVAILABLE, "Definite YES"),
        ("YES", AVAILABLE, None),
        ("Likely YES or Definite YES", AVAILABLE, None),
        ("1-2 ingredients", FULLNESS, "1-2 ingredients"),
        ("1\u20132 ingredients", FULLNESS, "1-2 ingredients"),
        ("3 ingredients (full/cooking)", FULLNESS, "3 ingredients (full/cooking)"),
        ("<think>Empty or cooking?</think>Cooking", STATUS, "Cooking"),
        ("It is either Empty or Cooking.", STATUS, None),
        ("Empty or Cooking?\nCooking", STATUS, "Cooking"),
        ("I do not know.", STATUS, None),
        ("", STATUS, None),
    ],
)
def test_parse_option(reply, options, expected) -> None:
    assert parse_option(reply, options) == expected


# -- the backend and the answerer against the loopback server ----------------------------------


def cooking_or_empty(prompt: str, options: list[str]) -> str:
    """A server-side rule that reads the prompt: a cooking soup means "Cooking"."""
    return "Cooking" if "), cooking" in prompt else "Empty"


@needs_openai
def test_answers_from_the_server() -> None:
    with FakeLLMServer(choose=cooking_or_empty) as server:
        llm = LLMAnswerer(OpenAIChat("test-model", base_url=server.base_url, api_key="k"))
        got = llm.answer(POT_STATUS, golden_belief())
        assert server.chat_requests == 1
    assert llm.name == "llm"
    assert (got.question_id, got.variant, got.option) == ("pot_status", "leftmost", "Cooking")
    assert got.raw == "The answer is: Cooking." and got.parsed and not got.cached
    assert got.prompt_tokens > 100 and got.completion_tokens > 0 and got.latency_s > 0


@needs_openai
def test_a_repeated_prompt_is_sent_once() -> None:
    belief = golden_belief()
    with FakeLLMServer() as server:
        llm = LLMAnswerer(OpenAIChat("test-model", base_url=server.base_url))
        got = llm.answer_many([(POT_STATUS, belief, 1), (POT_STATUS, belief.copy(), 1)])
        assert server.chat_requests == 1
    assert got[0].option == got[1].option and not got[0].cached and got[1].cached


@needs_openai
def test_rate_limit_is_retried() -> None:
    with FakeLLMServer() as server:
        chat = OpenAIChat("rate-limited", base_url=server.base_url, max_retries=2)
        got = LLMAnswerer(chat).answer(POT_STATUS, golden_belief())
        assert server.chat_requests == 2  # the 429, then the answer
    assert got.option == POT_STATUS.options[0]


@needs_openai
def test_timeout_gives_a_clear_error_after_retries() -> None:
    with FakeLLMServer() as server:
        chat = OpenAIChat("slow", base_url=server.base_url, timeout_s=0.2, max_retries=1)
        start = time.perf_counter()
        with pytest.raises(LLMError, match=r"no reply from 'slow' .* within 0.2 s, 2 tries"):
            chat.complete(build_prompt(golden_belief(), POT_STATUS))
        assert time.perf_counter() - start < 3
        assert server.chat_requests == 2


@needs_openai
def test_server_errors_are_retried_then_reported() -> None:
    with FakeLLMServer() as server:
        chat = OpenAIChat("server-error", base_url=server.base_url, max_retries=1)
        with pytest.raises(LLMError, match="HTTP 500 after 2 tries"):
            chat.complete(build_prompt(golden_belief(), POT_STATUS))
        assert server.chat_requests == 2
        # in a batch the first failure stops the requests not yet sent
        chat = OpenAIChat("server-error", base_url=server.base_url, max_retries=0,
                          concurrency=2)
        with pytest.raises(LLMError, match="HTTP 500 after 1 try:"):
            chat.complete_many([build_prompt(golden_belief(), q) for q in ALL_QUERIES])
        assert server.chat_requests - 2 < len(ALL_QUERIES) // 2


@needs_openai
def test_malformed_replies() -> None:
    belief = golden_belief()
    with FakeLLMServer() as server:
        for model in ("no-option", "two-options"):
            got = LLMAnswerer(OpenAIChat(model, base_url=server.base_url)).answer(
                POT_STATUS, belief)
            assert got.option is None and not got.parsed and got.raw
        with pytest.raises(LLMError, match="malformed reply from 'broken'"):
            OpenAIChat("broken", base_url=server.base_url).complete(
                build_prompt(belief, POT_STATUS))


@needs_openai
def test_concurrency_limit() -> None:
    belief = golden_belief()
    with FakeLLMServer() as server:
        server.slow_s = 0.15
        chat = OpenAIChat("slow", base_url=server.base_url, concurrency=3)
        got = LLMAnswerer(chat).answer_many([(q, belief, 1) for q in ALL_QUERIES[:9]])
        assert server.chat_requests == 9
        assert server.max_in_flight == 3
    assert [(a.question_id, a.variant) for a in got] == [
        (q.question_id, q.variant) for q in ALL_QUERIES[:9]]


@needs_openai
def test_cache_hit_sends_no_request(tmp_path) -> None:
    belief = golden_belief()
    items = [(q, belief, 1) for q in ALL_QUERIES]
    path = tmp_path / "replies.sqlite"
    with FakeLLMServer(choose=cooking_or_empty) as server:
        chat = OpenAIChat("test-model", base_url=server.base_url)
        with ResponseCache(path) as cache:
            first = LLMAnswerer(chat, cache=cache).answer_many(items)
            assert len(cache) == len(items)
        assert server.chat_requests == len(items)
        with ResponseCache(path) as cache:
            second = LLMAnswerer(chat, cache=cache).answer_many(items)
        assert server.chat_requests == len(items)
        # other settings are another key
        with ResponseCache(path) as cache:
            LLMAnswerer(OpenAIChat("test-model", base_url=server.base_url, temperature=0.7),
                        cache=cache).answer(POT_STATUS, belief)
        assert server.chat_requests == len(items) + 1
    assert all(a.cached for a in second) and not any(a.cached for a in first)
    totals, again = usage(first), usage(second)
    assert totals["answers"] == again["answers"] == len(items)
    assert totals["unparseable"] == again["unparseable"] == len(items) - 2  # Cooking, Empty
    assert totals["paid_prompt_tokens"] == totals["prompt_tokens"] == again["prompt_tokens"] > 0
    assert again["cached"] == len(items) and again["paid_prompt_tokens"] == 0
    assert [a.option for a in second] == [a.option for a in first]
    assert [a.prompt_tokens for a in second] == [a.prompt_tokens for a in first]


@needs_openai
def test_cache_only_mode_fails_clearly_on_a_miss(tmp_path) -> None:
    path = tmp_path / "replies.sqlite"
    with pytest.raises(LLMCacheMiss, match="does not exist"):
        ResponseCache(path, cache_only=True)
    ResponseCache(path).close()
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_bytes(b"not a database" * 100)
    with pytest.raises(LLMError, match="not a usable response cache"):
        ResponseCache(garbage)
    with FakeLLMServer() as server:
        llm = LLMAnswerer(OpenAIChat("test-model", base_url=server.base_url),
                          cache=ResponseCache(path, cache_only=True))
        with pytest.raises(LLMCacheMiss, match="1 of 1 prompts have no stored reply"):
            llm.answer(POT_STATUS, golden_belief())
        assert server.chat_requests == 0


@needs_openai
def test_settings_from_the_environment(monkeypatch) -> None:
    with FakeLLMServer() as server:
        monkeypatch.setenv("OPENAI_BASE_URL", server.base_url)
        monkeypatch.setenv("OVERCOOKED_PO_LLM_MODEL", "test-model")
        chat = OpenAIChat()
        assert "test-model" in chat.check()
        assert LLMAnswerer(chat).answer(POT_STATUS, golden_belief()).parsed
    monkeypatch.delenv("OVERCOOKED_PO_LLM_MODEL")
    with pytest.raises(LLMError, match="no model named"):
        OpenAIChat()


@needs_openai
def test_check_fails_fast_without_a_server() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.perf_counter()
    with pytest.raises(LLMError, match=f"no server reachable at http://127.0.0.1:{port}/v1"):
        OpenAIChat("test-model", base_url=f"http://127.0.0.1:{port}/v1").check()
    assert time.perf_counter() - start < 3


@needs_openai
def test_check_names_the_served_models_for_a_wrong_model() -> None:
    with FakeLLMServer() as server:
        with pytest.raises(LLMError, match=r"'gpt-5' is not served .* served: \['broken'"):
            OpenAIChat("gpt-5", base_url=server.base_url).check()
        assert server.chat_requests == 0


@needs_openai
def test_check_wants_a_key_for_openai(monkeypatch) -> None:
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(LLMError, match="needs an API key: set OPENAI_API_KEY"):
        OpenAIChat("gpt-4o-mini").check()


# -- distilled rules -----------------------------------------------------------------------------


def test_scene_features() -> None:
    belief = golden_belief()
    f = scene_features(belief, Query("ingredient_location", "onion"))
    assert f["loose_onions"] == 4 and f["asked_count"] == 4
    assert (f["asked_x"], f["asked_y"]) == (2, 4)  # the onion nearest A1 at (1, 3)
    assert f["you_hold"] == 2 and f["mate_hold"] == 3  # a tomato, a dish
    pot = scene_features(belief, POT_STATUS)
    assert pot["asked_ingredients"] == 3 and pot["asked_state"] == 2  # cooking
    assert answer(POT_STATUS, belief).option == "Cooking"


def _distill_script():
    path = Path(__file__).parents[1] / "scripts" / "distill_llm_rules.py"
    spec = importlib.util.spec_from_file_location("distill_llm_rules", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_distill_script_recovers_the_rule(tmp_path, capsys) -> None:
    pytest.importorskip("sklearn")
    rows = []
    for count in range(6):
        for you_x in (1, 5, 9):
            lp = "Definite YES" if count else "Definite NO"
            llm = "Likely YES" if count == 1 else lp  # unsure of a lone onion
            rows.append({"question_id": "ingredient_available", "variant": "onion",
                         "option": llm, "lp_option": lp,
                         "features": {"asked_count": count, "you_x": you_x}})
    rows.append({"question_id": "pot_status", "variant": "leftmost", "option": None,
                 "lp_option": "Empty", "features": {"asked_state": 0}})
    path = tmp_path / "answers.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in rows) + "\n", encoding="utf-8")
    assert _distill_script().main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "== ingredient_available (n=18, unparseable 0) ==" in out
    assert "reproduces 100.0% (18/18)" in out
    assert "LLM agrees with the LP rule on 83.3% (15/18)" in out
    assert "asked_count <= 0.50" in out and "asked_count <= 1.50" in out
    assert "you_x" not in out
    assert "'Likely YES' vs 'Definite YES': 3" in out
    assert "|--- always: (unparseable)" in out

    path.write_text('{"question_id": "pot_status"}\n', encoding="utf-8")
    assert _distill_script().main([str(path)]) == 2
    assert "line 1: missing ['variant', 'option', 'features']" in capsys.readouterr().err
