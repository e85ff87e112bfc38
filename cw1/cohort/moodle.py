"""Moodle's grading worksheet and feedback zip: the marks and the feedback going back (no ROS).

**The grading worksheet** is the CSV of an assignment's "Download grading worksheet" (Moodle's
offline grading worksheet): a UTF-8 byte order mark, a header row and one row per participant,
fields quoted as PHP's ``fputcsv`` quotes them (a field with a space, a comma, a quote or a line
break is quoted, a quote doubled), lines ending in LF (CRLF once a spreadsheet saved it).  Its
columns, in the order of mod/assign's grading table (``gradingtable.php``), headed by mod_assign's
English strings: ``Identifier`` (``recordid``: ``Participant N``), ``Full name``, the identity
fields the site shows (``Email address``, ``ID number``, …), ``Status``, ``Group``
(``submissionteam``, when students submit in groups), ``Marker`` (with marking allocation),
``Grade``, ``Maximum Grade`` (``maxgrade``: the language file defines it twice, and the later
``'Maximum Grade'`` is what Moodle writes; ``Scale`` instead in an assignment graded with a scale),
``Marking workflow state`` (with marking workflow), ``Grade can be changed``, ``Last modified
(submission)``, the submission plugins' text (``Online text``), ``Last modified (grade)``, the
feedback plugins' text (``Feedback comments``), ``Final grade`` and others, by the assignment's
settings.

Its importer ("Upload grading worksheet", ``importgradeslib.php``) finds the columns whose
header is exactly ``Identifier``, ``Grade`` and ``Last modified (grade)`` (it needs the three)
and a feedback plugin's own (``Feedback comments``); it takes the participant number from
``Identifier`` by cutting ``Participant `` off, reads Grade as a number (``.`` always works as
the decimal point), skips an empty grade or one outside 0..Maximum grade, and skips the row when
the grade was changed in Moodle more than 60 s after the worksheet's ``Last modified (grade)``
(unless "Allow updating records that have been modified more recently in Moodle than in the
spreadsheet" is ticked).  ``Feedback comments`` is stored as the comment's HTML.  The grader finds
those columns the same way (exactly), and the ones only it reads (:data:`READ_COLUMNS`: the
maximum, ``Full name``, ``Status``, ``Grade can be changed``, ``Scale``) by their header with case
and surrounding spaces ignored.

:func:`fill_worksheet` writes the marks into a downloaded worksheet: only the ``Grade`` and
``Feedback comments`` cells of the rows of graded participants change; every other byte (the
headers, the mark, the other cells and columns, their quoting, the line ends, rows without a
submission) stays as it was.
``Last modified (grade)`` is left as Moodle wrote it, so a grade a marker changed in Moodle after
downloading the worksheet is not overwritten by the import.  :func:`make_worksheet` makes a
worksheet of the same layout from the cohort alone (no download: its ``Last modified (grade)``
is the time it was written, ISO 8601 in UTC, which PHP reads).

**The feedback zip** ("Upload multiple feedback files in a zip") holds each participant's files in
a folder ``<Full name>_<participant id>_assignfeedback_file_``: the importer splits each path
part on ``_`` into at most five fields and takes the participant id from the second, the plugin
type and name from the third and fourth (so the name must hold no ``_``: Moodle's own downloads
make it a space, and so does :func:`feedback_folder`).

The participant id of a student is the number in the Moodle folder of their submission
(``<Full name>_<participant id>_assignsubmission_file_``, :func:`cw1.cohort.students.participant_id`),
the same number as the worksheet's ``Participant N``.
"""
from __future__ import annotations

import datetime
import html
import os
import re
import zipfile
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple, Union

from cw1.checking.results import PART_LABELS

from .rubric import format_marks
from .summary import cause_list

