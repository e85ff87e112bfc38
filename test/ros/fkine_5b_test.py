#!/usr/bin/python3
"""rostest: the 5b forward-kinematics node (cw1q5b_node.py) against an independent PyKDL chain.

The chain is built here from the coursework figure's DH table (standard DH,
A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)), so the node's numbers are
checked against KDL's, not against the cw1 library's.  Every JointState carries
its own stamp and the frames are looked up AT that stamp through a tf2 buffer.
"""
import math
import unittest

import numpy as np
import PyKDL
import rospy
import rostest
from support import handshake, kdl_frame_to_array, transform_to_array
import tf2_ros
import yaml
from sensor_msgs.msg import JointState

PKG = "cw1"
ARM = ["arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5"]
GRIPPER = ["gripper_finger_joint_l", "gripper_finger_joint_r"]
OTHER = ["j1", "j2", "j3", "j4", "j5"]        # ~joint_names of the second instance (.test file)
FRAMES = ["A1", "A2", "A3", "A4", "A5"]
OTHER_FRAMES = ["U1", "U2", "U3", "U4", "U5"]  # ~frame_prefix U, ~base_frame u_base
# The coursework figure (simplified youBot arm): (a [m], alpha [rad], d [m], theta offset [rad]).
DH_5B = [
    (0.0, -math.pi / 2, 0.147, 0.0),
    (0.155, 0.0, 0.0, -math.pi / 2),
    (0.135, 0.0, 0.0, 0.0),
    (0.0, -math.pi / 2, 0.0, -math.pi / 2),
    (0.0, 0.0, 0.218, 0.0),
]
# Figure: at q = 0 every frame origin is on the base z axis at these heights [m].
HOME_Z = [0.147, 0.302, 0.437, 0.437, 0.655]
TIMEOUT = rospy.Duration(10.0)
TOL = 1e-9


def kdl_frames(q):
    """Base -> frame i (i = 1..5) as 4x4 arrays, from a PyKDL chain of the DH table."""
    chain = PyKDL.Chain()
    for a, alpha, d, theta in DH_5B:
        chain.addSegment(PyKDL.Segment(PyKDL.Joint(PyKDL.Joint.RotZ), PyKDL.Frame.DH(a, alpha, d, theta)))
    solver = PyKDL.ChainFkSolverPos_recursive(chain)
    jq = PyKDL.JntArray(len(q))
    for i, v in enumerate(q):
        jq[i] = v
    out = []
    for seg in range(1, chain.getNrOfSegments() + 1):
        f = PyKDL.Frame()
        if solver.JntToCart(jq, f, seg) < 0:
            raise RuntimeError("KDL forward kinematics failed")
        out.append(kdl_frame_to_array(f))
    return out


