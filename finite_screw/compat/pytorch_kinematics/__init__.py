"""A drop-in for pytorch-kinematics, computed with finite screws.

>>> import finite_screw.compat.pytorch_kinematics as pk      # was: import pytorch_kinematics as pk
>>> chain = pk.build_serial_chain_from_urdf(open("panda.urdf", "rb").read(), "panda_hand")
>>> chain = chain.to(dtype=torch.float64)
>>> J = chain.jacobian(th)                                   # (B, 6, 7), rows (v; w)
>>> T = chain.forward_kinematics(th).get_matrix()            # (B, 4, 4)
>>> ik = pk.PseudoInverseIK(chain, num_retries=10, joint_limits=torch.tensor(chain.get_joint_limits()).T)
>>> sol = ik.solve(pk.Transform3d(matrix=T))                 # sol.solutions (N, 10, 7), sol.converged ...

The package is laid out like pytorch-kinematics 0.10 where users import
from it: ``transforms`` (``rotation_conversions``, ``math``, ``so3``,
``transform3d``), ``chain``, ``frame``, ``ik``, ``urdf``, ``mjcf``, ``sdf``,
and the same top-level names. Names, argument names, shapes, the
quaternion order ``w x y z``, dtypes (float32 by default) and devices are
pytorch-kinematics'. Chains are computed by
:class:`~finite_screw.torch_backend.TorchRobot`; IK is
:mod:`finite_screw.ik`'s damped least squares.

Where it differs on purpose (each is tested in tests/test_compat_pytorch_kinematics.py
and tests/test_compat_pk_*.py):

- Precision: files are read in float64 and every constant is built in
  float64, then cast once; a float64 chain is float64 all the way down
  (pytorch-kinematics rounds every offset to float32, ~1e-7 m).
  ``get_joint_limits()`` returns the file's float64 values whatever the
  chain's dtype.
- Coverage: every URDF that :func:`finite_screw.io.urdf.parse_urdf` reads loads,
  floating and planar joints included. A floating joint takes 7 parameters
  ``name.x .y .z .qx .qy .qz .qw`` (6 Jacobian columns: linear then angular
  velocity in the joint frame), a planar joint 3 (``name.x .y .theta``).
  MJCF bodies with several joints load (pytorch-kinematics refuses them).
- Mimic joints: ``mimic=False`` (the default) treats followers as
  independent joints, as pytorch-kinematics does; ``mimic=True`` follows
  them (a follower has no parameter; its leader's Jacobian column includes
  it).
- A missing ``<axis>`` is URDF's ``1 0 0`` (pytorch-kinematics uses ``0 0 1``).
- Joint limits: continuous joints are unbounded whatever ``<limit>`` says
  (their ``Joint.limits`` is None).
- ``get_joints(exclude_fixed=False)`` / ``get_joint_parameter_names(False)``
  include the fixed joints (pytorch-kinematics ignores the flag below the root).
- Bad input raises finite-screw's errors (``ValueError`` / ``KeyError``
  subclasses) naming the argument: a wrong shape, a NaN or inf, an unknown
  joint or frame name, a target batch that does not match.
- ``quaternion_from_euler`` and ``quaternion_slerp`` do not modify their
  inputs (pytorch-kinematics writes into them).
- ``Transform3d.inverse()`` (and so ``transform_normals``) inverts any affine
  matrix; pytorch-kinematics transposes the linear part, wrong after ``scale()``.
- ``SerialChain(chain, ...)`` keeps the chain's dtype and device unless told.
- IK: ``PseudoInverseIK`` runs finite-screw's solver (:mod:`finite_screw.ik`):
  the same damped least-squares step, joint limits respected at every step
  (revolute joints shifted by 2 pi where that lands inside, else clamped),
  converged problems dropped from the batch; the result fields
  are pytorch-kinematics'. ``line_search`` and ``debug`` plots are not
  supported (InvalidInputError / ignored).
- Gradients are exact, half-turns included. On the CPU the poses come from
  the compiled kernels with an exact compiled backward, which builds its own
  graph when asked (``create_graph=True``), so Hessians work on the default
  path too (checked against finite differences of the gradient in
  tests/test_compat_pk_chain.py; ``finite_screw.torch_backend`` says when
  each path runs).

Not covered: ``Transform3d.sample_perturbations``, visuals/geometry of the
files (``Link.visuals`` is empty; no ``Box``/``Cylinder``/``Mesh``/``Sphere``),
pytorch-kinematics' own parser classes (``URDF``, ``SDF``),
``PseudoInverseIKWithSVD`` (an alias of ``PseudoInverseIK`` here), MJCF
``assets``, ``line_search``.
"""

from . import chain, frame, ik, mjcf, sdf, transforms, urdf  # noqa: F401
from .chain import Chain, SerialChain, ensure_2d_tensor, get_batch_size, get_dict_elem_shape, get_n_joints
from .frame import Frame, Joint, Link, Visual
from .ik import (BacktrackingLineSearch, IKSolution, InverseKinematics, LineSearch, PseudoInverseIK,
                 PseudoInverseIKWithSVD, delta_pose, gaussian_around_config)
from .mjcf import build_chain_from_mjcf, build_serial_chain_from_mjcf
from .sdf import build_chain_from_sdf, build_serial_chain_from_sdf
from .transforms import *  # noqa: F401,F403
from .transforms import __all__ as _transforms_all
from .transforms import rotation_conversions, so3, transform3d  # noqa: F401  (pytorch-kinematics has them at the top)
from .urdf import JOINT_TYPE_MAP, build_chain_from_urdf, build_serial_chain_from_urdf


def calc_jacobian(serial_chain: SerialChain, th, tool=None, ret_eef_pose: bool = False):
    """pytorch-kinematics' ``calc_jacobian``: ``serial_chain.jacobian(th, tool)``."""
    return serial_chain.jacobian(th, locations=tool, ret_eef_pose=ret_eef_pose)


__all__ = sorted(set(_transforms_all) | {
    "Chain", "SerialChain", "Frame", "Joint", "Link", "Visual", "IKSolution", "InverseKinematics",
    "PseudoInverseIK", "PseudoInverseIKWithSVD", "delta_pose", "gaussian_around_config", "calc_jacobian",
    "build_chain_from_mjcf", "build_serial_chain_from_mjcf", "build_chain_from_sdf",
    "build_serial_chain_from_sdf", "build_chain_from_urdf", "build_serial_chain_from_urdf",
    "BacktrackingLineSearch", "LineSearch", "JOINT_TYPE_MAP", "ensure_2d_tensor", "get_batch_size",
    "get_dict_elem_shape", "get_n_joints",
})
