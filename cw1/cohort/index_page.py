"""``OUT/index.html``: the marker's page of a graded cohort (HTML, no ROS).

One self-contained page (inline CSS, one small inline script, nothing fetched but the files of
OUT beside it): the gradebook (one row per student: the student's key linking to their page
``<student>/report.html``, the name, the status, each part's marks with its main cause (its other
causes of lost marks one click away) and, for a Q5 part that lost marks, a small picture of the
student's arm beside the reference linking to their page, the total), sortable by any column with a click on its heading (or Enter) and
readable as a plain table with scripts off; links to the other outputs (the Moodle files, the gradebook CSV, the
summary, ``similarity.html`` when there is one); the summary with its picture; the rubric; the
run (checker version, when, ``-j``, seconds).
"""
from __future__ import annotations

import re
from typing import Dict, List, Optional, Sequence, Tuple

from cw1.checking.results import PART_LABELS

from .limits import capacity_words, no_cgroup_note
from .rubric import format_marks
from .summary import cause_list
from .webpage import escape, html_page, render_markdown

__all__ = ["INDEX_POLICY", "SORT_SCRIPT", "MOODLE_LISTS", "index_page"]

#: The index's policy: its inline style and script, images of OUT and data: URLs, nothing else.
INDEX_POLICY = "default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-inline'; img-src 'self' file: data:"

#: Sorts the gradebook by the column whose heading is clicked (again: the other way round); numbers
#: by value (a cell's data-sort), text alphabetically, ties by student key.
SORT_SCRIPT = r"""
(function () {
  var table = document.getElementById("gradebook");
  if (!table || !table.tHead) { return; }
  var heads = table.tHead.rows[0].cells;
  function value(cell) {
    var v = cell.getAttribute("data-sort");
    if (v === null) { v = cell.textContent; }
    return /^\s*-?[0-9]+(\.[0-9]+)?\s*$/.test(v) ? {num: parseFloat(v)} : {text: v.trim().toLowerCase()};
  }
  function compare(x, y) {
    if ("num" in x && "num" in y) { return x.num - y.num; }
    var a = "num" in x ? String(x.num) : x.text, b = "num" in y ? String(y.num) : y.text;
    return a < b ? -1 : (a > b ? 1 : 0);
  }
  function sortBy(i) {
    var ascending = heads[i].getAttribute("aria-sort") !== "ascending";
    for (var k = 0; k < heads.length; k++) { heads[k].removeAttribute("aria-sort"); }
    heads[i].setAttribute("aria-sort", ascending ? "ascending" : "descending");
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (r, s) {
      var c = compare(value(r.cells[i]), value(s.cells[i]));
      if (c === 0) { c = compare({text: r.getAttribute("data-key")}, {text: s.getAttribute("data-key")}); }
      return ascending ? c : -c;
    });
    rows.forEach(function (r) { body.appendChild(r); });
  }
  Array.prototype.forEach.call(heads, function (th, i) {
    th.classList.add("sortable");
    th.tabIndex = 0;
    th.title = "sort by this column";
    th.addEventListener("click", function () { sortBy(i); });
    th.addEventListener("keydown", function (e) {
      if (e.key === "Enter" || e.key === " ") { e.preventDefault(); sortBy(i); }
    });
  });
})();
"""


def _demote(markdown: str) -> str:
    return re.sub(r"(?m)^(#{1,5}) ", r"#\1 ", markdown)


