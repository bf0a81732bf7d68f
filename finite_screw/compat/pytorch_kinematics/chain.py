"""A drop-in for pytorch-kinematics' URDF chains, computed with finite screws.

>>> import finite_screw.compat.pytorch_kinematics as pk      # was: import pytorch_kinematics as pk
>>> chain = pk.build_serial_chain_from_urdf(open("panda.urdf", "rb").read(), "panda_hand")
>>> chain = chain.to(dtype=torch.float64)
>>> J = chain.jacobian(th)                                   # (B, 6, 7), rows (v; w)
>>> T = chain.forward_kinematics(th).get_matrix()            # (B, 4, 4)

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

Where it differs on purpose (each is tested):

- Precision: the URDF is read in float64 and every constant is built in
  float64, then cast once; a float64 chain is float64 all the way down
  (pytorch-kinematics rounds every offset to float32, ~1e-7 m).
- Coverage: every URDF that :func:`finite_screw.io.urdf.parse_urdf` reads loads,
  floating and planar joints included. A floating joint takes 7 parameters
  ``name.x .y .z .qx .qy .qz .qw`` (6 Jacobian columns: linear then angular
  velocity in the joint frame), a planar joint 3 (``name.x .y .theta``).
- Mimic joints: ``mimic=False`` (the default) treats followers as
  independent joints, as pytorch-kinematics does; ``mimic=True`` follows
  them (a follower has no parameter; its leader's Jacobian column includes
  it).
- A missing ``<axis>`` is URDF's ``1 0 0`` (pytorch-kinematics uses ``0 0 1``).
- Bad input raises finite-screw's errors (``ValueError`` / ``KeyError``
  subclasses): a wrong shape, a NaN or inf, an unknown joint or frame name.
- Joint limits: continuous joints are unbounded whatever ``<limit>`` says.
- ``SerialChain(chain, ...)`` keeps the chain's dtype and device unless told.
- Gradients are plain autograd through the screw products (exact, any order).
"""

from __future__ import annotations

import numpy as np

from ..torch_backend import TorchRobot, torch  # raises the ImportError naming [torch]
from ..errors import FrameNotFoundError, InvalidInputError, JointNotFoundError, URDFError
from ..robot import Robot
from ..io.urdf import URDFModel, parse_urdf

__all__ = [
    "Chain",
    "SerialChain",
    "Transform3d",
    "build_chain_from_urdf",
    "build_serial_chain_from_urdf",
    "calc_jacobian",
]

# The parameter names of the coordinates of multi-DoF joints.
_COORDINATES = {"floating": ("x", "y", "z", "qx", "qy", "qz", "qw"), "planar": ("x", "y", "theta")}


# ---------------------------------------------------------------------------
# Transform3d
# ---------------------------------------------------------------------------


