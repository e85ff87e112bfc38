#!/usr/bin/python3
"""check_submission.py on test submissions (included by check_submissions.test).

test/fixtures/submissions holds two stacks in the course template's layout (cw1q4, cw1q4_srv,
cw1q5), with two different srv field layouts.  Each is copied into a temporary catkin workspace
and built there (never with this package).  The submission is the stack plus the node programs
the checker runs: the correct ones (cw1q4_node.py, cw1q5b_node.py, cw1q5d_node.py) or a variant
carrying one mistake (cw1q4_node_asin.py, ...).  The checker must pass the correct submission,
fail each faulty one in its category (and no other) and name the mistake in its report.
"""
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

import rostest

PKG = "cw1"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CHECKER = os.path.join(ROOT, "scripts", "check_submission.py")
FIXTURES = os.path.join(ROOT, "test", "fixtures", "submissions")

ZYX, ROD = "Q4 /quat2zyx", "Q4 /quat2rodrigues"
B, D = "Q5b arm5b_link_{i}", "Q5d arm5d_link_{i}"
Q4_CATEGORIES = ("identity", "random", "q and -q", "pitch +-90 deg", "pitch within 1e-7 of +-90 deg",
                 "tiny angles", "half turns", "w < 0")
Q4_5B_5D = ["--q4", "--q5b", "--q5d"]
CORRECT_RUNS = ["rosrun cw1q4 cw1q4_node.py", "rosrun cw1q5 cw1q5b_node.py __name:=fk5b",
                "rosrun cw1q5 cw1q5d_node.py __name:=fk5d"]

# stack, options, commands, failed checks required, failed checks allowed, words of the report
CASES = {
    "correct": ("msgs_layout", Q4_5B_5D, CORRECT_RUNS, set(), set(), ["Every check passed."]),
    "asin": ("msgs_layout", ["--q4"], ["rosrun cw1q4 cw1q4_node_asin.py"],
             {(ZYX, "pitch +-90 deg")}, {(ZYX, "pitch +-90 deg"), (ZYX, "pitch within 1e-7 of +-90 deg")},
             ["asin of an argument past +-1"]),
    "acos": ("msgs_layout", ["--q4"], ["rosrun cw1q4 cw1q4_node_acos.py"],
             {(ROD, "w < 0"), (ROD, "q and -q")}, {(ROD, "w < 0"), (ROD, "q and -q"), (ROD, "tiny angles")},
             ["theta = 2 acos(w) with w < 0 gives theta > pi"]),
    "wfirst": ("msgs_layout", ["--q4"], ["rosrun cw1q4 cw1q4_node_wfirst.py"],
               {(ZYX, "random"), (ROD, "random")}, {(s, c) for s in (ZYX, ROD) for c in Q4_CATEGORIES},
               ["quaternion read w-first"]),
    "degrees": ("msgs_layout", ["--q4"], ["rosrun cw1q4 cw1q4_node_degrees.py"],
                {(ZYX, "random")}, {(ZYX, c) for c in Q4_CATEGORIES}, ["degrees returned where radians"]),
    "index": ("msgs_layout", ["--q5b"], ["rosrun cw1q5 cw1q5b_node_index.py"],
              {(B, "5b geometry (a)")}, {(B, "5b geometry (a)")}, ["joints taken by position index"]),
    "now": ("msgs_layout", ["--q5b"], ["rosrun cw1q5 cw1q5b_node_now.py"],
            {(B, "stamps")}, {(B, "stamps")}, ["rospy.Time.now()"]),
    "seed_5d": ("msgs_layout", ["--q5d"], ["rosrun cw1q5 cw1q5d_node_seed.py"],
                {(D, "5d DH frames (a)")}, {(D, "5d DH frames (a)")},
                ["polarity: the frames follow arm_joint_1 and arm_joint_5 turned the other way",
                 "d1: frame 1 is 0.1470 m above base_link", "d5: frame 5 is 0.2180 m from frame 4"]),
    "flat_correct": ("flat_layout", [], ["rosrun cw1q4 cw1q4_node.py"], set(), set(),
                     ["request float64 x, y, z, w; response float64[3] zyx",
                      "request float64[4] q; response geometry_msgs/Point p"]),
    "flat_placeholder": ("flat_layout", ["--q4"], ["rosrun cw1q4 cw1q4_node_placeholder.py"],
                         {(ROD, "field layout")}, {(ROD, "field layout")},
                         ["cannot map the request of cw1q4_srv/placeholder", "fields seen: geometry_msgs/Point p"]),
}


