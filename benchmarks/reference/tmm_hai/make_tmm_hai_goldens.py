"""Golden SA answers from the authors' study software (``gt-cec/tmm-hai``) on this package's study.

The authors' grading code needs only the standard library. This script takes it from a checkout
OUTSIDE the package (the git directory of a clone, e.g. ``git clone
https://github.com/gt-cec/tmm-hai`` then ``--authors tmm-hai/.git``), copies ``grader.py`` and ``smm/`` into a
temporary folder and imports them from there (``make_smm``, which only draws, is replaced by an
empty module). Nothing of it is copied into the repository, and the package never imports it.

For each chosen round of the built-in study it turns every tick's state into the frame dict the
study software logged (docs/rules.md#authors-software), drives the authors' three models the way
``grader.grade_user`` does (``true`` O20 on A0, ``robot`` at the robot view on A0, ``pred`` D4
on A1; on the first frame robot and pred get ``true``'s visible belief: one shared dict as in
the study, or with ``--independent`` semantics deep copies of it), and every 30 ticks asks every
question of the bank with ``grader.answer_question``. The answers are normalised the way the
grader's scorer reads them (activity steps through ``grader.smm_to_recipe``, soup counts binned).
A model update that raises (``KeyError 'title'`` with independent copies) ends that run; the
crash is recorded. An answer that raises is recorded as ``"error: ..."``.

    python benchmarks/reference/tmm_hai/make_tmm_hai_goldens.py \\
        --authors tmm-hai/.git --out tests/data/tmm_hai_golden.json.gz

Output (gzip JSON): ``{"authors_commit", "how", "episodes": {file name: {"sha256", "gz_b64"}},
"runs": [{"episode", "layout", "view", "shared", "crash", "answers": [[tick, question_id,
variant, belief, response], ...]}]}``. The episode files used are embedded (base64 of the
``.jsonl.gz`` bytes), so the goldens do not change when the built-in study is regenerated.
"""

from __future__ import annotations

import argparse
import base64
import copy
import gzip
import hashlib
import importlib
import json
import os
import subprocess
import sys
import tempfile
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from overcooked_po.data.study import load_study  # noqa: E402
from overcooked_po.sa import ALL_QUERIES  # noqa: E402
from overcooked_po.visibility import observe  # noqa: E402

FILES = ("grader.py", "smm/smm.py", "smm/models/predicates.py")
VIEWS = ("O9", "D4", "V3")
EVERY = 30
#: One question text per query, lower case as the grader cleans it.
TEXTS = {
    ("ingredient_location", "onion"): "where is the nearest available onion?",
    ("ingredient_location", "tomato"): "where is the nearest available tomato?",
    ("ingredient_available", "onion"): "is there at least one available onion?",
    ("ingredient_available", "tomato"): "is there at least one available tomato?",
    ("agent_location", "teammate"): "where is your teammate?",
    ("agent_location", "you"): "where are you?",
    ("pot_fullness", "leftmost"): "how full is the leftmost pot?",
    ("pot_fullness", "rightmost"): "how full is the rightmost pot?",
    ("pot_status", "leftmost"): "what is the leftmost pot's status?",
    ("pot_status", "rightmost"): "what is the rightmost pot's status?",
    ("agent_activity", "teammate"): "what is your teammate doing now?",
    ("agent_activity", "you"): "what are you doing now?",
    ("soups_remaining", None): "how many more soups can be made/delivered, including soups "
                               "in-progress?",
}


def load_authors(checkout: str) -> tuple[str, types.ModuleType, types.ModuleType]:
    """(commit, grader module, smm.smm module) from a git directory of gt-cec/tmm-hai."""
    commit = subprocess.run(["git", "--git-dir", checkout, "rev-parse", "HEAD"], check=True,
                            capture_output=True, text=True).stdout.strip()
    where = Path(tempfile.mkdtemp(prefix="tmm-hai-"))
    for f in FILES:
        text = subprocess.run(["git", "--git-dir", checkout, "show", f"HEAD:{f}"], check=True,
                              capture_output=True, text=True).stdout
        (where / f).parent.mkdir(parents=True, exist_ok=True)
        (where / f).write_text(text)
    sys.path.insert(0, str(where))
    sys.modules["make_smm"] = types.ModuleType("make_smm")
    return commit, importlib.import_module("grader"), importlib.import_module("smm.smm")


