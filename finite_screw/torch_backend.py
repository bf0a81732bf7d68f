"""The same robot model over torch tensors: FK, finite screws and Jacobians, differentiable.

:class:`TorchRobot` is the public torch face of a :class:`~finite_screw.Robot`:
it checks input and picks a path; the math is the torch evaluator
(``finite_screw/evaluators/torch/``), which packs the robot's
:class:`~finite_screw.model.Model` once (docs/model.md) and evaluates the
chain of finite screws (docs/chains.md) and the derivative law's Jacobian
(Eq. 22-25, docs/jacobians.md) vectorised over the batch.

Shapes, batch axes first: ``forward_kinematics(q, frames) -> (..., K, 4, 4)``
(``frame_poses(q, frames)``: the same as ``K`` tensors ``(..., 4, 4)``),
``finite_screws(q) -> (..., F, 8)`` (homogeneous ``(w, a, c, b)``,
normalised: ``w^2 + |a|^2/4 = 1``, ``w c + a.b/4 = 0``; ``H`` and ``-H`` are
the same displacement, docs/conventions.md), ``joint_screws(q) -> (..., nv, 6)``
``(w; v)`` and ``jacobian(q, frame, reference) -> (..., 6, nv)`` rows
``(v; w)``. The poses and Jacobians may be views of frame-major storage, not
contiguous: ``reshape``, not ``view``, or call ``.contiguous()``.

Paths:

- The plain torch path (``fast=False``, and always off the CPU): torch ops
  only. Autograd runs through it to any order; it runs under
  ``torch.compile(fullgraph=True)`` and under ``torch.func`` transforms
  (``vmap``, ``jacrev``, ``grad``).
- The CPU fast path (``fast=True``, the default on the CPU): when numba is
  installed, every joint is 1-DoF (revolute, prismatic, mimic; no floating,
  planar or ball joint, whose quaternion / angle coordinates would need the
  chart map from velocities to ``q``) and every node is a frame,
  ``forward_kinematics`` (and ``frame_poses``) runs the compiled evaluator
  (``Robot.evaluator("numba")``, into a frame-major ``out=``: each frame's
  poses contiguous) inside a ``torch.autograd.Function`` whose backward is exact:
  ``dL/dq_k = sum_{f below k} <G_f T_f^T, hat(xi_k)>`` (``evaluators/torch/grad.py``).
  The backward is one compiled pass; when a graph of the gradient is asked
  for (``create_graph=True``: a Hessian, a gradient penalty) it is the same
  formula in torch ops over the plain path's poses, so the fast path is
  differentiable to any order too. ``jacobian`` on the
  fast path is the compiled Jacobian when ``q`` needs no gradient; with
  ``q.requires_grad`` (a derivative of the Jacobian) it takes the plain
  path. Under ``torch.compile`` or a ``torch.func`` transform every call
  takes the plain path. ``finite_screws`` and ``joint_screws`` always take
  the plain path.

Input checks: a wrong shape is refused always; a NaN / inf entry and a zero
quaternion are refused except while tracing (``torch.compile``, a
``torch.func`` transform), where reading a value would break the trace. On
the fast path the compiled kernels scan the values (they do anyway), and
their refusal is reported as the plain path reports it.
"""

from __future__ import annotations

import math
import sys

import numpy as np

try:
    import torch
except ImportError:  # pragma: no cover - exercised only without torch
    raise ImportError(
        "finite_screw.torch_backend needs torch: pip install 'finite-screw[torch]'"
    ) from None

from .errors import InvalidInputError
from .evaluators.torch import TorchConstants, as_tensor
from .evaluators.torch import second_order as so
from .evaluators.torch.grad import gradient_rows, stacked_gradient_rows
from .model import FIXED, ONE_DOF, check_reference
from .settings import numba_available

__all__ = ["TorchRobot", "default_device"]


