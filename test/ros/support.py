"""Helpers shared by the rostest scripts in this folder.

handshake: a ROS 1 connection is counted on the subscriber's side a moment before the
publisher adds it, so a message sent as soon as get_num_connections() says
"connected" can still be dropped - for /joint_states into a node, and again for
the node's /tf out to the test. `handshake` therefore sends probe messages, each
with a fresh stamp, until one of them has come all the way back; only then does
a test start sending the messages it checks.

child_env: the environment for a process a test starts itself (a node before its master, rviz,
the soak harness), independent of what the caller's shell had set; display_env the same for a
program on the test's own Xvfb (start_xvfb).
"""
import math
import os
import select
import signal
import subprocess
import time
import xmlrpc.client
from pathlib import Path

import numpy as np
import PyKDL
import rosgraph
import rospy


#: rosconsole's (and rospy's) default line format: severity first, then the time, then the text.
ROSCONSOLE_DEFAULT_FORMAT = "[${severity}] [${time}]: ${message}"

#: Variables of the caller that change where a ROS process binds, which names it takes or how
#: (and whether) it logs; a child of a test never inherits them.
CALLER_ONLY = ("ROS_HOSTNAME", "ROS_IPV6", "ROS_NAMESPACE", "ROSCONSOLE_CONFIG_FILE",
               "ROS_PYTHON_LOG_CONFIG_FILE", "PYTHONUTF8", "PYTHONWARNINGS", "PYTHONSTARTUP")


def child_env(**overrides):
    """os.environ for a child process, with the settings a test relies on made explicit.

    The ROS setup (ROS_PACKAGE_PATH, PYTHONPATH, ROS_MASTER_URI of the test's master, ...) is
    kept; CALLER_ONLY variables are dropped; ROS_IP = 127.0.0.1, rosconsole's default format,
    line-buffered rosconsole output and unbuffered UTF-8 Python output (a pipe or a log file is
    read while the child runs) are set; then ``overrides``.
    """
    env = {k: v for k, v in os.environ.items() if k not in CALLER_ONLY}
    env.update(ROS_IP="127.0.0.1", ROSCONSOLE_FORMAT=ROSCONSOLE_DEFAULT_FORMAT,
               ROSCONSOLE_STDOUT_LINE_BUFFERED="1", PYTHONUNBUFFERED="1", PYTHONIOENCODING="utf-8")
    env.update(overrides)
    return env


def handshake(send_probe, arrived, timeout=30.0, period=0.25):
    """Send probes until one arrives; return the list of probe stamps sent.

    send_probe(k) publishes probe number k (0, 1, ...) and returns its stamp;
    arrived(stamp) says whether its result has been received. Raises
    AssertionError after `timeout` seconds without an arrival.
    """
    deadline = rospy.get_time() + timeout
    stamps = []
    while not rospy.is_shutdown() and rospy.get_time() < deadline:
        stamps.append(send_probe(len(stamps)))
        wait_until = min(rospy.get_time() + period, deadline)
        while rospy.get_time() < wait_until:
            if arrived(stamps[-1]):
                return stamps
            rospy.sleep(0.01)
    raise AssertionError(f"no probe came back within {timeout} s ({len(stamps)} sent)")


def wait_until(condition, timeout, what, period=0.01):
    """Poll condition() on the wall clock; AssertionError naming `what` after `timeout` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(period)


def transform_is_finite(t):
    """True when every number of a geometry_msgs/TransformStamped is finite."""
    p, r = t.transform.translation, t.transform.rotation
    return all(math.isfinite(v) for v in (p.x, p.y, p.z, r.x, r.y, r.z, r.w))


def node_pid(name):
    """PID of a node, or None while it is not (or no longer) reachable.

    A relative ``name`` is resolved in this node's namespace (the launch's, which the caller's
    ROS_NAMESPACE may set)."""
    try:
        uri = rosgraph.Master(rospy.get_name()).lookupNode(rospy.resolve_name(name))
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
    except (rosgraph.MasterError, OSError):
        return None
    return pid if code == 1 else None


def kdl_frame_to_array(f):
    """PyKDL.Frame -> 4x4 numpy array."""
    T = np.eye(4)
    for i in range(3):
        for j in range(3):
            T[i, j] = f.M[i, j]
        T[i, 3] = f.p[i]
    return T


def transform_to_array(t):
    """geometry_msgs/Transform -> 4x4 numpy array (quaternion to matrix by PyKDL)."""
    r, p = t.rotation, t.translation
    return kdl_frame_to_array(PyKDL.Frame(PyKDL.Rotation.Quaternion(r.x, r.y, r.z, r.w),
                                          PyKDL.Vector(p.x, p.y, p.z)))


def pose(t):
    """geometry_msgs/Transform -> (position (3,), rotation matrix (3, 3)) as numpy arrays."""
    T = transform_to_array(t)
    return T[:3, 3], T[:3, :3]


def start_xvfb(log):
    """Start Xvfb on a display it picks; returns (Popen, ":N")."""
    rfd, wfd = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(wfd), "-screen", "0", "1280x800x24",
                             "-nolisten", "tcp", "-noreset"], pass_fds=(wfd,), stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    os.close(wfd)
    number = b""
    deadline = time.monotonic() + 20
    try:
        while not number.endswith(b"\n") and time.monotonic() < deadline:
            ready, _, _ = select.select([rfd], [], [], deadline - time.monotonic())
            chunk = os.read(rfd, 16) if ready else b""
            if not chunk:
                break
            number += chunk
    finally:
        os.close(rfd)
    if not number.endswith(b"\n"):
        proc.kill()
        raise AssertionError(f"Xvfb did not report a display number (status {proc.poll()})")
    return proc, ":" + number.decode().strip()


def stop(proc):
    if proc is not None and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


#: Variables of the caller's desktop session that would send a Qt program elsewhere than Xvfb.
DESKTOP_ONLY = ("WAYLAND_DISPLAY", "XAUTHORITY", "QT_QPA_PLATFORMTHEME", "QT_SCALE_FACTOR",
                "QT_PLUGIN_PATH")


def display_env(display, tmp, **overrides):
    """child_env for a program on the test's Xvfb `display`: software OpenGL, Qt on X11, a
    runtime folder of its own under `tmp`, none of the caller's desktop settings."""
    runtime = Path(tmp) / "runtime"
    runtime.mkdir(mode=0o700, exist_ok=True)
    env = child_env(DISPLAY=display, LIBGL_ALWAYS_SOFTWARE="1", XDG_RUNTIME_DIR=str(runtime),
                    QT_QPA_PLATFORM="xcb", **overrides)
    for key in DESKTOP_ONLY:
        env.pop(key, None)
    return env


def stop_roslaunch(proc):
    """End a roslaunch started with start_new_session=True: SIGINT (it stops its nodes), then
    SIGKILL to its whole process group after 20 s."""
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)
