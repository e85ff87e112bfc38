"""The pictures of a cohort's students (cw1.cohort.pictures): a Q5 part that lost marks is drawn
beside report.md, embedded in report.html as a data: URL, shown small in the student's row of
index.html; a part that earned every mark, or sent no frames, has none (no ROS).

The cohort is test/fixtures/cohort/pictured_cohort.py: Q5 parts made as the checker makes them
from frames PyKDL computes for tables with the mistakes typed in there.  The PNG sizes are read
from their headers by the test; the pages are loaded in headless chromium too.
"""
import base64
import html
import json
import os
import re
import struct
import sys

import pytest

from cw1.checking import arm_picture
from cw1.cohort import outputs, pictures
from cw1.cohort.rubric import load_rubric

import browser

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "fixtures", "cohort"))

RUBRIC = load_rubric()
D1 = "d1 = 0.075 m; the figure's is 0.147 m"
LINK5 = "frame 5 at arm_link_5 (d5 = 0.130 m); on the joint positions it is at arm_link_ee (d5 = 0.185 m)"
EVERY = "every joint turns the other way: θi − qi where the table has θi + qi"
PREFIX = "data:image/png;base64,"


def png_size(data):
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    import pictured_cohort          # PyKDL makes the students' frames
    out = str(tmp_path_factory.mktemp("pictures"))
    keys = pictured_cohort.write_cohort(out)
    outputs.write_outputs(out, keys, RUBRIC, {"sandbox": True})
    return out


def read(*parts):
    with open(os.path.join(*parts), encoding="utf-8") as fh:
        return fh.read()


def caption_of(report, part):
    at = report.index("![%s: your frames beside the reference's](report_%s.png)" % (part.capitalize(), part))
    return report[at:].split("\n\n")[2].splitlines()


def test_a_part_that_lost_marks_is_drawn_beside_its_report(graded):
    with open(os.path.join(graded, "d1", "report_q5b.png"), "rb") as fh:
        assert png_size(fh.read()) == arm_picture.SIZE
    report = read(graded, "d1", "report.md")
    # the caption: the report's own cause, with what the picture shows of it (0.147 - 0.075 m)
    caption = caption_of(report, "q5b")
    assert caption[0] == "- %s: your A1 is 72 mm low" % D1
    assert "    - %s" % D1 in report or "- %s — 5b geometry (a)" % D1 in report      # the same cause above
    assert ["- %s" % line for line in json.loads(read(graded, "d1", "pictures.json"))["q5b"]["caption"]] == caption
    assert not os.path.exists(os.path.join(graded, "d1", "report_q5d.png"))        # no node, no frames
    # 5d passed level (a) but lost level (b)'s marks: its picture's caption starts with why
    both = read(graded, "both", "report.md")
    assert caption_of(both, "q5d")[0] == "- " + LINK5
    assert caption_of(both, "q5b")[0] == "- " + EVERY


def test_the_page_embeds_the_pictures_and_stays_small(graded):
    page = read(graded, "both", "report.html")
    srcs = re.findall(r'<img [^>]*src="([^"]+)"', page)
    assert len(srcs) == 2 and all(s.startswith(PREFIX) for s in srcs)
    for s, part in zip(srcs, ("q5b", "q5d")):
        with open(os.path.join(graded, "both", "report_%s.png" % part), "rb") as fh:
            assert base64.b64decode(s[len(PREFIX):]) == fh.read()
    policy = html.unescape(re.search(r'http-equiv="Content-Security-Policy" content="([^"]+)"', page).group(1))
    assert "img-src data:" in policy and "'self'" not in policy and "file:" not in policy
    assert len(page.encode("utf-8")) < 300 * 1024


def test_a_part_that_earned_every_mark_has_no_picture(graded):
    assert not any(n.startswith("report_q5") for n in os.listdir(os.path.join(graded, "right")))
    assert not os.path.exists(os.path.join(graded, "right", "pictures.json"))
    assert "<img" not in read(graded, "right", "report.html")


def test_the_marker_sees_a_thumbnail_in_the_students_row(graded):
    index = read(graded, "index.html")

    def row(key):
        at = index.index('<tr data-key="%s">' % key)
        return index[at:index.index("</tr>", at)]

    thumbs = re.findall(r'<a class="arm" href="([^"]+)"><img src="(%s[^"]+)"' % re.escape(PREFIX), row("both"))
    assert [h for h, _ in thumbs] == ["both/report.html", "both/report.html"]
    assert png_size(base64.b64decode(thumbs[0][1][len(PREFIX):])) == arm_picture.THUMBNAIL_SIZE
    assert "<img" not in row("right") and len(re.findall("<img", row("d1"))) == 1


def test_the_pictures_load_in_a_browser(graded, tmp_path):
    """The <img> elements of a student's page and of the index load, under the pages' own image
    policy (the student's page runs no script: a copy of it allows only the test's, its img-src
    as it is)."""
    browser.require_chromium()
    script = ("window.addEventListener('load', function () { var pre = document.createElement('pre'); "
              "pre.id = 'test-result'; pre.textContent = JSON.stringify(Array.prototype.map.call(document.images, "
              "function (i) { return [i.complete, i.naturalWidth, i.naturalHeight]; })); "
              "document.body.appendChild(pre); });")
    copy = os.path.join(graded, "both", "report_scripted.html")
    with open(copy, "w", encoding="utf-8") as fh:
        fh.write(read(graded, "both", "report.html").replace(
            "default-src &#x27;none&#x27;;", "default-src &#x27;none&#x27;; script-src &#x27;unsafe-inline&#x27;;", 1))
    for page, count, size in ((copy, 2, arm_picture.SIZE), (os.path.join(graded, "index.html"), 3,
                                                             arm_picture.THUMBNAIL_SIZE)):
        dom = browser.dump_dom(page, script)
        found = json.loads(re.search(r'<pre id="test-result">(.*?)</pre>', dom).group(1))
        pictures_ = [f for f in found if (f[1], f[2]) == size]
        assert len(pictures_) == count and all(f[0] and f[1] > 0 for f in pictures_), (page, found)


def test_a_second_run_draws_nothing_that_did_not_change(graded, monkeypatch):
    def no_drawing(*args, **kw):
        raise AssertionError("drawn again")

    before = read(graded, "both", "report.html")
    monkeypatch.setattr(arm_picture, "render", no_drawing)
    monkeypatch.setattr(arm_picture, "thumbnail", no_drawing)
    outputs.write_outputs(graded, ["both", "d1", "right"], RUBRIC, {"sandbox": True})
    assert read(graded, "both", "report.html") == before
    record, result, _ = outputs.load_student(graded, "both")
    assert sorted(pictures.student_pictures(os.path.join(graded, "both"), record, result, RUBRIC)) == ["q5b", "q5d"]
