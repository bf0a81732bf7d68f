"""FiniteScrew against independent references: 4x4 products of Rodrigues
matrices, the paper's Eq. 3 and Eq. 13 written with its own symbols, and
scipy's matrix exponential. Half-turns (docs/conventions.md, Half-turns and the homogeneous form) get their own section."""

from __future__ import annotations

import numpy as np
import pytest
from utils import (
    BATCH_SHAPES,
    QUASI_VECTOR_REGIMES,
    REGIMES,
    ScrewParams,
    closest_point,
    eq3,
    eq13,
    expm_twist,
    hat,
    make_rng,
    max_abs,
    quasi_to_matrix,
    random_params,
    random_screws,
    random_unit,
    rigid_inverse,
    rodrigues,
)

from finite_screw import HALF_TURN_TOL, FiniteScrew, HalfTurnError, triangle

# Pose entries are O(1); a product is a few dozen flops, each within an ulp.
POSE_TOL = 1e-13
EPS = np.finfo(float).eps

over_shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
over_regimes = pytest.mark.parametrize("regime", REGIMES)
over_quasi_regimes = pytest.mark.parametrize("regime", QUASI_VECTOR_REGIMES)


def _relative(x, ref):
    """Row-wise ``|x - ref| / |ref|``."""
    return np.linalg.norm(x - ref, axis=-1) / np.linalg.norm(ref, axis=-1)


# --------------------------------------------------------------------- 4x4 form


@over_regimes
@over_shapes
def test_as_matrix_matches_rodrigues(regime, shape):
    rng = make_rng("as_matrix", regime, shape)
    a, pa = random_screws(rng, shape, regime)
    T_ref = rodrigues(*pa)
    assert a.batch_shape == shape
    assert max_abs(a.as_matrix() - T_ref) < POSE_TOL
    assert max_abs(a.rotation() - T_ref[..., :3, :3]) < POSE_TOL
    assert max_abs(a.translation() - T_ref[..., :3, 3]) < POSE_TOL


@over_regimes
@over_shapes
def test_from_matrix_round_trip(regime, shape):
    rng = make_rng("from_matrix", regime, shape)
    T_ref = rodrigues(*random_params(rng, shape, regime))
    a = FiniteScrew.from_matrix(T_ref)
    assert a.batch_shape == shape
    assert max_abs(a.as_matrix() - T_ref) < POSE_TOL


@over_quasi_regimes
@over_shapes
def test_from_vector_round_trip(regime, shape):
    """``from_vector(S)`` of the Eq. 3 quasi-vector is the Rodrigues pose and
    gives ``S`` back (where ``S`` is not flagged as a half-turn)."""
    rng = make_rng("from_vector", regime, shape)
    p = random_params(rng, shape, regime)
    S = eq3(p.angle, p.translation, p.axis, p.point)
    a = FiniteScrew.from_vector(S)
    # S itself is rounded: a relative eps of |S| ~ 4/(pi - theta) is a pose
    # error of eps |S| (docs/conventions.md, Half-turns and the homogeneous form); nothing can do better from S alone.
    err = np.abs(a.as_matrix() - rodrigues(*p)).max(axis=(-1, -2))
    assert np.all(err < POSE_TOL + 16 * EPS * np.linalg.norm(S, axis=-1))
    S_back, mask = a.vector_masked()
    np.testing.assert_array_equal(mask, np.abs(np.cos(p.angle / 2)) < HALF_TURN_TOL)
    assert _relative(S_back[~mask], S[~mask]).max(initial=0) < 1e-14


@over_quasi_regimes
@over_shapes
def test_vector_matches_eq3(regime, shape):
    rng = make_rng("eq3", regime, shape)
    a, p = random_screws(rng, shape, regime)
    S, mask = a.vector_masked()
    ref = eq3(p.angle, p.translation, p.axis, p.point)
    assert _relative(S[~mask], ref[~mask]).max(initial=0) < 1e-14
    if not mask.any():
        assert _relative(a.vector, ref).max(initial=0) < 1e-14


# --------------------------------------------------------------------- the triangle product


@over_regimes
@over_shapes
def test_then_matches_matrix_product(regime, shape):
    """T(a △ b) = T(b) @ T(a): a is applied first (Eq. 8, 13)."""
    rng = make_rng("then", regime, shape)
    a, pa = random_screws(rng, shape, regime)
    b, pb = random_screws(rng, shape, regime)
    assert max_abs(a.then(b).as_matrix() - rodrigues(*pb) @ rodrigues(*pa)) < POSE_TOL


