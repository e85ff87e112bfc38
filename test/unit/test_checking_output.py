"""Tests of the ROS-free parts of cw1_ros.checker: options, commands, the child environment,
exit status, table, JUnit, report and the JSON result.

The parts that talk to a master are tested by test/ros/check_self.test and
check_submissions.test.
"""
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import pytest

from cw1 import checking as ck
from cw1_ros.checker import cli, processes
from cw1_ros.checker.report import CheckRun, ProcessInfo, format_table, write_json, write_junit, write_report
from cw1_ros.checker.version import checker_version

ZYX = [
    ck.Check("Q4 quat2zyx /quat2zyx", "identity", ck.PASS, "1 case right"),
    ck.Check("Q4 quat2zyx /quat2zyx", "pitch +-90 deg", ck.FAIL, "9 of 10 cases wrong",
             [ck.Failure("pitch +90", "(0, 0.707107, 0, 0.707107)", "service error: math domain error",
                         "(0, 1.5708, 0)", "no answer", "asin past +-1")],
             diagnosis="asin of an argument past +-1"),
]
B = [ck.Check("Q5b A{i}", "5b model (b)", ck.ADVICE, "frames differ | from the model")]


def a_run(**kw):
    parts = [ck.PartResult("q4_zyx", True, ["/quat2zyx"], list(ZYX)), ck.PartResult("q5b", False, ["A1"], list(B))]
    return CheckRun(parts=parts, command="check_submission.py --q4", version="0.1.0+abc", **kw)


def test_options_and_commands():
    o = cli.parse_args(["--q5b", "--frames", "A{i}"])
    assert o.patterns == (("5b", "A{i}"),) and o.expected() == {"q5b": "asked for"}
    o = cli.parse_args(["--frames", "5b=/B{i}", "--frames", "5d=C{i}"])
    assert dict(o.patterns) == {"5b": "B{i}", "5d": "C{i}"} and o.expected() == {}
    o = cli.parse_args(["--run", "rosrun cw1q4 cw1q4_node.py", "--run", "q5d=rosrun pkg fk_node.py",
                        "--run", "rosrun cw1q5 cw1q5b_node.py", "--run", "rosrun cw1q5 cw1q5b_node.py __name:=x",
                        "--launch", "roslaunch e f.launch", "--rotmat"])
    first, second, third, fourth = o.runs
    assert first.argv == ("rosrun", "cw1q4", "cw1q4_node.py", "__name:=cw1q4_node") and first.parts == ("q4",)
    assert second.parts == ("q5d",) and second.text == "rosrun pkg fk_node.py" and second.node_name == "fk_node"
    assert third.parts == ("q5b",) and fourth.node_name == "x" and fourth.argv[-1] == "__name:=x"
    assert o.launches[0].kind == "launch" and o.launches[0].parts == ()
    assert set(o.expected()) == {"q4_zyx", "q4_rodrigues", "q4_rotmat", "q5b", "q5d"}
    assert o.expected()["q5d"] == "started by rosrun pkg fk_node.py"
    # the same file twice: two node names
    o = cli.parse_args(["--run", "rosrun a n.py", "--run", "rosrun a n.py"])
    assert [c.node_name for c in o.runs] == ["n", "n_2"]
    with pytest.raises(Exception):
        o.q4 = True                     # frozen


@pytest.mark.parametrize("argv", [["--frames", "A"], ["--q5b", "--q5d", "--frames", "A{i}"],
                                  ["--frames", "A{i}"], ["--timeout", "0"], ["--run", " "],
                                  ["--run", "q4= "], ["--bogus"], ["--result-fd", "1"], ["--result-fd", "987"]])
