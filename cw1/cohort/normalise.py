"""Normalise a copy of a submission's packages so that catkin and rosrun can use them (no ROS).

Each step works in the copy (never in the cohort folder) and returns what it changed, so that
the student's report can say it, as advice:

* :func:`drop_generated`: ``build/``, ``devel/``, ``install/`` folders of a catkin workspace
  (built afresh) and ``__pycache__`` folders and ``*.pyc`` files;
* :func:`fix_line_endings`: CRLF -> LF in text files (no NUL byte; at most 4 MB): with
  Windows line endings ``rosrun`` cannot start a Python node (``/usr/bin/env: 'python3\\r'``);
* :func:`fix_shebangs`: ``#!/usr/bin/env python`` (or ``python2``, or ``/usr/bin/python``) ->
  ``#!/usr/bin/python3``, Debian's Python (Debian and Ubuntu 20.04 have no ``python``);
* :func:`fix_run_bits`: the run bits of the Python programs in ``src/`` and ``scripts/``
  (zips written on Windows, and the 2023 template, have none).

:func:`normalise` runs them all on the packages of a workspace's ``src/`` and returns the advice.
"""
from __future__ import annotations

import os
import re
import shutil
import stat
from typing import List

from .stack import is_python_file

__all__ = ["drop_generated", "fix_line_endings", "fix_shebangs", "fix_run_bits", "normalise",
           "GENERATED_DIRS", "DEBIAN_PYTHON"]

GENERATED_DIRS = ("build", "devel", "install")
DEBIAN_PYTHON = "#!/usr/bin/python3"
_OLD_PYTHON = re.compile(rb"^#![ \t]*(?:/usr/bin/env[ \t]+|/usr(?:/local)?/bin/|/bin/)python(?:2(?:\.\d+)?)?[ \t]*$")
_TEXT_LIMIT = 4 * 1024 * 1024
_SHOWN = 5


def _files(root: str):
    for here, dirs, files in os.walk(root):
        dirs.sort()
        for name in sorted(files):
            path = os.path.join(here, name)
            if not os.path.islink(path):
                yield path


def _rel(root: str, path: str) -> str:
    return os.path.relpath(path, root).replace(os.sep, "/")


def _listed(paths: List[str]) -> str:
    shown = ", ".join(paths[:_SHOWN])
    return shown + (" and %d more" % (len(paths) - _SHOWN) if len(paths) > _SHOWN else "")


def drop_generated(root: str) -> List[str]:
    """Remove build results from root (relative paths removed): catkin's build/, devel/ and
    install/ (a folder holding CMakeCache.txt, setup.bash, .catkin or .built_by), every
    ``__pycache__`` folder and ``*.pyc`` file."""
    removed = []
    for here, dirs, files in os.walk(root):
        for d in sorted(dirs):
            path = os.path.join(here, d)
            marks = ("CMakeCache.txt", "setup.bash", "setup.sh", ".catkin", ".built_by")
            if d == "__pycache__" or (d in GENERATED_DIRS and any(
                    os.path.lexists(os.path.join(path, m)) for m in marks)):
                shutil.rmtree(path, ignore_errors=True)
                removed.append(_rel(root, path) + "/")
                dirs.remove(d)
        for f in files:
            if f.endswith(".pyc"):
                os.remove(os.path.join(here, f))
                removed.append(_rel(root, os.path.join(here, f)))
    return removed


def fix_line_endings(root: str) -> List[str]:
    """CRLF -> LF in every text file under root; returns the files changed (relative paths)."""
    changed = []
    for path in _files(root):
        try:
            if os.path.getsize(path) > _TEXT_LIMIT:
                continue
            with open(path, "rb") as fh:
                data = fh.read()
        except OSError:
            continue
        if b"\0" in data or b"\r\n" not in data:
            continue
        mode = os.stat(path).st_mode
        with open(path, "wb") as fh:
            fh.write(data.replace(b"\r\n", b"\n"))
        os.chmod(path, stat.S_IMODE(mode))
        changed.append(_rel(root, path))
    return changed


def _program_files(pkg_dir: str):
    for sub in ("src", "scripts"):
        folder = os.path.join(pkg_dir, sub)
        if os.path.isdir(folder):
            for name in sorted(os.listdir(folder)):
                path = os.path.join(folder, name)
                if (os.path.isfile(path) and not os.path.islink(path) and name not in ("__init__.py", "setup.py")
                        and is_python_file(path)):
                    yield path


def fix_shebangs(pkg_dir: str, root: str) -> List[str]:
    """``#!/usr/bin/env python`` (python2, /usr/bin/python) -> ``#!/usr/bin/python3`` in the
    Python programs of a package; returns the files changed (relative to root)."""
    changed = []
    for path in _program_files(pkg_dir):
        with open(path, "rb") as fh:
            data = fh.read()
        first, sep, rest = data.partition(b"\n")
        if _OLD_PYTHON.match(first.rstrip(b"\r")):
            mode = os.stat(path).st_mode
            with open(path, "wb") as fh:
                fh.write(DEBIAN_PYTHON.encode() + sep + rest)
            os.chmod(path, stat.S_IMODE(mode))
            changed.append(_rel(root, path))
    return changed


def fix_run_bits(pkg_dir: str, root: str) -> List[str]:
    """chmod +x the Python programs of a package that lack it; returns them (relative to root)."""
    changed = []
    for path in _program_files(pkg_dir):
        mode = os.stat(path).st_mode
        if not mode & stat.S_IXUSR:
            os.chmod(path, stat.S_IMODE(mode) | 0o111)
            changed.append(_rel(root, path))
    return changed


def normalise(src_dir: str) -> List[str]:
    """Normalise every package folder in a workspace's src/; returns the advice lines."""
    advice = []
    dropped = drop_generated(src_dir)
    if dropped:
        advice.append("left out (built or generated, made afresh): %s" % _listed(dropped))
    crlf = fix_line_endings(src_dir)
    if crlf:
        advice.append("Windows line endings (CRLF) converted to LF in %d file%s: %s. With CRLF, rosrun cannot "
                      "start a Python node (/usr/bin/env: 'python3\\r': No such file or directory); "
                      "save your files with LF line endings"
                      % (len(crlf), "" if len(crlf) == 1 else "s", _listed(crlf)))
    shebang, bits = [], []
    for name in sorted(os.listdir(src_dir)):
        pkg = os.path.join(src_dir, name)
        if os.path.isdir(pkg) and not os.path.islink(pkg):
            shebang += fix_shebangs(pkg, src_dir)
            bits += fix_run_bits(pkg, src_dir)
    if shebang:
        advice.append("'#!/usr/bin/env python' changed to '%s' in %s: Debian and Ubuntu 20.04 have no "
                      "python command, only python3" % (DEBIAN_PYTHON, _listed(shebang)))
    if bits:
        advice.append("made executable (chmod +x; rosrun runs only executable files, and zips made on "
                      "Windows drop the run bits): %s" % _listed(bits))
    return advice
