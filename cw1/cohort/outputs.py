"""What a grading run leaves in OUT, made from the students' records (no ROS, no subprocess).

``OUT/<student>/`` holds what the grading of one student wrote: ``student.json`` (the record,
written last), ``result.json`` (the checker's result), ``logs/`` (the build's and the checker's
logs, their ends; ``logs/checker_report.md``, the checker's report).  :func:`write_outputs` makes
the rest from them with one rubric: every ``OUT/<student>/report.md``, ``OUT/gradebook.csv``,
``OUT/summary.md``, ``OUT/summary.png`` and ``OUT/run.json`` (the run's facts: which students,
sandbox or not, shard, interrupted, the rubric's text).  :func:`merge` combines the OUT folders
of shards into one, as if one run had graded them all.
"""
from __future__ import annotations

import json
import os
import shutil
from typing import Dict, List, Optional, Tuple

from . import chart, gradebook, summary, summary_md
from .report import part_marks, student_report
from .results import CheckerResult, StudentRecord, read_json, read_result
from .rubric import Rubric, parse_text

__all__ = ["RUN_SCHEMA", "load_student", "write_outputs", "read_run", "merge", "write_json"]

RUN_SCHEMA = 1
_REPORT_LIMIT = 2 * 1024 * 1024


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


def write_outputs(out: str, keys: List[str], rubric: Rubric, run: dict) -> List[Dict[str, object]]:
    """Write the reports, the gradebook, the summary (text and picture) and run.json of OUT for
    the students ``keys``; returns the gradebook rows."""
    rows, records, results, marks = [], [], {}, {}
    for key in sorted(keys):
        record, result, checker_report = load_student(out, key)
        m = part_marks(record, result, rubric)
        with open(os.path.join(out, key, "report.md"), "w", encoding="utf-8") as fh:
            fh.write(student_report(record, result, rubric, checker_report))
        row = {"student": record.student, "name": record.name, "status": record.status,
               "total": sum(m.values()), "report": "%s/report.md" % key}
        row.update(m)
        rows.append(row)
        records.append(record)
        results[key] = result
        marks[key] = m
    with_rotmat = any(r is not None and "q4_rotmat" in r.parts for r in results.values())
    gradebook.write_gradebook(os.path.join(out, "gradebook.csv"), rows, with_rotmat)
    facts = dict(run)
    facts.update(schema=RUN_SCHEMA, students=sorted(keys), rubric_text=rubric.text,
                 rubric_name=rubric.name, rubric_source=rubric.source)
    stats = summary.summarise(records, results, marks, rubric)
    with open(os.path.join(out, "summary.md"), "w", encoding="utf-8") as fh:
        fh.write(summary_md.summary_markdown(stats, facts))
    chart.write_chart(stats, os.path.join(out, "summary.png"),
                      title="Cohort" + (" (shard %s)" % facts["shard"] if facts.get("shard") else ""))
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


def merge(outs: List[str], dest: str, rubric: Optional[Rubric] = None) -> List[Dict[str, object]]:
    """Combine the OUT folders of shards into dest (its reports, gradebook and summary made
    again); returns the gradebook rows.  ValueError when a student is in two of them, or they
    were graded with different rubrics and no rubric is given."""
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
    return write_outputs(dest, sorted(owner), rubric, facts)
