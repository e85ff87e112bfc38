"""Tests of cw1.models: the simplified 5b arm and the URDF-derived 5d arm.

The 5d checks compute the URDF link frames independently (urdf_parser_py for parsing, the joint
origin transforms composed here with an rpy -> matrix and an axis-angle rotation written in this
file) and check the frame relations the DH frames must satisfy over the whole joint range.
"""

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cw1 import dh
from cw1.models import JOINT_NAMES, MODELS, YOUBOT_5B, YOUBOT_5D, get_model, readings_5b

REPO = Path(__file__).resolve().parents[2]
REFERENCE_URDF = Path(os.environ.get("CW1_REFERENCE_URDF",
                                     REPO.parent / "shared" / "reference" / "youbot_arm_reference.urdf"))
PACKAGE_XACRO = REPO / "urdf" / "youbot_arm.urdf.xacro"

TOL_POS = 1e-9      # metres (requirement: 1e-6; the derivation is exact up to rounding)
TOL_DIR = 1e-9      # unit-vector components


# ------------------------------------------------------------------------------------------
# 5b
# ------------------------------------------------------------------------------------------
def test_5b_home_stack():
    """At q = 0 every frame sits on the base z axis at 0.147, 0.302, 0.437, 0.437, 0.655 m."""
    T = dh.fkine(YOUBOT_5B, np.zeros(5))
    expected = np.array([[0, 0, z] for z in (0.147, 0.302, 0.437, 0.437, 0.655)])
    np.testing.assert_allclose(T[:, :3, 3], expected, rtol=0, atol=1e-12)


def test_5b_link_lengths_are_constant():
    """Distances between consecutive frame origins (base origin first) do not depend on q."""
    stack = np.array([0.0, 0.147, 0.302, 0.437, 0.437, 0.655])
    lengths = np.diff(stack)                       # 0.147, 0.155, 0.135, 0, 0.218
    rng = np.random.default_rng(5)
    for q in rng.uniform(-math.pi, math.pi, (200, 5)):
        origins = np.vstack([np.zeros(3), dh.fkine(YOUBOT_5B, q)[:, :3, 3]])
        np.testing.assert_allclose(np.linalg.norm(np.diff(origins, axis=0), axis=1), lengths,
                                   rtol=0, atol=1e-12)


def test_5b_readings_are_dh_variables():
    np.testing.assert_array_equal(YOUBOT_5B.polarity, np.ones(5))
    np.testing.assert_array_equal(YOUBOT_5B.offset, np.zeros(5))
    q = np.random.default_rng(6).uniform(-3, 3, 5)
    np.testing.assert_allclose(dh.joint_variables(YOUBOT_5B, q), q + YOUBOT_5B.theta, atol=0)


def test_5b_joint_axes():
    """Joint 1 turns about the base z axis; joints 2, 3, 4 are parallel and horizontal; joint 5
    is the last link's own axis (z4 along the stack at q = 0)."""
    rng = np.random.default_rng(7)
    for q in rng.uniform(-math.pi, math.pi, (50, 5)):
        T = dh.fkine(YOUBOT_5B, q)
        z = T[:, :3, 2]
        np.testing.assert_allclose(abs(z[1] @ z[0]), 1.0, atol=1e-12)   # z1 || z2
        np.testing.assert_allclose(abs(z[2] @ z[0]), 1.0, atol=1e-12)   # z2 || z3
        np.testing.assert_allclose(z[0][2], 0.0, atol=1e-12)            # z1 horizontal
        np.testing.assert_allclose(z[3] @ z[2], 0.0, atol=1e-12)        # z4 _|_ z3
    T0 = dh.fkine(YOUBOT_5B, np.zeros(5))
    np.testing.assert_allclose(T0[3, :3, 2], [0, 0, 1], atol=1e-12)


# ------------------------------------------------------------------------------------------
# the URDF, computed independently
# ------------------------------------------------------------------------------------------
def rpy_matrix(roll, pitch, yaw):
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def axis_angle_matrix(axis, angle):
    """Rodrigues' formula for a rotation by ``angle`` about the unit vector along ``axis``."""
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


