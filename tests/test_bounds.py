"""The one test every number read from a file or typed passes: finite, real, not a bool, in its range."""

import math

import numpy as np
import pytest

from arpa.bounds import check_range, in_range


@pytest.mark.parametrize("value", [0, 1.5, 3, 3.0, np.float64(2.0), -1])
def test_in_range_takes_finite_real_numbers_within_the_bounds(value):
    assert in_range(value, -1, 3)


@pytest.mark.parametrize(
    "value", [True, False, math.nan, math.inf, -math.inf, "2", None, [1], 3.5, -1.01, 1 + 0j]
)
def test_in_range_refuses_bools_non_numbers_non_finite_and_out_of_range(value):
    assert not in_range(value, -1, 3)


def test_whole_numbers_may_be_written_with_a_point():
    assert in_range(1500, 544, 2400, whole=True) and in_range(1500.0, 544, 2400, whole=True)
    assert not in_range(1500.5, 544, 2400, whole=True)


def test_check_range_names_the_value_and_its_range():
    assert check_range(3, "count", (1, 10), integer=True) == 3
    with pytest.raises(ValueError, match=r"count must be a whole number in 1\.\.10, got 3\.0"):
        check_range(3.0, "count", (1, 10), integer=True)  # typed options are ints, not floats
    with pytest.raises(ValueError, match=r"dwell must be a number in 0\.0\.\.60\.0, got nan"):
        check_range(math.nan, "dwell", (0.0, 60.0))
