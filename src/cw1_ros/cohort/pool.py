"""The workers: students graded N at a time, progress shown, Ctrl-C keeping what is done.

Each worker is a thread that takes the next student and grades it (the work is in the
sandboxed processes, so threads are enough); the main thread shows progress: a tqdm bar with an
ETA on a terminal, else one plain line per finished student.  Ctrl-C (or SIGTERM) sets the stop
event, kills every sandbox in progress (everything in them ends) and waits for the workers: the
students graded so far are kept (their OUT folders are complete), the others are listed as not
graded.  A second Ctrl-C while waiting stops at once.
"""
from __future__ import annotations

import queue
import signal
import sys
import threading
import time
import traceback
from typing import Callable, Dict, List, Optional, Tuple

from cw1.cohort.results import StudentRecord
from cw1.cohort.students import Student

from .grade import Settings, error_record, grade_student
from .sandbox import Runner, kill_all

__all__ = ["Progress", "grade_all"]


class Progress:
    """A tqdm bar on a terminal (stderr), else one line per finished student (stdout)."""

    def __init__(self, total: int, bar: Optional[bool] = None):
        self.total = total
        self.done = 0
        self.bar = None
        if bar is None:
            bar = sys.stderr.isatty()
        if bar:
            try:
                from tqdm import tqdm
            except ImportError:
                tqdm = None
            if tqdm is not None:
                self.bar = tqdm(total=total, unit="student", file=sys.stderr, dynamic_ncols=True,
                                smoothing=0.1)

    def finished(self, line: str):
        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(line[:60], refresh=False)
            self.bar.update(1)
        else:
            print("[%d/%d] %s" % (self.done, self.total, line), flush=True)

    def note(self, line: str):
        if self.bar is not None:
            self.bar.write(line, file=sys.stderr)
        else:
            print(line, file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def grade_all(students: List[Student], settings: Settings, runner: Runner, jobs: int,
              describe: Callable[[str, StudentRecord], str], progress: Progress
              ) -> Tuple[Dict[str, Tuple[str, StudentRecord]], bool]:
    """Grade students with ``jobs`` workers; returns ({key: (outcome, record)} of the students
    finished ("graded" or "skipped"), interrupted)."""
    todo: "queue.Queue[Student]" = queue.Queue()
    for s in students:
        todo.put(s)
    results: "queue.Queue[Tuple[str, str, Optional[StudentRecord], str]]" = queue.Queue()
    stop = threading.Event()

    def work():
        while not stop.is_set():
            try:
                student = todo.get_nowait()
            except queue.Empty:
                return
            try:
                outcome, record = grade_student(student, settings, runner, stop)
                results.put((student.key, outcome, record, ""))
            except Exception as exc:                       # a bug of the grader: say so, go on
                text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
                try:
                    record = error_record(student, settings, runner, "the grader failed: %s" % text)
                except Exception:                          # noqa: BLE001 - OUT not writable: reported below
                    record = None
                results.put((student.key, "crashed", record, traceback.format_exc(limit=-4)))

    threads = [threading.Thread(target=work, name="grader-%d" % i, daemon=True) for i in range(max(1, jobs))]
    previous = signal.getsignal(signal.SIGTERM)

    def on_term(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, on_term)
    done: Dict[str, Tuple[str, StudentRecord]] = {}
    interrupted = False
    try:
        for t in threads:
            t.start()
        pending = len(students)
        while pending:
            try:
                key, outcome, record, error = results.get(timeout=0.2)
            except queue.Empty:
                if not any(t.is_alive() for t in threads) and results.empty():
                    break
                continue
            pending -= 1
            if outcome in ("graded", "skipped") and record is not None:
                done[key] = (outcome, record)
                progress.finished(describe(outcome, record))
            elif outcome == "crashed":
                progress.note("grade_cohort: grading %s failed (a bug of the grader):\n%s" % (key, error))
                if record is not None:
                    done[key] = ("graded", record)
                    progress.finished(describe("graded", record))
    except KeyboardInterrupt:
        interrupted = True
        stop.set()
        progress.note("grade_cohort: interrupted: stopping the sandboxes in progress, keeping what is done")
        kill_all()
        try:
            deadline = time.monotonic() + 60
            while any(t.is_alive() for t in threads) and time.monotonic() < deadline:
                kill_all()
                for t in threads:
                    t.join(0.2)
        except KeyboardInterrupt:
            kill_all()
        while True:
            try:
                key, outcome, record, _ = results.get_nowait()
            except queue.Empty:
                break
            if outcome in ("graded", "skipped") and record is not None:
                done[key] = (outcome, record)
    finally:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous)
        progress.close()
    return done, interrupted
