"""The Lie algebra side: the screw cross product (Eq. 14, 30-33) against the
se(3) matrix commutator, and the derivative laws (Eq. 5-6, 25 and their
generalisation away from the identity, docs/conventions.md, The adjoint) against finite
differences of independently built poses."""

from __future__ import annotations

import numpy as np
import pytest
from utils import (
    BATCH_SHAPES,
    QUASI_VECTOR_REGIMES,
    eq3,
    expm_twist,
    hat,
    make_rng,
    matrix_to_quasi,
    max_abs,
    quasi_to_matrix,
    random_params,
    random_unit,
    rigid_inverse,
    vee,
)

import finite_screw
from finite_screw import FiniteScrew, cross, rate_from_twist, triangle, twist_from_rate

EPS = np.finfo(float).eps

over_shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
over_quasi_regimes = pytest.mark.parametrize("regime", QUASI_VECTOR_REGIMES)


def _norm(x):
    return np.linalg.norm(x, axis=-1)


def _quasi_vectors(rng, shape, regime, k):
    """``k`` batches of Eq. 3 quasi-vectors in ``regime`` (up to 4e9 near pi)."""
    out = []
    for _ in range(k):
        p = random_params(rng, shape, regime)
        out.append(eq3(p.angle, p.translation, p.axis, p.point))
    return out


# --------------------------------------------------------------------- the screw cross product


@over_quasi_regimes
@over_shapes
def test_cross_is_bilinear(regime, shape):
    """Eq. 30-31. Rounding is relative to the sizes of the factors."""
    rng = make_rng("bilinear", regime, shape)
    x, y, z = _quasi_vectors(rng, shape, regime, 3)
    k = rng.normal(size=shape)[..., None]
    bound = 16 * EPS * (_norm(x) + _norm(y)) * _norm(z)
    assert np.all(_norm(cross(x + y, z) - cross(x, z) - cross(y, z)) <= bound)
    assert np.all(_norm(cross(z, x + y) - cross(z, x) - cross(z, y)) <= bound)
    kxy = np.abs(k[..., 0]) * _norm(x) * _norm(y)
    assert np.all(_norm(cross(k * x, y) - k * cross(x, y)) <= 16 * EPS * kxy)
    assert np.all(_norm(cross(x, k * y) - k * cross(x, y)) <= 16 * EPS * kxy)


@over_quasi_regimes
@over_shapes
def test_cross_is_antisymmetric(regime, shape):
    """Eq. 32, exactly (each component is a difference of the same products)."""
    rng = make_rng("antisymmetric", regime, shape)
    x, y = _quasi_vectors(rng, shape, regime, 2)
    np.testing.assert_array_equal(cross(x, y), -cross(y, x))
    np.testing.assert_array_equal(cross(x, x), 0.0)


@over_quasi_regimes
@over_shapes
def test_cross_satisfies_jacobi(regime, shape):
    """Eq. 33."""
    rng = make_rng("jacobi", regime, shape)
    x, y, z = _quasi_vectors(rng, shape, regime, 3)
    jacobi = cross(x, cross(y, z)) + cross(y, cross(z, x)) + cross(z, cross(x, y))
    assert np.all(_norm(jacobi) <= 32 * EPS * _norm(x) * _norm(y) * _norm(z))


@over_quasi_regimes
@over_shapes
def test_cross_is_matrix_commutator(regime, shape):
    """x cross y = vee(hat(x) hat(y) - hat(y) hat(x)), the se(3) bracket (Eq. 14)."""
    rng = make_rng("commutator", regime, shape)
    x, y = _quasi_vectors(rng, shape, regime, 2)
    ref = vee(hat(x) @ hat(y) - hat(y) @ hat(x))
    assert np.all(_norm(cross(x, y) - ref) <= 8 * EPS * _norm(x) * _norm(y))
    # The library's hat is the same matrix.
    np.testing.assert_array_equal(finite_screw.hat(x), hat(x))


