"""How often the ``tmm-hai`` mode answers as the authors' software did, per view, belief mode and
belief, on the golden file that ``make_tmm_hai_goldens.py`` wrote::

    python benchmarks/reference/tmm_hai/agreement.py [--fix can-see-sign,...] [GOLDEN]

``--fix`` switches defects off in the mode (the golden stays the software as it ran), which shows
how much each defect changes the answers. Answers the authors' code could not give (it raised)
are left out; runs it crashed in stop at the crash.
"""

from __future__ import annotations

import argparse
import base64
import collections
import gzip
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from overcooked_po.belief import BeliefChain, TmmHaiDefects  # noqa: E402
from overcooked_po.data import read_episode  # noqa: E402
from overcooked_po.data.study import load_study  # noqa: E402
from overcooked_po.sa import Query, answer  # noqa: E402
from overcooked_po.sa.tmm_hai import grader_response  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("golden", nargs="?", default=str(ROOT / "tests/data/tmm_hai_golden.json.gz"))
    ap.add_argument("--fix", default="", help="comma-separated defects to switch off")
    ap.add_argument("--study", default=str(ROOT / "overcooked_po/data/studies/synthetic"),
                    help="where the rounds are when the golden file does not embed them")
    args = ap.parse_args(argv)
    fix = [x for x in args.fix.split(",") if x]
    data = json.loads(gzip.decompress(Path(args.golden).read_bytes()))
    if "episodes" in data:
        study = {}
        with tempfile.TemporaryDirectory() as where:
            for name, f in data["episodes"].items():
                path = Path(where) / name
                path.write_bytes(base64.b64decode(f["gz_b64"]))
                study[name] = read_episode(path)
    else:
        study = {e.path.name: e for e in load_study(args.study)}
    total, bad = collections.Counter(), collections.Counter()
    for run in data["runs"]:
        e = study[run["episode"]]
        want = collections.defaultdict(list)
        for t, qid, variant, belief, response in run["answers"]:
            want[t].append((Query(qid, variant), belief, response))
        d = TmmHaiDefects(shared_belief=run["shared"]).fixed(*fix)
        chain = BeliefChain(e.layout, run["view"], "D4", tracker="tmm-hai", defects=d)
        last = max(want, default=0)
        for t, state, _ in e.replay():
            chain.reset(state) if t == 0 else chain.update(state)
            for q, belief, response in want.get(t, ()):
                if response.startswith("error"):
                    continue
                key = (run["view"], "shared" if run["shared"] else "independent", belief)
                total[key] += 1
                a = answer(q, getattr(chain, belief), 1, rules="tmm-hai", defects=d)
                bad[key] += grader_response(a) != response
            if t >= last:
                break
    print(f"authors' commit {data['authors_commit']}; defects fixed: {', '.join(fix) or 'none'}")
    print(f"{'view':5} {'belief mode':12} {'belief':6} {'answers':>8} {'agree':>8}")
    for key in sorted(total):
        print(f"{key[0]:5} {key[1]:12} {key[2]:6} {total[key]:8d} "
              f"{1 - bad[key] / total[key]:8.2%}")
    n, b = sum(total.values()), sum(bad.values())
    print(f"all: {n} answers, {n - b} equal ({(n - b) / n:.2%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
