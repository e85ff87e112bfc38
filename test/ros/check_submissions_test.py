#!/usr/bin/python3
"""check_submission.py on fixture submissions (included by check_submissions.test).

test/fixtures/submissions holds stacks in the course template's layout (cw1q4, cw1q4_srv,
cw1q5) with several srv layouts, and node programs that each carry one pattern real submissions
show (README.md there).  Each stack is copied into a temporary catkin workspace and built there
(never with this package).  A check runs three node programs at once, one per part, the way a
marker runs a submission; each test asserts, per part, the verdict, the check that fails or
advises and the words of its named cause (from the --json result and the report), not only the
exit status.  The stacks hold many variants of a node side by side, so a check runs with
--no-fallback (a marker checking one variant: a node that dies is missing with its error)
unless it asks for the checker's own fallback; cpp_layout (a C++ Q4 node beside a Python 2
leftover cw1q4_node.py) shows that one.

A Q5 part whose table is wrong gets a picture beside the report and the source line of each
wrong value in its causes: the test checks the PNG (its size read from its header), that its
caption names the report's causes, that the line named is the fixture's line holding the value
(found in the fixture's text here), and that the frames in the result are those the node sends:
the same node started again, the recorded readings published, its frames looked up with a tf2
listener.
"""
import json
import os
import re
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
import tf2_ros
from sensor_msgs.msg import JointState

from support import child_env, handshake, transform_to_array

PKG = "cw1"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CHECKER = os.path.join(ROOT, "scripts", "check_submission.py")
FIXTURES = os.path.join(ROOT, "test", "fixtures", "submissions")
STACKS = ("msgs_layout", "flat_layout", "float32_layout", "rows_layout", "cpp_layout")
Q4 = "q4=rosrun cw1q4 %s.py"
B = "q5b=rosrun cw1q5 %s.py"
D = "q5d=rosrun cw1q5 %s.py"
CORRECT = (Q4 % "cw1q4_node", B % "cw1q5b_node", D % "cw1q5d_node")
KINEMATICS = {"q5b": "5b geometry (a)", "q5d": "5d DH frames (a)"}
ROBUSTNESS = ("joints by name", "stamps", "tf messages per reading", "unusable joint states", "half-turn frames")
Q5_SOURCES = os.path.join(FIXTURES, "msgs_layout", "cw1q5", "src")
PICTURE_SIZE = (960, 720)
# the template's joint_state_publisher layout: the arm joints, then the gripper's (cw1.checking.q5)
TEMPLATE_JOINTS = ["arm_joint_%d" % i for i in range(1, 6)] + ["gripper_finger_joint_l", "gripper_finger_joint_r"]
GRIPPER_POSITIONS = [0.0113, 0.0071]


def source_line(program, text):
    """' — <program> line N: `<the line>`' for the one line of a fixture program that starts with
    text (leading spaces aside)."""
    with open(os.path.join(Q5_SOURCES, program), encoding="utf-8") as fh:
        found = [(i + 1, line.strip()) for i, line in enumerate(fh) if line.strip().startswith(text)]
    assert len(found) == 1, (program, text, found)
    return " — %s line %d: `%s`" % (program, found[0][0], found[0][1])


def png_size(path):
    """(width, height) from a PNG's header."""
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", path
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def build(stack, workspace):
    """Copy a fixture stack into a new workspace, make its node programs executable (CRLF for
    cw1q5b_node_crlf.py, as a Windows editor saves it), build it; returns the environment of its
    devel/setup.bash (with this test's master)."""
    src = os.path.join(workspace, "src")
    os.makedirs(src)
    for package in sorted(os.listdir(os.path.join(FIXTURES, stack))):
        shutil.copytree(os.path.join(FIXTURES, stack, package), os.path.join(src, package))
        scripts = os.path.join(src, package, "src")
        for name in os.listdir(scripts) if os.path.isdir(scripts) else ():
            path = os.path.join(scripts, name)
            if name == "cw1q5b_node_crlf.py":
                with open(path, "rb") as fh:
                    data = fh.read()
                with open(path, "wb") as fh:
                    fh.write(data.replace(b"\n", b"\r\n"))
            os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    log = os.path.join(workspace, "build.log")
    with open(log, "w") as out:
        rc = subprocess.call(["catkin_make", "-C", workspace, "-DPYTHON_EXECUTABLE=/usr/bin/python3",
                              "-DCATKIN_ENABLE_TESTING=OFF"], cwd=workspace, stdout=out, stderr=subprocess.STDOUT,
                             env=child_env())
    if rc != 0:
        with open(log) as fh:
            raise AssertionError("catkin_make of %s failed:\n%s" % (stack, fh.read()[-3000:]))
    dump = subprocess.run(["bash", "-c", 'source "$1/devel/setup.bash" && env -0', "bash", workspace],
                          stdout=subprocess.PIPE, check=True, env=child_env()).stdout.decode()
    env = dict(item.split("=", 1) for item in dump.split("\0") if "=" in item)
    base = child_env()
    for key in ("ROS_MASTER_URI", "ROS_IP", "PATH"):     # setup.bash may reset them
        env[key] = base[key]
    return env


