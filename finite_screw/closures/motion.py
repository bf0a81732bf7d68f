"""Mobility and finite motion of a mechanism (docs/mechanisms.md, paper Eq. 3, 24-25)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import InvalidInputError
from ..screw import FiniteScrew
from .assembly import RANK_RTOL, _default_hold, _rank, assemble, closed_loop_jacobian, held_columns
from .loops import _as_closures, _skew, closure_jacobian, integrate


# ---------------------------------------------------------------------- mobility


@dataclasses.dataclass(frozen=True)
class Mobility:
    """The mobility of a mechanism at ``q`` (one configuration).

    ``instantaneous``: ``nv - rank Jc`` (every velocity that keeps the loops
    closed to first order, idle ones included); ``gruebler``: the
    Chebychev-Gruebler-Kutzbach count ``6 (bodies - 1) - sum (6 - f)`` over
    the tree's joints and the closures (a closure of ``r`` rows counts as a
    joint of ``6 - r`` freedoms); ``bodies``, ``rows``, ``rank``; ``idle``:
    the dimension of the closed-loop velocities that move no point at which
    bodies are jointed (and no frame of a body jointed at fewer than two
    distinct points: joint centres, hinge axis points, child frame origins,
    closure anchors), e.g. a rod's spin between two ball joints;
    ``idle_joints``: ``{joint: count}`` of idle directions confined to one
    joint's velocities, the rest under ``"joint+joint..."`` (the joints they
    move: a rod's spin with the counter-turn of the ball joint at its end);
    ``idle_basis (nv, idle)``; ``effective``:
    ``instantaneous - idle``; ``singular``: the rank of ``Jc`` at ``q`` is
    below its rank at assembled configurations nearby.
    """

    instantaneous: int
    gruebler: int
    bodies: int
    rows: int
    rank: int
    idle: int
    idle_joints: dict
    idle_basis: np.ndarray
    effective: int
    singular: bool


def _null_space(A, rtol=RANK_RTOL):
    """An orthonormal basis of A's null space, ``(n, k)``."""
    n = A.shape[-1]
    if A.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(A, full_matrices=True)
    r = int((s > rtol * max(s[0] if s.size else 0.0, 1e-300)).sum())
    return Vt[r:].T


def _rigid_groups(robot):
    """frame -> the frame of its rigid body (through fixed joints), and that body's moving joint."""
    tree = robot.tree
    moving = set(robot.joint_names) | set(getattr(robot, "mimic", {}) or ())
    group = {}
    for f in robot.frame_names:
        g = f
        while True:
            parent, joint = tree[g]
            if parent is None or joint in moving:
                break
            g = parent
        group[f] = g
    return group


def _joint_centres(robot, q):
    """``joint -> function(child origin) -> the joint's point``: a ball joint's centre,
    a hinge's axis point nearest the child frame's origin (both from the joint screws
    ``(w; v)``, ``v = c x w``), else the child frame's origin (slides, floating and
    planar joints, mimic leaders whose column carries their followers)."""
    S = robot.joint_screws(q)  # (nv, 6), (w; v) in world axes
    led = {m[0] for m in (getattr(robot, "mimic", {}) or {}).values()}
    out = {}
    for j in robot.joints:
        cols = S[j.v_slice]
        if j.name in led:
            continue
        if j.type in ("revolute", "continuous"):
            w, v = cols[0, :3], cols[0, 3:]
            r0 = np.cross(w, v) / (w @ w)
            out[j.name] = (lambda x, r0=r0, w=w: r0 + ((x - r0) @ w) / (w @ w) * w)
        elif j.type == "ball":
            A = np.concatenate([_skew(c[:3]) for c in cols])  # [w_i] c = -v_i
            c = np.linalg.lstsq(A, -np.concatenate([c[3:] for c in cols]), rcond=None)[0]
            out[j.name] = (lambda x, c=c: c)
    return out


def _point_jacobians(robot, closures, q):
    """``{body: [J_point (3, nv), ...]}``: the velocity Jacobians of the points at which each
    moving rigid body is jointed: each moving joint's point (:func:`_joint_centres`) on
    both its bodies, the child frame's origin on the child, and the closure anchors; a body
    whose points all coincide gives its whole twist instead."""
    group = _rigid_groups(robot)
    tree = robot.tree
    moving = set(robot.joint_names) | set(getattr(robot, "mimic", {}) or ())
    centres = _joint_centres(robot, q)
    points = {}
    T_all = robot.forward_kinematics(q)
    index = {f: i for i, f in enumerate(robot.frame_names)}
    for f in robot.frame_names:
        parent, joint = tree[f]
        if parent is not None and joint in moving:
            origin = T_all[index[f], :3, 3]
            centre = centres[joint](origin) if joint in centres else origin
            points.setdefault(group[f], []).extend([origin, centre])
            points.setdefault(group[parent], []).append(centre)
    for c in closures:
        if c.kind == "coupling":
            continue
        for fr, off in ((c.frame_a, c.offset_a), (c.frame_b, c.offset_b)):
            points.setdefault(group[fr], []).append((T_all[index[fr]] @ off)[:3, 3])
    root = group[robot.frame_names[0]]
    out = {}
    for body, pts in points.items():
        if body == root:
            continue
        J = robot.jacobian(q, body, "world")
        P = np.array(pts)
        distinct = np.linalg.norm(P - P[0], axis=-1).max() > 1e-9
        if not distinct:
            out[body] = [J]
        else:
            out[body] = [J[:3] - _skew(p) @ J[3:] for p in P]
    return out


