"""One check, start to end: start the submission, find its parts, grade them, stop everything.

:func:`run_check` never raises for anything a submission does: what goes wrong becomes a check
(FAIL, with its cause) or, when the check cannot be made at all, an error of the
:class:`~cw1_ros.checker.report.CheckRun` (exit status 2).  SIGINT, SIGTERM and SIGHUP stop the
check the same way as its end does (every started process tree ended, the report written with
what was graded).
"""
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
import traceback
from typing import Dict, List, Optional
from urllib.parse import urlparse

import numpy as np

from cw1 import checking as ck
from cw1.checking import arm_frames, logs, source_lines
from cw1.cohort import stack
from cw1.models import JOINT_NAMES, YOUBOT_5D

from . import robust
from .common import CannotCheck, Interrupted, NODE_NAME, ignored_node, master_online, node_pid, \
    node_program, package_path, poll, system_state
from .processes import Command, Processes, parse_command
from .q4 import SERVICES, ServiceFinder, grade_service
from .q5 import FrameSet, Q5Run, assign_questions, find_sets
from .report import CheckRun, ProcessInfo
from .tf import JointStateSender, TfRecorder
from .version import checker_version

__all__ = ["run_check", "Session"]

PROBE_PERIOD = 0.2
# After the expected parts are found: a moment more for what comes up beside them.
AFTER_FOUND = 0.3
# Nothing expected: how long nothing new must turn up before the check starts.
SETTLE_UNEXPECTED = 1.5
Q4_KEYS = tuple(s[0] for s in SERVICES)


def _bag_paths(pkg):
    """(label, (N, 5)) arm readings of the bundled bags (by joint name)."""
    out = []
    try:
        import rosbag
    except ImportError:
        return out
    for name in ("youbot_5b.bag", "youbot_5d.bag"):
        path = os.path.join(pkg, "data", name)
        if not os.path.isfile(path):
            continue
        rows = []
        try:
            with rosbag.Bag(path) as bag:
                for _, msg, _ in bag.read_messages(topics=["/joint_states"]):
                    idx = {n: k for k, n in enumerate(msg.name)}
                    if all(j in idx for j in JOINT_NAMES):
                        rows.append([msg.position[idx[j]] for j in JOINT_NAMES])
        except Exception:       # an unreadable bag only costs its readings
            continue
        if rows:
            out.append(("bag %s" % name, np.array(rows)))
    return out


