"""What a process's log says went wrong (pure Python, no ROS import).

The checker starts a submission's nodes (``rosrun ...``, ``roslaunch ...``) with stdout and
stderr in one log file.  When a process exits or misbehaves, the report gives its first error in
words a marker can paste:

* :func:`read_log`: the beginning and the end of a log of any size, never the whole file;
* :func:`first_error`: the first error of a log as one line (a Python traceback's exception and
  the innermost frame of the submission's own code, a SyntaxError's line, a first line written
  with Windows line endings, a program rosrun cannot run, roslaunch's own errors, a process
  killed by a signal), "" when the log shows none;
* :func:`callback_errors`: the exceptions rospy caught in topic callbacks ("bad callback") and
  service handlers ("Error processing request"): how many, the first one, its named cause;
* :func:`describe_exit`: an exit status in words ("exit status 1", "killed by SIGKILL").

File paths taken from a log are shown by their base name (``cw1q5b_node.py``), never the folders
of the machine that ran the check.
"""
from __future__ import annotations

import ast
import os
import re
import signal
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

__all__ = ["SKIPPED_MARK", "CRLF_SHEBANG", "PYTHON_SHEBANG", "TUPLE_ASSERT_CAUSE", "read_log",
           "first_error", "ending_cause", "CallbackErrors", "callback_errors", "describe_exit"]

#: The line :func:`read_log` puts between the beginning and the end of a log it did not read
#: whole (``%d``: the number of bytes left out).
SKIPPED_MARK = "[... %d bytes of the log not shown ...]"

#: The first line of a node file written with Windows line endings (``%s``: the interpreter
#: named, with its carriage return written ``\\r``).
CRLF_SHEBANG = ("Windows line endings (CRLF): the first line of the node file names the interpreter "
                "'%s', which does not exist; convert the file with dos2unix")
#: ``#!/usr/bin/env python`` on a machine without ``python`` (Ubuntu 20.04, Debian).
PYTHON_SHEBANG = ("the first line asks for 'python', which this machine does not have: "
                  "use #!/usr/bin/env python3")
#: The template's ``assert isinstance(joints_readings, list)`` given ``msg.position[:5]``.
TUPLE_ASSERT_CAUSE = ("msg.position[:5] is a tuple, so the template's assert isinstance(joints_readings, list) "
                      "fails on every message: pass list(msg.position[:5])")

_NOT_EXECUTABLE = "%s is not executable (no run bit: chmod +x it; zip archives from Windows lose it)"
_MAX_TEXT = 300          # longest exception message quoted
_MAX_SOURCE = 120        # longest source line quoted

# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------


def read_log(path, head: int = 65536, tail: int = 65536) -> str:
    """The text of a log file: all of it when it holds at most ``head + tail`` bytes, else its
    first ``head`` bytes, a line :data:`SKIPPED_MARK` and its last ``tail`` bytes (from the
    first line start within them).  Decoded as UTF-8 with errors replaced; reads at most
    ``head + tail`` bytes whatever the size of the file.  Raises OSError when the file cannot
    be read, ValueError for a negative ``head`` or ``tail``.
    """
    if head < 0 or tail < 0:
        raise ValueError("head and tail must be >= 0, got %d and %d" % (head, tail))
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size <= head + tail:
            return fh.read(head + tail).decode("utf-8", "replace")
        first = fh.read(head)
        fh.seek(size - tail)
        last = fh.read(tail)
    if not first.endswith(b"\n"):
        newline = last.find(b"\n")
        if 0 <= newline < len(last) - 1:        # start the end part at a line start
            last = last[newline + 1:]
    skipped = size - len(first) - len(last)
    text = first.decode("utf-8", "replace")
    if text and not text.endswith("\n"):
        text += "\n"
    return text + SKIPPED_MARK % skipped + "\n" + last.decode("utf-8", "replace")


