"""Second-order kinematics compiled with numba: the numpy reference's math, per configuration.

The same derivation as ``finite_screw/evaluators/second_order.py``
(docs/second_order.md), one configuration at a time along the frame's path:

1. the chain ``h_l = h_joint(l) △ h_(l-1)`` in homogeneous form (the
   triangle product of Eq. 13, docs/chains.md);
2. the path's columns ``c_p`` (derivative law, Eq. 22-25): ``mult
   Ad_{h_(l-1)} xi`` for a 1-DoF joint, the local basis moved by ``K △ h_l``
   for a multi-DoF one. Where each velocity is one column of the path (no
   mimic leader and follower both on it) they are the frame's world
   Jacobian, which the first-order kernels (``evaluators/numba.py``)
   compute in lane blocks, with the frame's pose, before these kernels run
   (``_take_columns``; at batch 1e4 on panda, J-dot and the acceleration
   took 1.5x and 2x as long with the columns computed here);
3. the node velocities ``V_p`` (running sums of ``c_k v_k``) and the screw
   cross products (Eq. 14): ``J-dot`` columns ``V_p x c_p``, the acceleration
   ``sum c_p a_p + (V_p x c_p) v_p``, the Hessian ``c_k x c_p`` for ``k`` at or
   above ``p``;
4. the three references, as the numpy module's ``_express_dot``,
   ``frame_acceleration`` and ``kinematic_hessian``.

The kernels use public numba API only (``numba.njit``), keep no state
between calls and release the GIL (``nogil=True``): several threads may call
them at once. Each call allocates its own scratch arrays. They differ from
the numpy path in rounding only (the tests hold them to 1e-12).

Quaternions of floating and ball joints are checked for zero norm before the
kernel runs (the numpy path's InvalidInputError).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidInputError
from ..model import BALL, BASIS, FIXED, FLOATING, ONE_DOF, PLANAR, PRISMATIC, REVOLUTE, REFERENCES, Model
from ..screw import FiniteScrew
from ..settings import check_output_bytes
from .second_order import SecondOrderEvaluator, _Path

try:
    import numba
except ImportError as exc:  # pragma: no cover - depends on the install
    raise ImportError("the compiled second-order evaluator needs numba: pip install 'finite-screw[fast]'") from exc

__all__ = ["NumbaSecondOrderEvaluator"]

#: Multiply-adds may be fused (one rounding instead of two); no other IEEE rule is relaxed.
_FASTMATH = {"contract"}
_jit_kernel = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=_FASTMATH)
# The small helpers are inlined into the kernels: a call with array arguments
# costs reference counting that dominates their few flops.
_jit = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always", fastmath=_FASTMATH)
_WORLD, _LOCAL, _LWA = 0, 1, 2  # reference codes, REFERENCES order


# ---------------------------------------------------------------------- small kernels (in place)


@_jit
def _product(h1, h2, out):
    """Homogeneous triangle product, ``h1`` applied first (as screw._product)."""
    w1, a10, a11, a12, c1, b10, b11, b12 = h1[0], h1[1], h1[2], h1[3], h1[4], h1[5], h1[6], h1[7]
    w2, a20, a21, a22, c2, b20, b21, b22 = h2[0], h2[1], h2[2], h2[3], h2[4], h2[5], h2[6], h2[7]
    out[0] = w1 * w2 - (a10 * a20 + a11 * a21 + a12 * a22) / 4
    out[1] = w2 * a10 + w1 * a20 - 0.5 * (a11 * a22 - a12 * a21)
    out[2] = w2 * a11 + w1 * a21 - 0.5 * (a12 * a20 - a10 * a22)
    out[3] = w2 * a12 + w1 * a22 - 0.5 * (a10 * a21 - a11 * a20)
    out[4] = w2 * c1 + w1 * c2 - ((a10 * b20 + a11 * b21 + a12 * b22) + (a20 * b10 + a21 * b11 + a22 * b12)) / 4
    out[5] = (w2 * b10 + w1 * b20 - 0.5 * ((a11 * b22 - a12 * b21) + (b11 * a22 - b12 * a21))
              + c2 * a10 + c1 * a20)
    out[6] = (w2 * b11 + w1 * b21 - 0.5 * ((a12 * b20 - a10 * b22) + (b12 * a20 - b10 * a22))
              + c2 * a11 + c1 * a21)
    out[7] = (w2 * b12 + w1 * b22 - 0.5 * ((a10 * b21 - a11 * b20) + (b10 * a21 - b11 * a20))
              + c2 * a12 + c1 * a22)


@_jit
def _normalize(h):
    """In place: ``w^2 + |a|^2/4 = 1`` and ``w c + a.b/4 = 0`` (as screw._normalize)."""
    n = 1.0 / math.sqrt(h[0] * h[0] + (h[1] * h[1] + h[2] * h[2] + h[3] * h[3]) / 4)
    for i in range(8):
        h[i] *= n
    k = h[0] * h[4] + (h[1] * h[5] + h[2] * h[6] + h[3] * h[7]) / 4
    h[4] -= k * h[0]
    for i in range(3):
        h[5 + i] -= k * h[1 + i]


@_jit
def _pose(h, R, p):
    """``H -> (R, p)`` (as FiniteScrew.as_matrix)."""
    w, a0, a1, a2, c, b0, b1, b2 = h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7]
    aa = a0 * a0 + a1 * a1 + a2 * a2
    m = 1.0 / (w * w + aa / 4)  # 1 / n2
    # R = I + (w [a] + 1/2 [a]^2) / n2, with [a]^2 = a a^T - |a|^2 I
    d = 1.0 - 0.5 * aa * m
    wm, hm = w * m, 0.5 * m
    R[0, 0] = d + hm * a0 * a0
    R[1, 1] = d + hm * a1 * a1
    R[2, 2] = d + hm * a2 * a2
    R[0, 1] = -wm * a2 + hm * a0 * a1
    R[1, 0] = wm * a2 + hm * a1 * a0
    R[0, 2] = wm * a1 + hm * a0 * a2
    R[2, 0] = -wm * a1 + hm * a2 * a0
    R[1, 2] = -wm * a0 + hm * a1 * a2
    R[2, 1] = wm * a0 + hm * a2 * a1
    p[0] = (w * b0 - c * a0 + 0.5 * (a1 * b2 - a2 * b1)) * m
    p[1] = (w * b1 - c * a1 + 0.5 * (a2 * b0 - a0 * b2)) * m
    p[2] = (w * b2 - c * a2 + 0.5 * (a0 * b1 - a1 * b0)) * m


@_jit
def _cross(x, y, out):
    out[0] = x[1] * y[2] - x[2] * y[1]
    out[1] = x[2] * y[0] - x[0] * y[2]
    out[2] = x[0] * y[1] - x[1] * y[0]


@_jit
def _bracket(x, y, out):
    """Screw cross product (Eq. 14) of twists (w; v): ``(wx × wy; wx × vy + vx × wy)``."""
    out[0] = x[1] * y[2] - x[2] * y[1]
    out[1] = x[2] * y[0] - x[0] * y[2]
    out[2] = x[0] * y[1] - x[1] * y[0]
    out[3] = (x[1] * y[5] - x[2] * y[4]) + (x[4] * y[2] - x[5] * y[1])
    out[4] = (x[2] * y[3] - x[0] * y[5]) + (x[5] * y[0] - x[3] * y[2])
    out[5] = (x[0] * y[4] - x[1] * y[3]) + (x[3] * y[1] - x[4] * y[0])


@_jit
def _adjoint(R, p, tw, out):
    """``Ad (w; v) = (R w; R v + p × R w)``."""
    for i in range(3):
        out[i] = R[i, 0] * tw[0] + R[i, 1] * tw[1] + R[i, 2] * tw[2]
        out[3 + i] = R[i, 0] * tw[3] + R[i, 1] * tw[4] + R[i, 2] * tw[5]
    out[3] += p[1] * out[2] - p[2] * out[1]
    out[4] += p[2] * out[0] - p[0] * out[2]
    out[5] += p[0] * out[1] - p[1] * out[0]


@_jit
def _adjoint_inverse(R, p, tw, out):
    """``Ad_{T^-1} (w; v) = (R^T w; R^T (v - p × w))``."""
    u0 = tw[3] - (p[1] * tw[2] - p[2] * tw[1])
    u1 = tw[4] - (p[2] * tw[0] - p[0] * tw[2])
    u2 = tw[5] - (p[0] * tw[1] - p[1] * tw[0])
    for i in range(3):
        out[i] = R[0, i] * tw[0] + R[1, i] * tw[1] + R[2, i] * tw[2]
        out[3 + i] = R[0, i] * u0 + R[1, i] * u1 + R[2, i] * u2


@_jit
def _rigid_h(px, py, pz, qx, qy, qz, qw, out):
    """Homogeneous screw of ``(p, unit quaternion)`` (as numpy._rigid_h)."""
    out[0] = qw
    out[1], out[2], out[3] = 2 * qx, 2 * qy, 2 * qz
    out[4] = -0.5 * (px * qx + py * qy + pz * qz)
    out[5] = qw * px + (py * qz - pz * qy)
    out[6] = qw * py + (pz * qx - px * qz)
    out[7] = qw * pz + (px * qy - py * qx)


@_jit
def _joint_h(q, kind, k, mult, offset, xi, Kh, Kinv, out, tmp, G):
    """Node's joint screw at ``q`` (as numpy.joint_h)."""
    for i in range(8):
        out[i] = 0.0
    out[0] = 1.0
    if kind == 0 or k < 0:  # FIXED
        return
    if kind == 1 or kind == 2:  # REVOLUTE, PRISMATIC
        x = mult * q[k] + offset
        if kind == 1:
            s2 = 2 * math.sin(x / 2)
            out[0] = math.cos(x / 2)
            for i in range(3):
                out[1 + i] = s2 * xi[i]
                out[5 + i] = s2 * xi[3 + i]
        else:
            for i in range(3):
                out[5 + i] = x * xi[3 + i]
        return
    if kind == 3:  # FLOATING [x y z qx qy qz qw]
        n = math.sqrt(q[k + 3] ** 2 + q[k + 4] ** 2 + q[k + 5] ** 2 + q[k + 6] ** 2)
        _rigid_h(q[k], q[k + 1], q[k + 2], q[k + 3] / n, q[k + 4] / n, q[k + 5] / n, q[k + 6] / n, G)
    elif kind == 4:  # PLANAR [x y theta]
        th = q[k + 2]
        _rigid_h(q[k], q[k + 1], 0.0, 0.0, 0.0, math.sin(th / 2), math.cos(th / 2), G)
    else:  # BALL [qx qy qz qw]
        n = math.sqrt(q[k] ** 2 + q[k + 1] ** 2 + q[k + 2] ** 2 + q[k + 3] ** 2)
        _rigid_h(0.0, 0.0, 0.0, q[k] / n, q[k + 1] / n, q[k + 2] / n, q[k + 3] / n, G)
    # K G K^-1: K^-1 first, then G, then K
    _product(Kinv, G, tmp)
    _product(tmp, Kh, out)
    _normalize(out)


