"""cw1.checking.logs: the first error of a node's log, rospy's callback errors, exit statuses.

The samples in test/fixtures/logs are real logs of failing fixture submissions and throwaway
programs (see its README.md); the edge cases below are written by hand in the formats those
programs print (Python 3.8's tracebacks without carets, bash 5.0's "bad interpreter").
"""
import ast
import time
from pathlib import Path

import pytest

from cw1.checking import logs

LOGS = Path(__file__).resolve().parents[1] / "fixtures" / "logs"

CRLF = ("Windows line endings (CRLF): the first line of the node file names the interpreter 'python3\\r', "
        "which does not exist; convert the file with dos2unix")
NAME_ERROR = ("NameError: name 'youbot_dh_parameter' is not defined. Did you mean: 'youbot_dh_parameters'? "
              "(cw1q5b_node_import_error.py line 21: youbot_n_joints = len(youbot_dh_parameter['a']))")
TUPLE = ("msg.position[:5] is a tuple, so the template's assert isinstance(joints_readings, list) fails on every "
         "message: pass list(msg.position[:5])")

# sample -> first_error, word for word
FIRST_ERRORS = {
    "rosrun_name_error.log": NAME_ERROR,
    "roslaunch_name_error.log": NAME_ERROR,
    "rosrun_syntax_error.log": "SyntaxError: expected ':' (cw1q5d_node_syntax.py line 114: if q is None)",
    "rosrun_crlf_utf8_locale.log": CRLF,
    "rosrun_crlf_c_locale.log": CRLF,
    "rosrun_cannot_execute.log": (
        "cw1q5b_node_badinterp.py cannot be run: the interpreter named on its first line does not exist "
        "(Windows line endings in that line, or a path this machine does not have); use #!/usr/bin/env python3 "
        "and convert the file with dos2unix"),
    "rosrun_env_python.log": ("the first line asks for 'python', which this machine does not have: "
                              "use #!/usr/bin/env python3"),
    "rosrun_not_executable.log": ("cw1q5b_node_noexec.py is not executable (no run bit: chmod +x it; zip archives "
                                  "from Windows lose it)"),
    "rosrun_no_program.log": "rosrun: no program named cw1q5c_node.py in the package cw1q5",
    "rosrun_no_package.log": ("package 'cw1q9' not found: it is not built in the workspace, or the workspace's "
                              "devel/setup.bash is not sourced"),
    "rosrun_non_unique.log": ("rosrun found several programs of that name in the package (src/cw1q5b_node.py, "
                              "scripts/cw1q5b_node.py): keep one, or name it with its folder"),
    "python_no_srv_module.log": (
        "ModuleNotFoundError: No module named 'cw1q4_srv' (cw1q4_node.py line 8: from cw1q4_srv.srv import "
        "quat2rodrigues, quat2rodriguesRequest, quat2rodriguesResponse); the package cw1q4_srv was not built, "
        "or its workspace was not sourced (catkin_make, then source devel/setup.bash)"),
    "rosrun_numpy_atan2.log": (
        "AttributeError: module 'numpy' has no attribute 'atan2'. Did you mean: 'arctan2'? "
        "(cw1q5b_node_atan2.py line 6: return np.atan2(y, x)); np.atan2 exists only in numpy >= 2 "
        "(np.arctan2 works everywhere)"),
    "rosrun_bad_callback.log": ("AssertionError (cw1q5b_node_raises.py line 74: assert isinstance(joints_readings, "
                                "list)); " + TUPLE),
    "rosrun_service_errors.log": ("NameError: name 'math' is not defined (cw1q4_node_raises.py line 43: "
                                  "cos_pitch = math.hypot(r11, r21)); math is used but never imported (import math)"),
    "rosrun_service_domain_error.log": (
        "ValueError: math domain error (cw1q4_node_asin.py line 36: pitch = math.asin(2 * (w * y - z * x))); "
        "asin/acos of a number just outside [-1, 1] (rounding): clip the argument to [-1, 1] first"),
    "roslaunch_not_executable.log": (
        "roslaunch cannot launch node of type [cw1q5/cw1q5b_node_noexec.py]: Cannot locate node of type "
        "[cw1q5b_node_noexec.py] in package [cw1q5]. Make sure file exists in package path and permission is set "
        "to executable (chmod +x)"),
    "roslaunch_no_launch_file.log": ("roslaunch: [cw1q5b.launch] is neither a launch file in package [cw1q5] nor "
                                     "is [cw1q5] a launch file name"),
    "roslaunch_bad_xml.log": "roslaunch: Invalid roslaunch XML syntax: mismatched tag: line 3, column 2",
    "roslaunch_sigkill.log": "roslaunch: node forward_kinematic_node-1 killed by SIGKILL",
    "roslaunch_no_package.log": "roslaunch cannot launch node of type [cw1q9/cw1q9_node.py]: package 'cw1q9' not found",
}


