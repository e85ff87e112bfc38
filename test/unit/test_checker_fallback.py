"""check_submission.py's --fallback: the next program of a part started when its programs have
all ended before the part appeared, and the advice row that says which program was graded
(the session's discovery logic, on real processes, without a master); and the programs the
checker finds by itself for a ``--run "rosrun PKG NODE"`` when no --fallback is given (in
package folders written here), --no-fallback, and given fallbacks replacing found ones."""
import sys
import time

import pytest

from cw1 import checking as ck
from cw1.cohort import stack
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


# --- the programs the checker finds by itself ------------------------------------------------
CPP_Q4 = ("project(cw1q4)\nfind_package(catkin REQUIRED COMPONENTS roscpp)\n"
          "add_executable(cw1q4_node src/cw1q4_node.cpp)\n")
RUNS = ("--run", "rosrun cw1q4 cw1q4_node.py", "--run", "rosrun cw1q5 cw1q5b_node_dies.py",
        "--run", "rosrun cw1q5 cw1q5d_node.py")


def package(root, name, files):
    """A package folder (package.xml and files) under root; its path."""
    folder = root / name
    for rel, text in dict(files, **{"package.xml": "<package><name>%s</name></package>\n" % name}).items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder / rel).write_text(text)
    return str(folder)


@pytest.fixture
def packages(tmp_path):
    """{name: folder} of a 2019-style cw1q4 (a compiled node beside a Python 2 leftover of the
    template's name) and a cw1q5 holding tagged variants side by side."""
    return {"cw1q4": package(tmp_path, "cw1q4", {"CMakeLists.txt": CPP_Q4, "src/cw1q4_node.cpp": "int main() {}\n",
                                                 "src/cw1q4_node.py": "#!/usr/bin/env python\nprint \"hello\"\n"}),
            "cw1q5": package(tmp_path, "cw1q5", {name: "#!/usr/bin/python3\n" for name in (
                "src/cw1q5b_node.py", "src/cw1q5b_node_dies.py", "src/cw1q5b_node_index.py", "src/cw1q5b_node_now.py",
                "src/cw1q5b_node_timer.py", "src/cw1q5d_node.py", "src/cw1q5d_node_seed.py")})}


def test_where_the_checker_looks_for_each_part():
    opts = cli.parse_args(list(RUNS))
    assert opts.automatic_fallbacks() == {
        "q4": [("cw1q4", ("cw1q4_node.py",))],
        "q5b": [("cw1q5", ("cw1q5b_node_dies.py", "cw1q5d_node.py"))],      # every program started is left out
        "q5d": [("cw1q5", ("cw1q5b_node_dies.py", "cw1q5d_node.py"))]}
    # a --fallback of a part replaces its automatic ones; the other parts keep theirs
    opts = cli.parse_args(list(RUNS) + ["--fallback", "q4=rosrun cw1q4 other.py"])
    assert sorted(opts.automatic_fallbacks()) == ["q5b", "q5d"]
    # --no-fallback: none looked for, the given ones still tried
    opts = cli.parse_args(list(RUNS) + ["--no-fallback", "--fallback", "q4=rosrun cw1q4 other.py"])
    assert opts.no_fallback and opts.automatic_fallbacks() == {}
    assert [c.text for c in opts.fallbacks] == ["rosrun cw1q4 other.py"]
    # only a rosrun names a package: a launch file or another command has no automatic fallback
    assert cli.parse_args(["--run", "q4=" + DIES]).automatic_fallbacks() == {}


def test_the_candidates_of_a_run_command(session, packages):
    s = session("--no-fallback", "--q4")        # the programs found for a part, without starting anything
    s.find_package = packages.get
    got = s.programs_found("q4", [("cw1q4", ("cw1q4_node.py",))])
    assert [(c.text, c.parts, c.node_name) for c in got] == [("rosrun cw1q4 cw1q4_node", ("q4",), "cw1q4_node")]
    # the template's file first, then the part's tagged programs, never another part's or a started one;
    # at most MAX_ALTERNATIVES
    got = s.programs_found("q5b", [("cw1q5", ("cw1q5b_node_dies.py", "cw1q5d_node.py"))])
    assert [c.text for c in got] == ["rosrun cw1q5 cw1q5b_node.py", "rosrun cw1q5 cw1q5b_node_index.py",
                                     "rosrun cw1q5 cw1q5b_node_now.py"]
    assert len(got) == stack.MAX_ALTERNATIVES
    got = s.programs_found("q5d", [("cw1q5", ("cw1q5b_node_dies.py", "cw1q5d_node.py"))])
    assert [c.text for c in got] == ["rosrun cw1q5 cw1q5d_node_seed.py"]
    # a package not found in the workspaces: nothing to try
    assert s.programs_found("q4", [("no_such_package", ())]) == []


def test_a_dead_program_is_followed_by_the_one_the_checker_found(session, packages):
    s = session("--run", "rosrun cw1q4 cw1q4_node.py")
    looked = []
    s.find_package = lambda name: looked.append(name) or packages.get(name)
    ended(s.procs.items[0])                     # rosrun of a package not on ROS_PACKAGE_PATH fails
    assert not s._next_program({"q4_zyx", "q4_rodrigues"})          # the part is there: nothing looked for
    assert looked == []
    assert s._next_program({"q4_zyx"})
    assert looked == ["cw1q4"]
    ended(s.procs.items[1])
    assert not s._next_program({"q4_zyx"}) and looked == ["cw1q4"]  # looked for once; none left
    assert [p.command.text for p in s.procs.items] == ["rosrun cw1q4 cw1q4_node.py", "rosrun cw1q4 cw1q4_node"]
    # its node gets a name of its own (the dead one's is cw1q4_node)
    assert s.procs.items[1].command.node_name == "cw1q4_node_2"
    s.results["q4_zyx"] = ck.PartResult("q4_zyx", True, ["/quat2zyx"],
                                        [ck.Check("Q4 quat2zyx /quat2zyx", "service", ck.PASS, "at /quat2zyx")])
    s._program_rows()
    row = s.results["q4_zyx"].checks[1]
    assert row.summary.startswith("graded rosrun cw1q4 cw1q4_node, another program of the package: "
                                  "rosrun cw1q4 cw1q4_node.py (")
    assert row.summary.endswith("(found by the checker in cw1q4's folder; --no-fallback grades the --run "
                                "program only)")
    assert row.diagnosis.endswith("; rosrun cw1q4 cw1q4_node was graded instead")


def test_no_fallback_and_given_fallbacks_look_for_nothing(session, packages):
    for extra in (("--no-fallback",), ("--fallback", "q4=" + STAYS)):
        s = session("--run", "rosrun cw1q4 cw1q4_node.py", *extra)
        looked = []
        s.find_package = lambda name: looked.append(name) or packages.get(name)
        ended(s.procs.items[0])
        assert s._next_program(set()) == (extra[0] == "--fallback")
        assert looked == []
        assert [p.command.text for p in s.procs.items[1:]] == ([STAYS] if extra[0] == "--fallback" else [])
