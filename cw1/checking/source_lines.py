"""The line of a student's source that holds a wrong DH value (no ROS; the code is parsed, never run).

A Q5 table difference (:class:`cw1.checking.diagnose.Difference`: row, parameter, the student's
value) is looked for in the part's node file and the files it imports from its own package
(:func:`read_sources`: ``import foo`` / ``from foo import bar`` found beside the node, in the
package's ``src/`` or ``scripts/``, or as a Python package there; of an imported module only
the definitions the node uses, and what they use in turn), parsed with :mod:`ast`.

**Where a value may stand** (a *DH-like place*):

* an element of a list or tuple of five numbers (six: a table with a base row before the five,
  whose row i is element i) at the index of the difference's row (row 1 = index 0), the list
  named (an assignment, a dict key, a keyword; through ``np.array(...)``) for the difference's
  parameter or not named for any (``'d': [0.075, 0.0, 0.0, 0.0, 0.218]``, ``d = (...)``);
* a scalar assigned to, or a dict key, named for the parameter and the row (``d1 = 0.075``,
  ``'a_2': 0.155``);
* a keyword argument named for the parameter (``standard_dh(a=0.0, alpha=..., d=0.075, ...)``).

A name counts for a parameter when one of its words is it (``a``, ``alpha``, ``d``, ``theta``;
``offset`` for theta; plural ``s`` too).  A number may be written as any constant expression:
``0.075``, ``75 / 1000``, ``7.5e-2``, ``np.pi / 2``, ``math.pi/2``, ``-pi/2``, ``radians(90)``,
or a name assigned once in its file (at module or function level) to one; a place whose value
is a bare name is that name's assignment.  Lengths of a node read in millimetres are looked
for in millimetres (75 for 0.075 m).  Numbers equal within 1e-5 (m, mm or rad; angles modulo
2 pi) match.

**When a line is named** (:func:`locate`): exactly one line holds the value in a named place
(one named for the parameter), or, when none does, exactly one in an unnamed place.  A θ offset
found nowhere, and a joint's sense (param ``sign``), point at the line of the joint's angle
instead: an addition or subtraction of a θ-like term (a name with ``theta`` or ``offset``) and a
reading-like one (``q``, a name with ``joint``, ``reading``, ``position`` or ``angle``) with the
reading's sign the student's (``theta[i] - q[i]`` for -1), when exactly one line has one.  A
value that is computed, or stands in several places, gets no line: nothing is guessed.

:func:`annotate` adds the line to the difference's words and to the cause sentence that names it
(``d1 = 0.075 m; the figure's is 0.147 m — cw1q5b_node.py line 37: `'d': [0.075, ...]```), the
same words in both, so that :func:`cw1.checking.feedback.part_causes` still finds each sentence
whole in the check's cause; :func:`strip_pointer` takes it off again.
"""
from __future__ import annotations

import ast
import math
import os
import re
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Set, Tuple

from .arm_frames import length_unit

__all__ = ["POINTER_SEP", "MAX_FILES", "MAX_TEXT", "SourceLine", "Sources", "read_sources", "package_root",
           "locate", "annotate", "point_table", "with_pointer", "strip_pointer"]

#: What comes between a cause's words and the line it points at.
POINTER_SEP = " — "
#: Most files read for one node (itself and the modules it imports).
MAX_FILES = 12
#: Longest line text shown (longer ones are shortened around the value, with "…").
MAX_TEXT = 80
_MAX_BYTES = 1 << 20
_VALUE_TOL = 1e-5
_PARAMS = ("a", "alpha", "d", "theta")
_POINTER = re.compile(r" — [^`]+ line \d+: `[^`]*`")
_SCALAR = re.compile(r"^(a|alpha|d|theta)_?([1-5])$")
_JOINT_LIKE = re.compile(r"(^|_)(q|qs|qi|q\d+)(_|$)|joint|reading|position|angle")
_THETA_LIKE = re.compile(r"theta|offset")
#: How the diagnosis words the causes of signs (cw1.checking.diagnose): each kind once.
_SIGN_CAUSES = ("every joint turns the other way", "polarity: the frames follow")
_INDEX = getattr(ast, "Index", None)          # Python 3.8 wraps a subscript's slice in ast.Index


