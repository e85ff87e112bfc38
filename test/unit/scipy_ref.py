"""scipy's Rotation as a test reference, the same on scipy 1.3 (Ubuntu 20.04, ROS Noetic) and today's scipy.

scipy 1.4 renamed ``Rotation.from_dcm``/``as_dcm`` to ``from_matrix``/``as_matrix`` (the old names
were removed in 1.6) and added ``Rotation.magnitude``. Every test that takes scipy's Rotation as its
reference imports it from here and converts matrices and angles through these functions, so the
same assertions run on both releases and none is skipped on either.

Matrices are 3x3 (or (N, 3, 3)) ``aR_b``, quaternions ``(x, y, z, w)``, angles in radians.
"""
import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["Rotation", "rotation_from_matrix", "rotation_as_matrix", "rotation_magnitude"]


def rotation_from_matrix(m):
    """The scipy Rotation of rotation matrix/matrices ``m``, shape (3, 3) or (N, 3, 3)."""
    from_matrix = getattr(Rotation, "from_matrix", None)
    if from_matrix is None:             # scipy < 1.4
        from_matrix = Rotation.from_dcm
    return from_matrix(m)


def rotation_as_matrix(r):
    """The rotation matrix/matrices of the scipy Rotation ``r``: shape (3, 3), or (N, 3, 3) for N rotations."""
    as_matrix = getattr(r, "as_matrix", None)
    if as_matrix is None:               # scipy < 1.4
        as_matrix = r.as_dcm
    return as_matrix()


def rotation_magnitude(r):
    """The rotation angle(s) of ``r`` in radians, in [0, pi]: a float, or an (N,) array for N rotations.

    ``Rotation.magnitude()`` where scipy has it (1.4 and newer); before that, the formula it uses,
    2 atan2(|(x, y, z)|, |w|) of the rotation's quaternion.
    """
    magnitude = getattr(r, "magnitude", None)
    if magnitude is not None:
        return magnitude()
    q = r.as_quat()
    angle = 2.0 * np.arctan2(np.linalg.norm(q[..., :3], axis=-1), np.abs(q[..., 3]))
    return float(angle) if q.ndim == 1 else angle