class Fkine5bTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node("fkine_5b_test")
        cls.rng = np.random.default_rng(20240505)
        cls.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(1000.0))
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        cls.pub = rospy.Publisher("joint_states", JointState, queue_size=100)
        cls.other_pub = rospy.Publisher("other_joint_states", JointState, queue_size=100)
        cls.next_stamp = 1000.5
        deadline = rospy.Time.now() + TIMEOUT
        # Both nodes subscribed, and both connected to the listener's /tf subscription
        # (a transform sent before that connection exists is lost).
        while (cls.pub.get_num_connections() < 1 or cls.other_pub.get_num_connections() < 1
               or cls.listener.tf_sub.get_num_connections() < 2) \
                and rospy.Time.now() < deadline and not rospy.is_shutdown():
            rospy.sleep(0.05)
        # Probes (home pose, 500 s + k ms) until each node's frames come back.
        for pub, names, base, last in ((cls.pub, ARM, "base_link", FRAMES[-1]),
                                       (cls.other_pub, [], "u_base", OTHER_FRAMES[-1])):
            handshake(lambda k, pub=pub, names=names: cls.probe(pub, names, 500.0 + 1e-3 * k),
                      lambda stamp, base=base, last=last: cls.buffer.can_transform(base, last, stamp))

    @classmethod
    def probe(cls, pub, names, t):
        msg = JointState(name=list(names), position=[0.0] * 5)
        msg.header.stamp = rospy.Time.from_sec(t)
        pub.publish(msg)
        return msg.header.stamp

    def setUp(self):
        self.assertGreaterEqual(self.pub.get_num_connections(), 1, "node not subscribed to /joint_states")
        self.assertGreaterEqual(self.other_pub.get_num_connections(), 1,
                                "second node not subscribed to /other_joint_states")
        self.assertGreaterEqual(self.listener.tf_sub.get_num_connections(), 2,
                                "the nodes' /tf publishers are not connected")

    def stamp(self):
        """A fresh, increasing stamp (1000.5 s, 1001.5 s, ...)."""
        t = rospy.Time.from_sec(self.next_stamp)
        type(self).next_stamp += 1.0
        return t

    def send(self, names, positions, pub=None, base="base_link", frames=FRAMES):
        """Publish one JointState with a fresh stamp; return the frames at that stamp (4x4 arrays)."""
        msg = JointState()
        msg.header.stamp = self.stamp()
        msg.name = list(names)
        msg.position = list(positions)
        (pub or self.pub).publish(msg)
        return msg.header.stamp, [self.lookup(base, f, msg.header.stamp) for f in frames]

    def lookup(self, parent, child, stamp):
        ok = self.buffer.can_transform(parent, child, stamp, TIMEOUT)
        self.assertTrue(ok, f"no transform {parent} -> {child} at t = {stamp.to_sec()}")
        return transform_to_array(self.buffer.lookup_transform(parent, child, stamp).transform)

    def assert_frames(self, got, q):
        for i, (T, R) in enumerate(zip(got, kdl_frames(q))):
            err = np.abs(T - R).max()
            self.assertLess(err, TOL, f"frame A{i + 1} at q = {list(q)}: max |T - T_kdl| = {err:.3g}\n"
                                      f"{T}\nexpected\n{R}")

    def arm_message(self, q, gripper=(0.005, 0.011)):
        """Arm joints plus gripper joints, in a random order."""
        names = ARM + GRIPPER
        values = list(q) + list(gripper)
        order = self.rng.permutation(len(names))
        return [names[k] for k in order], [values[k] for k in order]

    def test_home_stack(self):
        _, got = self.send(ARM, [0.0] * 5)
        for i, (T, z) in enumerate(zip(got, HOME_Z)):
            np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, z], rtol=0, atol=TOL,
                                       err_msg=f"origin of A{i + 1} at q = 0")
        self.assert_frames(got, [0.0] * 5)

    def test_random_configurations_shuffled_with_gripper(self):
        for _ in range(10):
            q = self.rng.uniform(-math.pi, math.pi, 5)
            names, values = self.arm_message(q, self.rng.uniform(0.0, 0.0115, 2))
            _, got = self.send(names, values)
            self.assert_frames(got, q)

    def test_gripper_values_are_ignored(self):
        q = self.rng.uniform(-math.pi, math.pi, 5)
        names, values = self.arm_message(q, (math.nan, math.inf))
        _, got = self.send(names, values)
        self.assert_frames(got, q)

    def test_frames_hang_from_base_and_nothing_else_is_broadcast(self):
        stamp, _ = self.send(ARM, self.rng.uniform(-math.pi, math.pi, 5))
        for absent in ("A6", "A0"):
            self.assertFalse(self.buffer.can_transform("base_link", absent, stamp, rospy.Duration(0.5)),
                             f"frame {absent} must not exist")
        tree = yaml.safe_load(self.buffer.all_frames_as_yaml())
        for f in FRAMES:
            self.assertEqual(tree[f]["parent"], "base_link", f"parent of {f}")
        self.assertEqual({f for f in tree if f.startswith("A")}, set(FRAMES))

    def test_second_instance_custom_names_frames_and_topic(self):
        q = self.rng.uniform(-math.pi, math.pi, 5)
        order = self.rng.permutation(5)
        _, got = self.send([OTHER[k] for k in order], [q[k] for k in order],
                           pub=self.other_pub, base="u_base", frames=OTHER_FRAMES)
        self.assert_frames(got, q)

    def test_second_instance_accepts_unnamed_positions(self):
        q = self.rng.uniform(-math.pi, math.pi, 5)
        _, got = self.send([], q, pub=self.other_pub, base="u_base", frames=OTHER_FRAMES)
        self.assert_frames(got, q)


if __name__ == "__main__":
    rostest.rosrun(PKG, "fkine_5b", Fkine5bTest)
