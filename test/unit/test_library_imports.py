"""The library's imports: cw1/ imports no ROS module, and no module imports itself back.

Read from the source with ``ast`` (every import, at the top of a module or inside a function):
a ROS import in the pure library, or a circle of imports between its modules (``a`` imports
``b``, which imports ``a``, perhaps only inside a function), fails here, naming the modules.
"""
import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LIBRARY = os.path.join(ROOT, "cw1")
#: Top-level names of ROS 1 Python modules (Debian's python3-ros* packages and the messages).
ROS_MODULES = {"rospy", "rosgraph", "roslib", "rospkg", "roslaunch", "rosbag", "rostest", "rosservice",
               "rostopic", "rosnode", "rosparam", "genpy", "genmsg", "tf", "tf2_ros", "tf2_py", "tf2_msgs",
               "std_msgs", "sensor_msgs", "geometry_msgs", "rosgraph_msgs", "actionlib", "catkin", "cw1_ros"}


def _modules():
    """{dotted name: path} of every module of the library."""
    out = {}
    for here, dirs, files in os.walk(LIBRARY):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            if name.endswith(".py"):
                rel = os.path.relpath(os.path.join(here, name), ROOT)[:-3].split(os.sep)
                if rel[-1] == "__init__":
                    rel = rel[:-1]
                out[".".join(rel)] = os.path.join(here, name)
    return out


def _imports(module: str, path: str, package: bool):
    """The dotted names a module imports (every import statement, wherever it stands)."""
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), path)
    base = module.split(".") if package else module.split(".")[:-1]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base[:len(base) - node.level + 1]
                target = ".".join(parts + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.add(target)
            out |= {"%s.%s" % (target, a.name) for a in node.names}
    return out


def _graph():
    mods = _modules()
    graph = {}
    for name, path in mods.items():
        found = _imports(name, path, path.endswith("__init__.py"))
        graph[name] = {m for m in found if m in mods and m != name}
    return graph


def test_the_library_imports_no_ros_module():
    bad = []
    for name, path in _modules().items():
        for target in _imports(name, path, path.endswith("__init__.py")):
            if target.split(".")[0] in ROS_MODULES:
                bad.append("%s imports %s" % (name, target))
    assert not bad, "; ".join(bad)


def _cycles(graph):
    """Every import circle between modules (a package's __init__ importing its own modules is no
    circle: a module importing the package's __init__ back is)."""
    found = []
    state = {}

    def visit(node, path):
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if node.startswith(nxt + ".") and nxt in graph:
                continue                  # a module and the package it is in: Python loads the package first
            if state.get(nxt) == 1:
                found.append(path[path.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    return found


def test_no_import_circle_between_library_modules():
    cycles = _cycles(_graph())
    assert not cycles, "; ".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("graph, expected", [
    ({"p.a": {"p.b"}, "p.b": {"p.a"}}, [["p.a", "p.b", "p.a"]]),
    ({"p.a": {"p.b"}, "p.b": {"p.c"}, "p.c": set()}, []),
    ({"p": {"p.a"}, "p.a": {"p"}}, []),
])
def test_the_circle_finder(graph, expected):
    assert _cycles(graph) == expected
