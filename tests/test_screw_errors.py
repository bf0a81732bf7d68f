"""Bad input to the core raises InvalidInputError (a ValueError) whose message
starts with the name of the argument at fault."""

from __future__ import annotations

import numpy as np
import pytest
from utils import rodrigues

from finite_screw import (
    FiniteScrew,
    HalfTurnError,
    InvalidInputError,
    cross,
    hat,
    rate_from_twist,
    triangle,
    twist_from_rate,
)

GOOD_T = rodrigues([0.0, 0.6, 0.8], [1.0, -2.0, 0.5], 1.1, 0.3)
A = FiniteScrew.from_screw([0, 0, 1], [1, 0, 0], 0.5, 0.1)


def test_invalid_input_error_is_a_value_error():
    assert issubclass(InvalidInputError, ValueError)
    assert issubclass(HalfTurnError, InvalidInputError)


# (callable, argument name in the message)
WRONG_SHAPE = [
    (lambda: FiniteScrew.from_vector(np.zeros(5)), "S"),
    (lambda: FiniteScrew.from_vector(np.zeros((6, 2))), "S"),
    (lambda: FiniteScrew.from_homogeneous(np.ones(7)), "H"),
    (lambda: FiniteScrew.from_screw(np.ones(2), np.zeros(3), 0.1, 0.0), "axis"),
    (lambda: FiniteScrew.from_screw(np.ones(3), np.zeros(4), 0.1, 0.0), "point"),
    (lambda: FiniteScrew.from_matrix(np.eye(3)), "T"),
    (lambda: FiniteScrew.from_matrix(np.eye(4)[:3]), "T"),
    (lambda: FiniteScrew.exp(np.zeros(3)), "twist"),
    (lambda: A.adjoint(np.zeros(4)), "twist"),
    (lambda: A.apply(np.zeros(6)), "points"),
    (lambda: cross(np.zeros(5), np.zeros(6)), "x"),
    (lambda: cross(np.zeros(6), np.zeros((2, 3))), "y"),
    (lambda: hat(np.zeros(3)), "twist"),
    (lambda: twist_from_rate(np.zeros(3), np.zeros(6)), "S"),
    (lambda: twist_from_rate(np.zeros(6), np.zeros(3)), "S_dot"),
    (lambda: rate_from_twist(np.zeros(7), np.zeros(6)), "S"),
    (lambda: rate_from_twist(np.zeros(6), np.zeros(2)), "twist"),
]


@pytest.mark.parametrize("call, name", WRONG_SHAPE)
def test_wrong_shape(call, name):
    with pytest.raises(InvalidInputError, match=rf"^{name}: expected shape"):
        call()


def _with(value, shape, index):
    x = np.ones(shape)
    x[index] = value
    return x


NON_FINITE = [
    (lambda v: FiniteScrew.from_vector(_with(v, 6, 3)), "S"),
    (lambda v: FiniteScrew.from_homogeneous(_with(v, 8, 0)), "H"),
    (lambda v: FiniteScrew.from_screw(_with(v, 3, 1), np.zeros(3), 0.1, 0.0), "axis"),
    (lambda v: FiniteScrew.from_screw(np.ones(3), _with(v, (2, 3), (1, 2)), 0.1, 0.0), "point"),
    (lambda v: FiniteScrew.from_screw(np.ones(3), np.zeros(3), v, 0.0), "angle"),
    (lambda v: FiniteScrew.from_screw(np.ones(3), np.zeros(3), [0.1, v], 0.0), "angle"),
    (lambda v: FiniteScrew.from_screw(np.ones(3), np.zeros(3), 0.1, v), "translation"),
    (lambda v: FiniteScrew.from_matrix(_with(v, (4, 4), (0, 3))), "T"),
    (lambda v: FiniteScrew.exp(_with(v, 6, 0)), "twist"),
    (lambda v: A.adjoint(_with(v, 6, 5)), "twist"),
    (lambda v: A.apply(_with(v, 3, 0)), "points"),
    (lambda v: cross(_with(v, 6, 0), np.ones(6)), "x"),
    (lambda v: cross(np.ones(6), _with(v, 6, 0)), "y"),
    (lambda v: twist_from_rate(_with(v, 6, 0), np.ones(6)), "S"),
    (lambda v: twist_from_rate(np.ones(6), _with(v, 6, 0)), "S_dot"),
    (lambda v: rate_from_twist(np.ones(6), _with(v, 6, 0)), "twist"),
]


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("call, name", NON_FINITE)
def test_non_finite(call, name, value):
    with pytest.raises(InvalidInputError, match=rf"^{name}: 1 non-finite"):
        call(value)


