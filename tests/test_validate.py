"""The public-edge validators: each error names the parameter, its value and the range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twolink._validate import (
    as_vec2,
    broadcast_vec2,
    check_int,
    check_nonnegative,
    check_number,
    check_point,
    check_positive,
)


def test_check_number_accepts_and_converts():
    assert check_number("x", 3) == 3.0 and isinstance(check_number("x", 3), float)
    assert check_number("x", np.float32(0.5)) == 0.5
    assert check_number("x", "2.5") == 2.5
    assert check_number("x", 0.0, 0.0) == 0.0          # closed bound included
    assert check_number("x", 1.0, 0.0, 1.0) == 1.0
    assert check_positive("x", 1e-300) == 1e-300
    assert check_nonnegative("x", 0) == 0.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(value=-1.0, lo=0.0), r"^dt must be in \[0, inf\), got -1$"),
    (dict(value=0.0, lo=0.0, lo_open=True), r"^dt must be in \(0, inf\), got 0$"),
    (dict(value=2.0, lo=0.0, hi=1.0), r"^dt must be in \[0, 1\], got 2$"),
    (dict(value=1.0, lo=0.0, hi=1.0, hi_open=True), r"^dt must be in \[0, 1\), got 1$"),
    (dict(value=-0.5, lo=-0.25, hi=0.25), r"^dt must be in \[-0\.25, 0\.25\], got -0\.5$"),
    (dict(value=math.nan), r"^dt must be a finite number in \(-inf, inf\), got nan$"),
    (dict(value=-math.inf, lo=0.0), r"^dt must be a finite number in \[0, inf\), got -inf$"),
    (dict(value="fast"), r"^dt must be a number in \(-inf, inf\), got 'fast'$"),
    (dict(value=None, lo=1.0), r"^dt must be a number in \[1, inf\), got None$"),
    (dict(value=[1.0, 2.0]), r"^dt must be a number .*got \[1\.0, 2\.0\]$"),
])
def test_check_number_messages(kwargs, match):
    with pytest.raises(ValueError, match=match):
        check_number("dt", **kwargs)


def test_check_positive_and_nonnegative_messages():
    with pytest.raises(ValueError, match=r"^k must be in \(0, inf\), got 0$"):
        check_positive("k", 0)
    with pytest.raises(ValueError, match=r"^k must be in \[0, inf\), got -1e-09$"):
        check_nonnegative("k", -1e-9)


def test_check_int():
    assert check_int("n", 3) == 3
    assert check_int("n", np.int64(5)) == 5
    assert check_int("n", 4.0) == 4
    assert check_int("n", 0, lo=0) == 0
    with pytest.raises(ValueError, match=r"^n must be an integer in \[1, inf\), got 0$"):
        check_int("n", 0)
    with pytest.raises(ValueError, match=r"^n must be an integer in \[1, 10\], got 11$"):
        check_int("n", 11, hi=10)
    with pytest.raises(ValueError, match=r"^n must be an integer in \[1, inf\), got 2\.5$"):
        check_int("n", 2.5)
    with pytest.raises(ValueError, match=r"^n must be an integer .*got True$"):
        check_int("n", True)
    with pytest.raises(ValueError, match=r"^n must be an integer .*got '3'$"):
        check_int("n", "3")


def test_check_point():
    assert check_point("base", [1, 2]) == (1.0, 2.0)
    assert check_point("base", np.array([0.5, -0.5])) == (0.5, -0.5)
    with pytest.raises(ValueError, match=r"^base must be a point \(x, y\) of two finite numbers, got shape \(3,\)$"):
        check_point("base", [1, 2, 3])
    with pytest.raises(ValueError, match=r"^base must be .*got \(1\.0, inf\)$"):
        check_point("base", [1, math.inf])
    with pytest.raises(ValueError, match=r"^base must be .*got 'here'$"):
        check_point("base", "here")
    with pytest.raises(ValueError, match=r"got shape \(\)$"):
        check_point("base", 1.0)


def test_as_vec2():
    out = as_vec2("q", [[1, 2], [3, 4]])
    assert out.dtype == float and out.shape == (2, 2)
    assert as_vec2("q", np.zeros((3, 4, 2))).shape == (3, 4, 2)
    for bad, shown in [(1.0, r"shape \(\)"), ([1, 2, 3], r"shape \(3,\)"), (np.zeros((2, 1)), r"shape \(2, 1\)"),
                       (np.zeros((0,)), r"shape \(0,\)"), ("ab", "'ab'"), ([[1, 2], [3]], r"\[\[1, 2\], \[3\]\]")]:
        with pytest.raises(ValueError, match=rf"^q must .*shape \(\.\.\., 2\), got {shown}$"):
            as_vec2("q", bad)
    # an empty batch is a valid (0, 2) array
    assert as_vec2("q", np.zeros((0, 2))).shape == (0, 2)


def test_broadcast_vec2():
    q, qd = broadcast_vec2(q=np.zeros((3, 1, 2)), qd=np.ones((4, 2)))
    assert q.shape == qd.shape == (3, 4, 2)
    np.testing.assert_array_equal(qd[2, 3], [1.0, 1.0])
    (x,) = broadcast_vec2(x=[1.0, 2.0])
    assert x.shape == (2,)
    with pytest.raises(ValueError, match=r"^shapes do not broadcast: q \(3, 2\), qd \(4, 2\), tau \(2,\)$"):
        broadcast_vec2(q=np.zeros((3, 2)), qd=np.zeros((4, 2)), tau=np.zeros(2))
    with pytest.raises(ValueError, match=r"^tau must have shape \(\.\.\., 2\), got shape \(3,\)$"):
        broadcast_vec2(q=np.zeros(2), tau=np.zeros(3))


def test_check_array_plain_numbers_take_the_same_result_as_arrays():
    # Plain floats and ints skip numpy's set-up: the same 0-d float64 array, and the same errors.
    from twolink._validate import check_array

    for v in (1.0, 3, 1e-300, 2 ** 1000):
        got, ref = check_array("k", v, 0.0, lo_open=True), check_array("k", np.float64(v), 0.0, lo_open=True)
        assert got.dtype == ref.dtype == np.float64 and got.shape == ref.shape == () and got == ref
    for v, match in ((0.0, r"k must be in \(0, 4\], got 0"), (-1, r"got -1"), (float("nan"), "finite number"),
                     (float("inf"), "finite number"), (True, "must be a number"), (5.0, r"got 5")):
        with pytest.raises(ValueError, match=match):
            check_array("k", v, 0.0, 4.0, lo_open=True)
    # An int beyond float range is a ValueError naming the parameter (it was an OverflowError).
    with pytest.raises(ValueError, match="k must be a number"):
        check_array("k", 2 ** 1100, 0.0, lo_open=True)