__all__ = ["IDENTIFIER", "FULL_NAME", "GRADE", "MAXIMUM", "MODIFIED_GRADE", "FEEDBACK", "PARTICIPANT", "STATUS",
           "CAN_CHANGE", "SCALE", "READ_COLUMNS", "WORKSHEET_COLUMNS", "NOT_GRADED", "FEEDBACK_LIMIT", "FeedbackEntry", "Worksheet", "WorksheetResult",
           "parse_worksheet", "read_worksheet", "fill_worksheet", "make_worksheet", "format_grade", "scale_grade",
           "feedback_comment", "feedback_folder", "write_feedback_zip", "unmatched_text"]

#: The importer's columns, found by their exact header as Moodle's importer finds them.
IDENTIFIER, GRADE, MODIFIED_GRADE, FEEDBACK = "Identifier", "Grade", "Last modified (grade)", "Feedback comments"
#: The columns only the grader reads, found with case and surrounding spaces ignored (Moodle
#: writes ``Maximum Grade``; ``Maximum grade`` was its other definition, and a spreadsheet may
#: change case).
FULL_NAME, STATUS, MAXIMUM, CAN_CHANGE, SCALE = "Full name", "Status", "Maximum Grade", "Grade can be changed", "Scale"
READ_COLUMNS = (MAXIMUM, FULL_NAME, STATUS, CAN_CHANGE, SCALE)
#: What Moodle writes before the participant number in Identifier ("Participant 123456").
PARTICIPANT = "Participant "
#: The columns of a worksheet made without a download, in Moodle's order.
WORKSHEET_COLUMNS = (IDENTIFIER, FULL_NAME, "Email address", STATUS, GRADE, MAXIMUM, CAN_CHANGE,
                     "Last modified (submission)", MODIFIED_GRADE, FEEDBACK)
_REQUIRED = (IDENTIFIER, GRADE, MODIFIED_GRADE)
#: The statuses whose marks are not written into Moodle: the grader could not check the submission
#: (error), or not to the end (timeout: a hanging node, or a machine too loaded); the marker decides.
NOT_GRADED = ("error", "timeout")
#: The longest feedback comment written (characters of its HTML).
FEEDBACK_LIMIT = 1500
_BOM = "\ufeff"
_NEEDS_QUOTES = re.compile(r'[,"\s\\]')
_NUMBER = re.compile(r"^\s*[0-9]+(?:[.,][0-9]*)?\s*$")
_NOT_IN_NAME = re.compile(r'[\x00-\x1f\x7f/\\:*?"<>|_]+')


@dataclass
class _Row:
    fields: List[str]          # the raw text of each field, quotes included
    end: str                   # the raw line end ("\n", "\r\n", "\r" or "" at the end of the file)


@dataclass
class Worksheet:
    """A parsed grading worksheet that writes itself back byte for byte.

    bom: the file began with a UTF-8 byte order mark; header: the column names; rows: the raw
    records (the first is the header).  :meth:`cell` and :meth:`set_cell` read and replace one
    cell of a data row (0 = the first row after the header).
    """

    bom: bool
    header: List[str]
    records: List[_Row]

    @property
    def rows(self) -> int:
        return len(self.records) - 1

    def column(self, name: str) -> int:
        """The index of an importer's column: the first whose header is exactly ``name``, as
        Moodle's importer compares them; -1 when there is none."""
        return next((i for i, h in enumerate(self.header) if h == name), -1)

    def find(self, name: str) -> int:
        """The index of a column only the grader reads: the first whose header is ``name`` with
        case and surrounding spaces ignored; -1 when there is none."""
        want = name.strip().casefold()
        return next((i for i, h in enumerate(self.header) if h.strip().casefold() == want), -1)

    def cell(self, row: int, column: int) -> str:
        fields = self.records[row + 1].fields
        return _unquote(fields[column]) if column < len(fields) else ""

    def set_cell(self, row: int, column: int, value: str):
        fields = self.records[row + 1].fields
        if column >= len(fields):
            raise ValueError("row %d of the worksheet has %d cells, not %d" % (row + 2, len(fields), column + 1))
        fields[column] = quote_field(value)

    def text(self) -> str:
        return (_BOM if self.bom else "") + "".join(",".join(r.fields) + r.end for r in self.records)

    def data(self) -> bytes:
        return self.text().encode("utf-8")


