"""A cgroup per sandbox run: its processes and its memory bounded together, each limit named when hit.

Where the cgroups are made (:func:`open_cgroups`, once per grading run), the first of these that
works here:

* **systemd** (a systemd manager runs: ``/run/systemd/system``, and cgroup v2): each run starts
  under ``systemd-run --scope`` (``--user`` as a plain user: the user's own manager) with
  ``TasksMax``, ``MemoryMax`` and ``MemorySwapMax=0``; the scope's cgroup is read from the run's
  first process (``/proc/<pid>/cgroup``), for its events and to end it;
* **cgroup v2** (the unified hierarchy has the memory and pids controllers): a folder
  ``cw1-grade-<pid>`` in the nearest cgroup at or above the grader's own whose
  ``cgroup.subtree_control`` has both and which the grader may write, both enabled for its
  children, one child per run with ``pids.max``, ``memory.max`` and ``memory.swap.max`` = 0;
* **cgroup v1** (hierarchies with the memory and with the pids controller): ``cw1-grade-<pid>``
  in the grader's own cgroup of each (the hierarchy's root where that is not writable), one
  child per run in both, with ``pids.max``, ``memory.limit_in_bytes`` and
  ``memory.memsw.limit_in_bytes`` (memory and swap together, where the kernel counts swap).

A run enters its cgroup before anything of the student's starts: the first process of its
command line (:meth:`Group.prefix`) is a shell that writes its own pid into the group's
``cgroup.procs`` (as root, before the sandbox drops to nobody) and then execs the sandbox, so
every process the run makes is born in it.  While it runs, :meth:`Group.hit` reads whether a
limit was reached: v2 ``pids.events`` (``max``: a fork refused at ``pids.max``) and
``memory.events`` (``oom_kill``, ``oom``: nothing left to reclaim at ``memory.max``); v1
``pids.events`` and ``memory.oom_control`` (``oom_kill``, ``under_oom``).  Reaching
``memory.max`` with page cache to reclaim is no hit (a build that writes much is not stopped).
At its end :meth:`Group.kill` ends everything in it (``cgroup.kill`` on v2, else SIGKILL to every
process listed, until none is left) and :meth:`Group.remove` removes it.

Where none can be had (no such hierarchy, none the grader may write: a container without
delegation, a plain user without a systemd manager), :func:`open_cgroups` returns the reason and
the grader goes on with the per-process limits.  The file systems are parameters (``mounts``,
``own``, ``proc``), so the tests point the module at a tree they lay out.

:class:`DiskWatch` bounds a folder's size (every inode's blocks once, measured often enough
that a fast writer is caught within a few tens of MB of the limit).  No ROS import.
"""
from __future__ import annotations

import itertools
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Tuple

from cw1.cohort.limits import Capacity

__all__ = ["Mounts", "Cgroups", "Group", "DiskWatch", "read_mounts", "read_own", "open_cgroups", "folder_bytes",
           "SYSTEMD", "V2", "V1"]

SYSTEMD, V2, V1 = "systemd", "cgroup v2", "cgroup v1"
#: The shell that puts a run in its cgroups, then execs it: ``sh -c _ENTER sh N FILE... CMD...``.
_ENTER = ('n=$1; shift; while [ "$n" -gt 0 ]; do echo $$ > "$1" || { echo "grade_cohort: cannot enter the cgroup '
          '$1" >&2; exit 125; }; shift; n=$((n - 1)); done; exec "$@"')
_PARENT = re.compile(r"^cw1-grade-(\d+)(?:-\d+)?$")
_ESCAPE = re.compile(r"\\([0-7]{3})")
_COUNTER = itertools.count(1)
_COUNTER_LOCK = threading.Lock()
_CLEAN_PATH = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"


def _next() -> int:
    with _COUNTER_LOCK:
        return next(_COUNTER)


@dataclass(frozen=True)
class Mounts:
    """The cgroup file systems: the cgroup2 mount point and the v1 mount points of the memory and
    pids controllers ("" where there is none), and the cgroup each mount shows as its top (its
    ``root`` in mountinfo: "/" but for a bind of a part of the tree)."""

    v2: str = ""
    memory: str = ""
    pids: str = ""
    v2_root: str = "/"
    memory_root: str = "/"
    pids_root: str = "/"


def _unescape(text: str) -> str:
    return _ESCAPE.sub(lambda m: chr(int(m.group(1), 8)), text)


