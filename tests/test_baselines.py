"""RL baselines: training entries end to end, SB3Policy, SuperSuit slots, belief channels."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")
pytest.importorskip("supersuit")

import agents  # noqa: E402
import baselines  # noqa: E402, F401  (registers "sb3")
import overcooked_po  # noqa: E402, F401
from baselines.callbacks import set_shaping_factor, shaping_factor  # noqa: E402
from baselines.config import ConfigError, known_keys, load_config, make_config  # noqa: E402
from baselines.policies import SB3Policy  # noqa: E402
from baselines.train import main, make_selfplay_vec_env, make_training_env, train  # noqa: E402
from baselines.wrappers import (  # noqa: E402
    BELIEF_CHANNELS,
    INFO_KEYS,
    BeliefObservation,
    ShapedReward,
)
from overcooked_po.core.errors import ObservationError, OvercookedPOError  # noqa: E402
from overcooked_po.envs import OvercookedPOEnv  # noqa: E402

torch.set_num_threads(1)
pytestmark = pytest.mark.filterwarnings("ignore:The `render_mode` attribute is not defined")

CONFIGS = Path(__file__).resolve().parents[1] / "baselines" / "configs"
CHECKPOINTS = Path(overcooked_po.__file__).resolve().parent / "data" / "checkpoints"
#: Small settings so that a run takes a few hundred steps.
TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "n_envs": 2, "vec_env": "dummy",
        "eval_freq": 128, "eval_episodes": 1, "checkpoint_freq": 128, "progress_bar": False,
        "horizon": 100}


def play(policy, layout: str, learner, seed: int, view: str = "D4") -> tuple[int, int]:
    """Soups delivered and ticks played in one episode of ``learner`` with the given partner
    ``policy`` playing the other seat (an episode ends early once every soup is served)."""
    env = OvercookedPOEnv(layout=layout, view=view, partner=policy)
    obs, info = env.reset(seed=seed)
    learner.reset(seed)
    soups, done = 0, False
    while not done:
        obs, _, terminated, truncated, info = env.step(learner.act(obs, info))
        soups += sum(e.kind == "delivered" for e in info["events"])
        done = terminated or truncated
    return soups, info["state"].timestep


@pytest.mark.parametrize(
    "name",
    ["ppo_astar_cramped_d4", "selfplay_cramped_d4", "recurrent_astar_cramped_d4",
     "belief_ppo_astar_cramped_v3"],
)
def test_training_entry_writes_checkpoint_that_acts(name: str, tmp_path: Path) -> None:
    cfg = load_config(CONFIGS / f"{name}.json", total_steps=256, **TINY)
    path = train(cfg, tmp_path)
    assert path == tmp_path / "model.zip" and path.is_file()
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir())[0].startswith("model_")
    evaluations = np.load(tmp_path / "eval" / "evaluations.npz")
    assert len(evaluations["timesteps"]) >= 1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["total_steps"] >= 256 and summary["steps_per_s"] > 0
    policy = agents.make_policy("sb3", path=path)
    env = OvercookedPOEnv(layout="cramped_room", view=cfg.view, partner="astar")
    obs, info = env.reset(seed=0)
    policy.reset(0)
    for _ in range(20):
        action = policy.act(obs, info)
        assert action in range(6)
        obs, *_, info = env.step(action)


def test_command_line_trains_and_resumes(tmp_path: Path) -> None:
    config = tmp_path / "tiny.json"
    values = {**json.loads((CONFIGS / "ppo_astar_cramped_d4.json").read_text()), **TINY}
    config.write_text(json.dumps(values))
    out = tmp_path / "run"
    main(["--config", str(config), "--steps", "128", "--out", str(out), "--no-progress"])
    main(["--config", str(config), "--steps", "256", "--out", str(out), "--resume",
          "--no-progress"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["total_steps"] == 256 and summary["steps_this_run"] == 128
    assert len(np.load(out / "eval" / "evaluations.npz")["timesteps"]) == 2


def test_supersuit_conversion_has_one_slot_per_agent_and_copy() -> None:
    cfg = make_config({"algo": "selfplay", "layout": "RSMM3", "n_envs": 3})
    venv = make_selfplay_vec_env(cfg)
    assert venv.num_envs == 6
    obs = venv.reset()
    assert obs.shape == (6, 27, 5, 11)
    obs, rewards, dones, infos = venv.step(np.full(6, 4))
    assert rewards.shape == (6,) and len(infos) == 6
    venv.close()


def test_shaping_factor_anneals_and_reaches_every_env() -> None:
    assert [shaping_factor(s, 100) for s in (0, 50, 100, 500)] == [1.0, 0.5, 0.0, 0.0]
    cfg = make_config({"layout": "cramped_room", "n_envs": 2, "vec_env": "dummy"})
    venv = make_training_env(cfg)
    set_shaping_factor(venv, 0.25)
    assert venv.get_attr("shaping_factor") == [0.25, 0.25]
    sp = make_selfplay_vec_env(make_config({"algo": "selfplay", "n_envs": 2}))
    set_shaping_factor(sp, 0.5)
    factors = [m.par_env.shaping_factor for m in sp.venv.venv.venv.vec_envs]
    assert factors == [0.5, 0.5]


def test_shaped_reward_is_sparse_plus_weighted_shaped() -> None:
    env = ShapedReward(OvercookedPOEnv(layout="cramped_room", partner="astar"), sparse_scale=2)
    env.set_shaping_factor(0.5)
    learner = agents.make_policy("greedy")
    learner.reset(0)
    obs, info = env.reset(seed=0)
    seen_shaped = False
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(learner.act(obs, info))
        assert reward == pytest.approx(2 * _team_sparse(info) + 0.5 * info["shaped_reward"])
        seen_shaped |= info["shaped_reward"] > 0
    assert seen_shaped and info["soups"] >= 1


def _team_sparse(info: dict) -> float:
    return float(sum(e.sparse for e in info["events"]))


def test_belief_observation_stays_in_space_and_remembers() -> None:
    env = BeliefObservation(OvercookedPOEnv(layout="RSMM3", view="V3", partner="astar"))
    space = env.observation_space
    n = len(BELIEF_CHANNELS)
    assert space.shape == (27 + n, 5, 11)
    obs, info = env.reset(seed=0)
    assert space.contains(obs)
    rng = np.random.default_rng(0)
    remembered_and_aged = False
    for _ in range(300):
        obs, _, terminated, truncated, info = env.step(int(rng.integers(6)))
        assert space.contains(obs)
        believed = obs[27:27 + 4].max(axis=0)
        ages = obs[27 + 4:].max(axis=0)
        out_of_view = info["visible_mask"] == 0
        remembered_and_aged |= bool(np.any((believed == 1) & out_of_view & (ages > 0)))
        if terminated or truncated:
            obs, info = env.reset()
    assert remembered_and_aged


def test_unknown_config_key_names_it_and_the_known_keys(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"layout": "cramped_room", "learning_rat": 0.1}))
    with pytest.raises(ConfigError) as err:
        load_config(bad)
    message = str(err.value)
    assert "'learning_rat'" in message and "learning_rate" in message
    assert all(key in message for key in known_keys())
    with pytest.raises(ConfigError, match="algo 'dqn'"):
        make_config({"algo": "dqn"})


def test_checkpoint_for_another_shape_names_both_shapes() -> None:
    policy = SB3Policy(CHECKPOINTS / "ppo_astar_cramped_room_d4.zip")
    env = OvercookedPOEnv(layout="RSMM3", partner="astar")
    obs, info = env.reset(seed=0)
    with pytest.raises(ObservationError, match=r"\(27, 4, 5\).*\(27, 5, 11\)"):
        policy.act(obs, info)
    with pytest.raises(OvercookedPOError, match="does not exist"):
        SB3Policy(CHECKPOINTS / "missing.zip")


def test_registered_by_module_path_too() -> None:
    policy = agents.make_policy(
        "baselines.policies:SB3Policy", path=CHECKPOINTS / "ppo_astar_cramped_room_d4.zip"
    )
    assert isinstance(policy, SB3Policy) and "sb3" in agents.names()


@pytest.mark.parametrize(
    "layout, checkpoint",
    [("cramped_room", "ppo_astar_cramped_room_d4.zip"), ("RSMM3", "ppo_astar_rsmm3_d4.zip")],
)
def test_shipped_checkpoint_beats_a_random_partner(layout: str, checkpoint: str) -> None:
    """Beside the A* robot, the checkpoint's team serves more soups than the random agent's
    team, or as many sooner (RSMM3 holds 5 soups, which the robot can serve alone)."""
    trained = SB3Policy(CHECKPOINTS / checkpoint, deterministic=False)
    rand = agents.make_policy("random")
    ours = np.mean([play("astar", layout, trained, seed) for seed in range(5)], axis=0)
    theirs = np.mean([play("astar", layout, rand, seed) for seed in range(5)], axis=0)
    assert (ours[0], -ours[1]) > (theirs[0], -theirs[1])


def test_importing_baselines_registers_names_without_torch() -> None:
    code = ("import sys, agents, baselines; assert 'torch' not in sys.modules; "
            "assert {'sb3', 'sb3-ppo_astar_cramped_room_d4', 'sb3-ppo_astar_rsmm3_d4'} <= "
            "set(agents.names())")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_gym_make_with_an_sb3_partner() -> None:
    env = gym.make("OvercookedPO-v0", layout="cramped_room", partner="sb3",
                   partner_kwargs={"path": CHECKPOINTS / "ppo_astar_cramped_room_d4.zip"})
    env.reset(seed=0)
    _, _, _, _, info = env.step(4)
    assert info["partner_action"] in range(6)


def test_rllib_env_wrapper_steps() -> None:
    pytest.importorskip("ray.rllib")
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "rllib_ppo", Path(__file__).resolve().parents[1] / "examples" / "rllib_ppo.py"
    )
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    env = example.make_env({"layout": "cramped_room", "view": "D4"})
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"agent_0", "agent_1"}
    for _ in range(5):
        obs, rewards, terminateds, truncateds, infos = env.step({a: 4 for a in obs})
        assert all(env.observation_space[a].contains(o) for a, o in obs.items())
    assert terminateds["__all__"] is False and set(infos["agent_0"]) == set(INFO_KEYS)
