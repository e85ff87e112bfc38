"""Tests of cw1.dh: link transform, forward kinematics against PyKDL, batch FK, validation, YAML I/O."""

import dataclasses
import math

import numpy as np
import pytest
import yaml

from cw1 import dh
from cw1.models import YOUBOT_5B, YOUBOT_5D

try:
    import PyKDL
except ImportError:        # Debian's python3-pykdl: not on PyPI (make test-noetic runs the rest)
    PyKDL = None
KDL = PyKDL
needs_pykdl = pytest.mark.skipif(PyKDL is None, reason="PyKDL (python3-pykdl) is needed for the reference FK")


# ------------------------------------------------------------------------------------------
# independent constructions (written here, not taken from the library)
# ------------------------------------------------------------------------------------------
def rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def elementary_link(a, alpha, d, theta):
    """Rz(theta) . Tz(d) . Tx(a) . Rx(alpha) as a product of elementary matrices."""
    return rot_z(theta) @ trans(0, 0, d) @ trans(a, 0, 0) @ rot_x(alpha)


def random_rigid(rng):
    """A random rigid transform: rotation from a random unit quaternion, translation in [-1, 1]^3."""
    w, x, y, z = rng.normal(size=4)
    nrm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / nrm, x / nrm, y / nrm, z / nrm
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = rng.uniform(-1, 1, 3)
    return T


def random_model(rng, n=7, base=True, tool=True):
    """A synthetic DH model with every feature used: theta column, polarity, offset, base, tool."""
    return dh.DHModel(
        name="synthetic",
        joint_names=tuple(f"j{i}" for i in range(n)),
        a=rng.uniform(0.0, 0.5, n),
        alpha=rng.uniform(-math.pi, math.pi, n),
        d=rng.uniform(-0.5, 0.5, n),
        theta=rng.uniform(-math.pi, math.pi, n),
        polarity=rng.choice([-1.0, 1.0], n),
        offset=rng.uniform(-math.pi, math.pi, n),
        base=random_rigid(rng) if base else None,
        tool=random_rigid(rng) if tool else None,
        lower=np.full(n, -math.pi),
        upper=np.full(n, math.pi),
        source="random test model",
    )


def kdl_frame_to_array(f):
    return np.array([[f.M[r, 0], f.M[r, 1], f.M[r, 2], f.p[r]] for r in range(3)] + [[0, 0, 0, 1.0]])


def array_to_kdl_frame(T):
    R = KDL.Rotation(*(float(x) for x in T[:3, :3].ravel()))
    return KDL.Frame(R, KDL.Vector(*(float(x) for x in T[:3, 3])))


class KdlArm:
    """The model as a KDL chain: optional fixed base segment, DH segments, optional fixed tool.

    Each revolute segment is Joint(RotZ) followed by Frame.DH(a, alpha, d, theta_const), so the
    KDL joint value is polarity * q + offset (the theta column stays in the KDL frame).
    """

    def __init__(self, model):
        self.model = model
        self.chain = KDL.Chain()
        self.has_base = not np.array_equal(model.base, np.eye(4))
        if self.has_base:
            self.chain.addSegment(KDL.Segment(KDL.Joint(KDL.Joint.Fixed), array_to_kdl_frame(model.base)))
        for a, alpha, d, theta in zip(model.a, model.alpha, model.d, model.theta):
            self.chain.addSegment(KDL.Segment(KDL.Joint(KDL.Joint.RotZ),
                                              KDL.Frame.DH(float(a), float(alpha), float(d), float(theta))))
        self.chain.addSegment(KDL.Segment(KDL.Joint(KDL.Joint.Fixed), array_to_kdl_frame(model.tool)))
        self.solver = KDL.ChainFkSolverPos_recursive(self.chain)
        self.n = model.n

    def frames(self, q):
        """(DH frames 1..n as (n, 4, 4), tool pose (4, 4)) for the readings q."""
        jq = KDL.JntArray(self.n)
        for i, (p, o, qi) in enumerate(zip(self.model.polarity, self.model.offset, q)):
            jq[i] = float(p * qi + o)
        first = 1 if self.has_base else 0
        out = []
        for i in range(self.n):
            f = KDL.Frame()
            assert self.solver.JntToCart(jq, f, first + i + 1) >= 0
            out.append(kdl_frame_to_array(f))
        f = KDL.Frame()
        assert self.solver.JntToCart(jq, f) >= 0
        return np.array(out), kdl_frame_to_array(f)


