"""The FK and Jacobian kernels as C callbacks, for the evaluator's C call
path (``finite_screw/evaluators/_fastcall.c``; ``NumbaEvaluator(model,
fastcall=False)`` goes through numba's dispatcher instead, as an install
built without a C compiler does). The core benchmark's "C call path" rows
measure it.
"""

from __future__ import annotations

import numba
from numba import float64, int64

from .kernels import _fk_serial, _jacobian_serial
from .layout import _BLOCKS, _FASTMATH, _H_BLOCKS, _H_K, _H_L, _H_N, _H_NQ, _H_NV, _NP, BLOCK_MIN_BATCH, _jit

# (``_fastcall.c``): ``status = kernel(q, B, m, out)`` on raw pointers, every
# size read from the packed array's header. numba.cfunc is public API; its
# ``address`` is the function pointer. They call the compiled serial entry
# points (no second compilation of the kernels: that doubled the cold start).
_PTR = numba.types.CPointer(float64)
_C_SIGNATURE = int64(_PTR, int64, _PTR, _PTR)


@_jit
def _model_at(m_ptr):
    """The packed model array behind ``m_ptr``: its header row gives its rows."""
    head = numba.carray(m_ptr, (_NP,))
    return numba.carray(m_ptr, (1 + int(head[_H_N]) + int(head[_H_L]), _NP))


@numba.cfunc(_C_SIGNATURE, cache=True, fastmath=_FASTMATH, error_model="numpy")
def _fk_c(q_ptr, B, m_ptr, out_ptr):
    """``_fk_serial`` for a C-ordered ``q (B, nq)`` and a new ``out (B, K, 4, 4)``."""
    m = _model_at(m_ptr)
    Q = numba.carray(q_ptr, (B, int(m[0, _H_NQ])))
    out = numba.carray(out_ptr, (B, int(m[0, _H_K]), 4, 4))
    return _fk_serial(Q, m, out, _BLOCKS if B >= BLOCK_MIN_BATCH and m[0, _H_BLOCKS] != 0.0 else 0)


@numba.cfunc(_C_SIGNATURE, cache=True, fastmath=_FASTMATH, error_model="numpy")
def _jacobian_c(q_ptr, B, m_ptr, out_ptr):
    """``_jacobian_serial`` for a C-ordered ``q (B, nq)`` and a new ``out (B, 6, nv)``."""
    m = _model_at(m_ptr)
    Q = numba.carray(q_ptr, (B, int(m[0, _H_NQ])))
    out = numba.carray(out_ptr, (B, 6, int(m[0, _H_NV])))
    return _jacobian_serial(Q, m, out, _BLOCKS if B >= BLOCK_MIN_BATCH and m[0, _H_BLOCKS] != 0.0 else 0)