def build(stack, workspace):
    """Copy a test submission into a new workspace, make its node programs executable, build it;
    returns the environment of its devel/setup.bash (with this test's master)."""
    src = os.path.join(workspace, "src")
    os.makedirs(src)
    for package in sorted(os.listdir(os.path.join(FIXTURES, stack))):
        shutil.copytree(os.path.join(FIXTURES, stack, package), os.path.join(src, package))
        scripts = os.path.join(src, package, "src")
        for name in os.listdir(scripts) if os.path.isdir(scripts) else ():
            path = os.path.join(scripts, name)
            os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    log = os.path.join(workspace, "build.log")
    with open(log, "w") as out:
        rc = subprocess.call(["catkin_make", "-C", workspace, "-DPYTHON_EXECUTABLE=/usr/bin/python3", "-DCATKIN_ENABLE_TESTING=OFF"],
                             cwd=workspace, stdout=out, stderr=subprocess.STDOUT)
    if rc != 0:
        with open(log) as fh:
            raise AssertionError("catkin_make of %s failed:\n%s" % (stack, fh.read()[-3000:]))
    dump = subprocess.run(["bash", "-c", 'source "$1/devel/setup.bash" && env -0', "bash", workspace],
                          stdout=subprocess.PIPE, check=True).stdout.decode()
    env = dict(item.split("=", 1) for item in dump.split("\0") if "=" in item)
    for key in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOSTNAME"):     # setup.bash may reset them
        if key in os.environ:
            env[key] = os.environ[key]
    return env


def run_checker(env, options, commands, tmp, name):
    """(exit status, output, {(part, check): status}, report text)."""
    junit, report = os.path.join(tmp, name + ".xml"), os.path.join(tmp, name + ".md")
    args = [sys.executable, CHECKER, *options, "--timeout", "5", "--junit", junit, "--report", report]
    for cmd in commands:
        args += ["--run", cmd]
    proc = subprocess.run(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=180)
    statuses = {}
    if os.path.exists(junit):
        for case in ET.parse(junit).getroot().iter("testcase"):
            out = case.find("system-out")
            status = "FAIL" if case.find("failure") is not None else "ERROR" if case.find("error") is not None \
                else "ADVICE" if out is not None and (out.text or "").startswith("ADVICE") else "PASS"
            statuses[(case.get("classname").replace("_", " ", 1), case.get("name"))] = status
    text = open(report).read() if os.path.exists(report) else ""
    return proc.returncode, proc.stdout, statuses, text


class CheckSubmissionsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="cw1_check_submissions_")
        cls.env = {stack: build(stack, os.path.join(cls.tmp, stack)) for stack in ("msgs_layout", "flat_layout")}

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def check(self, name):
        stack, options, commands, required, allowed, words = CASES[name]
        rc, out, statuses, report = run_checker(self.env[stack], options, commands, self.tmp, name)
        failed = {k for k, s in statuses.items() if s in ("FAIL", "ERROR")}
        self.assertTrue(statuses, out)
        self.assertEqual(rc, 1 if required else 0, out)
        self.assertLessEqual(required, failed, out)
        self.assertLessEqual(failed, allowed, out)
        for word in words:
            self.assertIn(word, report, out)
        return statuses, out

    def test_correct_submission_passes_everything(self):
        statuses, out = self.check("correct")
        self.assertEqual({s for s in statuses.values()}, {"PASS"}, out)
        for part in (ZYX, ROD, B, D):
            self.assertIn((part, "field layout" if part.startswith("Q4") else "frames found"), statuses)
        self.assertIn((D, "5d joint positions (b)"), statuses)

    def test_textbook_asin(self):
        self.check("asin")

    def test_acos_theta_over_pi(self):
        self.check("acos")

    def test_quaternion_read_w_first(self):
        self.check("wfirst")

    def test_degrees(self):
        self.check("degrees")

    def test_joints_by_index(self):
        self.check("index")

    def test_time_now_stamps(self):
        statuses, out = self.check("now")
        self.assertEqual(statuses[(B, "5b geometry (a)")], "PASS", out)   # graded in order of arrival

    def test_seed_report_5d_table(self):
        self.check("seed_5d")

    def test_second_layout_found_without_options(self):
        statuses, out = self.check("flat_correct")
        self.assertEqual({s for s in statuses.values()}, {"PASS"}, out)
        self.assertNotIn((B, "frames found"), statuses)                 # nothing of Q5 running

    def test_placeholder_layout_is_one_failed_check(self):
        statuses, out = self.check("flat_placeholder")
        self.assertEqual(statuses[(ZYX, "random")], "PASS", out)
        self.assertEqual([k for k in statuses if k[0] == ROD], [(ROD, "field layout")], out)


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_submissions_test", CheckSubmissionsTest)