@_jit
def _one_dof_product(kind, x, xi, h2, out):
    """``h_joint(x) △ h2`` for a revolute (kind 1) or prismatic (kind 2) joint: the
    terms of ``_product`` with ``h_joint = (cos, 2 sin xi_w, 0, 2 sin xi_v)``, resp.
    ``(1, 0, 0, x xi_v)``, without its zeros."""
    w2, a20, a21, a22, c2, b20, b21, b22 = h2[0], h2[1], h2[2], h2[3], h2[4], h2[5], h2[6], h2[7]
    if kind == 1:
        c, s = math.cos(x / 2), 2 * math.sin(x / 2)
        s0, s1, s2 = s * xi[0], s * xi[1], s * xi[2]  # a1
        t0, t1, t2 = s * xi[3], s * xi[4], s * xi[5]  # b1
        out[0] = c * w2 - (s0 * a20 + s1 * a21 + s2 * a22) / 4
        out[1] = w2 * s0 + c * a20 - 0.5 * (s1 * a22 - s2 * a21)
        out[2] = w2 * s1 + c * a21 - 0.5 * (s2 * a20 - s0 * a22)
        out[3] = w2 * s2 + c * a22 - 0.5 * (s0 * a21 - s1 * a20)
        out[4] = c * c2 - ((s0 * b20 + s1 * b21 + s2 * b22) + (a20 * t0 + a21 * t1 + a22 * t2)) / 4
        out[5] = w2 * t0 + c * b20 - 0.5 * ((s1 * b22 - s2 * b21) + (t1 * a22 - t2 * a21)) + c2 * s0
        out[6] = w2 * t1 + c * b21 - 0.5 * ((s2 * b20 - s0 * b22) + (t2 * a20 - t0 * a22)) + c2 * s1
        out[7] = w2 * t2 + c * b22 - 0.5 * ((s0 * b21 - s1 * b20) + (t0 * a21 - t1 * a20)) + c2 * s2
    else:
        t0, t1, t2 = x * xi[3], x * xi[4], x * xi[5]  # b1
        out[0], out[1], out[2], out[3] = w2, a20, a21, a22
        out[4] = c2 - (a20 * t0 + a21 * t1 + a22 * t2) / 4
        out[5] = w2 * t0 + b20 - 0.5 * (t1 * a22 - t2 * a21)
        out[6] = w2 * t1 + b21 - 0.5 * (t2 * a20 - t0 * a22)
        out[7] = w2 * t2 + b22 - 0.5 * (t0 * a21 - t1 * a20)


