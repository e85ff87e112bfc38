"""Smoke tests of the benchmark harness (scripts/bench/bench_*.py).

Each benchmark runs once with --quick as a subprocess; the test checks that it
exits 0, prints its tables (Markdown pipe tables headed "### <title>") with
the expected rows, every row as wide as its header, and writes its raw
figures as JSON.  No figure is judged: timings belong to the benchmarks, not
to tests.

Every benchmark runs as a user runs it, ``source env.sh && python
scripts/bench/<name>.py``, in an environment made of HOME, PATH and CW1_WS
only, so nothing else the caller's shell has set (ROS_MASTER_URI, ROS_IPV6,
ROS_NAMESPACE, PYTHONPATH, LANG, ...) reaches it.  Without a built catkin
workspace (``make setup``) there is no env.sh to source and the tests skip,
saying so; with one, every ROS piece a benchmark needs must be found (a missing
robot_state_publisher fails, naming the Debian package).
"""
import json
import os
import re
import shlex
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = REPO / "scripts" / "bench"
ENV_SH = REPO / "env.sh"


def user_env():
    """The environment of a fresh shell: HOME, PATH and the workspace choice (CW1_WS)."""
    return {k: os.environ[k] for k in ("HOME", "PATH", "CW1_WS") if k in os.environ}


def in_env_sh(command, timeout):
    """Run ``source env.sh && command`` (bash) in :func:`user_env`; returns the CompletedProcess.

    Skips when env.sh cannot be sourced (no built workspace).
    """
    env_sh = shlex.quote(str(ENV_SH))
    probe = subprocess.run(["bash", "-c", f". {env_sh}"], env=user_env(), cwd="/tmp",
                           capture_output=True, text=True, encoding="utf-8", errors="replace",
                           timeout=60)
    if probe.returncode != 0:
        pytest.skip(f"env.sh cannot be sourced (run `make setup`): {probe.stderr.strip()}")
    return subprocess.run(["bash", "-c", f". {env_sh} && {command}"], env=user_env(), cwd="/tmp",
                          capture_output=True, text=True, encoding="utf-8", errors="replace",
                          timeout=timeout)


def parse_tables(text):
    """{title: (header cells, [row cells, ...])} of the pipe tables in a benchmark's output."""
    tables = {}
    title = None
    for line in text.splitlines():
        if line.startswith("### "):
            title = line[4:].strip()
            tables[title] = (None, [])
        elif title is not None and line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if set("".join(cells)) <= {"-"}:
                continue                      # the |---|---| rule
            header, rows = tables[title]
            if header is None:
                tables[title] = (cells, rows)
            else:
                rows.append(cells)
    return tables


def table(tables, prefix):
    matches = [t for t in tables if t.startswith(prefix)]
    assert len(matches) == 1, f"expected one table titled {prefix!r}..., got {list(tables)}"
    header, rows = tables[matches[0]]
    assert header and rows, f"table {matches[0]!r} is empty"
    for r in rows:
        assert len(r) == len(header), f"row {r} of {matches[0]!r} has {len(r)} cells, " \
                                      f"header has {len(header)}"
    return header, rows


def first_cells(rows):
    return [r[0] for r in rows]


def run_bench(name, tmp_path, timeout):
    out_dir = tmp_path / "bench"
    script = SCRIPTS / f"{name}.py"
    proc = in_env_sh(f"exec python {shlex.quote(str(script))} --quick --out-dir {shlex.quote(str(out_dir))}",
                     timeout)
    assert proc.returncode == 0, f"{name} --quick failed ({proc.returncode}):\n" \
                                 f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    raw = out_dir / f"{name}.json"
    assert raw.is_file(), f"{name} did not write {raw}"
    with open(raw, encoding="utf-8") as fh:
        payload = json.load(fh)
    assert payload["quick"] is True
    assert payload["machine"]["cores"] >= 1
    assert payload["tables"], "no tables in the raw figures"
    return parse_tables(proc.stdout), payload


def test_env_sh_gives_the_ros_pieces_the_benchmarks_use():
    """rospy, the generated cw1.srv, roscore and robot_state_publisher (found the catkin way)."""
    proc = in_env_sh("python -c 'import rospy, cw1.srv' && command -v roscore && "
                     "catkin_find --libexec robot_state_publisher robot_state_publisher", 60)
    assert proc.returncode == 0 and proc.stdout.split(), (
        "in the env.sh shell rospy and cw1.srv must import, and roscore and robot_state_publisher "
        "(Debian packages python3-rospy, ros-core-dev, ros-robot-state-publisher) must be found:\n"
        f"{proc.stdout}\n{proc.stderr}")
    rsp = Path(proc.stdout.split()[-1])
    assert rsp.name == "robot_state_publisher" and os.access(rsp, os.X_OK), (
        "catkin_find --libexec robot_state_publisher robot_state_publisher found no executable "
        f"(Debian package ros-robot-state-publisher):\n{proc.stdout}")


NUMBER = re.compile(r"^-?\d+(\.\d+)?")


def test_bench_rotations_quick(tmp_path):
    tables, payload = run_bench("bench_rotations", tmp_path, timeout=120)
    for what in ("Z-Y-X Euler", "rotation vector"):
        _, rows = table(tables, f"Part 4a - batch quaternion -> {what}")
        assert first_cells(rows) == ["scipy Rotation (anchor)", "cw1.rotations",
                                     "textbook numpy formula (reference)"]
        assert all(r[1].endswith("/s") and NUMBER.match(r[1]) for r in rows)
    _, rows = table(tables, "Part 4b - single call")
    assert first_cells(rows)[:3] == ["quat_to_zyx(4-tuple)", "quat_to_rotvec(4-tuple)",
                                     "matrix_to_quat(3x3 array)"]
    _, rows = table(tables, "Part 4c - accuracy")
    assert len(rows) == 4
    assert set(payload["batch"]) == {"Z-Y-X Euler", "rotation vector"}


