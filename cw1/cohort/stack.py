"""The coursework's packages in an unpacked submission, and the node that answers each part (no ROS).

Packages are found by their ``package.xml`` at any depth (never inside ``build/``, ``devel/``,
``install/``, ``__MACOSX/`` or hidden folders); only the packages the rubric names are kept.
When one package name is found twice, the shallowest one is graded (advice names both).

The node of a part (:func:`find_node`), in this order:

1. the template's file: ``<package>/src/<file>.py`` or ``<package>/scripts/<file>.py`` (or
   without ``.py`` under ``scripts/``);
2. a C++ executable of that name (``add_executable(<file> ...)`` in the package's CMakeLists.txt);
3. the one program of the package whose name carries the part's tag (``q4``, ``5b``, ``5d``);
4. the package's one program that carries no other part's tag, when it has exactly one.

A program is a Python file directly in ``src/`` or ``scripts/`` (``*.py`` or a Python ``#!``
line; not ``__init__.py`` or ``setup.py``) or a C++ executable target.

When the chosen program ends before its part appears, the checker tries the part's other
candidates (:func:`alternatives`), one at a time, in the order of :func:`candidates`: the
template's file, a C++ target of the template's name, the programs with the part's tag, then
those that carry no other part's tag (C++ targets before Python files in each group): a 2019
submission's compiled Q4 node beside a Python 2 leftover ``cw1q4_node.py`` is graded.
``grade_cohort.py`` passes them to the checker (``--fallback``); the checker, given only
``--run "rosrun PKG NODE"``, finds them itself in PKG's folder (:func:`untried`).
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

__all__ = ["Package", "Node", "find_packages", "select_packages", "programs", "find_node", "package_name",
           "candidates", "alternatives", "untried", "MAX_ALTERNATIVES", "TEMPLATE_FILES", "SKIP_DIRS", "is_python_file", "uses_cpp"]

#: Folders never searched for packages (build results, macOS metadata).
SKIP_DIRS = ("build", "devel", "install", "__MACOSX", "__pycache__", "node_modules")

_NAME = re.compile(r"<name>\s*([^<\s]+)\s*</name>")
_EXE = re.compile(r"\badd_executable\s*\(\s*([A-Za-z0-9_${}.+-]+)", re.IGNORECASE)
_PROJECT = re.compile(r"\bproject\s*\(\s*([A-Za-z0-9_.+-]+)", re.IGNORECASE)
_CPP_SUFFIXES = (".cpp", ".cc", ".cxx", ".c++")
_TAGS = {"q4": "q4", "q5b": "5b", "q5d": "5d"}
#: Most other programs tried for a part after the chosen one ended.
MAX_ALTERNATIVES = 3
#: The course template's program of each part (the checker's part keys), without ``.py``.
TEMPLATE_FILES = {"q4": "cw1q4_node", "q5b": "cw1q5b_node", "q5d": "cw1q5d_node"}


@dataclass(frozen=True)
class Package:
    """A ROS package of the submission: its name and its folder relative to the staging root."""

    name: str
    path: str


@dataclass(frozen=True)
class Node:
    """The program that answers a part: ``rosrun <package> <program>``.

    kind: "python" or "cpp"; path: the source file relative to the package (for C++ the target
    name); how: "template" (the template's file), "cpp" (a C++ target of the template's name),
    "tag" (the one program with the part's tag), "only" (the package's one program).
    """

    package: str
    program: str
    kind: str
    path: str
    how: str

    @property
    def command(self) -> str:
        return "rosrun %s %s" % (self.package, self.program)


def package_name(package_xml_text: str) -> Optional[str]:
    """The <name> of a package.xml (read with a regular expression: no XML parser on student files)."""
    m = _NAME.search(package_xml_text)
    return m.group(1) if m else None


def find_packages(root: str) -> List[Package]:
    """Every package under root (a folder holding package.xml), shallowest first, then by path."""
    found = []
    for here, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("."))
        if "package.xml" in files:
            try:
                with open(os.path.join(here, "package.xml"), "rb") as fh:
                    text = fh.read(1 << 20).decode("utf-8", "replace")
            except OSError:
                continue
            name = package_name(text)
            if name:
                rel = os.path.relpath(here, root)
                found.append(Package(name, "." if rel == "." else rel.replace(os.sep, "/")))
            dirs[:] = []        # catkin does not look for packages inside a package
    found.sort(key=lambda p: (p.path.count("/"), p.path))
    return found


def select_packages(found: List[Package], wanted: Tuple[str, ...]) -> Tuple[Dict[str, Package], List[str]]:
    """({name: package} of the wanted packages, advice lines) from :func:`find_packages`.

    The shallowest of two packages with one name is kept (found is sorted so); the advice names
    the others, and the packages that are not the coursework's.
    """
    kept: Dict[str, Package] = {}
    advice = []
    others = []
    for p in found:
        if p.name not in wanted:
            others.append(p)
            continue
        if p.name in kept:
            advice.append("two packages named %s: %s and %s; %s was graded"
                          % (p.name, kept[p.name].path, p.path, kept[p.name].path))
            continue
        kept[p.name] = p
    if others:
        advice.append("packages that are not part of the coursework were left out: %s"
                      % ", ".join("%s (%s)" % (p.name, p.path) for p in others))
    return kept, advice


def _read(path: str, limit: int = 1 << 20) -> str:
    try:
        with open(path, "rb") as fh:
            return fh.read(limit).decode("utf-8", "replace")
    except OSError:
        return ""


def is_python_file(path: str) -> bool:
    """A ``*.py`` file, or a file whose first line is a ``#!`` line naming python."""
    if path.endswith(".py"):
        return True
    try:
        with open(path, "rb") as fh:
            first = fh.readline(200)
    except OSError:
        return False
    return first.startswith(b"#!") and b"python" in first