def quote_field(value: str) -> str:
    """One CSV field as PHP's fputcsv writes it (Moodle's worksheet): quoted, with quotes doubled,
    when it holds a comma, a quote, a backslash or white space; else as it is."""
    value = str(value)
    return '"%s"' % value.replace('"', '""') if _NEEDS_QUOTES.search(value) else value


def _unquote(raw: str) -> str:
    if raw.startswith('"'):
        body = raw[1:-1] if raw.endswith('"') and len(raw) > 1 else raw[1:]
        return body.replace('""', '"')
    return raw


def _split_records(text: str) -> List[_Row]:
    """The records of CSV text as raw fields and line ends (RFC 4180 quoting; a line break inside
    quotes belongs to the field)."""
    records, fields, i, n = [], [], 0, len(text)
    start = 0
    while True:
        if i < n and text[i] == '"':
            i += 1
            while i < n:
                if text[i] == '"':
                    if i + 1 < n and text[i + 1] == '"':
                        i += 2
                        continue
                    i += 1
                    break
                i += 1
            else:
                raise ValueError("the worksheet ends inside a quoted field (record %d)" % (len(records) + 1))
        while i < n and text[i] not in ',\r\n':
            i += 1
        fields.append(text[start:i])
        if i < n and text[i] == ",":
            i += 1
            start = i
            continue
        end = "\r\n" if text.startswith("\r\n", i) else text[i:i + 1]
        records.append(_Row(fields, end))
        i += len(end)
        start, fields = i, []
        if i >= n:
            break
    if records and records[-1].fields == [""] and records[-1].end == "":
        records.pop()
    return records


def parse_worksheet(data: bytes) -> Worksheet:
    """The :class:`Worksheet` of a downloaded file's bytes.  ValueError when it is not UTF-8, has
    no header, lacks a column the importer needs (Identifier, Grade, Last modified (grade)) or
    the maximum (Maximum Grade), belongs to an assignment graded with a scale (a Scale column), or
    has a row whose cells are more or fewer than the header's; a missing column is named with the
    headers the file has."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError("the worksheet is not UTF-8 text (%s): download it again from Moodle" % exc) from None
    bom = text.startswith(_BOM)
    records = _split_records(text[1:] if bom else text)
    if not records:
        raise ValueError("the worksheet is empty")
    header = [_unquote(f) for f in records[0].fields]
    sheet = Worksheet(bom, header, records)
    has = ", ".join(header) or "no headers"
    missing = [c for c in _REQUIRED if sheet.column(c) < 0]
    if missing:
        raise ValueError("the worksheet has no column %s (it has: %s); Moodle's importer needs Identifier, "
                         "Grade and Last modified (grade), headed exactly so" % (", ".join(missing), has))
    if sheet.find(SCALE) >= 0:
        raise ValueError("the worksheet has a Scale column: its assignment is graded with a scale, whose grades "
                         "are the scale's words, and grade_cohort.py gives marks; set the assignment's grade type "
                         "to Point (Edit settings, Grade) and download the worksheet again")
    if sheet.find(MAXIMUM) < 0:
        raise ValueError("the worksheet has no column Maximum Grade (it has: %s): grade_cohort.py scales the "
                         "marks to each row's maximum" % has)
    for k, r in enumerate(records[1:], start=2):
        if len(r.fields) != len(header):
            raise ValueError("record %d of the worksheet has %d cells, the header %d" % (k, len(r.fields), len(header)))
    return sheet


def read_worksheet(path: str) -> Worksheet:
    """:func:`parse_worksheet` of a file; ValueError when it cannot be read."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(64 * 1024 * 1024)
    except OSError as exc:
        raise ValueError("cannot read the worksheet %s: %s" % (path, exc.strerror or exc)) from None
    return parse_worksheet(data)


