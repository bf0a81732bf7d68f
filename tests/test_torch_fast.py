"""The CPU fast path of TorchRobot: compiled FK / Jacobian, exact backward.

References: the plain torch path (``fast=False``, itself tested against
4x4 matrix products and Pinocchio in test_torch_backend.py) for equality,
and central differences of the loss over ``robot_utils.reference_fk``
(origin @ Rodrigues down the tree, no finite_screw code) for the gradient.
"""

from __future__ import annotations

import warnings
import zlib
from functools import lru_cache

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("numba")

from finite_screw import Robot, robots  # noqa: E402
from finite_screw.torch_backend import TorchRobot  # noqa: E402

from robot_utils import FD_RTOL, FD_STEP, read_tree, reference_fk, sample_q  # noqa: E402

#: Arms with a mimic finger (panda), a big tree with mimic grippers (pr2),
#: and a mobile manipulator whose base is fixed here (tiago).
CASES = ("panda", "pr2", "tiago")
BATCH_SHAPES = ((), (1,), (3, 1, 2))
REGIMES = ("uniform", "special", "near_identity")  # special: quarter/half-turns


@lru_cache(maxsize=None)
def model(case):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Robot.from_urdf(robots.urdf_path(case), mimic=True)


@lru_cache(maxsize=None)
def tree(case):
    return read_tree(str(robots.urdf_path(case)))


@lru_cache(maxsize=None)
def pair(case, dtype=torch.float64):
    """(fast, plain) TorchRobots on the CPU."""
    return (TorchRobot(model(case), dtype=dtype, device="cpu"),
            TorchRobot(model(case), dtype=dtype, device="cpu", fast=False))


def configs(case, shape, regime, seed=0):
    n = int(np.prod(shape)) if shape else 1
    rng = np.random.default_rng(zlib.crc32(repr((case, regime, seed)).encode()))
    return sample_q(model(case), n, rng, regime, tree(case)).reshape(shape + (model(case).nq,))


def grad_fn_names(t) -> set:
    """Class names of every node of ``t``'s autograd graph."""
    seen, stack = set(), [t.grad_fn]
    while stack:
        node = stack.pop()
        if node is None or type(node).__name__ in seen:
            continue
        seen.add(type(node).__name__)
        stack += [n for n, _ in node.next_functions]
    return seen


def loss_weights(case, shape, seed=1):
    F = len(model(case).frame_names)
    return torch.as_tensor(np.random.default_rng(seed).normal(size=shape + (F, 4, 4)))


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("shape", BATCH_SHAPES)
@pytest.mark.parametrize("case", CASES)
def test_fast_equals_plain_fk_and_jacobian(case, shape, regime):
    fast, plain = pair(case)
    assert fast._fast_grad is not None and plain._fast_grad is None
    q = torch.as_tensor(configs(case, shape, regime))
    T_fast, T_plain = fast.forward_kinematics(q), plain.forward_kinematics(q)
    assert T_fast.shape == T_plain.shape == shape + (len(model(case).frame_names), 4, 4)
    assert float((T_fast - T_plain).abs().max()) < 1e-12
    ee = robots.info(case).end_effector
    for reference in ("world", "local", "local_world_aligned"):
        J_fast, J_plain = fast.jacobian(q, ee, reference), plain.jacobian(q, ee, reference)
        assert J_fast.shape == J_plain.shape == shape + (6, model(case).nv)
        assert float((J_fast - J_plain).abs().max()) < 1e-12, reference


