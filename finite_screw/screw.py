"""Finite screws: the Lie group of rigid displacements in the paper's form.

A finite screw (paper Eq. 3) is the 6x1 quasi-vector

    S = 2 tan(theta/2) (s; r x s) + t (0; s) = (a; b)

for a rotation ``theta`` about, and a translation ``t`` along, the Chasles
axis through ``r`` with unit direction ``s``. Its composition is the screw
triangle product (Eq. 13), its identity is 0 and its inverse is -S (Eq. 27-28).

The quasi-vector is infinite at half-turns (theta = pi), and near them it
loses ``4 eps / (pi - theta)`` of accuracy. ``FiniteScrew`` therefore stores
the homogeneous form of docs/conventions.md ("Half-turns"): ``H = (w, a, c, b)`` in R^8 with
``S = (a; b) / w``. ``H`` is a unit dual quaternion in scaled coordinates
(real part ``(w, a/2)``, dual part ``(c, b/2)``), the triangle product is
bilinear in it, and nothing divides by ``w`` except the ``vector`` view.
"""

from __future__ import annotations

import dataclasses
from functools import reduce

import numpy as np

from .vectors import as_float_array, check_finite, cross3, dot, skew
from .errors import HalfTurnError, InvalidInputError
from .homogeneous import canonical, join, normalize, product, split
from .rotations import quaternion_from_matrix

__all__ = ["FiniteScrew", "triangle", "HALF_TURN_TOL"]

#: ``vector`` refuses entries with ``|w| = |cos(theta/2)| < HALF_TURN_TOL``
#: (within 2e-8 rad of a half-turn): there the quasi-vector exceeds 2e8 in
#: size and its relative error ``eps/|w|`` exceeds 1e-8.
HALF_TURN_TOL = 1e-8

# Below these sizes the closed forms lose digits to cancellation; Taylor
# series of the same functions take over.
_SMALL_ANGLE = 1e-2
_PURE_TRANSLATION = 1e-12


