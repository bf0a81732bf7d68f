"""The torch backend's one joints module: a function per joint kind
(``model.KINDS``), shared by its first and second order (``dim``: the
components' axis, as in ``algebra``). The numpy reference is
``finite_screw/evaluators/numpy/joints.py``.

The first order evaluates 1-DoF joints through constant matrices built from
``u`` (``first_order.TorchConstants``: ``H_j = alpha e + beta u`` with ``u`` from
:data:`ONE_DOF_U`; ``first_order.Plan.chain`` takes ``(alpha, beta) = (cos
x/2, sin x/2)``, or ``(1, x)`` for a prismatic joint, for all of a level's
joints at once); the second order
builds their screws with :data:`ONE_DOF_SCREWS`. Multi-DoF joints are
``K G(x) K^-1`` with ``G`` from :data:`MOTIONS`.
"""

from __future__ import annotations

import numpy as np
import torch

from ...model import BALL, FLOATING, PLANAR, PRISMATIC, REVOLUTE
from .algebra import rigid_h, unit_quaternion

__all__ = ["MOTIONS", "ONE_DOF_SCREWS", "ONE_DOF_U"]


def revolute(x: torch.Tensor, xi: torch.Tensor) -> torch.Tensor:
    """Eq. 3 at ``x (..., 1)``: ``(cos(x/2), 2 sin(x/2) xi_w, 0, 2 sin(x/2) xi_v)`` ``(..., 8)``."""
    s2 = 2 * torch.sin(x / 2)
    return torch.cat([torch.cos(x / 2), s2 * xi[:3], torch.zeros_like(x), s2 * xi[3:]], dim=-1)


def prismatic(x: torch.Tensor, xi: torch.Tensor) -> torch.Tensor:
    """Eq. 3 at ``x (..., 1)`` with theta = 0: ``(1, 0, 0, x xi_v)`` ``(..., 8)``."""
    zero = torch.zeros_like(x)
    return torch.cat([torch.ones_like(x), zero.expand(x.shape[:-1] + (3,)), zero, x * xi[3:]], dim=-1)


def revolute_u(xi: np.ndarray) -> np.ndarray:
    """``u`` of ``H_j = cos(x/2) e + sin(x/2) u``: ``(0, 2 xi_w, 0, 2 xi_v)``."""
    u = np.zeros(8)
    u[1:4], u[5:8] = 2 * xi[:3], 2 * xi[3:]
    return u


def prismatic_u(xi: np.ndarray) -> np.ndarray:
    """``u`` of ``H_j = e + x u``: ``(0, 0, 0, xi_v)``."""
    u = np.zeros(8)
    u[5:8] = xi[3:]
    return u


def floating(x: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """``G`` of ``[x y z qx qy qz qw]`` on axis ``dim`` (the quaternion normalised)."""
    return rigid_h(x.narrow(dim, 0, 3), unit_quaternion(x.narrow(dim, 3, 4), dim), dim)


def ball(x: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """``G`` of ``[qx qy qz qw]`` (normalised): a rotation about the motion frame's origin."""
    quat = unit_quaternion(x, dim)
    return rigid_h(torch.zeros_like(quat.narrow(dim, 0, 3)), quat, dim)


def planar(x: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """``G`` of ``[x y theta]``: a translation in the plane, then the rotation about z."""
    th = x.narrow(dim, 2, 1)
    z = torch.zeros_like(th)
    return rigid_h(torch.cat([x.narrow(dim, 0, 2), z], dim), torch.cat([z, z, torch.sin(th / 2), torch.cos(th / 2)],
                                                                     dim), dim)


#: A 1-DoF kind's screw at ``(x (..., 1), xi (6,))``, component-last.
ONE_DOF_SCREWS = {REVOLUTE: revolute, PRISMATIC: prismatic}
#: A 1-DoF kind's ``u`` (numpy, float64) for the first order's constant matrices ...
ONE_DOF_U = {REVOLUTE: revolute_u, PRISMATIC: prismatic_u}
#: A multi-DoF kind's motion ``G(x)`` in its motion frame; ``x``: its coordinates on axis ``dim``.
MOTIONS = {FLOATING: floating, PLANAR: planar, BALL: ball}
