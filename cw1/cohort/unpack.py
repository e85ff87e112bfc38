"""Safe intake of one submission: its folders and archives copied into a staging folder (no ROS).

Nothing of the cohort folder is changed: every source is read and its content written under
``dest``.  What is refused, and why:

* a member name that is absolute (``/etc/x``, ``C:\\x``) or climbs out (``../x``): skipped, and
  said in the advice;
* symbolic links whose target leaves the submission, hard links to anything not unpacked before,
  devices and FIFOs: skipped (advice); a zip's symbolic links are always skipped;
* more than :attr:`Limits.max_files` entries, more than :attr:`Limits.max_bytes` in all or
  :attr:`Limits.max_file_bytes` in one file (counted on the bytes actually written, not on the
  sizes an archive declares, so a zip bomb stops at the limit): :class:`IntakeError`;
* an unreadable or encrypted archive: :class:`IntakeError`.

Archives found in the submission are unpacked too, one level deep: a zip inside the student's
zip is unpacked, a zip inside that one is left as it is (advice).  Run bits are kept for owner,
group and others alike (``0o755`` or ``0o644``); no other mode, owner or time is.

:func:`unpack_download` takes Moodle's "Download all submissions" zip itself: each entry at its
top (a submission's folder ``<Full name>_<id>_assignsubmission_file[_]/…``, or a file
``<Full name>_<id>_assignsubmission_file_<file>`` of the flat export Moodle writes when "Download
submissions in folders" is off) is unpacked as that entry of a cohort folder, under the limits of
one submission, with the same refusals; :func:`list_download` lists its students.
"""
from __future__ import annotations

import os
import shutil
import stat
import tarfile
import zipfile
from collections import OrderedDict
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

from .students import Student, archive_suffix, list_students, participant_id

__all__ = ["IntakeError", "Limits", "safe_member_path", "stage", "unpack_download", "list_download"]

_CHUNK = 1 << 16


class IntakeError(ValueError):
    """The submission cannot be taken in (unreadable, unsafe or too large); the message says why."""


@dataclass(frozen=True)
class Limits:
    """What one submission may unpack to: files (entries), bytes in all, bytes in one file."""

    max_files: int = 20000
    max_bytes: int = 200 * 1024 * 1024
    max_file_bytes: int = 100 * 1024 * 1024

    def __post_init__(self):
        for name in ("max_files", "max_bytes", "max_file_bytes"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                raise ValueError("Limits.%s must be a positive integer, got %r" % (name, value))


def _mb(n: int) -> str:
    return "%g MB" % round(n / (1024 * 1024), 1)


class _Budget:
    """Counts entries and bytes against the limits of one submission."""

    def __init__(self, limits: Limits):
        self.limits = limits
        self.files = 0
        self.bytes = 0

    def entry(self):
        self.files += 1
        if self.files > self.limits.max_files:
            raise IntakeError("the submission holds more than %d files and folders (a limit of the grader)"
                              % self.limits.max_files)

    def copy(self, src, dst_path, what):
        """Copy a stream into a new file, counting its bytes."""
        written = 0
        with open(dst_path, "wb") as out:
            while True:
                chunk = src.read(_CHUNK)
                if not chunk:
                    break
                written += len(chunk)
                self.bytes += len(chunk)
                if written > self.limits.max_file_bytes:
                    raise IntakeError("%s unpacks to more than %s (a limit of the grader)"
                                      % (what, _mb(self.limits.max_file_bytes)))
                if self.bytes > self.limits.max_bytes:
                    raise IntakeError("the submission unpacks to more than %s in all (a limit of the grader)"
                                      % _mb(self.limits.max_bytes))
                out.write(chunk)


def safe_member_path(name: str) -> Optional[str]:
    """The relative path (with '/') an archive member or file name may be written to, or None.

    Backslashes are read as separators (zips written on Windows); '.' parts and empty parts are
    dropped.  None for an absolute name, a drive letter, a '..' part or a NUL character.
    """
    if "\0" in name:
        return None
    text = name.replace("\\", "/")
    if text.startswith("/") or (len(text) >= 2 and text[1] == ":" and text[0].isalpha()):
        return None
    parts = [p for p in text.split("/") if p not in ("", ".")]
    if any(p == ".." for p in parts):
        return None
    return "/".join(parts)


def _mode(executable: bool) -> int:
    return 0o755 if executable else 0o644


def _make_parent(dest: str, rel: str) -> str:
    target = os.path.join(dest, *rel.split("/"))
    parent = os.path.dirname(target)
    if os.path.lexists(parent) and not os.path.isdir(parent):
        raise IntakeError("%s is both a file and a folder in the archive" % os.path.dirname(rel))
    os.makedirs(parent, exist_ok=True)
    return target


def _open_zip(path: str, label: str) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise IntakeError("%s is not a readable zip archive (%s)" % (label, exc)) from None


def _zip_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, rel: str, dest: str, budget: _Budget,
                advice: List[str], label: str):
    """Write one member of a zip (its safe relative path ``rel``) under dest, counted by budget."""
    mode = info.external_attr >> 16
    if stat.S_ISLNK(mode):
        advice.append("%s: the symbolic link %s was skipped" % (label, rel))
        return
    if info.is_dir():
        _make_parent(dest, rel + "/x")
        return
    target = _make_parent(dest, rel)
    if os.path.isdir(target):
        raise IntakeError("%s: %s is both a file and a folder" % (label, rel))
    try:
        with zf.open(info) as src:
            budget.copy(src, target, "%s: %s" % (label, rel))
    except (RuntimeError, NotImplementedError, zipfile.BadZipFile, OSError, EOFError) as exc:
        # RuntimeError: an encrypted member; NotImplementedError: an unknown compression
        raise IntakeError("%s: cannot unpack %s (%s)" % (label, rel, exc)) from None
    os.chmod(target, _mode(info.create_system == 3 and bool(mode & stat.S_IXUSR)))