@dataclass(frozen=True)
class SourceLine:
    """A line of a source file: its path, number (1-based) and text (stripped, shortened)."""

    path: str
    line: int
    text: str

    def words(self) -> str:
        """'cw1q5b_node.py line 37: `'d': [0.075, 0.0, 0.0, 0.0, 0.058]`'."""
        return "%s line %d: `%s`" % (os.path.basename(self.path), self.line, self.text)


def with_pointer(words: str, line: SourceLine) -> str:
    """A cause's words with the line it points at."""
    return "%s%s%s" % (words, POINTER_SEP, line.words())


def strip_pointer(text: str) -> str:
    """The words without the line they point at (:func:`with_pointer` undone)."""
    return _POINTER.sub("", text)


# --------------------------------------------------------------------------------------------
# constant expressions, evaluated without running anything
# --------------------------------------------------------------------------------------------
_CONSTANTS = {"pi": math.pi, "tau": 2.0 * math.pi}
_MODULES = ("np", "numpy", "math")
_DEGREES = ("radians", "deg2rad")


def _slice(node):
    s = node.slice
    return s.value if _INDEX is not None and isinstance(s, _INDEX) else s


def _string(node) -> Optional[str]:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


class _Evaluator:
    """Constant arithmetic of one file: numbers, + - * / ** and unary signs, pi of numpy/math,
    radians(x), float(x), and names assigned exactly once to such an expression."""

    def __init__(self, tree):
        counts: Dict[str, int] = {}
        self.assigned: Dict[str, ast.AST] = {}
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, (ast.AnnAssign, ast.AugAssign)):
                targets = [node.target]
            elif isinstance(node, (ast.For, ast.comprehension)):
                targets = [node.target]
            elif isinstance(node, (ast.With,)):
                targets = [i.optional_vars for i in node.items if i.optional_vars is not None]
            elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                counts[node.name] = counts.get(node.name, 0) + 2
            elif isinstance(node, ast.arg):
                counts[node.arg] = counts.get(node.arg, 0) + 2
            for t in targets:
                for n in ast.walk(t):
                    if isinstance(n, ast.Name):
                        counts[n.id] = counts.get(n.id, 0) + (1 if t is n else 2)
                        if t is n and isinstance(node, ast.Assign) and len(node.targets) == 1:
                            self.assigned[n.id] = node
        self.assigned = {k: v for k, v in self.assigned.items() if counts.get(k) == 1}
        self.counts = counts

    def constant_line(self, node) -> Optional[int]:
        """The line of the assignment of a bare name assigned once to a constant, else None."""
        if isinstance(node, ast.Name) and node.id in self.assigned and self.value(node) is not None:
            return self.assigned[node.id].lineno
        return None

    def value(self, node, depth: int = 0) -> Optional[float]:
        if depth > 20:
            return None
        try:
            v = self._value(node, depth)
        except (ArithmeticError, ValueError, TypeError):
            return None
        return v if v is not None and math.isfinite(v) else None

    def _value(self, node, depth):
        if isinstance(node, ast.Constant):
            v = node.value
            return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = self.value(node.operand, depth + 1)
            return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
        if isinstance(node, ast.BinOp):
            a, b = self.value(node.left, depth + 1), self.value(node.right, depth + 1)
            if a is None or b is None:
                return None
            if isinstance(node.op, ast.Add):
                return a + b
            if isinstance(node.op, ast.Sub):
                return a - b
            if isinstance(node.op, ast.Mult):
                return a * b
            if isinstance(node.op, ast.Div):
                return a / b
            if isinstance(node.op, ast.Pow) and abs(b) <= 16 and abs(a) <= 1e6:
                return a ** b
            return None
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in _MODULES:
            return _CONSTANTS.get(node.attr)
        if isinstance(node, ast.Name):
            if node.id in self.assigned:
                return self.value(self.assigned[node.id].value, depth + 1)
            return _CONSTANTS.get(node.id) if node.id not in self.counts else None
        if isinstance(node, ast.Call) and len(node.args) == 1 and not node.keywords:
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
            v = self.value(node.args[0], depth + 1)
            if v is None:
                return None
            if name in _DEGREES:
                return math.radians(v)
            if name in ("float", "float64"):
                return v
        return None


