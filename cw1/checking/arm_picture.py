"""The picture of a Q5 part: the student's arm beside the reference's, as a PNG (no ROS).

Drawn from a part's ``"frames"`` (:mod:`.arm_frames`: the frames the node really sent at home and
at the reading where they are farthest from the reference's) with matplotlib's Agg backend,
imported only when a picture is drawn:

* **the arms**: each one a polyline of its origins base_link -> A1 -> ... -> A5, with a short
  x (red), y (green) and z (blue) axis on every frame and A1 ... A5 labelled; yours solid orange,
  the reference dashed grey, named in a legend ("yours", "the reference");
* **the views**: a row per reading (home, the worst reading), two views side by side: a side view
  in the vertical plane of the reference arm (the x-z plane when the arm stands on the z axis,
  as it does at home) and the top view (x-y); one scale on both axes of a view, base_link a black
  square, a scale bar of a round length instead of ticks (a third of the drawing time);
* **the caption** (:func:`caption`, drawn below the views and returned, so a report shows the
  same words): the caller's lines, then each cause of the part's table in the report's words
  (the source line a cause points at left out: the picture is about frames) followed by what the
  picture shows of it where one rule fits, then the worst reading, then what is drawn
  differently (a millimetres node at 1/1000, frames without a finite origin or rotation), then
  what the reference is.

The rule (:func:`caption`): a length (a, d) or angle (alpha, theta) difference of row i, the only
difference of the row's link parameters, is shown at home by frame i when frame i-1 has the
reference's rotation there: its origin's displacement along the link from frame i-1, in mm and
in words ("72 mm low", "20 mm along +x"; "relative to your A(i-1)" when frame i-1 is itself
displaced), or its rotation ("turned 17.2 deg about the z axis of your A2"). Where the rule does
not fit (joints that turn the other way, readings indexed by the table's row, a frame that is
no DH link) the cause is given alone: nothing is guessed.

The picture is :data:`SIZE` pixels, about 25 KB: with Pillow (Debian's python3-pil) it is
quantised to :data:`COLOURS` colours, without it (Noetic's Python may lack it) drawn without
antialiasing; either way about 4 times smaller than matplotlib's own PNG.
"""
from __future__ import annotations

import io
import math
import textwrap
from typing import List, Optional, Sequence, Tuple

import numpy as np

from . import feedback
from .arm_frames import FRAME_COUNT, ArmFrames, Reading, read_frames
from .identify import _rotation_angles
from .results import format_numbers
from .source_lines import strip_pointer
from .tolerances import ANG_TOL, POS_TOL

__all__ = ["SIZE", "THUMBNAIL_SIZE", "COLOURS", "YOURS_COLOUR", "REFERENCE_COLOUR", "AXIS_COLOURS",
           "caption", "render", "draw_part", "part_picture", "thumbnail", "png_size"]

#: The picture's size in pixels (width, height).
SIZE = (960, 720)
#: The thumbnail's size in pixels (:func:`thumbnail`).
THUMBNAIL_SIZE = (240, 180)
#: Colours of a quantised picture (with Pillow).
COLOURS = 64
YOURS_COLOUR = "#d35400"
REFERENCE_COLOUR = "#7f8c8d"
#: x, y, z axes of a frame.
AXIS_COLOURS = ("#e41a1c", "#2ca02c", "#1f5fd0")
_DPI = 100
_AXIS_LENGTH = 0.05          # [m], the x/y/z segments drawn on a frame
_CAPTION_WIDTH = 150         # characters per caption line in the picture
_CAPTION_LINES = 11          # lines that fit below the views
_LINK_PARAMS = ("a", "alpha", "d", "theta")


# --------------------------------------------------------------------------------------------
# the caption
# --------------------------------------------------------------------------------------------
def _mm(v: float) -> str:
    return "%.3g mm" % (abs(v) * 1000.0)


def _length(v: float) -> str:
    """'0.662 m', '5 mm' (below 0.1 m)."""
    return _mm(v) if abs(v) < 0.1 else "%.3g m" % abs(v)


