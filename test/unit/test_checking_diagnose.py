"""Tests of cw1.checking.diagnose and of the Q5 causes: the identified table against the nearest
table level (a) accepts, every mistake named, right tables none.

Frames come from PyKDL (an independent forward kinematics, see test_checking_identify.py) at the
readings the checker sends; the tables are typed in here: the coursework figure's (5b) and the
one hand-derived from the course URDF (5d, as in test_checking_q5.py), with the mistakes real
submissions show, several at once.
"""
import math
import pathlib

import numpy as np
import pytest

from cw1 import checking as ck
from cw1.checking.diagnose import (_cost, _nearest, _nearest_5d_modified, _settle_free, _slides, family_5b,
                                    family_5d, modified_of)
from dh_tables import FIG, edit
from kdl_ref import PyKDL, kdl_frames, table_frames

PI = math.pi
REPO_XACRO = pathlib.Path(__file__).resolve().parents[2] / "urdf" / "youbot_arm.urdf.xacro"
# the 5d table derived by hand from the URDF's joint origins (models.YOUBOT_5D's numbers)
URDF = dict(a=[0.033, 0.155, 0.135, 0.002, 0], alpha=[-PI / 2, 0, 0, -PI / 2, 0], d=[0.145, 0, 0, 0, 0.185],
            theta=np.radians([170, -155, 146, 167.5, -12.5]).tolist())
URDF_SIGNS = (-1, 1, 1, 1, -1)
# the same arms as modified (Craig) DH tables, typed in: row i holds a(i-1), alpha(i-1) (row 1:
# a0 = alpha0 = 0) and d_i, theta_i; the link Rx(alpha(i-1)) Tx(a(i-1)) Rz(theta_i) Tz(d_i)
CRAIG_FIG = dict(a=[0, 0, 0.155, 0.135, 0], alpha=[0, -PI / 2, 0, 0, -PI / 2], d=[0.147, 0, 0, 0, 0.218],
                 theta=[0, -PI / 2, 0, -PI / 2, 0])
CRAIG_URDF = dict(a=[0, 0.033, 0.155, 0.135, 0.002], alpha=[0, -PI / 2, 0, 0, -PI / 2], d=[0.145, 0, 0, 0, 0.185],
                  theta=np.radians([170, -155, 146, 167.5, -12.5]).tolist())
MODIFIED = ("modified (Craig) DH frames; the question asks for standard DH "
            "(A_i = Rz(θi)·Tz(di)·Tx(ai)·Rx(αi))")


@pytest.fixture(scope="module")
def arm():
    return ck.reference_arm(str(REPO_XACRO))


@pytest.fixture(scope="module")
def readings(arm):
    return ck.kinematics_readings(arm.chain.lower, arm.chain.upper, seed=3, arm=arm)


def observe(readings, frames):
    return [(lb, q, frames(q)) for lb, q in readings]


def causes(kind, obs, arm):
    """(level (a) failed, the causes named, the --json table)."""
    failed = ck.level_a_failed(kind, obs, arm)
    notes, table = ck.frames_diagnosis(kind, obs, arm)
    assert notes == ck.diagnose_frames(kind, obs, arm)
    return failed, notes, table


# ------------------------------------------------------------------------------------------
# the families are what level (a) accepts
# ------------------------------------------------------------------------------------------
def member_table(member):
    return {"a": [r.a for r in member], "alpha": [r.alpha for r in member], "d": [r.d for r in member],
            "theta": [r.theta for r in member]}, tuple(r.sign for r in member)


