"""Rotations in numpy: the one home of the conversions that the readers, the
model, IK, the adapters and the drop-in share.

Quaternions here are ``(w, x, y, z)`` with ``w >= 0`` unless a name says
``xyzw`` (the order of a free joint's ``q``, docs/conventions.md). Every
function takes leading batch axes unless it says it takes one rotation.
``validation/references.py`` keeps its own formulas on purpose: a reference
must not share code with what it checks.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "frame_with_z",
    "matrix_from_quaternion",
    "quaternion_from_matrix",
    "rotation_about",
    "rpy_to_matrix",
]


def rpy_to_matrix(roll, pitch, yaw) -> np.ndarray:
    """Fixed-axis roll, pitch, yaw (URDF ``rpy``, SDFormat ``euler_rpy``) ->
    ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, ``(..., 3, 3)``."""
    r, p, y = (np.asarray(a, dtype=float) for a in (roll, pitch, yaw))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rows = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]
    return np.stack([np.stack(np.broadcast_arrays(*row), axis=-1) for row in rows], axis=-2)


def matrix_from_quaternion(wxyz) -> np.ndarray:
    """The rotation ``(..., 3, 3)`` of quaternions ``(..., 4)`` in ``w x y z``
    order, normalised here (the caller checks for zero)."""
    q = np.asarray(wxyz, dtype=float)
    w, x, y, z = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def quaternion_from_matrix(R) -> np.ndarray:
    """Unit quaternions ``(..., 4)``, ``w x y z`` with ``w >= 0``, of rotations
    ``(..., 3, 3)`` (Shepperd's method: divide by the largest of the four
    candidate components, never by a small one, so it is exact at half-turns)."""
    r = np.asarray(R, dtype=float)
    tr = r[..., 0, 0] + r[..., 1, 1] + r[..., 2, 2]
    diag = np.stack([tr, r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]], axis=-1)
    k = np.argmax(diag, axis=-1)
    d21, d02, d10 = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s01, s02, s12 = r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1]
    big = np.sqrt(np.maximum(1 + 2 * np.take_along_axis(diag, k[..., None], -1)[..., 0] - tr, 1e-300))
    # Candidates: 4 * q_k * q for each choice of k.
    cands = np.stack(
        [
            np.stack([big * big, d21, d02, d10], axis=-1),
            np.stack([d21, big * big, s01, s02], axis=-1),
            np.stack([d02, s01, big * big, s12], axis=-1),
            np.stack([d10, s02, s12, big * big], axis=-1),
        ],
        axis=-2,
    )
    q = np.take_along_axis(cands, k[..., None, None], -2)[..., 0, :] / (2 * big[..., None])
    q = q / np.sqrt(np.sum(q * q, axis=-1, keepdims=True))
    return np.where(q[..., :1] < 0, -q, q)


def rotation_about(axis, angle) -> np.ndarray:
    """Rodrigues: the rotation ``(3, 3)`` by ``angle`` about one unit ``axis``."""
    x, y, z = np.asarray(axis, dtype=float)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def frame_with_z(axis) -> np.ndarray:
    """The minimal rotation ``(3, 3)`` taking e_z to one ``axis`` (normalised
    here; MuJoCo's ``zaxis``); a half-turn about x when the axis is -e_z."""
    n = np.asarray(axis, dtype=float)
    n = n / np.linalg.norm(n)
    c = float(n[2])
    if c < -1 + 1e-14:
        return np.diag([1.0, -1.0, -1.0])
    k = np.cross([0.0, 0.0, 1.0], n)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)
