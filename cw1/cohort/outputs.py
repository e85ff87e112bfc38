"""What a grading run leaves in OUT, made from the students' records (no ROS, no subprocess).

``OUT/<student>/`` holds what the grading of one student wrote: ``student.json`` (the record,
written last), ``result.json`` (the checker's result), ``logs/`` (the build's and the checker's
logs, their ends; ``logs/checker_report.md``, the checker's report).  :func:`write_outputs` makes
the rest from them with one rubric: every ``OUT/<student>/report.md``, the pictures of its Q5
parts that lost marks beside it (``report_q5b.png``, :mod:`.pictures`), its page ``report.html``
(:mod:`.webpage`, the pictures embedded), ``OUT/gradebook.csv``, ``OUT/summary.md``, ``OUT/summary.png``,
``OUT/index.html`` (the marker's page, :mod:`.index_page`), what goes back to Moodle
(:mod:`.moodle`): ``OUT/moodle/grades.csv`` (the grading worksheet, filled in; made from the
cohort when no worksheet is given), ``OUT/moodle/feedback.zip`` (the pages, for "Upload multiple
feedback files in a zip"), ``OUT/moodle/unmatched.txt`` (what did not match), and ``OUT/run.json``
(the run's facts: which students, sandbox or not, shard, interrupted, the rubric's text, what
matched the worksheet).  :func:`merge` combines the OUT folders of shards into one, as if one run
had graded them all.
"""
from __future__ import annotations

import datetime
import json
import os
import shutil
from typing import Dict, List, Optional, Tuple

from . import chart, gradebook, index_page, moodle, pictures, summary, summary_md, webpage
from .report import part_marks, student_report
from .students import participant_id
from .results import CheckerResult, StudentRecord, read_json, read_result
from .rubric import Rubric, parse_text

__all__ = ["RUN_SCHEMA", "PAGE", "MOODLE", "load_student", "write_outputs", "write_moodle", "read_run", "merge",
           "write_json"]

RUN_SCHEMA = 1
_REPORT_LIMIT = 2 * 1024 * 1024
#: A student's page (OUT/<student>/PAGE, and the file of the feedback zip); the Moodle folder of OUT.
PAGE, MOODLE = "report.html", "moodle"


def write_json(path: str, obj):
    """Write JSON through a temporary file and a rename (a reader never sees half a file)."""
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=1, sort_keys=True)
        fh.write("\n")
    os.replace(tmp, path)


def load_student(out: str, key: str) -> Tuple[StudentRecord, Optional[CheckerResult], str]:
    """(record, checker result or None, the checker's report) of OUT/<key>; ValueError without a record."""
    folder = os.path.join(out, key)
    record = StudentRecord.from_json(read_json(os.path.join(folder, "student.json")))
    result = None
    if os.path.isfile(os.path.join(folder, "result.json")):
        try:
            result = read_result(os.path.join(folder, "result.json"))
        except ValueError:
            result = None
    text = ""
    path = os.path.join(folder, "logs", "checker_report.md")
    if os.path.isfile(path):
        with open(path, "rb") as fh:
            text = fh.read(_REPORT_LIMIT).decode("utf-8", "replace")
    return record, result, text


def _utc_now() -> datetime.datetime:
    return datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)


def _write_text(path: str, text: str):
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def write_moodle(out: str, entries: List[moodle.FeedbackEntry], rubric: Rubric, worksheet: Optional[str],
                 when: datetime.datetime, sheet: Optional[moodle.Worksheet] = None) -> dict:
    """Write OUT/moodle/: grades.csv (the worksheet filled in, or one made from the cohort),
    feedback.zip and unmatched.txt; returns the facts for run.json.  worksheet: its path (sheet:
    the file already read).  ValueError when the worksheet cannot be read or filled in."""
    folder = os.path.join(out, MOODLE)
    if worksheet and sheet is None:
        sheet = moodle.read_worksheet(worksheet)
    os.makedirs(folder, exist_ok=True)
    if sheet is not None:
        result = moodle.fill_worksheet(sheet, entries, rubric.total, PAGE)
    else:
        sheet = moodle.make_worksheet(entries, rubric.total, when, PAGE)
        result = moodle.WorksheetResult(
            filled=sum(1 for e in entries if e.participant and e.graded),
            not_graded=[(e.student, e.name, e.status) for e in entries if e.participant and not e.graded],
            no_participant=[(e.student, e.name) for e in entries if not e.participant])
    with open(os.path.join(folder, "grades.csv.tmp"), "wb") as fh:
        fh.write(sheet.data())
    os.replace(os.path.join(folder, "grades.csv.tmp"), os.path.join(folder, "grades.csv"))
    members = moodle.write_feedback_zip(os.path.join(folder, "feedback.zip"), entries, result.names, page_name=PAGE)
    _write_text(os.path.join(folder, "unmatched.txt"),
                moodle.unmatched_text(result, os.path.basename(worksheet) if worksheet else "the cohort"))
    return {"worksheet": os.path.abspath(worksheet) if worksheet else "", "filled": result.filled,
            "feedback_files": len(members),
            "rows_without_submission": [i for i, _ in result.rows_without_submission],
            "submissions_without_row": [k for k, _ in result.submissions_without_row],
            "not_graded": [k for k, _, _ in result.not_graded],
            "no_participant": [k for k, _ in result.no_participant],
            "locked": [i for i, _ in result.locked]}


