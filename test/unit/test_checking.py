"""Tests of cw1.checking, the grading library of check_submission.py.

Answers to grade come from an independent reference (scipy's Rotation) and from hand-written
versions of the usual student mistakes; frames to grade from a standard-DH chain written in this
file (not cw1.dh) with tables typed in here.  Every mistake must fail in its own category and be
named; every right answer (also the mirrored 5b table) must pass.
"""
import math

import numpy as np
import pytest
import mpmath as mp
from scipy.spatial.transform import Rotation

from cw1 import checking as ck

PI = math.pi
REPO_XACRO = __import__("pathlib").Path(__file__).resolve().parents[2] / "urdf" / "youbot_arm.urdf.xacro"
JOINTS = ("arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5")


# ------------------------------------------------------------------------------------------
# field layouts
# ------------------------------------------------------------------------------------------
class Msg:
    """A stand-in for a genpy message: attributes only."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


@pytest.mark.parametrize("fields, role, kind, names", [
    ([("q", "geometry_msgs/Quaternion")], "quaternion", "message", ("q",)),
    ([("x", "float64"), ("y", "float64"), ("z", "float64"), ("w", "float64")], "quaternion", "scalars",
     ("x", "y", "z", "w")),
    ([("W", "float64"), ("X", "float64"), ("Y", "float64"), ("Z", "float64")], "quaternion", "scalars",
     ("X", "Y", "Z", "W")),
    ([("q", "float64[4]")], "quaternion", "array", ("q",)),
    ([("x", "std_msgs/Float64"), ("y", "std_msgs/Float64"), ("z", "std_msgs/Float64")], "zyx", "wrapped",
     ("x", "y", "z")),
    ([("yaw", "float64"), ("pitch", "float64"), ("roll", "float64")], "zyx", "scalars", ("roll", "pitch", "yaw")),
    ([("v", "geometry_msgs/Vector3"), ("ok", "bool")], "vector", "message", ("v",)),
    ([("p", "geometry_msgs/Point")], "vector", "message", ("p",)),
    ([("zyx", "float64[3]")], "zyx", "array", ("zyx",)),
    ([("R", "std_msgs/Float64MultiArray")], "matrix", "multiarray", ("R",)),
    ([("m", "float64[]")], "matrix", "array", ("m",)),
])
def test_layouts_mapped(fields, role, kind, names):
    layout = ck.map_layout(fields, role)
    assert (layout.kind, layout.names) == (kind, names)


@pytest.mark.parametrize("fields, role, seen", [
    ([("p", "geometry_msgs/Point")], "quaternion", "geometry_msgs/Point p"),
    ([("a", "geometry_msgs/Quaternion"), ("b", "geometry_msgs/Quaternion")], "quaternion", "2 candidate fields"),
    ([("x", "float64"), ("y", "float64"), ("z", "string")], "zyx", "mixed or unsupported"),
    ([("angles", "float64[4]")], "zyx", "float64[4] angles"),
    ([("q1", "float64"), ("q2", "float64"), ("q3", "float64"), ("q4", "float64")], "quaternion", "float64 q1"),
    ([], "vector", "no fields"),
])
def test_unmappable_layouts_name_the_fields(fields, role, seen):
    with pytest.raises(ck.LayoutError, match="fields seen") as err:
        ck.map_layout(fields, role, "request of pkg/srv")
    assert seen in str(err.value)
    assert "request of pkg/srv" in str(err.value)


def test_layout_fill_and_read():
    req = Msg(q=Msg(x=0.0, y=0.0, z=0.0, w=0.0))
    ck.map_layout([("q", "geometry_msgs/Quaternion")], "quaternion").fill(req, (0.1, 0.2, 0.3, 0.4))
    assert (req.q.x, req.q.y, req.q.z, req.q.w) == (0.1, 0.2, 0.3, 0.4)
    req = Msg(x=0.0, y=0.0, z=0.0, w=0.0)
    ck.map_layout([("w", "float64"), ("x", "float64"), ("y", "float64"), ("z", "float64")],
                  "quaternion").fill(req, (1, 2, 3, 4))
    assert (req.x, req.y, req.z, req.w) == (1.0, 2.0, 3.0, 4.0)
    res = Msg(x=Msg(data=1.5), y=Msg(data=-2.0), z=Msg(data=0.25))
    assert ck.map_layout([("x", "std_msgs/Float64"), ("y", "std_msgs/Float64"), ("z", "std_msgs/Float64")],
                         "zyx").read(res) == (1.5, -2.0, 0.25)
    arr = ck.map_layout([("v", "float64[]")], "vector")
    assert arr.read(Msg(v=[1, 2, 3])) == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="holds 2 numbers, expected 3"):
        arr.read(Msg(v=[1.0, 2.0]))
    req = Msg(R=Msg(data=[]))
    ck.map_layout([("R", "std_msgs/Float64MultiArray")], "matrix").fill(req, range(9))
    assert req.R.data == [float(v) for v in range(9)]


# ------------------------------------------------------------------------------------------
# Q4 cases and grading
# ------------------------------------------------------------------------------------------
CASES = ck.quaternion_cases(seed=0)


def test_cases_cover_every_category_and_are_seeded():
    assert {c.category for c in CASES} == set(ck.ROTATION_CATEGORIES)
    assert [c.value for c in ck.quaternion_cases(seed=0)] == [c.value for c in CASES]
    assert [c.value for c in ck.quaternion_cases(seed=1)] != [c.value for c in CASES]
    assert len({c.label for c in CASES}) == len(CASES)


def exact_pitch(q):
    """Z-Y-X pitch of q in 50-digit arithmetic (atan2 of sin and cos, no cancellation)."""
    mp.mp.dps = 50
    x, y, z, w = (mp.mpf(float(v)) for v in q)
    n2 = x * x + y * y + z * z + w * w
    s = 2 * (w * y - x * z) / n2
    c = mp.sqrt(((w * w + x * x - y * y - z * z) / n2) ** 2 + (2 * (x * y + w * z) / n2) ** 2)
    return float(mp.atan2(s, c))


def test_case_contents_by_scipy():
    for c in CASES:
        q = np.array(c.value)
        pitch = exact_pitch(q)
        if c.category == ck.GIMBAL:
            assert abs(abs(pitch) - PI / 2) < 1e-7
        elif c.category == ck.NEAR_GIMBAL:
            assert 5e-9 < PI / 2 - abs(pitch) < 2e-7
        elif c.category == ck.TINY:
            assert 1e-10 < Rotation.from_quat(q).magnitude() < 1e-8
        elif c.category == ck.HALF_TURN:
            assert abs(Rotation.from_quat(q).magnitude() - PI) < 1e-12
        elif c.category == ck.NEGATIVE_W:
            assert q[3] < 0
        elif c.category == ck.NON_UNIT:
            assert abs(np.linalg.norm(q) - 1.0) > 0.4
        if c.category != ck.NON_UNIT:
            assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    signs = [c for c in CASES if c.category == ck.SIGN]
    by_label = {c.label: c for c in signs}
    for c in signs:
        np.testing.assert_array_equal(np.array(by_label[c.pair].value), -np.array(c.value))


def scipy_zyx(q):
    z, y, x = Rotation.from_quat(np.array(q)).as_euler("ZYX")
    return (x, y, z)


def scipy_rotvec(q):
    return tuple(Rotation.from_quat(np.array(q)).as_rotvec())


def textbook_zyx(q):
    x, y, z, w = np.array(q) / np.linalg.norm(q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(2 * (w * y - z * x))          # raises past +-1, as in the seed report
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def acos_rotvec(q):
    x, y, z, w = np.array(q) / np.linalg.norm(q)
    theta = 2 * math.acos(w)
    if theta == 0:
        return (0.0, 0.0, 0.0)
    s = math.sqrt(1 - w * w)
    return (theta * x / s, theta * y / s, theta * z / s)


def answers(fn):
    out = []
    for c in CASES:
        try:
            out.append(tuple(float(v) for v in fn(c.value)))
        except (ValueError, ZeroDivisionError) as exc:
            out.append("service error: service cannot process request: %s" % exc)
    return out


def grade(service, fn):
    return {c.name: c for c in ck.grade_rotation_service(service, "Q4", CASES, answers(fn))}


def failing(checks):
    return {name for name, c in checks.items() if c.status == ck.FAIL}


def test_scipy_answers_pass():
    checks = grade("quat2rodrigues", scipy_rotvec)
    assert {c.status for c in checks.values()} == {ck.PASS}, {n: c.summary for n, c in checks.items()}
    # scipy's as_euler loses about 2e-7 next to gimbal lock and for 1e-9 rad: advice, not failure
    checks = grade("quat2zyx", scipy_zyx)
    assert {n for n, c in checks.items() if c.status != ck.PASS} <= {ck.NEAR_GIMBAL, ck.TINY}
    assert {c.status for c in checks.values()} <= {ck.PASS, ck.ADVICE}


def test_textbook_asin_fails_at_gimbal_lock_only():
    checks = grade("quat2zyx", textbook_zyx)
    assert ck.GIMBAL in failing(checks)
    assert failing(checks) <= {ck.GIMBAL, ck.NEAR_GIMBAL}
    assert "asin" in checks[ck.GIMBAL].diagnosis


def test_acos_fails_w_negative_and_tiny():
    checks = grade("quat2rodrigues", acos_rotvec)
    assert {ck.NEGATIVE_W, ck.SIGN} <= failing(checks) <= {ck.NEGATIVE_W, ck.SIGN, ck.TINY}
    assert "theta > pi" in checks[ck.NEGATIVE_W].diagnosis
    assert "tiny rotation returned as zero" in checks[ck.TINY].diagnosis
    assert checks[ck.RANDOM].status == ck.PASS and checks[ck.HALF_TURN].status == ck.PASS


def test_degrees_named():
    checks = grade("quat2zyx", lambda q: np.degrees(scipy_zyx(q)))
    assert checks[ck.RANDOM].status == ck.FAIL
    assert "degrees" in checks[ck.RANDOM].diagnosis
    checks = grade("quat2rodrigues", lambda q: np.degrees(scipy_rotvec(q)))
    assert "degrees" in checks[ck.RANDOM].diagnosis


def test_w_first_named():
    for service, fn in (("quat2zyx", scipy_zyx), ("quat2rodrigues", scipy_rotvec)):
        checks = grade(service, lambda q: fn(np.roll(q, -1)))      # (x, y, z, w) taken as (w, x, y, z)
        assert checks[ck.RANDOM].status == ck.FAIL
        assert "w-first" in checks[ck.RANDOM].diagnosis


def test_non_unit_is_advice():
    def unnormalised(q):             # the answer scipy gives after normalising, times |q|
        return tuple(np.array(scipy_rotvec(q)) * np.linalg.norm(q))
    checks = grade("quat2rodrigues", unnormalised)
    assert checks[ck.NON_UNIT].status == ck.ADVICE
    assert checks[ck.RANDOM].status == ck.PASS


def test_no_answer_fails_and_keeps_going():
    ans = answers(scipy_zyx)
    ans[1] = "no answer within 2 s"
    checks = {c.name: c for c in ck.grade_rotation_service("quat2zyx", "Q4", CASES, ans)}
    assert checks[ck.RANDOM].status == ck.FAIL
    assert checks[ck.RANDOM].failures[0].answer == "no answer within 2 s"
    assert checks[ck.IDENTITY].status == ck.PASS


def test_nan_and_range():
    assert not ck.judge_zyx((0, 0, 0, 1), (float("nan"), 0, 0)).ok
    assert not ck.judge_zyx((0, 0, 0, 1), (2 * PI, 0, 0)).ok         # same matrix, outside the range
    assert not ck.judge_rotvec((0, 0, 0, 1), (2 * PI, 0, 0)).ok
    assert ck.judge_rotvec((1, 0, 0, 0), (-PI, 0, 0)).ok              # both signs at pi
    assert ck.judge_quat(np.eye(3).ravel(), (0, 0, 0, -1)).ok         # q and -q
    assert not ck.judge_quat(np.eye(3).ravel(), (0, 0, 0, 2)).ok      # not unit


def test_rotmat2quat_cases_by_scipy():
    cases = ck.matrix_cases()
    ans = [tuple(Rotation.from_matrix(np.reshape(c.value, (3, 3))).as_quat()) for c in cases]
    checks = ck.grade_rotation_service("rotmat2quat", "Q4", cases, ans)
    assert {c.status for c in checks} == {ck.PASS}
    neg = [tuple(-np.array(a)) for a in ans]
    assert {c.status for c in ck.grade_rotation_service("rotmat2quat", "Q4", cases, neg)} == {ck.PASS}
    half = [c for c in cases if c.category == ck.HALF_TURN]
    assert half and all(abs(np.trace(np.reshape(c.value, (3, 3))) + 1) < 1e-6 for c in half)


# ------------------------------------------------------------------------------------------
# Q5
# ------------------------------------------------------------------------------------------
def dh_chain(a, alpha, d, theta0, q, polarity=(1, 1, 1, 1, 1)):
    """Standard DH written out here: base -> frame i, i = 1..5."""
    T = np.eye(4)
    out = []
    for ai, al, di, th0, qi, p in zip(a, alpha, d, theta0, q, polarity):
        th = th0 + p * qi
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        A = np.array([[ct, -st * ca, st * sa, ai * ct], [st, ct * ca, -ct * sa, ai * st],
                      [0, sa, ca, di], [0, 0, 0, 1.0]])
        T = T @ A
        out.append(T)
    return np.array(out)


TABLE_5B = dict(a=[0, 0.155, 0.135, 0, 0], alpha=[-PI / 2, 0, 0, -PI / 2, 0], d=[0.147, 0, 0, 0, 0.218],
                theta0=[0, -PI / 2, 0, -PI / 2, 0])
# the same figure with the other twist sign at joint 1 and the matching theta offset
MIRROR_5B = dict(TABLE_5B, alpha=[PI / 2, 0, 0, -PI / 2, 0], theta0=[0, PI / 2, 0, -PI / 2, 0])
TABLE_5D = dict(a=[0.033, 0.155, 0.135, 0.002, 0], alpha=[-PI / 2, 0, 0, -PI / 2, 0], d=[0.145, 0, 0, 0, 0.185],
                theta0=np.radians([170, -155, 146, 167.5, -12.5]), polarity=(-1, 1, 1, 1, -1))
SEED_5D = dict(TABLE_5D, d=[0.147, 0, 0, 0, 0.218], polarity=(1, 1, 1, 1, 1))


@pytest.fixture(scope="module")
def arm():
    return ck.reference_arm(str(REPO_XACRO))


@pytest.fixture(scope="module")
def configs(arm):
    rng = np.random.default_rng(11)
    return ck.joint_configurations(arm.chain.lower, arm.chain.upper,
                                   paths=[("path", rng.uniform(0.1, 2.0, (30, 5)))], seed=3)


def observe(configs, table, index=False):
    out = []
    for k, (label, q) in enumerate(configs):
        names = ck.joint_state_order(k, 0)
        values = dict(zip(JOINTS, q), gripper_finger_joint_l=0.011, gripper_finger_joint_r=0.007)
        positions = [values[n] for n in names]
        used = np.array(positions[:5]) if index else q
        out.append((label, q, dh_chain(q=used, **table), (names, positions)))
    return out


def graded(kind, obs, arm):
    triples = [o[:3] for o in obs]
    checks = ck.grade_5b("5b", triples) if kind == "5b" else ck.grade_5d("5d", arm, triples)
    return [c.status for c in checks], ck.diagnose_frames(kind, obs, arm)


def test_joint_state_order_shuffles_with_gripper():
    orders = [ck.joint_state_order(k) for k in range(20)]
    assert all(sorted(o) == sorted(JOINTS + ck.GRIPPER_JOINTS) for o in orders)
    assert all(o[:5] != list(JOINTS) for o in orders)
    assert len({tuple(o) for o in orders}) > 10


def test_configurations(arm, configs):
    labels = [lb for lb, _ in configs]
    assert labels[0] == "home" and not np.any(configs[0][1])
    assert "lower limits" in labels and "upper limits" in labels
    assert any(lb.startswith("path row") for lb in labels)
    Q = np.array([q for lb, q in configs if not lb.startswith("path")])
    assert np.all(Q >= arm.chain.lower - 1e-12) and np.all(Q <= arm.chain.upper + 1e-12)


def test_5b_right_and_mirrored_tables(configs, arm):
    assert graded("5b", observe(configs, TABLE_5B), arm) == ([ck.PASS, ck.PASS], [])
    statuses, _ = graded("5b", observe(configs, MIRROR_5B), arm)
    assert statuses == [ck.PASS, ck.ADVICE]          # level (a) passes, (b) reports the difference


def test_5b_joints_by_index_named(configs, arm):
    statuses, notes = graded("5b", observe(configs, TABLE_5B, index=True), arm)
    assert statuses[0] == ck.FAIL
    assert any("index" in n for n in notes)


def test_5b_wrong_link_length_fails(configs, arm):
    statuses, _ = graded("5b", observe(configs, dict(TABLE_5B, a=[0, 0.155, 0.136, 0, 0])), arm)
    assert statuses[0] == ck.FAIL


def test_5d_right_table_passes(configs, arm):
    assert graded("5d", observe(configs, TABLE_5D), arm) == ([ck.PASS, ck.PASS], [])


def test_5d_seed_table_named(configs, arm):
    statuses, notes = graded("5d", observe(configs, SEED_5D), arm)
    assert statuses[0] == ck.FAIL
    text = " ".join(notes)
    assert "polarity" in text and "arm_joint_1 and arm_joint_5" in text
    assert "d1: frame 1 is 0.1470 m" in text and "0.1450 m" in text
    assert "d5: frame 5 is 0.2180 m" in text and "0.1850 m" in text


def test_5d_joint_5_polarity_alone_caught(configs, arm):
    statuses, notes = graded("5d", observe(configs, dict(TABLE_5D, polarity=(-1, 1, 1, 1, 1))), arm)
    assert statuses[0] == ck.FAIL
    assert any("arm_joint_5 turned" in n for n in notes)


def test_missing_frames_fail(arm):
    checks = ck.grade_5d("5d", arm, [("home", np.zeros(5), None)])
    assert checks[0].status == ck.FAIL and "no frames" in checks[0].summary


def test_format_numbers_plain():
    assert ck.format_numbers([0.5, float("nan"), np.float64(-1.0)]) == "(0.5, nan, -1)"
