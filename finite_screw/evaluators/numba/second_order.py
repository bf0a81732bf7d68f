"""Second-order kinematics compiled with numba: the numpy reference's math
(``finite_screw/evaluators/numpy/second_order.py``, docs/second_order.md),
one configuration at a time along the frame's path, with the first-order
kernels' own helpers (``algebra``, ``joints``):

1. the chain ``h_l = h_joint(l) △ h_(l-1)`` in homogeneous form (the
   triangle product of Eq. 13, docs/chains.md);
2. the path's columns ``c_p`` (derivative law, Eq. 22-25): ``mult
   Ad_{h_(l-1)} xi`` for a 1-DoF joint, the local basis moved by ``K △ h_l``
   for a multi-DoF one. Where each velocity is one column of the path (no
   mimic leader and follower both on it) they are the frame's world
   Jacobian, which the first-order kernels compute in lane blocks, with the
   frame's pose, before these kernels run (``_take_columns``; the core
   second-order benchmark times the result);
3. the node velocities ``V_p`` (running sums of ``c_k v_k``) and the screw
   cross products (Eq. 14): ``J-dot`` columns ``V_p x c_p``, the acceleration
   ``sum c_p a_p + (V_p x c_p) v_p``, the Hessian ``c_k x c_p`` for ``k`` at or
   above ``p``;
4. the three references, as the numpy module's ``_express_dot``,
   ``frame_acceleration`` and ``kinematic_hessian``.

The kernels keep no state between calls and release the GIL: several
threads may call them at once. Each call allocates its own scratch arrays.
They differ from the numpy path in rounding only (the tests hold them to
1e-12). Quaternions of floating and ball joints are checked for zero norm
before the kernels run (the numpy path's InvalidInputError).
"""

from __future__ import annotations

import math

import numpy as np

from ...model import FIXED, REFERENCES, Model
from ...settings import check_output_bytes
from ..frame_columns import FrameColumns, check_quaternions
from .algebra import _adjoint_inverse, _bracket, _joint_product, _moved, _normalize, _pose, _product, _shift, _times_M
from .joints import _basis_twist, _is_one_dof, _multi_dof_h, _one_dof, _one_dof_axis
from .layout import _K, _MULT, _OFFSET, _XI, _jit_kernel, _jit_loop, _row

__all__ = ["PackedFrameColumns", "jacobian_time_variation", "frame_acceleration", "kinematic_hessian"]

_jit = _jit_loop


@_jit
def _columns(q, P, nodes, kind, qi, col_node, col_basis, Mf, C, H, R, p, poly, need_pose):
    """The path's columns ``C (n_columns, 6)`` as world twists (the mimic
    multiplier folded in) and (``need_pose``) the frame pose ``(R, p)``, for
    one configuration; ``H (L, 8)``: scratch for the chain. ``P``: the first
    order's packed parameters; ``nodes``: the path, root first."""
    h = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for l in range(nodes.shape[0]):
        i, kd, k = nodes[l], kind[l], qi[l]
        if _is_one_dof(kd):
            c, s2 = _one_dof(kd, P[i, _MULT] * q[k] + P[i, _OFFSET], poly)
            h = _joint_product(c, s2, _one_dof_axis(kd, _row(P, i, _XI, 6)), h)
        elif kd != FIXED:  # not renormalised: the first-order kernels' reason (``evaluator``'s docstring)
            hj, _ = _multi_dof_h(q, k, P, i, kd, poly)  # a zero quaternion was refused before the kernel
            h = _product(hj, h)
        H[l, 0], H[l, 1], H[l, 2], H[l, 3], H[l, 4], H[l, 5], H[l, 6], H[l, 7] = h
    for c in range(col_node.shape[0]):
        l = col_node[c]
        i, b = nodes[l], col_basis[c]
        if b < 0:  # a 1-DoF joint: mult Ad_{h_(l-1)} xi
            hp = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) if l == 0 else _row(H, l - 1, 0, 8)
            Rc, pc = _pose(hp)
            tw = _moved(Rc, pc, _row(P, i, _XI, 6))
            m = P[i, _MULT]
            C[c, 0], C[c, 1], C[c, 2] = m * tw[0], m * tw[1], m * tw[2]
            C[c, 3], C[c, 4], C[c, 5] = m * tw[3], m * tw[4], m * tw[5]
        else:  # velocity b of a multi-DoF joint: its basis moved by the motion frame K △ h_l
            Rc, pc = _pose(_normalize(_product(_row(P, i, _K, 8), _row(H, l, 0, 8))))
            C[c, 0], C[c, 1], C[c, 2], C[c, 3], C[c, 4], C[c, 5] = _basis_twist(kind[l], b, Rc, pc)
    if not need_pose:  # the world reference needs no frame pose
        return
    Rc, pc = _pose(h)
    Rf, pf = _times_M(Rc, pc, _row(Mf, 0, 0, 12))
    R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2] = Rf
    p[0], p[1], p[2] = pf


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



