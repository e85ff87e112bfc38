#!/usr/bin/python3
"""Benchmark of check_submission.py: what one submission's whole check costs.

Part C1  the whole check (start a master and the nodes, find the parts, grade, stop) of
         fixture submissions (test/fixtures/submissions/msgs_layout): the correct nodes in the
         template's layout, a student-style 5b node (joints by index, Time.now() stamps, one
         sendTransform per frame), a 5b node flooding /tf at full speed, a 5d node that dies at
         import; wall seconds (median of the runs), the phases, the checker's peak memory.
Part C2  a missing part: --q5d expected with no 5d node started, against the same check
         without --q5d; the difference is what the missing part costs (compare --wait).
Part C3  reading a Q5 node's DH table off its frames and naming its mistakes
         (cw1.checking.frames_diagnosis, no ROS, level (a)'s verdict given) at the checker's
         readings: a right table, tables with mistakes, the worst case (no single joint fits:
         every candidate tried); ms per part.
Part C4  what a Q5 part that lost marks adds: its frames for the --json result
         (cw1.checking.arm_frames.frames_json), the source line of each wrong value
         (cw1.checking.source_lines.point_table on the fixture's node file and its imports) and
         its picture (cw1.checking.arm_picture.render, a PNG of 960 x 720), for a wrong 5b and a
         wrong 5d table at the checker's readings; ms per part, the PNG's size, and per student
         (both parts, and matplotlib's import once per process, timed in fresh processes that
         have numpy already, as the checker has).

Each check starts its own master (the checker's `rosmaster --core`) on a free loopback port.
The fixture stack is built once in a temporary catkin workspace.

Usage:  python scripts/bench/bench_checker.py [--quick] [--runs N]
Raw figures go to bench/bench_checker.json.
"""
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib as bl  # noqa: E402

CHECKER = str(bl.REPO / "scripts" / "check_submission.py")
STACK = bl.REPO / "test" / "fixtures" / "submissions" / "msgs_layout"
# Runs the checker and prints its own peak resident memory (ru_maxrss, KiB) on stderr.
WRAPPER = ("import resource, runpy, sys\n"
           "sys.argv = [sys.argv[1]] + sys.argv[2:]\n"
           "try:\n    runpy.run_path(sys.argv[0], run_name='__main__')\n"
           "finally:\n    sys.stderr.write('peak_rss_kib %d\\n' % resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n")
Q4 = "q4=rosrun cw1q4 cw1q4_node.py"
B = "q5b=rosrun cw1q5 cw1q5b_node.py"
D = "q5d=rosrun cw1q5 cw1q5d_node.py"
SUBMISSIONS = [
    ("correct (template layout)", [Q4, B, D], []),
    ("student style 5b (index, Time.now(), 5 sendTransform)", [Q4, "q5b=rosrun cw1q5 cw1q5b_node_student.py", D], []),
    ("5b node flooding /tf", [Q4, "q5b=rosrun cw1q5 cw1q5b_node_flood.py", D], []),
    # --no-fallback: the fixture package holds the right cw1q5d_node.py beside it, which the
    # checker would otherwise grade instead (the part's other programs)
    ("5d node dies at import", [Q4, B, "q5d=rosrun cw1q5 cw1q5d_node_syntax.py"], ["--no-fallback"]),
]


def build_stack(tmp):
    """The fixture stack in a catkin workspace of its own; the environment of its devel space."""
    ws = os.path.join(tmp, "ws")
    shutil.copytree(str(STACK), os.path.join(ws, "src"))
    for root, _, files in os.walk(os.path.join(ws, "src")):
        for name in files:
            if name.endswith(".py"):
                os.chmod(os.path.join(root, name), 0o755)
    env = {k: v for k, v in os.environ.items() if k not in bl.CALLER_ROS_VARS}
    log = os.path.join(tmp, "build.log")
    with open(log, "w") as out:
        rc = subprocess.call(["catkin_make", "-C", ws, "-DPYTHON_EXECUTABLE=/usr/bin/python3",
                              "-DCATKIN_ENABLE_TESTING=OFF"], stdout=out, stderr=subprocess.STDOUT, env=env)
    if rc != 0:
        raise SystemExit("catkin_make of the fixture stack failed, see %s" % log)
    dump = subprocess.run(["bash", "-c", 'source "$1/devel/setup.bash" && env -0', "bash", ws],
                          stdout=subprocess.PIPE, check=True, env=env).stdout.decode()
    return dict(item.split("=", 1) for item in dump.split("\0") if "=" in item)


