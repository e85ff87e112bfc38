"""cw1.checking.feedback and the two reports a student reads (no ROS): causes once, the DH
table beside the reference, one screen for a student with every part wrong."""
import re

import markdown

import result_fixtures as F
from cw1 import checking as ck
from cw1.checking import feedback
from cw1.cohort.report import student_report
from cw1.cohort.results import StudentRecord, parse_result
from cw1.cohort.rubric import load_rubric, parse_text
from cw1_ros.checker.report import CheckRun, ProcessInfo, report_lines

RUBRIC = load_rubric()
SCREEN = 150
LABELS = ("Q4 quat2zyx", "Q4 quat2rodrigues", "Q5b", "Q5d")


def test_read_table_is_tolerant():
    assert feedback.read_table(None) is None
    assert feedback.read_table({"student": []}) is None
    assert feedback.read_table("table") is None
    t = feedback.read_table({"student": [{"row": 9, "joint": "arm_joint_1", "sign": True, "a": float("nan"),
                                          "alpha": "x", "d": 0.1, "theta": 2}, "junk",
                                         {"joint": None, "form": "no rotation"}],
                             "differences": [{"row": 1, "param": "d", "words": " d1 wrong "}, {"row": 2}, 7],
                             "future": 1})
    assert [r.row for r in t.student] == [1, 3]                          # a row outside 1..5 is its place
    first = t.student[0]
    assert (first.joint, first.sign, first.form, first.a, first.alpha, first.d, first.theta) == (
        "arm_joint_1", 0, "standard", None, None, 0.1, 2.0)
    assert (t.student[1].joint, t.student[1].form) == (None, "no rotation")
    assert t.reference == [] and [(d.row, d.param, d.words) for d in t.differences] == [(1, "d", "d1 wrong")]


def test_causes_once_most_checks_first():
    part = F.q4_part("q4_zyx", {"random": "fail", "q and -q": "fail", "tiny angles": "fail", "half turns": "fail",
                                "w < 0": "advice"},
                     {"random": "cause A", "q and -q": "cause A", "tiny angles": "cause B", "w < 0": "cause A"})
    causes = feedback.part_causes(part)
    assert [(c.text, c.advice, [n for n, _ in c.checks]) for c in causes] == [
        ("cause A", False, ["random", "q and -q", "w < 0"]),             # failing and advice: one cause
        ("cause B", False, ["tiny angles"]),
        ("", False, ["half turns"])]                                     # a failed check no cause explains
    assert causes[0].line() == "cause A — random: 9 of 10 cases; q and -q: 9 of 10 cases; w < 0: 9 of 10 cases"
    assert causes[2].line() == "half turns: 9 of 10 cases wrong"
    assert feedback.main_cause(part) == "cause A"
    assert feedback.main_cause(F.q4_part("q4_zyx")) == ""
    assert feedback.main_cause(F.q4_part("q4_zyx", {"identity": "fail"})) == "identity: 9 of 10 cases wrong"


def test_the_geometry_cause_sentence_by_sentence():
    """The level (a) cause of a part with a table is the table's mistakes joined with '; ' (some
    with '; ' inside): each sentence is one cause; the per-row sign differences are not named
    again (their cells are marked in the table)."""
    part = F.pattern("backwards_two_lengths")
    part["checks"].append({"name": "stamps", "status": "advice", "detail": "x", "cause": "stamped with Time.now()"})
    causes = feedback.part_causes(part)
    assert [c.text for c in causes] == [F.EVERY_JOINT, F.D1, F.A2, "stamped with Time.now()", ""]
    assert all(c.checks == [("5b geometry (a)", "8 of 21 properties")] for c in causes[:3])
    assert causes[-1].advice and causes[-1].checks == [("5b model (b)", "frames differ")]
    assert feedback.cause_lines(causes)[:4] == ["- These explain 5b geometry (a) (8 of 21 properties):",
                                                "    - " + F.EVERY_JOINT, "    - " + F.D1, "    - " + F.A2]
    # one sentence that goes on after '; ' stays one
    assert [c.text for c in feedback.part_causes(F.pattern("modified"))] == [F.MODIFIED, ""]
    # without a cause on any failed check, the differences are the level (a) check's causes
    part["checks"][1]["cause"] = ""
    assert [c.text for c in feedback.part_causes(part)][:7] == [d["words"] for d in part["table"]["differences"]]
    # a part that passes has no causes from its table
    assert feedback.part_causes(F.pattern("right")) == []


