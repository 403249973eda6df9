"""Microseconds per feature-vector call: ``envs.features`` beside Overcooked-AI 1.1.0.

    python benchmarks/bench_features.py [--ref-python /path/to/ref-venv/bin/python]

Both sides featurize the same states (the golden file's, tests/data/
overcooked_ai_features_golden.json.gz: random trajectories and scrambled states of every
classic kitchen) for both players with 2 pots and Overcooked-AI's default planner; this
package's ``featurize_all`` against ``featurize_state`` (run by
benchmarks/reference/make_feature_goldens.py --time with the reference Python). Each figure is
the best of 5 passes; machines here are shared, so read the ratios.
"""

from __future__ import annotations

import argparse
import gzip
import json
import subprocess
import time
from pathlib import Path

from overcooked_po.compat.overcooked_ai import load_layout, state_from_dict
from overcooked_po.envs.features import featurize_all

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "overcooked_ai_features_golden.json.gz"
REFERENCE = ROOT / "benchmarks" / "reference" / "make_feature_goldens.py"


def time_ours(golden: Path, repeat: int = 5) -> dict[str, float]:
    """Best-of-``repeat`` microseconds per ``featurize_all`` call, by kitchen."""
    with gzip.open(golden) as f:
        cases = json.load(f)["cases"]
    out = {}
    for name in dict.fromkeys(c["layout"] for c in cases):
        layout = load_layout(name)
        states = [
            state_from_dict(c["state"], layout)
            for c in cases
            if c["layout"] == name and not c["counters"] and c["num_pots"] == 2
        ]
        featurize_all(layout, states[0])  # build the per-layout tables outside the timing
        best = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter()
            for state in states:
                featurize_all(layout, state)
            best = min(best, time.perf_counter() - t0)
        out[name] = 1e6 * best / len(states)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ref-python", help="the Overcooked-AI 1.1.0 virtual env's python")
    args = parser.parse_args()
    ours = time_ours(GOLDEN)
    ref = {}
    if args.ref_python:
        run = subprocess.run([args.ref_python, str(REFERENCE), "--time", str(GOLDEN)],
                             check=True, capture_output=True, text=True)
        ref = json.loads(run.stdout.strip().splitlines()[-1])
    print(f"{'kitchen':26s} {'ours us/call':>13s} {'Overcooked-AI':>14s} {'ratio':>7s}")
    for name, us in ours.items():
        theirs = ref.get(name)
        tail = f"{theirs:14.1f} {theirs / us:6.1f}x" if theirs else ""
        print(f"{name:26s} {us:13.1f} {tail}")


if __name__ == "__main__":
    main()