class UrdfArm:
    """Link poses in the root link frame and joint axes (point, direction) for given readings."""

    def __init__(self, path):
        from urdf_parser_py.urdf import URDF
        import io
        import contextlib
        with contextlib.redirect_stderr(io.StringIO()):      # unknown transmission tags are noise here
            self.robot = URDF.from_xml_file(str(path))
        self.root = self.robot.get_root()
        self.joints = {j.name: j for j in self.robot.joints}
        self.limits = {j.name: (j.limit.lower, j.limit.upper) for j in self.robot.joints
                       if j.type == "revolute"}

    def frames(self, q):
        """(link name -> 4x4 pose, joint name -> (point, unit direction)) with q[i] for JOINT_NAMES[i]."""
        qmap = dict(zip(JOINT_NAMES, q))
        poses = {self.root: np.eye(4)}
        axes = {}
        pending = list(self.robot.joints)
        while pending:
            rest = []
            for j in pending:
                if j.parent not in poses:
                    rest.append(j)
                    continue
                origin = np.eye(4)
                if j.origin is not None:
                    origin[:3, :3] = rpy_matrix(*j.origin.rpy)
                    origin[:3, 3] = j.origin.xyz
                J = poses[j.parent] @ origin
                motion = np.eye(4)
                if j.type == "revolute":
                    direction = J[:3, :3] @ np.asarray(j.axis, dtype=float)
                    axes[j.name] = (J[:3, 3].copy(), direction / np.linalg.norm(direction))
                    motion[:3, :3] = axis_angle_matrix(j.axis, qmap.get(j.name, 0.0))
                poses[j.child] = J @ motion                   # prismatic fingers stay at 0
            assert len(rest) < len(pending), "URDF tree is not connected"
            pending = rest
        return poses, axes


def distance_point_line(p, point, direction):
    v = np.asarray(p) - point
    return float(np.linalg.norm(v - (v @ direction) * direction))


def check_5d_relations(arm, q):
    """All frame relations of the 5d model at readings q; returns the worst (position, direction) error."""
    poses, axes = arm.frames(q)
    T = dh.fkine(YOUBOT_5D, q)
    tool = dh.fkine_tool(YOUBOT_5D, q)
    base = arm.root
    assert base == "base_link"
    frames = [YOUBOT_5D.base] + list(T)                          # DH frames 0..5 in base_link
    pos_err, dir_err = [], []
    # A1, A2, A3 on the origins of arm_link_2, arm_link_3, arm_link_4
    for i, link in ((1, "arm_link_2"), (2, "arm_link_3"), (3, "arm_link_4")):
        pos_err.append(np.linalg.norm(frames[i][:3, 3] - poses[link][:3, 3]))
    # A4 on the axis of arm_joint_5
    pos_err.append(distance_point_line(frames[4][:3, 3], *axes["arm_joint_5"]))
    # A5 = arm_link_ee: origin, z axis, and (tool = identity) the whole frame
    ee = poses["arm_link_ee"]
    pos_err.append(np.linalg.norm(frames[5][:3, 3] - ee[:3, 3]))
    dir_err.append(np.abs(frames[5][:3, 2] - ee[:3, 2]).max())
    dir_err.append(np.abs(frames[5][:3, :3] - ee[:3, :3]).max())
    pos_err.append(np.linalg.norm(tool[:3, 3] - ee[:3, 3]))
    dir_err.append(np.abs(tool[:3, :3] - ee[:3, :3]).max())
    # z_{i-1} lies along the axis of joint i, pointing along polarity_i * (URDF axis)
    for i, name in enumerate(JOINT_NAMES):
        point, direction = axes[name]
        z = frames[i][:3, 2]
        origin = frames[i][:3, 3]
        pos_err.append(distance_point_line(origin, point, direction))
        dir_err.append(np.abs(z - YOUBOT_5D.polarity[i] * direction).max())
    return max(pos_err), max(dir_err)


def joint_range_configurations(limits, n_random, seed):
    """q = 0, each joint at each limit (others 0), all at lower, all at upper, then random ones."""
    lower = np.array([limits[n][0] for n in JOINT_NAMES])
    upper = np.array([limits[n][1] for n in JOINT_NAMES])
    configs = [np.zeros(5)]
    for i in range(5):
        for value in (lower[i], upper[i]):
            q = np.zeros(5)
            q[i] = value
            configs.append(q)
    configs += [lower.copy(), upper.copy()]
    configs += list(np.random.default_rng(seed).uniform(lower, upper, (n_random, 5)))
    return configs


