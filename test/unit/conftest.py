"""The ROS-free selection of the unit tests: ``pytest --ros-free`` (what ``make test-noetic`` runs).

Without ``--ros-free`` nothing here changes a run. With it, every test of test/unit is collected
(a new test file is in the selection by itself) except:

* the files of NOT_ROS_FREE, which need the catkin workspace, env.sh or Debian's ROS programs
  without importing a ROS module (each with its reason; an entry naming no file is an error, so
  the list cannot go stale);
* tests and files that stop at a module only Debian or the catkin workspace has (DEBIAN_ONLY:
  rospy, rosbag, PyKDL, the generated cw1.srv, ...): importing one is reported as a skip that
  names the module, at collection or in the test. An import of one by the library ``cw1/``
  stays an error: the library must run without ROS.

The excluded files and the Debian-only modules are printed in the run's header; each skip is in
pytest's summary with its reason (``-ra``).
"""
import os
import re

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
LIBRARY = os.path.join(os.path.dirname(os.path.dirname(HERE)), "cw1") + os.sep

#: Test files that need ROS without importing a ROS module at their top: file name -> reason.
NOT_ROS_FREE = {
    "test_docs.py": "runs the documentation's commands in an env.sh shell (catkin workspace, roscore)",
    "test_env_exposure.py": "sources env.sh (the catkin workspace) and starts rospy's XML-RPC server",
    "test_bench_smoke.py": "runs the benchmarks in an env.sh shell (catkin workspace, ROS nodes)",
    "test_catkin_install.py": "builds and runs a catkin install space (catkin_make, rospy)",
    "test_cohort_sandbox.py": "the grader's bubblewrap sandbox around Debian's venv and the workspace",
}

_ROS = "ROS 1: Debian's packages and the catkin workspace"
#: Modules only Debian's ROS 1 packages or the catkin workspace provide: top-level name -> where from.
DEBIAN_ONLY = dict(
    {name: _ROS for name in (
        "rospy", "rosbag", "rosgraph", "roslib", "rospkg", "genpy", "genmsg", "roslaunch", "rostest",
        "rosunit", "rosservice", "rostopic", "rosnode", "rosparam", "rosmaster", "tf", "tf2_ros",
        "tf2_py", "tf2_msgs", "std_msgs", "std_srvs", "geometry_msgs", "sensor_msgs", "rosgraph_msgs",
        "visualization_msgs", "catkin", "catkin_pkg", "joint_state_publisher_gui", "python_qt_binding",
        "cw1.srv", "cw1.msg")},
    PyKDL="Debian's python3-pykdl; PyPI has no PyKDL for Python 3.8",
)

_NO_MODULE = re.compile(r"No module named '([\w.]+)'")
_LIBRARY_FRAME = re.compile(r"(?m)^(?:\S*/)?cw1/[\w/]+\.py:\d+: in ")


def pytest_addoption(parser):
    parser.addoption("--ros-free", action="store_true", default=False,
                     help="run only what needs no ROS (make test-noetic): see test/unit/conftest.py")


def _ros_free(config):
    return config.getoption("--ros-free")


def pytest_configure(config):
    if not _ros_free(config):
        return
    stale = sorted(name for name in NOT_ROS_FREE if not os.path.isfile(os.path.join(HERE, name)))
    if stale:
        raise pytest.UsageError("test/unit/conftest.py NOT_ROS_FREE names files that do not exist: "
                                + ", ".join(stale))


def pytest_report_header(config):
    if not _ros_free(config):
        return None
    lines = ["ROS-free run: %d files not collected (NOT_ROS_FREE in test/unit/conftest.py):" % len(NOT_ROS_FREE)]
    lines += ["  %s: %s" % item for item in sorted(NOT_ROS_FREE.items())]
    lines.append("  and a test or file that imports one of these is skipped, naming it: "
                 + ", ".join(sorted(DEBIAN_ONLY)))
    return lines


def pytest_ignore_collect(collection_path, config):
    if _ros_free(config) and os.path.dirname(str(collection_path)) == HERE:
        return os.path.basename(str(collection_path)) in NOT_ROS_FREE or None
    return None


def _debian_only(name):
    """The reason of a module only Debian's ROS has, or None; name as in ModuleNotFoundError.name."""
    for key in (name, name.partition(".")[0]):
        if key in DEBIAN_ONLY:
            return "needs %s (%s)" % (key, DEBIAN_ONLY[key])
    if name.startswith(("cw1.srv", "cw1.msg")):
        return "needs %s (%s)" % (name, _ROS)
    return None


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    report = outcome.get_result()
    if not (report.failed and isinstance(collector, pytest.Module) and _ros_free(collector.config)):
        return
    text = str(report.longrepr)
    missing = _NO_MODULE.findall(text)
    reason = _debian_only(missing[-1]) if missing else None
    if reason is None or _LIBRARY_FRAME.search(text):
        return
    report.outcome = "skipped"
    report.longrepr = (str(collector.path), 0, "Skipped: not ROS-free: " + reason)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    excinfo = call.excinfo
    if (excinfo is None or not _ros_free(item.config) or not excinfo.errisinstance(ModuleNotFoundError)
            or report.outcome != "failed"):
        return
    reason = _debian_only(excinfo.value.name or "")
    if reason is None or any(str(entry.path).startswith(LIBRARY) for entry in excinfo.traceback):
        return
    report.outcome = "skipped"
    report.longrepr = (str(item.path), item.location[1] or 0, "Skipped: not ROS-free: " + reason)
