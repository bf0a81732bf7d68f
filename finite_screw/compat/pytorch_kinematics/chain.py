"""``Chain`` and ``SerialChain``: pytorch-kinematics' chains over a finite-screw model.

The calls and their meaning follow pytorch-kinematics 0.10: frames are link
names; joint parameters are the moving joints depth-first, siblings in file
order; frame indices number the frames breadth-first; ``forward_kinematics``
returns ``{frame: Transform3d}`` with ``(B, 4, 4)`` matrices;
``SerialChain.jacobian`` is ``(B, 6, n)``, rows ``(v; w)``: the velocity of
the end-effector point (plus ``locations``, offsets in the end-effector
frame) and the angular velocity, both in the serial chain's root axes, and
the chain's poses are relative to its root link. ``th`` is a list, an
array, a tensor (1-D: one configuration, 2-D: a batch) or a dict keyed by
joint name.

The numbers come from :class:`~finite_screw.torch_backend.TorchRobot`
(finite-screw products, docs/chains.md and docs/jacobians.md); the
``Frame``/``Joint`` tree of ``frame.py`` only describes the file. The
documented differences from pytorch-kinematics are listed in the package
docstring (``finite_screw/compat/pytorch_kinematics/__init__.py``).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import FrameNotFoundError, InvalidInputError, JointNotFoundError, URDFError
from ...model import KinematicTree
from ...robot import Robot
from ...torch_backend import TorchRobot, torch  # raises the ImportError naming [torch]
from .frame import Frame, Joint, Link
from .transforms.transform3d import Transform3d, as_tensor, wrap

__all__ = ["Chain", "SerialChain", "ensure_2d_tensor", "get_batch_size", "get_dict_elem_shape", "get_n_joints"]

# The parameter names of the coordinates of multi-DoF joints.
_COORDINATES = {"floating": ("x", "y", "z", "qx", "qy", "qz", "qw"), "planar": ("x", "y", "theta"),
                "ball": ("qx", "qy", "qz", "qw")}
# pytorch-kinematics' joint type names.
_PK_TYPE = {"continuous": "revolute"}


# ---------------------------------------------------------------------------
# pytorch-kinematics' module-level helpers on th
# ---------------------------------------------------------------------------


def get_n_joints(th) -> int:
    """The number of joint values in ``th`` (a tensor's or array's last axis, a list's or dict's length)."""
    if torch.is_tensor(th) or isinstance(th, np.ndarray):
        return th.shape[-1]
    if isinstance(th, (list, dict)):
        return len(th)
    raise InvalidInputError(f"th: expected a tensor, array, list or dict, got {type(th).__name__}")


def get_dict_elem_shape(th_dict: dict) -> tuple:
    """The shape of a ``th`` dict's first value (``()`` for a number)."""
    if not isinstance(th_dict, dict) or not th_dict:
        raise InvalidInputError("th_dict: expected a non-empty dict of joint values")
    elem = next(iter(th_dict.values()))
    return tuple(elem.shape) if torch.is_tensor(elem) or isinstance(elem, np.ndarray) else ()


def get_batch_size(th) -> int:
    """The batch size of ``th`` (a list is one configuration)."""
    if torch.is_tensor(th) or isinstance(th, np.ndarray):
        return th.shape[0]
    if isinstance(th, dict):
        shape = get_dict_elem_shape(th)
        return shape[0] if shape else 1
    if isinstance(th, list):
        return 1
    raise InvalidInputError(f"th: expected a tensor, array, list or dict, got {type(th).__name__}")


def ensure_2d_tensor(th, dtype, device):
    """``(th as (N, n), N)``."""
    th = th if torch.is_tensor(th) else as_tensor(th, "th", dtype, device)
    th = th.reshape(1, -1) if th.ndim <= 1 else th
    return th, th.shape[0]


# ---------------------------------------------------------------------------
# The one place that calls TorchRobot (its public API)
# ---------------------------------------------------------------------------


def _poses(tr: TorchRobot, q: torch.Tensor, frames: tuple) -> torch.Tensor:
    """``T_world_frame`` of ``frames`` (our frame indices) from ``q (B, nq)``,
    frame-major ``(n, B, 4, 4)`` (pytorch-kinematics' layout; a view)."""
    try:
        return tr.forward_kinematics(q, frames=frames).transpose(0, 1)
    except InvalidInputError as exc:
        raise _named_th(exc) from None


