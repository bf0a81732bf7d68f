"""Helpers for the robot-model tests: references that owe nothing to finite_screw.robot.

- ``read_tree``: a minimal URDF reader (ElementTree only) for the references below;
  it shares no code with ``finite_screw.urdf``.
- ``reference_fk``: every link's pose as a plain product of 4x4 matrices
  (origin @ motion down the tree, Rodrigues' formula for rotations).
- ``PinReference``: Pinocchio on the same URDF through the harness's own
  ``PinocchioAdapter`` (joints by name; the tests use the harness's adapter,
  not a copy), shaped for the tests.
- ``sample_q``: the harness's sampler (``validation.sampling.sample_regime``):
  configurations within limits, with quarter- and half-turns and composite
  half-turns (two parallel joints summing to pi, found by ``parallel_pairs``).
- ``fd_jacobians`` / ``integrate``: central differences of ``forward_kinematics``
  along each velocity direction (through the group exponential for
  floating and planar joints).
- ``random_tree_urdf``: seeded synthetic URDF trees with every joint type.
"""

from __future__ import annotations

import math
import string
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from finite_screw import robots

# --------------------------------------------------------------------------
# The example-robot-data robots
# --------------------------------------------------------------------------

#: The registry entry of ur_description/urdf/ur3.urdf, an empty file that must be refused.
REFUSED = "ur3_empty"
#: Every other example-robot-data URDF (68 files).
ALL_ROBOTS = tuple(n for n in robots.names() if n != REFUSED)
#: The default run: arms, a continuous-joint arm, a quadruped, a tree with
#: continuous joints and mimic (pr2), a small humanoid tree.
DEFAULT_ROBOTS = ("panda", "ur5", "kinova", "a1", "pr2", "talos_left_arm")


def urdf_text(name_or_path) -> str:
    """The URDF text of a registry robot, of a test model (``robots.test_urdf_names()``) or of a file."""
    if name_or_path in robots.test_urdf_names():
        path = robots.test_urdf_path(name_or_path)
    else:
        path = robots.urdf_path(name_or_path) if name_or_path in robots.names() else name_or_path
    with open(path, encoding="utf-8") as f:
        return f.read()


def family(name: str) -> str:
    return robots.info(name).family


# --------------------------------------------------------------------------
# Rotations, written out (no finite_screw code)
# --------------------------------------------------------------------------


def skew(x) -> np.ndarray:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def vee(W) -> np.ndarray:
    """The vector of the skew part of (..., 3, 3) matrices."""
    return 0.5 * np.stack([W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]], axis=-1)


def rodrigues(axis, angle) -> np.ndarray:
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    K = skew(n)
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def rpy_matrix(rpy) -> np.ndarray:
    """URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z."""
    r, p, y = rpy
    return rodrigues([0, 0, 1], y) @ rodrigues([0, 1, 0], p) @ rodrigues([1, 0, 0], r)


def quat_matrix(qxyzw) -> np.ndarray:
    x, y, z, w = np.asarray(qxyzw, float) / np.linalg.norm(qxyzw)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def homogeneous(R=None, p=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def plane_basis(axis) -> np.ndarray:
    """The rotation that turns e_z onto ``axis`` by the smallest angle (a
    half-turn about x for ``-e_z``): the in-plane x, y of a planar joint whose
    normal is ``axis`` are its first two columns (finite_screw's documented
    choice; URDF leaves it open). Built with Rodrigues' formula."""
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.cross([0.0, 0.0, 1.0], n)
    if np.linalg.norm(k) < 1e-12:
        return np.eye(3) if n[2] > 0 else np.diag([1.0, -1.0, -1.0])
    return rodrigues(k, math.atan2(np.linalg.norm(k), n[2]))


# --------------------------------------------------------------------------
# A minimal URDF reader
# --------------------------------------------------------------------------


@dataclass
class RefJoint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4)
    axis: np.ndarray  # (3,) unit
    lower: float
    upper: float
    mimic: tuple | None  # (leader, multiplier, offset) as written (leader repaired)


