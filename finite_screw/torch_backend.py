"""The same robot model over torch tensors: FK, finite screws and Jacobians, differentiable.

:class:`TorchRobot` evaluates a :class:`~finite_screw.Robot`'s link arrays
with the math of ``robot.py``, vectorised over the batch and over the links
of each tree level:

- The chain's finite screw of a link is ``S_j △ S_chain(parent)``
  (THEORY.md (d)), in homogeneous form ``H = (w, a, c, b)`` (THEORY.md (e):
  the triangle product of Eq. 13 made bilinear, no division, so exact and
  differentiable at half-turns). A 1-DoF joint at value ``x`` has
  ``H_j = alpha e + beta u``, ``e`` the identity, with
  ``(alpha, beta) = (cos x/2, sin x/2)`` and ``u = (0, 2 s, 0, 2 r x s)``
  (revolute, Eq. 3) or ``(alpha, beta) = (1, x)`` and ``u = (0, 0, 0, s)``
  (prismatic). The product being bilinear,
  ``H_chain = alpha H_parent + beta L_u H_parent`` with a constant 8x8
  ``L_u`` per link: one batched matrix product per level of the tree.
  Fixed joints add no level: a fixed link shares its moving ancestor's
  ``H``.
- ``T(H) @ M`` and the derivative law's Jacobian column
  ``Ad_{H_parent} xi`` (Eq. 22-25) are quadratic forms in ``H`` (times
  ``|H|^2 = w^2 + |a|^2/4``, which the chain keeps at 1: every joint's ``H``
  is a unit dual quaternion): a constant per-link matrix times the 32
  products ``H_r ⊗ H`` (``H_r = (w, a)``), one batched matrix product for
  all frames. ``M`` is folded into the pose's matrix and the mimic
  multiplier into the column's. The matrices are built in float64 and cast
  once, so in float32 the only error is the evaluation's (measured on every
  robot by ``python -m finite_screw.torch_backend --measure-float32``:
  <= 2.3e-6 m, see results/float32_error.md).

Tensors are kept component-major internally, ``(links, 8, batch)``, so that
every elementwise operation runs over the batch, contiguous.

Shapes, batch axes first: ``forward_kinematics(q) -> (..., F, 4, 4)``,
``finite_screws(q) -> (..., F, 8)`` (homogeneous ``(w, a, c, b)``,
normalised: ``w^2 + |a|^2/4 = 1``, ``w c + a.b/4 = 0``; ``H`` and ``-H`` are
the same displacement), ``joint_screws(q) -> (..., nv, 6)`` ``(w; v)`` and
``jacobian(q, frame, reference) -> (..., 6, nv)`` rows ``(v; w)``. The
poses and Jacobians are views of frame-major (column-major) storage, not
contiguous: ``reshape``, not ``view``, or call ``.contiguous()``.

Autograd runs through all of it (no custom backward): the gradient of a
frame's position is the Jacobian's linear rows, half-turns included (tested).

CPU fast path (``TorchRobot(..., fast=True)``, the default): on the CPU, when
numba imports and the robot has only 1-DoF joints (no floating / planar
joint, whose quaternion / angle coordinates would need the chart map from
velocities to ``q``), ``forward_kinematics`` (and the poses the
pytorch-kinematics drop-in asks for) runs the compiled FK of ``_kernels.py``
in float64 (cast to the dtype) inside a ``torch.autograd.Function`` whose
backward is exact: ``dL/dq_k = sum_{f below k} <G_f T_f^T, hat(xi_k)>``
(``_torch_grad.py``, one compiled pass over the batch). That backward is
``once_differentiable``: for higher-order gradients (a Hessian, a gradient
penalty) use ``fast=False``, the plain torch path above. ``jacobian`` on the
fast path is the compiled Jacobian when ``q`` needs no gradient; with
``q.requires_grad`` (a derivative of the Jacobian) it takes the plain torch
path. ``finite_screws`` and ``joint_screws`` always take the plain path.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

try:
    import torch
except ImportError:  # pragma: no cover - exercised only without torch
    raise ImportError(
        "finite_screw.torch_backend needs torch: pip install 'finite-screw[torch]'"
    ) from None

from .errors import InvalidInputError
from .model import BASIS, FIXED, FLOATING, PLANAR, PRISMATIC, REFERENCES, REVOLUTE
from .robot import Robot

_FLOATING_BASIS, _PLANAR_BASIS = BASIS[FLOATING], BASIS[PLANAR]
from .screw import FiniteScrew, _product

__all__ = ["TorchRobot", "default_device"]


def default_device() -> torch.device:
    """CUDA when present, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


# ---------------------------------------------------------------------------
# Constants of the homogeneous algebra, in float64 with exact coefficients
# ---------------------------------------------------------------------------

# The pose and the adjoint are quadratic in ``H`` and never multiply two dual
# components, so they are linear in the 32 products ``H_r ⊗ H`` (``H_r = H[:4]
# = (w, a)``), 26 of them distinct. ``_monomials`` computes all 32 in one
# broadcast product (cheaper than gathering 26); the forms put each
# real x real coefficient on one of its two copies.