def _number(text: str) -> Optional[float]:
    if not _NUMBER.match(text or ""):
        return None
    return float(text.strip().replace(",", "."))


def scale_grade(total: float, rubric_total: float, maximum: float) -> float:
    """The worksheet's grade of a total: total / rubric_total * maximum, within 0..maximum."""
    if not rubric_total > 0:
        return 0.0
    return min(max(float(total) / rubric_total * maximum, 0.0), maximum)


def format_grade(value: float) -> str:
    """A grade as Moodle's worksheet writes it: two decimals, '.' the decimal point ('43.75')."""
    return "%.2f" % (round(float(value), 2) + 0.0)


@dataclass
class FeedbackEntry:
    """What goes back to Moodle of one graded student.

    student: the key; participant: the Moodle participant id ("" when the submission came
    without one); name: the full name; status: the gradebook status; total: the marks by the
    rubric; parts: [(part, marks, of, its causes of lost marks, the main one first: a list, or
    one cause)] in rubric order; page: the feedback page (HTML text); graded: the marks may go
    into Moodle (every status but those of NOT_GRADED).
    """

    student: str
    participant: str
    name: str
    status: str
    total: float
    parts: List[Tuple[str, float, float, Union[str, Sequence[str]]]]
    page: str
    graded: bool = True


@dataclass
class WorksheetResult:
    """What filling a worksheet did: rows filled; rows_without_submission: (identifier, name);
    submissions_without_row: (student key, name); not_graded: (student key, name, status): in the
    worksheet but left blank (the grader could not grade them); locked: (identifier, name) of rows
    filled whose Grade can be changed is No (locked or overridden in Moodle's gradebook: the
    importer skips them); no_participant: students without
    a Moodle participant id (they cannot go into the worksheet or the zip)."""

    filled: int = 0
    rows_without_submission: List[Tuple[str, str]] = field(default_factory=list)
    submissions_without_row: List[Tuple[str, str]] = field(default_factory=list)
    not_graded: List[Tuple[str, str, str]] = field(default_factory=list)
    no_participant: List[Tuple[str, str]] = field(default_factory=list)
    no_feedback_column: bool = False
    names: Dict[str, str] = field(default_factory=dict)
    locked: List[Tuple[str, str]] = field(default_factory=list)


def _clip(text: str, limit: int) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:max(0, limit - 1)].rstrip() + "\u2026"


def feedback_comment(entry: FeedbackEntry, rubric_total: float, grade: Optional[str] = None,
                     maximum: Optional[str] = None, page_name: str = "report.html",
                     limit: int = FEEDBACK_LIMIT) -> str:
    """The worksheet's Feedback comments of one student: short HTML (every text escaped) with the
    marks, each part's marks and every cause of its lost marks (one after its marks, several in
    a list of their own), and where the full report is (the feedback file page_name); at most
    ``limit`` characters, causes shortened first, then the last ones left to the report."""
    def build(cause_limit: Optional[int], most: int) -> str:
        head = "Marks: %s of %s" % (format_marks(entry.total), format_marks(rubric_total))
        if grade is not None and maximum is not None:
            head += " (grade %s of %s)" % (grade, maximum)
        out = ["<p><strong>%s</strong>, %s.</p>" % (html.escape(head), html.escape(entry.status.replace("_", " "))),
               "<ul>"]
        for part, marks, of, causes in entry.parts:
            line = "%s: %s of %s" % (PART_LABELS.get(part, part), format_marks(marks), format_marks(of))
            causes = [_clip(c, cause_limit) if cause_limit else " ".join(c.split())
                      for c in (cause_list(causes) if cause_limit != 0 else ())]
            if len(causes) > most:
                causes = causes[:most] + ["and %d more: see %s" % (len(causes) - most, page_name)]
            if len(causes) == 1:
                line += ": " + causes[0]
            out.append("<li>%s%s</li>" % (html.escape(line), "<ul>%s</ul>" % "".join(
                "<li>%s</li>" % html.escape(c) for c in causes) if len(causes) > 1 else ""))
        out += ["</ul>", "<p>%s</p>" % html.escape(
            "The whole report, check by check, is the feedback file %s." % page_name)]
        return "".join(out)

    for cause_limit, most in ((None, 99), (300, 99), (160, 99), (80, 99), (80, 4), (60, 2), (40, 1), (0, 0)):
        text = build(cause_limit, most)
        if len(text) <= limit:
            return text
    return text[:limit]


