"""sin and cos for the compiled kernels: one branch-free polynomial evaluation
of both, so that a loop over lanes vectorizes (libm's ``sin`` and ``cos``
are two scalar calls). Kept because the core benchmark's "polynomial
sin/cos" rows earn it (``NumbaEvaluator(model, sincos="libm")`` turns it off).
"""

from __future__ import annotations

import math

from .layout import _SC, LANES, SINCOS_LIMIT, _jit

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