def _unpack_zip(path: str, dest: str, budget: _Budget, advice: List[str], label: str):
    with _open_zip(path, label) as zf:
        for info in zf.infolist():
            budget.entry()
            rel = safe_member_path(info.filename)
            if rel is None:
                advice.append("%s: the member %r points outside the submission: skipped" % (label, info.filename))
                continue
            if rel:
                _zip_member(zf, info, rel, dest, budget, advice, label)


def _unpack_tar(path: str, dest: str, budget: _Budget, advice: List[str], label: str):
    try:
        tf = tarfile.open(path, "r:*")
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise IntakeError("%s is not a readable tar archive (%s)" % (label, exc)) from None
    written = {}
    try:
        with tf:
            for member in tf:
                budget.entry()
                rel = safe_member_path(member.name)
                if rel is None:
                    advice.append("%s: the member %r points outside the submission: skipped" % (label, member.name))
                    continue
                if not rel:
                    continue
                if member.isdir():
                    _make_parent(dest, rel + "/x")
                elif member.isfile():
                    target = _make_parent(dest, rel)
                    if os.path.isdir(target):
                        raise IntakeError("%s: %s is both a file and a folder" % (label, rel))
                    src = tf.extractfile(member)
                    budget.copy(src, target, "%s: %s" % (label, rel))
                    os.chmod(target, _mode(bool(member.mode & stat.S_IXUSR)))
                    written[rel] = target
                elif member.issym():
                    resolved = os.path.normpath(os.path.join(os.path.dirname(rel), member.linkname))
                    if (os.path.isabs(member.linkname) or resolved == ".." or resolved.startswith("../")
                            or "\0" in member.linkname):
                        advice.append("%s: the symbolic link %s -> %s points outside the submission: skipped"
                                      % (label, rel, member.linkname))
                        continue
                    target = _make_parent(dest, rel)
                    if not os.path.lexists(target):
                        os.symlink(member.linkname, target)
                elif member.islnk():
                    source = written.get(safe_member_path(member.linkname) or "")
                    if source is None:
                        advice.append("%s: the hard link %s -> %s was skipped" % (label, rel, member.linkname))
                        continue
                    target = _make_parent(dest, rel)
                    with open(source, "rb") as src:
                        budget.copy(src, target, "%s: %s" % (label, rel))
                    os.chmod(target, os.stat(source).st_mode & 0o777)
                else:
                    advice.append("%s: the special file %s (a device or FIFO) was skipped" % (label, rel))
    except (tarfile.TarError, EOFError, OSError, zipfile.BadZipFile) as exc:
        raise IntakeError("%s: the archive is damaged (%s)" % (label, exc)) from None


