"""Second-order kinematics over torch tensors, differentiable: the numpy reference's math in torch ops.

The same derivation as ``finite_screw/evaluators/second_order.py``
(docs/second_order.md): along the frame's path, the chain of homogeneous
finite screws (Eq. 13), the columns ``c_p`` from the derivative law (Eq.
22-25), the node velocities ``V_p``, and the screw cross products (Eq. 14):
``J-dot`` columns ``V_p x c_p``, the acceleration ``sum c_p a_p + (V_p x c_p)
v_p``, the Hessian ``c_k x c_p`` for ``k`` at or above ``p``; then Pinocchio's
three references.

Torch ops only, vectorised over the batch (any leading shape), so autograd
runs through every result to any order, on any device. The path's constants
(which nodes, which columns) come from the numpy module's ``_Path``; this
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

from ..errors import InvalidInputError
from ..model import BASIS, BALL, FIXED, FLOATING, ONE_DOF, REVOLUTE, Model, check_reference
from ..screw import FiniteScrew
from .second_order import _Path

__all__ = [
    "bracket",
    "check",
    "frame_acceleration",
    "jacobian_time_variation",
    "kinematic_hessian",
    "plan",
]


def _cross(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    x, y = torch.broadcast_tensors(x, y)
    return torch.stack([x[..., 1] * y[..., 2] - x[..., 2] * y[..., 1],
                        x[..., 2] * y[..., 0] - x[..., 0] * y[..., 2],
                        x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]], dim=-1)


def bracket(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """The screw cross product (Eq. 14) of twists ``(w; v)``: ``(wx × wy; wx × vy + vx × wy)``."""
    wx, vx, wy, vy = x[..., :3], x[..., 3:], y[..., :3], y[..., 3:]
    return torch.cat([_cross(wx, wy), _cross(wx, vy) + _cross(vx, wy)], dim=-1)


def _dot(x, y):
    return (x * y).sum(-1, keepdim=True)


def _product(h1: torch.Tensor, h2: torch.Tensor) -> torch.Tensor:
    """Homogeneous triangle product, ``h1`` applied first (as screw._product)."""
    w1, a1, c1, b1 = h1[..., :1], h1[..., 1:4], h1[..., 4:5], h1[..., 5:8]
    w2, a2, c2, b2 = h2[..., :1], h2[..., 1:4], h2[..., 4:5], h2[..., 5:8]
    w = w1 * w2 - _dot(a1, a2) / 4
    a = w2 * a1 + w1 * a2 - 0.5 * _cross(a1, a2)
    c = w2 * c1 + w1 * c2 - (_dot(a1, b2) + _dot(a2, b1)) / 4
    b = w2 * b1 + w1 * b2 - 0.5 * (_cross(a1, b2) + _cross(b1, a2)) + c2 * a1 + c1 * a2
    batch = torch.broadcast_shapes(w.shape[:-1], a.shape[:-1], c.shape[:-1], b.shape[:-1])
    return torch.cat([x.expand(batch + x.shape[-1:]) for x in (w, a, c, b)], dim=-1)


def _normalize(h: torch.Tensor) -> torch.Tensor:
    """``w^2 + |a|^2/4 = 1`` and ``w c + a.b/4 = 0`` (as screw._normalize)."""
    w, a, c, b = h[..., :1], h[..., 1:4], h[..., 4:5], h[..., 5:8]
    n = torch.sqrt(w * w + _dot(a, a) / 4)
    w, a, c, b = w / n, a / n, c / n, b / n
    k = w * c + _dot(a, b) / 4
    return torch.cat([w, a, c - k * w, b - k * a], dim=-1)


def _pose(h: torch.Tensor):
    """``H -> (R (..., 3, 3), p (..., 3))`` (as FiniteScrew.as_matrix)."""
    w, a, c, b = h[..., :1], h[..., 1:4], h[..., 4:5], h[..., 5:8]
    n2 = w * w + _dot(a, a) / 4
    aa = _dot(a, a)
    eye = torch.eye(3, dtype=h.dtype, device=h.device)
    z = torch.zeros_like(a[..., 0])
    A = torch.stack([torch.stack([z, -a[..., 2], a[..., 1]], -1),
                     torch.stack([a[..., 2], z, -a[..., 0]], -1),
                     torch.stack([-a[..., 1], a[..., 0], z], -1)], -2)
    # [a]^2 = a a^T - |a|^2 I
    AA = a[..., :, None] * a[..., None, :] - aa[..., None] * eye
    R = eye + (w[..., None] * A + 0.5 * AA) / n2[..., None]
    p = (w * b - c * a + 0.5 * _cross(a, b)) / n2
    return R, p


def _adjoint(R, p, tw):
    """``Ad (w; v) = (R w; R v + p × R w)`` of twists ``tw (..., K, 6)``, ``R (..., 3, 3)``."""
    Rw = (R[..., None, :, :] @ tw[..., :3, None])[..., 0]
    Rv = (R[..., None, :, :] @ tw[..., 3:, None])[..., 0]
    return torch.cat([Rw, Rv + _cross(p[..., None, :], Rw)], dim=-1)


def _adjoint_inverse(R, p, tw):
    """``Ad_{T^-1}`` of twists ``tw (..., 6)`` with ``R (..., 3, 3)``, ``p (..., 3)`` broadcast to them."""
    w, v = tw[..., :3], tw[..., 3:]
    Rt = R.transpose(-1, -2)
    return torch.cat([(Rt @ w[..., None])[..., 0], (Rt @ (v - _cross(p, w))[..., None])[..., 0]], dim=-1)


def _shift_to(tw, p):
    """``(w; v + w × p)``: twists taken at the point ``p`` (broadcast)."""
    w = tw[..., :3]
    return torch.cat([w, tw[..., 3:] + _cross(w, p)], dim=-1)


def _rigid_h(p, quat):
    """Homogeneous screw of ``(p, unit quaternion xyzw)`` (as numpy._rigid_h)."""
    qv, q0 = quat[..., :3], quat[..., 3:4]
    return torch.cat([q0, 2 * qv, -0.5 * _dot(p, qv), q0 * p + _cross(p, qv)], dim=-1)


class _TorchPath:
    """One path's constants as tensors of one dtype and device."""

    def __init__(self, model: Model, path: _Path, dtype, device):
        kw = dict(dtype=dtype, device=device)
        self.path = path
        n = path.nodes
        self.xi = torch.tensor(np.asarray(model.xi[n]), **kw)
        self.Kh = torch.tensor(np.array([FiniteScrew.from_matrix(model.K[i]).homogeneous for i in n]), **kw)
        self.Kinv = torch.tensor(np.array([FiniteScrew.from_matrix(model.K[i]).inverse().homogeneous for i in n]),
                                 **kw)
        self.basis = {int(k): torch.tensor(np.asarray(b), **kw) for k, b in BASIS.items()}
        self.M = torch.tensor(np.asarray(model.M[path.node]), **kw)
        self.proj = torch.tensor(path.proj, **kw)
        self.before = torch.tensor(path.before.astype(float), **kw)
        self.col_v = torch.tensor(path.col_v, dtype=torch.long, device=device)
        self.last = torch.tensor(path.last, dtype=torch.long, device=device)


