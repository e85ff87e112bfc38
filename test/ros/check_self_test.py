#!/usr/bin/python3
"""check_submission.py against this package's own nodes (included by check_self.test).

The checker runs as a program, as a marker runs it: once on the rotation services the .test file
started, once with run on the 5b node, once with launch on launch/cw1q5d.launch (frames
A1..A5, robot_state_publisher's frames beside them) and once with both nodes.  Every check
passes; the JUnit file has one test case per check and no failure; the JSON result has the
documented schema.  Frames that do not exist are a failed part, no master and a bad option
exit with status 2, SIGTERM stops the checker with every process it started.
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest
import xml.etree.ElementTree as ET

import rostest

from support import child_env, wait_until

PKG = "cw1"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CHECKER = os.path.join(ROOT, "scripts", "check_submission.py")


def run_checker(*args, env=None, timeout=150):
    """(exit status, stdout + stderr, JUnit test cases as (classname, name, status), JSON result)."""
    with tempfile.TemporaryDirectory() as tmp:
        junit, result = os.path.join(tmp, "junit.xml"), os.path.join(tmp, "result.json")
        proc = subprocess.run([sys.executable, CHECKER, "--timeout", "5", *args, "--junit", junit,
                               "--json", result], env=env or child_env(),
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout)
        cases = []
        if os.path.exists(junit):
            for case in ET.parse(junit).getroot().iter("testcase"):
                out = case.find("system-out")
                status = "FAIL" if case.find("failure") is not None else \
                    "ERROR" if case.find("error") is not None else \
                    "ADVICE" if out is not None and (out.text or "").startswith("ADVICE") else "PASS"
                cases.append((case.get("classname"), case.get("name"), status))
        data = json.load(open(result)) if os.path.exists(result) else None
    return proc.returncode, proc.stdout, cases, data


class CheckSelfTest(unittest.TestCase):
    def assert_all_pass(self, rc, out, cases, at_least):
        self.assertEqual(rc, 0, out)
        self.assertGreaterEqual(len(cases), at_least, out)
        self.assertEqual([c for c in cases if c[2] != "PASS"], [], out)
        self.assertNotIn("ADVICE", out)

    def test_rotation_services(self):
        rc, out, cases, data = run_checker("--q4", "--wait", "30")
        # three services: service, field layout and the categories of each
        self.assert_all_pass(rc, out, cases, 2 * 11 + 6)
        names = {(c[0], c[1]) for c in cases}
        for service in ("quat2zyx", "quat2rodrigues"):
            for category in ("service", "field layout", "identity", "random", "q and -q", "pitch +-90 deg",
                             "pitch within 1e-7 of +-90 deg", "tiny angles", "half turns", "w < 0",
                             "non-unit input"):
                self.assertIn(("Q4_%s_/%s" % (service, service), category), names)
        self.assertIn(("Q4_rotmat2quat_/rotmat2quat", "half turns"), names)
        self.assertEqual([(p["part"], p["verdict"], p["names"]) for p in data["parts"]],
                         [("q4_zyx", "pass", ["/quat2zyx"]), ("q4_rodrigues", "pass", ["/quat2rodrigues"]),
                          ("q4_rotmat", "pass", ["/rotmat2quat"])])
        self.assertEqual(data["exit_status"], 0)
        self.assertEqual(data["schema"], 1)
        for part in data["parts"]:
            for check in part["checks"]:
                self.assertEqual(set(check), {"name", "status", "detail", "cause"})
                self.assertEqual(check["status"], "pass")

    def test_5b_node_run_by_the_checker(self):
        rc, out, cases, data = run_checker("--q5b", "--frames", "A{i}", "--run", "rosrun cw1 cw1q5b_node.py")
        self.assert_all_pass(rc, out, cases, 9)
        for check in ("frames found", "5b geometry (a)", "5b model (b)", "joints by name", "stamps",
                      "tf messages per reading", "unusable joint states", "half-turn frames", "process"):
            self.assertIn(("Q5b_A{i}", check, "PASS"), cases)
        self.assertEqual([(p["part"], p["names"]) for p in data["parts"]],
                         [("q5b", ["A1", "A2", "A3", "A4", "A5"])])
        self.assertEqual(data["processes"], [{"command": "rosrun cw1 cw1q5b_node.py", "exit": None,
                                              "first_error": "", "log": None}])

    def test_5d_launch_file_run_by_the_checker(self):
        rc, out, cases, _ = run_checker("--q5d", "--frames", "A{i}", "--launch",
                                        "roslaunch cw1 cw1q5d.launch play_bag:=false rviz:=false")
        self.assert_all_pass(rc, out, cases, 9)
        self.assertIn(("Q5d_A{i}", "5d DH frames (a)", "PASS"), cases)
        self.assertIn(("Q5d_A{i}", "5d joint positions (b)", "PASS"), cases)
        self.assertIn(("Q5d_A{i}", "unusable joint states", "PASS"), cases)
        # robot_state_publisher's arm_link_1..5 beside them are never taken for a frame set
        self.assertNotIn("arm_link_{i}", out)

    def test_both_nodes_told_apart_by_their_files(self):
        """Both nodes publish A1..A5: each set goes to the question its node's file names."""
        rc, out, cases, data = run_checker("--run", "rosrun cw1 cw1q5b_node.py", "--run", "rosrun cw1 cw1q5d_node.py")
        self.assertEqual([(p["part"], p["verdict"]) for p in data["parts"]], [("q5b", "pass"), ("q5d", "pass")], out)
        self.assertIn(("Q5b_A{i}", "frame names", "ADVICE"), cases)
        self.assertIn("by its node's program cw1q5d_node.py", out)
        self.assertEqual(rc, 0, out)

    def test_frames_that_do_not_exist_fail(self):
        rc, out, cases, data = run_checker("--q5d", "--frames", "B{i}", "--wait", "3",
                                           "--run", "q5d=rosrun cw1 cw1q5b_node.py __name:=check_fkine_other")
        self.assertEqual(rc, 1, out)
        self.assertEqual(cases, [("Q5d", "frames found", "FAIL")], out)
        self.assertEqual([(p["part"], p["verdict"]) for p in data["parts"]], [("q5d", "missing")])
        self.assertIn("A1 (from /check_fkine_other)", out)      # the frames it did see are listed

    def test_a_part_that_dies_is_missing_with_its_error(self):
        # --no-fallback: else the checker would grade this package's own cw1q5b_node.py instead
        rc, out, cases, data = run_checker("--wait", "10", "--no-fallback", "--run", "q5b=rosrun cw1 no_such_node.py")
        self.assertEqual(rc, 1, out)
        part = data["parts"][0]
        self.assertEqual((part["part"], part["verdict"]), ("q5b", "missing"))
        process = [c for c in part["checks"] if c["name"] == "process"][0]
        self.assertEqual(process["status"], "fail")
        self.assertIn("no_such_node.py", process["cause"])
        self.assertEqual(data["processes"][0]["command"], "rosrun cw1 no_such_node.py")
        self.assertNotEqual(data["processes"][0]["exit"], 0)

    def test_no_master_and_bad_options(self):
        env = child_env(ROS_MASTER_URI="http://127.0.0.1:9")   # discard port: nothing listens
        rc, out, _, data = run_checker("--q4", env=env, timeout=60)
        self.assertEqual(rc, 2, out)
        self.assertIn("no ROS master", out)
        self.assertEqual(data["exit_status"], 2)
        self.assertIn("no ROS master", data["errors"][0])
        rc, out, _, _ = run_checker("--q5b", "--q5d", "--frames", "A{i}")
        self.assertEqual(rc, 2, out)
        self.assertIn("5b=PATTERN or 5d=PATTERN", out)

    def test_sigterm_stops_every_process(self):
        """SIGTERM in the middle of a check: the checker ends its nodes and reports."""
        with tempfile.TemporaryDirectory() as tmp:
            result = os.path.join(tmp, "r.json")
            proc = subprocess.Popen([sys.executable, CHECKER, "--q5b", "--frames", "A{i}", "--json", result,
                                     "--run", "rosrun cw1 cw1q5b_node.py __name:=check_sigterm"],
                                    env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            import rosgraph
            master = rosgraph.Master("/check_self_test")
            wait_until(lambda: "/check_sigterm" in [n for _, ns in master.getSystemState()[1] for n in ns],
                       60, "the checker's node")
            proc.send_signal(signal.SIGTERM)
            out, _ = proc.communicate(timeout=60)
            self.assertEqual(proc.returncode, 2, out)
            self.assertIn("interrupted by SIGTERM", out)
            data = json.load(open(result))
            self.assertIn("interrupted", data["errors"][0])
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                nodes = [n for _, ns in master.getSystemState()[1] for n in ns]
                if "/check_sigterm" not in nodes:
                    break
                time.sleep(0.1)
            self.assertNotIn("/check_sigterm", nodes)


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_self_test", CheckSelfTest)
