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
      q5b: {5b model (b): {marks: 3, advice: 0}, ...}

:func:`load_rubric` reads and validates one (``ValueError`` naming the key that is wrong);
:meth:`Rubric.part_marks` turns a part of the checker's result into marks.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

__all__ = ["NODE_PARTS", "KNOWN_CHECKS", "NodeSpec", "CheckMarks", "Rubric", "parse_rubric", "load_rubric",
           "DEFAULT_RUBRIC", "format_marks", "parse_text"]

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


@dataclass
class Rubric:
    """A validated rubric: its nodes (in order), the marks of each part's checks, and its name."""

    nodes: Tuple[NodeSpec, ...]
    parts: Dict[str, Dict[str, CheckMarks]]
    name: str = ""
    source: str = ""
    text: str = ""
    warnings: List[str] = field(default_factory=list)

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
        return sum(c.marks for c in self.parts.get(part, {}).values())

    @property
    def total(self) -> float:
        return sum(self.part_total(p) for p in self.part_keys)

    def part_marks(self, part: str, result_part: Optional[dict]) -> float:
        """Marks of one part from its --json entry ({"verdict", "checks": [{"name", "status"}]});
        0 when the part is absent or missing.  A check named twice counts once (its first row)."""
        if not result_part or result_part.get("verdict") == "missing":
            return 0.0
        marks = self.parts.get(part, {})
        seen = {}
        for check in result_part.get("checks") or ():
            if isinstance(check, dict) and check.get("name") not in seen:
                seen[check.get("name")] = str(check.get("status", "")).lower()
        return sum(cm.earned(seen.get(name, "")) for name, cm in marks.items())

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
    extra = set(data) - {"schema", "name", "nodes", "parts"}
    if extra:
        raise ValueError("%s: unknown key %s (schema, name, nodes, parts)"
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
            parts[part][str(name)] = _check_marks(value, "%s.%s" % (where, name))
            if str(name) not in KNOWN_CHECKS[part]:
                warnings.append("%s.%s: not a check name of the checker's %s part (it earns nothing "
                                "unless the checker reports it)" % (where, name, part))
    for part in graded:
        parts.setdefault(part, {})
        if not parts[part]:
            warnings.append("%s: the part has no marks" % _where(source, "parts.%s" % part))
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ValueError(_where(source, "name") + ": expected text, got %r" % (name,))
    return Rubric(tuple(nodes), parts, name, source, text, warnings)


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