class Transform3d:
    """A batch of rigid transforms, ``get_matrix() -> (N, 4, 4)``: the part of
    pytorch-kinematics' ``Transform3d`` that kinematics results use.

    ``Transform3d(matrix=M)`` with ``M`` ``(4, 4)`` or ``(N, 4, 4)``, or
    ``Transform3d(pos=p, rot=r)`` with ``p`` ``(3,)``/``(N, 3)`` and ``r`` a
    rotation matrix ``(3, 3)``/``(N, 3, 3)`` or a ``wxyz`` quaternion
    ``(4,)``/``(N, 4)``.
    """

    def __init__(self, default_batch_size=1, dtype=torch.float32, device="cpu", matrix=None, rot=None,
                 pos=None):
        if matrix is None:
            matrix = torch.eye(4, dtype=dtype, device=device).expand(default_batch_size, 4, 4).clone()
        else:
            matrix = _as_tensor(matrix, "matrix", dtype, device)
            if matrix.ndim not in (2, 3) or matrix.shape[-2:] != (4, 4):
                raise InvalidInputError(f"matrix: expected shape (4, 4) or (N, 4, 4), got {tuple(matrix.shape)}")
            matrix = matrix.reshape(-1, 4, 4)
        dtype, device = matrix.dtype, matrix.device
        if rot is not None or pos is not None:
            matrix = matrix.clone()
        if rot is not None:
            rot = _as_tensor(rot, "rot", dtype, device)
            if rot.shape[-1] == 4 and rot.ndim in (1, 2):
                rot = _quaternion_to_matrix(rot)
            if rot.ndim not in (2, 3) or rot.shape[-2:] != (3, 3):
                raise InvalidInputError("rot: expected a rotation matrix (N, 3, 3) or a wxyz quaternion "
                                        f"(N, 4), got shape {tuple(rot.shape)}")
            rot = rot.reshape(-1, 3, 3)
            matrix = _broadcast_batch(matrix, rot.shape[0], "rot")
            matrix[:, :3, :3] = rot
        if pos is not None:
            pos = _as_tensor(pos, "pos", dtype, device)
            if pos.ndim not in (1, 2) or pos.shape[-1] != 3:
                raise InvalidInputError(f"pos: expected shape (3,) or (N, 3), got {tuple(pos.shape)}")
            pos = pos.reshape(-1, 3)
            matrix = _broadcast_batch(matrix, pos.shape[0], "pos")
            matrix[:, :3, 3] = pos
        self._matrix = matrix

    @classmethod
    def _wrap(cls, matrix: torch.Tensor) -> "Transform3d":
        t = cls.__new__(cls)
        t._matrix = matrix
        return t

    @property
    def dtype(self):
        return self._matrix.dtype

    @property
    def device(self):
        return self._matrix.device

    def get_matrix(self) -> torch.Tensor:
        """The ``(N, 4, 4)`` matrices."""
        return self._matrix

    def __len__(self) -> int:
        return self._matrix.shape[0]

    def __getitem__(self, item) -> "Transform3d":
        return Transform3d._wrap(self._matrix[item].reshape(-1, 4, 4))

    def compose(self, *others: "Transform3d") -> "Transform3d":
        """``self`` then each of ``others`` applied in the frame it produces:
        the matrix ``self @ other_1 @ other_2 ...`` (pytorch-kinematics' order)."""
        M = self._matrix
        for other in others:
            M = M @ other.get_matrix()
        return Transform3d._wrap(M)

    def inverse(self) -> "Transform3d":
        R, p = self._matrix[:, :3, :3], self._matrix[:, :3, 3:]
        Rt = R.transpose(1, 2)
        top = torch.cat([Rt, -Rt @ p], -1)
        bottom = self._matrix[:, 3:, :]
        return Transform3d._wrap(torch.cat([top, bottom], 1))

    def transform_points(self, points) -> torch.Tensor:
        """Points ``(P, 3)`` or ``(N, P, 3)`` -> ``(N, P, 3)`` (``(P, 3)`` for a single transform)."""
        points = _as_tensor(points, "points", self.dtype, self.device)
        if points.ndim not in (2, 3) or points.shape[-1] != 3:
            raise InvalidInputError(f"points: expected shape (P, 3) or (N, P, 3), got {tuple(points.shape)}")
        M = self._matrix
        out = points @ M[:, :3, :3].transpose(1, 2) + M[:, None, :3, 3]
        return out[0] if out.shape[0] == 1 and points.ndim == 2 else out

    def to(self, device=None, copy: bool = False, dtype=None) -> "Transform3d":
        M = self._matrix.to(device=device or self.device, dtype=dtype or self.dtype, copy=copy)
        return Transform3d._wrap(M)

    def clone(self) -> "Transform3d":
        return Transform3d._wrap(self._matrix.clone())

    def cpu(self) -> "Transform3d":
        return self.to(device="cpu")

    def __repr__(self) -> str:
        return f"Transform3d(N={len(self)}, dtype={self.dtype}, device={self.device})"


# ---------------------------------------------------------------------------
# Chain
# ---------------------------------------------------------------------------