def sample(name):
    return logs.read_log(LOGS / name)


def test_every_sample_has_an_expected_first_error():
    assert sorted(p.name for p in LOGS.glob("*.log")) == sorted(FIRST_ERRORS)


@pytest.mark.parametrize("name", sorted(FIRST_ERRORS))
def test_first_error_of_each_sample(name):
    assert logs.first_error(sample(name)) == FIRST_ERRORS[name]


@pytest.mark.parametrize("name", sorted(FIRST_ERRORS))
def test_first_errors_show_no_folders_of_the_machine(name):
    text = logs.first_error(sample(name))
    assert "/ws" not in text and "dist-packages" not in text and "\r" not in text
    assert "\n" not in text and "\x1b" not in text


def test_samples_keep_their_bytes():
    """The CRLF samples hold what env printed: the carriage return quoted as backslash-r, in
    UTF-8 quotes or (C locale) ASCII ones."""
    raw = (LOGS / "rosrun_crlf_utf8_locale.log").read_bytes()
    assert "\u2018python3\\r\u2019".encode() in raw
    assert b"'python3\\r'" in (LOGS / "rosrun_crlf_c_locale.log").read_bytes()


# ------------------------------------------------------------------------------------------
# callback_errors
# ------------------------------------------------------------------------------------------
def test_callback_errors_of_a_topic_callback():
    cb = logs.callback_errors(sample("rosrun_bad_callback.log"))
    assert (cb.topic_count, cb.service_count, cb.count) == (3, 0, 3)
    assert cb.exception == "AssertionError"
    assert (cb.file, cb.line, cb.source) == ("cw1q5b_node_raises.py", 74, "assert isinstance(joints_readings, list)")
    assert cb.cause == TUPLE == logs.TUPLE_ASSERT_CAUSE
    assert cb.functions == ("fkine_wrapper",)
    assert cb.summary() == (
        "exceptions caught by rospy: 3 in topic callbacks (fkine_wrapper); the first: AssertionError "
        "(cw1q5b_node_raises.py line 74: assert isinstance(joints_readings, list)); " + TUPLE)


def test_callback_errors_of_service_handlers():
    cb = logs.callback_errors(sample("rosrun_service_errors.log"))
    assert (cb.topic_count, cb.service_count) == (0, 4)
    assert cb.exception == "NameError: name 'math' is not defined"
    assert (cb.file, cb.line, cb.source) == ("cw1q4_node_raises.py", 43, "cos_pitch = math.hypot(r11, r21)")
    assert cb.functions == ("convert_quat2zyx", "convert_quat2rodrigues")
    assert cb.cause == "math is used but never imported (import math)"


def test_callback_errors_with_a_known_numeric_cause():
    cb = logs.callback_errors(sample("rosrun_service_domain_error.log"))
    assert (cb.service_count, cb.exception, cb.line) == (2, "ValueError: math domain error", 36)
    assert cb.cause.startswith("asin/acos of a number just outside [-1, 1]")


