"""Quaternion distances and interpolation, acos with linear tails: pytorch-kinematics'
``transforms.math``. Quaternions ``w x y z``, assumed unit.

Difference on purpose: :func:`quaternion_slerp` leaves its inputs alone
(pytorch-kinematics flips the sign of the caller's ``q2`` in place).
"""

from __future__ import annotations

import math

import torch

from ....errors import InvalidInputError

__all__ = ["acos_linear_extrapolation", "quaternion_angular_distance", "quaternion_close", "quaternion_slerp"]


def quaternion_angular_distance(q1: torch.Tensor, q2: torch.Tensor) -> torch.Tensor:
    """The angle ``(...)`` of the rotation from ``q2`` to ``q1``, in ``[0, pi]``
    (``q`` and ``-q`` are the same rotation); 0 where the two are
    :func:`quaternion_close` (all of them: pytorch-kinematics' rule)."""
    dot = torch.sum(q1 * q2, dim=-1).clamp(-1.0, 1.0).abs()
    # atan2 of (sin, cos) of the half angle: accurate near 0, where acos is not.
    theta = 2.0 * torch.atan2(torch.sqrt(1.0 - dot * dot), dot)
    return torch.where(quaternion_close(q1, q2), torch.zeros_like(theta), theta)


def quaternion_close(q1: torch.Tensor, q2: torch.Tensor, eps: float = 1e-4):
    """True (a 0-d bool tensor) when every pair is within ``1 - <q1, q2>^2 < eps``."""
    return torch.all(1 - torch.square(torch.sum(q1 * q2, dim=-1)) < eps)


def quaternion_slerp(q1: torch.Tensor, q2: torch.Tensor, t) -> torch.Tensor:
    """Spherical linear interpolation from ``q1`` (``t = 0``) to ``q2`` (``t = 1``)
    along the shorter arc; linear where every pair is within 1e-6 in cosine."""
    cos = torch.sum(q1 * q2, dim=-1, keepdim=True)
    flip = cos < 0
    q2 = torch.where(flip, -q2, q2)
    cos = torch.where(flip, -cos, cos)
    t = torch.as_tensor(t, dtype=q1.dtype, device=q1.device)
    if t.ndim:
        t = t.reshape(t.shape + (1,)) if t.shape == q1.shape[:-1] else t
    if bool(torch.all(cos > 1.0 - 1e-6)):
        return q1 + t * (q2 - q1)
    theta = torch.acos(cos.clamp(-1.0, 1.0))
    s = torch.sin(theta)
    return torch.sin((1.0 - t) * theta) / s * q1 + torch.sin(t * theta) / s * q2


def acos_linear_extrapolation(x: torch.Tensor, bound=1.0 - 1e-4) -> torch.Tensor:
    """``acos(x)`` inside ``[lower, upper]`` (``bound``: a float ``b`` for
    ``[-b, b]``, or a pair), its tangent line outside: finite values and
    gradients for ``x`` slightly past +-1."""
    lower, upper = (-bound, bound) if isinstance(bound, float) else bound
    if lower > upper:
        raise InvalidInputError(f"bound: the lower bound {lower} is above the upper bound {upper}")
    if lower <= -1.0 or upper >= 1.0:
        raise InvalidInputError(f"bound: both bounds must be inside (-1, 1), got ({lower}, {upper})")

    def tangent(x0):
        return (x - x0) * (-1.0 / math.sqrt(1.0 - x0 * x0)) + math.acos(x0)

    inside = torch.acos(x.clamp(lower, upper))
    return torch.where(x >= upper, tangent(upper), torch.where(x <= lower, tangent(lower), inside))
