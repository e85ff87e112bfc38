#!/usr/bin/python3
"""Benchmark of the fkine tf node (src/cw1q5d_node.py) against robot_state_publisher.

Part 1   the same /joint_states stream (arm_joint_1..5 + the two gripper joints,
         stamps = send time) at 1 kHz for 20 s, published by a separate process
         with an absolute-schedule rate loop, fed in separate runs to:
           - the fkine node (cw1q5d_node.py, DH model 5d),
           - robot_state_publisher (Debian's) on the package's URDF
             (urdf/youbot_arm.urdf.xacro expanded with xacro), publish_frequency
             high enough never to throttle (the anchor),
           - a seed-style node written here as the baseline (per-frame FK from
             scratch in numpy, five sendTransform calls per message, stamps
             rospy.Time.now(), default subscriber options).
         A listener (this process, tcp_nodelay) records every /tf message with its
         receipt time.  Per run: fraction of the messages turned into frames
         (distinct stamps of A5 / arm_link_5 that match a sent message; for the
         baseline, whose stamps are receipt times, the message is recovered from
         the A5 position), tf latency (receipt - joint-state stamp) median / p99,
         and CPU time of the node process per message (/proc/<pid>/stat utime +
         stime over the run).  robot_state_publisher puts arm_link_ee (a fixed
         joint) on /tf_static, so its last frame on /tf, arm_link_5, is counted.
         The stream runs --rounds times (default 3) for the fkine node and
         robot_state_publisher in turn; Part 1 gives the median of each figure
         (the messages turned into frames: over all rounds), Part 1a every round.
Part 1b  where the time of the fkine node's callback goes: the callback's steps
         timed in this process on real serialised JointState bytes
         (deserialisation, FK, quaternions, message filling, serialisation).
Part 1c  a py-spy sampling profile of the running node at 1 kHz (when py-spy
         is installed), samples grouped by step.
Part 6   scaling: CPU per message, latency and fraction handled from 100 Hz to
         5 kHz, for the node and robot_state_publisher; the first rate at which
         the node drops messages; a PNG plot in bench/.
Part 7   the launched system: launch/cw1q5d.launch play_bag:=false rviz:=false
         (robot_state_publisher, the fkine node and, as shipped, joint_state_guard
         in front of robot_state_publisher) fed the same 1 kHz stream, with the
         guard (as shipped) and without it (guard:=false), in turn; CPU per
         message summed over every process the launch file starts (roslaunch
         itself and the load generator excluded), per process, beside
         robot_state_publisher alone (Part 1).

Runs never overlap (so the nodes do not compete for the cores).  One private
ROS master on a free port; every process started here is stopped at the end.

Usage:  python scripts/bench/bench_node.py [--quick] [--no-profile] [--rounds N]
Raw figures go to bench/bench_node.json.
"""
import gc
import io
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib as bl  # noqa: E402

SCRIPT = os.path.abspath(__file__)
ARM_JOINTS = [f"arm_joint_{i}" for i in range(1, 6)]
GRIPPER_JOINTS = ["gripper_finger_joint_l", "gripper_finger_joint_r"]
XACRO = bl.REPO / "urdf" / "youbot_arm.urdf.xacro"
Q1_RANGE = (0.3, 5.6)           # joint 1 sweeps this range once per run (rad)
Q_FIXED = (1.2, -2.3, 1.8)      # joints 2, 3, 4 (rad): the arm reaches out from the axis


# ------------------------------------------------------------ the stream

def trajectory(n):
    """Joint positions of message k = 0..n-1: (n, 7) in the order ARM_JOINTS + GRIPPER_JOINTS.

    Joint 1 moves monotonically over Q1_RANGE (so the azimuth of the end
    frame identifies the message), joints 2-4 are fixed, the wrist roll and
    the gripper move (they do not change the position of A5).
    """
    k = np.arange(n)
    q = np.empty((n, 7))
    q[:, 0] = Q1_RANGE[0] + (Q1_RANGE[1] - Q1_RANGE[0]) * (k + 0.5) / n
    q[:, 1:4] = Q_FIXED
    q[:, 4] = 2.9 + 0.8 * np.sin(k * 0.01)
    q[:, 5] = q[:, 6] = 0.005 + 0.004 * np.sin(k * 0.003)
    return q


