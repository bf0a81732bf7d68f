"""The screw joint kind (SDFormat ``type="screw"``): one q, one v; a turn theta
about the axis and a slide ``p theta`` along it, the finite screw of Eq. 3
with ``t = p theta`` (Sun, Yang, Huang, Dai 2017), whose Jacobian column is
the twist ``(s; r x s + p s)`` (docs/sdf.md).

References, none of them the code under test: Drake's ScrewJoint (pydrake,
the same file through Drake's own SDF parser: link poses, the three Jacobian
references, the spatial acceleration ``J a + J-dot v``), Eq. 3 written out as
a 4x4 product (Rodrigues' rotation about the axis through its point plus the
slide), and central differences of FK and of the Jacobian (J-dot, Hessian).
Each check runs on the numpy, numba and torch evaluators.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw.errors import SDFError
from finite_screw.io.sdf import parse_sdf

try:
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import JacobianWrtVariable
except ImportError:  # pragma: no cover
    Parser = None

needs_drake = pytest.mark.skipif(Parser is None, reason="drake is not installed")
I = "<inertial><mass>1</mass></inertial>"  # noqa: E741

SCREWS = f"""<?xml version="1.0"?><sdf version="1.10"><model name="screws"><pose>0.1 -0.2 0.3 0.2 0.1 -0.4</pose>
<link name="base">{I}</link>
<joint name="fix" type="fixed"><parent>world</parent><child>base</child></joint>
<link name="a"><pose>0 0 0.4 0 0 0.3</pose>{I}</link>
<joint name="r" type="revolute"><parent>base</parent><child>a</child>
  <axis><xyz>0 1 0</xyz><limit><lower>-2</lower><upper>2</upper></limit></axis></joint>
<link name="nut"><pose>0.3 0.1 0.5 0.4 -0.2 0.9</pose>{I}</link>
<joint name="s" type="screw"><parent>a</parent><child>nut</child><pose>0.05 -0.1 0.2 0.3 0.5 -0.6</pose>
  <axis><xyz>1 2 0.5</xyz></axis><screw_thread_pitch>0.25</screw_thread_pitch></joint>
<link name="c"><pose relative_to="nut">0 0.2 0.3 0.1 0 0</pose>{I}</link>
<joint name="s2" type="screw"><parent>nut</parent><child>c</child><pose>0 0 -0.1 0 0 0</pose>
  <axis><xyz expressed_in="__model__">0.3 0 0.8</xyz></axis><thread_pitch>-3.0</thread_pitch></joint>