@pytest.mark.parametrize("name", ["rosrun_name_error.log", "rosrun_crlf_utf8_locale.log", "roslaunch_sigkill.log"])
def test_no_callback_errors_in_logs_of_processes_that_exited(name):
    assert logs.callback_errors(sample(name)) is None


def test_callback_error_without_a_traceback_keeps_the_message():
    text = "[ERROR] [1.5]: Error processing request: service handler returned None\n"
    cb = logs.callback_errors(text)
    assert (cb.service_count, cb.exception, cb.file, cb.line, cb.cause) == (
        1, "service handler returned None", "", 0, "")


def test_callback_error_of_another_kind_has_no_named_cause():
    text = ("[ERROR] [2.0]: bad callback: <function cb at 0x7f00>\n"
            "Traceback (most recent call last):\n"
            '  File "/usr/lib/python3/dist-packages/rospy/topics.py", line 750, in _invoke_callback\n'
            "    cb(msg)\n"
            '  File "/ws/src/p/src/n.py", line 9, in cb\n'
            "    x = msg.position[7]\n"
            "IndexError: tuple index out of range\n")
    cb = logs.callback_errors(text)
    assert (cb.exception, cb.file, cb.line, cb.source, cb.cause, cb.functions) == (
        "IndexError: tuple index out of range", "n.py", 9, "x = msg.position[7]", "", ("cb",))


# ------------------------------------------------------------------------------------------
# first_error: hand-written edge cases
# ------------------------------------------------------------------------------------------
def test_empty_and_quiet_logs():
    assert logs.first_error("") == ""
    assert logs.callback_errors("") is None
    quiet = "[INFO] [1.0]: started\n[WARN] [2.0]: joint_states without all the arm joints: skipped\n"
    assert logs.first_error(quiet) == ""
    assert logs.callback_errors(quiet) is None


def test_traceback_inside_rospy_only():
    text = ("Traceback (most recent call last):\n"
            '  File "/usr/lib/python3/dist-packages/rospy/impl/tcpros_base.py", line 160, in run\n'
            "    (client_sock, client_addr) = self.server_sock.accept()\n"
            '  File "/usr/lib/python3.11/socket.py", line 294, in accept\n'
            "    fd, addr = self._accept()\n"
            "OSError: [Errno 24] Too many open files\n")
    assert logs.first_error(text) == ("OSError: [Errno 24] Too many open files "
                                      "(socket.py line 294: fd, addr = self._accept(), in library code)")


def test_two_tracebacks_give_the_first():
    text = ("[INFO] [1.0]: node up\n"
            "Traceback (most recent call last):\n"
            '  File "/ws/src/cw1q5/src/cw1q5d_node.py", line 42, in <module>\n'
            "    youbot_dh['a']\n"
            "NameError: name 'youbot_dh' is not defined\n"
            "\n"
            "During handling of the above exception, another exception occurred:\n"
            "\n"
            "Traceback (most recent call last):\n"
            '  File "/ws/src/cw1q5/src/cw1q5d_node.py", line 44, in <module>\n'
            "    raise RuntimeError('table')\n"
            "RuntimeError: table\n")
    assert logs.first_error(text) == "NameError: name 'youbot_dh' is not defined (cw1q5d_node.py line 42: youbot_dh['a'])"


def test_crlf_line_endings_in_the_middle_of_a_log():
    """Lines ending in CR LF (a node printing \\r\\n) are ordinary lines, not a CRLF first line."""
    text = ("[INFO] [1.0]: started\n"
            "progress 10%\r\n"
            "Traceback (most recent call last):\r\n"
            '  File "/ws/src/cw1q5/src/cw1q5b_node.py", line 12, in <module>\r\n'
            "    import tf\r\n"
            "ModuleNotFoundError: No module named 'tf'\r\n"
            "[INFO] [3.0]: done\n")
    assert logs.first_error(text) == (
        "ModuleNotFoundError: No module named 'tf' (cw1q5b_node.py line 12: import tf); this Python has no ROS 1: "
        "the node runs with another python3 than the system's (check its first line and PATH)")


