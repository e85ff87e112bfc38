#!/usr/bin/python3
"""check_submission.py against this package's own nodes (included by check_self.test).

The checker runs as a program, as a marker runs it: once on the rotation services the .test file
started, once with run on the 5b node and once with launch on launch/cw1q5d.launch (frames
A1..A5).  Every check passes; its JUnit file has one test case per check and no failure.  Frames
that do not exist (B1..B5) are a failed check, no master and a bad option exit with status 2.
"""
import os
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

import rostest

PKG = "cw1"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CHECKER = os.path.join(ROOT, "scripts", "check_submission.py")


def run_checker(*args, env=None, timeout=150):
    """(exit status, stdout + stderr, JUnit test cases as (classname, name, status))."""
    with tempfile.TemporaryDirectory() as tmp:
        junit = os.path.join(tmp, "junit.xml")
        proc = subprocess.run([sys.executable, CHECKER, "--timeout", "5", *args, "--junit", junit], env=env or os.environ.copy(),
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout)
        cases = []
        if os.path.exists(junit):
            for case in ET.parse(junit).getroot().iter("testcase"):
                status = "FAIL" if case.find("failure") is not None else \
                    "ERROR" if case.find("error") is not None else "PASS"
                cases.append((case.get("classname"), case.get("name"), status))
    return proc.returncode, proc.stdout, cases


class CheckSelfTest(unittest.TestCase):
    def assert_all_pass(self, rc, out, cases, at_least):
        self.assertEqual(rc, 0, out)
        self.assertGreaterEqual(len(cases), at_least, out)
        self.assertEqual([c for c in cases if c[2] != "PASS"], [], out)
        self.assertNotIn("ADVICE", out)

    def test_rotation_services(self):
        rc, out, cases = run_checker("--q4", "--wait", "30")
        # three services, each a field layout check and its categories
        self.assert_all_pass(rc, out, cases, 3 + 9 + 9 + 4)
        names = {(c[0], c[1]) for c in cases}
        for service in ("/quat2zyx", "/quat2rodrigues"):
            for category in ("identity", "random", "q and -q", "pitch +-90 deg", "pitch within 1e-7 of +-90 deg",
                             "tiny angles", "half turns", "w < 0", "non-unit input", "field layout"):
                self.assertIn(("Q4_" + service, category), names)
        self.assertIn(("Q4_/rotmat2quat", "half turns"), names)

    def test_5b_node_run_by_the_checker(self):
        rc, out, cases = run_checker("--q5b", "--frames", "A{i}", "--run", "rosrun cw1 cw1q5b_node.py __name:=check_fkine_5b")
        self.assert_all_pass(rc, out, cases, 6)
        self.assertIn(("Q5b_A{i}", "5b geometry (a)", "PASS"), cases)
        self.assertIn(("Q5b_A{i}", "5b model (b)", "PASS"), cases)
        self.assertIn(("Q5b_A{i}", "stamps", "PASS"), cases)

    def test_5d_launch_file_run_by_the_checker(self):
        rc, out, cases = run_checker("--q5d", "--frames", "A{i}", "--launch",
                                     "roslaunch cw1 cw1q5d.launch play_bag:=false rviz:=false")
        self.assert_all_pass(rc, out, cases, 6)
        self.assertIn(("Q5d_A{i}", "5d DH frames (a)", "PASS"), cases)
        self.assertIn(("Q5d_A{i}", "5d joint positions (b)", "PASS"), cases)
        self.assertIn(("Q5d_A{i}", "unusable joint states", "PASS"), cases)

    def test_frames_that_do_not_exist_fail(self):
        rc, out, cases = run_checker("--q5d", "--frames", "B{i}", "--wait", "3",
                                     "--run", "rosrun cw1 cw1q5b_node.py __name:=check_fkine_other")
        self.assertEqual(rc, 1, out)
        self.assertEqual(cases, [("Q5d", "frames found", "FAIL")], out)
        self.assertIn("no frames B{i}", out)
        self.assertIn("A1", out)            # the frames it did see are listed

    def test_no_master_and_bad_options(self):
        env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:9")   # discard port: nothing listens
        rc, out, _ = run_checker("--q4", env=env, timeout=60)
        self.assertEqual(rc, 2, out)
        self.assertIn("no ROS master", out)
        rc, out, _ = run_checker("--q5b", "--q5d", "--frames", "A{i}")
        self.assertEqual(rc, 2, out)
        self.assertIn("5b=PATTERN or 5d=PATTERN", out)


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_self_test", CheckSelfTest)
