"""Compiled (numba) kernels of the assembly's small dense algebra, built on first use.

numpy's batched LAPACK calls cost a few microseconds of overhead per matrix,
which dominates at the sizes of loop closures (the Delta's 18 x 18 normal
matrices): one Cholesky factorisation per matrix here, in one compiled loop,
is several times cheaper (benchmark_closed_loops.md, the "numpy algebra" row).
Used only where numba is the backend in use (``settings.resolve_backend``);
the numpy path does the same with ``np.linalg`` and never imports numba.
"""

from __future__ import annotations

import numpy as np

_KERNELS: dict = {}

#: False keeps the numpy path even where numba is in use (the benchmark's
#: "numpy algebra" row sets it to compare the two).
ENABLED = True


def in_use() -> bool:
    """Whether the assembly takes these kernels: ``ENABLED`` and numba the backend in use."""
    from ..settings import resolve_backend

    return ENABLED and resolve_backend("auto") == "numba"


def point_rows():
    """``point_rows(T (B, F, 4, 4), Jf (F, B, 6, nv), fa, fb (P,), oa, ob (P, 3), rows (P,),
    cols, outcols (P, K), r (B, m), J (B, m, nc) or (0, 0, 0))``: for each point closure
    ``p`` between frames ``fa[p]``, ``fb[p]`` with anchors ``oa[p]``, ``ob[p]`` (in the
    frames' axes), rows ``rows[p]..+3`` of ``r`` (``p_a - p_b``) and of ``J``:
    ``(Jv_a - p_a x Jw_a) - (Jv_b - p_b x Jw_b)`` in the columns ``cols[p]`` (velocity
    columns, ``-1`` padded) written at ``outcols[p]``, zeros elsewhere in those rows."""
    kernels()
    return _KERNELS["point_rows"]


def spd_solve_wide():
    """``spd_solve_wide(G, rhs, J (B, k, n), out (B, n), bad)``: ``spd_solve`` then
    ``out = -J^T x``, the minimum-norm step of a wide ``J`` in one pass."""
    kernels()
    return _KERNELS["spd_solve_wide"]


