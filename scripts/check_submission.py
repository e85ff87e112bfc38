#!/usr/bin/python3
"""Check a coursework-1 submission's nodes (Q4 services, Q5b/Q5d tf frames) against the reference.

usage: check_submission.py [--q4] [--q5b] [--q5d] [--launch "roslaunch PKG FILE"] [--run "rosrun PKG NODE"]
                           [--frames PATTERN] [--junit FILE] [--report FILE.md] [options]

Exit status: 0 every check passed, 1 some failed, 2 could not check (the reason on stderr).
The manual page is docs/checking.md; the program is cw1_ros.checker.
"""
import os
import sys

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_CHECKOUT = _ROOT if os.path.isfile(os.path.join(_ROOT, "cw1", "__init__.py")) else None
# A source checkout without a sourced workspace: the library and the adapters from the tree
# (appended: a sourced devel or install space, whose cw1 also holds the generated srv, keeps
# precedence).
if _CHECKOUT:
    sys.path += [_CHECKOUT, os.path.join(_CHECKOUT, "src")]


def _ensure_imports():
    """urdf_parser_py (the 5d reference needs it): re-run under a venv that has it, if one is there.

    Without it the checker still runs; --q5d then exits 2 with the reason.
    """
    from cw1_ros.pypi import rerun_in_venv

    rerun_in_venv("urdf_parser_py", _CHECKOUT)


if __name__ == "__main__":
    _ensure_imports()
    from cw1_ros.checker import main
    sys.exit(main())
