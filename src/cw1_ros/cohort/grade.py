"""Grading one student: intake, normalisation, build, check, and what is kept of it in OUT.

:func:`grade_student` runs the steps of docs/checking.md ("Grading a cohort") for one student
and writes ``OUT/<student>/`` (``result.json``, ``logs/``, then ``student.json``); the reports,
the gradebook and the summary are made afterwards from those (:mod:`cw1.cohort.outputs`).  The
student's code runs only inside :class:`~cw1_ros.cohort.sandbox.Runner` runs (the build and the
check); the intake reads the cohort folder and writes only the student's work folder.
"""
from __future__ import annotations

import datetime
import os
import shutil
import socket
import stat
import tempfile
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

from cw1.cohort import cache, normalise, stack, unpack
from cw1.cohort.outputs import write_json
from cw1.cohort.results import StudentRecord, decide_status, read_json, parse_channel, parse_result
from cw1.checking import feedback
from cw1.cohort.rubric import Rubric
from cw1.cohort.students import Student
from cw1.cohort.summary import NOT_FOUND, named_cause

from .build import build_submission, lang_disable
from .sandbox import ResultChannel, Runner, clean_env

__all__ = ["Settings", "grade_student", "error_record", "checker_command", "tail_copy", "LOG_TAIL"]

#: How much of each log is kept in OUT/<student>/logs (its end), and how many checker logs.
LOG_TAIL = 64 * 1024
MAX_LOGS = 20
#: The check's first process: the student's devel/setup.bash sourced with the result channel's
#: descriptor ($3) closed for it (what its environment hooks start cannot hold it: a numeric
#: redirection of a builtin lasts as long as the builtin), then the checker, which gets it.
_CHECK_SCRIPT = ('case "$3" in ""|*[!0-9]*) exit 2;; esac; eval \'source "$1/devel/setup.bash" \'"$3"\'>&-\' || exit 2; '
                 'export ROS_MASTER_URI="$2" ROS_IP=127.0.0.1; unset ROS_HOSTNAME ROS_IPV6 ROS_NAMESPACE; shift 3; '
                 'exec /usr/bin/python3 "$@"')


@dataclass
class Settings:
    """What every grading of a run shares.

    out: the OUT folder; rubric; timeout: wall-time seconds of one student (build and check);
    checker: the checker program (a Python file); checker_version: its version (the cache key);
    work: the folder where each student's work folder is made; env: this package's environment
    (the ROS setup a sandbox keeps); regrade: ignore the cache; jobs: catkin_make's -j;
    intake_limits: what one submission may unpack to.
    """

    out: str
    rubric: Rubric
    timeout: float
    checker: str
    checker_version: str
    work: str
    env: Dict[str, str]
    regrade: bool = False
    jobs: int = 1
    intake_limits: unpack.Limits = field(default_factory=unpack.Limits)
    keep_work: bool = False

    def cache_settings(self, sandbox: bool, runner: Optional[Runner] = None) -> Dict[str, object]:
        out = {"timeout": self.timeout, "sandbox": sandbox, "limits": [self.intake_limits.max_files,
                                                                       self.intake_limits.max_bytes]}
        if runner is not None:              # the capacity of each sandbox, and whether a cgroup holds it
            out["capacity"] = dict(runner.capacity.to_json(), cgroup=runner.cgroups is not None)
        return out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def tail_copy(src: str, dst: str, limit: int = LOG_TAIL):
    """Copy the last ``limit`` bytes of a file (a note says when the start was cut)."""
    try:
        size = os.path.getsize(src)
        with open(src, "rb") as fh:
            if size > limit:
                fh.seek(size - limit)
            data = fh.read(limit)
    except OSError:
        return
    with open(dst, "wb") as out:
        if size > limit:
            out.write(b"[... the first %d bytes of this log were cut; its end follows]\n" % (size - limit))
        out.write(data)


def checker_command(checker: str, parts: List[Tuple[str, str]], rotmat: bool, out_dir: str,
                    fallbacks: List[Tuple[str, str]] = (), *, result_fd: int) -> List[str]:
    """The checker's arguments: the parts' flags, a --run "PART=CMD" per part, a --fallback
    "PART=CMD" per other program to try (in order), the outputs: the result and the report
    through the file descriptor ``result_fd`` (the only ones the grader reads), the report and
    the logs also in out_dir (the logs, and any picture beside the report, are kept for the
    student)."""
    args = [checker]
    for part, _ in parts:
        args.append("--" + part)
    if rotmat:
        args.append("--rotmat")
    for part, command in parts:
        args += ["--run", "%s=%s" % (part, command)]
    for part, command in fallbacks:
        args += ["--fallback", "%s=%s" % (part, command)]
    args += ["--result-fd", str(result_fd), "--report", os.path.join(out_dir, "report.md"),
             "--logs", os.path.join(out_dir, "logs")]
    return args


