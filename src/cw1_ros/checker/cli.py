"""The check_submission.py command line: options into a frozen :class:`Options`, then a check.

Exit status: 0 every check passed (advice does not count), 1 some check failed or an expected
part is missing, 2 it could not check (no master, nothing found, bad options, a srv class that
cannot be loaded), with the reason on stderr.  The manual page is docs/checking.md.
"""
import argparse
import ctypes
import os
import shlex
import sys
from dataclasses import dataclass
from typing import Optional, Tuple

from .processes import Command, parse_command

__all__ = ["Options", "parse_args", "main", "DEFAULT_TIMEOUT", "DEFAULT_WAIT"]

DEFAULT_TIMEOUT = 2.0
DEFAULT_WAIT = 20.0
_PR_SET_DUMPABLE = 4


@dataclass(frozen=True)
class Options:
    """Everything a check is asked to do (read once from the command line).

    q4, q5b, q5d, rotmat: parts asked for explicitly; runs, launches: the commands to start;
    fallbacks: the commands to try, in order, for a part whose --run commands all ended before it
    appeared (each with its part); no_fallback: no other programs but those (the checker finds
    none by itself, :meth:`automatic_fallbacks`);
    patterns: ((question, frame pattern), ...) from --frames; the service names to look at
    first; base_frame, joint_states; outputs (json, report, junit, logs: paths or None);
    timeout, wait [s]; seed; urdf (None: the package's xacro); result_fd: the file descriptor
    the result and the report are sent through at the end (None: none); argv: the command line.
    """

    q4: bool = False
    q5b: bool = False
    q5d: bool = False
    rotmat: bool = False
    runs: Tuple[Command, ...] = ()
    launches: Tuple[Command, ...] = ()
    fallbacks: Tuple[Command, ...] = ()
    no_fallback: bool = False
    patterns: Tuple[Tuple[str, str], ...] = ()
    zyx_service: str = "/quat2zyx"
    rodrigues_service: str = "/quat2rodrigues"
    rotmat_service: str = "/rotmat2quat"
    base_frame: str = "base_link"
    joint_states: str = "/joint_states"
    json: Optional[str] = None
    report: Optional[str] = None
    junit: Optional[str] = None
    logs: Optional[str] = None
    timeout: float = DEFAULT_TIMEOUT
    wait: float = DEFAULT_WAIT
    seed: int = 0
    urdf: Optional[str] = None
    verbose: bool = False
    result_fd: Optional[int] = None
    argv: Tuple[str, ...] = ()

    @property
    def commands(self) -> Tuple[Command, ...]:
        return self.launches + self.runs

    def expected(self):
        """The parts expected: asked for, or answered by a started command ({key: why})."""
        out = {}
        for flag, keys in ((self.q4, ("q4_zyx", "q4_rodrigues")), (self.rotmat, ("q4_rotmat",)),
                           (self.q5b, ("q5b",)), (self.q5d, ("q5d",))):
            if flag:
                out.update((k, "asked for") for k in keys)
        for c in self.commands:
            for part in c.parts:
                keys = ("q4_zyx", "q4_rodrigues") if part == "q4" else (part,)
                for k in keys:
                    out.setdefault(k, "started by %s" % c.text)
        return out

    def automatic_fallbacks(self):
        """Where the checker looks for a part's other programs by itself: {part: [(package, the
        programs the --run commands start)]}, one entry per package a ``--run "rosrun PKG NODE"``
        of the part runs, in order; the parts a --fallback names are left out (the given ones
        replace these), and every part with --no-fallback."""
        if self.no_fallback:
            return {}
        given = {c.parts[0] for c in self.fallbacks}
        started = [c.argv[1:3] for c in self.runs if c.argv[0] == "rosrun" and len(c.argv) >= 3]
        out = {}
        for c in self.runs:
            if c.argv[0] != "rosrun" or len(c.argv) < 3:
                continue
            for part in c.parts:
                if part in given:
                    continue
                entries = out.setdefault(part, [])
                if all(pkg != c.argv[1] for pkg, _ in entries):
                    entries.append((c.argv[1], tuple(dict.fromkeys(f for p, f in started if p == c.argv[1]))))
        return out

    @property
    def command_line(self) -> str:
        return " ".join(shlex.quote(a) for a in ("check_submission.py",) + self.argv)


