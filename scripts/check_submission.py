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


def _ensure_imports():
    """Make cw1 and cw1_ros importable from a bare source checkout (after a sourced workspace's,
    whose cw1 also holds the generated srv modules); if urdf_parser_py is missing
    (Debian's /usr/bin/python3 has no package for it; the 5d reference needs it) re-run under the
    project venv, which has it."""
    try:
        import cw1_ros.checker  # noqa: F401  (a sourced workspace: cw1 with its generated srv)
    except ImportError:
        if os.path.isdir(os.path.join(_ROOT, "cw1")):
            sys.path += [_ROOT, os.path.join(_ROOT, "src")]
    try:
        import urdf_parser_py  # noqa: F401
    except ImportError:
        venv_python = os.path.join(_ROOT, ".venv", "bin", "python")
        if os.path.isfile(venv_python) and os.path.abspath(sys.executable) != os.path.abspath(venv_python):
            os.execv(venv_python, [venv_python, os.path.abspath(__file__)] + sys.argv[1:])


if __name__ == "__main__":
    _ensure_imports()
    from cw1_ros.checker import main
    sys.exit(main())
