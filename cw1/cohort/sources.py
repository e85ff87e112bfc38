"""The coursework's source files of a submission, kept for the similarity report (no ROS).

The grader deletes each student's work folder after grading, so ``grade_cohort.py --similarity``
keeps a copy of what is compared: :func:`keep_sources` takes the submission in again from the
cohort folder through the same intake (:func:`cw1.cohort.unpack.stage`, the same limits), finds
the coursework's packages (:func:`cw1.cohort.stack.find_packages`, the rubric's packages) and
copies their Python and C++ files into ``OUT/<student>/sources/<package>/<path in the
package>``, with ``OUT/<student>/sources.json`` beside it (the submission's content digest, so an
unchanged submission is not taken in again, and the files kept).  ``--merge`` copies these with
the rest of each student's folder.

What is kept: in each coursework package, every regular file whose name ends in a Python or C++
suffix (:data:`CODE_SUFFIXES`), and the Python programs without a suffix in ``src/`` and
``scripts/`` (a ``#!`` line naming python); never ``CMakeLists.txt``, ``package.xml``, ``srv/``,
``msg/``, launch or build files, links, or anything under ``build/``, ``devel/``, hidden folders
and the like (:data:`cw1.cohort.stack.SKIP_DIRS`).  At most :data:`MAX_FILES` files of at most
:data:`MAX_FILE_BYTES` bytes each (a larger file is cut there).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from typing import Dict, List, Optional, Tuple

from . import stack, unpack
from .cache import content_digest
from .outputs import write_json
from .results import read_json

__all__ = ["CODE_SUFFIXES", "MAX_FILES", "MAX_FILE_BYTES", "SOURCES_SCHEMA", "coursework_files",
           "keep_all", "keep_sources", "read_kept", "read_tree", "take_in"]

#: The suffixes of the files compared: Python and C++ (sources and headers).
CODE_SUFFIXES = (".py", ".cpp", ".cc", ".cxx", ".c++", ".h", ".hh", ".hpp", ".hxx")
#: At most this many files of one submission are kept, each cut at this many bytes.
MAX_FILES = 200
MAX_FILE_BYTES = 256 * 1024
SOURCES_SCHEMA = 1


def _is_code(path: str, rel_in_package: str) -> bool:
    name = os.path.basename(path)
    if name.lower().endswith(CODE_SUFFIXES):
        return True
    top = rel_in_package.split("/", 1)[0]
    return "." not in name and top in ("src", "scripts") and rel_in_package.count("/") == 1 \
        and stack.is_python_file(path)


def coursework_files(root: str, packages: Tuple[str, ...]) -> List[Tuple[str, str]]:
    """[(name, path)] of the code files of the coursework packages found under root, sorted by
    name; name is ``<package>/<path in the package>`` (``cw1q4/src/cw1q4_node.py``)."""
    kept, _ = stack.select_packages(stack.find_packages(root), packages)
    out = []
    for name, pkg in sorted(kept.items()):
        pkg_dir = os.path.join(root, pkg.path)
        for here, dirs, files in os.walk(pkg_dir):
            dirs[:] = sorted(d for d in dirs if d not in stack.SKIP_DIRS and not d.startswith("."))
            for f in sorted(files):
                path = os.path.join(here, f)
                rel = os.path.relpath(path, pkg_dir).replace(os.sep, "/")
                if not os.path.islink(path) and os.path.isfile(path) and _is_code(path, rel):
                    out.append(("%s/%s" % (name, rel), path))
    out.sort()
    return out[:MAX_FILES]


def _read_text(path: str) -> str:
    with open(path, "rb") as fh:
        return fh.read(MAX_FILE_BYTES).decode("utf-8", "replace")


def take_in(sources: List[str], packages: Tuple[str, ...], names: Optional[List[str]] = None,
            limits: Optional[unpack.Limits] = None) -> Dict[str, str]:
    """{name: text} of the coursework code of a submission (folders and archives, as in a cohort
    folder) or of the course template, taken in by the grader's intake into a temporary folder.
    Raises :class:`cw1.cohort.unpack.IntakeError` (a ValueError) when it cannot be taken in."""
    tmp = tempfile.mkdtemp(prefix="cw1_sources_")
    try:
        unpack.stage(sources, os.path.join(tmp, "in"), limits, names)
        return {name: _read_text(path) for name, path in coursework_files(os.path.join(tmp, "in"), packages)}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def read_tree(folder: str) -> Dict[str, str]:
    """{name: text} of every file under a folder of kept sources (names relative to it)."""
    out = {}
    for here, dirs, files in os.walk(folder):
        dirs.sort()
        for f in sorted(files):
            path = os.path.join(here, f)
            if not os.path.islink(path) and os.path.isfile(path):
                out[os.path.relpath(path, folder).replace(os.sep, "/")] = _read_text(path)
    return out


def read_kept(student_folder: str) -> Optional[Dict[str, str]]:
    """{name: text} of ``<student_folder>/sources/``, or None when no sources were kept there."""
    if not os.path.isfile(os.path.join(student_folder, "sources.json")):
        return None
    return read_tree(os.path.join(student_folder, "sources"))


def keep_sources(sources: List[str], student_folder: str, packages: Tuple[str, ...],
                 names: Optional[List[str]] = None, limits: Optional[unpack.Limits] = None) -> str:
    """Keep the coursework code of a submission in ``<student_folder>/sources/`` (see the module's
    text); returns "kept", "unchanged" (sources.json has this content digest) or "error: why"."""
    digest = content_digest(sources)
    manifest = os.path.join(student_folder, "sources.json")
    if os.path.isfile(manifest):
        try:
            old = read_json(manifest)
        except ValueError:
            old = None
        if isinstance(old, dict) and old.get("schema") == SOURCES_SCHEMA and old.get("content") == digest \
                and tuple(old.get("packages") or ()) == tuple(packages):
            return "unchanged"
    try:
        files = take_in(sources, packages, names, limits)
        why = ""
    except (ValueError, OSError) as exc:
        files, why = {}, str(exc)
    target = os.path.join(student_folder, "sources")
    if os.path.lexists(target):
        shutil.rmtree(target)
    for name, text in files.items():
        path = os.path.join(target, *name.split("/"))
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
    os.makedirs(target, exist_ok=True)
    write_json(manifest, {"schema": SOURCES_SCHEMA, "content": digest, "packages": list(packages),
                          "files": sorted(files), "error": why})
    return "error: " + why if why else "kept"


def keep_all(out: str, students, packages: Tuple[str, ...], limits: Optional[unpack.Limits] = None) -> Dict[str, str]:
    """:func:`keep_sources` of every student (:class:`cw1.cohort.students.Student`) that has a
    folder ``OUT/<key>``; returns {key: what keep_sources said}."""
    said = {}
    for s in students:
        folder = os.path.join(out, s.key)
        if os.path.isdir(folder):
            said[s.key] = keep_sources(s.sources, folder, packages, s.file_names(), limits)
    return said
