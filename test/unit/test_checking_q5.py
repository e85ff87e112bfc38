"""Tests of cw1.checking.q5, the grading of the tf frames of 5b and 5d.

Frames to grade come from a standard-DH chain written in this file (not cw1.dh) with tables
typed in here, at the readings the checker sends (kinematics_readings); rotation angles are
checked with scipy's Rotation.  Every mistake must fail level (a) and be named; every valid
table (the mirrored 5b twin, alpha = pi variants, a theta1 offset, frame 5 of 5d anywhere on
joint 5's axis) must pass it.
"""
import math

import numpy as np
import pytest
from scipy_ref import Rotation, rotation_as_matrix, rotation_from_matrix, rotation_magnitude

from cw1 import checking as ck

PI = math.pi
REPO_XACRO = __import__("pathlib").Path(__file__).resolve().parents[2] / "urdf" / "youbot_arm.urdf.xacro"
JOINTS = ("arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5")


# ------------------------------------------------------------------------------------------
# a standard-DH chain and the tables
# ------------------------------------------------------------------------------------------
def dh_chain(a, alpha, d, theta0, q, polarity=(1, 1, 1, 1, 1), scale=1.0):
    """Standard DH written out here: base -> frame i, i = 1..5; theta_i = theta0_i + p_i q_i scale."""
    T = np.eye(4)
    out = []
    for ai, al, di, th0, qi, p in zip(a, alpha, d, theta0, q, polarity):
        th = th0 + p * qi * scale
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
# twists of pi: z2 flipped and flipped back; z5 turned over
ALPHA_PI_5B = dict(TABLE_5B, alpha=[-PI / 2, PI, PI, -PI / 2, 0])
ALPHA5_PI_5B = dict(TABLE_5B, alpha=[-PI / 2, 0, 0, -PI / 2, PI])
THETA1_90_5B = dict(TABLE_5B, theta0=[PI / 2, -PI / 2, 0, -PI / 2, 0])
TABLE_5D = dict(a=[0.033, 0.155, 0.135, 0.002, 0], alpha=[-PI / 2, 0, 0, -PI / 2, 0], d=[0.145, 0, 0, 0, 0.185],
                theta0=np.radians([170, -155, 146, 167.5, -12.5]), polarity=(-1, 1, 1, 1, -1))
SEED_5D = dict(TABLE_5D, d=[0.147, 0, 0, 0, 0.218], polarity=(1, 1, 1, 1, 1))
LINK5_5D = dict(TABLE_5D, d=[0.145, 0, 0, 0, 0.130])          # frame 5 at arm_link_5


def negated(table, j):
    pol = list(table.get("polarity", (1, 1, 1, 1, 1)))
    pol[j] = -pol[j]
    return dict(table, polarity=tuple(pol))


def offset(table, j, value):
    theta0 = list(table["theta0"])
    theta0[j] += value
    return dict(table, theta0=theta0)


@pytest.fixture(scope="module")
def arm():
    return ck.reference_arm(str(REPO_XACRO))


@pytest.fixture(scope="module")
def readings(arm):
    rng = np.random.default_rng(11)
    path = rng.uniform(arm.chain.lower, arm.chain.upper, (30, 5))
    return ck.kinematics_readings(arm.chain.lower, arm.chain.upper, paths=[("path", path)], seed=3, arm=arm)


def observe(readings, table, frames=None, **kw):
    """(label, q, F) triples of a node publishing ``table``'s frames; ``frames`` edits them."""
    out = []
    for label, q in readings:
        F = dh_chain(q=q, **table, **kw)
        out.append((label, q, frames(F) if frames else F))
    return out


def home_of(table, frames=None):
    F = dh_chain(q=np.zeros(5), **table)
    return frames(F) if frames else F


def graded_5b(readings, table, frames=None, with_home=True, **kw):
    obs = observe(readings, table, frames, **kw)
    home = home_of(table, frames)[:, :3, 3] if with_home else None
    checks = ck.grade_5b("Q5b", obs, home=home)
    return checks, ck.diagnose_frames("5b", obs, home=home)


def graded_5d(readings, arm, table, with_home=True):
    obs = observe(readings, table)
    home = home_of(table) if with_home else None
    checks = ck.grade_5d("Q5d", arm, obs, home=home)
    return checks, ck.diagnose_frames("5d", obs, arm, home=home)


