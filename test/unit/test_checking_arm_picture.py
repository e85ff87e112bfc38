"""Tests of cw1.checking.arm_picture (a Q5 part's picture) and of the checker's report linking it.

The frames come from a standard-DH chain written out in dh_tables.py, with the mistakes typed in
here; the caption's numbers (how far a frame is displaced, how far it is turned) are worked out
here from the tables, not from the code under test.  The PNG's size is read from its header by
the test itself.
"""
import math
import os
import struct

import numpy as np
import pytest

from cw1 import checking as ck
from cw1.checking import arm_frames, arm_picture, feedback, source_lines
from cw1.models import YOUBOT_5B
from dh_tables import FIG, chain, edit
from cw1_ros.checker.report import CheckRun, write_report

PI = math.pi
SIGNS = "every joint turns the other way: θi − qi where the table has θi + qi"
@pytest.fixture(scope="module")
def readings():
    return ck.kinematics_readings(YOUBOT_5B.lower, YOUBOT_5B.upper, seed=5)


def part_of(readings, table, signs=(1,) * 5, scale=1.0, home_edit=None, frames_edit=None):
    """(checks, table JSON, frames JSON) of a 5b node with this table, as the checker makes them;
    frames_edit(F) changes the frames of every reading (home too)."""
    edit_all = frames_edit or (lambda F: F)
    obs = [(lb, q, edit_all(chain(table, q, signs, scale))) for lb, q in readings]
    home = edit_all(chain(table, np.zeros(5), signs, scale))
    if home_edit:
        home_edit(home)
    checks = ck.grade_5b("Q5b", obs, home=home[:, :3, 3])
    failed = checks[0].status != ck.PASS
    notes, tab = ck.frames_diagnosis("5b", obs, home=home[:, :3, 3], failed=failed)
    for c in checks:
        if c.status != ck.PASS and notes:
            c.diagnosis = "; ".join(notes)
    return checks, tab, arm_frames.frames_json("5b", obs, home, tab, failed=failed)


def header_size(path):
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def test_the_picture_of_d1_wrong_and_every_joint_backwards(readings, tmp_path):
    """The PNG has its size (from its header) and stays small; the caption names the table's
    causes in the report's words (the source line left out) with what the frames show: A1 72 mm
    low (0.147 - 0.075), A5 18 mm low against A4 (0.218 - 0.2), then the worst reading."""
    wrong = edit(FIG, d={0: 0.075, 4: 0.2})
    _, table, frames = part_of(readings, wrong, signs=(-1,) * 5)
    d1 = "d1 = 0.075 m; the figure's is 0.147 m"
    assert table["causes"] == [SIGNS, d1, "d5 = 0.2 m; the figure's is 0.218 m"]
    line = source_lines.SourceLine("/ws/src/cw1q5/src/cw1q5b_node.py", 21, "'d': [0.075, 0.0, 0.0, 0.0, 0.2],")
    pointed = source_lines.annotate(table, [line if d["param"] == "d" else None for d in table["differences"]])
    assert pointed["causes"][1] == d1 + " — cw1q5b_node.py line 21: `'d': [0.075, 0.0, 0.0, 0.0, 0.2],`"
    path = str(tmp_path / "q5b.png")
    lines = arm_picture.draw_part(frames, pointed, path, text=["Q5b: 5b geometry (a) failed"])
    assert header_size(path) == arm_picture.SIZE == (960, 720)
    assert os.path.getsize(path) <= 90 * 1024          # quantised with Pillow, else drawn without antialiasing
    assert lines[:4] == ["Q5b: 5b geometry (a) failed", SIGNS, d1 + ": your A1 is 72 mm low",
                         "d5 = 0.2 m; the figure's is 0.218 m: your A5 is 18 mm low relative to your A4"]
    worst = frames["worst"]
    gaps = [np.linalg.norm(np.array(s[:3]) - np.array(r[:3])) for s, r in zip(worst["student"], worst["reference"])]
    k = int(np.argmax(gaps))
    assert lines[4].startswith("the worst reading, %s (q = " % worst["label"])
    assert lines[4].endswith(": your A%d is %.3g m from the reference's" % (k + 1, gaps[k]))
    assert lines[5].startswith("the reference: the nearest DH table that level (a) accepts")
    assert all("array(" not in ln and "np." not in ln for ln in lines)
    data, again = arm_picture.render(frames, pointed, ["Q5b: 5b geometry (a) failed"])
    assert again == lines and arm_picture.png_size(data) == arm_picture.SIZE


