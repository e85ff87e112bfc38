#!/usr/bin/python3
"""Derive the standard DH table, joint polarity and offsets of a URDF serial chain and verify it.

usage: urdf_to_dh.py URDF_OR_XACRO --base LINK --tip LINK [--yaml FILE] [--samples N] [--seed S]
                     [--tol TOL] [--bound BOUND] [--name NAME]

Prints the table (theta_i = polarity_i * q_i + offset_i + theta_i), the base and tool transforms
(or that they are the identity) and the verification against the URDF's own forward kinematics
on q = 0, the limits and N seeded random configurations. Exit status: 0 verified, 1 the
verification failed (the first disagreeing joint is named; no YAML is written), 2 bad input.
"""
import argparse
import os
import sys

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_CHECKOUT = _ROOT if os.path.isfile(os.path.join(_ROOT, "cw1", "__init__.py")) else None
# A source checkout without a sourced workspace: the library and the adapters from the tree
# (appended: a sourced devel or install space keeps precedence).
if _CHECKOUT:
    sys.path += [_CHECKOUT, os.path.join(_CHECKOUT, "src")]


def _ensure_imports():
    """urdf_parser_py (PyPI urdfdom-py) for the URDF; re-run under a venv that has it, else exit 2."""
    from cw1_ros.pypi import has_module, missing_hint, rerun_in_venv

    rerun_in_venv("urdf_parser_py", _CHECKOUT)
    if not has_module("urdf_parser_py"):
        sys.stderr.write("urdf_to_dh: " + missing_hint("urdf_parser_py", "urdfdom-py") + "\n")
        sys.exit(2)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("urdf", metavar="URDF_OR_XACRO", help="URDF file, or .xacro file (expanded with xacro)")
    parser.add_argument("--base", required=True, help="base link of the chain")
    parser.add_argument("--tip", required=True, help="tip link of the chain")
    parser.add_argument("--yaml", metavar="FILE", help="write the verified model (cw1.dh.save_model format)")
    parser.add_argument("--samples", type=int, default=1000, help="random configurations to verify (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random configurations (default 0)")
    parser.add_argument("--tol", type=float, default=1e-9,
                        help="tolerance of the parallel/intersecting/on-axis decisions (default 1e-9)")
    parser.add_argument("--bound", type=float, default=1e-9,
                        help="largest accepted FK error, metres and radians (default 1e-9)")
    parser.add_argument("--name", help="model name (default ROBOT_BASE_to_TIP)")
    args = parser.parse_args(argv)

    _ensure_imports()
    from cw1 import dh, urdf_dh

    try:
        der = urdf_dh.derive(args.urdf, args.base, args.tip, tol=args.tol, name=args.name)
        print(urdf_dh.format_derivation(der))
        report = urdf_dh.verify(der.model, der.chain, samples=args.samples, seed=args.seed, bound=args.bound)
    except ValueError as exc:
        sys.stderr.write("urdf_to_dh: error: %s\n" % exc)
        return 2
    print()
    print(report.summary())
    if not report.ok:
        if args.yaml:
            sys.stderr.write("urdf_to_dh: verification failed, %s not written\n" % args.yaml)
        return 1
    if args.yaml:
        dh.save_model(der.model, args.yaml)
        print("model written to %s" % args.yaml)
    return 0


if __name__ == "__main__":
    sys.exit(main())
