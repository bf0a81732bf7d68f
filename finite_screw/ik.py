"""Batched inverse kinematics: damped least squares (Levenberg-Marquardt) on our Jacobians.

:func:`solve_ik` (a :class:`~finite_screw.Robot`, numpy) and
:func:`solve_ik_torch` (a :class:`~finite_screw.torch_backend.TorchRobot`,
any device) solve ``T_world_frame(q) = T_target`` for ``N`` targets at once,
each from ``R`` starting configurations (restarts), all ``N * R`` problems
in one batch.

The step (the one pytorch-kinematics' ``PseudoInverseIK`` takes, so that the
two compare like for like). At ``q``, with ``J`` the frame's Jacobian with
the ``local_world_aligned`` reference (rows ``(v; w)``: the frame origin's
velocity and the angular velocity, world axes; docs/jacobians.md) and the
error twist

    e = (p_target - p,  log(R_target R^T))        (world axes)

(``log`` the rotation vector of the rotation from the current orientation to
the target's), weighted by ``W = diag(w_pos I3, w_rot I3)``:

    dq = (W J)^T [ (W J)(W J)^T + (lambda + mu |W e|^2) I6 ]^-1 W e
    q <- clamp(q + lr dq, lower, upper)

``lambda`` (``damping``) keeps the 6x6 system regular at singularities;
``mu`` (``lm_damping``) is Levenberg-Marquardt's error-proportional damping:
large errors take short, stable steps, small errors Gauss-Newton steps.
Joint limits are respected at every step: a revolute joint that leaves
its range is first shifted by the multiple of 2 pi that brings it nearest
the middle of the range (the same pose; kept when that lands inside), then every joint is clamped to its range (a
continuous joint is unbounded). The shift is what keeps a restart from
sticking at a bound it could pass by turning the other way round; a mimic
leader is never shifted (its followers need not be 2 pi-periodic). A restart stops when it converges
(``|p error| < pos_tolerance`` and ``|rotation error| < rot_tolerance``
radians); with ``stop_at_first`` (default) a target stops as soon as one of
its restarts converges; ``patience`` stops a restart whose error has not
improved for that many iterations. Converged and stopped problems leave the
batch, so the work shrinks as they finish. A target that cannot be reached
comes back with ``converged = False`` and its errors: never an exception.

Robots: revolute, continuous and prismatic joints (mimic followers
included). Floating, planar and ball joints need the chart map from
velocities to ``q`` and are refused (InvalidInputError).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .robot import Robot

__all__ = ["IKResult", "ik_step", "ik_step_torch", "pose_error", "solve_ik", "solve_ik_torch"]

_ONE_DOF = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class IKResult:
    """The solutions of ``N`` targets from ``R`` restarts each.

    ``q (N, R, nq)``: each restart's configuration (where it converged, or
    where it stopped); ``converged``, ``converged_pos``, ``converged_rot``,
    ``err_pos`` (m), ``err_rot`` (rad) ``(N, R)``; ``iterations (N, R)``:
    the steps each restart took. Arrays are numpy for :func:`solve_ik`,
    tensors for :func:`solve_ik_torch`.
    """

    q: object
    converged: object
    converged_pos: object
    converged_rot: object
    err_pos: object
    err_rot: object
    iterations: object

    @property
    def converged_any(self):
        """``(N,)``: some restart of the target converged."""
        return self.converged.any(1)

    @property
    def best(self):
        """``(N,)``: the restart to use: a converged one with the smallest
        position error if any, else the smallest position error."""
        score = self.err_pos + (~self.converged) * 1e30
        return score.argmin(1)

    @property
    def q_best(self):
        """``(N, nq)``: ``q`` of :attr:`best`."""
        idx = self.best
        return self.q[np.arange(len(idx)) if isinstance(idx, np.ndarray) else _arange_like(idx), idx]


def _arange_like(idx):
    import torch

    return torch.arange(len(idx), device=idx.device)


# ---------------------------------------------------------------------------
# numpy
# ---------------------------------------------------------------------------


def _rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(B, 3)`` of rotation matrices ``(B, 3, 3)``, angle
    ``theta`` in ``[0, pi]``: ``theta / (2 sin theta)`` times the skew part
    ``2 sin(theta) u = (R21 - R12, R02 - R20, R10 - R01)``, with ``theta =
    atan2(2 sin theta, tr R - 1)``; beyond 120 degrees, where that skew part
    shrinks towards the half-turn, from Shepperd's quaternion (``_rotvec_far``).
    One path for the small errors of a converging IK: the quaternion's
    stacks cost a few times more."""
    m = R.reshape(R.shape[0], 9)
    skew = np.stack([m[:, 7] - m[:, 5], m[:, 2] - m[:, 6], m[:, 3] - m[:, 1]], -1)
    s2 = np.sqrt(np.einsum("bi,bi->b", skew, skew))  # 2 sin(theta)
    c2 = m[:, 0] + m[:, 4] + m[:, 8] - 1.0  # 2 cos(theta)
    positive = s2 > 0.0
    scale = np.where(positive, np.arctan2(s2, c2) / np.where(positive, s2, 1.0), 0.5)  # -> 1/2 at the identity
    out = skew * scale[:, None]
    far = c2 < -1.0  # cos(theta) < -1/2
    if far.any():
        out[far] = _rotvec_far(R[far])
    return out


