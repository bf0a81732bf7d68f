"""The MJCF reader (finite_screw.io.mjcf), one small model per feature.

The reference is MuJoCo's own compiled model where mujoco is installed
(poses of every body and site, mj_jacBody / mj_jacSite, through the corpus
sweep's glue ``finite_screw.validation.corpus.MujocoModel``), and poses
derived by hand (4x4 products of Rodrigues rotations) otherwise. Every test
uses the numpy evaluator: ball joints and hidden nodes are not yet in the
compiled evaluators.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw.errors import FileFormatError, MJCFError
from finite_screw.io.mjcf import parse_mjcf

try:
    import mujoco  # noqa: F401

    from finite_screw.validation.corpus import JAC_TOL, POSE_TOL, MujocoModel, compare_ours
except ImportError:  # pragma: no cover - mujoco is in the validation extra
    mujoco = None

needs_mujoco = pytest.mark.skipif(mujoco is None, reason="mujoco is not installed")


def with_mass(xml: str) -> str:
    """Give every body a geom: MuJoCo refuses moving bodies without mass."""
    return re.sub(r"<body((?:\s[^>]*)?)>", r'<body\1><geom size=".05" mass="1"/>', xml)


def rot(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def T(R=np.eye(3), p=(0, 0, 0)):
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, p
    return M


def agree_with_mujoco(xml: str, path=None, configs: int = 4, seed: int = 0):
    """Our FK and Jacobians against MuJoCo's at qpos0 and random configurations."""
    mjm = MujocoModel(path if path is not None else xml, from_string=path is None)
    tree = parse_mjcf(path if path is not None else xml)
    robot = Robot.from_tree(tree)
    rng = np.random.default_rng(seed)
    qposes = [mjm.m.qpos0.copy()] + [mjm.random_qpos(rng) for _ in range(configs)]
    result = compare_ours(mjm, robot, tree, qposes)
    assert result["missing"] == []
    assert result["pose"] <= POSE_TOL, result
    assert result["jacobian"] <= JAC_TOL, result
    return robot, mjm


# ---------------------------------------------------------------------- orientations and compiler

ORIENTATIONS = {
    "quat": ('quat="0.3 -0.2 0.5 0.7"', None),
    "axisangle_nonunit": ('axisangle="1 2 -3 50"', rot([1, 2, -3], math.radians(50))),
    "euler": ('euler="10 20 30"', rot([1, 0, 0], math.radians(10)) @ rot([0, 1, 0], math.radians(20))
              @ rot([0, 0, 1], math.radians(30))),
    "xyaxes": ('xyaxes="1 1 0 0 1 1"', None),
    "zaxis": ('zaxis="1 -1 2"', None),
    "zaxis_down": ('zaxis="0 0 -1"', np.diag([1.0, -1.0, -1.0])),
}


@pytest.mark.parametrize("name", sorted(ORIENTATIONS))
def test_body_orientation_hand_derived(name):
    attr, R = ORIENTATIONS[name]
    tree = parse_mjcf(f'<mujoco><worldbody><body name="b" pos="1 2 3" {attr}/></worldbody></mujoco>')
    pose = Robot.from_tree(tree).forward_kinematics(np.zeros(0), ["b"], backend="numpy")[0]
    if R is None:  # check the defining property instead
        Rb = pose[:3, :3]
        assert np.allclose(Rb.T @ Rb, np.eye(3), atol=1e-14) and np.isclose(np.linalg.det(Rb), 1)
        if name == "quat":
            w, x, y, z = np.array([0.3, -0.2, 0.5, 0.7]) / np.linalg.norm([0.3, -0.2, 0.5, 0.7])
            axis, angle = np.array([x, y, z]) / np.linalg.norm([x, y, z]), 2 * math.acos(w)
            R = rot(axis, angle)
        elif name == "xyaxes":
            x = np.array([1, 1, 0]) / math.sqrt(2)
            y = np.array([0, 1, 1.0]) - x * (x @ [0, 1, 1])
            y /= np.linalg.norm(y)
            R = np.column_stack([x, y, np.cross(x, y)])
        else:
            assert np.allclose(Rb[:, 2], np.array([1, -1, 2]) / math.sqrt(6), atol=1e-14)
            R = Rb
    assert np.allclose(pose, T(R, (1, 2, 3)), atol=1e-14)


