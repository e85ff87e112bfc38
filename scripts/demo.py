#!/usr/bin/python3
"""The youBot forward-kinematics demo, headless: ``make demo`` (or ``python scripts/demo.py`` in env.sh).

It runs ``roslaunch cw1 cw1q5d.launch`` (bundled bag in a loop, fkine_5d, robot_state_publisher,
rviz) on a private ROS master (a free port) with rviz drawing into its own Xvfb server (a free
display number), records the tf frames A1..A5 the node broadcasts for one whole pass of the bag,
and writes into ``demo/`` (next to this script's package root):

* ``rviz.png``        screenshot of rviz mid-motion: the arm model and the frames A1..A5
* ``a5_path.png``     the path of A5 (the end-effector frame) over the bag, as broadcast on /tf
* ``tf_frames.png``   the tf tree (tf2_tools view_frames; also ``tf_frames.pdf`` and ``.gv``)
* ``sliders.png``     screenshot of ``roslaunch cw1 cw1q5d.launch gui:=true``: rviz with the
                      joint-slider window beside it, the arm at the sliders' start pose
* ``log/``            the ROS logs of the run

and prints a table of A1..A5 at a few bag times, with the distance of A5 from arm_link_ee
(robot_state_publisher's end-effector frame) at the same stamps.  Then it stops that launch
and runs the slider mode on a second Xvfb (wider, for both windows) and master for
``sliders.png``.  Everything it started is stopped at the end, also on an error or Ctrl-C.  It
gives up after DEADLINE_S seconds.

Needs Xvfb (apt: xvfb), Pillow with XCB support (apt: python3-pil) for the screenshots, graphviz
(apt: graphviz) for the tf tree, matplotlib (apt: python3-matplotlib) for the plot, xdotool
(apt: xdotool) to find and place the slider window.
"""
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "demo"
BAG = ROOT / "data" / "youbot_5d.bag"
LAUNCH = ("cw1", "cw1q5d.launch")
FRAMES = ("A1", "A2", "A3", "A4", "A5")
BASE = "base_link"
EE = "arm_link_ee"
RSP_LAST = "arm_link_5"     # robot_state_publisher's last joint-driven frame
SCREEN = "1280x800x24"
#: Bag time [s] of the screenshot: a pose in which all five frames stand apart.
SHOT_AT = 15.5
#: Bag times [s] of the table rows.
TABLE_AT = (2.0, 8.0, 14.0, 20.0)
#: Wall time [s] after rviz has come up before the screenshot may be taken (first renders).
RVIZ_WARMUP_S = 5.0
#: Screen of the slider screenshot: rviz (1280 x 800, its configuration) and the slider window.
SLIDERS_SCREEN = "1600x800x24"
SLIDERS_LAUNCH = ("cw1", "cw1q5d.launch", "gui:=true")
SLIDER_WINDOW_CLASS = "joint_state_publisher_gui"
DEADLINE_S = 170.0


class DemoError(RuntimeError):
    """The demo could not finish; the message says why."""