def _parser():
    p = argparse.ArgumentParser(
        prog="check_submission.py",
        description="Check a coursework-1 submission (Q4 rotation services, Q5b/Q5d tf frames) against "
                    "the reference, the way a marker would. The parts its --run/--launch commands start "
                    "(and --q4/--q5b/--q5d/--rotmat) are expected; without any, it checks whatever it "
                    "finds on the ROS master.",
        epilog="Exit status: 0 all checks passed, 1 some failed or a part is missing, 2 could not check. "
               "See docs/checking.md.")
    p.add_argument("--q4", action="store_true", help="expect the rotation services quat2zyx and quat2rodrigues")
    p.add_argument("--rotmat", action="store_true", help="expect rotmat2quat too (the 2019-21 coursework)")
    p.add_argument("--q5b", action="store_true", help="expect the 5b frames (simplified arm)")
    p.add_argument("--q5d", action="store_true", help="expect the 5d frames (youBot URDF arm)")
    p.add_argument("--run", action="append", default=[], metavar='"[PART=]rosrun PKG NODE"',
                   help="start this command before checking and stop it after (repeatable); PART (q4, q5b, "
                        "q5d) says which part its node answers, else its file name tells (cw1q5b_node.py)")
    p.add_argument("--fallback", action="append", default=[], metavar='"[PART=]rosrun PKG NODE"',
                   help="start this command when every --run command of its part has ended before the part "
                        "appeared (repeatable: tried in order, one at a time); its part as for --run. Without "
                        "one, the checker tries the part's other programs in the --run package's folder")
    p.add_argument("--no-fallback", action="store_true",
                   help="try no program by itself when a part's --run commands end (a --fallback given is "
                        "still tried)")
    p.add_argument("--launch", action="append", default=[], metavar='"[PART=]roslaunch PKG FILE"',
                   help="start this launch file before checking and stop it after (repeatable)")
    p.add_argument("--frames", action="append", default=[], metavar="[5b=|5d=]PATTERN",
                   help="frame names, {i} = 1..5 (e.g. 'A{i}'); prefix 5b= or 5d= unless exactly one of "
                        "--q5b/--q5d is given (default: any five frames <prefix>1..5 found)")
    p.add_argument("--zyx-service", default="/quat2zyx", metavar="NAME", help="looked at first (default /quat2zyx)")
    p.add_argument("--rodrigues-service", default="/quat2rodrigues", metavar="NAME",
                   help="looked at first (default /quat2rodrigues)")
    p.add_argument("--rotmat-service", default="/rotmat2quat", metavar="NAME",
                   help="looked at first (default /rotmat2quat)")
    p.add_argument("--base-frame", default="base_link", help="parent frame (default base_link)")
    p.add_argument("--joint-states", default="/joint_states", metavar="TOPIC",
                   help="topic the checker publishes on (default /joint_states)")
    p.add_argument("--json", metavar="FILE", help="write the machine-readable result (docs/checking.md)")
    p.add_argument("--report", metavar="FILE.md", help="write a Markdown report")
    p.add_argument("--junit", metavar="FILE", help="write JUnit XML, one test case per check")
    p.add_argument("--logs", metavar="DIR", help="copy the logs of the started processes here when a part fails")
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT, metavar="S",
                   help="seconds per service call and per joint state's frames (default %g)" % DEFAULT_TIMEOUT)
    p.add_argument("--wait", type=float, default=DEFAULT_WAIT, metavar="S",
                   help="seconds for the master, the services and the frames to appear (default %g)" % DEFAULT_WAIT)
    p.add_argument("--seed", type=int, default=0, help="seed of the random cases (default 0)")
    p.add_argument("--urdf", metavar="FILE", help="reference URDF/xacro (default: this package's youBot xacro)")
    p.add_argument("--verbose", action="store_true", help="print how long each phase took (stderr)")
    p.add_argument("--result-fd", type=int, metavar="N",
                   help="send the result and the report through this open file descriptor at the end (a pipe "
                        "from the cohort grader; no process the check starts can write it)")
    return p


