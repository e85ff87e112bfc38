#!/usr/bin/python3
"""launch/cw1q5d.launch and launch/cw1q5b.launch on their bundled bags (launch_5d_bag.test, launch_5b_bag.test).

The launch file plays the bag in a loop with its clock (use_sim_time).  The test reads the bag
itself, picks ~samples stamps spread over the whole bag (first and last message included) and
waits (for several passes of the bag at most) until A1..A5 have been broadcast on /tf with
exactly each of those stamps (base_link -> Ai); every stamp the fkine node broadcasts must be one
of the bag's stamps.  At ~samples more stamps, 0.5 s away from the ends of the bag (a tf2 listener
clears its buffer when the looping clock jumps back, and drops the first stamps of a pass as
repeats of the previous pass), the tf2 buffer (cache longer than the bag) must return:

* the broadcast A1..A5 at that stamp;
* arm_link_ee, from the package's robot_state_publisher on the same readings and stamp, agrees
  with A5: position within ~ee_position_tolerance [m], rotation matrix within
  ~ee_rotation_tolerance (5d: the same frame; 5b: the same orientation, origins as far apart as
  the two arms' link lengths).

A frame the node does not broadcast (A6) must not exist.

Private parameters: ~bag (path), ~samples (int, 10), ~ee_position_tolerance, ~ee_rotation_tolerance,
~timeout (wall seconds for the whole collection, 100).
"""
import threading
import time
import unittest

import numpy as np
import rosbag
import rospy
import rostest
import tf2_ros
from tf2_msgs.msg import TFMessage

from support import pose

PKG = "cw1"
BASE = "base_link"
FRAMES = ("A1", "A2", "A3", "A4", "A5")
EE = "arm_link_ee"
RSP_LAST_MOVING = "arm_link_5"      # robot_state_publisher's last joint-driven frame


class LaunchBagTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("launch_bag_test")
        cls.bag_path = rospy.get_param("~bag")
        cls.pos_tol = float(rospy.get_param("~ee_position_tolerance"))
        cls.rot_tol = float(rospy.get_param("~ee_rotation_tolerance"))
        n_samples = int(rospy.get_param("~samples", 10))
        timeout = float(rospy.get_param("~timeout", 100.0))
        with rosbag.Bag(cls.bag_path) as bag:
            cls.bag_stamps = [m.header.stamp for _, m, _ in bag.read_messages(topics=["/joint_states"])]
        n = len(cls.bag_stamps)
        margin = 25   # messages: 0.5 s at 50 Hz

        def spread(first, last):
            return [cls.bag_stamps[i] for i in np.unique(np.linspace(first, last, n_samples).round().astype(int))]

        cls.samples = spread(0, n - 1)                      # looked for on /tf
        cls.lookups = spread(margin, n - 1 - margin)        # looked up in the tf2 buffer

        cls.lock = threading.Lock()
        cls.raw = {name: {} for name in FRAMES}     # child -> {stamp ns: (p, R)} from /tf
        cls.rsp_stamps = set()                      # stamps robot_state_publisher broadcast
        cls.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        cls.sub = rospy.Subscriber("/tf", TFMessage, cls._on_tf, queue_size=200)

        cls.found = {}          # lookup stamp ns -> {"A1": (p, R) from the buffer, ..., EE: ...}
        deadline = time.monotonic() + timeout
        unseen = {s.to_nsec() for s in cls.samples}
        pending = {s.to_nsec(): s for s in cls.lookups}
        while (unseen or pending) and time.monotonic() < deadline and not rospy.is_shutdown():
            with cls.lock:
                have = {name: set(v) for name, v in cls.raw.items()}
                rsp = set(cls.rsp_stamps)
            unseen = {key for key in unseen if not all(key in have[name] for name in FRAMES)}
            for key, stamp in list(pending.items()):
                if not all(key in have[name] for name in FRAMES) or key not in rsp:
                    continue
                if not all(cls.buffer.can_transform(BASE, f, stamp) for f in FRAMES + (EE,)):
                    continue
                cls.found[key] = {f: pose(cls.buffer.lookup_transform(BASE, f, stamp).transform)
                                  for f in FRAMES + (EE,)}
                del pending[key]
            time.sleep(0.02)
        cls.unseen = sorted(unseen)
        cls.pending = sorted(pending)

    @classmethod
    def tearDownClass(cls):
        cls.sub.unregister()
        cls.listener.unregister()

    @classmethod
    def _on_tf(cls, msg):
        with cls.lock:
            for t in msg.transforms:
                stamp = t.header.stamp.to_nsec()
                if t.header.frame_id == BASE and t.child_frame_id in cls.raw:
                    cls.raw[t.child_frame_id][stamp] = pose(t.transform)
                elif t.child_frame_id == RSP_LAST_MOVING:
                    cls.rsp_stamps.add(stamp)

    def test_sim_time_is_on(self):
        self.assertIs(rospy.get_param("/use_sim_time"), True)
        self.assertGreater(rospy.Time.now(), self.bag_stamps[0] - rospy.Duration(1.0))

    def test_frames_arrive_at_every_sampled_stamp(self):
        self.assertGreaterEqual(len(self.samples), 10)
        self.assertEqual(self.samples[0], self.bag_stamps[0])
        self.assertEqual(self.samples[-1], self.bag_stamps[-1])
        self.assertEqual(self.unseen, [], "A1..A5 never broadcast with these bag stamps [ns]")

    def test_buffer_has_frames_at_every_lookup_stamp(self):
        self.assertGreaterEqual(len(self.lookups), 10)
        self.assertEqual(self.pending, [], "A1..A5 or arm_link_ee not in the tf2 buffer at these bag stamps [ns]")

    def test_broadcast_stamps_are_bag_stamps(self):
        bag = {s.to_nsec() for s in self.bag_stamps}
        with self.lock:
            seen = {name: set(v) for name, v in self.raw.items()}
        for name in FRAMES:
            self.assertTrue(seen[name], f"{name} never broadcast")
            self.assertLessEqual(seen[name], bag, f"{name}: stamps that are not in the bag")

    def test_buffer_returns_the_broadcast_transforms(self):
        self.assertTrue(self.found)
        with self.lock:
            raw = {name: dict(v) for name, v in self.raw.items()}
        for key, frames in self.found.items():
            for name in FRAMES:
                p, R = frames[name]
                np.testing.assert_allclose(p, raw[name][key][0], atol=1e-12, err_msg=f"{name} at {key}")
                np.testing.assert_allclose(R, raw[name][key][1], atol=1e-12, err_msg=f"{name} at {key}")

    def test_a5_agrees_with_arm_link_ee(self):
        self.assertEqual(self.pending, [])
        for key, frames in self.found.items():
            p5, R5 = frames["A5"]
            pe, Re = frames[EE]
            self.assertLess(np.linalg.norm(p5 - pe), self.pos_tol, f"A5 vs {EE} position at {key}")
            self.assertLess(np.abs(R5 - Re).max(), self.rot_tol, f"A5 vs {EE} rotation at {key}")

    def test_frames_are_proper_rotations(self):
        for key, frames in self.found.items():
            for name in FRAMES:
                R = frames[name][1]
                np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
                self.assertAlmostEqual(np.linalg.det(R), 1.0, places=9)

    def test_no_sixth_frame(self):
        self.assertTrue(self.found)
        self.assertTrue(self.buffer._frameExists("A5"))
        self.assertFalse(self.buffer._frameExists("A6"))
        self.assertFalse(self.buffer.can_transform(BASE, "A6", rospy.Time(0)))


if __name__ == "__main__":
    rostest.rosrun(PKG, "launch_bag_test", LaunchBagTest)
