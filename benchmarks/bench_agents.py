"""Speed of the agents: microseconds per ``act`` call of the A* robot and the greedy agent.

The robot (A0) plays seeded rounds beside a greedy teammate; only its own ``act`` calls are
timed (``time.perf_counter`` around each), and the calls on its decision ticks
(``t % act_every == 0``) are reported apart from all calls. In belief mode every call also
updates the tracker, and the figure includes that. Building a kitchen's planning tables
(once per layout, cached) is timed separately. Target: under 200 µs mean per decision on
RSMM3 in truth mode.

    python benchmarks/bench_agents.py                 # RSMM3, 5 rounds
    python benchmarks/bench_agents.py --layout cramped_room --episodes 10
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from team_figures import infos  # noqa: E402

from agents import AStarRobot, GreedyAgent  # noqa: E402
from agents.planning import Kitchen  # noqa: E402
from overcooked_po.core import step  # noqa: E402
from overcooked_po.layouts import load  # noqa: E402


def bench_robot(layout_name: str, plan_on: str, view: str, act_every: int,
                episodes: int) -> tuple[float, float, float]:
    """(µs per decision, µs per call, µs per greedy call), means over ``episodes`` rounds."""
    layout = load(layout_name)
    decide = calls = greedy = 0.0
    n_decide = n_calls = 0
    for seed in range(episodes):
        robot = AStarRobot(act_every=act_every, plan_on=plan_on, view=view)
        human = GreedyAgent()
        robot.reset(seed)
        human.reset(seed + 1)
        state, events = layout.initial_state(), []
        for t in range(layout.horizon):
            tick = infos(layout, state, events, [view, "D4"])
            start = time.perf_counter()
            a0 = robot.act(None, tick[0])
            mid = time.perf_counter()
            a1 = human.act(None, tick[1])
            end = time.perf_counter()
            calls += mid - start
            greedy += end - mid
            n_calls += 1
            if t % act_every == 0:
                decide += mid - start
                n_decide += 1
            state, events = step(layout, state, [a0, a1])
    return 1e6 * decide / n_decide, 1e6 * calls / n_calls, 1e6 * greedy / n_calls


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layout", default="RSMM3")
    ap.add_argument("--episodes", type=int, default=5)
    args = ap.parse_args(argv)
    layout = load(args.layout)
    start = time.perf_counter()
    for _ in range(10):
        Kitchen(layout)
    print(f"{args.layout}: planning tables built in {1e3 * (time.perf_counter() - start) / 10:.1f}"
          " ms (once per layout)")
    print("| robot | act_every | µs per decision | µs per act call | greedy µs per act call |")
    print("|---|---|---|---|---|")
    for plan_on, view in (("truth", "D4"), ("belief", "O9"), ("belief", "D4"), ("belief", "V3")):
        for act_every in (5, 1):
            d, c, g = bench_robot(args.layout, plan_on, view, act_every, args.episodes)
            label = "truth" if plan_on == "truth" else f"belief {view}"
            print(f"| {label} | {act_every} | {d:.1f} | {c:.1f} | {g:.1f} |")


if __name__ == "__main__":
    main()
