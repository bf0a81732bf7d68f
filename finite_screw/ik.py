"""Batched inverse kinematics on trees: damped least squares (Levenberg-Marquardt) on our Jacobians.

:func:`solve_ik` (a :class:`~finite_screw.Robot`, numpy) and
:func:`solve_ik_torch` (a :class:`~finite_screw.torch_backend.TorchRobot`,
any device) bring ``K`` frames to their targets at once (full poses, or
positions only) for ``N`` target sets, each from ``R`` starting
configurations (restarts), all ``N * R`` problems in one batch (docs/ik.md).

The step (for one frame, the one pytorch-kinematics' ``PseudoInverseIK``
takes, so that the two compare like for like). At ``q``, with ``J_k`` frame
``k``'s Jacobian with the ``local_world_aligned`` reference (rows ``(v; w)``:
the frame origin's velocity and the angular velocity, world axes;
docs/jacobians.md) and its error twist

    e_k = (p_target - p,  log(R_target R^T))        (world axes)

(``log`` the rotation vector of the rotation from the current orientation to
the target's; a position target keeps the first three rows), the frames'
rows are stacked, ``J = [J_1; ...; J_K]``, ``e = [e_1; ...; e_K]``, weighted
per frame by ``W = diag(w_pos,k I3, w_rot,k I3)``, and the held joints'
columns are dropped:

    dv = (W J)^T [ (W J)(W J)^T + (lambda + mu |W e|^2) I ]^-1 W e
    q <- clamp(q (+) lr dv, lower, upper)

(the same ``dv`` from the ``nv x nv`` normal equations where fewer free
velocities than rows). ``dv`` is in velocity coordinates; ``(+)`` is each
joint's chart (:func:`finite_screw.configuration.integrate`: 1-DoF joints
add, floating and ball joints move by the quaternion exponential in their own
frame, planar joints by the SE(2) one), so floating bases, ball and planar
joints solve. ``lambda`` (``damping``) keeps the system regular at
singularities; ``mu`` (``lm_damping``) is Levenberg-Marquardt's
error-proportional damping: large errors take short, stable steps, small
errors Gauss-Newton steps. Joint limits (1-DoF joints) are respected at every
step: a revolute joint that leaves its range is first shifted by the
multiple of 2 pi that brings it nearest the middle of the range (the same
pose; kept when that lands inside), then clamped (a continuous joint is
unbounded). The shift keeps a restart from sticking at a bound it could pass
by turning the other way round; a mimic leader is never shifted (its
followers need not be 2 pi-periodic). ``fixed`` joints keep their starting
values bitwise (their columns are dropped and their entries written back
after every step).

A restart stops when it converges (every frame's ``|p error| <
pos_tolerance`` and ``|rotation error| < rot_tolerance`` radians, and the
closures within ``closure_tolerance``); with ``stop_at_first`` (default) a
target stops as soon as one of its restarts converges; ``patience`` stops a
restart whose error has not improved for that many iterations. Converged and
stopped problems leave the batch, so the work shrinks as they finish. A
target that cannot be reached comes back with ``converged = False`` and its
errors: never an exception.

Loops (``closures``): hard rows ``c(q) = 0`` with ``dc/dv = C``. Each step is
taken in the null space of ``C`` and followed by minimum-norm Newton steps
``dv = -C^+ c`` until ``|c| <= closure_tolerance / 100`` (at most
``closure_iterations``); the starts are assembled the same way, so every
iterate keeps the loops closed to the tolerance.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import numpy as np

from .configuration import integrate, integrate_torch, one_dof_mask
from .dls import dls_step, dls_step_torch, ik_step
from .errors import InvalidInputError
from .robot import Robot
from .rotations import quaternion_from_matrix, quaternion_from_matrix_torch
from .settings import resolve_backend

__all__ = ["IKResult", "check_frame_targets", "check_targets", "ik_step", "ik_step_torch", "pose_error",
           "rotation_vector_torch", "solve_ik", "solve_ik_torch"]


@dataclass(frozen=True)
class IKResult:
    """The solutions of ``N`` target sets from ``R`` restarts each.

    ``q (N, R, nq)``: each restart's configuration (where it converged, or
    where it stopped); ``converged``, ``converged_pos``, ``converged_rot``
    ``(N, R)`` (every frame within the tolerance); ``err_pos`` (m),
    ``err_rot`` (rad) ``(N, R)``: the largest over the frames;
    ``frame_err_pos``, ``frame_err_rot`` ``(N, R, K)``: per frame (0 for the
    rotation of a position target); ``closure_residual (N, R)``: ``|c(q)|``
    (0 without closures); ``iterations (N, R)``: the steps each restart took.
    Arrays are numpy for :func:`solve_ik`, tensors for :func:`solve_ik_torch`.
    """

    q: object
    converged: object
    converged_pos: object
    converged_rot: object
    err_pos: object
    err_rot: object
    iterations: object
    frame_err_pos: object = None
    frame_err_rot: object = None
    closure_residual: object = None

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
    quat = quaternion_from_matrix(R)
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
    nearest the range's middle where that lands inside, then everything clamped
    (a unit quaternion's entries lie inside their [-1, 1] bounds: untouched)."""
    outside = ((q < lower) | (q > upper)) & wrap
    if outside.any():
        center = (np.where(wrap, lower, 0.0) + np.where(wrap, upper, 0.0)) / 2  # finite: no inf - inf
        shifted = q - 2 * math.pi * np.round((q - center) / (2 * math.pi))
        q = np.where(outside & (shifted >= lower) & (shifted <= upper), shifted, q)
    return np.clip(q, lower, upper)


