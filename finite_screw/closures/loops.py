"""The loop equations: closure residuals, their Jacobian and the joint chart.

See ``finite_screw.closures`` (the package) and docs/mechanisms.md for the conventions.
"""

from __future__ import annotations

import math
import threading
import weakref

import numpy as np

from ..configuration import integrate  # noqa: F401 - the chart every step uses
from ..errors import InvalidInputError, JointNotFoundError
from ..io.equality import Closure
from . import compiled as _compiled

_ONE_DOF = ("revolute", "continuous", "prismatic")


def _as_closures(closures) -> tuple[Closure, ...]:
    if isinstance(closures, Closure):
        return (closures,)
    out = tuple(closures)
    for c in out:
        if not isinstance(c, Closure):
            raise InvalidInputError(f"closures: expected Closure records, got {type(c).__name__}")
    return out


def n_rows(closures) -> int:
    return sum(c.rows for c in _as_closures(closures))


# ---------------------------------------------------------------------- small SO(3) helpers


def _skew(x):
    z = np.zeros_like(x[..., 0])
    return np.stack([np.stack([z, -x[..., 2], x[..., 1]], -1),
                     np.stack([x[..., 2], z, -x[..., 0]], -1),
                     np.stack([-x[..., 1], x[..., 0], z], -1)], -2)


def _so3_log(R):
    """Rotation vectors of ``(..., 3, 3)`` rotations (accurate near 0 and up to pi)."""
    tr = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    th = np.arccos(tr)
    axial = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                            R[..., 1, 0] - R[..., 0, 1]], -1)
    s = np.sin(th)
    small = th < 1e-4
    scale = np.where(small, 1 + th * th / 6, th / np.where(small, 1, s))
    w = axial * scale[..., None]
    near_pi = th > math.pi - 1e-4
    if np.any(near_pi):  # axial is ~0 there: take the axis from R + I
        Rp = R[near_pi]
        B = (Rp + np.eye(3)) / 2
        k = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        col = np.take_along_axis(B, k[:, None, None].repeat(3, 1), axis=-1)[..., 0]
        axis = col / np.linalg.norm(col, axis=-1, keepdims=True)
        sign = np.where(np.sum(axis * axial[near_pi], -1) < 0, -1.0, 1.0)
        w[near_pi] = axis * (th[near_pi] * sign)[..., None]
    return w


def _cross_cols(p, M):
    """``p x M[:, :, j]`` for every column j: ``(B, 3) x (B, 3, n) -> (B, 3, n)``
    (spelled out: a batched 3x3 matmul per point costs more)."""
    p0, p1, p2 = p[:, 0, None], p[:, 1, None], p[:, 2, None]
    m0, m1, m2 = M[:, 0], M[:, 1], M[:, 2]
    return np.stack([p1 * m2 - p2 * m1, p2 * m0 - p0 * m2, p0 * m1 - p1 * m0], axis=1)


def _inv_right_jacobian(phi):
    """``Jr^-1(phi)``: ``log(R exp(d)) = phi + Jr^-1(phi) d + O(d^2)`` with ``phi = log(R)``."""
    th2 = np.sum(phi * phi, -1)
    th = np.sqrt(th2)
    small = th < 1e-4
    ths = np.where(small, 1.0, th)
    c = np.where(small, 1 / 12 + th2 / 720, 1 / ths ** 2 - (1 + np.cos(ths)) / (2 * ths * np.sin(ths)))
    K = _skew(phi)
    return np.eye(3) + 0.5 * K + c[..., None, None] * (K @ K)


# ---------------------------------------------------------------------- the joint chart
# ``integrate`` (q (+) dv) is the IK's chart, finite_screw.configuration.integrate: one
# source of truth for every step (re-exported here and by finite_screw.closures).


# ---------------------------------------------------------------------- residual and Jacobian


def _joint_info(robot, name: str, closure: Closure):
    for j in robot.joints:
        if j.name == name:
            if j.type not in _ONE_DOF:
                raise InvalidInputError(f"closure {closure.name!r}: coupling joint {name!r} is {j.type}; "
                                        "a coupling relates 1-DoF joints")
            return j
    if name in getattr(robot, "mimic", {}):
        raise InvalidInputError(f"closure {closure.name!r}: joint {name!r} is a mimic follower (it has no "
                                "coordinate); load the robot with mimic=False")
    raise JointNotFoundError(name, robot.joint_names)


_SUPPORT = weakref.WeakKeyDictionary()  # robot -> {frame: its Jacobian's structurally nonzero columns}


