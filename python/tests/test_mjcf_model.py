"""Model.from_mjcf against MuJoCo's own kinematics: every body's and site's pose (mj_kinematics) and its
Jacobian (mj_jacBody, mj_jacSite after mj_comPos) at random configurations, to 1e-12; MuJoCo's qpos and
qvel mapped to diffik's q and v by diffik.sim's helpers; URDFs compiled by MuJoCo give the frames of
Model.from_urdf of the same file.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import CASES, SEED
from scipy.spatial.transform import Rotation

import diffik as dk
from diffik import _mjcf_model as mm

mujoco = pytest.importorskip("mujoco", reason='MuJoCo is not installed (pip install "diffik[sim]")')

from _robots import WHOLE, find_data_file  # noqa: E402

TOL = 1e-12

# Free, ball, slide, limited and unlimited hinges, several joints in one body (with anchors off the body
# origin and ref values), bodies without joints, an unnamed body and joint, a mocap body, sites.
HANDMADE = """<mujoco model="handmade">
  <compiler angle="degree"/>
  <default><geom type="sphere" size="0.05"/></default>
  <worldbody>
    <site name="world_site" pos="0.1 0.2 0.3"/>
    <body name="floating" pos="0.3 -0.2 1.0" quat="0.9 0.1 -0.3 0.2">
      <freejoint name="root"/><geom/>
      <site name="imu" pos="0.01 0.02 0.03" euler="10 20 30"/>
      <body name="shoulder" pos="0.1 0.2 0.0" euler="30 -20 10"><geom/>
        <joint name="sh_x" type="hinge" axis="1 0.2 0" pos="0.05 0 0.01" range="-90 90" ref="15"/>
        <joint name="sh_y" type="hinge" axis="0 1 0" pos="0 0.03 0"/>
        <joint name="sh_s" type="slide" axis="0 0.3 1" pos="0.1 0 0" range="-0.1 0.2" ref="0.05"/>
        <body name="elbow" pos="0 0 -0.3"><geom/>
          <joint name="ball" type="ball" pos="0.02 0.01 0"/>
          <body pos="0 0 -0.2" euler="0 90 0"><geom/><site name="hand" pos="0 0 0.1"/>
            <body name="wrist"><geom/><joint type="hinge" axis="0 0 1" springref="20"/></body>
          </body>
        </body>
      </body>
      <body name="leg" pos="0 0 -0.2"><geom/>
        <joint name="knee" type="hinge" axis="0 1 0" pos="0 0 -0.2" range="-150 0"/>
        <joint name="hip" type="ball" pos="0.01 0 0"/>
        <joint name="hip_s" type="slide" axis="0 0 1"/>
      </body>
    </body>
    <body name="static" pos="1 1 0"><geom/>
      <body name="slider"><joint name="rail" type="slide" axis="1 0 0"/><geom/></body>
    </body>
    <body name="target" mocap="true" pos="0.5 0 0.5" quat="0 1 0 0"><geom contype="0" conaffinity="0"/></body>
  </worldbody>
  <tendon><fixed name="t"><joint joint="sh_y" coef="1"/><joint joint="knee" coef="-1"/></fixed></tendon>
  <equality><joint joint1="sh_y" joint2="knee"/></equality>
