"""The package in an ordinary catkin workspace: cloned into src/, built with ``catkin_make install``.

A copy of the repository (what a clone holds: no build/, .venv/, caches) becomes ``src/cw1`` of a
temporary workspace, which is built with Debian's /usr/bin/python3 in a clean environment (HOME
and PATH only). Then, from ``install/setup.bash``:

* every program a launch file starts from this package, and the user tool urdf_to_dh.py, is an
  installed executable, and rospack finds the package in the install space;
* ``rosrun cw1 urdf_to_dh.py`` derives and verifies the DH table of the installed youBot xacro,
  the same table as the library of this checkout gives;
* ``roslaunch cw1 cw1q5d.launch rviz:=false`` (bundled bag, robot_state_publisher on the
  installed xacro) and ``rosrun cw1 cw1q4_node.py`` run the installed programs: tf has
  base_link -> A1 .. A5 and arm_link_ee, but no A6, and /quat2zyx answers as scipy does.

Also ``catkin_lint -W2 --strict`` reports nothing for the package.  The PyPI tools (xacro,
urdfdom-py) come from the virtualenv running this test, as a workspace user's active venv.
"""
import json
import os
import re
import shutil
import socket
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy_ref import Rotation

from cw1 import urdf_dh

REPO = Path(__file__).resolve().parents[2]
SYS_PY = "/usr/bin/python3"
#: Entries of the repository that a fresh clone does not have (see .gitignore; also fresh-*/).
NOT_IN_CLONE = {".git", ".venv", "build", "demo", "bench", ".pytest_cache", ".hypothesis"}
FRAMES = ("A1", "A2", "A3", "A4", "A5", "arm_link_ee")

PROBE = r'''
import json, sys, time, xmlrpc.client
import rosgraph, rospy, tf2_ros
from geometry_msgs.msg import Quaternion
import cw1
from cw1.srv import quat2zyx
rospy.init_node("install_space_probe", disable_signals=True)
buf = tf2_ros.Buffer()
listener = tf2_ros.TransformListener(buf)
frames, want = {}, sys.argv[1].split(",")
deadline = time.monotonic() + 60.0
while time.monotonic() < deadline and len(frames) < len(want):
    for f in want:
        if f not in frames and buf.can_transform("base_link", f, rospy.Time(0)):
            t = buf.lookup_transform("base_link", f, rospy.Time(0)).transform.translation
            frames[f] = [t.x, t.y, t.z]
    time.sleep(0.05)
a6 = buf.can_transform("base_link", "A6", rospy.Time(0))
rospy.wait_for_service("/quat2zyx", timeout=30.0)
q = [float(v) for v in sys.argv[2].split(",")]
r = rospy.ServiceProxy("/quat2zyx", quat2zyx)(Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
master = rosgraph.Master("/install_space_probe")
pids = {n: xmlrpc.client.ServerProxy(master.lookupNode(n)).getPid("/install_space_probe")[2]
        for n in ("/fkine_5d", "/rotation_converter")}
print(json.dumps({"frames": frames, "A6": bool(a6), "xyz": [r.x.data, r.y.data, r.z.data],
                  "cw1": cw1.__file__, "pids": pids}))
'''


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tools_dir():
    """Folder of the PyPI tools (xacro): the running virtualenv's bin/, else where xacro is."""
    if sys.prefix != sys.base_prefix:
        return os.path.join(sys.prefix, "bin")
    found = shutil.which("xacro")
    if not found:
        pytest.fail("xacro (PyPI) is neither in a virtualenv running this test nor on PATH")
    return os.path.dirname(found)


@pytest.fixture(scope="module")
def ws(tmp_path_factory):
    """A workspace with the package in src/cw1, built and installed; returns its path."""
    root = tmp_path_factory.mktemp("catkin_ws")

    def ignore(folder, names):
        top = Path(folder) == REPO
        return [n for n in names if n == "__pycache__" or n.endswith(".pyc")
                or (top and (n in NOT_IN_CLONE or n.startswith("fresh-")))]

    shutil.copytree(REPO, root / "src" / "cw1", ignore=ignore, symlinks=True)
    env = {"HOME": str(root), "PATH": "/usr/bin:/bin"}
    with open(root / "build.log", "w") as log:
        proc = subprocess.run(["catkin_make", "install", f"-DPYTHON_EXECUTABLE={SYS_PY}",
                               "-DCATKIN_ENABLE_TESTING=OFF"],
                              cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT, timeout=600)
    if proc.returncode != 0:
        pytest.fail("catkin_make install failed:\n" + (root / "build.log").read_text()[-4000:])
    return root


def _env(ws, **extra):
    """HOME, PATH (the tools' folder first) and what install/setup.bash adds; nothing of the caller's."""
    env = {"HOME": str(ws), "PATH": f"{_tools_dir()}:/usr/bin:/bin", "ROS_HOME": str(ws / "ros_home"),
           "ROS_IP": "127.0.0.1"}
    if sys.prefix != sys.base_prefix:
        env["VIRTUAL_ENV"] = sys.prefix
    env.update(extra)
    return env


def _installed(ws, command, timeout=120, **extra):
    """Run `command` (bash) after sourcing the install space; CompletedProcess with text output."""
    return subprocess.run(["bash", "-c", f'source "{ws}/install/setup.bash" && {command}'],
                          capture_output=True, text=True, env=_env(ws, **extra), cwd=ws, timeout=timeout)


def _launch_programs():
    """Programs of this package that the launch files start (pkg="cw1" type=...)."""
    programs = set()
    for launch in (REPO / "launch").glob("*.launch"):
        for node in ET.parse(launch).getroot().iter("node"):
            if node.get("pkg") == "cw1":
                programs.add(node.get("type"))
    return programs


