"""Speed of multiprocess vector envs with full vs small infos (``infos="small"``).

    python benchmarks/bench_infos.py                    # cramped_room, 4 envs on 2 processes
    python benchmarks/bench_infos.py --layout RSMM3 --envs 8 --steps 3000

Two set-ups, each timed with ``infos="full"`` (every step sends a Layout, a GameState, events
and symbolic observations from the workers) and ``infos="small"`` (plain numbers and the
action mask):

* gymnasium's ``AsyncVectorEnv`` of ``OvercookedPO-v0`` (learner beside a random partner), one
  worker process per env;
* SuperSuit's ``concat_vec_envs_v1`` of ``pettingzoo_env_to_vec_env_v1(parallel_env(...))``
  (self-play, both agents as vector slots) on ``--cpus`` processes.

Prints vector steps/s (each stepping every env once) and env-steps/s; the first
``--warmup`` steps are not timed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def make_gym(layout: str, infos: str):
    """A thunk building one ``OvercookedPO-v0`` env (for ``AsyncVectorEnv``)."""

    def thunk():
        import gymnasium as gym

        import overcooked_po  # noqa: F401  (registers the env)

        return gym.make("OvercookedPO-v0", layout=layout, partner="random", infos=infos)

    return thunk


def time_async(layout: str, infos: str, n_envs: int, steps: int, warmup: int) -> float:
    """Vector steps per second of gymnasium's ``AsyncVectorEnv``."""
    from gymnasium.vector import AsyncVectorEnv

    envs = AsyncVectorEnv([make_gym(layout, infos) for _ in range(n_envs)])
    rng = np.random.default_rng(0)
    envs.reset(seed=0)
    for k in range(warmup + steps):
        if k == warmup:
            start = time.perf_counter()
        envs.step(rng.integers(0, 6, n_envs))
    rate = steps / (time.perf_counter() - start)
    envs.close()
    return rate


def time_supersuit(layout: str, infos: str, n_envs: int, cpus: int, steps: int,
                   warmup: int) -> float:
    """Vector steps per second of SuperSuit's ``concat_vec_envs_v1`` (self-play)."""
    import supersuit as ss

    from overcooked_po import parallel_env

    vec = ss.pettingzoo_env_to_vec_env_v1(parallel_env(layout=layout, infos=infos))
    envs = ss.concat_vec_envs_v1(vec, n_envs, num_cpus=cpus, base_class="gymnasium")
    rng = np.random.default_rng(0)
    envs.reset(seed=0)
    for k in range(warmup + steps):
        if k == warmup:
            start = time.perf_counter()
        envs.step(rng.integers(0, 6, envs.num_envs))
    rate = steps / (time.perf_counter() - start)
    envs.close()
    return rate


def main(argv: list[str] | None = None) -> None:
    """Run both set-ups with both info modes and print a Markdown table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--layout", default="cramped_room")
    p.add_argument("--envs", type=int, default=4, help="envs per vector env")
    p.add_argument("--cpus", type=int, default=2, help="SuperSuit worker processes")
    p.add_argument("--steps", type=int, default=2000, help="timed vector steps")
    p.add_argument("--warmup", type=int, default=100)
    a = p.parse_args(argv)
    rows = []
    for name, run in (
        ("AsyncVectorEnv, OvercookedPO-v0",
         lambda i: time_async(a.layout, i, a.envs, a.steps, a.warmup)),
        ("SuperSuit concat_vec_envs_v1, self-play",
         lambda i: time_supersuit(a.layout, i, a.envs, a.cpus, a.steps, a.warmup)),
    ):
        full, small = run("full"), run("small")
        rows.append((name, full, small))
    print(f"{a.layout}, {a.envs} envs, {a.steps} vector steps\n")
    print("| vector env | full infos (env-steps/s) | small infos (env-steps/s) | speed-up |")
    print("|---|---:|---:|---:|")
    for name, full, small in rows:
        print(f"| {name} | {full * a.envs:,.0f} | {small * a.envs:,.0f} | {small / full:.1f}x |")


if __name__ == "__main__":
    main()