class Chain:
    """A kinematic tree: pytorch-kinematics' ``Chain`` over a finite-screw model.

    Build one with :func:`build_chain_from_urdf`. ``dtype``/``device`` default
    to float32 on the CPU, as in pytorch-kinematics; ``to()`` changes them.
    """

    def __init__(self, model: URDFModel, dtype=torch.float32, device="cpu", mimic: bool = False):
        if not isinstance(model, URDFModel):
            raise InvalidInputError("model: build a Chain with build_chain_from_urdf(urdf_text)")
        self._model = model
        self.mimic = bool(mimic)
        self.robot = Robot.from_tree(model, mimic=self.mimic)
        self._setup(dtype, device)

    def _setup(self, dtype, device):
        self.dtype = dtype
        self.device = device
        self._torch = TorchRobot(self.robot, dtype=dtype, device=device)
        robot = self.robot
        names: list[str] = []
        for j in robot.joints:
            names += [j.name] if j.nq == 1 else [f"{j.name}.{c}" for c in _COORDINATES[j.type]]
        self._parameter_names = names
        self._parameter_index = {n: k for k, n in enumerate(names)}
        self.n_joints = len(names)
        # pytorch-kinematics numbers frames breadth-first (children in file order).
        F = len(robot.frame_names)
        depth = np.zeros(F, dtype=int)
        for i in range(1, F):
            depth[i] = depth[robot.link_parent[i]] + 1
        self._bfs = tuple(sorted(range(F), key=lambda i: (depth[i], i)))
        self.idx_to_frame = {k: robot.frame_names[i] for k, i in enumerate(self._bfs)}
        self.frame_to_idx = {name: k for k, name in self.idx_to_frame.items()}
        self.low = torch.tensor(np.array(robot.lower), dtype=dtype, device=device)
        self.high = torch.tensor(np.array(robot.upper), dtype=dtype, device=device)

    def to(self, dtype=None, device=None) -> "Chain":
        """Move to another dtype and/or device (in place, like pytorch-kinematics);
        the constants are rebuilt from float64."""
        self._setup(dtype or self.dtype, device or self.device)
        return self

    # ------------------------------------------------------------------ names

    def get_joint_parameter_names(self, exclude_fixed: bool = True) -> list[str]:
        """The parameters, in the order of ``th``: moving joints depth-first,
        siblings in file order (a multi-DoF joint has one per coordinate)."""
        if exclude_fixed:
            return list(self._parameter_names)
        return [name for name in self.robot.link_joint_name if name is not None]

    def get_frame_names(self, exclude_fixed: bool = True) -> list[str]:
        """Frame (= link) names depth-first; ``exclude_fixed`` drops the frames
        whose joint is fixed (the root included), as pytorch-kinematics does."""
        robot = self.robot
        return [name for name, code in zip(robot.frame_names, robot.link_type)
                if not exclude_fixed or code != 0]

    def get_link_names(self) -> list[str]:
        return list(self.robot.frame_names)

    def get_frame_indices(self, *frame_names: str) -> torch.Tensor:
        """pytorch-kinematics' (breadth-first) frame indices; FrameNotFoundError if unknown."""
        try:
            return torch.tensor([self.frame_to_idx[n] for n in frame_names], dtype=torch.long, device=self.device)
        except (KeyError, TypeError):
            bad = next(n for n in frame_names if not isinstance(n, str) or n not in self.frame_to_idx)
            raise FrameNotFoundError(bad, self.frame_to_idx) from None

    def get_all_frame_indices(self) -> torch.Tensor:
        return self.get_frame_indices(*self.get_frame_names(exclude_fixed=False))

    def get_joint_limits(self):
        """``(low, high)`` lists in parameter order (``±inf`` where unbounded)."""
        return self.low.tolist(), self.high.tolist()

    def clamp(self, th) -> torch.Tensor:
        return torch.clamp(self.ensure_tensor(th), self.low, self.high)

    def print_tree(self, do_print: bool = True) -> str:
        robot = self.robot
        depth = {0: 0}
        lines = [robot.frame_names[0]]
        for i in range(1, len(robot.frame_names)):
            depth[i] = depth[int(robot.link_parent[i])] + 1
            lines.append(" \t" * depth[i] + robot.frame_names[i])
        tree = "\n".join(lines)
        if do_print:
            print(tree)
        return tree

    def __str__(self) -> str:
        return self.print_tree(do_print=False)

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
            values = [_as_tensor(th[n], f"th[{n!r}]", self.dtype, self.device) for n in self._parameter_names]
            try:
                values = torch.broadcast_tensors(*values)
            except RuntimeError as exc:
                raise InvalidInputError(f"th: the dict's values have incompatible shapes ({exc})") from None
            return torch.stack(values, -1)
        return _as_tensor(th, "th", self.dtype, self.device)

    def _batch(self, th) -> torch.Tensor:
        """``th`` as ``(B, n_joints)``, checked (shape, NaN, inf)."""
        th = self.ensure_tensor(th)
        if th.ndim == 1:
            th = th[None]
        if th.ndim != 2 or th.shape[-1] != self.n_joints:
            raise InvalidInputError(f"th: expected shape ({self.n_joints},) or (B, {self.n_joints}), "
                                    f"got {tuple(th.shape)}")
        return self._torch.check_q(th, "th")

    def _frames(self, frame_indices) -> tuple:
        """pytorch-kinematics frame indices -> our frame indices."""
        if frame_indices is None:
            return self._torch._all_frames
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

    def forward_kinematics(self, th, frame_indices=None) -> dict:
        """``{frame name: Transform3d}`` of the given frames (all by default),
        world = the root link; matrices ``(B, 4, 4)``."""
        frames = self._frames(frame_indices)
        q = self._batch(th)
        T = self._torch._poses(q.t(), frames)  # (n, B, 4, 4)
        names = self.robot.frame_names
        # unbind, not T[k]: its backward is one stack, where n selects would
        # each scatter into a zero (n, B, 4, 4) gradient.
        return {names[f]: Transform3d._wrap(Tk) for Tk, f in zip(T.unbind(0), frames)}

    def forward_kinematics_tensor(self, th) -> torch.Tensor:
        """All frames' transforms ``(num_frames, B, 4, 4)`` in frame-index order."""
        return self._torch._poses(self._batch(th).t(), self._bfs)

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
        model = chain._model
        full = chain.robot
        root = root_frame_name or full.root
        end_index = full.frame_index(end_frame_name) if isinstance(end_frame_name, str) else None
        if end_index is None:
            raise FrameNotFoundError(str(end_frame_name), full.frame_names)
        root_index = full.frame_index(root)
        if not full.ancestors[end_index, root_index]:
            raise InvalidInputError(
                f"end_frame_name: {end_frame_name!r} is not below root_frame_name {root!r}")
        path = [full.frame_names[g] for g in np.flatnonzero(full.ancestors[end_index])
                if full.ancestors[g, root_index]]  # root first: topological order
        joints = tuple(model.parent_joint(link) for link in path[1:])
        sub = URDFModel(name=model.name, source=model.source, links=tuple(path), joints=joints, root=root)
        self._model = sub
        self.mimic = chain.mimic
        try:
            self.robot = Robot.from_tree(sub, mimic=self.mimic)
        except URDFError as exc:
            raise URDFError(f"serial chain {root!r} -> {end_frame_name!r} with mimic=True: {exc} "
                            "(a mimic leader outside the chain; use mimic=False)") from None
        self._end = len(path) - 1
        self._setup(dtype or chain.dtype, device or chain.device)

    def forward_kinematics(self, th, end_only: bool = True):
        """The end frame's ``Transform3d`` relative to the root link, or with
        ``end_only=False`` the dict of every frame of the chain."""
        if not end_only:
            return super().forward_kinematics(th)
        q = self._batch(th)
        T = self._torch._poses(q.t(), (self._end,))
        return Transform3d._wrap(T[0])

    def jacobian(self, th, locations=None, ret_eef_pose: bool = False):
        """``(B, 6, n)``, rows ``(v; w)``: the velocity of the end-effector
        point (shifted by ``locations`` ``(3,)``/``(B, 3)`` given in the
        end-effector frame, or a Transform3d) and the angular velocity, in
        the root's axes; with ``ret_eef_pose`` also the pose ``(B, 4, 4)``
        (times the tool transform)."""
        q = self._batch(th)
        J, T = self._torch._jacobian_and_pose(q.t(), self._end, "local_world_aligned")
        if locations is not None:
            tool = locations.get_matrix() if isinstance(locations, Transform3d) else None
            if tool is None:
                offset = _as_tensor(locations, "locations", self.dtype, self.device)
                if offset.ndim not in (1, 2) or offset.shape[-1] != 3:
                    raise InvalidInputError(f"locations: expected shape (3,) or (B, 3), got {tuple(offset.shape)}")
                _check_finite(offset, "locations")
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