@pytest.mark.parametrize("regime_a", REGIMES)
@pytest.mark.parametrize("regime_b", REGIMES)
def test_then_matches_matrix_product_mixed_regimes(regime_a, regime_b):
    rng = make_rng("then mixed", regime_a, regime_b)
    a, pa = random_screws(rng, (64,), regime_a)
    b, pb = random_screws(rng, (64,), regime_b)
    assert max_abs(a.then(b).as_matrix() - rodrigues(*pb) @ rodrigues(*pa)) < POSE_TOL


def _cos_half_of_product(pa: ScrewParams, pb: ScrewParams) -> np.ndarray:
    """cos(theta_12 / 2) of ``a`` then ``b`` from the quaternion product (Eq. 9, real part)."""
    c1, s1 = np.cos(pa.angle / 2), np.sin(pa.angle / 2)
    c2, s2 = np.cos(pb.angle / 2), np.sin(pb.angle / 2)
    return c1 * c2 - s1 * s2 * np.sum(pa.axis * pb.axis, axis=-1)


@over_quasi_regimes
@over_shapes
def test_then_matches_eq13(regime, shape):
    """The quasi-vector of ``a.then(b)`` equals Eq. 13 (with Eq. 14's cross
    product) evaluated from the paper's symbols theta, t, s, r.

    Eq. 13 divides by ``D = cos(theta_12/2) / (cos(theta_1/2) cos(theta_2/2))``;
    a quasi-vector carries a relative error ``~ eps / |cos(theta_12/2)|`` by
    either route, so the tolerance scales with it and products within 1e-6
    of a half-turn (where D ~ 0) are left out.
    """
    rng = make_rng("eq13", regime, shape)
    a, pa = random_screws(rng, shape, regime)
    b, pb = random_screws(rng, shape, regime)
    w12 = np.abs(_cos_half_of_product(pa, pb))
    ref = eq13(pa.angle, pa.translation, pa.axis, pa.point, pb.angle, pb.translation, pb.axis, pb.point)
    S, mask = a.then(b).vector_masked()
    keep = (w12 > 1e-6) & ~mask
    assert np.all(keep | (w12 < 1e-6 + 1e-8))  # only true near-half-turns were masked
    rel = _relative(S[keep], ref[keep])
    assert np.all(rel <= 1e-14 / w12[keep])


@over_regimes
@over_shapes
@pytest.mark.parametrize("n", [1, 2, 5])
def test_triangle_is_chained_matrix_product(regime, shape, n):
    """S_1 △ S_2 △ ... △ S_n  <->  T_n @ ... @ T_1 (Eq. 15, 34)."""
    rng = make_rng("triangle", regime, shape, n)
    screws, T_ref = [], np.broadcast_to(np.eye(4), shape + (4, 4))
    for _ in range(n):
        s, p = random_screws(rng, shape, regime)
        screws.append(s)
        T_ref = rodrigues(*p) @ T_ref
    assert max_abs(triangle(*screws).as_matrix() - T_ref) < POSE_TOL * n


# --------------------------------------------------------------------- exp / log / screw parameters


def _random_twist(rng, shape, regime):
    """A twist whose rotation angle |w| lies in ``regime``."""
    p = random_params(rng, shape, regime)
    return np.concatenate([p.angle[..., None] * p.axis, rng.normal(size=tuple(shape) + (3,))], axis=-1)


@over_regimes
@over_shapes
def test_exp_matches_scipy_expm(regime, shape):
    rng = make_rng("exp", regime, shape)
    xi = _random_twist(rng, shape, regime)
    assert max_abs(FiniteScrew.exp(xi).as_matrix() - expm_twist(xi)) < POSE_TOL


@pytest.mark.parametrize("angle", [0.0, 1e-3, 1e-2 * (1 - 1e-9), 1e-2, 1e-2 * (1 + 1e-9), 3e-2, 2.0, 4.0, 7.0])
def test_exp_across_branches_and_past_pi(angle):
    """Both sides of the small-angle Taylor switch, and angles past pi (periodic)."""
    rng = make_rng("exp branch", angle)
    xi = np.concatenate([angle * random_unit(rng, (32,)), rng.normal(size=(32, 3))], axis=-1)
    assert max_abs(FiniteScrew.exp(xi).as_matrix() - expm_twist(xi)) < POSE_TOL