def test_python38_tracebacks_without_carets():
    text = ("Traceback (most recent call last):\n"
            '  File "/home/student/catkin_ws/src/cw1q5/src/cw1q5d_node.py", line 11, in <module>\n'
            "    from cw1q5b_node import forward_kinematics\n"
            '  File "/home/student/catkin_ws/src/cw1q5/src/cw1q5b_node.py", line 40\n'
            "    if q is None\n"
            "               ^\n"
            "SyntaxError: invalid syntax\n")
    assert logs.first_error(text) == "SyntaxError: invalid syntax (cw1q5b_node.py line 40: if q is None)"
    indent = ('  File "/ws/src/cw1q4/src/cw1q4_node.py", line 30\n'
              "    return response\n"
              "                  ^\n"
              "IndentationError: unindent does not match any outer indentation level\n")
    assert logs.first_error(indent) == ("IndentationError: unindent does not match any outer indentation level "
                                        "(cw1q4_node.py line 30: return response)")


def test_import_through_the_catkin_relay_names_the_source_file():
    text = ("Traceback (most recent call last):\n"
            '  File "/ws/devel/lib/cw1q5/cw1q5b_node.py", line 15, in <module>\n'
            "    exec(compile(fh.read(), python_script, 'exec'), context)\n"
            '  File "/ws/src/cw1q5/src/cw1q5b_node.py", line 8, in <module>\n'
            "    from cw1q5b_helpers import rotmat2q\n"
            "ModuleNotFoundError: No module named 'cw1q5b_helpers'\n")
    assert logs.first_error(text) == ("ModuleNotFoundError: No module named 'cw1q5b_helpers' "
                                      "(cw1q5b_node.py line 8: from cw1q5b_helpers import rotmat2q)")


def test_bad_interpreter_of_older_bash():
    crlf = ("/usr/bin/rosrun: line 150: /ws/src/cw1q5/src/cw1q5b_node.py: /usr/bin/python3\r: bad interpreter: "
            "No such file or directory\n")
    assert logs.first_error(crlf) == CRLF.replace("'python3\\r'", "'/usr/bin/python3\\r'")
    shown = "/usr/bin/rosrun: line 150: /ws/src/cw1q5/src/x.py: /usr/bin/python3^M: bad interpreter: No such file\n"
    assert logs.first_error(shown).startswith("Windows line endings (CRLF)")
    other = "/usr/bin/rosrun: line 150: /ws/src/cw1q5/src/x.py: /usr/bin/python2: bad interpreter: No such file\n"
    assert logs.first_error(other) == ("x.py: the first line names the interpreter '/usr/bin/python2', which this "
                                       "machine does not have (No such file)")


def test_env_without_quotes_and_other_interpreters():
    assert logs.first_error("/usr/bin/env: python3\r: No such file or directory\n") == CRLF
    assert logs.first_error("/usr/bin/env: 'python2': No such file or directory\n") == (
        "the first line asks for 'python2', which this machine does not have")


def test_stopping_a_node_is_not_its_error():
    stopped = ("Traceback (most recent call last):\n"
               '  File "/ws/src/cw1q5/src/cw1q5b_node_timer.py", line 140, in main\n'
               "    rate.sleep()\n"
               '  File "/usr/lib/python3/dist-packages/rospy/timer.py", line 103, in sleep\n'
               "    sleep(self._remaining(curr_time))\n"
               "rospy.exceptions.ROSInterruptException: ROS shutdown request\n"
               "Traceback (most recent call last):\n"
               '  File "/ws/src/cw1q5/src/x.py", line 3, in <module>\n'
               "    time.sleep(10)\n"
               "KeyboardInterrupt\n")
    assert logs.first_error(stopped) == ""
    assert logs.first_error(stopped + "[ERROR] [5.0]: Unable to register with master node\n") == (
        "Unable to register with master node")


