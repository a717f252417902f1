"""dk.collision: shapes, distances checked by hand and against their definitions, distance Jacobians
against central differences, URDF collision elements with STL meshes, errors."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk
from diffik import collision as dc


def translation(x, y, z):
    t = np.eye(4)
    t[:3, 3] = [x, y, z]
    return t


def one_joint_arm():
    """A single revolute joint about z at the origin, link1 along x."""
    b = dk.ModelBuilder("arm", "base")
    b.joint("j1", "revolute", "base", "link1", np.eye(4), [0, 0, 1], lower=-3, upper=3)
    b.frame("tip", "link1", translation(1.0, 0, 0))
    return b.build("tip")


def test_shapes_keep_their_parameters():
    assert dc.Sphere(0.2).radius == 0.2 and dc.Sphere(0.2).kind == "sphere"
    c = dc.Capsule(0.1, 0.4)
    assert c.length == pytest.approx(0.4) and np.allclose(c.a, [0, 0, -0.2]) and np.allclose(c.b, [0, 0, 0.2])
    c = dc.Capsule(0.1, a=[0, 0, 0], b=[1, 0, 0])
    assert c.length == pytest.approx(1.0)
    assert np.allclose(dc.Box([0.1, 0.2, 0.3]).half_extents, [0.1, 0.2, 0.3])
    h = dc.HalfSpace([0, 0, 2.0], 0.5)
    assert np.allclose(h.normal, [0, 0, 1]) and h.offset == 0.5
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    assert dc.ConvexHull(cube).vertices.shape == (8, 3)
    assert isinstance(dc.Sphere(1.0), dc.Shape)


def test_two_spheres_by_hand():
    # A sphere of radius 0.1 on a one-joint arm's tip and an obstacle sphere of radius 0.2.
    robot = one_joint_arm()
    cm = dc.CollisionModel(robot, geometries=[("tip", dc.Sphere(0.1))])
    cm.add_obstacle("ball", dc.Sphere(0.2), translation(2.0, 0.0, 0.0))
    d = cm.distances([0.0])
    assert d.names == [("tip_0", "ball")]
    assert d.distance[0] == pytest.approx(0.7, abs=1e-15)
    assert np.allclose(d.points_a[0], [1.1, 0, 0]) and np.allclose(d.points_b[0], [1.8, 0, 0])
    assert np.allclose(d.normals[0], [1, 0, 0])
    # At q = pi/2 the tip is at (0, 1, 0): the centres are sqrt(5) apart.
    assert cm.min_distance([np.pi / 2]) == pytest.approx(np.sqrt(5.0) - 0.3, abs=1e-14)
    # d/dq of |c(q) - (2, 0, 0)| at q = 0 is 0 (moving perpendicular); at pi/2 it is 2 / sqrt(5).
    assert cm.distance_jacobian([0.0])[0, 0] == pytest.approx(0.0, abs=1e-15)
    assert cm.distance_jacobian([np.pi / 2])[0, 0] == pytest.approx(2.0 / np.sqrt(5.0), abs=1e-14)
    cm.set_obstacle_pose("ball", translation(1.2, 0.0, 0.0))
    assert cm.in_collision([0.0]) and cm.min_distance([0.0]) == pytest.approx(-0.1, abs=1e-15)


def test_witness_points_satisfy_the_sign_convention(rng):
    robot = dk.robots.panda()
    cm = dc.CollisionModel.builtin(robot)
    cm.add_obstacle("crate", dc.Box([0.2, 0.1, 0.1]), translation(0.5, 0.0, 0.3))
    cm.add_obstacle("floor", dc.HalfSpace([0, 0, 1], -0.1))
    lo, hi = robot.lower, robot.upper
    for _ in range(CASES):
        d = cm.distances(rng.uniform(lo, hi))
        assert np.allclose(d.points_b - d.points_a, d.distance[:, None] * d.normals, atol=1e-12)
        assert np.allclose(np.linalg.norm(d.normals, axis=1), 1.0)


def test_distance_jacobian_matches_central_differences(rng):
    robot = dk.robots.panda()
    cm = dc.CollisionModel.builtin(robot)
    cm.add_obstacle("ball", dc.Sphere(0.15), translation(0.4, 0.2, 0.5))
    cm.add_obstacle("floor", dc.HalfSpace([0, 0, 1], -0.1))
    lo, hi = robot.lower, robot.upper
    h = 1e-6
    checked = 0
    for _ in range(max(CASES // 2, 3)):
        q = rng.uniform(lo, hi)
        jac = cm.distance_jacobian(q)
        d0 = cm.distances(q).distance
        fd = np.empty_like(jac)
        fd2 = np.empty_like(jac)
        for j in range(robot.nv):
            e = np.zeros(robot.nv)
            e[j] = h
            fd[:, j] = (cm.distances(q + e).distance - cm.distances(q - e).distance) / (2 * h)
            fd2[:, j] = (cm.distances(q + 2 * e).distance - cm.distances(q - 2 * e).distance) / (4 * h)
        smooth = (d0 > 5e-3) & (np.abs(fd - fd2).max(axis=1) < 1e-6)
        assert np.abs(jac[smooth] - fd[smooth]).max(initial=0.0) < 1e-6
        checked += int(smooth.sum())
    assert checked > 20


def test_the_broad_phase_skips_far_pairs_with_a_lower_bound():
    robot = dk.robots.panda()
    cm = dc.CollisionModel.builtin(robot)
    cm.add_obstacle("far", dc.Sphere(0.1), translation(5.0, 0.0, 0.0))
    q = robot.neutral()
    every = cm.distances(q)
    near = cm.distances(q, max_distance=0.05)
    skipped = ~near.computed
    assert near.computed.dtype == bool and skipped.any() and every.computed.all()
    assert np.all(near.distance[skipped] > 0.05) and np.all(near.distance[skipped] <= every.distance[skipped])
    assert np.array_equal(near.distance[~skipped], every.distance[~skipped])
    jac = cm.distance_jacobian(q, max_distance=0.05)
    assert np.all(jac[skipped] == 0.0)


def test_builtin_sets_and_their_pairs():
    for name in ["panda", "ur5", "iiwa14"]:
        robot = dk.robots.load(name)
        cm = dc.CollisionModel.builtin(robot)
        assert len(cm.pairs) >= 10
        assert not cm.in_collision(robot.neutral())
        for a, b, dist in cm.excluded_pairs:
            assert dist < 0.05 and (a, b) not in cm.pairs  # touching at neutral, or never apart
    with pytest.raises(dk.UnknownNameError, match="iiwa14"):
        dc.CollisionModel.builtin(dk.robots.planar2())


def test_given_pairs_replace_the_default_ones():
    robot = dk.robots.panda()
    cm = dc.CollisionModel(
        robot,
        geometries=[("panda_link1", dc.Capsule(0.06, 0.2)), ("panda_hand", dc.Sphere(0.05), translation(0, 0, 0.05))],
        pairs=[("panda_link1_0", "panda_hand_0")],
    )
    assert cm.pairs == [("panda_link1_0", "panda_hand_0")] and cm.geometry_names == ["panda_link1_0", "panda_hand_0"]


def binary_stl(triangles) -> bytes:
    out = bytearray(80) + struct.pack("<I", len(triangles))
    for t in triangles:
        out += struct.pack("<3f", 0, 0, 0)
        for v in t:
            out += struct.pack("<3f", *v)
        out += b"\0\0"
    return bytes(out)


def tetrahedron(s):
    p = [(0, 0, 0), (s, 0, 0), (0, s, 0), (0, 0, s)]
    return [(p[0], p[1], p[2]), (p[0], p[1], p[3]), (p[0], p[2], p[3]), (p[1], p[2], p[3])]


URDF = """<robot name="arm">
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="l1"><collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision></link>
  <link name="l2"><collision><geometry><mesh filename="package://pkg/meshes/tet.stl"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""