<link name="d"><pose relative_to="c">0.1 0 0 0 0 0</pose>{I}</link>
<joint name="p" type="prismatic"><parent>c</parent><child>d</child><axis><xyz>0 0 1</xyz></axis></joint>
</model></sdf>"""

FRAMES = ("a", "nut", "c", "d")


def evaluators():
    """(label, fk, jacobian, jdot, acceleration, hessian) per backend, numpy arrays out."""
    robot = Robot.from_sdf(SCREWS)
    out = []
    for backend in ("numpy", "numba"):
        if backend == "numba":
            pytest.importorskip("numba")
        out.append((backend,
                    lambda q, b=backend: robot.forward_kinematics(q, backend=b),
                    lambda q, f, ref, b=backend: robot.jacobian(q, f, ref, backend=b),
                    lambda q, v, f, ref, b=backend: robot.jacobian_time_variation(q, v, f, ref, backend=b),
                    lambda q, v, a, f, ref, c=False, b=backend: robot.frame_acceleration(q, v, a, f, ref, c, backend=b),
                    lambda q, f, ref, b=backend: robot.kinematic_hessian(q, f, ref, backend=b)))
    torch = pytest.importorskip("torch")
    tr = robot.to_torch(dtype=torch.float64)
    t = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float64)  # noqa: E731
    out.append(("torch",
                lambda q: tr.forward_kinematics(t(q)).numpy(),
                lambda q, f, ref: tr.jacobian(t(q), f, ref).numpy(),
                lambda q, v, f, ref: tr.jacobian_time_variation(t(q), t(v), f, ref).numpy(),
                lambda q, v, a, f, ref, c=False: tr.frame_acceleration(t(q), t(v), t(a), f, ref, c).numpy(),
                lambda q, f, ref: tr.kinematic_hessian(t(q), f, ref).numpy()))
    return robot, out


@pytest.fixture(scope="module")
def setup():
    return evaluators()


def configurations(robot, n, seed):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-2.5, 2.5, robot.nq) for _ in range(n)]


def test_one_joint_of_type_screw():
    robot = Robot.from_sdf(SCREWS)
    assert robot.joint_types == ("revolute", "screw", "screw", "prismatic")
    assert [(j.name, j.nq, j.nv) for j in robot.joints if j.type == "screw"] == [("s", 1, 1), ("s2", 1, 1)]
    assert robot.nq == robot.nv == 4 and robot.mimic == {}
    assert robot.frame_names == ("world", "base", "a", "nut", "c", "d")  # the hidden turn nodes are no frames
    assert robot.tree["nut"] == ("a", "s") and robot.tree["c"] == ("nut", "s2")


def test_pitch_units_and_sign():
    """screw_thread_pitch is m/rev, right-handed; thread_pitch is rad/m with the
    opposite sign (Drake: screw_pitch = -2 pi / thread_pitch); default 1 m/rev."""
    tree = parse_sdf(SCREWS)
    assert tree.joint("s").pitch == 0.25 / (2 * math.pi)
    assert tree.joint("s2").pitch == -1.0 / -3.0
    base = SCREWS.replace("<screw_thread_pitch>0.25</screw_thread_pitch>", "{}")
    assert parse_sdf(base.format("")).joint("s").pitch == 1.0 / (2 * math.pi)
    both = base.format("<screw_thread_pitch>0.5</screw_thread_pitch><thread_pitch>3</thread_pitch>")
    assert parse_sdf(both).joint("s").pitch == 0.5 / (2 * math.pi)  # the new element wins
    with pytest.raises(SDFError, match=r"<thread_pitch>.*infinite"):
        parse_sdf(base.format("<thread_pitch>0</thread_pitch>"))
    with pytest.raises(SDFError, match=r"<screw_thread_pitch>.*not a number"):
        parse_sdf(base.format('<screw_thread_pitch>0.5"</screw_thread_pitch>'))  # a kinematic value: strict


@needs_drake
def test_pitch_agrees_with_drake():
    plant = _plant(SCREWS)
    tree = parse_sdf(SCREWS)
    for name in ("s", "s2"):
        assert math.isclose(plant.GetJointByName(name).screw_pitch() / (2 * math.pi), tree.joint(name).pitch,
                            rel_tol=1e-15)


def rodrigues(s, angle):
    K = np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_fk_is_eq3_with_t_p_theta(setup):
    """Each link's pose as 4x4 products: the screw of angle theta about the
    axis s through r, with translation p theta along s (Eq. 3's finite screw)."""
    robot, evs = setup
    tree = parse_sdf(SCREWS)  # the reader's origins, axes, points and pitches (the poses checked vs Drake below)
    for q in configurations(robot, 4, 0):
        T = {"world": np.eye(4)}
        for name in ("base",) + FRAMES:
            j = tree.parent_joint(name)
            M = np.eye(4)
            if j.type != "fixed":
                x, s, r = q[robot.joint_names.index(j.name)], j.axis, j.point  # child coordinates
                if j.type == "prismatic":
                    M[:3, 3] = x * s
                else:
                    M[:3, :3] = rodrigues(s, x)
                    M[:3, 3] = (np.eye(3) - M[:3, :3]) @ r + (j.pitch * x * s if j.type == "screw" else 0)
            T[name] = T[j.parent] @ j.origin @ M
        for label, fk, *_ in evs:
            P = fk(q)
            for name in FRAMES:
                assert np.abs(P[robot.frame_index(name)] - T[name]).max() < 1e-13, (label, name)


def _plant(sdf):
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(sdf, "sdf")
    plant.Finalize()
    return plant


def _drake_state(plant, robot, q, v=None):
    ctx = plant.CreateDefaultContext()
    x = np.zeros(plant.num_positions())
    w = np.zeros(plant.num_velocities())
    order = []
    for j in robot.joints:
        J = plant.GetJointByName(j.name)
        x[J.position_start()] = q[j.q_index]
        if v is not None:
            w[J.velocity_start()] = v[j.v_index]
        order.append(J.velocity_start())
    plant.SetPositions(ctx, x)
    plant.SetVelocities(ctx, w)
    return ctx, order


@needs_drake
def test_fk_and_jacobians_agree_with_drake(setup):
    robot, evs = setup
    plant = _plant(SCREWS)
    world = plant.world_frame()
    for q in configurations(robot, 4, 1):
        ctx, order = _drake_state(plant, robot, q)
        for name in FRAMES:
            B = plant.GetBodyByName(name).body_frame()
            X = plant.CalcRelativeTransform(ctx, world, B).GetAsMatrix4()
            R, p = X[:3, :3], X[:3, 3]
            refs = {
                "local_world_aligned": plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, B, np.zeros(3),
                                                                         world, world),
                "local": plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, B, np.zeros(3), world, B),
                # the velocity of B's point at the world origin, in world axes
                "world": plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, B, -R.T @ p, world, world),
            }
            for ref, J_drake in refs.items():
                J_drake_vw = np.vstack([J_drake[3:], J_drake[:3]])[:, order]  # (w; v) -> (v; w), our columns
                for label, fk, jac, *_ in evs:
                    assert np.abs(fk(q)[robot.frame_index(name)] - X).max() < 1e-12, (label, name)
                    assert np.abs(jac(q, name, ref) - J_drake_vw).max() < 1e-12, (label, name, ref)
                for backend in ("numpy", "numba"):  # the one-pass call
                    J_ours, T_ours = robot.jacobian_and_pose(q, name, ref, backend=backend)
                    assert np.abs(J_ours - J_drake_vw).max() < 1e-12 and np.abs(T_ours - X).max() < 1e-12, backend


