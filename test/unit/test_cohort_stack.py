"""cw1.cohort: finding the coursework's packages and nodes, normalising the copy, a build's first
error (no ROS, no master)."""
import os
import stat

import pytest

from cw1.cohort import normalise, stack
from cw1.cohort.buildlog import first_error

PKG = "<?xml version='1.0'?>\n<package format='2'>\n  <name>  %s </name>\n</package>\n"


def package(root, rel, name, files=()):
    folder = os.path.join(str(root), rel)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "package.xml"), "w") as fh:
        fh.write(PKG % name)
    for f, text in dict(files).items():
        path = os.path.join(folder, f)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as fh:
            fh.write(text)
    return folder


def test_packages_at_any_depth(tmp_path):
    package(tmp_path, "a/b/c/cw1q4", "cw1q4")
    package(tmp_path, "x/cw1q5", "cw1q5")
    package(tmp_path, "copy/deeper/cw1q5", "cw1q5")
    package(tmp_path, "ws/build/cw1q4_srv", "cw1q4_srv")        # never inside build/
    package(tmp_path, ".hidden/cw1q4_srv", "cw1q4_srv")
    package(tmp_path, "x/cw1q5/inner", "inner")                  # not inside a package
    package(tmp_path, "other", "my_helpers")
    found = stack.find_packages(str(tmp_path))
    assert [(p.name, p.path) for p in found] == [("my_helpers", "other"), ("cw1q5", "x/cw1q5"),
                                                 ("cw1q5", "copy/deeper/cw1q5"), ("cw1q4", "a/b/c/cw1q4")]
    kept, advice = stack.select_packages(found, ("cw1q4", "cw1q4_srv", "cw1q5"))
    assert {k: p.path for k, p in kept.items()} == {"cw1q5": "x/cw1q5", "cw1q4": "a/b/c/cw1q4"}
    assert advice == ["two packages named cw1q5: x/cw1q5 and copy/deeper/cw1q5; x/cw1q5 was graded",
                      "packages that are not part of the coursework were left out: my_helpers (other)"]


def test_nodes_template_first(tmp_path):
    pkg = package(tmp_path, "cw1q5", "cw1q5", {"src/cw1q5b_node.py": "#!/usr/bin/python3\n",
                                               "src/cw1q5d_node.py": "#!/usr/bin/python3\n",
                                               "src/helpers.py": "x = 1\n"})
    node, why = stack.find_node(pkg, "cw1q5", "cw1q5b_node", "q5b")
    assert node.command == "rosrun cw1q5 cw1q5b_node.py" and node.how == "template" and not why


def test_nodes_under_scripts_and_cpp(tmp_path):
    pkg = package(tmp_path, "p1", "cw1q4", {"scripts/cw1q4_node": "#!/usr/bin/env python\n"})
    node, _ = stack.find_node(pkg, "cw1q4", "cw1q4_node", "q4")
    assert (node.program, node.path, node.how) == ("cw1q4_node", "scripts/cw1q4_node", "template")
    pkg = package(tmp_path, "p2", "cw1q4", {
        "CMakeLists.txt": "project(cw1q4)\n# add_executable(commented src/x.cpp)\n"
                          "add_executable(${PROJECT_NAME}_node src/cw1q4_node.cpp)\n",
        "src/cw1q4_node.cpp": "int main() {}\n"})
    node, _ = stack.find_node(pkg, "cw1q4", "cw1q4_node", "q4")
    assert (node.command, node.kind, node.how) == ("rosrun cw1q4 cw1q4_node", "cpp", "cpp")
    assert stack.uses_cpp(pkg) and not stack.uses_cpp(os.path.join(str(tmp_path), "p1"))