def test_every_5b_family_member_passes_level_a(readings, arm):
    rng = np.random.default_rng(5)
    members = family_5b()
    assert len(members) == 64
    first, signs = member_table(members[0])
    assert signs == (1,) * 5 and all(first[k] == pytest.approx(FIG[k], abs=1e-12) for k in FIG)
    for member in members:
        table, signs = member_table(member)
        table["theta"][0] = rng.uniform(-PI, PI)                 # theta1 free: a turn of the whole arm
        table["theta"][4] = rng.uniform(-PI, PI)                 # theta5 free: x5
        obs = observe(readings[::2], lambda q: table_frames(table, q, signs=signs))
        assert not ck.level_a_failed("5b", obs, arm), member
    # and what is left out is not accepted: theta3 = pi, d5 of the wrong sign for alpha4, theta2 without alpha1
    for wrong in (edit(FIG, theta={2: PI}), edit(FIG, alpha={3: PI / 2}), edit(FIG, theta={1: PI / 2})):
        assert ck.level_a_failed("5b", observe(readings[::2], lambda q: table_frames(wrong, q)), arm)


def test_a_sample_of_the_5d_family_passes_level_a(readings, arm):
    rng = np.random.default_rng(6)
    members = family_5d(arm.model)
    assert len(members) == 512
    for k in [0] + rng.choice(len(members), 24, replace=False).tolist():
        table, signs = member_table(members[k])
        table["d"][4] = rng.uniform(-0.2, 0.3)                              # frame 5 anywhere on joint 5's axis
        table["theta"][4] = rng.uniform(-PI, PI)
        delta = rng.uniform(-0.05, 0.05)            # frame 2 slid along the parallel axes of joints 2-4
        table["d"][1] += delta * math.cos(table["alpha"][1])
        table["d"][2] -= delta
        obs = observe(readings[::2], lambda q: table_frames(table, q, signs=signs))
        assert not ck.level_a_failed("5d", obs, arm), (k, table, signs)


def test_the_5d_reference_member_is_the_urdf_table(arm):
    table, signs = member_table(family_5d(arm.model)[0])
    assert signs == URDF_SIGNS
    for key in ("a", "alpha", "d"):
        assert table[key] == pytest.approx(URDF[key], abs=1e-9)
    gaps = [math.remainder(x - y, 2 * PI) for x, y in zip(table["theta"], URDF["theta"])]
    assert gaps == pytest.approx([0] * 5, abs=1e-9)


def test_5d_nearest_by_frames_equals_the_search_over_the_whole_family(readings, arm):
    rng = np.random.default_rng(7)
    family = family_5d(arm.model)
    for _ in range(6):
        table = edit(URDF, d={0: rng.choice([0.145, 0.147])}, a={3: rng.choice([0.002, 0.0])})
        signs = tuple(int(s) for s in np.array(URDF_SIGNS) * rng.choice([-1, 1], 5))
        found = ck.identify_table(observe(readings, lambda q: table_frames(table, q, signs=signs)))
        fast = ck.diagnose_table("5d", found, arm.model).reference
        best = min(_cost(found.rows, _slides(found.rows, _settle_free(found.rows, m))) for m in family)
        assert _cost(found.rows, fast) == best
        assert _cost(found.rows, _nearest(found.rows, [_slides(found.rows, _settle_free(found.rows, m))
                                                       for m in family])) == best


# ------------------------------------------------------------------------------------------
# right tables: no cause
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, table", [
    ("the figure", FIG),
    ("the other twist sign at joint 1", edit(FIG, alpha={0: PI / 2}, theta={1: PI / 2})),
    ("alpha2 = alpha3 = pi", edit(FIG, alpha={1: PI, 2: PI})),
    ("alpha5 = pi", edit(FIG, alpha={4: PI})),
    ("alpha4 = +90 deg with d5 < 0", edit(FIG, alpha={3: PI / 2}, d={4: -0.218})),
    ("a theta1 offset", edit(FIG, theta={0: PI / 2})),
    ("x5 turned", edit(FIG, theta={4: 1.0})),
])
def test_right_5b_tables_get_no_cause(readings, arm, name, table):
    failed, notes, js = causes("5b", observe(readings, lambda q: table_frames(table, q)), arm)
    assert not failed
    assert js["differences"] == []
    if name == "a theta1 offset":
        assert notes == ["at q1 = 0 the arm's plane is at azimuth 90 deg, the model's at 0 deg "
                         "(a theta1 offset of 90 deg)"]
    else:
        assert notes == []


