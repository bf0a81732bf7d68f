"""The drop-in's transforms (finite_screw.compat.pytorch_kinematics.transforms):
rotation conversions against scipy's Rotation and against finite-screw's own
group type (FiniteScrew: the rotation part of H is the quaternion
(w, a/2)), every public name against pytorch-kinematics itself, Transform3d
and its subclasses against explicit 4x4 products, in the regimes that break
conversions (uniform, near the identity, at half-turns)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

torch = pytest.importorskip("torch")
Rotation = pytest.importorskip("scipy.spatial.transform").Rotation

import finite_screw.compat.pytorch_kinematics as fpk  # noqa: E402
from finite_screw.compat.pytorch_kinematics import transforms as ft  # noqa: E402
from finite_screw.compat.pytorch_kinematics.transforms import rotation_conversions as frc  # noqa: E402
from finite_screw.errors import InvalidInputError  # noqa: E402
from finite_screw.screw import FiniteScrew  # noqa: E402

REGIMES = ("uniform", "near_identity", "half_turn")
CONVENTIONS = ("XYZ", "ZYX", "YZX", "XZY", "ZXY", "YXZ", "XYX", "ZYZ", "ZXZ", "YZY")


def quats(regime: str, n: int = 64, seed: int = 0) -> np.ndarray:
    """Unit ``w x y z`` quaternions of the regime, both signs of ``w``."""
    rng = np.random.default_rng([seed, REGIMES.index(regime)])
    if regime == "uniform":
        q = rng.normal(size=(n, 4))
    else:
        axis = rng.normal(size=(n, 3))
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        angle = rng.uniform(-1e-7, 1e-7, n) if regime == "near_identity" else math.pi + rng.uniform(-1e-7, 1e-7, n)
        q = np.concatenate([np.cos(angle / 2)[:, None], np.sin(angle / 2)[:, None] * axis], 1)
        q[::2] *= -1
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def scipy_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(q_wxyz[:, [1, 2, 3, 0]]).as_matrix()


def same_rotation(q1, q2) -> float:
    """``min(|q1 - q2|, |q1 + q2|)``: q and -q are one rotation."""
    q1, q2 = np.asarray(q1), np.asarray(q2)
    return float(np.minimum(np.abs(q1 - q2).max(-1), np.abs(q1 + q2).max(-1)).max())


def t64(x):
    return torch.as_tensor(np.asarray(x), dtype=torch.float64)


# --------------------------------------------------------------------------
# Rotation conversions against scipy and FiniteScrew
# --------------------------------------------------------------------------


@pytest.mark.parametrize("regime", REGIMES)
def test_quaternion_matrix_round_trip_against_scipy(regime):
    q = quats(regime)
    R = frc.quaternion_to_matrix(t64(q)).numpy()
    assert np.abs(R - scipy_matrix(q)).max() < 1e-14
    back = frc.matrix_to_quaternion(t64(R)).numpy()
    assert same_rotation(back, q) < 1e-12
    assert np.abs(np.linalg.norm(back, axis=1) - 1).max() < 1e-14
    std = frc.standardize_quaternion(t64(back)).numpy()
    assert (std[:, 0] >= 0).all() and same_rotation(std, q) < 1e-12


@pytest.mark.parametrize("regime", REGIMES)
def test_quaternions_agree_with_finite_screw_rotation(regime):
    """FiniteScrew's homogeneous (w, a, c, b) of a pure rotation: the quaternion is (w, a/2)."""
    q = quats(regime, seed=1)
    R = scipy_matrix(q)
    T = np.zeros((len(q), 4, 4))
    T[:, :3, :3], T[:, 3, 3] = R, 1.0
    H = FiniteScrew.from_matrix(T).homogeneous
    q_screw = np.concatenate([H[:, :1], H[:, 1:4] / 2], 1)
    assert same_rotation(frc.matrix_to_quaternion(t64(R)).numpy(), q_screw) < 1e-12
    # The rotation vector is the twist's angular part (FiniteScrew.log).
    w = FiniteScrew.from_matrix(T).log()[:, :3]
    rv = frc.quaternion_to_axis_angle(frc.standardize_quaternion(t64(q))).numpy()
    if regime == "half_turn":  # +-axis * pi: the same rotation, either sign
        assert np.minimum(np.abs(rv - w).max(1), np.abs(rv + w).max(1)).max() < 1e-6
    else:
        assert np.abs(rv - w).max() < 1e-12


