"""PyKDL (Debian's python3-pykdl) as the forward-kinematics reference of the DH-table tests.

``PyKDL.Frame.DH(a, alpha, d, theta)`` is the standard link Rz(theta) Tz(d) Tx(a) Rx(alpha),
``PyKDL.Frame.DH_Craig1989(a, alpha, d, theta)`` the modified one Rx(alpha) Tx(a) Rz(theta) Tz(d);
the frames base -> frame i are their products, composed by PyKDL, converted to 4x4 numpy arrays.
Metres, radians.
"""
import numpy as np
import PyKDL

__all__ = ["PyKDL", "numpy_frame", "kdl_frames", "table_frames"]


def numpy_frame(f) -> np.ndarray:
    """PyKDL.Frame -> 4x4 numpy array."""
    T = np.eye(4)
    for i in range(3):
        for k in range(3):
            T[i, k] = f.M[i, k]
        T[i, 3] = f.p[i]
    return T


def kdl_frames(links) -> np.ndarray:
    """(n, 4, 4) base -> frame i of a chain of PyKDL frames (link i maps frame i-1 to frame i)."""
    T = PyKDL.Frame.Identity()
    out = []
    for link in links:
        T = T * link
        out.append(numpy_frame(T))
    return np.array(out)


def table_frames(table, q, craig=False, signs=(1,) * 5, drivers=range(5), scale=1.0) -> np.ndarray:
    """(5, 4, 4) frames of a table {"a", "alpha", "d", "theta": 5 values each} at reading q:
    theta_i = theta_i + signs_i * scale * q[drivers_i]; standard DH links, or modified with craig."""
    make = PyKDL.Frame.DH_Craig1989 if craig else PyKDL.Frame.DH
    drivers = list(drivers)
    return kdl_frames([make(table["a"][i], table["alpha"][i], table["d"][i],
                            table["theta"][i] + signs[i] * scale * q[drivers[i]]) for i in range(5)])