@pytest.mark.parametrize("name, table, signs", [
    ("the URDF table", URDF, URDF_SIGNS),
    ("frame 5 at arm_link_5", edit(URDF, d={4: 0.130}), URDF_SIGNS),
    ("x5 turned", edit(URDF, theta={4: 0.3}), URDF_SIGNS),
    ("frame 2 slid along joint 3's axis", edit(URDF, d={1: 0.03, 2: -0.03}), URDF_SIGNS),
    ("x2 reversed", edit(URDF, a={1: -0.155}, theta={1: URDF["theta"][1] + PI, 2: URDF["theta"][2] + PI}), URDF_SIGNS),
    ("z4 reversed", edit(URDF, alpha={3: PI / 2}, theta={4: -URDF["theta"][4]}, d={4: -0.185}), (-1, 1, 1, 1, 1)),
])
def test_right_5d_tables_get_no_cause(readings, arm, name, table, signs):
    failed, notes, js = causes("5d", observe(readings, lambda q: table_frames(table, q, signs=signs)), arm)
    assert not failed and notes == [] and js["differences"] == []


# ------------------------------------------------------------------------------------------
# several mistakes at once
# ------------------------------------------------------------------------------------------
def test_5b_every_joint_backwards_with_d1_and_d5_wrong(readings, arm):
    table = edit(FIG, d={0: 0.075, 4: 0.2})
    failed, notes, js = causes("5b", observe(readings, lambda q: table_frames(table, q, signs=(-1,) * 5)), arm)
    assert failed
    assert notes == ["every joint turns the other way: θi − qi where the table has θi + qi",
                     "d1 = 0.075 m; the figure's is 0.147 m", "d5 = 0.2 m; the figure's is 0.218 m"]
    diffs = {(d["row"], d["param"]): d for d in js["differences"]}
    assert set(diffs) == {(i, "sign") for i in range(1, 6)} | {(1, "d"), (5, "d")}
    assert diffs[(1, "d")]["student"] == pytest.approx(0.075) and diffs[(1, "d")]["reference"] == pytest.approx(0.147)
    assert diffs[(3, "sign")] == {"row": 3, "param": "sign", "student": -1, "reference": 1,
                                  "words": "arm_joint_3 turns the other way: θ3 - q3"}


def test_5b_a_sixth_row_shifting_the_readings_and_millimetres(readings, arm):
    # a base row Rz(q[0]) Tz(72 mm) before the figure's rows, each row i fed position[i] of the
    # joint state (arm joints, then the gripper), every length in millimetres
    def frames(q):
        position = list(q) + [0.0113, 0.0071]
        rows = [(0, 0, 72.0, 0.0), (0, -PI / 2, 75.0, 0.0), (155.0, 0, 0, -PI / 2), (135.0, 0, 0, 0.0),
                (0, -PI / 2, 0, -PI / 2), (0, 0, 218.0, 0.0)]
        links = [PyKDL.Frame.DH(a, al, d, th + position[i]) for i, (a, al, d, th) in enumerate(rows)]
        return kdl_frames([links[0] * links[1]] + links[2:])
    failed, notes, js = causes("5b", observe(readings, frames), arm)
    assert failed
    assert notes == ["lengths in millimetres: the frames' origins are 1000 times the arm's (tf lengths are metres)",
                     "frame 1 turns with arm_joint_1 and arm_joint_2 together, frame 2 with arm_joint_3, "
                     "frame 3 with arm_joint_4, frame 4 with arm_joint_5, frame 5 with no arm joint: the readings "
                     "are indexed by the table's row (a table with more rows than the arm has joints)"]
    student = js["student"]
    assert [r["joint"] for r in student] == ["several", "arm_joint_3", "arm_joint_4", "arm_joint_5", None]
    assert [r["form"] for r in student] == ["millimetres"] * 4 + ["fixed"]
    assert student[0]["d"] == pytest.approx(0.147) and student[1]["a"] == pytest.approx(0.155)