# --------------------------------------------------------------------------------------------
# lines of a log
# --------------------------------------------------------------------------------------------
_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b\][^\x07\x1b]*(?:\x07|\x1b\\)?")
_PATH = re.compile(r"(?<![\w.])(?:~|\.{1,2})?/(?:[^\s/'\"\[\]():,]+/)+([^\s/'\"\[\]():,]+)")


def _short_paths(text: str) -> str:
    """Every absolute path in ``text`` replaced by its base name."""
    return _PATH.sub(lambda m: m.group(1), text)


def _clip(text: str, n: int) -> str:
    text = text.strip()
    return text if len(text) <= n else text[:n - 3].rstrip() + "..."


def _lines(text: str) -> List[str]:
    """The lines of a log: terminal escapes removed, a carriage return ending a line dropped,
    and the Python-list form of a traceback that rospy writes for a failed service request
    (``['Traceback (most recent call last):\\n', '  File ...']``) written out as lines."""
    out = []
    for line in _ANSI.sub("", text).split("\n"):
        line = line.rstrip("\r")
        stripped = line.strip()
        if stripped.startswith("['Traceback (most recent call last)") and stripped.endswith("]") \
                and len(stripped) < 200000:
            try:
                parts = ast.literal_eval(stripped)
            except (ValueError, SyntaxError, MemoryError, RecursionError):
                parts = None
            if isinstance(parts, list) and all(isinstance(p, str) for p in parts):
                out.extend(l.rstrip("\r") for l in "".join(parts).split("\n"))
                continue
        out.append(line)
    return out


# --------------------------------------------------------------------------------------------
# Python tracebacks
# --------------------------------------------------------------------------------------------
_TB_HEADER = "Traceback (most recent call last):"
_FRAME = re.compile(r'^\s*File "(?P<path>[^"]+)", line (?P<line>\d+)(?:, in (?P<func>.+))?\s*$')
_CARETS = re.compile(r"^\s*[~^]+[~^ ]*$")
_EXCEPTION = re.compile(r"^(?P<name>[A-Za-z_][\w.]*)(?::(?P<msg>.*))?$")
_SYNTAX = ("SyntaxError", "IndentationError", "TabError")
_LIBRARY = re.compile(r"/(?:dist|site)-packages/|/lib/python\d(?:\.\d+)?/|^/opt/ros/|^<")


@dataclass
class _Frame:
    path: str
    line: int
    func: str
    source: str

    @property
    def library(self) -> bool:
        if _LIBRARY.search(self.path):
            return True
        # catkin's devel-space relay of a Python node: exec(compile(fh.read(), ...))
        return "/devel" in self.path and self.source.startswith("exec(compile(")

    def where(self) -> str:
        text = "%s line %d" % (os.path.basename(self.path), self.line)
        if self.source:
            text += ": " + _clip(self.source, _MAX_SOURCE)
        return text


@dataclass
class _Traceback:
    frames: List[_Frame]
    exception: str           # "NameError: name 'x' is not defined" (first line), or ""
    end: int                 # index of the first line after it

    @property
    def student(self) -> Optional[_Frame]:
        """The innermost frame outside the Python and ROS libraries, else None."""
        for frame in reversed(self.frames):
            if not frame.library:
                return frame
        return None

    @property
    def name(self) -> str:
        return self.exception.split(":", 1)[0].strip()

    def describe(self) -> str:
        exc = _short_paths(_clip(self.exception or "an exception (its message is not in the log)", _MAX_TEXT))
        frame = self.student
        if frame is not None:
            text = "%s (%s)" % (exc, frame.where())
        elif self.frames:
            text = "%s (%s, in library code)" % (exc, self.frames[-1].where())
        else:
            text = exc
        hint = _hint(self.exception, frame)
        return text + "; " + hint if hint else text


