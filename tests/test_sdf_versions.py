"""The SDF reader's per-version rules, defaults, limits and leniency (issue #24, docs/sdf.md).

Each file is written for the test; the expected poses are derived by hand as
4x4 products (``robot_utils``: Rodrigues' formula, fixed-axis rpy) and, where
pydrake is installed, checked against Drake's own SDF parser to 1e-12.

Numbered as the issue's defects: 1 (SDFormat 1.4 axes in the parent model
frame), 1b (partially flattened names), 2 (DBL_MAX limits), 3 (``<axis>``
without ``<xyz>``), 5 (``relative_to`` in a 1.6 file), 6 (a stray character
after a number). 4, the screw joint, is tests/test_screw_joint.py.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from robot_utils import homogeneous as T
from robot_utils import rodrigues, rpy_matrix

from finite_screw import Robot
from finite_screw.errors import SDFError, SDFWarning
from finite_screw.io.sdf import parse_sdf

try:
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
except ImportError:  # pragma: no cover
    Parser = None

needs_drake = pytest.mark.skipif(Parser is None, reason="drake is not installed")
I = "<inertial><mass>1</mass></inertial>"  # noqa: E741
HALF_PI = "1.5707963267948966"


def drake_poses(sdf: str, robot: Robot, q: np.ndarray) -> dict[str, np.ndarray]:
    """Drake's world pose of each of our frames at our q (1-DoF joints by name;
    a scoped link ``inner::a`` is body ``a`` of instance ``<model>::inner``)."""
    plant = MultibodyPlant(0.0)
    instances = Parser(plant).AddModelsFromString(sdf, "sdf")
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    by_name = {plant.GetModelInstanceName(i): i for i in instances}
    x = plant.GetPositions(ctx)  # free bodies (links no joint moves) stay at their default pose
    for j in robot.joints:
        x[plant.GetJointByName(j.name.split("::")[-1]).position_start()] = q[j.q_index]
    plant.SetPositions(ctx, x)
    out = {}
    for name in robot.frame_names[1:]:
        *scope, short = name.split("::")
        inst = by_name.get("::".join([robot.name] + scope)) if scope else by_name[robot.name]
        if inst is None:  # a partially flattened name: a body of the enclosing model
            inst, short = by_name[robot.name], name
        out[name] = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(short, inst)).GetAsMatrix4()
    return out


def assert_drake_agrees(sdf: str, seeds=(0, 1, 2)):
    robot = Robot.from_sdf(sdf)
    for seed in seeds:
        q = np.random.default_rng(seed).uniform(-2, 2, robot.nq) if seed else robot.neutral.copy()
        P = robot.forward_kinematics(q, backend="numpy")
        for name, X in drake_poses(sdf, robot, q).items():
            assert np.abs(P[robot.frame_index(name)] - X).max() < 1e-12, (name, seed)


def turn_about(axis_w, point_w, angle):
    """The world motion: a turn by ``angle`` about the line through ``point_w`` along ``axis_w``."""
    return T(p=point_w) @ T(rodrigues(axis_w, angle)) @ T(p=-np.asarray(point_w))


# ---------------------------------------------------------------------- 1: SDFormat 1.4 axes

def wheels(version: str, extra: str = "") -> str:
    """A Gazebo-style two-wheeled robot whose wheel joint frames are rotated."""
    return f"""<sdf version="{version}"><model name="diff"><pose>1 2 0 0 0 0.6</pose>
<link name="chassis"><pose>0 0 0.2 0 0 0</pose>{I}</link>
<link name="left"><pose>0 0.3 0.1 0 {HALF_PI} {HALF_PI}</pose>{I}</link>
<link name="right"><pose>0 -0.3 0.1 0 {HALF_PI} {HALF_PI}</pose>{I}</link>
<joint name="fix" type="fixed"><parent>world</parent><child>chassis</child></joint>
<joint name="left_wheel" type="revolute"><parent>chassis</parent><child>left</child><pose>0 0 0.05 0.4 0 0</pose>
  <axis><xyz>0 1 0</xyz>{extra}</axis></joint>
