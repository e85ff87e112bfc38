"""What a check run writes: the stdout table, JUnit XML, the Markdown report and the JSON result.

Free of ROS: everything here works on a :class:`CheckRun` (parts with their checks, the started
processes with their first errors, the errors that stopped the check).  The JSON schema is
documented in docs/checking.md ("Machine-readable result").
"""
import json
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Dict, List

from cw1 import checking as ck
from cw1.checking import arm_picture, feedback

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_CANNOT", "SCHEMA", "CheckRun", "ProcessInfo", "format_table",
           "write_junit", "write_report", "report_lines", "write_json", "wants_picture", "write_pictures",
           "picture_lines", "result_json", "send_result"]

EXIT_OK, EXIT_FAILED, EXIT_CANNOT = 0, 1, 2
SCHEMA = 1


@dataclass
class ProcessInfo:
    """A started command: how it ended (``exit`` None while the checker stopped it running) and
    its first error in words; log: where its output is kept ("" when not kept)."""

    command: str
    exit: object = None
    first_error: str = ""
    log: str = ""
    ended_early: bool = False

    def to_json(self) -> Dict:
        return {"command": self.command, "exit": self.exit, "first_error": self.first_error,
                "log": self.log or None}


@dataclass
class CheckRun:
    """The outcome of one check: parts in report order, processes, errors (the check could not
    be made: the reasons), the command line, its duration and the checker's version."""

    parts: List[ck.PartResult] = field(default_factory=list)
    processes: List[ProcessInfo] = field(default_factory=list)
    errors: List[str] = field(default_factory=list)
    command: str = ""
    elapsed: float = 0.0
    version: str = ""
    logs: str = ""
    timings: List = field(default_factory=list)

    @property
    def checks(self) -> List[ck.Check]:
        return [c for p in self.parts for c in p.checks]

    @property
    def exit_status(self) -> int:
        """2 when the check could not be made (an error, a check that could not be checked),
        1 when a check failed or an expected part is missing, else 0."""
        if self.errors or any(c.status == ck.ERROR for c in self.checks):
            return EXIT_CANNOT
        if any(p.verdict != "pass" for p in self.parts):
            return EXIT_FAILED
        return EXIT_OK

    def counts(self) -> Dict[str, int]:
        return {s: sum(1 for c in self.checks if c.status == s) for s in (ck.PASS, ck.FAIL, ck.ADVICE, ck.ERROR)}

    def summary_line(self) -> str:
        n = self.counts()
        missing = [p.label for p in self.parts if p.verdict == "missing"]
        text = "%d checks: %d passed, %d failed, %d advice, %d could not be checked" % (
            len(self.checks), n[ck.PASS], n[ck.FAIL], n[ck.ADVICE], n[ck.ERROR])
        if missing:
            text += "; missing: %s" % ", ".join(missing)
        return text


def format_table(run: CheckRun) -> str:
    """The stdout table: one row per check, its cause under a row that is not PASS."""
    checks = run.checks
    w_part = max([4] + [len(c.part) for c in checks])
    w_name = max([5] + [len(c.name) for c in checks])
    lines = ["%-*s  %-*s  %-6s  %s" % (w_part, "PART", w_name, "CHECK", "STATUS", "DETAIL")]
    for c in checks:
        lines.append("%-*s  %-*s  %-6s  %s" % (w_part, c.part, w_name, c.name, c.status, c.summary))
        if c.diagnosis and c.status != ck.PASS:
            lines.append("%*s  -> %s" % (w_part + w_name + 10, "", c.diagnosis))
    for p in run.parts:
        lines.append("%-*s  verdict: %s" % (w_part, p.label, p.verdict.upper()))
    for e in run.errors:
        lines.append("could not check: %s" % e)
    lines.append(run.summary_line())
    if run.logs:
        lines.append("logs of the started processes: %s" % run.logs)
    return "\n".join(lines)