# --------------------------------------------------------------------------------------------
# the files of a node
# --------------------------------------------------------------------------------------------
def package_root(path: str) -> str:
    """The folder of the ROS package a file belongs to (the nearest one above it holding
    package.xml, at most 6 levels up), else the file's own folder."""
    here = os.path.dirname(os.path.abspath(path))
    d = here
    for _ in range(6):
        if os.path.isfile(os.path.join(d, "package.xml")):
            return d
        up = os.path.dirname(d)
        if up == d:
            break
        d = up
    return here


def _parse(path: str):
    try:
        with open(path, "rb") as fh:
            data = fh.read(_MAX_BYTES + 1)
    except OSError:
        return None, []
    if len(data) > _MAX_BYTES:
        return None, []
    text = data.decode("utf-8", "replace")
    try:
        return ast.parse(text, filename=path), text.splitlines()
    except (SyntaxError, ValueError):      # a Python 2 leftover, a NUL byte
        return None, []


def _top_names(stmt) -> List[str]:
    if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return [stmt.name]
    if isinstance(stmt, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
        targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
        return [n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)]
    return []


def _loaded(nodes) -> Set[str]:
    return {n.id for s in nodes for n in ast.walk(s) if isinstance(n, ast.Name)}


def _attributes_of(nodes, alias: str) -> Set[str]:
    return {n.attr for s in nodes for n in ast.walk(s)
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == alias}


class _File:
    """One parsed file and the part of it that counts: every statement (the node file, a module
    imported whole), or the definitions of the names imported from it and what they use."""

    def __init__(self, path, tree, lines, names: Optional[Set[str]]):
        self.path, self.tree, self.lines = path, tree, lines
        self.evaluator = _Evaluator(tree)
        self.whole = names is None
        body = list(tree.body)
        if names is None:
            self.included = body
        else:
            top: Dict[str, List[ast.AST]] = {}
            for stmt in body:
                for n in _top_names(stmt):
                    top.setdefault(n, []).append(stmt)
            todo, seen, included = list(names), set(), []
            while todo:
                n = todo.pop()
                if n in seen:
                    continue
                seen.add(n)
                for stmt in top.get(n, ()):
                    if all(stmt is not s for s in included):
                        included.append(stmt)
                        todo += list(_loaded([stmt]))
            self.included = [s for s in body if any(s is i for i in included)]
        self.parents: Dict[int, ast.AST] = {}
        for stmt in self.included:
            for node in ast.walk(stmt):
                for child in ast.iter_child_nodes(node):
                    self.parents[id(child)] = node

    def imports(self) -> List[Tuple[str, Optional[Set[str]]]]:
        """(module, the names taken from it, None for all) of its imports: every import of a file
        counted whole, else those the counted code uses."""
        used = _loaded(self.included)
        out = []
        for node in ast.walk(self.tree):
            if isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [a.name for a in node.names]
                if "*" in names:
                    out.append((node.module, None))
                    continue
                wanted = {a.name for a in node.names if self.whole or (a.asname or a.name) in used}
                if wanted:
                    out.append((node.module, wanted))
            elif isinstance(node, ast.Import):
                for a in node.names:
                    alias = a.asname or a.name.split(".")[0]
                    if alias not in used and not self.whole:
                        continue
                    attrs = _attributes_of(self.included, alias) if a.asname or "." not in a.name else set()
                    out.append((a.name, attrs or None))
        return out

    def text(self, line: int, col: int = 0) -> str:
        raw = self.lines[line - 1] if 0 < line <= len(self.lines) else ""
        text = raw.strip().replace("`", "'")
        if len(text) <= MAX_TEXT:
            return text
        col = max(0, col - (len(raw) - len(raw.lstrip())))
        start = max(0, min(col - 30, len(text) - (MAX_TEXT - 2)))
        out = text[start:start + MAX_TEXT - 2]
        return ("…" if start else "") + out + ("…" if start + MAX_TEXT - 2 < len(text) else "")