def check_targets(target, name: str = "target") -> np.ndarray:
    """Target poses as float64 ``(N, 4, 4)``, from ``(4, 4)`` or ``(N, 4, 4)``;
    InvalidInputError naming ``name`` for another shape, a non-finite entry
    or a rotation block that is not a rotation (to 1e-6). The checks both
    solvers and the drop-in's ``PseudoInverseIK.solve`` make."""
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


def check_frame_targets(target, K: int, single: bool, name: str = "target") -> tuple[np.ndarray, bool]:
    """``(targets, position_only)``: float64 ``(N, K, 4, 4)`` poses or ``(N, K, 3)``
    positions. One frame (``single``): ``(4, 4)``, ``(N, 4, 4)``, ``(3,)``,
    ``(N, 3)`` too; ``K`` frames: ``(K, 4, 4)`` or ``(K, 3)`` for one target
    set. InvalidInputError naming ``name`` for a K that does not match the
    frames, another shape, a non-finite entry or a rotation block that is not
    a rotation."""
    x = np.asarray(target, dtype=np.float64)
    if x.ndim >= 2 and x.shape[-2:] == (4, 4):
        if single and x.ndim <= 3:
            return check_targets(x, name)[:, None], False
        x = x[None] if x.ndim == 3 else x
        if x.ndim != 4 or x.shape[1] != K:
            raise InvalidInputError(f"{name}: expected shape (N, {K}, 4, 4) for {K} frame(s), "
                                    f"got {np.shape(target)}")
        check_targets(x.reshape(-1, 4, 4), name)
        return x, False
    if x.ndim >= 1 and x.shape[-1] == 3:
        if single and x.ndim <= 2:
            x = x.reshape(-1, 1, 3)
        x = x[None] if x.ndim == 2 else x
        if x.ndim != 3 or x.shape[1] != K:
            raise InvalidInputError(f"{name}: expected shape (N, {K}, 3) for {K} frame(s), got {np.shape(target)}")
        if not np.isfinite(x).all():
            raise InvalidInputError(f"{name}: non-finite entries (NaN or inf)")
        return x, True
    raise InvalidInputError(f"{name}: expected shape (4, 4) or (N, 4, 4) poses or (N, 3) positions for one frame, "
                            f"(N, K, 4, 4) or (N, K, 3) for K frames; got {np.shape(target)}")


@dataclass(frozen=True)
class _Problem:
    """What both solvers read off their arguments: frame indices, targets
    ``(N, K, 4, 4)`` or ``(N, K, 3)``, row weights ``(K * rows,)``, the held
    entries of ``q`` and the free velocity columns (None: all free)."""

    frames: tuple
    targets: np.ndarray
    position_only: bool
    rows: int
    weight: np.ndarray
    held_q: np.ndarray
    free_v: np.ndarray | None
    bound_q: np.ndarray  # 1-DoF joints with a finite bound, free: their q entries
    bound_v: np.ndarray  # and their columns among the free velocities


def _frame_indices(robot, frame) -> tuple[tuple, bool]:
    single = isinstance(frame, (str, int, np.integer))
    names = [frame] if single else list(frame)
    if not names:
        raise InvalidInputError("frame: expected a frame name or a non-empty sequence of frame names")
    index = [robot.frame_index(f) for f in names]
    for k, i in enumerate(index):
        if i in index[:k]:
            raise InvalidInputError(f"frame: {names[k]!r} given twice")
    return tuple(index), single


