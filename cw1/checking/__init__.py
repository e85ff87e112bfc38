"""Grading a coursework-1 submission: what an answer must satisfy (pure Python + numpy, no ROS).

The ROS side (:mod:`cw1_ros.checker`) asks a submission's services and reads its tf frames; this
package decides whether the answers are right, the way a marker would: by what an answer means,
not by the digits of one convention.

* :mod:`.results`: statuses, a failing case, a check;
* :mod:`.tolerances`: every tolerance of the checker;
* :mod:`.layout`: which fields of a service request or response hold the values;
* :mod:`.q4`: the rotation services (cases, judges, the usual mistakes);
* :mod:`.q5`: the tf frames of 5b and 5d (readings, reference arm, levels (a) and (b));
* :mod:`.identify`: the DH table a node implements, read off its frames;
* :mod:`.diagnose`: that table against the nearest one level (a) accepts, the mistakes named.

Every public name of the modules is also a name of this package (``from cw1 import checking as
ck; ck.grade_5b``).
"""
from .results import *  # noqa: F401,F403
from .tolerances import *  # noqa: F401,F403
from .layout import *  # noqa: F401,F403
from .q4 import *  # noqa: F401,F403
from .q5 import *  # noqa: F401,F403
from .identify import *  # noqa: F401,F403
from .diagnose import *  # noqa: F401,F403
from . import diagnose, identify, layout, q4, q5, results, tolerances
from cw1 import rotations  # noqa: F401  (ck.rotations, as in the single-module checker)

__all__ = results.__all__ + tolerances.__all__ + layout.__all__ + q4.__all__ + q5.__all__ + identify.__all__ + diagnose.__all__