@_jit
def _column_scratch(P, n_nodes):
    """A batch kernel's scratch for ``_frame_columns``: ``C (P, 6)``, ``H8
    (n_nodes, 8)``, the frame's ``R (3, 3)`` and ``p (3)``, and a twist ``x (6)``."""
    return np.empty((P, 6)), np.empty((n_nodes, 8)), np.empty((3, 3)), np.empty(3), np.empty(6)


@_jit
def _frame_columns(b, Q, P_, nodes, kind, qi, col_node, col_basis, col_v, Mf, poly, Jw, Tf, ref, C, H8, R, p):
    """Configuration ``b``'s path columns ``C`` and the frame's pose ``(R, p)``:
    read off the lane-blocked world Jacobian ``Jw`` and poses ``Tf`` where the
    caller computed them (``Jw`` not empty), else computed here."""
    if Jw.shape[0] != 0:
        _take_columns(Jw[b], Tf, b, col_v, C, R, p, ref != 0)
    else:
        _columns(Q[b], P_, nodes, kind, qi, col_node, col_basis, Mf, C, H8, R, p, poly, ref != 0)


# ---------------------------------------------------------------------- batch kernels


@_jit_kernel
def _jdot_kernel(Q, Vel, ref, P_, nodes, kind, qi, col_node, col_basis, col_v, last, Mf, poly, Jw, Tf, out):
    B = Q.shape[0]
    P = col_node.shape[0]
    nv = out.shape[2]
    C, H8, R, p, x = _column_scratch(P, nodes.shape[0])
    cum, Vp, Vf = np.empty((P, 6)), np.empty((P, 6)), np.empty(6)
    Js = np.empty((nv, 6))
    Jd = np.empty((nv, 6))
    y = np.empty(6)
    pd = np.empty(3)
    for b in range(B):
        _frame_columns(b, Q, P_, nodes, kind, qi, col_node, col_basis, col_v, Mf, poly, Jw, Tf, ref, C, H8, R, p)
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
def _acc_kernel(Q, Vel, Acc, ref, classical, P_, nodes, kind, qi, col_node, col_basis, col_v, last, Mf, poly, Jw, Tf,
                out):
    B = Q.shape[0]
    P = col_node.shape[0]
    C, H8, R, p, x = _column_scratch(P, nodes.shape[0])
    cum, Vp, Vf = np.empty((P, 6)), np.empty((P, 6)), np.empty(6)
    A, Vr, Ar = np.empty(6), np.empty(6), np.empty(6)
    for b in range(B):
        _frame_columns(b, Q, P_, nodes, kind, qi, col_node, col_basis, col_v, Mf, poly, Jw, Tf, ref, C, H8, R, p)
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
def _hessian_kernel(Q, ref, P_, nodes, kind, qi, col_node, col_basis, col_v, Mf, poly, Jw, Tf, out):
    B = Q.shape[0]
    P = col_node.shape[0]
    nv = out.shape[2]
    C, H8, R, p, x = _column_scratch(P, nodes.shape[0])
    H = np.empty((nv, nv, 6))
    Js = np.empty((nv, 6))
    y = np.empty(6)
    for b in range(B):
        _frame_columns(b, Q, P_, nodes, kind, qi, col_node, col_basis, col_v, Mf, poly, Jw, Tf, ref, C, H8, R, p)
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




# ---------------------------------------------------------------------- the evaluator's second-order calls