def _per_frame(value, K: int, name: str) -> np.ndarray:
    try:
        w = np.broadcast_to(np.asarray(value, dtype=np.float64), (K,))
    except (ValueError, TypeError):
        raise InvalidInputError(f"{name}: expected a number or {K} numbers (one per frame), got {value!r}") from None
    if not (np.isfinite(w).all() and (w >= 0).all()):
        raise InvalidInputError(f"{name}: expected finite non-negative numbers, got {value!r}")
    return w


def _held(model, fixed) -> tuple[np.ndarray, np.ndarray | None]:
    names = [] if fixed is None else [fixed] if isinstance(fixed, str) else list(fixed)
    joints = {j.name: j for j in model.joints}
    held_q, free_v = np.zeros(model.nq, bool), np.ones(model.nv, bool)
    for n in names:
        if n not in joints:
            if n in model.mimic:
                raise InvalidInputError(f"fixed: {n!r} is a mimic follower of {model.mimic[n][0]!r}; hold the leader")
            close = difflib.get_close_matches(str(n), list(joints), n=3, cutoff=0.4)
            raise InvalidInputError(f"fixed: unknown joint {n!r}" + (f"; closest: {', '.join(close)}" if close else ""))
        held_q[joints[n].q_slice] = True
        free_v[joints[n].v_slice] = False
    return held_q, (None if free_v.all() else np.flatnonzero(free_v))


def _problem(robot, model, frame, target, fixed, position_weight, orientation_weight) -> _Problem:
    frames, single = _frame_indices(robot, frame)
    K = len(frames)
    targets, position_only = check_frame_targets(target, K, single)
    wp = _per_frame(position_weight, K, "position_weight")
    wr = _per_frame(orientation_weight, K, "orientation_weight")
    rows = 3 if position_only else 6
    weight = np.concatenate([np.repeat(wp[:, None], 3, 1)] + ([] if position_only else [np.repeat(wr[:, None], 3, 1)]),
                            1).reshape(-1)
    held_q, free_v = _held(model, fixed)
    free = np.arange(model.nv) if free_v is None else free_v
    column = {v: k for k, v in enumerate(free)}
    bounded = [(j.q_index, column[j.v_index]) for j in model.joints
               if j.nq == 1 and j.v_index in column and (np.isfinite(model.lower[j.q_index])
                                                         or np.isfinite(model.upper[j.q_index]))]
    bq, bv = (np.array(x, dtype=np.int64) for x in zip(*bounded)) if bounded else (np.zeros(0, np.int64),) * 2
    return _Problem(frames, targets, position_only, rows, weight, held_q, free_v, bq, bv)


def _frame_errors(T, targets, position_only: bool):
    """``(e (B, K * rows), |p error| (B, K), |rotation error| (B, K))`` of poses ``T (B, K, 4, 4)``."""
    B, K = T.shape[:2]
    if position_only:
        e = targets - T[:, :, :3, 3]
        return e.reshape(B, K * 3), np.linalg.norm(e, axis=2), np.zeros((B, K))
    e = pose_error(T.reshape(B * K, 4, 4), targets[:, :, :3, 3].reshape(B * K, 3),
                   targets[:, :, :3, :3].reshape(B * K, 3, 3)).reshape(B, K, 6)
    return e.reshape(B, K * 6), np.linalg.norm(e[..., :3], axis=2), np.linalg.norm(e[..., 3:], axis=2)


def _sample(rng, lower, upper, shape, neutral=None, one_dof=None):
    """Uniform within the limits (``[-pi, pi]`` where unbounded) for 1-DoF
    joints; floating, planar and ball joints at ``neutral`` (their bounds
    are no range to sample: the step moves them wherever the targets are)."""
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    q = lo + (hi - lo) * rng.random(shape + (len(lo),))
    if one_dof is not None and not one_dof.all():
        q[..., ~one_dof] = np.asarray(neutral, float)[~one_dof]
    return q


def _initial(q_init, restarts, N, nq, lower, upper, seed, sample=_sample, neutral=None, one_dof=None):
    """``q0 (N, R, nq)`` from ``q_init`` (``(R, nq)`` for every target,
    ``(N, R, nq)`` per target) or sampled (:func:`_sample`)."""
    if q_init is None:
        if not isinstance(restarts, (int, np.integer)) or restarts < 1:
            raise InvalidInputError(f"restarts: expected a positive integer, got {restarts!r}")
        return sample(np.random.default_rng(seed), lower, upper, (N, int(restarts)), neutral, one_dof)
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


