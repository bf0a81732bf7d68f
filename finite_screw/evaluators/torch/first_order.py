"""The torch evaluator: a :class:`~finite_screw.model.Model` packed once for torch.

The math is the numpy evaluator's (``evaluators/numpy/``), vectorised over
the batch and over the nodes of each level of the tree:

- The chain's finite screw of a node is ``S_j △ S_chain(parent)``
  (docs/chains.md), in homogeneous form ``H = (w, a, c, b)``
  (docs/conventions.md: the triangle product of Eq. 13 made bilinear, no
  division, so exact and differentiable at half-turns). A 1-DoF joint at
  value ``x = mult q + offset`` has ``H_j = alpha e + beta u``, ``e`` the
  identity, with ``(alpha, beta) = (cos x/2, sin x/2)`` and
  ``u = (0, 2 s, 0, 2 r x s)`` (revolute, Eq. 3) or ``(alpha, beta) = (1, x)``
  and ``u = (0, 0, 0, s)`` (prismatic). The product being bilinear,
  ``H_chain = alpha H_parent + beta L_u H_parent`` with a constant 8x8
  ``L_u`` per node: one batched matrix product per level of the tree.
  Fixed joints add no level: a fixed node shares its moving ancestor's ``H``.
  Multi-DoF joints (floating, planar, ball) are ``K G(x) K^-1``
  (docs/model.md), one product each.
- ``T(H) @ M`` and the derivative law's Jacobian column ``Ad_{H_parent} xi``
  (Eq. 22-25, docs/jacobians.md) are quadratic forms in ``H`` (times
  ``|H|^2 = w^2 + |a|^2/4``, which the chain keeps at 1: every joint's ``H``
  is a unit dual quaternion): a constant per-node matrix times the 32
  products ``H_r ⊗ H`` (``H_r = (w, a)``), one batched matrix product for
  all targets. ``M`` is folded into the pose's matrix and the mimic
  multiplier into the column's. The matrices are built in float64 and cast
  once, so in float32 the only error is the evaluation's (measured by
  ``python -m finite_screw.validation.float32_error``).

Tensors are component-major inside, ``(nodes, 8, batch)``, so that every
elementwise operation runs over the batch, contiguous. Everything here is
plain torch on tensors: it runs under autograd to any order, under
``torch.compile(fullgraph=True)`` and under ``torch.func`` transforms. Input
checks live in :class:`~finite_screw.torch_backend.TorchRobot`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import torch

from ...errors import InvalidInputError
from ...homogeneous import product as _product
from ...model import BALL, BASIS, FIXED, FLOATING, ONE_DOF, PLANAR, PRISMATIC, WIDTHS, Model
from ...screw import FiniteScrew
from .algebra import normalize, product
from .joints import MOTIONS, ONE_DOF_U

__all__ = ["TorchConstants", "Plan", "as_tensor"]


def as_tensor(x, name: str, width: int) -> torch.Tensor:
    """``x`` as a tensor of shape ``(..., width)`` (a tensor as it is, anything
    else through a float64 array), its dtype and device not yet changed;
    InvalidInputError naming ``name`` otherwise. The one shape check of the
    torch paths' ``q``, ``v`` and ``a``."""
    if not torch.is_tensor(x):
        try:
            x = torch.as_tensor(np.asarray(x, dtype=np.float64))
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"{name}: cannot convert to a float array ({exc})") from None
    if x.ndim < 1 or x.shape[-1] != width:
        raise InvalidInputError(f"{name}: expected shape (..., {width}), got {tuple(x.shape)}")
    return x

MULTI = (FLOATING, PLANAR, BALL)


# ---------------------------------------------------------------------------
# Constants of the homogeneous algebra, in float64 with exact coefficients
# ---------------------------------------------------------------------------

# The pose and the adjoint are quadratic in ``H`` and never multiply two dual
# components, so they are linear in the 32 products ``H_r ⊗ H`` (``H_r = H[:4]
# = (w, a)``), 26 of them distinct. ``monomials`` computes all 32 in one
# broadcast product (cheaper than gathering 26); the forms put each
# real x real coefficient on one of its two copies.


