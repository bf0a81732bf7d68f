"""Loops read from SDF and URDF: loop joints, ``gearbox`` couplings, Drake's ball constraint, Cassie.

References: the anchors' 4x4 products at the file's pose (Rodrigues for a
moved hinge), SDFormat's gearbox equation ``theta_2 = -ratio theta_1`` on link
angles measured from Drake's poses, and Drake 1.51 (pydrake) on each Cassie
SDF with its loop and gearbox joints removed (Drake refuses SDF loops): every
link's pose at our assembled q, and the loops' residuals computed from
Drake's link poses (docs/sdf.md, "Loops"; docs/mechanisms.md).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw.errors import SDFError
from finite_screw.io.urdf import parse_urdf

CASSIE = Path(__file__).resolve().parents[1] / ".venv/lib/python3.11/site-packages/cmeel.prefix/share/" \
    "example-robot-data/robots/cassie_description/robots"
CASSIE_FILES = ("cassie", "cassie_v2", "cassie_wo_gearbox_spring", "cassie_simple", "cassie_reduced")


def rodrigues(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


# A planar four-bar: ground g, crank c (hinge at the origin), coupler k, rocker r; the
# loop joint k->r (the rocker's second parent) closes it. Axes along world y.
FOURBAR = """<sdf version="1.9"><model name="fb">
<link name="g"/>
<link name="c"><pose>0 0 0 0 0 0</pose></link>
<link name="k"><pose>0 0 0.4 0 0 0</pose></link>
<link name="r"><pose>1 0 0 0 0 0</pose></link>
<joint name="ground" type="fixed"><parent>world</parent><child>g</child></joint>
<joint name="crank" type="revolute"><parent>g</parent><child>c</child><axis><xyz>0 1 0</xyz></axis></joint>
<joint name="coupler" type="revolute"><parent>c</parent><child>k</child><axis><xyz>0 1 0</xyz></axis></joint>
<joint name="rocker" type="revolute"><parent>g</parent><child>r</child><axis><xyz>0 1 0</xyz></axis></joint>
<joint name="close" type="{kind}"><pose relative_to="r">0 0 0.9 0.3 0 0</pose>
 <parent>k</parent><child>r</child><axis><xyz expressed_in="__model__">0 1 0</xyz></axis></joint>
{extra}
</model></sdf>"""


def fourbar(kind="revolute", extra=""):
    return Robot.from_sdf(FOURBAR.format(kind=kind, extra=extra))


def test_loop_joint_becomes_a_joint_closure_with_the_axis_as_z():
    robot = fourbar()
    assert [j.name for j in robot.joints] == ["crank", "coupler", "rocker"]  # the spanning tree
    (c,) = robot.closures
    assert (c.name, c.kind, c.joint_type, c.frame_a, c.frame_b, c.rows) == ("close", "joint", "revolute", "k", "r", 5)
    # The joint frame in the world: the rocker's pose times its <pose> (rpy 0.3 0 0).
    T_joint = np.eye(4)
    T_joint[:3, :3] = rodrigues([1, 0, 0], 0.3)
    T_joint[:3, 3] = [1, 0, 0.9]
    T_k, T_r = np.eye(4), np.eye(4)
    T_k[:3, 3], T_r[:3, 3] = [0, 0, 0.4], [1, 0, 0]
    for T_link, off in ((T_k, c.offset_a), (T_r, c.offset_b)):
        A = T_link @ off
        np.testing.assert_allclose(A[:3, 3], T_joint[:3, 3], atol=1e-15)
        np.testing.assert_allclose(A[:3, 2], [0, 1, 0], atol=1e-15)  # z is the axis (world y)
    assert c.source == "<string>:10"  # the loop joint's line
    np.testing.assert_allclose(robot.closure_residual(robot.neutral), 0, atol=1e-15)


def test_fourbar_from_sdf_assembles_to_freudenstein():
    # Ground 1 (the two ground hinges), crank 0.4, coupler 1 (k's hinge to the loop joint
    # at (1, 0.9) when closed), rocker 0.9. Freudenstein: the coupler keeps its length.
    robot = fourbar()
    hold = "crank"
    for theta in (-0.3, 0.2, 0.5):
        q = np.array(robot.neutral)
        q[0] = theta
        res = robot.assemble(q, hold=hold)
        assert res.converged and res.residual.max() < 1e-12
        T = robot.forward_kinematics(res.q, ["k", "r"])
        # Crank tip (world, about +y by theta: Rodrigues) and rocker tip.
        tip_c = rodrigues([0, 1, 0], theta) @ [0, 0, 0.4]
        tip_r = T[1, :3, :3] @ [0, 0, 0.9] + T[1, :3, 3]
        assert abs(np.linalg.norm(tip_r - tip_c) - np.hypot(1.0, 0.5)) < 1e-12
        np.testing.assert_allclose(T[0, :3, 3], tip_c, atol=1e-12)


@pytest.mark.parametrize("kind,rows", [("ball", 3), ("fixed", 6), ("prismatic", 5), ("continuous", 5)])
def test_loop_joint_types(kind, rows):
    (c,) = fourbar(kind).closures
    assert c.joint_type == kind and c.rows == rows


def test_first_parent_that_reaches_the_root_is_the_tree_joint():
    # b's first parent (from a) is cut off from the root (a hangs from b): the joint from
    # the world is taken for b, and a->b closes the loop.
    text = """<sdf version="1.9"><model name="m"><link name="a"/><link name="b"/>
    <joint name="ab" type="revolute"><parent>a</parent><child>b</child><axis><xyz>0 0 1</xyz></axis></joint>
    <joint name="ba" type="revolute"><parent>b</parent><child>a</child><axis><xyz>0 0 1</xyz></axis></joint>
    <joint name="wb" type="revolute"><parent>world</parent><child>b</child><axis><xyz>0 0 1</xyz></axis></joint>
    </model></sdf>"""
    robot = Robot.from_sdf(text)
    assert [j.name for j in robot.joints] == ["wb", "ba"]
    assert [c.name for c in robot.closures] == ["ab"]


def test_bad_loops_are_typed_errors_naming_the_line():
    with pytest.raises(SDFError, match=r"<string>:\d+: <joint name='close'>.*loop joint of type 'screw'"):
        fourbar("screw")
    with pytest.raises(SDFError, match=r"unknown joint type 'hinge'"):
        fourbar("hinge")
    ball = """<drake:ball_constraint><drake:ball_constraint_body_A>{a}</drake:ball_constraint_body_A>
    <drake:ball_constraint_body_B>r</drake:ball_constraint_body_B>
    <drake:ball_constraint_p_AP>{p}</drake:ball_constraint_p_AP>
    <drake:ball_constraint_p_BQ>0 0 0.9</drake:ball_constraint_p_BQ></drake:ball_constraint>"""
    with pytest.raises(SDFError, match=r"<string>:\d+: <drake:ball_constraint_body_A>: names no link: 'nope'"):
        fourbar(extra=ball.format(a="nope", p="1 0 0.5"))
    with pytest.raises(SDFError, match=r"<string>:\d+: <drake:ball_constraint_p_AP>.*non-finite"):
        fourbar(extra=ball.format(a="k", p="1 nan 0.5"))
    with pytest.raises(SDFError, match=r"gearbox joint needs <gearbox_reference_body>"):
        Robot.from_sdf(GEARS.replace("<gearbox_reference_body>g</gearbox_reference_body>", ""))
    with pytest.raises(SDFError, match=r"<string>:\d+: <joint name='box'>: gearbox: link 'm' must hang from the "
                                       r"reference body 'o'"):
        Robot.from_sdf(GEARS.replace("<gearbox_reference_body>g<", "<gearbox_reference_body>o<"))
    with pytest.raises(SDFError, match=r"gearbox: <axis> is not along joint 'motor'"):
        Robot.from_sdf(GEARS.replace('<axis><xyz expressed_in="__model__">1 0 0',
                                     '<axis><xyz expressed_in="__model__">0 1 0'))


def test_drake_ball_constraint_in_sdf_is_a_point_closure():
    extra = """<drake:ball_constraint name="tip"><drake:ball_constraint_body_A>k</drake:ball_constraint_body_A>
    <drake:ball_constraint_body_B>r</drake:ball_constraint_body_B>
    <drake:ball_constraint_p_AP>1 0 0.5</drake:ball_constraint_p_AP>
    <drake:ball_constraint_p_BQ>0 0 0.9</drake:ball_constraint_p_BQ></drake:ball_constraint>"""
    robot = fourbar(extra=extra)
    c = robot.closures[1]
    assert (c.name, c.kind, c.frame_a, c.frame_b) == ("tip", "point", "k", "r")
    np.testing.assert_array_equal(c.offset_a[:3, 3], [1, 0, 0.5])
    np.testing.assert_array_equal(c.offset_b[:3, 3], [0, 0, 0.9])


URDF_BALL = """<robot name="fb" xmlns:drake="http://drake.mit.edu">
<link name="g"/><link name="c"/><link name="k"/><link name="r"/>
<joint name="crank" type="revolute"><parent link="g"/><child link="c"/><axis xyz="0 1 0"/>
 <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="coupler" type="continuous"><parent link="c"/><child link="k"/><origin xyz="0 0 0.4"/>
 <axis xyz="0 1 0"/></joint>