def statuses(checks):
    return [c.status for c in checks]


def magnitude(R):
    return rotation_magnitude(rotation_from_matrix(R))


# ------------------------------------------------------------------------------------------
# joint states
# ------------------------------------------------------------------------------------------
def test_template_joint_state():
    names, positions = ck.template_joint_state((0.1, 0.2, 0.3, 0.4, 0.5))
    assert names == list(JOINTS) + ["gripper_finger_joint_l", "gripper_finger_joint_r"]
    assert positions == [0.1, 0.2, 0.3, 0.4, 0.5, 0.0113, 0.0071]
    assert ck.GRIPPER_POSITIONS == (0.0113, 0.0071)
    with pytest.raises(ValueError, match="expected 5 joint positions"):
        ck.template_joint_state((0.1, 0.2))


def test_shuffled_joint_state():
    q = (0.1, 0.2, 0.3, 0.4, 0.5)
    template = dict(zip(*ck.template_joint_state(q)))
    orders = []
    for k in range(30):
        names, positions = ck.shuffled_joint_state(q, k, seed=4)
        values = dict(zip(names, positions))
        assert len(names) == len(set(names)) == 7 + len(ck.EXTRA_JOINTS)
        assert {n: values[n] for n in template} == template
        assert all(values[n] != 0.0 for n, _ in ck.EXTRA_JOINTS)
        assert names[:5] != list(JOINTS)
        assert (names, positions) == ck.shuffled_joint_state(q, k, seed=4)
        orders.append(tuple(names))
    assert len(set(orders)) > 20
    assert ck.shuffled_joint_state(q, 0, seed=5) != ck.shuffled_joint_state(q, 0, seed=4)
    with pytest.raises(ValueError, match="must be >= 0"):
        ck.shuffled_joint_state(q, -1)


def test_joint_state_order_shuffles_with_gripper():
    orders = [ck.joint_state_order(k) for k in range(20)]
    assert all(sorted(o) == sorted(JOINTS + ck.GRIPPER_JOINTS) for o in orders)
    assert all(o[:5] != list(JOINTS) for o in orders)
    assert len({tuple(o) for o in orders}) > 10


# ------------------------------------------------------------------------------------------
# half turns and readings
# ------------------------------------------------------------------------------------------
def pose(rotvec):
    T = np.eye(4)
    T[:3, :3] = rotation_as_matrix(Rotation.from_rotvec(rotvec))
    return T


@pytest.mark.parametrize("angle, near", [
    (PI, True), (PI - 1e-7, True), (PI - 2e-6, False), (0.0, True), (1e-7, True), (2e-6, False), (1.0, False),
])
def test_near_half_turn_around_0_and_pi(angle, near):
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    F = np.array([pose((0.3, 0.2, 0.1)), pose(axis * angle)])
    assert abs(magnitude(F[1][:3, :3]) - angle) < 1e-9
    assert ck.near_half_turn(F) is near
    assert ck.near_half_turn(F[1]) is near
    assert ck.near_half_turn(F[:1]) is False


def test_near_half_turn_of_nan_frames_is_false():
    F = np.full((5, 4, 4), np.nan)
    assert ck.near_half_turn(F) is False


def test_kinematics_readings_avoid_half_turns(arm, readings):
    configs = ck.joint_configurations(arm.chain.lower, arm.chain.upper, seed=3,
                                      paths=[("path", np.random.default_rng(11).uniform(
                                          arm.chain.lower, arm.chain.upper, (30, 5)))])
    unique = {tuple(q.tolist()) for lb, q in configs if lb != "home"}
    assert len(readings) == len(unique)                          # only home (and repeats) left out
    labels = [lb for lb, _ in readings]
    assert "home" not in labels and all(np.any(q) for _, q in readings)
    assert any("moved 0.02 rad inside" in lb for lb in labels)
    assert any(lb.startswith("joint 2 at its upper limit") for lb in labels)
    Q = np.array([q for _, q in readings])
    assert np.all(Q >= arm.chain.lower - 1e-12) and np.all(Q <= arm.chain.upper + 1e-12)
    for _, q in readings:
        for table in (TABLE_5B, TABLE_5D):
            angles = [magnitude(F[:3, :3]) for F in dh_chain(q=q, **table)]
            assert min(angles) > 1e-6 and max(angles) < PI - 1e-6, (q, angles)
    again = ck.kinematics_readings(arm.chain.lower, arm.chain.upper, seed=3, arm=arm,
                                   paths=[("path", np.random.default_rng(11).uniform(
                                       arm.chain.lower, arm.chain.upper, (30, 5)))])
    assert [lb for lb, _ in again] == labels and np.array_equal(np.array([q for _, q in again]), Q)


