"""The rubric: where each part's node is, and the marks of each check (no ROS).

A rubric is a YAML file (the default is ``rubric.yaml`` beside this module; docs/checking.md,
"The rubric"), schema 1::

    schema: 1
    name: coursework 1, 100 marks            # optional, shown in the summary
    nodes:                                   # the checker's --run parts
      q4:  {package: cw1q4, file: cw1q4_node, build: [cw1q4_srv, cw1q4], rotmat: false}
      q5b: {package: cw1q5, file: cw1q5b_node, build: [cw1q5]}
      q5d: {package: cw1q5, file: cw1q5d_node, build: [cw1q5]}
    parts:                                   # the checker's parts (cw1.checking.PARTS)
      q4_zyx: {identity: 2, random: 8, ...}  # check name -> marks
      q5d: {5d joint positions (b): {marks: 3, advice: 0}, ...}
      q5d:                                   # Q5 by the DH table read off the frames
        table: {check: 5d DH frames (a), frames: 4, joints: 5, links: 10}
    rodrigues: rotation_vector               # or also_classical: tan(theta/2)·u earns too

:func:`load_rubric` reads and validates one (``ValueError`` naming the key that is wrong);
:meth:`Rubric.part_marks` turns a part of the checker's result into marks,
:meth:`Rubric.part_breakdown` into the marks of each entry.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

from cw1.checking import feedback
from cw1.checking.q4 import GIBBS

__all__ = ["NODE_PARTS", "KNOWN_CHECKS", "RODRIGUES", "NodeSpec", "CheckMarks", "TableMarks", "Rubric",
           "parse_rubric", "load_rubric", "DEFAULT_RUBRIC", "format_marks", "parse_text"]

DEFAULT_RUBRIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "rubric.yaml")

#: The checker's parts answered by each --run part (q4_rotmat only with rotmat: true).
NODE_PARTS = {"q4": ("q4_zyx", "q4_rodrigues"), "q5b": ("q5b",), "q5d": ("q5d",)}
_ALL_PARTS = ("q4_zyx", "q4_rodrigues", "q4_rotmat", "q5b", "q5d")
_Q4 = ("service", "field layout", "identity", "random", "q and -q", "pitch +-90 deg",
       "pitch within 1e-7 of +-90 deg", "tiny angles", "half turns", "w < 0", "non-unit input")
_Q5 = ("frames found", "frame names", "frames for every reading", "joints by name", "stamps",
       "tf messages per reading", "unusable joint states", "half-turn frames", "other joint_states publishers",
       "process")
#: The check names the checker gives each part (a rubric naming another check gets a warning).
KNOWN_CHECKS = {
    "q4_zyx": _Q4, "q4_rodrigues": _Q4,
    "q4_rotmat": ("service", "field layout", "identity", "random", "half turns", "tiny angles"),
    "q5b": _Q5 + ("5b geometry (a)", "5b model (b)"),
    "q5d": _Q5 + ("5d DH frames (a)", "5d joint positions (b)"),
}
#: What "Rodrigues" may be: the rotation vector theta·u only (the default, as the course's own
#: solution), or also the classical Rodrigues parameters tan(theta/2)·u.
RODRIGUES = ("rotation_vector", "also_classical")
#: The part's property check a table entry of each Q5 part is decided by, by default.
TABLE_CHECKS = {"q5b": "5b geometry (a)", "q5d": "5d DH frames (a)"}
_TABLE_KEYS = ("check", "frames", "joints", "links")
_PKG = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_FILE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")


def format_marks(value: float) -> str:
    """Marks as people write them: 25, 12.5, 0.33 (at most two decimals, never an exponent)."""
    text = "%.2f" % (round(float(value), 2) + 0.0)
    return text.rstrip("0").rstrip(".") if "." in text else text


@dataclass(frozen=True)
class NodeSpec:
    """Where the node of one --run part is: package, the template's program name (no .py), the
    packages to build for it, and (q4) whether rotmat2quat is graded."""

    part: str
    package: str
    file: str
    build: Tuple[str, ...]
    rotmat: bool = False

    @property
    def parts(self) -> Tuple[str, ...]:
        return NODE_PARTS[self.part] + (("q4_rotmat",) if self.rotmat else ())


@dataclass(frozen=True)
class CheckMarks:
    """The marks of one check: ``marks`` when it passes, ``advice * marks`` when it is advice."""

    marks: float
    advice: float = 1.0

    def earned(self, status: str) -> float:
        if status == "pass":
            return self.marks
        if status == "advice":
            return self.marks * self.advice
        return 0.0


@dataclass(frozen=True)
class TableMarks:
    """The marks of a Q5 part by the DH table the checker read off the frames (its ``"table"``).

    check: the property check that decides (when it passes or is advice, every mark is earned);
    frames: marks for the frames published (a fifth for each row of the table but a row of form
    "no frames"); joints: for each row driven by its joint and turning its way (a fifth each);
    links: ((param, marks), ...) for each row's a, alpha, d and theta offset as the reference's
    (a fifth of a parameter's marks each).  When the check fails, a row earns the marks no
    difference of the table takes (a difference without a row is about every row): one about
    the row's "joint", "sign" or "scale" (readings as degrees) takes its joint mark; one about a
    parameter takes that parameter's mark; one about its "form" takes its link marks (for
    "millimetres" those of a and d only); one of another kind takes its link marks; an undefined
    parameter earns nothing.  A failed check whose table lists no difference earns the frames
    only.  Without a table (no frames, an older result) the entry earns all of its marks when
    the check passes, else nothing.
    """

    check: str
    frames: float = 0.0
    joints: float = 0.0
    links: Tuple[Tuple[str, float], ...] = ()

    @property
    def marks(self) -> float:
        return self.frames + self.joints + sum(m for _, m in self.links)

    def earned(self, status: str, table: Optional[feedback.DHTable]) -> Dict[str, float]:
        """{"frames", "joints", "links"}: the marks earned of each group; status: the decisive
        check's (lower case, "" when absent); table: the part's (None without one)."""
        full = {"frames": self.frames, "joints": self.joints, "links": sum(m for _, m in self.links)}
        if status in ("pass", "advice"):
            return full
        got = {"frames": 0.0, "joints": 0.0, "links": 0.0}
        if table is None:
            return got
        n = feedback.TABLE_ROWS
        rows = [r for r in table.student if r.form != "no frames"]
        got["frames"] = self.frames * len(rows) / n
        diffs = table.differences
        if not diffs:
            return got
        for row in rows:
            mine = [d for d in diffs if d.row is None or d.row == row.row]
            if not any(d.param in feedback.SENSE_PARAMS for d in mine):
                got["joints"] += self.joints / n
            taken = set()
            for d in mine:
                if d.param in feedback.LINK_PARAMS:
                    taken.add(d.param)
                elif d.param == "form" and d.student == "millimetres":
                    taken |= {"a", "d"}
                elif d.param not in feedback.SENSE_PARAMS:
                    taken |= set(feedback.LINK_PARAMS)
            for param, marks in self.links:
                if param not in taken and row.value(param) is not None:
                    got["links"] += marks / n
        return got


@dataclass
class Rubric:
    """A validated rubric: its nodes (in order), the marks of each part's checks, and its name."""

    nodes: Tuple[NodeSpec, ...]
    parts: Dict[str, Dict[str, CheckMarks]]
    name: str = ""
    source: str = ""
    text: str = ""
    warnings: List[str] = field(default_factory=list)
    tables: Dict[str, TableMarks] = field(default_factory=dict)
    rodrigues: str = "rotation_vector"

    @property
    def packages(self) -> Tuple[str, ...]:
        """The coursework's packages: every package a node is in or needs, in rubric order."""
        out: List[str] = []
        for n in self.nodes:
            for p in (n.package,) + n.build:
                if p not in out:
                    out.append(p)
        return tuple(out)

    @property
    def part_keys(self) -> Tuple[str, ...]:
        """The graded parts, in the checker's order (cw1.checking.PARTS)."""
        wanted = [p for n in self.nodes for p in n.parts]
        return tuple(p for p in _ALL_PARTS if p in wanted)

    def node(self, part: str) -> Optional[NodeSpec]:
        return next((n for n in self.nodes if n.part == part), None)

    def part_total(self, part: str) -> float:
        table = self.tables.get(part)
        return sum(c.marks for c in self.parts.get(part, {}).values()) + (table.marks if table else 0.0)

    @property
    def total(self) -> float:
        return sum(self.part_total(p) for p in self.part_keys)

    def part_marks(self, part: str, result_part: Optional[dict]) -> float:
        """Marks of one part from its --json entry ({"verdict", "checks": [{"name", "status",
        "cause"}], "table"}); 0 when the part is absent or missing.  A check named twice counts
        once (its first row)."""
        return sum(m for _, m, _ in self.part_breakdown(part, result_part))

    def counted_advice(self, part: str, result_part: Optional[dict]) -> Tuple[str, ...]:
        """The checks of a part whose advice costs marks here (advice worth less than the check's
        marks): for the student's marks that advice is a failure, and its cause is said as one."""
        checks = self.parts.get(part, {})
        out, seen = [], set()
        for check in (result_part or {}).get("checks") or ():
            name = check.get("name") if isinstance(check, dict) else None
            if name in seen:
                continue                                   # a check named twice counts once (its first row)
            seen.add(name)
            cm = checks.get(name)
            if cm is not None and str(check.get("status", "")).lower() == "advice" and cm.advice < 1 and cm.marks > 0:
                out.append(name)
        return tuple(out)

    def part_breakdown(self, part: str, result_part: Optional[dict]) -> List[Tuple[str, float, float]]:
        """[(entry, marks earned, marks)] of one part, in rubric order: each check's, and the
        table's groups as "DH table: frames", "DH table: joints", "DH table: links".  With
        ``rodrigues: also_classical``, a q4_rodrigues check whose cause is the classical
        Rodrigues parameters earns its marks, and so does "half turns" when another check has
        that cause (tan(theta/2) is infinite at a half turn: no classical answer exists)."""
        present = bool(result_part) and result_part.get("verdict") != "missing"
        seen: Dict[str, Tuple[str, str]] = {}
        for check in (result_part.get("checks") or ()) if present else ():
            if isinstance(check, dict) and check.get("name") not in seen:
                seen[check.get("name")] = (str(check.get("status", "")).lower(), str(check.get("cause") or ""))
        classical = part == "q4_rodrigues" and self.rodrigues == "also_classical" and \
            any(GIBBS in cause.split("; or ") for _, cause in seen.values())
        out = []
        for name, cm in self.parts.get(part, {}).items():
            status, cause = seen.get(name, ("", ""))
            if classical and status == "fail" and (GIBBS in cause.split("; or ") or name == "half turns"):
                status = "pass"
            out.append((name, cm.earned(status) if present else 0.0, cm.marks))
        table = self.tables.get(part)
        if table is not None:
            got = table.earned(seen.get(table.check, ("", ""))[0], feedback.part_table(result_part)) \
                if present else {}
            links = sum(m for _, m in table.links)
            for group, marks in (("frames", table.frames), ("joints", table.joints), ("links", links)):
                if marks:
                    out.append(("DH table: " + group, got.get(group, 0.0), marks))
        return out

    @property
    def layout_digest(self) -> str:
        """A digest of what decides what is built and run (the nodes): a grade depends on it."""
        data = [[n.part, n.package, n.file, list(n.build), n.rotmat] for n in self.nodes]
        return hashlib.sha256(json.dumps(data).encode()).hexdigest()[:16]


