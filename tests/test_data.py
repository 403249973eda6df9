"""Episode files and studies: writing, reading, replay, the Recorder, load_study, validation."""

import gzip
import json
from pathlib import Path

import gymnasium
import jsonschema
import numpy as np
import pytest

import overcooked_po
from overcooked_po.core import STAY, GameState, Obj, OvercookedPOError, make_layout, step
from overcooked_po.data import (
    DataError,
    EpisodeWriter,
    Recorder,
    SARecord,
    layout_from_json,
    layout_to_json,
    load_schema,
    load_study,
    read_episode,
    validate_file,
)
from overcooked_po.data.validate import main as validate_main
from overcooked_po.layouts import load

N, S, E, W, DO = 0, 1, 2, 3, 5  # DO: interact

# cramped_room: agent 0 takes a dish; agent 1 puts three onions in the pot and starts it;
# agent 0 plates the ready soup and delivers it. Every event kind but "drop" happens.
_A1 = [W, N, DO] + [E, E, DO, W, N, DO] * 2 + [DO, E]
CRAMPED_SCRIPT = (
    [(S, E), (DO, DO)] + [(STAY, a) for a in _A1]
    + [(N, STAY), (E, STAY), (N, STAY)] + [(STAY, STAY)] * 16
    + [(DO, STAY), (S, STAY), (E, STAY), (S, STAY), (DO, STAY)]
)

POT_OPTIONS = ["Finished cooking", "Cooking", "1-2 ingredients", "Empty", "No idea"]


def start_state(layout):
    """The layout's start, plus (RSMM3) a soup 10 ticks from ready in the left pot."""
    state = layout.initial_state()
    if layout.name == "RSMM3":
        objects = dict(state.objects)
        objects[(1, 0)] = Obj(state.next_id, "soup", ("onion", "onion", "tomato"), 40, 50)
        state = GameState(state.players, objects, 0, state.next_id + 1)
    return state


def play(path, layout_name="cramped_room", ticks=200, seed=0, snapshot_every=7,
         participant="P1", **options):
    """Write an episode of scripted (cramped_room) then random play; return the states."""
    layout = load(layout_name)
    state = start_state(layout)
    states = [state]
    rng = np.random.default_rng(seed)
    script = CRAMPED_SCRIPT if layout_name == "cramped_room" else []
    writer = EpisodeWriter(path, layout, state, participant=participant, seed=seed,
                           snapshot_every=snapshot_every, views={"agent_0": "O4"},
                           agents={"agent_0": "random", "agent_1": "random"}, **options)
    for t in range(ticks):
        if t < len(script):
            actions = script[t]
        else:
            actions = rng.choice(6, size=2, p=[0.15, 0.15, 0.15, 0.15, 0.05, 0.35]).tolist()
        state, events = step(layout, state, actions)
        writer.tick(actions, events, state)
        states.append(state)
    writer.close()
    return states


def write_lines(path, records):
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def records(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines()]


# -- format and replay -------------------------------------------------------------------------
def test_round_trip_keeps_header_actions_events_and_sa(tmp_path):
    path = tmp_path / "ep.jsonl"
    layout = load("cramped_room")
    state = layout.initial_state()
    writer = EpisodeWriter(path, layout, state, participant="P7", seed=11,
                           views={"agent_0": "O4", "agent_1": "D4"},
                           agents={"agent_0": "astar", "agent_1": "human"},
                           meta={"condition": "O4"})
    all_events = []
    for actions in CRAMPED_SCRIPT:
        state, events = step(layout, state, actions)
        writer.tick(actions, events, state)
        all_events.append(events)
    writer.sa(30, "pot_status", "leftmost", POT_OPTIONS, "Cooking", 3.25, 1)
    writer.sa(30, "soups_remaining", None, ["No soups", "No idea"], None, None, 1,
              meta={"level": 2})
    writer.close()

    ep = read_episode(path)
    h = ep.header
    assert (h["participant"], h["layout"], h["seed"], h["fps"]) == ("P7", "cramped_room", 11, 10)
    assert h["views"] == {"agent_0": "O4", "agent_1": "D4"}
    assert h["agents"] == {"agent_0": "astar", "agent_1": "human"}
    assert h["meta"] == {"condition": "O4"} and h["version"] == 1
    assert ep.actions.shape == (len(CRAMPED_SCRIPT), 2)
    assert ep.actions.tolist() == [list(a) for a in CRAMPED_SCRIPT]
    assert ep.events == all_events
    assert ep.sa == [
        SARecord(30, "pot_status", "leftmost", tuple(POT_OPTIONS), "Cooking", 3.25, 1, {}),
        SARecord(30, "soups_remaining", None, ("No soups", "No idea"), None, None, 1,
                 {"level": 2}),
    ]
    assert ep.end == {"type": "end", "t": len(CRAMPED_SCRIPT), "score": 20, "reason":
                      "interrupted"}
    assert ep.score == 20 and not ep.truncated and ep.problems == []
    assert ep.state_at(ep.n_ticks) == state


