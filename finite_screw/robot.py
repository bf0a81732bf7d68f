"""Robot models: a URDF tree of joint screws, with FK and Jacobians from finite screws.

Every link ``L`` has a home pose ``M_L`` (all q = 0). Each moving joint ``j``
has a unit screw ``xi_j = (s; r x s)`` (revolute) or ``(0; s)`` (prismatic)
at the home pose, in world axes, and at ``q_j`` the finite screw (Eq. 3)

    S_j = 2 tan(q_j/2) xi_j          (revolute)    S_j = q_j xi_j   (prismatic)

Along the path root -> ... -> L the chain's finite screw is (THEORY.md (d))

    S_chain(L) = S_n △ S_(n-1) △ ... △ S_1        (the most distal joint first)

and ``T_world_L = T(S_chain(L)) @ M_L``. The derivative law (Eq. 22-25)
re-based at the current pose gives the space Jacobian column of joint j as
``Ad_{S_chain(parent of j)} xi_j``: joint j's instantaneous screw at q.

Everything runs in the homogeneous form of ``FiniteScrew`` (exact at
half-turns). The numpy code here is the readable reference; the compiled
kernels in ``_kernels.py`` and the torch backend evaluate the same arrays.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ._vec import as_float_array, cross3, dot
from .errors import FrameNotFoundError, InvalidInputError, URDFError
from .screw import FiniteScrew, _product, _normalize

__all__ = ["Robot", "JointInfo", "REFERENCES"]

#: Jacobian reference frames, with Pinocchio's meaning (WORLD, LOCAL, LOCAL_WORLD_ALIGNED).
REFERENCES = ("world", "local", "local_world_aligned")

# Joint type codes shared by the numpy, numba and torch evaluators.
FIXED, REVOLUTE, PRISMATIC, FLOATING, PLANAR = 0, 1, 2, 3, 4
_TYPE_CODE = {"fixed": FIXED, "revolute": REVOLUTE, "continuous": REVOLUTE, "prismatic": PRISMATIC,
              "floating": FLOATING, "planar": PLANAR}
_NQ = {FIXED: 0, REVOLUTE: 1, PRISMATIC: 1, FLOATING: 7, PLANAR: 3}
_NV = {FIXED: 0, REVOLUTE: 1, PRISMATIC: 1, FLOATING: 6, PLANAR: 3}

# Local velocity basis of the multi-DoF joints, as twists (w; v) in the
# joint's motion frame, in Pinocchio's velocity order.
_FLOATING_BASIS = np.array([[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1],
                            [1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]], float)
_PLANAR_BASIS = np.array([[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0]], float)


@dataclasses.dataclass(frozen=True)
class JointInfo:
    """One configuration variable block of the model (a moving, non-mimic joint)."""

    name: str
    type: str  # 'revolute', 'continuous', 'prismatic', 'floating', 'planar'
    parent: str  # parent link
    child: str  # child link
    q_index: int  # first entry in q
    v_index: int  # first column of the Jacobian
    nq: int
    nv: int


@dataclasses.dataclass(frozen=True, eq=False)
class Robot:
    """A kinematic tree built from a URDF, evaluated with finite screws.

    ``q`` follows ``joint_names``: moving joints in depth-first order from
    the root, children in file order (pytorch-kinematics' order; Pinocchio
    orders siblings differently, so map by name). A revolute or continuous
    joint takes one angle, a prismatic joint one length, a floating joint
    (and the free-flyer of ``floating_base=True``, named ``root_joint`` and
    placed first) ``[x y z qx qy qz qw]`` with 6 velocities (linear then
    angular, in the joint's own frame, as Pinocchio), a planar joint
    ``[x y theta]`` in the plane normal to its axis with velocities
    ``(vx, vy, wz)``. With ``mimic=True``, mimic followers take no entry:
    ``q_follower = multiplier * q_leader + offset``.
    """

    name: str
    source: str
    root: str
    frame_names: tuple[str, ...]
    joints: tuple[JointInfo, ...]
    nq: int
    nv: int
    lower: np.ndarray  # (nq,)
    upper: np.ndarray  # (nq,)
    mimic: dict  # follower -> (leader, multiplier, offset), followed joints only
    # Per-link arrays, links in topological order (a parent before its children).
    link_parent: np.ndarray  # (F,) int, -1 for the root
    link_joint_name: tuple  # (F,) the URDF joint above each link (None for the root)
    link_type: np.ndarray  # (F,) int joint type code of that joint
    link_q: np.ndarray  # (F,) int index into q of its value (-1 if none)
    link_v: np.ndarray  # (F,) int first velocity column (-1 if none)
    link_mult: np.ndarray  # (F,) value = mult * q[link_q] + offset (mimic; else 1, 0)
    link_offset: np.ndarray  # (F,)
    link_xi: np.ndarray  # (F, 6) unit home-pose screw (w; v) of 1-DoF joints
    link_M: np.ndarray  # (F, 4, 4) home pose M_L
    link_K: np.ndarray  # (F, 4, 4) home pose of the motion frame of multi-DoF joints
    ancestors: np.ndarray  # (F, F) bool: ancestors[f, g] = g is f or an ancestor of f

    # ------------------------------------------------------------------ building

    @classmethod
    def from_urdf(cls, source: str | bytes | os.PathLike, *, mimic: bool = True,
                  floating_base: bool = False) -> "Robot":
        """Parse a URDF (a path, or URDF text as str or bytes) into a Robot.

        ``mimic=True`` follows mimic joints (the follower has no entry in q);
        ``mimic=False`` treats followers as independent joints.
        ``floating_base=True`` adds a free-flyer ``root_joint`` above the root,
        ``q[:7] = [x y z qx qy qz qw]``, ``nv = nq - 1`` for it.
        """
        from .urdf import parse_urdf

        model = parse_urdf(source)
        return cls._from_model(model, mimic=mimic, floating_base=floating_base)

    @classmethod
    def _from_model(cls, model, *, mimic: bool, floating_base: bool) -> "Robot":
        where = model.source
        # Depth-first, children in file order.
        order: list[str] = []
        stack = [model.root]
        while stack:
            link = stack.pop()
            order.append(link)
            stack.extend(reversed([j.child for j in model.child_joints(link)]))
        index = {link: i for i, link in enumerate(order)}
        F = len(order)

        by_name = {j.name: j for j in model.joints}
        leaders: dict[str, tuple[str, float, float]] = {}
        if mimic:
            for j in model.joints:
                if j.mimic is not None and j.type != "fixed":
                    leaders[j.name] = _resolve_mimic(j.name, by_name, where)

        joints: list[JointInfo] = []
        nq = nv = 0
        lower: list[float] = []
        upper: list[float] = []

        def add_joint(name, jtype, parent, child, lo, hi):
            nonlocal nq, nv
            code = _TYPE_CODE[jtype]
            info = JointInfo(name, jtype, parent, child, nq, nv, _NQ[code], _NV[code])
            joints.append(info)
            if code == FLOATING:
                lo, hi = [-np.inf] * 3 + [-1.0] * 4, [np.inf] * 3 + [1.0] * 4
            elif code == PLANAR:
                lo, hi = [-np.inf] * 3, [np.inf] * 3
            else:
                lo, hi = [lo], [hi]
            lower.extend(lo)
            upper.extend(hi)
            nq += info.nq
            nv += info.nv
            return info

        link_parent = np.full(F, -1)
        link_joint_name: list = [None] * F
        link_type = np.zeros(F, dtype=np.int64)
        link_q = np.full(F, -1)
        link_v = np.full(F, -1)
        link_mult = np.ones(F)
        link_offset = np.zeros(F)
        link_xi = np.zeros((F, 6))
        link_M = np.tile(np.eye(4), (F, 1, 1))
        link_K = np.tile(np.eye(4), (F, 1, 1))

        if floating_base:
            info = add_joint("root_joint", "floating", "world", model.root, None, None)
            link_type[0], link_q[0], link_v[0] = FLOATING, info.q_index, info.v_index
            link_joint_name[0] = "root_joint"

        own: dict[str, JointInfo] = {}
        for i, link in enumerate(order[1:], start=1):
            j = model.parent_joint(link)
            p = index[j.parent]
            link_parent[i] = p
            link_joint_name[i] = j.name
            M_joint = link_M[p] @ j.origin  # home pose of the joint frame
            link_M[i] = M_joint
            code = _TYPE_CODE[j.type]
            link_type[i] = code
            if code == REVOLUTE:
                s = M_joint[:3, :3] @ j.axis
                link_xi[i] = np.concatenate([s, np.cross(M_joint[:3, 3], s)])
            elif code == PRISMATIC:
                link_xi[i, 3:] = M_joint[:3, :3] @ j.axis
            elif code == PLANAR:
                link_K[i] = M_joint @ _frame_with_z(j.axis)
            elif code == FLOATING:
                link_K[i] = M_joint
            if code == FIXED or j.name in leaders:
                continue
            own[j.name] = info = add_joint(j.name, j.type, j.parent, j.child, j.lower, j.upper)
            link_q[i], link_v[i] = info.q_index, info.v_index

        # Mimic followers read their leader's value.
        for i, name in enumerate(link_joint_name):
            if name in leaders:
                leader, mult, offset = leaders[name]
                if leader not in own:
                    raise URDFError(f"{where}: joint {name!r}: mimic leader {leader!r} is not a moving joint")
                if own[leader].nq != 1 or _NQ[link_type[i]] != 1:
                    raise URDFError(f"{where}: joint {name!r}: mimic is only defined between 1-DoF joints")
                link_q[i], link_v[i] = own[leader].q_index, own[leader].v_index
                link_mult[i], link_offset[i] = mult, offset

        ancestors = np.zeros((F, F), dtype=bool)
        for i in range(F):
            g = i
            while g >= 0:
                ancestors[i, g] = True
                g = link_parent[g]

        arrays = [link_parent, link_type, link_q, link_v, link_mult, link_offset, link_xi, link_M,
                  link_K, ancestors, np.array(lower), np.array(upper)]
        for a in arrays:
            a.setflags(write=False)
        return cls(
            name=model.name, source=where, root=model.root, frame_names=tuple(order),
            joints=tuple(joints), nq=nq, nv=nv, lower=arrays[10], upper=arrays[11],
            mimic=dict(leaders), link_parent=link_parent, link_joint_name=tuple(link_joint_name),
            link_type=link_type, link_q=link_q, link_v=link_v, link_mult=link_mult,
            link_offset=link_offset, link_xi=link_xi, link_M=link_M, link_K=link_K,
            ancestors=ancestors,
        )

    # ------------------------------------------------------------------ names

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The moving (non-follower) joints, in the order of q."""
        return tuple(j.name for j in self.joints)

    @property
    def joint_types(self) -> tuple[str, ...]:
        return tuple(j.type for j in self.joints)

    @property
    def tree(self) -> dict[str, tuple[str | None, str | None]]:
        """``link -> (parent link, joint above it)``; the root maps to ``(None, None)``
        (or ``(None, 'root_joint')`` with a floating base)."""
        return {
            link: (self.frame_names[p] if p >= 0 else None, self.link_joint_name[i])
            for i, (link, p) in enumerate(zip(self.frame_names, self.link_parent))
        }

    def frame_index(self, frame: str | int) -> int:
        """Index of a link frame in ``frame_names``; FrameNotFoundError if unknown."""
        if isinstance(frame, (int, np.integer)) and not isinstance(frame, bool):
            if not -len(self.frame_names) <= frame < len(self.frame_names):
                raise FrameNotFoundError(str(frame), self.frame_names)
            return int(frame) % len(self.frame_names)
        try:
            return self._frame_lookup[frame]
        except (KeyError, TypeError):
            raise FrameNotFoundError(frame, self.frame_names) from None

    @property
    def _frame_lookup(self) -> dict[str, int]:
        lookup = self.__dict__.get("_frame_lookup_cache")
        if lookup is None:
            lookup = {name: i for i, name in enumerate(self.frame_names)}
            object.__setattr__(self, "_frame_lookup_cache", lookup)
        return lookup

    def to_torch(self, dtype=None, device=None):
        """The same model evaluated over torch tensors (differentiable; CUDA when
        available). Needs ``pip install 'finite-screw[torch]'``."""
        from .torch_backend import TorchRobot

        return TorchRobot(self, dtype=dtype, device=device)

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, frames={len(self.frame_names)}, "
                f"mimic={len(self.mimic)})")

    # ------------------------------------------------------------------ evaluation

    def check_q(self, q, name: str = "q") -> np.ndarray:
        """``q`` as float64 ``(..., nq)``; InvalidInputError on a wrong shape or NaN/inf."""
        return as_float_array(q, name, (self.nq,))

    def finite_screws(self, q) -> FiniteScrew:
        """Each frame's finite displacement from its home pose (the paper's S_f),
        ``(..., F)``: ``T_world_frame = T(S_f) @ M_frame``."""
        return FiniteScrew(self._chain_h(self.check_q(q)))

    def forward_kinematics(self, q, frames=None, *, backend: str = "auto", out=None) -> np.ndarray:
        """Poses ``T_world_frame`` of every frame, ``(..., F, 4, 4)``, frames in
        ``frame_names`` order: ``T(S_chain) @ M`` per frame (THEORY.md (d)).

        ``frames``: a sequence of frame names or indices keeps only those,
        ``(..., len(frames), 4, 4)``. ``backend``: ``"numba"`` (the compiled
        kernels of ``_kernels.py``, ``pip install 'finite-screw[fast]'``),
        ``"numpy"`` (the readable reference below) or ``"auto"``
        (``$FINITE_SCREW_BACKEND`` if set, else numba when it imports); they
        agree to 1e-13. A result larger than ``$FINITE_SCREW_MAX_BYTES``
        (default 4 GiB) raises InvalidInputError naming the bytes it needs:
        ask for fewer ``frames``, or stream the batch with
        ``finite_screw.iter_chunks(robot.forward_kinematics, q)``.

        ``out``: a writeable C-contiguous float64 array of the result's shape
        to write into (and return), as numpy's ``out=``; the memory limit
        does not apply to it. Reusing one array across calls saves the
        allocation and, for results of tens of MB and more, the operating
        system's zeroing of fresh pages (the larger part of FK's time there).
        """
        # The kernels' FK, cached on the robot by the first call of this
        # backend and read here directly: the lean path (~1 us) of one configuration.
        try:
            fk = self._fast.fk_auto if backend == "auto" else self._fast.fk_numba if backend == "numba" else None
        except AttributeError:  # not bound yet, or "auto" picked numpy
            fk = None
        if fk is not None:
            return fk(q, frames, out)
        fast = self._fast_kernels(backend)
        if fast is not None:
            return fast.forward_kinematics(q, frames, out)
        from . import _kernels

        q = self.check_q(q)
        idx = _kernels.frame_list(self, frames)
        if out is not None:
            _kernels.check_out(out, q.shape[:-1] + (len(idx), 4, 4), q)

        def poses(robot, q_chunk, idx):  # no closure: keeps the lean path above lean
            T = FiniteScrew(robot._chain_h(q_chunk)).as_matrix() @ robot.link_M
            return T if idx is None else T[..., idx, :, :]

        # One chunk of configurations at a time: bounds the temporaries.
        return _kernels.in_chunks(poses, q, (len(idx), 4, 4), "forward_kinematics", self,
                                  None if frames is None else idx, out=out)

    def joint_screws(self, q) -> np.ndarray:
        """Each velocity's instantaneous screw at q, ``(..., nv, 6)`` in ``(w; v)``
        order, world frame: the space Jacobian the derivative law gives.
        A mimic leader's screw includes its followers' (times the multiplier)."""
        q = self.check_q(q)
        return self._joint_screws(q, self._chain_h(q))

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
        fast = self._fast_kernels(backend)
        if fast is not None:
            return fast.jacobian(q, frame, reference, out)
        from . import _kernels

        f = self.frame_index(frame)
        _check_reference(reference)
        q = self.check_q(q)
        if out is not None:
            _kernels.check_out(out, q.shape[:-1] + (6, self.nv), q)

        def jacobian(robot, q_chunk, f, reference):
            h = robot._chain_h(q_chunk)
            J_s = robot._joint_screws(q_chunk, h, upto=f)  # (..., nv, 6), (w; v)
            T = FiniteScrew(h[..., f, :]).as_matrix() @ robot.link_M[f]
            return _express(J_s, T, reference)

        return _kernels.in_chunks(jacobian, q, (6, self.nv), "jacobian", self, f, reference, out=out)

    def _fast_kernels(self, backend: str):
        """The compiled kernels bound to this robot when ``backend`` picks
        numba, else None (the numpy path); cached on the robot."""
        if backend == "auto" or backend == "numba":
            try:
                return getattr(self._fast, backend)
            except AttributeError:  # not bound yet
                pass
        from . import _kernels

        return _kernels.bind(self, backend)

    def frame_velocity(self, q, qdot, frame: str | int, reference: str = "world") -> np.ndarray:
        """The frame's velocity ``J(q) @ qdot``, ``(..., 6)``, ``(v; w)`` in ``reference``."""
        qdot = as_float_array(qdot, "qdot", (self.nv,))
        J = self.jacobian(q, frame, reference)
        return np.einsum("...ij,...j->...i", J, qdot)

    # ------------------------------------------------------------------ internals

    def _joint_values(self, q: np.ndarray, i: int) -> np.ndarray:
        """The value(s) of link i's joint: mimic-mapped for 1-DoF joints."""
        k = self.link_q[i]
        code = self.link_type[i]
        if code in (REVOLUTE, PRISMATIC):
            return self.link_mult[i] * q[..., k] + self.link_offset[i]
        return q[..., k : k + _NQ[code]]

    def _joint_h(self, q: np.ndarray, i: int) -> np.ndarray:
        """Homogeneous finite screw of link i's joint at q, about its home-pose axis."""
        code = self.link_type[i]
        batch = q.shape[:-1]
        if code == FIXED or self.link_q[i] < 0:
            h = np.zeros(batch + (8,))
            h[..., 0] = 1.0
            return h
        x = self._joint_values(q, i)
        xi = self.link_xi[i]
        if code == REVOLUTE:
            # Eq. 3 with theta = q, t = 0, in homogeneous form (cos, 2 sin xi).
            half = x / 2
            sin2 = (2 * np.sin(half))[..., None]
            return _cat(np.cos(half)[..., None], sin2 * xi[:3], np.zeros(batch + (1,)), sin2 * xi[3:])
        if code == PRISMATIC:
            return _cat(np.ones(batch + (1,)), np.zeros(batch + (3,)), np.zeros(batch + (1,)),
                        x[..., None] * xi[3:])
        # Multi-DoF joints: K G(q) K^-1 with K the home pose of the motion frame.
        G = _floating_h(x) if code == FLOATING else _planar_h(x)
        K = FiniteScrew.from_matrix(self.link_K[i]).homogeneous
        return _normalize(_product(_product(FiniteScrew(K).inverse().homogeneous, G), K))

    def _chain_h(self, q: np.ndarray) -> np.ndarray:
        """``S_chain`` of every link, ``(..., F, 8)``: ``S_j △ S_chain(parent)``."""
        F = len(self.frame_names)
        h = np.empty(q.shape[:-1] + (F, 8))
        for i in range(F):
            hj = self._joint_h(q, i)
            p = self.link_parent[i]
            h[..., i, :] = hj if p < 0 else _normalize(_product(hj, h[..., p, :]))
        return h

    def _joint_screws(self, q: np.ndarray, h: np.ndarray, upto: int | None = None) -> np.ndarray:
        """Space Jacobian columns as twists ``(..., nv, 6)`` (w; v).

        1-DoF joint of link i: ``Ad_{S_chain(parent)} xi`` (derivative law).
        Multi-DoF joint: its local basis moved by the motion frame's pose.
        ``upto``: only the joints between that link and the root.
        """
        J = np.zeros(q.shape[:-1] + (self.nv, 6))
        links = range(len(self.frame_names)) if upto is None else np.flatnonzero(self.ancestors[upto])
        for i in links:
            code, v = self.link_type[i], self.link_v[i]
            if v < 0:
                continue
            p = self.link_parent[i]
            if code in (REVOLUTE, PRISMATIC):
                col = self.link_xi[i] if p < 0 else FiniteScrew(h[..., p, :]).adjoint(self.link_xi[i])
                J[..., v, :] += self.link_mult[i] * col
            else:
                basis = _FLOATING_BASIS if code == FLOATING else _PLANAR_BASIS
                K = FiniteScrew.from_matrix(self.link_K[i])
                frame = FiniteScrew(_normalize(_product(K.homogeneous, h[..., i, :])))
                J[..., v : v + len(basis), :] = FiniteScrew(frame.homogeneous[..., None, :]).adjoint(basis)
        return J