@lru_cache(maxsize=1)
def _product_tensor() -> np.ndarray:
    """``C (8, 8, 8)``: ``(H1 △ H2)_k = sum_ij C[k, i, j] H1_i H2_j`` (THEORY.md (e)),
    read off screw.py's bilinear product on basis vectors (coefficients
    0, ±1, ±1/2, ±1/4: exact)."""
    eye = np.eye(8)
    return np.stack([_product(eye[i], eye[j]) for i in range(8) for j in range(8)], -1).reshape(8, 8, 8)


def _left_matrix(h1: np.ndarray) -> np.ndarray:
    """``L (8, 8)`` with ``h1 △ h2 = L @ h2``: ``h1`` constant, applied first."""
    return np.einsum("kij,i->kj", _product_tensor(), h1)


def _right_matrix(h2: np.ndarray) -> np.ndarray:
    """``N (8, 8)`` with ``h1 △ h2 = N @ h1``: ``h2`` constant, applied second."""
    return np.einsum("kij,j->ki", _product_tensor(), h2)


def _quadratic_form(f, n_out: int) -> np.ndarray:
    """``P (32, n_out)`` with ``f(H) = (H_r ⊗ H) @ P`` for a homogeneous quadratic
    ``f`` without dual x dual terms (polarisation on basis vectors)."""
    eye = np.eye(8)
    diag = [np.asarray(f(eye[i]), float) for i in range(8)]
    P = np.zeros((4, 8, n_out))
    for i in range(8):
        for j in range(i, 8):
            q = diag[i] if i == j else np.asarray(f(eye[i] + eye[j]), float) - diag[i] - diag[j]
            if i >= 4:
                assert not np.any(q), "a dual x dual term"
            else:
                P[i, j] = q
    return P.reshape(32, n_out)


def _n2(h) -> np.ndarray:
    """``|H|^2 = w^2 + |a|^2 / 4``."""
    return np.array([h[0] ** 2 + h[1:4] @ h[1:4] / 4])


def _scaled_pose(h) -> np.ndarray:
    """``|H|^2 [R | p]``, row-major ``(12,)``: THEORY.md (e)'s ``H -> T`` times ``|H|^2``."""
    w, a, c, b = h[0], h[1:4], h[4], h[5:8]
    A = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    R = _n2(h)[0] * np.eye(3) + w * A + 0.5 * A @ A
    p = w * b - c * a + 0.5 * np.cross(a, b)
    return np.concatenate([R, p[:, None]], axis=1).reshape(12)


def _quat_mul(p, q):
    p0, pv, q0, qv = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[p0 * q0 - pv @ qv], p0 * qv + q0 * pv + np.cross(pv, qv)])


def _scaled_adjoint(h, twist) -> np.ndarray:
    """``|H|^2 Ad_H (w; v)`` as the dual-quaternion sandwich ``Q xi Q*`` with
    ``Q = (w, a/2) + eps (c, b/2)``: quadratic in ``H``, and equal to
    ``|H|^2 (R w; R v + p x R w)`` (THEORY.md (c)) where ``w c + a.b/4 = 0``."""
    r = np.concatenate([[h[0]], h[1:4] / 2])
    d = np.concatenate([[h[4]], h[5:8] / 2])
    conj = np.array([1.0, -1.0, -1.0, -1.0])
    s = np.concatenate([[0.0], twist[:3]])
    m = np.concatenate([[0.0], twist[3:]])
    real = _quat_mul(_quat_mul(r, s), r * conj)
    dual = (_quat_mul(_quat_mul(r, m), r * conj) + _quat_mul(_quat_mul(d, s), r * conj)
            + _quat_mul(_quat_mul(r, s), d * conj))
    return np.concatenate([real[1:], dual[1:]])


@lru_cache(maxsize=1)
def _base_forms():
    """``(P_pose (32, 12), P_n2 (32, 1))``."""
    return _quadratic_form(_scaled_pose, 12), _quadratic_form(_n2, 1)


@lru_cache(maxsize=1)
def _adjoint_basis() -> np.ndarray:
    """``(6, 32, 6)``: the adjoint's form for each unit twist (it is linear in the twist)."""
    return np.stack([_quadratic_form(lambda h, t=t: _scaled_adjoint(h, t), 6) for t in np.eye(6)])


def _adjoint_form(twist: np.ndarray) -> np.ndarray:
    """``(32, 6)``: ``|H|^2 Ad_H twist``, output ``(w; v)``."""
    return np.einsum("k,kij->ij", np.asarray(twist, float), _adjoint_basis())


def _vw_rolled(P: np.ndarray) -> np.ndarray:
    """A ``(w; v)`` column form ``(32, 6)`` -> ``(32, 12)``: ``v``, ``w``, then
    ``w`` rolled once ``(w_y, w_z, w_x)`` and twice ``(w_z, w_x, w_y)``, for ``w x p``."""
    return np.concatenate([P[:, 3:], P[:, :3], P[:, [1, 2, 0]], P[:, [2, 0, 1]]], 1)


# ---------------------------------------------------------------------------
# Evaluation plans
# ---------------------------------------------------------------------------


