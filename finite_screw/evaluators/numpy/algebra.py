"""The numpy backend's one algebra module, shared by its first and second
order: the homogeneous form (:mod:`finite_screw.homogeneous`: the triangle
product of Eq. 13, normalisation, the rigid-motion screw, the zero-quaternion
check), the screw cross product of Eq. 14 (:func:`finite_screw.algebra.cross`),
and the twist operations the references need (the adjoint is
:meth:`FiniteScrew.adjoint <finite_screw.screw.FiniteScrew.adjoint>`)."""

from __future__ import annotations

import numpy as np

from ...vectors import cross3
from ...algebra import cross
from ...homogeneous import normalize, product, rigid_h, unit_quaternion

__all__ = ["adjoint_inverse", "cross", "normalize", "product", "rigid_h", "rows_vw", "shift_to", "unit_quaternion"]


def adjoint_inverse(T: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """``Ad_{T^-1}`` of twists ``(..., K, 6)`` with ``T (..., 4, 4)``: world -> the frame's axes and origin."""
    R, p = T[..., None, :3, :3], T[..., None, :3, 3]
    w, v = twist[..., :3], twist[..., 3:]
    Rt = np.swapaxes(R, -1, -2)
    w_l = (Rt @ w[..., None])[..., 0]
    v_l = (Rt @ (v - cross3(p, w))[..., None])[..., 0]
    return np.concatenate([w_l, v_l], axis=-1)


def shift_to(twist: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The linear part of twists ``(..., K, 6)`` taken at the point ``p (..., 3)``:
    ``(w; v + w × p)`` (local_world_aligned axes)."""
    w = twist[..., :3]
    return np.concatenate([w, twist[..., 3:] + cross3(w, p[..., None, :])], axis=-1)


def rows_vw(cols: np.ndarray) -> np.ndarray:
    """Twist columns ``(..., nv, 6)`` in (w; v) -> ``(..., 6, nv)`` rows (v; w)."""
    return np.swapaxes(np.concatenate([cols[..., 3:], cols[..., :3]], axis=-1), -1, -2)