def _direction(delta) -> str:
    """'72 mm low', '20 mm low and 15 mm along +x': the components of a displacement [m] of at
    least a quarter of its length (z first)."""
    size = float(np.linalg.norm(delta))
    words = []
    for k, plus, minus in ((2, "high", "low"), (0, "along +x", "along -x"), (1, "along +y", "along -y")):
        c = float(delta[k])
        if abs(c) >= max(POS_TOL, 0.25 * size):
            words.append("%s %s" % (_mm(c), plus if c > 0 else minus))
    return " and ".join(words)


def _finite(*arrays) -> bool:
    return all(np.isfinite(a).all() for a in arrays)


def _angle(R) -> float:
    return float(_rotation_angles(np.asarray(R, dtype=float)))


def _before_agrees(reading: Reading, i: int) -> bool:
    """Frame i-1 (0-based i; base_link for i = 0) has the reference's rotation."""
    if i == 0:
        return True
    S, G = reading.student[i - 1, :3, :3], reading.reference[i - 1, :3, :3]
    return _finite(S, G) and _angle(G.T @ S) <= ANG_TOL


def _shift(reading: Reading, row: int, unit: float) -> str:
    """'your A1 is 72 mm low': frame row's displacement along its link at home, or ''."""
    i = row - 1
    o_s = reading.student[:, :3, 3] * unit
    o_g = reading.reference[:, :3, 3]
    prev_s, prev_g = (o_s[i - 1], o_g[i - 1]) if i else (np.zeros(3), np.zeros(3))
    if not (_finite(o_s[i], o_g[i], prev_s, prev_g) and _before_agrees(reading, i)):
        return ""
    delta = (o_s[i] - prev_s) - (o_g[i] - prev_g)
    if float(np.linalg.norm(delta)) <= POS_TOL:
        return ""
    text = "your A%d is %s" % (row, _direction(delta))
    if i and float(np.linalg.norm(prev_s - prev_g)) > POS_TOL:
        text += " relative to your A%d" % (row - 1)
    return text


def _axis(R) -> np.ndarray:
    """The unit axis of a rotation matrix (its eigenvector of eigenvalue 1)."""
    w, v = np.linalg.eig(R)
    k = int(np.argmin(np.abs(w - 1.0)))
    a = np.real(v[:, k])
    return a / np.linalg.norm(a)


def _turn(reading: Reading, row: int) -> str:
    """'your A3 is turned 17.2 deg about the z axis of your A2': frame row's rotation at home
    against the reference's, or ''."""
    i = row - 1
    S, G = reading.student[i, :3, :3], reading.reference[i, :3, :3]
    if not (_finite(S, G) and _before_agrees(reading, i)):
        return ""
    rel = G.T @ S
    angle = _angle(rel)
    if angle <= ANG_TOL:
        return ""
    axis = G @ _axis(rel)
    named = [("the z axis of %s" % ("base_link" if i == 0 else "your A%d" % i),
              np.array([0.0, 0.0, 1.0]) if i == 0 else reading.student[i - 1, :3, 2])]
    named += [("its own %s axis" % n, G[:, k]) for k, n in enumerate("xyz")]
    about = next((n for n, u in named if _finite(u) and abs(abs(float(np.dot(axis, u))) - 1.0) <= 1e-6), "")
    return "your A%d is turned %.3g deg%s" % (row, math.degrees(angle), " about " + about if about else "")


def _shown(diff: feedback.Difference, frames: ArmFrames) -> str:
    """What the picture shows of one table difference (the rule of the module doc), or ''."""
    home = frames.home
    if home is None or diff.row is None or diff.param not in _LINK_PARAMS:
        return ""
    if diff.param in ("a", "d"):
        return _shift(home, diff.row, frames.unit)
    return _turn(home, diff.row)


def _rows_text(rows) -> str:
    return ", ".join("A%d" % r for r in rows)


