"""Run a cw1 tool under a Python that has the PyPI packages it needs (no ROS import).

Debian has no package for urdfdom-py (``urdf_parser_py``) or xacro, so they live in a venv made
with ``--system-site-packages`` from Debian's ``/usr/bin/python3``: the source checkout's
``.venv`` (``make setup``) or, in a workspace of the user's own, the active virtualenv
(``$VIRTUAL_ENV``).  Tools start with ``#!/usr/bin/python3`` (rospy and the message modules are
Debian's) and, when a PyPI module is missing there, run themselves again under such a venv.
"""
import importlib
import os
import sys

__all__ = ["has_module", "rerun_in_venv", "missing_hint"]

_HINT = ("the Python package {module} ({pypi} on PyPI) is missing: pip install {pypi} into a venv "
         "made with --system-site-packages from /usr/bin/python3, and activate it")


def has_module(module):
    """True when `module` imports."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def rerun_in_venv(module, checkout=None):
    """If `module` does not import, exec this program again under a venv's Python that may have it.

    checkout: the source checkout the program runs from (its ``.venv`` is tried first), or None
    in a devel or install space.  Only a Python outside any venv re-runs (a venv without the
    module is the user's choice and is reported, never a loop).  Returns normally when the
    module imports or no venv is there: the caller then reports what is missing
    (:func:`missing_hint`).
    """
    if has_module(module) or sys.prefix != sys.base_prefix:
        return
    for prefix in (os.path.join(checkout, ".venv") if checkout else None, os.environ.get("VIRTUAL_ENV")):
        python = os.path.join(prefix, "bin", "python") if prefix else ""
        if os.path.isfile(python):
            os.execv(python, [python, os.path.abspath(sys.argv[0])] + sys.argv[1:])


def missing_hint(module, pypi):
    """The sentence that says `module` is missing and how to install it."""
    return _HINT.format(module=module, pypi=pypi)