def _parse_frames(lines: List[str], j: int) -> Tuple[List[_Frame], int]:
    frames = []
    n = len(lines)
    while j < n:
        m = _FRAME.match(lines[j])
        if not m:
            s = lines[j].strip()
            if s.startswith("[Previous line repeated") or (s.startswith("...") and "more" in s):
                j += 1
                continue
            break
        j += 1
        source = ""
        while j < n and lines[j][:1] in (" ", "\t") and not _FRAME.match(lines[j]):
            if not source and not _CARETS.match(lines[j]) and lines[j].strip():
                source = lines[j].strip()
            j += 1
        frames.append(_Frame(m.group("path"), int(m.group("line")), (m.group("func") or "").strip(), source))
    return frames, j


def _parse_exception(lines: List[str], j: int, look: int = 3) -> Tuple[str, int]:
    """The exception line at or just after index j (other output may come between)."""
    for k in range(j, min(j + look, len(lines))):
        line = lines[k]
        if line[:1] in (" ", "\t") or not line.strip():
            continue
        m = _EXCEPTION.match(line.strip())
        if m and (m.group("msg") is not None or _looks_like_exception(m.group("name"))):
            return line.strip(), k + 1
    return "", j


def _looks_like_exception(name: str) -> bool:
    last = name.rsplit(".", 1)[-1]
    return last.endswith(("Error", "Exception", "Interrupt", "Exit", "Warning")) or last in (
        "StopIteration", "GeneratorExit")


def _traceback_at(lines: List[str], i: int) -> Optional[_Traceback]:
    """The traceback starting at line i: a "Traceback (most recent call last):" header, or the
    bare File line of a SyntaxError (Python prints no header when the file does not compile)."""
    line = lines[i].strip()
    if line == _TB_HEADER:
        frames, j = _parse_frames(lines, i + 1)
        exception, end = _parse_exception(lines, j)
        return _Traceback(frames, exception, end)
    m = _FRAME.match(lines[i])
    if m and not m.group("func") and (i == 0 or not lines[i - 1].strip().startswith(("File ", _TB_HEADER))):
        frames, j = _parse_frames(lines, i)
        exception, end = _parse_exception(lines, j)
        if exception.split(":", 1)[0] in _SYNTAX:
            return _Traceback(frames, exception, end)
    return None


# --------------------------------------------------------------------------------------------
# named causes
# --------------------------------------------------------------------------------------------
#: numpy >= 2 aliases and the names that work in every numpy.
_NUMPY2 = {"atan2": "arctan2", "acos": "arccos", "asin": "arcsin", "atan": "arctan", "acosh": "arccosh",
           "asinh": "arcsinh", "atanh": "arctanh", "pow": "power", "concat": "concatenate",
           "permute_dims": "transpose", "bitwise_invert": "invert", "bitwise_left_shift": "left_shift",
           "bitwise_right_shift": "right_shift"}
_ROS_MODULES = ("rospy", "rosgraph", "roslib", "rospkg", "genpy", "tf", "tf2_ros", "tf2_py", "tf_conversions",
                "geometry_msgs", "sensor_msgs", "std_msgs", "tf2_msgs", "rosbag", "PyKDL")
_MODULES_BY_NAME = {"math": "import math", "np": "import numpy as np", "numpy": "import numpy",
                    "rospy": "import rospy", "tf2_ros": "import tf2_ros", "time": "import time",
                    "JointState": "from sensor_msgs.msg import JointState",
                    "TransformStamped": "from geometry_msgs.msg import TransformStamped",
                    "Quaternion": "from geometry_msgs.msg import Quaternion",
                    "TransformBroadcaster": "from tf2_ros import TransformBroadcaster"}


