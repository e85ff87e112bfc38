"""Running a student's build and check: in a bubblewrap sandbox, or (``--no-sandbox``) without.

The sandbox of one run (:meth:`Runner.command`, after :meth:`.capacity.Group.prefix` in
:meth:`Runner.run`)::

    [sh -c 'echo $$ > .../cgroup.procs ...; exec "$@"' | systemd-run --scope -p TasksMax=...]
                                       the run's cgroup, entered before anything else starts
    [bwrap --dev-bind / / --tmpfs /root --ro-bind /root/cw1 ... --]
                                       as root, when nobody could not reach what the grading needs
                                       (a checkout in /root): a mount namespace that lays it open
    [setpriv --reuid=65534 ...]        as root: the run drops to the user nobody first
    prlimit --cpu --as --fsize --nofile --core=0 --
    bwrap --unshare-user --unshare-pid --unshare-net --unshare-ipc --unshare-uts --unshare-cgroup-try
          --disable-userns --die-with-parent --new-session --cap-drop ALL
          --ro-bind / / --dev /dev --proc /proc
          --tmpfs over HOME, /home, /root, /tmp, /var/tmp, /dev/shm, /run, the cohort folder, OUT and
            the grader's work folder (every student's), then read-only binds of what the grading
            needs under them (this package, its workspace, the venv), then
          --bind WORKSPACE (the student's own, the only writable place)
          -- bash ...

* its own network namespace: only loopback, up; the check's roscore there on 11311 (no clash
  between workers, no way to the marker's network or the host's loopback listeners);
* its own PID namespace with bubblewrap's init as PID 1 and ``--die-with-parent``: when the run
  ends or is killed, every process in it ends (also ones that called setsid);
* the file system read-only, with the folders above hidden by empty tmpfs mounts (size-limited),
  so other students' work, the cohort, OUT and the marker's home cannot be read or written;
* no capabilities, no setuid (bubblewrap sets no_new_privs), no nested user namespaces; as
  root, the run first becomes ``nobody`` (root without capabilities could still write what root
  owns, e.g. the kernel's sysctls);
* limits per process (prlimit): CPU seconds, address space, file size, open files; the wall time
  of the whole run (:meth:`Runner.run` kills it: the sandbox and all in it end);
* the capacity of the whole run (:class:`cw1.cohort.limits.Capacity`): a cgroup of its own
  (:mod:`.capacity`; its first process enters it, before the sandbox starts) bounds its
  processes and threads and its memory together, and the work folder's size is watched
  (:class:`~.capacity.DiskWatch`).  A run that reaches a limit is stopped: every process of it
  but the checker is killed, the checker is asked to stop (SIGTERM: it sends what it graded so
  far) and given :data:`LIMIT_GRACE` s, then the cgroup is killed; :attr:`RunResult.limit` says
  which limit.

The checker's result leaves the sandbox through a pipe (:class:`ResultChannel`), whose write
end only the checker holds (``--result-fd``), never through a file the sandbox can write.

Without the sandbox a run is a process group of its own with the same limits, HOME and TMPDIR in
its workspace and its own master port; processes that leave the group are looked for by a token
in their environment and killed (best effort), and the cgroup, where there is one, holds them all.
"""
from __future__ import annotations

import functools
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import time
import uuid
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

from cw1.cohort.limits import Capacity

from .capacity import Cgroups, DiskWatch

__all__ = ["SandboxUnavailable", "Limits", "RunResult", "ResultChannel", "Runner", "clean_env", "kill_all", "NOBODY",
           "LIMIT_GRACE", "CHANNEL_LIMIT"]

NOBODY = (65534, 65534)
CLEAN_PATH = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
# What the grading inside needs from the grader's environment (a sourced workspace of cw1).
_KEEP = ("CMAKE_PREFIX_PATH", "PYTHONPATH", "LD_LIBRARY_PATH", "PKG_CONFIG_PATH", "ROSLISP_PACKAGE_DIRECTORIES",
         "VIRTUAL_ENV")