class PackedFrameColumns:
    """One frame's :class:`~finite_screw.evaluators.frame_columns.FrameColumns`
    packed as the kernels read them (int64 and float64, C-contiguous)."""

    def __init__(self, model: Model, columns: FrameColumns):
        n = columns.nodes
        self.columns = columns
        self.nodes = np.ascontiguousarray(n, dtype=np.int64)
        # A node without a coordinate (fixed, or a mimic follower's leader absent) contributes no factor.
        self.kind = np.ascontiguousarray(np.where(model.q_index[n] < 0, FIXED, model.kind[n]), dtype=np.int64)
        self.qi = np.ascontiguousarray(model.q_index[n], dtype=np.int64)
        self.col_node = np.ascontiguousarray(columns.col_node, dtype=np.int64)
        self.col_basis = np.ascontiguousarray(columns.col_basis, dtype=np.int64)
        self.col_v = np.ascontiguousarray(columns.col_v, dtype=np.int64)
        # Each velocity one column of the path (no mimic leader and follower both on it): the
        # columns are then the world Jacobian's (_take_columns).
        self.one_column_each = len(set(columns.col_v.tolist())) == len(columns.col_v)
        self.last = np.ascontiguousarray(columns.last, dtype=np.int64)
        self.Mf = np.ascontiguousarray(model.M[columns.node][:3, :4].reshape(1, 12))

    def geometry(self, P):
        return (P, self.nodes, self.kind, self.qi, self.col_node, self.col_basis, self.col_v)


def _flat(x: np.ndarray) -> np.ndarray:
    """``(B, n)`` C-contiguous and writeable: one compiled signature per kernel (a read-only
    array, as the checks' broadcast views are, would compile a second one)."""
    x = x.reshape(math.prod(x.shape[:-1]), x.shape[-1])  # -1 fails when nv = 0
    return np.ascontiguousarray(x) if x.flags.writeable else np.array(x, order="C")


def _first_order_columns(ev, packed: PackedFrameColumns, frame, Q: np.ndarray, reference: str) -> tuple:
    """``(Jw (B, 6, nv), T (B, 4, 4))``: the frame's world Jacobian and (not in
    world) its pose, from the evaluator's lane-blocked first-order kernel
    (``_take_columns``), where each velocity is one column of the path; else
    empty arrays, and the kernels compute the columns one configuration at a time."""
    nv = ev.model.nv
    if not packed.one_column_each or len(Q) == 0:
        return np.empty((0, 6, nv)), np.empty((0, 4, 4))
    if reference == "world":
        return ev.jacobian(Q, frame, "world"), np.empty((0, 4, 4))
    return ev.jacobian_and_pose(Q, frame, "world")


def jacobian_time_variation(ev, q, v, frame, reference="world") -> np.ndarray:
    """``NumbaEvaluator.jacobian_time_variation``: checked inputs, then ``_jdot_kernel``."""
    packed = ev.frame_columns(frame)
    q, v = ev.check_inputs(reference, q=q, v=v)
    batch, nv = q.shape[:-1], ev.model.nv
    Q, V = _flat(q), _flat(v)
    check_quaternions(ev.model, Q)
    check_output_bytes("jacobian_time_variation", batch, (6, nv))
    out = np.empty((len(Q), 6, nv))
    _jdot_kernel(Q, V, REFERENCES.index(reference), *packed.geometry(ev.P), packed.last, packed.Mf,
                 ev.poly, *_first_order_columns(ev, packed, frame, Q, reference), out)
    return out.reshape(batch + (6, nv))


def frame_acceleration(ev, q, v, a, frame, reference="world", classical=False) -> np.ndarray:
    """``NumbaEvaluator.frame_acceleration``: checked inputs, then ``_acc_kernel``."""
    packed = ev.frame_columns(frame)
    q, v, a = ev.check_inputs(reference, q=q, v=v, a=a)
    batch = q.shape[:-1]
    Q, V, A = _flat(q), _flat(v), _flat(a)
    check_quaternions(ev.model, Q)
    out = np.empty((len(Q), 6))
    _acc_kernel(Q, V, A, REFERENCES.index(reference), bool(classical), *packed.geometry(ev.P),
                packed.last, packed.Mf, ev.poly, *_first_order_columns(ev, packed, frame, Q, reference), out)
    return out.reshape(batch + (6,))


def kinematic_hessian(ev, q, frame, reference="world") -> np.ndarray:
    """``NumbaEvaluator.kinematic_hessian``: checked inputs, then ``_hessian_kernel``."""
    packed = ev.frame_columns(frame)
    (q,) = ev.check_inputs(reference, q=q)
    batch, nv = q.shape[:-1], ev.model.nv
    check_output_bytes("kinematic_hessian", batch, (6, nv, nv))
    Q = _flat(q)
    check_quaternions(ev.model, Q)
    out = np.empty((len(Q), 6, nv, nv))
    _hessian_kernel(Q, REFERENCES.index(reference), *packed.geometry(ev.P), packed.Mf, ev.poly,
                    *_first_order_columns(ev, packed, frame, Q, reference), out)
    return out.reshape(batch + (6, nv, nv))