def mobility(robot, closures, q, frames=None) -> Mobility:
    """The mobility of the mechanism at one assembled configuration ``q (nq,)``.

    ``frames``: where given, the frames of interest (their full twists)
    replace the default rule for idle motions (see :class:`Mobility`).
    """
    closures = _as_closures(closures)
    q = robot.check_q(q)
    if q.ndim != 1:
        raise InvalidInputError(f"q: mobility takes one configuration (nq,), got shape {q.shape}")
    Jc = closure_jacobian(robot, closures, q)
    m = Jc.shape[0]
    rank = int(_rank(Jc[None])[0]) if m else 0
    N = _null_space(Jc)  # closed-loop velocities
    if frames is not None:
        blocks = [robot.jacobian(q, f, "world") for f in ([frames] if isinstance(frames, str) else frames)]
    else:
        blocks = [J for Js in _point_jacobians(robot, closures, q).values() for J in Js]
    if N.shape[1] and blocks:
        A = np.concatenate(blocks, 0) @ N
        scale = max(np.abs(np.concatenate(blocks, 0)).max(), 1e-300)
        idle_c = _null_space(A / scale, 1e-8)
        idle_basis = N @ idle_c
    else:
        idle_basis = N
    idle = idle_basis.shape[1]
    idle_joints = {}
    local = []  # idle directions confined to one joint's velocities
    for j in robot.joints:
        outside = np.ones(robot.nv, dtype=bool)
        outside[j.v_slice] = False
        if idle:
            C = _null_space(idle_basis[outside], 1e-8)
            if C.shape[1]:
                idle_joints[j.name] = C.shape[1]
                local.append(idle_basis @ C)
    if idle and sum(idle_joints.values()) < idle:
        # The rest (e.g. a rod's spin with the counter-turn of the ball joint at its end):
        # named by the joints that the remaining directions move, "a+b".
        P = idle_basis
        if local:
            L = np.concatenate(local, 1)
            P = P - L @ np.linalg.pinv(L) @ P  # the idle directions not spanned by the local ones
        U, sv, _ = np.linalg.svd(P, full_matrices=False)
        for k in range(int((sv > 1e-8).sum())):
            names = [j.name for j in robot.joints if np.linalg.norm(U[j.v_slice, k]) > 1e-8]
            key = "+".join(names)
            idle_joints[key] = idle_joints.get(key, 0) + 1
    # Gruebler: each moving tree joint adds a body; sum(6 - f) over tree joints and closures.
    n_tree = len(robot.joints)
    gruebler = 6 * n_tree - sum(6 - j.nv for j in robot.joints) - sum(c.rows for c in closures)
    singular = False
    if m and N.shape[1]:
        rng = np.random.default_rng(0)
        ranks = []
        for _ in range(3):  # nearby assembled configurations along the closed-loop velocities
            d = N @ rng.normal(size=N.shape[1])
            qn = integrate(robot, q, 1e-3 * d / np.linalg.norm(d))
            A_ = assemble(robot, closures, qn, hold=(), tol=1e-13)
            if A_.converged:
                ranks.append(int(_rank(closure_jacobian(robot, closures, A_.q)[None])[0]))
        singular = bool(ranks) and rank < max(ranks)
    return Mobility(instantaneous=robot.nv - rank, gruebler=gruebler, bodies=n_tree + 1, rows=m, rank=rank,
                    idle=idle, idle_joints=idle_joints, idle_basis=idle_basis, effective=robot.nv - rank - idle,
                    singular=singular)


# ---------------------------------------------------------------------- finite motion


@dataclasses.dataclass(frozen=True)
class FiniteMotion:
    """The finite motions of ``frame`` from its pose at ``q0`` (docs/mechanisms.md).

    ``screws (K', 6)``: the Eq. 3 quasi-vectors ``(a; b)`` of ``T(q) T(q0)^-1``
    (the displacement taking the q0 pose to the q pose, fixed frame) of the
    samples that assembled (a half-turn, where Eq. 3 is infinite, is left out
    too); ``q (K, nq)`` every sample's configuration; ``singular_values``;
    ``rank``: the dimension of the screws' span (singular values above
    ``rtol`` times the largest); ``rotation_rank``: that of their ``a``
    parts; ``translation_rank = rank - rotation_rank`` (pure translations in
    the span); ``twists (6, k)``: the instantaneous twists ``(w; v)`` (world)
    that keep the loops closed at q0; ``instantaneous_rank``;
    ``twists_in_span``/``screws_in_twists``: whether each space lies in the
    other (equal when both hold). ``converged``: every sample assembled.
    """

    screws: np.ndarray
    q: np.ndarray
    singular_values: np.ndarray
    rank: int
    rotation_rank: int
    translation_rank: int
    twists: np.ndarray
    instantaneous_rank: int
    twists_in_span: bool
    screws_in_twists: bool
    converged: bool
    rtol: float


