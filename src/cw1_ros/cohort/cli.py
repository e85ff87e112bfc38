"""grade_cohort.py: grade a whole cohort (or one student's own work), or merge shard outputs.

The manual is docs/checking.md, "Grading a cohort: grade_cohort.py".  Exit status: 0 the run
finished (every selected student has a row; with --student: every part passed), 1 with
--student: some part did not pass, 2 it could not grade (bad options or input, no sandbox),
130 interrupted (what was done is kept).
"""
from __future__ import annotations

import argparse
import datetime
import os
import shutil
import sys
import tempfile
import time
from typing import List, Optional

from cw1.cohort import outputs, shard, similarity_report, sources as sourcelib, students as studentlib
from cw1.cohort.cache import file_digest
from cw1.cohort.report import part_marks
from cw1.cohort.limits import Capacity, parse_size
from cw1.cohort.results import read_result
from cw1.cohort.rubric import format_marks, load_rubric, parse_text
from cw1.cohort.unpack import Limits as IntakeLimits, list_download

from ..pypi import has_module, missing_hint, rerun_in_venv
from .grade import Settings
from .pool import Progress, grade_all
from .capacity import open_cgroups
from .sandbox import Runner, SandboxUnavailable

__all__ = ["main", "parse_args"]

EXIT_DONE, EXIT_NOT_PASSED, EXIT_CANNOT, EXIT_INTERRUPTED = 0, 1, 2, 130
_HERE = os.path.dirname(os.path.realpath(__file__))


def _package_root() -> Optional[str]:
    root = os.path.dirname(os.path.dirname(os.path.dirname(_HERE)))
    return root if os.path.isfile(os.path.join(root, "package.xml")) else None


def default_checker() -> str:
    """The package's own check_submission.py (beside grade_cohort.py, in the checkout or installed)."""
    script = os.path.abspath(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    candidates = [os.path.join(os.path.dirname(script), "check_submission.py")] if script else []
    root = _package_root()
    if root:
        candidates.append(os.path.join(root, "scripts", "check_submission.py"))
    for c in candidates:
        if os.path.isfile(c):
            return c
    return candidates[-1] if candidates else "check_submission.py"


def parse_args(argv=None):
    p = argparse.ArgumentParser(
        prog="grade_cohort.py",
        description="Grade every submission of a cohort folder or Moodle download zip, each built and checked "
                    "in a sandbox of its own, in parallel: OUT/gradebook.csv, OUT/<student>/report.md, "
                    "OUT/summary.md and summary.png. --student PATH grades one folder or archive the same way "
                    "(what a student runs before submitting); --merge combines the OUT folders of shards.",
        epilog="Exit status: 0 done (--student: every part passed), 1 --student: some part did not pass, "
               "2 could not grade, 130 interrupted. See docs/checking.md.")
    p.add_argument("cohort", nargs="?", metavar="DIR",
                   help="the cohort: a folder with one entry per student, or Moodle's \"Download all submissions\" "
                        "zip itself (in folders or flat)")
    p.add_argument("--student", metavar="PATH", help="grade one submission (a folder or an archive)")
    p.add_argument("--merge", nargs="+", metavar="OUT_K", help="merge these output folders of shards into --out")
    p.add_argument("--out", required=True, metavar="OUT", help="the output folder (made if needed)")
    p.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
                   help="students graded at once (default: the number of cores, %(default)s)")
    p.add_argument("--rubric", metavar="FILE", help="the rubric YAML (default: the package's own, cw1/cohort/rubric.yaml)")
    p.add_argument("--timeout", type=float, default=300.0, metavar="S",
                   help="wall-time limit of one student's build and check, seconds (default %(default)g)")
    p.add_argument("--max-processes", type=int, default=Capacity.processes, metavar="N",
                   help="processes and threads one student's sandbox may have at once (default %(default)s)")
    p.add_argument("--max-memory", default="4G", metavar="SIZE",
                   help="memory of everything in one student's sandbox together, swap included where the kernel "
                        "counts it (like 4G, 1.5G, 512M; default %(default)s)")
    p.add_argument("--max-disk", default="1G", metavar="SIZE",
                   help="what one student's work folder (their HOME and temporary folders in it) may hold "
                        "(default %(default)s)")
    p.add_argument("--shard", metavar="K/N", help="grade only the K-th of N shards of the cohort (by student key)")
    p.add_argument("--regrade", action="store_true", help="grade every student again, changed or not")
    p.add_argument("--no-sandbox", action="store_true",
                   help="run student code without the sandbox, with your own privileges, network and files")
    p.add_argument("--checker", metavar="PROGRAM",
                   help="for tests and benchmarks: the checker program (a Python file with check_submission.py's "
                        "options, --result-fd among them; default the package's own check_submission.py)")
    p.add_argument("--keep-work", action="store_true", help="keep each student's work folder (for debugging)")
    p.add_argument("--worksheet", metavar="FILE",
                   help="Moodle's grading worksheet (\"Download grading worksheet\"): OUT/moodle/grades.csv is it "
                        "with Grade and Feedback comments filled in (without it: a worksheet made from the cohort)")
    p.add_argument("--similarity", action="store_true",
                   help="also compare every pair of submissions (their Python and C++ code, and their DH tables' "
                        "mistakes): OUT/similarity.html; keeps each student's code in OUT/<student>/sources/")
    p.add_argument("--template", metavar="DIR",
                   help="with --similarity: the course template the students were given (a folder or an archive), "
                        "left out of the comparison (default: code found in most submissions is left out)")
    args = p.parse_args(argv)
    modes = [m for m in (args.cohort, args.student, args.merge) if m]
    if len(modes) != 1:
        p.error("give exactly one of DIR, --student PATH and --merge OUT1 OUT2 ...")
    if args.cohort and os.path.isfile(args.cohort) and not args.cohort.lower().endswith(".zip"):
        p.error("%s is a file, not a folder or a zip: give the cohort folder or Moodle's download zip" % args.cohort)
    if args.jobs < 1:
        p.error("-j must be at least 1")
    if not args.timeout > 0:
        p.error("--timeout must be positive")
    try:
        args.capacity = Capacity(args.max_processes, parse_size(args.max_memory), parse_size(args.max_disk))
    except ValueError as exc:
        p.error("--max-processes, --max-memory, --max-disk: %s" % exc)
    if args.worksheet and not os.path.isfile(args.worksheet):
        p.error("--worksheet %s: no such file" % args.worksheet)
    if args.similarity and args.student:
        p.error("--similarity compares the submissions of a cohort: give DIR or --merge, not --student")
    if args.template and not args.similarity:
        p.error("--template goes with --similarity")
    args.shard_kn = None
    if args.shard:
        if not args.cohort:
            p.error("--shard goes with a cohort folder DIR")
        try:
            args.shard_kn = shard.parse_shard(args.shard)
        except ValueError as exc:
            p.error(str(exc))
    return args


