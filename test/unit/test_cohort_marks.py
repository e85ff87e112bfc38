"""cw1.cohort: the rubric, marks, the checker's result, statuses (no ROS, no master)."""
import json
import re

import numpy as np
import pytest

import result_fixtures as F
from cw1 import checking as ck
from cw1.checking import feedback
from cw1.cohort import results, rubric as rb, summary
from cw1.cohort.rubric import format_marks, load_rubric, parse_text

GOOD = """
schema: 1
name: a test rubric
nodes:
  q4: {package: cw1q4, file: cw1q4_node, build: [cw1q4_srv, cw1q4], rotmat: true}
  q5b: {package: cw1q5, file: cw1q5b_node}
parts:
  q4_zyx: {identity: 2, random: 8}
  q4_rotmat: {identity: 1}
  q5b: {5b geometry (a): 10, 5b model (b): {marks: 4, advice: 0.5}}
"""


def test_default_rubric():
    r = load_rubric()
    assert r.total == 100 and r.warnings == []
    assert r.packages == ("cw1q4", "cw1q4_srv", "cw1q5")
    assert r.part_keys == ("q4_zyx", "q4_rodrigues", "q5b", "q5d")
    assert [(n.part, n.package, n.file, n.build) for n in r.nodes] == [
        ("q4", "cw1q4", "cw1q4_node", ("cw1q4_srv", "cw1q4")), ("q5b", "cw1q5", "cw1q5b_node", ("cw1q5",)),
        ("q5d", "cw1q5", "cw1q5d_node", ("cw1q5",))]
    assert {p: r.part_total(p) for p in r.part_keys} == {"q4_zyx": 25, "q4_rodrigues": 25, "q5b": 25, "q5d": 25}
    for part, checks in r.parts.items():
        assert set(checks) <= set(rb.KNOWN_CHECKS[part])


def test_another_years_layout():
    text = """schema: 1
nodes:
  q4: {package: cw1q4, file: cw1q4_node, build: [cw1q4_srv, cw1q4], rotmat: true}
  q5b: {package: cw1q5c, file: cw1q5c_node}
  q5d: {package: cw1q5d, file: cw1q5d_node}
parts:
  q4_zyx: {random: 5}
  q4_rotmat: {random: 5}
  q5b: {frames found: 5}
  q5d: {frames found: 5}
"""
    r = parse_text(text, "old.yaml")
    assert r.packages == ("cw1q4", "cw1q4_srv", "cw1q5c", "cw1q5d")
    assert r.part_keys == ("q4_zyx", "q4_rodrigues", "q4_rotmat", "q5b", "q5d")
    assert r.warnings == ["old.yaml: parts.q4_rodrigues: the part has no marks"]


@pytest.mark.parametrize("change,message", [
    (("schema: 1", "schema: 2"), "schema must be 1, got 2"),
    (("rotmat: true}", "rotmat: yes please}"), "nodes.q4.rotmat: expected true or false"),
    (("file: cw1q4_node,", "file: cw1q4_node.py,"), "nodes.q4.file: expected a program name without .py"),
    (("package: cw1q5,", "package: cw1 q5,"), "nodes.q5b.package: expected a ROS package name"),
    (("identity: 2,", "identity: -2,"), "parts.q4_zyx.identity: expected a number of marks >= 0, got -2"),
    (("advice: 0.5", "advice: 2"), "parts.q5b.5b model (b).advice: expected a fraction from 0 to 1, got 2"),
    (("q4_rotmat:", "q4_euler:"), "parts.q4_euler: unknown part"),
    (("  q5b: {package", "  q6: {package"), "nodes.q6: unknown part"),
    (("name: a test rubric", "name: a\nmarks: 3"), "unknown key marks"),
    (("build: [cw1q4_srv, cw1q4]", "build: [cw1q4_srv]"), "must name the node's own package cw1q4"),
    (("q4_zyx: {identity: 2, random: 8}", "q4_zyx: {identity: 2, random: 8\n"), "not valid YAML"),
])
def test_bad_rubrics(change, message):
    text = GOOD.replace(*change)
    assert text != GOOD
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        parse_text(text, "r.yaml")