@_jit
def _columns(q, kind, qi, mult, offset, xi, Kh, Kinv, col_node, col_tw, M, C, R, p, H, hj, tmp, G, Rc, pc,
             need_pose):
    """The path's columns ``C (P, 6)`` and (``need_pose``) the frame pose ``(R, p)``;
    ``H (L, 8)`` .. ``pc``: scratch."""
    L = kind.shape[0]
    for l in range(L):
        if l > 0 and (kind[l] == 0 or qi[l] < 0):  # a fixed joint: the parent's screw, exactly
            H[l, :] = H[l - 1]
            continue
        if l > 0 and (kind[l] == 1 or kind[l] == 2):
            _one_dof_product(kind[l], mult[l] * q[qi[l]] + offset[l], xi[l], H[l - 1], H[l])
            continue
        _joint_h(q, kind[l], qi[l], mult[l], offset[l], xi[l], Kh[l], Kinv[l], hj, tmp, G)
        if l == 0:
            H[0, :] = hj
        else:
            # Not renormalised: the norm w^2 + |a|^2/4 is multiplicative, so a product of unit
            # screws is unit to a few ulps per product, and _pose divides by it exactly.
            _product(hj, H[l - 1], H[l])
    for c in range(col_node.shape[0]):
        l = col_node[c]
        if kind[l] == 1 or kind[l] == 2:
            if l == 0:
                for i in range(6):
                    C[c, i] = mult[l] * col_tw[c, i]
            else:
                _pose(H[l - 1], Rc, pc)
                _adjoint(Rc, pc, col_tw[c], C[c])
                for i in range(6):
                    C[c, i] *= mult[l]
        else:
            _product(Kh[l], H[l], tmp)
            _normalize(tmp)
            _pose(tmp, Rc, pc)
            _adjoint(Rc, pc, col_tw[c], C[c])
    if not need_pose:  # the world reference needs no frame pose
        return
    # T = T(H_last) @ M
    _pose(H[L - 1], Rc, pc)
    for i in range(3):
        for j in range(3):
            R[i, j] = Rc[i, 0] * M[0, j] + Rc[i, 1] * M[1, j] + Rc[i, 2] * M[2, j]
        p[i] = Rc[i, 0] * M[0, 3] + Rc[i, 1] * M[1, 3] + Rc[i, 2] * M[2, 3] + pc[i]


