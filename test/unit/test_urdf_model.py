"""Tests of the package's youBot arm model, urdf/youbot_arm.urdf.xacro.

The xacro is expanded with the ``xacro`` executable, validated with ``check_urdf`` and compared with
the reference youBot URDF: the same links and joints, the same joint types, parents, children,
origins, axes and limits, and the same forward kinematics (PyKDL chains built here from the parsed
models) on seeded random joint configurations.  The drawn shapes must be primitives (no meshes).

The reference is ``<repo>/../shared/reference/youbot_arm_reference.urdf`` unless the environment
variable ``CW1_REFERENCE_URDF`` names another file.
"""

import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import PyKDL as kdl
from urdf_parser_py.urdf import URDF, Box, Cylinder, Mesh, Sphere

REPO = Path(__file__).resolve().parents[2]
XACRO_FILE = REPO / "urdf" / "youbot_arm.urdf.xacro"

TOL = 1e-12

JOINT_NAMES = [
    "arm_joint_0", "arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5",
    "arm_joint_ee", "gripper_palm_joint", "gripper_finger_joint_l", "gripper_finger_joint_r",
]
TIP_LINKS = ["arm_link_ee", "gripper_finger_link_l", "gripper_finger_link_r"]
PRIMITIVES = (Box, Cylinder, Sphere)
N_RANDOM_CONFIGS = 50


# --------------------------------------------------------------------------- helpers

def _reference_path():
    env = os.environ.get("CW1_REFERENCE_URDF")
    return Path(env) if env else REPO.parent / "shared" / "reference" / "youbot_arm_reference.urdf"


def _xacro_executable():
    beside_python = Path(sys.executable).parent / "xacro"
    if beside_python.is_file():
        return str(beside_python)
    return shutil.which("xacro")


def _expand(out_file, *args):
    """Run xacro on the package model, writing out_file; return the CompletedProcess."""
    exe = _xacro_executable()
    if exe is None:
        pytest.fail("the xacro executable is neither next to %s nor on PATH" % sys.executable)
    return subprocess.run([exe, str(XACRO_FILE), *args, "-o", str(out_file)],
                          capture_output=True, text=True, timeout=60)


def _origin(joint):
    """(xyz, rpy) of a joint origin, with the URDF default of zeros when it is absent."""
    if joint.origin is None:
        return np.zeros(3), np.zeros(3)
    xyz = np.zeros(3) if joint.origin.xyz is None else np.asarray(joint.origin.xyz, float)
    rpy = np.zeros(3) if joint.origin.rpy is None else np.asarray(joint.origin.rpy, float)
    return xyz, rpy


def _axis(joint):
    """Joint axis, with the URDF default (1, 0, 0) when it is absent."""
    return np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, float)


def _kdl_frame(xyz, rpy):
    return kdl.Frame(kdl.Rotation.RPY(*rpy), kdl.Vector(*xyz))


def _kdl_chain(robot, root, tip):
    """KDL chain root -> tip of a parsed URDF; returns (chain, names of its movable joints in order)."""
    joint_names = []
    link = tip
    while link != root:
        joint_name, link = robot.parent_map[link]
        joint_names.append(joint_name)
    joint_names.reverse()

    chain = kdl.Chain()
    movable = []
    for name in joint_names:
        joint = robot.joint_map[name]
        frame = _kdl_frame(*_origin(joint))
        if joint.type == "fixed":
            kdl_joint = kdl.Joint(name)
        else:
            axis_in_parent = frame.M * kdl.Vector(*_axis(joint))
            if joint.type in ("revolute", "continuous"):
                kind = kdl.Joint.RotAxis
            elif joint.type == "prismatic":
                kind = kdl.Joint.TransAxis
            else:
                raise NotImplementedError("joint type %r of %s" % (joint.type, name))
            kdl_joint = kdl.Joint(name, frame.p, axis_in_parent, kind)
            movable.append(name)
        chain.addSegment(kdl.Segment(joint.child, kdl_joint, frame))
    return chain, movable


