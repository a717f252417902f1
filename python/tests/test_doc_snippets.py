"""The Python snippets of the README and the docs run as written: every ```python block that imports
diffik is executed on its own, so it must be self-contained.

A value written in a snippet's comment is checked against what the line gives: a statement followed by
``# LITERAL``, ``# LITERAL: words`` or ``# UNIT: NUMBER words`` (``# m: 1.4e-3``, ``# ('internal', 2)``,
``# (6, 7)`` after an array) must give that value; numbers agree to the digits written (1.4e-3 means
1.35e-3 to 1.45e-3), a tuple of integers is an array's shape, and ``...`` closes a list that goes on."""

from __future__ import annotations

import ast
import io
import pathlib
import re
import tokenize

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_UNIT_NUMBER = re.compile(r"^[A-Za-z/ ]{1,12}:\s*([-+]?\d[\d.]*(?:e[-+]?\d+)?)\b")
_NO_VALUE = object()


def _snippets():
    for page in PAGES:
        for i, block in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), re.S)):
            if "import diffik as dk" in block:
                yield pytest.param(block, id=f"{page.name}-{i}")


def _comments(source: str) -> dict[int, str]:
    """Line number -> the text of the comment that ends it."""
    out = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            out[tok.start[0]] = tok.string[1:].strip()
    return out


def _written_value(comment: str):
    """The value a comment states, or _NO_VALUE when it states none (it is words)."""
    m = _UNIT_NUMBER.match(comment)
    if m:
        return m.group(1)  # kept as text: its digits say the precision
    for candidate in (comment, comment.split(":", 1)[0]):
        try:
            return ast.literal_eval(candidate.strip())
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            continue
    return _NO_VALUE


def _agrees(value, written) -> bool:
    if isinstance(written, str) and re.fullmatch(r"[-+]?\d[\d.]*(?:e[-+]?\d+)?", written):
        mantissa = written.lower().split("e")[0]
        exponent = int(written.lower().split("e")[1]) if "e" in written.lower() else 0
        decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
        return abs(float(value) - float(written)) <= 0.5 * 10.0 ** (exponent - decimals) * (1 + 1e-9)
    if isinstance(written, tuple) and isinstance(value, np.ndarray) and all(isinstance(k, int) for k in written):
        return value.shape == written
    if isinstance(written, (tuple, list)) and isinstance(value, (tuple, list)):
        if written and written[-1] is Ellipsis:
            return len(value) >= len(written) - 1 and all(map(_agrees, value, written[:-1]))
        return len(value) == len(written) and all(map(_agrees, value, written))
    if isinstance(written, bool) or isinstance(value, (bool, np.bool_)):
        return bool(value) is written if isinstance(written, bool) else False
    if isinstance(written, (int, float)) and not isinstance(written, bool):
        return np.isclose(float(value), written, rtol=1e-12, atol=0.0)
    return value == written


def _run(block: str) -> list[str]:
    """Executes ``block`` statement by statement; returns the comments whose value disagrees."""
    comments = _comments(block)
    namespace: dict = {"__name__": "snippet"}
    wrong = []
    for stmt in ast.parse(block).body:
        written = _written_value(comments.get(stmt.end_lineno, "")) if stmt.end_lineno in comments else _NO_VALUE
        if isinstance(stmt, ast.Expr) and written is not _NO_VALUE:
            value = eval(compile(ast.Expression(stmt.value), "<snippet>", "eval"), namespace)
        else:
            exec(compile(ast.Module([stmt], []), "<snippet>", "exec"), namespace)
            single = isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 and isinstance(stmt.targets[0], ast.Name)
            if not (single and isinstance(written, tuple)):
                continue  # a comment on an assignment is checked when it is an array's shape
            value = namespace[stmt.targets[0].id]
            if not isinstance(value, np.ndarray):
                continue
        if not _agrees(value, written):
            line = block.splitlines()[stmt.end_lineno - 1].strip()
            wrong.append(f"{line!r} gives {value!r}")
    return wrong


@pytest.mark.parametrize("block", list(_snippets()))
def test_snippet_runs(block, capsys):
    wrong = _run(block)
    assert not wrong, "a snippet's comment states a value the line does not give: " + "; ".join(wrong)


@pytest.mark.parametrize(
    "comment, value, agrees",
    [
        ("m: 1.4e-3", 0.00283, False),
        ("m: 1.4e-3", 0.00141, True),
        ("m: 1.4e-3 for this 2 s circle", 0.00136, True),
        ("('internal', 2)", ("internal", 2), True),
        ("('internal', 2)", ("boundary", 2), False),
        ("(6, 7)", np.zeros((6, 7)), True),
        ("(6, 7)", np.zeros((7, 6)), False),
        ("'ok', [('velocity', 3), ...]: which limits hold", ("ok", [("velocity", 3), ("position", 1)]), True),
    ],
)
def test_comment_values_are_checked(comment, value, agrees):
    written = _written_value(comment)
    assert written is not _NO_VALUE
    assert _agrees(value, written) is agrees
    assert _written_value("(N, 7) within the joint limits") is _NO_VALUE
