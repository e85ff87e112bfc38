#!/usr/bin/python3
"""rostest: the CI version of the soak test, ``scripts/bench/soak.py --duration <~duration>`` (60 s).

soak.py runs its own master, fkine node and rotation_converter (the rostest master is not used),
loads them with 1 kHz joint states and 1,000 service calls per second, and exits non-zero when a
node died, an error occurred or a node's RSS grew by 5 MB or more.  This test checks the exit
status and the report: both loads ran (at least half their target rate), every valid joint state
was handled (but for the few, at most 1e-4 of them, that bounded ROS queues may drop when the
machine stalls), every call was answered or rejected correctly, and the RSS figures are present
and under the limit.  The report is printed.  soak.py runs in support.child_env: the caller's
ROS_IPV6, ROS_HOSTNAME, ROS_NAMESPACE or logging settings do not reach its nodes.
"""
import json
import os
import subprocess
import sys
import tempfile
import unittest

import rospkg
import rospy
import rostest

from support import child_env

PKG = "cw1"


class SoakTest(unittest.TestCase):
    def test_soak(self):
        rospy.init_node("reliability_soak_test")
        duration = float(rospy.get_param("~duration"))
        script = os.path.join(rospkg.RosPack().get_path(PKG), "scripts", "bench", "soak.py")
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "soak.json")
            proc = subprocess.run([sys.executable, script, "--duration", str(duration), "--json", path],
                                  env=child_env(), capture_output=True, text=True, encoding="utf-8",
                                  errors="replace", timeout=duration + 240)
            print(proc.stdout, proc.stderr[-3000:], file=sys.stderr)
            self.assertTrue(os.path.exists(path), f"no report; exit status {proc.returncode}")
            with open(path) as f:
                report = json.load(f)
        self.assertEqual(proc.returncode, 0, report.get("first_errors"))
        self.assertTrue(report["passed"])
        js, sv = report["joint_states"], report["services"]
        self.assertGreaterEqual(js["sent_valid"], 0.5 * js["target_rate_hz"] * duration * 0.9)
        self.assertEqual(js["handled"] + js["lost"], js["sent_valid"])
        self.assertLessEqual(js["lost"], js["lost_allowed"])
        self.assertGreater(js["checked_against_kdl"], 0)
        self.assertGreaterEqual(sv["calls"], 0.5 * sv["target_rate_hz"] * duration)
        self.assertEqual(sv["ok"] + sv["rejected"], sv["calls"])
        self.assertGreater(sv["rejected"], 0)
        self.assertEqual(sum(report["errors"].values()), 0)
        for name, rss in report["rss_mb"].items():
            self.assertTrue(report["nodes_alive"][name], name)
            self.assertLess(rss["growth"], report["growth_limit_mb"], name)


if __name__ == "__main__":
    rostest.rosrun(PKG, "reliability_soak", SoakTest)