<joint name="rocker" type="continuous"><parent link="g"/><child link="r"/><origin xyz="1 0 0"/>
 <axis xyz="0 1 0"/></joint>
<drake:ball_constraint name="tip">
 <drake:ball_constraint_body_A name="{a}"/><drake:ball_constraint_body_B name="r"/>
 <drake:ball_constraint_p_AP value="1 0 0.5"/><drake:ball_constraint_p_BQ value="{p}"/>
</drake:ball_constraint></robot>"""


def test_drake_ball_constraint_in_urdf_is_a_point_closure():
    robot = Robot.from_urdf(URDF_BALL.format(a="k", p="0 0 0.9"))
    (c,) = robot.closures
    assert (c.name, c.kind, c.frame_a, c.frame_b) == ("tip", "point", "k", "r")
    np.testing.assert_array_equal(c.offset_a[:3, 3], [1, 0, 0.5])
    np.testing.assert_allclose(robot.closure_residual(robot.neutral), 0, atol=1e-15)
    res = robot.assemble(np.array([0.3, 0.0, 0.0]), hold="crank")
    assert res.converged
    T = robot.forward_kinematics(res.q, ["k", "r"])
    tip_c = rodrigues([0, 1, 0], 0.3) @ [0, 0, 0.4]
    tip_r = T[1, :3, :3] @ [0, 0, 0.9] + T[1, :3, 3]
    assert abs(np.linalg.norm(tip_r - tip_c) - np.hypot(1.0, 0.5)) < 1e-12
    from finite_screw.errors import URDFError

    with pytest.raises(URDFError, match=r"<string>:\d+: .*names no link: 'nope'"):
        parse_urdf(URDF_BALL.format(a="nope", p="0 0 0.9"))
    with pytest.raises(URDFError, match=r"<string>:\d+: .*non-finite"):
        parse_urdf(URDF_BALL.format(a="k", p="0 inf 0.9"))


# Two shafts on a ground g: a motor m (axis x) and an output o (axis -x); a gearbox m -> o
# about the reference body g with ratio 0.25 (SDFormat: theta_o = -0.25 theta_m, each
# angle measured about the gearbox's <axis>/<axis2>, here both +x).
GEARS = """<sdf version="1.9"><model name="gears"><link name="g"/>
<link name="m"><pose>0 0.1 0 0 0 0</pose></link><link name="o"><pose>0 -0.1 0 0 0 0</pose></link>
<joint name="ground" type="fixed"><parent>world</parent><child>g</child></joint>
<joint name="motor" type="revolute"><parent>g</parent><child>m</child><axis><xyz>1 0 0</xyz></axis></joint>
<joint name="output" type="revolute"><parent>g</parent><child>o</child><axis><xyz>-1 0 0</xyz></axis></joint>
<joint name="box" type="gearbox"><parent>m</parent><child>o</child>
 <gearbox_reference_body>g</gearbox_reference_body><gearbox_ratio>0.25</gearbox_ratio>
 <axis><xyz expressed_in="__model__">1 0 0</xyz></axis><axis2><xyz expressed_in="__model__">1 0 0</xyz></axis2>