def _run_facts(run: dict) -> List[Tuple[str, str]]:
    facts = []
    if run.get("checker_version"):
        facts.append(("checker", str(run["checker_version"])))
    if run.get("started"):
        facts.append(("started", str(run["started"])))
    if run.get("written"):
        facts.append(("written", str(run["written"])))
    if run.get("jobs"):
        facts.append(("-j", str(run["jobs"])))
    if isinstance(run.get("seconds"), (int, float)):
        facts.append(("seconds", format_marks(run["seconds"])))
    facts.append(("sandbox", "yes" if run.get("sandbox", True) else "NO (--no-sandbox: %s)" % (
        ", ".join(run.get("no_sandbox_runs") or []) or "this run")))
    capacity = run.get("capacity") or {}
    if capacity:
        facts.append(("capacity", capacity_words(capacity)))
    if run.get("shard"):
        facts.append(("shard", str(run["shard"])))
    if run.get("merged_from"):
        facts.append(("merged from", ", ".join(str(m) for m in run["merged_from"])))
    if run.get("interrupted"):
        facts.append(("interrupted", "yes: not graded: %s" % (", ".join(run.get("not_graded") or []) or "-")))
    return facts


#: The lists of run.json's "moodle" facts, and what each is, as the marker reads them.
MOODLE_LISTS = (
    ("submissions_without_row", "Submissions without a worksheet row: their feedback file is in feedback.zip "
                                "(Moodle matches it to the participant), their grade is not in grades.csv: enter it "
                                "in Moodle"),
    ("rows_without_submission", "Worksheet rows without a submission (left blank)"),
    ("not_graded", "Not graded to the end (status error or timeout): no grade and no feedback file, for you"),
    ("no_participant", "Submissions without a Moodle participant id: not in grades.csv or feedback.zip"),
    ("locked", "Rows whose grade Moodle will not take (Grade can be changed: No): unlock them first"),
)


def _moodle_section(moodle: dict) -> List[str]:
    """What went back to Moodle, and every student or row that did not match, by what it is."""
    if not moodle:
        return []
    out = ['<section id="moodle">', "<h2>Moodle</h2>",
           "<p>%s grades written %s; %s feedback files in feedback.zip.</p>" % (
               escape(moodle.get("filled", 0)),
               "into the worksheet %s" % escape(moodle["worksheet"]) if moodle.get("worksheet")
               else "into a worksheet made from the cohort (none was given)", escape(moodle.get("feedback_files", 0)))]
    for key, what in MOODLE_LISTS:
        items = moodle.get(key) or []
        if items:
            out.append('<p class="%s">%s (%d): %s</p>' % (escape(key.replace("_", "-")), escape(what), len(items),
                                                          escape(", ".join(str(i) for i in items))))
    out.append("</section>")
    return out


def _cause_cell(causes) -> str:
    """A part's causes in its cell: the main cause, the others one click away ("and 2 more")."""
    causes = cause_list(causes)
    if not causes:
        return ""
    out = '<div class="cause">%s</div>' % escape(causes[0])
    if len(causes) > 1:
        out += '<details class="cause"><summary>and %d more</summary>%s</details>' % (
            len(causes) - 1, "".join("<div>%s</div>" % escape(c) for c in causes[1:]))
    return out


