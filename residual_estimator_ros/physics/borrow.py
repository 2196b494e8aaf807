"""Borrowed (not reference-counted) array views for numba hot loops.

numba increfs / decrefs every array argument of a non-inlined njit call with an atomic
add. In a loop that calls small kernels millions of times per cycle those atomics cost
more than the arithmetic (2/3 of the core kernel's time before it borrowed its arrays).
A view made by :func:`borrow` carries no memory-info pointer, so its incref / decref is
a null check. Used by the core's crank loop (cylinder_kernel.run_cycle) and the test
cell's network loop (testcell.kernel.engine_cycle).
"""

from __future__ import annotations

from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def borrow(typingctx, arr):
    """A view of ``arr`` (same data, shape, strides) without a memory-info pointer, i.e.
    not reference-counted. Only for views that do not outlive ``arr`` (locals of the
    calling kernel, never returned or stored)."""
    def codegen(context, builder, sig, args):
        src = context.make_array(sig.args[0])(context, builder, value=args[0])
        dst = context.make_array(sig.return_type)(context, builder)
        dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
        dst.parent = cgutils.get_null_value(dst.parent.type)
        dst.nitems = src.nitems
        dst.itemsize = src.itemsize
        dst.data = src.data
        dst.shape = src.shape
        dst.strides = src.strides
        return dst._getvalue()
    return arr(arr), codegen
