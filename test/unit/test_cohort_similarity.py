"""cw1.cohort similarity: the code of every pair compared with the course template left out, the
same DH table mistakes, the pages in a headless browser (no ROS, no master).

The fixture cohort (test/fixtures/similarity/similar_cohort.py, written under tmp_path) comes
from one small course template: alice; bob, a copy of alice with names changed and code
reformatted; carol, her own code with alice's 5b table mistakes (the checker's tables are
written here by hand); dave, his own code with a C++ Q4 node; frank and gina, who handed in the
template as it was.
"""
import html.parser
import json
import os
import random
import sys

import pytest

from cw1.cohort import outputs, sources as sourcelib
from cw1.cohort.results import StudentRecord
from cw1.cohort.rubric import load_rubric
from cw1.cohort.similarity import Settings, compare_cohort, regions
from cw1.cohort.similarity_html import NOT_PROOF
from cw1.cohort.similarity_report import write_report
from cw1.cohort.students import list_students
from cw1.cohort.table_mistakes import mistakes_of, same_tables, value_key

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "fixtures", "similarity"))
sys.path.insert(0, HERE)
import similar_cohort as sc  # noqa: E402
import browser  # noqa: E402

RUBRIC = load_rubric()
PACKAGES = RUBRIC.packages
# what alice wrote in a string of her own: it must reach the pages as text, never as markup
HOSTILE = "</pre><script>document.title='owned'</script><b>"
RENAMES = {"sinp": "sine_pitch", "angle": "phi", "response": "reply", "helper_": "my_step_", "x": "qx_", "w": "qw_"}

# the checker's tables, by hand: alice's (and her copy's) 5b table has two mistakes, carol's the same two
Q5B_ALICE = [{"row": 2, "param": "d", "student": 0.155, "reference": 0.0,
              "words": "row 2: d is 0.155 m where the reference has 0 (a of row 2 put in d?)"},
             {"row": 4, "param": "theta", "student": 0.0, "reference": 1.5708,
              "words": "row 4: no offset where the reference turns by +90 deg"}]
Q5D_ALICE = [{"row": 5, "param": "d", "student": 0.218, "reference": 0.183,
              "words": "row 5: d is 0.218 m, the reference 0.183 m (the gripper's length of the 5b arm)"}]
Q5B_DAVE = [{"row": 1, "param": "alpha", "student": -1.5708, "reference": 1.5708,
             "words": "row 1: alpha is -90 deg where the reference has +90 deg"}]


def table(diffs):
    return {"student": [], "reference": [], "differences": diffs}


def result(q5b=None, q5d=None):
    """A checker result with the Q5 parts' tables (None: an older result without a table)."""
    parts = [{"part": "q4_zyx", "verdict": "pass", "names": ["/quat2zyx"], "checks": []}]
    for key, diffs in (("q5b", q5b), ("q5d", q5d)):
        entry = {"part": key, "verdict": "fail" if diffs else "pass", "names": [], "checks": []}
        if diffs is not None:
            entry["table"] = table(diffs)
        parts.append(entry)
    return {"schema": 1, "exit_status": 1, "parts": parts, "processes": [], "errors": []}


def make_cohort(root):
    """(cohort folder, template folder, {key: result}) of the fixture cohort."""
    rng = random.Random(7)
    own = sc.own_code(rng, 3) + "\nBANNER = %r\n" % HOSTILE
    alice = sc.submission(0, 0, 0, extra=own)
    subs = {
        "alice": (alice, "Alice Ash", result(Q5B_ALICE, Q5D_ALICE)),
        "bob": (sc.disguise(alice, RENAMES, seed=3), "", result(Q5B_ALICE, Q5D_ALICE)),
        "carol": (sc.submission(1, 1, 1, extra=sc.own_code(rng, 3)), "", result(Q5B_ALICE, [])),
        "dave": (sc.submission(2, 2, 2, extra=sc.own_code(rng, 3), cpp_q4=True), "", result(Q5B_DAVE, [])),
        "frank": (sc.template_files(), "", result()),
        "gina": (sc.template_files(), "", result()),
    }
    cohort = str(root / "cohort")
    for key, (files, name, _) in subs.items():
        sc.write_submission(cohort, key, files)
    template = sc.write_template(str(root / "template"))
    return cohort, template, {k: r for k, (_, _, r) in subs.items()}