def _module_paths(module: str, node_dir: str, root: str) -> List[str]:
    parts = module.split(".")
    out = []
    for base in (node_dir, os.path.join(root, "src"), os.path.join(root, "scripts"), root):
        stem = os.path.join(base, *parts)
        out += [stem + ".py", os.path.join(stem, "__init__.py")]
    return out


def _inside(path: str, root: str) -> bool:
    path, root = os.path.realpath(path), os.path.realpath(root)
    return path == root or path.startswith(root.rstrip(os.sep) + os.sep)


@dataclass
class _Slot:
    param: Optional[str]            # the parameter its place is named for, None: unnamed
    rows: Optional[Tuple[int, ...]]  # the rows it may be, None: any
    value: float
    file: "_File"
    line: int
    col: int


class Sources:
    """The parsed files of one node (:func:`read_sources`): ``files``, the paths read, the node
    file first; the DH-like places and the joint-angle lines found in them."""

    def __init__(self, files: Sequence[_File]):
        self._files = list(files)
        self.files = [f.path for f in self._files]
        self._slots: Optional[List[_Slot]] = None
        self._angles: Optional[List[Tuple[_File, int, int, int]]] = None

    # --- the places of values ----------------------------------------------------------------
    def slots(self) -> List[_Slot]:
        if self._slots is None:
            self._slots = [s for f in self._files for s in _file_slots(f)]
        return self._slots

    def value_lines(self, param: str, row: int, value: float) -> List[SourceLine]:
        """The lines that hold ``value`` for (param, row) in a DH-like place (module doc): those
        of the places named for the parameter, or, when none holds it, those of the unnamed."""
        if param not in _PARAMS:
            raise ValueError("param: expected one of %s, got %r" % (", ".join(_PARAMS), param))
        fits = [s for s in self.slots() if (s.rows is None or row in s.rows) and _same(param, s.value, value)]
        named = [s for s in fits if s.param == param]
        unnamed = [s for s in fits if s.param is None]
        return _unique_lines(named or unnamed)

    # --- the lines of the joints' angles --------------------------------------------------------
    def angle_lines(self, sign: Optional[int] = None) -> List[SourceLine]:
        """The lines that add a reading to a θ-like term (sign +1), subtract it (-1), or either
        (None)."""
        if self._angles is None:
            self._angles = [a for f in self._files for a in _angle_terms(f)]
        return _unique_lines([(f, line, col) for f, line, col, s in self._angles if sign is None or s == sign])


def _same(param: str, a: float, b: float) -> bool:
    if param in ("alpha", "theta"):
        d = (a - b + math.pi) % (2.0 * math.pi) - math.pi
        return abs(d) <= _VALUE_TOL
    return abs(a - b) <= _VALUE_TOL


def _unique_lines(found) -> List[SourceLine]:
    out: Dict[Tuple[str, int], SourceLine] = {}
    for item in found:
        f, line, col = (item.file, item.line, item.col) if isinstance(item, _Slot) else item
        key = (f.path, line)
        if key not in out:
            out[key] = SourceLine(f.path, line, f.text(line, col))
    return list(out.values())


def _param_of(name: Optional[str]) -> Optional[str]:
    if not name:
        return None
    words = set(re.findall(r"[a-z]+", name.lower()))
    for param, forms in (("alpha", ("alpha", "alphas")), ("theta", ("theta", "thetas", "offset", "offsets")),
                         ("d", ("d", "ds")), ("a", ("a", "as"))):
        if words & set(forms):
            return param
    return None


def _target_name(t) -> Optional[str]:
    if isinstance(t, ast.Name):
        return t.id
    if isinstance(t, ast.Attribute):
        return t.attr
    if isinstance(t, ast.Subscript):
        return _string(_slice(t)) or _target_name(t.value)
    return None


