"""Second-order kinematics from the screw cross product (the numpy reference).

Over a :class:`~finite_screw.model.Model`; the derivation is docs/second_order.md.
Everything here comes from one fact. Let ``c_p`` be the world-frame
instantaneous screw ``(w; v)`` of one velocity coordinate at the current pose
(a column of the space Jacobian, the derivative law Eq. 22-25). Moving an
earlier coordinate ``k`` by ``e`` moves everything after it by the finite screw
``exp(e c_k)``, so ``c_p`` becomes ``Ad_{exp(e c_k)} c_p`` and

    d c_p / d q_k = c_k x c_p        (k at or above p's joint on the path)
                  = 0                (otherwise)

with ``x`` the screw cross product of Eq. 14 (the Lie bracket). The paper
stops at first order; this is the next derivative of its Eq. 22-25.

Per velocity column of the frame's path (a node's column, its mimic
multiplier folded in) the module computes, in world axes:

- ``V_p``: the spatial velocity of the column's node (its own joint included),
  the running sum ``sum c_k v_k`` down the path;
- ``dc_p/dt = V_p x c_p`` (the J-dot column), and the spatial acceleration
  ``A = sum (c_p a_p + (V_p x c_p) v_p)``;
- the Hessian ``d c_p / d q_k = c_k x c_p`` for ``k`` at or above ``p``.

Then the columns are summed per velocity index (mimic: a leader's column sums
its followers') and expressed in Pinocchio's three references. Results use
rows ``(v; w)`` like :func:`~finite_screw.evaluators.numpy.jacobian`; the
Hessian is ``H[..., i, j, k] = d J[..., i, j] / d q_k``, so ``J-dot = H @ v``.

A multi-DoF joint (floating, planar, ball) has body-frame velocities, so its
own columns move with it: ``d c_b / d q_a = c_a x c_b`` for ``a, b`` of the
same joint, in either order; the law above covers it with "at or above"
including the node itself (a 1-DoF joint's ``c x c`` is exactly 0).

Every function takes checked float64 arrays with one common batch shape.
"""

from __future__ import annotations

import numpy as np

from .._vec import as_float_array, cross3
from ..errors import InvalidInputError
from ..model import BASIS, ONE_DOF, Model, check_reference
from ..screw import FiniteScrew, _normalize, _product
from ..settings import in_chunks
from .numpy import chain

__all__ = [
    "SecondOrderEvaluator",
    "bracket",
    "frame_acceleration",
    "jacobian_time_variation",
    "kinematic_hessian",
    "path_columns",
]