def grade(out, cohort, results):
    """What grade_cohort leaves in OUT for the similarity report: each student's record, result,
    reports (outputs.write_outputs) and kept sources."""
    students, _ = list_students(cohort)
    for s in students:
        folder = os.path.join(out, s.key)
        os.makedirs(os.path.join(folder, "logs"))
        rec = StudentRecord(s.key, "Alice Ash" if s.key == "alice" else "", [s.key], status="graded",
                            part_states={p: "checked" for p in RUBRIC.part_keys})
        outputs.write_json(os.path.join(folder, "student.json"), rec.to_json())
        outputs.write_json(os.path.join(folder, "result.json"), results[s.key])
    said = sourcelib.keep_all(out, students, PACKAGES)
    outputs.write_outputs(out, [s.key for s in students], RUBRIC, {"sandbox": True})
    return students, said


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("similarity")
    cohort, template, results = make_cohort(root)
    out = str(root / "out")
    students, said = grade(out, cohort, results)
    template_code = sourcelib.take_in([template], PACKAGES)
    figures = write_report(out, {s.key: os.path.join(out, s.key) for s in students}, template_code, "template/")
    return {"root": root, "cohort": cohort, "template": template, "out": out, "students": students,
            "said": said, "figures": figures, "template_code": template_code, "results": results}


def kept_code(out, keys):
    return {k: sourcelib.read_kept(os.path.join(out, k)) for k in keys}


# ------------------------------------------------------------------------- the sources kept

def test_kept_sources_are_the_python_and_cpp_files_of_the_coursework_packages(report):
    assert set(report["said"].values()) == {"kept"}
    dave = sourcelib.read_kept(os.path.join(report["out"], "dave"))
    assert sorted(dave) == ["cw1q4/src/cw1q4_node.cpp", "cw1q4/src/cw1q4_node.py",
                            "cw1q5/src/cw1q5b_node.py", "cw1q5/src/cw1q5d_node.py"]
    assert "advertiseService" in dave["cw1q4/src/cw1q4_node.cpp"]
    # the template's code is what the template folder holds, without CMakeLists.txt, package.xml, srv
    assert sorted(report["template_code"]) == ["cw1q4/src/cw1q4_node.py", "cw1q5/src/cw1q5b_node.py",
                                               "cw1q5/src/cw1q5d_node.py"]


def test_an_unchanged_submission_is_not_taken_in_again_and_a_changed_one_is(report, tmp_path):
    cohort = str(tmp_path / "cohort")
    sc.write_submission(cohort, "zoe", sc.submission(0, 1, 2))
    student = list_students(cohort)[0][0]
    folder = str(tmp_path / "out" / "zoe")
    os.makedirs(folder)
    assert sourcelib.keep_sources(student.sources, folder, PACKAGES) == "kept"
    assert sourcelib.keep_sources(student.sources, folder, PACKAGES) == "unchanged"
    node = os.path.join(cohort, "zoe", "cw1", "cw1q5", "src", "extra_helper.py")
    with open(node, "w") as fh:
        fh.write("def extra():\n    return 1\n")
    assert sourcelib.keep_sources(student.sources, folder, PACKAGES) == "kept"
    assert "cw1q5/src/extra_helper.py" in sourcelib.read_kept(folder)


def test_a_submission_that_cannot_be_taken_in_is_named_not_compared(tmp_path):
    cohort = tmp_path / "cohort"
    cohort.mkdir()
    (cohort / "broken.zip").write_bytes(b"PK\x03\x04 this is no zip")
    student = list_students(str(cohort))[0][0]
    folder = str(tmp_path / "out" / "broken")
    os.makedirs(folder)
    assert sourcelib.keep_sources(student.sources, folder, PACKAGES).startswith("error: ")
    figures = write_report(str(tmp_path / "out"), {"broken": folder})
    assert figures["not_compared"]["broken"].startswith("the submission could not be taken in")


# ------------------------------------------------------------------------- the code compared

def test_the_copy_pair_ranks_first_and_is_the_only_one_flagged(report):
    figures = report["figures"]
    assert figures["students"] == 6 and figures["pairs"] == 15
    assert figures["ranking"][0] == ("alice", "bob")
    assert figures["flagged"] == 1


def test_no_pair_of_template_code_or_independent_code_is_flagged(report):
    code = kept_code(report["out"], ["alice", "bob", "carol", "dave", "frank", "gina"])
    c = compare_cohort(code, report["template_code"])
    by = {(p.a, p.b): p for p in c.pairs}
    # the template left out, frank's and gina's submissions have no code of their own
    assert not c.submissions["frank"].hashes and not c.submissions["gina"].hashes
    assert by[("frank", "gina")].shared == 0 and not by[("frank", "gina")].flagged
    assert [(p.a, p.b) for p in c.flagged] == [("alice", "bob")]
    # the copy: at least four fifths of each one's own code is in the other
    assert by[("alice", "bob")].share_a > 0.8 and by[("alice", "bob")].share_b > 0.8
    # independent code (the same DH numbers, the same standard formulas) stays below the flag
    for pair in (("alice", "carol"), ("alice", "dave"), ("carol", "dave"), ("bob", "carol")):
        assert by[pair].score < Settings().flag_share, pair


