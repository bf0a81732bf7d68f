"""The compiled evaluator: FK, frame Jacobians and the second order, compiled with numba.

It evaluates exactly the math of the numpy reference
(``finite_screw/evaluators/numpy/``) over a :class:`~finite_screw.model.Model`
(docs/model.md), node by node in topological order:

- FK: ``h_chain[n] = h_joint(n) △ h_chain[parent]`` (the homogeneous
  triangle product of Eq. 13, docs/conventions.md; the chain ``S_n △ ... △
  S_1`` of docs/chains.md), ``T_world_n = T(h_chain[n]) @ M_n``;
- Jacobian: the derivative law (Eq. 22-25, docs/jacobians.md) re-based at the
  current pose: the column of a 1-DoF joint at node n is ``mult_n
  Ad_{h_chain[parent]} xi_n``; a multi-DoF joint's columns (floating, planar,
  ball) are its local basis (``model.BASIS``) moved by its motion frame
  ``T(K △ h_chain[n])``; then expressed in ``world``, ``local`` or
  ``local_world_aligned``;
- the second order (``second_order``): the screw cross products of those
  columns (Eq. 14, docs/second_order.md).

Frames are the model's visible nodes (``model.frame_node``); hidden nodes are
computed (they carry the chain) but never written out.

The package, by concern: ``layout`` (the packed model arrays, plans, compile
options), ``sincos`` (the polynomial sin/cos), ``intrinsics`` (LLVM's
streaming store), ``algebra`` and ``joints`` (shared by both orders),
``kernels`` (one configuration in registers, lane blocks), ``callbacks``
(the kernels as C callbacks for ``_fastcall.c``), ``threads`` (a large FK
batch on several threads), ``second_order``, and this module's class.

The results differ from the numpy path only in rounding (1e-15 typical; the
tests hold them to 1e-13 on every example-robot-data robot), through
shortcuts that change no value beyond it:

- a fixed joint's factor is the identity, whose product is the parent itself,
  exactly: its node shares the parent's screw (nothing computed);
- a 1-DoF joint's screw ``(cos, 2 sin xi_w, 0, 2 sin xi_v)`` is linear in
  ``(cos, 2 sin)``, so its product with the parent is ``cos h + 2 sin (xi △'
  h)`` (``algebra._joint_product``: the zero terms of ``_product`` dropped);
- the chain is not renormalised after each product: the norm ``w^2 + |a|^2/4``
  is multiplicative (a quaternion's), so a product of unit screws is unit to
  rounding, ``n2 = 1 + d`` with ``|d|`` a few ulps per product; ``_pose``
  divides by ``n2`` as ``2 - n2`` (exact to ``O(d^2) ~ 1e-30``). Normalising
  every product would sit on the chain's critical path;
- multiply-adds may be fused (``fastmath={"contract"}``: one rounding instead
  of two; no other IEEE rule is relaxed, so NaN and inf tests hold).

Complications, each kept only while ``finite-screw bench`` (the core suite's
"complications" rows, each against the plain variant built from this same
source) measures it paying off, with the keyword that turns it off:

- **lane blocks** (``blocks=False``): configurations go through the tree
  ``LANES`` at a time, each quantity stored lane-last, so that LLVM turns
  every per-node loop over the lanes into SIMD code; from
  ``BLOCK_MIN_BATCH`` configurations up;
- **a polynomial sin/cos** (``sincos="libm"``; ``sincos``);
- **streaming stores** for large FK results (``stream=False``; threshold:
  ``finite_screw.settings.stream_min_bytes``);
- **a C call path for small calls** (``fastcall=False``): the kernels as C
  callbacks (``callbacks``) called by ``_fastcall.c`` (the package's one C
  extension, built by setup.py where a compiler is found; no kinematics in
  it): its ``Kernel`` does the checks, the allocation and the call of one
  configuration ``(nq,)`` or a small batch in C. For one configuration,
  numba's dispatch and the Python around it cost more than the kinematics.
  Without it (no compiler, or ``fastcall=False``) the same lean call runs in
  Python around numba's dispatcher;
- **several threads for a large FK batch** (``threads=False``; ``threads``,
  and ``finite_screw.settings.threads``).

Calls. One configuration ``(nq,)`` and small ``(B, nq)`` batches of a
C-contiguous float64 array, without ``out=`` or ``frames=``, take the lean
call (a few checks, one allocation, one kernel call: ``_lean``); everything
else takes the general one, which converts and checks.

Threads. Nothing is shared and mutable: every call allocates its own scratch,
the packed model arrays are never written, and an evaluator's caches only
grow (each entry a pure function of its key). The batch kernels release the
GIL (``nogil``), so threads calling one robot, or several, run them side by
side (the one-configuration kernels keep it: they are too short for it to
pay). The helper threads of ``threads._fk_split`` serve one call at a time;
a call that finds them busy runs all its chunks itself.

Output layout. FK writes ``(B, K, 4, 4)``, or with ``mode & _FRAME_MAJOR``
(a caller's frame-major ``out=``: the torch path, pytorch-kinematics'
layout) ``(K, B, 4, 4)``: the same write loop with other strides, in the
order of the output's memory. Frame-major, a lane block's poses of one
frame are one contiguous run, written frame by frame.

numba is optional (``pip install 'finite-screw[fast]'``); this package is
imported only when the numba backend is picked.
"""