def test_nodes_by_tag_and_only_program(tmp_path):
    pkg = package(tmp_path, "a", "cw1q5", {"src/my_5b.py": "#!/usr/bin/python3\n", "src/my_5d.py": "#!/usr/bin/python3\n"})
    node, _ = stack.find_node(pkg, "cw1q5", "cw1q5d_node", "q5d")
    assert (node.program, node.how) == ("my_5d.py", "tag")
    pkg = package(tmp_path, "b", "cw1q4", {"src/rotations.py": "#!/usr/bin/python3\n"})
    node, _ = stack.find_node(pkg, "cw1q4", "cw1q4_node", "q4")
    assert (node.program, node.how) == ("rotations.py", "only")
    # a 5d program is never taken for 5b, even when it is the only one
    pkg = package(tmp_path, "c", "cw1q5", {"src/cw1q5d_node.py": "#!/usr/bin/python3\n"})
    node, why = stack.find_node(pkg, "cw1q5", "cw1q5b_node", "q5b")
    assert node is None and "no cw1q5b_node.py" in why
    pkg = package(tmp_path, "d", "cw1q4", {"src/a.py": "", "src/b.py": ""})
    node, why = stack.find_node(pkg, "cw1q4", "cw1q4_node", "q4")
    assert node is None and "2 programs (src/a.py, src/b.py)" in why


def test_normalise_the_copy(tmp_path):
    src = tmp_path / "src"
    pkg = package(src, "cw1q4", "cw1q4", {})
    os.makedirs(os.path.join(pkg, "src", "__pycache__"))
    with open(os.path.join(pkg, "src", "__pycache__", "x.pyc"), "wb") as fh:
        fh.write(b"\0")
    with open(os.path.join(pkg, "src", "cw1q4_node.py"), "wb") as fh:
        fh.write(b"#!/usr/bin/env python\r\nimport rospy\r\n")
    with open(os.path.join(pkg, "src", "binary.dat"), "wb") as fh:
        fh.write(b"\0\r\n")
    with open(os.path.join(pkg, "src", "py3.py"), "wb") as fh:
        fh.write(b"#!/usr/bin/env python3\nx = 1\n")
    os.chmod(os.path.join(pkg, "src", "py3.py"), 0o755)
    os.makedirs(os.path.join(pkg, "build"))
    with open(os.path.join(pkg, "build", "CMakeCache.txt"), "w") as fh:
        fh.write("x")
    os.makedirs(os.path.join(pkg, "build_notes"))                  # not a build folder: kept
    advice = normalise.normalise(str(src))
    with open(os.path.join(pkg, "src", "cw1q4_node.py"), "rb") as fh:
        assert fh.read() == b"#!/usr/bin/python3\nimport rospy\n"
    with open(os.path.join(pkg, "src", "binary.dat"), "rb") as fh:
        assert fh.read() == b"\0\r\n"
    assert os.stat(os.path.join(pkg, "src", "cw1q4_node.py")).st_mode & stat.S_IXUSR
    assert not os.path.exists(os.path.join(pkg, "src", "__pycache__"))
    assert not os.path.exists(os.path.join(pkg, "build")) and os.path.isdir(os.path.join(pkg, "build_notes"))
    text = "\n".join(advice)
    assert "cw1q4/build/" in text and "cw1q4/src/__pycache__/" in text
    assert "Windows line endings (CRLF) converted to LF in 1 file: cw1q4/src/cw1q4_node.py" in text
    assert "changed to '#!/usr/bin/python3' in cw1q4/src/cw1q4_node.py" in text
    assert "made executable" in text and "cw1q4/src/cw1q4_node.py" in advice[-1] and "py3.py" not in advice[-1]
    assert normalise.normalise(str(src)) == []                     # nothing left to do


@pytest.mark.parametrize("line,changed", [
    (b"#!/usr/bin/env python", True), (b"#!/usr/bin/python", True), (b"#! /usr/bin/env python2", True),
    (b"#!/usr/bin/python2.7", True), (b"#!/usr/bin/env python3", False), (b"#!/usr/bin/python3", False),
    (b"#!/bin/bash", False)])
def test_shebangs(tmp_path, line, changed):
    pkg = package(tmp_path, "p", "p", {})
    os.makedirs(os.path.join(pkg, "scripts"))
    with open(os.path.join(pkg, "scripts", "n.py"), "wb") as fh:
        fh.write(line + b"\nprint(1)\n")
    assert bool(normalise.fix_shebangs(pkg, str(tmp_path))) == changed


