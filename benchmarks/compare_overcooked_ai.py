"""Speed ratios against Overcooked-AI 1.1.0, measured side by side in one run.

    python benchmarks/compare_overcooked_ai.py --ref-python /path/to/ref-venv/bin/python

The reference runs in its own virtual environment (benchmarks/reference/README.md says how to
make it); this script writes one seeded random joint-action sequence, times this package's
engine (``core.step``) and ``parallel_env.step`` (grid observations for both agents) on it,
then runs benchmarks/reference/time_overcooked_ai.py on the same sequence with the reference
Python, and prints the ratios. Machines here are shared and noisy: read the ratios, not the
absolute times; each figure is the best of ``--repeat`` runs.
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
from overcooked_po.core import step  # noqa: E402


def time_engine(layout_name: str, actions: list[list[int]], horizon: int, repeat: int) -> float:
    """Best-of-``repeat`` seconds per ``core.step``, resetting every ``horizon`` steps."""
    layout = layouts.load(layout_name)
    joint = [tuple(a) for a in actions]
    best = float("inf")
    for _ in range(repeat):
        total = 0.0
        for start in range(0, len(joint), horizon):
            state = layout.initial_state()
            chunk = joint[start : start + horizon]
            t0 = time.perf_counter()
            for a in chunk:
                state, _ = step(layout, state, a)
            total += time.perf_counter() - t0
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
    args = parser.parse_args(argv)
    if not args.ref_python:
        parser.error("give --ref-python (see benchmarks/reference/README.md)")
    rng = np.random.default_rng(args.seed)
    actions = rng.integers(6, size=(args.steps, 2)).tolist()
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(actions, f)
    try:
        ours_engine = time_engine(args.layout, actions, args.horizon, args.repeat)
        ours_env = time_parallel_env(args.layout, actions, args.horizon, repeat=args.repeat)
        ref = time_reference(args.ref_python, args.layout, f.name, args.horizon, args.repeat)
    finally:
        os.unlink(f.name)
    rows = [
        ("engine transition", ours_engine, ref["transition_s_per_step"]),
        ("env step, grid obs (both agents)", ours_env, ref["gym_step_s_per_step"]),
    ]
    study = layouts.load(args.study_layout)
    study_engine = time_engine(args.study_layout, actions, study.horizon, args.repeat)
    study_env = time_parallel_env(args.study_layout, actions, study.horizon, repeat=args.repeat)
    print(f"{args.layout}, {args.steps} seeded random joint actions, best of {args.repeat}")
    print(f"{'what':34} {'overcooked_po us':>17} {'Overcooked-AI us':>17} {'ratio':>7}")
    for name, ours, theirs in rows:
        print(f"{name:34} {ours * 1e6:17.1f} {theirs * 1e6:17.1f} {theirs / ours:6.1f}x")
    print(f"{args.study_layout} (this package only): engine {1 / study_engine:,.0f} transitions/s, "
          f"env {1 / study_env:,.0f} steps/s")


if __name__ == "__main__":
    main()