# ---------------------------------------------------------------------- helpers


def _check_reference(reference: str) -> None:
    if reference not in REFERENCES:
        raise InvalidInputError(f"reference: expected one of {REFERENCES}, got {reference!r}")


def _express(J_s: np.ndarray, T_world_frame: np.ndarray, reference: str) -> np.ndarray:
    """Space Jacobian (..., nv, 6) in (w; v) -> (..., 6, nv) in (v; w) in ``reference``."""
    w = np.swapaxes(J_s[..., :3], -1, -2)  # (..., 3, nv)
    v = np.swapaxes(J_s[..., 3:], -1, -2)
    if reference == "world":
        return np.concatenate([v, w], axis=-2)
    p = T_world_frame[..., :3, 3]
    # Velocity of the frame origin: v_o + w x p.
    v_point = v + np.swapaxes(cross3(np.swapaxes(w, -1, -2), p[..., None, :]), -1, -2)
    if reference == "local_world_aligned":
        return np.concatenate([v_point, w], axis=-2)
    Rt = np.swapaxes(T_world_frame[..., :3, :3], -1, -2)
    return np.concatenate([Rt @ v_point, Rt @ w], axis=-2)


def _cat(*parts) -> np.ndarray:
    return np.concatenate(parts, axis=-1)


def _floating_h(x: np.ndarray) -> np.ndarray:
    """Homogeneous screw of ``[x y z qx qy qz qw]`` (the quaternion is normalised)."""
    p, quat = x[..., :3], x[..., 3:7]
    norm = np.sqrt(np.sum(quat * quat, axis=-1, keepdims=True))
    if np.any(norm < 1e-12):
        raise InvalidInputError("q: a floating joint's quaternion (qx qy qz qw) is zero")
    quat = quat / norm
    qv, q0 = quat[..., :3], quat[..., 3:4]
    return _cat(q0, 2 * qv, -0.5 * dot(p, qv)[..., None], q0 * p + cross3(p, qv))