def _frame_poses(tr: TorchRobot, q: torch.Tensor, frames: tuple) -> tuple:
    """``T_world_frame`` of ``frames`` (our frame indices) from ``q (B, nq)``,
    one ``(B, 4, 4)`` tensor per frame."""
    try:
        return tr.frame_poses(q, frames)
    except InvalidInputError as exc:
        raise _named_th(exc) from None


def _jacobian_and_pose(tr: TorchRobot, q: torch.Tensor, frame: int, reference: str):
    """``(J (B, 6, nv), T_world_frame (B, 4, 4))`` from ``q (B, nq)``."""
    try:
        return tr.jacobian_and_pose(q, frame, reference)
    except InvalidInputError as exc:
        raise _named_th(exc) from None


def _named_th(exc: InvalidInputError) -> InvalidInputError:
    """TorchRobot checks the values of ``q`` (``Chain._batch`` checks only its
    shape, so that they are scanned once) and names it ``q``; the user's
    argument here is ``th``."""
    message = str(exc)
    return InvalidInputError("th: " + message[3:]) if message.startswith("q: ") else exc


# ---------------------------------------------------------------------------
# Chain
# ---------------------------------------------------------------------------


class Chain:
    """A kinematic tree: pytorch-kinematics' ``Chain`` over a finite-screw model.

    Build one with ``build_chain_from_urdf`` (or ``_mjcf``/``_sdf``).
    ``dtype``/``device`` default to float32 on the CPU, as in
    pytorch-kinematics; ``to()`` changes them (in place) and rebuilds every
    constant from float64.
    """

    def __init__(self, tree: KinematicTree, dtype=torch.float32, device="cpu", mimic: bool = False):
        if not isinstance(tree, KinematicTree):
            raise InvalidInputError("tree: build a Chain with build_chain_from_urdf(urdf_text) "
                                    "(or build_chain_from_mjcf / build_chain_from_sdf)")
        self._tree = tree
        self.mimic = bool(mimic)
        self.robot = Robot.from_tree(tree, mimic=self.mimic)
        self._setup(dtype, device)

    def _setup(self, dtype, device):
        self.dtype = dtype
        self.device = torch.device(device) if isinstance(device, str) else device
        self._torch = TorchRobot(self.robot, dtype=dtype, device=self.device)
        robot, model = self.robot, self.robot.model
        names: list[str] = []
        for j in robot.joints:
            names += [j.name] if j.nq == 1 else [f"{j.name}.{c}" for c in _COORDINATES[j.type]]
        self._parameter_names = names
        self._parameter_index = {n: k for k, n in enumerate(names)}
        self.n_joints = len(names)
        # pytorch-kinematics numbers frames breadth-first (children in file order).
        parent_of = robot.tree  # frame -> (parent frame, joint above it)
        F = len(robot.frame_names)
        depth = np.zeros(F, dtype=int)
        for i, name in enumerate(robot.frame_names):  # topological: a parent before its children
            parent = parent_of[name][0]
            depth[i] = 0 if parent is None else depth[robot.frame_index(parent)] + 1
        self._bfs = tuple(sorted(range(F), key=lambda i: (depth[i], i)))
        self.idx_to_frame = {k: robot.frame_names[i] for k, i in enumerate(self._bfs)}
        self.frame_to_idx = {name: k for k, name in self.idx_to_frame.items()}
        # Limits stay float64 in Python (get_joint_limits); these tensors are the chain's dtype.
        self._lower = [float(x) for x in model.lower]
        self._upper = [float(x) for x in model.upper]
        self.low = torch.tensor(self._lower, dtype=dtype, device=self.device)
        self.high = torch.tensor(self._upper, dtype=dtype, device=self.device)
        self.identity = torch.eye(4, dtype=dtype, device=self.device).unsqueeze(0)
        self._root = self._build_frames()

    def _build_frames(self) -> Frame:
        """The ``Frame`` tree of pytorch-kinematics (names, joints, limits,
        offsets) over the visible frames; ``self._joints`` holds a ``Joint``
        for every joint of the file, those of hidden nodes (an MJCF body's
        earlier joints) included."""
        robot, tree, model = self.robot, self._tree, self.robot.model
        info = {j.name: j for j in robot.joints}
        kw = dict(dtype=self.dtype, device=self.device)
        self._joints: dict[str, Joint] = {}
        for j in tree.joints:
            ji = info.get(j.name)
            limits = velocity = effort = None
            if ji is not None:
                lo, hi = float(model.lower[ji.q_index]), float(model.upper[ji.q_index])
                limits = None if (math.isinf(lo) and math.isinf(hi)) else (lo, hi)
                velocity = None if ji.velocity is None else (-float(ji.velocity), float(ji.velocity))
                effort = None if ji.effort is None else (-float(ji.effort), float(ji.effort))
            elif j.type != "fixed":  # a mimic follower (mimic=True): the file's limits
                limits = (float(j.lower), float(j.upper))
            self._joints[j.name] = Joint(
                j.name, offset=Transform3d(matrix=torch.tensor(np.asarray(j.origin), **kw)),
                joint_type=_PK_TYPE.get(j.type, j.type), axis=np.asarray(j.axis, dtype=float), limits=limits,
                velocity_limits=velocity, effort_limits=effort, **kw)
        frames: dict[str, Frame] = {}
        root = None
        for name, (parent, joint_name) in robot.tree.items():
            frame = Frame(name, link=Link(name), joint=self._joints.get(joint_name) or Joint())
            frames[name] = frame
            if parent is None:
                root = frame
            else:
                frames[parent].add_child(frame)
        return root

    def to(self, dtype=None, device=None) -> "Chain":
        """Move to another dtype and/or device (in place, like pytorch-kinematics);
        the constants are rebuilt from float64."""
        self._setup(dtype or self.dtype, device or self.device)
        return self

    # ------------------------------------------------------------------ the tree

    def __str__(self) -> str:
        return str(self._root)

    def print_tree(self, do_print: bool = True) -> str:
        """The tree drawn with ``├──``/``└──``, as pytorch-kinematics."""
        tree = str(self._root)
        if do_print:
            print(tree)
        return tree

    def _walk(self, frame: Frame | None = None):
        frame = self._root if frame is None else frame
        yield frame
        for child in frame.children:
            yield from self._walk(child)

    def find_frame(self, name: str):
        """The ``Frame`` called ``name``, or None (as pytorch-kinematics)."""
        return next((f for f in self._walk() if f.name == name), None)

    def find_link(self, name: str):
        """The ``Link`` called ``name``, or None."""
        return next((f.link for f in self._walk() if f.link.name == name), None)

    def find_joint(self, name: str):
        """The ``Joint`` called ``name``, or None."""
        return self._joints.get(name) if isinstance(name, str) else None

    def get_joints(self, exclude_fixed: bool = True) -> list:
        """The ``Joint`` objects depth-first: with ``exclude_fixed`` the moving
        ones, in parameter order (one per joint: a floating joint is one
        Joint of 7 parameters); else every joint, fixed ones included."""
        if exclude_fixed:
            return [self._joints[j.name] for j in self.robot.joints]
        return [self._joints[j.name] for j in self._tree_order()]

    def _tree_order(self, link=None) -> list:
        """The file's joints depth-first from ``link`` (the root), children in file order."""
        out = []
        for j in self._tree.child_joints(self._tree.root if link is None else link):
            out.append(j)
            out += self._tree_order(j.child)
        return out

    def get_links(self) -> list:
        return [f.link for f in self._walk()]

    def get_joint_parent_frame_names(self, exclude_fixed: bool = True) -> list[str]:
        """The frames whose joint is moving (``exclude_fixed``) or every frame."""
        return [f.name for f in self._walk() if not (exclude_fixed and f.joint.joint_type == "fixed")]

    def get_joints_and_child_links(self):
        """Yield ``(joint, [links moved by it])`` per moving joint, children first."""
        def walk(frame):
            links = [frame.link]
            for child in frame.children:
                links += yield from walk(child)
            if frame.joint.joint_type != "fixed":
                yield frame.joint, links
            return links
        yield from walk(self._root)

    # ------------------------------------------------------------------ names

    def get_joint_parameter_names(self, exclude_fixed: bool = True) -> list[str]:
        """The parameters, in the order of ``th``: moving joints depth-first,
        siblings in file order (a multi-DoF joint has one per coordinate);
        ``exclude_fixed=False``: every joint's name, fixed ones included."""
        if exclude_fixed:
            return list(self._parameter_names)
        return [j.name for j in self.get_joints(exclude_fixed=False)]

    def get_frame_names(self, exclude_fixed: bool = True) -> list[str]:
        """Frame (= link) names depth-first; ``exclude_fixed`` drops the frames
        whose joint is fixed (the root included), as pytorch-kinematics does."""
        return [f.name for f in self._walk() if not exclude_fixed or f.joint.joint_type != "fixed"]

    def get_link_names(self) -> list[str]:
        return [f.link.name for f in self._walk()]

    def get_frame_indices(self, *frame_names: str) -> torch.Tensor:
        """pytorch-kinematics' (breadth-first) frame indices; FrameNotFoundError if unknown."""
        for n in frame_names:
            if not isinstance(n, str) or n not in self.frame_to_idx:
                raise FrameNotFoundError(str(n), self.frame_to_idx)
        return torch.tensor([self.frame_to_idx[n] for n in frame_names], dtype=torch.long, device=self.device)

    def get_all_frame_indices(self) -> torch.Tensor:
        return self.get_frame_indices(*self.get_frame_names(exclude_fixed=False))

    # ------------------------------------------------------------------ limits

    def get_joint_limits(self):
        """``(low, high)`` lists of float64 Python floats in parameter order
        (``±inf`` where unbounded), exactly the file's values whatever the
        chain's dtype."""
        return list(self._lower), list(self._upper)

    def _symmetric(self, attribute: str):
        low, high = [], []
        for j in self.robot.joints:
            value = getattr(j, attribute)
            pair = (-math.inf, math.inf) if value is None else (-float(value), float(value))
            low += [pair[0]] * j.nq
            high += [pair[1]] * j.nq
        return low, high

    def get_joint_velocity_limits(self):
        """``(low, high)``: ``∓`` the file's velocity limit per parameter (``±inf`` if none)."""
        return self._symmetric("velocity")

    def get_joint_effort_limits(self):
        """``(low, high)``: ``∓`` the file's effort limit per parameter (``±inf`` if none)."""
        return self._symmetric("effort")

    def clamp(self, th) -> torch.Tensor:
        """``th`` as a tensor, clamped to the joint limits."""
        return torch.clamp(self.ensure_tensor(th), self.low, self.high)

    # ------------------------------------------------------------------ evaluation

    def ensure_tensor(self, th) -> torch.Tensor:
        """``th`` (list, array, tensor or ``{joint name: value}``) as a tensor
        ``(..., n_joints)`` of this chain's dtype and device. A dict must give
        every parameter."""
        if isinstance(th, dict):
            unknown = [k for k in th if k not in self._parameter_index]
            if unknown:
                raise JointNotFoundError(unknown[0], self._parameter_names)
            missing = [n for n in self._parameter_names if n not in th]
            if missing:
                raise InvalidInputError(f"th: no value for {len(missing)} joints: {', '.join(missing[:10])}")
            values = [as_tensor(th[n], f"th[{n!r}]", self.dtype, self.device) for n in self._parameter_names]
            try:
                values = torch.broadcast_tensors(*values)
            except RuntimeError as exc:
                raise InvalidInputError(f"th: the dict's values have incompatible shapes ({exc})") from None
            return torch.stack(values, -1)
        return as_tensor(th, "th", self.dtype, self.device)

    def _batch(self, th) -> torch.Tensor:
        """``th`` as ``(B, n_joints)``, its shape checked (its values are
        checked by the TorchRobot call it goes to: ``_named_th``)."""
        th = self.ensure_tensor(th)
        if th.ndim == 1:
            th = th[None]
        if th.ndim != 2 or th.shape[-1] != self.n_joints:
            raise InvalidInputError(f"th: expected shape ({self.n_joints},) or (B, {self.n_joints}), "
                                    f"got {tuple(th.shape)}")
        return th

    def _frames(self, frame_indices) -> tuple:
        """pytorch-kinematics frame indices -> our frame indices."""
        if frame_indices is None:
            return self._all_frames
        if torch.is_tensor(frame_indices):
            frame_indices = frame_indices.reshape(-1).tolist()
        elif isinstance(frame_indices, (int, np.integer)):
            frame_indices = [frame_indices]
        out = []
        for k in frame_indices:
            if not isinstance(k, (int, np.integer)) or int(k) not in self.idx_to_frame:
                raise FrameNotFoundError(str(k), [str(i) for i in self.idx_to_frame])
            out.append(self._bfs[int(k)])
        return tuple(out)

    @property
    def _all_frames(self) -> tuple:
        return tuple(range(len(self.robot.frame_names)))

    def forward_kinematics(self, th, frame_indices=None) -> dict:
        """``{frame name: Transform3d}`` of the given frames (all by default),
        world = the root link; matrices ``(B, 4, 4)``."""
        frames = self._frames(frame_indices)
        poses = _frame_poses(self._torch, self._batch(th), frames)
        names = self.robot.frame_names
        return {names[f]: wrap(T) for T, f in zip(poses, frames)}

    def forward_kinematics_tensor(self, th, analytical_grad: bool = True) -> torch.Tensor:
        """All frames' transforms ``(num_frames, B, 4, 4)`` in frame-index order
        (``analytical_grad``: accepted for pytorch-kinematics' signature; the
        gradient is always exact)."""
        return _poses(self._torch, self._batch(th), self._bfs)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({self.robot.name!r}, n_joints={self.n_joints}, "
                f"dtype={self.dtype}, device={self.device}, mimic={self.mimic})")


