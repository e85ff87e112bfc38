"""Smoke tests of the benchmark harness (scripts/bench/bench_*.py).

Each benchmark runs once with --quick as a subprocess; the test checks that it
exits 0, prints its tables (Markdown pipe tables headed "### <title>") with
the expected rows, every row as wide as its header, and writes its raw
figures as JSON.  No figure is judged: timings belong to the benchmarks, not
to tests.  The ROS benchmarks need a built catkin workspace sourced
(env.sh) and are skipped, with the reason, without one.
"""
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = REPO / "scripts" / "bench"


def _ros_missing():
    """Why the ROS benchmarks cannot run here, or None."""
    if shutil.which("roscore") is None:
        return "roscore is not on PATH (source env.sh)"
    probe = subprocess.run([sys.executable, "-c", "import rospy, cw1.srv"], cwd="/tmp",
                           capture_output=True, text=True)
    if probe.returncode != 0:
        return "rospy or the generated cw1.srv is not importable (build and source env.sh)"
    return None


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
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (env.get("PYTHONPATH"), str(REPO)) if p)
    proc = subprocess.run([sys.executable, str(SCRIPTS / f"{name}.py"), "--quick",
                           "--out-dir", str(out_dir)], cwd="/tmp", env=env,
                          capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{name} --quick failed ({proc.returncode}):\n" \
                                 f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    raw = out_dir / f"{name}.json"
    assert raw.is_file(), f"{name} did not write {raw}"
    with open(raw) as fh:
        payload = json.load(fh)
    assert payload["quick"] is True
    assert payload["machine"]["cores"] >= 1
    assert payload["tables"], "no tables in the raw figures"
    return parse_tables(proc.stdout), payload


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
    why = _ros_missing()
    if why:
        pytest.skip(why)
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
    why = _ros_missing()
    if why:
        pytest.skip(why)
    if not Path("/usr/lib/robot_state_publisher/robot_state_publisher").exists():
        pytest.skip("robot_state_publisher (ros-robot-state-publisher) is not installed")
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
