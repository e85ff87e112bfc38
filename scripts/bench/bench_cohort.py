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
  each: the sandbox's own cost;
* the same 4 with the capacity of each sandbox (a cgroup, the watched work folder) and without a
  cgroup (as root: the grader in a mount namespace whose cgroup file systems are read-only, so it
  grades as where no cgroup can be had; the work folder is watched either way), in turns, twice
  each; the time of one measure of a built work folder; and the capacity cohort (a fork bomb, a
  memory hog, a disk filler, a grade forger and its twin, a right student) at -j 2 with
  --max-memory 1.5G: how long each took, what each had at most, which limit stopped it.
  --capacity-only runs these alone.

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

sys.path[:0] = [str(bl.REPO / "test" / "fixtures" / "cohort"), str(bl.REPO), str(bl.REPO / "src")]
import cohort  # noqa: E402
from cw1_ros.cohort import capacity  # noqa: E402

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


def no_cgroup_prefix():
    """The command prefix that runs the grader where no cgroup can be had: as root, a mount
    namespace of its own whose cgroup file systems are read-only and where no systemd manager is
    seen (/run/systemd hidden); None for a plain user."""
    if os.geteuid() != 0:
        return None
    from cw1_ros.cohort import capacity
    with open("/proc/self/mountinfo") as fh:
        mounts = capacity.read_mounts(fh.read())
    tops = [t for t in (mounts.v2, mounts.memory, mounts.pids) if t]
    script = "".join("mount -o remount,bind,ro %s && " % t for t in tops) + (
        "mount -t tmpfs none /run/systemd && " if os.path.isdir("/run/systemd") else "") + 'exec "$@"'
    return ["unshare", "--mount", "--propagation", "private", "--", "/bin/sh", "-c", script, "sh"]


def grade(cohort_dir, out, jobs, checker, timeout, sandbox=True, prefix=(), extra=(), tmpdir=None):
    """Run grade_cohort.py (its work folders in tmpdir, when given); returns (wall seconds, peak MB
    of the tree, largest MB)."""
    env = {k: v for k, v in os.environ.items() if k not in bl.CALLER_ROS_VARS}
    if tmpdir:
        env["TMPDIR"] = tmpdir
    cmd = list(prefix) + [sys.executable, GRADER, cohort_dir, "--out", out, "-j", str(jobs), "--timeout",
                          str(timeout)] + list(extra)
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


def _mb(value):
    return "%.0f" % (value / 1e6) if isinstance(value, (int, float)) else "-"


