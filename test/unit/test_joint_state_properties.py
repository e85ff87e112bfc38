"""Property tests (hypothesis) of the joint-state -> tf frames path, no ROS master needed.

For both youBot models (5b, 5d):

* ``cw1.dh``: ``check_joint_positions`` accepts exactly the n-vectors of finite numbers and raises
  ValueError naming the problem otherwise; ``fkine`` of any finite reading vector is finite and
  rigid, keeps the DH invariants of every link (origin distance sqrt(a^2 + d^2), twist cos(alpha))
  and equals an independent PyKDL chain of the DH table (``PyKDL.Frame.DH``).
* ``cw1_ros.fkine.FkineBroadcaster.compute``: for any sensor_msgs/JointState (any names, duplicates,
  unknown joints, any number of positions, NaN/inf/huge/subnormal values, any stamp that can be
  sent) and any sequence of them through one broadcaster, the result is either exactly the n
  right transforms (finite, unit quaternions, the right frame ids and stamp, equal to PyKDL) or a
  Skip whose kind is one of the reasons that really apply; never an exception.  A zero stamp is
  replaced by the clock, and with a zero clock the message is skipped; a message with the stamp
  of the previous broadcast is skipped (tf2 drops repeated stamps); ``backward_jump`` is set
  exactly when the stamp of a used message is earlier than the previous used one.

Negative stamps are not generated: ROS 1 time is unsigned on the wire (rospy.Time(-1) raises
TypeError and a message holding secs = -1 cannot be serialised); a test shows both.

Tolerances: the readings are turned into angles theta = polarity * q + offset + theta0 in floating
point by both implementations, with different roundings; the comparison with PyKDL allows
16 ulp of the largest angle on top of 1e-11, and is only made while that bound is below 1e-6 m
(|theta| below about 1e9 rad).  Larger finite readings are still checked for finiteness, rigidity
and the link invariants, which do not depend on the rounding of the angles.
"""

import copy
import io
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

PyKDL = pytest.importorskip("PyKDL")
rospy = pytest.importorskip("rospy")
import genpy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from cw1.dh import check_joint_positions, fkine  # noqa: E402
from cw1.models import MODELS  # noqa: E402
from cw1_ros import fkine as fk  # noqa: E402
from cw1_ros.fkine import SKIP_KINDS, FkineBroadcaster, Skip  # noqa: E402

SETTINGS = settings(max_examples=300, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
MODEL_NAMES = sorted(MODELS)
CLOCK_TIME = rospy.Time(1_700_000_000, 123_456_789)
TIME_MAX = (2 ** 32 - 1, 999_999_999)
KDL_COMPARE_LIMIT = 1e-6            # metres: beyond this rounding bound only invariants are checked

# --------------------------------------------------------------------------- independent FK


def kdl_frames(model, q):
    """base -> frame i (i = 1..n) as (n, 4, 4), from PyKDL.Frame.DH of the model's table."""
    base = PyKDL.Frame(PyKDL.Rotation(*model.base[:3, :3].ravel().tolist()),
                       PyKDL.Vector(*model.base[:3, 3].tolist()))
    out = []
    f = base
    for i in range(model.n):
        theta = float(model.polarity[i]) * float(q[i]) + float(model.offset[i]) + float(model.theta[i])
        f = f * PyKDL.Frame.DH(float(model.a[i]), float(model.alpha[i]), float(model.d[i]), theta)
        T = np.eye(4)
        for r in range(3):
            for c in range(3):
                T[r, c] = f.M[r, c]
            T[r, 3] = f.p[r]
        out.append(T)
    return np.array(out)


def angle_tolerance(model, q):
    """Position/rotation tolerance of a comparison between two roundings of the joint angles."""
    largest = float(np.abs(np.asarray(q, dtype=float)).max())
    if largest > 1e300:                 # the angles themselves may round to +-inf
        return math.inf
    largest += float(np.abs(model.offset).max() + np.abs(model.theta).max()) + math.pi
    return 1e-11 + 16.0 * float(np.spacing(largest))


def quat_matrix(x, y, z, w):
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def assert_rigid_chain(model, T):
    """Finite, rigid, and the invariants of each DH link hold (independent of the angles)."""
    assert T.shape == (model.n, 4, 4)
    assert np.isfinite(T).all()
    for i in range(model.n):
        R = T[i, :3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), rtol=0, atol=1e-12)
        assert np.linalg.det(R) > 0
        np.testing.assert_array_equal(T[i, 3], [0, 0, 0, 1])
    prev = model.base
    for i in range(model.n):
        dist = np.linalg.norm(T[i, :3, 3] - prev[:3, 3])
        assert dist == pytest.approx(math.hypot(model.a[i], model.d[i]), abs=1e-12)
        # alpha_i is the angle from z_{i-1} to z_i
        assert prev[:3, 2] @ T[i, :3, 2] == pytest.approx(math.cos(model.alpha[i]), abs=1e-12)
        prev = T[i]


