"""An SDF (SDFormat) reader: the kinematic tree of one model.

``parse_sdf(source, model=None)`` reads a ``<model>`` (directly below
``<sdf>``, or in a ``<world>``; ``model`` picks one by name when there are
several) into the model layer's :class:`~finite_screw.model.KinematicTree`,
on the hardened XML parser of ``finite_screw.io._xml``.

Frames (SDFormat 1.7+ semantics; docs/sdf.md has the rules by version):

- ``<pose relative_to="F">x y z roll pitch yaw</pose>`` (``degrees="true"``
  and ``rotation_format="quat_xyzw"`` with 7 values also read); the
  rotation is fixed-axis roll, pitch, yaw as in URDF;
- the default ``relative_to``: a link's, a nested model's and an
  ``attached_to``-less ``<frame>``'s is the enclosing model frame; a
  joint's is its child link; a ``<frame attached_to>``'s is that frame;
- names inside a nested model are scoped ``inner::name``; ``__model__`` is
  the enclosing model's frame; ``world`` is the world frame; a partially
  flattened name (``M1::L1``, a ``<frame name="M1::__model__">``) is an
  ordinary name of the enclosing scope;
- ``<axis><xyz>`` (default ``0 0 1``): SDFormat 1.4 in the parent model
  frame; 1.5-1.6 in the joint frame, or the model frame with
  ``<use_parent_model_frame>true``; 1.7+ in the joint frame unless
  ``expressed_in`` names another frame.

Leniency as libsdformat's, each case with an :class:`~finite_screw.errors.SDFWarning`
naming the file, element and line: an element newer than the declared version
(``relative_to`` or ``expressed_in`` before 1.7, ``screw_thread_pitch``
before 1.10) is read by the newest rules, as libsdformat upgrades every
file; a ``<velocity>`` or ``<effort>`` whose number is followed by stray
characters is read as the number. Numbers kinematics uses (poses, axes,
position limits, pitches) stay strict.

Joints: ``revolute`` (``<limit>`` lower/upper; limits at or beyond ``+-1e16``
(SDFormat's defaults, Gazebo's +-DBL_MAX) mean unlimited; ``<velocity>`` and
``<effort>``, whose default -1, as any negative value, means none),
``continuous``, ``prismatic``, ``fixed``, ``screw`` (the screw kind:
``<screw_thread_pitch>`` in m/rev, or the older ``<thread_pitch>`` in rad/m
with Gazebo-classic's sign, read as Drake reads them; docs/sdf.md),
``ball`` (the ball kind: ``q = [qx qy qz qw]`` turns the child about the
joint frame's origin, in the joint frame's axes; a hidden node
``<child>/<name>`` carries the joint frame when its axes are not the
child link's) and
``universal`` / ``revolute2`` (two revolute joints: ``<name>`` about
``<axis>``, then ``<name>::axis2`` about ``<axis2>``, with a hidden node
``<child>/<name>`` between them). ``gearbox`` joints and joints that close a
loop are recorded as closures, not edges (``_loop_closures``,
``_gearbox_closures``); ``<include>`` (model URIs need resolving) is refused.

Loops (docs/sdf.md, "Loops"; ``finite_screw.io.equality.Closure`` records in
``KinematicTree.closures``, in file order):

- each link keeps its first parent joint in file order as its tree joint,
  unless that one cannot reach the root (a cycle of first parents), where its
  first parent joint that can is taken; every other parent joint is a loop
  joint. A revolute, continuous, prismatic, ball, fixed, universal or
  revolute2 loop joint becomes a ``joint`` closure between its parent and
  child links, the anchors being the joint frame (turned so that z is the
  axis) in each link; a screw loop joint is refused;
- a ``gearbox`` joint becomes a ``coupling`` of the two joints that hang its
  parent and child links from ``<gearbox_reference_body>`` (SDFormat's
  ``theta_2 = -gearbox_ratio * theta_1``);
- Drake's ``<drake:ball_constraint>`` becomes a ``point`` closure.

SDFormat has no actuators: ``actuated`` stays empty.

The tree's root is ``world``; a link that no joint moves is welded to the
world at its pose (SDF would make it a free body: ``floating_base`` or a
joint to ``world`` says otherwise). Everything else (visuals, collisions,
inertials, sensors, plugins) is skipped.

Bad input raises :class:`~finite_screw.errors.SDFError` naming the file,
the element and its line; nothing half-built is returned.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import SDFError, SDFWarning
from ..model import Joint, KinematicTree
from ..rotations import matrix_from_quaternion, rpy_to_matrix
from . import _xml

__all__ = ["parse_sdf"]

_TYPES = ("revolute", "continuous", "prismatic", "fixed", "ball", "universal", "revolute2", "screw", "gearbox")
#: Loop joint types and the closure joint_type that records them (finite_screw.io.equality.JOINT_ROWS);
#: a revolute2 loop constrains what a universal one does (two hinges in series, 4 rows).
_LOOP_TYPES = {"revolute": "revolute", "continuous": "continuous", "prismatic": "prismatic", "ball": "ball",
               "fixed": "fixed", "universal": "universal", "revolute2": "universal"}
#: Limits at or beyond this magnitude mean none: SDFormat's default limits are
#: +-1e16, and Gazebo writes +-DBL_MAX (1.79769e+308) for "no limit".
_UNLIMITED = 1e16
_X = np.array([1.0, 0.0, 0.0])
_X.setflags(write=False)
_Z = np.array([0.0, 0.0, 1.0])  # SDFormat's default <xyz> (URDF's is 1 0 0)
_Z.setflags(write=False)
#: SDFormat's default screw_thread_pitch: 1 m per revolution, right-handed (libsdformat, Drake).
_DEFAULT_SCREW_THREAD_PITCH = 1.0


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


class _Reader:
    def __init__(self, label: str, version: tuple[int, int]):
        self.label = label
        self.version = version
        self.modern = version >= (1, 7)
        # frame name -> (element, relative_to name or None, X_relative_frame, kind)
        self.frames: dict[str, tuple] = {"world": (None, None, np.eye(4), "world")}
        self.attached: dict[str, str] = {}  # frame -> the frame it is attached to (to find a link)
        self.links: list[str] = []
        self.joints: list[tuple] = []  # (element, scope, scoped name)
        self.balls: list[tuple] = []  # (<drake:ball_constraint> element, scope)
        self.resolved: dict[str, np.ndarray] = {"world": np.eye(4)}

    def error(self, element, message) -> SDFError:
        return SDFError(f"{_xml.where(element, self.label)}: {message}")

    def warn(self, element, message) -> None:
        # Point the warning at the first caller outside this module (the message names the file's line).
        frame, level = sys._getframe(0), 1
        while frame is not None and frame.f_code.co_filename == __file__:
            frame, level = frame.f_back, level + 1
        warnings.warn(SDFWarning(f"{_xml.where(element, self.label)}: {message}"), stacklevel=level)

    def newer(self, element, what: str, since: tuple[int, int]) -> None:
        """libsdformat upgrades every file to its newest version, so an element
        newer than the declared version is read by the newest rules: said here."""
        if self.version < since:
            self.warn(element, f"{what} needs SDFormat {since[0]}.{since[1]} or later (the file declares "
                               f"{self.version[0]}.{self.version[1]}); read by the newest rules, as libsdformat does")

    def pose(self, element: ET.Element, scope: str, default_parent: str):
        """``(relative_to frame, X)`` of an element's ``<pose>``."""
        p = element.find("pose")
        if p is None:
            return default_parent, np.eye(4)
        rel = p.get("relative_to")
        if rel:
            self.newer(p, "relative_to", (1, 7))
        text = (p.text or "").strip() or "0 0 0 0 0 0"
        fmt = p.get("rotation_format", "euler_rpy")
        what = f"{_xml.where(p, self.label)}"
        T = np.eye(4)
        if fmt == "quat_xyzw":
            v = _xml.floats(text, 7, what, SDFError)
            q = v[3:]
            n = np.linalg.norm(q)
            if n < 1e-12:
                raise self.error(p, f"the quaternion of {text!r} is zero")
            T[:3, :3] = matrix_from_quaternion([q[3], q[0], q[1], q[2]])  # xyzw -> wxyz
        elif fmt == "euler_rpy":
            v = _xml.floats(text, 6, what, SDFError)
            angles = np.radians(v[3:]) if p.get("degrees") == "true" else v[3:]
            T[:3, :3] = rpy_to_matrix(*angles)
        else:
            raise self.error(p, f"unknown rotation_format {fmt!r}")
        T[:3, 3] = v[:3]
        return (self.scoped(scope, rel, p) if rel else default_parent), T

    def scoped(self, scope: str, name: str, element) -> str:
        if name == "world":
            return "world"
        if name == "__model__":
            return scope + "__model__"
        return scope + name

    def add_frame(self, element, name: str, rel: str, X: np.ndarray, kind: str):
        if name in self.frames:
            raise self.error(element, f"the name {name!r} is used twice")
        self.frames[name] = (element, rel, X, kind)

    def read_model(self, element: ET.Element, scope: str, parent_frame: str, outer: str = ""):
        """Collect the frames, links and joints of a model (recursively);
        its own pose is in the enclosing scope ``outer``."""
        name = element.get("name")
        if not name:
            raise self.error(element, "has no name")
        rel, X = self.pose(element, outer, parent_frame)
        me = scope + "__model__" if not scope or scope.endswith("::") else scope
        self.add_frame(element, me, rel, X, "model")
        for child in element:
            if child.tag == "include":
                raise self.error(child, "<include> is not supported (model URIs would need resolving)")
            if child.tag == "link":
                n = child.get("name")
                if not n:
                    raise self.error(child, "has no name")
                r, X = self.pose(child, scope, me)
                self.add_frame(child, scope + n, r, X, "link")
                self.links.append(scope + n)
            elif child.tag == "frame":
                n = child.get("name")
                if not n:
                    raise self.error(child, "has no name")
                att = child.get("attached_to")
                att = self.scoped(scope, att, child) if att else me
                r, X = self.pose(child, scope, att)
                self.add_frame(child, scope + n, r, X, "frame")
                self.attached[scope + n] = att
            elif child.tag == "model":
                inner = scope + child.get("name", "") + "::"
                self.read_model(child, inner, me, scope)
                # The nested model's own name is a frame of the outer scope.
                self.frames[scope + child.get("name")] = (child, inner + "__model__", np.eye(4), "alias")
            elif child.tag == "joint":
                self.joints.append((child, scope, me))
            elif child.tag == "drake:ball_constraint":
                self.balls.append((child, scope))

    def world_pose(self, name: str, element=None, stack=()) -> np.ndarray:
        if name in self.resolved:
            return self.resolved[name]
        if name not in self.frames:
            raise self.error(element, f"frame {name!r} is not defined") if element is not None else \
                SDFError(f"{self.label}: frame {name!r} is not defined")
        if name in stack:
            raise self.error(self.frames[name][0], f"poses form a cycle: {' -> '.join(stack + (name,))}")
        el, rel, X, _ = self.frames[name]
        T = self.world_pose(rel, el, stack + (name,)) @ X
        self.resolved[name] = T
        return T

    def link_of(self, name: str, element) -> str:
        seen = set()
        while name in self.frames and self.frames[name][3] in ("frame", "alias", "joint"):
            if name in seen:
                raise self.error(element, f"frame {name!r} is attached in a cycle")
            seen.add(name)
            name = self.attached.get(name) or self.frames[name][1]
        if name == "world" or (name in self.frames and self.frames[name][3] == "link"):
            return name
        if name.endswith("__model__"):
            raise self.error(element, f"{name!r} is a model frame, not a link")
        raise self.error(element, f"{name!r} is not a link or frame")

    def read_joints(self):
        # Joint frames first: their names can be relative_to targets.
        records = []
        for el, scope, me in self.joints:
            n = el.get("name")
            if not n:
                raise self.error(el, "has no name")
            jtype = el.get("type")
            if jtype not in _TYPES:
                raise self.error(el, f"unknown joint type {jtype!r} (expected one of {', '.join(_TYPES)})")
            names = {}
            for tag in ("parent", "child"):
                t = el.find(tag)
                if t is None or not (t.text or "").strip():
                    raise self.error(el, f"has no <{tag}>")
                names[tag] = self.scoped(scope, t.text.strip(), t)
            rel, X = self.pose(el, scope, names["child"])
            self.add_frame(el, scope + n, rel, X, "joint")
            self.attached[scope + n] = names["child"]
            records.append((el, scope, me, scope + n, jtype, names))
        return records

    def axis(self, el, tag: str, scope: str, me: str, joint_frame: str) -> tuple[np.ndarray, ET.Element]:
        """The world direction of a joint's ``<axis>`` (or ``<axis2>``), by the
        file's version (docs/sdf.md): 1.4 in the parent model frame; 1.5-1.6 in
        the joint frame unless ``use_parent_model_frame``; 1.7+ ``expressed_in``
        (default the joint frame). ``<xyz>`` defaults to ``0 0 1``."""
        a = el.find(tag)
        if a is None:
            raise self.error(el, f"a {el.get('type')} joint needs <{tag}>")
        xyz = a.find("xyz")
        if xyz is None:
            v, where_el = _Z, a
        else:
            v = _xml.floats((xyz.text or "").strip(), 3, _xml.where(xyz, self.label), SDFError)
            where_el = xyz
        n = np.linalg.norm(v)
        if n < 1e-12:
            raise self.error(xyz, f"the axis {xyz.text!r} is zero")
        upm = a.find("use_parent_model_frame")
        expressed = xyz.get("expressed_in") if xyz is not None else None
        if expressed:
            self.newer(xyz, "expressed_in", (1, 7))
            frame = self.scoped(scope, expressed, xyz)
        elif self.modern:
            if upm is not None:
                self.warn(upm, "use_parent_model_frame was removed in SDFormat 1.7 (use expressed_in); ignored, "
                               "as libsdformat does")
            frame = joint_frame
        elif upm is not None:
            self.newer(upm, "use_parent_model_frame", (1, 5))
            frame = me if (upm.text or "").strip() in ("true", "1") else joint_frame
        else:
            # 1.4: "the joint axis specified in the parent model frame" (its 1.5 converter adds
            # use_parent_model_frame=true); 1.5-1.6: the joint frame.
            frame = me if self.version < (1, 5) else joint_frame
        return self.world_pose(frame, where_el)[:3, :3] @ (v / n), a

    def limits(self, axis_el) -> tuple[float, float, float | None, float | None]:
        """``(lower, upper, velocity, effort)`` of an axis' ``<limit>``.

        Position limits at or beyond +-1e16 (DBL_MAX included) mean none; NaN
        and stray characters there are refused. Velocity and effort, which
        kinematics does not use, are read as libsdformat reads them: the
        leading number, with a warning when characters follow it."""
        lim = axis_el.find("limit")

        def element(tag):
            return lim.find(tag) if lim is not None else None

        def position(tag):
            e = element(tag)
            return None if e is None else _xml.number((e.text or "").strip(), _xml.where(e, self.label), SDFError,
                                                      allow_inf=True, limit=math.inf)

        def rate(tag):
            e = element(tag)
            if e is None:
                return None
            value, rest = _xml.lenient_number((e.text or "").strip(), _xml.where(e, self.label), SDFError)
            if rest:
                self.warn(e, f"{e.text.strip()!r}: read as {value!r}, ignoring {rest!r} (as libsdformat does)")
            return value if 0 <= value < math.inf else None  # SDFormat's -1 (any negative) means none

        lo, hi = position("lower"), position("upper")
        finite = lambda v: v is not None and abs(v) < _UNLIMITED  # noqa: E731
        return (lo if finite(lo) else -math.inf, hi if finite(hi) else math.inf, rate("velocity"), rate("effort"))

    def pitch(self, el) -> float:
        """A screw joint's translation per radian (m/rad; docs/sdf.md), as Drake
        reads it through libsdformat: ``<screw_thread_pitch>`` (1.10+, metres per
        revolution, right-handed) / 2 pi; else the older ``<thread_pitch>``
        (radians per metre, Gazebo-classic's sign: positive is left-handed) as
        -1 / thread_pitch; else the default 1 m/rev."""
        new, old = el.find("screw_thread_pitch"), el.find("thread_pitch")
        if new is not None:
            self.newer(new, "screw_thread_pitch", (1, 10))
            per_rev = _xml.number((new.text or "").strip(), _xml.where(new, self.label), SDFError)
            return per_rev / (2 * math.pi)
        if old is not None:
            rad_per_m = _xml.number((old.text or "").strip(), _xml.where(old, self.label), SDFError)
            if rad_per_m == 0:
                raise self.error(old, "a thread_pitch of 0 rad/m is an infinite translation per turn")
            return -1.0 / rad_per_m
        return _DEFAULT_SCREW_THREAD_PITCH / (2 * math.pi)


