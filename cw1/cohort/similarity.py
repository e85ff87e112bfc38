"""Similar submissions: the code of every pair compared, the course template left out (no ROS).

The comparison is copydetect's (PyPI ``copydetect``, the winnowing of MOSS):

1. **Tokens.** Each code file is tokenised by copydetect's filter (Pygments' lexer of its
   language, by its suffix): every name becomes ``V``, ``F`` or ``O``, every string ``S``, and
   comments and white space are dropped, so renaming and reformatting change nothing.
2. **Fingerprints.** Every k-gram (``k`` = :attr:`Settings.k` characters of the filtered text)
   is a fingerprint (copydetect's default window of 1: every k-gram is kept, so no choice
   depends on Python's per-process string hash and a run gives the same figures as the next).
3. **Boilerplate.** The cohort's common code: every fingerprint found in more than
   :attr:`Settings.majority` of the submissions and in at least :attr:`Settings.majority_min`
   of them (what most students write the same way, a right DH table among it, is no sign of
   copying; with fewer than 4 submissions nothing is common).  With the course template
   (``--template``), also every fingerprint of the template's code.  Boilerplate is removed
   from every submission before anything is compared.
4. **Pairs.** A submission's fingerprints are the union over its files.  For a pair (A, B):
   ``shared`` = the fingerprints in both; ``share_a`` = shared / A's fingerprints (the part of
   A's own code, template left out, also found in B), ``share_b`` likewise; the pair's score is
   the larger share.  A pair is *flagged* when its score is at least :attr:`Settings.flag_share`
   and it shares at least :attr:`Settings.min_shared` fingerprints (a few lines of common code,
   a standard formula, are not enough).
5. **Regions.** For the pairs shown side by side, copydetect's ``compare_files`` gives, file
   by file, the regions of each file found in the other submission; the template's regions are
   found the same way.

Cost: one tokenisation per submission (linear in its code), then n (n - 1) / 2 set
intersections, each linear in the smaller submission's fingerprints.  Similarity is something
to look at, never proof.
"""
from __future__ import annotations

import io
import logging
import time
from dataclasses import dataclass, field
from typing import Dict, FrozenSet, Iterable, List, Optional, Set, Tuple

import numpy as np

__all__ = ["Settings", "FileCode", "Submission", "Pair", "Comparison", "fingerprint_files",
           "template_fingerprints", "majority_fingerprints", "compare_cohort", "regions"]