@pytest.mark.parametrize("layout_name", ["RSMM3", "cramped_room"])
def test_replay_reproduces_every_stored_state_exactly(tmp_path, layout_name):
    path = tmp_path / "ep.jsonl"
    states = play(path, layout_name, ticks=150, snapshot_every=7)
    ep = read_episode(path)
    assert sorted(ep.state_dicts) == [*range(0, 150, 7), 150]
    kinds = {e.kind for tick in ep.events for e in tick}
    expected = {"pickup", "drop", "ready"} | ({"potted", "cook_start", "plated", "delivered"}
                                             if layout_name == "cramped_room" else set())
    assert expected <= kinds
    replayed = list(ep.replay())
    assert [t for t, _, _ in replayed] == list(range(151))
    for t, state, events in replayed:
        assert state == states[t]  # GameState equality: ids, next_id, timestep included
        assert ep.state_at(t) == state  # from the nearest snapshot
        if t:
            assert events == ep.events[t - 1]
    for t, snapshot in ep.states.items():
        assert snapshot == states[t]
    assert ep.verify() == []


def test_state_at_returns_an_independent_state(tmp_path):
    path = tmp_path / "ep.jsonl"
    play(path, ticks=20)
    ep = read_episode(path)
    state = ep.state_at(14)  # a snapshot tick
    state.objects.clear()
    assert ep.state_at(14).objects == ep.states[14].objects != {}
    with pytest.raises(DataError, match=r"tick 21 is out of range; this episode has ticks 0\.\.20"):
        ep.state_at(21)


def test_gzip_files_are_written_and_read(tmp_path):
    plain, packed = tmp_path / "a.jsonl", tmp_path / "a.jsonl.gz"
    play(plain, ticks=60)
    states = play(packed, ticks=60)
    assert packed.read_bytes()[:2] == b"\x1f\x8b"
    a, b = read_episode(plain), read_episode(packed)
    assert np.array_equal(a.actions, b.actions) and a.events == b.events
    assert b.state_at(60) == states[60] and not b.truncated and b.verify() == []


def test_layout_settings_rebuild_overridden_and_custom_layouts(tmp_path):
    layout = load("cramped_room", horizon=50)
    assert layout_to_json(layout) == ("cramped_room", {"horizon": 50})
    custom = make_layout("corridor", ["XoPXdX", "X1  2S", "XXXXXX"], cook_time=5,
                         recipe_values={("onion",): 7})
    name, settings = layout_to_json(custom)
    rebuilt = layout_from_json(name, json.loads(json.dumps(settings)))
    for f in custom.__dataclass_fields__:
        assert getattr(rebuilt, f) == getattr(custom, f), f
    path = tmp_path / "custom.jsonl"
    state = custom.initial_state()
    with EpisodeWriter(path, custom, state, participant="P1") as writer:
        for actions in [(N, STAY), (DO, STAY), (E, STAY), (N, STAY), (DO, STAY)]:
            state, events = step(custom, state, actions)
            writer.tick(actions, events, state)
    ep = read_episode(path)
    assert ep.layout.recipe_value(("onion",)) == 7
    assert ep.state_at(5) == state and ep.verify() == []


