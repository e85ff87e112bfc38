"""The pictures of a student's Q5 parts that lost marks: their arm beside the reference (no ROS).

For every Q5 part that was checked, has frames in the checker's result (``"frames"``, the frames
the node really sent at home and at its worst reading: :mod:`cw1.checking.arm_frames`) and did
not earn all its marks by the rubric, :func:`student_pictures` draws
:func:`cw1.checking.arm_picture.render` (the two arms, two views, at both readings, and the
caption in the report's words) into ``OUT/<student>/report_<part>.png`` beside ``report.md``,
and a thumbnail for the marker's row on ``index.html``.  A part that earned every mark gets no
picture (nothing to show), nor does a part whose node sent no frames (the report says why).  The
caption's first lines are the causes of the advice that cost marks (frame 5 at arm_link_5 in
5d), then what the picture itself says of the table's causes.

A picture is drawn again only when what it is drawn from changed: ``OUT/<student>/pictures.json``
keeps, per part, a digest of the part's frames, table and caption text and of the drawing code,
with the caption and the thumbnail, so a re-run or ``--merge`` that changes nothing draws nothing.
"""
from __future__ import annotations

import base64
import hashlib
import json
import os
from dataclasses import dataclass
from typing import Dict, List, Optional

from cw1.checking import arm_frames, arm_picture, feedback

from .results import CheckerResult, StudentRecord
from .rubric import Rubric

__all__ = ["PARTS", "Picture", "picture_file", "student_pictures", "data_uri"]

#: The parts that have pictures.
PARTS = ("q5b", "q5d")
_CACHE = "pictures.json"
_CODE = None


@dataclass
class Picture:
    """One part's picture: the PNG's file name beside report.md, its caption lines, the PNG's bytes
    and the thumbnail's."""

    file: str
    caption: List[str]
    png: bytes
    thumbnail: bytes


def picture_file(part: str) -> str:
    """The PNG of a part beside report.md: ``report_q5b.png``."""
    return "report_%s.png" % part


def data_uri(png: bytes) -> str:
    """A PNG as a data: URL (the pages fetch nothing)."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _code_digest() -> str:
    global _CODE
    if _CODE is None:
        h = hashlib.sha256()
        for mod in (arm_picture, arm_frames):
            with open(mod.__file__.replace(".pyc", ".py"), "rb") as fh:
                h.update(fh.read())
        _CODE = h.hexdigest()
    return _CODE


def _lost(rubric: Rubric, part: str, entry: dict) -> bool:
    return rubric.part_marks(part, entry) < rubric.part_total(part) - 1e-9


def _advice_text(rubric: Rubric, part: str, entry: dict) -> List[str]:
    """The causes of the part's advice that cost marks (the caption's first lines)."""
    counted = rubric.counted_advice(part, entry)
    return [str(c.get("cause") or c.get("detail") or "") for c in entry.get("checks") or ()
            if isinstance(c, dict) and c.get("name") in counted and (c.get("cause") or c.get("detail"))]


def _read_cache(path: str) -> Dict[str, dict]:
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def student_pictures(folder: str, record: StudentRecord, result: Optional[CheckerResult],
                     rubric: Rubric) -> Dict[str, Picture]:
    """{part: Picture} of a student (see the module), written into ``folder`` (OUT/<student>/);
    the pictures of parts that no longer lose marks are removed."""
    cache_path = os.path.join(folder, _CACHE)
    cache = _read_cache(cache_path)
    out: Dict[str, Picture] = {}
    kept: Dict[str, dict] = {}
    for part in PARTS:
        path = os.path.join(folder, picture_file(part))
        entry = result.parts.get(part) if result is not None else None
        wanted = (entry is not None and record.part_states.get(part) == "checked" and part in rubric.part_keys
                  and arm_frames.read_frames(entry) is not None and _lost(rubric, part, entry))
        if not wanted:
            if os.path.lexists(path):
                os.remove(path)
            continue
        text = _advice_text(rubric, part, entry)
        digest = hashlib.sha256(json.dumps([entry.get("frames"), entry.get("table"), text, _code_digest()],
                                           sort_keys=True).encode("utf-8")).hexdigest()
        old = cache.get(part) or {}
        png, thumb, lines = b"", b"", []
        if old.get("digest") == digest and os.path.isfile(path):
            with open(path, "rb") as fh:
                png = fh.read()
            lines = [str(x) for x in old.get("caption") or ()]
            try:
                thumb = base64.b64decode(old.get("thumbnail") or "")
            except (TypeError, ValueError):
                thumb = b""
        if not png or not thumb:
            png, lines = arm_picture.render(entry, feedback.part_table(entry), text)
            thumb = arm_picture.thumbnail(entry)
            with open(path + ".tmp", "wb") as fh:
                fh.write(png)
            os.replace(path + ".tmp", path)
        out[part] = Picture(picture_file(part), lines, png, thumb)
        kept[part] = {"digest": digest, "caption": lines, "thumbnail": base64.b64encode(thumb).decode("ascii")}
    if kept:
        with open(cache_path + ".tmp", "w", encoding="utf-8") as fh:
            json.dump(kept, fh, indent=1, sort_keys=True)
        os.replace(cache_path + ".tmp", cache_path)
    elif os.path.lexists(cache_path):
        os.remove(cache_path)
    return out