@dataclass
class RefTree:
    links: list
    joints: list
    root: str
    by_child: dict = field(default_factory=dict)
    by_name: dict = field(default_factory=dict)
    children: dict = field(default_factory=dict)

    def resolved_mimic(self, name: str) -> tuple[str, float, float]:
        """``(root leader, m, o)`` with ``q_name = m q_leader + o``, chains composed."""
        m, o, j = 1.0, 0.0, self.by_name[name]
        while j.mimic is not None:
            leader, mult, off = j.mimic
            m, o = m * mult, m * off + o
            j = self.by_name[leader]
        return j.name, m, o

    def followers(self) -> list[str]:
        return [j.name for j in self.joints if j.mimic is not None]


def read_tree(source) -> RefTree:
    """Links, joints and mimic tags of a URDF (a path or the text)."""
    text = source if isinstance(source, str) and source.lstrip().startswith("<") else urdf_text(source)
    root = ET.fromstring(text)
    links = [l.get("name") for l in root.findall("link")]
    joints = []
    for e in root.findall("joint"):
        o = e.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        a = e.find("axis")
        axis = np.array([float(v) for v in (a.get("xyz") if a is not None else "1 0 0").split()])
        axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 0 else np.array([1.0, 0, 0])
        lim = e.find("limit")
        lo, hi = -math.inf, math.inf
        if e.get("type") in ("revolute", "prismatic") and lim is not None:
            lo, hi = float(lim.get("lower", 0.0)), float(lim.get("upper", 0.0))
        m = e.find("mimic")
        mimic = None
        if m is not None and e.get("type") != "fixed":
            mimic = (m.get("joint"), float(m.get("multiplier", 1.0)), float(m.get("offset", 0.0)))
        joints.append(RefJoint(e.get("name"), e.get("type"), e.find("parent").get("link"),
                               e.find("child").get("link"), homogeneous(rpy_matrix(rpy), xyz),
                               axis, lo, hi, mimic))
    names = {j.name for j in joints}
    for j in joints:  # a leader written without its follower's prefix (alex)
        if j.mimic is not None and j.mimic[0] not in names:
            fits = {j.name[:k] + j.mimic[0] for k in range(1, len(j.name))} & names
            assert len(fits) == 1, (j.name, j.mimic)
            j.mimic = (fits.pop(),) + j.mimic[1:]
    children = {l: [] for l in links}
    for j in joints:
        children[j.parent].append(j)
    by_child = {j.child: j for j in joints}
    (root_link,) = [l for l in links if l not in by_child]
    return RefTree(links, joints, root_link, by_child, {j.name: j for j in joints}, children)


def pin_ready_xml(source) -> str:
    """The URDF text with mimic leaders spelled as the file meant (see read_tree),
    so that Pinocchio, which refuses an unknown leader, can build it."""
    text = source if isinstance(source, str) and source.lstrip().startswith("<") else urdf_text(source)
    tree = read_tree(text)
    root = ET.fromstring(text)
    for e in root.findall("joint"):
        m = e.find("mimic")
        if m is not None and e.get("type") != "fixed":
            m.set("joint", tree.by_name[e.get("name")].mimic[0])
    return ET.tostring(root, encoding="unicode")


# --------------------------------------------------------------------------
# Joint values by name, and the 4x4 reference FK
# --------------------------------------------------------------------------

NQ = {"revolute": 1, "continuous": 1, "prismatic": 1, "floating": 7, "planar": 3}
NV = {"revolute": 1, "continuous": 1, "prismatic": 1, "floating": 6, "planar": 3}


def values_by_name(robot, tree: RefTree, q, mimic: bool) -> dict:
    """Every moving joint's value at our ``q`` (one configuration), by name.

    ``q`` follows ``robot.joint_names``; with ``mimic`` the followers (absent
    from q) take ``m q_leader + o`` from the URDF's own tags.
    """
    vals = {}
    for j in robot.joints:
        x = q[j.q_index : j.q_index + j.nq]
        vals[j.name] = float(x[0]) if j.nq == 1 else np.array(x)
    if mimic:
        for name in tree.followers():
            leader, m, o = tree.resolved_mimic(name)
            vals[name] = m * vals[leader] + o
    return vals


