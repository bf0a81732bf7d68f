"""A small URDF reader: the kinematic tree and nothing else.

``parse_urdf`` turns a URDF into a :class:`~finite_screw.model.KinematicTree`
of links and :class:`~finite_screw.model.Joint` records (the model layer's types). It reads only what kinematics needs -- links, joints,
origins, axes, limits and mimic tags -- and skips visuals, collisions,
inertials, transmissions, gazebo and sensor blocks, which is why it loads
files whose decorations other parsers choke on (a ``<texture>`` without a
file name, a ``<transmission>`` in the old ROS format).

It uses only the standard library's ``xml.etree.ElementTree`` on purpose:
this is the reference the other backends are checked against, so it must
not depend on them.

Anything that cannot become a tree raises :class:`~finite_screw.errors.URDFError`
naming the file (or ``<string>``) and the element; nothing half-built is
returned.

A few choices where URDF is silent or real files are sloppy:

- The XML is read by ``finite_screw.io._xml``: no DOCTYPE or entities; an
  XML declaration after a blank line or a comment is accepted (expat alone
  refuses it).
- A missing ``<origin>`` is the identity, a missing ``<axis>`` is ``1 0 0``;
  an ``<axis/>`` without ``xyz`` on a joint that moves along it is refused
  (the spec requires ``xyz`` there, and MuJoCo refuses it too).
- A ``<limit>`` whose ``lower`` is above ``upper`` (some simulators' files
  mean "no limit") loads as unlimited, with a warning naming the joint, as
  MuJoCo does.
- A ``<robot>`` without a name (the spec requires one; it carries no
  kinematics) is named after the file (``"robot"`` for text), with a warning.
- Numbers above 1e150 in magnitude (``_xml.MAX_ABS``) are refused: the
  screw products would overflow.
- Axes are normalised; a zero axis is an error on a joint that moves along
  it, and is replaced by ``1 0 0`` on ``fixed``/``floating`` joints, which
  ignore it (many exported files write ``0 0 0`` there).
- ``revolute``/``prismatic`` limits take URDF's default 0.0 for a missing
  ``lower``/``upper``; a joint with no ``<limit>`` at all is unbounded.
  ``continuous``, ``floating`` and ``planar`` joints are always unbounded,
  whatever ``<limit>`` says.
- A ``<mimic>`` on a ``fixed`` joint is dropped: there is no coordinate to
  drive. Talos' reduced models fix the gripper joints and keep their mimic
  tags; Pinocchio drops them the same way.
- A mimic leader written without the prefix its follower carries (Alex's
  psyonic hands say ``index_q1`` for ``Left_index_q1``: a xacro macro that
  forgot its prefix) is repaired when exactly one prefixed name fits, with
  a warning. Any other unknown leader is an error.
"""

from __future__ import annotations

import math
import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np

from ..errors import InvalidInputError, NotFoundError, URDFError
from .. import rotations
from ..model import Joint, KinematicTree, Mimic
from . import _xml

__all__ = [
    "JOINT_TYPES",
    "Joint",
    "Mimic",
    "origin_to_matrix",
    "parse_urdf",
    "rpy_to_matrix",
]

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")

# Joints with one coordinate: the only ones a mimic can lead or follow.
_ONE_DOF = ("revolute", "continuous", "prismatic")
# Joints whose motion is defined by their axis (planar: the plane's normal).
_USES_AXIS = ("revolute", "continuous", "prismatic", "planar")
_BOUNDED = ("revolute", "prismatic")


# --------------------------------------------------------------------------
# Rotations
# --------------------------------------------------------------------------