@pytest.mark.parametrize("regime", REGIMES)
def test_axis_angle_against_scipy(regime):
    q = quats(regime, seed=2)
    rv = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_rotvec()
    assert same_rotation(frc.axis_angle_to_quaternion(t64(rv)).numpy(), q) < 1e-12
    assert np.abs(frc.axis_angle_to_matrix(t64(rv)).numpy() - scipy_matrix(q)).max() < 1e-13
    back = frc.matrix_to_axis_angle(t64(scipy_matrix(q)))  # some rotation vector of the same rotation
    assert np.abs(Rotation.from_rotvec(back.numpy()).as_matrix() - scipy_matrix(q)).max() < 1e-12
    angle = np.linalg.norm(rv, axis=1)
    axis = rv / np.where(angle > 0, angle, 1.0)[:, None]
    R = frc.axis_and_angle_to_matrix_33(t64(axis), t64(angle)).numpy()
    assert np.abs(R - scipy_matrix(q)).max() < 1e-13
    T = frc.axis_and_angle_to_matrix_44(t64(axis), t64(angle)).numpy()
    assert np.abs(T[:, :3, :3] - R).max() == 0 and np.abs(T[:, 3] - [0, 0, 0, 1]).max() == 0


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_euler_angles_against_scipy(convention):
    rng = np.random.default_rng(3)
    proper = convention[0] == convention[2]
    a = np.stack([rng.uniform(-math.pi, math.pi, 50),
                  rng.uniform(0.01, math.pi - 0.01, 50) if proper else rng.uniform(-1.55, 1.55, 50),
                  rng.uniform(-math.pi, math.pi, 50)], 1)
    R_ref = Rotation.from_euler(convention, a).as_matrix()  # upper case: intrinsic
    assert np.abs(frc.euler_angles_to_matrix(t64(a), convention).numpy() - R_ref).max() < 1e-14
    back = frc.matrix_to_euler_angles(t64(R_ref), convention).numpy()
    assert np.abs(back - a).max() < 1e-10  # inside the principal ranges the angles come back


@pytest.mark.parametrize("axes", sorted(frc._AXES2TUPLE))
def test_quaternion_from_euler_against_scipy(axes):
    rng = np.random.default_rng(4)
    rpy = rng.uniform(-math.pi, math.pi, (20, 3))
    seq = axes[1:] if axes[0] == "s" else axes[1:].upper()  # static: extrinsic; rotating: intrinsic
    ref = Rotation.from_euler(seq, rpy).as_quat()[:, [3, 0, 1, 2]]
    given = t64(rpy)
    out = frc.quaternion_from_euler(given, axes).numpy()
    assert same_rotation(out, ref) < 1e-14
    assert torch.equal(given, t64(rpy)), "the input must not change"
    assert same_rotation(frc.quaternion_from_euler(t64(rpy), frc._AXES2TUPLE[axes]).numpy(), ref) < 1e-14


def test_quaternion_algebra_against_scipy():
    q1, q2 = quats("uniform", seed=5), quats("uniform", seed=6)
    prod = frc.quaternion_raw_multiply(t64(q1), t64(q2)).numpy()
    ref = (Rotation.from_quat(q1[:, [1, 2, 3, 0]]) * Rotation.from_quat(q2[:, [1, 2, 3, 0]])).as_quat()[:, [3, 0, 1, 2]]
    assert same_rotation(prod, ref) < 1e-14
    assert (frc.quaternion_multiply(t64(q1), t64(q2)).numpy()[:, 0] >= 0).all()
    inv = frc.quaternion_invert(t64(q1)).numpy()
    assert same_rotation(frc.quaternion_raw_multiply(t64(q1), t64(inv)).numpy(), np.tile([1.0, 0, 0, 0], (64, 1))) < 1e-15
    p = np.random.default_rng(7).normal(size=(64, 3))
    assert np.abs(frc.quaternion_apply(t64(q1), t64(p)).numpy() - np.einsum("nij,nj->ni", scipy_matrix(q1), p)).max() < 1e-14
    xyzw = frc.wxyz_to_xyzw(t64(q1)).numpy()
    assert np.array_equal(xyzw, q1[:, [1, 2, 3, 0]]) and np.array_equal(frc.xyzw_to_wxyz(t64(xyzw)).numpy(), q1)