def test_the_diagnosis_sentences_are_the_causes():
    """A table read off frames (PyKDL) of a node whose readings are indexed by its table's row,
    in millimetres: a difference's words ("frame 1 turns with arm_joint_2") begin a longer
    sentence of the cause; the causes are the diagnosis's own sentences, whole, never a piece
    of one ("…, frame 2 with arm_joint_3, …" left dangling)."""
    import numpy as np
    from kdl_ref import table_frames
    from cw1.checking import q5
    from cw1.models import YOUBOT_5B as M
    table = {"a": [v * 1000 for v in M.a], "alpha": list(M.alpha), "d": [v * 1000 for v in M.d],
             "theta": list(M.theta)}
    rng = np.random.default_rng(3)
    obs = []
    for i in range(12):
        q = rng.uniform(-2.5, 2.5, 5)
        obs.append(("r%d" % i, q, table_frames(table, q, drivers=(1, 2, 3, 4, 4))))
    notes, table_json = q5.frames_diagnosis("5b", obs)
    shifted = [n for n in notes if n.startswith("frame 1 turns with arm_joint_2, frame 2 with arm_joint_3")]
    assert len(notes) == 2 and len(shifted) == 1 and "millimetres" in notes[0], notes
    assert any(d["words"] == "frame 1 turns with arm_joint_2" for d in table_json["differences"])
    part = {"part": "q5b", "verdict": "fail", "names": ["A1"], "table": table_json,
            "checks": [{"name": "5b geometry (a)", "status": "fail", "detail": "15 of 21 properties violated",
                        "cause": "; ".join(notes)}]}
    assert [c.text for c in feedback.part_causes(part)] == notes
    # an older result (no "causes" in its table) still gives every sentence, none empty
    del table_json["causes"]
    texts = [c.text for c in feedback.part_causes(part)]
    assert all(t and not t.startswith(",") for t in texts), texts


def test_checker_part_result_reads_like_its_json():
    """A PartResult (the checker's own, failures and all) gives the causes its --json gives,
    the cases counted from the failures' notes."""
    failures = [ck.Failure("r%d" % i, "q", "a", "e", "err", "cause A" if i < 7 else "other") for i in range(9)]
    checks = [ck.Check("Q4 quat2zyx /quat2zyx", "random", ck.FAIL, "9 of 40 cases wrong", failures, "cause A",
                       cases=40),
              ck.Check("Q4 quat2zyx /quat2zyx", "identity", ck.PASS, "1 case right", cases=1)]
    part = ck.PartResult("q4_zyx", True, ["/quat2zyx"], checks)
    mine = feedback.part_causes(part)
    assert [(c.text, c.checks) for c in mine] == [("cause A", [("random", "7 of 40 cases")])]
    assert [c.text for c in feedback.part_causes(part.to_json())] == ["cause A"]
    assert feedback.part_table(part) is None
    part.table = {"student": F.rows(), "reference": F.rows(), "differences": []}
    assert [r.d for r in feedback.part_table(part).student] == [0.147, 0.0, 0.0, 0.0, 0.218]