def test_5b_modified_dh_frames(readings, arm):
    # the figure's standard numbers (row i holding a_i, alpha_i) put in the modified link: its
    # parameters are the figure's, compared with the standard table, so the convention alone
    failed, notes, js = causes("5b", observe(readings, lambda q: table_frames(FIG, q, craig=True)), arm)
    assert failed
    assert notes == [MODIFIED]
    assert [r["form"] for r in js["student"]] == ["modified"] * 4 + ["standard"]
    assert {(d["row"], d["param"]) for d in js["differences"]} == {(i, "form") for i in (1, 2, 3, 4)}
    assert [r["form"] for r in js["reference"]] == ["standard"] * 5


def assert_reference(js, table, signs, free=()):
    """The --json reference is ``table`` (a dict of five values each) with ``signs``, each row
    modified; the (row, param) in ``free`` are the student's own values."""
    ref = js["reference"]
    assert [r["form"] for r in ref] == ["modified"] * 5 and [r["sign"] for r in ref] == list(signs)
    for i, (r, s) in enumerate(zip(ref, js["student"])):
        for p in ("a", "alpha", "d", "theta"):
            want = s[p] if (i + 1, p) in free else table[p][i]
            gap = math.remainder(r[p] - want, 2 * PI) if p in ("alpha", "theta") else r[p] - want
            assert gap == pytest.approx(0, abs=1e-9), (i + 1, p, r[p], want)


@pytest.mark.parametrize("name, table", [
    ("the figure's arm", CRAIG_FIG),
    ("the other twist sign at joint 1", edit(CRAIG_FIG, alpha={1: PI / 2}, theta={1: PI / 2})),
    ("a theta1 offset and x5 turned", edit(CRAIG_FIG, theta={0: 0.4, 4: 1.0})),
])
def test_5b_a_correct_modified_table_gets_the_convention_alone(readings, arm, name, table):
    failed, notes, js = causes("5b", observe(readings, lambda q: table_frames(table, q, craig=True)), arm)
    assert failed
    assert notes == [MODIFIED]
    # row 1 (a0 = alpha0 = 0) reads as both conventions; rows 2-5 are modified links, no parameter differs
    assert [r["form"] for r in js["student"]] == ["standard"] + ["modified"] * 4
    assert [(d["row"], d["param"], d["student"], d["reference"]) for d in js["differences"]] == [
        (i, "form", "modified", "standard") for i in (2, 3, 4, 5)]
    assert_reference(js, table, (1,) * 5, free={(1, "theta"), (5, "theta")})


def test_5b_a_modified_table_with_one_wrong_length(readings, arm):
    table = edit(CRAIG_FIG, a={2: 0.15})                 # a2 (row 3's a(i-1)) = 0.15, the figure's 0.155
    failed, notes, js = causes("5b", observe(readings, lambda q: table_frames(table, q, craig=True)), arm)
    assert failed
    assert notes == [MODIFIED, "a2 = 0.15 m; the figure's is 0.155 m"]
    diffs = {(d["row"], d["param"]): d for d in js["differences"]}
    assert set(diffs) == {(i, "form") for i in (2, 3, 4, 5)} | {(3, "a")}
    assert diffs[(3, "a")]["student"] == pytest.approx(0.15, abs=1e-9)
    assert diffs[(3, "a")]["reference"] == pytest.approx(0.155, abs=1e-12)
    assert_reference(js, CRAIG_FIG, (1,) * 5, free={(1, "theta"), (5, "theta")})
    # and the standard table of the same arm still gets no cause
    failed, notes, js = causes("5b", observe(readings, lambda q: table_frames(FIG, q)), arm)
    assert not failed and notes == [] and js["differences"] == []