@needs_mujoco
@pytest.mark.parametrize("name", sorted(ORIENTATIONS))
@pytest.mark.parametrize("angle", ["degree", "radian"])
def test_orientations_vs_mujoco(name, angle):
    attr = ORIENTATIONS[name][0]
    agree_with_mujoco(with_mass(
        f'<mujoco><compiler angle="{angle}"/><worldbody><body name="b" pos="1 2 3" {attr}>'
        f'<joint name="j" axis="1 1 0" ref="0.7" range="-1 2"/><site name="s" pos="0 .1 0" {attr}/></body>'
        f'</worldbody></mujoco>'))


def test_degrees_are_the_default():
    deg = parse_mjcf('<mujoco><worldbody><body name="b" euler="0 0 90"/></worldbody></mujoco>')
    rad = parse_mjcf('<mujoco><compiler angle="radian"/><worldbody><body name="b" euler="0 0 1.5707963267948966"/>'
                     '</worldbody></mujoco>')
    a = Robot.from_tree(deg).forward_kinematics(np.zeros(0), ["b"], backend="numpy")
    b = Robot.from_tree(rad).forward_kinematics(np.zeros(0), ["b"], backend="numpy")
    assert np.allclose(a, b, atol=1e-15)
    assert np.allclose(a[0, :3, :3], rot([0, 0, 1], math.pi / 2), atol=1e-15)


@pytest.mark.parametrize("seq", ["xyz", "XYZ", "zyx", "ZYX", "xYz", "zxz"])
def test_eulerseq_hand_derived(seq):
    angles = (0.3, -0.5, 0.8)
    tree = parse_mjcf(f'<mujoco><compiler angle="radian" eulerseq="{seq}"/><worldbody>'
                      f'<body name="b" euler="{angles[0]} {angles[1]} {angles[2]}"/></worldbody></mujoco>')
    R = np.eye(3)
    for ch, a in zip(seq, angles):
        Ri = rot(np.eye(3)["xyz".index(ch.lower())], a)
        R = R @ Ri if ch.islower() else Ri @ R  # intrinsic: post-multiply; extrinsic: pre-multiply
    pose = Robot.from_tree(tree).forward_kinematics(np.zeros(0), ["b"], backend="numpy")[0]
    assert np.allclose(pose[:3, :3], R, atol=1e-15)


@needs_mujoco
@pytest.mark.parametrize("seq", ["xyz", "XYZ", "zyx", "ZYX", "xYz", "zxz"])
def test_eulerseq_vs_mujoco(seq):
    agree_with_mujoco(with_mass(
        f'<mujoco><compiler eulerseq="{seq}"/><worldbody><body name="b" euler="10 -40 70">'
        f'<joint name="j"/><body name="c" pos="0 0 1" euler="-20 30 5"><joint name="k" axis="1 0 0"/>'
        f'</body></body></worldbody></mujoco>'))


# ---------------------------------------------------------------------- defaults

DEFAULTS = """<mujoco><default><joint axis="0 1 0" range="-30 30"/><site pos="0 0 .2"/>
  <default class="arm"><joint pos="0 0 .1" ref="10"/><site quat="0 1 0 0"/>
    <default class="wrist"><joint axis="1 0 0" type="slide" range="-.1 .2"/></default></default></default>
<worldbody><body name="a" childclass="arm"><joint name="ja"/><site name="sa"/>
  <body name="b" pos="0 0 1"><joint name="jb" class="wrist"/><site name="sb" euler="0 90 0"/>
    <body name="c" pos="0 0 1" childclass="wrist"><joint name="jc"/><site name="sc" class="main"/></body></body></body>
  <body name="d" pos="1 0 0"><joint name="jd"/></body>
</worldbody></mujoco>"""