@dataclasses.dataclass(frozen=True)
class FiniteScrew:
    """A batch of finite screws, stored in homogeneous form ``(..., 8)``.

    ``homogeneous[..., :]`` is ``(w, a_x, a_y, a_z, c, b_x, b_y, b_z)``, kept
    normalised (``w^2 + |a|^2/4 = 1`` and ``w c + a.b/4 = 0``). ``H`` and
    ``-H`` are the same displacement. Leading axes are batch axes and follow
    numpy broadcasting. Build one with the classmethods, not the constructor.

    Twists (instantaneous screws) are ``(w; v)``, angular part first, in the
    fixed frame, with ``v`` the velocity of the body point at the origin
    (paper Eq. 6).
    """

    homogeneous: np.ndarray

    # ----------------------------------------------------------------- constructors

    @classmethod
    def identity(cls, batch_shape: tuple[int, ...] = ()) -> "FiniteScrew":
        """The identity ``S = 0`` (Eq. 27), broadcast to ``batch_shape``."""
        h = np.zeros(tuple(batch_shape) + (8,))
        h[..., 0] = 1.0
        return cls(h)

    @classmethod
    def from_homogeneous(cls, H) -> "FiniteScrew":
        """From any non-zero ``(..., 8)`` homogeneous array; it is normalised."""
        H = as_float_array(H, "H", (8,))
        norm2 = H[..., 0] ** 2 + dot(H[..., 1:4], H[..., 1:4]) / 4
        if np.any(norm2 < 1e-300):
            raise InvalidInputError("H: the real part (w, a) is zero, which is no displacement")
        return cls(normalize(H))

    @classmethod
    def from_vector(cls, S) -> "FiniteScrew":
        """From the Eq. 3 quasi-vector ``S = (a; b)``, shape ``(..., 6)``."""
        S = as_float_array(S, "S", (6,))
        a, b = S[..., :3], S[..., 3:]
        w = np.ones(S.shape[:-1] + (1,))
        c = (-dot(a, b) / 4)[..., None]
        return cls(normalize(np.concatenate([w, a, c, b], axis=-1)))

    @classmethod
    def from_screw(cls, axis, point, angle, translation) -> "FiniteScrew":
        """From Chasles' parameters (Eq. 3): a rotation ``angle`` about, and
        a ``translation`` along, the axis through ``point`` with direction
        ``axis``. ``axis`` need not be unit; all arguments broadcast.

        Built from the dual quaternion of Eq. 1-2, so exact at ``angle = pi``.
        """
        axis = as_float_array(axis, "axis", (3,))
        point = as_float_array(point, "point", (3,))
        angle = np.asarray(_finite_scalar(angle, "angle"))
        translation = np.asarray(_finite_scalar(translation, "translation"))
        norm = np.sqrt(dot(axis, axis))
        if np.any(norm <= 1e-12):
            raise InvalidInputError("axis: zero (or shorter than 1e-12) direction vector")
        s = axis / norm[..., None]
        half = angle / 2
        sin, cos = np.sin(half)[..., None], np.cos(half)[..., None]
        t = translation[..., None]
        w = cos
        a = 2 * sin * s
        c = -t / 2 * sin
        b = 2 * sin * cross3(point, s) + t * cos * s
        return cls(join(w, a, c, b))

    @classmethod
    def from_matrix(cls, T) -> "FiniteScrew":
        """From a rigid transform ``T``, shape ``(..., 4, 4)``.

        Raises InvalidInputError if ``T`` is not rigid: a rotation block that
        is not orthonormal to 1e-9, a reflection (det -1), or a last row other
        than ``(0, 0, 0, 1)``.
        """
        T = as_float_array(T, "T", (4, 4))
        R, p = T[..., :3, :3], T[..., :3, 3]
        if np.any(np.abs(T[..., 3, :] - [0.0, 0.0, 0.0, 1.0]) > 1e-9):
            raise InvalidInputError("T: the last row is not (0, 0, 0, 1)")
        ortho = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
        if np.any(ortho > 1e-9):
            raise InvalidInputError(
                f"T: the rotation block is not orthonormal (|R^T R - I| = {ortho.max():.3g} > 1e-9)"
            )
        if np.any(np.linalg.det(R) < 0):
            raise InvalidInputError("T: the rotation block has det -1 (a reflection, not a rotation)")
        q = quaternion_from_matrix(R)
        q0, qv = q[..., :1], q[..., 1:]
        c = -0.5 * dot(p, qv)[..., None]
        b = q0 * p + cross3(p, qv)
        return cls(np.concatenate([q0, 2 * qv, c, b], axis=-1))

    @classmethod
    def exp(cls, twist) -> "FiniteScrew":
        """The finite screw reached by moving along ``twist = (w; v)`` for unit time.

        The rotation angle is ``|w|``, the pitch ``w.v / |w|^2``; angles past
        pi are fine (the homogeneous form is periodic).
        """
        twist = as_float_array(twist, "twist", (6,))
        om, v = twist[..., :3], twist[..., 3:]
        theta = np.sqrt(dot(om, om))
        small = theta < _SMALL_ANGLE
        th = np.where(small, 1.0, theta)  # keeps the closed form finite where unused
        t2 = theta**2
        f1 = np.where(small, 0.5 - t2 / 48 + t2**2 / 3840, np.sin(th / 2) / th)
        f2 = np.where(small, -1 / 12 + t2 / 480, (np.cos(th / 2) - 2 * np.sin(th / 2) / th) / th**2)
        wv = dot(om, v)
        w = np.cos(theta / 2)[..., None]
        a = 2 * f1[..., None] * om
        c = (-wv * f1 / 2)[..., None]
        b = 2 * f1[..., None] * v + (f2 * wv)[..., None] * om
        return cls(np.concatenate([w, a, c, b], axis=-1))

    # ----------------------------------------------------------------- views

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.homogeneous.shape[:-1]

    def __getitem__(self, index) -> "FiniteScrew":
        if not isinstance(index, tuple):
            index = (index,)
        return FiniteScrew(self.homogeneous[index + (slice(None),)])

    def __len__(self) -> int:
        return self.batch_shape[0]

    def half_turn_mask(self) -> np.ndarray:
        """True where the quasi-vector is infinite or too close to it to trust
        (``|cos(theta/2)| < HALF_TURN_TOL``)."""
        return np.abs(self.homogeneous[..., 0]) < HALF_TURN_TOL

    @property
    def vector(self) -> np.ndarray:
        """The Eq. 3 quasi-vector ``(a; b)``, shape ``(..., 6)``.

        Raises HalfTurnError where any entry is a half-turn (see
        ``half_turn_mask``); ``vector_masked`` returns inf there instead.
        """
        mask = self.half_turn_mask()
        if np.any(mask):
            first = tuple(int(i) for i in np.argwhere(mask)[0])
            raise HalfTurnError(
                f"vector: {int(mask.sum())} of {mask.size} finite screws are half-turns "
                f"(theta within 2e-8 of pi, first at batch index {first}); the quasi-vector of "
                "Eq. 3 is infinite there. Use vector_masked(), as_matrix() or homogeneous."
            )
        return self._vector_unchecked()

    def vector_masked(self) -> tuple[np.ndarray, np.ndarray]:
        """``(S, mask)``: the quasi-vector with ``inf`` rows where ``mask`` (half-turns)."""
        mask = self.half_turn_mask()
        S = np.where(mask[..., None], np.inf, self._vector_unchecked(where=~mask))
        return S, mask

    def _vector_unchecked(self, where=None) -> np.ndarray:
        h = self.homogeneous
        w = h[..., :1] if where is None else np.where(where[..., None], h[..., :1], 1.0)
        return np.concatenate([h[..., 1:4], h[..., 5:8]], axis=-1) / w

    def as_matrix(self) -> np.ndarray:
        """The 4x4 transform, ``(..., 4, 4)`` (docs/conventions.md, ``H -> T``)."""
        w, a, c, b = split(self.homogeneous)
        n2 = (w**2 + dot(a, a)[..., None] / 4)[..., None]
        A = skew(a)
        R = np.eye(3) + (w[..., None] * A + 0.5 * A @ A) / n2
        p = (w * b - c * a + 0.5 * cross3(a, b)) / n2[..., 0]
        T = np.zeros(self.batch_shape + (4, 4))
        T[..., :3, :3] = R
        T[..., :3, 3] = p
        T[..., 3, 3] = 1.0
        return T

    def rotation(self) -> np.ndarray:
        """The rotation block ``R``, ``(..., 3, 3)``."""
        return self.as_matrix()[..., :3, :3]

    def translation(self) -> np.ndarray:
        """The translation ``p``, ``(..., 3)``."""
        w, a, c, b = split(self.homogeneous)
        n2 = w**2 + dot(a, a)[..., None] / 4
        return (w * b - c * a + 0.5 * cross3(a, b)) / n2

    def screw_parameters(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Chasles' parameters ``(axis, point, angle, translation)``.

        ``axis`` is unit, ``point`` the axis point closest to the origin,
        ``angle`` in ``[0, pi]`` (the axis carries the sign), ``translation``
        along the axis. A pure translation has ``angle = 0``, the axis along
        the motion and ``point = 0``; the identity reports axis ``e_z``.
        """
        w, a, c, b = split(canonical(self.homogeneous))
        na = np.sqrt(dot(a, a))
        turning = na > _PURE_TRANSLATION
        na_safe = np.where(turning, na, 1.0)[..., None]
        s_rot = a / na_safe
        angle = 2 * np.arctan2(na / 2, w[..., 0])
        t_rot = -4 * c[..., 0] / na_safe[..., 0]
        moment = (b - (t_rot[..., None] * w) * s_rot) / na_safe
        point_rot = cross3(s_rot, moment)

        # Pure translation: the displacement is b itself.
        nb = np.sqrt(dot(b, b))
        moving = nb > 0
        s_tr = np.where(moving[..., None], b / np.where(moving, nb, 1.0)[..., None], [0.0, 0.0, 1.0])

        axis = np.where(turning[..., None], s_rot, s_tr)
        point = np.where(turning[..., None], point_rot, 0.0)
        angle = np.where(turning, angle, 0.0)
        translation = np.where(turning, t_rot, nb)
        return axis, point, angle, translation

    def log(self) -> np.ndarray:
        """The twist ``(w; v)`` whose ``exp`` is this screw, with ``|w|`` in ``[0, pi]``."""
        w, a, c, b = split(canonical(self.homogeneous))
        x = np.sqrt(dot(a, a)) / 2  # sin(theta/2)
        w0 = w[..., 0]
        theta = 2 * np.arctan2(x, w0)
        tiny = x < 1e-8
        g = np.where(tiny, 1 / np.where(tiny, w0, 1.0), np.arctan2(x, w0) / np.where(tiny, 1.0, x))
        om = g[..., None] * a  # theta * a / |a|
        p = self.translation()
        small = theta < _SMALL_ANGLE
        th = np.where(small, 1.0, theta)
        xs = np.where(small, 1.0, x)
        beta = np.where(small, 1 / 12 + theta**2 / 720, (1 - (th / 2) * w0 / xs) / th**2)
        v = p - 0.5 * cross3(om, p) + beta[..., None] * cross3(om, cross3(om, p))
        return np.concatenate([om, v], axis=-1)

    # ----------------------------------------------------------------- group operations

    def then(self, other: "FiniteScrew") -> "FiniteScrew":
        """The screw triangle product ``self △ other`` (Eq. 13): ``self`` is
        applied first, so ``T(self △ other) = T(other) @ T(self)``.

        Computed in homogeneous form (bilinear, no division), so exact where
        Eq. 13's denominator vanishes (the product is a half-turn).
        """
        if not isinstance(other, FiniteScrew):
            raise InvalidInputError(f"other: expected a FiniteScrew, got {type(other).__name__}")
        try:
            np.broadcast_shapes(self.batch_shape, other.batch_shape)
        except ValueError:
            raise InvalidInputError(
                f"other: batch shape {other.batch_shape} does not broadcast with {self.batch_shape}"
            ) from None
        return FiniteScrew(normalize(product(self.homogeneous, other.homogeneous)))

    def inverse(self) -> "FiniteScrew":
        """``-S`` (Eq. 28): ``S △ (-S) = (-S) △ S = 0``."""
        h = self.homogeneous
        return FiniteScrew(np.concatenate([h[..., :1], -h[..., 1:4], h[..., 4:5], -h[..., 5:8]], axis=-1))

    def adjoint(self, twist) -> np.ndarray:
        """Move a twist ``(w; v)`` by this displacement: ``(R w; R v + p x R w)``.

        Equivalently ``d/de [(-S) △ e twist △ S]`` at ``e = 0`` (docs/conventions.md, "The adjoint").
        """
        twist = as_float_array(twist, "twist", (6,))
        T = self.as_matrix()
        R, p = T[..., :3, :3], T[..., :3, 3]
        Rw = np.einsum("...ij,...j->...i", R, twist[..., :3])
        Rv = np.einsum("...ij,...j->...i", R, twist[..., 3:])
        return np.concatenate([Rw, Rv + cross3(p, Rw)], axis=-1)

    def apply(self, points) -> np.ndarray:
        """Move points ``(..., 3)``: ``R x + p``."""
        points = as_float_array(points, "points", (3,))
        T = self.as_matrix()
        return np.einsum("...ij,...j->...i", T[..., :3, :3], points) + T[..., :3, 3]

    def __repr__(self) -> str:
        return f"FiniteScrew(batch_shape={self.batch_shape})"


def triangle(*screws: FiniteScrew) -> FiniteScrew:
    """The n-ary screw triangle product ``S_1 △ S_2 △ ... △ S_n`` (Eq. 15, 34),
    in application order: ``S_1`` first. Associative (Eq. 21)."""
    if not screws:
        raise InvalidInputError("triangle: needs at least one FiniteScrew")
    return reduce(FiniteScrew.then, screws)


# --------------------------------------------------------------------- internals


def _finite_scalar(x, name: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: cannot convert to a float64 array ({exc})") from None
    check_finite(arr, name)
    return arr
