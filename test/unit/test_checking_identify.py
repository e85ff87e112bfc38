"""Tests of cw1.checking.identify: the DH table a node implements, read off its frames.

Every frame here comes from PyKDL (Debian's python3-pykdl), an independent forward kinematics:
``PyKDL.Frame.DH(a, alpha, d, theta)`` is the standard link Rz(theta) Tz(d) Tx(a) Rx(alpha) and
``PyKDL.Frame.DH_Craig1989(a, alpha, d, theta)`` the modified one Rx(alpha) Tx(a) Rz(theta) Tz(d),
composed here from base_link.  Random tables are seeded; noise-free frames must give every
parameter to 1e-9, frames rounded to float32 to 1e-5.
"""
import math

import numpy as np
import pytest

from cw1 import checking as ck
from cw1.checking.identify import DEGREES, identify_table
from kdl_ref import PyKDL, kdl_frames, table_frames

PI = math.pi
# the coursework figure's table (standard DH), typed in here
FIG = dict(a=[0, 0.155, 0.135, 0, 0], alpha=[-PI / 2, 0, 0, -PI / 2, 0], d=[0.147, 0, 0, 0, 0.218],
           theta=[0, -PI / 2, 0, -PI / 2, 0])


def readings(n=30, seed=0, spread=PI):
    return np.random.default_rng(seed).uniform(-spread, spread, (n, 5))


def observe(Q, frames):
    return [("random %d" % k, q, frames(q)) for k, q in enumerate(Q)]


def random_table(rng):
    t = dict(a=rng.uniform(0.02, 0.3, 5) * rng.choice([-1, 1], 5), alpha=rng.uniform(-3.0, 3.0, 5),
             d=rng.uniform(-0.3, 0.3, 5), theta=rng.uniform(-3.0, 3.0, 5))
    return {k: v.tolist() for k, v in t.items()}


def angle_gap(x, y):
    return abs(math.remainder(x - y, 2 * PI))


def assert_params(row, table, i, tol):
    assert abs(row.a - table["a"][i]) <= tol, (row, table)
    assert abs(row.d - table["d"][i]) <= tol, (row, table)
    assert angle_gap(row.alpha, table["alpha"][i]) <= tol, (row, table)
    assert angle_gap(row.theta, table["theta"][i]) <= tol, (row, table)
    assert -PI < row.alpha <= PI and -PI < row.theta <= PI


# ------------------------------------------------------------------------------------------
# random tables of both conventions
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_random_standard_tables_noise_free(seed):
    rng = np.random.default_rng(100 + seed)
    table = random_table(rng)
    signs = rng.choice([-1, 1], 5).tolist()
    Q = readings(seed=seed)
    found = identify_table(observe(Q, lambda q: table_frames(table, q, signs=signs)))
    assert found.unit == 1.0 and found.readings == len(Q)
    for i, row in enumerate(found.rows):
        assert (row.row, row.form, row.convention, row.joint, row.sign, row.scale) == (
            i + 1, "standard", "standard", "arm_joint_%d" % (i + 1), signs[i], 1.0)
        assert_params(row, table, i, 1e-9)
        assert row.position <= 1e-9 and row.angle <= 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_random_modified_tables_noise_free(seed):
    rng = np.random.default_rng(200 + seed)
    table = random_table(rng)
    signs = rng.choice([-1, 1], 5).tolist()
    found = identify_table(observe(readings(seed=seed), lambda q: table_frames(table, q, craig=True, signs=signs)))
    for i, row in enumerate(found.rows):
        assert (row.form, row.joint, row.sign) == ("modified", "arm_joint_%d" % (i + 1), signs[i])
        assert_params(row, table, i, 1e-9)
    assert found.convention == "modified"


