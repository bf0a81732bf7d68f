"""The compiled evaluator's data layout and compile options (docs/model.md).

A model is packed, per plan, into one float64 array of ``_NP`` columns: a
header row ``(N, L, reference, polynomial sin/cos, blocks, nq, nv, K)``,
the per-node parameters ``P (N rows: mult, offset, xi (6), M[:3, :4] (12,
row-major), K (8, homogeneous), K^-1 (8))``, then the plan ``(L rows:
node, parent row, kind, q index, v index, slot, row)``.

A *plan* (the one meaning of the word in this package) is the list of nodes
one evaluation visits, parents first: ``kind`` FIXED for a node without a
coordinate; ``slot`` its output index, or -1. ``row`` is where the node's
screw is kept: its own index, or for a fixed joint its parent's row;
``parent row`` is the parent's row, or N (a row holding the identity) at
the root. The plan of ``forward_kinematics(frames=...)`` holds only the
frames asked for and their ancestors; the plan of a Jacobian the frame's
*path* (its ancestors, root first), the frame last. Integers are held as
floats (exact). The packed arrays are never written after packing, so
threads share them.
"""

from __future__ import annotations

import numba
import numpy as np

from ...model import FIXED, REFERENCES, Model
from ...screw import FiniteScrew

__all__ = ["LANES", "BLOCK_MIN_BATCH", "SINCOS_LIMIT", "pack", "pack_parameters", "make_plan"]

#: Configurations evaluated together in one SIMD block.
LANES = 32
#: Batches at least this large go through the tree in lane blocks; smaller
#: ones one configuration at a time, in registers.
BLOCK_MIN_BATCH = 8
#: The polynomial sin/cos is used for |x| below this; libm beyond (its reduction would lose digits).
SINCOS_LIMIT = 1e5

# Columns of a packed row: P's, and the plan's.
_MULT, _OFFSET, _XI, _M, _K, _KINV = 0, 1, 2, 8, 20, 28
_NP = 36
_NODE, _PARENT, _KIND, _QI, _VI, _SLOT, _ROW = 0, 1, 2, 3, 4, 5, 6
# Header columns.
_H_N, _H_L, _H_REF, _H_POLY, _H_BLOCKS, _H_NQ, _H_NV, _H_K = 0, 1, 2, 3, 4, 5, 6, 7
# Status codes the kernels return (any non-zero: bad input).
_OK, _NONFINITE, _ZERO_QUATERNION = 0, 1, 2
# The batch kernels' mode bits.
_STREAM, _BLOCKS, _FRAME_MAJOR = 1, 2, 4
# Rows of a block's scratch S: cos, 2 sin, a joint value (3), the frame's pose (12), a Jacobian column (6).
_SC, _POSE, _COL, _NS = 0, 3, 15, 21
_REF_CODE = {name: i for i, name in enumerate(REFERENCES)}  # world 0, local 1, local_world_aligned 2
_FLOAT64 = np.dtype(np.float64)

# FMA contraction only: every other IEEE rule stays (NaN and inf tests, the
# order of the additions). A fused multiply-add rounds once instead of twice.
_FASTMATH = {"contract"}


def _jit(fn):
    """A helper, inlined into its caller before typing (no call per node).
    ``error_model="numpy"``: a division is IEEE (no zero test), so loops vectorize."""
    return numba.njit(cache=True, fastmath=_FASTMATH, error_model="numpy", inline="always")(fn)


def _jit_block(fn):
    """A helper the block loops call (not inlined: keeps the per-lane loops
    separate functions that LLVM vectorizes one by one)."""
    return numba.njit(cache=True, fastmath=_FASTMATH, error_model="numpy", nogil=True)(fn)


def _kernel(signature, nogil=True):
    """An entry point for exactly one signature (compiled once, cached on disk).
    Batch kernels release the GIL (``evaluator`` module docstring); the
    one-configuration kernels keep it (``nogil=False``): they take well under
    a microsecond, of which releasing and taking the GIL back would be a
    noticeable share."""
    def wrap(fn):
        return numba.njit(signature, cache=True, fastmath=_FASTMATH, error_model="numpy", nogil=nogil)(fn)
    return wrap


