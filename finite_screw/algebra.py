"""The Lie algebra side: instantaneous screws (twists) and how finite screws move.

Twists are ``(w; v)``, angular part first, in the fixed frame (paper Eq. 6).
"""

from __future__ import annotations

import numpy as np

from .vectors import as_float_array, cross3, dot, skew
from .screw import FiniteScrew

__all__ = ["cross", "hat", "twist_from_rate", "rate_from_twist"]


def cross(x, y) -> np.ndarray:
    """The screw cross product (Eq. 14), ``(..., 6) x (..., 6) -> (..., 6)``:

        (w1; v1) x (w2; v2) = (w1 x w2; w1 x v2 + v1 x w2)

    It is bilinear (Eq. 30-31), antisymmetric (Eq. 32), satisfies the Jacobi
    identity (Eq. 33) and equals the se(3) commutator ``[hat(x), hat(y)]``.
    """
    x = as_float_array(x, "x", (6,))
    y = as_float_array(y, "y", (6,))
    w1, v1, w2, v2 = x[..., :3], x[..., 3:], y[..., :3], y[..., 3:]
    return np.concatenate([cross3(w1, w2), cross3(w1, v2) + cross3(v1, w2)], axis=-1)


def hat(twist) -> np.ndarray:
    """The 4x4 matrix ``[[ [w], v ], [0, 0]]`` of a twist (or of a quasi-vector)."""
    twist = as_float_array(twist, "twist", (6,))
    out = np.zeros(twist.shape[:-1] + (4, 4))
    out[..., :3, :3] = skew(twist[..., :3])
    out[..., :3, 3] = twist[..., 3:]
    return out


def _quasi_vector(S) -> np.ndarray:
    if isinstance(S, FiniteScrew):
        return S.vector
    return as_float_array(S, "S", (6,))


def twist_from_rate(S, S_dot) -> np.ndarray:
    """The spatial twist ``(w; v)`` of a moving finite screw ``S(t)`` with rate ``S_dot``.

    The derivative law away from the identity (docs/conventions.md, "The adjoint", generalising
    Eq. 4-6): ``hat(twist) = (I - hat(S)/2)^-1 hat(S_dot) (I + hat(S)/2)^-1``.
    At ``S = 0`` it is ``S_dot`` itself (Eq. 5-6). ``S`` is a quasi-vector
    ``(..., 6)`` or a FiniteScrew (which must not be a half-turn).
    """
    S = _quasi_vector(S)
    S_dot = as_float_array(S_dot, "S_dot", (6,))
    a, b, da, db = S[..., :3], S[..., 3:], S_dot[..., :3], S_dot[..., 3:]
    n2 = (1 + dot(a, a) / 4)[..., None]
    w = (da + 0.5 * cross3(a, da)) / n2
    v = (
        db
        + 0.5 * (cross3(a, db) + cross3(b, da))
        + 0.25 * ((dot(da, b) + dot(a, db))[..., None] * a - dot(a, b)[..., None] * da)
    ) / n2
    return np.concatenate([w, v], axis=-1)


def rate_from_twist(S, twist) -> np.ndarray:
    """The inverse of ``twist_from_rate``: the rate ``S_dot`` that moves ``S``
    with the spatial twist ``(w; v)`` (docs/conventions.md, "The adjoint"):

        da = w - a x w / 2 + (a.w) a / 4,   db = (I - [a]/2)(v + w x b / 2)
    """
    S = _quasi_vector(S)
    twist = as_float_array(twist, "twist", (6,))
    a, b, w, v = S[..., :3], S[..., 3:], twist[..., :3], twist[..., 3:]
    da = w - 0.5 * cross3(a, w) + 0.25 * dot(a, w)[..., None] * a
    u = v + 0.5 * cross3(w, b)
    db = u - 0.5 * cross3(a, u)
    return np.concatenate([da, db], axis=-1)
