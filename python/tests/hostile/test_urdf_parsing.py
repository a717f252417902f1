"""URDF text that attacks the parser: deep nesting, joint cycles, entity expansion, odd documents.

Each reproducer runs in a child process (see conftest.py) so a stack overflow, an abort on a failed
allocation or an endless loop fails its own test only.
"""

from __future__ import annotations

import re

import pytest

from .conftest import assert_diffik_error, assert_raised, reference_file, run_child

#: A refused document is refused at once: the time of the call in the child (parsing a few hundred kB
#: takes about a millisecond; 0.25 s leaves room for a loaded machine).
FAST = 0.25

LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'

# links r, a, b; joints a -> b and b -> a: a cycle that the root r is not part of
CYCLE = f"""<robot name="cycle">
  <link name="r"/><link name="a"/><link name="b"/>
  <joint name="ab" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>{LIMIT}</joint>
  <joint name="ba" type="revolute"><parent link="b"/><child link="a"/><axis xyz="0 0 1"/>{LIMIT}</joint>
</robot>
"""


def one_joint(axis: str = "0 0 1", limit: str = LIMIT, kind: str = "revolute") -> str:
    return (
        f'<robot name="one"><link name="a"/><link name="b"/><joint name="j" type="{kind}">'
        f'<parent link="a"/><child link="b"/><axis xyz="{axis}"/>{limit}</joint></robot>'
    )


# ---------------------------------------------------------------------------
# 1. Deep XML nesting


@pytest.mark.parametrize(
    "expr",
    [
        "'<robot name=\"r\"><link name=\"a\">' + '<x>' * 20000 + '</x>' * 20000 + '</link></robot>'",
        "'<robot name=\"r\"><link name=\"a\">' + '<x>' * 100000",
        "'<robot name=\"r\"><link name=\"a\">' + '<x>' * 65536 + '</x>' * 65536 + '</link></robot>'",
    ],
    ids=["20k-closed", "100k-unclosed", "64k-closed"],
)
def test_deep_nesting_is_a_urdf_error_naming_the_depth(expr):
    out = run_child(f"text = {expr}\nreport(lambda: dk.Model.from_urdf_string(text))").single()
    assert_raised(out, "UrdfError")
    assert re.search(r"nest|depth", out["message"], re.I), out["message"][:500]
    assert out["seconds"] < FAST, f"took {out['seconds']:.2f} s"


# ---------------------------------------------------------------------------
# 2. A joint cycle off the root


@pytest.mark.parametrize("kwargs", ["tip='a'", "base='a'"])
def test_joint_cycle_is_a_urdf_error(kwargs):
    out = run_child(
        f"text = {CYCLE!r}\nreport(lambda: dk.Model.from_urdf_string(text, {kwargs}))",
        timeout=10,
        memory=1 << 30,
    ).single()
    assert_raised(out, "UrdfError")
    assert "cycle" in out["message"].lower(), out["message"][:500]
    assert out["seconds"] < FAST, f"took {out['seconds']:.2f} s"


@pytest.mark.parametrize("kwargs", ["", "base='a', tip='b'", "base='r'", "tip='r'", "base='b', tip='a'"])
def test_other_chains_of_a_cyclic_urdf_end_quickly(kwargs):
    """Not pinned: a loader may refuse every cyclic document or only chains that meet the cycle. Either
    way the call ends at once in a model or a UrdfError."""
    out = run_child(
        f"text = {CYCLE!r}\nreport(lambda: dk.Model.from_urdf_string(text, {kwargs}))",
        timeout=10,
        memory=1 << 30,
    ).single()
    if out["outcome"] == "raised":
        assert_raised(out, "UrdfError", "InvalidParameterError")
    assert out["seconds"] < FAST, f"took {out['seconds']:.2f} s"


def test_panda_with_a_reparented_joint_is_a_cycle_error():
    text = reference_file("panda").read_text()
    pattern = r'(<joint name="panda_joint2".*?<parent link=")panda_link1(")'
    hostile, n = re.subn(pattern, r"\1panda_hand\2", text, count=1, flags=re.S)
    assert n == 1
    out = run_child(
        f"text = {hostile!r}\nreport(lambda: dk.Model.from_urdf_string(text, base='panda_link1', tip='panda_link8'))",
        timeout=10,
        memory=1 << 30,
    ).single()
    assert_raised(out, "UrdfError")
    assert "cycle" in out["message"].lower(), out["message"][:500]
    assert out["seconds"] < FAST, f"took {out['seconds']:.2f} s"


