"""The README and the docs say what the program does: the demo's table as `diffik demo` prints it, the
notes cited by title, the default output directories ignored by git, the errors under their public name."""

from __future__ import annotations

import pathlib
import re
import shutil
import subprocess

import pytest

import diffik as dk
from diffik import demo

ROOT = pathlib.Path(__file__).parents[2]
README = (ROOT / "README.md").read_text()

# A run row ends with the controller's time per step, which depends on the machine: compared without it.
_TIME_CELL = re.compile(r"^(    \S.*?)\s+\d+\.\d$", re.M)


def _without_times(text: str) -> str:
    return _TIME_CELL.sub(r"\1", text).strip()


def _readme_demo_block() -> str:
    m = re.search(r"What it printed[^\n]*\n\n```text\n(.*?)```", README, re.S)
    assert m, "README.md: the demo's output block ('What it printed ... ```text') is missing"
    return m.group(1)


def test_readme_demo_block_is_what_the_demo_prints():
    printed = demo.report(demo.run(None, plots=False))
    shown = _readme_demo_block()
    assert _without_times(shown) == _without_times(printed), (
        "README.md's demo block differs from `diffik demo --no-plots`: paste the table, legend and notes it prints"
    )


def test_demo_legend_names_only_columns_that_exist():
    # The legend says "NAME: meaning" of the table's columns; |q_dot| (the notes' norm of all rates) is none.
    head = demo.table(demo.run(None, plots=False)).splitlines()[0]
    assert "max rate" in head and "max rate: the fastest joint" in demo.METHODS
    assert "|q_dot|" not in head
    assert "|q_dot|:" not in demo.METHODS, "the legend explains a |q_dot| column the table does not have"


def test_demo_notes_explain_the_transpose_run():
    notes = demo.notes(demo.run(None, plots=False))
    assert any(n.startswith("1  transpose:") and "behind" in n for n in notes)


def test_docs_cite_the_notes_by_title_not_by_a_path():
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        assert "shared/reference" not in page.read_text(), f"{page.name} points to a directory a clone lacks"


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="needs git and a clone")
@pytest.mark.parametrize("path", ["diffik-demo/demo_paths.png", "diffik-sim/sim.gif", "reach-panda.npz"])
def test_default_outputs_are_ignored_by_git(path):
    # The README's first command writes ./diffik-demo: a fresh clone's `git status` stays clean.
    done = subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT, check=False)
    assert done.returncode == 0, f"{path} (a default output of the diffik command) is not in .gitignore"


@pytest.mark.parametrize(
    "name",
    [
        "DiffikError",
        "UrdfError",
        "UnknownNameError",
        "ShapeError",
        "NonFiniteError",
        "InvalidParameterError",
        "SingularError",
    ],
)
def test_errors_carry_their_public_name(name):
    cls = getattr(dk, name)
    assert f"{cls.__module__}.{cls.__qualname__}" == f"diffik.{name}"


def test_a_raised_error_prints_its_public_name():
    import traceback

    try:
        dk.robots.panda().fk([0.0] * 6)
    except dk.ShapeError as e:
        line = traceback.format_exception_only(type(e), e)[-1]
    assert line.startswith("diffik.ShapeError: expected 7 joint values, got 6"), line
    assert "diffik.ShapeError: expected 7 joint values, got 6" in README
    assert "_errors" not in README


@pytest.mark.parametrize(
    "intro, robot, q, task",
    [
        ("For the spherical wrist at theta5 = 0:", "spherical_wrist", [0.3, 0.0, -0.8], "full"),
        ("For the planar 2-link arm at theta2 = 0, position task:", "planar2", [0.3, 0.0], "position"),
    ],
)
def test_analysis_doc_shows_what_explain_prints(intro, robot, q, task):
    page = (ROOT / "docs" / "analysis.md").read_text()
    m = re.search(re.escape(intro) + r"\n\n```\n(.*?)```", page, re.S)
    assert m, f"docs/analysis.md: the block after {intro!r} is missing"
    assert m.group(1).strip() == dk.analyze(dk.robots.load(robot), q, task=task).explain().strip()