class _Plan:
    """The schedule and constants that give ``H_chain`` for a set of frames.

    Rows of the stack it builds: row 0 is the identity, then the moving links
    the frames need (a frame needs its moving ancestors-or-self), ordered by
    moving depth (the number of moving joints from the root), floating /
    planar links last within a level. ``frame_rows[k]``: the row whose ``H``
    frame ``frames[k]`` uses (its nearest moving ancestor-or-self).
    """

    def __init__(self, tr: "TorchRobot", frames):
        robot = tr.robot
        kw = dict(dtype=tr.dtype, device=tr.device)
        ikw = dict(dtype=torch.long, device=tr.device)
        moving, mdepth, src = tr._moving, tr._mdepth, tr._src
        multi = np.isin(robot.link_type, (FLOATING, PLANAR))

        need = set()
        for f in frames:
            need.update(int(g) for g in np.flatnonzero(robot.ancestors[f] & moving))
        links = sorted(need, key=lambda i: (mdepth[i], bool(multi[i]), i))
        self.links = links
        self.row = {link: r + 1 for r, link in enumerate(links)}
        row_of = lambda i: 0 if i < 0 else self.row[i]  # noqa: E731
        self.frame_rows = torch.tensor([row_of(src[f]) for f in frames], **ikw)
        self.frame_row_list = [row_of(src[f]) for f in frames]
        self.pose_forms = tr._pose[list(frames)]  # (n, 32, 16)
        self.cache: dict = {}  # what the Jacobian and joint_screws add
        # Each moving link's parent row: its nearest moving strict ancestor.
        self.parent_row = {i: row_of(src[robot.link_parent[i]] if robot.link_parent[i] >= 0 else -1)
                           for i in links}

        arr = np.array(links, dtype=int)
        simple = ~multi[arr] if len(arr) else np.zeros(0, bool)
        self.any_simple = bool(simple.any())
        self.q_index = torch.tensor(np.where(simple, robot.link_q[arr], 0) if len(arr) else [], **ikw)
        self.mult = torch.tensor(np.where(simple, robot.link_mult[arr], 0.0)[:, None] if len(arr)
                                 else np.zeros((0, 1)), **kw)
        self.offset = torch.tensor(np.where(simple, robot.link_offset[arr], 0.0)[:, None] if len(arr)
                                   else np.zeros((0, 1)), **kw)
        pris = robot.link_type[arr] == PRISMATIC if len(arr) else np.zeros(0, bool)
        self.prismatic = torch.tensor(pris[:, None], device=tr.device) if pris.any() else None

        # Levels: (start, stop) rows in the stack, simple rows, parent rows
        # local to the previous level (None: all of it, in order), L_u's.
        self.levels = []
        depth_of = np.array([mdepth[i] for i in links], dtype=int)
        prev_start, prev_n = 0, 1
        for d in range(1, int(depth_of.max()) + 1 if len(links) else 1):
            ks = np.flatnonzero(depth_of == d)
            start, stop = int(ks[0]) + 1, int(ks[-1]) + 2
            idx = links[start - 1: stop - 1]
            n_simple = int((~multi[idx]).sum())
            parents = np.array([self.parent_row[i] - prev_start for i in idx[:n_simple]], dtype=int)
            gather = None if np.array_equal(parents, np.arange(prev_n)) else torch.tensor(parents, **ikw)
            L = torch.tensor(np.stack([tr._L[i] for i in idx[:n_simple]]) if n_simple
                             else np.zeros((0, 8, 8)), **kw)
            u = torch.tensor(np.stack([tr._u[i] for i in idx[:n_simple]])[:, :, None] if n_simple
                             else np.zeros((0, 8, 1)), **kw)
            multi_rows = [(start + k, i) for k, i in enumerate(idx) if multi[i]]
            from_identity = d == 1
            self.levels.append((start, n_simple, gather, L, u, multi_rows, prev_start, from_identity))
            prev_start, prev_n = start, stop - start

    def chain(self, tr: "TorchRobot", qT: torch.Tensor) -> torch.Tensor:
        """The stack of ``H_chain`` (unnormalised), ``(1 + n, 8, B)``; ``qT`` is ``(nq, B)``."""
        B = qT.shape[1]
        identity = tr._identity.expand(1, 8, B)
        if self.any_simple:
            x = torch.addcmul(self.offset, qT.index_select(0, self.q_index), self.mult)  # (n, B)
            half = 0.5 * x
            alpha, beta = torch.cos(half), torch.sin(half)
            if self.prismatic is not None:
                alpha = alpha.masked_fill(self.prismatic, 1.0)
                beta = torch.where(self.prismatic, x, beta)
            alpha, beta = alpha.unsqueeze(1), beta.unsqueeze(1)  # (n, 1, B)

        out = [identity]
        prev = identity
        for start, n_simple, gather, L, u, multi_rows, prev_start, from_identity in self.levels:
            pieces = []
            if n_simple:
                a = alpha[start - 1: start - 1 + n_simple]
                b = beta[start - 1: start - 1 + n_simple]
                if from_identity:  # alpha e + beta u, without a product
                    pieces.append(torch.addcmul(a * tr._identity, b, u))
                else:
                    hp = prev if gather is None else prev.index_select(0, gather)
                    pieces.append(torch.addcmul(hp * a, torch.bmm(L, hp), b))
            for r, i in multi_rows:
                hj = tr._multi_joint_h(qT, i)  # (8, B)
                hp = prev[self.parent_row[i] - prev_start]
                pieces.append(_product_c(hj, hp)[None])
            prev = pieces[0] if len(pieces) == 1 else torch.cat(pieces, 0)
            out.append(prev)
        return out[0] if len(out) == 1 else torch.cat(out, 0)