def test_urdf_collision_elements_with_a_mesh(tmp_path):
    (tmp_path / "pkg" / "meshes").mkdir(parents=True)
    (tmp_path / "pkg" / "meshes" / "tet.stl").write_bytes(binary_stl(tetrahedron(0.1)))
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(URDF)
    robot = dk.Model.from_urdf(str(urdf))
    cm = dc.CollisionModel(robot, urdf=urdf, package_dirs=[tmp_path])
    assert cm.geometry_names == ["base_0", "l1_0", "l2_0"]
    assert cm.pairs == [("base_0", "l2_0")]
    capsules = dc.CollisionModel(robot, urdf=str(urdf), package_dirs=[str(tmp_path)], mesh="capsule")
    assert capsules.min_distance([0.0, 0.0]) > cm.min_distance([0.0, 0.0]) - 0.1
    with pytest.raises(dk.UrdfError, match="package_dirs"):
        dc.CollisionModel(robot, urdf=urdf)
    with pytest.raises(dk.UnknownNameError, match="capsule"):
        dc.CollisionModel(robot, urdf=urdf, package_dirs=[tmp_path], mesh="cylinder")


def test_bad_input_says_how_to_fix_it():
    robot = dk.robots.panda()
    with pytest.raises(dk.InvalidParameterError, match="positive"):
        dc.Sphere(-1.0)
    with pytest.raises(dk.ShapeError, match=r"\(3,\)"):
        dc.Box([1.0, 2.0])
    with pytest.raises(dk.InvalidParameterError, match="length= .* a= and b="):
        dc.Capsule(0.1)
    with pytest.raises(dk.InvalidParameterError, match="volume"):
        dc.ConvexHull(np.zeros((5, 3)))
    with pytest.raises(dk.InvalidParameterError, match="half-space"):
        dc.CollisionModel(robot, geometries=[("panda_link1", dc.HalfSpace([0, 0, 1]))])
    with pytest.raises(dk.UnknownNameError, match="panda_link1"):
        dc.CollisionModel(robot, geometries=[("panda_linkX", dc.Sphere(0.1))])
    with pytest.raises(dk.InvalidParameterError, match=r"geometries\[0\]"):
        dc.CollisionModel(robot, geometries=[("panda_link1",)])
    with pytest.raises(dk.InvalidParameterError, match="geometries="):
        dc.CollisionModel(robot)
    cm = dc.CollisionModel.builtin(robot)
    cm.add_obstacle("ball", dc.Sphere(0.1))
    with pytest.raises(dk.UnknownNameError, match="ball"):
        cm.set_obstacle_pose("bal", np.eye(4))
    with pytest.raises(dk.InvalidParameterError, match="exists"):
        cm.add_obstacle("ball", dc.Sphere(0.1))
    with pytest.raises(dk.ShapeError, match=r"\(4, 4\)"):
        cm.set_obstacle_pose("ball", np.eye(3))
    with pytest.raises(dk.ShapeError, match=r"\(7,\)"):
        cm.distances(np.zeros(6))
    with pytest.raises(dk.NonFiniteError):
        cm.distances(np.full(7, np.nan))
    with pytest.raises(dk.InvalidParameterError, match="max_distance"):
        cm.distances(robot.neutral(), max_distance=float("nan"))
    with pytest.raises(dk.InvalidParameterError, match="real numbers"):
        cm.distances(["a"] * 7)