<joint name="right_wheel" type="revolute"><parent>chassis</parent><child>right</child>
  <axis><xyz>0 1 0</xyz>{extra}</axis></joint></model></sdf>"""


def test_1_sdf14_axes_are_in_the_parent_model_frame():
    """1.4: y of the model frame, whatever the joint frame; hand-derived world poses."""
    robot = Robot.from_sdf(wheels("1.4"))
    model = T(rpy_matrix([0, 0, 0.6]), [1, 2, 0])
    left0 = model @ T(rpy_matrix([0, math.pi / 2, math.pi / 2]), [0, 0.3, 0.1])
    right0 = model @ T(rpy_matrix([0, math.pi / 2, math.pi / 2]), [0, -0.3, 0.1])
    axis_w = model[:3, :3] @ [0, 1, 0]
    q = np.array([0.8, -1.3])
    P = robot.forward_kinematics(q, ["left", "right"], backend="numpy")
    joint_left = left0 @ T(rpy_matrix([0.4, 0, 0]), [0, 0, 0.05])
    assert np.abs(P[0] - turn_about(axis_w, joint_left[:3, 3], 0.8) @ left0).max() < 1e-14
    assert np.abs(P[1] - turn_about(axis_w, right0[:3, 3], -1.3) @ right0).max() < 1e-14
    # 1.5 reads the same text in the joint frame: a different motion.
    P15 = Robot.from_sdf(wheels("1.5")).forward_kinematics(q, ["left"], backend="numpy")
    axis15 = joint_left[:3, :3] @ [0, 1, 0]
    assert np.abs(P15[0] - turn_about(axis15, joint_left[:3, 3], 0.8) @ left0).max() < 1e-14
    assert np.abs(P15[0] - P[0]).max() > 0.1


@needs_drake
@pytest.mark.parametrize("version, extra", [
    ("1.4", ""), ("1.5", ""), ("1.6", ""), ("1.5", "<use_parent_model_frame>true</use_parent_model_frame>"),
    ("1.6", "<use_parent_model_frame>false</use_parent_model_frame>"), ("1.7", ""), ("1.9", "")])
def test_1_version_axis_rules_agree_with_drake(version, extra):
    assert_drake_agrees(wheels(version, extra))


def test_1_use_parent_model_frame_by_version():
    q = np.array([0.7, 0.0])
    upm = "<use_parent_model_frame>true</use_parent_model_frame>"
    in_model = Robot.from_sdf(wheels("1.4")).forward_kinematics(q, ["left"], backend="numpy")
    in_joint = Robot.from_sdf(wheels("1.9")).forward_kinematics(q, ["left"], backend="numpy")
    assert np.allclose(Robot.from_sdf(wheels("1.5", upm)).forward_kinematics(q, ["left"], backend="numpy"),
                       in_model, rtol=0, atol=1e-15)
    with pytest.warns(SDFWarning, match=r"<string>:\d+: <use_parent_model_frame>: .*removed in SDFormat 1.7"):
        P = Robot.from_sdf(wheels("1.7", upm)).forward_kinematics(q, ["left"], backend="numpy")
    assert np.allclose(P, in_joint, rtol=0, atol=1e-15)  # ignored from 1.7, as libsdformat does
    with pytest.warns(SDFWarning, match=r"use_parent_model_frame needs SDFormat 1.5"):  # newer than 1.4: read
        P = Robot.from_sdf(wheels("1.4", upm.replace("true", "false"))).forward_kinematics(q, ["left"],
                                                                                            backend="numpy")
    assert np.allclose(P, in_joint, rtol=0, atol=1e-15)


def test_1_expressed_in():
    sdf = wheels("1.9").replace("<axis><xyz>0 1 0</xyz>", "<axis><xyz expressed_in='__model__'>0 1 0</xyz>", 1)
    q = np.array([0.7, 0.0])
    ours = Robot.from_sdf(sdf).forward_kinematics(q, ["left"], backend="numpy")
    assert np.allclose(ours, Robot.from_sdf(wheels("1.4")).forward_kinematics(q, ["left"], backend="numpy"),
                       rtol=0, atol=1e-15)


# ---------------------------------------------------------------------- 1b: partially flattened names
# Drake 1.51 resolves a joint's or a frame's ``M1::L1`` as body L1 of a model
# instance ``M1`` (which flattening removed) and refuses the file, so the
# flattened link here is moved by no joint (welded at its pose; Drake: a free
# body at its default pose). The nested models carry the joints.

FLAT = f"""<sdf version="1.7"><model name="top"><pose>1 0 0 0 0 0.3</pose>
<link name="base">{I}</link>
<joint name="fix" type="fixed"><parent>world</parent><child>base</child></joint>
<frame name="M1::__model__"><pose relative_to="__model__">0 9 0 0 0 0.5</pose></frame>
<link name="M1::L1"><pose relative_to="M1::__model__">0 0 4 0 0 0</pose>{I}</link>
<model name="M1::M2"><link name="L">{I}</link><link name="K"><pose>0 0 1 0 0 0</pose>{I}</link>
  <joint name="jk" type="revolute"><parent>L</parent><child>K</child><axis><xyz>0 1 0</xyz></axis></joint></model>
