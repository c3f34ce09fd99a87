"""Arrays on a compiled function's stack.

LLVM knows that memory a function reserves on its own stack is not any array it was given, so
loops that write such arrays while reading others (a gridded field's frames, read at addresses
computed per agent) vectorise without proving the two apart at run time, which it cannot do for
gathers. numba's own arrays live on the heap, where it cannot tell them apart.

In compiled code: ``values = numba.carray(reserve(N, np.float64), (N,))``, ``N`` a constant (a
module-level integer or a literal); the array lives as long as the function that wrote it.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def reserve(typingctx, size, dtype):
    """A pointer to ``size`` uninitialised values of ``dtype`` on the calling function's stack
    (``size`` a compile-time constant)."""
    if not isinstance(size, types.IntegerLiteral):
        return None

    def codegen(context, builder, signature, args):
        element = context.get_value_type(dtype.dtype)
        count = context.get_constant(types.intp, size.literal_value)
        return cgutils.alloca_once(builder, element, size=count)

    return types.CPointer(dtype.dtype)(size, dtype), codegen
