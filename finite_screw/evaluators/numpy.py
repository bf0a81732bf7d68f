"""The numpy evaluator: the readable reference that mirrors the paper.

Over a :class:`~finite_screw.model.Model` (docs/model.md). Each moving joint
at node ``i`` has a unit home-pose screw ``xi_i`` and, at its value ``x``,
the finite screw of Eq. 3, here in homogeneous form ``(w, a, c, b)``
(docs/conventions.md):

    revolute   (cos(x/2), 2 sin(x/2) xi_w, 0, 2 sin(x/2) xi_v)
    prismatic  (1, 0, 0, x xi_v)
    multi-DoF  K G(x) K^-1   (G: the rigid motion of the coordinates in the
                              motion frame K; floating, planar, ball)

Along the path root -> ... -> n the chain's finite screw is

    S_chain(n) = S_n △ S_parent(n) △ ... △ S_1      (docs/chains.md)

(the most distal joint first, the triangle product of Eq. 13 in its
bilinear homogeneous form), and ``T_world_n = T(S_chain(n)) @ M_n``. The
derivative law (Eq. 22-25), re-based at the current pose, makes the space
Jacobian column of joint ``i``: ``Ad_{S_chain(parent(i))} xi_i`` (docs/jacobians.md).

Every function takes a checked float64 ``q (..., nq)``. The evaluator class
at the end is what :class:`~finite_screw.robot.Robot` binds: it checks user
input, bounds memory, and calls these functions.
"""

from __future__ import annotations

import numpy as np

from .._vec import as_float_array, cross3, dot
from ..errors import InvalidInputError
from ..model import BALL, BASIS, FIXED, FLOATING, ONE_DOF, PLANAR, REVOLUTE, WIDTHS, Model, check_reference
from ..screw import FiniteScrew, _normalize, _product
from ..settings import check_out, in_chunks

__all__ = ["NumpyEvaluator", "chain", "express", "jacobian", "joint_h", "joint_screws", "poses"]


def joint_h(model: Model, q: np.ndarray, i: int) -> np.ndarray:
    """Homogeneous finite screw of node i's joint at q, about its home-pose axis, ``(..., 8)``."""
    code = model.kind[i]
    batch = q.shape[:-1]
    k = model.q_index[i]
    if code == FIXED or k < 0:
        h = np.zeros(batch + (8,))
        h[..., 0] = 1.0
        return h
    if code in ONE_DOF:
        x = model.mult[i] * q[..., k] + model.offset[i]
        xi = model.xi[i]
        if code == REVOLUTE:
            # Eq. 3 with theta = x, t = 0, in homogeneous form (cos, 2 sin xi).
            half = x / 2
            sin2 = (2 * np.sin(half))[..., None]
            return _cat(np.cos(half)[..., None], sin2 * xi[:3], np.zeros(batch + (1,)), sin2 * xi[3:])
        return _cat(np.ones(batch + (1,)), np.zeros(batch + (3,)), np.zeros(batch + (1,)),
                    x[..., None] * xi[3:])
    # Multi-DoF joints: K G(x) K^-1 with K the home pose of the motion frame.
    x = q[..., k: k + WIDTHS[code][0]]
    G = _MOTION[code](x)
    Kh = FiniteScrew.from_matrix(model.K[i]).homogeneous
    return _normalize(_product(_product(FiniteScrew(Kh).inverse().homogeneous, G), Kh))


def chain(model: Model, q: np.ndarray) -> np.ndarray:
    """``S_chain`` of every node, ``(..., N, 8)``: ``S_i △ S_chain(parent)``."""
    h = np.empty(q.shape[:-1] + (model.n_nodes, 8))
    for i in range(model.n_nodes):
        hj = joint_h(model, q, i)
        p = model.parent[i]
        h[..., i, :] = hj if p < 0 else _normalize(_product(hj, h[..., p, :]))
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
    J = np.zeros(q.shape[:-1] + (model.nv, 6))
    nodes = range(model.n_nodes) if upto is None else np.flatnonzero(model.ancestors[upto])
    for i in nodes:
        code, v = model.kind[i], model.v_index[i]
        if v < 0:
            continue
        p = model.parent[i]
        if code in ONE_DOF:
            col = model.xi[i] if p < 0 else FiniteScrew(h[..., p, :]).adjoint(model.xi[i])
            J[..., v, :] += model.mult[i] * col
        else:
            basis = BASIS[code]
            K = FiniteScrew.from_matrix(model.K[i])
            frame = FiniteScrew(_normalize(_product(K.homogeneous, h[..., i, :])))
            J[..., v: v + len(basis), :] = FiniteScrew(frame.homogeneous[..., None, :]).adjoint(basis)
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