def test_defaults_hand_derived():
    tree = parse_mjcf(DEFAULTS)
    ja, jb, jc, jd = (tree.joint(n) for n in ("ja", "jb", "jc", "jd"))
    assert ja.type == "revolute" and np.allclose(ja.axis, [0, 1, 0]) and np.allclose(ja.point, [0, 0, .1])
    assert math.isclose(ja.ref, math.radians(10)) and math.isclose(ja.upper, math.radians(30))
    # 'wrist' inherits pos and ref from 'arm' and overrides type and axis
    assert jb.type == "prismatic" and np.allclose(jb.axis, [1, 0, 0]) and np.allclose(jb.point, [0, 0, .1])
    assert jb.ref == 10.0 and (jb.lower, jb.upper) == (-0.1, 0.2)  # a slide's ref is a length
    assert jc.type == "prismatic"  # by childclass
    assert jd.type == "revolute" and np.allclose(jd.point, 0) and jd.ref == 0  # class main
    robot = Robot.from_tree(tree)
    poses = robot.forward_kinematics(robot.neutral, ["sa", "sb", "sc"], backend="numpy")
    # sa: arm's quat (half-turn about x) replaces nothing of pos: pos from main
    assert np.allclose(poses[0], T(np.diag([1.0, -1, -1]), (0, 0, .2)), atol=1e-14)
    # sb: its own euler replaces the class's quat; pos from main
    assert np.allclose(poses[1], T(rot([0, 1, 0], math.pi / 2), (0, 0, 1.2)), atol=1e-14)


@needs_mujoco
def test_defaults_vs_mujoco():
    agree_with_mujoco(with_mass(DEFAULTS))


# ---------------------------------------------------------------------- include

def test_include_resolution_and_errors(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "main.xml").write_text(
        '<mujoco><include file="sub/defaults.xml"/><worldbody><body name="base">'
        '<include file="sub/arm.xml"/></body></worldbody></mujoco>')
    (tmp_path / "sub" / "defaults.xml").write_text('<mujoco><default><joint axis="1 0 0"/></default></mujoco>')
    # arm.xml includes hand.xml: found next to arm.xml (MuJoCo looks in the main file's folder first)
    (tmp_path / "sub" / "arm.xml").write_text(
        with_mass('<mujoco><body name="arm" pos="0 0 1"><joint name="j1"/><include file="hand.xml"/></body></mujoco>'))
    (tmp_path / "sub" / "hand.xml").write_text(with_mass('<mujocoinclude><body name="hand" pos="0 0 .5">'
                                                          '<joint name="j2"/></body></mujocoinclude>'))
    tree = parse_mjcf(tmp_path / "main.xml")
    assert tree.parent_joint("hand").parent == "arm"
    assert np.allclose(tree.joint("j1").axis, [1, 0, 0])
    robot = Robot.from_file(tmp_path / "main.xml")
    assert robot.joint_names == ("j1", "j2")
    if mujoco is not None:
        agree_with_mujoco(None, path=tmp_path / "main.xml")

    # the main file's folder wins over the including file's, as in MuJoCo
    (tmp_path / "hand.xml").write_text('<mujoco><body name="other_hand"><joint name="j3"/></body></mujoco>')
    assert "other_hand" in parse_mjcf(tmp_path / "main.xml").links

    (tmp_path / "missing.xml").write_text('<mujoco>\n<worldbody>\n<include file="nope.xml"/></worldbody></mujoco>')
    with pytest.raises(MJCFError, match=r"missing\.xml:3: <include>.*nope\.xml.*not found"):
        parse_mjcf(tmp_path / "missing.xml")

    (tmp_path / "a.xml").write_text('<mujoco><include file="b.xml"/></mujoco>')
    (tmp_path / "b.xml").write_text('<mujoco>\n<include file="a.xml"/></mujoco>')
    with pytest.raises(MJCFError, match=r"b\.xml:2: <include>: include cycle: a\.xml -> b\.xml -> a\.xml"):
        parse_mjcf(tmp_path / "a.xml")