def _is_robot(obj) -> bool:
    """Whether ``obj`` is a :class:`~finite_screw.robot.Robot` (or a subclass's).
    The class is looked up among the loaded modules, not imported: robot.py's
    ``to_torch`` imports this module, and an import back would close a circle;
    a Robot can only exist once robot.py has been loaded."""
    robot_module = sys.modules.get("finite_screw.robot")
    return robot_module is not None and isinstance(obj, robot_module.Robot)


def default_device() -> torch.device:
    """CUDA when present, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def _tracing(q: torch.Tensor) -> bool:
    """True under ``torch.compile`` or a ``torch.func`` transform (vmap, grad,
    jacrev, ...), where a tensor's values cannot be read. (torch 2.x has no
    public test for a functorch-wrapped tensor; this private one is what
    ``torch.func`` itself uses.)"""
    return torch.compiler.is_compiling() or torch._C._functorch.is_functorch_wrapped_tensor(q)


class TorchRobot:
    """A :class:`~finite_screw.Robot` evaluated over torch tensors.

    ``dtype``: ``torch.float64`` (default) or ``torch.float32``; ``device``:
    default CUDA when available; ``fast``: allow the CPU fast path (module
    docstring). The constants are built in float64 from the model and cast
    once.
    """

    def __init__(self, robot, dtype=None, device=None, fast: bool = True):
        if not _is_robot(robot):
            raise InvalidInputError(f"robot: expected a finite_screw.Robot, got {type(robot).__name__}")
        dtype = torch.float64 if dtype is None else dtype
        if dtype not in (torch.float32, torch.float64):
            raise InvalidInputError(f"dtype: expected torch.float32 or torch.float64, got {dtype}")
        self.robot = robot
        self.model = model = robot.model
        self.dtype = dtype
        self.device = default_device() if device is None else torch.device(device)
        self.fast = bool(fast)
        self._tm = TorchConstants(model, dtype, self.device)
        self._frame_node = tuple(int(n) for n in model.frame_node)
        self._all_frames = tuple(range(len(model.frame_names)))
        self._all_nodes = self._frame_node
        # Multi-DoF joints whose quaternion the input check looks at: (name, first q entry).
        self._quaternions = tuple((j.name, j.q_index + (3 if j.type == "floating" else 0))
                                  for j in model.joints if j.type in ("floating", "ball"))
        self._fast_grad = self._fast_backward() if self.fast and self.device.type == "cpu" else None
        kw = dict(dtype=dtype, device=self.device)
        self._lower = torch.tensor(np.asarray(model.lower, float), **kw)
        self._upper = torch.tensor(np.asarray(model.upper, float), **kw)
        self._neutral = torch.tensor(np.asarray(model.neutral, float), **kw)
        self._tm.plan(self._all_nodes)  # built now, so that a first traced call finds it

    def _fast_backward(self):
        """The backward's constants, or None where the fast path does not apply
        (the module docstring says when)."""
        m = self.model
        one_dof = np.all(np.isin(m.kind, (FIXED,) + ONE_DOF))
        all_frames = np.array_equal(m.frame_node, np.arange(m.n_nodes))
        if m.nq == 0 or not one_dof or not all_frames or not numba_available():
            return None
        from .evaluators.torch.grad import FKGrad

        return FKGrad(m)

    # ------------------------------------------------------------------ names

    frame_names = property(lambda self: self.model.frame_names, doc="Every frame, root first.")
    joint_names = property(lambda self: self.model.joint_names, doc="Moving joints, in q order.")
    nq = property(lambda self: self.model.nq)
    nv = property(lambda self: self.model.nv)
    lower = property(lambda self: self._lower, doc="Lower limits of q, ``(nq,)``, this dtype and device.")
    upper = property(lambda self: self._upper, doc="Upper limits of q, ``(nq,)``, this dtype and device.")
    neutral = property(lambda self: self._neutral, doc="The home configuration, ``(nq,)``.")

    def frame_index(self, frame) -> int:
        """Index of a frame in ``frame_names``; FrameNotFoundError if unknown."""
        return self.model.frame_index(frame)

    def to(self, dtype=None, device=None) -> "TorchRobot":
        """A copy with another dtype and/or device (constants rebuilt from float64)."""
        return TorchRobot(self.robot, dtype=dtype or self.dtype, device=device or self.device, fast=self.fast)

    def __repr__(self) -> str:
        return (f"TorchRobot({self.robot.name!r}, nq={self.nq}, dtype={self.dtype}, device={self.device}, "
                f"fast={self.fast})")

    # ------------------------------------------------------------------ input

    def check_q(self, q, name: str = "q") -> torch.Tensor:
        """``q`` as a tensor of this dtype and device, ``(..., nq)``.

        InvalidInputError on a shape other than ``(..., nq)``, and (outside
        tracing) on a NaN / inf or a zero quaternion.
        """
        q = self._as_q(q, name)
        self._check_plain(q, name)
        return q

    def _as_q(self, q, name: str) -> torch.Tensor:
        """``check_q`` without the values: they are checked by ``_check_plain``
        on the plain path, and on the fast path by the compiled kernels, which
        scan ``q`` anyway (a refusal is then reported by ``_check_values``),
        where a torch-side scan too would be one more reduction per call."""
        q = as_tensor(q, name, self.nq)
        if q.dtype != self.dtype or q.device != self.device:
            if not (q.dtype.is_floating_point or q.dtype in (torch.int32, torch.int64, torch.bool)):
                raise InvalidInputError(f"{name}: expected a real tensor, got dtype {q.dtype}")
            q = q.to(dtype=self.dtype, device=self.device)
        return q

    def _check_plain(self, q: torch.Tensor, name: str) -> None:
        """The values check of ``check_q`` (none while tracing)."""
        if not _tracing(q) and q.numel():
            self._check_values(q, name)

    def _check_values(self, q: torch.Tensor, name: str) -> None:
        q = q.detach()
        so.check_finite(q, name)
        for joint, k in self._quaternions:
            quat = q[..., k:k + 4]
            if bool(((quat * quat).sum(-1) < 1e-24).any()):
                raise InvalidInputError(f"{name}: joint {joint!r}: the quaternion (qx qy qz qw) is zero")

    def _nodes(self, frames) -> tuple:
        """Frame names or indices -> (frame indices, node indices)."""
        if frames is None or (type(frames) is tuple and frames == self._all_frames):
            return self._all_frames, self._all_nodes
        if isinstance(frames, (str, int, np.integer)):
            raise InvalidInputError(f"frames: expected a sequence of frame names or indices, got {frames!r}")
        idx = tuple(self.model.frame_index(f) for f in frames)
        return idx, tuple(self._frame_node[i] for i in idx)

    # ------------------------------------------------------------------ evaluation

    def forward_kinematics(self, q, frames=None) -> torch.Tensor:
        """Poses ``T_world_frame``, ``(..., K, 4, 4)``: every frame in
        ``frame_names`` order, or the ``K`` frames of ``frames`` (names or
        indices): ``T(S_chain) @ M`` (docs/chains.md)."""
        idx, nodes = self._nodes(frames)
        return self._poses(self._as_q(q, "q"), idx, nodes)

    def _poses(self, q: torch.Tensor, idx: tuple, nodes: tuple) -> torch.Tensor:
        """``forward_kinematics`` of a ``q`` from ``_as_q`` (values not yet checked)."""
        batch = q.shape[:-1]
        qf = _flat(q)
        if self._takes_fast_path(qf):
            T = self._fast_poses(q, qf, idx, split=False)
            return T.reshape(batch + T.shape[1:])
        self._check_plain(q, "q")
        T = self._tm.poses(qf.t(), nodes)  # (K, B, 4, 4), each frame contiguous
        # A view of the frame-major result (as the pytorch-kinematics drop-in
        # wants it): a copy would cost a third more.
        return T.transpose(0, 1).reshape(batch + (T.shape[0], 4, 4))

    def frame_poses(self, q, frames=None) -> tuple:
        """``forward_kinematics(q, frames)`` as one tensor ``(..., 4, 4)`` per
        frame (what the pytorch-kinematics drop-in returns). On the fast path
        each frame is its own output of the compiled FK, so the backward takes
        the frames' gradients as they come: one broadcast over the batch (that
        of a ``.sum()``) is read once, and a frame without one costs nothing.
        The tensors may be views of one storage: not modifiable in place."""
        idx, nodes = self._nodes(frames)
        q = self._as_q(q, "q")
        qf = _flat(q)
        if self._takes_fast_path(qf) and torch.is_grad_enabled() and qf.requires_grad:
            poses = self._fast_poses(q, qf, idx, split=True)
            return poses if q.ndim == 2 else tuple(T.reshape(q.shape[:-1] + (4, 4)) for T in poses)
        # One unbind: its backward stacks the gradients once, where K
        # selects would each scatter into a zero (..., K, 4, 4) gradient.
        return self._poses(q, idx, nodes).unbind(-3)

    def finite_screws(self, q) -> torch.Tensor:
        """Each frame's finite displacement from its home pose, homogeneous
        ``(w, a, c, b)``, ``(..., F, 8)``: ``T_world_frame = T(H_f) @ M_frame``;
        ``S = (a; b) / w`` is the paper's quasi-vector (Eq. 3) away from
        half-turns. Normalised: ``w^2 + |a|^2/4 = 1``, ``w c + a.b/4 = 0``."""
        q = self.check_q(q)
        H = self._tm.finite_screws(_flat(q).t(), self._all_nodes).permute(2, 0, 1)
        return H.reshape(q.shape[:-1] + H.shape[1:])

    def joint_screws(self, q) -> torch.Tensor:
        """Each velocity's instantaneous screw at q, ``(..., nv, 6)`` ``(w; v)``,
        world frame: the space Jacobian of the derivative law (Eq. 22-25,
        docs/jacobians.md). A mimic leader's screw includes its followers'
        (times the multiplier)."""
        q = self.check_q(q)
        cols = self._tm.joint_screws(_flat(q).t())  # (nv, B, 6)
        return cols.transpose(0, 1).reshape(q.shape[:-1] + (self.nv, 6))

    def jacobian(self, q, frame, reference: str = "world") -> torch.Tensor:
        """The frame Jacobian ``(..., 6, nv)``, rows ``(v; w)``, with Pinocchio's
        references (docs/jacobians.md): ``'world'``, ``'local'`` or
        ``'local_world_aligned'`` (the frame origin's velocity and the angular
        velocity, world axes; what pytorch-kinematics returns). Columns of
        joints not between the frame and the root are 0."""
        return self._jacobian(q, frame, reference, with_pose=False)[0]

    def jacobian_and_pose(self, q, frame, reference: str = "world"):
        """``(jacobian(q, frame, reference) (..., 6, nv), T_world_frame (..., 4, 4))``
        from one pass."""
        return self._jacobian(q, frame, reference, with_pose=True)

    def _jacobian(self, q, frame, reference: str, with_pose: bool):
        f = self.frame_index(frame)
        check_reference(reference)
        q = self._as_q(q, "q")
        batch = q.shape[:-1]
        qf = _flat(q)
        if self._takes_fast_path(qf) and not (torch.is_grad_enabled() and qf.requires_grad):
            q64 = _numpy64(qf)
            try:  # the kernels check q's values (_as_q)
                if with_pose:
                    J, T = self.robot.jacobian_and_pose(q64, f, reference, backend="numba")
                    T = torch.from_numpy(T).to(self.dtype).reshape(batch + (4, 4))
                else:
                    J, T = self.robot.jacobian(q64, f, reference, backend="numba"), None
            except InvalidInputError:
                self._check_values(q, "q")  # says which entry, in q's own shape
                raise
            return torch.from_numpy(J).to(self.dtype).reshape(batch + (6, self.nv)), T
        self._check_plain(q, "q")
        J, T = self._tm.jacobian_and_pose(qf.t(), self._frame_node[f], reference)
        return J.reshape(batch + (6, self.nv)), T.reshape(batch + (4, 4))

    # ------------------------------------------------------------------ the fast path

    def _takes_fast_path(self, qf: torch.Tensor) -> bool:
        return self._fast_grad is not None and qf.shape[0] > 0 and not _tracing(qf)

    def _fast_poses(self, q: torch.Tensor, qf: torch.Tensor, frames: tuple, split: bool):
        """The fast path's poses of ``frames`` from ``qf = _flat(q)``: ``(B, K,
        4, 4)``, or (``split``) ``K`` tensors ``(B, 4, 4)``; through
        ``_FastFK`` when ``qf`` needs a gradient. The kernels check the values
        (``_as_q``); a refusal is reported by ``_check_values``, which says
        which entry, in ``q``'s own shape."""
        try:
            if torch.is_grad_enabled() and qf.requires_grad:
                return _FastFK.apply(qf, self, frames, split)
            T = self._compiled_poses(qf, frames)
        except InvalidInputError:
            self._check_values(q, "q")
            raise
        return T.unbind(1) if split else T

    def _compiled_poses(self, qf: torch.Tensor, frames: tuple) -> torch.Tensor:
        """The compiled FK of ``frames`` from ``qf (B, nq)``, ``(B, K, 4, 4)``
        (a view of the frame-major result, as on the plain path), no graph."""
        return torch.from_numpy(_frame_major_fk(self, qf, frames)).to(self.dtype).transpose(0, 1)

    # ------------------------------------------------------------------ velocity, acceleration, Hessian
    # Robot's second-order family over tensors (finite_screw/evaluators/torch/second_order.py,
    # docs/second_order.md): torch ops only, differentiable to any order.

    def frame_velocity(self, q, v, frame, reference: str = "world") -> torch.Tensor:
        """``J(q) @ v``, ``(..., 6)``, ``(linear; angular)`` in ``reference``."""
        q, v = so.check(self, reference, q=q, v=v)
        return (self.jacobian(q, frame, reference) @ v[..., None])[..., 0]

    def jacobian_time_variation(self, q, v, frame, reference: str = "world") -> torch.Tensor:
        """``d/dt J(q(t))`` at velocity ``v``, ``(..., 6, nv)`` (Robot.jacobian_time_variation)."""
        tp = so.frame_columns(self.model, frame, self.dtype, self.device)
        q, v = so.check(self, reference, q=q, v=v)
        return so.jacobian_time_variation(self.model, q, v, frame, reference, tp)

    def frame_acceleration(self, q, v, a, frame, reference: str = "world",
                           classical: bool = False) -> torch.Tensor:
        """The frame's spatial (or ``classical``) acceleration, ``(..., 6)`` (Robot.frame_acceleration)."""
        tp = so.frame_columns(self.model, frame, self.dtype, self.device)
        q, v, a = so.check(self, reference, q=q, v=v, a=a)
        return so.frame_acceleration(self.model, q, v, a, frame, reference, bool(classical), tp)

    def kinematic_hessian(self, q, frame, reference: str = "world") -> torch.Tensor:
        """``H[..., i, j, k] = d J[..., i, j] / d q_k``, ``(..., 6, nv, nv)`` (Robot.kinematic_hessian)."""
        tp = so.frame_columns(self.model, frame, self.dtype, self.device)
        (q,) = so.check(self, reference, q=q)
        return so.kinematic_hessian(self.model, q, frame, reference, tp)