def test_process_killed_as_a_shell_reports_it():
    assert logs.first_error("Segmentation fault (core dumped)\n") == "killed by SIGSEGV (Segmentation fault)"
    assert logs.first_error("bash: line 1:  4242 Killed                  python3 x.py\n") == (
        "killed by SIGKILL (Killed)")
    assert logs.first_error("Killed 3 old processes before starting\n") == ""


def test_permission_denied():
    text = "/usr/bin/rosrun: line 148: /ws/src/cw1q5/src/cw1q5b_node.py: Permission denied\n"
    assert logs.first_error(text) == ("cw1q5b_node.py is not executable (no run bit: chmod +x it; zip archives "
                                      "from Windows lose it)")


def test_import_error_of_a_missing_srv_class():
    text = ("Traceback (most recent call last):\n"
            '  File "/ws/src/cw1q4/src/cw1q4_node.py", line 9, in <module>\n'
            "    from cw1q4_srv.srv import quat2zyx\n"
            "ImportError: cannot import name 'quat2zyx' from 'cw1q4_srv.srv' (/ws/devel/lib/python3/dist-packages/"
            "cw1q4_srv/srv/__init__.py)\n")
    assert logs.first_error(text) == (
        "ImportError: cannot import name 'quat2zyx' from 'cw1q4_srv.srv' (__init__.py) (cw1q4_node.py line 9: "
        "from cw1q4_srv.srv import quat2zyx); the package cw1q4_srv has no srv quat2zyx: list quat2zyx.srv in "
        "add_service_files of its CMakeLists.txt and rebuild")


def test_5d_importing_the_5b_file():
    text = ("Traceback (most recent call last):\n"
            '  File "/ws/src/cw1q5/src/cw1q5d_node.py", line 7, in <module>\n'
            "    from cw1q5b_node import forward_kinematics\n"
            "ModuleNotFoundError: No module named 'cw1q5b_node'\n")
    assert logs.first_error(text).endswith(
        "; cw1q5b_node.py is imported by another node file: it must sit in the same folder as the file importing it")


def test_long_lines_are_clipped():
    text = ("Traceback (most recent call last):\n"
            '  File "/ws/src/p/src/n.py", line 1, in <module>\n'
            "    x = [" + "1, " * 200 + "]\n"
            "ValueError: " + "v" * 1000 + "\n")
    out = logs.first_error(text)
    assert len(out) < 500 and out.count("...") == 2


def test_generic_error_lines_when_nothing_else_is_there():
    assert logs.first_error("[FATAL] [1.0]: cannot open the bag\n") == "cannot open the bag"
    assert logs.first_error("ERROR: Unable to start XML-RPC server, port 11311 is already in use\n") == (
        "Unable to start XML-RPC server, port 11311 is already in use")


# ------------------------------------------------------------------------------------------
# read_log
# ------------------------------------------------------------------------------------------
def test_read_log_whole_small_file(tmp_path):
    p = tmp_path / "a.log"
    p.write_bytes(b"one\ntwo\n\xff\n")
    assert logs.read_log(p) == "one\ntwo\n\ufffd\n"
    assert logs.read_log(str(p), head=4, tail=8) == "one\ntwo\n\ufffd\n"     # 12 bytes: all of it


def test_read_log_head_marker_tail(tmp_path):
    p = tmp_path / "b.log"
    p.write_bytes(b"".join(b"line %03d\n" % k for k in range(100)))     # 9 bytes a line
    text = logs.read_log(p, head=20, tail=25)
    first, rest = text.split("[... ", 1)
    mark, last = rest.split(" ...]\n", 1)
    assert first == "line 000\nline 001\nli\n"                # the head, then the mark on its own line
    assert last == "line 098\nline 099\n"            # the last 25 bytes from their first line start
    size = p.stat().st_size
    assert mark == "%d bytes of the log not shown" % (size - 20 - len(last))