_DROP_ROS = ("ROS_MASTER_URI", "ROS_IP", "ROS_HOSTNAME", "ROS_IPV6", "ROS_NAMESPACE", "ROS_HOME", "ROS_LOG_DIR")
_TOKEN_VAR = "CW1_COHORT_RUN"
_SMALL_TMPFS = 1024 * 1024      # bytes: the empty tmpfs over a hidden folder other than /tmp and its like
_NAMESPACE_HINT = (": it needs user namespaces (sysctl kernel.unprivileged_userns_clone=1, user.max_user_namespaces > 0;"
                   " not in a chroot; in a container, one that allows them)")
_LIVE = set()
_LIVE_LOCK = threading.Lock()
#: Seconds a checker is given to stop and send what it graded once its sandbox reached a limit.
LIMIT_GRACE = 30.0
#: The most a checker may send through its result channel [bytes] (its result and its report).
CHANNEL_LIMIT = 24 * 1024 * 1024


class SandboxUnavailable(Exception):
    """The sandbox cannot be made here; the message says why and what to do."""


@dataclass(frozen=True)
class Limits:
    """Per-process limits of a run: CPU seconds, address space and file size (bytes), open files."""

    cpu_s: int = 600
    memory_bytes: int = 4 * 1024 ** 3
    file_bytes: int = 64 * 1024 ** 2
    open_files: int = 4096
    tmpfs_bytes: int = 64 * 1024 ** 2


@dataclass
class RunResult:
    """How a run ended: returncode (None when the grader ended it), timed_out (the wall time),
    interrupted (the stop event), seconds; limit: the capacity limit it reached ("processes",
    "memory", "disk", or ""); peak: the most it had at once, where known ({"tasks",
    "memory_bytes", "disk_bytes"}: numbers or None)."""

    returncode: Optional[int]
    timed_out: bool
    interrupted: bool
    seconds: float
    limit: str = ""
    peak: Dict[str, Optional[int]] = field(default_factory=dict)


class ResultChannel:
    """The pipe a checker sends its result through (``--result-fd``), out of the sandbox.

    The grader keeps the read end and reads it in a thread while the run goes on (at most
    ``limit`` bytes: beyond, the rest is not read and :attr:`too_long` is set); the write end
    :attr:`fd` is passed to the run's first process alone and closed here once it started.  Only
    the checker holds it then: it makes it non-inheritable and itself non-dumpable, so the
    student's processes (the same user) cannot write it, nor open it through ``/proc``.
    :attr:`data` is what came, complete once :meth:`finish` returned."""

    def __init__(self, limit: int = CHANNEL_LIMIT):
        self._read_fd, self.fd = os.pipe()
        self.limit = limit
        self.data = b""
        self.too_long = False
        self._thread = threading.Thread(target=self._read, name="result-channel", daemon=True)
        self._writer_open = True

    def _read(self):
        chunks, size, fd = [], 0, self._read_fd
        try:
            while True:
                chunk = os.read(fd, 65536)
                if not chunk:
                    break
                size += len(chunk)
                if size > self.limit:
                    self.too_long = True
                    break
                chunks.append(chunk)
        finally:
            self.data = b"".join(chunks)
            os.close(fd)

    def started(self):
        """The run started: the grader's copy of the write end is closed, the reading begins."""
        self.close_writer()
        self._thread.start()

    def close_writer(self):
        if self._writer_open:
            self._writer_open = False
            os.close(self.fd)

    def finish(self, timeout: float = 10.0) -> bytes:
        """What came through the channel once every writer is gone (the run has ended)."""
        self.close_writer()
        if self._thread.ident is not None:
            self._thread.join(timeout)
        elif self._read_fd is not None:         # the run never started: nothing was read
            os.close(self._read_fd)
        self._read_fd = None
        return self.data


def _ns_pids(pid: int) -> List[int]:
    """The pids of a process in each PID namespace from /proc's down to its own (``NSpid``):
    one number for a process of the grader's namespace, two for one in a sandbox."""
    try:
        with open("/proc/%d/status" % pid) as fh:
            for line in fh:
                if line.startswith("NSpid:"):
                    return [int(w) for w in line.split()[1:]]
    except (OSError, ValueError):
        pass
    return []