def test_5b_a_modified_table_whose_frame_1_is_off_joint_1s_axis(readings, arm):
    # a0, alpha0 of row 1 (the modified link from base_link) not 0: named a0, alpha0
    table = edit(CRAIG_FIG, a={0: 0.01}, alpha={0: 0.2})
    failed, notes, js = causes("5b", observe(readings, lambda q: table_frames(table, q, craig=True)), arm)
    assert failed
    assert notes == [MODIFIED, "a0 = 0.01 m; the figure's arm has 0 m (joint 1 turns about base_link's z axis)",
                     "α0 = 0.2 rad (11.46 deg); the figure's arm has 0 rad (0 deg) (joint 1 turns about "
                     "base_link's z axis)"]
    assert {(d["row"], d["param"]) for d in js["differences"]} == {(i, "form") for i in range(1, 6)} | {
        (1, "a"), (1, "alpha")}


@pytest.mark.parametrize("name, table, signs", [
    ("the URDF arm", CRAIG_URDF, URDF_SIGNS),
    # frame 1's z down joint 1's axis: alpha0 = pi, joint 1 turning +q about it, theta1 and d1 negated, alpha1 + pi
    ("frame 1's z reversed", edit(CRAIG_URDF, alpha={0: PI, 1: PI / 2}, d={0: -0.145},
                                  theta={0: -CRAIG_URDF["theta"][0]}), (1, 1, 1, 1, -1)),
    # joints 2, 3, 4 parallel: frame 2 slid along joint 2's axis (d2 + 0.03, d3 - 0.03)
    ("frame 2 slid", edit(CRAIG_URDF, d={1: 0.03, 2: -0.03}), URDF_SIGNS),
    ("frame 5 at arm_link_5, x5 turned", edit(CRAIG_URDF, d={4: 0.130}, theta={4: 0.3}), URDF_SIGNS),
])
def test_5d_a_correct_modified_table_gets_the_convention_alone(readings, arm, name, table, signs):
    failed, notes, js = causes("5d", observe(readings, lambda q: table_frames(table, q, craig=True, signs=signs)), arm)
    assert failed
    assert notes == [MODIFIED]
    assert {d["param"] for d in js["differences"]} == {"form"}
    if name == "the URDF arm":
        assert [d["row"] for d in js["differences"]] == [2, 3, 4, 5]
        assert_reference(js, CRAIG_URDF, URDF_SIGNS, free={(5, "d"), (5, "theta")})


def test_5d_a_modified_table_with_a4_zero(readings, arm):
    table = edit(CRAIG_URDF, a={4: 0.0})                 # a4 (row 5's a(i-1)) = 0, the URDF's 0.002
    failed, notes, js = causes("5d", observe(readings, lambda q: table_frames(table, q, craig=True,
                                                                              signs=URDF_SIGNS)), arm)
    assert failed
    assert notes == [MODIFIED, "a4 = 0 m; in the URDF joint 5's axis is 0.002 m off joint 4's line"]
    diffs = {(d["row"], d["param"]): d for d in js["differences"]}
    assert set(diffs) == {(i, "form") for i in (2, 3, 4, 5)} | {(5, "a")}
    assert diffs[(5, "a")]["student"] == pytest.approx(0, abs=1e-9)
    assert diffs[(5, "a")]["reference"] == pytest.approx(0.002, abs=1e-9)
    # and the standard table still gets no cause
    failed, notes, js = causes("5d", observe(readings, lambda q: table_frames(URDF, q, signs=URDF_SIGNS)), arm)
    assert not failed and notes == [] and js["differences"] == []