def _source(source):
    if isinstance(source, (str, bytes)):
        stripped = source.lstrip(b" \t\r\n\xef\xbb\xbf" if isinstance(source, bytes) else " \t\r\n\ufeff")
        if stripped[:1] in ("<", b"<"):
            return source, "<string>"
    elif not isinstance(source, os.PathLike):
        raise SDFError(f"expected an SDF path or SDF text, got {type(source).__name__}")
    path = os.fsdecode(source)
    if not os.path.isfile(path):
        raise SDFError(f"{path[:200]}: no such file (pass a path to an SDF file, or the SDF text starting with '<')")
    try:
        with open(path, "rb") as f:
            return f.read(), path
    except OSError as e:
        raise SDFError(f"{path[:200]}: cannot read: {e.strerror or e}") from None


def parse_sdf(source: str | bytes | os.PathLike, model: str | None = None) -> KinematicTree:
    """Read the kinematic tree of one SDF model (a path, or the SDF text).

    ``model`` names the model when the file holds several (below ``<sdf>``
    or in a ``<world>``); by default the only one.
    """
    data, label = _source(source)
    try:
        root, _ = _xml.parse(data, label)
    except ValueError as e:
        raise SDFError(f"{label}: {e}") from None
    if root.tag != "sdf":
        raise SDFError(f"{_xml.where(root, label)}: the root element must be <sdf>")
    try:
        version = tuple(int(x) for x in root.get("version", "1.9").split(".")[:2])
    except ValueError:
        raise SDFError(f"{_xml.where(root, label)}: version {root.get('version')!r} is not a number") from None
    models = [m for m in root if m.tag == "model"] + [m for w in root if w.tag == "world" for m in w if m.tag == "model"]
    if not models:
        raise SDFError(f"{_xml.where(root, label)}: has no <model>")
    names = [m.get("name") for m in models]
    if model is None:
        if len(models) > 1:
            raise SDFError(f"{label}: holds {len(models)} models ({', '.join(map(str, names))}); pass model=")
        element = models[0]
    elif model in names:
        element = models[names.index(model)]
    else:
        from ..errors import NotFoundError

        raise SDFError(f"{label}: {NotFoundError('model', model, [n for n in names if n])}")

    r = _Reader(label, version)
    r.read_model(element, "", "world")
    records = r.read_joints()
    if not r.links:
        raise SDFError(f"{_xml.where(element, label)}: has no <link>")

    # Joints as the tree's edges; the rest close loops (docs/sdf.md, "Loops").
    incoming: dict[str, list[tuple]] = {}
    gearboxes = []
    for rec in records:
        el, scope, me, jname, jtype, names = rec
        parent, child = r.link_of(names["parent"], el), r.link_of(names["child"], el)
        if child == "world":
            raise r.error(el, "the world cannot be a child")
        if parent == child:
            raise r.error(el, f"connects link {child!r} to itself")
        if jtype == "gearbox":  # a coupling of two joints, no edge (docs/sdf.md)
            gearboxes.append((*rec, parent, child))
            continue
        incoming.setdefault(child, []).append((*rec, parent))
    parent_of = _spanning_tree(r.links, incoming)
    loops = [rec for child, recs in incoming.items() for rec in recs if rec is not parent_of.get(child)]

    links, roles, joints = ["world"], {"world": "link"}, []
    T_link = {name: r.world_pose(name) for name in r.links}
    T_link["world"] = np.eye(4)

    def frozen(a):
        a = np.array(a, dtype=float)
        a.setflags(write=False)
        return a

    done = {"world"}
    children: dict[str, list[str]] = {}
    for link in r.links:
        p = parent_of[link][-1] if link in parent_of else "world"
        children.setdefault(p, []).append(link)
    stack = list(reversed(children.get("world", [])))
    while stack:
        link = stack.pop()
        done.add(link)
        if link not in parent_of:
            links.append(link)
            joints.append(Joint(f"{link}:weld", "fixed", "world", link, frozen(T_link[link]), _X, -math.inf, math.inf,
                                None, None, None))
        else:
            el, scope, me, jname, jtype, names, parent = parent_of[link]
            T_child, T_joint = T_link[link], r.world_pose(jname)
            origin = _inv(T_link[parent]) @ T_child
            point = (_inv(T_child) @ T_joint[:, 3])[:3]
            if jtype == "fixed":
                links.append(link)
                joints.append(Joint(jname, "fixed", parent, link, frozen(origin), _X, -math.inf, math.inf, None, None,
                                    None))
            elif jtype == "ball" and np.allclose(T_joint[:3, :3], T_child[:3, :3], rtol=0, atol=1e-15):
                links.append(link)
                joints.append(Joint(jname, "ball", parent, link, frozen(origin), _X, -math.inf, math.inf, None, None,
                                    None, point=frozen(point)))
            elif jtype == "ball":
                # The quaternion turns in the joint frame's axes: a hidden node at the joint frame.
                node = f"{link}/{jname}"
                links += [node, link]
                roles[node] = "hidden"
                joints.append(Joint(jname, "ball", parent, node, frozen(_inv(T_link[parent]) @ T_joint), _X, -math.inf,
                                    math.inf, None, None, None))
                joints.append(Joint(f"{jname}:fixed", "fixed", node, link, frozen(_inv(T_joint) @ T_child), _X,
                                    -math.inf, math.inf, None, None, None))
            else:
                axes = ["axis"] + (["axis2"] if jtype in ("universal", "revolute2") else [])
                up, prev = parent, origin
                for k, tag in enumerate(axes):
                    a_world, a_el = r.axis(el, tag, scope, me, jname)
                    a_child = T_child[:3, :3].T @ a_world
                    lo, hi, velocity, effort = r.limits(a_el) \
                        if jtype in ("revolute", "prismatic", "revolute2", "universal", "screw") \
                        else (-math.inf, math.inf, None, None)
                    kind = jtype if jtype in ("prismatic", "screw") else ("revolute" if math.isfinite(lo) or
                                                                          math.isfinite(hi) else "continuous")
                    last = k == len(axes) - 1
                    node = link if last else f"{link}/{jname}"
                    name = jname if k == 0 else f"{jname}::axis2"
                    links.append(node)
                    if not last:
                        roles[node] = "hidden"
                    joints.append(Joint(name, kind, up, node, frozen(prev), frozen(a_child), lo, hi, velocity, effort,
                                        None, point=frozen(point), pitch=r.pitch(el) if kind == "screw" else 0.0))
                    up, prev = node, np.eye(4)
        stack.extend(reversed(children.get(link, [])))
    if len(done) - 1 < len(r.links):
        loop = next(link for link in r.links if link not in done)
        raise r.error(parent_of[loop][0], f"the joints form a cycle through link {loop!r}")
    closures = sorted(_loop_closures(r, loops, T_link) + _gearbox_closures(r, gearboxes, parent_of)
                      + _ball_constraints(r, T_link), key=lambda c: c[0])
    return KinematicTree(name=element.get("name"), source=label, links=tuple(links), joints=tuple(joints),
                         root="world", roles=roles, closures=tuple(c for _, c in closures))