def _support(robot, name: str) -> np.ndarray:
    """The velocity columns of the joints above ``name``: in world reference every such
    column has a nonzero entry at any q (a hinge's or ball's axis in the angular rows, a
    slide's in the linear ones) and every other column is exactly zero, so the columns
    nonzero at ``robot.neutral`` are the frame's support."""
    try:
        per = _SUPPORT.get(robot)
        if per is None:
            per = _SUPPORT[robot] = {}
    except TypeError:  # not weakly referable: uncached
        per = {}
    if name not in per:
        J0 = robot.jacobian(robot.neutral, name, "world")
        per[name] = np.flatnonzero(np.any(J0 != 0, axis=0))
    return per[name]


#: Configurations per pass of the compiled point rows (``_evaluate``): their frames'
#: Jacobians, 512 x 7 x 6 x 27 doubles for the Delta, stay in a core's cache.
CHUNK = 512

#: The most scratch memory a thread's workspaces keep between calls (``_workspaces``).
WORKSPACE_BYTES = 64 * 2 ** 20

_POOL = threading.local()


def _workspaces() -> tuple[dict, dict]:
    """This thread's two scratch dicts (``_buffer``), kept between calls so that a
    repeated assembly writes into warm pages. Arrays from them never leave the call
    that fills them (results are copies)."""
    if not hasattr(_POOL, "pair"):
        _POOL.pair = ({}, {})
    return _POOL.pair


def _buffer(work: dict, key, shape) -> np.ndarray:
    """A reusable array of ``shape`` from ``work``: writing into warm pages instead of
    fresh ones (each fresh MB costs the operating system ~1 ms of page faults, more than
    the arithmetic on it) is what makes a batched iteration cheap. A dict holding more
    than ``WORKSPACE_BYTES`` starts afresh."""
    a = work.get((key, shape))
    if a is None:
        a = np.empty(shape)
        if work.get("bytes", 0) + a.nbytes > WORKSPACE_BYTES:
            work.clear()
        if a.nbytes <= WORKSPACE_BYTES:
            work[(key, shape)] = a
            work["bytes"] = work.get("bytes", 0) + a.nbytes
    return a


def _point_plan(robot, closures, point_like, names, colmap, work):
    """The point closures' arguments of ``_compiled.point_rows`` (frame indices, anchors,
    first rows, support columns and where they go), kept in ``work`` for the same
    robot, closure records and columns."""
    try:
        ref = weakref.ref(robot)  # the pool outlives calls: it must not keep a robot alive
    except TypeError:
        ref = lambda: None  # noqa: E731 - never matches: no caching
    key = (ref, closures, None if colmap is None else colmap.tobytes())
    cached = work.get("point plan")
    if cached is not None and cached[0][0]() is robot and len(cached[0][1]) == len(closures) \
            and all(a is b for a, b in zip(cached[0][1], closures)) and cached[0][2] == key[2]:
        return cached[1]
    starts = np.cumsum([0] + [c.rows for c in closures])[:-1]
    pts = [(c, k) for c, k, pl in zip(closures, starts, point_like) if pl]
    keep = np.arange(robot.nv) if colmap is None else colmap
    used = [np.union1d(_support(robot, c.frame_a), _support(robot, c.frame_b)) for c, _ in pts]
    used = [u[keep[u] >= 0] for u in used]
    cols = np.full((len(pts), max(len(u) for u in used) + 1), -1)
    for i, u in enumerate(used):
        cols[i, :len(u)] = u
    plan = (np.array([names.index(c.frame_a) for c, _ in pts]), np.array([names.index(c.frame_b) for c, _ in pts]),
            np.array([c.offset_a[:3, 3] for c, _ in pts]), np.array([c.offset_b[:3, 3] for c, _ in pts]),
            np.array([k for _, k in pts]), cols, np.where(cols >= 0, keep[cols], -1))
    work["point plan"] = (key, plan)
    return plan