@dataclass(frozen=True)
class Settings:
    """What the comparison uses.

    k: characters of filtered text per fingerprint (copydetect's noise threshold, 25);
    flag_share: the score (0..1) from which a pair is flagged; min_shared: the fingerprints a
    flagged pair shares at least; majority: without a template, a fingerprint in more than
    this fraction (0..1) of the submissions is boilerplate, when also in at least majority_min
    of them; min_listed, max_listed: the page lists every flagged pair, at least the
    min_listed highest pairs and at most max_listed pairs.
    """

    k: int = 25
    flag_share: float = 0.5
    min_shared: int = 100
    majority: float = 0.5
    majority_min: int = 3
    min_listed: int = 20
    max_listed: int = 300

    def __post_init__(self):
        if not (isinstance(self.k, int) and self.k >= 2):
            raise ValueError("Settings.k must be an integer of at least 2, got %r" % (self.k,))
        for name in ("flag_share", "majority"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError("Settings.%s must be in (0, 1], got %r" % (name, value))
        for name in ("min_shared", "majority_min", "min_listed", "max_listed"):
            if getattr(self, name) < 0:
                raise ValueError("Settings.%s must not be negative, got %r" % (name, getattr(self, name)))


@dataclass
class FileCode:
    """One code file of a submission: its name (``cw1q4/src/cw1q4_node.py``), its text and
    copydetect's fingerprint of it (``fp``; boilerplate removed by :func:`compare_cohort`)."""

    name: str
    text: str
    fp: object
    template_idx: List[int] = field(default_factory=list)


@dataclass
class Submission:
    """A submission's files and fingerprints (the union over its files, boilerplate removed)."""

    key: str
    files: List[FileCode]
    hashes: FrozenSet[int] = frozenset()


@dataclass(frozen=True)
class Pair:
    """Two submissions (a < b by key): the fingerprints they share and each one's share (0..1)."""

    a: str
    b: str
    shared: int
    share_a: float
    share_b: float
    flagged: bool

    @property
    def score(self) -> float:
        """The larger share (0..1)."""
        return max(self.share_a, self.share_b)


@dataclass
class Comparison:
    """The result of :func:`compare_cohort`: the submissions by key, every pair (highest score
    first), the boilerplate ("template": the template's and the cohort's common code, or
    "cohort": the common code alone), how many fingerprints it has in all and how many of them
    are the cohort's common code, the settings and the seconds of each step ("tokenise",
    "compare")."""

    submissions: Dict[str, Submission]
    pairs: List[Pair]
    boilerplate: str
    boilerplate_count: int
    common_count: int
    settings: Settings
    seconds: Dict[str, float]

    @property
    def flagged(self) -> List[Pair]:
        return [p for p in self.pairs if p.flagged]

    def listed(self) -> List[Pair]:
        """The pairs the page lists: every flagged one, at least min_listed, at most max_listed."""
        s = self.settings
        n = max(len(self.flagged), min(s.min_listed, len(self.pairs)))
        return [p for p in self.pairs[:min(n, s.max_listed)] if p.shared > 0]


def _language(name: str) -> Optional[str]:
    """None for a file whose suffix Pygments knows; "python" for a program without a suffix."""
    base = name.rsplit("/", 1)[-1]
    return None if "." in base else "python"


def fingerprint_files(files: Dict[str, str], k: int = 25) -> List[FileCode]:
    """copydetect's fingerprints of every file ({name: text}), in name order."""
    from copydetect import CodeFingerprint
    out = []
    logger = logging.getLogger()
    level = logger.level
    logger.setLevel(logging.ERROR)      # copydetect warns through the root logger about plain text
    try:
        for name in sorted(files):
            fp = CodeFingerprint(name, k, 1, filter=True, language=_language(name), fp=io.StringIO(files[name]))
            fp.hash_idx = {int(h): list(v) for h, v in fp.hash_idx.items()}
            fp.hashes = set(fp.hash_idx)
            out.append(FileCode(name, files[name], fp))
    finally:
        logger.setLevel(level)
    return out


def template_fingerprints(files: Dict[str, str], k: int = 25) -> Set[int]:
    """Every fingerprint of the course template's code ({name: text})."""
    out: Set[int] = set()
    for f in fingerprint_files(files, k):
        out |= f.fp.hashes
    return out


def majority_fingerprints(subs: Iterable[Submission], fraction: float, at_least: int) -> Set[int]:
    """The fingerprints found in more than ``fraction`` of the submissions and in at least
    ``at_least`` of them (each submission counted once)."""
    counts: Dict[int, int] = {}
    subs = list(subs)
    for s in subs:
        for h in s.hashes:
            counts[h] = counts.get(h, 0) + 1
    need = max(at_least, int(fraction * len(subs)) + 1)
    return {h for h, c in counts.items() if c >= need}


def _union(files: List[FileCode]) -> FrozenSet[int]:
    out: Set[int] = set()
    for f in files:
        out |= f.fp.hashes
    return frozenset(out)


def _remove(sub: Submission, boiler: Set[int]):
    for f in sub.files:
        gone = f.fp.hashes & boiler
        for h in gone:
            f.template_idx += f.fp.hash_idx.pop(h)
        f.fp.hashes -= gone
    sub.hashes = _union(sub.files)


def compare_cohort(files_by_key: Dict[str, Dict[str, str]], template: Optional[Dict[str, str]] = None,
                   settings: Settings = Settings()) -> Comparison:
    """Compare every pair of submissions ({key: {file name: text}}); template: the course
    template's code ({name: text}) or None (then the cohort's majority is the boilerplate)."""
    t0 = time.perf_counter()
    subs = {}
    for key in sorted(files_by_key):
        files = fingerprint_files(files_by_key[key], settings.k)
        subs[key] = Submission(key, files, _union(files))
    boiler = majority_fingerprints(subs.values(), settings.majority, settings.majority_min)
    common = len(boiler)
    how = "cohort"
    if template is not None:
        boiler |= template_fingerprints(template, settings.k)
        how = "template"
    for s in subs.values():
        _remove(s, boiler)
    t1 = time.perf_counter()
    keys = sorted(subs)
    pairs = []
    for i, a in enumerate(keys):
        ha = subs[a].hashes
        for b in keys[i + 1:]:
            hb = subs[b].hashes
            shared = len(ha & hb) if ha and hb else 0
            share_a = shared / len(ha) if ha else 0.0
            share_b = shared / len(hb) if hb else 0.0
            flagged = shared >= max(1, settings.min_shared) and max(share_a, share_b) >= settings.flag_share
            pairs.append(Pair(a, b, shared, share_a, share_b, flagged))
    pairs.sort(key=lambda p: (-p.score, -p.shared, p.a, p.b))
    t2 = time.perf_counter()
    return Comparison(subs, pairs, how, len(boiler), common, settings, {"tokenise": t1 - t0, "compare": t2 - t1})


def _raw_slices(fp, idx: List[int]) -> np.ndarray:
    """2 x N slices (start, end) in the original text of the k-grams at the filtered positions idx."""
    from copydetect.utils import get_copied_slices
    slices = get_copied_slices(np.array(idx, dtype=np.int64), fp.k).astype(np.int64)
    if slices.shape[1] and len(fp.offsets) > 0:
        slices = slices + fp.offsets[:, 1][np.clip(np.searchsorted(fp.offsets[:, 0], slices),
                                                   0, fp.offsets.shape[0] - 1)]
    return slices


def _spans(length: int, match: List[np.ndarray], template: np.ndarray) -> List[Tuple[int, int, str]]:
    """[(start, end, "match" | "template" | "")] covering a text of ``length`` characters."""
    label = np.zeros(length + 1, dtype=np.int8)
    for s, e in zip(*template) if template.shape[1] else ():
        label[max(0, s):max(0, min(e, length))] = 1
    for sl in match:
        for s, e in zip(*sl):
            label[max(0, s):max(0, min(e, length))] = 2
    label = label[:length]
    out = []
    if length == 0:
        return out
    cuts = np.flatnonzero(np.diff(label)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [length]])
    names = {0: "", 1: "template", 2: "match"}
    return [(int(s), int(e), names[int(label[s])]) for s, e in zip(starts, ends)]


