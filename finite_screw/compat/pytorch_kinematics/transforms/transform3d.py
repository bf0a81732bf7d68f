"""``Transform3d``: a batch of N 4x4 transforms, with pytorch-kinematics' API.

``Transform3d(default_batch_size=1, dtype=torch.float32, device="cpu",
matrix=None, rot=None, pos=None)``: ``matrix`` ``(4, 4)``/``(N, 4, 4)``;
``rot`` a rotation matrix ``(3, 3)``/``(N, 3, 3)``, a ``w x y z``
quaternion ``(4,)``/``(N, 4)`` or Euler angles ``(3,)``/``(N, 3)`` in the
intrinsic ``"XYZ"`` convention; ``pos`` ``(3,)``/``(N, 3)``. ``rot`` and
``pos`` override the matrix's blocks. Points are row vectors: a transform
maps ``p`` to ``p @ R^T + t``; ``a.compose(b)`` is the matrix ``a @ b``
(apply ``b`` first, in ``a``'s frame), pytorch-kinematics' order.

Differences on purpose (tests/test_compat_pk_transforms.py): bad shapes
raise finite-screw's InvalidInputError (a ValueError) naming the argument;
``inverse()`` (and so ``transform_normals``) inverts any affine matrix
(pytorch-kinematics transposes the linear part, wrong after ``scale()``);
``Transform3d(matrix=M)`` copies nothing and keeps M's dtype, as
pytorch-kinematics does; ``Rotate`` checks orthogonality with a warning,
as pytorch-kinematics does.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import torch

from ....errors import InvalidInputError
from .rotation_conversions import (_axis_angle_rotation, euler_angles_to_matrix, matrix_to_quaternion,
                                   quaternion_to_matrix)

__all__ = ["Rotate", "RotateAxisAngle", "Scale", "Transform3d", "Translate"]

DEFAULT_EULER_CONVENTION = "XYZ"


def as_tensor(x, name: str, dtype, device) -> torch.Tensor:
    """``x`` (a tensor, an array or nested numbers) as a real tensor of ``dtype``
    on ``device``; InvalidInputError naming ``name`` otherwise. The drop-in's
    one input conversion (the chain's joint values use it too); not
    pytorch-kinematics API."""
    if torch.is_tensor(x):
        if not (x.dtype.is_floating_point or x.dtype in (torch.int32, torch.int64)):
            raise InvalidInputError(f"{name}: expected a real tensor, got dtype {x.dtype}")
        return x.to(dtype=dtype, device=device)
    try:
        return torch.as_tensor(np.asarray(x, dtype=np.float64), dtype=dtype, device=device)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: cannot convert to a float tensor ({exc})") from None


def _rotation_matrix(rot: torch.Tensor, name: str) -> torch.Tensor:
    """A rotation given as a matrix, a quaternion or Euler angles -> ``(..., 3, 3)``."""
    if rot.ndim in (1, 2) and rot.shape[-1] == 4:
        return quaternion_to_matrix(rot)
    if rot.ndim in (1, 2) and rot.shape[-1] == 3 and (rot.ndim == 1 or rot.shape[-2] != 3):
        return euler_angles_to_matrix(rot, DEFAULT_EULER_CONVENTION)
    if rot.ndim in (2, 3) and rot.shape[-2:] == (3, 3):
        return rot
    raise InvalidInputError(f"{name}: expected a rotation matrix (3, 3)/(N, 3, 3), a wxyz quaternion (4,)/(N, 4) "
                            f"or XYZ Euler angles (3,)/(N, 3), got shape {tuple(rot.shape)}")


def _broadcast_bmm(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``a (M, P, K)`` or ``(P, K)`` times ``b (N, K, K)``, a batch of 1 broadcast."""
    if a.dim() == 2:
        a = a[None]
    if len(a) != len(b):
        if len(a) != 1 and len(b) != 1:
            raise InvalidInputError(f"batch sizes {len(a)} and {len(b)} do not broadcast (one must be 1)")
        a, b = (a.expand(len(b), -1, -1), b) if len(a) == 1 else (a, b.expand(len(a), -1, -1))
    return a.bmm(b.to(dtype=a.dtype))


class Transform3d:
    """A batch of rigid (or scaled) transforms; see the module docstring."""

    def __init__(self, default_batch_size=1, dtype=torch.float32, device="cpu", matrix=None, rot=None,
                 pos=None):
        if matrix is None:
            M = torch.eye(4, dtype=dtype, device=device).expand(int(default_batch_size), 4, 4).clone()
        else:
            if not torch.is_tensor(matrix):
                matrix = as_tensor(matrix, "matrix", dtype, device)
            if matrix.ndim not in (2, 3) or matrix.shape[-2:] != (4, 4):
                raise InvalidInputError(f"matrix: expected shape (4, 4) or (N, 4, 4), got {tuple(matrix.shape)}")
            M = matrix.reshape(-1, 4, 4)
            dtype, device = M.dtype, M.device
        if rot is not None or pos is not None:
            parts = []
            if rot is not None:
                R = _rotation_matrix(as_tensor(rot, "rot", dtype, device), "rot").reshape(-1, 3, 3)
                parts.append(("rot", R))
            if pos is not None:
                p = as_tensor(pos, "pos", dtype, device)
                if p.ndim not in (1, 2) or p.shape[-1] != 3:
                    raise InvalidInputError(f"pos: expected shape (3,) or (N, 3), got {tuple(p.shape)}")
                parts.append(("pos", p.reshape(-1, 3)))
            n = max([len(M)] + [len(x) for _, x in parts])
            for name, x in parts:
                if len(x) not in (1, n):
                    raise InvalidInputError(f"{name}: batch {len(x)} does not match the batch {n}")
            if len(M) not in (1, n):
                raise InvalidInputError(f"matrix: batch {len(M)} does not match the batch {n}")
            M = M.expand(n, 4, 4).clone()
            for name, x in parts:
                if name == "rot":
                    M[:, :3, :3] = x
                else:
                    M[:, :3, 3] = x
        self._matrix = M
        self.device = M.device
        self.dtype = M.dtype

    def get_matrix(self) -> torch.Tensor:
        """The ``(N, 4, 4)`` matrices."""
        return self._matrix

    def __len__(self) -> int:
        return self._matrix.shape[0]

    def __getitem__(self, item) -> "Transform3d":
        return wrap(self._matrix[item].reshape(-1, 4, 4))

    def __repr__(self) -> str:
        m = self._matrix
        return f"Transform3d(rot={matrix_to_quaternion(m[:, :3, :3])}, pos={m[:, :3, 3]})".replace("\n       ", "")

    def compose(self, *others: "Transform3d") -> "Transform3d":
        """The matrix ``self @ other_1 @ other_2 ...`` (a batch of 1 broadcasts)."""
        M = self._matrix
        for other in others:
            if not isinstance(other, Transform3d):
                raise InvalidInputError(f"others: expected Transform3d, got {type(other).__name__}")
            M = _broadcast_bmm(M, other.get_matrix())
        return wrap(M)

    def _get_matrix_inverse(self) -> torch.Tensor:
        """The affine inverse ``[A^-1 | -A^-1 t]``: any invertible linear part
        (pytorch-kinematics takes ``A^T``, which is wrong once ``scale()`` has
        been composed in)."""
        M = self._matrix
        Ainv = torch.linalg.inv(M[:, :3, :3])
        top = torch.cat([Ainv, -Ainv @ M[:, :3, 3:]], -1)
        return torch.cat([top, M[:, 3:, :]], 1)

    def inverse(self, invert_composed: bool = False) -> "Transform3d":
        """The inverse transforms (``invert_composed``: ignored, as in pytorch-kinematics)."""
        return wrap(self._get_matrix_inverse())

    def stack(self, *others: "Transform3d") -> "Transform3d":
        """``self`` and ``others`` concatenated along the batch."""
        return wrap(torch.cat([self._matrix] + [o.get_matrix().to(self.dtype) for o in others], 0))

    def _points(self, points, name: str) -> torch.Tensor:
        if not torch.is_tensor(points):
            points = as_tensor(points, name, self.dtype, self.device)
        if points.dim() not in (2, 3) or points.shape[-1] != 3:
            raise InvalidInputError(f"{name}: expected shape (P, 3) or (N, P, 3), got {tuple(points.shape)}")
        return points

    def transform_points(self, points, eps=None, batch_to_batch: bool = False) -> torch.Tensor:
        """Points ``(P, 3)`` or ``(N, P, 3)`` -> ``(N, P, 3)`` (``(P, 3)`` for one
        transform and ``(P, 3)`` points). ``batch_to_batch``: point ``i`` by
        transform ``i`` (``(N, 3)`` points). ``eps`` clamps the homogeneous
        divisor away from 0, as pytorch-kinematics."""
        points = self._points(points, "points")
        M = self._matrix.to(points.dtype)
        if batch_to_batch:
            if points.dim() != 2 or points.shape[0] != len(M):
                raise InvalidInputError(f"points: batch_to_batch needs ({len(M)}, 3), got {tuple(points.shape)}")
            h = torch.cat([points, torch.ones_like(points[:, :1])], -1)
            out = (M @ h[:, :, None])[:, :, 0]
        else:
            pb = points[None] if points.dim() == 2 else points
            h = torch.cat([pb, torch.ones_like(pb[..., :1])], -1)
            out = _broadcast_bmm(h, M.transpose(1, 2))
        denom = out[..., 3:]
        if eps is not None:
            denom = (denom.sign() + (denom == 0).to(denom)) * denom.abs().clamp_min(eps)
        out = out[..., :3] / denom
        return out.reshape(points.shape) if out.shape[0] == 1 and points.dim() == 2 else out

    def transform_normals(self, normals, batch_to_batch: bool = False) -> torch.Tensor:
        """Normals ``(P, 3)`` or ``(N, P, 3)``, by the inverse transpose of the
        linear part (the rotation for a rigid transform); shapes as
        :meth:`transform_points`."""
        normals = self._points(normals, "normals")
        A = self.inverse().get_matrix()[:, :3, :3].to(normals.dtype)  # n @ A^-1: rows by the inverse transpose
        if batch_to_batch:
            if normals.dim() != 2 or normals.shape[0] != len(A):
                raise InvalidInputError(f"normals: batch_to_batch needs ({len(A)}, 3), got {tuple(normals.shape)}")
            out = (normals[:, None, :] @ A)[:, 0]
        else:
            out = _broadcast_bmm(normals, A)
        return out.reshape(normals.shape) if out.shape[0] == 1 and normals.dim() == 2 else out

    def transform_shape_operator(self, shape_operators) -> torch.Tensor:
        """Shape operators ``(P, 3, 3)`` or ``(N, P, 3, 3)``: ``A^-T S A^-1`` per transform."""
        S = shape_operators
        if not torch.is_tensor(S) or S.dim() not in (3, 4) or S.shape[-2:] != (3, 3):
            raise InvalidInputError("shape_operators: expected shape (P, 3, 3) or (N, P, 3, 3)")
        A = self.inverse().get_matrix()[:, :3, :3].to(S.dtype)  # (N, 3, 3)
        Sb = S[None] if S.dim() == 3 else S
        out = A.transpose(1, 2)[:, None] @ Sb @ A[:, None]
        return out.reshape(S.shape) if out.shape[0] == 1 and S.dim() == 3 else out

    def translate(self, *args, **kwargs) -> "Transform3d":
        return self.compose(Translate(*args, device=self.device, **_dtype(kwargs, self.dtype)))

    def scale(self, *args, **kwargs) -> "Transform3d":
        return self.compose(Scale(*args, device=self.device, **_dtype(kwargs, self.dtype)))

    def rotate(self, *args, **kwargs) -> "Transform3d":
        return self.compose(Rotate(*args, device=self.device, **_dtype(kwargs, self.dtype)))

    def rotate_axis_angle(self, *args, **kwargs) -> "Transform3d":
        return self.compose(RotateAxisAngle(*args, device=self.device, **_dtype(kwargs, self.dtype)))

    def clone(self) -> "Transform3d":
        return wrap(self._matrix.clone())

    def to(self, device=None, copy: bool = False, dtype=None) -> "Transform3d":
        """As ``torch.Tensor.to``: ``self`` when nothing changes and not ``copy``."""
        device = self.device if device is None else torch.device(device)
        if not copy and (dtype is None or dtype == self.dtype) and device == self.device:
            return self
        return wrap(self._matrix.to(device=device, dtype=dtype or self.dtype, copy=copy))

    def cpu(self) -> "Transform3d":
        return self.to(torch.device("cpu"))

    def cuda(self) -> "Transform3d":
        return self.to(torch.device("cuda"))


def wrap(matrix: torch.Tensor) -> Transform3d:
    """A Transform3d over ``matrix (N, 4, 4)`` as it is: no check, no copy.
    How the drop-in hands out the poses it computed; not pytorch-kinematics
    API (whose constructor checks and copies)."""
    t = Transform3d.__new__(Transform3d)
    t._matrix, t.device, t.dtype = matrix, matrix.device, matrix.dtype
    return t


def _dtype(kwargs: dict, dtype) -> dict:
    """The composed factor defaults to the transform's dtype (pytorch-kinematics:
    float32 whatever the transform's, then cast in the product)."""
    kwargs.setdefault("dtype", dtype)
    return kwargs


def _coord(c, dtype, device, name) -> torch.Tensor:
    c = as_tensor(c, name, dtype, device)
    if c.dim() == 0:
        c = c.view(1)
    if c.dim() != 1:
        raise InvalidInputError(f"{name}: expected a scalar or a 1-D tensor, got shape {tuple(c.shape)}")
    return c


def _xyz(x, y, z, dtype, device, name: str, allow_singleton: bool = False) -> torch.Tensor:
    """pytorch-kinematics' ``_handle_input``: an ``(N, 3)`` tensor, or three
    scalars / 1-D tensors broadcast together (one, repeated, for Scale)."""
    if torch.is_tensor(x) and x.dim() == 2:
        if x.shape[1] != 3:
            raise InvalidInputError(f"{name}: expected a tensor of shape (N, 3), got {tuple(x.shape)}")
        if y is not None or z is not None:
            raise InvalidInputError(f"{name}: y and z must be None when x is (N, 3)")
        return x.to(dtype=dtype, device=device)
    if allow_singleton and y is None and z is None:
        y = z = x
    if y is None or z is None:
        raise InvalidInputError(f"{name}: give x, y and z, or one (N, 3) tensor")
    xyz = [_coord(c, dtype, device, f"{name}.{a}") for c, a in zip((x, y, z), "xyz")]
    n = max(c.shape[0] for c in xyz)
    if any(c.shape[0] not in (1, n) for c in xyz):
        raise InvalidInputError(f"{name}: sizes {[c.shape[0] for c in xyz]} do not broadcast")
    return torch.stack([c.expand(n) for c in xyz], 1)


class Translate(Transform3d):
    """Translations: ``Translate(xyz (N, 3))`` or ``Translate(x, y, z)``."""

    def __init__(self, x, y=None, z=None, dtype=torch.float32, device="cpu"):
        xyz = _xyz(x, y, z, dtype, device, "Translate")
        M = torch.eye(4, dtype=dtype, device=device).repeat(len(xyz), 1, 1)
        M[:, :3, 3] = xyz
        super().__init__(matrix=M)


class Scale(Transform3d):
    """Axis scalings: ``Scale(s)`` (uniform; scalar or ``(N,)``), ``Scale(xyz (N, 3))`` or ``Scale(x, y, z)``."""

    def __init__(self, x, y=None, z=None, dtype=torch.float32, device="cpu"):
        xyz = _xyz(x, y, z, dtype, device, "Scale", allow_singleton=True)
        M = torch.eye(4, dtype=dtype, device=device).repeat(len(xyz), 1, 1)
        M[:, [0, 1, 2], [0, 1, 2]] = xyz
        super().__init__(matrix=M)

    def _get_matrix_inverse(self) -> torch.Tensor:
        return torch.diag_embed(1.0 / torch.diagonal(self._matrix, dim1=1, dim2=2))


class Rotate(Transform3d):
    """Rotations: ``Rotate(R)`` with a matrix ``(3, 3)``/``(N, 3, 3)``, a ``w x y z``
    quaternion or ``XYZ`` Euler angles; a matrix further than
    ``orthogonal_tol`` from a rotation warns (as pytorch-kinematics)."""

    def __init__(self, R, dtype=torch.float32, device="cpu", orthogonal_tol: float = 1e-5):
        R = as_tensor(R, "R", dtype, device)
        is_matrix = R.ndim in (2, 3) and R.shape[-2:] == (3, 3)
        R = _rotation_matrix(R, "R").reshape(-1, 3, 3)
        if is_matrix and not torch.compiler.is_compiling():
            eye = torch.eye(3, dtype=R.dtype, device=R.device).expand_as(R)
            if not (torch.allclose(R @ R.transpose(1, 2), eye, atol=orthogonal_tol)
                    and torch.allclose(torch.det(R), torch.ones(len(R), dtype=R.dtype, device=R.device))):
                warnings.warn("R is not a valid rotation matrix")
        M = torch.eye(4, dtype=dtype, device=device).repeat(len(R), 1, 1)
        M[:, :3, :3] = R
        super().__init__(matrix=M)


class RotateAxisAngle(Rotate):
    """Rotations by ``angle`` (scalar or ``(N,)``; degrees unless ``degrees=False``)
    about ``axis`` ``"X"``, ``"Y"`` or ``"Z"``. dtype defaults to float64, as in
    pytorch-kinematics."""

    def __init__(self, angle, axis: str = "X", degrees: bool = True, dtype=torch.float64, device="cpu"):
        if not isinstance(axis, str) or axis.upper() not in ("X", "Y", "Z"):
            raise InvalidInputError(f"axis: expected one of 'X', 'Y', 'Z', got {axis!r}")
        angle = _coord(angle, dtype, device, "angle")
        if degrees:
            angle = angle / 180.0 * math.pi
        super().__init__(_axis_angle_rotation(axis.upper(), angle), dtype=dtype, device=device)