def kernels():
    """``(spd_solve, cond_bound)``, compiled on first use:

    - ``spd_solve(G (B, k, k), rhs (B, k), out (B, k), bad (B,))``: ``G x = rhs`` by
      Cholesky for symmetric positive definite ``G`` (the damped normal matrix);
      ``bad[b]`` where a pivot is not positive (the caller solves those by LU);
    - ``cond_bound(G (B, k, k), out (B,))``: ``|G|_F |L^-1|_F^2 >= |G|_F |G^-1|_F >=
      cond(G)`` with ``G = L L^T``; ``inf`` where a pivot is not positive.

    ``point_rows()`` (by name in ``_KERNELS``) fills the rows of several ``point``
    closures at once (``loops._evaluate``); ``spd_solve_wide()`` is ``spd_solve`` followed by
    ``out = -J^T x`` (a wide ``J``'s minimum-norm step).
    """
    if not _KERNELS:
        import numba

        @numba.njit(cache=True, nogil=True)
        def _cholesky(G, L):  # pragma: no cover - compiled
            k = G.shape[0]
            for j in range(k):
                s = G[j, j]
                for t in range(j):
                    s -= L[j, t] * L[j, t]
                if not s > 0.0:
                    return False
                d = np.sqrt(s)
                L[j, j] = d
                for i in range(j + 1, k):
                    s = G[i, j]
                    for t in range(j):
                        s -= L[i, t] * L[j, t]
                    L[i, j] = s / d
            return True

        @numba.njit(cache=True, nogil=True)
        def _cholesky_solve(L, rhs, y, x):  # pragma: no cover - compiled
            # L L^T x = rhs: L y = rhs, then L^T x = y (y is scratch)
            k = L.shape[0]
            for i in range(k):
                s = rhs[i]
                for t in range(i):
                    s -= L[i, t] * y[t]
                y[i] = s / L[i, i]
            for i in range(k - 1, -1, -1):
                s = y[i]
                for t in range(i + 1, k):
                    s -= L[t, i] * x[t]
                x[i] = s / L[i, i]

        @numba.njit(cache=True, nogil=True)
        def spd_solve(G, rhs, out, bad):  # pragma: no cover - compiled
            B, k, _ = G.shape
            L = np.zeros((k, k))
            y = np.empty(k)
            for b in range(B):
                if not _cholesky(G[b], L):
                    bad[b] = True
                    continue
                _cholesky_solve(L, rhs[b], y, out[b])

        @numba.njit(cache=True, nogil=True)
        def spd_solve_wide(G, rhs, J, out, bad):  # pragma: no cover - compiled
            # out = -J^T x with G x = rhs (the minimum-norm step of a wide J, (B, m, n))
            B, k, _ = G.shape
            n = J.shape[2]
            L = np.zeros((k, k))
            y = np.empty(k)
            x = np.empty(k)
            for b in range(B):
                if not _cholesky(G[b], L):
                    bad[b] = True
                    continue
                _cholesky_solve(L, rhs[b], y, x)
                for j in range(n):
                    out[b, j] = 0.0
                for t in range(k):
                    xt = x[t]
                    for j in range(n):
                        out[b, j] -= J[b, t, j] * xt

        @numba.njit(cache=True, nogil=True)
        def cond_bound(G, out):  # pragma: no cover - compiled
            B, k, _ = G.shape
            L = np.zeros((k, k))
            Mt = np.zeros((k, k))  # (L^-1)^T: row j holds column j of L^-1, contiguous
            for b in range(B):
                if not _cholesky(G[b], L):
                    out[b] = np.inf
                    continue
                g = 0.0
                for i in range(k):
                    for j in range(k):
                        g += G[b, i, j] * G[b, i, j]
                inv = 0.0
                for j in range(k):
                    Mt[j, j] = 1.0 / L[j, j]
                    inv += Mt[j, j] * Mt[j, j]
                    for i in range(j + 1, k):
                        s = 0.0
                        for t in range(j, i):
                            s -= L[i, t] * Mt[j, t]
                        Mt[j, i] = s / L[i, i]
                        inv += Mt[j, i] * Mt[j, i]
                out[b] = np.sqrt(g) * inv

        @numba.njit(cache=True, nogil=True)
        def point_rows(T, Jf, fa, fb, oa, ob, rows, cols, outcols, r, J):  # pragma: no cover - compiled
            B = T.shape[0]
            nc = J.shape[2]
            pa = np.empty(3)
            pb = np.empty(3)
            for b in range(B):
                for p in range(fa.shape[0]):
                    a, c, k = fa[p], fb[p], rows[p]
                    for i in range(3):
                        pa[i] = T[b, a, i, 3] + T[b, a, i, 0] * oa[p, 0] + T[b, a, i, 1] * oa[p, 1] \
                            + T[b, a, i, 2] * oa[p, 2]
                        pb[i] = T[b, c, i, 3] + T[b, c, i, 0] * ob[p, 0] + T[b, c, i, 1] * ob[p, 1] \
                            + T[b, c, i, 2] * ob[p, 2]
                        r[b, k + i] = pa[i] - pb[i]
                    if J.shape[0] == 0:
                        continue
                    for i in range(3):
                        for o in range(nc):
                            J[b, k + i, o] = 0.0
                    for t in range(cols.shape[1]):  # the columns of either frame's support
                        col = cols[p, t]
                        if col < 0:
                            break
                        o = outcols[p, t]
                        # (v - p x w) of each side, world-reference columns (v; w); indexed in
                        # full, no views: a view in this loop costs a reference count each
                        a0, a1, a2 = Jf[a, b, 0, col], Jf[a, b, 1, col], Jf[a, b, 2, col]
                        a3, a4, a5 = Jf[a, b, 3, col], Jf[a, b, 4, col], Jf[a, b, 5, col]
                        c0, c1, c2 = Jf[c, b, 0, col], Jf[c, b, 1, col], Jf[c, b, 2, col]
                        c3, c4, c5 = Jf[c, b, 3, col], Jf[c, b, 4, col], Jf[c, b, 5, col]
                        J[b, k, o] = (a0 - (pa[1] * a5 - pa[2] * a4)) - (c0 - (pb[1] * c5 - pb[2] * c4))
                        J[b, k + 1, o] = (a1 - (pa[2] * a3 - pa[0] * a5)) - (c1 - (pb[2] * c3 - pb[0] * c5))
                        J[b, k + 2, o] = (a2 - (pa[0] * a4 - pa[1] * a3)) - (c2 - (pb[0] * c4 - pb[1] * c3))

        _KERNELS["point_rows"] = point_rows
        _KERNELS["spd_solve"] = spd_solve
        _KERNELS["spd_solve_wide"] = spd_solve_wide
        _KERNELS["cond_bound"] = cond_bound
    return _KERNELS["spd_solve"], _KERNELS["cond_bound"]