LOG_SRV = """-- ==> add_subdirectory(cw1q4_srv)
-- Using these message generators: gencpp;genlisp;genpy
/usr/share/genmsg/cmake/pkg-genmsg.cmake.em:56: error: <class 'genmsg.base.InvalidMsgSpec'>: Invalid declaration: std msgs/Float64 x
Traceback (most recent call last):
CMake Error at /usr/share/catkin/cmake/safe_execute_process.cmake:11 (message):
  execute_process(...) returned error code 1
"""
LOG_CPP = """-- ==> add_subdirectory(cw1q4)
[ 50%] Building CXX object cw1q4/CMakeFiles/cw1q4_node.dir/src/cw1q4_node.cpp.o
/tmp/w/ws/src/cw1q4/src/cw1q4_node.cpp:12:3: error: 'foo' was not declared in this scope
make[2]: *** [cw1q4/CMakeFiles/cw1q4_node.dir/build.make:76: x.o] Error 1
"""
LOG_CMAKE = """-- ==> add_subdirectory(cw1q5)
CMake Error at /tmp/w/ws/src/cw1q5/CMakeLists.txt:4 (find_package):
  By not providing "Findtf3_ros.cmake" in CMAKE_MODULE_PATH this project has
"""


@pytest.mark.parametrize("log,expected", [
    (LOG_SRV, "cw1q4_srv: genmsg.base.InvalidMsgSpec: Invalid declaration: std msgs/Float64 x"),
    (LOG_CPP, "cw1q4/src/cw1q4_node.cpp:12: error: 'foo' was not declared in this scope"),
    (LOG_CMAKE, 'cw1q5: CMake Error at cw1q5/CMakeLists.txt:4: By not providing "Findtf3_ros.cmake" in '
                'CMAKE_MODULE_PATH this project has'),
    ("all fine\n", ""),
])
def test_first_error(log, expected):
    assert first_error(log, "/tmp/w/ws") == expected


CPP_Q4 = ("project(cw1q4)\nfind_package(catkin REQUIRED COMPONENTS roscpp)\n"
          "add_executable(cw1q4_node src/cw1q4_node.cpp)\n")


def test_candidates_in_order_and_the_alternatives_of_a_node(tmp_path):
    """A 2019-style cw1q4: a compiled Q4 node beside a Python 2 leftover of the template's name."""
    pkg = package(tmp_path, "cw1q4", "cw1q4", {"CMakeLists.txt": CPP_Q4, "src/cw1q4_node.cpp": "int main() {}\n",
                                               "src/cw1q4_node.py": "#!/usr/bin/env python\nprint \"hello\"\n"})
    node, _ = stack.find_node(pkg, "cw1q4", "cw1q4_node", "q4")
    assert (node.command, node.how) == ("rosrun cw1q4 cw1q4_node.py", "template")
    alt = stack.alternatives(pkg, node, "cw1q4_node", "q4")
    assert [(n.command, n.kind, n.how) for n in alt] == [("rosrun cw1q4 cw1q4_node", "cpp", "cpp")]
    # tagged programs (C++ first), then those without another part's tag; never another part's
    pkg = package(tmp_path, "q5", "cw1q5", {
        "CMakeLists.txt": "project(cw1q5)\nadd_executable(fk5b src/fk.cpp)\nadd_executable(fk5d src/fk.cpp)\n",
        "src/cw1q5b_node.py": "#!/usr/bin/python3\n", "src/old_5b.py": "#!/usr/bin/python3\n",
        "src/cw1q5d_node.py": "#!/usr/bin/python3\n", "src/helpers.py": "x = 1\n"})
    got = [(n.program, n.how) for n in stack.candidates(pkg, "cw1q5", "cw1q5b_node", "q5b")]
    assert got == [("cw1q5b_node.py", "template"), ("fk5b", "tag"), ("old_5b.py", "tag"), ("helpers.py", "only")]
    node, _ = stack.find_node(pkg, "cw1q5", "cw1q5b_node", "q5b")
    assert [n.program for n in stack.alternatives(pkg, node, "cw1q5b_node", "q5b", limit=2)] == ["fk5b", "old_5b.py"]
    # the chosen node comes first in the candidates whichever rule chose it
    for part, file in (("q5b", "cw1q5b_node"), ("q5d", "cw1q5d_node")):
        node, _ = stack.find_node(pkg, "cw1q5", file, part)
        assert stack.candidates(pkg, "cw1q5", file, part)[0] == node
    pkg = package(tmp_path, "one", "cw1q4", {"src/rotations.py": "#!/usr/bin/python3\n"})
    node, _ = stack.find_node(pkg, "cw1q4", "cw1q4_node", "q4")
    assert stack.alternatives(pkg, node, "cw1q4_node", "q4") == []