@pytest.mark.parametrize(
    "angle", [0.0, 1e-3, 1e-2 * (1 - 1e-9), 1e-2, 1e-2 * (1 + 1e-9), 3e-2, 2.0, np.pi - 1e-6, np.pi - 1e-9]
)
def test_log_across_branches(angle):
    """log(exp(xi)) = xi on both sides of the small-angle Taylor switch."""
    rng = make_rng("log branch", angle)
    xi = np.concatenate([angle * random_unit(rng, (32,)), rng.normal(size=(32, 3))], axis=-1)
    a = FiniteScrew.from_matrix(expm_twist(xi))
    assert max_abs(a.log() - xi) < POSE_TOL


@over_regimes
@over_shapes
def test_log_round_trip(regime, shape):
    """expm(hat(log S)) is the pose; |w| in [0, pi]; log(exp(xi)) = xi below pi."""
    rng = make_rng("log", regime, shape)
    a, p = random_screws(rng, shape, regime)
    xi = a.log()
    assert xi.shape == shape + (6,)
    assert max_abs(expm_twist(xi) - rodrigues(*p)) < POSE_TOL
    theta = np.linalg.norm(xi[..., :3], axis=-1)
    # |w| is the norm of a 3-vector: at a half-turn it may round an ulp or two past pi.
    assert np.all((theta >= 0) & (theta <= np.pi * (1 + 4 * EPS)))
    np.testing.assert_allclose(theta, np.abs(p.angle), rtol=0, atol=1e-14)

    xi_ref = _random_twist(rng, shape, regime)
    if regime != "half_turn":  # at pi the axis sign of the log is a free choice
        assert max_abs(FiniteScrew.exp(xi_ref).log() - xi_ref) < POSE_TOL


@over_regimes
@over_shapes
def test_screw_parameters_round_trip(regime, shape):
    """Chasles parameters: axis unit, angle in [0, pi] (within (-pi, pi]),
    point the axis point closest to the origin; from_screw rebuilds the pose."""
    rng = make_rng("params", regime, shape)
    a, p = random_screws(rng, shape, regime)
    axis, point, angle, translation = a.screw_parameters()
    assert axis.shape == shape + (3,) and point.shape == shape + (3,)
    assert angle.shape == shape and translation.shape == shape
    assert max_abs(np.linalg.norm(axis, axis=-1) - 1) < 1e-15
    assert np.all((angle > -np.pi) & (angle <= np.pi)) and np.all(angle >= 0)
    assert max_abs(np.sum(point * axis, axis=-1)) < 1e-13  # perpendicular: the closest point
    # Sign-free comparison with the parameters drawn (s, theta, t) ~ (-s, -theta, -t).
    assert max_abs(np.abs(np.sum(axis * p.axis, axis=-1)) - 1) < 1e-13
    assert max_abs(point - closest_point(p.axis, p.point)) < 1e-13
    assert max_abs(translation[..., None] * axis - p.translation[..., None] * p.axis) < 1e-13
    assert max_abs(angle - np.abs(p.angle)) < 1e-14
    assert max_abs(FiniteScrew.from_screw(axis, point, angle, translation).as_matrix() - rodrigues(*p)) < POSE_TOL


def test_screw_parameters_pure_translation_and_identity():
    rng = make_rng("pure translation")
    s, r, t = random_unit(rng, (16,)), rng.normal(size=(16, 3)), rng.uniform(0.1, 2, 16)
    axis, point, angle, translation = FiniteScrew.from_screw(s, r, 0.0, t).screw_parameters()
    np.testing.assert_allclose(axis, s, atol=1e-15)
    np.testing.assert_array_equal(angle, 0.0)
    np.testing.assert_array_equal(point, 0.0)
    np.testing.assert_allclose(translation, t, rtol=1e-15)
    axis, point, angle, translation = FiniteScrew.identity().screw_parameters()
    assert angle == 0 and translation == 0 and np.array_equal(axis, [0, 0, 1])


# --------------------------------------------------------------------- actions


@over_regimes
@over_shapes
def test_adjoint_is_conjugation(regime, shape):
    """Ad_S xi = vee(T hat(xi) T^-1) (docs/conventions.md, The adjoint)."""
    rng = make_rng("adjoint", regime, shape)
    a, p = random_screws(rng, shape, regime)
    xi = rng.normal(size=shape + (6,))
    T = rodrigues(*p)
    X = T @ hat(xi) @ rigid_inverse(T)
    ref = np.concatenate([np.stack([X[..., 2, 1], X[..., 0, 2], X[..., 1, 0]], -1), X[..., :3, 3]], -1)
    assert max_abs(a.adjoint(xi) - ref) < POSE_TOL * 10  # |p| up to ~6: products of O(10)
    assert max_abs(a.inverse().adjoint(a.adjoint(xi)) - xi) < POSE_TOL * 10