def _rotvec_far(R: np.ndarray) -> np.ndarray:
    """``_rotvec`` at any angle (Shepperd's quaternion, ``w >= 0``, then ``2
    atan2(|v|, w) v/|v|``): exact at the half-turn, where the skew part is 0."""
    m = R.reshape(R.shape[:-2] + (9,))
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = np.moveaxis(m, -1, 0)
    four = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    rows = np.stack([
        np.stack([four[..., 0], m21 - m12, m02 - m20, m10 - m01], -1),
        np.stack([m21 - m12, four[..., 1], m10 + m01, m02 + m20], -1),
        np.stack([m02 - m20, m10 + m01, four[..., 2], m12 + m21], -1),
        np.stack([m10 - m01, m20 + m02, m21 + m12, four[..., 3]], -1)], -2)
    k = four.argmax(-1)
    quat = np.take_along_axis(rows, k[..., None, None], -2)[..., 0, :]
    quat = quat / (2.0 * np.sqrt(np.take_along_axis(four, k[..., None], -1)))
    quat = np.where(quat[..., :1] < 0, -quat, quat)
    v = quat[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, quat[..., :1])
    # angle / sin(angle/2) -> 2 at the identity (its series below 1e-6).
    scale = np.where(s < 1e-12, 2.0 + angle * angle / 12, angle / np.where(s < 1e-12, 1.0, s))
    return v * scale


def pose_error(T: np.ndarray, p_target: np.ndarray, R_target: np.ndarray) -> np.ndarray:
    """The error twist ``(p_target - p, log(R_target R^T))``, ``(B, 6)``, world axes."""
    return np.concatenate([p_target - T[:, :3, 3],
                           _rotvec(R_target @ np.swapaxes(T[:, :3, :3], -1, -2))], -1)


def ik_step(J: np.ndarray, e: np.ndarray, weight: np.ndarray, damping: float, lm_damping: float) -> np.ndarray:
    """The damped least-squares step ``dq (B, nv)`` from ``J (B, 6, nv)`` and
    the error ``e (B, 6)`` (module docstring)."""
    Jw = weight[:, None] * J
    ew = weight * e
    A = Jw @ np.swapaxes(Jw, 1, 2)
    lam = damping + lm_damping * np.einsum("bi,bi->b", ew, ew)
    A[:, range(6), range(6)] += lam[:, None]
    return np.einsum("bij,bi->bj", Jw, np.linalg.solve(A, ew[..., None])[..., 0])


def _wrappable(model) -> np.ndarray:
    """``(nq,)``: revolute joints with a finite range that no follower mimics."""
    leaders = {leader for leader, _, _ in model.mimic.values()}
    mask = np.zeros(model.nq, bool)
    for j in model.joints:
        k = j.q_index
        if j.type == "revolute" and j.name not in leaders and np.isfinite(model.lower[k]) \
                and np.isfinite(model.upper[k]):
            mask[k] = True
    return mask