@lru_cache(maxsize=1)
def _product_tensor() -> np.ndarray:
    """``C (8, 8, 8)``: ``(H1 △ H2)_k = sum_ij C[k, i, j] H1_i H2_j`` (docs/conventions.md),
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
    """``|H|^2 [R | p]``, row-major ``(12,)``: docs/conventions.md's ``H -> T`` times ``|H|^2``."""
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
    ``|H|^2 (R w; R v + p x R w)`` (docs/conventions.md) where ``w c + a.b/4 = 0``."""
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
def _pose_form() -> np.ndarray:
    """``P_pose (32, 12)``."""
    return _quadratic_form(_scaled_pose, 12)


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
# The packing
# ---------------------------------------------------------------------------


class TorchConstants:
    """A :class:`Model`'s constants as tensors of one dtype and device.

    Per node: ``u`` and ``L_u`` of its 1-DoF joint, the form of ``T(H) @ M``
    (32 x 16, row-major 4x4 less its constant last row) and of its joint's
    Jacobian column ``Ad_{H_parent} xi`` (mimic multiplier folded in), in
    ``(w; v)`` order (32 x 6) and as ``(v, w, w rolled twice)`` (32 x 12).
    The forms give ``|H|^2`` times the value; every joint's ``H`` is a unit
    dual quaternion, so the chain keeps ``|H|^2 = 1`` to rounding
    (~sqrt(depth) ulp) and the forms are used as they are: no division.

    Multi-DoF nodes (floating, planar, ball): ``H_j = W G(x)`` with ``W`` the
    constant map ``G -> K^-1 △ G △ K``; the motion frame's ``H`` is
    ``N_K H_chain`` (``K`` first), and the columns are the kind's local basis
    (``model.BASIS``) moved by it.
    """

    def __init__(self, model: Model, dtype: torch.dtype, device: torch.device):
        self.model = model
        self.dtype, self.device = dtype, device
        kw = dict(dtype=dtype, device=device)
        N = model.n_nodes
        kind = model.kind
        # Moving nodes, their moving depth, and each node's nearest moving
        # ancestor-or-self (-1: none, the identity).
        self.moving = kind != FIXED
        self.mdepth = np.zeros(N, dtype=int)
        self.src = np.full(N, -1)
        for i in range(N):
            p = model.parent[i]
            above = self.src[p] if p >= 0 else -1
            self.src[i] = i if self.moving[i] else above
            self.mdepth[i] = (self.mdepth[above] if above >= 0 else 0) + int(self.moving[i])
        self.multi_mask = np.isin(kind, MULTI)

        P_pose = _pose_form()
        self.u = np.zeros((N, 8))
        self.L = np.zeros((N, 8, 8))
        pose = np.zeros((N, 32, 16))
        col_vw = np.zeros((N, 32, 12))
        col_wv = np.zeros((N, 32, 6))
        for i in range(N):
            code, xi = kind[i], model.xi[i]
            if code in ONE_DOF_U:
                self.u[i] = ONE_DOF_U[code](xi)
            self.L[i] = _left_matrix(self.u[i])
            # (T(H) M)_top = T(H)_top @ M: each row right-multiplied by M.
            pose[i, :, :12] = P_pose @ np.kron(np.eye(3), model.M[i])
            if code in ONE_DOF:
                P = model.mult[i] * _adjoint_form(xi)
                col_wv[i], col_vw[i] = P, _vw_rolled(P)
        self.pose = torch.tensor(pose, **kw)
        self.col_vw = torch.tensor(col_vw, **kw)
        self.col_wv = torch.tensor(col_wv, **kw)
        e = np.zeros((8, 1))
        e[0] = 1.0
        self.identity = torch.tensor(e, **kw)

        self.multi: dict[int, dict] = {}
        for i in np.flatnonzero(self.multi_mask):
            hK = FiniteScrew.from_matrix(model.K[i]).homogeneous
            hKinv = FiniteScrew(hK).inverse().homogeneous
            wv = [_adjoint_form(t) for t in BASIS[kind[i]]]
            vw = [_vw_rolled(f) for f in wv]
            self.multi[int(i)] = dict(
                code=int(kind[i]), q=int(model.q_index[i]),
                W=torch.tensor(_right_matrix(hK) @ _left_matrix(hKinv), **kw),
                N=torch.tensor(_left_matrix(hK), **kw),
                wv=torch.tensor(np.concatenate(wv, 1), **kw),
                vw=torch.tensor(np.concatenate(vw, 1), **kw),
                nb=len(wv))

        # ancestors[n, m]: m is n or above it (masks a whole-tree plan's columns to one node's).
        self.ancestors = torch.tensor(model.ancestors, **kw)
        self._plans: dict = {}
        self.all_nodes = tuple(range(N))
        self.plan(self.all_nodes)  # built now: a traced call without its own plan uses it

    def plan(self, nodes: tuple) -> "Plan":
        """The (cached) plan for ``nodes`` (a tuple of node indices). Under
        ``torch.compile`` a plan that is not cached cannot be built (its
        schedule is read off numpy arrays): callers fall back on the
        whole-tree plan (:meth:`_traced_plan`)."""
        plan = self._plans.get(nodes)
        if plan is None:
            plan = Plan(self, nodes)
            if len(self._plans) < 256:  # node subsets come from callers: keep the cache bounded
                self._plans[nodes] = plan
        return plan

    # ------------------------------------------------------------------ evaluation; qT is (nq, B)

    def _traced_plan(self, nodes: tuple):
        """``(plan, rows of nodes, pose forms of nodes, whole)``: the cached plan,
        or under ``torch.compile`` without one the whole tree's (``whole`` True)."""
        plan = self._plans.get(nodes)
        if plan is None and torch.compiler.is_compiling():
            whole = self._plans[self.all_nodes]
            rows = [whole.target_row_list[n] for n in nodes]
            return whole, rows, self.pose[list(nodes)], True
        plan = self.plan(nodes) if plan is None else plan
        return plan, plan.target_row_list, plan.pose_forms, False

    def poses(self, qT: torch.Tensor, nodes: tuple) -> torch.Tensor:
        """``T_world_node`` of ``nodes``, frame-major ``(n, B, 4, 4)``, each node contiguous."""
        plan, rows, forms, whole = self._traced_plan(nodes)
        H = plan.chain(qT)
        H = H.index_select(0, torch.tensor(rows, device=H.device)) if whole else H.index_select(0, plan.target_rows)
        T = torch.bmm(monomials(H).transpose(1, 2), forms)  # (n, B, 16)
        T[..., 15] += 1  # the last row (0, 0, 0, 1), exact
        return T.view(T.shape[0], T.shape[1], 4, 4)

    def finite_screws(self, qT: torch.Tensor, nodes: tuple) -> torch.Tensor:
        """Normalised ``H`` of ``nodes``, ``(n, 8, B)``."""
        plan = self.plan(nodes)
        return normalize(plan.chain(qT).index_select(0, plan.target_rows), dim=-2)

    def joint_screws(self, qT: torch.Tensor) -> torch.Tensor:
        """The space Jacobian ``(nv, B, 6)`` in ``(w; v)``."""
        plan = self.plan(self.all_nodes)
        H = plan.chain(qT)
        cols, vcols = self._columns(plan, H, monomials(H), wv=True)
        return self._scatter(cols, vcols)

    def jacobian_and_pose(self, qT: torch.Tensor, node: int, reference: str):
        """``(J (B, 6, nv), T_world_node (B, 4, 4))``."""
        plan, rows, forms, whole = self._traced_plan((node,))
        H = plan.chain(qT)
        X = monomials(H)  # (rows, 32, B)
        Y = X[rows[0]].t() @ (_frame_form(forms[0]) if whole else plan.frame_form)  # (B, 22)
        Y[:, 15] += 1
        T = Y[:, :16].view(-1, 4, 4)
        cols, vcols = self._columns(plan, H, X, wv=False)  # (n, B, 12): v, w, w rolled twice
        if whole:  # only the joints between the node and the root move it
            cols = cols * self.ancestors[node].index_select(0, plan.column_nodes)[:, None, None]
        v, w = cols[..., :3], cols[..., 3:6]
        if reference != "world":
            # The frame origin's velocity v + w x p (docs/jacobians.md).
            v = torch.addcmul(torch.addcmul(v, cols[..., 6:9], Y[:, 19:22]), cols[..., 9:12], Y[:, 16:19],
                              value=-1)
        if reference == "local":
            R = T[:, :3, :3]  # (R^T x)_k = sum_i x_i R_ik
            v, w = (v[..., None] * R).sum(-2), (w[..., None] * R).sum(-2)
        J = self._scatter(torch.cat([v, w], -1), vcols)  # (nv, B, 6)
        return J.permute(1, 2, 0), T

    # ------------------------------------------------------------------ pieces

    def _scatter(self, cols: torch.Tensor, vcols) -> torch.Tensor:
        """Compact columns ``(n, B, k)`` into ``(nv, B, k)``, summing repeats (mimic)."""
        if vcols is None:
            return cols
        J = cols.new_zeros((self.model.nv,) + cols.shape[1:])
        return J.index_add(0, vcols, cols)

    def _columns(self, plan: "Plan", H, X, wv: bool):
        """Space-Jacobian columns of the plan's joints, compact: ``(cols, vcols)``
        with ``cols (n, B, k)`` and ``vcols`` their velocity indices (None when
        they are exactly ``0..nv-1``). ``wv``: ``k = 6``, rows ``(w; v)``;
        else ``k = 12``: ``v``, ``w``, ``w`` rolled once and twice."""
        parents, forms, multi, vcols = plan.columns[wv]
        B = H.shape[2]
        pieces = []
        if forms is not None:
            Xp = X[parents] if isinstance(parents, slice) else X.index_select(0, parents)
            pieces.append(torch.bmm(Xp.transpose(1, 2), forms))  # (n, B, k)
        for i in multi:
            m = self.multi[i]
            frame = m["N"] @ H[plan.row[i]]  # the motion frame: K △ H_chain, (8, B)
            Y = monomials(frame[None])[0].t() @ (m["wv"] if wv else m["vw"])  # (B, nb k)
            pieces.append(Y.view(B, m["nb"], -1).transpose(0, 1))
        if not pieces:
            return X.new_zeros((self.model.nv, B, 6 if wv else 12)), None
        return (pieces[0] if len(pieces) == 1 else torch.cat(pieces, 0)), vcols

    def multi_joint_h(self, qT: torch.Tensor, i: int) -> torch.Tensor:
        """``H`` of node i's floating / planar / ball joint, ``(8, B)``, from
        ``qT (nq, B)``: ``K G(x) K^-1`` (the quaternion is normalised; a zero
        one is refused by the caller's input check)."""
        m = self.multi[i]
        k, code = m["q"], m["code"]
        G = MOTIONS[code](qT[k:k + WIDTHS[code][0]], dim=0)
        return m["W"] @ G