@_jit
def _take_columns(J, Tf, b, col_v, C, R, p, need_pose):
    """``_columns`` read off the path's world Jacobian ``J (6, nv)`` (rows
    ``(v; w)``, from the lane-blocked first-order kernel) where each velocity
    is one column of the path, and (``need_pose``) the frame pose off ``Tf[b]``."""
    for c in range(C.shape[0]):
        j = col_v[c]
        C[c, 0], C[c, 1], C[c, 2] = J[3, j], J[4, j], J[5, j]
        C[c, 3], C[c, 4], C[c, 5] = J[0, j], J[1, j], J[2, j]
    if need_pose:
        T = Tf[b]
        for i in range(3):
            R[i, 0], R[i, 1], R[i, 2], p[i] = T[i, 0], T[i, 1], T[i, 2], T[i, 3]


@_jit
def _velocities(C, v, col_v, last, Vp, Vf, cum):
    """Node velocities ``Vp (P, 6)`` (running sums of ``c_k v_k``, the node's own
    columns included) and the frame's ``Vf``; ``cum (P, 6)``: scratch."""
    P = C.shape[0]
    for i in range(6):
        Vf[i] = 0.0
    for c in range(P):
        for i in range(6):
            Vf[i] += C[c, i] * v[col_v[c]]
            cum[c, i] = Vf[i]
    for c in range(P):
        for i in range(6):
            Vp[c, i] = cum[last[c], i]