def _project(q: np.ndarray, lower, upper, wrap: np.ndarray) -> np.ndarray:
    """Into the limits: a revolute joint outside its range shifted by the 2 pi k
    nearest the range's middle where that lands inside, then everything clamped."""
    outside = ((q < lower) | (q > upper)) & wrap
    if outside.any():
        center = (np.where(wrap, lower, 0.0) + np.where(wrap, upper, 0.0)) / 2  # finite: no inf - inf
        shifted = q - 2 * math.pi * np.round((q - center) / (2 * math.pi))
        q = np.where(outside & (shifted >= lower) & (shifted <= upper), shifted, q)
    return np.clip(q, lower, upper)


def _check_robot(robot, nq: int, model) -> None:
    bad = [j.name for j in model.joints if j.type not in _ONE_DOF]
    if bad:
        raise InvalidInputError(f"robot: IK supports revolute, continuous and prismatic joints; "
                                f"{bad[0]!r} is {[j.type for j in model.joints if j.name == bad[0]][0]}")


def _targets(target, name: str = "target") -> np.ndarray:
    T = np.asarray(target, dtype=np.float64)
    if T.shape == (4, 4):
        T = T[None]
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise InvalidInputError(f"{name}: expected shape (4, 4) or (N, 4, 4), got {T.shape}")
    if not np.isfinite(T).all():
        raise InvalidInputError(f"{name}: non-finite entries (NaN or inf)")
    R = T[:, :3, :3]
    if np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max(initial=0.0) > 1e-6 or \
            (np.linalg.det(R) <= 0).any():
        raise InvalidInputError(f"{name}: the rotation block is not a rotation matrix (to 1e-6)")
    return T


def _sample(rng, lower, upper, shape):
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    return lo + (hi - lo) * rng.random(shape + (len(lo),))


def _initial(q_init, restarts, N, nq, lower, upper, seed, sample=_sample):
    """``q0 (N, R, nq)`` from ``q_init`` (``(R, nq)`` for every target,
    ``(N, R, nq)`` per target) or sampled uniformly within the limits."""
    if q_init is None:
        if not isinstance(restarts, (int, np.integer)) or restarts < 1:
            raise InvalidInputError(f"restarts: expected a positive integer, got {restarts!r}")
        return sample(np.random.default_rng(seed), lower, upper, (N, int(restarts)))
    q0 = np.asarray(q_init, dtype=np.float64)
    if q0.ndim == 1:
        q0 = q0[None]
    if q0.ndim == 2 and q0.shape[1] == nq:
        q0 = np.broadcast_to(q0, (N,) + q0.shape)
    if q0.ndim != 3 or q0.shape[0] != N or q0.shape[2] != nq:
        raise InvalidInputError(f"q_init: expected shape (R, {nq}) or ({N}, R, {nq}), got {np.shape(q_init)}")
    if not np.isfinite(q0).all():
        raise InvalidInputError("q_init: non-finite entries (NaN or inf)")
    return q0


def _check_options(max_iterations, pos_tolerance, rot_tolerance, damping, lm_damping, lr, weights, patience):
    if not isinstance(max_iterations, (int, np.integer)) or max_iterations < 0:
        raise InvalidInputError(f"max_iterations: expected a non-negative integer, got {max_iterations!r}")
    for name, v in (("pos_tolerance", pos_tolerance), ("rot_tolerance", rot_tolerance), ("damping", damping),
                    ("lm_damping", lm_damping), ("lr", lr)) + tuple(zip(("position_weight", "orientation_weight"),
                                                                         weights)):
        if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v >= 0):
            raise InvalidInputError(f"{name}: expected a finite non-negative number, got {v!r}")
    if patience is not None and (not isinstance(patience, (int, np.integer)) or patience < 1):
        raise InvalidInputError(f"patience: expected None or a positive integer, got {patience!r}")


