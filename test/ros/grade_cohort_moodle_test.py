#!/usr/bin/python3
"""grade_cohort.py and Moodle, end to end (included by grade_cohort_moodle.test).

* Moodle's "Download all submissions" zip given as it comes, in both of its layouts (a folder
  per submission; flat files when "Download submissions in folders" is off): the same gradebook
  as the cohort folder it unzips to (the stub checker: the grader's intake, not the checks);
* the real checker on two submissions, with a grading worksheet in the layout Moodle writes
  (``Maximum Grade``, a Group column, Online text): a Q5b node that raises in every callback (the
  template's assert on the tuple ``msg.position[:5]``) has the exception and its line in its
  report, its page, its gradebook row and its Feedback comments; a valid 5b table with a theta1
  offset earns all of Q5b's marks; a 5d frame 5 at arm_link_5 loses level (b)'s marks with its
  cause said in the part's summary, as the row's cause and in the Feedback comments.
"""
import csv
import io
import os
import shutil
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
from cw1.cohort.gradebook import read_gradebook  # noqa: E402
from support import child_env  # noqa: E402

PKG = "cw1"
GRADER = os.path.join(ROOT, "scripts", "grade_cohort.py")
STUB = os.path.join(ROOT, "test", "fixtures", "cohort", "stub_checker.py")
#: The causes the real checker gives, as a student must read them.
RAISES = ("AssertionError (cw1q5b_node.py line 74", "msg.position[:5] is a tuple")
LINK5 = "frame 5 at arm_link_5 (d5 = 0.130 m); on the joint positions it is at arm_link_ee (d5 = 0.185 m)"


def php_field(value):
    """A field as PHP's fputcsv writes it (Moodle's worksheet)."""
    return '"%s"' % value.replace('"', '""') if any(ch in value for ch in ',"\\ \t\r\n') else value


def worksheet(rows):
    """A grading worksheet as Moodle 4 writes it in English, with groups and online text."""
    header = ["Identifier", "Full name", "Email address", "Status", "Group", "Grade", "Maximum Grade",
              "Grade can be changed", "Last modified (submission)", "Online text", "Last modified (grade)",
              "Feedback comments"]
    lines = [",".join(php_field(h) for h in header)]
    for pid, name in rows:
        cells = ["Participant %d" % pid, name, "%d@example.ac.uk" % pid, "Submitted for grading", "Lab B", "",
                 "40.00", "Yes", "Monday, 2 December 2025, 10:15 AM", "<p>see the zip,\nplease</p>", "-", ""]
        lines.append(",".join(php_field(c) for c in cells))
    return ("\ufeff" + "\n".join(lines) + "\n").encode("utf-8")


def importer_rows(data):
    """{Identifier: {column: value}} as Moodle's csv_import_reader reads the worksheet."""
    text = data.decode("utf-8").lstrip("\ufeff").replace("\r\n", "\n")
    records = list(csv.reader(io.StringIO(text, newline="")))
    return {r[0]: dict(zip(records[0], r)) for r in records[1:]}


