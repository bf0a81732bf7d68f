"""Second-order kinematics over torch tensors, differentiable: the numpy reference's math in torch ops.

The same derivation as ``finite_screw/evaluators/numpy/second_order.py``
(docs/second_order.md): along the frame's path, the chain of homogeneous
finite screws (Eq. 13), the columns ``c_p`` from the derivative law (Eq.
22-25), the node velocities ``V_p``, and the screw cross products (Eq. 14):
``J-dot`` columns ``V_p x c_p``, the acceleration ``sum c_p a_p + (V_p x c_p)
v_p``, the Hessian ``c_k x c_p`` for ``k`` at or above ``p``; then Pinocchio's
three references.

Torch ops only, vectorised over the batch (any leading shape), so autograd
runs through every result to any order, on any device. The path's constants
(which nodes, which columns) come from ``evaluators.frame_columns.FrameColumns``; this
module builds its own tensors from them once per (frame, dtype, device).

:class:`~finite_screw.torch_backend.TorchRobot` calls these through its
``frame_velocity``, ``jacobian_time_variation``, ``frame_acceleration`` and
``kinematic_hessian`` methods, which check input (``check``, below).
"""

from __future__ import annotations

import math
import weakref

import numpy as np
import torch

from ...errors import InvalidInputError
from ...model import BASIS, FIXED, ONE_DOF, WIDTHS, Model, check_reference
from ...screw import FiniteScrew
from ..frame_columns import FrameColumns
from .algebra import adjoint, adjoint_inverse, bracket, cross, normalize, pose, product, shift_to
from .first_order import as_tensor
from .joints import MOTIONS, ONE_DOF_SCREWS

__all__ = [
    "check",
    "check_finite",
    "frame_acceleration",
    "jacobian_time_variation",
    "kinematic_hessian",
    "frame_columns",
    "TorchFrameColumns",
]


class TorchFrameColumns:
    """One frame's :class:`~finite_screw.evaluators.frame_columns.FrameColumns`
    and the path's constants, as tensors of one dtype and device."""

    def __init__(self, model: Model, columns: FrameColumns, dtype, device):
        kw = dict(dtype=dtype, device=device)
        self.columns = columns
        n = columns.nodes
        self.xi = torch.tensor(np.asarray(model.xi[n]), **kw)
        self.Kh = torch.tensor(np.array([FiniteScrew.from_matrix(model.K[i]).homogeneous for i in n]), **kw)
        self.Kinv = torch.tensor(np.array([FiniteScrew.from_matrix(model.K[i]).inverse().homogeneous for i in n]),
                                 **kw)
        self.basis = {int(k): torch.tensor(np.asarray(b), **kw) for k, b in BASIS.items()}
        self.M = torch.tensor(np.asarray(model.M[columns.node]), **kw)
        self.proj = torch.tensor(columns.proj, **kw)
        self.before = torch.tensor(columns.before.astype(float), **kw)
        self.col_v = torch.tensor(columns.col_v, dtype=torch.long, device=device)
        self.last = torch.tensor(columns.last, dtype=torch.long, device=device)


_COLUMNS: "weakref.WeakKeyDictionary[Model, dict]" = weakref.WeakKeyDictionary()


def frame_columns(model: Model, frame, dtype, device) -> TorchFrameColumns:
    """The constants of ``frame``'s path for this dtype and device (cached per model)."""
    node = int(model.frame_node[model.frame_index(frame)])
    plans = _COLUMNS.setdefault(model, {})
    key = (node, dtype, str(device))
    tp = plans.get(key)
    if tp is None:
        tp = plans[key] = TorchFrameColumns(model, FrameColumns(model, node), dtype, torch.device(device))
    return tp


def _joint_h(model: Model, q: torch.Tensor, i: int, l: int, tp: "TorchFrameColumns") -> torch.Tensor | None:
    """Node ``i``'s joint screw at ``q`` (``l``: its position on the path); None for the identity."""
    code, k = model.kind[i], model.q_index[i]
    if code == FIXED or k < 0:
        return None
    if code in ONE_DOF:
        return ONE_DOF_SCREWS[code]((model.mult[i] * q[..., k] + model.offset[i])[..., None], tp.xi[l])
    G = MOTIONS[code](q[..., k:k + WIDTHS[code][0]])
    return normalize(product(product(tp.Kinv[l], G), tp.Kh[l]))


def _columns(model: Model, q: torch.Tensor, tp: TorchFrameColumns):
    """The path's columns ``C (..., P, 6)`` (world twists, mimic multiplier folded in) and
    the frame pose ``(R (..., 3, 3), p (..., 3))``."""
    path = tp.columns
    batch = q.shape[:-1]
    identity = torch.zeros(batch + (8,), dtype=q.dtype, device=q.device)
    identity[..., 0] = 1.0
    H = []
    for l, i in enumerate(path.nodes):
        hj = _joint_h(model, q, int(i), l, tp)
        if l == 0:
            H.append(identity if hj is None else hj)
        else:
            H.append(H[-1] if hj is None else normalize(product(hj, H[-1])))
    cols = []
    for pos, b in zip(path.col_node, path.col_basis):
        i = path.nodes[pos]
        if b < 0:
            xi = tp.xi[pos]
            if pos == 0:
                col = xi.expand(batch + (6,))
            else:
                R, p = pose(H[pos - 1])
                col = adjoint(R, p, xi.expand(batch + (1, 6)))[..., 0, :]
            cols.append(model.mult[i] * col)
        else:
            R, p = pose(normalize(product(tp.Kh[pos], H[pos])))
            cols.append(adjoint(R, p, tp.basis[int(model.kind[i])][b].expand(batch + (1, 6)))[..., 0, :])
    C = torch.stack(cols, dim=-2) if cols else torch.zeros(batch + (0, 6), dtype=q.dtype, device=q.device)
    R, p = pose(H[-1])
    M = tp.M
    return C, R @ M[:3, :3], (R @ M[:3, 3:4])[..., 0] + p


