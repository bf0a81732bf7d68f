"""Closure records, MJCF <equality> reading, the joint chart, the loop residual and its Jacobian.

References: central differences (the Jacobian, the chart), Pinocchio's
``integrate`` (the ball and free-flyer charts), MuJoCo's ``efc_pos`` and
``efc_J`` and Pinocchio's constraint models at our assembled configurations
(docs/mechanisms.md, "Checks").
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from finite_screw import MJCFError, Robot
from finite_screw.closures import (Closure, assemble, closure_jacobian, closure_residual, integrate)
from finite_screw.errors import InvalidInputError, JointNotFoundError, MJCFWarning
from finite_screw.io.equality import read_mjcf_actuated, read_mjcf_closures

MECH = Path(__file__).resolve().parents[1] / "robots" / "mechanisms"
NAMES = ("fourbar", "bennett", "delta", "delta_tree", "prs3", "stewart")


def load(name):
    path = MECH / f"{name}.xml"
    robot = Robot.from_file(path)
    return path, robot, read_mjcf_closures(path, robot), read_mjcf_actuated(path, robot)


def perturbed_assembled(name, n=6, scale=0.03, seed=1):
    """Assembled configurations near qpos0 (held joints moved too), all converged."""
    path, robot, closures, act = load(name)
    rng = np.random.default_rng(seed)
    q = integrate(robot, robot.neutral, scale * rng.normal(size=(n, robot.nv)))
    res = assemble(robot, closures, q, hold=act)
    assert res.converged.all(), res.error
    return path, robot, closures, act, res.q


# ---------------------------------------------------------------------- reading


TWO_BALLS = """<mujoco><worldbody>
<body name="a" pos="0.1 0.2 0.3" euler="10 20 30"><joint name="ja" type="ball"/><geom size=".1"/>
 <site name="sa" pos="0.1 0 0" euler="5 0 3"/></body>
<body name="b" pos="0.5 -0.2 0.1" euler="-20 40 10"><freejoint name="jb"/><geom size=".1"/>
 <site name="sb" pos="0 0.2 0.1" euler="0 7 0"/>
 <body name="c" pos="0 0 0.3"><joint name="h1" type="hinge" axis="0 1 0" ref="0.2"/><geom size=".1"/>
  <body name="d" pos="0 0 0.2"><joint name="h2" type="slide" axis="0 0 1" ref="0.1"/><geom size=".1"/></body>
 </body></body>
</worldbody><equality>
{eq}
</equality></mujoco>"""

EQS = """<weld name="w1" body1="a" body2="b" relpose="0.3 0.1 -0.2 0.9 0.1 0.3 -0.2" anchor="0.05 0.07 -0.03"/>
<weld name="w2" body1="a" body2="b" anchor="0.05 0.07 -0.03"/>
<weld name="w3" site1="sa" site2="sb"/>
<connect name="c1" site1="sa" site2="sb"/>
<connect name="c2" body1="a" body2="c" anchor="0.1 -0.2 0.3"/>
<connect name="c3" body1="c" anchor="0.1 0 0"/>
<joint name="j1" joint1="h1" joint2="h2" polycoef="0.1 0.5 -0.3 0.2 0.05"/>
<joint name="j2" joint1="h2" polycoef="0.05"/>
<joint name="off" joint1="h1" active="false"/>"""


def _mujoco_rows(xml_text, q_ours, robot):
    """MuJoCo's equality efc_pos and efc_J (columns mapped to our v order) at our q."""
    mujoco = pytest.importorskip("mujoco", reason="MuJoCo is a peer extra")
    m = mujoco.MjModel.from_xml_string(xml_text)
    d = mujoco.MjData(m)
    qpos, cols = np.zeros(m.nq), np.zeros(m.nv, dtype=int)
    for j in robot.joints:
        mj = m.joint(j.name)
        qa, da = int(mj.qposadr[0]), int(mj.dofadr[0])
        x = q_ours[j.q_slice]
        if j.type == "ball":
            qpos[qa:qa + 4] = [x[3], x[0], x[1], x[2]]
        elif j.type == "floating":
            qpos[qa:qa + 7] = [x[0], x[1], x[2], x[6], x[3], x[4], x[5]]
        else:
            qpos[qa] = x[0]
        cols[da:da + j.nv] = np.arange(j.v_index, j.v_index + j.nv)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    rows = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    J_mj = d.efc_J.reshape(d.nefc, m.nv)[rows]
    J = np.zeros((J_mj.shape[0], robot.nv))
    J[:, cols] = J_mj
    for j in robot.joints:  # MuJoCo's free-joint linear velocity is in world axes, ours in the body's
        if j.type == "floating":
            R = d.xmat[m.joint(j.name).bodyid[0]].reshape(3, 3)
            J[:, j.v_index:j.v_index + 3] = J[:, j.v_index:j.v_index + 3] @ R
    return d.efc_pos[: d.nefc][rows], J


