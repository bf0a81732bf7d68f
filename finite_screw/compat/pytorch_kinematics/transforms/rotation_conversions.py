"""Rotation conversions with pytorch-kinematics' names, shapes and conventions.

Quaternions are ``w x y z`` (real part first), batch axes first: a function
of ``(..., 4)`` quaternions or ``(..., 3, 3)`` matrices returns the same
batch axes. Euler ``convention`` strings (``"XYZ"``, ``"ZYZ"``, ...) are
intrinsic: ``euler_angles_to_matrix(a, "XYZ") = R_X(a0) @ R_Y(a1) @ R_Z(a2)``
(scipy's upper-case ``Rotation.from_euler``). ``quaternion_from_euler``
takes the 24 ``axes`` codes of Gohlke's transformations.py: ``"s..."``
static (extrinsic, scipy's lower case), ``"r..."`` rotating (intrinsic).

Everything is standard rotation math (Rodrigues, Shepperd's matrix ->
quaternion); tests/test_compat_pk_transforms.py checks each function
against scipy's ``Rotation``, against finite_screw's own group type and
against pytorch-kinematics. One difference on purpose:
``quaternion_from_euler`` leaves its input alone (pytorch-kinematics
halves the caller's angles in place).
"""

from __future__ import annotations

import torch

from ....errors import InvalidInputError
from ....rotations import quaternion_from_matrix_torch

__all__ = [
    "axis_and_angle_to_matrix_33",
    "axis_and_angle_to_matrix_44",
    "axis_and_d_to_pris_matrix",
    "axis_angle_to_matrix",
    "axis_angle_to_quaternion",
    "euler_angles_to_matrix",
    "matrix44_to_se3_9d",
    "matrix_to_axis_angle",
    "matrix_to_euler_angles",
    "matrix_to_pos_rot",
    "matrix_to_quaternion",
    "matrix_to_rotation_6d",
    "pos_rot_to_matrix",
    "quaternion_apply",
    "quaternion_from_euler",
    "quaternion_invert",
    "quaternion_multiply",
    "quaternion_raw_multiply",
    "quaternion_to_axis_angle",
    "quaternion_to_matrix",
    "random_quaternions",
    "random_rotation",
    "random_rotations",
    "rotation_6d_to_matrix",
    "se3_9d_to_matrix44",
    "standardize_quaternion",
    "wxyz_to_xyzw",
    "xyzw_to_wxyz",
]

_AXIS = {"X": 0, "Y": 1, "Z": 2}


def _check_last(x, sizes: tuple, name: str) -> torch.Tensor:
    if not torch.is_tensor(x):
        raise InvalidInputError(f"{name}: expected a torch tensor, got {type(x).__name__}")
    if x.ndim < len(sizes) or tuple(x.shape[x.ndim - len(sizes):]) != sizes:
        want = "(..., " + ", ".join(map(str, sizes)) + ")"
        raise InvalidInputError(f"{name}: expected shape {want}, got {tuple(x.shape)}")
    return x


def xyzw_to_wxyz(quaternions: torch.Tensor) -> torch.Tensor:
    """``(..., 4)`` ``x y z w`` -> ``w x y z``."""
    return _check_last(quaternions, (4,), "quaternions")[..., [3, 0, 1, 2]]


def wxyz_to_xyzw(quaternions: torch.Tensor) -> torch.Tensor:
    """``(..., 4)`` ``w x y z`` -> ``x y z w``."""
    return _check_last(quaternions, (4,), "quaternions")[..., [1, 2, 3, 0]]


def quaternion_to_matrix(quaternions: torch.Tensor) -> torch.Tensor:
    """``(..., 4)`` ``w x y z`` -> ``(..., 3, 3)``; the quaternion need not be
    unit (the matrix is the rotation of ``q / |q|``)."""
    q = _check_last(quaternions, (4,), "quaternions")
    w, x, y, z = q.unbind(-1)
    s = 2.0 / (q * q).sum(-1)
    R = torch.stack([
        1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y),
        s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x),
        s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y),
    ], -1)
    return R.reshape(q.shape[:-1] + (3, 3))