def _unpack(path: str, dest: str, budget: _Budget, advice: List[str], label: str):
    os.makedirs(dest, exist_ok=True)
    if archive_suffix(path) == ".zip":
        _unpack_zip(path, dest, budget, advice, label)
    else:
        _unpack_tar(path, dest, budget, advice, label)


def _copy_folder(src: str, dest: str, budget: _Budget, advice: List[str], label: str) -> List[str]:
    """Copy a folder: regular files and folders; links only when they stay inside ``src``.

    Returns the paths of the regular files written."""
    root = os.path.realpath(src)
    written = []
    for here, dirs, files in os.walk(src):
        dirs.sort()
        rel_here = os.path.relpath(here, src)
        out_here = dest if rel_here == "." else os.path.join(dest, rel_here)
        os.makedirs(out_here, exist_ok=True)
        for name in sorted(dirs + files):
            budget.entry()
            path = os.path.join(here, name)
            rel = os.path.normpath(os.path.join(rel_here, name))
            st = os.lstat(path)
            out = os.path.join(out_here, name)
            if stat.S_ISLNK(st.st_mode):
                link = os.readlink(path)
                real = os.path.realpath(path)
                if os.path.isabs(link) or not (real == root or real.startswith(root + os.sep)):
                    advice.append("%s: the symbolic link %s -> %s points outside the submission: skipped"
                                  % (label, rel, link))
                elif not os.path.lexists(out):
                    os.symlink(link, out)
                if name in dirs:
                    dirs.remove(name)      # os.walk does not follow it; nothing to copy
            elif stat.S_ISREG(st.st_mode):
                if os.path.isdir(out):
                    raise IntakeError("%s: %s is both a file and a folder" % (label, rel))
                with open(path, "rb") as fh:
                    budget.copy(fh, out, "%s: %s" % (label, rel))
                os.chmod(out, _mode(bool(st.st_mode & stat.S_IXUSR)))
                written.append(out)
            elif not stat.S_ISDIR(st.st_mode):
                advice.append("%s: the special file %s was skipped" % (label, rel))
    return written


def _archives_in(folder: str) -> List[str]:
    out = []
    for here, dirs, files in os.walk(folder):
        dirs.sort()
        for name in sorted(files):
            path = os.path.join(here, name)
            if archive_suffix(name) and not os.path.islink(path):
                out.append(path)
    return out


def _unpack_found(archive: str, levels: int, budget: _Budget, advice: List[str], top: str):
    """Unpack an archive found in the staging folder into a folder beside it and remove it; then
    the archives inside it, while ``levels`` allows (else they are named in the advice)."""
    suffix = archive_suffix(archive)
    target = archive[:-len(suffix)]
    while os.path.lexists(target):
        target += "_unpacked"
    _unpack(archive, target, budget, advice, os.path.relpath(archive, top))
    os.remove(archive)
    _nested(target, levels - 1, budget, advice, top)


def _nested(folder: str, levels: int, budget: _Budget, advice: List[str], top: str, files=None):
    for path in (files if files is not None else _archives_in(folder)):
        if not archive_suffix(os.path.basename(path)) or not os.path.isfile(path):
            continue
        if levels > 0:
            _unpack_found(path, levels, budget, advice, top)
        else:
            advice.append("%s: an archive nested more than one level deep, not unpacked"
                          % os.path.relpath(path, top))