# ---------------------------------------------------------------------------
# 3. Internal entities (a "billion laughs" of one level)

ENTITY_DOC = (
    "'<?xml version=\"1.0\"?><!DOCTYPE robot [<!ENTITY e \"' + 'x' * {size} + '\">]>'"
    " + '<robot name=\"r\"><link name=\"a\">{open}' + '&e;' * {refs} + '{close}</link>"
    '<link name="b"/><joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>\''
)


@pytest.mark.parametrize(
    "size, refs, where",
    [
        (10_000, 10_000, "text"),
        (10_000, 10_000, "attribute"),
        (400_000, 10_000, "text"),
        (400_000, 10_000, "attribute"),
        (10, 133_000, "text"),  # a 400 kB document of references to a short entity
    ],
)
def test_entity_expansion_is_refused_in_bounded_memory(size, refs, where):
    if where == "text":
        open_, close = "", ""
    else:
        open_, close = '<visual><geometry><box size="', '"/></geometry></visual>'
    expr = ENTITY_DOC.format(size=size, refs=refs, open=open_, close=close)
    out = run_child(
        f"text = {expr}\nreport(lambda: dk.Model.from_urdf_string(text))",
        timeout=20,
        memory=1 << 30,
    ).single()
    assert_raised(out, "UrdfError")
    assert out["seconds"] < FAST, f"took {out['seconds']:.2f} s"
    assert out["peak_rss_mb"] < 300, f"peak RSS {out['peak_rss_mb']:.0f} MB"


# ---------------------------------------------------------------------------
# 5. A huge axis is a direction


def test_huge_urdf_axis_is_normalised():
    code = f"""
    huge = dk.Model.from_urdf_string({one_joint("1e300 1e300 0")!r})
    unit = dk.Model.from_urdf_string({one_joint("1 1 0")!r})
    emit("w", huge.jacobian([0.3])[3:, 0])
    emit("ref", unit.jacobian([0.3])[3:, 0])
    """
    out = run_child(code)
    out.ok()
    w, ref = out.data["w"], out.data["ref"]
    s = 2**-0.5
    assert w == pytest.approx([s, s, 0.0], abs=1e-15), w
    assert w == pytest.approx(ref, abs=1e-15)


# ---------------------------------------------------------------------------
# Documents the URDF reader must refuse


@pytest.mark.parametrize(
    "name, text",
    [
        (
            "duplicate-link",
            '<robot name="d"><link name="a"/><link name="b"/><link name="b"/><joint name="j" type="revolute">'
            f'<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>{LIMIT}</joint></robot>',
        ),
        (
            "root-model",
            '<model name="d"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            f'<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>{LIMIT}</joint></model>',
        ),
        (
            "root-sdf",
            '<sdf><robot name="d"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            f'<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>{LIMIT}</joint></robot></sdf>',
        ),
    ],
)
def test_malformed_documents_are_urdf_errors(name, text):
    out = run_child(f"report(lambda: dk.Model.from_urdf_string({text!r}))").single()
    assert_raised(out, "UrdfError")
    if name == "duplicate-link":
        assert "'b'" in out["message"] or '"b"' in out["message"] or " b " in out["message"], out["message"]


def test_a_one_megabyte_unknown_name_gives_a_short_message():
    code = f"""
    robot = dk.robots.panda()
    name = 'x' * 1_000_000
    report(lambda: robot.fk(robot.neutral(), frame=name), 'fk')
    report(lambda: robot.jacobian(robot.neutral(), frame=name), 'jacobian')
    report(lambda: robot.with_tip(name), 'with_tip')
    report(lambda: dk.robots.load(name), 'robot')
    urdf = {one_joint()!r}
    report(lambda: dk.Model.from_urdf_string(urdf, tip=name), 'urdf tip')
    report(lambda: dk.Model.from_urdf_string(urdf, base=name), 'urdf base')
    """
    outs = run_child(code).ok()
    assert len(outs) == 6
    for out in outs:
        assert_raised(out, "UnknownNameError")
        assert out["message_length"] < 2048, f"{out['label']}: message of {out['message_length']} characters"


def test_not_a_urdf_at_all_is_an_error():
    code = """
    for text in ['', ' ', '<', '<robot', '<robot name="r">', '\\x00', '<robot name="r"></robot>', '<?xml?>']:
        report(lambda: dk.Model.from_urdf_string(text), repr(text))
    """
    for out in run_child(code).ok():
        assert_diffik_error(out)