def _cause_lines(frames: ArmFrames, table: Optional[feedback.DHTable]) -> List[str]:
    if table is None:
        return []
    causes = table.causes or [d.words for d in table.differences if d.words]
    out = []
    for cause in causes:
        text = strip_pointer(cause)
        mine = [d for d in table.differences if d.words and strip_pointer(d.words) == text]
        link_rows = {}
        for d in table.differences:
            if d.row is not None and d.param in _LINK_PARAMS:
                link_rows.setdefault(d.row, []).append(d)
        shown = ""
        if len(mine) == 1 and mine[0].param in _LINK_PARAMS and len(link_rows.get(mine[0].row, ())) == 1:
            shown = _shown(mine[0], frames)
        elif text.startswith("lengths in millimetres") and frames.unit != 1.0:
            shown = "yours are drawn at 1/1000"
        elif text.startswith("frames published without rotation") and frames.home is not None:
            rows = [d.row for d in table.differences if d.param == "form" and d.student == "no rotation"]
            flat = [r for r in rows if r and _finite(frames.home.student[r - 1, :3, :3]) and
                    _angle(frames.home.student[r - 1, :3, :3]) <= ANG_TOL]
            if flat and flat == rows:
                shown = "your %s have base_link's axes" % _rows_text(flat)
        out.append(text.rstrip(".") + (": " + shown if shown else ""))
    return out


def _worst_line(frames: ArmFrames) -> str:
    w = frames.worst
    if w is None:
        return ""
    S, G = w.student, w.reference
    pos = np.linalg.norm(S[:, :3, 3] * frames.unit - G[:, :3, 3], axis=1)
    ang = [_angle(G[i, :3, :3].T @ S[i, :3, :3]) if _finite(S[i, :3, :3], G[i, :3, :3]) else math.nan
           for i in range(FRAME_COUNT)]
    head = "the worst reading, %s (q = %s rad)" % (w.label, format_numbers(w.q, 3)[1:-1])
    if np.isfinite(pos).any() and float(np.nanmax(pos)) > POS_TOL:
        k = int(np.nanargmax(pos))
        text = "%s: your A%d is %s from the reference's" % (head, k + 1, _length(float(pos[k])))
    elif np.isfinite(ang).any() and float(np.nanmax(ang)) > ANG_TOL:
        k = int(np.nanargmax(ang))
        text = "%s: your origins are the reference's, your A%d is turned %.3g deg from it" % (
            head, k + 1, math.degrees(float(ang[k])))
    else:
        text = "%s: your frames are the reference's" % head
    return text


def _notes(frames: ArmFrames, said: Sequence[str] = ()) -> List[str]:
    out = []
    if frames.unit != 1.0 and not any("drawn at 1/1000" in s for s in said):
        out.append("your lengths are millimetres: your frames are drawn at 1/1000")
    for r in frames.readings:
        missing = [i + 1 for i in range(FRAME_COUNT) if not _finite(r.student[i, :3, 3])]
        no_axes = [i + 1 for i in range(FRAME_COUNT)
                   if i + 1 not in missing and not _finite(r.student[i, :3, :3])]
        if missing:
            out.append("%s: your %s not drawn (no finite origin)" % (r.label, _rows_text(missing)))
        if no_axes:
            out.append("%s: your %s drawn without axes (rotations not finite)" % (r.label, _rows_text(no_axes)))
    if frames.reference_from == "table":
        out.append("the reference: the nearest DH table that level (a) accepts, with your values where it "
                   "leaves them free")
    else:
        out.append("the reference: this package's model (level (b))")
    return out


def _restates(line: str, table: Optional[feedback.DHTable]) -> bool:
    """Whether a caller's line says nothing but causes of ``table`` (a check's cause is often
    the table's causes joined by "; "): the caption names each of those on its own line."""
    if table is None or not table.causes:
        return False
    rest = strip_pointer(line)
    for cause in sorted((strip_pointer(c) for c in table.causes), key=len, reverse=True):
        rest = rest.replace(cause, "")
    return not rest.strip(" ;.")