# ---------------------------------------------------------------------- frames, trees, replicate

FRAMES = """<mujoco><worldbody>
<frame pos="1 0 0" euler="0 0 90"><body name="a" pos="1 0 0"><joint name="ja"/>
  <frame pos="0 0 1" quat="0 1 0 0" childclass="x"><body name="b"><joint name="jb"/></body><site name="s"/></frame>
</body></frame>
<body name="second" pos="0 3 0"><joint name="js" type="slide" axis="0 0 1"/></body>
<replicate count="3" offset="0.5 0 0" euler="0 0 30" sep="-"><body name="r" pos="0 0 2"><joint name="jr"/>
  <site name="rs" pos="0 .1 0"/></body></replicate>
</worldbody><default><default class="x"><joint axis="1 0 0"/></default></default></mujoco>"""


def test_frames_trees_replicate_hand_derived():
    tree = parse_mjcf(FRAMES)
    assert [j.child for j in tree.joints if j.parent == "world"] == ["a", "second", "r-0", "r-1", "r-2"]
    assert np.allclose(tree.joint("jb").axis, [1, 0, 0])  # childclass of a frame
    robot = Robot.from_tree(tree)
    P = robot.forward_kinematics(np.zeros(robot.nq), ["a", "b", "s", "r-0", "r-1", "r-2", "rs-2"], backend="numpy")
    Rz = rot([0, 0, 1], math.pi / 2)
    Ta = T(Rz, (1, 0, 0)) @ T(p=(1, 0, 0))
    assert np.allclose(P[0], Ta, atol=1e-14)
    assert np.allclose(P[1], Ta @ T(np.diag([1.0, -1, -1]), (0, 0, 1)), atol=1e-14)
    assert np.allclose(P[2], P[1], atol=1e-14)
    step = T(rot([0, 0, 1], math.radians(30)), (0.5, 0, 0))
    for k in range(3):  # copy k is posed by the offset composed k times
        assert np.allclose(P[3 + k], np.linalg.matrix_power(step, k) @ T(p=(0, 0, 2)), atol=1e-14)
    assert np.allclose(P[6], P[5] @ T(p=(0, .1, 0)), atol=1e-14)


@needs_mujoco
def test_frames_trees_replicate_vs_mujoco():
    agree_with_mujoco(with_mass(FRAMES))


@needs_mujoco
def test_nested_replicate_names_vs_mujoco():
    xml = with_mass('<mujoco><worldbody><replicate count="11" offset="1 0 0" sep="_"><replicate count="2" '
                    'offset="0 1 0" euler="0 0 10"><body name="b"><joint name="j"/></body></replicate></replicate>'
                    '</worldbody></mujoco>')
    robot, mjm = agree_with_mujoco(xml)
    assert robot.frame_names[1:4] == ("b0_00", "b1_00", "b0_01") == tuple(mjm.body_names[1:4])


# ---------------------------------------------------------------------- joints

JOINTS = """<mujoco><worldbody>
<body name="base" pos="0 0 1" euler="10 20 30"><freejoint name="root"/>
  <body name="multi" pos="0.3 0 0"><joint name="h1" axis="0 0 1" pos="0 .1 0" ref="30" range="-90 90"/>
    <joint name="s1" type="slide" axis="1 2 0" ref="0.2"/><joint name="b1" type="ball" pos="0 0 .2"/>
    <body name="tip" pos="0 0 .5"><joint name="h2" axis="1 0 0"/><site name="tip_site" pos=".1 0 0"/></body>
  </body></body>
<body name="pend" pos="2 0 0"><joint name="hb" type="ball"/><body name="pend2" pos="0 0 -1">
  <joint name="slide2" type="slide" axis="0 0 -1"/></body></body>
</worldbody></mujoco>"""


