"""The one integer check every keyword and option goes through (suspopt.errors.check_int)."""

import numpy as np
import pytest

from suspopt.errors import ProblemError, check_int
from suspopt.studies.tolerance import MAX_MC_SAMPLES, check_monte_carlo


@pytest.mark.parametrize("value", [3, np.int64(3), np.int32(3)])
def test_whole_numbers_pass_as_int(value):
    got = check_int("n", value, 1, 5)
    assert got == 3 and type(got) is int


@pytest.mark.parametrize(
    "value,low,high,message",
    [
        (True, 0, None, "n: must be an integer >= 0, got True"),  # bool is no count
        (np.bool_(True), 0, None, "n: must be an integer >= 0, got np.True_"),
        (2.0, 0, None, "n: must be an integer >= 0, got 2.0"),
        ("2", 0, None, "n: must be an integer >= 0, got '2'"),
        (0, 1, None, "n: must be an integer >= 1, got 0"),
        (6, 1, 5, "n: must be an integer in 1..5, got 6"),
    ],
)
def test_anything_else_names_the_key(value, low, high, message):
    with pytest.raises(ProblemError) as info:
        check_int("n", value, low, high)
    assert str(info.value) == message


def test_monte_carlo_counts():
    assert [check_monte_carlo("mc", n) for n in (0, 2, MAX_MC_SAMPLES)] == [0, 2, MAX_MC_SAMPLES]
    for n in (1, -1, MAX_MC_SAMPLES + 1):
        with pytest.raises(ProblemError, match="^mc: "):
            check_monte_carlo("mc", n)
