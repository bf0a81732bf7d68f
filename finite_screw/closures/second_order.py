"""Second order on closed loops: the closure Jacobian's rate and loop-closed accelerations.

Along a motion ``q(t)`` with velocity ``v`` (the Robot's velocity
coordinates) and acceleration ``a = v-dot``, the loop equations stay at zero
when ``Jc v = 0`` and ``Jc a + Jc-dot v = 0``. :func:`closure_jacobian_time_variation`
gives ``Jc-dot`` row by row, from the frames' Jacobians and their rates
(``Robot.jacobian_time_variation``, docs/second_order.md); :func:`closed_loop_acceleration`
solves for the free joints' velocities and accelerations from the held
ones', and returns the frame's acceleration (docs/mechanisms.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InvalidInputError
from .assembly import RANK_RTOL, _default_hold, held_columns
from .loops import _as_closures, _batch, _evaluate, _joint_info, _skew, _so3_log, n_rows

__all__ = ["ClosedLoopMotion", "closed_loop_acceleration", "closure_jacobian_time_variation"]


def _cross_rows(x, M):
    """``x^T M`` per batch element: ``(B, 3) x (B, 3, n) -> (B, n)``."""
    return np.einsum("bi,bin->bn", x, M)


def _rate(robot, closures, q, v):
    """``(Jc (B, m, nv), Jc-dot (B, m, nv))`` at ``q (B, nq)``, ``v (B, nv)``."""
    closures = _as_closures(closures)
    B = q.shape[0]
    m = n_rows(closures)
    J = np.zeros((B, m, robot.nv))
    Jd = np.zeros((B, m, robot.nv))
    cache = {}

    def frame(name):
        if name not in cache:
            Jf, T = robot.jacobian_and_pose(q, name, "world")
            cache[name] = (Jf, robot.jacobian_time_variation(q, v, name, "world"), T)
        return cache[name]

    row = 0
    for c in closures:
        if c.kind == "coupling":
            j1 = _joint_info(robot, c.joints[0], c)
            J[:, row, j1.v_index] = 1.0
            if len(c.joints) == 2:
                j2 = _joint_info(robot, c.joints[1], c)
                x = q[:, j2.q_index] - c.q_ref[1]
                d1 = sum(k * ck * x ** (k - 1) for k, ck in enumerate(c.polycoef) if k >= 1)
                d2 = sum(k * (k - 1) * ck * x ** (k - 2) for k, ck in enumerate(c.polycoef) if k >= 2)
                J[:, row, j2.v_index] -= d1
                Jd[:, row, j2.v_index] -= d2 * v[:, j2.v_index]
            row += 1
            continue
        Ja, Jda, Ta = frame(c.frame_a)
        Jb, Jdb, Tb = frame(c.frame_b)
        Aa, Ab = Ta @ c.offset_a, Tb @ c.offset_b
        pa, pb = Aa[:, :3, 3], Ab[:, :3, 3]
        Ra, Rb = Aa[:, :3, :3], Ab[:, :3, :3]
        # Anchor points' velocity Jacobians (v - p x w) and their rates
        # d/dt (Jv - [p] Jw) = Jv-dot - [p-dot] Jw - [p] Jw-dot.
        Jpa, Jpb = Ja[:, :3] - _skew(pa) @ Ja[:, 3:], Jb[:, :3] - _skew(pb) @ Jb[:, 3:]
        dpa, dpb = np.einsum("bin,bn->bi", Jpa, v), np.einsum("bin,bn->bi", Jpb, v)
        Jdpa = Jda[:, :3] - _skew(dpa) @ Ja[:, 3:] - _skew(pa) @ Jda[:, 3:]
        Jdpb = Jdb[:, :3] - _skew(dpb) @ Jb[:, 3:] - _skew(pb) @ Jdb[:, 3:]
        Jp, Jdp = Jpa - Jpb, Jdpa - Jdpb
        Jw, Jdw = Ja[:, 3:] - Jb[:, 3:], Jda[:, 3:] - Jdb[:, 3:]
        wa, wb = np.einsum("bin,bn->bi", Ja[:, 3:], v), np.einsum("bin,bn->bi", Jb[:, 3:], v)
        jt = c.joint_type if c.kind == "joint" else ("fixed" if c.kind == "pose" else "ball")
        k = row
        if jt == "prismatic":
            d, dd = pa - pb, dpa - dpb
            for axis in (0, 1):
                e = Ra[:, :, axis]
                de = np.cross(wa, e)
                ed = np.cross(e, d)
                J[:, k] = _cross_rows(e, Jp) + _cross_rows(ed, Ja[:, 3:])
                Jd[:, k] = (_cross_rows(de, Jp) + _cross_rows(e, Jdp)
                            + _cross_rows(np.cross(de, d) + np.cross(e, dd), Ja[:, 3:]) + _cross_rows(ed, Jda[:, 3:]))
                k += 1
        else:
            J[:, k:k + 3], Jd[:, k:k + 3] = Jp, Jdp
            k += 3
        if jt in ("fixed", "prismatic"):
            phi = _so3_log(np.swapaxes(Rb, -1, -2) @ Ra)
            if np.abs(phi).max(initial=0.0) > 1e-6:
                raise InvalidInputError(f"closure {c.name!r}: the rate of a pose row is given at assembled "
                                        f"configurations (rotation error {np.abs(phi).max():.2g} rad); assemble first")
            # At phi = 0 the row is Ra^T Jw (Jr^-1 = I), and d/dt Jr^-1 = [phi-dot] / 2 there.
            RaT = np.swapaxes(Ra, -1, -2)
            dphi = np.einsum("bij,bj->bi", RaT, wa - wb)
            M = RaT
            dM = 0.5 * _skew(dphi) @ RaT - RaT @ _skew(wa)
            J[:, k:k + 3] = M @ Jw
            Jd[:, k:k + 3] = dM @ Jw + M @ Jdw
        elif jt in ("revolute", "continuous", "universal"):
            pairs = ((2, 0), (2, 1)) if jt != "universal" else ((0, 1),)
            for i, (ua, vb) in enumerate(pairs):
                u, w = Ra[:, :, ua], Rb[:, :, vb]
                uw = np.cross(u, w)
                duw = np.cross(np.cross(wa, u), w) + np.cross(u, np.cross(wb, w))
                J[:, k + i] = _cross_rows(uw, Jw)
                Jd[:, k + i] = _cross_rows(duw, Jw) + _cross_rows(uw, Jdw)
        row += c.rows
    return J, Jd


def closure_jacobian_time_variation(robot, closures, q, v) -> np.ndarray:
    """``Jc-dot = d/dt Jc(q(t))`` at velocity ``v (..., nv)``, ``(..., m, nv)``: the closures'
    second derivative along the motion is ``Jc a + Jc-dot v``. Pose and prismatic rows
    are given at assembled configurations (rotation error under 1e-6 rad)."""
    qb, shape = _batch(robot, q)
    v = np.asarray(v, dtype=np.float64)
    vb = np.broadcast_to(v, shape + (robot.nv,)).reshape(-1, robot.nv)
    if not np.all(np.isfinite(vb)):
        raise InvalidInputError("v: non-finite entries")
    _, Jd = _rate(robot, closures, qb, vb)
    return Jd.reshape(shape + Jd.shape[-2:])


@dataclasses.dataclass(frozen=True)
class ClosedLoopMotion:
    """``v``, ``a (..., nv)``: every joint's velocity and acceleration (the free ones on the
    loops' minimum-norm solution); ``acceleration (..., 6)``: the frame's
    (``Robot.frame_acceleration``, rows ``(linear; angular)``); ``velocity (..., 6)``;
    ``singular (...)``: the free joints cannot follow (``rank [Jc_free Jc_held] > rank Jc_free``)."""

    v: np.ndarray
    a: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    singular: np.ndarray


def _min_norm_solve(A, b):
    """``pinv(A) b`` per batch element, singular values under RANK_RTOL of the largest cut."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > RANK_RTOL * np.maximum(s[:, :1], 1e-300)
    inv = np.where(keep, 1 / np.where(keep, s, 1), 0.0)
    return np.einsum("bkn,bk->bn", Vt, inv * np.einsum("bmk,bm->bk", U, b)), keep.sum(-1)


