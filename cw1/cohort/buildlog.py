"""The first error line of a catkin_make log, in words a student can act on (no ROS).

:func:`first_error` finds the first line that reports an error, in this order of kinds on the
same line: a compiler's ``file:line:col: error: ...``; a Python exception named by genmsg or
another generator (``error: <class 'genmsg.base.InvalidMsgSpec'>: Invalid declaration: ...``
becomes ``genmsg.base.InvalidMsgSpec: Invalid declaration: ...``); ``CMake Error at FILE:LINE``
with the first line of its message; make's ``*** ... Error N`` as a last resort.  The package
the error is in (catkin's ``==> add_subdirectory(PKG)`` before it) leads the line; paths inside
the workspace are made relative to its ``src/``.
"""
from __future__ import annotations

import re
from typing import List, Optional

__all__ = ["first_error"]

_COMPILER = re.compile(r"^(?P<file>[^\s:][^:]*):(?P<line>\d+):(?:(?P<col>\d+):)?\s*(?:fatal\s+)?error:\s*(?P<msg>.*)$")
_PYCLASS = re.compile(r"\berror:\s*<class '(?P<cls>[\w.]+)'>:\s*(?P<msg>.*)$")
_CMAKE = re.compile(r"^CMake Error(?: at (?P<file>[^:]+):(?P<line>\d+)(?: \((?P<cmd>\w+)\))?)?:?\s*(?P<msg>.*)$")
_PKG = re.compile(r"==> add_subdirectory\((?P<pkg>[^)]+)\)")
_MAKE = re.compile(r"^make(?:\[\d+\])?: \*\*\* .*Error \d+")
_GENERIC = re.compile(r"(?:^|\s)(?:[Ee]rror|ERROR):\s+\S")


def _short(path: str, workspace: Optional[str]) -> str:
    if workspace:
        for prefix in (workspace.rstrip("/") + "/src/", workspace.rstrip("/") + "/"):
            if path.startswith(prefix):
                return path[len(prefix):]
    return path


def _clip(text: str, width: int = 300) -> str:
    text = " ".join(text.split())
    return text if len(text) <= width else text[:width - 3] + "..."


def first_error(log: str, workspace: Optional[str] = None) -> str:
    """The first error of a build log as one line ("" when none is recognised)."""
    lines: List[str] = log.splitlines()
    package = ""
    fallback = ""
    for i, raw in enumerate(lines):
        line = raw.rstrip()
        m = _PKG.search(line)
        if m:
            package = m.group("pkg").strip()
            continue
        lead = (package + ": ") if package else ""
        m = _PYCLASS.search(line)
        if m:
            return _clip(lead + "%s: %s" % (m.group("cls"), m.group("msg")))
        m = _COMPILER.match(line.strip())
        if m and not m.group("file").startswith("/usr/"):
            return _clip("%s:%s: error: %s" % (_short(m.group("file"), workspace), m.group("line"), m.group("msg")))
        m = _CMAKE.match(line.strip())
        if m:
            msg = m.group("msg").strip()
            if not msg:
                for follow in lines[i + 1:i + 8]:
                    if follow.strip():
                        msg = follow.strip()
                        break
            where = ""
            if m.group("file"):
                where = " at %s:%s" % (_short(m.group("file"), workspace), m.group("line"))
            return _clip(lead + "CMake Error%s: %s" % (where, msg))
        if not fallback and (_GENERIC.search(line) or _MAKE.match(line.strip())):
            fallback = lead + line.strip()
    return _clip(fallback)