@over_regimes
@over_shapes
def test_apply_is_matrix_times_point(regime, shape):
    rng = make_rng("apply", regime, shape)
    a, p = random_screws(rng, shape, regime)
    x = rng.normal(size=shape + (3,))
    ref = np.einsum("...ij,...j->...i", rodrigues(*p), np.concatenate([x, np.ones(shape + (1,))], -1))
    assert np.allclose(ref[..., 3], 1.0)
    assert max_abs(a.apply(x) - ref[..., :3]) < POSE_TOL


# --------------------------------------------------------------------- half-turns


HALF_TURN_ANGLES = [np.pi, -np.pi, np.pi - 1e-15, np.pi - 1e-12, np.pi - 1e-9, np.pi - 1e-6, -(np.pi - 1e-9)]


@pytest.mark.parametrize("angle", HALF_TURN_ANGLES)
def test_half_turn_poses_exact(angle):
    """from_screw, from_matrix, as_matrix and a product landing on the
    half-turn are exact to rounding at and near pi."""
    rng = make_rng("half turn", angle)
    p = ScrewParams(random_unit(rng, (32,)), rng.normal(size=(32, 3)), np.full(32, angle), rng.uniform(-1, 1, 32))
    T_ref = rodrigues(*p)
    assert max_abs(FiniteScrew.from_screw(*p).as_matrix() - T_ref) < POSE_TOL
    assert max_abs(FiniteScrew.from_matrix(T_ref).as_matrix() - T_ref) < POSE_TOL
    # a △ b = the half-turn, with a random: b = T_ref @ T(a)^-1, built as a matrix.
    pa = random_params(rng, (32,), "uniform")
    a = FiniteScrew.from_screw(*pa)
    b = FiniteScrew.from_matrix(T_ref @ rigid_inverse(rodrigues(*pa)))
    ab = a.then(b)
    assert max_abs(ab.as_matrix() - T_ref) < POSE_TOL
    np.testing.assert_array_equal(ab.half_turn_mask(), np.abs(np.cos(angle / 2)) < HALF_TURN_TOL)


def test_vector_raises_at_half_turn_and_masked_view_flags_it():
    rng = make_rng("vector at pi")
    p = random_params(rng, (3, 4), "uniform")
    angle = p.angle.copy()
    angle[1, 2] = np.pi
    angle[2, 0] = -np.pi
    a = FiniteScrew.from_screw(p.axis, p.point, angle, p.translation)
    expected = np.zeros((3, 4), bool)
    expected[1, 2] = expected[2, 0] = True
    np.testing.assert_array_equal(a.half_turn_mask(), expected)
    with pytest.raises(HalfTurnError, match=r"^vector: 2 of 12 .*batch index \(1, 2\)"):
        a.vector
    S, mask = a.vector_masked()
    np.testing.assert_array_equal(mask, expected)
    assert np.all(np.isinf(S[expected])) and np.all(np.isfinite(S[~expected]))
    ref = eq3(angle, p.translation, p.axis, p.point)
    assert _relative(S[~expected], ref[~expected]).max() < 1e-14
    # A HalfTurnError is an InvalidInputError is a ValueError.
    with pytest.raises(ValueError):
        a.vector


def test_vector_near_half_turn_matches_eq3():
    """1e-6 from pi the quasi-vector (~4e6) is finite and matches Eq. 3 to
    relative 1e-9, also through from_matrix (where eps/cos(theta/2) ~ 1e-10
    of rounding is unavoidable)."""
    rng = make_rng("vector near pi")
    p = ScrewParams(random_unit(rng, (64,)), rng.normal(size=(64, 3)), np.pi - 1e-6, rng.uniform(-1, 1, 64))
    p = p._replace(angle=np.where(rng.random(64) < 0.5, -1, 1) * p.angle)
    ref = eq3(p.angle, p.translation, p.axis, p.point)
    a = FiniteScrew.from_screw(*p)
    assert not a.half_turn_mask().any()
    assert np.all(np.isfinite(a.vector))
    assert _relative(a.vector, ref).max() < 1e-14
    assert _relative(FiniteScrew.from_matrix(rodrigues(*p)).vector, ref).max() < 1e-9