def clean_env(base: Dict[str, str], workspace: str, master_port: int = 11311) -> Dict[str, str]:
    """The environment of a run: the ROS setup of ``base`` (this package's sourced workspace),
    a clean PATH (Debian's programs, no pyenv), HOME, ROS_HOME, ROS_LOG_DIR and TMPDIR in the
    workspace, a loopback master on ``master_port``; nothing else of the caller's."""
    env = {k: v for k, v in base.items() if k in _KEEP or (k.startswith("ROS_") and k not in _DROP_ROS)}
    home = os.path.join(workspace, "home")
    env.update(PATH=CLEAN_PATH, HOME=home, ROS_HOME=os.path.join(workspace, "ros_home"),
               ROS_LOG_DIR=os.path.join(workspace, "ros_home", "log"), TMPDIR=os.path.join(workspace, "tmp"),
               LANG="C.UTF-8", PYTHONDONTWRITEBYTECODE="1", PYTHONUNBUFFERED="1", TERM="dumb",
               ROS_MASTER_URI="http://127.0.0.1:%d" % master_port, ROS_IP="127.0.0.1",
               ROSCONSOLE_FORMAT="[${severity}] [${time}]: ${message}", ROSCONSOLE_STDOUT_LINE_BUFFERED="1")
    for sub in ("home", "ros_home", "tmp"):
        os.makedirs(os.path.join(workspace, sub), exist_ok=True)
    return env


def _depth(path: str) -> int:
    return len([p for p in path.split("/") if p])


def _under(path: str, top: str) -> bool:
    return path == top or path.startswith(top.rstrip("/") + "/")


def _closed_ancestor(path: str) -> Optional[str]:
    """The topmost folder above ``path`` that others (the user nobody) may not enter, or None."""
    parts = path.strip("/").split("/")[:-1]
    here = ""
    for part in parts:
        here += "/" + part
        try:
            if not os.stat(here).st_mode & 0o001:
                return here
        except OSError:
            return None
    return None


