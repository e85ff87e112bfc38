"""Tests of cw1.urdf_dh and scripts/urdf_to_dh.py.

The reference for every forward-kinematics comparison is PyKDL (ChainFkSolverPos_recursive on a
chain built here from the parsed URDF joints, the way kdl_parser builds it), not the library's
own URDF FK. Random configurations are seeded.
"""
import dataclasses
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

try:
    import PyKDL
except ImportError:        # Debian's python3-pykdl: not on PyPI (make test-noetic runs the rest)
    PyKDL = None
needs_pykdl = pytest.mark.skipif(PyKDL is None, reason="PyKDL (python3-pykdl) is the reference FK")

from cw1 import dh, urdf_dh  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIXTURES = os.path.join(ROOT, "test", "fixtures")
SCRIPT = os.path.join(ROOT, "scripts", "urdf_to_dh.py")
XACRO = os.path.join(ROOT, "urdf", "youbot_arm.urdf.xacro")
REFERENCE = os.environ.get(
    "CW1_REFERENCE_URDF", os.path.join(os.path.dirname(ROOT), "shared", "reference", "youbot_arm_reference.urdf"))
YOUBOT_JOINTS = tuple("arm_joint_%d" % i for i in range(1, 6))
BOUND = 1e-9


def fixture(name):
    return os.path.join(FIXTURES, name)


def youbot_sources():
    """The youBot descriptions to test: the reference URDF and the package xacro."""
    return [
        pytest.param(REFERENCE, id="reference", marks=pytest.mark.skipif(
            not os.path.isfile(REFERENCE), reason="reference URDF not found at %s (set CW1_REFERENCE_URDF)" % REFERENCE)),
        pytest.param(XACRO, id="xacro", marks=pytest.mark.skipif(
            not os.path.isfile(XACRO), reason="package xacro %s not written yet" % XACRO)),
    ]


# ----------------------------------------------------------------------------- KDL reference
class KdlChain:
    """Independent URDF FK: a KDL chain built from the parsed URDF joints (as kdl_parser does)."""

    def __init__(self, source, base, tip):
        robot, _ = urdf_dh.load_urdf(source)   # parsing only (urdf_parser_py, xacro)
        parent = {j.child: j for j in robot.joints}
        path, link = [], tip
        while link != base:
            j = parent[link]
            path.append(j)
            link = j.parent
        path.reverse()
        self.chain = PyKDL.Chain()
        self.segment_of_link = {}
        self.moving = []                      # (segment index, KDL joint) of the moving joints
        for s, j in enumerate(path):
            xyz = j.origin.xyz if j.origin is not None and j.origin.xyz is not None else [0, 0, 0]
            rpy = j.origin.rpy if j.origin is not None and j.origin.rpy is not None else [0, 0, 0]
            F = PyKDL.Frame(PyKDL.Rotation.RPY(*rpy), PyKDL.Vector(*xyz))
            if j.type == "fixed":
                joint = PyKDL.Joint(j.name, PyKDL.Joint.Fixed)
            else:
                joint = PyKDL.Joint(j.name, F.p, F.M * PyKDL.Vector(*j.axis), PyKDL.Joint.RotAxis)
                self.moving.append((s, joint))
            self.chain.addSegment(PyKDL.Segment(j.child, joint, F))
            self.segment_of_link[j.child] = s
        self.n = self.chain.getNrOfJoints()
        self.solver = PyKDL.ChainFkSolverPos_recursive(self.chain)

    def _q(self, q):
        arr = PyKDL.JntArray(self.n)
        for i, v in enumerate(q):
            arr[i] = float(v)
        return arr

    @staticmethod
    def _matrix(F):
        T = np.eye(4)
        for r in range(3):
            for c in range(3):
                T[r, c] = F.M[r, c]
            T[r, 3] = F.p[r]
        return T

    def pose(self, q, segments=None):
        """Pose of the end of the first ``segments`` segments (all by default)."""
        F = PyKDL.Frame()
        rc = self.solver.JntToCart(self._q(q), F) if segments is None else \
            self.solver.JntToCart(self._q(q), F, segments)
        assert rc >= 0
        return self._matrix(F)

    def link_pose(self, q, link):
        return self.pose(q, self.segment_of_link[link] + 1)

    def axes(self, q):
        """(points, unit directions) of the moving joints' axes in base coordinates."""
        pts, dirs = [], []
        for s, joint in self.moving:
            P = self.pose(q, s)
            o = P[:3, :3] @ np.array(list(joint.JointOrigin())) + P[:3, 3]
            u = P[:3, :3] @ np.array(list(joint.JointAxis()))
            pts.append(o)
            dirs.append(u / np.linalg.norm(u))
        return np.array(pts), np.array(dirs)