@pytest.mark.parametrize("craig", [False, True], ids=["standard", "modified"])
@pytest.mark.parametrize("seed", range(4))
def test_random_tables_float32_frames(seed, craig):
    rng = np.random.default_rng(300 + seed)
    table = random_table(rng)
    found = identify_table(observe(readings(seed=seed), lambda q: table_frames(table, q, craig=craig)
                                   .astype(np.float32).astype(float)))
    for i, row in enumerate(found.rows):
        assert row.form == ("modified" if craig else "standard")
        assert_params(row, table, i, 1e-5)
        assert row.position <= 1e-5 and row.angle <= 1e-5


def test_the_figure_at_the_checkers_readings():
    arm = ck.reference_arm(str(__import__("pathlib").Path(__file__).resolve().parents[2]
                               / "urdf" / "youbot_arm.urdf.xacro"))
    R = ck.kinematics_readings(arm.chain.lower, arm.chain.upper, seed=3, arm=arm)
    found = identify_table([(lb, q, table_frames(FIG, q)) for lb, q in R])
    assert [r.form for r in found.rows] == ["standard"] * 5
    for i, row in enumerate(found.rows):
        assert_params(row, FIG, i, 1e-9)
    assert found.convention == "standard"


# ------------------------------------------------------------------------------------------
# degenerate cases
# ------------------------------------------------------------------------------------------
def test_alpha_zero_a_zero_row_reads_as_standard_with_both_forms():
    # row 5 of the figure: a = 0, alpha = 0: Rz(theta) Tz(d) is both forms
    found = identify_table(observe(readings(), lambda q: table_frames(FIG, q)))
    assert found.rows[4].form == "standard" and found.rows[4].both_forms
    assert not any(r.both_forms for r in found.rows[:4])
    # a modified table's row 1 (alpha0 = a0 = 0) is the same transform as standard: read as standard
    craig = dict(a=[0, 0, 0.155, 0.135, 0], alpha=[0, -PI / 2, 0, 0, -PI / 2], d=[0.147, 0, 0, 0, 0.218],
                 theta=[0, -PI / 2, 0, -PI / 2, 0])
    found = identify_table(observe(readings(), lambda q: table_frames(craig, q, craig=True)))
    assert [r.form for r in found.rows] == ["standard", "modified", "modified", "modified", "modified"]
    assert found.rows[0].both_forms and found.convention == "modified"
    for i, row in enumerate(found.rows):
        assert_params(row, craig, i, 1e-9)


def test_alpha_pi_a_zero_row_reads_as_standard_turning_with_q():
    # Rz(theta0 + q) Tz(d) Rx(pi) is also Rx(pi) Tz(-d) Rz(-theta0 - q): the standard reading wins
    table = dict(FIG, alpha=[-PI / 2, 0, 0, -PI / 2, PI])
    row = identify_table(observe(readings(), lambda q: table_frames(table, q))).rows[4]
    assert (row.form, row.sign, row.both_forms) == ("standard", 1, True)
    assert angle_gap(row.alpha, PI) <= 1e-9 and -PI < row.alpha <= PI


def test_parallel_consecutive_axes_tell_the_forms_apart():
    # alpha = 0 with a != 0 (rows 2 and 3 of the figure): Rz(q) Tx(a) is not Tx(a) Rz(q)
    std = identify_table(observe(readings(), lambda q: table_frames(FIG, q))).rows
    mod = identify_table(observe(readings(), lambda q: table_frames(FIG, q, craig=True))).rows
    for i in (1, 2):
        assert (std[i].form, std[i].both_forms) == ("standard", False)
        assert (mod[i].form, mod[i].both_forms) == ("modified", False)
        assert abs(std[i].a - FIG["a"][i]) <= 1e-9 and abs(mod[i].a - FIG["a"][i]) <= 1e-9


def test_theta_offset_of_a_row_on_the_previous_z_axis_is_the_frames_own_x():
    # alpha = a = 0: the x axis of frame 5 is the node's own choice; the offset read is that one
    for th5 in (0.7, PI, -2.5):
        table = dict(FIG, theta=[0, -PI / 2, 0, -PI / 2, th5])
        row = identify_table(observe(readings(), lambda q: table_frames(table, q))).rows[4]
        assert angle_gap(row.theta, th5) <= 1e-9 and -PI < row.theta <= PI


