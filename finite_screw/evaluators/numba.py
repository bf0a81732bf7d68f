"""The compiled evaluator: forward kinematics and frame Jacobians compiled with numba.

It evaluates exactly the math of the numpy reference
(``finite_screw/evaluators/numpy.py``) over a :class:`~finite_screw.model.Model`
(docs/model.md), node by node in topological order:

- FK: ``h_chain[n] = h_joint(n) △ h_chain[parent]`` (the homogeneous
  triangle product of Eq. 13, docs/conventions.md; the chain ``S_n △ ... △
  S_1`` of docs/chains.md), ``T_world_n = T(h_chain[n]) @ M_n``;
- Jacobian: the derivative law (Eq. 22-25, docs/jacobians.md) re-based at the
  current pose: the column of a 1-DoF joint at node n is ``mult_n
  Ad_{h_chain[parent]} xi_n``; a multi-DoF joint's columns (floating, planar,
  ball) are its local basis (``model.BASIS``) moved by its motion frame
  ``T(K △ h_chain[n])``; then expressed in ``world``, ``local`` or
  ``local_world_aligned``.

Frames are the model's visible nodes (``model.frame_node``); hidden nodes are
computed (they carry the chain) but never written out.

They differ from the numpy path only in rounding (1e-15 typical; the tests
hold them to 1e-13 on every example-robot-data robot), through shortcuts that
change no value beyond it:

- a fixed joint's factor is the identity, whose product is the parent itself,
  exactly: its node shares the parent's screw (nothing computed);
- a 1-DoF joint's screw ``(cos, 2 sin xi_w, 0, 2 sin xi_v)`` is linear in
  ``(cos, 2 sin)``, so its product with the parent is ``cos h + 2 sin (xi △'
  h)`` (``_joint_product``: the zero terms of ``_product`` dropped);
- the chain is not renormalised after each product: the norm ``w^2 + |a|^2/4``
  is multiplicative (a quaternion's), so a product of unit screws is unit to
  rounding, ``n2 = 1 + d`` with ``|d|`` a few ulps per product; ``_pose``
  divides by ``n2`` as ``2 - n2`` (exact to ``O(d^2) ~ 1e-30``). Normalising
  every product would sit on the chain's critical path;
- multiply-adds may be fused (``fastmath={"contract"}``: one rounding instead
  of two; no other IEEE rule is relaxed, so NaN and inf tests hold).

What stays because ``finite-screw bench`` (the core suite's A/B rows, each
alternated with the plain variant built from this same source) measures it
paying off, and the switch that turns it off for that row:

- **lane blocks** (``blocks=False``: one configuration at a time):
  configurations go through the tree ``LANES`` at a time, each quantity
  stored lane-last, so that LLVM turns every per-node loop over the lanes
  into SIMD code; used from ``BLOCK_MIN_BATCH`` configurations up;
- **a polynomial sin/cos** (``sincos="libm"``: ``math.sin``, ``math.cos``):
  ``_sincos``, one branch-free evaluation for both, so that the loop over
  lanes vectorizes (libm's are two scalar calls);
- **streaming stores** for FK results of ``STREAM_MIN_BYTES`` or more
  (``stream=False``): they skip reading each cache line before overwriting
  it, but lose where the kernel has just zeroed a fresh page, so not into our
  own arrays above ``FRESH_PAGES_BYTES`` (``stream="always"``). This, and
  only this, reaches below numba's public API: an ``intrinsic`` built with
  ``numba.core.cgutils`` and llvmlite;
- **a C call path for small calls** (``fastcall=False``: through numba's
  dispatcher, as on an install built without a C compiler): the two kernels
  are also compiled as C callbacks (``numba.cfunc``, ``_fk_c`` and
  ``_jacobian_c``), and ``_fastcall.c`` (the package's one C extension, built
  by setup.py where a compiler is found; no kinematics in it) calls them:
  ``Kernel`` does the checks, the allocation and the call of one
  configuration ``(nq,)`` or a small batch in C, and ``Lean`` is
  ``forward_kinematics`` / ``jacobian`` themselves, picking the Kernel of
  the call's frame and reference, and passing every other call to the
  Python methods (``robot_calls``: the same for a Robot's own methods, so
  that its layer adds no Python frame either). For one configuration,
  numba's dispatch and the Python around it cost more than the kinematics.
- **two threads for a large batch** (``threads=False``: the calling thread
  alone): FK results of ``SPLIT_MIN_BYTES`` or more are computed by the
  caller and one helper thread (``_fk_split``), which take chunks of whole
  lane blocks in turn (shrinking towards the end), each a call of the
  serial kernel on its rows (``_fk_part``), so the bits are the serial call's. Plain
  Python threads, not numba's: an idle helper sleeps (OpenMP's threads
  spin), and a descheduled thread holds the call up by a small chunk, not
  by half the batch.

What went, because the same bench (alternating repeats, panda, on the
shared development machine) showed no 15% gain: calling the compiled entry
points past numba's type dispatch (a dispatcher internal; 1.11x at one
configuration's FK, 0.95x its Jacobian, 1.07x at B = 2), numba's threads
(``prange``; 0.01x-0.09x at B = 1e3 and 1e4 on a loaded machine, where one
descheduled thread stalls the whole call; ``_fk_split`` replaces them), a
scratch buffer shared between calls (unsafe without the GIL; one allocation per call instead),
and taking batches of B < ``BLOCK_MIN_BATCH`` through the one-configuration
kernels (a second signature, no mode argument: 1.12-1.14x at B = 1,
1.08-1.10x at B = 2, kernel calls timed side by side).

Calls. One configuration ``(nq,)`` and small ``(B, nq)`` batches of a
C-contiguous float64 array, without ``out=`` or ``frames=``, take lean paths
(a few checks, one allocation, one kernel call: ``NumbaEvaluator._lean``);
everything else takes the general one, which converts and checks. Every call
runs on the calling thread, except FK of a large batch (``_fk_split``: the
caller and one helper). To use more cores, call from several threads (the
batch kernels release the GIL), e.g. one chunk of ``q`` each.

Threads. Nothing is shared and mutable: every call allocates its own scratch,
the packed model arrays are never written, and an evaluator's plan caches
only grow (a plan is a pure function of its key). The batch kernels release
the GIL (``nogil``), so threads calling one robot, or several, run them side
by side (the one-configuration kernels keep it: they are too short for it to
pay). The helper thread of ``_fk_split`` serves one call at a time; a call
that finds it busy runs all its chunks itself.

Output layout. FK writes ``(B, K, 4, 4)``, or with ``mode & _FRAME_MAJOR``
(a caller's frame-major ``out=``: the torch path, pytorch-kinematics'
layout) ``(K, B, 4, 4)``: the same write loop with other strides, in the
order of the output's memory. Frame-major, a lane block's poses of one
frame are one contiguous run, written frame by frame: a configuration's K
poses at a time would interleave K runs, which streaming stores pay for most.

Layout. A model is packed, per plan, into one float64 array of ``_NP``
columns: a header row ``(N, L, reference, polynomial sin/cos, blocks)``, the
per-node parameters ``P (N rows: mult, offset, xi (6), M[:3, :4] (12,
row-major), K (8, homogeneous), K^-1 (8))``, then the plan ``(L rows: node,
parent row, kind, q index, v index, slot, row)``: the nodes to evaluate,
parents first (``kind`` FIXED for a node without a coordinate; ``slot`` its
output index, or -1). ``row`` is where the node's screw is kept: its own
index, or for a fixed joint its parent's row; ``parent row`` is the parent's
row, or N (a row holding the identity) at the root. The plan of
``forward_kinematics(frames=...)`` holds only the frames asked for and their
ancestors; the plan of a Jacobian the frame's path to the root, the frame
last. Integers are held as floats (exact).

numba is optional (``pip install 'finite-screw[fast]'``); this module is
imported only when the numba backend is picked.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from numba import float64, int64
from numba.extending import intrinsic

from .._vec import as_float_array
from ..errors import InvalidInputError
from ..model import BALL, FIXED, FLOATING, PLANAR, PRISMATIC, REFERENCES, REVOLUTE, Model, check_reference
from ..screw import FiniteScrew
from ..settings import _SMALL_BYTES, check_out, check_output_bytes, frames_first

try:  # the C call path of the lean calls (setup.py builds it where a C compiler is found)
    from . import _fastcall
except ImportError:  # pragma: no cover - built without a compiler: numba's dispatcher instead
    _fastcall = None

__all__ = ["NumbaEvaluator", "LANES", "BLOCK_MIN_BATCH", "STREAM_MIN_BYTES", "FRESH_PAGES_BYTES",
           "SINCOS_LIMIT", "SPLIT_MIN_BYTES", "SPLIT_CHUNK", "MAX_THREADS"]

#: Configurations evaluated together in one SIMD block.
LANES = 32
#: Batches at least this large go through the tree in lane blocks; smaller
#: ones one configuration at a time, in registers.
BLOCK_MIN_BATCH = 8
#: FK results of at least this many bytes are written with streaming
#: (non-temporal) stores: a result this large leaves the caches anyway.
STREAM_MIN_BYTES = 8 * 2**20
#: ... except into an array of ours larger than this: glibc serves such
#: allocations as fresh pages (above its largest mmap threshold, 32 MiB on
#: 64-bit, mallopt(3)), which the kernel zeroes as they are first touched,
#: just before our store: still in cache, where ordinary stores are cheaper.
#: A caller's ``out=`` array streams at any size from ``STREAM_MIN_BYTES``.
FRESH_PAGES_BYTES = 32 * 2**20
#: ``_sincos`` is used for |x| below this; libm beyond (its reduction would lose digits).
SINCOS_LIMIT = 1e5
#: FK results of at least this many bytes are computed by the calling thread
#: and a helper thread together (``_fk_split``; panda: B >= about 5000). On
#: panda the split gained 1.36x at B = 4000 on a quiet machine, lost 10-20% at
#: B = 1000-3000 (quiet or loaded): the threshold sits above those ...
SPLIT_MIN_BYTES = 8 * 2**20
#: ... which take chunks of at least this many configurations in turn (a
#: multiple of LANES: each chunk's lane blocks are the serial call's, hence
#: its bits) ...
SPLIT_CHUNK = 8 * LANES
#: ... with at most this many threads, the caller's included (measured on
#: two cores only).
MAX_THREADS = 2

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
    Batch kernels release the GIL (module docstring); the one-configuration
    kernels keep it (``nogil=False``): they take well under a microsecond,
    of which releasing and taking the GIL back would be a noticeable share."""
    def wrap(fn):
        return numba.njit(signature, cache=True, fastmath=_FASTMATH, error_model="numpy", nogil=nogil)(fn)
    return wrap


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


