"""The SDF reader (finite_screw.io.sdf): frames, joints and bad input.

Drake's parser is the reference where pydrake is installed (link poses at
random joint values); poses derived by hand (4x4 products) otherwise. The
numpy evaluator throughout: ball joints and hidden nodes are not yet in the
compiled evaluators.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw.errors import FileFormatError, SDFError, SDFWarning
from finite_screw.io.sdf import parse_sdf

try:
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
except ImportError:  # pragma: no cover
    Parser = None

needs_drake = pytest.mark.skipif(Parser is None, reason="drake is not installed")


@needs_drake
def test_sdf_corpus_agrees_with_drake():
    """The SDF corpus (the drake wheel's models, robots/sdf/, example-robot-data's
    cassie), link poses at random q. Cassie's loops and gearboxes are beyond
    Drake's parser (it refuses them), so those rows are Drake's refusals."""
    from finite_screw.validation.corpus import POSE_TOL, sdf_files, sdf_rows

    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SDFWarning)  # robots/sdf/relative_to_in_1_6.sdf warns by design
        rows = [r for path in sdf_files() for r in sdf_rows(path, 3, rng)]
    assert sum(r["file"].startswith("robots/sdf/") for r in rows) >= 8
    assert sum(r["file"].startswith("pydrake/") for r in rows) >= 8
    for r in rows:
        if "cassie" in r["file"]:
            assert r["status"] == "not parsed by Drake" and ("loops" in r["reason"] or "gearbox" in r["reason"]), r
        else:
            assert r["status"] == "agrees" and r["pose"] <= POSE_TOL, r

INERTIAL = "<inertial><mass>1</mass></inertial>"

MODEL = f"""<?xml version="1.0"?><sdf version="1.9"><model name="m"><pose>0.1 0.2 0.3 0 0 0.5</pose>
<link name="base"><pose>0 0 1 0.1 0 0</pose>{INERTIAL}</link>
<frame name="F" attached_to="base"><pose>0 1 0 0 0 1.2</pose></frame>
<link name="l1"><pose relative_to="F">0.5 0 0 0 0.3 0</pose>{INERTIAL}</link>
<joint name="j1" type="revolute"><parent>base</parent><child>l1</child><pose>0 0.1 0 0 0 0</pose>
  <axis><xyz expressed_in="F">1 1 0</xyz><limit><lower>-1</lower><upper>1</upper></limit></axis></joint>
<link name="l2"><pose relative_to="j1">0 0 0.5 0 0 0</pose>{INERTIAL}</link>
<joint name="j2" type="prismatic"><parent>l1</parent><child>l2</child><axis><xyz>0 0 1</xyz></axis></joint>
<model name="inner"><pose relative_to="l2">0 0 0.2 0 0 0</pose><link name="a"><pose>0.1 0 0 0 0 0</pose>{INERTIAL}</link></model>
<joint name="j3" type="continuous"><parent>l2</parent><child>inner::a</child><pose relative_to="__model__">0 0 0 0 0 0</pose>
  <axis><xyz>0 1 0</xyz></axis></joint>