_PLANS: "weakref.WeakKeyDictionary[Model, dict]" = weakref.WeakKeyDictionary()


def plan(model: Model, frame, dtype, device) -> _TorchPath:
    """The constants of ``frame``'s path for this dtype and device (cached per model)."""
    node = int(model.frame_node[model.frame_index(frame)])
    plans = _PLANS.setdefault(model, {})
    key = (node, dtype, str(device))
    tp = plans.get(key)
    if tp is None:
        tp = plans[key] = _TorchPath(model, _Path(model, node), dtype, torch.device(device))
    return tp


def _joint_h(model: Model, q: torch.Tensor, i: int, l: int, tp: _TorchPath) -> torch.Tensor | None:
    """Node ``i``'s joint screw at ``q`` (``l``: its position on the path); None for the identity."""
    code, k = model.kind[i], model.q_index[i]
    if code == FIXED or k < 0:
        return None
    batch = q.shape[:-1]
    if code in ONE_DOF:
        x = (model.mult[i] * q[..., k] + model.offset[i])[..., None]
        xi = tp.xi[l]
        zero = torch.zeros(batch + (1,), dtype=q.dtype, device=q.device)
        if code == REVOLUTE:
            s2 = 2 * torch.sin(x / 2)
            return torch.cat([torch.cos(x / 2), s2 * xi[:3], zero, s2 * xi[3:]], dim=-1)
        return torch.cat([torch.ones_like(zero), zero.expand(batch + (3,)), zero, x * xi[3:]], dim=-1)
    if code == FLOATING:
        x = q[..., k:k + 7]
        quat = x[..., 3:7]
        G = _rigid_h(x[..., :3], quat / torch.sqrt((quat * quat).sum(-1, keepdim=True)))
    elif code == BALL:
        quat = q[..., k:k + 4]
        G = _rigid_h(torch.zeros_like(quat[..., :3]), quat / torch.sqrt((quat * quat).sum(-1, keepdim=True)))
    else:  # PLANAR [x y theta]
        x = q[..., k:k + 3]
        th = x[..., 2:3]
        z = torch.zeros_like(th)
        G = _rigid_h(torch.cat([x[..., :2], z], -1), torch.cat([z, z, torch.sin(th / 2), torch.cos(th / 2)], -1))
    return _normalize(_product(_product(tp.Kinv[l], G), tp.Kh[l]))