def test_table_cells_beside_the_reference():
    lines = feedback.table_lines(feedback.read_table(F.pattern("backwards_two_lengths")["table"]))
    assert lines[0] == "| row | joint | a (m) | α (rad) | d (m) | θ offset (rad) |"
    assert lines[2] == "| 1 | **-arm_joint_1** (+arm_joint_1) | 0 | -π/2 | **0.075** (0.147) | 0 |"
    assert lines[3] == "| 2 | **-arm_joint_2** (+arm_joint_2) | **0.15** (0.155) | 0 | 0 | -π/2 |"
    assert lines[6] == "| 5 | **-arm_joint_5** (+arm_joint_5) | 0 | 0 | 0.218 | 0 |"
    # a whole-table form difference marks every cell that is not the reference's, and the form
    lines = feedback.table_lines(feedback.read_table(F.pattern("modified")["table"]))
    assert lines[0].endswith("| form |")
    assert lines[2] == "| 1 | +arm_joint_1 | 0 | **0** (-π/2) | 0.147 | 0 | **modified** (standard) |"
    assert lines[3] == "| 2 | +arm_joint_2 | **0** (0.155) | **-π/2** (0) | 0 | -π/2 | **modified** (standard) |"
    # a joint that drives nothing, an undefined angle, a number that is not a multiple of pi/2
    # (the rounding of a fit, 1e-12 m, is 0; 2 µm is not)
    t = feedback.read_table({"student": [{"row": 1, "joint": None, "a": 0.0331, "alpha": 0.3, "d": 1e-12,
                                          "theta": None}, {"row": 2, "joint": "several", "a": 2e-6}]})
    assert feedback.table_lines(t)[2:] == ["| 1 | none | 0.0331 | 0.3 | 0 | - |", "| 2 | several | 2e-06 | - | - | - |"]


def every_part_wrong():
    """A result with every part failing, many checks each, many causes; and each part's
    causes by hand (the level (a) causes as the sentences the fixture joined)."""
    zyx = F.q4_part("q4_zyx", {n: "fail" for n in F.Q4_CHECKS[1:]},
                    {"random": "an X-Y-Z decomposition R = Rx(x) Ry(y) Rz(z), not the Z-Y-X one asked",
                     "q and -q": "the quadrant lost", "pitch +-90 deg": "asin of an argument past +-1 (clamp "
                     "2(wy - xz) to [-1, 1]; better: no asin at all)", "tiny angles": "the quadrant lost",
                     "half turns": "the quadrant lost", "w < 0": "w < 0 not made w >= 0"})
    q5b = F.pattern("backwards_two_lengths")
    q5d = F.pattern("modified", "q5d")
    robust = ["joints taken by their position in the message (msg.position[:5]), not by name",
              "stamped with rospy.Time.now(), not the joint state's header.stamp"]
    for part in (q5b, q5d):
        part["checks"] += [
            {"name": "joints by name", "status": "advice", "detail": "3 readings differ", "cause": robust[0]},
            {"name": "stamps", "status": "advice", "detail": "0 of 40 stamps", "cause": robust[1]},
            {"name": "process", "status": "fail", "detail": "the node ended", "cause":
             "IndexError: tuple index out of range (%s_node.py line 80)" % part["part"]}]
        part["verdict"] = "fail"
    causes = [sorted({c["cause"] for c in zyx["checks"] if c["cause"]}), [F.GIBBS],
              [F.EVERY_JOINT, F.D1, F.A2, q5b["checks"][-1]["cause"]] + robust,
              [F.MODIFIED, q5d["checks"][-1]["cause"]] + robust]
    return [zyx, F.gibbs_part(), q5b, q5d], causes


def assert_each_cause_once(text, causes):
    """Each part's causes once in its block of ``text`` (from its heading to the next '## ')."""
    for label, mine in zip(LABELS, causes):
        block = re.search(r"(?ms)^## %s: .*?(?=^## |\Z)" % re.escape(label), text).group(0)
        for cause in mine:
            assert block.count(cause) == 1, (label, cause)