def write_outputs(out: str, keys: List[str], rubric: Rubric, run: dict,
                  worksheet: Optional[str] = None) -> List[Dict[str, object]]:
    """Write the reports and their pages, the gradebook, the summary (text and picture), the index
    page, the Moodle files and run.json of OUT for the students ``keys``; worksheet: Moodle's
    grading worksheet to fill in (None: one is made from the cohort).  Returns the gradebook rows.
    ValueError when the worksheet cannot be read (nothing of Moodle's is written then)."""
    sheet = moodle.read_worksheet(worksheet) if worksheet else None      # fails before anything is written
    rows, records, results, marks, entries, page_rows = [], [], {}, {}, [], []
    for key in sorted(keys):
        record, result, checker_report = load_student(out, key)
        m = part_marks(record, result, rubric)
        drawn = pictures.student_pictures(os.path.join(out, key), record, result, rubric)
        text = student_report(record, result, rubric, checker_report, drawn)
        _write_text(os.path.join(out, key, "report.md"), text)
        who = ("%s (%s)" % (record.name, record.student)) if record.name else record.student
        page = webpage.report_page(text, "Coursework 1: feedback for %s" % who,
                                   {p.file: pictures.data_uri(p.png) for p in drawn.values()})
        _write_text(os.path.join(out, key, PAGE), page)
        row = {"student": record.student, "name": record.name, "status": record.status,
               "total": sum(m.values()), "report": "%s/report.md" % key}
        row.update(m)
        rows.append(row)
        records.append(record)
        results[key] = result
        marks[key] = m
        causes = {p: summary.lost_causes(record, result, p, rubric) for p in rubric.part_keys}
        page_rows.append({"student": record.student, "name": record.name, "status": record.status,
                          "total": row["total"], "marks": m, "causes": causes, "page": "%s/%s" % (key, PAGE),
                          "limit": record.limit,
                          "pictures": {p: pictures.data_uri(pic.thumbnail) for p, pic in drawn.items()}})
        pid = next((participant_id(src) for src in record.sources if participant_id(src)), "")
        entries.append(moodle.FeedbackEntry(
            record.student, pid if pid == record.student else "", record.name, record.status, row["total"],
            [(p, m[p], rubric.part_total(p), causes[p]) for p in rubric.part_keys], page,
            graded=record.status not in moodle.NOT_GRADED))
    with_rotmat = any(r is not None and "q4_rotmat" in r.parts for r in results.values())
    gradebook.write_gradebook(os.path.join(out, "gradebook.csv"), rows, with_rotmat)
    now = _utc_now()
    facts = dict(run)
    facts.update(schema=RUN_SCHEMA, students=sorted(keys), rubric_text=rubric.text,
                 rubric_name=rubric.name, rubric_source=rubric.source, written=now.isoformat())
    if worksheet or any(e.participant for e in entries):
        facts["moodle"] = write_moodle(out, entries, rubric, worksheet, now, sheet)
    stats = summary.summarise(records, results, marks, rubric)
    summary_text = summary_md.summary_markdown(stats, facts)
    _write_text(os.path.join(out, "summary.md"), summary_text)
    chart.write_chart(stats, os.path.join(out, "summary.png"),
                      title="Cohort" + (" (shard %s)" % facts["shard"] if facts.get("shard") else ""))
    links = [("gradebook.csv", "gradebook.csv"), ("summary.md", "summary.md")]
    if "moodle" in facts:
        links += [("%s/grades.csv" % MOODLE, "grades.csv (Moodle's grading worksheet)"),
                  ("%s/feedback.zip" % MOODLE, "feedback.zip (Moodle's feedback files)"),
                  ("%s/unmatched.txt" % MOODLE, "unmatched.txt (what did not match)")]
    if os.path.isfile(os.path.join(out, "similarity.html")):
        links.append(("similarity.html", "similarity.html (submissions alike)"))
    _write_text(os.path.join(out, "index.html"), index_page.index_page(
        page_rows, rubric.part_keys, {p: rubric.part_total(p) for p in rubric.part_keys}, rubric.total, facts,
        summary_text, links, rubric.text, rubric.name))
    write_json(os.path.join(out, "run.json"), facts)
    return rows


