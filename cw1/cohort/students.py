"""Who is who in a cohort folder: one student per entry, their key and name (no ROS).

A cohort is a folder as the learning platform exports it.  Every entry is one student:

* a Moodle folder ``<Full Name>_<participant id>_assignsubmission_<plugin>_`` (Moodle before 4.1;
  ``…_assignsubmission_<plugin>`` without the last ``_`` from 4.1 on), or a file with that prefix
  (Moodle's flat export): the student key is the participant id (the number of the grading
  worksheet's ``Participant N``, see :mod:`.moodle`), the name is the part before it.  Several entries with the same participant id are one student (the files of a
  flat export);
* any other folder or archive (``.zip``, ``.tar.gz``, ``.tgz``, ``.tar``, ``.tar.bz2``,
  ``.tar.xz``): the key is its base name without the archive suffix, and there is no name.

Hidden entries (``.DS_Store``, ``.git``) are ignored; other loose files are skipped and listed.
Keys are safe folder names (letters, digits, ``.``, ``_``, ``-``); two different entries that give
the same key are an error (``ValueError``).
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from typing import List, Tuple

__all__ = ["Student", "ARCHIVE_SUFFIXES", "archive_suffix", "parse_entry_name", "participant_id", "safe_key",
           "list_students", "student_from_path"]

#: Archive suffixes the intake unpacks, longest first.
ARCHIVE_SUFFIXES = (".tar.bz2", ".tar.xz", ".tar.gz", ".tbz2", ".txz", ".tgz", ".tar", ".zip")

_MOODLE = re.compile(r"^(?P<name>.+?)_(?P<id>\d+)_assign(?:ment)?submission_(?P<plugin>[A-Za-z]+)"
                     r"(?:_(?P<rest>.*))?$", re.DOTALL)
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


@dataclass
class Student:
    """One student of the cohort.

    key: the student key (the folder name under OUT, the gradebook's first column); name: the
    full name when the platform gave one, else ""; sources: the entries of the cohort folder
    (absolute paths, sorted) that hold the submission; moodle: the key is a participant id;
    intake_error: why the submission could not be taken in already when the cohort was read (a
    download zip's entry past the intake limits), else "".
    """

    key: str
    name: str = ""
    sources: List[str] = field(default_factory=list)
    moodle: bool = False
    intake_error: str = ""

    def file_names(self) -> List[str]:
        """The name each source file is taken in as: for a file of Moodle's flat export
        (``Full Name_123_assignsubmission_file_cw1.zip``) the part after the prefix, else ""
        (its own name)."""
        out = []
        for src in self.sources:
            m = _MOODLE.match(os.path.basename(src))
            out.append(m.group("rest") or "" if m and not os.path.isdir(src) else "")
        return out


def archive_suffix(name: str) -> str:
    """The archive suffix of a file name ('.tar.gz', '.zip', ...), or '' when it is no archive."""
    low = name.lower()
    for suffix in ARCHIVE_SUFFIXES:
        if low.endswith(suffix) and len(name) > len(suffix):
            return suffix
    return ""


def safe_key(text: str) -> str:
    """A folder-safe student key from any text: runs of other characters become '_'.

    Raises ValueError when nothing usable is left (an empty name, '.', '..').
    """
    key = _UNSAFE.sub("_", text).strip("_").lstrip(".")
    if not key or key in (".", ".."):
        raise ValueError("no usable student key in the entry name %r" % text)
    return key


def parse_entry_name(entry: str, is_dir: bool) -> Tuple[str, str, bool]:
    """(key, name, moodle) of one entry of the cohort folder (its base name).

    ``Full Name_123456_assignsubmission_file_`` -> ('123456', 'Full Name', True);
    ``alice.tar.gz`` -> ('alice', '', False); a folder ``bob`` -> ('bob', '', False).
    """
    m = _MOODLE.match(entry)
    if m:
        return m.group("id"), " ".join(m.group("name").split()), True
    base = entry
    if not is_dir:
        suffix = archive_suffix(entry)
        if suffix:
            base = entry[:-len(suffix)]
    return safe_key(base), "", False


def participant_id(entry: str) -> str:
    """The Moodle participant id of an entry name of the cohort folder, or "" when it is none:
    ``Full Name_123456_assignsubmission_file_`` (and ``…_file``, ``…_file_cw1.zip``) -> '123456'."""
    m = _MOODLE.match(entry)
    return m.group("id") if m else ""


def list_students(folder: str) -> Tuple[List[Student], List[str]]:
    """(students sorted by key, skipped entry names) of a cohort folder.

    Raises ValueError when the folder does not exist, or two entries give the same key without
    being one Moodle student.
    """
    if not os.path.isdir(folder):
        raise ValueError("cohort folder %s does not exist or is not a folder" % folder)
    by_key = {}
    skipped = []
    for entry in sorted(os.listdir(folder)):
        if entry.startswith("."):
            continue
        path = os.path.join(os.path.abspath(folder), entry)
        is_dir = os.path.isdir(path) and not os.path.islink(path)
        if not is_dir and not os.path.isfile(path):
            skipped.append(entry)
            continue
        try:
            key, name, moodle = parse_entry_name(entry, is_dir)
        except ValueError:
            skipped.append(entry)
            continue
        if not moodle and not is_dir and not archive_suffix(entry):
            skipped.append(entry)
            continue
        if key in by_key:
            other = by_key[key]
            if not (moodle and other.moodle):
                raise ValueError("two entries of %s give the student key %s: %s and %s (rename one)"
                                 % (folder, key, os.path.basename(other.sources[0]), entry))
            other.sources.append(path)
            other.name = other.name or name
            continue
        by_key[key] = Student(key, name, [path], moodle)
    return [by_key[k] for k in sorted(by_key)], skipped


def student_from_path(path: str) -> Student:
    """The student of ``--student PATH`` (a folder or an archive), named as in a cohort folder."""
    path = os.path.abspath(path)
    if not os.path.exists(path):
        raise ValueError("%s does not exist" % path)
    is_dir = os.path.isdir(path)
    if not is_dir and not archive_suffix(os.path.basename(path)):
        raise ValueError("%s is neither a folder nor an archive (%s)" % (path, ", ".join(ARCHIVE_SUFFIXES)))
    key, name, moodle = parse_entry_name(os.path.basename(path.rstrip("/")), is_dir)
    return Student(key, name, [path], moodle)
