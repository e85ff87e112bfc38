"""Tests of the ROS-free parts of cw1_ros.checker: options, exit status, table, JUnit, report.

The parts that talk to a master are tested by test/ros/check_self.test and
check_submissions.test.
"""
import xml.etree.ElementTree as ET

import pytest

from cw1 import checking as ck
from cw1_ros import checker

CHECKS = [
    ck.Check("Q4 /quat2zyx", "identity", ck.PASS, "1 case right"),
    ck.Check("Q4 /quat2zyx", "pitch +-90 deg", ck.FAIL, "9 of 10 cases wrong",
             [ck.Failure("pitch +90", "(0, 0.707107, 0, 0.707107)", "service error: math domain error",
                         "(0, 1.5708, 0)", "no answer", "asin past +-1")],
             diagnosis="asin of an argument past +-1"),
    ck.Check("Q5b A{i}", "5b model (b)", ck.ADVICE, "frames differ | from the model"),
]


def test_options():
    args = checker.parse_args(["--q5b", "--frames", "A{i}"])
    assert args.patterns == {"5b": "A{i}"} and args.explicit
    args = checker.parse_args(["--frames", "5b=/B{i}", "--frames", "5d=C{i}"])
    assert args.patterns == {"5b": "B{i}", "5d": "C{i}"} and not args.explicit
    args = checker.parse_args(["--run", "rosrun a b", "--run", "rosrun c d", "--launch", "roslaunch e f"])
    assert args.run == ["rosrun a b", "rosrun c d"] and args.launch == ["roslaunch e f"]


@pytest.mark.parametrize("argv", [["--frames", "A"], ["--q5b", "--q5d", "--frames", "A{i}"],
                                  ["--frames", "A{i}"], ["--timeout", "0"], ["--run", " "], ["--bogus"]])
def test_bad_options_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        checker.parse_args(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_exit_status():
    assert checker.exit_status(CHECKS[:1]) == 0
    assert checker.exit_status([CHECKS[0], CHECKS[2]]) == 0          # advice is not a failure
    assert checker.exit_status(CHECKS) == 1
    assert checker.exit_status(CHECKS + [ck.Check("x", "y", ck.ERROR, "z")]) == 2


def test_table():
    text = checker.format_table(CHECKS)
    lines = text.splitlines()
    assert lines[0].split() == ["PART", "CHECK", "STATUS", "DETAIL"]
    assert "-> asin of an argument past +-1" in text
    assert lines[-1] == "3 checks: 1 passed, 1 failed, 1 advice, 0 could not be checked"


def test_junit(tmp_path):
    path = tmp_path / "j.xml"
    checker.write_junit(str(path), CHECKS, 1.5)
    suite = ET.parse(path).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("3", "1", "0")
    cases = suite.findall("testcase")
    assert [c.get("name") for c in cases] == ["identity", "pitch +-90 deg", "5b model (b)"]
    assert cases[0].find("failure") is None
    assert cases[1].find("failure").get("message") == "9 of 10 cases wrong"
    assert "math domain error" in cases[1].find("failure").text
    assert cases[2].find("system-out").text.startswith("ADVICE")


def test_report(tmp_path):
    path = tmp_path / "r.md"
    checker.write_report(str(path), CHECKS, "check_submission.py --q4")
    text = path.read_text()
    assert "Command: `check_submission.py --q4`" in text
    assert "- **Q4 /quat2zyx, pitch +-90 deg**: 9 of 10 cases wrong. Likely cause: asin of an argument past +-1." in text
    assert "| pitch +90 | (0, 0.707107, 0, 0.707107) | service error: math domain error |" in text
    assert "frames differ \\| from the model" in text                 # table cells escape |
    assert "## Tolerances" in text and "1e-06" in text