class _FastFK(torch.autograd.Function):
    """The compiled FK, ``q (B, nq) -> T (B, K, 4, 4)`` (``split``: a tuple of
    ``K`` tensors ``(B, 4, 4)``, one per frame), with the exact backward of
    ``evaluators/torch/grad.py``."""

    @staticmethod
    def forward(ctx, q, tr, frames, split):
        # The backward needs every node's pose (the joints' screws), not only the frames'.
        T_all = _frame_major_fk(tr, q, tr._all_frames)  # (N, B, 4, 4)
        ctx.T_all, ctx.frames, ctx.tr, ctx.split = T_all, frames, tr, split
        ctx.save_for_backward(q)
        ctx.set_materialize_grads(False)  # a frame nobody used gets None, not a zero (B, 4, 4)
        T = torch.from_numpy(T_all).to(tr.dtype)
        if split:  # each frame's (B, 4, 4) contiguous
            return T.unbind(0) if frames == tr._all_frames else tuple(T[f] for f in frames)
        return (T if frames == tr._all_frames else T[list(frames)]).transpose(0, 1)

    @staticmethod
    def backward(ctx, *grads):
        tr, grad = ctx.tr, ctx.tr._fast_grad
        # The outputs with a gradient: (m, G_m), G_m (B, 4, 4) or, unsplit, (B, K, 4, 4).
        used = [(m, G) for m, G in enumerate(grads) if G is not None]
        if ctx.split:
            nodes = tuple(tr._frame_node[ctx.frames[m]] for m, _ in used)
        else:
            nodes = tuple(tr._frame_node[f] for f in ctx.frames)
        none = (None, None, None, None)
        if not used:
            return none
        if torch.is_grad_enabled():
            # create_graph=True: the gradient must be differentiable in q, so the
            # poses come from the plain path (a function of q), not from numpy.
            (q,) = ctx.saved_tensors
            T_all = tr._tm.poses(q.t(), tr._all_nodes).transpose(0, 1)
            return (grad.vjp_torch(T_all, _stacked(used, ctx.split), nodes),) + none[1:]
        try:
            rows = gradient_rows([G for _, G in used]) if ctx.split else stacked_gradient_rows(used[0][1])
        except RuntimeError:
            # A batched G (vmap, autograd.functional.jacobian(vectorize=True)): numpy cannot take it.
            G = _stacked(used, ctx.split)
            T_all = torch.from_numpy(ctx.T_all).transpose(0, 1)
            return (grad.vjp_torch(T_all, G, nodes).to(tr.dtype),) + none[1:]
        g = grad.vjp_compiled(ctx.T_all, *rows, np.asarray(nodes, dtype=np.int64))
        return (torch.from_numpy(g).to(tr.dtype),) + none[1:]


