"""The numpy backend's one joints module: a function per joint kind
(``model.KINDS``), and each joint's Jacobian columns, shared by its first
and second order.

Each moving joint at node ``i`` has a unit home-pose screw ``xi_i`` and, at
its value ``x = mult q + offset``, the finite screw of Eq. 3, here in
homogeneous form ``(w, a, c, b)`` (docs/conventions.md):

    revolute   (cos(x/2), 2 sin(x/2) xi_w, 0, 2 sin(x/2) xi_v)
    prismatic  (1, 0, 0, x xi_v)
    multi-DoF  K G(x) K^-1   (G: the rigid motion of the coordinates in the
                              motion frame K; floating, planar, ball)
"""

from __future__ import annotations

import numpy as np

from ...model import BALL, FIXED, FLOATING, PLANAR, PRISMATIC, REVOLUTE, WIDTHS, Model
from ...screw import FiniteScrew
from .algebra import normalize, product, rigid_h, unit_quaternion

__all__ = ["ONE_DOF_SCREWS", "MOTIONS", "joint_h", "one_dof_column", "motion_frame_columns"]


def _cat(*parts) -> np.ndarray:
    return np.concatenate(parts, axis=-1)


def revolute(x: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """Eq. 3 with theta = x, t = 0, in homogeneous form ``(cos, 2 sin xi)``."""
    half = x / 2
    sin2 = (2 * np.sin(half))[..., None]
    return _cat(np.cos(half)[..., None], sin2 * xi[:3], np.zeros(x.shape + (1,)), sin2 * xi[3:])


def prismatic(x: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """Eq. 3 with theta = 0, t = x: ``(1, 0, 0, x xi_v)``."""
    return _cat(np.ones(x.shape + (1,)), np.zeros(x.shape + (3,)), np.zeros(x.shape + (1,)), x[..., None] * xi[3:])


def floating(x: np.ndarray) -> np.ndarray:
    """``[x y z qx qy qz qw]`` (the quaternion is normalised)."""
    return rigid_h(x[..., :3], unit_quaternion(x[..., 3:7], "floating"))


def ball(x: np.ndarray) -> np.ndarray:
    """``[qx qy qz qw]`` (normalised): a rotation about the motion frame's origin."""
    return rigid_h(np.zeros(x.shape[:-1] + (3,)), unit_quaternion(x, "ball"))


def planar(x: np.ndarray) -> np.ndarray:
    """``[x y theta]``: a translation in the plane, then the rotation about z."""
    th = x[..., 2]
    p = np.stack([x[..., 0], x[..., 1], np.zeros_like(th)], axis=-1)
    zero = np.zeros_like(th)
    return rigid_h(p, np.stack([zero, zero, np.sin(th / 2), np.cos(th / 2)], axis=-1))


#: A 1-DoF kind's screw at ``(x, xi)``.
ONE_DOF_SCREWS = {REVOLUTE: revolute, PRISMATIC: prismatic}
#: A multi-DoF kind's motion ``G(x)`` in its motion frame.
MOTIONS = {FLOATING: floating, PLANAR: planar, BALL: ball}


def joint_h(model: Model, q: np.ndarray, i: int) -> np.ndarray:
    """Homogeneous finite screw of node i's joint at q, about its home-pose axis, ``(..., 8)``."""
    code = model.kind[i]
    k = model.q_index[i]
    if code == FIXED or k < 0:
        h = np.zeros(q.shape[:-1] + (8,))
        h[..., 0] = 1.0
        return h
    if code in ONE_DOF_SCREWS:
        return ONE_DOF_SCREWS[code](model.mult[i] * q[..., k] + model.offset[i], model.xi[i])
    # Multi-DoF joints: K G(x) K^-1 with K the home pose of the motion frame.
    G = MOTIONS[code](q[..., k: k + WIDTHS[code][0]])
    Kh = FiniteScrew.from_matrix(model.K[i]).homogeneous
    return normalize(product(product(FiniteScrew(Kh).inverse().homogeneous, G), Kh))


def one_dof_column(model: Model, i: int, h: np.ndarray, batch: tuple) -> np.ndarray:
    """The derivative law's column of node i's 1-DoF joint (Eq. 22-25), a world
    twist ``(..., 6)``: ``mult_i Ad_{S_chain(parent)} xi_i``; ``h``: the chain ``(..., N, 8)``."""
    p, xi = model.parent[i], model.xi[i]
    col = np.broadcast_to(xi, batch + (6,)) if p < 0 else FiniteScrew(h[..., p, :]).adjoint(xi)
    return model.mult[i] * col


def motion_frame_columns(model: Model, i: int, h: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """A multi-DoF joint's columns ``(..., len(basis), 6)``: its local ``basis``
    (rows of ``model.BASIS``) moved by its motion frame after its own motion, ``K △ S_chain(i)``."""
    K = FiniteScrew.from_matrix(model.K[i])
    frame = FiniteScrew(normalize(product(K.homogeneous, h[..., i, :])))
    return FiniteScrew(frame.homogeneous[..., None, :]).adjoint(basis)