def write_junit(path: str, run: CheckRun):
    """JUnit XML: one testcase per check (FAIL -> <failure>, ERROR -> <error>, advice in
    <system-out> of a passing test case; a missing part has its failed checks), one error
    test case per reason the check could not be made."""
    n = run.counts()
    suite = ET.Element("testsuite", name="check_submission", tests=str(len(run.checks) + len(run.errors)),
                       failures=str(n[ck.FAIL]), errors=str(n[ck.ERROR] + len(run.errors)),
                       skipped="0", time="%.3f" % run.elapsed)
    for c in run.checks:
        case = ET.SubElement(suite, "testcase", classname=c.part.replace(" ", "_"), name=c.name, time="0")
        body = "\n".join([c.summary] + ([c.diagnosis] if c.diagnosis else []) + c.details +
                         ["%s: given %s, answer %s, expected %s, %s %s" % (f.label, f.given, f.answer, f.expected,
                                                                           f.error, f.note) for f in c.failures])
        if c.status == ck.FAIL:
            ET.SubElement(case, "failure", message=c.summary, type="FAIL").text = body
        elif c.status == ck.ERROR:
            ET.SubElement(case, "error", message=c.summary, type="ERROR").text = body
        elif c.status == ck.ADVICE:
            ET.SubElement(case, "system-out").text = "ADVICE: " + body
    for e in run.errors:
        case = ET.SubElement(suite, "testcase", classname="checker", name="setup", time="0")
        ET.SubElement(case, "error", message=e, type="ERROR").text = e
    root = ET.Element("testsuites")
    root.append(suite)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


_md = feedback.cell
#: A detail line that is one property's worst error ("...: worst 0.002 m at ...").
_WORST = re.compile(r": worst \S+ \S+ at ")


def _failing_cases(c: ck.Check) -> List[str]:
    """The Details of one check that is not PASS: its cause once, its cases (a case's note only
    where it is not that cause), its worst errors (with a table of cases, only the lines that
    are not a property's worst error: the table shows those of the failing ones)."""
    out = ["#### %s: %s (%s)" % (c.part, c.name, c.status), ""]
    if c.diagnosis:
        out += ["Cause: %s." % c.diagnosis.rstrip("."), ""]
    if c.failures:
        out += ["| case | input | answer | expected | error | note |", "|---|---|---|---|---|---|"]
        for f in c.failures:
            note = "" if f.note == c.diagnosis else f.note
            out.append("| %s |" % " | ".join(_md(v) for v in (f.label, f.given, f.answer, f.expected, f.error, note)))
        out.append("")
    details = [d for d in c.details if not (c.failures and _WORST.search(d))]
    if details:
        out += ["Worst errors:" if not c.failures else "Notes:", ""] + ["- %s" % d for d in details] + [""]
    return out


#: The checks whose verdict a part's picture is drawn for: level (a) failed, or (5d) the frames
#: off the joint positions (level (b), advice).
PICTURE_CHECKS = {"q5b": ("5b geometry (a)", ()), "q5d": ("5d DH frames (a)", ("5d joint positions (b)",))}


def wants_picture(part) -> bool:
    """Whether a part (a PartResult) gets a picture beside the report: a Q5 part with frames
    whose level (a) check failed, or whose 5d "5d joint positions (b)" is advice."""
    level_a, level_b = PICTURE_CHECKS.get(part.key, ("", ()))
    if not level_a or part.frames is None:
        return False
    return any((c.name == level_a and c.status == ck.FAIL) or (c.name in level_b and c.status == ck.ADVICE)
               for c in part.checks)


def write_pictures(report_path: str, run: CheckRun) -> Dict[str, tuple]:
    """Draw the picture of each part that wants one (:func:`wants_picture`) beside the report,
    ``<report stem>_<part>.png`` (cw1.checking.arm_picture); {part key: (file name, caption
    lines)}.  A picture that cannot be drawn is left out (the report is written all the same)."""
    stem = os.path.splitext(report_path)[0]
    out = {}
    for p in run.parts:
        if not wants_picture(p):
            continue
        level_a = PICTURE_CHECKS[p.key][0]
        failed = any(c.name == level_a and c.status == ck.FAIL for c in p.checks)
        text = [] if failed else [c.diagnosis or c.summary for c in p.checks
                                  if c.name in PICTURE_CHECKS[p.key][1] and c.status == ck.ADVICE]
        path = "%s_%s.png" % (stem, p.key)
        try:
            lines = arm_picture.part_picture(p, path, text)
        except Exception:       # matplotlib missing or failing: the report goes without the picture
            continue
        if lines:
            out[p.key] = (os.path.basename(path), lines)
    return out


def picture_lines(label: str, picture) -> List[str]:
    """The Markdown lines of a part's picture (an entry of :func:`write_pictures`, or None: [])."""
    if not picture:
        return []
    name, lines = picture
    return (["![%s: your frames beside the reference's, at home and at the worst reading](%s)" % (label, name), "",
             "What the picture ([%s](%s)) shows:" % (name, name), ""] + ["- %s" % ln for ln in lines] + [""])