def test_without_the_template_the_code_most_submissions_share_is_left_out(report):
    code = kept_code(report["out"], ["alice", "bob", "carol", "dave", "frank", "gina"])
    c = compare_cohort(code, None)
    assert c.boilerplate == "cohort" and c.boilerplate_count > 0
    # the given helper rotmat2q is in every submission: none of its fingerprints is compared
    helper = {"cw1q4/src/cw1q4_node.py": sc.TEMPLATE_Q4.split("def rotmat2q")[1].split("def convert_quat2zyx")[0]}
    helper_prints = compare_cohort({"x": helper}).submissions["x"].hashes
    assert helper_prints and not any(helper_prints & s.hashes for s in c.submissions.values())
    by = {(p.a, p.b): p for p in c.pairs}
    assert by[("alice", "bob")].flagged
    assert not any(by[p].flagged for p in (("alice", "carol"), ("alice", "dave"), ("carol", "dave")))


def test_renaming_and_reformatting_do_not_hide_a_copy():
    alice = {k: v for k, v in sc.submission(0, 0, 0, extra=sc.own_code(random.Random(1), 4)).items()
             if k.endswith(".py")}
    bob = sc.disguise(alice, RENAMES, seed=5)
    assert bob != alice and "sine_pitch" in bob["cw1q4/src/cw1q4_node.py"]
    c = compare_cohort({"alice": alice, "bob": bob}, {k: v for k, v in sc.template_files().items() if k.endswith(".py")})
    assert c.pairs[0].share_a > 0.9 and c.pairs[0].flagged


def test_regions_mark_the_matches_and_the_template(report):
    code = kept_code(report["out"], ["alice", "bob"])
    c = compare_cohort(code, report["template_code"])
    views = regions(c, "alice", "bob")
    node = views["a"]["cw1q4/src/cw1q4_node.py"]
    text = node["text"]
    spans = node["spans"]
    assert "".join(text[s:e] for s, e, _ in spans) == text          # the spans cover the text, in order
    marked = "".join(text[s:e] for s, e, kind in spans if kind == "match")
    template = "".join(text[s:e] for s, e, kind in spans if kind == "template")
    assert "sinp = max(-1.0, min(1.0, sinp))" in marked              # alice's own code, also in bob's
    assert "trace = T[0, 0] + T[1, 1] + T[2, 2]" in template         # the given rotmat2q, left out
    assert "cw1q4/src/cw1q4_node.py" in node["matches"]             # (her own helpers are in every node)


def test_settings_out_of_range_are_refused():
    with pytest.raises(ValueError, match="flag_share must be in"):
        Settings(flag_share=1.5)
    with pytest.raises(ValueError, match="k must be an integer of at least 2"):
        Settings(k=1)


# ------------------------------------------------------------------------- the DH tables compared

def test_the_same_table_mistakes_are_grouped_and_right_tables_are_not(report):
    by_key = {k: mistakes_of({p["part"]: p for p in r["parts"]}) for k, r in report["results"].items()}
    assert "q5b" not in by_key["frank"]                   # an older result: no table, left out
    assert by_key["carol"]["q5d"] == ()                   # a right table: no mistakes
    groups = same_tables(by_key)
    got = {(g.part, g.keys): [(m.row, m.param, m.value) for m in g.mistakes] for g in groups}
    assert got == {("q5b", ("alice", "bob", "carol")): [(2, "d", 0.155), (4, "theta", 0.0)],
                   ("q5d", ("alice", "bob")): [(5, "d", 0.218)]}


def test_values_are_compared_rounded_to_millimetres_and_milliradians():
    assert value_key(0.15501) == value_key(0.155) == 0.155
    assert value_key(-0.0) == 0.0 and repr(value_key(-0.0001)) == "0.0"
    assert value_key(1.5722) != value_key(1.5708)
    assert value_key(float("nan")) == "nan" and value_key(" sign ") == "sign"
    a = {"q5b": {"part": "q5b", "table": table([{"row": 1, "param": "d", "student": 0.14701}])}}
    b = {"q5b": {"part": "q5b", "table": table([{"row": 1, "param": "d", "student": 0.147}])}}
    assert len(same_tables({"a": mistakes_of(a), "b": mistakes_of(b)})) == 1


# ------------------------------------------------------------------------- the pages

