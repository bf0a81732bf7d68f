"""finite_screw.ik (native batched IK, numpy and torch) and the drop-in's
PseudoInverseIK: solutions checked with an independent FK (products of 4x4
matrices read from the URDF, tests/robot_utils.reference_fk) and against the
joint limits; the step checked against pytorch-kinematics' own step kernel;
the numpy and torch solvers against each other; bad input and unreachable
targets; torch.compile(fullgraph=True) of FK, the Jacobian and one IK step."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from finite_screw import Robot, robots
from finite_screw.errors import InvalidInputError
from finite_screw.ik import IKResult, ik_step, pose_error, solve_ik

from robot_utils import read_tree, reference_fk

ARMS = (("panda", "panda_hand"), ("ur5", "tool0"), ("kinova", "j2s6s200_end_effector"))


def robot_of(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Robot.from_urdf(robots.urdf_path(name))


def bounded(robot):
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    return np.where(np.isfinite(lo), lo, -math.pi), np.where(np.isfinite(hi), hi, math.pi)


def reachable_targets(robot, frame, n, seed):
    lo, hi = bounded(robot)
    q = lo + (hi - lo) * np.random.default_rng(seed).random((n, robot.nq))
    tree = read_tree(robot.source)
    return np.stack([reference_fk(robot, tree, qk, mimic=True)[frame] for qk in q]), tree


def check_solutions(robot, tree, frame, result: IKResult, T, pos_tol, rot_tol):
    """Every claimed solution reaches its target (independent FK) inside the limits."""
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    for k in np.flatnonzero(result.converged_any):
        q = result.q_best[k]
        Tq = reference_fk(robot, tree, q, mimic=True)[frame]
        e = pose_error(Tq[None], T[k:k + 1, :3, 3], T[k:k + 1, :3, :3])[0]
        assert np.linalg.norm(e[:3]) < pos_tol and np.linalg.norm(e[3:]) < rot_tol, k
        assert (q >= lo).all() and (q <= hi).all(), k


@pytest.mark.parametrize("name,frame", ARMS)
def test_solves_reachable_targets(name, frame):
    robot = robot_of(name)
    if frame not in robot.frame_names:
        pytest.skip(f"{name} has no frame {frame}")
    T, tree = reachable_targets(robot, frame, 24, seed=1)
    r = solve_ik(robot, frame, T, restarts=8, max_iterations=100, seed=2)
    assert r.q.shape == (24, 8, robot.nq) and r.converged.shape == (24, 8) and r.iterations.shape == (24, 8)
    assert r.converged_any.mean() >= 0.9  # reachable targets, 8 restarts
    check_solutions(robot, tree, frame, r, T, 1e-3, 1e-2)
    # Tight tolerances are met too (damped Gauss-Newton converges quadratically near a solution).
    tight = solve_ik(robot, frame, T[:6], restarts=8, pos_tolerance=1e-9, rot_tolerance=1e-9, seed=3)
    check_solutions(robot, tree, frame, tight, T[:6], 1e-9, 1e-9)
    assert tight.converged_any.sum() >= 5


def test_stop_at_first_and_patience():
    robot = robot_of("ur5")
    T, _ = reachable_targets(robot, "tool0", 6, seed=4)
    first = solve_ik(robot, "tool0", T, restarts=6, seed=5)
    every = solve_ik(robot, "tool0", T, restarts=6, seed=5, stop_at_first=False)
    # Same starts, same steps: a restart that converged in `first` converged in `every`, same q.
    assert (every.converged | ~first.converged).all()
    both = first.converged
    assert np.array_equal(first.q[both], every.q[both]) and np.array_equal(first.iterations[both],
                                                                            every.iterations[both])
    assert every.converged.sum() >= first.converged.sum()
    stalled = solve_ik(robot, "tool0", T, restarts=6, seed=5, patience=1, stop_at_first=False)
    assert stalled.iterations.sum() <= every.iterations.sum()


def test_joint_limits_are_respected_at_every_step():
    """Targets from configurations inside narrowed limits, starts outside them:
    every returned q lies inside the limits (clamped each step)."""
    robot = robot_of("panda")
    T, tree = reachable_targets(robot, "panda_hand", 8, seed=6)
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    starts = np.random.default_rng(7).uniform(-6, 6, (5, robot.nq))  # mostly outside
    r = solve_ik(robot, "panda_hand", T, q_init=starts, max_iterations=60)
    assert ((r.q >= lo) & (r.q <= hi)).all()
    check_solutions(robot, tree, "panda_hand", r, T, 1e-3, 1e-2)
    free = solve_ik(robot, "panda_hand", T, q_init=starts, max_iterations=60, respect_limits=False)
    assert not ((free.q >= lo) & (free.q <= hi)).all()  # without the projection they wander out


def test_unreachable_target_returns_not_converged():
    robot = robot_of("ur5")
    T = np.eye(4)
    T[:3, 3] = [10.0, 0.0, 0.0]  # ~10 m away: out of reach
    r = solve_ik(robot, "tool0", T, restarts=4, max_iterations=30, seed=8)
    assert not r.converged_any.any() and r.converged.shape == (1, 4)
    assert np.isfinite(r.err_pos).all() and (r.err_pos > 8).all()
    assert (r.iterations == 30).all()
    Tq = robot.forward_kinematics(r.q[0], ["tool0"])[:, 0]
    assert np.allclose(np.linalg.norm(Tq[:, :3, 3] - T[:3, 3], axis=1), r.err_pos[0], atol=1e-12)


#: Rotation angles of each regime (the numpy error's two paths meet at 120 degrees).
ANGLES = {"uniform": lambda rng, n: rng.uniform(0, math.pi, n),
          "near_identity": lambda rng, n: 10 ** rng.uniform(-12, -3, n),
          "at_120_degrees": lambda rng, n: 2 * math.pi / 3 + rng.uniform(-1e-9, 1e-9, n),
          "near_half_turns": lambda rng, n: math.pi - 10 ** rng.uniform(-12, -2, n),
          "at_half_turns": lambda rng, n: np.full(n, math.pi)}


@pytest.mark.parametrize("regime", ANGLES)
def test_pose_error_rotation_is_scipys_rotvec(regime):
    """The rotation part of ``pose_error``, ``log(R_target R^T)``, against
    scipy's ``as_rotvec``; at a half-turn, where the axis' sign is free,
    against the rotation it stands for."""
    Rotation = pytest.importorskip("scipy.spatial.transform").Rotation
    rng = np.random.default_rng(3)
    n = 400
    u = rng.normal(size=(n, 3))
    R_err = Rotation.from_rotvec(u / np.linalg.norm(u, axis=1, keepdims=True) * ANGLES[regime](rng, n)[:, None])
    R = Rotation.random(n, random_state=4).as_matrix()
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = R
    R_target = R_err.as_matrix() @ R
    e = pose_error(T, np.zeros((n, 3)), R_target)[:, 3:]
    assert np.abs(np.linalg.norm(e, axis=1) - R_err.magnitude()).max() < 1e-12
    if regime == "at_half_turns":
        assert np.abs(Rotation.from_rotvec(e).as_matrix() - R_err.as_matrix()).max() < 1e-12
    else:
        assert np.abs(e - R_err.as_rotvec()).max() < 1e-12


def test_step_equals_pytorch_kinematics_kernel():
    """Our ik_step / pose_error against pytorch-kinematics' _ik_step_kernel on the same J, pose, target."""
    torch = pytest.importorskip("torch")
    pik = pytest.importorskip("pytorch_kinematics.ik")
    from pytorch_kinematics.transforms import rotation_conversions as prc

    robot = robot_of("panda")
    rng = np.random.default_rng(9)
    q = rng.uniform(-1, 1, (12, robot.nq))
    J, T = robot.jacobian_and_pose(q, "panda_hand", "local_world_aligned")
    T_t, _ = reachable_targets(robot, "panda_hand", 4, seed=10)
    target = np.repeat(T_t, 3, axis=0)  # 4 problems x 3 retries
    w = np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.5])
    e = pose_error(T, target[:, :3, 3], target[:, :3, :3])
    dq = ik_step(J, e, w, 1e-9, 0.1)
    t = lambda x: torch.as_tensor(x, dtype=torch.float64)  # noqa: E731
    dq_pk, dx_pk = pik._ik_step_kernel(t(T), t(T_t[:, :3, 3]), prc.matrix_to_quaternion(t(T_t[:, :3, :3])), t(J),
                                       1e-9 * torch.eye(6, dtype=torch.float64), 3, 0.1, t(w))
    assert np.abs(e - dx_pk[..., 0].numpy()).max() < 1e-12
    assert np.abs(dq - dq_pk[..., 0].numpy()).max() < 1e-9 * max(1.0, np.abs(dq).max())