def _container_name(f: _File, node) -> Optional[str]:
    """The name of the place a list stands in: its assignment's target, its dict key, its
    keyword (through a call such as np.array(...)); None when unnamed."""
    child, parent = node, f.parents.get(id(node))
    while isinstance(parent, ast.Call) and any(child is a for a in parent.args):
        child, parent = parent, f.parents.get(id(parent))
    if isinstance(parent, ast.Dict):
        for k, v in zip(parent.keys, parent.values):
            if v is child and k is not None:
                return _string(k) or _target_name(k)
        return None
    if isinstance(parent, ast.Assign) and parent.value is child and len(parent.targets) == 1:
        return _target_name(parent.targets[0])
    if isinstance(parent, ast.AnnAssign) and parent.value is child:
        return _target_name(parent.target)
    if isinstance(parent, ast.keyword):
        return parent.arg
    return None


def _file_slots(f: _File) -> List[_Slot]:
    ev = f.evaluator
    out = []
    for stmt in f.included:
        for node in ast.walk(stmt):
            if isinstance(node, (ast.List, ast.Tuple)) and len(node.elts) in (5, 6):
                values = [ev.value(e) for e in node.elts]
                if any(v is None for v in values):
                    continue
                param = _param_of(_container_name(f, node))
                six = len(node.elts) == 6
                for k, (e, v) in enumerate(zip(node.elts, values)):
                    if six and k == 0:
                        continue                # the base row: a part of frame 1
                    line = ev.constant_line(e) or e.lineno
                    out.append(_Slot(param, (k if six else k + 1,), v, f, line, e.col_offset))
            elif isinstance(node, (ast.Assign, ast.AnnAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                if len(targets) != 1 or node.value is None:
                    continue
                m = _SCALAR.match((_target_name(targets[0]) or "").lower())
                v = ev.value(node.value)
                if m and v is not None:
                    out.append(_Slot(m.group(1), (int(m.group(2)),), v, f, node.lineno, node.value.col_offset))
            elif isinstance(node, ast.Dict):
                for k, vnode in zip(node.keys, node.values):
                    m = _SCALAR.match((_string(k) or "").lower()) if k is not None else None
                    v = ev.value(vnode) if m else None
                    if m and v is not None:
                        out.append(_Slot(m.group(1), (int(m.group(2)),), v, f, vnode.lineno, vnode.col_offset))
            elif isinstance(node, ast.keyword) and node.arg in _PARAMS:
                v = ev.value(node.value)
                if v is not None:
                    line = ev.constant_line(node.value) or node.value.lineno
                    out.append(_Slot(node.arg, None, v, f, line, node.value.col_offset))
    return out


def _name_of(node) -> Optional[str]:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Subscript):
        return _string(_slice(node)) or _name_of(node.value)
    if isinstance(node, ast.Call) and len(node.args) == 1:
        return _name_of(node.args[0])
    return None


def _term(node, ev: _Evaluator) -> Tuple[Optional[str], int]:
    """('joint' | 'theta' | None, its sign) of one side of an addition."""
    sign = 1
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        sign = -sign if isinstance(node.op, ast.USub) else sign
        node = node.operand
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
        for one, other in ((node.left, node.right), (node.right, node.left)):
            v = ev.value(one)
            if v in (1.0, -1.0):
                kind, s = _term(other, ev)
                return kind, sign * s * int(v)
        return None, sign
    name = (_name_of(node) or "").lower()
    if not name:
        return None, sign
    if _JOINT_LIKE.search(name):
        return "joint", sign
    if _THETA_LIKE.search(name):
        return "theta", sign
    return None, sign


def _angle_terms(f: _File) -> List[Tuple[_File, int, int, int]]:
    """(file, line, column, the reading's sign) of every θ ± reading in the counted code."""
    out = []
    for stmt in f.included:
        for node in ast.walk(stmt):
            if not (isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub))):
                continue
            (kl, sl), (kr, sr) = _term(node.left, f.evaluator), _term(node.right, f.evaluator)
            if isinstance(node.op, ast.Sub):
                sr = -sr
            if {kl, kr} == {"joint", "theta"}:
                out.append((f, node.lineno, node.col_offset, sl if kl == "joint" else sr))
    return out