def joint_motion(jtype: str, axis, x) -> np.ndarray:
    """The 4x4 motion of a joint at value ``x``, in its own frame."""
    if jtype in ("revolute", "continuous"):
        return homogeneous(rodrigues(axis, x))
    if jtype == "prismatic":
        return homogeneous(p=x * np.asarray(axis))
    if jtype == "floating":
        return homogeneous(quat_matrix(x[3:7]), x[:3])
    if jtype == "planar":
        B = plane_basis(axis)
        return homogeneous(rodrigues(axis, x[2]), B @ np.array([x[0], x[1], 0.0]))
    return np.eye(4)


def reference_fk(robot, tree: RefTree, q, mimic: bool, floating_base: bool = False) -> dict:
    """``link -> T_world_link`` at one configuration: products of 4x4 matrices."""
    vals = values_by_name(robot, tree, q, mimic)
    base = joint_motion("floating", None, vals["root_joint"]) if floating_base else np.eye(4)
    T = {tree.root: base}
    stack = [tree.root]
    while stack:
        link = stack.pop()
        for j in tree.children[link]:
            motion = joint_motion(j.type, j.axis, vals[j.name]) if j.type != "fixed" else np.eye(4)
            T[j.child] = T[link] @ j.origin @ motion
            stack.append(j.child)
    return T


# --------------------------------------------------------------------------
# Pinocchio, by name
# --------------------------------------------------------------------------


def import_pinocchio():
    try:
        import pinocchio
    except ImportError as e:  # pragma: no cover
        raise ImportError("Pinocchio is needed: pip install 'finite-screw[validation]'") from e
    return pinocchio


class PinReference:
    """Pinocchio on the same URDF through the harness's own adapter, in our robot's layout.

    ``finite_screw.validation.adapters.PinocchioAdapter`` does the work (joints
    by name, continuous as cos/sin, ``coupling="pin"`` or ``"manual"`` for
    mimic followers, ``floating_base``); this wrapper only gives the tests
    their shapes: ``fk(Q)`` of every frame of ``robot`` and
    ``jacobians(Q, frames)`` in all three references. ``source`` may be a path
    or URDF text; its mimic leaders are spelled as the file meant first
    (``pin_ready_xml``), since Pinocchio refuses an unknown leader.
    """

    REFS = ("world", "local", "local_world_aligned")

    def __init__(self, robot, source, *, mimic: bool, floating_base: bool = False, coupling: str = "pin"):
        from finite_screw.validation.adapters import PinocchioAdapter

        text = pin_ready_xml(source)
        self.tree = read_tree(text)
        self.robot = robot
        self.coupling = coupling if mimic and self.tree.followers() else None
        self.adapter = PinocchioAdapter(text, mimic=mimic, joint_names=list(robot.joint_names),
                                        floating_base=floating_base, coupling=coupling)
        self.pin, self.model, self.data = self.adapter.pin, self.adapter.model, self.adapter.data
        # Every Pinocchio velocity is accounted for (no column silently dropped).
        assert self.adapter.nv == robot.nv and self.model.nv == robot.nv + (
            len(self.tree.followers()) if self.coupling == "manual" else 0)

    def pin_q(self, q) -> np.ndarray:
        """Our q (one configuration) as Pinocchio's."""
        return self.adapter.pin_q(np.asarray(q, float)[None])[0]

    def fk(self, Q) -> np.ndarray:
        """(N, nq) -> (N, F, 4, 4), frames in ``robot.frame_names`` order."""
        return self.adapter.fk(np.asarray(Q, float), list(self.robot.frame_names))

    def jacobians(self, Q, frames) -> dict:
        """``reference -> (N, len(frames), 6, nv)`` in our columns, from ``computeFrameJacobian``."""
        Q = np.asarray(Q, float)
        return {r: np.stack([self.adapter.jacobian(Q, f, r) for f in frames], axis=1)
                if len(frames) else np.zeros((len(Q), 0, 6, self.robot.nv)) for r in self.REFS}


# --------------------------------------------------------------------------
# Configurations
# --------------------------------------------------------------------------

