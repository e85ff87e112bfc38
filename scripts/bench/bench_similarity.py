#!/usr/bin/env python3
"""Benchmark of grade_cohort.py --similarity: generated cohorts of 30, 100 and 300 compared.

The cohorts are made by test/fixtures/similarity/similar_cohort.py (seeded): every submission
fills the course template's gaps with one of three ways of writing each, adds code of its own
(2 to 5 functions per node) and, for one in ten, a C++ Q4 node; one in twenty is a disguised
copy of an earlier one.  Each has a checker result whose 5b and 5d tables have 0 to 2 mistakes
from a pool of six.  For each size, in one process, one after the other:

* intake: every submission taken in again from the cohort folder and its code kept in
  OUT/<student>/sources/ (what --similarity adds to a grading run);
* the report: tokenising every submission (copydetect), the n (n - 1) / 2 comparisons of
  fingerprint sets, and the pages (the ranking and every listed pair side by side).

The cost grows as n tokenisations plus n (n - 1) / 2 set intersections: the table gives each
step's time and the time per submission and per pair.  --quick: 8 submissions, a smoke test.
Figures only, no pass or fail.
"""
import json
import os
import random
import resource
import shutil
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib as bl  # noqa: E402

sys.path.insert(0, str(bl.REPO / "test" / "fixtures" / "similarity"))
import similar_cohort  # noqa: E402

import copydetect  # noqa: E402,F401  (imported before any timing: it imports matplotlib)
from cw1.cohort import sources as sourcelib  # noqa: E402
from cw1.cohort.rubric import load_rubric  # noqa: E402
from cw1.cohort.similarity_report import write_report  # noqa: E402
from cw1.cohort.students import list_students  # noqa: E402

MISTAKES = [{"row": 2, "param": "d", "student": 0.155, "reference": 0.0, "words": "row 2: d is a"},
            {"row": 4, "param": "theta", "student": 0.0, "reference": 1.5708, "words": "row 4: no offset"},
            {"row": 1, "param": "alpha", "student": -1.5708, "reference": 1.5708, "words": "row 1: alpha negated"},
            {"row": 5, "param": "d", "student": 0.218, "reference": 0.183, "words": "row 5: the 5b gripper"},
            {"row": 3, "param": "a", "student": 0.155, "reference": 0.135, "words": "row 3: a of row 2"},
            {"row": 2, "param": "theta", "student": 0.0, "reference": 1.5708, "words": "row 2: no offset"}]


def result(rng, copied_from, results):
    if copied_from:
        return results[copied_from]
    parts = []
    for part in ("q5b", "q5d"):
        diffs = rng.sample(MISTAKES, rng.choice([0, 0, 1, 1, 2]))
        parts.append({"part": part, "verdict": "fail" if diffs else "pass", "names": [], "checks": [],
                      "table": {"student": [], "reference": [], "differences": diffs}})
    return {"schema": 1, "exit_status": 1, "parts": parts, "processes": [], "errors": []}


