"""The one place the compiled evaluator reaches below numba's public API:
LLVM's non-temporal store and a fence, as numba ``intrinsic``s built with
``numba.core.cgutils`` and llvmlite. The streaming writer of large FK
results uses them (the core benchmark's "streaming stores" rows; thresholds
in ``finite_screw.settings``).
"""

from __future__ import annotations

import numba
from numba.extending import intrinsic



@intrinsic
def _stream_store(typingctx, flat, index, value):
    """``flat[index] = value`` (a C-contiguous float64 array, no bounds check)
    as a non-temporal store (LLVM ``!nontemporal``: MOVNTI on x86-64, as a
    64-bit integer, the width SSE2 streams from a register). Kept because the
    core bench's streaming row earns it (module docstring)."""
    from llvmlite import ir
    from numba.core import cgutils

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, sig.args[0], ary, [args[1]])
        i64 = ir.IntType(64)
        store = builder.store(builder.bitcast(args[2], i64), builder.bitcast(ptr, i64.as_pointer()))
        store.set_metadata("nontemporal", builder.module.add_metadata([ir.IntType(32)(1)]))
        return context.get_dummy_value()
    return numba.types.void(flat, index, value), codegen


@intrinsic
def _store_fence(typingctx):
    """A full fence: streaming stores are weakly ordered, so each kernel range
    ends with one before its thread reports done (MFENCE on x86)."""
    def codegen(context, builder, sig, args):
        builder.fence("seq_cst")
        return context.get_dummy_value()
    return numba.types.void(), codegen