@pytest.mark.parametrize("regime", ("uniform", "special"))
@pytest.mark.parametrize("case", CASES)
def test_gradient_matches_plain_path_and_finite_differences(case, regime):
    """dL/dq of L = sum_f <W_f, T_f>: fast == plain (1e-10), and == central
    differences of L over 4x4 matrix products."""
    fast, plain = pair(case)
    shape = (3, 1, 2)
    Q = configs(case, shape, regime, seed=2)
    W = loss_weights(case, shape)
    grads = []
    for tr in (fast, plain):
        q = torch.tensor(Q, requires_grad=True)
        T = tr.forward_kinematics(q)
        grads.append(torch.autograd.grad((W * T).sum(), q)[0])
        assert ("_FastFKBackward" in grad_fn_names(T)) == (tr is fast)
    assert float((grads[0] - grads[1]).abs().max()) < 1e-10

    robot, names = model(case), model(case).frame_names
    Qf, Wf = Q.reshape(-1, robot.nq), W.numpy().reshape((-1,) + W.shape[-3:])

    def loss(n, q):
        ref = reference_fk(robot, tree(case), q, mimic=True)
        return float((Wf[n] * np.stack([ref[f] for f in names])).sum())

    g = grads[0].numpy().reshape(-1, robot.nq)
    for n in range(2):  # two configurations keep the reference's Python loop short
        fd = np.array([(loss(n, Qf[n] + FD_STEP * e) - loss(n, Qf[n] - FD_STEP * e)) / (2 * FD_STEP)
                       for e in np.eye(robot.nq)])
        assert np.abs(g[n] - fd).max() <= FD_RTOL * max(1.0, np.abs(fd).max()), n