# ---------------------------------------------------------------------------
# TorchRobot
# ---------------------------------------------------------------------------


class TorchRobot:
    """A :class:`~finite_screw.Robot` evaluated over torch tensors.

    ``TorchRobot(robot, dtype=torch.float64, device=None)``; ``device=None``
    picks CUDA when available, else the CPU. ``q`` is a tensor (or anything
    ``numpy.asarray`` takes) of shape ``(..., nq)`` in ``robot.joint_names``
    order, cast to this robot's dtype and device (differentiably). Every
    method takes the batch axes first and returns them first.

    ``fast=True`` (default) takes the CPU fast path where it applies (module
    docstring): compiled FK with an exact first-order backward, compiled
    Jacobians. ``fast=False``: the plain torch path everywhere, for
    higher-order gradients of the poses.
    """

    def __init__(self, robot: Robot, dtype=None, device=None, fast: bool = True):
        if not isinstance(robot, Robot):
            raise InvalidInputError(f"robot: expected a finite_screw.Robot, got {type(robot).__name__}")
        dtype = torch.float64 if dtype is None else dtype
        if dtype not in (torch.float32, torch.float64):
            raise InvalidInputError(f"dtype: expected torch.float32 or torch.float64, got {dtype}")
        self.robot = robot
        self.dtype = dtype
        self.device = default_device() if device is None else torch.device(device)
        self.fast = bool(fast)
        # The CPU fast path's backward plan; None: not taken (see the module docstring).
        self._fast_grad = _fast_grad_plan(robot) if self.fast and self.device.type == "cpu" else None
        kw = dict(dtype=dtype, device=self.device)

        F = len(robot.frame_names)
        # Moving links, their moving depth, and each link's nearest moving
        # ancestor-or-self (-1: none, the identity).
        self._moving = robot.link_type != FIXED
        self._mdepth = np.zeros(F, dtype=int)
        self._src = np.full(F, -1)
        for i in range(F):
            p = robot.link_parent[i]
            above = self._src[p] if p >= 0 else -1
            self._src[i] = i if self._moving[i] else above
            self._mdepth[i] = (self._mdepth[above] if above >= 0 else 0) + int(self._moving[i])

        # Per link: u and L_u of its 1-DoF joint, the form of T(H) @ M
        # (32 x 16, row-major 4x4 less its constant last row) and of its
        # joint's Jacobian column Ad_{H_parent} xi (mimic multiplier folded
        # in), in (w; v) order (32 x 6) and as (v, w, w rolled twice) (32 x 12).
        # The forms give |H|^2 times the value. Every joint's H is a unit dual
        # quaternion, so the chain keeps |H|^2 = 1 to rounding (~sqrt(depth)
        # ulp) and the forms are used as they are: no division, no square root.
        P_pose, P_n2 = _base_forms()
        self._u = np.zeros((F, 8))
        self._L = np.zeros((F, 8, 8))
        pose = np.zeros((F, 32, 16))
        col_vw = np.zeros((F, 32, 12))
        col_wv = np.zeros((F, 32, 6))
        for i in range(F):
            code, xi = robot.link_type[i], robot.link_xi[i]
            if code == REVOLUTE:
                self._u[i, 1:4], self._u[i, 5:8] = 2 * xi[:3], 2 * xi[3:]
            elif code == PRISMATIC:
                self._u[i, 5:8] = xi[3:]
            self._L[i] = _left_matrix(self._u[i])
            # (T(H) M)_top = T(H)_top @ M: each row right-multiplied by M.
            pose[i, :, :12] = P_pose @ np.kron(np.eye(3), robot.link_M[i])
            if code in (REVOLUTE, PRISMATIC):
                P = robot.link_mult[i] * _adjoint_form(xi)
                col_wv[i], col_vw[i] = P, _vw_rolled(P)
        self._pose = torch.tensor(pose, **kw)
        self._col_vw = torch.tensor(col_vw, **kw)
        self._col_wv = torch.tensor(col_wv, **kw)
        e = np.zeros((8, 1))
        e[0] = 1.0
        self._identity = torch.tensor(e, **kw)

        # Floating / planar joints: H_j = W G(x), W the constant map
        # G -> K^-1 △ G △ K; the motion frame's H is N_K H_chain (K first).
        self._multi = {}
        for i in np.flatnonzero(np.isin(robot.link_type, (FLOATING, PLANAR))):
            hK = FiniteScrew.from_matrix(robot.link_K[i]).homogeneous
            hKinv = FiniteScrew(hK).inverse().homogeneous
            basis = _FLOATING_BASIS if robot.link_type[i] == FLOATING else _PLANAR_BASIS
            wv = [_adjoint_form(t) for t in basis]
            vw = [_vw_rolled(f) for f in wv]
            self._multi[int(i)] = dict(
                W=torch.tensor(_right_matrix(hK) @ _left_matrix(hKinv), **kw),
                N=torch.tensor(_left_matrix(hK), **kw),
                wv=torch.tensor(np.concatenate(wv, 1), **kw),
                vw=torch.tensor(np.concatenate(vw, 1), **kw),
                nb=len(basis))

        self._plans: dict = {}
        self._all_frames = tuple(range(F))

    # ------------------------------------------------------------------ names

    @property
    def frame_names(self) -> tuple[str, ...]:
        return self.robot.frame_names

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.robot.joint_names

    @property
    def nq(self) -> int:
        return self.robot.nq

    @property
    def nv(self) -> int:
        return self.robot.nv

    def frame_index(self, frame) -> int:
        """Index of a frame in ``frame_names``; FrameNotFoundError if unknown."""
        return self.robot.frame_index(frame)

    def to(self, dtype=None, device=None) -> "TorchRobot":
        """A copy with another dtype and/or device (constants rebuilt from float64)."""
        return TorchRobot(self.robot, dtype=dtype or self.dtype, device=device or self.device, fast=self.fast)

    def __repr__(self) -> str:
        return (f"TorchRobot({self.robot.name!r}, nq={self.nq}, dtype={self.dtype}, device={self.device}, "
                f"fast={self.fast})")

    # ------------------------------------------------------------------ evaluation

    def check_q(self, q, name: str = "q") -> torch.Tensor:
        """``q`` as a tensor of this dtype and device, ``(..., nq)``.

        InvalidInputError on a shape other than ``(..., nq)`` or a NaN / inf.
        """
        if not torch.is_tensor(q):
            try:
                q = torch.as_tensor(np.asarray(q, dtype=np.float64))
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(f"{name}: cannot convert to a float array ({exc})") from None
        if q.ndim < 1 or q.shape[-1] != self.nq:
            raise InvalidInputError(f"{name}: expected shape (..., {self.nq}), got {tuple(q.shape)}")
        if q.dtype != self.dtype or q.device != self.device:
            if not (q.dtype.is_floating_point or q.dtype in (torch.int32, torch.int64, torch.bool)):
                raise InvalidInputError(f"{name}: expected a real tensor, got dtype {q.dtype}")
            q = q.to(dtype=self.dtype, device=self.device)
        # One reduction instead of an elementwise test: a NaN or inf anywhere
        # makes the sum non-finite (a finite sum that overflows is let through).
        if q.numel() and not math.isfinite(float(q.detach().sum())):
            bad = torch.nonzero(~torch.isfinite(q))
            if len(bad):
                raise InvalidInputError(
                    f"{name}: {len(bad)} non-finite entries (NaN or inf), first at index {tuple(bad[0].tolist())}")
        return q

    def forward_kinematics(self, q) -> torch.Tensor:
        """Poses ``T_world_frame`` of every frame, ``(..., F, 4, 4)``, frames in
        ``frame_names`` order: ``T(S_chain) @ M`` (THEORY.md (d))."""
        q = self.check_q(q)
        batch = q.shape[:-1]
        T = self._fast_poses(_flat(q), self._all_frames)  # (B, F, 4, 4), or None
        if T is not None:
            return T.reshape(batch + T.shape[1:])
        T = self._poses(_flat(q).t(), self._all_frames)  # (F, B, 4, 4)
        # A view of the frame-major result (each frame contiguous, as the
        # pytorch-kinematics drop-in wants): a copy would cost a third more.
        return T.transpose(0, 1).reshape(batch + (T.shape[0], 4, 4))

    def finite_screws(self, q) -> torch.Tensor:
        """Each frame's finite displacement from its home pose, homogeneous
        ``(w, a, c, b)``, ``(..., F, 8)``: ``T_world_frame = T(H_f) @ M_frame``;
        ``S = (a; b) / w`` is the paper's quasi-vector (Eq. 3) away from
        half-turns. Normalised: ``w^2 + |a|^2/4 = 1``, ``w c + a.b/4 = 0``."""
        q = self.check_q(q)
        batch = q.shape[:-1]
        plan = self._plan(self._all_frames)
        H = plan.chain(self, _flat(q).t()).index_select(0, plan.frame_rows)  # (F, 8, B)
        H = _normalize_c(H).permute(2, 0, 1)
        return H.reshape(batch + H.shape[1:])

    def joint_screws(self, q) -> torch.Tensor:
        """Each velocity's instantaneous screw at q, ``(..., nv, 6)`` ``(w; v)``,
        world frame: the space Jacobian of the derivative law (Eq. 22-25).
        A mimic leader's screw includes its followers' (times the multiplier)."""
        q = self.check_q(q)
        batch = q.shape[:-1]
        plan = self._plan(self._all_frames)
        H = plan.chain(self, _flat(q).t())
        cols, vcols = self._columns(plan, H, _monomials(H), wv=True)
        cols = self._scatter(cols, vcols)  # (nv, B, 6)
        return cols.transpose(0, 1).reshape(batch + (self.nv, 6))

    def jacobian(self, q, frame, reference: str = "world") -> torch.Tensor:
        """The frame Jacobian ``(..., 6, nv)``, rows ``(v; w)``, with Pinocchio's
        references: ``'world'``, ``'local'`` or ``'local_world_aligned'`` (the
        frame origin's velocity and the angular velocity, world axes; what
        pytorch-kinematics returns). Columns of joints not between the frame
        and the root are 0."""
        f = self.frame_index(frame)
        _check_reference(reference)
        q = self.check_q(q)
        batch = q.shape[:-1]
        fast = self._fast_jacobian(_flat(q), f, reference, with_pose=False)
        if fast is not None:
            return fast[0].reshape(batch + (6, self.nv))
        J, _ = self._jacobian_and_pose(_flat(q).t(), f, reference)
        return J.reshape(batch + (6, self.nv))

    # ------------------------------------------------------------------ internals

    def _plan(self, frames: tuple) -> _Plan:
        plan = self._plans.get(frames)
        if plan is None:
            plan = _Plan(self, frames)
            if len(self._plans) < 256:  # frame subsets come from callers: keep the cache bounded
                self._plans[frames] = plan
        return plan

    def _poses(self, qT: torch.Tensor, frames: tuple) -> torch.Tensor:
        """``T_world_frame`` of ``frames`` from ``qT (nq, B)``, frame-major
        ``(n, B, 4, 4)``: each frame contiguous on the plain path; on the fast
        path a view of the batch-major result (a frame-major copy measured
        slower for the drop-in's per-frame use)."""
        T = self._fast_poses(qT.t(), frames)
        if T is not None:
            return T.transpose(0, 1)
        plan = self._plan(frames)
        H = plan.chain(self, qT).index_select(0, plan.frame_rows)  # (n, 8, B)
        T = torch.bmm(_monomials(H).transpose(1, 2), plan.pose_forms)  # (n, B, 16)
        T[..., 15] += 1  # the last row (0, 0, 0, 1), exact
        return T.view(T.shape[0], T.shape[1], 4, 4)

    def _jacobian_and_pose(self, qT: torch.Tensor, f: int, reference: str):
        """``(J (B, 6, nv), T_world_frame (B, 4, 4))`` of frame ``f``."""
        fast = self._fast_jacobian(qT.t(), f, reference, with_pose=True)
        if fast is not None:
            return fast
        plan = self._plan((f,))
        H = plan.chain(self, qT)
        X = _monomials(H)  # (rows, 32, B)
        if "frame_form" not in plan.cache:
            # The pose (16 columns) and the origin rolled twice, (p_y, p_z, p_x)
            # and (p_z, p_x, p_y), for the cross product w x p.
            P = plan.pose_forms[0]
            plan.cache["frame_form"] = torch.cat([P, P[:, [7, 11, 3]], P[:, [11, 3, 7]]], 1)
        Y = X[plan.frame_row_list[0]].t() @ plan.cache["frame_form"]  # (B, 22)
        Y[:, 15] += 1
        T = Y[:, :16].view(-1, 4, 4)
        cols, vcols = self._columns(plan, H, X, wv=False)  # (n, B, 12): v, w, w rolled twice
        v, w = cols[..., :3], cols[..., 3:6]
        if reference != "world":
            # The frame origin's velocity v + w x p.
            v = torch.addcmul(torch.addcmul(v, cols[..., 6:9], Y[:, 19:22]), cols[..., 9:12], Y[:, 16:19],
                              value=-1)
        if reference == "local":
            R = T[:, :3, :3]  # (R^T x)_k = sum_i x_i R_ik
            v, w = (v[..., None] * R).sum(-2), (w[..., None] * R).sum(-2)
        J = self._scatter(torch.cat([v, w], -1), vcols)  # (nv, B, 6)
        return J.permute(1, 2, 0), T

    def _fast_poses(self, q: torch.Tensor, frames: tuple):
        """The fast path's ``T_world_frame`` of ``frames`` from ``q (B, nq)``,
        ``(B, n, 4, 4)``; None where the plain path must run."""
        if self._fast_grad is None or q.shape[0] == 0:
            return None
        if torch.is_grad_enabled() and q.requires_grad:
            return _FastFK.apply(q, self, frames)
        T = self.robot.forward_kinematics(_numpy64(q), None if frames == self._all_frames else frames,
                                          backend="numba")
        return torch.from_numpy(T).to(self.dtype)

    def _fast_jacobian(self, q: torch.Tensor, f: int, reference: str, with_pose: bool):
        """The fast path's ``(J (B, 6, nv), T_world_frame (B, 4, 4) or None)``
        from ``q (B, nq)``; None where the plain path must run (also when ``q``
        needs a gradient: the Jacobian's derivative)."""
        if self._fast_grad is None or q.shape[0] == 0 or (torch.is_grad_enabled() and q.requires_grad):
            return None
        q64 = _numpy64(q)
        J = torch.from_numpy(self.robot.jacobian(q64, f, reference, backend="numba")).to(self.dtype)
        if not with_pose:
            return J, None
        T = self.robot.forward_kinematics(q64, (f,), backend="numba")[:, 0]
        return J, torch.from_numpy(T).to(self.dtype)

    def _scatter(self, cols: torch.Tensor, vcols) -> torch.Tensor:
        """Compact columns ``(n, B, k)`` into ``(nv, B, k)``, summing repeats (mimic)."""
        if vcols is None:
            return cols
        J = cols.new_zeros((self.nv,) + cols.shape[1:])
        return J.index_add(0, vcols, cols)

    def _columns(self, plan: _Plan, H, X, wv: bool):
        """Space-Jacobian columns of the plan's joints, compact: ``(cols, vcols)``
        with ``cols (n, B, k)`` and ``vcols`` their velocity indices (None when
        they are exactly ``0..nv-1``). ``wv``: ``k = 6``, rows ``(w; v)``;
        else ``k = 12``: ``v``, ``w``, ``w`` rolled once and twice."""
        key = ("columns", wv)
        if key not in plan.cache:
            robot = self.robot
            one = [i for i in plan.links if robot.link_type[i] in (REVOLUTE, PRISMATIC)]
            multi = [i for i in plan.links if i in self._multi]
            ikw = dict(dtype=torch.long, device=self.device)
            parents = [plan.parent_row[i] for i in one]
            # A contiguous run of parent rows is a slice, not a gather.
            run = parents == list(range(parents[0], parents[0] + len(parents))) if parents else False
            forms = self._col_wv if wv else self._col_vw
            vcols = [int(robot.link_v[i]) for i in one]
            for i in multi:
                vcols += range(int(robot.link_v[i]), int(robot.link_v[i]) + self._multi[i]["nb"])
            plan.cache[key] = (
                slice(parents[0], parents[0] + len(parents)) if run else torch.tensor(parents, **ikw),
                forms[one] if one else None, multi,
                None if vcols == list(range(self.nv)) else torch.tensor(vcols, **ikw))
        parents, forms, multi, vcols = plan.cache[key]
        B = H.shape[2]
        pieces = []
        if forms is not None:
            Xp = X[parents] if isinstance(parents, slice) else X.index_select(0, parents)
            pieces.append(torch.bmm(Xp.transpose(1, 2), forms))  # (n, B, k)
        for i in multi:
            m = self._multi[i]
            frame = m["N"] @ H[plan.row[i]]  # the motion frame: K △ H_chain, (8, B)
            Y = _monomials(frame[None])[0].t() @ (m["wv"] if wv else m["vw"])  # (B, nb k)
            pieces.append(Y.view(B, m["nb"], -1).transpose(0, 1))
        if not pieces:
            return X.new_zeros((self.nv, B, 6 if wv else 12)), None
        return (pieces[0] if len(pieces) == 1 else torch.cat(pieces, 0)), vcols

    def _multi_joint_h(self, qT: torch.Tensor, i: int) -> torch.Tensor:
        """``H`` of link i's floating / planar joint, ``(8, B)``, from ``qT (nq, B)``."""
        k = int(self.robot.link_q[i])
        if self.robot.link_type[i] == FLOATING:
            p, quat = qT[k:k + 3], qT[k + 3:k + 7]
            norm = torch.sqrt((quat * quat).sum(0, keepdim=True))
            if bool((norm < 1e-12).any()):
                raise InvalidInputError("q: a floating joint's quaternion (qx qy qz qw) is zero")
            quat = quat / norm
            qv, q0 = quat[:3], quat[3:4]
            G = torch.cat([q0, 2 * qv, -0.5 * (p * qv).sum(0, keepdim=True), q0 * p + _cross_c(p, qv)], 0)
        else:
            x, y, half = qT[k:k + 1], qT[k + 1:k + 2], 0.5 * qT[k + 2:k + 3]
            c, s = torch.cos(half), torch.sin(half)
            z = torch.zeros_like(c)
            G = torch.cat([c, z, z, 2 * s, z, c * x + s * y, c * y - s * x, z], 0)
        return self._multi[i]["W"] @ G