def solve_ik(robot: Robot, frame, target, *, q_init=None, restarts: int = 8, max_iterations: int = 100,
             pos_tolerance: float = 1e-3, rot_tolerance: float = 1e-2, damping: float = 1e-9,
             lm_damping: float = 0.1, lr: float = 1.0, position_weight: float = 1.0,
             orientation_weight: float = 1.0, stop_at_first: bool = True, patience: int | None = None,
             respect_limits: bool = True, seed=None, backend: str = "auto") -> IKResult:
    """Solve ``T_world_frame(q) = target`` for each target (module docstring).

    ``target``: ``(4, 4)`` or ``(N, 4, 4)`` poses in the world (root) frame.
    ``q_init``: ``(R, nq)`` starts shared by every target or ``(N, R, nq)``;
    default ``restarts`` configurations drawn uniformly within the joint
    limits (``[-pi, pi]`` where unbounded) from ``numpy.random.default_rng(seed)``.
    Returns :class:`IKResult` (numpy arrays).
    """
    if not isinstance(robot, Robot):
        raise InvalidInputError(f"robot: expected a finite_screw.Robot, got {type(robot).__name__}")
    model = robot.model
    _check_robot(robot, robot.nq, model)
    f = robot.frame_index(frame)
    _check_options(max_iterations, pos_tolerance, rot_tolerance, damping, lm_damping, lr,
                   (position_weight, orientation_weight), patience)
    T_t = _targets(target)
    N, nq = len(T_t), robot.nq
    lower, upper = np.asarray(model.lower, float), np.asarray(model.upper, float)
    q0 = _initial(q_init, restarts, N, nq, lower, upper, seed)
    R = q0.shape[1]
    wrap = _wrappable(model)
    if respect_limits:
        q0 = _project(q0, lower, upper, wrap)
    weight = np.array([position_weight] * 3 + [orientation_weight] * 3, dtype=float)

    q = q0.reshape(N * R, nq).copy()
    err_pos = np.full(N * R, np.inf)
    err_rot = np.full(N * R, np.inf)
    conv_pos = np.zeros(N * R, bool)
    conv_rot = np.zeros(N * R, bool)
    iterations = np.zeros(N * R, np.int64)
    best = np.full(N * R, np.inf)
    stall = np.zeros(N * R, np.int64)
    target_of = np.repeat(np.arange(N), R)
    p_t, R_t = T_t[:, :3, 3], T_t[:, :3, :3]
    active = np.arange(N * R)
    for it in range(max_iterations + 1):
        if not len(active):
            break
        J, T = robot.jacobian_and_pose(q[active], f, "local_world_aligned", backend=backend)
        tgt = target_of[active]
        e = pose_error(T, p_t[tgt], R_t[tgt])
        ep, er = np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)
        err_pos[active], err_rot[active] = ep, er
        cp, cr = ep < pos_tolerance, er < rot_tolerance
        conv_pos[active], conv_rot[active] = cp, cr
        keep = ~(cp & cr)
        if stop_at_first:
            done_targets = np.zeros(N, bool)
            done_targets[tgt[~keep]] = True
            keep &= ~done_targets[tgt]
        if patience is not None:
            total = ep + er
            improved = total < best[active]
            best[active] = np.where(improved, total, best[active])
            stall[active] = np.where(improved, 0, stall[active] + 1)
            keep &= stall[active] <= patience
        if it == max_iterations:
            break
        active, J, e = active[keep], J[keep], e[keep]
        if not len(active):
            break
        step = ik_step(J, e, weight, damping, lm_damping)
        qa = q[active] + lr * step
        q[active] = _project(qa, lower, upper, wrap) if respect_limits else qa
        iterations[active] += 1
    converged = conv_pos & conv_rot
    shape = (N, R)
    return IKResult(q=q.reshape(N, R, nq), converged=converged.reshape(shape),
                    converged_pos=conv_pos.reshape(shape), converged_rot=conv_rot.reshape(shape),
                    err_pos=err_pos.reshape(shape), err_rot=err_rot.reshape(shape),
                    iterations=iterations.reshape(shape))


# ---------------------------------------------------------------------------
# torch
# ---------------------------------------------------------------------------