def _spanning_tree(links, incoming) -> dict:
    """Each link's tree joint: its first parent joint in file order, unless that
    leaves the link cut off from the root (a cycle of first parents), where the
    first of its parent joints whose parent is reached is taken instead."""
    parent_of = {child: recs[0] for child, recs in incoming.items()}

    def reached():
        seen = {"world"} | {link for link in links if link not in parent_of}
        grew = True
        while grew:
            grew = False
            for child, rec in parent_of.items():
                if child not in seen and rec[-1] in seen:
                    seen.add(child)
                    grew = True
        return seen

    seen = reached()
    while True:
        swap = next(((child, rec) for child, recs in incoming.items() if child not in seen
                     for rec in recs if rec[-1] in seen), None)
        if swap is None:
            return parent_of  # any link still cut off is reported as a cycle by the caller
        parent_of[swap[0]] = swap[1]
        seen = reached()


def _where(el, label) -> str:
    n = _xml.line(el)
    return f"{_xml.file_of(el, label)}{f':{n}' if n else ''}"


def _frame_with_z(a: np.ndarray) -> np.ndarray:
    """A rotation whose z column is the unit vector ``a`` (a loop joint's axis in its frame)."""
    a = a / np.linalg.norm(a)
    helper = _X if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, a)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(a, x), a])