def _jit_loop(fn):
    """A loop helper that keeps the GIL released and is inlined (the second order's per-configuration code)."""
    return numba.njit(cache=True, nogil=True, error_model="numpy", inline="always", fastmath=_FASTMATH)(fn)


def _jit_kernel(fn):
    """A second-order batch kernel: compiled on first call per signature, GIL released."""
    return numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=_FASTMATH)(fn)


# ---------------------------------------------------------------------- packing a Model


def pack_parameters(model: Model) -> np.ndarray:
    """The per-node parameters ``P (N, _NP)`` (module docstring)."""
    N = model.n_nodes
    P = np.zeros((N, _NP))
    P[:, _MULT] = model.mult
    P[:, _OFFSET] = model.offset
    P[:, _XI:_XI + 6] = model.xi
    P[:, _M:_M + 12] = model.M[:, :3, :4].reshape(N, 12)
    K = FiniteScrew.from_matrix(model.K)
    P[:, _K:_K + 8] = K.homogeneous
    P[:, _KINV:_KINV + 8] = K.inverse().homogeneous
    return P


def make_plan(model: Model, nodes, slots: bool) -> np.ndarray:
    """The plan rows ``(L, 7)`` of ``nodes`` and their ancestors, parents
    first; with ``slots``, node ``nodes[s]`` is written to output slot s."""
    N = model.n_nodes
    nodes = np.asarray(nodes, dtype=np.int64)
    needed = np.flatnonzero(model.ancestors[nodes].any(axis=0)) if len(nodes) else np.zeros(0, np.int64)
    plan = np.empty((len(needed), 7), dtype=np.int64)
    plan[:, _NODE] = needed
    plan[:, _KIND] = np.where(model.q_index[needed] < 0, FIXED, model.kind[needed])
    plan[:, _QI] = model.q_index[needed]
    plan[:, _VI] = model.v_index[needed]
    plan[:, _SLOT] = -1
    row = {-1: N}  # node -> the row of its screw; the root's parent: the identity
    for r, i in enumerate(needed):
        parent = int(model.parent[i])
        plan[r, _PARENT] = row[parent]
        row[int(i)] = plan[r, _ROW] = row[parent] if plan[r, _KIND] == FIXED else int(i)
    if slots:
        where = {int(n): r for r, n in enumerate(needed)}
        for s, n in enumerate(nodes):
            plan[where[int(n)], _SLOT] = s
    return plan


def pack(P: np.ndarray, plan: np.ndarray, *, nq: int, nv: int, K: int = 0, reference: int = 0,
         poly: bool = True, blocks: bool = True) -> np.ndarray:
    """One float64 array for the kernels: header, ``P``, the plan (module docstring)."""
    N, L = P.shape[0], plan.shape[0]
    m = np.zeros((1 + N + L, _NP))
    m[0, [_H_N, _H_L, _H_REF, _H_POLY, _H_BLOCKS, _H_NQ, _H_NV, _H_K]] = N, L, reference, poly, blocks, nq, nv, K
    m[1:1 + N] = P
    m[1 + N:, :plan.shape[1]] = plan
    return m  # shared by threads: never written after packing



@_jit
def _unpack(m):
    """``(P, plan)`` views of a packed model array (module docstring)."""
    N, L = int(m[0, _H_N]), int(m[0, _H_L])
    return m[1:1 + N], m[1 + N:1 + N + L]


@_jit
def _row(A, i, start, n):
    """``A[i, start:start+n]`` as a tuple (n = 6, 8 or 12)."""
    if n == 6:
        return (A[i, start], A[i, start + 1], A[i, start + 2], A[i, start + 3], A[i, start + 4], A[i, start + 5])
    if n == 8:
        return (A[i, start], A[i, start + 1], A[i, start + 2], A[i, start + 3],
                A[i, start + 4], A[i, start + 5], A[i, start + 6], A[i, start + 7])
    return (A[i, start], A[i, start + 1], A[i, start + 2], A[i, start + 3],
            A[i, start + 4], A[i, start + 5], A[i, start + 6], A[i, start + 7],
            A[i, start + 8], A[i, start + 9], A[i, start + 10], A[i, start + 11])