def test_pos_rot_6d_and_9d():
    q = quats("uniform", seed=8)
    p = np.random.default_rng(9).normal(size=(64, 3))
    T = frc.pos_rot_to_matrix(t64(p), t64(q[:, [1, 2, 3, 0]])).numpy()
    assert np.abs(T[:, :3, :3] - scipy_matrix(q)).max() < 1e-14 and np.array_equal(T[:, :3, 3], p)
    pos, rot = frc.matrix_to_pos_rot(t64(T))
    assert np.array_equal(pos.numpy(), p) and same_rotation(rot.numpy()[:, [3, 0, 1, 2]], q) < 1e-12
    R = t64(scipy_matrix(q))
    assert torch.allclose(frc.rotation_6d_to_matrix(frc.matrix_to_rotation_6d(R)), R, atol=1e-14)
    assert torch.allclose(frc.se3_9d_to_matrix44(frc.matrix44_to_se3_9d(t64(T))), t64(T), atol=1e-14)
    D = frc.axis_and_d_to_pris_matrix(t64([[0.0, 0.6, 0.8]]), t64([2.0])).numpy()[0]
    assert np.array_equal(D, np.block([[np.eye(3), np.array([[0.0], [1.2], [1.6]])], [np.zeros((1, 3)), np.ones((1, 1))]]))


def test_random_rotations_are_rotations():
    R = frc.random_rotations(200, dtype=torch.float64)
    assert R.shape == (200, 3, 3) and R.dtype == torch.float64
    assert torch.allclose(R @ R.transpose(1, 2), torch.eye(3, dtype=torch.float64).expand(200, 3, 3), atol=1e-14)
    assert torch.allclose(torch.det(R), torch.ones(200, dtype=torch.float64), atol=1e-14)
    assert (frc.random_quaternions(50)[:, 0] >= 0).all() and frc.random_rotation().shape == (3, 3)


def test_math_helpers():
    q1, q2 = t64(quats("uniform", seed=10)), t64(quats("uniform", seed=11))
    ref = (Rotation.from_quat(q1.numpy()[:, [1, 2, 3, 0]]).inv() * Rotation.from_quat(q2.numpy()[:, [1, 2, 3, 0]])).magnitude()
    assert np.abs(ft.quaternion_angular_distance(q1, q2).numpy() - ref).max() < 1e-12
    assert bool(ft.quaternion_close(q1, -q1)) and not bool(ft.quaternion_close(q1, q2))
    q2_before = q2.clone()
    mid = ft.quaternion_slerp(q1, q2, 0.3).numpy()
    assert torch.equal(q2, q2_before), "slerp must not change its inputs"
    r1, r2 = Rotation.from_quat(q1.numpy()[:, [1, 2, 3, 0]]), Rotation.from_quat(q2.numpy()[:, [1, 2, 3, 0]])
    ref_mid = np.stack([(r1[k] * (r1[k].inv() * r2[k]) ** 0.3).as_quat()[[3, 0, 1, 2]] for k in range(len(q1))])
    assert same_rotation(mid, ref_mid) < 1e-12
    x = t64(np.linspace(-1.2, 1.2, 41))
    y = ft.acos_linear_extrapolation(x, 0.9).numpy()
    inside = np.abs(x.numpy()) <= 0.9
    assert np.abs(y[inside] - np.arccos(x.numpy()[inside])).max() < 1e-15
    slope = -1 / math.sqrt(1 - 0.81)
    assert abs(y[-1] - (math.acos(0.9) + slope * (1.2 - 0.9))) < 1e-14
    R = t64(scipy_matrix(quats("uniform", seed=12)))
    assert np.abs(ft.so3_rotation_angle(R, cos_bound=0.0).numpy() - Rotation.from_matrix(R.numpy()).magnitude()).max() < 1e-7
    rv = ft.so3_log_map(R)
    assert torch.allclose(ft.so3_exp_map(rv), R, atol=1e-12)
    assert torch.allclose(ft.so3.hat_inv(ft.so3.hat(rv)), rv)


# --------------------------------------------------------------------------
# Transform3d and its subclasses
# --------------------------------------------------------------------------


