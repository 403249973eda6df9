"""Play one round with random actions through the PettingZoo env and print what happened.

    python examples/random_rollout.py --layout RSMM3 --views O9,D4 --seed 0
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

import overcooked_po


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layout", default="RSMM3", help="built-in name or kitchen file")
    parser.add_argument("--views", default="D4,D4", help="one view per agent, comma-separated")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    views = {f"agent_{i}": view for i, view in enumerate(args.views.split(","))}
    env = overcooked_po.parallel_env(layout=args.layout, views=views)
    rng = np.random.default_rng(args.seed)
    observations, infos = env.reset(seed=args.seed)
    events: Counter[str] = Counter()
    total = 0.0
    ticks = 0
    while env.agents:
        actions = {agent: int(rng.integers(6)) for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        total += rewards["agent_0"]
        ticks += 1
        events.update(e.kind for e in infos["agent_0"]["events"])
    print(f"{args.layout}: {ticks} ticks, team reward {total:g}")
    print("events:", dict(sorted(events.items())) or "none")
    shape = observations["agent_0"].shape
    print("grid observation of agent_0:", shape, "(channels, height, width)")


if __name__ == "__main__":
    main()
