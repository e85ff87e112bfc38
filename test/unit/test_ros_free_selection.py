"""Tests of the ROS-free selection (test/unit/conftest.py, ``pytest --ros-free``, make test-noetic).

Each runs pytest as a subprocess on a small tree written here: a copy of the real conftest.py, a
library ``cw1/`` and test files. ``rospy`` is made missing by a module on the path that raises the
ModuleNotFoundError Python raises for a module that is not there (so the tests mean the same
where Debian's rospy is installed and where it is not).
"""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import NOT_ROS_FREE

CONFTEST = Path(__file__).with_name("conftest.py")
MISSING_ROSPY = "raise ModuleNotFoundError(\"No module named 'rospy'\", name='rospy')\n"


def make_tree(root):
    (root / "shadow").mkdir()
    (root / "shadow" / "rospy.py").write_text(MISSING_ROSPY)
    (root / "cw1").mkdir()
    (root / "cw1" / "__init__.py").write_text("")
    (root / "cw1" / "uses_ros.py").write_text("import rospy\n")
    unit = root / "test" / "unit"
    unit.mkdir(parents=True)
    shutil.copy(CONFTEST, unit / "conftest.py")
    for name in NOT_ROS_FREE:
        (unit / name).write_text("def test_not_collected():\n    assert False\n")
    (unit / "test_top_import.py").write_text("import rospy\n\ndef test_never():\n    pass\n")
    (unit / "test_mixed.py").write_text(
        "def test_plain():\n    assert 1 + 1 == 2\n\n"
        "def test_imports_ros():\n    import rospy  # noqa: F401\n\n"
        "def test_other_missing_module():\n    import no_such_module_here  # noqa: F401\n\n"
        "def test_fails():\n    assert 1 + 1 == 3\n")
    (unit / "test_library_imports_ros.py").write_text("import cw1.uses_ros  # noqa: F401\n\ndef test_x():\n    pass\n")
    return unit


def run(root, *args):
    env = {"HOME": os.environ.get("HOME", "/tmp"), "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
           "PYTHONPATH": os.pathsep.join([str(root / "shadow"), str(root)])}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-rA", "--rootdir", str(root),
                           "--continue-on-collection-errors", *args, "test/unit"], cwd=str(root), env=env, capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout + proc.stderr


def outcomes(text):
    """{test id: outcome} from pytest's -rA short summary lines."""
    found = {}
    for outcome, where in re.findall(r"(?m)^(PASSED|FAILED|ERROR|SKIPPED)(?: \[\d+\])? (\S+)", text):
        found[where.rstrip(":")] = outcome
    return found


def test_ros_free_selection(tmp_path):
    make_tree(tmp_path)
    code, text = run(tmp_path, "--ros-free")
    got = outcomes(text)
    assert code == 1, text                                          # test_fails and the library import
    assert got["test/unit/test_mixed.py::test_plain"] == "PASSED"
    assert got["test/unit/test_mixed.py::test_fails"] == "FAILED"
    assert got["test/unit/test_mixed.py::test_other_missing_module"] == "FAILED"   # not a ROS module
    assert re.search(r"SKIPPED \[1\] test/unit/test_mixed.py:\d+: not ROS-free: needs rospy", text), text
    assert re.search(r"SKIPPED \[1\] test/unit/test_top_import.py:\d+: not ROS-free: needs rospy", text), text
    assert got["test/unit/test_library_imports_ros.py"] == "ERROR"  # the library must not need ROS
    assert "test_not_collected" not in text
    for name, reason in NOT_ROS_FREE.items():
        assert "  %s: %s" % (name, reason) in text                 # the header names each, with its reason


def test_without_ros_free_nothing_changes(tmp_path):
    make_tree(tmp_path)
    code, text = run(tmp_path)
    got = outcomes(text)
    assert code == 1, text
    assert got["test/unit/test_top_import.py"] == "ERROR"
    assert got["test/unit/test_mixed.py::test_imports_ros"] == "FAILED"
    assert "ROS-free run" not in text and "test_not_collected" in text


def test_an_exclusion_naming_no_file_is_an_error(tmp_path):
    unit = make_tree(tmp_path)
    (unit / sorted(NOT_ROS_FREE)[0]).unlink()
    code, text = run(tmp_path, "--ros-free")
    assert code == 4, text                                          # pytest's usage error
    assert "NOT_ROS_FREE names files that do not exist: " + sorted(NOT_ROS_FREE)[0] in text