def assert_matches_kdl(model, q, T):
    tol = angle_tolerance(model, q)
    if not tol <= KDL_COMPARE_LIMIT:
        return
    np.testing.assert_allclose(T, kdl_frames(model, q), rtol=0, atol=tol)


# --------------------------------------------------------------------------- strategies

ANY_FLOAT = st.one_of(
    st.floats(-2 * math.pi, 2 * math.pi),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1e-310, 1e6, -1e6, 1e12, -1e300,
                     1.7976931348623157e308, math.nan, math.inf, -math.inf]),
)
FINITE_FLOAT = st.one_of(
    st.floats(-2 * math.pi, 2 * math.pi),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, -0.0, 5e-324, 1e6, -1e6, 1e9, 1e12, -1e300, 1.7976931348623157e308]),
)
EXTRA_NAMES = ["gripper_finger_joint_l", "gripper_finger_joint_r", "arm_joint_0", "arm_joint_6",
               "ARM_JOINT_1", "arm_joint_1 ", "", "base_joint", "\u00e9paule"]


def names_strategy(model):
    return st.lists(st.sampled_from(list(model.joint_names) + EXTRA_NAMES), max_size=9)


STAMP = st.one_of(
    st.just((0, 0)),
    st.just(TIME_MAX),
    st.tuples(st.integers(0, 2 ** 32 - 1), st.integers(0, 999_999_999)),
    st.tuples(st.integers(1_699_999_990, 1_700_000_010), st.integers(0, 999_999_999)),
)


@st.composite
def joint_states(draw, model):
    """Any JointState that can be sent: names, positions (length near the names'), stamp."""
    names = draw(names_strategy(model))
    if draw(st.integers(0, 9)) < 6:       # mostly every arm joint present, in any order
        names = list(model.joint_names) + names
        names = draw(st.permutations(names))
    n_pos = draw(st.one_of(st.just(len(names)), st.integers(0, len(names) + 2)))
    positions = draw(st.lists(st.one_of(FINITE_FLOAT, ANY_FLOAT), min_size=n_pos, max_size=n_pos))
    secs, nsecs = draw(STAMP)
    msg = JointState()
    msg.header.stamp = rospy.Time(secs, nsecs)
    msg.name = list(names)
    msg.position = tuple(positions)
    msg.velocity = tuple(draw(st.lists(ANY_FLOAT, max_size=3)))   # never used by the node
    return msg


# --------------------------------------------------------------------------- the oracle

def applicable_reasons(model, msg, allow_unnamed, clock_zero, last_stamp):
    """(set of Skip kinds that truly apply, joint readings in model order or None).

    last_stamp: the stamp of the previous broadcast (None if none yet).
    """
    names, positions = list(msg.name), list(msg.position)
    n = model.n
    reasons = set()
    q = None
    if not names and not positions:
        return {fk.EMPTY}, None
    if not names:
        if not allow_unnamed:
            return {fk.UNNAMED}, None
        if len(positions) != n:
            return {fk.LENGTH}, None
        q = positions
    else:
        if len(positions) != len(names):
            reasons.add(fk.LENGTH)
        if len(set(names)) != len(names):
            reasons.add(fk.DUPLICATE)
        if any(j not in names for j in model.joint_names):
            reasons.add(fk.MISSING)
        if reasons:
            return reasons, None
        q = [positions[names.index(j)] for j in model.joint_names]
    if not all(math.isfinite(v) for v in q):
        reasons.add(fk.INVALID)
    stamp = msg.header.stamp
    if stamp.is_zero():
        if clock_zero:
            reasons.add(fk.NO_TIME)
        stamp = CLOCK_TIME
    if stamp == last_stamp:
        reasons.add(fk.REPEATED)
    return reasons, q