# ------------------------------------------------------------------------------------------
# link transform
# ------------------------------------------------------------------------------------------
def test_link_transform_matches_elementary_product():
    rng = np.random.default_rng(11)
    for _ in range(200):
        a, d = rng.uniform(-1, 1, 2)
        alpha, theta = rng.uniform(-2 * math.pi, 2 * math.pi, 2)
        np.testing.assert_allclose(dh.link_transform(a, alpha, d, theta),
                                   elementary_link(a, alpha, d, theta), rtol=0, atol=1e-15)


def test_link_transform_broadcasts():
    rng = np.random.default_rng(12)
    a = rng.uniform(0, 1, (3, 1))
    alpha = rng.uniform(-3, 3, (1, 4))
    d = 0.25
    theta = rng.uniform(-3, 3, (3, 4))
    out = dh.link_transform(a, alpha, d, theta)
    assert out.shape == (3, 4, 4, 4)
    for i in range(3):
        for j in range(4):
            np.testing.assert_allclose(out[i, j], elementary_link(a[i, 0], alpha[0, j], d, theta[i, j]),
                                       rtol=0, atol=1e-15)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_link_transform_rejects_non_finite(bad):
    with pytest.raises(ValueError, match="'theta' must be finite"):
        dh.link_transform(0.1, 0.2, 0.3, [0.0, bad])
    with pytest.raises(ValueError, match="'a' must be finite"):
        dh.link_transform(bad, 0.2, 0.3, 0.0)


def test_link_transform_rejects_non_numeric():
    with pytest.raises(ValueError, match="numeric"):
        dh.link_transform("x", 0, 0, 0)


# ------------------------------------------------------------------------------------------
# forward kinematics against PyKDL
# ------------------------------------------------------------------------------------------
@needs_pykdl
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fkine_matches_pykdl_on_random_model(seed):
    rng = np.random.default_rng(seed)
    model = random_model(rng, n=int(rng.integers(1, 9)))
    arm = KdlArm(model)
    for _ in range(50):
        q = rng.uniform(-2 * math.pi, 2 * math.pi, model.n)
        frames, tool = arm.frames(q)
        T = dh.fkine(model, q)
        assert T.shape == (model.n, 4, 4)
        np.testing.assert_allclose(T, frames, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dh.fkine_tool(model, q), tool, rtol=0, atol=1e-12)


@needs_pykdl
@pytest.mark.parametrize("model", [YOUBOT_5B, YOUBOT_5D], ids=["5b", "5d"])
def test_fkine_matches_pykdl_on_youbot_models(model):
    rng = np.random.default_rng(21)
    arm = KdlArm(model)
    for _ in range(100):
        q = rng.uniform(-math.pi, math.pi, model.n)
        frames, tool = arm.frames(q)
        np.testing.assert_allclose(dh.fkine(model, q), frames, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dh.fkine_tool(model, q), tool, rtol=0, atol=1e-12)


def test_fkine_is_the_product_of_link_transforms_with_polarity_offset_theta():
    rng = np.random.default_rng(31)
    model = random_model(rng, n=6)
    for _ in range(20):
        q = rng.uniform(-4, 4, model.n)
        T = model.base.copy()
        expected = []
        for i in range(model.n):
            th = model.polarity[i] * q[i] + model.offset[i] + model.theta[i]
            T = T @ elementary_link(model.a[i], model.alpha[i], model.d[i], th)
            expected.append(T)
        np.testing.assert_allclose(dh.fkine(model, q), np.array(expected), rtol=0, atol=1e-12)
        np.testing.assert_allclose(dh.joint_variables(model, q),
                                   model.polarity * q + model.offset + model.theta, rtol=0, atol=1e-15)


def test_polarity_reverses_the_reading():
    """A polarity -1 joint read at q equals the same model with polarity +1 read at -q."""
    rng = np.random.default_rng(32)
    model = random_model(rng, n=5, base=False, tool=False)
    flipped = dataclasses.replace(model, polarity=-model.polarity)
    for _ in range(20):
        q = rng.uniform(-3, 3, model.n)
        np.testing.assert_allclose(dh.fkine(model, q), dh.fkine(flipped, -q), rtol=0, atol=1e-12)