def _evaluate(robot, closures, q, with_jacobian: bool, columns=None, work=None):
    """``(r (B, m), J (B, m, nv) or None)`` for ``q (B, nq)``; with ``columns`` (a boolean
    ``(nv,)`` mask) ``J`` holds only those columns, in order, ``(B, m, columns.sum())``.

    Each frame's Jacobian enters through its support columns only (``_support``: the
    joints above it, a few of nv in a mechanism), which keeps the arrays of the
    point rows, the common case, small. ``work``: a dict of arrays reused between
    calls (``_buffer``); ``r`` and ``J`` are then its arrays too, valid until the next
    call with the same ``work``."""
    closures = _as_closures(closures)
    work = {} if work is None else work
    B = q.shape[0]
    m = n_rows(closures)
    r = _buffer(work, "r", (B, m))
    if columns is None:
        nc, colmap = robot.nv, None
    else:
        columns = np.asarray(columns, dtype=bool)
        nc = int(columns.sum())
        colmap = np.where(columns, np.cumsum(columns) - 1, -1)
    names = list(dict.fromkeys(n for c in closures if c.kind != "coupling" for n in (c.frame_a, c.frame_b)))
    F = len(names)
    point_like = [c.kind == "point" or (c.kind == "joint" and c.joint_type == "ball") for c in closures]
    compiled = any(point_like) and _compiled.in_use()
    J = _buffer(work, "J", (B, m, nc)) if with_jacobian else None
    if compiled and all(point_like):
        # Every row from the kernel, CHUNK configurations at a time: the frames' Jacobians
        # of a chunk stay in the cache between the kernel that writes them and the one
        # that reads them (benchmark_closed_loops.md).
        plan = _point_plan(robot, closures, point_like, names, colmap, work)
        for s0 in range(0, B, CHUNK):
            qc = q[s0:s0 + CHUNK]
            cb = qc.shape[0]
            Tc = robot.forward_kinematics(qc, names, out=_buffer(work, "T", (cb, F, 4, 4)))
            Jc = np.zeros((F, 0, 6, robot.nv))
            if with_jacobian:
                Jc = _buffer(work, "J_all", (F, cb, 6, robot.nv))
                for f, name in enumerate(names):
                    robot.jacobian(qc, name, "world", out=Jc[f])
            _compiled.point_rows()(Tc, Jc, *plan, r[s0:s0 + CHUNK],
                                   J[s0:s0 + CHUNK] if with_jacobian else np.zeros((0, 0, 0)))
        return r, J
    T_all = robot.forward_kinematics(q, names, out=_buffer(work, "T", (B, F, 4, 4))) if names else None
    J_all = None
    if with_jacobian and names:  # every frame's world Jacobian, (F, B, 6, nv)
        J_all = _buffer(work, "J_all", (F, B, 6, robot.nv))
        for f, name in enumerate(names):
            robot.jacobian(q, name, "world", out=J_all[f])
    if with_jacobian:
        J.fill(0.0)
    if compiled:
        plan = _point_plan(robot, closures, point_like, names, colmap, work)
        _compiled.point_rows()(T_all, J_all if with_jacobian else np.zeros((F, 0, 6, robot.nv)), *plan,
                               r, J if with_jacobian else np.zeros((0, 0, 0)))
    cache = {}

    def frame(name):
        """``(J over its support (B, 6, k), T (B, 4, 4), the support's columns in J (k,))``."""
        if name not in cache:
            T = T_all[:, names.index(name)]
            if with_jacobian:
                Jf = J_all[names.index(name)]
                sup = _support(robot, name)
                if colmap is None:
                    cols = sup
                else:
                    keep = colmap[sup] >= 0
                    sup, cols = sup[keep], colmap[sup[keep]]
                cache[name] = (Jf[:, :, sup], T, cols)
            else:
                cache[name] = (None, T, None)
        return cache[name]

    def full(name):
        Js, _, cols = frame(name)
        Jf = np.zeros((B, 6, nc))
        Jf[:, :, cols] = Js
        return Jf

    def column(j):
        return j.v_index if colmap is None else int(colmap[j.v_index])

    row = 0
    for c, pl in zip(closures, point_like):
        if compiled and pl:  # done by the kernel
            row += c.rows
            continue
        if c.kind == "coupling":
            j1 = _joint_info(robot, c.joints[0], c)
            y = q[:, j1.q_index] - c.q_ref[0]
            if len(c.joints) == 2:
                j2 = _joint_info(robot, c.joints[1], c)
                x = q[:, j2.q_index] - c.q_ref[1]
                poly = np.zeros(B)
                dpoly = np.zeros(B)
                for k, ck in enumerate(c.polycoef):
                    poly += ck * x ** k
                    if k:
                        dpoly += k * ck * x ** (k - 1)
            else:
                poly = np.full(B, c.polycoef[0])
            r[:, row] = y - poly
            if with_jacobian:
                if column(j1) >= 0:
                    J[:, row, column(j1)] += 1.0
                if len(c.joints) == 2 and column(j2) >= 0:
                    J[:, row, column(j2)] -= dpoly
            row += 1
            continue
        Ja_s, Ta, ca = frame(c.frame_a)
        Jb_s, Tb, cb = frame(c.frame_b)
        jt = c.joint_type if c.kind == "joint" else ("fixed" if c.kind == "pose" else "ball")
        if jt == "ball":  # the common case: 3 point rows from the two supports alone
            pa = Ta[:, :3, :3] @ c.offset_a[:3, 3] + Ta[:, :3, 3]  # the anchors' world points
            pb = Tb[:, :3, :3] @ c.offset_b[:3, 3] + Tb[:, :3, 3]
            r[:, row:row + 3] = pa - pb
            if with_jacobian:
                # World-reference Jacobians (v; w): the velocity of the body point at p is v - p x w.
                J[:, row:row + 3, ca] = Ja_s[:, :3] - _cross_cols(pa, Ja_s[:, 3:])
                J[:, row:row + 3, cb] -= Jb_s[:, :3] - _cross_cols(pb, Jb_s[:, 3:])
            row += c.rows
            continue
        Aa, Ab = Ta @ c.offset_a, Tb @ c.offset_b  # anchors' world poses
        pa, pb = Aa[:, :3, 3], Ab[:, :3, 3]
        Ra, Rb = Aa[:, :3, :3], Ab[:, :3, :3]
        if with_jacobian:
            Ja, Jb = full(c.frame_a), full(c.frame_b)
            Jp = (Ja[:, :3] - _cross_cols(pa, Ja[:, 3:])) - (Jb[:, :3] - _cross_cols(pb, Jb[:, 3:]))
            Jw = Ja[:, 3:] - Jb[:, 3:]
        k = row
        if jt == "prismatic":
            # Slides along anchor a's z: the position error has no x_a, y_a part ...
            d = pa - pb
            for axis in (0, 1):
                e = Ra[:, :, axis]
                r[:, k] = np.sum(d * e, -1)
                if with_jacobian:  # d(d.e) = e.(pa' - pb') + d.(w_a x e) = e.Jp + (e x d).w_a
                    J[:, k] = np.einsum("bi,bin->bn", e, Jp) + np.einsum("bi,bin->bn", np.cross(e, d),
                                                                           Ja[:, 3:])
                k += 1
        else:
            r[:, k:k + 3] = pa - pb
            if with_jacobian:
                J[:, k:k + 3] = Jp
            k += 3
        if jt in ("fixed", "prismatic"):
            phi = _so3_log(np.swapaxes(Rb, -1, -2) @ Ra)
            r[:, k:k + 3] = phi
            if with_jacobian:
                # d log(Rb^T Ra) = Jr^-1(phi) Ra^T (w_a - w_b), angular velocities in world axes.
                J[:, k:k + 3] = _inv_right_jacobian(phi) @ np.swapaxes(Ra, -1, -2) @ Jw
        elif jt in ("revolute", "continuous", "universal"):
            # A hinge keeps z_a along z_b (z_a . x_b = z_a . y_b = 0); a universal joint keeps
            # x_a across y_b (x_a . y_b = 0). d(u.v) = (w_a - w_b).(u x v) for u on a, v on b.
            pairs = ((2, 0), (2, 1)) if jt != "universal" else ((0, 1),)
            for i, (ua, vb) in enumerate(pairs):
                u, v = Ra[:, :, ua], Rb[:, :, vb]
                r[:, k + i] = np.sum(u * v, -1)
                if with_jacobian:
                    J[:, k + i] = np.einsum("bi,bin->bn", np.cross(u, v), Jw)
        row += c.rows
    return r, J


def _batch(robot, q):
    q = robot.check_q(q)
    shape = q.shape[:-1]
    return q.reshape(-1, robot.nq), shape


def closure_residual(robot, closures, q) -> np.ndarray:
    """The loop equations ``c(q)``, ``(..., m)``, closures in order, rows as the module says."""
    qb, shape = _batch(robot, q)
    r, _ = _evaluate(robot, closures, qb, False)
    return r.reshape(shape + (r.shape[-1],))


def closure_jacobian(robot, closures, q) -> np.ndarray:
    """``dc/dv``, ``(..., m, nv)``: row ``i`` changes by ``J[i] @ dv`` when ``q``
    moves to :func:`integrate` ``(q, dv)``."""
    qb, shape = _batch(robot, q)
    _, J = _evaluate(robot, closures, qb, True)
    return J.reshape(shape + J.shape[-2:])