def test_sa_answers_must_be_options_and_ticks_recorded(tmp_path):
    layout = load("RSMM3")
    writer = EpisodeWriter(tmp_path / "ep.jsonl", layout, layout.initial_state(), participant="P")
    with pytest.raises(DataError, match="'Maybe' is not one of the options"):
        writer.sa(0, "pot_status", "leftmost", POT_OPTIONS, "Maybe", 1.0, 1)
    with pytest.raises(DataError, match=r"t=5: only ticks 0\.\.0 are recorded"):
        writer.sa(5, "pot_status", "leftmost", POT_OPTIONS, "Empty", 1.0, 1)
    writer.close()


def test_writer_never_replaces_a_file_unless_asked(tmp_path):
    path = tmp_path / "ep.jsonl"
    play(path, ticks=3)
    with pytest.raises(DataError, match="exists already"):
        play(path, ticks=3)
    play(path, ticks=5, overwrite=True)
    assert read_episode(path).n_ticks == 5


# -- the Recorder --------------------------------------------------------------------------------
def test_recorder_writes_each_episode_of_the_parallel_env(tmp_path):
    env = Recorder(overcooked_po.parallel_env("RSMM3", views={"agent_0": "V3"}, horizon=40),
                   tmp_path, participant="P03", snapshot_every=10,
                   agent_names={"agent_0": "random", "agent_1": "human"})
    rng = np.random.default_rng(5)
    _, infos = env.reset(seed=5)
    states = [infos["agent_0"]["state"]]
    while env.agents:
        _, _, _, _, infos = env.step({a: rng.integers(6) for a in env.agents})
        states.append(infos["agent_0"]["state"])
    env.record_sa(40, "agent_location", "teammate", ["Top Left", "No idea"], "No idea", 1.5, 1)
    env.reset(seed=6)
    for _ in range(3):
        env.step({a: STAY for a in env.agents})
    env.close()

    first, second = env.paths
    assert first.name == "P03_RSMM3_000.jsonl" and second.name == "P03_RSMM3_001.jsonl"
    ep = read_episode(first)
    assert ep.header["views"] == {"agent_0": "V3", "agent_1": "D4"}
    assert ep.header["agents"] == {"agent_0": "random", "agent_1": "human"}
    assert ep.header["layout_settings"] == {"horizon": 40} and ep.layout.horizon == 40
    assert ep.end["reason"] == "horizon" and ep.n_ticks == 40
    assert [s for _, s, _ in ep.replay()] == states
    assert ep.sa[0].answer == "No idea" and validate_file(first) == []
    assert read_episode(second).end == {"type": "end", "t": 3, "score": 0,
                                        "reason": "interrupted"}


def test_recorder_file_name_numbering(tmp_path):
    env = Recorder(overcooked_po.parallel_env("cramped_room", horizon=2), tmp_path / "s.jsonl.gz")
    for _ in range(2):
        env.reset()
        while env.agents:
            env.step({a: STAY for a in env.agents})
    env.close()
    assert [p.name for p in env.paths] == ["s.jsonl.gz", "s-1.jsonl.gz"]
    assert all(read_episode(p).end["reason"] == "horizon" for p in env.paths)


def test_recorder_inside_the_gymnasium_env(tmp_path):
    env = gymnasium.make("OvercookedPO-v0", layout="cramped_room", horizon=25, partner="random")
    env.unwrapped.par = recorder = Recorder(env.unwrapped.par, tmp_path, participant="G")
    env.reset(seed=2)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
    env.close()
    ep = read_episode(recorder.paths[0])
    assert ep.n_ticks == 25 and ep.end["reason"] == "horizon" and ep.verify() == []


class ActionDroppingEnv(overcooked_po.OvercookedPOParallelEnv):
    """Applies STAY whatever it is given, so its episodes cannot be replayed from the actions."""

    def step(self, actions):
        return super().step({a: STAY for a in actions})