@functools.lru_cache(maxsize=None)
def _bwrap_options(bwrap: str) -> frozenset:
    """The options this bubblewrap knows, from its --help (empty when it cannot be run)."""
    if not bwrap:
        return frozenset()
    try:
        text = subprocess.run([bwrap, "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              stdin=subprocess.DEVNULL, timeout=10, env={"PATH": CLEAN_PATH}).stdout
    except (OSError, subprocess.SubprocessError):
        return frozenset()
    return frozenset(re.findall(r"^\s+(--[a-z0-9-]+)", text.decode("utf-8", "replace"), re.M))


def kill_all():
    """Kill every run in progress (Ctrl-C): each sandbox, and everything in it, ends."""
    with _LIVE_LOCK:
        procs = list(_LIVE)
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def _kill_marked(token: str):
    """Kill the processes whose environment carries the run's token (outside a sandbox)."""
    needle = ("%s=%s" % (_TOKEN_VAR, token)).encode()
    me = os.getpid()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == me:
            continue
        try:
            with open("/proc/%s/environ" % entry, "rb") as fh:
                if needle in fh.read().split(b"\0"):
                    os.kill(int(entry), signal.SIGKILL)
        except (OSError, ProcessLookupError):
            continue


class Runner:
    """Runs the commands of one grading: in the sandbox (default) or without it.

    hide: folders the sandbox hides (the cohort folder, OUT, the grader's work folder); need:
    folders it must still see read-only (this package, its workspace, the venv, the checker);
    limits: per-process limits; bwrap: the bubblewrap program (found on PATH when None);
    capacity: the limits of each run as a whole; cgroups: where each run gets its cgroup
    (:func:`.capacity.open_cgroups`), None where there is none (then processes and memory are
    bounded per process only; the work folder's size is watched either way).
    """

    def __init__(self, sandbox: bool = True, hide: Sequence[str] = (), need: Sequence[str] = (),
                 limits: Optional[Limits] = None, bwrap: Optional[str] = None, capacity: Optional[Capacity] = None,
                 cgroups: Optional[Cgroups] = None):
        self.sandbox = sandbox
        self.limits = limits or Limits()
        self.capacity = capacity or Capacity()
        self.cgroups = cgroups
        self.as_nobody = sandbox and os.geteuid() == 0
        self.bwrap = bwrap or shutil.which("bwrap") or ""
        home = os.path.expanduser("~")
        hidden = {os.path.realpath(p) for p in (home, "/home", "/root", "/tmp", "/var/tmp", "/dev/shm", "/run")
                  if os.path.isdir(p)}
        hidden |= {os.path.realpath(p) for p in hide if p}
        hidden.discard("/")
        self.hidden = sorted(hidden)
        # by their real paths: a bind onto a path through a link fails (the link's folder is
        # bound already, and the link resolves inside the sandbox once its target is bound)
        self.needed = sorted({os.path.realpath(p) for p in need if p and os.path.exists(p)})
        # a tmpfs of limited size needs bubblewrap 0.7 (Debian 12 has 0.8; Ubuntu 20.04 0.4)
        self._sized_tmpfs = sandbox and "--size" in _bwrap_options(self.bwrap)
        # As root the sandbox runs as nobody, who may not reach what it needs (a checkout in
        # /root, mode 0700): a first bubblewrap, still root, lays those paths open (see _staging).
        self._stage = self._staging()

    def _size(self, size: int) -> List[str]:
        return ["--size", str(size)] if self._sized_tmpfs else []

    def _staging(self) -> List[str]:
        """As root: the options of a first bubblewrap (root, no user namespace: a mount namespace
        only) under which nobody can reach every needed path.  A folder on the way that nobody
        may not enter (``/root``, mode 0700) gets an empty tmpfs of mode 0755 over it, the
        folders between made (0755) and the needed path bound back; the sandbox proper, as
        nobody, hides that folder again and binds the needed path from there.  [] when nobody
        reaches everything (or not as root)."""
        if not self.as_nobody:
            return []
        closed = {}
        for p in self.needed:
            top = _closed_ancestor(p)
            if top:
                closed[p] = top
        # a needed path inside another one that is laid open comes with it
        staged = [p for p in sorted(closed) if not any(q != p and _under(p, q) for q in closed)]
        tops, dirs = set(), set()
        for p in staged:
            top = closed[p]
            tops.add(top)
            parent = os.path.dirname(p)
            while parent != top:
                dirs.add(parent)
                parent = os.path.dirname(parent)
        out = []
        for top in sorted(tops, key=_depth):
            out += ["--perms", "0755"] + self._size(_SMALL_TMPFS) + ["--tmpfs", top]
        for d in sorted(dirs, key=lambda d: (_depth(d), d)):
            out += ["--perms", "0755", "--dir", d]
        for p in sorted(staged, key=lambda p: (_depth(p), p)):
            out += ["--ro-bind", p, p]
        return out

    def hide(self, path: str):
        """Hide one more folder in every sandbox (the work folder, made after the runner)."""
        self.hidden = sorted(set(self.hidden) | {os.path.realpath(path)})

    # ---------------------------------------------------------------------------------------
    def _limits_prefix(self) -> List[str]:
        lim = self.limits
        return ["prlimit", "--cpu=%d" % lim.cpu_s, "--as=%d" % lim.memory_bytes, "--fsize=%d" % lim.file_bytes,
                "--nofile=%d" % lim.open_files, "--core=0", "--"]

    def _mounts(self, workspace: str) -> List[str]:
        ops = []
        for p in self.hidden:
            size = self.limits.tmpfs_bytes if p in ("/tmp", "/var/tmp", "/dev/shm") else _SMALL_TMPFS
            ops.append((_depth(p), 0, p, self._size(size) + ["--tmpfs", p]))
        for p in self.needed:
            if any(_under(p, h) for h in self.hidden):
                ops.append((_depth(p), 1, p, ["--ro-bind", p, p]))
        ops.append((_depth(workspace), 2, workspace, ["--bind", workspace, workspace]))
        out = []
        for _, _, _, args in sorted(ops):
            out += args
        return out

    def command(self, argv: Sequence[str], workspace: str) -> List[str]:
        """The full command line that runs argv for a student whose workspace is ``workspace``."""
        if not self.sandbox:
            return self._limits_prefix() + list(argv)
        prefix = []
        if self._stage:
            prefix = [self.bwrap, "--dev-bind", "/", "/", "--die-with-parent"] + self._stage + ["--"]
        if self.as_nobody:
            prefix += ["setpriv", "--reuid=%d" % NOBODY[0], "--regid=%d" % NOBODY[1], "--clear-groups",
                      "--inh-caps=-all", "--"]
        bw = [self.bwrap, "--unshare-user", "--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts",
              "--unshare-cgroup-try", "--disable-userns", "--die-with-parent", "--new-session",
              "--cap-drop", "ALL", "--hostname", "cw1-sandbox",
              "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc"]
        bw += self._mounts(os.path.realpath(workspace))
        bw += ["--chdir", os.path.realpath(workspace), "--"]
        return prefix + self._limits_prefix() + bw + list(argv)

    def prepare(self, workspace: str):
        """Make the workspace the run's own (as root: owned by nobody, who runs in the sandbox)."""
        if self.as_nobody:
            for here, dirs, files in os.walk(workspace):
                for name in [here] + [os.path.join(here, n) for n in dirs + files]:
                    try:
                        os.lchown(name, NOBODY[0], NOBODY[1])
                    except OSError:
                        pass

    def work_parent(self) -> str:
        """Where the work folders go: the temporary folder, or /tmp when the sandbox runs as
        nobody and nobody cannot reach the temporary folder (a private TMPDIR)."""
        parent = tempfile.gettempdir()
        if self.as_nobody:
            path = os.path.realpath(parent)
            while True:
                if not os.stat(path).st_mode & 0o001:
                    return "/tmp"
                if path == "/":
                    return parent
                path = os.path.dirname(path)
        return parent

    def probe(self):
        """Raise SandboxUnavailable when a sandbox cannot be made here (no bubblewrap, no user
        namespaces, ...), with the reason."""
        if not self.sandbox:
            return
        if not self.bwrap:
            raise SandboxUnavailable("bubblewrap (bwrap) is not installed: apt-get install bubblewrap, "
                                     "or give --no-sandbox to run student code with your own privileges")
        for tool in ("prlimit",) + (("setpriv",) if self.as_nobody else ()):
            if not shutil.which(tool):
                raise SandboxUnavailable("%s (util-linux) is not installed" % tool)
        ws = tempfile.mkdtemp(prefix="cw1_sandbox_probe_", dir=self.work_parent())
        try:
            os.chmod(ws, 0o755)
            self.prepare(ws)
            script = 'echo ok > probe && cat /proc/net/dev && for p; do test -r "$p" || echo "cannot read $p"; done'
            proc = subprocess.run(self.command(["/bin/sh", "-c", script, "sh"] + self.needed, ws),
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                  timeout=30, env={"PATH": CLEAN_PATH})
            text = proc.stdout.decode("utf-8", "replace").strip()
            if proc.returncode != 0 or not os.path.isfile(os.path.join(ws, "probe")):
                said = " ".join(text.splitlines()[-2:]) or "exit status %s" % proc.returncode
                raise SandboxUnavailable(
                    "bubblewrap cannot make the sandbox here (%s)%s, or give --no-sandbox to run student code "
                    "with your own privileges" % (said, _NAMESPACE_HINT if "namespace" in said.lower() else ""))
            unreadable = [ln[len("cannot read "):] for ln in text.splitlines() if ln.startswith("cannot read ")]
            if unreadable:
                raise SandboxUnavailable(
                    "in the sandbox%s cannot read %s, which the grading needs: make it readable for others%s"
                    % (" the user nobody" if self.as_nobody else "", ", ".join(unreadable),
                       ", or run grade_cohort.py as a plain user" if self.as_nobody else ""))
            interfaces = [ln.split(":")[0].strip() for ln in text.splitlines()
                          if ":" in ln and not ln.startswith(("cannot read", "Inter-", " face"))]
            if interfaces != ["lo"]:
                raise SandboxUnavailable("the sandbox's network namespace has interfaces %s, not only lo"
                                         % ", ".join(interfaces))
        except subprocess.TimeoutExpired:
            raise SandboxUnavailable("bubblewrap did not start within 30 s") from None
        finally:
            shutil.rmtree(ws, ignore_errors=True)

    # ---------------------------------------------------------------------------------------
    def run(self, argv: Sequence[str], workspace: str, env: Dict[str, str], log: str, timeout: float,
            stop: Optional[threading.Event] = None, channel: Optional[ResultChannel] = None) -> RunResult:
        """Run argv (in the sandbox of ``workspace``) with its output to the file ``log``; wait at
        most ``timeout`` s (then kill it: timed_out), or until ``stop`` is set (interrupted), or
        until the run reaches a limit of its capacity (limit: it is stopped, a checker first
        asked to send what it graded).  channel: the checker's result channel (its write end is
        passed to the run's first process)."""
        started = time.monotonic()
        if timeout <= 0:
            return RunResult(None, True, False, 0.0)
        token = uuid.uuid4().hex
        env = dict(env)
        env[_TOKEN_VAR] = token
        group = None
        if self.cgroups is not None:
            try:
                group = self.cgroups.group()
            except OSError as exc:           # the run goes on with the per-process limits, and says so
                with open(log, "ab") as out:
                    out.write(("grade_cohort: no cgroup for this run (%s): processes and memory are bounded per "
                               "process only\n" % (exc.strerror or exc)).encode())
        watch = DiskWatch(workspace, self.capacity.disk_bytes)
        command = (group.prefix() if group is not None else []) + self.command(argv, workspace)
        try:
            with open(log, "ab") as out:
                proc = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                        env=env, cwd=workspace, start_new_session=True,
                                        pass_fds=(channel.fd,) if channel is not None else ())
        except BaseException:
            if group is not None:
                group.remove()
            raise
        if channel is not None:
            channel.started()
        with _LIVE_LOCK:
            _LIVE.add(proc)
        timed_out = interrupted = False
        limit = ""
        peak: Dict[str, Optional[int]] = {}
        try:
            if group is not None:
                group.started(proc.pid)
            deadline = started + timeout
            while True:
                try:
                    proc.wait(timeout=min(0.1, max(0.01, deadline - time.monotonic())))
                    break
                except subprocess.TimeoutExpired:
                    pass
                if stop is not None and stop.is_set():
                    interrupted = True
                    break
                if time.monotonic() >= deadline:
                    timed_out = True
                    break
                limit = (group.hit() if group is not None else "") or ("disk" if watch.over() else "")
                if limit:
                    if channel is not None and group is not None:
                        self._stop_for_limit(proc, group, deadline)
                    break
        finally:
            if group is not None:
                group.kill()
            try:
                os.killpg(proc.pid, signal.SIGKILL)     # whatever is left in its group
            except (ProcessLookupError, PermissionError):
                pass
            proc.wait()
            with _LIVE_LOCK:
                _LIVE.discard(proc)
            if not self.sandbox:
                _kill_marked(token)
            if group is not None:
                if not (limit or timed_out or interrupted):
                    limit = group.hit()          # reached at the very end (a process the kernel killed)
                peak = group.peak()
                group.remove()
        if not (limit or timed_out or interrupted):
            watch.due_now()
            limit = "disk" if watch.over() else ""
        peak["disk_bytes"] = watch.peak
        code = None if (timed_out or interrupted or limit) else proc.returncode
        return RunResult(code, timed_out, interrupted, time.monotonic() - started, limit, peak)

    def _stop_for_limit(self, proc: subprocess.Popen, group, deadline: float):
        """The run of a check reached a limit: every process in its cgroup is killed but the
        sandbox's own (bubblewrap, outside its PID namespace, and its init, PID 1 inside) and the
        checker (PID 2 inside: bubblewrap's first child, which execs the checker; without the
        sandbox the run's first process), which gets SIGTERM: it stops what it started and sends
        what it graded.  Until it has ended, at most :data:`LIMIT_GRACE` s and never past the
        run's deadline; processes started meanwhile are killed too."""
        end = min(time.monotonic() + LIMIT_GRACE, deadline)
        told = False
        while proc.poll() is None and time.monotonic() < end:
            checker = None
            for pid in group.pids():
                ns = _ns_pids(pid)
                if self.sandbox:
                    if len(ns) < 2 or ns[-1] == 1:
                        continue
                    if ns[-1] == 2:
                        checker = pid
                        continue
                elif pid == proc.pid:
                    checker = pid
                    continue
                try:
                    os.kill(pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
            if checker is None:
                return                          # the checker is gone: nothing will be sent
            if not told:
                try:
                    os.kill(checker, signal.SIGTERM)
                except (ProcessLookupError, PermissionError):
                    return
                told = True
            try:
                proc.wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                pass
