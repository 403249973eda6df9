"""Multi-agent PPO with RLlib on the PettingZoo env: one policy shared by both cooks.

    pip install "overcooked_po[ray]"
    python examples/rllib_ppo.py --layout cramped_room --view D4 --iterations 20

RLlib's ``ParallelPettingZooEnv`` wraps ``overcooked_po.parallel_env``. Each agent's reward is
the team's sparse reward plus ``--shaping`` times its own shaped reward; observations are the
grid tensors flattened to vectors (RLlib's default MLP), and infos keep only
``baselines.wrappers.INFO_KEYS``.
Add ``--env-runners N`` to collect experience on N worker processes (or on a Ray cluster with
``ray.init(address=...)``). Without Ray it prints the install command and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import gymnasium
import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from baselines.wrappers import ShapedParallelReward, SlimParallelInfo
from overcooked_po import parallel_env

ENV_NAME = "overcooked_po"
INSTALL = 'pip install "overcooked_po[ray]"'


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


def main(argv: list[str] | None = None) -> int:
    """Train and print the mean episode return after each iteration; returns the exit status
    (2: Ray is not installed, or a bad argument)."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--layout", default="cramped_room")
    parser.add_argument("--view", default="D4")
    parser.add_argument("--shaping", type=float, default=1.0,
                        help="weight of the shaped reward (0 = sparse only)")
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--env-runners", type=int, default=0)
    args = parser.parse_args(argv)
    if args.iterations < 1 or args.env_runners < 0:
        parser.error("--iterations must be >= 1 and --env-runners >= 0")
    try:
        import ray
        from ray.rllib.algorithms.ppo import PPOConfig
        from ray.tune.registry import register_env
    except ImportError as e:
        print(f"rllib_ppo.py needs Ray RLlib ({e}); install it with: {INSTALL}", file=sys.stderr)
        return 2

    ray.init(num_cpus=max(2, args.env_runners + 1))
    register_env(ENV_NAME, make_env)
    config = (
        PPOConfig()
        .environment(ENV_NAME, env_config={"layout": args.layout, "view": args.view,
                                           "shaping": args.shaping})
        .env_runners(num_env_runners=args.env_runners)
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *a, **k: "shared")
        .training(lr=5e-4, gamma=0.99, train_batch_size_per_learner=4000)
    )
    algo = config.build_algo()
    for i in range(args.iterations):
        result = algo.train()
        ret = result.get("env_runners", {}).get("episode_return_mean", float("nan"))
        print(f"iteration {i + 1}: episode return {ret:.1f}")
    print("checkpoint:", algo.save().checkpoint.path)
    algo.stop()
    ray.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
