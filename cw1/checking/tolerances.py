"""Every tolerance of the checker, in one place (no ROS; docs/checking.md, "Tolerances").

The field layouts (:mod:`.layout`), the rotation services' judges (:mod:`.q4`), the table read
off a node's frames (:mod:`.identify`) and the frames' levels (:mod:`.q5`) all take their
tolerances from here, so that no module has to import another for a number.
"""
from __future__ import annotations

import numpy as np

__all__ = ["ROT_TOL", "PRECISION_TOL", "FLOAT64_RANGE_SLACK", "FLOAT32_RANGE_SLACK", "RANGE_SLACK",
           "TINY_REL_TOL", "TINY_LOST_RATIO", "TINY_SIZE_RANGE", "TINY_DIRECTION_TOL", "UNIT_TOL",
           "POS_TOL", "ANG_TOL"]

#: Q4: largest entry of |R(answer) - R(expected)| accepted.
ROT_TOL = 1e-6
#: Q4: an answer farther than this from exact (but within ROT_TOL) is reported as advice.  The
#: usual matrix or asin formulas lose about 1e-16 / delta at delta rad from gimbal lock (3e-8 at
#: 1e-8), which passes.
PRECISION_TOL = 1e-7
#: Rounding allowed beyond the angle ranges (pi, pi/2) for float64 fields [rad].
FLOAT64_RANGE_SLACK = 1e-9
#: The same for float32 fields: two float32 ulps at pi (about 4.8e-7 rad).
FLOAT32_RANGE_SLACK = float(2.0 * np.spacing(np.float32(np.pi)))
#: Q4: rounding allowed beyond the angle ranges (pi, pi/2) [rad], float64 fields.
RANGE_SLACK = FLOAT64_RANGE_SLACK
#: Q4: tiny-angle answers off by more than TINY_REL_TOL * |exact| (but of the right size and
#: direction) are advice, "imprecise".
TINY_REL_TOL = 1e-6
#: Tiny angles: an answer shorter than TINY_LOST_RATIO * |exact| (zero included) has lost the
#: rotation: advice.
TINY_LOST_RATIO = 1e-3
#: Tiny angles: |answer| / |exact| outside this range is a wrong size: FAIL.
TINY_SIZE_RANGE = (0.9, 1.1)
#: Tiny angles: a direction off by more than this [rad] is wrong: FAIL.
TINY_DIRECTION_TOL = 1e-2
#: rotmat2quat: | |q| - 1 | accepted.
UNIT_TOL = 1e-6
#: Q5: positions [m] (3-decimal DH numbers pass, the 2 mm of a wrong d1 does not); a fit's tolerance.
POS_TOL = 5e-4
#: Q5: angles [rad]; a fit's tolerance.
ANG_TOL = 2e-3
