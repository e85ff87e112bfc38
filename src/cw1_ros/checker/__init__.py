"""check_submission: grade a coursework-1 submission's running nodes against the reference.

What is right is decided by :mod:`cw1.checking` (no ROS); this module talks to the master: it
starts the submission's nodes if asked (``--launch`` / ``--run``), calls the rotation services
(their srv classes loaded by type name from the caller's workspace), publishes ``/joint_states``
and reads the tf frames at the stamps it sent, then writes a table on stdout, and optionally a
JUnit XML file and a Markdown report.  The manual page is docs/checking.md.

Exit status: 0 every check passed (advice does not count), 1 some check failed, 2 it could not
check (no master, nothing found, bad options, a srv class that cannot be loaded), with the reason
on stderr.
"""
import argparse
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import xml.etree.ElementTree as ET
from urllib.parse import urlparse

import numpy as np

from cw1 import checking as ck
from cw1.models import JOINT_NAMES, YOUBOT_5D

__all__ = ["main", "parse_args", "CannotCheck", "Processes", "write_junit", "write_report",
           "format_table", "exit_status"]

EXIT_OK, EXIT_FAILED, EXIT_CANNOT = 0, 1, 2
NODE_NAME = "check_submission"
DEFAULT_PATTERNS = (("5b", "arm5b_link_{i}"), ("5d", "arm5d_link_{i}"), (None, "A{i}"))
# A service that leaves this many calls in a row unanswered is not asked the remaining cases.
MAX_TIMEOUTS = 3
# Gripper finger positions sent with every joint state [m] (within the URDF stroke).
GRIPPER_POSITIONS = (0.0113, 0.0071)


class CannotCheck(Exception):
    """The checker cannot check (exit status 2); the message is the reason."""


# --------------------------------------------------------------------------------------------
# options
# --------------------------------------------------------------------------------------------
def parse_args(argv=None):
    p = argparse.ArgumentParser(
        prog="check_submission.py",
        description="Check a coursework-1 submission (Q4 rotation services, Q5b/Q5d tf frames) "
                    "against the reference, the way a marker would. Without --q4/--q5b/--q5d it "
                    "checks whatever it finds on the ROS master.",
        epilog="Exit status: 0 all checks passed, 1 some failed, 2 could not check. See docs/checking.md.")
    p.add_argument("--q4", action="store_true", help="check the rotation services")
    p.add_argument("--q5b", action="store_true", help="check the 5b frames (simplified arm)")
    p.add_argument("--q5d", action="store_true", help="check the 5d frames (youBot URDF arm)")
    p.add_argument("--zyx-service", default="/quat2zyx", metavar="NAME", help="default /quat2zyx")
    p.add_argument("--rodrigues-service", default="/quat2rodrigues", metavar="NAME",
                   help="default /quat2rodrigues")
    p.add_argument("--rotmat-service", default="/rotmat2quat", metavar="NAME",
                   help="checked when advertised (default /rotmat2quat)")
    p.add_argument("--frames", action="append", default=[], metavar="[5b=|5d=]PATTERN",
                   help="frame names, {i} = 1..5 (e.g. 'A{i}'); prefix 5b= or 5d= when both are checked")
    p.add_argument("--base-frame", default="base_link", help="parent frame (default base_link)")
    p.add_argument("--joint-states", default="/joint_states", metavar="TOPIC",
                   help="topic the checker publishes on (default /joint_states)")
    p.add_argument("--launch", action="append", default=[], metavar='"roslaunch PKG FILE"',
                   help="start this command before checking and stop it after (repeatable)")
    p.add_argument("--run", action="append", default=[], metavar='"rosrun PKG NODE"',
                   help="start this command before checking and stop it after (repeatable)")
    p.add_argument("--junit", metavar="FILE", help="write JUnit XML, one test case per check")
    p.add_argument("--report", metavar="FILE.md", help="write a Markdown report")
    p.add_argument("--timeout", type=float, default=2.0, metavar="S",
                   help="seconds per service call and per joint state's frames (default 2)")
    p.add_argument("--wait", type=float, default=20.0, metavar="S",
                   help="seconds to wait for the master, services and frames to appear (default 20)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random cases (default 0)")
    p.add_argument("--urdf", metavar="FILE", help="reference URDF/xacro (default: this package's youBot xacro)")
    args = p.parse_args(argv)
    if not (args.timeout > 0 and args.wait > 0):
        p.error("--timeout and --wait must be positive")
    for cmd in args.launch + args.run:
        if not shlex.split(cmd):
            p.error("empty --launch/--run command")
    args.patterns = {}
    for spec in args.frames:
        key, _, pat = spec.partition("=") if spec[:3] in ("5b=", "5d=") else (None, "", spec)
        if "{i}" not in pat:
            p.error("--frames %r: the pattern needs {i} where the frame number goes" % spec)
        if key is None:
            asked = [q for q, on in (("5b", args.q5b), ("5d", args.q5d)) if on]
            if len(asked) != 1:
                p.error("--frames %r: say 5b=PATTERN or 5d=PATTERN (with exactly one of --q5b/--q5d "
                        "a bare pattern is enough)" % spec)
            key = asked[0]
        args.patterns[key] = pat.lstrip("/")
    args.explicit = args.q4 or args.q5b or args.q5d
    return args