def homogeneous(R, p):
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, p, 1.0
    return T


def test_transform3d_rot_as_matrix_quaternion_or_euler():
    q = quats("uniform", seed=13)[:5]
    p = np.random.default_rng(14).normal(size=(5, 3))
    ref = homogeneous(scipy_matrix(q), p)
    for rot in (q, scipy_matrix(q)):
        assert np.abs(fpk.Transform3d(rot=t64(rot), pos=t64(p), dtype=torch.float64).get_matrix().numpy() - ref).max() < 1e-14
    euler = np.array([0.3, -0.4, 1.2])  # (3,): intrinsic XYZ, pytorch-kinematics' default
    T = fpk.Transform3d(rot=euler, dtype=torch.float64).get_matrix().numpy()[0]
    assert np.abs(T[:3, :3] - Rotation.from_euler("XYZ", euler).as_matrix()).max() < 1e-15
    batched = fpk.Transform3d(rot=t64(np.tile(euler, (4, 1))), dtype=torch.float64)
    assert len(batched) == 4 and np.abs(batched.get_matrix().numpy()[2] - T).max() < 1e-15


def test_transform_points_normals_and_shape_operators():
    rng = np.random.default_rng(15)
    q = quats("uniform", seed=16)[:3]
    R, p = scipy_matrix(q), rng.normal(size=(3, 3))
    s = np.array([2.0, 0.5, 3.0])
    t = fpk.Transform3d(rot=t64(R), pos=t64(p), dtype=torch.float64).scale(t64(s[None]))
    A = R * s[None, None, :]  # R @ diag(s)
    pts = rng.normal(size=(7, 3))
    assert np.abs(t.transform_points(t64(pts)).numpy() - (np.einsum("nij,pj->npi", A, pts) + p[:, None])).max() < 1e-13
    normals = rng.normal(size=(7, 3))
    ref = np.einsum("nij,pj->npi", np.linalg.inv(A).transpose(0, 2, 1), normals)  # the inverse transpose
    assert np.abs(t.transform_normals(t64(normals)).numpy() - ref).max() < 1e-13
    b2b = t.transform_points(t64(pts[:3]), batch_to_batch=True).numpy()
    assert np.abs(b2b - (np.einsum("nij,nj->ni", A, pts[:3]) + p)).max() < 1e-13
    S = rng.normal(size=(7, 3, 3))
    Ainv = np.linalg.inv(A)
    ref = np.einsum("nji,pjk,nkl->npil", Ainv, S, Ainv)
    assert np.abs(t.transform_shape_operator(t64(S)).numpy() - ref).max() < 1e-12
    with pytest.raises(InvalidInputError, match="normals"):
        t.transform_normals(t64(np.zeros((7, 2))))