def test_bad_options_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.parse_args(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_launch_file_names_its_parts(tmp_path):
    f = tmp_path / "all.launch"
    f.write_text('<launch>\n  <node pkg="cw1q4" type="cw1q4_node.py" name="a"/>\n'
                 '  <node name="b" type="cw1q5d_node.py" pkg="cw1q5" output="screen"/>\n'
                 '  <node pkg="rviz" type="rviz" name="rviz"/>\n</launch>\n')
    cmd = processes.parse_command("roslaunch %s" % f, "launch")
    assert cmd.parts == ("q4", "q5d")


def test_child_environment(tmp_path):
    env = processes.child_env(str(tmp_path), {"PATH": "/usr/bin", "ROS_MASTER_URI": "http://127.0.0.1:5",
                                              "ROS_NAMESPACE": "/x", "SSH_AUTH_SOCK": "/s", "HOME": "/root",
                                              "PYTHONPATH": "/p", "AWS_SECRET": "k"})
    assert env["ROS_MASTER_URI"] == "http://127.0.0.1:5" and env["PYTHONPATH"] == "/p"
    assert "ROS_NAMESPACE" not in env and "SSH_AUTH_SOCK" not in env and "AWS_SECRET" not in env
    for key in ("HOME", "ROS_HOME", "ROS_LOG_DIR", "TMPDIR"):
        assert env[key].startswith(str(tmp_path)) and os.path.isdir(env[key])
    assert env["ROS_IP"] == "127.0.0.1"


def test_process_tree_ends_with_the_check(tmp_path):
    """A command whose child leaves the process group (setsid) and one that ignores SIGINT both
    end, with their logs kept."""
    procs = processes.Processes(str(tmp_path))
    marker = tmp_path / "child.pid"
    leaver = procs.start(processes.parse_command(
        "bash -c 'setsid bash -c \"echo \\$\\$ > %s; exec sleep 300\" & sleep 300'" % marker, "run"))
    stubborn = procs.start(processes.parse_command(
        "%s -c \"import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); print('up', flush=True); "
        "time.sleep(300)\"" % sys.executable, "run"))
    deadline = time.monotonic() + 10
    while not (marker.exists() and marker.read_text().strip() and "up" in open(stubborn.log).read()):
        assert time.monotonic() < deadline, "the test commands did not start"
        time.sleep(0.02)
    child = int(marker.read_text())
    assert child in procs.descendants()
    processes.NODE_GRACE, grace = 0.5, processes.NODE_GRACE
    try:
        procs.stop()
    finally:
        processes.NODE_GRACE = grace
    assert procs.descendants() == []
    with pytest.raises(ProcessLookupError):
        os.kill(child, 0)
    assert leaver.stopped_by_checker and not leaver.exited_early
    assert stubborn.returncode == -signal.SIGTERM


def test_a_program_that_cannot_start(tmp_path):
    procs = processes.Processes(str(tmp_path))
    p = procs.start(processes.parse_command("/nonexistent/program --x", "run"))
    assert p.exited_early and p.returncode == 127
    assert "cannot start /nonexistent/program" in p.first_error()


def test_exit_status_and_verdicts():
    run = a_run()
    assert [p.verdict for p in run.parts] == ["fail", "pass"] and run.exit_status == 1
    run.parts[0].checks = [ZYX[0]]
    assert run.exit_status == 0
    run.parts.append(ck.PartResult("q5d", True, [], [ck.Check("Q5d", "frames found", ck.FAIL, "no frames")]))
    assert run.parts[-1].verdict == "missing" and run.exit_status == 1
    run.parts[-1].checks = [ck.Check("Q5d", "reference", ck.ERROR, "cannot read")]
    run.parts[-1].names = ["a1"]
    assert run.exit_status == 2
    assert a_run(errors=["no ROS master"]).exit_status == 2


def test_table():
    text = format_table(a_run())
    assert "Q4 quat2zyx /quat2zyx" in text and "-> asin of an argument past +-1" in text
    assert [ln.split()[-1] for ln in text.splitlines() if "verdict:" in ln] == ["FAIL", "PASS"]
    assert text.splitlines()[-1] == "3 checks: 1 passed, 1 failed, 1 advice, 0 could not be checked"


def test_junit(tmp_path):
    path = tmp_path / "c.xml"
    write_junit(str(path), a_run(errors=["no master"]))
    suite = ET.parse(path).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("4", "1", "1")
    cases = list(suite.iter("testcase"))
    assert cases[1].find("failure").get("message") == "9 of 10 cases wrong"
    assert cases[2].find("system-out").text.startswith("ADVICE")
    assert cases[3].find("error") is not None


def test_report(tmp_path):
    path = tmp_path / "r.md"
    run = a_run()
    run.processes = [ProcessInfo("rosrun cw1q5 cw1q5d_node.py", 1, "NameError: name 'x' is not defined", "", True)]
    write_report(str(path), run)
    text = path.read_text()
    summary, _, details = text.partition("\n## Details\n")
    # the part's feedback first: its verdict, what it was found as, its cause once with its check
    assert "\n## Q4 quat2zyx: fail\n\nFound as /quat2zyx.\n\n" \
           "- asin of an argument past +-1 — pitch +-90 deg: 9 of 10 cases\n" in summary
    assert "\n## Q5b: pass\n" in summary and "- 5b model (b): frames differ | from the model" in summary
    assert summary.count("asin of an argument past +-1") == 1 and "Every check passed." not in text
    assert "Cause: asin of an argument past +-1." in details     # once above its cases
    assert "| no answer | asin past +-1 |" in details            # a case's own note
    assert "frames differ \\| from the model" in details       # table cells escaped
    assert "| `rosrun cw1q5 cw1q5d_node.py` | exit 1 | NameError: name 'x' is not defined |" in details
    run.parts[0].checks = [ZYX[0]]
    write_report(str(path), run)
    assert "\n## Q4 quat2zyx: pass\n\nFound as /quat2zyx.\n\nEvery check passed.\n" in path.read_text()


def test_json_schema(tmp_path):
    path = tmp_path / "r.json"
    run = a_run(elapsed=1.23456)
    run.processes = [ProcessInfo("rosrun a b.py", None, "", "", False)]
    write_json(str(path), run)
    data = json.loads(path.read_text())
    assert set(data) == {"schema", "checker_version", "command", "exit_status", "elapsed_s", "parts", "processes",
                         "errors"}
    assert data["schema"] == 1 and data["exit_status"] == 1 and data["elapsed_s"] == 1.235
    assert [p["part"] for p in data["parts"]] == ["q4_zyx", "q5b"]
    assert data["parts"][0]["verdict"] == "fail" and data["parts"][0]["names"] == ["/quat2zyx"]
    assert data["parts"][0]["checks"][1] == {"name": "pitch +-90 deg", "status": "fail",
                                             "detail": "9 of 10 cases wrong",
                                             "cause": "asin of an argument past +-1"}
    assert data["processes"] == [{"command": "rosrun a b.py", "exit": None, "first_error": "", "log": None}]


def test_result_sent_through_a_descriptor():
    """--result-fd: the result and the report in one JSON object, as the cohort grader reads it
    (cw1.cohort.results.parse_channel), and the descriptor closed after."""
    from cw1.cohort.results import parse_channel
    from cw1_ros.checker.report import report_lines, result_json, send_result
    run = a_run(elapsed=2.5)
    r, w = os.pipe()
    assert cli.parse_args(["--q4", "--result-fd", str(w)]).result_fd == w
    report = "\n".join(report_lines(run))
    send_result(w, run, report)
    with pytest.raises(OSError):
        os.fstat(w)
    data = b""
    while True:
        chunk = os.read(r, 65536)
        if not chunk:
            break
        data += chunk
    os.close(r)
    raw, text = parse_channel(data)
    assert raw == json.loads(json.dumps(result_json(run))) and raw["exit_status"] == 1
    assert text == report and text.startswith("# Coursework 1 check")


def test_checker_version_changes_with_the_grading_code(tmp_path):
    v = checker_version()
    assert v.startswith("0.") and "+" in v and len(v.split("+")[1]) == 12
    assert checker_version() == v
    out = subprocess.run([sys.executable, "-c", "from cw1_ros.checker.version import grade_files; "
                          "print('\\n'.join(grade_files()))"], capture_output=True, text=True, check=True,
                         env={"PATH": os.environ.get("PATH", ""), "PYTHONPATH": os.pathsep.join(sys.path)})
    names = {os.path.basename(p) for p in out.stdout.split()}
    assert {"q4.py", "q5.py", "session.py", "dh.py", "youbot_5d.bag", "youbot_arm.urdf.xacro"} <= names


def test_timeouts_stop_only_their_category():
    """A service that hangs for some inputs: each category gets its own three tries; one silent
    in two categories gets one call in each category after them; answers in between count."""
    import threading
    from cw1_ros.checker import q4 as ros_q4

    class Response:
        def __init__(self, q):
            self.q = q

    class Request:
        pass

    class Cls:
        _request_class = Request

    class Layout:
        def fill(self, msg, values):
            msg.values = values

        def read(self, response):
            return (0.0, 0.0, 0.0)

    release = threading.Event()
    calls = []

    class Proxy:
        def call(self, request):
            calls.append(request.values)
            if hang(request.values):
                release.wait(5)
            return Response(request.values)

    cases = ck.quaternion_cases(0)
    hanging = {ck.IDENTITY, ck.RANDOM, ck.SIGN, ck.GIMBAL, ck.TINY}
    by_value = {c.value: c.category for c in cases}

    def hang(values):
        return by_value[tuple(values)] in hanging

    found = ros_q4.FoundService("q4_zyx", "/quat2zyx", "pkg/srv", "/node", Cls, Layout(), Layout())
    try:
        answers = ros_q4.ask(found, cases, 0.05, make_proxy=Proxy)
    finally:
        release.set()
    per = {}
    for case, answer in zip(cases, answers):
        per.setdefault(case.category, []).append(answer)

    def asked(cat):
        return sum(1 for a in per[cat] if not (isinstance(a, str) and a.startswith("not asked")))
    assert asked(ck.IDENTITY) == 1 and asked(ck.RANDOM) == 3          # each its own three tries
    assert all(isinstance(a, str) for a in per[ck.RANDOM])
    assert asked(ck.SIGN) == 1 and asked(ck.GIMBAL) == 1                # silent twice: one call each
    assert per[ck.NEAR_GIMBAL] == [(0.0, 0.0, 0.0)] * len(per[ck.NEAR_GIMBAL])   # it answers here
    assert asked(ck.TINY) == 1 and per[ck.HALF_TURN][0] == (0.0, 0.0, 0.0)
    assert "1 call in a row got no answer" in per[ck.TINY][1]


def test_submission_commands_run_niced_the_master_not(tmp_path):
    procs = processes.Processes(str(tmp_path))
    code = "import os, resource; print(os.nice(0), resource.getrlimit(resource.RLIMIT_FSIZE)[0])"
    node = procs.start(processes.parse_command("%s -c %r" % (sys.executable, code), "run"))
    master = procs.start(processes.Command("m", (sys.executable, "-c", code), "roscore"))
    for p in (node, master):
        p.popen.wait(20)
    base = os.nice(0)
    assert open(node.log).read().split() == [str(base + processes.STUDENT_NICE), str(processes.FILE_SIZE_LIMIT)]
    assert open(master.log).read().split() == [str(base), str(processes.FILE_SIZE_LIMIT)]