# ---------------------------------------------------------------------- batch kernels


@_jit
def _scratch(L, P):
    return (np.empty((L, 8)), np.empty(8), np.empty(8), np.empty(8), np.empty((3, 3)), np.empty(3),
            np.empty((P, 6)))


@_jit
def _shift(S, p, D):
    """``D = (w; v + w × p)``: a twist taken at the point ``p``."""
    D[0], D[1], D[2] = S[0], S[1], S[2]
    D[3] = S[3] + (S[1] * p[2] - S[2] * p[1])
    D[4] = S[4] + (S[2] * p[0] - S[0] * p[2])
    D[5] = S[5] + (S[0] * p[1] - S[1] * p[0])


@_jit_kernel
def _jdot_kernel(Q, Vel, ref, kind, qi, mult, offset, xi, Kh, Kinv, col_node, col_v, col_tw, last, M, Jw, Tf,
                 out):
    B = Q.shape[0]
    P = col_node.shape[0]
    nv = out.shape[2]
    C = np.empty((P, 6))
    H8, hj, tmp, G, Rc, pc, cum = _scratch(kind.shape[0], P)
    Vp = np.empty((P, 6))
    Vf = np.empty(6)
    R = np.empty((3, 3))
    p = np.empty(3)
    Js = np.empty((nv, 6))
    Jd = np.empty((nv, 6))
    x = np.empty(6)
    y = np.empty(6)
    pd = np.empty(3)
    for b in range(B):
        if Jw.shape[0] != 0:
            _take_columns(Jw[b], Tf, b, col_v, C, R, p, ref != 0)
        else:
            _columns(Q[b], kind, qi, mult, offset, xi, Kh, Kinv, col_node, col_tw, M, C, R, p, H8, hj, tmp, G, Rc,
                     pc, ref != 0)
        _velocities(C, Vel[b], col_v, last, Vp, Vf, cum)
        if ref == 0:  # world: each column's V_p x c_p straight into the output
            out[b, :, :] = 0.0
            for c in range(P):
                _bracket(Vp[c], C[c], x)
                j = col_v[c]
                for i in range(3):
                    out[b, i, j] += x[3 + i]
                    out[b, 3 + i, j] += x[i]
            continue
        Js[:, :] = 0.0
        Jd[:, :] = 0.0
        for c in range(P):
            _bracket(Vp[c], C[c], x)
            for i in range(6):
                Js[col_v[c], i] += C[c, i]
                Jd[col_v[c], i] += x[i]
        if ref == 2:
            pd[0] = Vf[3] + (Vf[1] * p[2] - Vf[2] * p[1])
            pd[1] = Vf[4] + (Vf[2] * p[0] - Vf[0] * p[2])
            pd[2] = Vf[5] + (Vf[0] * p[1] - Vf[1] * p[0])
        for j in range(nv):
            if ref == 0:
                for i in range(6):
                    y[i] = Jd[j, i]
            elif ref == 1:
                _bracket(Vf, Js[j], x)
                for i in range(6):
                    x[i] = Jd[j, i] - x[i]
                _adjoint_inverse(R, p, x, y)
            else:
                for i in range(3):
                    y[i] = Jd[j, i]
                # v + w x p, plus w_J x p-dot
                y[3] = Jd[j, 3] + (Jd[j, 1] * p[2] - Jd[j, 2] * p[1]) + (Js[j, 1] * pd[2] - Js[j, 2] * pd[1])
                y[4] = Jd[j, 4] + (Jd[j, 2] * p[0] - Jd[j, 0] * p[2]) + (Js[j, 2] * pd[0] - Js[j, 0] * pd[2])
                y[5] = Jd[j, 5] + (Jd[j, 0] * p[1] - Jd[j, 1] * p[0]) + (Js[j, 0] * pd[1] - Js[j, 1] * pd[0])
            for i in range(3):
                out[b, i, j] = y[3 + i]
                out[b, 3 + i, j] = y[i]