def _rmtree(path: str):
    def fix(func, p, _exc):
        try:
            os.chmod(os.path.dirname(p), 0o700)
            os.chmod(p, 0o700)
            func(p)
        except OSError:
            pass
    shutil.rmtree(path, onerror=fix)


def _groups(rubric: Rubric) -> List[Tuple[str, Tuple[str, ...], List[str]]]:
    """[(label, packages, --run parts)] of the rubric: one group per distinct build list."""
    out: List[Tuple[str, Tuple[str, ...], List[str]]] = []
    for n in rubric.nodes:
        for label, pkgs, parts in out:
            if pkgs == n.build:
                parts.append(n.part)
                break
        else:
            out.append(("_".join(n.build), n.build, [n.part]))
    return out


def _inside(path: str, root: str) -> bool:
    """True when path, links resolved, is inside root (what the sandbox wrote may be a link)."""
    real, top = os.path.realpath(path), os.path.realpath(root)
    return real == top or real.startswith(top + os.sep)


def _last_line(path: str) -> str:
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            fh.seek(max(0, size - 4000))
            lines = [ln.strip() for ln in fh.read().decode("utf-8", "replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1][:300] if lines else ""


class _Grading:
    """The state of one student's grading (what grade_student fills in, step by step)."""

    def __init__(self, student: Student, settings: Settings, runner: Runner, stop, record: StudentRecord):
        self.student, self.settings, self.runner, self.stop = student, settings, runner, stop
        self.rubric = settings.rubric
        self.record = record
        self.t0 = time.monotonic()
        self.deadline = self.t0 + settings.timeout
        self.work = tempfile.mkdtemp(prefix="%s_" % student.key[:40], dir=settings.work)
        os.chmod(self.work, 0o711)
        self.root = os.path.join(self.work, "sandbox")
        self.logs = os.path.join(self.work, "logs")
        self.intake = os.path.join(self.work, "intake")
        self.src = os.path.join(self.root, "ws", "src")
        self.checker_out = os.path.join(self.root, "out")
        self.check_log = os.path.join(self.logs, "check.log")
        os.makedirs(self.src)
        os.makedirs(self.logs)
        self.states = {p: "not checked" for p in self.rubric.part_keys}
        self.why_parts: Dict[str, str] = {}
        self.intake_error = self.timed_out = self.check_failed = False
        self.limit = ""                 # the capacity limit the sandbox reached ("processes", ...), "" none
        self.built_any: Optional[bool] = None
        self.kept: Dict[str, stack.Package] = {}
        self.runs: List[Tuple[str, str]] = []
        self.alternatives: Dict[str, List[stack.Node]] = {}     # part -> programs to try after its node
        self.devel_ws = ""
        self.build_logs: List[str] = []
        self.times = {}

    def take_in(self):
        record = self.record
        found = []
        if self.student.intake_error:             # refused when the cohort's download was read
            self.intake_error = True
            record.why = "the submission could not be taken in: %s" % self.student.intake_error
            return
        try:
            record.advice += unpack.stage(self.student.sources, self.intake, self.settings.intake_limits,
                                          self.student.file_names())
            dropped = normalise.drop_generated(self.intake)
            if dropped:
                record.advice.append("left out (built or generated, made afresh): %s" % ", ".join(dropped[:5])
                                     + (" and %d more" % (len(dropped) - 5) if len(dropped) > 5 else ""))
            found = stack.find_packages(self.intake)
        except (unpack.IntakeError, OSError) as exc:
            self.intake_error = True
            record.why = "the submission could not be taken in: %s" % exc
            return
        self.kept, advice = stack.select_packages(found, self.rubric.packages)
        record.advice += advice
        record.packages = {name: pkg.path for name, pkg in self.kept.items()}
        for name, pkg in self.kept.items():
            shutil.copytree(os.path.join(self.intake, pkg.path), os.path.join(self.src, name), symlinks=True)
        record.advice += normalise.normalise(self.src)
        if not self.kept:
            record.advice.append("no package of the coursework (%s) was found%s" % (
                ", ".join(self.rubric.packages),
                "; packages seen: " + ", ".join(sorted({p.name for p in found})) if found else
                " (a package is a folder with a package.xml)"))

    def find_nodes(self):
        for spec in self.rubric.nodes:
            if spec.package not in self.kept:
                for p in spec.parts:
                    self.states[p] = "no package"
                    self.why_parts[p] = "no package %s" % spec.package
                continue
            node, why = stack.find_node(os.path.join(self.src, spec.package), spec.package, spec.file, spec.part)
            if node is None:
                for p in spec.parts:
                    self.states[p] = "no node"
                    self.why_parts[p] = why
                continue
            self.record.nodes[spec.part] = {"command": node.command, "how": node.how, "path": node.path}
            self.runs.append((spec.part, node.command))
            self.alternatives[spec.part] = stack.alternatives(os.path.join(self.src, spec.package), node, spec.file,
                                                              spec.part)

    def build(self) -> bool:
        """Build; False when interrupted."""
        if not self.kept:
            return True
        env = clean_env(self.settings.env, self.root)
        env["ROS_LANG_DISABLE"] = lang_disable(any(stack.uses_cpp(os.path.join(self.src, n)) for n in self.kept))
        self.runner.prepare(self.root)
        groups = _groups(self.rubric)
        outcome = build_submission(self.runner, self.root, list(self.kept), [(g[0], g[1]) for g in groups], env,
                                   self.logs, self.deadline, self.stop, self.settings.jobs)
        if outcome.interrupted:
            return False
        self.record.build = {"stack": outcome.stack.to_json() if outcome.stack else {},
                             "alone": {", ".join(s.packages): s.to_json() for s in outcome.alone}}
        self.build_logs = [s.log for s in ([outcome.stack] if outcome.stack else []) + outcome.alone]
        self.timed_out = outcome.timed_out
        self.limit = outcome.limit
        self.built_any = bool(outcome.built_labels)
        self.devel_ws = outcome.devel_ws
        built_parts = [p for label, _, parts in groups if label in outcome.built_labels for p in parts]
        for part, _ in self.runs:
            if part in built_parts:
                continue
            spec = self.rubric.node(part)
            item = next((s for s in outcome.alone if spec.package in s.packages), None)
            for p in spec.parts:
                self.states[p] = "not built" if not (self.timed_out or self.limit) else "not checked"
                self.why_parts[p] = ("%s during the build" % self.runner.capacity.words(self.limit) if self.limit else
                                     "%s did not build: %s" % (", ".join(item.packages), item.first_error)
                                     if item and item.first_error else
                                     "the build timed out" if self.timed_out else "its packages did not build")
        self.runs = [(p, c) for p, c in self.runs if p in built_parts]
        return True

    def check(self) -> bool:
        """Run the checker on the parts that built; False when interrupted.  Its result and report
        are what came through its result channel, never a file of the sandbox's."""
        if not self.runs or self.timed_out or self.limit:
            return True
        record, rubric = self.record, self.rubric
        os.makedirs(self.checker_out, exist_ok=True)
        self.runner.prepare(self.checker_out)
        port = 11311 if self.runner.sandbox else _free_port()
        env = clean_env(self.settings.env, self.root, port)
        spec_q4 = rubric.node("q4")
        rotmat = bool(spec_q4 and spec_q4.rotmat and "q4" in dict(self.runs))
        channel = ResultChannel()
        argv = (["/bin/bash", "--noprofile", "--norc", "-c", _CHECK_SCRIPT, "bash", self.devel_ws,
                 "http://127.0.0.1:%d" % port, str(channel.fd)] + checker_command(self.settings.checker, self.runs, rotmat, self.checker_out,
                                                                 self._fallbacks(), result_fd=channel.fd))
        try:
            result = self.runner.run(argv, self.root, env, self.check_log, self.deadline - time.monotonic(), self.stop,
                                     channel=channel)
        finally:
            data = channel.finish()
        if result.interrupted:
            return False
        record.check = {"ran": True, "exit_status": result.returncode, "seconds": round(result.seconds, 3),
                        "first_error": ""}
        self.timed_out = result.timed_out
        self.limit = result.limit
        record.check["peak"] = result.peak          # the most the check had at once: tasks, memory, disk
        if result.limit:
            record.check["limit"] = result.limit
        if not self.timed_out:
            parsed = None
            try:
                if channel.too_long:
                    raise ValueError("the checker sent more than %d bytes through its result channel" % channel.limit)
                raw, report = parse_channel(data)
                parsed = parse_result(raw)
            except ValueError as exc:
                if not self.limit:          # stopped at a limit before it sent anything: the parts say why
                    self.check_failed = True
                    record.check["first_error"] = ("no readable result (%s); the checker's last line: %s"
                                                   % (exc, _last_line(self.check_log)))
            if parsed is not None:
                self._note_programs(parsed.processes)
                write_json(os.path.join(self.work, "result.json"), raw)
                with open(os.path.join(self.work, "checker_report.md"), "w", encoding="utf-8") as fh:
                    fh.write(report)
                if not self.limit and (parsed.exit_status == 2 or result.returncode not in (0, 1)):
                    self.check_failed = True
                    record.check["first_error"] = ("; ".join(parsed.errors[:2]) or _last_line(self.check_log)
                                                   or "the checker exited with status %s" % result.returncode)
                for part, _ in (self.runs if not self.check_failed else ()):
                    for p in rubric.node(part).parts:
                        entry = parsed.parts.get(p)
                        if entry is not None and entry.get("verdict") in ("pass", "fail"):
                            self.states[p] = "checked"
                        elif self.limit:
                            continue            # not checked: the sandbox was stopped before it
                        else:
                            self.states[p] = "missing"
                            # the reason the checker gives (a callback's exception and its line, the
                            # process's first error), as every page shows it
                            self.why_parts[p] = (named_cause(entry) or (feedback.main_cause(entry) if entry else "")
                                                 or NOT_FOUND)
        for part, _ in self.runs:
            for p in rubric.node(part).parts:
                if self.states[p] == "not checked":
                    self.why_parts[p] = ("%s during the check" % self.runner.capacity.words(self.limit)
                                         if self.limit else
                                         "the check timed out" if self.timed_out else
                                         "the checker could not check" if self.check_failed else
                                         "the check gave no result")
        return True

    def _fallbacks(self) -> List[Tuple[str, str]]:
        """(part, command) of the other programs the checker tries, in order, for each part run."""
        return [(part, n.command) for part, _ in self.runs for n in self.alternatives.get(part, ())]

    def _note_programs(self, processes: List[dict]):
        """When the checker graded another program of a part (its node ended first): the record's
        node is the one graded, and a line of advice names the one that ended and its error."""
        started = {str(p.get("command", "")): p for p in processes}
        for part, command in self.runs:
            tried = [n for n in self.alternatives.get(part, ()) if n.command in started]
            if not tried:
                continue
            graded, first = tried[-1], started.get(command, {})
            error = first.get("first_error") or "exit status %s" % first.get("exit")
            if started[graded.command].get("exit") is not None:         # it ended too: nothing was graded
                self.record.advice.append("%s: %s ended before its part appeared (%s); the other programs tried, "
                                          "%s, ended too" % (part, command, error,
                                                             ", ".join(n.command for n in tried)))
                continue
            self.record.nodes[part] = {"command": graded.command, "how": graded.how, "path": graded.path,
                                       "instead_of": command, "instead_of_error": error}
            self.record.advice.append("%s: %s ended before its part appeared (%s); the checker graded %s, "
                                      "another program of the package" % (part, command, error, graded.command))

    def finish(self):
        record, states = self.record, self.states
        record.part_states = states
        record.why_parts = self.why_parts
        record.status = decide_status(self.intake_error, self.timed_out, self.built_any, self.check_failed, states,
                                      limit=bool(self.limit))
        if self.limit:
            record.limit = self.runner.capacity.words(self.limit)
        if not record.why:
            if record.status == "limit":
                record.why = "%s during the %s; it was stopped there: the parts checked before it are marked" % (
                    record.limit, "check" if record.check.get("ran") else "build")
            elif record.status == "timeout":
                record.why = "stopped at the wall-time limit of %g s (%s)" % (
                    self.settings.timeout, "during the check" if record.check.get("ran") else "during the build")
            elif record.status == "build_failed":
                record.why = "no part's packages built: %s" % ((record.build.get("stack") or {}).get("first_error") or "")
            elif record.status == "error":
                record.why = "the checker could not check: %s" % (record.check.get("first_error") or "")
            elif record.status == "partial":
                record.why = "; ".join("%s: %s" % (p, self.why_parts.get(p, s)) for p, s in states.items()
                                       if s != "checked")
        now = time.monotonic()
        t = self.times
        record.seconds = {"intake": round(t.get("intake", now) - self.t0, 3),
                          "build": round(t.get("build", now) - t.get("intake", now), 3),
                          "check": round(t.get("check", now) - t.get("build", now), 3),
                          "total": round(now - self.t0, 3)}
        record.finished = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")


def grade_student(student: Student, settings: Settings, runner: Runner,
                  stop: Optional[threading.Event] = None) -> Tuple[str, StudentRecord]:
    """Grade one student; returns ("graded" | "skipped" | "interrupted", record).

    "skipped": OUT/<student>/student.json has this grading's cache key (nothing is run);
    "interrupted": ``stop`` was set during it (nothing is written)."""
    folder = os.path.join(settings.out, student.key)
    content = cache.content_digest(student.sources)
    key = cache.cache_key(content, settings.checker_version, settings.rubric.layout_digest,
                          settings.cache_settings(runner.sandbox, runner))
    old = os.path.join(folder, "student.json")
    if not settings.regrade and os.path.isfile(old):
        try:
            previous = StudentRecord.from_json(read_json(old))
        except ValueError:
            previous = None
        if previous is not None and previous.cache_key == key:
            return "skipped", previous
    record = StudentRecord(student.key, student.name, [os.path.basename(s.rstrip("/")) for s in student.sources],
                           content=content, cache_key=key, checker_version=settings.checker_version,
                           sandbox=runner.sandbox)
    g = _Grading(student, settings, runner, stop, record)
    try:
        g.take_in()
        g.times["intake"] = time.monotonic()
        shutil.rmtree(g.intake, ignore_errors=True)
        if not g.intake_error:
            g.find_nodes()
            if not g.build():
                return "interrupted", record
        g.times["build"] = time.monotonic()
        if not g.check():
            return "interrupted", record
        g.times["check"] = time.monotonic()
        if stop is not None and stop.is_set():
            return "interrupted", record
        g.finish()
        _write(folder, g.work, g.root, record, g.build_logs, g.check_log, g.checker_out)
        return "graded", record
    finally:
        if not settings.keep_work:
            _rmtree(g.work)


def error_record(student: Student, settings: Settings, runner: Runner, why: str) -> StudentRecord:
    """Write and return the record of a student whose grading failed in the grader itself
    (status error, no cache key: the next run grades them again)."""
    record = StudentRecord(student.key, student.name, [os.path.basename(s.rstrip("/")) for s in student.sources],
                           status="error", why=why, checker_version=settings.checker_version,
                           sandbox=runner.sandbox,
                           part_states={p: "not checked" for p in settings.rubric.part_keys})
    record.finished = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    folder = os.path.join(settings.out, student.key)
    os.makedirs(folder, exist_ok=True)
    for name in ("student.json", "result.json"):
        if os.path.lexists(os.path.join(folder, name)):
            os.remove(os.path.join(folder, name))
    write_json(os.path.join(folder, "student.json"), record.to_json())
    return record


def _relative_to_report(path: str, checker_out: str):
    """The checker's report names its outputs by their paths in the work folder, which is gone
    when the student reads it: name them relative to OUT/<student>/ instead (its result.json,
    its logs/ folder, where the checker's logs are copied)."""
    with open(path, "rb") as fh:
        text = fh.read()
    top = os.fsencode(checker_out.rstrip(os.sep))
    text = text.replace(top + os.fsencode(os.sep), b"").replace(top, b".")
    with open(path, "wb") as fh:
        fh.write(text)


def _write(folder: str, work: str, root: str, record: StudentRecord, build_logs: List[str], check_log: str,
           checker_out: str):
    """OUT/<student>/: the checker's result, the logs' ends, then student.json (last).  What the
    sandbox wrote (root) is read only through paths that stay inside it."""
    os.makedirs(folder, exist_ok=True)
    for name in ("student.json", "result.json", "report.md"):
        if os.path.lexists(os.path.join(folder, name)):
            os.remove(os.path.join(folder, name))
    logs = os.path.join(folder, "logs")
    if os.path.lexists(logs):
        _rmtree(logs)
    os.makedirs(logs)
    if os.path.isfile(os.path.join(work, "result.json")):
        shutil.copyfile(os.path.join(work, "result.json"), os.path.join(folder, "result.json"))
    for path in build_logs + [check_log]:
        if path and os.path.isfile(path):
            tail_copy(path, os.path.join(logs, os.path.basename(path)))
    report = os.path.join(work, "checker_report.md")        # as it came through the result channel
    if os.path.isfile(report):
        copy = os.path.join(logs, "checker_report.md")
        tail_copy(report, copy, 4 * LOG_TAIL)
        _relative_to_report(copy, checker_out)
    kept = 0
    checker_logs = os.path.join(checker_out, "logs")
    for here, dirs, files in (os.walk(checker_logs) if _inside(checker_logs, root) else ()):
        dirs.sort()
        for name in sorted(files):
            path = os.path.join(here, name)
            if kept >= MAX_LOGS or not stat.S_ISREG(os.lstat(path).st_mode) or not _inside(path, root):
                continue
            rel = os.path.relpath(path, checker_logs).replace(os.sep, "_")
            tail_copy(path, os.path.join(logs, "checker_" + rel))
            kept += 1
    write_json(os.path.join(folder, "student.json"), record.to_json())
