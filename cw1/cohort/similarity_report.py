"""``OUT/similarity.html`` made from the students' folders: their kept sources and results (no ROS).

:func:`write_report` reads, for every student folder, the kept code
(``<folder>/sources/``, :mod:`cw1.cohort.sources`), the name (``student.json``) and the DH
tables of the checker's result (``result.json``, :mod:`cw1.cohort.table_mistakes`), compares
the code of every pair (:mod:`cw1.cohort.similarity`) and writes the ranking page and the
side-by-side page of every listed pair (:mod:`cw1.cohort.similarity_html`) under OUT.  The
folder ``OUT/similarity/`` is made anew each time.
"""
from __future__ import annotations

import datetime
import os
import shutil
import time
from typing import Dict, Optional

from . import sources as sourcelib
from .results import read_json, read_result
from .similarity import Settings, compare_cohort, regions
from .similarity_html import pair_file, pair_page, percent, ranking_page
from .table_mistakes import mistakes_of, same_tables, shared

__all__ = ["PAGE", "write_report"]

PAGE = "similarity.html"


def _write(path: str, text: str):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _name(folder: str) -> str:
    try:
        record = read_json(os.path.join(folder, "student.json"))
    except ValueError:
        return ""
    return str(record.get("name") or "") if isinstance(record, dict) else ""


def _mistakes(folder: str):
    path = os.path.join(folder, "result.json")
    if not os.path.isfile(path):
        return None
    try:
        return mistakes_of(read_result(path).parts)
    except ValueError:
        return None


def write_report(out: str, folders: Dict[str, str], template: Optional[Dict[str, str]] = None,
                 template_label: str = "", settings: Settings = Settings()) -> Dict[str, object]:
    """Write OUT/similarity.html and OUT/similarity/ for the students {key: their folder};
    template: the course template's code ({name: text}) or None.  Returns the figures
    (students compared, pairs, flagged, listed, groups, seconds)."""
    t0 = time.perf_counter()
    code, not_compared, names, mistakes = {}, {}, {}, {}
    for key in sorted(folders):
        folder = folders[key]
        names[key] = _name(folder)
        m = _mistakes(folder)
        if m is not None:
            mistakes[key] = m
        kept = sourcelib.read_kept(folder)
        if kept is None:
            not_compared[key] = "no sources kept (graded without --similarity)"
            continue
        manifest = read_json(os.path.join(folder, "sources.json"))
        if isinstance(manifest, dict) and manifest.get("error"):
            not_compared[key] = "the submission could not be taken in: %s" % manifest["error"]
            continue
        if not kept:
            not_compared[key] = "no Python or C++ file in the coursework's packages"
            continue
        code[key] = kept
    comparison = compare_cohort(code, template, settings)
    listed = comparison.listed()
    groups = same_tables(mistakes)
    pair_mistakes = {(p.a, p.b): shared(mistakes.get(p.a), mistakes.get(p.b)) for p in listed}
    pages = [(p.a, p.b) for p in listed]
    by_keys = {(p.a, p.b): p for p in comparison.pairs}
    for g in groups:
        for i, a in enumerate(g.keys):
            for b in g.keys[i + 1:]:
                if (a, b) in by_keys and (a, b) not in pages and len(pages) < 2 * settings.max_listed:
                    pages.append((a, b))
    folder = os.path.join(out, "similarity")
    if os.path.lexists(folder):
        shutil.rmtree(folder)
    os.makedirs(folder)
    for a, b in pages:
        pair = by_keys[(a, b)]
        _write(os.path.join(out, pair_file(a, b)),
               pair_page(pair, regions(comparison, a, b), names, shared(mistakes.get(a), mistakes.get(b)),
                         "the template" if comparison.boilerplate == "template" else "the cohort's common code"))
    s = settings
    common = "code found in more than %s of the submissions and in at least %d (%d fingerprints)" % (
        percent(s.majority), s.majority_min, comparison.common_count)
    if comparison.boilerplate == "template":
        boiler = "the course template%s and %s, left out of every submission (%d fingerprints in all)" % (
            " (%s)" % template_label if template_label else "", common, comparison.boilerplate_count)
    else:
        boiler = "no template given: %s, left out of every submission" % common
    n = len(comparison.submissions)
    seconds = time.perf_counter() - t0
    facts = {
        "compared": "%d submissions, %d pairs; %d flagged, %d listed" % (
            n, len(comparison.pairs), len(comparison.flagged), len(listed)),
        "files": "the Python and C++ files of the coursework's packages (not CMakeLists.txt, package.xml, srv)",
        "boilerplate": boiler,
        "method": "copydetect: names, strings, comments and spacing filtered out, then every run of %d characters "
                  "of what is left is a fingerprint; a pair's shares are the part of each one's own fingerprints "
                  "also found in the other" % s.k,
        "flagged": "a share of at least %s and at least %d fingerprints shared" % (percent(s.flag_share), s.min_shared),
        "made": "%s in %.1f s" % (datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                                   seconds),
    }
    counts = {}
    for m in mistakes.values():
        for part in m:
            counts[part] = counts.get(part, 0) + 1
    _write(os.path.join(out, PAGE), ranking_page(facts, listed, pair_mistakes, groups, counts, names,
                                                 not_compared, pages))
    return {"students": n, "pairs": len(comparison.pairs), "flagged": len(comparison.flagged),
            "listed": len(listed), "groups": len(groups), "not_compared": dict(not_compared),
            "seconds": round(time.perf_counter() - t0, 3), "steps": comparison.seconds,
            "ranking": [(p.a, p.b) for p in comparison.pairs], "flagged_pairs": [(p.a, p.b) for p in comparison.flagged]}
