#!/usr/bin/python3
"""rostest: the 5d forward-kinematics node (cw1q5d_node.py) against robot_state_publisher.

robot_state_publisher runs on the package's youBot xacro and receives the same
JointStates as the node.  For seeded random configurations within the URDF
limits, looked up through one tf2 buffer at each message's stamp:
  A1, A2, A3 are at the origins of arm_link_2, arm_link_3, arm_link_4;
  A4 is on the axis of arm_joint_5;
  A5 is at the origin of arm_link_ee with the same z axis;
  z of Ai (i = 1..4) is the axis of arm_joint_(i+1), signed so that it is the URDF axis
  vector times the sign of that vector's largest-magnitude component.
The joint axes and limits are read from /robot_description with urdf_parser_py.
"""
import unittest

import numpy as np
import rospy
import rostest
from support import handshake, transform_to_array
import tf2_ros
from sensor_msgs.msg import JointState
from urdf_parser_py.urdf import URDF

PKG = "cw1"
ARM = ["arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5"]
GRIPPER = ["gripper_finger_joint_l", "gripper_finger_joint_r"]
FRAMES = ["A1", "A2", "A3", "A4", "A5"]
LINKS = ["arm_link_2", "arm_link_3", "arm_link_4", "arm_link_5", "arm_link_ee"]
N_CONFIGS = 20
TIMEOUT = rospy.Duration(10.0)
TOL = 1e-6


def distance_to_line(p, origin, direction):
    d = direction / np.linalg.norm(direction)
    v = p - origin
    return np.linalg.norm(v - np.dot(v, d) * d)


class Fkine5dTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node("fkine_5d_test")
        cls.robot = URDF.from_xml_string(rospy.get_param("robot_description"))
        cls.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(1000.0))
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        cls.pub = rospy.Publisher("joint_states", JointState, queue_size=100)
        deadline = rospy.Time.now() + TIMEOUT
        # robot_state_publisher and the node under test: both subscribed to /joint_states and
        # connected to the listener's /tf (a transform sent before that is lost), and
        # robot_state_publisher's fixed joints received on /tf_static.
        while (cls.pub.get_num_connections() < 2 or cls.listener.tf_sub.get_num_connections() < 2
               or not cls.buffer.can_transform("arm_link_5", "arm_link_ee", rospy.Time(0))) \
                and rospy.Time.now() < deadline and not rospy.is_shutdown():
            rospy.sleep(0.05)
        # Probes (500 s + k/2 s: robot_state_publisher wants stamps well apart) until the
        # frames of both the node and robot_state_publisher come back.
        handshake(cls.probe, lambda stamp: cls.buffer.can_transform("base_link", "A5", stamp)
                  and cls.buffer.can_transform("base_link", "arm_link_4", stamp))

    @classmethod
    def probe(cls, k):
        msg = JointState(name=list(ARM), position=[0.1] * 5)
        msg.header.stamp = rospy.Time.from_sec(500.0 + 0.5 * k)
        cls.pub.publish(msg)
        return msg.header.stamp

    def lookup(self, child, stamp):
        ok = self.buffer.can_transform("base_link", child, stamp, TIMEOUT)
        self.assertTrue(ok, f"no transform base_link -> {child} at t = {stamp.to_sec()}")
        return transform_to_array(self.buffer.lookup_transform("base_link", child, stamp).transform)

    def joint(self, name):
        return self.robot.joint_map[name]

    def test_frames_against_robot_state_publisher(self):
        self.assertEqual(self.pub.get_num_connections(), 2,
                         "robot_state_publisher and the node must both subscribe to /joint_states")
        self.assertGreaterEqual(self.listener.tf_sub.get_num_connections(), 2,
                                "/tf of robot_state_publisher and of the node not connected")
        rng = np.random.default_rng(5)
        lower = np.array([self.joint(j).limit.lower for j in ARM])
        upper = np.array([self.joint(j).limit.upper for j in ARM])
        # URDF axis of joints 2..5 and the sign that makes it z_(i-1) of the DH frames.
        axes = [np.array(self.joint(j).axis, dtype=float) for j in ARM]
        signs = [1.0 if a[np.argmax(np.abs(a))] > 0 else -1.0 for a in axes]
        g_lower = [self.joint(j).limit.lower for j in GRIPPER]
        g_upper = [self.joint(j).limit.upper for j in GRIPPER]
        for k in range(N_CONFIGS):
            q = rng.uniform(lower, upper)
            if k == 0:
                q = lower.copy()       # the end stops are configurations too
            elif k == 1:
                q = upper.copy()
            msg = JointState()
            # robot_state_publisher needs increasing stamps at least 1/publish_frequency apart.
            msg.header.stamp = rospy.Time.from_sec(1000.5 + 0.5 * k)
            msg.name = GRIPPER + ARM[::-1]
            msg.position = list(rng.uniform(g_lower, g_upper)) + list(q[::-1])
            self.pub.publish(msg)
            stamp = msg.header.stamp
            A = [self.lookup(f, stamp) for f in FRAMES]
            L = dict((name, self.lookup(name, stamp)) for name in LINKS)
            where = f"config {k}, q = {q.tolist()}"
            for i in range(3):
                np.testing.assert_allclose(A[i][:3, 3], L[LINKS[i]][:3, 3], rtol=0, atol=TOL,
                                           err_msg=f"A{i + 1} not at the origin of {LINKS[i]}, {where}")
            # Joint i+1 rotates about the axis through the origin of its child link, along
            # the URDF axis (given in the joint frame = the child link frame).
            for i in range(4):
                child = L[LINKS[i]]
                axis = child[:3, :3] @ axes[i + 1]
                self.assertLess(distance_to_line(A[i][:3, 3], child[:3, 3], axis), TOL,
                                f"origin of A{i + 1} not on the axis of {ARM[i + 1]}, {where}")
                np.testing.assert_allclose(A[i][:3, 2], signs[i + 1] * axis, rtol=0, atol=TOL,
                                           err_msg=f"z of A{i + 1} not along {ARM[i + 1]}, {where}")
            ee = L["arm_link_ee"]
            np.testing.assert_allclose(A[4][:3, 3], ee[:3, 3], rtol=0, atol=TOL,
                                       err_msg=f"A5 not at the origin of arm_link_ee, {where}")
            np.testing.assert_allclose(A[4][:3, 2], ee[:3, 2], rtol=0, atol=TOL,
                                       err_msg=f"z of A5 not the z of arm_link_ee, {where}")
        self.assertFalse(self.buffer.can_transform("base_link", "A6", stamp, rospy.Duration(0.5)),
                         "frame A6 must not exist")


if __name__ == "__main__":
    rostest.rosrun(PKG, "fkine_5d", Fkine5dTest)