# ---------------------------------------------------------------------- sin and cos

# Cody-Waite reduction by pi/2 (fdlibm's constants: _PIO2_1 has 33 bits, so
# n * _PIO2_1 is exact for |n| < 2^20) and the fdlibm / musl minimax kernels
# on [-pi/4, pi/4].
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_1T = 6.07710050650619224932e-11
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@_jit
def _sincos(x):
    """``(sin x, cos x)``, within about an ulp for ``|x| < SINCOS_LIMIT``.

    One evaluation for both, and no branch, so that a loop over lanes
    vectorizes (libm's ``sin`` and ``cos`` are two scalar calls)."""
    fn = math.floor(x * _INV_PIO2 + 0.5)
    r = (x - fn * _PIO2_1) - fn * _PIO2_1T  # x - n pi/2, in [-pi/4, pi/4]
    z = r * r
    w = z * z
    s = r + z * r * (_S1 + z * (_S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)))
    hz = 0.5 * z
    one_hz = 1.0 - hz
    c = one_hz + (((1.0 - one_hz) - hz) + z * (z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))))
    # The quadrant n: sin x = (s, c, -s, -c)[n % 4], cos x = (c, -s, -c, s)[n % 4],
    # as selects and exact sign flips.
    n = int(fn)
    sin = (c if n & 1 else s) * (-1.0 if n & 2 else 1.0)
    cos = (s if n & 1 else c) * (-1.0 if (n + 1) & 2 else 1.0)
    return sin, cos


@_jit
def _sincos_half(x, poly):
    """``(cos(x/2), 2 sin(x/2))`` of one joint value: ``_sincos`` when ``poly``
    and ``|x/2| < SINCOS_LIMIT``, else libm."""
    half = x / 2
    if poly and abs(half) < SINCOS_LIMIT:
        s, c = _sincos(half)
        return c, 2 * s
    return math.cos(half), 2 * math.sin(half)


@_jit
def _sincos_lanes(x, nb, S, poly):
    """Rows _SC, _SC+1 of S: ``cos`` and ``2 sin`` of ``x[:nb] / 2``. Two
    loops, not one testing ``poly`` per lane, so that each vectorizes."""
    if not poly:
        for b in range(nb):
            S[_SC * LANES + b] = math.cos(x[b] / 2)
            S[(_SC + 1) * LANES + b] = 2 * math.sin(x[b] / 2)
        return
    big = 0
    for b in range(nb):
        s, c = _sincos(x[b] / 2)
        S[_SC * LANES + b] = c
        S[(_SC + 1) * LANES + b] = 2 * s
        big += 0 if abs(x[b] / 2) < SINCOS_LIMIT else 1
    if big:
        for b in range(nb):
            half = x[b] / 2
            if not abs(half) < SINCOS_LIMIT:
                S[_SC * LANES + b] = math.cos(half)
                S[(_SC + 1) * LANES + b] = 2 * math.sin(half)


# ---------------------------------------------------------------------- the algebra on scalars
# A homogeneous screw H = (w, a, c, b) is an 8-tuple of floats, so that it
# lives in registers: no temporaries per node.


@_jit
def _product(h1, h2):
    """Homogeneous triangle product ``h1 △ h2``, h1 applied first (Eq. 13,
    docs/conventions.md); the same expression, term for term, as ``screw._product``."""
    w1, ax1, ay1, az1, c1, bx1, by1, bz1 = h1
    w2, ax2, ay2, az2, c2, bx2, by2, bz2 = h2
    w = w1 * w2 - (ax1 * ax2 + ay1 * ay2 + az1 * az2) / 4
    ax = w2 * ax1 + w1 * ax2 - 0.5 * (ay1 * az2 - az1 * ay2)
    ay = w2 * ay1 + w1 * ay2 - 0.5 * (az1 * ax2 - ax1 * az2)
    az = w2 * az1 + w1 * az2 - 0.5 * (ax1 * ay2 - ay1 * ax2)
    c = w2 * c1 + w1 * c2 - ((ax1 * bx2 + ay1 * by2 + az1 * bz2) + (ax2 * bx1 + ay2 * by1 + az2 * bz1)) / 4
    # a1 x b2 + b1 x a2
    kx = (ay1 * bz2 - az1 * by2) + (by1 * az2 - bz1 * ay2)
    ky = (az1 * bx2 - ax1 * bz2) + (bz1 * ax2 - bx1 * az2)
    kz = (ax1 * by2 - ay1 * bx2) + (bx1 * ay2 - by1 * ax2)
    bx = w2 * bx1 + w1 * bx2 - 0.5 * kx + c2 * ax1 + c1 * ax2
    by = w2 * by1 + w1 * by2 - 0.5 * ky + c2 * ay1 + c1 * ay2
    bz = w2 * bz1 + w1 * bz2 - 0.5 * kz + c2 * az1 + c1 * az2
    return (w, ax, ay, az, c, bx, by, bz)


@_jit
def _joint_product(c, s2, xi, h2):
    """``h_joint △ h2`` for a 1-DoF joint's screw ``h_joint = (c, s2 xi_w, 0,
    s2 xi_v)`` (Eq. 3 in homogeneous form; a prismatic joint: ``c = 1``,
    ``s2 = x``, ``xi_w = 0``). The product is bilinear and ``h_joint`` is
    linear in ``(c, s2)``, so it is ``c h2 + s2 (xi △' h2)``, where ``△'``
    is ``_product`` with ``h1 = (0, xi_w, 0, xi_v)``: the zero terms are
    dropped (about half the multiplications of ``_product``)."""
    x0, x1, x2, x3, x4, x5 = xi
    w2, ax2, ay2, az2, c2, bx2, by2, bz2 = h2
    dw = -(x0 * ax2 + x1 * ay2 + x2 * az2) / 4
    dax = w2 * x0 - 0.5 * (x1 * az2 - x2 * ay2)
    day = w2 * x1 - 0.5 * (x2 * ax2 - x0 * az2)
    daz = w2 * x2 - 0.5 * (x0 * ay2 - x1 * ax2)
    dc = -((x0 * bx2 + x1 * by2 + x2 * bz2) + (ax2 * x3 + ay2 * x4 + az2 * x5)) / 4
    kx = (x1 * bz2 - x2 * by2) + (x4 * az2 - x5 * ay2)  # xi_w x b2 + xi_v x a2
    ky = (x2 * bx2 - x0 * bz2) + (x5 * ax2 - x3 * az2)
    kz = (x0 * by2 - x1 * bx2) + (x3 * ay2 - x4 * ax2)
    dbx = w2 * x3 - 0.5 * kx + c2 * x0
    dby = w2 * x4 - 0.5 * ky + c2 * x1
    dbz = w2 * x5 - 0.5 * kz + c2 * x2
    return (c * w2 + s2 * dw, c * ax2 + s2 * dax, c * ay2 + s2 * day, c * az2 + s2 * daz,
            c * c2 + s2 * dc, c * bx2 + s2 * dbx, c * by2 + s2 * dby, c * bz2 + s2 * dbz)