def test_not_a_number_at_all():
    with pytest.raises(InvalidInputError, match=r"^S: cannot convert"):
        FiniteScrew.from_vector(["a"] * 6)
    with pytest.raises(InvalidInputError, match=r"^angle: cannot convert"):
        FiniteScrew.from_screw([0, 0, 1], [0, 0, 0], "fast", 0.0)


@pytest.mark.parametrize("axis", [[0.0, 0.0, 0.0], [1e-13, 0.0, 0.0]])
def test_zero_axis(axis):
    with pytest.raises(InvalidInputError, match=r"^axis: zero"):
        FiniteScrew.from_screw(axis, [0, 0, 0], 0.3, 0.1)
    # ... also when only one entry of a batch is degenerate.
    with pytest.raises(InvalidInputError, match=r"^axis: zero"):
        FiniteScrew.from_screw([[0, 0, 1], axis], [0, 0, 0], 0.3, 0.1)


def test_zero_homogeneous():
    with pytest.raises(InvalidInputError, match=r"^H: the real part"):
        FiniteScrew.from_homogeneous([0, 0, 0, 0, 1, 1, 1, 1])


# --------------------------------------------------------------------- from_matrix: rigid or not


def test_from_matrix_non_orthonormal_beyond_tolerance():
    """R^T R - I beyond 1e-9 is refused; well within it, accepted."""
    bad = GOOD_T.copy()
    bad[0, :3] *= 1 + 1e-8  # |R^T R - I| ~ 2e-8
    with pytest.raises(InvalidInputError, match=r"^T: the rotation block is not orthonormal"):
        FiniteScrew.from_matrix(bad)
    batch = np.stack([GOOD_T, bad])
    with pytest.raises(InvalidInputError, match=r"^T: the rotation block is not orthonormal"):
        FiniteScrew.from_matrix(batch)
    sheared = GOOD_T.copy()
    sheared[0, 1] += 1e-3
    with pytest.raises(InvalidInputError, match=r"^T: the rotation block is not orthonormal"):
        FiniteScrew.from_matrix(sheared)
    almost = GOOD_T.copy()
    almost[0, :3] *= 1 + 1e-11  # |R^T R - I| ~ 2e-11
    assert np.abs(FiniteScrew.from_matrix(almost).as_matrix() - GOOD_T).max() < 1e-10


def test_from_matrix_reflection():
    mirrored = GOOD_T.copy()
    mirrored[:3, :3] = mirrored[:3, :3] @ np.diag([1.0, 1.0, -1.0])  # orthonormal, det -1
    with pytest.raises(InvalidInputError, match=r"^T: .*det -1"):
        FiniteScrew.from_matrix(mirrored)
    with pytest.raises(InvalidInputError, match=r"^T: .*det -1"):
        FiniteScrew.from_matrix(-np.eye(4) + np.diag([0, 0, 0, 2.0]))  # R = -I


@pytest.mark.parametrize("row", [[0, 0, 0, 2.0], [1e-6, 0, 0, 1], [0, 0, 0, 0]])
def test_from_matrix_bad_last_row(row):
    T = GOOD_T.copy()
    T[3] = row
    with pytest.raises(InvalidInputError, match=r"^T: the last row"):
        FiniteScrew.from_matrix(T)


# --------------------------------------------------------------------- others


def test_triangle_needs_a_screw():
    with pytest.raises(InvalidInputError, match=r"^triangle: needs at least one"):
        triangle()


def test_twist_from_rate_of_a_half_turn_screw():
    half = FiniteScrew.from_screw([0, 0, 1], [0, 0, 0], np.pi, 0.0)
    with pytest.raises(HalfTurnError, match=r"^vector: 1 of 1"):
        twist_from_rate(half, np.zeros(6))
    with pytest.raises(HalfTurnError, match=r"^vector:"):
        rate_from_twist(half, np.zeros(6))


def test_then_with_incompatible_batches_or_types():
    a = FiniteScrew.identity((3,))
    with pytest.raises(InvalidInputError, match=r"^other: batch shape \(4,\) does not broadcast with \(3,\)"):
        a.then(FiniteScrew.identity((4,)))
    with pytest.raises(InvalidInputError, match=r"^other: expected a FiniteScrew, got ndarray"):
        a.then(np.zeros(6))
    with pytest.raises(InvalidInputError, match=r"^other: batch shape"):
        triangle(a, a, FiniteScrew.identity((2, 1)), FiniteScrew.identity((5,)))
