"""The backward of the CPU fast path of :class:`~finite_screw.torch_backend.TorchRobot`.

The fast path's forward is the compiled FK of ``_kernels.py``; this module
gives its exact vector-Jacobian product. A 1-DoF joint ``k`` at velocity
``qdot_k`` moves every frame ``f`` below it with the spatial twist
``xi_k(q) qdot_k`` (the derivative law, Eq. 22-25), so
``dT_f/dq_k = hat(xi_k) T_f`` and, with ``G_f = dL/dT_f`` and
``A_f = G_f T_f^T``,

    dL/dq_k = <A_f, hat(xi_k)> summed over f in subtree(k)
            = xi_k^w . sum_f alpha(A_f) + xi_k^v . sum_f A_f[:3, 3],

``alpha(A) = (A21 - A12, A02 - A20, A10 - A01)``. The subtree sums are one
reverse-topological pass over ``link_parent``. The joint's spatial screw is
read off its own link's pose: ``xi_k(q) = Ad_{T_k} xi_k^local`` with the
constant ``xi_k^local = Ad_{M_k^-1} xi_k`` (``T_k = D_k M_k`` and the joint's
own motion leaves its screw fixed, so ``Ad_{D_k} xi_k = Ad_{D_parent} xi_k``).
A mimic follower adds ``mult`` times its term into its leader's entry.

Needs numba (``pip install 'finite-screw[fast]'``); imported lazily.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - exercised only without numba
    raise ImportError("finite_screw._torch_grad needs numba: pip install 'finite-screw[fast]'") from None

from .model import PRISMATIC, REVOLUTE


@numba.njit(cache=True, parallel=True, fastmath=False, error_model="numpy")
def _fk_vjp(T, G, out_frames, parent, q_index, mult, xi_local, nq):  # pragma: no cover - compiled
    """``dL/dq (B, nq)`` from all poses ``T (B, F, 4, 4)`` and ``G (B, n, 4, 4)``,
    the gradient of the ``n`` output frames ``out_frames``. ``q_index[k] < 0``:
    link k has no 1-DoF joint."""
    B, F = T.shape[0], T.shape[1]
    n = out_frames.shape[0]
    grad = np.zeros((B, nq))
    chunk = 64  # one scratch array per chunk of configurations, not per configuration
    for start in numba.prange((B + chunk - 1) // chunk):
        S = np.empty((F, 6))  # per link: subtree sum of (alpha(A_f), A_f[:3, 3])
        for b in range(start * chunk, min(B, start * chunk + chunk)):
            S[:] = 0.0
            for m in range(n):
                f = out_frames[m]
                g = G[b, m]
                t = T[b, f]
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
            for k in range(F - 1, -1, -1):  # children after parents: reverse order sums subtrees
                p = parent[k]
                if q_index[k] >= 0:
                    t = T[b, k]
                    wl0, wl1, wl2 = xi_local[k, 0], xi_local[k, 1], xi_local[k, 2]
                    vl0, vl1, vl2 = xi_local[k, 3], xi_local[k, 4], xi_local[k, 5]
                    w0 = t[0, 0] * wl0 + t[0, 1] * wl1 + t[0, 2] * wl2
                    w1 = t[1, 0] * wl0 + t[1, 1] * wl1 + t[1, 2] * wl2
                    w2 = t[2, 0] * wl0 + t[2, 1] * wl1 + t[2, 2] * wl2
                    px, py, pz = t[0, 3], t[1, 3], t[2, 3]
                    v0 = t[0, 0] * vl0 + t[0, 1] * vl1 + t[0, 2] * vl2 + py * w2 - pz * w1
                    v1 = t[1, 0] * vl0 + t[1, 1] * vl1 + t[1, 2] * vl2 + pz * w0 - px * w2
                    v2 = t[2, 0] * vl0 + t[2, 1] * vl1 + t[2, 2] * vl2 + px * w1 - py * w0
                    grad[b, q_index[k]] += mult[k] * (w0 * S[k, 0] + w1 * S[k, 1] + w2 * S[k, 2]
                                                      + v0 * S[k, 3] + v1 * S[k, 4] + v2 * S[k, 5])
                if p >= 0:
                    for c in range(6):
                        S[p, c] += S[k, c]
    return grad


class FKGradPlan:
    """A robot's constants for :func:`fk_vjp` (1-DoF joints only)."""

    def __init__(self, robot):
        F = len(robot.frame_names)
        one = np.isin(robot.link_type, (REVOLUTE, PRISMATIC))
        self.parent = np.ascontiguousarray(robot.link_parent, dtype=np.int64)
        self.q_index = np.where(one, robot.link_q, -1).astype(np.int64)
        self.mult = np.ascontiguousarray(robot.link_mult, dtype=np.float64)
        self.nq = int(robot.nq)
        xi_local = np.zeros((F, 6))
        for k in np.flatnonzero(one):
            # Ad_{M^-1} (w; v) = (R^T w; R^T (v - p x w)).
            M = robot.link_M[k]
            R, p = M[:3, :3], M[:3, 3]
            w, v = robot.link_xi[k, :3], robot.link_xi[k, 3:]
            xi_local[k] = np.concatenate([R.T @ w, R.T @ (v - np.cross(p, w))])
        self.xi_local = xi_local


def fk_vjp(plan: FKGradPlan, T_all: np.ndarray, G: np.ndarray, out_frames: np.ndarray) -> np.ndarray:
    """``dL/dq (B, nq)``; ``T_all (B, F, 4, 4)`` float64, ``G (B, n, 4, 4)``."""
    # G as it comes (often a broadcast, stride 0: copying it would cost as much as the pass).
    return _fk_vjp(np.ascontiguousarray(T_all, dtype=np.float64), np.asarray(G, dtype=np.float64),
                   out_frames, plan.parent, plan.q_index, plan.mult, plan.xi_local, plan.nq)