# --------------------------------------------------------------------- derivative law at the identity (Eq. 25)


def _joint_twists(thetadot, tdot, axis, point):
    """Eq. 25's S_t,j = thetadot (s; r x s) + tdot (0; s)."""
    return np.concatenate(
        [thetadot[..., None] * axis, thetadot[..., None] * np.cross(point, axis) + tdot[..., None] * axis], -1
    )


@over_shapes
@pytest.mark.parametrize("n", [1, 2, 5])
def test_derivative_of_triangle_product_is_sum_of_twists(shape, n):
    """d/de (S_1(e) △ ... △ S_n(e)) at e = 0 is sum_j S_t,j (Eq. 24-25), with
    S_j(e) = from_screw(axis_j, point_j, e thetadot_j, e tdot_j); central
    differences (the O(e^2) cross terms are even in e and cancel)."""
    rng = make_rng("eq25", shape, n)
    axis = random_unit(rng, (n,) + shape)
    point = rng.normal(size=(n,) + shape + (3,))
    thetadot, tdot = rng.normal(size=(n,) + shape), rng.normal(size=(n,) + shape)
    ref = _joint_twists(thetadot, tdot, axis, point).sum(axis=0)

    def S(e):
        joints = (FiniteScrew.from_screw(axis[j], point[j], e * thetadot[j], e * tdot[j]) for j in range(n))
        return triangle(*joints).vector

    h = 1e-6
    fd = (S(h) - S(-h)) / (2 * h)
    assert fd.shape == shape + (6,)
    assert max_abs(fd - ref) < 1e-8 * n


@pytest.mark.parametrize("regime", ["uniform", "near_identity"])
@over_shapes
def test_derivative_of_product_at_a_pose(regime, shape):
    """Moving the joints of P △ S_1(e) △ ... △ S_3(e) from e = 0: the spatial
    twist of the pose is the sum of the joint twists, so twist_from_rate of
    the finite-difference rate of the quasi-vector is that sum."""
    rng = make_rng("eq25 at pose", regime, shape)
    n = 3
    p = random_params(rng, shape, regime)
    P = FiniteScrew.from_screw(*p)
    axis, point = random_unit(rng, (n,) + shape), rng.normal(size=(n,) + shape + (3,))
    thetadot, tdot = rng.normal(size=(n,) + shape), rng.normal(size=(n,) + shape)
    ref = _joint_twists(thetadot, tdot, axis, point).sum(axis=0)

    def S(e):
        joints = (FiniteScrew.from_screw(axis[j], point[j], e * thetadot[j], e * tdot[j]) for j in range(n))
        return triangle(P, *joints).vector

    S0 = eq3(p.angle, p.translation, p.axis, p.point)
    h = 1e-6
    rate = (S(h) - S(-h)) / (2 * h)
    # The chart's curvature, hence the O(h^2) error of the difference, grows
    # like n2 = 1/cos^2(theta/2) of the pose (docs/conventions.md, Half-turns and the homogeneous form).
    n2 = 1 / np.cos(p.angle / 2) ** 2
    assert np.all(_norm(twist_from_rate(S0, rate) - ref) <= 1e-8 * n2 * _norm(ref))


# --------------------------------------------------------------------- twist_from_rate / rate_from_twist


def test_twist_from_rate_at_identity_is_the_rate():
    """Eq. 5-6: at S = 0 the rate of the finite screw is the twist itself."""
    rng = make_rng("identity rate")
    x = rng.normal(size=(3, 1, 2, 6))
    np.testing.assert_array_equal(twist_from_rate(np.zeros(6), x), x)
    np.testing.assert_array_equal(twist_from_rate(FiniteScrew.identity(), x), x)
    np.testing.assert_array_equal(rate_from_twist(np.zeros(6), x), x)