def free_port():
    """A TCP port on 127.0.0.1 that is free now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def descendants(pid):
    """PIDs of all living descendants of ``pid`` (from /proc)."""
    children = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        ppid = int(stat[stat.rindex(")") + 2:].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


class Processes:
    """The processes the demo started; ``stop_all`` ends them (and their descendants) by PID."""

    def __init__(self):
        self.procs = []        # (name, Popen, stop signal)
        self.known = set()     # descendant PIDs seen while running

    def start(self, name, args, stop_signal=signal.SIGTERM, **kwargs):
        proc = subprocess.Popen(args, start_new_session=True, **kwargs)
        self.procs.append((name, proc, stop_signal))
        return proc

    def remember_descendants(self):
        for _, proc, _ in self.procs:
            if proc.poll() is None:
                self.known.update(descendants(proc.pid))

    def stop_all(self):
        self.remember_descendants()
        for name, proc, sig in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(sig)
                try:
                    proc.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=5)
        for pid in self.known:      # nodes that outlived their launcher
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def start_xvfb(procs, screen=SCREEN):
    """Start Xvfb on a free display (it picks the number itself); returns ":N"."""
    if shutil.which("Xvfb") is None:
        raise DemoError("Xvfb not found (Debian package: xvfb)")
    rfd, wfd = os.pipe()
    try:
        proc = procs.start("Xvfb", ["Xvfb", "-displayfd", str(wfd), "-screen", "0", screen,
                                    "-nolisten", "tcp", "-noreset"],
                           pass_fds=(wfd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(wfd)
        wfd = -1
        number = b""
        deadline = time.monotonic() + 15
        while not number.endswith(b"\n"):
            ready, _, _ = select.select([rfd], [], [], max(0.0, deadline - time.monotonic()))
            chunk = os.read(rfd, 16) if ready else b""
            if not chunk:
                raise DemoError(f"Xvfb did not report its display number (exit status {proc.poll()})")
            number += chunk
    finally:
        os.close(rfd)
        if wfd >= 0:
            os.close(wfd)
    return ":" + number.decode().strip()


def bag_stamps(path):
    """Header stamps [ns] of the /joint_states messages of the bag, in order."""
    import rosbag
    with rosbag.Bag(str(path)) as bag:
        return [msg.header.stamp.to_nsec() for _, msg, _ in bag.read_messages(topics=["/joint_states"])]


class Recorder:
    """Keeps every base_link -> A1..A5 transform seen on /tf, by child frame and stamp [ns],
    and the stamps at which robot_state_publisher sent the arm's last joint frame."""

    def __init__(self):
        self.lock = threading.Lock()
        self.frames = {name: {} for name in FRAMES}
        self.rsp_stamps = set()
        self.latest_ns = None

    def callback(self, msg):
        with self.lock:
            for t in msg.transforms:
                if t.header.frame_id == BASE and t.child_frame_id in self.frames:
                    p = t.transform.translation
                    stamp = t.header.stamp.to_nsec()
                    self.frames[t.child_frame_id][stamp] = (p.x, p.y, p.z)
                    if t.child_frame_id == FRAMES[-1]:
                        self.latest_ns = stamp
                elif t.child_frame_id == RSP_LAST:
                    self.rsp_stamps.add(t.header.stamp.to_nsec())

    def snapshot(self):
        with self.lock:
            return {k: dict(v) for k, v in self.frames.items()}, set(self.rsp_stamps), self.latest_ns


def rviz_is_up(master):
    """True once a node named */rviz subscribes to /tf."""
    _, subscribers, _ = master.getSystemState()
    for topic, nodes in subscribers:
        if topic == "/tf" and any(n.endswith("/rviz") for n in nodes):
            return True
    return False


def grab_screen(display, path):
    from PIL import ImageGrab
    image = ImageGrab.grab(xdisplay=display)
    image.save(str(path))
    return image.size


def plot_path(times, xyz, path, ee_err_max):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    xyz = np.asarray(xyz)
    fig = plt.figure(figsize=(11, 4.8), dpi=110)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], lw=1.0, color="0.6")
    sc = ax.scatter(xyz[::5, 0], xyz[::5, 1], xyz[::5, 2], c=times[::5], cmap="viridis", s=6)
    ax.scatter([0], [0], [0], color="k", marker="^", s=30, label="base_link origin")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    span = max(np.ptp(xyz[:, 0]), np.ptp(xyz[:, 1]), np.ptp(xyz[:, 2])) / 2
    mid = (xyz.max(axis=0) + xyz.min(axis=0)) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_zlim(max(0.0, mid[2] - span), mid[2] + span)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("A5 origin in base_link", fontsize=10)
    fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.12, label="bag time [s]")
    ax2 = fig.add_subplot(1, 2, 2)
    for k, (name, colour) in enumerate(zip("xyz", ("tab:red", "tab:green", "tab:blue"))):
        ax2.plot(times, xyz[:, k], color=colour, label=name)
    ax2.set_xlabel("bag time [s]")
    ax2.set_ylabel("position [m]")
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc="upper right", fontsize=8)
    ax2.set_title(f"A5 vs time ({len(times)} stamps; max |A5 - arm_link_ee| = {ee_err_max:.1e} m)",
                  fontsize=10)
    fig.suptitle("End-effector frame A5 broadcast by fkine_5d while the bundled bag plays", fontsize=11)
    fig.tight_layout()
    fig.savefig(str(path))
    plt.close(fig)


