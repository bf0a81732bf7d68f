"""pytorch-kinematics' ``transforms``: rotation conversions, quaternion math,
SO(3) maps and ``Transform3d`` with its subclasses (same names, shapes,
``w x y z`` quaternions). Not covered: ``sample_perturbations``."""

from . import math, rotation_conversions, so3, transform3d  # noqa: F401
from .math import acos_linear_extrapolation, quaternion_angular_distance, quaternion_close, quaternion_slerp
from .rotation_conversions import (
    axis_and_angle_to_matrix_33,
    axis_and_angle_to_matrix_44,
    axis_and_d_to_pris_matrix,
    axis_angle_to_matrix,
    axis_angle_to_quaternion,
    euler_angles_to_matrix,
    matrix44_to_se3_9d,
    matrix_to_axis_angle,
    matrix_to_euler_angles,
    matrix_to_pos_rot,
    matrix_to_quaternion,
    matrix_to_rotation_6d,
    pos_rot_to_matrix,
    quaternion_apply,
    quaternion_from_euler,
    quaternion_invert,
    quaternion_multiply,
    quaternion_raw_multiply,
    quaternion_to_axis_angle,
    quaternion_to_matrix,
    random_quaternions,
    random_rotation,
    random_rotations,
    rotation_6d_to_matrix,
    se3_9d_to_matrix44,
    standardize_quaternion,
    wxyz_to_xyzw,
    xyzw_to_wxyz,
)
from .so3 import so3_exp_map, so3_log_map, so3_relative_angle, so3_rotation_angle
from .transform3d import Rotate, RotateAxisAngle, Scale, Transform3d, Translate

__all__ = [k for k in globals() if not k.startswith("_") and k not in ("math", "so3", "transform3d")]
