"""cw1.cohort outputs: the gradebook, reports, summary and its picture, shards, merging, cache keys
(no ROS, no master; records and checker results written by the tests)."""
import json
import os

import pytest

from cw1.cohort import cache, gradebook, outputs, shard, summary
from cw1.cohort.report import student_report
from cw1.cohort.results import CheckerResult, StudentRecord, parse_result
from cw1.cohort.rubric import load_rubric

RUBRIC = load_rubric()
Q4 = ["field layout", "identity", "random", "q and -q", "pitch +-90 deg", "pitch within 1e-7 of +-90 deg",
      "tiny angles", "half turns", "w < 0"]


def part(key, verdict="pass", fails=(), cause=""):
    names = Q4 if key.startswith("q4") else (
        ["frames found", "5b geometry (a)", "frames for every reading", "5b model (b)"] if key == "q5b" else
        ["frames found", "5d DH frames (a)", "frames for every reading", "5d joint positions (b)"])
    return {"part": key, "verdict": verdict, "names": ["x"],
            "checks": [{"name": n, "status": "fail" if n in fails else "pass", "detail": "d",
                        "cause": cause if n in fails else ""} for n in names]}


def student(out, key, status="graded", parts=None, name="", states=None, build=None):
    """Write OUT/<key>/student.json (+ result.json when parts are given)."""
    folder = os.path.join(out, key)
    os.makedirs(os.path.join(folder, "logs"), exist_ok=True)
    states = states or {p: "checked" for p in RUBRIC.part_keys}
    rec = StudentRecord(key, name, [key], status=status, part_states=states, build=build or {})
    with open(os.path.join(folder, "student.json"), "w") as fh:
        json.dump(rec.to_json(), fh)
    if parts is not None:
        with open(os.path.join(folder, "result.json"), "w") as fh:
            json.dump({"schema": 1, "exit_status": 1, "parts": parts, "processes": [], "errors": []}, fh)
    return rec


def cohort(out):
    os.makedirs(out, exist_ok=True)
    keys = []
    for i in range(8):
        key = "1000%02d" % i
        fails = {0: (), 1: ("random",), 2: ("random", "w < 0"), 3: ()}[i % 4]
        parts = [part("q4_zyx", "fail" if fails else "pass", fails, "asin of an argument past +-1 (node.py line %d)" % i),
                 part("q4_rodrigues"), part("q5b"), part("q5d")]
        student(out, key, parts=parts, name="Student %d" % i)
        keys.append(key)
    student(out, "broken", status="build_failed", states={p: "not built" for p in RUBRIC.part_keys},
            build={"stack": {"ok": False, "first_error": "cw1q4_srv: genmsg.base.InvalidMsgSpec: x"}})
    keys.append("broken")
    return keys