def frame(layout, state) -> dict:
    """The study software's log dict of one tick (docs/rules.md#authors-software), from a full-view observation."""
    obs = observe(layout, state, None, "full")

    def soup(o, d):
        d["_ingredients"] = [{"name": x, "position": o.position} for x in o.ingredients]
        tick, time = o.cooking_tick, o.cook_time
        d.update(cooking_tick=tick, cook_time=time, is_cooking=0 <= tick < time,
                 is_ready=0 <= tick and tick >= time, is_idle=tick < 0)
        return d

    objects = []
    for o in obs.objects:
        d = {"name": o.kind, "position": tuple(o.position)}
        objects.append(soup(o, d) if o.kind == "soup" else d)
    players = []
    for p in obs.players:
        held = None
        if p.held is not None:
            held = {"name": p.held.kind, "position": tuple(p.position)}
            if p.held.kind == "soup":
                held = soup(p.held, held)
        players.append({"position": tuple(p.position), "orientation": tuple(p.orientation),
                        "held_object": held})
    return {"state": {"players": players, "objects": objects, "timestep": obs.timestep},
            "layout": layout.name}


def normalise(grader, qid: str, response) -> str:
    """An authors' answer as the grader's scorer reads it (lower case)."""
    if response is None:
        return "none"
    r = str(response).lower()
    if qid == "agent_activity":
        return grader.smm_to_recipe.get(r, r)
    if qid == "soups_remaining":
        n = int(r.split()[0])
        return "no soups" if n <= 0 else "1-2 soups" if n <= 2 else \
            "3-4 soups" if n <= 4 else "5+ soups"
    return r


def run(grader, smm_mod, episode, view: str, shared: bool) -> dict:
    """One round at one robot view: the authors' answers every ``EVERY`` ticks."""
    layout = episode.layout
    true_m = smm_mod.SMM("predicates", visibility="O20", agent="A0")
    robot_m = smm_mod.SMM("predicates", visibility=view, agent="A0")
    pred_m = smm_mod.SMM("predicates", visibility="D4", agent="A1")
    true_m.init_belief_state({"grid": "\n".join(layout.terrain)})
    answers, crash, first = [], None, True
    models = (("true", true_m), ("robot", robot_m), ("pred", pred_m))
    for t, state, _ in episode.replay():
        try:
            s = true_m.convert_log_to_state(frame(layout, state))
            true_m.update(s)
            true_seen = true_m.get_visible_belief_state()
            if first:
                robot_m.model.domain_knowledge = true_seen if shared else copy.deepcopy(true_seen)
                pred_m.model.domain_knowledge = true_seen if shared else copy.deepcopy(true_seen)
                first = False
            robot_m.update(true_seen)
            pred_m.update(robot_m.get_visible_belief_state())
        except Exception as e:  # the authors' code crashed: record it and end the run
            crash = {"tick": t, "error": f"{type(e).__name__}: {e}"}
            break
        if t == 0 or t % EVERY:
            continue
        for q in ALL_QUERIES:
            text = TEXTS[(q.question_id, q.variant)]
            for belief, m in models:
                try:
                    r = normalise(grader, q.question_id, grader.answer_question(m, text))
                except Exception as e:
                    r = f"error: {type(e).__name__}: {e}"
                answers.append([t, q.question_id, q.variant, belief, r])
    return {"episode": episode.path.name, "layout": layout.name, "view": view,
            "shared": shared, "crash": crash, "answers": answers}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--authors", required=True,
                    help="git directory of a clone of https://github.com/gt-cec/tmm-hai "
                    "(e.g. tmm-hai/.git)")
    ap.add_argument("--study", default=str(ROOT / "overcooked_po/data/studies/synthetic"))
    ap.add_argument("--participants", default="P1,P2",
                    help="comma-separated participants whose rounds are used")
    ap.add_argument("--out", default=str(ROOT / "tests/data/tmm_hai_golden.json.gz"))
    args = ap.parse_args(argv)
    commit, grader, smm_mod = load_authors(args.authors)
    wanted = args.participants.split(",")
    episodes = [e for e in load_study(args.study) if e.participant in wanted]
    runs = []
    for e in episodes:
        for view in VIEWS:
            for shared in (True, False):
                with open(os.devnull, "w") as null:
                    out, sys.stdout = sys.stdout, null
                    try:
                        r = run(grader, smm_mod, e, view, shared)
                    finally:
                        sys.stdout = out
                print(f"{e.path.name} {view} shared={shared}: {len(r['answers'])} answers, "
                      f"crash={r['crash']}", file=sys.stderr)
                runs.append(r)
    how = ("python benchmarks/reference/tmm_hai/make_tmm_hai_goldens.py --participants "
           f"{args.participants}")
    files = {}
    for e in episodes:
        raw = e.path.read_bytes()
        files[e.path.name] = {"sha256": hashlib.sha256(raw).hexdigest(),
                              "gz_b64": base64.b64encode(raw).decode()}
    data = {"authors": "https://github.com/gt-cec/tmm-hai", "authors_commit": commit,
            "how": how, "every": EVERY, "episodes": files, "runs": runs}
    tmp = args.out + ".tmp"
    with open(tmp, "wb") as f:
        f.write(gzip.compress(json.dumps(data, sort_keys=True).encode(), mtime=0))
    os.replace(tmp, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