def test_recorder_refuses_an_env_that_does_not_apply_the_actions(tmp_path):
    env = Recorder(ActionDroppingEnv("cramped_room"), tmp_path)
    env.reset()
    env.step({"agent_0": STAY, "agent_1": STAY})
    with pytest.raises(DataError, match=r"did not apply the joint action \[0, 4\] at tick 1"):
        env.step({"agent_0": N, "agent_1": STAY})
    env.close()


def test_record_sa_needs_an_episode(tmp_path):
    env = Recorder(overcooked_po.parallel_env("cramped_room"), tmp_path)
    with pytest.raises(DataError, match="call reset"):
        env.record_sa(0, "pot_status", None, POT_OPTIONS, None, None, 1)


# -- bad files and studies ------------------------------------------------------------------------
def make_study(root, participants=("P1", "P2", "P10"), layouts=("RSMM3", "RSMM4")):
    for p in participants:
        for name in layouts:
            play(root / p / f"{name}.jsonl", name, ticks=30, participant=p)


def test_load_study_reads_participants_by_layouts(tmp_path):
    make_study(tmp_path)
    study = load_study(tmp_path)
    assert study.participants == ["P1", "P2", "P10"]
    assert study.layouts == ["RSMM3", "RSMM4"]
    assert len(study) == 6 and study.problems == []
    ep = study.episodes["P10", "RSMM4"]
    assert (ep.participant, ep.layout_name, ep.n_ticks) == ("P10", "RSMM4", 30)
    assert [(e.participant, e.layout_name) for e in study][:2] == [("P1", "RSMM3"),
                                                                    ("P1", "RSMM4")]


def test_corrupt_line_is_reported_with_file_and_line_and_the_rest_loads(tmp_path):
    make_study(tmp_path)
    bad = tmp_path / "P2" / "RSMM3.jsonl"
    lines = bad.read_text().splitlines()
    lines[9] = lines[9][:-5]  # line 10
    bad.write_text("\n".join(lines) + "\n")

    with pytest.raises(DataError) as info:
        read_episode(bad)
    assert info.value.file == str(bad) and info.value.line == 10
    assert str(info.value).startswith(f"{bad}, line 10: invalid JSON")
    study = load_study(tmp_path)
    assert len(study) == 5 and ("P2", "RSMM3") not in study.episodes
    assert [(p.file, p.line, p.severity) for p in study.problems] == [(str(bad), 10, "error")]
    errors = [p for p in validate_file(bad) if p.severity == "error"]
    assert [(p.file, p.line) for p in errors] == [(str(bad), 10)]


def test_truncated_file_loads_marked_truncated(tmp_path):
    path = tmp_path / "ep.jsonl"
    states = play(path, ticks=40)
    text = path.read_text()
    cut = text[: text.index('{"type":"tick","t":25') + 12]  # ticks 0..24, then half a line
    path.write_text(cut)
    ep = read_episode(path)
    assert ep.truncated and ep.end is None and ep.n_ticks == 25
    assert [p.severity for p in ep.problems] == ["warning", "warning"]
    assert "line" not in str(ep.problems[1]) and "no end record" in ep.problems[1].message
    assert ep.problems[0].line == cut.count("\n") + 1 and "cut off" in ep.problems[0].message
    assert ep.state_at(25) == states[25] and ep.verify() == []
    assert ep.score == sum(e.sparse for t in ep.events for e in t)
    study = load_study(tmp_path)
    assert study.episodes["P1", "cramped_room"].truncated and study.errors == []


def test_truncated_gzip_file_loads_marked_truncated(tmp_path):
    path = tmp_path / "ep.jsonl.gz"
    layout = load("cramped_room")
    state = layout.initial_state()
    states = [state]
    writer = EpisodeWriter(path, layout, state, participant="P1", snapshot_every=10)
    for actions in CRAMPED_SCRIPT[:25]:
        state, events = step(layout, state, actions)
        writer.tick(actions, events, state)
        states.append(state)
    on_disk = path.read_bytes()  # what a crash would leave: flushed up to the snapshot at 20
    writer.close()
    path.write_bytes(on_disk)
    ep = read_episode(path)
    assert ep.truncated and ep.end is None and ep.n_ticks == 20
    assert ep.state_at(20) == states[20] and ep.verify() == []
    assert [p.message for p in ep.problems] == [
        "the gzip stream ends early (file truncated)",
        "no end record: the episode stops after 20 ticks (file truncated)",
    ]