def path_without_python():
    """A PATH with the system's program folders that hold no `python` program (or None when
    /usr/bin itself has one: python-is-python3)."""
    dirs = ["/usr/local/sbin", "/usr/local/bin", "/usr/sbin", "/usr/bin", "/sbin", "/bin"]
    if os.path.exists("/usr/bin/python"):
        return None
    return ":".join(d for d in dirs if not os.path.exists(os.path.join(d, "python")))


class CheckSubmissionsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="cw1_check_submissions_")
        cls.env = {stack: build(stack, os.path.join(cls.tmp, stack)) for stack in STACKS}
        cls.master = rosgraph.Master("/check_submissions_test")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    # --- running and reading a check -------------------------------------------------------
    def check(self, runs, stack="msgs_layout", options=(), env=None, name=None, fallback=False):
        """Run the checker on ``runs``; (exit status, output, {part: part dict}, report text).
        fallback: let the checker try the package's other programs by itself (else
        --no-fallback: the stacks hold many variants of each node side by side)."""
        name = name or "check_%d" % int(time.monotonic() * 1000)
        result, report = os.path.join(self.tmp, name + ".json"), os.path.join(self.tmp, name + ".md")
        args = [sys.executable, CHECKER, *options, "--timeout", "5", "--json", result, "--report", report,
                "--logs", os.path.join(self.tmp, name + "_logs")] + ([] if fallback else ["--no-fallback"])
        for r in runs:
            args += ["--run", r]
        proc = subprocess.run(args, env=env or self.env[stack], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, timeout=300)
        with open(result) as fh:
            data = json.load(fh)
        with open(report) as fh:
            text = fh.read()
        self.report, self.report_text = report, text
        self.assertEqual(data["exit_status"], proc.returncode, proc.stdout)
        self.out = proc.stdout + "\n" + text
        return proc.returncode, {p["part"]: p for p in data["parts"]}, data

    def assert_part(self, parts, key, verdict, statuses=None, words=None):
        """The part's verdict; statuses: {check: status} that must hold; words: {check: [words
        in its detail or cause]}.  With statuses given, every other check of the part passes."""
        self.assertIn(key, parts, self.out)
        part = parts[key]
        self.assertEqual(part["verdict"], verdict, self.out)
        got = {c["name"]: c for c in part["checks"]}
        for check, status in (statuses or {}).items():
            self.assertIn(check, got, self.out)
            self.assertEqual(got[check]["status"], status, "%s %s\n%s" % (key, check, self.out))
        if statuses is not None:
            others = {n: c["status"] for n, c in got.items() if n not in statuses and c["status"] != "pass"}
            self.assertEqual(others, {}, "%s: checks not expected to fail or advise\n%s" % (key, self.out))
        for check, ws in (words or {}).items():
            text = got[check]["detail"] + " " + got[check]["cause"]
            for w in ws:
                self.assertIn(w, text, "%s %s\n%s" % (key, check, self.out))
        return got

    def assert_picture(self, part):
        """The part's picture beside the report (<report stem>_<part>.png): its size, linked from
        the report, its caption opening with each of the part's causes, the source line left out
        (the picture is about frames).  Returns the caption lines."""
        name = os.path.basename(os.path.splitext(self.report)[0]) + "_%s.png" % part["part"]
        path = os.path.join(os.path.dirname(self.report), name)
        self.assertTrue(os.path.isfile(path), self.out)
        self.assertEqual(png_size(path), PICTURE_SIZE)
        self.assertIn("](%s)" % name, self.report_text)
        text = self.report_text
        caption = text[text.index("What the picture ([%s]" % name):].split("\n\n")[1].splitlines()
        for cause in part["table"]["causes"]:
            words = re.sub(r" — \S+ line \d+: `.*`$", "", cause)
            self.assertTrue(any(ln.startswith("- " + words) for ln in caption), "%s\n%s" % (cause, caption))
        return caption

    def assert_frames_sent(self, program, part, prefix="arm5b_link_"):
        """The frames of the result are those the node sends: the node started again (its joint
        states on a topic of this test's own), each recorded reading (home, the worst) published
        in the template's layout with a stamp, the frames at that stamp looked up with a tf2
        listener: the same origins and rotations within 1e-6."""
        if not rospy.core.is_initialized():
            rospy.init_node("check_submissions_frames", anonymous=True, disable_signals=True)
        topic = "/check_submissions_frames/joint_states"
        proc = subprocess.Popen(["rosrun", "cw1q5", program, "__name:=frames_again", "/joint_states:=" + topic],
                                env=self.env["msgs_layout"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        buffer = tf2_ros.Buffer(cache_time=rospy.Duration(1000.0))
        listener = tf2_ros.TransformListener(buffer)
        pub = rospy.Publisher(topic, JointState, queue_size=10)
        stamps = [3000.0]

        def send(q):
            stamps[0] += 1.0
            msg = JointState(name=list(TEMPLATE_JOINTS), position=[float(v) for v in q] + GRIPPER_POSITIONS)
            msg.header.stamp = rospy.Time.from_sec(stamps[0])
            pub.publish(msg)
            return msg.header.stamp
        try:
            deadline = time.monotonic() + 30.0
            while (pub.get_num_connections() < 1 or listener.tf_sub.get_num_connections() < 1) and \
                    time.monotonic() < deadline and proc.poll() is None:
                time.sleep(0.05)
            self.assertGreaterEqual(pub.get_num_connections(), 1, "the node started again did not subscribe")
            handshake(lambda k: send([0.0] * 5), lambda stamp: buffer.can_transform("base_link", prefix + "5", stamp))
            for key in ("home", "worst"):
                reading = part["frames"][key]
                stamp = send(reading["q"])
                for i, p in enumerate(reading["student"]):
                    child = prefix + str(i + 1)
                    self.assertTrue(buffer.can_transform("base_link", child, stamp, rospy.Duration(10.0)), child)
                    t = buffer.lookup_transform("base_link", child, stamp).transform
                    xyz = np.array([t.translation.x, t.translation.y, t.translation.z])
                    quat = np.array([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w])
                    quat /= np.linalg.norm(quat)
                    self.assertLess(np.abs(xyz - p[:3]).max(), 1e-6, "%s %s: %s against %s" % (key, child, xyz, p))
                    self.assertLess(min(np.abs(quat - p[3:]).max(), np.abs(quat + p[3:]).max()), 1e-6,
                                    "%s %s: %s against %s" % (key, child, quat, p))
        finally:
            listener.unregister()
            pub.unregister()
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(15)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()

    def assert_no_process(self, word):
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    with open("/proc/%s/cmdline" % entry, "rb") as fh:
                        cmd = fh.read().decode("utf-8", "replace")
                except OSError:
                    continue
                self.assertNotIn(word, cmd, "a process of the check is left: %s" % cmd.replace("\0", " "))

    # --- the correct submission and the usual student node ------------------------------------
    def test_correct_submission_passes_everything(self):
        rc, parts, data = self.check(CORRECT)
        self.assertEqual(rc, 0, self.out)
        for key in ("q4_zyx", "q4_rodrigues", "q5b", "q5d"):
            self.assert_part(parts, key, "pass", {})
        self.assertEqual([p["exit"] for p in data["processes"]], [None, None, None])
        self.assertIn("Every check passed.", self.out)
        # a right submission: no picture beside its report, none linked; its frames are in the result
        stem = os.path.splitext(self.report)[0]
        self.assertEqual([k for k in ("q5b", "q5d") if os.path.exists("%s_%s.png" % (stem, k))], [])
        self.assertNotIn("![", self.report_text)
        for key in ("q5b", "q5d"):
            self.assertEqual(parts[key]["frames"]["reference_from"], "model")
            self.assertLess(parts[key]["frames"]["worst"]["error"]["position"], 1e-6)

    def test_student_style_passes_its_kinematics_with_three_advice_rows(self):
        """A right 5b table read by index, Time.now() stamps, one sendTransform per frame, the
        template's rotmat2q; beside it a quadrant-losing quat2zyx and a 5d frame 5 on arm_link_5."""
        rc, parts, _ = self.check((Q4 % "cw1q4_node_quadrant", B % "cw1q5b_node_student", D % "cw1q5d_node_link5"))
        self.assertEqual(rc, 1, self.out)
        got = self.assert_part(parts, "q5b", "pass",
                               {"joints by name": "advice", "stamps": "advice", "tf messages per reading": "advice",
                                "unusable joint states": "advice", "half-turn frames": "advice"},
                               {"joints by name": ["msg.position[:5]"], "stamps": ["rospy.Time.now()"],
                                "tf messages per reading": ["5 /tf messages", "sendTransform([t1, ..., t5])"],
                                "half-turn frames": ["rotmat2q"]})
        self.assertEqual(got["5b geometry (a)"]["status"], "pass")
        self.assert_part(parts, "q5d", "pass", {"5d joint positions (b)": "advice"},
                         {"5d joint positions (b)": ["frame 5 at arm_link_5 (d5 = 0.130 m); on the joint positions "
                                                     "it is at arm_link_ee (d5 = 0.185 m)"]})
        got = self.assert_part(parts, "q4_zyx", "fail", words={"random": ["loses its quadrant", "atan2(r32, r33)"]})
        self.assertEqual(got["random"]["status"], "fail")
        self.assertFalse([c for c in got.values() if "w-first" in c["cause"]], self.out)
        self.assert_part(parts, "q4_rodrigues", "pass", {})

    def test_timer_node_and_other_names(self):
        rc, parts, _ = self.check((Q4 % "cw1q4_node_xyz", B % "cw1q5b_node_timer", D % "cw1q5d_node_names"))
        got = self.assert_part(parts, "q5b", "pass", {"stamps": "advice", "half-turn frames": "advice",
                                                      "unusable joint states": "advice"})
        # the fixture sends at 20 Hz (rospy.Rate); the measured rate, on a loaded machine a little lower
        rate = re.search(r"re-sends its frames about ([0-9.]+) times a second", got["tf messages per reading"]["detail"])
        self.assertIsNotNone(rate, got["tf messages per reading"]["detail"])
        self.assertTrue(15 <= float(rate.group(1)) <= 21, got["tf messages per reading"]["detail"])
        self.assert_part(parts, "q5d", "pass", {"frame names": "advice"}, {"frame names": ["arm5c_link_1..5"]})
        self.assertEqual(parts["q5d"]["names"], ["arm5c_link_%d" % i for i in range(1, 6)])
        got = self.assert_part(parts, "q4_zyx", "fail", words={"random": ["X-Y-Z decomposition"]})
        self.assertEqual(got["random"]["status"], "fail")

    # --- kinematics mistakes ---------------------------------------------------------------
    def test_each_5b_joint_negated_alone_fails(self):
        for j in range(1, 6):
            rc, parts, _ = self.check(("q5b=rosrun cw1q5 cw1q5b_node_negated.py _joint:=%d" % j,))
            self.assertEqual(rc, 1, self.out)
            got = self.assert_part(parts, "q5b", "fail", words={KINEMATICS["q5b"]: ["joint %d" % j]})
            self.assertEqual(got[KINEMATICS["q5b"]]["status"], "fail", "joint %d\n%s" % (j, self.out))
            self.assertIn("arm_joint_%d turned the other way" % j, got[KINEMATICS["q5b"]]["cause"], self.out)

    def test_identity_rotations_theta1_offset_and_the_seed_5d_table(self):
        rc, parts, _ = self.check((Q4 % "cw1q4_node_rodrigues_tan", B % "cw1q5b_node_norot", D % "cw1q5d_node_seed"))
        got = self.assert_part(parts, "q5b", "fail", words={KINEMATICS["q5b"]: ["without rotation"]})
        self.assertEqual(got[KINEMATICS["q5b"]]["status"], "fail")
        got = self.assert_part(parts, "q5d", "fail", words={KINEMATICS["q5d"]: [
            "arm_joint_1 and arm_joint_5 turned the other way",
            "d1 = 0.147 m; in the URDF the axis of arm_joint_2 is 0.145 m above base_link"]})
        self.assertEqual(got[KINEMATICS["q5d"]]["status"], "fail")
        # d5 = 0.218 puts frame 5 on joint 5's axis: level (a) accepts it, so it is no cause
        self.assertNotIn("d5", got[KINEMATICS["q5d"]]["cause"], self.out)
        got = self.assert_part(parts, "q4_rodrigues", "fail",
                               words={"random": ["classical Rodrigues parameters tan(theta/2)", "not the rotation vector"]})
        self.assertEqual(got["random"]["status"], "fail")
        rc, parts, _ = self.check((B % "cw1q5b_node_theta1",))
        self.assertEqual(rc, 0, self.out)
        self.assert_part(parts, "q5b", "pass", {"5b model (b)": "advice"}, {"5b model (b)": ["azimuth 90 deg"]})

    def assert_table(self, part, causes, differences):
        """The part's level (a) fails with exactly these causes (joined by "; "), and its --json
        table holds five student rows, five reference rows and these (row, param) differences."""
        check = {c["name"]: c for c in part["checks"]}[KINEMATICS[part["part"]]]
        self.assertEqual(check["status"], "fail", self.out)
        self.assertEqual(check["cause"], "; ".join(causes), self.out)
        table = part["table"]
        self.assertEqual([r["row"] for r in table["student"]], [1, 2, 3, 4, 5], self.out)
        self.assertEqual([r["row"] for r in table["reference"]], [1, 2, 3, 4, 5], self.out)
        self.assertEqual({(d["row"], d["param"]) for d in table["differences"]}, set(differences), self.out)
        return table

    def test_several_mistakes_at_once_are_all_named(self):
        rc, parts, _ = self.check((B % "cw1q5b_node_backwards", D % "cw1q5d_node_a4zero"))
        self.assertEqual(rc, 1, self.out)
        self.assert_part(parts, "q5b", "fail")
        # each wrong value with the fixture's line that holds it (the joints' sense: the angle's line)
        d_line = source_line("cw1q5b_node_backwards.py", "'d': [0.075, 0.0, 0.0, 0.0, 0.2]")
        self.assert_table(parts["q5b"], [
            "every joint turns the other way: θi − qi where the table has θi + qi"
            + source_line("cw1q5b_node_backwards.py", "dh_dict['theta'][i] - joints_readings[i]"),
            "d1 = 0.075 m; the figure's is 0.147 m" + d_line, "d5 = 0.2 m; the figure's is 0.218 m" + d_line],
            [(i, "sign") for i in range(1, 6)] + [(1, "d"), (5, "d")])
        caption = self.assert_picture(parts["q5b"])
        self.assertIn("- d1 = 0.075 m; the figure's is 0.147 m: your A1 is 72 mm low", caption)
        self.assert_frames_sent("cw1q5b_node_backwards.py", parts["q5b"])
        self.assert_part(parts, "q5d", "fail")
        table = self.assert_table(parts["q5d"], [
            "d1 = 0.147 m; in the URDF the axis of arm_joint_2 is 0.145 m above base_link"
            + source_line("cw1q5d_node_a4zero.py", "'d': [0.147, 0.0, 0.0, 0.0, 0.185]"),
            "a4 = 0 m; in the URDF joint 5's axis is 0.002 m off joint 4's line"
            + source_line("cw1q5d_node_a4zero.py", "youbot_dh_parameters = {'a': [0.033, 0.155, 0.135, 0.0, 0.0]")],
            [(1, "d"), (4, "a")])
        self.assertEqual([r["sign"] for r in table["student"]], [-1, 1, 1, 1, -1], self.out)
        self.assert_picture(parts["q5d"])
        rc, parts, _ = self.check((B % "cw1q5b_node_sixrows_mm",))
        self.assert_part(parts, "q5b", "fail")
        self.assert_picture(parts["q5b"])
        self.assertEqual(parts["q5b"]["frames"]["unit"], 0.001)
        self.assert_frames_sent("cw1q5b_node_sixrows_mm.py", parts["q5b"])
        table = self.assert_table(parts["q5b"], [
            "lengths in millimetres: the frames' origins are 1000 times the arm's (tf lengths are metres)",
            "frame 1 turns with arm_joint_1 and arm_joint_2 together, frame 2 with arm_joint_3, frame 3 with "
            "arm_joint_4, frame 4 with arm_joint_5, frame 5 with no arm joint: the readings are indexed by the "
            "table's row (a table with more rows than the arm has joints)"],
            [(i, "joint") for i in range(1, 6)] + [(i, "form") for i in range(1, 6)])
        self.assertEqual([r["joint"] for r in table["student"]],
                         ["several", "arm_joint_3", "arm_joint_4", "arm_joint_5", None], self.out)
        rc, parts, _ = self.check((B % "cw1q5b_node_modified",))
        self.assert_part(parts, "q5b", "fail")
        self.assert_table(parts["q5b"], ["modified (Craig) DH frames; the question asks for standard DH "
                                         "(A_i = Rz(θi)·Tz(di)·Tx(ai)·Rx(αi))"], [(i, "form") for i in range(1, 5)])

    def test_named_and_millimetre_values_point_at_their_lines(self):
        """d1 written as a name assigned once points at its assignment; a wrong length of a node in
        millimetres is found in millimetres; the seed 5d table's d1 in its own file, its joints'
        sense at the angle's line of the 5b helper it imports; each part with its picture."""
        rc, parts, _ = self.check((B % "cw1q5b_node_d1", D % "cw1q5d_node_seed"))
        self.assertEqual(rc, 1, self.out)
        self.assert_table(parts["q5b"], ["d1 = 0.075 m; the figure's is 0.147 m"
                                         + source_line("cw1q5b_node_d1.py", "d1 = 0.075")], [(1, "d")])
        caption = self.assert_picture(parts["q5b"])
        self.assertIn("- d1 = 0.075 m; the figure's is 0.147 m: your A1 is 72 mm low", caption)
        cause = {c["name"]: c for c in parts["q5d"]["checks"]}[KINEMATICS["q5d"]]["cause"]
        self.assertIn("d1 = 0.147 m; in the URDF the axis of arm_joint_2 is 0.145 m above base_link"
                      + source_line("cw1q5d_node_seed.py", "'d': [0.147, 0.0, 0.0, 0.0, 0.218]"), cause)
        self.assertIn("(in the URDF joints 1 and 5 turn about -z)"
                      + source_line("cw1q5b_node.py", "dh_dict['theta'][i] + joints_readings[i]"), cause)
        self.assert_picture(parts["q5d"])
        rc, parts, _ = self.check((B % "cw1q5b_node_mm",))
        self.assert_table(parts["q5b"], [
            "lengths in millimetres: the frames' origins are 1000 times the arm's (tf lengths are metres)",
            "a2 = 0.15 m; the figure's is 0.155 m"
            + source_line("cw1q5b_node_mm.py", "youbot_dh_parameters = {'a': [0.0, 150.0, 135.0, 0.0, 0.0]")],
            [(i, "form") for i in range(1, 6)] + [(2, "a")])
        caption = self.assert_picture(parts["q5b"])
        self.assertIn("- a2 = 0.15 m; the figure's is 0.155 m: your A2 is 5 mm low", caption)
        self.assert_frames_sent("cw1q5b_node_mm.py", parts["q5b"])

    # --- nodes that die, raise, or start badly -------------------------------------------------
    def test_nodes_that_die_at_import_are_missing_with_their_error(self):
        rc, parts, data = self.check((Q4 % "cw1q4_node_halfvec", B % "cw1q5b_node_import_error",
                                      D % "cw1q5d_node_syntax"))
        self.assertEqual(rc, 1, self.out)
        self.assert_part(parts, "q5b", "missing", {"frames found": "fail", "process": "fail"},
                         {"process": ["NameError", "youbot_dh_parameter", "cw1q5b_node_import_error.py line 21"]})
        self.assert_part(parts, "q5d", "missing", {"frames found": "fail", "process": "fail"},
                         {"process": ["SyntaxError", "cw1q5d_node_syntax.py line 114"]})
        errors = {p["command"]: p for p in data["processes"]}
        self.assertEqual(errors["rosrun cw1q5 cw1q5d_node_syntax.py"]["exit"], 1)
        self.assertIn("SyntaxError", errors["rosrun cw1q5 cw1q5d_node_syntax.py"]["first_error"])
        self.assertTrue(os.path.exists(errors["rosrun cw1q5 cw1q5d_node_syntax.py"]["log"]))
        got = self.assert_part(parts, "q4_rodrigues", "fail", words={"random": ["quaternion's (x, y, z)"]})
        self.assertEqual(got["tiny angles"]["status"], "fail")

    def test_windows_line_endings_and_a_callback_that_always_raises(self):
        rc, parts, _ = self.check((Q4 % "cw1q4_node_raises", B % "cw1q5b_node_crlf", D % "cw1q5d_node"))
        self.assert_part(parts, "q5b", "missing", {"frames found": "fail", "process": "fail"},
                         {"process": ["Windows line endings (CRLF)", "dos2unix"]})
        got = self.assert_part(parts, "q4_zyx", "fail", words={"random": ["NameError", "math", "cw1q4_node_raises.py"]})
        self.assertEqual(got["random"]["status"], "fail")
        self.assert_part(parts, "q5d", "pass", {})
        rc, parts, _ = self.check((B % "cw1q5b_node_raises",), options=("--wait", "8"))
        self.assert_part(parts, "q5b", "missing", {"frames found": "fail"},
                         {"frames found": ["AssertionError", "msg.position[:5] is a tuple", "list(msg.position[:5])"]})

    def test_env_python_first_line(self):
        path = path_without_python()
        env = dict(self.env["msgs_layout"], PATH=path or self.env["msgs_layout"]["PATH"])
        rc, parts, _ = self.check((D % "cw1q5d_node_envpython",), env=env)
        if path is None:        # python-is-python3: the first line works
            self.assert_part(parts, "q5d", "pass", {})
        else:
            self.assert_part(parts, "q5d", "missing", {"frames found": "fail", "process": "fail"},
                             {"process": ["asks for 'python'", "#!/usr/bin/env python3"]})

    def test_a_node_that_dies_is_followed_by_the_other_program(self):
        """A Python 2 leftover dies at once: the --fallback program is graded, and the report says
        which program and why the first one was not; its hang at the identity is named with the
        timeout.  When the fallback dies too, the part is missing with both errors."""
        rc, parts, data = self.check((Q4 % "cw1q4_node_py2",), options=("--fallback", Q4 % "cw1q4_node_hang_identity"))
        self.assertEqual(rc, 1, self.out)
        program = {"program": ["graded rosrun cw1q4 cw1q4_node_hang_identity.py",
                               "rosrun cw1q4 cw1q4_node_py2.py (exit status 1) ended before the part appeared",
                               "SyntaxError", "cw1q4_node_py2.py line 4"]}
        self.assert_part(parts, "q4_zyx", "fail", {"program": "advice", "identity": "fail"},
                         dict(program, identity=["no answer within 5 s: the service hangs"]))
        self.assert_part(parts, "q4_rodrigues", "pass", {"program": "advice"}, program)
        self.assertEqual([(p["command"], p["exit"]) for p in data["processes"]],
                         [("rosrun cw1q4 cw1q4_node_py2.py", 1), ("rosrun cw1q4 cw1q4_node_hang_identity.py", None)])
        self.assertIn("graded rosrun cw1q4 cw1q4_node_hang_identity.py", self.out)
        rc, parts, data = self.check((Q4 % "cw1q4_node_py2",), options=("--fallback", Q4 % "cw1q4_node_py2"))
        got = self.assert_part(parts, "q4_zyx", "missing", {"service": "fail", "process": "fail"},
                               {"service": ["SyntaxError"], "process": ["SyntaxError", "cw1q4_node_py2.py line 4"]})
        self.assertEqual([p["exit"] for p in data["processes"]], [1, 1])
        self.assertTrue(all(c["cause"] for c in got.values()), self.out)

    def test_the_checker_finds_the_other_program_of_the_package_itself(self):
        """A 2019-style cw1q4: its C++ cw1q4_node (built by the package) beside the template's
        cw1q4_node.py in Python 2.  A marker runs the template's file, with no --fallback: the
        checker finds the C++ node in the package's folder and grades it, saying so; with
        --no-fallback the part is missing with the leftover's error."""
        run = ("rosrun cw1q4 cw1q4_node.py",)
        rc, parts, data = self.check(run, stack="cpp_layout", fallback=True)
        self.assertEqual(rc, 0, self.out)
        program = {"program": ["graded rosrun cw1q4 cw1q4_node, another program of the package",
                               "rosrun cw1q4 cw1q4_node.py (exit status 1) ended before the part appeared",
                               "found by the checker in cw1q4's folder", "SyntaxError", "cw1q4_node.py line 5",
                               "rosrun cw1q4 cw1q4_node was graded instead"]}
        for key in ("q4_zyx", "q4_rodrigues"):
            got = self.assert_part(parts, key, "pass", {"program": "advice"}, program)
            self.assertIn("served by /cw1q4_node_2", got["service"]["detail"], self.out)
        self.assertEqual([(p["command"], p["exit"]) for p in data["processes"]],
                         [("rosrun cw1q4 cw1q4_node.py", 1), ("rosrun cw1q4 cw1q4_node", None)])
        rc, parts, data = self.check(run, stack="cpp_layout")
        self.assertEqual(rc, 1, self.out)
        for key in ("q4_zyx", "q4_rodrigues"):
            self.assert_part(parts, key, "missing", {"service": "fail", "process": "fail"},
                             {"process": ["SyntaxError", "cw1q4_node.py line 5"]})
        self.assertEqual([(p["command"], p["exit"]) for p in data["processes"]], [("rosrun cw1q4 cw1q4_node.py", 1)])

    def test_rotmat2quat_nan_at_the_identity_and_wrong_elsewhere_both_named(self):
        rc, parts, _ = self.check((Q4 % "cw1q4_node_axis_angle",), stack="rows_layout", options=("--rotmat",))
        self.assertEqual(rc, 1, self.out)
        got = self.assert_part(parts, "q4_rotmat", "fail", words={
            "identity": ["NaN at the identity, where the axis is 0/0"],
            "random": ["the right quaternion in (w, x, y, z) order, where (x, y, z, w) is asked"]})
        self.assertEqual((got["identity"]["status"], got["random"]["status"]), ("fail", "fail"))
        self.assertTrue(all(c["cause"] for c in got.values() if c["status"] in ("fail", "error")), self.out)
        for key in ("q4_zyx", "q4_rodrigues"):
            self.assert_part(parts, key, "pass")

    # --- safe to run many times ------------------------------------------------------------
    def test_setsid_child_and_tf_flood_end_with_the_check(self):
        rc, parts, _ = self.check((Q4 % "cw1q4_node_setsid", B % "cw1q5b_node_flood", D % "cw1q5d_node"))
        self.assertEqual(rc, 0, self.out)
        self.assert_part(parts, "q4_zyx", "pass", {})
        self.assert_part(parts, "q5b", "pass", {"stamps": "advice", "tf messages per reading": "advice",
                                                "half-turn frames": "advice", "unusable joint states": "advice"},
                         {"tf messages per reading": ["times a second without new joint states", "rospy.Rate"]})
        self.assert_no_process("cw1q4_node_setsid")
        self.assert_no_process("cw1q5b_node_flood")
        with self.assertRaises(rosgraph.MasterError):
            self.master.lookupNode("/rotation_converter_copy")
        with self.assertRaises(rosgraph.MasterError):
            self.master.lookupService("/quat2zyx")

    # --- Q4 layouts, names and the older mistakes ------------------------------------------
    def test_tiny_rotation_lost_is_advice(self):
        rc, parts, _ = self.check((Q4 % "cw1q4_node_zero_tiny", B % "cw1q5b_node_names"))
        self.assertEqual(rc, 0, self.out)
        self.assert_part(parts, "q4_rodrigues", "pass", {"tiny angles": "advice"},
                         {"tiny angles": ["returned as zero", "atan2(|v|, w)"]})
        self.assert_part(parts, "q5b", "pass", {"frame names": "advice"}, {"frame names": ["fkine_link_1..5"]})

    def test_older_mistakes(self):
        rc, parts, _ = self.check((Q4 % "cw1q4_node_asin", B % "cw1q5b_node_index"))
        self.assert_part(parts, "q4_zyx", "fail", {"pitch +-90 deg": "fail", "pitch within 1e-7 of +-90 deg": "fail"},
                         {"pitch +-90 deg": ["asin of an argument past +-1"]})
        self.assert_part(parts, "q5b", "pass", {"joints by name": "advice", "unusable joint states": "advice"},
                         {"joints by name": ["msg.position[:5]"]})
        rc, parts, _ = self.check((Q4 % "cw1q4_node_acos", B % "cw1q5b_node_now"))
        got = self.assert_part(parts, "q4_rodrigues", "fail", words={"w < 0": ["2 acos(w) with w < 0"]})
        self.assertEqual(got["w < 0"]["status"], "fail")
        self.assertEqual(got["tiny angles"]["status"], "advice")
        self.assert_part(parts, "q5b", "pass", {"stamps": "advice"}, {"stamps": ["rospy.Time.now()"]})
        rc, parts, _ = self.check((Q4 % "cw1q4_node_wfirst",))
        got = self.assert_part(parts, "q4_zyx", "fail", words={"random": ["w-first"], "identity": ["w-first"]})
        rc, parts, _ = self.check((Q4 % "cw1q4_node_degrees",))
        self.assert_part(parts, "q4_zyx", "fail", words={"random": ["degrees returned where radians"]})

    def test_other_layouts(self):
        rc, parts, _ = self.check((), stack="flat_layout", options=("--q4", "--run", "rosrun cw1q4 cw1q4_node.py"))
        self.assertEqual(rc, 0, self.out)
        for key in ("q4_zyx", "q4_rodrigues"):
            self.assert_part(parts, key, "pass", {})
        self.assertIn("request float64 x, y, z, w; response float64[3] zyx", self.out)
        rc, parts, _ = self.check((Q4 % "cw1q4_node_placeholder",), stack="flat_layout")
        self.assert_part(parts, "q4_rodrigues", "fail", {"field layout": "fail"},
                         {"field layout": ["cannot map the request of cw1q4_srv/placeholder",
                                           "fields seen: geometry_msgs/Point p"]})
        self.assert_part(parts, "q4_zyx", "pass", {})
        rc, parts, _ = self.check((Q4 % "cw1q4_node",), stack="float32_layout")
        self.assertEqual(rc, 0, self.out)
        for key in ("q4_zyx", "q4_rodrigues"):
            self.assert_part(parts, key, "pass", {})
        self.assertIn("float32", self.out)
        rc, parts, _ = self.check((Q4 % "cw1q4_node",), stack="rows_layout", options=("--rotmat",))
        self.assertEqual(rc, 0, self.out)
        for key, name in (("q4_zyx", "/quatozyx"), ("q4_rodrigues", "/quattorodrigues"),
                          ("q4_rotmat", "/rotmattoquat")):
            self.assert_part(parts, key, "pass", {"service": "advice"}, {"service": [name, "by its srv type"]})
            self.assertEqual(parts[key]["names"], [name])
        self.assertIn("rows std_msgs/Float64MultiArray r1, std_msgs/Float64MultiArray r2", self.out)


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_submissions_test", CheckSubmissionsTest)