def parallel_pairs(robot, tree: RefTree) -> list:
    """Pairs (a, b, sign) of rotary joints of q with b directly below a (through
    fixed joints only) and b's axis = sign * a's axis: a composite of the two
    is a rotation about one axis by q_a + sign q_b."""
    ours = {j.name: j for j in robot.joints if j.type in ("revolute", "continuous")}
    pairs = []
    for b in tree.joints:
        if b.name not in ours:
            continue
        R = b.origin[:3, :3]
        up = tree.by_child.get(b.parent)
        while up is not None and up.type == "fixed":
            R = up.origin[:3, :3] @ R
            up = tree.by_child.get(up.parent)
        if up is None or up.name not in ours:
            continue
        c = float(np.dot(up.axis, R @ b.axis))
        if abs(abs(c) - 1) < 1e-12:
            pairs.append((up.name, b.name, 1.0 if c > 0 else -1.0))
    return pairs


def sample_q(robot, n: int, rng, regime: str = "uniform", tree: RefTree | None = None) -> np.ndarray:
    """``n`` configurations ``(n, nq)`` from the harness's own sampler
    (``finite_screw.validation.sampling.sample_regime``): ``uniform``,
    ``special`` (quarter/half-turns, and composite half-turns of the
    ``parallel_pairs`` of ``tree``) or ``near_identity``."""
    from finite_screw.validation.sampling import sample_regime

    pairs = []
    if regime == "special" and tree is not None:
        at = {j.name: j.q_index for j in robot.joints}
        pairs = [(at[a], at[b], sign) for a, b, sign in parallel_pairs(robot, tree)]
    return sample_regime(robot.joint_types, robot.lower, robot.upper, n, rng, regime, pairs)


# --------------------------------------------------------------------------
# Finite differences
# --------------------------------------------------------------------------


def se3_exp(v, w) -> np.ndarray:
    """exp of the twist (v, w) as a 4x4: R by Rodrigues, p = V v with
    V = I + (1 - cos t)/t^2 [w] + (t - sin t)/t^3 [w]^2 (Taylor series below t = 1e-3)."""
    t = float(np.linalg.norm(w))
    W = skew(w)
    if t < 1e-3:
        a, b, c = 1 - t * t / 6, 0.5 - t * t / 24, 1 / 6 - t * t / 120
    else:
        a, b, c = math.sin(t) / t, (1 - math.cos(t)) / t**2, (t - math.sin(t)) / t**3
    R = np.eye(3) + a * W + b * W @ W
    return homogeneous(R, (np.eye(3) + b * W + c * W @ W) @ np.asarray(v, float))


def integrate(robot, q, dv) -> np.ndarray:
    """``q`` moved along the velocity ``dv`` (nv,): q + dv for 1-DoF joints,
    ``T(q) expm(dv^)`` for floating (local (v, w)), planar (local (vx, vy, wz))
    and ball (local w) joints, the group motion whose derivative the Jacobian
    columns are."""
    q = np.array(q, float)
    for j in robot.joints:
        k, v = j.q_index, j.v_index
        if j.type == "floating":
            x = q[k : k + 7]
            T = homogeneous(quat_matrix(x[3:]), x[:3]) @ se3_exp(dv[v : v + 3], dv[v + 3 : v + 6])
            q[k : k + 7] = np.concatenate([T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_quat()])
        elif j.type == "ball":  # local angular velocity: R(q) expm([dw])
            R = quat_matrix(q[k : k + 4]) @ se3_exp([0, 0, 0], dv[v : v + 3])[:3, :3]
            q[k : k + 4] = Rotation.from_matrix(R).as_quat()
        elif j.type == "planar":
            x, y, th = q[k : k + 3]
            T = homogeneous(rodrigues([0, 0, 1], th), [x, y, 0]) @ se3_exp([dv[v], dv[v + 1], 0], [0, 0, dv[v + 2]])
            q[k : k + 3] = T[0, 3], T[1, 3], math.atan2(T[1, 0], T[0, 0])
        else:
            q[k] += dv[v]
    return q


def twists_from_derivative(dT, T) -> dict:
    """The three Jacobian references of a pose derivative, each ``(..., 6)`` rows (v; w):
    WORLD vee(dT T^-1), LOCAL vee(T^-1 dT), LOCAL_WORLD_ALIGNED (dp, vee(dR R^T))."""
    Tinv = np.linalg.inv(T)
    out = {}
    for name, X in (("world", dT @ Tinv), ("local", Tinv @ dT)):
        out[name] = np.concatenate([X[..., :3, 3], vee(X[..., :3, :3])], axis=-1)
    dR_Rt = dT[..., :3, :3] @ np.swapaxes(T[..., :3, :3], -1, -2)
    out["local_world_aligned"] = np.concatenate([dT[..., :3, 3], vee(dR_Rt)], axis=-1)
    return out


