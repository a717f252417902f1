"""The Python snippets of the README and the docs run as written: every ```python block that imports
diffik is executed on its own, so it must be self-contained."""

from __future__ import annotations

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _snippets():
    for page in PAGES:
        for i, block in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), re.S)):
            if "import diffik as dk" in block:
                yield pytest.param(block, id=f"{page.name}-{i}")


@pytest.mark.parametrize("block", list(_snippets()))
def test_snippet_runs(block, capsys):
    exec(compile(block, "<snippet>", "exec"), {"__name__": "snippet"})
