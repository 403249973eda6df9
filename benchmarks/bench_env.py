"""Speed of ``parallel_env.step``: steps per second with observations for both agents.

    python benchmarks/bench_env.py                      # cramped_room and RSMM3, grid + symbolic
    python benchmarks/bench_env.py --layouts RSMM5 --steps 20000 --repeat 5

Seeded random joint actions are drawn first; only the ``step`` calls are timed (resets are
not). Each figure is the best of ``--repeat`` runs; machines here are shared and noisy.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from overcooked_po import parallel_env  # noqa: E402


def time_parallel_env(
    layout: str,
    actions: Sequence[Sequence[int]],
    horizon: int,
    repeat: int = 1,
    obs_type: str = "grid",
    views: str | None = None,
) -> float:
    """Best-of-``repeat`` seconds per ``parallel_env.step`` over the joint ``actions`` (one
    index per agent each), resetting every ``horizon`` steps (ticks) and when an episode ends.
    Views default to D4 for every agent."""
    env = parallel_env(layout, views=views, horizon=horizon, obs_type=obs_type)
    agents = env.possible_agents
    joint = [dict(zip(agents, (int(a) for a in action), strict=True)) for action in actions]
    best = float("inf")
    for _ in range(repeat):
        total = 0.0
        for start in range(0, len(joint), horizon):
            env.reset(seed=start)
            chunk = joint[start : start + horizon]
            i = 0
            while i < len(chunk):
                t0 = time.perf_counter()
                for a in chunk[i:]:
                    env.step(a)
                    i += 1
                    if not env.agents:
                        break
                total += time.perf_counter() - t0
                env.reset()
        best = min(best, total / len(joint))
    return best


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layouts", nargs="+", default=["cramped_room", "RSMM3"])
    parser.add_argument("--obs-types", nargs="+", default=["grid", "symbolic"])
    parser.add_argument("--steps", type=int, default=10000)
    parser.add_argument("--horizon", type=int, default=None,
                        help="episode length in ticks (default: each layout's)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(f"parallel_env.step, {args.steps} seeded random joint actions, D4 views, "
          f"best of {args.repeat}")
    print(f"{'layout':16} {'obs':9} {'us/step':>8} {'steps/s':>9}")
    for name in args.layouts:
        env = parallel_env(name)
        horizon = args.horizon or env.horizon
        rng = np.random.default_rng(args.seed)
        actions = rng.integers(6, size=(args.steps, len(env.possible_agents))).tolist()
        for obs_type in args.obs_types:
            s = time_parallel_env(name, actions, horizon, args.repeat, obs_type)
            print(f"{name:16} {obs_type:9} {s * 1e6:8.1f} {1 / s:9.0f}")


if __name__ == "__main__":
    main()
