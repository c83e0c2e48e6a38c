import numpy as np
import pytest

from dabi_exp.util.numbers import flat_numbers


def test_numbers_and_nested_lists_flatten_in_order():
    assert flat_numbers(0.5) == [0.5]
    assert flat_numbers([[0.1, 2], [3, 4]]) == [0.1, 2.0, 3.0, 4.0]
    assert flat_numbers(np.array([[1, 2], [3, 4]])) == [1.0, 2.0, 3.0, 4.0]


@pytest.mark.parametrize("bad, why", [(True, "flag"), ([1.0, False], "flag"), ("x", "not a number"),
                                      ([1.0, None], "not a number"), ([0.1, [2, 3]], "not a number")])
def test_anything_else_is_refused(bad, why):
    with pytest.raises(ValueError, match=why):
        flat_numbers(bad)
