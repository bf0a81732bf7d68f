"""The compiled backend's one joints module: a function per joint kind
(``model.KINDS``), shared by the first- and the second-order kernels.

A 1-DoF joint at value ``x = mult q + offset`` has the homogeneous screw
``(c, s2 xi_w, 0, s2 xi_v)`` (Eq. 3), and its kernels use it through
``(c, s2)`` (``algebra._joint_product``): revolute ``(cos x/2, 2 sin x/2)``,
prismatic ``(1, x)`` with ``xi_w = 0``. A multi-DoF joint is ``K G(q) K^-1``
with ``G`` the rigid motion of its coordinates in its motion frame ``K``
(docs/model.md); its velocities are the local basis ``model.BASIS`` moved by
the motion frame (``_basis_twist``). The numpy reference is
``finite_screw/evaluators/numpy/joints.py``.
"""

from __future__ import annotations

from ...model import FLOATING, PLANAR, PRISMATIC, REVOLUTE
from .algebra import _normalize, _product, _rigid_h, _unit_quaternion
from .layout import _K, _KINV, _OK, _SC, LANES, _jit, _row
from .sincos import _sincos_half, _sincos_lanes


@_jit
def _revolute(x, poly):
    """``(cos(x/2), 2 sin(x/2))`` of a revolute (or continuous) joint at ``x``."""
    return _sincos_half(x, poly)


@_jit
def _prismatic(x):
    """``(1, x)`` of a prismatic joint at ``x`` (its ``xi_w`` is zero)."""
    return 1.0, x


@_jit
def _is_one_dof(kind):
    """Whether the kernels take ``kind`` through ``(c, s2)`` (``_one_dof``)."""
    return kind == REVOLUTE or kind == PRISMATIC


@_jit
def _one_dof(kind, x, poly):
    """``(c, s2)`` of a 1-DoF joint of ``kind`` at ``x``."""
    if kind == REVOLUTE:
        return _revolute(x, poly)
    return _prismatic(x)


@_jit
def _one_dof_axis(kind, xi):
    """The 6-tuple ``xi`` the product ``(c, s2 xi_w, 0, s2 xi_v) △ h`` takes:
    the home-pose screw, its angular part zeroed for a prismatic joint."""
    if kind == PRISMATIC:
        return (0.0, 0.0, 0.0, xi[3], xi[4], xi[5])
    return xi


@_jit
def _one_dof_lanes(kind, x, nb, S, poly):
    """``_one_dof`` of the lanes ``x[:nb]`` into rows ``_SC`` (c) and ``_SC+1``
    (s2) of a block's scratch ``S``, one vectorizable loop per kind."""
    if kind == REVOLUTE:  # Eq. 3 in homogeneous form: (cos(x/2), 2 sin(x/2) xi)
        _sincos_lanes(x, nb, S, poly)
        return
    for b in range(nb):  # prismatic: (1, 0, 0, x xi_v)
        S[_SC * LANES + b] = 1.0
        S[(_SC + 1) * LANES + b] = x[b]


@_jit
def _n_velocities(kind):
    """How many velocities (Jacobian columns) a multi-DoF joint of ``kind`` has."""
    return 6 if kind == FLOATING else 3


@_jit
def _floating(q, k):
    """``(G, status)`` of ``q[k:k+7] = [x y z qx qy qz qw]`` (the quaternion normalised)."""
    s, status = _unit_quaternion(q[k + 3], q[k + 4], q[k + 5], q[k + 6])
    return _rigid_h(q[k], q[k + 1], q[k + 2], q[k + 6] * s, q[k + 3] * s, q[k + 4] * s, q[k + 5] * s), status


@_jit
def _planar(q, k, poly):
    """``(G, status)`` of ``q[k:k+3] = [x y theta]``: a rotation theta about z, then the translation (x, y)."""
    c, s2 = _sincos_half(q[k + 2], poly)
    return _rigid_h(q[k], q[k + 1], 0.0, c, 0.0, 0.0, s2 / 2), _OK


@_jit
def _ball(q, k):
    """``(G, status)`` of ``q[k:k+4] = [qx qy qz qw]`` (normalised): a rotation about the motion frame's origin."""
    s, status = _unit_quaternion(q[k], q[k + 1], q[k + 2], q[k + 3])
    return _rigid_h(0.0, 0.0, 0.0, q[k + 3] * s, q[k] * s, q[k + 1] * s, q[k + 2] * s), status


@_jit
def _multi_dof_h(q, k, P, i, kind, poly):
    """``(h, status)``: a multi-DoF joint's screw ``K G(q) K^-1`` (the numpy
    ``joint_h``), from its coordinates ``q[k:]``; ``P`` the packed parameters."""
    if kind == PLANAR:
        G, status = _planar(q, k, poly)
    elif kind == FLOATING:
        G, status = _floating(q, k)
    else:  # BALL
        G, status = _ball(q, k)
    return _normalize(_product(_product(_row(P, i, _KINV, 8), G), _row(P, i, _K, 8))), status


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