def _span_rank(X, rtol):
    if X.shape[0] == 0:
        return 0, np.zeros(0)
    s = np.linalg.svd(X, compute_uv=False)
    return int((s > rtol * max(s[0], 1e-300)).sum()), s


def _contains(A_rows, B_rows, rtol):
    """span(B) within span(A) (rows)."""
    ra, _ = _span_rank(A_rows, rtol)
    rab, _ = _span_rank(np.concatenate([A_rows, B_rows], 0), rtol)
    return ra == rab


def finite_motion(robot, closures, q0, frame, hold=None, samples: int = 24, *, span: float = 0.6,
                  step: float = 0.05, seed: int = 0, rtol: float = 1e-8) -> FiniteMotion:
    """Walk the mechanism's assembled motions from ``q0`` and collect ``frame``'s finite screws.

    With held joints, each of the ``samples`` walks turns the held
    velocities along a random direction by up to ``span`` (in steps of at
    most ``step``), re-assembling the free joints after every step (warm
    started, so each walk stays on q0's branch). With nothing held, each walk
    steps along the closure Jacobian's null space (kept pointing the way it
    started) and re-assembles. The screws' span is measured by SVD, with
    singular values under ``rtol`` times the largest counted as zero.
    """
    closures = _as_closures(closures)
    hold = _default_hold(robot, hold)
    held = held_columns(robot, hold)
    q0 = robot.check_q(q0)
    A0 = assemble(robot, closures, q0, hold=hold)
    q0 = A0.q
    rng = np.random.default_rng(seed)
    K = int(samples)
    amp = span * rng.uniform(0.2, 1.0, size=K)
    n_steps = max(1, int(math.ceil(span / step)))
    q = np.repeat(q0[None], K, 0)
    ok = np.ones(K, dtype=bool)
    if held.any():
        d = rng.normal(size=(K, int(held.sum())))
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        for _ in range(n_steps):
            dv = np.zeros((K, robot.nv))
            dv[:, held] = d * (amp / n_steps)[:, None]
            q = integrate(robot, q, dv)
            A = assemble(robot, closures, q, hold=hold)
            q, ok = A.q, ok & A.converged
    else:
        N0 = _null_space(closure_jacobian(robot, closures, q0))
        d = N0 @ rng.normal(size=(N0.shape[1], K))  # (nv, K)
        d = (d / np.linalg.norm(d, axis=0, keepdims=True)).T
        for _ in range(n_steps):
            Jc = closure_jacobian(robot, closures, q)
            for k in range(K):  # project the walk's direction on the current tangent space
                N = _null_space(Jc[k])
                t = N @ (N.T @ d[k])
                d[k] = t / max(np.linalg.norm(t), 1e-300)
            q = integrate(robot, q, d * (amp / n_steps)[:, None])
            A = assemble(robot, closures, q, hold=())
            q, ok = A.q, ok & A.converged

    T0 = robot.forward_kinematics(q0, [frame])[0]
    T = robot.forward_kinematics(q, [frame])[:, 0]
    D = T @ np.linalg.inv(T0)
    D[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    S, half_turn = FiniteScrew.from_matrix(D).vector_masked()
    keep = ok & ~half_turn  # a sample that did not assemble, or a half-turn (Eq. 3 infinite), is left out
    S = S[keep]
    rank, sv = _span_rank(S, rtol)
    # Rotation parts measured against the same scale as the whole set.
    s_rot = np.linalg.svd(S[:, :3], compute_uv=False) if S.shape[0] else np.zeros(0)
    rot_rank = int((s_rot > rtol * max(sv[0] if sv.size else 0.0, 1e-300)).sum())
    # The instantaneous twists (w; v) at q0: those the held joints drive (the loop-closed
    # Jacobian's columns), or with nothing held every loop-preserving velocity's.
    if held.any():
        J = closed_loop_jacobian(robot, closures, q0, frame, "world", hold=hold).jacobian
    else:
        J = robot.jacobian(q0, frame, "world") @ _null_space(closure_jacobian(robot, closures, q0))
    tw = np.concatenate([J[3:], J[:3]], 0)  # rows (v; w) -> (w; v), the order of Eq. 6
    inst, _ = _span_rank(tw.T, rtol)
    return FiniteMotion(screws=S, q=q, singular_values=sv, rank=rank, rotation_rank=rot_rank,
                        translation_rank=rank - rot_rank, twists=tw, instantaneous_rank=inst,
                        twists_in_span=_contains(S, tw.T, rtol), screws_in_twists=_contains(tw.T, S, rtol),
                        converged=bool(ok.all() and A0.converged), rtol=rtol)