def _where(source: str, key: str) -> str:
    return "%s: %s" % (source, key) if source else key


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ValueError("%s: expected a number of marks >= 0, got %r" % (where, value))
    return float(value)


def _check_marks(value, where: str) -> CheckMarks:
    if isinstance(value, dict):
        extra = set(value) - {"marks", "advice"}
        if extra or "marks" not in value:
            raise ValueError("%s: expected a number or {marks: N, advice: F}, got the keys %s"
                             % (where, ", ".join(sorted(map(str, value)))))
        advice = value.get("advice", 1.0)
        if isinstance(advice, bool) or not isinstance(advice, (int, float)) or not 0 <= advice <= 1:
            raise ValueError("%s.advice: expected a fraction from 0 to 1, got %r" % (where, advice))
        return CheckMarks(_number(value["marks"], where + ".marks"), float(advice))
    return CheckMarks(_number(value, where))


def _table_marks(part: str, value, where: str) -> TableMarks:
    if part not in TABLE_CHECKS:
        raise ValueError("%s: only the Q5 parts (q5b, q5d) have a DH table" % where)
    if not isinstance(value, dict) or not value:
        raise ValueError("%s: expected {check: ..., frames: N, joints: N, links: N or {a: N, alpha: N, d: N, "
                         "theta: N}}, got %r" % (where, value))
    extra = set(value) - set(_TABLE_KEYS)
    if extra:
        raise ValueError("%s: unknown key %s (%s)"
                         % (where, ", ".join(sorted(map(str, extra))), ", ".join(_TABLE_KEYS)))
    check = value.get("check", TABLE_CHECKS[part])
    levels = [c for c in KNOWN_CHECKS[part] if c.endswith(("(a)", "(b)"))]
    if check not in levels:
        raise ValueError("%s.check: expected a level check of the checker's %s part (%s), got %r"
                         % (where, part, " or ".join(levels), check))
    links_in = value.get("links", 0)
    if isinstance(links_in, dict):
        bad = set(links_in) - set(feedback.LINK_PARAMS)
        if bad or not links_in:
            raise ValueError("%s.links: expected marks of the parameters %s, got the keys %s"
                             % (where, ", ".join(feedback.LINK_PARAMS),
                                ", ".join(sorted(map(str, links_in))) or "none"))
        links = tuple((p, _number(links_in[p], "%s.links.%s" % (where, p))) for p in feedback.LINK_PARAMS
                      if p in links_in)
    else:
        each = _number(links_in, where + ".links") / len(feedback.LINK_PARAMS)
        links = tuple((p, each) for p in feedback.LINK_PARAMS) if each else ()
    return TableMarks(check, _number(value.get("frames", 0), where + ".frames"),
                      _number(value.get("joints", 0), where + ".joints"), links)