def _fk(robot, tip, q_by_name, root="base_link"):
    """Pose of `tip` in `root` as a 4x4 numpy matrix, for joint values given by name."""
    chain, movable = _kdl_chain(robot, root, tip)
    q = kdl.JntArray(len(movable))
    for i, name in enumerate(movable):
        q[i] = q_by_name[name]
    frame = kdl.Frame()
    status = kdl.ChainFkSolverPos_recursive(chain).JntToCart(q, frame)
    assert status >= 0, "KDL forward kinematics failed for %s (status %d)" % (tip, status)
    pose = np.eye(4)
    for r in range(3):
        pose[r, 3] = frame.p[r]
        for c in range(3):
            pose[r, c] = frame.M[r, c]
    return pose


# --------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def expanded_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("urdf") / "youbot_arm.urdf"
    result = _expand(out)
    assert result.returncode == 0, "xacro failed:\n%s" % result.stderr
    return out


@pytest.fixture(scope="module")
def model(expanded_file):
    return URDF.from_xml_file(str(expanded_file))


@pytest.fixture(scope="module")
def reference():
    path = _reference_path()
    if not path.is_file():
        pytest.skip("reference URDF not found at %s (set CW1_REFERENCE_URDF to its location)" % path)
    return URDF.from_xml_file(str(path))


# --------------------------------------------------------------------------- validity

def test_expansion_passes_check_urdf(expanded_file):
    exe = shutil.which("check_urdf")
    if exe is None:
        pytest.fail("check_urdf is not on PATH: install the Debian package liburdfdom-tools (make setup does)")
    result = subprocess.run([exe, str(expanded_file)], capture_output=True, text=True, encoding="utf-8",
                            errors="replace", timeout=60)
    assert result.returncode == 0, "check_urdf failed:\n%s\n%s" % (result.stdout, result.stderr)
    # check_urdf prints the link tree it parsed (the wording around it differs between versions)
    links = set(re.findall(r"(?:root Link|child\(\d+\)):\s+(\S+)", result.stdout))
    assert links == {link.name for link in URDF.from_xml_string(expanded_file.read_text()).links}, result.stdout


def test_robot_name(model):
    assert model.name == "youbot"


def test_root_is_base_link(model):
    assert model.get_root() == "base_link"


# --------------------------------------------------------------------------- structure vs. reference

def test_same_links(model, reference):
    assert set(model.link_map) == set(reference.link_map)


def test_same_joints(model, reference):
    assert set(model.joint_map) == set(reference.joint_map)
    assert set(model.joint_map) == set(JOINT_NAMES)


@pytest.mark.parametrize("name", JOINT_NAMES)
def test_joint_matches_reference(model, reference, name):
    ours = model.joint_map[name]
    ref = reference.joint_map[name]
    assert ours.type == ref.type
    assert ours.parent == ref.parent
    assert ours.child == ref.child

    (xyz, rpy), (ref_xyz, ref_rpy) = _origin(ours), _origin(ref)
    np.testing.assert_allclose(xyz, ref_xyz, rtol=0, atol=TOL, err_msg="%s origin xyz" % name)
    np.testing.assert_allclose(rpy, ref_rpy, rtol=0, atol=TOL, err_msg="%s origin rpy" % name)

    if ref.type != "fixed":
        np.testing.assert_allclose(_axis(ours), _axis(ref), rtol=0, atol=TOL, err_msg="%s axis" % name)

    if ref.limit is None:
        assert ours.limit is None
    else:
        assert ours.limit is not None, "%s has no <limit>" % name
        for field in ("lower", "upper", "effort", "velocity"):
            ours_value, ref_value = getattr(ours.limit, field), getattr(ref.limit, field)
            assert ours_value is not None, "%s limit %s missing" % (name, field)
            assert abs(ours_value - ref_value) <= TOL, \
                "%s limit %s: %r != %r" % (name, field, ours_value, ref_value)


# --------------------------------------------------------------------------- drawing

def _drawn_links(robot):
    """Links that must be drawn: every child of a movable joint, plus the base, arm base and palm."""
    children = {j.child for j in robot.joints if j.type != "fixed"}
    return sorted(children | {"base_link", "arm_link_0", "gripper_palm_link"})


def test_drawn_links_have_primitive_visuals(model):
    drawn = _drawn_links(model)
    assert len(drawn) == 10
    for name in drawn:
        visuals = model.link_map[name].visuals
        assert visuals, "%s has no visual" % name
        for visual in visuals:
            assert isinstance(visual.geometry, PRIMITIVES), \
                "%s visual is a %s" % (name, type(visual.geometry).__name__)