@_jit
def _normalize(h):
    """``screw._normalize``: scale to ``w^2 + |a|^2/4 = 1``, project onto ``w c + a.b/4 = 0``.

    Applied where a screw is built from several factors (a multi-DoF joint's
    ``K G(q) K^-1``). Those are unit to rounding, so ``n2 = 1 + d`` with
    ``|d|`` a few ulps, and ``1/sqrt(n2) = 1.5 - n2/2`` (one Newton step from
    1) to ``O(d^2) ~ 1e-31``: the same scale without a square root and a division."""
    w, ax, ay, az, c, bx, by, bz = h
    s = 1.5 - 0.5 * (w * w + (ax * ax + ay * ay + az * az) / 4)
    # The constraint w c + a.b/4 of the scaled screw is s^2 times that of h:
    # computed from h, it does not wait for s.
    k = (s * s) * (w * c + (ax * bx + ay * by + az * bz) / 4)
    w, ax, ay, az, c, bx, by, bz = w * s, ax * s, ay * s, az * s, c * s, bx * s, by * s, bz * s
    return (w, ax, ay, az, c - k * w, bx - k * ax, by - k * ay, bz - k * az)


@_jit
def _pose(h):
    """``FiniteScrew.as_matrix`` (H -> T, docs/conventions.md): ``R`` row-major (9) and ``p`` (3)."""
    w, ax, ay, az, c, bx, by, bz = h
    s = 2.0 - (w * w + (ax * ax + ay * ay + az * az) / 4)  # 1 / n2 for a unit screw (see _normalize)
    # R = I + (w [a] + [a]^2 / 2) / n2, with [a]^2 = a a^T - |a|^2 I.
    xx, yy, zz = ax * ax, ay * ay, az * az
    xy, xz, yz = ax * ay, ax * az, ay * az
    R = (1.0 - 0.5 * (yy + zz) * s, (-w * az + 0.5 * xy) * s, (w * ay + 0.5 * xz) * s,
         (w * az + 0.5 * xy) * s, 1.0 - 0.5 * (xx + zz) * s, (-w * ax + 0.5 * yz) * s,
         (-w * ay + 0.5 * xz) * s, (w * ax + 0.5 * yz) * s, 1.0 - 0.5 * (xx + yy) * s)
    # p = (w b - c a + a x b / 2) / n2
    p = ((w * bx - c * ax + 0.5 * (ay * bz - az * by)) * s,
         (w * by - c * ay + 0.5 * (az * bx - ax * bz)) * s,
         (w * bz - c * az + 0.5 * (ax * by - ay * bx)) * s)
    return R, p


@_jit
def _times_M(R, p, M):
    """``[R p] @ M`` for a 3x4 ``M`` (row-major 12-tuple): ``(R M_R, R M_p + p)``."""
    R0, R1, R2, R3, R4, R5, R6, R7, R8 = R
    M0, M1, M2, M3, M4, M5, M6, M7, M8, M9, M10, M11 = M
    Rf = (R0 * M0 + R1 * M4 + R2 * M8, R0 * M1 + R1 * M5 + R2 * M9, R0 * M2 + R1 * M6 + R2 * M10,
          R3 * M0 + R4 * M4 + R5 * M8, R3 * M1 + R4 * M5 + R5 * M9, R3 * M2 + R4 * M6 + R5 * M10,
          R6 * M0 + R7 * M4 + R8 * M8, R6 * M1 + R7 * M5 + R8 * M9, R6 * M2 + R7 * M6 + R8 * M10)
    pf = (R0 * M3 + R1 * M7 + R2 * M11 + p[0], R3 * M3 + R4 * M7 + R5 * M11 + p[1],
          R6 * M3 + R7 * M7 + R8 * M11 + p[2])
    return Rf, pf


@_jit
def _moved(R, p, tw):
    """``Ad`` of a twist ``(w; v)`` by ``(R, p)``: ``(R w; R v + p x R w)`` (docs/jacobians.md)."""
    wx, wy, wz, vx, vy, vz = tw
    Wx = R[0] * wx + R[1] * wy + R[2] * wz
    Wy = R[3] * wx + R[4] * wy + R[5] * wz
    Wz = R[6] * wx + R[7] * wy + R[8] * wz
    Vx = R[0] * vx + R[1] * vy + R[2] * vz + (p[1] * Wz - p[2] * Wy)
    Vy = R[3] * vx + R[4] * vy + R[5] * vz + (p[2] * Wx - p[0] * Wz)
    Vz = R[6] * vx + R[7] * vy + R[8] * vz + (p[0] * Wy - p[1] * Wx)
    return (Wx, Wy, Wz, Vx, Vy, Vz)


@_jit
def _expressed(ref, Rf, pf, tw):
    """A space twist ``(w; v)`` as a Jacobian column, rows ``(v; w)`` in ``ref``
    (the numpy ``express``, docs/jacobians.md): as is (world); ``v + w x p``
    the frame origin's velocity (local_world_aligned); that and ``w`` rotated
    by ``R^T`` (local)."""
    wx, wy, wz, vx, vy, vz = tw
    if ref == 0:
        return (vx, vy, vz, wx, wy, wz)
    vx, vy, vz = vx + (wy * pf[2] - wz * pf[1]), vy + (wz * pf[0] - wx * pf[2]), vz + (wx * pf[1] - wy * pf[0])
    if ref == 2:
        return (vx, vy, vz, wx, wy, wz)
    return (Rf[0] * vx + Rf[3] * vy + Rf[6] * vz, Rf[1] * vx + Rf[4] * vy + Rf[7] * vz,
            Rf[2] * vx + Rf[5] * vy + Rf[8] * vz, Rf[0] * wx + Rf[3] * wy + Rf[6] * wz,
            Rf[1] * wx + Rf[4] * wy + Rf[7] * wz, Rf[2] * wx + Rf[5] * wy + Rf[8] * wz)


@_jit
def _basis_twist(kind, j, R, t):
    """Velocity j of a multi-DoF joint as a space twist: row j of its local
    basis (``model.BASIS``: floating: translations e_0..e_2 then rotations;
    planar: translations e_0, e_1, rotation e_2; ball: rotations e_0..e_2)
    moved by the motion frame's pose (R, t): (0; R e_k) for a translation
    along e_k, (R e_k; t x R e_k) for a rotation about it."""
    if kind == FLOATING:
        rotation, e_k = j >= 3, j % 3
    elif kind == PLANAR:
        rotation, e_k = j == 2, j
    else:  # BALL
        rotation, e_k = True, j
    Wx, Wy, Wz = R[e_k], R[3 + e_k], R[6 + e_k]
    if rotation:
        return (Wx, Wy, Wz, t[1] * Wz - t[2] * Wy, t[2] * Wx - t[0] * Wz, t[0] * Wy - t[1] * Wx)
    return (0.0, 0.0, 0.0, Wx, Wy, Wz)


@_jit
def _rigid_h(px, py, pz, q0, qx, qy, qz):
    """Homogeneous screw of a translation p and unit quaternion (q0, qv):
    ``(q0, 2 qv, -p.qv / 2, q0 p + p x qv)`` (the numpy ``_rigid_h``)."""
    return (q0, 2 * qx, 2 * qy, 2 * qz, -0.5 * (px * qx + py * qy + pz * qz),
            q0 * px + (py * qz - pz * qy), q0 * py + (pz * qx - px * qz), q0 * pz + (px * qy - py * qx))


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


