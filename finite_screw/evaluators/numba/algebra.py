"""The compiled backend's one algebra module, shared by the first- and the
second-order kernels: the homogeneous triangle product (Eq. 13,
docs/conventions.md), its 1-DoF special case, normalisation, the pose
``T(H)``, the rigid-motion screw, the adjoint, a twist expressed in a
reference, the screw cross product (Eq. 14) and the zero-quaternion check.

A homogeneous screw ``H = (w, a, c, b)`` is an 8-tuple of floats, so that it
lives in registers: no temporaries per node. The second order's twists are
6-arrays written in place (its kernels loop over them). The numpy reference
of every function is ``finite_screw.homogeneous`` (the homogeneous form) and
``finite_screw.algebra`` (twists); tests/test_backend_parity.py holds them to it.
"""

from __future__ import annotations

import math

from .layout import _OK, _ZERO_QUATERNION, _jit

@_jit
def _product(h1, h2):
    """Homogeneous triangle product ``h1 △ h2``, h1 applied first (Eq. 13,
    docs/conventions.md); the same expression, term for term, as ``finite_screw.homogeneous.product``."""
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
    """``finite_screw.homogeneous.normalize``: scale to ``w^2 + |a|^2/4 = 1``, project onto ``w c + a.b/4 = 0``.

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
def _rigid_h(px, py, pz, q0, qx, qy, qz):
    """Homogeneous screw of a translation p and unit quaternion (q0, qv):
    ``(q0, 2 qv, -p.qv / 2, q0 p + p x qv)`` (``finite_screw.homogeneous.rigid_h``)."""
    return (q0, 2 * qx, 2 * qy, 2 * qz, -0.5 * (px * qx + py * qy + pz * qz),
            q0 * px + (py * qz - pz * qy), q0 * py + (pz * qx - px * qz), q0 * pz + (px * qy - py * qx))


@_jit
def _unit_quaternion(qx, qy, qz, qw):
    """``(1 / |q|, status)``: the scale that makes ``(qx, qy, qz, qw)`` unit, and
    ``_ZERO_QUATERNION`` (scale 1) below a norm of 1e-12, as
    ``finite_screw.homogeneous.unit_quaternion`` refuses it."""
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if not norm >= 1e-12:
        return 1.0, _ZERO_QUATERNION
    return 1.0 / norm, _OK


# ---------------------------------------------------------------------- twists as 6-arrays (second order)


@_jit
def _bracket(x, y, out):
    """Screw cross product (Eq. 14) of twists (w; v): ``(wx × wy; wx × vy + vx × wy)``
    (``finite_screw.algebra.cross``)."""
    out[0] = x[1] * y[2] - x[2] * y[1]
    out[1] = x[2] * y[0] - x[0] * y[2]
    out[2] = x[0] * y[1] - x[1] * y[0]
    out[3] = (x[1] * y[5] - x[2] * y[4]) + (x[4] * y[2] - x[5] * y[1])
    out[4] = (x[2] * y[3] - x[0] * y[5]) + (x[5] * y[0] - x[3] * y[2])
    out[5] = (x[0] * y[4] - x[1] * y[3]) + (x[3] * y[1] - x[4] * y[0])


@_jit
def _adjoint_inverse(R, p, tw, out):
    """``Ad_{T^-1} (w; v) = (R^T w; R^T (v - p × w))``, ``R (3, 3)``."""
    u0 = tw[3] - (p[1] * tw[2] - p[2] * tw[1])
    u1 = tw[4] - (p[2] * tw[0] - p[0] * tw[2])
    u2 = tw[5] - (p[0] * tw[1] - p[1] * tw[0])
    for i in range(3):
        out[i] = R[0, i] * tw[0] + R[1, i] * tw[1] + R[2, i] * tw[2]
        out[3 + i] = R[0, i] * u0 + R[1, i] * u1 + R[2, i] * u2


@_jit
def _shift(S, p, D):
    """``D = (w; v + w × p)``: a twist taken at the point ``p``."""
    D[0], D[1], D[2] = S[0], S[1], S[2]
    D[3] = S[3] + (S[1] * p[2] - S[2] * p[1])
    D[4] = S[4] + (S[2] * p[0] - S[0] * p[2])
    D[5] = S[5] + (S[0] * p[1] - S[1] * p[0])