def run(n, tmp, template_code, packages):
    cohort = os.path.join(tmp, "cohort_%d" % n)
    out = os.path.join(tmp, "out_%d" % n)
    copied = similar_cohort.generated_cohort(cohort, n, seed=n)
    rng = random.Random(n)
    results = {}
    students, _ = list_students(cohort)
    for s in students:
        os.makedirs(os.path.join(out, s.key))
        results[s.key] = result(rng, copied[s.key], results)
        with open(os.path.join(out, s.key, "result.json"), "w") as fh:
            json.dump(results[s.key], fh)
    t0 = time.perf_counter()
    sourcelib.keep_all(out, students, packages)
    intake = time.perf_counter() - t0
    code_bytes = sum(os.path.getsize(os.path.join(here, f)) for s in students
                     for here, _, files in os.walk(os.path.join(out, s.key, "sources")) for f in files)
    t0 = time.perf_counter()
    said = write_report(out, {s.key: os.path.join(out, s.key) for s in students}, template_code, "template/")
    report = time.perf_counter() - t0
    def root(k):
        while copied[k]:
            k = copied[k]
        return k
    flagged = set(said["flagged_pairs"])
    keys = sorted(copied)
    copies = {(a, b) for i, a in enumerate(keys) for b in keys[i + 1:] if root(a) == root(b)}
    figures = {"students": n, "copies": len(copies), "copies_flagged": len(copies & flagged),
               "others_flagged": len(flagged - copies), "pairs": said["pairs"],
               "flagged": said["flagged"], "listed": said["listed"], "groups": said["groups"],
               "intake_s": intake, "report_s": report, "tokenise_s": said["steps"]["tokenise"],
               "compare_s": said["steps"]["compare"],
               "pages_s": report - said["steps"]["tokenise"] - said["steps"]["compare"],
               "code_kb_per_student": code_bytes / 1024.0 / n,
               "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
    shutil.rmtree(cohort, ignore_errors=True)
    shutil.rmtree(out, ignore_errors=True)
    return figures


def main():
    p = bl.parser(__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="30,100,300", help="cohort sizes (default %(default)s)")
    args = p.parse_args()
    info = bl.print_machine()
    sizes = [8] if args.quick else [int(x) for x in args.sizes.split(",")]
    packages = load_rubric().packages
    tmp = tempfile.mkdtemp(prefix="cw1_bench_similarity_")
    try:
        template = similar_cohort.write_template(os.path.join(tmp, "template"))
        template_code = sourcelib.take_in([template], packages)
        runs = []
        for n in sizes:
            runs.append(run(n, tmp, template_code, packages))
            print("%d students: %.1f s" % (n, runs[-1]["intake_s"] + runs[-1]["report_s"]), flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    main_table = bl.Table(
        "Part 9a - the similarity report of a generated cohort",
        ["students", "pairs", "intake (s)", "tokenise (s)", "compare (s)", "pages (s)", "total (s)",
         "flagged", "copies flagged", "others flagged", "listed", "peak memory (MB)"],
        note="One process, one core (the steps are serial). intake: every submission taken in again and its "
             "code kept (OUT/<student>/sources/); tokenise: copydetect's fingerprints of every submission, the "
             "template left out; compare: every pair's fingerprint sets intersected; pages: the ranking and the "
             "side-by-side page of every listed pair. Copies: the pairs of one submission and its disguised "
             "copies (and of two copies of one); copies flagged: how many of them were flagged; others flagged: "
             "flagged pairs that are not copies. Peak memory: the process's largest resident size so far.")
    for r in runs:
        main_table.add(r["students"], r["pairs"], "%.2f" % r["intake_s"], "%.2f" % r["tokenise_s"],
                       "%.2f" % r["compare_s"], "%.2f" % r["pages_s"], "%.1f" % (r["intake_s"] + r["report_s"]),
                       r["flagged"], "%d of %d" % (r["copies_flagged"], r["copies"]), r["others_flagged"], r["listed"],
                       "%.0f" % r["peak_rss_mb"])
    main_table.print()
    growth = bl.Table(
        "Part 9b - how the cost grows",
        ["students", "code per student (KB)", "intake per student (ms)", "tokenise per student (ms)",
         "compare per pair (us)"],
        note="Tokenising and intake grow with n (the code), the comparison with n (n - 1) / 2 pairs: per "
             "student and per pair the figures stay about flat as n grows.")
    for r in runs:
        growth.add(r["students"], "%.1f" % r["code_kb_per_student"], "%.1f" % (1e3 * r["intake_s"] / r["students"]),
                   "%.1f" % (1e3 * r["tokenise_s"] / r["students"]),
                   "%.1f" % (1e6 * r["compare_s"] / max(1, r["pairs"])))
    growth.print()
    bl.save_json("bench_similarity", {"machine": info, "quick": args.quick, "runs": runs,
                                      "tables": [main_table.as_dict(), growth.as_dict()]}, args.out_dir)


if __name__ == "__main__":
    main()
