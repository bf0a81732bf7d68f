"""finite_screw.rotations against independent references: scipy's
``Rotation`` (quaternions, rotation vectors, fixed-axis Euler angles) and
Rodrigues' closed form ``cos t I + sin t [u]x + (1 - cos t) u u^T`` written
out here, in three regimes (uniform, near the identity, at and near the
half-turn) and with leading batch axes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from finite_screw.rotations import (frame_with_z, matrix_from_quaternion, quaternion_from_matrix, rotation_about,
                                    rpy_to_matrix)

REGIMES = ("uniform", "near_identity", "half_turn")
TOL = 1e-12


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def axes_and_angles(regime: str, n: int, seed: int = 0):
    """``n`` unit axes and angles in ``[0, pi]`` of one regime; the half-turns
    include the coordinate axes (where one quaternion component is all there is)."""
    rng = np.random.default_rng([seed, REGIMES.index(regime)])
    u = unit(rng.normal(size=(n, 3)))
    if regime == "uniform":
        t = rng.uniform(0, math.pi, n)
    elif regime == "near_identity":
        t = 10.0 ** rng.uniform(-12, -3, n)
    else:
        t = math.pi - np.concatenate([np.zeros(n // 2), 10.0 ** rng.uniform(-12, -4, n - n // 2)])
        u[:6] = np.vstack([np.eye(3), -np.eye(3)])
    return u, t


def rodrigues(u, t):
    """The closed form, one rotation: ``cos t I + sin t [u]x + (1 - cos t) u u^T``."""
    x, y, z = u
    cross = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return math.cos(t) * np.eye(3) + math.sin(t) * cross + (1 - math.cos(t)) * np.outer(u, u)


def scipy_wxyz(rotation: Rotation) -> np.ndarray:
    return rotation.as_quat(canonical=True)[..., [3, 0, 1, 2]]


def rotations_of(regime: str, n: int = 64, seed: int = 0) -> np.ndarray:
    u, t = axes_and_angles(regime, n, seed)
    if regime == "uniform":
        return Rotation.random(n, rng=np.random.default_rng(seed)).as_matrix()
    return Rotation.from_rotvec(u * t[:, None]).as_matrix()


# ---------------------------------------------------------------------- quaternions


@pytest.mark.parametrize("regime", REGIMES)
def test_quaternion_from_matrix_is_scipys(regime):
    R = rotations_of(regime)
    q = quaternion_from_matrix(R)
    ref = scipy_wxyz(Rotation.from_matrix(R))
    assert q.shape == (len(R), 4)
    assert (q[:, 0] >= 0).all()
    # At the half-turn w = 0 and both signs are the same rotation.
    err = np.minimum(np.abs(q - ref).max(-1), np.abs(q + ref).max(-1))
    assert err.max() < TOL
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)


@pytest.mark.parametrize("regime", REGIMES)
def test_quaternion_of_an_axis_angle_is_cos_and_sin_of_the_half_angle(regime):
    """From the axis and angle directly: ``q = (cos t/2, sin t/2 u)``."""
    u, t = axes_and_angles(regime, 64, seed=1)
    R = np.stack([rodrigues(uk, tk) for uk, tk in zip(u, t)])
    q = quaternion_from_matrix(R)
    ref = np.concatenate([np.cos(t / 2)[:, None], np.sin(t / 2)[:, None] * u], -1)
    err = np.minimum(np.abs(q - ref).max(-1), np.abs(q + ref).max(-1))
    assert err.max() < TOL


@pytest.mark.parametrize("regime", REGIMES)
def test_matrix_from_quaternion_is_scipys(regime):
    R = rotations_of(regime, seed=2)
    wxyz = scipy_wxyz(Rotation.from_matrix(R))
    np.testing.assert_allclose(matrix_from_quaternion(wxyz), Rotation.from_quat(wxyz[:, [1, 2, 3, 0]]).as_matrix(),
                               rtol=0, atol=TOL)
    # Not unit: normalised first (the scale carries no rotation).
    np.testing.assert_allclose(matrix_from_quaternion(3.5 * wxyz), R, rtol=0, atol=TOL)
    np.testing.assert_allclose(matrix_from_quaternion(-wxyz), R, rtol=0, atol=TOL)


@pytest.mark.parametrize("regime", REGIMES)
def test_the_torch_quaternion_is_scipys(regime):
    """Torch's twin: the same quaternion up to sign (that of the candidate
    it divides by), in float64, with batch axes (test_ik compiles it in
    the IK step)."""
    torch = pytest.importorskip("torch")
    from finite_screw.rotations import quaternion_from_matrix_torch

    R = rotations_of(regime, seed=9)
    ref = scipy_wxyz(Rotation.from_matrix(R))
    q = quaternion_from_matrix_torch(torch.as_tensor(R.reshape(4, 16, 3, 3))).numpy().reshape(-1, 4)
    err = np.minimum(np.abs(q - ref).max(-1), np.abs(q + ref).max(-1))
    assert err.max() < TOL
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)


def test_quaternion_functions_take_batch_axes():
    R = rotations_of("uniform", 24, seed=3).reshape(2, 3, 4, 3, 3)
    q = quaternion_from_matrix(R)
    assert q.shape == (2, 3, 4, 4)
    np.testing.assert_array_equal(q[1, 2, 3], quaternion_from_matrix(R[1, 2, 3]))
    assert quaternion_from_matrix(R[0, 0, 0]).shape == (4,)
    back = matrix_from_quaternion(q)
    assert back.shape == R.shape
    np.testing.assert_allclose(back, R, rtol=0, atol=TOL)
    np.testing.assert_array_equal(back[0, 1, 2], matrix_from_quaternion(q[0, 1, 2]))


def test_quaternion_of_the_identity_and_the_coordinate_half_turns():
    np.testing.assert_array_equal(quaternion_from_matrix(np.eye(3)), [1, 0, 0, 0])
    for k in range(3):
        half_turn = 2 * np.outer(np.eye(3)[k], np.eye(3)[k]) - np.eye(3)  # about axis k
        q = quaternion_from_matrix(half_turn)
        np.testing.assert_array_equal(np.abs(q), np.eye(4)[k + 1])


# ---------------------------------------------------------------------- roll, pitch, yaw


@pytest.mark.parametrize("regime", ("uniform", "near_identity", "gimbal_lock"))
def test_rpy_is_scipys_fixed_axis_xyz(regime):
    rng = np.random.default_rng(REGIMES.index(regime) if regime in REGIMES else 7)
    rpy = rng.uniform(-math.pi, math.pi, (64, 3))
    if regime == "near_identity":
        rpy = rpy * 1e-9
    elif regime == "gimbal_lock":
        rpy[:, 1] = np.where(rng.random(64) < 0.5, -1, 1) * (math.pi / 2 - 10.0 ** rng.uniform(-12, -6, 64))
    # scipy's lower-case "xyz": fixed axes, x first: Rz(yaw) Ry(pitch) Rx(roll).
    ref = Rotation.from_euler("xyz", rpy).as_matrix()
    np.testing.assert_allclose(rpy_to_matrix(rpy[:, 0], rpy[:, 1], rpy[:, 2]), ref, rtol=0, atol=TOL)


def test_rpy_broadcasts_and_takes_scalars():
    rng = np.random.default_rng(8)
    roll, pitch = rng.uniform(-3, 3, (2, 4, 1)), rng.uniform(-3, 3, (1, 5))
    R = rpy_to_matrix(roll, pitch, 0.3)
    assert R.shape == (2, 4, 5, 3, 3)
    np.testing.assert_allclose(R[1, 2, 3], Rotation.from_euler("xyz", [roll[1, 2, 0], pitch[0, 3], 0.3]).as_matrix(),
                               rtol=0, atol=TOL)
    assert rpy_to_matrix(0.1, 0.2, 0.3).shape == (3, 3)
    np.testing.assert_array_equal(rpy_to_matrix(0, 0, 0), np.eye(3))


# ---------------------------------------------------------------------- Rodrigues


@pytest.mark.parametrize("regime", REGIMES)
def test_rotation_about_is_rodrigues_closed_form_and_scipys_rotvec(regime):
    u, t = axes_and_angles(regime, 64, seed=4)
    for uk, tk in zip(u, t):
        R = rotation_about(uk, tk)
        np.testing.assert_allclose(R, rodrigues(uk, tk), rtol=0, atol=TOL)
        np.testing.assert_allclose(R, Rotation.from_rotvec(uk * tk).as_matrix(), rtol=0, atol=TOL)
    # A negative angle turns the other way.
    np.testing.assert_allclose(rotation_about(u[0], -t[0]), rodrigues(u[0], t[0]).T, rtol=0, atol=TOL)


# ---------------------------------------------------------------------- the frame of an axis


def minimal_rotation(n):
    """The turn about ``e_z x n`` by the angle between them (scipy's rotvec)."""
    k = np.cross([0.0, 0.0, 1.0], n)
    s = np.linalg.norm(k)
    return Rotation.from_rotvec(k / s * math.atan2(s, n[2])).as_matrix()


@pytest.mark.parametrize("regime", REGIMES)
def test_frame_with_z_is_the_minimal_rotation(regime):
    """Near the identity ``n`` is close to ``+e_z``; at the half-turn, close to ``-e_z``."""
    _, t = axes_and_angles(regime, 64, seed=5)
    # n: e_z turned by t about an axis normal to e_z.
    phi = np.random.default_rng(6).uniform(0, 2 * math.pi, len(t))
    normal = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], -1)
    for axis, angle in zip(normal, t):
        n = rodrigues(axis, angle) @ [0.0, 0.0, 1.0]
        R = frame_with_z(n)
        if n[2] < 0 and np.linalg.norm(n[:2]) < 1e-7:  # MuJoCo's snap to -e_z: below
            np.testing.assert_array_equal(R, np.diag([1.0, -1.0, -1.0]))
            continue
        np.testing.assert_allclose(R[:, 2], n, rtol=0, atol=TOL)
        np.testing.assert_allclose(R, minimal_rotation(n), rtol=0, atol=TOL)
        np.testing.assert_allclose(R @ R.T, np.eye(3), rtol=0, atol=TOL)
        assert abs(np.linalg.det(R) - 1) < TOL