def _check_options(max_iterations, pos_tolerance, rot_tolerance, damping, lm_damping, lr, patience,
                   closure_tolerance=0.0, closure_iterations=0):
    if not isinstance(max_iterations, (int, np.integer)) or max_iterations < 0:
        raise InvalidInputError(f"max_iterations: expected a non-negative integer, got {max_iterations!r}")
    for name, v in (("pos_tolerance", pos_tolerance), ("rot_tolerance", rot_tolerance), ("damping", damping),
                    ("lm_damping", lm_damping), ("lr", lr), ("closure_tolerance", closure_tolerance)):
        if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v >= 0):
            raise InvalidInputError(f"{name}: expected a finite non-negative number, got {v!r}")
    if patience is not None and (not isinstance(patience, (int, np.integer)) or patience < 1):
        raise InvalidInputError(f"patience: expected None or a positive integer, got {patience!r}")
    if not isinstance(closure_iterations, (int, np.integer)) or closure_iterations < 0:
        raise InvalidInputError(f"closure_iterations: expected a non-negative integer, got {closure_iterations!r}")


def _closure_function(robot, closures):
    """``closures`` as ``q (B, nq) -> (c (B, m), dc/dv (B, m, nv))``: a callable
    as given, or closure records through :mod:`finite_screw.closures`;
    ``None``: the robot's own (``robot.closures``), so a mechanism stays closed
    unless the caller passes ``closures=()``."""
    if callable(closures):
        return closures
    records = list(robot.closures if closures is None else closures)
    if not records:
        return None
    from .closures import closure_jacobian, closure_residual

    return lambda q: (closure_residual(robot, records, q), closure_jacobian(robot, records, q))


def _free(C, free_v):
    return C if free_v is None else C[:, :, free_v]


def _widen(step, free_v, nv):
    if free_v is None:
        return step
    dv = np.zeros(step.shape[:1] + (nv,))
    dv[:, free_v] = step
    return dv


def _assemble(model, q, cfun, p: _Problem, q_held, tol, iterations):
    """Minimum-norm Newton steps on the free velocities until ``|c| <= tol``:
    ``(q, |c|)``, the held entries written back after each step."""
    c, C = cfun(q)
    res = np.linalg.norm(c, axis=1)
    for _ in range(iterations):
        bad = np.flatnonzero(res > tol)
        if not len(bad):
            break
        Cb = _free(C[bad], p.free_v)
        y = np.linalg.solve(Cb @ np.swapaxes(Cb, 1, 2) + 1e-14 * np.eye(Cb.shape[1]), c[bad][..., None])
        qb = integrate(model, q[bad], _widen(-np.einsum("bij,bi->bj", Cb, y[..., 0]), p.free_v, model.nv))
        qb[:, p.held_q] = q_held[bad]
        q[bad] = qb
        c[bad], C[bad] = cfun(qb)
        res[bad] = np.linalg.norm(c[bad], axis=1)
    return q, res, c, C


_BOUND_ROUNDS = 1  # measured on allegro from one start: 3 rounds reach the same 0.90 as 1, at twice the cost


def _at_bounds(step, qa, Jf, e, p: _Problem, lower, upper, damping, lm_damping, compiled):
    """The step again without the columns of 1-DoF joints that sit at a bound
    and that the step pushes further out (an active set: the clamp would undo
    their part, and the others would not make up for it)."""
    qv, cols = p.bound_q, p.bound_v  # 1-DoF joints with a finite bound: q entry, column among the free ones
    if not len(qv):
        return step
    x = qa[:, qv]
    lo, hi = x <= lower[qv], x >= upper[qv]
    if not (lo.any() or hi.any()):
        return step
    blocked = np.zeros(x.shape, bool)
    for _ in range(_BOUND_ROUNDS):  # (a joint freed of a blocked one's share may push out in turn)
        d = step[:, cols]
        more = ((lo & (d < 0)) | (hi & (d > 0))) & ~blocked
        rows = np.flatnonzero(more.any(1))
        if not len(rows):
            break
        blocked |= more
        mask = np.ones((len(rows), Jf.shape[2]))
        mask[:, cols] = ~blocked[rows]
        step = step.copy()
        step[rows] = dls_step(Jf[rows] * mask[:, None, :], e[rows], p.weight, damping, lm_damping, compiled) * mask
    return step


def _null_space(C):
    """``I - C^+ C`` (B, n, n): the velocities that keep ``c`` constant to first order."""
    n = C.shape[2]
    return np.eye(n) - np.linalg.pinv(C, rcond=1e-10) @ C



