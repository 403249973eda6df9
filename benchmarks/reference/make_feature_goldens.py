"""Generate golden feature vectors from Overcooked-AI 1.1.0's ``featurize_state``.

Run with the reference virtual environment (see README.md beside this file), never with the
project's own environment::

    ~/overcooked-ai-ref/bin/python benchmarks/reference/make_feature_goldens.py

It writes ``tests/data/overcooked_ai_features_golden.json.gz``: gzip-compressed JSON of the form::

    {"generator": {...}, "cases": [{"name", "category", "layout", "counters", "num_pots",
                                    "state", "features"}, ...]}

``state`` is ``OvercookedState.to_dict()`` passed through JSON (tuples become lists);
``features[i]`` is player ``i``'s vector from
``OvercookedGridworld.featurize_state(state, mlam, num_pots)``, as a list of floats.

``counters: false`` cases use the planner that ``OvercookedEnv.featurize_state_mdp`` uses (a
``MediumLevelActionManager`` with ``NO_COUNTERS_PARAMS``: no counter is a motion goal, so objects
on counters and empty counters are never "closest"). ``counters: true`` cases use a
``MotionPlanner`` whose ``counter_goals`` are every counter of the kitchen (``featurize_state``
reads only ``mlam.motion_planner``).

States (each classic kitchen, all seeded, so the file is the same from run to run):

- ``random``: every 5th state of seeded random-action trajectories from the standard start
  (INTERACT drawn with probability 1/3, so onions get potted, soups cook and get served);
- ``hand``: seeded scrambled states: players on random floor cells, each holding nothing, an
  onion, a tomato, a dish or a soup; onions, tomatoes, dishes and soups on random counters;
  every pot empty, partly filled, full and idle, cooking or ready.

``--time FILE`` writes no goldens: it times ``featurize_state`` (both players, 2 pots, the
default planner) on the golden file's states and prints microseconds per call by kitchen as
JSON (benchmarks/bench_features.py runs it beside this package's ``featurize_all``).

Only Overcooked-AI's public API is called; no Overcooked-AI source is copied.
"""

from __future__ import annotations

import argparse
import gzip
import json
import platform
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import overcooked_ai_py  # noqa: F401  (prints gym's deprecation banner)
from make_overcooked_ai_goldens import CLASSIC_LAYOUTS, OVERCOOKED_AI_VERSION, REPO_ROOT
from overcooked_ai_py.mdp.actions import Action, Direction
from overcooked_ai_py.mdp.overcooked_mdp import OvercookedGridworld, OvercookedState
from overcooked_ai_py.planning.planners import (
    NO_COUNTERS_PARAMS,
    MediumLevelActionManager,
    MotionPlanner,
)

DEFAULT_OUT = REPO_ROOT / "tests" / "data" / "overcooked_ai_features_golden.json.gz"

COOK_TIME = 20  # ticks, the classic kitchens' cook time
MOTIONS = Direction.ALL_DIRECTIONS + [Action.STAY]


def _jsonable(x):
    """Tuples to lists, numpy scalars to Python numbers (a JSON round trip does the rest)."""
    return json.loads(json.dumps(x, default=lambda v: v.item()))


def random_states(mdp: OvercookedGridworld, seed: int, steps: int = 200, every: int = 5):
    """Every ``every``-th state of a random trajectory of ``steps`` ticks."""
    rng = np.random.default_rng(seed)
    state = mdp.get_standard_start_state()
    out = [state]
    for t in range(1, steps + 1):
        joint = []
        for _ in state.players:
            if rng.random() < 1 / 3:
                joint.append(Action.INTERACT)
            else:
                joint.append(MOTIONS[rng.integers(len(MOTIONS))])
        state, _ = mdp.get_state_transition(state, tuple(joint))
        if t % every == 0:
            out.append(state)
    return out


def _soup(pos, ingredients, tick):
    return {
        "name": "soup",
        "position": pos,
        "_ingredients": [{"name": i, "position": pos} for i in ingredients],
        "cooking_tick": tick,
        "cook_time": COOK_TIME if tick >= 0 else -1,
    }


def _random_ingredients(rng, n):
    return [("onion", "tomato")[rng.integers(2)] for _ in range(n)]