def _columns(model: Model, q: torch.Tensor, tp: _TorchPath):
    """The path's columns ``C (..., P, 6)`` (world twists, mimic multiplier folded in) and
    the frame pose ``(R (..., 3, 3), p (..., 3))``."""
    path = tp.path
    batch = q.shape[:-1]
    identity = torch.zeros(batch + (8,), dtype=q.dtype, device=q.device)
    identity[..., 0] = 1.0
    H = []
    for l, i in enumerate(path.nodes):
        hj = _joint_h(model, q, int(i), l, tp)
        if l == 0:
            H.append(identity if hj is None else hj)
        else:
            H.append(H[-1] if hj is None else _normalize(_product(hj, H[-1])))
    cols = []
    for pos, b in zip(path.col_node, path.col_basis):
        i = path.nodes[pos]
        if b < 0:
            xi = tp.xi[pos]
            if pos == 0:
                col = xi.expand(batch + (6,))
            else:
                R, p = _pose(H[pos - 1])
                col = _adjoint(R, p, xi.expand(batch + (1, 6)))[..., 0, :]
            cols.append(model.mult[i] * col)
        else:
            R, p = _pose(_normalize(_product(tp.Kh[pos], H[pos])))
            cols.append(_adjoint(R, p, tp.basis[int(model.kind[i])][b].expand(batch + (1, 6)))[..., 0, :])
    C = torch.stack(cols, dim=-2) if cols else torch.zeros(batch + (0, 6), dtype=q.dtype, device=q.device)
    R, p = _pose(H[-1])
    M = tp.M
    return C, R @ M[:3, :3], (R @ M[:3, 3:4])[..., 0] + p


def _velocities(tp: _TorchPath, C, v):
    u = C * v[..., tp.col_v, None]
    cum = torch.cumsum(u, dim=-2)
    V_f = cum[..., -1, :] if len(tp.path.col_v) else torch.zeros(v.shape[:-1] + (6,), dtype=v.dtype,
                                                                   device=v.device)
    return cum[..., tp.last, :], V_f


def _sum_columns(tp: _TorchPath, X):
    return tp.proj.T @ X


def _rows_vw(cols):
    return torch.cat([cols[..., 3:], cols[..., :3]], dim=-1).transpose(-1, -2)