def test_no_meshes_anywhere(model):
    for link in model.links:
        for element in list(link.visuals) + list(link.collisions):
            assert not isinstance(element.geometry, Mesh), "%s uses a mesh" % link.name


def test_visual_materials_have_colours(model):
    colours = {m.name: m.color for m in model.materials}
    for name in _drawn_links(model):
        for visual in model.link_map[name].visuals:
            assert visual.material is not None, "%s visual has no material" % name
            colour = colours.get(visual.material.name)
            if colour is None and visual.material.color is not None:
                colour = visual.material.color
            assert colour is not None, "%s material %r has no colour" % (name, visual.material.name)
            assert len(colour.rgba) == 4 and all(0.0 <= c <= 1.0 for c in colour.rgba)


@pytest.mark.parametrize("link, next_joint", [
    ("arm_link_2", "arm_joint_3"), ("arm_link_3", "arm_joint_4"), ("arm_link_4", "arm_joint_5"),
])
def test_segment_boxes_lie_along_the_segment(model, link, next_joint):
    """The box of an arm segment is aligned with the link z axis, longest along z, and covers the
    link's own joint (z = 0) and most of the way to the next joint."""
    length = model.joint_map[next_joint].origin.xyz[2]
    (visual,) = model.link_map[link].visuals
    assert isinstance(visual.geometry, Box)
    sx, sy, sz = visual.geometry.size
    assert visual.origin.rpy == [0.0, 0.0, 0.0]
    assert sz > max(sx, sy)
    cz = visual.origin.xyz[2]
    assert cz - sz / 2 <= 0.0
    assert cz + sz / 2 >= 0.8 * length


def test_prefix_argument_prefixes_every_name(tmp_path, reference):
    out = tmp_path / "prefixed.urdf"
    result = _expand(out, "prefix:=left_")
    assert result.returncode == 0, "xacro failed:\n%s" % result.stderr
    robot = URDF.from_xml_file(str(out))
    assert set(robot.link_map) == {"left_" + n for n in reference.link_map}
    assert set(robot.joint_map) == {"left_" + n for n in reference.joint_map}


# --------------------------------------------------------------------------- forward kinematics

def test_candle_pose_is_straight_up(model):
    """At q = (170, 65, -146, 102.5, 167.5) deg the fixed joint offsets cancel and every arm link
    frame is parallel to base_link.  Summing the joint origins of the youBot by hand, the
    end-effector frame is then at x = -0.024 + 0.024 + 0.033 - 0.002 = 0.031 m, y = 0,
    z = 0.030 + 0.096 + 0.019 + 0.155 + 0.135 + 0.130 + 0.055 = 0.620 m."""
    q = {name: math.radians(deg) for name, deg in zip(
        ["arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5"],
        [170.0, 65.0, -146.0, 102.5, 167.5])}
    q.update(gripper_finger_joint_l=0.0, gripper_finger_joint_r=0.0)
    for link in ["arm_link_1", "arm_link_2", "arm_link_3", "arm_link_4", "arm_link_5"]:
        np.testing.assert_allclose(_fk(model, link, q)[:3, :3], np.eye(3), rtol=0, atol=1e-12,
                                   err_msg=link)
    ee = _fk(model, "arm_link_ee", q)
    np.testing.assert_allclose(ee[:3, 3], [0.031, 0.0, 0.620], rtol=0, atol=1e-12)


def test_forward_kinematics_matches_reference(model, reference):
    rng = np.random.default_rng(20240601)
    movable = [j for j in reference.joints if j.type != "fixed"]
    assert len(movable) == 7
    ee_positions = []
    for _ in range(N_RANDOM_CONFIGS):
        q = {j.name: rng.uniform(j.limit.lower, j.limit.upper) for j in movable}
        for tip in TIP_LINKS:
            ours = _fk(model, tip, q)
            ref = _fk(reference, tip, q)
            np.testing.assert_allclose(ours, ref, rtol=0, atol=TOL, err_msg="%s at q=%r" % (tip, q))
            if tip == "arm_link_ee":
                ee_positions.append(ref[:3, 3])
    # the sampled configurations really move the arm around
    spread = np.ptp(np.array(ee_positions), axis=0)
    assert np.all(spread[:2] > 0.2) and spread[2] > 0.1