def test_kinematics_readings_without_arm_use_the_5d_model(arm):
    with_arm = ck.kinematics_readings(arm.chain.lower, arm.chain.upper, seed=1, arm=arm)
    without = ck.kinematics_readings(arm.chain.lower, arm.chain.upper, seed=1)
    assert [lb for lb, _ in with_arm] == [lb for lb, _ in without]


def half_turn_frames(F):
    """Frames (1-based) that are half turns to 1e-12: symmetric, trace -1."""
    out = []
    for i, T in enumerate(F):
        R = T[:3, :3]
        if np.max(np.abs(R - R.T)) <= 2e-12 and abs(np.trace(R) + 1.0) <= 2e-12:
            out.append(i + 1)
    return out


def test_half_turn_reading_5b():
    label, q = ck.half_turn_reading("5b")
    assert not np.any(q)
    assert half_turn_frames(dh_chain(q=q, **TABLE_5B)) == [4, 5]
    assert "frames 4 and 5" in label


def test_half_turn_readings_5b_also_away_from_home(arm):
    """Home's half turns have exact matrix entries; the second reading reaches one through
    other joint angles, within the URDF limits."""
    readings = ck.half_turn_readings("5b", arm)
    assert len(readings) == 2 and not np.any(readings[0][1])
    label, q = readings[1]
    assert np.any(q) and np.all(q >= arm.chain.lower) and np.all(q <= arm.chain.upper)
    frames = half_turn_frames(dh_chain(q=q, **TABLE_5B))
    assert frames and ("frame %d" % frames[0]) in label
    assert [lb for lb, _ in ck.half_turn_readings("5d", arm)] == [ck.half_turn_reading("5d", arm)[0]]


def test_half_turn_reading_5d(arm):
    label, q = ck.half_turn_reading("5d", arm)
    assert np.all(q >= arm.chain.lower) and np.all(q <= arm.chain.upper)
    frames = half_turn_frames(dh_chain(q=q, **TABLE_5D))
    assert frames and ("frame %d" % frames[0]) in label
    assert ck.half_turn_reading("5d")[0] == label                  # the same with YOUBOT_5D
    with pytest.raises(ValueError, match="expected '5b' or '5d'"):
        ck.half_turn_reading("5c")


# ------------------------------------------------------------------------------------------
# the chain fit
# ------------------------------------------------------------------------------------------
def test_fit_chain_predicts_the_nodes_own_frames(readings):
    rng = np.random.default_rng(2)
    for table, free, pol in ((TABLE_5B, False, (1, 1, 1, 1, 1)), (THETA1_90_5B, False, (1, 1, 1, 1, 1)),
                             (TABLE_5D, True, (-1, 1, 1, 1, -1)), (SEED_5D, True, (1, 1, 1, 1, 1))):
        obs = observe(readings, table)
        obs.append(("no frames", np.ones(5), None))
        fit = ck.fit_chain(obs, polarity_free=free)
        assert fit.readings == len(readings)
        assert fit.polarity == pol and fit.constant()
        assert max(fit.spread_position) < 1e-12 and max(fit.spread_angle) < 1e-9
        for q in rng.uniform(-3, 3, (5, 5)):
            pos, ang = ck.frames_error(fit.predict(q), dh_chain(q=q, **table))
            assert pos < 1e-12 and ang < 1e-9
        assert ck.frames_error(fit.home(), home_of(table))[0] < 1e-12


