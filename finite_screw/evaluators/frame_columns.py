"""What every backend's second order shares, fixed by the model (numpy only).

A frame's *path* is its ancestors, root first (``model.ancestors``). Its
:class:`FrameColumns` are the velocity columns along that path: one per
1-DoF joint (its mimic multiplier folded in) and one per velocity of a
multi-DoF joint, each tied to its node and its velocity index
(docs/second_order.md). The numpy, numba and torch second orders all read
them; each packs them its own way (``PackedFrameColumns``,
``TorchFrameColumns``).

Also here: the second order's input checks (:func:`check_inputs`) and the
zero-quaternion check of a whole batch (:func:`check_quaternions`), which the
compiled kernels cannot raise themselves.
"""

from __future__ import annotations

import numpy as np

from ..vectors import as_float_array
from ..errors import InvalidInputError
from ..model import BALL, BASIS, FLOATING, ONE_DOF, Model, check_reference

__all__ = ["FrameColumns", "check_inputs", "check_quaternions", "quaternion_slots"]


class FrameColumns:
    """The velocity columns of one frame's path, fixed by the model (no q).

    ``node``: the frame's node; ``nodes``: its path, root first; per column
    ``p``: ``col_node[p]`` (its node's position on the path), ``col_v[p]``
    (its velocity index), ``col_basis[p]`` (-1 for a 1-DoF joint, else the
    row of ``model.BASIS``), ``last[p]`` (the last column of its node: its
    node velocity sums every column up to it); ``proj (P, nv)`` sums columns
    into velocities (a mimic leader's collects its followers'), and
    ``before[p, k]``: column k's node is at or above column p's."""

    def __init__(self, model: Model, node: int):
        nodes = np.flatnonzero(model.ancestors[node])  # root first: topological order
        col_node, col_v, col_basis = [], [], []
        for pos, i in enumerate(nodes):
            if model.v_index[i] < 0:
                continue
            if model.kind[i] in ONE_DOF:
                col_node.append(pos), col_v.append(model.v_index[i]), col_basis.append(-1)
            else:
                for b in range(len(BASIS[model.kind[i]])):
                    col_node.append(pos), col_v.append(model.v_index[i] + b), col_basis.append(b)
        self.node = node
        self.nodes = nodes
        self.col_node = np.array(col_node, dtype=int)
        self.col_v = np.array(col_v, dtype=int)
        self.col_basis = col_basis
        P = len(col_v)
        self.last = np.array([max(np.flatnonzero(self.col_node == n)) for n in self.col_node], dtype=int)
        self.proj = np.zeros((P, model.nv))
        self.proj[np.arange(P), self.col_v] = 1.0
        self.before = self.col_node[None, :] <= self.col_node[:, None]


def check_inputs(model: Model, reference: str, **arrays) -> list[np.ndarray]:
    """Each array as float64 with its trailing width (q: nq, v and a: nv), finite,
    broadcast to one batch shape; InvalidInputError naming the argument."""
    check_reference(reference)
    widths = {"q": model.nq, "v": model.nv, "a": model.nv}
    out = {name: as_float_array(x, name, (widths[name],)) for name, x in arrays.items()}
    try:
        batch = np.broadcast_shapes(*(x.shape[:-1] for x in out.values()))
    except ValueError:
        shapes = ", ".join(f"{n} {x.shape}" for n, x in out.items())
        raise InvalidInputError(f"{', '.join(out)}: batch shapes do not broadcast ({shapes})") from None
    return [np.broadcast_to(x, batch + x.shape[-1:]) for x in out.values()]


def quaternion_slots(model: Model) -> list[tuple[int, str]]:
    """``(start in q, kind name)`` of every quaternion of the model (floating and ball joints)."""
    return [(int(model.q_index[i]) + (3 if model.kind[i] == FLOATING else 0),
             "floating" if model.kind[i] == FLOATING else "ball")
            for i in range(model.n_nodes) if model.kind[i] in (FLOATING, BALL) and model.q_index[i] >= 0]


def check_quaternions(model: Model, Q: np.ndarray) -> None:
    """InvalidInputError if any quaternion of ``Q (..., nq)`` has a norm below
    1e-12 (the numpy path's ``homogeneous.unit_quaternion``), on any joint of
    the model, on the frame's path or not."""
    for start, kind in quaternion_slots(model):
        quat = Q[..., start:start + 4]
        if np.any(np.sqrt(np.sum(quat * quat, axis=-1)) < 1e-12):
            raise InvalidInputError(f"q: a {kind} joint's quaternion (qx qy qz qw) is zero")
