"""Tests of cw1.checking.arm_frames: the "frames" of a Q5 part in the --json result.

The student's frames come from a standard-DH chain written out in dh_tables.py (and, for the
modified links, from PyKDL's ``Frame.DH_Craig1989``), with the tables and mistakes typed in here,
at the readings the checker sends; their quaternions are compared with scipy's.  The JSON must
hold the frames sent at home and at the reading where they are farthest from the reference's,
found here by a search of its own, and the reference's frames at the same readings.
"""
import json
import math

import numpy as np
import pytest
from scipy_ref import rotation_from_matrix

from cw1 import checking as ck
from cw1.checking import arm_frames
from cw1.models import YOUBOT_5B
from dh_tables import FIG, chain, edit

PI = math.pi
@pytest.fixture(scope="module")
def readings():
    return ck.kinematics_readings(YOUBOT_5B.lower, YOUBOT_5B.upper, seed=4)


def observe(readings, table, **kw):
    return [(lb, q, chain(table, q, **kw)) for lb, q in readings]


def assert_poses(poses, F, tol=1e-12):
    """Each [x, y, z, qx, qy, qz, qw] is frame F[i]: its origin, and scipy's quaternion of its
    rotation up to sign."""
    assert len(poses) == 5
    for p, T in zip(poses, F):
        assert np.allclose(p[:3], T[:3, 3], atol=tol, rtol=0)
        q = rotation_from_matrix(T[:3, :3]).as_quat()
        assert min(np.abs(np.array(p[3:]) - q).max(), np.abs(np.array(p[3:]) + q).max()) < 1e-9


def gaps_of(obs, reference, unit=1.0):
    """{label: the largest distance between the origins of one frame} (a search of its own)."""
    return {lb: max(np.linalg.norm(F[i, :3, 3] * unit - reference(q)[i, :3, 3]) for i in range(5))
            for lb, q, F in obs}


def assert_worst(frames, obs, reference, unit=1.0):
    """The worst reading is one of the largest gap (readings may tie), its error that gap."""
    gaps = gaps_of(obs, reference, unit)
    worst = frames["worst"]
    assert gaps[worst["label"]] == pytest.approx(max(gaps.values()), abs=1e-12)
    assert worst["error"]["position"] == pytest.approx(max(gaps.values()), abs=1e-12)
    return worst, next(q for lb, q, _ in obs if lb == worst["label"])


def test_frames_hold_the_frames_sent_beside_the_nearest_accepted_table(readings):
    """Every joint backwards and d1 = 0.075: the student's frames at home and at the worst
    reading as sent, the reference's those of the figure's table (the nearest one level (a)
    accepts) at the same readings."""
    wrong = edit(FIG, d={0: 0.075})
    obs = observe(readings, wrong, signs=(-1,) * 5)
    home = chain(wrong, np.zeros(5))
    notes, table = ck.frames_diagnosis("5b", obs, home=home[:, :3, 3])
    frames = arm_frames.frames_json("5b", obs, home, table, failed=True)
    json.dumps(frames, allow_nan=False)
    assert frames["unit"] == 1.0 and frames["reference_from"] == "table"
    assert frames["home"]["q"] == [0.0] * 5 and frames["home"]["label"] == "home"
    assert_poses(frames["home"]["student"], home)
    assert_poses(frames["home"]["reference"], chain(FIG, np.zeros(5)))
    worst, q = assert_worst(frames, obs, lambda q: chain(FIG, q))
    assert worst["q"] == [float(v) for v in q]
    assert_poses(worst["student"], chain(wrong, q, signs=(-1,) * 5))
    assert_poses(worst["reference"], chain(FIG, q))
    assert 0 < worst["error"]["angle"] <= PI


