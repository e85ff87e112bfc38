#!/usr/bin/python3
"""rostest: the launch files as shipped under hostile joint states: nothing non-finite on /tf or /tf_static.

The .test file starts only this test.  The test starts an Xvfb of its own (a free display; the
caller's DISPLAY is not used; the gui mode draws its slider window there) and
``roslaunch cw1 <~launch> <~launch_args>`` against rostest's master (bag, live or gui mode,
rviz:=false), waits until every node the launch file starts has registered, and subscribes to
/tf, /tf_static, /rosout and the joint-state topics (~fkine_topic, what the fkine node reads;
~robot_topic, the URDF readings robot_state_publisher draws through joint_state_guard).  Then
it publishes on ~inject_topic the seeded mix of malformed and valid messages of
reliability_fkine_flood_test.Plan (NaN / inf positions, length mismatches, duplicates, missing
joints, empty, unnamed, repeated stamps; valid ones in order, shuffled with NaN gripper junk,
huge angles, zero stamps, junk velocities, out of order), ~messages of them at ~rate Hz, among
what the launch file's own source publishes meanwhile (the bag, the sliders), and finally a
valid sentinel with the newest stamp.  It checks:

* every transform from every publisher on /tf and /tf_static is finite, with a unit quaternion;
* every transform robot_state_publisher sent equals the URDF's (origin, then the joint's motion
  about its axis; an independent PyKDL evaluation of robot_description) for the position of
  that joint in a joint state of the same stamp on ~robot_topic;
* every A1..An message of the fkine node equals an independent PyKDL DH chain of its model for
  the arm positions of a joint state of the same stamp on ~fkine_topic (zero stamps, which the
  node stamps with its clock, excepted); every valid injected message with its own stamp got
  its frames (for ~inject_topic != ~fkine_topic: the 5b readings converter in between);
* the sentinel gives A1..An and the arm_link_* frames; 5d: A5 = arm_link_ee within 1e-6 m
  (composed from the broadcast transforms); a frame nobody broadcasts (A6) does not exist;
* no node the launch file started restarted or logged an error; the guard warned about the
  messages it did not pass on (or passed on without some joints).

Private parameters: ~launch, ~launch_args (str), ~model ("5b"/"5d"), ~fkine_node,
~fkine_topic, ~robot_topic, ~inject_topic, ~messages, ~rate, ~malformed_fraction, ~seed,
~startup_timeout (s, 60).
"""
import math
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import unittest
import xml.etree.ElementTree as ET
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import PyKDL
import rosgraph
import rospy
import rostest
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from cw1.models import MODELS
from reliability_fkine_flood_test import Plan, kdl_frames
from support import (display_env, kdl_frame_to_array, node_pid, start_xvfb, stop, stop_roslaunch,
                     transform_to_array, wait_until)

PKG = "cw1"
BASE = "base_link"
EE = "arm_link_ee"
GUARD = "/joint_state_guard"
RSP = "/robot_state_publisher"


def urdf_joints(xml):
    """{child link: (joint name, type, origin PyKDL.Frame, axis (3,))} of the moving and fixed joints."""
    joints = {}
    for j in ET.fromstring(xml).iter("joint"):
        origin = j.find("origin")
        xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
        rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
        axis = j.find("axis")
        axis = [float(v) for v in (axis.get("xyz") if axis is not None else "1 0 0").split()]
        frame = PyKDL.Frame(PyKDL.Rotation.RPY(*rpy), PyKDL.Vector(*xyz))
        joints[j.find("child").get("link")] = (j.get("name"), j.get("type"), frame,
                                                j.find("parent").get("link"), axis)
    return joints


def urdf_transform(entry, q):
    """4x4 parent -> child of a URDF joint at position q (fixed joints: q ignored)."""
    _, jtype, frame, _, axis = entry
    if jtype in ("revolute", "continuous"):
        motion = PyKDL.Frame(PyKDL.Rotation.Rot(PyKDL.Vector(*axis), q))
    elif jtype == "prismatic":
        motion = PyKDL.Frame(PyKDL.Vector(*(a * q for a in axis)))
    else:
        motion = PyKDL.Frame()
    return kdl_frame_to_array(frame * motion)