def test_reader_records_and_mujoco_semantics():
    """Every equality kind, read and checked against MuJoCo: at a configuration
    assembled by us, MuJoCo's residual vanishes and its Jacobian rows span ours."""
    xml = TWO_BALLS.format(eq=EQS)
    robot = Robot.from_mjcf(xml)
    closures = read_mjcf_closures(xml, robot)
    assert [c.name for c in closures] == ["w1", "w2", "w3", "c1", "c2", "c3", "j1", "j2"]
    assert [c.kind for c in closures] == ["pose"] * 3 + ["point"] * 3 + ["coupling"] * 2
    assert [c.rows for c in closures] == [6, 6, 6, 3, 3, 3, 1, 1]
    assert closures[5].frame_b == "world" and closures[2].frame_a == "sa"
    assert closures[6].q_ref == (np.deg2rad(0.2), 0.1) and closures[7].polycoef == (0.05, 0.0, 0.0, 0.0, 0.0)
    # At qpos0 the relpose-free closures hold (MuJoCo's partner points come from qpos0).
    r0 = closure_residual(robot, closures[1:2] + closures[4:6], robot.neutral)
    assert np.abs(r0).max() < 1e-14
    # Check each against MuJoCo on its own (their rows are not jointly satisfiable).
    rng = np.random.default_rng(3)
    for k, c in enumerate(closures):
        one = TWO_BALLS.format(eq=EQS.splitlines()[k])
        q = integrate(robot, robot.neutral, 0.3 * rng.normal(size=robot.nv))
        res = assemble(robot, [c], q, hold=())
        assert res.converged, (c.name, res.error)
        pos, J_mj = _mujoco_rows(one, res.q, robot)
        assert np.abs(pos).max() < 1e-9, (c.name, pos)
        J = closure_jacobian(robot, [c], res.q)
        if c.kind == "point":
            np.testing.assert_allclose(J, J_mj, atol=1e-10)  # both p1 - p2 in world axes
        elif c.kind == "pose":
            np.testing.assert_allclose(J[:3], J_mj[:3], atol=1e-10)
            # rotation rows: same row space (MuJoCo's are half the quaternion error's rate)
            assert np.linalg.matrix_rank(np.vstack([J[3:], J_mj[3:]]), 1e-9) == np.linalg.matrix_rank(J[3:], 1e-9)
        else:
            np.testing.assert_allclose(J, J_mj, atol=1e-10)


