"""Tests of cw1.checking.q5, the grading of the tf frames of 5b and 5d.

Frames to grade come from a standard-DH chain written in this file (not cw1.dh) with tables
typed in here.  Every mistake must fail in its own check and be named; every right table (also
the mirrored 5b table) must pass.
"""
import math

import numpy as np
import pytest

from cw1 import checking as ck

PI = math.pi
REPO_XACRO = __import__("pathlib").Path(__file__).resolve().parents[2] / "urdf" / "youbot_arm.urdf.xacro"
JOINTS = ("arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5")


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


