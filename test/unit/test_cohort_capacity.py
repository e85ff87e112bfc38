"""The capacity of a sandbox: sizes and words, the cgroup file systems, the checker's result channel.

* sizes as flags give them and as pages say them, and the words of each limit;
* /proc/self/mountinfo and /proc/self/cgroup read for the cgroup file systems and the grader's
  own cgroups (this machine's layout, Debian 12's, a container's bind of a part of the tree);
* cgroup v2 against a tree the test lays out (a folder with the files a v2 cgroup has): where the
  grading's cgroup is made (the grader's own, else the nearest above with memory and pids for its
  children), the limits written, a real process put in a group by the run's first shell, the
  events read as the limit reached, the process killed; a run of the Runner stopped at a limit
  the test writes into the events, its checker asked to stop and its result channel read; the
  same for systemd scopes through a stand-in systemd-run; the reasons where none can be had;
* the work folder's size (hard links once, sparse files by their blocks) and a run stopped when
  it writes past its disk limit;
* what came through a checker's result channel; the bold line of summary.md and index.html
  without a cgroup;
* the result channel cannot be opened by a process of the same user once the checker protected
  it (prctl PR_SET_DUMPABLE 0), and can without that (the control).

The real cgroups of this machine (cgroup v1's memory and pids as root) are used by
test/ros/grade_cohort_capacity.test.
"""
import html
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from cw1.cohort import index_page, limits, results, summary_md
from cw1.cohort.limits import MIB, Capacity, format_size, parse_size
from cw1_ros.cohort import capacity, sandbox

REPO = Path(__file__).resolve().parents[2]

MOUNTINFO_HYBRID = """\
24 30 0:22 / /sys rw,nosuid,nodev,noexec,relatime shared:7 - sysfs sysfs rw
25 24 0:23 / /sys/fs/cgroup rw,relatime - tmpfs tmpfs rw,mode=755
26 25 0:24 / /sys/fs/cgroup/unified rw,relatime - cgroup2 cgroup2 rw
27 25 0:25 / /sys/fs/cgroup/cpu,cpuacct rw,relatime - cgroup cgroup rw,cpu,cpuacct
28 25 0:26 / /sys/fs/cgroup/memory rw,relatime - cgroup cgroup rw,memory
29 25 0:27 / /sys/fs/cgroup/pids rw,relatime - cgroup cgroup rw,pids
"""
MOUNTINFO_DEBIAN12 = """\
22 28 0:20 / /sys rw,nosuid,nodev,noexec,relatime shared:7 - sysfs sysfs rw
26 22 0:24 / /sys/fs/cgroup rw,nosuid,nodev,noexec,relatime shared:4 - cgroup2 cgroup2 rw,nsdelegate,memory_recursiveprot
"""
MOUNTINFO_CONTAINER = """\
700 690 0:30 /docker/abc /sys/fs/cgroup/memory ro,nosuid - cgroup cgroup rw,memory
701 690 0:31 /docker/abc /sys/fs/cgroup/my\\040pids ro,nosuid - cgroup cgroup rw,pids
"""


