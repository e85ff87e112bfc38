#!/usr/bin/python3
"""launch/cw1q5d.launch and cw1q5b.launch with gui:=true, headless (launch_5d_sliders.test, launch_5b_sliders.test).

The .test file starts only this test (and rostest's master).  The test starts its own Xvfb (a
free display number, chosen by Xvfb; the caller's DISPLAY is not used), then
``roslaunch cw1 <~launch> gui:=true rviz:=false`` on that display against rostest's master, and
checks:

* what ``gui:=true`` alone selects (roslaunch --nodes): the slider window and rviz, no bag
  player; while running: no /use_sim_time, no /clock, no /bag_player; ROS time is the wall clock;
* the slider window exists: ``xdotool search --onlyvisible --class joint_state_publisher_gui``
  finds a window on the display, titled "Node: /joint_sliders - Joint State Publisher", that
  belongs to the joint_sliders node (its _NET_WM_PID is the node's PID);
* the sliders publish URDF readings on ~robot_topic (/joint_states for 5d, /youbot/joint_states
  for 5b): every moving joint of the youBot xacro, the arm at launch/sliders.yaml's start pose
  (within one slider step, 1/10000 of the joint range), no arm joint at a limit;
* at ~stamps of those messages: A1..A5 (the fkine node) and arm_link_5 (robot_state_publisher)
  were broadcast on /tf with exactly that stamp, a tf2 buffer has A1..A5 and arm_link_ee there,
  and A5 agrees with arm_link_ee: position within
  ~ee_position_tolerance [m], rotation matrix within ~ee_rotation_tolerance (5d: the same frame,
  1e-6; 5b: the same orientation, origins as far apart as the two arms' link lengths);
* 5b (~fkine_topic differs from ~robot_topic): every converted message on /joint_states has the
  stamp of a slider message and the readings cw1.models.readings_5b gives for it (1e-12 rad),
  the arm joints only;
* A6 (a frame nobody broadcasts) does not exist.

Private parameters: ~launch (file name in the package's launch/), ~robot_topic, ~fkine_topic,
~ee_position_tolerance, ~ee_rotation_tolerance, ~stamps (int, 5), ~startup_timeout (s, 60).
"""
import shutil
import subprocess
import tempfile
import threading
import time
import unittest
from pathlib import Path

import numpy as np
import rosgraph
import rospy
import rostest
import tf2_ros
import yaml
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from cw1.models import JOINT_NAMES, YOUBOT_5D, readings_5b
from support import display_env, node_pid, pose, start_xvfb, stop, stop_roslaunch

PKG = "cw1"
BASE = "base_link"
FRAMES = ("A1", "A2", "A3", "A4", "A5")
EE = "arm_link_ee"
RSP_LAST_MOVING = "arm_link_5"      # robot_state_publisher's last joint-driven frame
WINDOW_CLASS = "joint_state_publisher_gui"   # WM_CLASS of its window
WINDOW = "Joint State Publisher"        # its application display name, in the window title
SLIDER_STEPS = 10000                    # joint_state_publisher_gui's slider RANGE
MOVING = JOINT_NAMES + ("gripper_finger_joint_l", "gripper_finger_joint_r")
FINGER_RANGE = (0.0, 0.0115)
SLIDERS_YAML = Path(__file__).resolve().parents[2] / "launch" / "sliders.yaml"


class LaunchSlidersTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("launch_sliders_test")
        cls.launch = rospy.get_param("~launch")
        cls.robot_topic = rospy.get_param("~robot_topic")
        cls.fkine_topic = rospy.get_param("~fkine_topic")
        cls.pos_tol = float(rospy.get_param("~ee_position_tolerance"))
        cls.rot_tol = float(rospy.get_param("~ee_rotation_tolerance"))
        cls.n_stamps = int(rospy.get_param("~stamps", 5))
        cls.startup_timeout = float(rospy.get_param("~startup_timeout", 60.0))
        cls.tmp = tempfile.mkdtemp(prefix="cw1_sliders_")
        cls.xvfb = cls.roslaunch = None
        cls.lock = threading.Lock()
        cls.robot_msgs = []         # (receipt time, JointState) from the sliders
        cls.fkine_msgs = []         # 5b: the converted messages
        cls.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        cls.tf_stamps = {f: set() for f in FRAMES + (RSP_LAST_MOVING,)}   # child -> stamps [ns]
        cls.subs = [rospy.Subscriber(cls.robot_topic, JointState, cls._on_robot, queue_size=100),
                    rospy.Subscriber("/tf", TFMessage, cls._on_tf, queue_size=100)]
        if cls.fkine_topic != cls.robot_topic:
            cls.subs.append(rospy.Subscriber(cls.fkine_topic, JointState, cls._on_fkine,
                                             queue_size=100))
        cls.xlog = open(Path(cls.tmp) / "xvfb.log", "wb")
        cls.xvfb, cls.display = start_xvfb(cls.xlog)
        # the caller's display, namespace, log format and Qt settings are not the test's
        cls.env = display_env(cls.display, cls.tmp)
        cls.log_path = Path(cls.tmp) / "roslaunch.log"
        cls.log = open(cls.log_path, "wb")
        cls.roslaunch = subprocess.Popen(
            [shutil.which("roslaunch"), PKG, cls.launch, "gui:=true", "rviz:=false"],
            env=cls.env, stdout=cls.log, stderr=subprocess.STDOUT, cwd=cls.tmp,
            start_new_session=True)

    @classmethod
    def tearDownClass(cls):
        for sub in cls.subs:
            sub.unregister()
        cls.listener.unregister()
        stop_roslaunch(cls.roslaunch)
        stop(cls.xvfb)
        cls.log.close()
        cls.xlog.close()
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def _on_robot(cls, msg):
        with cls.lock:
            cls.robot_msgs.append((time.monotonic(), msg))

    @classmethod
    def _on_tf(cls, msg):
        with cls.lock:
            for t in msg.transforms:
                if t.child_frame_id in cls.tf_stamps:
                    cls.tf_stamps[t.child_frame_id].add(t.header.stamp.to_nsec())

    @classmethod
    def _on_fkine(cls, msg):
        if msg._connection_header.get("callerid") == "/readings_5b":
            with cls.lock:
                cls.fkine_msgs.append(msg)

    def log_tail(self):
        return self.log_path.read_text(errors="replace")[-3000:]

    def wait(self, condition, what, timeout=None):
        deadline = time.monotonic() + (timeout or self.startup_timeout)
        while not condition():
            self.assertIsNone(self.roslaunch.poll(), f"roslaunch ended while waiting for {what}:\n"
                                                     f"{self.log_tail()}")
            self.assertLess(time.monotonic(), deadline, f"timed out waiting for {what}:\n"
                                                         f"{self.log_tail()}")
            time.sleep(0.05)

    def xdotool(self, *args):
        return subprocess.run(["xdotool", *args], env=self.env, capture_output=True, text=True,
                              timeout=10)

    def slider_messages(self):
        with self.lock:
            return [m for _, m in self.robot_msgs
                    if m._connection_header.get("callerid") == "/joint_sliders"]

    def test_1_gui_alone_selects_sliders_and_rviz(self):
        out = subprocess.run([shutil.which("roslaunch"), "--nodes", PKG, self.launch, "gui:=true"],
                             env=self.env, capture_output=True, text=True, timeout=60)
        self.assertEqual(out.returncode, 0, out.stderr)
        nodes = set(out.stdout.split())
        self.assertLessEqual({"/joint_sliders", "/rviz", "/robot_state_publisher",
                              "/joint_state_guard"}, nodes)
        self.assertNotIn("/bag_player", nodes)

    def test_2_window_frames_and_readings(self):
        self.assertIsNotNone(shutil.which("xdotool"), "xdotool not found (Debian package xdotool)")
        # the window, owned by the joint_sliders node
        search = ("search", "--onlyvisible", "--class", WINDOW_CLASS)
        self.wait(lambda: self.xdotool(*search).stdout.strip(), "the slider window")
        windows = self.xdotool(*search).stdout.split()
        pid = node_pid("/joint_sliders")
        self.assertIsNotNone(pid, "joint_sliders is not registered")
        owners = {w: (self.xdotool("getwindowpid", w).stdout.strip(),
                      self.xdotool("getwindowname", w).stdout.strip()) for w in windows}
        self.assertTrue(any(owner == str(pid) and "/joint_sliders" in name and WINDOW in name
                            for owner, name in owners.values()),
                        f"no window of the joint_sliders node (PID {pid}) among {owners}")

        # no bag, no simulated time
        self.assertFalse(rospy.has_param("/use_sim_time"))
        publishers, _, _ = rosgraph.Master(rospy.get_name()).getSystemState()
        self.assertEqual([p for t, p in publishers if t == "/clock"], [])
        self.assertNotIn("/bag_player", {n for _, nodes in publishers for n in nodes})
        self.assertAlmostEqual(rospy.Time.now().to_sec(), time.time(), delta=1.0)

        # the sliders' URDF readings: the start pose of launch/sliders.yaml
        self.wait(lambda: len(self.slider_messages()) >= 3, "joint states from the sliders")
        zeros = yaml.safe_load(SLIDERS_YAML.read_text())["zeros"]
        limits = dict(zip(JOINT_NAMES, zip(YOUBOT_5D.lower, YOUBOT_5D.upper)))
        limits.update({name: FINGER_RANGE for name in MOVING[5:]})
        msg = self.slider_messages()[-1]
        self.assertEqual(sorted(msg.name), sorted(MOVING))
        q = dict(zip(msg.name, msg.position))
        for name in MOVING:
            lo, up = limits[name]
            self.assertAlmostEqual(q[name], zeros[name], delta=(up - lo) / SLIDER_STEPS,
                                   msg=f"{name} does not start at launch/sliders.yaml's value")
            if name in JOINT_NAMES:
                self.assertTrue(lo + 0.1 < q[name] < up - 0.1, f"{name} = {q[name]} at a limit")

        # A1..A5 and arm_link_ee at the stamps of slider messages
        checked = []
        deadline = time.monotonic() + 30
        while len(checked) < self.n_stamps and time.monotonic() < deadline:
            for m in self.slider_messages():
                stamp = m.header.stamp
                if stamp in checked:
                    continue
                if all(self.buffer.can_transform(BASE, f, stamp) for f in FRAMES + (EE,)):
                    p5, R5 = pose(self.buffer.lookup_transform(BASE, "A5", stamp).transform)
                    pe, Re = pose(self.buffer.lookup_transform(BASE, EE, stamp).transform)
                    self.assertLess(np.linalg.norm(p5 - pe), self.pos_tol, f"A5 vs {EE} at {stamp}")
                    self.assertLess(np.abs(R5 - Re).max(), self.rot_tol, f"A5 vs {EE} at {stamp}")
                    with self.lock:
                        broadcast = {f: stamp.to_nsec() in self.tf_stamps[f] for f in self.tf_stamps}
                    self.assertTrue(all(broadcast.values()), f"not broadcast at {stamp}: {broadcast}")
                    for f in FRAMES:
                        R = pose(self.buffer.lookup_transform(BASE, f, stamp).transform)[1]
                        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
                    checked.append(stamp)
            time.sleep(0.05)
        self.assertGreaterEqual(len(checked), self.n_stamps,
                                "A1..A5 and arm_link_ee not at the stamps of the slider messages")
        self.assertTrue(self.buffer._frameExists("A5"))
        self.assertFalse(self.buffer._frameExists("A6"))
        self.assertFalse(self.buffer.can_transform(BASE, "A6", rospy.Time(0)))

        if self.fkine_topic == self.robot_topic:
            return
        # 5b: the converted readings, stamp by stamp
        with self.lock:
            converted = list(self.fkine_msgs)
        by_stamp = {m.header.stamp: m for m in self.slider_messages()}
        self.assertGreaterEqual(len(converted), 3, "no 5b readings from readings_5b")
        matched = 0
        for m in converted:
            self.assertEqual(list(m.name), list(JOINT_NAMES))
            src = by_stamp.get(m.header.stamp)
            if src is None:
                continue            # its slider message came before this test subscribed
            urdf = dict(zip(src.name, src.position))
            expected, _ = readings_5b([urdf[name] for name in JOINT_NAMES])
            np.testing.assert_allclose(m.position, expected, rtol=0, atol=1e-12)
            matched += 1
        self.assertGreaterEqual(matched, 3, "converted messages without a slider message")


if __name__ == "__main__":
    rostest.rosrun(PKG, "launch_sliders_test", LaunchSlidersTest)
