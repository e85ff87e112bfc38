#!/usr/bin/env python3
"""Benchmark of grade_cohort.py: a fixture cohort graded at -j 1 and -j 2, and without the sandbox.

The cohort (test/fixtures/cohort/cohort.py, made in a temporary folder) has 30 students in the
layouts Moodle exports (zips without run bits, tar.gz of whole workspaces, nested folders): most
right, one in five with a usual mistake, and two hostile ones (a Q4 service that hangs, a node
flooding /tf and printing megabytes).  It is graded, in one run of this script:

* at -j 1 and at -j 2 (sandboxed): wall time, seconds per student, the median build and check
  of a student, the peak memory of every process of the grading together (sampled from /proc)
  and of the largest one; whether both runs wrote the same gradebook;
* the first 4 right students at -j 1 with and without the sandbox (--no-sandbox), in turns, twice
  each: the sandbox's own cost.

Targets (the issue): at most 15 s per student at -j 1, at least 1.6x faster at -j 2 on 2 cores,
the sandbox at most 10 % of the time.  --quick: 2 students with the stub checker (the grader's
own mechanics only), a smoke test.  --checker PROGRAM grades with another checker (the stub
checker of the tests, for one); the tables say which.  Figures only, no pass or fail.
"""
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib as bl  # noqa: E402

sys.path.insert(0, str(bl.REPO / "test" / "fixtures" / "cohort"))
import cohort  # noqa: E402

GRADER = str(bl.REPO / "scripts" / "grade_cohort.py")
STUB = str(bl.REPO / "test" / "fixtures" / "cohort" / "stub_checker.py")


def _children_map():
    kids = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open("/proc/%s/stat" % entry) as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
                kids.setdefault(int(fields[1]), []).append(int(entry))
            except (OSError, IndexError):
                continue
    return kids


def _rss_bytes(pid):
    try:
        with open("/proc/%d/statm" % pid) as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, IndexError, ValueError):
        return 0


class TreeMemory:
    """Samples the resident memory of a process and all its descendants (peak of the sum)."""

    def __init__(self, pid, period=0.25):
        self.pid, self.period = pid, period
        self.peak = 0
        self.largest = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            kids = _children_map()
            todo, total = [self.pid], 0
            while todo:
                pid = todo.pop()
                rss = _rss_bytes(pid)
                total += rss
                self.largest = max(self.largest, rss)
                todo += kids.get(pid, [])
            self.peak = max(self.peak, total)
            self._stop.wait(self.period)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def grade(cohort_dir, out, jobs, checker, timeout, sandbox=True):
    """Run grade_cohort.py; returns (wall seconds, peak MB of the tree, largest MB, exit status)."""
    env = {k: v for k, v in os.environ.items() if k not in bl.CALLER_ROS_VARS}
    cmd = [sys.executable, GRADER, cohort_dir, "--out", out, "-j", str(jobs), "--timeout", str(timeout)]
    if checker:
        cmd += ["--checker", checker]
    if not sandbox:
        cmd.append("--no-sandbox")
    log = open(out + ".log", "wb")
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    with TreeMemory(proc.pid) as mem:
        proc.wait()
    wall = time.perf_counter() - t0
    log.close()
    if proc.returncode != 0:
        with open(out + ".log", errors="replace") as fh:
            sys.stdout.write(fh.read()[-3000:])
        raise SystemExit("grade_cohort.py exited with %d (log %s.log)" % (proc.returncode, out))
    return wall, mem.peak / 1e6, mem.largest / 1e6


def records(out):
    import json
    got = []
    for key in sorted(os.listdir(out)):
        path = os.path.join(out, key, "student.json")
        if os.path.isfile(path):
            with open(path) as fh:
                got.append(json.load(fh))
    return got


def median(values):
    return statistics.median(values) if values else float("nan")