def test_5d_nearest_modified_table_equals_the_search_over_the_whole_family(readings, arm):
    rng = np.random.default_rng(9)
    family = [modified_of(m, f0) for m in family_5d(arm.model) for f0 in (0, 2)]
    for _ in range(3):
        table = edit(CRAIG_URDF, d={0: rng.choice([0.145, 0.147])}, a={4: rng.choice([0.002, 0.0])},
                     alpha={2: rng.choice([0.0, 0.1])})
        signs = tuple(int(s) for s in np.array(URDF_SIGNS) * rng.choice([-1, 1], 5))
        found = ck.identify_table(observe(readings[::2], lambda q: table_frames(table, q, craig=True, signs=signs)))
        fast = _nearest_5d_modified(found.rows, arm.model)
        best = min(_cost(found.rows, _slides(found.rows, _settle_free(found.rows, m))) for m in family)
        assert _cost(found.rows, fast) == best


def test_5b_a_reading_fed_twice_and_a_wrong_twist(readings, arm):
    table = edit(FIG, alpha={3: -1.5})
    failed, notes, js = causes("5b", observe(readings, lambda q: table_frames(table, q, signs=(1, 1, 2, 1, 1))), arm)
    assert failed
    assert notes == ["frame 3 turns with arm_joint_3 twice (the reading fed twice: θ3 = offset + 2·q3)",
                     "α4 = -1.5 rad (-85.94 deg); the figure's is -1.571 rad (-90 deg)"]
    assert js["student"][2]["joint"] == "several"


def test_5b_degrees_and_a_wrong_length(readings, arm):
    table = edit(FIG, a={2: 0.153})
    failed, notes, _ = causes("5b", observe(readings, lambda q: table_frames(table, q, scale=PI / 180)), arm)
    assert failed
    assert notes == ["joint readings treated as degrees (converted with radians())",
                     "a3 = 0.153 m; the figure's is 0.135 m"]


def test_5b_frames_without_rotation_and_d5_wrong(readings, arm):
    table = edit(FIG, d={4: 0.2})

    def frames(q):
        F = table_frames(table, q)
        F[:3, :3, :3] = np.eye(3)
        return F
    failed, notes, _ = causes("5b", observe(readings, frames), arm)
    assert failed
    assert notes == ["frames published without rotation (identity quaternions): frames 1, 2, 3",
                     "d5 = 0.2 m; the figure's is 0.218 m"]


def test_5b_a_wrong_offset_and_one_joint_backwards(readings, arm):
    table = edit(FIG, theta={2: 0.3})
    failed, notes, _ = causes("5b", observe(readings, lambda q: table_frames(table, q, signs=(1, 1, 1, -1, 1))), arm)
    assert failed
    assert notes == ["polarity: the frames follow arm_joint_4 turned the other way",
                     "θ3 offset = 0.3 rad (17.19 deg); the figure's is 0 rad (0 deg) (θ3 = offset + q3)"]


def test_5d_a4_zero_and_a1_wrong(readings, arm):
    table = edit(URDF, a={3: 0.0, 0: 0.024})
    failed, notes, js = causes("5d", observe(readings, lambda q: table_frames(table, q, signs=URDF_SIGNS)), arm)
    assert failed
    assert notes == ["a1 = 0.024 m; in the URDF joint 2's axis is 0.033 m off joint 1's line",
                     "a4 = 0 m; in the URDF joint 5's axis is 0.002 m off joint 4's line"]
    assert not any("d5" in n for n in notes)


def test_5d_one_wrong_d_on_the_parallel_axes_is_the_one_named(readings, arm):
    # joints 2, 3, 4 are parallel: frames 2 and 3 may slide along them, but a d alone that breaks
    # the chain is named as the student wrote it, not as the slide that would absorb it
    for i in (1, 2, 3):
        table = edit(URDF, d={i: 0.01})
        failed, notes, js = causes("5d", observe(readings, lambda q: table_frames(table, q, signs=URDF_SIGNS)), arm)
        assert failed and notes == ["d%d = 0.01 m; the URDF's is 0 m" % (i + 1)]


def test_5d_a_wrong_offset_of_a_joint_that_turns_about_minus_z(readings, arm):
    table = edit(URDF, theta={0: URDF["theta"][0] + 0.1})
    failed, notes, _ = causes("5d", observe(readings, lambda q: table_frames(table, q, signs=URDF_SIGNS)), arm)
    assert failed
    assert notes == ["θ1 offset = 3.067 rad (175.7 deg); the URDF's is 2.967 rad (170 deg) (θ1 = offset - q1)"]