def test_frame_with_z_normalises_and_handles_minus_z():
    n = unit([0.3, -0.4, 0.5])
    np.testing.assert_allclose(frame_with_z(7.0 * n), frame_with_z(n), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(frame_with_z([0, 0, 1]), np.eye(3))
    # -e_z: a half-turn about x (MuJoCo's choice).
    np.testing.assert_array_equal(frame_with_z([0, 0, -2]), rodrigues(np.array([1.0, 0, 0]), math.pi).round(15))


@pytest.mark.parametrize("tilt", [0.5, 1e-3, 1e-5, 1e-6, 2e-7, 5e-8, 1e-9, 0.0])
@pytest.mark.parametrize("z", [1.0, -1.0])
def test_frame_with_z_is_mujocos_zaxis(tilt, z):
    """MuJoCo's compiled body frame of ``zaxis``, near +e_z and -e_z (where
    1 + n_z cancels): the same rotation, to rounding, except that MuJoCo
    snaps to the identity within 1e-7 of +e_z (we keep the given axis)."""
    mujoco = pytest.importorskip("mujoco")
    v = np.array([0.6 * tilt, 0.8 * tilt, z])
    xml = (f'<mujoco><worldbody><body zaxis="{v[0]:.17g} {v[1]:.17g} {v[2]:.17g}">'
           '<joint type="hinge"/><geom size="0.1"/></body></worldbody></mujoco>')
    R_mj = np.zeros(9)
    mujoco.mju_quat2Mat(R_mj, mujoco.MjModel.from_xml_string(xml).body_quat[1])
    R = frame_with_z(v)
    if z > 0 and tilt < 1e-7:
        np.testing.assert_allclose(R_mj.reshape(3, 3), np.eye(3), rtol=0, atol=1e-15)
        np.testing.assert_allclose(R[:, 2], unit(v), rtol=0, atol=TOL)
    else:
        np.testing.assert_allclose(R, R_mj.reshape(3, 3), rtol=0, atol=TOL)