def test_gradebook_columns_and_rows(tmp_path):
    out = str(tmp_path / "out")
    keys = cohort(out)
    rows = outputs.write_outputs(out, keys, RUBRIC, {"sandbox": True})
    got = gradebook.read_gradebook(os.path.join(out, "gradebook.csv"))
    assert list(got[0]) == ["student", "name", "status", "q4_zyx", "q4_rodrigues", "q5b", "q5d", "total", "report"]
    assert [r["student"] for r in got] == sorted(keys)
    by = {r["student"]: r for r in got}
    assert by["100000"] == {"student": "100000", "name": "Student 0", "status": "graded", "q4_zyx": "25",
                            "q4_rodrigues": "25", "q5b": "25", "q5d": "25", "total": "100",
                            "report": "100000/report.md"}
    assert by["100001"]["q4_zyx"] == "17" and by["100002"]["q4_zyx"] == "15" and by["100002"]["total"] == "90"
    assert by["broken"]["status"] == "build_failed" and by["broken"]["total"] == "0"
    assert len(rows) == 9
    for k in keys:
        assert os.path.isfile(os.path.join(out, k, "report.md"))
    with open(os.path.join(out, "summary.png"), "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    run = outputs.read_run(out)
    assert run["students"] == sorted(keys) and run["rubric_text"] == RUBRIC.text


def test_rotmat_column_only_when_a_result_has_it(tmp_path):
    out = str(tmp_path / "out")
    student(out, "a", parts=[part("q4_zyx"), {"part": "q4_rotmat", "verdict": "pass", "names": [], "checks": []}])
    outputs.write_outputs(out, ["a"], RUBRIC, {})
    with open(os.path.join(out, "gradebook.csv")) as fh:
        assert fh.readline().strip() == "student,name,status,q4_zyx,q4_rodrigues,q4_rotmat,q5b,q5d,total,report"


def test_summary_figures(tmp_path):
    out = str(tmp_path / "out")
    keys = cohort(out)
    records, results, marks = [], {}, {}
    for k in keys:
        rec, res, _ = outputs.load_student(out, k)
        from cw1.cohort.report import part_marks
        records.append(rec)
        results[k] = res
        marks[k] = part_marks(rec, res, RUBRIC)
    s = summary.summarise(records, results, marks, RUBRIC)
    assert s.students == 9 and s.by_status["graded"] == 8 and s.by_status["build_failed"] == 1
    assert sorted(s.totals) == [0, 90, 90, 92, 92, 100, 100, 100, 100]
    assert [c for _, _, c in s.histogram] == [1, 0, 0, 0, 0, 0, 0, 0, 0, 8]
    rates = {(p, n): (a, b) for p, n, a, b in s.check_rates}
    assert rates[("q4_zyx", "random")] == (4, 8) and rates[("q4_zyx", "w < 0")] == (6, 8)
    assert rates[("q5b", "frames found")] == (8, 8)
    assert s.check_rates[0][:2] == ("q4_zyx", "field layout")
    # one cause on different lines is one cause, counted once per student, by part
    assert s.causes[0] == ("Q4 quat2zyx: asin of an argument past +-1", 4)
    assert ("build: cw1q4_srv: genmsg.base.InvalidMsgSpec: x", 1) in s.causes
    assert summary.normalise_cause("NameError: x (cw1q5d_node.py line 42)") == "NameError: x"
    assert summary.normalise_cause("E (node.py:12)") == "E"
    assert summary.normalise_cause("d1 = 0.075 m; the figure's is 0.147 m \u2014 cw1q5b_node.py line 37: "
                                   "`'d': [0.075, 0.0, 0.0, 0.0, 0.218]`") == "d1 = 0.075 m; the figure's is 0.147 m"


def test_summary_page_says_no_sandbox(tmp_path):
    out = str(tmp_path / "out")
    keys = cohort(out)
    outputs.write_outputs(out, keys, RUBRIC, {"sandbox": False, "no_sandbox_runs": ["this run"], "interrupted": True,
                                              "not_graded": ["9"], "skipped_entries": ["grades.csv"]})
    with open(os.path.join(out, "summary.md")) as fh:
        text = fh.read()
    assert "--no-sandbox: student code ran with the marker's own privileges" in text
    assert "**Interrupted**: 1 selected students were not graded: 9." in text
    assert "grades.csv" in text and "| Q4 quat2zyx: asin of an argument past +-1 | 4 |" in text
    assert "Total out of 100: mean 84.89, median 92" in text


def test_report_of_a_student():
    rec = StudentRecord("7", "Ann Bee", status="partial", why="q5d: not found",
                        advice=["Windows line endings (CRLF) converted"],
                        nodes={"q4": {"command": "rosrun cw1q4 cw1q4_node.py", "how": "template"}},
                        part_states={"q4_zyx": "checked", "q4_rodrigues": "checked", "q5b": "not built",
                                     "q5d": "missing"},
                        why_parts={"q5b": "cw1q5 did not build: CMake Error", "q5d": "NameError: x"},
                        build={"stack": {"ok": False, "first_error": "CMake Error"}, "alone": {
                            "cw1q5": {"ok": False, "first_error": "CMake Error"}}},
                        check={"ran": True, "exit_status": 1, "seconds": 3.5})
    res = parse_result({"schema": 1, "exit_status": 1, "parts": [part("q4_zyx", "fail", ("random",), "asin"),
                                                                 part("q4_rodrigues")]})
    text = student_report(rec, res, RUBRIC, "# Checker report\n\n## Feedback\n")
    assert text.startswith("# Coursework 1: feedback for Ann Bee (7)\n\n**Marks: 42 of 100**")
    assert "| Q4 quat2zyx | fail | 17 of 25 |" in text
    assert "| Q5b | not built: cw1q5 did not build: CMake Error | 0 of 25 |" in text
    assert "| Q5d | missing: NameError: x | 0 of 25 |" in text
    assert "- Windows line endings (CRLF) converted" in text
    # per checked part: verdict and marks, the marks not earned, the cause with its check
    assert "\n## Q4 quat2zyx: fail, 17 of 25 marks\n\nFound as x.\n\nMarks not earned: random (8 of 8).\n\n" \
           "- asin — random\n" in text
    assert "\n## Q4 quat2rodrigues: pass, 25 of 25 marks\n\nFound as x.\n\nEvery check passed.\n" in text
    assert "## Q5b:" not in text and "## Q5d:" not in text            # not checked: their rows say why
    # the checker's report is linked (logs/checker_report.md), not pasted
    assert "Checker report" not in text and "Feedback" not in text
    assert "[`logs/checker_report.md`](logs/checker_report.md)" in text and "[`result.json`](result.json)" in text
    assert "checker_report.md" not in student_report(rec, res, RUBRIC, "")


def test_shards_are_deterministic_and_cover():
    keys = [str(100000 + i) for i in range(200)] + ["alice", "bob"]
    for n in (1, 2, 3, 7):
        got = [shard.select(keys, k, n, key=lambda s: s) for k in range(1, n + 1)]
        assert sorted(sum(got, [])) == sorted(keys)
        assert sum(len(g) for g in got) == len(keys)
    assert shard.shard_of("123456", 4) == shard.shard_of("123456", 4)
    assert shard.shard_of("123456", 1) == 1
    sizes = [len(shard.select(keys, k, 2, key=lambda s: s)) for k in (1, 2)]
    assert min(sizes) > 70


@pytest.mark.parametrize("text", ["0/2", "3/2", "1/0", "x", "1/2/3", ""])
def test_bad_shards(text):
    with pytest.raises(ValueError, match="--shard"):
        shard.parse_shard(text)


def test_merge_equals_one_run(tmp_path):
    one = str(tmp_path / "one")
    keys = cohort(one)
    outputs.write_outputs(one, keys, RUBRIC, {"sandbox": True})
    outs = []
    for k in (1, 2):
        o = str(tmp_path / ("shard%d" % k))
        mine = shard.select(keys, k, 2, key=lambda s: s)
        cohort(o)
        for other in set(keys) - set(mine):                    # a shard holds only its own students
            import shutil
            shutil.rmtree(os.path.join(o, other))
        outputs.write_outputs(o, mine, RUBRIC, {"sandbox": True, "shard": "%d/2" % k})
        outs.append(o)
    merged = str(tmp_path / "merged")
    outputs.merge(outs, merged)
    with open(os.path.join(one, "gradebook.csv")) as a, open(os.path.join(merged, "gradebook.csv")) as b:
        assert a.read() == b.read()
    assert outputs.read_run(merged)["merged_from"] == outs
    with pytest.raises(ValueError, match="student .* is in both"):
        outputs.merge([outs[0], outs[0]], str(tmp_path / "m2"))
    with pytest.raises(ValueError, match="has no run.json"):
        outputs.merge([str(tmp_path)], str(tmp_path / "m3"))


def test_merge_refuses_different_rubrics(tmp_path):
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    student(a, "1", parts=[part("q5b")])
    student(b, "2", parts=[part("q5b")])
    outputs.write_outputs(a, ["1"], RUBRIC, {})
    other = load_rubric()
    other.text += "\n# changed\n"
    outputs.write_outputs(b, ["2"], other, {})
    with pytest.raises(ValueError, match="different rubrics: give --rubric FILE"):
        outputs.merge([a, b], str(tmp_path / "m"))
    rows = outputs.merge([a, b], str(tmp_path / "m"), RUBRIC)
    assert [r["student"] for r in rows] == ["1", "2"]


def test_cache_key_changes_with_each_input():
    base = cache.cache_key("c", "v", "l", {"timeout": 300, "sandbox": True})
    assert base == cache.cache_key("c", "v", "l", {"sandbox": True, "timeout": 300})
    for args in (("c2", "v", "l", {"timeout": 300, "sandbox": True}), ("c", "v2", "l", {"timeout": 300, "sandbox": True}),
                 ("c", "v", "l2", {"timeout": 300, "sandbox": True}), ("c", "v", "l", {"timeout": 60, "sandbox": True}),
                 ("c", "v", "l", {"timeout": 300, "sandbox": False})):
        assert cache.cache_key(*args) != base


def test_checker_result_type_is_what_reports_take():
    assert isinstance(parse_result({"schema": 1, "exit_status": 0}), CheckerResult)


def test_the_class_counts_each_mistake_on_its_own(tmp_path):
    """The most common mistakes count every difference of a table by part, row and parameter, a
    kind every row shares once, and each Q4 cause, once per student: what the lecturer teaches again."""
    import result_fixtures as F
    out = str(tmp_path / "out")
    wrong = {
        "s1": [F.pattern("backwards_two_lengths"), F.gibbs_part()],      # every joint, d1, a2; tan(θ/2)·u
        "s2": [F.pattern("one_length"), F.gibbs_part()],                 # d1; tan(θ/2)·u
        "s3": [F.pattern("one_length", "q5d"), F.q4_part("q4_rodrigues")],
        "s4": [F.pattern("millimetres"), F.q4_part("q4_rodrigues")],
        "s5": [F.pattern("right"), F.q4_part("q4_rodrigues")],
    }
    for key, parts in wrong.items():
        states = {p: "checked" for p in RUBRIC.part_keys}
        student(out, key, parts=parts + [part(p) for p in RUBRIC.part_keys if p not in [x["part"] for x in parts]],
                states=states)
    outputs.write_outputs(out, sorted(wrong), RUBRIC, {"sandbox": True})
    records, results, marks = [], {}, {}
    for k in sorted(wrong):
        rec, res, _ = outputs.load_student(out, k)
        from cw1.cohort.report import part_marks
        records.append(rec)
        results[k] = res
        marks[k] = part_marks(rec, res, RUBRIC)
    causes = dict(summary.summarise(records, results, marks, RUBRIC).causes)
    assert causes == {"Q5b: d1 wrong": 2, "Q5b: every joint turned the other way": 1, "Q5b: a2 wrong": 1,
                      "Q5d: d1 wrong": 1, "Q5b: lengths in millimetres": 1,
                      "Q4 quat2rodrigues: " + F.GIBBS: 2}
    assert summary.student_mistakes(records[0], results["s1"], RUBRIC) == [            # in the parts' order
        "Q4 quat2rodrigues: " + F.GIBBS, "Q5b: every joint turned the other way", "Q5b: d1 wrong", "Q5b: a2 wrong"]
    with open(os.path.join(out, "summary.md"), encoding="utf-8") as fh:
        text = fh.read()
    assert "| Q5b: d1 wrong | 2 |" in text and "| Q5b: every joint turned the other way | 1 |" in text
    with open(os.path.join(out, "index.html"), encoding="utf-8") as fh:
        page = fh.read()
    assert "<td>Q5b: d1 wrong</td>" in page and "<td>Q4 quat2rodrigues: %s</td>" % F.GIBBS in page


@pytest.mark.parametrize("words, label", [
    ("d1 = 0.075 m; the figure's is 0.147 m", "d1 wrong"),
    ("α4 = 1.571 rad (90 deg); the figure's is -1.571 rad (-90 deg)", "α4 wrong"),
    ("θ3 offset = 0.3 rad (17.19 deg); the figure's is 0 rad (0 deg) (θ3 = offset + q3)", "θ3 offset wrong"),
    ("a2 = 0.15 m; the figure's is 0.155 m", "a2 wrong"),          # a modified table's row 3 holds a2
])
def test_difference_labels_name_the_parameter_as_the_difference_does(words, label):
    from cw1.checking.feedback import DHTable, Difference, TableRow
    param = {"d": "d", "α": "alpha", "θ": "theta", "a": "a"}[words[0]]
    row = 3 if label == "a2 wrong" else int(words[1])
    table = DHTable([TableRow(r, "arm_joint_%d" % r, 1) for r in range(1, 6)], [],
                    [Difference(row, param, 0.0, 1.0, words)])
    assert summary.difference_labels(table) == [label]
    # one row of a kind: by its row; every row with frames: once
    signs = [Difference(r, "sign", -1, 1, "arm_joint_%d turns the other way" % r) for r in (2, 5)]
    assert summary.difference_labels(DHTable(table.student, [], signs)) == [
        "joint 2 turned the other way", "joint 5 turned the other way"]