def _describe(rubric, out):
    def describe(outcome, record):
        try:
            result = read_result(os.path.join(out, record.student, "result.json"))
        except ValueError:
            result = None
        total = sum(part_marks(record, result, rubric).values())
        who = record.student + (" (%s)" % record.name if record.name else "")
        secs = record.seconds.get("total", 0.0)
        text = "%s: %s, %s of %s" % (who, record.status, format_marks(total), format_marks(rubric.total))
        return text + (" (unchanged, not graded again)" if outcome == "skipped" else " (%s s)" % format_marks(secs))
    return describe


def _needed_paths(checker: str) -> List[str]:
    """What the grading inside the sandbox reads: this package, its workspaces, the venv, the checker."""
    need = [os.path.dirname(os.path.realpath(checker))]
    root = _package_root()
    if root:
        need.append(root)
    for var in ("CMAKE_PREFIX_PATH", "ROS_PACKAGE_PATH", "PYTHONPATH", "LD_LIBRARY_PATH"):
        need += [p for p in os.environ.get(var, "").split(os.pathsep) if p]
    if os.environ.get("VIRTUAL_ENV"):
        need.append(os.environ["VIRTUAL_ENV"])
    out = []
    for p in need:
        if os.path.isdir(p):
            out.append(p)
            # a workspace's src/ may hold links to the package's own files (this checkout's build/)
            for entry in os.listdir(p) if p.endswith("/src") or os.path.basename(p) == "src" else ():
                link = os.path.join(p, entry)
                if os.path.islink(link):
                    out.append(os.path.realpath(link))
    return sorted(set(out))


def _template(args, packages) -> Optional[dict]:
    """The course template's code ({name: text}) of --template, or None; ValueError without any."""
    if not args.template:
        return None
    if not os.path.exists(args.template):
        raise ValueError("the template %s does not exist" % args.template)
    code = sourcelib.take_in([os.path.abspath(args.template)], packages)
    if not code:
        raise ValueError("the template %s has no Python or C++ file in the packages %s"
                         % (args.template, ", ".join(packages)))
    return code


def _similarity(args, out: str, folders: dict, template: Optional[dict]):
    """OUT/similarity.html of the students {key: folder}; a line says what it found."""
    said = similarity_report.write_report(out, folders, template, args.template or "")
    print("grade_cohort: similarity: %d submissions compared, %d pairs flagged, %d groups with the same table "
          "mistakes (%s s): %s" % (said["students"], said["flagged"], said["groups"], format_marks(said["seconds"]),
                                   os.path.join(out, similarity_report.PAGE)))


