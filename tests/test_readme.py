"""The README's code examples run as written, every output they show is what they print, and
its kitchen file loads.

An output is written on the line of a bare expression as ``expr  # -> REPR``; ``...`` in REPR
stands for any text (doctest's ELLIPSIS). A bare expression may carry no other trailing
comment, so no shown value goes unchecked.
"""

import ast
import doctest
import re
from pathlib import Path

import pytest

from overcooked_po import layouts

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, re.S)
_CHECKER = doctest.OutputChecker()
_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _shown(line: str) -> str | None:
    """The REPR after ``# ->`` on a line, or None; any other trailing comment is an error."""
    code, hash_, comment = line.partition("#")
    if not hash_:
        return None
    comment = comment.strip()
    if not comment.startswith("->"):
        raise AssertionError(f"README line {line.strip()!r}: a bare expression's trailing "
                             "comment must be '# -> REPR' (put prose on the line above)")
    return comment[2:].strip()


def run_block(block: str, namespace: dict) -> list[tuple[str, str, str]]:
    """Run one block statement by statement; ``(expression, shown, actual repr)`` for each
    expression whose output the README shows."""
    tree = ast.parse(block)
    lines = block.splitlines()
    checks = []
    for node in tree.body:
        if isinstance(node, ast.Expr) and not isinstance(node.value, ast.Constant):
            value = eval(compile(ast.Expression(node.value), "README.md", "eval"), namespace)
            shown = _shown(lines[node.end_lineno - 1])
            if shown is not None:
                checks.append((ast.get_source_segment(block, node), shown, repr(value)))
        else:
            exec(compile(ast.Module([node], []), "README.md", "exec"), namespace)
    return checks


def test_python_examples_run_and_show_their_real_output(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the examples write files (videos/) where they run
    namespace: dict = {}
    assert len(BLOCKS) >= 5
    checks = [c for block in BLOCKS for c in run_block(block, namespace)]
    assert len(checks) >= 10
    for expr, shown, actual in checks:
        assert _CHECKER.check_output(shown + "\n", actual + "\n", _FLAGS), (
            f"README shows {expr} -> {shown}, but it gives {actual}")
    assert (tmp_path / "videos" / "rl-video-episode-0.mp4").stat().st_size > 1000


def test_a_wrong_shown_output_fails():
    with pytest.raises(AssertionError):
        checks = run_block("1 + 1  # -> 3\n", {})
        for expr, shown, actual in checks:
            assert _CHECKER.check_output(shown + "\n", actual + "\n", _FLAGS), expr
    with pytest.raises(AssertionError, match="trailing comment"):
        run_block("1 + 1  # two\n", {})
    assert run_block("x = [1, 2, 3]\nx  # -> [1, ...]\n", {}) == [("x", "[1, ...]", "[1, 2, 3]")]


def test_kitchen_example_loads(tmp_path):
    text = re.search(r"```\n(# two cooks.*?)```", README, re.S).group(1)
    path = tmp_path / "tiny_study.kitchen"
    path.write_text(text)
    layout = layouts.load(path, horizon=300)
    assert layout.name == "tiny_study" and layout.horizon == 300 and layout.auto_cook
    assert layout.n_players == 2 and len(layout.start_items) == 5