class SerialChain(Chain):
    """The path from ``root_frame_name`` (default: the root) to
    ``end_frame_name``, as its own chain: its parameters are the path's
    joints, its poses and Jacobians are relative to (in the axes of) its
    root link, as in pytorch-kinematics."""

    def __init__(self, chain: Chain, end_frame_name: str, root_frame_name: str = "", dtype=None, device=None):
        if not isinstance(chain, Chain):
            raise InvalidInputError(f"chain: expected a Chain, got {type(chain).__name__}")
        tree = chain._tree
        full = chain.robot
        root = root_frame_name or full.root
        for arg, name in (("end_frame_name", end_frame_name), ("root_frame_name", root)):
            if not isinstance(name, str) or name not in full.frame_names:
                raise FrameNotFoundError(str(name), full.frame_names)
        # The tree's links from the end up to the root (hidden nodes included).
        path = [end_frame_name]
        while path[-1] != root:
            joint = tree.parent_joint(path[-1])
            if joint is None:
                raise InvalidInputError(
                    f"end_frame_name: {end_frame_name!r} is not below root_frame_name {root!r}")
            path.append(joint.parent)
        path.reverse()
        joints = tuple(tree.parent_joint(link) for link in path[1:])
        sub = KinematicTree(name=tree.name, source=tree.source, links=tuple(path), joints=joints, root=root,
                            roles={link: tree.role(link) for link in path})
        self._tree = sub
        self.mimic = chain.mimic
        try:
            self.robot = Robot.from_tree(sub, mimic=self.mimic)
        except URDFError as exc:
            raise URDFError(f"serial chain {root!r} -> {end_frame_name!r} with mimic=True: {exc} "
                            "(a mimic leader outside the chain; use mimic=False)") from None
        self._end = self.robot.frame_index(end_frame_name)
        self._setup(dtype or chain.dtype, device or chain.device)

    def forward_kinematics(self, th, end_only: bool = True):
        """The end frame's ``Transform3d`` relative to the root link, or with
        ``end_only=False`` the dict of every frame of the chain."""
        if not end_only:
            return super().forward_kinematics(th)
        return wrap(_frame_poses(self._torch, self._batch(th), (self._end,))[0])

    def jacobian(self, th, locations=None, ret_eef_pose: bool = False):
        """``(B, 6, n)``, rows ``(v; w)``: the velocity of the end-effector
        point (shifted by ``locations`` ``(3,)``/``(B, 3)`` given in the
        end-effector frame, or a Transform3d) and the angular velocity, in
        the root's axes; with ``ret_eef_pose`` also the pose ``(B, 4, 4)``
        (times the tool transform)."""
        q = self._batch(th)
        J, T = _jacobian_and_pose(self._torch, q, self._end, "local_world_aligned")
        if locations is not None:
            tool = locations.get_matrix() if isinstance(locations, Transform3d) else None
            if tool is None:
                offset = as_tensor(locations, "locations", self.dtype, self.device)
                if offset.ndim not in (1, 2) or offset.shape[-1] != 3:
                    raise InvalidInputError(f"locations: expected shape (3,) or (B, 3), got {tuple(offset.shape)}")
                if not bool(torch.isfinite(offset).all()):
                    raise InvalidInputError("locations: non-finite entries (NaN or inf)")
                tool = Transform3d(pos=offset.reshape(-1, 3), dtype=self.dtype, device=self.device).get_matrix()
            else:
                tool = tool.to(dtype=self.dtype, device=self.device)
            if tool.shape[0] not in (1, q.shape[0]):
                raise InvalidInputError(f"locations: batch {tool.shape[0]} does not match th's {q.shape[0]}")
            T_tool = T @ tool
            shift = T_tool[:, :3, 3] - T[:, :3, 3]  # the offset in the root's axes
            w = J[:, 3:]
            J = torch.cat([J[:, :3] + torch.linalg.cross(w, shift[:, :, None].expand_as(w), dim=1), w], 1)
            T = T_tool
        return (J, T) if ret_eef_pose else J

    def jacobian_tensor(self, th, ret_eef_pose: bool = False, all_transforms=None):
        """pytorch-kinematics' compilable Jacobian: :meth:`jacobian` without
        ``locations`` (``all_transforms``, its precomputed FK, is not needed:
        the Jacobian and the pose come from one pass)."""
        return self.jacobian(th, ret_eef_pose=ret_eef_pose)
