"""The feedback of one student, ``OUT/<student>/report.md`` (Markdown, no ROS).

In order, one screen: the marks and the status; one row per graded part (verdict, marks, why
it was not checked: for a part the checker did not find, the reason the checker gives); then per
checked part its verdict and marks, the marks it did not earn, one line per cause (each once,
with the checks it explains; advice that costs marks by the rubric is a cause like a failure)
and, for Q5, the DH table read off the frames beside the reference (:mod:`cw1.checking.feedback`,
shared with the checker's own report) and, for a Q5 part that lost marks, the picture of the
student's arm beside the reference (:mod:`.pictures`) with its caption; per part the checker did
not find, its checks' causes; then what the grader did with the submission (what it changed, as advice; which
program answered each part; the build and its first error) and links to what stays beside the
report: ``result.json`` (every check) and ``logs/`` (the logs, the checker's full report).
"""
from __future__ import annotations

from typing import Dict, List, Optional

from cw1.checking import feedback
from cw1.checking.q4 import GIBBS
from cw1.checking.results import PART_LABELS

from .results import CheckerResult, StudentRecord
from .rubric import Rubric, format_marks
from .summary import why_not_checked

__all__ = ["student_report", "part_marks", "STATUS_WORDS"]

STATUS_WORDS = {
    "graded": "graded: every part was checked",
    "partial": "partly graded: some part was not found, not built or not checked",
    "build_failed": "not graded: the submission did not build",
    "timeout": "not graded to the end: the wall-time limit ended it",
    "limit": "not graded to the end: the sandbox reached a limit of its capacity and was stopped",
    "error": "not graded: the grader could not check it",
}
_HOW = {"template": "the template's file", "cpp": "a C++ program of the template's name",
        "tag": "the one program with the part's name in it", "only": "the package's one program"}


def part_marks(record: StudentRecord, result: Optional[CheckerResult], rubric: Rubric) -> Dict[str, float]:
    """{part: marks} of every part the rubric grades (0 for a part that was not checked)."""
    out = {}
    for part in rubric.part_keys:
        checked = record.part_states.get(part) == "checked" and result is not None
        out[part] = rubric.part_marks(part, result.parts.get(part)) if checked else 0.0
    return out


_cell = feedback.cell


def _lost(rubric: Rubric, part: str, entry: dict) -> List[str]:
    """'Marks not earned: random (8 of 8), DH table: joints (5 of 5).' ([] when none is lost),
    and what the rubric accepts that the checker calls a mistake."""
    out = []
    if part == "q4_rodrigues" and rubric.rodrigues == "also_classical" and \
            any(GIBBS in str(c.get("cause", "")).split("; or ") for c in entry.get("checks") or ()):
        out.append("The rubric accepts the classical Rodrigues parameters tan(θ/2)·u for \"Rodrigues\": "
                   "the checks they explain earn their marks.")
    lost = [(name, marks - got, marks) for name, got, marks in rubric.part_breakdown(part, entry) if got < marks - 1e-9]
    reported = {c.get("name") for c in entry.get("checks") or () if isinstance(c, dict)}
    if lost:
        out.append("Marks not earned: %s." % ", ".join(
            "%s (%s of %s%s)" % (name, format_marks(m), format_marks(total),
                                 "; not reported by the checker" if name in rubric.parts.get(part, {})
                                 and name not in reported else "")
            for name, m, total in lost))
    return out


def _build_lines(record: StudentRecord):
    stack = record.build.get("stack") or {}
    lines = []
    if not stack:
        return lines
    if stack.get("ok"):
        lines.append("- Build: the stack built (%s s)." % format_marks(stack.get("seconds", 0)))
        return lines
    lines.append("- Build: the stack did not build: `%s`" % _cell(stack.get("first_error") or "see the build log"))
    for label, item in sorted((record.build.get("alone") or {}).items()):
        what = "built" if item.get("ok") else "did not build: `%s`" % _cell(item.get("first_error") or "see the log")
        lines.append("  - alone, %s %s" % (label, what))
    return lines