def _result(q, shape, conv_pos, conv_rot, err_pos, err_rot, iterations, frame_pos, frame_rot, residual,
            closure_tolerance, limits) -> IKResult:
    """The :class:`IKResult` of flat ``(N * R, ...)`` arrays (numpy or torch), ``shape = (N, R, K)``:
    converged where every frame and every closure is within tolerance (and, with
    ``limits``, ``q`` within them)."""
    N, R, K = shape
    converged = conv_pos & conv_rot & (residual <= closure_tolerance)
    if limits is not None:
        converged &= ((q >= limits[0]) & (q <= limits[1])).all(1)
    s = (N, R)
    return IKResult(q=q.reshape(N, R, q.shape[-1]), converged=converged.reshape(s),
                    converged_pos=conv_pos.reshape(s), converged_rot=conv_rot.reshape(s),
                    err_pos=err_pos.reshape(s), err_rot=err_rot.reshape(s), iterations=iterations.reshape(s),
                    frame_err_pos=frame_pos.reshape(s + (K,)), frame_err_rot=frame_rot.reshape(s + (K,)),
                    closure_residual=residual.reshape(s))

def solve_ik(robot: Robot, frame, target, *, q_init=None, restarts: int = 8, max_iterations: int = 100,
             pos_tolerance: float = 1e-3, rot_tolerance: float = 1e-2, damping: float = 1e-9,
             lm_damping: float = 0.1, lr: float = 1.0, position_weight=1.0, orientation_weight=1.0,
             stop_at_first: bool = True, patience: int | None = None, respect_limits: bool = True, seed=None,
             backend: str = "auto", fixed=None, closures=None, closure_tolerance: float = 1e-10,
             closure_iterations: int = 20, limits_first: bool = False) -> IKResult:
    """Bring ``frame`` to ``target`` for each target set (module docstring).

    ``frame``: a frame name (or index), or a sequence of ``K`` of them.
    ``target``: one frame: ``(4, 4)`` or ``(N, 4, 4)`` poses, ``(3,)`` or
    ``(N, 3)`` positions; ``K`` frames: ``(N, K, 4, 4)`` or ``(N, K, 3)``
    (all poses or all positions), in the world (root) frame.
    ``position_weight``, ``orientation_weight``: a number or one per frame.
    ``q_init``: ``(R, nq)`` starts shared by every target or ``(N, R, nq)``;
    default ``restarts`` configurations drawn from
    ``numpy.random.default_rng(seed)``: 1-DoF joints uniformly within their
    limits (``[-pi, pi]`` where unbounded), floating, planar and ball joints
    at ``robot.neutral``. ``fixed``: joint names whose entries keep their
    start values exactly (bitwise). ``closures``: closure records
    (:mod:`finite_screw.closures`; default: the robot's own) or a callable ``q (B, nq) -> (c (B, m),
    dc/dv (B, m, nv))``: hard rows every iterate keeps within
    ``closure_tolerance`` (module docstring). ``limits_first``: a joint at
    a bound that the step would push further out is dropped and the step
    solved again without it (measured on allegro_right's
    fingertips from one start: 0.89 -> 0.90 success). Returns
    :class:`IKResult` (numpy arrays).
    """
    if not isinstance(robot, Robot):
        raise InvalidInputError(f"robot: expected a finite_screw.Robot, got {type(robot).__name__}")
    model = robot.model
    p = _problem(robot, model, frame, target, fixed, position_weight, orientation_weight)
    _check_options(max_iterations, pos_tolerance, rot_tolerance, damping, lm_damping, lr, patience,
                   closure_tolerance, closure_iterations)
    compiled = resolve_backend(backend) == "numba"
    N, K, nq, nv = len(p.targets), len(p.frames), robot.nq, robot.nv
    lower, upper = np.asarray(model.lower, float), np.asarray(model.upper, float)
    q0 = _initial(q_init, restarts, N, nq, lower, upper, seed, neutral=model.neutral, one_dof=one_dof_mask(model))
    R = q0.shape[1]
    wrap = _wrappable(model)
    q = q0.reshape(N * R, nq).copy()
    if q_init is None:  # sampled starts hold the held joints at neutral
        q[:, p.held_q] = np.asarray(model.neutral, float)[p.held_q]
    q_held = q[:, p.held_q].copy()
    if respect_limits:
        q = _project(q, lower, upper, wrap)
        q[:, p.held_q] = q_held
    cfun = _closure_function(robot, closures)
    residual = np.zeros(N * R)
    if cfun is not None:
        q, residual, c, C = _assemble(model, q, cfun, p, q_held, closure_tolerance / 100, closure_iterations)
    err_pos, err_rot = np.full(N * R, np.inf), np.full(N * R, np.inf)
    frame_pos, frame_rot = np.full((N * R, K), np.inf), np.full((N * R, K), np.inf)
    conv_pos, conv_rot = np.zeros(N * R, bool), np.zeros(N * R, bool)
    iterations = np.zeros(N * R, np.int64)
    # The working set: the problems still running, compacted only when some leave (the
    # per-iteration cost at small batches is numpy's call overhead, not arithmetic).
    # (Measured: starting restarts only as earlier ones fail runs more passes at small
    # batches and is slower than running them all from the start.)
    active = np.arange(N * R)
    target_done = np.zeros(N, bool)
    tgt = active // R
    goal, qa, held_a, res_a = p.targets[tgt], q, q_held, residual
    its, best, stall = np.zeros(N * R, np.int64), np.full(N * R, np.inf), np.zeros(N * R, np.int64)
    while len(active):
        Js, Ts = zip(*(robot.jacobian_and_pose(qa, f, "local_world_aligned", backend=backend) for f in p.frames))
        J = Js[0][:, :p.rows] if K == 1 else np.concatenate([Jk[:, :p.rows] for Jk in Js], 1)
        e, ep, er = _frame_errors(np.stack(Ts, 1), goal, p.position_only)
        cp, cr = (ep < pos_tolerance).all(1), (er < rot_tolerance).all(1) | p.position_only
        conv = cp & cr & (res_a <= closure_tolerance)
        if cfun is not None and respect_limits:  # (the assembly's Newton steps are not clamped)
            conv &= ((qa >= lower) & (qa <= upper)).all(1)
        keep = ~conv & (its < max_iterations)
        if stop_at_first and conv.any():
            target_done[tgt[conv]] = True
            keep &= ~target_done[tgt]
        if patience is not None:
            total = ep.sum(1) + er.sum(1)
            improved = total < best
            best = np.where(improved, total, best)
            stall = np.where(improved, 0, stall + 1)
            keep &= stall <= patience
        if not keep.all():  # write back the problems that leave
            out = ~keep
            idx = active[out]
            q[idx], iterations[idx], residual[idx] = qa[out], its[out], res_a[out]
            frame_pos[idx], frame_rot[idx] = ep[out], er[out]
            err_pos[idx], err_rot[idx] = ep[out].max(1), er[out].max(1)
            conv_pos[idx], conv_rot[idx] = cp[out], cr[out]
            active, tgt, goal, qa, held_a, res_a = active[keep], tgt[keep], goal[keep], qa[keep], held_a[keep], \
                res_a[keep]
            its, best, stall, J, e = its[keep], best[keep], stall[keep], J[keep], e[keep]
        if len(active):
            Jf = _free(J, p.free_v)
            if cfun is None:
                step = dls_step(Jf, e, p.weight, damping, lm_damping, compiled)
                if limits_first and respect_limits:  # joints at a bound that the step pushes out: drop, solve again
                    step = _at_bounds(step, qa, Jf, e, p, lower, upper, damping, lm_damping, compiled)
            else:  # the task in the closures' null space (Jw P, e): its step lies in that space
                c, C = cfun(qa)
                step = dls_step(p.weight[:, None] * Jf @ _null_space(_free(C, p.free_v)), p.weight * e,
                             np.ones_like(p.weight), damping, lm_damping, compiled)
            qa = integrate(model, qa, lr * _widen(step, p.free_v, nv))
            if respect_limits:
                qa = _project(qa, lower, upper, wrap)
            qa[:, p.held_q] = held_a
            if cfun is not None:
                qa, res_a, _, _ = _assemble(model, qa, cfun, p, held_a, closure_tolerance / 100, closure_iterations)
            its += 1
    if cfun is not None:
        residual = np.linalg.norm(cfun(q)[0], axis=1)
    # the assembly's Newton steps are not clamped: a loop-closed q is checked against the limits
    limits = (lower, upper) if cfun is not None and respect_limits else None
    return _result(q, (N, R, K), conv_pos, conv_rot, err_pos, err_rot, iterations, frame_pos, frame_rot, residual,
                   closure_tolerance, limits)