def stage(sources: List[str], dest: str, limits: Optional[Limits] = None,
          names: Optional[List[str]] = None) -> List[str]:
    """Copy and unpack a student's sources into ``dest`` (created); returns the advice lines.

    sources: folders and files of the cohort folder.  A folder is copied into ``dest``; an
    archive is unpacked into ``dest/<its name without the suffix>``; another file is copied as
    ``names[i]`` when given (the file name of a Moodle flat export) or its own name.  The
    submission's own archives (the sources, and archives in a folder source) are unpacked with
    the archives inside them, one level deep.  Raises :class:`IntakeError`.
    """
    limits = limits or Limits()
    budget = _Budget(limits)
    advice: List[str] = []
    os.makedirs(dest, exist_ok=True)
    for i, src in enumerate(sources):
        base = (names[i] if names and names[i] else os.path.basename(src.rstrip("/"))) or "submission"
        rel = (safe_member_path(base) or "submission").replace("/", "_")
        if os.path.isdir(src) and not os.path.islink(src):
            written = _copy_folder(src, dest, budget, advice, base)
            _nested(dest, 2, budget, advice, dest, files=written)
        elif os.path.isfile(src) and archive_suffix(rel):
            target = os.path.join(dest, rel[:-len(archive_suffix(rel))])
            while os.path.lexists(target):
                target += "_unpacked"
            _unpack(src, target, budget, advice, base)
            _nested(target, 1, budget, advice, dest)
        elif os.path.isfile(src):
            budget.entry()
            with open(src, "rb") as fh:
                budget.copy(fh, os.path.join(dest, rel), base)
    return advice


#: Entries at the top of a download that are no submission (a Mac's resource forks).
_NOT_SUBMISSIONS = ("__MACOSX",)


def unpack_download(path: str, dest: str, limits: Optional[Limits] = None) -> Tuple[Dict[str, str], List[str]]:
    """Unpack Moodle's "Download all submissions" zip into the folder ``dest`` (made), as the
    cohort folder it unzips to: every entry at the zip's top (a folder of one submission, or a
    file of the flat export) under the limits of one submission, with :func:`stage`'s refusals.

    Returns ({entry: why} of the entries that could not be taken in, left in dest empty (an empty
    folder or file) so that their students are still listed; the advice lines: members skipped).
    Raises :class:`IntakeError` when the zip cannot be read at all.
    """
    limits = limits or Limits()
    label = os.path.basename(path)
    os.makedirs(dest, exist_ok=True)
    errors: Dict[str, str] = {}
    advice: List[str] = []
    with _open_zip(path, label) as zf:
        groups: "OrderedDict[str, List[Tuple[zipfile.ZipInfo, str]]]" = OrderedDict()
        for info in zf.infolist():
            rel = safe_member_path(info.filename)
            if rel is None:
                advice.append("%s: the member %r points outside the download: skipped" % (label, info.filename))
                continue
            top = rel.split("/")[0]
            if rel and not top.startswith(".") and top not in _NOT_SUBMISSIONS:
                groups.setdefault(top, []).append((info, rel))
        # one submission's entries share its limits: a participant's folders (one per submission
        # plugin) or files (the flat export), else the entry alone
        owners: "OrderedDict[str, List[str]]" = OrderedDict()
        for top in groups:
            owners.setdefault(participant_id(top) or top, []).append(top)
        for tops in owners.values():
            budget = _Budget(limits)
            try:
                for top in tops:
                    for info, rel in groups[top]:
                        budget.entry()
                        _zip_member(zf, info, rel, dest, budget, advice, label)
            except (IntakeError, OSError) as exc:
                for top in tops:
                    errors[top] = str(exc)
                    _empty(os.path.join(dest, top), folder=len(groups[top]) > 1 or groups[top][0][1] != top
                           or groups[top][0][0].is_dir())
    return errors, advice


def _empty(target: str, folder: bool):
    """Leave an empty folder (or file) at target, whatever was written there."""
    if os.path.isdir(target) and not os.path.islink(target):
        shutil.rmtree(target)
    elif os.path.lexists(target):
        os.remove(target)
    if folder:
        os.makedirs(target)
    else:
        open(target, "wb").close()


def list_download(path: str, dest: str, limits: Optional[Limits] = None) -> Tuple[List[Student], List[str]]:
    """(students, skipped entries) of Moodle's download zip, unpacked into ``dest``
    (:func:`unpack_download`): the students of the cohort folder it unzips to
    (:func:`cw1.cohort.students.list_students`), a student whose entry could not be taken in
    carrying why (``Student.intake_error``).  ValueError as for a cohort folder, or when the zip
    cannot be read."""
    errors, _ = unpack_download(path, dest, limits)
    students, skipped = list_students(dest)
    for s in students:
        why = [errors[os.path.basename(src)] for src in s.sources if os.path.basename(src) in errors]
        s.intake_error = why[0] if why else ""          # one submission's entries share one error
    return students, skipped