#: coal's GJK on the hulls against diffik's (parry's GJK, certified below).
TOL_COAL = 1e-6
# parry's GJK on two hulls stops within about 1e-8 m of the support planes (its normal is good to about
# 1e-6): the witness points and the certified gap are held to 1e-7 m (worst seen over 100 configurations of
# each robot: 1.1e-8 m).
HULL_TOL = 1e-7


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_urdf_mesh_hulls_against_coal_with_a_certificate(name):
    """A real URDF's STL collision meshes as convex hulls, against Pinocchio's geometry model with coal's
    (qhull's) convex hulls of the same meshes, read by their own loaders. Each distance is also certified: the
    witness points lie on the supporting planes of the mesh vertices along the normal, and the gap of
    the vertex sets along it (a lower bound of the distance) equals the distance."""
    pin = pytest.importorskip("pinocchio")
    coal = pytest.importorskip("coal")
    from conftest import reference_urdf

    path, base, tip, _ = reference_urdf(name)
    share = path.parents[4]
    robot = dk.Model.from_urdf(str(path), base=base, tip=tip)
    cm = dc.CollisionModel(robot, urdf=path, package_dirs=[share])
    model = pin.buildModelFromUrdf(str(path))
    gm = pin.buildGeomFromUrdf(model, str(path), pin.COLLISION, package_dirs=[str(share)])
    for g in gm.geometryObjects:
        if hasattr(g.geometry, "buildConvexHull"):
            g.geometry.buildConvexHull(True, "Qt")  # qhull's hull of the mesh vertices
            g.geometry = g.geometry.convex
    data, gdata = model.createData(), pin.GeometryData(gm)
    idx = [model.joints[model.getJointId(n)].idx_q for n in robot.joint_names]
    rng = np.random.default_rng(7)
    compared, worst = 0, (0.0, 0.0)
    for _ in range(max(CASES // 2, 5)):
        q = rng.uniform(robot.lower, robot.upper)
        full = pin.neutral(model)
        full[idx] = q
        pin.updateGeometryPlacements(model, data, gm, gdata, full)
        d = cm.distances(q)
        for (a, b), dist, pa, pb, n in zip(d.names, d.distance, d.points_a, d.points_b, d.normals, strict=True):
            ia, ib = gm.getGeometryId(a), gm.getGeometryId(b)
            ga, gb = gm.geometryObjects[ia].geometry, gm.geometryObjects[ib].geometry
            if not (hasattr(ga, "points") and hasattr(gb, "points")):
                continue
            oa, ob = gdata.oMg[ia], gdata.oMg[ib]
            req, res = coal.DistanceRequest(), coal.DistanceResult()
            req.gjk_tolerance = 1e-9
            ref = coal.distance(
                ga,
                coal.Transform3s(oa.rotation, oa.translation),
                gb,
                coal.Transform3s(ob.rotation, ob.translation),
                req,
                res,
            )
            if ref < 1e-3 or dist < 1e-3:
                continue
            compared += 1
            va = np.asarray(ga.points()) @ oa.rotation.T + oa.translation
            vb = np.asarray(gb.points()) @ ob.rotation.T + ob.translation
            support = max(abs((va @ n).max() - pa @ n), abs((vb @ n).min() - pb @ n))
            gap = abs(((vb @ n).min() - (va @ n).max()) - dist)
            worst = (max(worst[0], support), max(worst[1], gap))
            assert support < HULL_TOL and gap < HULL_TOL, (a, b, support, gap)
            assert abs(ref - dist) < TOL_COAL, (a, b, dist, ref)
    print(f"worst support-plane offset {worst[0]:.1e} m, gap against distance {worst[1]:.1e} m")
    assert compared > 20


def test_geometries_and_obstacles_read_back():
    """The collision model's shapes as given: frames, placements, shape parameters, obstacle poses."""
    robot = dk.robots.panda()
    cm = dc.CollisionModel.builtin(robot)
    items = cm.geometries
    assert [g[0] for g in items] == cm.geometry_names
    assert all(frame in robot.frame_names for _, frame, _, _ in items)
    assert all(isinstance(shape, dc.Capsule) and placement.shape == (4, 4) for _, _, shape, placement in items)
    hull = dc.ConvexHull(np.random.default_rng(SEED).normal(size=(30, 3)))
    cube = dc.Box([0.1, 0.2, 0.3])
    pose = translation(0.4, 0.0, 0.5)
    cm.add_obstacle("hull", hull, pose)
    cm.add_obstacle("cube", cube)
    cm.add_obstacle("floor", dc.HalfSpace([0, 0, 1], -0.2))
    (n1, s1, p1), (n2, s2, p2), (n3, s3, _) = cm.obstacles
    assert (n1, n2, n3) == ("hull", "cube", "floor")
    assert isinstance(s1, dc.ConvexHull) and np.array_equal(s1.vertices, hull.vertices)
    np.testing.assert_array_equal(p1, pose)
    assert isinstance(s2, dc.Box) and np.array_equal(s2.half_extents, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(p2, np.eye(4))
    assert isinstance(s3, dc.HalfSpace) and s3.offset == -0.2
    s = dc.Sphere(0.3)
    arm = one_joint_arm()
    ((name, frame, shape, placement),) = dc.CollisionModel(
        arm, geometries=[("link1", s, translation(0.5, 0, 0))]
    ).geometries
    assert (name, frame, shape.radius) == ("link1_0", "link1", 0.3)
    np.testing.assert_array_equal(placement, translation(0.5, 0, 0))
