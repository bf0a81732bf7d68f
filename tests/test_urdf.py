"""The URDF parser, against hand-computed values, bad inputs, every
example-robot-data file and Pinocchio's reading of the same files."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from finite_screw import robots
from finite_screw.errors import InvalidInputError, JointNotFoundError, NotFoundError, URDFError
from finite_screw.io.urdf import Joint, Mimic, origin_to_matrix, parse_urdf, rpy_to_matrix
from finite_screw.model import KinematicTree

PLANAR_2R = robots.test_urdf_path("planar_2r")
TREE = robots.test_urdf_path("tree_all_types")


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------


def Rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def urdf(body: str, name: str = "t") -> str:
    """A URDF document around ``body``."""
    return f'<robot name="{name}">{body}</robot>'


def links(*names: str) -> str:
    return "".join(f'<link name="{n}"/>' for n in names)


def joint(name, parent, child, type="revolute", inner=""):
    return (
        f'<joint name="{name}" type="{type}"><parent link="{parent}"/>'
        f'<child link="{child}"/>{inner}</joint>'
    )


def home_poses(model: KinematicTree) -> dict[str, np.ndarray]:
    """Every link's pose at q = 0, composing origins down the tree."""
    poses = {model.root: np.eye(4)}
    stack = [model.root]
    while stack:
        link = stack.pop()
        for j in model.child_joints(link):
            poses[j.child] = poses[link] @ j.origin
            stack.append(j.child)
    return poses


def _erd_files() -> list[Path]:
    try:
        root = robots.examples_robot_data_dir()
    except FileNotFoundError:
        return []
    return sorted(root.rglob("*.urdf"))


ERD_FILES = _erd_files()
ERD_LOADABLE = [p for p in ERD_FILES if p.name != "ur3.urdf"]
needs_erd = pytest.mark.skipif(not ERD_FILES, reason="example-robot-data is not installed")


def _id(path: Path) -> str:
    """A test id: the description package and file name."""
    return f"{path.parent.parent.name}/{path.name}"


def _erd(rel: str) -> Path:
    return robots.examples_robot_data_dir() / rel


# --------------------------------------------------------------------------
# Rotations
# --------------------------------------------------------------------------


def test_rpy_is_fixed_axis_roll_then_pitch_then_yaw():
    rng = np.random.default_rng(0)
    for roll, pitch, yaw in rng.uniform(-math.pi, math.pi, size=(50, 3)):
        expected = Rz(yaw) @ Ry(pitch) @ Rx(roll)
        np.testing.assert_allclose(rpy_to_matrix([roll, pitch, yaw]), expected, atol=1e-15)


