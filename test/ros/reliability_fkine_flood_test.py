#!/usr/bin/python3
"""rostest: the fkine node under a 1 kHz flood of malformed joint states mixed with valid ones.

The test publishes `~messages` JointState messages (14,000 in the .test files) on joint_states at
`~rate` Hz (1,000), a fraction `~malformed_fraction` (0.75) of them malformed, at least
`~min_malformed` (10,000), drawn from a seeded mix:

  malformed: NaN / +inf / -inf arm positions; fewer positions than names; more positions than
             names; duplicate names; an arm joint missing; unknown joints only; empty messages;
             positions without names; the stamp of the previous valid message again (tf2
             listeners drop repeated stamps, so the node skips them);
  valid:     arm joints in order; shuffled and mixed with gripper joints holding NaN/inf (ignored
             by the node); huge angles (+-1e6 rad); zero stamps (the node stamps them with its
             clock); garbage velocity/effort; stamps that jump back by 1 s every 2,000 messages
             (a looping bag) and single stamps out of order; the largest stamp ROS 1 can send
             (2^32 - 1 s).

Negative stamps cannot be sent in ROS 1 (time is unsigned on the wire): publishing one raises
rospy.ROSSerializationException in the publisher, which test_2_negative_stamp_cannot_be_sent checks.

It subscribes to /tf and /rosout and checks, after a final valid sentinel message came back:

* the node process is the one that was there at the start (PID over XML-RPC);
* every valid message produced exactly one /tf message, in order, with the n transforms
  base_link -> A1..An stamped with the message's stamp (for a zero stamp: a time between sending
  and receiving), equal to an independent PyKDL chain of the model's DH table;
* every transform of every /tf message is finite with a unit quaternion;
* no error came from the node; each kind of skipped message (and the backwards jumps) was logged
  at least once and at most ceil(duration / warn_period) + 1 times.
"""
import math
import os
import sys
import threading
import time
import unittest
import xmlrpc.client
from collections import Counter

import numpy as np
import PyKDL
import rosgraph
import rospy
import rostest
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from cw1.models import MODELS
from cw1_ros import fkine as fk
from support import kdl_frame_to_array, transform_to_array, wait_until

PKG = "cw1"
GRIPPER = ("gripper_finger_joint_l", "gripper_finger_joint_r")
UNKNOWN = ("wheel_joint_fl", "wheel_joint_fr", "caster_joint")
TIME_MAX = (2 ** 32 - 1, 999_999_999)
SKIPPED = "joint_states message skipped ("

# expected warning kind of each malformed variant
MALFORMED = {
    "nan": fk.INVALID,
    "inf": fk.INVALID,
    "-inf": fk.INVALID,
    "fewer positions": fk.LENGTH,
    "more positions": fk.LENGTH,
    "duplicate names": fk.DUPLICATE,
    "missing arm joint": fk.MISSING,
    "unknown joints only": fk.MISSING,
    "empty": fk.EMPTY,
    "no names": fk.UNNAMED,
    "repeated stamp": fk.REPEATED,
}
VALID = ("in order", "shuffled with gripper junk", "huge angles", "zero stamp", "junk velocity",
         "out of order")


def kdl_frames(model, q):
    """base -> frame i (i = 1..n), (n, 4, 4), from PyKDL.Frame.DH of the model's table."""
    f = PyKDL.Frame(PyKDL.Rotation(*model.base[:3, :3].ravel().tolist()),
                    PyKDL.Vector(*model.base[:3, 3].tolist()))
    out = np.zeros((model.n, 4, 4))
    for i in range(model.n):
        theta = float(model.polarity[i]) * q[i] + float(model.offset[i]) + float(model.theta[i])
        f = f * PyKDL.Frame.DH(float(model.a[i]), float(model.alpha[i]), float(model.d[i]), theta)
        out[i] = kdl_frame_to_array(f)
    return out


def node_uri_and_pid(name):
    uri = rosgraph.Master(rospy.get_name()).lookupNode(name)
    code, _, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
    if code != 1:
        raise RuntimeError(f"getPid of {name} failed")
    return uri, pid


def rosnode_names(master):
    publishers, subscribers, services = master.getSystemState()
    return {node for _, nodes in publishers + subscribers + services for node in nodes}