def test_torch_solver_matches_numpy_solver():
    torch = pytest.importorskip("torch")
    from finite_screw.ik import solve_ik_torch

    robot = robot_of("ur5")
    T, _ = reachable_targets(robot, "tool0", 5, seed=11)
    starts = np.random.default_rng(12).uniform(-3, 3, (4, robot.nq))
    a = solve_ik(robot, "tool0", T, q_init=starts, max_iterations=40)
    b = solve_ik_torch(robot.to_torch(dtype=torch.float64, device="cpu"), "tool0", torch.as_tensor(T),
                       q_init=torch.as_tensor(starts), max_iterations=40)
    assert isinstance(b.q, torch.Tensor) and b.q.dtype == torch.float64
    assert np.array_equal(a.converged, b.converged.numpy())
    assert np.array_equal(a.iterations, b.iterations.numpy())
    assert np.abs(a.q - b.q.numpy()).max() < 1e-8
    assert torch.equal(b.converged_any, b.converged.any(1)) and b.q_best.shape == (5, robot.nq)


def test_bad_input_raises_typed_errors():
    robot = robot_of("ur5")
    good = robot.forward_kinematics(np.zeros(robot.nq), ["tool0"])[0]
    nan = good.copy()
    nan[0, 3] = math.nan
    with pytest.raises(InvalidInputError, match="target: non-finite"):
        solve_ik(robot, "tool0", nan)
    with pytest.raises(InvalidInputError, match="target: expected shape"):
        solve_ik(robot, "tool0", np.zeros((2, 3, 4)))
    with pytest.raises(InvalidInputError, match="target: the rotation block"):
        solve_ik(robot, "tool0", 2 * np.eye(4))
    with pytest.raises(InvalidInputError, match="q_init: expected shape"):
        solve_ik(robot, "tool0", np.stack([good, good]), q_init=np.zeros((3, 3, robot.nq)))
    with pytest.raises(InvalidInputError, match="q_init: expected shape"):
        solve_ik(robot, "tool0", good, q_init=np.zeros((3, robot.nq + 1)))
    with pytest.raises(InvalidInputError, match="q_init: non-finite"):
        solve_ik(robot, "tool0", good, q_init=np.full((2, robot.nq), math.nan))
    with pytest.raises(KeyError, match="tool9"):
        solve_ik(robot, "tool9", good)
    with pytest.raises(InvalidInputError, match="restarts"):
        solve_ik(robot, "tool0", good, restarts=0)
    with pytest.raises(InvalidInputError, match="pos_tolerance"):
        solve_ik(robot, "tool0", good, pos_tolerance=-1.0)
    with pytest.raises(InvalidInputError, match="robot"):
        solve_ik("ur5", "tool0", good)
    # A floating base was refused before issue #23; it now moves through its chart and solves.
    floating = Robot.from_urdf(robots.urdf_path("ur5"), floating_base=True)
    assert solve_ik(floating, "tool0", good, restarts=2, seed=0).converged_any.all()


