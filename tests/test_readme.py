"""The code examples of the README and of the docs pages run as written, each on its own, and
every output they show is what they print; the kitchen file and study config shown load.

Each ```python block is self-contained: it runs in a fresh namespace, in an empty folder. An
output is shown on the line of a ``print(...)`` call as ``print(...)  # -> TEXT``; ``...`` in
TEXT stands for any text (doctest's ELLIPSIS) and runs of white space compare equal. A bare
expression (which would print nothing when the block is pasted into a file) is refused, and so
is any other trailing comment on a ``print`` line, so no shown output goes unchecked. A block
after the line ``<!-- test: slow -->`` runs in the slow tier (training, video encoding).
"""

import ast
import contextlib
import doctest
import io
import re
from pathlib import Path

import pytest

from overcooked_po import layouts

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
#: The pages whose snippets are run: the README and every docs page but the generated API pages.
PAGES = [ROOT / "README.md"] + sorted(
    p for p in (ROOT / "docs").rglob("*.md") if p.relative_to(ROOT / "docs").parts[0] != "api")
BLOCK = re.compile(r"(<!-- test: slow -->\n+)?```python\n(.*?)```", re.S)
_CHECKER = doctest.OutputChecker()
_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def blocks(text: str) -> list[tuple[str, bool]]:
    """``(code, slow)`` for each python block of a page."""
    return [(m[2], bool(m[1])) for m in BLOCK.finditer(text)]


def _shown(line: str) -> str | None:
    """The TEXT after ``# ->`` on a line, or None; any other trailing comment is an error."""
    code, hash_, comment = line.partition("#")
    if not hash_:
        return None
    comment = comment.strip()
    if not comment.startswith("->"):
        raise AssertionError(f"line {line.strip()!r}: a print's trailing comment must be "
                             "'# -> TEXT' (put prose on the line above)")
    return comment[2:].strip()


def _is_print(node: ast.stmt) -> bool:
    return (isinstance(node, ast.Expr) and isinstance(node.value, ast.Call)
            and isinstance(node.value.func, ast.Name) and node.value.func.id == "print")


def run_block(block: str, name: str = "snippet") -> list[tuple[str, str, str]]:
    """Run one block statement by statement in a fresh namespace; ``(call, shown, printed)``
    for each ``print`` whose output the block shows."""
    tree = ast.parse(block)
    lines = block.splitlines()
    namespace: dict = {"__name__": "__main__"}
    checks = []
    for node in tree.body:
        if isinstance(node, ast.Expr) and not isinstance(node.value, ast.Constant) \
                and not _is_print(node) and not isinstance(node.value, ast.Call):
            raise AssertionError(f"{name}: {ast.get_source_segment(block, node)!r} is a bare "
                                 "expression, which prints nothing in a script: print it")
        shown = _shown(lines[node.end_lineno - 1]) if _is_print(node) else None
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(ast.Module([node], []), name, "exec"), namespace)
        if shown is not None:
            checks.append((ast.get_source_segment(block, node), shown, out.getvalue()))
    return checks


def _cases():
    for page in PAGES:
        rel = page.relative_to(ROOT).as_posix()
        for i, (code, slow) in enumerate(blocks(page.read_text(encoding="utf-8")), 1):
            marks = [pytest.mark.slow] if slow else []
            yield pytest.param(rel, code, id=f"{rel}#{i}", marks=marks)


@pytest.mark.parametrize(("page", "code"), list(_cases()))
def test_snippet_runs_and_shows_its_real_output(page, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the examples may write files (videos/, runs/) where they run
    for call, shown, printed in run_block(code, page):
        assert _CHECKER.check_output(shown + "\n", printed, _FLAGS), (
            f"{page} shows {call} -> {shown}, but it prints {printed!r}")


def test_the_readme_and_the_docs_have_snippets_with_shown_outputs():
    readme = blocks(README)
    assert len(readme) >= 4
    assert sum(len(re.findall(r"print\(.*# ->", code)) for code, _ in readme) >= 4
    assert len(list(_cases())) >= 20


def test_a_wrong_shown_output_fails():
    with pytest.raises(AssertionError):
        for call, shown, printed in run_block("print(1 + 1)  # -> 3\n"):
            assert _CHECKER.check_output(shown + "\n", printed, _FLAGS), call
    with pytest.raises(AssertionError, match="trailing comment"):
        run_block("print(1 + 1)  # two\n")
    with pytest.raises(AssertionError, match="bare expression"):
        run_block("x = 2\nx + 1\n")
    with pytest.raises(NameError):  # each block is on its own: nothing from an earlier one
        run_block("y = 1\n")
        run_block("print(y)\n")
    assert run_block("x = [1, 2, 3]\nprint(x)  # -> [1, ...]\n") == [
        ("print(x)", "[1, ...]", "[1, 2, 3]\n")]


def test_a_slow_block_is_marked():
    text = "<!-- test: slow -->\n\n```python\nprint(1)\n```\n\n```python\nprint(2)\n```\n"
    assert blocks(text) == [("print(1)\n", True), ("print(2)\n", False)]


def test_kitchen_example_loads(tmp_path):
    page = (ROOT / "docs" / "tutorials" / "extend.md").read_text(encoding="utf-8")
    text = re.search(r"```text\n(# two cooks.*?)```", page, re.S).group(1)
    path = tmp_path / "tiny_study.kitchen"
    path.write_text(text)
    layout = layouts.load(path, horizon=300)
    assert layout.name == "tiny_study" and layout.horizon == 300 and layout.auto_cook
    assert layout.n_players == 2 and len(layout.start_items) == 5


def test_study_config_example_loads(tmp_path):
    from overcooked_po.study import load_config

    page = (ROOT / "docs" / "study.md").read_text(encoding="utf-8")
    text = re.search(r"```toml\n(.*?)```", page, re.S).group(1)
    path = tmp_path / "study.toml"
    path.write_text(text, encoding="utf-8")
    config = load_config(path)
    assert config.sagat_interval_s == 30 and config.stages[0].kitchen == "RSMM1"
    assist = config.stages_for("tell-only")[1]
    assert (assist.robot, assist.robot_telling, assist.robot_helping) == (
        "astar-assist", True, False)