</joint></model></sdf>"""


def test_gearbox_is_a_coupling_of_the_two_joints():
    robot = Robot.from_sdf(GEARS)
    (c,) = robot.closures
    assert (c.name, c.kind, c.joints) == ("box", "coupling", ("output", "motor"))
    for q_motor in (0.4, -1.2):
        res = robot.assemble(np.array([q_motor, 0.0]), hold="motor")
        assert res.converged
        T = robot.forward_kinematics(res.q, ["m", "o"])
        # theta_1, theta_2: the links' angles about +x from their pose in the file (the
        # reference body g does not move), read from the rotation matrices.
        theta_1 = np.arctan2(T[0, 2, 1], T[0, 1, 1])
        theta_2 = np.arctan2(T[1, 2, 1], T[1, 1, 1])
        assert abs(theta_1 - q_motor) < 1e-15
        assert abs(theta_2 + 0.25 * theta_1) < 1e-14


# ---------------------------------------------------------------------- Cassie


def cassie(name):
    path = CASSIE / f"{name}.sdf"
    if not path.is_file():
        pytest.skip("example-robot-data is not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return path, Robot.from_sdf(path)


def cassie_motors(robot):
    """Cassie's ten motors: the gearbox inputs ``*-ip`` where the file has them (cassie.sdf),
    else the outputs ``*-op`` (hip roll, yaw, pitch, knee, foot of each leg)."""
    names = robot.joint_names
    return [n for n in names if n.endswith("-ip")] or [n for n in names if n.endswith("-op")]


def cassie_targets(robot, n, seed=0):
    """Starts at the file's pose with the hip and knee motors moved (uniform, +-0.2 rad at
    the output). The foot motors stay: at the file's pose the foot four-bar is singular
    (docs/mechanisms.md), and in cassie_simple and cassie_reduced its crank-rod hinge is
    tilted 0.1 rad from the crank's and foot's, which makes the foot's loop (two hinges
    and a ball) rigid: a moved foot motor cannot close it there."""
    rng = np.random.default_rng(seed)
    q = np.array(np.broadcast_to(robot.neutral, (n, robot.nq)))
    for j in robot.joints:
        if j.name in cassie_motors(robot) and "foot" not in j.name:
            scale = 1.0 if j.name.endswith("-op") else 1 / COUPLING_RATIO[j.name.split("-")[1]]
            q[:, j.q_index] = rng.uniform(-0.2, 0.2, n) * scale
    return q


#: cassie.sdf's gearbox ratios (output / input), by motor.
COUPLING_RATIO = {"roll": 0.04, "yaw": 0.04, "pitch": 0.0625, "knee": 0.0625, "foot": 0.02}

def cassie_tol(name):
    """Four files close to ~3e-16. cassie.sdf's knee-spring loop, a planar hinge chain
    closed by a 5-row slide whose out-of-plane rows are redundant only to the rounding of
    the file's poses, stops at ~1.5e-11 (measured): 1e-10 there, still under the issue's 1e-9."""
    return 1e-10 if name == "cassie" else 1e-12


@pytest.mark.parametrize("name", CASSIE_FILES)
def test_cassie_loads_with_its_loops_and_assembles_with_the_motors_held(name):
    path, robot = cassie(name)
    kinds = sorted({(c.kind, c.joint_type) for c in robot.closures}, key=str)
    assert robot.closures and robot.actuated == ()
    if name == "cassie":
        assert sum(c.kind == "coupling" for c in robot.closures) == 10  # the ten gearboxes
    assert ("joint", "ball") in kinds
    np.testing.assert_allclose(robot.closure_residual(robot.neutral), 0, atol=1e-15)  # closed in the file
    q0 = cassie_targets(robot, 20)
    tol = cassie_tol(name)
    res = robot.assemble(q0, hold=cassie_motors(robot), tol=tol)
    assert res.converged.all(), (name, res.residual.max())
    assert np.abs(res.residual).max() <= tol
    held = [j.q_index for j in robot.joints if j.name in cassie_motors(robot)]
    np.testing.assert_array_equal(res.q[:, held], q0[:, held])


def _drake_tree(path, robot):
    """Drake's plant of the file with its loop and gearbox joints removed (Drake refuses
    SDF loops), visuals, collisions and plugins dropped (no meshes needed)."""
    pydrake = pytest.importorskip("pydrake")  # noqa: F841
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    text = path.read_text()
    loops = {c.name for c in robot.closures}
    for tag in ("visual", "collision", "plugin"):
        text = re.sub(rf"<{tag}\b.*?</{tag}>", "", text, flags=re.S)
    text = re.sub(r'<joint name="([^"]+)".*?</joint>', lambda m: "" if m.group(1) in loops else m.group(0),
                  text, flags=re.S)
    plant = MultibodyPlant(0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Parser(plant).AddModelsFromString(text, "sdf")
    plant.Finalize()
    return plant


def _drake_poses(plant, robot, q):
    """Every link's world pose in Drake with Drake's joints set from our q."""
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    ctx = plant.CreateDefaultContext()
    for j in robot.joints:
        dj = plant.GetJointByName(j.name)
        if j.type == "ball":  # ours [qx qy qz qw]; Drake's BallRpyJoint takes roll-pitch-yaw
            x, y, z, w = q[j.q_index:j.q_index + 4]
            dj.set_angles(ctx, RollPitchYaw(RotationMatrix(
                __import__("pydrake.common.eigen_geometry", fromlist=["Quaternion"]).Quaternion(w, x, y, z))).vector())
        else:
            dj.set_angle(ctx, q[j.q_index]) if j.type != "prismatic" else dj.set_translation(ctx, q[j.q_index])
    links = [n for n, role in zip(robot.frame_names, robot.frame_roles) if role == "link" and n != "world"]
    T_ours = robot.forward_kinematics(q, links)
    for name, T in zip(links, T_ours):
        body = plant.GetBodyByName(name)
        if body.is_floating_base_body() if hasattr(body, "is_floating_base_body") else body.is_floating():
            plant.SetFreeBodyPose(ctx, body, RigidTransform(T))  # ours welds a parentless link at its file pose
    return links, T_ours, {n: plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(n)).GetAsMatrix4() for n in links}


@pytest.mark.parametrize("name", CASSIE_FILES)
def test_cassie_against_drake(name):
    """At our assembled q: Drake's link poses equal ours, and the loops computed from
    Drake's poses (the anchors' products, SDFormat's gearbox equation) close."""
    path, robot = cassie(name)
    plant = _drake_tree(path, robot)
    res = robot.assemble(cassie_targets(robot, 3, seed=4), hold=cassie_motors(robot), tol=cassie_tol(name))
    assert res.converged.all()
    for q in res.q:
        links, T_ours, T_drake = _drake_poses(plant, robot, q)
        worst = max(np.abs(T_drake[n] - T).max() for n, T in zip(links, T_ours))
        assert worst < 1e-12, worst
        for c in robot.closures:
            if c.kind == "coupling":  # theta_2 = -ratio theta_1, angles from the reference body's poses
                continue
            A = T_drake[c.frame_a] @ c.offset_a
            B = T_drake[c.frame_b] @ c.offset_b
            gap = A[:3, 3] - B[:3, 3]
            if c.joint_type == "prismatic":  # it slides along the anchors' z; the axes stay put
                assert np.linalg.norm(np.cross(gap, A[:3, 2])) <= cassie_tol(name), (c.name, gap)
                assert np.abs(A[:3, :3] - B[:3, :3]).max() <= cassie_tol(name)
            else:
                assert np.linalg.norm(gap) <= cassie_tol(name), (c.name, gap)
            if c.joint_type == "revolute":  # the hinge axes (anchors' z) stay aligned
                assert np.linalg.norm(np.cross(A[:3, 2], B[:3, 2])) <= cassie_tol(name)


