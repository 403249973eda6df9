"""The README's code examples run as written, and its kitchen file loads."""

import re
from pathlib import Path

from overcooked_po import layouts

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def test_python_examples_run():
    namespace: dict = {}
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert len(blocks) >= 5
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)


def test_kitchen_example_loads(tmp_path):
    text = re.search(r"```\n(# two cooks.*?)```", README, re.S).group(1)
    path = tmp_path / "tiny_study.kitchen"
    path.write_text(text)
    layout = layouts.load(path, horizon=300)
    assert layout.name == "tiny_study" and layout.horizon == 300 and layout.auto_cook
    assert layout.n_players == 2 and len(layout.start_items) == 5