def bracket(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The screw cross product (Eq. 14) of twists ``(w; v)``, ``(..., 6)``:
    ``x x y = (wx × wy; wx × vy + vx × wy)``, the se(3) bracket ``[x^, y^]``."""
    wx, vx, wy, vy = x[..., :3], x[..., 3:], y[..., :3], y[..., 3:]
    return np.concatenate([cross3(wx, wy), cross3(wx, vy) + cross3(vx, wy)], axis=-1)


def _adjoint_inverse(T: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """``Ad_{T^-1}`` of twists ``(..., K, 6)`` with ``T (..., 4, 4)``: world -> the frame's axes and origin."""
    R, p = T[..., None, :3, :3], T[..., None, :3, 3]
    w, v = twist[..., :3], twist[..., 3:]
    Rt = np.swapaxes(R, -1, -2)
    w_l = (Rt @ w[..., None])[..., 0]
    v_l = (Rt @ (v - cross3(p, w))[..., None])[..., 0]
    return np.concatenate([w_l, v_l], axis=-1)


class _Path:
    """The velocity columns of one frame's path, fixed by the model (no q)."""

    def __init__(self, model: Model, node: int):
        nodes = np.flatnonzero(model.ancestors[node])  # root first: topological order
        col_node, col_v, col_basis = [], [], []
        for pos, i in enumerate(nodes):
            if model.v_index[i] < 0:
                continue
            if model.kind[i] in ONE_DOF:
                col_node.append(pos), col_v.append(model.v_index[i]), col_basis.append(-1)
            else:
                for b in range(len(BASIS[model.kind[i]])):
                    col_node.append(pos), col_v.append(model.v_index[i] + b), col_basis.append(b)
        self.node = node
        self.nodes = nodes
        self.col_node = np.array(col_node, dtype=int)  # position on the path of each column's node
        self.col_v = np.array(col_v, dtype=int)
        self.col_basis = col_basis
        P = len(col_v)
        # Column p's node velocity includes every column up to its node's last one.
        self.last = np.array([max(np.flatnonzero(self.col_node == n)) for n in self.col_node], dtype=int)
        # Proj[p, m] = 1 when column p belongs to velocity m (sums mimic followers into leaders).
        self.proj = np.zeros((P, model.nv))
        self.proj[np.arange(P), self.col_v] = 1.0
        # before[p, k]: column k's node is at or above column p's node.
        self.before = self.col_node[None, :] <= self.col_node[:, None]


def path_columns(model: Model, q: np.ndarray, path: _Path, h: np.ndarray | None = None):
    """The path's columns ``c_p`` as world twists ``(..., P, 6)`` (mimic multiplier
    folded in) and the frame's pose ``T_world_frame (..., 4, 4)``."""
    h = chain(model, q) if h is None else h
    cols = []
    for pos, b in zip(path.col_node, path.col_basis):
        i = path.nodes[pos]
        p = model.parent[i]
        if b < 0:
            xi = model.xi[i]
            col = np.broadcast_to(xi, q.shape[:-1] + (6,)) if p < 0 else FiniteScrew(h[..., p, :]).adjoint(xi)
            cols.append(model.mult[i] * col)
        else:  # a multi-DoF joint: its basis in the motion frame after the joint's own motion
            K = FiniteScrew.from_matrix(model.K[i])
            frame = FiniteScrew(_normalize(_product(K.homogeneous, h[..., i, :])))
            cols.append(frame.adjoint(BASIS[model.kind[i]][b]))
    C = np.stack(cols, axis=-2) if cols else np.zeros(q.shape[:-1] + (0, 6))
    T = FiniteScrew(h[..., path.node, :]).as_matrix() @ model.M[path.node]
    return C, T


def _velocities(path: _Path, C: np.ndarray, v: np.ndarray):
    """Each column's node velocity ``V_p (..., P, 6)`` and the frame's ``V_f (..., 6)``."""
    u = C * v[..., path.col_v, None]
    cum = np.cumsum(u, axis=-2)
    V_f = cum[..., -1, :] if len(path.col_v) else np.zeros(v.shape[:-1] + (6,))
    return cum[..., path.last, :], V_f


def _sum_columns(path: _Path, X: np.ndarray) -> np.ndarray:
    """Per-column twists ``(..., P, 6)`` -> per-velocity ``(..., nv, 6)``."""
    return path.proj.T @ X


def _rows_vw(cols: np.ndarray) -> np.ndarray:
    """Twist columns ``(..., nv, 6)`` in (w; v) -> ``(..., 6, nv)`` rows (v; w)."""
    return np.swapaxes(np.concatenate([cols[..., 3:], cols[..., :3]], axis=-1), -1, -2)


def _shift_to(twist: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The linear part of twists ``(..., K, 6)`` taken at the point ``p (..., 3)``:
    ``(w; v + w × p)`` (local_world_aligned axes)."""
    w = twist[..., :3]
    return np.concatenate([w, twist[..., 3:] + cross3(w, p[..., None, :])], axis=-1)


def jacobian_time_variation(model: Model, q: np.ndarray, v: np.ndarray, node: int,
                            reference: str, path: _Path | None = None) -> np.ndarray:
    """``d/dt J(q(t))`` at ``q-dot = v``, ``(..., 6, nv)`` rows (v; w) in ``reference``
    (Pinocchio's getFrameJacobianTimeVariation). docs/second_order.md, "J-dot"."""
    path = _Path(model, node) if path is None else path
    C, T = path_columns(model, q, path)
    V_p, V_f = _velocities(path, C, v)
    J_s = _sum_columns(path, C)                       # (..., nv, 6) world twists
    Jd_s = _sum_columns(path, bracket(V_p, C))        # d c_p/dt = V_p x c_p
    return _rows_vw(_express_dot(J_s, Jd_s, V_f, T, reference))


def _express_dot(J_s, Jd_s, V_f, T, reference):
    """World J and J-dot (twist columns) -> J-dot in ``reference``, twist columns."""
    if reference == "world":
        return Jd_s
    if reference == "local":
        # d/dt Ad_{T^-1} X = Ad_{T^-1} (X-dot - V_f x X)   (V_f: the frame's spatial velocity)
        return _adjoint_inverse(T, Jd_s - bracket(V_f[..., None, :], J_s))
    # local_world_aligned: linear = v + w x p, so its rate adds w x p-dot.
    p = T[..., :3, 3]
    p_dot = V_f[..., 3:] + cross3(V_f[..., :3], p)
    out = _shift_to(Jd_s, p)
    out[..., 3:] += cross3(J_s[..., :3], p_dot[..., None, :])
    return out


def frame_acceleration(model: Model, q: np.ndarray, v: np.ndarray, a: np.ndarray, node: int,
                       reference: str, classical: bool = False, path: _Path | None = None) -> np.ndarray:
    """The frame's acceleration ``(..., 6)``, ``(linear; angular)`` in ``reference``.

    Spatial (Pinocchio's getFrameAcceleration): world ``A = J_s a + J-dot_s v``;
    local ``Ad_{T^-1} A``; local_world_aligned ``A`` taken at the frame origin in
    world axes. ``classical=True`` (getFrameClassicalAcceleration): the linear
    part plus ``w × v`` of the velocity in the same reference, i.e. the
    acceleration of the body point at the reference's origin (the frame origin
    for local and local_world_aligned, the world origin for world).
    """
    path = _Path(model, node) if path is None else path
    C, T = path_columns(model, q, path)
    V_p, V_f = _velocities(path, C, v)
    A = np.sum(C * a[..., path.col_v, None] + bracket(V_p, C) * v[..., path.col_v, None], axis=-2)
    V, A = V_f[..., None, :], A[..., None, :]
    if reference == "local":
        V, A = _adjoint_inverse(T, V), _adjoint_inverse(T, A)
    elif reference == "local_world_aligned":
        p = T[..., None, :3, 3]
        V, A = _shift_to(V, p[..., 0, :]), _shift_to(A, p[..., 0, :])
    V, A = V[..., 0, :], A[..., 0, :]
    lin = A[..., 3:] + (cross3(V[..., :3], V[..., 3:]) if classical else 0.0)
    return np.concatenate([lin, A[..., :3]], axis=-1)


def kinematic_hessian(model: Model, q: np.ndarray, node: int, reference: str,
                      path: _Path | None = None) -> np.ndarray:
    """``H[..., i, j, k] = d J[..., i, j] / d q_k``, ``(..., 6, nv, nv)``, rows (v; w) in ``reference``.

    World: ``d c_j / d q_k = c_k x c_j`` for ``k`` at or above ``j``. Local: the
    mirror, ``J_j x J_k`` for ``j`` strictly above ``k`` (body columns).
    local_world_aligned: the world one taken at the moving frame origin.
    ``q_k`` moves along velocity ``k`` (for multi-DoF joints the body-frame
    exponential, as Pinocchio). docs/second_order.md, "Hessian".
    """
    path = _Path(model, node) if path is None else path
    C, T = path_columns(model, q, path)
    # X[..., p, k] = c_k x c_p for every pair of columns.
    X = bracket(C[..., None, :, :], C[..., :, None, :])
    # World: k at or above j. Local: k strictly below j, with a minus sign
    # (the frame itself moves by c_k: docs/second_order.md).
    mask = path.before.astype(float) if reference != "local" else -(~path.before).astype(float)
    X = X * mask[..., None]
    # (..., P, P, 6) -> (..., nv(j), nv(k), 6)
    P = path.proj
    H = np.einsum("pj,...pki,kl->...jli", P, X, P, optimize=True)
    if reference == "local":
        # d/dq_k Ad_{T^-1} c_j = Ad_{T^-1}(c_k x c_j - c_k x c_j [every k]): only k below j remains.
        H = _adjoint_inverse(T[..., None, :, :], H)
    elif reference == "local_world_aligned":
        p = T[..., :3, 3]
        J_s = _sum_columns(path, C)
        J_lin = J_s[..., 3:] + cross3(J_s[..., :3], p[..., None, :])  # d p / d q_k
        H = _shift_to(H, p[..., None, :])
        H[..., 3:] += cross3(J_s[..., :, None, :3], J_lin[..., None, :, :])
    # (..., j, k, 6 (w; v)) -> (..., 6 (v; w), j, k)
    return np.moveaxis(np.concatenate([H[..., 3:], H[..., :3]], axis=-1), -1, -3)


# ---------------------------------------------------------------------- the bound evaluator


class SecondOrderEvaluator:
    """The functions above bound to one model, with the input checks and chunking
    that :class:`~finite_screw.robot.Robot` relies on (one ``_Path`` per frame, cached)."""

    name = "numpy"

    def __init__(self, model: Model):
        self.model = model
        self._paths: dict[int, _Path] = {}

    def path(self, frame) -> _Path:
        node = int(self.model.frame_node[self.model.frame_index(frame)])
        path = self._paths.get(node)
        if path is None:
            path = self._paths[node] = _Path(self.model, node)
        return path

    def check(self, reference, **arrays) -> list[np.ndarray]:
        """Each array as float64 with its trailing width (q: nq, v and a: nv), finite,
        broadcast to one batch shape; InvalidInputError naming the argument."""
        check_reference(reference)
        widths = {"q": self.model.nq, "v": self.model.nv, "a": self.model.nv}
        out = {name: as_float_array(x, name, (widths[name],)) for name, x in arrays.items()}
        try:
            batch = np.broadcast_shapes(*(x.shape[:-1] for x in out.values()))
        except ValueError:
            shapes = ", ".join(f"{n} {x.shape}" for n, x in out.items())
            raise InvalidInputError(f"{', '.join(out)}: batch shapes do not broadcast ({shapes})") from None
        return [np.broadcast_to(x, batch + x.shape[-1:]) for x in out.values()]

    def _run(self, fn, arrays, inner, what):
        """``fn(*arrays)`` a chunk of configurations at a time (the memory limit of settings)."""
        widths = [x.shape[-1] for x in arrays]
        X = np.concatenate(arrays, axis=-1) if len(arrays) > 1 else np.ascontiguousarray(arrays[0])
        splits = np.cumsum(widths)[:-1]
        return in_chunks(lambda Xc: fn(*np.split(Xc, splits, axis=-1)), X, inner, what)

    def jacobian_time_variation(self, q, v, frame, reference="world") -> np.ndarray:
        path = self.path(frame)
        q, v = self.check(reference, q=q, v=v)
        fn = lambda qc, vc: jacobian_time_variation(self.model, qc, vc, path.node, reference, path)  # noqa: E731
        return self._run(fn, [q, v], (6, self.model.nv), "jacobian_time_variation")

    def frame_acceleration(self, q, v, a, frame, reference="world", classical=False) -> np.ndarray:
        path = self.path(frame)
        q, v, a = self.check(reference, q=q, v=v, a=a)
        fn = lambda qc, vc, ac: frame_acceleration(self.model, qc, vc, ac, path.node, reference,  # noqa: E731
                                                   bool(classical), path)
        return self._run(fn, [q, v, a], (6,), "frame_acceleration")

    def kinematic_hessian(self, q, frame, reference="world") -> np.ndarray:
        path = self.path(frame)
        (q,) = self.check(reference, q=q)
        nv = self.model.nv
        fn = lambda qc: kinematic_hessian(self.model, qc, path.node, reference, path)  # noqa: E731
        return self._run(fn, [q], (6, nv, nv), "kinematic_hessian")