</mujoco>"""


def urdf_as_mjcf(name: str, tmp_path) -> str:
    """A copy of a whole-robot URDF that MuJoCo compiles without its meshes: <visual> and <collision>
    removed, fixed links kept as bodies (fusestatic="false")."""
    path = find_data_file(*WHOLE[name])
    if path is None:
        pytest.skip(f"{'/'.join(WHOLE[name])} is not installed (pip install example-robot-data)")
    root = ET.parse(path).getroot()
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    compiler = ET.SubElement(ET.SubElement(root, "mujoco"), "compiler")
    compiler.attrib.update(
        discardvisual="true", fusestatic="false", balanceinertia="true", boundmass="1e-6", boundinertia="1e-9"
    )
    out = tmp_path / f"{name}.urdf"
    out.write_text(ET.tostring(root, encoding="unicode"))
    return str(out)


def jacobian_map(model, mj, qpos) -> np.ndarray:
    """(nv_mujoco, nv): qvel = P v, column by column from v_to_qvel."""
    return np.column_stack([dk.sim.v_to_qvel(model, mj, qpos, e) for e in np.eye(model.nv)])


def worst_errors(model, mj, sites=None) -> tuple[float, float]:
    """Largest pose and Jacobian differences over every body and site (frame names `sites`, default the
    site names) at CASES random configurations."""
    d = mujoco.MjData(mj)
    bodies = mm.body_names(mj)
    if sites is None:
        sites = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_SITE, s) for s in range(mj.nsite)]
    pose_err = jac_err = 0.0
    jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    for q in model.random_configurations(CASES, SEED):
        d.qpos[:] = dk.sim.q_to_qpos(model, mj, q)
        mujoco.mj_kinematics(mj, d)
        mujoco.mj_comPos(mj, d)
        poses = dict(zip(model.frame_names, model.fk_all(q), strict=True))
        P = jacobian_map(model, mj, d.qpos)
        points = [(bodies[i], d.xpos[i], d.xmat[i], mujoco.mj_jacBody, i) for i in range(mj.nbody)]
        points += [(sites[s], d.site_xpos[s], d.site_xmat[s], mujoco.mj_jacSite, s) for s in range(mj.nsite)]
        for frame, p, R, jac, k in points:
            T = poses[frame]
            pose_err = max(pose_err, np.abs(T[:3, 3] - p).max(), np.abs(T[:3, :3] - R.reshape(3, 3)).max())
            jac(mj, d, jp, jr, k)
            jac_err = max(jac_err, np.abs(model.jacobian(q, frame=frame) - np.vstack([jp, jr]) @ P).max())
    return pose_err, jac_err


def test_handmade_mjcf_equals_mujoco():
    model = dk.Model.from_mjcf_string(HANDMADE)
    mj = mujoco.MjModel.from_xml_string(HANDMADE)
    assert (model.nq, model.nv) == (mj.nq, mj.nv)
    pose_err, jac_err = worst_errors(model, mj)
    assert pose_err < TOL
    assert jac_err < TOL


def test_handmade_jacobians_equal_finite_differences_through_integrate():
    """Every frame's Jacobian column k against central differences of fk along integrate(q, +-h e_k): on
    the free, ball, slide and hinge joints, several of them in one body. Bound: O(h^2) + O(eps / h)."""
    model = dk.Model.from_mjcf_string(HANDMADE)
    assert {"free-flyer", "spherical", "prismatic", "revolute", "continuous"} <= set(model.joint_kinds)
    h, tol = 1e-6, 1e-7
    worst = 0.0
    for q in model.random_configurations(max(CASES // 5, 3), SEED + 1):
        J = {f: model.jacobian(q, frame=f) for f in model.frame_names}
        for k, e in enumerate(np.eye(model.nv)):
            plus, minus = (
                dict(zip(model.frame_names, model.fk_all(model.integrate(q, s * h * e)), strict=True)) for s in (1, -1)
            )
            for f in model.frame_names:
                Tp, Tm = plus[f], minus[f]
                v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
                w = Rotation.from_matrix(Tp[:3, :3] @ Tm[:3, :3].T).as_rotvec() / (2 * h)
                worst = max(worst, np.abs(J[f][:, k] - np.r_[v, w]).max())
    assert worst < tol


def test_handmade_mjcf_maps_kinds_names_and_limits():
    model = dk.Model.from_mjcf_string(HANDMADE)
    kinds = dict(zip(model.joint_names, model.joint_kinds, strict=True))
    assert kinds == {
        "root": "free-flyer",
        "sh_x": "revolute",
        "sh_y": "continuous",
        "sh_s": "prismatic",
        "ball": "spherical",
        "joint5": "continuous",
        "knee": "revolute",
        "hip": "spherical",
        "hip_s": "prismatic",
        "rail": "prismatic",
    }
    frames = set(model.frame_names)
    # a chain through generated links; the body is the last joint's link unless that joint's anchor is off it
    assert {"shoulder/sh_x", "shoulder/sh_y", "shoulder", "elbow/ball", "elbow", "leg/knee", "leg/hip"} <= frames
    assert "leg/hip_s" not in frames
    assert {"body4", "world_site", "imu", "hand", "static", "target"} <= frames
    assert model.base == "world"
    assert model.tip == "target"
    # range is in degrees in the file, radians here; a ref does not shift the limits
    i = model.idx_q("sh_x")
    assert (model.lower[i], model.upper[i]) == pytest.approx((-np.pi / 2, np.pi / 2), abs=1e-15)
    i = model.idx_q("sh_s")
    assert (model.lower[i], model.upper[i]) == (-0.1, 0.2)
    assert np.isinf(model.lower[model.idx_q("rail")])


def test_ref_is_folded_into_the_placement_so_q_is_qpos():
    mj = mujoco.MjModel.from_xml_string(HANDMADE)
    model = dk.Model.from_mjcf_string(HANDMADE)
    q0 = dk.sim.qpos_to_q(model, mj, mj.qpos0)
    # at MuJoCo's qpos0 (ref values included) every body is where the MJCF places it
    d = mujoco.MjData(mj)
    d.qpos[:] = mj.qpos0
    mujoco.mj_kinematics(mj, d)
    poses = dict(zip(model.frame_names, model.fk_all(q0), strict=True))
    assert q0[model.idx_q("sh_x")] == pytest.approx(np.radians(15), abs=1e-15)
    for i, name in enumerate(mm.body_names(mj)):
        assert np.abs(poses[name][:3, 3] - d.xpos[i]).max() < TOL


def test_frame_sites_false_leaves_sites_out_and_tip_is_chosen():
    model = dk.Model.from_mjcf_string(HANDMADE, frame_sites=False, tip="wrist")
    assert not {"world_site", "imu", "hand"} & set(model.frame_names)
    assert model.tip == "wrist"


def test_qpos_and_qvel_round_trip_and_the_free_joint_velocity_is_rotated():
    mj = mujoco.MjModel.from_xml_string(HANDMADE)
    model = dk.Model.from_mjcf_string(HANDMADE)
    rng = np.random.default_rng(SEED)
    Q = model.random_configurations(CASES, SEED)
    qpos = dk.sim.q_to_qpos(model, mj, Q)
    np.testing.assert_array_equal(dk.sim.qpos_to_q(model, mj, qpos), Q)
    # the free joint's quaternion: MuJoCo (w, x, y, z), diffik (x, y, z, w)
    a, b = model.idx_q("root"), mj.jnt_qposadr[0]
    np.testing.assert_array_equal(qpos[:, b + 3], Q[:, a + 6])
    V = rng.uniform(-1, 1, (CASES, model.nv))
    qvel = dk.sim.v_to_qvel(model, mj, qpos, V)
    np.testing.assert_allclose(dk.sim.qvel_to_v(model, mj, qpos, qvel), V, rtol=0, atol=1e-15)
    # the free body's origin velocity in world axes is qvel's linear part, and R v's linear part
    iv = model.idx_v("root")
    for k in range(CASES):
        R = model.fk(Q[k], frame="floating")[:3, :3]
        np.testing.assert_allclose(qvel[k, :3], R @ V[k, iv : iv + 3], rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", ["solo12", "talos", "panda_tree", "baxter", "romeo"])
def test_urdf_compiled_by_mujoco_equals_mujoco_and_from_urdf(name, tmp_path):
    path = urdf_as_mjcf(name, tmp_path)
    model = dk.Model.from_mjcf(path)
    mj = mujoco.MjModel.from_xml_path(path)
    pose_err, jac_err = worst_errors(model, mj)
    assert pose_err < TOL
    assert jac_err < TOL
    # MuJoCo keeps the URDF's structure (fusestatic="false"): the same link frames.
    # It turns mimic joints into equality constraints, which are not read: compare with mimic=False.
    urdf = dk.Model.from_urdf(path, mimic=False)
    assert sorted(urdf.joint_names) == sorted(model.joint_names)
    links = {link.get("name") for link in ET.parse(path).getroot().iter("link")}
    common = [f for f in urdf.frame_names if f in links and f in set(model.frame_names)]
    assert set(common) == links  # every link is a body of MuJoCo's and a frame of from_urdf's
    worst = 0.0
    for q in urdf.random_configurations(max(CASES // 5, 5), SEED):
        qm = np.zeros(model.nq)
        for j in urdf.joint_names:
            qm[model.idx_q(j)] = q[urdf.idx_q(j)]
        a = dict(zip(urdf.frame_names, urdf.fk_all(q), strict=True))
        b = dict(zip(model.frame_names, model.fk_all(qm), strict=True))
        worst = max(worst, max(np.abs(a[f] - b[f]).max() for f in common))
    assert worst < TOL


def test_missing_file_and_refused_xml_are_diffik_errors_naming_the_file(tmp_path):
    with pytest.raises(dk.InvalidParameterError, match="nope.xml': no such file"):
        dk.Model.from_mjcf(tmp_path / "nope.xml")
    with pytest.raises(dk.InvalidParameterError, match="it is a directory"):
        dk.Model.from_mjcf(tmp_path)
    # MuJoCo refuses: not XML, XML of another format, an MJCF it does not compile. The error names the
    # file and carries MuJoCo's own message on one line.
    for name, text, says in [
        ("notes.txt", "not a model", "XML_ERROR_PARSING_TEXT"),
        ("other.xml", "<sdf version='1.6'/>", "Unrecognized XML model type: 'sdf'"),
        ("bad.xml", "<mujoco><worldbody><body><joint type='sideways'/></body></worldbody></mujoco>", "'sideways'"),
        ("nested.xml", NESTED_FREE, "free joint can only be used on top level"),
    ]:
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(dk.InvalidParameterError) as info:
            dk.Model.from_mjcf(path)
        message = str(info.value)
        assert message.startswith(f"MuJoCo could not compile '{path}': ")
        assert says in message and "\n" not in message
    with pytest.raises(dk.InvalidParameterError, match="MuJoCo could not compile the MJCF text: .*MISMATCHED"):
        dk.Model.from_mjcf_string("<mujoco><worldbody>")


NESTED_FREE = (
    '<mujoco><worldbody><body><geom size="1"/><body><freejoint/><geom size="1"/></body></body></worldbody></mujoco>'
)


def test_generated_names_keep_clear_of_given_ones():
    """Links made for a body's several joints and unnamed sites never take a name the MJCF gives."""
    xml = """<mujoco><worldbody>
      <body name="a"><joint name="j" pos="0.1 0 0"/><joint name="k" axis="0 1 0" pos="0.1 0 0.05"/><geom size="0.1"/><site/></body>
      <body name="a/k" pos="1 0 0"><geom size="0.1"/></body>
      <body name="site0" pos="0 1 0"><geom size="0.1"/></body>
    </worldbody></mujoco>"""
    model = dk.Model.from_mjcf_string(xml)
    mj = mujoco.MjModel.from_xml_string(xml)
    names = model.frame_names
    assert len(names) == len(set(names)) == mj.nbody + 2 + mj.nsite  # bodies (world included), a/j, a/k_, sites
    assert {"a", "a/j", "a/k", "site0"} <= set(names)
    pose_err, jac_err = worst_errors(model, mj, sites=["site0_"])
    assert pose_err < TOL
    assert jac_err < TOL


def test_a_site_named_like_a_body_is_refused_with_the_way_out():
    xml = '<mujoco><worldbody><body name="a"><geom size="0.1"/><site name="a"/></body></worldbody></mujoco>'
    with pytest.raises(dk.InvalidParameterError, match="frame_sites=False"):
        dk.Model.from_mjcf_string(xml)
    assert "a" in dk.Model.from_mjcf_string(xml, frame_sites=False).frame_names


def test_helpers_refuse_a_model_of_another_mjcf():
    mj = mujoco.MjModel.from_xml_string(HANDMADE)
    other = dk.robots.panda()
    with pytest.raises(dk.InvalidParameterError, match="same MjModel"):
        dk.sim.qpos_to_q(other, mj, mj.qpos0)
    model = dk.Model.from_mjcf_string(HANDMADE)
    with pytest.raises(dk.ShapeError, match=r"qpos of shape \(22,\)"):
        dk.sim.qpos_to_q(model, mj, np.zeros(21))