def _rotvec_torch(R):
    import torch

    m00, m01, m02 = R[..., 0, 0], R[..., 0, 1], R[..., 0, 2]
    m10, m11, m12 = R[..., 1, 0], R[..., 1, 1], R[..., 1, 2]
    m20, m21, m22 = R[..., 2, 0], R[..., 2, 1], R[..., 2, 2]
    four = torch.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    rows = torch.stack([
        torch.stack([four[..., 0], m21 - m12, m02 - m20, m10 - m01], -1),
        torch.stack([m21 - m12, four[..., 1], m10 + m01, m02 + m20], -1),
        torch.stack([m02 - m20, m10 + m01, four[..., 2], m12 + m21], -1),
        torch.stack([m10 - m01, m20 + m02, m21 + m12, four[..., 3]], -1)], -2)
    k = four.argmax(-1, keepdim=True)
    quat = rows.gather(-2, k[..., None].expand(k.shape[:-1] + (1, 4))).squeeze(-2)
    quat = quat / (2.0 * torch.sqrt(four.gather(-1, k).clamp_min(0.25)))
    quat = torch.where(quat[..., :1] < 0, -quat, quat)
    v = quat[..., 1:]
    s = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
    angle = 2.0 * torch.atan2(s, quat[..., :1])
    small = s < 1e-12
    scale = torch.where(small, 2.0 + angle * angle / 12, angle / torch.where(small, torch.ones_like(s), s))
    return v * scale


def ik_step_torch(J, T, p_target, R_target, weight, damping: float, lm_damping: float):
    """One step in torch ops, ``(dq (B, nv), e (B, 6))`` from ``J (B, 6, nv)``,
    ``T (B, 4, 4)`` and the targets ``(B, 3)``, ``(B, 3, 3)``; no Python
    branching on values, so it runs under ``torch.compile(fullgraph=True)``."""
    import torch

    e = torch.cat([p_target - T[:, :3, 3], _rotvec_torch(R_target @ T[:, :3, :3].transpose(1, 2))], -1)
    Jw = weight[:, None] * J
    ew = weight * e
    lam = damping + lm_damping * (ew * ew).sum(-1)
    A = Jw @ Jw.transpose(1, 2) + lam[:, None, None] * torch.eye(6, dtype=J.dtype, device=J.device)
    dq = (Jw.transpose(1, 2) @ torch.linalg.solve(A, ew[..., None]))[..., 0]
    return dq, e


