#!/usr/bin/python3
"""rostest: `rosbag play --loop` makes the joint-state stamps (and the bag's clock) jump back.

The .test file includes launch/cw1q5b.launch with the bundled 24 s bag looping at `rate` 8 (one
loop every 3 s, with --clock and use_sim_time as the launch file does).  The test waits for
`~jumps` backward jumps of the stamps of the base_link -> A1..A5 messages and checks:

* fkine_5b keeps broadcasting across every jump (the same process throughout: PID over XML-RPC),
  and nothing non-finite ever appears on /tf;
* it logs the jump with what listeners will see, throttled (at most ceil(duration / warn_period)
  + 1 such warnings), and logs no error;
* what a listener sees: a tf2 listener on the bag's clock ignores the frames that arrive before
  its clock jumps back (TF_OLD_DATA; the count is printed), then clears its buffer and answers
  lookups at the new stamps with the node's values (compared with the raw /tf message).
"""
import math
import sys
import threading
import time
import unittest

import rospy
import rostest
import tf2_ros
from rosgraph_msgs.msg import Log
from tf2_msgs.msg import TFMessage
from support import wait_until, node_pid, transform_is_finite

PKG = "cw1"
NODE = "fkine_5b"                 # in this test's namespace (the launch's)


class BagLoopTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("reliability_bag_loop_test")
        cls.lock = threading.Lock()
        cls.frames = []         # (wall arrival, TFMessage) of base_link -> A*
        cls.bad = []
        cls.logs = []
        cls.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(10.0))
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        cls.tf_sub = rospy.Subscriber("/tf", TFMessage, cls.on_tf, queue_size=None)
        cls.log_sub = rospy.Subscriber("/rosout", Log, cls.on_log, queue_size=None)

    @classmethod
    def on_tf(cls, msg):
        now = time.monotonic()
        for t in msg.transforms:
            if not transform_is_finite(t):
                cls.bad.append(t)
        if msg.transforms and msg.transforms[0].child_frame_id == "A1":
            with cls.lock:
                cls.frames.append((now, msg))

    @classmethod
    def on_log(cls, msg):
        if msg.name == rospy.resolve_name(NODE):
            with cls.lock:
                cls.logs.append(msg)

    def jumps(self):
        """Indices i of self.frames where the stamp is earlier than at i - 1."""
        with self.lock:
            stamps = [m.transforms[0].header.stamp for _, m in self.frames]
        return [i for i in range(1, len(stamps)) if stamps[i] < stamps[i - 1]], stamps

    def test_loop(self):
        wanted = rospy.get_param("~jumps")
        warn_period = float(rospy.get_param(f"{NODE}/warn_period", 5.0))
        wait_until(lambda: node_pid(NODE) is not None, 60, NODE)
        pid = node_pid(NODE)
        wait_until(lambda: len(self.frames) > 0, 60, "the first frames")
        start = time.monotonic()

        def enough():
            idx, stamps = self.jumps()
            return len(idx) >= wanted and len(stamps) - idx[-1] >= 100
        wait_until(enough, 120, f"{wanted} backward jumps of the stamps")
        duration = time.monotonic() - start
        idx, stamps = self.jumps()

        # what a listener on the bag's clock sees after the last jump: the frames that arrive
        # before its clock jumps back are older than its newest data by more than its cache
        # time (TF_OLD_DATA, ignored); then it clears its buffer and takes the new stamps
        with self.lock:
            after_jump = [m.transforms[0].header.stamp for _, m in self.frames[idx[-1]:idx[-1] + 100]]
        missed = 0
        for s in after_jump:
            if self.buffer.can_transform("base_link", "A1", s, rospy.Duration(0)):
                break
            missed += 1
        # After the jumps the listener answers at the newest stamps with the node's values. The
        # bag keeps looping (another jump clears the buffer again), so poll the newest frame.
        later = None
        deadline = time.monotonic() + 20.0
        while later is None and time.monotonic() < deadline:
            with self.lock:
                _, newest = self.frames[-1]
            stamp = newest.transforms[0].header.stamp
            try:
                got = self.buffer.lookup_transform("base_link", "A5", stamp).transform
                later = newest
            except tf2_ros.TransformException:      # not (or no longer) in the buffer
                time.sleep(0.01)
        self.assertIsNotNone(later, "tf2 listener never answered base_link -> A5 at a new stamp "
                             "after the jumps")
        sent = later.transforms[4].transform
        for a, b in ((got.translation.x, sent.translation.x), (got.translation.y, sent.translation.y),
                     (got.translation.z, sent.translation.z), (got.rotation.w, sent.rotation.w)):
            self.assertAlmostEqual(a, b, delta=1e-12)
        self.assertFalse(self.buffer.can_transform("base_link", "A6", stamp, rospy.Duration(0.1)))

        self.assertEqual(node_pid(NODE), pid, "fkine_5b restarted")
        self.assertEqual(self.bad, [], "non-finite transforms on /tf")
        with self.lock:
            logs = list(self.logs)
        self.assertEqual([l.msg for l in logs if l.level >= Log.ERROR], [])
        back = [l.msg for l in logs if l.level == Log.WARN and "back" in l.msg]
        bound = math.ceil(duration / warn_period) + 1
        sizes = [(stamps[i - 1] - stamps[i]).to_sec() for i in idx]
        print(f"[reliability_bag_loop] {len(idx)} jumps back in {duration:.1f} s "
              f"(sizes {[round(s, 2) for s in sizes]} s), {len(stamps)} frames, broadcasting "
              f"throughout; a tf2 listener on the bag clock missed the first {missed} frames "
              f"after the last jump, then answered; {len(back)} warnings about it (bound {bound}): "
              f"{back[:1]}",
              file=sys.stderr)
        self.assertGreaterEqual(len(back), 1, "the jump back was not logged")
        self.assertLessEqual(len(back), bound)
        self.assertTrue(all("listeners" in text for text in back), back)
        # after every jump the node went on (at least 20 more frames before the next jump or end)
        ends = idx[1:] + [len(stamps)]
        for i, end in zip(idx, ends):
            self.assertGreaterEqual(end - i, 20)


if __name__ == "__main__":
    rostest.rosrun(PKG, "reliability_bag_loop", BagLoopTest)