def test_screw_column_is_the_twist(setup):
    """World Jacobian column of a screw joint: (r x s + p s; s) in rows (v; w)."""
    robot, evs = setup
    tree = parse_sdf(SCREWS)
    for q in configurations(robot, 3, 2):
        P = robot.forward_kinematics(q, backend="numpy")
        for name, k in (("nut", 1), ("c", 2)):
            j = tree.parent_joint(name)
            T = P[robot.frame_index(name)]
            s, r = T[:3, :3] @ j.axis, T[:3, :3] @ j.point + T[:3, 3]  # the axis moves with the child
            expected = np.concatenate([np.cross(r, s) + j.pitch * s, s])
            for label, _, jac, *_ in evs:
                assert np.abs(jac(q, "d", "world")[:, k] - expected).max() < 1e-13, (label, name)


def _fd_jacobian(fk, q, frame, h=1e-6):
    """Central differences of FK: columns (v; w) of the world Jacobian (space twists)."""
    cols = []
    T = fk(q)[frame]
    for k in range(len(q)):
        dq = np.zeros_like(q)
        dq[k] = h
        dT = (fk(q + dq)[frame] - fk(q - dq)[frame]) / (2 * h)
        W = dT @ np.linalg.inv(T)
        cols.append(np.array([W[0, 3], W[1, 3], W[2, 3], W[2, 1], W[0, 2], W[1, 0]]))
    return np.array(cols).T


def test_jacobian_against_finite_differences(setup):
    robot, evs = setup
    for q in configurations(robot, 3, 3):
        for label, fk, jac, *_ in evs:
            for name in FRAMES:
                fd = _fd_jacobian(fk, q, robot.frame_index(name))
                assert np.abs(jac(q, name, "world") - fd).max() < 1e-8, (label, name)