def index_page(rows: Sequence[Dict[str, object]], parts: Sequence[str], part_totals: Dict[str, float],
               rubric_total: float, run: dict, summary_markdown: str = "",
               links: Sequence[Tuple[str, str]] = (), rubric_text: str = "", rubric_name: str = "",
               title: Optional[str] = None) -> str:
    """The index page.

    rows: one per student, sorted as shown first: {"student", "name", "status", "total",
    "marks": {part: marks}, "causes": {part: its causes of lost marks, main cause first (a list, or
    one cause)}, "page": the student's page relative to OUT, "limit": the capacity limit its sandbox reached, in words, or "", "pictures": {part: the
    data: URL of the thumbnail of its picture (a Q5 part that lost marks)}}; parts: the part columns
    in order; part_totals: {part: its marks}; run: the run's facts (run.json); summary_markdown:
    summary.md's text (its picture by a relative path); links: (relative path, what it is) of the
    other outputs, in order.
    """
    title = title or "Cohort: %d students" % len(rows)
    body = ["<h1>%s</h1>" % escape(title)]
    if not run.get("sandbox", True):
        body.append("<p><strong>--no-sandbox: student code ran with the marker's own privileges, network and "
                    "files.</strong></p>")
    if no_cgroup_note(run):
        body.append("<p><strong>%s</strong></p>" % escape(no_cgroup_note(run)))
    if links:
        body.append("<p>" + " · ".join('<a href="%s">%s</a>' % (escape(href), escape(what))
                                       for href, what in links) + "</p>")
    moodle = run.get("moodle") or {}
    without_row = set(moodle.get("submissions_without_row") or ())
    body += ["<h2>Gradebook</h2>",
             '<p class="note">Click a column\'s heading to sort by it (again: the other way round). Each part '
             'shows its marks and its main cause (the cause that explains most of its failed checks, advice '
             'that cost marks counted, or why it was not checked), its other causes under "more"; a Q5 part '
             'that lost marks, a small picture of the student\'s arm (solid) beside the reference (dashed), '
             'which opens their page.</p>',
             '<table id="gradebook">', "<thead><tr>",
             '<th data-col="student">student</th>', '<th data-col="name">name</th>',
             '<th data-col="status">status</th>']
    for part in parts:
        body.append('<th data-col="%s">%s<br><span class="note">of %s</span></th>' % (
            escape(part), escape(PART_LABELS.get(part, part)), escape(format_marks(part_totals.get(part, 0)))))
    body += ['<th data-col="total">total<br><span class="note">of %s</span></th>' % escape(format_marks(rubric_total)),
             "</tr></thead>", "<tbody>"]
    for r in rows:
        key = str(r["student"])
        cells = ['<td data-sort="%s"><a href="%s">%s</a></td>' % (escape(key), escape(r["page"]), escape(key)),
                 "<td>%s%s</td>" % (escape(r.get("name") or ""), '<div class="note">no worksheet row</div>'
                                    if key in without_row else ""),
                 '<td class="status-%s">%s%s</td>' % (escape(r["status"]), escape(r["status"]),
                                                     '<div class="cause">%s</div>' % escape(r["limit"])
                                                     if r.get("limit") else "")]
        marks, causes = r.get("marks") or {}, r.get("causes") or {}
        thumbs = r.get("pictures") or {}
        for part in parts:
            m = float(marks.get(part, 0.0))
            thumb = str(thumbs.get(part) or "")
            cells.append('<td class="num" data-sort="%s">%s%s%s</td>' % (
                escape(format_marks(m)), escape(format_marks(m)), _cause_cell(causes.get(part)),
                '<a class="arm" href="%s"><img src="%s" alt="%s: the arm beside the reference" width="120" '
                'height="90"></a>' % (escape(r["page"]), escape(thumb), escape(PART_LABELS.get(part, part)))
                if thumb.startswith("data:image/png;base64,") else ""))
        total = float(r.get("total") or 0.0)
        cells.append('<td class="num" data-sort="%s"><strong>%s</strong></td>' % (
            escape(format_marks(total)), escape(format_marks(total))))
        body.append('<tr data-key="%s">%s</tr>' % (escape(key), "".join(cells)))
    body += ["</tbody>", "</table>"]
    body += _moodle_section(moodle)
    if summary_markdown.strip():
        body += ['<section id="summary">', render_markdown(_demote(summary_markdown)), "</section>"]
    body.append("<h2>Rubric</h2>")
    body.append("<p>%s%s</p>" % (escape(rubric_name or "(no name)"),
                                 ": %s marks in all" % escape(format_marks(rubric_total))))
    if rubric_text:
        body.append("<details><summary>the rubric's YAML</summary><pre>%s</pre></details>" % escape(rubric_text))
    body += ["<h2>The run</h2>", '<table class="facts">']
    body += ["<tr><td>%s</td><td>%s</td></tr>" % (escape(k), escape(v)) for k, v in _run_facts(run)]
    body.append("</table>")
    return html_page(title, "\n".join(body), policy=INDEX_POLICY, script=SORT_SCRIPT)