# --------------------------------------------------------------------------------------------
# processes of --launch / --run
# --------------------------------------------------------------------------------------------
class Processes:
    """The commands of --launch/--run, each in its own process group, output to a log file."""

    def __init__(self):
        self.items = []     # (command, Popen, log path)
        self.keep_logs = False
        self._dir = None

    def cleanup(self):
        """Remove the log files, unless keep_logs (a process ended early: its log is reported)."""
        if self._dir is not None and not self.keep_logs:
            shutil.rmtree(self._dir, ignore_errors=True)

    def start(self, command):
        if self._dir is None:
            self._dir = tempfile.mkdtemp(prefix="check_submission_")
        log = os.path.join(self._dir, "process_%d.log" % len(self.items))
        with open(log, "wb") as out:
            try:
                proc = subprocess.Popen(shlex.split(command), stdout=out, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, start_new_session=True)
            except OSError as exc:
                raise CannotCheck("cannot start %r: %s" % (command, exc)) from None
        self.items.append((command, proc, log))

    def exited(self):
        """[(command, exit status, log)] of the processes that have ended."""
        return [(c, p.returncode, log) for c, p, log in self.items if p.poll() is not None]

    def stop(self, grace=8.0):
        """Last started first (the nodes before a master the checker started): SIGINT to the
        process group (roslaunch and rospy shut down cleanly on it), then SIGTERM, then SIGKILL
        while it still runs."""
        for _, p, _ in reversed(self.items):
            for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 2.0)):
                if p.poll() is not None:
                    break
                try:
                    os.killpg(p.pid, sig)
                except (ProcessLookupError, PermissionError):
                    pass
                try:
                    p.wait(wait)
                except subprocess.TimeoutExpired:
                    pass


# --------------------------------------------------------------------------------------------
# ROS helpers
# --------------------------------------------------------------------------------------------
def _master():
    import rosgraph
    return rosgraph.Master("/" + NODE_NAME)


def _master_online():
    import rosgraph
    return rosgraph.is_master_online()


def _poll(condition, timeout, period=0.05):
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value or time.monotonic() >= deadline:
            return value
        time.sleep(period)


def _service_type(name):
    import rosservice
    try:
        return rosservice.get_service_type(name)
    except Exception:       # rosservice raises its own errors for a vanished node
        return None


def _package_path():
    """The cw1 package directory (installed share/cw1 or the source tree)."""
    try:
        import rospkg
        return rospkg.RosPack().get_path("cw1")
    except Exception:
        return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _call(proxy, request, timeout):
    """(response, None) or (None, why) for one service call with a timeout."""
    import rospy
    box = {}

    def run():
        try:
            box["response"] = proxy.call(request)
        except rospy.ServiceException as exc:
            # rospy quotes the node's message as bytes: b'error processing request: ...'
            box["error"] = "service error: %s" % re.sub(r"""\bb(['"])(.*)\1""", r"\2", str(exc))
        except Exception as exc:          # serialisation errors, vanished connections
            box["error"] = "call failed: %s: %s" % (type(exc).__name__, exc)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout)
    if t.is_alive():
        return None, "no answer within %g s" % timeout
    if "error" in box:
        return None, box["error"]
    return box["response"], None


# --------------------------------------------------------------------------------------------
# Q4
# --------------------------------------------------------------------------------------------
_SERVICES = (
    # key, option attribute, request role, response role, library service name
    ("zyx", "zyx_service", "quaternion", "zyx", "quat2zyx"),
    ("rodrigues", "rodrigues_service", "quaternion", "vector", "quat2rodrigues"),
    ("rotmat", "rotmat_service", "matrix", "quaternion", "rotmat2quat"),
)


