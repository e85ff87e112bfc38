"""DH tables for the tests, written out here (no ROS, no PyKDL): the coursework figure's 5b table,
a copy of a table with entries changed, and the frames of a standard-DH chain computed in this
file (not by the package), so that the tests of the library that reads frames have frames made
without it.  Metres, radians; a table is {"a", "alpha", "d", "theta": 5 values each}, theta the
constant offsets.
"""
import math

import numpy as np

__all__ = ["FIG", "edit", "chain"]

PI = math.pi
#: The coursework figure's 5b table.
FIG = dict(a=[0, 0.155, 0.135, 0, 0], alpha=[-PI / 2, 0, 0, -PI / 2, 0], d=[0.147, 0, 0, 0, 0.218],
           theta=[0, -PI / 2, 0, -PI / 2, 0])


def edit(table, **changes):
    """A copy of table with entries changed: edit(FIG, d={0: 0.075})."""
    out = {k: list(v) for k, v in table.items()}
    for key, values in changes.items():
        for i, v in values.items():
            out[key][i] = v
    return out


def chain(table, q, signs=(1, 1, 1, 1, 1), scale=1.0):
    """(5, 4, 4) standard DH frames base -> frame i at reading q: theta_i = theta_i + sign_i q_i,
    lengths times scale."""
    T = np.eye(4)
    out = []
    for i in range(5):
        th = table["theta"][i] + signs[i] * q[i]
        al = table["alpha"][i]
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        a, d = table["a"][i] * scale, table["d"][i] * scale
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d],
                          [0, 0, 0, 1.0]])
        out.append(T)
    return np.array(out)