def caption(frames, table=None, text: Sequence[str] = ()) -> List[str]:
    """The caption of a part's picture (see the module doc): ``text`` (the caller's lines), the
    causes of ``table`` (the part's ``"table"``, a dict as in the --json result, or a
    :class:`cw1.checking.feedback.DHTable`; None: no causes) with what the picture shows of
    each, the worst reading, what is drawn differently, what the reference is.  frames: the
    part's ``"frames"`` (dict) or an :class:`ArmFrames`; [] when it has none."""
    frames = read_frames(frames)
    if frames is None:
        return []
    if table is not None and not isinstance(table, feedback.DHTable):
        table = feedback.read_table(table)
    out = [t.strip() for t in text if t and t.strip() and not _restates(t, table)]
    out += _cause_lines(frames, table)
    worst = _worst_line(frames)
    if worst:
        out.append(worst)
    return out + _notes(frames, out)


# --------------------------------------------------------------------------------------------
# drawing
# --------------------------------------------------------------------------------------------
def _plane(reading: Reading) -> Tuple[np.ndarray, str]:
    """The horizontal direction of the side view (unit, in base_link) and its title: the azimuth
    of the reference's origin farthest from the z axis, x when every one is within 1 cm."""
    G = reading.reference[:, :3, 3]
    h = np.where(np.isfinite(G[:, :2]), G[:, :2], 0.0)
    r = np.linalg.norm(h, axis=1)
    k = int(np.argmax(r))
    if r[k] <= 0.01:
        return np.array([1.0, 0.0, 0.0]), "front view (x-z)"
    az = math.atan2(h[k, 1], h[k, 0])
    u = np.array([math.cos(az), math.sin(az), 0.0])
    return u, "side view (the arm's plane, azimuth %.0f deg)" % math.degrees(az)


def _text(s: str) -> str:
    return s.replace("$", r"\$")


def _labels(points, rows):
    """[(text, point)]: the frames whose drawn origins coincide (2 mm) share one label ("A3 A4")."""
    out = []
    for p, r in zip(points, rows):
        for k, (text, q) in enumerate(out):
            if float(np.linalg.norm(p - q)) <= 0.002:
                out[k] = ("%s A%d" % (text, r), q)
                break
        else:
            out.append(("A%d" % r, p))
    return out


def _draw_arm(ax, F, project, colour, dashed, label, labels=True, small=False):
    """One arm: the polyline base -> A1 .. A5 of the finite origins, the x/y/z axes of the
    frames with finite rotations (a line collection per colour), the A labels."""
    from matplotlib.collections import LineCollection
    rows = [i + 1 for i in range(FRAME_COUNT) if _finite(F[i, :3, 3])]
    xy = np.array([project(np.zeros(3))] + [project(F[r - 1, :3, 3]) for r in rows])
    width = (1.2 if small else 2.2) if not dashed else (1.0 if small else 1.6)
    ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=width, ls="--" if dashed else "-", marker="o",
            ms=2.0 if small else 3.5, label=label, zorder=3 if not dashed else 2)
    for k in range(3):
        segs = [[project(F[r - 1, :3, 3]), project(F[r - 1, :3, 3] + _AXIS_LENGTH * F[r - 1, :3, k])]
                for r in rows if _finite(F[r - 1, :3, :3])]
        if segs:
            ax.add_collection(LineCollection(segs, colors=AXIS_COLOURS[k], linewidths=0.8 if dashed else 1.4,
                                             alpha=0.5 if dashed else 1.0, zorder=4 if not dashed else 2))
    if labels:
        for text, p in _labels(list(xy[1:]), rows):
            ax.annotate(text, p, xytext=(-6, -10) if dashed else (5, 4), textcoords="offset points",
                        fontsize=6.5 if dashed else 7.5, color=colour, ha="right" if dashed else "left",
                        fontweight="normal" if dashed else "bold")


def _limits(ax, points, box, margin=0.06) -> Tuple[np.ndarray, np.ndarray]:
    """Set the view's limits around the points with one scale on both axes (``box``: the axes'
    size in pixels): (lower, upper) corners [m]."""
    P = np.array([p for p in points if np.isfinite(p).all()] or [[0.0, 0.0]])
    lo, hi = P.min(axis=0) - margin, P.max(axis=0) + margin
    scale = max((hi[0] - lo[0]) / box[0], (hi[1] - lo[1]) / box[1])
    mid = 0.5 * (lo + hi)
    half = 0.5 * scale * np.array(box, dtype=float)
    lo, hi = mid - half, mid + half
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    return lo, hi