def solve_ik_torch(tr, frame, target, *, q_init=None, restarts: int = 8, max_iterations: int = 100,
                   pos_tolerance: float = 1e-3, rot_tolerance: float = 1e-2, damping: float = 1e-9,
                   lm_damping: float = 0.1, lr: float = 1.0, position_weight: float = 1.0,
                   orientation_weight: float = 1.0, stop_at_first: bool = True, patience: int | None = None,
                   respect_limits: bool = True, seed=None) -> IKResult:
    """:func:`solve_ik` on a :class:`~finite_screw.torch_backend.TorchRobot`:
    tensors of its dtype and device in and out (``target`` ``(4, 4)`` or
    ``(N, 4, 4)``; ``q_init`` ``(R, nq)`` or ``(N, R, nq)``); sampling uses
    ``torch.Generator().manual_seed(seed)`` when ``seed`` is given."""
    import torch

    from .torch_backend import TorchRobot

    if not isinstance(tr, TorchRobot):
        raise InvalidInputError(f"tr: expected a TorchRobot, got {type(tr).__name__}")
    _check_robot(tr, tr.nq, tr.model)
    f = tr.frame_index(frame)
    _check_options(max_iterations, pos_tolerance, rot_tolerance, damping, lm_damping, lr,
                   (position_weight, orientation_weight), patience)
    kw = dict(dtype=tr.dtype, device=tr.device)
    T_t = torch.as_tensor(target).to(**kw) if torch.is_tensor(target) else torch.as_tensor(_targets(target), **kw)
    _targets(T_t.detach().cpu().double().numpy())  # the same checks as the numpy solver
    if T_t.ndim == 2:
        T_t = T_t[None]
    N, nq = T_t.shape[0], tr.nq
    lower, upper = tr.lower, tr.upper
    if q_init is None:
        if not isinstance(restarts, (int, np.integer)) or restarts < 1:
            raise InvalidInputError(f"restarts: expected a positive integer, got {restarts!r}")
        g = torch.Generator(device=tr.device)
        if seed is not None:
            g.manual_seed(seed)
        else:
            g.seed()
        lo = torch.where(torch.isfinite(lower), lower, torch.full_like(lower, -math.pi))
        hi = torch.where(torch.isfinite(upper), upper, torch.full_like(upper, math.pi))
        q0 = lo + (hi - lo) * torch.rand((N, int(restarts), nq), generator=g, **kw)
    else:
        q0 = torch.tensor(np.array(_initial(q_init.detach().cpu().numpy() if torch.is_tensor(q_init) else q_init,
                                            restarts, N, nq, None, None, None)), **kw)
    R = q0.shape[1]
    wrap = torch.as_tensor(_wrappable(tr.model), device=tr.device)
    two_pi = 2 * math.pi
    zero = torch.zeros_like(lower)
    center = (torch.where(wrap, lower, zero) + torch.where(wrap, upper, zero)) / 2  # finite: no inf - inf

    def project(x):
        outside = ((x < lower) | (x > upper)) & wrap
        shifted = x - two_pi * torch.round((x - center) / two_pi)
        x = torch.where(outside & (shifted >= lower) & (shifted <= upper), shifted, x)
        return torch.clamp(x, lower, upper)

    if respect_limits:
        q0 = project(q0)
    weight = torch.tensor([position_weight] * 3 + [orientation_weight] * 3, **kw)

    q = q0.reshape(N * R, nq).clone()
    err_pos = torch.full((N * R,), math.inf, **kw)
    err_rot = torch.full((N * R,), math.inf, **kw)
    conv_pos = torch.zeros(N * R, dtype=torch.bool, device=tr.device)
    conv_rot = torch.zeros_like(conv_pos)
    iterations = torch.zeros(N * R, dtype=torch.long, device=tr.device)
    best = torch.full((N * R,), math.inf, **kw)
    stall = torch.zeros(N * R, dtype=torch.long, device=tr.device)
    target_of = torch.arange(N, device=tr.device).repeat_interleave(R)
    p_t, R_t = T_t[:, :3, 3], T_t[:, :3, :3]
    active = torch.arange(N * R, device=tr.device)
    with torch.no_grad():
        for it in range(max_iterations + 1):
            if not len(active):
                break
            J, T = tr.jacobian_and_pose(q[active], f, "local_world_aligned")
            tgt = target_of[active]
            step, e = ik_step_torch(J, T, p_t[tgt], R_t[tgt], weight, damping, lm_damping)
            ep, er = e[:, :3].norm(dim=1), e[:, 3:].norm(dim=1)
            err_pos[active], err_rot[active] = ep, er
            cp, cr = ep < pos_tolerance, er < rot_tolerance
            conv_pos[active], conv_rot[active] = cp, cr
            keep = ~(cp & cr)
            if stop_at_first:
                done = torch.zeros(N, dtype=torch.bool, device=tr.device)
                done[tgt[~keep]] = True
                keep &= ~done[tgt]
            if patience is not None:
                total = ep + er
                improved = total < best[active]
                best[active] = torch.where(improved, total, best[active])
                stall[active] = torch.where(improved, torch.zeros_like(stall[active]), stall[active] + 1)
                keep &= stall[active] <= patience
            if it == max_iterations:
                break
            active, step = active[keep], step[keep]
            if not len(active):
                break
            qa = q[active] + lr * step
            q[active] = project(qa) if respect_limits else qa
            iterations[active] += 1
    converged = conv_pos & conv_rot
    return IKResult(q=q.reshape(N, R, nq), converged=converged.reshape(N, R),
                    converged_pos=conv_pos.reshape(N, R), converged_rot=conv_rot.reshape(N, R),
                    err_pos=err_pos.reshape(N, R), err_rot=err_rot.reshape(N, R),
                    iterations=iterations.reshape(N, R))
