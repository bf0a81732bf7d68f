"""finite_screw.ik on trees (issue #23): several frames, positions only, held
joints, floating/ball/planar joints through their charts, closures as hard
rows, the torch solver and the drop-in's PseudoInverseIK on a tree chain.

References: the joint charts against Pinocchio's ``integrate`` and, through
the Jacobian, against finite differences of FK; every claimed solution
re-checked with an independent FK (products of 4x4 matrices read from the
URDF, tests/robot_utils.reference_fk; MuJoCo's own kinematics for MJCF) and
the joint limits; success from one start against Pinocchio's damped
least-squares loop from the same starts (validation/adapters/pinocchio_peer).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from finite_screw import Robot, robots
from finite_screw.configuration import integrate
from finite_screw.errors import InvalidInputError
from finite_screw.ik import solve_ik

from robot_utils import read_tree, reference_fk

TALOS_FRAMES = ("left_sole_link", "right_sole_link", "gripper_left_base_link", "gripper_right_base_link")
TIPS = ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")
TREE_OPTIONS = dict(lm_damping=0.0, damping=1e-4)  # constant damping: what several stacked frames need


def load(name, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return robots.load(name, **kw)


def random_q(robot, n, rng, base=True):
    """1-DoF joints uniform within their limits; a floating base at a random
    position in [-1, 1]^3 and a uniformly random orientation (or neutral)."""
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    lo, hi = np.where(np.isfinite(lo), lo, -math.pi), np.where(np.isfinite(hi), hi, math.pi)
    q = lo + (hi - lo) * rng.random((n, robot.nq))
    for j in robot.joints:
        if j.type == "floating":
            u = rng.normal(size=(n, 4))
            pose = np.concatenate([rng.uniform(-1, 1, (n, 3)), u / np.linalg.norm(u, axis=1, keepdims=True)], 1)
            q[:, j.q_slice] = pose if base else robot.neutral[j.q_slice]
        elif j.type == "ball":
            u = rng.normal(size=(n, 4))
            q[:, j.q_slice] = u / np.linalg.norm(u, axis=1, keepdims=True)
    return q


def verified(robot, frames, targets, result, floating_base=False, pos_tol=1e-3, rot_tol=1e-2):
    """Per target: the best restart converged, and an independent FK (4x4
    products from the URDF) puts every frame within tolerance, inside the limits."""
    tree = read_tree(robot.source)
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    ok = np.zeros(len(targets), bool)
    for n in np.flatnonzero(result.converged_any):
        q = result.q_best[n]
        T = reference_fk(robot, tree, q, mimic=True, floating_base=floating_base)
        good = ((q >= lo - 1e-12) & (q <= hi + 1e-12)).all()
        for k, f in enumerate(frames):
            if targets.shape[-1] == 3:
                good &= np.linalg.norm(T[f][:3, 3] - targets[n, k]) < pos_tol
            else:
                good &= np.linalg.norm(T[f][:3, 3] - targets[n, k, :3, 3]) < pos_tol
                c = (np.trace(targets[n, k, :3, :3] @ T[f][:3, :3].T) - 1) / 2
                good &= math.acos(min(1.0, max(-1.0, c))) < rot_tol
        ok[n] = good
    return ok


# ---------------------------------------------------------------------- the charts


def test_floating_chart_is_pinocchios_integrate():
    pin = pytest.importorskip("pinocchio")
    from finite_screw.validation.adapters.pinocchio_peer import PinocchioAdapter

    robot = load("talos_reduced", floating_base=True)
    peer = PinocchioAdapter(robots.urdf_path("talos_reduced"), mimic=True, joint_names=robot.joint_names,
                            floating_base=True)
    rng = np.random.default_rng(0)
    q = random_q(robot, 20, rng)
    for scale in (1e-9, 1e-3, 1.0, 3.0):
        dv = scale * rng.normal(size=(20, robot.nv))
        ours = integrate(robot, q, dv)
        dv_pin = np.zeros((20, peer.model.nv))
        dv_pin[:, peer._v_index] = dv
        theirs = peer.canonical_q(np.stack([pin.integrate(peer.model, qp, v)
                                            for qp, v in zip(peer.pin_q(q), dv_pin)]))
        # q and -q are the same rotation: Pinocchio may return either sign.
        sign = np.sign(np.einsum("ni,ni->n", ours[:, 3:7], theirs[:, 3:7]))[:, None]
        theirs[:, 3:7] *= sign
        assert np.abs(ours - theirs).max() < 1e-12, scale


BALL_MJCF = """<mujoco><worldbody>
<body name="base" pos="0 0 0.2"><joint name="yaw" axis="0 0 1" range="-170 170"/><geom size="0.02"/>
  <body name="upper" pos="0 0 0.1"><joint name="shoulder" type="ball"/><geom size="0.02"/>
    <body name="lower" pos="0 0 0.4"><joint name="elbow" axis="0 1 0" range="-150 150"/><geom size="0.02"/>
      <body name="hand" pos="0 0 0.3"><joint name="wrist" type="ball"/><geom size="0.02"/>
        <body name="tip" pos="0.1 0 0.05"><geom size="0.02"/></body></body></body></body></body>
