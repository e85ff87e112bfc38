#!/usr/bin/python3
"""rostest: the forward-kinematics node survives every kind of bad JointState.

Each bad message gets a unique stamp and is followed by a good message with its
own stamp; the test waits for the good message's frames on /tf (messages on one
connection are handled in order, so the bad one has been handled by then).  At
the end: no transform carries the stamp of a bad message, every good message
gave exactly A1..A5 from base_link (once: a second message with the same stamp
is skipped too), and every transform ever seen is finite.
"""
import math
import threading
import unittest

import rospy
import rostest
from support import handshake, transform_is_finite
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

PKG = "cw1"
ARM = ["arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5"]
GRIPPER = ["gripper_finger_joint_l", "gripper_finger_joint_r"]
FRAMES = ["A1", "A2", "A3", "A4", "A5"]
TIMEOUT = 10.0
GOOD_Q = [0.3, -0.4, 0.5, -0.6, 0.7]

# (kind, names, positions): messages the node must skip.
BAD = [
    ("missing arm joint", ARM[:2] + ARM[3:], GOOD_Q[:2] + GOOD_Q[3:]),
    ("missing arm joints, only gripper", GRIPPER, [0.01, 0.01]),
    ("fewer positions than names", ARM, GOOD_Q[:4]),
    ("more positions than names", ARM, GOOD_Q + [0.1]),
    ("names without positions (velocity-only message)", ARM, []),
    ("NaN", ARM, GOOD_Q[:2] + [math.nan] + GOOD_Q[3:]),
    ("+inf", ARM, [math.inf] + GOOD_Q[1:]),
    ("-inf", ARM, GOOD_Q[:4] + [-math.inf]),
    ("duplicate arm joint, same value", ARM + ["arm_joint_2"], GOOD_Q + [GOOD_Q[1]]),
    ("duplicate arm joint, other value", ["arm_joint_3"] + ARM, [1.0] + GOOD_Q),
    ("duplicate gripper joint", ARM + GRIPPER + GRIPPER[:1], GOOD_Q + [0.0, 0.0, 0.0]),
    ("empty", [], []),
    ("no names, five positions", [], GOOD_Q),
    ("no names, seven positions", [], GOOD_Q + [0.0, 0.0]),
]


class FkineBadInputTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node("fkine_bad_input_test")
        cls.lock = threading.Condition()
        cls.seen = []              # every TransformStamped received on /tf
        cls.sub = rospy.Subscriber("/tf", TFMessage, cls.on_tf, queue_size=None)
        cls.pub = rospy.Publisher("joint_states", JointState, queue_size=100)
        deadline = rospy.get_time() + TIMEOUT
        while (cls.pub.get_num_connections() < 1 or cls.sub.get_num_connections() < 1) \
                and rospy.get_time() < deadline and not rospy.is_shutdown():
            rospy.sleep(0.05)
        # Probes at 1000 s + k ms: good messages, part of the record checked below.
        # Probes sent before the connections were complete never arrive.
        cls.probes = [s for s in handshake(cls.send_probe, cls.probe_arrived) if cls.probe_arrived(s)]

    @classmethod
    def send_probe(cls, k):
        stamp = rospy.Time.from_sec(1000.0 + 1e-3 * k)
        msg = JointState(name=list(ARM), position=list(GOOD_Q))
        msg.header.stamp = stamp
        cls.pub.publish(msg)
        return stamp

    @classmethod
    def probe_arrived(cls, stamp):
        with cls.lock:
            return sum(t.header.stamp == stamp for t in cls.seen) >= 5

    @classmethod
    def on_tf(cls, msg):
        with cls.lock:
            cls.seen.extend(msg.transforms)
            cls.lock.notify_all()

    def publish(self, stamp, names, positions):
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = list(names)
        msg.position = list(positions)
        self.pub.publish(msg)

    def wait_for(self, predicate, what):
        """Wait until predicate(seen transforms) is true; fail after TIMEOUT seconds."""
        deadline = rospy.get_time() + TIMEOUT
        with self.lock:
            while not predicate(self.seen):
                left = deadline - rospy.get_time()
                self.assertGreater(left, 0.0, f"timed out waiting for {what}")
                self.lock.wait(min(left, 0.1))

    def frames_at(self, stamp):
        return sorted(t.child_frame_id for t in self.seen if t.header.stamp == stamp)

    def send_good(self, stamp, names=ARM, positions=GOOD_Q):
        self.publish(stamp, names, positions)
        self.wait_for(lambda seen: len(self.frames_at(stamp)) >= 5,
                      f"frames of the good message at t = {stamp.to_sec()}")

    def test_bad_messages_are_skipped_and_the_node_keeps_working(self):
        self.assertGreaterEqual(self.pub.get_num_connections(), 1, "node not subscribed to /joint_states")
        self.assertGreaterEqual(self.sub.get_num_connections(), 1, "no /tf publisher connected")
        good, bad = list(self.probes), {}
        t = 2000.0
        self.send_good(rospy.Time.from_sec(t))
        good.append(rospy.Time.from_sec(t))
        for kind, names, positions in BAD:
            t += 1.0
            bad[rospy.Time.from_sec(t)] = kind
            self.publish(rospy.Time.from_sec(t), names, positions)
            t += 1.0
            self.send_good(rospy.Time.from_sec(t))
            good.append(rospy.Time.from_sec(t))
        # The stamp of the previous broadcast again, other positions: skipped (tf2 listeners
        # would ignore it); the one good message at that stamp stays the only one.
        repeated = good[-1]
        self.publish(repeated, ARM, [-v for v in GOOD_Q])
        # Still usable afterwards: shuffled names with the gripper, then a stamp that goes back.
        t += 1.0
        self.send_good(rospy.Time.from_sec(t), GRIPPER + ARM[::-1], [0.0, 0.0] + GOOD_Q[::-1])
        good.append(rospy.Time.from_sec(t))
        self.send_good(rospy.Time.from_sec(1500.0))
        good.append(rospy.Time.from_sec(1500.0))

        with self.lock:
            seen = list(self.seen)
        self.assertTrue(seen)
        for tr in seen:
            self.assertTrue(transform_is_finite(tr), f"non-finite transform on /tf: {tr}")
            self.assertEqual(tr.header.frame_id, "base_link")
        # (test_zero_stamp_is_replaced_by_now adds transforms stamped with the current time)
        stamps = {tr.header.stamp for tr in seen if tr.header.stamp < rospy.Time.from_sec(1e6)}
        leaked = sorted(f"{bad[s]} (t = {s.to_sec()})" for s in stamps if s in bad)
        self.assertEqual(leaked, [], "bad messages produced transforms")
        self.assertEqual(stamps, set(good), "transforms with stamps of no good message")
        for s in good:
            self.assertEqual(sorted(tr.child_frame_id for tr in seen if tr.header.stamp == s), FRAMES,
                             f"frames of the good message at t = {s.to_sec()}")
        # All good messages but the shuffled one carry GOOD_Q: the same transforms.
        def values(stamp):
            return sorted((tr.child_frame_id, tr.transform.translation.x, tr.transform.translation.y,
                           tr.transform.translation.z, tr.transform.rotation.x, tr.transform.rotation.y,
                           tr.transform.rotation.z, tr.transform.rotation.w)
                          for tr in seen if tr.header.stamp == stamp)
        self.assertEqual(values(repeated), values(good[0]), "transforms at the repeated stamp changed")

    def test_zero_stamp_is_replaced_by_now(self):
        before = rospy.Time.now()
        self.publish(rospy.Time(0), ARM, GOOD_Q)
        self.wait_for(lambda seen: any(t.header.stamp >= before for t in seen),
                      "frames of the zero-stamp message")
        after = rospy.Time.now()
        with self.lock:
            fresh = [t for t in self.seen if t.header.stamp >= before]
        self.assertEqual(sorted(t.child_frame_id for t in fresh), FRAMES)
        for t in fresh:
            self.assertLessEqual(t.header.stamp, after)
            self.assertTrue(transform_is_finite(t))


if __name__ == "__main__":
    rostest.rosrun(PKG, "fkine_bad_input", FkineBadInputTest)