def _hint(exception: str, frame: Optional[_Frame]) -> str:
    """A named cause for an exception the course's submissions are known to raise, else ""."""
    source = frame.source if frame is not None else ""
    m = re.match(r"ModuleNotFoundError: No module named '([\w.]+)'", exception)
    if m:
        top = m.group(1).split(".")[0]
        if top.endswith(("_srv", "_msgs", "_msg")) or re.match(r"cw1q\d_", top):
            return ("the package %s was not built, or its workspace was not sourced "
                    "(catkin_make, then source devel/setup.bash)" % top)
        if top.endswith("_node"):
            return ("%s.py is imported by another node file: it must sit in the same folder as the file "
                    "importing it" % top)
        if top in _ROS_MODULES:
            return ("this Python has no ROS 1: the node runs with another python3 than the system's "
                    "(check its first line and PATH)")
        return ""
    m = re.match(r"ImportError: cannot import name '(\w+)' from '([\w.]+)'", exception)
    if m and m.group(2).endswith((".srv", ".msg")):
        package, kind = m.group(2).rsplit(".", 1)
        return ("the package %s has no %s %s: list %s.%s in add_%s_files of its CMakeLists.txt and rebuild"
                % (package, kind, m.group(1), m.group(1), kind, "service" if kind == "srv" else "message"))
    m = re.match(r"AttributeError: module 'numpy' has no attribute '(\w+)'", exception)
    if m and m.group(1) in _NUMPY2:
        return "np.%s exists only in numpy >= 2 (np.%s works everywhere)" % (m.group(1), _NUMPY2[m.group(1)])
    if exception.split(":", 1)[0] == "AssertionError" and re.match(
            r"assert\s*\(?\s*isinstance\(\s*[\w.]+\s*,\s*list\s*\)", source):
        return TUPLE_ASSERT_CAUSE
    m = re.match(r"NameError: name '(\w+)' is not defined", exception)
    if m and m.group(1) in _MODULES_BY_NAME:
        return "%s is used but never imported (%s)" % (m.group(1), _MODULES_BY_NAME[m.group(1)])
    if exception.startswith("ValueError: math domain error") and re.search(r"\ba(?:sin|cos)\(", source):
        return ("asin/acos of a number just outside [-1, 1] (rounding): clip the argument to [-1, 1] "
                "first")
    return ""


# --------------------------------------------------------------------------------------------
# first_error
# --------------------------------------------------------------------------------------------
_ENV_MISSING = re.compile(r"^(?:\S*/)?env: (?P<name>.+): No such file or directory$")
_BAD_INTERPRETER = re.compile(r"^(?:.*?: line \d+: )?(?P<path>[^:]+): (?P<interp>[^:]+): bad interpreter: (?P<why>.+)$")
_CANNOT_EXECUTE = re.compile(r"^(?:.*?: line \d+: )?(?P<path>[^:]+): cannot execute: required file not found$")
_PERMISSION = re.compile(r"^(?:.*?: line \d+: )?(?P<path>/[^:]+): Permission denied$")
_ROSRUN_MISSING = re.compile(r"^\[rosrun\] Couldn't find executable named (?P<name>\S+)(?: below (?P<dir>.+))?$")
_ROSRUN_NOT_FILES = "[rosrun] Found the following, but they're either not files,"
_ROSRUN_NON_UNIQUE = "[rosrun] You have chosen a non-unique executable"
_ROSPACK = re.compile(r"^\[rospack\] Error: (?:package|stack) '(?P<pkg>[^']+)' not found")
_RLEXCEPTION = re.compile(r"^RLException: (?P<msg>.+)$")
_CANNOT_LAUNCH = re.compile(r"^ERROR: cannot launch node of type \[(?P<type>[^\]]+)\]: (?P<why>.*)$")
_DIED = re.compile(r"^\[(?P<name>[^\]]+)\] process has died \[pid \d+, exit code (?P<code>-?\d+)")
# a shell's report of a child killed by a signal: the word alone, or "...: line 3:  1234 Killed  cmd"
_SIGNAL_WORDS = r"(?P<what>Killed|Segmentation fault|Aborted|Terminated|Bus error|Floating point exception|" \
                r"Illegal instruction)(?: \(core dumped\))?"
