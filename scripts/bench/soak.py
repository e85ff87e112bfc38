#!/usr/bin/python3
"""Soak test: the fkine node and the rotation services under steady load, watching memory.

    soak.py [--duration 600] [--model 5b] [--rate 1000] [--calls 1000] [--json FILE]

Run inside env.sh (``source env.sh; python scripts/bench/soak.py``).  It starts a private ROS master on
a free loopback port, the fkine node (``cw1q<model>_node.py`` with ``~queue_size`` 1000) and
rotation_converter (``cw1q4_node.py``), and three load processes of its own (separate
interpreters, so that the load generators are not the bottleneck) for ``--duration`` seconds:

* a publisher of joint states at ``--rate`` Hz, one in ten malformed (NaN, empty, an arm joint
  missing, duplicate names, a position short), the valid ones with unique stamps and the arm
  joints in a changing order next to a gripper joint;
* a /tf checker: every message finite with unit quaternions, the frames and stamp of a valid joint
  state sent, each once, every 50th equal to an independent PyKDL chain of the DH table;
* a service client: quat2zyx / quat2rodrigues / rotmat2quat at ``--calls`` calls per second in
  total (two threads with persistent proxies), three calls in ten invalid (a zero or a NaN quaternion, a
  reflection), every answer checked against scipy and every rejection for its reason, a call
  taking longer than 10 s counted as a hang.

The resident memory (VmRSS) of both node processes is read at launch, after a warm-up
(min(10 s, duration / 6)) under load, every 10 s and at the end.  The report (text, and a JSON
line starting with ``SOAK_REPORT``) gives the messages sent, handled and lost, the calls made,
answered and rejected, the errors and the RSS figures.  Exit status 0 when both nodes are alive at
the end, no error occurred (a wrong or non-finite frame, too many missing frames, a wrong
answer or reason, a failed or hung call) and neither node's RSS grew by 5 MB or more from the warm-up to the end;
1 otherwise; 2 if the setup failed.  ROS 1 queues are bounded, so a process that stalls loses
messages: valid joint states without frames are counted, and only more than ``--max-lost`` (a
fraction, 1e-4) of them is an error.
"""
import argparse
import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np