#: Step of the central differences. Their error is the truncation e^2 |T'''| / 6
#: (~1e-12 for the metre-sized robots here) plus the rounding eps |T| / e
#: (~2e-10 for |T| ~ 1): tolerating 1e-6 relative (FD_RTOL) keeps a margin of
#: > 1000 while any wrong entry of a column is of the order of the column.
FD_STEP = 1e-6
FD_RTOL = 1e-6


def fd_jacobians(robot, q, e: float = FD_STEP) -> dict:
    """``reference -> (F, 6, nv)``: central differences of forward_kinematics
    at one configuration, column k along velocity direction k."""
    nv = robot.nv
    Qs = [integrate(robot, q, s * e * np.eye(nv)[k]) for k in range(nv) for s in (1, -1)]
    T = robot.forward_kinematics(q)  # (F, 4, 4)
    out = {r: np.zeros((len(robot.frame_names), 6, nv)) for r in PinReference.REFS}
    if nv == 0:
        return out
    Tpm = robot.forward_kinematics(np.array(Qs)).reshape(nv, 2, *T.shape)
    for k in range(nv):
        dT = (Tpm[k, 0] - Tpm[k, 1]) / (2 * e)
        for r, tw in twists_from_derivative(dT, T).items():
            out[r][:, :, k] = tw
    return out


def fd_pose_velocity(robot, q, qdot, e: float = FD_STEP) -> dict:
    """``reference -> (F, 6)``: central difference of every pose along ``qdot``."""
    T = robot.forward_kinematics(q)
    Tp = robot.forward_kinematics(integrate(robot, q, e * qdot))
    Tm = robot.forward_kinematics(integrate(robot, q, -e * qdot))
    return twists_from_derivative((Tp - Tm) / (2 * e), T)


# --------------------------------------------------------------------------
# Synthetic URDF trees
# --------------------------------------------------------------------------


def _word(rng, n=5) -> str:
    return "".join(rng.choice(list(string.ascii_lowercase), n))


def _num(x) -> str:
    return repr(float(x))


