"""Code shared by the cw1 benchmarks (scripts/bench/bench_*.py).

Timing, table printing, machine description, JSON output and the ROS process
plumbing (a private master on a free port, child environments, clean-up of
every process a benchmark started, CPU time of a process from /proc).

Benchmarks print figures; nothing here decides pass or fail.  Times are
wall-clock seconds from time.perf_counter unless a name says otherwise.
"""
import argparse
import atexit
import datetime
import importlib.util
import json
import os
import platform
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BENCH_DIR = REPO / "bench"

# The caller's ROS settings that would take a benchmark's nodes off its private loopback master
# (ROS_IPV6 makes rospy bind ::1, ROS_NAMESPACE moves every relative name).
CALLER_ROS_VARS = ("ROS_HOSTNAME", "ROS_IPV6", "ROS_NAMESPACE")

# Outside a sourced catkin environment, find the library and the ROS adapters in
# the source tree (appended, so a catkin devel space, which also carries cw1.srv,
# keeps precedence).
for _pkg, _where in (("cw1", REPO), ("cw1_ros", REPO / "src")):
    if importlib.util.find_spec(_pkg) is None:
        sys.path.append(str(_where))


# ----------------------------------------------------------------- arguments

def ros_executable(package, name):
    """The path of a ROS package's program `name` (catkin_find --libexec); SystemExit if absent."""
    out = subprocess.run(["catkin_find", "--first-only", "--libexec", package, name],
                         capture_output=True, text=True).stdout.strip()
    if not out or not os.access(out, os.X_OK):
        raise SystemExit(f"{name} of {package} not found (catkin_find --libexec {package} {name})")
    return out


def parser(description):
    """An ArgumentParser with the options every benchmark takes."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--quick", action="store_true",
                   help="small sizes: a few seconds, for smoke tests")
    p.add_argument("--out-dir", default=str(BENCH_DIR),
                   help="where the raw figures (<name>.json) go (default: %(default)s)")
    return p


# ------------------------------------------------------------------- machine

def _os_release():
    """PRETTY_NAME of /etc/os-release ("Debian GNU/Linux 12 (bookworm)"), or "unknown"."""
    try:
        with open("/etc/os-release") as fh:
            for line in fh:
                if line.startswith("PRETTY_NAME="):
                    return line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    return "unknown"


def machine_info():
    """Cores, CPU model, OS and the versions of Python and the numeric libraries."""
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "os": _os_release(),
        "cores": os.cpu_count(),
        "cpu": cpu,
        "kernel": platform.release(),
        "python": platform.python_version(),
        "python_executable": sys.executable,
    }
    for mod in ("numpy", "scipy"):
        try:
            info[mod] = __import__(mod).__version__
        except ImportError:
            info[mod] = None
    return info


def print_machine(info=None):
    info = info or machine_info()
    info["load_average_1min_at_start"] = load_average()
    print(f"machine: {info['cores']} cores, {info['cpu']}, Linux {info['kernel']}, "
          f"Python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}; "
          f"load average {info['load_average_1min_at_start']:.2f}")
    if info["load_average_1min_at_start"] > 0.5 * (info["cores"] or 1):
        print("note: the machine is busy with other work; figures (not ratios measured "
              "in turns) will be slower than on an idle machine")
    return info


# -------------------------------------------------------------------- timing

def time_call(fn, *args, min_time=0.2, repeat=5, number=None):
    """Seconds per call of fn(*args): median and minimum over `repeat` runs.

    Each run makes `number` calls (chosen so that one run lasts about
    `min_time` seconds when not given).  Returns a dict with per-call
    seconds `median`, `min` and the loop sizes.
    """
    if number is None:
        number, elapsed = 1, 0.0
        while True:
            t0 = time.perf_counter()
            for _ in range(number):
                fn(*args)
            elapsed = time.perf_counter() - t0
            if elapsed >= min_time / 4 or number >= 1 << 24:
                break
            number *= 4 if elapsed < min_time / 40 else 2
        number = max(1, int(number * min_time / max(elapsed, 1e-9)))
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn(*args)
        runs.append((time.perf_counter() - t0) / number)
    return {"median": statistics.median(runs), "min": min(runs),
            "number": number, "repeat": repeat}


def time_interleaved(fns, min_time=0.2, repeat=7, number=None, warmup=False):
    """Seconds per call of each zero-argument callable in `fns` (a dict label -> fn).

    The callables are timed in turns (round r times every callable once), so a
    slow phase of a shared machine hits all of them alike and their ratios
    stay meaningful.  Each callable runs `number` times per round (chosen from
    min_time when None); with warmup, once more untimed just before, so that a
    large batch call is timed with its memory already mapped, as in a program
    that calls it repeatedly.  Returns {label: {"median", "min", "number", "repeat"}}.
    """
    if number is None:
        loops = {k: time_call(fn, min_time=min_time / 4, repeat=1)["number"] * 4
                 for k, fn in fns.items()}
    else:
        loops = {k: number for k in fns}
    runs = {k: [] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            n = loops[k]
            if warmup:
                fn()
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            runs[k].append((time.perf_counter() - t0) / n)
    return {k: {"median": statistics.median(v), "min": min(v), "number": loops[k],
                "repeat": repeat} for k, v in runs.items()}


def load_average():
    """The 1-minute load average (other work on the machine skews every figure)."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def percentile(values, pct):
    """The pct-th percentile (linear interpolation) of a non-empty sequence."""
    vals = sorted(values)
    if not vals:
        return float("nan")
    k = (len(vals) - 1) * pct / 100.0
    lo = int(k)
    hi = min(lo + 1, len(vals) - 1)
    return vals[lo] + (vals[hi] - vals[lo]) * (k - lo)