def _node(part: str, value, where: str) -> NodeSpec:
    if not isinstance(value, dict):
        raise ValueError("%s: expected {package: ..., file: ..., build: [...]}, got %r" % (where, value))
    extra = set(value) - {"package", "file", "build", "rotmat"}
    if extra:
        raise ValueError("%s: unknown key %s (package, file, build, rotmat)" % (where, ", ".join(sorted(map(str, extra)))))
    package = value.get("package")
    if not isinstance(package, str) or not _PKG.match(package):
        raise ValueError("%s.package: expected a ROS package name, got %r" % (where, package))
    file = value.get("file")
    if not isinstance(file, str) or not _FILE.match(file) or file.endswith(".py"):
        raise ValueError("%s.file: expected a program name without .py (like cw1q4_node), got %r" % (where, file))
    build = value.get("build", [package])
    if not isinstance(build, list) or not build or not all(isinstance(b, str) and _PKG.match(b) for b in build):
        raise ValueError("%s.build: expected a list of ROS package names, got %r" % (where, build))
    if package not in build:
        raise ValueError("%s.build: must name the node's own package %s" % (where, package))
    rotmat = value.get("rotmat", False)
    if not isinstance(rotmat, bool):
        raise ValueError("%s.rotmat: expected true or false, got %r" % (where, rotmat))
    if rotmat and part != "q4":
        raise ValueError("%s.rotmat: only the q4 node answers rotmat2quat" % where)
    return NodeSpec(part, package, file, tuple(build), rotmat)


