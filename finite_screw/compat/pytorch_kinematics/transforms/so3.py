"""SO(3) exponential and logarithm, rotation angles: pytorch-kinematics' ``transforms.so3``.

Matrices ``(N, 3, 3)``, rotation vectors ``(N, 3)``.
"""

from __future__ import annotations

import torch

from ....errors import InvalidInputError
from .math import acos_linear_extrapolation
from .rotation_conversions import (axis_angle_to_matrix, matrix_to_quaternion, quaternion_to_axis_angle,
                                   standardize_quaternion)

__all__ = ["hat", "hat_inv", "so3_exp_map", "so3_log_map", "so3_relative_angle", "so3_rotation_angle"]


def _check_batch(R, name):
    if not torch.is_tensor(R) or R.ndim != 3 or R.shape[1:] != (3, 3):
        raise InvalidInputError(f"{name}: expected a tensor of shape (N, 3, 3), got "
                                f"{tuple(R.shape) if torch.is_tensor(R) else type(R).__name__}")
    return R


def so3_rotation_angle(R: torch.Tensor, eps: float = 1e-4, cos_angle: bool = False,
                       cos_bound: float = 1e-4) -> torch.Tensor:
    """``acos((trace R - 1) / 2)`` per matrix, ``(N,)`` (the cosine with
    ``cos_angle``); the acos has linear tails beyond ``1 - cos_bound``."""
    _check_batch(R, "R")
    trace = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    if bool(((trace < -1.0 - eps) | (trace > 3.0 + eps)).any()):
        raise InvalidInputError("R: a matrix has its trace outside [-1 - eps, 3 + eps] (not a rotation)")
    c = (trace - 1.0) * 0.5
    if cos_angle:
        return c
    return acos_linear_extrapolation(c, 1.0 - cos_bound) if cos_bound > 0.0 else torch.acos(c)


def so3_relative_angle(R1: torch.Tensor, R2: torch.Tensor, cos_angle: bool = False) -> torch.Tensor:
    """The angle of ``R1 R2^T``, ``(N,)``: the geodesic distance."""
    _check_batch(R1, "R1")
    _check_batch(R2, "R2")
    return so3_rotation_angle(R1 @ R2.transpose(1, 2), cos_angle=cos_angle)


def so3_exp_map(log_rot: torch.Tensor, eps: float = 0.0001) -> torch.Tensor:
    """Rotation vectors ``(N, 3)`` -> ``(N, 3, 3)`` (Rodrigues)."""
    if not torch.is_tensor(log_rot) or log_rot.ndim != 2 or log_rot.shape[1] != 3:
        raise InvalidInputError("log_rot: expected a tensor of shape (N, 3)")
    return axis_angle_to_matrix(log_rot)


def so3_log_map(R: torch.Tensor, eps: float = 0.0001) -> torch.Tensor:
    """``(N, 3, 3)`` -> rotation vectors ``(N, 3)``, angle in ``[0, pi]``."""
    _check_batch(R, "R")
    return quaternion_to_axis_angle(standardize_quaternion(matrix_to_quaternion(R)))


def hat(v: torch.Tensor) -> torch.Tensor:
    """``(N, 3)`` -> the skew matrices ``(N, 3, 3)`` with ``hat(v) @ x = v x x``."""
    if not torch.is_tensor(v) or v.ndim != 2 or v.shape[1] != 3:
        raise InvalidInputError("v: expected a tensor of shape (N, 3)")
    x, y, z = v.unbind(1)
    o = torch.zeros_like(x)
    return torch.stack([o, -z, y, z, o, -x, -y, x, o], 1).reshape(-1, 3, 3)


def hat_inv(h: torch.Tensor) -> torch.Tensor:
    """The inverse of :func:`hat`, ``(N, 3, 3) -> (N, 3)`` (InvalidInputError if not skew)."""
    _check_batch(h, "h")
    if float((h + h.transpose(1, 2)).abs().max()) > 1e-5:
        raise InvalidInputError("h: not skew-symmetric")
    return torch.stack([h[:, 2, 1], h[:, 0, 2], h[:, 1, 0]], 1)