def test_other_format_version_is_a_clear_error(tmp_path):
    make_study(tmp_path, participants=("P1",))
    path = tmp_path / "P1" / "RSMM3.jsonl"
    rec = records(path)
    rec[0]["version"] = 2
    write_lines(path, rec)
    message = (f"{path}, line 1: format version 2 is not supported; this version of "
               "overcooked_po reads version 1")
    with pytest.raises(DataError) as info:
        read_episode(path)
    assert str(info.value) == message
    study = load_study(tmp_path)
    assert list(study.episodes) == [("P1", "RSMM4")]
    assert [str(p) for p in study.problems] == [f"{path}:1: error: {message.split(': ', 1)[1]}"]


@pytest.mark.parametrize("content, message", [
    ('{"hello": 1}\n', "not an episode record"),
    ('{"type": "tick", "t": 0, "actions": [4, 4], "events": []}\n', "missing header"),
    ('{"type": "header", "format": "other"}\n', "not an overcooked_po.episode file"),
    ("", "empty file"),
])
def test_files_of_another_format_are_rejected(tmp_path, content, message):
    path = tmp_path / "x.jsonl"
    path.write_text(content)
    with pytest.raises(DataError, match=message) as info:
        read_episode(path)
    assert isinstance(info.value, OvercookedPOError) and info.value.file == str(path)


def test_plain_text_named_gz_is_reported(tmp_path):
    path = tmp_path / "x.jsonl.gz"
    path.write_text('{"type": "header"}\n')
    with pytest.raises(DataError, match="not a gzip file"):
        read_episode(path)


def test_missing_or_empty_study_folder(tmp_path):
    with pytest.raises(DataError, match="'.*nowhere' does not exist"):
        load_study(tmp_path / "nowhere")
    with pytest.raises(DataError, match=r"no episode files \(\*\.jsonl, \*\.jsonl\.gz\) found"):
        load_study(tmp_path)
    with pytest.raises(DataError, match="no such episode file"):
        read_episode(tmp_path / "nowhere.jsonl")


def _three_actions(rec):
    for r in rec:
        if r["type"] == "tick":
            r["actions"].append(4)


def _three_actions_no_agent_list(rec):
    _three_actions(rec)
    rec[0]["agents"] = {}


def _player_on_a_counter(rec):
    rec[1]["state"]["players"][0]["position"] = [0, 0]


def _unknown_layout(rec):
    rec[0]["layout"] = "nosuch"


@pytest.mark.parametrize("spoil, line, message", [
    (_three_actions, 3, "tick 0: 3 actions, expected 2 (one per agent)"),
    (_three_actions_no_agent_list, 3, "tick 0: 3 actions, expected 2 (one per agent)"),
    (_player_on_a_counter, 2, "state at t=0 does not fit layout 'cramped_room': player 0 "
                              "position (0, 0) is not a floor cell"),
    (_unknown_layout, 1, "cannot rebuild the layout: layout 'nosuch' is not built in"),
])
def test_files_that_do_not_fit_the_engine_are_listed(tmp_path, spoil, line, message):
    play(tmp_path / "good.jsonl", ticks=10)
    rec = records(tmp_path / "good.jsonl")
    spoil(rec)
    bad = tmp_path / "bad.jsonl"
    write_lines(bad, rec)
    study = load_study(tmp_path)
    assert len(study) == 1 and study.episodes["P1", "cramped_room"].path.name == "good.jsonl"
    [problem] = study.problems
    assert (problem.file, problem.line) == (str(bad), line)
    assert problem.message.startswith(message)
    assert validate_file(bad)[0] == problem


