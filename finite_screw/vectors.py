"""Small batched 3-vector helpers and input checks shared by the core and the
evaluators (an internal module: not part of the user API).

``np.cross`` and ``np.einsum`` are general but slow for the tiny, heavily
batched vectors the kinematics uses; these spell the components out.
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidInputError


def dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(..., 3) . (..., 3) -> (...)."""
    return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1] + x[..., 2] * y[..., 2]


def cross3(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(..., 3) x (..., 3) -> (..., 3), broadcasting."""
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
    y0, y1, y2 = y[..., 0], y[..., 1], y[..., 2]
    return np.stack([x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0], axis=-1)


def skew(x: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3), the matrix [x] with [x] y = x x y."""
    zero = np.zeros_like(x[..., 0])
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
    return np.stack(
        [
            np.stack([zero, -x2, x1], axis=-1),
            np.stack([x2, zero, -x0], axis=-1),
            np.stack([-x1, x0, zero], axis=-1),
        ],
        axis=-2,
    )


def as_float_array(x, name: str, last_dims: tuple[int, ...]) -> np.ndarray:
    """Convert ``x`` to float64 and check its trailing shape and finiteness.

    Raises InvalidInputError naming ``name`` on a wrong shape or a NaN/inf.
    """
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: cannot convert to a float64 array ({exc})") from None
    n = len(last_dims)
    if arr.ndim < n or tuple(arr.shape[arr.ndim - n :]) != last_dims:
        want = "(..., " + ", ".join(str(d) for d in last_dims) + ")"
        raise InvalidInputError(f"{name}: expected shape {want}, got {arr.shape}")
    check_finite(arr, name)
    return arr


def check_finite(arr: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))
        raise InvalidInputError(
            f"{name}: {len(bad)} non-finite entries (NaN or inf), first at index {tuple(int(i) for i in bad[0])}"
        )