@pytest.mark.parametrize("reference", ["world", "local", "local_world_aligned"])
def test_second_order_against_finite_differences_of_the_jacobian(setup, reference):
    robot, evs = setup
    rng = np.random.default_rng(4)
    h = 1e-6
    for q in configurations(robot, 2, 5):
        v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        for label, fk, jac, jdot, acc, hess in evs:
            J = jac(q, "d", reference)
            fd_dot = (jac(q + h * v, "d", reference) - jac(q - h * v, "d", reference)) / (2 * h)
            assert np.abs(jdot(q, v, "d", reference) - fd_dot).max() < 1e-8, label
            H = hess(q, "d", reference)
            for k in range(robot.nv):
                dq = np.zeros(robot.nq)
                dq[k] = h
                fd_k = (jac(q + dq, "d", reference) - jac(q - dq, "d", reference)) / (2 * h)
                assert np.abs(H[..., k] - fd_k).max() < 1e-8, (label, k)
            # d/dt (J v) is the spatial acceleration in world and local, and in
            # local_world_aligned the origin's classical one (its axes do not move).
            classical = reference == "local_world_aligned"
            assert np.abs(acc(q, v, a, "d", reference, classical) - (J @ a + fd_dot @ v)).max() < 1e-8, label


@needs_drake
def test_acceleration_agrees_with_drake(setup):
    """The frame origin's classical acceleration in world axes: Drake's J a + bias."""
    robot, evs = setup
    plant = _plant(SCREWS)
    world = plant.world_frame()
    rng = np.random.default_rng(6)
    for q in configurations(robot, 3, 7):
        v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        ctx, order = _drake_state(plant, robot, q, v)
        a_drake = np.zeros(plant.num_velocities())
        a_drake[order] = a
        for name in FRAMES:
            B = plant.GetBodyByName(name).body_frame()
            J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, B, np.zeros(3), world, world)
            bias = plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, B, np.zeros(3), world,
                                                     world).get_coeffs()
            A = J @ a_drake + bias  # (alpha; a_Bo)
            for label, *_, acc, _ in evs:
                ours = acc(q, v, a, name, "local_world_aligned", True)
                assert np.abs(ours - np.concatenate([A[3:], A[:3]])).max() < 1e-12, (label, name)


def test_torch_autograd_through_a_screw(setup):
    """Gradients of the torch FK (its own backward) against central differences of the positions."""
    torch = pytest.importorskip("torch")
    robot, _ = setup
    tr = robot.to_torch(dtype=torch.float64)
    h = 1e-6
    for q in configurations(robot, 2, 8):
        for name in FRAMES:
            i = robot.frame_index(name)
            grad = torch.autograd.functional.jacobian(lambda x: tr.forward_kinematics(x)[i, :3, 3],
                                                      torch.tensor(q, dtype=torch.float64)).numpy()
            fd = np.array([(robot.forward_kinematics(q + h * e, backend="numpy")[i, :3, 3]
                            - robot.forward_kinematics(q - h * e, backend="numpy")[i, :3, 3]) / (2 * h)
                           for e in np.eye(robot.nq)]).T
            assert np.abs(grad - fd).max() < 1e-8, name


def test_hidden_node_name_collision_is_refused():
    """The screw's hidden turn node is ``<child>/<joint>``: a link of that name is refused, not shadowed."""
    from finite_screw import build_model

    tree = parse_sdf(SCREWS.replace('<link name="base">', '<link name="nut/s">' + I + '</link><link name="base">'))
    with pytest.raises(SDFError, match=r"joint 's': the screw joint's hidden node 'nut/s' is a link name"):
        build_model(tree, error=SDFError)


def test_harness_records_skips_for_peers_without_screw_joints():
    """A screw joint comes from an SDF file, which the harness's peers do not
    read: each is a recorded skip before any joint is looked at, and ours loads."""
    from pathlib import Path

    from finite_screw.validation.harness import run_validation

    path = Path(__file__).resolve().parents[1] / "robots" / "sdf" / "lead_screws_1_10.sdf"
    peers = ("pinocchio", "pytorch-kinematics", "mujoco", "drake")
    result = run_validation([str(path)], configs=4, seed=0, peers=peers)
    assert not result.load_failures
    assert {s.system for s in result.skipped} == set(peers)
    assert all("not sdf" in s.reason for s in result.skipped)