@pytest.mark.parametrize("eq, words", [
    ('<connect body1="a" body2="nope" anchor="0 0 0"/>', ["body2='nope'", "names no body"]),
    ('<connect site1="sa" site2="zz"/>', ["site2='zz'", "names no site"]),
    ('<weld body1="a" body2="b" relpose="0 0 0 1 0 0"/>', ["relpose", "expected 7"]),
    ('<weld body1="a" body2="b" relpose="0 0 0 nan 0 0 0"/>', ["relpose", "non-finite"]),
    ('<connect body1="a" body2="b" anchor="0 inf 0"/>', ["anchor", "non-finite"]),
    ('<connect body1="a" body2="b"/>', ["anchor"]),
    ('<connect site1="sa" site2="sb" anchor="0 0 0"/>', ["takes no anchor"]),
    ('<joint joint1="ja"/>', ["ball joint"]),
    ('<joint joint1="h9"/>', ["joint1='h9'"]),
])
def test_reader_errors_name_the_element_and_line(eq, words):
    xml = TWO_BALLS.format(eq=eq)
    robot = Robot.from_mjcf(TWO_BALLS.format(eq=""))  # the same tree, no closure
    for read in (lambda: read_mjcf_closures(xml, robot), lambda: Robot.from_mjcf(xml)):
        with pytest.raises(MJCFError) as info:
            read()
        assert isinstance(info.value, ValueError)
        for w in words:
            assert w in str(info.value), str(info.value)
        assert "<string>:10: <" in str(info.value)  # the element's line


def test_an_equality_no_closure_records_loads_with_a_warning():
    xml = TWO_BALLS.format(eq='<tendon tendon1="t"/>')
    with pytest.warns(MJCFWarning, match=r"<string>:10: <tendon>.*left out"):
        robot = Robot.from_mjcf(xml)
    assert robot.closures == ()


def test_robot_carries_the_files_closures_and_actuators():
    path = MECH / "fourbar.xml"
    robot = Robot.from_file(path)
    expected = read_mjcf_closures(path, robot)
    assert [(c.name, c.kind, c.frame_a, c.frame_b) for c in robot.closures] == \
        [(c.name, c.kind, c.frame_a, c.frame_b) for c in expected]
    for c, e in zip(robot.closures, expected):
        np.testing.assert_array_equal(c.offset_a, e.offset_a)
        np.testing.assert_array_equal(c.offset_b, e.offset_b)
    assert robot.actuated == read_mjcf_actuated(path)
    q = np.tile(robot.neutral, (4, 1))
    q[:, robot.joints[0].q_slice] += np.linspace(-0.3, 0.3, 4)[:, None]
    res = robot.assemble(q)  # holds the actuated crank
    assert res.converged.all()
    held = [robot.joint_names.index(n) for n in robot.actuated]
    assert np.array_equal(res.q[:, held], q[:, held])
    # an independent check of closure: the loop's two anchor points coincide (4x4 products)
    for c in robot.closures:
        T = robot.forward_kinematics(res.q, [c.frame_a, c.frame_b], backend="numpy")
        p_a = (T[:, 0] @ c.offset_a)[:, :3, 3]
        p_b = (T[:, 1] @ c.offset_b)[:, :3, 3]
        assert np.abs(p_a - p_b).max() < 1e-9


def test_actuated_joints():
    _, robot, _, act = load("delta")
    assert act == ("hip1", "hip2", "hip3")
    xml = TWO_BALLS.format(eq="").replace("</mujoco>", '<actuator><motor joint="zz"/></actuator></mujoco>')
    with pytest.raises(MJCFError, match="zz"):
        read_mjcf_actuated(xml, Robot.from_mjcf(xml))


def test_closure_record_checks():
    with pytest.raises(InvalidInputError, match="kind"):
        Closure("x", "hinge", "a", "b")
    with pytest.raises(InvalidInputError, match="offset_a"):
        Closure("x", "point", "a", "b", offset_a=np.full((4, 4), np.nan))
    with pytest.raises(InvalidInputError, match="coupling"):
        Closure("x", "coupling", joints=("a",))


# ---------------------------------------------------------------------- the chart


def test_ball_and_free_chart_match_pinocchio_integrate():
    pin = pytest.importorskip("pinocchio", reason="Pinocchio is a peer extra")
    xml = """<mujoco><worldbody><body name="a" pos="0.1 0.2 0.3"><freejoint name="f"/><geom size=".1"/>
    <body name="b" pos="0.3 0 0"><joint name="s" type="ball"/><geom size=".1"/></body></body>
    </worldbody></mujoco>"""
    robot = Robot.from_mjcf(xml)
    model = pin.Model()
    j0 = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "f")
    model.addJoint(j0, pin.JointModelSpherical(), pin.SE3.Identity(), "s")
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v = rng.normal(size=model.nv)
        np.testing.assert_allclose(integrate(robot, q, v), pin.integrate(model, q, v), atol=1e-13)