def test_backward_of_a_frame_subset_and_a_broadcast_gradient():
    """The compiled backward equals the plain path's for a frame subset in a
    shuffled order and a strided (broadcast) gradient."""
    fast, plain = pair("pr2")
    Q = configs("pr2", (300,), "uniform", seed=7)
    names = model("pr2").frame_names
    frames = [names[-1], names[5], names[len(names) // 2]]
    W = torch.as_tensor(np.random.default_rng(8).normal(size=(len(frames), 4, 4)))
    grads = []
    for tr in (fast, plain):
        q = torch.tensor(Q, requires_grad=True)
        T = tr.forward_kinematics(q, frames)
        grads.append(torch.autograd.grad((W * T).sum() + T.sum(), q)[0])
    assert float((grads[0] - grads[1]).abs().max()) < 1e-10


@pytest.mark.parametrize("case", ("panda", "pr2"))
def test_float32_fast_path_within_1e5_m(case):
    fast32 = pair(case, torch.float32)[0]
    assert fast32._fast_grad is not None
    Q = configs(case, (8,), "special")
    q32 = torch.tensor(Q, dtype=torch.float32, requires_grad=True)
    T32 = fast32.forward_kinematics(q32)
    assert T32.dtype == torch.float32 and "_FastFKBackward" in grad_fn_names(T32)
    # The reference: the float32 inputs evaluated in float64 on the plain path.
    T64 = pair(case)[1].forward_kinematics(q32.detach().double())
    assert float((T32.detach().double() - T64).abs().max()) < 1e-5
    (g32,) = torch.autograd.grad(T32[..., :3, 3].sum(), q32)
    q64 = q32.detach().double().requires_grad_(True)
    (g64,) = torch.autograd.grad(pair(case)[1].forward_kinematics(q64)[..., :3, 3].sum(), q64)
    assert g32.dtype == torch.float32
    assert float((g32.double() - g64).abs().max()) < 1e-5 * max(1.0, float(g64.abs().max()))


def test_jacobian_with_grad_takes_the_plain_path():
    """A Jacobian of a q that needs a gradient is differentiable (second
    derivatives of FK): its q-gradient matches central differences of the
    fast (compiled) Jacobian."""
    fast, _ = pair("panda")
    Q = configs("panda", (2,), "uniform", seed=3)
    W = torch.as_tensor(np.random.default_rng(4).normal(size=(2, 6, model("panda").nv)))
    q = torch.tensor(Q, requires_grad=True)
    J = fast.jacobian(q, "panda_hand", "local_world_aligned")
    assert J.requires_grad
    (g,) = torch.autograd.grad((W * J).sum(), q)
    fd = np.stack([((W * fast.jacobian(torch.as_tensor(Q + 1e-6 * e), "panda_hand", "local_world_aligned")).sum()
                    - (W * fast.jacobian(torch.as_tensor(Q - 1e-6 * e), "panda_hand", "local_world_aligned")).sum())
                   .item() / 2e-6 for e in np.eye(Q.size).reshape(Q.size, *Q.shape)]).reshape(Q.shape)
    assert np.abs(g.numpy() - fd).max() <= FD_RTOL * max(1.0, np.abs(fd).max())


def test_plain_path_for_floating_base_and_double_backward():
    """A floating base is not on the fast path; both paths give second derivatives
    (the fast one through its create_graph backward), equal to each other."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a1 = Robot.from_urdf(robots.urdf_path("a1"), floating_base=True)
    tr = TorchRobot(a1, device="cpu")
    assert tr._fast_grad is None
    q = torch.zeros(a1.nq, dtype=torch.float64)
    q[6] = 1.0
    q.requires_grad_(True)
    assert "_FastFKBackward" not in grad_fn_names(tr.forward_kinematics(q))

    plain = pair("panda")[1]
    q = torch.tensor(configs("panda", (), "uniform"), requires_grad=True)
    (g,) = torch.autograd.grad(plain.forward_kinematics(q)[..., :3, 3].sum(), q, create_graph=True)
    (h,) = torch.autograd.grad(g.sum(), q)  # would raise on the once-differentiable fast path
    assert torch.isfinite(h).all()
    fast = pair("panda")[0]
    Tf = fast.forward_kinematics(q)
    assert "_FastFKBackward" in grad_fn_names(Tf)
    (gf,) = torch.autograd.grad(Tf[..., :3, 3].sum(), q, create_graph=True)
    (hf,) = torch.autograd.grad(gf.sum(), q)  # the fast path is twice-differentiable too
    assert float((gf - g).detach().abs().max()) < 1e-12 and float((hf - h).abs().max()) < 1e-12


def test_drop_in_takes_the_fast_path():
    """The pytorch-kinematics drop-in: FK (all frames, and a serial chain's
    end) through the fast backward, its gradient == central differences of
    the compiled FK."""
    from finite_screw.compat import pytorch_kinematics as dk

    data = robots.urdf_path("panda").read_bytes()
    chain = dk.build_chain_from_urdf(data).to(dtype=torch.float64)
    serial = dk.build_serial_chain_from_urdf(data, "panda_hand").to(dtype=torch.float64)
    rng = np.random.default_rng(5)
    for c in (chain, serial):
        n = len(c.get_joint_parameter_names())
        Q = rng.uniform(-1, 1, (3, n))
        W = torch.as_tensor(rng.normal(size=(3, 4, 4)))
        q = torch.tensor(Q, requires_grad=True)
        out = c.forward_kinematics(q)
        T = out["panda_hand"].get_matrix() if isinstance(out, dict) else out.get_matrix()
        assert "_FastFKBackward" in grad_fn_names(T)
        (g,) = torch.autograd.grad((W * T).sum(), q)

        def loss(Qx):
            o = c.forward_kinematics(torch.as_tensor(Qx))
            return float((W * (o["panda_hand"] if isinstance(o, dict) else o).get_matrix()).sum())

        fd = np.stack([(loss(Q + FD_STEP * e) - loss(Q - FD_STEP * e)) / (2 * FD_STEP)
                       for e in np.eye(Q.size).reshape(Q.size, *Q.shape)]).reshape(Q.shape)
        assert np.abs(g.numpy() - fd).max() <= FD_RTOL * max(1.0, np.abs(fd).max())


def test_vectorized_jacobian_of_fast_fk_matches_plain_path():
    """``autograd.functional.jacobian(vectorize=True)`` batches the backward's
    gradient, which numpy cannot take: the backward's torch-op form runs
    instead, and equals the plain path's (pr2: mimic multipliers of -1)."""
    fast, plain = pair("pr2")
    q = torch.as_tensor(configs("pr2", (), "special", seed=6))
    idx = [3, len(model("pr2").frame_names) - 1]
    dT = [torch.autograd.functional.jacobian(lambda x, tr=tr: tr.forward_kinematics(x)[idx], q, vectorize=True)
          for tr in (fast, plain)]
    assert float((dT[0] - dT[1]).abs().max()) < 1e-10


def test_frame_poses_gradients_as_they_come():
    """``frame_poses`` on the fast path (one output per frame): a frame
    without a gradient, one broadcast over the batch (a ``.sum()``) and
    dense ones. dL/dq == central differences of L over 4x4 matrix products,
    == the plain path's; and with create_graph the second derivative == the
    plain path's."""
    fast, plain = pair("pr2")
    robot, names = model("pr2"), model("pr2").frame_names
    Q = configs("pr2", (4,), "uniform", seed=9)
    frames = [names[-1], names[-3], names[len(names) // 2], names[3]]  # names[3]: no gradient
    W = torch.as_tensor(np.random.default_rng(10).normal(size=(4, 4, 4)))

    def loss(poses):
        return (W * poses[0]).sum() + poses[1].sum() + (poses[2][..., :3, 3] ** 2).sum()

    grads = []
    for tr in (fast, plain):
        q = torch.tensor(Q, requires_grad=True)
        poses = tr.frame_poses(q, frames)
        assert len(poses) == len(frames) and all(T.shape == (4, 4, 4) for T in poses)
        assert ("_FastFKBackward" in grad_fn_names(poses[0])) == (tr is fast)
        grads.append(torch.autograd.grad(loss(poses), q)[0])
    assert float((grads[0] - grads[1]).abs().max()) < 1e-10

    def numeric(n, qn):  # configuration n's term of the loss, over reference_fk
        ref = reference_fk(robot, tree("pr2"), qn, mimic=True)
        return float((W[n].numpy() * ref[frames[0]]).sum() + ref[frames[1]].sum() + (ref[frames[2]][:3, 3] ** 2).sum())

    for n in range(2):
        fd = np.array([(numeric(n, Q[n] + FD_STEP * e) - numeric(n, Q[n] - FD_STEP * e)) / (2 * FD_STEP)
                       for e in np.eye(robot.nq)])
        assert np.abs(grads[0][n].numpy() - fd).max() <= FD_RTOL * max(1.0, np.abs(fd).max()), n

    hessians = []
    for tr in (fast, plain):
        q = torch.tensor(Q, requires_grad=True)
        (g,) = torch.autograd.grad(loss(tr.frame_poses(q, frames)), q, create_graph=True)
        hessians.append(torch.autograd.grad((g ** 2).sum(), q)[0])
    assert float((hessians[0] - hessians[1]).abs().max()) < 1e-9 * max(1.0, float(hessians[1].abs().max()))


def test_frame_poses_under_a_vectorized_jacobian():
    """A batched gradient (``autograd.functional.jacobian(vectorize=True)``)
    through ``frame_poses``' per-frame outputs takes the backward's torch-op
    form, equal to the plain path's."""
    fast, plain = pair("pr2")
    q = torch.as_tensor(configs("pr2", (2,), "special", seed=11))
    idx = [3, len(model("pr2").frame_names) - 1, 7]
    dT = [torch.autograd.functional.jacobian(lambda x, tr=tr: tr.frame_poses(x, idx)[0] + tr.frame_poses(x, idx)[2],
                                             q, vectorize=True) for tr in (fast, plain)]
    assert float((dT[0] - dT[1]).abs().max()) < 1e-10


@pytest.mark.parametrize("grad", [False, True], ids=["no_grad", "grad"])
@pytest.mark.parametrize("shape", ((5,), (3, 1, 2), (40,)))
@pytest.mark.parametrize("case", ("panda", "pr2"))
def test_frame_poses_are_contiguous_frame_by_frame(case, shape, grad):
    """Each frame's poses are one contiguous ``(..., 4, 4)`` tensor, as
    pytorch-kinematics' are (a per-frame reduction reads them at full
    speed), on the fast path (frame-major compiled FK) and the plain path,
    for every frame and a subset with a repeat; the values are the 4x4
    products of ``reference_fk``."""
    fast, plain = pair(case)
    robot, names = model(case), model(case).frame_names
    Q = configs(case, shape, "uniform", seed=12)
    refs = [reference_fk(robot, tree(case), q, mimic=True) for q in Q.reshape(-1, robot.nq)]
    for frames in (None, (names[-1], 0, names[-1])):
        want = names if frames is None else [names[f] if isinstance(f, int) else f for f in frames]
        for tr in (fast, plain):
            q = torch.tensor(Q, requires_grad=grad)
            poses = tr.frame_poses(q, frames)
            assert len(poses) == len(want)
            for T, name in zip(poses, want):
                assert T.shape == shape + (4, 4) and T.is_contiguous(), (tr.fast, name)
                ref = np.stack([r[name] for r in refs]).reshape(shape + (4, 4))
                assert np.abs(T.detach().numpy() - ref).max() <= 1e-12, (tr.fast, name)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")], ids=["nan", "inf"])
@pytest.mark.parametrize("call", ["forward_kinematics", "forward_kinematics grad", "frame_poses grad", "jacobian",
                                  "jacobian_and_pose"])
def test_fast_path_refuses_non_finite_q_where_it_is(call, bad):
    """On the fast path the compiled kernels scan ``q`` (no torch-side scan);
    their refusal still names the entry in ``q``'s own batch shape, also for
    a joint off the Jacobian frame's path (pr2: the last frame's path does
    not hold every joint)."""
    from finite_screw.errors import InvalidInputError

    fast = pair("pr2")[0]
    robot = model("pr2")
    Q = configs("pr2", (2, 3), "uniform", seed=3)
    frame = robot.frame_names[-1]
    on_path = set(np.flatnonzero(robot.jacobian(Q[0, 0], frame).any(axis=0)))
    off = next(j for j in range(robot.nq) if j not in on_path)
    Q[1, 2, off] = bad
    q = torch.tensor(Q, requires_grad=call.endswith("grad"))
    name = call.split()[0]
    args = (frame,) if name.startswith("jacobian") else ()
    with pytest.raises(InvalidInputError, match=rf"^q: 1 non-finite .*first at index \(1, 2, {off}\)"):
        getattr(fast, name)(q, *args)


def test_drop_in_names_th_in_a_refusal():
    import math

    import finite_screw.compat.pytorch_kinematics as fpk
    from finite_screw.errors import InvalidInputError

    chain = fpk.build_chain_from_urdf(robots.urdf_path("panda").read_bytes()).to(dtype=torch.float64)
    n = chain.n_joints
    th = torch.zeros(2, n, dtype=torch.float64, requires_grad=True)
    with torch.no_grad():
        th[1, 4] = math.nan
    with pytest.raises(InvalidInputError, match=r"^th: 1 non-finite .*first at index \(1, 4\)"):
        chain.forward_kinematics(th)
    serial = fpk.SerialChain(chain, chain.get_frame_names()[-1], dtype=torch.float64)
    with pytest.raises(InvalidInputError, match=r"^th: 1 non-finite .*first at index \(0, 0\)"):
        serial.jacobian([math.inf] + [0.0] * (serial.n_joints - 1))


@pytest.mark.parametrize("spelling", ["names", "indices", "numpy indices", "all, as a tuple", "all, as a list"])
def test_frames_in_any_spelling(spelling):
    """``frames=`` as names, ints, a numpy array or every frame (the tuple of
    all indices is the fast path's shortcut) picks those frames; the reference
    is the numpy evaluator's FK of every frame."""
    fast = pair("pr2")[0]
    robot = model("pr2")
    Q = configs("pr2", (4,), "uniform", seed=5)
    F = len(robot.frame_names)
    idx = {"names": [7, 2, 7], "indices": [7, 2, 7], "numpy indices": [7, 2, 7],
           "all, as a tuple": list(range(F)), "all, as a list": list(range(F))}[spelling]
    frames = {"names": [robot.frame_names[i] for i in idx], "indices": idx, "numpy indices": np.array(idx),
              "all, as a tuple": tuple(idx), "all, as a list": idx}[spelling]
    ref = robot.forward_kinematics(Q, backend="numpy")[:, idx]
    for grad in (False, True):
        q = torch.tensor(Q, requires_grad=grad)
        T = fast.forward_kinematics(q, frames)
        poses = fast.frame_poses(q, frames)
        assert float(np.abs(T.detach().numpy() - ref).max()) < 1e-13
        assert float(np.abs(np.stack([p.detach().numpy() for p in poses], 1) - ref).max()) < 1e-13
