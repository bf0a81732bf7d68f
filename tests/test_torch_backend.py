"""TorchRobot: the torch backend against 4x4 products, finite differences,
Pinocchio and the float64 numpy model; autograd against the Jacobian;
float32 against float64; bad input.

References: ``robot_utils.reference_fk`` (origin @ Rodrigues down the tree,
no finite_screw code), ``robot_utils.fd_jacobians`` (central differences),
``robot_utils.PinReference`` (Pinocchio by joint name), and ``Robot`` (the
numpy reference the torch backend promises to reproduce to 1e-12).
"""

from __future__ import annotations

import math
import warnings
import zlib
from functools import lru_cache

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from finite_screw import Robot, robots  # noqa: E402
from finite_screw.errors import FrameNotFoundError, InvalidInputError  # noqa: E402
from finite_screw.torch_backend import TorchRobot  # noqa: E402

from robot_utils import FD_RTOL, PinReference, fd_jacobians, read_tree, reference_fk, sample_q  # noqa: E402

REFERENCES = ("world", "local", "local_world_aligned")
BATCH_SHAPES = ((), (1,), (3, 1, 2))
REGIMES = ("uniform", "special", "near_identity")  # special: quarter/half-turns, composite half-turns

#: name -> (URDF source, Robot.from_urdf keywords). Arms with prismatic and
#: mimic fingers, a big tree with mimic grippers, a floating-base quadruped,
#: and the hand-written tree with every joint type (floating, planar, mimic).
CASES = {
    "panda": ("panda", dict(mimic=True)),
    "panda_independent": ("panda", dict(mimic=False)),
    "tiago": ("tiago", dict(mimic=True)),
    "a1_floating": ("a1", dict(floating_base=True)),
    "tree_all_types": ("tree_all_types", dict(mimic=True)),
    "tree_all_types_independent": ("tree_all_types", dict(mimic=False)),
}
#: Cases whose q is one value per velocity (no floating / planar joint): q = v.
ONE_DOF = ("panda", "panda_independent", "tiago")


def source(name):
    return robots.test_urdf_path(name) if name in robots.test_urdf_names() else robots.urdf_path(name)


@lru_cache(maxsize=None)
def model(case):
    name, kw = CASES[case]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Robot.from_urdf(source(name), **kw)


@lru_cache(maxsize=None)
def torch_model(case, dtype=torch.float64):
    return TorchRobot(model(case), dtype=dtype, device="cpu")


@lru_cache(maxsize=None)
def tree(case):
    return read_tree(str(source(CASES[case][0])))


def configs(case, n, regime="uniform", seed=0):
    rng = np.random.default_rng(zlib.crc32(repr((case, regime, seed)).encode()))  # reproducible
    return sample_q(model(case), n, rng, regime, tree(case))


def max_err(a, b) -> float:
    a = a.detach().numpy() if torch.is_tensor(a) else np.asarray(a)
    return float(np.abs(a - np.asarray(b)).max()) if a.size else 0.0


