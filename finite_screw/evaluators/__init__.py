"""The evaluators: one per backend, each covering the first and the second order.

    evaluators/numpy/   the readable reference (numpy only)
    evaluators/numba/   compiled (``pip install 'finite-screw[fast]'``)
    evaluators/torch/   torch tensors, differentiable (``[torch]``; through
                        :class:`~finite_screw.torch_backend.TorchRobot`)

Each backend package has one ``algebra`` module (the homogeneous triangle
product of Eq. 13, normalisation, the rigid-motion screw, the adjoint, the
screw cross product of Eq. 14, the zero-quaternion check) and one ``joints``
module (a function per joint kind of ``model.KINDS``), which its first and
second order share. ``frame_columns`` holds what every backend's second
order shares: a frame's velocity columns, fixed by the model
(docs/second_order.md). How to add a joint kind: docs/model.md.

:class:`~finite_screw.robot.Robot` binds the numpy or the numba evaluator
(``Robot.evaluator(backend)``); both have the methods of :class:`Evaluator`,
which take the user's arguments, check them (typed errors naming the
argument) and return float64 numpy arrays. This module imports nothing
heavy: it only states the interface.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Evaluator"]


@runtime_checkable
class Evaluator(Protocol):
    """What an evaluator bound to one :class:`~finite_screw.model.Model` offers.

    Shapes: ``q (..., nq)``, ``v`` and ``a (..., nv)`` (batch shapes that
    broadcast); ``frame`` a frame name or index; ``reference`` one of
    ``model.REFERENCES`` (Pinocchio's WORLD, LOCAL, LOCAL_WORLD_ALIGNED);
    Jacobian rows ``(v; w)``. ``out``: a caller's array to write into
    (``Robot.forward_kinematics`` documents which).
    """

    name: str

    def forward_kinematics(self, q, frames=None, out=None) -> np.ndarray:
        """``T_world_frame (..., K, 4, 4)`` of ``frames`` (default: every frame)."""

    def jacobian(self, q, frame, reference: str = "world", out=None) -> np.ndarray:
        """The frame Jacobian ``(..., 6, nv)`` in ``reference`` (Eq. 22-25)."""

    def jacobian_and_pose(self, q, frame, reference: str = "world") -> tuple[np.ndarray, np.ndarray]:
        """``(jacobian, T_world_frame (..., 4, 4))`` from one pass."""

    def jacobian_time_variation(self, q, v, frame, reference: str = "world") -> np.ndarray:
        """``J-dot (..., 6, nv)`` at velocity ``v`` (docs/second_order.md)."""

    def frame_acceleration(self, q, v, a, frame, reference: str = "world", classical: bool = False) -> np.ndarray:
        """The frame's spatial (or classical) acceleration ``(..., 6)``, ``(linear; angular)``."""

    def kinematic_hessian(self, q, frame, reference: str = "world") -> np.ndarray:
        """``H (..., 6, nv, nv)``, ``H[..., i, j, k] = d J[..., i, j] / d q_k``."""