def test_rubric_part_without_node():
    with pytest.raises(ValueError, match="parts.q5d: no node answers this part"):
        parse_text(GOOD + "  q5d: {frames found: 1}\n", "r.yaml")
    with pytest.raises(ValueError, match="q4 with rotmat: true"):
        parse_text(GOOD.replace("rotmat: true", "rotmat: false"), "r.yaml")


def test_unknown_check_names_warn():
    r = parse_text(GOOD.replace("random: 8", "randum: 8"), "r.yaml")
    assert r.warnings[0] == ("r.yaml: parts.q4_zyx.randum: not a check name of the checker's q4_zyx part "
                             "(it earns nothing unless the checker reports it)")
    assert r.warnings[1:] == ["r.yaml: parts.q4_rodrigues: the part has no marks"]
    with pytest.raises(ValueError, match="cannot read the rubric"):
        load_rubric("/nonexistent/rubric.yaml")


def test_marks_of_a_part():
    r = parse_text(GOOD)
    part = {"part": "q5b", "verdict": "fail", "checks": [
        {"name": "5b geometry (a)", "status": "fail"}, {"name": "5b model (b)", "status": "advice"},
        {"name": "5b model (b)", "status": "pass"}]}                    # a repeated row counts once
    assert r.part_marks("q5b", part) == 2.0
    part["checks"][0]["status"] = "PASS"
    assert r.part_marks("q5b", part) == 12.0
    assert r.part_marks("q5b", dict(part, verdict="missing")) == 0.0
    assert r.part_marks("q5b", None) == 0.0
    assert r.part_marks("q4_zyx", {"verdict": "pass", "checks": [{"name": "identity", "status": "error"}]}) == 0


@pytest.mark.parametrize("value,text", [(25, "25"), (12.5, "12.5"), (1 / 3, "0.33"), (0, "0"), (99.999, "100"),
                                        (-0.0, "0")])
def test_format_marks(value, text):
    assert format_marks(value) == text


RESULT = {"schema": 1, "checker_version": "0.1.0+abc", "exit_status": 1, "future_key": [1, 2],
          "parts": [{"part": "q4_zyx", "verdict": "pass", "names": ["/quat2zyx"], "new": 1,
                     "checks": [{"name": "identity", "status": "pass", "detail": "", "cause": "", "extra": 2}]},
                    {"part": "q5d", "verdict": "missing", "names": [], "checks": []}],
          "processes": [{"command": "rosrun a b", "exit": 1, "first_error": "NameError"}], "errors": []}


def test_result_is_read_tolerantly():
    res = results.parse_result(json.loads(json.dumps(RESULT)))
    assert res.exit_status == 1 and set(res.parts) == {"q4_zyx", "q5d"} and res.checker_version == "0.1.0+abc"
    assert res.processes[0]["first_error"] == "NameError"


@pytest.mark.parametrize("change,message", [
    ({"schema": 2}, "has schema 2; this grader reads schema 1"),
    ({"exit_status": 3}, "exit_status 3"),
    ({"exit_status": True}, "exit_status True"),
    ({"parts": {}}, "parts is not a list"),
    ({"parts": [{"verdict": "pass"}]}, r"parts\[0\] has no part key"),
    ({"parts": [{"part": "q5b", "verdict": "ok"}]}, "part q5b has the verdict 'ok'"),
    ({"parts": [{"part": "q5b", "verdict": "pass", "checks": [{"status": "pass"}]}]}, "checks without names"),
])
def test_bad_results(change, message):
    bad = dict(RESULT, **change)
    with pytest.raises(ValueError, match=message):
        results.parse_result(bad)
    with pytest.raises(ValueError, match="not a JSON object"):
        results.parse_result([1])


