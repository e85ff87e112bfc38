#!/usr/bin/python3
"""Summarise the rostest JUnit results that `catkin_make run_tests` wrote.

Usage: test_summary.py RESULTS_DIR

Prints one line per result file and a closing line "rostest: N passed, M failed".
Exits 1 when any test failed or errored, or when no result was found (a rostest
whose node never started writes no test cases: that is a failure, not a pass).
"""
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def summarise(results_dir):
    passed = failed = 0
    files = sorted(Path(results_dir).rglob("*.xml"))
    for path in files:
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as exc:
            print(f"  {path.name}: unreadable ({exc})")
            failed += 1
            continue
        cases = list(root.iter("testcase"))
        bad = [c for c in cases if c.find("failure") is not None or c.find("error") is not None]
        n_bad = len(bad) or (1 if not cases else 0)
        passed += len(cases) - len(bad)
        failed += n_bad
        status = "ok" if not n_bad else "FAILED"
        print(f"  {path.name}: {len(cases) - len(bad)}/{len(cases)} {status}")
        for case in bad:
            print(f"    failed: {case.get('classname')}.{case.get('name')}")
    return files, passed, failed


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    files, passed, failed = summarise(argv[1])
    if not files:
        print(f"no rostest results under {argv[1]}")
        failed += 1
    print(f"rostest: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