def parse_rubric(data, source: str = "", text: str = "") -> Rubric:
    """A :class:`Rubric` from the loaded YAML (a dict); ValueError naming what is wrong."""
    if not isinstance(data, dict):
        raise ValueError("%s: a rubric is a mapping with schema, nodes and parts" % (source or "rubric"))
    if data.get("schema") != 1:
        raise ValueError("%s: schema must be 1, got %r" % (source or "rubric", data.get("schema")))
    extra = set(data) - {"schema", "name", "nodes", "parts", "rodrigues"}
    if extra:
        raise ValueError("%s: unknown key %s (schema, name, nodes, parts, rodrigues)"
                         % (source or "rubric", ", ".join(sorted(map(str, extra)))))
    nodes_in = data.get("nodes")
    if not isinstance(nodes_in, dict) or not nodes_in:
        raise ValueError(_where(source, "nodes") + ": expected a mapping of q4, q5b, q5d to their nodes")
    nodes = []
    for part, value in nodes_in.items():
        if part not in NODE_PARTS:
            raise ValueError(_where(source, "nodes.%s" % part) + ": unknown part (q4, q5b, q5d)")
        nodes.append(_node(part, value, _where(source, "nodes.%s" % part)))
    parts_in = data.get("parts")
    if not isinstance(parts_in, dict) or not parts_in:
        raise ValueError(_where(source, "parts") + ": expected a mapping of parts to the marks of their checks")
    graded = [p for n in nodes for p in n.parts]
    parts: Dict[str, Dict[str, CheckMarks]] = {}
    tables: Dict[str, TableMarks] = {}
    warnings = []
    for part, checks in parts_in.items():
        where = _where(source, "parts.%s" % part)
        if part not in _ALL_PARTS:
            raise ValueError("%s: unknown part (%s)" % (where, ", ".join(_ALL_PARTS)))
        if part not in graded:
            raise ValueError("%s: no node answers this part (nodes has no %s)"
                             % (where, "q4 with rotmat: true" if part == "q4_rotmat" else part.split("_")[0]))
        if not isinstance(checks, dict) or not checks:
            raise ValueError("%s: expected a mapping of check names to marks" % where)
        parts[part] = {}
        for name, value in checks.items():
            if name == "table":
                tables[part] = _table_marks(part, value, "%s.table" % where)
                continue
            parts[part][str(name)] = _check_marks(value, "%s.%s" % (where, name))
            if str(name) not in KNOWN_CHECKS[part]:
                warnings.append("%s.%s: not a check name of the checker's %s part (it earns nothing "
                                "unless the checker reports it)" % (where, name, part))
    for part, table in tables.items():
        if table.check in parts[part]:
            warnings.append("%s: the check of the table earns marks of its own too (parts.%s.%s)"
                            % (_where(source, "parts.%s.table" % part), part, table.check))
    for part in graded:
        parts.setdefault(part, {})
        if not parts[part] and part not in tables:
            warnings.append("%s: the part has no marks" % _where(source, "parts.%s" % part))
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ValueError(_where(source, "name") + ": expected text, got %r" % (name,))
    rodrigues = data.get("rodrigues", RODRIGUES[0])
    if rodrigues not in RODRIGUES:
        raise ValueError(_where(source, "rodrigues") + ": expected %s, got %r" % (" or ".join(RODRIGUES), rodrigues))
    return Rubric(tuple(nodes), parts, name, source, text, warnings, tables, rodrigues)


def load_rubric(path: Optional[str] = None) -> Rubric:
    """The rubric of a YAML file (the package's default without a path)."""
    path = path or DEFAULT_RUBRIC
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise ValueError("cannot read the rubric %s: %s" % (path, exc.strerror or exc)) from None
    return parse_text(text, path)


def parse_text(text: str, source: str = "") -> Rubric:
    """The rubric of YAML text."""
    import yaml
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError("%s: not valid YAML (%s)" % (source or "rubric", " ".join(str(exc).split()))) from None
    return parse_rubric(data, source, text)
