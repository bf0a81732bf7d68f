"""pytorch-kinematics' IK API (``PseudoInverseIK``, ``IKSolution``) over :mod:`finite_screw.ik`.

``PseudoInverseIK(serial_chain, ...)`` takes pytorch-kinematics' constructor
arguments; ``solve(target_poses)`` returns an :class:`IKSolution` with its
fields (``solutions (M, R, dof)``, ``converged``, ``converged_pos``,
``converged_rot``, ``err_pos``, ``err_rot`` ``(M, R)``, ``converged_any``,
``converged_pos_any``, ``converged_rot_any`` ``(M,)``, ``iterations``),
tensors of the chain's dtype and device. Targets are poses of the end frame
in the serial chain's root frame.

The step is pytorch-kinematics' damped least squares with its
Levenberg-Marquardt damping (``regularlization`` is ``lambda``,
``lm_damping`` is ``mu``; :mod:`finite_screw.ik` gives the formula). Where it
differs: joint limits are respected at every step (a revolute joint past a
bound is shifted by 2 pi where that lands inside its range, else clamped)
instead of by a wrap-and-refine pass after the solve; a retry stops when it converges (its
solution is the converged ``q``, as pytorch-kinematics' "sticky"
convergence) and a problem stops when ``early_stopping_any_converged`` and
one retry converged; ``early_stopping_no_improvement`` stops a retry whose
error has not improved for ``early_stopping_no_improvement_patience``
iterations. On the CPU the solve runs in numpy on the compiled Jacobians
(float64, cast at the end); elsewhere in torch on the chain's device.
``line_search`` is not supported (InvalidInputError); ``debug`` is ignored.

Beyond pytorch-kinematics (which refuses trees and several end frames,
issue #23): ``PseudoInverseIK(chain, frames=[...], ...)`` takes a tree
``Chain`` (or a serial one) and ``K`` frame names; ``solve`` then takes
``(M, K, 4, 4)`` poses or ``(M, K, 3)`` positions (a tensor, or a
``Transform3d`` of ``M * K`` matrices, frame-major within a target), and
``fixed=[joint names]`` holds joints at their retry values
(:func:`finite_screw.ik.solve_ik` for the step on several frames).
"""

from __future__ import annotations

from ... import ik as _ik
from ...errors import InvalidInputError
from ...torch_backend import torch
from .chain import Chain, SerialChain
from .transforms.transform3d import Transform3d

__all__ = ["BacktrackingLineSearch", "IKSolution", "InverseKinematics", "LineSearch", "PseudoInverseIK",
           "PseudoInverseIKWithSVD", "delta_pose", "gaussian_around_config"]


class IKSolution:
    """pytorch-kinematics' solution record (see the module docstring)."""

    def __init__(self, dof, num_problems, num_retries, pos_tolerance, rot_tolerance, device="cpu", dtype=None):
        self.iterations = 0
        self.device, self.dtype = device, dtype
        self.num_problems, self.num_retries, self.dof = num_problems, num_retries, dof
        self.pos_tolerance, self.rot_tolerance = pos_tolerance, rot_tolerance
        M, R = num_problems, num_retries
        self.solutions = torch.zeros((M, R, dof), device=device, dtype=dtype)
        self.remaining = torch.ones(M, dtype=torch.bool, device=device)
        self.err_pos = torch.zeros((M, R), device=device, dtype=dtype)
        self.err_rot = torch.zeros_like(self.err_pos)
        self.converged_pos = torch.zeros((M, R), dtype=torch.bool, device=device)
        self.converged_rot = torch.zeros_like(self.converged_pos)
        self.converged = torch.zeros_like(self.converged_pos)
        self.converged_pos_any = torch.zeros_like(self.remaining)
        self.converged_rot_any = torch.zeros_like(self.remaining)
        self.converged_any = torch.zeros_like(self.remaining)

    def _fill(self, result: _ik.IKResult) -> "IKSolution":
        kw = dict(device=self.device)

        def t(x, dtype=None):
            x = torch.as_tensor(x) if not torch.is_tensor(x) else x
            return x.to(dtype=dtype or x.dtype, **kw)

        self.solutions = t(result.q, self.dtype)
        self.err_pos, self.err_rot = t(result.err_pos, self.dtype), t(result.err_rot, self.dtype)
        self.converged_pos, self.converged_rot = t(result.converged_pos), t(result.converged_rot)
        self.converged = t(result.converged)
        self.converged_pos_any = self.converged_pos.any(1)
        self.converged_rot_any = self.converged_rot.any(1)
        self.converged_any = self.converged.any(1)
        self.remaining = torch.zeros_like(self.converged_any)
        self.iterations = int(t(result.iterations).max()) if self.solutions.numel() else 0
        return self