_SHELL_SIGNAL = re.compile(r"^(?:%s|.*?: line \d+:\s+\d+\s+%s(?:\s.*)?)$"
                           % (_SIGNAL_WORDS, _SIGNAL_WORDS.replace("?P<what>", "?P<what2>")))
_FATAL_PYTHON = re.compile(r"^Fatal Python error: (?P<msg>.+)$")
_SHELL_SIGNALS = {"Killed": "SIGKILL", "Segmentation fault": "SIGSEGV", "Aborted": "SIGABRT",
                  "Terminated": "SIGTERM", "Bus error": "SIGBUS", "Floating point exception": "SIGFPE",
                  "Illegal instruction": "SIGILL"}
_GENERIC = re.compile(r"^(?:\[(?:ERROR|FATAL)\] \[[\d.]+\]: |(?:ERROR|FATAL|Error|Fatal error): )(?P<msg>.+)$")
_QUOTES = "'\"`\u2018\u2019"
#: Exceptions of a process that was stopped, skipped by first_error.
_STOPPED = ("KeyboardInterrupt", "ROSInterruptException")


def _shebang_name(name: str) -> str:
    """An interpreter name as shown in a message: quotes removed, a carriage return as \\r."""
    name = name.strip(_QUOTES)
    if name.endswith("^M"):
        name = name[:-2] + "\r"
    return name.replace("\r", "\\r")


def _recognise(lines: List[str], i: int) -> Optional[str]:
    """The error that starts at line i, in words, or None."""
    line = lines[i]
    stripped = line.strip()
    tb = _traceback_at(lines, i)
    if tb is not None:
        # the process being stopped (Ctrl-C, the checker's SIGINT) is not its error
        return None if tb.name.rsplit(".", 1)[-1] in _STOPPED else tb.describe()
    m = _ENV_MISSING.match(stripped)
    if m:
        name = _shebang_name(m.group("name"))
        if name.endswith("\\r"):
            return CRLF_SHEBANG % name
        if name == "python":
            return PYTHON_SHEBANG
        return "the first line asks for '%s', which this machine does not have" % name
    m = _BAD_INTERPRETER.match(stripped)
    if m:
        name = _shebang_name(m.group("interp"))
        if name.endswith("\\r"):
            return CRLF_SHEBANG % name
        return ("%s: the first line names the interpreter '%s', which this machine does not have (%s)"
                % (os.path.basename(m.group("path")), name, m.group("why").strip()))
    m = _CANNOT_EXECUTE.match(stripped)
    if m:
        return ("%s cannot be run: the interpreter named on its first line does not exist (Windows line "
                "endings in that line, or a path this machine does not have); use #!/usr/bin/env python3 "
                "and convert the file with dos2unix" % os.path.basename(m.group("path")))
    m = _PERMISSION.match(stripped)
    if m:
        return _NOT_EXECUTABLE % os.path.basename(m.group("path"))
    m = _ROSRUN_MISSING.match(stripped)
    if m:
        name = os.path.basename(m.group("name"))
        following = [l.strip() for l in lines[i + 1:i + 3]]
        if m.group("dir") is None or _ROSRUN_NOT_FILES in following:
            if m.group("dir") is None:
                return "rosrun: %s does not exist or is not executable (chmod +x it)" % name
            return _NOT_EXECUTABLE % name
        return "rosrun: no program named %s in the package %s" % (name, os.path.basename(m.group("dir").rstrip("/")))
    if stripped.startswith(_ROSRUN_NON_UNIQUE):
        found = []
        for l in lines[i + 1:i + 40]:
            mm = re.match(r"^\d+\) (.+)$", l.strip())
            if not mm:
                break
            tail = "/".join(mm.group(1).rstrip("/").split("/")[-2:])
            if tail not in found:
                found.append(tail)
        return ("rosrun found several programs of that name in the package (%s): keep one, or name it "
                "with its folder" % ", ".join(found))
    m = _ROSPACK.match(stripped)
    if m:
        return ("package '%s' not found: it is not built in the workspace, or the workspace's "
                "devel/setup.bash is not sourced" % m.group("pkg"))
    m = _RLEXCEPTION.match(stripped)
    if m:
        return "roslaunch: " + _short_paths(_clip(m.group("msg"), _MAX_TEXT))
    m = _CANNOT_LAUNCH.match(stripped)
    if m:
        node_type, why = m.group("type"), m.group("why").strip()
        if why == node_type.split("/", 1)[0]:
            why = "package '%s' not found" % why
        return "roslaunch cannot launch node of type [%s]: %s" % (node_type, _short_paths(_clip(why, _MAX_TEXT)))
    m = _DIED.match(stripped)
    if m:
        return "roslaunch: node %s %s" % (m.group("name"), _died(int(m.group("code"))))
    m = _FATAL_PYTHON.match(stripped)
    if m:
        return "Fatal Python error: " + _short_paths(_clip(m.group("msg"), _MAX_TEXT))
    m = _SHELL_SIGNAL.match(stripped)
    if m:
        what = m.group("what") or m.group("what2")
        return "killed by %s (%s)" % (_SHELL_SIGNALS[what], what)
    return None