@_jit
def _multi_dof_h(q, k, P, i, kind, poly):
    """``(h, status)``: a multi-DoF joint's screw ``K G(q) K^-1`` (the numpy
    ``joint_h``), from its coordinates ``q[k:]``."""
    status = _OK
    if kind == PLANAR:  # [x y theta]: a rotation theta about z, then the translation (x, y)
        c, s2 = _sincos_half(q[k + 2], poly)
        G = _rigid_h(q[k], q[k + 1], 0.0, c, 0.0, 0.0, s2 / 2)
    else:  # floating [x y z qx qy qz qw], ball [qx qy qz qw]
        e = k + 3 if kind == FLOATING else k
        qx, qy, qz, qw = q[e], q[e + 1], q[e + 2], q[e + 3]
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if not norm >= 1e-12:
            status = _ZERO_QUATERNION
            norm = 1.0
        s = 1.0 / norm
        if kind == FLOATING:
            G = _rigid_h(q[k], q[k + 1], q[k + 2], qw * s, qx * s, qy * s, qz * s)
        else:
            G = _rigid_h(0.0, 0.0, 0.0, qw * s, qx * s, qy * s, qz * s)
    return _normalize(_product(_product(_row(P, i, _KINV, 8), G), _row(P, i, _K, 8))), status


# ---------------------------------------------------------------------- one configuration, in registers


@_jit
def _unpack(m):
    """``(P, plan)`` views of a packed model array (module docstring)."""
    N, L = int(m[0, _H_N]), int(m[0, _H_L])
    return m[1:1 + N], m[1 + N:1 + N + L]


@_jit
def _scratch_one(N, L):
    """One configuration's screws (N rows and the identity, row N) and, in
    the rows after, each plan row's ``(cos, 2 sin)``: one allocation."""
    H = np.empty((N + 1 + L, 8))
    H[N, :] = 0.0
    H[N, 0] = 1.0
    return H, H[N + 1:]


@_jit
def _chain_one(q, plan, P, H, CS, poly):
    """``h_chain`` of every plan node for one configuration ``q (nq,)`` into
    the rows of H the plan names (not renormalised: module docstring); a
    status code. The same helpers in the same order as ``_chain_block``,
    hence the same bits."""
    for k in range(q.shape[0]):
        if not abs(q[k]) < np.inf:
            return _NONFINITE
    status = _OK
    # The joints' (cos, 2 sin) first: independent of each other, they then
    # stay off the chain's critical path (the products along the tree).
    for r in range(plan.shape[0]):
        i, kind = int(plan[r, _NODE]), int(plan[r, _KIND])
        if kind == REVOLUTE or kind == PRISMATIC:
            x = P[i, _MULT] * q[int(plan[r, _QI])] + P[i, _OFFSET]
            if kind == REVOLUTE:
                CS[r, 0], CS[r, 1] = _sincos_half(x, poly)
            else:
                CS[r, 0], CS[r, 1] = 1.0, x
    for r in range(plan.shape[0]):
        i, p, kind, k = int(plan[r, _NODE]), int(plan[r, _PARENT]), int(plan[r, _KIND]), int(plan[r, _QI])
        if kind == FIXED:  # identity △ parent = parent: kept in the parent's row
            continue
        if kind == REVOLUTE or kind == PRISMATIC:
            xi = _row(P, i, _XI, 6)
            if kind == PRISMATIC:
                xi = (0.0, 0.0, 0.0, xi[3], xi[4], xi[5])
            h = _joint_product(CS[r, 0], CS[r, 1], xi, _row(H, p, 0, 8))
        else:
            hj, st = _multi_dof_h(q, k, P, i, kind, poly)
            status = max(status, st)
            h = _product(hj, _row(H, p, 0, 8))
        H[i, 0], H[i, 1], H[i, 2], H[i, 3], H[i, 4], H[i, 5], H[i, 6], H[i, 7] = h
    return status


@_jit
def _frame_pose(P, plan, H, r):
    """``T_world`` of plan row r's node: ``T(h_chain) @ M`` as ``(R, p)``."""
    R, t = _pose(_row(H, int(plan[r, _ROW]), 0, 8))
    return _times_M(R, t, _row(P, int(plan[r, _NODE]), _M, 12))