# ---------------------------------------------------------------------------
# The CPU fast path
# ---------------------------------------------------------------------------


def _fast_grad_plan(robot: Robot):
    """The backward's constants, or None when the fast path does not apply:
    numba missing, no joints, or a floating / planar joint."""
    if robot.nq == 0 or np.isin(robot.link_type, (FLOATING, PLANAR)).any():
        return None
    try:
        from ._torch_grad import FKGradPlan
    except ImportError:
        return None
    return FKGradPlan(robot)


def _numpy64(q: torch.Tensor) -> np.ndarray:
    """``q (B, nq)`` as a float64 numpy array (no copy when it already is one)."""
    return q.detach().cpu().numpy().astype(np.float64, copy=False)


class _FastFK(torch.autograd.Function):
    """The compiled FK, ``q (B, nq) -> T (B, n, 4, 4)``, with the exact
    backward of ``_torch_grad.py`` (first order only)."""

    @staticmethod
    def forward(ctx, q, tr, frames):
        robot = tr.robot
        q64 = _numpy64(q)
        # The backward needs every link's pose (the joints' screws), not only frames'.
        T_all = robot.forward_kinematics(q64, backend="numba")
        T = T_all if frames == tr._all_frames else T_all[:, list(frames)]
        ctx.T_all, ctx.frames, ctx.tr = T_all, np.asarray(frames, dtype=np.int64), tr
        return torch.from_numpy(np.ascontiguousarray(T)).to(tr.dtype)

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, G):
        from ._torch_grad import fk_vjp

        tr = ctx.tr
        try:
            G64 = G.detach().cpu().numpy()
        except RuntimeError:  # a batched G (vmap, autograd.functional.jacobian(vectorize=True))
            return _fk_vjp_torch(tr, ctx.T_all, G, ctx.frames).to(tr.dtype), None, None
        grad = fk_vjp(tr._fast_grad, ctx.T_all, G64, ctx.frames)
        return torch.from_numpy(grad).to(tr.dtype), None, None