@_jit_kernel
def _acc_kernel(Q, Vel, Acc, ref, classical, kind, qi, mult, offset, xi, Kh, Kinv, col_node, col_v, col_tw,
                last, M, Jw, Tf, out):
    B = Q.shape[0]
    P = col_node.shape[0]
    C = np.empty((P, 6))
    H8, hj, tmp, G, Rc, pc, cum = _scratch(kind.shape[0], P)
    Vp = np.empty((P, 6))
    Vf = np.empty(6)
    A = np.empty(6)
    R = np.empty((3, 3))
    p = np.empty(3)
    x = np.empty(6)
    Vr = np.empty(6)
    Ar = np.empty(6)
    for b in range(B):
        if Jw.shape[0] != 0:
            _take_columns(Jw[b], Tf, b, col_v, C, R, p, ref != 0)
        else:
            _columns(Q[b], kind, qi, mult, offset, xi, Kh, Kinv, col_node, col_tw, M, C, R, p, H8, hj, tmp, G, Rc,
                     pc, ref != 0)
        _velocities(C, Vel[b], col_v, last, Vp, Vf, cum)
        A[:] = 0.0
        for c in range(P):
            _bracket(Vp[c], C[c], x)
            vc, ac = Vel[b, col_v[c]], Acc[b, col_v[c]]
            for i in range(6):
                A[i] += C[c, i] * ac + x[i] * vc
        if ref == 0:
            Vr[:] = Vf
            Ar[:] = A
        elif ref == 1:
            _adjoint_inverse(R, p, Vf, Vr)
            _adjoint_inverse(R, p, A, Ar)
        else:
            _shift(Vf, p, Vr)
            _shift(A, p, Ar)
        for i in range(3):
            out[b, i] = Ar[3 + i]
            out[b, 3 + i] = Ar[i]
        if classical:
            out[b, 0] += Vr[1] * Vr[5] - Vr[2] * Vr[4]
            out[b, 1] += Vr[2] * Vr[3] - Vr[0] * Vr[5]
            out[b, 2] += Vr[0] * Vr[4] - Vr[1] * Vr[3]


@_jit_kernel
def _hessian_kernel(Q, ref, kind, qi, mult, offset, xi, Kh, Kinv, col_node, col_v, col_tw, M, Jw, Tf, out):
    B = Q.shape[0]
    P = col_node.shape[0]
    nv = out.shape[2]
    C = np.empty((P, 6))
    H8, hj, tmp, G, Rc, pc, cum = _scratch(kind.shape[0], P)
    R = np.empty((3, 3))
    p = np.empty(3)
    H = np.empty((nv, nv, 6))
    Js = np.empty((nv, 6))
    x = np.empty(6)
    y = np.empty(6)
    for b in range(B):
        if Jw.shape[0] != 0:
            _take_columns(Jw[b], Tf, b, col_v, C, R, p, ref != 0)
        else:
            _columns(Q[b], kind, qi, mult, offset, xi, Kh, Kinv, col_node, col_tw, M, C, R, p, H8, hj, tmp, G, Rc,
                     pc, ref != 0)
        H[:, :, :] = 0.0
        Js[:, :] = 0.0
        for c in range(P):
            for i in range(6):
                Js[col_v[c], i] += C[c, i]
            for k in range(P):
                before = col_node[k] <= col_node[c]
                if ref == 1:  # local: -(c_k x c_j) for k strictly below j
                    if before:
                        continue
                    _bracket(C[k], C[c], x)
                    for i in range(6):
                        H[col_v[c], col_v[k], i] -= x[i]
                elif before:
                    _bracket(C[k], C[c], x)
                    for i in range(6):
                        H[col_v[c], col_v[k], i] += x[i]
        for j in range(nv):
            for k in range(nv):
                if ref == 0:
                    for i in range(6):
                        y[i] = H[j, k, i]
                elif ref == 1:
                    _adjoint_inverse(R, p, H[j, k], y)
                else:
                    h = H[j, k]
                    # d p / d q_k = v_k + w_k x p
                    l0 = Js[k, 3] + (Js[k, 1] * p[2] - Js[k, 2] * p[1])
                    l1 = Js[k, 4] + (Js[k, 2] * p[0] - Js[k, 0] * p[2])
                    l2 = Js[k, 5] + (Js[k, 0] * p[1] - Js[k, 1] * p[0])
                    y[0], y[1], y[2] = h[0], h[1], h[2]
                    y[3] = h[3] + (h[1] * p[2] - h[2] * p[1]) + (Js[j, 1] * l2 - Js[j, 2] * l1)
                    y[4] = h[4] + (h[2] * p[0] - h[0] * p[2]) + (Js[j, 2] * l0 - Js[j, 0] * l2)
                    y[5] = h[5] + (h[0] * p[1] - h[1] * p[0]) + (Js[j, 0] * l1 - Js[j, 1] * l0)
                for i in range(3):
                    out[b, i, j, k] = y[3 + i]
                    out[b, 3 + i, j, k] = y[i]