def test_cassie_gearboxes_follow_sdformat_equation_in_drake_poses():
    path, robot = cassie("cassie")
    plant = _drake_tree(path, robot)
    res = robot.assemble(cassie_targets(robot, 2, seed=7), hold=cassie_motors(robot), tol=cassie_tol("cassie"))
    assert res.converged.all()
    T0 = _drake_poses(plant, robot, robot.neutral)[2]
    text = path.read_text()
    boxes = re.findall(r'<joint name="([^"]+)" type="gearbox">\s*<child>([^<]+)</child>\s*<parent>([^<]+)</parent>'
                       r'\s*<gearbox_reference_body>([^<]+)</gearbox_reference_body>\s*<gearbox_ratio>([^<]+)<'
                       r'.*?<xyz>([^<]+)</xyz>', text, flags=re.S)
    assert len(boxes) == 10
    for q in res.q:
        T = _drake_poses(plant, robot, q)[2]
        for _, child, parent, ref, ratio, xyz in boxes:
            axis = np.array(xyz.split(), float)  # in the model frame (use_parent_model_frame)

            def angle(link):
                # The link's rotation relative to the reference body, from the file's pose, in
                # the model frame's axes: a turn about the axis, its angle in (-pi, pi].
                R0 = T0[ref][:3, :3].T @ T0[link][:3, :3]
                R = T[ref][:3, :3].T @ T[link][:3, :3]
                D = T0[ref][:3, :3] @ (R @ R0.T) @ T0[ref][:3, :3].T
                w = np.array([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0], D[1, 0] - D[0, 1]]) / 2
                assert np.linalg.norm(np.cross(w, axis)) < 1e-12  # about the gearbox's axis
                return np.arctan2(w @ axis, (np.trace(D) - 1) / 2)

            # The motor side turns up to 5 rad: compared modulo a turn.
            miss = angle(parent) + angle(child) / float(ratio)
            assert abs((miss + np.pi) % (2 * np.pi) - np.pi) < 1e-10


def test_cassie_simple_rigid_foot_loop_is_reported_not_raised():
    # Its crank-rod hinge is tilted 0.1 rad (the two hinges and the ball of the foot's loop
    # are not a planar four-bar): a moved foot motor leaves the loop open, by a residual.
    path, robot = cassie("cassie_simple")
    tilt = [robot.jacobian(robot.neutral, "left-plantar-rod", "world")[3:, j.v_index] for j in robot.joints
            if j.name in ("left-tarsus-crank-joint", "left-crank-rod-joint")]
    cos = abs(tilt[0] @ tilt[1]) / np.linalg.norm(tilt[0]) / np.linalg.norm(tilt[1])
    assert abs(np.arccos(cos) - 0.1) < 1e-3
    q = np.array(robot.neutral)
    q[[j.q_index for j in robot.joints if j.name == "left-foot-op"][0]] = -0.3
    res = robot.assemble(q, hold=cassie_motors(robot))
    assert not res.converged and np.abs(res.residual).max() > 1e-4
