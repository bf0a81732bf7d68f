"""Assembly (closing the loops) and the loop-closed Jacobian (docs/mechanisms.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import JointNotFoundError
from . import compiled as _compiled
from .loops import _as_closures, _batch, _buffer, _evaluate, _workspaces, integrate, n_rows


# ---------------------------------------------------------------------- assembly


def held_columns(robot, hold) -> np.ndarray:
    """Boolean ``(nv,)``: the velocity columns of the joints named in ``hold``."""
    mask = np.zeros(robot.nv, dtype=bool)
    if hold is None:
        return mask
    if isinstance(hold, str):
        hold = (hold,)
    by_name = {j.name: j for j in robot.joints}
    for name in hold:
        if name not in by_name:
            raise JointNotFoundError(name, robot.joint_names)
        mask[by_name[name].v_slice] = True
    return mask


def _default_hold(robot, hold):
    if hold is not None:
        return hold
    return tuple(getattr(robot, "actuated", None) or ())


@dataclasses.dataclass(frozen=True)
class AssemblyResult:
    """``q (..., nq)``; ``converged (...)`` (every row within ``tol``);
    ``residual (..., m)`` at ``q``; ``error (...)`` its largest magnitude;
    ``iterations (...)``; ``rank (...)`` the rank of the closure Jacobian's
    free columns at ``q``; ``hold``: the held joints."""

    q: np.ndarray
    converged: np.ndarray
    residual: np.ndarray
    error: np.ndarray
    iterations: np.ndarray
    rank: np.ndarray
    hold: tuple[str, ...]


#: Singular values below this fraction of the largest count as zero (rank, steps).
RANK_RTOL = 1e-9


#: The least damping, relative to the largest diagonal entry of the normal matrix.
DAMPING_FLOOR = 1e-12


def _damped_step(J, r, lam, work=None):
    """The damped least-squares, minimum-norm step ``-J^T (J J^T + l I)^-1 r``, per batch
    element, solved in the smaller of its two equal forms (``(J^T J + l I)^-1 J^T r`` when
    ``J`` has no more columns than rows). ``l = max(lam, DAMPING_FLOOR) * max diag``:
    relative, so redundant rows (a planar loop closed by a 3-row point) or idle columns
    (a rod's spin) leave the normal matrix regular and the step bounded."""
    B, m, n = J.shape
    Jt = np.swapaxes(J, -1, -2)
    k = min(m, n)
    G = np.empty((B, k, k)) if work is None else _buffer(work, "G", (B, k, k))
    if n <= m:
        np.matmul(Jt, J, out=G)
        rhs = np.einsum("bnm,bm->bn", Jt, r)
    else:
        np.matmul(J, Jt, out=G)
        rhs = r
    d = np.einsum("bii->bi", G)  # a writeable view of the diagonals
    l_eff = np.maximum(lam, DAMPING_FLOOR) * np.maximum(d.max(-1), 1e-300)
    d += l_eff[:, None]
    if _compiled.in_use() and n > m:  # the solve and -J^T x in one compiled pass
        out = np.empty((B, n))
        bad = np.zeros(B, dtype=np.bool_)
        _compiled.spd_solve_wide()(G, np.ascontiguousarray(rhs), np.ascontiguousarray(J), out, bad)
        if bad.any():  # a pivot lost to rounding: LU decides
            x = np.linalg.solve(G[bad], rhs[bad][..., None])[..., 0]
            out[bad] = -np.einsum("bnm,bm->bn", Jt[bad], x)
        return out
    if _compiled.in_use():
        x = np.empty((B, k))
        bad = np.zeros(B, dtype=np.bool_)
        _compiled.kernels()[0](G, np.ascontiguousarray(rhs), x, bad)
        if bad.any():  # a pivot lost to rounding: LU decides
            x[bad] = np.linalg.solve(G[bad], rhs[bad][..., None])[..., 0]
    else:
        x = np.linalg.solve(G, rhs[..., None])[..., 0]
    return -x if n <= m else -np.einsum("bnm,bm->bn", Jt, x)


def _rank(J):
    """The numerical rank of each ``(..., m, n)`` matrix: singular values above ``RANK_RTOL``
    times the largest. Certified full first from the smaller Gram matrix ``G`` and its
    inverse (several times cheaper than an SVD): ``|G|_F |G^-1|_F < 1e12`` bounds the
    condition number of ``J`` by 1e6, far from ``1 / RANK_RTOL``, rounding included;
    the SVD decides the rest."""
    m, n = J.shape[-2:]
    if m == 0 or n == 0:
        return np.zeros(J.shape[:-2], dtype=int)
    batch = J.shape[:-2]
    Jb = J.reshape((-1, m, n))
    Jt = np.swapaxes(Jb, -1, -2)
    G = Jb @ Jt if m <= n else Jt @ Jb
    rank = np.full(Jb.shape[0], min(m, n))
    if _compiled.in_use():
        bound = np.empty(Jb.shape[0])
        _compiled.kernels()[1](np.ascontiguousarray(G), bound)
        unsure = ~(bound < 1e12)
    else:
        try:  # cond(G) <= |G|_F |G^-1|_F: below 1e12, cond(J) < 1e6, full rank beyond doubt
            bound = np.linalg.norm(G, axis=(-2, -1)) * np.linalg.norm(np.linalg.inv(G), axis=(-2, -1))
            unsure = ~(bound < 1e12)
        except np.linalg.LinAlgError:  # an exactly singular G somewhere: the SVD decides all
            unsure = np.ones(Jb.shape[0], dtype=bool)
    if unsure.any():
        s = np.linalg.svd(Jb[unsure], compute_uv=False)
        rank[unsure] = (s > RANK_RTOL * np.maximum(s[..., :1], 1e-300)).sum(-1)
    return rank.reshape(batch)


def assemble(robot, closures, q, hold=None, *, tol: float = 1e-12, max_iterations: int = 100,
             max_step: float = 0.25, damping: float = 1e-6) -> AssemblyResult:
    """Close every loop from ``q (..., nq)`` while the ``hold`` joints keep their values.

    Levenberg-Marquardt on the free velocity columns (all but the held
    joints'): the step is the damped minimum-norm least-squares solution of
    ``J_free dv = -r`` (:func:`_damped_step`; redundant rows, as in a planar
    loop closed by a 3-row point, and idle columns cost nothing), scaled so
    that no velocity component exceeds ``max_step`` (no joint turns or slides
    by more than that in one step, so a warm start stays on its branch; a cap
    on the step's norm would also shorten the steps of a mechanism with many
    joints, each moving little), and taken
    only if it lowers ``|r|``; otherwise the damping
    grows tenfold and the step is retried. Each configuration stops when
    every row is within ``tol``, when its damping exceeds 1e8 (no descent: a
    singular or infeasible configuration) or after ``max_iterations``.
    Nothing raises for an infeasible target: it returns ``converged=False``
    with its residual. Joint ranges are not enforced.
    """
    closures = _as_closures(closures)
    hold = _default_hold(robot, hold)
    held = held_columns(robot, hold)
    free = ~held
    qb, shape = _batch(robot, q)
    qb = qb.copy()
    B = qb.shape[0]
    m = n_rows(closures)
    held_q = np.array([i for j in robot.joints if held[j.v_index] for i in range(j.q_index, j.q_index + j.nq)],
                      dtype=int)
    iterations = np.zeros(B, dtype=int)
    lam = np.full(B, float(damping))  # relative to the normal matrix's scale
    # Two workspaces: the accepted iterate's arrays live in one while a trial fills the other.
    work, spare = _workspaces()
    r, J = _evaluate(robot, closures, qb, True, free, work)  # the free columns only
    err = np.abs(r).max(-1) if m else np.zeros(B)
    cost = np.sum(r * r, -1)
    active = (err > tol) & bool(free.any())  # with every joint held there is nothing to move
    for _ in range(max_iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        every = idx.size == B  # no copies while every configuration is still moving
        q_idx = qb if every else qb[idx]
        dvf = _damped_step(J if every else J[idx], r if every else r[idx], lam[idx], spare)
        norm = np.abs(dvf).max(-1, initial=0.0)  # the largest joint move: what keeps a branch
        dvf *= np.minimum(1.0, max_step / np.maximum(norm, 1e-300))[:, None]
        dv = np.zeros((idx.size, robot.nv))
        dv[:, free] = dvf
        q_try = integrate(robot, q_idx, dv)
        q_try[:, held_q] = q_idx[:, held_q]  # held joints keep their values bit for bit
        r_try, J_try = _evaluate(robot, closures, q_try, True, free, spare)
        cost_try = np.sum(r_try * r_try, -1)
        ok = np.isfinite(cost_try) & (cost_try < cost[idx])
        acc = idx[ok]
        if every and ok.all():  # take the new arrays whole, and swap the workspaces
            qb, r, J, cost = q_try, r_try, J_try, cost_try
            work, spare = spare, work
        else:
            qb[acc], r[acc], J[acc], cost[acc] = q_try[ok], r_try[ok], J_try[ok], cost_try[ok]
        lam[acc] = np.maximum(lam[acc] / 10, 1e-15)
        lam[idx[~ok]] *= 10
        iterations[idx] += 1
        err[acc] = np.abs(r[acc]).max(-1)
        active = (err > tol) & (lam < 1e8)
    converged = err <= tol
    rank = _rank(J)
    return AssemblyResult(
        q=qb.reshape(shape + (robot.nq,)), converged=converged.reshape(shape),
        residual=r.copy().reshape(shape + (m,)), error=err.reshape(shape), iterations=iterations.reshape(shape),
        rank=rank.reshape(shape), hold=tuple(hold) if not isinstance(hold, str) else (hold,))


# ---------------------------------------------------------------------- loop-closed Jacobian


@dataclasses.dataclass(frozen=True)
class ClosedLoopJacobian:
    """``jacobian (..., 6, n_held)``: the frame's twist (rows ``(v; w)`` in
    ``reference``) per unit velocity of the held columns, the free joints
    following on the loops' minimum-norm solution. ``singular (...)``: where
    that is not a function of the held velocities: ``unsolvable`` (the loops
    do not let the held joints move independently: ``rank [Jc_free Jc_held]
    > rank Jc_free``) or ``uncontrolled`` (a free motion that keeps the loops
    closed moves the frame with the held joints still). ``rank (...)``: rank
    of ``Jc_free``. Unpacks as ``J, singular``."""

    jacobian: np.ndarray
    singular: np.ndarray
    unsolvable: np.ndarray
    uncontrolled: np.ndarray
    rank: np.ndarray
    hold: tuple[str, ...]

    def __iter__(self):
        return iter((self.jacobian, self.singular))


def closed_loop_jacobian(robot, closures, q, frame, reference: str = "world", hold=None) -> ClosedLoopJacobian:
    """The frame's Jacobian with respect to the held joints' velocities at an
    assembled ``q`` (implicit function theorem on the closure Jacobian):
    ``dv_free = -pinv(Jc_free) Jc_held dv_held`` and ``J = J_held + J_free
    (-pinv(Jc_free) Jc_held)``. Columns follow the held joints' velocity
    columns in the Robot's order. Never NaN: at a singular configuration the
    minimum-norm value is returned and ``singular`` is set."""
    closures = _as_closures(closures)
    hold = _default_hold(robot, hold)
    held = held_columns(robot, hold)
    free = ~held
    qb, shape = _batch(robot, q)
    _, Jc = _evaluate(robot, closures, qb, True)
    Jf = robot.jacobian(qb, frame, reference)
    Jc_free, Jc_held = Jc[:, :, free], Jc[:, :, held]
    B = qb.shape[0]
    nf = int(free.sum())
    if Jc.shape[1] and nf:
        U, s, Vt = np.linalg.svd(Jc_free, full_matrices=True)
        smax = np.maximum(s[:, :1], 1e-300)
        keep = s > RANK_RTOL * smax
        rank = keep.sum(-1)
        inv_s = np.where(keep, 1 / np.where(keep, s, 1), 0.0)
        k = s.shape[1]
        pinv = np.einsum("bkn,bk,bmk->bnm", Vt[:, :k], inv_s, U[:, :, :k])
        X = -pinv @ Jc_held  # (B, nf, nh)
        rank_all = _rank(np.concatenate([Jc_free, Jc_held], -1))
        unsolvable = rank_all > rank
        # The null space of Jc_free: rows of Vt beyond the rank.
        idx = np.arange(nf)[None, :] >= rank[:, None]
        N = np.swapaxes(Vt, -1, -2) * idx[:, None, :]
        moved = np.linalg.norm(Jf[:, :, free] @ N, axis=(-2, -1))
        scale = np.maximum(np.linalg.norm(Jf, axis=(-2, -1)), 1e-300)
        uncontrolled = moved > 1e-7 * scale
    else:
        X = np.zeros((B, nf, int(held.sum())))
        rank = np.zeros(B, dtype=int)
        unsolvable = np.zeros(B, dtype=bool) if not Jc.shape[1] else _rank(Jc_held) > 0
        uncontrolled = np.zeros(B, dtype=bool)
    J = Jf[:, :, held] + Jf[:, :, free] @ X
    singular = unsolvable | uncontrolled
    nh = int(held.sum())
    return ClosedLoopJacobian(J.reshape(shape + (6, nh)), singular.reshape(shape), unsolvable.reshape(shape),
                              uncontrolled.reshape(shape), rank.reshape(shape),
                              tuple(hold) if not isinstance(hold, str) else (hold,))