def connected_to(sub, uri):
    return any(c.endpoint_id == uri for c in list(sub.impl.connections))


def cpu_seconds(pid):
    """User + system CPU time of a local process, from /proc/<pid>/stat."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def align(valid, received, live_after):
    """Pair the tf messages with the valid messages in order, skipping valid ones that have none.

    A tf message matches a valid message with the same stamp, or for a zero-stamp message a
    stamp the node took from its clock (later than `live_after`, which no planned stamp is,
    except the largest one).  Returns (pairs, numbers of the valid messages without a tf message).
    """
    pairs, lost = [], []
    j = 0
    for k, item in valid:
        msg, variant = item[0], item[1]
        if j < len(received):
            stamp = received[j][1].transforms[0].header.stamp if received[j][1].transforms else None
            if stamp is not None and (
                    stamp == msg.header.stamp if variant != "zero stamp"
                    else live_after < stamp < rospy.Time(*TIME_MAX)):
                pairs.append(((k, item), received[j]))
                j += 1
                continue
        lost.append(k)
    return pairs, lost


def ranges(numbers):
    out = []
    for v in numbers:
        if out and out[-1][1] == v - 1:
            out[-1][1] = v
        else:
            out.append([v, v])
    return [f"{a}-{b}" if a != b else str(a) for a, b in out]


class Plan:
    """The seeded message sequence and what each message must produce."""

    def __init__(self, model, count, seed, t0, malformed_fraction, largest_stamp=True):
        self.model = model
        self.rng = np.random.default_rng(seed)
        self.t0 = t0
        self.items = []             # (JointState, variant, q or None)
        names = list(model.joint_names)
        n = model.n
        last = None                 # stamp of the previous valid message (None: zero stamp)
        for i in range(count):
            stamp = self._stamp(i)
            if i == count // 2 and largest_stamp:
                variant = "largest stamp"
            elif self.rng.random() >= malformed_fraction:
                variant = VALID[self.rng.integers(len(VALID))]
            else:
                variant = list(MALFORMED)[self.rng.integers(len(MALFORMED))]
                if variant == "repeated stamp" and last is None:
                    variant = "in order"
            q = list(self.rng.uniform(-math.pi, math.pi, n))
            msg = JointState()
            msg.header.stamp = stamp
            msg.name = list(names)
            msg.position = list(q)
            if variant == "largest stamp":
                msg.header.stamp = rospy.Time(*TIME_MAX)
            elif variant == "shuffled with gripper junk":
                pairs = list(zip(names, q)) + [(GRIPPER[0], math.nan), (GRIPPER[1], -math.inf)]
                order = self.rng.permutation(len(pairs))
                msg.name = [pairs[k][0] for k in order]
                msg.position = [pairs[k][1] for k in order]
            elif variant == "huge angles":
                q = [float(v) for v in self.rng.choice([-1e6, 1e6], n) + self.rng.uniform(-1, 1, n)]
                msg.position = list(q)
            elif variant == "zero stamp":
                msg.header.stamp = rospy.Time(0, 0)
            elif variant == "junk velocity":
                msg.velocity = [math.nan] * 3
                msg.effort = [math.inf] * (n + 4)
            elif variant == "out of order":
                msg.header.stamp = stamp - rospy.Duration(0, 500_000_000)
            elif variant in ("nan", "inf", "-inf"):
                msg.position[self.rng.integers(n)] = float(variant)
                q = None
            elif variant == "fewer positions":
                msg.position = msg.position[:int(self.rng.integers(n))]
                q = None
            elif variant == "more positions":
                msg.position = msg.position + [0.0]
                q = None
            elif variant == "duplicate names":
                k = int(self.rng.integers(1, n))
                msg.name[k] = msg.name[k - 1]
                q = None
            elif variant == "missing arm joint":
                k = int(self.rng.integers(n))
                msg.name[k] = GRIPPER[0]
                q = None
            elif variant == "unknown joints only":
                msg.name = list(UNKNOWN) + list(GRIPPER)
                msg.position = msg.position[:len(msg.name)]
                q = None
            elif variant == "empty":
                msg.name, msg.position = [], []
                q = None
            elif variant == "no names":
                msg.name = []
                q = None
            elif variant == "repeated stamp":
                msg.header.stamp = last
                q = None
            if q is not None:
                last = None if variant == "zero stamp" else msg.header.stamp
            self.items.append((msg, variant, q))

    def _stamp(self, i):
        """1 ms apart, jumping back 1 s every 2,000 messages like a looping 2 s bag."""
        return self.t0 + rospy.Duration(0, (i % 2000) * 1_000_000)

    def valid(self):
        return [(k, item) for k, item in enumerate(self.items) if item[2] is not None]


class FloodTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("reliability_fkine_flood_test")
        cls.model = MODELS[rospy.get_param("~model")]
        cls.node = rospy.get_param("~node")
        cls.lock = threading.Lock()
        cls.tf = []          # (receive time, TFMessage)
        cls.logs = []        # rosgraph_msgs/Log from the node
        cls.tf_sub = rospy.Subscriber("/tf", TFMessage, cls.on_tf, queue_size=None, buff_size=2 ** 24)
        cls.log_sub = rospy.Subscriber("/rosout", Log, cls.on_log, queue_size=None, buff_size=2 ** 24)
        cls.pub = rospy.Publisher("joint_states", JointState, queue_size=100_000, tcp_nodelay=True)

    @classmethod
    def on_tf(cls, msg):
        now = rospy.Time.now()
        with cls.lock:
            cls.tf.append((now, msg))

    @classmethod
    def on_log(cls, msg):
        if msg.name == cls.node:
            with cls.lock:
                cls.logs.append(msg)

    def test_2_negative_stamp_cannot_be_sent(self):
        """ROS 1 time is unsigned on the wire: rospy refuses to publish a negative stamp.

        A publisher of its own (another topic): after a failed publish rospy leaves the
        partial message in the publisher's buffer, and the next message on that topic reaches
        the subscribers corrupted (they drop the connection).
        """
        pub = rospy.Publisher("joint_states_unsendable", JointState, queue_size=1)
        # rospy serialises only when someone listens
        sub = rospy.Subscriber("joint_states_unsendable", JointState, lambda m: None)
        wait_until(lambda: pub.get_num_connections() >= 1, 30, "a subscriber")
        msg = JointState(name=list(self.model.joint_names), position=[0.0] * self.model.n)
        msg.header.stamp.secs = -1
        # what matters is that rospy refuses it; the wording is struct's and differs between
        # Python releases ("argument out of range", "'I' format requires 0 <= number <= ...")
        with self.assertRaises(rospy.ROSSerializationException):
            pub.publish(msg)
        sub.unregister()

    def test_1_flood(self):
        model = self.model
        count = rospy.get_param("~messages")
        rate = float(rospy.get_param("~rate"))
        warn_period = float(rospy.get_param(f"{self.node}/warn_period", 5.0))
        master = rosgraph.Master(rospy.get_name())
        wait_until(lambda: self.node in rosnode_names(master), 60, f"{self.node} to register")
        uri, pid = node_uri_and_pid(self.node)
        cpu_before = cpu_seconds(pid)
        wait_until(lambda: self.pub.get_num_connections() >= 1, 30, "the node to subscribe")
        wait_until(lambda: connected_to(self.tf_sub, uri), 30, "the node's /tf connection")
        wait_until(lambda: connected_to(self.log_sub, uri), 30, "the node's /rosout connection")

        plan = Plan(model, count, rospy.get_param("~seed"), rospy.Time.now() - rospy.Duration(3600),
                    rospy.get_param("~malformed_fraction"))
        n_malformed = sum(1 for _, _, q in plan.items if q is None)
        self.assertGreaterEqual(n_malformed, rospy.get_param("~min_malformed"))
        with self.lock:
            del self.tf[:]
        sent_at = []
        start = time.perf_counter()
        wall_start = rospy.Time.now()
        for k, (msg, _, _) in enumerate(plan.items):
            target = start + k / rate
            delay = target - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            sent_at.append(rospy.Time.now())
            self.pub.publish(msg)
        send_seconds = time.perf_counter() - start
        # sentinel: a valid message with a stamp nothing else has
        sentinel = JointState(name=list(model.joint_names), position=[0.1] * model.n)
        sentinel.header.stamp = rospy.Time(1, 234)
        self.pub.publish(sentinel)
        wait_until(lambda: any(m.transforms and m.transforms[0].header.stamp == sentinel.header.stamp
                                  for _, m in list(self.tf[-50:])), 60, "the sentinel's frames")
        duration = (rospy.Time.now() - wall_start).to_sec()
        self.assertEqual(node_uri_and_pid(self.node)[1], pid, f"{self.node} restarted")

        with self.lock:
            received = list(self.tf)
            logs = list(self.logs)

        # 1. nothing non-finite, ever
        n_transforms = 0
        for _, m in received:
            for t in m.transforms:
                p, r = t.transform.translation, t.transform.rotation
                values = (p.x, p.y, p.z, r.x, r.y, r.z, r.w)
                self.assertTrue(all(math.isfinite(v) for v in values), f"non-finite on /tf: {t}")
                self.assertAlmostEqual(math.hypot(r.x, r.y, r.z, r.w), 1.0, delta=1e-12)
                n_transforms += 1

        # 2. exactly one tf message per valid message, in order, with the right frames
        valid = plan.valid()
        frames = [f"A{i + 1}" for i in range(model.n)]
        matched, lost = align(valid, received[:-1], wall_start - rospy.Duration(1))
        node_cpu = cpu_seconds(pid) - cpu_before
        print(f"[reliability_fkine_flood] node CPU {node_cpu:.1f} s for {count} messages "
              f"({1e6 * node_cpu / count:.0f} us per message); load average {os.getloadavg()}",
              file=sys.stderr)
        self.assertEqual(lost, [], f"{len(lost)} of {len(valid)} valid messages got no frames "
                                   f"(message numbers, as ranges: {ranges(lost)[:20]})")
        self.assertEqual(len(received), len(valid) + 1, "tf messages that match no valid message")
        for (k, (msg, variant, q)), (recv, m) in matched:
            self.assertEqual([t.child_frame_id for t in m.transforms], frames)
            self.assertTrue(all(t.header.frame_id == "base_link" for t in m.transforms))
            stamp = m.transforms[0].header.stamp
            self.assertTrue(all(t.header.stamp == stamp for t in m.transforms))
            if variant == "zero stamp":
                self.assertTrue(sent_at[k] <= stamp <= recv, f"message {k}: zero stamp -> {stamp}")
            else:
                self.assertEqual(stamp, msg.header.stamp, f"message {k} ({variant})")
            expected = kdl_frames(model, q)
            tol = 1e-9 if variant == "huge angles" else 1e-12
            for i, t in enumerate(m.transforms):
                np.testing.assert_allclose(transform_to_array(t.transform), expected[i], rtol=0, atol=tol,
                                           err_msg=f"message {k} ({variant}) frame A{i + 1}")

        # 3. logging: no errors, every kind reported, throttled
        self.assertEqual([l.msg for l in logs if l.level >= Log.ERROR], [], "the node logged errors")
        warnings = [l.msg for l in logs if l.level == Log.WARN]
        by_kind = Counter()
        for text in warnings:
            if text.startswith(SKIPPED):
                by_kind[text[len(SKIPPED):text.index(")")]] += 1
            elif text.startswith("joint_states stamp") and " back " in text:
                by_kind["backwards"] += 1
            else:
                by_kind["other: " + text] += 1
        sent_kinds = Counter(MALFORMED[v] for _, v, q in plan.items if q is None)
        bound = math.ceil(duration / warn_period) + 1
        variants = Counter(v for _, v, _ in plan.items)
        print(f"[reliability_fkine_flood] model {rospy.get_param('~model')}: {count} messages in "
              f"{send_seconds:.1f} s ({count / send_seconds:.0f}/s), {len(valid)} valid -> "
              f"{len(received) - 1} tf messages ({n_transforms} transforms, all finite), "
              f"{count - len(valid)} malformed; warnings by kind {dict(by_kind)} "
              f"(bound {bound} each over {duration:.1f} s); variants {dict(variants)}",
              file=sys.stderr)
        self.assertEqual(set(by_kind), set(sent_kinds) | {"backwards"})
        for kind, n in by_kind.items():
            self.assertLessEqual(n, bound, f"{kind}: {n} warnings in {duration:.1f} s")


if __name__ == "__main__":
    rostest.rosrun(PKG, "reliability_fkine_flood", FloodTest)
