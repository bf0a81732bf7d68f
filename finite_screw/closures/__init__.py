"""Closed kinematic loops on a :class:`~finite_screw.Robot`'s spanning tree (docs/mechanisms.md).

A mechanism with loops is read as the spanning tree its file implies plus
*closure records* (:class:`Closure`): each names two frames of the tree, an
anchor pose on each, and the rows it constrains. This package works on the
Robot's public API only (``jacobian_and_pose``, ``jacobian``, ``joints``,
``frame_names``...), so every function takes ``(robot, closures, ...)`` and a
Robot method can hand over to it in one line. Modules: ``loops`` (the
residual, Jacobian; the chart is ``finite_screw.configuration``'s),
``assembly`` (assembly, the loop-closed Jacobian), ``motion`` (mobility, finite motion), ``second_order`` (the
closure Jacobian's rate, loop-closed accelerations).

- :func:`closure_residual`, :func:`closure_jacobian`: the loop equations
  ``c(q) = 0`` and their Jacobian ``dc/dv`` (columns in the order of the
  Robot's velocities), batched.
- :func:`integrate`: the joint chart ``q (+) dv`` that every step uses, the
  IK's ``finite_screw.configuration.integrate`` re-exported (1-DoF joints
  add; ball and floating joints move by the exponential in their own frame,
  as Pinocchio's ``integrate``).
- :func:`assemble`: damped, minimum-norm Newton steps on the free
  velocities that close every loop while the held joints keep their values.
- :func:`closed_loop_jacobian`: a frame's twist per unit held velocity, by the
  implicit function theorem, with a singularity flag;
  :func:`closed_loop_acceleration` the same for accelerations, with
  :func:`closure_jacobian_time_variation` (``Jc-dot``).
- :func:`mobility`, :func:`finite_motion`: the mechanism's true mobility beside
  Gruebler's count, and the span of its finite screws (Eq. 3) beside its
  instantaneous twists.

``hold`` (the joints an assembly keeps): a joint name or names; ``None``
means ``robot.actuated`` where the Robot carries it (the joints MJCF
``<actuator>`` elements drive: ``finite_screw.io.equality.read_mjcf_actuated``),
else none.

Kinds and rows (residual conventions, each differentiated exactly):

- ``point`` (MJCF ``connect``, Drake's ball constraint), 3 rows:
  ``p_a - p_b`` in world axes, ``p_a`` the origin of ``T_world_a @ offset_a``.
- ``pose`` (MJCF ``weld``), 6 rows: ``p_a - p_b`` (world) and the rotation
  vector ``log(R_b^T R_a)`` (anchor b's axes).
- ``joint`` (an SDF loop joint), ``JOINT_ROWS[joint_type]`` rows, the joint's
  axis the anchors' z: ``ball`` is a point; ``revolute`` adds ``z_a . x_b``,
  ``z_a . y_b``; ``universal`` adds ``x_a . y_b``; ``prismatic`` is the
  rotation vector and the position error's ``x_a``, ``y_a`` parts;
  ``fixed`` is a pose.
- ``coupling`` (MJCF ``joint``, SDF ``gearbox``), 1 row: ``(q1 - q1_0) -
  sum_k c_k (q2 - q2_0)^k`` with MuJoCo's ``polycoef`` (``q2`` absent: ``q1 -
  q1_0 - c_0``), ``q_0`` the reference values (MuJoCo's qpos0).
"""

from __future__ import annotations

from ..io.equality import CLOSURE_KINDS, JOINT_ROWS, Closure
from .assembly import (DAMPING_FLOOR, RANK_RTOL, AssemblyResult, ClosedLoopJacobian, assemble,
                       closed_loop_jacobian, held_columns)
from .loops import closure_jacobian, closure_residual, integrate, n_rows
from .motion import FiniteMotion, Mobility, finite_motion, mobility
from .second_order import ClosedLoopMotion, closed_loop_acceleration, closure_jacobian_time_variation

__all__ = [
    "CLOSURE_KINDS",
    "DAMPING_FLOOR",
    "JOINT_ROWS",
    "RANK_RTOL",
    "AssemblyResult",
    "Closure",
    "ClosedLoopJacobian",
    "ClosedLoopMotion",
    "closed_loop_acceleration",
    "closure_jacobian_time_variation",
    "assemble",
    "closed_loop_jacobian",
    "closure_jacobian",
    "closure_residual",
    "FiniteMotion",
    "Mobility",
    "finite_motion",
    "held_columns",
    "integrate",
    "mobility",
    "n_rows",
]