<link name="l4"><pose degrees="true">1 1 1 0 0 30</pose>{INERTIAL}</link>
<joint name="j4" type="ball"><parent>inner::a</parent><child>l4</child><pose>0 0.2 0 0.3 0.4 0.5</pose></joint>
<link name="l5"><pose rotation_format="quat_xyzw">0 0 2 0 0 0.6 0.8</pose>{INERTIAL}</link>
<joint name="j5" type="universal"><parent>l4</parent><child>l5</child><axis><xyz>1 0 0</xyz></axis><axis2><xyz>0 1 0</xyz></axis2></joint>
<joint name="w" type="fixed"><parent>world</parent><child>base</child></joint>
</model></sdf>"""


def drake_poses(sdf: str, robot: Robot, q: np.ndarray) -> dict[str, np.ndarray]:
    from finite_screw.validation.corpus import drake_link_poses  # the sweep's Drake glue

    return drake_link_poses(sdf, robot, q)


@needs_drake
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_model_agrees_with_drake(seed):
    robot = Robot.from_sdf(MODEL)
    assert robot.joint_names == ("j1", "j2", "j3", "j4", "j5", "j5::axis2")
    rng = np.random.default_rng(seed)
    q = robot.neutral.copy()
    if seed:
        q[:3] = rng.uniform(-1, 1, 3)
        q[3:7] = rng.normal(size=4)
        q[7:] = rng.uniform(-2, 2, 2)
    T = robot.forward_kinematics(q, backend="numpy")
    for name, X in drake_poses(MODEL, robot, q).items():
        assert np.abs(T[robot.frame_index(name)] - X).max() < 1e-12, name


def rpy(r, p, y):
    from finite_screw.io.urdf import rpy_to_matrix

    return rpy_to_matrix([r, p, y])


def T(R=np.eye(3), p=(0, 0, 0)):
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, p
    return M


def rot(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_frames_hand_derived():
    robot = Robot.from_sdf(MODEL)
    P = robot.forward_kinematics(robot.neutral, ["base", "l1", "l2"], backend="numpy")
    model = T(rpy(0, 0, 0.5), (0.1, 0.2, 0.3))
    base = model @ T(rpy(0.1, 0, 0), (0, 0, 1))
    F = base @ T(rpy(0, 0, 1.2), (0, 1, 0))
    l1 = F @ T(rpy(0, 0.3, 0), (0.5, 0, 0))
    assert np.allclose(P[0], base, atol=1e-14) and np.allclose(P[1], l1, atol=1e-14)
    assert np.allclose(P[2], l1 @ T(p=(0, 0.1, 0)) @ T(p=(0, 0, 0.5)), atol=1e-14)  # relative_to a joint
    # j1 turns l1 about the axis (1 1 0) of F, through the joint's origin (0 .1 0) in l1
    q = robot.neutral.copy()
    q[0] = 0.7
    axis_w = F[:3, :3] @ np.array([1, 1, 0]) / math.sqrt(2)
    o = l1 @ np.array([0, 0.1, 0, 1])
    turn = T(p=o[:3]) @ T(rot(axis_w, 0.7)) @ T(p=-o[:3])
    assert np.allclose(robot.forward_kinematics(q, ["l1"], backend="numpy")[0], turn @ l1, atol=1e-14)


def test_old_version_implicit_frames():
    sdf = f"""<sdf version="1.6"><model name="old"><pose>0 0 1 0 0 1.5707963267948966</pose>
    <link name="a">{INERTIAL}</link><link name="b"><pose>1 0 0 0 0 0</pose>{INERTIAL}</link>
    <joint name="j" type="revolute"><parent>a</parent><child>b</child><pose>0 0 0 0 1.5707963267948966 0</pose>
      <axis><xyz>0 0 1</xyz><use_parent_model_frame>true</use_parent_model_frame></axis></joint></model></sdf>"""
    tree = parse_sdf(sdf)
    j = tree.joint("j")
    # model frame z expressed in b (b is the model frame's axes): z; not the joint frame's z (which is x)
    assert np.allclose(j.axis, [0, 0, 1], atol=1e-15)
    assert j.type == "continuous"  # a revolute without <limit>: SDFormat's default limits are +-1e16
    tree2 = parse_sdf(sdf.replace("<use_parent_model_frame>true", "<use_parent_model_frame>false"))
    assert np.allclose(tree2.joint("j").axis, [1, 0, 0], atol=1e-15)  # the joint frame's z, in b


def test_default_limits_mean_unlimited_and_world_model():
    sdf = f"""<sdf version="1.9"><world name="w"><model name="x"><link name="a">{INERTIAL}</link></model>
    <model name="y"><link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>
    <joint name="j" type="revolute"><parent>a</parent><child>b</child><axis><xyz>0 0 1</xyz>
    <limit><lower>-1e16</lower><upper>1e16</upper></limit></axis></joint></model></world></sdf>"""
    with pytest.raises(SDFError, match="holds 2 models"):
        parse_sdf(sdf)
    j = parse_sdf(sdf, model="y").joint("j")
    assert (j.type, j.lower, j.upper) == ("continuous", -math.inf, math.inf)


BAD = {
    "malformed": ("<sdf version='1.9'><model name='m'>\n<link name='a'></model></sdf>", r"malformed XML.*line 2"),
    "root": ("<robot name='r'/>", r"root element must be <sdf>"),
    "type": ("<sdf version='1.9'><model name='m'><link name='a'/><link name='b'/>\n<joint name='j' type='hinge'>"
             "<parent>a</parent><child>b</child></joint></model></sdf>", r"<string>:2: <joint name='j'>: unknown joint type 'hinge'"),
    "frame": ("<sdf version='1.9'><model name='m'>\n<link name='a'><pose relative_to='nope'/></link></model></sdf>",
              r"<string>:2: <link name='a'>: frame 'nope' is not defined"),
    "zero_axis": ("<sdf version='1.9'><model name='m'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
                  "<parent>a</parent><child>b</child><axis>\n<xyz>0 0 0</xyz></axis></joint></model></sdf>",
                  r"<string>:2: <xyz>: the axis '0 0 0' is zero"),
    "no_model": ("<sdf version='1.9'/>", r"has no <model>"),
    "missing_model": ("<sdf version='1.9'><model name='m'><link name='a'/></model></sdf>", r"unknown model 'x'"),
    "doctype": ('<!DOCTYPE s [<!ENTITY e "x">]><sdf version="1.9"/>', r"DOCTYPE"),
    "cycle": ("<sdf version='1.9'><model name='m'><link name='a'/><link name='b'/>"
              "<joint name='j' type='fixed'><parent>a</parent><child>b</child></joint>"
              "<joint name='k' type='fixed'><parent>b</parent><child>a</child></joint></model></sdf>", r"cycle"),
    "overflow": ("<sdf version='1.9'><model name='m'>\n<link name='a'><pose>1e308 0 0 0 0 0</pose></link></model></sdf>",
                 r"<string>:2: <pose>.*overflow"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input(case):
    text, pattern = BAD[case]
    with pytest.raises(SDFError, match=pattern) as info:
        parse_sdf(text, model="x" if case == "missing_model" else None)
    assert isinstance(info.value, FileFormatError) and isinstance(info.value, ValueError)


def test_from_file_picks_sdf(tmp_path):
    path = tmp_path / "m.sdf"
    path.write_text(MODEL)
    assert Robot.from_file(path).joint_names[0] == "j1"


RATES_SDF = f"""<sdf version="1.9"><model name="m"><link name="a">{INERTIAL}</link>
<link name="b">{INERTIAL}</link><link name="c">{INERTIAL}</link><link name="d">{INERTIAL}</link>
<joint name="j" type="revolute"><parent>a</parent><child>b</child><axis><xyz>0 0 1</xyz>
<limit><lower>-1</lower><upper>1</upper><velocity>2.5</velocity><effort>40</effort></limit></axis></joint>
<joint name="k" type="prismatic"><parent>b</parent><child>c</child><axis><xyz>1 0 0</xyz>
<limit><lower>0</lower><upper>0.2</upper><velocity>-1</velocity><effort>-1</effort></limit></axis></joint>
<joint name="u" type="universal"><parent>c</parent><child>d</child>
<axis><xyz>0 0 1</xyz><limit><velocity>1.5</velocity></limit></axis>
<axis2><xyz>0 1 0</xyz><limit><effort>7</effort></limit></axis2></joint></model></sdf>"""


def test_velocity_and_effort_limits():
    """``<limit><velocity>/<effort>`` per axis; SDFormat's -1 (any negative) means none."""
    tree = parse_sdf(RATES_SDF)
    got = {j.name: (j.velocity, j.effort) for j in tree.joints if j.type != "fixed"}
    assert got == {"j": (2.5, 40.0), "k": (None, None), "u": (1.5, None), "u::axis2": (None, 7.0)}
    robot = Robot.from_sdf(RATES_SDF)
    assert [(j.name, j.velocity, j.effort) for j in robot.joints][:2] == [("j", 2.5, 40.0), ("k", None, None)]


@needs_drake
def test_velocity_limits_agree_with_drake():
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(RATES_SDF, "sdf")
    plant.Finalize()
    tree = parse_sdf(RATES_SDF)
    for name in ("j", "k"):
        drake_v = plant.GetJointByName(name).velocity_upper_limits()[0]
        ours = tree.joint(name).velocity
        assert (ours if ours is not None else math.inf) == drake_v, name


def test_bad_velocity_limit_names_the_line():
    text = RATES_SDF.replace("<velocity>2.5</velocity>", "\n<velocity>fast</velocity>")
    with pytest.raises(SDFError, match=r"<string>:\d+: <velocity>"):
        parse_sdf(text)