def test_compose_inverse_stack_and_subclasses():
    rng = np.random.default_rng(17)
    xyz = rng.normal(size=(4, 3))
    tr = fpk.Translate(t64(xyz), dtype=torch.float64)
    assert np.abs(tr.get_matrix().numpy() - homogeneous(np.tile(np.eye(3), (4, 1, 1)), xyz)).max() == 0
    assert np.abs(fpk.Translate(1.0, 2.0, t64([3.0, 4.0]), dtype=torch.float64).get_matrix().numpy()[:, :3, 3]
                  - [[1, 2, 3], [1, 2, 4]]).max() == 0
    sc = fpk.Scale(2.0, dtype=torch.float64)
    assert np.array_equal(sc.get_matrix().numpy()[0], np.diag([2.0, 2.0, 2.0, 1.0]))
    assert np.array_equal(sc.inverse().get_matrix().numpy()[0], np.diag([0.5, 0.5, 0.5, 1.0]))
    ra = fpk.RotateAxisAngle(90.0, axis="Z")
    assert ra.dtype == torch.float64
    assert np.abs(ra.get_matrix().numpy()[0, :3, :3] - Rotation.from_euler("z", 90, degrees=True).as_matrix()).max() < 1e-15
    R = scipy_matrix(quats("uniform", seed=18)[:4])
    rot = fpk.Rotate(t64(R), dtype=torch.float64)
    T = rot.compose(tr)  # rot @ tr
    ref = homogeneous(R, np.zeros(3)) @ homogeneous(np.tile(np.eye(3), (4, 1, 1)), xyz)
    assert np.abs(T.get_matrix().numpy() - ref).max() < 1e-15
    assert np.abs(T.inverse().get_matrix().numpy() - np.linalg.inv(ref)).max() < 1e-14
    chained = fpk.Transform3d(dtype=torch.float64).rotate(t64(R)).translate(t64(xyz)).rotate_axis_angle(30.0, "X")
    ref2 = ref @ homogeneous(Rotation.from_euler("x", 30, degrees=True).as_matrix(), np.zeros(3))
    assert np.abs(chained.get_matrix().numpy() - ref2).max() < 1e-14
    st = T.stack(tr, fpk.Transform3d(dtype=torch.float64))
    assert len(st) == 9 and torch.equal(st.get_matrix()[4:8], tr.get_matrix())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fpk.Rotate(t64(2 * np.eye(3)), dtype=torch.float64)
    assert any("not a valid rotation" in str(w.message) for w in caught)
    with pytest.raises(InvalidInputError, match="axis"):
        fpk.RotateAxisAngle(1.0, axis="W")
    with pytest.raises(InvalidInputError, match="pos"):
        fpk.Transform3d(pos=t64(np.zeros((2, 2))))
    with pytest.raises(InvalidInputError, match="rot"):
        fpk.Transform3d(rot=t64(np.zeros((2, 5))))
    with pytest.raises(InvalidInputError, match="batch"):
        fpk.Transform3d(pos=t64(np.zeros((2, 3))), rot=t64(np.tile([1.0, 0, 0, 0], (3, 1))))
    assert fpk.Transform3d(dtype=torch.float64).to(dtype=torch.float32).dtype == torch.float32


# --------------------------------------------------------------------------
# Against pytorch-kinematics itself
# --------------------------------------------------------------------------

pkk = pytest.importorskip("pytorch_kinematics")


def test_top_level_names_match_pytorch_kinematics():
    theirs = {k for k in dir(pkk.transforms) if not k.startswith("_")} - {"perturbation", "sample_perturbations",
                                                                          "linalg"}
    ours = set(dir(fpk.transforms))
    assert theirs <= ours, sorted(theirs - ours)
    wanted = ["matrix_to_quaternion", "quaternion_to_matrix", "axis_angle_to_quaternion", "matrix_to_euler_angles",
              "euler_angles_to_matrix", "quaternion_from_euler", "wxyz_to_xyzw", "xyzw_to_wxyz",
              "standardize_quaternion", "quaternion_slerp", "quaternion_angular_distance", "pos_rot_to_matrix",
              "matrix_to_pos_rot", "random_rotations", "axis_and_angle_to_matrix_33", "quaternion_close",
              "Transform3d", "Translate", "Rotate", "RotateAxisAngle", "Scale"]
    for name in wanted:
        assert hasattr(fpk, name) and hasattr(pkk, name), name
    import finite_screw.compat.pytorch_kinematics.transforms.math as m  # noqa: F401
    from finite_screw.compat.pytorch_kinematics.transforms.math import quaternion_close  # noqa: F401
    from finite_screw.compat.pytorch_kinematics.transforms import rotation_conversions  # noqa: F401


@pytest.mark.parametrize("regime", REGIMES)
def test_conversions_equal_pytorch_kinematics(regime):
    q = t64(quats(regime, seed=19))
    pr = pkk.transforms.rotation_conversions
    R = frc.quaternion_to_matrix(q)
    assert torch.allclose(R, pr.quaternion_to_matrix(q), atol=1e-14)
    assert torch.allclose(frc.matrix_to_quaternion(R), pr.matrix_to_quaternion(R), atol=1e-12)
    assert torch.allclose(frc.quaternion_to_axis_angle(q), pr.quaternion_to_axis_angle(q), atol=1e-9)
    rv = pr.quaternion_to_axis_angle(frc.standardize_quaternion(q))
    assert torch.allclose(frc.axis_angle_to_quaternion(rv), pr.axis_angle_to_quaternion(rv), atol=1e-14)
    for conv in ("XYZ", "ZYX", "ZYZ"):
        assert torch.allclose(frc.matrix_to_euler_angles(R, conv), pr.matrix_to_euler_angles(R, conv), atol=1e-7)
    rpy = t64(np.random.default_rng(20).uniform(-3, 3, (10, 3)))
    for axes in ("sxyz", "rzyx", "szyz", "rxyz"):
        assert torch.allclose(frc.quaternion_from_euler(rpy, axes), pr.quaternion_from_euler(rpy.clone(), axes),
                              atol=1e-14)
    q2 = t64(quats(regime, seed=21))
    assert torch.allclose(frc.quaternion_multiply(q, q2), pr.quaternion_multiply(q, q2), atol=1e-14)
    assert torch.allclose(ft.quaternion_angular_distance(q, q2), pkk.quaternion_angular_distance(q, q2), atol=1e-12)