def matrix_to_quaternion(matrix: torch.Tensor) -> torch.Tensor:
    """``(..., 3, 3)`` -> ``(..., 4)`` ``w x y z``, by Shepperd's method: of
    the four candidates (one per largest of ``|w|, |x|, |y|, |z|``) the
    best-conditioned one. The sign is that candidate's (pytorch-kinematics
    does the same; ``standardize_quaternion`` makes ``w >= 0``)."""
    return quaternion_from_matrix_torch(_check_last(matrix, (3, 3), "matrix"))


def _axis_angle_rotation(axis: str, angle: torch.Tensor) -> torch.Tensor:
    """The rotation by ``angle`` (any shape) about ``"X"``, ``"Y"`` or ``"Z"``, ``angle.shape + (3, 3)``."""
    c, s = torch.cos(angle), torch.sin(angle)
    one, zero = torch.ones_like(angle), torch.zeros_like(angle)
    if axis == "X":
        flat = (one, zero, zero, zero, c, -s, zero, s, c)
    elif axis == "Y":
        flat = (c, zero, s, zero, one, zero, -s, zero, c)
    elif axis == "Z":
        flat = (c, -s, zero, s, c, zero, zero, zero, one)
    else:
        raise InvalidInputError(f"axis: expected 'X', 'Y' or 'Z', got {axis!r}")
    return torch.stack(flat, -1).reshape(angle.shape + (3, 3))


def _check_convention(convention) -> str:
    if (not isinstance(convention, str) or len(convention) != 3 or any(c not in _AXIS for c in convention)
            or convention[0] == convention[1] or convention[1] == convention[2]):
        raise InvalidInputError(f"convention: expected three letters of X, Y, Z without a repeat in a row "
                                f"(e.g. 'XYZ', 'ZYZ'), got {convention!r}")
    return convention


def euler_angles_to_matrix(euler_angles: torch.Tensor, convention: str) -> torch.Tensor:
    """``(..., 3)`` intrinsic Euler angles -> ``(..., 3, 3)``:
    ``R_c0(a0) @ R_c1(a1) @ R_c2(a2)``."""
    a = _check_last(euler_angles, (3,), "euler_angles")
    convention = _check_convention(convention)
    R = [_axis_angle_rotation(c, x) for c, x in zip(convention, a.unbind(-1))]
    return R[0] @ R[1] @ R[2]


def matrix_to_euler_angles(matrix: torch.Tensor, convention: str) -> torch.Tensor:
    """``(..., 3, 3)`` -> intrinsic Euler angles ``(..., 3)`` (the inverse of
    :func:`euler_angles_to_matrix`). The first and third angles are in
    ``(-pi, pi]``; the second in ``[-pi/2, pi/2]`` (Tait-Bryan: three different
    axes) or ``[0, pi]`` (proper Euler: first axis = third)."""
    R = _check_last(matrix, (3, 3), "matrix")
    convention = _check_convention(convention)
    i, j = _AXIS[convention[0]], _AXIS[convention[1]]
    k = 3 - i - j
    # +1 when (i, j, k) is a cyclic permutation of (0, 1, 2).
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    if convention[2] != convention[0]:  # Tait-Bryan: R[i, k] = sign sin(a1)
        mid = torch.asin((sign * R[..., i, k]).clamp(-1.0, 1.0))
        first = torch.atan2(-sign * R[..., j, k], R[..., k, k])
        third = torch.atan2(-sign * R[..., i, j], R[..., i, i])
    else:  # proper Euler: R[i, i] = cos(a1)
        mid = torch.acos(R[..., i, i].clamp(-1.0, 1.0))
        first = torch.atan2(R[..., j, i], -sign * R[..., k, i])
        third = torch.atan2(R[..., i, j], sign * R[..., i, k])
    return torch.stack([first, mid, third], -1)


