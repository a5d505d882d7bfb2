"""Fixed-link merging (``cosim.urdf_merge``): the merged HRP-4 is the same robot with fewer bodies.

The claims: the rotation conversions invert each other (including at the gimbal lock); the
merged skeleton has the same mass matrix, bias forces, CoM, sole frames and Jacobians as the
URDF's own at any configuration; every visual and collision shape keeps its world pose; kept
links stay bodies; welded chains collapse into the first moving link above them.
"""

from __future__ import annotations

import dataclasses
import math

import dartpy as dart
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.hrp4_world import HRP4World, default_urdf_path
from cosim.plant_config import PlantConfig
from cosim.urdf_merge import matrix_to_rpy, merge_fixed_links, rpy_to_matrix

angle = st.floats(-math.pi, math.pi, allow_nan=False)
# pitch sampled at and around the gimbal lock (+-pi/2) as well as inside
_LOCK = [math.pi / 2 - d for d in (0.0, 1e-15, 1e-12, 1e-9, 4.47e-7, 1e-6, 1e-4)]
pitch = st.one_of(st.floats(-math.pi / 2, math.pi / 2),
                  st.sampled_from(_LOCK + [-p for p in _LOCK] + [0.0, -0.0]),
                  st.floats(math.pi / 2 - 1e-5, math.pi / 2), st.floats(-math.pi / 2, -math.pi / 2 + 1e-5))


@given(r=angle, p=pitch, y=angle)
def test_rpy_round_trip_gives_the_same_rotation(r, p, y):
    R = rpy_to_matrix((r, p, y))
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    rpy = matrix_to_rpy(R)
    assert -math.pi / 2 <= rpy[1] <= math.pi / 2
    # at round-off, also next to the gimbal lock (where asin-based conversions lose half the digits)
    assert np.abs(rpy_to_matrix(rpy) - R).max() <= 1e-14