def gaussian_around_config(config: torch.Tensor, std: float):
    """A ``config_sampling_method``: ``config + std * N(0, 1)`` per sample."""
    def config_sampling_method(num_configs):
        return torch.randn(num_configs, config.shape[0], dtype=config.dtype, device=config.device) * std + config
    return config_sampling_method


class LineSearch:
    """Accepted for pytorch-kinematics' names; the drop-in's solver takes fixed ``lr`` steps."""


class BacktrackingLineSearch(LineSearch):
    def __init__(self, max_lr=1.0, decrease_factor=0.5, max_iterations=5, sufficient_decrease=0.01):
        self.max_lr, self.decrease_factor = max_lr, decrease_factor
        self.max_iterations, self.sufficient_decrease = max_iterations, sufficient_decrease


class InverseKinematics:
    """pytorch-kinematics' IK base: the constructor and the initial configurations."""

    def __init__(self, serial_chain: SerialChain, pos_tolerance: float = 1e-3, rot_tolerance: float = 1e-2,
                 retry_configs=None, num_retries=None, joint_limits=None, config_sampling_method="uniform",
                 max_iterations: int = 50, lr: float = 1.0, line_search=None, regularlization: float = 1e-9,
                 lm_damping: float = 0.1, position_weight: float = 1.0, orientation_weight: float = 1.0,
                 debug=False, early_stopping_any_converged=False, early_stopping_no_improvement="any",
                 early_stopping_no_improvement_patience=2, enforce_joint_limits: bool = True,
                 num_limit_refinement_iterations: int = 10, clamp_to_limits: bool = False, frames=None,
                 fixed=None):
        if not isinstance(serial_chain, Chain) or (frames is None and not isinstance(serial_chain, SerialChain)):
            hint = "; frames: a tree chain needs the frames to solve for" if isinstance(serial_chain, Chain) else ""
            raise InvalidInputError(f"serial_chain: expected a SerialChain, or a Chain with frames=[...], "
                                    f"got {type(serial_chain).__name__}{hint}")
        if frames is not None and (isinstance(frames, str) or not len(frames)):
            raise InvalidInputError(f"frames: expected a non-empty sequence of frame names, got {frames!r}")
        self.frames = None if frames is None else list(frames)
        self.fixed = fixed
        if line_search is not None:
            raise InvalidInputError("line_search: not supported by the drop-in (fixed lr steps)")
        self.chain = serial_chain
        self.dtype, self.device = serial_chain.dtype, serial_chain.device
        self.dof = serial_chain.n_joints
        self.debug = debug
        self.pos_tolerance, self.rot_tolerance = pos_tolerance, rot_tolerance
        self.max_iterations, self.lr = max_iterations, lr
        self.line_search = None
        self.regularlization, self.lm_damping = regularlization, lm_damping
        self.position_weight, self.orientation_weight = position_weight, orientation_weight
        self.early_stopping_any_converged = early_stopping_any_converged
        self.early_stopping_no_improvement = early_stopping_no_improvement
        self.early_stopping_no_improvement_patience = early_stopping_no_improvement_patience
        self.enforce_joint_limits, self.clamp_to_limits = enforce_joint_limits, clamp_to_limits
        self.num_limit_refinement_iterations = num_limit_refinement_iterations
        self.config_sampling_method = config_sampling_method
        self.joint_limits = joint_limits
        if joint_limits is not None:
            jl = torch.as_tensor(joint_limits)
            if jl.shape != (self.dof, 2):
                raise InvalidInputError(f"joint_limits: expected shape ({self.dof}, 2), got {tuple(jl.shape)}")
            self.joint_limits = jl.to(dtype=self.dtype, device=self.device)
        if retry_configs is None and num_retries is None:
            raise InvalidInputError("retry_configs, num_retries: give one of them")
        if retry_configs is None:
            self.initial_config = self.sample_configs(num_retries)
        else:
            rc = torch.as_tensor(retry_configs)
            if rc.ndim < 2 or rc.shape[-1] != self.dof:
                raise InvalidInputError(f"retry_configs: expected shape (R, {self.dof}) or (M, R, {self.dof}), "
                                        f"got {tuple(rc.shape)}")
            if not bool(torch.isfinite(rc).all()):
                raise InvalidInputError("retry_configs: non-finite entries (NaN or inf)")
            self.initial_config = rc.to(dtype=self.dtype, device=self.device)
        self.num_retries = self.initial_config.shape[-2]

    def clear(self):
        pass

    def sample_configs(self, num_configs: int) -> torch.Tensor:
        if self.config_sampling_method == "uniform":
            if self.joint_limits is None:
                raise InvalidInputError("joint_limits: needed when config_sampling_method is 'uniform'")
            lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
            return torch.rand(num_configs, self.dof, dtype=self.dtype, device=self.device) * (hi - lo) + lo
        if self.config_sampling_method == "gaussian":
            return torch.randn(num_configs, self.dof, dtype=self.dtype, device=self.device)
        if callable(self.config_sampling_method):
            return torch.as_tensor(self.config_sampling_method(num_configs)).to(dtype=self.dtype, device=self.device)
        raise InvalidInputError(f"config_sampling_method: expected 'uniform', 'gaussian' or a callable, "
                                f"got {self.config_sampling_method!r}")

    def solve(self, target_poses: Transform3d) -> IKSolution:
        raise NotImplementedError