def jacobian_time_variation(model: Model, q, v, frame, reference: str, tp: _TorchPath) -> torch.Tensor:
    """``d/dt J(q(t))`` at velocity ``v``, ``(..., 6, nv)`` rows (v; w) (second_order.jacobian_time_variation)."""
    C, R, p = _columns(model, q, tp)
    V_p, V_f = _velocities(tp, C, v)
    J_s = _sum_columns(tp, C)
    Jd_s = _sum_columns(tp, bracket(V_p, C))
    if reference == "local":
        out = _adjoint_inverse(R[..., None, :, :], p[..., None, :], Jd_s - bracket(V_f[..., None, :], J_s))
    elif reference == "local_world_aligned":
        p_dot = V_f[..., 3:] + _cross(V_f[..., :3], p)
        out = _shift_to(Jd_s, p[..., None, :])
        out = torch.cat([out[..., :3], out[..., 3:] + _cross(J_s[..., :3], p_dot[..., None, :])], dim=-1)
    else:
        out = Jd_s
    return _rows_vw(out)


def frame_acceleration(model: Model, q, v, a, frame, reference: str, classical: bool,
                       tp: _TorchPath) -> torch.Tensor:
    """The frame's acceleration ``(..., 6)`` (second_order.frame_acceleration)."""
    C, R, p = _columns(model, q, tp)
    V_p, V_f = _velocities(tp, C, v)
    A = (C * a[..., tp.col_v, None] + bracket(V_p, C) * v[..., tp.col_v, None]).sum(-2)
    V = V_f
    if reference == "local":
        V, A = _adjoint_inverse(R, p, V), _adjoint_inverse(R, p, A)
    elif reference == "local_world_aligned":
        V, A = _shift_to(V, p), _shift_to(A, p)
    lin = A[..., 3:] + _cross(V[..., :3], V[..., 3:]) if classical else A[..., 3:]
    return torch.cat([lin, A[..., :3]], dim=-1)


def kinematic_hessian(model: Model, q, frame, reference: str, tp: _TorchPath) -> torch.Tensor:
    """``H[..., i, j, k] = d J[..., i, j] / d q_k``, ``(..., 6, nv, nv)`` (second_order.kinematic_hessian)."""
    C, R, p = _columns(model, q, tp)
    X = bracket(C[..., None, :, :], C[..., :, None, :])  # X[..., p, k] = c_k x c_p
    mask = tp.before if reference != "local" else tp.before - 1.0
    X = X * mask[..., None]
    P = tp.proj
    H = torch.einsum("pj,...pki,kl->...jli", P, X, P)
    if reference == "local":
        H = _adjoint_inverse(R[..., None, None, :, :], p[..., None, None, :], H)
    elif reference == "local_world_aligned":
        J_s = _sum_columns(tp, C)
        J_lin = J_s[..., 3:] + _cross(J_s[..., :3], p[..., None, :])
        H = _shift_to(H, p[..., None, None, :])
        H = torch.cat([H[..., :3], H[..., 3:] + _cross(J_s[..., :, None, :3], J_lin[..., None, :, :])], dim=-1)
    return torch.movedim(torch.cat([H[..., 3:], H[..., :3]], dim=-1), -1, -3)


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
        if not torch.is_tensor(x):
            try:
                x = torch.as_tensor(np.asarray(x, dtype=np.float64))
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(f"{name}: cannot convert to a float array ({exc})") from None
        if x.ndim < 1 or x.shape[-1] != tr.nv:
            raise InvalidInputError(f"{name}: expected shape (..., {tr.nv}), got {tuple(x.shape)}")
        x = x.to(dtype=tr.dtype, device=tr.device)
        if x.numel() and not math.isfinite(float(x.detach().sum())):
            bad = torch.nonzero(~torch.isfinite(x.detach()))
            if len(bad):
                raise InvalidInputError(f"{name}: {len(bad)} non-finite entries (NaN or inf), first at index "
                                        f"{tuple(bad[0].tolist())}")
        out[name] = x
    try:
        batch = torch.broadcast_shapes(*(x.shape[:-1] for x in out.values()))
    except RuntimeError:
        shapes = ", ".join(f"{n} {tuple(x.shape)}" for n, x in out.items())
        raise InvalidInputError(f"{', '.join(out)}: batch shapes do not broadcast ({shapes})") from None
    return [x.expand(batch + x.shape[-1:]) for x in out.values()]