def test_bench_fk_quick(tmp_path):
    tables, payload = run_bench("bench_fk", tmp_path, timeout=120)
    _, rows = table(tables, "Part 2 - FK of one configuration")
    labels = first_cells(rows)
    for want in ("cw1.dh.fkine (array q)", "PyKDL: fill + JntToCart + read out (anchor)",
                 "PyKDL: fill + 5 x JntToCart + read out",
                 "seed-style numpy, per-frame from scratch (baseline)"):
        assert want in labels
    assert all(NUMBER.match(r[2]) for r in rows)
    _, rows = table(tables, "Part 3 - FK batch")
    labels = first_cells(rows)
    assert labels[0] == "cw1.dh.fkine_batch"
    assert "PyKDL loop: fill + JntToCart + read out (anchor)" in labels
    # the anchors computed the same poses (else the comparison means nothing)
    assert payload["single"]["max_abs_diff_pykdl"] < 1e-9
    assert payload["batch"]["max_abs_diff_pykdl"] < 1e-9


def test_bench_services_quick(tmp_path):
    tables, payload = run_bench("bench_services", tmp_path, timeout=180)
    _, rows = table(tables, "Part 5a - one client")
    services = [r[1] for r in rows]
    assert services[:2] == ["do-nothing rospy service, same srv (anchor)",
                            "/quat2zyx (cw1q4_node.py)"]
    assert services.count("/quat2zyx (cw1q4_node.py)") == len(payload["single"]["placements"])
    _, rows = table(tables, "Part 5b - 4 concurrent client processes")
    assert first_cells(rows) == ["do-nothing rospy service (anchor)", "/quat2zyx (cw1q4_node.py)"]
    assert all(NUMBER.match(r[1]) for r in rows)
    # the service answered with real angles (the response of the benchmarked call)
    assert len(payload["single"]["response"]) == 3


def test_bench_node_quick(tmp_path):
    tables, payload = run_bench("bench_node", tmp_path, timeout=240)
    _, rows = table(tables, "Part 1 - /joint_states at")
    assert first_cells(rows) == ["robot_state_publisher (anchor)", "fkine node (cw1q5d_node.py)",
                                 "seed-style node (baseline, written in the bench)"]
    for r in rows:
        assert re.match(r"^\d+\.\d\d % \(\d+/\d+\)$", r[1]), r
    _, rows = table(tables, "Part 1b - the fkine node's per-message work")
    assert first_cells(rows)[0] == "deserialise JointState (genpy)"
    assert first_cells(rows)[-1] == "sum of the steps"
    _, rows = table(tables, "Part 6 - scaling")
    assert [r[1] for r in rows] == ["fkine", "RSP"] * (len(rows) // 2) and len(rows) >= 2
    # every node turned at least some messages into frames, and the fkine node's are right
    for kind in ("fkine", "rsp", "seed"):
        assert payload["main"][kind]["handled"] > 0, kind
    assert payload["main"]["fkine"]["max_position_error_m"] < 1e-9


def test_bench_checker_quick(tmp_path):
    tables, payload = run_bench("bench_checker", tmp_path, timeout=300)
    header, rows = table(tables, "Part C1 - one submission's whole check")
    assert first_cells(rows) == ["correct (template layout)", "5b node flooding /tf"]
    for r in rows:
        assert NUMBER.match(r[1]) and float(r[1]) > 0, r
    # the checker's own verdicts: the correct submission passes, the flood's kinematics too
    correct, flood = payload["figures"]["correct (template layout)"], payload["figures"]["5b node flooding /tf"]
    assert correct["exit"] == 0 and "Q5b PASS" in correct["verdicts"] and "Q5d PASS" in correct["verdicts"]
    assert "Q5b PASS" in flood["verdicts"]
    assert correct["peak_rss_mib"] > 10


def test_bench_cohort_quick(tmp_path):
    tables, payload = run_bench("bench_cohort", tmp_path, timeout=240)
    _, rows = table(tables, "Part 8a - grading a cohort of 2 students")
    assert first_cells(rows) == ["-j 1", "-j 2"]
    assert all(NUMBER.match(r[2]) and r[1] == "2" for r in rows)
    _, rows = table(tables, "Part 8b - the speed-up of -j 2")
    assert first_cells(rows)[0].startswith("-j 2 against -j 1")
    assert rows[2][1] == "yes"                     # both runs wrote the same gradebook
    assert set(payload["runs"]) == {"-j 1", "-j 2", "subset -j 1, sandbox", "subset -j 1, --no-sandbox"}
    assert all(r["statuses"] == {"graded": r["students"]} for r in payload["runs"].values())


def test_bench_similarity_quick(tmp_path):
    tables, payload = run_bench("bench_similarity", tmp_path, timeout=180)
    _, rows = table(tables, "Part 9a - the similarity report of a generated cohort")
    assert first_cells(rows) == ["8"] and rows[0][1] == "28"          # 8 submissions, 8 * 7 / 2 pairs
    _, rows = table(tables, "Part 9b - how the cost grows")
    assert all(NUMBER.match(c) for c in rows[0])
    assert payload["runs"][0]["listed"] >= 1