def regions(comparison: Comparison, a: str, b: str) -> Dict[str, Dict[str, dict]]:
    """{"a": {file: view}, "b": {file: view}} of a pair: for each file of each side its spans
    (start, end, kind) in its text ("match": found in the other submission, "template":
    boilerplate, "": neither), the other side's files it matches, and its text."""
    from copydetect import compare_files
    sa, sb = comparison.submissions[a], comparison.submissions[b]
    found: Dict[Tuple[str, str], List[np.ndarray]] = {}
    partners: Dict[Tuple[str, str], Set[str]] = {}
    for fa in sa.files:
        for fb in sb.files:
            if not fa.fp.hashes & fb.fp.hashes:
                continue
            _, _, (s1, s2) = compare_files(fa.fp, fb.fp)
            found.setdefault(("a", fa.name), []).append(np.asarray(s1, dtype=np.int64))
            found.setdefault(("b", fb.name), []).append(np.asarray(s2, dtype=np.int64))
            partners.setdefault(("a", fa.name), set()).add(fb.name)
            partners.setdefault(("b", fb.name), set()).add(fa.name)
    out: Dict[str, Dict[str, dict]] = {"a": {}, "b": {}}
    for side, sub in (("a", sa), ("b", sb)):
        for f in sub.files:
            match = [m for m in found.get((side, f.name), []) if m.ndim == 2 and m.shape[1]]
            out[side][f.name] = {"text": f.text, "spans": _spans(len(f.text), match, _raw_slices(f.fp, f.template_idx)),
                                 "matches": sorted(partners.get((side, f.name), ()))}
    return out