def test_joint_kinds_and_coordinates():
    tree = parse_mjcf(JOINTS)
    robot = Robot.from_tree(tree)
    assert robot.joint_names == ("root", "h1", "s1", "b1", "h2", "hb", "slide2")
    assert robot.joint_types == ("floating", "revolute", "prismatic", "ball", "continuous", "ball", "prismatic")
    assert robot.nq == 7 + 1 + 1 + 4 + 1 + 4 + 1 and robot.nv == 6 + 1 + 1 + 3 + 1 + 3 + 1
    # several joints in one body: hidden nodes before the body itself
    assert tree.roles["multi/h1"] == tree.roles["multi/s1"] == "hidden" and tree.roles["multi"] == "body"
    assert "multi/h1" not in robot.frame_names and tree.roles["tip_site"] == "site"
    # neutral = MuJoCo's qpos0: the refs, and the free body's written pose (x y z qx qy qz qw)
    n = robot.neutral
    assert math.isclose(n[7], math.radians(30)) and math.isclose(n[8], 0.2)
    assert np.allclose(n[9:13], [0, 0, 0, 1])
    P = robot.forward_kinematics(n, ["base", "multi", "tip"], backend="numpy")
    Rb = rot([1, 0, 0], math.radians(10)) @ rot([0, 1, 0], math.radians(20)) @ rot([0, 0, 1], math.radians(30))
    assert np.allclose(P[0], T(Rb, (0, 0, 1)), atol=1e-14)  # the written pose at q = qpos0
    assert np.allclose(P[1], P[0] @ T(p=(0.3, 0, 0)), atol=1e-14)
    # hinge h1 at ref + 0.4: a turn of 0.4 about z through (0, .1, 0) of the body
    q = n.copy()
    q[7] += 0.4
    turn = T(p=(0, .1, 0)) @ T(rot([0, 0, 1], 0.4)) @ T(p=(0, -.1, 0))
    got = robot.forward_kinematics(q, ["multi"], backend="numpy")[0]
    assert np.allclose(got, P[0] @ T(p=(0.3, 0, 0)) @ turn, atol=1e-14)


@needs_mujoco
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_joints_vs_mujoco(seed):
    robot, mjm = agree_with_mujoco(with_mass(JOINTS), configs=6, seed=seed)
    # robot.neutral is MuJoCo's qpos0 in our coordinates
    assert np.allclose(robot.neutral, mjm.to_ours(robot, mjm.m.qpos0), atol=1e-15)


def test_free_joint_pose_is_q():
    tree = parse_mjcf('<mujoco><worldbody><frame pos="5 0 0"><body name="f" pos="1 2 3" euler="0 0 45">'
                      '<joint type="free" pos="1 1 1"/></body></frame></worldbody></mujoco>')
    robot = Robot.from_tree(tree)
    assert robot.joint_names == ("joint0",)
    assert np.allclose(robot.neutral[:3], [6, 2, 3])  # the frame composes into qpos0
    q = np.array([0.1, 0.2, 0.3, 0, 0, math.sin(0.2), math.cos(0.2)])
    assert np.allclose(robot.forward_kinematics(q, ["f"], backend="numpy")[0],
                       T(rot([0, 0, 1], 0.4), (0.1, 0.2, 0.3)), atol=1e-15)


# ---------------------------------------------------------------------- sites, names, ignored elements

SITES = """<mujoco><worldbody><site name="ws" pos="1 1 1" zaxis="0 1 0"/>
<body name="b" pos="0 0 1"><joint/><site name="b" pos="0 0 .5"/><site/>
  <site name="cap" type="capsule" size=".01" fromto="0 0 0 .2 .4 .1"/>
  <body><joint/><site name="last" pos="0 0 .3" axisangle="0 1 0 20"/></body></body>
</worldbody></mujoco>"""


