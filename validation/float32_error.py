"""The float32 error of the torch backend, on every example-robot-data robot.

    python -m finite_screw.validation.float32_error --out results [--robots panda,ur5] [--configs 1000]

For each robot (fixed base, and again with a floating base) the same
configurations are evaluated by ``TorchRobot``'s plain torch path (the torch
evaluator over the robot's Model, ``finite_screw/evaluators/torch.py``) in
float32 and in float64;
the float64 run gets the float32-rounded ``q``, so the difference is the
float32 evaluation's alone (the robot constants are built in float64 and
cast once). Reported per robot, as the maximum over configurations and
frames: the position error (m), the rotation error (rad, geodesic) and the
largest Jacobian entry error (``local_world_aligned``, at the registry's end
effector, or the last link). Configurations come from
``finite_screw.validation.sampling`` (uniform, limits and half-turn regimes).

Writes ``float32_error.json`` and ``float32_error.md`` into ``--out``
atomically (a temporary file, then a rename), with an environment block.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import warnings
from datetime import datetime, timezone
from pathlib import Path

from ._io import write_text_atomic

import numpy as np

#: The documented bound: every robot's float32 position error stays below it.
TARGET_M = 1e-5


def _rotation_error(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Geodesic angle of ``Ra^T Rb`` (robust near 0: from the skew part)."""
    D = np.swapaxes(Ra, -1, -2) @ Rb
    skew = np.stack([D[..., 2, 1] - D[..., 1, 2], D[..., 0, 2] - D[..., 2, 0], D[..., 1, 0] - D[..., 0, 1]], -1)
    cos = (np.trace(D, axis1=-2, axis2=-1) - 1) / 2
    return np.arctan2(np.linalg.norm(skew, axis=-1) / 2, cos)


def measure_robot(robot, frame: str, configs: int, seed: int) -> dict:
    """Max float32-vs-float64 errors of one Robot."""
    import torch

    from finite_screw.torch_backend import TorchRobot

    from .sampling import sample

    Q = sample(robot.joint_types, robot.lower, robot.upper, configs, seed).Q
    # fast=False: the plain torch evaluation in float32 (what runs on a GPU); the
    # CPU fast path computes in float64 and only rounds its result.
    t32 = TorchRobot(robot, dtype=torch.float32, device="cpu", fast=False)
    t64 = TorchRobot(robot, dtype=torch.float64, device="cpu", fast=False)
    q32 = torch.as_tensor(Q, dtype=torch.float32)
    q64 = q32.to(torch.float64)  # the same numbers: only the evaluation differs
    with torch.no_grad():
        T32 = t32.forward_kinematics(q32).double().numpy()
        T64 = t64.forward_kinematics(q64).numpy()
        J32 = t32.jacobian(q32, frame, "local_world_aligned").double().numpy()
        J64 = t64.jacobian(q64, frame, "local_world_aligned").numpy()
    pos = np.linalg.norm(T32[..., :3, 3] - T64[..., :3, 3], axis=-1)
    rot = _rotation_error(T32[..., :3, :3], T64[..., :3, :3])
    reach = np.linalg.norm(T64[..., :3, 3], axis=-1).max()
    return {
        "fk_position_m": float(pos.max()),
        "fk_rotation_rad": float(rot.max()),
        "jacobian": float(np.abs(J32 - J64).max()) if J64.size else 0.0,
        "reach_m": float(reach),
        "frames": len(robot.frame_names),
        "nq": robot.nq,
    }


def run(robots="all", configs: int = 1000, seed: int = 0, out=None, command=None) -> dict:
    """Measure every robot (or the comma-separated / listed ``robots``)."""
    from finite_screw import Robot
    from finite_screw import registry
    from finite_screw.errors import URDFError

    names = registry.names() if robots in ("all", None) else (
        robots.split(",") if isinstance(robots, str) else list(robots))
    started = time.perf_counter()
    rows, failures = [], []
    for name in names:
        path = registry.urdf_path(name)
        row = {"robot": name}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the parser's repair notes
                fixed = Robot.from_urdf(path)
                floating = Robot.from_urdf(path, floating_base=True)
        except URDFError as exc:
            failures.append({"robot": name, "error": str(exc)})
            continue
        frame = registry.end_effector(name) or fixed.frame_names[-1]
        row["frame"] = frame
        row["fixed_base"] = measure_robot(fixed, frame, configs, seed)
        row["floating_base"] = measure_robot(floating, frame, configs, seed)
        rows.append(row)
    runtime = time.perf_counter() - started
    worst = max((max(r["fixed_base"]["fk_position_m"], r["floating_base"]["fk_position_m"]) for r in rows),
                default=0.0)
    report = {
        "about": __doc__.split("\n\n")[2].replace("\n", " "),
        "target_m": TARGET_M,
        "worst_fk_position_m": worst,
        "within_target": worst <= TARGET_M,
        "environment": _environment(configs=configs, seed=seed, command=command, runtime_s=runtime),
        "robots": rows,
        "not_loaded": failures,
    }
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / "float32_error.json", json.dumps(report, indent=1) + "\n")
        write_text_atomic(out / "float32_error.md", _markdown(report))
    return report


def _environment(*, configs, seed, command, runtime_s) -> dict:
    from importlib.metadata import PackageNotFoundError, version

    def v(dist):
        try:
            return version(dist)
        except PackageNotFoundError:
            return "not installed"

    import torch

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "torch": torch.__version__,
        "finite-screw": v("finite-screw"),
        "platform": platform.platform(),
        "cpu_threads": torch.get_num_threads(),
        "device": "cpu",
        "dtypes": "float32 vs float64 (same float32-rounded q)",
        "configs_per_robot": configs,
        "seed": seed,
        "date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": command if command is not None else " ".join(sys.argv),
        "runtime_s": round(runtime_s, 2),
    }


def _markdown(report: dict) -> str:
    env = report["environment"]
    lines = [
        "# float32 error of the torch backend",
        "",
        report["about"],
        "",
        f"Worst position error over all robots: **{report['worst_fk_position_m']:.2e} m** "
        f"(target <= {report['target_m']:.0e} m: {'met' if report['within_target'] else 'NOT met'}).",
        "",
        "| robot | frames | reach (m) | position (m) | rotation (rad) | Jacobian | floating base: position (m) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in report["robots"]:
        a, b = r["fixed_base"], r["floating_base"]
        lines.append(f"| {r['robot']} | {a['frames']} | {a['reach_m']:.2f} | {a['fk_position_m']:.1e} | "
                     f"{a['fk_rotation_rad']:.1e} | {a['jacobian']:.1e} | {b['fk_position_m']:.1e} |")
    if report["not_loaded"]:
        lines += ["", "Not loaded (the URDF is not a tree): " +
                  ", ".join(f"{f['robot']}" for f in report["not_loaded"])]
    lines += ["", "## Environment", "", "```", json.dumps(env, indent=1), "```", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="float32_error", description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="all", help="'all' or comma-separated registry names")
    parser.add_argument("--configs", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results")
    args = parser.parse_args(argv)
    report = run(args.robots, args.configs, args.seed, args.out)
    print(f"{len(report['robots'])} robots, worst float32 position error "
          f"{report['worst_fk_position_m']:.2e} m -> {Path(args.out) / 'float32_error.md'}")
    return 0 if report["within_target"] else 1


if __name__ == "__main__":
    sys.exit(main())
