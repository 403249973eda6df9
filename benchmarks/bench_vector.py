"""Throughput of the batched engine's envs against the scalar ``parallel_env``, in one run.

    python benchmarks/bench_vector.py                  # cramped_room, N = 1 .. 4096
    python benchmarks/bench_vector.py --sizes 64 1024 --seconds 2 \\
        --plot docs/vector_throughput.png --table docs/vector_throughput.md

Every figure is env-steps per second (one tick of one game) with grid observations, D4 views,
seeded random joint actions drawn first, episodes of the layout's horizon (400 ticks on
cramped_room) restarted as they end:

- ``scalar``: ``parallel_env.step`` (both agents' observations and infos), one game;
- ``self-play``: ``OvercookedPOVectorParallelEnv.step`` (both agents' observations) on N games;
- ``single``: ``OvercookedPOVectorEnv.step`` with the random batch partner (the learner's
  observation) on N games, and with ``partner="batched-greedy"``.

Each figure is the best of ``--repeat`` timed runs of about ``--seconds`` each (the machines
here are shared and noisy); the scalar env is timed before each batched size in every round, for
as long, so both see the same load.
Memory per env: the engine's state arrays and one tick's observations of both agents, divided
by N, and the peak of Python allocations during one self-play step (tracemalloc) over N.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from overcooked_po import parallel_env  # noqa: E402
from overcooked_po.vector import OvercookedPOVectorEnv, OvercookedPOVectorParallelEnv  # noqa: E402

SIZES = (1, 16, 64, 256, 1024, 4096)
TARGET = 2e5


def scalar_rate(layout: str, steps: int, repeat: int, seed: int = 0) -> float:
    """Env-steps/s of the scalar ``parallel_env`` (best of ``repeat`` runs of ``steps``)."""
    env = parallel_env(layout)
    agents = env.possible_agents
    rng = np.random.default_rng(seed)
    joint = [dict(zip(agents, map(int, a), strict=True))
             for a in rng.integers(0, 6, (steps, len(agents)))]
    best = 0.0
    for _ in range(repeat):
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for a in joint:
            env.step(a)
            if not env.agents:
                env.reset()
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def _ticks(n: int, seconds: float, rate_guess: float) -> int:
    return max(20, int(seconds * rate_guess / n))


def self_play_rate(layout: str, n: int, ticks: int, repeat: int, seed: int = 0) -> float:
    """Env-steps/s of the batched self-play env on ``n`` games over ``ticks`` ticks."""
    env = OvercookedPOVectorParallelEnv(n, layout=layout)
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 6, (ticks, 2, n))
    best = 0.0
    for _ in range(repeat):
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for a in actions:
            env.step({"agent_0": a[0], "agent_1": a[1]})
        best = max(best, n * ticks / (time.perf_counter() - t0))
    return best


def single_rate(
    layout: str, n: int, ticks: int, repeat: int, seed: int = 0, partner: str = "random"
) -> float:
    """Env-steps/s of the single-agent vector env (a batch ``partner``) on ``n`` games."""
    env = OvercookedPOVectorEnv(n, layout=layout, partner=partner)
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 6, (ticks, n))
    best = 0.0
    for _ in range(repeat):
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        best = max(best, n * ticks / (time.perf_counter() - t0))
    return best


def _greedy_rate(layout: str, n: int, ticks: int, repeat: int) -> float:
    return single_rate(layout, n, ticks, repeat, partner="batched-greedy")


def memory_per_env(layout: str, n: int) -> tuple[float, float]:
    """Bytes per env: (state arrays + both agents' observations of one tick, peak Python
    allocation of one self-play step)."""
    env = OvercookedPOVectorParallelEnv(n, layout=layout)
    obs, _ = env.reset()
    held = env.engine.nbytes + sum(o.nbytes for o in obs.values())
    actions = {a: np.full(n, 5) for a in env.possible_agents}
    env.step(actions)
    tracemalloc.start()
    env.step(actions)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return held / n, peak / n


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layout", default="cramped_room")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--seconds", type=float, default=1.0,
                        help="about how long each timed run lasts (seconds)")
    parser.add_argument("--scalar-steps", type=int, default=None,
                        help="ticks of each timed run of the scalar env (default: about "
                             "--seconds long)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--plot", type=Path, default=None, help="write the plot (PNG) here")
    parser.add_argument("--table", type=Path, default=None, help="write the table (Markdown)")
    args = parser.parse_args(argv)

    # the scalar env is timed between the batched runs, so both see the same machine load
    scalar = 0.0
    scalar_steps = args.scalar_steps or max(500, int(args.seconds * 2e4))
    best: dict[tuple[str, int], float] = {}
    for _ in range(args.repeat):
        for n in args.sizes:
            scalar = max(scalar, scalar_rate(args.layout, scalar_steps, 1))
            ticks = _ticks(n, args.seconds, 3e5 if n >= 256 else 2e3 * n)
            for kind, rate in (("self-play", self_play_rate), ("single", single_rate),
                               ("greedy", _greedy_rate)):
                best[kind, n] = max(best.get((kind, n), 0.0), rate(args.layout, n, ticks, 1))
    rows = []
    for n in args.sizes:
        state, peak = memory_per_env(args.layout, n)
        sp, si, gr = best["self-play", n], best["single", n], best["greedy", n]
        rows.append((n, sp, si, gr, sp / scalar, state, peak))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        f"{args.layout}, grid observations, D4 views; scalar parallel_env: {scalar:,.0f} "
        f"env-steps/s; {os.cpu_count()} CPUs, load average {load:.2f} at the end",
        "",
        "| N | self-play env-steps/s | single-agent, random partner | single-agent, batched "
        "greedy partner | self-play / scalar | memory per env (state + obs) | peak step "
        "allocation per env |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n, sp, si, gr, ratio, state, peak in rows:
        lines.append(f"| {n} | {sp:,.0f} | {si:,.0f} | {gr:,.0f} | {ratio:.1f}x "
                     f"| {state / 1024:.1f} KiB | {peak / 1024:.1f} KiB |")
    text = "\n".join(lines)
    print(text)
    if args.table is not None:
        command = "python benchmarks/bench_vector.py " + " ".join(
            argv if argv is not None else sys.argv[1:])
        _write(args.table, f"# Batched env throughput\n\nMade by `{command.strip()}` "
               f"({time.strftime('%Y-%m-%d', time.gmtime())}). Env-steps per second are ticks of "
               "one game per second; see the script's docstring for what each column times."
               f"\n\n{text}\n\n![throughput by N](vector_throughput.png)\n")
    if args.plot is not None:
        _plot(args.plot, args.layout, rows, scalar, load)


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _plot(path: Path, layout: str, rows: list[tuple], scalar: float, load: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = [r[0] for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    ax.plot(sizes, [r[1] for r in rows], "o-", label="batched self-play (both agents' obs)")
    ax.plot(sizes, [r[2] for r in rows], "s-", label="batched single-agent (random partner)")
    ax.plot(sizes, [r[3] for r in rows], "^-", label="batched single-agent (batched greedy)")
    ax.axhline(scalar, color="grey", ls="--", label=f"scalar parallel_env ({scalar:,.0f}/s)")
    ax.axhline(TARGET, color="tab:red", ls=":", label="target 2e5 env-steps/s")
    ax.set_xscale("log", base=2)
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.set_yscale("log")
    ax.set_xlabel("games stepped together (N)")
    ax.set_ylabel("env-steps per second")
    ax.set_title(f"Throughput on {layout}, grid observations\n"
                 f"{os.cpu_count()} CPUs, load average {load:.1f}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)


if __name__ == "__main__":
    main()