class PseudoInverseIK(InverseKinematics):
    """pytorch-kinematics' damped least-squares IK (module docstring)."""

    def __init__(self, *args, use_compile: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.use_compile = use_compile  # accepted; the CPU path is compiled already (numba)

    def _initial_configs(self, M: int) -> torch.Tensor:
        q, R, dof = self.initial_config, self.num_retries, self.dof
        if q.numel() == M * R * dof:
            return q.reshape(M, R, dof)
        if q.numel() == R * dof:
            return q.reshape(1, R, dof).expand(M, R, dof)
        raise InvalidInputError(f"target_poses: {M} targets do not match retry_configs of shape "
                                f"{tuple(q.shape)} (expected ({R}, {dof}) or ({M}, {R}, {dof}))")

    def _solve_frames(self, target_poses, options) -> IKSolution:
        """``K`` frames: ``(M, K, 4, 4)`` / ``(M, K, 3)`` targets (module docstring)."""
        K = len(self.frames)
        m = target_poses.get_matrix() if isinstance(target_poses, Transform3d) else target_poses
        if not torch.is_tensor(m):
            raise InvalidInputError(f"target_poses: expected a Transform3d or a tensor, got {type(m).__name__}")
        if isinstance(target_poses, Transform3d) or (m.ndim == 3 and m.shape[1:] == (4, 4)):
            if m.shape[0] % K:
                raise InvalidInputError(f"target_poses: {m.shape[0]} matrices are not a multiple of {K} frames")
            m = m.reshape(-1, K, 4, 4)
        x = m.detach().to("cpu", torch.float64).numpy()
        T, _ = _ik.check_frame_targets(x, K, False, "target_poses")
        return self._run(self.frames, T, options)

    def solve(self, target_poses: Transform3d) -> IKSolution:
        """Solve for every target pose ``(M, 4, 4)`` (a ``Transform3d``, or a
        tensor); with ``frames``, ``(M, K, 4, 4)`` or ``(M, K, 3)`` targets."""
        if self.frames is not None:
            return self._solve_frames(target_poses, self._options())
        m = target_poses.get_matrix() if isinstance(target_poses, Transform3d) else target_poses
        if not torch.is_tensor(m):
            raise InvalidInputError(f"target_poses: expected a Transform3d, got {type(target_poses).__name__}")
        m = m.reshape(-1, 4, 4) if m.shape[-2:] == (4, 4) else m
        if m.ndim != 3 or m.shape[1:] != (4, 4):
            raise InvalidInputError(f"target_poses: expected (M, 4, 4) matrices, got {tuple(m.shape)}")
        T = _ik.check_targets(m.detach().to("cpu", torch.float64).numpy(), "target_poses")
        return self._run(self.chain._end, T, self._options())

    def _run(self, frames, T, options: dict) -> IKSolution:
        """Solve for the checked targets ``T`` of ``frames`` from this solver's
        initial configurations: on the CPU the compiled solver, elsewhere the torch one."""
        M = len(T)
        q0 = self._initial_configs(M)
        chain = self.chain
        if torch.device(self.device).type == "cpu":
            result = _ik.solve_ik(chain.robot, frames, T, q_init=q0.detach().to(torch.float64).numpy(),
                                  fixed=self.fixed, **options)
        else:
            result = _ik.solve_ik_torch(chain._torch, frames, torch.as_tensor(T), q_init=q0, fixed=self.fixed,
                                        **options)
        sol = IKSolution(self.dof, M, self.num_retries, self.pos_tolerance, self.rot_tolerance,
                         device=self.device, dtype=self.dtype)
        return sol._fill(result)

    def _options(self) -> dict:
        return dict(
            max_iterations=int(self.max_iterations), pos_tolerance=float(self.pos_tolerance),
            rot_tolerance=float(self.rot_tolerance), damping=float(self.regularlization),
            lm_damping=float(self.lm_damping), lr=float(self.lr), position_weight=float(self.position_weight),
            orientation_weight=float(self.orientation_weight),
            stop_at_first=bool(self.early_stopping_any_converged),
            patience=(None if self.early_stopping_no_improvement is None
                      else int(self.early_stopping_no_improvement_patience)),
            respect_limits=bool(self.enforce_joint_limits or self.clamp_to_limits))


#: pytorch-kinematics' SVD variant solves the same step; here it is the same solver.
PseudoInverseIKWithSVD = PseudoInverseIK


def delta_pose(m: torch.Tensor, target_pos, target_wxyz, out=None):
    """pytorch-kinematics' pose error of poses ``m (N, M, 4, 4)`` to targets
    ``target_pos (N, 3)``, ``target_wxyz (N, 4)``: ``(dx (N*M, 6, 1), pos_diff
    (N*M, 3, 1), rot_diff (N*M, 3, 1))``, the rotation as the rotation vector
    of ``target * current^-1`` (world axes)."""
    from .transforms.rotation_conversions import quaternion_to_matrix

    if not torch.is_tensor(m) or m.ndim != 4 or m.shape[-2:] != (4, 4):
        raise InvalidInputError(f"m: expected shape (N, M, 4, 4), got {tuple(getattr(m, 'shape', ()))}")
    N, M = m.shape[:2]
    pos = (target_pos.unsqueeze(1) - m[:, :, :3, 3]).reshape(-1, 3, 1)
    R_t = quaternion_to_matrix(target_wxyz).unsqueeze(1).expand(N, M, 3, 3)
    rot = _ik.rotation_vector_torch(R_t @ m[:, :, :3, :3].transpose(-1, -2)).reshape(-1, 3, 1)
    dx = torch.cat([pos, rot], 1)
    if out is not None:
        out.copy_(dx)
        dx = out
    return dx, pos, rot