def check_result(model, msg, result, allow_unnamed, clock_zero, last_stamp=None):
    """Assert the compute() result is right for msg; returns the stamp used or None."""
    transforms, skip = result
    reasons, q = applicable_reasons(model, msg, allow_unnamed, clock_zero, last_stamp)
    if reasons:
        assert transforms is None
        assert isinstance(skip, Skip) and skip.kind in SKIP_KINDS
        assert skip.kind in reasons, (skip, reasons)
        assert isinstance(skip.detail, str) and skip.detail
        return None
    assert skip is None, skip
    assert len(transforms) == model.n
    expected_stamp = CLOCK_TIME if msg.header.stamp.is_zero() else msg.header.stamp
    T = np.empty((model.n, 4, 4))
    for i, t in enumerate(transforms):
        assert t.header.frame_id == "base_link"
        assert t.child_frame_id == f"A{i + 1}"
        assert t.header.stamp == expected_stamp
        p, r = t.transform.translation, t.transform.rotation
        values = [p.x, p.y, p.z, r.x, r.y, r.z, r.w]
        assert all(math.isfinite(v) for v in values), values
        assert math.hypot(r.x, r.y, r.z, r.w) == pytest.approx(1.0, abs=1e-12)
        T[i] = np.eye(4)
        T[i, :3, :3] = quat_matrix(r.x, r.y, r.z, r.w)
        T[i, :3, 3] = (p.x, p.y, p.z)
    assert_rigid_chain(model, T)
    assert_matches_kdl(model, q, T)
    return expected_stamp


def make_broadcaster(model, allow_unnamed=False, clock_zero=False):
    clock = (lambda: rospy.Time(0, 0)) if clock_zero else (lambda: CLOCK_TIME)
    return FkineBroadcaster(model, allow_unnamed=allow_unnamed, clock=clock)


# --------------------------------------------------------------------------- cw1.dh


@pytest.mark.parametrize("name", MODEL_NAMES)
@SETTINGS
@given(data=st.data())
def test_check_joint_positions_accepts_exactly_finite_n_vectors(name, data):
    model = MODELS[name]
    q = data.draw(st.lists(ANY_FLOAT, min_size=0, max_size=model.n + 2), label="q")
    if len(q) != model.n:
        with pytest.raises(ValueError, match=r"joint positions: expected 5 "):
            check_joint_positions(model, q)
    elif not all(math.isfinite(v) for v in q):
        with pytest.raises(ValueError, match=r"must be finite"):
            check_joint_positions(model, q)
    else:
        out = check_joint_positions(model, q)
        assert out.dtype == np.float64 and out.shape == (model.n,)
        np.testing.assert_array_equal(out, q)


@pytest.mark.parametrize("name", MODEL_NAMES)
@SETTINGS
@given(data=st.data())
def test_fkine_of_finite_readings_is_right(name, data):
    model = MODELS[name]
    q = data.draw(st.lists(FINITE_FLOAT, min_size=model.n, max_size=model.n), label="q")
    T = fkine(model, q)
    assert_rigid_chain(model, T)
    assert_matches_kdl(model, q, T)


@pytest.mark.parametrize("name", MODEL_NAMES)
@pytest.mark.parametrize("value", [1e6, -1e6, 1e9, 1e12, 1e16, 1e300, -1.7976931348623157e308])
def test_fkine_of_huge_readings_is_rigid(name, value):
    """Huge but finite readings (a sensor fault) must still give rigid, finite frames."""
    model = MODELS[name]
    q = [value, -value, value / 3, value, -value / 7]
    T = fkine(model, q)
    assert_rigid_chain(model, T)
    assert_matches_kdl(model, q, T)


