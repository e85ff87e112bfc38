"""The processes a check starts (``--run``, ``--launch``, a roscore) and how they end.

Every command runs in a process group of its own, with stdout and stderr in a log file of the
check's own temporary folder, a private ``HOME``, ``ROS_HOME``, ``ROS_LOG_DIR`` and ``TMPDIR``
under that folder, only the environment a ROS program needs (:func:`child_env`), a limit on
the size of any file it writes and (the submission's commands) a lower scheduling priority.
The checker makes itself a *child subreaper* (``PR_SET_CHILD_SUBREAPER``): a descendant that
leaves its process group (``setsid``) or whose parent dies is re-parented to the checker, so
:meth:`Processes.stop` finds and ends the whole tree — a leftover ``/quat2zyx`` never answers
for the next submission.

Stopping is graceful first: SIGINT to every group at once (rospy and roslaunch shut down on
it; roslaunch gives its nodes 15 s and 2 s more, so it gets :data:`LAUNCH_GRACE`), then
SIGTERM, then SIGKILL, nodes before the roscore the check started, then every descendant that
is left.  No ROS import.
"""
import ctypes
import os
import re
import shlex
import signal
import subprocess
import time
from dataclasses import dataclass
from typing import List, Optional, Tuple

from cw1.checking import logs
from cw1.checking.q5 import part_for_file

__all__ = ["Command", "Proc", "Processes", "child_env", "parse_command", "FILE_SIZE_LIMIT",
           "NODE_GRACE", "LAUNCH_GRACE", "STUDENT_NICE"]

#: Largest file a started program may write [bytes] (its log included: a node that prints
#: without end is stopped by SIGXFSZ there).
FILE_SIZE_LIMIT = 64 * 1024 * 1024
#: Niceness added to the submission's commands (--run, --launch), not to the master.
STUDENT_NICE = 10
#: Seconds a node (rosrun) gets to end after SIGINT before SIGTERM.
NODE_GRACE = 5.0
#: Seconds roslaunch gets after SIGINT: more than the 15 s + 2 s it gives its own nodes.
LAUNCH_GRACE = 20.0
#: Seconds after SIGTERM before SIGKILL.
TERM_GRACE = 2.0

_PART_PREFIX = re.compile(r"^\s*(q4|q5b|q5d)\s*=\s*(.*)$", re.S)
# What a ROS program needs of the caller's environment; everything else stays behind.
_KEEP = re.compile(r"^(ROS_(?!NAMESPACE$|HOSTNAME$|IPV6$)\w+|ROSLISP_PACKAGE_DIRECTORIES|PATH|PYTHONPATH|"
                   r"LD_LIBRARY_PATH|CMAKE_PREFIX_PATH|PKG_CONFIG_PATH|VIRTUAL_ENV|LANG|LC_\w+|"
                   r"ROSCONSOLE_\w+)$")


@dataclass(frozen=True)
class Command:
    """One command to start.

    text: as given (without a ``PART=`` prefix); argv: the words run (a rosrun gets a node name
    of its own appended, ``__name:=...``, unless it has one); kind: "run", "launch" or
    "roscore"; parts: the parts its nodes answer ("q4", "q5b", "q5d"), declared with ``PART=``
    or read from the node file's name (rosrun) or the launch file's ``<node type=...>``
    (declared: given with ``PART=``);
    node_name: the node name given to a rosrun command ("" otherwise); node_file: the
    program rosrun runs ("" otherwise).
    """

    text: str
    argv: Tuple[str, ...]
    kind: str
    parts: Tuple[str, ...] = ()
    node_name: str = ""
    node_file: str = ""
    declared: bool = False


def parse_command(spec: str, kind: str, used_names=()) -> Command:
    """A Command from a ``--run`` / ``--launch`` value (``[PART=]CMD``).

    ValueError for an empty command.  ``used_names``: node names already given (a second
    ``rosrun`` of the same file gets ``_2``).
    """
    part = None
    m = _PART_PREFIX.match(spec)
    if m:
        part, spec = m.group(1), m.group(2)
    argv = shlex.split(spec)
    if not argv:
        raise ValueError("empty --%s command" % kind)
    node_name, node_file, parts = "", "", ()
    if argv[0] == "rosrun" and len(argv) >= 3:
        node_file = argv[2]
        if not any(a.startswith("__name:=") for a in argv[3:]):
            stem = re.sub(r"\W", "_", os.path.splitext(os.path.basename(node_file))[0]) or "node"
            base = stem if stem[0].isalpha() else "n_" + stem
            node_name, k = base, 2
            while node_name in used_names:
                node_name, k = "%s_%d" % (base, k), k + 1
            argv.append("__name:=" + node_name)
        else:
            node_name = [a for a in argv[3:] if a.startswith("__name:=")][0].split(":=", 1)[1]
        inferred = part_for_file(node_file)
        parts = (inferred,) if inferred else ()
    elif kind == "launch":
        parts = _launch_parts(argv)
    if part:
        parts = (part,)
    return Command(spec.strip(), tuple(argv), kind, parts, node_name, node_file, declared=bool(part))