class Session:
    """The state of one check (see the module doc)."""

    def __init__(self, options, processes: Processes, run: CheckRun):
        self.opts, self.procs, self.run = options, processes, run
        self.expected = options.expected()          # {key: why}
        self.results: Dict[str, ck.PartResult] = {}
        self.services = {}
        self.sets: List[FrameSet] = []
        self._known_sets = {}
        self._programs = {}
        self.arm = None
        self.arm_error = ""
        self.rec = self.sender = self.q5 = None
        self.ros_up = False
        self._arm_thread = None
        self._fallbacks = {}                        # part -> the --fallback commands not tried yet
        for cmd in options.fallbacks:
            self._fallbacks.setdefault(cmd.parts[0], []).append(cmd)
        self._automatic = options.automatic_fallbacks()     # part -> where to look when its programs end
        self.find_package = package_dir             # a package's folder, or None
        self.found_itself = set()                   # the fallback commands the checker found by itself
        self.tried = {}                             # part -> [(the ended Proc, the command started after it)]

    # --- starting ----------------------------------------------------------------------------
    def start(self):
        opts = self.opts
        import rosgraph
        uri = rosgraph.get_master_uri()
        if not master_online():
            if opts.runs and not opts.launches:
                port = urlparse(uri).port or 11311
                # the master alone (what roscore starts besides it, rosout and a roslaunch, costs
                # three times its CPU and a second, and no check needs it)
                self.procs.start(Command("rosmaster --core -p %d" % port,
                                         ("rosmaster", "--core", "-p", str(port), "-w", "3"), "roscore"))
            elif not opts.launches:
                raise CannotCheck("no ROS master at %s: start roscore and the submission's nodes, or give "
                                  "--launch / --run" % uri)
        for cmd in opts.launches:
            self.procs.start(cmd)
        if not poll(master_online, opts.wait, 0.1):
            raise CannotCheck("no ROS master at %s came up within %g s" % (uri, opts.wait))
        for cmd in opts.runs:
            self.procs.start(cmd)
        if not self.expected or "q5b" in self.expected or "q5d" in self.expected:
            self._arm_thread = threading.Thread(target=self._load_arm, daemon=True)
            self._arm_thread.start()
        import rospy
        rospy.init_node(NODE_NAME, anonymous=True, disable_signals=True, log_level=rospy.ERROR)
        self.ros_up = True
        self.rec = TfRecorder()
        self.sender = JointStateSender(opts.joint_states, self.rec)
        self.q5 = Q5Run(self.rec, self.sender, opts.base_frame, opts.timeout)

    def _load_arm(self):
        thread = self._arm_thread
        if thread is not None and thread is not threading.current_thread():
            thread.join()
        if self.arm is not None or self.arm_error:
            return
        urdf = self.opts.urdf or os.path.join(package_path(), "urdf", "youbot_arm.urdf.xacro")
        try:
            self.arm = ck.reference_arm(urdf)
        except Exception as exc:        # xacro and urdf_parser_py raise several kinds
            self.arm_error = "cannot read the reference URDF %s: %s: %s" % (urdf, type(exc).__name__, exc)

    # --- who is who --------------------------------------------------------------------------
    def program_of(self, node):
        if node not in self._programs:
            self._programs[node] = node_program(node)
        return self._programs[node]

    def proc_of(self, node):
        """The started process that runs ``node`` (its rosrun, or the only roslaunch), or None."""
        p = self.procs.by_node_name(node)
        if p is None:
            launches = [q for q in self.procs.items if q.command.kind == "launch"]
            p = launches[0] if len(launches) == 1 else None
        return p

    def command_of(self, node):
        p = self.procs.by_node_name(node)
        return p.command if p is not None else None

    def procs_for(self, key):
        part = "q4" if key in ("q4_zyx", "q4_rodrigues") else key
        return [p for p in self.procs.items if part in p.command.parts]

    def dead(self, key) -> bool:
        """Every command expected to answer ``key`` ended by itself."""
        procs = self.procs_for(key)
        return bool(procs) and all(p.exited_early for p in procs)

    def node_alive(self, node) -> bool:
        p = self.procs.by_node_name(node)
        if p is not None:
            return p.running
        return node_pid(node) is not None

    def node_error(self, node) -> str:
        p = self.proc_of(node)
        if p is None:
            return ""
        if p.exited_early:
            return p.cause() if not p.first_error() else "%s (%s)" % (p.first_error(), p.exit_words())
        errors = logs.callback_errors(p.text())
        return _callback_text(errors)

    # --- discovery ---------------------------------------------------------------------------
    def discover(self):
        opts = self.opts
        t0 = time.monotonic()
        deadline = t0 + opts.wait
        finder = ServiceFinder({key: getattr(opts, attr) for key, _, attr, _, _ in SERVICES})
        self.finder = finder
        wanted = [k[1:] for k in ("q5b", "q5d") if k in self.expected]
        last_probe, last_change, prev, all_found_at = 0.0, t0, set(), None
        while True:
            now = time.monotonic()
            for p in self.procs.items:
                p.poll()
            pubs, subs, srvs = system_state()
            self.publishers = pubs
            self.services = finder.scan(srvs)
            listeners = [n for n in subs.get(self.sender.topic, []) if not ignored_node(n)]
            if listeners and now - last_probe >= PROBE_PERIOD:
                self.q5.probe()
                last_probe = now
            sets = find_sets(self.rec, opts.base_frame, self._known_sets, self.program_of)
            if any(fs.question is None for fs in sets):
                self._load_arm()
                assign_questions(sets, dict(opts.patterns), self.command_of, wanted, self.arm,
                                 opts.base_frame, self.rec)
            found = set(self.services) | {fs.key for fs in sets if fs.key}
            if found != prev:
                last_change, prev = now, found
            if self._next_program(found):
                deadline = max(deadline, now + opts.wait)
            pending = [k for k in self.expected if k not in found and not self.dead(k)]
            if self.expected and not pending:
                all_found_at = all_found_at or now
                if now - all_found_at >= AFTER_FOUND:
                    break
            if not self.expected:
                if found and now - last_change >= SETTLE_UNEXPECTED:
                    break
                if not found and not opts.commands and now - t0 >= min(opts.wait, 3.0):
                    break
            if now >= deadline:
                break
            time.sleep(0.05)
        self.sets = self._choose_sets([fs for fs in self._known_sets.values()
                                       if fs is not None and fs.key and self.graded(fs.key)])
        if self.sets:
            self.q5.learn(self.sets)

    def _next_program(self, found) -> bool:
        """Start the next fallback of each part whose commands have all ended before the part
        appeared (the --fallback commands, else the programs :meth:`programs_found` finds, looked
        for then); True when one was started."""
        started = False
        for part in list(dict.fromkeys(list(self._fallbacks) + list(self._automatic))):
            keys = [k for k in (("q4_zyx", "q4_rodrigues") if part == "q4" else (part,)) if k in self.expected]
            procs = [p for p in self.procs.items if part in p.command.parts]
            if not (keys and not all(k in found for k in keys) and procs and all(p.exited_early for p in procs)):
                continue
            if part in self._automatic:
                self._fallbacks[part] = self.programs_found(part, self._automatic.pop(part))
            cmds = self._fallbacks.get(part)
            if cmds:
                cmd = cmds.pop(0)
                self.tried.setdefault(part, []).append((procs[-1], cmd))
                self.procs.start(cmd)
                started = True
        return started

    def programs_found(self, part, where) -> List[Command]:
        """The commands of a part's other programs, found by the checker: ``where`` is
        [(package, programs the --run commands start)] (:meth:`Options.automatic_fallbacks`); each
        package's folder (:attr:`find_package`) gives :func:`cw1.cohort.stack.untried`, at most
        ``MAX_ALTERNATIVES`` in all, each run as ``rosrun PKG PROGRAM`` (a C++ target from the
        devel space's lib/PKG) under a node name of its own."""
        names = [p.command.node_name for p in self.procs.items] + [c.node_name for c in self.opts.fallbacks]
        out = []
        for package, programs in where:
            folder = self.find_package(package)
            if not folder:
                continue
            for node in stack.untried(folder, package, part, programs):
                if len(out) < stack.MAX_ALTERNATIVES and all(c.text != node.command for c in out):
                    cmd = parse_command("%s=%s" % (part, node.command), "run", names)
                    names.append(cmd.node_name)
                    out.append(cmd)
        self.found_itself.update(out)
        return out

    def _program_rows(self):
        """An ADVICE row "program" in each found part whose first program ended before it
        appeared: which program was graded, which ended, and the first one's error."""
        for part, tried in self.tried.items():
            ended = ", ".join("%s (%s)" % (p.command.text, p.exit_words()) for p, _ in tried)
            graded = tried[-1][1].text
            how = (" (found by the checker in %s's folder; --no-fallback grades the --run program only)"
                   % tried[-1][1].argv[1] if tried[-1][1] in self.found_itself else "")
            for key in (("q4_zyx", "q4_rodrigues", "q4_rotmat") if part == "q4" else (part,)):
                result = self.results.get(key)
                if result is None or not result.found:
                    continue
                first = tried[0][0]
                row = ck.Check(result.checks[0].part if result.checks else ck.PART_LABELS[key], "program", ck.ADVICE,
                               "graded %s, another program of the package: %s ended before the part appeared%s"
                               % (graded, ended, how), diagnosis="%s ended before the part appeared: %s; %s was graded "
                               "instead" % (first.command.text, first.cause(), graded))
                result.checks.insert(min(1, len(result.checks)), row)

    def _choose_sets(self, sets):
        """One frame set per question: the one the options, the node's file or a command name
        first (sets are sorted by how they were told), the others left out."""
        order = ("the --frames option", "the command", "its node's program", "the template's", "where", "the only")
        chosen = {}
        for fs in sorted(sets, key=lambda s: ([i for i, w in enumerate(order) if s.how.startswith(w)] or [9])[0]):
            chosen.setdefault(fs.key, fs)
        return [chosen[k] for k in ("q5b", "q5d") if k in chosen]

    # --- grading -----------------------------------------------------------------------------
    def graded(self, key) -> bool:
        """Is a found part graded?  Every part when nothing is expected; else the expected ones,
        and rotmat2quat beside an expected Q4 (the older courseworks' third service)."""
        return not self.expected or key in self.expected or (key == "q4_rotmat" and "q4_zyx" in self.expected)

    def grade_q4(self):
        for key in Q4_KEYS:
            found = self.services.get(key)
            if found is None or not self.graded(key):
                continue
            node = found.node
            checks = grade_service(found, self.opts.seed, self.opts.timeout,
                                   lambda node=node: self._handler_errors(node))
            self.results[key] = ck.PartResult(key, key in self.expected, [found.name], checks)

    def _handler_errors(self, node):
        p = self.proc_of(node)
        return logs.callback_errors(p.text()) if p is not None else None

    def grade_q5(self):
        if not self.sets:
            return
        if any(fs.question == "5d" for fs in self.sets):
            self._load_arm()
        if self.arm_error and any(fs.question == "5d" for fs in self.sets):
            for fs in [s for s in self.sets if s.question == "5d"]:
                self.results["q5d"] = ck.PartResult("q5d", "q5d" in self.expected, list(fs.frames),
                                                    [ck.Check(fs.label(), "reference", ck.ERROR, self.arm_error,
                                                              diagnosis="the checker's reference URDF could not be "
                                                              "read (not the submission's fault)")])
            self.sets = [s for s in self.sets if s.question != "5d"]
            if not self.sets:
                return
        arm = self.arm
        lower, upper = (arm.chain.lower, arm.chain.upper) if arm is not None else (YOUBOT_5D.lower, YOUBOT_5D.upper)
        readings = ck.kinematics_readings(lower, upper, _bag_paths(package_path()), seed=self.opts.seed, arm=arm)
        for label, q in readings:
            self.q5.reading(self.sets, label, q)
            if all(not self.node_alive(fs.publisher) for fs in self.sets):
                break
        live = robust.Liveness(lambda fs: self.node_alive(fs.publisher), lambda fs: self.node_error(fs.publisher))
        for fs in self.sets:
            self.results[fs.key] = ck.PartResult(fs.key, fs.key in self.expected, list(fs.frames),
                                                 self._kinematics(fs, arm), table=fs.table, frames=fs.arm_frames)
        by_name = robust.joints_by_name(self.q5, self.sets, self.opts.seed, live)
        good = next((q for _, q, F in self.sets[0].obs if F is not None), readings[0][1])
        unusable = robust.unusable_joint_states(self.q5, self.sets, good, live,
                                                lambda fs: self.node_error(fs.publisher))
        half = robust.half_turn_frames(self.q5, self.sets, arm, live)
        others = [n for n in self.publishers.get(self.sender.topic, []) if not ignored_node(n)]
        for fs in self.sets:
            rows = [by_name[fs], robust.stamps(fs), robust.messages_per_reading(fs), unusable[fs], half[fs]]
            if others:
                rows.append(ck.Check(fs.label(), "other joint_states publishers", ck.ADVICE,
                                     "%s also publish %s: their joint states mix with the checker's"
                                     % (", ".join(others), self.sender.topic),
                                     diagnosis="start the submission without joint_state_publisher"))
            rows.append(self._process_row(fs))
            self.results[fs.key].checks += rows

    def _kinematics(self, fs: FrameSet, arm) -> List[ck.Check]:
        label = fs.label()
        names = ", ".join(fs.frames)
        checks = [ck.Check(label, "frames found", ck.PASS, "%s -> %s, published by %s (%s as Q%s by %s)"
                           % (self.opts.base_frame, names, fs.publisher, fs.program or "?", fs.question, fs.how))]
        template = ck.TEMPLATE_FRAMES[fs.question]
        if fs.pattern != template and fs.how != "the --frames option":
            checks.append(ck.Check(label, "frame names", ck.ADVICE, "frames named %s; the template names them %s"
                                   % (fs.pattern.replace("{i}", "1..5"), template.replace("{i}", "1..5"))))
        home = fs.home[:, :3, 3] if fs.home is not None and np.all(np.isfinite(fs.home[:, :3, 3])) else None
        missing = [lb for lb, _, F in fs.obs if F is None]
        if fs.question == "5b":
            graded = ck.grade_5b(label, fs.obs, home=home)
        else:
            graded = ck.grade_5d(label, arm, fs.obs, home=home)
        failed = graded[0].status != ck.PASS
        notes, fs.table = ck.frames_diagnosis(fs.question, fs.obs, arm, home=home, failed=failed)
        if failed and fs.table is not None:
            fs.table = self._source_lines(fs, fs.table)
            notes = list(fs.table["causes"])
        fs.arm_frames = arm_frames.frames_json(fs.question, fs.obs, fs.home, fs.table, arm, failed)
        for c in graded:
            if c.status != ck.PASS and notes:
                c.diagnosis = "; ".join(notes)
        checks += graded[:1]
        if missing:
            checks.append(ck.Check(label, "frames for every reading", ck.FAIL,
                                   "%d of %d readings got no frames (first: %s)" % (len(missing), len(fs.obs), missing[0]),
                                   diagnosis=self.node_error(fs.publisher) or "the node sent no frames for "
                                   "these readings within %g s of each" % self.opts.timeout))
        return checks + graded[1:]

    def node_file(self, fs: FrameSet) -> Optional[str]:
        """The program file of a frame set's node, when a ``rosrun PKG NODE`` command started it
        (a --run or a fallback): NODE among the programs of PKG's folder (:attr:`find_package`,
        :func:`cw1.cohort.stack.programs`), else None."""
        cmd = self.command_of(fs.publisher)
        if cmd is None or cmd.kind != "run" or len(cmd.argv) < 3 or cmd.argv[0] != "rosrun":
            return None
        folder = self.find_package(cmd.argv[1])
        if not folder:
            return None
        for name, kind, path in stack.programs(folder):
            if name == cmd.argv[2] and kind == "python":
                return os.path.join(folder, path)
        return None

    def _source_lines(self, fs: FrameSet, table):
        """The table with the source line of each difference its node's files hold
        (:func:`cw1.checking.source_lines.point_table`); the table as it is when there is no file
        or its files cannot be read."""
        try:
            return source_lines.point_table(self.node_file(fs), table)
        except Exception:       # a student's file the parser chokes on (RecursionError, MemoryError)
            return table

    def _process_row(self, fs):
        label = fs.label()
        p = self.proc_of(fs.publisher)
        if self.node_alive(fs.publisher):
            return ck.Check(label, "process", ck.PASS, "%s still running at the end of the check" % fs.publisher)
        text = self.node_error(fs.publisher)
        what = p.command.text if p is not None else fs.publisher
        return ck.Check(label, "process", ck.FAIL, "%s ended while it was being checked" % what,
                        diagnosis=text or "%s is gone: it ended or left the master" % fs.publisher)

    # --- the end -----------------------------------------------------------------------------
    def missing_parts(self):
        """A PartResult for each expected part that was not found, saying why (and, in each found
        part graded on another program than its --run one, the row that says so)."""
        self._program_rows()
        for key, why in self.expected.items():
            if key in self.results:
                continue
            label = ck.PART_LABELS[key]
            procs = self.procs_for(key)
            dead = [p for p in procs if p.exited_early]
            checks = []
            if key in Q4_KEYS:
                seen = sorted(n for n in system_state()[2] if not n.endswith(("get_loggers", "set_logger_level")))
                unload = ", ".join("%s (%s)" % kv for kv in sorted(self.finder.unloadable.items())) \
                    if getattr(self, "finder", None) else ""
                detail = "no service for %s (looked at %s and at every service by its srv type) within %g s" % (
                    label, getattr(self.opts, dict((s[0], s[2]) for s in SERVICES)[key]), self.opts.wait)
                detail += "; services seen: %s" % (", ".join(seen) or "none")
                if unload:
                    detail += "; srv types that could not be loaded: %s" % unload
                checks.append(ck.Check(label, "service", ck.FAIL, detail,
                                       diagnosis=_no_service_cause(dead, procs, unload, seen, self.opts.wait)))
            else:
                seen = self.rec.frames_of() if self.rec is not None else {}
                frames = sorted("%s (from %s)" % (f, pub) for pub, fr in seen.items() for f in fr)[:20]
                if procs and len(dead) == len(procs):
                    detail = "its node ended before five frames <prefix>1..5 under %s appeared" % self.opts.base_frame
                else:
                    detail = "no five frames <prefix>1..5 under %s for Q%s within %g s of joint states (%d sent)" % (
                        self.opts.base_frame, key[1:], self.opts.wait, self.sender.count if self.sender else 0)
                detail += "; frames seen: %s" % (", ".join(frames) or "none")
                cause = ""
                for p in procs:
                    if not p.exited_early:
                        cause = _callback_text(logs.callback_errors(p.text()))
                if not cause and procs and len(dead) == len(procs):
                    cause = dead[-1].cause()            # the process row's words, one cause
                elif not cause:
                    cause = ("no node published five frames <prefix>1..5 under %s in answer to the joint states"
                             % self.opts.base_frame) + (" (the frames seen are not such a set)" if frames else "")
                checks.append(ck.Check(label, "frames found", ck.FAIL, detail, diagnosis=cause))
            for p in dead:
                checks.append(ck.Check(label, "process", ck.FAIL,
                                       "%s ended (%s) before its part was found" % (p.command.text, p.exit_words()),
                                       diagnosis=p.cause()))
            self.results[key] = ck.PartResult(key, True, [], checks,
                                              why_missing="; ".join(dict.fromkeys(c.diagnosis or c.summary
                                                                                  for c in checks)))

    def shutdown(self):
        """This node's rospy shutdown (it unregisters from the master) beside the processes' stop."""
        thread = None
        if self.ros_up:
            def down():
                try:
                    import rospy
                    self.rec.close()
                    rospy.signal_shutdown("check_submission done")
                except Exception:       # rospy may already be down
                    pass
            thread = threading.Thread(target=down, daemon=True)
            thread.start()
        self.procs.stop()
        if thread is not None:
            thread.join(2.0)