def test_a_passing_part_is_drawn_against_the_model(readings):
    """A theta1 offset of 90 deg passes level (a) (the nearest accepted table has the student's
    theta1): the reference is then this package's 5b model, level (b)'s."""
    turned = edit(FIG, theta={0: PI / 2})
    obs = observe(readings, turned)
    home = chain(turned, np.zeros(5))
    failed = ck.level_a_failed("5b", obs, home=home[:, :3, 3])
    _, table = ck.frames_diagnosis("5b", obs, home=home[:, :3, 3], failed=failed)
    assert not failed
    frames = arm_frames.frames_json("5b", obs, home, table, failed=failed)
    assert frames["reference_from"] == "model"
    worst, q = assert_worst(frames, obs, lambda q: chain(FIG, q))
    assert_poses(worst["reference"], chain(FIG, q))


def test_positions_right_the_worst_reading_by_angle(readings):
    """Joint 5 turned the other way moves no origin: the worst reading is the one of the largest
    angle between frame 5's rotations."""
    obs = observe(readings, FIG, signs=(1, 1, 1, 1, -1))
    frames = arm_frames.frames_json("5b", obs, chain(FIG, np.zeros(5)), None, failed=True)
    assert frames["reference_from"] == "model"
    angles = []
    for lb, q, F in obs:
        G = chain(FIG, q)
        R = G[4, :3, :3].T @ F[4, :3, :3]
        angles.append((math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2))), lb))
    angle, label = max(angles)
    assert frames["worst"]["label"] == label
    assert frames["worst"]["error"]["position"] < 1e-12
    assert frames["worst"]["error"]["angle"] == pytest.approx(angle, abs=1e-7)


def test_millimetres_are_stored_as_sent_and_compared_at_a_thousandth(readings):
    wrong = edit(FIG, a={1: 0.150})
    obs = observe(readings, wrong, scale=1000.0)
    home = chain(wrong, np.zeros(5), scale=1000.0)
    _, table = ck.frames_diagnosis("5b", obs, home=home[:, :3, 3])
    frames = arm_frames.frames_json("5b", obs, home, table, failed=True)
    assert frames["unit"] == 0.001 and arm_frames.length_unit(table) == 0.001
    assert_poses(frames["home"]["student"], home, tol=1e-9)
    assert frames["home"]["student"][4][2] == pytest.approx(147.0 + 150.0 + 135.0 + 218.0, abs=1e-9)
    assert frames["home"]["student"][1][2] == pytest.approx(147.0 + 150.0, abs=1e-9)
    assert_worst(frames, obs, lambda q: chain(FIG, q), unit=0.001)
    assert frames["worst"]["error"]["position"] < 0.01      # 5 mm of a2, not 1000 times the arm


def test_reference_frames_of_standard_and_modified_rows():
    """reference_frames against a chain written here (standard) and PyKDL's DH_Craig1989
    (modified), with signs."""
    rng = np.random.default_rng(8)
    q = rng.uniform(-PI, PI, 5)
    table = dict(a=list(rng.uniform(-0.2, 0.2, 5)), alpha=list(rng.uniform(-PI, PI, 5)),
                 d=list(rng.uniform(-0.2, 0.2, 5)), theta=list(rng.uniform(-PI, PI, 5)))
    signs = (1, -1, 1, -1, 1)
    rows = [{"row": i + 1, "sign": signs[i], "form": "standard", "a": table["a"][i], "alpha": table["alpha"][i],
             "d": table["d"][i], "theta": table["theta"][i]} for i in range(5)]
    assert np.abs(arm_frames.reference_frames(rows, q) - chain(table, q, signs=signs)).max() < 1e-12
    bad = [dict(r) for r in rows]
    bad[2]["d"] = None
    assert arm_frames.reference_frames(bad, q) is None
    assert arm_frames.reference_frames(rows[:4], q) is None
    from kdl_ref import table_frames
    modified = [dict(r, form="modified") for r in rows]
    expected = table_frames(table, q, craig=True, signs=signs)
    assert np.abs(arm_frames.reference_frames(modified, q) - expected).max() < 1e-12