def _launch_parts(argv) -> Tuple[str, ...]:
    """The parts of the nodes a ``roslaunch PKG FILE`` (or ``roslaunch PATH``) starts, from the
    ``type=`` of its ``<node>`` elements (the file itself and its includes are not run)."""
    words = [a for a in argv[1:] if ":=" not in a and not a.startswith("-")]
    path = None
    try:
        import roslaunch.rlutil
        paths = roslaunch.rlutil.resolve_launch_arguments(words)
        path = paths[0] if paths else None
    except Exception:       # roslaunch missing or the file not found: no parts known
        path = words[-1] if words and os.path.isfile(words[-1]) else None
    if not path:
        return ()
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            text = fh.read()
    except OSError:
        return ()
    found = []
    for m in re.finditer(r"<node\b[^>]*?\btype\s*=\s*[\"']([^\"']+)[\"']", text):
        part = part_for_file(m.group(1))
        if part and part not in found:
            found.append(part)
    return tuple(found)


def child_env(base_dir: str, environ=None) -> dict:
    """The environment of a started program: the ROS setup and PATH of ``environ`` (default
    os.environ) only, ROS_IP 127.0.0.1 unless set, the default rosconsole format, unbuffered
    Python, and HOME, ROS_HOME, ROS_LOG_DIR, TMPDIR in folders of ``base_dir``."""
    environ = os.environ if environ is None else environ
    env = {k: v for k, v in environ.items() if _KEEP.match(k)}
    env.setdefault("PATH", "/usr/local/bin:/usr/bin:/bin")
    env.setdefault("LANG", "C.UTF-8")
    if not env.get("ROS_IP"):
        env["ROS_IP"] = "127.0.0.1"
    env.update(ROSCONSOLE_FORMAT="[${severity}] [${time}]: ${message}", ROSCONSOLE_STDOUT_LINE_BUFFERED="1",
               PYTHONUNBUFFERED="1", PYTHONIOENCODING="utf-8", PYTHONDONTWRITEBYTECODE="1")
    for key, sub in (("HOME", "home"), ("ROS_HOME", "ros_home"), ("ROS_LOG_DIR", "ros_log"), ("TMPDIR", "tmp")):
        path = os.path.join(base_dir, sub)
        os.makedirs(path, exist_ok=True)
        env[key] = path
    return env


@dataclass
class Proc:
    """A started command: its Popen, log file and when it ended (monotonic s, None while running)."""

    command: Command
    popen: Optional[subprocess.Popen]
    log: str
    started: float
    ended: Optional[float] = None
    returncode: Optional[int] = None
    start_error: str = ""
    stopped_by_checker: bool = False

    def poll(self) -> Optional[int]:
        if self.popen is None:
            return self.returncode
        if self.returncode is None:
            rc = self.popen.poll()
            if rc is not None:
                self.returncode, self.ended = rc, time.monotonic()
        return self.returncode

    @property
    def running(self) -> bool:
        return self.poll() is None and self.popen is not None

    @property
    def exited_early(self) -> bool:
        """Ended (or never started) before the checker stopped it."""
        return (self.poll() is not None or self.popen is None) and not self.stopped_by_checker

    def text(self) -> str:
        return logs.read_log(self.log) if os.path.exists(self.log) else ""

    def first_error(self) -> str:
        if self.start_error:
            return self.start_error
        return logs.first_error(self.text())

    def cause(self) -> str:
        """Why it ended, never "" (:func:`cw1.checking.logs.ending_cause`; why it could not start)."""
        if self.start_error:
            return self.start_error
        return logs.ending_cause(self.text(), self.returncode)

    def exit_words(self) -> str:
        return logs.describe_exit(self.returncode) if self.returncode is not None else "still running"