PLANAR = """<robot name="p"><link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/>
<joint name="pl" type="planar"><parent link="base"/><child link="l1"/><origin xyz="0.1 0.2 0.3" rpy="0.3 0.2 0.1"/>
<axis xyz="0 0 1"/></joint>
<joint name="r" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="fx" type="fixed"><parent link="l2"/><child link="l3"/><origin xyz="0 0.3 0.2"/></joint>
</robot>"""


@pytest.mark.parametrize("source", ["planar", "ball_free"])
def test_chart_derivative_is_the_robot_jacobian(source):
    """d/dt FK(integrate(q, t e_k)) at t=0 equals the Robot's Jacobian column k."""
    if source == "planar":
        robot, frame = Robot.from_urdf(PLANAR), "l3"
    else:
        robot = Robot.from_mjcf("""<mujoco><worldbody><body name="a" pos="0.1 0.2 0.3"><freejoint/>
        <geom size=".1"/><body name="b" pos="0.3 0 0.1"><joint type="ball"/><geom size=".1"/>
        <site name="tip" pos="0.1 0.2 0.3"/></body></body></worldbody></mujoco>""")
        frame = "tip"
    rng = np.random.default_rng(2)
    q = integrate(robot, robot.neutral, rng.normal(size=robot.nv))
    J = robot.jacobian(q, frame, "local_world_aligned")
    h = 1e-6
    for k in range(robot.nv):
        e = np.zeros(robot.nv)
        e[k] = h
        Tp, Tm = (robot.forward_kinematics(integrate(robot, q, s * e), [frame])[0] for s in (1, -1))
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        R0 = robot.forward_kinematics(q, [frame])[0, :3, :3]
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ R0.T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(np.concatenate([v, w]), J[:, k], atol=1e-8)


# ---------------------------------------------------------------------- residual and Jacobian


@pytest.mark.parametrize("name", NAMES)
def test_closure_jacobian_matches_central_differences(name):
    path, robot, closures, act = load(name)
    rng = np.random.default_rng(5)
    q = integrate(robot, robot.neutral, 0.2 * rng.normal(size=robot.nv))  # off the loop: rows nonzero
    J = closure_jacobian(robot, closures, q)
    h = 1e-6
    for k in range(robot.nv):
        e = np.zeros(robot.nv)
        e[k] = h
        d = (closure_residual(robot, closures, integrate(robot, q, e))
             - closure_residual(robot, closures, integrate(robot, q, -e))) / (2 * h)
        np.testing.assert_allclose(J[:, k], d, atol=1e-6 * max(1.0, np.abs(J).max()))


def test_coupling_and_pose_jacobians_by_differences():
    xml = TWO_BALLS.format(eq=EQS)
    robot = Robot.from_mjcf(xml)
    closures = read_mjcf_closures(xml, robot)
    rng = np.random.default_rng(8)
    q = integrate(robot, robot.neutral, 0.5 * rng.normal(size=robot.nv))
    J = closure_jacobian(robot, closures, q)
    h = 1e-6
    for k in range(robot.nv):
        e = np.zeros(robot.nv)
        e[k] = h
        d = (closure_residual(robot, closures, integrate(robot, q, e))
             - closure_residual(robot, closures, integrate(robot, q, -e))) / (2 * h)
        np.testing.assert_allclose(J[:, k], d, atol=1e-7)


