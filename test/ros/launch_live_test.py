#!/usr/bin/python3
"""launch/cw1q5d.launch with play_bag:=false (included by launch_5d_live.test).

Without the bag the launch file plays nothing and leaves /use_sim_time unset: no /clock, ROS time
is the wall clock.  The nodes listen to live /joint_states: the test publishes URDF readings
(seeded random configurations inside the URDF limits, stamped with the current time) and checks
that A1..A5 come back with those stamps and that A5 is robot_state_publisher's arm_link_ee
within 1e-6 m (and its rotation within 1e-6).
"""
import threading
import time
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
import tf2_ros
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from cw1.models import YOUBOT_5D
from support import handshake, pose

PKG = "cw1"
BASE = "base_link"
FRAMES = ("A1", "A2", "A3", "A4", "A5")
EE = "arm_link_ee"
NAMES = list(YOUBOT_5D.joint_names) + ["gripper_finger_joint_l", "gripper_finger_joint_r"]
TOL = 1e-6


class LaunchLiveTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("launch_live_test")
        cls.lock = threading.Lock()
        cls.seen = {name: set() for name in FRAMES}
        cls.sub = rospy.Subscriber("/tf", TFMessage, cls._on_tf, queue_size=100)
        cls.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        cls.pub = rospy.Publisher("/joint_states", JointState, queue_size=10)
        cls.rng = np.random.default_rng(20240611)
        handshake(cls.probe, lambda stamp: cls.buffer.can_transform(BASE, EE, stamp)
                  and cls.buffer.can_transform(BASE, "A5", stamp))

    @classmethod
    def tearDownClass(cls):
        cls.sub.unregister()
        cls.listener.unregister()

    @classmethod
    def _on_tf(cls, msg):
        with cls.lock:
            for t in msg.transforms:
                if t.header.frame_id == BASE and t.child_frame_id in cls.seen:
                    cls.seen[t.child_frame_id].add(t.header.stamp.to_nsec())

    @classmethod
    def send(cls, q_arm):
        msg = JointState()
        msg.header.stamp = rospy.Time.now()
        msg.name = NAMES
        msg.position = list(q_arm) + [0.005, 0.005]
        cls.pub.publish(msg)
        return msg.header.stamp

    @classmethod
    def probe(cls, k):
        return cls.send((YOUBOT_5D.lower + YOUBOT_5D.upper) / 2)

    def wait_for(self, stamp, frames, timeout=10.0):
        for frame in frames:
            self.assertTrue(self.buffer.can_transform(BASE, frame, stamp, rospy.Duration(timeout)),
                            f"no {frame} at {stamp.to_sec():.6f}")

    def test_no_sim_time_and_no_bag(self):
        self.assertFalse(rospy.has_param("/use_sim_time"))
        publishers, _, _ = rosgraph.Master("/launch_live_test").getSystemState()
        self.assertEqual([p for t, p in publishers if t == "/clock"], [])
        node_names = {n for _, nodes in publishers for n in nodes}
        self.assertNotIn("/bag_player", node_names)
        self.assertIn("/fkine_5d", node_names)
        # ROS time is the wall clock
        self.assertAlmostEqual(rospy.Time.now().to_sec(), time.time(), delta=1.0)

    def test_live_readings_give_arm_link_ee(self):
        for _ in range(5):
            q = self.rng.uniform(YOUBOT_5D.lower, YOUBOT_5D.upper)
            stamp = self.send(q)
            self.wait_for(stamp, FRAMES + (EE,))
            with self.lock:
                for name in FRAMES:
                    self.assertIn(stamp.to_nsec(), self.seen[name], f"{name} not broadcast with the sent stamp")
            a5 = self.buffer.lookup_transform(BASE, "A5", stamp).transform
            ee = self.buffer.lookup_transform(BASE, EE, stamp).transform
            p5 = np.array([a5.translation.x, a5.translation.y, a5.translation.z])
            pe = np.array([ee.translation.x, ee.translation.y, ee.translation.z])
            self.assertLess(np.linalg.norm(p5 - pe), TOL, f"q = {q}")
            self.assertLess(np.abs(pose(a5)[1] - pose(ee)[1]).max(), TOL)

    def test_no_sixth_frame(self):
        self.assertTrue(self.buffer._frameExists("A5"))
        self.assertFalse(self.buffer._frameExists("A6"))


if __name__ == "__main__":
    rostest.rosrun(PKG, "launch_live_test", LaunchLiveTest)