def summary(values):
    """Median, p99, max and count of a sequence of numbers."""
    return {"n": len(values), "median": percentile(values, 50),
            "p99": percentile(values, 99), "max": max(values) if values else float("nan")}


# ------------------------------------------------------------------- formats

def us(seconds, digits=2):
    return f"{seconds * 1e6:.{digits}f}"


def ms(seconds, digits=2):
    return f"{seconds * 1e3:.{digits}f}"


def rate(per_second):
    """A rate with an SI prefix: 2.51e6 -> '2.51 M'."""
    for div, unit in ((1e9, " G"), (1e6, " M"), (1e3, " k")):
        if abs(per_second) >= div:
            return f"{per_second / div:.3g}{unit}"
    return f"{per_second:.3g}"


def ratio(value, anchor, digits=2):
    if not anchor or value != value or anchor != anchor:
        return "-"
    return f"{value / anchor:.{digits}f}x"


# -------------------------------------------------------------------- tables

class Table:
    """A titled table, printed as a Markdown pipe table (rendered into docs/performance.md by make docs)."""

    def __init__(self, title, columns, note=None):
        self.title = title
        self.columns = list(columns)
        self.rows = []
        self.note = note

    def add(self, *cells):
        if len(cells) != len(self.columns):
            raise ValueError(f"row has {len(cells)} cells, table {self.title!r} has "
                             f"{len(self.columns)} columns")
        self.rows.append([str(c) for c in cells])

    def render(self):
        widths = [max(len(c), *(len(r[i]) for r in self.rows)) if self.rows else len(c)
                  for i, c in enumerate(self.columns)]
        lines = [f"### {self.title}", ""]
        lines.append("| " + " | ".join(c.ljust(w) for c, w in zip(self.columns, widths)) + " |")
        lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
        for r in self.rows:
            lines.append("| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |")
        if self.note:
            lines += ["", self.note]
        return "\n".join(lines)

    def print(self):
        print()
        print(self.render(), flush=True)

    def as_dict(self):
        return {"title": self.title, "columns": self.columns, "rows": self.rows,
                "note": self.note}


def save_json(name, payload, out_dir=BENCH_DIR):
    """Write the raw figures to <out_dir>/<name>.json; returns the path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.json"
    with open(path, "w") as fh:
        json.dump(payload, fh, indent=1, default=float)
    print(f"\nraw figures: {path}")
    return path


# ----------------------------------------------------------- processes / ROS

_CHILDREN = []


def _kill_children():
    """Terminate every process group this benchmark started (newest first)."""
    while _CHILDREN:
        proc = _CHILDREN.pop()
        stop_process(proc)


def stop_process(proc, timeout=5.0):
    """SIGINT, then SIGTERM, then SIGKILL the process group of proc (started by spawn)."""
    if proc.poll() is None:
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.wait(wait)
                break
            except subprocess.TimeoutExpired:
                continue
    else:
        # the leader exited; children it left in its group must go too
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    if proc in _CHILDREN:
        _CHILDREN.remove(proc)


def _on_signal(signum, _frame):
    raise SystemExit(128 + signum)


atexit.register(_kill_children)
for _sig in (signal.SIGTERM, signal.SIGHUP):
    signal.signal(_sig, _on_signal)


def spawn(cmd, env=None, log=None, cwd="/tmp"):
    """Start cmd in its own process group; it is killed when the benchmark ends."""
    out = open(log, "wb") if log else subprocess.DEVNULL
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=out, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    _CHILDREN.append(proc)
    return proc


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_times(pid):
    """(utime, stime) of a process (all its threads), seconds, from /proc/<pid>/stat."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    # fields[0] is the state (field 3); utime, stime are fields 14 and 15
    tick = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tick, int(fields[12]) / tick


def machine_busy_seconds():
    """CPU seconds all cores spent in processes (user, nice, system) and steal, since boot.

    Interrupt and softirq time (loopback network traffic among it) is left out:
    the kernel does not charge it to the process that caused it.
    """
    with open("/proc/stat") as fh:
        fields = fh.readline().split()[1:]
    user, nice, system, _idle, _iowait, _irq, _softirq, steal = (int(v) for v in fields[:8])
    return (user + nice + system + steal) / os.sysconf("SC_CLK_TCK")


