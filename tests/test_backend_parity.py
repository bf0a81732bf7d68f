"""Every backend's algebra module against the numpy reference.

The numpy reference is ``finite_screw.homogeneous`` (the homogeneous form:
the triangle product of Eq. 13, normalisation, the rigid-motion screw, the
zero-quaternion check), ``finite_screw.algebra.cross`` (the screw cross
product, Eq. 14) and ``FiniteScrew.as_matrix`` / ``FiniteScrew.adjoint``
(the pose and the adjoint). The compiled (``evaluators/numba/algebra.py``)
and the torch (``evaluators/torch/algebra.py``) modules must give the same
numbers, float64, to 1e-13, on basis vectors and in three regimes of unit
screws: uniform, near the identity, and at half-turns (``w = cos(theta/2)``
at or next to 0, where the quasi-vector of Eq. 3 is infinite and only the
homogeneous form is exact).
"""

from __future__ import annotations

import numpy as np
import pytest

from finite_screw import FiniteScrew, homogeneous
from finite_screw.algebra import cross as screw_cross
from finite_screw.errors import InvalidInputError
from finite_screw.settings import numba_available

TOL = 1e-13
REGIMES = ("basis", "uniform", "near_identity", "half_turn")
N = 64  # screws per regime


def _quaternions(rng, n, regime):
    """Unit quaternions ``(n, 4)`` xyzw of the regime's rotations."""
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    if regime == "uniform":
        angle = rng.uniform(-np.pi, np.pi, n)
    elif regime == "near_identity":
        angle = rng.choice([1.0, -1.0], n) * 10.0 ** rng.uniform(-12, -3, n)
    else:  # half-turns: exactly pi, and within 1e-9 of it on both sides
        angle = np.pi + rng.choice([0.0, 1.0, -1.0], n) * 10.0 ** rng.uniform(-15, -9, n)
    return np.concatenate([np.sin(angle / 2)[:, None] * axis, np.cos(angle / 2)[:, None]], axis=-1)


def _translations(rng, n, regime):
    if regime == "near_identity":
        return rng.uniform(-1, 1, (n, 3)) * 10.0 ** rng.uniform(-12, -3, (n, 1))
    return rng.uniform(-1, 1, (n, 3))


def unit_screws(regime, seed=0):
    """Unit homogeneous screws ``(n, 8)`` of a regime (``basis``: the identity,
    the three half-turns about the axes, the pure unit translations, and
    half-turns about axes through unit offsets)."""
    if regime == "basis":
        e = np.eye(3)
        hs = [homogeneous.rigid_h(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))]
        hs += [homogeneous.rigid_h(np.zeros(3), np.append(e[k], 0.0)) for k in range(3)]
        hs += [homogeneous.rigid_h(e[k], np.array([0.0, 0.0, 0.0, 1.0])) for k in range(3)]
        hs += [homogeneous.rigid_h(e[k], np.append(e[(k + 1) % 3], 0.0)) for k in range(3)]
        return np.array(hs)
    rng = np.random.default_rng(seed)
    return homogeneous.rigid_h(_translations(rng, N, regime), _quaternions(rng, N, regime))


def pairs(regime):
    """``(h1, h2)``: every ordered pair of the regime's unit screws (basis), or
    two independent draws. The basis regime also takes the raw basis vectors
    of R^8 (the product is bilinear: its table on the basis is the whole product)."""
    if regime == "basis":
        H = unit_screws("basis")
        E = np.eye(8)
        h1 = np.concatenate([np.repeat(H, len(H), 0), np.repeat(E, 8, 0)])
        h2 = np.concatenate([np.tile(H, (len(H), 1)), np.tile(E, (8, 1))])
        return h1, h2
    return unit_screws(regime, 1), unit_screws(regime, 2)


def twists(regime, seed=3):
    """Twists ``(n, 6)``: the basis of R^6 (all ordered pairs are built by the tests), or random ones."""
    if regime == "basis":
        return np.eye(6)
    rng = np.random.default_rng(seed)
    scale = 10.0 ** rng.uniform(-12, -3, (N, 1)) if regime == "near_identity" else 1.0
    return rng.uniform(-1, 1, (N, 6)) * scale


def twist_pairs(regime):
    if regime == "basis":
        E = np.eye(6)
        return np.repeat(E, 6, 0), np.tile(E, (6, 1))
    return twists(regime, 3), twists(regime, 4)


