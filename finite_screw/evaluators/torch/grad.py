"""The exact backward of FK: the vector-Jacobian product ``dL/dq`` from the poses.

:class:`~finite_screw.torch_backend.TorchRobot`'s CPU fast path computes FK
with the compiled evaluator, outside autograd; this module gives its
gradient. A 1-DoF joint ``k`` at velocity ``qdot_k`` moves every node ``f``
below it with the spatial twist ``xi_k(q) qdot_k`` (the derivative law,
Eq. 22-25, docs/jacobians.md), so ``dT_f/dq_k = hat(xi_k) T_f`` and, with
``G_f = dL/dT_f`` and ``A_f = G_f T_f^T``,

    dL/dq_k = <A_f, hat(xi_k)> summed over f in subtree(k)
            = xi_k^w . sum_f alpha(A_f) + xi_k^v . sum_f A_f[:3, 3],

``alpha(A) = (A21 - A12, A02 - A20, A10 - A01)``. The joint's spatial screw
is read off its own node's pose: ``xi_k(q) = Ad_{T_k} xi_k^local`` with the
constant ``xi_k^local = Ad_{M_k^-1} xi_k`` (``T_k = D_k M_k`` and the
joint's own motion leaves its screw fixed, so ``Ad_{D_k} xi_k =
Ad_{D_parent} xi_k``). A mimic follower adds ``mult`` times its term into its
leader's entry.

One formula, :class:`FKGrad`, two executions over the same constants:

- :meth:`FKGrad.vjp_compiled`: one compiled pass over the batch (numba,
  imported on first use: ``pip install 'finite-screw[fast]'``), the default;
- :meth:`FKGrad.vjp_torch`: the same sums as torch matrix products, which
  ``vmap`` can batch and autograd can differentiate again (the poses given
  as a differentiable function of ``q`` make the gradient differentiable).

1-DoF joints only: a multi-DoF joint's ``q`` is not its velocity.
"""

from __future__ import annotations

import numpy as np

from ...model import ONE_DOF, Model

__all__ = ["FKGrad", "gradient_rows", "stacked_gradient_rows"]


class FKGrad:
    """A model's constants for the backward (every joint 1-DoF)."""

    def __init__(self, model: Model):
        N = model.n_nodes
        one = np.isin(model.kind, ONE_DOF)
        if np.any(~one & (model.kind != 0)):
            raise ValueError("FKGrad: 1-DoF joints only")
        self.parent = np.ascontiguousarray(model.parent, dtype=np.int64)
        self.q_index = np.where(one, model.q_index, -1).astype(np.int64)
        self.mult = np.ascontiguousarray(model.mult, dtype=np.float64)
        self.nq = int(model.nq)
        self.ancestors = model.ancestors
        xi_local = np.zeros((N, 6))
        for k in np.flatnonzero(one):
            # Ad_{M^-1} (w; v) = (R^T w; R^T (v - p x w)).
            M = model.M[k]
            R, p = M[:3, :3], M[:3, 3]
            w, v = model.xi[k, :3], model.xi[k, 3:]
            xi_local[k] = np.concatenate([R.T @ w, R.T @ (v - np.cross(p, w))])
        self.xi_local = xi_local
        self._torch_constants: dict = {}

    # ------------------------------------------------------------------ compiled

    def vjp_compiled(self, T_all: np.ndarray, G_rows: np.ndarray, first_row: np.ndarray, row_step: np.ndarray,
                     out_nodes: np.ndarray) -> np.ndarray:
        """``dL/dq (B, nq)``; ``T_all (N, B, 4, 4)`` float64, frame-major; the gradient of
        the pose of ``out_nodes[m]`` at configuration ``b`` is
        ``G_rows[first_row[m] + b * row_step[m]]`` (``G_rows (R, 4, 4)``
        float64, any strides): a step of 0 is a gradient broadcast over the
        batch (that of a ``.sum()``), stored once (``gradient_rows``)."""
        # On the calling thread: numba's threads made a forward + backward
        # pass at batch 1000 on panda ~3x slower (2 shared cores, and torch's
        # OpenMP threads still spinning after its own ops), and did not pay
        # at batch 32768 either.
        return _compiled_kernel()(np.ascontiguousarray(T_all, dtype=np.float64), G_rows,
                                  np.asarray(first_row, dtype=np.int64), np.asarray(row_step, dtype=np.int64),
                                  out_nodes, self.parent, self.q_index, self.mult, self.xi_local, self.nq)

    # ------------------------------------------------------------------ torch

    def vjp_torch(self, T_all, G, out_nodes: tuple):
        """``dL/dq (B, nq)`` in torch ops; ``T_all (B, N, 4, 4)``, ``G (B, n, 4, 4)``
        tensors of one dtype. Differentiable in both."""
        import torch

        key = (out_nodes, G.dtype, G.device)
        c = self._torch_constants.get(key)
        if c is None:
            kw = dict(dtype=G.dtype, device=G.device)
            out = np.asarray(out_nodes, dtype=np.int64)
            # pick[k, m]: node k is out_nodes[m] or above it (the subtree sum's terms).
            pick = torch.as_tensor(self.ancestors[out].T.astype(np.float64), **kw)
            to_q = np.zeros((len(self.parent), self.nq))
            one = np.flatnonzero(self.q_index >= 0)
            np.add.at(to_q, (one, self.q_index[one]), self.mult[one])
            c = (torch.as_tensor(out, device=G.device), pick,
                 torch.as_tensor(self.xi_local, **kw)[..., None], torch.as_tensor(to_q, **kw))
            if len(self._torch_constants) < 64:
                self._torch_constants[key] = c
        out, pick, xl, to_q = c
        T = T_all.to(G.dtype)
        A = G @ T.index_select(1, out).transpose(-1, -2)  # (B, n, 4, 4)
        terms = torch.stack([A[..., 2, 1] - A[..., 1, 2], A[..., 0, 2] - A[..., 2, 0],
                             A[..., 1, 0] - A[..., 0, 1], A[..., 0, 3], A[..., 1, 3], A[..., 2, 3]], -1)
        S = pick @ terms  # subtree sums, (B, N, 6)
        R, p = T[..., :3, :3], T[..., :3, 3]
        w = (R @ xl[:, :3]).squeeze(-1)
        v = (R @ xl[:, 3:]).squeeze(-1) + torch.linalg.cross(p, w)
        per_node = (w * S[..., :3]).sum(-1) + (v * S[..., 3:]).sum(-1)  # (B, N)
        return per_node @ to_q