def random_readings(model, count, seed):
    lo = np.where(np.isfinite(model.lower), model.lower, -math.pi)
    hi = np.where(np.isfinite(model.upper), model.upper, math.pi)
    rng = np.random.default_rng(seed)
    return np.vstack([np.zeros(len(lo)), lo, hi, rng.uniform(lo, hi, size=(count, len(lo)))])


def rotation_angle(R):
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return math.atan2(0.5 * np.linalg.norm(v), 0.5 * (np.trace(R) - 1.0))


def kdl_errors(model, kdl, count=300, seed=7):
    """Worst (tool position, tool rotation, axis line distance, axis angle) of the DH model
    against KDL over seeded configurations."""
    worst = np.zeros(4)
    for q in random_readings(model, count, seed):
        T = dh.fkine_tool(model, q)
        K = kdl.pose(q)
        worst[0] = max(worst[0], np.linalg.norm(T[:3, 3] - K[:3, 3]))
        worst[1] = max(worst[1], rotation_angle(T[:3, :3].T @ K[:3, :3]))
        frames = np.concatenate([np.asarray(model.base)[None], dh.fkine(model, q)])
        pts, dirs = kdl.axes(q)
        for k in range(model.polarity.size):
            z, o = frames[k][:3, 2], frames[k][:3, 3]
            u = model.polarity[k] * dirs[k]
            worst[3] = max(worst[3], math.atan2(np.linalg.norm(np.cross(z, u)), z @ u))
            r = pts[k] - o
            worst[2] = max(worst[2], np.linalg.norm(r - (r @ z) * z))
    return worst


def angles_equal_mod_2pi(x, y, tol):
    d = np.asarray(x, dtype=float) - np.asarray(y, dtype=float)
    return np.all(np.abs(np.mod(d + math.pi, 2 * math.pi) - math.pi) <= tol)


def assert_models_equal(m1, m2, tol):
    assert tuple(m1.joint_names) == tuple(m2.joint_names)
    for key in ("a", "d", "polarity", "lower", "upper", "base", "tool"):
        np.testing.assert_allclose(np.asarray(getattr(m1, key)), np.asarray(getattr(m2, key)), rtol=0, atol=tol,
                                   err_msg=key)
    for key in ("alpha", "theta", "offset"):
        assert angles_equal_mod_2pi(getattr(m1, key), getattr(m2, key), tol), \
            "%s: %s vs %s" % (key, getattr(m1, key), getattr(m2, key))


# ----------------------------------------------------------------------------- the youBot
@pytest.mark.parametrize("source", youbot_sources())
def test_youbot_equals_model_5d(source):
    from cw1.models import YOUBOT_5D

    model = urdf_dh.derive_dh(source, "base_link", "arm_link_ee")
    assert_models_equal(model, YOUBOT_5D, 1e-9)
    for q in random_readings(model, 200, seed=11):
        np.testing.assert_allclose(dh.fkine(model, q), dh.fkine(YOUBOT_5D, q), rtol=0, atol=1e-12)
    report = urdf_dh.verify(model, urdf_dh.chain_from_urdf(source, "base_link", "arm_link_ee"))
    assert report.ok, report.summary()
    assert report.samples == 1003
    assert max(report.worst_position, report.worst_rotation,
               report.worst_axis_position, report.worst_axis_rotation) < BOUND