def test_fit_chain_finds_the_joint_that_breaks_the_chain(readings):
    for j in range(5):
        fit = ck.fit_chain(observe(readings, negated(TABLE_5B, j)))
        assert not fit.constant()
        spread = np.maximum(np.array(fit.spread_position) / ck.POS_TOL, np.array(fit.spread_angle) / ck.ANG_TOL)
        assert int(np.argmax(spread)) == j
        assert all(spread[k] < 1e-6 for k in range(5) if k != j)
    assert ck.fit_chain([("home", np.zeros(5), None)]) is None


def test_frames_error():
    F = np.array([np.eye(4)] * 2)
    G = F.copy()
    G[1] = pose((0.0, 0.0, 0.25))
    G[0, :3, 3] = (0.003, 0.004, 0.0)
    pos, ang = ck.frames_error(F, G)
    assert pos == pytest.approx(0.005) and ang == pytest.approx(0.25)
    G[1, 0, 0] = np.nan
    assert ck.frames_error(F, G) == (math.inf, math.inf)
    with pytest.raises(ValueError, match="2 frames against 1"):
        ck.frames_error(F, F[:1])


# ------------------------------------------------------------------------------------------
# 5b
# ------------------------------------------------------------------------------------------
def test_5b_right_table_passes(readings):
    for with_home in (True, False):
        checks, notes = graded_5b(readings, TABLE_5B, with_home=with_home)
        assert statuses(checks) == [ck.PASS, ck.PASS] and notes == []
        assert [c.name for c in checks] == ["5b geometry (a)", "5b model (b)"]
        source = "the home probe" if with_home else "a prediction"
        assert source in checks[0].details[0]


@pytest.mark.parametrize("table", [MIRROR_5B, ALPHA_PI_5B, ALPHA5_PI_5B], ids=["mirror", "alpha23-pi", "alpha5-pi"])
def test_5b_valid_variants_pass_level_a(readings, table):
    checks, notes = graded_5b(readings, table)
    assert statuses(checks) == [ck.PASS, ck.ADVICE], checks[0].summary
    assert "other twist signs" in checks[1].summary
    assert notes == []


def test_5b_theta1_offset_is_a_named_level_b_difference(readings):
    checks, notes = graded_5b(readings, THETA1_90_5B)
    assert statuses(checks) == [ck.PASS, ck.ADVICE]
    words = "at q1 = 0 the arm's plane is at azimuth 90 deg"
    assert words in checks[1].summary and "a theta1 offset of 90 deg" in checks[1].diagnosis
    assert len(notes) == 1 and words in notes[0]
    checks, _ = graded_5b(readings, offset(TABLE_5B, 0, -0.5))
    assert statuses(checks) == [ck.PASS, ck.ADVICE] and "azimuth -28.65 deg" in checks[1].diagnosis


@pytest.mark.parametrize("j", range(5))
def test_5b_each_joint_negated_fails_and_is_named(readings, j):
    for table in (TABLE_5B, MIRROR_5B):
        checks, notes = graded_5b(readings, negated(table, j))
        assert checks[0].status == ck.FAIL
        assert any(f.label.startswith("joint %d: Rz(-q%d)" % (j + 1, j + 1)) for f in checks[0].failures)
        assert checks[1].status in (ck.ADVICE, ck.PASS)       # level (b) is never FAIL
        assert notes == ["polarity: the frames follow arm_joint_%d turned the other way" % (j + 1)], notes


@pytest.mark.parametrize("frames, named", [((0, 1, 2), "frames 1, 2, 3"), ((0, 1, 2, 3, 4), "frames 1, 2, 3, 4, 5")])
def test_5b_frames_without_rotation_fail(readings, frames, named):
    def no_rotation(F):
        F = F.copy()
        F[list(frames), :3, :3] = np.eye(3)
        return F
    checks, notes = graded_5b(readings, TABLE_5B, no_rotation)
    assert checks[0].status == ck.FAIL
    assert notes == ["frames published without rotation (identity quaternions): %s" % named]


def test_5b_wrong_link_length_fails(readings):
    checks, notes = graded_5b(readings, dict(TABLE_5B, a=[0, 0.155, 0.136, 0, 0]))
    assert checks[0].status == ck.FAIL
    labels = [f.label for f in checks[0].failures]
    assert "|o2 o3| = 0.135 m" in labels and not any(lb.startswith("joint") for lb in labels)
    assert notes == ["a3 = 0.136 m; the figure's is 0.135 m"]   # no reading mistake: the length itself


