"""``Robot``: the public face of a model, with FK and Jacobians from finite screws.

A :class:`Robot` holds one :class:`~finite_screw.model.Model` (the joint
screws and home poses, built once from a file) and evaluates it with the
evaluator that ``backend`` picks: ``"numba"`` (compiled,
``finite_screw/evaluators/numba/``), ``"numpy"`` (the readable reference,
``finite_screw/evaluators/numpy/``) or ``"auto"`` (see
``finite_screw.settings``), one per backend for the first and the second
order (``finite_screw.evaluators.Evaluator``). Torch is :meth:`Robot.to_torch`.

The math (docs/chains.md, docs/jacobians.md): every moving joint ``j`` has a
unit home-pose screw ``xi_j``; at ``q_j`` its finite screw is Eq. 3; along the
path root -> ... -> f the chain is ``S_n △ ... △ S_1`` (the most distal joint
first), ``T_world_f = T(S_chain) @ M_f``; the derivative law (Eq. 22-25)
makes the Jacobian columns.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from .vectors import as_float_array
from .errors import InvalidInputError, MJCFError, SDFError, URDFError
from .model import REFERENCES, JointInfo, KinematicTree, Model, build_model
from .screw import FiniteScrew
from .settings import resolve_backend

__all__ = ["Robot", "JointInfo", "REFERENCES"]


class Robot:
    """A kinematic tree evaluated with finite screws.

    ``q`` follows ``joint_names``: moving joints depth-first from the root,
    children in file order (pytorch-kinematics' order; Pinocchio orders
    siblings differently, so map by name). A revolute or continuous joint
    takes one angle, a prismatic joint one length, a floating joint (and the
    free-flyer of ``floating_base=True``, named ``root_joint`` and placed
    first) ``[x y z qx qy qz qw]`` with 6 velocities (linear then angular, in
    the joint's own frame, as Pinocchio), a planar joint ``[x y theta]`` with
    velocities ``(vx, vy, wz)``, a ball joint ``[qx qy qz qw]`` with the
    angular velocity in its own frame. With ``mimic=True``, mimic followers
    take no entry: ``q_follower = multiplier * q_leader + offset``.
    ``neutral`` is the home configuration (MJCF's ``qpos0``).

    A Robot holds its model (read-only: its evaluators are bound to it) and
    one cache of evaluators, keyed by backend (``"auto"`` shares the entry of
    the backend it resolved to); it is compared by identity, and pickles as
    its model.
    """

    __slots__ = ("_model", "_evaluators")

    def __init__(self, model: Model):
        if not isinstance(model, Model):
            raise InvalidInputError(f"model: expected a finite_screw.Model, got {type(model).__name__}")
        self._model = model
        self._evaluators = _EvaluatorCache(model)

    @property
    def model(self) -> Model:
        """The :class:`~finite_screw.model.Model` this robot evaluates."""
        return self._model

    # ------------------------------------------------------------------ building

    @classmethod
    def from_model(cls, model: Model) -> "Robot":
        return cls(model)

    @classmethod
    def from_tree(cls, tree: KinematicTree, *, mimic: bool = True, floating_base: bool = False,
                  error=URDFError) -> "Robot":
        """A Robot from a reader's :class:`~finite_screw.model.KinematicTree`;
        ``error``: the reader's error type, for the model's messages."""
        return cls(build_model(tree, mimic=mimic, floating_base=floating_base, error=error))

    @classmethod
    def from_urdf(cls, source: str | bytes | os.PathLike, *, mimic: bool = True,
                  floating_base: bool = False) -> "Robot":
        """Parse a URDF (a path, or URDF text as str or bytes) into a Robot.

        ``mimic=True`` follows mimic joints (the follower has no entry in q);
        ``mimic=False`` treats followers as independent joints.
        ``floating_base=True`` adds a free-flyer ``root_joint`` above the root,
        ``q[:7] = [x y z qx qy qz qw]``.
        """
        from .io.urdf import parse_urdf

        return cls.from_tree(parse_urdf(source), mimic=mimic, floating_base=floating_base)

    @classmethod
    def from_mjcf(cls, source: str | bytes | os.PathLike, *, floating_base: bool = False) -> "Robot":
        """Parse an MJCF (MuJoCo XML: a path, or the text) into a Robot (``finite_screw.io.mjcf``)."""
        from .io.equality import read_mjcf_actuated, read_mjcf_closures
        from .io.mjcf import parse_mjcf

        robot = cls.from_tree(parse_mjcf(source), floating_base=floating_base, error=MJCFError)
        # <equality> anchors are placed at the file's own configuration (qpos0),
        # which needs this robot's FK: the closures are read after the tree.
        closures, actuated = read_mjcf_closures(source, robot), read_mjcf_actuated(source, robot)
        if not closures and not actuated:
            return robot
        return cls(dataclasses.replace(robot.model, closures=closures, actuated=actuated))

    @classmethod
    def from_sdf(cls, source: str | bytes | os.PathLike, *, floating_base: bool = False,
                 model: str | None = None) -> "Robot":
        """Parse an SDF (a path, or the text) into a Robot (``finite_screw.io.sdf``)."""
        from .io.sdf import parse_sdf

        return cls.from_tree(parse_sdf(source, model=model), floating_base=floating_base, error=SDFError)

    @classmethod
    def from_file(cls, path: str | os.PathLike, **kwargs) -> "Robot":
        """A Robot from a ``.urdf``, ``.xml``/``.mjcf`` (MJCF) or ``.sdf`` file;
        other extensions are read by their root tag (``<robot>``, ``<mujoco>``, ``<sdf>``)."""
        from .io import reader_for

        return getattr(cls, f"from_{reader_for(path)}")(path, **kwargs)

    # ------------------------------------------------------------------ the model's facts

    name = property(lambda self: self.model.name)
    source = property(lambda self: self.model.source)
    root = property(lambda self: self.model.root)
    frame_names = property(lambda self: self.model.frame_names, doc="Every frame, root first.")
    frame_roles = property(lambda self: self.model.frame_roles)
    joints = property(lambda self: self.model.joints, doc="JointInfo per q block, in q order.")
    nq = property(lambda self: self.model.nq)
    nv = property(lambda self: self.model.nv)
    lower = property(lambda self: self.model.lower)
    upper = property(lambda self: self.model.upper)
    neutral = property(lambda self: self.model.neutral, doc="The home configuration (nq,).")
    mimic = property(lambda self: self.model.mimic)
    closures = property(lambda self: self.model.closures,
                        doc="The loop closures beyond the spanning tree (docs/mechanisms.md); () for a tree.")
    actuated = property(lambda self: self.model.actuated,
                        doc="The joints the file drives (MJCF <actuator>): what assembly holds by default.")
    joint_names = property(lambda self: self.model.joint_names, doc="Moving joints, in q order.")

    @property
    def joint_types(self) -> tuple[str, ...]:
        return tuple(j.type for j in self.joints)

    @property
    def tree(self) -> dict[str, tuple[str | None, str | None]]:
        """``frame -> (parent frame, joint above it)``; the root maps to ``(None, None)``
        (or ``(None, 'root_joint')`` with a floating base). A frame's parent is
        the nearest frame above it; hidden nodes are skipped."""
        m = self.model
        frame_of = {int(n): i for i, n in enumerate(m.frame_node)}
        out = {}
        for name, n in zip(m.frame_names, m.frame_node):
            p, joint = m.parent[n], m.joint_name[n]
            while p >= 0 and p not in frame_of:
                p = m.parent[p]
            out[name] = (m.frame_names[frame_of[p]] if p >= 0 else None, joint)
        return out

    def frame_index(self, frame: str | int) -> int:
        """Index of a frame in ``frame_names``; FrameNotFoundError if unknown."""
        return self.model.frame_index(frame)

    def to_torch(self, dtype=None, device=None):
        """The same model evaluated over torch tensors (differentiable; CUDA when
        available). Needs ``pip install 'finite-screw[torch]'``."""
        from .torch_backend import TorchRobot

        return TorchRobot(self, dtype=dtype, device=device)

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, frames={len(self.frame_names)}, "
                f"mimic={len(self.mimic)})")

    # ------------------------------------------------------------------ evaluation

    def evaluator(self, backend: str = "auto"):
        """The evaluator ``backend`` picks, bound to this robot's model (cached;
        ``finite_screw.evaluators.Evaluator``): first and second order."""
        return self._evaluators[backend]

    def __getstate__(self):  # the evaluator cache is rebuilt after unpickling
        return {"model": self.model}

    def __setstate__(self, state):
        self._model = state["model"]
        self._evaluators = _EvaluatorCache(self._model)

    def check_q(self, q, name: str = "q") -> np.ndarray:
        """``q`` as float64 ``(..., nq)``; InvalidInputError on a wrong shape or NaN/inf."""
        return as_float_array(q, name, (self.nq,))

    def forward_kinematics(self, q, frames=None, *, backend: str = "auto", out=None) -> np.ndarray:
        """Poses ``T_world_frame`` of every frame, ``(..., F, 4, 4)``, frames in
        ``frame_names`` order: ``T(S_chain) @ M`` per frame (docs/chains.md).

        ``frames``: a sequence of frame names or indices keeps only those,
        ``(..., len(frames), 4, 4)``. ``backend``: ``"numba"``, ``"numpy"`` or
        ``"auto"`` (``finite_screw.set_backend``, ``$FINITE_SCREW_BACKEND``,
        else numba when installed); they agree to 1e-13. A result larger than
        the memory limit (``finite_screw.set_max_output_bytes``, default 4 GiB)
        raises InvalidInputError naming the bytes it needs: ask for fewer
        ``frames``, or stream with ``finite_screw.iter_chunks``.

        ``out``: a writeable C-contiguous float64 array of the result's shape
        to write into (and return), as numpy's ``out=``; the memory limit
        does not apply to it. Reusing one array saves the allocation and, for
        results of tens of MB, the operating system's zeroing of fresh pages.
        It may also be frame-major, a view with the frames axis first in
        memory (``np.empty((F, B, 4, 4)).transpose(1, 0, 2, 3)``): each frame's
        ``(B, 4, 4)`` poses contiguous, pytorch-kinematics' layout.
        """
        return self._evaluators[backend].forward_kinematics(q, frames, out)

    def jacobian(self, q, frame: str | int, reference: str = "world", *, backend: str = "auto",
                 out=None) -> np.ndarray:
        """The frame Jacobian, ``(..., 6, nv)``, rows ``(v; w)`` as in Pinocchio.

        ``reference``: ``'world'`` (spatial twist, Pinocchio WORLD),
        ``'local'`` (body twist in the frame's axes, LOCAL) or
        ``'local_world_aligned'`` (the frame origin's velocity and the angular
        velocity in world axes, LOCAL_WORLD_ALIGNED; what pytorch-kinematics
        returns). Columns of joints not between the frame and the root are 0.
        ``backend``, the memory limit and ``out``: as in ``forward_kinematics``.
        """
        return self._evaluators[backend].jacobian(q, frame, reference, out)

    def jacobian_and_pose(self, q, frame: str | int, reference: str = "world", *,
                          backend: str = "auto") -> tuple[np.ndarray, np.ndarray]:
        """``(jacobian(q, frame, reference), forward_kinematics(q, [frame])[..., 0, :, :])``
        from one pass."""
        return self._evaluators[backend].jacobian_and_pose(q, frame, reference)

    def finite_screws(self, q) -> FiniteScrew:
        """Each frame's finite displacement from its home pose (the paper's S_f),
        ``(..., F)``: ``T_world_frame = T(S_f) @ M_frame``."""
        from .evaluators.numpy import chain

        return FiniteScrew(chain(self.model, self.check_q(q))[..., self.model.frame_node, :])

    def joint_screws(self, q) -> np.ndarray:
        """Each velocity's instantaneous screw at q, ``(..., nv, 6)`` in ``(w; v)``
        order, world frame: the space Jacobian the derivative law gives.
        A mimic leader's screw includes its followers' (times the multiplier)."""
        from .evaluators.numpy import chain, joint_screws

        q = self.check_q(q)
        return joint_screws(self.model, q, chain(self.model, q))

    # ------------------------------------------------------------------ velocity, acceleration, Hessian
    # One family (docs/second_order.md): the frame's velocity J v, the rate
    # of its Jacobian, its acceleration and the Hessian, all from the joint
    # screws and their screw cross products (Eq. 14), in Pinocchio's three
    # references. v and a are velocities in the order of the Jacobian's
    # columns; a floating joint's are (linear, angular) in its own frame,
    # as Pinocchio's. q, v, a may have any batch shapes that broadcast.

    def frame_velocity(self, q, v, frame: str | int, reference: str = "world", *,
                       backend: str = "auto") -> np.ndarray:
        """The frame's velocity ``J(q) @ v``, ``(..., 6)``, ``(linear; angular)`` in
        ``reference`` (Pinocchio's getFrameVelocity)."""
        v = as_float_array(v, "v", (self.nv,))
        J = self.jacobian(q, frame, reference, backend=backend)
        return np.einsum("...ij,...j->...i", J, v)

    def jacobian_time_variation(self, q, v, frame: str | int, reference: str = "world", *,
                                backend: str = "auto") -> np.ndarray:
        """``J-dot = d/dt J(q(t))`` at velocity ``v``, ``(..., 6, nv)``, rows ``(v; w)``:
        Pinocchio's computeJointJacobiansTimeVariation + getFrameJacobianTimeVariation
        in each reference. Column j is ``sum_k (c_k x c_j) v_k`` over the joints k at
        or above j (docs/second_order.md)."""
        return self._evaluators[backend].jacobian_time_variation(q, v, frame, reference)

    def frame_acceleration(self, q, v, a, frame: str | int, reference: str = "world",
                           classical: bool = False, *, backend: str = "auto") -> np.ndarray:
        """The frame's acceleration at ``(q, v, a = v-dot)``, ``(..., 6)``, ``(linear; angular)``.

        ``classical=False``: the spatial acceleration, Pinocchio's
        getFrameAcceleration (world: ``J a + J-dot v``; local: the body
        acceleration; local_world_aligned: that one in world axes).
        ``classical=True``: getFrameClassicalAcceleration, the linear part plus
        ``w x v`` (the frame origin's acceleration in local and
        local_world_aligned; in world, that of the body point at the world origin).
        """
        return self._evaluators[backend].frame_acceleration(q, v, a, frame, reference, classical)

    def kinematic_hessian(self, q, frame: str | int, reference: str = "world", *,
                          backend: str = "auto") -> np.ndarray:
        """``H[..., i, j, k] = d J[..., i, j] / d q_k``, ``(..., 6, nv, nv)``, so that
        ``J-dot = H @ v``. ``q_k`` moves along velocity ``k`` (a multi-DoF joint: the
        exponential in its own frame, as Pinocchio). Pinocchio's
        getFrameKinematicHessian has the same indices; its numpy view must be read
        as ``H_pin.ravel(order="C").reshape(H_pin.shape, order="F")``
        (docs/second_order.md, "Index convention")."""
        return self._evaluators[backend].kinematic_hessian(q, frame, reference)


    # ------------------------------------------------------------------ closed loops
    # A mechanism is this spanning tree plus ``closures`` (docs/mechanisms.md);
    # each method hands over to ``finite_screw.closures``. ``hold``: the joints
    # kept at their values in ``q`` (a name or names; None: ``actuated``).

    def closure_residual(self, q) -> np.ndarray:
        """The loop equations ``c(q)``, ``(..., m)``; 0 where every loop is closed."""
        from .closures import closure_residual

        return closure_residual(self, self.closures, q)

    def closure_jacobian(self, q) -> np.ndarray:
        """``dc/dv``, ``(..., m, nv)``, columns in the order of the velocities."""
        from .closures import closure_jacobian

        return closure_jacobian(self, self.closures, q)

    def assemble(self, q, hold=None, **options):
        """The nearest configuration that closes every loop with the ``hold`` joints
        at their values in ``q``: ``.q .converged .residual .iterations .rank``
        (``finite_screw.closures.assemble``; options: ``tol``, ``max_iterations``,
        ``max_step``, ``damping``). Never raises for an infeasible or singular
        input: those come back ``converged=False`` with their residual."""
        from .closures import assemble

        return assemble(self, self.closures, q, hold, **options)

    def closed_loop_jacobian(self, q, frame: str | int, reference: str = "world", hold=None):
        """The frame's twist per unit velocity of the held joints at an assembled
        ``q``: ``.jacobian (..., 6, n_hold)`` and ``.singular`` (implicit function theorem)."""
        from .closures import closed_loop_jacobian

        return closed_loop_jacobian(self, self.closures, q, frame, reference, hold)

    def closed_loop_acceleration(self, q, v_held, a_held, frame: str | int, reference: str = "world",
                                 hold=None, classical: bool = False):
        """The frame's velocity and acceleration driven by the held joints' ``v_held``
        and ``a_held`` at an assembled ``q`` (``finite_screw.closures.closed_loop_acceleration``)."""
        from .closures import closed_loop_acceleration

        return closed_loop_acceleration(self, self.closures, q, v_held, a_held, frame, reference, hold,
                                        classical)

    def mobility(self, q, frames=None):
        """``.instantaneous`` (nv minus the closure Jacobian's rank), ``.gruebler``,
        ``.idle`` (directions that move none of ``frames``) and ``.singular``."""
        from .closures import mobility

        return mobility(self, self.closures, q, frames)

    def finite_motion(self, q0, frame: str | int, hold=None, samples: int = 24, **options):
        """The frame's finite screws (Eq. 3) over the assembled motions from ``q0``:
        ``.screws (K, 6)``, ``.rank``, the rotation and translation ranks, and the
        instantaneous twists at ``q0`` beside them (``finite_screw.closures.finite_motion``)."""
        from .closures import finite_motion

        return finite_motion(self, self.closures, q0, frame, hold, samples, **options)


class _EvaluatorCache(dict):
    """``backend -> evaluator`` for one model: a missing key builds the
    evaluator its backend resolves to (``settings.resolve_backend``), once per
    resolved backend. A hit is a plain dict lookup, which is why the Robot's
    methods index it directly."""

    __slots__ = ("model",)

    def __init__(self, model: Model):
        super().__init__()
        self.model = model

    def __missing__(self, backend):
        choice = resolve_backend(backend)  # InvalidInputError for an unknown one
        ev = self.get(choice)
        if ev is None:
            if choice == "numba":
                from .evaluators.numba import NumbaEvaluator

                ev = NumbaEvaluator(self.model)
            else:
                from .evaluators.numpy import NumpyEvaluator

                ev = NumpyEvaluator(self.model)
            self[choice] = ev
        self[backend] = ev
        return ev