def package_dir(name) -> Optional[str]:
    """The folder of a ROS package in the caller's sourced workspaces (rospkg, else ``rospack
    find``), or None."""
    try:
        import rospkg
        return rospkg.RosPack().get_path(name)
    except ImportError:
        pass
    except Exception:       # rospkg.ResourceNotFound, an unreadable ROS_PACKAGE_PATH
        return None
    try:
        out = subprocess.run(["rospack", "find", name], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                             timeout=30, check=True, text=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return out if out and os.path.isdir(out) else None


def _no_service_cause(dead, procs, unloadable: str, seen, wait) -> str:
    """The plainest true reason no service answers a Q4 part: its node ended (and why), a srv
    class that cannot be loaded, no service at all, or none of those seen fits."""
    if procs and len(dead) == len(procs):
        return dead[-1].cause()             # the process row's words, one cause
    if unloadable:
        return ("the srv classes of %s could not be loaded: build the submission's workspace and source its "
                "devel/setup.bash" % unloadable)
    if not seen:
        return "no service was advertised within %g s" % wait
    return "none of the services advertised has the name looked at or a request and response of this service"


def _callback_text(errors) -> str:
    """The report's words for the exceptions rospy caught in a node (:func:`logs.callback_errors`)."""
    return errors.summary() if errors else ""


def _install_signals():
    state = {"hit": False}

    def handler(signum, frame):
        if state["hit"]:
            return
        state["hit"] = True
        raise Interrupted(signal.Signals(signum).name)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    return old, state


def run_check(options) -> CheckRun:
    """Run one check (see the module doc); the CheckRun it made."""
    started = time.monotonic()
    run = CheckRun(command=options.command_line, version=checker_version())
    base_dir = tempfile.mkdtemp(prefix="check_submission_")
    old, state = _install_signals()
    procs = None
    session = None
    try:
        try:
            procs = Processes(base_dir)
            session = Session(options, procs, run)
            for phase in (session.start, session.discover, session.grade_q4, session.grade_q5):
                t = time.monotonic()
                phase()
                run.timings.append((phase.__name__, time.monotonic() - t))
        except CannotCheck as exc:
            run.errors.append(str(exc))
        except Interrupted as exc:
            run.errors.append("interrupted by %s: the parts not graded yet are reported missing" % exc)
        except Exception as exc:        # the checker's own fault: report it, never a traceback only
            traceback.print_exc()
            run.errors.append("internal error of the checker: %s: %s" % (type(exc).__name__, exc))
        finally:
            state["hit"] = True         # from here on a second signal does not cut the clean-up short
            t = time.monotonic()
            if session is not None:
                session.shutdown()
            elif procs is not None:
                procs.stop()
            run.timings.append(("stop", time.monotonic() - t))
        if session is not None:
            session.missing_parts()
            run.parts = [session.results[k] for k in ck.PARTS if k in session.results]
        run.processes = [ProcessInfo(p.command.text, p.returncode if p.exited_early else None,
                                     p.first_error() if p.exited_early else "", "", p.exited_early)
                         for p in (procs.items if procs else []) if p.command.kind != "roscore" or p.exited_early]
        _keep_logs(options, run, procs, base_dir)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        run.elapsed = time.monotonic() - started
    return run


def _keep_logs(options, run: CheckRun, procs: Optional[Processes], base_dir: str):
    """Logs stay when something failed: copied to --logs, or kept in the check's folder; the
    folder is removed otherwise."""
    failed = run.errors or any(p.verdict != "pass" for p in run.parts)
    if failed and procs is not None and procs.items:
        if options.logs:
            os.makedirs(options.logs, exist_ok=True)
            for p, info in zip([p for p in procs.items if p.command.kind != "roscore" or p.exited_early],
                               run.processes):
                if os.path.exists(p.log):
                    dest = os.path.join(options.logs, os.path.basename(p.log))
                    shutil.copyfile(p.log, dest)
                    info.log = dest
            run.logs = options.logs
            shutil.rmtree(base_dir, ignore_errors=True)
        else:
            for sub in os.listdir(base_dir):
                if sub != "logs":
                    shutil.rmtree(os.path.join(base_dir, sub), ignore_errors=True)
            run.logs = os.path.join(base_dir, "logs")
            for p, info in zip([p for p in procs.items if p.command.kind != "roscore" or p.exited_early],
                               run.processes):
                info.log = p.log
    else:
        shutil.rmtree(base_dir, ignore_errors=True)