def read_run(out: str) -> dict:
    """The run.json of an OUT folder; ValueError when it is not one grade_cohort.py wrote."""
    path = os.path.join(out, "run.json")
    if not os.path.isfile(path):
        raise ValueError("%s has no run.json: not an output folder of grade_cohort.py" % out)
    run = read_json(path)
    if not isinstance(run, dict) or run.get("schema") != RUN_SCHEMA or not isinstance(run.get("students"), list):
        raise ValueError("%s: not a run.json of schema %d" % (path, RUN_SCHEMA))
    return run


def merge(outs: List[str], dest: str, rubric: Optional[Rubric] = None,
          worksheet: Optional[str] = None) -> List[Dict[str, object]]:
    """Combine the OUT folders of shards into dest (its reports, pages, gradebook, summary and
    Moodle files made again; worksheet: as for :func:`write_outputs`); returns the gradebook
    rows.  ValueError when a student is in two of them, or they were graded with different
    rubrics and no rubric is given."""
    runs = [(o, read_run(o)) for o in outs]
    owner: Dict[str, str] = {}
    for o, run in runs:
        for key in run["students"]:
            if key in owner:
                raise ValueError("student %s is in both %s and %s" % (key, owner[key], o))
            if not os.path.isfile(os.path.join(o, key, "student.json")):
                raise ValueError("%s lists student %s but has no %s/student.json" % (o, key, key))
            owner[key] = o
    if rubric is None:
        texts = {run.get("rubric_text", "") for _, run in runs}
        if len(texts) != 1:
            raise ValueError("the outputs were graded with different rubrics: give --rubric FILE")
        source = runs[0][1].get("rubric_source", "")
        rubric = parse_text(texts.pop(), source)
    os.makedirs(dest, exist_ok=True)
    real_dest = os.path.realpath(dest)
    for key, o in owner.items():
        if os.path.realpath(o) == real_dest:
            continue
        target = os.path.join(dest, key)
        if os.path.lexists(target):
            shutil.rmtree(target)
        shutil.copytree(os.path.join(o, key), target, symlinks=True)
    versions = sorted({run.get("checker_version", "") for _, run in runs} - {""})
    no_sandbox = [o for o, run in runs if not run.get("sandbox", True)]
    facts = {
        "sandbox": not no_sandbox, "no_sandbox_runs": no_sandbox, "shard": "",
        "interrupted": any(run.get("interrupted") for _, run in runs),
        "not_graded": sorted(k for _, run in runs for k in run.get("not_graded") or []),
        "skipped_entries": sorted({e for _, run in runs for e in run.get("skipped_entries") or []}),
        "checker_version": versions[0] if len(versions) == 1 else ", ".join(versions),
        "merged_from": [o for o, _ in runs],
    }
    seconds = [run["seconds"] for _, run in runs if isinstance(run.get("seconds"), (int, float))]
    if seconds:
        facts["seconds"] = round(sum(seconds), 1)          # the shards' grading time, added up
    started = sorted(str(run["started"]) for _, run in runs if run.get("started"))
    if started:
        facts["started"] = started[0]
    jobs = sorted({run["jobs"] for _, run in runs if isinstance(run.get("jobs"), int)})
    if jobs:
        facts["jobs"] = jobs[0] if len(jobs) == 1 else ", ".join(str(j) for j in jobs)
    capacities = [run["capacity"] for _, run in runs if isinstance(run.get("capacity"), dict)]
    if capacities:                  # a shard graded without a cgroup is said of the whole
        facts["capacity"] = next((c for c in capacities if not c.get("cgroup")), capacities[0])
    return write_outputs(dest, sorted(owner), rubric, facts, worksheet)