def test_rpy_hand_cases():
    # yaw a quarter turn sends x to y; roll a quarter turn sends y to z.
    np.testing.assert_allclose(rpy_to_matrix([0, 0, math.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rpy_to_matrix([math.pi / 2, 0, 0]) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(rpy_to_matrix([0, math.pi / 2, 0]) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    # Roll first, then yaw about the *fixed* z: x stays x under roll, then goes to y.
    R = rpy_to_matrix([math.pi / 2, 0, math.pi / 2])
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(R @ [0, 1, 0], [0, 0, 1], atol=1e-15)


def test_origin_to_matrix():
    T = origin_to_matrix([1, 2, 3], [0.1, 0.2, 0.3])
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T[:3, :3], Rz(0.3) @ Ry(0.2) @ Rx(0.1), atol=1e-15)
    np.testing.assert_array_equal(T[:3, 3], [1, 2, 3])
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])


@pytest.mark.parametrize("bad", [[1, 2], [0, 0, float("nan")], "abc", [[1, 2, 3]]])
def test_rpy_rejects_bad_input(bad):
    with pytest.raises(InvalidInputError, match="rpy"):
        rpy_to_matrix(bad)


def test_urdf_model_is_a_deprecated_name_of_the_tree():
    import finite_screw.io.urdf as urdf

    assert "URDFModel" not in urdf.__all__
    with pytest.warns(DeprecationWarning, match="KinematicTree"):
        assert urdf.URDFModel is KinematicTree
    with pytest.raises(AttributeError):
        urdf.no_such_name


# --------------------------------------------------------------------------
# The hand-written URDFs
# --------------------------------------------------------------------------


def test_planar_2r():
    m = parse_urdf(PLANAR_2R)
    assert m.name == "planar_2r"
    assert m.source == str(PLANAR_2R)
    assert m.links == ("base_link", "link1", "link2", "tool")
    assert [j.name for j in m.joints] == ["shoulder", "elbow", "tool_joint"]
    assert m.root == "base_link"

    elbow = m.joint("elbow")
    assert (elbow.type, elbow.parent, elbow.child) == ("revolute", "link1", "link2")
    np.testing.assert_array_equal(elbow.origin, origin_to_matrix([1, 0, 0], [0, 0, 0]))
    np.testing.assert_array_equal(elbow.axis, [0, 0, 1])
    assert (elbow.lower, elbow.upper, elbow.velocity, elbow.effort) == (-2.5, 2.5, 2.0, 5.0)
    assert elbow.mimic is None

    assert m.child_joints("link1") == (elbow,)
    assert m.child_joints("tool") == ()
    assert m.parent_joint("link2") is elbow
    assert m.parent_joint("base_link") is None
    np.testing.assert_allclose(home_poses(m)["tool"][:3, 3], [1.8, 0, 0])


def test_lookups_of_unknown_names():
    m = parse_urdf(PLANAR_2R)
    with pytest.raises(JointNotFoundError, match="elbow"):
        m.joint("elbo")
    with pytest.raises(KeyError):
        m.joint("nope")
    with pytest.raises(NotFoundError, match="link"):
        m.child_joints("link3")
    with pytest.raises(NotFoundError):
        m.parent_joint("link3")


def test_tree_all_types():
    m = parse_urdf(TREE)
    assert m.root == "world"
    assert m.links == ("world", "torso", "upper_arm", "forearm", "carriage", "tool", "finger_link", "sled")
    types = {j.name: j.type for j in m.joints}
    assert types == {
        "base_float": "floating",
        "shoulder": "revolute",
        "wrist": "continuous",
        "slide": "prismatic",
        "tool_mount": "fixed",
        "finger": "revolute",
        "base_plane": "planar",
    }
    assert [j.name for j in m.child_joints("torso")] == ["shoulder", "finger", "base_plane"]

    shoulder = m.joint("shoulder")
    np.testing.assert_allclose(shoulder.axis, [1 / math.sqrt(2), 1 / math.sqrt(2), 0])
    np.testing.assert_allclose(shoulder.origin[:3, :3], Rz(0.5) @ Ry(-0.2) @ Rx(0.3), atol=1e-15)
    np.testing.assert_allclose(shoulder.origin[:3, 3], [0.05, 0.2, 0.3])
    assert (shoulder.lower, shoulder.upper) == (-1.5, 2.0)

    wrist = m.joint("wrist")
    np.testing.assert_array_equal(wrist.axis, [0, 0, 1])
    assert (wrist.lower, wrist.upper) == (-math.inf, math.inf)
    assert (wrist.velocity, wrist.effort) == (5.0, 12.0)

    slide = m.joint("slide")
    np.testing.assert_allclose(slide.axis, [0, 1 / math.sqrt(2), 1 / math.sqrt(2)])
    assert (slide.lower, slide.upper) == (-0.1, 0.2)

    for name in ("base_float", "base_plane"):
        j = m.joint(name)
        assert (j.lower, j.upper, j.velocity, j.effort) == (-math.inf, math.inf, None, None)

    assert m.joint("finger").mimic == Mimic("shoulder", -0.5, 0.1)
    np.testing.assert_allclose(
        home_poses(m)["tool"],
        m.joint("base_float").origin
        @ shoulder.origin
        @ wrist.origin
        @ slide.origin
        @ m.joint("tool_mount").origin,
    )


def test_arrays_are_read_only_float64():
    j = parse_urdf(TREE).joint("shoulder")
    assert isinstance(j, Joint) and j.is_moving
    assert j.origin.dtype == np.float64 and j.axis.dtype == np.float64
    with pytest.raises(ValueError):
        j.origin[0, 0] = 2.0
    with pytest.raises(ValueError):
        j.axis[0] = 2.0
    with pytest.raises(AttributeError):
        j.name = "other"  # frozen


def test_defaults():
    text = urdf(
        links("a", "b", "c", "d", "e")
        + joint("bare", "a", "b")  # no origin, axis or limit
        + joint("half", "b", "c", inner='<limit effort="3" velocity="1"/>')
        + joint("lead", "c", "d", "prismatic", '<limit lower="-1" upper="1"/>')
        + joint("follow", "d", "e", "continuous", '<mimic joint="lead"/><origin xyz="1 2 3"/>')
    )
    m = parse_urdf(text)
    bare = m.joint("bare")
    np.testing.assert_array_equal(bare.origin, np.eye(4))
    np.testing.assert_array_equal(bare.axis, [1, 0, 0])
    assert (bare.lower, bare.upper, bare.velocity, bare.effort) == (-math.inf, math.inf, None, None)
    half = m.joint("half")  # URDF's default for a missing lower/upper is 0
    assert (half.lower, half.upper, half.velocity, half.effort) == (0.0, 0.0, 1.0, 3.0)
    follow = m.joint("follow")
    assert follow.mimic == Mimic("lead", 1.0, 0.0)
    np.testing.assert_array_equal(follow.origin[:3, 3], [1, 2, 3])
    np.testing.assert_array_equal(follow.origin[:3, :3], np.eye(3))


def test_single_link_robot():
    m = parse_urdf(urdf(links("only")))
    assert (m.root, m.links, m.joints) == ("only", ("only",), ())


def test_zero_axis_on_fixed_joint_is_ignored():
    m = parse_urdf(urdf(links("a", "b") + joint("j", "a", "b", "fixed", '<axis xyz="0 0 0"/>')))
    np.testing.assert_array_equal(m.joint("j").axis, [1, 0, 0])


def test_mimic_on_fixed_joint_is_dropped():
    # Talos' reduced models fix the gripper joints but keep their mimic tags.
    text = urdf(
        links("a", "b", "c")
        + joint("lead", "a", "b", inner='<limit lower="0" upper="1"/>')
        + joint("was_mimic", "b", "c", "fixed", '<mimic joint="lead" multiplier="2"/>')
    )
    assert parse_urdf(text).joint("was_mimic").mimic is None


def test_mimic_leader_without_prefix_is_repaired_with_a_warning():
    # Alex's psyonic hands: Left_index_q2 says it mimics "index_q1".
    text = urdf(
        links("a", "b", "c", "d", "e")
        + joint("Left_q1", "a", "b")
        + joint("Left_q2", "b", "c", inner='<mimic joint="q1" multiplier="2"/>')
        + joint("Right_q1", "a", "d")
        + joint("Right_q2", "d", "e", inner='<mimic joint="q1"/>')
    )
    with pytest.warns(UserWarning, match="Left_q1"):
        m = parse_urdf(text)
    assert m.joint("Left_q2").mimic == Mimic("Left_q1", 2.0, 0.0)
    assert m.joint("Right_q2").mimic == Mimic("Right_q1", 1.0, 0.0)


def test_namespaced_urdf():
    text = (
        '<robot xmlns="http://example.com/urdf" xmlns:xacro="http://www.ros.org/wiki/xacro" name="ns">'
        '<xacro:property name="len" value="1"/>'
        + links("a", "b")
        + joint("j", "a", "b", inner='<axis xyz="0 1 0"/>')
        + "</robot>"
    )
    m = parse_urdf(text)
    assert m.links == ("a", "b")
    np.testing.assert_array_equal(m.joint("j").axis, [0, 1, 0])


# --------------------------------------------------------------------------
# Sources
# --------------------------------------------------------------------------


def test_sources_str_bytes_path(tmp_path):
    text = PLANAR_2R.read_text()
    from_path = parse_urdf(PLANAR_2R)
    for source in (text, text.encode(), "\n  \ufeff" + text, b"\xef\xbb\xbf" + text.encode(), str(PLANAR_2R)):
        m = parse_urdf(source)
        assert [j.name for j in m.joints] == [j.name for j in from_path.joints]
        np.testing.assert_array_equal(m.joint("elbow").origin, from_path.joint("elbow").origin)
    assert parse_urdf(text).source == "<string>"
    assert parse_urdf(str(PLANAR_2R)).source == str(PLANAR_2R)
    # A bytes path is a path, too.
    assert parse_urdf(bytes(PLANAR_2R)).source == str(PLANAR_2R)


def test_missing_file_is_named(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(URDFError, match="nope.urdf: no such file"):
        parse_urdf(missing)
    with pytest.raises(URDFError, match="no such file"):
        parse_urdf("robot.urdf")
    with pytest.raises(URDFError):
        parse_urdf(tmp_path)  # a folder
    with pytest.raises(URDFError, match="expected a URDF path"):
        parse_urdf(42)


# --------------------------------------------------------------------------
# Bad inputs: a URDFError naming the file and the element
# --------------------------------------------------------------------------

L2 = links("a", "b")
BAD = {
    "malformed xml": ('<robot name="t"><link name="a"></robot>', ["line 1, column"]),
    "root not robot": ('<model name="t"><link name="a"/></model>', ["<model>", "<robot>"]),
    "no links": ('<robot name="t"/>', ["<robot>", "no <link>"]),
    "link without name": (urdf('<link name="a"/><link/>'), ["<link> #2", "no name"]),
    "joint without name": (urdf(L2 + '<joint type="fixed"><parent link="a"/><child link="b"/></joint>'), ["<joint> #1", "no name"]),
    "duplicate link": (urdf(links("a", "b", "a")), ["link 'a'", "twice"]),
    "duplicate joint": (urdf(links("a", "b", "c") + joint("j", "a", "b") + joint("j", "b", "c")), ["joint 'j'", "twice"]),
    "missing parent link": (urdf(L2 + joint("j", "x", "b")), ["joint 'j'", "parent link 'x'"]),
    "missing child link": (urdf(L2 + joint("j", "a", "y")), ["joint 'j'", "child link 'y'"]),
    "no parent element": (urdf(L2 + '<joint name="j" type="fixed"><child link="b"/></joint>'), ["joint 'j'", "<parent"]),
    "two parents": (urdf(links("a", "b", "c") + joint("j1", "a", "c") + joint("j2", "b", "c")), ["link 'c'", "two parent joints", "'j1'", "'j2'"]),
    "cycle": (urdf(links("r", "a", "b", "c") + joint("rc", "r", "c") + joint("ab", "a", "b") + joint("ba", "b", "a")), ["cycle", "'ab'", "'ba'"]),
    "cycle, no root": (urdf(L2 + joint("ab", "a", "b") + joint("ba", "b", "a")), ["cycle"]),
    "self loop": (urdf(L2 + joint("aa", "a", "a")), ["joint 'aa'", "itself"]),
    "two roots": (urdf(links("a", "b", "c") + joint("j", "a", "b")), ["<robot>", "2 root links", "'a'", "'c'"]),
    "unknown type": (urdf(L2 + joint("j", "a", "b", "hinge")), ["joint 'j'", "unknown type 'hinge'"]),
    "missing type": (urdf(L2 + '<joint name="j"><parent link="a"/><child link="b"/></joint>'), ["joint 'j'", "unknown type None"]),
    "mimic leader missing": (urdf(L2 + joint("j", "a", "b", inner='<mimic joint="ghost"/>')), ["joint 'j'", "'ghost'"]),
    "mimic leader is fixed": (
        urdf(links("a", "b", "c") + joint("f", "a", "b", "fixed") + joint("j", "b", "c", inner='<mimic joint="f"/>')),
        ["joint 'j'", "fixed joint 'f'"],
    ),
    "mimic of itself": (urdf(L2 + joint("j", "a", "b", inner='<mimic joint="j"/>')), ["joint 'j'", "cycle"]),
    "mimic on floating": (
        urdf(links("a", "b", "c") + joint("r", "a", "b") + joint("j", "b", "c", "floating", '<mimic joint="r"/>')),
        ["joint 'j'", "floating"],
    ),
    "mimic without joint": (urdf(L2 + joint("j", "a", "b", inner="<mimic/>")), ["joint 'j'", "<mimic>"]),
    "mimic bad multiplier": (
        urdf(links("a", "b", "c") + joint("r", "a", "b") + joint("j", "b", "c", inner='<mimic joint="r" multiplier="two"/>')),
        ["joint 'j' <mimic multiplier>", "'two'"],
    ),
    "xyz two numbers": (urdf(L2 + joint("j", "a", "b", inner='<origin xyz="1 2"/>')), ["joint 'j' <origin xyz>", "expected 3 numbers, got 2"]),
    "xyz words": (urdf(L2 + joint("j", "a", "b", inner='<origin xyz="a b c"/>')), ["joint 'j' <origin xyz>", "'a b c'"]),
    "rpy four numbers": (urdf(L2 + joint("j", "a", "b", inner='<origin rpy="0 0 0 0"/>')), ["joint 'j' <origin rpy>", "got 4"]),
    "nan in origin": (urdf(L2 + joint("j", "a", "b", inner='<origin xyz="0 nan 0"/>')), ["joint 'j' <origin xyz>", "non-finite"]),
    "inf in rpy": (urdf(L2 + joint("j", "a", "b", inner='<origin rpy="0 0 inf"/>')), ["joint 'j' <origin rpy>", "non-finite"]),
    "nan in axis": (urdf(L2 + joint("j", "a", "b", inner='<axis xyz="0 0 nan"/>')), ["joint 'j' <axis xyz>", "non-finite"]),
    "nan in axis of fixed": (urdf(L2 + joint("j", "a", "b", "fixed", '<axis xyz="nan 0 0"/>')), ["joint 'j' <axis xyz>"]),
    "zero axis": (urdf(L2 + joint("j", "a", "b", "prismatic", '<axis xyz="0 0 0"/>')), ["joint 'j'", "non-zero <axis>"]),
    "xacro leftover": (urdf(L2 + joint("j", "a", "b", inner='<origin xyz="0 0 ${len}"/>')), ["joint 'j' <origin xyz>", "xacro"]),
    "bad limit": (urdf(L2 + joint("j", "a", "b", inner='<limit lower="-1" upper="one"/>')), ["joint 'j' <limit upper>", "'one'"]),
    "nan limit": (urdf(L2 + joint("j", "a", "b", inner='<limit lower="nan" upper="1"/>')), ["joint 'j' <limit lower>", "NaN"]),
    "axis without xyz": (urdf(L2 + joint("j", "a", "b", inner="<axis/>")), ["joint 'j'", "<axis> has no xyz"]),
    "overflowing origin": (urdf(L2 + joint("j", "a", "b", inner='<origin xyz="1e308 0 0"/>')),
                           ["joint 'j' <origin xyz>", "overflow"]),
    "overflowing mimic": (
        urdf(links("a", "b", "c") + joint("r", "a", "b") + joint("j", "b", "c", inner='<mimic joint="r" multiplier="1e300"/>')),
        ["joint 'j' <mimic multiplier>", "overflow"],
    ),
    "doctype": ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e "x">]>' + urdf(L2), ["DOCTYPE"]),
    "external entity": ('<!DOCTYPE r [<!ENTITY e SYSTEM "file:///etc/passwd">]><robot name="&e;"/>', ["DOCTYPE"]),
}


def test_inverted_limit_loads_unlimited_with_a_warning():
    """lower > upper means "no limit" in some simulators' files; MuJoCo loads it so."""
    text = urdf(L2 + joint("j", "a", "b", inner='<limit lower="1" upper="-1"/>'))
    with pytest.warns(UserWarning, match=r"<string>: joint 'j': <limit> lower 1.0 is above upper -1.0; read as unlimited"):
        j = parse_urdf(text).joint("j")
    assert (j.type, j.lower, j.upper) == ("revolute", -math.inf, math.inf)


@pytest.mark.parametrize("lead", ["\n", "\n\n  ", "<!-- generated -->\n", "\n<!-- a -->\n<!-- b -->"])
@pytest.mark.parametrize("encoding", ["UTF-8", "ISO-8859-1"])
def test_xml_declaration_after_blank_line_or_comment(lead, encoding):
    body = urdf(L2 + joint("j", "a", "b", inner='<origin xyz="1 2 3"/>'), name="r\u00e9")
    text = (lead + f'<?xml version="1.0" encoding="{encoding}"?>\n' + body).encode(encoding)
    model = parse_urdf(text)
    assert model.name == "r\u00e9"
    np.testing.assert_array_equal(model.joint("j").origin[:3, 3], [1, 2, 3])


def test_robot_without_name_loads_with_a_warning(tmp_path):
    with pytest.warns(UserWarning, match=r"<string>: <robot> has no name; named 'robot'"):
        assert parse_urdf("<robot>" + L2 + joint("j", "a", "b") + "</robot>").name == "robot"
    path = tmp_path / "arm7.urdf"
    path.write_text("<robot>" + L2 + joint("j", "a", "b") + "</robot>")
    with pytest.warns(UserWarning, match=r"arm7.urdf: <robot> has no name; named 'arm7'"):
        assert parse_urdf(path).name == "arm7"


def test_axis_without_xyz_on_fixed_joint_is_ignored():
    j = parse_urdf(urdf(L2 + joint("j", "a", "b", "fixed", "<axis/>"))).joint("j")
    np.testing.assert_array_equal(j.axis, [1, 0, 0])


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_urdf_from_string(case):
    text, needles = BAD[case]
    with pytest.raises(URDFError) as info:
        parse_urdf(text)
    message = str(info.value)
    assert message.startswith("<string>: "), message
    for needle in needles:
        assert needle in message, f"{needle!r} not in {message!r}"
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("case", ["malformed xml", "two parents", "xyz two numbers"])
def test_bad_urdf_from_file_names_the_file(case, tmp_path):
    text, needles = BAD[case]
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(URDFError) as info:
        parse_urdf(path)
    assert str(info.value).startswith(f"{path}: ")
    for needle in needles:
        assert needle in str(info.value)


# --------------------------------------------------------------------------
# example-robot-data
# --------------------------------------------------------------------------


@needs_erd
def test_example_robot_data_has_69_urdfs():
    assert len(ERD_FILES) == 69


@needs_erd
@pytest.mark.parametrize("path", ERD_LOADABLE, ids=_id)
def test_every_example_robot_data_urdf_loads(path):
    with warnings.catch_warnings():
        # Only Alex's psyonic hands need their mimic tags repaired.
        if path.name != "alex_psyonic_hands.urdf":
            warnings.simplefilter("error")
        else:
            warnings.simplefilter("ignore")
        m = parse_urdf(path)
    assert m.links and m.root in m.links
    assert set(home_poses(m)) == set(m.links)  # one connected tree


@needs_erd
def test_empty_ur3_is_refused():
    path = _erd("ur_description/urdf/ur3.urdf")
    with pytest.raises(URDFError, match=r"ur3\.urdf: <robot>: has no <link> elements"):
        parse_urdf(path)


# The five files pytorch-kinematics cannot parse, and why we can.


@needs_erd
def test_pr2_old_style_transmissions_are_ignored():
    # pr2.urdf has <transmission type="..."> (the pre-2013 format, no <type>
    # child), and continuous joints whose <limit> has no lower/upper.
    m = parse_urdf(_erd("pr2_description/urdf/pr2.urdf"))
    assert (len(m.links), len(m.joints), m.root) == (82, 81, "base_footprint")
    roll = m.joint("r_forearm_roll_joint")
    assert (roll.type, roll.lower, roll.upper, roll.velocity) == ("continuous", -math.inf, math.inf, 3.6)
    assert m.joint("r_gripper_r_finger_joint").mimic == Mimic("r_gripper_l_finger_joint", 1.0, 0.0)


@needs_erd
@pytest.mark.parametrize(
    "rel",
    [
        "icub_description/robots/icub.urdf",
        "icub_description/robots/icub_reduced.urdf",
        "romeo_description/urdf/romeo_laas_small.urdf",
    ],
)
def test_material_textures_without_file_are_ignored(rel):
    # A <texture/> with no filename, inside link visuals (iCub) or a
    # top-level <material> (Romeo LAAS); iCub also has zero axes on its
    # many fixed sensor-frame joints.
    m = parse_urdf(_erd(rel))
    assert m.root == "base_link"
    fixed = [j for j in m.joints if j.type == "fixed"]
    assert fixed and all(np.linalg.norm(j.axis) == 1.0 for j in fixed)


@needs_erd
def test_hector_quadrotor_is_one_link_and_no_joints():
    m = parse_urdf(_erd("hector_description/robots/quadrotor_base.urdf"))
    assert (m.name, m.links, m.joints, m.root) == ("hector", ("base_link",), (), "base_link")


@needs_erd
def test_alex_psyonic_mimic_leaders_get_the_follower_prefix():
    with pytest.warns(UserWarning, match="index_q1"):
        m = parse_urdf(_erd("alex_description/urdf/alex_psyonic_hands.urdf"))
    q2 = m.joint("Right_index_q2")
    assert q2.mimic == Mimic("Right_index_q1", 1.05851325, 0.72349796)
    assert m.joint("Right_index_q1").child == q2.parent  # the same finger


@needs_erd
def test_talos_full_mimics():
    # Every follower names a leader that exists, whatever the file order.
    m = parse_urdf(_erd("talos_data/robots/talos_full_v2.urdf"))
    mimics = {j.name: j.mimic for j in m.joints if j.mimic is not None}
    assert len(mimics) == 12
    assert {mm.joint for mm in mimics.values()} == {"gripper_left_joint", "gripper_right_joint"}
    assert mimics["gripper_left_fingertip_1_joint"] == Mimic("gripper_left_joint", -1.0, 0.0)


@needs_erd
def test_talos_reduced_fixed_grippers_lose_their_mimic():
    m = parse_urdf(_erd("talos_data/robots/talos_reduced.urdf"))
    j = m.joint("gripper_left_inner_double_joint")
    assert (j.type, j.mimic) == ("fixed", None)


# --------------------------------------------------------------------------
# Against Pinocchio
# --------------------------------------------------------------------------

CROSS_CHECK = [TREE, PLANAR_2R] + ERD_LOADABLE


@pytest.mark.parametrize("path", CROSS_CHECK, ids=_id)
def test_against_pinocchio(path):
    pin = pytest.importorskip("pinocchio")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Alex's repaired mimics; Pinocchio reads them unlinked
        m = parse_urdf(path)
    # mimic=False: every moving joint keeps its own coordinate, as in our Joint list.
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    q = pin.neutral(model)  # zero displacement on every joint
    pin.framesForwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)

    moving = [j for j in m.joints if j.type != "fixed"]
    assert {j.name for j in moving} == set(model.names[1:])

    # Link poses at q = 0: Pinocchio merges fixed joints, but keeps a BODY
    # frame per link, so this checks every origin in the file.
    poses = home_poses(m)
    for link in m.links:
        assert model.existFrame(link, pin.BODY), link
        placement = data.oMf[model.getFrameId(link, pin.BODY)].homogeneous
        np.testing.assert_allclose(placement, poses[link], atol=1e-12, err_msg=link)

    nq_nv = {"revolute": (1, 1), "prismatic": (1, 1), "continuous": (2, 1), "floating": (7, 6), "planar": (4, 3)}
    for j in moving:
        jm = model.joints[model.getJointId(j.name)]
        assert (jm.nq, jm.nv) == nq_nv[j.type], j.name
        if j.type in ("floating", "planar"):
            continue
        # The joint's motion in its own frame, (v; w): the axis, as a
        # rotation or a translation.
        S = pin.getJointJacobian(model, data, jm.id, pin.LOCAL)[:, jm.idx_v]
        expected = np.r_[np.zeros(3), j.axis] if j.type != "prismatic" else np.r_[j.axis, np.zeros(3)]
        np.testing.assert_allclose(S, expected, atol=1e-12, err_msg=j.name)
        if j.type != "continuous":  # Pinocchio bounds (cos, sin) of continuous joints, not the angle
            assert model.lowerPositionLimit[jm.idx_q] == j.lower, j.name
            assert model.upperPositionLimit[jm.idx_q] == j.upper, j.name
        inf = math.inf
        assert model.velocityLimit[jm.idx_v] == (inf if j.velocity is None else j.velocity), j.name
        assert model.effortLimit[jm.idx_v] == (inf if j.effort is None else j.effort), j.name