<model name="M1::M3"><pose relative_to="M1::__model__">0 0 2 0 0 0</pose><link name="L">{I}</link>
  <link name="K"><pose>0 1 0 0 0 0</pose>{I}</link>
  <joint name="jm" type="prismatic"><parent>L</parent><child>K</child><axis><xyz>0 0 1</xyz></axis></joint></model>
</model></sdf>"""


def test_1b_partially_flattened_names_hand_derived():
    robot = Robot.from_sdf(FLAT)
    P = {n: X for n, X in zip(robot.frame_names, robot.forward_kinematics(robot.neutral, backend="numpy"))}
    model = T(rpy_matrix([0, 0, 0.3]), [1, 0, 0])
    m1 = model @ T(rpy_matrix([0, 0, 0.5]), [0, 9, 0])
    assert np.abs(P["M1::L1"] - m1 @ T(p=[0, 0, 4])).max() < 1e-14
    assert np.abs(P["M1::M3::L"] - m1 @ T(p=[0, 0, 2])).max() < 1e-14
    # A nested model without <pose> sits at the enclosing model's frame: Drake's
    # reading (checked below), which is not at M1::__model__.
    assert np.abs(P["M1::M2::L"] - model).max() < 1e-14


@needs_drake
def test_1b_partially_flattened_names_agree_with_drake():
    assert_drake_agrees(FLAT)


# ---------------------------------------------------------------------- 2: DBL_MAX limits

def one_joint(axis: str, version: str = "1.9", jtype: str = "revolute", pose: str = "0 0 0 0.3 0.2 0.1") -> str:
    return f"""<sdf version="{version}"><model name="m"><link name="a">{I}</link><link name="b"><pose>1 0 0 0 0 0</pose>{I}</link>