def gradient_rows(grads) -> tuple:
    """Output poses' gradients, one ``(B, 4, 4)`` tensor each, as
    :meth:`FKGrad.vjp_compiled` takes them: ``(G_rows, first_row, row_step)``.
    A gradient broadcast over the batch (stride 0: that of a ``.sum()``) is
    one row; stacking the gradients into ``(B, n, 4, 4)`` instead cost a
    third of a forward + backward pass at batch 1000 (panda). RuntimeError
    for a batched (vmap) gradient, or one that requires grad, which numpy
    cannot take."""
    parts, first_row, row_step, r = [], [], [], 0
    for g in grads:
        a = g.numpy()  # numpy, not torch, slices: a torch op per frame cost more than the pass's share
        once = a.shape[0] == 1 or a.strides[0] == 0
        parts.append(a[:1] if once else a)
        first_row.append(r)
        row_step.append(0 if once else 1)
        r += parts[-1].shape[0]
    rows = parts[0] if len(parts) == 1 else np.concatenate(parts)
    return rows.astype(np.float64, copy=False), first_row, row_step


def stacked_gradient_rows(G) -> tuple:
    """``G (B, n, 4, 4)``, the gradient of ``n`` output poses, as
    ``(G_rows, first_row, row_step)`` (:meth:`FKGrad.vjp_compiled`), not
    copied where its strides allow."""
    import torch

    B, n = G.shape[:2]
    if B == 1 or G.stride(0) == 0:  # broadcast over the batch
        rows, step = G[0], 0
    else:
        rows, step = G.reshape(B * n, 4, 4), n
    return rows.detach().to(torch.float64).numpy(), list(range(n)), [step] * n


_KERNEL = None  # the compiled _fk_vjp


def _compiled_kernel():
    """``_fk_vjp`` compiled on first use (numba imported here, not at import)."""
    global _KERNEL
    if _KERNEL is None:
        try:
            import numba
        except ImportError:  # pragma: no cover - exercised only without numba
            raise ImportError("the compiled FK backward needs numba: pip install 'finite-screw[fast]'") from None
        # FMA contraction only, as in evaluators/numba/ (1.06x on this pass at B = 1000); every
        # other IEEE rule kept.
        _KERNEL = numba.njit(cache=True, nogil=True, fastmath={"contract"}, error_model="numpy")(_fk_vjp)
    return _KERNEL