def _set_child_subreaper():
    """prctl(PR_SET_CHILD_SUBREAPER, 1): orphaned descendants are re-parented to this process."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(36, 1, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _limits():
    import resource
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_SIZE_LIMIT, FILE_SIZE_LIMIT))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def _student_limits():
    """The limits, and a lower scheduling priority: a node that spins (a /tf flood) cannot
    starve the checker's timing or the other checks of a cohort running beside it."""
    _limits()
    os.nice(STUDENT_NICE)


class Processes:
    """The commands of one check, in start order; their logs in ``<base_dir>/logs``."""

    def __init__(self, base_dir: str, environ=None):
        self.base_dir = base_dir
        self.log_dir = os.path.join(base_dir, "logs")
        os.makedirs(self.log_dir, exist_ok=True)
        self.env = child_env(base_dir, environ)
        self.items: List[Proc] = []
        _set_child_subreaper()

    def start(self, command: Command) -> Proc:
        log = os.path.join(self.log_dir, "%02d_%s.log" % (len(self.items), _slug(command)))
        with open(log, "wb") as out:
            try:
                popen = subprocess.Popen(list(command.argv), stdout=out, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, start_new_session=True,
                                         env=self.env, cwd=self.env["HOME"],
                                         preexec_fn=_limits if command.kind == "roscore" else _student_limits)
                proc = Proc(command, popen, log, time.monotonic())
            except OSError as exc:
                proc = Proc(command, None, log, time.monotonic(), ended=time.monotonic(), returncode=127,
                            start_error="cannot start %s: %s" % (command.argv[0], exc.strerror or exc))
        self.items.append(proc)
        return proc

    def by_node_name(self, name: str) -> Optional[Proc]:
        name = name.lstrip("/")
        for p in self.items:
            if p.command.node_name and p.command.node_name == name:
                return p
        return None

    def descendants(self) -> List[int]:
        """PIDs of every living descendant of this process (from /proc), children first."""
        children = {}
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open("/proc/%s/stat" % entry, "rb") as fh:
                    stat = fh.read().decode("ascii", "replace")
            except OSError:
                continue
            rest = stat[stat.rfind(")") + 2:].split()
            if len(rest) > 1 and rest[0] != "Z":
                children.setdefault(int(rest[1]), []).append(int(entry))
        out, todo = [], [os.getpid()]
        while todo:
            for c in children.get(todo.pop(), ()):
                out.append(c)
                todo.append(c)
        return out

    def stop(self):
        """End every started command and everything they left (see the module doc)."""
        nodes = [p for p in self.items if p.command.kind != "roscore"]
        masters = [p for p in self.items if p.command.kind == "roscore"]
        self._stop_group(nodes)
        self._stop_group(masters)
        self._kill_leftovers()

    def _stop_group(self, procs):
        live = [p for p in procs if p.running]
        for p in live:
            p.stopped_by_checker = True
        for sig, grace in ((signal.SIGINT, None), (signal.SIGTERM, TERM_GRACE), (signal.SIGKILL, TERM_GRACE)):
            live = [p for p in live if p.running]
            if not live:
                return
            for p in live:
                try:
                    os.killpg(p.popen.pid, sig)
                except (ProcessLookupError, PermissionError):
                    pass
            deadline = time.monotonic() + (grace if grace is not None else
                                           max(LAUNCH_GRACE if p.command.kind == "launch" else NODE_GRACE
                                               for p in live))
            while time.monotonic() < deadline and any(p.running for p in live):
                time.sleep(0.02)

    def _kill_leftovers(self):
        """SIGINT (a ROS node left behind then unregisters), SIGTERM, then SIGKILL, to every
        descendant still alive (setsid children, orphans), and reap those re-parented to this
        process."""
        ours = {p.popen.pid for p in self.items if p.popen is not None}
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            pids = self.descendants()
            if not pids:
                break
            for pid in pids:
                try:
                    os.kill(pid, sig)
                except (ProcessLookupError, PermissionError):
                    pass
            deadline = time.monotonic() + TERM_GRACE
            while time.monotonic() < deadline and self.descendants():
                self._reap(ours)
                time.sleep(0.02)
        self._reap(ours)
        for p in self.items:
            p.poll()

    def _reap(self, ours):
        """Collect the exit status of re-parented descendants (our own Popen children are polled
        first, so that Popen keeps theirs)."""
        for p in self.items:
            p.poll()
        while True:
            try:
                pid, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                return
            if pid == 0:
                return
            if pid in ours:     # status lost to Popen: it then reports 0; keep what we saw
                continue


def _slug(command: Command) -> str:
    words = [os.path.splitext(os.path.basename(a))[0] for a in command.argv[:3]]
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", "_".join(words))[:60] or "command"
