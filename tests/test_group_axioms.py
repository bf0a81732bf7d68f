"""The four group axioms of finite screws under the triangle product
(paper Sec. 3-4: closure Eq. 13, associativity Eq. 21, identity Eq. 27,
inverse Eq. 28), each checked on 4x4 matrices built by Rodrigues' formula
from the same screw parameters."""

from __future__ import annotations

import numpy as np
import pytest
from utils import (
    BATCH_SHAPES,
    QUASI_VECTOR_REGIMES,
    REGIMES,
    eq3,
    make_rng,
    max_abs,
    random_screws,
    rigid_inverse,
    rigidity_error,
    rodrigues,
)

from finite_screw import FiniteScrew

# Pose entries are O(1) (axis points ~ N(0, 1)); a few ulps of rounding in
# each of the O(10) operations of a product.
POSE_TOL = 1e-13

over_shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
over_regimes = pytest.mark.parametrize("regime", REGIMES)


@over_regimes
@over_shapes
def test_closure_gives_rigid_transform(regime, shape):
    rng = make_rng("closure", regime, shape)
    a, pa = random_screws(rng, shape, regime)
    b, pb = random_screws(rng, shape, regime)
    ab = a.then(b)
    T = ab.as_matrix()
    assert T.shape == shape + (4, 4)
    # R orthonormal, det 1, last row (0, 0, 0, 1).
    assert rigidity_error(T).max(initial=0) < 1e-14
    # ... and it is the right rigid transform.
    assert max_abs(T - rodrigues(*pb) @ rodrigues(*pa)) < POSE_TOL
    # The stored form stays a unit dual quaternion (the Study quadric).
    w, A, c, B = ab.homogeneous[..., 0], ab.homogeneous[..., 1:4], ab.homogeneous[..., 4], ab.homogeneous[..., 5:]
    assert max_abs(w**2 + np.sum(A * A, -1) / 4 - 1) < 1e-14
    assert max_abs(w * c + np.sum(A * B, -1) / 4) < 1e-14


@over_regimes
@over_shapes
def test_associativity(regime, shape):
    rng = make_rng("assoc", regime, shape)
    (a, pa), (b, pb), (c, pc) = (random_screws(rng, shape, regime) for _ in range(3))
    left = a.then(b).then(c).as_matrix()
    right = a.then(b.then(c)).as_matrix()
    assert max_abs(left - right) < POSE_TOL
    assert max_abs(left - rodrigues(*pc) @ rodrigues(*pb) @ rodrigues(*pa)) < POSE_TOL


@over_regimes
@over_shapes
def test_identity_both_sides(regime, shape):
    rng = make_rng("identity", regime, shape)
    a, pa = random_screws(rng, shape, regime)
    T_ref = rodrigues(*pa)
    zero = FiniteScrew.from_vector(np.zeros(6))  # S = 0, Eq. 27
    assert np.array_equal(zero.as_matrix(), np.eye(4))
    assert np.array_equal(FiniteScrew.identity(shape).as_matrix(), np.broadcast_to(np.eye(4), shape + (4, 4)))
    for e in (zero, FiniteScrew.identity(shape)):
        assert max_abs(a.then(e).as_matrix() - T_ref) < POSE_TOL
        assert max_abs(e.then(a).as_matrix() - T_ref) < POSE_TOL


@over_regimes
@over_shapes
def test_inverse_both_sides(regime, shape):
    rng = make_rng("inverse", regime, shape)
    a, pa = random_screws(rng, shape, regime)
    inv = a.inverse()
    eye = np.broadcast_to(np.eye(4), shape + (4, 4))
    assert max_abs(a.then(inv).as_matrix() - eye) < POSE_TOL
    assert max_abs(inv.then(a).as_matrix() - eye) < POSE_TOL
    assert max_abs(inv.as_matrix() - rigid_inverse(rodrigues(*pa))) < POSE_TOL


@pytest.mark.parametrize("regime", QUASI_VECTOR_REGIMES)
@over_shapes
def test_inverse_is_minus_S(regime, shape):
    """Eq. 28: the inverse of the quasi-vector S is -S (where S is finite)."""
    rng = make_rng("minus S", regime, shape)
    a, pa = random_screws(rng, shape, regime)
    S_inv, mask = a.inverse().vector_masked()
    minus_S = -eq3(pa.angle, pa.translation, pa.axis, pa.point)
    keep = ~mask
    rel = np.linalg.norm(S_inv[keep] - minus_S[keep], axis=-1) / np.linalg.norm(minus_S[keep], axis=-1)
    assert rel.max(initial=0) < 1e-14