def test_read_log_of_10_mb_is_quick_and_keeps_both_ends(tmp_path):
    p = tmp_path / "flood.log"
    start = b"[INFO] [1.0]: fkine node up\n"
    end = (b"Traceback (most recent call last):\n"
           b'  File "/ws/src/cw1q5/src/cw1q5b_node_flood.py", line 120, in main\n'
           b"    br.sendTransform(frames)\n"
           b"MemoryError\n")
    filler = b"[WARN] [2.0]: TF_REPEATED_DATA ignoring data with redundant timestamp for frame arm5b_link_1\n"
    with open(p, "wb") as fh:
        fh.write(start)
        fh.write(filler * (10 * 1024 * 1024 // len(filler)))
        fh.write(end)
    assert p.stat().st_size > 10 * 1024 * 1024
    t0 = time.perf_counter()
    text = logs.read_log(p)
    elapsed = time.perf_counter() - t0
    assert len(text.encode()) <= 65536 + 65536 + 100
    assert text.startswith(start.decode()) and text.endswith(end.decode())
    assert "bytes of the log not shown" in text
    assert elapsed < 0.5
    t0 = time.perf_counter()
    assert logs.first_error(text) == "MemoryError (cw1q5b_node_flood.py line 120: br.sendTransform(frames))"
    assert time.perf_counter() - t0 < 2.0


def test_read_log_errors(tmp_path):
    with pytest.raises(OSError):
        logs.read_log(tmp_path / "missing.log")
    with pytest.raises(ValueError):
        logs.read_log(tmp_path / "missing.log", head=-1)


def test_read_log_never_reads_the_whole_file(tmp_path, monkeypatch):
    p = tmp_path / "big.log"
    p.write_bytes(b"x" * 1000000)
    sizes = []
    real_open = open

    class Counting:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

        def fileno(self):
            return self.fh.fileno()

        def seek(self, *a):
            return self.fh.seek(*a)

        def read(self, n=-1):
            assert n >= 0, "read() without a size"
            data = self.fh.read(n)
            sizes.append(len(data))
            return data

    monkeypatch.setattr("builtins.open", lambda *a, **k: Counting(real_open(*a, **k)))
    logs.read_log(p, head=1000, tail=2000)
    assert sum(sizes) == 3000


# ------------------------------------------------------------------------------------------
# describe_exit
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("code, words", [
    (0, "exit status 0"), (1, "exit status 1"), (2, "exit status 2"), (-9, "killed by SIGKILL"),
    (-11, "killed by SIGSEGV"), (-15, "killed by SIGTERM"), (-2, "killed by SIGINT"), (None, "still running"),
    (127, "exit status 127 (the program or the interpreter on its first line was not found)"),
    (126, "exit status 126 (the program could not be run: not executable)"),
    (137, "exit status 137 (128 + 9: killed by SIGKILL, as a shell reports it)"),
    (-99, "killed by signal 99"),
])
def test_describe_exit(code, words):
    assert logs.describe_exit(code) == words


def test_module_imports_only_the_standard_library():
    tree = ast.parse(Path(logs.__file__).read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            imported.add((node.module or "").split(".")[0])
    assert imported <= {"__future__", "ast", "os", "re", "signal", "dataclasses", "typing"}, imported


def test_ending_cause_is_never_empty():
    """A process that ends gets its log's first error, else how it ended in words."""
    text = 'Traceback (most recent call last):\n  File "/ws/src/cw1q4/src/n.py", line 3, in <module>\n' \
           '    import nothing_here\nModuleNotFoundError: No module named \'nothing_here\'\n'
    assert logs.ending_cause(text, 1) == logs.first_error(text) != ""
    assert logs.ending_cause("", 0) == ("it ran to its end (exit status 0) with no error in its log: "
                                        "a node must keep running (rospy.spin())")
    assert logs.ending_cause("hello\n", 2) == "it ended (exit status 2) with no error in its log"
    assert logs.ending_cause("", -9) == "it ended (killed by SIGKILL) with no error in its log"