def test_catkin_lint_reports_nothing(ws):
    proc = subprocess.run(["catkin_lint", "-W2", "--strict", str(ws / "src" / "cw1")], capture_output=True,
                          text=True, env={"HOME": str(ws), "PATH": "/usr/bin:/bin"}, timeout=120)
    problems = [line for line in proc.stdout.splitlines() if re.search(r": (error|warning|notice): ", line)]
    assert proc.returncode == 0 and not problems, proc.stdout + proc.stderr


def test_programs_are_installed(ws):
    proc = _installed(ws, "rospack find cw1")
    assert proc.returncode == 0, proc.stderr
    assert Path(proc.stdout.strip()) == ws / "install" / "share" / "cw1"
    expected = _launch_programs() | {"urdf_to_dh.py", "cw1q4_node.py"}
    assert {"cw1q5d_node.py", "cw1q5b_node.py"} <= expected
    bin_dir = ws / "install" / "lib" / "cw1"
    missing = sorted(p for p in expected if not os.access(bin_dir / p, os.X_OK))
    assert not missing, f"not installed as executables in {bin_dir}: {missing}"
    for program in expected:
        assert (bin_dir / program).read_text().startswith(f"#!{SYS_PY}\n"), program


def test_grade_cohort_runs_from_the_install_space(ws):
    """grade_cohort.py is installed, and its default rubric with the library (package data)."""
    probe = "from cw1.cohort.rubric import load_rubric, DEFAULT_RUBRIC; print(load_rubric().total, DEFAULT_RUBRIC)"
    proc = _installed(ws, f"rosrun cw1 grade_cohort.py --help && {SYS_PY} -c '{probe}'")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "usage: grade_cohort.py" in proc.stdout
    total, path = proc.stdout.strip().splitlines()[-1].split()
    assert float(total) == 100
    assert Path(path).is_file() and ws / "install" in Path(path).parents, path


def _table(text):
    """{joint: [a, alpha, d, theta, polarity, offset]} from urdf_to_dh's printed table."""
    rows = {}
    for line in text.splitlines():
        m = re.match(r"^\s*\d+\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+([+-]\d)\s+(\S+)\s", line)
        if m:
            rows[m.group(1)] = [float(x) for x in m.group(2, 3, 4, 5, 6, 7)]
    return rows


def test_urdf_to_dh_runs_from_the_install_space(ws):
    proc = _installed(ws, 'rosrun cw1 urdf_to_dh.py "$(rospack find cw1)/urdf/youbot_arm.urdf.xacro" '
                          "--base base_link --tip arm_link_ee --samples 50 --seed 3")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "OK: DH FK equals the URDF FK" in proc.stdout
    got = _table(proc.stdout)
    source = urdf_dh.derive(str(REPO / "urdf" / "youbot_arm.urdf.xacro"), "base_link", "arm_link_ee")
    want = _table(urdf_dh.format_derivation(source))
    assert list(got) == list(want) and len(got) == 5
    np.testing.assert_allclose(np.array(list(got.values())), np.array(list(want.values())), rtol=0, atol=1e-9)


def test_launch_and_rosrun_from_the_install_space(ws):
    port = _free_port()
    master = f"http://127.0.0.1:{port}"
    log = ws / f"launch_{port}.log"
    probe = ws / "probe.py"
    probe.write_text(PROBE)
    setup = ws / "install" / "setup.bash"
    cmd = (f'source "{setup}" && roslaunch -p {port} cw1 cw1q5d.launch rviz:=false & '
           f'source "{setup}" && until rosnode list >/dev/null 2>&1; do sleep 0.2; done; '
           "exec rosrun cw1 cw1q4_node.py")
    with open(log, "w") as out:
        proc = subprocess.Popen(["bash", "-c", cmd], stdout=out, stderr=subprocess.STDOUT, cwd=ws,
                                env=_env(ws, ROS_MASTER_URI=master), start_new_session=True)
    try:
        quat = Rotation.from_euler("ZYX", [0.7, -0.4, 1.2]).as_quat()
        quat_arg = ",".join(repr(float(v)) for v in quat)
        result = _installed(ws, f'{SYS_PY} "{probe}" {",".join(FRAMES)} {quat_arg}',
                            timeout=150, ROS_MASTER_URI=master)
        text = log.read_text()
        assert result.returncode == 0, result.stderr[-3000:] + text[-3000:]
        got = json.loads(result.stdout.strip().splitlines()[-1])
        install = ws / "install"
        assert install == Path(got["cw1"]) or install in Path(got["cw1"]).parents, got["cw1"]
        assert sorted(got["frames"]) == sorted(FRAMES), text[-3000:]
        assert all(np.isfinite(v).all() for v in got["frames"].values())
        assert got["A6"] is False
        z, y, x = Rotation.from_quat(quat).as_euler("ZYX")
        np.testing.assert_allclose(got["xyz"], [x, y, z], rtol=0, atol=1e-12)
        # The programs that ran are the installed ones.
        for node, program in (("/fkine_5d", "cw1q5d_node.py"), ("/rotation_converter", "cw1q4_node.py")):
            cmdline = Path(f"/proc/{got['pids'][node]}/cmdline").read_bytes().split(b"\0")
            assert str(ws / "install" / "lib" / "cw1" / program).encode() in cmdline, (node, cmdline)
    finally:
        _stop_group(proc)


def _stop_group(proc, timeout=30.0):
    """SIGINT to the process group (roslaunch, its nodes, the rosrun node); SIGKILL what is left
    after `timeout` seconds."""
    os.killpg(proc.pid, signal.SIGINT)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        proc.poll()
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
