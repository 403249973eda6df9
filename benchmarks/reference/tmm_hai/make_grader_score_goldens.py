"""Golden grader scores from the authors' study software (``gt-cec/tmm-hai`` ``grader.py``).

Loads the authors' grading code from a checkout outside the package (as
``make_tmm_hai_goldens.py`` does) and calls its ``score_response(question, model response,
participant response)`` -- the call ``grade_user`` makes to score a model "w.r.t. user" -- on
every query of the bank (the question as the grader cleans the study page's HTML), every
response :data:`overcooked_po.sa.tmm_hai.GRADER_RESPONSES` lists for it (for the soups
question also the raw counts ``"0 soups"`` .. ``"12 soups"`` the grader's model answers), and
every option the participant could pick (lower case, as the grader reads the log). Where the
authors' code raises, the error is recorded.

    python benchmarks/reference/tmm_hai/make_grader_score_goldens.py \\
        --authors tmm-hai/.git --out tests/data/tmm_hai_grader_scores.json

Output (JSON, one score a line): ``{"authors", "authors_commit", "how", "scores":
[[question_id, variant, question, response, participant_option, score or "error: ..."],
...]}``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path[:0] = [str(ROOT), str(HERE)]

from make_tmm_hai_goldens import load_authors  # noqa: E402

from overcooked_po.sa import ALL_QUERIES  # noqa: E402
from overcooked_po.sa.tmm_hai import GRADER_RESPONSES  # noqa: E402

#: Raw soup counts the grader's models answer, beside the options.
SOUP_COUNTS = tuple(f"{n} soups" for n in range(13))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--authors", required=True,
                    help="git directory of a clone of https://github.com/gt-cec/tmm-hai "
                    "(e.g. tmm-hai/.git)")
    ap.add_argument("--out", default=str(ROOT / "tests/data/tmm_hai_grader_scores.json"))
    args = ap.parse_args(argv)
    commit, grader, _ = load_authors(args.authors)
    scores = []
    for q in ALL_QUERIES:
        text = grader.clean_question_string(q.html)
        responses = GRADER_RESPONSES[q.question_id]
        if q.question_id == "soups_remaining":
            responses += SOUP_COUNTS
        for r in responses:
            for o in q.options:
                try:
                    s = float(grader.score_response(text, r, o.lower()))
                except Exception as e:  # the authors' code refused the pair: record it
                    s = f"error: {type(e).__name__}: {e}"
                scores.append([q.question_id, q.variant, text, r, o, s])
    head = {"authors": "https://github.com/gt-cec/tmm-hai", "authors_commit": commit,
            "how": "python benchmarks/reference/tmm_hai/make_grader_score_goldens.py"}
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:  # one score per line, so a change shows as a readable diff
        f.write(json.dumps(head)[:-1] + ', "scores": [\n')
        f.write(",\n".join(json.dumps(row) for row in scores) + "\n]}\n")
    os.replace(tmp, args.out)
    print(f"{len(scores)} scores -> {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