def _scale_bar(ax, lo, hi):
    """A bar of a round length (at most a fifth of the view's width) in the lower right corner."""
    width = float(hi[0] - lo[0])
    length = next((v for v in (1000.0, 100.0, 10.0, 5.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01, 5e-3, 2e-3)
                   if v <= width / 5.0), 1e-3)
    x1 = float(hi[0]) - 0.04 * width
    y = float(lo[1]) + 0.05 * float(hi[1] - lo[1])
    ax.plot([x1 - length, x1], [y, y], color="black", lw=1.5, solid_capstyle="butt", zorder=6)
    ax.annotate(_length(length), (x1 - 0.5 * length, y), xytext=(0, 2.5), textcoords="offset points",
                ha="center", va="bottom", fontsize=6.5, zorder=6)


def _panel(ax, reading: Optional[Reading], unit: float, view: str, title: str, box, small=False):
    """One view of one reading: both arms, the base, a frame around it, and (unless small) the
    title, the directions of the view's axes and a scale bar; no ticks (the scale bar says how
    long a length is, at a third of the drawing time)."""
    from matplotlib.patches import Rectangle
    ax.set_axis_off()
    ax.add_patch(Rectangle((0.0, 0.0), 1.0, 1.0, transform=ax.transAxes, fill=False, lw=0.6, ec="#999999",
                           clip_on=False))
    if reading is None:
        ax.text(0.5, 0.5, "no frames at this reading", ha="center", va="center", transform=ax.transAxes,
                fontsize=8, color="#555555")
        ax.set_title(_text(title), fontsize=8, y=1.0, pad=3)
        return
    S = reading.student.copy()
    S[:, :3, 3] *= unit
    G = reading.reference
    if view == "side":
        u, name = _plane(reading)

        def project(p):
            return np.array([float(np.dot(p, u)), float(p[2])])
        axes = "→ x, ↑ z" if name.startswith("front") else "→ along the arm's plane, ↑ z"
    else:
        name = "top view (x-y)"

        def project(p):
            return np.array([float(p[0]), float(p[1])])
        axes = "→ x, ↑ y"
    _draw_arm(ax, G, project, REFERENCE_COLOUR, True, "the reference", labels=not small, small=small)
    _draw_arm(ax, S, project, YOURS_COLOUR, False, "yours", labels=not small, small=small)
    ax.plot([0.0], [0.0], marker="s", color="black", ms=3 if small else 4, zorder=5)
    points = [project(np.zeros(3))]
    for F in (S, G):
        points += [project(F[i, :3, 3]) for i in range(FRAME_COUNT)]
    lo, hi = _limits(ax, points, box)
    if small:
        return
    ax.set_title(_text("%s, %s" % (title, name)), fontsize=8, y=1.0, pad=3)
    ax.text(0.02, 0.03, _text("■ base_link; " + axes), transform=ax.transAxes, fontsize=6.5, color="#444444")
    _scale_bar(ax, lo, hi)


#: Without Pillow (no quantising) the picture is drawn without antialiasing: 4 times smaller.
_ALIASED = {"lines.antialiased": False, "patch.antialiased": False, "text.antialiased": False}


def _pillow():
    """PIL.Image, or None (Pillow is optional: Noetic's Python may not have it)."""
    try:
        from PIL import Image
    except ImportError:
        return None
    return Image


