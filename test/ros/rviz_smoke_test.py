#!/usr/bin/python3
"""rviz loads an rviz configuration of the package without error, headless (rviz_5d.test, rviz_5b.test).

The .test file runs the launch file without rviz (robot_description, robot_state_publisher, the
fkine node and the bag).  This test starts its own Xvfb (a free display number, chosen by Xvfb)
and rviz on it with ~config (software OpenGL), waits until rviz subscribes to /tf, then watches
it for ~watch seconds: rviz must stay alive and log no ``[ERROR]`` or ``[FATAL]`` line.  rviz gets
rosconsole's default line format (support.child_env), whatever the caller's ROSCONSOLE_FORMAT,
and its log must hold its severity-marked "rviz version" line, so the markers are really there
to be found.  At the end the screen must show the robot model (pixels of its orange links).

Private parameters: ~config (path of the .rviz file), ~watch (s, 10), ~startup_timeout (s, 60).
"""
import os
import re
import shutil
import subprocess
import tempfile
import time
import unittest
from pathlib import Path

import rosgraph
import roslib.packages
import rospy
import rostest

from support import display_env, start_xvfb, stop

PKG = "cw1"
NODE = "rviz_smoke"
BAD = ("[ERROR]", "[FATAL]")
INFO_LINE = re.compile(r"\[ INFO\] \[[0-9.]+\]: rviz version ")


class RvizSmokeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("rviz_smoke_test")
        cls.config = rospy.get_param("~config")
        cls.watch = float(rospy.get_param("~watch", 10.0))
        cls.startup_timeout = float(rospy.get_param("~startup_timeout", 60.0))
        cls.tmp = tempfile.mkdtemp(prefix="cw1_rviz_smoke_")
        cls.xvfb = cls.rviz = None
        cls.log_path = Path(cls.tmp) / "rviz.log"

    @classmethod
    def tearDownClass(cls):
        stop(cls.rviz)
        stop(cls.xvfb)
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def log_text(self):
        return self.log_path.read_text(errors="replace")

    def bad_lines(self):
        return [line for line in self.log_text().splitlines() if any(b in line for b in BAD)]

    def rviz_subscribes_tf(self):
        _, subscribers, _ = rosgraph.Master("/rviz_smoke_test").getSystemState()
        return any(topic == "/tf" and rospy.resolve_name(NODE) in nodes for topic, nodes in subscribers)

    def assert_healthy(self, when):
        self.assertIsNone(self.rviz.poll(), f"rviz exited ({self.rviz.returncode}) {when}:\n{self.log_text()[-3000:]}")
        self.assertEqual(self.bad_lines(), [], f"rviz logged errors {when}")

    def test_rviz_loads_config_without_error(self):
        self.assertTrue(os.path.isfile(self.config), self.config)
        self.assertIsNotNone(shutil.which("Xvfb"), "Xvfb not found (Debian package xvfb)")
        found = roslib.packages.find_node("rviz", "rviz")
        self.assertTrue(found, "rviz not found (Debian package rviz)")
        xlog = open(Path(self.tmp) / "xvfb.log", "wb")
        self.addCleanup(xlog.close)
        type(self).xvfb, display = start_xvfb(xlog)
        # the log is judged by its severity markers: the format is set here, not taken from the
        # caller (a ROSCONSOLE_FORMAT without ${severity} would make the check vacuous)
        # rviz joins the launch's namespace (where robot_description is), as a node of it would
        env = display_env(display, self.tmp, ROS_NAMESPACE=rospy.get_namespace())
        log = open(self.log_path, "wb")
        self.addCleanup(log.close)
        # rosconsole writes INFO to stdout, which C stdio block-buffers into a file whatever
        # ROSCONSOLE_STDOUT_LINE_BUFFERED says on some releases: stdbuf makes it line-buffered
        stdbuf = shutil.which("stdbuf")
        self.assertIsNotNone(stdbuf, "stdbuf not found (Debian package coreutils)")
        type(self).rviz = subprocess.Popen([stdbuf, "-oL", "-eL", found[0], "-d", self.config,
                                            f"__name:={NODE}"], env=env,
                                           stdout=log, stderr=subprocess.STDOUT, cwd=self.tmp,
                                           start_new_session=True)
        deadline = time.monotonic() + self.startup_timeout
        while not self.rviz_subscribes_tf():
            self.assert_healthy("while starting")
            self.assertLess(time.monotonic(), deadline, f"rviz not up after {self.startup_timeout} s")
            time.sleep(0.2)
        end = time.monotonic() + self.watch
        while time.monotonic() < end:           # the observation window of the smoke test
            self.assert_healthy("while running")
            time.sleep(0.2)
        self.assert_healthy("at the end")
        # the markers are there to be found: rviz's own startup line carries its severity
        self.assertTrue(any(INFO_LINE.search(line) for line in self.log_text().splitlines()),
                        f"no '[ INFO] ...: rviz version' line in the rviz log:\n{self.log_text()[-3000:]}")
        # the robot model is drawn: its orange links (material "Orange", 1.0 0.42 0.0) on screen
        from PIL import ImageGrab
        image = ImageGrab.grab(xdisplay=display).convert("RGB")
        orange = sum(1 for r, g, b in image.getdata() if r > 150 and 40 < g < 140 and b < 60 and r > 1.6 * g)
        self.assertGreater(orange, 2000, "no robot model on the rviz screen")


if __name__ == "__main__":
    rostest.rosrun(PKG, "rviz_smoke_test", RvizSmokeTest)
