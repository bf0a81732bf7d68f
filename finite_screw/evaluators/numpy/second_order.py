"""Second-order kinematics from the screw cross product (the numpy reference).

Over a :class:`~finite_screw.model.Model`; the derivation is docs/second_order.md.
Everything here comes from one fact. Let ``c_p`` be the world-frame
instantaneous screw ``(w; v)`` of one velocity coordinate at the current pose
(a column of the space Jacobian, the derivative law Eq. 22-25). Moving an
earlier coordinate ``k`` by ``e`` moves everything after it by the finite screw
``exp(e c_k)``, so ``c_p`` becomes ``Ad_{exp(e c_k)} c_p`` and

    d c_p / d q_k = c_k x c_p        (k at or above p's joint on the path)
                  = 0                (otherwise)

with ``x`` the screw cross product of Eq. 14 (the Lie bracket). The paper
stops at first order; this is the next derivative of its Eq. 22-25.

Per velocity column of the frame's path (a node's column, its mimic
multiplier folded in) the module computes, in world axes:

- ``V_p``: the spatial velocity of the column's node (its own joint included),
  the running sum ``sum c_k v_k`` down the path;
- ``dc_p/dt = V_p x c_p`` (the J-dot column), and the spatial acceleration
  ``A = sum (c_p a_p + (V_p x c_p) v_p)``;
- the Hessian ``d c_p / d q_k = c_k x c_p`` for ``k`` at or above ``p``.

Then the columns are summed per velocity index (mimic: a leader's column sums
its followers') and expressed in Pinocchio's three references. Results use
rows ``(v; w)`` like :func:`~finite_screw.evaluators.numpy.jacobian`; the
Hessian is ``H[..., i, j, k] = d J[..., i, j] / d q_k``, so ``J-dot = H @ v``.

A multi-DoF joint (floating, planar, ball) has body-frame velocities, so its
own columns move with it: ``d c_b / d q_a = c_a x c_b`` for ``a, b`` of the
same joint, in either order; the law above covers it with "at or above"
including the node itself (a 1-DoF joint's ``c x c`` is exactly 0).

Every function takes checked float64 arrays with one common batch shape;
``columns`` is the frame's :class:`~finite_screw.evaluators.frame_columns.FrameColumns`
(made from ``node`` when not given).
"""

from __future__ import annotations

import numpy as np

from ...vectors import cross3
from ...model import BASIS, Model
from ...screw import FiniteScrew
from ..frame_columns import FrameColumns
from .algebra import adjoint_inverse, cross, rows_vw, shift_to
from .first_order import chain
from .joints import motion_frame_columns, one_dof_column

__all__ = ["frame_acceleration", "jacobian_time_variation", "kinematic_hessian", "path_columns"]


def path_columns(model: Model, q: np.ndarray, columns: FrameColumns, h: np.ndarray | None = None):
    """The path's columns ``c_p`` as world twists ``(..., P, 6)`` (mimic multiplier
    folded in) and the frame's pose ``T_world_frame (..., 4, 4)``."""
    h = chain(model, q) if h is None else h
    cols = []
    for pos, b in zip(columns.col_node, columns.col_basis):
        i = columns.nodes[pos]
        if b < 0:
            cols.append(one_dof_column(model, i, h, q.shape[:-1]))
        else:  # a multi-DoF joint: its basis in the motion frame after the joint's own motion
            cols.append(motion_frame_columns(model, i, h, BASIS[model.kind[i]][b:b + 1])[..., 0, :])
    C = np.stack(cols, axis=-2) if cols else np.zeros(q.shape[:-1] + (0, 6))
    T = FiniteScrew(h[..., columns.node, :]).as_matrix() @ model.M[columns.node]
    return C, T


def _velocities(columns: FrameColumns, C: np.ndarray, v: np.ndarray):
    """Each column's node velocity ``V_p (..., P, 6)`` and the frame's ``V_f (..., 6)``."""
    u = C * v[..., columns.col_v, None]
    cum = np.cumsum(u, axis=-2)
    V_f = cum[..., -1, :] if len(columns.col_v) else np.zeros(v.shape[:-1] + (6,))
    return cum[..., columns.last, :], V_f


def _sum_columns(columns: FrameColumns, X: np.ndarray) -> np.ndarray:
    """Per-column twists ``(..., P, 6)`` -> per-velocity ``(..., nv, 6)``."""
    return columns.proj.T @ X


def jacobian_time_variation(model: Model, q: np.ndarray, v: np.ndarray, node: int,
                            reference: str, columns: FrameColumns | None = None) -> np.ndarray:
    """``d/dt J(q(t))`` at ``q-dot = v``, ``(..., 6, nv)`` rows (v; w) in ``reference``
    (Pinocchio's getFrameJacobianTimeVariation). docs/second_order.md, "J-dot"."""
    columns = FrameColumns(model, node) if columns is None else columns
    C, T = path_columns(model, q, columns)
    V_p, V_f = _velocities(columns, C, v)
    J_s = _sum_columns(columns, C)                       # (..., nv, 6) world twists
    Jd_s = _sum_columns(columns, cross(V_p, C))        # d c_p/dt = V_p x c_p
    return rows_vw(_express_dot(J_s, Jd_s, V_f, T, reference))