# --------------------------------------------------------------------------- FkineBroadcaster


@pytest.mark.parametrize("name", MODEL_NAMES)
@pytest.mark.parametrize("allow_unnamed", [False, True])
@SETTINGS
@given(data=st.data())
def test_compute_frames_or_a_true_reason(name, allow_unnamed, data):
    """A sequence of arbitrary messages through one broadcaster (its name cache included)."""
    model = MODELS[name]
    bc = make_broadcaster(model, allow_unnamed=allow_unnamed)
    msgs = data.draw(st.lists(joint_states(model), min_size=1, max_size=8), label="messages")
    if allow_unnamed:
        # also positions without names, taken in joint_names order
        extra = data.draw(st.lists(st.lists(ANY_FLOAT, max_size=model.n + 1), max_size=3))
        for values in extra:
            m = JointState()
            m.header.stamp = CLOCK_TIME
            m.position = tuple(values)
            msgs.append(m)
    for prev, msg in zip(msgs, msgs[1:]):
        if data.draw(st.integers(0, 3), label="repeat the previous stamp") == 0:
            msg.header.stamp = copy.deepcopy(prev.header.stamp)
    last = None
    for msg in msgs:
        sent = copy.deepcopy(msg)
        result = bc.compute(msg)
        stamp = check_result(model, msg, result, allow_unnamed, clock_zero=False, last_stamp=last)
        assert msg == sent, "compute() modified the message"
        if stamp is not None:
            assert (bc.backward_jump is not None) == (last is not None and stamp < last)
            if bc.backward_jump is not None:
                assert bc.backward_jump == (last, stamp)
            last = stamp
        else:
            assert bc.backward_jump is None


@pytest.mark.parametrize("name", MODEL_NAMES)
@SETTINGS
@given(data=st.data())
def test_zero_stamp_without_clock_is_skipped(name, data):
    model = MODELS[name]
    bc = make_broadcaster(model, clock_zero=True)
    msg = data.draw(joint_states(model))
    msg.header.stamp = rospy.Time(0, 0)
    check_result(model, msg, bc.compute(msg), allow_unnamed=False, clock_zero=True)


@pytest.mark.parametrize("name", MODEL_NAMES)
@SETTINGS
@given(q=st.lists(FINITE_FLOAT, min_size=5, max_size=5),
       extra=st.lists(ANY_FLOAT, min_size=2, max_size=2), order=st.randoms(use_true_random=False))
def test_valid_messages_with_junk_in_other_joints(name, q, extra, order):
    """Arm joints finite, gripper joints anything (NaN included): always the right frames."""
    model = MODELS[name]
    bc = make_broadcaster(model)
    pairs = list(zip(model.joint_names, q)) + list(zip(EXTRA_NAMES[:2], extra))
    order.shuffle(pairs)
    msg = JointState()
    msg.header.stamp = rospy.Time(1_700_000_000, 1)
    msg.name = [p[0] for p in pairs]
    msg.position = tuple(p[1] for p in pairs)
    transforms, skip = bc.compute(msg)
    assert skip is None
    check_result(model, msg, (transforms, skip), allow_unnamed=False, clock_zero=False)


def test_negative_stamps_cannot_be_sent():
    """ROS 1 time is unsigned on the wire: a negative stamp never reaches a node.

    Checked by exception type (genpy's API), not by wording: the text comes from Python's struct
    module and differs between Python versions."""
    with pytest.raises(TypeError):
        rospy.Time(-1, 0)
    rospy.Time(0, 0)                # the same call with a valid value works
    for field in ("secs", "nsecs"):
        msg = JointState()
        setattr(msg.header.stamp, field, -1)
        with pytest.raises(genpy.SerializationError):
            msg.serialize(io.BytesIO())
        setattr(msg.header.stamp, field, 0)
        msg.serialize(io.BytesIO())     # the same message with the field at 0 can be sent
    msg.header.stamp = rospy.Time(*TIME_MAX)
    msg.serialize(io.BytesIO())     # the largest stamp can be sent
