"""Rotations in numpy: the one home of the conversions that the readers, the
model, IK, the adapters and the drop-in share.

Quaternions here are ``(w, x, y, z)`` with ``w >= 0`` unless a name says
``xyzw`` (the order of a free joint's ``q``, docs/conventions.md). Every
function takes leading batch axes unless it says it takes one rotation.
One function is torch's twin of a numpy one (``_torch``: IK's torch solver
and the drop-in share it); it imports torch when called, so this module
needs numpy only.
``validation/references.py`` keeps its own formulas on purpose: a reference
must not share code with what it checks.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "frame_with_z",
    "matrix_from_quaternion",
    "quaternion_from_matrix",
    "quaternion_from_matrix_torch",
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


def quaternion_from_matrix_torch(R):
    """:func:`quaternion_from_matrix` in torch ops, ``(..., 3, 3)`` ->
    ``(..., 4)`` ``w x y z``: of the four candidates (one per largest of
    ``|w|, |x|, |y|, |z|``) the best-conditioned one, with that candidate's
    sign (pytorch-kinematics' ``matrix_to_quaternion`` does the same; flip
    where ``w < 0`` for ``w >= 0``). No branching on values, so it runs under
    ``torch.compile(fullgraph=True)``."""
    import torch

    m00, m01, m02, m10, m11, m12, m20, m21, m22 = R.reshape(R.shape[:-2] + (9,)).unbind(-1)
    # 4 q_i^2 for (w, x, y, z).
    four_sq = torch.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                           1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    # Row i: 4 q_i * (w, x, y, z); divided by 4 q_i it is the quaternion.
    rows = torch.stack([
        torch.stack([four_sq[..., 0], m21 - m12, m02 - m20, m10 - m01], -1),
        torch.stack([m21 - m12, four_sq[..., 1], m10 + m01, m02 + m20], -1),
        torch.stack([m02 - m20, m10 + m01, four_sq[..., 2], m12 + m21], -1),
        torch.stack([m10 - m01, m20 + m02, m21 + m12, four_sq[..., 3]], -1),
    ], -2)
    best = four_sq.argmax(-1, keepdim=True)  # the largest |q_i|: 4 q_i^2 >= 1, a division by >= 2
    row = rows.gather(-2, best[..., None].expand(best.shape[:-1] + (1, 4))).squeeze(-2)
    return row / (2.0 * torch.sqrt(four_sq.gather(-1, best).clamp_min(0.25)))


def rotation_about(axis, angle) -> np.ndarray:
    """Rodrigues: the rotation ``(3, 3)`` by ``angle`` about one unit ``axis``."""
    x, y, z = np.asarray(axis, dtype=float)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def frame_with_z(axis) -> np.ndarray:
    """The minimal rotation ``(3, 3)`` taking e_z to one ``axis`` (normalised
    here; MuJoCo's ``zaxis``): ``I + K + K^2 / (1 + c)`` with ``K = [e_z x n]``
    and ``c = n_z``. Within ``|e_z x n| < 1e-7`` of -e_z, a half-turn about x,
    as MuJoCo's compiler (measured: mujoco 3, ``<body zaxis=...>``)."""
    n = np.asarray(axis, dtype=float)
    n = n / np.linalg.norm(n)
    c = float(n[2])
    k = np.cross([0.0, 0.0, 1.0], n)
    s2 = float(k @ k)  # sin^2 of the angle, exact where 1 + c cancels
    if c < 0 and s2 < 1e-14:
        return np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    # 1 / (1 + c) = (1 - c) / sin^2: the second form where c is near -1.
    return np.eye(3) + K + K @ K * (1 / (1 + c) if c >= 0 else (1 - c) / s2)
