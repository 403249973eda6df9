"""The browser study with the robot astar-assist: its speech bubble in the frames and its
messages in the episode file, each with its tick."""

from __future__ import annotations

from overcooked_po.data import read_episode
from overcooked_po.study.config import parse_config
from overcooked_po.study.game import BUBBLE_S, GameRound

CONFIG = parse_config({
    "sagat_interval_s": 2, "sagat_questions": 1, "min_answer_s": 0.5,
    "stages": [{"name": "assist", "kitchen": "RSMM3", "seconds": 6, "robot": "astar-assist",
                "robot_view": "V3", "questions": False}],
})


def test_the_robot_speaks_in_a_bubble_and_its_messages_are_recorded(tmp_path):
    r = GameRound(CONFIG, 0, "P1", tmp_path, seed=7)
    assert type(r.robot).__name__ == "AStarAssist"
    real = r.robot.pop_messages
    said = {3: [("Top-middle onion is gone", ("gone", "onion", 6, 2))]}

    def pop():
        real()
        return said.pop(r.state.timestep, [])

    r.robot.pop_messages = pop
    shown = []
    while r.step() is None:
        shown.append((r.state.timestep, r.frame().get("robot_says")))
    path = r.finish()
    hz = CONFIG.tick_hz
    with_bubble = [t for t, text in shown if text == "Top-middle onion is gone"]
    assert with_bubble == list(range(4, 3 + int(BUBBLE_S * hz)))
    assert all(text is None for t, text in shown if t not in with_bubble)
    ep = read_episode(path)
    assert [(m.t, m.sender, m.text) for m in ep.messages] == [
        (3, 0, "Top-middle onion is gone")]
    assert ep.header["meta"]["robot"]["name"] == "astar-assist"
    assert ep.verify() == []


def _assist_config(**keys):
    return parse_config({"stages": [{"name": "assist", "kitchen": "RSMM3", "seconds": 6,
                                     "robot": "astar-assist", **keys}]})


def test_a_stage_sets_telling_helping_and_the_message_budget_of_its_robot(tmp_path):
    config = _assist_config(robot_telling=False, robot_messages_per_min=2)
    r = GameRound(config, 0, "P1", tmp_path, seed=7)
    assert (r.robot.telling, r.robot.helping, r.robot.budget_per_min) == (False, True, 2.0)
    while r.step() is None:
        pass
    robot = read_episode(r.finish()).header["meta"]["robot"]
    assert (robot["telling"], robot["helping"], robot["budget_per_min"]) == (False, True, 2.0)
    # the defaults: both means on, 4 messages a minute
    r = GameRound(_assist_config(), 0, "P2", tmp_path, seed=7)
    assert (r.robot.telling, r.robot.helping, r.robot.budget_per_min) == (True, True, 4.0)


def test_conditions_compare_telling_with_helping_by_condition(tmp_path):
    config = parse_config({
        "stages": [{"name": "assist", "kitchen": "RSMM3", "seconds": 6,
                    "robot": "astar-assist"}],
        "conditions": [{"name": "tell", "robot_helping": False},
                       {"name": "help", "robot_telling": False},
                       {"name": "none", "robot": "astar"}]})
    # an astar-assist key reaches the astar-assist stages only
    mixed = parse_config({
        "stages": [{"name": "intro", "kitchen": "RSMM1", "seconds": 6},
                   {"name": "assist", "kitchen": "RSMM3", "seconds": 6,
                    "robot": "astar-assist"}],
        "conditions": [{"name": "tell", "robot_helping": False}]})
    intro, assist = mixed.stages_for("tell")
    assert (intro.robot, assist.robot, assist.robot_helping) == ("astar", "astar-assist", False)
    assert config.stage(0, "tell").robot_helping is False
    assert config.stage(0, "help").robot_telling is False
    r = GameRound(config, 0, "P1", tmp_path, seed=7, condition="help")
    assert (r.robot.telling, r.robot.helping) == (False, True)


def test_assist_keys_are_refused_for_another_robot_or_out_of_range():
    import pytest

    from overcooked_po.study.config import ConfigError

    with pytest.raises(ConfigError, match=r"stages\[0\]: key 'robot_telling' applies only to "
                                          r"robot = \"astar-assist\", not 'astar'"):
        parse_config({"stages": [{"name": "a", "kitchen": "RSMM3", "seconds": 6,
                                  "robot_telling": False}]})
    with pytest.raises(ConfigError, match=r"'robot_messages_per_min' = -1.0 must be messages "
                                          r"per minute \(0 to 600\)"):
        _assist_config(robot_messages_per_min=-1)
    with pytest.raises(ConfigError, match=r"'robot_helping' = 'no' must be true or false"):
        _assist_config(robot_helping="no")
    with pytest.raises(ConfigError, match=r"conditions\[0\]: key 'robot_helping' applies only"):
        parse_config({"stages": [{"name": "a", "kitchen": "RSMM3", "seconds": 6}],
                      "conditions": [{"name": "c", "robot_helping": False}]})