# ---------------------------------------------------------------------- multi-DoF motions


def _cat(*parts) -> np.ndarray:
    return np.concatenate(parts, axis=-1)


def _rigid_h(p: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """Homogeneous screw of the rigid motion ``(p, unit quaternion xyzw)`` (docs/conventions.md)."""
    qv, q0 = quat_xyzw[..., :3], quat_xyzw[..., 3:4]
    return _cat(q0, 2 * qv, -0.5 * dot(p, qv)[..., None], q0 * p + cross3(p, qv))


def _unit_quaternion(quat: np.ndarray, kind: str) -> np.ndarray:
    norm = np.sqrt(np.sum(quat * quat, axis=-1, keepdims=True))
    if np.any(norm < 1e-12):
        raise InvalidInputError(f"q: a {kind} joint's quaternion (qx qy qz qw) is zero")
    return quat / norm


def _floating_h(x: np.ndarray) -> np.ndarray:
    """``[x y z qx qy qz qw]`` (the quaternion is normalised)."""
    return _rigid_h(x[..., :3], _unit_quaternion(x[..., 3:7], "floating"))


def _ball_h(x: np.ndarray) -> np.ndarray:
    """``[qx qy qz qw]`` (normalised): a rotation about the motion frame's origin."""
    return _rigid_h(np.zeros(x.shape[:-1] + (3,)), _unit_quaternion(x, "ball"))


def _planar_h(x: np.ndarray) -> np.ndarray:
    """``[x y theta]``: a translation in the plane, then the rotation about z."""
    th = x[..., 2]
    p = np.stack([x[..., 0], x[..., 1], np.zeros_like(th)], axis=-1)
    zero = np.zeros_like(th)
    return _rigid_h(p, np.stack([zero, zero, np.sin(th / 2), np.cos(th / 2)], axis=-1))


_MOTION = {FLOATING: _floating_h, PLANAR: _planar_h, BALL: _ball_h}


# ---------------------------------------------------------------------- the bound evaluator


class NumpyEvaluator:
    """The numpy functions bound to one model, with input checks and chunking.

    The interface every evaluator offers :class:`~finite_screw.robot.Robot`
    (docs/model.md): ``forward_kinematics(q, frames, out)``,
    ``jacobian(q, frame, reference, out)`` and ``jacobian_and_pose(q, frame,
    reference)``, taking the user's arguments and checking them.
    """

    name = "numpy"

    def __init__(self, model: Model):
        self.model = model

    def check_q(self, q) -> np.ndarray:
        return as_float_array(q, "q", (self.model.nq,))

    def forward_kinematics(self, q, frames=None, out=None) -> np.ndarray:
        nodes = self.model.frame_nodes(frames)
        q = self.check_q(q)
        shape = q.shape[:-1] + (len(nodes), 4, 4)
        if out is not None:
            check_out(out, shape, q, frame_major=True)
        return in_chunks(lambda qc: poses(self.model, qc, nodes), q, shape[q.ndim - 1:],
                         "forward_kinematics", out=out)

    def jacobian(self, q, frame, reference: str = "world", out=None) -> np.ndarray:
        node = self.model.frame_node[self.model.frame_index(frame)]
        check_reference(reference)
        q = self.check_q(q)
        if out is not None:
            check_out(out, q.shape[:-1] + (6, self.model.nv), q)
        return in_chunks(lambda qc: jacobian(self.model, qc, node, reference), q, (6, self.model.nv),
                         "jacobian", out=out)

    def jacobian_and_pose(self, q, frame, reference: str = "world"):
        node = self.model.frame_node[self.model.frame_index(frame)]
        check_reference(reference)
        return jacobian(self.model, self.check_q(q), node, reference, with_pose=True)