def _frame_major_fk(tr: TorchRobot, q: torch.Tensor, frames: tuple) -> np.ndarray:
    """The compiled FK of ``frames`` from ``q (B, nq)``, frame-major ``(K, B,
    4, 4)`` float64: pytorch-kinematics' layout, each frame's poses
    contiguous (per-frame reductions, as in a loss, read them at full speed)."""
    q64 = _numpy64(q)
    T = np.empty((len(frames), q64.shape[0], 4, 4))
    tr.robot.evaluator("numba").forward_kinematics(q64, None if frames == tr._all_frames else frames,
                                                   T.transpose(1, 0, 2, 3))
    return T


def _stacked(used, split: bool) -> torch.Tensor:
    """The used outputs' gradients as one ``(B, n, 4, 4)`` tensor."""
    return torch.stack([G for _, G in used], 1) if split else used[0][1]


def _numpy64(q: torch.Tensor) -> np.ndarray:
    """``q (B, nq)`` as a float64 numpy array (no copy when it already is one)."""
    return q.detach().cpu().numpy().astype(np.float64, copy=False)


def _flat(q: torch.Tensor) -> torch.Tensor:
    """``(..., nq) -> (B, nq)`` (also for ``nq = 0``)."""
    return q if q.ndim == 2 else q.reshape(math.prod(q.shape[:-1]), q.shape[-1])