def parse_args(argv=None) -> Options:
    """Options from the command line (``sys.argv[1:]`` when None); SystemExit 2 on bad options."""
    p = _parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    a = p.parse_args(argv)
    if not (a.timeout > 0 and a.wait > 0):
        p.error("--timeout and --wait must be positive")
    if a.result_fd is not None and (a.result_fd < 3 or not _is_open(a.result_fd)):
        p.error("--result-fd %d: not an open file descriptor above 2" % a.result_fd)
    runs, launches, fallbacks, names = [], [], [], []
    for kind, specs, out in (("launch", a.launch, launches), ("run", a.run, runs), ("run", a.fallback, fallbacks)):
        for spec in specs:
            try:
                cmd = parse_command(spec, kind, names)
            except ValueError as exc:
                p.error(str(exc))
            if cmd.node_name:
                names.append(cmd.node_name)
            out.append(cmd)
    for cmd in fallbacks:
        if len(cmd.parts) != 1 or not any(cmd.parts[0] in r.parts for r in runs):
            p.error("--fallback %r: it needs one part (PART=, or its file's name) that a --run command "
                    "answers" % cmd.text)
    patterns = {}
    for spec in a.frames:
        key, _, pat = spec.partition("=") if spec[:3] in ("5b=", "5d=") else (None, "", spec)
        if "{i}" not in pat:
            p.error("--frames %r: the pattern needs {i} where the frame number goes" % spec)
        if key is None:
            asked = [q for q, on in (("5b", a.q5b), ("5d", a.q5d)) if on]
            if len(asked) != 1:
                p.error("--frames %r: say 5b=PATTERN or 5d=PATTERN (with exactly one of --q5b/--q5d "
                        "a bare pattern is enough)" % spec)
            key = asked[0]
        patterns[key] = pat.lstrip("/")
    return Options(q4=a.q4, q5b=a.q5b, q5d=a.q5d, rotmat=a.rotmat, runs=tuple(runs), launches=tuple(launches),
                   fallbacks=tuple(fallbacks), no_fallback=a.no_fallback, patterns=tuple(sorted(patterns.items())), zyx_service=a.zyx_service,
                   rodrigues_service=a.rodrigues_service, rotmat_service=a.rotmat_service,
                   base_frame=a.base_frame.lstrip("/"), joint_states=a.joint_states, json=a.json, report=a.report,
                   junit=a.junit, logs=a.logs, timeout=a.timeout, wait=a.wait, seed=a.seed,
                   urdf=os.path.abspath(a.urdf) if a.urdf else None, verbose=a.verbose, result_fd=a.result_fd,
                   argv=tuple(argv))


def _is_open(fd: int) -> bool:
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True


def protect_result_fd(fd: int):
    """Keep the result's file descriptor to this process: not inherited by anything it starts
    (the submission's nodes), and this process not dumpable (prctl PR_SET_DUMPABLE 0), so that
    processes of the same user can neither open it through /proc/<pid>/fd nor ptrace this one
    to write it.  Done before anything of the submission starts."""
    os.set_inheritable(fd, False)
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_DUMPABLE, 0, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_DUMPABLE, 0) failed")


def main(argv=None) -> int:
    """The check_submission.py program; returns the exit status."""
    from .session import run_check
    from .report import format_table, report_lines, send_result, write_json, write_junit, write_report
    options = parse_args(argv)
    if options.result_fd is not None:
        protect_result_fd(options.result_fd)
    run = run_check(options)
    print(format_table(run), flush=True)
    for e in run.errors:
        sys.stderr.write("check_submission: could not check: %s\n" % e)
    if options.verbose:
        sys.stderr.write("check_submission: %s; %.2f s in all\n" % (
            ", ".join("%s %.2f s" % t for t in run.timings), run.elapsed))
    report = None
    for path, write in ((options.junit, write_junit), (options.report, write_report), (options.json, write_json)):
        if path:
            written = write(path, run)
            report = written if write is write_report else report
    if options.result_fd is not None:
        send_result(options.result_fd, run, "\n".join(report_lines(run)) if report is None else report)
    return run.exit_status