def test_half_turn_tol_semantics():
    """``half_turn_mask`` is ``|cos(theta/2)| < HALF_TURN_TOL``: with the
    1e-8 tolerance, within ~2e-8 rad of pi."""
    assert HALF_TURN_TOL == 1e-8
    gaps = np.array([0.0, 1e-12, 1e-9, 1.9e-8, 2.1e-8, 1e-7, 1e-3])
    angle = np.concatenate([np.pi - gaps, -(np.pi - gaps)])
    a = FiniteScrew.from_screw([0.0, 0.0, 1.0], [1.0, 2.0, 0.0], angle, 0.5)
    expected = np.abs(np.cos(angle / 2)) < HALF_TURN_TOL  # sin(gap / 2) < 1e-8
    np.testing.assert_array_equal(expected, np.tile(gaps < 2e-8, 2))
    np.testing.assert_array_equal(a.half_turn_mask(), expected)
    S, mask = a.vector_masked()
    np.testing.assert_array_equal(np.isinf(S).all(-1), expected)
    with pytest.raises(HalfTurnError):
        a.vector
    a[~expected].vector  # the rest is fine


@pytest.mark.parametrize("gap", [1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 1e-14, 0.0])
def test_homogeneous_product_stays_exact_where_eq13_degrades(gap):
    """docs/conventions.md, Half-turns: composing through plain quasi-vectors (Eq. 13, then
    back to a pose) loses ``~eps / (pi - theta)`` of accuracy as the product
    approaches a half-turn; the homogeneous ``then`` stays at rounding.

    Two screws about parallel axes whose angles add up to pi - gap. Only our
    bound is asserted; the Eq. 13 error is reported in the message (measured:
    ~1e-13 at gap 1e-2, ~1e-9 at 1e-6, ~1e-5 at 1e-10, ~0.1 at 1e-14).
    """
    rng = make_rng("precision", gap)
    n = 64
    s, r1, r2 = random_unit(rng, (n,)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    th1 = rng.uniform(0.3, 2.5, n)
    th2 = np.pi - gap - th1
    t1, t2 = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    T_ref = rodrigues(s, r2, th2, t2) @ rodrigues(s, r1, th1, t1)
    ours = FiniteScrew.from_screw(s, r1, th1, t1).then(FiniteScrew.from_screw(s, r2, th2, t2))
    with np.errstate(all="ignore"):
        via_eq13 = max_abs(quasi_to_matrix(eq13(th1, t1, s, r1, th2, t2, s, r2)) - T_ref)
    err = max_abs(ours.as_matrix() - T_ref)
    assert err < 1e-14, f"homogeneous {err:.1e}, via Eq. 13 {via_eq13:.1e}"


# --------------------------------------------------------------------- broadcasting


SMALL_SHAPES = [(), (1,), (3, 1, 2)]


@pytest.mark.parametrize("shape_a", SMALL_SHAPES, ids=str)
@pytest.mark.parametrize("shape_b", SMALL_SHAPES, ids=str)
@pytest.mark.parametrize("regime", ["uniform", "half_turn"])
def test_then_broadcasts(shape_a, shape_b, regime):
    rng = make_rng("broadcast then", shape_a, shape_b, regime)
    a, pa = random_screws(rng, shape_a, regime)
    b, pb = random_screws(rng, shape_b, regime)
    ab = a.then(b)
    assert ab.batch_shape == np.broadcast_shapes(shape_a, shape_b)
    assert max_abs(ab.as_matrix() - rodrigues(*pb) @ rodrigues(*pa)) < POSE_TOL


@pytest.mark.parametrize(
    "shapes",
    [((3, 1, 2), (1,), (), ()), ((), (3, 1, 2), (1,), ()), ((1,), (), (3, 1, 2), (1, 1)), ((), (), (), (3, 1, 2))],
    ids=str,
)
def test_from_screw_broadcasts(shapes):
    sh_axis, sh_point, sh_angle, sh_t = shapes
    rng = make_rng("broadcast from_screw", shapes)
    axis = random_unit(rng, sh_axis) * 2.5  # need not be unit
    point = rng.normal(size=sh_point + (3,))
    angle, t = rng.uniform(-np.pi, np.pi, sh_angle), rng.uniform(-1, 1, sh_t)
    a = FiniteScrew.from_screw(axis, point, angle, t)
    expected = np.broadcast_shapes(sh_axis, sh_point, sh_angle, sh_t)
    assert a.batch_shape == expected
    T_ref = np.empty(expected + (4, 4))
    B = lambda x, k: np.broadcast_to(x, expected + x.shape[len(x.shape) - k :])  # noqa: E731
    ax, pt, an, tt = B(axis, 1), B(point, 1), B(np.asarray(angle), 0), B(np.asarray(t), 0)
    for idx in np.ndindex(expected):  # one scalar Rodrigues matrix per entry
        T_ref[idx] = rodrigues(ax[idx], pt[idx], an[idx], tt[idx])
    assert max_abs(a.as_matrix() - T_ref) < POSE_TOL