def test_sites_and_generated_names():
    tree = parse_mjcf(SITES)
    assert tree.roles["ws"] == tree.roles["b#site"] == tree.roles["site2"] == "site"
    assert tree.roles["b"] == "body" and tree.roles["body2"] == "body"
    assert [j.name for j in tree.joints if j.type != "fixed"] == ["joint0", "joint1"]
    robot = Robot.from_tree(tree)
    P = robot.forward_kinematics(np.zeros(robot.nq), ["cap"], backend="numpy")[0]
    assert np.allclose(P[:3, 3], [0.1, 0.2, 1.05])
    assert np.allclose(P[:3, 2], -np.array([.2, .4, .1]) / np.linalg.norm([.2, .4, .1]))  # MuJoCo's: from 'to' to 'from'


@needs_mujoco
def test_sites_vs_mujoco():
    agree_with_mujoco(with_mass(SITES))


IGNORED = """<mujoco model="decorated"><option timestep="0.001"/><size njmax="100"/><visual><global fovy="45"/></visual>
<asset><mesh name="m" file="does_not_exist.stl"/><texture name="t" type="2d" builtin="checker" width="8" height="8"/>
  <material name="mat" texture="t"/></asset>
<worldbody><light pos="0 0 3"/><camera name="c" pos="0 0 2"/><geom type="plane" size="1 1 .1"/>
<body name="b"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><geom type="mesh" mesh="m"/>
  <joint name="j" damping="1" armature=".1"/><camera name="cb"/></body></worldbody>
<tendon><fixed name="t"><joint joint="j" coef="1"/></fixed></tendon><actuator><motor joint="j"/></actuator>
<sensor><jointpos joint="j"/></sensor><equality/><contact/><keyframe><key qpos="0.3"/></keyframe></mujoco>"""


def test_geometry_actuators_physics_are_ignored():
    robot = Robot.from_mjcf(IGNORED)
    assert robot.name == "decorated" and robot.joint_names == ("j",) and robot.frame_names == ("world", "b")


# ---------------------------------------------------------------------- bad input