def test_transform3d_equals_pytorch_kinematics():
    rng = np.random.default_rng(22)
    rot, pos = t64(quats("uniform", seed=23)[:3]), t64(rng.normal(size=(3, 3)))
    pts, normals = t64(rng.normal(size=(6, 3))), t64(rng.normal(size=(6, 3)))
    ours = fpk.Transform3d(rot=rot, pos=pos, dtype=torch.float64)
    theirs = pkk.Transform3d(rot=rot, pos=pos, dtype=torch.float64)
    assert torch.allclose(ours.get_matrix(), theirs.get_matrix(), atol=1e-15)
    assert torch.allclose(ours.transform_points(pts), theirs.transform_points(pts), atol=1e-14)
    assert torch.allclose(ours.transform_normals(normals), theirs.transform_normals(normals), atol=1e-14)
    a = ours.translate(1.0, 2.0, 3.0).rotate_axis_angle(20.0, "Y").scale(2.0)
    b = theirs.translate(1.0, 2.0, 3.0, dtype=torch.float64).rotate_axis_angle(20.0, "Y").scale(2.0, dtype=torch.float64)
    assert torch.allclose(a.get_matrix(), b.get_matrix(), atol=1e-14)
    assert torch.allclose(ours.stack(ours).get_matrix(), theirs.stack(theirs).get_matrix())
    assert torch.allclose(ours.inverse().get_matrix(), theirs.inverse().get_matrix(), atol=1e-14)
    # A documented difference: after scale() pytorch-kinematics' inverse transposes the linear part.
    scaled = ours.scale(2.0)
    assert torch.allclose(scaled.inverse().get_matrix(), torch.linalg.inv(scaled.get_matrix()), atol=1e-14)
    assert not torch.allclose(theirs.scale(2.0, dtype=torch.float64).inverse().get_matrix(),
                              torch.linalg.inv(scaled.get_matrix()), atol=1e-3)
    for a, b in ((ours, theirs), (ours.compose(fpk.Rotate(t64(np.eye(3)), dtype=torch.float64)), theirs)):
        assert torch.allclose(ft.so3_rotation_angle(a.get_matrix()[:, :3, :3]),
                              pkk.transforms.so3_rotation_angle(b.get_matrix()[:, :3, :3]), atol=1e-12)
    e = torch.tensor([0.1, 0.2, 0.3], dtype=torch.float64)
    assert torch.allclose(fpk.Transform3d(rot=e, dtype=torch.float64).get_matrix(),
                          pkk.Transform3d(rot=e, dtype=torch.float64).get_matrix(), atol=1e-15)


def test_documented_difference_inputs_left_alone():
    """pytorch-kinematics halves the caller's Euler angles and flips the caller's
    q2 in place; the drop-in leaves both alone (checked on both)."""
    rpy = torch.tensor([[0.2, 0.4, 0.6]], dtype=torch.float64)
    pkk.quaternion_from_euler(rpy)
    assert torch.equal(rpy, torch.tensor([[0.1, 0.2, 0.3]], dtype=torch.float64))
    rpy = torch.tensor([[0.2, 0.4, 0.6]], dtype=torch.float64)
    fpk.quaternion_from_euler(rpy)
    assert torch.equal(rpy, torch.tensor([[0.2, 0.4, 0.6]], dtype=torch.float64))
    q1 = t64(quats("uniform", n=3, seed=24))
    for slerp, changes in ((pkk.quaternion_slerp, True), (fpk.quaternion_slerp, False)):
        q2 = -q1.clone()
        before = q2.clone()
        slerp(q1, q2, 0.5)
        assert torch.equal(q2, before) is not changes