def test_5d_a4_zero_alone(readings, arm):
    table = edit(URDF, a={3: 0.0})
    failed, notes, _ = causes("5d", observe(readings, lambda q: table_frames(table, q, signs=URDF_SIGNS)), arm)
    assert failed and notes == ["a4 = 0 m; in the URDF joint 5's axis is 0.002 m off joint 4's line"]


def test_5d_the_seed_table(readings, arm):
    # d1 = 0.147, d5 = 0.218 and no polarity: d5 puts frame 5 on joint 5's axis, which level (a) accepts
    table = edit(URDF, d={0: 0.147, 4: 0.218})
    failed, notes, _ = causes("5d", observe(readings, lambda q: table_frames(table, q)), arm)
    assert failed
    assert notes == ["polarity: the frames follow arm_joint_1 and arm_joint_5 turned the other way "
                     "(in the URDF joints 1 and 5 turn about -z)",
                     "d1 = 0.147 m; in the URDF the axis of arm_joint_2 is 0.145 m above base_link"]


def test_5d_every_joint_backwards_and_a_wrong_length(readings, arm):
    table = edit(URDF, a={1: 0.150})
    signs = tuple(-s for s in URDF_SIGNS)
    failed, notes, _ = causes("5d", observe(readings, lambda q: table_frames(table, q, signs=signs)), arm)
    assert failed
    assert notes[0] == "every joint turns the other way: θi − qi where the table has θi + qi"
    assert notes[1:] == ["a2 = 0.15 m; in the URDF joint 3's axis is 0.155 m off joint 2's line"]


def test_5d_modified_dh_and_millimetres(readings, arm):
    mm = edit(URDF, a={i: v * 1000 for i, v in enumerate(URDF["a"])}, d={i: v * 1000 for i, v in enumerate(URDF["d"])})
    failed, notes, _ = causes("5d", observe(readings, lambda q: table_frames(mm, q, craig=True, signs=URDF_SIGNS)), arm)
    assert failed
    assert notes[:2] == ["lengths in millimetres: the frames' origins are 1000 times the arm's (tf lengths are metres)",
                         "modified (Craig) DH frames; the question asks for standard DH "
                         "(A_i = Rz(θi)·Tz(di)·Tx(ai)·Rx(αi))"]


def test_frames_that_follow_no_reading(readings, arm):
    # each reading answered with the frames of another (a node that publishes stale frames)
    shuffled = np.random.default_rng(8).permutation(len(readings))
    obs = [(lb, q, table_frames(FIG, readings[k][1])) for (lb, q), k in zip(readings, shuffled)]
    failed, notes, js = causes("5b", obs, arm)
    assert failed and notes == [ck.NO_FUNCTION_WORDS]
    assert [r["form"] for r in js["student"]] == ["not DH"] * 5


def test_diagnose_table_errors(arm):
    found = ck.identify_table([("r", np.zeros(5), np.array([np.eye(4)] * 5))])
    with pytest.raises(ValueError, match="needs the reference model"):
        ck.diagnose_table("5d", found)
    with pytest.raises(ValueError, match="expected '5b' or '5d'"):
        ck.diagnose_table("5c", found)
    assert ck.table_json(None, None) is None
    assert ck.frames_diagnosis("5b", [("r", np.zeros(5), None)]) == ([], None)


def test_part_json_has_the_table_only_for_q5_parts():
    table = {"student": [], "reference": [], "differences": []}
    assert ck.PartResult("q5b", True, ["A1"], [], table=table).to_json()["table"] is table
    assert "table" not in ck.PartResult("q5d", True, ["A1"], []).to_json()
    assert "table" not in ck.PartResult("q4_zyx", True, ["/quat2zyx"], [], table=table).to_json()