def _vector3(value, what: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        v = None
    if v is None or v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InvalidInputError(f"{what} must be 3 finite numbers, got {value!r}")
    return v


def rpy_to_matrix(rpy) -> np.ndarray:
    """The (3, 3) rotation of URDF's ``rpy``: fixed-axis roll, pitch, yaw.

    Roll turns about x first, then pitch about the fixed y, then yaw about the
    fixed z, so ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``. One rotation of 3
    finite numbers (InvalidInputError otherwise); the batched form is
    :func:`finite_screw.rotations.rpy_to_matrix`.
    """
    return rotations.rpy_to_matrix(*_vector3(rpy, "rpy"))


def origin_to_matrix(xyz, rpy) -> np.ndarray:
    """The (4, 4) homogeneous transform of ``<origin xyz=... rpy=...>``."""
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(rpy)
    T[:3, 3] = _vector3(xyz, "xyz")
    return T


# --------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------


class _Context:
    """Builds error messages that name the file and the element."""

    def __init__(self, label: str):
        self.label = label

    def error(self, where: str, message: str) -> URDFError:
        return URDFError(f"{self.label}: {where}: {message}")


def _read(source) -> tuple[ET.Element, str]:
    """Parse ``source`` (a path, or URDF text) into its root element."""
    if isinstance(source, (str, bytes)):
        # Text that opens with '<' (after whitespace and a byte-order mark) is
        # XML; anything else is a path. No URDF path starts with '<'.
        stripped = source.lstrip(b" \t\r\n\xef\xbb\xbf" if isinstance(source, bytes) else " \t\r\n\ufeff")
        if stripped[:1] in ("<", b"<"):
            return _parse_xml(stripped, "<string>"), "<string>"
    elif not isinstance(source, os.PathLike):
        raise URDFError(f"expected a URDF path or URDF text, got {type(source).__name__}")

    path = os.fsdecode(source)
    shown = path if len(path) <= 200 else path[:200] + "..."
    if not os.path.isfile(path):
        raise URDFError(
            f"{shown}: no such file (pass a path to a .urdf file, or the URDF text itself starting with '<')"
        )
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise URDFError(f"{shown}: cannot read: {e.strerror or e}") from e
    return _parse_xml(data, path), path


def _parse_xml(text, label: str) -> ET.Element:
    # The shared hardened parser: no DOCTYPE or entities; an XML declaration
    # after a blank line or a comment is accepted (see the module docstring).
    try:
        return _xml.parse(text, label)[0]
    except ValueError as e:
        # reads like "malformed XML: mismatched tag: line 7, column 4".
        raise URDFError(f"{label}: {e}") from None


def _floats(ctx: _Context, where: str, text: str | None, n: int, default) -> np.ndarray:
    """``n`` finite numbers from a space-separated attribute."""
    if text is None:
        return np.array(default, dtype=np.float64)
    parts = text.split()
    try:
        values = np.array([float(p) for p in parts], dtype=np.float64)
    except ValueError:
        hint = " (an unexpanded xacro expression? run xacro first)" if "$" in text else ""
        raise ctx.error(where, f"{text!r} is not {n} numbers{hint}") from None
    if len(values) != n:
        raise ctx.error(where, f"expected {n} numbers, got {len(values)} in {text!r}")
    if not np.all(np.isfinite(values)):
        raise ctx.error(where, f"non-finite number in {text!r}")
    if np.any(np.abs(values) > _xml.MAX_ABS):
        raise ctx.error(where, f"{text!r} has a value above {_xml.MAX_ABS:g} in magnitude "
                               "(it would overflow the screw products)")
    return values


def _float(ctx: _Context, where: str, text: str | None, default):
    """One number (infinities allowed, NaN not), or ``default`` if absent."""
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        hint = " (an unexpanded xacro expression? run xacro first)" if "$" in text else ""
        raise ctx.error(where, f"{text!r} is not a number{hint}") from None
    if math.isnan(value):
        raise ctx.error(where, "NaN is not allowed")
    if math.isfinite(value) and abs(value) > _xml.MAX_ABS:
        raise ctx.error(where, f"{text!r} is above {_xml.MAX_ABS:g} in magnitude (it would overflow the screw products)")
    return value


def _link_of(ctx: _Context, joint: ET.Element, tag: str, where: str, ns: str) -> str:
    element = joint.find(ns + tag)
    if element is None or not element.get("link"):
        raise ctx.error(where, f'has no <{tag} link="..."/>')
    return element.get("link")


def _parse_joint(ctx: _Context, element: ET.Element, index: int, ns: str) -> Joint:
    name = element.get("name")
    if not name:
        raise ctx.error(f"<joint> #{index + 1}", "has no name")
    where = f"joint {name!r}"

    jtype = element.get("type")
    if jtype not in JOINT_TYPES:
        raise ctx.error(where, f"unknown type {jtype!r} (expected one of {', '.join(JOINT_TYPES)})")

    parent = _link_of(ctx, element, "parent", where, ns)
    child = _link_of(ctx, element, "child", where, ns)

    origin_el = element.find(ns + "origin")
    get = origin_el.get if origin_el is not None else (lambda key: None)
    xyz = _floats(ctx, f"{where} <origin xyz>", get("xyz"), 3, (0.0, 0.0, 0.0))
    rpy = _floats(ctx, f"{where} <origin rpy>", get("rpy"), 3, (0.0, 0.0, 0.0))
    origin = origin_to_matrix(xyz, rpy)

    axis_el = element.find(ns + "axis")
    axis_text = axis_el.get("xyz") if axis_el is not None else None
    if axis_el is not None and axis_text is None and jtype in _USES_AXIS:
        # The spec's default 1 0 0 is for a missing <axis>; an <axis/> without
        # xyz is a mistake whose intent is unknown (MuJoCo refuses it too).
        raise ctx.error(where, '<axis> has no xyz="..." (a missing <axis> means 1 0 0; an empty one is refused)')
    axis = _floats(ctx, f"{where} <axis xyz>", axis_text, 3, (1.0, 0.0, 0.0))
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        if jtype in _USES_AXIS:
            raise ctx.error(where, f"a {jtype} joint needs a non-zero <axis>, got {axis_text!r}")
        axis = np.array([1.0, 0.0, 0.0])  # ignored by fixed/floating joints
    else:
        axis = axis / norm

    limit_el = element.find(ns + "limit")
    lget = limit_el.get if limit_el is not None else (lambda key: None)
    velocity = _float(ctx, f"{where} <limit velocity>", lget("velocity"), None)
    effort = _float(ctx, f"{where} <limit effort>", lget("effort"), None)
    if jtype in _BOUNDED and limit_el is not None:
        lower = _float(ctx, f"{where} <limit lower>", lget("lower"), 0.0)
        upper = _float(ctx, f"{where} <limit upper>", lget("upper"), 0.0)
        if lower > upper:
            # Some simulators' files write lower > upper for "no limit";
            # MuJoCo and Pinocchio load them. So do we, unlimited, and say so.
            warnings.warn(f"{ctx.label}: joint {name!r}: <limit> lower {lower} is above upper {upper}; "
                          "read as unlimited", stacklevel=3)
            lower, upper = -math.inf, math.inf
    else:
        lower, upper = -math.inf, math.inf

    mimic = None
    mimic_el = element.find(ns + "mimic")
    if mimic_el is not None and jtype != "fixed":  # see the module docstring
        if jtype not in _ONE_DOF:
            raise ctx.error(where, f"a {jtype} joint cannot mimic another joint")
        leader = mimic_el.get("joint")
        if not leader:
            raise ctx.error(where, '<mimic> has no joint="..."')
        mimic = Mimic(
            joint=leader,
            multiplier=_float(ctx, f"{where} <mimic multiplier>", mimic_el.get("multiplier"), 1.0),
            offset=_float(ctx, f"{where} <mimic offset>", mimic_el.get("offset"), 0.0),
        )
        if not (math.isfinite(mimic.multiplier) and math.isfinite(mimic.offset)):
            raise ctx.error(where, "<mimic> multiplier and offset must be finite")

    origin.setflags(write=False)
    axis.setflags(write=False)
    return Joint(name, jtype, parent, child, origin, axis, lower, upper, velocity, effort, mimic)


def _find_leader(name: str, leader: str, joints: dict[str, Joint]) -> str | None:
    """The leader a prefix-less mimic tag meant, if exactly one fits.

    ``Left_index_q2`` mimicking ``index_q1`` means ``Left_index_q1`` when that
    joint exists: the follower's own prefix was left off.
    """
    fits = {
        name[:k] + leader
        for k in range(1, len(name))
        if name[:k] + leader in joints and name[:k] + leader != name
    }
    return fits.pop() if len(fits) == 1 else None


def _resolve_mimics(ctx: _Context, joints: list[Joint]) -> list[Joint]:
    by_name = {j.name: j for j in joints}
    out, repaired = [], []
    for j in joints:
        if j.mimic is not None and j.mimic.joint not in by_name:
            fixed = _find_leader(j.name, j.mimic.joint, by_name)
            if fixed is None:
                where = f"joint {j.name!r}"
                raise ctx.error(where, str(NotFoundError("mimic leader", j.mimic.joint, by_name)))
            repaired.append(f"{j.name!r} -> {fixed!r} (file says {j.mimic.joint!r})")
            j = replace(j, mimic=replace(j.mimic, joint=fixed))
            by_name[j.name] = j
        out.append(j)
    if repaired:
        warnings.warn(
            f"{ctx.label}: mimic leaders that do not exist were read with the follower's prefix: "
            + ", ".join(repaired),
            stacklevel=3,
        )

    for j in out:
        if j.mimic is None:
            continue
        where = f"joint {j.name!r}"
        leader = by_name[j.mimic.joint]
        if leader.type not in _ONE_DOF:
            raise ctx.error(where, f"mimics {leader.type} joint {leader.name!r}; only revolute, continuous and prismatic joints can lead")
        # Follow the chain of leaders: it must end at a joint of its own.
        seen = [j.name]
        while leader.mimic is not None:
            if leader.name in seen:
                raise ctx.error(where, f"mimic tags form a cycle: {' -> '.join(seen + [leader.name])}")
            seen.append(leader.name)
            leader = by_name[leader.mimic.joint]
    return out


def _check_tree(ctx: _Context, links: list[str], joints: list[Joint]) -> str:
    """Check that the joints make ``links`` one tree; return its root."""
    known = set(links)
    parent_joint: dict[str, Joint] = {}
    for j in joints:
        where = f"joint {j.name!r}"
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in known:
                raise ctx.error(where, f"its {role} link {link!r} is not defined")
        if j.parent == j.child:
            raise ctx.error(where, f"connects link {j.child!r} to itself")
        if j.child in parent_joint:
            raise ctx.error(
                f"link {j.child!r}",
                f"has two parent joints, {parent_joint[j.child].name!r} and {j.name!r}",
            )
        parent_joint[j.child] = j

    # Every link below a root is reachable from it; a link that is not sits on
    # a cycle (or hangs below one), since each link has at most one parent.
    roots = [link for link in links if link not in parent_joint]
    children: dict[str, list[str]] = {link: [] for link in links}
    for j in joints:
        children[j.parent].append(j.child)
    reached, stack = set(roots), list(roots)
    while stack:
        for child in children[stack.pop()]:
            if child not in reached:
                reached.add(child)
                stack.append(child)
    if len(reached) < len(links):
        link = next(link for link in links if link not in reached)
        loop = []
        while link not in loop:  # walk up until a link repeats
            loop.append(link)
            link = parent_joint[link].parent
        cycle = [parent_joint[l].name for l in reversed(loop[loop.index(link) :])]
        names = " -> ".join(repr(n) for n in cycle + cycle[:1])
        raise ctx.error(f"joint {cycle[0]!r}", f"the joints form a cycle: {names}")

    if len(roots) > 1:
        shown = ", ".join(repr(r) for r in roots[:10]) + (", ..." if len(roots) > 10 else "")
        raise ctx.error(
            "<robot>",
            f"{len(roots)} root links (links that are no joint's child): {shown}; a URDF tree has exactly one",
        )
    return roots[0]


def parse_urdf(source: str | bytes | os.PathLike) -> KinematicTree:
    """Read the kinematic tree of a URDF.

    ``source`` is a path to a ``.urdf`` file, or the URDF text itself (``str``
    or ``bytes`` whose first non-blank character is ``<``).
    """
    root, label = _read(source)
    ctx = _Context(label)

    # Tags carry the root's namespace, if any (xmlns="..."); elements in other
    # namespaces (xacro:*, gazebo plugins) are not ours and are skipped.
    ns = root.tag[: root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    if root.tag != ns + "robot":
        raise ctx.error(f"<{root.tag[len(ns):]}>", "the root element must be <robot>")

    link_elements = root.findall(ns + "link")
    if not link_elements:
        raise ctx.error("<robot>", "has no <link> elements: an empty URDF (or a xacro file that was not expanded)")
    name = root.get("name")
    if not name:
        # The name carries no kinematics; the spec requires it, real exports forget it.
        name = os.path.splitext(os.path.basename(label))[0] if label != "<string>" else "robot"
        warnings.warn(f"{label}: <robot> has no name; named {name!r}", stacklevel=2)

    links: list[str] = []
    for i, element in enumerate(link_elements):
        link = element.get("name")
        if not link:
            raise ctx.error(f"<link> #{i + 1}", "has no name")
        if link in links:
            raise ctx.error(f"link {link!r}", "is defined twice")
        links.append(link)

    joints: list[Joint] = []
    seen: set[str] = set()
    for i, element in enumerate(root.findall(ns + "joint")):
        joint = _parse_joint(ctx, element, i, ns)
        if joint.name in seen:
            raise ctx.error(f"joint {joint.name!r}", "is defined twice")
        seen.add(joint.name)
        joints.append(joint)

    root_link = _check_tree(ctx, links, joints)
    joints = _resolve_mimics(ctx, joints)
    closures = _ball_constraints(root, label, links)
    return KinematicTree(name=name, source=label, links=tuple(links), joints=tuple(joints), root=root_link,
                         closures=closures)


def _ball_constraints(root: ET.Element, label: str, links: list[str]) -> tuple:
    """Drake's ``<drake:ball_constraint>`` (children ``drake:ball_constraint_body_A/B``
    with ``name=``, ``drake:ball_constraint_p_AP/p_BQ`` with ``value=``, as Drake's URDF
    parser reads them): a ``point`` closure, P on body A coinciding with Q on body B
    (docs/mechanisms.md)."""
    from .equality import Closure

    out = []
    for k, el in enumerate(root.findall("drake:ball_constraint")):
        parts = {}
        for tag, key in (("body_A", "name"), ("body_B", "name"), ("p_AP", "value"), ("p_BQ", "value")):
            sub = el.find(f"drake:ball_constraint_{tag}")
            if sub is None or sub.get(key) is None:
                raise URDFError(f"{_xml.where(el, label)}: needs <drake:ball_constraint_{tag} {key}=...>")
            if key == "name":
                if sub.get(key) not in links:
                    raise URDFError(f"{_xml.where(sub, label)}: names no link: {sub.get(key)!r}")
                parts[tag] = sub.get(key)
            else:
                parts[tag] = _xml.floats(sub.get(key), 3, _xml.where(sub, label), URDFError)
        T_a, T_b = np.eye(4), np.eye(4)
        T_a[:3, 3], T_b[:3, 3] = parts["p_AP"], parts["p_BQ"]
        n = _xml.line(el)
        out.append(Closure(el.get("name") or f"ball_constraint{k}", "point", parts["body_A"], parts["body_B"],
                           T_a, T_b, source=f"{_xml.file_of(el, label)}{f':{n}' if n else ''}"))
    return tuple(out)


def __getattr__(name: str):
    # ``URDFModel``, the reader's old name for its result, is deprecated: every
    # reader returns a ``finite_screw.model.KinematicTree``.
    if name == "URDFModel":
        warnings.warn("finite_screw.io.urdf.URDFModel is deprecated: use finite_screw.model.KinematicTree",
                      DeprecationWarning, stacklevel=2)
        return KinematicTree
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
