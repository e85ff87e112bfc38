"""The capacity of one student's sandbox, in numbers and in words (no ROS).

One student's build and check together may have at most :attr:`Capacity.processes` processes
and threads at once, :attr:`Capacity.memory_bytes` of memory for everything in the sandbox
together (swap included where the kernel counts it) and :attr:`Capacity.disk_bytes` in their
work folder (HOME, TMPDIR and ROS_HOME are in it).  The grader enforces them
(:mod:`cw1_ros.cohort.capacity`); this module parses the flags (``--max-memory 4G``) and says a
limit in the words every page uses ("the sandbox reached its limit of 4 GiB of memory").
"""
from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["KINDS", "GIB", "MIB", "Capacity", "parse_size", "format_size", "capacity_words", "no_cgroup_note"]

#: The limits a sandbox may reach: processes and threads, memory, what is written.
KINDS = ("processes", "memory", "disk")
KIB, MIB, GIB, TIB = 1024, 1024 ** 2, 1024 ** 3, 1024 ** 4
_UNITS = {"": 1, "b": 1, "k": KIB, "m": MIB, "g": GIB, "t": TIB}
_SIZE = re.compile(r"\s*([0-9]+(?:\.[0-9]*)?|\.[0-9]+)\s*([kmgt]?)(?:i?b)?\s*", re.I)


def parse_size(text) -> int:
    """Bytes of a size as a flag gives it: ``4G``, ``1.5G``, ``512M``, ``64k``, ``2GiB``, ``4096``
    (a bare number is bytes; K, M, G, T are powers of 1024, upper or lower case, ``B``/``iB``
    optional).  ValueError for anything else, or a size under one byte."""
    m = _SIZE.fullmatch(str(text))
    if not m:
        raise ValueError("%r is not a size (like 4G, 512M or 1.5G)" % (text,))
    value = int(round(float(m.group(1)) * _UNITS[m.group(2).lower()]))
    if value < 1:
        raise ValueError("%r is not a size of at least one byte" % (text,))
    return value


def format_size(n: int) -> str:
    """A size as the pages say it: ``4 GiB``, ``1.5 GiB``, ``512 MiB``, ``100 KiB``, ``12 bytes``
    (the largest unit it is at least one of, at most two decimals)."""
    n = int(n)
    for unit, size in (("TiB", TIB), ("GiB", GIB), ("MiB", MIB), ("KiB", KIB)):
        if n >= size:
            text = "%.2f" % (n / size)
            return "%s %s" % (text.rstrip("0").rstrip("."), unit)
    return "%d byte%s" % (n, "" if n == 1 else "s")


@dataclass(frozen=True)
class Capacity:
    """The limits of one sandbox: processes (processes and threads at once), memory_bytes (all
    of the sandbox's memory together, swap included where the kernel counts it), disk_bytes
    (the work folder's size)."""

    processes: int = 512
    memory_bytes: int = 4 * GIB
    disk_bytes: int = 1 * GIB

    def __post_init__(self):
        for name in ("processes", "memory_bytes", "disk_bytes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError("Capacity.%s must be a whole number of at least 1, got %r" % (name, value))

    def limit(self, kind: str) -> str:
        """One limit in words: "512 processes", "4 GiB of memory", "1 GiB written"."""
        if kind == "processes":
            return "%d processes" % self.processes
        if kind == "memory":
            return "%s of memory" % format_size(self.memory_bytes)
        if kind == "disk":
            return "%s written" % format_size(self.disk_bytes)
        raise ValueError("no limit %r (one of %s)" % (kind, ", ".join(KINDS)))

    def words(self, kind: str) -> str:
        """What a report says of a sandbox that reached a limit: "the sandbox reached its limit of
        512 processes (a fork bomb, or processes that never end)", "... of 4 GiB of memory",
        "... of 1 GiB written"."""
        text = "the sandbox reached its limit of %s" % self.limit(kind)
        return text + (" (a fork bomb, or processes that never end)" if kind == "processes" else "")

    def describe(self) -> str:
        """All three: "512 processes and threads, 4 GiB of memory, 1 GiB written"."""
        return "%d processes and threads, %s, %s" % (self.processes, self.limit("memory"), self.limit("disk"))

    def to_json(self) -> dict:
        return {"processes": self.processes, "memory_bytes": self.memory_bytes, "disk_bytes": self.disk_bytes}


def capacity_words(capacity: dict) -> str:
    """A run's capacity (run.json's ``"capacity"``: the limits, ``"cgroup"``: where the cgroups
    were, ``"no_cgroup"``: why there were none) in words: "512 processes and threads, 4 GiB of
    memory, 1 GiB written per sandbox; cgroup v1 (memory, pids) under ..."."""
    try:
        text = Capacity(int(capacity["processes"]), int(capacity["memory_bytes"]),
                        int(capacity["disk_bytes"])).describe() + " per sandbox"
    except (KeyError, TypeError, ValueError):
        text = "limits not known"
    if capacity.get("cgroup"):
        return "%s; %s" % (text, capacity["cgroup"])
    return "%s; no cgroup: processes and memory per process only (%s)" % (text, capacity.get("no_cgroup") or "?")


def no_cgroup_note(run: dict) -> str:
    """The line summary.md and index.html say in bold when no cgroup held the sandboxes of a run
    (run.json's ``"capacity"`` without ``"cgroup"``), else ""."""
    capacity = run.get("capacity")
    if not isinstance(capacity, dict) or capacity.get("cgroup"):
        return ""
    return ("No cgroup for the sandboxes (%s): each one's processes and memory were bounded per process only "
            "(prlimit), not together; its work folder's size was watched." % (capacity.get("no_cgroup") or "?"))