# --------------------------------------------------------------------------
# The drop-in's PseudoInverseIK against pytorch-kinematics'
# --------------------------------------------------------------------------


def serial_chains(name, end):
    torch = pytest.importorskip("torch")
    pkk = pytest.importorskip("pytorch_kinematics")
    import finite_screw.compat.pytorch_kinematics as fpk
    from test_compat_pytorch_kinematics import quiet_pk, urdf_bytes

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours = fpk.build_serial_chain_from_urdf(urdf_bytes(name), end).to(dtype=torch.float64)
    with quiet_pk():
        theirs = pkk.build_serial_chain_from_urdf(urdf_bytes(name), end).to(dtype=torch.float64)
    return fpk, pkk, ours, theirs


@pytest.mark.parametrize("name,end", ARMS[:2])
def test_pseudo_inverse_ik_has_pytorch_kinematics_fields(name, end):
    torch = pytest.importorskip("torch")
    fpk, pkk, ours, theirs = serial_chains(name, end)
    th = torch.as_tensor(np.random.default_rng(13).uniform(-1, 1, (10, ours.n_joints)))
    targets = ours.forward_kinematics(th)
    limits = torch.tensor(ours.get_joint_limits(), dtype=torch.float64).T
    starts = torch.as_tensor(np.random.default_rng(14).uniform(-1, 1, (6, ours.n_joints)))
    kw = dict(retry_configs=starts, joint_limits=limits, max_iterations=60, early_stopping_any_converged=True)
    sol = fpk.PseudoInverseIK(ours, **kw).solve(targets)
    ref = pkk.PseudoInverseIK(theirs, **kw).solve(pkk.Transform3d(matrix=targets.get_matrix()))
    for field in ("solutions", "converged", "converged_pos", "converged_rot", "converged_any", "err_pos", "err_rot",
                  "converged_pos_any", "converged_rot_any"):
        a, b = getattr(sol, field), getattr(ref, field)
        assert a.shape == b.shape and a.dtype == b.dtype and a.device == b.device, field
    assert isinstance(sol.iterations, int) and 0 < sol.iterations <= 60
    assert sol.converged_any.float().mean() >= ref.converged_any.float().mean()
    # Each claimed solution reaches its target (pytorch-kinematics' own FK as the check).
    idx = torch.nonzero(sol.converged)
    q = sol.solutions[idx[:, 0], idx[:, 1]]
    T = theirs.forward_kinematics(q).get_matrix()
    T_goal = targets.get_matrix()[idx[:, 0]]
    assert float((T[:, :3, 3] - T_goal[:, :3, 3]).norm(dim=1).max()) < 1e-3
    assert bool(((q >= ours.low) & (q <= ours.high)).all())
    # Sampled retries (pytorch-kinematics' num_retries + joint_limits) work too.
    sampled = fpk.PseudoInverseIK(ours, num_retries=5, joint_limits=limits).solve(targets)
    assert sampled.solutions.shape == (10, 5, ours.n_joints)


