"""The feedback of one part in one screen: its causes, each once, and its DH table (no ROS).

Used by both reports a student reads: the checker's Markdown report
(:func:`cw1_ros.checker.report.write_report`) and the cohort grader's ``report.md``
(:func:`cw1.cohort.report.student_report`).  A *part* is either a
:class:`cw1.checking.results.PartResult` (the checker's own) or one entry of the ``parts`` list
of the checker's ``--json`` result (a dict, as ``result.json`` holds it); both are read the same
way:

* :func:`read_table` reads a part's ``"table"`` (the DH table read off the student's frames,
  the reference's, and their differences; docs/checking.md, "Machine-readable result")
  tolerantly: ``None`` when the part has none (no frames, an older result) or it is unusable;
* :func:`part_causes` lists a part's causes, each once, most important first, each with the
  checks it explains (and how many cases); :func:`main_cause` is the first of them; both take
  ``counted``, the checks whose advice costs marks (a rubric's, :mod:`cw1.cohort.rubric`): their
  advice counts as a failure there, since it is one for the student's marks;
* :func:`part_block` gives the Markdown lines of one part: heading, what it was found as, one
  line per cause, the student's table beside the reference with the differing cells marked.

The block is plain Markdown (headings, lists, tables): it renders with python-markdown and reads
as text.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

__all__ = ["LINK_PARAMS", "SENSE_PARAMS", "TABLE_ROWS", "TableRow", "Difference", "DHTable", "Cause", "read_table",
           "part_table", "part_causes",
           "main_cause", "part_block", "table_lines", "cause_lines", "cell"]

#: The link parameters of a DH row, in table order: a and d in metres, alpha and theta (the
#: offset) in radians.
LINK_PARAMS = ("a", "alpha", "d", "theta")
#: What a difference about a row's joint is about: which reading drives it, its sign, readings
#: taken as degrees.
SENSE_PARAMS = ("joint", "sign", "scale")
#: The rows of a DH table (the five frames).
TABLE_ROWS = 5
_HEADERS = {"a": "a (m)", "alpha": "α (rad)", "d": "d (m)", "theta": "θ offset (rad)"}
#: Smaller numbers are written 0 in a table (metres or radians: rounding of the fit).
_ZERO = 1e-9
_COUNT = re.compile(r"^(\d+ of \d+ [a-z]+)")


# --------------------------------------------------------------------------------------------
# the table
# --------------------------------------------------------------------------------------------
@dataclass
class TableRow:
    """One row of a DH table: row 1..5; joint "arm_joint_k", None (no joint drives it) or
    "several"; sign +1 or -1 (0 without a joint); form "standard", "modified" or the words of
    what it is; a, d in metres and alpha, theta (offset) in radians, None when undefined."""

    row: int
    joint: Optional[str] = None
    sign: int = 0
    form: str = "standard"
    a: Optional[float] = None
    alpha: Optional[float] = None
    d: Optional[float] = None
    theta: Optional[float] = None

    def value(self, param: str):
        return getattr(self, param, None) if param in LINK_PARAMS else None


@dataclass
class Difference:
    """One difference of the student's table from the reference: row 1..5, or None for the
    whole table; param "a", "alpha", "d", "theta", "joint", "sign", "form" or a word for the
    whole table; student, reference: numbers or text; words: the sentence to show."""

    row: Optional[int]
    param: str
    student: object = None
    reference: object = None
    words: str = ""

    def touches(self, row: int, params: Sequence[str]) -> bool:
        """Whether it is about one of ``params`` of ``row`` (a whole-table difference is about
        every row)."""
        return (self.row is None or self.row == row) and self.param in params


@dataclass
class DHTable:
    """The student's table (rows in order), the reference's (may be empty), the differences and
    the cause sentences of the diagnosis (empty in an older result)."""

    student: List[TableRow]
    reference: List[TableRow] = field(default_factory=list)
    differences: List[Difference] = field(default_factory=list)
    causes: List[str] = field(default_factory=list)

    def reference_row(self, row: int) -> Optional[TableRow]:
        return next((r for r in self.reference if r.row == row), None)


def _finite(value) -> Optional[float]:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _row_number(value) -> Optional[int]:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= TABLE_ROWS:
        return None
    return value


def _read_row(obj, index: int) -> Optional[TableRow]:
    if not isinstance(obj, dict):
        return None
    joint = obj.get("joint")
    sign = obj.get("sign", 0)
    form = obj.get("form")
    return TableRow(_row_number(obj.get("row")) or index + 1,
                    joint if isinstance(joint, str) and joint else None,
                    sign if sign in (1, -1) and not isinstance(sign, bool) else 0,
                    form if isinstance(form, str) and form else "standard",
                    *(_finite(obj.get(p)) for p in LINK_PARAMS))


def _read_rows(obj) -> List[TableRow]:
    if not isinstance(obj, list):
        return []
    rows = [_read_row(r, i) for i, r in enumerate(obj[:TABLE_ROWS])]
    return [r for r in rows if r is not None]


def read_table(obj) -> Optional[DHTable]:
    """The :class:`DHTable` of a part's ``"table"`` (a dict), or None when there is none or it
    has no student rows.  Read tolerantly: a malformed row or difference is left out, an unknown
    key is ignored, a number that is not finite is None, a row number outside 1..5 is the row's
    place."""
    if not isinstance(obj, dict):
        return None
    student = _read_rows(obj.get("student"))
    if not student:
        return None
    diffs = []
    for d in obj.get("differences") or ():
        if not isinstance(d, dict) or not isinstance(d.get("param"), str):
            continue
        words = d.get("words")
        diffs.append(Difference(_row_number(d.get("row")), d["param"], d.get("student"), d.get("reference"),
                                words.strip() if isinstance(words, str) else ""))
    causes = [c.strip() for c in obj.get("causes") or () if isinstance(c, str) and c.strip()]
    return DHTable(student, _read_rows(obj.get("reference")), diffs, causes)


def part_table(part) -> Optional[DHTable]:
    """The table of a part (a PartResult or a --json part), or None."""
    raw = part.get("table") if isinstance(part, dict) else getattr(part, "table", None)
    return raw if isinstance(raw, DHTable) else read_table(raw)


# --------------------------------------------------------------------------------------------
# the causes
# --------------------------------------------------------------------------------------------
@dataclass
class _View:
    name: str
    status: str
    detail: str
    cause: str
    notes: Tuple[str, ...] = ()
    cases: int = 0


def _views(part) -> List[_View]:
    out = []
    if isinstance(part, dict):
        for c in part.get("checks") or ():
            if isinstance(c, dict):
                out.append(_View(str(c.get("name", "")), str(c.get("status", "")).lower(),
                                 str(c.get("detail") or ""), str(c.get("cause") or "")))
        return out
    for c in getattr(part, "checks", ()):
        out.append(_View(c.name, c.status.lower(), c.summary, c.diagnosis or "",
                         tuple(f.note for f in c.failures), c.cases))
    return out


@dataclass
class Cause:
    """One cause of a part: its words ("" for a failed check no cause explains), advice or not,
    and the checks it explains: (check name, what of it: "9 of 10 cases" or "")."""

    text: str
    advice: bool = False
    checks: List[Tuple[str, str]] = field(default_factory=list)

    def line(self) -> str:
        """'words — check: 9 of 10 cases; check', or for an unexplained check 'check: its detail'."""
        if not self.text:
            name, what = self.checks[0]
            return "%s: %s" % (name, what or "failed")
        named = "; ".join("%s: %s" % (n, w) if w else n for n, w in self.checks)
        return "%s — %s" % (self.text.rstrip("."), named) if named else self.text.rstrip(".")


def _how_many(view: _View, cause: str) -> str:
    explained = sum(1 for n in view.notes if n == cause)
    if explained and view.cases:
        return "%d of %d %s" % (explained, view.cases, "case" if view.cases == 1 else "cases")
    m = _COUNT.match(view.detail)
    return m.group(1) if m else ""


def _failing(view: _View) -> bool:
    return view.status in ("fail", "error")


#: What follows '; ' inside one sentence ("d1 = 0.075 m; the figure's is 0.147 m", "A; or B",
#: "frame 5 at arm_link_5 (d5 = 0.130 m); on the joint positions it is at arm_link_ee ...").
_GOES_ON = ("; or ", "; the ", "; in the ", "; on the ")


def _segments(text: str) -> List[str]:
    """The sentences of causes joined with '; ': split there, but not inside brackets and not
    where the sentence goes on (:data:`_GOES_ON`)."""
    out, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += 1 if ch in "([" else -1 if ch in ")]" else 0
        if ch == ";" and depth <= 0 and text[i + 1:i + 2] == " " and not any(text.startswith(g, i) for g in _GOES_ON):
            out.append(text[start:i])
            start = i + 1
    out.append(text[start:])
    return [t.strip() for t in out if t.strip()]


def _sentences(cause: str, words: Sequence[str]) -> List[str]:
    """The sentences of a cause joined with '; ': each of ``words`` (the diagnosis's sentences,
    or in an older result the table's difference words; they may hold '; ' themselves) found
    in it as a whole sentence -- from the start or a '; ' to the end or a '; ' -- is one
    sentence, the rest is split at '; '."""
    spans: List[Tuple[int, int]] = []
    for w in sorted({w for w in words if w}, key=len, reverse=True):
        i = cause.find(w)
        while i >= 0:
            j = i + len(w)
            whole = (i == 0 or cause.endswith("; ", 0, i)) and (j == len(cause) or cause.startswith("; ", j))
            if whole and not any(a < j and i < b for a, b in spans):
                spans.append((i, j))
            i = cause.find(w, i + 1)
    sentences: List[str] = []
    at = 0
    for i, j in sorted(spans) + [(len(cause), len(cause))]:
        sentences += [t.strip("; ") for t in _segments(cause[at:i]) if t.strip("; ")]
        if j > i:
            sentences.append(cause[i:j])
        at = j
    return sentences


def _decisive(views: Sequence[_View]) -> Optional[_View]:
    failing = [v for v in views if _failing(v)]
    return next((v for v in failing if v.name.endswith("(a)")), failing[0] if failing else None)


def part_causes(part, counted: Sequence[str] = ()) -> List[Cause]:
    """The causes of one part (a PartResult or a --json part dict), each once, most important
    first: the causes of failed checks, those explaining more checks first, then in the order
    the checks come; then one entry for each failed check no cause explains; then the advice
    (and the advice checks no cause explains).  In a Q5 part with a table, a check's cause is
    sentences joined with '; ' (the table's mistakes, each kind once): each sentence (a
    difference's words found in it, else what lies between '; ') is a cause; when no failed
    check has a cause, the table's differences are the causes of its level (a) check.
    counted: names of checks whose advice costs marks: their advice is taken as a failure."""
    views = [_View(v.name, "fail", v.detail, v.cause, v.notes, v.cases) if v.status == "advice" and v.name in counted
             else v for v in _views(part)]
    table = part_table(part)
    order: List[Cause] = []
    by_text = {}

    def add(text: str, view: _View, advice: bool):
        cause = by_text.get(text)
        if cause is None:
            cause = by_text[text] = Cause(text, advice)
            order.append(cause)
        cause.advice = cause.advice and advice
        if all(n != view.name for n, _ in cause.checks):
            cause.checks.append((view.name, _how_many(view, text)))

    decisive = _decisive(views)
    for v in views:
        if not v.cause or v.status == "pass":
            continue
        # the diagnosis's own sentences when the result has them (they partition the cause
        # exactly), else the differences' words (an older result)
        words = (table.causes or [d.words for d in table.differences]) if table is not None else []
        for text in (_sentences(v.cause, words) if table is not None else [v.cause]):
            add(text, v, v.status == "advice")
    if table is not None and decisive is not None and not any(_failing(v) and v.cause for v in views):
        for d in table.differences:
            if d.words:
                add(d.words, decisive, False)
    fails = [c for c in order if not c.advice]
    rank = {id(c): i for i, c in enumerate(fails)}
    fails.sort(key=lambda c: (-len(c.checks), rank[id(c)]))
    explained = {n for c in fails for n, _ in c.checks}
    bare = [Cause("", False, [(v.name, v.detail)]) for v in views if _failing(v) and v.name not in explained]
    advice = [c for c in order if c.advice]
    explained |= {n for c in advice for n, _ in c.checks}
    advice += [Cause("", True, [(v.name, v.detail)]) for v in views
               if v.status == "advice" and v.name not in explained]
    return fails + bare + advice


def main_cause(part, counted: Sequence[str] = ()) -> str:
    """The words of a part's first cause (:func:`part_causes`, ``counted`` as there), "" when
    nothing failed; a failed check no cause explains gives its name and detail."""
    causes = [c for c in part_causes(part, counted) if not c.advice]
    return (causes[0].text or causes[0].line()) if causes else ""


def cause_lines(causes: Sequence[Cause]) -> List[str]:
    """Markdown list items: the failing causes (causes explaining the same checks, as a table's
    differences do, under one item naming the checks), then 'Advice (not counted as
    failures):' and the advice."""
    out: List[str] = []
    fails = [c for c in causes if not c.advice]
    i = 0
    while i < len(fails):
        same = [c for c in fails[i:] if c.text and c.checks == fails[i].checks]
        if fails[i].text and len(same) > 1:
            # causes that explain the same checks (the sentences of a table's cause): the checks once
            named = " and ".join("%s (%s)" % (n, w) if w else n for n, w in fails[i].checks)
            out.append("- These explain %s:" % named)
            out += ["    - %s" % c.text.rstrip(".") for c in same]
            fails = fails[:i + 1] + [c for c in fails[i + 1:] if c not in same]
        else:
            out.append("- %s" % fails[i].line())
        i += 1
    advice = [c for c in causes if c.advice]
    if advice:
        out += ["", "Advice (not counted as failures):", ""] + ["- %s" % c.line() for c in advice]
    return out


# --------------------------------------------------------------------------------------------
# Markdown
# --------------------------------------------------------------------------------------------
def cell(text) -> str:
    """Text for one Markdown table cell: one line, '|' escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _number(value, param: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    v = _finite(value)
    if v is None:
        return str(value)
    if param in ("alpha", "theta"):
        k = v / (math.pi / 2)
        if abs(k - round(k)) < 1e-6 and abs(round(k)) <= 4:
            return {0: "0", 1: "π/2", -1: "-π/2", 2: "π", -2: "-π", 3: "3π/2", -3: "-3π/2", 4: "2π",
                    -4: "-2π"}[int(round(k))]
    if abs(v) < _ZERO:
        return "0"
    return "%.4g" % v


def _joint(row: Optional[TableRow]) -> str:
    if row is None:
        return "-"
    if row.joint is None:
        return "none"
    if row.joint == "several":
        return "several"
    return ("-" if row.sign < 0 else "+") + row.joint


def _differs(a, b) -> bool:
    if a is None or b is None:
        return a is not b
    return abs(a - b) > 1e-6


def table_lines(table: DHTable) -> List[str]:
    """The student's rows with the reference beside them: a cell that differs is
    '**yours** (reference)', from the difference listed for it (a whole-table or form
    difference marks every cell of the rows it is about that is not the reference's)."""
    forms = any(r.form != "standard" for r in table.student + table.reference) or \
        any(d.param == "form" for d in table.differences)
    head = ["row", "joint"] + ([_HEADERS[p] for p in LINK_PARAMS]) + (["form"] if forms else [])
    out = ["| %s |" % " | ".join(head), "|%s" % ("---|" * len(head))]
    for row in table.student:
        ref = table.reference_row(row.row)
        whole = [d for d in table.differences if d.touches(row.row, ("form",)) or
                 (d.row is None and d.param not in LINK_PARAMS + SENSE_PARAMS)]
        cells = [str(row.row)]
        sense = [d for d in table.differences if d.touches(row.row, SENSE_PARAMS)]
        text = _joint(row) + (" in degrees" if any(d.param == "scale" for d in sense) else "")
        if sense or (whole and ref is not None and (ref.joint, ref.sign) != (row.joint, row.sign)):
            text = "**%s** (%s)" % (text, _joint(ref) if ref is not None else
                                    _number(sense[0].reference, "joint") if sense else "-")
        cells.append(text)
        for p in LINK_PARAMS:
            mine = [d for d in table.differences if d.touches(row.row, (p,))]
            text = _number(row.value(p), p)
            if mine:
                theirs = mine[0].reference if mine[0].reference is not None else (ref.value(p) if ref else None)
                text = "**%s** (%s)" % (text, _number(theirs, p))
            elif whole and ref is not None and _differs(row.value(p), ref.value(p)):
                text = "**%s** (%s)" % (text, _number(ref.value(p), p))
            cells.append(text)
        if forms:
            text = row.form
            if ref is not None and ref.form != row.form:
                text = "**%s** (%s)" % (row.form, ref.form)
            cells.append(text)
        out.append("| %s |" % " | ".join(cell(c) for c in cells))
    return out


def part_block(label: str, part, verdict: str, marks: str = "", level: int = 2,
               extra: Sequence[str] = (), counted: Sequence[str] = ()) -> List[str]:
    """The Markdown lines of one part: '## label: verdict[, marks]', what it was found as,
    ``extra`` lines (the marks it lost, ...), its causes (:func:`part_causes`, ``counted`` as
    there), and its table (Q5 parts with one)."""
    out = ["%s %s: %s%s" % ("#" * level, label, verdict, (", " + marks) if marks else ""), ""]
    names = part.get("names") if isinstance(part, dict) else getattr(part, "names", None)
    if names:
        shown = list(names)
        text = ", ".join(shown[:5]) + (" and %d more" % (len(shown) - 5) if len(shown) > 5 else "")
        out += ["Found as %s." % text, ""]
    if extra:
        out += list(extra) + [""]
    causes = part_causes(part, counted)
    if causes:
        out += cause_lines(causes) + [""]
    elif verdict == "pass":
        out += ["Every check passed.", ""]
    table = part_table(part)
    if table is not None:
        out += ["Your DH table, read off your frames; where it differs from the reference: **yours** "
                "(the reference's):", ""] + table_lines(table) + [""]
    return out
