"""Multi-agent PPO with RLlib on the PettingZoo env: one policy shared by both cooks.

    pip install "overcooked_po[ray]"
    python examples/rllib_ppo.py --layout cramped_room --view D4 --iterations 20 --out runs/rllib
    python examples/rllib_ppo.py --restore runs/rllib --iterations 10   # 10 more iterations

RLlib's ``ParallelPettingZooEnv`` wraps ``overcooked_po.parallel_env``. Each agent's reward is
the team's sparse reward plus ``--shaping`` times its own shaped reward; observations are the
grid tensors flattened to vectors (RLlib's default MLP), and infos keep only
``baselines.wrappers.INFO_KEYS``. After training, the algorithm (weights, optimiser, counters,
settings) is saved to ``OUT/checkpoint``; ``--restore DIR`` loads ``DIR/checkpoint`` and goes on
training with its settings (saving to ``DIR`` unless ``--out`` says otherwise).
Add ``--env-runners N`` to collect experience on N worker processes (or on a Ray cluster:
call ``ray.init(address=...)`` before :func:`main`, whose Ray session is then used and left
running). Without Ray it prints the install command and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from baselines.wrappers import ShapedParallelReward, SlimParallelInfo
from overcooked_po import parallel_env
from overcooked_po.core.errors import OvercookedPOError

ENV_NAME = "overcooked_po"
INSTALL = 'pip install "overcooked_po[ray]"'
POLICY = "shared"
CHECKPOINT = "checkpoint"


class FlatObservations(BaseParallelWrapper):
    """Grid observations flattened to float32 vectors."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self._spaces = {
            a: gymnasium.spaces.flatten_space(env.observation_space(a))
            for a in env.possible_agents
        }

    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        return self._spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple:
        obs, infos = self.env.reset(seed=seed, options=options)
        return self._flat(obs), infos

    def step(self, actions: dict) -> tuple:
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return self._flat(obs), rewards, terms, truncs, infos

    @staticmethod
    def _flat(obs: dict) -> dict:
        return {a: np.ravel(o) for a, o in obs.items()}


def make_env(config: dict[str, Any]) -> Any:
    """The RLlib env of an ``env_config`` (keys ``layout``, ``view``, ``shaping``)."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    par = parallel_env(layout=config.get("layout", "cramped_room"),
                       views=config.get("view", "D4"))
    shaped = ShapedParallelReward(par)
    shaped.set_shaping_factor(config.get("shaping", 1.0))
    return ParallelPettingZooEnv(FlatObservations(SlimParallelInfo(shaped)))


def build_algo(layout: str, view: str, shaping: float, env_runners: int, batch: int) -> Any:
    """A PPO algorithm with one policy (``shared``) for both agents; ``batch``: env steps
    (ticks x agents) per training iteration."""
    from ray.rllib.algorithms.ppo import PPOConfig

    config = (
        PPOConfig()
        .environment(ENV_NAME, env_config={"layout": layout, "view": view, "shaping": shaping})
        .env_runners(num_env_runners=env_runners)
        .multi_agent(policies={POLICY}, policy_mapping_fn=lambda agent_id, *a, **k: POLICY)
        .training(lr=5e-4, gamma=0.99, train_batch_size_per_learner=batch,
                  minibatch_size=min(128, batch))
    )
    return config.build_algo()


def greedy_action(algo: Any, observation: np.ndarray) -> int:
    """The shared policy's most likely action for one flattened observation."""
    import torch

    module = algo.get_module(POLICY)
    with torch.no_grad():
        out = module.forward_inference({"obs": torch.as_tensor(observation[None])})
    return int(out["action_dist_inputs"][0].argmax())


def main(argv: list[str] | None = None) -> int:
    """Train, print the mean episode return after each iteration and save the algorithm to
    ``OUT/checkpoint``; returns the exit status (2: Ray is not installed, or a bad argument)."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--layout", default="cramped_room")
    parser.add_argument("--view", default="D4")
    parser.add_argument("--shaping", type=float, default=1.0,
                        help="weight of the shaped reward (0 = sparse only)")
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--batch", type=int, default=4000,
                        help="env steps (ticks x agents) per iteration (default 4000)")
    parser.add_argument("--env-runners", type=int, default=0)
    parser.add_argument("--out", metavar="DIR",
                        help="run folder; the algorithm is saved to DIR/checkpoint (default: "
                        "the --restore folder, else runs/rllib_ppo)")
    parser.add_argument("--restore", metavar="DIR",
                        help="go on from the run folder DIR (DIR/checkpoint), with its "
                        "settings; --layout, --view, --shaping and --batch are then ignored")
    args = parser.parse_args(argv)
    if args.iterations < 1 or args.env_runners < 0 or args.batch < 1:
        parser.error("--iterations and --batch must be >= 1 and --env-runners >= 0")
    restore = None
    if args.restore is not None:
        restore = Path(args.restore).resolve() / CHECKPOINT
        if not restore.is_dir():
            return _refuse(f"--restore {args.restore!r}: no {CHECKPOINT}/ folder in it; give "
                           "a run folder written by --out")
    else:
        try:
            parallel_env(layout=args.layout, views=args.view)
        except OvercookedPOError as e:
            return _refuse(str(e))
    out = Path(args.out or args.restore or "runs/rllib_ppo").resolve()
    if out.exists() and not out.is_dir():
        return _refuse(f"--out {str(out)!r} is a file; give a folder")
    try:
        import ray
        from ray.rllib.algorithms.algorithm import Algorithm
        from ray.tune.registry import register_env
    except ImportError as e:
        print(f"rllib_ppo.py needs Ray RLlib ({e}); install it with: {INSTALL}", file=sys.stderr)
        return 2

    started = not ray.is_initialized()
    if started:
        ray.init(address="local", num_cpus=max(2, args.env_runners + 1),
                 include_dashboard=False)
    register_env(ENV_NAME, make_env)
    if restore is None:
        algo = build_algo(args.layout, args.view, args.shaping, args.env_runners, args.batch)
    else:
        algo = Algorithm.from_checkpoint(str(restore))
        print(f"restored {restore} at iteration {algo.iteration}")
    for _ in range(args.iterations):
        result = algo.train()
        ret = result.get("env_runners", {}).get("episode_return_mean", float("nan"))
        print(f"iteration {algo.iteration}: episode return {ret:.1f}")
    out.mkdir(parents=True, exist_ok=True)
    print("checkpoint:", algo.save_to_path(str(out / CHECKPOINT)))
    algo.stop()
    if started:
        ray.shutdown()
    return 0


def _refuse(message: str) -> int:
    print(f"rllib_ppo.py: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