def _fk_vjp_torch(tr: "TorchRobot", T_all: np.ndarray, G: torch.Tensor, frames: np.ndarray) -> torch.Tensor:
    """``_torch_grad.fk_vjp`` in torch ops (matrix products only, so that vmap
    can batch it): ``dL/dq_k = mult_k xi_k . sum_{f below k} (alpha(A_f), A_f[:3, 3])``,
    ``A_f = G_f T_f^T``, the joint screw ``xi_k = Ad_{T_k} xi_k^local``."""
    plan, robot = tr._fast_grad, tr.robot
    F = len(robot.frame_names)
    kw = dict(dtype=torch.float64, device=G.device)
    T = torch.as_tensor(T_all, **kw)  # (B, F, 4, 4)
    pick = torch.zeros((F, len(frames)), **kw)
    pick[torch.as_tensor(frames), torch.arange(len(frames))] = 1.0
    A = G.to(torch.float64) @ T[:, torch.as_tensor(frames)].transpose(-1, -2)  # (B, n, 4, 4)
    c = torch.stack([A[..., 2, 1] - A[..., 1, 2], A[..., 0, 2] - A[..., 2, 0], A[..., 1, 0] - A[..., 0, 1],
                     A[..., 0, 3], A[..., 1, 3], A[..., 2, 3]], -1)  # (B, n, 6)
    S = (torch.tensor(robot.ancestors.T, **kw) @ pick) @ c  # subtree sums, (B, F, 6)
    R, p = T[..., :3, :3], T[..., :3, 3]
    xl = torch.as_tensor(plan.xi_local, **kw)[..., None]  # (F, 6, 1)
    w = (R @ xl[:, :3]).squeeze(-1)
    v = (R @ xl[:, 3:]).squeeze(-1) + torch.stack(
        [p[..., 1] * w[..., 2] - p[..., 2] * w[..., 1], p[..., 2] * w[..., 0] - p[..., 0] * w[..., 2],
         p[..., 0] * w[..., 1] - p[..., 1] * w[..., 0]], -1)
    per_link = (w * S[..., :3]).sum(-1) + (v * S[..., 3:]).sum(-1)  # (B, F)
    to_q = torch.zeros((F, plan.nq), **kw)
    one = np.flatnonzero(plan.q_index >= 0)
    to_q[torch.as_tensor(one), torch.as_tensor(plan.q_index[one])] = torch.as_tensor(plan.mult[one], **kw)
    return per_link @ to_q