def test_what_the_picture_shows_of_a_twist_a_theta_offset_and_a_length(readings):
    """alpha2 = 0.1 turns A2 about its own x axis by 0.1 rad; a theta3 offset of 0.3 turns A3
    about A2's z axis by 0.3 rad; a2 = 0.16 alone moves A2 5 mm up (the arm stands at home)."""
    for change, shown in (({"alpha": {1: 0.1}}, "your A2 is turned %.3g deg about its own x axis" % math.degrees(0.1)),
                          ({"theta": {2: 0.3}}, "your A3 is turned %.3g deg about the z axis of your A2"
                           % math.degrees(0.3)),
                          ({"a": {1: 0.16}}, "your A2 is 5 mm high")):
        _, table, frames = part_of(readings, edit(FIG, **change))
        assert len(table["causes"]) == 1, table["causes"]
        assert arm_picture.caption(frames, table)[0] == table["causes"][0] + ": " + shown


def test_nothing_is_guessed_where_the_rule_does_not_fit(readings):
    """Two link parameters of one row wrong: neither is attributed a displacement; a joint's
    sense is shown by no frame at home: its cause stands alone."""
    _, table, frames = part_of(readings, edit(FIG, a={1: 0.16}, alpha={1: 0.1}))
    assert sorted(arm_picture.caption(frames, table)[:2]) == sorted(table["causes"])
    _, table, frames = part_of(readings, FIG, signs=(1, 1, -1, 1, 1))
    assert arm_picture.caption(frames, table)[0] == table["causes"][0]
    assert not arm_picture.caption(frames, table)[0].endswith(("low", "high"))


def test_millimetres_are_drawn_at_a_thousandth(readings, tmp_path):
    _, table, frames = part_of(readings, edit(FIG, a={1: 0.150}), scale=1000.0)
    lines = arm_picture.caption(frames, table)
    assert lines[0] == table["causes"][0] + ": yours are drawn at 1/1000"
    assert lines[1] == "a2 = 0.15 m; the figure's is 0.155 m: your A2 is 5 mm low"
    assert sum("1/1000" in ln for ln in lines) == 1
    path = str(tmp_path / "mm.png")
    arm_picture.draw_part(frames, table, path)
    assert header_size(path) == arm_picture.SIZE


def test_frames_without_finite_rotations_are_drawn_without_axes(readings):
    def nan_rotations(home):
        home[3:, :3, :3] = np.nan
    _, table, frames = part_of(readings, edit(FIG, d={0: 0.075}), home_edit=nan_rotations)
    lines = arm_picture.caption(frames, table)
    assert "home: your A4, A5 drawn without axes (rotations not finite)" in lines
    assert lines[0] == "d1 = 0.075 m; the figure's is 0.147 m: your A1 is 72 mm low"
    data, _ = arm_picture.render(frames, table)
    assert arm_picture.png_size(data) == arm_picture.SIZE


def test_frames_without_rotation_keep_base_links_axes(readings):
    def no_rotation(F):
        F[:3, :3, :3] = np.eye(3)
        return F
    _, table, frames = part_of(readings, FIG, frames_edit=no_rotation)
    assert table["causes"][0] == "frames published without rotation (identity quaternions): frames 1, 2, 3"
    assert arm_picture.caption(frames, table)[0] == table["causes"][0] + ": your A1, A2, A3 have base_link's axes"


def test_a_passing_part_with_the_callers_words(readings):
    """A theta1 offset (level (a) passes): the caller's words first, the reference is the model."""
    _, table, frames = part_of(readings, edit(FIG, theta={0: PI / 2}))
    lines = arm_picture.caption(frames, table, ["5b model (b): at q1 = 0 the arm's plane is at azimuth 90 deg"])
    assert lines[0] == "5b model (b): at q1 = 0 the arm's plane is at azimuth 90 deg"
    assert lines[-1] == "the reference: this package's model (level (b))"
    thumb = arm_picture.thumbnail(frames)
    assert arm_picture.png_size(thumb) == arm_picture.THUMBNAIL_SIZE
    assert len(thumb) <= 30 * 1024


def test_a_callers_line_that_only_joins_the_tables_causes_is_not_said_twice(readings):
    """A check's cause is often the table's causes joined by "; " (with their source lines): the
    caption names each cause once, on its own line; a caller's line with words of its own stays."""
    wrong = edit(FIG, d={0: 0.075, 4: 0.2})
    _, table, frames = part_of(readings, wrong)
    pointer = " — cw1q5b_node.py line %d: `'d': [0.075, 0.0, 0.0, 0.0, 0.2],`"
    table["causes"] = [table["causes"][0] + pointer % 21, table["causes"][1] + pointer % 21]
    joined = "; ".join(table["causes"])
    lines = arm_picture.caption(frames, table, [joined])
    assert joined not in lines
    assert [line.split(":")[0] for line in lines[:2]] == ["d1 = 0.075 m; the figure's is 0.147 m",
                                                          "d5 = 0.2 m; the figure's is 0.218 m"]
    own = joined + "; frame 5 is 0.018 m from arm_link_ee"
    assert arm_picture.caption(frames, table, [own])[0] == own


