"""Random finite screws and independent references for the core's tests.

Everything here is written from the paper (Eq. 3, 13, 14) or from textbook
rigid-body formulas (Rodrigues, the matrix exponential, the Cayley map), never
by calling ``finite_screw`` itself, so that a test comparing the code with
these functions can fail. The tests import it as ``from utils import ...``
(``tests/utils.py`` re-exports it); ``core_residuals`` imports it from here.

Regimes of random screws (``REGIMES``):

``uniform``
    angle uniform in (-pi, pi), translation in (-1, 1), axis point ~ N(0, 1).
``near_identity``
    angle and translation of size 1e-8 (the Taylor branches of the code).
``near_half_turn``
    angle ``±(pi - d)`` with ``d`` log-uniform in [1e-9, 1e-4], where the
    quasi-vector of Eq. 3 is large (up to 4e9) but finite.
``half_turn``
    angle exactly ``±pi``: the quasi-vector is infinite.
"""

from __future__ import annotations

import zlib
from typing import NamedTuple

import numpy as np

__all__ = [
    "REGIMES",
    "QUASI_VECTOR_REGIMES",
    "BATCH_SHAPES",
    "ScrewParams",
    "make_rng",
    "random_unit",
    "random_params",
    "random_screws",
    "random_twists",
    "rodrigues",
    "expm_twist",
    "hat",
    "vee",
    "skew",
    "rigid_inverse",
    "rigidity_error",
    "cayley",
    "quasi_to_matrix",
    "matrix_to_quasi",
    "closest_point",
    "eq3",
    "eq14",
    "eq13",
    "max_abs",
]

REGIMES = ("uniform", "near_identity", "near_half_turn", "half_turn")
#: Regimes where the quasi-vector of Eq. 3 is finite.
QUASI_VECTOR_REGIMES = ("uniform", "near_identity", "near_half_turn")
#: Batch shapes every core test runs over; (64,) adds statistical weight.
BATCH_SHAPES = ((), (1,), (3, 1, 2), (64,))


class ScrewParams(NamedTuple):
    """Chasles' parameters of a batch: unit ``axis (..., 3)``, a ``point (..., 3)``
    on the axis, ``angle (...)`` about it and ``translation (...)`` along it."""

    axis: np.ndarray
    point: np.ndarray
    angle: np.ndarray
    translation: np.ndarray


def make_rng(*key) -> np.random.Generator:
    """A generator seeded from ``key`` (e.g. the test name and its parameters),
    so every parametrized case draws its own reproducible numbers."""
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


def random_unit(rng: np.random.Generator, shape=()) -> np.ndarray:
    v = rng.normal(size=tuple(shape) + (3,))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_params(rng: np.random.Generator, shape=(), regime: str = "uniform") -> ScrewParams:
    """Random Chasles parameters of ``shape`` in ``regime`` (see the module docstring)."""
    shape = tuple(shape)
    axis = random_unit(rng, shape)
    point = rng.normal(size=shape + (3,))
    sign = np.where(rng.random(shape) < 0.5, -1.0, 1.0)
    if regime == "uniform":
        angle = rng.uniform(-np.pi, np.pi, shape)
        translation = rng.uniform(-1.0, 1.0, shape)
    elif regime == "near_identity":
        angle = 1e-8 * rng.uniform(-1.0, 1.0, shape)
        translation = 1e-8 * rng.uniform(-1.0, 1.0, shape)
    elif regime == "near_half_turn":
        angle = sign * (np.pi - 10.0 ** rng.uniform(-9.0, -4.0, shape))
        translation = rng.uniform(-1.0, 1.0, shape)
    elif regime == "half_turn":
        angle = sign * np.pi
        translation = rng.uniform(-1.0, 1.0, shape)
    else:
        raise ValueError(f"regime: unknown {regime!r}; expected one of {REGIMES}")
    return ScrewParams(axis, point, np.asarray(angle, float), np.asarray(translation, float))


def random_screws(rng: np.random.Generator, shape=(), regime: str = "uniform"):
    """``(FiniteScrew, ScrewParams)``: a batch built by ``from_screw`` and the
    parameters it came from, for building the reference with ``rodrigues``."""
    from finite_screw import FiniteScrew

    params = random_params(rng, shape, regime)
    return FiniteScrew.from_screw(*params), params


def random_twists(rng: np.random.Generator, shape=(), scale: float = 1.0) -> np.ndarray:
    return scale * rng.normal(size=tuple(shape) + (6,))


# --------------------------------------------------------------------- se(3)