def _died(code: int) -> str:
    text = describe_exit(code)
    return text if text.startswith("killed") else "exited with " + text


def first_error(text: str) -> str:
    """The first error a log shows, as one line; "" when it shows none.

    In the order of the log, the first of: a Python traceback (its exception line and the
    innermost frame outside the Python and ROS libraries, ``NameError: name 'youbot_dh' is not
    defined (cw1q5d_node.py line 42: youbot_dh['a'])``, plus a named cause when the mistake is a
    known one); a SyntaxError / IndentationError / TabError with its file, line and source line;
    a first line that names a missing interpreter (Windows line endings, ``python``); a program
    rosrun cannot run or find, a package rospack cannot find; roslaunch's own errors
    (RLException, "cannot launch node of type", a node that died); a process killed by a signal.
    When none of these is there, the first ``[ERROR]`` / ``[FATAL]`` / ``ERROR:`` line.
    Tracebacks of KeyboardInterrupt and ROSInterruptException (the process being stopped) are
    skipped.
    """
    if not text:
        return ""
    lines = _lines(text)
    for i in range(len(lines)):
        found = _recognise(lines, i)
        if found:
            return found
    for line in lines:
        m = _GENERIC.match(line.strip())
        if m:
            return _short_paths(_clip(m.group("msg"), _MAX_TEXT))
    return ""


def ending_cause(text: str, returncode: Optional[int]) -> str:
    """Why a process ended, for a report: its log's :func:`first_error`, else how it ended in
    plain words (never ""): "it ran to its end (exit status 0) with no error in its log" for a
    program that returned, "it ended (killed by SIGKILL) with no error in its log" otherwise."""
    found = first_error(text)
    if found:
        return found
    if returncode == 0:
        return "it ran to its end (exit status 0) with no error in its log: a node must keep running (rospy.spin())"
    return "it ended (%s) with no error in its log" % describe_exit(returncode)


# --------------------------------------------------------------------------------------------
# callback_errors
# --------------------------------------------------------------------------------------------
_BAD_CALLBACK = re.compile(r"bad callback: (?P<cb>.*)$")
_BAD_REQUEST = re.compile(r"Error processing request: (?P<msg>.*)$")
_CB_NAME = re.compile(r"<(?:function|bound method) ([\w.]+)")


