"""The mechanisms of robots/mechanisms/ against their closed forms, and their mobility,
finite motion and loop-closed Jacobians (docs/mechanisms.md).

Each closed form is computed here from the parameters in the file's header
comment, independently of the assembly: Freudenstein's equation (four-bar),
Bennett's tan-relation, the intersection of three spheres (Delta), the
planar-leg constraint and inverse kinematics (3-PRS) and the leg lengths
(Stewart). Each walk follows its branch by continuation (warm starts).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw.closures import (assemble, closed_loop_jacobian, finite_motion, integrate, mobility)
from finite_screw.io.equality import read_mjcf_actuated, read_mjcf_closures
from finite_screw.validation.mechanism_closed_forms import PHI, angle_diff
from finite_screw.validation.mechanism_closed_forms import delta_fk as _delta_fk
from finite_screw.validation.mechanism_closed_forms import stewart_lengths as _stewart_lengths

MECH = Path(__file__).resolve().parents[1] / "robots" / "mechanisms"


def load(name):
    path = MECH / f"{name}.xml"
    robot = Robot.from_file(path)
    return robot, read_mjcf_closures(path, robot), read_mjcf_actuated(path, robot)


def col(robot, joint):
    return next(j for j in robot.joints if j.name == joint).q_index


def walk(robot, closures, hold, targets):
    """Assemble at each row of ``targets`` (held values, in ``hold`` order), warm
    starting each from the previous solution: continuation along the branch."""
    q = robot.neutral.copy()
    out = []
    for t in targets:
        for name, value in zip(hold, t):
            q[col(robot, name)] = value
        res = assemble(robot, closures, q, hold=hold)
        assert res.converged, res.error
        q = res.q
        out.append(q.copy())
    return np.array(out)


# ---------------------------------------------------------------------- closed forms


def test_fourbar_freudenstein():
    a, b, c, d = 1.0, 3.0, 2.5, 3.0
    robot, closures, hold = load("fourbar")
    th2 = robot.neutral[col(robot, "crank")] + np.linspace(0, 2 * np.pi, 73)  # a full crank turn
    Q = walk(robot, closures, hold, th2[:, None])
    th4 = Q[:, col(robot, "rocker")]
    K1, K2, K3 = d / a, d / c, (a * a - b * b + c * c + d * d) / (2 * a * c)
    # Freudenstein: K1 cos th4 - K2 cos th2 + K3 = cos(th2 - th4)
    np.testing.assert_allclose(K1 * np.cos(th4) - K2 * np.cos(th2) + K3, np.cos(th2 - th4), atol=1e-10)
    A, B, C = np.cos(th2) - K1, np.sin(th2), K3 - K2 * np.cos(th2)
    branch = np.arctan2(B, A) - np.arccos(C / np.hypot(A, B))  # the file's (open) branch
    assert angle_diff(th4, branch).max() < 1e-9


def test_bennett_tan_relation():
    al, be = np.pi / 6, np.pi / 3
    robot, closures, hold = load("bennett")
    th1 = robot.neutral[col(robot, "j1")] + np.linspace(0, 1.8, 37)
    Q = walk(robot, closures, hold, th1[:, None])
    t = [Q[:, col(robot, f"j{i}")] for i in range(1, 5)]
    K = np.sin((be + al) / 2) / np.sin((be - al) / 2)
    np.testing.assert_allclose(np.tan(t[0] / 2) * np.tan(t[1] / 2), K, rtol=1e-9)
    assert angle_diff(t[0] + t[2], 0).max() < 1e-9 and angle_diff(t[1] + t[3], 0).max() < 1e-9


def test_delta_three_spheres_and_pure_translation():
    robot, closures, hold = load("delta")
    rng = np.random.default_rng(0)
    th0 = robot.neutral[[col(robot, h) for h in hold]]
    path = th0 + np.cumsum(rng.uniform(-0.04, 0.04, size=(30, 3)), axis=0)
    Q = walk(robot, closures, hold, path)
    T = robot.forward_kinematics(Q, ["platform"])[:, 0]
    for k in range(len(Q)):
        np.testing.assert_allclose(T[k, :3, 3], _delta_fk(path[k]), atol=1e-9)
    np.testing.assert_allclose(T[:, :3, :3], np.broadcast_to(np.eye(3), T[:, :3, :3].shape), atol=1e-9)


def test_prs3_planar_legs_parasitic_motion_and_ik():
    Rb, L, rp = 0.3, 0.4, 0.15
    robot, closures, hold = load("prs3")
    rng = np.random.default_rng(1)
    h0 = robot.neutral[[col(robot, h) for h in hold]]
    path = h0 + np.cumsum(rng.uniform(-0.006, 0.006, size=(25, 3)), axis=0)
    Q = walk(robot, closures, hold, path)
    T = robot.forward_kinematics(Q, ["platform"])[:, 0]
    for k in range(len(Q)):
        R, p = T[k, :3, :3], T[k, :3, 3]
        # The legs' planes force R_12 = R_21 (ZYZ Euler angles with psi = -phi) ...
        assert abs(R[0, 1] - R[1, 0]) < 1e-9
        # ... and the parasitic translation p.t_i = -rp (R u_i).t_i.
        t = np.array([[-np.sin(f), np.cos(f), 0] for f in PHI])
        u = np.array([[np.cos(f), np.sin(f), 0] for f in PHI])
        rhs = -rp * np.einsum("ij,ij->i", (R @ u.T).T, t)
        np.testing.assert_allclose(t[:, :2] @ p[:2], rhs, atol=1e-9)
        # Inverse kinematics in closed form: carriage i sits L above... along its vertical line.
        P = p + rp * (R @ u.T).T
        h = P[:, 2] + np.sqrt(L ** 2 - (Rb - np.einsum("ij,ij->i", P, u)) ** 2)
        np.testing.assert_allclose(h, path[k], atol=1e-9)


def test_stewart_inverse_kinematics_and_assembly_round_trip():
    from finite_screw.screw import FiniteScrew

    robot, closures, hold = load("stewart")
    l0 = _stewart_lengths(np.array([0, 0, 0.6]), np.eye(3))
    rng = np.random.default_rng(2)
    pose_path = np.cumsum(rng.uniform(-0.01, 0.01, size=(20, 6)), axis=0)
    targets, lengths = [], []
    for s in pose_path:
        T = FiniteScrew.exp(np.concatenate([s[:3], s[3:]])).as_matrix()
        T[:3, 3] += [0, 0, 0.6]
        targets.append(T)
        lengths.append(_stewart_lengths(T[:3, 3], T[:3, :3]) - l0)  # closed-form IK -> slide values
    Q = walk(robot, closures, hold, np.array(lengths))
    T_fk = robot.forward_kinematics(Q, ["platform"])[:, 0]
    np.testing.assert_allclose(T_fk, np.array(targets), atol=1e-9)  # forward kinematics by assembly


# ---------------------------------------------------------------------- mobility


def test_bennett_mobility_beats_gruebler():
    robot, closures, _ = load("bennett")
    m = mobility(robot, closures, robot.neutral)
    assert (m.gruebler, m.instantaneous, m.idle, m.effective, m.singular) == (-2, 1, 0, 1, False)


def test_delta_mobility_with_idle_rod_spins():
    robot, closures, _ = load("delta")
    m = mobility(robot, closures, robot.neutral)
    assert m.instantaneous == 9 and m.idle == 6 and m.effective == 3 and not m.singular
    assert m.idle_joints == {f"ball{i}{s}": 1 for i in (1, 2, 3) for s in "lr"}


@pytest.mark.parametrize("name, expected", [("fourbar", (0, 1)), ("prs3", (3, 3)), ("stewart", (6, 6))])
def test_mobility_of_the_others(name, expected):
    robot, closures, _ = load(name)
    m = mobility(robot, closures, robot.neutral)
    assert (m.gruebler, m.instantaneous) == expected and m.idle == 0


# ---------------------------------------------------------------------- finite motion


def test_bennett_finite_screws_form_a_two_system():
    robot, closures, hold = load("bennett")
    ranks = {f: finite_motion(robot, closures, robot.neutral, f, hold=hold, samples=16) for f in
             ("link1", "link2", "link3")}
    assert all(r.converged for r in ranks.values())
    assert ranks["link2"].rank == 2 and ranks["link2"].rotation_rank == 2  # Huang's cylindroid
    assert ranks["link1"].rank == 1 and ranks["link3"].rank == 1  # fixed-axis rotations
    assert ranks["link2"].instantaneous_rank == 1 and ranks["link2"].twists_in_span
    # The ground links' screws are along their joint axes: a = 2 tan(theta/2) s (Eq. 3), s = z.
    S = ranks["link1"].screws
    np.testing.assert_allclose(S[:, :2], 0, atol=1e-12)


def test_delta_platform_translates_in_three_dimensions():
    robot, closures, hold = load("delta")
    fm = finite_motion(robot, closures, robot.neutral, "platform", hold=hold, samples=16, span=0.3)
    assert fm.converged and (fm.rank, fm.rotation_rank, fm.translation_rank) == (3, 0, 3)
    assert fm.instantaneous_rank == 3 and fm.twists_in_span and fm.screws_in_twists
    np.testing.assert_allclose(fm.screws[:, :3], 0, atol=1e-10)


def test_fourbar_coupler_finite_span_exceeds_its_instantaneous_one():
    robot, closures, hold = load("fourbar")
    fm = finite_motion(robot, closures, robot.neutral, "coupler", hold=hold, samples=12)
    # planar displacements: rotations about z and translations in the plane
    assert (fm.rank, fm.rotation_rank, fm.instantaneous_rank) == (3, 1, 1)
    np.testing.assert_allclose(fm.screws[:, [0, 1, 5]], 0, atol=1e-12)


def test_unheld_walk_follows_the_null_space():
    robot, closures, _ = load("bennett")
    fm = finite_motion(robot, closures, robot.neutral, "link2", hold=(), samples=8)
    assert fm.converged and fm.rank == 2


# ---------------------------------------------------------------------- loop-closed Jacobian


@pytest.mark.parametrize("name, frame", [("fourbar", "coupler"), ("bennett", "link2"), ("delta", "platform"),
                                         ("prs3", "platform"), ("stewart", "platform")])
@pytest.mark.parametrize("reference", ["world", "local_world_aligned"])
def test_closed_loop_jacobian_matches_differences_of_assembled_poses(name, frame, reference):
    robot, closures, hold = load(name)
    q = robot.neutral
    res = closed_loop_jacobian(robot, closures, q, frame, reference, hold=hold)
    J, singular = res
    assert not singular and np.isfinite(J).all()
    h = 1e-5
    T0 = robot.forward_kinematics(q, [frame])[0]
    held = [j for j in robot.joints if j.name in hold]
    for k, j in enumerate(held):
        poses = []
        for s in (1, -1):
            qs = q.copy()
            qs[j.q_index] += s * h
            a = assemble(robot, closures, qs, hold=hold, tol=1e-14)
            assert a.error < 1e-12
            poses.append(robot.forward_kinematics(a.q, [frame])[0])
        Tp, Tm = poses
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)  # the frame origin's velocity
        if reference == "world":
            v = v - np.cross(w, T0[:3, 3])  # the body point at the world origin
        np.testing.assert_allclose(J[:, k], np.concatenate([v, w]), atol=1e-6 * max(1.0, np.abs(J).max()))


def test_closed_loop_jacobian_flags_a_singular_fourbar():
    """A four-bar with crank + coupler = rocker + ground... here: a folded one,
    where the rocker and coupler line up (the rocker cannot be driven)."""
    robot, closures, hold = load("fourbar")
    # Hold the rocker instead of the crank, at its extreme angle: there the crank cannot follow.
    a, b, c, d = 1.0, 3.0, 2.5, 3.0
    # Rocker limit: crank and coupler aligned, |C - A| = a + b.
    th4 = np.arccos((c * c + d * d - (a + b) ** 2) / (2 * c * d))
    th4 = np.pi - th4  # angle at D measured from the ground line (+x)
    Cp = np.array([d + c * np.cos(th4), c * np.sin(th4)])
    th2 = np.arctan2(Cp[1], Cp[0])
    q = robot.neutral.copy()
    q[col(robot, "crank")] = th2
    q[col(robot, "coupler")] = 0.0
    q[col(robot, "rocker")] = th4
    res = closed_loop_jacobian(robot, closures, q, "coupler", hold=("rocker",))
    assert res.singular and np.isfinite(res.jacobian).all()


PARALLELOGRAM = """<mujoco><compiler angle="radian"/><worldbody>
  <body name="crank"><joint name="crank" axis="0 0 1"/><geom size=".05" fromto="0 0 0 1 0 0"/>
    <body name="coupler" pos="1 0 0"><joint name="coupler" axis="0 0 1"/><geom size=".05" fromto="0 0 0 2 0 0"/></body>
  </body>
  <body name="rocker" pos="2 0 0"><joint name="rocker" axis="0 0 1"/><geom size=".05" fromto="0 0 0 1 0 0"/></body>
