"""Check that every Debian package cw1 needs does its job: run with Debian's /usr/bin/python3.

usage: /usr/bin/python3 scripts/check_deps.py [--packages]

Reads debian-packages.txt (the one list: package, then the modules, programs and ROS
executables it is there for), imports each module, looks up each program on PATH and each ROS
executable with roslib, and prints one line per missing item naming the Debian package to
install. Exit status: 0 all present, 1 something is missing. With --packages it only prints the
package names (one a line).
"""
import importlib
import os
import shutil
import sys

LIST = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "debian-packages.txt")


def read_list(path=LIST):
    """[(package, [check, ...]), ...] in file order; a check is 'import:M', 'run:P' or 'node:PKG/EXE'."""
    entries = []
    with open(path) as f:
        for line in f:
            words = line.split("#", 1)[0].split()
            if words:
                entries.append((words[0], words[1:]))
    return entries


def problem(check):
    """None if ``check`` holds, else what is wrong (one line)."""
    kind, _, what = check.partition(":")
    if kind == "import":
        try:
            importlib.import_module(what)
        except Exception as exc:  # an ImportError, or a module that fails while loading
            return f"Python module {what} does not import ({type(exc).__name__}: {exc})"
        return None
    if kind == "run":
        return None if shutil.which(what) else f"program {what} is not on PATH"
    if kind == "node":
        pkg, _, exe = what.partition("/")
        try:
            import roslib.packages
            found = roslib.packages.find_node(pkg, exe)
        except Exception as exc:
            return f"ROS executable {pkg}/{exe} not found ({type(exc).__name__}: {' '.join(str(exc).split())})"
        return None if found else f"ROS executable {pkg}/{exe} not found"
    return f"unknown check {check!r} in {LIST}"


def main(argv):
    entries = read_list()
    if argv[1:] == ["--packages"]:
        print("\n".join(pkg for pkg, _ in entries))
        return 0
    if argv[1:]:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    # Import checks must not need a display or a running master.
    os.environ.setdefault("MPLBACKEND", "Agg")
    missing, checked = [], 0
    for pkg, checks in entries:
        for check in checks:
            checked += 1
            why = problem(check)
            if why:
                missing.append(pkg)
                print(f"deps: {why}: apt-get install {pkg}")
    if missing:
        print(f"deps: {len(missing)} of {checked} checks failed with {sys.executable}; install: "
              f"sudo apt-get install {' '.join(sorted(set(missing)))}")
        return 1
    print(f"deps: {checked} modules, programs and ROS executables present ({sys.executable})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