def test_no_frames_no_picture(tmp_path):
    path = str(tmp_path / "none.png")
    assert arm_picture.draw_part(None, None, path) == []
    assert arm_picture.draw_part({"home": None, "worst": None}, None, path) == []
    assert not os.path.exists(path)
    assert arm_picture.caption({}) == []
    for bad in (None, {}):
        with pytest.raises(ValueError):
            arm_picture.render(bad)
        with pytest.raises(ValueError):
            arm_picture.thumbnail(bad)
    with pytest.raises(ValueError):
        arm_picture.png_size(b"GIF89a")


def test_the_checkers_report_links_the_picture_of_a_failing_part_only(readings, tmp_path):
    """A failing 5b part gets <report stem>_q5b.png beside the report, linked from its block with
    its caption; the passing 5d part (or a part without frames) gets none."""
    checks, table, frames = part_of(readings, edit(FIG, d={0: 0.075}))
    _, ok_table, ok_frames = part_of(readings, FIG)
    run = CheckRun(parts=[ck.PartResult("q5b", True, ["arm5b_link_%d" % i for i in range(1, 6)], checks,
                                        table=table, frames=frames),
                          ck.PartResult("q5d", True, ["arm5d_link_%d" % i for i in range(1, 6)],
                                        [ck.Check("Q5d", "5d DH frames (a)", ck.PASS, "fine")], table=ok_table,
                                        frames=ok_frames)],
                   command="check_submission.py --q5b --q5d")
    report = tmp_path / "alice.md"
    write_report(str(report), run)
    text = report.read_text()
    assert header_size(str(tmp_path / "alice_q5b.png")) == arm_picture.SIZE
    assert not (tmp_path / "alice_q5d.png").exists()
    assert "](alice_q5b.png)" in text and "alice_q5d.png" not in text
    block = text[text.index("## Q5b: fail"):text.index("## Q5d")]
    assert "![Q5b: your frames beside the reference's" in block
    assert "- d1 = 0.075 m; the figure's is 0.147 m: your A1 is 72 mm low" in block
    # the same causes as the report's: each of the part's causes opens a line of the caption
    caption = block[block.index("What the picture"):].splitlines()
    for cause in feedback.part_causes(run.parts[0]):
        if cause.text and not cause.advice:
            assert any(ln.startswith("- " + source_lines.strip_pointer(cause.text)) for ln in caption), cause.text
            assert cause.text in block[:block.index("![")]


def test_a_5d_part_off_the_joint_positions_gets_a_picture(tmp_path):
    """Level (a) passes with frame 5 at arm_link_5 (advice at level (b)): the picture, its
    caption led by the advice, the reference the 5d model."""
    arm = ck.reference_arm(str(__import__("pathlib").Path(__file__).resolve().parents[2] / "urdf"
                               / "youbot_arm.urdf.xacro"))
    readings = ck.kinematics_readings(arm.chain.lower, arm.chain.upper, seed=5, arm=arm)
    link5 = arm.model.__class__(name="link5", joint_names=arm.model.joint_names, a=arm.model.a, alpha=arm.model.alpha,
                                d=list(arm.model.d[:4]) + [0.130], theta=arm.model.theta, polarity=arm.model.polarity,
                                offset=arm.model.offset, source="test")
    from cw1 import dh
    obs = [(lb, q, dh.fkine(link5, q)) for lb, q in readings]
    home = dh.fkine(link5, np.zeros(5))
    checks = ck.grade_5d("Q5d", arm, obs, home=home)
    assert [c.status for c in checks] == [ck.PASS, ck.ADVICE]
    _, table = ck.frames_diagnosis("5d", obs, arm, home=home, failed=False)
    frames = arm_frames.frames_json("5d", obs, home, table, arm, failed=False)
    assert frames["reference_from"] == "model"
    run = CheckRun(parts=[ck.PartResult("q5d", True, ["arm5d_link_%d" % i for i in range(1, 6)], checks,
                                        table=table, frames=frames)])
    write_report(str(tmp_path / "bob.md"), run)
    text = (tmp_path / "bob.md").read_text()
    assert header_size(str(tmp_path / "bob_q5d.png")) == arm_picture.SIZE
    advice = checks[1].diagnosis or checks[1].summary
    assert "- %s" % advice in text
    assert "your A5 is 55 mm from the reference's" in text        # 0.185 - 0.130 along joint 5's axis