# ---------------------------------------------------------------------- the bound evaluator


class _Plan:
    """A path's constants, packed as the kernels read them."""

    def __init__(self, model: Model, path: _Path):
        n = path.nodes
        self.kind = np.ascontiguousarray(model.kind[n], dtype=np.int64)
        self.qi = np.ascontiguousarray(model.q_index[n], dtype=np.int64)
        self.mult = np.ascontiguousarray(model.mult[n], dtype=np.float64)
        self.offset = np.ascontiguousarray(model.offset[n], dtype=np.float64)
        self.xi = np.ascontiguousarray(model.xi[n], dtype=np.float64)
        self.Kh = np.ascontiguousarray([FiniteScrew.from_matrix(model.K[i]).homogeneous for i in n])
        self.Kinv = np.ascontiguousarray([FiniteScrew.from_matrix(model.K[i]).inverse().homogeneous for i in n])
        self.col_node = np.ascontiguousarray(path.col_node, dtype=np.int64)
        self.col_v = np.ascontiguousarray(path.col_v, dtype=np.int64)
        # Each velocity one column of the path (no mimic leader and follower both on it): the
        # columns are then the world Jacobian's (_take_columns).
        self.one_column_each = len(set(path.col_v.tolist())) == len(path.col_v)
        self.last = np.ascontiguousarray(path.last, dtype=np.int64)
        tw = [model.xi[n[l]] if b < 0 else BASIS[model.kind[n[l]]][b] for l, b in zip(path.col_node, path.col_basis)]
        self.col_tw = np.ascontiguousarray(np.reshape(tw, (len(tw), 6)), dtype=np.float64)
        self.M = np.ascontiguousarray(model.M[path.node])
        # (start, kind name) of every quaternion of the model, for the zero check (the numpy
        # path refuses a zero quaternion anywhere, on the frame's path or not)
        self.quats = [(int(model.q_index[i]) + (3 if model.kind[i] == FLOATING else 0),
                       "floating" if model.kind[i] == FLOATING else "ball")
                      for i in range(model.n_nodes) if model.kind[i] in (FLOATING, BALL) and model.q_index[i] >= 0]

    def geometry(self):
        return (self.kind, self.qi, self.mult, self.offset, self.xi, self.Kh, self.Kinv, self.col_node)