def finite_unit(t):
    p, r = t.transform.translation, t.transform.rotation
    values = (p.x, p.y, p.z, r.x, r.y, r.z, r.w)
    return all(math.isfinite(v) for v in values) and abs(math.hypot(r.x, r.y, r.z, r.w) - 1) < 1e-9


class LaunchTfTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("reliability_launch_tf_test")
        g = rospy.get_param
        cls.launch, cls.args = g("~launch"), g("~launch_args").split()
        cls.model = MODELS[g("~model")]
        cls.fkine_node = g("~fkine_node")
        cls.fkine_topic, cls.robot_topic = g("~fkine_topic"), g("~robot_topic")
        cls.inject_topic = g("~inject_topic")
        cls.startup_timeout = float(g("~startup_timeout", 60.0))
        cls.lock = threading.Lock()
        cls.tf = []                          # (callerid, TransformStamped, static?)
        cls.inputs = {cls.fkine_topic: defaultdict(list), cls.robot_topic: defaultdict(list)}
        cls.logs = []
        cls.n_inputs = 0
        cls.subs = [
            rospy.Subscriber("/tf", TFMessage, cls._on_tf, callback_args=False, queue_size=None,
                             buff_size=2 ** 24),
            rospy.Subscriber("/tf_static", TFMessage, cls._on_tf, callback_args=True,
                             queue_size=None, buff_size=2 ** 24),
            rospy.Subscriber("/rosout", Log, cls._on_log, queue_size=None, buff_size=2 ** 24)]
        for topic in set(cls.inputs):
            cls.subs.append(rospy.Subscriber(topic, JointState, cls._on_input, callback_args=topic,
                                             queue_size=None, buff_size=2 ** 24))
        cls.pub = rospy.Publisher(cls.inject_topic, JointState, queue_size=100_000, tcp_nodelay=True)
        cls.tmp = tempfile.mkdtemp(prefix="cw1_launch_tf_")
        cls.xlog = open(Path(cls.tmp) / "xvfb.log", "wb")
        cls.xvfb, display = start_xvfb(cls.xlog)
        # the caller's display, namespace, log format and Qt settings are not the test's
        env = display_env(display, cls.tmp)
        cls.log_path = Path(cls.tmp) / "roslaunch.log"
        cls.log = open(cls.log_path, "wb")
        cls.nodes = subprocess.run([shutil.which("roslaunch"), "--nodes", PKG, cls.launch, *cls.args],
                                   env=env, capture_output=True, text=True, timeout=60,
                                   check=True).stdout.split()
        cls.roslaunch = subprocess.Popen([shutil.which("roslaunch"), PKG, cls.launch, *cls.args],
                                         env=env, stdout=cls.log, stderr=subprocess.STDOUT,
                                         cwd=cls.tmp, start_new_session=True)

    @classmethod
    def tearDownClass(cls):
        for sub in cls.subs:
            sub.unregister()
        stop_roslaunch(cls.roslaunch)
        stop(cls.xvfb)
        cls.log.close()
        cls.xlog.close()
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def _on_tf(cls, msg, static):
        caller = msg._connection_header.get("callerid")
        now = time.monotonic()
        with cls.lock:
            cls.tf.extend((caller, t, static, now) for t in msg.transforms)

    @classmethod
    def _on_input(cls, msg, topic):
        q = dict(zip(msg.name, msg.position)) if len(msg.name) == len(msg.position) else {}
        with cls.lock:
            cls.inputs[topic][msg.header.stamp.to_nsec()].append(q)
            cls.n_inputs += 1

    @classmethod
    def _on_log(cls, msg):
        with cls.lock:
            cls.logs.append(msg)

    def test_hostile_joint_states_through_the_launch_file(self):
        model, n = self.model, self.model.n
        frames = [f"A{i + 1}" for i in range(n)]
        started = [name for name in self.nodes if name not in ("/rviz",)]
        self.assertIn(GUARD, started)
        master = rosgraph.Master(rospy.get_name())

        def registered():
            self.assertIsNone(self.roslaunch.poll(), self.log_path.read_text(errors="replace")[-3000:])
            return all(node_pid(name) is not None for name in started)

        wait_until(registered, self.startup_timeout, f"the nodes {started}")
        pids = {name: node_pid(name) for name in started}
        wait_until(lambda: self.pub.get_num_connections() >= 1, 30, "a subscriber of the injected topic")

        def tf_publishers():
            publishers, _, _ = master.getSystemState()
            return {node for t, p in publishers if t == "/tf" for node in p}

        # A node registers with the master before it advertises /tf (the fkine node reads its
        # parameters first): wait for both publishers rather than look once.
        wait_until(lambda: {RSP, self.fkine_node} <= tf_publishers(), 30,
                   f"{RSP} and {self.fkine_node} advertising /tf")

        def connected(sub, topic):
            pubs = {p for t, ps in master.getSystemState()[0] if t == topic for p in ps}
            return all(master.lookupNode(p) in {c.endpoint_id for c in list(sub.impl.connections)}
                       for p in pubs)

        wait_until(lambda: all(connected(sub, sub.resolved_name) for sub in self.subs), 30,
                   "connections to every publisher of /tf, /tf_static and the joint states")
        # from now on every reading the nodes get reaches this test too; frames received later
        # are checked (after two more readings of the launch file's own source, if it has one)
        if {"/bag_player", "/joint_sliders"} & set(started):
            n0 = self.n_inputs
            wait_until(lambda: self.n_inputs >= n0 + 2, 30, "readings from the bag or the sliders")
        check_from = time.monotonic()
        urdf = urdf_joints(rospy.get_param("/robot_description"))

        count = int(rospy.get_param("~messages"))
        rate = float(rospy.get_param("~rate"))
        t0 = rospy.Time.now() + rospy.Duration(0.5)
        plan = Plan(model, count, rospy.get_param("~seed"), t0, rospy.get_param("~malformed_fraction"),
                    largest_stamp=False)
        start = time.perf_counter()
        for k, (msg, _, _) in enumerate(plan.items):
            delay = start + k / rate - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            self.pub.publish(msg)
        newest = max(m.header.stamp for m, _, _ in plan.items)
        sentinel = JointState(name=list(model.joint_names) + ["gripper_finger_joint_l"],
                              position=[0.3, 0.4, -0.5, 0.6, 0.7, 0.004])
        if self.inject_topic == self.robot_topic and self.fkine_topic != self.robot_topic:
            sentinel.position[:n] = [2.0, 1.0, -1.5, 2.0, 2.5]          # URDF readings, 5b
        sentinel.header.stamp = max(newest, rospy.Time.now()) + rospy.Duration(1.0)
        s_ns = sentinel.header.stamp.to_nsec()

        def at_sentinel():
            with self.lock:
                have = {t.child_frame_id for _, t, _, _ in self.tf if t.header.stamp.to_nsec() == s_ns}
            return set(frames) | {"arm_link_5"} <= have

        deadline = time.monotonic() + 30
        while not at_sentinel():
            self.assertLess(time.monotonic(), deadline, "no frames for the sentinel")
            self.pub.publish(sentinel)
            time.sleep(0.2)
        self.assertEqual({name: node_pid(name) for name in started}, pids, "a node restarted")
        with self.lock:
            received = [(c, t, st) for c, t, st, at in self.tf if at >= check_from]
            inputs = {topic: {k: list(v) for k, v in d.items()} for topic, d in self.inputs.items()}
            logs = list(self.logs)

        # 1. nothing non-finite from anyone
        with self.lock:
            everything = list(self.tf)
        bad = [(caller, static, t.child_frame_id) for caller, t, static, _ in everything
               if not finite_unit(t)]
        self.assertEqual(bad, [], "non-finite transforms (publisher, static, child)")
        callers = Counter(caller for caller, _, _ in received)
        self.assertIn(RSP, callers)
        self.assertIn(self.fkine_node, callers)

        # 2. robot_state_publisher's frames are the URDF's at a reading of the same stamp
        robot_in = inputs[self.robot_topic]
        n_rsp = 0
        for caller, t, static in received:
            if caller != RSP or static:
                continue
            entry = urdf[t.child_frame_id]
            name = entry[0]
            got = transform_to_array(t.transform)
            qs = [q[name] for q in robot_in.get(t.header.stamp.to_nsec(), [])
                  if name in q and math.isfinite(q[name])]
            self.assertTrue(qs, f"{t.child_frame_id} at {t.header.stamp.to_nsec()}: no reading")
            err = min(np.abs(got - urdf_transform(entry, q)).max() for q in qs)
            self.assertLess(err, 1e-9, f"{t.child_frame_id} at {t.header.stamp.to_nsec()}")
            n_rsp += 1

        # 3. the fkine node's frames are its model's at a reading of the same stamp
        fkine_in = inputs[self.fkine_topic]
        by_stamp = defaultdict(dict)
        for caller, t, _ in received:
            if caller == self.fkine_node:
                by_stamp[t.header.stamp.to_nsec()][t.child_frame_id] = t

        def arm(readings):
            return [[q[j] for j in model.joint_names] for q in readings
                    if all(j in q and math.isfinite(q[j]) for j in model.joint_names)]

        zero_stamped = arm(fkine_in.get(0, []))   # the node stamps these with its clock
        restamped = 0
        for stamp, ts in by_stamp.items():
            self.assertEqual(sorted(ts), frames)
            got = np.array([transform_to_array(ts[f].transform) for f in frames])
            readings = arm(fkine_in.get(stamp, []))
            err = min((np.abs(got - kdl_frames(model, q)).max() for q in readings), default=1.0)
            if err >= 1e-9:
                err = min((np.abs(got - kdl_frames(model, q)).max() for q in zero_stamped),
                          default=1.0)
                restamped += 1
            self.assertLess(err, 1e-9, f"A1..A{n} at {stamp}: no reading of that stamp or zero")
        self.assertLessEqual(restamped, len(zero_stamped))
        # every valid injected message with a stamp of its own got frames
        if self.inject_topic == self.fkine_topic:
            wanted = {m.header.stamp.to_nsec() for m, v, q in plan.items
                      if q is not None and v != "zero stamp"}
        else:                          # through the 5b converter: the URDF readings it converts
            wanted = {m.header.stamp.to_nsec() for m, v, _ in plan.items
                      if v != "zero stamp" and len(m.name) == len(m.position) == len(set(m.name))
                      and all(j in m.name for j in model.joint_names)
                      and all(math.isfinite(dict(zip(m.name, m.position))[j]) for j in model.joint_names)}
        missing = sorted(wanted - set(by_stamp))
        self.assertEqual(missing[:10], [], f"{len(missing)} of {len(wanted)} valid messages got no frames")

        # 4. the sentinel: A5 vs arm_link_ee (5d), composed from the broadcast transforms
        tree = {}
        for caller, t, static, _ in everything:
            if (static or t.header.stamp.to_nsec() == s_ns) and caller != self.fkine_node:
                tree[t.child_frame_id] = (t.header.frame_id, transform_to_array(t.transform))
        T, link = np.eye(4), EE
        while link != BASE:
            parent, M = tree[link]
            T, link = M @ T, parent
        a5 = next(t for caller, t, _ in received if caller == self.fkine_node
                  and t.header.stamp.to_nsec() == s_ns and t.child_frame_id == frames[-1])
        A5 = transform_to_array(a5.transform)
        np.testing.assert_allclose(A5[:3, :3], T[:3, :3], atol=1e-6)
        if self.inject_topic == self.fkine_topic and model is MODELS["5d"]:
            self.assertLess(np.linalg.norm(A5[:3, 3] - T[:3, 3]), 1e-6)
        self.assertNotIn("A6", {t.child_frame_id for _, t, _ in received})

        # 5. logs: no errors from the launched nodes; the guard warned
        mine = set(started)
        errors = [(l.name, l.msg) for l in logs if l.name in mine and l.level >= Log.ERROR]
        self.assertEqual(errors, [], "errors logged")
        guard_warnings = [l.msg for l in logs if l.name == GUARD and l.level == Log.WARN]
        self.assertTrue(any("not passed on" in w for w in guard_warnings), guard_warnings)
        self.assertTrue(any("without some joints" in w for w in guard_warnings), guard_warnings)
        print(f"[reliability_launch_tf] {self.launch} {' '.join(self.args)}: {count} messages at "
              f"{rate:g} Hz; transforms by publisher {dict(callers)} (all finite); "
              f"{n_rsp} robot_state_publisher transforms and {len(by_stamp)} fkine messages "
              f"checked; {len(wanted)} valid injected stamps all with frames; guard warnings "
              f"{len(guard_warnings)}", file=sys.stderr)


if __name__ == "__main__":
    rostest.rosrun(PKG, "reliability_launch_tf", LaunchTfTest)