def check_once(env, runs, options, tmp):
    """(wall s, {phase: s}, peak RSS MiB, exit status, verdicts) of one check."""
    port = bl.free_port()
    child = dict(env, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_IP="127.0.0.1",
                 ROS_HOME=os.path.join(tmp, "ros"), ROS_LOG_DIR=os.path.join(tmp, "ros", "log"))
    args = [sys.executable, "-c", WRAPPER, CHECKER, "--verbose", *options]
    for r in runs:
        args += ["--run", r]
    t = time.perf_counter()
    proc = subprocess.run(args, env=child, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=600)
    wall = time.perf_counter() - t
    phases = dict((m.group(1), float(m.group(2))) for m in re.finditer(r"(\w+) ([\d.]+) s", _line(proc.stderr, "check_submission:")))
    rss = int(_line(proc.stderr, "peak_rss_kib").split()[-1] or 0) / 1024.0
    verdicts = re.findall(r"^(Q\S+(?: \S+)?)\s+verdict: (\w+)", proc.stdout, re.M)
    return wall, phases, rss, proc.returncode, ", ".join("%s %s" % v for v in verdicts)


def identification_part(quick):
    """Part C3: ms per part of frames_diagnosis given level (a)'s verdict, as the checker calls it:
    the table identified, the nearest accepted table, the causes."""
    import numpy as np
    from cw1 import checking as ck, dh
    from cw1.models import YOUBOT_5B
    arm = ck.reference_arm(str(bl.REPO / "urdf" / "youbot_arm.urdf.xacro"))
    readings = ck.kinematics_readings(arm.chain.lower, arm.chain.upper, arm=arm)

    def frames_of(model, change=lambda q: q, edit=None):
        obs = []
        for label, q in readings:
            F = dh.fkine(model, change(np.asarray(q)))
            obs.append((label, q, edit(F, q) if edit else F))
        return obs

    def two_readings(F, q):             # frame 4 of two links (a frame left out): no single joint fits
        F = F.copy()
        F[3] = F[3] @ dh.link_transform(0.0, -np.pi / 2, 0.05, q[4])
        return F
    cases = [("5b right table", "5b", frames_of(YOUBOT_5B)),
             ("5b every joint backwards", "5b", frames_of(YOUBOT_5B, lambda q: -q)),
             ("5b readings as degrees", "5b", frames_of(YOUBOT_5B, np.radians)),
             ("5b frame 4 of two readings (worst case)", "5b", frames_of(YOUBOT_5B, edit=two_readings)),
             ("5d right table", "5d", frames_of(arm.model)),
             ("5d every joint backwards", "5d", frames_of(arm.model, lambda q: -q))]
    table = bl.Table("Part C3 - the DH table read off a part's frames",
                     ["part", "readings", "ms per part (median)", "ms (min)"],
                     note="cw1.checking.frames_diagnosis with level (a)'s verdict given (the checker "
                          "grades it first): the table identified, the nearest accepted table and the "
                          "causes. Target: <= 50 ms a part.")
    figures = {}
    for label, kind, obs in cases[:2] + cases[3:4] if quick else cases:
        failed = ck.level_a_failed(kind, obs, arm)      # graded by the checker before, not timed here
        t = bl.time_call(ck.frames_diagnosis, kind, obs, arm, None, failed, min_time=0.1 if quick else 2.0,
                         repeat=3 if quick else 5)
        table.add(label, len(obs), "%.1f" % (t["median"] * 1e3), "%.1f" % (t["min"] * 1e3))
        figures[label] = {"median_s": t["median"], "min_s": t["min"], "readings": len(obs)}
    return table, figures