<joint name="fix" type="fixed"><parent>world</parent><child>a</child></joint>
<joint name="j" type="{jtype}"><parent>a</parent><child>b</child><pose>{pose}</pose>
{axis}</joint></model></sdf>"""


@pytest.mark.parametrize("lo, hi", [("-1.79769e+308", "1.79769e+308"), ("-1.7976931348623157e+308", "1e16"),
                                    ("-1e17", "1e300"), ("-inf", "inf")])
def test_2_limits_beyond_1e16_are_unlimited(lo, hi):
    sdf = one_joint(f"<axis><xyz>0 0 1</xyz><limit><lower>{lo}</lower><upper>{hi}</upper></limit></axis>")
    j = parse_sdf(sdf).joint("j")
    assert (j.type, j.lower, j.upper) == ("continuous", -math.inf, math.inf)
    robot = Robot.from_sdf(sdf)
    assert (robot.lower[0], robot.upper[0]) == (-math.inf, math.inf)
    p = one_joint(f"<axis><xyz>0 0 1</xyz><limit><lower>{lo}</lower><upper>{hi}</upper></limit></axis>",
                  jtype="prismatic")
    assert (parse_sdf(p).joint("j").lower, parse_sdf(p).joint("j").upper) == (-math.inf, math.inf)


def test_2_finite_limits_kept_and_bad_values_refused():
    j = parse_sdf(one_joint("<axis><xyz>0 0 1</xyz><limit><lower>-1.5</lower><upper>9e15</upper></limit></axis>"))
    assert (j.joint("j").type, j.joint("j").lower, j.joint("j").upper) == ("revolute", -1.5, 9e15)
    with pytest.raises(SDFError, match=r"<string>:\d+: <lower>: 'nan' is not a finite number"):
        parse_sdf(one_joint("<axis><xyz>0 0 1</xyz><limit><lower>nan</lower></limit></axis>"))
    for bad in ("1e308 0 0", "inf 0 0", "nan 0 1"):  # poses and axes: overflows and non-finite stay refused
        with pytest.raises(SDFError, match=r"<pose>"):
            parse_sdf(one_joint("<axis><xyz>0 0 1</xyz></axis>", pose=f"{bad} 0 0 0"))
        with pytest.raises(SDFError, match=r"<xyz>"):
            parse_sdf(one_joint(f"<axis><xyz>{bad}</xyz></axis>"))


@needs_drake
def test_2_dbl_max_limits_agree_with_drake():
    assert_drake_agrees(one_joint("<axis><xyz>0 0 1</xyz><limit><lower>-1.79769e+308</lower>"
                                  "<upper>1.79769e+308</upper></limit></axis>"))


# ---------------------------------------------------------------------- 3: <axis> without <xyz>

@pytest.mark.parametrize("axis", ["<axis/>", "<axis><limit><lower>-1</lower><upper>1</upper></limit></axis>"])
def test_3_axis_without_xyz_is_0_0_1(axis):
    sdf = one_joint(axis)
    j = parse_sdf(sdf).joint("j")
    # the joint frame's z (rpy 0.3 0.2 0.1 relative to b), in b's coordinates
    assert np.allclose(j.axis, rpy_matrix([0.3, 0.2, 0.1]) @ [0, 0, 1], rtol=0, atol=1e-15)
    robot = Robot.from_sdf(sdf)
    q = np.array([0.9])
    b0 = T(p=[1, 0, 0])
    joint = b0 @ T(rpy_matrix([0.3, 0.2, 0.1]))
    expected = turn_about(joint[:3, :3] @ [0, 0, 1], joint[:3, 3], 0.9) @ b0
    assert np.abs(robot.forward_kinematics(q, ["b"], backend="numpy")[0] - expected).max() < 1e-14


def test_3_missing_axis_still_refused():
    with pytest.raises(SDFError, match=r"<joint name='j'>: a revolute joint needs <axis>"):
        parse_sdf(one_joint(""))


@needs_drake
def test_3_axis_without_xyz_agrees_with_drake():
    assert_drake_agrees(one_joint("<axis/>"))


# ---------------------------------------------------------------------- 5: relative_to in a 1.6 file

OLD_RELATIVE = f"""<sdf version="1.6"><model name="m"><pose>0 0 1 0 0 0.4</pose>
<link name="a">{I}</link>
<joint name="fix" type="fixed"><parent>world</parent><child>a</child></joint>
<link name="b"><pose relative_to="a">1 0 0 0 0.5 0</pose>{I}</link>
<joint name="j" type="revolute"><parent>a</parent><child>b</child><pose relative_to="a">0.5 0 0 0 0 0</pose>
  <axis><xyz>0 0 1</xyz></axis></joint>
