"""Tests of the cw1.checking package as a whole (its exports, plain numbers); the grading of each
part is tested in test_checking_layout.py, test_checking_q4.py and test_checking_q5.py."""
import numpy as np

from cw1 import checking as ck


def test_every_module_name_is_a_package_name():
    for mod in (ck.results, ck.layout, ck.q4, ck.q5):
        for name in mod.__all__:
            assert getattr(ck, name) is getattr(mod, name), name
    assert len(set(ck.__all__)) == len(ck.__all__)


def test_format_numbers_plain():
    assert ck.format_numbers([0.5, float("nan"), np.float64(-1.0)]) == "(0.5, nan, -1)"