# --------------------------------------------------------------------------------- sizes, words
@pytest.mark.parametrize("text, value", [("4G", 4 * 1024 ** 3), ("1.5G", 3 * 1024 ** 3 // 2), ("512M", 512 * 1024 ** 2),
                                         ("512m", 512 * 1024 ** 2), ("2GiB", 2 * 1024 ** 3), ("64k", 65536),
                                         ("4096", 4096), (" 1 G ", 1024 ** 3), ("1T", 1024 ** 4), ("10b", 10)])
def test_sizes_as_flags_give_them(text, value):
    assert parse_size(text) == value


@pytest.mark.parametrize("text", ["", "G", "4X", "-1G", "0", "0.0001", "1e9", "four"])
def test_bad_sizes_are_refused(text):
    with pytest.raises(ValueError):
        parse_size(text)


@pytest.mark.parametrize("value, text", [(4 * 1024 ** 3, "4 GiB"), (1610612736, "1.5 GiB"),
                                         (512 * 1024 ** 2, "512 MiB"),
                                         (102400, "100 KiB"), (1, "1 byte"), (12, "12 bytes"),
                                         (1024 ** 3 + 1, "1 GiB"), (1288490189, "1.2 GiB")])
def test_sizes_as_pages_say_them(value, text):
    assert format_size(value) == text


def test_the_words_of_each_limit():
    cap = Capacity()
    assert (cap.processes, cap.memory_bytes, cap.disk_bytes) == (512, 4 * 1024 ** 3, 1024 ** 3)
    assert cap.words("processes") == ("the sandbox reached its limit of 512 processes (a fork bomb, or processes "
                                      "that never end)")
    assert cap.words("memory") == "the sandbox reached its limit of 4 GiB of memory"
    assert cap.words("disk") == "the sandbox reached its limit of 1 GiB written"
    assert Capacity(100, 1536 * MIB, 256 * MIB).describe() == ("100 processes and threads, 1.5 GiB of memory, "
                                                                "256 MiB written")
    with pytest.raises(ValueError):
        cap.words("cpu")
    for bad in (0, -1, True, 1.5):
        with pytest.raises(ValueError):
            Capacity(processes=bad)


# ------------------------------------------------------------------------ the file systems
def test_mountinfo_of_a_hybrid_machine():
    m = capacity.read_mounts(MOUNTINFO_HYBRID)
    assert (m.v2, m.memory, m.pids) == ("/sys/fs/cgroup/unified", "/sys/fs/cgroup/memory", "/sys/fs/cgroup/pids")
    assert m.memory_root == "/"


def test_mountinfo_of_debian_12_and_of_a_container():
    m = capacity.read_mounts(MOUNTINFO_DEBIAN12)
    assert (m.v2, m.memory, m.pids) == ("/sys/fs/cgroup", "", "")
    m = capacity.read_mounts(MOUNTINFO_CONTAINER)
    assert (m.memory, m.memory_root, m.pids) == ("/sys/fs/cgroup/memory", "/docker/abc", "/sys/fs/cgroup/my pids")


def test_own_cgroups():
    own = capacity.read_own("9:name=systemd:/\n8:pids:/\n4:memory:/process_api/1f\n1:cpu,cpuacct:/c\n0::/\n")
    assert own == {"name=systemd": "/", "pids": "/", "memory": "/process_api/1f", "cpu": "/c", "cpuacct": "/c", "": "/"}
    assert capacity.read_own("0::/user.slice/user-1000.slice/session-2.scope\n") == {
        "": "/user.slice/user-1000.slice/session-2.scope"}


# ------------------------------------------------------------------- cgroup v2, a laid-out tree
def _v2_tree(top, own="/", controllers="cpu io memory pids", enabled=None):
    """A folder with the files of a v2 hierarchy's root (and of the folders down to ``own``)."""
    top.mkdir(exist_ok=True)
    (top / "cgroup.controllers").write_text(controllers + "\n")
    here = top
    for part in [p for p in own.split("/") if p]:
        here = here / part
        here.mkdir()
    for folder, text in (enabled or {str(top): controllers}).items():
        Path(folder, "cgroup.subtree_control").write_text(text + "\n")
    return capacity.Mounts(v2=str(top))


def _wait_for(predicate, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


def test_v2_groups_in_a_laid_out_tree(tmp_path):
    mounts = _v2_tree(tmp_path / "cg")
    cap = Capacity(processes=100, memory_bytes=256 * MIB, disk_bytes=64 * MIB)
    cgroups, why = capacity.open_cgroups(cap, mounts=mounts, own={"": "/"}, systemd=False)
    assert why == ""
    assert cgroups.kind == capacity.V2
    parent = Path(cgroups.parents[""])
    assert parent.parent == tmp_path / "cg" and parent.name.startswith("cw1-grade-%d-" % os.getpid())
    assert (parent / "cgroup.subtree_control").read_text() == "+memory +pids"
    group = cgroups.group()
    folder = Path(group.folders[""])
    assert folder.parent == parent
    assert [(folder / n).read_text() for n in ("pids.max", "memory.max", "memory.swap.max")] == [
        "100", str(256 * MIB), "0"]
    proc = subprocess.Popen(group.prefix() + ["/bin/sh", "-c", "exec sleep 30"])
    try:
        group.started(proc.pid)
        _wait_for(lambda: proc.pid in group.pids())
        assert group.hit() == ""
        (folder / "memory.events").write_text("low 0\nhigh 0\nmax 7\noom 0\noom_kill 0\n")
        assert group.hit() == ""                      # at memory.max with something to reclaim: no hit
        (folder / "memory.events").write_text("low 0\nhigh 0\nmax 9\noom 1\noom_kill 1\n")
        assert group.hit() == "memory"
        (folder / "pids.events").write_text("max 3\n")
        assert group.hit() == "processes"
        (folder / "pids.peak").write_text("99\n")
        (folder / "memory.peak").write_text("1234\n")
        assert group.peak() == {"tasks": 99, "memory_bytes": 1234}
        assert group.kill()
        assert proc.wait(timeout=10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    group.remove()
    cgroups.close()


def test_v2_nearest_cgroup_above_the_graders_own(tmp_path):
    top = tmp_path / "cg"
    mounts = _v2_tree(top, own="/user.slice/session-2.scope",
                      enabled={str(top): "memory pids", str(top / "user.slice"): "memory pids",
                               str(top / "user.slice" / "session-2.scope"): ""})
    cgroups, why = capacity.open_cgroups(Capacity(), mounts=mounts, own={"": "/user.slice/session-2.scope"},
                                         systemd=False)
    assert why == ""
    assert Path(cgroups.parents[""]).parent == top / "user.slice"
    cgroups.close()


def test_v2_without_the_controllers_says_so(tmp_path):
    mounts = _v2_tree(tmp_path / "cg", controllers="hugetlb")
    cgroups, why = capacity.open_cgroups(Capacity(), mounts=mounts, own={"": "/"}, systemd=False)
    assert cgroups is None
    assert why == "cgroup v2 at %s has no memory and no pids controller (it has hugetlb)" % (tmp_path / "cg")
    mounts = _v2_tree(tmp_path / "cg2", controllers="memory pids", enabled={str(tmp_path / "cg2"): "memory"})
    cgroups, why = capacity.open_cgroups(Capacity(), mounts=mounts, own={"": "/"}, systemd=False)
    assert cgroups is None and "no cgroup at or above the grader's own with memory and pids" in why


def test_no_cgroup_file_system():
    assert capacity.open_cgroups(Capacity(), mounts=capacity.Mounts(), own={}, systemd=False) == (
        None, "no cgroup file system is mounted")


def test_v1_without_a_pids_hierarchy(tmp_path):
    (tmp_path / "memory").mkdir()
    cgroups, why = capacity.open_cgroups(Capacity(), mounts=capacity.Mounts(memory=str(tmp_path / "memory")),
                                         own={"memory": "/"}, systemd=False)
    assert cgroups is None and why == "cgroup v1: no hierarchy with the pids controller"
    assert list((tmp_path / "memory").iterdir()) == []        # what was made for it is gone


def test_v1_groups_in_a_laid_out_tree(tmp_path):
    for name in ("memory", "pids"):
        (tmp_path / name / "job").mkdir(parents=True)
    mounts = capacity.Mounts(memory=str(tmp_path / "memory"), pids=str(tmp_path / "pids"))
    cap = Capacity(processes=64, memory_bytes=128 * MIB)
    cgroups, why = capacity.open_cgroups(cap, mounts=mounts, own={"memory": "/job", "pids": "/"}, systemd=False)
    assert why == ""
    assert Path(cgroups.parents["memory"]).parent == tmp_path / "memory" / "job"      # the grader's own
    assert Path(cgroups.parents["pids"]).parent == tmp_path / "pids"
    group = cgroups.group()
    memory, pids = Path(group.folders["memory"]), Path(group.folders["pids"])
    assert (memory / "memory.limit_in_bytes").read_text() == str(128 * MIB)
    assert (pids / "pids.max").read_text() == "64"
    proc = subprocess.Popen(group.prefix() + ["/bin/sh", "-c", "exec sleep 30"])
    try:
        _wait_for(lambda: (memory / "cgroup.procs").is_file() and (pids / "cgroup.procs").is_file()
                  and group.pids() == [proc.pid])
        (memory / "memory.oom_control").write_text("oom_kill_disable 0\nunder_oom 0\noom_kill 1\n")
        assert group.hit() == "memory"
        (pids / "pids.events").write_text("max 1\n")
        assert group.hit() == "processes"
        assert group.kill()
        assert proc.wait(timeout=10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    cgroups.close()


def test_systemd_scopes_through_a_stand_in(tmp_path):
    """systemd-run --scope as its manual says: the scope made with the properties given, the
    command run in it (a stand-in writes what systemd would, and /proc/<pid>/cgroup of a proc
    tree of its own)."""
    top, proc_tree = tmp_path / "cg", tmp_path / "proc"
    mounts = _v2_tree(top)
    proc_tree.mkdir()
    fake = tmp_path / "systemd-run"
    fake.write_text(textwrap.dedent("""\
        #!/bin/sh
        top=%s; procs=%s
        while [ "$1" != "--" ]; do
          case "$1" in
            --unit) unit=$2; shift;;
            -p) props="$props $2"; shift;;
          esac
          shift
        done
        shift
        scope=$top/system.slice/$unit.scope
        mkdir -p "$scope" "$procs/$$"
        for p in $props; do
          case "$p" in
            TasksMax=*) echo "${p#TasksMax=}" > "$scope/pids.max";;
            MemoryMax=*) echo "${p#MemoryMax=}" > "$scope/memory.max";;
            MemorySwapMax=*) echo "${p#MemorySwapMax=}" > "$scope/memory.swap.max";;
          esac
        done
        echo $$ > "$scope/cgroup.procs"
        echo "0::/system.slice/$unit.scope" > "$procs/$$/cgroup"
        exec "$@"
        """ % (top, proc_tree)))
    fake.chmod(0o755)
    cap = Capacity(processes=77, memory_bytes=300 * MIB)
    cgroups, why = capacity.open_cgroups(cap, mounts=mounts, own={"": "/"}, systemd=True, systemd_run=str(fake),
                                         proc=str(proc_tree))
    assert why == ""
    assert cgroups.kind == capacity.SYSTEMD
    group = cgroups.group()
    prefix = group.prefix()
    assert prefix[0] == str(fake) and "--scope" in prefix and "TasksMax=77" in prefix
    assert "MemoryMax=%d" % (300 * MIB) in prefix and "MemorySwapMax=0" in prefix
    assert ("--user" in prefix) == (os.geteuid() != 0)
    proc = subprocess.Popen(prefix + ["/bin/sh", "-c", "exec sleep 30"])
    try:
        group.started(proc.pid)
        scope = top / "system.slice" / (group.name + ".scope")
        assert group.folders == {"": str(scope)}
        assert group.pids() == [proc.pid]
        (scope / "pids.events").write_text("max 2\n")
        assert group.hit() == "processes"
        assert group.kill()
        assert proc.wait(timeout=10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ----------------------------------------------------------- runs stopped at their limits
_CHECKER = """\
import json, os, signal, sys, time
fd = int(sys.argv[1])
def stop(signum, frame):
    os.write(fd, json.dumps({"schema": 1, "result": {"schema": 1, "exit_status": 2, "parts": [],
                             "errors": ["interrupted by SIGTERM"]}, "report": "# stopped\\n"}).encode())
    os.close(fd)
    sys.exit(2)
signal.signal(signal.SIGTERM, stop)
child = os.fork()
if child == 0:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)       # a student's process that ignores SIGTERM
    time.sleep(60)
    os._exit(0)
print("child", child, flush=True)
time.sleep(60)
"""


def test_a_run_stopped_at_a_limit_sends_what_its_checker_graded(tmp_path):
    cgroups, why = capacity.open_cgroups(Capacity(), mounts=_v2_tree(tmp_path / "cg"), own={"": "/"}, systemd=False)
    assert why == ""
    parent = Path(cgroups.parents[""])
    runner = sandbox.Runner(sandbox=False, cgroups=cgroups)
    workspace = tmp_path / "ws"
    workspace.mkdir()
    log = tmp_path / "log.txt"

    probed = set(parent.iterdir())          # the probe's group: a laid-out folder is not removed

    def hit():              # the kernel's part: pids.events of the run's group says the limit was reached
        _wait_for(lambda: set(parent.iterdir()) - probed)
        folder = (set(parent.iterdir()) - probed).pop()
        _wait_for(lambda: (folder / "cgroup.procs").exists() and (folder / "cgroup.procs").read_text().split())
        _wait_for(lambda: log.exists() and "child" in log.read_text())
        child = int(log.read_text().split()[1])
        with open(folder / "cgroup.procs", "a") as fh:        # the fork the kernel would have put there
            fh.write("%d\n" % child)
        (folder / "pids.events").write_text("max 1\n")

    thread = threading.Thread(target=hit, daemon=True)
    thread.start()
    channel = sandbox.ResultChannel()
    started = time.monotonic()
    result = runner.run([sys.executable, "-c", _CHECKER, str(channel.fd)], str(workspace), {"PATH": sandbox.CLEAN_PATH},
                        str(log), 60, channel=channel)
    data = channel.finish()
    thread.join(10)
    assert result.limit == "processes"
    assert result.returncode is None and not result.timed_out
    assert time.monotonic() - started < 30
    raw, report = results.parse_channel(data)
    assert (raw["errors"], report) == (["interrupted by SIGTERM"], "# stopped\n")
    child = int(log.read_text().split()[1])
    _wait_for(lambda: not capacity._alive(child))          # killed, though it ignored SIGTERM
    cgroups.close()


def test_a_run_that_writes_past_its_disk_limit_is_stopped(tmp_path):
    runner = sandbox.Runner(sandbox=False, capacity=Capacity(disk_bytes=32 * MIB))
    workspace = tmp_path / "ws"
    workspace.mkdir()
    script = "for i in $(seq 200); do head -c 1048576 /dev/zero > f$i; sleep 0.02; done; sleep 30"
    result = runner.run(["/bin/sh", "-c", script], str(workspace), {"PATH": sandbox.CLEAN_PATH},
                        str(tmp_path / "log.txt"), 60)
    assert result.limit == "disk"
    # measured sooner as it nears the limit: stopped within a few files of it (of 200)
    assert 32 * MIB < result.peak["disk_bytes"] < 40 * MIB
    assert len(list(workspace.iterdir())) < 40
    assert result.seconds < 20
    other = tmp_path / "ws2"                     # one that stays within it
    other.mkdir()
    small = runner.run(["/bin/sh", "-c", "head -c 1048576 /dev/zero > g"], str(other), {"PATH": sandbox.CLEAN_PATH},
                       str(tmp_path / "log2.txt"), 60)
    assert (small.limit, small.returncode) == ("", 0)
    assert MIB <= small.peak["disk_bytes"] < 2 * MIB


def test_folder_bytes_counts_each_inode_once_and_sparse_files_by_their_blocks(tmp_path):
    empty = capacity.folder_bytes(str(tmp_path))
    assert empty == 0
    (tmp_path / "a").write_bytes(b"x" * (1 * MIB))
    one = capacity.folder_bytes(str(tmp_path))
    assert 1 * MIB <= one < 1 * MIB + 64 * 1024
    os.link(tmp_path / "a", tmp_path / "b")
    (tmp_path / "d").mkdir()
    os.link(tmp_path / "a", tmp_path / "d" / "c")
    assert capacity.folder_bytes(str(tmp_path)) - one < 64 * 1024          # the folder d, not the links
    with open(tmp_path / "sparse", "wb") as fh:
        fh.truncate(512 * MIB)
    assert capacity.folder_bytes(str(tmp_path)) - one < 64 * 1024
    os.symlink("/usr", tmp_path / "out")                                   # not followed
    assert capacity.folder_bytes(str(tmp_path)) - one < 64 * 1024


def test_the_disk_watch_measures_sooner_while_the_folder_grows_fast(tmp_path):
    now = [0.0]
    watch = capacity.DiskWatch(str(tmp_path), 100 * MIB, interval=0.25, shortest=0.02, clock=lambda: now[0])
    assert not watch.over()
    assert not watch.over()                  # not due: the clock has not moved
    sizes = iter([10, 50, 80, 95, 101])
    (tmp_path / "f").write_bytes(b"")
    times = []
    while True:
        now[0] = watch._due
        times.append(now[0])
        with open(tmp_path / "f", "wb") as fh:
            fh.write(b"x" * (next(sizes) * MIB))
        if watch.over():
            break
    steps = [b - a for a, b in zip(times, times[1:])]
    # by the rule: half the time the growth seen would take to the limit, at most 0.25 s, at least
    # 0.02 s: 10 MiB after 0.25 s (40 MiB/s: 90 MiB left, 1.1 s away), 50 after 0.25 s more
    # (160 MiB/s, 50 left: 0.156 s), 80 (192 MiB/s, 20 left: 0.052 s), 95 (288 MiB/s: 0.0087 s, so 0.02)
    assert steps == pytest.approx([0.25, 0.25 * 50 / 40 / 2, 0.25 * 50 / 40 / 2 * 20 / 30 / 2, 0.02],
                                  rel=2e-3)          # a block or two of the folder's own
    assert watch.used > 100 * MIB and watch.peak == watch.used


# ---------------------------------------------------------------- the channel, the pages
def test_what_came_through_the_result_channel():
    result = {"schema": 1, "exit_status": 0, "parts": []}
    data = json.dumps({"schema": 1, "result": result, "report": "# r\n"}).encode()
    assert results.parse_channel(data) == (result, "# r\n")
    for bad, words in ((b"", "sent nothing"), (b"{\"schema\": 1", "not valid JSON"),
                       (json.dumps({"schema": 2, "result": result}).encode(), "no result of schema 1"),
                       (json.dumps({"schema": 1, "result": [1]}).encode(), "no result of schema 1")):
        with pytest.raises(ValueError, match=words):
            results.parse_channel(bad)


def test_without_a_cgroup_the_pages_say_so_in_bold():
    run = {"capacity": dict(Capacity().to_json(), cgroup="", no_cgroup="cgroup v1: no hierarchy with the pids "
                                                                          "controller")}
    note = limits.no_cgroup_note(run)
    assert note.startswith("No cgroup for the sandboxes (cgroup v1: no hierarchy with the pids controller): ")
    assert limits.no_cgroup_note(dict(run, capacity=dict(run["capacity"], cgroup="cgroup v1 (memory, pids)"))) == ""
    assert limits.no_cgroup_note({}) == ""                  # a run of an older grader says nothing
    from cw1.cohort.summary import Summary
    stats = Summary(0, {}, [], 100.0, [], [], [])
    text = summary_md.summary_markdown(stats, run)
    assert text.count("**%s**" % note) == 1
    page = index_page.index_page([], [], {}, 100.0, run)
    assert page.count("<p><strong>%s</strong></p>" % html.escape(note)) == 1
    assert "512 processes and threads, 4 GiB of memory, 1 GiB written per sandbox; no cgroup" in page


# -------------------------------------------------------- the checker's result descriptor
_PROTECTED = """\
import ctypes, os, subprocess, sys
sys.path[:0] = [sys.argv[3], os.path.join(sys.argv[3], "src")]
fd, protect, python = int(sys.argv[1]), sys.argv[2] == "protect", sys.argv[4]
from cw1_ros.checker.cli import protect_result_fd
if os.geteuid() == 0:                   # the checker runs as the student's user
    os.setgroups([])
    os.setgid(65534)
    os.setuid(65534)
if protect:
    protect_result_fd(fd)
else:                                   # an ordinary process (a change of user made this one not dumpable)
    ctypes.CDLL(None).prctl(4, 1, 0, 0, 0)
student = ("import os, sys\\n"
           "try:\\n"
           "    w = os.open('/proc/%d/fd/%d', os.O_WRONLY | os.O_NONBLOCK)\\n"
           "    os.write(w, b'forged')\\n"
           "    print('opened')\\n"
           "except OSError as exc:\\n"
           "    print('denied', exc.strerror)\\n" % (os.getpid(), fd))
print(subprocess.run([python, "-c", student], stdout=subprocess.PIPE, text=True).stdout.strip(), flush=True)
os.write(fd, b"real")
"""


@pytest.mark.parametrize("protect", [True, False])
def test_the_result_descriptor_is_the_checkers_alone(tmp_path, protect):
    """A process of the checker's own user cannot open the checker's result descriptor through
    /proc/<pid>/fd once the checker protected it; without, it can (the control)."""
    python = "/usr/bin/python3" if os.geteuid() == 0 and os.path.exists("/usr/bin/python3") else sys.executable
    r, w = os.pipe()
    if os.geteuid() == 0:
        os.fchown(w, 65534, 65534)            # the pipe of a grader that runs as the student's user
    proc = subprocess.run([sys.executable, "-c", _PROTECTED, str(w), "protect" if protect else "no", str(REPO), python],
                          pass_fds=(w,), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=60)
    os.close(w)
    came = os.read(r, 100)
    os.close(r)
    assert proc.returncode == 0, proc.stderr
    if protect:
        assert proc.stdout.split()[0] == "denied", proc.stdout
        assert came == b"real"
    else:
        assert proc.stdout.strip() == "opened", proc.stdout
        assert came == b"forgedreal"


def test_what_the_students_setup_starts_cannot_hold_the_result_descriptor(tmp_path):
    """The check sources the student's devel/setup.bash, whose environment hooks a crafted build
    may write: a child and a detached grandchild it starts hold no copy of the result channel's
    write end, and the checker after it has it and writes what came."""
    from cw1_ros.cohort.grade import _CHECK_SCRIPT
    (tmp_path / "devel").mkdir()
    (tmp_path / "devel" / "setup.bash").write_text(
        "ls -l /proc/self/fd > %s/child\n"
        "(setsid env -i /bin/sh -c 'ls -l /proc/self/fd > %s/detached; echo forged >&%s' 2>/dev/null &)\n"
        % (tmp_path, tmp_path, "$3"))
    r, w = os.pipe()
    inode = os.fstat(w).st_ino
    checker = "import os; os.write(%d, b'real')" % w
    proc = subprocess.run(["/bin/bash", "--noprofile", "--norc", "-c", _CHECK_SCRIPT, "bash", str(tmp_path),
                           "http://127.0.0.1:1", str(w), "-c", checker], pass_fds=(w,), stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True, timeout=60)
    os.close(w)
    came = os.read(r, 100)          # every writer gone: the checker's write, and nothing forged
    os.close(r)
    assert proc.returncode == 0, proc.stderr
    assert came == b"real"
    for name in ("child", "detached"):
        _wait_for(lambda: (tmp_path / name).exists() and (tmp_path / name).read_text().strip())
        assert "pipe:[%d]" % inode not in (tmp_path / name).read_text(), name


def test_status_and_record_of_a_sandbox_stopped_at_a_limit():
    """Status limit: after an intake error, before a timeout (the run was stopped there)."""
    checked = {"q4_zyx": "checked", "q5b": "not checked"}
    assert results.decide_status(False, False, True, False, checked, limit=True) == "limit"
    assert results.decide_status(False, True, False, False, checked, limit=True) == "limit"
    assert results.decide_status(True, False, None, False, {}, limit=True) == "error"
    assert results.decide_status(False, False, True, False, checked) == "partial"
    assert "limit" in results.STATUSES
    words = Capacity().words("memory")
    rec = results.StudentRecord("1", status="limit", limit=words, part_states=checked)
    back = results.StudentRecord.from_json(json.loads(json.dumps(rec.to_json())))
    assert (back.status, back.limit) == ("limit", words)
    old = rec.to_json()
    del old["limit"]                                    # a record written before the capacity
    assert results.StudentRecord.from_json(dict(old, status="graded")).limit == ""


def test_a_channel_whose_run_never_started_leaves_nothing_open():
    channel = sandbox.ResultChannel()
    fds = (channel.fd, channel._read_fd)
    assert channel.finish() == b""
    for fd in fds:
        with pytest.raises(OSError):
            os.fstat(fd)


def test_the_cgroups_of_graders_long_gone_are_removed(tmp_path):
    top = tmp_path / "cg"
    mounts = _v2_tree(top)
    gone, fresh = top / "cw1-grade-4194303-1", top / "cw1-grade-4194302-1"
    alive = top / ("cw1-grade-%d-9" % os.getpid())
    for folder in (gone, fresh, alive):
        (folder / "run-1").mkdir(parents=True)
    hour_ago = time.time() - 3700
    for folder in (gone, alive):
        os.utime(folder, (hour_ago, hour_ago))
    other = top / "someone-elses"
    other.mkdir()
    os.utime(other, (hour_ago, hour_ago))
    cgroups, why = capacity.open_cgroups(Capacity(), mounts=mounts, own={"": "/"}, systemd=False)
    assert why == ""
    assert not gone.exists()                             # a dead pid's, unchanged for an hour
    assert fresh.exists() and alive.exists() and other.exists()
    cgroups.close()