def capacity_part(tmp, sub_dir, n_right, rounds, checker, timeout, which):
    """Part 8c: the right students with and without a cgroup, one measure of a work folder, the
    capacity cohort at -j 2; returns (tables, figures)."""
    prefix = no_cgroup_prefix()
    figures = {"no_cgroup_possible": prefix is not None}
    modes = [("the capacity (cgroup v1/v2, watched folder)", ())]
    if prefix is not None:
        modes.append(("no cgroup (watched folder only)", prefix))
    runs = {}
    kept = os.path.join(tmp, "kept")     # the work folders of the first run with the capacity (--keep-work)
    os.makedirs(kept)
    os.chmod(kept, 0o755)
    for r in range(rounds):              # in turns, as for the sandbox's cost
        for label, pre in modes:
            out = os.path.join(tmp, "cap_%d_%d" % (len(pre), r))
            keep = not pre and not os.listdir(kept)
            wall, _, _ = grade(sub_dir, out, 1, checker, timeout, prefix=pre, extra=["--keep-work"] if keep else [],
                               tmpdir=kept if keep else None)
            recs = records(out)
            run = runs.setdefault(label, {"wall_s": 0.0, "totals": [], "checks": [], "peaks": []})
            run["wall_s"] += wall
            run["totals"] += [x["seconds"]["total"] for x in recs]
            run["checks"] += [x["seconds"]["check"] for x in recs]
            run["peaks"] += [x["check"].get("peak") or {} for x in recs]
            print("8c %s round %d: %.1f s for %d students" % (label, r + 1, wall, len(recs)), flush=True)
    table = bl.Table(
        "Part 8c - what the capacity costs a right submission (%d right students at -j 1, %d rounds, %s)"
        % (n_right, rounds, which),
        ["run", "wall (s)", "s per student", "median check (s)", "most tasks at once", "most memory (MB)",
         "largest work folder (MB)"],
        note="In turns, so that a slow phase of the machine hits both alike. Without a cgroup: the grader in a mount "
             "namespace whose cgroup file systems are read-only (as in a container without delegation; as root "
             "only). Tasks and memory: the most the check's cgroup had at once (the kernel's pids.peak and "
             "max_usage_in_bytes; none without a cgroup); the work folder: the most the watch measured.")
    n = sum(len(r["totals"]) for r in runs.values()) // max(1, len(runs))
    for label, run in runs.items():
        peaks = run["peaks"]
        table.add(label, "%.1f" % run["wall_s"], "%.2f" % (run["wall_s"] / max(1, n)), "%.2f" % median(run["checks"]),
                  max((p.get("tasks") or 0) for p in peaks) or "-",
                  _mb(max((p.get("memory_bytes") or 0) for p in peaks) or None),
                  _mb(max((p.get("disk_bytes") or 0) for p in peaks) or None))
    figures["runs"] = {k: {kk: vv for kk, vv in v.items() if kk != "peaks"} for k, v in runs.items()}
    if len(runs) == 2:
        a, b = (runs[label]["wall_s"] for label, _ in modes)
        figures["capacity_cost"] = a / b - 1.0
    # one measure of a built work folder (what the watch does every 0.25 s at most)
    folder = next((os.path.join(h, d) for h, ds, _ in os.walk(kept) for d in ds if d == "sandbox"), None)
    watch = bl.Table("Part 8d - one measure of a built work folder (the watched folder)",
                     ["folder", "files", "size (MB)", "one measure (ms)"],
                     note="capacity.folder_bytes of a right student's work folder after its check (--keep-work), "
                          "median of 20; the watch measures at most every 0.25 s (sooner only near the limit) "
                          "and never more than a tenth of the time.")
    if folder:
        files = sum(len(fs) + len(ds) for _, ds, fs in os.walk(folder))
        times = []
        for _ in range(20):
            t0 = time.perf_counter()
            size = capacity.folder_bytes(folder)
            times.append(time.perf_counter() - t0)
        watch.add("a right student's, built and checked", files, "%.1f" % (size / 1e6), "%.2f" % (1e3 * median(times)))
        figures["measure_ms"] = 1e3 * median(times)
    # the abusers, beside a right student, at -j 2
    cohort_dir = os.path.join(tmp, "capacity_cohort")
    expects = cohort.capacity_cohort(cohort_dir)
    out = os.path.join(tmp, "capacity_out")
    wall, _, _ = grade(cohort_dir, out, 2, checker, 120, extra=["--max-memory", "1.5G"])
    abusers = bl.Table(
        "Part 8e - the capacity cohort at -j 2 (--max-memory 1.5G, 512 processes, 1 GiB written; %s)" % which,
        ["student", "status", "limit reached", "seconds (build + check)", "most tasks", "most memory (MB)",
         "largest work folder (MB)", "total"],
        note="A fork bomb, a memory hog of eight processes of 1 GiB each, a disk filler writing 60 MiB files into "
             "HOME, a grade forger (with a wrong 5d table) and its twin without the forger, a right student: "
             "test/fixtures/cohort/cohort.py capacity_cohort. The whole run: %.1f s. Seconds: the student's own "
             "build and check; tasks, memory: the most the check's cgroup had at once (memory with page cache); "
             "the work folder: the most the watch measured." % wall)
    rows = {r["student"]: r for r in gradebook_rows(out)}
    for e in expects:
        rec = next(x for x in records(out) if x["student"] == e.key)
        p = rec.get("check", {}).get("peak") or {}
        abusers.add(e.name, rec["status"], rec.get("check", {}).get("limit") or "-",
                    "%.1f + %.1f" % (rec["seconds"]["build"], rec["seconds"]["check"]), p.get("tasks") or "-",
                    _mb(p.get("memory_bytes")), _mb(p.get("disk_bytes")), rows[e.key]["total"])
    figures["capacity_cohort_wall_s"] = wall
    return [table, watch, abusers], figures


def gradebook_rows(out):
    import csv
    with open(os.path.join(out, "gradebook.csv"), newline="") as fh:
        return list(csv.DictReader(fh))


def main():
    p = bl.parser(__doc__.split("\n\n")[0])
    p.add_argument("--checker", help="the checker program (default: the package's check_submission.py; "
                                     "--quick: the stub checker of the tests)")
    p.add_argument("--students", type=int, default=30, help="students in the cohort (default 30)")
    p.add_argument("--capacity-only", action="store_true",
                   help="only the capacity's parts (8c-8e): its cost to right students, the abusers it stops")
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
        plan = [] if args.capacity_only else [("-j 1", 1, cohort_dir, True, 0), ("-j 2", 2, cohort_dir, True, 0)]
        for r in range(0 if args.capacity_only else rounds):   # in turns: a slow phase of the machine hits both alike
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
        capacity_tables, capacity_figures = ([], {}) if args.quick else capacity_part(
            tmp, sub_dir, subset, rounds, checker, timeout, which)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if args.capacity_only:
        for t in capacity_tables:
            t.print()
        bl.save_json("bench_cohort", {"machine": info, "quick": args.quick, "checker": which, "capacity_only": True,
                                      "capacity": capacity_figures,
                                      "tables": [t.as_dict() for t in capacity_tables]}, args.out_dir)
        return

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
    for t in capacity_tables:
        t.print()
    for r in runs.values():
        for key in ("gradebook", "builds", "checks"):
            r.pop(key)
    bl.save_json("bench_cohort", {"machine": info, "quick": args.quick, "checker": which, "students": n,
                                  "runs": runs, "speedup_j2": speedup, "sandbox_cost": cost,
                                  "capacity": capacity_figures,
                                  "tables": [main_table.as_dict(), ratio.as_dict()]
                                  + [t.as_dict() for t in capacity_tables]}, args.out_dir)


if __name__ == "__main__":
    main()
