"""The error messages of cw1 quote numbers as plain Python numbers (``nan``, ``0.5``), whatever the input's type.

NumPy 2 writes a scalar's repr as ``np.float64(nan)``; inputs here are NumPy scalars and arrays
(float64, float32, int64) as well as Python numbers, and every message must quote the value the
way Python writes the equal float or int (``repr(float(x))``), with no ``np.`` or dtype name in it.
"""

import math
import re

import numpy as np
import pytest

from cw1 import dh, rotations, urdf_dh
from cw1._text import plain
from cw1.models import YOUBOT_5D

NUMPY_WORDS = re.compile(r"np\.|numpy|float64|float32|int64|array\(")


def message(exc_info):
    text = str(exc_info.value)
    assert not NUMPY_WORDS.search(text), f"message quotes a NumPy repr: {text}"
    return text


def valid_kwargs(n=3):
    return dict(name="m", joint_names=tuple(f"j{i}" for i in range(n)), a=[0.1] * n, alpha=[0.2] * n,
                d=[0.3] * n, theta=[0.0] * n)


# --------------------------------------------------------------------------- the formatter itself

@pytest.mark.parametrize("value, text", [
    (np.float64("nan"), "nan"),
    (np.float64(0.5), "0.5"),
    (np.float32(0.5), "0.5"),
    (np.float64(-np.inf), "-inf"),
    (np.int64(3), "3"),
    (np.bool_(True), "True"),
    (np.array([1.0, np.nan]), "[1.0, nan]"),
    (np.array([[1, 2]]), "[[1, 2]]"),
    ([np.float64(0.25), "x"], "[0.25, 'x']"),
    ((np.float64(1.5),), "(1.5,)"),
    ((np.float64(1.5), None), "(1.5, None)"),
    (0.1, "0.1"),
    ("j1", "'j1'"),
    (None, "None"),
])
def test_plain_writes_numpy_values_as_python_ones(value, text):
    assert plain(value) == text


def test_plain_numbers_read_back_exactly():
    rng = np.random.default_rng(21)
    for x in rng.normal(0.0, 1e3, 50):
        assert float(plain(np.float64(x))) == x


# --------------------------------------------------------------------------- cw1.dh

@pytest.mark.parametrize("bad", [np.float64("nan"), np.float32("nan")])
def test_joint_position_message_reads_nan(bad):
    q = [np.float64(0.1), bad, np.float64(0.2), 0.3, 0.4]
    with pytest.raises(ValueError) as exc:
        dh.check_joint_positions(YOUBOT_5D, q)
    assert message(exc).endswith("must be finite: arm_joint_2 = nan")
    q = np.array([0.1, 0.2, 0.3, -np.inf, 0.5])
    with pytest.raises(ValueError) as exc:
        dh.fkine(YOUBOT_5D, q)
    assert message(exc).endswith("arm_joint_4 = -inf")


def test_joint_batch_message_reads_inf():
    Q = np.zeros((4, 5))
    Q[2, 3] = np.inf
    with pytest.raises(ValueError) as exc:
        dh.check_joint_batch(YOUBOT_5D, Q)
    assert message(exc).endswith("row 2, arm_joint_4 = inf")


def test_non_numeric_joint_positions_quote_the_numbers_plainly():
    with pytest.raises(ValueError) as exc:
        dh.check_joint_positions(YOUBOT_5D, [np.float64(0.25), "x", 0.0, 0.0, 0.0])
    assert "[0.25, 'x', 0.0, 0.0, 0.0]" in message(exc)


@pytest.mark.parametrize("change, text", [
    (dict(d=np.array([0.1, np.nan, 0.3])), "'d': entry 1 is nan; expected a finite number"),
    (dict(theta=[np.float64(0.0), np.float64(0.0), np.float64(np.inf)]), "'theta': entry 2 is inf;"),
    (dict(polarity=np.array([1.0, 0.5, -1.0], dtype=np.float32)), "'polarity': entry 1 is 0.5;"),
    (dict(lower=np.array([0.0, 1.0, 0.0]), upper=np.array([1.0, 0.5, 1.0])),
     "joint 'j1' has lower 1.0 > upper 0.5"),
    (dict(lower=[0.0, np.float64("nan"), 0.0]), "'lower': entry 1 is nan; NaN is not allowed"),
    (dict(a=[np.float64(0.1), "x", 0.2]), "'a': expected numbers, got [0.1, 'x', 0.2]"),
])
def test_model_messages_read_plainly(change, text):
    kwargs = valid_kwargs()
    kwargs.update(change)
    with pytest.raises(ValueError) as exc:
        dh.DHModel(**kwargs)
    assert text in message(exc)


def test_model_description_messages_read_plainly():
    data = dh.model_to_dict(YOUBOT_5D)
    data["a"] = np.float64(0.5)
    with pytest.raises(ValueError) as exc:
        dh.model_from_dict(data)
    assert message(exc).endswith("'a': expected a list of 5 numbers, got 0.5")
    data = dh.model_to_dict(YOUBOT_5D)
    data["joint_names"] = np.array([1, 2])
    with pytest.raises(ValueError) as exc:
        dh.model_from_dict(data)
    assert message(exc).endswith("'joint_names': expected a list of names, got [1, 2]")


# --------------------------------------------------------------------------- cw1.urdf_dh

def test_urdf_dh_argument_messages_read_plainly():
    with pytest.raises(ValueError) as exc:
        urdf_dh.derive("unused.urdf", "a", "b", tol=np.float64(-0.5))
    assert message(exc).endswith("got -0.5")
    with pytest.raises(ValueError) as exc:
        urdf_dh.sample_configurations(None, samples=np.float64(2.5))
    assert message(exc).endswith("got 2.5")
    with pytest.raises(ValueError) as exc:
        urdf_dh.verify(YOUBOT_5D, None, bound=np.float32(-1.0))
    assert message(exc).endswith("got -1.0")


# --------------------------------------------------------------------------- cw1.rotations

def test_rotation_messages_read_plainly():
    nan = np.float64("nan")
    with pytest.raises(ValueError) as exc:
        rotations.check_quaternion((np.float64(0.0), nan, np.float64(0.0), np.float64(1.0)))
    assert message(exc).endswith("(0.0, nan, 0.0, 1.0)")
    with pytest.raises(ValueError) as exc:
        rotations.check_quaternion(np.array([[0.0, 0.0, 0.0, 1.0], [np.inf, 0.0, 0.0, 1.0]]))
    assert message(exc).endswith("at row 1: (inf, 0.0, 0.0, 1.0)")
    with pytest.raises(ValueError) as exc:
        rotations.check_zyx([np.float32(0.5), np.float64(math.inf), 0.0])
    assert message(exc).endswith("(0.5, inf, 0.0)")
    with pytest.raises(ValueError) as exc:
        rotations.check_rotvec(np.array([[0.0, 0.0, 0.0], [0.0, np.nan, 0.0]]))
    assert message(exc).endswith("at row 1: (0.0, nan, 0.0)")
