"""check_submission.py's --fallback: the next program of a part started when its programs have
all ended before the part appeared, and the advice row that says which program was graded
(the session's discovery logic, on real processes, without a master)."""
import sys
import time

import pytest

from cw1 import checking as ck
from cw1_ros.checker import cli
from cw1_ros.checker.processes import Processes
from cw1_ros.checker.report import CheckRun
from cw1_ros.checker.session import Session

DIES = "%s -c \"raise NameError('youbot_dh')\"" % sys.executable
STAYS = "%s -c \"import time; time.sleep(30)\"" % sys.executable


def ended(proc, timeout=10.0):
    deadline = time.monotonic() + timeout
    while proc.poll() is None:
        assert time.monotonic() < deadline, "%s did not end" % proc.command.text
        time.sleep(0.02)


@pytest.fixture
def session(tmp_path):
    made = []

    def make(*argv):
        opts = cli.parse_args(list(argv))
        procs = Processes(str(tmp_path))
        s = Session(opts, procs, CheckRun())
        made.append(procs)
        for cmd in opts.runs:
            procs.start(cmd)
        return s
    yield make
    for procs in made:
        procs.stop()


def test_the_next_program_starts_only_when_every_program_of_the_part_ended(session):
    s = session("--run", "q4=" + DIES, "--fallback", "q4=" + STAYS, "--fallback", "q4=" + DIES)
    first = s.procs.items[0]
    ended(first)
    assert not s._next_program({"q4_zyx", "q4_rodrigues"})         # the part is there: nothing tried
    assert s._next_program({"q4_zyx"})                              # one service missing, its node gone
    assert [p.command.text for p in s.procs.items] == [DIES, STAYS]
    assert not s._next_program(set())                               # the fallback runs: wait for it
    assert s.tried["q4"][0][0] is first
    # the part found on the fallback: an advice row names the program graded and the first one's error
    s.results["q4_zyx"] = ck.PartResult("q4_zyx", True, ["/quat2zyx"],
                                        [ck.Check("Q4 quat2zyx /quat2zyx", "service", ck.PASS, "at /quat2zyx")])
    s._program_rows()
    row = s.results["q4_zyx"].checks[1]
    assert (row.name, row.status) == ("program", ck.ADVICE)
    assert row.summary == ("graded %s, another program of the package: %s (exit status 1) ended before the part "
                           "appeared" % (STAYS, DIES))
    assert row.diagnosis.startswith("%s ended before the part appeared: NameError: youbot_dh" % DIES)
    assert row.diagnosis.endswith("; %s was graded instead" % STAYS)


def test_every_fallback_tried_in_order_then_none(session):
    s = session("--run", "q4=" + DIES, "--fallback", "q4=" + DIES)
    ended(s.procs.items[0])
    assert s._next_program(set())
    ended(s.procs.items[1])
    assert not s._next_program(set())                               # none left: the part is missing
    assert len(s.procs.items) == 2 and all(p.exited_early for p in s.procs.items)


def test_a_fallback_needs_a_run_of_its_part():
    with pytest.raises(SystemExit):
        cli.parse_args(["--run", "q4=" + DIES, "--fallback", "q5b=" + STAYS])
    with pytest.raises(SystemExit):
        cli.parse_args(["--fallback", "q4=" + STAYS])
