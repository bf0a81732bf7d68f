"""The damped least-squares step of finite_screw.ik (docs/ik.md), numpy, compiled and torch.

``ik_step(J, e, weight, damping, lm_damping)`` is

    dq = (W J)^T [ (W J)(W J)^T + (lambda + mu |W e|^2) I ]^-1 W e

batched over ``J (B, m, n)``, ``e (B, m)`` (the ``n x n`` normal equations
when ``n < m``; the same ``dq``). ``dls_step`` runs it through a numba kernel
(built on first use, Cholesky on the SPD system) where numba is the
backend and the system is small; ``dls_step_torch`` is the same in torch ops.
"""

from __future__ import annotations

import numpy as np

__all__ = ["dls_step", "dls_step_torch", "ik_step"]


def ik_step(J: np.ndarray, e: np.ndarray, weight: np.ndarray, damping: float, lm_damping: float) -> np.ndarray:
    """The damped least-squares step ``dq (B, n)`` from ``J (B, m, n)`` and the
    error ``e (B, m)``, rows weighted by ``weight (m,)`` (module docstring):
    the ``m x m`` system, or the ``n x n`` normal equations when ``n < m``."""
    Jw = weight[:, None] * J
    ew = weight * e
    m, n = J.shape[1:]
    lam = damping + lm_damping * np.einsum("bi,bi->b", ew, ew)
    if n == 0:
        return np.zeros(J.shape[:1] + (0,))
    if n < m:
        A = np.swapaxes(Jw, 1, 2) @ Jw
        A[:, range(n), range(n)] += lam[:, None]
        return np.linalg.solve(A, np.einsum("bij,bi->bj", Jw, ew)[..., None])[..., 0]
    A = Jw @ np.swapaxes(Jw, 1, 2)
    A[:, range(m), range(m)] += lam[:, None]
    return np.einsum("bij,bi->bj", Jw, np.linalg.solve(A, ew[..., None])[..., 0])


_KERNELS = {}
_COMPILED_MAX = 32  # the compiled step for systems up to this size (rows or columns, the smaller)


def _dls_kernel():
    """:func:`ik_step` compiled (numba, built on first use): one problem at a
    time, the SPD system by Cholesky (``lambda > 0``), no temporaries across
    problems; a row whose pivot is not positive is flagged for ``ik_step``."""
    if "dls" not in _KERNELS:
        import numba

        @numba.njit(cache=True, nogil=True, fastmath=True)
        def dls(J, e, w, damping, lm, out, bad):  # pragma: no cover - compiled
            B, m, n = J.shape
            k = min(m, n)
            Jw = np.empty((m, n))
            ew = np.empty(m)
            A = np.empty((k, k))
            y = np.empty(k)
            for b in range(B):
                lam = damping
                for i in range(m):
                    ew[i] = w[i] * e[b, i]
                    lam += lm * ew[i] * ew[i]
                    for j in range(n):
                        Jw[i, j] = w[i] * J[b, i, j]
                if n >= m:  # A = Jw Jw^T + lam I, rhs = ew; column by column, skipping the zeros
                    A[:, :] = 0.0  # (a frame's rows are zero outside its chain)
                    for c in range(n):
                        for i in range(m):
                            x = Jw[i, c]
                            if x != 0.0:
                                for j in range(i + 1):
                                    A[i, j] += x * Jw[j, c]
                    for i in range(m):
                        A[i, i] += lam
                        y[i] = ew[i]
                else:  # A = Jw^T Jw + lam I, rhs = Jw^T ew
                    for i in range(n):
                        for j in range(i + 1):
                            acc = 0.0
                            for r in range(m):
                                acc += Jw[r, i] * Jw[r, j]
                            A[i, j] = acc
                        A[i, i] += lam
                        acc = 0.0
                        for r in range(m):
                            acc += Jw[r, i] * ew[r]
                        y[i] = acc
                ok = True
                for i in range(k):  # Cholesky, lower triangle in place
                    for j in range(i + 1):
                        acc = A[i, j]
                        for c in range(j):
                            acc -= A[i, c] * A[j, c]
                        if i == j:
                            if acc <= 0.0:
                                ok = False
                                break
                            A[i, i] = np.sqrt(acc)
                        else:
                            A[i, j] = acc / A[j, j]
                    if not ok:
                        break
                bad[b] = not ok
                if not ok:
                    continue
                for i in range(k):  # L z = y, then L^T x = z
                    acc = y[i]
                    for c in range(i):
                        acc -= A[i, c] * y[c]
                    y[i] = acc / A[i, i]
                for i in range(k - 1, -1, -1):
                    acc = y[i]
                    for c in range(i + 1, k):
                        acc -= A[c, i] * y[c]
                    y[i] = acc / A[i, i]
                if n >= m:
                    for j in range(n):
                        acc = 0.0
                        for i in range(m):
                            acc += Jw[i, j] * y[i]
                        out[b, j] = acc
                else:
                    for j in range(n):
                        out[b, j] = y[j]

        _KERNELS["dls"] = dls
    return _KERNELS["dls"]


def dls_step(J, e, weight, damping, lm_damping, compiled: bool):
    """:func:`ik_step`, through the compiled kernel where numba is in use and
    the system is small (measured in CPU time: the whole talos solve, 24 x 38
    systems, 0.75 s -> 0.60 s; allegro's 12 x 16 about 2x faster than numpy's
    batched LAPACK, whose per-matrix overhead dominates at these sizes)."""
    if not compiled or J.shape[2] == 0 or min(J.shape[1:]) > _COMPILED_MAX:
        return ik_step(J, e, weight, damping, lm_damping)
    out = np.empty((J.shape[0], J.shape[2]))
    bad = np.zeros(J.shape[0], np.bool_)
    _dls_kernel()(np.ascontiguousarray(J), np.ascontiguousarray(e), np.ascontiguousarray(weight, dtype=np.float64),
                  float(damping), float(lm_damping), out, bad)
    if bad.any():
        out[bad] = ik_step(J[bad], e[bad], weight, damping, lm_damping)
    return out


def dls_step_torch(Jw, ew, damping: float, lm_damping: float):
    """:func:`ik_step` on weighted rows, in torch ops."""
    import torch

    m, n = Jw.shape[1:]
    lam = (damping + lm_damping * (ew * ew).sum(-1))[:, None, None]
    if n < m:
        A = Jw.transpose(1, 2) @ Jw + lam * torch.eye(n, dtype=Jw.dtype, device=Jw.device)
        return torch.linalg.solve(A, (Jw.transpose(1, 2) @ ew[..., None]))[..., 0]
    A = Jw @ Jw.transpose(1, 2) + lam * torch.eye(m, dtype=Jw.dtype, device=Jw.device)
    return (Jw.transpose(1, 2) @ torch.linalg.solve(A, ew[..., None]))[..., 0]