def test_a_second_episode_of_the_same_round_is_listed(tmp_path):
    play(tmp_path / "a.jsonl", ticks=5)
    play(tmp_path / "b.jsonl", ticks=6)
    study = load_study(tmp_path)
    assert study.episodes["P1", "cramped_room"].n_ticks == 5
    assert len(study.problems) == 1 and study.problems[0].file == str(tmp_path / "b.jsonl")
    assert "a second episode" in study.problems[0].message


# -- schema and validator --------------------------------------------------------------------------
def test_written_records_match_the_json_schema(tmp_path):
    path = tmp_path / "ep.jsonl"
    play(path, ticks=60)
    with EpisodeWriter(tmp_path / "sa.jsonl", load("RSMM3"), load("RSMM3").initial_state(),
                       participant="P") as writer:
        writer.sa(0, "pot_status", "leftmost", POT_OPTIONS, "Empty", 2.0, 1, meta={"x": 1})
    schema = load_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    recs = records(path) + records(tmp_path / "sa.jsonl")
    assert {r["type"] for r in recs} == {"header", "state", "tick", "sa", "end"}
    for rec in recs:
        validator.validate(rec)
    bad = [
        {**recs[0], "version": "1"},
        {"type": "tick", "t": 3, "actions": [4, 7], "events": []},
        {"type": "tick", "t": 3, "actions": [4, 4], "events": [["potted", 0, 1, [2, 0]]]},
        {"type": "end", "t": 3, "score": 0, "reason": "tired"},
        {"type": "sa", "t": 1, "question": "q", "options": [], "answer": None},
        {"type": "lunch"},
    ]
    for rec in bad:
        assert not validator.is_valid(rec), rec


def test_validator_lists_every_bad_line(tmp_path):
    path = tmp_path / "ep.jsonl"
    play(path, ticks=30)
    rec = records(path)
    rec[5]["actions"] = [4, 9]  # line 6
    rec[8]["extra"] = True  # line 9
    rec[12]["events"] = [["exploded", 0, 1, [1, 1], None, 0, 0]]  # line 13
    write_lines(path, rec)
    problems = validate_file(path)
    assert [(p.line, p.severity) for p in problems] == [(6, "error"), (9, "error"), (13, "error")]
    assert "actions [4, 9]" in problems[0].message
    assert "unknown key(s) 'extra'" in problems[1].message


def test_validator_replays_and_finds_a_tampered_state(tmp_path):
    path = tmp_path / "ep.jsonl"
    play(path, ticks=30)
    rec = records(path)
    line = next(i for i, r in enumerate(rec) if r["type"] == "state" and r["t"] == 21)
    rec[line]["state"]["players"][0]["orientation"] = [0, -1]
    rec[line]["state"]["players"][1]["orientation"] = [0, -1]
    write_lines(path, rec)
    problems = validate_file(path)
    assert len(problems) == 1 and problems[0].line == line + 1
    assert "state at t=21 differs from the replay: players" in problems[0].message
    assert validate_file(path, replay=False) == []
    assert len(load_study(tmp_path, verify=False)) == 1
    with pytest.raises(DataError, match="is not a folder; load_study reads a folder"):
        load_study(tmp_path / "ep.jsonl")
    study = load_study(tmp_path)
    assert len(study) == 0 and study.problems == problems


def test_validate_command_line(tmp_path, capsys):
    play(tmp_path / "good.jsonl", ticks=10)
    assert validate_main([str(tmp_path)]) == 0
    assert "1 file(s) checked: 1 usable (0 with warnings), 0 with errors" in capsys.readouterr().out
    (tmp_path / "bad.jsonl").write_text('{"type": "header", "format": "overcooked_po.episode", '
                                        '"version": 3}\n')
    assert validate_main([str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert f"{tmp_path / 'bad.jsonl'}:1: error: format version 3 is not supported" in out
    assert validate_main([str(tmp_path / "missing")]) == 2
    with gzip.open(tmp_path / "cut.jsonl.gz", "wb") as f:
        f.write((tmp_path / "good.jsonl").read_bytes()[:-20])
    assert validate_main(["-q", str(tmp_path / "cut.jsonl.gz")]) == 0
