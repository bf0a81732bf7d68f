"""The homogeneous form of a finite screw on numpy arrays: the arithmetic
that ``FiniteScrew`` and the numpy evaluator share.

``H = (w, a, c, b)`` in R^8 (docs/conventions.md, "Half-turns"), with the
quasi-vector ``S = (a; b) / w`` of Eq. 3: a unit dual quaternion in scaled
coordinates. The triangle product of Eq. 13 is bilinear in it
(:func:`product`), so it needs no division and stays exact at half-turns.
Every function takes ``(..., 8)`` float64 arrays that broadcast, unchecked
(the public face, with its checks, is :class:`~finite_screw.screw.FiniteScrew`).
The compiled and the torch backends have the same functions in their own
algebra modules; tests/test_backend_parity.py holds them to these.
"""

from __future__ import annotations

import numpy as np

from .vectors import cross3, dot
from .errors import InvalidInputError

__all__ = ["split", "join", "product", "normalize", "canonical", "rigid_h", "unit_quaternion"]


def split(h: np.ndarray):
    """``(w, a, c, b)`` views of ``h (..., 8)``: ``(..., 1), (..., 3), (..., 1), (..., 3)``."""
    return h[..., :1], h[..., 1:4], h[..., 4:5], h[..., 5:8]


def join(w, a, c, b) -> np.ndarray:
    """Concatenate the four parts, broadcasting their batch axes."""
    batch = np.broadcast_shapes(w.shape[:-1], a.shape[:-1], c.shape[:-1], b.shape[:-1])
    parts = [np.broadcast_to(x, batch + x.shape[-1:]) for x in (w, a, c, b)]
    return np.concatenate(parts, axis=-1)


def product(h1: np.ndarray, h2: np.ndarray) -> np.ndarray:
    """Homogeneous triangle product ``h1 △ h2``, ``h1`` applied first (Eq. 13;
    docs/conventions.md, "Half-turns")."""
    w1, a1, c1, b1 = split(h1)
    w2, a2, c2, b2 = split(h2)
    w = w1 * w2 - dot(a1, a2)[..., None] / 4
    a = w2 * a1 + w1 * a2 - 0.5 * cross3(a1, a2)
    c = w2 * c1 + w1 * c2 - (dot(a1, b2) + dot(a2, b1))[..., None] / 4
    b = w2 * b1 + w1 * b2 - 0.5 * (cross3(a1, b2) + cross3(b1, a2)) + c2 * a1 + c1 * a2
    return join(w, a, c, b)


def normalize(h: np.ndarray) -> np.ndarray:
    """Scale to ``w^2 + |a|^2/4 = 1`` and project onto ``w c + a.b/4 = 0``.

    Rounding drifts both; without this a long chain slowly stops being rigid.
    """
    w, a, c, b = split(h)
    n = np.sqrt(w**2 + dot(a, a)[..., None] / 4)
    w, a, c, b = w / n, a / n, c / n, b / n
    k = w * c + dot(a, b)[..., None] / 4
    return np.concatenate([w, a, c - k * w, b - k * a], axis=-1)


def canonical(h: np.ndarray) -> np.ndarray:
    """The representative with ``w >= 0`` (``H`` and ``-H`` are one displacement)."""
    return np.where(h[..., :1] < 0, -h, h)


def rigid_h(p: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """Homogeneous screw of the rigid motion ``(p, unit quaternion xyzw)``:
    ``(q0, 2 qv, -p.qv / 2, q0 p + p x qv)`` (docs/conventions.md)."""
    qv, q0 = quat_xyzw[..., :3], quat_xyzw[..., 3:4]
    return np.concatenate([q0, 2 * qv, -0.5 * dot(p, qv)[..., None], q0 * p + cross3(p, qv)], axis=-1)


def unit_quaternion(quat: np.ndarray, kind: str) -> np.ndarray:
    """``quat (..., 4)`` scaled to unit norm; InvalidInputError naming the
    joint ``kind`` if any has a norm below 1e-12 (no rotation to take)."""
    norm = np.sqrt(np.sum(quat * quat, axis=-1, keepdims=True))
    if np.any(norm < 1e-12):
        raise InvalidInputError(f"q: a {kind} joint's quaternion (qx qy qz qw) is zero")
    return quat / norm