def _entries_by_participant(entries: Sequence[FeedbackEntry]) -> Dict[str, FeedbackEntry]:
    return {e.participant: e for e in entries if e.participant}


def _participant_of(identifier: str) -> str:
    ident = identifier.strip()
    return ident[len(PARTICIPANT):].strip() if ident.startswith(PARTICIPANT) else ""


def fill_worksheet(sheet: Worksheet, entries: Sequence[FeedbackEntry], rubric_total: float,
                   page_name: str = "report.html") -> WorksheetResult:
    """Write Grade and Feedback comments of every graded student with a row into sheet (in place);
    returns what matched and what did not.  A row's grade is the total scaled to its Maximum
    grade (ValueError when a row to fill has no number there)."""
    result = WorksheetResult()
    by_id = _entries_by_participant(entries)
    result.no_participant = [(e.student, e.name) for e in entries if not e.participant]
    ident_col, grade_col = sheet.column(IDENTIFIER), sheet.column(GRADE)
    max_col, feedback_col, name_col = sheet.find(MAXIMUM), sheet.column(FEEDBACK), sheet.find(FULL_NAME)
    can_change = sheet.find(CAN_CHANGE)
    result.no_feedback_column = feedback_col < 0
    seen = set()
    for row in range(sheet.rows):
        identifier = sheet.cell(row, ident_col)
        pid = _participant_of(identifier)
        name = sheet.cell(row, name_col) if name_col >= 0 else ""
        entry = by_id.get(pid)
        if entry is None:
            result.rows_without_submission.append((identifier, name))
            continue
        seen.add(pid)
        result.names[pid] = name
        if not entry.graded:
            result.not_graded.append((entry.student, entry.name or name, entry.status))
            continue
        maximum = _number(sheet.cell(row, max_col))
        if maximum is None:
            raise ValueError("the worksheet's row of %s has no number in %s (it has %s)"
                             % (identifier, sheet.header[max_col].strip(), sheet.cell(row, max_col) or "nothing"))
        grade = format_grade(scale_grade(entry.total, rubric_total, maximum))
        sheet.set_cell(row, grade_col, grade)
        if feedback_col >= 0:
            sheet.set_cell(row, feedback_col, feedback_comment(entry, rubric_total, grade, format_grade(maximum),
                                                               page_name))
        result.filled += 1
        if can_change >= 0 and sheet.cell(row, can_change).strip().casefold() == "no":
            result.locked.append((identifier, name))
    result.submissions_without_row = [(e.student, e.name) for e in entries if e.participant and e.participant not in seen]
    return result


def make_worksheet(entries: Sequence[FeedbackEntry], rubric_total: float, when: datetime.datetime,
                   page_name: str = "report.html") -> Worksheet:
    """A worksheet in Moodle's layout (WORKSHEET_COLUMNS, a BOM, LF line ends) of the students with
    a participant id, by participant id; Maximum grade is the rubric's total, Last modified (grade)
    ``when`` (ISO 8601, UTC)."""
    stamp = when.astimezone(datetime.timezone.utc).replace(microsecond=0).isoformat()
    rows = [_Row([quote_field(c) for c in WORKSHEET_COLUMNS], "\n")]
    maximum = format_grade(rubric_total)
    for e in sorted((e for e in entries if e.participant), key=lambda e: int(e.participant)):
        grade = format_grade(e.total) if e.graded else ""
        comment = feedback_comment(e, rubric_total, grade, maximum, page_name) if e.graded else ""
        cells = [PARTICIPANT + e.participant, e.name, "", "Submitted for grading", grade, maximum, "Yes", "-",
                 stamp, comment]
        rows.append(_Row([quote_field(c) for c in cells], "\n"))
    return Worksheet(True, list(WORKSHEET_COLUMNS), rows)


