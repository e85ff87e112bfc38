"""The checker's version: the package version and a digest of the files that decide a grade.

Two runs with the same version grade the same answers the same way; the cohort grader skips a
student whose submission and checker version are unchanged.  No ROS import.
"""
import hashlib
import os
import re

__all__ = ["checker_version"]

_HERE = os.path.dirname(os.path.realpath(__file__))


def _package_root():
    """The source tree of the package (package.xml beside cw1/), or None in an install space."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(_HERE)))
    return root if os.path.isfile(os.path.join(root, "package.xml")) else None


def grade_files():
    """The files that decide a grade: the library cw1/ (with cw1/checking/), this package
    cw1_ros/checker/, and, in a source tree, the bags and the URDF the reference reads."""
    import cw1
    lib = os.path.dirname(os.path.abspath(cw1.__file__))
    out = []
    for folder in (lib, os.path.join(lib, "checking"), _HERE):
        if os.path.isdir(folder):
            out += [os.path.join(folder, n) for n in sorted(os.listdir(folder)) if n.endswith(".py")]
    root = _package_root()
    for sub, ext in (("data", ".bag"), ("urdf", ".xacro")):
        folder = os.path.join(root, sub) if root else ""
        if root and os.path.isdir(folder):
            out += [os.path.join(folder, n) for n in sorted(os.listdir(folder)) if n.endswith(ext)]
    return out


def checker_version():
    """'<package version>+<12 hex digits>': the digest covers :func:`grade_files`."""
    digest = hashlib.sha256()
    for path in grade_files():
        digest.update(os.path.basename(path).encode() + b"\0")
        with open(path, "rb") as fh:
            digest.update(fh.read())
    version = "0"
    root = _package_root()
    if root:
        with open(os.path.join(root, "package.xml"), encoding="utf-8") as fh:
            m = re.search(r"<version>([^<]+)</version>", fh.read())
        version = m.group(1).strip() if m else version
    return "%s+%s" % (version, digest.hexdigest()[:12])