def test_read_json_limits(tmp_path):
    p = tmp_path / "r.json"
    p.write_text(json.dumps(RESULT))
    assert results.read_result(str(p)).exit_status == 1
    with pytest.raises(ValueError, match="larger than 10 bytes"):
        results.read_json(str(p), limit=10)
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        results.read_json(str(p))


@pytest.mark.parametrize("args,status", [
    ((True, False, None, False, {}), "error"),
    ((False, True, True, False, {"q5b": "checked"}), "timeout"),
    ((False, False, False, False, {"q5b": "not built"}), "build_failed"),
    ((False, False, True, True, {"q5b": "not checked"}), "error"),
    ((False, False, True, False, {"q5b": "checked", "q5d": "missing"}), "partial"),
    ((False, False, True, False, {"q5b": "checked", "q4_zyx": "not built"}), "partial"),
    ((False, False, None, False, {"q5b": "no package"}), "partial"),
    ((False, False, True, False, {"q5b": "checked", "q5d": "checked"}), "graded"),
])
def test_status_rule(args, status):
    assert results.decide_status(*args) == status


def test_student_record_round_trip():
    rec = results.StudentRecord("123", "A B", ["x.zip"], status="partial", part_states={"q5b": "missing"})
    back = results.StudentRecord.from_json(json.loads(json.dumps(dict(rec.to_json(), later_key=1))))
    assert back == rec
    with pytest.raises(ValueError, match="unknown status"):
        results.StudentRecord.from_json(dict(rec.to_json(), status="great"))
    with pytest.raises(ValueError, match="not a student record"):
        results.StudentRecord.from_json({"schema": 9})


# ------------------------------------------------------------------------------------------
# Q5 by the DH table, "Rodrigues" by the rubric
# ------------------------------------------------------------------------------------------
def default_marks(part="q5b"):
    """The default rubric's numbers of a Q5 part: frames found, the table's groups, level (b)
    (0 for 5b: the package's own twist signs earn nothing; 3 for 5d, the joint positions)."""
    r = load_rubric()
    t = r.tables[part]
    level_b = {"q5b": "5b model (b)", "q5d": "5d joint positions (b)"}[part]
    model = r.parts[part][level_b].marks if level_b in r.parts[part] else 0.0
    return r, r.parts[part]["frames found"].marks, t, dict(t.links), model


def default_q5b_marks():
    return default_marks("q5b")


def test_default_rubric_marks_q5_by_the_table():
    r, found, t, links, model = default_q5b_marks()
    assert t.check == "5b geometry (a)" and found + t.marks == 25 == r.part_total("q5b") and model == 0
    assert "5b model (b)" not in r.parts["q5b"]                 # what the coursework does not ask earns nothing
    assert (t.frames, t.joints, sum(links.values())) == (4, 6, 12)
    r, found, t, links, model = default_marks("q5d")
    assert t == rb.TableMarks("5d DH frames (a)", 4, 5, tuple((p, 2.5) for p in feedback.LINK_PARAMS))
    assert found + t.marks + model == 25 == r.part_total("q5d") and model == 3
    assert r.parts["q5d"]["5d joint positions (b)"] == rb.CheckMarks(3, 0)     # the template's joint positions
    assert r.rodrigues == "rotation_vector"


@pytest.mark.parametrize("name,literal_5b,literal_5d", [
    ("right", 25, 25), ("backwards", 19, 17), ("backwards_whole", 19, 17), ("one_length", 24.4, 21.5),
    ("backwards_two_lengths", 17.8, 16), ("modified", 13, 12), ("millimetres", 19, 17), ("no_frames", 0, 0)])
