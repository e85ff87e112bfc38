#!/usr/bin/python3
"""rostest: the fkine node started before the ROS master and before any joint state.

The test does not use the rostest master.  It picks a free port, starts fkine_5b (the devel-space
program, as roslaunch would) with ROS_MASTER_URI pointing at that port, waits until the node says
it cannot reach the master yet and checks that it is still running, then starts a master
(rosmaster --core) on the port and joins it itself.  The node must register, subscribe and
publish nothing until the first joint state; then every joint state sent must come back as the
right frames (an independent PyKDL chain of the 5b DH table).  The seconds from the master's
start to the node's registration are printed.
"""
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import unittest

import numpy as np
import PyKDL
import roslib.packages
import rosgraph
import rospy
import rostest
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from cw1.models import MODELS
from support import child_env, wait_until

PKG = "cw1"
NODE = "/fkine_5b"
WAITING = "Unable to register with master node"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def kdl_frames(model, q):
    f = PyKDL.Frame()
    out = []
    for i in range(model.n):
        theta = float(model.polarity[i]) * q[i] + float(model.offset[i]) + float(model.theta[i])
        f = f * PyKDL.Frame.DH(float(model.a[i]), float(model.alpha[i]), float(model.d[i]), theta)
        out.append(([f.p[k] for k in range(3)], f.M.GetQuaternion()))
    return out


class Output(threading.Thread):
    """Collects a child process's output lines."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream = stream
        self.lines = []

    def run(self):
        for line in self.stream:
            self.lines.append(line)


class MasterLateTest(unittest.TestCase):
    def setUp(self):
        self.procs = []

    def tearDown(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()

    def start(self, argv, env):
        p = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True, encoding="utf-8", errors="replace", start_new_session=True)
        self.procs.append(p)
        out = Output(p.stdout)
        out.start()
        return p, out

    def test_node_before_master(self):
        model = MODELS["5b"]
        port = free_port()
        uri = f"http://127.0.0.1:{port}"
        # the node's output is read through a pipe: child_env makes it unbuffered and keeps the
        # caller's logging settings from hiding the line
        env = child_env(ROS_MASTER_URI=uri)
        program = roslib.packages.find_node(PKG, "cw1q5b_node.py")[0]

        # 1. the node first: it must wait for the master, not exit
        node, node_out = self.start([program, "__name:=fkine_5b"], env)
        wait_until(lambda: any(WAITING in line for line in node_out.lines) or node.poll() is not None,
                      60, "the node to report that the master is missing")
        self.assertIsNone(node.poll(), "".join(node_out.lines))

        # 2. the master, then this test joins it
        t_master = time.monotonic()
        master_proc, master_out = self.start(["rosmaster", "--core", "-p", str(port)], env)
        for key in ("ROS_HOSTNAME", "ROS_IPV6"):        # this test's own node: as the child
            os.environ.pop(key, None)
        os.environ.update(ROS_MASTER_URI=uri, ROS_IP="127.0.0.1")
        master = rosgraph.Master("/reliability_master_late_test", master_uri=uri)

        def registered():
            try:
                master.lookupNode(NODE)
                return True
            except (rosgraph.MasterError, OSError):
                return False
        wait_until(registered, 60, "the node to register with the late master")
        t_registered = time.monotonic()
        rospy.init_node("reliability_master_late_test", disable_signals=True)

        received = []
        lock = threading.Lock()

        def on_tf(msg):
            with lock:
                received.append(msg)
        tf_sub = rospy.Subscriber("/tf", TFMessage, on_tf, queue_size=None)
        pub = rospy.Publisher("/joint_states", JointState, queue_size=100)
        wait_until(lambda: pub.get_num_connections() >= 1, 60, "the node to subscribe")
        node_uri = master.lookupNode(NODE)
        wait_until(lambda: any(c.endpoint_id == node_uri for c in list(tf_sub.impl.connections)),
                      60, "the node's /tf connection")
        # 3. no joint state yet: nothing broadcast
        self.assertEqual(received, [])

        rng = np.random.default_rng(20241112)
        sent = []
        for k in range(20):
            q = list(rng.uniform(-math.pi, math.pi, model.n))
            msg = JointState(name=list(model.joint_names), position=q)
            msg.header.stamp = rospy.Time(1_700_000_000 + k, 0)
            sent.append(msg)
            pub.publish(msg)
        wait_until(lambda: len(received) >= len(sent), 30, "the frames of 20 joint states")
        with lock:
            got = list(received)
        self.assertEqual(len(got), len(sent))
        for msg, tf in zip(sent, got):
            expected = kdl_frames(model, msg.position)
            self.assertEqual([t.child_frame_id for t in tf.transforms], [f"A{i}" for i in range(1, 6)])
            for t, (p, quat) in zip(tf.transforms, expected):
                self.assertEqual(t.header.stamp, msg.header.stamp)
                self.assertEqual(t.header.frame_id, "base_link")
                tr, r = t.transform.translation, t.transform.rotation
                np.testing.assert_allclose([tr.x, tr.y, tr.z], p, rtol=0, atol=1e-12)
                q = np.array([r.x, r.y, r.z, r.w])
                quat = np.array(quat)
                if q @ quat < 0:            # q and -q are the same rotation
                    quat = -quat
                np.testing.assert_allclose(q, quat, rtol=0, atol=1e-12)
        self.assertIsNone(node.poll())
        print(f"[reliability_master_late] node waited for the master; registered "
              f"{t_registered - t_master:.2f} s after the master started; {len(got)} of "
              f"{len(sent)} joint states -> correct frames", file=sys.stderr)
        rospy.signal_shutdown("test done")


if __name__ == "__main__":
    rostest.rosrun(PKG, "reliability_master_late", MasterLateTest)