def run_5d_checks(urdf_path):
    arm = UrdfArm(urdf_path)
    # the model's limits are the URDF's
    for i, name in enumerate(JOINT_NAMES):
        lo, up = arm.limits[name]
        assert YOUBOT_5D.lower[i] == pytest.approx(lo, abs=1e-12), name
        assert YOUBOT_5D.upper[i] == pytest.approx(up, abs=1e-12), name
    worst_pos = worst_dir = 0.0
    for q in joint_range_configurations(arm.limits, 200, seed=2024):
        p, d = check_5d_relations(arm, q)
        worst_pos, worst_dir = max(worst_pos, p), max(worst_dir, d)
        assert p < TOL_POS and d < TOL_DIR, f"q = {q.tolist()}: position error {p:.3g} m, direction error {d:.3g}"
    return worst_pos, worst_dir


@pytest.fixture(scope="module")
def reference_urdf():
    if not REFERENCE_URDF.is_file():
        pytest.skip(f"reference URDF not found at {REFERENCE_URDF} (set CW1_REFERENCE_URDF to its path)")
    return REFERENCE_URDF


def test_5d_frame_relations_against_reference_urdf(reference_urdf):
    run_5d_checks(reference_urdf)


def test_5d_joint_names_and_tool(reference_urdf):
    arm = UrdfArm(reference_urdf)
    assert YOUBOT_5D.joint_names == JOINT_NAMES
    assert set(JOINT_NAMES) <= set(arm.limits)
    np.testing.assert_array_equal(YOUBOT_5D.base, np.eye(4))
    np.testing.assert_array_equal(YOUBOT_5D.tool, np.eye(4))


def test_5d_batch_against_reference_urdf(reference_urdf):
    arm = UrdfArm(reference_urdf)
    configs = np.array(joint_range_configurations(arm.limits, 50, seed=7))
    tools = dh.fkine_batch(YOUBOT_5D, configs)
    frames = dh.fkine_batch_all(YOUBOT_5D, configs)
    for q, tool, F in zip(configs, tools, frames):
        poses, axes = arm.frames(q)
        np.testing.assert_allclose(tool, poses["arm_link_ee"], rtol=0, atol=TOL_POS)
        for i, link in ((0, "arm_link_2"), (1, "arm_link_3"), (2, "arm_link_4")):
            np.testing.assert_allclose(F[i, :3, 3], poses[link][:3, 3], rtol=0, atol=TOL_POS)
        assert distance_point_line(F[3, :3, 3], *axes["arm_joint_5"]) < TOL_POS


def test_5d_against_package_xacro(tmp_path):
    """The package's own youBot description must have the reference kinematics."""
    assert PACKAGE_XACRO.is_file(), f"{PACKAGE_XACRO} is missing"
    xacro = Path(sys.executable).with_name("xacro")
    exe = str(xacro) if xacro.is_file() else shutil.which("xacro")
    if exe is None:
        pytest.fail("the xacro executable is neither next to the Python interpreter nor on PATH "
                    "(PyPI xacro, installed in .venv by make setup)")
    out = tmp_path / "youbot_arm.urdf"
    subprocess.run([exe, str(PACKAGE_XACRO), "-o", str(out)], check=True, capture_output=True, timeout=60)
    run_5d_checks(out)


# ------------------------------------------------------------------------------------------
# readings_5b: URDF readings -> simplified-arm readings
# ------------------------------------------------------------------------------------------
def test_readings_5b_turn_the_5b_frames_like_the_urdf_links(reference_urdf):
    """For q_5b = readings_5b(q): 5b frame A5 has the orientation of arm_link_ee, z_{i-1} of the 5b
    arm lies along polarity_5d_i * (URDF axis of arm_joint_i), and each of A1..A4 keeps one
    fixed orientation relative to the URDF link it follows, over the whole joint range."""
    arm = UrdfArm(reference_urdf)
    configs = np.array(joint_range_configurations(arm.limits, 200, seed=11))
    q_5b, _ = readings_5b(configs)
    follows = ("arm_link_1", "arm_link_2", "arm_link_3", "arm_link_4")   # A_i moves with link i
    relative = {}
    for q, qb in zip(configs, q_5b):
        poses, axes = arm.frames(q)
        T = dh.fkine(YOUBOT_5B, qb)
        np.testing.assert_allclose(T[4, :3, :3], poses["arm_link_ee"][:3, :3], rtol=0, atol=TOL_DIR,
                                   err_msg=f"A5 orientation at q = {q.tolist()}")
        z = [np.array([0.0, 0.0, 1.0])] + [T[i, :3, 2] for i in range(4)]
        for i, name in enumerate(JOINT_NAMES):
            np.testing.assert_allclose(z[i], YOUBOT_5D.polarity[i] * axes[name][1], rtol=0, atol=TOL_DIR,
                                       err_msg=f"z{i} at q = {q.tolist()}")
        for i, link in enumerate(follows):
            R = poses[link][:3, :3].T @ T[i, :3, :3]
            relative.setdefault(link, R)
            np.testing.assert_allclose(R, relative[link], rtol=0, atol=TOL_DIR,
                                       err_msg=f"A{i + 1} relative to {link} at q = {q.tolist()}")


