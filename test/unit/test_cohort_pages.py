"""The marker's pages and the students' pages of a graded cohort: what they hold, that nothing a
student wrote runs or fetches, and, in a real headless browser (Debian's chromium, driven by
test/unit/browser.py), one row per student, links that resolve, images that load and sorting
by a column (no ROS; the cohort is the hand-written fixture test/fixtures/cohort/graded_cohort.py).
Also the summary's picture and text keep advice apart from failures."""
import json
import os
import struct
import sys
from html.parser import HTMLParser
from urllib.parse import unquote, urlparse

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "fixtures", "cohort"))
sys.path.insert(0, HERE)

import browser  # noqa: E402
import graded_cohort as fx  # noqa: E402

from cw1.cohort import chart, outputs, summary, webpage  # noqa: E402
from cw1.cohort.report import part_marks  # noqa: E402
from cw1.cohort.rubric import load_rubric  # noqa: E402

RUBRIC = load_rubric()
KEYS = ["1001", "1002", "1003", "1004", "1005", "1007", "alice"]
#: Totals by hand (see test_cohort_moodle.py): 1001 and 1005 all passed, 1002 90, 1004 75,
#: alice 75 (Q5d missing), 1003 (no build) and 1007 (error) 0.
TOTALS = {"1001": 100, "1002": 90, "1003": 0, "1004": 75, "1005": 100, "1007": 0, "alice": 75}