# ---------------------------------------------------------------------------
# torch
# ---------------------------------------------------------------------------


def rotation_vector_torch(R):
    """Rotation vectors ``(..., 3)`` of rotation matrices ``(..., 3, 3)`` in
    torch ops (``_rotvec_far``'s Shepperd quaternion, ``w >= 0``): the
    rotation error of :func:`ik_step_torch` and of the drop-in's
    ``delta_pose``. No branching on values, so it compiles with
    ``fullgraph=True``."""
    import torch

    quat = quaternion_from_matrix_torch(R)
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

    e = torch.cat([p_target - T[:, :3, 3], rotation_vector_torch(R_target @ T[:, :3, :3].transpose(1, 2))], -1)
    Jw = weight[:, None] * J
    ew = weight * e
    lam = damping + lm_damping * (ew * ew).sum(-1)
    A = Jw @ Jw.transpose(1, 2) + lam[:, None, None] * torch.eye(6, dtype=J.dtype, device=J.device)
    dq = (Jw.transpose(1, 2) @ torch.linalg.solve(A, ew[..., None]))[..., 0]
    return dq, e


def solve_ik_torch(tr, frame, target, *, q_init=None, restarts: int = 8, max_iterations: int = 100,
                   pos_tolerance: float = 1e-3, rot_tolerance: float = 1e-2, damping: float = 1e-9,
                   lm_damping: float = 0.1, lr: float = 1.0, position_weight=1.0, orientation_weight=1.0,
                   stop_at_first: bool = True, patience: int | None = None, respect_limits: bool = True,
                   seed=None, fixed=None, closures=None, closure_tolerance: float = 1e-10,
                   closure_iterations: int = 20, limits_first: bool = False) -> IKResult:
    """:func:`solve_ik` on a :class:`~finite_screw.torch_backend.TorchRobot`:
    the same arguments, tensors of its dtype and device in and out; sampling
    uses ``torch.Generator().manual_seed(seed)`` when ``seed`` is given.
    ``closures`` are evaluated in float64 numpy (a callable gets and returns
    numpy arrays, as for :func:`solve_ik`)."""
    import torch

    from .torch_backend import TorchRobot

    if not isinstance(tr, TorchRobot):
        raise InvalidInputError(f"tr: expected a TorchRobot, got {type(tr).__name__}")
    model = tr.model
    t_np = target.detach().cpu().double().numpy() if torch.is_tensor(target) else target
    p = _problem(tr, model, frame, t_np, fixed, position_weight, orientation_weight)
    _check_options(max_iterations, pos_tolerance, rot_tolerance, damping, lm_damping, lr, patience,
                   closure_tolerance, closure_iterations)
    kw = dict(dtype=tr.dtype, device=tr.device)
    targets = torch.as_tensor(p.targets, **kw)
    N, K, nq, nv = len(p.targets), len(p.frames), tr.nq, tr.nv
    lower, upper = tr.lower, tr.upper
    one = torch.as_tensor(one_dof_mask(model), device=tr.device)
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
        q0 = torch.where(one & ~torch.as_tensor(p.held_q, device=tr.device), q0,
                         torch.as_tensor(np.asarray(model.neutral, float), **kw))
    else:
        q0 = torch.tensor(np.array(_initial(q_init.detach().cpu().numpy() if torch.is_tensor(q_init) else q_init,
                                            restarts, N, nq, None, None, None)), **kw)
    R = q0.shape[1]
    wrap = torch.as_tensor(_wrappable(model), device=tr.device)
    two_pi = 2 * math.pi
    zero = torch.zeros_like(lower)
    center = (torch.where(wrap, lower, zero) + torch.where(wrap, upper, zero)) / 2  # finite: no inf - inf
    held = torch.as_tensor(p.held_q, device=tr.device)
    free_v = None if p.free_v is None else torch.as_tensor(p.free_v, device=tr.device)

    def project(x):
        outside = ((x < lower) | (x > upper)) & wrap
        shifted = x - two_pi * torch.round((x - center) / two_pi)
        x = torch.where(outside & (shifted >= lower) & (shifted <= upper), shifted, x)
        return torch.clamp(x, lower, upper)

    q = q0.reshape(N * R, nq).clone()
    q_start = q.clone()
    if respect_limits:
        q = torch.where(held, q_start, project(q))
    cfun = _closure_function(Robot(model), closures)
    residual = torch.zeros(N * R, **kw)

    def assemble(x, rows):
        x_np, r = _assemble(model, x.detach().cpu().double().numpy().copy(), cfun, p,
                            q_start[rows][:, held].cpu().double().numpy(), closure_tolerance / 100,
                            closure_iterations)[:2]
        return torch.as_tensor(x_np, **kw), torch.as_tensor(r, **kw)

    if cfun is not None:
        q, residual = assemble(q, torch.arange(N * R, device=tr.device))
    weight = torch.as_tensor(p.weight, **kw)
    err_pos, err_rot = torch.full((N * R,), math.inf, **kw), torch.full((N * R,), math.inf, **kw)
    frame_pos, frame_rot = torch.full((N * R, K), math.inf, **kw), torch.full((N * R, K), math.inf, **kw)
    conv_pos = torch.zeros(N * R, dtype=torch.bool, device=tr.device)
    conv_rot = torch.zeros_like(conv_pos)
    iterations = torch.zeros(N * R, dtype=torch.long, device=tr.device)
    best = torch.full((N * R,), math.inf, **kw)
    stall = torch.zeros(N * R, dtype=torch.long, device=tr.device)
    target_of = torch.arange(N, device=tr.device).repeat_interleave(R)
    active = torch.arange(N * R, device=tr.device)
    with torch.no_grad():
        for it in range(max_iterations + 1):
            if not len(active):
                break
            qa = q[active]
            Js, Ts = zip(*(tr.jacobian_and_pose(qa, f, "local_world_aligned") for f in p.frames))
            J = torch.cat([Jk[:, :p.rows] for Jk in Js], 1)
            T = torch.stack(Ts, 1)
            goal = targets[target_of[active]]
            B = len(active)
            if p.position_only:
                e3 = goal - T[:, :, :3, 3]
                e, ep, er = e3.reshape(B, K * 3), e3.norm(dim=2), torch.zeros((B, K), **kw)
            else:
                rot = rotation_vector_torch(goal[:, :, :3, :3] @ T[:, :, :3, :3].transpose(-1, -2))
                e6 = torch.cat([goal[:, :, :3, 3] - T[:, :, :3, 3], rot], -1)
                e, ep, er = e6.reshape(B, K * 6), e6[..., :3].norm(dim=2), rot.norm(dim=2)
            frame_pos[active], frame_rot[active] = ep, er
            err_pos[active], err_rot[active] = ep.amax(1), er.amax(1)
            cp, cr = (ep < pos_tolerance).all(1), (er < rot_tolerance).all(1) | p.position_only
            conv_pos[active], conv_rot[active] = cp, cr
            conv = cp & cr & (residual[active] <= closure_tolerance)
            if cfun is not None and respect_limits:  # as solve_ik
                conv &= ((qa >= lower) & (qa <= upper)).all(1)
            keep = ~conv
            tgt = target_of[active]
            if stop_at_first:
                done = torch.zeros(N, dtype=torch.bool, device=tr.device)
                done[tgt[~keep]] = True
                keep &= ~done[tgt]
            if patience is not None:
                total = ep.sum(1) + er.sum(1)
                improved = total < best[active]
                best[active] = torch.where(improved, total, best[active])
                stall[active] = torch.where(improved, torch.zeros_like(stall[active]), stall[active] + 1)
                keep &= stall[active] <= patience
            if it == max_iterations:
                break
            active, J, e = active[keep], J[keep], e[keep]
            if not len(active):
                break
            Jw = weight[:, None] * (J if free_v is None else J[:, :, free_v])
            if cfun is not None:
                C = _free(cfun(q[active].cpu().double().numpy())[1], p.free_v)
                Jw = Jw @ torch.as_tensor(_null_space(C), **kw)
            step = dls_step_torch(Jw, weight * e, damping, lm_damping)
            if limits_first and respect_limits and cfun is None and len(p.bound_q):
                bq, bv = torch.as_tensor(p.bound_q, device=tr.device), torch.as_tensor(p.bound_v, device=tr.device)
                x = q[active][:, bq]
                lo_b, hi_b = x <= lower[bq], x >= upper[bq]
                blocked = torch.zeros_like(lo_b)
                for _ in range(_BOUND_ROUNDS):  # as _at_bounds
                    d = step[:, bv]
                    more = ((lo_b & (d < 0)) | (hi_b & (d > 0))) & ~blocked
                    if not bool(more.any()):
                        break
                    blocked |= more
                    mask = torch.ones((len(active), Jw.shape[2]), **kw)
                    mask[:, bv] = (~blocked).to(mask.dtype)
                    again = more.any(1)
                    step = torch.where(again[:, None], dls_step_torch(Jw * mask[:, None, :], weight * e, damping,
                                                                  lm_damping) * mask, step)
            if free_v is not None:
                step = torch.zeros((len(active), nv), **kw).index_copy_(1, free_v, step)
            qa = integrate_torch(model, q[active], lr * step)
            if respect_limits:
                qa = project(qa)
            qa = torch.where(held, q_start[active], qa)
            if cfun is not None:
                qa, residual[active] = assemble(qa, active)
            q[active] = qa
            iterations[active] += 1
    if cfun is not None:
        residual = torch.as_tensor(np.linalg.norm(cfun(q.cpu().double().numpy())[0], axis=1), **kw)
    # the assembly's Newton steps are not clamped: a loop-closed q is checked against the limits
    limits = (lower, upper) if cfun is not None and respect_limits else None
    return _result(q, (N, R, K), conv_pos, conv_rot, err_pos, err_rot, iterations, frame_pos, frame_rot, residual,
                   closure_tolerance, limits)