def zip_download(cohort_dir, path, flat):
    """Moodle's download zip of a cohort folder: each entry a folder of the zip, or (flat) each
    submission one file at the top, <entry>_<file>, a submission of loose files zipped first (as
    a student uploads it: the flat layout keeps no folders)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for entry in sorted(os.listdir(cohort_dir)):
            folder = os.path.join(cohort_dir, entry)
            if not os.path.isdir(folder):
                zf.write(folder, entry)
                continue
            files = []
            for here, dirs, names in os.walk(folder):
                dirs.sort()
                files += [os.path.join(here, n) for n in sorted(names)]
            if not flat:
                for f in files:
                    zf.write(f, "%s/%s" % (entry, os.path.relpath(f, folder)))
            elif len(files) == 1 and files[0].endswith((".zip", ".tar.gz")):
                zf.write(files[0], entry.rstrip("_") + "_" + os.path.basename(files[0]))
            else:
                inner = io.BytesIO()
                with zipfile.ZipFile(inner, "w", zipfile.ZIP_DEFLATED) as z2:
                    for f in files:
                        z2.write(f, os.path.relpath(f, folder))
                zf.writestr(entry.rstrip("_") + "_cw1.zip", inner.getvalue())


class GradeCohortMoodleTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="cw1_grade_moodle_")
        os.chmod(cls.tmp, 0o755)          # the work folders below it are reached by the sandbox's user
        cls.tmpdir = os.path.join(cls.tmp, "tmpdir")
        os.makedirs(cls.tmpdir)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def grade(self, *args, checker=None, timeout=400):
        cmd = [sys.executable, GRADER] + list(args) + (["--checker", checker] if checker else [])
        started = time.monotonic()
        proc = subprocess.run(cmd, env=child_env(TMPDIR=self.tmpdir), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, timeout=timeout)
        return proc.returncode, proc.stdout, time.monotonic() - started

    def read(self, *parts):
        with open(os.path.join(*parts), encoding="utf-8") as fh:
            return fh.read()

    def test_download_zip_in_both_layouts_gives_the_folders_gradebook(self):
        cohort_dir = os.path.join(self.tmp, "mech")
        os.makedirs(cohort_dir)
        cohort.nested_folder(cohort_dir, "Stub Correct", 300001)
        cohort.zip_windows(cohort_dir, "Stub Wrong", 300002, directives={"q4": ["q4_zyx random=fail"]})
        cohort.tar_gz(cohort_dir, "Stub Missing", 300004, directives={"q5d": ["q5d missing"]})
        books = {}
        for label in ("folder", "zip", "flat zip"):
            source = cohort_dir
            if label != "folder":
                source = os.path.join(self.tmp, "submissions_%s.zip" % label.replace(" ", "_"))
                zip_download(cohort_dir, source, flat=label == "flat zip")
            out = os.path.join(self.tmp, "mech_out_" + label.replace(" ", "_"))
            rc, output, _ = self.grade(source, "--out", out, "-j", "2", checker=STUB)
            self.assertEqual(rc, 0, output)
            books[label] = self.read(out, "gradebook.csv")
            rows = {r["student"]: r for r in read_gradebook(os.path.join(out, "gradebook.csv"))}
            self.assertEqual(sorted(rows), ["300001", "300002", "300004"], output)
            self.assertEqual(rows["300004"]["status"], "partial", output)
            self.assertEqual(rows["300001"]["total"], "100", output)
            with zipfile.ZipFile(os.path.join(out, "moodle", "feedback.zip")) as zf:
                self.assertEqual(len(zf.namelist()), 3, output)
        self.assertEqual(books["zip"], books["folder"])
        self.assertEqual(books["flat zip"], books["folder"])

    def test_causes_reach_the_student_real_checker(self):
        cohort_dir = os.path.join(self.tmp, "causes")
        os.makedirs(cohort_dir)
        cohort.nested_folder(cohort_dir, "Margaret Hamilton", 100008, q5b="raises")
        cohort.nested_folder(cohort_dir, "Katherine Johnson", 100009, q5b="theta1", q5d="link5")
        sheet = os.path.join(self.tmp, "worksheet.csv")
        original = worksheet([(100008, "Margaret Hamilton"), (100009, "Katherine Johnson")])
        with open(sheet, "wb") as fh:
            fh.write(original)
        out = os.path.join(self.tmp, "causes_out")
        rc, output, _ = self.grade(cohort_dir, "--out", out, "-j", "2", "--timeout", "240", "--worksheet", sheet)
        self.assertEqual(rc, 0, output)
        rows = {r["student"]: r for r in read_gradebook(os.path.join(out, "gradebook.csv"))}
        with open(os.path.join(out, "moodle", "grades.csv"), "rb") as fh:
            graded = importer_rows(fh.read())
        index = self.read(out, "index.html")

        def row_of(key):
            at = index.index('<tr data-key="%s">' % key)
            return index[at:index.index("</tr>", at)]

        # the node that raises in every callback: missing, and why, everywhere the student looks
        self.assertEqual((rows["100008"]["status"], rows["100008"]["q5b"]), ("partial", "0"), output)
        report, page = self.read(out, "100008", "report.md"), self.read(out, "100008", "report.html")
        comment = graded["Participant 100008"]["Feedback comments"]
        for where, text in (("report.md", report), ("report.html", page), ("index.html row", row_of("100008")),
                            ("Feedback comments", comment)):
            for words in RAISES:
                self.assertIn(words, text, "%s of 100008" % where)
            self.assertNotIn("not found by the checker", text.replace("Not found by the checker: the part", ""),
                             where)
        # a valid table with a theta1 offset: every mark of Q5b; frame 5 at arm_link_5: 22 of 25, and why
        self.assertEqual((rows["100009"]["q5b"], rows["100009"]["q5d"], rows["100009"]["total"]), ("25", "22", "97"),
                         output)
        report = self.read(out, "100009", "report.md")
        q5d = report[report.index("## Q5d: pass, 22 of 25 marks"):]
        summary = q5d[:q5d.index("Your DH table")]              # the bullets a student reads first
        self.assertIn("- %s — 5d joint positions (b)" % LINK5, summary)
        if "Advice (not counted as failures)" in summary:          # the advice that costs nothing, apart
            self.assertNotIn(LINK5, summary[summary.index("Advice (not counted as failures)"):])
        self.assertIn(LINK5, row_of("100009"))
        self.assertIn("Q5d: 22 of 25: " + LINK5, graded["Participant 100009"]["Feedback comments"])
        self.assertIn("<li>Q5b: 25 of 25</li>", graded["Participant 100009"]["Feedback comments"])
        self.assertEqual(graded["Participant 100009"]["Grade"], "38.80")            # 97 of 100, of 40
        # every byte of the worksheet but Grade and Feedback comments is Moodle's own
        mine = importer_rows(original)
        for ident, cells in graded.items():
            for column, value in cells.items():
                if column not in ("Grade", "Feedback comments"):
                    self.assertEqual(value, mine[ident][column], (ident, column))


if __name__ == "__main__":
    rostest.rosrun(PKG, "grade_cohort_moodle", GradeCohortMoodleTest)