def read_mounts(text: str) -> Mounts:
    """The :class:`Mounts` of a ``/proc/self/mountinfo`` text (the first mount of each kind)."""
    found: Dict[str, Tuple[str, str]] = {}
    for line in text.splitlines():
        left, sep, right = line.partition(" - ")
        fields, tail = left.split(), right.split()
        if not sep or len(fields) < 5 or len(tail) < 3:
            continue
        root, point = _unescape(fields[3]), _unescape(fields[4])
        if tail[0] == "cgroup2":
            found.setdefault("v2", (point, root))
        elif tail[0] == "cgroup":
            options = tail[2].split(",")
            for controller in ("memory", "pids"):
                if controller in options:
                    found.setdefault(controller, (point, root))
    point = {k: v[0] for k, v in found.items()}
    root = {k: v[1] for k, v in found.items()}
    return Mounts(point.get("v2", ""), point.get("memory", ""), point.get("pids", ""), root.get("v2", "/"),
                  root.get("memory", "/"), root.get("pids", "/"))


def read_own(text: str) -> Dict[str, str]:
    """{hierarchy: the cgroup's path} of a ``/proc/self/cgroup`` text: "" for cgroup v2, a
    controller's name for v1 ("memory", "pids", and each of "cpu,cpuacct")."""
    out: Dict[str, str] = {}
    for line in text.splitlines():
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, path = parts
        if not controllers:
            out[""] = path
        for c in controllers.split(","):
            if c:
                out[c] = path
    return out


def _in_mount(point: str, mount_root: str, path: str) -> str:
    """The folder of cgroup ``path`` in a mount at ``point`` that shows ``mount_root`` as its top
    (the mount's top when the path is not below it)."""
    root = mount_root.rstrip("/")
    if root and not (path == root or path.startswith(root + "/")):
        return point
    rel = path[len(root):].strip("/")
    return os.path.join(point, rel) if rel else point


def _read(path: str) -> str:
    try:
        with open(path) as fh:
            return fh.read()
    except OSError:
        return ""


def _write(path: str, value: str):
    with open(path, "w") as fh:
        fh.write(value)


def _write_where_known(path: str, value: str):
    """Write a limit the kernel may not have (swap is counted only with swap accounting): a
    file that is not there is no error, one that refuses the value is."""
    try:
        _write(path, value)
    except OSError:
        if os.path.exists(path):
            raise


def _counts(path: str) -> Dict[str, int]:
    """{key: number} of a flat-keyed cgroup file (``oom_kill 2``), {} when it cannot be read."""
    out = {}
    for line in _read(path).splitlines():
        words = line.split()
        if len(words) == 2 and words[1].isdigit():
            out[words[0]] = int(words[1])
    return out


def _number(path: str) -> Optional[int]:
    text = _read(path).strip()
    return int(text) if text.isdigit() else None


def _alive(pid: int) -> bool:
    """Is the process there and not a zombie?"""
    text = _read("/proc/%d/stat" % pid)
    state = text[text.rfind(")") + 2:].split()[:1] if text else []
    return bool(state) and state[0] not in ("Z", "X")


def _rmdir(path: str):
    """Remove a cgroup folder, retrying a moment while its last processes leave it (EBUSY); a
    folder that holds files (a tree laid out by a test, not the kernel's) is left."""
    for _ in range(100):
        try:
            os.rmdir(path)
            return
        except FileNotFoundError:
            return
        except OSError as exc:
            if exc.errno != 16:         # EBUSY: a process is still leaving
                return
            time.sleep(0.02)