def _loop_closures(r: _Reader, loops, T_link) -> list:
    """A loop joint becomes a ``joint`` closure between its parent and child links, the
    anchors being its joint frame (turned so that z is its axis) in each link's frame: the
    anchors coincide at the file's configuration, q = 0 (docs/mechanisms.md)."""
    from .equality import Closure

    out = []
    for el, scope, me, jname, jtype, names, parent in loops:
        child = r.link_of(names["child"], el)
        if jtype not in _LOOP_TYPES:
            raise r.error(el, f"a loop joint of type {jtype!r} is not supported (its child {child!r} already has a "
                              f"parent joint; loop joints may be {', '.join(_LOOP_TYPES)})")
        T_joint = np.array(r.world_pose(jname))
        R_J = T_joint[:3, :3]
        if jtype in ("revolute", "continuous", "prismatic"):
            a_world, _ = r.axis(el, "axis", scope, me, jname)
            T_joint[:3, :3] = R_J @ _frame_with_z(R_J.T @ a_world)
        elif jtype in ("universal", "revolute2"):
            # JOINT_ROWS' universal: anchor a's x (the parent's axis) stays across anchor b's y (axis2).
            a1, _ = r.axis(el, "axis", scope, me, jname)
            a2, _ = r.axis(el, "axis2", scope, me, jname)
            u1, u2 = R_J.T @ a1, R_J.T @ a2
            if abs(u1 @ u2) > 1e-9:
                raise r.error(el, f"a {jtype} loop joint needs <axis> and <axis2> at right angles "
                                  f"(their cosine is {u1 @ u2:.3g})")
            T_joint[:3, :3] = R_J @ np.column_stack([u1, u2, np.cross(u1, u2)])
        T_parent = T_link[parent]
        out.append((_xml.line(el) or 0, Closure(
            jname, "joint", parent, child, _inv(T_parent) @ T_joint, _inv(T_link[child]) @ T_joint,
            source=_where(el, r.label), joint_type=_LOOP_TYPES[jtype])))
    return out