def main():
    p = bl.parser(__doc__.split("\n\n")[0])
    p.add_argument("--checker", help="the checker program (default: the package's check_submission.py; "
                                     "--quick: the stub checker of the tests)")
    p.add_argument("--students", type=int, default=30, help="students in the cohort (default 30)")
    args = p.parse_args()
    info = bl.print_machine()
    n = 2 if args.quick else max(16, args.students)
    subset, rounds = (1, 1) if args.quick else (4, 2)
    checker = os.path.abspath(args.checker) if args.checker else (STUB if args.quick else None)
    which = "stub checker (the grader's mechanics only)" if checker == STUB else \
        ("checker %s" % checker if checker else "the package's check_submission.py")
    timeout = 60 if args.quick else 180
    tmp = tempfile.mkdtemp(prefix="cw1_bench_cohort_")
    os.chmod(tmp, 0o755)
    try:
        cohort_dir = os.path.join(tmp, "cohort")
        expects = cohort.bench_cohort(cohort_dir, n, hostile=not args.quick)
        right = [e.key for e in expects if not e.hostile][:subset]
        sub_dir = os.path.join(tmp, "subset")
        os.makedirs(sub_dir)
        for entry in os.listdir(cohort_dir):
            if any("_%s_" % k in entry for k in right):
                shutil.copytree(os.path.join(cohort_dir, entry), os.path.join(sub_dir, entry))
        print("cohort: %d students (%d hostile), %s" % (n, sum(1 for e in expects if e.hostile), which), flush=True)
        runs = {}
        plan = [("-j 1", 1, cohort_dir, True, 0), ("-j 2", 2, cohort_dir, True, 0)]
        for r in range(rounds):          # in turns, so that a slow phase of the machine hits both alike
            plan += [("subset -j 1, sandbox", 1, sub_dir, True, r), ("subset -j 1, --no-sandbox", 1, sub_dir, False, r)]
        for label, jobs, folder, sandbox, r in plan:
            out = os.path.join(tmp, "out_%d_%s_%s_%d" % (jobs, os.path.basename(folder), sandbox, r))
            wall, peak, largest = grade(folder, out, jobs, checker, timeout, sandbox)
            recs = records(out)
            run = runs.setdefault(label, {"wall_s": 0.0, "rounds": 0, "students": len(recs), "peak_tree_mb": 0.0,
                                          "largest_process_mb": 0.0, "totals": [], "builds": [], "checks": [],
                                          "statuses": {}})
            run["wall_s"] += wall
            run["rounds"] += 1
            run["peak_tree_mb"] = max(run["peak_tree_mb"], peak)
            run["largest_process_mb"] = max(run["largest_process_mb"], largest)
            run["totals"] += [x["seconds"]["total"] for x in recs]
            run["builds"] += [x["seconds"]["build"] for x in recs]
            run["checks"] += [x["seconds"]["check"] for x in recs]
            for x in recs:
                run["statuses"][x["status"]] = run["statuses"].get(x["status"], 0) + 1
            with open(os.path.join(out, "gradebook.csv")) as fh:
                run["gradebook"] = fh.read()
            print("%s: %.1f s for %d students" % (label, wall, len(recs)), flush=True)
        for run in runs.values():
            run.update(build_median_s=median(run["builds"]), check_median_s=median(run["checks"]),
                       total_median_s=median(run["totals"]), total_max_s=max(run["totals"]))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    main_table = bl.Table(
        "Part 8a - grading a cohort of %d students (%s)" % (n, which),
        ["run", "students", "wall (s)", "s per student", "median build (s)", "median check (s)",
         "slowest student (s)", "peak memory, all processes (MB)", "largest process (MB)", "statuses"],
        note="Wall time of the whole grade_cohort.py run (intake, builds, checks, reports, summary); s per "
             "student = wall / students; build and check: medians of the students' own times; the slowest "
             "student includes the hostile ones (each ends by the checker's timeouts or the wall-time limit "
             "of %d s). Memory: resident memory of grade_cohort.py and every process under it, summed, sampled "
             "every 0.25 s." % timeout)
    for label in ("-j 1", "-j 2"):
        r = runs[label]
        main_table.add(label, r["students"], "%.1f" % r["wall_s"], "%.2f" % (r["wall_s"] / r["students"]),
                       "%.2f" % r["build_median_s"], "%.2f" % r["check_median_s"], "%.1f" % r["total_max_s"],
                       "%.0f" % r["peak_tree_mb"], "%.0f" % r["largest_process_mb"],
                       ", ".join("%s %d" % kv for kv in r["statuses"].items()))
    main_table.print()
    sb, nosb = runs["subset -j 1, sandbox"], runs["subset -j 1, --no-sandbox"]
    speedup = runs["-j 1"]["wall_s"] / runs["-j 2"]["wall_s"]
    cost = sb["wall_s"] / nosb["wall_s"] - 1.0
    ratio = bl.Table(
        "Part 8b - the speed-up of -j 2 and the sandbox's own cost",
        ["what", "figure", "from"],
        note="The sandbox's cost: %d right students graded at -j 1 with the sandbox and with --no-sandbox, in "
             "turns, %d rounds of each (the wall times summed); per student medians %.2f s and %.2f s."
             % (subset, rounds, sb["total_median_s"], nosb["total_median_s"]))
    ratio.add("-j 2 against -j 1 on %d cores" % (info["cores"] or 1), "%.2fx faster" % speedup,
              "%.1f s / %.1f s" % (runs["-j 1"]["wall_s"], runs["-j 2"]["wall_s"]))
    ratio.add("the sandbox (with against without)", "%+.1f %%" % (100 * cost),
              "%.1f s / %.1f s" % (sb["wall_s"], nosb["wall_s"]))
    ratio.add("the same gradebook at -j 1 and -j 2", "yes" if runs["-j 1"]["gradebook"] == runs["-j 2"]["gradebook"]
              else "no", "gradebook.csv of both runs")
    ratio.print()
    for r in runs.values():
        for key in ("gradebook", "builds", "checks"):
            r.pop(key)
    bl.save_json("bench_cohort", {"machine": info, "quick": args.quick, "checker": which, "students": n,
                                  "runs": runs, "speedup_j2": speedup, "sandbox_cost": cost,
                                  "tables": [main_table.as_dict(), ratio.as_dict()]}, args.out_dir)


if __name__ == "__main__":
    main()