def test_marks_of_the_table_patterns(name, literal_5b, literal_5d):
    """Each pattern's marks by hand from the rubric's numbers: a fifth of each group per row."""
    for part, literal in (("q5b", literal_5b), ("q5d", literal_5d)):
        r, found, t, links, model = default_marks(part)
        fifth = 1 / 5
        expected = {
            "right": found + t.marks + model,
            "backwards": found + t.frames + sum(links.values()),                       # joints 0, (b) advice
            "backwards_whole": found + t.frames + sum(links.values()),
            "one_length": found + t.frames + t.joints + sum(links.values()) - fifth * links["d"],
            "backwards_two_lengths": found + t.frames + sum(links.values()) - fifth * (links["d"] + links["a"]),
            "modified": found + t.frames + t.joints,                                   # no standard parameters
            "millimetres": found + t.frames + t.joints + links["alpha"] + links["theta"],
            "no_frames": 0,
        }[name]
        got = r.part_marks(part, F.pattern(name, part))
        assert got == pytest.approx(expected) and got == pytest.approx(literal), part


def test_table_marks_edges():
    r, found, t, links, model = default_q5b_marks()
    # the decisive check passing earns every table mark, whatever the table lists
    part = F.pattern("one_length")
    part["checks"][1]["status"] = "pass"
    assert r.part_marks("q5b", part) == found + t.marks
    # failed with no difference listed: the frames only
    part = F.pattern("one_length")
    part["table"]["differences"] = []
    assert r.part_marks("q5b", part) == pytest.approx(found + t.frames)
    # an older result without a table: by the check alone
    part = F.pattern("one_length")
    del part["table"]
    assert r.part_marks("q5b", part) == found
    part["checks"][1]["status"] = "pass"
    assert r.part_marks("q5b", part) == found + t.marks
    # a frame not published earns nothing of its row; a reading as degrees takes the joint mark
    part = F.pattern("one_length")
    part["table"]["student"][4].update(form="no frames", a=None, alpha=None, d=None, theta=None)
    part["table"]["differences"].append(F.diff(3, "scale", 0.0174, 1.0, "arm_joint_3 read as degrees"))
    expected = found + 4 * (t.frames + t.joints + sum(links.values())) / 5 - t.joints / 5 - links["d"] / 5
    assert r.part_marks("q5b", part) == pytest.approx(expected)
    breakdown = r.part_breakdown("q5b", part)
    assert [n for n, _, _ in breakdown] == ["frames found", "DH table: frames", "DH table: joints", "DH table: links"]
    assert breakdown[2] == ("DH table: joints", pytest.approx(3 * t.joints / 5), t.joints)
    # a missing part earns nothing
    assert r.part_breakdown("q5b", dict(F.pattern("right"), verdict="missing"))[1][1] == 0


TABLE_RUBRIC = GOOD.replace("q5b: {5b geometry (a): 10, 5b model (b): {marks: 4, advice: 0.5}}",
                            "q5b: {table: {frames: 1, joints: 2, links: {a: 1, d: 3}}}")


def test_a_table_entry_with_its_own_numbers():
    r = parse_text(TABLE_RUBRIC, "r.yaml")
    assert "q5b" not in " ".join(r.warnings) and r.part_total("q5b") == 7
    assert r.tables["q5b"] == rb.TableMarks("5b geometry (a)", 1.0, 2.0, (("a", 1.0), ("d", 3.0)))
    # one wrong d: 1 + 2 + 1 + 3 * 4/5
    assert r.part_marks("q5b", F.pattern("one_length")) == pytest.approx(1 + 2 + 1 + 3 * 4 / 5)
    both = parse_text(GOOD.replace("5b model (b)", "table: {links: 4}, 5b model (b)"), "r.yaml")
    assert both.warnings[0] == ("r.yaml: parts.q5b.table: the check of the table earns marks of its own too "
                                "(parts.q5b.5b geometry (a))")