def test_pseudo_inverse_ik_bad_input_and_unreachable():
    torch = pytest.importorskip("torch")
    fpk, pkk, ours, _ = serial_chains("ur5", "tool0")
    limits = torch.tensor(ours.get_joint_limits(), dtype=torch.float64).T
    ik = fpk.PseudoInverseIK(ours, retry_configs=torch.zeros(2, 3, ours.n_joints, dtype=torch.float64))
    goal = ours.forward_kinematics(torch.zeros(ours.n_joints)).get_matrix().repeat(3, 1, 1)
    with pytest.raises(InvalidInputError, match="target_poses: 3 targets do not match"):
        ik.solve(fpk.Transform3d(matrix=goal))
    bad = goal[:2].clone()
    bad[0, 0, 3] = math.nan
    with pytest.raises(InvalidInputError, match="target_poses: non-finite"):
        ik.solve(fpk.Transform3d(matrix=bad))
    with pytest.raises(InvalidInputError, match="target_poses: expected"):
        ik.solve(torch.zeros(2, 3, 4, dtype=torch.float64))
    with pytest.raises(InvalidInputError, match="target_poses: the rotation block"):
        ik.solve(fpk.Transform3d(matrix=2 * goal[:2]))
    with pytest.raises(InvalidInputError, match="line_search"):
        fpk.PseudoInverseIK(ours, num_retries=2, joint_limits=limits, line_search=fpk.BacktrackingLineSearch())
    with pytest.raises(InvalidInputError, match="serial_chain"):
        fpk.PseudoInverseIK(fpk.build_chain_from_urdf(b"<robot name='r'><link name='a'/></robot>"), num_retries=2)
    with pytest.raises(InvalidInputError, match="retry_configs"):
        fpk.PseudoInverseIK(ours, retry_configs=torch.zeros(2, ours.n_joints + 1))
    with pytest.raises(InvalidInputError, match="joint_limits"):
        fpk.PseudoInverseIK(ours, num_retries=2)
    far = goal[:1].clone()
    far[0, :3, 3] = torch.tensor([10.0, 0.0, 0.0])
    sol = fpk.PseudoInverseIK(ours, num_retries=3, joint_limits=limits, max_iterations=20).solve(
        fpk.Transform3d(matrix=far))
    assert not bool(sol.converged_any.any()) and bool(torch.isfinite(sol.err_pos).all())