def _gearbox_closures(r: _Reader, gearboxes, parent_of) -> list:
    """A ``gearbox`` joint as a ``coupling`` closure (docs/sdf.md): SDFormat's
    ``theta_2 = -gearbox_ratio * theta_1``, theta_1 the parent link's angle from the
    reference body about ``<axis>``, theta_2 the child link's about ``<axis2>``. Each
    angle is the coordinate of the tree joint that hangs that link from the reference
    body (signed by the axes' directions), so the closure reads
    ``q_child_joint = -ratio s1 s2 q_parent_joint``."""
    from .equality import Closure

    out = []
    for el, scope, me, jname, jtype, names, parent, child in gearboxes:
        ref_el = el.find("gearbox_reference_body")
        if ref_el is None or not (ref_el.text or "").strip():
            raise r.error(el, "a gearbox joint needs <gearbox_reference_body>")
        ref = r.link_of(r.scoped(scope, ref_el.text.strip(), ref_el), ref_el)
        ratio_el = el.find("gearbox_ratio")
        ratio = 1.0 if ratio_el is None else _xml.number((ratio_el.text or "").strip(),
                                                          _xml.where(ratio_el, r.label), SDFError)
        signs, joints = [], []
        for link, tag in ((parent, "axis"), (child, "axis2" if el.find("axis2") is not None else "axis")):
            tree = parent_of.get(link)
            if tree is None or tree[-1] != ref or tree[4] not in ("revolute", "continuous"):
                raise r.error(el, f"gearbox: link {link!r} must hang from the reference body {ref!r} by a revolute "
                                  f"joint (its tree joint is {tree[3] if tree else None!r})")
            a_gear, _ = r.axis(el, tag, scope, me, jname)
            a_joint, _ = r.axis(tree[0], "axis", tree[1], tree[2], tree[3])
            cos = float(a_gear @ a_joint)
            if abs(abs(cos) - 1) > 1e-9:
                raise r.error(el, f"gearbox: <{tag}> is not along joint {tree[3]!r}'s axis (cosine {cos:.6g})")
            signs.append(math.copysign(1.0, cos))
            joints.append(tree[3])
        c1 = -ratio * signs[0] * signs[1]
        out.append((_xml.line(el) or 0, Closure(jname, "coupling", joints=(joints[1], joints[0]),
                                                polycoef=(0.0, c1, 0.0, 0.0, 0.0), q_ref=(0.0, 0.0),
                                                source=_where(el, r.label))))
    return out