def test_fkine_tool_is_last_frame_times_tool():
    rng = np.random.default_rng(41)
    model = random_model(rng, n=5)
    for _ in range(20):
        q = rng.uniform(-3, 3, model.n)
        np.testing.assert_allclose(dh.fkine_tool(model, q), dh.fkine(model, q)[-1] @ model.tool,
                                   rtol=0, atol=1e-14)
    no_tool = random_model(rng, n=5, tool=False)
    q = rng.uniform(-3, 3, 5)
    np.testing.assert_array_equal(dh.fkine_tool(no_tool, q), dh.fkine(no_tool, q)[-1])


def test_fkine_returns_rigid_transforms_and_leaves_q_untouched():
    rng = np.random.default_rng(42)
    model = random_model(rng, n=7)
    q = rng.uniform(-3, 3, model.n)
    q_copy = q.copy()
    T = dh.fkine(model, q)
    np.testing.assert_array_equal(q, q_copy)
    R = T[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    np.testing.assert_array_equal(T[:, 3], np.broadcast_to([0, 0, 0, 1.0], (model.n, 4)))
    # a second call returns a new array, not a shared buffer
    T2 = dh.fkine(model, q)
    T2[:] = 0.0
    np.testing.assert_array_equal(dh.fkine(model, q), T)


def test_fkine_accepts_lists_tuples_and_integers():
    model = YOUBOT_5B
    expected = dh.fkine(model, np.array([1.0, 0.0, -1.0, 2.0, 0.0]))
    np.testing.assert_array_equal(dh.fkine(model, [1, 0, -1, 2, 0]), expected)
    np.testing.assert_array_equal(dh.fkine(model, (1.0, 0.0, -1.0, 2.0, 0.0)), expected)
    np.testing.assert_array_equal(dh.fkine(model, np.array([1, 0, -1, 2, 0], dtype=np.int32)), expected)


def kdl_pose(f):
    """A KDL frame as (x, y, z, qx, qy, qz, qw) with qw >= 0 (KDL's own quaternion extraction)."""
    x, y, z, w = f.M.GetQuaternion()
    sign = -1.0 if w < 0 else 1.0
    return (f.p[0], f.p[1], f.p[2], sign * x, sign * y, sign * z, sign * w)


@needs_pykdl
@pytest.mark.parametrize("seed", [4, 5, 6])
def test_fkine_poses_match_pykdl_on_random_models(seed):
    rng = np.random.default_rng(seed)
    model = random_model(rng, n=int(rng.integers(1, 9)))
    arm = KdlArm(model)
    first = 1 if arm.has_base else 0
    for _ in range(50):
        q = rng.uniform(-2 * math.pi, 2 * math.pi, model.n)
        poses = dh.fkine_poses(model, tuple(q.tolist()))
        assert len(poses) == model.n
        jq = KDL.JntArray(model.n)
        for i, (p, o, qi) in enumerate(zip(model.polarity, model.offset, q)):
            jq[i] = float(p * qi + o)
        for i, pose in enumerate(poses):
            f = KDL.Frame()
            assert arm.solver.JntToCart(jq, f, first + i + 1) >= 0
            assert all(type(v) is float for v in pose)
            expected = kdl_pose(f)
            # quaternions near w = 0 may come out with either sign from the two methods
            if abs(expected[6]) < 1e-9 and np.dot(pose[3:], expected[3:]) < 0:
                expected = expected[:3] + tuple(-v for v in expected[3:])
            np.testing.assert_allclose(pose, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", [YOUBOT_5B, YOUBOT_5D], ids=["5b", "5d"])
def test_fkine_poses_are_the_frames_of_fkine(model):
    from cw1.rotations import quat_to_matrix
    rng = np.random.default_rng(22)
    for _ in range(100):
        q = rng.uniform(-math.pi, math.pi, model.n)
        T = dh.fkine(model, q)
        poses = np.array(dh.fkine_poses(model, q))
        np.testing.assert_allclose(poses[:, :3], T[:, :3, 3], rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0, rtol=0, atol=1e-15)
        assert (poses[:, 6] >= 0).all()
        np.testing.assert_allclose(quat_to_matrix(poses[:, 3:]), T[:, :3, :3], rtol=0, atol=1e-14)


def test_fkine_poses_of_huge_readings_are_unit_quaternions():
    poses = dh.fkine_poses(YOUBOT_5B, (1e300, -1e300, 1.7e308, 0.0, 0.0))
    q = np.array(poses)[:, 3:]
    assert np.isfinite(q).all()
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("q", [(1.0, 0.5, -1.0, 2.0, 0.25), [1.0, 0.5, -1.0, 2.0, 0.25],
                               (1, 0.5, -1, 2, 0.25), (np.float64(1.0), 0.5, -1.0, 2.0, 0.25),
                               np.array([1.0, 0.5, -1.0, 2.0, 0.25])])
def test_every_input_form_gives_the_same_frames(q):
    """Tuples/lists of floats take a shortcut past the array conversion; the answer is the same."""
    reference = dh.fkine(YOUBOT_5D, np.array([1.0, 0.5, -1.0, 2.0, 0.25]))
    np.testing.assert_array_equal(dh.fkine(YOUBOT_5D, q), reference)
    np.testing.assert_array_equal(dh.fkine_tool(YOUBOT_5D, q), reference[-1])
    np.testing.assert_array_equal(np.array(dh.fkine_poses(YOUBOT_5D, q))[:, :3], reference[:, :3, 3])


# ------------------------------------------------------------------------------------------
# batch
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("N", [0, 1, 7, 4096, 10007])
def test_batch_equals_loop(N):
    rng = np.random.default_rng(51)
    model = random_model(rng, n=6)
    Q = rng.uniform(-4, 4, (N, model.n))
    tools = dh.fkine_batch(model, Q)
    frames = dh.fkine_batch_all(model, Q)
    assert tools.shape == (N, 4, 4)
    assert frames.shape == (N, model.n, 4, 4)
    rows = range(N) if N <= 200 else rng.choice(N, 300, replace=False)
    for k in rows:
        np.testing.assert_allclose(tools[k], dh.fkine_tool(model, Q[k]), rtol=0, atol=1e-13)
        np.testing.assert_allclose(frames[k], dh.fkine(model, Q[k]), rtol=0, atol=1e-13)


@needs_pykdl
def test_batch_on_youbot_matches_pykdl():
    rng = np.random.default_rng(52)
    arm = KdlArm(YOUBOT_5D)
    Q = rng.uniform(YOUBOT_5D.lower, YOUBOT_5D.upper, (5000, 5))
    tools = dh.fkine_batch(YOUBOT_5D, Q)
    frames = dh.fkine_batch_all(YOUBOT_5D, Q)
    for k in rng.choice(len(Q), 100, replace=False):
        ref_frames, ref_tool = arm.frames(Q[k])
        np.testing.assert_allclose(tools[k], ref_tool, rtol=0, atol=1e-12)
        np.testing.assert_allclose(frames[k], ref_frames, rtol=0, atol=1e-12)


def test_batch_does_not_modify_input_and_accepts_lists():
    rng = np.random.default_rng(53)
    Q = rng.uniform(-3, 3, (10, 5))
    Q_copy = Q.copy()
    out = dh.fkine_batch(YOUBOT_5B, Q)
    np.testing.assert_array_equal(Q, Q_copy)
    np.testing.assert_array_equal(dh.fkine_batch(YOUBOT_5B, Q.tolist()), out)
    # a non-contiguous view gives the same result
    wide = np.zeros((10, 10))
    wide[:, ::2] = Q
    np.testing.assert_array_equal(dh.fkine_batch(YOUBOT_5B, wide[:, ::2]), out)


# ------------------------------------------------------------------------------------------
# validation of joint readings
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("q", [[0.0] * 4, [0.0] * 6, np.zeros((5, 1)), np.zeros((1, 5)), 0.0, []])
def test_wrong_length_q_is_rejected(q):
    with pytest.raises(ValueError, match=r"expected 5 values .* got shape"):
        dh.fkine(YOUBOT_5D, q)
    with pytest.raises(ValueError, match=r"expected 5 values"):
        dh.check_joint_positions(YOUBOT_5D, q)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("index", range(5))
def test_non_finite_q_is_rejected(bad, index):
    q = np.zeros(5)
    q[index] = bad
    name = YOUBOT_5D.joint_names[index]
    with pytest.raises(ValueError, match=f"must be finite: {name} = "):
        dh.fkine(YOUBOT_5D, q)
    with pytest.raises(ValueError, match=f"must be finite: {name}"):
        dh.fkine_tool(YOUBOT_5D, list(q))
    with pytest.raises(ValueError, match=f"must be finite: {name} = "):
        dh.fkine_poses(YOUBOT_5D, tuple(q.tolist()))      # a JointState's tuple of floats
    with pytest.raises(ValueError, match="must be finite"):
        dh.joint_variables(YOUBOT_5D, q)


def test_huge_but_finite_q_is_accepted():
    q = np.array([1e300, -1e300, 1.7e308, 0.0, 0.0])
    np.testing.assert_array_equal(dh.check_joint_positions(YOUBOT_5B, q), q)


@pytest.mark.parametrize("q", [["a", 0, 0, 0, 0], "01234", np.array([1j, 0, 0, 0, 0]), [{}, 0, 0, 0, 0]])
def test_non_numeric_q_is_rejected(q):
    with pytest.raises(ValueError, match="must be real numbers"):
        dh.fkine(YOUBOT_5D, q)


def test_none_in_q_is_rejected():
    # numpy turns None into NaN, which the finiteness check then names
    with pytest.raises(ValueError, match="must be finite: arm_joint_2 = nan"):
        dh.fkine(YOUBOT_5D, [0.0, None, 0.0, 0.0, 0.0])


def test_check_joint_positions_returns_float_array():
    out = dh.check_joint_positions(YOUBOT_5D, [1, 2, 3, 4, 5])
    assert out.dtype == np.float64 and out.shape == (5,)
    np.testing.assert_array_equal(out, [1.0, 2.0, 3.0, 4.0, 5.0])


@pytest.mark.parametrize("Q", [np.zeros(5), np.zeros((3, 4)), np.zeros((3, 6)), np.zeros((2, 3, 5))])
def test_batch_wrong_shape_is_rejected(Q):
    with pytest.raises(ValueError, match=r"expected an \(N, 5\) array"):
        dh.fkine_batch(YOUBOT_5D, Q)
    with pytest.raises(ValueError, match=r"expected an \(N, 5\) array"):
        dh.fkine_batch_all(YOUBOT_5D, Q)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_batch_non_finite_is_rejected(bad):
    Q = np.zeros((9, 5))
    Q[6, 3] = bad
    with pytest.raises(ValueError, match="row 6, arm_joint_4"):
        dh.fkine_batch(YOUBOT_5D, Q)
    with pytest.raises(ValueError, match="row 6, arm_joint_4"):
        dh.check_joint_batch(YOUBOT_5D, Q)


# ------------------------------------------------------------------------------------------
# validation of model definitions
# ------------------------------------------------------------------------------------------
def valid_kwargs(n=3):
    return dict(name="m", joint_names=tuple(f"j{i}" for i in range(n)), a=[0.1] * n, alpha=[0.2] * n,
                d=[0.3] * n, theta=[0.0] * n)


def test_minimal_model_defaults():
    m = dh.DHModel(**valid_kwargs())
    np.testing.assert_array_equal(m.polarity, [1, 1, 1])
    np.testing.assert_array_equal(m.offset, [0, 0, 0])
    np.testing.assert_array_equal(m.base, np.eye(4))
    np.testing.assert_array_equal(m.tool, np.eye(4))
    np.testing.assert_array_equal(m.lower, [-np.inf] * 3)
    np.testing.assert_array_equal(m.upper, [np.inf] * 3)
    assert m.n == 3 and m.joint_names == ("j0", "j1", "j2") and m.source == ""


@pytest.mark.parametrize("change, match", [
    (dict(alpha=[0.1, 0.2]), r"'alpha': expected 3 values \(one per joint\)"),
    (dict(a=[[0.1, 0.2, 0.3]]), r"'a': expected 3 values"),
    (dict(d=[0.1, math.nan, 0.3]), r"'d': entry 1 is nan"),
    (dict(theta=[0.1, 0.2, math.inf]), r"'theta': entry 2 is inf"),
    (dict(offset=[0.0, -math.inf, 0.0]), r"'offset': entry 1 is -inf"),
    (dict(a=["x", 0.1, 0.2]), r"'a': expected numbers"),
    (dict(d="0.1 0.2 0.3"), r"'d': expected numbers"),
    (dict(polarity=[1.0, 0.5, -1.0]), r"'polarity': entry 1 is 0.5"),
    (dict(polarity=[1.0, 1.0, 0.0]), r"'polarity': entry 2 is 0.0"),
    (dict(polarity=[1.0, 1.0]), r"'polarity': expected 3 values"),
    (dict(lower=[0.0, 1.0, 0.0], upper=[1.0, 0.5, 1.0]), r"joint 'j1' has lower 1.0 > upper 0.5"),
    (dict(lower=[0.0, math.nan, 0.0]), r"'lower': entry 1 is nan; NaN is not allowed"),
    (dict(upper=[1.0] * 4), r"'upper': expected 3 values"),
    (dict(joint_names=("j0", "j1", "j0")), r"'joint_names': names must be unique"),
    (dict(joint_names=()), r"'joint_names': a model needs at least one joint"),
    (dict(joint_names=("j0", "", "j2")), r"'joint_names': every name must be a non-empty string"),
    (dict(joint_names=("j0", 1, "j2")), r"'joint_names': every name must be a non-empty string"),
    (dict(joint_names="j0j1j2"), r"'joint_names': expected a sequence of names"),
    (dict(name=""), r"'name': expected a non-empty string"),
    (dict(name=None), r"'name': expected a non-empty string"),
    (dict(source=3), r"'source': expected a string"),
])
def test_bad_model_definitions_are_rejected(change, match):
    kwargs = valid_kwargs()
    kwargs.update(change)
    with pytest.raises(ValueError, match=match):
        dh.DHModel(**kwargs)


def _scaled():
    T = np.eye(4)
    T[:3, :3] *= 1.001
    return T


def _reflection():
    T = np.eye(4)
    T[2, 2] = -1.0
    return T


def _bad_bottom():
    T = np.eye(4)
    T[3, 0] = 0.1
    return T


def _nan_transform():
    T = np.eye(4)
    T[0, 3] = math.nan
    return T


@pytest.mark.parametrize("key", ["base", "tool"])
@pytest.mark.parametrize("value, match", [
    (_scaled(), "not orthonormal"),
    (_reflection(), "det -1"),
    (_bad_bottom(), r"bottom row must be \(0, 0, 0, 1\)"),
    (_nan_transform(), "entries must be finite"),
    (np.eye(3), r"expected a 4x4 homogeneous transform, got shape \(3, 3\)"),
    ("identity", "expected numbers"),
])
def test_non_rigid_base_and_tool_are_rejected(key, value, match):
    kwargs = valid_kwargs()
    kwargs[key] = value
    with pytest.raises(ValueError, match=f"'{key}': .*{match}"):
        dh.DHModel(**kwargs)


def test_rigid_base_within_tolerance_is_accepted():
    rng = np.random.default_rng(61)
    T = random_rigid(rng)
    kwargs = valid_kwargs()
    kwargs["base"] = T + 1e-12 * np.vstack([rng.normal(size=(3, 4)), np.zeros((1, 4))])
    m = dh.DHModel(**kwargs)
    np.testing.assert_allclose(m.base, T, atol=1e-11)


def test_model_is_immutable_and_owns_its_arrays():
    a = np.array([0.1, 0.2, 0.3])
    kwargs = valid_kwargs()
    kwargs["a"] = a
    m = dh.DHModel(**kwargs)
    a[0] = 5.0                                    # the caller's array is copied
    assert m.a[0] == 0.1
    with pytest.raises(ValueError, match="read-only"):
        m.a[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        m.base[0, 3] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.name = "other"


# ------------------------------------------------------------------------------------------
# YAML I/O
# ------------------------------------------------------------------------------------------
def assert_models_equal(m1, m2):
    assert m1.name == m2.name and m1.source == m2.source and m1.joint_names == m2.joint_names
    for key in ("a", "alpha", "d", "theta", "polarity", "offset", "lower", "upper", "base", "tool"):
        np.testing.assert_array_equal(getattr(m1, key), getattr(m2, key), err_msg=key)


@pytest.mark.parametrize("which", ["random", "5b", "5d"])
def test_yaml_round_trip(tmp_path, which):
    rng = np.random.default_rng(71)
    if which == "random":
        model = random_model(rng, n=6)
        model = dataclasses.replace(model, lower=np.r_[-np.inf, model.lower[1:]],
                                    upper=np.r_[model.upper[:-1], np.inf])
    else:
        model = {"5b": YOUBOT_5B, "5d": YOUBOT_5D}[which]
    path = tmp_path / "model.yaml"
    dh.save_model(model, path)
    loaded = dh.load_model(path)
    assert_models_equal(model, loaded)                       # exact: floats written in full precision
    q = rng.uniform(-3, 3, model.n)
    np.testing.assert_array_equal(dh.fkine(loaded, q), dh.fkine(model, q))
    # the file is plain YAML with the documented keys
    data = yaml.safe_load(path.read_text())
    assert list(data) == ["name", "source", "joint_names", "a", "alpha", "d", "theta", "polarity",
                          "offset", "lower", "upper", "base", "tool"]
    assert_models_equal(dh.model_from_dict(dh.model_to_dict(model)), model)


def test_model_from_dict_without_base_and_tool():
    data = dh.model_to_dict(YOUBOT_5D)
    del data["base"], data["tool"]
    m = dh.model_from_dict(data)
    np.testing.assert_array_equal(m.base, np.eye(4))
    np.testing.assert_array_equal(m.tool, np.eye(4))


def _dict_with(**change):
    data = dh.model_to_dict(YOUBOT_5D)
    for k, v in change.items():
        if v is _DELETE:
            del data[k]
        else:
            data[k] = v
    return data


_DELETE = object()


@pytest.mark.parametrize("data, match", [
    (_dict_with(alpha=_DELETE), r"missing key\(s\): 'alpha'"),
    (_dict_with(source=_DELETE, lower=_DELETE), r"missing key\(s\): 'source', 'lower'"),
    (_dict_with(offsets=[0.0] * 5), r"unknown key\(s\): 'offsets'"),
    (_dict_with(d=[0.1, 0.2]), r"'d': expected 5 values"),
    (_dict_with(a=[0.0, "x", 0, 0, 0]), r"'a': expected numbers"),
    (_dict_with(theta=0.0), r"'theta': expected a list of 5 numbers"),
    (_dict_with(polarity=[1, 1, 1, 1, 2]), r"'polarity': entry 4 is 2.0"),
    (_dict_with(joint_names="arm_joint_1"), r"'joint_names': expected a list of names"),
    (_dict_with(base=[[1, 0, 0], [0, 1, 0], [0, 0, 1]]), r"'base': expected a 4x4"),
    (_dict_with(tool=[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), r"'tool': rotation part"),
    (_dict_with(lower=[0, 0, 0, 5, 0]), r"joint 'arm_joint_4' has lower 5.0 > upper"),
    ([1, 2, 3], r"must be a mapping, got list"),
    (None, r"must be a mapping, got NoneType"),
])
def test_bad_yaml_dicts_are_rejected(data, match):
    with pytest.raises(ValueError, match=match):
        dh.model_from_dict(data)


def test_load_model_reports_path_and_problem(tmp_path):
    bad_syntax = tmp_path / "syntax.yaml"
    bad_syntax.write_text("name: [unclosed\n")
    with pytest.raises(ValueError, match=r"syntax\.yaml: not valid YAML"):
        dh.load_model(bad_syntax)
    not_mapping = tmp_path / "list.yaml"
    not_mapping.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match=r"list\.yaml: a DH model description must be a mapping"):
        dh.load_model(not_mapping)
    missing = tmp_path / "missing.yaml"
    data = dh.model_to_dict(YOUBOT_5B)
    del data["d"]
    missing.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=r"missing\.yaml: .*missing key\(s\): 'd'"):
        dh.load_model(missing)
    with pytest.raises(FileNotFoundError):
        dh.load_model(tmp_path / "nope.yaml")