def frames_of(case, k=4):
    names = model(case).frame_names
    return sorted({names[-1], names[len(names) // 2], names[1 if len(names) > 1 else 0]})[:k]


# --------------------------------------------------------------------------
# Forward kinematics
# --------------------------------------------------------------------------


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("case", CASES)
def test_fk_equals_products_of_4x4_matrices(case, regime):
    robot, tr = model(case), torch_model(case)
    Q = configs(case, 6, regime)
    T = tr.forward_kinematics(torch.as_tensor(Q)).numpy()
    _, kw = CASES[case]
    for n, q in enumerate(Q):
        ref = reference_fk(robot, tree(case), q, mimic=kw.get("mimic", True),
                           floating_base=kw.get("floating_base", False))
        expected = np.stack([ref[f] for f in robot.frame_names])
        assert max_err(T[n], expected) < 1e-12, (case, regime, n)


@pytest.mark.parametrize("shape", BATCH_SHAPES)
@pytest.mark.parametrize("case", CASES)
def test_reproduces_the_numpy_model(case, shape):
    """FK, finite screws, joint screws and every Jacobian reference, 1e-12."""
    robot, tr = model(case), torch_model(case)
    n = int(np.prod(shape)) if shape else 1
    Q = configs(case, n, "special").reshape(shape + (robot.nq,))
    q = torch.as_tensor(Q)
    F = len(robot.frame_names)

    T = tr.forward_kinematics(q)
    assert T.shape == shape + (F, 4, 4) and T.dtype == torch.float64
    assert max_err(T, robot.forward_kinematics(Q)) < 1e-12

    H, H_ref = tr.finite_screws(q).numpy(), robot.finite_screws(Q).homogeneous
    assert H.shape == shape + (F, 8)
    sign = np.where(np.sum(H * H_ref, axis=-1, keepdims=True) < 0, -1.0, 1.0)  # H and -H: one displacement
    assert max_err(H * sign, H_ref) < 1e-12

    S = tr.joint_screws(q)
    assert S.shape == shape + (robot.nv, 6)
    assert max_err(S, robot.joint_screws(Q)) < 1e-12

    for frame in frames_of(case):
        for ref in REFERENCES:
            J = tr.jacobian(q, frame, ref)
            assert J.shape == shape + (6, robot.nv)
            assert max_err(J, robot.jacobian(Q, frame, ref)) < 1e-12, (frame, ref)


@pytest.mark.parametrize("case", ["panda", "tree_all_types", "a1_floating"])
def test_finite_screws_are_normalised_and_give_the_pose(case):
    """``w^2 + |a|^2/4 = 1``, ``w c + a.b/4 = 0`` and docs/conventions.md's H -> T
    (written out here) times the home pose is the FK."""
    robot, tr = model(case), torch_model(case)
    Q = configs(case, 8, "special")
    H = tr.finite_screws(Q).numpy()
    w, a, c, b = H[..., 0], H[..., 1:4], H[..., 4], H[..., 5:8]
    assert np.abs(w**2 + (a * a).sum(-1) / 4 - 1).max() < 1e-13
    assert np.abs(w * c + (a * b).sum(-1) / 4).max() < 1e-13
    A = np.zeros(a.shape[:-1] + (3, 3))
    A[..., 0, 1], A[..., 0, 2], A[..., 1, 2] = -a[..., 2], a[..., 1], -a[..., 0]
    A = A - np.swapaxes(A, -1, -2)
    n2 = (w**2 + (a * a).sum(-1) / 4)[..., None, None]
    R = np.eye(3) + (w[..., None, None] * A + 0.5 * A @ A) / n2
    p = (w[..., None] * b - c[..., None] * a + 0.5 * np.cross(a, b)) / n2[..., 0]
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, p, 1.0
    assert max_err(T @ robot.model.M[robot.model.frame_node], reference_fk_batch(case, Q)) < 1e-12


def reference_fk_batch(case, Q):
    robot, (_, kw) = model(case), CASES[case]
    return np.stack([np.stack([reference_fk(robot, tree(case), q, mimic=kw.get("mimic", True),
                                            floating_base=kw.get("floating_base", False))[f]
                               for f in robot.frame_names]) for q in Q])


def test_fk_last_row_is_exact():
    T = torch_model("tiago").forward_kinematics(configs("tiago", 16, "special"))
    assert torch.equal(T[..., 3, :], torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=T.dtype).expand(T.shape[:-2] + (4,)))


# --------------------------------------------------------------------------
# Jacobians
# --------------------------------------------------------------------------


@pytest.mark.parametrize("regime", ["uniform", "special"])
@pytest.mark.parametrize("case", CASES)
def test_jacobian_equals_finite_differences(case, regime):
    robot, tr = model(case), torch_model(case)
    for q in configs(case, 2, regime):
        fd = fd_jacobians(robot, q)
        for frame in frames_of(case):
            f = robot.frame_index(frame)
            for ref in REFERENCES:
                J = tr.jacobian(q, frame, ref).numpy()
                scale = max(1.0, np.abs(fd[ref][f]).max())
                assert np.abs(J - fd[ref][f]).max() <= FD_RTOL * scale, (frame, ref)


@pytest.mark.parametrize("case", ["panda", "tree_all_types_independent"])
def test_agrees_with_pinocchio(case):
    robot, tr = model(case), torch_model(case)
    _, kw = CASES[case]
    pin = PinReference(robot, str(source(CASES[case][0])), mimic=kw.get("mimic", True))
    Q = configs(case, 4, "special")
    assert max_err(tr.forward_kinematics(Q), pin.fk(Q)) < 1e-10
    frames = frames_of(case)
    ref = pin.jacobians(Q, frames)
    for k, frame in enumerate(frames):
        for r in REFERENCES:
            assert max_err(tr.jacobian(Q, frame, r), ref[r][:, k]) < 1e-10, (frame, r)


# --------------------------------------------------------------------------
# Autograd
# --------------------------------------------------------------------------


def _half_turns(robot, offset):
    """Every 1-DoF joint at pi - offset (and the second half at -(pi - offset))."""
    q = np.full(robot.nq, math.pi - offset)
    q[robot.nq // 2:] *= -1
    return q


@pytest.mark.parametrize("point", ["uniform", "half_turn", "near_half_turn"])
@pytest.mark.parametrize("case", ONE_DOF)
def test_autograd_of_positions_and_rotations_is_the_jacobian(case, point):
    """d p_f / dq = J_lwa[:3] and (dR_f / dq_k) R_f^T = [J_lwa[3:, k]], for every frame."""
    robot, tr = model(case), torch_model(case)
    q0 = {"uniform": configs(case, 1)[0], "half_turn": _half_turns(robot, 0.0),
          "near_half_turn": _half_turns(robot, 1e-9)}[point]
    q = torch.as_tensor(q0)
    frames = frames_of(case, 3)
    idx = [robot.frame_index(f) for f in frames]
    dT = torch.autograd.functional.jacobian(lambda x: tr.forward_kinematics(x)[idx], q, vectorize=True)
    dT = dT.numpy()  # (n, 4, 4, nq)
    assert np.isfinite(dT).all()
    T = tr.forward_kinematics(q)[idx].numpy()
    for k, frame in enumerate(frames):
        J = tr.jacobian(q, frame, "local_world_aligned").numpy()
        assert np.abs(dT[k, :3, 3, :] - J[:3]).max() < 1e-12, frame
        W = np.einsum("ijv,kj->ikv", dT[k, :3, :3, :], T[k, :3, :3])  # dR R^T per column
        w = 0.5 * np.stack([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
        assert np.abs(w - J[3:]).max() < 1e-12, frame
        assert np.abs(W + np.swapaxes(W, 0, 1)).max() < 1e-12  # skew: a rotation rate


@pytest.mark.parametrize("case", ["tree_all_types", "a1_floating"])
def test_autograd_through_floating_and_planar_joints_matches_finite_differences(case):
    """Every q entry, quaternions included, at half-turn quaternions (qw = 0)
    and half-turn planar angles: autograd of FK and of the normalised finite
    screws is finite and equals central differences."""
    robot, tr = model(case), torch_model(case)
    q0 = configs(case, 1, "uniform")[0]
    for j in robot.joints:
        if j.type == "floating":
            q0[j.q_index + 3: j.q_index + 7] = [0.6, 0.0, -0.8, 0.0]  # a half-turn
        elif j.type == "planar":
            q0[j.q_index + 2] = math.pi
    q = torch.as_tensor(q0)
    for fn in (tr.forward_kinematics, tr.finite_screws):
        grad = torch.autograd.functional.jacobian(fn, q, vectorize=True).numpy()
        assert np.isfinite(grad).all()
        e = 1e-6
        for k in range(robot.nq):
            dq = np.zeros(robot.nq)
            dq[k] = e
            fd = (fn(torch.as_tensor(q0 + dq)).numpy() - fn(torch.as_tensor(q0 - dq)).numpy()) / (2 * e)
            if fn is tr.finite_screws:  # the sign of H may flip between the two sides; it does not here
                assert np.all(np.sum(fn(torch.as_tensor(q0 + dq)).numpy() * fn(q).numpy(), -1) > 0)
            assert np.abs(grad[..., k] - fd).max() < 1e-7, (fn.__name__, k)


def test_backward_through_a_loss_at_half_turns():
    robot, tr = model("tiago"), torch_model("tiago")
    q = torch.as_tensor(np.stack([_half_turns(robot, 0.0), _half_turns(robot, 1e-12)])).requires_grad_()
    loss = tr.forward_kinematics(q)[..., :3, 3].square().sum() + tr.finite_screws(q).sum()
    loss = loss + tr.jacobian(q, robot.frame_names[-1], "local").square().sum()
    loss.backward()
    assert torch.isfinite(q.grad).all() and q.grad.abs().sum() > 0


# --------------------------------------------------------------------------
# float32, devices, construction
# --------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["panda", "tiago", "a1_floating"])
def test_float32_error_is_within_the_documented_bound(case):
    """float32 vs float64 on the same (float32-rounded) q: positions <= 1e-5 m
    (validation/float32_error.py measures every robot), Jacobians <= 1e-5."""
    robot = model(case)
    t32, t64 = torch_model(case, torch.float32), torch_model(case)
    q32 = torch.as_tensor(configs(case, 64, "special"), dtype=torch.float32)
    T32 = t32.forward_kinematics(q32)
    assert T32.dtype == torch.float32
    T64 = t64.forward_kinematics(q32.double())
    assert (T32.double() - T64)[..., :3, 3].norm(dim=-1).max() < 1e-5
    frame = robot.frame_names[-1]
    J32 = t32.jacobian(q32, frame, "local_world_aligned")
    assert J32.dtype == torch.float32
    assert max_err(J32.double(), t64.jacobian(q32.double(), frame, "local_world_aligned")) < 1e-5


def test_dtype_device_and_construction():
    robot = model("panda")
    tr = TorchRobot(robot)
    assert tr.dtype == torch.float64
    assert tr.device.type == ("cuda" if torch.cuda.is_available() else "cpu")
    t32 = robot.to_torch(dtype=torch.float32, device="cpu")
    assert isinstance(t32, TorchRobot) and t32.dtype == torch.float32 and t32.device.type == "cpu"
    assert t32.to(dtype=torch.float64).dtype == torch.float64
    assert tr.joint_names == robot.joint_names and tr.frame_names == robot.frame_names
    # q of another dtype (and a list) is cast; float32 q into a float64 robot keeps gradients.
    q32 = torch.zeros(robot.nq, dtype=torch.float32, requires_grad=True)
    T = TorchRobot(robot, device="cpu").forward_kinematics(q32)
    assert T.dtype == torch.float64 and T.requires_grad
    assert max_err(torch_model("panda").forward_kinematics([0.0] * robot.nq), robot.forward_kinematics(np.zeros(robot.nq))) < 1e-15


def test_bad_input_raises_our_errors():
    robot, tr = model("panda"), torch_model("panda")
    q = np.zeros(robot.nq)
    with pytest.raises(InvalidInputError, match="q: expected shape"):
        tr.forward_kinematics(np.zeros(robot.nq + 1))
    with pytest.raises(InvalidInputError, match="q: expected shape"):
        tr.jacobian(np.float64(0.0), robot.frame_names[-1])
    for bad in (math.nan, math.inf):
        q_bad = q.copy()
        q_bad[3] = bad
        with pytest.raises(InvalidInputError, match="non-finite"):
            tr.forward_kinematics(q_bad)
        with pytest.raises(InvalidInputError, match="non-finite"):
            tr.jacobian(torch.as_tensor(q_bad), robot.frame_names[-1])
    with pytest.raises(FrameNotFoundError, match="panda_hnd"):
        tr.jacobian(q, "panda_hnd")
    with pytest.raises(InvalidInputError, match="reference"):
        tr.jacobian(q, robot.frame_names[-1], "body")
    with pytest.raises(InvalidInputError, match="cannot convert"):
        tr.forward_kinematics([["a"] * robot.nq])
    with pytest.raises(InvalidInputError, match="dtype"):
        TorchRobot(robot, dtype=torch.float16)
    with pytest.raises(InvalidInputError, match="robot"):
        TorchRobot("panda")
    floating, tfl = model("a1_floating"), torch_model("a1_floating")
    q = np.zeros(floating.nq)  # a zero quaternion
    with pytest.raises(InvalidInputError, match="quaternion"):
        tfl.forward_kinematics(q)


# --------------------------------------------------------------------------
# What a reader hands over beyond URDF: hidden nodes, ball joints, ref, axis points
# --------------------------------------------------------------------------

# The model layer's hand-written tree and its 4x4-product reference (tests/test_model.py).
from toy_model import random_q as _random_q, reference_poses as _reference_poses, tree as _tree  # noqa: E402

from robot_utils import integrate, twists_from_derivative  # noqa: E402


@lru_cache(maxsize=None)
def toy(mimic):
    t = _tree()
    r = Robot.from_tree(t, mimic=mimic)
    return r, t, TorchRobot(r, device="cpu")


@pytest.mark.parametrize("regime", ["uniform", "near_identity", "half_turn"])
@pytest.mark.parametrize("mimic", [True, False], ids=["mimic", "independent"])
def test_model_kinds_fk_against_4x4_products(mimic, regime):
    """Hidden nodes (frames only in the output), a ball joint about a point,
    a floating joint, an axis through a point, ref: every frame, and a subset."""
    robot, tree, tr = toy(mimic)
    Q = _random_q(robot, np.random.default_rng(21), regime, (4,))
    T = tr.forward_kinematics(torch.as_tensor(Q)).numpy()
    assert T.shape == (4, len(robot.frame_names), 4, 4)
    sub = ["e", "tip", "d"]
    Ts = tr.forward_kinematics(torch.as_tensor(Q), sub).numpy()
    for k in range(4):
        ref = _reference_poses(robot, tree, Q[k], mimic)
        assert max_err(T[k], np.stack([ref[f] for f in robot.frame_names])) < 1e-12, (regime, k)
        assert max_err(Ts[k], np.stack([ref[f] for f in sub])) < 1e-12, (regime, k)


@pytest.mark.parametrize("reference", REFERENCES)
@pytest.mark.parametrize("mimic", [True, False], ids=["mimic", "independent"])
def test_model_kinds_jacobian_against_central_differences(mimic, reference):
    robot, tree, tr = toy(mimic)
    e = 1e-6
    for q in _random_q(robot, np.random.default_rng(22), "half_turn", (2,)):
        ref_T = _reference_poses(robot, tree, q, mimic)
        for frame in ("b", "tip", "d", "e"):
            J, T = tr.jacobian_and_pose(torch.as_tensor(q), frame, reference)
            assert max_err(T, ref_T[frame]) < 1e-12
            fd = np.zeros((6, robot.nv))
            for k in range(robot.nv):
                dv = e * np.eye(robot.nv)[k]
                Tp = _reference_poses(robot, tree, integrate(robot, q, dv), mimic)[frame]
                Tm = _reference_poses(robot, tree, integrate(robot, q, -dv), mimic)[frame]
                fd[:, k] = twists_from_derivative((Tp - Tm) / (2 * e), ref_T[frame])[reference]
            assert np.abs(J.numpy() - fd).max() <= FD_RTOL * max(1.0, np.abs(fd).max()), (frame, reference)


def test_model_kinds_zero_quaternion_refused():
    robot, _, tr = toy(True)
    q = robot.neutral.copy()
    jb = next(j for j in robot.joints if j.name == "jb")
    q[jb.q_slice] = 0.0
    with pytest.raises(InvalidInputError, match="'jb'.*quaternion"):
        tr.forward_kinematics(q)


def test_without_numba_the_plain_path_runs_and_numba_is_never_imported():
    """numba absent (blocked in a fresh interpreter): TorchRobot takes the plain
    torch path on the CPU, FK + backward and the Jacobian agree with 4x4
    products / the Jacobian's linear rows, and numba is not imported."""
    import subprocess
    import sys

    code = f"""
import sys
sys.modules["numba"] = None  # import numba -> ImportError
import numpy as np, torch
from finite_screw import Robot
from finite_screw.torch_backend import TorchRobot
robot = Robot.from_urdf({str(source("panda"))!r})
tr = TorchRobot(robot, device="cpu")
assert tr._fast_grad is None
q = torch.linspace(-1, 1, robot.nq, dtype=torch.float64).requires_grad_(True)
T = tr.forward_kinematics(q, ["panda_hand"])[0]
(g,) = torch.autograd.grad(T[0, 3], q)
J = tr.jacobian(q.detach(), "panda_hand", "local_world_aligned")
print(float((g - J[0]).abs().max()))
print(float(np.abs(T.detach().numpy() - robot.forward_kinematics(q.detach().numpy(), ["panda_hand"])[0]).max()))
print("numba" in sys.modules and sys.modules["numba"] is not None)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    grad_err, fk_err, imported = out.stdout.split()
    assert float(grad_err) < 1e-12 and float(fk_err) < 1e-12 and imported == "False"
