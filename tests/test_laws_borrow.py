"""granfab.laws.borrow: a borrowed view is the same memory, without a reference count."""

from __future__ import annotations

import numpy as np
from numba import njit

from granfab.laws.borrow import borrowed


@njit
def _write_through(a, b):
    """Write through borrowed views of a 2-D array and a row, and read them back."""
    v = borrowed(a)
    row = v[1]
    row[2] = 7.0
    w = borrowed(b)
    for i in range(w.shape[0]):
        w[i] = v[0, i] + row[i]
    return v.shape[0], v.shape[1], v.strides[0], w.sum()


def test_borrowed_view_aliases_the_array():
    a = np.arange(12.0).reshape(3, 4)
    b = np.zeros(4)
    rows, cols, stride, total = _write_through(a, b)
    assert (rows, cols, stride) == (3, 4, 32)
    assert a[1, 2] == 7.0  # the write went to the caller's memory
    np.testing.assert_array_equal(b, a[0] + a[1])
    assert total == b.sum()


def test_borrowed_views_of_strided_arrays():
    a = np.arange(20.0).reshape(4, 5)[:, ::2]  # not contiguous
    b = np.zeros(3)
    _write_through(a, b)
    np.testing.assert_array_equal(b, a[0] + a[1])
