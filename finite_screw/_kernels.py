"""The fast path: forward kinematics and frame Jacobians compiled with numba.

The kernels evaluate exactly the math of ``robot.py`` (the readable numpy
reference) over the Robot's arrays:

- FK: ``h_chain[i] = h_joint(i) △ h_chain[parent]`` (the homogeneous triangle
  product of THEORY.md (e)), ``T_world_i = T(h_chain[i]) @ M_i``
  (THEORY.md (d): the chain ``S_n △ ... △ S_1``);
- Jacobian: the derivative law (Eq. 22-25) re-based at the current pose: the
  column of a 1-DoF joint at link i is ``mult_i Ad_{h_chain[parent]} xi_i``, a
  multi-DoF joint's columns are its local basis moved by its motion frame;
  then expressed in ``world``, ``local`` or ``local_world_aligned``.

They differ from the numpy path only in rounding (1e-15 typical; the tests
hold them to 1e-13 on every example-robot-data robot), through shortcuts
that change no value beyond it:

- a fixed joint's factor is the identity, whose product is the parent
  itself, exactly: its link shares the parent's screw (nothing computed);
- a 1-DoF joint's screw ``(cos, 2 sin xi_w, 0, 2 sin xi_v)`` is linear in
  ``(cos, 2 sin)``, so its product with the parent is ``cos h + 2 sin (xi
  △' h)`` (``_joint_product``: the zero terms of ``_product`` dropped);
- the chain is not renormalised after each product: the norm ``w^2 +
  |a|^2/4`` is multiplicative (a quaternion's), so a product of unit
  screws is unit to rounding, ``n2 = 1 + d`` with ``|d|`` a few ulps per
  product; ``_pose`` divides by ``n2`` as ``2 - n2`` (exact to ``O(d^2) ~
  1e-30``) and reads ``p`` from the vector part of ``2 q_d q_r^*``, which the
  drift of ``w c + a.b/4`` (its scalar part) does not enter. Normalising
  every product would sit on the chain's critical path (each link waits for
  its parent);
- multiply-adds may be fused (``fastmath={"contract"}``: one rounding
  instead of two; no other IEEE rule is relaxed, so NaN and inf tests hold);
- ``sin`` and ``cos`` are one branch-free polynomial evaluation
  (``_sincos``, within an ulp of libm; libm beyond ``SINCOS_LIMIT``).

How it is fast. Configurations go through the tree in blocks of ``LANES``,
each quantity of a block stored lane-last (``H[row, component * LANES +
lane]``), so that LLVM turns every per-link loop over the lanes into SIMD
code; a block's scratch stays in L1/L2. Batches of ``PARALLEL_MIN_BATCH`` or
more are split over numba's threads (``numba.set_num_threads`` /
``NUMBA_NUM_THREADS``). One configuration takes a lean path (``_fk_one``,
``_jacobian_one``): scalar code in registers, one allocation and one call,
without numba's type dispatch. What bounds FK at large batches is writing
the ``(B, F, 4, 4)`` result (1.7 KB per panda configuration), near the
memory bandwidth: a result of ``STREAM_MIN_BYTES`` or more is written with
streaming stores (``_stream_store``), which skip reading each cache line
before overwriting it (not into fresh pages: ``FRESH_PAGES_BYTES``).

Layout. A Robot is packed once (``pack``) into

- ``P (F, 36)`` float64 per link: ``mult, offset, xi (6), M[:3, :4] (12,
  row-major), K (8, homogeneous), K^-1 (8)``;
- a *plan* ``(L, 7)`` int64: the links to evaluate, parents first, each row
  ``link, parent row, kind, q index, v index, slot, row`` (``kind`` is FIXED
  for a link without a coordinate; ``slot`` its output index, or -1). ``row``
  is where the link's screw is kept: its own index, or for a fixed joint its
  parent's row (the identity's product is the parent itself, exactly, so it is
  neither computed nor copied); ``parent row`` is the parent's row, or F (a
  row holding the identity) at the root. The plan of
  ``forward_kinematics(frames=...)`` holds only the frames asked for and their
  ancestors; the plan of a Jacobian holds the frame's path to the root, the
  frame last.

numba is optional (``pip install 'finite-screw[fast]'``): without it this
module still imports (``AVAILABLE`` is False), and ``Robot`` uses numpy.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .errors import InvalidInputError
from .screw import FiniteScrew

try:  # numba is the optional extra 'fast'
    import numba
    from llvmlite import ir
    from numba import float64, int64, prange
    from numba.core import cgutils
    from numba.extending import intrinsic
except ImportError:  # pragma: no cover - depends on the install
    numba = None
    prange = range

__all__ = [
    "AVAILABLE",
    "BACKENDS",
    "BACKEND_ENV",
    "MAX_BYTES_ENV",
    "DEFAULT_MAX_BYTES",
    "PARALLEL_MIN_BATCH",
    "STREAM_MIN_BYTES",
    "FRESH_PAGES_BYTES",
    "max_output_bytes",
    "iter_chunks",
]

#: True when numba imports: ``backend="auto"`` then picks the kernels.
AVAILABLE = numba is not None
BACKENDS = ("auto", "numpy", "numba")
#: Environment variable that sets what ``backend="auto"`` means ("numpy",
#: "numba" or "auto"); read the first time each Robot evaluates with "auto".
BACKEND_ENV = "FINITE_SCREW_BACKEND"
#: Environment variable overriding ``DEFAULT_MAX_BYTES`` (bytes).
MAX_BYTES_ENV = "FINITE_SCREW_MAX_BYTES"
#: Largest result ``forward_kinematics`` / ``jacobian`` allocate (4 GiB);
#: beyond it they raise InvalidInputError naming the bytes needed (results
#: of 1 MiB or less are always allowed).
DEFAULT_MAX_BYTES = 4 * 2**30
#: Batches at least this large run on all numba threads; smaller ones on one
#: (starting the thread pool costs ~2 us, a few dozen configurations).
PARALLEL_MIN_BATCH = 64

# Joint codes, as in robot.py.
FIXED, REVOLUTE, PRISMATIC, FLOATING, PLANAR = 0, 1, 2, 3, 4
# Columns of P.
_MULT, _OFFSET, _XI, _M, _K, _KINV = 0, 1, 2, 8, 20, 28
_NP = 36
# Columns of a plan.
_LINK, _PARENT, _KIND, _QI, _VI, _SLOT, _ROW = 0, 1, 2, 3, 4, 5, 6
# Status codes the kernels return (any non-zero: bad input).
_OK, _NONFINITE, _ZERO_QUATERNION = 0, 1, 2
# Jacobian references, in robot.REFERENCES order.
_REF_CODE = {"world": 0, "local": 1, "local_world_aligned": 2}
#: FK results of at least this many bytes are written with streaming
#: (non-temporal) stores: a result this large leaves the caches anyway, and a
#: streaming store does not first read the line it overwrites (half the
#: memory traffic). Below it, ordinary stores win: the result stays in cache
#: (``finite-screw bench``'s "plain stores" row; the two cross near 8 MB).
STREAM_MIN_BYTES = 8 * 2**20
#: ... except into an array of ours larger than this: glibc serves such
#: allocations as fresh pages (above its largest mmap threshold, 32 MiB on
#: 64-bit, mallopt(3)), which the kernel zeroes as they are first touched,
#: just before the store: still in cache, where ordinary stores are cheaper.
#: A caller's ``out=`` array has no such pages and streams at any size above
#: ``STREAM_MIN_BYTES``.
FRESH_PAGES_BYTES = 32 * 2**20
#: Configurations evaluated together (one SIMD block).
LANES = 32
# Configurations per parallel work item (each allocates its own scratch).
_CHUNK = 256
# Rows of a block's scratch S: cos, 2 sin, a joint value (3), the frame's pose (12), a Jacobian column (6).
_SC, _POSE, _COL, _NS = 0, 3, 15, 21
#: The numpy path evaluates batches in chunks of about this much result
#: (its temporaries are several times larger).
NUMPY_CHUNK_BYTES = 16 * 2**20
_FLOAT64 = np.dtype(np.float64)
# Results up to this size skip the memory check (and its environment read):
# the lean path stays lean; a smaller limit than this is not enforced.
_SMALL_BYTES = 2**20


# FMA contraction only: every other IEEE rule stays (NaN and inf tests, the
# order of the additions). A fused multiply-add rounds once instead of twice.
_FASTMATH = {"contract"}


def _jit(fn):
    """Compile a helper, inlined into its caller before typing (no call, no
    array reference counting per frame); plain Python without numba.
    ``error_model="numpy"``: a division is IEEE (no zero test), so loops vectorize."""
    if not AVAILABLE:
        return fn
    return numba.njit(cache=True, fastmath=_FASTMATH, error_model="numpy", inline="always")(fn)


def _jit_block(fn=None, signature=None):
    """Compile a function the parallel loops call (not inlined: numba's parfor
    analysis rejects inlined tuple code); with a signature, exactly that one."""
    if fn is None:
        return lambda f: _jit_block(f, signature)
    if not AVAILABLE:
        return fn
    if signature is None:
        return numba.njit(cache=True, fastmath=_FASTMATH, error_model="numpy")(fn)
    return numba.njit(signature, cache=True, fastmath=_FASTMATH, error_model="numpy")(fn)


def _kernel(signature, parallel=False):
    """Compile an entry point for exactly one signature (one compilation, cached on disk)."""
    def wrap(fn):
        if not AVAILABLE:
            return fn
        return numba.njit(signature, cache=True, fastmath=_FASTMATH, error_model="numpy", parallel=parallel)(fn)
    return wrap


if AVAILABLE:
    @intrinsic
    def _stream_store(typingctx, flat, index, value):
        """``flat[index] = value`` (a C-contiguous float64 array, no bounds
        check) as a non-temporal store (LLVM ``!nontemporal``: MOVNTI on
        x86-64, as a 64-bit integer, the width SSE2 streams from a register)."""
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
        """A full fence: streaming stores are weakly ordered, so each kernel
        range ends with one before its thread reports done (MFENCE on x86)."""
        def codegen(context, builder, sig, args):
            builder.fence("seq_cst")
            return context.get_dummy_value()
        return numba.types.void(), codegen
else:  # pragma: no cover
    _stream_store = _store_fence = None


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
#: ``_sincos`` is used for |x| below this; libm beyond (its reduction would lose digits).
SINCOS_LIMIT = 1e5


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
def _sincos_lanes(x, nb, S):
    """Rows _SC, _SC+1 of S: ``cos`` and ``2 sin`` of ``x[:nb] / 2``."""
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
# lives in registers: no temporaries per frame.


@_jit
def _product(h1, h2):
    """Homogeneous triangle product ``h1 △ h2``, h1 applied first (THEORY.md (e));
    the same expression, term for term, as ``screw._product``."""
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

    Applied where a screw is built from several factors (a floating or
    planar joint's ``K G(q) K^-1``). Those are unit to rounding, so ``n2 = 1
    + d`` with ``|d|`` a few ulps, and ``1/sqrt(n2) = 1.5 - n2/2`` (one
    Newton step from 1) to ``O(d^2) ~ 1e-31``: the same scale without a
    square root and a division."""
    w, ax, ay, az, c, bx, by, bz = h
    s = 1.5 - 0.5 * (w * w + (ax * ax + ay * ay + az * az) / 4)
    # The constraint w c + a.b/4 of the scaled screw is s^2 times that of h:
    # computed from h, it does not wait for s.
    k = (s * s) * (w * c + (ax * bx + ay * by + az * bz) / 4)
    w, ax, ay, az, c, bx, by, bz = w * s, ax * s, ay * s, az * s, c * s, bx * s, by * s, bz * s
    return (w, ax, ay, az, c - k * w, bx - k * ax, by - k * ay, bz - k * az)


