"""Time Overcooked-AI 1.1.0 on a fixed joint-action sequence (the reference side of the benchmark).

Run with the reference virtual environment (see README.md beside this file)::

    ~/overcooked-ai-ref/bin/python benchmarks/reference/time_overcooked_ai.py \
        --layout cramped_room --actions actions.json --horizon 400 --repeat 5

Inputs:
  --layout NAME        a classic layout name (with --old-dynamics for the auto-start rules), or
  --grid-json FILE     {"grid": [rows...], <mdp params>..., "old_dynamics": bool,
                        "start_objects": [{"name": "onion", "position": [x, y]}, ...]}
                        (start objects lie on counters in the start state)
  --actions FILE       JSON list of joint actions as index pairs [[a0, a1], ...], Overcooked-AI
                        order 0 N, 1 S, 2 E, 3 W, 4 STAY, 5 INTERACT; or --random-actions N [--seed S]
  --horizon N          reset to the start state every N steps
  --repeat K           repeat the whole sequence K times, report the best

Prints one JSON line with, in seconds per step (best of K):
  transition_s_per_step  OvercookedGridworld.get_state_transition(state, joint_action)
  gym_step_s_per_step    the 1.1.0 gym wrapper ``Overcooked.step`` (featurize_fn = lossless encoding)
and n_steps (steps per repeat). Timing uses time.perf_counter around runs of steps between resets;
resets (and, for the gym env, the motion planner that 1.1.0 lazily reloads after every reset and
passes to every step) happen outside the timed regions.

Building the gym env the way 1.1.0 expects: ``Overcooked`` has no ``__init__`` arguments; it is
made empty and configured with ``custom_init(base_env, featurize_fn)``. ``gym.make("Overcooked-v0")``
cannot be used with gym 0.26 (its env checker needs action_space before custom_init), and 1.1.0's
``custom_init`` reads ``mdp.soup_cooking_time`` / ``mdp.num_items_for_soup`` that the 1.1.0 mdp
does not define, so they are set on the mdp instance first (used only for observation bounds).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.dont_write_bytecode = (
    True  # importing the sibling script must not leave __pycache__ in the repo
)
sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_overcooked_ai_goldens import OVERCOOKED_AI_VERSION, make_mdp  # noqa: E402
from overcooked_ai_py.mdp.actions import Action  # noqa: E402
from overcooked_ai_py.mdp.overcooked_env import Overcooked, OvercookedEnv  # noqa: E402
from overcooked_ai_py.mdp.overcooked_mdp import ObjectState, SoupState  # noqa: E402


def build(args):
    """Return (mdp, start_state, description)."""
    if args.layout:
        mdp = make_mdp(args.layout, args.old_dynamics)
        start = mdp.get_standard_start_state().deepcopy()
        return mdp, start, args.layout
    spec = json.loads(Path(args.grid_json).read_text())
    old = bool(spec.pop("old_dynamics", False))
    start_objects = spec.pop("start_objects", [])
    mdp = make_mdp(spec, old)
    start = mdp.get_standard_start_state().deepcopy()
    for o in start_objects:
        pos = tuple(o["position"])
        if mdp.get_terrain_type_at_pos(pos) != "X":
            raise ValueError(f"start object {o} does not lie on a counter")
        start.add_object(
            SoupState.from_dict(o) if o["name"] == "soup" else ObjectState(o["name"], pos), pos
        )
    return mdp, start, str(args.grid_json)


def load_actions(args):
    if args.actions:
        raw = json.loads(Path(args.actions).read_text())
    else:
        rng = np.random.default_rng(args.seed)
        raw = rng.integers(0, len(Action.ALL_ACTIONS), size=(args.random_actions, 2)).tolist()
    for i, ja in enumerate(raw):
        if len(ja) != 2 or not all(
            isinstance(a, int) and 0 <= a < len(Action.ALL_ACTIONS) for a in ja
        ):
            raise ValueError(f"joint action {i} is {ja!r}; expected two action indices 0..5")
    return [tuple(int(a) for a in ja) for ja in raw]


def time_transitions(mdp, start, actions, horizon):
    """Seconds spent inside get_state_transition for the whole sequence (resets excluded)."""
    joint = [(Action.INDEX_TO_ACTION[a0], Action.INDEX_TO_ACTION[a1]) for a0, a1 in actions]
    total = 0.0
    perf = time.perf_counter
    for begin in range(0, len(joint), horizon):
        chunk = joint[begin : begin + horizon]
        state = start.deepcopy()  # reset, untimed
        step = mdp.get_state_transition
        t0 = perf()
        for ja in chunk:
            state, _info = step(state, ja)
        total += perf() - t0
    return total


def make_gym_env(mdp, start, horizon):
    base_env = OvercookedEnv.from_mdp(
        mdp, start_state_fn=lambda: start.deepcopy(), horizon=horizon, info_level=0
    )
    if not hasattr(mdp, "soup_cooking_time"):
        mdp.soup_cooking_time = mdp.recipe_config.get("cook_time") or 20
    if not hasattr(mdp, "num_items_for_soup"):
        mdp.num_items_for_soup = mdp.recipe_config.get("num_items_for_soup", 3)
    env = Overcooked()
    env.custom_init(base_env, featurize_fn=lambda m, s: m.lossless_state_encoding(s))
    return env


def time_gym(env, actions, horizon):
    """Seconds spent inside Overcooked.step for the whole sequence (resets excluded)."""
    total = 0.0
    perf = time.perf_counter
    for begin in range(0, len(actions), horizon):
        chunk = actions[begin : begin + horizon]
        env.reset()  # untimed; picks env.agent_idx with numpy's global RNG
        env.base_env.mp  # noqa: B018  untimed: 1.1.0 reloads the motion planner lazily after a reset
        # the env takes (policy agent's action, other's action); keep the mdp joint action as given
        if env.agent_idx == 0:
            chunk = list(chunk)
        else:
            chunk = [(a1, a0) for a0, a1 in chunk]
        step = env.step
        t0 = perf()
        for ja in chunk:
            step(ja)
        total += perf() - t0
    return total


def main(argv=None):
    ap = argparse.ArgumentParser(description="Time Overcooked-AI 1.1.0 transitions and gym steps.")
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--layout", help="classic layout name, e.g. cramped_room")
    src.add_argument(
        "--grid-json",
        type=Path,
        help="JSON with grid rows, mdp params, old_dynamics, start_objects",
    )
    ap.add_argument(
        "--old-dynamics",
        action="store_true",
        help="with --layout: auto-start cooking at 3 ingredients",
    )
    acts = ap.add_mutually_exclusive_group(required=True)
    acts.add_argument("--actions", type=Path, help="JSON list of [a0, a1] action-index pairs")
    acts.add_argument(
        "--random-actions", type=int, metavar="N", help="N uniformly random joint actions instead"
    )
    ap.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed for --random-actions and the gym env's agent index",
    )
    ap.add_argument(
        "--horizon", type=int, default=400, help="reset to the start state every N steps"
    )
    ap.add_argument("--repeat", type=int, default=5, help="repeat K times, report the best")
    args = ap.parse_args(argv)
    if args.horizon < 1 or args.repeat < 1:
        ap.error("--horizon and --repeat must be >= 1")

    mdp, start, desc = build(args)
    actions = load_actions(args)
    n = len(actions)
    if n == 0:
        ap.error("no actions")

    np.random.seed(args.seed)  # Overcooked.reset draws the policy agent's index from the global RNG
    # 1.1.0 prints progress (e.g. "Computing MotionPlanner ...") to stdout: keep stdout one JSON line
    with contextlib.redirect_stdout(sys.stderr):
        env = make_gym_env(mdp, start, args.horizon)
        env.base_env.mp  # noqa: B018  compute / load the motion planner once, before any timing
        best_tr = min(
            time_transitions(mdp, start, actions, args.horizon) for _ in range(args.repeat)
        )
        best_gym = min(time_gym(env, actions, args.horizon) for _ in range(args.repeat))

    print(
        json.dumps(
            {
                "transition_s_per_step": best_tr / n,
                "gym_step_s_per_step": best_gym / n,
                "n_steps": n,
                "layout": desc,
                "old_dynamics": bool(getattr(mdp, "old_dynamics", False)),
                "horizon": args.horizon,
                "repeat": args.repeat,
                "overcooked_ai_version": OVERCOOKED_AI_VERSION,
            }
        )
    )


if __name__ == "__main__":
    main()