def feedback_folder(name: str, participant: str) -> str:
    """The zip folder of one participant's feedback files: ``<Full name>_<id>_assignfeedback_file_``,
    the name as Moodle makes it for a file name (``_``, ``/``, ``\\``, ``:``, ``*``, ``?``,
    ``"``, ``<``, ``>``, ``|`` and control characters become a space; "Participant" when empty)."""
    if not participant.isdigit():
        raise ValueError("a participant id is a number, not %r" % participant)
    clean = " ".join(_NOT_IN_NAME.sub(" ", name).split()) or "Participant"
    return "%s_%s_assignfeedback_file_" % (clean, participant)


def write_feedback_zip(path: str, entries: Sequence[FeedbackEntry], names: Optional[Dict[str, str]] = None,
                       page_name: str = "report.html") -> List[str]:
    """Write the feedback zip: the page of every graded student with a participant id, in the
    worksheet or not (Moodle's zip importer matches each folder to its participant by itself), as
    ``<folder>/page_name``; a student the grader could not grade to the end (status error or
    timeout) has none: their grade is the marker's.  names: {participant: full name} to prefer
    (the worksheet's).  Returns the member names, in order."""
    names = names or {}
    members = []
    with zipfile.ZipFile(path + ".tmp", "w", zipfile.ZIP_DEFLATED) as zf:
        for e in sorted(entries, key=lambda e: (len(e.participant), e.participant)):
            if not e.participant or not e.graded:
                continue
            member = "%s/%s" % (feedback_folder(names.get(e.participant) or e.name, e.participant), page_name)
            info = zipfile.ZipInfo(member, date_time=(2000, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, e.page.encode("utf-8"))
            members.append(member)
    os.replace(path + ".tmp", path)
    return members


def unmatched_text(result: WorksheetResult, worksheet: str) -> str:
    """OUT/moodle/unmatched.txt: every row and student that did not get or give a grade, one a line."""
    out = ["# What did not match between %s and the graded cohort" % worksheet, ""]
    sections = [
        ("Worksheet rows without a submission (left blank)", ["%s (%s)" % (i, n) if n else i
                                                              for i, n in result.rows_without_submission]),
        ("Submissions without a worksheet row (no grade in grades.csv, which holds the participants Moodle listed "
         "when the worksheet was downloaded, such as one group's; their feedback file is in feedback.zip, which "
         "Moodle matches to each participant by itself: enter their grades in Moodle)",
         ["%s (%s)" % (k, n) if n else k for k, n in result.submissions_without_row]),
        ("In the worksheet but not graded to the end (status error or timeout: grade left blank and no feedback "
         "file, for the marker)",
         ["%s (%s): %s" % (k, n, s) if n else "%s: %s" % (k, s) for k, n, s in result.not_graded]),
        ("Submissions without a Moodle participant id (not in grades.csv or the zip)",
         ["%s (%s)" % (k, n) if n else k for k, n in result.no_participant]),
        ("Rows filled in whose grade Moodle will not take (Grade can be changed: No, the grade is locked or "
         "overridden in the gradebook; unlock it first, or enter it by hand)",
         ["%s (%s)" % (i, n) if n else i for i, n in result.locked]),
    ]
    for title, lines in sections:
        out.append("%s: %d" % (title, len(lines)))
        out += ["  %s" % line for line in lines]
        out.append("")
    if result.no_feedback_column:
        out += ["The worksheet has no Feedback comments column (feedback comments are off in the assignment): "
                "only the grades are filled in.", ""]
    return "\n".join(out)