def test_frames_without_rotation():
    def no_rotation(q):
        F = table_frames(FIG, q)
        F[:3, :3, :3] = np.eye(3)
        return F
    rows = identify_table(observe(readings(), no_rotation)).rows
    assert [r.form for r in rows[:3]] == ["no rotation"] * 3
    assert rows[3].form == "not DH"                      # frame 4 after frames without rotation
    assert rows[4].form == "standard" and abs(rows[4].d - 0.218) <= 1e-9
    assert rows[0].joint is None and rows[0].sign == 0 and rows[0].a is None


def test_frames_not_rigid():
    def scaled(q):
        F = table_frames(FIG, q)
        F[1, :3, :3] *= 1.01
        return F
    rows = identify_table(observe(readings(), scaled)).rows
    assert rows[1].form == "not rigid" and rows[1].a is None
    assert rows[0].form == "standard"


def test_fixed_row():
    # frame 5 fed a constant (a gripper joint's position): no joint drives row 5
    found = identify_table(observe(readings(), lambda q: table_frames(FIG, np.append(q[:4], 0.0113), drivers=range(5))))
    row = found.rows[4]
    assert (row.form, row.joint, row.sign, row.convention) == ("fixed", None, 0, "standard")
    assert abs(row.theta - 0.0113) <= 1e-9 and abs(row.d - 0.218) <= 1e-9


def test_millimetres():
    mm = {k: [v * 1000 for v in FIG[k]] if k in ("a", "d") else FIG[k] for k in FIG}
    found = identify_table(observe(readings(), lambda q: table_frames(mm, q)))
    assert found.unit == 0.001
    for i, row in enumerate(found.rows):
        assert (row.form, row.convention) == ("millimetres", "standard")
        assert_params(row, FIG, i, 1e-9)                 # lengths given in metres


def test_readings_treated_as_degrees():
    rows = identify_table(observe(readings(), lambda q: table_frames(FIG, q, scale=PI / 180))).rows
    assert all(r.scale == DEGREES and r.form == "standard" and r.sign == 1 for r in rows)
    assert [r.joint for r in rows] == ["arm_joint_%d" % i for i in range(1, 6)]


def test_a_frame_driven_by_another_joint():
    rows = identify_table(observe(readings(), lambda q: table_frames(FIG, q, drivers=(0, 1, 2, 4, 4)))).rows
    assert [r.joint for r in rows] == ["arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_5", "arm_joint_5"]
    assert rows[3].joints == (4,) and rows[3].form == "standard"


def test_a_frame_turned_by_two_readings_together():
    # a base row Rz(q1) Tz(0.072) before the figure's row 1 fed q2: frame 1 turns with q1 + q2
    def frames(q):
        return kdl_frames([PyKDL.Frame.DH(0, 0, 0.072, q[0]) * PyKDL.Frame.DH(0, -PI / 2, 0.075, q[1])]
                          + [PyKDL.Frame.DH(FIG["a"][i], FIG["alpha"][i], FIG["d"][i], FIG["theta"][i] + q[i])
                             for i in range(1, 5)])
    row = identify_table(observe(readings(), frames)).rows[0]
    assert (row.joint, row.joints, row.signs, row.form) == ("several", (0, 1), (1, 1), "standard")
    assert abs(row.d - 0.147) <= 1e-9


def test_a_frame_that_depends_on_two_readings_without_one_rotation():
    # two links in one frame (a frame left out): Rz(q4) M Rz(q5) with M tilting the axis
    def frames(q):
        links = [PyKDL.Frame.DH(FIG["a"][i], FIG["alpha"][i], FIG["d"][i], FIG["theta"][i] + q[i]) for i in range(3)]
        links.append(PyKDL.Frame.DH(0, -PI / 2, 0, -PI / 2 + q[3]) * PyKDL.Frame.DH(0, 0, 0.218, q[4]))
        links.append(PyKDL.Frame.DH(0, 0, 0.05, 0.0))
        return kdl_frames(links)
    rows = identify_table(observe(readings(40), frames)).rows
    assert (rows[3].form, rows[3].joint, rows[3].joints) == ("not DH", "several", (3, 4))
    assert rows[4].form == "fixed"


