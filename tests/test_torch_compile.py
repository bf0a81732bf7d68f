"""TorchRobot under tracing: ``torch.compile(fullgraph=True)``, ``torch.func.vmap``
/ ``jacrev``, and higher-order autograd on the default (fast) CPU path.

References: the numpy evaluator (``Robot(..., backend="numpy")``, itself
tested against 4x4 products and central differences) for values, and central
differences of the Jacobian for the derivatives of the Jacobian and for the
Hessians. Input checks: a bad shape is refused under tracing too, a NaN /
inf is refused outside tracing (under tracing it cannot be read: documented).
"""

from __future__ import annotations

import math
import warnings
from functools import lru_cache

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from finite_screw import Robot, robots  # noqa: E402
from finite_screw.errors import InvalidInputError  # noqa: E402
from finite_screw.torch_backend import TorchRobot  # noqa: E402

from robot_utils import FD_RTOL, FD_STEP, sample_q  # noqa: E402

REFERENCES = ("world", "local", "local_world_aligned")
#: A serial arm with a mimic finger (the CPU fast path), and the hand-written
#: tree with every 1-DoF and multi-DoF kind (the plain path).
CASES = {"panda": ("panda", {}), "tree_all_types": ("tree_all_types", {})}


@lru_cache(maxsize=None)
def model(case):
    name, kw = CASES[case]
    path = robots.test_urdf_path(name) if name in robots.test_urdf_names() else robots.urdf_path(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Robot.from_urdf(path, **kw)


def fresh(case, **kw):
    """A new TorchRobot: no per-frame plan cached yet, as a first traced call finds it."""
    return TorchRobot(model(case), device="cpu", **kw)


def configs(case, n, seed=0):
    return sample_q(model(case), n, np.random.default_rng(seed), "special")


def end_frames(case):
    names = model(case).frame_names
    return [names[-1], names[len(names) // 2]]


# --------------------------------------------------------------------------
# torch.compile
# --------------------------------------------------------------------------


@pytest.mark.parametrize("backend", ["aot_eager", "inductor"])
@pytest.mark.parametrize("case", CASES)
def test_compile_fullgraph_fk_and_jacobians(case, backend):
    robot, tr = model(case), fresh(case)
    frames = end_frames(case)
    torch._dynamo.reset()

    def fn(q):
        out = [tr.forward_kinematics(q), tr.forward_kinematics(q, frames)]
        out += [tr.jacobian(q, frames[0], r) for r in REFERENCES]
        out += list(tr.jacobian_and_pose(q, frames[1], "local"))
        return out

    compiled = torch.compile(fn, fullgraph=True, backend=backend)
    Q = configs(case, 5)
    got = compiled(torch.as_tensor(Q))
    expected = [robot.forward_kinematics(Q, backend="numpy"), robot.forward_kinematics(Q, frames, backend="numpy")]
    expected += [robot.jacobian(Q, frames[0], r, backend="numpy") for r in REFERENCES]
    expected += list(robot.jacobian_and_pose(Q, frames[1], "local", backend="numpy"))
    assert len(got) == len(expected)
    for k, (a, b) in enumerate(zip(got, expected)):
        assert a.shape == b.shape, k
        assert np.abs(a.detach().numpy() - b).max() < 1e-12, k


def test_compiled_gradient_and_bad_shape():
    """Backward through a compiled FK equals the Jacobian's linear rows; a
    wrong shape is refused (fullgraph: the trace stops on our error; without
    fullgraph the InvalidInputError itself comes out)."""
    robot, tr = model("panda"), fresh("panda")
    torch._dynamo.reset()
    pos = torch.compile(lambda q: tr.forward_kinematics(q, ["panda_hand"])[..., 0, :3, 3], fullgraph=True,
                        backend="aot_eager")
    Q = configs("panda", 3, seed=1)
    for k in range(3):
        q = torch.tensor(Q[k], requires_grad=True)
        (g,) = torch.autograd.grad(pos(q)[1], q)
        J = robot.jacobian(Q[k], "panda_hand", "local_world_aligned", backend="numpy")
        assert np.abs(g.numpy() - J[1]).max() < 1e-12
    bad = torch.zeros(2, robot.nq + 1, dtype=torch.float64)
    with pytest.raises(Exception, match="expected shape"):
        pos(bad)
    loose = torch.compile(lambda q: tr.forward_kinematics(q), backend="aot_eager")
    with pytest.raises(InvalidInputError, match="q: expected shape"):
        loose(bad)


# --------------------------------------------------------------------------
# torch.func
# --------------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES)
def test_vmap_jacrev_of_fk_is_the_jacobian(case):
    """vmap(jacrev(position)) = the LOCAL_WORLD_ALIGNED Jacobian's linear rows
    on q = v robots; for multi-DoF ones (q != v) jacrev is d p / d q, checked
    against central differences in q of the numpy FK."""
    robot, tr = model(case), fresh(case)
    frame = end_frames(case)[0]
    f = robot.frame_index(frame)
    Q = configs(case, 3, seed=2)
    dp = torch.func.vmap(torch.func.jacrev(lambda x: tr.forward_kinematics(x)[f, :3, 3]))(torch.as_tensor(Q))
    assert dp.shape == (3, 3, robot.nq)
    for k in range(3):
        fd = np.stack([(robot.forward_kinematics(Q[k] + FD_STEP * e, [frame], backend="numpy")[0, :3, 3]
                        - robot.forward_kinematics(Q[k] - FD_STEP * e, [frame], backend="numpy")[0, :3, 3])
                       / (2 * FD_STEP) for e in np.eye(robot.nq)], -1)
        assert np.abs(dp[k].numpy() - fd).max() <= FD_RTOL * max(1.0, np.abs(fd).max())
        if robot.nq == robot.nv:
            J = robot.jacobian(Q[k], frame, "local_world_aligned", backend="numpy")
            assert np.abs(dp[k].numpy() - J[:3]).max() < 1e-12


@pytest.mark.parametrize("reference", REFERENCES)
def test_jacrev_of_the_jacobian_matches_central_differences(reference):
    """d J / d q by vmap(jacrev(jacobian)) on the fast-path robot (tracing
    takes the plain path) against central differences of the numpy Jacobian."""
    robot, tr = model("panda"), fresh("panda")
    Q = configs("panda", 2, seed=3)
    dJ = torch.func.vmap(torch.func.jacrev(lambda x: tr.jacobian(x, "panda_hand", reference)))(torch.as_tensor(Q))
    assert dJ.shape == (2, 6, robot.nv, robot.nq)
    for k in range(2):
        fd = np.stack([(robot.jacobian(Q[k] + FD_STEP * e, "panda_hand", reference, backend="numpy")
                        - robot.jacobian(Q[k] - FD_STEP * e, "panda_hand", reference, backend="numpy"))
                       / (2 * FD_STEP) for e in np.eye(robot.nq)], -1)
        assert np.abs(dJ[k].numpy() - fd).max() <= FD_RTOL * max(1.0, np.abs(fd).max())


def test_nan_refused_outside_tracing_only():
    robot, tr = model("panda"), fresh("panda")
    q = np.zeros(robot.nq)
    q[2] = math.nan
    with pytest.raises(InvalidInputError, match="non-finite"):
        tr.forward_kinematics(q)
    with pytest.raises(InvalidInputError, match="non-finite"):
        tr.jacobian(q, "panda_hand")
    # Under vmap the values cannot be read: NaN in, NaN out (documented).
    out = torch.func.vmap(lambda x: tr.forward_kinematics(x))(torch.as_tensor(q)[None])
    assert torch.isnan(out).any()
    with pytest.raises(InvalidInputError, match="expected shape"):
        torch.func.vmap(lambda x: tr.forward_kinematics(x))(torch.zeros(2, robot.nq + 1, dtype=torch.float64))


# --------------------------------------------------------------------------
# Second order on the default CPU path
# --------------------------------------------------------------------------


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "plain"])
def test_hessian_of_a_pose_loss_matches_central_differences(fast):
    """The default (fast) path is twice-differentiable: the Hessian of a loss
    over every pose equals central differences of its gradient, where the
    gradient is the Jacobian's contraction ``sum_f <W_f, hat(J_world_f) T_f>``
    from the numpy Jacobian (no autograd)."""
    robot = model("panda")
    tr = fresh("panda", fast=fast)
    assert (tr._fast_grad is not None) == fast
    rng = np.random.default_rng(4)
    W = rng.normal(size=(len(robot.frame_names), 4, 4))
    q0 = configs("panda", 1, seed=5)[0]

    def grad_ref(qn):
        T = robot.forward_kinematics(qn, backend="numpy")
        g = np.zeros(robot.nq)
        for f in range(len(robot.frame_names)):
            J = robot.jacobian(qn, f, "world", backend="numpy")  # (v; w)
            for k in range(robot.nv):
                v, w = J[:3, k], J[3:, k]
                X = np.zeros((4, 4))
                X[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
                X[:3, 3] = v
                g[k] += np.sum(W[f] * (X @ T[f]))
        return g

    q = torch.tensor(q0, requires_grad=True)
    loss = (torch.as_tensor(W) * tr.forward_kinematics(q)).sum()
    (g,) = torch.autograd.grad(loss, q, create_graph=True)
    assert np.abs(g.detach().numpy() - grad_ref(q0)).max() < 1e-12
    H = torch.stack([torch.autograd.grad(g[k], q, retain_graph=True)[0] for k in range(robot.nq)])
    fd = np.stack([(grad_ref(q0 + FD_STEP * e) - grad_ref(q0 - FD_STEP * e)) / (2 * FD_STEP)
                   for e in np.eye(robot.nq)], -1)
    assert np.abs(H.numpy() - fd).max() <= FD_RTOL * max(1.0, np.abs(fd).max())
    assert np.abs(H.numpy() - H.numpy().T).max() < 1e-12
