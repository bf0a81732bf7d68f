"""The numpy reference's first order: the chain, poses and frame Jacobians.

Along the path root -> ... -> n the chain's finite screw is

    S_chain(n) = S_n △ S_parent(n) △ ... △ S_1      (docs/chains.md)

(the most distal joint first, the triangle product of Eq. 13 in its
bilinear homogeneous form), and ``T_world_n = T(S_chain(n)) @ M_n``. The
derivative law (Eq. 22-25), re-based at the current pose, makes the space
Jacobian column of joint ``i``: ``Ad_{S_chain(parent(i))} xi_i`` (docs/jacobians.md).
Each joint's screw and columns are ``joints``'; every function takes a
checked float64 ``q (..., nq)``.
"""

from __future__ import annotations

import numpy as np

from ...vectors import cross3
from ...model import BASIS, ONE_DOF, Model
from ...screw import FiniteScrew
from .algebra import normalize, product
from .joints import joint_h, motion_frame_columns, one_dof_column

__all__ = ["chain", "express", "jacobian", "joint_screws", "poses"]


def chain(model: Model, q: np.ndarray) -> np.ndarray:
    """``S_chain`` of every node, ``(..., N, 8)``: ``S_i △ S_chain(parent)``."""
    h = np.empty(q.shape[:-1] + (model.n_nodes, 8))
    for i in range(model.n_nodes):
        hj = joint_h(model, q, i)
        p = model.parent[i]
        h[..., i, :] = hj if p < 0 else normalize(product(hj, h[..., p, :]))
    return h


def poses(model: Model, q: np.ndarray, nodes=None, h: np.ndarray | None = None) -> np.ndarray:
    """``T_world_node = T(S_chain) @ M``, ``(..., K, 4, 4)`` for ``nodes`` (default: the frames)."""
    nodes = model.frame_node if nodes is None else nodes
    h = chain(model, q) if h is None else h
    return FiniteScrew(h[..., nodes, :]).as_matrix() @ model.M[nodes]


def joint_screws(model: Model, q: np.ndarray, h: np.ndarray, upto: int | None = None) -> np.ndarray:
    """Space Jacobian columns as twists ``(..., nv, 6)`` (w; v), world frame.

    1-DoF joint at node i: ``mult_i Ad_{S_chain(parent)} xi_i`` (derivative
    law); a mimic leader's column sums its followers'. Multi-DoF joint: its
    local basis moved by the pose of its motion frame. ``upto``: only the
    joints between that node and the root.
    """
    batch = q.shape[:-1]
    J = np.zeros(batch + (model.nv, 6))
    nodes = range(model.n_nodes) if upto is None else np.flatnonzero(model.ancestors[upto])
    for i in nodes:
        code, v = model.kind[i], model.v_index[i]
        if v < 0:
            continue
        if code in ONE_DOF:
            J[..., v, :] += one_dof_column(model, i, h, batch)
        else:
            basis = BASIS[code]
            J[..., v: v + len(basis), :] = motion_frame_columns(model, i, h, basis)
    return J


def express(J_s: np.ndarray, T_world_frame: np.ndarray, reference: str) -> np.ndarray:
    """Space Jacobian ``(..., nv, 6)`` in (w; v) -> ``(..., 6, nv)`` in (v; w) in ``reference``
    (docs/jacobians.md: WORLD, LOCAL, LOCAL_WORLD_ALIGNED)."""
    w = np.swapaxes(J_s[..., :3], -1, -2)  # (..., 3, nv)
    v = np.swapaxes(J_s[..., 3:], -1, -2)
    if reference == "world":
        return np.concatenate([v, w], axis=-2)
    p = T_world_frame[..., :3, 3]
    # Velocity of the frame origin: v_o + w x p.
    v_point = v + np.swapaxes(cross3(np.swapaxes(w, -1, -2), p[..., None, :]), -1, -2)
    if reference == "local_world_aligned":
        return np.concatenate([v_point, w], axis=-2)
    Rt = np.swapaxes(T_world_frame[..., :3, :3], -1, -2)
    return np.concatenate([Rt @ v_point, Rt @ w], axis=-2)


def jacobian(model: Model, q: np.ndarray, node: int, reference: str, *, with_pose: bool = False):
    """The Jacobian of ``node`` in ``reference``, ``(..., 6, nv)`` rows (v; w);
    with ``with_pose``, also its pose ``(..., 4, 4)``."""
    h = chain(model, q)
    J_s = joint_screws(model, q, h, upto=node)
    T = FiniteScrew(h[..., node, :]).as_matrix() @ model.M[node]
    J = express(J_s, T, reference)
    return (J, T) if with_pose else J