def _picture_lines(label: str, picture) -> List[str]:
    """The picture of a part below its block: the image (the PNG beside the report; embedded in
    the page) and its caption, one item a line."""
    return (["![%s: your frames beside the reference's](%s)" % (label, picture.file), "",
             "The picture above shows your frames (as your node sent them, solid) beside the reference's "
             "(dashed), at home and at the reading where they differ most:", ""] +
            ["- %s" % _cell(line) for line in picture.caption] + [""])


def student_report(record: StudentRecord, result: Optional[CheckerResult], rubric: Rubric,
                   checker_report: str = "", pictures: Optional[Dict[str, object]] = None) -> str:
    """The Markdown feedback of one student.  checker_report: the checker's own report as kept
    in ``logs/checker_report.md`` ("" when none): linked, not pasted.  pictures: {part:
    :class:`cw1.cohort.pictures.Picture`} of the Q5 parts that lost marks, shown below their
    blocks."""
    pictures = pictures or {}
    marks = part_marks(record, result, rubric)
    total = sum(marks.values())
    who = ("%s (%s)" % (record.name, record.student)) if record.name else record.student
    out = ["# Coursework 1: feedback for %s" % who, "",
           "**Marks: %s of %s** (status: %s)" % (format_marks(total), format_marks(rubric.total),
                                                 STATUS_WORDS.get(record.status, record.status)), ""]
    if record.why and record.status != "graded":
        out += ["%s" % record.why, ""]
    out += ["| part | verdict | marks |", "|---|---|---|"]
    for part in rubric.part_keys:
        state = record.part_states.get(part, "not checked")
        if state == "checked" and result is not None and part in result.parts:
            verdict = result.parts[part].get("verdict", "")
        else:
            verdict = state
            why = why_not_checked(record, result, part)
            if why:
                verdict += ": " + why
        out.append("| %s | %s | %s of %s |" % (PART_LABELS.get(part, part), _cell(verdict),
                                               format_marks(marks[part]), format_marks(rubric.part_total(part))))
    out.append("")
    for part in rubric.part_keys:
        entry = result.parts.get(part) if result is not None else None
        state = record.part_states.get(part)
        if entry is None or state not in ("checked", "missing"):
            continue
        marks_text = "%s of %s marks" % (format_marks(marks[part]), format_marks(rubric.part_total(part)))
        if state == "missing":
            out += feedback.part_block(PART_LABELS.get(part, part), entry, "missing", marks_text,
                                       extra=["Not found by the checker: the part earns nothing. Why:"])
            continue
        out += feedback.part_block(PART_LABELS.get(part, part), entry, str(entry.get("verdict", "")),
                                   marks_text, extra=_lost(rubric, part, entry),
                                   counted=rubric.counted_advice(part, entry))
        if part in pictures:
            out += _picture_lines(PART_LABELS.get(part, part), pictures[part])
    out += ["## What the grader did with your submission", ""]
    if record.advice:
        out += ["Advice (the grader changed or left out these in its copy; fix them in your submission):", ""]
        out += ["- %s" % a for a in record.advice] + [""]
    for part, node in sorted(record.nodes.items()):
        out.append("- %s: `%s` (%s)" % (part, node.get("command", ""), _HOW.get(node.get("how"), node.get("how", ""))))
    out += _build_lines(record)
    check = record.check or {}
    if check.get("ran"):
        line = "- Check: the checker exited with status %s after %s s." % (
            check.get("exit_status"), format_marks(check.get("seconds", 0)))
        if check.get("first_error"):
            line += " `%s`" % _cell(check["first_error"])
        out.append(line)
    if not record.sandbox:
        out.append("- The code ran without the sandbox (--no-sandbox).")
    kept = ["[`result.json`](result.json): every check, its detail and cause"] if result is not None else []
    kept.append("[`logs/`](logs/): the build's and the checker's logs"
                + (", the checker's full report [`logs/checker_report.md`](logs/checker_report.md) (its "
                   "Details: the failing cases)" if checker_report.strip() else ""))
    out += ["- Kept beside this report: %s." % "; ".join(kept)]
    return "\n".join(out).rstrip() + "\n"
