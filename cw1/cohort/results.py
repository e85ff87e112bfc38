"""The checker's ``--json`` result (schema 1) and the grader's record of one student (no ROS).

:func:`parse_result` validates what the grader reads of the checker's result and keeps the rest
(extra keys are ignored, so a newer checker that adds keys is still read; a Q5 part's ``"table"``,
the DH table read off the frames, is read tolerantly by :meth:`CheckerResult.table`);
:class:`StudentRecord` is ``OUT/<student>/student.json``, what the grader knows of one student
(intake, build, check, status), from which the gradebook, the reports and the summary are made;
:func:`decide_status` is the rule for the gradebook's status column.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Dict, List, Optional

from cw1.checking.feedback import DHTable, read_table

__all__ = ["RESULT_SCHEMA", "RECORD_SCHEMA", "STATUSES", "PART_STATES", "CheckerResult", "parse_result",
           "read_result", "StudentRecord", "decide_status", "read_json", "parse_channel"]

RESULT_SCHEMA = 1
RECORD_SCHEMA = 1
#: The gradebook's statuses.
STATUSES = ("graded", "partial", "build_failed", "timeout", "limit", "error")
#: What became of one expected part: checked (a verdict pass or fail), missing (the checker did
#: not find it), no package, no node, not built, not checked (the check timed out or failed).
PART_STATES = ("checked", "missing", "no package", "no node", "not built", "not checked")
_VERDICTS = ("pass", "fail", "missing")
_JSON_LIMIT = 16 * 1024 * 1024


@dataclass
class CheckerResult:
    """What the grader uses of a checker result: exit status, parts by key, processes, errors."""

    exit_status: int
    parts: Dict[str, dict]
    processes: List[dict]
    errors: List[str]
    checker_version: str = ""

    def table(self, part: str) -> Optional[DHTable]:
        """The DH table of a part (:func:`cw1.checking.feedback.read_table`), or None: no such
        part, no table (no frames, an older result) or one that cannot be read."""
        entry = self.parts.get(part)
        return read_table(entry.get("table")) if entry else None


def parse_result(obj) -> CheckerResult:
    """Validate a loaded ``--json`` result of schema 1; ValueError naming what is wrong."""
    if not isinstance(obj, dict):
        raise ValueError("the checker's result is not a JSON object")
    if obj.get("schema", RESULT_SCHEMA) != RESULT_SCHEMA:
        raise ValueError("the checker's result has schema %r; this grader reads schema %d"
                         % (obj.get("schema"), RESULT_SCHEMA))
    status = obj.get("exit_status")
    if isinstance(status, bool) or status not in (0, 1, 2):
        raise ValueError("the checker's result has exit_status %r (0, 1 or 2 expected)" % (status,))
    parts_in = obj.get("parts", [])
    if not isinstance(parts_in, list):
        raise ValueError("the checker's result: parts is not a list")
    parts = {}
    for i, part in enumerate(parts_in):
        if not isinstance(part, dict) or not isinstance(part.get("part"), str):
            raise ValueError("the checker's result: parts[%d] has no part key" % i)
        if part.get("verdict") not in _VERDICTS:
            raise ValueError("the checker's result: part %s has the verdict %r (pass, fail, missing)"
                             % (part["part"], part.get("verdict")))
        checks = part.get("checks", [])
        if not isinstance(checks, list) or not all(isinstance(c, dict) and isinstance(c.get("name"), str)
                                                   for c in checks):
            raise ValueError("the checker's result: part %s has checks without names" % part["part"])
        if "table" in part and not isinstance(part["table"], dict):
            part = {k: v for k, v in part.items() if k != "table"}     # unusable: as an older result
        parts.setdefault(part["part"], part)
    processes = [p for p in obj.get("processes", []) or [] if isinstance(p, dict)]
    errors = [str(e) for e in obj.get("errors", []) or []]
    return CheckerResult(status, parts, processes, errors, str(obj.get("checker_version", "")))


def read_json(path: str, limit: int = _JSON_LIMIT):
    """The JSON object of a file of at most ``limit`` bytes; ValueError otherwise."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ValueError("cannot read %s: %s" % (path, exc.strerror or exc)) from None
    if len(data) > limit:
        raise ValueError("%s is larger than %d bytes" % (path, limit))
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ValueError("%s is not valid JSON (%s)" % (path, exc)) from None


