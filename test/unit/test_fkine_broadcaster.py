"""FkineBroadcaster.compute (cw1_ros.fkine) without a ROS master.

Reference: the DH product written here with numpy from the model's table, and
scipy's Rotation for the quaternions.  Needs the genpy message classes
(Debian's python3-sensor-msgs / geometry-msgs) and cw1_ros on the path
(source env.sh, or src/ on PYTHONPATH).
"""
import copy
import math

import numpy as np
import pytest

rospy = pytest.importorskip("rospy")
from scipy_ref import Rotation, rotation_as_matrix  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from cw1.dh import DHModel  # noqa: E402
from cw1.models import YOUBOT_5B, YOUBOT_5D  # noqa: E402
from cw1_ros.fkine import SKIP_KINDS, FkineBroadcaster  # noqa: E402

ARM = list(YOUBOT_5B.joint_names)
GRIPPER = ["gripper_finger_joint_l", "gripper_finger_joint_r"]


def reference_frames(model, q):
    """base -> frame i, i = 1..n, by the explicit DH product."""
    T = model.base.copy()
    out = []
    for i in range(len(q)):
        th = model.polarity[i] * q[i] + model.offset[i] + model.theta[i]
        ct, st = math.cos(th), math.sin(th)
        ca, sa = math.cos(model.alpha[i]), math.sin(model.alpha[i])
        A = np.array([[ct, -st * ca, st * sa, model.a[i] * ct],
                      [st, ct * ca, -ct * sa, model.a[i] * st],
                      [0.0, sa, ca, model.d[i]],
                      [0.0, 0.0, 0.0, 1.0]])
        T = T @ A
        out.append(T)
    return out


def msg(names, positions, stamp=100.0):
    m = JointState()
    m.header.stamp = rospy.Time.from_sec(stamp)
    m.name = list(names)
    m.position = list(positions)
    return m


@pytest.fixture
def node():
    return FkineBroadcaster(YOUBOT_5B, clock=lambda: rospy.Time.from_sec(5.0))


@pytest.mark.parametrize("model", [YOUBOT_5B, YOUBOT_5D], ids=["5b", "5d"])
def test_transforms_match_reference(model):
    node = FkineBroadcaster(model, clock=lambda: rospy.Time(1))
    rng = np.random.default_rng(11)
    for k in range(50):
        q = rng.uniform(-4, 4, 5)
        order = rng.permutation(7)
        names = (ARM + GRIPPER)
        values = list(q) + [0.01, 0.02]
        tr, skip = node.compute(msg([names[i] for i in order], [values[i] for i in order], 10.0 + k))
        assert skip is None
        assert [t.child_frame_id for t in tr] == ["A1", "A2", "A3", "A4", "A5"]
        for t, R in zip(tr, reference_frames(model, q)):
            assert t.header.frame_id == "base_link"
            assert t.header.stamp == rospy.Time.from_sec(10.0 + k)
            p, r = t.transform.translation, t.transform.rotation
            np.testing.assert_allclose([p.x, p.y, p.z], R[:3, 3], atol=1e-12)
            np.testing.assert_allclose(rotation_as_matrix(Rotation.from_quat([r.x, r.y, r.z, r.w])), R[:3, :3],
                                       atol=1e-12)
            assert r.w >= 0.0


def test_returned_list_is_reused(node):
    first, _ = node.compute(msg(ARM, [0.0] * 5, 1.0))
    kept = copy.deepcopy(first)
    second, _ = node.compute(msg(ARM, [0.5] * 5, 2.0))
    assert second is first
    assert kept[4].transform.translation.z == pytest.approx(0.655, abs=1e-12)
    assert second[4].header.stamp == rospy.Time.from_sec(2.0)


@pytest.mark.parametrize("names, positions, kind", [
    ([], [], "empty"),
    ([], [0.0] * 5, "no names"),
    (ARM, [0.0] * 4, "length mismatch"),
    (ARM, [0.0] * 6, "length mismatch"),
    (ARM, [], "length mismatch"),
    (ARM + ["arm_joint_1"], [0.0] * 6, "duplicate names"),
    (ARM + GRIPPER + GRIPPER[:1], [0.0] * 8, "duplicate names"),
    (ARM[:4], [0.0] * 4, "missing joints"),
    (GRIPPER, [0.0] * 2, "missing joints"),
    (ARM, [0.0, math.nan, 0.0, 0.0, 0.0], "invalid position"),
    (ARM, [0.0, 0.0, math.inf, 0.0, 0.0], "invalid position"),
    (ARM, [0.0, 0.0, 0.0, 0.0, -math.inf], "invalid position"),
])
def test_bad_messages_are_skipped(node, names, positions, kind):
    tr, skip = node.compute(msg(names, positions))
    assert tr is None
    assert skip.kind == kind and kind in SKIP_KINDS
    assert skip.detail
    # the next good message still works
    tr, skip = node.compute(msg(ARM, [0.0] * 5, 200.0))
    assert skip is None and len(tr) == 5