<link name="c"><pose relative_to="j">0 0 0.3 0 0 0</pose>{I}</link>
<joint name="k" type="prismatic"><parent>b</parent><child>c</child><axis><xyz>1 0 0</xyz></axis></joint>
</model></sdf>"""


def test_5_relative_to_in_16_warns_and_reads_by_the_newest_rules():
    with pytest.warns(SDFWarning) as record:
        robot = Robot.from_sdf(OLD_RELATIVE)
    assert sorted(str(w.message).split(": relative_to")[0] for w in record) == [  # one per pose that uses it
        f"<string>:{n}: <pose>" for n in (4, 5, 7)]
    assert all("relative_to needs SDFormat 1.7 or later (the file declares 1.6)" in str(w.message) for w in record)
    a = T(rpy_matrix([0, 0, 0.4]), [0, 0, 1])
    b = a @ T(rpy_matrix([0, 0.5, 0]), [1, 0, 0])
    j = a @ T(p=[0.5, 0, 0])  # the joint's pose, relative to a, not its child b
    c = j @ T(p=[0, 0, 0.3])
    P = robot.forward_kinematics(robot.neutral, ["b", "c"], backend="numpy")
    assert np.abs(P[0] - b).max() < 1e-14 and np.abs(P[1] - c).max() < 1e-14
    q = np.array([0.6, 0.0])
    axis_w = j[:3, :3] @ [0, 0, 1]  # a 1.6 axis: the joint frame
    assert np.abs(robot.forward_kinematics(q, ["b"], backend="numpy")[0] - turn_about(axis_w, j[:3, 3], 0.6) @ b
                  ).max() < 1e-14


@needs_drake
def test_5_relative_to_in_16_agrees_with_drake():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SDFWarning)
        assert_drake_agrees(OLD_RELATIVE)


def test_5_no_warning_in_17():
    with warnings.catch_warnings():
        warnings.simplefilter("error", SDFWarning)
        Robot.from_sdf(OLD_RELATIVE.replace('version="1.6"', 'version="1.7"'))


# ---------------------------------------------------------------------- 6: stray characters

def stray(limit: str, dynamics: str = "") -> str:
    return one_joint(f"<axis><xyz>0 0 1</xyz><limit>{limit}</limit><dynamics>{dynamics}</dynamics></axis>")


def test_6_stray_character_after_a_rate_warns_and_reads_the_number():
    sdf = stray('<lower>-2.96</lower><upper>2.96</upper>\n<velocity>2.356194490192345"</velocity><effort>176x</effort>')
    with pytest.warns(SDFWarning) as record:
        j = parse_sdf(sdf).joint("j")
    assert [str(w.message) for w in record] == [
        "<string>:5: <velocity>: '2.356194490192345\"': read as 2.356194490192345, ignoring '\"' (as libsdformat does)",
        "<string>:5: <effort>: '176x': read as 176.0, ignoring 'x' (as libsdformat does)"]
    assert (j.velocity, j.effort) == (2.356194490192345, 176.0)


def test_6_stray_character_where_kinematics_uses_the_value_is_refused():
    for limit in ('<lower>-2.96"</lower>', '<upper>1x</upper>'):
        with pytest.raises(SDFError, match=r"<string>:\d+: <(lower|upper)>: .* is not a number"):
            parse_sdf(stray(limit))
    with pytest.raises(SDFError, match=r"<xyz>: .* is not a list of numbers"):
        parse_sdf(one_joint('<axis><xyz>0 0 1"</xyz></axis>'))
    with pytest.raises(SDFError, match=r"<pose>: .* is not a list of numbers"):
        parse_sdf(one_joint("<axis/>", pose='0 0 0 0 0 1"'))
    with pytest.raises(SDFError, match=r"<velocity>: 'fast' is not a number"):  # no leading number at all
        parse_sdf(stray("<velocity>fast</velocity>"))


def test_6_dynamics_is_not_read():
    with warnings.catch_warnings():
        warnings.simplefilter("error", SDFWarning)
        parse_sdf(stray("", '<damping>0.5"</damping><friction>1x</friction>'))


@needs_drake
def test_6_stray_velocity_agrees_with_drake():
    sdf = stray('<lower>-2.96</lower><upper>2.96</upper><velocity>2.356194490192345"</velocity>')
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(sdf, "sdf")
    plant.Finalize()
    with pytest.warns(SDFWarning):
        assert parse_sdf(sdf).joint("j").velocity == plant.GetJointByName("j").velocity_upper_limits()[0]