def test_5b_wrong_d1_fails_the_home_stack_with_or_without_probe(readings):
    for with_home in (True, False):
        checks, _ = graded_5b(readings, dict(TABLE_5B, d=[0.149, 0, 0, 0, 0.218]), with_home=with_home)
        assert checks[0].status == ck.FAIL
        assert any(f.label.startswith("home stack") for f in checks[0].failures)


def test_5b_degrees_fail_and_are_named(readings):
    checks, notes = graded_5b(readings, TABLE_5B, scale=PI / 180)
    assert checks[0].status == ck.FAIL
    assert notes == ["joint readings treated as degrees (converted with radians())"]


def test_5b_failure_names_the_reading():
    q = np.array([0.3, 0.4, -0.5, 0.6, 0.7])
    obs = [("random 0", q, dh_chain(q=q, **negated(TABLE_5B, 2))),
           ("random 1", -q, dh_chain(q=-q, **negated(TABLE_5B, 2)))]
    check = ck.grade_5b("Q5b", obs)[0]
    assert check.status == ck.FAIL
    assert any("q = (" in f.given and f.given.startswith("random") for f in check.failures)


def test_5b_missing_frames_fail():
    checks = ck.grade_5b("Q5b", [("random 0", np.ones(5), None)])
    assert statuses(checks) == [ck.FAIL, ck.ADVICE] and "no frames" in checks[0].summary


# ------------------------------------------------------------------------------------------
# 5d
# ------------------------------------------------------------------------------------------
def test_5d_right_table_passes(readings, arm):
    for with_home in (True, False):
        checks, notes = graded_5d(readings, arm, TABLE_5D, with_home)
        assert statuses(checks) == [ck.PASS, ck.PASS] and notes == []
        assert [c.name for c in checks] == ["5d DH frames (a)", "5d joint positions (b)"]


def test_5d_other_x_axes_pass(readings, arm):
    # a constant offset on joint 5 only turns x5 about its z axis: a valid DH frame 5
    checks, _ = graded_5d(readings, arm, offset(TABLE_5D, 4, 0.3))
    assert checks[0].status == ck.PASS


def test_5d_frame_5_on_arm_link_5(readings, arm):
    checks, notes = graded_5d(readings, arm, LINK5_5D)
    assert statuses(checks) == [ck.PASS, ck.ADVICE]
    assert ("frame 5 at arm_link_5 (d5 = 0.130 m); on the joint positions it is at arm_link_ee (d5 = 0.185 m)"
            in checks[1].summary)
    assert checks[1].diagnosis == ("frame 5 at arm_link_5 (d5 = 0.130 m); on the joint positions it is at "
                                   "arm_link_ee (d5 = 0.185 m)")
    assert notes == []                          # level (a) accepts frame 5 anywhere on joint 5's axis


@pytest.mark.parametrize("j", range(5))
@pytest.mark.parametrize("with_home", [True, False])
def test_5d_each_joint_sense_flipped_fails_and_is_named(readings, arm, j, with_home):
    checks, notes = graded_5d(readings, arm, negated(TABLE_5D, j), with_home)
    assert checks[0].status == ck.FAIL
    assert any("arm_joint_%d turned the other way" % (j + 1) in n for n in notes), notes


def test_5d_seed_table_named(readings, arm):
    checks, notes = graded_5d(readings, arm, SEED_5D)
    assert checks[0].status == ck.FAIL
    text = " ".join(notes)
    assert "polarity" in text and "arm_joint_1 and arm_joint_5" in text
    assert "d1 = 0.147 m" in text and "0.145 m above base_link" in text
    assert "d5" not in text                     # 0.218 puts frame 5 on joint 5's axis: level (a) accepts it


@pytest.mark.parametrize("j", [0, 1, 2, 3])
def test_5d_constant_offset_fails(readings, arm, j):
    checks, _ = graded_5d(readings, arm, offset(TABLE_5D, j, 0.1))
    assert checks[0].status == ck.FAIL


def test_5d_home_origins_only(readings, arm):
    obs = observe(readings, negated(TABLE_5D, 4))
    home = home_of(negated(TABLE_5D, 4))[:, :3, 3]
    check = ck.grade_5d("Q5d", arm, obs, home=home)[0]
    assert check.status == ck.FAIL and "home probe (origins" in check.details[0]
    assert ck.grade_5d("Q5d", arm, observe(readings, TABLE_5D), home=home_of(TABLE_5D)[:, :3, 3])[0].status == ck.PASS


