#!/usr/bin/python3
"""rostest: kill the fkine node while the bundled bag plays; roslaunch respawns it.

The .test file includes launch/cw1q5d.launch (bag in a loop with its clock, robot_state_publisher,
fkine_5d with respawn="true", no rviz).  `~kills` times (3), the test sends SIGKILL to fkine_5d's
process (PID over XML-RPC), waits for a new process to register, and measures the outage seen by a
/tf subscriber: the longest interval without a base_link -> A1..A5 message around the kill (wall
clock).  Each outage must be under `~max_outage` seconds (2).  After each respawn the frames must be
right: for 5d, A5 is arm_link_ee of the URDF, and A1, A2, A3 sit at the origins of arm_link_2,
arm_link_3, arm_link_4; robot_state_publisher computes those from the same joint states, so the
test looks both up through a tf2 buffer at a stamp both published and compares them (1e-6).
"""
import os
import signal
import sys
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from tf2_msgs.msg import TFMessage
from support import wait_until, node_pid, transform_is_finite

PKG = "cw1"
NODE = "fkine_5d"                 # in this test's namespace (the launch's)
FRAMES = ("A1", "A2", "A3", "A4", "A5")
# DH frame -> URDF link with the same origin (and, for A5, the same axes)
SAME_ORIGIN = {"A1": "arm_link_2", "A2": "arm_link_3", "A3": "arm_link_4", "A5": "arm_link_ee"}
# the links robot_state_publisher moves (arm_link_ee hangs on arm_link_5 by a fixed joint)
URDF_MOVING = ("arm_link_1", "arm_link_2", "arm_link_3", "arm_link_4", "arm_link_5")


def matrix(t):
    q, p = t.transform.rotation, t.transform.translation
    x, y, z, w = q.x, q.y, q.z, q.w
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = (p.x, p.y, p.z)
    return T


class RespawnTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("reliability_respawn_test")
        cls.lock = threading.Lock()
        cls.arrivals = []       # wall-clock arrival times of base_link -> A* messages
        cls.stamps = []         # their stamps
        cls.bad = []            # non-finite transforms, from anybody
        cls.urdf_stamps = {link: set() for link in URDF_MOVING}   # robot_state_publisher's
        cls.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(30.0))
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        cls.sub = rospy.Subscriber("/tf", TFMessage, cls.on_tf, queue_size=None)

    @classmethod
    def on_tf(cls, msg):
        now = time.monotonic()
        for t in msg.transforms:
            if not transform_is_finite(t):
                cls.bad.append(t)
        if msg.transforms and msg.transforms[0].child_frame_id == "A1":
            with cls.lock:
                cls.arrivals.append(now)
                cls.stamps.append(msg.transforms[0].header.stamp)
        else:
            for t in msg.transforms:
                if t.child_frame_id in URDF_MOVING:
                    cls.urdf_stamps[t.child_frame_id].add(t.header.stamp)

    def frames_since(self, t):
        with self.lock:
            return sum(1 for a in self.arrivals if a > t)

    def check_frames_against_urdf(self, after):
        """A frame stamp received after `after`: fkine's frames vs robot_state_publisher's links."""
        def common():
            # robot_state_publisher may skip a joint state when busy; a lookup at such a stamp
            # would interpolate its links, so compare at stamps it did publish
            with self.lock:
                return [s for a, s in zip(self.arrivals, self.stamps)
                        if a > after and all(s in self.urdf_stamps[link] for link in URDF_MOVING)]
        wait_until(lambda: len(common()) >= 5, 30, "stamps published by both nodes")
        stamp = common()[2]
        timeout = rospy.Duration(10.0)
        for frame, link in SAME_ORIGIN.items():
            for child in (frame, link):
                self.assertTrue(self.buffer.can_transform("base_link", child, stamp, timeout),
                                f"base_link -> {child} at {stamp.to_sec()}")
            A = matrix(self.buffer.lookup_transform("base_link", frame, stamp))
            L = matrix(self.buffer.lookup_transform("base_link", link, stamp))
            np.testing.assert_allclose(A[:3, 3], L[:3, 3], rtol=0, atol=1e-6, err_msg=frame)
            if frame == "A5":
                np.testing.assert_allclose(A[:3, :3], L[:3, :3], rtol=0, atol=1e-6)
        self.assertFalse(self.buffer.can_transform("base_link", "A6", stamp, rospy.Duration(0.1)))

    def test_kill_and_respawn(self):
        kills = rospy.get_param("~kills")
        max_outage = rospy.get_param("~max_outage")
        wait_until(lambda: node_pid(NODE) is not None, 60, f"{NODE}")
        wait_until(lambda: self.frames_since(0.0) >= 50, 60, "frames from the bag")
        outages = []
        for k in range(kills):
            pid = node_pid(NODE)
            self.assertIsNotNone(pid)
            t_kill = time.monotonic()
            os.kill(pid, signal.SIGKILL)
            wait_until(lambda: node_pid(NODE) not in (None, pid), 60, "a new fkine_5d process")
            t_new = time.monotonic()
            wait_until(lambda: self.frames_since(t_new) >= 25, 60, "frames from the new process")
            with self.lock:
                window = [a for a in self.arrivals if a > t_kill - 1.0]
            outage = max(b - a for a, b in zip(window, window[1:]))
            outages.append(outage)
            print(f"[reliability_respawn] kill {k + 1}: new process registered "
                  f"{t_new - t_kill:.2f} s after SIGKILL, longest gap in the frames "
                  f"{outage:.2f} s", file=sys.stderr)
            self.check_frames_against_urdf(t_new)
        print(f"[reliability_respawn] outages {[round(o, 2) for o in outages]} s "
              f"(max {max(outages):.2f} s)", file=sys.stderr)
        self.assertEqual(self.bad, [], "non-finite transforms on /tf")
        for o in outages:
            self.assertLess(o, max_outage)


if __name__ == "__main__":
    rostest.rosrun(PKG, "reliability_respawn", RespawnTest)