def test_readings_5b_orientations_equal_the_5d_frames():
    rng = np.random.default_rng(12)
    q = rng.uniform(YOUBOT_5D.lower, YOUBOT_5D.upper, (100, 5))
    q_5b, _ = readings_5b(q)
    F5b, F5d = dh.fkine_batch_all(YOUBOT_5B, q_5b), dh.fkine_batch_all(YOUBOT_5D, q)
    np.testing.assert_allclose(F5b[..., :3, :3], F5d[..., :3, :3], rtol=0, atol=1e-12)
    # the origins differ by the link lengths only: A1 by the shoulder offset (0.033 m) and the height
    assert np.abs(F5b[..., :3, 3] - F5d[..., :3, 3]).max() < 0.08


def test_readings_5b_range_and_velocity_scale():
    """The middle of each joint's range maps into [-pi, pi); scale is the derivative d q_5b / d q_5d."""
    mid_5d = 0.5 * (YOUBOT_5D.lower + YOUBOT_5D.upper)
    mid_5b, scale = readings_5b(mid_5d)
    assert ((mid_5b >= -math.pi) & (mid_5b < math.pi)).all(), mid_5b
    np.testing.assert_array_equal(scale, YOUBOT_5D.polarity / YOUBOT_5B.polarity)
    h = 1e-6
    for i in range(5):
        step = np.zeros(5)
        step[i] = h
        plus, _ = readings_5b(mid_5d + step)
        np.testing.assert_allclose((plus - mid_5b) / h, scale * (np.arange(5) == i), atol=1e-6)
    # q = lower .. upper maps onto an interval of the same length around the mapped middle
    lo, _ = readings_5b(YOUBOT_5D.lower)
    up, _ = readings_5b(YOUBOT_5D.upper)
    np.testing.assert_allclose(np.abs(up - lo), YOUBOT_5D.upper - YOUBOT_5D.lower, atol=1e-12)
    np.testing.assert_allclose(0.5 * (lo + up), mid_5b, atol=1e-12)


def test_readings_5b_shapes_and_input_types():
    rng = np.random.default_rng(13)
    batch = rng.uniform(YOUBOT_5D.lower, YOUBOT_5D.upper, (3, 4, 5))
    q_5b, scale = readings_5b(batch)
    assert q_5b.shape == (3, 4, 5) and scale.shape == (5,)
    one, _ = readings_5b(tuple(float(x) for x in batch[1, 2]))
    assert one.shape == (5,)
    np.testing.assert_array_equal(one, q_5b[1, 2])
    listed, _ = readings_5b(batch[0].tolist(), tuple(YOUBOT_5D.lower), list(YOUBOT_5D.upper))
    np.testing.assert_array_equal(listed, q_5b[0])
    for bad in (0.5, [0.1, 0.2], np.zeros((2, 6))):
        with pytest.raises(ValueError, match="q_5d: expected shape"):
            readings_5b(bad)
    with pytest.raises(ValueError, match="lower_5d/upper_5d"):
        readings_5b(np.zeros(5), np.full(5, -np.inf), YOUBOT_5D.upper)
    with pytest.raises(ValueError, match="lower_5d/upper_5d"):
        readings_5b(np.zeros(5), YOUBOT_5D.lower[:4], YOUBOT_5D.upper)


# ------------------------------------------------------------------------------------------
# registry
# ------------------------------------------------------------------------------------------
def test_models_registry():
    assert MODELS["5b"] is YOUBOT_5B and MODELS["5d"] is YOUBOT_5D
    assert get_model("5d") is YOUBOT_5D
    assert get_model(" 5B ") is YOUBOT_5B
    assert get_model("youbot_5d") is YOUBOT_5D
    for m in MODELS.values():
        assert m.joint_names == JOINT_NAMES
        assert m.source.strip()
    with pytest.raises(ValueError, match="unknown DH model '5c'; known models: 5b, 5d"):
        get_model("5c")
    with pytest.raises(ValueError, match="unknown DH model"):
        get_model(None)
    with pytest.raises(TypeError):
        MODELS["5x"] = YOUBOT_5B