from __future__ import annotations

import math

import numpy as np

from ...vectors import as_float_array
from ...errors import InvalidInputError
from ...model import Model, check_reference
from ...settings import (SMALL_RESULT_BYTES, check_out, check_output_bytes, frames_first,
                         stream_min_bytes)
from ..frame_columns import FrameColumns, check_inputs, check_quaternions
from .callbacks import _fk_c, _jacobian_c
from .kernels import _call, _fk_one, _fk_serial, _jacobian_one, _jacobian_pose_serial, _jacobian_serial
from .layout import _BLOCKS, _FLOAT64, _FRAME_MAJOR, _REF_CODE, _STREAM, BLOCK_MIN_BATCH, make_plan, pack, \
    pack_parameters
from .second_order import PackedFrameColumns, frame_acceleration, jacobian_time_variation, kinematic_hessian
from .threads import SPLIT_MIN_BYTES, _fk_split

try:  # the C call path of the lean calls (setup.py builds it where a C compiler is found)
    from ._fastcall import Kernel as _Kernel
except ImportError:  # pragma: no cover - built without a compiler: numba's dispatcher instead
    _Kernel = None

__all__ = ["NumbaEvaluator"]


class NumbaEvaluator:
    """The compiled kernels bound to one :class:`~finite_screw.model.Model`,
    with the interface of every evaluator (``finite_screw.evaluators.Evaluator``):
    ``forward_kinematics(q, frames, out)``, ``jacobian(q, frame, reference,
    out)``, ``jacobian_and_pose(q, frame, reference)``,
    ``jacobian_time_variation``, ``frame_acceleration``, ``kinematic_hessian``.

    Every call runs on the calling thread (but a large FK batch: module
    docstring); threads may share one evaluator. The keyword arguments turn
    one complication off each, for the core benchmark's A/B rows (module
    docstring): ``blocks=False`` (one configuration at a time),
    ``sincos="libm"``, ``stream=False`` (ordinary stores), ``threads=False`` (FK of a
    large batch on the calling thread alone), ``fastcall=False`` (the lean
    calls through numba's dispatcher, as without the C extension). Users
    keep the defaults.
    """

    name = "numba"

    def __init__(self, model: Model, *, blocks: bool = True, sincos: str = "poly", stream=True,
                 threads: bool = True, fastcall: bool = True):
        if sincos not in ("poly", "libm"):
            raise InvalidInputError(f"sincos: expected 'poly' or 'libm', got {sincos!r}")
        if stream not in (True, False):
            raise InvalidInputError(f"stream: expected True or False, got {stream!r}")
        if threads not in (True, False):
            raise InvalidInputError(f"threads: expected True or False, got {threads!r}")
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        self.blocks, self.stream, self.poly = bool(blocks), stream, sincos == "poly"
        self.threads = bool(threads)
        #: Whether the lean calls take the C call path (``_fastcall.c``).
        self.fastcall = bool(fastcall) and _Kernel is not None
        self.P = pack_parameters(model)
        F = len(model.frame_names)
        self._all = self._pack(make_plan(model, model.frame_node, slots=True), K=F)
        self._shape_all = (F, 4, 4)
        self._frame_plans: dict = {}  # frames -> (packed, K, index); only grows
        self._jacobian_plans: dict = {}  # (frame, reference) -> (packed, lean call, lean call into out); only grows
        self._columns: dict = {}  # frame -> PackedFrameColumns; only grows
        # The largest batch the lean calls take: small enough for no memory check.
        self._lean_fk = SMALL_RESULT_BYTES // (F * 128 or 1)
        self._lean_jacobian = SMALL_RESULT_BYTES // (6 * 8 * self.nv or 1)
        self._into_all = self._lean_into("fk", self._all, self._shape_all, self._lean_fk)  # every frame's, into out=
        self._lean_all = self._lean("fk", self._all, self._shape_all, self._lean_fk, self._into_all)  # and without

    def _mode(self, B: int) -> int:
        return _BLOCKS if self.blocks and B >= BLOCK_MIN_BATCH else 0

    def _pack(self, plan, K: int = 0, reference: int = 0) -> np.ndarray:
        return pack(self.P, plan, nq=self.nq, nv=self.nv, K=K, reference=reference, poly=self.poly,
                    blocks=self.blocks)

    # ------------------------------------------------------------------ the public calls

    def forward_kinematics(self, q, frames=None, out=None) -> np.ndarray:
        """Poses ``(..., K, 4, 4)`` of ``frames`` (default: every frame); ``out``
        as ``Robot.forward_kinematics``'s. A small call takes the lean call."""
        if frames is None:
            result = self._lean_all(q) if out is None else self._into_all(q, out)
            if result is not None:
                return result
        return self._forward_kinematics(q, frames, out)

    def jacobian(self, q, frame, reference: str = "world", out=None) -> np.ndarray:
        """The Jacobian ``(..., 6, nv)`` of ``frame`` in ``reference``. A small call takes the lean call."""
        try:
            m, lean, into = self._jacobian_plans[(frame, reference)]
        except (KeyError, TypeError):  # the first call of this (frame, reference), or an unhashable frame
            m, lean, into = self._jacobian_plan(frame, reference)
        result = lean(q) if out is None else into(q, out)
        if result is not None:
            return result
        return self._jacobian(q, m, out)

    def jacobian_and_pose(self, q, frame, reference: str = "world"):
        """``(jacobian, pose of frame (..., 4, 4))`` from one kernel pass (the
        Jacobian kernel computes the pose for its reference anyway)."""
        m = self._jacobian_plan(frame, reference)[0]
        q = self._as_q(q)
        batch = q.shape[:-1]
        check_output_bytes("jacobian", batch, (6, self.nv))  # each result, as the two calls it replaces
        check_output_bytes("forward_kinematics", batch, (1, 4, 4))
        Q = q.reshape(math.prod(batch), self.nq)
        B = Q.shape[0]
        J, T = np.empty((B, 6, self.nv)), np.empty((B, 4, 4))
        if _call(_jacobian_pose_serial, Q, m, J, T, self._mode(B)):
            self._raise(q)
        return J.reshape(batch + (6, self.nv)), T.reshape(batch + (4, 4))

    def jacobian_time_variation(self, q, v, frame, reference: str = "world") -> np.ndarray:
        """``J-dot (..., 6, nv)`` at velocity ``v`` (``second_order``)."""
        return jacobian_time_variation(self, q, v, frame, reference)

    def frame_acceleration(self, q, v, a, frame, reference: str = "world", classical: bool = False) -> np.ndarray:
        """The frame's acceleration ``(..., 6)`` at ``(q, v, a)`` (``second_order``)."""
        return frame_acceleration(self, q, v, a, frame, reference, classical)

    def kinematic_hessian(self, q, frame, reference: str = "world") -> np.ndarray:
        """``H (..., 6, nv, nv)``, ``H[..., i, j, k] = d J[..., i, j] / d q_k`` (``second_order``)."""
        return kinematic_hessian(self, q, frame, reference)

    # ------------------------------------------------------------------ lean calls

    def _lean(self, quantity: str, m: np.ndarray, shape_out: tuple, max_batch: int, into):
        """``lean(q)``: the result for one configuration ``(nq,)`` or a small
        ``(B, nq)`` batch (``B <= max_batch``) of a float64 array, or None for
        anything else, or bad input: the general path then converts, checks
        and raises. The C call path (``_fastcall.Kernel``: its checks, the
        allocation and the call in C) where built, else ``into``, the same
        plan's :meth:`_lean_into` call, which allocates when given no ``out``."""
        if self.fastcall:
            kernel = _fk_c if quantity == "fk" else _jacobian_c
            return _Kernel(kernel.address, m, self.nq, shape_out, max(max_batch, 1), BLOCK_MIN_BATCH)
        return into

    def _lean_into(self, quantity: str, m: np.ndarray, shape_out: tuple, max_batch: int):
        """``call(q, out=None)``: the lean call around numba's dispatcher, into a
        new array or into a caller's ``out`` (a writeable C-contiguous float64
        array of exactly the result's shape, not overlapping ``q``); None for
        anything else: the general path then checks ``out`` and raises
        (``settings.check_out``). The C path allocates its result itself, so
        a small call with ``out=`` comes here; without it, it took the general
        path, several times slower than without ``out=`` (the peers bench's
        ``out=`` row)."""
        one, serial = (_fk_one, _fk_serial) if quantity == "fk" else (_jacobian_one, _jacobian_serial)
        nq, shape_q = self.nq, (self.nq,)
        ndarray, float64_, empty, may_share = np.ndarray, _FLOAT64, np.empty, np.may_share_memory
        blocks = _BLOCKS if self.blocks else 0  # the batch kernel's mode from BLOCK_MIN_BATCH up (_mode)

        def call(q, out=None):  # every name a closure variable: faster than attributes
            if type(q) is not ndarray or q.dtype is not float64_:
                return None
            shape = q.shape
            if shape == shape_q:
                shape_result = shape_out
            elif len(shape) == 2 and shape[1] == nq and 0 < shape[0] <= max_batch:
                shape_result = shape[:1] + shape_out
            else:
                return None
            if out is None:
                out = empty(shape_result)
            elif (type(out) is not ndarray or out.dtype is not float64_ or out.shape != shape_result
                  or not (out.flags.c_contiguous and out.flags.writeable) or may_share(out, q)):
                return None
            try:  # a read-only or non-contiguous q raises TypeError (one signature each: see kernels._call)
                if shape == shape_q:
                    status = one(q, m, out)
                else:
                    status = serial(q, m, out, blocks if shape[0] >= BLOCK_MIN_BATCH else 0)
            except TypeError:
                return None
            return None if status else out

        return call

    # ------------------------------------------------------------------ FK

    def _forward_kinematics(self, q, frames=None, out=None) -> np.ndarray:
        """FK of any batch; a frame subset through its own plan."""
        if frames is None:
            m, K, index = self._all, self._shape_all[0], None
        else:
            m, K, index = self._plan_for(frames)
        q = self._as_q(q)
        batch = q.shape[:-1]
        inner = (K if index is None else len(index), 4, 4)
        if out is None:
            check_output_bytes("forward_kinematics", batch, inner)
        else:
            check_out(out, batch + inner, q, frame_major=True)
        Q = q.reshape(math.prod(batch), self.nq)
        B = Q.shape[0]
        direct = out is not None and index is None  # the kernel writes into the caller's array
        # A caller's frame-major out= (check_out): the kernel writes its memory as (K, B, 4, 4).
        frame_major = direct and not out.flags.c_contiguous
        if not direct:
            result = np.empty((B, K, 4, 4))
        else:
            result = frames_first(out).reshape((K, B, 4, 4)) if frame_major else out.reshape((B, K, 4, 4))
        stream = self.stream and result.nbytes >= stream_min_bytes()
        mode = (_STREAM if stream else 0) | (_FRAME_MAJOR if frame_major else 0) | self._mode(B)
        if self.threads and result.nbytes >= SPLIT_MIN_BYTES:
            status = _fk_split(Q, m, result, mode)
        else:
            status = _call(_fk_serial, Q, m, result, mode)
        if status:
            self._raise(q)
        if direct:
            return out
        if index is not None:
            result = result[:, index]
        if out is not None:
            out[...] = result.reshape(out.shape)
            return out
        return result.reshape(batch + result.shape[1:])

    def _plan_for(self, frames):
        """``(packed, K, index)`` for a frame subset: a repeated frame is
        evaluated once and ``index`` (else None) picks the requested order back out."""
        if isinstance(frames, (str, int, np.integer)):
            self.model.frame_nodes(frames)  # raises: not a sequence
        key = tuple(frames)
        try:
            hit = self._frame_plans.get(key)
        except TypeError:  # an unhashable entry: frame_index names it
            hit = None
        if hit is None:
            idx = [self.model.frame_index(f) for f in key]
            uniq = list(dict.fromkeys(idx))
            index = None if len(uniq) == len(idx) else np.array([uniq.index(f) for f in idx])
            plan = make_plan(self.model, self.model.frame_node[uniq] if uniq else [], slots=True)
            hit = (self._pack(plan, K=len(uniq)), len(uniq), index)
            self._frame_plans[key] = hit
        return hit

    # ------------------------------------------------------------------ Jacobian

    def _jacobian_plan(self, frame, reference) -> tuple:
        """``(packed, lean call, lean call into out)`` of one frame's Jacobian in ``reference``."""
        key = (frame, reference)
        try:
            hit = self._jacobian_plans.get(key)
        except TypeError:  # an unhashable frame: frame_index names it
            hit = None
        if hit is None:
            node = self.model.frame_node[self.model.frame_index(frame)]
            check_reference(reference)
            m = self._pack(make_plan(self.model, [node], slots=False), reference=_REF_CODE[reference])
            into = self._lean_into("jacobian", m, (6, self.nv), self._lean_jacobian)
            hit = (m, self._lean("jacobian", m, (6, self.nv), self._lean_jacobian, into), into)
            self._jacobian_plans[key] = hit
        return hit

    def _jacobian(self, q, m, out=None) -> np.ndarray:
        """The Jacobian of any batch, ``m`` its packed plan."""
        q = self._as_q(q)
        batch = q.shape[:-1]
        if out is None:
            check_output_bytes("jacobian", batch, (6, self.nv))
        else:
            check_out(out, batch + (6, self.nv), q)
        Q = q.reshape(math.prod(batch), self.nq)
        B = Q.shape[0]
        result = np.empty((B, 6, self.nv)) if out is None else out.reshape((B, 6, self.nv))
        if _call(_jacobian_serial, Q, m, result, self._mode(B)):
            self._raise(q)
        return result.reshape(batch + (6, self.nv)) if out is None else out

    # ------------------------------------------------------------------ second order

    def frame_columns(self, frame) -> PackedFrameColumns:
        """The packed velocity columns of ``frame``'s path (cached)."""
        packed = self._columns.get(frame) if isinstance(frame, (str, int, np.integer)) else None
        if packed is None:
            node = int(self.model.frame_node[self.model.frame_index(frame)])
            packed = PackedFrameColumns(self.model, FrameColumns(self.model, node))
            self._columns[frame] = packed
        return packed

    def check_inputs(self, reference, **arrays) -> list[np.ndarray]:
        """The second order's input checks (``frame_columns.check_inputs``)."""
        return check_inputs(self.model, reference, **arrays)

    # ------------------------------------------------------------------ input

    def _as_q(self, q) -> np.ndarray:
        """``q`` as float64 ``(..., nq)``; the shape is checked here (as the
        numpy evaluator does), finiteness in the kernel."""
        try:
            q = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"q: cannot convert to a float64 array ({exc})") from None
        if q.ndim < 1 or q.shape[-1] != self.nq:
            raise InvalidInputError(f"q: expected shape (..., {self.nq}), got {q.shape}")
        return q

    def _raise(self, q):
        """A kernel reported bad input: raise what the numpy path raises."""
        q = as_float_array(q, "q", (self.nq,))  # NaN / inf, with the index of the first
        check_quaternions(self.model, q)
        raise InvalidInputError("q: rejected by the compiled evaluator")  # pragma: no cover
