"""Building a submission with catkin_make, in its sandbox: the stack, else each part alone.

The stack (every kept package) is built in ``<root>/ws`` over this package's environment.  When
it does not build, each part's packages (the rubric's ``build`` lists; one list shared by two
parts is built once) are built alone, each in a workspace of its own (``<root>/ws_<label>``,
whose ``src/`` links to the stack's packages), one over the other: a part that builds becomes
the underlay of the next, so the last workspace that built holds every part that did, and a
broken ``cw1q4_srv`` costs only Q4.  The log of each build is kept; its first error line
(:func:`cw1.cohort.buildlog.first_error`) goes in the report.

``ROS_LANG_DISABLE`` turns off the message generators nobody uses here (Lisp, EusLisp, JavaScript;
C++ too when no package has C++ code): catkin_make of a 3-package stack took 3.7 s with all of
them and 3.0 s without, on the 2-core machine of docs/performance.md.
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

from cw1.cohort.buildlog import first_error

from .sandbox import Runner

__all__ = ["BuildStep", "BuildOutcome", "build_submission", "lang_disable"]

_LOG_READ = 8 * 1024 * 1024
_SCRIPT = ('if [ -n "$1" ]; then source "$1/devel/setup.bash"; fi; cd "$2" && '
           'exec catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=OFF -j"$3"')


@dataclass
class BuildStep:
    """One catkin_make: which packages, whether it built, how long, its first error, its log;
    limit: the capacity limit its sandbox reached ("" none: :attr:`.sandbox.RunResult.limit`);
    peak: the most it had at once (:attr:`.sandbox.RunResult.peak`)."""

    label: str
    packages: Tuple[str, ...]
    ok: bool = False
    seconds: float = 0.0
    first_error: str = ""
    log: str = ""
    timed_out: bool = False
    limit: str = ""
    peak: Dict[str, Optional[int]] = field(default_factory=dict)

    def to_json(self) -> dict:
        out = {"packages": list(self.packages), "ok": self.ok, "seconds": round(self.seconds, 3),
               "first_error": self.first_error, "peak": self.peak}
        if self.limit:
            out["limit"] = self.limit
        return out


@dataclass
class BuildOutcome:
    """The builds of one submission: the stack, the parts alone, the workspace to source; limit:
    the capacity limit a build reached (the builds stop there)."""

    stack: Optional[BuildStep] = None
    alone: List[BuildStep] = field(default_factory=list)
    devel_ws: str = ""
    built_labels: Tuple[str, ...] = ()
    timed_out: bool = False
    interrupted: bool = False
    limit: str = ""

    @property
    def seconds(self) -> float:
        return sum(s.seconds for s in ([self.stack] if self.stack else []) + self.alone)


def lang_disable(cpp: bool) -> str:
    """The ROS_LANG_DISABLE value: the generators nobody uses (gencpp too without C++ code)."""
    return "genlisp:geneus:gennodejs" + ("" if cpp else ":gencpp")


def _first_error(log: str, ws: str) -> str:
    try:
        with open(log, "rb") as fh:
            text = fh.read(_LOG_READ).decode("utf-8", "replace")
    except OSError:
        return ""
    return first_error(text, ws) or "catkin_make failed (see its log)"


def _one(runner: Runner, root: str, ws: str, underlay: str, step: BuildStep, env: Dict[str, str], logs: str,
         deadline: float, stop: Optional[threading.Event], jobs: int) -> BuildStep:
    step.log = os.path.join(logs, "build_%s.log" % step.label)
    result = runner.run(["/bin/bash", "--noprofile", "--norc", "-c", _SCRIPT, "bash", underlay, ws, str(jobs)],
                        root, env, step.log, deadline - time.monotonic(), stop)
    step.seconds = result.seconds
    step.timed_out = result.timed_out
    step.limit, step.peak = result.limit, result.peak
    step.ok = result.returncode == 0
    if not step.ok and not result.timed_out and not result.interrupted and not result.limit:
        step.first_error = _first_error(step.log, ws)
    return step


def build_submission(runner: Runner, root: str, packages: Sequence[str], groups: Sequence[Tuple[str, Tuple[str, ...]]],
                     env: Dict[str, str], logs: str, deadline: float, stop: Optional[threading.Event] = None,
                     jobs: int = 1) -> BuildOutcome:
    """Build the packages in ``root/ws/src`` (the sandbox's folder is ``root``).

    packages: the kept packages (folders of ``root/ws/src``); groups: [(label, packages)] of the
    parts, in rubric order (labels are folder-safe).  Returns what built.
    """
    out = BuildOutcome()
    stack_ws = os.path.join(root, "ws")
    out.stack = _one(runner, root, stack_ws, "", BuildStep("stack", tuple(packages)), env, logs, deadline, stop, jobs)
    if out.stack.ok:
        out.devel_ws = stack_ws
        out.built_labels = tuple(label for label, _ in groups)
        return out
    if out.stack.timed_out or out.stack.limit or (stop is not None and stop.is_set()):
        out.timed_out, out.limit = out.stack.timed_out, out.stack.limit
        out.interrupted = not (out.timed_out or out.limit)
        return out
    underlay = ""
    built = []
    for label, pkgs in groups:
        present = tuple(p for p in pkgs if p in packages)
        if not present:
            continue
        ws = os.path.join(root, "ws_%s" % label)
        os.makedirs(os.path.join(ws, "src"), exist_ok=True)
        for p in present:
            link = os.path.join(ws, "src", p)
            if not os.path.lexists(link):
                os.symlink(os.path.join("..", "..", "ws", "src", p), link)
        runner.prepare(ws)
        step = _one(runner, root, ws, underlay, BuildStep(label, present), env, logs, deadline, stop, jobs)
        out.alone.append(step)
        if step.timed_out or step.limit or (stop is not None and stop.is_set()):
            out.timed_out, out.limit = step.timed_out, step.limit
            out.interrupted = not (step.timed_out or step.limit)
            break
        if step.ok:
            underlay = ws
            built.append(label)
    out.devel_ws = underlay
    out.built_labels = tuple(built)
    return out
