"""The torch backend: a :class:`~finite_screw.model.Model` evaluated over torch
tensors, differentiable, first and second order. Users reach it through
:class:`~finite_screw.torch_backend.TorchRobot` (``Robot.to_torch``).

By concern: ``algebra`` and ``joints`` (shared by both orders),
``first_order`` (:class:`TorchConstants`, the model's constants as tensors,
and :class:`Plan`, the nodes one evaluation visits), ``second_order``, and
``grad`` (the CPU fast path's backward: the compiled FK's vector-Jacobian
product).
"""

from .first_order import Plan, TorchConstants, as_tensor

__all__ = ["Plan", "TorchConstants", "as_tensor"]