def _express_dot(J_s, Jd_s, V_f, T, reference):
    """World J and J-dot (twist columns) -> J-dot in ``reference``, twist columns."""
    if reference == "world":
        return Jd_s
    if reference == "local":
        # d/dt Ad_{T^-1} X = Ad_{T^-1} (X-dot - V_f x X)   (V_f: the frame's spatial velocity)
        return adjoint_inverse(T, Jd_s - cross(V_f[..., None, :], J_s))
    # local_world_aligned: linear = v + w x p, so its rate adds w x p-dot.
    p = T[..., :3, 3]
    p_dot = V_f[..., 3:] + cross3(V_f[..., :3], p)
    out = shift_to(Jd_s, p)
    out[..., 3:] += cross3(J_s[..., :3], p_dot[..., None, :])
    return out


def frame_acceleration(model: Model, q: np.ndarray, v: np.ndarray, a: np.ndarray, node: int,
                       reference: str, classical: bool = False, columns: FrameColumns | None = None) -> np.ndarray:
    """The frame's acceleration ``(..., 6)``, ``(linear; angular)`` in ``reference``.

    Spatial (Pinocchio's getFrameAcceleration): world ``A = J_s a + J-dot_s v``;
    local ``Ad_{T^-1} A``; local_world_aligned ``A`` taken at the frame origin in
    world axes. ``classical=True`` (getFrameClassicalAcceleration): the linear
    part plus ``w × v`` of the velocity in the same reference, i.e. the
    acceleration of the body point at the reference's origin (the frame origin
    for local and local_world_aligned, the world origin for world).
    """
    columns = FrameColumns(model, node) if columns is None else columns
    C, T = path_columns(model, q, columns)
    V_p, V_f = _velocities(columns, C, v)
    A = np.sum(C * a[..., columns.col_v, None] + cross(V_p, C) * v[..., columns.col_v, None], axis=-2)
    V, A = V_f[..., None, :], A[..., None, :]
    if reference == "local":
        V, A = adjoint_inverse(T, V), adjoint_inverse(T, A)
    elif reference == "local_world_aligned":
        p = T[..., None, :3, 3]
        V, A = shift_to(V, p[..., 0, :]), shift_to(A, p[..., 0, :])
    V, A = V[..., 0, :], A[..., 0, :]
    lin = A[..., 3:] + (cross3(V[..., :3], V[..., 3:]) if classical else 0.0)
    return np.concatenate([lin, A[..., :3]], axis=-1)


def kinematic_hessian(model: Model, q: np.ndarray, node: int, reference: str,
                      columns: FrameColumns | None = None) -> np.ndarray:
    """``H[..., i, j, k] = d J[..., i, j] / d q_k``, ``(..., 6, nv, nv)``, rows (v; w) in ``reference``.

    World: ``d c_j / d q_k = c_k x c_j`` for ``k`` at or above ``j``. Local: the
    mirror, ``J_j x J_k`` for ``j`` strictly above ``k`` (body columns).
    local_world_aligned: the world one taken at the moving frame origin.
    ``q_k`` moves along velocity ``k`` (for multi-DoF joints the body-frame
    exponential, as Pinocchio). docs/second_order.md, "Hessian".
    """
    columns = FrameColumns(model, node) if columns is None else columns
    C, T = path_columns(model, q, columns)
    # X[..., p, k] = c_k x c_p for every pair of columns.
    X = cross(C[..., None, :, :], C[..., :, None, :])
    # World: k at or above j. Local: k strictly below j, with a minus sign
    # (the frame itself moves by c_k: docs/second_order.md).
    mask = columns.before.astype(float) if reference != "local" else -(~columns.before).astype(float)
    X = X * mask[..., None]
    # (..., P, P, 6) -> (..., nv(j), nv(k), 6)
    P = columns.proj
    H = np.einsum("pj,...pki,kl->...jli", P, X, P, optimize=True)
    if reference == "local":
        # d/dq_k Ad_{T^-1} c_j = Ad_{T^-1}(c_k x c_j - c_k x c_j [every k]): only k below j remains.
        H = adjoint_inverse(T[..., None, :, :], H)
    elif reference == "local_world_aligned":
        p = T[..., :3, 3]
        J_s = _sum_columns(columns, C)
        J_lin = J_s[..., 3:] + cross3(J_s[..., :3], p[..., None, :])  # d p / d q_k
        H = shift_to(H, p[..., None, :])
        H[..., 3:] += cross3(J_s[..., :, None, :3], J_lin[..., None, :, :])
    # (..., j, k, 6 (w; v)) -> (..., 6 (v; w), j, k)
    return np.moveaxis(np.concatenate([H[..., 3:], H[..., :3]], axis=-1), -1, -3)