def _cpp_targets(pkg_dir: str) -> List[str]:
    text = re.sub(r"#[^\n]*", "", _read(os.path.join(pkg_dir, "CMakeLists.txt")))
    m = _PROJECT.search(text)
    project = m.group(1) if m else os.path.basename(pkg_dir)
    out = []
    for name in _EXE.findall(text):
        name = name.replace("${PROJECT_NAME}", project)
        if "$" not in name and name not in out:
            out.append(name)
    return out


def uses_cpp(pkg_dir: str) -> bool:
    """True when the package has C++ sources or executable targets (the build then needs gencpp)."""
    if _cpp_targets(pkg_dir):
        return True
    for here, dirs, files in os.walk(pkg_dir):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS]
        if any(f.endswith(_CPP_SUFFIXES) for f in files):
            return True
    return False


def programs(pkg_dir: str) -> List[Tuple[str, str, str]]:
    """[(program, kind, path)] of a package: Python files in src/ and scripts/, C++ targets."""
    out = []
    for sub in ("src", "scripts"):
        folder = os.path.join(pkg_dir, sub)
        if not os.path.isdir(folder):
            continue
        for name in sorted(os.listdir(folder)):
            path = os.path.join(folder, name)
            if name in ("__init__.py", "setup.py") or name.startswith(".") or not os.path.isfile(path):
                continue
            if is_python_file(path):
                out.append((name, "python", "%s/%s" % (sub, name)))
    for target in _cpp_targets(pkg_dir):
        out.append((target, "cpp", target))
    return out


def find_node(pkg_dir: str, package: str, file: str, part: str) -> Tuple[Optional[Node], str]:
    """(node, "") for the part's program in a package folder, or (None, why not).

    file: the template's program name without ``.py`` (``cw1q4_node``); part: the checker's
    part key (``q4``, ``q5b``, ``q5d``), whose tag picks among several programs.
    """
    found = candidates(pkg_dir, package, file, part)
    if found and found[0].how in ("template", "cpp"):
        return found[0], ""
    tagged = [n for n in found if n.how == "tag"]
    untagged = [n for n in found if n.how == "only"]
    if len(tagged) == 1 or (not tagged and len(untagged) == 1):
        return (tagged or untagged)[0], ""
    progs = programs(pkg_dir)
    if not progs:
        return None, "%s has no %s.py (in src/ or scripts/) and no other program" % (package, file)
    return None, ("%s has no %s.py and %d programs (%s): name the one for %s %s.py"
                  % (package, file, len(progs), ", ".join(p[2] for p in progs), part, file))


def candidates(pkg_dir: str, package: str, file: str, part: str) -> List[Node]:
    """Every program of a package folder that may answer a part, most likely first.

    The order: the template's file (``how`` "template"); a C++ target of the template's name
    ("cpp"); the programs whose name carries the part's tag ("tag"); the programs that carry no
    other part's tag ("only"); C++ targets before Python files within a group, each group in
    the order of :func:`programs`.  Arguments as :func:`find_node`.
    """
    out: List[Node] = []
    for sub in ("src", "scripts"):
        for name in (file + ".py",) + ((file,) if sub == "scripts" else ()):
            if os.path.isfile(os.path.join(pkg_dir, sub, name)):
                out.append(Node(package, name, "python", "%s/%s" % (sub, name), "template"))
    progs = programs(pkg_dir)
    out += [Node(package, file, "cpp", file, "cpp") for p in progs if p[1] == "cpp" and p[0] == file][:1]
    tag = _TAGS.get(part, part)
    others = [t for k, t in _TAGS.items() if k != part]
    tagged = [p for p in progs if tag in p[0].lower()]
    untagged = [p for p in progs if tag not in p[0].lower() and not any(t in p[0].lower() for t in others)]
    for how, group in (("tag", tagged), ("only", untagged)):
        for name, kind, path in sorted(group, key=lambda p: p[1] != "cpp"):
            if not any(n.program == name for n in out):
                out.append(Node(package, name, kind, path, how))
    return out


def alternatives(pkg_dir: str, chosen: Node, file: str, part: str, limit: int = MAX_ALTERNATIVES) -> List[Node]:
    """The programs to try, in order, when ``chosen`` (:func:`find_node`'s) ends before its
    part appears: the other :func:`candidates`, at most ``limit``."""
    return [n for n in candidates(pkg_dir, chosen.package, file, part) if n.program != chosen.program][:limit]


def untried(pkg_dir: str, package: str, part: str, started=(), file: Optional[str] = None,
            limit: int = MAX_ALTERNATIVES) -> List[Node]:
    """The programs of a package folder to try, in order, for a part whose started programs all
    ended before it appeared: the :func:`candidates` of the part (``file``: the template's program,
    :data:`TEMPLATE_FILES` by default) without the programs in ``started`` (names as rosrun gets
    them: ``cw1q4_node.py``, a C++ target), at most ``limit``."""
    started = set(started)
    out = candidates(pkg_dir, package, file or TEMPLATE_FILES[part], part)
    return [n for n in out if n.program not in started][:limit]