GROWTH_LIMIT_MB = 5.0
CALL_TIMEOUT = 10.0
SAMPLE_PERIOD = 10.0


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=600.0, help="seconds of load (default 600)")
    p.add_argument("--model", choices=("5b", "5d"), default="5b", help="fkine model (default 5b)")
    p.add_argument("--rate", type=float, default=1000.0, help="joint states per second (1000)")
    p.add_argument("--calls", type=float, default=1000.0, help="service calls per second (1000)")
    p.add_argument("--seed", type=int, default=20241113, help="random seed")
    p.add_argument("--max-lost", type=float, default=1e-4,
                   help="fraction of valid joint states allowed to get no frames (1e-4)")
    p.add_argument("--json", help="also write the report to this file")
    p.add_argument("--worker", choices=("publisher", "tf", "services"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if not (args.duration > 0 and args.rate > 0 and args.calls > 0):
        p.error("--duration, --rate and --calls must be positive")
    if not 0 <= args.max_lost < 1:
        p.error("--max-lost must be a fraction in [0, 1)")
    return args


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mb(pid):
    """Resident set size of a process in MiB (VmRSS), or None if it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


class Counters:
    """Thread-safe counters and the first few error descriptions."""

    def __init__(self):
        self.lock = threading.Lock()
        self.values = {}
        self.errors = []

    def add(self, key, n=1):
        with self.lock:
            self.values[key] = self.values.get(key, 0) + n

    def error(self, key, text):
        with self.lock:
            self.values[key] = self.values.get(key, 0) + 1
            if len(self.errors) < 20:
                self.errors.append(text)

    def get(self, key):
        with self.lock:
            return self.values.get(key, 0)


# ------------------------------------------------------------------------------ joint states
# The publisher and the /tf checker are two processes.  Message k is a pure function of
# (seed, k), stamped STAMP0 + (k + 1) ms, so the checker regenerates what was sent from a stamp.

STAMP0_NS = 1_600_000_000 * 10 ** 9
MALFORMED = ("nan", "empty", "missing", "duplicate", "short")


def joint_state(model, seed, k):
    """(sensor_msgs/JointState number k, its arm readings, or None if it is malformed)."""
    import rospy
    from sensor_msgs.msg import JointState
    rng = np.random.default_rng([seed, 1, k])
    names = list(model.joint_names)
    q = [float(v) for v in rng.uniform(-math.pi, math.pi, model.n)]
    ns = STAMP0_NS + (k + 1) * 1_000_000
    msg = JointState()
    msg.header.stamp = rospy.Time(ns // 10 ** 9, ns % 10 ** 9)
    if k % 10 == 9:
        kind = MALFORMED[(k // 10) % len(MALFORMED)]
        msg.name, msg.position = names, list(q)
        if kind == "nan":
            msg.position[k % model.n] = math.nan
        elif kind == "empty":
            msg.name, msg.position = [], []
        elif kind == "missing":
            msg.name = names[:-1] + ["gripper_finger_joint_l"]
        elif kind == "duplicate":
            msg.name = names[:-1] + names[:1]
        else:
            msg.position = msg.position[:-1]
        return msg, None
    # the arm joints in a changing order, with a gripper joint: exercises the name lookup
    order = list(range(model.n)) if k % 7 else [int(i) for i in rng.permutation(model.n)]
    msg.name = [names[i] for i in order] + ["gripper_finger_joint_l"]
    msg.position = [q[i] for i in order] + [0.01]
    return msg, q


def publish_joint_states(model, rate, seed, duration, counters):
    import rospy
    from sensor_msgs.msg import JointState
    pub = rospy.Publisher("joint_states", JointState, queue_size=10_000, tcp_nodelay=True)
    return pub, lambda: _publish_loop(pub, model, rate, seed, duration, counters)


def _publish_loop(pub, model, rate, seed, duration, counters):
    period = 1.0 / rate
    start = time.perf_counter()
    k = 0
    while time.perf_counter() - start < duration:
        delay = start + k * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        msg, q = joint_state(model, seed, k)
        counters.add("joint_states_valid" if q is not None else "joint_states_malformed")
        pub.publish(msg)
        k += 1
    return time.perf_counter() - start


class TfChecker:
    """Checks every /tf message: finite, unit quaternions, the frames and stamp of a valid
    joint state sent, each once; every 50th against PyKDL."""

    def __init__(self, model, seed, counters):
        import rospy
        from tf2_msgs.msg import TFMessage
        self.model, self.seed, self.counters = model, seed, counters
        self.frames = [f"A{i + 1}" for i in range(model.n)]
        self.seen = set()
        self.last_arrival = time.monotonic()
        self.sub = rospy.Subscriber("/tf", TFMessage, self.on_tf, queue_size=None,
                                    buff_size=2 ** 24, tcp_nodelay=True)

    def on_tf(self, msg):
        self.last_arrival = time.monotonic()
        c = self.counters
        ts = msg.transforms
        for t in ts:
            p, r = t.transform.translation, t.transform.rotation
            values = (p.x, p.y, p.z, r.x, r.y, r.z, r.w)
            if not all(math.isfinite(v) for v in values):
                c.error("tf_non_finite", f"non-finite transform {t.child_frame_id}: {values}")
                return
            if abs(math.hypot(r.x, r.y, r.z, r.w) - 1.0) > 1e-12:
                c.error("tf_wrong", f"non-unit quaternion {t.child_frame_id}: {values[3:]}")
                return
        if [t.child_frame_id for t in ts] != self.frames:
            c.error("tf_wrong", f"unexpected frames {[t.child_frame_id for t in ts]}")
            return
        k, rest = divmod(ts[0].header.stamp.to_nsec() - STAMP0_NS, 1_000_000)
        k -= 1
        if rest or k < 0 or k % 10 == 9 or k in self.seen:
            c.error("tf_wrong", f"tf stamp {ts[0].header.stamp.to_nsec()} is not that of a valid "
                                "joint state sent, or came twice")
            return
        self.seen.add(k)
        c.add("joint_states_handled")
        if k % 50 == 0:
            _, q = joint_state(self.model, self.seed, k)
            for t, (pos, quat) in zip(ts, kdl_frames(self.model, q)):
                p, r = t.transform.translation, t.transform.rotation
                got = np.array([r.x, r.y, r.z, r.w])
                if got @ quat < 0:
                    got = -got
                if (np.abs(np.array([p.x, p.y, p.z]) - pos).max() > 1e-12
                        or np.abs(got - quat).max() > 1e-12):
                    c.error("tf_wrong", f"message {k}: {t.child_frame_id} differs from PyKDL")
                    return
            c.add("frames_checked_against_kdl")


def ranges(numbers):
    """[3, 4, 5, 9] -> ["3-5", "9"]."""
    out = []
    for v in numbers:
        if out and out[-1][1] == v - 1:
            out[-1][1] = v
        else:
            out.append([v, v])
    return [f"{a}-{b}" if a != b else str(a) for a, b in out]


def kdl_frames(model, q):
    import PyKDL
    f = PyKDL.Frame(PyKDL.Rotation(*model.base[:3, :3].ravel().tolist()),
                    PyKDL.Vector(*model.base[:3, 3].tolist()))
    out = []
    for i in range(model.n):
        theta = float(model.polarity[i]) * q[i] + float(model.offset[i]) + float(model.theta[i])
        f = f * PyKDL.Frame.DH(float(model.a[i]), float(model.alpha[i]), float(model.d[i]), theta)
        out.append((np.array([f.p[k] for k in range(3)]), np.array(f.M.GetQuaternion())))
    return out


# ------------------------------------------------------------------------------ services

class ServiceClient(threading.Thread):
    """One client thread: persistent proxies, `rate` calls per second, answers checked."""

    def __init__(self, index, rate, seed, counters, until):
        super().__init__(name=f"client-{index}", daemon=True)
        self.rate, self.counters, self.until = rate, counters, until
        self.rng = np.random.default_rng([seed, 100 + index])
        self.call_started = None
        self.current = None
        self.stop = threading.Event()

    def request(self, k):
        """(service, payload, expected rejection reason or None)."""
        rng = self.rng
        kind = k % 10
        if kind in (0, 1, 2):
            q = rng.normal(size=4) * 10.0 ** rng.uniform(-3, 3)
            return ("quat2zyx" if kind != 2 else "quat2rodrigues"), tuple(q.tolist()), None
        if kind in (3, 4, 5):
            from scipy.spatial.transform import Rotation
            R = Rotation.random(random_state=int(rng.integers(2 ** 31))).as_matrix()
            return "rotmat2quat", R.ravel().tolist(), None
        if kind == 6:
            return "quat2rodrigues", (5e-324, -5e-324, 0.0, 1e-323), None
        if kind == 7:
            return "quat2zyx", (0.0, -0.0, 0.0, 0.0), "zero norm"
        if kind == 8:
            return "quat2rodrigues", (math.nan, 0.0, 0.0, 1.0), "non-finite"
        R = np.eye(3)
        R[2, 2] = -1.0
        return "rotmat2quat", R.ravel().tolist(), "reflection"

    def check(self, service, payload, res):
        from scipy.spatial.transform import Rotation
        if service == "rotmat2quat":
            q = np.array([res.q.x, res.q.y, res.q.z, res.q.w])
            R = np.array(payload).reshape(3, 3)
            ok = (np.isfinite(q).all() and q[3] >= 0
                  and np.allclose(Rotation.from_quat(q).as_matrix(), R, rtol=0, atol=1e-12))
            return ok, q
        v = np.array([res.x.data, res.y.data, res.z.data])
        q = np.array(payload)
        q = q / np.abs(q).max()
        ref = Rotation.from_quat(q)
        if not np.isfinite(v).all():
            return False, v
        if service == "quat2zyx":
            got = (Rotation.from_euler("z", v[2]) * Rotation.from_euler("y", v[1])
                   * Rotation.from_euler("x", v[0]))
        else:
            got = Rotation.from_rotvec(v)
        return np.allclose(got.as_matrix(), ref.as_matrix(), rtol=0, atol=1e-12), v

    def run(self):
        import rospy
        from geometry_msgs.msg import Quaternion
        from std_msgs.msg import Float64MultiArray
        from cw1.srv import quat2rodrigues, quat2zyx, rotmat2quat
        c = self.counters
        try:
            proxies = {name: rospy.ServiceProxy(name, srv, persistent=True) for name, srv in
                       (("quat2zyx", quat2zyx), ("quat2rodrigues", quat2rodrigues),
                        ("rotmat2quat", rotmat2quat))}
            period = 1.0 / self.rate
            start = time.perf_counter()
            k = 0
            while not self.stop.is_set() and time.monotonic() < self.until:
                delay = start + k * period - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                service, payload, reason = self.request(k)
                arg = (Float64MultiArray(data=list(payload)) if service == "rotmat2quat"
                       else Quaternion(*payload))
                self.current = (service, payload)
                self.call_started = time.monotonic()
                c.add("calls")
                try:
                    res = proxies[service](arg)
                except rospy.ServiceException as exc:
                    text = str(exc)
                    if reason is None:
                        c.error("call_errors", f"{service}{payload} failed: {text}")
                    elif "service cannot process request: " not in text or reason not in text:
                        c.error("call_errors", f"{service}{payload}: wrong reason {text!r}")
                    else:
                        c.add("calls_rejected")
                else:
                    if reason is not None:
                        c.error("call_errors", f"{service}{payload} accepted, expected {reason}")
                    else:
                        ok, got = self.check(service, payload, res)
                        if ok:
                            c.add("calls_ok")
                        else:
                            c.error("call_errors", f"{service}{payload}: wrong answer {got}")
                self.call_started = None
                k += 1
            for p in proxies.values():
                p.close()
        except Exception as exc:  # reported as an error of the run, which then fails
            c.error("call_errors", f"{self.name} stopped: {exc!r}")


# ------------------------------------------------------------------------------ workers
# Each load runs in a process of its own (a rospy node), so that the load generators do not
# share one interpreter lock and the figures are the nodes', not the generator's.

def _connect(pub_or_sub_ready, node):
    import rosgraph
    import rospy
    master = rosgraph.Master(rospy.get_name())
    if not wait_until(lambda: _registered(master, node), 60):
        return False
    uri = master.lookupNode(node)
    return wait_until(lambda: pub_or_sub_ready(uri), 60)


def worker_publisher(args):
    import rospy
    from cw1.models import MODELS
    rospy.init_node("soak_joint_states", disable_signals=True)
    counters = Counters()
    pub, loop = publish_joint_states(MODELS[args.model], args.rate, args.seed, args.duration,
                                     counters)
    if not _connect(lambda uri: pub.get_num_connections() >= 1, f"/fkine_{args.model}"):
        return {"setup_error": "the fkine node did not subscribe"}
    print("READY", flush=True)
    elapsed = loop()
    sent = counters.get("joint_states_valid") + counters.get("joint_states_malformed")
    return {"joint_states": {
        "target_rate_hz": args.rate,
        "sent_valid": counters.get("joint_states_valid"),
        "sent_malformed": counters.get("joint_states_malformed"),
        "achieved_rate_hz": round(sent / elapsed, 1)}, "errors": {}, "first_errors": []}


def worker_tf(args):
    import rospy
    from cw1.models import MODELS
    rospy.init_node("soak_tf_check", disable_signals=True)
    counters = Counters()
    checker = TfChecker(MODELS[args.model], args.seed, counters)
    if not _connect(lambda uri: any(c.endpoint_id == uri for c in list(checker.sub.impl.connections)),
                    f"/fkine_{args.model}"):
        return {"setup_error": "no /tf connection to the fkine node"}
    print("READY", flush=True)
    # until the orchestrator says the publisher is done ("done <messages sent>" on stdin),
    # then until quiet
    line = sys.stdin.readline().split()
    sent = int(line[1]) if len(line) == 2 and line[1].isdigit() else 0
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and time.monotonic() - checker.last_arrival < 2.0:
        time.sleep(0.05)
    missing = [k for k in range(sent) if k % 10 != 9 and k not in checker.seen]
    return {"tf": {"handled": counters.get("joint_states_handled"),
                   "checked_against_kdl": counters.get("frames_checked_against_kdl"),
                   "lost_messages": ranges(missing)[:20]},
            "errors": {key: counters.get(key) for key in ("tf_non_finite", "tf_wrong")},
            "first_errors": list(counters.errors)}


def worker_services(args):
    import rospy
    rospy.init_node("soak_services", disable_signals=True)
    for name in ("quat2zyx", "quat2rodrigues", "rotmat2quat"):
        rospy.wait_for_service(name, timeout=60.0)
    counters = Counters()
    print("READY", flush=True)
    t0 = time.monotonic()
    until = t0 + args.duration
    clients = [ServiceClient(i, args.calls / 2.0, args.seed, counters, until) for i in range(2)]
    for c in clients:
        c.start()
    hung = None
    while any(c.is_alive() for c in clients) and hung is None:
        time.sleep(0.1)
        for c in clients:
            started = c.call_started
            if started is not None and time.monotonic() - started > CALL_TIMEOUT:
                hung = f"{c.name}: no answer for {CALL_TIMEOUT:.0f} s to {c.current}"
                counters.error("call_errors", hung)
                break
    elapsed = time.monotonic() - t0
    return {
        "services": {
            "target_rate_hz": args.calls,
            "calls": counters.get("calls"),
            "ok": counters.get("calls_ok"),
            "rejected": counters.get("calls_rejected"),
            "achieved_rate_hz": round(counters.get("calls") / min(elapsed, args.duration), 1),
        },
        "errors": {"call_errors": counters.get("call_errors")},
        "first_errors": list(counters.errors),
    }


class Child:
    """A child process whose output lines are collected by a thread."""

    def __init__(self, argv, env, log=None):
        self.proc = subprocess.Popen(argv, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=log if log else subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self.lines = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def result(self):
        for line in reversed(self.lines):
            if line.startswith("WORKER_RESULT "):
                return json.loads(line[len("WORKER_RESULT "):])
        return None

    def tell(self, line):
        """A line on the child's stdin (the tf checker waits for one)."""
        try:
            self.proc.stdin.write(line + "\n")
            self.proc.stdin.flush()
        except OSError:
            pass

    def stop(self):
        p = self.proc
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def wait_until(condition, timeout):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def run(args):
    import roslib.packages
    import rosgraph

    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    env = dict(os.environ, ROS_MASTER_URI=uri, ROS_IP="127.0.0.1")
    for key in ("ROS_HOSTNAME", "ROS_IPV6", "ROS_NAMESPACE"):   # keep the nodes on this master
        env.pop(key, None)
    log_dir = os.environ.get("ROS_LOG_DIR") or os.path.join(os.path.expanduser("~"), ".ros", "log")
    os.makedirs(log_dir, exist_ok=True)
    log_path = os.path.join(log_dir, f"soak-{port}.log")
    log = open(log_path, "w")
    children = []
    try:
        children.append(Child(["rosmaster", "--core", "-p", str(port)], env, log))
        master = rosgraph.Master("/soak", master_uri=uri)
        if not wait_until(lambda: _master_up(master), 30):
            print("soak: the master did not start", file=sys.stderr)
            return 2
        fkine_name = f"fkine_{args.model}"
        fkine = Child([roslib.packages.find_node("cw1", f"cw1q{args.model}_node.py")[0],
                       f"__name:={fkine_name}", "_queue_size:=1000"], env, log)
        converter = Child([roslib.packages.find_node("cw1", "cw1q4_node.py")[0],
                           "__name:=rotation_converter"], env, log)
        children += [fkine, converter]
        nodes = {fkine_name: fkine.proc, "rotation_converter": converter.proc}
        if not wait_until(lambda: _registered(master, "/" + fkine_name)
                          and _registered(master, "/rotation_converter"), 60):
            print("soak: the nodes did not start", file=sys.stderr)
            return 2
        rss = {name: {"launch": rss_mb(p.pid)} for name, p in nodes.items()}

        common = ["--duration", str(args.duration), "--model", args.model, "--rate", str(args.rate),
                  "--calls", str(args.calls), "--seed", str(args.seed)]
        me = [sys.executable, os.path.abspath(__file__)]
        workers = {}
        # the checker first, connected before anything is published
        for role in ("tf", "publisher", "services"):
            workers[role] = w = Child(me + ["--worker", role] + common, env, log)
            children.append(w)
            if role == "tf" and not wait_until(lambda: "READY" in w.lines or w.proc.poll() is not None, 120):
                print("soak: the tf checker did not start", file=sys.stderr)
                return 2
        load = (workers["publisher"], workers["services"])
        if not wait_until(lambda: all("READY" in w.lines or w.proc.poll() is not None for w in load), 120):
            print("soak: the load generators did not start", file=sys.stderr)
            return 2
        t0 = time.monotonic()
        warmup = min(10.0, args.duration / 6.0)
        samples = {name: [] for name in nodes}
        next_sample = t0 + warmup
        first = True
        while any(w.proc.poll() is None for w in load) and time.monotonic() - t0 < args.duration + 120:
            time.sleep(0.1)
            now = time.monotonic()
            if now >= next_sample and now - t0 <= args.duration:
                for name, p in nodes.items():
                    value = rss_mb(p.pid)
                    samples[name].append([round(now - t0, 1), value])
                    if first:
                        rss[name]["after_warmup"] = value
                first = False
                next_sample += SAMPLE_PERIOD
        workers["publisher"].reader.join(timeout=5)
        pub_result = workers["publisher"].result()
        n_sent = 0 if not pub_result or "joint_states" not in pub_result else (
            pub_result["joint_states"]["sent_valid"] + pub_result["joint_states"]["sent_malformed"])
        workers["tf"].tell(f"done {n_sent}")
        wait_until(lambda: workers["tf"].proc.poll() is not None, 30)
        for w in workers.values():
            if w.proc.poll() is None:
                w.stop()
            w.reader.join(timeout=5)
        elapsed = time.monotonic() - t0
        alive = {name: p.poll() is None for name, p in nodes.items()}
        for name, p in nodes.items():
            rss[name]["end"] = rss_mb(p.pid)
            values = [v for _, v in samples[name] if v is not None]
            values += [rss[name]["end"]] if rss[name]["end"] is not None else []
            rss[name]["max"] = max(values) if values else None
            a, b = rss[name].get("after_warmup"), rss[name]["end"]
            rss[name]["growth"] = None if a is None or b is None else round(b - a, 3)
            rss[name]["samples"] = samples[name]

        report = {"duration_s": round(min(elapsed, args.duration), 1), "model": args.model,
                  "errors": {}, "first_errors": [], "log": log_path}
        results = {}
        for role, w in workers.items():
            res = w.result()
            if res is None or "setup_error" in res:
                report["errors"][f"{role}_worker"] = 1
                report["first_errors"].append(
                    f"{role} worker: {res['setup_error'] if res else 'no result'} (see {log_path})")
                continue
            results[role] = res
            report["errors"].update(res["errors"])
            report["first_errors"] += res["first_errors"]
        if "services" in results:
            report["services"] = results["services"]["services"]
        if "publisher" in results and "tf" in results:
            js = dict(results["publisher"]["joint_states"])
            js.update(results["tf"]["tf"])
            js["lost"] = js["sent_valid"] - js["handled"]
            js["lost_allowed"] = int(args.max_lost * js["sent_valid"])
            report["joint_states"] = js
            # ROS 1 queues are bounded: a stalled process loses messages rather than memory.
            # A few lost frames are reported; more than --max-lost of them is an error.
            report["errors"]["tf_lost"] = int(js["lost"] > js["lost_allowed"])
            if js["lost"]:
                report["first_errors"].append(
                    f"{js['lost']} valid joint states got no frames (allowed {js['lost_allowed']}): "
                    f"message numbers {js['lost_messages']}")
        report["nodes_alive"] = alive
        # None while running; a negative number is the signal that ended the process
        report["nodes_exit_status"] = {name: p.poll() for name, p in nodes.items()}
        report["rss_mb"] = rss
        report["growth_limit_mb"] = GROWTH_LIMIT_MB
        growth_ok = all(r["growth"] is not None and r["growth"] < GROWTH_LIMIT_MB for r in rss.values())
        report["passed"] = bool(all(alive.values()) and growth_ok and not any(report["errors"].values())
                                and "joint_states" in report and "services" in report)
        print_report(report)
        if args.json:
            with open(args.json, "w") as f:
                json.dump(report, f, indent=2)
        return 0 if report["passed"] else 1
    finally:
        for c in reversed(children):
            c.stop()
        log.close()


def _master_up(master):
    import rosgraph
    try:
        master.getPid()
        return True
    except (OSError, rosgraph.MasterError):
        return False


def _registered(master, name):
    import rosgraph
    try:
        master.lookupNode(name)
        return True
    except (OSError, rosgraph.MasterError):
        return False


def print_report(r):
    empty = {"sent_valid": 0, "sent_malformed": 0, "achieved_rate_hz": 0, "target_rate_hz": 0,
             "lost_allowed": 0,
             "handled": 0, "lost": 0, "checked_against_kdl": 0, "calls": 0, "ok": 0, "rejected": 0}
    js, sv = r.get("joint_states", empty), r.get("services", empty)
    print(f"soak: {r['duration_s']} s, fkine model {r['model']}")
    print(f"  joint states: {js['sent_valid']} valid + {js['sent_malformed']} malformed sent "
          f"({js['achieved_rate_hz']}/s of {js['target_rate_hz']:.0f}), {js['handled']} handled, "
          f"{js['lost']} lost (allowed {js.get('lost_allowed', 0)}), "
          f"{js['checked_against_kdl']} checked against PyKDL")
    print(f"  services: {sv['calls']} calls ({sv['achieved_rate_hz']}/s of {sv['target_rate_hz']:.0f}), "
          f"{sv['ok']} answered correctly, {sv['rejected']} rejected with the right reason")
    print(f"  errors: {r['errors']}")
    for text in r["first_errors"]:
        print(f"    {text}")
    for name, m in r["rss_mb"].items():
        def fmt(v):
            return "-" if v is None else f"{v:.1f}"
        print(f"  RSS {name}: launch {fmt(m['launch'])} MB, after warm-up {fmt(m.get('after_warmup'))} MB, "
              f"end {fmt(m['end'])} MB, max {fmt(m['max'])} MB, growth {m['growth']} MB "
              f"(limit {r['growth_limit_mb']}); alive: {r['nodes_alive'][name]}"
              + ("" if r["nodes_alive"][name] else f" (exit status {r['nodes_exit_status'][name]})"))
    print(f"  result: {'PASS' if r['passed'] else 'FAIL'}")
    print("SOAK_REPORT " + json.dumps(r, separators=(",", ":")))
    sys.stdout.flush()


def main(argv=None):
    args = parse_args(argv)
    if args.worker:
        result = {"publisher": worker_publisher, "tf": worker_tf,
                  "services": worker_services}[args.worker](args)
        print("WORKER_RESULT " + json.dumps(result), flush=True)
        return 0
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