def parse_channel(data: bytes, limit: int = _JSON_LIMIT):
    """(the ``--json`` result object, the Markdown report) of what a checker sent through its
    ``--result-fd``: one UTF-8 JSON object ``{"schema": 1, "result": {...}, "report": "..."}``.
    ValueError naming what is wrong (nothing sent, too large, not that object); the result is
    validated by :func:`parse_result` where it is used."""
    if not data:
        raise ValueError("the checker sent nothing through its result channel")
    if len(data) > limit + 4 * 1024 * 1024:
        raise ValueError("the checker's result channel carried more than %d bytes" % (limit + 4 * 1024 * 1024))
    try:
        frame = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ValueError("what came through the checker's result channel is not valid JSON (%s)" % exc) from None
    if not isinstance(frame, dict) or frame.get("schema") != RESULT_SCHEMA or not isinstance(frame.get("result"), dict):
        raise ValueError("what came through the checker's result channel is no result of schema %d" % RESULT_SCHEMA)
    report = frame.get("report", "")
    return frame["result"], report if isinstance(report, str) else ""


def read_result(path: str) -> CheckerResult:
    """:func:`parse_result` of a JSON file."""
    return parse_result(read_json(path))


@dataclass
class StudentRecord:
    """What the grader knows of one student (``OUT/<student>/student.json``).

    student, name: the key and the full name ("" when the platform gave none); sources: the
    entries of the cohort folder (base names); status, why: the gradebook's status and the reason
    of any status but graded; content: the digest of the submission; cache_key: content, checker
    and grading settings (a re-run skips a student whose key is unchanged); advice: lines for the
    report (intake and normalisation); packages: {name: path in the submission}; nodes:
    {--run part: {"command", "how", "path"}}; part_states: {part: one of PART_STATES}; why_parts:
    {part: why it was not checked}; build: {"stack": {...}, "alone": {label: {...}}} with "ok",
    "seconds", "first_error"; check: {"ran", "exit_status", "seconds", "first_error"}; seconds:
    {"intake", "build", "check", "total"}; sandbox: student code ran in the sandbox; limit: the
    capacity limit the sandbox reached, in words (:meth:`cw1.cohort.limits.Capacity.words`), ""
    when none.
    """

    student: str
    name: str = ""
    sources: List[str] = field(default_factory=list)
    status: str = "error"
    why: str = ""
    content: str = ""
    cache_key: str = ""
    checker_version: str = ""
    advice: List[str] = field(default_factory=list)
    packages: Dict[str, str] = field(default_factory=dict)
    nodes: Dict[str, dict] = field(default_factory=dict)
    part_states: Dict[str, str] = field(default_factory=dict)
    why_parts: Dict[str, str] = field(default_factory=dict)
    build: Dict[str, dict] = field(default_factory=dict)
    check: Dict[str, object] = field(default_factory=dict)
    seconds: Dict[str, float] = field(default_factory=dict)
    sandbox: bool = True
    limit: str = ""
    finished: str = ""
    schema: int = RECORD_SCHEMA

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, obj) -> "StudentRecord":
        """The record of a loaded student.json; ValueError when it is not one."""
        if not isinstance(obj, dict) or obj.get("schema") != RECORD_SCHEMA or not isinstance(obj.get("student"), str):
            raise ValueError("not a student record of schema %d" % RECORD_SCHEMA)
        if obj.get("status") not in STATUSES:
            raise ValueError("student %s: unknown status %r" % (obj["student"], obj.get("status")))
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in obj.items() if k in known})


def decide_status(intake_error: bool, timed_out: bool, built_any: Optional[bool], check_failed: bool,
                  part_states: Dict[str, str], limit: bool = False) -> str:
    """The gradebook status of one student.

    intake_error: the submission could not be taken in; timed_out: the build or the check ran
    past the wall-time limit; built_any: None when nothing was built (no coursework package),
    else whether any part's packages built; check_failed: the checker exited 2, crashed or wrote
    no readable result; part_states: {expected part: state}; limit: the sandbox reached a limit
    of its capacity and was stopped (status limit: the parts checked before are marked).
    """
    if intake_error:
        return "error"
    if limit:
        return "limit"
    if timed_out:
        return "timeout"
    if built_any is False:
        return "build_failed"
    if check_failed:
        return "error"
    if part_states and all(s == "checked" for s in part_states.values()):
        return "graded"
    return "partial"