def run(procs, t_start, runtime_dir):
    waiting_for = []

    def remaining():
        left = DEADLINE_S - (time.monotonic() - t_start)
        if left <= 0:
            raise DemoError(f"gave up after {DEADLINE_S:.0f} s, still waiting for: "
                            + (", ".join(waiting_for) or "the ROS master"))
        return left

    stamps = bag_stamps(BAG)
    if len(stamps) < 2:
        raise DemoError(f"{BAG}: no /joint_states messages")
    t0 = stamps[0]
    period_ns = stamps[-1] - stamps[0] + (stamps[1] - stamps[0])
    wanted = set(stamps)

    def stamp_at(seconds):
        return min(stamps, key=lambda s: abs(s - t0 - seconds * 1e9))

    index_of = {s: i for i, s in enumerate(stamps)}
    table_idx = [index_of[stamp_at(s)] for s in TABLE_AT]

    OUT.mkdir(exist_ok=True)
    logdir = OUT / "log"
    shutil.rmtree(logdir, ignore_errors=True)
    logdir.mkdir()
    display = start_xvfb(procs)
    port = free_port()
    env = dict(os.environ)
    env.update(DISPLAY=display, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               LIBGL_ALWAYS_SOFTWARE="1", XDG_RUNTIME_DIR=runtime_dir, ROS_LOG_DIR=str(logdir))
    env.pop("ROS_HOSTNAME", None)
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_LOG_DIR")})
    os.environ.pop("ROS_HOSTNAME", None)
    print(f"demo: Xvfb on {display}, ROS master on port {port}; roslaunch {' '.join(LAUNCH)}", flush=True)
    with open(logdir / "roslaunch.out", "wb") as out:
        launcher = procs.start("roslaunch", ["roslaunch", "-p", str(port), *LAUNCH, f"bag:={BAG}"],
                    stop_signal=signal.SIGINT, env=env, stdout=out, stderr=subprocess.STDOUT,
                    cwd=runtime_dir)

    import rosgraph
    master = rosgraph.Master("/cw1_demo")
    while True:
        if launcher.poll() is not None:
            raise DemoError(f"roslaunch ended (status {launcher.returncode}), see {logdir}/roslaunch.out")
        try:
            if master.getParam("/use_sim_time"):
                break
        except (OSError, rosgraph.MasterException):   # master not up yet, or the parameter not set yet
            pass
        time.sleep(0.1)
        remaining()

    import roslib.packages
    import rospy
    import tf2_ros
    from tf2_msgs.msg import TFMessage

    rospy.init_node("cw1_demo", disable_signals=True)
    recorder = Recorder()
    rospy.Subscriber("/tf", TFMessage, recorder.callback, queue_size=100)
    buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
    listener = tf2_ros.TransformListener(buffer)

    shot_path = OUT / "rviz.png"
    shot_taken = False
    rviz_up_at = None
    viewer = None
    ee = {}                       # stamp -> arm_link_ee position (table rows and error check)
    ee_err = []                   # |A5 - arm_link_ee| at sampled stamps
    # arm_link_ee is looked up in a tf2 buffer, which a looping bag clears at every restart:
    # sample stamps away from the ends of the bag, and stop listening once they are all in.
    # robot_state_publisher may skip a message (its queue holds one): each sample is the first
    # stamp from its target on that both nodes broadcast, so the buffer need not interpolate.
    targets = sorted(set(range(25, len(stamps) - 25, 60)) | set(table_idx))
    chosen = {}                   # target index -> stamp compared
    tmp_frames = Path(runtime_dir) / "view_frames"
    tmp_frames.mkdir()
    while True:
        remaining()
        if launcher.poll() is not None:
            raise DemoError(f"roslaunch ended (status {launcher.returncode}), see {logdir}/roslaunch.out")
        procs.remember_descendants()
        frames, rsp_stamps, latest = recorder.snapshot()
        if latest is not None and viewer is None:
            found = roslib.packages.find_node("tf2_tools", "view_frames.py")
            if not found:
                raise DemoError("tf2_tools view_frames.py not found (Debian package: tf2-tools)")
            viewer = procs.start("view_frames", [sys.executable, found[0]], env=env, cwd=tmp_frames,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for target in targets:
            if target in chosen:
                continue
            for stamp in stamps[target:target + 10]:
                t = rospy.Time(nsecs=stamp)
                if (stamp in frames[FRAMES[-1]] and stamp in rsp_stamps
                        and buffer.can_transform(BASE, EE, t)):
                    p = buffer.lookup_transform(BASE, EE, t).transform.translation
                    ee[stamp] = (p.x, p.y, p.z)
                    a5 = frames[FRAMES[-1]][stamp]
                    ee_err.append(sum((u - v) ** 2 for u, v in zip(a5, ee[stamp])) ** 0.5)
                    chosen[target] = stamp
                    break
        if listener is not None and len(chosen) == len(targets):
            listener.unregister()
            listener = None
        if rviz_up_at is None and rviz_is_up(master):
            rviz_up_at = time.monotonic()
        if (not shot_taken and rviz_up_at is not None and latest is not None
                and time.monotonic() - rviz_up_at >= RVIZ_WARMUP_S):
            phase = ((latest - t0) % period_ns) / 1e9
            if 0.0 <= phase - SHOT_AT < 0.2:
                size = grab_screen(display, shot_path)
                shot_taken = True
                print(f"demo: screenshot at bag time {phase:.2f} s ({size[0]}x{size[1]})", flush=True)
        have_all = wanted <= set(frames[FRAMES[-1]]) and all(
            set(chosen.values()) <= set(frames[name]) for name in FRAMES)
        viewer_done = viewer is not None and viewer.poll() is not None
        waiting_for[:] = [what for what, done in (
            (f"A5 at {len(wanted - set(frames[FRAMES[-1]]))} bag stamps", have_all),
            ("the screenshot", shot_taken), ("view_frames", viewer_done),
            (f"{EE} at {len(targets) - len(chosen)} stamps", len(chosen) == len(targets))) if not done]
        if not waiting_for:
            break
        time.sleep(0.05)

    # the tf tree
    gv = tmp_frames / "frames.gv"
    if viewer.returncode != 0 or not gv.exists():
        raise DemoError(f"view_frames failed (status {viewer.returncode})")
    shutil.copy(gv, OUT / "tf_frames.gv")
    if (tmp_frames / "frames.pdf").exists():
        shutil.copy(tmp_frames / "frames.pdf", OUT / "tf_frames.pdf")
    if shutil.which("dot"):
        subprocess.run(["dot", "-Tpng", "-Gdpi=80", str(gv), "-o", str(OUT / "tf_frames.png")],
                       check=True, timeout=30)

    frames, _, _ = recorder.snapshot()
    a5 = frames[FRAMES[-1]]
    times = [(s - t0) / 1e9 for s in stamps]
    plot_path(times, [a5[s] for s in stamps], OUT / "a5_path.png", max(ee_err))

    print()
    print(f"Frames A1..A5 in {BASE} [m] broadcast by fkine_5d at bag times (header stamps from the bag):")
    header = "  t [s] " + "".join(f"{name:>27s}" for name in FRAMES) + "   |A5-ee| [m]"
    print(header)
    for stamp in (chosen[i] for i in table_idx):
        cells = "".join("   ({:6.3f} {:6.3f} {:6.3f})".format(*frames[name][stamp]) for name in FRAMES)
        err = sum((u - v) ** 2 for u, v in zip(a5[stamp], ee[stamp])) ** 0.5
        print(f"{(stamp - t0) / 1e9:7.2f} {cells}   {err:9.1e}")
    print(f"A5 vs {EE} (robot_state_publisher) at {len(ee_err)} stamps: max distance {max(ee_err):.2e} m")
    rospy.signal_shutdown("demo finished")
    launcher.send_signal(signal.SIGINT)
    try:
        launcher.wait(timeout=20)
    except subprocess.TimeoutExpired:
        pass                    # stop_all ends it
    waiting_for[:] = ["rviz and the slider window of the gui launch"]
    sliders_shot(procs, runtime_dir, logdir, remaining)


def xdotool(env, *args):
    """stdout of one xdotool command (apt: xdotool)."""
    return subprocess.run(["xdotool", *args], env=env, capture_output=True, text=True,
                          timeout=10).stdout.split()


def sliders_shot(procs, runtime_dir, logdir, remaining):
    """``roslaunch cw1 cw1q5d.launch gui:=true`` on its own Xvfb and master -> demo/sliders.png."""
    import rosgraph

    if shutil.which("xdotool") is None:
        raise DemoError("xdotool not found (Debian package: xdotool)")
    display = start_xvfb(procs, SLIDERS_SCREEN)
    port = free_port()
    env = dict(os.environ)
    env.update(DISPLAY=display, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               LIBGL_ALWAYS_SOFTWARE="1", XDG_RUNTIME_DIR=runtime_dir, ROS_LOG_DIR=str(logdir))
    env.pop("ROS_HOSTNAME", None)
    print(f"demo: Xvfb on {display}, ROS master on port {port}; roslaunch {' '.join(SLIDERS_LAUNCH)}",
          flush=True)
    with open(logdir / "roslaunch_sliders.out", "wb") as out:
        launcher = procs.start("roslaunch sliders", ["roslaunch", "-p", str(port), *SLIDERS_LAUNCH],
                               stop_signal=signal.SIGINT, env=env, stdout=out,
                               stderr=subprocess.STDOUT, cwd=runtime_dir)
    master = rosgraph.Master("/cw1_demo", master_uri=env["ROS_MASTER_URI"])
    rviz_up_at, window = None, None
    while True:
        remaining()
        if launcher.poll() is not None:
            raise DemoError(f"roslaunch ended (status {launcher.returncode}), see "
                            f"{logdir}/roslaunch_sliders.out")
        procs.remember_descendants()
        if rviz_up_at is None:
            try:
                if rviz_is_up(master):
                    rviz_up_at = time.monotonic()
            except (OSError, rosgraph.MasterException):   # master not up yet
                pass
        if window is None:
            found = xdotool(env, "search", "--onlyvisible", "--class", SLIDER_WINDOW_CLASS)
            if found:
                window = found[0]
                # no window manager on Xvfb: place it right of rviz's 1280 x 800 window
                xdotool(env, "windowmove", window, "1288", "0")
                xdotool(env, "windowsize", window, "308", "560")
        if window is not None and rviz_up_at is not None \
                and time.monotonic() - rviz_up_at >= RVIZ_WARMUP_S:
            break
        time.sleep(0.1)
    size = grab_screen(display, OUT / "sliders.png")
    print(f"demo: slider screenshot ({size[0]}x{size[1]})", flush=True)


def main():
    t_start = time.monotonic()
    procs = Processes()

    def terminate(signum, _frame):
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):   # one is enough: clean up
            signal.signal(sig, signal.SIG_IGN)
        raise KeyboardInterrupt(f"signal {signum}")

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, terminate)
    status = 0
    runtime_dir = tempfile.mkdtemp(prefix="cw1_demo_")
    try:
        run(procs, t_start, runtime_dir)
    except DemoError as exc:
        print(f"demo: FAILED: {exc}", file=sys.stderr)
        status = 1
    except KeyboardInterrupt:
        print("demo: interrupted", file=sys.stderr)
        status = 130
    finally:
        procs.stop_all()
        shutil.rmtree(runtime_dir, ignore_errors=True)
    if status == 0:
        print()
        print(f"demo: done in {time.monotonic() - t_start:.1f} s; files in {OUT}/:")
        for name in ("rviz.png", "a5_path.png", "tf_frames.png", "tf_frames.pdf", "tf_frames.gv",
                     "sliders.png", "log/"):
            path = OUT / name
            if path.exists():
                size = f"{path.stat().st_size:>9d} bytes" if path.is_file() else "directory"
                print(f"  {path}  ({size})")
    return status


if __name__ == "__main__":
    sys.exit(main())
