"""Load failures of the peers (validation/defects_load.py, docs/peers.md): the probes of
Pinocchio's, urdf_parser_py's (pytorch-kinematics and kinpy), Drake's and roboticstoolbox's refusals, and the
predicates that decide which robots' files have each feature, on hand-written URDFs."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
from peer_probes import PROBES, need

from finite_screw.validation import defects, defects_load as dl

REPO = Path(__file__).resolve().parents[1]
LIM = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'


def _write(tmp_path, body: str, name: str = "m.urdf", robot: str = 'name="m"') -> str:
    path = tmp_path / name
    path.write_text(f"<robot {robot}>{body}</robot>")
    return str(path)


def _joint(name, parent, child, kind="revolute", extra=""):
    axis = f'<axis xyz="0 0 1"/>{LIM}' if kind != "fixed" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f"{axis}{extra}</joint>")


def _links(*names):
    return "".join(f'<link name="{n}"/>' for n in names)


def _mimic(leader):
    return f'<mimic joint="{leader}" multiplier="2" offset="0"/>'


# --- Pinocchio ---------------------------------------------------------------------

def test_pinocchio_wants_a_mimic_leader_before_its_follower_in_name_order(tmp_path):
    pin = need("pinocchio")
    text = (PROBES / "mimic_leader_sorted_after.urdf").read_text()
    assert pin.buildModelFromXML(text, False).nq == 2  # valid: without mimic it loads
    with pytest.raises(ValueError, match="parent joint of the mimic joint is not in the kinematic tree"):
        pin.buildModelFromXML(text, True)
    # the file already declares the leader first; renaming the follower to sort after
    # "hand" is enough: the walk's order is the joints' names, not the file's
    renamed = text.replace('name="finger"', 'name="hand_finger"')
    model = pin.buildModelFromXML(renamed, True)
    assert list(model.names) == ["universe", "hand", "hand_finger"] and model.nq == 1


def test_pinocchio_refuses_a_mimic_of_a_missing_joint_with_the_same_error():
    # the file's fault (alex_psyonic_hands): the predicates, not the error, tell them apart
    pin = need("pinocchio")
    text = (PROBES / "mimic_leader_sorted_after.urdf").read_text().replace('mimic joint="hand"', 'mimic joint="ghost"')
    with pytest.raises(ValueError, match="parent joint of the mimic joint is not in the kinematic tree"):
        pin.buildModelFromXML(text, True)


# --- urdf_parser_py, as pytorch-kinematics and kinpy vendor it -----------------------
# The same parser in both packages, so each probe runs on both.
URDF_PARSER_PY = pytest.mark.parametrize("package", ["pytorch_kinematics", "kinpy"])


@URDF_PARSER_PY
def test_urdf_parser_py_finds_no_root_link_without_joints(package):
    lib = need(package)
    # the root link is found only as the parent of a joint; one_link.urdf has no joint
    with pytest.raises(UnboundLocalError, match="root_link"):
        lib.build_chain_from_urdf((PROBES / "one_link.urdf").read_text())


@URDF_PARSER_PY
def test_urdf_parser_py_refuses_a_texture_without_filename(package):
    lib = need(package)
    text = (PROBES / "texture_without_filename.urdf").read_text()
    with pytest.raises(Exception, match=r"texture:\s*Required attribute not set in XML: filename"):
        lib.build_chain_from_urdf(text)
    # inside a <visual> too (icub), unlike the adapters that strip the visuals
    visual = ('<link name="base"><visual><geometry><box size="1 1 1"/></geometry><material name="grey">'
              '<texture/><color rgba="0.5 0.5 0.5 1"/></material></visual></link>')
    no_top = re.sub(r"<material name=\"grey\">.*?</material>", "", text, flags=re.S)
    with pytest.raises(Exception, match=r"visual\[1\]/material\[@name='grey'\]/texture"):
        lib.build_chain_from_urdf(no_top.replace('<link name="base"/>', visual))
    # the same file without the <texture/> loads: nothing else in it is refused
    assert lib.build_chain_from_urdf(no_top).get_joint_parameter_names() == ["hinge"]
    assert lib.build_chain_from_urdf(text.replace("<texture/>", "")).get_joint_parameter_names() == ["hinge"]


@URDF_PARSER_PY
def test_urdf_parser_py_refuses_a_pr2_wrist_transmission(package):
    lib = need(package)
    text = (PROBES / "pr2_wrist_transmission.urdf").read_text()
    with pytest.raises(Exception, match=r"(?s)transmission\[@name='wrist_trans'\].*Required element not set in XML: type"):
        lib.build_chain_from_urdf(text)
    start, end = text.index("<transmission name="), text.index("</transmission>") + len("</transmission>")
    assert lib.build_chain_from_urdf(text[:start] + text[end:]).get_joint_parameter_names() == ["flex_joint", "roll_joint"]


def test_the_reference_parser_reads_the_library_fault_probes():
    # Pinocchio parses with urdfdom: the probes of the library faults are valid URDF
    pin = need("pinocchio")
    for name, nq in (("one_link", 0), ("texture_without_filename", 1), ("pr2_wrist_transmission", 3)):
        assert pin.buildModelFromXML((PROBES / f"{name}.urdf").read_text()).nq == nq, name


# --- Drake and roboticstoolbox: the files' faults ----------------------------------

GHOST = ('<transmission name="ghost_trans"><type>transmission_interface/SimpleTransmission</type>'
         '<joint name="ghost_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
         '<actuator name="ghost_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>')


def _ghost_file(tmp_path):
    return _write(tmp_path, _links("base", "arm") + _joint("hinge", "base", "arm") + GHOST, "ghost.urdf")


def _drake_load(text: str):
    need("pydrake")
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)  # held: the Parser does not keep a temporary plant alive
    Parser(plant).AddModelsFromString(text, "urdf")


def test_drake_refuses_a_transmission_of_a_missing_joint_and_an_unnamed_robot(tmp_path):
    text = Path(_ghost_file(tmp_path)).read_text()
    with pytest.raises(RuntimeError, match="Transmission specifies joint 'ghost_joint' which does not exist"):
        _drake_load(text)
    _drake_load(text.replace(GHOST, ""))
    with pytest.raises(RuntimeError, match="must have a name attribute"):
        _drake_load("<robot></robot>")
    _drake_load('<robot name="r"/>')  # no link, but named: Drake loads it


def test_roboticstoolbox_refuses_a_transmission_of_a_missing_joint(tmp_path):
    rtb = need("roboticstoolbox")
    with pytest.raises(Exception, match="Transmission ghost_trans has invalid joint name ghost_joint"):
        with warnings.catch_warnings():  # the adapter's call, deprecated in 1.5
            warnings.simplefilter("ignore", DeprecationWarning)
            rtb.Robot.URDF(_ghost_file(tmp_path))


# --- the predicates, on hand-written files -----------------------------------------

def test_empty_joint_less_and_fixed_only_robots(tmp_path):
    empty = _write(tmp_path, "<!-- xacro stub -->", "empty.urdf", robot="")
    one = _write(tmp_path, _links("body"), "one.urdf")
    fixed = _write(tmp_path, _links("a", "b") + _joint("j", "a", "b", "fixed"), "fixed.urdf")
    moving = _write(tmp_path, _links("a", "b", "c") + _joint("j", "a", "b", "fixed") + _joint("k", "b", "c"),
                    "moving.urdf")
    assert [dl.no_links(p) for p in (empty, one, fixed, moving)] == [True, False, False, False]
    assert [dl.unnamed_robot(p) for p in (empty, one)] == [True, False]
    assert [dl.no_joints(p) for p in (empty, one, fixed, moving)] == [False, True, False, False]
    assert [dl.no_moving_joints(p) for p in (empty, one, fixed, moving)] == [False, True, True, False]
    # transmission joints are not joints of the robot
    assert dl.number_of_joints(_write(tmp_path, _links("a", "b") + _joint("j", "a", "b") + GHOST, "n.urdf")) == 1


def test_textures_without_filename_at_robot_level_and_in_visuals(tmp_path):
    color = '<color rgba="1 1 1 1"/>'
    body = (f'<material name="top"><texture/>{color}</material>'
            f'<material name="named"><texture filename="a.png"/>{color}</material>'
            f'<material name="plain">{color}</material>'
            f'<link name="l"><visual><geometry><box size="1 1 1"/></geometry>'
            f'<material name="inner"><texture/>{color}</material></visual></link>')
    path = _write(tmp_path, body)
    assert dl.textures_without_filename(path) == ("top", "inner")
    assert dl.textures_without_filename(path, robot_level=True) == ("top",)


def test_old_transmissions_unparsed_are_pr2_layouts_beyond_simple(tmp_path):
    body = (_links("a", "b") + _joint("j", "a", "b")
            + '<transmission name="wrist" type="WristTransmission"><rightActuator name="r"/>'
              '<flexJoint name="j"/></transmission>'
            + '<transmission name="simple" type="SimpleTransmission"><actuator name="m"/><joint name="j"/>'
              '<mechanicalReduction>1</mechanicalReduction></transmission>'
            + '<transmission name="gripper" type="PR2GripperTransmission"><actuator name="g"/>'
              '<gap_joint name="j"/><mechanicalReduction>1</mechanicalReduction></transmission>'
            + GHOST)  # ros_control layout: a <type> element
    assert dl.old_transmissions_unparsed(_write(tmp_path, body)) == ("wrist", "gripper")


def test_missing_transmission_joints(tmp_path):
    body = (_links("a", "b") + _joint("j", "a", "b") + GHOST
            + '<transmission name="ok"><type>t</type><joint name="j"/><actuator name="m"/></transmission>')
    assert dl.missing_transmission_joints(_write(tmp_path, body)) == ("ghost_joint",)


def test_mimic_leaders_missing_and_met_later(tmp_path):
    links = _links("base", "p", "q", "r", "s", "t", "u")
    joints = (_joint("hand", "base", "p")                        # the leader
              + _joint("finger", "base", "q", extra=_mimic("hand"))  # sibling, sorts first: met before
              + _joint("tip", "p", "r", extra=_mimic("hand"))        # below the leader: after it
              + _joint("z_thumb", "base", "s", extra=_mimic("hand"))  # sibling, sorts after
              + _joint("a_fixed", "base", "t", "fixed", extra=_mimic("hand"))  # a fixed joint follows nothing
              + _joint("b_ghost", "base", "u", extra=_mimic("nowhere")))
    # the file declares the leader first: only the names order the walk
    path = _write(tmp_path, links + joints)
    assert dl.mimic_leaders_met_later(path) == ("finger",)
    assert dl.mimic_leaders_missing(path) == ("b_ghost",)
    # a deep follower in an earlier-sorted branch is met before too
    deep = _write(tmp_path, _links("base", "p", "q", "r") + _joint("b", "base", "p")
                  + _joint("a", "base", "q") + _joint("a2", "q", "r", extra=_mimic("b")), "deep.urdf")
    assert dl.mimic_leaders_met_later(deep) == ("a2",)


def test_a_pinocchio_mimic_failure_is_the_file_or_the_library_by_the_feature(tmp_path):
    error = "ValueError: The parent joint of the mimic joint is not in the kinematic tree"
    base = _links("base", "p", "q")
    later = _write(tmp_path, base + _joint("hand", "base", "p") + _joint("finger", "base", "q", extra=_mimic("hand")),
                   "later.urdf")
    ghost = _write(tmp_path, base + _joint("hand", "base", "p") + _joint("finger", "base", "q", extra=_mimic("x")),
                   "ghost.urdf")
    plain = _write(tmp_path, base + _joint("hand", "base", "p") + _joint("finger", "base", "q"), "plain.urdf")
    assert defects.attribute_load_failure("pinocchio", error, later)["fault"] == "library"
    assert defects.attribute_load_failure("pinocchio", error, ghost)["fault"] == "file"
    assert defects.attribute_load_failure("pinocchio", error, plain) is None


def test_every_load_failure_has_a_fault_a_reason_and_for_the_library_a_probe():
    for system, entries in dl.LOAD_FAILURES.items():
        for d in entries:
            assert d["fault"] in ("file", "library") and d["reason"], (system, d)
            re.compile(d["match"])
            if d["fault"] == "library":
                assert callable(d.get("applies")), (system, d["reason"])  # a regex alone is not enough
                assert (REPO / d["file"]).is_file(), d["file"]
                test_file, name = d["probe"].split("::")
                assert f"def {name}(" in (REPO / test_file).read_text(), d["probe"]