class Plan:
    """The schedule and constants that give ``H_chain`` for a set of target nodes.

    Rows of the stack it builds: row 0 is the identity, then the moving nodes
    the targets need (a target needs its moving ancestors-or-self), ordered by
    moving depth (the number of moving joints from the root), multi-DoF nodes
    last within a level. ``target_rows[k]``: the row whose ``H`` target
    ``nodes[k]`` uses (its nearest moving ancestor-or-self).
    """

    def __init__(self, tm: TorchConstants, nodes: tuple):
        model = tm.model
        kw = dict(dtype=tm.dtype, device=tm.device)
        ikw = dict(dtype=torch.long, device=tm.device)
        moving, mdepth, src, multi = tm.moving, tm.mdepth, tm.src, tm.multi_mask
        self.tm = tm

        need = set()
        for n in nodes:
            need.update(int(g) for g in np.flatnonzero(model.ancestors[n] & moving))
        links = sorted(need, key=lambda i: (mdepth[i], bool(multi[i]), i))
        self.links = links
        self.row = {link: r + 1 for r, link in enumerate(links)}
        row_of = lambda i: 0 if i < 0 else self.row[i]  # noqa: E731
        self.target_rows = torch.tensor([row_of(src[n]) for n in nodes], **ikw)
        self.target_row_list = [row_of(src[n]) for n in nodes]
        self.pose_forms = tm.pose[list(nodes)]  # (n, 32, 16)
        # Each moving node's parent row: its nearest moving strict ancestor.
        self.parent_row = {i: row_of(src[model.parent[i]] if model.parent[i] >= 0 else -1) for i in links}

        arr = np.array(links, dtype=int)
        simple = ~multi[arr] if len(arr) else np.zeros(0, bool)
        self.any_simple = bool(simple.any())
        self.q_index = torch.tensor(np.where(simple, model.q_index[arr], 0) if len(arr) else [], **ikw)
        self.mult = torch.tensor(np.where(simple, model.mult[arr], 0.0)[:, None] if len(arr)
                                 else np.zeros((0, 1)), **kw)
        self.offset = torch.tensor(np.where(simple, model.offset[arr], 0.0)[:, None] if len(arr)
                                   else np.zeros((0, 1)), **kw)
        pris = model.kind[arr] == PRISMATIC if len(arr) else np.zeros(0, bool)
        self.prismatic = torch.tensor(pris[:, None], device=tm.device) if pris.any() else None

        # Levels: (start, simple count, parent gather (None: the previous
        # level, in order), L_u's, u's, multi-DoF rows, previous start, first level).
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
            L = torch.tensor(np.stack([tm.L[i] for i in idx[:n_simple]]) if n_simple
                             else np.zeros((0, 8, 8)), **kw)
            u = torch.tensor(np.stack([tm.u[i] for i in idx[:n_simple]])[:, :, None] if n_simple
                             else np.zeros((0, 8, 1)), **kw)
            multi_rows = [(start + k, i) for k, i in enumerate(idx) if multi[i]]
            self.levels.append((start, n_simple, gather, L, u, multi_rows, prev_start, d == 1))
            prev_start, prev_n = start, stop - start

        # The Jacobian's constants (built here, not on first use, so that a
        # traced call finds them): per layout, (parent rows, forms, multi-DoF
        # nodes, velocity indices).
        one = [i for i in links if model.kind[i] in ONE_DOF]
        multi_nodes = [i for i in links if i in tm.multi]
        parents = [self.parent_row[i] for i in one]
        # A contiguous run of parent rows is a slice, not a gather.
        run = parents == list(range(parents[0], parents[0] + len(parents))) if parents else False
        vcols = [int(model.v_index[i]) for i in one]
        for i in multi_nodes:
            vcols += range(int(model.v_index[i]), int(model.v_index[i]) + tm.multi[i]["nb"])
        prow = slice(parents[0], parents[0] + len(parents)) if run else torch.tensor(parents, **ikw)
        vc = None if vcols == list(range(model.nv)) else torch.tensor(vcols, **ikw)
        self.columns = {wv: (prow, (tm.col_wv if wv else tm.col_vw)[one] if one else None, multi_nodes, vc)
                        for wv in (True, False)}
        if len(nodes) == 1:
            self.frame_form = _frame_form(self.pose_forms[0])
        # The node of each compact column, in order.
        self.column_nodes = torch.tensor(one + [i for i in multi_nodes for _ in range(tm.multi[i]["nb"])], **ikw)

    def chain(self, qT: torch.Tensor) -> torch.Tensor:
        """The stack of ``H_chain`` (unnormalised), ``(1 + n, 8, B)``; ``qT`` is ``(nq, B)``."""
        tm = self.tm
        B = qT.shape[1]
        identity = tm.identity.expand(1, 8, B)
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
                    pieces.append(torch.addcmul(a * tm.identity, b, u))
                else:
                    hp = prev if gather is None else prev.index_select(0, gather)
                    pieces.append(torch.addcmul(hp * a, torch.bmm(L, hp), b))
            for r, i in multi_rows:
                hj = tm.multi_joint_h(qT, i)  # (8, B)
                hp = prev[self.parent_row[i] - prev_start]
                pieces.append(product(hj, hp, dim=-2)[None])
            prev = pieces[0] if len(pieces) == 1 else torch.cat(pieces, 0)
            out.append(prev)
        return out[0] if len(out) == 1 else torch.cat(out, 0)


def _frame_form(P: torch.Tensor) -> torch.Tensor:
    """A node's pose form ``(32, 16)`` -> ``(32, 22)``: the pose and its origin
    rolled twice, ``(p_y, p_z, p_x)`` and ``(p_z, p_x, p_y)``, for ``w x p``."""
    return torch.cat([P, P[:, [7, 11, 3]], P[:, [11, 3, 7]]], 1)


# ---------------------------------------------------------------------------
# Tensor helpers; components on dim -2, the batch on dim -1
# ---------------------------------------------------------------------------


def monomials(H: torch.Tensor) -> torch.Tensor:
    """``(n, 8, B) -> (n, 32, B)``: the products ``H_r ⊗ H`` the forms act on."""
    return (H[:, :4, None, :] * H[:, None, :, :]).flatten(1, 2)