def _fk_vjp(T, G_rows, first_row, row_step, out_nodes, parent, q_index, mult, xi_local,
            nq):  # pragma: no cover - compiled
    """``dL/dq (B, nq)`` from all poses ``T (N, B, 4, 4)`` and the gradient
    ``G_rows[first_row[m] + b * row_step[m]]`` of output node ``out_nodes[m]``
    at configuration ``b``. ``q_index[k] < 0``: node k has no 1-DoF joint."""
    N, B = T.shape[0], T.shape[1]
    n = out_nodes.shape[0]
    grad = np.zeros((B, nq))
    S = np.empty((N, 6))  # per node: subtree sum of (alpha(A_f), A_f[:3, 3])
    for b in range(B):
        S[:] = 0.0
        for m in range(n):
            f = out_nodes[m]
            g = G_rows[first_row[m] + b * row_step[m]]
            t = T[f, b]
            # A_ij = sum_k G_ik T_jk; only the antisymmetric part of A[:3, :3]
            # and A[:3, 3] = G[:3, 3] (T's last row is (0, 0, 0, 1)) are needed.
            a01 = g[0, 0] * t[1, 0] + g[0, 1] * t[1, 1] + g[0, 2] * t[1, 2] + g[0, 3] * t[1, 3]
            a10 = g[1, 0] * t[0, 0] + g[1, 1] * t[0, 1] + g[1, 2] * t[0, 2] + g[1, 3] * t[0, 3]
            a02 = g[0, 0] * t[2, 0] + g[0, 1] * t[2, 1] + g[0, 2] * t[2, 2] + g[0, 3] * t[2, 3]
            a20 = g[2, 0] * t[0, 0] + g[2, 1] * t[0, 1] + g[2, 2] * t[0, 2] + g[2, 3] * t[0, 3]
            a12 = g[1, 0] * t[2, 0] + g[1, 1] * t[2, 1] + g[1, 2] * t[2, 2] + g[1, 3] * t[2, 3]
            a21 = g[2, 0] * t[1, 0] + g[2, 1] * t[1, 1] + g[2, 2] * t[1, 2] + g[2, 3] * t[1, 3]
            S[f, 0] += a21 - a12
            S[f, 1] += a02 - a20
            S[f, 2] += a10 - a01
            S[f, 3] += g[0, 3]
            S[f, 4] += g[1, 3]
            S[f, 5] += g[2, 3]
        for k in range(N - 1, -1, -1):  # children after parents: reverse order sums subtrees
            # The node's sums in locals, added to the parent's row one by one
            # (faster than a loop over the six, which reloads them).
            s0, s1, s2, s3, s4, s5 = S[k, 0], S[k, 1], S[k, 2], S[k, 3], S[k, 4], S[k, 5]
            if q_index[k] >= 0:
                t = T[k, b]
                wl0, wl1, wl2 = xi_local[k, 0], xi_local[k, 1], xi_local[k, 2]
                vl0, vl1, vl2 = xi_local[k, 3], xi_local[k, 4], xi_local[k, 5]
                w0 = t[0, 0] * wl0 + t[0, 1] * wl1 + t[0, 2] * wl2
                w1 = t[1, 0] * wl0 + t[1, 1] * wl1 + t[1, 2] * wl2
                w2 = t[2, 0] * wl0 + t[2, 1] * wl1 + t[2, 2] * wl2
                px, py, pz = t[0, 3], t[1, 3], t[2, 3]
                v0 = t[0, 0] * vl0 + t[0, 1] * vl1 + t[0, 2] * vl2 + py * w2 - pz * w1
                v1 = t[1, 0] * vl0 + t[1, 1] * vl1 + t[1, 2] * vl2 + pz * w0 - px * w2
                v2 = t[2, 0] * vl0 + t[2, 1] * vl1 + t[2, 2] * vl2 + px * w1 - py * w0
                grad[b, q_index[k]] += mult[k] * (w0 * s0 + w1 * s1 + w2 * s2 + v0 * s3 + v1 * s4 + v2 * s5)
            p = parent[k]
            if p >= 0:
                S[p, 0] += s0
                S[p, 1] += s1
                S[p, 2] += s2
                S[p, 3] += s3
                S[p, 4] += s4
                S[p, 5] += s5
    return grad