@pytest.mark.parametrize("change,message", [
    (("links: {a: 1, d: 3}", "links: {a: 1, b: 3}"), "parts.q5b.table.links: expected marks of the parameters a, "
                                                     "alpha, d, theta, got the keys a, b"),
    (("joints: 2", "joints: -2"), "parts.q5b.table.joints: expected a number of marks >= 0, got -2"),
    (("frames: 1", "frame: 1"), "parts.q5b.table: unknown key frame (check, frames, joints, links)"),
    (("table: {", "table: {check: process, "), "parts.q5b.table.check: expected a level check of the checker's q5b "
                                               "part (5b geometry (a) or 5b model (b)), got 'process'"),
    (("q4_rotmat: {identity: 1}", "q4_rotmat: {table: {frames: 1}}"), "parts.q4_rotmat.table: only the Q5 parts"),
    (("schema: 1", "schema: 1\nrodrigues: classical"), "rodrigues: expected rotation_vector or also_classical, "
                                                      "got 'classical'"),
    (("table: {frames: 1, joints: 2, links: {a: 1, d: 3}}", "table: 5"), "parts.q5b.table: expected {check"),
])
def test_bad_table_entries(change, message):
    text = TABLE_RUBRIC.replace(*change)
    assert text != TABLE_RUBRIC
    with pytest.raises(ValueError, match=re.escape("r.yaml: " + message)):
        parse_text(text, "r.yaml")


@pytest.mark.parametrize("option,marks", [("rotation_vector", 4), ("also_classical", 25)])
def test_rodrigues_option(option, marks):
    """tan(theta/2)·u: every category but field layout and identity fails with the classical
    parameters named; with also_classical they earn their marks (half turns too)."""
    text = open(rb.DEFAULT_RUBRIC).read().replace("rodrigues: rotation_vector", "rodrigues: " + option)
    r = parse_text(text)
    part = F.gibbs_part()
    assert r.part_marks("q4_rodrigues", part) == marks
    assert all(r.part_marks(p, F.q4_part(p)) == 25 for p in ("q4_zyx", "q4_rodrigues"))
    # the feedback still names what was returned
    assert feedback.main_cause(part) == F.GIBBS
    # another cause earns nothing with either option; nor does quat2zyx
    other = F.q4_part("q4_rodrigues", {"random": "fail"}, {"random": "degrees returned where radians are expected"})
    assert r.part_marks("q4_rodrigues", other) == 17
    assert r.part_marks("q4_zyx", dict(part, part="q4_zyx")) == 4


def test_result_tables_are_read_tolerantly():
    parts = [F.pattern("one_length"), dict(F.pattern("right"), part="q5d", table="garbled"), F.q4_part("q4_zyx")]
    res = results.parse_result(F.result(parts))
    assert [(r.row, r.d) for r in res.table("q5b").student][:1] == [(1, 0.075)]
    assert [(d.row, d.param) for d in res.table("q5b").differences] == [(1, "d")]
    assert res.table("q5d") is None and "table" not in res.parts["q5d"]   # read as an older result
    assert res.table("q4_zyx") is None and res.table("q4_rotmat") is None


# ------------------------------------------------------------------------------------------
# the marks of tables the checker's own library reads off PyKDL frames
# ------------------------------------------------------------------------------------------
PI = F.PI
FIGURE = {"a": [0, 0.155, 0.135, 0, 0], "alpha": [-PI / 2, 0, 0, -PI / 2, 0], "d": [0.147, 0, 0, 0, 0.218],
          "theta": [0, -PI / 2, 0, -PI / 2, 0]}
# the figure's arm as modified (Craig) DH: each a and alpha one row later
CRAIG = {"a": [0, 0, 0.155, 0.135, 0], "alpha": [0, -PI / 2, 0, 0, -PI / 2], "d": [0.147, 0, 0, 0, 0.218],
         "theta": [0, -PI / 2, 0, -PI / 2, 0]}