def random_quaternions(n: int, dtype=None, device=None, requires_grad: bool = False) -> torch.Tensor:
    """``(n, 4)`` uniformly distributed unit quaternions with ``w >= 0``."""
    o = torch.randn((n, 4), dtype=dtype, device=device)
    o = o / torch.linalg.vector_norm(o, dim=1, keepdim=True)
    o = torch.where(o[:, :1] < 0, -o, o)
    return o.requires_grad_(requires_grad)


def random_rotations(n: int, dtype=None, device=None, requires_grad: bool = False) -> torch.Tensor:
    """``(n, 3, 3)`` uniformly distributed rotation matrices."""
    R = quaternion_to_matrix(random_quaternions(n, dtype=dtype, device=device))
    return R.requires_grad_(requires_grad)


def random_rotation(dtype=None, device=None, requires_grad: bool = False) -> torch.Tensor:
    """One ``(3, 3)`` uniformly distributed rotation matrix."""
    return random_rotations(1, dtype, device, requires_grad)[0]


def standardize_quaternion(quaternions: torch.Tensor) -> torch.Tensor:
    """The same rotation with a non-negative real part."""
    q = _check_last(quaternions, (4,), "quaternions")
    return torch.where(q[..., :1] < 0, -q, q)


def quaternion_raw_multiply(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The Hamilton product ``a b`` (``(..., 4)``, broadcast), not standardised."""
    _check_last(a, (4,), "a")
    _check_last(b, (4,), "b")
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([aw * bw - ax * bx - ay * by - az * bz,
                        aw * bx + ax * bw + ay * bz - az * by,
                        aw * by - ax * bz + ay * bw + az * bx,
                        aw * bz + ax * by - ay * bx + az * bw], -1)


def quaternion_multiply(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The composition ``a b`` (apply ``b`` first), standardised (``w >= 0``)."""
    return standardize_quaternion(quaternion_raw_multiply(a, b))


def quaternion_invert(quaternion: torch.Tensor) -> torch.Tensor:
    """The conjugate ``(w, -x, -y, -z)``: the inverse of a unit quaternion."""
    q = _check_last(quaternion, (4,), "quaternion")
    return q * q.new_tensor([1.0, -1.0, -1.0, -1.0])


def quaternion_apply(quaternion: torch.Tensor, point: torch.Tensor) -> torch.Tensor:
    """Rotate ``point (..., 3)`` by the unit ``quaternion (..., 4)``."""
    _check_last(point, (3,), "point")
    p = torch.cat([torch.zeros_like(point[..., :1]), point], -1)
    out = quaternion_raw_multiply(quaternion_raw_multiply(quaternion, p), quaternion_invert(quaternion))
    return out[..., 1:]


def axis_and_d_to_pris_matrix(axis: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    """The translation by ``d (...)`` along ``axis (..., 3)``, ``(..., 4, 4)``."""
    _check_last(axis, (3,), "axis")
    T = torch.zeros(axis.shape[:-1] + (4, 4), dtype=axis.dtype, device=axis.device)
    T[..., [0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
    T[..., :3, 3] = axis * d.unsqueeze(-1)
    return T


def axis_and_angle_to_matrix_33(axis: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """Rodrigues: the rotation by ``theta (...)`` about the unit ``axis (..., 3)``, ``(..., 3, 3)``."""
    _check_last(axis, (3,), "axis")
    c, s = torch.cos(theta), torch.sin(theta)
    t = 1 - c
    x, y, z = axis.unbind(-1)
    R = torch.stack([c + x * x * t, x * y * t - z * s, x * z * t + y * s,
                     y * x * t + z * s, c + y * y * t, y * z * t - x * s,
                     z * x * t - y * s, z * y * t + x * s, c + z * z * t], -1)
    return R.reshape(R.shape[:-1] + (3, 3))


def axis_and_angle_to_matrix_44(axis: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """:func:`axis_and_angle_to_matrix_33` as a ``(..., 4, 4)`` transform."""
    R = axis_and_angle_to_matrix_33(axis, theta)
    T = torch.zeros(R.shape[:-2] + (4, 4), dtype=R.dtype, device=R.device)
    T[..., :3, :3] = R
    T[..., 3, 3] = 1.0
    return T


def axis_angle_to_quaternion(axis_angle: torch.Tensor) -> torch.Tensor:
    """A rotation vector ``(..., 3)`` (angle = its norm) -> ``(..., 4)`` ``w x y z``."""
    v = _check_last(axis_angle, (3,), "axis_angle")
    angle = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
    half = 0.5 * angle
    # sin(angle/2)/angle, its Taylor series below 1e-6 (no 0/0 at the identity).
    small = angle.abs() < 1e-6
    ratio = torch.where(small, 0.5 - angle * angle / 48, torch.sin(half) / torch.where(small, 1.0, angle))
    return torch.cat([torch.cos(half), v * ratio], -1)


def quaternion_to_axis_angle(quaternions: torch.Tensor) -> torch.Tensor:
    """``(..., 4)`` ``w x y z`` -> rotation vector ``(..., 3)``, angle in ``[0, 2 pi)``
    (pytorch-kinematics' choice: a quaternion with ``w < 0`` gives an angle
    above pi, so standardise first for the shortest rotation)."""
    q = _check_last(quaternions, (4,), "quaternions")
    norm = torch.linalg.vector_norm(q[..., 1:], dim=-1, keepdim=True)
    half = torch.atan2(norm, q[..., :1])
    angle = 2 * half
    small = angle.abs() < 1e-6
    ratio = torch.where(small, 0.5 - angle * angle / 48, torch.sin(half) / torch.where(small, 1.0, angle))
    return q[..., 1:] / ratio


def axis_angle_to_matrix(axis_angle: torch.Tensor) -> torch.Tensor:
    """A rotation vector ``(..., 3)`` -> ``(..., 3, 3)``."""
    return quaternion_to_matrix(axis_angle_to_quaternion(axis_angle))


def matrix_to_axis_angle(matrix: torch.Tensor) -> torch.Tensor:
    """``(..., 3, 3)`` -> rotation vector ``(..., 3)`` (via the quaternion, as pytorch-kinematics)."""
    return quaternion_to_axis_angle(matrix_to_quaternion(matrix))


def rotation_6d_to_matrix(d6: torch.Tensor) -> torch.Tensor:
    """Zhou et al.'s 6D representation ``(..., 6)`` -> ``(..., 3, 3)``
    (Gram-Schmidt on the two rows)."""
    _check_last(d6, (6,), "d6")
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = torch.nn.functional.normalize(a1, dim=-1)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    return torch.stack((b1, b2, torch.linalg.cross(b1, b2, dim=-1)), -2)


def matrix_to_rotation_6d(matrix: torch.Tensor) -> torch.Tensor:
    """``(..., 3, 3)`` -> its first two rows ``(..., 6)``."""
    m = _check_last(matrix, (3, 3), "matrix")
    return m[..., :2, :].clone().reshape(m.shape[:-2] + (6,))


def matrix44_to_se3_9d(matrix: torch.Tensor) -> torch.Tensor:
    """``(..., 4, 4)`` -> ``(..., 9)``: the 6D rotation, then the translation."""
    _check_last(matrix, (4, 4), "matrix")
    return torch.cat([matrix_to_rotation_6d(matrix[..., :3, :3]), matrix[..., :3, 3]], -1)


def se3_9d_to_matrix44(se3: torch.Tensor) -> torch.Tensor:
    """The inverse of :func:`matrix44_to_se3_9d`, ``(..., 9) -> (..., 4, 4)``."""
    _check_last(se3, (9,), "se3")
    return _homogeneous(se3[..., 6:], rotation_6d_to_matrix(se3[..., :6]))


def matrix_to_pos_rot(m: torch.Tensor):
    """``(..., 4, 4)`` -> ``(position (..., 3), x y z w quaternion (..., 4))``
    (pybullet's and ROS's order)."""
    _check_last(m, (4, 4), "m")
    return m[..., :3, 3], wxyz_to_xyzw(matrix_to_quaternion(m[..., :3, :3]))


def pos_rot_to_matrix(pos: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
    """``position (..., 3)`` and an ``x y z w`` quaternion ``(..., 4)`` -> ``(..., 4, 4)``."""
    _check_last(pos, (3,), "pos")
    return _homogeneous(pos, quaternion_to_matrix(xyzw_to_wxyz(rot)))


def _homogeneous(p: torch.Tensor, R: torch.Tensor) -> torch.Tensor:
    T = torch.zeros(R.shape[:-2] + (4, 4), dtype=R.dtype, device=R.device)
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


# Gohlke's axis codes: (first axis, parity, repetition, frame). Only the
# letters matter here: "s" + abc (static) is R_c R_b R_a, "r" + abc
# (rotating) is R_a R_b R_c, the angles in the order given.
_AXES2TUPLE = {
    "sxyz": (0, 0, 0, 0), "sxyx": (0, 0, 1, 0), "sxzy": (0, 1, 0, 0), "sxzx": (0, 1, 1, 0),
    "syzx": (1, 0, 0, 0), "syzy": (1, 0, 1, 0), "syxz": (1, 1, 0, 0), "syxy": (1, 1, 1, 0),
    "szxy": (2, 0, 0, 0), "szxz": (2, 0, 1, 0), "szyx": (2, 1, 0, 0), "szyz": (2, 1, 1, 0),
    "rzyx": (0, 0, 0, 1), "rxyx": (0, 0, 1, 1), "ryzx": (0, 1, 0, 1), "rxzx": (0, 1, 1, 1),
    "rxzy": (1, 0, 0, 1), "ryzy": (1, 0, 1, 1), "rzxy": (1, 1, 0, 1), "ryxy": (1, 1, 1, 1),
    "ryxz": (2, 0, 0, 1), "rzxz": (2, 0, 1, 1), "rxyz": (2, 1, 0, 1), "rzyz": (2, 1, 1, 1),
}
_TUPLE2AXES = {v: k for k, v in _AXES2TUPLE.items()}


def quaternion_from_euler(rpy: torch.Tensor, axes: str = "sxyz") -> torch.Tensor:
    """Euler angles ``(..., 3)`` -> ``w x y z`` ``(..., 4)``; ``axes`` one of the
    24 codes (``"sxyz"``: roll about fixed x, then pitch about fixed y, then
    yaw about fixed z, URDF's ``rpy``) or its tuple."""
    code = _TUPLE2AXES.get(axes, axes) if isinstance(axes, tuple) else axes
    if not isinstance(code, str) or code.lower() not in _AXES2TUPLE:
        raise InvalidInputError(f"axes: expected one of {sorted(_AXES2TUPLE)} (or its tuple), got {axes!r}")
    code = code.lower()
    a = _check_last(rpy, (3,), "rpy")
    half = 0.5 * a
    c, s = torch.cos(half), torch.sin(half)
    zero = torch.zeros_like(c[..., 0])
    factors = []
    for n, letter in enumerate(code[1:]):
        parts = [c[..., n], zero, zero, zero]
        parts[1 + "xyz".index(letter)] = s[..., n]
        factors.append(torch.stack(parts, -1))
    if code[0] == "s":  # the later rotation about a fixed axis multiplies from the left
        factors = factors[::-1]
    return quaternion_raw_multiply(quaternion_raw_multiply(factors[0], factors[1]), factors[2])