def _velocities(tp: TorchFrameColumns, C, v):
    u = C * v[..., tp.col_v, None]
    cum = torch.cumsum(u, dim=-2)
    V_f = cum[..., -1, :] if len(tp.columns.col_v) else torch.zeros(v.shape[:-1] + (6,), dtype=v.dtype,
                                                                   device=v.device)
    return cum[..., tp.last, :], V_f


def _sum_columns(tp: TorchFrameColumns, X):
    return tp.proj.T @ X


def _rows_vw(cols):
    return torch.cat([cols[..., 3:], cols[..., :3]], dim=-1).transpose(-1, -2)


def jacobian_time_variation(model: Model, q, v, frame, reference: str, tp: TorchFrameColumns) -> torch.Tensor:
    """``d/dt J(q(t))`` at velocity ``v``, ``(..., 6, nv)`` rows (v; w) (second_order.jacobian_time_variation)."""
    C, R, p = _columns(model, q, tp)
    V_p, V_f = _velocities(tp, C, v)
    J_s = _sum_columns(tp, C)
    Jd_s = _sum_columns(tp, bracket(V_p, C))
    if reference == "local":
        out = adjoint_inverse(R[..., None, :, :], p[..., None, :], Jd_s - bracket(V_f[..., None, :], J_s))
    elif reference == "local_world_aligned":
        p_dot = V_f[..., 3:] + cross(V_f[..., :3], p)
        out = shift_to(Jd_s, p[..., None, :])
        out = torch.cat([out[..., :3], out[..., 3:] + cross(J_s[..., :3], p_dot[..., None, :])], dim=-1)
    else:
        out = Jd_s
    return _rows_vw(out)


def frame_acceleration(model: Model, q, v, a, frame, reference: str, classical: bool,
                       tp: TorchFrameColumns) -> torch.Tensor:
    """The frame's acceleration ``(..., 6)`` (second_order.frame_acceleration)."""
    C, R, p = _columns(model, q, tp)
    V_p, V_f = _velocities(tp, C, v)
    A = (C * a[..., tp.col_v, None] + bracket(V_p, C) * v[..., tp.col_v, None]).sum(-2)
    V = V_f
    if reference == "local":
        V, A = adjoint_inverse(R, p, V), adjoint_inverse(R, p, A)
    elif reference == "local_world_aligned":
        V, A = shift_to(V, p), shift_to(A, p)
    lin = A[..., 3:] + cross(V[..., :3], V[..., 3:]) if classical else A[..., 3:]
    return torch.cat([lin, A[..., :3]], dim=-1)


def kinematic_hessian(model: Model, q, frame, reference: str, tp: TorchFrameColumns) -> torch.Tensor:
    """``H[..., i, j, k] = d J[..., i, j] / d q_k``, ``(..., 6, nv, nv)`` (second_order.kinematic_hessian)."""
    C, R, p = _columns(model, q, tp)
    X = bracket(C[..., None, :, :], C[..., :, None, :])  # X[..., p, k] = c_k x c_p
    mask = tp.before if reference != "local" else tp.before - 1.0
    X = X * mask[..., None]
    P = tp.proj
    H = torch.einsum("pj,...pki,kl->...jli", P, X, P)
    if reference == "local":
        H = adjoint_inverse(R[..., None, None, :, :], p[..., None, None, :], H)
    elif reference == "local_world_aligned":
        J_s = _sum_columns(tp, C)
        J_lin = J_s[..., 3:] + cross(J_s[..., :3], p[..., None, :])
        H = shift_to(H, p[..., None, None, :])
        H = torch.cat([H[..., :3], H[..., 3:] + cross(J_s[..., :, None, :3], J_lin[..., None, :, :])], dim=-1)
    return torch.movedim(torch.cat([H[..., 3:], H[..., :3]], dim=-1), -1, -3)


def check_finite(x: torch.Tensor, name: str) -> None:
    """InvalidInputError naming ``name`` and the first NaN or inf entry of ``x``.
    One reduction instead of an elementwise test: a NaN or inf anywhere makes
    the sum non-finite (a finite sum that overflows is let through)."""
    x = x.detach()
    if x.numel() and not math.isfinite(float(x.sum())):
        bad = torch.nonzero(~torch.isfinite(x))
        if len(bad):
            raise InvalidInputError(f"{name}: {len(bad)} non-finite entries (NaN or inf), first at index "
                                    f"{tuple(bad[0].tolist())}")


def check(tr, reference, **arrays) -> list[torch.Tensor]:
    """``q`` through ``tr.check_q``; ``v``, ``a`` as tensors of ``tr``'s dtype and device
    with ``nv`` entries and finite values; all broadcast to one batch shape.
    InvalidInputError naming the argument."""
    check_reference(reference)
    out = {}
    for name, x in arrays.items():
        if name == "q":
            out[name] = tr.check_q(x)
            continue
        x = as_tensor(x, name, tr.nv).to(dtype=tr.dtype, device=tr.device)
        check_finite(x, name)
        out[name] = x
    try:
        batch = torch.broadcast_shapes(*(x.shape[:-1] for x in out.values()))
    except RuntimeError:
        shapes = ", ".join(f"{n} {tuple(x.shape)}" for n, x in out.items())
        raise InvalidInputError(f"{', '.join(out)}: batch shapes do not broadcast ({shapes})") from None
    return [x.expand(batch + x.shape[-1:]) for x in out.values()]