def checked_5b(table, **kw):
    """The q5b --json part the checker gives a node publishing PyKDL's frames of ``table``
    (its level checks with the causes joined as the checker joins them, and the table)."""
    import kdl_ref          # PyKDL (Debian's python3-pykdl) makes the frames
    rng = np.random.default_rng(5)
    obs = [("r%d" % i, q, kdl_ref.table_frames(table, q, **kw)) for i, q in enumerate(rng.uniform(-2, 2, (20, 5)))]
    home = kdl_ref.table_frames(table, np.zeros(5), **kw)[:, :3, 3]
    checks = ck.grade_5b("Q5b", obs, home=home)
    notes, tab = ck.frames_diagnosis("5b", obs, home=home)
    for c in checks:
        if c.status != ck.PASS and notes:
            c.diagnosis = "; ".join(notes)
    found = ck.Check("Q5b", "frames found", ck.PASS, "five frames")
    return json.loads(json.dumps(ck.PartResult("q5b", True, ["A1"], [found] + checks, table=tab).to_json()))


def changed(**values):
    return {k: values.get(k, v) for k, v in FIGURE.items()}


@pytest.mark.parametrize("name,table,kw,expected", [
    ("right", FIGURE, {}, lambda found, t, ln: found + t.marks),
    ("backwards", FIGURE, {"signs": (-1,) * 5}, lambda found, t, ln: found + t.frames + sum(ln.values())),
    ("one length", changed(d=[0.075, 0, 0, 0, 0.218]), {},
     lambda found, t, ln: found + t.frames + t.joints + sum(ln.values()) - ln["d"] / 5),
    ("backwards, two lengths", changed(d=[0.075, 0, 0, 0, 0.218], a=[0, 0.15, 0.135, 0, 0]), {"signs": (-1,) * 5},
     lambda found, t, ln: found + t.frames + sum(ln.values()) - (ln["d"] + ln["a"]) / 5),
    # compared with the modified table of the figure's arm: rows 2-5 are modified links (a form
    # difference each, which takes the row's link marks); row 1 (a0 = alpha0 = 0) reads as both
    # conventions, no difference: its a, alpha, d, theta offset earn a fifth of the links' marks
    # (the default rubric: 3 + 4 + 6 + 12 / 5 = 15.4)
    ("modified", CRAIG, {"craig": True}, lambda found, t, ln: found + t.frames + t.joints + (ln["a"] + ln["alpha"] +
                                                                                            ln["d"] + ln["theta"]) / 5),
    ("degrees", FIGURE, {"scale": PI / 180}, lambda found, t, ln: found + t.frames + sum(ln.values())),
])
def test_marks_of_tables_read_off_frames(name, table, kw, expected):
    r, found, t, links, model = default_q5b_marks()
    part = checked_5b(table, **kw)
    assert part["verdict"] == ("pass" if name == "right" else "fail")
    assert r.part_marks("q5b", part) == pytest.approx(expected(found, t, links))
    # every cause of the part once in its feedback, under the check it explains
    block = "\n".join(feedback.part_block("Q5b", part, part["verdict"]))
    for c in part["checks"]:
        if c["status"] == "fail":
            assert c["cause"] or name == "right"
    for cause in feedback.part_causes(part):
        assert block.count(cause.text or cause.checks[0][0]) == 1, cause


def _family_table(member):
    return {p: [getattr(r, p) for r in member] for p in ("a", "alpha", "d", "theta")}


@pytest.mark.parametrize("k", range(64))
def test_every_valid_5b_table_earns_every_mark(k):
    """Each of the 64 tables of the coursework figure that level (a) accepts (other twist signs
    with their theta offsets, alpha = pi variants): 25 of 25 by the default rubric, though level (b)
    (this package's own signs) is advice for all but one of them, and the part names no cause."""
    r = load_rubric()
    member = ck.diagnose.family_5b()[k]
    part = checked_5b(_family_table(member))
    assert part["verdict"] == "pass"
    assert r.part_marks("q5b", part) == pytest.approx(25)
    assert r.counted_advice("q5b", part) == ()
    record = results.StudentRecord("s", part_states={"q5b": "checked"})
    assert summary.main_cause(record, results.parse_result(F.result([part])), "q5b", r) == ""
    level_b = next(c for c in part["checks"] if c["name"] == "5b model (b)")
    assert level_b["status"] == ("pass" if k == 0 else "advice")