</worldbody></mujoco>"""

PLANAR_URDF = """<robot name="planar_base">
<link name="world"/><link name="base"/><link name="arm"/><link name="tip"/>
<joint name="plane" type="planar"><parent link="world"/><child link="base"/>
  <origin xyz="0.1 0.2 0.3" rpy="0.3 0.2 0.1"/><axis xyz="0 0 1"/></joint>
<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0.2 0 0"/>
  <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="fix" type="fixed"><parent link="arm"/><child link="tip"/><origin xyz="0.3 0 0.1"/></joint>
</robot>"""


def chart_robots():
    return {"talos floating": (load("talos_reduced", floating_base=True), "gripper_left_base_link"),
            "mjcf ball": (Robot.from_mjcf(BALL_MJCF), "tip"),
            "urdf planar": (Robot.from_urdf(PLANAR_URDF), "tip")}


@pytest.mark.parametrize("which", ["talos floating", "mjcf ball", "urdf planar"])
def test_jacobian_columns_are_the_charts_derivative(which):
    """``d/dt FK(q (+) t e_k)`` at 0 (central differences) is the Jacobian's
    column ``k`` (local_world_aligned): the step the IK takes in ``v`` moves
    the frame as the Jacobian says."""
    robot, frame = chart_robots()[which]
    q = random_q(robot, 4, np.random.default_rng(1))
    J = robot.jacobian(q, frame, "local_world_aligned")
    R0 = robot.forward_kinematics(q, [frame])[:, 0, :3, :3]
    h = 1e-6
    for k in range(robot.nv):
        dv = np.zeros(robot.nv)
        dv[k] = h
        Tp = robot.forward_kinematics(integrate(robot, q, dv), [frame])[:, 0]
        Tm = robot.forward_kinematics(integrate(robot, q, -dv), [frame])[:, 0]
        W = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h) @ np.swapaxes(R0, 1, 2)
        w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], -1)
        col = np.concatenate([(Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h), w], 1)
        assert np.abs(col - J[:, :, k]).max() < 1e-8, k


# ---------------------------------------------------------------------- the done-when figures (small counts)


def test_talos_floating_base_four_poses():
    robot = load("talos_reduced", floating_base=True)
    rng = np.random.default_rng(2)
    T = robot.forward_kinematics(random_q(robot, 12, rng), list(TALOS_FRAMES))
    starts = random_q(robot, 8, rng, base=False)
    r = solve_ik(robot, TALOS_FRAMES, T, q_init=starts, max_iterations=300, **TREE_OPTIONS)
    assert r.q.shape == (12, 8, robot.nq) and r.frame_err_pos.shape == (12, 8, 4)
    ok = verified(robot, TALOS_FRAMES, T, r, floating_base=True)
    assert ok.mean() >= 0.9
    quat = r.q_best[:, 3:7]
    assert np.abs(np.linalg.norm(quat, axis=1) - 1).max() < 1e-12


def test_allegro_fingertip_positions_and_pinocchio_loop():
    pytest.importorskip("pinocchio")
    from finite_screw.validation.adapters.pinocchio_peer import PinocchioAdapter

    robot = load("allegro_right")
    rng = np.random.default_rng(3)
    P = robot.forward_kinematics(random_q(robot, 40, rng), list(TIPS))[:, :, :3, 3]
    starts = random_q(robot, 40 * 8, rng).reshape(40, 8, robot.nq)
    r = solve_ik(robot, TIPS, P, q_init=starts, max_iterations=300)
    assert r.err_rot.max() == 0 and r.converged_rot.all()
    assert verified(robot, TIPS, P, r).mean() >= 0.95
    peer = PinocchioAdapter(robots.urdf_path("allegro_right"), mimic=True, joint_names=robot.joint_names)
    conv, q_pin, _ = peer.dls_ik(TIPS, P, starts[:, :1], max_iterations=300)
    for limits_first in (False, True):
        one = solve_ik(robot, TIPS, P, q_init=starts[:, :1], max_iterations=300, limits_first=limits_first)
        assert verified(robot, TIPS, P, one).mean() >= conv[:, 0].mean() >= 0.75


def test_panda_with_a_held_joint():
    robot = load("panda")
    rng = np.random.default_rng(4)
    q_goal = random_q(robot, 20, rng)
    q_goal[:, 0] = 0.3  # reachable with panda_joint1 held at 0.3
    T = robot.forward_kinematics(q_goal, ["panda_hand"])[:, 0]
    starts = random_q(robot, 8, rng)
    starts[:, 0] = 0.3
    r = solve_ik(robot, "panda_hand", T, q_init=starts, fixed=["panda_joint1"], stop_at_first=False)
    assert (r.q[..., 0] == 0.3).all()  # bitwise, every restart, converged or not
    assert verified(robot, ["panda_hand"], T[:, None], r).mean() >= 0.9
    # Sampled starts hold it at neutral; a start outside the limits is held as given, not clamped.
    s = solve_ik(robot, "panda_hand", T[:3], fixed="panda_joint1", restarts=3, seed=1, max_iterations=5)
    assert (s.q[..., 0] == robot.neutral[0]).all()
    far = starts.copy()
    far[:, 0] = 9.0
    assert (solve_ik(robot, "panda_hand", T[:2], q_init=far, fixed=["panda_joint1"], max_iterations=3).q[..., 0]
            == 9.0).all()


def test_single_frame_positions_and_per_frame_weights():
    robot = load("panda")
    rng = np.random.default_rng(5)
    P = robot.forward_kinematics(random_q(robot, 10, rng), ["panda_hand"])[:, 0, :3, 3]
    r = solve_ik(robot, "panda_hand", P, restarts=4, seed=0)
    assert r.converged.shape == (10, 4) and verified(robot, ["panda_hand"], P[:, None], r).all()
    # A zero orientation weight on one of two frames: its rotation is free, its position is not.
    frames = ["panda_hand", "panda_link4"]
    T = robot.forward_kinematics(random_q(robot, 6, rng), frames)
    w = solve_ik(robot, frames, T, restarts=8, seed=1, orientation_weight=[1.0, 0.0], rot_tolerance=10.0,
                 **TREE_OPTIONS)
    assert verified(robot, frames, T, w, rot_tol=10.0).mean() >= 0.8


def test_mjcf_ball_joints_solve():
    mujoco = pytest.importorskip("mujoco")
    robot = Robot.from_mjcf(BALL_MJCF)
    rng = np.random.default_rng(6)
    T = robot.forward_kinematics(random_q(robot, 10, rng), ["tip"])[:, 0]
    r = solve_ik(robot, "tip", T, q_init=random_q(robot, 6, rng), **TREE_OPTIONS)
    assert r.converged_any.all()
    m = mujoco.MjModel.from_xml_string(BALL_MJCF)
    d = mujoco.MjData(m)
    for n, q in enumerate(r.q_best):  # MuJoCo's own kinematics, quaternions w first
        for j in robot.joints:
            adr = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name)]
            d.qpos[adr:adr + j.nq] = q[j.q_slice] if j.nq == 1 else np.roll(q[j.q_slice], 1)
        mujoco.mj_kinematics(m, d)
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tip")
        assert np.linalg.norm(d.xpos[b] - T[n, :3, 3]) < 1e-3
        c = (np.trace(T[n, :3, :3] @ d.xmat[b].reshape(3, 3).T) - 1) / 2
        assert math.acos(min(1.0, c)) < 1e-2


def test_closure_rows_stay_closed():
    """A pinch (thumb tip on the index tip) as 3 hard rows written here, the
    middle fingertip as the target: every returned q keeps the pinch closed
    to 1e-10 (independent FK), converged or not."""
    robot = load("allegro_right")
    a, b = "link_3.0_tip", "link_15.0_tip"

    def pinch(q):
        Ja, Ta = robot.jacobian_and_pose(q, a, "local_world_aligned")
        Jb, Tb = robot.jacobian_and_pose(q, b, "local_world_aligned")
        return Ta[:, :3, 3] - Tb[:, :3, 3], Ja[:, :3] - Jb[:, :3]

    rng = np.random.default_rng(7)
    P = robot.forward_kinematics(random_q(robot, 8, rng), ["link_7.0_tip"])[:, 0, :3, 3]
    r = solve_ik(robot, "link_7.0_tip", P, restarts=4, seed=0, closures=pinch, stop_at_first=False)
    tree = read_tree(robot.source)
    gaps = [np.linalg.norm(reference_fk(robot, tree, q, mimic=True)[a][:3, 3]
                           - reference_fk(robot, tree, q, mimic=True)[b][:3, 3])
            for q in r.q.reshape(-1, robot.nq)]
    closed = np.array(gaps).reshape(8, 4) <= 1e-10
    assert closed[r.converged].all() and closed.mean() >= 0.9
    assert (r.closure_residual[r.converged] <= 1e-10).all()
    assert verified(robot, ["link_7.0_tip"], P[:, None], r).mean() >= 0.75
    # The same loop as a closure record, evaluated by finite_screw.closures.
    from finite_screw.io.equality import Closure

    rec = solve_ik(robot, "link_7.0_tip", P[:4], restarts=3, seed=0, closures=[Closure("pinch", "point", a, b)])
    for q in rec.q[rec.converged]:
        T = reference_fk(robot, tree, q, mimic=True)
        assert np.linalg.norm(T[a][:3, 3] - T[b][:3, 3]) <= 1e-10
    assert rec.converged_any.mean() >= 0.75


def test_bad_input_names_the_argument():
    robot = load("panda")
    T = robot.forward_kinematics(np.zeros((1, robot.nq)), ["panda_hand", "panda_link4"])
    with pytest.raises(InvalidInputError, match="frame: 'panda_hand' given twice"):
        solve_ik(robot, ["panda_hand", "panda_hand"], T)
    with pytest.raises(InvalidInputError, match="fixed: unknown joint 'panda_joint9'"):
        solve_ik(robot, ["panda_hand", "panda_link4"], T, fixed=["panda_joint9"])
    with pytest.raises(InvalidInputError, match=r"target: expected shape \(N, 3, 4, 4\)"):
        solve_ik(robot, ["panda_hand", "panda_link4", "panda_link2"], T)
    with pytest.raises(InvalidInputError, match=r"target: expected shape \(N, 2, 3\)"):
        solve_ik(robot, ["panda_hand", "panda_link4"], np.zeros((5, 3, 3)))
    nan = T.copy()
    nan[0, 1, 0, 3] = math.nan
    with pytest.raises(InvalidInputError, match="target: non-finite"):
        solve_ik(robot, ["panda_hand", "panda_link4"], nan)
    with pytest.raises(InvalidInputError, match="target: non-finite"):
        solve_ik(robot, ["panda_hand", "panda_link4"], np.full((1, 2, 3), math.nan))
    with pytest.raises(InvalidInputError, match="orientation_weight"):
        solve_ik(robot, ["panda_hand", "panda_link4"], T, orientation_weight=[1.0, 2.0, 3.0])
    with pytest.raises(InvalidInputError, match="frame: expected"):
        solve_ik(robot, [], T)


def test_torch_solver_matches_numpy_on_a_tree():
    torch = pytest.importorskip("torch")
    from finite_screw.ik import solve_ik_torch

    robot = load("talos_reduced", floating_base=True)
    rng = np.random.default_rng(8)
    T = robot.forward_kinematics(random_q(robot, 3, rng), list(TALOS_FRAMES))
    starts = random_q(robot, 2, rng, base=False)
    # 12 steps: before a restart far from converging amplifies the rounding.
    kw = dict(q_init=starts, max_iterations=12, fixed=["torso_1_joint"], **TREE_OPTIONS)
    a = solve_ik(robot, TALOS_FRAMES, T, **kw)
    tr = robot.to_torch(dtype=torch.float64, device="cpu")
    b = solve_ik_torch(tr, TALOS_FRAMES, torch.as_tensor(T), **kw)
    assert np.array_equal(a.converged, b.converged.numpy()) and np.array_equal(a.iterations, b.iterations.numpy())
    # Where a restart converged, the same q; a restart still far off after 12 near-Gauss-Newton steps
    # amplifies the two rotation-vector formulas' rounding, so every restart is compared after one step.
    assert np.abs(a.q - b.q.numpy())[a.converged].max(initial=0.0) < 1e-8
    kw["max_iterations"] = 1
    a1 = solve_ik(robot, TALOS_FRAMES, T, **kw)
    b1 = solve_ik_torch(tr, TALOS_FRAMES, torch.as_tensor(T), **kw)
    assert np.abs(a1.q - b1.q.numpy()).max() < 1e-10
    # Positions only, with the active set at the bounds (limits_first), on a hand.
    hand = load("allegro_right")
    P = hand.forward_kinematics(random_q(hand, 4, rng), list(TIPS))[:, :, :3, 3]
    hkw = dict(q_init=random_q(hand, 3, rng), max_iterations=30, limits_first=True)
    ha = solve_ik(hand, TIPS, P, **hkw)
    hb = solve_ik_torch(hand.to_torch(dtype=torch.float64, device="cpu"), TIPS, torch.as_tensor(P), **hkw)
    assert np.array_equal(ha.converged, hb.converged.numpy())
    assert np.array_equal(ha.iterations, hb.iterations.numpy())
    assert np.abs(ha.q - hb.q.numpy())[ha.converged].max(initial=0.0) < 1e-8
    k = robot.joints[1].q_index  # torso_1_joint, held
    assert (b.q[..., k].numpy() == starts[:, k]).all() and (a.q[..., k] == starts[:, k]).all()


def test_drop_in_pseudo_inverse_ik_on_a_tree_chain():
    torch = pytest.importorskip("torch")
    import finite_screw.compat.pytorch_kinematics as fpk

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = fpk.build_chain_from_urdf(open(robots.urdf_path("allegro_right"), "rb").read()).to(
            dtype=torch.float64)
    rng = np.random.default_rng(9)
    limits = torch.tensor(chain.get_joint_limits(), dtype=torch.float64).T
    th = torch.as_tensor(rng.uniform(0.1, 0.5, (6, chain.n_joints)))
    poses = chain.forward_kinematics(th)
    goal = torch.stack([poses[f].get_matrix()[:, :3, 3] for f in TIPS], 1)  # (6, 4, 3)
    ik = fpk.PseudoInverseIK(chain, frames=list(TIPS), num_retries=8, joint_limits=limits, max_iterations=300,
                             early_stopping_any_converged=True)
    sol = ik.solve(goal)
    assert sol.solutions.shape == (6, 8, chain.n_joints) and sol.converged_any.float().mean() >= 0.8
    idx = torch.nonzero(sol.converged)
    got = chain.forward_kinematics(sol.solutions[idx[:, 0], idx[:, 1]])
    for k, f in enumerate(TIPS):
        assert float((got[f].get_matrix()[:, :3, 3] - goal[idx[:, 0], k]).norm(dim=1).max()) < 1e-3
    with pytest.raises(InvalidInputError, match="frames"):
        fpk.PseudoInverseIK(chain, num_retries=2, joint_limits=limits)


def test_a_mechanism_files_loops_stay_closed_by_default():
    """The Delta of robots/mechanisms, its six connects read from the file:
    solve_ik keeps them closed (no ``closures=`` argument) while the platform
    reaches positions of assembled configurations. Closure is checked from the
    anchors' poses (4x4 products of the numpy FK and the records' offsets)."""
    from pathlib import Path

    robot = Robot.from_file(Path(__file__).resolve().parents[1] / "robots" / "mechanisms" / "delta.xml")
    assert len(robot.closures) == 6
    rng = np.random.default_rng(3)
    q = np.tile(robot.neutral, (4, 1))
    for name in robot.actuated:
        q[:, robot.joints[robot.joint_names.index(name)].q_slice] += rng.uniform(-0.2, 0.2, (4, 1))
    assembled = robot.assemble(q)
    assert assembled.converged.all()
    P = robot.forward_kinematics(assembled.q, ["platform"])[:, 0, :3, 3]
    r = solve_ik(robot, "platform", P, restarts=1, seed=0, q_init=robot.neutral[None], max_iterations=30)
    assert r.converged_any.all()
    for qk in r.q.reshape(-1, robot.nq):
        for c in robot.closures:
            T = robot.forward_kinematics(qk, [c.frame_a, c.frame_b], backend="numpy")
            gap = (T[0] @ c.offset_a)[:3, 3] - (T[1] @ c.offset_b)[:3, 3]
            assert np.linalg.norm(gap) <= 1e-10, (c.name, gap)


def test_screw_joints_solve():
    """A screw joint is a 1-DoF kind of the table: IK steps it like a revolute
    joint (its column carries the pitch). Positions of random configurations
    of robots/sdf's lead-screw arm are reached, as re-checked by the numpy FK."""
    from pathlib import Path

    robot = Robot.from_file(Path(__file__).resolve().parents[1] / "robots" / "sdf" / "lead_screws_1_10.sdf")
    assert "screw" in robot.joint_types
    frame = robot.frame_names[-1]
    q = np.random.default_rng(0).uniform(-1, 1, (6, robot.nq))
    P = robot.forward_kinematics(q, [frame], backend="numpy")[:, 0, :3, 3]
    r = solve_ik(robot, frame, P, restarts=4, seed=0)
    assert r.converged_any.all()
    best = r.q[np.arange(6), np.argmax(r.converged, axis=1)]
    reached = robot.forward_kinematics(best, [frame], backend="numpy")[:, 0, :3, 3]
    assert np.abs(reached - P).max() <= 1e-3