# ---------------------------------------------------------------------------
# Builders
# ---------------------------------------------------------------------------


def build_chain_from_urdf(data, *, mimic: bool = False) -> Chain:
    """A :class:`Chain` from URDF text (``str`` or ``bytes``). ``mimic=True``
    follows mimic joints; the default treats them as independent, like
    pytorch-kinematics."""
    return Chain(_parse(data), mimic=mimic)


def build_serial_chain_from_urdf(data, end_link_name: str, root_link_name: str = "", *,
                                 mimic: bool = False) -> SerialChain:
    """A :class:`SerialChain` from URDF text, from ``root_link_name`` (default:
    the URDF's root) to ``end_link_name``."""
    return SerialChain(build_chain_from_urdf(data, mimic=mimic), end_link_name, root_link_name or "")


def calc_jacobian(serial_chain: SerialChain, th, tool=None, ret_eef_pose: bool = False):
    """pytorch-kinematics' ``calc_jacobian``: ``serial_chain.jacobian(th, tool)``."""
    return serial_chain.jacobian(th, locations=tool, ret_eef_pose=ret_eef_pose)


# ---------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------


def _parse(data) -> URDFModel:
    if not isinstance(data, (str, bytes, bytearray)):
        raise InvalidInputError(f"data: expected URDF text (str or bytes), got {type(data).__name__}")
    text = data.decode("utf-8") if isinstance(data, (bytes, bytearray)) else data
    if not text.lstrip().startswith("<"):
        raise InvalidInputError("data: expected URDF text (it does not start with '<'); "
                                "pass open(path, 'rb').read() for a file")
    return parse_urdf(bytes(data) if isinstance(data, (bytes, bytearray)) else data)