class Dom(HTMLParser):
    """The parts of a page the tests read: the gradebook's rows (data-key, in order), every link,
    image, script, and elements by id with their text."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.rows, self.links, self.images, self.scripts, self.ids = [], [], [], 0, {}
        self._in_gradebook, self._open_ids, self.title, self._in_title, self.text = False, [], "", False, []
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table" and a.get("id") == "gradebook":
            self._in_gradebook = True
        if tag == "tr" and self._in_gradebook and "data-key" in a:
            self.rows.append(a["data-key"])
        if tag == "a" and "href" in a:
            self.links.append(a["href"])
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag == "script":
            self.scripts += 1
        if tag == "title":
            self._in_title = True
        if "id" in a:
            self._open_ids.append((tag, a["id"], len(self.text)))

    def handle_endtag(self, tag):
        if tag == "table":
            self._in_gradebook = False
        if tag == "title":
            self._in_title = False
        if self._open_ids and self._open_ids[-1][0] == tag:
            _, ident, start = self._open_ids.pop()
            self.ids[ident] = "".join(self.text[start:])

    def handle_data(self, data):
        if self._in_title:
            self.title += data
        self.text.append(data)


@pytest.fixture(scope="module")
def cohort(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("pages") / "out")
    keys = fx.write_cohort(out)
    sheet = os.path.join(os.path.dirname(out), "grading-worksheet.csv")
    with open(sheet, "wb") as fh:
        fh.write(fx.worksheet_bytes())
    outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN), sheet)
    return out


def read(path):
    with open(path, encoding="utf-8") as fh:
        return fh.read()


def png_size(path):
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


# -- the pages as written (what a browser with scripts off shows) ---------------------------------

def test_index_holds_every_student_their_marks_and_causes(cohort):
    text = read(os.path.join(cohort, "index.html"))
    dom = Dom(text)
    assert dom.rows == KEYS                                    # sorted by key, one row each
    assert dom.scripts == 1                                    # the sorting, and nothing else
    for key in KEYS:
        assert "%s/report.html" % key in dom.links
    assert '<td class="num" data-sort="15">15<div class="cause">asin of an argument past +-1 (cw1q4_node.py line 12)' \
        in text
    assert 'data-sort="75"><strong>75</strong>' in text
    assert "not built: the stack did not build" in text and "missing: no cw1q5d_node.py in cw1q5" in text
    assert "&lt;script&gt;document.title" in text and "<script>document.title" not in text
    for href in ("moodle/grades.csv", "moodle/feedback.zip", "moodle/unmatched.txt", "gradebook.csv", "summary.md"):
        assert href in dom.links
    assert "summary.png" in dom.images
    assert "similarity.html" not in dom.links                  # there is none yet
    assert "0.1.0+fixture" in text and "<td>-j</td><td>2</td>" in text and "<td>seconds</td><td>61.4</td>" in text
    assert "2026-12-18T20:00:00+00:00" in text
    assert "coursework 1 (template of 2023-25), 100 marks" in text and "q4_zyx:" in text   # the rubric


def test_index_links_similarity_page_when_there_is_one(tmp_path):
    out = str(tmp_path / "out")
    keys = fx.write_cohort(out)
    with open(os.path.join(out, "similarity.html"), "w") as fh:
        fh.write("<p>pairs</p>")
    outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN))
    assert "similarity.html" in Dom(read(os.path.join(out, "index.html"))).links


def test_student_page_is_the_report_and_shows_raw_html_as_text(cohort):
    page = read(os.path.join(cohort, "1004", "report.html"))
    dom = Dom(page)
    assert dom.scripts == 0 and dom.images == []
    assert fx.SCRIPT_CAUSE in "".join(dom.text)              # shown as typed
    assert "<script>" not in page and "<img" not in page
    assert 'http-equiv="Content-Security-Policy" content="default-src &#x27;none&#x27;;' in page
    assert "<table>" in page                                 # the report's tables are tables
    md = read(os.path.join(cohort, "1004", "report.md"))
    assert page == webpage.report_page(md, "Coursework 1: feedback for Chen Li (1004)")


@pytest.mark.parametrize("markdown, absent, present", [
    ("<script>alert(1)</script>", "<script", "&lt;script&gt;alert(1)&lt;/script&gt;"),
    ("a <b onclick=x()>b</b>", "<b ", "&lt;b onclick=x()&gt;"),
    ("| a | b |\n|---|---|\n| <iframe src=x> | 1 |\n", "<iframe", "<td>&lt;iframe src=x&gt;</td>"),
    ("[x](javascript:alert(1))", "javascript:", "<a>x</a>"),
    ("![t](http://example.com/t.png)", "<img", "[image not shown: t]"),
    ("[ok](https://example.com/a) [rel](logs/x.log)", "<script", '<a href="logs/x.log">rel</a>'),
])
def test_markdown_renders_without_raw_html(markdown, absent, present):
    out = webpage.render_markdown(markdown)
    assert absent not in out and present in out


# -- the summary: advice apart from failures ------------------------------------------------------

def _stats(out):
    records, results, marks = [], {}, {}
    for k in KEYS:
        rec, res, _ = outputs.load_student(out, k)
        records.append(rec)
        results[k] = res
        marks[k] = part_marks(rec, res, RUBRIC)
    return summary.summarise(records, results, marks, RUBRIC)


def test_summary_counts_mistakes_of_failures_and_costly_advice(cohort):
    s = _stats(cohort)
    causes = dict(s.causes)
    # 1004's 5d level (b) advice costs its 3 marks by the rubric: a mistake, not advice
    assert causes["Q5d: joint 4 offset is -pi/2, not +pi/2"] == 1 and dict(s.advice) == {}
    assert causes["Q4 quat2zyx: asin of an argument past +-1"] == 1
    assert causes["build: cw1q4_srv: genmsg.base.InvalidMsgSpec: Invalid declaration: std msgs/Float64 x"] == 1
    rates = {(p, n): (a, b) for p, n, a, b in s.check_rates}
    assert rates[("q5d", "5d joint positions (b)")] == (3, 4)
    assert s.check_advice == {("q5d", "5d joint positions (b)"): 1}
    text = read(os.path.join(cohort, "summary.md"))
    assert "| Q5d | 5d joint positions (b) | 3 | 1 | 0 | 4 | 75 % |" in text
    assert "## The most common mistakes" in text and "| Q5d: joint 4 offset is -pi/2, not +pi/2 | 1 |" in text
    assert "## The most common advice" not in text


def test_advice_that_costs_nothing_stays_advice(tmp_path):
    """5b level (b) (this package's own twist signs) earns nothing by the default rubric: its advice
    is counted apart, never as a mistake."""
    from cw1.cohort.results import StudentRecord, parse_result
    part = {"part": "q5b", "verdict": "pass", "names": ["x"], "checks": [
        {"name": "frames found", "status": "pass"}, {"name": "5b geometry (a)", "status": "pass"},
        {"name": "5b model (b)", "status": "advice", "detail": "d", "cause": "at q1 = 0 the arm's plane is at azimuth 90 deg"}]}
    rec = StudentRecord("s", status="graded", part_states={"q5b": "checked"})
    res = parse_result({"schema": 1, "exit_status": 0, "parts": [part]})
    s = summary.summarise([rec], {"s": res}, {"s": {"q5b": 25.0}}, RUBRIC)
    assert s.causes == [] and s.advice == [("at q1 = 0 the arm's plane is at azimuth 90 deg", 1)]
    assert summary.student_mistakes(rec, res, RUBRIC) == []


def test_main_cause_of_a_part():
    from cw1.cohort.results import CheckerResult, StudentRecord
    rec = StudentRecord("k", part_states={"q5b": "checked", "q5d": "not built"}, why_parts={"q5d": "CMake Error"})
    res = CheckerResult(1, {"q5b": {"part": "q5b", "verdict": "fail", "checks": [
        {"name": "frames found", "status": "pass", "cause": ""},
        {"name": "5b geometry (a)", "status": "fail", "detail": "A3 off", "cause": ""},
        {"name": "process", "status": "error", "detail": "", "cause": "NameError: x"},
        {"name": "5b model (b)", "status": "advice", "cause": "advice only"}]}}, [], [])
    assert summary.main_cause(rec, res, "q5b") == "NameError: x"       # the first failed check naming one
    assert summary.main_cause(rec, res, "q5d") == "not built: CMake Error"
    res.parts["q5b"]["checks"][2]["cause"] = ""
    assert summary.main_cause(rec, res, "q5b") == "5b geometry (a): A3 off"
    res.parts["q5b"]["checks"] = res.parts["q5b"]["checks"][:1] + res.parts["q5b"]["checks"][3:]
    assert summary.main_cause(rec, res, "q5b") == ""                   # passed (advice is no failure)


def test_chart_labels_are_wrapped_whole():
    long = "NameError: name 'youbot_dh_parameters_of_the_simplified_arm' is not defined in the node " * 2
    lines = chart.wrap_label(long, 70)
    assert all(len(line) <= 70 for line in lines) and len(lines) >= 3
    assert " ".join(lines).split() == long.split()                    # every word, none cut
    assert chart.wrap_label("x" * 150, 60) == ["x" * 60, "x" * 60, "x" * 30]


# -- in a real browser -----------------------------------------------------------------------------

RECORD_SCRIPT = r"""
(function () {
  function order() {
    return Array.prototype.map.call(document.querySelectorAll("#gradebook tbody tr"),
                                    function (r) { return r.getAttribute("data-key"); });
  }
  function head(col) { return document.querySelector('#gradebook th[data-col="' + col + '"]'); }
  var out = {first: order(), images: [], scriptsRun: document.querySelectorAll("th.sortable").length};
  Array.prototype.forEach.call(document.images, function (img) {
    out.images.push({src: img.getAttribute("src"), loaded: img.complete && img.naturalWidth > 0});
  });
  head("total").click(); out.byTotal = order(); out.totalSort = head("total").getAttribute("aria-sort");
  head("total").click(); out.byTotalDown = order();
  head("q5b").click(); out.byQ5b = order();
  head("name").click(); out.byName = order();
  var pre = document.createElement("pre");
  pre.id = "test-result";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
"""


def _when_loaded(script):
    return "window.addEventListener('load', function () {%s});" % script


def test_index_in_a_browser(cohort):
    browser.require_chromium()
    dom = Dom(browser.dump_dom(os.path.join(cohort, "index.html"), _when_loaded(RECORD_SCRIPT)))
    got = json.loads(dom.ids["test-result"])
    assert got["first"] == KEYS and got["scriptsRun"] == len(fx.PARTS) + 4
    assert got["images"] and all(i["loaded"] for i in got["images"]), got["images"]
    # ascending by total, ties by key; again: descending
    assert got["byTotal"] == ["1003", "1007", "1004", "alice", "1002", "1001", "1005"]    # ties by key
    assert [TOTALS[k] for k in got["byTotal"]] == sorted(TOTALS.values())
    assert got["totalSort"] == "ascending"
    assert got["byTotalDown"] == ["1005", "1001", "1002", "alice", "1004", "1007", "1003"]
    assert got["byQ5b"] == ["1003", "1007", "1004", "1001", "1002", "1005", "alice"]     # 0, 0, 6, then 25s
    assert got["byName"] == ["alice", "1001", "1003", "1004", "1005", "1007", "1002"]    # "" first, then A..S
    # every link of the page resolves to a file of OUT
    for href in dom.links:
        url = urlparse(href)
        assert not url.scheme and not url.netloc, href                     # relative: works offline
        assert os.path.isfile(os.path.join(cohort, unquote(url.path))), href


def test_student_page_in_a_browser_runs_nothing_of_the_student(cohort):
    browser.require_chromium()
    text = browser.dump_dom(os.path.join(cohort, "1004", "report.html"))
    dom = Dom(text)
    assert dom.title == "Coursework 1: feedback for Chen Li (1004)"   # the student's script did not run
    assert dom.scripts == 0 and dom.images == []
    assert fx.SCRIPT_CAUSE in "".join(dom.text)


def test_screenshot_of_the_index(cohort, tmp_path):
    browser.require_chromium()
    png = browser.screenshot(os.path.join(cohort, "index.html"), str(tmp_path / "index.png"), (1200, 900))
    assert png_size(png) == (1200, 900)
    assert os.path.getsize(png) > 20000                          # a page, not a blank picture
