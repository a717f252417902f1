"""Hostile collision meshes and URDF collision elements: each load runs in a child process (see
conftest.py) with a memory limit, and must end in a DiffikError, quickly, without a crash."""

from __future__ import annotations

import pytest

from .conftest import assert_diffik_error, run_child

LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'


def urdf(geometry: str) -> str:
    return (
        '<robot name="r"><link name="a"/><link name="b"><collision><geometry>'
        f"{geometry}</geometry></collision></link>"
        f'<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>{LIMIT}'
        "</joint></robot>"
    )


# Each case writes `mesh.stl` (bytes from the Python expression) next to the URDF.
CASES = {
    # A binary header that claims 4 billion triangles in a 134-byte file.
    "lying-count": "bytes(80) + (2**32 - 1).to_bytes(4, 'little') + bytes(50)",
    # A count that matches the size, with NaN coordinates.
    "nan": "bytes(80) + (1).to_bytes(4, 'little') + bytes(12) + b'\\x00\\x00\\xc0\\x7f' * 9 + bytes(2)",
    # ASCII that never ends a vertex, and one with text in place of numbers.
    "ascii-truncated": "b'solid x\\n' + b'vertex 1 2 3\\n' * 100000 + b'vertex 1 2'",
    "ascii-text": "b'solid x\\n vertex a b c\\n'",
    # Flat: every point on one plane.
    "flat": "bytes(80) + (1).to_bytes(4, 'little') + bytes(50)",
    # Random bytes.
    "garbage": "bytes(range(256)) * 40",
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_hostile_stl_is_a_diffik_error(case, tmp_path):
    expr = CASES[case]
    code = f"""
import pathlib
d = pathlib.Path({str(tmp_path)!r})
(d / "mesh.stl").write_bytes({expr})
text = {urdf('<mesh filename="mesh.stl"/>')!r}
(d / "r.urdf").write_text(text)
robot = dk.Model.from_urdf(str(d / "r.urdf"))
report(lambda: dk.collision.CollisionModel(robot, urdf=str(d / "r.urdf")))
"""
    out = run_child(code).single()
    assert_diffik_error(out)
    assert out["seconds"] < 2.0, f"took {out['seconds']:.2f} s"


@pytest.mark.parametrize(
    "geometry",
    [
        '<sphere radius="-1"/>',
        '<sphere radius="nan"/>',
        '<box size="1 0 1"/>',
        '<cylinder radius="0.1" length="-2"/>',
        '<mesh filename="package://nowhere/m.stl"/>',
        '<mesh filename="/nonexistent/m.stl"/>',
        '<mesh filename="m.obj"/>',
    ],
)
def test_bad_collision_elements_are_urdf_errors(geometry, tmp_path):
    code = f"""
import pathlib
d = pathlib.Path({str(tmp_path)!r})
(d / "m.obj").write_text("v 0 0 0")
(d / "r.urdf").write_text({urdf(geometry)!r})
robot = dk.Model.from_urdf(str(d / "r.urdf"))
report(lambda: dk.collision.CollisionModel(robot, urdf=str(d / "r.urdf")))
"""
    out = run_child(code).single()
    assert_diffik_error(out)
