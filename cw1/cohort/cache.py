"""Keys of re-runs: a digest of a submission's content, and the key of one grading (no ROS).

A second run skips a student whose :func:`cache_key` is the one their ``student.json`` has: the
same submission content (every file's relative path, mode bit for running and bytes, and every
link's target; so a renamed, added, changed or deleted file counts), the same checker version
(``cw1_ros.checker.version.checker_version()``, or the digest of a ``--checker`` program), the
same nodes of the rubric and the same grading settings (wall-time limit, sandbox or not).  The
marks are not part of the key: they are computed again from the stored result with the rubric of
each run.
"""
from __future__ import annotations

import hashlib
import json
import os
import stat
from typing import Dict, List

__all__ = ["content_digest", "file_digest", "cache_key"]

_CHUNK = 1 << 16


def file_digest(path: str) -> str:
    """sha256 hex digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while True:
            chunk = fh.read(_CHUNK)
            if not chunk:
                break
            h.update(chunk)
    return h.hexdigest()


def _feed(h, path: str, rel: str):
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        h.update(b"L" + rel.encode("utf-8", "surrogateescape") + b"\0" +
                 os.readlink(path).encode("utf-8", "surrogateescape") + b"\0")
    elif stat.S_ISREG(st.st_mode):
        h.update(b"F" + rel.encode("utf-8", "surrogateescape") + b"\0" +
                 (b"x" if st.st_mode & stat.S_IXUSR else b"-") + file_digest(path).encode() + b"\0")
    elif stat.S_ISDIR(st.st_mode):
        h.update(b"D" + rel.encode("utf-8", "surrogateescape") + b"\0")


def content_digest(sources: List[str]) -> str:
    """sha256 hex digest of a student's sources (files and folders, walked in sorted order)."""
    h = hashlib.sha256()
    for src in sorted(sources):
        base = os.path.basename(src.rstrip("/"))
        _feed(h, src, base)
        if os.path.isdir(src) and not os.path.islink(src):
            for here, dirs, files in os.walk(src):
                dirs.sort()
                for name in sorted(dirs + files):
                    path = os.path.join(here, name)
                    _feed(h, path, base + "/" + os.path.relpath(path, src).replace(os.sep, "/"))
    return h.hexdigest()


def cache_key(content: str, checker_version: str, layout: str, settings: Dict[str, object]) -> str:
    """The key of one grading: content digest, checker version, rubric layout, settings."""
    data = json.dumps([content, checker_version, layout, sorted(settings.items())], sort_keys=True)
    return hashlib.sha256(data.encode()).hexdigest()[:32]
