"""An atomic counter for compiled code: threads that take work from a shared count, each the
next piece as it finishes one, stay balanced when a core is slower or busy with another job."""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def fetch_add(typingctx, counter, value):
    """Add ``value`` to ``counter[0]`` (an int64 array) atomically; return the value before."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64
            and isinstance(value, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        array, amount = args
        array = context.make_array(signature.args[0])(context, builder, array)
        pointer = cgutils.get_item_pointer(context, builder, signature.args[0], array,
                                           [context.get_constant(types.intp, 0)])
        amount = context.cast(builder, amount, signature.args[1], types.int64)
        return builder.atomic_rmw("add", pointer, amount, "seq_cst")

    return types.int64(counter, value), codegen