def random_tree_urdf(seed: int, n_joints: int = 10, *, types=("revolute", "continuous", "prismatic", "fixed",
                     "floating", "planar"), mimic: str | None = None, planar_axis_z: bool = True) -> str:
    """A random URDF tree, as text.

    Each new link hangs below a random earlier one (branches); origins have
    arbitrary xyz and rpy (some exactly zero, some on quarter-turns), axes are
    not unit and point anywhere (some along ±x, ±y, ±z), and some revolute
    joints are coaxial with the joint above (composite half-turns are
    reachable). Link and joint names are random words, and the file lists
    links and joints shuffled, so file order, name order and tree order differ.

    ``mimic``: ``None`` (no mimic tags); ``"pin"`` (what Pinocchio's mimic
    takes: a revolute/prismatic follower of a revolute/prismatic ancestor
    that mimics nothing); ``"any"`` (leaders anywhere in the tree, continuous
    joints, mimics of mimics). Planar joints get axis ``0 0 1`` unless
    ``planar_axis_z`` is False.
    """
    rng = np.random.default_rng(seed)
    links = [f"base_{_word(rng)}"]
    joints = []  # dicts
    for i in range(n_joints):
        parent_idx = int(rng.integers(len(links)))
        child = f"{_word(rng)}_{i}"
        jtype = str(rng.choice(types))
        above = next((j for j in joints if j["child"] == links[parent_idx]), None)
        axis = rng.normal(size=3)
        if rng.random() < 0.3:
            axis = np.eye(3)[rng.integers(3)] * rng.choice([-1, 1])
        axis = axis * rng.uniform(0.2, 3.0)
        xyz, rpy = rng.uniform(-1, 1, 3), rng.uniform(-math.pi, math.pi, 3)
        r = rng.random()
        if r < 0.1:
            xyz, rpy = np.zeros(3), np.zeros(3)
        elif r < 0.2:
            rpy = rng.choice([0, math.pi / 2, -math.pi / 2, math.pi], 3)
        if (jtype in ("revolute", "continuous") and above is not None and above["type"] in ("revolute", "continuous")
                and rng.random() < 0.4):
            # Coaxial with the joint above: along its axis, no rotation.
            axis = above["axis"] * rng.choice([-0.5, 2.0])
            xyz, rpy = above["axis"] * rng.uniform(-1, 1), np.zeros(3)
        if jtype == "planar" and planar_axis_z:
            axis = np.array([0.0, 0.0, 1.0])
        lo, hi = (-rng.uniform(0.5, 4.0), rng.uniform(0.5, 4.0)) if jtype == "revolute" else (-1.0, 1.0)
        joints.append(dict(name=f"{_word(rng)}{i}", type=jtype, parent=links[parent_idx], child=child,
                           xyz=xyz, rpy=rpy, axis=axis, lower=lo, upper=hi, mimic=None))
        links.append(child)

    if mimic:
        by_child = {j["child"]: j for j in joints}
        for k, j in enumerate(joints):
            if rng.random() > 0.35:
                continue
            if mimic == "pin":
                if j["type"] not in ("revolute", "prismatic"):
                    continue
                cands, up = [], by_child.get(j["parent"])
                while up is not None:
                    if up["type"] in ("revolute", "prismatic") and up["mimic"] is None:
                        cands.append(up)
                    up = by_child.get(up["parent"])
            else:
                if j["type"] not in ("revolute", "continuous", "prismatic"):
                    continue
                cands = [l for l in joints[:k] if l["type"] in ("revolute", "continuous", "prismatic")]
            if cands:
                leader = cands[int(rng.integers(len(cands)))]
                j["mimic"] = (leader["name"], rng.uniform(-2, 2), rng.uniform(-0.5, 0.5))
        if mimic == "pin":  # a leader must not itself follow
            leaders = {j["mimic"][0] for j in joints if j["mimic"]}
            for j in joints:
                if j["name"] in leaders:
                    j["mimic"] = None

    def joint_xml(j):
        parts = [f'<joint name="{j["name"]}" type="{j["type"]}">', f'<parent link="{j["parent"]}"/>',
                 f'<child link="{j["child"]}"/>']
        if rng.random() < 0.9 or np.any(j["xyz"]) or np.any(j["rpy"]):
            parts.append(f'<origin xyz="{" ".join(map(_num, j["xyz"]))}" rpy="{" ".join(map(_num, j["rpy"]))}"/>')
        parts.append(f'<axis xyz="{" ".join(map(_num, j["axis"]))}"/>')
        parts.append(f'<limit lower="{_num(j["lower"])}" upper="{_num(j["upper"])}" effort="1" velocity="1"/>')
        if j["mimic"]:
            leader, m, o = j["mimic"]
            parts.append(f'<mimic joint="{leader}" multiplier="{_num(m)}" offset="{_num(o)}"/>')
        return "".join(parts) + "</joint>"

    link_order = rng.permutation(len(links))
    joint_order = rng.permutation(len(joints))
    body = "\n".join([f'<link name="{links[i]}"/>' for i in link_order] + [joint_xml(joints[i]) for i in joint_order])
    return f'<robot name="synthetic_{seed}">\n{body}\n</robot>\n'


# --------------------------------------------------------------------------
# Comparison helpers
# --------------------------------------------------------------------------

REGIMES = ("uniform", "special", "near_identity")


def some_frames(robot, k: int, seed: int = 0) -> list:
    """Up to ``k`` frames: the deepest half (longest chains), then random others."""
    fn = robot.model.frame_node
    depth = robot.model.ancestors[np.ix_(fn, fn)].sum(axis=1)
    order = list(np.argsort(-depth, kind="stable"))
    deep = order[: (k + 1) // 2]
    rest = [i for i in order if i not in deep]
    rng = np.random.default_rng(seed)
    pick = deep + list(rng.permutation(rest)[: k - len(deep)])
    return [robot.frame_names[i] for i in sorted(pick)]


def neutral_q(robot) -> np.ndarray:
    """All joint values zero (floating joints at the identity quaternion)."""
    q = np.zeros(robot.nq)
    for j in robot.joints:
        if j.type == "floating":
            q[j.q_index + 6] = 1.0
    return q
