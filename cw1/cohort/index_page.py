"""``OUT/index.html``: the marker's page of a graded cohort (HTML, no ROS).

One self-contained page (inline CSS, one small inline script, nothing fetched but the files of
OUT beside it): the gradebook (one row per student: the student's key linking to their page
``<student>/report.html``, the name, the status, each part's marks with its main cause, the
total), sortable by any column with a click on its heading (or Enter) and readable as a plain
table with scripts off; links to the other outputs (the Moodle files, the gradebook CSV, the
summary, ``similarity.html`` when there is one); the summary with its picture; the rubric; the
run (checker version, when, ``-j``, seconds).
"""
from __future__ import annotations

import re
from typing import Dict, List, Optional, Sequence, Tuple

from cw1.checking.results import PART_LABELS

from .rubric import format_marks
from .webpage import escape, html_page, render_markdown

__all__ = ["INDEX_POLICY", "SORT_SCRIPT", "index_page"]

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
    if run.get("shard"):
        facts.append(("shard", str(run["shard"])))
    if run.get("merged_from"):
        facts.append(("merged from", ", ".join(str(m) for m in run["merged_from"])))
    if run.get("interrupted"):
        facts.append(("interrupted", "yes: not graded: %s" % (", ".join(run.get("not_graded") or []) or "-")))
    return facts


def index_page(rows: Sequence[Dict[str, object]], parts: Sequence[str], part_totals: Dict[str, float],
               rubric_total: float, run: dict, summary_markdown: str = "",
               links: Sequence[Tuple[str, str]] = (), rubric_text: str = "", rubric_name: str = "",
               title: Optional[str] = None) -> str:
    """The index page.

    rows: one per student, sorted as shown first: {"student", "name", "status", "total",
    "marks": {part: marks}, "causes": {part: main cause}, "page": the student's page relative to
    OUT}; parts: the part columns in order; part_totals: {part: its marks}; run: the run's facts
    (run.json); summary_markdown: summary.md's text (its picture by a relative path);
    links: (relative path, what it is) of the other outputs, in order.
    """
    title = title or "Cohort: %d students" % len(rows)
    body = ["<h1>%s</h1>" % escape(title)]
    if not run.get("sandbox", True):
        body.append("<p><strong>--no-sandbox: student code ran with the marker's own privileges, network and "
                    "files.</strong></p>")
    if links:
        body.append("<p>" + " · ".join('<a href="%s">%s</a>' % (escape(href), escape(what))
                                       for href, what in links) + "</p>")
    body += ["<h2>Gradebook</h2>",
             '<p class="note">Click a column\'s heading to sort by it (again: the other way round). Each part '
             'shows its marks and its main cause (the cause that explains most of its failed checks, or why '
             'it was not checked).</p>',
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
                 "<td>%s</td>" % escape(r.get("name") or ""),
                 '<td class="status-%s">%s</td>' % (escape(r["status"]), escape(r["status"]))]
        marks, causes = r.get("marks") or {}, r.get("causes") or {}
        for part in parts:
            m = float(marks.get(part, 0.0))
            cause = causes.get(part) or ""
            cells.append('<td class="num" data-sort="%s">%s%s</td>' % (
                escape(format_marks(m)), escape(format_marks(m)),
                '<div class="cause">%s</div>' % escape(cause) if cause else ""))
        total = float(r.get("total") or 0.0)
        cells.append('<td class="num" data-sort="%s"><strong>%s</strong></td>' % (
            escape(format_marks(total)), escape(format_marks(total))))
        body.append('<tr data-key="%s">%s</tr>' % (escape(key), "".join(cells)))
    body += ["</tbody>", "</table>"]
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