def pictures_part(quick):
    """Part C4: ms per part of the frames JSON, the source lines and the picture; a student's
    two Q5 parts with matplotlib's import (a fresh process each time)."""
    import numpy as np
    from cw1 import checking as ck, dh
    from cw1.checking import arm_frames, arm_picture, source_lines
    from cw1.models import YOUBOT_5B
    arm = ck.reference_arm(str(bl.REPO / "urdf" / "youbot_arm.urdf.xacro"))
    readings = ck.kinematics_readings(arm.chain.lower, arm.chain.upper, arm=arm)
    src = STACK / "cw1q5" / "src"
    m = arm.model
    cases = [("5b every joint backwards, d1 and d5 wrong", "5b", src / "cw1q5b_node_backwards.py",
              dh.DHModel(name="backwards", joint_names=YOUBOT_5B.joint_names, a=YOUBOT_5B.a, alpha=YOUBOT_5B.alpha,
                         d=[0.075, 0, 0, 0, 0.2], theta=YOUBOT_5B.theta, source="bench"), -1.0),
             ("5d no polarity, d1 = 0.147 (imports the 5b helpers)", "5d", src / "cw1q5d_node_seed.py",
              dh.DHModel(name="seed", joint_names=m.joint_names, a=m.a, alpha=m.alpha, d=[0.147, 0, 0, 0, 0.218],
                         theta=m.theta, polarity=[1.0] * 5, offset=m.offset, source="bench"), 1.0)]
    table = bl.Table("Part C4 - the frames, the source lines and the picture of a part that lost marks",
                     ["part", "frames JSON ms", "source lines ms", "lines named", "picture ms (median)",
                      "picture ms (min)", "PNG KB", "thumbnail KB"],
                     note="At the checker's readings, level (a)'s verdict and the table given (the checker "
                          "has them): cw1.checking.arm_frames.frames_json, source_lines.point_table (the "
                          "fixture's node file and the files it imports) and arm_picture.render (960 x 720, "
                          "quantised to 64 colours with Pillow), matplotlib already imported. Target: a "
                          "picture < 1 s and <= 90 KB; a student's two parts < 1 s.")
    figures, per_student = {}, 0.0
    repeat = 1 if quick else 5
    for label, kind, node, model, sign in cases:
        obs = [(lb, q, dh.fkine(model, sign * np.asarray(q))) for lb, q in readings]
        home = dh.fkine(model, np.zeros(5))
        failed = ck.level_a_failed(kind, obs, arm, home[:, :3, 3])
        _, tab = ck.frames_diagnosis(kind, obs, arm, home[:, :3, 3], failed)
        t_frames = bl.time_call(arm_frames.frames_json, kind, obs, home, tab, arm, failed,
                                min_time=0.05 if quick else 0.5, repeat=repeat)
        t_lines = bl.time_call(source_lines.point_table, str(node), tab, min_time=0.05 if quick else 0.5,
                               repeat=repeat)
        pointed = source_lines.point_table(str(node), tab)
        named = sum(1 for a, b in zip(pointed["causes"], tab["causes"]) if a != b)
        frames = arm_frames.frames_json(kind, obs, home, pointed, arm, failed)
        data, _ = arm_picture.render(frames, pointed)          # matplotlib imported before the timing
        t_pic = bl.time_call(arm_picture.render, frames, pointed, min_time=0.0, repeat=repeat, number=1)
        thumb = arm_picture.thumbnail(frames)
        table.add(label, "%.2f" % (t_frames["median"] * 1e3), "%.2f" % (t_lines["median"] * 1e3),
                  "%d of %d causes" % (named, len(tab["causes"])), "%.0f" % (t_pic["median"] * 1e3),
                  "%.0f" % (t_pic["min"] * 1e3), "%.1f" % (len(data) / 1024.0), "%.1f" % (len(thumb) / 1024.0))
        figures[label] = {"frames_s": t_frames["median"], "source_lines_s": t_lines["median"],
                          "picture_s": t_pic["median"], "picture_min_s": t_pic["min"], "png_bytes": len(data),
                          "thumbnail_bytes": len(thumb), "causes_named": named, "causes": len(tab["causes"])}
        per_student += t_frames["median"] + t_lines["median"] + t_pic["median"]
    imports = []
    code = ("import time, numpy; t = time.perf_counter(); import matplotlib; matplotlib.use('Agg'); "
            "from matplotlib.figure import Figure; from matplotlib.backends.backend_agg import FigureCanvasAgg; "
            "import PIL.Image; print(time.perf_counter() - t)")
    for _ in range(1 if quick else 3):
        out = subprocess.run([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, check=True).stdout
        imports.append(float(out.split()[-1]))
    imported = statistics.median(imports)
    table.add("a student: both parts, and matplotlib's import", "-", "-", "-",
              "%.0f" % ((per_student + imported) * 1e3), "-", "-", "-")
    figures["per_student_s"] = per_student + imported
    figures["matplotlib_import_s"] = imported
    return table, figures


def _line(text, start):
    for line in text.splitlines():
        if line.startswith(start):
            return line
    return ""


def main():
    p = bl.parser(__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=3, help="checks per submission (default 3; --quick: 1)")
    args = p.parse_args()
    runs = 1 if args.quick else args.runs
    info = bl.machine_info()
    bl.print_machine(info)
    tmp = tempfile.mkdtemp(prefix="cw1_bench_checker_")
    try:
        env = build_stack(tmp)
        c1 = bl.Table("Part C1 - one submission's whole check",
                      ["submission", "wall s (median)", "start", "discover", "Q4", "Q5", "stop",
                       "peak memory MiB", "exit", "verdicts"],
                      note="%d check(s) each; start = the master and the nodes, discover = until every "
                           "expected part is found, stop = every process tree ended. Target: a correct "
                           "submission <= 10 s; a node flooding /tf <= 2x that and <= 200 MiB." % runs)
        figures = {}
        chosen = SUBMISSIONS[:1] + SUBMISSIONS[2:3] if args.quick else SUBMISSIONS
        for label, cmds, options in chosen:
            results = [check_once(env, cmds, options, tmp) for _ in range(runs)]
            walls = [r[0] for r in results]
            med = sorted(results, key=lambda r: r[0])[len(results) // 2]
            ph = med[1]
            c1.add(label, "%.2f" % statistics.median(walls), *("%.2f" % ph.get(k, float("nan")) for k in
                                                               ("start", "discover", "grade_q4", "grade_q5", "stop")),
                   "%.0f" % max(r[2] for r in results), med[3], med[4])
            figures[label] = {"walls": walls, "phases": ph, "peak_rss_mib": max(r[2] for r in results),
                              "exit": med[3], "verdicts": med[4]}
        c1.print()
        tables = [c1]
        if not args.quick:
            wait = 10.0
            c2 = bl.Table("Part C2 - a missing part",
                          ["check", "wall s (median)", "exit", "verdicts"],
                          note="Q4 and 5b started; with --q5d the 5d part is expected and missing "
                               "(--wait %g). Target: a missing part costs at most one --wait." % wait)
            for label, options in (("without --q5d", []), ("with --q5d (missing)", ["--q5d"])):
                results = [check_once(env, [Q4, B], ["--wait", str(wait)] + options, tmp) for _ in range(runs)]
                c2.add(label, "%.2f" % statistics.median(r[0] for r in results), results[0][3], results[0][4])
                figures[label] = {"walls": [r[0] for r in results], "exit": results[0][3]}
            c2.print()
            tables.append(c2)
        c3, figures["identification"] = identification_part(args.quick)
        c3.print()
        tables.append(c3)
        c4, figures["pictures"] = pictures_part(args.quick)
        c4.print()
        tables.append(c4)
        bl.save_json("bench_checker", {"machine": info, "quick": args.quick, "figures": figures,
                                       "tables": [t.as_dict() for t in tables]}, args.out_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