class Links(html.parser.HTMLParser):
    """The rows, links and elements of a page's DOM."""

    def __init__(self):
        super().__init__()
        self.rows, self.groups, self.hrefs, self.tags = [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "tr" and "pair" in (a.get("class") or "").split():
            self.rows.append((a["data-a"], a["data-b"], "flagged" in a["class"].split()))
        if tag == "tr" and a.get("class") == "group":
            self.groups.append((a["data-part"], a["data-keys"]))
        if tag == "a" and a.get("href"):
            self.hrefs.append(a["href"])


def parse(dom):
    p = Links()
    p.feed(dom)
    return p


def test_the_ranking_page_in_a_browser(report):
    browser.require_chromium()
    page = os.path.join(report["out"], "similarity.html")
    dom = browser.dump_dom(page)
    p = parse(dom)
    assert p.rows[0] == ("alice", "bob", True)
    assert [r for r in p.rows if r[2]] == [("alice", "bob", True)]
    assert ("q5b", "alice bob carol") in p.groups and ("q5d", "alice bob") in p.groups
    assert NOT_PROOF.split(".")[0] in dom
    assert "script" not in p.tags and "link" not in p.tags and "img" not in p.tags   # nothing fetched
    with open(page, encoding="utf-8") as fh:
        assert "://" not in fh.read()
    side = [h for h in p.hrefs if h.startswith("similarity/")]
    assert side[0] == "similarity/alice__bob.html"
    for href in p.hrefs:                                 # every link resolves to a file of OUT
        assert os.path.isfile(os.path.join(report["out"], href)), href


def test_the_side_by_side_page_in_a_browser_marks_matches_and_escapes_the_code(report):
    browser.require_chromium()
    page = os.path.join(report["out"], "similarity", "alice__bob.html")
    dom = browser.dump_dom(page, script="document.body.setAttribute('data-marks', "
                                        "document.querySelectorAll('mark.match').length);"
                                        "document.body.setAttribute('data-title', document.title)")
    p = parse(dom)
    assert p.tags.count("script") == 1                   # only the test's own
    assert 'data-title="alice and bob: similar code"' in dom
    marks = int(dom.split('data-marks="')[1].split('"')[0])
    assert marks >= 3
    assert "&lt;/pre&gt;&lt;script&gt;" in dom          # alice's string, shown as text
    assert "Table mistakes both make" in dom and "row 2: d is 0.155 m" in dom
    for href in p.hrefs:
        assert os.path.isfile(os.path.normpath(os.path.join(os.path.dirname(page), href))), href


def test_a_screenshot_of_the_ranking_page(report, tmp_path):
    browser.require_chromium()
    png = browser.screenshot(os.path.join(report["out"], "similarity.html"), str(tmp_path / "shot.png"),
                             (1200, 900))
    with open(png, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert os.path.getsize(png) > 20000                  # a page with text, not a blank one


# ------------------------------------------------------------------------- grade_cohort's options

def test_grade_cohort_options():
    from cw1_ros.cohort.cli import parse_args
    args = parse_args(["cohort", "--out", "o", "--similarity", "--template", "t"])
    assert args.similarity and args.template == "t"
    for argv in (["--student", "a.zip", "--out", "o", "--similarity"], ["cohort", "--out", "o", "--template", "t"]):
        with pytest.raises(SystemExit):
            parse_args(argv)


def test_merge_with_similarity_compares_the_students_of_every_shard(report, tmp_path, capsys):
    from cw1_ros.cohort.cli import main
    shards = []
    for i, keys in enumerate((["alice", "carol", "frank"], ["bob", "dave", "gina"])):
        shard = str(tmp_path / ("out%d" % i))
        os.makedirs(shard)
        for k in keys:
            import shutil
            shutil.copytree(os.path.join(report["out"], k), os.path.join(shard, k))
        outputs.write_outputs(shard, keys, RUBRIC, {"sandbox": True})
        shards.append(shard)
    dest = str(tmp_path / "merged")
    assert main(["--merge"] + shards + ["--out", dest, "--similarity", "--template", report["template"]]) == 0
    assert "similarity: 6 submissions compared, 1 pairs flagged" in capsys.readouterr().out
    p = parse(open(os.path.join(dest, "similarity.html"), encoding="utf-8").read())
    assert p.rows[0] == ("alice", "bob", True)
    assert os.path.isfile(os.path.join(dest, "similarity", "alice__bob.html"))
    assert os.path.isfile(os.path.join(dest, "bob", "sources.json"))           # merged with the rest
    with open(os.path.join(dest, "run.json")) as fh:
        assert sorted(json.load(fh)["students"]) == ["alice", "bob", "carol", "dave", "frank", "gina"]


def test_without_copydetect_similarity_is_refused_before_grading(monkeypatch, capsys, tmp_path):
    from cw1_ros.cohort import cli
    monkeypatch.setattr(cli, "has_module", lambda name: name != "copydetect")
    assert cli.main([str(tmp_path), "--out", str(tmp_path / "out"), "--similarity"]) == 2
    assert "copydetect==0.5.0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()                         # nothing graded, nothing written