def closed_loop_acceleration(robot, closures, q, v_held, a_held, frame, reference: str = "world",
                             hold=None, classical: bool = False) -> ClosedLoopMotion:
    """The frame's velocity and acceleration at an assembled ``q`` when the held joints move
    at ``v_held`` with ``a_held`` (``(..., n_held)``, the held velocity columns in the
    Robot's order): ``v_free = -pinv(Jc_free) Jc_held v_held`` and
    ``a_free = -pinv(Jc_free) (Jc_held a_held + Jc-dot v)``. ``reference`` and
    ``classical`` as in ``Robot.frame_acceleration``."""
    closures = _as_closures(closures)
    hold = _default_hold(robot, hold)
    held = held_columns(robot, hold)
    free = ~held
    qb, shape = _batch(robot, q)
    B, nh = qb.shape[0], int(held.sum())
    vh = np.broadcast_to(np.asarray(v_held, dtype=np.float64), shape + (nh,)).reshape(B, nh)
    ah = np.broadcast_to(np.asarray(a_held, dtype=np.float64), shape + (nh,)).reshape(B, nh)
    _, Jc = _evaluate(robot, closures, qb, True)
    Jf, Jh = Jc[:, :, free], Jc[:, :, held]
    v = np.zeros((B, robot.nv))
    v[:, held] = vh
    vf, rank = _min_norm_solve(Jf, -np.einsum("bmn,bn->bm", Jh, vh))
    v[:, free] = vf
    _, Jd = _rate(robot, closures, qb, v)
    a = np.zeros((B, robot.nv))
    a[:, held] = ah
    rhs = -(np.einsum("bmn,bn->bm", Jh, ah) + np.einsum("bmn,bn->bm", Jd, v))
    af, _ = _min_norm_solve(Jf, rhs)
    a[:, free] = af
    s_all = np.linalg.svd(Jc, compute_uv=False)
    rank_all = (s_all > RANK_RTOL * np.maximum(s_all[:, :1], 1e-300)).sum(-1)
    singular = rank_all > rank
    vel = np.einsum("bin,bn->bi", robot.jacobian(qb, frame, reference), v)
    acc = robot.frame_acceleration(qb, v, a, frame, reference, classical)
    return ClosedLoopMotion(v.reshape(shape + (robot.nv,)), a.reshape(shape + (robot.nv,)),
                            vel.reshape(shape + (6,)), acc.reshape(shape + (6,)), singular.reshape(shape))