# --------------------------------------------------------------------------
# torch.compile(fullgraph=True)
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ur5_serial():
    torch = pytest.importorskip("torch")
    fpk, _, ours, _ = serial_chains("ur5", "tool0")
    return torch, ours


def test_compile_forward_kinematics_tensor(ur5_serial):
    torch, chain = ur5_serial
    th = torch.as_tensor(np.random.default_rng(15).uniform(-3, 3, (5, chain.n_joints)))
    compiled = torch.compile(chain.forward_kinematics_tensor, fullgraph=True)
    assert float((compiled(th) - chain.forward_kinematics_tensor(th)).abs().max()) < 1e-14


def test_compile_jacobian(ur5_serial):
    torch, chain = ur5_serial
    th = torch.as_tensor(np.random.default_rng(16).uniform(-3, 3, (5, chain.n_joints)))
    compiled = torch.compile(chain.jacobian, fullgraph=True)
    assert float((compiled(th) - chain.jacobian(th)).abs().max()) < 1e-14


def test_compile_one_ik_step(ur5_serial):
    torch, chain = ur5_serial
    from finite_screw.ik import ik_step_torch

    def step(q, p_goal, R_goal, weight):
        J, T = chain.jacobian(q, ret_eef_pose=True)
        dq, e = ik_step_torch(J, T, p_goal, R_goal, weight, 1e-9, 0.1)
        return torch.clamp(q + dq, chain.low, chain.high), e

    rng = np.random.default_rng(17)
    q = torch.as_tensor(rng.uniform(-1, 1, (4, chain.n_joints)))
    goal = chain.forward_kinematics(torch.as_tensor(rng.uniform(-1, 1, (4, chain.n_joints)))).get_matrix()
    w = torch.ones(6, dtype=torch.float64)
    compiled = torch.compile(step, fullgraph=True)
    q1, e1 = compiled(q, goal[:, :3, 3], goal[:, :3, :3], w)
    q2, e2 = step(q, goal[:, :3, 3], goal[:, :3, :3], w)
    assert float((q1 - q2).abs().max()) < 1e-12 and float((e1 - e2).abs().max()) < 1e-12


def test_revolute_joints_wrap_instead_of_sticking_at_a_bound():
    """A step past a revolute joint's bound is shifted by 2 pi when that lands
    inside the range (the same pose), else clamped; the result is inside the
    limits and reaches the target (independent FK)."""
    robot = robot_of("ur5")  # ranges of 4 pi and 2 pi
    T, tree = reachable_targets(robot, "tool0", 20, seed=18)
    starts = np.random.default_rng(19).uniform(-6, 6, (8, robot.nq))
    r = solve_ik(robot, "tool0", T, q_init=starts, max_iterations=50)
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    assert ((r.q >= lo) & (r.q <= hi)).all()
    assert r.converged_any.all()
    check_solutions(robot, tree, "tool0", r, T, 1e-3, 1e-2)
    from finite_screw.ik import _project, _wrappable

    wrap = _wrappable(robot.model)
    q = np.array([[7.0, -7.0, 3.5, 0.0, 0.0, 0.0]])
    p = _project(q, lo, hi, wrap)
    assert np.allclose(p, [[7.0 - 2 * math.pi, -7.0 + 2 * math.pi, 3.5 - 2 * math.pi, 0, 0, 0]])
    assert np.allclose(robot.forward_kinematics(p), robot.forward_kinematics(q), atol=1e-12)
    panda = robot_of("panda")  # ranges under 2 pi; the mimic leader (a prismatic finger) never wraps
    assert not _wrappable(panda.model)[-1]
    q = np.array([[3.5, 0, 0, 1.0, 0, 1, 0, 0.05]])
    p = _project(q, panda.lower, panda.upper, _wrappable(panda.model))[0]
    assert p[0] == 3.5 - 2 * math.pi  # lands inside (-2.8973, 2.8973): shifted
    assert p[3] == panda.upper[3]  # 1 - 2 pi is below (-3.0718, -0.0698): clamped
    assert p[7] == panda.upper[7]