@needs_erd
@pytest.mark.parametrize(
    "rel",
    [
        "panda_description/urdf/panda.urdf",
        "pr2_description/urdf/pr2.urdf",
        "baxter_description/urdf/baxter.urdf",
        "tiago_pro_description/robots/tiago_pro.urdf",
        "talos_data/robots/talos_reduced.urdf",  # none left: the followers are fixed
    ],
)
def test_mimics_against_pinocchio(rel):
    # Not Talos full, Romeo or Alex: Pinocchio refuses them with mimic=True
    # ("The parent joint of the mimic joint is not in the kinematic tree")
    # because it meets a follower before its leader; test_talos_full_mimics.
    pin = pytest.importorskip("pinocchio")
    m = parse_urdf(_erd(rel))
    model = pin.buildModelFromUrdf(str(_erd(rel)), mimic=True)
    theirs = {}
    for jm, name in zip(model.joints, model.names):
        if jm.shortname() == "JointModelMimic":
            mimic = jm.extract()
            # A mimic joint shares its leader's coordinate index.
            leader = next(n for k, n in zip(model.joints, model.names) if k.idx_q == mimic.idx_q and k.nq)
            theirs[name] = Mimic(leader, mimic.scaling, mimic.offset)
    ours = {j.name: j.mimic for j in m.joints if j.mimic is not None}
    assert ours == theirs