def skew(x: np.ndarray) -> np.ndarray:
    """``[x]`` (..., 3, 3) with ``[x] y = x cross y``."""
    x = np.asarray(x, float)
    K = np.zeros(x.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -x[..., 2], x[..., 1]
    K[..., 1, 0], K[..., 1, 2] = x[..., 2], -x[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -x[..., 1], x[..., 0]
    return K


def hat(xi: np.ndarray) -> np.ndarray:
    """se(3) hat of a twist ``(w; v)``: ``[[ [w], v ], [0, 0]]`` (..., 4, 4)."""
    xi = np.asarray(xi, float)
    X = np.zeros(xi.shape[:-1] + (4, 4))
    X[..., :3, :3] = skew(xi[..., :3])
    X[..., :3, 3] = xi[..., 3:]
    return X


def vee(X: np.ndarray) -> np.ndarray:
    """Inverse of ``hat``; reads the skew part antisymmetrically (robust to
    finite-difference noise in the symmetric part)."""
    w = 0.5 * np.stack(
        [X[..., 2, 1] - X[..., 1, 2], X[..., 0, 2] - X[..., 2, 0], X[..., 1, 0] - X[..., 0, 1]], axis=-1
    )
    return np.concatenate([w, X[..., :3, 3]], axis=-1)


# --------------------------------------------------------------------- 4x4 references


def rodrigues(axis, point, angle, translation) -> np.ndarray:
    """The 4x4 screw displacement: rotate by ``angle`` about the line through
    ``point`` with unit direction ``axis``, translate ``translation`` along it.

    ``R = I + sin(th) K + (1 - cos(th)) K^2``, ``p = (I - R) r + t s``.
    Arguments broadcast.
    """
    s = np.asarray(axis, float)
    s = s / np.linalg.norm(s, axis=-1, keepdims=True)
    r = np.asarray(point, float)
    th = np.asarray(angle, float)
    t = np.asarray(translation, float)
    batch = np.broadcast_shapes(s.shape[:-1], r.shape[:-1], th.shape, t.shape)
    s, r = np.broadcast_to(s, batch + (3,)), np.broadcast_to(r, batch + (3,))
    th, t = np.broadcast_to(th, batch), np.broadcast_to(t, batch)
    K = skew(s)
    R = np.eye(3) + np.sin(th)[..., None, None] * K + (1 - np.cos(th))[..., None, None] * (K @ K)
    p = r - np.einsum("...ij,...j->...i", R, r) + t[..., None] * s
    T = np.zeros(batch + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def expm_twist(xi: np.ndarray) -> np.ndarray:
    """``scipy.linalg.expm(hat(xi))``, batched."""
    from scipy.linalg import expm

    return expm(hat(xi))


def rigid_inverse(T: np.ndarray) -> np.ndarray:
    """``T^-1 = [[R^T, -R^T p], [0, 1]]``."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def rigidity_error(T: np.ndarray) -> np.ndarray:
    """Per matrix: max of ``|R^T R - I|``, ``|det R - 1|`` and ``|last row - (0,0,0,1)|``."""
    R = T[..., :3, :3]
    ortho = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
    det = np.abs(np.linalg.det(R) - 1)
    row = np.abs(T[..., 3, :] - [0.0, 0.0, 0.0, 1.0]).max(axis=-1)
    return np.maximum(np.maximum(ortho, det), row)


def cayley(S: np.ndarray) -> np.ndarray:
    """The 4x4 transform of a quasi-vector by the Cayley map (docs/conventions.md, To a 4x4 transform):
    ``T = (I - hat(S)/2)^-1 (I + hat(S)/2)``, by a linear solve."""
    X = hat(S) / 2
    eye = np.broadcast_to(np.eye(4), X.shape)
    return np.linalg.solve(eye - X, eye + X)


def quasi_to_matrix(S: np.ndarray) -> np.ndarray:
    """The 4x4 transform of a quasi-vector ``S = (a; b)`` with ``a != 0``, by
    reading Eq. 3 backwards (``theta = 2 atan(|a|/2)``, ``s = a/|a|``,
    ``t = a.b/|a|``, ``r = s x b/|a|``) and then ``rodrigues``.

    Better conditioned than ``cayley`` for the huge ``S`` near a half-turn:
    every step is a relative operation, no linear solve.
    """
    S = np.asarray(S, float)
    a, b = S[..., :3], S[..., 3:]
    na = np.linalg.norm(a, axis=-1)
    s = a / na[..., None]
    return rodrigues(s, np.cross(s, b) / na[..., None], 2 * np.arctan(na / 2), np.sum(a * b, axis=-1) / na)


def matrix_to_quasi(T: np.ndarray) -> np.ndarray:
    """The quasi-vector of rigid transforms (docs/conventions.md, To a 4x4 transform): ``a = 2 q_v / q_0``
    from scipy's unit quaternion of ``R``, ``b = p - a x p / 2``."""
    from scipy.spatial.transform import Rotation

    T = np.asarray(T, float)
    xyzw = Rotation.from_matrix(T[..., :3, :3].reshape(-1, 3, 3)).as_quat().reshape(T.shape[:-2] + (4,))
    a = 2 * xyzw[..., :3] / xyzw[..., 3:]
    p = T[..., :3, 3]
    return np.concatenate([a, p - 0.5 * np.cross(a, p)], axis=-1)


def closest_point(axis, point) -> np.ndarray:
    """The point of the line ``point + k axis`` closest to the origin."""
    s = np.asarray(axis, float)
    s = s / np.linalg.norm(s, axis=-1, keepdims=True)
    r = np.asarray(point, float)
    return r - np.sum(r * s, axis=-1, keepdims=True) * s


# --------------------------------------------------------------------- the paper, in its own symbols


def eq3(theta, t, s, r) -> np.ndarray:
    """Eq. 3: ``S_f = 2 tan(theta/2) (s; r x s) + t (0; s)``."""
    theta, t = np.asarray(theta, float)[..., None], np.asarray(t, float)[..., None]
    s, r = np.asarray(s, float), np.asarray(r, float)
    tan = np.tan(theta / 2)
    return np.concatenate([2 * tan * s, 2 * tan * np.cross(r, s) + t * s], axis=-1)


def eq14(theta1, t1, s1, r1, theta2, t2, s2, r2) -> np.ndarray:
    """Eq. 14, the screw cross product ``S_f1 x S_f2`` in the parameters:

    ``(2 tan1 s1 x 2 tan2 s2;
       2 tan1 s1 x (2 tan2 r2 x s2 + t2 s2) + (2 tan1 r1 x s1 + t1 s1) x 2 tan2 s2)``
    """
    tan1 = np.asarray(np.tan(np.asarray(theta1, float) / 2))[..., None]
    tan2 = np.asarray(np.tan(np.asarray(theta2, float) / 2))[..., None]
    t1, t2 = np.asarray(t1, float)[..., None], np.asarray(t2, float)[..., None]
    top = np.cross(2 * tan1 * s1, 2 * tan2 * s2)
    bottom = np.cross(2 * tan1 * s1, 2 * tan2 * np.cross(r2, s2) + t2 * s2) + np.cross(
        2 * tan1 * np.cross(r1, s1) + t1 * s1, 2 * tan2 * s2
    )
    return np.concatenate([top, bottom], axis=-1)


def eq13(theta1, t1, s1, r1, theta2, t2, s2, r2) -> np.ndarray:
    """Eq. 13, the screw triangle product ``S_f1 △ S_f2`` (S_f1 applied first):

    ``1 / (1 - tan1 tan2 s1.s2) *
      (S_f1 + S_f2 - 1/2 S_f1 x S_f2 - tan1 tan2 (t2 (0; s1) + t1 (0; s2)))``

    Undefined where the denominator vanishes (the product is a half-turn).
    """
    S1, S2 = eq3(theta1, t1, s1, r1), eq3(theta2, t2, s2, r2)
    tan1 = np.tan(np.asarray(theta1, float) / 2)
    tan2 = np.tan(np.asarray(theta2, float) / 2)
    G = (tan1 * tan2)[..., None]
    t1, t2 = np.asarray(t1, float)[..., None], np.asarray(t2, float)[..., None]
    zeros = np.zeros(np.broadcast_shapes(np.shape(s1), np.shape(s2)))
    s1b, s2b = np.broadcast_to(s1, zeros.shape), np.broadcast_to(s2, zeros.shape)
    pitch = np.concatenate([zeros, t2 * s1b + t1 * s2b], axis=-1)
    F = 1 - G[..., 0] * np.sum(s1b * s2b, axis=-1)
    E = S1 + S2 - 0.5 * eq14(theta1, t1[..., 0], s1, r1, theta2, t2[..., 0], s2, r2) - G * pitch
    return E / F[..., None]


def max_abs(x) -> float:
    """Largest absolute entry (0 for an empty array)."""
    x = np.asarray(x)
    return float(np.abs(x).max()) if x.size else 0.0