# ---------------------------------------------------------------------------
# Tensor helpers; components on dim -2, the batch on dim -1
# ---------------------------------------------------------------------------


def _flat(q: torch.Tensor) -> torch.Tensor:
    """``(..., nq) -> (B, nq)`` (also for ``nq = 0``)."""
    return q.reshape(math.prod(q.shape[:-1]), q.shape[-1])


def _monomials(H: torch.Tensor) -> torch.Tensor:
    """``(n, 8, B) -> (n, 32, B)``: the products ``H_r ⊗ H`` the forms act on."""
    return (H[:, :4, None, :] * H[:, None, :, :]).flatten(1, 2)


def _cross_c(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    x0, x1, x2 = x[..., 0, :], x[..., 1, :], x[..., 2, :]
    y0, y1, y2 = y[..., 0, :], y[..., 1, :], y[..., 2, :]
    return torch.stack([x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0], -2)


def _dot_c(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return (x * y).sum(-2, keepdim=True)


def _product_c(h1: torch.Tensor, h2: torch.Tensor) -> torch.Tensor:
    """The homogeneous triangle product, ``h1`` applied first (screw.py's ``_product``)."""
    w1, a1, c1, b1 = h1[..., :1, :], h1[..., 1:4, :], h1[..., 4:5, :], h1[..., 5:8, :]
    w2, a2, c2, b2 = h2[..., :1, :], h2[..., 1:4, :], h2[..., 4:5, :], h2[..., 5:8, :]
    w = w1 * w2 - _dot_c(a1, a2) / 4
    a = w2 * a1 + w1 * a2 - 0.5 * _cross_c(a1, a2)
    c = w2 * c1 + w1 * c2 - (_dot_c(a1, b2) + _dot_c(a2, b1)) / 4
    b = w2 * b1 + w1 * b2 - 0.5 * (_cross_c(a1, b2) + _cross_c(b1, a2)) + c2 * a1 + c1 * a2
    return torch.cat([w, a, c, b], -2)


def _normalize_c(h: torch.Tensor) -> torch.Tensor:
    """screw.py's ``_normalize``: scale to ``|H| = 1``, then project onto
    ``w c + a.b/4 = 0``. Differentiable: ``|H|`` of a displacement is never 0."""
    n = torch.sqrt(h[..., :1, :] ** 2 + _dot_c(h[..., 1:4, :], h[..., 1:4, :]) / 4)
    h = h / n
    w, a, c, b = h[..., :1, :], h[..., 1:4, :], h[..., 4:5, :], h[..., 5:8, :]
    k = w * c + _dot_c(a, b) / 4
    return torch.cat([w, a, c - k * w, b - k * a], -2)


def _check_reference(reference: str) -> None:
    if reference not in REFERENCES:
        raise InvalidInputError(f"reference: expected one of {REFERENCES}, got {reference!r}")


def _main(argv=None) -> int:  # pragma: no cover - a thin command line
    import sys

    argv = sys.argv[1:] if argv is None else argv
    if "--measure-float32" not in argv:
        print("usage: python -m finite_screw.torch_backend --measure-float32 [--out results] "
              "[--robots all|a,b] [--configs N] [--seed S]", file=sys.stderr)
        return 2
    from finite_screw.validation.float32_error import main

    return main(argv)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main())