class Group:
    """The cgroup of one run (:meth:`Cgroups.group`): made with its limits set, entered by the
    run's first process, read for the limits reached, killed and removed at the run's end."""

    def __init__(self, owner: "Cgroups", name: str):
        self.owner, self.name = owner, name
        self.folders: Dict[str, str] = {}           # hierarchy ("" v2, "memory", "pids") -> folder
        self.pid: Optional[int] = None

    # -- made and entered ------------------------------------------------------------------
    def create(self):
        """Make the cgroup(s) and set the limits; OSError when that is refused."""
        cap, kind = self.owner.capacity, self.owner.kind
        if kind == SYSTEMD:
            return
        for key, parent in self.owner.parents.items():
            folder = os.path.join(parent, self.name)
            os.mkdir(folder)
            self.folders[key] = folder
        if kind == V2:
            folder = self.folders[""]
            _write(os.path.join(folder, "pids.max"), str(cap.processes))
            _write(os.path.join(folder, "memory.max"), str(cap.memory_bytes))
            _write_where_known(os.path.join(folder, "memory.swap.max"), "0")
        else:
            _write(os.path.join(self.folders["pids"], "pids.max"), str(cap.processes))
            memory = self.folders["memory"]
            _write(os.path.join(memory, "memory.limit_in_bytes"), str(cap.memory_bytes))
            _write_where_known(os.path.join(memory, "memory.memsw.limit_in_bytes"), str(cap.memory_bytes))

    def prefix(self) -> List[str]:
        """The start of the run's command line: it enters the cgroup, then execs the rest."""
        if self.owner.kind == SYSTEMD:
            cap = self.owner.capacity
            return ([self.owner.systemd_run] + (["--user"] if self.owner.user else []) +
                    ["--scope", "--quiet", "--collect", "--unit", self.name, "-p", "TasksMax=%d" % cap.processes,
                     "-p", "MemoryMax=%d" % cap.memory_bytes, "-p", "MemorySwapMax=0", "--"])
        procs = [os.path.join(f, "cgroup.procs") for _, f in sorted(self.folders.items())]
        return ["/bin/sh", "-c", _ENTER, "sh", str(len(procs))] + procs

    def started(self, pid: int, timeout: float = 5.0):
        """The run's first process has started (pid): under systemd, find the scope's cgroup
        (``/proc/<pid>/cgroup`` once systemd-run has moved itself there)."""
        self.pid = pid
        if self.owner.kind != SYSTEMD:
            return
        want = "/%s.scope" % self.name
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            path = read_own(_read(os.path.join(self.owner.proc, str(pid), "cgroup"))).get("", "")
            if path.endswith(want):
                self.folders[""] = _in_mount(self.owner.mounts.v2, self.owner.mounts.v2_root, path)
                return
            time.sleep(0.01)

    # -- while it runs ---------------------------------------------------------------------
    def hit(self) -> str:
        """The limit reached so far: "processes", "memory" or ""."""
        if "" in self.folders:
            folder = self.folders[""]
            if _counts(os.path.join(folder, "pids.events")).get("max", 0) > 0:
                return "processes"
            events = _counts(os.path.join(folder, "memory.events"))
            return "memory" if events.get("oom_kill", 0) > 0 or events.get("oom", 0) > 0 else ""
        if "pids" in self.folders and _counts(os.path.join(self.folders["pids"], "pids.events")).get("max", 0) > 0:
            return "processes"
        if "memory" in self.folders:
            oom = _counts(os.path.join(self.folders["memory"], "memory.oom_control"))
            if oom.get("oom_kill", 0) > 0 or oom.get("under_oom", 0) > 0:
                return "memory"
        return ""

    def pids(self) -> List[int]:
        """The processes in the cgroup (of every hierarchy it has), in order."""
        found = set()
        for folder in self.folders.values():
            found |= {int(w) for w in _read(os.path.join(folder, "cgroup.procs")).split() if w.isdigit()}
        return sorted(found)

    def peak(self) -> Dict[str, Optional[int]]:
        """The most the run had at once, where the kernel keeps it: tasks (processes and threads),
        memory_bytes; None where it does not."""
        tasks = memory = None
        if "" in self.folders:
            tasks = _number(os.path.join(self.folders[""], "pids.peak"))
            memory = _number(os.path.join(self.folders[""], "memory.peak"))
        if "pids" in self.folders:
            tasks = _number(os.path.join(self.folders["pids"], "pids.peak"))
        if "memory" in self.folders:
            memory = _number(os.path.join(self.folders["memory"], "memory.max_usage_in_bytes"))
        return {"tasks": tasks, "memory_bytes": memory}

    # -- at its end ------------------------------------------------------------------------
    def kill(self, timeout: float = 5.0) -> bool:
        """End every process in the cgroup: ``cgroup.kill`` where the kernel has it, and SIGKILL
        to every process listed, again until none is alive (a fork caught half-way is listed in
        the next round); True when none is left within ``timeout`` s."""
        if "" in self.folders and os.path.exists(os.path.join(self.folders[""], "cgroup.kill")):
            try:
                _write(os.path.join(self.folders[""], "cgroup.kill"), "1")
            except OSError:
                pass
        deadline = time.monotonic() + timeout
        while True:
            alive = [p for p in self.pids() if _alive(p)]
            if not alive:
                return True
            if time.monotonic() >= deadline:
                return False
            for pid in alive:
                try:
                    os.kill(pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
            time.sleep(0.01)

    def remove(self):
        """Remove the cgroup (systemd removes its scope itself)."""
        if self.owner.kind == SYSTEMD:
            return
        for folder in self.folders.values():
            _rmdir(folder)


class Cgroups:
    """Where the runs of one grading make their cgroups (:func:`open_cgroups`).

    kind: SYSTEMD, V2 or V1; capacity: the limits set on each; parents: {hierarchy: folder of
    the grading's own cgroup} ("" for v2, "memory" and "pids" for v1; none for systemd);
    description: where, in words."""

    def __init__(self, kind: str, capacity: Capacity, parents: Dict[str, str], description: str,
                 mounts: Mounts = Mounts(), systemd_run: str = "", user: bool = False, proc: str = "/proc"):
        self.kind, self.capacity, self.parents, self.description = kind, capacity, parents, description
        self.mounts, self.systemd_run, self.user, self.proc = mounts, systemd_run, user, proc

    def group(self) -> Group:
        """A new group for one run, made, with its limits set (OSError when refused)."""
        g = Group(self, "cw1-run-%d-%d" % (os.getpid(), _next()) if self.kind == SYSTEMD else "run-%d" % _next())
        g.create()
        return g

    def close(self):
        """Remove what the grading made (its runs' groups are removed at their ends)."""
        for parent in self.parents.values():
            for entry in _entries(parent):
                _rmdir(os.path.join(parent, entry))
            _rmdir(parent)


def _entries(folder: str) -> List[str]:
    try:
        return sorted(e.name for e in os.scandir(folder) if e.is_dir(follow_symlinks=False))
    except OSError:
        return []


def _clear_stale(base: str, age: float = 3600.0):
    """Remove the empty cgroups of graders that are gone: ``cw1-grade-<pid>-<n>`` of a pid that is
    not alive here, unchanged for ``age`` s (a grader of another PID namespace may have the pid)."""
    for entry in _entries(base):
        m = _PARENT.match(entry)
        folder = os.path.join(base, entry)
        try:
            idle = time.time() - os.stat(folder).st_mtime
        except OSError:
            continue
        if m and not os.path.exists("/proc/%s" % m.group(1)) and idle > age:
            for child in _entries(folder):
                _rmdir(os.path.join(folder, child))
            _rmdir(folder)


def _make_parent(base: str, name: str, enable: bool) -> str:
    """Make the grading's own cgroup ``name`` in base (v2: with the memory and pids controllers
    enabled for its children); OSError when refused."""
    _clear_stale(base)
    folder = os.path.join(base, name)
    os.mkdir(folder)
    if enable:
        try:
            _write(os.path.join(folder, "cgroup.subtree_control"), "+memory +pids")
        except OSError:
            _rmdir(folder)
            raise
    return folder


def _parent_name() -> str:
    return "cw1-grade-%d-%d" % (os.getpid(), _next())


def _words(text: str) -> List[str]:
    return text.split()


def _v2(capacity: Capacity, mounts: Mounts, own: Dict[str, str]) -> Tuple[Optional[Cgroups], str]:
    top = mounts.v2
    available = _words(_read(os.path.join(top, "cgroup.controllers")))
    missing = [c for c in ("memory", "pids") if c not in available]
    if missing:
        return None, "cgroup v2 at %s has no %s controller (it has %s)" % (
            top, " and no ".join(missing), ", ".join(available) or "none")
    here = _in_mount(top, mounts.v2_root, own.get("", "/"))
    tried = []
    while True:
        enabled = _words(_read(os.path.join(here, "cgroup.subtree_control")))
        if "memory" in enabled and "pids" in enabled:
            try:
                parent = _make_parent(here, _parent_name(), True)
                return Cgroups(V2, capacity, {"": parent}, "cgroup v2 (memory, pids) under %s" % parent,
                               mounts=mounts), ""
            except OSError as exc:
                tried.append("%s: %s" % (here, exc.strerror or exc))
        if os.path.normpath(here) == os.path.normpath(top) or not here.startswith(top):
            break
        here = os.path.dirname(here)
    return None, ("cgroup v2: no cgroup at or above the grader's own with memory and pids enabled for its "
                  "children that the grader may write%s" % (" (%s)" % "; ".join(tried) if tried else ""))


def _v1(capacity: Capacity, mounts: Mounts, own: Dict[str, str]) -> Tuple[Optional[Cgroups], str]:
    parents, name = {}, _parent_name()
    for key, point, root in (("memory", mounts.memory, mounts.memory_root), ("pids", mounts.pids, mounts.pids_root)):
        if not point:
            for made in parents.values():
                _rmdir(made)
            return None, "cgroup v1: no hierarchy with the %s controller" % key
        errors = []
        for base in dict.fromkeys((_in_mount(point, root, own.get(key, "/")), point)):
            try:
                parents[key] = _make_parent(base, name, False)
                break
            except OSError as exc:
                errors.append("%s: %s" % (base, exc.strerror or exc))
        if key not in parents:
            for made in parents.values():
                _rmdir(made)
            return None, "cgroup v1: cannot make a cgroup of the %s controller (%s)" % (key, "; ".join(errors))
    return Cgroups(V1, capacity, parents, "cgroup v1 (memory, pids) under %s and %s" % (
        parents["memory"], parents["pids"]), mounts=mounts), ""


def _systemd(capacity: Capacity, mounts: Mounts, systemd_run: str, proc: str) -> Tuple[Optional[Cgroups], str]:
    if not mounts.v2:
        return None, "systemd: no cgroup v2 hierarchy"
    user = os.geteuid() != 0
    return Cgroups(SYSTEMD, capacity, {}, "systemd scopes (systemd-run%s --scope)" % (" --user" if user else ""),
                   mounts=mounts, systemd_run=systemd_run, user=user, proc=proc), ""


def _probe(cgroups: Cgroups, env: Dict[str, str]) -> str:
    """"" when a run can be put in a group of ``cgroups`` (a shell that waits is started there,
    found in the group with its limits set, and ended), else what went wrong."""
    try:
        group = cgroups.group()
    except OSError as exc:
        return "cannot make a cgroup (%s)" % (exc.strerror or exc)
    proc = None
    try:
        try:
            proc = subprocess.Popen(group.prefix() + ["/bin/sh", "-c", "read x"], stdin=subprocess.PIPE,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
        except OSError as exc:
            return "cannot start %s (%s)" % (group.prefix()[0], exc.strerror or exc)
        group.started(proc.pid)
        deadline = time.monotonic() + 10
        while proc.poll() is None and proc.pid not in group.pids() and time.monotonic() < deadline:
            time.sleep(0.01)
        if proc.poll() is not None:
            said = proc.stderr.read().decode("utf-8", "replace").strip().splitlines()
            return "the run could not enter its cgroup (%s)" % (said[-1] if said else
                                                                 "exit status %s" % proc.returncode)
        if not group.folders or proc.pid not in group.pids():
            return "the run is not in its cgroup"
        cap, found = cgroups.capacity, set()
        for folder in group.folders.values():
            for name, want, what in (("pids.max", cap.processes, "processes"),
                                     ("memory.max", cap.memory_bytes, "memory"),
                                     ("memory.limit_in_bytes", cap.memory_bytes, "memory")):
                value = _number(os.path.join(folder, name))
                if value is not None and want - 65536 < value <= want:     # memory: rounded to pages
                    found.add(what)
        return "" if found == {"processes", "memory"} else "the cgroup's limits were not set"
    finally:
        if proc is not None:
            try:
                proc.stdin.close()
            except OSError:
                pass
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            proc.stderr.close()
        group.kill()
        group.remove()


def _systemd_env() -> Dict[str, str]:
    env = {"PATH": _CLEAN_PATH}
    for key in ("XDG_RUNTIME_DIR", "DBUS_SESSION_BUS_ADDRESS"):
        if os.environ.get(key):
            env[key] = os.environ[key]
    if os.geteuid() != 0 and "XDG_RUNTIME_DIR" not in env and os.path.isdir("/run/user/%d" % os.geteuid()):
        env["XDG_RUNTIME_DIR"] = "/run/user/%d" % os.geteuid()
    return env


def open_cgroups(capacity: Capacity, mounts: Optional[Mounts] = None, own: Optional[Dict[str, str]] = None,
                 systemd: Optional[bool] = None, systemd_run: Optional[str] = None,
                 proc: str = "/proc") -> Tuple[Optional[Cgroups], str]:
    """Where this grading's runs get their cgroups: (Cgroups, "") for the first way that works
    here (the module doc), tried for real (a shell is put in a cgroup), or (None, why none does).

    mounts, own: the cgroup file systems and the grader's own cgroups (default: this machine's,
    from /proc/self/mountinfo and /proc/self/cgroup); systemd: whether a systemd manager runs
    (default: /run/systemd/system is a folder and systemd-run is installed); systemd_run: the
    program (default: found on PATH); proc: where ``<pid>/cgroup`` is read (systemd scopes)."""
    if mounts is None:
        mounts = read_mounts(_read("/proc/self/mountinfo"))
    if own is None:
        own = read_own(_read("/proc/self/cgroup"))
    systemd_run = systemd_run or shutil.which("systemd-run") or ""
    if systemd is None:
        systemd = os.path.isdir("/run/systemd/system") and bool(systemd_run)
    reasons = []
    ways: List[Callable[[], Tuple[Optional[Cgroups], str]]] = []
    if systemd:
        ways.append(lambda: _systemd(capacity, mounts, systemd_run, proc))
    if mounts.v2:
        ways.append(lambda: _v2(capacity, mounts, own))
    if mounts.memory or mounts.pids:
        ways.append(lambda: _v1(capacity, mounts, own))
    if not ways:
        return None, "no cgroup file system is mounted"
    for way in ways:
        cgroups, why = way()
        if cgroups is None:
            reasons.append(why)
            continue
        why = _probe(cgroups, _systemd_env() if cgroups.kind == SYSTEMD else {"PATH": _CLEAN_PATH})
        if not why:
            return cgroups, ""
        cgroups.close()
        reasons.append("%s: %s" % (cgroups.description, why))
    return None, "; ".join(reasons)


def folder_bytes(folder: str) -> int:
    """The disk a folder takes: the blocks of every file, folder and link in it (each inode once,
    so hard links count once and a sparse file what it holds).  A folder the grader may not list
    (a student's ``chmod 000``, when the grader is its owner) is opened up first."""
    total, seen, todo = 0, set(), [folder]
    while todo:
        here = todo.pop()
        try:
            entries = list(os.scandir(here))
        except PermissionError:
            try:
                os.chmod(here, 0o700)
                entries = list(os.scandir(here))
            except OSError:
                continue
        except OSError:
            continue
        for entry in entries:
            try:
                st = entry.stat(follow_symlinks=False)
            except OSError:
                continue
            if (st.st_dev, st.st_ino) in seen:
                continue
            seen.add((st.st_dev, st.st_ino))
            total += getattr(st, "st_blocks", (st.st_size + 511) // 512) * 512
            if entry.is_dir(follow_symlinks=False):
                todo.append(entry.path)
    return total


class DiskWatch:
    """A folder's size against a limit, measured when due (:meth:`over`, called often).

    The folder is measured every ``interval`` s, sooner while it grows fast (half the time the
    growth seen would take to reach the limit, down to ``shortest`` s), but never taking more
    than ``share`` of the time (a large tree is measured less often).  used: the last size
    measured [bytes]; peak: the largest."""

    def __init__(self, folder: str, limit: int, interval: float = 0.25, shortest: float = 0.02,
                 share: float = 0.1, clock: Callable[[], float] = time.monotonic):
        self.folder, self.limit = folder, limit
        self.interval, self.shortest, self.share, self.clock = interval, shortest, share, clock
        self.used = self.peak = 0
        self._due = 0.0
        self._last: Optional[Tuple[float, int]] = None

    def due_now(self):
        """Measure at the next :meth:`over`, whenever it is."""
        self._due = 0.0

    def over(self) -> bool:
        """True when the folder is larger than the limit (measured now, if due)."""
        now = self.clock()
        if now < self._due:
            return False
        used = folder_bytes(self.folder)
        took = self.clock() - now
        self.used, self.peak = used, max(self.peak, used)
        if used > self.limit:
            return True
        wait = self.interval
        if self._last is not None and now > self._last[0] and used > self._last[1]:
            rate = (used - self._last[1]) / (now - self._last[0])
            wait = min(wait, 0.5 * (self.limit - used) / rate)
        self._last = (now, used)
        self._due = now + took + max(wait, self.shortest, took / self.share)
        return False