def group_cpu_seconds(pgids):
    """utime + stime summed over every live process whose process group is in pgids."""
    total = 0.0
    tick = os.sysconf("SC_CLK_TCK")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) in pgids:          # field 5: pgrp
            total += (int(fields[11]) + int(fields[12])) / tick
    return total


def cpu_seconds(pid):
    """utime + stime of a process (all its threads), seconds, from /proc/<pid>/stat."""
    return sum(cpu_times(pid))


def _stat_fields(pid):
    with open(f"/proc/{pid}/stat") as fh:
        return fh.read().rsplit(")", 1)[1].split()


def _children_of(ppid):
    """Pids of the live processes whose parent is ppid."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if int(_stat_fields(entry)[1]) == ppid:      # field 4: ppid
                    pids.append(int(entry))
            except OSError:
                continue
    return pids


def _alive_child_of(pid, ppid):
    """True while pid runs and is still (or, orphaned, was) the child of ppid."""
    try:
        fields = _stat_fields(pid)
    except OSError:
        return False
    return fields[0] != "Z" and int(fields[1]) in (ppid, 1)


class RosMaster:
    """A private ROS master (roscore) on a free loopback port, for one benchmark.

    Use as a context manager.  `env` is the environment for child processes
    (ROS_MASTER_URI, ROS_IP=127.0.0.1, a private ROS_HOME for logs); `activate()`
    points this process at the master so that rospy.init_node can follow.
    """

    def __init__(self, timeout=20.0):
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.home = tempfile.mkdtemp(prefix="cw1_bench_ros_")
        self.env = dict(os.environ)
        self.env.update(ROS_MASTER_URI=self.uri, ROS_IP="127.0.0.1", ROS_HOME=self.home,
                        ROS_LOG_DIR=os.path.join(self.home, "log"))
        for key in CALLER_ROS_VARS:
            self.env.pop(key, None)
        self.timeout = timeout
        self.proc = None
        self.child_pids = []

    def __enter__(self):
        self.proc = spawn(["roscore", "-p", str(self.port)], env=self.env,
                          log=os.path.join(self.home, "roscore.out"))
        import rosgraph
        deadline = time.monotonic() + self.timeout
        while True:
            try:
                if rosgraph.Master("/cw1_bench", master_uri=self.uri).is_online():
                    # rosout registers shortly after the master is up
                    break
            except Exception:  # noqa: BLE001 - any failure means "not up yet"
                pass
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"roscore -p {self.port} did not come up "
                                   f"(see {self.home}/roscore.out)")
            time.sleep(0.05)
        # roscore starts rosmaster and rosout in sessions of their own: note their pids,
        # so that they can be accounted for and stopped even if roscore dies first
        self.wait_for(self._rosout_up, "rosout to register", timeout=self.timeout)
        self.child_pids = _children_of(self.proc.pid)
        return self

    def _rosout_up(self):
        try:
            self.master().lookupNode("/rosout")
            return True
        except Exception:  # noqa: BLE001
            return False

    def activate(self):
        """Make this process use the master (call before rospy.init_node)."""
        for key in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME", "ROS_LOG_DIR"):
            os.environ[key] = self.env[key]
        for key in CALLER_ROS_VARS:
            os.environ.pop(key, None)

    def master(self):
        import rosgraph
        return rosgraph.Master("/cw1_bench", master_uri=self.uri)

    def master_pid(self):
        """Process id of the rosmaster (a child of roscore)."""
        return int(self.master().getPid())

    def wait_for(self, predicate, what, timeout=20.0, poll=0.02):
        """Poll predicate() until true; RuntimeError naming `what` on timeout."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise RuntimeError(f"timed out after {timeout:.0f} s waiting for {what}")
            time.sleep(poll)

    def has_service(self, name):
        try:
            self.master().lookupService(name)
            return True
        except Exception:  # noqa: BLE001
            return False

    def publishers(self, topic):
        pubs, _, _ = self.master().getSystemState()
        for t, nodes in pubs:
            if t == topic:
                return list(nodes)
        return []

    def subscribers(self, topic):
        _, subs, _ = self.master().getSystemState()
        for t, nodes in subs:
            if t == topic:
                return list(nodes)
        return []

    def __exit__(self, exc_type, *exc):
        _kill_children()
        for pid in self.child_pids:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                if not _alive_child_of(pid, self.proc.pid):
                    break
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    break
                time.sleep(0.5)
        if exc_type is None:
            shutil.rmtree(self.home, ignore_errors=True)   # logs are kept after a failure
        return False


def python_exe():
    """The interpreter to run child Python processes with (this one)."""
    return sys.executable


def node_command(script):
    """Command that runs one of the package's node programs (src/<script>) directly
    with this interpreter, so the child's pid is the node's own."""
    src = REPO / "src" / script
    return [python_exe(), str(src)]


def set_timer_slack_ns(ns=1000):
    """Ask the kernel for tight sleeps (PR_SET_TIMERSLACK) in this process; best effort."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(29, int(ns), 0, 0, 0)  # PR_SET_TIMERSLACK = 29
    except Exception:  # noqa: BLE001 - not essential
        pass