def test_non_arm_values_are_ignored(node):
    tr, skip = node.compute(msg(ARM + GRIPPER, [0.0] * 5 + [math.nan, math.inf]))
    assert skip is None
    assert tr[4].transform.translation.z == pytest.approx(0.655, abs=1e-12)


def test_name_cache_follows_the_name_list(node):
    q = [0.1, 0.2, 0.3, 0.4, 0.5]
    a, _ = node.compute(msg(ARM, q, 1.0))
    za = [t.transform.translation.z for t in a]
    b, _ = node.compute(msg(ARM[::-1], q[::-1], 2.0))
    assert [t.transform.translation.z for t in b] == pytest.approx(za, abs=1e-15)
    _, skip = node.compute(msg(ARM[:4], q[:4], 3.0))
    assert skip.kind == "missing joints"
    c, skip = node.compute(msg(ARM, q, 4.0))
    assert skip is None and [t.transform.translation.z for t in c] == pytest.approx(za, abs=1e-15)


def test_unnamed_positions_when_allowed():
    node = FkineBroadcaster(YOUBOT_5B, allow_unnamed=True, clock=lambda: rospy.Time(1))
    tr, skip = node.compute(msg([], [0.0] * 5))
    assert skip is None and tr[4].transform.translation.z == pytest.approx(0.655, abs=1e-12)
    _, skip = node.compute(msg([], [0.0] * 7, 101.0))
    assert skip.kind == "length mismatch"


def test_zero_stamp_uses_the_clock(node):
    tr, skip = node.compute(msg(ARM, [0.0] * 5, 0.0))
    assert skip is None and tr[0].header.stamp == rospy.Time.from_sec(5.0)


def test_zero_stamp_without_time_is_skipped():
    node = FkineBroadcaster(YOUBOT_5B, clock=lambda: rospy.Time(0))
    tr, skip = node.compute(msg(ARM, [0.0] * 5, 0.0))
    assert tr is None and skip.kind == "no time"


def test_repeated_and_backward_stamps(node):
    node.compute(msg(ARM, [0.0] * 5, 10.0))
    assert node.backward_jump is None
    _, skip = node.compute(msg(ARM, [0.1] * 5, 10.0))
    assert skip.kind == "repeated stamp"
    tr, skip = node.compute(msg(ARM, [0.1] * 5, 4.0))
    assert skip is None and tr[0].header.stamp == rospy.Time.from_sec(4.0)
    assert node.backward_jump == (rospy.Time.from_sec(10.0), rospy.Time.from_sec(4.0))
    node.compute(msg(ARM, [0.1] * 5, 5.0))
    assert node.backward_jump is None


def test_custom_names_and_frames():
    node = FkineBroadcaster(YOUBOT_5B, joint_names=["j1", "j2", "j3", "j4", "j5"],
                            base_frame="arm_base", frame_prefix="dh_", clock=lambda: rospy.Time(1))
    tr, skip = node.compute(msg(["j5", "j4", "j3", "j2", "j1"], [0.0] * 5))
    assert skip is None
    assert [(t.header.frame_id, t.child_frame_id) for t in tr] == [("arm_base", f"dh_{i}") for i in range(1, 6)]
    _, skip = node.compute(msg(ARM, [0.0] * 5, 101.0))
    assert skip.kind == "missing joints"


def test_one_joint_model():
    model = DHModel(name="one", joint_names=("j",), a=[0.5], alpha=[0.0], d=[0.0], theta=[0.0])
    node = FkineBroadcaster(model, clock=lambda: rospy.Time(1))
    tr, skip = node.compute(msg(["x", "j"], [7.0, math.pi / 2]))
    assert skip is None and len(tr) == 1
    p = tr[0].transform.translation
    np.testing.assert_allclose([p.x, p.y, p.z], [0.0, 0.5, 0.0], atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"joint_names": ["a", "b"]}, "name the model's 5 joints"),
    ({"joint_names": ["a", "a", "b", "c", "d"]}, "distinct"),
    ({"joint_names": "arm_joint_1"}, "list of non-empty strings"),
    ({"joint_names": ["a", "", "b", "c", "d"]}, "list of non-empty strings"),
    ({"base_frame": ""}, "base_frame must be a non-empty string"),
    ({"base_frame": "/base_link"}, "must not start with '/'"),
    ({"base_frame": "A1"}, "also one of the child frames"),
    ({"frame_prefix": "/A"}, "must not start with '/'"),
    ({"frame_prefix": 3}, "frame_prefix must be a string"),
    ({"warn_period": -1.0}, "warn_period"),
    ({"warn_period": math.nan}, "warn_period"),
])
def test_invalid_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FkineBroadcaster(YOUBOT_5B, clock=lambda: rospy.Time(1), **kwargs)