def test_rpy_follows_the_urdf_convention():
    # R = Rz(yaw) Ry(pitch) Rx(roll): a 90 deg roll maps y to z, a 90 deg yaw x to y
    assert np.allclose(rpy_to_matrix((math.pi / 2, 0.0, 0.0)) @ [0, 1, 0], [0, 0, 1])
    assert np.allclose(rpy_to_matrix((0.0, 0.0, math.pi / 2)) @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(rpy_to_matrix((0.0, math.pi / 2, 0.0)) @ [0, 0, 1], [1, 0, 0])


@pytest.fixture(scope="module")
def worlds():
    return HRP4World(PlantConfig()), HRP4World(PlantConfig(merge_fixed_links=False))


def test_the_hrp4_loses_its_welded_links_only(worlds):
    merged, full = worlds
    a, b = merged.skeleton, full.skeleton
    assert (a.getNumBodyNodes(), b.getNumBodyNodes()) == (27, 55)
    assert a.getNumDofs() == b.getNumDofs() == 30
    assert a.getMass() == pytest.approx(b.getMass(), abs=1e-12)
    # every merged link was on a fixed joint, and now belongs to a body with degrees of freedom
    assert len(merged.merged_links) == 28
    for name, into in merged.merged_links.items():
        assert b.getBodyNode(name).getParentJoint().getNumDofs() == 0
        assert a.getBodyNode(into).getParentJoint().getNumDofs() > 0
    assert merged.merged_links["L_F53_LINK"] == "L_ELBOW_P_LINK"  # a chain of 6 welds
    assert merged.merged_links["l_ankle"] == "L_ANKLE_R_LINK"
    # the kept welded frames stay bodies (the soles: their collision boxes, Jacobians, contacts)
    for name in ("l_sole", "r_sole", "torso"):
        assert a.getBodyNode(name) is not None


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_merged_dynamics_equal_the_urdfs_at_any_configuration(worlds, data):
    merged, full = worlds
    a, b = merged.skeleton, full.skeleton
    lo = np.maximum(np.asarray(b.getPositionLowerLimits()), -math.pi)
    hi = np.minimum(np.asarray(b.getPositionUpperLimits()), math.pi)
    # each joint at a limit, just inside it, or anywhere between (the base anywhere in a box)
    q = np.array([data.draw(st.one_of(st.sampled_from([lo[i], hi[i], 0.5 * (lo[i] + hi[i])]),
                                      st.floats(lo[i], hi[i])))
                  for i in range(30)])
    qd = np.array(data.draw(st.lists(st.floats(-3.0, 3.0), min_size=30, max_size=30)))
    for s in (a, b):
        s.setPositions(q)
        s.setVelocities(qd)
    try:
        scale = max(1.0, float(np.abs(b.getMassMatrix()).max()))
        assert np.abs(a.getMassMatrix() - b.getMassMatrix()).max() <= 1e-12 * scale
        hb = b.getCoriolisAndGravityForces()
        assert np.abs(a.getCoriolisAndGravityForces() - hb).max() <= 1e-12 * max(1.0, float(np.abs(hb).max()))
        assert np.allclose(a.getCOM(), b.getCOM(), atol=1e-14)
        assert np.allclose(a.getCOMLinearVelocity(), b.getCOMLinearVelocity(), atol=1e-13)
        for name in ("l_sole", "r_sole", "torso"):
            na, nb = a.getBodyNode(name), b.getBodyNode(name)
            assert np.allclose(na.getWorldTransform().matrix(), nb.getWorldTransform().matrix(), atol=1e-14)
            assert np.allclose(a.getWorldJacobian(na), b.getWorldJacobian(nb), atol=1e-13)
    finally:
        for s, w in ((a, merged), (b, full)):
            w._pose_robot()


def _shape_poses(skel) -> list[tuple[tuple[float, ...], bool, np.ndarray]]:
    out = []
    for i in range(skel.getNumBodyNodes()):
        for sn in skel.getBodyNode(i).getShapeNodes():
            shape = sn.getShape()
            size = tuple(np.round(np.asarray(shape.getSize()), 12)) if isinstance(shape, dart.dynamics.BoxShape) else ()
            out.append((size, sn.hasCollisionAspect(), sn.getWorldTransform().matrix()))
    return sorted(out, key=lambda s: (s[0], s[1], tuple(np.round(s[2][:3, 3], 9))))


def test_every_shape_keeps_its_world_pose(worlds):
    merged, full = worlds
    pa, pb = _shape_poses(merged.skeleton), _shape_poses(full.skeleton)
    text = default_urdf_path().read_text()
    assert len(pa) == len(pb) == text.count("<visual>") + text.count("<collision>")
    for (sa, ca, Ta), (sb, cb, Tb) in zip(pa, pb):
        assert (sa, ca) == (sb, cb)
        assert np.allclose(Ta, Tb, atol=1e-12)


def test_keep_and_errors():
    text = default_urdf_path().read_text()
    _, merged = merge_fixed_links(text, keep=("l_sole", "r_sole", "l_wrist"))
    assert "l_wrist" not in merged and merged["L_F22_LINK"] == "l_wrist"  # the hand hangs from the kept wrist
    assert merged["L_WRIST_P_LINK"] == "L_ELBOW_P_LINK"
    with pytest.raises(ValueError, match="not in the URDF"):
        merge_fixed_links(text, keep=("no_such_link",))
    with pytest.raises(ValueError, match="not a URDF robot"):
        merge_fixed_links("<world/>")
    with pytest.raises(ValueError, match="keep_links"):
        HRP4World(PlantConfig(keep_links=("no_such_link",)))
    with pytest.raises(ValueError, match="list of link names"):
        PlantConfig(keep_links="l_wrist")


# ------------------------------------------------------------------ toy robots (review findings)
_TOY = """<robot name="toy">
  <link name="base"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="3"/>
    <inertia ixx="0.1" iyy="0.2" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="a"><inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="0.3 0 0"/><geometry><mesh filename="meshes/tri.obj"/></geometry></visual></link>
  <link name="b"/>
  <link name="c"><inertial><origin xyz="0.02 0 0" rpy="0.1 0.2 0.3"/><mass value="0.5"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0.001" ixz="0" iyz="0"/></inertial></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0.1 0" rpy="0 0.4 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jb" type="fixed"><parent link="a"/><child link="b"/><origin xyz="1 0 0" rpy="0.2 0 0.5"/></joint>
  <joint name="jc" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""
_OBJ = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n"


@pytest.fixture()
def toy(tmp_path):
    """The toy robot in a folder whose name has a space and a non-ASCII letter, with a mesh."""
    folder = tmp_path / "a toy é"
    (folder / "meshes").mkdir(parents=True)
    (folder / "meshes" / "tri.obj").write_text(_OBJ)
    path = folder / "toy.urdf"
    path.write_text(_TOY, encoding="utf-8")
    return path


def test_a_merged_toy_keeps_dart_s_masses_and_its_mesh_in_an_awkward_folder(toy):
    from cosim.hrp4_world import parse_urdf

    full, _ = parse_urdf(toy, False)
    merged, into = parse_urdf(toy, True)
    assert full is not None and merged is not None  # the mesh resolved: DART returns None otherwise
    assert into == {"b": "a"} and merged.getNumBodyNodes() == full.getNumBodyNodes() - 1
    # b has no <inertial> (DART: 1 kg) and a an explicit 0 kg: the merged body a is b's 1 kg
    assert merged.getBodyNode("a").getMass() == pytest.approx(full.getBodyNode("b").getMass()) == pytest.approx(1.0)
    assert merged.getMass() == pytest.approx(full.getMass())
    shapes = [sn.getShape() for sn in merged.getBodyNode("a").getShapeNodes()]
    assert any(isinstance(sh, dart.dynamics.MeshShape) for sh in shapes)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd = rng.uniform(-1, 1, full.getNumDofs()), rng.uniform(-2, 2, full.getNumDofs())
        for s in (full, merged):
            s.setPositions(q)
            s.setVelocities(qd)
        assert np.abs(merged.getMassMatrix() - full.getMassMatrix()).max() <= 1e-12
        assert np.abs(merged.getCoriolisAndGravityForces() - full.getCoriolisAndGravityForces()).max() <= 1e-11
        assert np.allclose(merged.getBodyNode("c").getWorldTransform().matrix(),
                           full.getBodyNode("c").getWorldTransform().matrix(), atol=1e-14)


def test_a_malformed_urdf_is_a_value_error(toy):
    with pytest.raises(ValueError, match="not a link of the URDF"):
        merge_fixed_links(_TOY.replace('<child link="b"/>', '<child link="nope"/>'))
    with pytest.raises(ValueError, match="not a URDF robot"):
        merge_fixed_links("<robot")


def test_a_pushed_welded_link_is_kept_and_an_unkept_one_says_how(tmp_path):
    from cosim.master import run_cosim
    from cosim.plant import HRP4Plant
    from cosim.scenario import load_scenario

    with pytest.raises(ValueError, match="keep_links"):
        HRP4Plant().apply_push([0.0, 10.0, 0.0], 0.1, "l_wrist")
    HRP4Plant(PlantConfig(keep_links=("l_wrist",))).apply_push([0.0, 10.0, 0.0], 0.1, "l_wrist")
    # a scenario pushing a welded link: run_cosim keeps it a body (a short run; the push lands)
    sc = load_scenario("push_recovery").with_pushes_scaled(0.1, body="l_wrist")
    sc = dataclasses.replace(sc, duration=sc.pushes[0].time + 0.1)
    run = run_cosim(sc)
    assert not run.fell and run.log.array("t")[-1] >= sc.pushes[0].time + 0.05  # (it raised at the push before)
