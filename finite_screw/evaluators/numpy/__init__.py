"""The numpy evaluator: the readable reference that mirrors the paper, first
and second order, over a :class:`~finite_screw.model.Model` (docs/model.md).

By concern: ``algebra`` (the homogeneous form and the twist operations),
``joints`` (a function per joint kind), ``first_order`` (chain, poses,
Jacobians: Eq. 13, 22-25), ``second_order`` (the screw cross product,
Eq. 14: docs/second_order.md), and :class:`NumpyEvaluator`, which
:class:`~finite_screw.robot.Robot` binds: it checks user input, bounds
memory, and calls these functions.
"""

from __future__ import annotations

import numpy as np

from ...vectors import as_float_array
from ...model import Model, check_reference
from ...settings import check_out, in_chunks
from ..frame_columns import FrameColumns, check_inputs
from . import second_order
from .first_order import chain, express, jacobian, joint_screws, poses
from .joints import joint_h

__all__ = ["NumpyEvaluator", "chain", "express", "jacobian", "joint_h", "joint_screws", "poses"]


class NumpyEvaluator:
    """The numpy functions bound to one model, with input checks and chunking.

    The interface every evaluator offers :class:`~finite_screw.robot.Robot`
    (``finite_screw.evaluators.Evaluator``): ``forward_kinematics(q, frames,
    out)``, ``jacobian(q, frame, reference, out)``, ``jacobian_and_pose(q,
    frame, reference)``, ``jacobian_time_variation(q, v, frame, reference)``,
    ``frame_acceleration(q, v, a, frame, reference, classical)`` and
    ``kinematic_hessian(q, frame, reference)``, taking the user's arguments
    and checking them.
    """

    name = "numpy"

    def __init__(self, model: Model):
        self.model = model
        self._columns: dict[int, FrameColumns] = {}  # node -> its path's columns; only grows

    def check_q(self, q) -> np.ndarray:
        return as_float_array(q, "q", (self.model.nq,))

    # ------------------------------------------------------------------ first order

    def forward_kinematics(self, q, frames=None, out=None) -> np.ndarray:
        nodes = self.model.frame_nodes(frames)
        q = self.check_q(q)
        shape = q.shape[:-1] + (len(nodes), 4, 4)
        if out is not None:
            check_out(out, shape, q, frame_major=True)
        return in_chunks(lambda qc: poses(self.model, qc, nodes), q, shape[q.ndim - 1:],
                         "forward_kinematics", out=out)

    def jacobian(self, q, frame, reference: str = "world", out=None) -> np.ndarray:
        node = self.model.frame_node[self.model.frame_index(frame)]
        check_reference(reference)
        q = self.check_q(q)
        if out is not None:
            check_out(out, q.shape[:-1] + (6, self.model.nv), q)
        return in_chunks(lambda qc: jacobian(self.model, qc, node, reference), q, (6, self.model.nv),
                         "jacobian", out=out)

    def jacobian_and_pose(self, q, frame, reference: str = "world"):
        node = self.model.frame_node[self.model.frame_index(frame)]
        check_reference(reference)
        return jacobian(self.model, self.check_q(q), node, reference, with_pose=True)

    # ------------------------------------------------------------------ second order

    def frame_columns(self, frame) -> FrameColumns:
        """The velocity columns of ``frame``'s path (cached)."""
        node = int(self.model.frame_node[self.model.frame_index(frame)])
        columns = self._columns.get(node)
        if columns is None:
            columns = self._columns[node] = FrameColumns(self.model, node)
        return columns

    def _run(self, fn, arrays, inner, what):
        """``fn(*arrays)`` a chunk of configurations at a time (the memory limit of settings)."""
        widths = [x.shape[-1] for x in arrays]
        X = np.concatenate(arrays, axis=-1) if len(arrays) > 1 else np.ascontiguousarray(arrays[0])
        splits = np.cumsum(widths)[:-1]
        return in_chunks(lambda Xc: fn(*np.split(Xc, splits, axis=-1)), X, inner, what)

    def jacobian_time_variation(self, q, v, frame, reference="world") -> np.ndarray:
        columns = self.frame_columns(frame)
        q, v = check_inputs(self.model, reference, q=q, v=v)
        fn = lambda qc, vc: second_order.jacobian_time_variation(  # noqa: E731
            self.model, qc, vc, columns.node, reference, columns)
        return self._run(fn, [q, v], (6, self.model.nv), "jacobian_time_variation")

    def frame_acceleration(self, q, v, a, frame, reference="world", classical=False) -> np.ndarray:
        columns = self.frame_columns(frame)
        q, v, a = check_inputs(self.model, reference, q=q, v=v, a=a)
        fn = lambda qc, vc, ac: second_order.frame_acceleration(  # noqa: E731
            self.model, qc, vc, ac, columns.node, reference, bool(classical), columns)
        return self._run(fn, [q, v, a], (6,), "frame_acceleration")

    def kinematic_hessian(self, q, frame, reference="world") -> np.ndarray:
        columns = self.frame_columns(frame)
        (q,) = check_inputs(self.model, reference, q=q)
        nv = self.model.nv
        fn = lambda qc: second_order.kinematic_hessian(self.model, qc, columns.node, reference, columns)  # noqa: E731
        return self._run(fn, [q], (6, nv, nv), "kinematic_hessian")