def _moodle_lines(out: str) -> List[str]:
    """What the run prints of the Moodle files: what was filled in, and what did not match."""
    try:
        facts = outputs.read_run(out).get("moodle")
    except ValueError:
        return []
    if not facts:
        return []
    folder = os.path.join(out, outputs.MOODLE)
    lines = ["grade_cohort: %s: %d grades filled in%s; %s: %d feedback files" % (
        os.path.join(folder, "grades.csv"), facts.get("filled", 0),
        " (into %s)" % facts["worksheet"] if facts.get("worksheet") else " (a worksheet made from the cohort)",
        os.path.join(folder, "feedback.zip"), facts.get("feedback_files", 0))]
    for key, what in (("rows_without_submission", "worksheet rows without a submission (left blank)"),
                      ("submissions_without_row", "submissions without a worksheet row (no grade in grades.csv; "
                                                  "their feedback file is in feedback.zip: enter their grades in Moodle)"),
                      ("not_graded", "not graded to the end (status error or timeout: left blank for you)"),
                      ("no_participant", "submissions without a Moodle participant id"),
                      ("locked", "rows whose grade Moodle will not take (Grade can be changed: No)")):
        if facts.get(key):
            lines.append("grade_cohort: %d %s: %s" % (len(facts[key]), what, ", ".join(facts[key])))
    if len(lines) > 1:
        lines.append("grade_cohort: the list: %s" % os.path.join(folder, "unmatched.txt"))
    return lines