def test_home_rotations_not_finite_are_null_and_read_back_as_nan(readings):
    """The template's rotmat2q at home gives NaN rotations: the poses keep their origins, the
    rotations are null (the JSON has no NaN), and read back as NaN."""
    obs = observe(readings, FIG)
    home = chain(FIG, np.zeros(5))
    home[3:, :3, :3] = np.nan
    frames = arm_frames.frames_json("5b", obs, home, None, failed=False)
    text = json.dumps(frames, allow_nan=False)
    assert frames["home"]["student"][4][3:] == [None] * 4
    assert frames["home"]["student"][4][:3] == pytest.approx([0, 0, 0.655], abs=1e-12)
    back = arm_frames.read_frames(json.loads(text))
    assert np.isnan(back.home.student[4, :3, :3]).all() and np.isfinite(back.home.student[:3]).all()
    assert np.abs(back.home.student[4, :3, 3] - home[4, :3, 3]).max() < 1e-12
    assert back.home.drawn == [1, 2, 3, 4, 5]
    assert back.worst.label == frames["worst"]["label"]
    assert np.abs(back.worst.reference - chain(FIG, back.worst.q)).max() < 1e-9


def test_without_home_frames_a_reading_at_zero_is_home(readings):
    obs = observe(readings, FIG) + [("zeros", np.zeros(5), chain(FIG, np.zeros(5)))]
    frames = arm_frames.frames_json("5b", obs, None, None)
    assert_poses(frames["home"]["student"], chain(FIG, np.zeros(5)))
    frames = arm_frames.frames_json("5b", observe(readings, FIG), None, None)
    assert frames["home"] is None and frames["worst"] is not None


def test_no_frames_and_bad_input():
    assert arm_frames.frames_json("5b", [("a", np.zeros(5), None)], None, None) is None
    with pytest.raises(ValueError):
        arm_frames.frames_json("5c", [], None, None)
    with pytest.raises(ValueError):
        arm_frames.frames_json("5b", [("a", np.zeros(5), np.eye(4))], None, None)
    with pytest.raises(ValueError):
        arm_frames.frames_json("5b", [], np.zeros((4, 3)), None)


@pytest.mark.parametrize("obj", [None, 3, "x", [], {}, {"frames": None}, {"home": None, "worst": None},
                                 {"home": {"q": [0, 0, 0, 0], "student": [[0, 0, 0, 0, 0, 0, 1]] * 5}},
                                 {"home": {"q": [0, 0, 0, 0, "x"], "student": [[0, 0, 0, 0, 0, 0, 1]] * 5}},
                                 {"home": {"q": [0] * 5, "student": [["a"] * 7] * 5}},
                                 {"worst": {"q": [0] * 5, "student": "x"}}])
def test_read_frames_of_nothing_usable_is_none(obj):
    assert arm_frames.read_frames(obj) is None


def test_read_frames_is_tolerant():
    """A malformed pose is NaN, an unknown key ignored, a unit other than 1 or 0.001 is 1, a
    quaternion of any length normalised, a --json part read through its "frames"."""
    good = [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 2.0]
    obj = {"unit": 7, "reference_from": "elsewhere", "extra": 1,
           "home": {"q": [0] * 5, "student": [good, "x", [1, 2], [0, 0, True, 0, 0, 0, 1], good],
                    "reference": [good] * 5, "error": {"position": "far", "angle": float("inf")}}}
    back = arm_frames.read_frames({"part": "q5b", "frames": obj})
    assert back.unit == 1.0 and back.reference_from == "model" and back.worst is None
    h = back.home
    assert h.label == "home" and h.position_error is None and h.angle_error is None
    assert np.allclose(h.student[0], np.array([[1, 0, 0, 0.1], [0, 1, 0, 0.2], [0, 0, 1, 0.3], [0, 0, 0, 1]]))
    assert np.isnan(h.student[1, :3]).all()
    assert h.student[2, :2, 3].tolist() == [1, 2] and np.isnan(h.student[2, 2, 3])
    assert np.isnan(h.student[2, :3, :3]).all()
    assert np.isnan(h.student[3, 2, 3]) and h.drawn == [1, 5]
    part = ck.PartResult("q5b", True, ["A1"], [], frames=obj)
    assert arm_frames.read_frames(part).home.drawn == [1, 5]
    assert part.to_json()["frames"] is obj
    assert "frames" not in ck.PartResult("q4_zyx", True, ["/q"], [], frames=obj).to_json()