def test_cohort_report_of_every_part_wrong_fits_one_screen():
    parts, causes = every_part_wrong()
    rec = StudentRecord("7", "Ann Bee", status="graded", part_states={p: "checked" for p in RUBRIC.part_keys},
                        advice=["Windows line endings (CRLF) converted in 3 files"],
                        nodes={"q4": {"command": "rosrun cw1q4 cw1q4_node.py", "how": "template"}},
                        check={"ran": True, "exit_status": 1, "seconds": 8.2})
    text = student_report(rec, parse_result(F.result(parts)), RUBRIC, "# the checker's report\n")
    lines = text.splitlines()
    assert len(lines) <= SCREEN, len(lines)
    assert [len(c) for c in causes] == [4, 1, 6, 4]
    assert_each_cause_once(text, causes)
    for label in LABELS:
        assert len([ln for ln in lines if ln.startswith("## %s: fail, " % label)]) == 1
    # the checker's report is linked, not pasted
    assert "the checker's report" not in text and "](logs/checker_report.md)" in text and "](result.json)" in text


def test_checker_report_summary_fits_one_screen():
    """The checker's own report of every part wrong: above Details one screen, each cause once;
    the failing cases below, each case's note only where it is not its check's cause."""
    run = CheckRun(command="check_submission.py --run ...", version="0.1")
    parts, causes = every_part_wrong()
    for part in parts:
        checks = []
        for c in part["checks"]:
            status = c["status"].upper()
            n = 40 if status != ck.PASS else 0
            fails = [ck.Failure("case %d" % i, "(0, 0, 0, 1)", "(1, 2, 3)", "(0, 0, 0)", "off by 1",
                                c["cause"] if i % 4 else "another note") for i in range(n)]
            checks.append(ck.Check("%s x" % part["part"], c["name"], status, c["detail"], fails, c["cause"], cases=n))
        p = ck.PartResult(part["part"], True, part["names"], checks)
        if "table" in part:
            p.table = part["table"]
        run.parts.append(p)
    run.processes = [ProcessInfo("rosrun cw1q5 cw1q5b_node.py", 1, "IndexError", "logs/01.log", True)]
    lines = report_lines(run)
    top = lines[:lines.index("## Details")]
    assert len(top) <= SCREEN, len(top)
    assert_each_cause_once("\n".join(top), causes)
    details = "\n".join(lines[lines.index("## Details"):])
    assert details.count("| another note |") == 10 * sum(1 for c in run.checks if c.status != ck.PASS)
    assert details.count("Cause: asin of an argument past +-1 (clamp") == 1
    assert "| `rosrun cw1q5 cw1q5b_node.py` | exit 1 | IndexError |" in details


def test_report_renders_as_markdown():
    rec = StudentRecord("7", status="graded", part_states={p: "checked" for p in RUBRIC.part_keys})
    html = markdown.markdown(student_report(rec, parse_result(F.result(every_part_wrong()[0])), RUBRIC),
                             extensions=["tables"])
    assert html.count("<table>") == 1 + 2                                 # the parts, two DH tables
    assert "<strong>-arm_joint_1</strong> (+arm_joint_1)" in html
    # a nested list
    assert re.search(r"explain 5b geometry \(a\) \(8 of 21 properties\):\s*<ul>\s*<li>every joint turns", html)
    assert '<a href="result.json">' in html


def test_cohort_report_of_tan_half_theta_under_each_rodrigues_option():
    """The cause names what the student returned under either option; with also_classical the
    report says the rubric accepts it, and no marks of the part are lost."""
    rec = StudentRecord("7", status="graded", part_states={p: "checked" for p in RUBRIC.part_keys})
    res = parse_result(F.result([F.q4_part("q4_zyx"), F.gibbs_part(), F.pattern("right"), F.pattern("right", "q5d")]))
    strict = student_report(rec, res, RUBRIC)
    text = open(RUBRIC.source).read().replace("rodrigues: rotation_vector", "rodrigues: also_classical")
    lenient = student_report(rec, res, parse_text(text))
    assert "## Q4 quat2rodrigues: fail, 4 of 25 marks" in strict and "Marks not earned: random (8 of 8)" in strict
    assert "## Q4 quat2rodrigues: fail, 25 of 25 marks" in lenient and "Marks not earned" not in lenient
    assert "The rubric accepts the classical Rodrigues parameters" in lenient
    assert "The rubric accepts" not in strict
    for report in (strict, lenient):
        assert report.count(F.GIBBS) == 1