BAD = {
    "malformed": ("<mujoco><worldbody>\n<body name='a'></worldbody></mujoco>", r"<string>: malformed XML: .*line 2"),
    "root": ("<robot name='x'/>", r"<string>:1: <robot.*root element must be <mujoco>"),
    "joint_type": ("<mujoco><worldbody>\n<body><joint name='j' type='screw'/></body></worldbody></mujoco>",
                   r"<string>:2: <joint name='j'>: unknown joint type 'screw'"),
    "class": ("<mujoco><worldbody>\n\n<body><joint class='nope'/></body></worldbody></mujoco>",
              r"<string>:3: <joint>: class 'nope' is not defined"),
    "childclass": ("<mujoco><worldbody>\n<body name='b' childclass='nope'/></worldbody></mujoco>",
                   r"<string>:2: <body name='b'>: class 'nope' is not defined"),
    "zero_axis": ("<mujoco><worldbody><body>\n<joint name='j' axis='0 0 0'/></body></worldbody></mujoco>",
                  r"<string>:2: <joint name='j'>: a hinge joint needs a non-zero axis"),
    "zero_quat": ("<mujoco><worldbody>\n<body name='b' quat='0 0 0 0'/></worldbody></mujoco>",
                  r"<string>:2: <body name='b'>: quat '0 0 0 0' is zero"),
    "short_quat": ("<mujoco><worldbody>\n<body name='b' quat='1 0 0'/></worldbody></mujoco>",
                   r"<string>:2: <body name='b'> quat: expected 4 numbers"),
    "xyaxes": ("<mujoco><worldbody>\n<body name='b' xyaxes='1 0 0 2 0 0'/></worldbody></mujoco>",
               r"<string>:2: <body name='b'>: xyaxes '1 0 0 2 0 0' is degenerate"),
    "two_orientations": ("<mujoco><worldbody>\n<body name='b' quat='1 0 0 0' euler='0 0 1'/></worldbody></mujoco>",
                         r"<string>:2: <body name='b'>: has more than one orientation"),
    "nan": ("<mujoco><worldbody>\n<body name='b' pos='0 nan 0'/></worldbody></mujoco>",
            r"<string>:2: <body name='b'> pos: non-finite"),
    "overflow": ("<mujoco><worldbody>\n<body name='b' pos='0 1e308 0'/></worldbody></mujoco>",
                 r"<string>:2: <body name='b'> pos: .*overflow"),
    "free_nested": ("<mujoco><worldbody><body><body name='c'>\n<freejoint/></body></body></worldbody></mujoco>",
                    r"<string>:2: <freejoint>: a free joint can only be used on a child of the world"),
    "world_joint": ("<mujoco><worldbody>\n<joint/></worldbody></mujoco>", r"<string>:2: <joint>: the world body"),
    "duplicate": ("<mujoco><worldbody><body name='a'/>\n<body name='a'/></worldbody></mujoco>",
                  r"<string>:2: <body name='a'>: body name 'a' is used twice"),
    "doctype": ('<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY x "y">]><mujoco/>', r"DOCTYPE"),
    "external_entity": ('<!DOCTYPE m [<!ENTITY x SYSTEM "file:///etc/passwd">]><mujoco>&x;</mujoco>', r"DOCTYPE"),
    "composite": ("<mujoco><worldbody>\n<composite type='grid' count='2 2 1'/></worldbody></mujoco>",
                  r"<string>:2: <composite>: <composite> is not supported"),
    "replicate_count": ("<mujoco><worldbody>\n<replicate count='0'/></worldbody></mujoco>",
                        r"<string>:2: <replicate>: count must be a positive integer"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_file_element_line(case):
    text, pattern = BAD[case]
    with pytest.raises(MJCFError, match=pattern) as info:
        parse_mjcf(text)
    assert isinstance(info.value, FileFormatError) and isinstance(info.value, ValueError)


def test_bad_file_is_named(tmp_path):
    path = tmp_path / "robot.xml"
    path.write_text("<mujoco><worldbody>\n<body><joint type='wobble'/></body></worldbody></mujoco>")
    with pytest.raises(MJCFError, match=rf"{re.escape(str(path))}:2: <joint>"):
        Robot.from_file(path)
    with pytest.raises(MJCFError, match="no such file"):
        parse_mjcf(tmp_path / "absent.xml")


# ---------------------------------------------------------------------- the corpus sweep's peer attribution


@needs_mujoco
def test_pinocchio_root_placement_defect_is_attributed(tmp_path):
    """A top-level body without a joint, posed: Pinocchio 4.1 drops its placement;
    the sweep must say so rather than report a bare numeric error."""
    pytest.importorskip("pinocchio")
    from finite_screw.validation.corpus import attribute, categories, pinocchio_mjcf

    path = tmp_path / "posed.xml"
    path.write_text(with_mass('<mujoco><worldbody><body name="base" pos="0.5 0 1" euler="0 0 40">'
                              '<body name="link" pos="0 0 .3"><joint name="j" axis="0 1 0"/></body></body>'
                              '</worldbody></mujoco>'))
    mjm = MujocoModel(path)
    rng = np.random.default_rng(0)
    result = pinocchio_mjcf(path, mjm, [mjm.m.qpos0.copy()] + [mjm.random_qpos(rng) for _ in range(3)])
    assert result["status"] == "ok"
    if "root placement lost" not in result["convention"]:
        assert result["pose"] <= POSE_TOL  # a Pinocchio that keeps the placement agrees outright
        assert attribute(result, []) is None
    else:
        assert categories(result) == ["root placement lost"]
        assert "root placement lost" in attribute(result, [])


@needs_mujoco
def test_feature_probes_agree_for_us(tmp_path):
    """The sweep's one-feature probes (each pins a peer defect on its feature) agree for us."""
    from finite_screw.validation.corpus import PROBES, probe_rows

    rows = probe_rows(tmp_path, 3, np.random.default_rng(0))
    assert [r["feature"] for r in rows] == list(PROBES)
    assert all(r["finite_screw"] == "agrees" for r in rows), rows