def read_sources(path: str, limit: int = MAX_FILES) -> Sources:
    """The node file ``path`` and the files it imports from its package (:func:`package_root`),
    transitively, at most ``limit`` files (module doc).  A file that cannot be read or parsed
    (a Python 2 leftover) is left out; so is everything outside the package's folder."""
    root = package_root(path)
    todo: List[Tuple[str, Optional[Set[str]]]] = [(os.path.abspath(path), None)]
    wanted: Dict[str, Optional[Set[str]]] = {}
    order: List[str] = []
    files: Dict[str, _File] = {}
    while todo and len(order) < limit:
        p, names = todo.pop(0)
        key = os.path.realpath(p)
        if key in wanted:
            old = wanted[key]
            if old is None or (names is not None and names <= old):
                continue
            names = None if names is None else old | names
        wanted[key] = names
        tree, lines = _parse(p)
        if tree is None:
            continue
        if key not in order:
            order.append(key)
        f = files[key] = _File(p, tree, lines, names)
        for module, taken in f.imports():
            for cand in _module_paths(module, os.path.dirname(p), root):
                if os.path.isfile(cand) and _inside(cand, root):
                    todo.append((cand, taken))
                    break
    return Sources([files[k] for k in order])


# --------------------------------------------------------------------------------------------
# the table's differences
# --------------------------------------------------------------------------------------------
def _number(v) -> Optional[float]:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def locate(sources: Sources, table: Dict) -> List[Optional[SourceLine]]:
    """The line of each difference of a table (its JSON, :func:`cw1.checking.diagnose.table_json`),
    in order, None where none is named (module doc): a, alpha, d, theta by their value (lengths
    in the node's unit), theta and sign also by the line of the joint's angle."""
    diffs = table.get("differences") if isinstance(table, dict) else None
    out: List[Optional[SourceLine]] = []
    unit = length_unit(table)
    for d in diffs if isinstance(diffs, list) else ():
        found: List[SourceLine] = []
        param = d.get("param") if isinstance(d, dict) else None
        row = d.get("row") if isinstance(d, dict) else None
        value = _number(d.get("student")) if isinstance(d, dict) else None
        if param in _PARAMS and isinstance(row, int) and value is not None:
            found = sources.value_lines(param, row, value / unit if param in ("a", "d") else value)
            if not found and param == "theta":
                found = sources.angle_lines()
        elif param == "sign" and value in (1.0, -1.0):
            found = sources.angle_lines(int(value))
        out.append(found[0] if len(found) == 1 else None)
    return out


def annotate(table: Dict, pointers: Sequence[Optional[SourceLine]]) -> Dict:
    """A copy of a table's JSON with each pointed-at difference's words, and the cause sentence
    that names it, followed by its line (:func:`with_pointer`): a parameter's sentence is its
    difference's words; the sentence of the signs ("every joint turns the other way …",
    "polarity: …") gets the line when every sign difference points at the same one."""
    out = dict(table)
    diffs = [dict(d) if isinstance(d, dict) else d for d in table.get("differences") or ()]
    causes = list(table.get("causes") or ())
    renamed = {}
    signs = []
    for d, p in zip(diffs, list(pointers) + [None] * (len(diffs) - len(pointers))):
        if not isinstance(d, dict):
            continue
        if d.get("param") == "sign":
            signs.append(p)
        if p is None or not isinstance(d.get("words"), str):
            continue
        old = d["words"]
        d["words"] = with_pointer(old, p)
        if d.get("param") in _PARAMS:
            renamed[old] = d["words"]
    one = signs[0] if signs and all(s is not None and s == signs[0] for s in signs) else None
    for k, c in enumerate(causes):
        if not isinstance(c, str):
            continue
        if c in renamed:
            causes[k] = renamed[c]
        elif one is not None and c.startswith(_SIGN_CAUSES):
            causes[k] = with_pointer(c, one)
    out["differences"] = diffs
    out["causes"] = causes
    return out


def point_table(path: Optional[str], table: Optional[Dict]) -> Optional[Dict]:
    """The table with the source lines of its differences (:func:`locate`, :func:`annotate`)
    found in the node file ``path`` and its imports; the table itself when there is no file, no
    difference or no line."""
    if not path or not isinstance(table, dict) or not table.get("differences") or not os.path.isfile(path):
        return table
    pointers = locate(read_sources(path), table)
    return annotate(table, pointers) if any(p is not None for p in pointers) else table