def _planar_h(x: np.ndarray) -> np.ndarray:
    """Homogeneous screw of a planar motion ``[x y theta]`` (rotation about z)."""
    th = x[..., 2]
    p = np.stack([x[..., 0], x[..., 1], np.zeros_like(th)], axis=-1)
    q0 = np.cos(th / 2)[..., None]
    qv = np.stack([np.zeros_like(th), np.zeros_like(th), np.sin(th / 2)], axis=-1)
    return _cat(q0, 2 * qv, -0.5 * dot(p, qv)[..., None], q0 * p + cross3(p, qv))


def _frame_with_z(axis: np.ndarray) -> np.ndarray:
    """The minimal rotation taking e_z to ``axis`` (identity when axis = e_z)."""
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    T = np.eye(4)
    c = n[2]
    if c < -1 + 1e-12:  # half-turn about x
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
        return T
    k = np.cross([0.0, 0.0, 1.0], n)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    T[:3, :3] = np.eye(3) + K + K @ K / (1 + c)
    return T


def _resolve_mimic(name: str, by_name: dict, where: str) -> tuple[str, float, float]:
    """Follow a mimic chain to its first non-mimic leader, composing the maps."""
    mult, offset, seen = 1.0, 0.0, [name]
    joint = by_name[name]
    while joint.mimic is not None:
        m = joint.mimic
        if m.joint not in by_name:
            raise URDFError(f"{where}: joint {joint.name!r}: mimic leader {m.joint!r} does not exist")
        # q_joint = m.multiplier * q_leader + m.offset, composed onto what we have.
        offset += mult * m.offset
        mult *= m.multiplier
        joint = by_name[m.joint]
        if joint.name in seen:
            raise URDFError(f"{where}: joint {name!r}: mimic joints form a cycle {' -> '.join(seen)}")
        seen.append(joint.name)
    if joint.type == "fixed":
        raise URDFError(f"{where}: joint {name!r}: mimic leader {joint.name!r} is a fixed joint")
    return joint.name, mult, offset