def hand_state(mdp: OvercookedGridworld, rng: np.random.Generator) -> OvercookedState:
    """A scrambled state: random players, held objects, counter objects and pots."""
    floor = mdp.get_valid_player_positions()
    cells = rng.choice(len(floor), size=len(mdp.start_player_positions), replace=False)
    players = []
    for k in cells:
        pos = tuple(int(c) for c in floor[k])
        orientation = Direction.ALL_DIRECTIONS[rng.integers(4)]
        kind = ("none", "onion", "tomato", "dish", "soup")[rng.integers(5)]
        if kind == "none":
            held = None
        elif kind == "soup":
            held = _soup(pos, _random_ingredients(rng, 1 + rng.integers(3)), COOK_TIME)
        else:
            held = {"name": kind, "position": pos}
        players.append({"position": pos, "orientation": orientation, "held_object": held})
    objects = []
    counters = mdp.get_counter_locations()
    n_items = int(rng.integers(0, min(8, len(counters)) + 1))
    for k in rng.choice(len(counters), size=n_items, replace=False):
        pos = tuple(int(c) for c in counters[k])
        kind = ("onion", "tomato", "dish", "soup")[rng.integers(4)]
        if kind == "soup":
            objects.append(_soup(pos, _random_ingredients(rng, 1 + rng.integers(3)), COOK_TIME))
        else:
            objects.append({"name": kind, "position": pos})
    for pos in mdp.get_pot_locations():
        what = rng.integers(5)  # empty, partly filled, full idle, cooking, ready
        if what == 0:
            continue
        if what == 1:
            objects.append(_soup(pos, _random_ingredients(rng, 1 + rng.integers(2)), -1))
        elif what == 2:
            objects.append(_soup(pos, _random_ingredients(rng, 3), -1))
        elif what == 3:
            objects.append(_soup(pos, _random_ingredients(rng, 3), int(rng.integers(COOK_TIME))))
        else:
            objects.append(_soup(pos, _random_ingredients(rng, 3), COOK_TIME))
    start = mdp.get_standard_start_state().to_dict()
    return OvercookedState.from_dict(
        {**start, "players": players, "objects": objects, "timestep": int(rng.integers(400))}
    )


def cases_for(name: str, n_hand: int = 40) -> list[dict]:
    mdp = OvercookedGridworld.from_layout_name(name)
    planners = {
        False: MediumLevelActionManager(mdp, NO_COUNTERS_PARAMS),
        True: SimpleNamespace(
            motion_planner=MotionPlanner(mdp, counter_goals=mdp.get_counter_locations())
        ),
    }
    states = [("random", s) for seed in (0, 1) for s in random_states(mdp, seed)]
    rng = np.random.default_rng(1234)
    states += [("hand", hand_state(mdp, rng)) for _ in range(n_hand)]
    cases = []
    for k, (category, state) in enumerate(states):
        for counters, mlam in planners.items():
            # num_pots 2 is Overcooked-AI's default; 1 and 3 check fewer / more pots than exist.
            for num_pots in (2,) if k % 4 else (1, 2, 3):
                features = mdp.featurize_state(state, mlam, num_pots=num_pots)
                cases.append({
                    "name": f"{name}/{category}/{k}/counters={counters}/num_pots={num_pots}",
                    "category": category,
                    "layout": name,
                    "counters": counters,
                    "num_pots": num_pots,
                    "state": _jsonable(state.to_dict()),
                    "features": [[float(v) for v in f] for f in features],
                })
    return cases


def time_featurize(golden: Path, repeat: int = 5) -> dict[str, float]:
    """Best-of-``repeat`` microseconds per ``featurize_state`` call, by kitchen."""
    with gzip.open(golden) as f:
        cases = json.load(f)["cases"]
    out = {}
    for name in CLASSIC_LAYOUTS:
        mdp = OvercookedGridworld.from_layout_name(name)
        mlam = MediumLevelActionManager(mdp, NO_COUNTERS_PARAMS)
        states = [
            OvercookedState.from_dict(c["state"])
            for c in cases
            if c["layout"] == name and not c["counters"] and c["num_pots"] == 2
        ]
        best = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter()
            for state in states:
                mdp.featurize_state(state, mlam, num_pots=2)
            best = min(best, time.perf_counter() - t0)
        out[name] = 1e6 * best / len(states)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--time", type=Path, metavar="FILE",
                        help="time featurize_state on this golden file's states instead")
    args = parser.parse_args()
    if args.time is not None:
        print(json.dumps(time_featurize(args.time)))
        return
    cases = [c for name in CLASSIC_LAYOUTS for c in cases_for(name)]
    doc = {
        "generator": {
            "script": "benchmarks/reference/make_feature_goldens.py",
            "overcooked_ai": OVERCOOKED_AI_VERSION,
            "python": platform.python_version(),
            "numpy": np.__version__,
        },
        "cases": cases,
    }
    data = json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # no file name and no time in the gzip header: the same bytes from run to run
    with open(args.out, "wb") as f, gzip.GzipFile("", "wb", fileobj=f, mtime=0) as gz:
        gz.write(data)
    print(f"wrote {len(cases)} cases to {args.out}")


if __name__ == "__main__":
    main()