@_jit
def _write_one(P, plan, H, out):
    """One configuration's poses into ``out (K, 4, 4)``, plan slot by slot;
    nodes below fixed joints share a row: ``T(h)`` once for them all."""
    last = -1
    R, t = _pose((1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    for r in range(plan.shape[0]):
        s = int(plan[r, _SLOT])
        if s < 0:
            continue
        row = int(plan[r, _ROW])
        if row != last:
            R, t = _pose(_row(H, row, 0, 8))
            last = row
        Rf, p = _times_M(R, t, _row(P, int(plan[r, _NODE]), _M, 12))
        out[s, 0, 0], out[s, 0, 1], out[s, 0, 2], out[s, 0, 3] = Rf[0], Rf[1], Rf[2], p[0]
        out[s, 1, 0], out[s, 1, 1], out[s, 1, 2], out[s, 1, 3] = Rf[3], Rf[4], Rf[5], p[1]
        out[s, 2, 0], out[s, 2, 1], out[s, 2, 2], out[s, 2, 3] = Rf[6], Rf[7], Rf[8], p[2]
        out[s, 3, 0], out[s, 3, 1], out[s, 3, 2], out[s, 3, 3] = 0.0, 0.0, 0.0, 1.0


@_jit
def _set_column(out, v, col):
    """``out[:, v] = col`` for a 6-tuple, unrolled: a tuple indexed by a loop
    variable compiles to a copy into memory per access (it measured 1.6x on
    the one-configuration Jacobian)."""
    out[0, v], out[1, v], out[2, v], out[3, v], out[4, v], out[5, v] = col


@_jit
def _jacobian_path_one(q, P, plan, ref, poly, out, pose):
    """One configuration's Jacobian ``out (6, nv)`` of the plan's last node in
    one pass, in registers: a Jacobian's plan is the frame's path to the
    root (``make_plan`` of one node), so each row's parent is the chain so
    far, ``h``. Each column is written in world (the derivative law:
    ``mult Ad_{h_chain(parent)} xi``), then all are expressed in ``ref``
    once the frame's pose is known; that pose goes into ``pose (4, 4)``
    unless ``pose`` is empty (``(0, n)``). No scratch: nothing to allocate.
    A status code."""
    for k in range(q.shape[0]):
        if not abs(q[k]) < np.inf:
            return _NONFINITE
    status = _OK
    out[:, :] = 0.0
    h = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for r in range(plan.shape[0]):
        i, kind, k, v = int(plan[r, _NODE]), int(plan[r, _KIND]), int(plan[r, _QI]), int(plan[r, _VI])
        if kind == FIXED:  # identity △ parent = parent
            continue
        if kind == REVOLUTE or kind == PRISMATIC:
            xi = _row(P, i, _XI, 6)
            m = P[i, _MULT]
            x = m * q[k] + P[i, _OFFSET]
            if kind == REVOLUTE:
                c, s2 = _sincos_half(x, poly)
                h_next = _joint_product(c, s2, xi, h)
            else:
                h_next = _joint_product(1.0, x, (0.0, 0.0, 0.0, xi[3], xi[4], xi[5]), h)
            if v >= 0:
                R, t = _pose(h)
                tw = _moved(R, t, xi)
                # += : a mimic leader collects its followers (unrolled: see _set_column)
                out[0, v] += m * tw[3]
                out[1, v] += m * tw[4]
                out[2, v] += m * tw[5]
                out[3, v] += m * tw[0]
                out[4, v] += m * tw[1]
                out[5, v] += m * tw[2]
            h = h_next
            continue
        hj, st = _multi_dof_h(q, k, P, i, kind, poly)
        status = max(status, st)
        h = _product(hj, h)
        R, t = _pose(_normalize(_product(_row(P, i, _K, 8), h)))
        for j in range(6 if kind == FLOATING else 3):
            _set_column(out, v + j, _expressed(0, R, R, _basis_twist(kind, j, R, t)))
    if ref == 0 and pose.shape[0] == 0:
        return status
    R, t = _pose(h)
    Rf, pf = _times_M(R, t, _row(P, int(plan[plan.shape[0] - 1, _NODE]), _M, 12))
    if pose.shape[0] != 0:
        _write_matrix(pose, Rf, pf)
    if ref != 0:
        for v in range(out.shape[1]):
            _set_column(out, v, _expressed(ref, Rf, pf, (out[3, v], out[4, v], out[5, v],
                                                         out[0, v], out[1, v], out[2, v])))
    return status


@_jit
def _write_matrix(T, R, p):
    """``T (4, 4) = [R p; 0 0 0 1]`` (``R`` a row-major 9-tuple)."""
    T[0, 0], T[0, 1], T[0, 2], T[0, 3] = R[0], R[1], R[2], p[0]
    T[1, 0], T[1, 1], T[1, 2], T[1, 3] = R[3], R[4], R[5], p[1]
    T[2, 0], T[2, 1], T[2, 2], T[2, 3] = R[6], R[7], R[8], p[2]
    T[3, 0], T[3, 1], T[3, 2], T[3, 3] = 0.0, 0.0, 0.0, 1.0


# ---------------------------------------------------------------------- lanes of a block
# A block's scratch is lane-last: screw component k of node i in lane b is
# H[i, k LANES + b]; row e of S is S[e LANES + b]. A loop over the lanes
# indexes one node's row (a 1-D view) at a constant plus the lane, so LLVM
# sees rows at constant distances, no aliasing, and vectorizes it.


@_jit
def _lane(Hi, b):
    L = LANES
    return (Hi[b], Hi[L + b], Hi[2 * L + b], Hi[3 * L + b], Hi[4 * L + b], Hi[5 * L + b], Hi[6 * L + b],
            Hi[7 * L + b])


@_jit
def _set_lane(Hi, b, h):
    L = LANES
    Hi[b], Hi[L + b], Hi[2 * L + b], Hi[3 * L + b], Hi[4 * L + b], Hi[5 * L + b], Hi[6 * L + b], Hi[7 * L + b] = h


@_jit
def _set_pose(S, row, b, R, p):
    """Rows row .. row+11 of S: the 3x4 block [R p], row-major (row a constant)."""
    L = LANES
    o = row * L
    S[o + b], S[o + L + b], S[o + 2 * L + b], S[o + 3 * L + b] = R[0], R[1], R[2], p[0]
    S[o + 4 * L + b], S[o + 5 * L + b], S[o + 6 * L + b], S[o + 7 * L + b] = R[3], R[4], R[5], p[1]
    S[o + 8 * L + b], S[o + 9 * L + b], S[o + 10 * L + b], S[o + 11 * L + b] = R[6], R[7], R[8], p[2]


@_jit
def _get_pose(S, row, b):
    L = LANES
    o = row * L
    R = (S[o + b], S[o + L + b], S[o + 2 * L + b], S[o + 4 * L + b], S[o + 5 * L + b], S[o + 6 * L + b],
         S[o + 8 * L + b], S[o + 9 * L + b], S[o + 10 * L + b])
    return R, (S[o + 3 * L + b], S[o + 7 * L + b], S[o + 11 * L + b])


@_jit
def _scratch_block(N):
    """A block's screws (N nodes and the identity, row N, lane-last), its
    scratch rows S and its q, lane-last (zeros: lanes past a short last
    block stay finite)."""
    H = np.empty((N + 1, 8 * LANES))
    for b in range(LANES):
        _set_lane(H[N], b, (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    return H, np.empty(_NS * LANES)


@_jit_block
def _multi_dof_lanes(Q, b0, nb, i, p, kind, k, P, H, poly):
    """A multi-DoF joint, one lane at a time (rare joints, not vectorized):
    ``h_chain = K G(q) K^-1 △ h_chain[parent]``. Returns a status code."""
    status = _OK
    for b in range(nb):
        h, s = _multi_dof_h(Q[b0 + b], k, P, i, kind, poly)
        status = max(status, s)
        _set_lane(H[i], b, _product(h, _lane(H[p], b)))
    return status


@_jit_block
def _chain_block(Q, b0, nb, plan, P, H, S, Qt, poly):
    """``h_chain`` of every plan node for configurations ``b0 .. b0+nb-1``
    (the numpy ``chain``): ``h_joint △ h_chain[parent]``, NOT renormalised
    (module docstring: the norm is multiplicative, and ``_pose`` divides by
    it), into the rows of H the plan names (row N: the identity). Returns a
    status code."""
    nq = Q.shape[1]
    bad = 0
    for b in range(nb):  # the block's q, lane-last (contiguous loads below)
        for k in range(nq):
            Qt[k * LANES + b] = Q[b0 + b, k]
    for j in range(nq * LANES):
        bad += 0 if abs(Qt[j]) < np.inf else 1  # NaN fails the test too
    status = _NONFINITE if bad else _OK
    x = S[(_SC + 2) * LANES:(_SC + 3) * LANES]
    for r in range(plan.shape[0]):
        i, p, kind, k = int(plan[r, _NODE]), int(plan[r, _PARENT]), int(plan[r, _KIND]), int(plan[r, _QI])
        if kind == FIXED:  # identity △ parent = parent: kept in the parent's row
            continue
        Hi, Hp = H[i], H[p]
        if kind == REVOLUTE or kind == PRISMATIC:
            m, off = P[i, _MULT], P[i, _OFFSET]
            x0, x1, x2 = P[i, _XI], P[i, _XI + 1], P[i, _XI + 2]
            x3, x4, x5 = P[i, _XI + 3], P[i, _XI + 4], P[i, _XI + 5]
            qk = Qt[k * LANES:(k + 1) * LANES]
            for b in range(nb):  # the joint value (a mimic follower maps its leader's)
                x[b] = m * qk[b] + off
            if kind == REVOLUTE:  # Eq. 3 in homogeneous form: (cos(x/2), 2 sin(x/2) xi)
                _sincos_lanes(x, nb, S, poly)
            else:  # (1, 0, 0, x xi_v), with xi_w = 0
                x0 = x1 = x2 = 0.0
                for b in range(nb):
                    S[_SC * LANES + b] = 1.0
                    S[(_SC + 1) * LANES + b] = x[b]
            xi = (x0, x1, x2, x3, x4, x5)
            for b in range(nb):
                c, s2 = S[_SC * LANES + b], S[(_SC + 1) * LANES + b]
                _set_lane(Hi, b, _joint_product(c, s2, xi, _lane(Hp, b)))
        else:
            status = max(status, _multi_dof_lanes(Q, b0, nb, i, p, kind, k, P, H, poly))
    return status


# ---------------------------------------------------------------------- FK and Jacobian of a range


@_jit
def _write_rows(flat, T, b0, nb, K, step_b, step_k):
    """A block's poses (lane-last in ``T``) into ``out``'s rows: the 4x4
    matrix of configuration ``b``, slot ``k`` at ``flat[b * step_b + k *
    step_k]`` (``(K * 16, 16)`` batch-major, ``(16, B * 16)`` frame-major),
    in the order of ``out``'s memory (module docstring, Output layout)."""
    if step_b < step_k:
        for slot in range(K):
            for b in range(nb):
                _write_pose(flat, (b0 + b) * step_b + slot * step_k, T, slot * 12 * LANES + b)
    else:
        for b in range(nb):
            for slot in range(K):
                _write_pose(flat, (b0 + b) * step_b + slot * step_k, T, slot * 12 * LANES + b)


@_jit
def _write_pose(flat, o, T, t):
    for e in range(12):
        flat[o + e] = T[t + e * LANES]
    flat[o + 12], flat[o + 13], flat[o + 14], flat[o + 15] = 0.0, 0.0, 0.0, 1.0


@_jit
def _write_rows_streaming(flat, T, b0, nb, K, step_b, step_k):
    """``_write_rows`` with streaming stores (whole cache lines: each 4x4
    matrix is 16 contiguous doubles, two lines). A second loop on purpose:
    one loop testing a flag per store ran several times slower."""
    if step_b < step_k:
        for slot in range(K):
            for b in range(nb):
                _stream_pose(flat, (b0 + b) * step_b + slot * step_k, T, slot * 12 * LANES + b)
    else:
        for b in range(nb):
            for slot in range(K):
                _stream_pose(flat, (b0 + b) * step_b + slot * step_k, T, slot * 12 * LANES + b)


@_jit
def _stream_pose(flat, o, T, t):
    for e in range(12):
        _stream_store(flat, o + e, T[t + e * LANES])
    _stream_store(flat, o + 12, 0.0)
    _stream_store(flat, o + 13, 0.0)
    _stream_store(flat, o + 14, 0.0)
    _stream_store(flat, o + 15, 1.0)


@_jit_block
def _fk_range(Q, start, stop, m, out, mode):
    """FK of configurations ``start .. stop-1`` into ``out (B, K, 4, 4)``: in
    lane blocks if ``mode & _BLOCKS`` (with streaming stores if ``mode &
    _STREAM``), else one configuration at a time, in registers. A status code."""
    P, plan = _unpack(m)
    N, L, poly = P.shape[0], plan.shape[0], m[0, _H_POLY] != 0.0
    status = _OK
    frame_major = (mode & _FRAME_MAJOR) != 0
    if (mode & _BLOCKS) == 0:
        H1, CS = _scratch_one(N, L)
        for b in range(start, stop):
            st = _chain_one(Q[b], plan, P, H1, CS, poly)
            status = max(status, st)
            if st != _NONFINITE:
                if frame_major:
                    _write_one(P, plan, H1, out[:, b])
                else:
                    _write_one(P, plan, H1, out[b])
        return status
    stream = (mode & _STREAM) != 0
    K = out.shape[0] if frame_major else out.shape[1]
    step_b, step_k = (16, out.shape[1] * 16) if frame_major else (K * 16, 16)
    T = np.empty(K * 12 * LANES)  # a block's poses, lane-last
    flat = out.reshape(out.size)
    H, S = _scratch_block(N)
    Qt = np.zeros(Q.shape[1] * LANES)
    for b0 in range(start, stop, LANES):
        nb = min(LANES, stop - b0)
        status = max(status, _chain_block(Q, b0, nb, plan, P, H, S, Qt, poly))
        for r in range(L):
            slot = int(plan[r, _SLOT])
            if slot < 0:
                continue
            Mi = _row(P, int(plan[r, _NODE]), _M, 12)
            row, Ts = int(plan[r, _ROW]), T[slot * 12 * LANES:(slot + 1) * 12 * LANES]
            if row == N:  # below the root's fixed joints: T(identity) @ M = M, exactly
                for b in range(nb):
                    _set_pose(Ts, 0, b, Mi[0:3] + Mi[4:7] + Mi[8:11], (Mi[3], Mi[7], Mi[11]))
                continue
            Hi = H[row]
            for b in range(nb):  # T_world_i = T(h_chain) @ M_i
                R, p = _pose(_lane(Hi, b))
                Rf, pf = _times_M(R, p, Mi)
                _set_pose(Ts, 0, b, Rf, pf)
        if stream:
            _write_rows_streaming(flat, T, b0, nb, K, step_b, step_k)
        else:
            _write_rows(flat, T, b0, nb, K, step_b, step_k)
    if stream:
        _store_fence()
    return status


@_jit_block
def _multi_dof_columns(b0, nb, i, kind, v, ref, P, H, S, out):
    """Columns v.. of a multi-DoF joint, one lane at a time (rare): its local
    basis moved by the motion frame's pose ``T(K △ h_chain)``."""
    Kh = _row(P, i, _K, 8)
    Hi = H[i]
    for b in range(nb):
        R, t = _pose(_normalize(_product(Kh, _lane(Hi, b))))
        Rf, pf = _get_pose(S, _POSE, b)
        for j in range(6 if kind == FLOATING else 3):
            _set_column(out[b0 + b], v + j, _expressed(ref, Rf, pf, _basis_twist(kind, j, R, t)))


@_jit_block
def _jacobian_range(Q, start, stop, m, out, mode, pose):
    """Jacobian of the plan's last node for configurations ``start .. stop-1``
    into ``out (B, 6, nv)``, and the node's pose into ``pose (B, 4, 4)``
    unless ``pose`` is empty (``out[:0]``): the reference needs it anyway.
    In lane blocks if ``mode & _BLOCKS``; a status code."""
    P, plan = _unpack(m)
    N, L, poly, ref = P.shape[0], plan.shape[0], m[0, _H_POLY] != 0.0, int(m[0, _H_REF])
    status = _OK
    with_pose = pose.shape[0] != 0
    if (mode & _BLOCKS) == 0:
        for b in range(start, stop):
            status = max(status, _jacobian_path_one(Q[b], P, plan, ref, poly, out[b],
                                                    pose[b] if with_pose else out[b, :0]))
        return status
    H, S = _scratch_block(N)
    Qt = np.zeros(Q.shape[1] * LANES)
    f = int(plan[L - 1, _NODE])
    Mf = _row(P, f, _M, 12)
    for b0 in range(start, stop, LANES):
        nb = min(LANES, stop - b0)
        status = max(status, _chain_block(Q, b0, nb, plan, P, H, S, Qt, poly))
        Hf = H[int(plan[L - 1, _ROW])]
        for b in range(nb):  # the frame's pose, for the reference
            R, p = _pose(_lane(Hf, b))
            Rf, pf = _times_M(R, p, Mf)
            _set_pose(S, _POSE, b, Rf, pf)
        if with_pose:
            for b in range(nb):
                Rf, pf = _get_pose(S, _POSE, b)
                _write_matrix(pose[b0 + b], Rf, pf)
        out[b0:b0 + nb] = 0.0
        for r in range(L):
            i, p, kind, v = int(plan[r, _NODE]), int(plan[r, _PARENT]), int(plan[r, _KIND]), int(plan[r, _VI])
            if v < 0 or kind == FIXED:
                continue
            if kind != REVOLUTE and kind != PRISMATIC:
                _multi_dof_columns(b0, nb, i, kind, v, ref, P, H, S, out)
                continue
            Hp = H[p]  # the identity's row at the root
            mu = P[i, _MULT]
            xi = _row(P, i, _XI, 6)
            for b in range(nb):
                # The derivative law: Ad_{h_chain(parent)} xi, times the mimic multiplier.
                R, t = _pose(_lane(Hp, b))
                tw = _moved(R, t, xi)
                tw = (mu * tw[0], mu * tw[1], mu * tw[2], mu * tw[3], mu * tw[4], mu * tw[5])
                Rf, pf = _get_pose(S, _POSE, b)
                c0, c1, c2, c3, c4, c5 = _expressed(ref, Rf, pf, tw)  # unpacked: see _set_column
                o = _COL * LANES + b
                S[o], S[o + LANES], S[o + 2 * LANES] = c0, c1, c2
                S[o + 3 * LANES], S[o + 4 * LANES], S[o + 5 * LANES] = c3, c4, c5
            for b in range(nb):  # += : a mimic leader collects its followers
                for e in range(6):
                    out[b0 + b, e, v] += S[(_COL + e) * LANES + b]
    return status


# ---------------------------------------------------------------------- entry points
# One signature each (compiled once, when this module is first imported, and
# cached on disk): q of any layout, the rest C-contiguous float64 arrays,
# which the evaluator below guarantees.

_Q, _MODEL = float64[:, :], float64[:, ::1]  # q: any layout
_OUT_FK, _OUT_J = float64[:, :, :, ::1], float64[:, :, ::1]


@_kernel(int64(float64[:], _MODEL, float64[:, :, ::1]), nogil=False)  # q: any stride
def _fk_one(q, m, out):
    """One configuration ``q (nq,)`` -> ``out (K, 4, 4)``; a status code. The
    lean path: three arguments (each costs the dispatcher time to type)."""
    P, plan = _unpack(m)
    H, CS = _scratch_one(P.shape[0], plan.shape[0])
    status = _chain_one(q, plan, P, H, CS, m[0, _H_POLY] != 0.0)
    if status != _NONFINITE:
        _write_one(P, plan, H, out)
    return status


@_kernel(int64(float64[:], _MODEL, float64[:, ::1]), nogil=False)
def _jacobian_one(q, m, out):
    """One configuration's Jacobian ``out (6, nv)``; a status code."""
    P, plan = _unpack(m)
    return _jacobian_path_one(q, P, plan, int(m[0, _H_REF]), m[0, _H_POLY] != 0.0, out, out[:0])


@_kernel(int64(_Q, _MODEL, _OUT_FK, int64))
def _fk_serial(Q, m, out, mode):
    """``Q (B, nq)`` -> ``out (B, K, 4, 4)`` (``mode & _FRAME_MAJOR``: ``out
    (K, B, 4, 4)``) on the calling thread; a status code."""
    return _fk_range(Q, 0, Q.shape[0], m, out, mode)


@_kernel(int64(_Q, int64, int64, _MODEL, _OUT_FK, int64))
def _fk_part(Q, start, stop, m, out, mode):
    """``_fk_serial`` of configurations ``start .. stop-1`` only (``_fk_split``'s chunks)."""
    return _fk_range(Q, start, stop, m, out, mode)


@_kernel(int64(_Q, _MODEL, _OUT_J, int64))
def _jacobian_serial(Q, m, out, mode):
    """``Q (B, nq)`` -> ``out (B, 6, nv)`` on the calling thread; a status code."""
    return _jacobian_range(Q, 0, Q.shape[0], m, out, mode, out[:0])


@_kernel(int64(_Q, _MODEL, _OUT_J, float64[:, :, ::1], int64))
def _jacobian_pose_serial(Q, m, out, pose, mode):
    """``_jacobian_serial``, and the frame's pose into ``pose (B, 4, 4)``."""
    return _jacobian_range(Q, 0, Q.shape[0], m, out, mode, pose)


# The same two kernels as C callbacks, for the C call path of the lean calls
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


# ---------------------------------------------------------------------- the bound evaluator


def _call(kernel, q, *args):
    """``kernel(q, *args)``; a read-only ``q`` (a broadcast view, a model's
    read-only array) is copied first: the kernels are compiled for writeable
    arrays only (one signature each), and a copy costs nothing on the common path."""
    try:
        return kernel(q, *args)
    except TypeError:
        if q.flags.writeable:
            raise
        return kernel(q.copy(), *args)


# ---------------------------------------------------------------------- a large batch on two threads

_helpers = None  # (pid, ThreadPoolExecutor or None, its threads): made on first use, again in a forked child
_helpers_lock = threading.Lock()


def _helper_pool():
    """``(pool, n)``: the n helper threads (``MAX_THREADS - 1``, at most the
    cores there are but one; no pool on one core). Idle helpers block on a
    queue, never spin."""
    global _helpers
    pid = os.getpid()
    if _helpers is None or _helpers[0] != pid:  # a fork leaves the parent's threads behind
        with _helpers_lock:
            if _helpers is None or _helpers[0] != pid:
                cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
                n = min(MAX_THREADS, cores) - 1
                _helpers = (pid, ThreadPoolExecutor(n, thread_name_prefix="finite-screw-fk") if n > 0 else None, n)
    return _helpers[1:]


def _fk_split(Q, m, out, mode):
    """``_fk_serial(Q, m, out, mode)``, the same bits, computed
    by the calling thread and the helpers together. Each thread takes the
    next chunk until none is left: a share of what remains (``1 / (2
    threads)`` of it, at least ``SPLIT_CHUNK`` configurations, whole lane
    blocks), so chunks shrink towards the end and a descheduled thread holds
    the call up by a small chunk, not by half the batch (numba's ``prange``
    measured 0.01x-0.09x on a loaded machine, module docstring). A helper
    that has not started when the caller runs out of chunks (busy with
    another call) is cancelled; one that has is waited for. Returns the worst
    status of any chunk; an exception in any thread is raised here."""
    pool, n = _helper_pool()
    if pool is None:
        return _call(_fk_serial, Q, m, out, mode)
    if not Q.flags.writeable:  # see _call: one copy for all chunks
        Q = Q.copy()
    B, share = Q.shape[0], 2 * (n + 1) * LANES
    taken = [0]  # configurations handed out so far
    lock = threading.Lock()

    def chunks():
        status = _OK
        while True:
            with lock:
                start = taken[0]
                stop = taken[0] = min(B, start + max(SPLIT_CHUNK, -(-(B - start) // share) * LANES))
            if start >= B:
                return status
            status = max(status, _fk_part(Q, start, stop, m, out, mode))

    helpers = [pool.submit(chunks) for _ in range(n)]
    status = _OK
    try:
        status = chunks()
    finally:
        with lock:  # after an exception here (an interrupt): no helper starts another chunk
            taken[0] = B
        for helper in helpers:
            if not helper.cancel():
                status = max(status, helper.result())
    return status


class NumbaEvaluator:
    """The compiled kernels bound to one :class:`~finite_screw.model.Model`,
    with the interface of every evaluator (docs/model.md):
    ``forward_kinematics(q, frames, out)``, ``jacobian(q, frame, reference,
    out)``, ``jacobian_and_pose(q, frame, reference)``.

    Every call runs on the calling thread; threads may share one evaluator
    (module docstring). The keyword arguments turn one complication off each,
    for the core benchmark's A/B rows (module docstring): ``blocks=False``
    (one configuration at a time), ``sincos="libm"``, ``stream=False``
    (ordinary stores), ``stream="always"`` (streaming stores also into fresh
    pages), ``threads=False`` (FK of a large batch on the calling thread
    alone), ``fastcall=False`` (the lean calls through numba's dispatcher,
    as without the C extension). Users keep the defaults.
    """

    name = "numba"

    def __init__(self, model: Model, *, blocks: bool = True, sincos: str = "poly", stream=True,
                 threads: bool = True, fastcall: bool = True):
        if sincos not in ("poly", "libm"):
            raise InvalidInputError(f"sincos: expected 'poly' or 'libm', got {sincos!r}")
        if stream not in (True, False, "always"):
            raise InvalidInputError(f"stream: expected True, False or 'always', got {stream!r}")
        if threads not in (True, False):
            raise InvalidInputError(f"threads: expected True or False, got {threads!r}")
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        self.blocks, self.stream, self.poly = bool(blocks), stream, sincos == "poly"
        self.threads = bool(threads)
        #: Whether the lean calls take the C call path (``_fastcall.c``).
        self.fastcall = bool(fastcall) and _fastcall is not None
        self.P = pack_parameters(model)
        F = len(model.frame_names)
        self._all = self._pack(make_plan(model, model.frame_node, slots=True), K=F)
        self._shape_all = (F, 4, 4)
        self._frame_plans: dict = {}  # frames -> (packed, K, index); only grows
        self._jacobian_plans: dict = {}  # (frame, reference) -> (packed, lean call); only grows
        self._jacobian_kernels: dict = {}  # (frame, reference) -> lean call, for _fastcall.Lean; only grows
        # The largest batch the lean paths take: small enough for no memory check.
        self._lean_fk = _SMALL_BYTES // (F * 128 or 1)
        self._lean_jacobian = _SMALL_BYTES // (6 * 8 * self.nv or 1)
        self._lean_all = self._lean("fk", self._all, self._shape_all, self._lean_fk)  # every frame's lean call
        self.forward_kinematics = self._lean_forward_kinematics()
        self.jacobian = self._lean_jacobian_call()

    def _mode(self, B: int) -> int:
        return _BLOCKS if self.blocks and B >= BLOCK_MIN_BATCH else 0

    def _pack(self, plan, K: int = 0, reference: int = 0) -> np.ndarray:
        return pack(self.P, plan, nq=self.nq, nv=self.nv, K=K, reference=reference, poly=self.poly,
                    blocks=self.blocks)

    # ------------------------------------------------------------------ lean calls

    def _lean(self, quantity: str, m: np.ndarray, shape_out: tuple, max_batch: int):
        """``lean(q)``: the result for one configuration ``(nq,)`` or a small
        ``(B, nq)`` batch (``B <= max_batch``) of a float64 array, or None for
        anything else, or bad input: the general path then converts, checks
        and raises. The C call path (``_fastcall.Kernel``: its checks, the
        allocation and the call in C) where built, else the same in Python
        around numba's dispatcher."""
        if self.fastcall:
            kernel = _fk_c if quantity == "fk" else _jacobian_c
            return _fastcall.Kernel(kernel.address, m, self.nq, shape_out, max(max_batch, 1), BLOCK_MIN_BATCH)
        one, serial = (_fk_one, _fk_serial) if quantity == "fk" else (_jacobian_one, _jacobian_serial)
        nq, shape_q = self.nq, (self.nq,)
        ndarray, float64_, empty = np.ndarray, _FLOAT64, np.empty
        blocks = _BLOCKS if self.blocks else 0  # the batch kernel's mode from BLOCK_MIN_BATCH up (_mode)

        def lean(q):  # every name a closure variable: faster than attributes
            if type(q) is not ndarray or q.dtype is not float64_:
                return None
            shape = q.shape
            try:  # a read-only q raises TypeError (one signature each: see _call)
                if shape == shape_q:
                    out = empty(shape_out)
                    status = one(q, m, out)
                elif len(shape) == 2 and shape[1] == nq and 0 < shape[0] <= max_batch:
                    out = empty(shape[:1] + shape_out)
                    status = serial(q, m, out, blocks if shape[0] >= BLOCK_MIN_BATCH else 0)
                else:
                    return None
            except TypeError:
                return None
            return None if status else out

        return lean

    # ------------------------------------------------------------------ FK

    def _lean_forward_kinematics(self):
        """``forward_kinematics``, with the lean call for every frame (``_lean``):
        with the C call path, a ``_fastcall.Lean`` (the same in C)."""
        lean, general = self._lean_all, self._forward_kinematics

        def forward_kinematics_general(q, frames=None, out=None):  # a function: see _lean_jacobian_call
            return general(q, frames, out)

        if self.fastcall:
            return _fastcall.Lean({None: lean}, forward_kinematics_general, ("frames", "out"), 1, 2, (None, None))

        def forward_kinematics(q, frames=None, out=None):
            if out is None and frames is None:
                result = lean(q)
                if result is not None:
                    return result
            return general(q, frames, out)

        return forward_kinematics

    def robot_calls(self, forward_kinematics, jacobian) -> dict:
        """``Robot.forward_kinematics`` and ``Robot.jacobian`` for a robot whose
        ``backend="auto"`` is this evaluator, as C callables (``_fastcall.Lean``):
        the lean calls, with the Robot methods' signatures, and every other
        call (another backend, ``out=``, a frame subset, a wrong call) passed
        on to the given bound methods. Empty without the C call path. One
        Python frame fewer per call: at one configuration, a fifth of the time."""
        if not self.fastcall:
            return {}
        return {
            "forward_kinematics": _fastcall.Lean({None: self._lean_all}, forward_kinematics,
                                                 ("frames", "backend", "out"), 1, 1, (None, "auto", None)),
            "jacobian": _fastcall.Lean(self._jacobian_kernels, jacobian, ("frame", "reference", "backend", "out"),
                                       2, 2, ("world", "auto", None)),
        }

    def _forward_kinematics(self, q, frames=None, out=None) -> np.ndarray:
        """FK of any batch; a frame subset through its own plan."""
        if frames is None:
            m, K, index = self._all, self._shape_all[0], None
        else:
            m, K, index = self._plan_for(frames)
        q = self._as_q(q)
        batch = q.shape[:-1]
        inner = (K if index is None else len(index), 4, 4)
        if out is None:
            check_output_bytes("forward_kinematics", batch, inner)
        else:
            check_out(out, batch + inner, q, frame_major=True)
        Q = q.reshape(math.prod(batch), self.nq)
        B = Q.shape[0]
        direct = out is not None and index is None  # the kernel writes into the caller's array
        # A caller's frame-major out= (check_out): the kernel writes its memory as (K, B, 4, 4).
        frame_major = direct and not out.flags.c_contiguous
        if not direct:
            result = np.empty((B, K, 4, 4))
        else:
            result = frames_first(out).reshape((K, B, 4, 4)) if frame_major else out.reshape((B, K, 4, 4))
        stream = (self.stream is not False and result.nbytes >= STREAM_MIN_BYTES
                  and (direct or result.nbytes < FRESH_PAGES_BYTES or self.stream == "always"))
        mode = (_STREAM if stream else 0) | (_FRAME_MAJOR if frame_major else 0) | self._mode(B)
        if self.threads and result.nbytes >= SPLIT_MIN_BYTES:
            status = _fk_split(Q, m, result, mode)
        else:
            status = _call(_fk_serial, Q, m, result, mode)
        if status:
            self._raise(q)
        if direct:
            return out
        if index is not None:
            result = result[:, index]
        if out is not None:
            out[...] = result.reshape(out.shape)
            return out
        return result.reshape(batch + result.shape[1:])

    def _plan_for(self, frames):
        """``(packed, K, index)`` for a frame subset: a repeated frame is
        evaluated once and ``index`` (else None) picks the requested order back out."""
        if isinstance(frames, (str, int, np.integer)):
            self.model.frame_nodes(frames)  # raises: not a sequence
        key = tuple(frames)
        try:
            hit = self._frame_plans.get(key)
        except TypeError:  # an unhashable entry: frame_index names it
            hit = None
        if hit is None:
            idx = [self.model.frame_index(f) for f in key]
            uniq = list(dict.fromkeys(idx))
            index = None if len(uniq) == len(idx) else np.array([uniq.index(f) for f in idx])
            plan = make_plan(self.model, self.model.frame_node[uniq] if uniq else [], slots=True)
            hit = (self._pack(plan, K=len(uniq)), len(uniq), index)
            self._frame_plans[key] = hit
        return hit

    # ------------------------------------------------------------------ Jacobian

    def _jacobian_plan(self, frame, reference) -> tuple:
        """``(packed, lean call)`` of one frame's Jacobian in ``reference``."""
        key = (frame, reference)
        try:
            hit = self._jacobian_plans.get(key)
        except TypeError:  # an unhashable frame: frame_index names it
            hit = None
        if hit is None:
            node = self.model.frame_node[self.model.frame_index(frame)]
            check_reference(reference)
            m = self._pack(make_plan(self.model, [node], slots=False), reference=_REF_CODE[reference])
            hit = (m, self._lean("jacobian", m, (6, self.nv), self._lean_jacobian))
            self._jacobian_plans[key] = hit
            self._jacobian_kernels[key] = hit[1]
        return hit

    def _lean_jacobian_call(self):
        """``jacobian``, with the lean call of each (frame, reference) (``_lean``)."""
        plans, plan_of, general = self._jacobian_plans, self._jacobian_plan, self._jacobian
        if self.fastcall:  # the same in C; what it does not take goes to the general path, whose first call
            # of a (frame, reference) builds its plan and lean call. A function, not a bound method: a
            # wrong call's TypeError then reads as the Python path's.
            def jacobian_general(q, frame, reference="world", out=None):
                return general(q, plan_of(frame, reference)[0], out)

            return _fastcall.Lean(self._jacobian_kernels, jacobian_general, ("frame", "reference", "out"), 2, 3,
                                  ("world", None))

        def jacobian(q, frame, reference="world", out=None):
            try:
                m, lean = plans[(frame, reference)]
            except (KeyError, TypeError):
                m, lean = plan_of(frame, reference)
            if out is None:
                result = lean(q)
                if result is not None:
                    return result
            return general(q, m, out)

        return jacobian

    def _jacobian(self, q, m, out=None) -> np.ndarray:
        """The Jacobian of any batch, ``m`` its packed plan."""
        q = self._as_q(q)
        batch = q.shape[:-1]
        if out is None:
            check_output_bytes("jacobian", batch, (6, self.nv))
        else:
            check_out(out, batch + (6, self.nv), q)
        Q = q.reshape(math.prod(batch), self.nq)
        B = Q.shape[0]
        result = np.empty((B, 6, self.nv)) if out is None else out.reshape((B, 6, self.nv))
        if _call(_jacobian_serial, Q, m, result, self._mode(B)):
            self._raise(q)
        return result.reshape(batch + (6, self.nv)) if out is None else out

    def jacobian_and_pose(self, q, frame, reference: str = "world"):
        """``(jacobian, pose of frame (..., 4, 4))`` from one kernel pass (the
        Jacobian kernel computes the pose for its reference anyway)."""
        m = self._jacobian_plan(frame, reference)[0]
        q = self._as_q(q)
        batch = q.shape[:-1]
        check_output_bytes("jacobian", batch, (6, self.nv))  # each result, as the two calls it replaces
        check_output_bytes("forward_kinematics", batch, (1, 4, 4))
        Q = q.reshape(math.prod(batch), self.nq)
        B = Q.shape[0]
        J, T = np.empty((B, 6, self.nv)), np.empty((B, 4, 4))
        if _call(_jacobian_pose_serial, Q, m, J, T, self._mode(B)):
            self._raise(q)
        return J.reshape(batch + (6, self.nv)), T.reshape(batch + (4, 4))

    # ------------------------------------------------------------------ input

    def _as_q(self, q) -> np.ndarray:
        """``q`` as float64 ``(..., nq)``; the shape is checked here (as the
        numpy evaluator does), finiteness in the kernel."""
        try:
            q = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"q: cannot convert to a float64 array ({exc})") from None
        if q.ndim < 1 or q.shape[-1] != self.nq:
            raise InvalidInputError(f"q: expected shape (..., {self.nq}), got {q.shape}")
        return q

    def _raise(self, q):
        """A kernel reported bad input: raise what the numpy path raises."""
        q = as_float_array(q, "q", (self.nq,))  # NaN / inf, with the index of the first
        model = self.model
        for n in range(model.n_nodes):
            kind, k = model.kind[n], model.q_index[n]
            if kind in (FLOATING, BALL) and k >= 0:
                e = k + 3 if kind == FLOATING else k
                quat = q[..., e:e + 4]
                if np.any(np.sqrt(np.sum(quat * quat, axis=-1)) < 1e-12):
                    name = "floating" if kind == FLOATING else "ball"
                    raise InvalidInputError(f"q: a {name} joint's quaternion (qx qy qz qw) is zero")
        raise InvalidInputError("q: rejected by the compiled evaluator")  # pragma: no cover