def test_batched_shapes_and_bad_input():
    _, robot, closures, act = load("fourbar")
    q = np.broadcast_to(robot.neutral, (2, 3, robot.nq))
    assert closure_residual(robot, closures, q).shape == (2, 3, 3)
    assert closure_jacobian(robot, closures, q).shape == (2, 3, 3, robot.nv)
    with pytest.raises(InvalidInputError):
        closure_residual(robot, closures, np.full(robot.nq, np.nan))
    with pytest.raises(JointNotFoundError):
        assemble(robot, closures, robot.neutral, hold=("nope",))


# ---------------------------------------------------------------------- peers at our assembled q


@pytest.mark.parametrize("name", NAMES)
def test_mujoco_efc_at_our_assembled_q(name):
    path, robot, closures, act, Q = perturbed_assembled(name)
    xml = path.read_text()
    for q in Q:
        pos, J_mj = _mujoco_rows(xml, q, robot)
        assert np.abs(pos).max() <= 1e-9
        J = closure_jacobian(robot, closures, q)
        assert J.shape == J_mj.shape
        points = np.concatenate([[c.kind == "point"] * c.rows for c in closures])
        np.testing.assert_allclose(J[points], J_mj[points], atol=1e-10)
        if (~points).any():  # weld rows: same span
            Jp, Jm = J[~points], J_mj[~points]
            assert np.linalg.matrix_rank(np.vstack([Jp, Jm]), 1e-9) == np.linalg.matrix_rank(Jp, 1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_constraint_residuals_at_our_assembled_q(name):
    """THEORY.md: Pinocchio makes a connect a PointAnchorConstraintModel (3 rows) and a weld a
    FrameAnchorConstraintModel (6 rows), and the loops close at referenceConfigurations["qpos0"].
    Checked here, then its residuals (<= 1e-9) and Jacobian rows (the same span as ours) at our q."""
    pin = pytest.importorskip("pinocchio", reason="Pinocchio is a peer extra")
    path, robot, closures, act, Q = perturbed_assembled(name)
    try:
        model, points, frames = pin.buildModelAndConstraintsFromMJCF(str(path))
    except ValueError as e:  # Pinocchio reads the first tree under <worldbody> only
        pytest.skip(f"Pinocchio 4.1 cannot read {path.name}: {e}")
    kinds = sorted(["point"] * len(points) + ["pose"] * len(frames))
    assert kinds == sorted(c.kind for c in closures)
    assert [c.residualSize() for c in points] == [3] * len(points)
    assert [c.residualSize() for c in frames] == [6] * len(frames)
    data = model.createData()

    def to_pin(q):
        q_pin = np.zeros(model.nq)
        for j in robot.joints:
            jid = model.getJointId(j.name)
            q_pin[model.idx_qs[jid]:model.idx_qs[jid] + j.nq] = q[j.q_slice]
        return q_pin

    np.testing.assert_allclose(model.referenceConfigurations["qpos0"], to_pin(robot.neutral), atol=1e-15)
    cols = np.zeros(robot.nv, dtype=int)
    for j in robot.joints:
        jid = model.getJointId(j.name)
        cols[model.idx_vs[jid]:model.idx_vs[jid] + j.nv] = np.arange(j.v_index, j.v_index + j.nv)
    for q in Q:
        q_pin = to_pin(q)
        pin.forwardKinematics(model, data, q_pin)
        pin.computeJointJacobians(model, data, q_pin)
        J_pin = []
        for c in list(points) + list(frames):
            cd = c.createData()
            c.calc(model, data, cd)
            assert np.abs(cd.constraint_position_error).max() <= 1e-9
            Jc = np.zeros((c.residualSize(), robot.nv))
            Jc[:, cols] = c.jacobian(model, data, cd)
            J_pin.append(Jc)
        J_pin = np.vstack(J_pin)
        J = closure_jacobian(robot, closures, q)
        rank = np.linalg.matrix_rank(J, 1e-9)
        assert np.linalg.matrix_rank(J_pin, 1e-9) == rank == np.linalg.matrix_rank(np.vstack([J, J_pin]), 1e-9)


# ---------------------------------------------------------------------- assembly behaviour


def test_assembly_keeps_held_joints_bit_for_bit_and_reports_rank():
    _, robot, closures, act = load("delta")
    rng = np.random.default_rng(4)
    q = integrate(robot, robot.neutral, 0.05 * rng.normal(size=(40, robot.nv)))
    res = assemble(robot, closures, q, hold=act)
    cols = [j.q_index for j in robot.joints if j.name in act]
    assert np.array_equal(res.q[:, cols], q[:, cols])
    assert res.converged.all() and (res.error <= 1e-12).all()
    np.testing.assert_allclose(closure_residual(robot, closures, res.q), 0, atol=1e-12)
    assert (res.rank == 18).all() and res.q.shape == q.shape and res.iterations.max() < 20


def test_infeasible_input_comes_back_unconverged_not_raised():
    """A point the crank's tip cannot reach, and a singular start: no exception, no false success."""
    _, robot, closures, act = load("fourbar")
    off_a, off_b = np.eye(4), np.eye(4)
    off_a[0, 3] = 1.0  # the crank's tip (crank length 1)
    off_b[:2, 3] = (5.0, 5.0)  # 7.07 from the pivot
    far = Closure("far", "point", "crank", "world", off_a, off_b)
    q = np.stack([robot.neutral, robot.neutral + 0.3])
    for hold in ((), ("crank",)):
        res = assemble(robot, [far], q, hold=hold)
        assert not res.converged.any() and (res.error > 4).all()
        if not hold:  # the nearest configuration: the crank points at (5, 5)
            np.testing.assert_allclose(res.error, 5 - np.sqrt(0.5), atol=1e-9)
        np.testing.assert_allclose(closure_residual(robot, [far], res.q), res.residual, atol=1e-15)
        assert np.isfinite(res.q).all()


def test_warm_start_stays_on_its_branch():
    """From near the crossed four-bar the assembly stays crossed (small, capped steps)."""
    a, b, c, d = 1.0, 3.0, 2.5, 3.0
    _, robot, closures, act = load("fourbar")
    th2 = robot.neutral[0]
    K1, K2, K3 = d / a, d / c, (a * a - b * b + c * c + d * d) / (2 * a * c)
    A, B, C = np.cos(th2) - K1, np.sin(th2), K3 - K2 * np.cos(th2)
    crossed = np.arctan2(B, A) + np.arccos(C / np.hypot(A, B))
    Cp = np.array([d + c * np.cos(crossed), c * np.sin(crossed)])
    Bp = a * np.array([np.cos(th2), np.sin(th2)])
    th3 = np.arctan2(*(Cp - Bp)[::-1])
    q = np.array([th2, th3 - th2 + 0.01, crossed - 0.01])
    res = assemble(robot, closures, q, hold=act)
    assert res.converged and abs(res.q[2] - crossed) < 1e-9


# ---------------------------------------------------------------------- loop joints (kind="joint")


@pytest.mark.parametrize("joint_type", ["revolute", "prismatic", "universal", "ball", "fixed"])
def test_loop_joint_rows_and_jacobian_by_differences(joint_type):
    xml = TWO_BALLS.format(eq="")
    robot = Robot.from_mjcf(xml)
    rng = np.random.default_rng(11)

    def pose():
        T = np.eye(4)
        T[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        if np.linalg.det(T[:3, :3]) < 0:  # a rotation, not a reflection
            T[:3, 0] *= -1
        T[:3, 3] = rng.normal(size=3) * 0.2
        return T

    c = Closure("loop", "joint", "a", "d", pose(), pose(), joint_type=joint_type)
    assert c.rows == {"revolute": 5, "prismatic": 5, "universal": 4, "ball": 3, "fixed": 6}[joint_type]
    q = integrate(robot, robot.neutral, 0.5 * rng.normal(size=robot.nv))
    J = closure_jacobian(robot, [c], q)
    assert J.shape == (c.rows, robot.nv)
    h = 1e-6
    for k in range(robot.nv):
        e = np.zeros(robot.nv)
        e[k] = h
        d = (closure_residual(robot, [c], integrate(robot, q, e))
             - closure_residual(robot, [c], integrate(robot, q, -e))) / (2 * h)
        np.testing.assert_allclose(J[:, k], d, atol=1e-7)
    # Assembled, the joint's own freedom is what is left between the anchors.
    res = assemble(robot, [c], q, hold=())
    assert res.converged
    Ta = robot.forward_kinematics(res.q, ["a"])[0] @ c.offset_a
    Tb = robot.forward_kinematics(res.q, ["d"])[0] @ c.offset_b
    rel = np.linalg.inv(Tb) @ Ta
    if joint_type in ("revolute", "ball", "universal", "fixed"):
        np.testing.assert_allclose(rel[:3, 3], 0, atol=1e-12)
    if joint_type in ("revolute",):
        np.testing.assert_allclose(abs(rel[2, 2]), 1, atol=1e-12)
    if joint_type in ("prismatic", "fixed"):
        np.testing.assert_allclose(rel[:3, :3], np.eye(3), atol=1e-12)
    if joint_type == "prismatic":
        np.testing.assert_allclose((Ta[:3, 3] - Tb[:3, 3]) @ Ta[:3, :2], 0, atol=1e-12)
    if joint_type == "universal":
        assert abs(Ta[:3, 0] @ Tb[:3, 1]) < 1e-12


def test_bad_loop_joint_type():
    with pytest.raises(InvalidInputError, match="joint_type"):
        Closure("x", "joint", "a", "b", joint_type="gearbox")


def test_equality_in_an_included_file(tmp_path):
    (tmp_path / "loops.xml").write_text('<mujoco><equality><connect body1="c" anchor="0.1 0 0"/>'
                                        '<weld body1="a" body2="b"/></equality></mujoco>')
    main = TWO_BALLS.format(eq="").replace("<equality>\n\n</equality>", '<include file="loops.xml"/>')
    (tmp_path / "main.xml").write_text(main)
    robot = Robot.from_file(tmp_path / "main.xml")
    closures = read_mjcf_closures(tmp_path / "main.xml", robot)
    assert [(c.name, c.kind, c.frame_a, c.frame_b) for c in closures] == [
        ("connect0", "point", "c", "world"), ("weld1", "pose", "a", "b")]
    assert closures[0].source.endswith("loops.xml:1")
    (tmp_path / "bad.xml").write_text(main.replace("loops.xml", "missing.xml"))
    with pytest.raises(MJCFError, match="missing.xml"):
        read_mjcf_closures(tmp_path / "bad.xml", robot)


def test_everything_held_or_no_closures():
    _, robot, closures, _ = load("fourbar")
    q = robot.neutral + 0.1
    res = assemble(robot, closures, q, hold=robot.joint_names)
    assert not res.converged and np.array_equal(res.q, q) and res.iterations == 0
    res = assemble(robot, [], q)
    assert res.converged and np.array_equal(res.q, q) and res.residual.shape == (0,)


class _WithActuators:
    """A Robot that carries its file's actuated joints, as Robot will once the loops are wired in."""

    def __init__(self, robot, actuated):
        self._robot, self.actuated = robot, actuated

    def __getattr__(self, name):
        return getattr(self._robot, name)


def test_hold_defaults_to_the_robots_actuated_joints():
    _, robot, closures, act = load("delta")
    rng = np.random.default_rng(9)
    q = integrate(robot, robot.neutral, 0.05 * rng.normal(size=(3, robot.nv)))
    by_default = assemble(_WithActuators(robot, act), closures, q)
    explicit = assemble(robot, closures, q, hold=act)
    assert by_default.hold == act and np.array_equal(by_default.q, explicit.q)
    assert assemble(robot, closures, q).hold == act  # Robot.from_file reads <actuator>
    bare = Robot(dataclasses.replace(robot.model, actuated=()))
    assert assemble(bare, closures, q).hold == ()  # a Robot without actuated joints holds none