</worldbody><equality><connect body1="coupler" body2="rocker" anchor="2 0 0"/></equality></mujoco>"""


def test_mobility_flags_the_change_point_of_a_parallelogram_four_bar():
    """Defined folded flat (all pivots on one line): the loop's rank drops from 2 to 1 there,
    where the parallelogram and anti-parallelogram branches cross."""
    robot = Robot.from_mjcf(PARALLELOGRAM)
    closures = read_mjcf_closures(PARALLELOGRAM, robot)
    m = mobility(robot, closures, robot.neutral)
    assert m.rank == 1 and m.instantaneous == 2 and m.singular
    q = assemble(robot, closures, np.array([0.3, 0.0, 0.3]), hold=("crank",)).q  # on the parallelogram branch
    m = mobility(robot, closures, q)
    assert m.rank == 2 and m.instantaneous == 1 and not m.singular


def test_prs3_finite_screws_show_the_parasitic_motion():
    """R_12 = R_21 means every finite rotation of the 3-PRS platform is about a horizontal
    axis (R - R^T = 2 sin(theta) [s], so s_z = 0): the screws' a-parts span 2 dimensions,
    while the translations, parasitic ones included, span 3. The finite span (5) exceeds
    the instantaneous one (3): the parasitic translation is a finite-motion effect."""
    robot, closures, hold = load("prs3")
    fm = finite_motion(robot, closures, robot.neutral, "platform", hold=hold, samples=30, span=0.03,
                       step=0.006)
    assert fm.converged
    np.testing.assert_allclose(fm.screws[:, 2], 0, atol=1e-12)
    assert (fm.rank, fm.rotation_rank, fm.translation_rank, fm.instantaneous_rank) == (5, 2, 3, 3)
    assert fm.twists_in_span and not fm.screws_in_twists


def test_bennett_closed_by_a_revolute_loop_joint():
    """The SDF form of the same linkage: three hinges in the tree and the fourth a loop
    joint (5 rows) between link4 and the ground, about link4's z axis."""
    from finite_screw.closures import Closure

    xml = (MECH / "bennett.xml").read_text()
    xml = "\n".join(line for line in xml.splitlines() if 'name="j4"' not in line and "<weld" not in line)
    robot = Robot.from_mjcf(xml)
    assert robot.joint_names == ("j1", "j2", "j3")
    T0 = robot.forward_kinematics(robot.neutral, ["link4"])[0]
    loop = Closure("j4", "joint", "link4", "world", np.eye(4), T0, joint_type="revolute")
    m = mobility(robot, [loop], robot.neutral)
    assert (m.gruebler, m.instantaneous, m.rows, m.rank) == (-2, 1, 5, 2)
    al, be = np.pi / 6, np.pi / 3
    th1 = robot.neutral[0] + np.linspace(0, 1.5, 31)
    Q = walk(robot, [loop], ("j1",), th1[:, None])
    K = np.sin((be + al) / 2) / np.sin((be - al) / 2)
    np.testing.assert_allclose(np.tan(Q[:, 0] / 2) * np.tan(Q[:, 1] / 2), K, rtol=1e-9)
    assert angle_diff(Q[:, 0] + Q[:, 2], 0).max() < 1e-9
    fm = finite_motion(robot, [loop], robot.neutral, "link2", hold=("j1",), samples=12)
    assert fm.rank == 2


