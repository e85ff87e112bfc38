"""Text of the values quoted in error messages."""

import numpy as np


def plain(value) -> str:
    """``repr(value)`` with NumPy scalars and arrays written as the Python numbers and lists they hold.

    ``nan``, ``0.5``, ``[1.0, inf]``, ``(2, 'x')`` whatever the NumPy version (NumPy 2's own repr of
    a scalar is ``np.float64(nan)``); lists and tuples are written element by element, anything
    else as its ``repr``.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, list):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    if isinstance(value, tuple):
        inner = ", ".join(plain(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if isinstance(value, float):
        return repr(float(value))
    return repr(value)