def _draw(size, paint) -> bytes:
    """The PNG of a figure of ``size`` pixels that paint(fig) fills (matplotlib's Agg backend):
    quantised to COLOURS colours with Pillow, else drawn without antialiasing."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    image = _pillow()
    with matplotlib.rc_context({} if image is not None else _ALIASED):
        fig = Figure(figsize=(size[0] / float(_DPI), size[1] / float(_DPI)), dpi=_DPI)
        canvas = FigureCanvasAgg(fig)
        paint(fig)
        if image is None:
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=_DPI)
            return buf.getvalue()
        canvas.draw()
        w, h = canvas.get_width_height()
        rgba = np.frombuffer(canvas.buffer_rgba(), dtype=np.uint8).reshape(h, w, 4)
    out = io.BytesIO()
    # method 2: Pillow's fast octree (Image.Quantize.FASTOCTREE), 20 times faster than median cut
    image.fromarray(np.ascontiguousarray(rgba[:, :, :3])).quantize(colors=COLOURS, method=2).save(out, format="PNG")
    return out.getvalue()


def _wrapped(lines: Sequence[str]) -> List[str]:
    out = []
    for line in lines:
        out += textwrap.wrap(line, _CAPTION_WIDTH, subsequent_indent="    ", break_long_words=True) or [""]
    if len(out) > _CAPTION_LINES:
        out = out[:_CAPTION_LINES - 1] + ["(%d more lines: see the report)" % (len(out) - _CAPTION_LINES + 1)]
    return out


def render(frames, table=None, text: Sequence[str] = ()) -> Tuple[bytes, List[str]]:
    """(the PNG of a part's picture, its caption lines); frames, table, text as for
    :func:`caption`.  ValueError when the part has no frames."""
    arm = read_frames(frames)
    if arm is None:
        raise ValueError("no frames to draw: the part has no \"frames\" with a student origin")
    lines = caption(arm, table, text)
    rows = ((arm.home, "home (q = 0)"),
            (arm.worst, "worst: %s" % (arm.worst.label if arm.worst is not None else "-")))

    def paint(fig):
        for r, (reading, title) in enumerate(rows):
            bottom = 0.635 - r * 0.37
            for c, view in enumerate(("side", "top")):
                ax = fig.add_axes([0.05 + c * 0.48, bottom, 0.44, 0.285])
                _panel(ax, reading, arm.unit, view, title, (0.44 * SIZE[0], 0.285 * SIZE[1]))
                if r == 0 and c == 0:
                    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
        fig.text(0.05, 0.965, "Your frames (as your node sent them) beside the reference's; axes: x red, y green, "
                 "z blue", fontsize=8.5, va="top")
        y = 0.195
        for line in _wrapped(lines):
            fig.text(0.02, y, _text(line), fontsize=7.5, va="top", family="DejaVu Sans")
            y -= 0.0172
    return _draw(SIZE, paint), lines


def draw_part(frames, table=None, path: Optional[str] = None, text: Sequence[str] = ()) -> List[str]:
    """Write a part's picture (:func:`render`) to ``path`` (PNG; nothing written when None);
    returns its caption lines ([] and nothing written when the part has no frames)."""
    if read_frames(frames) is None:
        return []
    data, lines = render(frames, table, text)
    if path:
        with open(path, "wb") as fh:
            fh.write(data)
    return lines


def part_picture(part, path: Optional[str] = None, text: Sequence[str] = ()) -> List[str]:
    """:func:`draw_part` of a part: a --json part dict or a :class:`cw1.checking.PartResult`,
    its ``"frames"`` and ``"table"``."""
    frames = part.get("frames") if isinstance(part, dict) else getattr(part, "frames", None)
    return draw_part(frames, feedback.part_table(part), path, text)


def thumbnail(frames) -> bytes:
    """A small PNG (:data:`THUMBNAIL_SIZE`) of a part's frames for a list of students: the side
    view at the worst reading (home when there is none), no text; ValueError without frames."""
    arm = read_frames(frames)
    if arm is None:
        raise ValueError("no frames to draw: the part has no \"frames\" with a student origin")
    def paint(fig):
        ax = fig.add_axes([0.02, 0.02, 0.96, 0.96])
        _panel(ax, arm.worst or arm.home, arm.unit, "side", "", (0.96 * THUMBNAIL_SIZE[0], 0.96 * THUMBNAIL_SIZE[1]),
               small=True)
    return _draw(THUMBNAIL_SIZE, paint)


def png_size(data: bytes) -> Tuple[int, int]:
    """(width, height) in pixels of PNG bytes (from its IHDR chunk); ValueError when not a PNG."""
    if len(data) < 24 or data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        raise ValueError("not a PNG")
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
