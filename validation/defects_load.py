"""Why a library fails to load a model file of the registry: the file's fault or the library's.

Each entry of :data:`LOAD_FAILURES` (per system) explains the load failures whose
error matches ``match`` (a regular expression) and, where given, for which
``applies(path)`` holds; ``fault`` is ``"file"`` (the model breaks the format, and
the library is right to refuse it) or ``"library"`` (a valid file the library
cannot read: then ``file`` names the minimal file under ``robots/probes/`` and
``probe`` the test that pins it). ``validation/defects.py`` reads it.

The predicates below read the URDF with ElementTree alone (no peer library), so that
an entry explains only the robots whose file has the feature; tests/test_peer_load_failures.py
checks each on hand-written files. The verdicts follow the URDF spec (wiki.ros.org/urdf/XML)
and urdfdom, its reference parser; docs/peers.md sums them up per library.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import lru_cache

__all__ = ["LOAD_FAILURES", "mimic_leaders_met_later", "mimic_leaders_missing", "missing_transmission_joints",
           "no_joints", "no_links", "no_moving_joints", "number_of_joints", "old_transmissions_unparsed",
           "textures_without_filename", "unnamed_robot", "urdf_root"]


@lru_cache(maxsize=None)
def urdf_root(path: str):
    """The ``<robot>`` element of the URDF at ``path``, parsed once for every predicate
    here and in ``defects.py`` (they only read it)."""
    return ET.parse(path).getroot()


@lru_cache(maxsize=None)
def no_links(path: str) -> bool:
    """The ``<robot>`` has no ``<link>`` (ur3_empty: a xacro stub). URDF needs at least
    the root link, and the spec requires a ``name`` on ``<robot>`` too."""
    return not urdf_root(path).findall("link")


@lru_cache(maxsize=None)
def unnamed_robot(path: str) -> bool:
    """The ``<robot>`` has no ``name``, which the spec requires (ur3_empty)."""
    return urdf_root(path).get("name") is None


@lru_cache(maxsize=None)
def no_joints(path: str) -> bool:
    """Links but no ``<joint>`` at all (hector_quadrotor: one rigid body), a valid URDF:
    the root link alone is the robot."""
    root = urdf_root(path)
    return bool(root.findall("link")) and not root.findall("joint")


@lru_cache(maxsize=None)
def no_moving_joints(path: str) -> bool:
    """Links, and no joint but fixed ones (none at all counts too): hector_quadrotor, iris_simple
    (whose rotors are fixed joints)."""
    root = urdf_root(path)
    return bool(root.findall("link")) and all(j.get("type") == "fixed" for j in root.findall("joint"))


@lru_cache(maxsize=None)
def number_of_joints(path: str) -> int:
    """The ``<joint>`` elements of the ``<robot>`` (not those inside ``<transmission>``)."""
    return len(urdf_root(path).findall("joint"))


@lru_cache(maxsize=None)
def textures_without_filename(path: str, robot_level: bool = False) -> tuple[str, ...]:
    """The materials (by name) whose ``<texture>`` has no ``filename``; with ``robot_level``
    only the ``<robot>``'s own ``<material>`` elements, not those inside a ``<visual>``
    (the adapters that hand over ``base.urdf_kinematics_xml`` keep only those). urdfdom's
    parseMaterial reads the filename only if it is there, and a material with a color needs none."""
    root = urdf_root(path)
    materials = root.findall("material") if robot_level else root.iter("material")
    return tuple(m.get("name") for m in materials
                 if any(t.get("filename") is None for t in m.findall("texture")))


@lru_cache(maxsize=None)
def old_transmissions_unparsed(path: str) -> tuple[str, ...]:
    """The transmissions in the PR2's pre-ros_control format (a ``type`` attribute, no
    ``<type>`` element) that lack one of the ``<joint>``, ``<actuator>`` and
    ``<mechanicalReduction>`` of its SimpleTransmission: pr2's WristTransmission
    (rightActuator, leftActuator, flexJoint, rollJoint) and gripper transmissions."""
    return tuple(t.get("name") for t in urdf_root(path).findall("transmission")
                 if t.get("type") is not None and t.find("type") is None
                 and any(t.find(tag) is None for tag in ("joint", "actuator", "mechanicalReduction")))


@lru_cache(maxsize=None)
def missing_transmission_joints(path: str) -> tuple[str, ...]:
    """The ``<joint name>`` of a ``<transmission>`` that names no joint of the file
    (talos_left_arm's arm_left_1_joint: the arm was cut off the torso at that joint)."""
    root = urdf_root(path)
    joints = {j.get("name") for j in root.findall("joint")}
    return tuple(j.get("name") for t in root.findall("transmission") for j in t.findall("joint")
                 if j.get("name") not in joints)


def _end(joint, tag: str):
    """The link a joint's ``<parent>`` or ``<child>`` names; ``None`` where it has none."""
    element = joint.find(tag)
    return None if element is None else element.get("link")


def _mimics(root) -> dict[str, str]:
    return {j.get("name"): j.find("mimic").get("joint") for j in root.findall("joint") if j.find("mimic") is not None}


@lru_cache(maxsize=None)
def mimic_leaders_missing(path: str) -> tuple[str, ...]:
    """The followers whose ``<mimic joint>`` names no joint of the file (alex_psyonic_hands:
    ``index_q1`` where the joints are ``Left_index_q1`` and ``Right_index_q1``); the spec's
    mimic names "another existing joint"."""
    root = urdf_root(path)
    joints = {j.get("name") for j in root.findall("joint")}
    return tuple(f for f, leader in _mimics(root).items() if leader not in joints)


@lru_cache(maxsize=None)
def mimic_leaders_met_later(path: str) -> tuple[str, ...]:
    """The moving followers whose leader is a joint of the file that a depth-first walk from the
    root link meets after the follower, each link's child joints taken in name order
    (urdfdom keeps the joints in a std::map, so a link's children come sorted by joint
    name, not in the file's order): romeo's LFinger21 (before its sibling LHand), talos's
    gripper_left_inner_double_joint (gripper_left_base_link's child, before gripper_left_joint)."""
    root = urdf_root(path)
    joints = root.findall("joint")
    children: dict[str, list] = {}
    for j in joints:
        children.setdefault(_end(j, "parent"), []).append(j)
    child_links = {_end(j, "child") for j in joints}
    order: dict[str, int] = {}
    # iterative preorder: a joint's subtree before its next sibling (a stack of joints,
    # siblings pushed in reverse name order); a joint seen twice is a cycle, walked once
    stack = [j for lk in root.findall("link") if lk.get("name") not in child_links
             for j in sorted(children.get(lk.get("name"), []), key=lambda j: j.get("name") or "", reverse=True)]
    while stack:
        j = stack.pop()
        if j.get("name") in order:
            continue
        order[j.get("name")] = len(order)
        stack += sorted(children.get(_end(j, "child"), []), key=lambda j: j.get("name") or "", reverse=True)
    moving = {j.get("name") for j in joints if j.get("type") != "fixed"}  # a fixed joint follows nothing
    return tuple(f for f, leader in _mimics(root).items()
                 if f in moving and leader in order and f in order and order[leader] > order[f])


_PROBES = "robots/probes/"
_EMPTY = {"match": r".", "applies": no_links, "fault": "file",
          "reason": "the <robot> has no <link> (and no name): a xacro stub, not a robot; URDF needs "
          "the root link and the spec requires <robot name>"}
_NO_JOINTS = {"match": r"UnboundLocalError: .*'root_link'", "applies": no_joints, "fault": "library",
              "reason": "build_chain_from_urdf takes the root link only as the parent of a joint that "
              "is no joint's child, so a URDF of one link and no joint (valid: the root link is the "
              "robot) leaves root_link unset"}
_TEXTURE = {"match": r"texture:\s*Required attribute not set in XML: filename", "fault": "library",
            "reason": "the vendored urdf_parser_py requires <texture filename>; urdfdom, the reference "
            "parser, reads the filename only where it is given (a material with a <color> needs none), "
            "and Pinocchio, Drake and the others load the file"}
_PR2_TRANSMISSION = {"match": r"(?s)transmission\[@name=.*Required element not set in XML: type",
                     "applies": lambda p: bool(old_transmissions_unparsed(p)), "fault": "library",
                     "reason": "urdf_parser_py knows a <transmission> only in the ros_control layout "
                     "(<type> element) or as the PR2's SimpleTransmission (<joint>, <actuator>, "
                     "<mechanicalReduction>) and refuses the robot on the PR2's own WristTransmission "
                     "(type attribute, rightActuator/leftActuator/flexJoint/rollJoint), which the 2009 "
                     "transmission spec describes; the kinematic model (urdfdom) ignores <transmission>",
                     "file": _PROBES + "pr2_wrist_transmission.urdf"}
_MISSING_TRANSMISSION_JOINT = {
    "match": r"[Tt]ransmission .*(invalid joint name|specifies joint) '?\w+'?",
    "applies": lambda p: bool(missing_transmission_joints(p)), "fault": "file",
    "reason": "a <transmission> connects an actuator to a joint the file does not have "
    "(talos_left_arm's arm_left_1_joint, the joint the arm was cut off at): a dangling reference"}
_MISSING_MIMIC_LEADER = ("a <mimic joint> names no joint of the file (alex_psyonic_hands: index_q1, where the "
                         "joints are Left_index_q1 and Right_index_q1); the spec's mimic names another existing joint")

LOAD_FAILURES: dict[str, list[dict]] = {
    "finite-screw": [{**_EMPTY, "match": r"has no <link> elements"}],
    "pinocchio": [
        {**_EMPTY, "match": r"does not contain a valid URDF model"},
        {"match": r"parent joint of the mimic joint is not in the kinematic tree",
         "applies": lambda p: bool(mimic_leaders_missing(p)), "fault": "file", "reason": _MISSING_MIMIC_LEADER},
        {"match": r"parent joint of the mimic joint is not in the kinematic tree",
         "applies": lambda p: bool(mimic_leaders_met_later(p)), "fault": "library",
         "reason": "with mimic on, buildModel adds a follower only once its leader is in the model, and its "
         "depth-first walk takes each link's child joints in name order (urdfdom's std::map), so a "
         "follower whose leader sorts after it in the walk (romeo's LFinger21 before its sibling LHand, "
         "talos's gripper_left_inner_double_joint before gripper_left_joint) is refused, whatever the "
         "file's order; URDF does not order joints",
         "file": _PROBES + "mimic_leader_sorted_after.urdf",
         "probe": "tests/test_peer_load_failures.py::test_pinocchio_wants_a_mimic_leader_before_its_follower_in_name_order"},
    ],
    "drake": [{"match": r"must have a name attribute", "applies": unnamed_robot, "fault": "file",
               "reason": "the <robot> has no name, which the spec requires (ur3_empty, a xacro stub with "
               "no <link> either; Drake loads a named robot without links)"},
              _MISSING_TRANSMISSION_JOINT],
    "roboticstoolbox": [_MISSING_TRANSMISSION_JOINT],
    "pytorch-kinematics": [
        {**_EMPTY, "match": r"UnboundLocalError: .*'root_link'"},
        {**_NO_JOINTS, "file": _PROBES + "one_link.urdf",
         "probe": "tests/test_peer_load_failures.py::test_urdf_parser_py_finds_no_root_link_without_joints"},
        {**_TEXTURE, "applies": lambda p: bool(textures_without_filename(p)),
         "file": _PROBES + "texture_without_filename.urdf",
         "probe": "tests/test_peer_load_failures.py::test_urdf_parser_py_refuses_a_texture_without_filename"},
        {**_PR2_TRANSMISSION,
         "probe": "tests/test_peer_load_failures.py::test_urdf_parser_py_refuses_a_pr2_wrist_transmission"},
    ],
    "kinpy": [
        {**_NO_JOINTS, "file": _PROBES + "one_link.urdf",
         "probe": "tests/test_peer_load_failures.py::test_urdf_parser_py_finds_no_root_link_without_joints"},
        # the adapter hands kinpy base.urdf_kinematics_xml, without the <visual> materials
        {**_TEXTURE, "applies": lambda p: bool(textures_without_filename(p, robot_level=True)),
         "file": _PROBES + "texture_without_filename.urdf",
         "probe": "tests/test_peer_load_failures.py::test_urdf_parser_py_refuses_a_texture_without_filename"},
        {**_PR2_TRANSMISSION, "probe": "tests/test_peer_load_failures.py::test_urdf_parser_py_refuses_a_pr2_wrist_transmission"},
    ],
    "pybullet": [
        {"match": r"getLinkState failed", "applies": lambda p: number_of_joints(p) >= 128, "fault": "library",
         "reason": "every URDF joint is a pybullet link, and from 128 links on (tiago_dual: 129) "
         "getLinkState fails for each of them (127 work): a limit of pybullet's shared-memory state, "
         "not of URDF",
         "file": _PROBES + "joints_128.urdf",
         "probe": "tests/test_peers_pybullet.py::test_from_128_joints_on_get_link_state_fails"},
    ],
    "urchin": [
        _MISSING_TRANSMISSION_JOINT,
        {"match": r"invalid mimic joint name", "applies": lambda p: bool(mimic_leaders_missing(p)),
         "fault": "file", "reason": _MISSING_MIMIC_LEADER},
        {"match": r"unsupported operand type\(s\) for \*: 'int' and 'NoneType'", "applies": no_moving_joints,
         "fault": "library",
         "reason": "link_fk_batch takes the batch size from the joint values it is given, and a robot "
         "without a moving joint (hector_quadrotor: one link; iris_simple: fixed rotors) has none, so "
         "np.tile(eye(4), (None, 1, 1)) fails; link_fk (one configuration) works",
         "file": _PROBES + "one_link.urdf",
         "probe": "tests/test_peers_urchin.py::test_link_fk_batch_has_no_batch_size_without_moving_joints"},
        # the adapter hands urchin base.urdf_kinematics_xml, without the <visual> materials
        {"match": r"IsADirectoryError", "applies": lambda p: bool(textures_without_filename(p, robot_level=True)),
         "fault": "library",
         "reason": "Texture._from_xml opens filename '' joined to the URDF's folder as the image "
         "(PIL on a directory); urdfdom skips a texture without filename",
         "file": _PROBES + "texture_without_filename.urdf",
         "probe": "tests/test_peers_urchin.py::test_a_texture_without_filename_opens_the_folder_as_an_image"},
    ],
}