def _merge(args) -> int:
    try:
        rubric = load_rubric(args.rubric) if args.rubric else None
        if args.similarity:
            runs = [(o, outputs.read_run(o)) for o in args.merge]
            packages = (rubric or parse_text(runs[0][1].get("rubric_text", ""), "")).packages
            folders = {k: os.path.join(o, k) for o, run in runs for k in run["students"]}
            if len(folders) == sum(len(run["students"]) for _, run in runs):
                os.makedirs(args.out, exist_ok=True)
                _similarity(args, os.path.abspath(args.out), folders, _template(args, packages))
        rows = outputs.merge(args.merge, args.out, rubric, args.worksheet)
    except ValueError as exc:
        print("grade_cohort: cannot merge: %s" % exc, file=sys.stderr)
        return EXIT_CANNOT
    print("grade_cohort: merged %d students from %d outputs into %s (index.html, gradebook.csv, summary.md, "
          "summary.png)" % (len(rows), len(args.merge), args.out))
    for line in _moodle_lines(os.path.abspath(args.out)):
        print(line)
    return EXIT_DONE


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.similarity and not has_module("copydetect"):
        if argv is None:
            rerun_in_venv("copydetect", _package_root())      # the checkout's .venv, or the active one
        print("grade_cohort: --similarity: %s" % missing_hint("copydetect", "copydetect==0.5.0"), file=sys.stderr)
        return EXIT_CANNOT
    if args.merge:
        return _merge(args)
    started = time.monotonic()
    started_at = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()
    try:
        if args.worksheet:
            from cw1.cohort.moodle import read_worksheet
            read_worksheet(args.worksheet)              # a bad worksheet stops the run before any grading
        rubric = load_rubric(args.rubric)
        download = args.cohort if args.cohort and os.path.isfile(args.cohort) else ""
        if args.student:
            selected = [studentlib.student_from_path(args.student)]
            skipped_entries = []
        elif download:
            selected, skipped_entries = [], []              # unpacked into the work folder, below
        else:
            selected, skipped_entries = studentlib.list_students(args.cohort)
            if args.shard_kn:
                selected = shard.select(selected, *args.shard_kn)
        # what the sandbox hides: the cohort's folder (a file's folder: a mount goes on a folder)
        given = os.path.abspath(args.student or args.cohort)
        hide = [given if os.path.isdir(given) else os.path.dirname(given)]
        template = _template(args, rubric.packages)
    except ValueError as exc:
        print("grade_cohort: %s" % exc, file=sys.stderr)
        return EXIT_CANNOT
    for w in rubric.warnings:
        print("grade_cohort: rubric: %s" % w, file=sys.stderr)
    checker = os.path.abspath(args.checker) if args.checker else default_checker()
    if not os.path.isfile(checker):
        print("grade_cohort: the checker %s does not exist" % checker, file=sys.stderr)
        return EXIT_CANNOT
    if args.checker:
        version = "custom-checker+" + file_digest(checker)[:12]
    else:
        from cw1_ros.checker.version import checker_version
        version = checker_version()
    out = os.path.abspath(args.out)
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        print("grade_cohort: cannot make %s: %s" % (out, exc.strerror), file=sys.stderr)
        return EXIT_CANNOT
    cgroups, no_cgroup = open_cgroups(args.capacity)
    runner = Runner(sandbox=not args.no_sandbox, hide=hide + [out], need=_needed_paths(checker),
                    capacity=args.capacity, cgroups=cgroups)
    work = tempfile.mkdtemp(prefix="cw1_cohort_", dir=runner.work_parent())
    os.chmod(work, 0o711)
    runner.hide(work)
    try:
        if download:
            try:
                selected, skipped_entries = list_download(download, os.path.join(work, "download"), IntakeLimits())
            except ValueError as exc:
                print("grade_cohort: %s" % exc, file=sys.stderr)
                return EXIT_CANNOT
            if args.shard_kn:
                selected = shard.select(selected, *args.shard_kn)
        try:
            runner.probe()
        except SandboxUnavailable as exc:
            print("grade_cohort: cannot make the sandbox: %s" % exc, file=sys.stderr)
            return EXIT_CANNOT
        if args.no_sandbox:
            print("grade_cohort: --no-sandbox: student code runs with your own privileges, network and files",
                  file=sys.stderr)
        if cgroups is None:
            print("grade_cohort: no cgroup for the sandboxes (%s): each sandbox's processes and memory are bounded "
                  "per process only (prlimit); its work folder's size is watched" % no_cgroup, file=sys.stderr)
        jobs = min(args.jobs, max(1, len(selected)))
        settings = Settings(out=out, rubric=rubric, timeout=args.timeout, checker=checker, checker_version=version,
                            work=work, env=dict(os.environ), regrade=args.regrade,
                            jobs=max(1, (os.cpu_count() or 1) // jobs), intake_limits=IntakeLimits(),
                            keep_work=args.keep_work)
        progress = Progress(len(selected))
        done, interrupted = grade_all(selected, settings, runner, jobs, _describe(rubric, out), progress)
        keys = sorted(done)
        if not (args.student and interrupted):
            run = {"sandbox": runner.sandbox, "no_sandbox_runs": [] if runner.sandbox else [out],
                   "shard": args.shard or "", "interrupted": interrupted,
                   "not_graded": sorted(s.key for s in selected if s.key not in done),
                   "skipped_entries": skipped_entries, "checker_version": version, "jobs": jobs,
                   "started": started_at, "seconds": round(time.monotonic() - started, 1),
                   "capacity": dict(args.capacity.to_json(), cgroup=cgroups.description if cgroups else "",
                                    no_cgroup=no_cgroup)}
            if args.similarity and not interrupted:
                sourcelib.keep_all(out, [s for s in selected if s.key in done], rubric.packages, IntakeLimits())
                _similarity(args, out, {k: os.path.join(out, k) for k in keys}, template)
            try:
                rows = outputs.write_outputs(out, keys, rubric, run, args.worksheet)
            except ValueError as exc:       # the worksheet was read at the start: it changed since
                print("grade_cohort: %s" % exc, file=sys.stderr)
                return EXIT_CANNOT
        else:
            rows = []
    finally:
        if not args.keep_work:
            shutil.rmtree(work, ignore_errors=True)
        if cgroups is not None:
            cgroups.close()
    graded = sum(1 for o, _ in done.values() if o == "graded")
    print("grade_cohort: %d students (%d graded, %d unchanged) in %s s%s: %s, %s" % (
        len(done), graded, len(done) - graded, format_marks(time.monotonic() - started),
        "; interrupted, %d not graded" % (len(selected) - len(done)) if interrupted else "",
        os.path.join(out, "gradebook.csv"), os.path.join(out, "index.html")))
    for line in _moodle_lines(out):
        print(line)
    if not runner.sandbox:
        print("grade_cohort: ran with --no-sandbox", file=sys.stderr)
    if interrupted:
        return EXIT_INTERRUPTED
    if args.student:
        row = rows[0] if rows else None
        if row is not None:
            print("grade_cohort: %s: %s, %s of %s; the report: %s" % (
                row["student"], row["status"], format_marks(row["total"]), format_marks(rubric.total),
                os.path.join(out, row["report"])))
        record = done[selected[0].key][1] if selected[0].key in done else None
        if record is None:
            return EXIT_CANNOT
        try:
            result = read_result(os.path.join(out, record.student, "result.json"))
        except ValueError:
            return EXIT_NOT_PASSED
        ok = record.status == "graded" and all(
            result.parts.get(p, {}).get("verdict") == "pass" for p in rubric.part_keys)
        return EXIT_DONE if ok else EXIT_NOT_PASSED
    return EXIT_DONE