def close(a, b, tol=TOL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape, (a.shape, b.shape)
    err = np.abs(a - b).max(initial=0.0)
    assert err <= tol, err


def test_the_regimes_are_what_they_say():
    """The inputs' own checks: unit screws, and the half-turns at |w| <= 1e-9."""
    for regime in REGIMES:
        H = unit_screws(regime)
        close(H[:, 0] ** 2 + (H[:, 1:4] ** 2).sum(-1) / 4, np.ones(len(H)), 1e-15)
    assert np.abs(unit_screws("half_turn")[:, 0]).max() <= 1e-9
    assert np.abs(unit_screws("near_identity")[:, 0] - 1).max() <= 1e-6


# ---------------------------------------------------------------------- numba

needs_numba = pytest.mark.skipif(not numba_available(), reason="numba is not installed ('finite-screw[fast]')")


@pytest.fixture(scope="module")
def nb():
    from finite_screw.evaluators.numba import algebra

    return algebra


def _rows(f, *arrays):
    """``f`` applied row by row (the compiled helpers take one screw, as tuples)."""
    return np.array([f(*(tuple(float(x) for x in row) for row in rows)) for rows in zip(*arrays)])


@needs_numba
@pytest.mark.parametrize("regime", REGIMES)
def test_numba_product(nb, regime):
    h1, h2 = pairs(regime)
    close(_rows(nb._product, h1, h2), homogeneous.product(h1, h2))


@needs_numba
@pytest.mark.parametrize("regime", ["uniform", "near_identity", "half_turn"])
def test_numba_joint_product(nb, regime):
    """A 1-DoF joint's product ``(c, s2 xi_w, 0, s2 xi_v) △ h2`` without its zero terms."""
    rng = np.random.default_rng(5)
    _, h2 = pairs(regime)
    xi = rng.normal(size=(len(h2), 6))
    xi[:, :3] /= np.linalg.norm(xi[:, :3], axis=-1, keepdims=True)
    x = {"uniform": rng.uniform(-np.pi, np.pi, len(h2)), "near_identity": rng.uniform(-1e-9, 1e-9, len(h2)),
         "half_turn": np.pi + rng.uniform(-1e-12, 1e-12, len(h2))}[regime]
    c, s2 = np.cos(x / 2), 2 * np.sin(x / 2)
    hj = np.concatenate([c[:, None], s2[:, None] * xi[:, :3], np.zeros((len(x), 1)), s2[:, None] * xi[:, 3:]], -1)
    got = np.array([nb._joint_product(c[k], s2[k], tuple(xi[k]), tuple(h2[k])) for k in range(len(x))])
    close(got, homogeneous.product(hj, h2))


@needs_numba
@pytest.mark.parametrize("regime", REGIMES)
def test_numba_normalize_pose_and_adjoint(nb, regime):
    """On products of unit screws (unit to rounding, which the compiled
    normalisation and pose assume: one Newton step, ``1/n2`` as ``2 - n2``)."""
    h1, h2 = pairs(regime)
    h = homogeneous.product(h1, h2)
    n2 = h[:, 0] ** 2 + (h[:, 1:4] ** 2).sum(-1) / 4
    h = h[np.abs(n2 - 1) < 1e-12]  # the basis regime's raw basis vectors of R^8 are not unit screws
    assert len(h)
    close(_rows(nb._normalize, h), homogeneous.normalize(h))
    T = FiniteScrew(homogeneous.normalize(h)).as_matrix()
    R_p = [nb._pose(tuple(row)) for row in h]
    close(np.array([r for r, _ in R_p]).reshape(-1, 3, 3), T[:, :3, :3])
    close(np.array([p for _, p in R_p]), T[:, :3, 3])
    tw = np.resize(twists("uniform"), (len(h), 6)) if regime != "basis" else np.resize(np.eye(6), (len(h), 6))
    moved = np.array([nb._moved(R, p, tuple(t)) for (R, p), t in zip(R_p, tw)])
    close(moved, FiniteScrew(homogeneous.normalize(h)).adjoint(tw))
    inv = np.empty((len(h), 6))
    for k, ((R, p), t) in enumerate(zip(R_p, tw)):
        nb._adjoint_inverse(np.array(R).reshape(3, 3), np.array(p), t, inv[k])
    close(inv, FiniteScrew(homogeneous.normalize(h)).inverse().adjoint(tw))


@needs_numba
@pytest.mark.parametrize("regime", REGIMES)
def test_numba_rigid_h_and_the_zero_quaternion(nb, regime):
    rng = np.random.default_rng(7)
    if regime == "basis":
        p = np.repeat(np.vstack([np.zeros(3), np.eye(3)]), 4, 0)
        quat = np.tile(np.eye(4), (4, 1))
    else:
        p, quat = _translations(rng, N, regime), _quaternions(rng, N, regime)
    got = np.array([nb._rigid_h(*pk, qk[3], qk[0], qk[1], qk[2]) for pk, qk in zip(p, quat)])
    close(got, homogeneous.rigid_h(p, quat))
    for qk in quat:  # unit already: the scale is 1 and the status OK
        s, status = nb._unit_quaternion(*qk)
        assert status == 0 and abs(s - 1) <= 1e-15
    s, status = nb._unit_quaternion(0.0, 0.0, 0.0, 1e-13)
    assert status != 0
    with pytest.raises(InvalidInputError, match="quaternion"):
        homogeneous.unit_quaternion(np.array([0.0, 0.0, 0.0, 1e-13]), "ball")


@needs_numba
@pytest.mark.parametrize("regime", REGIMES)
def test_numba_bracket_and_shift(nb, regime):
    x, y = twist_pairs(regime)
    out = np.empty_like(x)
    for k in range(len(x)):
        nb._bracket(x[k], y[k], out[k])
    close(out, screw_cross(x, y))
    p = np.resize(_translations(np.random.default_rng(8), N, "uniform"), (len(x), 3))
    for k in range(len(x)):
        nb._shift(x[k], p[k], out[k])
    close(out, np.concatenate([x[:, :3], x[:, 3:] + np.cross(x[:, :3], p)], -1))


# ---------------------------------------------------------------------- torch


@pytest.fixture(scope="module")
def th():
    torch = pytest.importorskip("torch", reason="torch is not installed ('finite-screw[torch]')")
    from finite_screw.evaluators.torch import algebra

    return torch, algebra


@pytest.mark.parametrize("regime", REGIMES)
def test_torch_product_and_normalize_in_both_layouts(th, regime):
    torch, alg = th
    h1, h2 = pairs(regime)
    ref = homogeneous.product(h1, h2)
    t1, t2 = torch.tensor(h1), torch.tensor(h2)
    close(alg.product(t1, t2).numpy(), ref)  # component-last (second order)
    close(alg.product(t1.T, t2.T, dim=-2).T.numpy(), ref)  # component-major (first order)
    nonzero = np.abs(ref[:, :4]).sum(-1) > 0  # normalisation needs a rotation part
    r = torch.tensor(ref[nonzero])
    close(alg.normalize(r).numpy(), homogeneous.normalize(ref[nonzero]))
    close(alg.normalize(r.T, dim=-2).T.numpy(), homogeneous.normalize(ref[nonzero]))


@pytest.mark.parametrize("regime", REGIMES)
def test_torch_pose_adjoint_rigid_h(th, regime):
    torch, alg = th
    H = unit_screws(regime, 9)
    T = FiniteScrew(H).as_matrix()
    R, p = alg.pose(torch.tensor(H))
    close(R.numpy(), T[:, :3, :3])
    close(p.numpy(), T[:, :3, 3])
    tw = np.resize(twists("uniform" if regime == "basis" else regime), (len(H), 6))
    close(alg.adjoint(R, p, torch.tensor(tw)[:, None, :])[:, 0].numpy(), FiniteScrew(H).adjoint(tw))
    close(alg.adjoint_inverse(R, p, torch.tensor(tw)).numpy(), FiniteScrew(H).inverse().adjoint(tw))
    rng = np.random.default_rng(10)
    pts, quat = _translations(rng, N, "uniform"), _quaternions(rng, N, "uniform" if regime == "basis" else regime)
    ref = homogeneous.rigid_h(pts, quat)
    close(alg.rigid_h(torch.tensor(pts), torch.tensor(quat)).numpy(), ref)
    close(alg.rigid_h(torch.tensor(pts).T, torch.tensor(quat).T, dim=-2).T.numpy(), ref)
    close(alg.unit_quaternion(torch.tensor(3 * quat)).numpy(), quat)


@pytest.mark.parametrize("regime", REGIMES)
def test_torch_bracket_and_shift(th, regime):
    torch, alg = th
    x, y = twist_pairs(regime)
    close(alg.bracket(torch.tensor(x), torch.tensor(y)).numpy(), screw_cross(x, y))
    p = np.resize(_translations(np.random.default_rng(11), N, "uniform"), (len(x), 3))
    close(alg.shift_to(torch.tensor(x), torch.tensor(p)).numpy(),
          np.concatenate([x[:, :3], x[:, 3:] + np.cross(x[:, :3], p)], -1))
