"""The gradebook: one CSV row per student (no ROS).

Columns: ``student, name, status, q4_zyx, q4_rodrigues, [q4_rotmat,] q5b, q5d, total, report``:
the student key, the full name ("" when the platform gave none), the status (graded, partial,
build_failed, timeout, limit, error), the marks of each part the rubric grades (``q4_rotmat``
only when some student's result has that part), the total, and the report's path relative to
OUT.  Marks are plain numbers (``25``, ``12.5``); a part that was not checked has 0 (the status
says why).  Rows are sorted by student key.
"""
from __future__ import annotations

import csv
import io
from typing import Dict, List, Sequence

from .rubric import format_marks

__all__ = ["BASE_PARTS", "columns", "write_gradebook", "read_gradebook", "gradebook_text"]

#: The part columns every gradebook has, in order (q4_rotmat goes after q4_rodrigues).
BASE_PARTS = ("q4_zyx", "q4_rodrigues", "q5b", "q5d")


def columns(with_rotmat: bool) -> List[str]:
    parts = list(BASE_PARTS)
    if with_rotmat:
        parts.insert(2, "q4_rotmat")
    return ["student", "name", "status"] + parts + ["total", "report"]


def gradebook_text(rows: Sequence[Dict[str, object]], with_rotmat: bool) -> str:
    """The CSV text of rows ({column: value}; marks as numbers), sorted by student key."""
    cols = columns(with_rotmat)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for row in sorted(rows, key=lambda r: str(r["student"])):
        cells = []
        for c in cols:
            value = row.get(c, 0 if c in BASE_PARTS or c in ("q4_rotmat", "total") else "")
            cells.append(format_marks(value) if isinstance(value, (int, float)) and not isinstance(value, bool)
                         else str(value))
        writer.writerow(cells)
    return buf.getvalue()


def write_gradebook(path: str, rows: Sequence[Dict[str, object]], with_rotmat: bool):
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(gradebook_text(rows, with_rotmat))


def read_gradebook(path: str) -> List[Dict[str, str]]:
    """The rows of a gradebook file as {column: text}."""
    with open(path, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))