@_jit
def _pose(h):
    """``FiniteScrew.as_matrix`` (THEORY.md (e), H -> T): ``R`` row-major (9) and ``p`` (3)."""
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
    """``Ad`` of a twist ``(w; v)`` by ``(R, p)``: ``(R w; R v + p x R w)`` (THEORY.md (c))."""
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
    (``robot._express``): as is (world); ``v + w x p`` the frame origin's
    velocity (local_world_aligned); that and ``w`` rotated by ``R^T`` (local)."""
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
    """Velocity j of a floating (6) or planar (3) joint as a space twist: its
    local basis vector (robot._FLOATING_BASIS / _PLANAR_BASIS) moved by the
    motion frame's pose (R, t), i.e. (0; R e_k) for a translation along e_k,
    (R e_k; t x R e_k) for a rotation about it."""
    rotation = j >= 3 or (kind == PLANAR and j == 2)
    e_k = 2 if (kind == PLANAR and j == 2) else j % 3
    Wx, Wy, Wz = R[e_k], R[3 + e_k], R[6 + e_k]
    if rotation:
        return (Wx, Wy, Wz, t[1] * Wz - t[2] * Wy, t[2] * Wx - t[0] * Wz, t[0] * Wy - t[1] * Wx)
    return (0.0, 0.0, 0.0, Wx, Wy, Wz)


@_jit
def _rigid_h(px, py, pz, q0, qx, qy, qz):
    """Homogeneous screw of a translation p and unit quaternion (q0, qv):
    ``(q0, 2 qv, -p.qv / 2, q0 p + p x qv)`` (``robot._floating_h``)."""
    return (q0, 2 * qx, 2 * qy, 2 * qz, -0.5 * (px * qx + py * qy + pz * qz),
            q0 * px + (py * qz - pz * qy), q0 * py + (pz * qx - px * qz), q0 * pz + (px * qy - py * qx))


# ---------------------------------------------------------------------- lanes of a block
# A block's scratch is lane-last: screw component k of link i in lane b is
# H[i, k LANES + b]; row e of S is S[e LANES + b]. A loop over the lanes
# indexes one link's row (a 1-D view) at a constant plus the lane, so LLVM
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
def _params(P, i, start, n):
    """``P[i, start:start+n]`` as a tuple (n = 8 or 12)."""
    if n == 8:
        return (P[i, start], P[i, start + 1], P[i, start + 2], P[i, start + 3],
                P[i, start + 4], P[i, start + 5], P[i, start + 6], P[i, start + 7])
    return (P[i, start], P[i, start + 1], P[i, start + 2], P[i, start + 3],
            P[i, start + 4], P[i, start + 5], P[i, start + 6], P[i, start + 7],
            P[i, start + 8], P[i, start + 9], P[i, start + 10], P[i, start + 11])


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
def _multi_dof_h(q, k, P, i, kind):
    """``(h, status)``: a floating or planar joint's screw ``K G(q) K^-1``
    (``Robot._joint_h``), from its coordinates ``q[k:]``."""
    status = _OK
    if kind == FLOATING:  # [x y z qx qy qz qw]
        qx, qy, qz, qw = q[k + 3], q[k + 4], q[k + 5], q[k + 6]
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if not norm >= 1e-12:
            status = _ZERO_QUATERNION
            norm = 1.0
        s = 1.0 / norm
        G = _rigid_h(q[k], q[k + 1], q[k + 2], qw * s, qx * s, qy * s, qz * s)
    else:  # planar [x y theta]: a rotation theta about z, then the translation (x, y)
        half = q[k + 2] / 2
        sin, cos = _sincos(half)
        if not abs(half) < SINCOS_LIMIT:
            sin, cos = math.sin(half), math.cos(half)
        G = _rigid_h(q[k], q[k + 1], 0.0, cos, 0.0, 0.0, sin)
    return _normalize(_product(_product(_params(P, i, _KINV, 8), G), _params(P, i, _K, 8))), status


@_jit_block
def _multi_dof_lanes(Q, b0, nb, i, p, kind, k, P, H):
    """A floating or planar joint, one lane at a time (rare joints, not
    vectorized): ``h_chain = K G(q) K^-1 △ h_chain[parent]``. Returns a status code."""
    status = _OK
    for b in range(nb):
        h, s = _multi_dof_h(Q[b0 + b], k, P, i, kind)
        status = max(status, s)
        _set_lane(H[i], b, _product(h, _lane(H[p], b)))
    return status


@_jit_block
def _chain_block(Q, b0, nb, plan, P, H, S, Qt):
    """``h_chain`` of every plan link for configurations ``b0 .. b0+nb-1``
    (``Robot._chain_h``): ``h_joint △ h_chain[parent]``, normalised, into the
    rows of H the plan names (row F: the identity). Returns a status code."""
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
        i, p, kind, k = plan[r, _LINK], plan[r, _PARENT], plan[r, _KIND], plan[r, _QI]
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
                _sincos_lanes(x, nb, S)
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
            status = max(status, _multi_dof_lanes(Q, b0, nb, i, p, kind, k, P, H))
    return status


# ---------------------------------------------------------------------- FK and Jacobian of a range
# One signature each: C-contiguous float64 / int64 arrays, which the wrappers
# below guarantee (a literal argument would otherwise compile another copy).

if AVAILABLE:
    _Q, _PLAN, _PARAMS = float64[:, ::1], int64[:, ::1], float64[:, ::1]
    _SIG_FK_RANGE = int64(_Q, int64, int64, _PLAN, _PARAMS, float64[:, :, :, ::1], int64)
    _SIG_JAC_RANGE = int64(_Q, int64, int64, _PLAN, _PARAMS, int64, float64[:, :, ::1])
    _SIG_FK_ONE = int64(float64[:], _PARAMS, float64[:, :, ::1])  # q: any stride
    _SIG_FK = int64(_Q, _PLAN, _PARAMS, float64[:, :, :, ::1], int64)
    _SIG_JAC = int64(_Q, _PLAN, _PARAMS, int64, float64[:, :, ::1])
    _SIG_JAC_ONE = int64(float64[:], _PLAN, _PARAMS, int64, float64[:, ::1])
else:  # pragma: no cover
    _SIG_FK_RANGE = _SIG_JAC_RANGE = _SIG_FK_ONE = _SIG_FK = _SIG_JAC = _SIG_JAC_ONE = None


@_jit
def _scratch_h(F):
    """A block's screws: F links and the identity (row F), lane-last."""
    H = np.empty((F + 1, 8 * LANES))
    for b in range(LANES):
        _set_lane(H[F], b, (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    return H


@_jit
def _write_rows(flat, T, b0, nb, K):
    """A block's poses (lane-last in ``T``) into ``out``'s rows, each
    configuration's ``K`` 4x4 matrices in memory order."""
    for b in range(nb):
        o = (b0 + b) * K * 16
        for slot in range(K):
            t = slot * 12 * LANES + b
            for e in range(12):
                flat[o + e] = T[t + e * LANES]
            flat[o + 12], flat[o + 13], flat[o + 14], flat[o + 15] = 0.0, 0.0, 0.0, 1.0
            o += 16


@_jit
def _write_rows_streaming(flat, T, b0, nb, K):
    """``_write_rows`` with streaming stores (whole cache lines: each
    configuration's rows are 16 K contiguous doubles). A second loop on
    purpose: one loop testing a flag per store ran several times slower."""
    for b in range(nb):
        o = (b0 + b) * K * 16
        for slot in range(K):
            t = slot * 12 * LANES + b
            for e in range(12):
                _stream_store(flat, o + e, T[t + e * LANES])
            _stream_store(flat, o + 12, 0.0)
            _stream_store(flat, o + 13, 0.0)
            _stream_store(flat, o + 14, 0.0)
            _stream_store(flat, o + 15, 1.0)
            o += 16


@_jit_block(signature=_SIG_FK_RANGE)
def _fk_range(Q, start, stop, plan, P, out, stream):
    """FK of configurations ``start .. stop-1`` into ``out (B, K, 4, 4)``,
    with streaming stores if ``stream`` (``STREAM_MIN_BYTES``); a status code."""
    H = _scratch_h(P.shape[0])
    S = np.empty(_NS * LANES)
    Qt = np.zeros(Q.shape[1] * LANES)  # lanes past a short last block stay finite
    K = out.shape[1]
    T = np.empty(K * 12 * LANES)  # the block's poses, lane-last
    flat = out.reshape(out.size)
    status = _OK
    F = P.shape[0]
    for b0 in range(start, stop, LANES):
        nb = min(LANES, stop - b0)
        status = max(status, _chain_block(Q, b0, nb, plan, P, H, S, Qt))
        for r in range(plan.shape[0]):
            slot = plan[r, _SLOT]
            if slot < 0:
                continue
            M = _params(P, plan[r, _LINK], _M, 12)
            row, Ts = plan[r, _ROW], T[slot * 12 * LANES:(slot + 1) * 12 * LANES]
            if row == F:  # below the root's fixed joints: T(identity) @ M = M, exactly
                for b in range(nb):
                    _set_pose(Ts, 0, b, M[0:3] + M[4:7] + M[8:11], (M[3], M[7], M[11]))
                continue
            Hi = H[row]
            for b in range(nb):  # T_world_i = T(h_chain) @ M_i
                R, p = _pose(_lane(Hi, b))
                Rf, pf = _times_M(R, p, M)
                _set_pose(Ts, 0, b, Rf, pf)
        if stream:
            _write_rows_streaming(flat, T, b0, nb, K)
        else:
            _write_rows(flat, T, b0, nb, K)
    if stream:
        _store_fence()
    return status


@_jit_block
def _multi_dof_columns(b0, nb, i, kind, v, ref, P, H, S, out):
    """Columns v.. of a floating or planar joint, one lane at a time (rare):
    its local basis moved by the motion frame's pose ``T(h_chain) @ K``."""
    K = _params(P, i, _K, 8)
    Hi = H[i]
    for b in range(nb):
        R, t = _pose(_normalize(_product(K, _lane(Hi, b))))
        Rf, pf = _get_pose(S, _POSE, b)
        for j in range(6 if kind == FLOATING else 3):
            col = _expressed(ref, Rf, pf, _basis_twist(kind, j, R, t))
            for e in range(6):
                out[b0 + b, e, v + j] += col[e]


@_jit_block(signature=_SIG_JAC_RANGE)
def _jacobian_range(Q, start, stop, plan, P, ref, out):
    """Jacobian of the plan's last link for configurations ``start .. stop-1``
    into ``out (B, 6, nv)``; a status code."""
    H = _scratch_h(P.shape[0])
    S = np.empty(_NS * LANES)
    Qt = np.zeros(Q.shape[1] * LANES)  # lanes past a short last block stay finite
    f = plan[plan.shape[0] - 1, _LINK]
    Mf = _params(P, f, _M, 12)
    status = _OK
    for b0 in range(start, stop, LANES):
        nb = min(LANES, stop - b0)
        status = max(status, _chain_block(Q, b0, nb, plan, P, H, S, Qt))
        Hf = H[plan[plan.shape[0] - 1, _ROW]]
        for b in range(nb):  # the frame's pose, for the reference
            R, p = _pose(_lane(Hf, b))
            Rf, pf = _times_M(R, p, Mf)
            _set_pose(S, _POSE, b, Rf, pf)
        out[b0:b0 + nb] = 0.0
        for r in range(plan.shape[0]):
            i, p, kind, v = plan[r, _LINK], plan[r, _PARENT], plan[r, _KIND], plan[r, _VI]
            if v < 0:
                continue
            if kind != REVOLUTE and kind != PRISMATIC:
                _multi_dof_columns(b0, nb, i, kind, v, ref, P, H, S, out)
                continue
            Hp = H[p]  # the identity's row at the root
            m = P[i, _MULT]
            xi = (P[i, _XI], P[i, _XI + 1], P[i, _XI + 2], P[i, _XI + 3], P[i, _XI + 4], P[i, _XI + 5])
            for b in range(nb):
                # The derivative law: Ad_{h_chain(parent)} xi, times the mimic multiplier.
                R, t = _pose(_lane(Hp, b))
                tw = _moved(R, t, xi)
                tw = (m * tw[0], m * tw[1], m * tw[2], m * tw[3], m * tw[4], m * tw[5])
                Rf, pf = _get_pose(S, _POSE, b)
                col = _expressed(ref, Rf, pf, tw)
                o = _COL * LANES + b
                for e in range(6):
                    S[o + e * LANES] = col[e]
            for b in range(nb):  # += : a mimic leader collects its followers
                for e in range(6):
                    out[b0 + b, e, v] += S[(_COL + e) * LANES + b]
    return status


# ---------------------------------------------------------------------- entry points
# Small batches run on the calling thread (no thread start-up).


@_jit
def _chain_one(q, plan, P, H):
    """``_chain_block`` for one configuration, in registers (the block code's
    per-link loop set-up would dominate a single lane): the same helpers in
    the same order, hence the same bits. ``H``: ``F + 1 + L`` rows of at
    least 8, row F the identity. ``plan`` may hold its integers as floats
    (the lean FK's packed model). Returns a status code."""
    for k in range(q.shape[0]):
        if not abs(q[k]) < np.inf:
            return _NONFINITE
    status = _OK
    CS = H[P.shape[0] + 1:]
    # The joints' (cos, 2 sin) first: independent of each other, they then
    # stay off the chain's critical path (the products along the tree).
    for r in range(plan.shape[0]):
        i, kind = int(plan[r, _LINK]), int(plan[r, _KIND])
        if kind == REVOLUTE or kind == PRISMATIC:
            x = P[i, _MULT] * q[int(plan[r, _QI])] + P[i, _OFFSET]
            if kind == REVOLUTE:
                s, c = _sincos(x / 2)
                if not abs(x / 2) < SINCOS_LIMIT:
                    s, c = math.sin(x / 2), math.cos(x / 2)
                CS[r, 0], CS[r, 1] = c, 2 * s
            else:
                CS[r, 0], CS[r, 1] = 1.0, x
    for r in range(plan.shape[0]):
        i, p, kind, k = int(plan[r, _LINK]), int(plan[r, _PARENT]), int(plan[r, _KIND]), int(plan[r, _QI])
        if kind == FIXED:  # kept in the parent's row
            continue
        if kind == REVOLUTE or kind == PRISMATIC:
            xi = (P[i, _XI], P[i, _XI + 1], P[i, _XI + 2], P[i, _XI + 3], P[i, _XI + 4], P[i, _XI + 5])
            h = _joint_product(CS[r, 0], CS[r, 1], xi, _params(H, p, 0, 8))
        else:
            hj, st = _multi_dof_h(q, k, P, i, kind)
            status = max(status, st)
            h = _product(hj, _params(H, p, 0, 8))
        H[i, 0], H[i, 1], H[i, 2], H[i, 3], H[i, 4], H[i, 5], H[i, 6], H[i, 7] = h
    return status


@_kernel(_SIG_FK_ONE)
def _fk_one(q, model, out):
    """One configuration ``q (nq,)`` -> ``out (K, 4, 4)``; a status code.

    The lean path, with three arguments (each costs numba ~40 ns to unbox):
    ``model`` is ``pack_lean``'s array, the robot's P, its plan of all frames
    and the scratch (reused: the GIL is held during the call)."""
    F, L = int(model[0, 0]), int(model[0, 1])
    P, plan, H = model[1:1 + F], model[1 + F:1 + F + L], model[1 + F + L:]
    status = _chain_one(q, plan, P, H)
    if status == _NONFINITE:
        return status
    last = -1  # links below fixed joints share a row: T(h) once for them all
    R, t = _pose((1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    for r in range(L):
        s = int(plan[r, _SLOT])
        if s < 0:
            continue
        row = int(plan[r, _ROW])
        if row != last:
            R, t = _pose(_params(H, row, 0, 8))
            last = row
        Rf, p = _times_M(R, t, _params(P, int(plan[r, _LINK]), _M, 12))
        out[s, 0, 0], out[s, 0, 1], out[s, 0, 2], out[s, 0, 3] = Rf[0], Rf[1], Rf[2], p[0]
        out[s, 1, 0], out[s, 1, 1], out[s, 1, 2], out[s, 1, 3] = Rf[3], Rf[4], Rf[5], p[1]
        out[s, 2, 0], out[s, 2, 1], out[s, 2, 2], out[s, 2, 3] = Rf[6], Rf[7], Rf[8], p[2]
        out[s, 3, 0], out[s, 3, 1], out[s, 3, 2], out[s, 3, 3] = 0.0, 0.0, 0.0, 1.0
    return status


@_kernel(_SIG_JAC_ONE)
def _jacobian_one(q, plan, P, ref, out):
    """One configuration's Jacobian ``out (6, nv)`` of the plan's last link; a
    status code. ``_jacobian_range`` one column at a time, in registers."""
    H = np.empty((P.shape[0] + 1 + plan.shape[0], 8))
    H[P.shape[0], :] = 0.0
    H[P.shape[0], 0] = 1.0  # the identity
    status = _chain_one(q, plan, P, H)
    if status == _NONFINITE:
        return status
    last = plan.shape[0] - 1
    R, t = _pose(_params(H, plan[last, _ROW], 0, 8))
    Rf, pf = _times_M(R, t, _params(P, plan[last, _LINK], _M, 12))
    out[:, :] = 0.0
    for r in range(plan.shape[0]):
        i, p, kind, v = plan[r, _LINK], plan[r, _PARENT], plan[r, _KIND], plan[r, _VI]
        if v < 0:
            continue
        if kind == REVOLUTE or kind == PRISMATIC:
            m = P[i, _MULT]
            R, t = _pose(_params(H, p, 0, 8))
            tw = _moved(R, t, (P[i, _XI], P[i, _XI + 1], P[i, _XI + 2], P[i, _XI + 3], P[i, _XI + 4], P[i, _XI + 5]))
            col = _expressed(ref, Rf, pf, (m * tw[0], m * tw[1], m * tw[2], m * tw[3], m * tw[4], m * tw[5]))
            for e in range(6):
                out[e, v] += col[e]
            continue
        R, t = _pose(_normalize(_product(_params(P, i, _K, 8), _params(H, i, 0, 8))))
        for j in range(6 if kind == FLOATING else 3):
            col = _expressed(ref, Rf, pf, _basis_twist(kind, j, R, t))
            for e in range(6):
                out[e, v + j] += col[e]
    return status


@_kernel(_SIG_FK, parallel=True)
def _fk_batch(Q, plan, P, out, stream):
    """``Q (B, nq)`` -> ``out (B, K, 4, 4)``; returns a status code (0: fine)."""
    B = Q.shape[0]
    if B < PARALLEL_MIN_BATCH:
        return _fk_range(Q, 0, B, plan, P, out, stream)
    status = 0
    for c in prange((B + _CHUNK - 1) // _CHUNK):
        status += _fk_range(Q, c * _CHUNK, min(B, (c + 1) * _CHUNK), plan, P, out, stream)
    return status


@_kernel(_SIG_JAC, parallel=True)
def _jacobian_batch(Q, plan, P, ref, out):
    """``Q (B, nq)`` -> ``out (B, 6, nv)`` of the plan's last link; a status code."""
    B = Q.shape[0]
    if B < PARALLEL_MIN_BATCH:
        return _jacobian_range(Q, 0, B, plan, P, ref, out)
    status = 0
    for c in prange((B + _CHUNK - 1) // _CHUNK):
        status += _jacobian_range(Q, c * _CHUNK, min(B, (c + 1) * _CHUNK), plan, P, ref, out)
    return status


def _entry(kernel):
    """The compiled function behind a one-signature dispatcher, called without
    numba's type dispatch (~0.1 us less per call; the wrappers guarantee the
    types); the dispatcher itself if that internal moves."""
    try:
        return kernel.overloads[kernel.signatures[0]].entry_point
    except (AttributeError, IndexError, KeyError):  # pragma: no cover
        return kernel


# ---------------------------------------------------------------------- packing a Robot


def pack(robot) -> np.ndarray:
    """The per-link parameters ``P (F, 36)`` (see the module docstring)."""
    F = len(robot.frame_names)
    P = np.zeros((F, _NP))
    P[:, _MULT] = robot.link_mult
    P[:, _OFFSET] = robot.link_offset
    P[:, _XI:_XI + 6] = robot.link_xi
    P[:, _M:_M + 12] = robot.link_M[:, :3, :4].reshape(F, 12)
    K = FiniteScrew.from_matrix(robot.link_K)
    P[:, _K:_K + 8] = K.homogeneous
    P[:, _KINV:_KINV + 8] = K.inverse().homogeneous
    return P


def pack_lean(P: np.ndarray, plan: np.ndarray) -> np.ndarray:
    """One array for the lean FK: a header row ``(F, L)``, ``P``, the plan
    (as floats, exact), then the scratch of ``F + 1 + L`` rows, row F of it
    the identity screw."""
    F, L = P.shape[0], plan.shape[0]
    model = np.zeros((1 + F + L + F + 1 + L, _NP))
    model[0, :2] = F, L
    model[1:1 + F] = P
    model[1 + F:1 + F + L, :plan.shape[1]] = plan
    model[1 + F + L + F, 0] = 1.0
    return model


def make_plan(robot, links, slots=None) -> np.ndarray:
    """The plan rows of ``links`` (any order; ancestors are added), parents first."""
    F = len(robot.frame_names)
    needed = np.flatnonzero(robot.ancestors[np.asarray(links, dtype=np.int64)].any(axis=0))
    plan = np.empty((len(needed), 7), dtype=np.int64)
    plan[:, _LINK] = needed
    kind = np.asarray(robot.link_type)[needed]
    plan[:, _KIND] = np.where(robot.link_q[needed] < 0, FIXED, kind)
    plan[:, _QI] = robot.link_q[needed]
    plan[:, _VI] = robot.link_v[needed]
    plan[:, _SLOT] = -1
    row = {-1: F}  # link -> the row of its screw; the root's parent: the identity
    for r, i in enumerate(needed):
        parent = int(robot.link_parent[i])
        plan[r, _PARENT] = row[parent]
        row[int(i)] = plan[r, _ROW] = row[parent] if plan[r, _KIND] == FIXED else int(i)
    if slots is not None:
        where = {link: r for r, link in enumerate(needed)}
        for slot, link in enumerate(links):
            plan[where[int(link)], _SLOT] = slot
    return plan


def max_output_bytes() -> int:
    """The largest result allowed: ``$FINITE_SCREW_MAX_BYTES`` or ``DEFAULT_MAX_BYTES``."""
    value = os.environ.get(MAX_BYTES_ENV)
    if not value:
        return DEFAULT_MAX_BYTES
    try:
        return int(float(value))
    except ValueError:
        raise InvalidInputError(f"{MAX_BYTES_ENV}: expected a number of bytes, got {value!r}") from None


def check_output_bytes(what: str, batch: tuple, inner: tuple) -> None:
    """InvalidInputError when a result of shape ``batch + inner`` exceeds ``max_output_bytes()``."""
    n = 8 * math.prod(batch) * math.prod(inner)
    if n <= _SMALL_BYTES:
        return
    limit = max_output_bytes()
    if n > limit:
        B = math.prod(batch)
        hint = "pass frames=[...] to keep fewer frames, or " if what == "forward_kinematics" else ""
        raise InvalidInputError(
            f"{what}: the result for {B} configurations, shape {batch + inner} float64, needs "
            f"{n} bytes ({n / 2**30:.2f} GiB), above the limit of {limit} bytes "
            f"(${MAX_BYTES_ENV}, default {DEFAULT_MAX_BYTES}); {hint}stream q in chunks: "
            f"for start, x in finite_screw.iter_chunks(robot.{what}, q, chunk=10000): ..."
        )


def check_out(out, shape: tuple, q) -> np.ndarray:
    """``out`` if it can take a result of ``shape`` (a writeable C-contiguous
    float64 array of exactly that shape, not overlapping ``q``), else
    InvalidInputError naming what is wrong."""
    if not isinstance(out, np.ndarray):
        raise InvalidInputError(f"out: expected a numpy array of shape {shape} float64, got {type(out).__name__}")
    problems = []
    if out.shape != shape:
        problems.append(f"shape {out.shape}, expected {shape}")
    if out.dtype != np.float64:
        problems.append(f"dtype {out.dtype}, expected float64")
    if not out.flags.c_contiguous:
        problems.append("not C-contiguous")
    if not out.flags.writeable:
        problems.append("read-only")
    if not problems and isinstance(q, np.ndarray) and np.may_share_memory(out, q):
        problems.append("it overlaps q")
    if problems:
        raise InvalidInputError("out: " + "; ".join(problems))
    return out


def frame_list(robot, frames) -> list[int]:
    """Frame indices of ``frames`` (None: all, in ``frame_names`` order)."""
    if frames is None:
        return list(range(len(robot.frame_names)))
    if isinstance(frames, (str, int, np.integer)):
        raise InvalidInputError(f"frames: expected a sequence of frame names or indices, got {frames!r}")
    return [robot.frame_index(f) for f in frames]


def in_chunks(fn, q: np.ndarray, inner: tuple, what: str, robot, *args, out=None) -> np.ndarray:
    """``fn(robot, q, *args)`` over the leading axes of ``q (..., nq)``, a
    chunk of configurations at a time, into one ``(..., *inner)`` result
    (``out`` when given, checked by ``check_out``): bounds the numpy path's
    temporaries (several times the result) to about ``NUMPY_CHUNK_BYTES``
    of result per chunk."""
    batch = q.shape[:-1]
    if out is None:
        check_output_bytes(what, batch, inner)
    B = math.prod(batch)
    chunk = max(1, NUMPY_CHUNK_BYTES // (8 * max(1, math.prod(inner))))
    if B <= chunk and out is None:
        return fn(robot, q, *args)
    Q = q.reshape(B, q.shape[-1])
    result = np.empty((B,) + inner) if out is None else out.reshape((B,) + inner)
    for start in range(0, B, chunk):
        result[start:start + chunk] = fn(robot, Q[start:start + chunk], *args)
    return result.reshape(batch + inner) if out is None else out


# ---------------------------------------------------------------------- choosing and binding


def resolve(backend: str) -> str:
    """``"numpy"`` or ``"numba"`` for a ``backend`` argument; ``"auto"`` reads
    ``$FINITE_SCREW_BACKEND``, else picks numba when it imports."""
    if backend not in BACKENDS:
        raise InvalidInputError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        env = os.environ.get(BACKEND_ENV, "").strip().lower()
        if env in ("", "auto"):
            return "numba" if AVAILABLE else "numpy"
        if env not in ("numpy", "numba"):
            raise InvalidInputError(f"${BACKEND_ENV}: expected 'numpy', 'numba' or 'auto', got {env!r}")
        backend = env
    if backend == "numba" and not AVAILABLE:
        raise ImportError("backend='numba' needs numba: pip install 'finite-screw[fast]'")
    return backend


class _Cache:
    """The kernels bound to one robot, kept as ``robot._fast``: ``numba`` (its
    ``Compiled``), ``auto`` (what "auto" picked: that or None, so that
    ``$FINITE_SCREW_BACKEND`` is read once per robot) and ``fk_numba`` /
    ``fk_auto`` (their FK, read by ``Robot.forward_kinematics`` itself: the
    lean path). Unset until bound. It pickles and deep-copies as an empty
    cache: the robot stays picklable, and a copy binds its own kernels."""

    __slots__ = ("numba", "auto", "fk_numba", "fk_auto")

    def __reduce__(self):
        return (_Cache, ())


def bind(robot, backend: str):
    """The ``Compiled`` kernels of ``robot`` if ``backend`` picks numba, else
    None; cached on the robot (``robot._fast``, a ``_Cache``)."""
    choice = resolve(backend)
    cache = robot.__dict__.get("_fast")
    if cache is None:
        cache = _Cache()
        object.__setattr__(robot, "_fast", cache)  # Robot is frozen; this is a cache
    compiled = None
    if choice == "numba":
        compiled = getattr(cache, "numba", None)
        if compiled is None:
            compiled = cache.numba = Compiled(robot)
            cache.fk_numba = compiled.forward_kinematics
    if backend == "auto":
        cache.auto = compiled
        if compiled is not None:
            cache.fk_auto = compiled.forward_kinematics
    return compiled


class Compiled:
    """A Robot's packed arrays and plans, and the calls into the kernels."""

    name = "numba"

    def __init__(self, robot):
        self.robot = robot
        self.nq = robot.nq
        self.nv = robot.nv
        F = len(robot.frame_names)
        self.P = pack(robot)
        self.plan_all = make_plan(robot, np.arange(F), slots=True)
        self._fk_shape_one = (F, 4, 4)
        self._q_shape_one = (robot.nq,)
        self._frame_plans: dict = {}
        self._jacobian_plans: dict = {}
        self._fk_batch = _entry(_fk_batch)
        self._jacobian_batch = _entry(_jacobian_batch)
        self._jacobian_one = _entry(_jacobian_one)
        self.forward_kinematics = self._lean_forward_kinematics()

    # ------------------------------------------------------------------ FK

    def _lean_forward_kinematics(self):
        """``forward_kinematics`` with a lean path for one configuration (a
        float64 array of shape (nq,), all frames): two checks, one allocation,
        one call, every name a closure variable (faster than attributes)."""
        kernel, model, raise_ = _entry(_fk_one), pack_lean(self.P, self.plan_all), self._raise
        shape_q, shape_out, ndarray, float64_, empty = self._q_shape_one, self._fk_shape_one, np.ndarray, _FLOAT64, np.empty
        general = self._forward_kinematics

        def forward_kinematics(q, frames=None, out=None):
            if out is None and frames is None and type(q) is ndarray and q.dtype is float64_ and q.shape == shape_q:
                out = empty(shape_out)
                if kernel(q, model, out):
                    raise_(q)
                return out
            return general(q, frames, out)

        return forward_kinematics

    def _forward_kinematics(self, q, frames, out=None) -> np.ndarray:
        """``Robot.forward_kinematics`` on the kernels, any batch."""
        if frames is None:
            plan, K, index = self.plan_all, self._fk_shape_one[0], None
        else:
            plan, K, index = self._plan_for(frames)
        q = self._as_q(q)
        batch = q.shape[:-1]
        inner = (K if index is None else len(index), 4, 4)
        if out is None:
            check_output_bytes("forward_kinematics", batch, inner)
        else:
            check_out(out, batch + inner, q)
        Q = self._rows(q)
        B = Q.shape[0]
        direct = out is not None and index is None  # the kernel writes into the caller's array
        result = out.reshape((B, K, 4, 4)) if direct else np.empty((B, K, 4, 4))
        stream = result.nbytes >= STREAM_MIN_BYTES and (direct or result.nbytes < FRESH_PAGES_BYTES)
        if self._fk_batch(Q, plan, self.P, result, int(stream)):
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
        """``(plan, K, index)`` for a frame subset: a repeated frame is evaluated
        once and ``index`` (else None) picks the requested order back out."""
        if isinstance(frames, (str, int, np.integer)):
            frame_list(self.robot, frames)  # raises: not a sequence
        key = tuple(frames)
        try:
            hit = self._frame_plans.get(key)
        except TypeError:  # an unhashable entry: frame_index names it
            hit = None
        if hit is None:
            idx = frame_list(self.robot, key)
            uniq = list(dict.fromkeys(idx))
            index = None if len(uniq) == len(idx) else np.array([uniq.index(f) for f in idx])
            hit = (make_plan(self.robot, uniq, slots=True), len(uniq), index)
            self._frame_plans[key] = hit
        return hit

    # ------------------------------------------------------------------ Jacobian

    def jacobian(self, q, frame, reference: str, out=None) -> np.ndarray:
        """``Robot.jacobian`` on the kernels."""
        key = (frame, reference)
        try:
            hit = self._jacobian_plans.get(key)
        except TypeError:  # an unhashable frame: frame_index names it
            hit = None
        if hit is None:
            from .model import check_reference

            f = self.robot.frame_index(frame)
            check_reference(reference)
            hit = (make_plan(self.robot, [f]), _REF_CODE[reference])
            self._jacobian_plans[key] = hit
        plan, ref = hit
        if out is None and type(q) is np.ndarray and q.dtype is _FLOAT64 and q.shape == self._q_shape_one:
            out = np.empty((6, self.nv))  # one configuration: the lean path
            if self._jacobian_one(q, plan, self.P, ref, out):
                self._raise(q)
            return out
        q = self._as_q(q)
        batch = q.shape[:-1]
        if out is None:
            check_output_bytes("jacobian", batch, (6, self.nv))
        else:
            check_out(out, batch + (6, self.nv), q)
        Q = self._rows(q)
        result = np.empty((Q.shape[0], 6, self.nv)) if out is None else out.reshape((Q.shape[0], 6, self.nv))
        if self._jacobian_batch(Q, plan, self.P, ref, result):
            self._raise(q)
        return result.reshape(batch + (6, self.nv)) if out is None else out

    def jacobian_and_pose(self, q, frame, reference: str = "world"):
        """``(jacobian, pose of frame)`` (two kernel calls)."""
        return self.jacobian(q, frame, reference), self.forward_kinematics(q, (frame,))[..., 0, :, :]

    # ------------------------------------------------------------------ input

    def _as_q(self, q) -> np.ndarray:
        """``q`` as float64 ``(..., nq)``; the shape is checked here (as
        ``Robot.check_q`` does), finiteness in the kernel."""
        try:
            q = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"q: cannot convert to a float64 array ({exc})") from None
        if q.ndim < 1 or q.shape[-1] != self.nq:
            raise InvalidInputError(f"q: expected shape (..., {self.nq}), got {q.shape}")
        return q

    def _rows(self, q: np.ndarray) -> np.ndarray:
        """``q (..., nq)`` as the C-contiguous ``(B, nq)`` the kernels take."""
        return np.ascontiguousarray(q.reshape(math.prod(q.shape[:-1]), self.nq))

    def _raise(self, q):
        """A kernel reported bad input: raise what the numpy path raises."""
        self.robot.check_q(q)  # NaN / inf, with the index of the first
        raise InvalidInputError("q: a floating joint's quaternion (qx qy qz qw) is zero")


def iter_chunks(method, q, chunk: int = 10_000, **kwargs):
    """Stream a large batch through ``method`` (``robot.forward_kinematics``
    or ``robot.jacobian``, with its keyword arguments): yields ``(start,
    result)`` for ``q[start:start + chunk]``, ``q`` flattened to ``(B, nq)``,
    so that at most one chunk's result is alive at a time, e.g.
    ``for start, T in iter_chunks(robot.forward_kinematics, q, frames=["tool"])``."""
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InvalidInputError(f"chunk: expected a positive number of configurations, got {chunk!r}")
    robot = method.__self__
    q = robot.check_q(q)
    Q = q.reshape(math.prod(q.shape[:-1]), robot.nq)
    for start in range(0, Q.shape[0], chunk):
        yield start, method(Q[start:start + chunk], **kwargs)