def report_lines(run: CheckRun, pictures=None) -> List[str]:
    """The Markdown report (:func:`write_report`) as lines; pictures: {part key: (file name,
    caption lines)} of :func:`write_pictures`, linked from their parts' blocks."""
    pictures = pictures or {}
    out = ["# Coursework 1 check", ""]
    if run.command:
        out += ["Command: `%s`" % run.command, ""]
    out += [run.summary_line() + ".", "", "| part | verdict |", "|---|---|"]
    for p in run.parts:
        out.append("| %s | %s |" % (_md(p.label), p.verdict))
    out.append("")
    for e in run.errors:
        out.append("- **The check could not be made**: %s." % e.rstrip("."))
    if run.errors:
        out.append("")
    for p in run.parts:
        out += feedback.part_block(p.label, p, p.verdict)
        out += picture_lines(p.label, pictures.get(p.key))
    out += ["## Details", "", "### Every check", "", "| part | check | status | detail |", "|---|---|---|---|"]
    for c in run.checks:
        out.append("| %s | %s | %s | %s |" % (_md(c.part), _md(c.name), c.status, _md(c.summary)))
    failing = [c for c in run.checks if c.failures or (c.status != ck.PASS and c.details)]
    if failing:
        out += ["", "### Failing cases", ""]
    for c in failing:
        out += _failing_cases(c)
    if run.processes:
        out += ["", "### Processes", "", "| command | how it ended | first error |", "|---|---|---|"]
        for p in run.processes:
            ended = ("exit %s" % p.exit if p.exit is not None else "stopped by the checker") \
                if p.ended_early or p.exit is not None else "stopped by the checker"
            out.append("| `%s` | %s | %s |" % (_md(p.command), ended, _md(p.first_error or "-")))
        if run.logs:
            out += ["", "Logs: `%s`" % run.logs]
    out += ["", "### Tolerances", "",
            "- Q4: |R(answer) - R(q)| <= %g per matrix entry; advice beyond %g; angle ranges with %g slack "
            "(float32 fields: their rounding); tiny angles relative %g; rotmat2quat | |q| - 1 | <= %g." % (
                ck.ROT_TOL, ck.PRECISION_TOL, ck.RANGE_SLACK, ck.TINY_REL_TOL, ck.UNIT_TOL),
            "- Q5: positions %g m, angles %g rad." % (ck.POS_TOL, ck.ANG_TOL), ""]
    return out


def write_report(path: str, run: CheckRun):
    """Markdown, what a student reads first above "## Details": the counts and the verdict of
    each part, then per part its causes, each once with the checks and cases it explains, and
    (Q5) the DH table read off the frames beside the reference (:mod:`cw1.checking.feedback`).
    Below, in "Details": the table of every check, the failing cases, the processes, the
    tolerances.  A Q5 part whose level (a) failed (or 5d's frames are off the joint positions)
    gets its picture beside the report (:func:`write_pictures`), linked from its block.
    Returns the text written."""
    pictures = write_pictures(path, run)
    text = "\n".join(report_lines(run, pictures))
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return text


def result_json(run: CheckRun) -> Dict:
    """The machine-readable result (schema :data:`SCHEMA`, docs/checking.md) as a JSON object."""
    return {"schema": SCHEMA, "checker_version": run.version, "command": run.command,
            "exit_status": run.exit_status, "elapsed_s": round(run.elapsed, 3),
            "parts": [p.to_json() for p in run.parts],
            "processes": [p.to_json() for p in run.processes],
            "errors": list(run.errors)}


def write_json(path: str, run: CheckRun):
    """The machine-readable result (:func:`result_json`) in a file."""
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(result_json(run), fh, indent=1, allow_nan=False)
        fh.write("\n")


def send_result(fd: int, run: CheckRun, report: str):
    """Send the result and the Markdown report through the file descriptor ``fd`` (--result-fd,
    a pipe from the cohort grader), then close it: one JSON object, UTF-8, ``{"schema": 1,
    "result": <the --json result>, "report": <the report's text>}``.  A reader that has gone
    (a closed pipe) costs nothing but the result."""
    data = json.dumps({"schema": SCHEMA, "result": result_json(run), "report": report},
                      allow_nan=False).encode("utf-8")
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
    except BrokenPipeError:
        pass
    finally:
        os.close(fd)