class NumbaSecondOrderEvaluator(SecondOrderEvaluator):
    """The compiled kernels bound to one model: the same checks as the numpy
    evaluator (it inherits them), results to rounding."""

    name = "numba"

    def __init__(self, model: Model, first_order=None):
        """``first_order``: the model's compiled first-order evaluator
        (``NumbaEvaluator``; one is made on first use if not given)."""
        super().__init__(model)
        self._plans: dict[int, _Plan] = {}
        self._first = first_order

    def _first_order_columns(self, plan: _Plan, frame, Q: np.ndarray, reference: str) -> tuple:
        """``(Jw (B, 6, nv), T (B, 4, 4))``: the frame's world Jacobian and
        (not in world) its pose, from the lane-blocked first-order kernel
        (``_take_columns``), where each velocity is one column of the path;
        else empty arrays, and the kernels compute the columns one
        configuration at a time."""
        nv = self.model.nv
        if not plan.one_column_each or len(Q) == 0:
            return np.empty((0, 6, nv)), np.empty((0, 4, 4))
        if self._first is None:
            from .numba import NumbaEvaluator

            self._first = NumbaEvaluator(self.model)
        if reference == "world":
            return self._first.jacobian(Q, frame, "world"), np.empty((0, 4, 4))
        return self._first.jacobian_and_pose(Q, frame, "world")

    def plan(self, frame) -> _Plan:
        path = self.path(frame)
        plan = self._plans.get(path.node)
        if plan is None:
            plan = self._plans[path.node] = _Plan(self.model, path)
        return plan

    @staticmethod
    def _flat(x: np.ndarray) -> np.ndarray:
        """``(B, n)`` C-contiguous and writeable: one compiled signature per kernel (a read-only
        array, as the checks' broadcast views are, would compile a second one)."""
        x = x.reshape(math.prod(x.shape[:-1]), x.shape[-1])  # -1 fails when nv = 0
        return np.ascontiguousarray(x) if x.flags.writeable else np.array(x, order="C")

    def _check_quaternions(self, plan: _Plan, Q: np.ndarray) -> None:
        for start, kind in plan.quats:
            width = 4
            if np.any(np.sum(Q[:, start:start + width] ** 2, axis=-1) < 1e-24):
                raise InvalidInputError(f"q: a {kind} joint's quaternion (qx qy qz qw) is zero")

    def jacobian_time_variation(self, q, v, frame, reference="world") -> np.ndarray:
        plan = self.plan(frame)
        q, v = self.check(reference, q=q, v=v)
        batch = q.shape[:-1]
        Q, V = self._flat(q), self._flat(v)
        self._check_quaternions(plan, Q)
        check_output_bytes("jacobian_time_variation", batch, (6, self.model.nv))
        out = np.empty((len(Q), 6, self.model.nv))
        _jdot_kernel(Q, V, REFERENCES.index(reference), *plan.geometry(), plan.col_v, plan.col_tw, plan.last,
                     plan.M, *self._first_order_columns(plan, frame, Q, reference), out)
        return out.reshape(batch + (6, self.model.nv))

    def frame_acceleration(self, q, v, a, frame, reference="world", classical=False) -> np.ndarray:
        plan = self.plan(frame)
        q, v, a = self.check(reference, q=q, v=v, a=a)
        batch = q.shape[:-1]
        Q, V, A = self._flat(q), self._flat(v), self._flat(a)
        self._check_quaternions(plan, Q)
        out = np.empty((len(Q), 6))
        _acc_kernel(Q, V, A, REFERENCES.index(reference), bool(classical), *plan.geometry(), plan.col_v,
                    plan.col_tw, plan.last, plan.M, *self._first_order_columns(plan, frame, Q, reference), out)
        return out.reshape(batch + (6,))

    def kinematic_hessian(self, q, frame, reference="world") -> np.ndarray:
        plan = self.plan(frame)
        (q,) = self.check(reference, q=q)
        batch = q.shape[:-1]
        nv = self.model.nv
        check_output_bytes("kinematic_hessian", batch, (6, nv, nv))
        Q = self._flat(q)
        self._check_quaternions(plan, Q)
        out = np.empty((len(Q), 6, nv, nv))
        _hessian_kernel(Q, REFERENCES.index(reference), *plan.geometry(), plan.col_v, plan.col_tw, plan.M,
                        *self._first_order_columns(plan, frame, Q, reference), out)
        return out.reshape(batch + (6, nv, nv))


# The kind codes the kernels switch on (literals there): keep them in step with the model's table.
assert (FIXED, REVOLUTE, PRISMATIC, FLOATING, PLANAR, BALL) == (0, 1, 2, 3, 4, 5)
assert set(ONE_DOF) == {REVOLUTE, PRISMATIC}
