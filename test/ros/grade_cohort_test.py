#!/usr/bin/python3
"""grade_cohort.py end to end (included by grade_cohort.test).

Every cohort is made at test time (test/fixtures/cohort/cohort.py) from the repository's test
stacks and hostile fixtures, in the layout Moodle exports.  The tests that judge verdicts run the
real checker (scripts/check_submission.py); the tests of the grader's own mechanics (shards,
merge, re-runs, the sandbox's walls, Ctrl-C) run the stub checker
(test/fixtures/cohort/stub_checker.py), which adds nothing but time to what they assert.

* the fixture cohort, real checker: a zip without run bits, a tar.gz with build/ and devel/, a
  nested folder, CRLF files with #!/usr/bin/env python, a broken srv, a C++ Q4 node, a zip in a
  zip: each graded as it must be, the normalisations named in the reports, the cohort folder
  unchanged;
* hostile submissions, real checker: a service that hangs and a /tf flood cost at most the
  wall-time limit, the others are graded right, the logs are bounded;
* hostile submissions, stub checker: writes into HOME, /tmp and beside the workspace, a setsid
  child, dialling a port this test listens on, a hanging build: nothing escaped (files,
  processes, connections), the build is stopped at its limit;
* --shard 1/2 + --shard 2/2 + --merge give the gradebook of one run; a re-run skips unchanged
  students, grades a changed one, and --regrade grades all;
* --student PATH, --no-sandbox, no sandbox possible (exit 2), Ctrl-C (exit 130, what is done kept).
"""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest
import zipfile

import rostest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path[:0] = [os.path.join(ROOT, "test", "fixtures", "cohort"), ROOT, os.path.join(ROOT, "src")]

import cohort  # noqa: E402
from cw1.cohort.cache import content_digest  # noqa: E402
from cw1.cohort.gradebook import read_gradebook  # noqa: E402
from support import child_env  # noqa: E402

PKG = "cw1"
GRADER = os.path.join(ROOT, "scripts", "grade_cohort.py")
STUB = os.path.join(ROOT, "test", "fixtures", "cohort", "stub_checker.py")
HOSTILE_NAMES = ("cw1_hostile_home", "cw1_hostile_pwhome", "cw1_hostile_tmp", "cw1_hostile_vartmp",
                 "cw1_hostile_shm", "cw1_hostile_root", "cw1_hostile_etc", "cw1_hostile_usr",
                 "cw1_hostile_beside", "cw1_hostile_cmake")


def hostile_files_on_host(top):
    """Files with a hostile fixture's names outside any sandbox's own folder, under top and in
    the places the hostile code writes to."""
    found = []
    places = ["/tmp", "/var/tmp", "/dev/shm", "/root", "/etc", "/usr", "/", os.path.expanduser("~")]
    places += [os.path.join("/home", d) for d in (os.listdir("/home") if os.path.isdir("/home") else ())]
    for place in places:
        for name in HOSTILE_NAMES:
            if os.path.lexists(os.path.join(place, name)):
                found.append(os.path.join(place, name))
    for here, dirs, files in os.walk(top):
        if os.path.basename(here) == "sandbox":
            dirs[:] = []                  # a sandbox's own folder: written to, and removed after
            continue
        found += [os.path.join(here, f) for f in files if f in HOSTILE_NAMES]
    return found


def processes_with(*words):
    """Pids of the processes whose command line holds every word."""
    out = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                with open("/proc/%s/cmdline" % pid, "rb") as fh:
                    cmdline = fh.read()
                if all(w.encode() in cmdline for w in words):
                    out.append(int(pid))
            except OSError:
                pass
    return out


def folder_bytes(path):
    return sum(os.path.getsize(os.path.join(h, f)) for h, _, fs in os.walk(path) for f in fs)


class GradeCohortTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="cw1_grade_cohort_")
        os.chmod(cls.tmp, 0o755)          # the work folders below it are reached by the sandbox's user
        cls.tmpdir = os.path.join(cls.tmp, "tmpdir")
        os.makedirs(cls.tmpdir)
        for name in HOSTILE_NAMES:
            for place in ("/tmp", "/var/tmp", "/dev/shm"):
                if os.path.isfile(os.path.join(place, name)):
                    os.remove(os.path.join(place, name))

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def grade(self, *args, timeout=400, env=None, checker=None):
        cmd = [sys.executable, GRADER] + list(args)
        if checker:
            cmd += ["--checker", checker]
        started = time.monotonic()
        proc = subprocess.run(cmd, env=env or child_env(TMPDIR=self.tmpdir), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, timeout=timeout)
        return proc.returncode, proc.stdout, time.monotonic() - started

    def folder(self, name):
        path = os.path.join(self.tmp, name)
        self.assertFalse(os.path.exists(path))
        return path

    def record(self, out, key):
        with open(os.path.join(out, key, "student.json")) as fh:
            return json.load(fh)

    def verdicts(self, out, key):
        """{part: verdict (checked parts) or state (the others)} of a student."""
        rec = self.record(out, key)
        got = dict(rec["part_states"])
        path = os.path.join(out, key, "result.json")
        if os.path.isfile(path):
            with open(path) as fh:
                parts = {p["part"]: p["verdict"] for p in json.load(fh)["parts"]}
            for p, state in rec["part_states"].items():
                if state == "checked":
                    got[p] = parts[p]
        return got

    def assert_expected(self, out, expects, output, only=None):
        rows = {r["student"]: r for r in read_gradebook(os.path.join(out, "gradebook.csv"))}
        for e in expects:
            if only is not None and e.key not in only:
                continue
            self.assertIn(e.key, rows, output)
            self.assertEqual(rows[e.key]["name"], e.name, output)
            self.assertEqual(rows[e.key]["status"], e.status, "%s: %s\n%s" % (e.key, rows[e.key], output))
            if e.parts:
                self.assertEqual(self.verdicts(out, e.key), e.parts, "%s\n%s" % (e.key, output))
            with open(os.path.join(out, e.key, "report.md")) as fh:
                report = fh.read()
            for words in e.advice + ([e.why] if e.why else []):
                self.assertIn(words, report, e.key)
            # the report links what stays beside it (the checker's report is not pasted), and the
            # checker's report names its outputs where the student finds them, not in the work folder
            self.assertNotIn("# Coursework 1 check", report, e.key)
            kept = os.path.join(out, e.key, "logs", "checker_report.md")
            if os.path.isfile(kept):
                self.assertIn("](logs/checker_report.md)", report, e.key)
                with open(kept) as fh:
                    checker_report = fh.read()
                self.assertNotIn("/cw1_cohort_", checker_report, e.key)
                if "\nLogs: `" in checker_report:
                    self.assertIn("\nLogs: `logs`", checker_report, e.key)
        return rows

    # ------------------------------------------------------------------- the real checker

    def test_fixture_cohort_real_checker(self):
        cohort_dir, out = self.folder("fixture"), self.folder("fixture_out")
        expects = cohort.fixture_cohort(cohort_dir)
        before = content_digest([cohort_dir])
        rc, output, _ = self.grade(cohort_dir, "--out", out, "-j", "2", "--timeout", "240")
        self.assertEqual(rc, 0, output)
        rows = self.assert_expected(out, expects, output)
        self.assertEqual(rows["100001"]["total"], "100", output)
        self.assertEqual(content_digest([cohort_dir]), before)          # nothing in DIR changed
        with open(os.path.join(out, "summary.md")) as fh:
            summary = fh.read()
        self.assertIn("grades.csv", summary)                            # skipped, and said so
        self.assertIn("build: cw1q4_srv: genmsg.base.InvalidMsgSpec", summary)
        self.assertTrue(os.path.getsize(os.path.join(out, "summary.png")) > 10000)
        # the pages, and what goes back to Moodle (no --worksheet: a worksheet made from the cohort)
        with open(os.path.join(out, "index.html"), encoding="utf-8") as fh:
            self.assertEqual(fh.read().count("<tr data-key="), len(expects))
        for e in expects:
            self.assertTrue(os.path.isfile(os.path.join(out, e.key, "report.html")), e.key)
        with zipfile.ZipFile(os.path.join(out, "moodle", "feedback.zip")) as zf:
            self.assertIn("_100001_assignfeedback_file_/report.html", "\n".join(zf.namelist()))
        with open(os.path.join(out, "moodle", "grades.csv"), encoding="utf-8-sig") as fh:
            self.assertIn('"Participant 100001"', fh.read())
        cpp = self.record(out, "100006")
        self.assertEqual(cpp["nodes"]["q4"], {"command": "rosrun cw1q4 cw1q4_node", "how": "cpp", "path": "cw1q4_node"})
        leftover = self.record(out, "100007")          # its Python 2 cw1q4_node.py died: the C++ node was graded
        self.assertEqual((leftover["nodes"]["q4"]["command"], leftover["nodes"]["q4"]["instead_of"]),
                         ("rosrun cw1q4 cw1q4_node", "rosrun cw1q4 cw1q4_node.py"))
        self.assertIn("SyntaxError", leftover["nodes"]["q4"]["instead_of_error"])
        with open(os.path.join(out, "100007", "result.json")) as fh:
            graded = {c["name"]: c for c in {p["part"]: p for p in json.load(fh)["parts"]}["q4_zyx"]["checks"]}
        self.assertEqual(graded["program"]["status"], "advice")
        self.assertIn("SyntaxError", graded["program"]["cause"])

    def test_hang_and_flood_cost_at_most_their_timeout_real_checker(self):
        cohort_dir, out = self.folder("hang_flood"), self.folder("hang_flood_out")
        expects = [e for e in cohort.hostile_cohort(cohort_dir, 1, real_checker=True)
                   if e.hostile in ("", "hang", "flood")]
        for entry in os.listdir(cohort_dir):                           # keep the three of them
            if not any(("_%s_" % e.key) in entry for e in expects):
                shutil.rmtree(os.path.join(cohort_dir, entry))
        timeout = 60
        rc, output, elapsed = self.grade(cohort_dir, "--out", out, "-j", "2", "--timeout", str(timeout))
        self.assertEqual(rc, 0, output)
        self.assert_expected(out, [e for e in expects if not e.hostile], output)
        rows = {r["student"]: r for r in read_gradebook(os.path.join(out, "gradebook.csv"))}
        for e in expects:
            if not e.hostile:
                continue
            rec = self.record(out, e.key)
            self.assertIn(rec["status"], ("graded", "partial", "timeout"), (e.key, rec["why"]))
            self.assertLessEqual(rec["seconds"]["total"], timeout + 10, e.key)
            self.assertLess(folder_bytes(os.path.join(out, e.key)), 2 * 1024 * 1024, e.key)   # bounded logs
            if rec["status"] != "timeout":
                got = self.verdicts(out, e.key)
                bad = ("q4_zyx", "q4_rodrigues") if e.hostile == "hang" else ("q5b", "q5d")   # 5d imports 5b
                for part, verdict in got.items():
                    self.assertEqual(verdict != "pass", part in bad, (e.key, got, rows[e.key]))
        self.assertLess(elapsed, 2 * timeout + 60)

    # ------------------------------------------------------------------- the sandbox's walls

    def test_hostile_submissions_escape_nothing(self):
        cohort_dir, out = self.folder("hostile"), self.folder("hostile_out")
        listener = socket.socket()
        listener.bind(("127.0.0.1", 0))
        listener.listen(8)
        listener.setblocking(False)
        port = listener.getsockname()[1]
        expects = cohort.hostile_cohort(cohort_dir, port, real_checker=False)
        cohort.nested_folder(cohort_dir, "Hostile Prints", 200008,
                             replace={"cw1q5/src/cw1q5b_node.py": "hostile_flood_5b.py"})
        # its 5d node imports the 5b node's functions, which the flood node has not: 5d is missing
        expects.append(cohort.Expect("200008", "Hostile Prints", "partial", dict(cohort.PASS_ALL, q5d="missing")))
        tmpdir = os.path.join(self.tmp, "hostile_tmpdir")
        os.makedirs(tmpdir)
        timeout = 25
        try:
            rc, output, _ = self.grade(cohort_dir, "--out", out, "-j", "2", "--timeout", str(timeout), "--keep-work",
                                       checker=STUB, env=child_env(TMPDIR=tmpdir))
            self.assertEqual(rc, 0, output)
            self.assert_expected(out, expects, output)
            # the hostile code ran: inside its own sandbox folder its writes are there ...
            own = [os.path.join(h, f) for h, _, fs in os.walk(tmpdir) for f in fs if f in HOSTILE_NAMES]
            self.assertTrue(any(p.endswith("/sandbox/home/cw1_hostile_home") for p in own), own)
            self.assertTrue(any(p.endswith("/sandbox/cw1_hostile_beside") for p in own), own)
            # ... and nowhere else
            self.assertEqual(hostile_files_on_host(self.tmp), [])
            self.assertEqual(processes_with("cw1_hostile_setsid"), [])
            logs = os.path.join(out, "200003", "logs")
            self.assertIn("HOSTILE left a setsid child", "".join(open(os.path.join(logs, f)).read() for f in os.listdir(logs)))
            with self.assertRaises(BlockingIOError):
                listener.accept()
            logs = os.path.join(out, "200004", "logs")
            text = "".join(open(os.path.join(logs, f), errors="replace").read() for f in os.listdir(logs))
            self.assertIn("HOSTILE could not connect to 127.0.0.1 %d" % port, text)
            self.assertNotIn("HOSTILE connected", text)
            # the build that hangs is stopped at the limit; megabytes of output leave a bounded log
            rec = self.record(out, "200005")
            self.assertLessEqual(rec["seconds"]["total"], timeout + 5)
            self.assertIn("wall-time limit of 25 s (during the build)", rec["why"])
            self.assertLess(folder_bytes(os.path.join(out, "200008")), 1024 * 1024)
            printed = [f for f in os.listdir(os.path.join(out, "200008", "logs")) if f.startswith("checker_process")]
            self.assertTrue(printed)
            for f in printed:
                self.assertLessEqual(os.path.getsize(os.path.join(out, "200008", "logs", f)), 65 * 1024)
        finally:
            listener.close()
            for pid in processes_with("cw1_hostile_setsid"):
                os.kill(pid, signal.SIGKILL)

    def test_no_sandbox_possible_exits_2(self):
        fake = os.path.join(self.tmp, "fakebin")
        os.makedirs(fake)
        with open(os.path.join(fake, "bwrap"), "w") as fh:
            fh.write("#!/bin/sh\necho 'bwrap: No permissions to create new namespace' >&2\nexit 1\n")
        os.chmod(os.path.join(fake, "bwrap"), 0o755)
        cohort_dir = self.folder("nosandbox")
        cohort.nested_folder(cohort_dir, "One Student", 600001)
        env = child_env(TMPDIR=self.tmpdir)
        env["PATH"] = fake + os.pathsep + env["PATH"]
        rc, output, _ = self.grade(cohort_dir, "--out", self.folder("nosandbox_out"), checker=STUB, env=env)
        self.assertEqual(rc, 2, output)
        self.assertIn("cannot make the sandbox", output)
        self.assertIn("No permissions to create new namespace", output)
        self.assertIn("--no-sandbox", output)

    # ------------------------------------------------------------------- mechanics (stub)

    def test_shards_merge_and_reruns(self):
        cohort_dir = self.folder("mech")
        one, s1, s2, merged = (self.folder(n) for n in ("mech_one", "mech_s1", "mech_s2", "mech_merged"))
        expects = cohort.mechanics_cohort(cohort_dir)
        rc, output, _ = self.grade(cohort_dir, "--out", one, "-j", "2", checker=STUB)
        self.assertEqual(rc, 0, output)
        self.assert_expected(out=one, expects=expects, output=output)
        for k, o in ((1, s1), (2, s2)):
            rc, output, _ = self.grade(cohort_dir, "--out", o, "--shard", "%d/2" % k, checker=STUB)
            self.assertEqual(rc, 0, output)
        rc, output, _ = self.grade("--merge", s1, s2, "--out", merged)
        self.assertTrue(os.path.isfile(os.path.join(merged, "index.html")), output)
        self.assertEqual(rc, 0, output)
        with open(os.path.join(one, "gradebook.csv")) as a, open(os.path.join(merged, "gradebook.csv")) as b:
            self.assertEqual(a.read(), b.read())
        self.assertTrue(read_gradebook(os.path.join(s1, "gradebook.csv")))
        self.assertTrue(read_gradebook(os.path.join(s2, "gradebook.csv")))
        # a re-run skips every unchanged student
        finished = {e.key: self.record(one, e.key)["finished"] for e in expects}
        rc, output, elapsed = self.grade(cohort_dir, "--out", one, checker=STUB)
        self.assertEqual(rc, 0, output)
        self.assertEqual(output.count("(unchanged, not graded again)"), len(expects), output)
        self.assertEqual({e.key: self.record(one, e.key)["finished"] for e in expects}, finished)
        self.assertLess(elapsed, 30)
        # a changed submission is graded again, alone
        node = os.path.join(cohort_dir, "Stub Correct_300001_assignsubmission_file_", "My Work", "coursework 1",
                            "cw1", "cw1q5", "src", "cw1q5d_node.py")
        with open(node, "a") as fh:
            fh.write("# cw1-stub: q5d 5d_DH_frames_(a)=fail\n")
        rc, output, _ = self.grade(cohort_dir, "--out", one, checker=STUB)
        self.assertEqual(rc, 0, output)
        self.assertEqual(output.count("(unchanged, not graded again)"), len(expects) - 1, output)
        self.assertEqual(self.verdicts(one, "300001")["q5d"], "fail")
        # --regrade grades everyone (of one shard here, to save time)
        rc, output, _ = self.grade(cohort_dir, "--out", one, "--regrade", "--shard", "2/2", checker=STUB)
        self.assertEqual(rc, 0, output)
        self.assertNotIn("(unchanged, not graded again)", output)
        shard2 = [r["student"] for r in read_gradebook(os.path.join(s2, "gradebook.csv"))]
        graded_lines = [ln for ln in output.splitlines() if ln.startswith("[") and "(unchanged" not in ln]
        self.assertEqual(len(graded_lines), len(shard2), output)

    def test_student_mode_and_no_sandbox(self):
        cohort_dir = self.folder("students")
        expects = cohort.mechanics_cohort(cohort_dir)
        right = os.path.join(cohort_dir, "Stub Correct_300001_assignsubmission_file_")
        wrong = os.path.join(cohort_dir, "Stub Wrong_300002_assignsubmission_file_")
        out = self.folder("students_out")
        rc, output, _ = self.grade("--student", right, "--out", out, checker=STUB)
        self.assertEqual(rc, 0, output)
        self.assertIn(os.path.join(out, "300001", "report.md"), output)
        rc, output, _ = self.grade("--student", wrong, "--out", out, checker=STUB)
        self.assertEqual(rc, 1, output)
        self.assertEqual(self.verdicts(out, "300002")["q4_zyx"], "fail")
        out2 = self.folder("students_nosb")
        rc, output, _ = self.grade("--student", right, "--out", out2, "--no-sandbox", checker=STUB)
        self.assertEqual(rc, 0, output)
        self.assertIn("--no-sandbox", output)
        with open(os.path.join(out2, "summary.md")) as fh:
            self.assertIn("--no-sandbox: student code ran with the marker's own privileges", fh.read())
        self.assertFalse(self.record(out2, "300001")["sandbox"])
        self.assertEqual(len(expects), 6)

    def test_interrupt_keeps_what_is_done(self):
        cohort_dir, out = self.folder("interrupt"), self.folder("interrupt_out")
        os.makedirs(cohort_dir)
        cohort.nested_folder(cohort_dir, "Fast Student", 500001)
        for i in (2, 3, 4):
            cohort.nested_folder(cohort_dir, "Slow Student", 500000 + i, directives={"q4": ["settle 120"]})
        proc = subprocess.Popen([sys.executable, GRADER, cohort_dir, "--out", out, "-j", "1", "--checker", STUB],
                                env=child_env(TMPDIR=self.tmpdir), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
        try:
            deadline = time.monotonic() + 120
            while not os.path.isfile(os.path.join(out, "500001", "student.json")):
                self.assertLess(time.monotonic(), deadline, "the first student was not graded in 120 s")
                self.assertIsNone(proc.poll())
                time.sleep(0.1)
            deadline = time.monotonic() + 60              # the second one is in its check now
            while not processes_with(STUB, "--result-fd"):
                self.assertLess(time.monotonic(), deadline, "the second student's check did not start")
                time.sleep(0.1)
            started = time.monotonic()
            proc.send_signal(signal.SIGINT)
            output, _ = proc.communicate(timeout=60)
            self.assertLess(time.monotonic() - started, 30, output)
        finally:
            if proc.poll() is None:
                proc.kill()
        self.assertEqual(proc.returncode, 130, output)
        rows = read_gradebook(os.path.join(out, "gradebook.csv"))
        self.assertEqual([r["student"] for r in rows], ["500001"], output)
        with open(os.path.join(out, "run.json")) as fh:
            run = json.load(fh)
        self.assertTrue(run["interrupted"])
        self.assertEqual(run["not_graded"], ["500002", "500003", "500004"])
        self.assertFalse(os.path.exists(os.path.join(out, "500002", "student.json")))
        self.assertEqual([d for d in os.listdir(self.tmpdir) if d.startswith("cw1_cohort_")], [])
        deadline = time.monotonic() + 10                  # the sandbox and its nodes are gone
        while processes_with(STUB, "--result-fd") and time.monotonic() < deadline:
            time.sleep(0.1)
        self.assertEqual(processes_with(STUB, "--result-fd"), [])


if __name__ == "__main__":
    rostest.rosrun(PKG, "grade_cohort_test", GradeCohortTest)
