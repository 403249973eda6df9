"""Speed ratios against Overcooked-AI 1.1.0, measured side by side in one run.

    python benchmarks/compare_overcooked_ai.py --ref-python /path/to/ref-venv/bin/python

    python benchmarks/compare_overcooked_ai.py --ours-only    # transition against step only

The reference runs in its own virtual environment (benchmarks/reference/README.md says how to
make it); this script writes one seeded random joint-action sequence, times this package's
engine (``core.step`` on action indices, and ``compat.transition``, Overcooked-AI's call
shape, on Overcooked-AI's actions) and ``parallel_env.step`` (grid observations for both
agents) on it, then runs benchmarks/reference/time_overcooked_ai.py on the same sequence with
the reference Python, and prints the ratios. ``step`` and ``transition`` are timed in turns in
one loop, so their ratio is measured under the same load. Machines here are shared and noisy:
read the ratios, not the absolute times; each figure is the best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_env import time_parallel_env  # noqa: E402

from overcooked_po import layouts  # noqa: E402
from overcooked_po.compat.overcooked_ai import INDEX_TO_ACTION, transition  # noqa: E402
from overcooked_po.core import step  # noqa: E402


def _time_chunk(fn, layout, chunk: list[tuple]) -> float:
    """Seconds inside ``fn(layout, state, joint_action)`` over ``chunk`` from the start state."""
    state = layout.initial_state()
    perf = time.perf_counter
    t0 = perf()
    for a in chunk:
        state, _ = fn(layout, state, a)
    return perf() - t0


def time_engine_calls(
    layout_name: str, actions: list[list[int]], horizon: int, repeat: int
) -> tuple[dict[str, float], dict[str, float]]:
    """Seconds per call of ``core.step`` (action indices) and of ``compat.transition`` on
    GameStates (action indices, and Overcooked-AI's actions), resetting every ``horizon``
    steps. The three take turns on every episode chunk. Returns ``(paired, best)``: in
    ``paired`` each chunk counts its best of ``repeat`` times, so load that comes and goes
    weighs on all three alike (for their ratios); ``best`` is the best of ``repeat`` whole
    runs, as the reference script measures."""
    layout = layouts.load(layout_name)
    runs = {
        "step": (step, [tuple(a) for a in actions]),
        "transition": (transition, [tuple(a) for a in actions]),
        "transition_oa": (transition, [tuple(INDEX_TO_ACTION[i] for i in a) for a in actions]),
    }
    starts = range(0, len(actions), horizon)
    chunks = {name: [float("inf")] * len(starts) for name in runs}
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(repeat):
        totals = dict.fromkeys(runs, 0.0)
        for k, start in enumerate(starts):
            for name, (fn, joint) in runs.items():
                t = _time_chunk(fn, layout, joint[start : start + horizon])
                chunks[name][k] = min(chunks[name][k], t)
                totals[name] += t
        best = {name: min(best[name], totals[name] / len(actions)) for name in runs}
    paired = {name: sum(times) / len(actions) for name, times in chunks.items()}
    return paired, best


def time_engine(layout_name: str, actions: list[list[int]], horizon: int, repeat: int) -> float:
    """Best-of-``repeat`` seconds per ``core.step``, resetting every ``horizon`` steps."""
    layout = layouts.load(layout_name)
    joint = [tuple(a) for a in actions]
    best = float("inf")
    for _ in range(repeat):
        total = sum(
            _time_chunk(step, layout, joint[start : start + horizon])
            for start in range(0, len(joint), horizon)
        )
        best = min(best, total / len(joint))
    return best


def time_reference(ref_python: str, layout_name: str, actions_file: str, horizon: int,
                   repeat: int) -> dict:
    """Run the reference timing script with the reference venv's Python."""
    cmd = [ref_python, str(HERE / "reference" / "time_overcooked_ai.py"), "--layout", layout_name,
           "--actions", actions_file, "--horizon", str(horizon), "--repeat", str(repeat)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ref-python", default=os.environ.get("OVERCOOKED_AI_PYTHON"),
                        help="Python of the overcooked-ai==1.1.0 venv (or $OVERCOOKED_AI_PYTHON)")
    parser.add_argument("--layout", default="cramped_room")
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--horizon", type=int, default=400)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--study-layout", default="RSMM3",
                        help="a kitchen without dispensers, timed on this package alone "
                        "(Overcooked-AI cannot load kitchens without dispensers)")
    parser.add_argument("--ours-only", action="store_true",
                        help="time compat.transition against core.step only (no reference)")
    args = parser.parse_args(argv)
    if not args.ref_python and not args.ours_only:
        parser.error("give --ref-python (see benchmarks/reference/README.md) or --ours-only")
    rng = np.random.default_rng(args.seed)
    actions = rng.integers(6, size=(args.steps, 2)).tolist()
    calls, best = time_engine_calls(args.layout, actions, args.horizon, args.repeat)
    print(f"{args.layout}, {args.steps} seeded random joint actions, best of {args.repeat}")
    print(f"{'this package':34} {'us/call':>9} {'/ core.step':>12}")
    for name, label in (("step", "core.step, action indices"),
                        ("transition", "compat.transition, indices"),
                        ("transition_oa", "compat.transition, OA actions")):
        print(f"{label:34} {calls[name] * 1e6:9.2f} {calls[name] / calls['step']:11.3f}x")
    if args.ours_only:
        return
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(actions, f)
    try:
        ours_env = time_parallel_env(args.layout, actions, args.horizon, repeat=args.repeat)
        ref = time_reference(args.ref_python, args.layout, f.name, args.horizon, args.repeat)
    finally:
        os.unlink(f.name)
    rows = [
        ("engine transition (core.step)", best["step"], ref["transition_s_per_step"]),
        ("compat.transition, OA actions", best["transition_oa"], ref["transition_s_per_step"]),
        ("env step, grid obs (both agents)", ours_env, ref["gym_step_s_per_step"]),
    ]
    study = layouts.load(args.study_layout)
    study_engine = time_engine(args.study_layout, actions, study.horizon, args.repeat)
    study_env = time_parallel_env(args.study_layout, actions, study.horizon, repeat=args.repeat)
    print(f"{'against Overcooked-AI':34} {'overcooked_po us':>17} {'Overcooked-AI us':>17} "
          f"{'ratio':>7}")
    for name, ours, theirs in rows:
        print(f"{name:34} {ours * 1e6:17.1f} {theirs * 1e6:17.1f} {theirs / ours:6.1f}x")
    print(f"{args.study_layout} (this package only): engine {1 / study_engine:,.0f} transitions/s, "
          f"env {1 / study_env:,.0f} steps/s")


if __name__ == "__main__":
    main()