# The pose finite difference sees rounding of about eps |S| / step in the chart
# (docs/conventions.md, Half-turns and the homogeneous form); near pi that is ~100x the rounding elsewhere.
FD_TOL = {"uniform": 1e-8, "near_identity": 1e-8, "near_half_turn": 1e-6}


@over_quasi_regimes
@over_shapes
def test_twist_from_rate_matches_pose_finite_difference(regime, shape):
    """hat(twist) = (T(S + e S_dot) - T(S - e S_dot)) / 2e @ T(S)^-1, with T
    from Eq. 3 read backwards and Rodrigues (no code under test)."""
    rng = make_rng("twist fd", regime, shape)
    p = random_params(rng, shape, regime)
    S = eq3(p.angle, p.translation, p.axis, p.point)
    S_dot = rng.normal(size=shape + (6,))
    h = 1e-6 * (1 + _norm(S))[..., None]  # a relative step: S is up to 4e9 near pi
    dT = (quasi_to_matrix(S + h * S_dot) - quasi_to_matrix(S - h * S_dot)) / (2 * h[..., None])
    ref = vee(dT @ rigid_inverse(quasi_to_matrix(S)))
    xi = twist_from_rate(S, S_dot)
    assert np.all(_norm(xi - ref) <= FD_TOL[regime] * _norm(ref))
    # A FiniteScrew is accepted in place of its quasi-vector.
    a = FiniteScrew.from_screw(*p)
    keep = ~a.half_turn_mask()
    if keep.all():
        assert np.all(_norm(twist_from_rate(a, S_dot) - ref) <= FD_TOL[regime] * _norm(ref))


@pytest.mark.parametrize("regime", ["uniform", "near_identity"])
@over_shapes
def test_rate_from_twist_matches_chart_finite_difference(regime, shape):
    """The rate of S(e) = quasi-vector of expm(e hat(xi)) T(S), by scipy's expm
    and quaternion; near pi the chart itself is too ill-conditioned for
    differences (see the inverse test below instead). Over 1e5 cases this
    difference is within 1e-7 (validation/core_residuals.py)."""
    rng = make_rng("rate fd", regime, shape)
    p = random_params(rng, shape, regime)
    S = eq3(p.angle, p.translation, p.axis, p.point)
    xi = rng.normal(size=shape + (6,))
    T0 = quasi_to_matrix(S)
    h = 3e-5 / (1 + _norm(S))[..., None]
    fd = (matrix_to_quasi(expm_twist(h * xi) @ T0) - matrix_to_quasi(expm_twist(-h * xi) @ T0)) / (2 * h)
    rate = rate_from_twist(S, xi)
    assert np.all(_norm(rate - fd) <= 1e-7 * _norm(fd))


@over_quasi_regimes
@over_shapes
def test_rate_from_twist_inverts_twist_from_rate(regime, shape):
    """Both compositions are the identity, to the conditioning of the chart.

    rate -> twist -> rate loses ~eps |S|. twist -> rate -> twist loses
    ~eps n2 with n2 = 1 + |a|^2/4 = 1/cos^2(theta/2): the rate of a unit
    twist is of size n2, and its rounding alone moves the twist by ~eps n2
    (checked in exact rational arithmetic), so that direction is held to
    8 eps n2, which says nothing within ~1e-7 of pi."""
    rng = make_rng("inverse rate", regime, shape)
    (S,) = _quasi_vectors(rng, shape, regime, 1)
    S_dot, xi = rng.normal(size=shape + (6,)), rng.normal(size=shape + (6,))
    back = rate_from_twist(S, twist_from_rate(S, S_dot))
    assert np.all(_norm(back - S_dot) <= 4 * EPS * (1 + _norm(S)) * _norm(S_dot))
    n2 = 1 + np.sum(S[..., :3] ** 2, axis=-1) / 4
    assert np.all(_norm(twist_from_rate(S, rate_from_twist(S, xi)) - xi) <= 8 * EPS * n2 * _norm(xi))