@needs_pykdl
@pytest.mark.parametrize("source", youbot_sources())
def test_youbot_structure_from_urdf_arithmetic(source):
    """The contract's expected structure, from the URDF's numbers: d1 = 0.030 + 0.096 + 0.019,
    a1 = 0.033, a2 = 0.155, a3 = 0.135, a4 = 0.002, d5 = 0.130 + 0.055; joints 1 and 5 about -z."""
    der = urdf_dh.derive(source, "base_link", "arm_link_ee")
    m = der.model
    assert m.joint_names == YOUBOT_JOINTS
    np.testing.assert_allclose(m.a, [0.033, 0.155, 0.135, 0.002, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.d, [0.030 + 0.096 + 0.019, 0, 0, 0, 0.130 + 0.055], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(m.alpha), [math.pi / 2, 0, 0, math.pi / 2, 0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(m.polarity, [-1, 1, 1, 1, -1])
    np.testing.assert_array_equal(m.theta, np.zeros(5))
    assert np.array_equal(m.base, np.eye(4)) and np.array_equal(m.tool, np.eye(4))
    assert der.pairs == ("skew", "parallel", "parallel", "skew") and der.last == "on axis"
    # DH frames 1..3 sit at the origins of arm_link_2..4, frame 5 is arm_link_ee (KDL reference)
    kdl = KdlChain(source, "base_link", "arm_link_ee")
    for q in random_readings(m, 50, seed=3):
        F = dh.fkine(m, q)
        for i, link in enumerate(("arm_link_2", "arm_link_3", "arm_link_4")):
            np.testing.assert_allclose(F[i][:3, 3], kdl.link_pose(q, link)[:3, 3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(F[4], kdl.pose(q), rtol=0, atol=1e-12)


@needs_pykdl
@pytest.mark.parametrize("source", youbot_sources())
def test_youbot_against_kdl(source):
    model = urdf_dh.derive_dh(source, "base_link", "arm_link_ee")
    errors = kdl_errors(model, KdlChain(source, "base_link", "arm_link_ee"))
    assert np.all(errors < BOUND), errors


# ----------------------------------------------------------------------------- fixtures
FIXTURE_CHAINS = [
    ("ur5_style.urdf", "base_link", "ee_link"),
    ("ur5_style.urdf", "world", "tool0"),
    ("iiwa14_style.urdf", "iiwa_link_0", "iiwa_link_ee"),
    ("skew.urdf", "base_link", "tool"),
    ("antiparallel.urdf", "base_link", "tip"),
    ("rpy_zero.urdf", "base_link", "r_tip"),
    ("fixed_middle.urdf", "base_link", "f_tip"),
    ("fixed_middle.urdf", "mount", "f4"),
]


@needs_pykdl
@pytest.mark.parametrize("name,base,tip", FIXTURE_CHAINS, ids=["%s:%s-%s" % c for c in FIXTURE_CHAINS])
def test_fixture_dh_fk_equals_kdl(name, base, tip):
    der = urdf_dh.derive(fixture(name), base, tip)
    seed = sum(map(ord, name + base + tip))
    errors = kdl_errors(der.model, KdlChain(fixture(name), base, tip), count=300, seed=seed)
    assert np.all(errors < BOUND), errors
    report = urdf_dh.verify(der.model, der.chain, samples=500, seed=5)
    assert report.ok, report.summary()
    # standard DH form: a >= 0, angles wrapped, theta column zero, polarity from the URDF vector
    assert np.all(der.model.a >= 0.0)
    assert np.all(der.model.alpha > -math.pi) and np.all(der.model.alpha <= math.pi)
    assert np.all(der.model.offset > -math.pi) and np.all(der.model.offset <= math.pi)


@needs_pykdl
def test_urdf_chain_fk_equals_kdl():
    for name, base, tip in FIXTURE_CHAINS:
        chain = urdf_dh.chain_from_urdf(fixture(name), base, tip)
        kdl = KdlChain(fixture(name), base, tip)
        rng = np.random.default_rng(19)
        for q in rng.uniform(-3, 3, size=(30, chain.n)):
            poses = urdf_dh.urdf_chain_fk(chain, q)
            assert poses.shape == (chain.n + 1, 4, 4)
            np.testing.assert_allclose(poses[-1], kdl.pose(q), rtol=0, atol=1e-12)
            for i, jt in enumerate(chain.joints):
                np.testing.assert_allclose(poses[i], kdl.link_pose(q, jt.child), rtol=0, atol=1e-12)


def test_ur5_published_dh_magnitudes():
    """UR5 published DH: d = (0.089159, 0, 0, 0.10915, 0.09465, 0.0823), |a| = (0, 0.425, 0.39225, 0, 0, 0),
    |alpha| = (pi/2, 0, 0, pi/2, pi/2, 0) (UR's signs of a come from its x-axis choice)."""
    m = urdf_dh.derive_dh(fixture("ur5_style.urdf"), "base_link", "ee_link")
    np.testing.assert_allclose(np.abs(m.d), [0.089159, 0, 0, 0.10915, 0.09465, 0.0823], rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.a, [0, 0.425, 0.39225, 0, 0, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(m.alpha), [math.pi / 2, 0, 0, math.pi / 2, math.pi / 2, 0], rtol=0, atol=1e-12)
    assert np.array_equal(m.base, np.eye(4))
    assert not np.allclose(m.tool, np.eye(4))       # ee_link's z is across the last axis
    world = urdf_dh.derive_dh(fixture("ur5_style.urdf"), "world", "tool0")
    assert not np.allclose(world.base, np.eye(4))   # the arm stands at (0.5, -0.2, 0.75) in world
    assert np.array_equal(world.tool, np.eye(4))    # tool0's z is the last axis


def test_iiwa_published_spacings():
    der = urdf_dh.derive(fixture("iiwa14_style.urdf"), "iiwa_link_0", "iiwa_link_ee")
    m = der.model
    np.testing.assert_allclose(np.abs(m.d), [0.36, 0, 0.42, 0, 0.40, 0, 0.126], rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.a, np.zeros(7), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(m.alpha), [math.pi / 2] * 6 + [0], rtol=0, atol=1e-12)
    assert der.pairs == ("intersecting",) * 6


def test_skew_chain():
    der = urdf_dh.derive(fixture("skew.urdf"), "base_link", "tool")
    m = der.model
    assert der.pairs == ("skew", "skew", "skew") and der.last == "off axis"
    assert np.all(m.a > 1e-3)
    off_right_angles = np.abs(np.mod(m.alpha[:3], math.pi / 2))
    assert np.all((off_right_angles > 1e-3) & (off_right_angles < math.pi / 2 - 1e-3))
    np.testing.assert_array_equal(m.polarity, [1, 1, -1, -1])
    assert m.lower[2] == -math.inf and m.upper[2] == math.inf      # continuous joint
    assert not np.allclose(m.base, np.eye(4)) and not np.allclose(m.tool, np.eye(4))
    # frame 0: origin = foot of the perpendicular from the base origin, x0 = base x made perpendicular
    z0, x0, o0 = m.base[:3, 2], m.base[:3, 0], m.base[:3, 3]
    assert abs(o0 @ z0) < 1e-12
    ex = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(x0, (ex - (ex @ z0) * z0) / np.linalg.norm(ex - (ex @ z0) * z0),
                               rtol=0, atol=1e-12)


def test_antiparallel_chain():
    der = urdf_dh.derive(fixture("antiparallel.urdf"), "base_link", "tip")
    m = der.model
    np.testing.assert_array_equal(m.polarity, [1, -1, 1, 1])
    # joint 2's axis vector points down: polarity -1 turns z_1 up, parallel to z_0 (alpha_1 = 0);
    # joint 4's frame is upside down: its axis points down, antiparallel to z_2 (alpha_3 = pi)
    assert der.pairs == ("parallel", "parallel", "antiparallel")
    assert angles_equal_mod_2pi(m.alpha, [0, 0, math.pi, 0], 1e-12)
    np.testing.assert_allclose(m.a[[0, 2, 3]], [0.3, 0.2, 0.1], rtol=0, atol=1e-12)
    # all common normals run at height 0 (through O_0); the tip is 0.1 + 0.04 + 0.05 - 0.03 up,
    # measured along z_3 = -z
    np.testing.assert_allclose(m.d, [0, 0, 0, -(0.1 + 0.04 + 0.05 - 0.03)], rtol=0, atol=1e-12)


def test_rpy_zero_chain_by_hand():
    """Hand derivation (see the fixture's comment); axes 1 and 2 are parallel, so the common
    normal runs through O_0 and the height 0.1 goes into d_2."""
    m = urdf_dh.derive_dh(fixture("rpy_zero.urdf"), "base_link", "r_tip")
    c, s = math.cos(0.3), math.sin(0.3)
    np.testing.assert_allclose(m.a, [0.3, 0.2 * c, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.d, [0, 0.1, 0.1 + 0.2 * s], rtol=0, atol=1e-12)
    assert angles_equal_mod_2pi(m.alpha, [0, math.pi / 2, 0], 1e-12)
    assert angles_equal_mod_2pi(m.offset, [1.2, -0.2, 0], 1e-12)
    assert np.array_equal(m.base, np.eye(4)) and np.array_equal(m.tool, np.eye(4))


def test_fixed_joints_are_folded():
    chain = urdf_dh.chain_from_urdf(fixture("fixed_middle.urdf"), "base_link", "f_tip")
    assert chain.joint_names == ("f_joint_1", "f_joint_2", "f_joint_3", "f_joint_4")
    assert chain.joints[0].folded == ("f_mount_joint",)
    assert chain.joints[2].folded == ("f_adapter_joint", "f_flange_joint")
    assert chain.tip_folded == ("f_tip_joint",)
    # side branches (camera, prismatic finger) are not on the path and do not matter
    assert "f_finger_joint" not in chain.folded_joints + chain.joint_names


# ----------------------------------------------------------------------------- near singularities
_TWO_JOINTS = """<robot name="e"><link name="b"/><link name="l1"/><link name="l2"/><link name="t"/>
<joint name="j1" type="revolute"><parent link="b"/><child link="l1"/><origin xyz="{o1}"/>
 <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="{o2}" rpy="{r2}"/>
 <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="jt" type="fixed"><parent link="l2"/><child link="t"/><origin xyz="{ot}"/></joint></robot>"""

_NEAR_CASES = {
    # name: (URDF fields for a given eps, expected decision at eps = 0, at eps = +-1e-7)
    "intersecting": (lambda e: dict(o1="0 0 0.1", o2="%r 0 0.2" % e, r2="1.5707963267948966 0 0", ot="0 0 0.1"),
                     "intersecting", "skew"),
    "coincident": (lambda e: dict(o1="0 0 0.1", o2="%r 0 0.2" % e, r2="0 0 0", ot="0 0 0.1"),
                   "coincident", "parallel"),
    "parallel": (lambda e: dict(o1="0 0 0.1", o2="0.3 0 0", r2="0 %r 0" % e, ot="0.05 0 0.1"),
                 "parallel", "intersecting"),
    "antiparallel": (lambda e: dict(o1="0 0 0.1", o2="0.3 0 0", r2="3.141592653589793 %r 0" % e, ot="0 0 0.1"),
                     "antiparallel", "intersecting"),
}


@needs_pykdl
@pytest.mark.parametrize("case", sorted(_NEAR_CASES))
@pytest.mark.parametrize("eps", [0.0, 1e-7, -1e-7])
def test_near_degenerate_axes(case, eps):
    fields, at_zero, near = _NEAR_CASES[case]
    xml = _TWO_JOINTS.format(**fields(eps))
    der = urdf_dh.derive(xml, "b", "t")
    assert der.pairs == ((at_zero,) if eps == 0.0 else (near,))
    if case in ("intersecting", "coincident"):
        assert der.model.a[0] == pytest.approx(abs(eps), abs=1e-15)
    errors = kdl_errors(der.model, KdlChain(xml, "b", "t"), count=200, seed=2)
    assert np.all(errors < BOUND), errors


@needs_pykdl
@pytest.mark.parametrize("eps", [0.0, 1e-7, -1e-7])
def test_tip_near_last_axis_and_base_near_z(eps):
    xml = _TWO_JOINTS.format(o1="%r 0 0.1" % eps, o2="0.3 0 0", r2="0 0 0", ot="%r 0 0.1" % eps)
    der = urdf_dh.derive(xml, "b", "t")
    assert der.last == ("on axis" if eps == 0.0 else "off axis")
    assert np.array_equal(der.model.base, np.eye(4)) == (eps == 0.0)
    if eps != 0.0:
        assert der.model.a[1] == pytest.approx(abs(eps), abs=1e-15)
    errors = kdl_errors(der.model, KdlChain(xml, "b", "t"), count=200, seed=4)
    assert np.all(errors < BOUND), errors


@needs_pykdl
def test_last_frame_follows_the_tip_z():
    """Tip frame upside down relative to the last axis: z_n = -z_{n-1} (alpha_n = pi), tool = I."""
    xml = _TWO_JOINTS.replace('<origin xyz="{ot}"/>', '<origin xyz="{ot}" rpy="3.141592653589793 0 0"/>').format(
        o1="0 0 0.1", o2="0.3 0 0", r2="0 0 0", ot="0 0 0.1")
    der = urdf_dh.derive(xml, "b", "t")
    assert der.last == "on axis"
    assert angles_equal_mod_2pi(der.model.alpha, [0, math.pi], 1e-12)
    assert np.array_equal(der.model.tool, np.eye(4))
    errors = kdl_errors(der.model, KdlChain(xml, "b", "t"), count=100, seed=8)
    assert np.all(errors < BOUND), errors


def test_near_parallel_beyond_dh_precision_fails_verification():
    """Axes 5e-10 rad apart on a 2 m lever: below tol they count as parallel and the model is
    off by more than the bound; the verification must say so and name the joint."""
    der = urdf_dh.derive(fixture("near_parallel.urdf"), "base_link", "n_tip")
    report = urdf_dh.verify(der.model, der.chain, samples=200, seed=1)
    assert not report.ok
    assert report.first_bad == 2 and "n_joint_2" in report.offender
    assert "FAILED" in report.summary()


# ----------------------------------------------------------------------------- verify failures
@pytest.fixture(scope="module")
def youbot_reference():
    if not os.path.isfile(REFERENCE):
        pytest.skip("reference URDF not found at %s (set CW1_REFERENCE_URDF)" % REFERENCE)
    return urdf_dh.derive(REFERENCE, "base_link", "arm_link_ee")


def _perturbed(model, key, index, delta):
    if key in ("base", "tool"):
        T = np.array(getattr(model, key), dtype=float)
        T[index] += delta
        return dataclasses.replace(model, **{key: T})
    v = np.array(getattr(model, key), dtype=float)
    v[index] += delta
    return dataclasses.replace(model, **{key: v})


@pytest.mark.parametrize("key,index,first_bad,joint", [
    ("offset", 1, 2, "arm_joint_2"),     # rotates frame 2 about z_1: joint 3's axis moves
    ("a", 2, 3, "arm_joint_3"),          # shifts frame 3: joint 4's axis moves
    ("alpha", 3, 4, "arm_joint_4"),      # tilts frame 4: joint 5's axis turns
    ("d", 4, 5, "arm_joint_5"),          # last row: only the tool pose shows it
    ("offset", 0, 1, "arm_joint_1"),
    ("base", (0, 3), 0, "base"),
    ("tool", (2, 3), 5, "tool"),
])
def test_verify_names_the_first_disagreeing_joint(youbot_reference, key, index, first_bad, joint):
    bad = _perturbed(youbot_reference.model, key, index, 1e-6)
    report = urdf_dh.verify(bad, youbot_reference.chain, samples=100, seed=3)
    assert not report.ok
    assert report.first_bad == first_bad
    assert joint in report.offender
    assert joint in report.summary() and "FAILED" in report.summary()
    good = urdf_dh.verify(youbot_reference.model, youbot_reference.chain, samples=100, seed=3)
    assert good.ok and good.first_bad is None and good.offender is None


@pytest.mark.parametrize("delta,ok", [(2e-9, False), (-2e-9, False), (5e-10, True), (-5e-10, True)])
def test_verify_bound_is_sharp(youbot_reference, delta, ok):
    """d_5 moves the tool along its own axis by exactly delta: caught iff |delta| > bound."""
    report = urdf_dh.verify(_perturbed(youbot_reference.model, "d", 4, delta), youbot_reference.chain,
                            samples=100, seed=3)
    assert report.ok == ok
    assert report.worst_position == pytest.approx(abs(delta), rel=1e-3)


def test_verify_rejects_mismatched_model(youbot_reference):
    other = dataclasses.replace(youbot_reference.model, joint_names=("a", "b", "c", "d", "e"))
    with pytest.raises(ValueError, match="do not match"):
        urdf_dh.verify(other, youbot_reference.chain)
    with pytest.raises(ValueError, match="samples"):
        urdf_dh.verify(youbot_reference.model, youbot_reference.chain, samples=-1)


def test_samples_include_zero_and_limits(youbot_reference):
    Q = urdf_dh.sample_configurations(youbot_reference.chain, samples=10, seed=0)
    assert Q.shape == (13, 5)
    np.testing.assert_array_equal(Q[0], np.zeros(5))
    np.testing.assert_array_equal(Q[1], youbot_reference.chain.lower)
    np.testing.assert_array_equal(Q[2], youbot_reference.chain.upper)
    assert np.all((Q >= youbot_reference.chain.lower) & (Q <= youbot_reference.chain.upper))
    np.testing.assert_array_equal(Q, urdf_dh.sample_configurations(youbot_reference.chain, samples=10, seed=0))


# ----------------------------------------------------------------------------- bad input
def test_bad_chains_raise():
    path = fixture("fixed_middle.urdf")
    with pytest.raises(ValueError, match="unknown tip link 'nope'"):
        urdf_dh.chain_from_urdf(path, "base_link", "nope")
    with pytest.raises(ValueError, match="unknown base link 'nope'"):
        urdf_dh.chain_from_urdf(path, "nope", "f_tip")
    with pytest.raises(ValueError, match="not below base link"):
        urdf_dh.chain_from_urdf(path, "f3", "f1")
    with pytest.raises(ValueError, match="not below base link"):
        urdf_dh.chain_from_urdf(path, "camera", "f_tip")      # a side branch
    with pytest.raises(ValueError, match="same link"):
        urdf_dh.chain_from_urdf(path, "f1", "f1")
    with pytest.raises(ValueError, match="prismatic"):
        urdf_dh.chain_from_urdf(path, "base_link", "finger")
    with pytest.raises(ValueError, match="no revolute or continuous joint"):
        urdf_dh.chain_from_urdf(path, "f2", "flange")
    with pytest.raises(ValueError, match="URDF file not found"):
        urdf_dh.chain_from_urdf(fixture("missing.urdf"), "a", "b")
    with pytest.raises(ValueError, match="cannot parse URDF"):
        urdf_dh.chain_from_urdf("<robot name='x'><link name='a'></robot>", "a", "b")


def test_bad_joints_raise():
    def two_links(joint):
        return ("<robot name='x'><link name='a'/><link name='b'/>%s</robot>" % joint)
    floating = two_links("<joint name='j' type='floating'><parent link='a'/><child link='b'/></joint>")
    with pytest.raises(ValueError, match="unsupported type 'floating'"):
        urdf_dh.chain_from_urdf(floating, "a", "b")
    zero_axis = two_links("<joint name='j' type='continuous'><parent link='a'/><child link='b'/>"
                          "<axis xyz='0 0 0'/></joint>")
    with pytest.raises(ValueError, match="invalid axis"):
        urdf_dh.chain_from_urdf(zero_axis, "a", "b")
    two_parents = ("<robot name='x'><link name='a'/><link name='b'/><link name='c'/>"
                   "<joint name='j1' type='continuous'><parent link='a'/><child link='c'/></joint>"
                   "<joint name='j2' type='continuous'><parent link='b'/><child link='c'/></joint></robot>")
    with pytest.raises(ValueError, match="child of several joints"):
        urdf_dh.chain_from_urdf(two_parents, "a", "c")
    with pytest.raises(ValueError, match="tol"):
        urdf_dh.derive(fixture("rpy_zero.urdf"), "base_link", "r_tip", tol=0.0)
    chain = urdf_dh.chain_from_urdf(fixture("rpy_zero.urdf"), "base_link", "r_tip")
    with pytest.raises(ValueError, match="shape"):
        urdf_dh.urdf_chain_fk(chain, [0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        urdf_dh.urdf_chain_fk(chain, [0.0, math.nan, 0.0])


def test_youbot_gripper_chain_is_rejected():
    if not os.path.isfile(REFERENCE):
        pytest.skip("reference URDF not found at %s (set CW1_REFERENCE_URDF)" % REFERENCE)
    with pytest.raises(ValueError, match="gripper_finger_joint_l' is prismatic"):
        urdf_dh.derive_dh(REFERENCE, "base_link", "gripper_finger_link_l")


def test_polarity_and_wrap_helpers():
    assert urdf_dh.axis_polarity([0, 0, -1]) == -1.0
    assert urdf_dh.axis_polarity([0.1, -0.9, 0.3]) == -1.0
    assert urdf_dh.axis_polarity([-0.6, 0.6, 0]) == -1.0        # tie: x decides
    assert urdf_dh.axis_polarity([0.6, -0.6, 0]) == 1.0
    assert urdf_dh.wrap_angle(-math.pi) == math.pi
    assert urdf_dh.wrap_angle(math.pi) == math.pi
    assert urdf_dh.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2, abs=1e-15)


# ----------------------------------------------------------------------------- the command
def run_command(*args, executable=sys.executable):
    cmd = ([executable, SCRIPT] if executable else [SCRIPT]) + list(args)
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=120, cwd=ROOT)


def parse_table(text):
    """{joint: (a, alpha, d, theta, polarity, offset)} from the printed table."""
    rows = {}
    for line in text.splitlines():
        m = re.match(r"^\s*\d+\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+([+-]\d)\s+(\S+)\s", line)
        if m:
            rows[m.group(1)] = tuple(float(x) for x in m.group(2, 3, 4, 5, 6, 7))
    return rows


@pytest.mark.parametrize("source", youbot_sources())
def test_command_on_youbot(source, tmp_path):
    out = tmp_path / "youbot_5d.yaml"
    proc = run_command(source, "--base", "base_link", "--tip", "arm_link_ee", "--yaml", str(out), "--seed", "4")
    assert proc.returncode == 0, proc.stderr
    rows = parse_table(proc.stdout)
    assert tuple(rows) == YOUBOT_JOINTS
    a, alpha, d, theta, polarity, offset = (np.array(col) for col in zip(*rows.values()))
    np.testing.assert_allclose(d[[0, 4]], [0.145, 0.185], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a[:4], [0.033, 0.155, 0.135, 0.002], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(polarity, [-1, 1, 1, 1, -1])
    assert "base (base link -> DH frame 0): identity" in proc.stdout
    assert "tool (DH frame 5 -> tip link): identity" in proc.stdout
    assert "OK: DH FK equals the URDF FK" in proc.stdout
    assert re.search(r"1003 configurations", proc.stdout)
    worst = [float(x) for x in re.findall(r"worst (?:position|rotation) error (\S+) ", proc.stdout)]
    assert len(worst) == 2 and max(worst) < BOUND
    loaded = dh.load_model(str(out))
    assert_models_equal(loaded, urdf_dh.derive_dh(source, "base_link", "arm_link_ee"), 1e-12)


def test_command_through_its_shebang(tmp_path):
    """Run as an executable (#!/usr/bin/python3): it must find urdf_parser_py (the venv) itself."""
    if not (os.access(SCRIPT, os.X_OK) and os.path.isfile("/usr/bin/python3")):
        pytest.skip("needs an executable script and /usr/bin/python3")
    proc = run_command(fixture("rpy_zero.urdf"), "--base", "base_link", "--tip", "r_tip", "--samples", "50",
                       executable=None)
    assert proc.returncode == 0, proc.stderr
    assert set(parse_table(proc.stdout)) == {"r_joint_1", "r_joint_2", "r_joint_3"}


def test_command_reports_failure_and_writes_nothing(tmp_path):
    out = tmp_path / "bad.yaml"
    proc = run_command(fixture("near_parallel.urdf"), "--base", "base_link", "--tip", "n_tip", "--yaml", str(out))
    assert proc.returncode == 1
    assert "FAILED" in proc.stdout and "n_joint_2" in proc.stdout
    assert "not written" in proc.stderr
    assert not out.exists()


def test_command_bad_arguments():
    proc = run_command(fixture("rpy_zero.urdf"), "--base", "base_link", "--tip", "nope")
    assert proc.returncode == 2
    assert "unknown tip link 'nope'" in proc.stderr
    proc = run_command(fixture("rpy_zero.urdf"), "--base", "base_link")
    assert proc.returncode == 2 and "--tip" in proc.stderr
    proc = run_command(fixture("missing.xacro"), "--base", "a", "--tip", "b")
    assert proc.returncode == 2 and "not found" in proc.stderr


def test_verify_chunking_does_not_change_the_result(monkeypatch):
    der = urdf_dh.derive(fixture("near_parallel.urdf"), "base_link", "n_tip")
    whole = urdf_dh.verify(der.model, der.chain, samples=200, seed=9)
    monkeypatch.setattr(urdf_dh, "_VERIFY_CHUNK", 7)
    chunked = urdf_dh.verify(der.model, der.chain, samples=200, seed=9)
    np.testing.assert_array_equal(whole.frame_errors, chunked.frame_errors)
    np.testing.assert_array_equal(whole.worst_q, chunked.worst_q)
    assert (whole.first_bad, whole.offender) == (chunked.first_bad, chunked.offender)