def run_publisher(jobs_dir):
    """The /joint_states source: serves numbered jobs from jobs_dir until told to quit.

    Job i: <jobs_dir>/job_<i>.json = {"rate": Hz, "count": n} (or {"quit": true}).
    For each job it sends 20 unmeasured messages, writes ready_<i>, waits for
    go_<i>, publishes `count` messages on an absolute schedule at `rate` Hz
    (restarted, as ros::Rate does, when a stall put it more than one period
    behind), each stamped with its send time, and writes the stamps to
    result_<i>.json.
    """
    import rospy
    from sensor_msgs.msg import JointState
    rospy.init_node("bench_joint_states", disable_signals=True)
    # queue_size=None: publish() writes to the socket itself, so the stamp taken
    # just before it is the send time (no hand-over to a writer thread)
    pub = rospy.Publisher("/joint_states", JointState, queue_size=None)
    deadline = time.monotonic() + 30
    while pub.get_num_connections() < 1:
        if time.monotonic() > deadline:
            raise SystemExit("no subscriber to /joint_states")
        time.sleep(0.01)
    bl.set_timer_slack_ns(1000)
    msg = JointState()
    msg.name = ARM_JOINTS + GRIPPER_JOINTS
    msg.velocity = [0.0] * 7
    msg.effort = [0.0] * 7
    clock, wall, sleep = time.perf_counter, time.time_ns, time.sleep
    path = lambda name: os.path.join(jobs_dir, name)  # noqa: E731
    i = 0
    while True:
        i += 1
        job_file = path(f"job_{i}.json")
        while not os.path.exists(job_file):
            sleep(0.002)
        with open(job_file) as fh:
            job = json.load(fh)
        if job.get("quit"):
            return
        rate, count = float(job["rate"]), int(job["count"])
        positions = trajectory(count).tolist()
        period = 1.0 / rate
        for _ in range(20):          # not measured: wakes the path up after a pause
            msg.position = positions[0]
            ns = wall()
            msg.header.stamp = rospy.Time(ns // 1_000_000_000, ns % 1_000_000_000)
            pub.publish(msg)
            sleep(period)
        open(path(f"ready_{i}"), "w").close()
        while not os.path.exists(path(f"go_{i}")):
            sleep(0.001)
        stamps = [0] * count
        resets = 0
        gc.disable()                 # the instrument itself must not pause
        t0 = t_next = clock() + 0.02
        for k in range(count):
            d = t_next - clock()
            if d > 0:
                sleep(d)
            msg.position = positions[k]
            ns = wall()
            msg.header.stamp = rospy.Time(ns // 1_000_000_000, ns % 1_000_000_000)
            pub.publish(msg)
            stamps[k] = ns
            # like ros::Rate: after falling more than one period behind (a stall of this
            # process), restart the schedule instead of sending the missed messages in a burst
            t_next += period
            now = clock()
            if now > t_next + period:
                t_next = now
                resets += 1
        elapsed = clock() - t0
        gc.enable()
        with open(path(f"result_{i}.tmp"), "w") as fh:
            json.dump({"stamps_ns": stamps, "elapsed": elapsed, "resets": resets}, fh)
        os.rename(path(f"result_{i}.tmp"), path(f"result_{i}.json"))


# ------------------------------------------------------ the seed baseline

def run_seed_node():
    """Baseline only: a node written the way the coursework seed did it.

    For each message and each frame i the chain product is recomputed from
    scratch with np.array-built link matrices and np.dot, the quaternion comes
    from acos of the trace, and each frame is its own sendTransform call
    stamped rospy.Time.now().  Joints are taken by position index.
    """
    import rospy
    import tf2_ros
    from geometry_msgs.msg import Quaternion, TransformStamped
    from sensor_msgs.msg import JointState
    from bench_fk import seed_forward_kinematics, seed_model_dict
    from cw1.models import YOUBOT_5D

    dh = seed_model_dict(YOUBOT_5D)

    def rotmat2q(T):
        tr = max(-1.0, min(3.0, T[0, 0] + T[1, 1] + T[2, 2]))
        theta = math.acos((tr - 1.0) / 2.0)
        s = math.sin(theta)
        if abs(s) < 1e-12:
            return Quaternion(0.0, 0.0, 0.0, 1.0)
        k = ((T[2, 1] - T[1, 2]) / (2 * s), (T[0, 2] - T[2, 0]) / (2 * s),
             (T[1, 0] - T[0, 1]) / (2 * s))
        h = math.sin(theta / 2)
        return Quaternion(k[0] * h, k[1] * h, k[2] * h, math.cos(theta / 2))

    def fkine_wrapper(joint_msg):
        transform = TransformStamped()
        for i in range(5):
            T = seed_forward_kinematics(dh, list(joint_msg.position), i + 1, np.identity(4))
            transform.header.stamp = rospy.Time.now()
            transform.header.frame_id = "base_link"
            transform.child_frame_id = "A" + str(i + 1)
            transform.transform.translation.x = T[0, 3]
            transform.transform.translation.y = T[1, 3]
            transform.transform.translation.z = T[2, 3]
            transform.transform.rotation = rotmat2q(T)
            br.sendTransform(transform)

    rospy.init_node("seed_style_fkine")
    br = tf2_ros.TransformBroadcaster()
    rospy.Subscriber("joint_states", JointState, fkine_wrapper, queue_size=5)
    rospy.spin()


# ----------------------------------------------------------- the listener

class TfRecorder:
    """Records every /tf message (receipt time in ns, raw bytes); decoding comes later."""

    def __init__(self):
        import rospy
        self.rx = []
        self.sub = rospy.Subscriber("/tf", rospy.AnyMsg, self._cb, queue_size=None,
                                    tcp_nodelay=True)

    def _cb(self, msg, _now=time.time_ns):
        self.rx.append((_now(), msg._buff))

    def take(self):
        rx, self.rx = self.rx, []
        return rx

    def connections(self):
        return self.sub.get_num_connections()


def decode(rx, child):
    """(receipt_ns, stamp_ns, (x, y, z)) of every transform to `child` in the recorded messages."""
    from tf2_msgs.msg import TFMessage
    out = []
    n_msgs = 0
    for t_rx, buf in rx:
        m = TFMessage()
        m.deserialize(buf)
        n_msgs += 1
        for tr in m.transforms:
            if tr.child_frame_id == child:
                s = tr.header.stamp
                p = tr.transform.translation
                out.append((t_rx, s.secs * 1_000_000_000 + s.nsecs, (p.x, p.y, p.z)))
    return out, n_msgs


class Expected:
    """The A5 positions of the stream, to check frames and to recover the message from a pose."""

    def __init__(self, n):
        from cw1.dh import fkine_batch_all
        from cw1.models import YOUBOT_5D
        q = trajectory(n)[:, :5]
        self.pos = fkine_batch_all(YOUBOT_5D, q)[:, -1, :3, 3]
        az = np.unwrap(np.arctan2(self.pos[:, 1], self.pos[:, 0]))
        self.az0 = az[0]
        self.step = (az[-1] - az[0]) / max(n - 1, 1)
        self.n = n

    def index_of(self, p):
        """The message whose A5 position is p (within 1e-9 m), or None."""
        if self.n == 1:
            k = 0
        else:
            phi = math.atan2(p[1], p[0])
            delta = (phi - self.az0) * math.copysign(1.0, self.step) % (2 * math.pi)
            k = int(round(delta / abs(self.step)))
        if 0 <= k < self.n and max(abs(a - b) for a, b in zip(p, self.pos[k])) < 1e-9:
            return k
        return None


# ---------------------------------------------------------------- the runs

class Session:
    """One node under test (fkine, rsp or seed) with its own publisher process."""

    def __init__(self, bench, kind):
        self.bench, self.kind = bench, kind
        self.proc = bench.start_node(kind)
        bench.sessions += 1
        self.jobs = os.path.join(bench.tmp, f"jobs_{bench.sessions}_{kind}")
        os.makedirs(self.jobs)
        self.job = 0
        self.pub_log = os.path.join(bench.tmp, f"publisher_{bench.sessions}_{kind}.log")
        self.pub = bl.spawn([bl.python_exe(), SCRIPT, "--publisher", self.jobs],
                            env=bench.master.env, log=self.pub_log)

    def _file(self, name):
        return os.path.join(self.jobs, name)

    def _submit(self, job):
        self.job += 1
        with open(self._file("job.tmp"), "w") as fh:
            json.dump(job, fh)
        os.rename(self._file("job.tmp"), self._file(f"job_{self.job}.json"))
        return self.job

    def run(self, rate, duration, expected=None):
        """One measured stream of rate * duration messages; returns the figures."""
        m, rec = self.bench.master, self.bench.rec
        n = max(1, int(round(rate * duration)))
        i = self._submit({"rate": rate, "count": n})
        ready, go, result = self._file(f"ready_{i}"), self._file(f"go_{i}"), \
            self._file(f"result_{i}.json")
        failed = lambda: self.pub.poll() is not None  # noqa: E731
        m.wait_for(lambda: os.path.exists(ready) or failed(), f"the publisher ({self.pub_log})",
                   timeout=60)
        if failed():
            raise RuntimeError(f"the joint_states publisher failed, see {self.pub_log}")
        time.sleep(0.2)
        rec.take()                           # drop the unmeasured messages
        # this benchmark's own processes: node, publisher, listener, roscore's group
        mine = {self.proc.pid, self.pub.pid, os.getpgid(0), m.proc.pid, *m.child_pids}
        master_pid = self.bench.master_pid
        busy0, mine0 = bl.machine_busy_seconds(), bl.group_cpu_seconds(mine)
        mcpu0 = bl.cpu_seconds(master_pid)
        nodes = launched_nodes(self.proc.pid) if self.kind in SYSTEMS else {}
        cpu0, t0 = bl.cpu_times(self.proc.pid), time.monotonic()
        node_cpu0 = {name: bl.cpu_times(pid) for name, pid in nodes.items()}
        gc.disable()                         # no collector pauses in the listener meanwhile
        open(go, "w").close()
        m.wait_for(lambda: os.path.exists(result) or failed(), f"the stream ({self.pub_log})",
                   timeout=duration * 3 + 30, poll=0.05)
        if failed():
            raise RuntimeError(f"the joint_states publisher failed, see {self.pub_log}")
        # drain: until nothing arrived for 0.3 s (at most 5 s)
        last, t_end = len(rec.rx), time.monotonic() + 5.0
        while time.monotonic() < t_end:
            time.sleep(0.3)
            if len(rec.rx) == last:
                break
            last = len(rec.rx)
        cpu1, t1 = bl.cpu_times(self.proc.pid), time.monotonic()
        node_cpu1 = {name: bl.cpu_times(pid) for name, pid in nodes.items()}
        busy1, mine1 = bl.machine_busy_seconds(), bl.group_cpu_seconds(mine)
        mcpu1 = bl.cpu_seconds(master_pid)
        gc.enable()
        rx = rec.take()
        with open(result) as fh:
            sent = json.load(fh)
        if nodes:       # the launched system: every node, roslaunch itself excluded
            per_node = {name: sum(node_cpu1[name]) - sum(node_cpu0[name]) for name in nodes}
            cpu_pair = (sum(node_cpu1[k][0] - node_cpu0[k][0] for k in nodes),
                        sum(node_cpu1[k][1] - node_cpu0[k][1] for k in nodes))
        else:
            per_node = None
            cpu_pair = (cpu1[0] - cpu0[0], cpu1[1] - cpu0[1])
        r = analyse(self.kind, rate, sent, rx, cpu_pair, t1 - t0, expected)
        if per_node is not None:
            r["cpu_per_msg_by_node_s"] = {k: v / r["sent"] for k, v in per_node.items()}
            r["roslaunch_cpu_per_msg_s"] = (sum(cpu1) - sum(cpu0)) / r["sent"]
            rsp_frames, _ = decode(rx, "arm_link_5")
            stamps = set(sent["stamps_ns"])
            r["rsp_handled"] = len({st for _, st, _ in rsp_frames if st in stamps})
            r["rsp_fraction"] = r["rsp_handled"] / r["sent"]
        # CPU used meanwhile by everything but this benchmark's processes
        r["other_cpu_cores"] = max(0.0, (busy1 - busy0) - (mine1 - mine0)) / (t1 - t0)
        r["master_cpu_per_msg_s"] = (mcpu1 - mcpu0) / r["sent"]
        return r

    def close(self):
        if self.pub.poll() is None:
            self._submit({"quit": True})
            try:
                self.pub.wait(5)
            except subprocess.TimeoutExpired:
                pass
        bl.stop_process(self.pub)
        self.bench.stop_node(self.proc)


class Bench:
    def __init__(self, master, tmp):
        self.master = master
        self.tmp = tmp
        self.rec = TfRecorder()
        self.sessions = 0
        self.master_pid = master.master_pid()

    def start_node(self, kind):
        """Start the node under test; wait until its /tf reaches the listener."""
        env = self.master.env
        log = os.path.join(self.tmp, f"{kind}_{self.sessions + 1}.log")
        if kind == "fkine":
            name = "fkine_5d"
            proc = bl.spawn(bl.node_command("cw1q5d_node.py") + [f"__name:={name}"],
                            env=env, log=log)
        elif kind == "rsp":
            name = "robot_state_publisher"
            proc = bl.spawn([bl.ros_executable("robot_state_publisher", "robot_state_publisher"), f"__name:={name}", "_publish_frequency:=100000.0"],
                            env=env, log=log)
        elif kind == "seed":
            name = "seed_style_fkine"
            proc = bl.spawn([bl.python_exe(), SCRIPT, "--seed-node"], env=env, log=log)
        elif kind in SYSTEMS:
            name = "fkine_5d"
            proc = bl.spawn(["roslaunch", "cw1", "cw1q5d.launch", "play_bag:=false", "rviz:=false",
                             f"guard:={'true' if kind == 'system' else 'false'}"], env=env, log=log)
        else:
            raise ValueError(kind)
        m = self.master
        m.wait_for(lambda: proc.poll() is None and f"/{name}" in m.publishers("/tf")
                   and f"/{name}" in m.subscribers("/joint_states"),
                   f"{kind} to advertise /tf and subscribe /joint_states (log {log})", timeout=30)
        if kind in SYSTEMS:
            rsp_in = "/joint_states_valid" if kind == "system" else "/joint_states"
            m.wait_for(lambda: "/robot_state_publisher" in m.publishers("/tf")
                       and "/robot_state_publisher" in m.subscribers(rsp_in)
                       and (kind != "system" or "/joint_state_guard" in m.subscribers("/joint_states")),
                       f"robot_state_publisher of {kind} (log {log})", timeout=30)
            m.wait_for(lambda: self.rec.connections() >= 2, f"the listener to connect to {kind}")
        else:
            m.wait_for(lambda: self.rec.connections() >= 1, f"the listener to connect to {kind}")
        return proc

    def stop_node(self, proc):
        bl.stop_process(proc)
        self.master.wait_for(lambda: self.rec.connections() == 0,
                             "the listener's connection to close", timeout=10)


def analyse(kind, rate, sent, rx, cpu_user_sys, wall, expected):
    cpu = sum(cpu_user_sys)
    stamps = sent["stamps_ns"]
    n = len(stamps)
    child = "arm_link_5" if kind == "rsp" else "A5"
    frames, n_msgs = decode(rx, child)
    index = {s: k for k, s in enumerate(stamps)}
    first = {}
    pos_err = 0.0
    for t_rx, st, p in frames:
        if kind == "seed":
            k = expected.index_of(p) if expected is not None else None
        else:
            k = index.get(st)
            if k is not None and expected is not None and kind in ("fkine",) + SYSTEMS:
                pos_err = max(pos_err, max(abs(a - b) for a, b in zip(p, expected.pos[k])))
        if k is not None and k not in first:
            first[k] = t_rx
    lat = [(first[k] - stamps[k]) * 1e-9 for k in first]
    s = bl.summary(lat) if lat else {"n": 0, "median": float("nan"), "p99": float("nan"),
                                     "max": float("nan")}
    s["p99.9"] = bl.percentile(lat, 99.9) if lat else float("nan")
    # p99 over every message sent, a dropped one counting as never delivered (inf)
    everything = sorted(lat) + [math.inf] * (n - len(lat))
    s["p99_all_sent"] = everything[max(0, math.ceil(0.99 * n) - 1)] if n else math.nan
    s["over_5ms"] = sum(1 for v in lat if v > 5e-3)
    # messages sent less than half a period after the previous one (a catch-up after a stall)
    close = [k for k in range(1, n) if stamps[k] - stamps[k - 1] < 0.5e9 / rate]
    return {
        "kind": kind, "rate_hz": rate, "sent": n, "achieved_rate_hz": n / sent["elapsed"],
        "schedule_resets": sent["resets"], "close_sends": len(close),
        "close_sends_handled": sum(1 for k in close if k in first),
        "handled": len(first), "fraction": len(first) / n,
        "tf_messages": n_msgs, "frames_received": len(frames),
        "latency_s": s, "cpu_s": cpu, "cpu_user_s": cpu_user_sys[0],
        "cpu_system_s": cpu_user_sys[1], "wall_s": wall, "cpu_per_msg_s": cpu / n,
        "cpu_fraction": cpu / sent["elapsed"], "max_position_error_m": pos_err,
    }


#: The launched systems of Part 7: cw1q5d.launch with its guard (as shipped) and without.
SYSTEMS = ("system_noguard", "system")


def launched_nodes(roslaunch_pid, timeout=30.0):
    """{node name: pid} of the nodes a roslaunch process started (its children, by __name:=)."""
    deadline = time.monotonic() + timeout
    while True:
        nodes = {}
        for pid in bl._children_of(roslaunch_pid):
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as fh:
                    args = fh.read().decode(errors="replace").split("\0")
            except OSError:
                continue
            name = next((a.split(":=", 1)[1] for a in args if a.startswith("__name:=")), None)
            if name:
                nodes[name] = pid
        if {"fkine_5d", "robot_state_publisher"} <= set(nodes) or time.monotonic() > deadline:
            return nodes
        time.sleep(0.1)


LABELS = {"fkine": "fkine node (cw1q5d_node.py)",
          "rsp": "robot_state_publisher (anchor)",
          "seed": "seed-style node (baseline, written in the bench)"}


#: A run during which other processes used more than this many cores is repeated
#: (while the time budget lasts) and the least disturbed run is kept.
BUSY_CORES = 0.25


class Budget:
    """Retries of disturbed runs, limited in number per run and in total time."""

    def __init__(self, retries, seconds):
        self.retries, self.left = retries, seconds

    def measure(self, session, rate, duration, expected=None):
        best = None
        for attempt in range(self.retries + 1):
            t0 = time.monotonic()
            r = session.run(rate, duration, expected)
            if attempt:
                self.left -= time.monotonic() - t0
            if best is None or r["other_cpu_cores"] < best["other_cpu_cores"]:
                best = r
            if (best["other_cpu_cores"] <= BUSY_CORES or duration + 3 > self.left
                    or attempt == self.retries):
                break
            print(f"    (other processes used {r['other_cpu_cores']:.2f} cores: repeating)",
                  flush=True)
        best["attempts"] = attempt + 1
        return best


def _report(kind, rate, duration, r):
    print(f"  {kind} {rate:g} Hz x {duration:g} s: {100 * r['fraction']:.2f} % "
          f"({r['handled']}/{r['sent']}), p99 {r['latency_s']['p99'] * 1e3:.2f} ms, "
          f"{r['cpu_per_msg_s'] * 1e6:.0f} us CPU per message "
          f"(other processes: {r['other_cpu_cores']:.2f} cores)", flush=True)


def run_all(bench, main_rate, main_dur, rates, scale_dur, profile=None, budget=None, rounds=1):
    """Every stream, one node at a time.

    The main stream runs `rounds` times for the fkine node and robot_state_publisher in
    turn (fkine, rsp, fkine, rsp, ...; a new node process each time), then once for the
    seed-style node; the first fkine session also runs the profile and the scaling rates,
    the first rsp session the scaling rates.  Returns ({kind: [main runs]}, scaling, profile).
    """
    budget = budget or Budget(0, 0)
    main = {"fkine": [], "rsp": [], "seed": []}
    scaling, prof = {"fkine": [], "rsp": []}, None
    expected = Expected(int(round(main_rate * main_dur)))
    plan = [(kind, i) for i in range(rounds) for kind in ("fkine", "rsp")] + [("seed", 0)]
    for kind, i in plan:
        session = Session(bench, kind)
        try:
            r = budget.measure(session, main_rate, main_dur, expected)
            r["round"] = i + 1
            main[kind].append(r)
            _report(f"{kind} (round {i + 1})", main_rate, main_dur, r)
            if i == 0 and kind == "fkine" and profile is not None:
                prof = profile(session)
            if i == 0 and kind in scaling:
                for rate in rates:
                    r = budget.measure(session, rate, scale_dur)
                    scaling[kind].append(r)
                    _report(kind, rate, scale_dur, r)
        finally:
            session.close()
    return main, scaling, prof


def run_system(bench, rate, duration, rounds, budget):
    """Part 7: cw1q5d.launch (live) without and with its guard, in turn, `rounds` times each."""
    runs = {kind: [] for kind in SYSTEMS}
    expected = Expected(int(round(rate * duration)))
    for i in range(rounds):
        for kind in SYSTEMS:
            session = Session(bench, kind)
            try:
                r = budget.measure(session, rate, duration, expected)
                r["round"] = i + 1
                runs[kind].append(r)
                _report(f"{kind} (round {i + 1})", rate, duration, r)
            finally:
                session.close()
    return runs


SYSTEM_LABELS = {"system_noguard": "cw1q5d.launch guard:=false: robot_state_publisher + fkine",
                 "system": "cw1q5d.launch as shipped: + joint_state_guard"}


def table_system(runs, rsp, rate, duration):
    """Part 7: CPU per message of the launched system, with and without the guard."""
    med = lambda rs, f: float(np.median([f(r) for r in rs]))  # noqa: E731
    node_names = ("robot_state_publisher", "fkine_5d", "joint_state_guard")
    tab = bl.Table(f"Part 7 - the launched system at {rate:g} Hz for {duration:g} s "
                   f"(median of {len(runs['system'])} rounds)",
                   ["system", "messages -> A5", "messages -> arm_link_5",
                    "CPU per message, all nodes (us)", "robot_state_publisher (us)",
                    "fkine_5d (us)", "joint_state_guard (us)", "CPU / RSP alone's"],
                   note="launch/cw1q5d.launch play_bag:=false rviz:=false on the benchmark's "
                        "master, fed Part 1's stream; CPU = utime + stime of every node the "
                        "launch file starts over the stream and its drain (roslaunch itself, "
                        "mostly idle, and the load generator excluded); the two systems ran in "
                        "turn, each in new processes.  'robot_state_publisher alone' is Part 1's "
                        "anchor row (its own process, same stream).")
    out = {}
    tab.add("robot_state_publisher alone (Part 1)", "-",
            f"{100 * rsp['fraction']:.2f} %", f"{rsp['cpu_per_msg_s'] * 1e6:.0f}",
            f"{rsp['cpu_per_msg_s'] * 1e6:.0f}", "-", "-", "1.00x")
    for kind in SYSTEMS:
        rs = runs[kind]
        total = med(rs, lambda r: r["cpu_per_msg_s"])
        by = {name: med(rs, lambda r: r["cpu_per_msg_by_node_s"].get(name, math.nan))
              for name in node_names}
        handled = sum(r["handled"] for r in rs)
        rsp_handled = sum(r["rsp_handled"] for r in rs)
        sent = sum(r["sent"] for r in rs)
        out[kind] = {"cpu_per_msg_s": total, "cpu_per_msg_by_node_s": by,
                     "fraction": handled / sent, "rsp_fraction": rsp_handled / sent,
                     "roslaunch_cpu_per_msg_s": med(rs, lambda r: r["roslaunch_cpu_per_msg_s"])}
        tab.add(SYSTEM_LABELS[kind], f"{100 * handled / sent:.2f} %",
                f"{100 * rsp_handled / sent:.2f} %", f"{total * 1e6:.0f}",
                *(f"{by[name] * 1e6:.0f}" if by[name] == by[name] else "-" for name in node_names),
                bl.ratio(total, rsp["cpu_per_msg_s"]))
    g, ng = out["system"]["cpu_per_msg_s"], out["system_noguard"]["cpu_per_msg_s"]
    out["guard_cost_per_msg_s"] = g - ng
    tab.note += (f"  The guard costs {1e6 * (g - ng):.0f} us of CPU per message "
                 f"({100 * (g - ng) / ng:.0f} % of the system without it).")
    tab.print()
    return out, tab


def combine(runs):
    """One figure set from several runs of a node: counts summed (the fraction handled is
    over all rounds' messages), every other figure the median of the rounds'."""
    if len(runs) == 1:
        return dict(runs[0], rounds=1)
    med = lambda key: float(np.median([r[key] for r in runs]))  # noqa: E731
    out = {"kind": runs[0]["kind"], "rate_hz": runs[0]["rate_hz"], "rounds": len(runs)}
    for key in ("sent", "handled", "tf_messages", "frames_received", "cpu_s", "cpu_user_s",
                "cpu_system_s", "wall_s", "schedule_resets", "close_sends",
                "close_sends_handled"):
        out[key] = sum(r[key] for r in runs)
    out["fraction"] = out["handled"] / out["sent"]
    for key in ("cpu_per_msg_s", "cpu_fraction", "achieved_rate_hz", "other_cpu_cores",
                "master_cpu_per_msg_s"):
        out[key] = med(key)
    out["max_position_error_m"] = max(r["max_position_error_m"] for r in runs)
    out["latency_s"] = {k: float(np.median([r["latency_s"][k] for r in runs]))
                        for k in runs[0]["latency_s"]}
    return out


def table_rounds(runs, rate, duration):
    """Part 1a: each round of the main stream, fkine node and robot_state_publisher side by side."""
    tab = bl.Table(f"Part 1a - the {len(runs['fkine'])} rounds of the {rate:g} Hz x "
                   f"{duration:g} s stream",
                   ["round", "node", "messages -> frames", "latency p99 (ms)",
                    "p99 of all sent (ms)", "CPU per message (us)", "CPU / RSP's (this round)"],
                   note="The fkine node and robot_state_publisher ran in turn, fkine first in "
                        "each round, each in a new process with its own publisher; Part 1 "
                        "shows the median of each figure over the rounds, except the "
                        "messages turned into frames: those are counted over all rounds.")
    for f, r in zip(runs["fkine"], runs["rsp"]):
        for kind, x in (("fkine", f), ("rsp", r)):
            p99_all = x["latency_s"]["p99_all_sent"]
            tab.add(str(x["round"]), "fkine" if kind == "fkine" else "RSP",
                    f"{100 * x['fraction']:.2f} %", bl.ms(x["latency_s"]["p99"]),
                    "never (> 1 % dropped)" if p99_all == math.inf else bl.ms(p99_all),
                    f"{x['cpu_per_msg_s'] * 1e6:.0f}",
                    bl.ratio(x["cpu_per_msg_s"], r["cpu_per_msg_s"]))
    tab.print()
    return tab


def table_main(results, rate, duration):
    rsp = results["rsp"]
    rounds = results["fkine"].get("rounds", 1)
    what = (f"median of {rounds} rounds" if rounds > 1 else "one round")
    tab = bl.Table(f"Part 1 - /joint_states at {rate:g} Hz for {duration:g} s -> tf ({what})",
                   ["node", "messages -> frames", "latency median (ms)", "latency p99 (ms)",
                    "p99 of all sent (ms)",
                    "CPU per message (us)", "of which kernel", "CPU (% of a core)",
                    "CPU / RSP's", "ROS master CPU per message (us)",
                    "/tf messages per joint state"],
                   note="Publisher: absolute-schedule loop restarted after stalls like ros::Rate, "
                        "stamps = send time; rate achieved: " +
                        ", ".join(f"{k} run {results[k]['achieved_rate_hz']:.0f} Hz"
                                  for k in ("rsp", "fkine", "seed")) +
                        ".  Latency = /tf receipt time in the listener - joint-state stamp, over "
                        "the messages turned into frames; 'p99 of all sent' counts a "
                        "dropped message as never delivered (a short queue turns the delay of a "
                        "stall into drops, which the plain percentiles do not show).  CPU = "
                        "utime + stime of the node process over the stream and its drain "
                        "(10 ms ticks); 'of which kernel' = stime share.  CPU used meanwhile "
                        "by other processes on the machine (cores): " +
                        ", ".join(f"{k} run {results[k]['other_cpu_cores']:.2f}"
                                  for k in ("rsp", "fkine", "seed")) +
                        f" (a run above {BUSY_CORES} is repeated while --retries and the time "
                        f"budget allow; the least disturbed is shown).  The ROS master's CPU "
                        f"is not in a node's figure: robot_state_publisher 1.15 looks up "
                        f"~tf_prefix on the parameter server (XML-RPC) for every message.  fkine "
                        f"node's A5 positions vs cw1.dh: max error "
                        f"{results['fkine']['max_position_error_m']:.1e} m.")
    for kind in ("rsp", "fkine", "seed"):
        r = results[kind]
        p99_all = r["latency_s"]["p99_all_sent"]
        tab.add(LABELS[kind], f"{100 * r['fraction']:.2f} % ({r['handled']}/{r['sent']})",
                bl.ms(r["latency_s"]["median"]), bl.ms(r["latency_s"]["p99"]),
                "never (> 1 % dropped)" if p99_all == math.inf else bl.ms(p99_all),
                f"{r['cpu_per_msg_s'] * 1e6:.0f}",
                f"{100 * r['cpu_system_s'] / r['cpu_s']:.0f} %" if r["cpu_s"] else "-",
                f"{100 * r['cpu_fraction']:.1f}",
                bl.ratio(r["cpu_per_msg_s"], rsp["cpu_per_msg_s"]),
                f"{r['master_cpu_per_msg_s'] * 1e6:.0f}",
                f"{r['tf_messages'] / max(r['handled'], 1):.2f}")
    tab.print()
    return tab


def table_scaling(results, rates, duration):
    drop = {}
    for kind, rs in results.items():
        drop[kind] = next((r["rate_hz"] for r in rs if r["fraction"] < 0.999), None)
    fmt_drop = {k: (f"{v:g} Hz" if v else f"none up to {rates[-1]:g} Hz") for k, v in drop.items()}
    tab = bl.Table(f"Part 6 - scaling with the message rate ({duration:g} s per rate)",
                   ["rate (Hz)", "node", "messages -> frames", "latency median (ms)",
                    "latency p99 (ms)", "CPU per message (us)", "CPU (% of a core)"],
                   note=f"First rate with fewer than 99.9 % of the messages turned into frames: "
                        f"fkine node {fmt_drop['fkine']}; robot_state_publisher "
                        f"{fmt_drop['rsp']}.  "
                        f"CPU used meanwhile by other processes on the machine: "
                        f"{min(r['other_cpu_cores'] for rs in results.values() for r in rs):.2f}"
                        f" - {max(r['other_cpu_cores'] for rs in results.values() for r in rs):.2f}"
                        f" cores.")
    for i, rate in enumerate(rates):
        for kind in ("fkine", "rsp"):
            r = results[kind][i]
            tab.add(f"{rate:g}", "fkine" if kind == "fkine" else "RSP",
                    f"{100 * r['fraction']:.2f} %", bl.ms(r["latency_s"]["median"]),
                    bl.ms(r["latency_s"]["p99"]), f"{r['cpu_per_msg_s'] * 1e6:.0f}",
                    f"{100 * r['cpu_fraction']:.1f}")
    tab.print()
    return {"runs": results, "first_dropping_rate_hz": drop}, tab


def plot_scaling(scaling, out_dir):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for kind, marker, color in (("fkine", "o", "tab:blue"), ("rsp", "s", "tab:orange")):
        rs = scaling["runs"][kind]
        x = [r["rate_hz"] for r in rs]
        axes[0].plot(x, [r["cpu_per_msg_s"] * 1e6 for r in rs], marker + "-", color=color,
                     label=LABELS[kind])
        axes[1].plot(x, [r["latency_s"]["median"] * 1e3 for r in rs], marker + "-", color=color,
                     label=f"{kind}: median")
        axes[1].plot(x, [r["latency_s"]["p99"] * 1e3 for r in rs], marker + ":", color=color,
                     label=f"{kind}: p99 of the delivered")
        axes[2].plot(x, [100 * r["fraction"] for r in rs], marker + "-", color=color,
                     label=LABELS[kind])
    axes[1].set_yscale("log")
    axes[1].legend(fontsize=7)
    for ax, title in zip(axes, ("CPU per message (us)", "tf latency (ms)",
                                "messages turned into frames (%)")):
        ax.set_xscale("log")
        ax.set_xlabel("joint_states rate (Hz)")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(out_dir, "bench_node_scaling.png")
    os.makedirs(out_dir, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"plot: {path}")
    return path


# ------------------------------------------------------------ machine stalls

STALL_MS = 2.0   # a gap longer than this between two iterations of a probe loop is a stall


def run_stall_probe(mode, seconds):
    """Print (JSON) the stalls a loop sees: 'spin' busy-loops, 'sleep' wakes every 0.5 ms."""
    bl.set_timer_slack_ns(1000)
    clock, sleep = time.perf_counter, time.sleep
    limit = STALL_MS * 1e-3 + (0.0005 if mode == "sleep" else 0.0)
    gaps = []
    t_end = clock() + seconds
    last = clock()
    while last < t_end:
        if mode == "sleep":
            sleep(0.0005)
        t = clock()
        if t - last > limit:
            gaps.append(t - last)
        last = t
    print(json.dumps({"mode": mode, "seconds": seconds, "gaps_s": gaps}))


def part_stalls(seconds):
    """Stalls of this machine seen by a spinning and a sleeping Python loop run side by side."""
    procs = {m: subprocess.Popen([bl.python_exe(), SCRIPT, "--stall-probe", m, repr(seconds)],
                                 stdout=subprocess.PIPE, text=True, cwd="/tmp")
             for m in ("spin", "sleep")}
    res = {}
    for m, p in procs.items():
        out, _ = p.communicate(timeout=seconds + 30)
        res[m] = json.loads(out)
    tab = bl.Table("Part 0 - stalls of this machine (no ROS; two Python loops side by side)",
                   ["probe", f"stalls > {STALL_MS:g} ms per s", "longest (ms)",
                    "time lost in stalls"],
                   note=f"{seconds:g} s each; 'spin' busy-loops on one core, 'sleep' wakes every "
                        f"0.5 ms like a node waiting for messages.  A stall here (the process "
                        f"not running although the machine is otherwise idle) delays or, with a "
                        f"short subscriber queue, drops the messages that arrive meanwhile; "
                        f"latency percentiles above ~{STALL_MS:g} ms mostly measure these.")
    summary_ = {}
    for m in ("spin", "sleep"):
        g = res[m]["gaps_s"]
        summary_[m] = {"count": len(g), "per_s": len(g) / seconds,
                       "max_s": max(g) if g else 0.0, "lost_fraction": sum(g) / seconds}
        tab.add(m, f"{len(g) / seconds:.1f}", f"{1e3 * max(g) if g else 0.0:.1f}",
                f"{100 * sum(g) / seconds:.2f} %")
    return summary_, tab


# ------------------------------------------------------- callback breakdown

FK_STEP = "  cw1.dh.fkine_poses: 5 frames as positions + quaternions"


def part_breakdown(min_time):
    """The fkine node's per-message steps, timed in this process on real bytes."""
    import rospy
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage
    from cw1.dh import fkine_poses
    from cw1.models import YOUBOT_5D
    from cw1_ros.fkine import FkineBroadcaster

    msg = JointState()
    msg.header.stamp = rospy.Time(1700000000, 123456789)
    msg.name = ARM_JOINTS + GRIPPER_JOINTS
    msg.position = trajectory(10)[3].tolist()
    msg.velocity = [0.0] * 7
    msg.effort = [0.0] * 7
    buf = io.BytesIO()
    msg.serialize(buf)
    raw = buf.getvalue()
    fb = FkineBroadcaster(YOUBOT_5D, clock=lambda: rospy.Time(1, 0))
    q = msg.position[:5]
    transforms, skip = fb.compute(msg)
    if skip is not None:
        raise RuntimeError(f"FkineBroadcaster skipped the test message: {skip}")
    tf_msg = TFMessage(transforms)

    def deser():
        JointState().deserialize(raw)

    def ser():
        b = io.BytesIO()
        tf_msg.serialize(b)
        return b

    tick = [0]

    def compute():
        # a new stamp each time, as in a stream (a repeated stamp is skipped by design)
        tick[0] += 1
        msg.header.stamp = rospy.Time(1700000000, tick[0])
        return fb.compute(msg)

    steps = {
        "deserialise JointState (genpy)": deser,
        "FkineBroadcaster.compute (all below)": compute,
        FK_STEP: lambda: fkine_poses(YOUBOT_5D, q),
        "TFMessage(...) + serialise (genpy)": lambda: ser(),
    }
    t = {k: v["min"] for k, v in bl.time_interleaved(steps, min_time=min_time).items()}
    if compute()[1] is not None:
        raise RuntimeError(f"FkineBroadcaster skipped the timed message: {compute()[1]}")
    rest = t["FkineBroadcaster.compute (all below)"] - t[FK_STEP]
    total = t["deserialise JointState (genpy)"] + t["FkineBroadcaster.compute (all below)"] \
        + t["TFMessage(...) + serialise (genpy)"]
    tab = bl.Table("Part 1b - the fkine node's per-message work, timed in-process (us)",
                   ["step", "us per message", "share of the steps"],
                   note=f"JointState of {len(raw)} bytes (7 joints, position/velocity/effort); "
                        f"TFMessage of 5 transforms; best of 7 rounds in which the steps ran in "
                        f"turn; compute is timed with a new stamp per call "
                        f"(a rospy.Time built per call, as the deserialiser does).  What the "
                        f"node spends beyond these steps "
                        f"(compare Part 1's CPU per message) is rospy's transport: socket "
                        f"reads/writes, framing, thread hand-offs and the GIL.")
    order = ["deserialise JointState (genpy)", "FkineBroadcaster.compute (all below)", FK_STEP]
    for k in order:
        tab.add(k, bl.us(t[k]), f"{100 * t[k] / total:.0f} %")
    tab.add("  the rest of compute (names, stamp, filling 5 TransformStamped)", bl.us(rest),
            f"{100 * rest / total:.0f} %")
    tab.add("TFMessage(...) + serialise (genpy)", bl.us(t["TFMessage(...) + serialise (genpy)"]),
            f"{100 * t['TFMessage(...) + serialise (genpy)'] / total:.0f} %")
    tab.add("sum of the steps", bl.us(total), "100 %")
    t["rest_of_compute"] = rest
    t["total"] = total
    return {k: v * 1e6 for k, v in t.items()}, tab


# ------------------------------------------------------------- py-spy profile

def find_pyspy():
    for cand in (os.path.join(os.path.dirname(bl.python_exe()), "py-spy"),
                 str(bl.REPO / ".venv" / "bin" / "py-spy"), shutil.which("py-spy")):
        if cand and os.path.exists(cand):
            return cand
    return None


SPY_RATE = 1000  # py-spy samples per second

def _frame_parts(frame):
    """py-spy frame 'Class.func (path/file.py:line)' -> ('Class.func', 'path/file.py')."""
    name, _, where = frame.partition(" (")
    return name.strip(), where.rsplit(":", 1)[0]


CATEGORIES = (  # (label, test on (function, file)); innermost frame first, first match wins
    ("deserialise JointState (genpy)",
     lambda f, p: f.endswith("deserialize") or f == "deserialize_messages"),
    ("serialise TFMessage (genpy)",
     lambda f, p: f.endswith(".serialize") or f == "serialize_message"),
    ("cw1.dh.fkine_poses (FK, quaternions, input check)",
     lambda f, p: p.endswith("cw1/dh.py") or p.endswith("cw1/rotations.py")),
    ("writer thread: socket send", lambda f, p: f in ("QueuedConnection._run",
                                                      "TCPROSTransport.write_data")),
    ("publish: hand-off to the writer thread", lambda f, p: f == "QueuedConnection.write_data"),
    ("socket read", lambda f, p: f in ("recv_buff", "TCPROSTransport.receive_once")),
    ("FkineBroadcaster: names, stamp, message filling",
     lambda f, p: p.endswith("cw1_ros/fkine.py")),
    ("rospy / tf2_ros dispatch and publish glue",
     lambda f, p: "rospy/" in p or "tf2_ros/" in p or "genpy/" in p),
)
OTHER = "other (threading, interpreter, rospy background threads)"


def classify(stack):
    for frame in reversed(stack.split(";")):
        f, p = _frame_parts(frame)
        for label, test in CATEGORIES:
            if test(f, p):
                return label
    return OTHER


def profile_session(session, pyspy, rate, duration):
    """py-spy record of the running fkine node during one stream; samples grouped by step."""
    out = os.path.join(session.bench.tmp, "pyspy_raw.txt")
    spy = bl.spawn([pyspy, "record", "--pid", str(session.proc.pid), "--rate", str(SPY_RATE),
                    "--duration", str(int(duration) + 2), "--format", "raw", "--nonblocking",
                    "--gil", "--output", out], env=session.bench.master.env, log=out + ".log")
    try:
        time.sleep(0.5)
        r = session.run(rate, duration)
        spy.wait(timeout=duration + 30)
    finally:
        bl.stop_process(spy)
    if not os.path.exists(out):
        print(f"py-spy produced no profile (see {out}.log)")
        return None
    counts = {}
    total = 0
    with open(out) as fh:
        for line in fh:
            stack, _, c = line.rstrip("\n").rpartition(" ")
            try:
                c = int(c)
            except ValueError:
                continue
            total += c
            cat = classify(stack)
            counts[cat] = counts.get(cat, 0) + c
    return {"samples": counts, "total": total, "run": r, "raw_file": out, "seconds": duration}


def table_profile(prof, rate):
    r, total = prof["run"], prof["total"]
    per_msg = 1e6 / SPY_RATE / r["sent"]          # us of GIL time per sample and message
    gil_us = total * per_msg
    cpu_us = r["cpu_per_msg_s"] * 1e6
    user_us = r["cpu_user_s"] / r["sent"] * 1e6
    tab = bl.Table(f"Part 1c - py-spy profile of the running fkine node at {rate:g} Hz",
                   ["step", "samples holding the GIL", "share", "us per message"],
                   note=f"py-spy record --gil --rate {SPY_RATE} --nonblocking during a "
                        f"{prof['seconds']:g} s stream of {r['sent']} messages "
                        f"({100 * r['fraction']:.2f} % handled): one sample = 1/{SPY_RATE} s of "
                        f"Python holding the GIL, so us per message = samples / {SPY_RATE} / "
                        f"messages.  GIL-held Python time {gil_us:.0f} us per message of the "
                        f"{cpu_us:.0f} us CPU measured in the same run (user {user_us:.0f} us, "
                        f"kernel {cpu_us - user_us:.0f} us); the rest is kernel time (socket "
                        f"syscalls, thread wake-ups) and C code running without the GIL.")
    for cat, c in sorted(prof["samples"].items(), key=lambda kv: -kv[1]):
        share = c / total if total else float("nan")
        tab.add(cat, c, f"{100 * share:.1f} %", f"{c * per_msg:.1f}")
    tab.add("total", total, "100 %", f"{gil_us:.1f}")
    tab.print()
    return tab


# ---------------------------------------------------------------- main

def main(argv=None):
    p = bl.parser(__doc__.splitlines()[0])
    p.add_argument("--no-profile", action="store_true", help="skip the py-spy profile (Part 1c)")
    p.add_argument("--rounds", type=int, default=3,
                   help="runs of the main stream per node, fkine and robot_state_publisher in "
                        "turn (default: %(default)s; --quick: 1)")
    p.add_argument("--retries", type=int, default=1,
                   help="repeat a run disturbed by other processes (> %g cores) up to this many "
                        "times, 120 s of repeats in all (default: %%(default)s)" % BUSY_CORES)
    hidden = __import__("argparse").SUPPRESS
    p.add_argument("--publisher", metavar="JOBS_DIR", dest="jobs", help=hidden)
    p.add_argument("--seed-node", action="store_true", help=hidden)
    p.add_argument("--stall-probe", nargs=2, metavar=("MODE", "SECONDS"), help=hidden)
    args = p.parse_args(argv)
    if args.stall_probe:
        return run_stall_probe(args.stall_probe[0], float(args.stall_probe[1]))
    if args.jobs:
        return run_publisher(args.jobs)
    if args.seed_node:
        return run_seed_node()

    info = bl.print_machine()
    if args.quick:
        main_rate, main_dur, rates, scale_dur = 1000.0, 1.0, [200.0, 2000.0], 0.5
    else:
        main_rate, main_dur, rates, scale_dur = 1000.0, 20.0, [100.0, 500.0, 1000.0, 2000.0,
                                                              5000.0], 4.0
    tmp = tempfile.mkdtemp(prefix="cw1_bench_node_")
    urdf = subprocess.run(["xacro", str(XACRO)], check=True, capture_output=True,
                          text=True).stdout
    payload = {"machine": info, "quick": args.quick}
    tables = []
    stalls, tab_0 = part_stalls(1.0 if args.quick else 4.0)
    payload["stalls"] = stalls
    breakdown, tab_b = part_breakdown(0.02 if args.quick else 0.2)
    payload["breakdown_us"] = breakdown
    pyspy = None if (args.quick or args.no_profile) else find_pyspy()
    if not (args.quick or args.no_profile) and pyspy is None:
        print("\nPart 1c skipped: py-spy is not installed (pip install py-spy)")
    with bl.RosMaster() as master:
        master.activate()
        import rospy
        rospy.init_node("cw1_bench_tf_listener", disable_signals=True)
        rospy.set_param("/robot_description", urdf)
        bench = Bench(master, tmp)
        print(f"\nstreams, one node at a time (logs in {tmp}):", flush=True)
        profile = (lambda session: profile_session(session, pyspy, main_rate, 8.0)) \
            if pyspy else None
        budget = Budget(0 if args.quick else args.retries, 0 if args.quick else 120)
        main_runs, scale_res, prof = run_all(bench, main_rate, main_dur, rates, scale_dur,
                                             profile, budget, 1 if args.quick else args.rounds)
        system_runs = run_system(bench, main_rate, main_dur, 1 if args.quick else args.rounds,
                                 budget)
        rospy.signal_shutdown("benchmark done")
    main_res = {kind: combine(runs) for kind, runs in main_runs.items()}
    payload["main"] = main_res
    payload["main_rounds"] = main_runs
    tab_0.print()
    tables.append(tab_0)
    tables.append(table_main(main_res, main_rate, main_dur))
    tables.append(table_rounds(main_runs, main_rate, main_dur))
    tables.append(tab_b)
    tab_b.print()
    payload["profile"] = prof
    if prof is not None:
        tables.append(table_profile(prof, main_rate))
    scaling, tab6 = table_scaling(scale_res, rates, scale_dur)
    payload["scaling"] = scaling
    tables.append(tab6)
    payload["system"], tab7 = table_system(system_runs, main_res["rsp"], main_rate, main_dur)
    payload["system_rounds"] = system_runs
    tables.append(tab7)
    payload["tables"] = [t.as_dict() for t in tables]
    payload["plot"] = plot_scaling(scaling, args.out_dir)
    if prof is not None:
        os.makedirs(args.out_dir, exist_ok=True)
        raw = os.path.join(args.out_dir, "bench_node_pyspy_raw.txt")
        shutil.copyfile(prof["raw_file"], raw)
        prof["raw_file"] = raw
    shutil.rmtree(tmp, ignore_errors=True)      # logs are kept only after a failure
    bl.save_json("bench_node", payload, args.out_dir)


if __name__ == "__main__":
    main()