def test_non_finite_frames_are_left_out():
    Q = readings()
    obs = observe(Q, lambda q: table_frames(FIG, q))
    obs[3] = (obs[3][0], obs[3][1], np.full((5, 4, 4), np.nan))
    obs.append(("no frames", np.ones(5), None))
    found = identify_table(obs)
    assert found.readings == len(Q) and all(r.readings == len(Q) - 1 for r in found.rows)
    assert [r.form for r in found.rows] == ["standard"] * 5
    nan = [(lb, q, np.full((5, 4, 4), np.nan)) for lb, q, _ in obs[:3]]
    assert [r.form for r in identify_table(nan).rows] == ["no frames"] * 5
    with pytest.raises(ValueError, match="no observation has frames"):
        identify_table([("home", np.zeros(5), None)])
    with pytest.raises(ValueError, match=r"expected q of shape \(5,\)"):
        identify_table([("home", np.zeros(4), np.zeros((5, 4, 4)))])


def test_row_json():
    rows = identify_table(observe(readings(), lambda q: table_frames(FIG, q, signs=(1, -1, 1, 1, 1)))).to_json()
    assert [r["row"] for r in rows] == [1, 2, 3, 4, 5]
    assert set(rows[0]) == {"row", "joint", "sign", "form", "a", "alpha", "d", "theta", "residual", "scale"}
    assert rows[1]["joint"] == "arm_joint_2" and rows[1]["sign"] == -1 and type(rows[1]["sign"]) is int
    assert rows[2]["a"] == pytest.approx(0.135, abs=1e-12) and type(rows[2]["a"]) is float
    assert set(rows[0]["residual"]) == {"position", "angle"}
    assert rows[0]["residual"]["position"] <= 1e-12


@pytest.mark.parametrize("name, frames", [
    ("all zeros", lambda q: np.zeros((5, 4, 4))),
    ("1e300 everywhere", lambda q: np.full((5, 4, 4), 1e300)),
    ("a scaled rotation", lambda q: table_frames(FIG, q) * np.array([1.0, 1.0, 1.0, 1.0])[:, None] * 3.0),
])
def test_hostile_frames_are_not_rigid_rows_without_errors(name, frames):
    with np.errstate(all="raise"):              # no warning escapes either
        found = identify_table(observe(readings(), frames))
    assert [r.form for r in found.rows] == ["not rigid"] * 5
    rows = found.to_json()
    assert all(r["a"] is None and r["residual"] == {"position": None, "angle": None} for r in rows)


def test_a_frame_turning_about_another_axis_than_z():
    # URDF-style link frames: joint 2 turns about y, so no DH form fits, but the reading is found
    def frames(q):
        links = [PyKDL.Frame.DH(FIG["a"][i], FIG["alpha"][i], FIG["d"][i], FIG["theta"][i] + q[i]) for i in range(5)]
        links[1] = PyKDL.Frame(PyKDL.Rotation.RotY(q[1]), PyKDL.Vector(0.033, 0, 0.019))
        return kdl_frames(links)
    rows = identify_table(observe(readings(), frames)).rows
    assert (rows[1].form, rows[1].joint, rows[1].a) == ("not DH", "arm_joint_2", None)
    assert rows[0].form == "standard"


def test_a_reading_fed_twice():
    # theta3 = theta + q3 + q3 (the reading added in the table and again in the loop)
    rows = identify_table(observe(readings(), lambda q: table_frames(FIG, q, signs=(1, 1, 2, 1, 1)))).rows
    assert (rows[2].joint, rows[2].joints, rows[2].signs, rows[2].form) == ("several", (2, 2), (1, 1), "standard")
    assert abs(rows[2].a - 0.135) <= 1e-9 and rows[1].joint == "arm_joint_2"