def test_delta_as_one_tree_matches_the_delta_and_its_closed_form():
    """delta_tree.xml hangs the platform from rod1l by a ball joint (five connects close the
    rest): the same mechanism, so the same three-sphere platform, mobility and idle spins
    (rod1l's spin now turns the platform's ball joint back: named 'ball1l+platform_ball')."""
    robot, closures, hold = load("delta_tree")
    m = mobility(robot, closures, robot.neutral)
    assert (m.instantaneous, m.idle, m.effective, m.gruebler) == (9, 6, 3, 9)
    assert m.idle_joints == {"ball1r": 1, "ball2l": 1, "ball2r": 1, "ball3l": 1, "ball3r": 1,
                             "ball1l+platform_ball": 1}
    rng = np.random.default_rng(6)
    th0 = robot.neutral[[col(robot, h) for h in hold]]
    path = th0 + np.cumsum(rng.uniform(-0.04, 0.04, size=(20, 3)), axis=0)
    Q = walk(robot, closures, hold, path)
    T = robot.forward_kinematics(Q, ["platform"])[:, 0]
    for k in range(len(Q)):
        np.testing.assert_allclose(T[k, :3, 3], _delta_fk(path[k]), atol=1e-9)
    np.testing.assert_allclose(T[:, :3, :3], np.broadcast_to(np.eye(3), T[:, :3, :3].shape), atol=1e-9)
    fm = finite_motion(robot, closures, robot.neutral, "platform", hold=hold, samples=12, span=0.3)
    assert (fm.rank, fm.rotation_rank, fm.translation_rank) == (3, 0, 3)
