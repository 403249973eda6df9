"""Env-steps/s of this package's envs against JaxMARL 0.2.0's Overcooked, side by side.

    python benchmarks/compare_jaxmarl.py                      # N = 64, 256, 1024, 4096
    python benchmarks/compare_jaxmarl.py --sizes 1024 --rounds 5 --jaxmarl-python PATH

An env-step is one tick of one game of cramped_room with both agents' observations computed,
uniform random joint actions, episodes of 400 ticks restarted as they end. Four contenders:

- ``jaxmarl``: ``jaxmarl.make("overcooked")`` (full view, 26 channels), ``jax.jit`` of a
  ``jax.lax.scan`` over ``jax.vmap(env.step)`` (its own autoreset), actions drawn inside;
- ``jax``: ``overcooked_po.jax.make("cramped_room", views="full")`` the same way;
- ``numpy``: ``OvercookedPOVectorParallelEnv(N, "cramped_room", views="full")``: ``step`` in a
  Python loop (both agents' grid observations, autoreset), actions drawn first; its engine
  runs the compiled kernels (``backend="numba"``, the ``fast`` extra);
- ``numpy-arrays``: the same env on the engine's array code only (``backend="numpy"``).

Before every round the driver also times a fixed pure-Python loop (``machine``): this speed
of the machine itself swings by up to 2x from minute to minute on shared machines, and every
contender's wall-time figure swings with it; the ratios, measured in the same round, hold.

The JAX scans sum every observation into a checksum so that no observation is optimised away.
Each contender runs in its own worker process (JaxMARL in its own virtual environment,
``benchmarks/reference/README.md``; it is never imported by this package), compiled once per N
before timing; the driver asks the workers in turn, round after round, so all see the same
load, and prints the median of ``--rounds`` timed runs, the spread (min-max) and the ratios,
both per second of wall time and per CPU-second of the worker (all its threads): on a shared
machine the wall-time figures follow the other jobs' load (the CPU time of a run moves far less
than its wall time), so the CPU-second figures are the ones that hold from run to run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIZES = (64, 256, 1024, 4096)
HORIZON = 400
DEFAULT_JAXMARL = Path(os.environ.get("JAXMARL_PYTHON", ROOT / ".venv-jaxmarl" / "bin" / "python"))


# -- workers (one process each; read "N TICKS" lines, answer one JSON line) ----------------------
def _jax_runner(make_env, obs_of, rew_of, n_agents: int):
    """A function (n, ticks) -> seconds for a JAX env ``(reset, step)``, compiled per n."""
    import jax
    import jax.numpy as jnp

    compiled = {}

    def build(n, ticks):
        reset, step = make_env()

        def run(key):
            keys = jax.random.split(key, n)
            _, state = jax.vmap(reset)(keys)

            def body(carry, _):
                state, key, acc = carry
                key, k_act, k_step = jax.random.split(key, 3)
                acts = jax.random.randint(k_act, (n, n_agents), 0, 6)
                obs, state, rew, done, _ = jax.vmap(step)(jax.random.split(k_step, n), state,
                                                          acts)
                return (state, key, acc + obs_of(obs) + rew_of(rew)), None

            (_, _, acc), _ = jax.lax.scan(body, (state, key, jnp.float32(0)), None, ticks)
            return acc

        fn = jax.jit(run)
        fn(jax.random.key(0)).block_until_ready()  # compile and warm up
        return fn

    def time_it(n, ticks):
        if (n, ticks) not in compiled:
            compiled[n, ticks] = build(n, ticks)
        fn = compiled[n, ticks]
        t0, c0 = time.perf_counter(), time.process_time()
        fn(jax.random.key(1)).block_until_ready()
        return time.perf_counter() - t0, time.process_time() - c0

    return time_it


def _worker_jaxmarl():
    import jax
    import jax.numpy as jnp
    import jaxmarl
    from jaxmarl.environments.overcooked import overcooked_layouts

    def make_env():
        env = jaxmarl.make("overcooked", layout=overcooked_layouts["cramped_room"],
                           max_steps=HORIZON)

        def step(key, state, acts):
            return env.step(key, state, {"agent_0": acts[0], "agent_1": acts[1]})

        return env.reset, step

    def obs_of(obs):
        return jnp.sum(obs["agent_0"].astype(jnp.float32)) + jnp.sum(
            obs["agent_1"].astype(jnp.float32))

    def rew_of(rew):
        return jnp.sum(rew["agent_0"])

    del jax
    return _jax_runner(make_env, obs_of, rew_of, 2)


def _worker_jax():
    import jax.numpy as jnp

    from overcooked_po.jax import make

    def make_env():
        env = make("cramped_room", views="full", horizon=HORIZON)
        return env.reset, env.step

    return _jax_runner(make_env, jnp.sum, jnp.sum, 2)


def _worker_numpy(backend: str = "numba"):
    import numpy as np

    from overcooked_po.vector import OvercookedPOVectorParallelEnv

    envs = {}

    def time_it(n, ticks):
        if n not in envs:
            envs[n] = OvercookedPOVectorParallelEnv(n, "cramped_room", views="full",
                                                    horizon=HORIZON, backend=backend)
            envs[n].reset(seed=0)
            for a in np.random.default_rng(0).integers(0, 6, (50, 2, n)):
                envs[n].step({"agent_0": a[0], "agent_1": a[1]})  # warm up
        env = envs[n]
        actions = np.random.default_rng(1).integers(0, 6, (ticks, 2, n))
        t0, c0 = time.perf_counter(), time.process_time()
        for a in actions:
            env.step({"agent_0": a[0], "agent_1": a[1]})
        return time.perf_counter() - t0, time.process_time() - c0

    return time_it


def _worker_numpy_arrays():
    return _worker_numpy("numpy")


def machine_speed(loops: int = 2_000_000) -> float:
    """Iterations per second of a fixed pure-Python loop: how fast the machine runs now."""
    t0 = time.perf_counter()
    total = 0
    for i in range(loops):
        total += i
    return loops / (time.perf_counter() - t0)


_MARK = "@result "
WORKERS = {"jaxmarl": _worker_jaxmarl, "jax": _worker_jax, "numpy": _worker_numpy,
           "numpy-arrays": _worker_numpy_arrays}


def serve(kind: str) -> None:
    """Worker loop: one ``N TICKS`` request per line, one JSON answer per line."""
    sys.path.insert(0, str(ROOT))
    time_it = WORKERS[kind]()
    print(_MARK + json.dumps({"ready": kind}), flush=True)
    for line in sys.stdin:
        n, ticks = map(int, line.split())
        wall, cpu = time_it(n, ticks)
        print(_MARK + json.dumps({"seconds": wall, "cpu_seconds": cpu}), flush=True)


# -- driver ---------------------------------------------------------------------------------------
class Worker:
    """A worker process of one contender."""

    def __init__(self, kind: str, python: str) -> None:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        self.kind = kind
        self.proc = subprocess.Popen(
            [python, __file__, "--serve", kind], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            text=True, env=env, cwd=ROOT,
        )
        self._read()

    def _read(self) -> dict:
        while True:  # skip what the libraries print on import
            line = self.proc.stdout.readline()
            if not line:
                raise SystemExit(f"the {self.kind} worker stopped (exit {self.proc.wait()})")
            if line.startswith(_MARK):
                return json.loads(line[len(_MARK):])

    def rate(self, n: int, ticks: int) -> tuple[float, float]:
        """Env-steps per second of wall time and per CPU-second (all the worker's threads) of
        one timed run of ``ticks`` ticks of ``n`` games."""
        self.proc.stdin.write(f"{n} {ticks}\n")
        self.proc.stdin.flush()
        r = self._read()
        return n * ticks / r["seconds"], n * ticks / r["cpu_seconds"]

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def _ticks(n: int, seconds: float) -> int:
    """Ticks per timed run: about ``seconds`` at 1 M env-steps/s, at least 50."""
    return max(50, int(seconds * 1e6 / n))


def _table(sizes: list[int], kinds: list[str], results: dict) -> str:
    """A markdown table of medians, spreads and ratios to JaxMARL."""
    ratio_kinds = [k for k in kinds if k != "jaxmarl"] if "jaxmarl" in kinds else []
    lines = ["| N | " + " | ".join(kinds) + "".join(f" | {k} / jaxmarl" for k in ratio_kinds)
             + " |", "|" + "---|" * (1 + len(kinds) + len(ratio_kinds))]
    for n in sizes:
        med = {k: statistics.median(results[k, n]) for k in kinds}
        cells = [f"{med[k] / 1e6:.3f} [{min(results[k, n]) / 1e6:.3f}-"
                 f"{max(results[k, n]) / 1e6:.3f}]" for k in kinds]
        cells += [f"{med[k] / med['jaxmarl']:.2f}x" for k in ratio_kinds]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; prints a table of median env-steps/s and ratios."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="games N")
    ap.add_argument("--rounds", type=int, default=3, help="timed runs per contender and N")
    ap.add_argument("--seconds", type=float, default=1.0, help="rough length of a timed run")
    ap.add_argument("--jaxmarl-python", default=str(DEFAULT_JAXMARL),
                    help="python of the JaxMARL 0.2.0 virtual environment")
    ap.add_argument("--only", nargs="+", choices=sorted(WORKERS), default=list(WORKERS))
    ap.add_argument("--serve", choices=sorted(WORKERS), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        serve(args.serve)
        return 0
    if "jaxmarl" in args.only and not Path(args.jaxmarl_python).exists():
        raise SystemExit(f"no JaxMARL python at {args.jaxmarl_python}; see "
                         "benchmarks/reference/README.md or pass --jaxmarl-python")
    pythons = {"jaxmarl": args.jaxmarl_python}
    workers = [Worker(k, pythons.get(k, sys.executable)) for k in args.only]
    print(f"load average before: {os.getloadavg()}; cpus: {os.cpu_count()}")
    results: dict[tuple[str, int], list[tuple[float, float]]] = {}
    speeds = []
    try:
        for n in args.sizes:
            ticks = _ticks(n, args.seconds)
            for w in workers:  # compile and warm up outside the timed rounds
                w.rate(n, ticks)
            for _ in range(args.rounds):
                speeds.append(machine_speed())
                for w in workers:
                    results.setdefault((w.kind, n), []).append(w.rate(n, ticks))
    finally:
        for w in workers:
            w.close()
    print(f"load average after: {os.getloadavg()}")
    print(f"machine speed (a pure-Python loop, M iterations/s) over the rounds: median "
          f"{statistics.median(speeds) / 1e6:.1f}, min {min(speeds) / 1e6:.1f}, max "
          f"{max(speeds) / 1e6:.1f}")
    kinds = [w.kind for w in workers]
    for j, what in enumerate(("env-steps per second of wall time",
                              "env-steps per CPU-second (the process's threads together)")):
        print(f"\n{what}, M, median [min-max] of {args.rounds} runs:\n")
        print(_table(args.sizes, kinds, {k: [r[j] for r in v] for k, v in results.items()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