def _ball_constraints(r: _Reader, T_link) -> list:
    """Drake's ``<drake:ball_constraint>`` (body_A, body_B, p_AP, p_BQ as element text):
    a ``point`` closure, P on body A coinciding with Q on body B."""
    from .equality import Closure

    out = []
    for k, (el, scope) in enumerate(r.balls):
        parts = {}
        for tag in ("body_A", "body_B", "p_AP", "p_BQ"):
            sub = el.find(f"drake:ball_constraint_{tag}")
            if sub is None or not (sub.text or "").strip():
                raise r.error(el, f"a ball constraint needs <drake:ball_constraint_{tag}>")
            text = sub.text.strip()
            if tag.startswith("body"):
                name = r.scoped(scope, text, sub)
                if name != "world" and name not in r.links:
                    raise r.error(sub, f"names no link: {text!r}")
                parts[tag] = name
            else:
                parts[tag] = _xml.floats(text, 3, _xml.where(sub, r.label), SDFError)
        T_a, T_b = np.eye(4), np.eye(4)
        T_a[:3, 3], T_b[:3, 3] = parts["p_AP"], parts["p_BQ"]
        out.append((_xml.line(el) or 0, Closure(el.get("name") or f"ball_constraint{k}", "point", parts["body_A"],
                                                parts["body_B"], T_a, T_b, source=_where(el, r.label))))
    return out
