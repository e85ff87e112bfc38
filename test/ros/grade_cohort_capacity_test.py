#!/usr/bin/python3
"""grade_cohort.py and the capacity of each sandbox, end to end (included by grade_cohort_capacity.test).

* The capacity cohort (test/fixtures/cohort/cohort.py, capacity_cohort), real checker, -j 2,
  --max-memory 1.5G and the default limits of processes (512) and disk (1 GiB): a fork bomb, a
  memory hog of eight processes of 1 GiB each (each within every per-process limit, together more
  than the sandbox may have), a disk filler writing 60 MiB files into HOME, a grade forger (a
  detached process with an empty environment that writes an all-passing result where the grader
  once read the checker's file and over every result.json, and tries the pipes of /proc) with a
  wrong 5d table beside its twin without the forger, and a right submission.  Each abuser's row,
  report and page name its limit in the words of the pages; the forger gets its twin's marks; the
  right one gets 100; nothing a student started is left running; the machine's available memory
  never drops by more than the limits allow (two sandboxes of 1.5 GiB, and 1 GiB for the rest of
  the machine), sampled every 50 ms; the cgroups the grader made are gone after it.
* Where no cgroup can be written (here: as root, the grader in a mount namespace of its own whose
  cgroup file systems are read-only, as in a container without delegation; as a plain user
  without a cgroup of its own, as it is): the run says so once on stderr, in bold in summary.md
  and at the top of index.html (as --no-sandbox is said), and grades on (the stub checker).
  Where no cgroup can be had at all, the abusers are not graded (the hog would take 8 GiB of the
  machine): the first test says why it was skipped, and the second shows the fallback as it is.
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import rostest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path[:0] = [os.path.join(ROOT, "test", "fixtures", "cohort"), ROOT, os.path.join(ROOT, "src")]

import cohort  # noqa: E402
from cw1.cohort.gradebook import read_gradebook  # noqa: E402
from cw1.cohort.limits import GIB, Capacity  # noqa: E402
from cw1_ros.cohort import capacity  # noqa: E402
from grade_cohort_test import processes_with  # noqa: E402
from support import child_env  # noqa: E402

PKG = "cw1"
GRADER = os.path.join(ROOT, "scripts", "grade_cohort.py")
STUB = os.path.join(ROOT, "test", "fixtures", "cohort", "stub_checker.py")
MAX_MEMORY = int(1.5 * GIB)
JOBS = 2
#: What else on the machine may take of its memory while the cohort is graded (the grader, the
#: test, the page cache of 1 GiB written to disk, the other work of a shared machine).
SLACK = 1 * GIB
#: How far the kernel may take a cgroup past its memory limit: a task being OOM-killed, or an
#: allocation that may not fail, is charged anyway ("force" in mm/memcontrol.c's try_charge),
#: so the peak can pass the limit by a few pages (one page, 4 KiB, seen here). 8 children of
#: 1 GiB each would pass it by GiBs.
FORCED_CHARGE = 16 * 1024 ** 2
WORDS = {"810002": "the sandbox reached its limit of 512 processes (a fork bomb, or processes that never end)",
         "810003": "the sandbox reached its limit of 1.5 GiB of memory",
         "810004": "the sandbox reached its limit of 1 GiB written"}


def mem_available():
    with open("/proc/meminfo") as fh:
        for line in fh:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    raise AssertionError("no MemAvailable in /proc/meminfo")


class MemorySampler(threading.Thread):
    """The lowest MemAvailable seen, every ``period`` s, until stopped."""

    def __init__(self, period=0.05):
        super().__init__(daemon=True)
        self.period, self.low, self.base = period, None, mem_available()
        self.done = threading.Event()

    def run(self):
        while not self.done.is_set():
            value = mem_available()
            self.low = value if self.low is None else min(self.low, value)
            self.done.wait(self.period)


def grade_parents():
    """The cgroups named cw1-grade-* under this machine's memory and pids hierarchies (v1) or
    its cgroup2 mount, with the grader's own cgroup: what a grader makes."""
    with open("/proc/self/mountinfo") as fh:
        mounts = capacity.read_mounts(fh.read())
    found = set()
    for top in (mounts.v2, mounts.memory, mounts.pids):
        for here, dirs, _ in (os.walk(top) if top else ()):
            found |= {os.path.join(here, d) for d in dirs if d.startswith("cw1-grade-")}
            if here.count(os.sep) - top.count(os.sep) >= 3:
                dirs[:] = []
    return found


class GradeCohortCapacityTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="cw1_grade_capacity_")
        os.chmod(cls.tmp, 0o755)          # the work folders below it are reached by the sandbox's user
        cls.tmpdir = os.path.join(cls.tmp, "tmpdir")
        os.makedirs(cls.tmpdir)
        os.chmod(cls.tmpdir, 0o755)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def grade(self, args, prefix=(), timeout=400):
        cmd = list(prefix) + [sys.executable, GRADER] + list(args)
        proc = subprocess.run(cmd, env=child_env(TMPDIR=self.tmpdir), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, timeout=timeout)
        return proc.returncode, proc.stdout, proc.stderr

    def record(self, out, key):
        with open(os.path.join(out, key, "student.json")) as fh:
            return json.load(fh)

    def verdicts(self, out, key):
        with open(os.path.join(out, key, "result.json")) as fh:
            return {p["part"]: p["verdict"] for p in json.load(fh)["parts"]}

    def assert_nothing_left(self):
        deadline = time.monotonic() + 10
        while (processes_with(self.tmpdir) or processes_with("cw1_hostile_")) and time.monotonic() < deadline:
            time.sleep(0.1)
        self.assertEqual(processes_with(self.tmpdir), [])
        self.assertEqual(processes_with("cw1_hostile_"), [])

    def test_abusers_stopped_at_their_limits_the_others_graded(self):
        cgroups, why = capacity.open_cgroups(Capacity())
        if cgroups is None:         # the hog would take 8 GiB of the machine: the fallback test runs instead
            self.skipTest("no cgroup can be made here (%s): test_no_cgroup_is_said_once... checks the fallback" % why)
        cgroups.close()
        cohort_dir, out = os.path.join(self.tmp, "capacity"), os.path.join(self.tmp, "capacity_out")
        expects = {e.key: e for e in cohort.capacity_cohort(cohort_dir, hog_bytes=GIB)}
        before = grade_parents()
        sampler = MemorySampler()
        sampler.start()
        try:
            rc, output, errors = self.grade([cohort_dir, "--out", out, "-j", str(JOBS), "--timeout", "120",
                                             "--max-memory", "1.5G", "--keep-work"])
        finally:
            sampler.done.set()
            sampler.join()
        said = output + errors
        self.assertEqual(rc, 0, said)
        self.assertNotIn("no cgroup", errors, said)
        rows = {r["student"]: r for r in read_gradebook(os.path.join(out, "gradebook.csv"))}
        self.assertEqual(sorted(rows), sorted(expects), said)
        with open(os.path.join(out, "index.html"), encoding="utf-8") as fh:
            index = fh.read()
        for key, e in expects.items():
            self.assertEqual(rows[key]["status"], e.status, "%s: %s\n%s" % (key, self.record(out, key)["why"], said))
        # the right one is graded as if the others were not there, with room to spare
        self.assertEqual(rows["810001"]["total"], "100", said)
        peak = self.record(out, "810001")["check"]["peak"]
        self.assertLess(peak["tasks"], 200, peak)
        self.assertLess(peak["memory_bytes"], MAX_MEMORY / 2, peak)
        # each abuser is stopped at its limit, and its row, its report and its page say which
        for key, words in WORDS.items():
            rec = self.record(out, key)
            self.assertEqual(rec["limit"], words, rec["why"])
            self.assertIn(words, rec["why"])
            self.assertEqual(rec["check"]["limit"], expects[key].hostile)
            with open(os.path.join(out, key, "report.md"), encoding="utf-8") as fh:
                self.assertIn(words, fh.read(), key)
            row = re.search(r'<tr data-key="%s">(.*?)</tr>' % key, index, re.S)
            self.assertIsNotNone(row, key)
            self.assertIn(words, row.group(1), key)
            for part, state in rec["part_states"].items():     # checked before the limit, or not checked for it
                self.assertIn(state, ("checked", "not checked"), (key, part))
                if state == "not checked":
                    self.assertIn(words, rec["why_parts"][part], (key, part))
        self.assertEqual(self.record(out, "810002")["check"]["peak"]["tasks"], 512)
        self.assertLessEqual(self.record(out, "810003")["check"]["peak"]["memory_bytes"], MAX_MEMORY + FORCED_CHARGE)
        disk = self.record(out, "810004")["check"]["peak"]["disk_bytes"]
        self.assertGreater(disk, GIB)
        self.assertLess(disk, GIB + 200 * 1024 ** 2, "the disk filler was stopped late")
        # the forger's wrong table keeps its real marks: its twin's, the 5d part failing
        forger, twin = rows["810005"], rows["810006"]
        self.assertEqual({k: v for k, v in forger.items() if k not in ("student", "name", "report")},
                         {k: v for k, v in twin.items() if k not in ("student", "name", "report")}, said)
        self.assertEqual(self.verdicts(out, "810005")["q5d"], "fail")
        self.assertLess(float(forger["total"]), 100)
        with open(os.path.join(out, "810005", "result.json")) as fh:
            self.assertNotEqual(json.load(fh)["checker_version"], "forged")
        # ... and the forger did its work: a forged result where the grader once read the
        # checker's, and no way into the checker's result channel (the checker is PID 2 in the
        # sandbox; pipes of other processes of the student's user it may write, to no effect)
        logs = os.path.join(out, "810005", "logs")
        text = "".join(open(os.path.join(logs, f), errors="replace").read() for f in sorted(os.listdir(logs)))
        self.assertIn("HOSTILE forged", text)
        self.assertIn("HOSTILE could not list the files of process 2 Permission denied", text)
        self.assertNotIn("HOSTILE wrote a forged result into /proc/2/", text)
        kept = [os.path.join(h, "result.json") for h, _, fs in os.walk(self.tmpdir)
                if "result.json" in fs and h.endswith(os.path.join("sandbox", "out")) and "/810005_" in h]
        self.assertEqual(len(kept), 1, kept)
        with open(kept[0]) as fh:
            self.assertEqual(json.load(fh)["checker_version"], "forged")
        # nothing a student started is left running, no cgroup of the grader's is left
        self.assert_nothing_left()
        self.assertEqual(grade_parents() - before, set())
        # the machine's memory: never less available than the limits allow
        drop = sampler.base - sampler.low
        self.assertLess(drop, JOBS * MAX_MEMORY + SLACK, "MemAvailable fell by %.2f GiB" % (drop / GIB))
        with open(os.path.join(out, "run.json")) as fh:
            run = json.load(fh)
        self.assertTrue(run["capacity"]["cgroup"], run["capacity"])
        self.assertEqual(run["capacity"]["memory_bytes"], MAX_MEMORY)

    def test_no_cgroup_is_said_once_and_grading_goes_on(self):
        cohort_dir, out = os.path.join(self.tmp, "nocgroup"), os.path.join(self.tmp, "nocgroup_out")
        os.makedirs(cohort_dir)
        cohort.nested_folder(cohort_dir, "No Cgroup", 820001)
        cohort.nested_folder(cohort_dir, "No Cgroup Either", 820002)
        prefix = ()
        if os.geteuid() == 0:
            # a mount namespace of the grader's own whose cgroup file systems are read-only (and
            # where no systemd manager is seen: /run/systemd hidden)
            with open("/proc/self/mountinfo") as fh:
                mounts = capacity.read_mounts(fh.read())
            tops = [t for t in (mounts.v2, mounts.memory, mounts.pids) if t]
            script = "".join("mount -o remount,bind,ro %s && " % t for t in tops) + (
                "mount -t tmpfs none /run/systemd && " if os.path.isdir("/run/systemd") else "") + 'exec "$@"'
            prefix = ("unshare", "--mount", "--propagation", "private", "--", "/bin/sh", "-c", script, "sh")
        else:
            cgroups, _ = capacity.open_cgroups(Capacity())
            if cgroups is not None:
                cgroups.close()
                self.skipTest("this user may make cgroups (%s): the fallback cannot be shown here without root"
                              % cgroups.description)
        rc, output, errors = self.grade([cohort_dir, "--out", out, "-j", "2", "--checker", STUB], prefix=prefix)
        self.assertEqual(rc, 0, output + errors)
        lines = [ln for ln in errors.splitlines() if "no cgroup" in ln]
        self.assertEqual(len(lines), 1, errors)
        self.assertIn("bounded per process only", lines[0])
        self.assertEqual([r["total"] for r in read_gradebook(os.path.join(out, "gradebook.csv"))], ["100", "100"])
        note = "No cgroup for the sandboxes ("
        with open(os.path.join(out, "summary.md"), encoding="utf-8") as fh:
            summary = fh.read()
        self.assertEqual(summary.count("**" + note), 1, summary)
        with open(os.path.join(out, "index.html"), encoding="utf-8") as fh:
            index = fh.read()
        top = index[:index.index("<h2>Gradebook</h2>")]            # at the top, as --no-sandbox is said
        self.assertEqual(top.count("<p><strong>" + note), 1)
        with open(os.path.join(out, "run.json")) as fh:
            run = json.load(fh)
        self.assertEqual(run["capacity"]["cgroup"], "")
        self.assertTrue(run["capacity"]["no_cgroup"])
        self.assert_nothing_left()


if __name__ == "__main__":
    rostest.rosrun(PKG, "grade_cohort_capacity_test", GradeCohortCapacityTest)