def check_service(name, req_role, res_role, kind, args):
    """Checks of one rotation service that is advertised as ``name``."""
    import roslib.message
    import rospy
    part = "Q4 %s" % name
    srv_type = _service_type(name)
    if not srv_type:
        return [ck.Check(part, "service", ck.FAIL, "%s is not advertised (or its node died)" % name)]
    try:
        cls = roslib.message.get_service_class(srv_type)
    except Exception as exc:
        cls, why = None, str(exc)
    else:
        why = ""
    if cls is None:
        return [ck.Check(part, "service", ck.ERROR,
                         "cannot load the srv type %s%s: build the submission's workspace and source "
                         "its devel/setup.bash before running the checker" % (srv_type, ": " + why if why else ""))]
    req_fields = list(zip(cls._request_class.__slots__, cls._request_class._slot_types))
    res_fields = list(zip(cls._response_class.__slots__, cls._response_class._slot_types))
    try:
        lin = ck.map_layout(req_fields, req_role, "request of %s" % srv_type)
        lout = ck.map_layout(res_fields, res_role, "response of %s" % srv_type)
    except ck.LayoutError as exc:
        return [ck.Check(part, "field layout", ck.FAIL, str(exc))]
    checks = [ck.Check(part, "field layout", ck.PASS,
                       "%s: request %s; response %s" % (srv_type, lin.text, lout.text))]
    cases = ck.quaternion_cases(args.seed) if req_role == "quaternion" else ck.matrix_cases(args.seed)
    proxy = rospy.ServiceProxy(name, cls)
    answers = []
    timeouts = 0
    for case in cases:
        if timeouts >= MAX_TIMEOUTS:
            answers.append("not asked: %d calls in a row got no answer" % timeouts)
            continue
        request = cls._request_class()
        lin.fill(request, case.value)
        response, why = _call(proxy, request, args.timeout)
        timeouts = timeouts + 1 if why is not None and why.startswith("no answer") else 0
        if why is None:
            try:
                answers.append(lout.read(response))
            except ValueError as exc:
                answers.append("unusable response: %s" % exc)
        else:
            answers.append(why)
    checks += ck.grade_rotation_service(kind, part, cases, answers)
    return checks


def check_q4(args, explicit):
    checks = []
    for key, attr, req_role, res_role, kind in _SERVICES:
        name = getattr(args, attr)
        present = bool(_service_type(name))
        if not present and (key == "rotmat" or not explicit):
            continue        # rotmat2quat only when present; without --q4 only what is there
        checks += _guarded("Q4 %s" % name, check_service, name, req_role, res_role, kind, args)
    return checks


def _guarded(part, function, *args):
    """function(*args), or one ERROR check naming the exception: a submission never makes the
    checker crash."""
    try:
        return function(*args)
    except (CannotCheck, KeyboardInterrupt):
        raise
    except Exception as exc:
        import traceback
        traceback.print_exc()
        return [ck.Check(part, "checker", ck.ERROR, "internal error while checking: %s: %s"
                         % (type(exc).__name__, exc))]


# --------------------------------------------------------------------------------------------
# Q5
# --------------------------------------------------------------------------------------------
class TfRecorder:
    """/tf and /tf_static into a tf2 buffer, with every transform's stamp and arrival kept."""

    def __init__(self):
        import rospy
        import tf2_ros
        from tf2_msgs.msg import TFMessage
        self.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(3600.0), debug=False)
        self.cond = threading.Condition()
        self.messages = 0           # /tf messages received
        self.arrivals = 0           # transforms received
        self.by_frame = {}          # child -> list of (arrival, message number, (secs, nsecs), transform)
        self.nonfinite = []         # (child, stamp) of transforms with NaN/inf numbers
        self._subs = [rospy.Subscriber("/tf", TFMessage, self._cb, queue_size=1000, tcp_nodelay=True),
                      rospy.Subscriber("/tf_static", TFMessage, self._cb_static, queue_size=100)]

    def _cb(self, msg, static=False):
        with self.cond:
            self.messages += 1
            for t in msg.transforms:
                self.arrivals += 1
                child = t.child_frame_id.lstrip("/")
                p, r = t.transform.translation, t.transform.rotation
                stamp = (t.header.stamp.secs, t.header.stamp.nsecs)
                if not all(math.isfinite(v) for v in (p.x, p.y, p.z, r.x, r.y, r.z, r.w)):
                    self.nonfinite.append((child, stamp))
                    continue
                self.by_frame.setdefault(child, []).append((self.arrivals, self.messages, stamp, t))
                try:
                    if static:
                        self.buffer.set_transform_static(t, "check_submission")
                    else:
                        self.buffer.set_transform(t, "check_submission")
                except Exception:   # tf2 rejects malformed transforms: judged elsewhere
                    pass
            self.cond.notify_all()

    def _cb_static(self, msg):
        self._cb(msg, static=True)

    def frames(self):
        with self.cond:
            return set(self.by_frame)

    def wait(self, condition, timeout):
        deadline = time.monotonic() + timeout
        with self.cond:
            while True:
                value = condition()
                remaining = deadline - time.monotonic()
                if value or remaining <= 0:
                    return value
                self.cond.wait(min(remaining, 0.05))

    def at_stamp(self, frame, stamp):
        return [r for r in self.by_frame.get(frame, ()) if r[2] == stamp]

    def after(self, frame, arrival):
        return [r for r in self.by_frame.get(frame, ()) if r[0] > arrival]


