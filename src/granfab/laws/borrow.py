"""Borrowed array views for numba kernels: the same memory, no reference count.

numba counts references to every array with atomic increments and decrements (about 5 ns each).
Its pruning pass removes the pairs within straight-line code, but not those of an array whose
last use follows a call or sits in one branch of a function with several exits. That describes a
law kernel that writes its ``out`` array after calling its scalar core, and every stage of the
driver (mixed-control rows, cut-backs, failure reports): over a path of 10^4 RK4 steps the counts
were most of the driver's own cost. :func:`borrowed` returns a view of an array whose meminfo is
NULL, so numba's reference counting skips it (and every view taken from it).

Rule of use: borrow only arrays that something else keeps alive for longer (a function's own
arguments, which its caller holds), and never return or store a borrowed view.
"""

from __future__ import annotations

from numba.core import cgutils, types
from numba.extending import intrinsic


@intrinsic
def borrowed(typingctx, arr):
    """A view of ``arr`` (same data, shape, strides and type) that carries no meminfo."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):
        src = context.make_array(arr)(context, builder, value=args[0])
        dst = context.make_array(arr)(context, builder)
        dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
        dst.parent = cgutils.get_null_value(dst.parent.type)
        dst.nitems = src.nitems
        dst.itemsize = src.itemsize
        dst.data = src.data
        dst.shape = src.shape
        dst.strides = src.strides
        return dst._getvalue()

    return arr(arr), codegen
