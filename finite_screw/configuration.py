"""Joint charts: a velocity-coordinate step ``dv (nv)`` mapped to ``q (nq)``.

``integrate(robot_or_model, q, dv)`` is ``q (+) dv``, the configuration that
the constant velocity ``dv`` reaches in unit time, joint by joint (the
conventions of docs/conventions.md, Pinocchio's ``integrate``):

- 1-DoF kinds (revolute, continuous, prismatic, screw: ``nq = nv = 1`` in
  ``finite_screw.model.KINDS``): ``q + dv``;
- ball ``[qx qy qz qw]``, ``dv = w`` (angular velocity, the joint's own axes):
  ``quat <- quat * exp(w / 2)``, the product on the right (a rotation of the
  moving frame);
- floating ``[x y z qx qy qz qw]``, ``dv = (v, w)`` (linear then angular, the
  joint's own axes): the SE(3) exponential in the joint frame, ``T <- T
  exp6(v, w)``: ``p <- p + R V(w) v`` with ``V(w) = I + (1 - cos t)/t^2 [w] +
  (t - sin t)/t^3 [w]^2`` (``t = |w|``), ``quat <- quat * exp(w / 2)``;
- planar ``[x y theta]``, ``dv = (vx, vy, wz)`` (the joint's own axes): the
  SE(2) exponential, ``(x, y) <- (x, y) + R(theta) V2(wz) (vx, vy)``,
  ``theta <- theta + wz``.

Quaternions come back normalised. Because every chart's differential at
``dv = 0`` is the identity on the joint's velocity coordinates, a Jacobian
column ``J[:, k]`` is ``d/dt FK(q (+) t e_k)`` at ``t = 0`` (tests/test_ik_trees.py
checks this with finite differences, and the chart against Pinocchio's
``integrate``). The IK (``finite_screw.ik``) steps in ``dv`` and moves through
these charts. :func:`integrate_torch` is the same in torch ops.
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidInputError
from .model import KINDS

__all__ = ["integrate", "integrate_torch", "one_dof_mask"]

#: The 1-DoF kinds, read off the one table of joint kinds.
_ONE_DOF = tuple(name for name, kind in KINDS.items() if kind.nq == 1 and kind.nv == 1)
_SMALL = 1e-6  # below this angle the series (to t^4) of the chart's coefficients is exact in float64


def one_dof_mask(robot_or_model) -> np.ndarray:
    """``(nq,)`` bool: the entries of ``q`` that belong to 1-DoF joints (the
    ones joint limits and the 2 pi shift apply to)."""
    mask = np.zeros(robot_or_model.nq, bool)
    for j in robot_or_model.joints:
        if j.type in _ONE_DOF:
            mask[j.q_slice] = True
    return mask


def _quat_mul(a, b, xp):
    """Hamilton product of ``[x y z w]`` quaternions, ``(..., 4)``."""
    ax, ay, az, aw = (a[..., i] for i in range(4))
    bx, by, bz, bw = (b[..., i] for i in range(4))
    return xp.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], -1)


def _coefficients(t2, xp):
    """``(sin(t/2)/t, cos(t/2), (1 - cos t)/t^2, (t - sin t)/t^3)`` of ``t^2``,
    their series below ``_SMALL``."""
    small = t2 < _SMALL * _SMALL
    ts = xp.sqrt(xp.where(small, xp.ones_like(t2), t2))
    half_sin = xp.where(small, 0.5 - t2 / 48, xp.sin(ts / 2) / ts)
    half_cos = xp.cos(xp.sqrt(t2) / 2)
    a = xp.where(small, 0.5 - t2 / 24, (1 - xp.cos(ts)) / (ts * ts))
    b = xp.where(small, 1.0 / 6 - t2 / 120, (ts - xp.sin(ts)) / (ts * ts * ts))
    return half_sin, half_cos, a, b


def _cross(a, b, xp):
    return xp.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], -1)


def _rotate(quat, v, xp):
    """``R(quat) v`` for unit ``[x y z w]`` quaternions: ``v + 2 w (u x v) + 2 u x (u x v)``."""
    u, w = quat[..., :3], quat[..., 3:]
    uv = _cross(u, v, xp)
    return v + 2 * w * uv + 2 * _cross(u, uv, xp)


def _normalize(quat, xp):
    n = xp.sqrt((quat * quat).sum(-1))[..., None]
    return quat / n


_LAYOUTS: dict = {}


def _layout(robot_or_model):
    """``(q1, v1, multi)``: the 1-DoF joints' q entries and velocity columns,
    and the other joints; kept per model (a model is immutable)."""
    joints = robot_or_model.joints
    key = id(joints)
    hit = _LAYOUTS.get(key)
    if hit is None or hit[0] is not joints:
        one = [j for j in joints if j.type in _ONE_DOF]
        hit = (joints, np.array([j.q_index for j in one], dtype=np.int64),
               np.array([j.v_index for j in one], dtype=np.int64), [j for j in joints if j.type not in _ONE_DOF])
        if len(_LAYOUTS) > 64:
            _LAYOUTS.clear()
        _LAYOUTS[key] = hit
    return hit[1:]


def _blocks(joints, q, dv, xp):
    """The new ``q`` block of each of ``joints`` (multi-DoF), in order (the chart of the module docstring)."""
    out = []
    for j in joints:
        qj, vj = q[..., j.q_slice], dv[..., j.v_slice]
        if j.type in ("ball", "floating"):
            quat = _normalize(qj[..., -4:], xp)
            w = vj[..., -3:]
            t2 = (w * w).sum(-1)
            hs, hc, a, b = _coefficients(t2, xp)
            new = _normalize(_quat_mul(quat, xp.concatenate([w * hs[..., None], hc[..., None]], -1), xp), xp)
            if j.type == "ball":
                out.append(new)
            else:
                v = vj[..., :3]
                wv = _cross(w, v, xp)
                step = v + a[..., None] * wv + b[..., None] * _cross(w, wv, xp)  # V(w) v
                out.append(xp.concatenate([qj[..., :3] + _rotate(quat, step, xp), new], -1))
        elif j.type == "planar":
            x, y, th = qj[..., 0], qj[..., 1], qj[..., 2]
            vx, vy, wz = vj[..., 0], vj[..., 1], vj[..., 2]
            t2 = wz * wz
            small = t2 < _SMALL * _SMALL
            ws = xp.where(small, xp.ones_like(wz), wz)
            s_ = xp.where(small, 1 - t2 / 6, xp.sin(ws) / ws)  # sin(wz)/wz
            c_ = xp.where(small, wz / 2 - wz * t2 / 24, (1 - xp.cos(ws)) / ws)  # (1 - cos wz)/wz
            lx, ly = s_ * vx - c_ * vy, c_ * vx + s_ * vy
            ct, st = xp.cos(th), xp.sin(th)
            out.append(xp.stack([x + ct * lx - st * ly, y + st * lx + ct * ly, th + wz], -1))
        else:
            raise InvalidInputError(f"robot: joint {j.name!r} is {j.type!r}, which has no chart")
    return out


class _NumpyOps:
    stack, where, sqrt, sin, cos, ones_like = (staticmethod(f) for f in (np.stack, np.where, np.sqrt, np.sin,
                                                                           np.cos, np.ones_like))
    concatenate = staticmethod(np.concatenate)


def integrate(robot_or_model, q, dv) -> np.ndarray:
    """``q (+) dv``, ``(..., nq)``, from ``q (..., nq)`` and ``dv (..., nv)``
    (broadcast against each other); the module docstring gives each chart."""
    q = np.asarray(q, dtype=np.float64)
    dv = np.asarray(dv, dtype=np.float64)
    nq, nv = robot_or_model.nq, robot_or_model.nv
    if q.shape[-1:] != (nq,):
        raise InvalidInputError(f"q: expected shape (..., {nq}), got {q.shape}")
    if dv.shape[-1:] != (nv,):
        raise InvalidInputError(f"dv: expected shape (..., {nv}), got {dv.shape}")
    q1, v1, multi = _layout(robot_or_model)
    if not multi:
        return q + dv  # nq == nv, one entry per joint in the same order
    shape = np.broadcast_shapes(q.shape[:-1], dv.shape[:-1])
    q, dv = np.broadcast_to(q, shape + (nq,)), np.broadcast_to(dv, shape + (nv,))
    out = np.array(q)
    out[..., q1] = q[..., q1] + dv[..., v1]
    ball_q, ball_v, rest = _ball_layout(multi)
    if len(ball_q):
        # Every ball joint in one pass, a (..., balls, 4) stack: a mechanism's
        # rods bring dozens (the Delta's 12), and a loop over them dominated assembly.
        out[..., ball_q] = _ball_chart(q[..., ball_q], dv[..., ball_v], _NumpyOps)
    for j, block in zip(rest, _blocks(rest, q, dv, _NumpyOps)):
        out[..., j.q_slice] = block
    return out


_BALLS: dict = {}


def _ball_layout(multi):
    """``(ball_q (k, 4), ball_v (k, 3), rest)``: the ball joints' q and v entries
    and the other multi-DoF joints; kept per joint list."""
    key = id(multi)
    hit = _BALLS.get(key)
    if hit is None or hit[0] is not multi:
        balls = [j for j in multi if j.type == "ball"]
        hit = (multi, np.array([range(j.q_index, j.q_index + 4) for j in balls], dtype=np.int64).reshape(-1, 4),
               np.array([range(j.v_index, j.v_index + 3) for j in balls], dtype=np.int64).reshape(-1, 3),
               [j for j in multi if j.type != "ball"])
        if len(_BALLS) > 64:
            _BALLS.clear()
        _BALLS[key] = hit
    return hit[1:]


def _ball_chart(quat, w, xp):
    """The ball chart of the module docstring, ``quat * exp(w / 2)``, over any leading axes."""
    hs, hc, _, _ = _coefficients((w * w).sum(-1), xp)
    return _normalize(_quat_mul(_normalize(quat, xp), xp.concatenate([w * hs[..., None], hc[..., None]], -1), xp),
                      xp)


class _TorchOps:
    def __init__(self, torch):
        self.stack, self.where, self.sqrt = torch.stack, torch.where, torch.sqrt
        self.sin, self.cos, self.ones_like = torch.sin, torch.cos, torch.ones_like
        self.concatenate = torch.cat


def integrate_torch(robot_or_model, q, dv):
    """:func:`integrate` in torch ops (tensors ``q (..., nq)``, ``dv (..., nv)``)."""
    import torch

    q1, v1, multi = _layout(robot_or_model)
    if not multi:
        return q + dv
    q1, v1 = torch.as_tensor(q1, device=q.device), torch.as_tensor(v1, device=q.device)
    out = q.clone()
    out[..., q1] = q[..., q1] + dv[..., v1]
    for j, block in zip(multi, _blocks(multi, q, dv, _TorchOps(torch))):
        out[..., j.q_slice] = block
    return out