def test_5d_frame_5_at_arm_link_5_loses_level_b_and_says_why():
    """A 5d part that passes level (a) with frame 5 at arm_link_5: level (b)'s 3 marks are lost,
    and its cause is the part's main cause (the gradebook row, the Feedback comments) and a cause
    of its block, not advice."""
    r = load_rubric()
    words = ("frame 5 at arm_link_5 (d5 = 0.130 m); on the joint positions it is at arm_link_ee "
             "(d5 = 0.185 m)")
    part = F.q5_part("q5d", geometry="pass")
    part["checks"][2].update(status="advice", detail="origins off the joint positions: frame 5 origin; " + words,
                             cause=words)
    assert r.part_marks("q5d", part) == 22 and r.counted_advice("q5d", part) == ("5d joint positions (b)",)
    record = results.StudentRecord("s", part_states={"q5d": "checked"})
    res = results.parse_result(F.result([part]))
    assert summary.main_cause(record, res, "q5d", r) == words
    assert summary.main_cause(record, res, "q5d") == ""                   # without a rubric: advice only
    block = "\n".join(feedback.part_block("Q5d", part, "pass", counted=r.counted_advice("q5d", part)))
    assert "- %s — 5d joint positions (b)" % words in block and "Advice (not counted" not in block


def test_every_cause_of_lost_marks_reaches_the_row_and_the_feedback_comments():
    """A 5b table with two mistakes (every joint backwards, d1 = 0.075 m) loses marks for both:
    both are the part's lost causes (the main one first), the gradebook row shows the first and
    the other one click away, the Feedback comments list both; a right part has none."""
    from cw1.cohort import index_page, moodle
    r = load_rubric()
    part = checked_5b(changed(d=[0.075, 0, 0, 0, 0.218]), signs=(-1,) * 5)
    record = results.StudentRecord("s", part_states={"q5b": "checked"})
    res = results.parse_result(F.result([part]))
    causes = summary.lost_causes(record, res, "q5b", r)
    d1 = "d1 = 0.075 m; the figure's is 0.147 m"
    assert causes[0] == summary.main_cause(record, res, "q5b", r)
    assert len(causes) == 2 and d1 in causes and any(c.startswith("every joint turns the other way") for c in causes)
    assert summary.lost_causes(record, results.parse_result(F.result([checked_5b(FIGURE)])), "q5b", r) == []

    marks = r.part_marks("q5b", part)
    entry = moodle.FeedbackEntry("s", "7", "A", "graded", marks, [("q5b", marks, 25, causes)], "")
    comment = moodle.feedback_comment(entry, 25)
    items = re.findall(r"<li>([^<]*)</li>", comment)
    assert [c.replace("'", "&#x27;") for c in causes] == items
    short = moodle.feedback_comment(entry, 25, limit=len(comment) - 1)      # each cause shortened
    assert len(short) < len(comment) and len(re.findall(r"<li>([^<]*)</li>", short)) == 2
    many = moodle.FeedbackEntry("s", "7", "A", "graded", marks, [("q5b", marks, 25, ["cause %d" % i + "x" * 200
                                                                                     for i in range(30)])], "")
    few = re.findall(r"<li>([^<]*)</li>", moodle.feedback_comment(many, 25))    # the last ones left to the page
    assert few[0].startswith("cause 0x") and few[-1] == "and %d more: see report.html" % (31 - len(few))

    page = index_page.index_page([{"student": "s", "name": "A", "status": "graded", "total": marks,
                                   "marks": {"q5b": marks}, "causes": {"q5b": causes}, "page": "s/report.html"}],
                                 ["q5b"], {"q5b": 25}, 25, {})
    first, other = (c.replace("'", "&#x27;") for c in causes)
    assert '<div class="cause">%s</div>' % first in page
    assert "<summary>and 1 more</summary><div>%s</div>" % other in page
