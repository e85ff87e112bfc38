#!/usr/bin/python3
"""Grade a coursework-1 cohort: every submission built and checked in a sandbox of its own.

usage: grade_cohort.py DIR|--student PATH --out OUT [-j N] [--rubric FILE] [--timeout S]
                       [--shard K/N] [--regrade] [--no-sandbox]
       grade_cohort.py --merge OUT1 OUT2 ... --out OUT

Exit status: 0 done (--student: every part passed), 1 --student: some part did not pass,
2 could not grade, 130 interrupted.  The manual is docs/checking.md ("Grading a cohort"); the
program is cw1_ros.cohort.cli.
"""
import os
import sys

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_CHECKOUT = _ROOT if os.path.isfile(os.path.join(_ROOT, "cw1", "__init__.py")) else None
# A source checkout without a sourced workspace: the library and the adapters from the tree
# (appended, so that a sourced devel or install space keeps precedence).
if _CHECKOUT:
    sys.path += [_CHECKOUT, os.path.join(_CHECKOUT, "src")]

if __name__ == "__main__":
    from cw1_ros.cohort.cli import main
    sys.exit(main())
