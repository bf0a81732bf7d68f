"""The one model of a robot: joint screws and home poses, built once from a parsed file.

Two layers live here, and nothing else does:

- :class:`KinematicTree` (with :class:`Joint` and :class:`Mimic`) is what a
  reader hands over: links and joints as the file states them, in file order.
  ``finite_screw.io.urdf`` produces it; the MJCF and SDF readers produce the
  same thing.
- :class:`Model` is what every evaluator consumes (numpy, numba, torch): the
  tree flattened into *nodes* in topological order, each with the home-pose
  screw of the joint above it, its home pose and its slices of ``q`` and
  ``v``. It is the single contract between the readers and the evaluators
  (docs/model.md).

:data:`KINDS` is the one table of joint kinds. Adding a joint kind means one
entry there, one branch in :func:`build_model` if its screw needs more than
``xi``/``K``, and one function per evaluator (``finite_screw/evaluators/``);
``tests/test_model.py`` lists the places.

Nodes and frames. A node is one rigid frame of the tree. Every link of a URDF
is one node and one frame. A reader may add *hidden* nodes (role
``"hidden"``): an MJCF body with two joints becomes two nodes, the first
hidden. ``Model.frame_names`` lists the visible ones and ``frame_node`` maps
each frame to its node; evaluators compute per node.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import FrameNotFoundError, InvalidInputError, JointNotFoundError, NotFoundError, URDFError
from .rotations import frame_with_z

__all__ = [
    "BALL",
    "FIXED",
    "FLOATING",
    "KINDS",
    "PLANAR",
    "PRISMATIC",
    "REFERENCES",
    "REVOLUTE",
    "Joint",
    "JointInfo",
    "JointKind",
    "KinematicTree",
    "Mimic",
    "Model",
    "build_model",
    "check_reference",
]

#: Jacobian reference frames, with Pinocchio's meaning (WORLD, LOCAL, LOCAL_WORLD_ALIGNED).
REFERENCES = ("world", "local", "local_world_aligned")


def check_reference(reference) -> str:
    """``reference`` if it is one of :data:`REFERENCES`, else InvalidInputError."""
    if reference not in REFERENCES:
        raise InvalidInputError(f"reference: expected one of {REFERENCES}, got {reference!r}")
    return reference


# ---------------------------------------------------------------------- the table of kinds

# Kind codes, the switch of every evaluator.
FIXED, REVOLUTE, PRISMATIC, FLOATING, PLANAR, BALL = 0, 1, 2, 3, 4, 5


@dataclass(frozen=True, eq=False)
class JointKind:
    """One joint kind: its code, widths, defaults and local velocity basis.

    ``basis`` (multi-DoF kinds): the ``(nv, 6)`` twists ``(w; v)`` of the
    velocity coordinates, in the joint's motion frame ``K`` (Pinocchio's order).
    ``neutral``: ``q`` at the home pose. ``bounds``: ``(lower, upper)`` of ``q``
    when the kind is always unbounded (``None``: the file's limits).
    """

    name: str
    code: int
    nq: int
    nv: int
    uses_axis: bool
    neutral: tuple
    bounds: tuple | None
    basis: np.ndarray | None = None


def _basis(rows) -> np.ndarray:
    b = np.array(rows, dtype=float)
    b.setflags(write=False)
    return b


_INF = math.inf
_E = np.eye(6)
#: The kinds, by the name readers use. ``continuous`` is an unbounded revolute.
KINDS: dict[str, JointKind] = {
    k.name: k
    for k in (
        JointKind("fixed", FIXED, 0, 0, False, (), ((), ())),
        JointKind("revolute", REVOLUTE, 1, 1, True, (0.0,), None),
        JointKind("continuous", REVOLUTE, 1, 1, True, (0.0,), ((-_INF,), (_INF,))),
        JointKind("prismatic", PRISMATIC, 1, 1, True, (0.0,), None),
        # Turn theta about the axis and slide pitch * theta along it (Eq. 3 with t = p theta):
        # build_model expands it into a hidden REVOLUTE node and a PRISMATIC follower.
        JointKind("screw", REVOLUTE, 1, 1, True, (0.0,), None),
        # q = [x y z qx qy qz qw]; v = (linear, angular) in the joint frame (Pinocchio).
        JointKind("floating", FLOATING, 7, 6, False, (0.0,) * 6 + (1.0,),
                  ((-_INF,) * 3 + (-1.0,) * 4, (_INF,) * 3 + (1.0,) * 4),
                  _basis([_E[3], _E[4], _E[5], _E[0], _E[1], _E[2]])),
        # q = [x y theta] in the plane normal to the axis (K's z); v = (vx, vy, wz).
        JointKind("planar", PLANAR, 3, 3, True, (0.0, 0.0, 0.0), ((-_INF,) * 3, (_INF,) * 3),
                  _basis([_E[3], _E[4], _E[2]])),
        # q = [qx qy qz qw]; v = angular velocity in the joint frame (Pinocchio's spherical).
        JointKind("ball", BALL, 4, 3, False, (0.0, 0.0, 0.0, 1.0), ((-1.0,) * 4, (1.0,) * 4),
                  _basis([_E[0], _E[1], _E[2]])),
    )
}
#: Code -> (nq, nv); every code's widths, for evaluators that switch on codes.
WIDTHS = {k.code: (k.nq, k.nv) for k in KINDS.values()}
#: Code -> local velocity basis of the multi-DoF kinds.
BASIS = {k.code: k.basis for k in KINDS.values() if k.basis is not None}
ONE_DOF = (REVOLUTE, PRISMATIC)


# ---------------------------------------------------------------------- what readers produce


@dataclass(frozen=True)
class Mimic:
    """``q[follower] = multiplier * q[joint] + offset``."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


# eq=False: the ndarray fields make field-wise ``==`` ambiguous, and an
# identity hash keeps the records usable as dict keys.
@dataclass(frozen=True, eq=False)
class Joint:
    """One joint, as the file states it.

    ``origin`` maps child-frame coordinates to parent-frame coordinates at the
    home pose (the URDF ``<origin>``). The joint moves the child about its
    ``axis`` (child-frame coordinates, unit) through ``point`` (child-frame
    coordinates; URDF: the origin). ``ref`` is the value of ``q`` at which the
    child is at ``origin`` (MJCF's ``ref``; 0 for URDF): the screw of Eq. 3
    is taken at ``q - ref``. ``neutral`` (multi-DoF joints) is the ``q`` the
    file poses the joint at (MJCF's ``qpos0`` of a free or ball joint); None:
    the kind's identity. Arrays are read-only.
    """

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float | None
    effort: float | None
    mimic: Mimic | None
    point: np.ndarray | None = None
    ref: float = 0.0
    neutral: tuple | None = None  # q at the file's pose for multi-DoF joints (MJCF free: the body pose)
    pitch: float = 0.0  # screw joints: translation along the axis per radian (m/rad; docs/sdf.md)

    @property
    def is_moving(self) -> bool:
        return self.type != "fixed"


@dataclass(frozen=True, eq=False)
class KinematicTree:
    """Links and joints in file order, one root (what every reader returns).

    ``roles`` maps a link to ``"link"`` (the default), ``"body"``, ``"site"``
    or ``"hidden"`` (a node that is not a frame: see the module docstring).
    """

    name: str
    source: str
    links: tuple[str, ...]
    joints: tuple[Joint, ...]
    root: str
    roles: dict = field(default_factory=dict)
    #: Loop closures the file states beyond the spanning tree
    #: (``finite_screw.closures.Closure`` records, on link names) and the
    #: joints it drives (MJCF ``<actuator>``); docs/mechanisms.md.
    closures: tuple = ()
    actuated: tuple = ()
    _by_name: dict = field(init=False, repr=False)
    _children: dict = field(init=False, repr=False)
    _parent: dict = field(init=False, repr=False)

    def __post_init__(self):
        children: dict[str, list[Joint]] = {link: [] for link in self.links}
        for j in self.joints:
            children[j.parent].append(j)
        object.__setattr__(self, "_by_name", {j.name: j for j in self.joints})
        object.__setattr__(self, "_children", {k: tuple(v) for k, v in children.items()})
        object.__setattr__(self, "_parent", {j.child: j for j in self.joints})

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(name={self.name!r}, source={self.source!r}, "
            f"{len(self.links)} links, {len(self.joints)} joints, root={self.root!r})"
        )

    def joint(self, name: str) -> Joint:
        """The joint called ``name``; :class:`JointNotFoundError` if none."""
        try:
            return self._by_name[name]
        except KeyError:
            raise JointNotFoundError(name, self._by_name) from None

    def child_joints(self, link: str) -> tuple[Joint, ...]:
        """The joints whose parent is ``link``, in file order."""
        self._check_link(link)
        return self._children[link]

    def parent_joint(self, link: str) -> Joint | None:
        """The joint whose child is ``link``; ``None`` for the root."""
        self._check_link(link)
        return self._parent.get(link)

    def role(self, link: str) -> str:
        return self.roles.get(link, "link")

    def _check_link(self, link: str) -> None:
        if link not in self._children:
            raise NotFoundError("link", link, self.links)


# ---------------------------------------------------------------------- the model


@dataclass(frozen=True)
class JointInfo:
    """One configuration block of the model (a moving, non-follower joint)."""

    name: str
    type: str  # a KINDS name: 'revolute', 'continuous', 'prismatic', 'floating', 'planar', 'ball'
    parent: str  # parent frame (or node) name
    child: str  # child frame (or node) name
    q_index: int  # first entry in q
    v_index: int  # first velocity column
    nq: int
    nv: int
    velocity: float | None = None  # the file's velocity limit
    effort: float | None = None  # the file's effort limit

    @property
    def q_slice(self) -> slice:
        return slice(self.q_index, self.q_index + self.nq)

    @property
    def v_slice(self) -> slice:
        return slice(self.v_index, self.v_index + self.nv)


@dataclass(frozen=True, eq=False)
class Model:
    """The flattened tree every evaluator reads (docs/model.md).

    Per-node arrays, nodes in topological order (a parent before its children;
    depth-first, children in file order), all read-only:

    ``parent (N,)`` (-1 for the root), ``kind (N,)`` the code of the joint
    above the node, ``q_index``/``v_index (N,)`` its first entries in q and v
    (-1: none), ``mult``/``offset (N,)`` its value ``mult * q[q_index] +
    offset`` for 1-DoF joints (mimic followers, MJCF ``ref``), ``xi (N, 6)``
    the unit home-pose screw ``(w; v)`` of a 1-DoF joint in world axes,
    ``M (N, 4, 4)`` the node's home pose ``T_world_node`` (every joint at its
    zero displacement: ``q - ref = 0``, identity quaternions), ``K (N, 4, 4)`` the home
    pose of a multi-DoF joint's motion frame, ``ancestors (N, N)`` with
    ``ancestors[n, m]`` true when ``m`` is ``n`` or above it.

    Frames: ``frame_names (F,)``, ``frame_node (F,)``, ``frame_roles (F,)``.
    Joints: ``joints`` (``JointInfo``, in the order of q), ``nq``, ``nv``,
    ``lower``/``upper``/``neutral (nq,)``, and ``mimic`` (follower -> (leader,
    multiplier, offset), followed joints only).
    """

    name: str
    source: str
    root: str
    node_names: tuple[str, ...]
    joint_name: tuple  # (N,) the joint above each node (None for the root)
    parent: np.ndarray
    kind: np.ndarray
    q_index: np.ndarray
    v_index: np.ndarray
    mult: np.ndarray
    offset: np.ndarray
    xi: np.ndarray
    M: np.ndarray
    K: np.ndarray
    ancestors: np.ndarray
    frame_names: tuple[str, ...]
    frame_node: np.ndarray
    frame_roles: tuple[str, ...]
    joints: tuple[JointInfo, ...]
    nq: int
    nv: int
    lower: np.ndarray
    upper: np.ndarray
    neutral: np.ndarray
    mimic: dict
    tree: KinematicTree | None = None
    #: The closures (``finite_screw.closures.Closure``) and actuated joint names.
    closures: tuple = ()
    actuated: tuple = ()

    def __post_init__(self):
        # The name -> index table of frame_index, built once here: a frozen
        # Model is never written to after construction.
        object.__setattr__(self, "_frame_lookup", {name: i for i, name in enumerate(self.frame_names)})

    @property
    def n_nodes(self) -> int:
        return len(self.node_names)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def frame_index(self, frame) -> int:
        """Index of a frame (a name, or an index into ``frame_names``);
        FrameNotFoundError if unknown."""
        if isinstance(frame, (int, np.integer)) and not isinstance(frame, bool):
            if not -len(self.frame_names) <= frame < len(self.frame_names):
                raise FrameNotFoundError(str(frame), self.frame_names)
            return int(frame) % len(self.frame_names)
        try:
            return self._frame_lookup[frame]
        except (KeyError, TypeError):
            raise FrameNotFoundError(frame, self.frame_names) from None

    def frame_nodes(self, frames=None) -> np.ndarray:
        """The nodes of ``frames`` (a sequence of names or indices; None: every frame)."""
        if frames is None:
            return self.frame_node
        if isinstance(frames, (str, int, np.integer)):
            raise InvalidInputError(f"frames: expected a sequence of frame names or indices, got {frames!r}")
        return self.frame_node[[self.frame_index(f) for f in frames]]

    def __repr__(self) -> str:
        return (f"Model({self.name!r}, nq={self.nq}, nv={self.nv}, frames={len(self.frame_names)}, "
                f"nodes={self.n_nodes})")


def build_model(tree: KinematicTree, *, mimic: bool = True, floating_base: bool = False,
                error=URDFError) -> Model:
    """Flatten a :class:`KinematicTree` into a :class:`Model`.

    ``mimic=True`` follows mimic joints (the follower takes no entry in q);
    ``mimic=False`` makes followers independent joints. ``floating_base=True``
    adds a free-flyer ``root_joint`` above the root (``q[:7] = [x y z qx qy qz
    qw]``). ``error`` is the reader's error type, for the messages that name
    the file.
    """
    where = tree.source
    # Depth-first, children in file order.
    order: list[str] = []
    # A screw joint is two nodes on one q entry: a hidden node that turns, then
    # the child sliding along the same axis as a follower with multiplier pitch
    # (the mimic machinery). Turn and slide about one axis commute, so their
    # product is Eq. 3's finite screw with t = pitch * theta, and the columns
    # sum to the screw joint's twist (s; r x s + pitch s).
    screw_turn: dict[str, Joint] = {}
    stack = [tree.root]
    while stack:
        link = stack.pop()
        up = tree.parent_joint(link) if link != tree.root else None
        if up is not None and up.type == "screw":
            hidden = f"{link}/{up.name}"
            if hidden in tree.links:
                raise error(f"{where}: joint {up.name!r}: the screw joint's hidden node {hidden!r} is a link name")
            screw_turn[hidden] = up
            order.append(hidden)
        order.append(link)
        stack.extend(reversed([j.child for j in tree.child_joints(link)]))
    index = {link: i for i, link in enumerate(order)}
    N = len(order)

    by_name = {j.name: j for j in tree.joints}
    leaders: dict[str, tuple[str, float, float]] = {}
    if mimic:
        for j in tree.joints:
            if j.mimic is not None and j.type != "fixed":
                leaders[j.name] = _resolve_mimic(j.name, by_name, where, error)

    joints: list[JointInfo] = []
    lower: list[float] = []
    upper: list[float] = []
    neutral: list[float] = []
    widths = {"nq": 0, "nv": 0}

    def add_joint(name, kind: JointKind, parent, child, lo, hi, ref, velocity, effort, q0=None) -> JointInfo:
        info = JointInfo(name, kind.name, parent, child, widths["nq"], widths["nv"], kind.nq, kind.nv,
                         velocity, effort)
        joints.append(info)
        if kind.bounds is not None:
            lower.extend(kind.bounds[0])
            upper.extend(kind.bounds[1])
        else:
            lower.append(lo)
            upper.append(hi)
        neutral.extend((ref,) if kind.nq == 1 else (kind.neutral if q0 is None else tuple(q0)))
        widths["nq"] += kind.nq
        widths["nv"] += kind.nv
        return info

    parent = np.full(N, -1)
    joint_name: list = [None] * N
    kind_code = np.zeros(N, dtype=np.int64)
    q_index = np.full(N, -1)
    v_index = np.full(N, -1)
    mult = np.ones(N)
    offset = np.zeros(N)
    xi = np.zeros((N, 6))
    M = np.tile(np.eye(4), (N, 1, 1))
    K = np.tile(np.eye(4), (N, 1, 1))

    if floating_base:
        info = add_joint("root_joint", KINDS["floating"], "world", tree.root, None, None, 0.0, None, None)
        kind_code[0], q_index[0], v_index[0] = FLOATING, info.q_index, info.v_index
        joint_name[0] = "root_joint"

    own: dict[str, JointInfo] = {}
    for i, link in enumerate(order[1:], start=1):
        j = screw_turn.get(link) or tree.parent_joint(link)
        try:
            kind = KINDS[j.type]
        except KeyError:
            raise error(f"{where}: joint {j.name!r}: unknown joint kind {j.type!r} "
                        f"(expected one of {', '.join(KINDS)})") from None
        slide = j.type == "screw" and link not in screw_turn  # the screw's child node: its slide
        p = index[f"{link}/{j.name}"] if slide else index[j.parent]
        parent[i] = p
        joint_name[i] = j.name
        M_joint = M[p] @ (np.eye(4) if slide else j.origin)  # home pose of the child frame
        if slide:
            kind_code[i], M[i] = PRISMATIC, M_joint
            xi[i, 3:] = M_joint[:3, :3] @ j.axis
            q_index[i], v_index[i] = q_index[p], v_index[p]
            mult[i], offset[i] = j.pitch, -j.pitch * j.ref  # t = pitch * (q - ref)
            continue
        M[i] = M_joint
        kind_code[i] = kind.code
        point = np.zeros(3) if j.point is None else np.asarray(j.point, float)
        R, r = M_joint[:3, :3], M_joint[:3, :3] @ point + M_joint[:3, 3]
        if kind.code == REVOLUTE:
            s = R @ j.axis
            xi[i] = np.concatenate([s, np.cross(r, s)])
        elif kind.code == PRISMATIC:
            xi[i, 3:] = R @ j.axis
        elif kind.code == PLANAR:
            K[i] = M_joint.copy()
            K[i, :3, :3] = M_joint[:3, :3] @ frame_with_z(j.axis)
        elif kind.code in (FLOATING, BALL):
            K[i] = M_joint.copy()
            K[i, :3, 3] = r  # a ball turns about its point
        if kind.code == FIXED:
            continue
        if kind.code in ONE_DOF:
            offset[i] = -j.ref  # the screw is taken at q - ref
        if j.name in leaders:
            continue
        if j.neutral is not None and len(j.neutral) != kind.nq:
            raise error(f"{where}: joint {j.name!r}: neutral has {len(j.neutral)} values, a {kind.name} "
                        f"joint takes {kind.nq}")
        own[j.name] = info = add_joint(j.name, kind, j.parent, j.child, j.lower, j.upper, j.ref,
                                       j.velocity, j.effort, j.neutral)
        q_index[i], v_index[i] = info.q_index, info.v_index

    # Mimic followers read their leader's q: x = mult * q_leader + offset - ref_follower.
    for i, name in enumerate(joint_name):
        if name in leaders:
            leader, m, o = leaders[name]
            if leader not in own:
                raise error(f"{where}: joint {name!r}: mimic leader {leader!r} is not a moving joint")
            if own[leader].nq != 1 or kind_code[i] not in ONE_DOF:
                raise error(f"{where}: joint {name!r}: mimic is only defined between 1-DoF joints")
            q_index[i], v_index[i] = own[leader].q_index, own[leader].v_index
            mult[i], offset[i] = m, o + offset[i]

    ancestors = np.zeros((N, N), dtype=bool)
    for i in range(N):
        g = i
        while g >= 0:
            ancestors[i, g] = True
            g = parent[g]

    roles = tuple("hidden" if link in screw_turn else tree.role(link) for link in order)
    frame_node = np.array([i for i, r in enumerate(roles) if r != "hidden"], dtype=np.int64)
    arrays = dict(parent=parent, kind=kind_code, q_index=q_index, v_index=v_index, mult=mult,
                  offset=offset, xi=xi, M=M, K=K, ancestors=ancestors, frame_node=frame_node,
                  lower=np.array(lower, float), upper=np.array(upper, float),
                  neutral=np.array(neutral, float))
    for a in arrays.values():
        a.setflags(write=False)
    return Model(
        name=tree.name, source=where, root=tree.root, node_names=tuple(order),
        joint_name=tuple(joint_name), frame_names=tuple(order[i] for i in frame_node),
        frame_roles=tuple(roles[i] for i in frame_node), joints=tuple(joints), nq=widths["nq"],
        nv=widths["nv"], mimic=dict(leaders), tree=tree, closures=tuple(tree.closures),
        actuated=tuple(tree.actuated), **arrays,
    )


def _resolve_mimic(name: str, by_name: dict, where: str, error) -> tuple[str, float, float]:
    """Follow a mimic chain to its first non-mimic leader, composing the maps."""
    m_total, o_total, seen = 1.0, 0.0, [name]
    joint = by_name[name]
    while joint.mimic is not None:
        m = joint.mimic
        if m.joint not in by_name:
            raise error(f"{where}: joint {joint.name!r}: mimic leader {m.joint!r} does not exist")
        # q_joint = m.multiplier * q_leader + m.offset, composed onto what we have.
        o_total += m_total * m.offset
        m_total *= m.multiplier
        joint = by_name[m.joint]
        if joint.name in seen:
            raise error(f"{where}: joint {name!r}: mimic joints form a cycle {' -> '.join(seen)}")
        seen.append(joint.name)
    if joint.type == "fixed":
        raise error(f"{where}: joint {name!r}: mimic leader {joint.name!r} is a fixed joint")
    return joint.name, m_total, o_total