@dataclass
class CallbackErrors:
    """The exceptions rospy caught and logged while the node stayed up.

    topic_count: "bad callback" reports (a topic callback raised); service_count: "Error
    processing request" reports (a service handler raised); functions: the callbacks and
    handlers that raised, in order of first appearance.  exception, file, line, source: the
    first report's exception line and the innermost frame of the submission's own code (file
    base name, line number, source line; "", 0, "" when the log does not show one).  cause: a
    named cause when the mistake is a known one, else "".
    """

    topic_count: int
    service_count: int
    exception: str
    file: str = ""
    line: int = 0
    source: str = ""
    cause: str = ""
    functions: Tuple[str, ...] = field(default_factory=tuple)

    @property
    def count(self) -> int:
        return self.topic_count + self.service_count

    def summary(self) -> str:
        """One line for a report."""
        kinds = []
        if self.topic_count:
            kinds.append("%d in topic callbacks" % self.topic_count)
        if self.service_count:
            kinds.append("%d in service handlers" % self.service_count)
        text = "exceptions caught by rospy: %s" % " and ".join(kinds)
        if self.functions:
            text += " (%s)" % ", ".join(self.functions)
        text += "; the first: " + (self.exception or "an exception")
        if self.file:
            text += " (%s line %d%s)" % (self.file, self.line, ": " + self.source if self.source else "")
        if self.cause:
            text += "; " + self.cause
        return text


def callback_errors(text: str) -> Optional[CallbackErrors]:
    """The topic-callback and service-handler exceptions rospy logged, or None when there are none.

    rospy keeps a node up when a callback raises: it logs ``bad callback: <function f ...>`` and
    the traceback (topics), or ``Error processing request: <message>`` and the traceback as a
    Python list (services).  Each report counts once; the details are those of the first one.
    """
    if not text:
        return None
    lines = _lines(text)
    topic = service = 0
    first = None            # (exception, frame)
    functions: List[str] = []
    i, n = 0, len(lines)
    while i < n:
        line = lines[i]
        m_cb = _BAD_CALLBACK.search(line)
        m_rq = None if m_cb else _BAD_REQUEST.search(line)
        if not (m_cb or m_rq):
            i += 1
            continue
        tb = None
        for k in range(i + 1, min(i + 4, n)):
            if lines[k].strip() == _TB_HEADER:
                tb = _traceback_at(lines, k)
                break
        if m_cb:
            topic += 1
            name = _CB_NAME.search(m_cb.group("cb"))
            func = name.group(1) if name else ""
        else:
            service += 1
            func = ""
        exception = (tb.exception if tb is not None else "") or (
            m_rq.group("msg").strip() if m_rq else "")
        frame = tb.student if tb is not None else None
        if tb is not None and not func:
            outer = [f for f in tb.frames if not f.library]
            func = outer[0].func if outer else ""
        if func and func not in functions:
            functions.append(func)
        if first is None:
            first = (exception, frame)
        i = tb.end if tb is not None and tb.end > i else i + 1
    if first is None:
        return None
    exception, frame = first
    return CallbackErrors(
        topic_count=topic, service_count=service,
        exception=_short_paths(_clip(exception, _MAX_TEXT)),
        file=os.path.basename(frame.path) if frame else "",
        line=frame.line if frame else 0,
        source=_clip(frame.source, _MAX_SOURCE) if frame else "",
        cause=_hint(exception, frame),
        functions=tuple(functions))


# --------------------------------------------------------------------------------------------
# describe_exit
# --------------------------------------------------------------------------------------------
def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return "signal %d" % number


def describe_exit(returncode: Optional[int]) -> str:
    """An exit status in words: "exit status 1", "killed by SIGKILL" (a negative returncode, as
    subprocess gives it), "still running" (None).  126, 127 and 129..159 (how a shell reports a
    program it could not run, or one killed by signal N as 128 + N) carry a note.
    """
    if returncode is None:
        return "still running"
    returncode = int(returncode)
    if returncode < 0:
        return "killed by %s" % _signal_name(-returncode)
    text = "exit status %d" % returncode
    if returncode == 126:
        return text + " (the program could not be run: not executable)"
    if returncode == 127:
        return text + " (the program or the interpreter on its first line was not found)"
    if 128 < returncode < 160:
        return text + " (128 + %d: killed by %s, as a shell reports it)" % (
            returncode - 128, _signal_name(returncode - 128))
    return text