def test_5d_frames_without_rotation_named(readings, arm):
    def no_rotation(F):
        F = F.copy()
        F[:, :3, :3] = np.eye(3)
        return F
    obs = observe(readings, TABLE_5D, no_rotation)
    assert ck.grade_5d("Q5d", arm, obs)[0].status == ck.FAIL
    assert ck.diagnose_frames("5d", obs, arm)[0].startswith("frames published without rotation")


def test_missing_frames_fail(arm):
    checks = ck.grade_5d("5d", arm, [("home", np.zeros(5), None)])
    assert checks[0].status == ck.FAIL and "no frames" in checks[0].summary


def test_diagnose_accepts_the_message_sent(readings, arm):
    obs = [o + (ck.template_joint_state(o[1]),) for o in observe(readings, negated(TABLE_5D, 1))]
    assert any("arm_joint_2 turned" in n for n in ck.diagnose_frames("5d", obs, arm))
    with pytest.raises(ValueError, match="needs the reference arm"):
        ck.diagnose_frames("5d", obs)
    with pytest.raises(ValueError, match="expected '5b' or '5d'"):
        ck.diagnose_frames("5e", obs, arm)


# ------------------------------------------------------------------------------------------
# finding the frames
# ------------------------------------------------------------------------------------------
def test_frame_sets():
    names = (["base_link", "odom"] + ["arm5b_link_%d" % i for i in range(1, 6)]
             + ["fkine_link%d" % i for i in range(1, 6)] + ["A%d" % i for i in range(1, 6)]
             + ["arm5d_link_%d" % i for i in range(1, 5)]            # incomplete
             + ["arm_link_%d" % i for i in range(0, 6)] + ["odd{x}_%d" % i for i in range(1, 6)])
    sets = ck.frame_sets(names)
    assert sets == {"A{i}": ["A%d" % i for i in range(1, 6)],
                    "arm5b_link_{i}": ["arm5b_link_%d" % i for i in range(1, 6)],
                    "arm_link_{i}": ["arm_link_%d" % i for i in range(1, 6)],
                    "fkine_link{i}": ["fkine_link%d" % i for i in range(1, 6)],
                    "odd{{x}}_{i}": ["odd{x}_%d" % i for i in range(1, 6)]}
    for pattern, frames in sets.items():
        assert [pattern.format(i=i) for i in range(1, 6)] == frames
    assert ck.TEMPLATE_FRAMES == {"5b": "arm5b_link_{i}", "5d": "arm5d_link_{i}"}
    assert ck.frame_sets([]) == {}


def test_question_from_home(arm):
    assert ck.question_from_home(home_of(TABLE_5B)[:, :3, 3]) == "5b"
    assert ck.question_from_home(home_of(MIRROR_5B), arm) == "5b"
    assert ck.question_from_home(home_of(TABLE_5D)[:, :3, 3], arm) == "5d"
    assert ck.question_from_home(home_of(TABLE_5D)[:, :3, 3]) == "5d"
    assert ck.question_from_home(home_of(LINK5_5D)[:, :3, 3], arm) == "5d"
    assert ck.question_from_home(home_of(SEED_5D)[:, :3, 3], arm) == "5d"
    assert ck.question_from_home(np.zeros((5, 3)), arm) is None
    assert ck.question_from_home(np.full((5, 3), np.nan), arm) is None
    with pytest.raises(ValueError, match="expected the"):
        ck.question_from_home(np.zeros((4, 3)))


@pytest.mark.parametrize("name, part", [
    ("cw1q4_node.py", "q4"), ("cw1q5b_node.py", "q5b"), ("cw1q5d_node.py", "q5d"),
    ("src/cw1q5/src/CW1Q5B_Node.py", "q5b"), ("/cw1q5d_node", "q5d"), ("/home/me/cw1q5/src/cw1q4_node.py", "q4"),
    ("cw1q5/src/fkine.py", None), ("talker.py", None), ("", None),
])
def test_part_for_file(name, part):
    assert ck.part_for_file(name) == part