class JointStateSender:
    def __init__(self, topic, seed):
        import rospy
        from sensor_msgs.msg import JointState
        self._JointState = JointState
        self.pub = rospy.Publisher(topic, JointState, queue_size=100, tcp_nodelay=True)
        self.topic = self.pub.resolved_name
        self.seed = seed
        self.count = 0
        self._last = 0

    def stamp(self):
        import rospy
        ns = max(time.time_ns(), self._last + 1000)
        self._last = ns
        return rospy.Time(ns // 1000000000, ns % 1000000000)

    def send(self, q, names=None, positions=None):
        """Publish arm reading q (5,) with the gripper joints, names in a shuffled order; returns
        (stamp as (secs, nsecs), names, positions)."""
        msg = self._JointState()
        msg.header.stamp = self.stamp()
        if names is None:
            names = ck.joint_state_order(self.count, self.seed)
            values = dict(zip(JOINT_NAMES, (float(v) for v in q)))
            values.update(zip(ck.GRIPPER_JOINTS, GRIPPER_POSITIONS))
            positions = [values[n] for n in names]
        msg.name = list(names)
        msg.position = [float(v) for v in positions]
        self.count += 1
        self.pub.publish(msg)
        return (msg.header.stamp.secs, msg.header.stamp.nsecs), list(names), list(positions)


def _find_patterns(seen, args, wanted):
    """{question: pattern} for the frame sets present in ``seen`` (see DEFAULT_PATTERNS)."""
    def complete(pat):
        return all(pat.replace("{i}", str(i)) in seen for i in range(1, 6))
    found = {}
    for q in ("5b", "5d"):
        if q in args.patterns and complete(args.patterns[q]):
            found[q] = args.patterns[q]
    for q, pat in DEFAULT_PATTERNS:
        if q is not None and q not in found and q not in args.patterns and complete(pat):
            found[q] = pat
    generic = [pat for q, pat in DEFAULT_PATTERNS if q is None and complete(pat)]
    if generic:
        free = [q for q in wanted if q not in found and q not in args.patterns]
        if len(free) == 1:
            found[free[0]] = generic[0]
        elif free:
            found["?"] = generic[0]
    return found


def _lookup(recorder, base, frame, stamp_tuple):
    import rospy
    t = recorder.buffer.lookup_transform(base, frame, rospy.Time(*stamp_tuple))
    p, r = t.transform.translation, t.transform.rotation
    T = np.eye(4)
    T[:3, :3] = ck.rotations.quat_to_matrix((r.x, r.y, r.z, r.w))
    T[:3, 3] = (p.x, p.y, p.z)
    return T


def _frames_of(recorder, base, pattern, stamp=None, arrival=None):
    """(5, 4, 4) poses at the stamp sent, or (when stamps are not carried) at the stamp of the
    first transform of each frame that arrived after ``arrival``; (None, why) if missing."""
    out = []
    for i in range(1, 6):
        frame = pattern.replace("{i}", str(i))
        if arrival is None:
            at = stamp
        else:
            later = recorder.after(frame, arrival)
            if not later:
                return None, "no %s" % frame
            at = later[0][2]
        try:
            out.append(_lookup(recorder, base, frame, at))
        except Exception as exc:
            return None, "%s: %s" % (frame, exc)
    return np.array(out), ""


def _bag_paths(pkg):
    """(label, (N, 5)) arm readings of the bundled bags (by joint name)."""
    out = []
    try:
        import rosbag
    except ImportError:
        return out
    for name in ("youbot_5b.bag", "youbot_5d.bag"):
        path = os.path.join(pkg, "data", name)
        if not os.path.isfile(path):
            continue
        rows = []
        try:
            with rosbag.Bag(path) as bag:
                for _, msg, _ in bag.read_messages(topics=["/joint_states"]):
                    idx = {n: k for k, n in enumerate(msg.name)}
                    if all(j in idx for j in JOINT_NAMES):
                        rows.append([msg.position[idx[j]] for j in JOINT_NAMES])
        except Exception:
            continue
        if rows:
            out.append(("bag %s" % name, np.array(rows)))
    return out


def check_q5(args, explicit, processes):
    """Checks of the tf frames (5b, 5d or both, whatever is requested or found)."""
    import rospy
    wanted = [q for q, on in (("5b", args.q5b), ("5d", args.q5d)) if on] if explicit else ["5b", "5d"]
    checks = []
    arm = None
    if "5d" in wanted:
        urdf = args.urdf or os.path.join(_package_path(), "urdf", "youbot_arm.urdf.xacro")
        try:
            arm = ck.reference_arm(urdf)
        except (ValueError, ImportError, OSError) as exc:
            if explicit:
                return [ck.Check("Q5d", "reference", ck.ERROR, "cannot read the reference URDF %s: %s" % (urdf, exc))]
            wanted.remove("5d")
    recorder = TfRecorder()
    sender = JointStateSender(args.joint_states, args.seed)
    master = _master()

    def subscribers():
        try:
            state = master.getSystemState()
        except Exception:
            return []
        for topic, nodes in state[1]:
            if topic == sender.topic:
                return [n for n in nodes if n != rospy.get_name()]
        return []

    listeners = _poll(subscribers, args.wait if explicit else 2.0)
    if not listeners:
        if explicit:
            return [ck.Check("Q5%s" % q, "frames found", ck.FAIL,
                             "no node subscribes to %s" % sender.topic) for q in wanted]
        return []
    # handshake: probes (home reading) until a complete frame set appears
    probes = []
    found = {}
    deadline = time.monotonic() + args.wait
    need = set(wanted) if explicit else None
    while time.monotonic() < deadline:
        probes.append(sender.send(np.zeros(5))[0])
        recorder.wait(lambda: False, 0.2)
        found = _find_patterns(recorder.frames(), args, wanted)
        if (need is None and found) or (need is not None and need <= set(found)):
            break
    if need is None and found:          # something found: a moment for the rest
        recorder.wait(lambda: False, 0.5)
        found = _find_patterns(recorder.frames(), args, wanted)
    if "?" in found:
        # A{i} without a question: the home stack tells 5b from 5d
        pat = found.pop("?")
        F, _ = _frames_of(recorder, args.base_frame, pat,
                          arrival=0 if not recorder.at_stamp(pat.replace("{i}", "1"), probes[-1]) else None,
                          stamp=probes[-1])
        is_5b = F is not None and np.linalg.norm(F[4][:3, 3] - (0, 0, ck.HOME_STACK_5B[4])) < 0.01
        q = "5b" if is_5b else "5d"
        if q not in found and q in wanted:
            found[q] = pat
    other_pubs = _other_publishers(master, sender.topic)
    for q in wanted:
        if q not in found:
            if explicit:
                pat = args.patterns.get(q) or dict((k, v) for k, v in DEFAULT_PATTERNS if k)[q]
                seen = sorted(recorder.frames())
                checks.append(ck.Check("Q%s" % q, "frames found", ck.FAIL,
                                       "no frames %s (also tried A{i}) after %d joint states; frames seen: %s"
                                       % (pat, len(probes), ", ".join(seen) or "none")))
    questions = [q for q in wanted if q in found]
    if not questions:
        return checks
    carried = {q: any(recorder.at_stamp(found[q].replace("{i}", "1"), s) for s in probes) for q in questions}
    pkg = _package_path()
    # the URDF joint limits (those of the model derived from it when 5d is checked)
    lower, upper = (arm.chain.lower, arm.chain.upper) if arm is not None else (YOUBOT_5D.lower, YOUBOT_5D.upper)
    configs = ck.joint_configurations(lower, upper, _bag_paths(pkg), seed=args.seed)
    obs = {q: [] for q in questions}
    msgs_per_state = {q: [] for q in questions}
    missing = {q: [] for q in questions}
    silent = 0
    for label, qv in configs:
        with recorder.cond:
            arrival = recorder.arrivals
            before = recorder.messages
        stamp, names, positions = sender.send(qv)

        def ready():
            for q in questions:
                for i in range(1, 6):
                    f = found[q].replace("{i}", str(i))
                    if carried[q]:
                        if not recorder.at_stamp(f, stamp):
                            return False
                    elif not recorder.after(f, arrival):
                        return False
            return True

        # after MAX_TIMEOUTS readings in a row without frames a short wait is enough
        got = recorder.wait(ready, args.timeout if silent < MAX_TIMEOUTS else min(args.timeout, 0.3))
        silent = 0 if got else silent + 1
        for q in questions:
            F, why = _frames_of(recorder, args.base_frame, found[q], stamp=stamp,
                                arrival=None if carried[q] else arrival)
            if F is None:
                missing[q].append("%s: %s" % (label, why))
            obs[q].append((label, qv, F, (names, positions)))
            with recorder.cond:
                if carried[q]:
                    nums = {r[1] for i in range(1, 6) for r in recorder.at_stamp(found[q].replace("{i}", str(i)), stamp)}
                else:
                    nums = {r[1] for i in range(1, 6) for r in recorder.after(found[q].replace("{i}", str(i)), arrival)
                            if r[1] > before}
            if nums:
                msgs_per_state[q].append(len(nums))
    bad_input = _bad_joint_states(recorder, sender, found, questions, carried, args, processes)
    for q in questions:
        part = "Q%s %s" % (q, found[q])
        checks.append(ck.Check(part, "frames found", ck.PASS, "%s -> %s" % (
            args.base_frame, ", ".join(found[q].replace("{i}", str(i)) for i in range(1, 6)))))
        checks.append(_stamps_check(part, carried[q]))
        if missing[q]:
            checks.append(ck.Check(part, "frames for every joint state", ck.FAIL,
                                   "%d of %d joint states got no frames" % (len(missing[q]), len(configs)),
                                   [ck.Failure(m.split(":")[0], "", "no frames", "5 frames", m) for m in missing[q][:10]]))
        triples = [(lb, qq, F) for lb, qq, F, _ in obs[q]]
        graded = ck.grade_5b(part, triples) if q == "5b" else ck.grade_5d(part, arm, triples)
        notes = ck.diagnose_frames(q, obs[q], arm)
        for c in graded:
            if c.status != ck.PASS and notes:
                c.diagnosis = "; ".join(notes)
        checks += graded
        checks.append(_messages_check(part, msgs_per_state[q]))
        checks.append(bad_input[q])
        if other_pubs:
            checks.append(ck.Check(part, "other joint_states publishers", ck.ADVICE,
                                   "%s also publish %s: their joint states mix with the checker's "
                                   "(start the submission without joint_state_publisher)"
                                   % (", ".join(other_pubs), sender.topic)))
    return checks


def _other_publishers(master, topic):
    import rospy
    try:
        state = master.getSystemState()
    except Exception:
        return []
    for t, nodes in state[0]:
        if t == topic:
            return [n for n in nodes if n != rospy.get_name()]
    return []


def _stamps_check(part, carried):
    if carried:
        return ck.Check(part, "stamps", ck.PASS, "frames carry the stamp of the joint state they come from")
    return ck.Check(part, "stamps", ck.FAIL,
                    "no frame carries the stamp of the joint state it was computed from: the frames "
                    "were graded in order of arrival instead",
                    diagnosis="stamps from rospy.Time.now(), not the joint state's header.stamp (with a "
                              "bag or simulated time the frames then belong to the wrong moment)")


def _messages_check(part, counts):
    if not counts:
        return ck.Check(part, "tf messages per joint state", ck.ADVICE, "no /tf messages counted")
    mean = float(np.mean(counts))
    if max(counts) <= 1:
        return ck.Check(part, "tf messages per joint state", ck.PASS,
                        "one /tf message per joint state (one sendTransform([...]))")
    return ck.Check(part, "tf messages per joint state", ck.ADVICE,
                    "%.3g /tf messages per joint state: one sendTransform([t1, ..., t5]) per joint state "
                    "sends the frames of one reading together" % mean)


def _bad_joint_states(recorder, sender, found, questions, carried, args, processes):
    """Send a joint state without arm_joint_3 and one with a NaN, then a good one: advice on
    what the node does (skips, publishes, publishes NaN, crashes)."""
    names = [n for n in JOINT_NAMES if n != "arm_joint_3"] + list(ck.GRIPPER_JOINTS)
    with recorder.cond:
        arrival0, nonfinite0 = recorder.arrivals, len(recorder.nonfinite)
    s_missing = sender.send(None, names, [0.1, 0.2, 0.3, 0.4] + list(GRIPPER_POSITIONS))[0]
    nan_names = list(JOINT_NAMES) + list(ck.GRIPPER_JOINTS)
    s_nan = sender.send(None, nan_names, [0.1, float("nan"), -0.3, 0.4, 0.5] + list(GRIPPER_POSITIONS))[0]
    recorder.wait(lambda: False, 0.3)
    with recorder.cond:
        arrival1 = recorder.arrivals
    s_good = sender.send(np.full(5, 0.05))[0]

    def alive(q):
        f = found[q].replace("{i}", "1")
        return bool(recorder.at_stamp(f, s_good) if carried[q] else recorder.after(f, arrival1))

    recorder.wait(lambda: all(alive(q) for q in questions), args.timeout)
    out = {}
    with recorder.cond:
        nonfinite = recorder.nonfinite[nonfinite0:]
    dead = processes.exited()
    for q in questions:
        frames = [found[q].replace("{i}", str(i)) for i in range(1, 6)]
        part = "Q%s %s" % (q, found[q])
        notes = []
        if any(c in frames for c, _ in nonfinite):
            notes.append("published non-finite transforms for a joint state with a NaN")
        if carried[q]:
            if any(recorder.at_stamp(f, s_missing) for f in frames):
                notes.append("published frames for a joint state without arm_joint_3")
            if any(recorder.at_stamp(f, s_nan) for f in frames):
                notes.append("published frames for a joint state with a NaN position")
        elif any(r[0] <= arrival1 for f in frames for r in recorder.after(f, arrival0)):
            notes.append("published frames for a joint state without arm_joint_3 or with a NaN")
        if not alive(q):
            text = "stopped broadcasting after them (crashed?)"
            if dead:
                text += "; exited: " + ", ".join("%r (status %s, log %s)" % d for d in dead)
            notes.append(text)
        if notes:
            out[q] = ck.Check(part, "unusable joint states", ck.ADVICE,
                              "for a joint state without arm_joint_3 and one with a NaN the node " + "; ".join(notes)
                              + " (recommended: skip them with a throttled warning and go on)")
        else:
            out[q] = ck.Check(part, "unusable joint states", ck.PASS,
                              "a joint state without arm_joint_3 and one with a NaN were skipped; the node went on")
    return out


# --------------------------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------------------------
def exit_status(checks):
    if any(c.status == ck.ERROR for c in checks):
        return EXIT_CANNOT
    if any(c.status == ck.FAIL for c in checks):
        return EXIT_FAILED
    return EXIT_OK


def _counts(checks):
    return {s: sum(1 for c in checks if c.status == s) for s in (ck.PASS, ck.FAIL, ck.ADVICE, ck.ERROR)}


def format_table(checks):
    """The stdout table: one row per check, the diagnosis under failing rows."""
    w_part = max([4] + [len(c.part) for c in checks])
    w_name = max([5] + [len(c.name) for c in checks])
    lines = ["%-*s  %-*s  %-6s  %s" % (w_part, "PART", w_name, "CHECK", "STATUS", "DETAIL")]
    for c in checks:
        lines.append("%-*s  %-*s  %-6s  %s" % (w_part, c.part, w_name, c.name, c.status, c.summary))
        if c.diagnosis and c.status != ck.PASS:
            lines.append("%*s  -> %s" % (w_part + w_name + 10, "", c.diagnosis))
    n = _counts(checks)
    lines.append("%d checks: %d passed, %d failed, %d advice, %d could not be checked"
                 % (len(checks), n[ck.PASS], n[ck.FAIL], n[ck.ADVICE], n[ck.ERROR]))
    return "\n".join(lines)


def write_junit(path, checks, elapsed=0.0):
    """JUnit XML: one testcase per check; FAIL -> <failure>, ERROR -> <error>, advice in
    <system-out> of a passing test case."""
    n = _counts(checks)
    suite = ET.Element("testsuite", name="check_submission", tests=str(len(checks)),
                       failures=str(n[ck.FAIL]), errors=str(n[ck.ERROR]), skipped="0", time="%.3f" % elapsed)
    for c in checks:
        case = ET.SubElement(suite, "testcase", classname=c.part.replace(" ", "_"), name=c.name, time="0")
        body = "\n".join([c.summary] + ([c.diagnosis] if c.diagnosis else []) + c.details +
                         ["%s: given %s, answer %s, expected %s, %s %s" % (f.label, f.given, f.answer, f.expected,
                                                                           f.error, f.note) for f in c.failures])
        if c.status == ck.FAIL:
            ET.SubElement(case, "failure", message=c.summary, type="FAIL").text = body
        elif c.status == ck.ERROR:
            ET.SubElement(case, "error", message=c.summary, type="ERROR").text = body
        elif c.status == ck.ADVICE:
            ET.SubElement(case, "system-out").text = "ADVICE: " + body
    root = ET.Element("testsuites")
    root.append(suite)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


def _md(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def write_report(path, checks, command=""):
    """Markdown report: summary, feedback to paste, every failing case, advice, tolerances."""
    n = _counts(checks)
    out = ["# Coursework 1 check", ""]
    if command:
        out += ["Command: `%s`" % command, ""]
    out += ["%d checks: %d passed, %d failed, %d advice, %d could not be checked." % (
        len(checks), n[ck.PASS], n[ck.FAIL], n[ck.ADVICE], n[ck.ERROR]), "",
        "| part | check | status | detail |", "|---|---|---|---|"]
    for c in checks:
        out.append("| %s | %s | %s | %s |" % (_md(c.part), _md(c.name), c.status, _md(c.summary)))
    out += ["", "## Feedback", ""]
    bad = [c for c in checks if c.status in (ck.FAIL, ck.ERROR)]
    if not bad:
        out.append("Every check passed.")
    for c in bad:
        out.append("- **%s, %s**: %s%s" % (c.part, c.name, c.summary,
                                          (". Likely cause: %s." % c.diagnosis) if c.diagnosis else ""))
    advice = [c for c in checks if c.status == ck.ADVICE]
    if advice:
        out += ["", "Advice (not counted as failures):", ""]
        for c in advice:
            out.append("- %s, %s: %s%s" % (c.part, c.name, c.summary,
                                          (" (%s)" % c.diagnosis) if c.diagnosis else ""))
    failing = [c for c in checks if c.failures or (c.status != ck.PASS and c.details)]
    if failing:
        out += ["", "## Failing cases", ""]
    for c in failing:
        out += ["### %s: %s (%s)" % (c.part, c.name, c.status), ""]
        if c.diagnosis:
            out += ["Likely cause: %s." % c.diagnosis, ""]
        if c.failures:
            out += ["| case | input | answer | expected | error | note |", "|---|---|---|---|---|---|"]
            for f in c.failures:
                out.append("| %s | %s | %s | %s | %s | %s |" % tuple(_md(v) for v in (
                    f.label, f.given, f.answer, f.expected, f.error, f.note)))
            out.append("")
        if c.details:
            out += ["Worst errors:", ""] + ["- %s" % d for d in c.details] + [""]
    out += ["", "## Tolerances", "",
            "- Q4: |R(answer) - R(q)| <= %g per matrix entry; advice beyond %g; angle ranges with %g slack; "
            "tiny angles relative %g; rotmat2quat | |q| - 1 | <= %g." % (
                ck.ROT_TOL, ck.PRECISION_TOL, ck.RANGE_SLACK, ck.TINY_REL_TOL, ck.UNIT_TOL),
            "- Q5: positions %g m, angles %g rad." % (ck.POS_TOL, ck.ANG_TOL), ""]
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(out))


# --------------------------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------------------------
def _run(args, processes):
    import rospy
    import rosgraph
    uri = rosgraph.get_master_uri()
    if not _master_online() and args.run and not args.launch:
        # the nodes of --run need a master: start one on the port of ROS_MASTER_URI, stop it after
        port = urlparse(uri).port or 11311
        processes.start("roscore -p %d" % port)
        if not _poll(_master_online, args.wait, 0.2):
            raise CannotCheck("no ROS master at %s came up within %g s of starting roscore" % (uri, args.wait))
    for cmd in args.launch:
        processes.start(cmd)
    if not _master_online():
        if args.launch:
            if not _poll(_master_online, args.wait, 0.2):
                raise CannotCheck("no ROS master came up within %g s of starting %s"
                                  % (args.wait, ", ".join(map(repr, args.launch))))
        else:
            raise CannotCheck("no ROS master at %s: start roscore and the submission's nodes, or give "
                              "--launch / --run" % uri)
    for cmd in args.run:
        processes.start(cmd)
    rospy.init_node(NODE_NAME, anonymous=True, disable_signals=True, log_level=rospy.ERROR)
    checks = []
    if processes.items and not args.explicit:
        # whatever the commands start: wait for the first service or /joint_states subscriber
        def anything():
            if _service_type(args.zyx_service) or _service_type(args.rodrigues_service):
                return True
            try:
                subs = dict(_master().getSystemState()[1])
            except Exception:
                return False
            return bool([n for n in subs.get(rospy.names.resolve_name(args.joint_states), [])
                         if n != rospy.get_name()])
        _poll(anything, args.wait, 0.2)
    if args.q4 or not args.explicit:
        if processes.items and args.q4:
            names = [args.zyx_service, args.rodrigues_service]
            _poll(lambda: all(_service_type(s) for s in names), args.wait, 0.2)
            _poll(lambda: _service_type(args.rotmat_service), 0.5, 0.1)
        checks += check_q4(args, args.q4)
    if args.q5b or args.q5d or not args.explicit:
        checks += _guarded("Q5", check_q5, args, args.explicit, processes)
    for cmd, status, log in processes.exited():
        processes.keep_logs = True
        checks.append(ck.Check("processes", cmd, ck.ADVICE,
                               "ended before the checks were done (status %s): %s (output: %s)"
                               % (status, _last_line(log), log)))
    if not checks:
        raise CannotCheck("nothing to check: no %s / %s services and no frames (arm5b_link_{i}, "
                          "arm5d_link_{i}, A{i}) found on the master" % (args.zyx_service, args.rodrigues_service))
    return checks


def _last_line(path):
    """The last non-empty line of a log file ("" if none)."""
    try:
        with open(path, "rb") as fh:
            lines = [ln.strip() for ln in fh.read()[-4000:].decode("utf-8", "replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def main(argv=None):
    """The check_submission.py program; returns the exit status."""
    args = parse_args(argv)
    processes = Processes()
    started = time.monotonic()
    command = " ".join(shlex.quote(a) for a in ["check_submission.py"] + list(sys.argv[1:] if argv is None else argv))
    try:
        checks = _run(args, processes)
    except CannotCheck as exc:
        sys.stderr.write("check_submission: could not check: %s\n" % exc)
        checks = [ck.Check("checker", "setup", ck.ERROR, str(exc))]
    except KeyboardInterrupt:
        sys.stderr.write("check_submission: interrupted\n")
        checks = [ck.Check("checker", "setup", ck.ERROR, "interrupted")]
    finally:
        try:
            import rospy
            if rospy.core.is_initialized():
                rospy.signal_shutdown("check_submission done")
        except ImportError:
            pass
        processes.stop()
    print(format_table(checks))
    processes.cleanup()
    if args.junit:
        write_junit(args.junit, checks, time.monotonic() - started)
    if args.report:
        write_report(args.report, checks, command)
    return exit_status(checks)
