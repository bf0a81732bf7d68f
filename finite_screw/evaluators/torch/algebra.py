"""The torch backend's one algebra module, shared by its first and second
order: the homogeneous triangle product (Eq. 13), normalisation, the
rigid-motion screw, the pose, the adjoint and the screw cross product
(Eq. 14), on tensors, differentiable, and traceable by ``torch.compile``.

``dim`` is the axis that holds the components: the first order keeps
tensors component-major (``(..., 8, batch)``, ``dim=-2``, every elementwise
operation runs over the contiguous batch), the second order component-last
(``(..., 8)``, ``dim=-1``). The numpy reference is
:mod:`finite_screw.homogeneous` and :mod:`finite_screw.algebra`;
tests/test_backend_parity.py holds these to it.
"""

from __future__ import annotations

import torch

__all__ = ["adjoint", "adjoint_inverse", "bracket", "cross", "dot", "normalize", "pose", "product", "rigid_h",
           "shift_to", "unit_quaternion"]


def cross(x: torch.Tensor, y: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """3-vectors on axis ``dim`` (broadcast): ``x × y``."""
    x, y = torch.broadcast_tensors(x, y)
    x0, x1, x2 = x.select(dim, 0), x.select(dim, 1), x.select(dim, 2)
    y0, y1, y2 = y.select(dim, 0), y.select(dim, 1), y.select(dim, 2)
    return torch.stack([x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0], dim)


def dot(x: torch.Tensor, y: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """``x . y`` over axis ``dim``, kept (size 1)."""
    return (x * y).sum(dim, keepdim=True)


def _parts(h: torch.Tensor, dim: int):
    return h.narrow(dim, 0, 1), h.narrow(dim, 1, 3), h.narrow(dim, 4, 1), h.narrow(dim, 5, 3)


def product(h1: torch.Tensor, h2: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """The homogeneous triangle product ``h1 △ h2``, ``h1`` applied first
    (``finite_screw.homogeneous.product``); batch axes broadcast."""
    w1, a1, c1, b1 = _parts(h1, dim)
    w2, a2, c2, b2 = _parts(h2, dim)
    w = w1 * w2 - dot(a1, a2, dim) / 4
    a = w2 * a1 + w1 * a2 - 0.5 * cross(a1, a2, dim)
    c = w2 * c1 + w1 * c2 - (dot(a1, b2, dim) + dot(a2, b1, dim)) / 4
    b = w2 * b1 + w1 * b2 - 0.5 * (cross(a1, b2, dim) + cross(b1, a2, dim)) + c2 * a1 + c1 * a2
    return torch.cat(_same_batch(w, a, c, b, dim), dim)


def _same_batch(w, a, c, b, dim):
    """The four parts broadcast on every axis but ``dim``."""
    shapes = [list(x.shape) for x in (w, a, c, b)]
    for s in shapes:
        s[dim] = 1
    batch = torch.broadcast_shapes(*[tuple(s) for s in shapes])
    out = []
    for x in (w, a, c, b):
        target = list(batch)
        target[dim] = x.shape[dim]
        out.append(x.expand(target))
    return out


def normalize(h: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """Scale to ``|H| = 1``, then project onto ``w c + a.b/4 = 0``
    (``finite_screw.homogeneous.normalize``). Differentiable: ``|H|`` of a displacement is never 0."""
    w, a, _, _ = _parts(h, dim)
    h = h / torch.sqrt(w * w + dot(a, a, dim) / 4)
    w, a, c, b = _parts(h, dim)
    k = w * c + dot(a, b, dim) / 4
    return torch.cat([w, a, c - k * w, b - k * a], dim)


def rigid_h(p: torch.Tensor, quat: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """Homogeneous screw of ``(p, unit quaternion xyzw)``: ``(q0, 2 qv, -p.qv / 2,
    q0 p + p x qv)`` (``finite_screw.homogeneous.rigid_h``)."""
    qv, q0 = quat.narrow(dim, 0, 3), quat.narrow(dim, 3, 1)
    return torch.cat([q0, 2 * qv, -0.5 * dot(p, qv, dim), q0 * p + cross(p, qv, dim)], dim)


def unit_quaternion(quat: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """``quat`` scaled to unit norm. A zero one is refused by the caller's
    input check (``TorchRobot``), which reading values while tracing would break."""
    return quat / torch.sqrt((quat * quat).sum(dim, keepdim=True))


# ---------------------------------------------------------------------- component-last only (second order)


def bracket(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """The screw cross product (Eq. 14) of twists ``(w; v)``: ``(wx × wy; wx × vy + vx × wy)``
    (``finite_screw.algebra.cross``)."""
    wx, vx, wy, vy = x[..., :3], x[..., 3:], y[..., :3], y[..., 3:]
    return torch.cat([cross(wx, wy), cross(wx, vy) + cross(vx, wy)], dim=-1)


def pose(h: torch.Tensor):
    """``H -> (R (..., 3, 3), p (..., 3))`` (``FiniteScrew.as_matrix``)."""
    w, a, c, b = h[..., :1], h[..., 1:4], h[..., 4:5], h[..., 5:8]
    n2 = w * w + dot(a, a) / 4
    aa = dot(a, a)
    eye = torch.eye(3, dtype=h.dtype, device=h.device)
    z = torch.zeros_like(a[..., 0])
    A = torch.stack([torch.stack([z, -a[..., 2], a[..., 1]], -1),
                     torch.stack([a[..., 2], z, -a[..., 0]], -1),
                     torch.stack([-a[..., 1], a[..., 0], z], -1)], -2)
    # [a]^2 = a a^T - |a|^2 I
    AA = a[..., :, None] * a[..., None, :] - aa[..., None] * eye
    R = eye + (w[..., None] * A + 0.5 * AA) / n2[..., None]
    p = (w * b - c * a + 0.5 * cross(a, b)) / n2
    return R, p


def adjoint(R, p, tw):
    """``Ad (w; v) = (R w; R v + p × R w)`` of twists ``tw (..., K, 6)``, ``R (..., 3, 3)``."""
    Rw = (R[..., None, :, :] @ tw[..., :3, None])[..., 0]
    Rv = (R[..., None, :, :] @ tw[..., 3:, None])[..., 0]
    return torch.cat([Rw, Rv + cross(p[..., None, :], Rw)], dim=-1)


def adjoint_inverse(R, p, tw):
    """``Ad_{T^-1}`` of twists ``tw (..., 6)`` with ``R (..., 3, 3)``, ``p (..., 3)`` broadcast to them."""
    w, v = tw[..., :3], tw[..., 3:]
    Rt = R.transpose(-1, -2)
    return torch.cat([(Rt @ w[..., None])[..., 0], (Rt @ (v - cross(p, w))[..., None])[..., 0]], dim=-1)


def shift_to(tw, p):
    """``(w; v + w × p)``: twists taken at the point ``p`` (broadcast)."""
    w = tw[..., :3]
    return torch.cat([w, tw[..., 3:] + cross(w, p)], dim=-1)