def _as_tensor(x, name: str, dtype, device) -> torch.Tensor:
    if torch.is_tensor(x):
        if not (x.dtype.is_floating_point or x.dtype in (torch.int32, torch.int64)):
            raise InvalidInputError(f"{name}: expected a real tensor, got dtype {x.dtype}")
        return x.to(dtype=dtype, device=device)
    try:
        return torch.as_tensor(np.asarray(x, dtype=np.float64), dtype=dtype, device=device)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: cannot convert to a float tensor ({exc})") from None


def _check_finite(x: torch.Tensor, name: str) -> None:
    if not bool(torch.isfinite(x).all()):
        raise InvalidInputError(f"{name}: non-finite entries (NaN or inf)")


def _broadcast_batch(matrix: torch.Tensor, n: int, name: str) -> torch.Tensor:
    if matrix.shape[0] == n:
        return matrix
    if matrix.shape[0] == 1:
        return matrix.expand(n, 4, 4).clone()
    if n == 1:
        return matrix
    raise InvalidInputError(f"{name}: batch {n} does not match the matrix batch {matrix.shape[0]}")


def _quaternion_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """``wxyz`` quaternions ``(..., 4)`` (normalised here) -> ``(..., 3, 3)``."""
    q = q / torch.linalg.vector_norm(q, dim=-1, keepdim=True)
    w, x, y, z = q.unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], -1).reshape(q.shape[:-1] + (3, 3))
