"""The "second-order" bench suite: J-dot, accelerations and Hessians vs Pinocchio's loop.

``finite-screw bench --suites second-order`` (or ``python -m
finite_screw.validation.bench_second_order``) times, per robot (default
panda) at batch 1e4 and the robot's deepest frame, one row per quantity:

- ``jacobian_time_variation`` (world): ours batched vs Pinocchio's
  computeJointJacobiansTimeVariation + getFrameJacobianTimeVariation per
  configuration;
- ``frame_acceleration`` (world, spatial): vs forwardKinematics(q, v, a) +
  getFrameAcceleration;
- ``frame_acceleration classical`` (local_world_aligned): vs
  forwardKinematics(q, v, a) + getFrameClassicalAcceleration;
- ``kinematic_hessian`` (world): vs computeJointJacobians +
  computeJointKinematicHessians + getFrameKinematicHessian.

Each Pinocchio loop (``PinocchioSecondOrder.native_loops``, the adapter's)
writes into a preallocated array, as ours returns one.
The pairs run back to back in alternating repeats (``bench.pair``); a row
quotes the median of the per-repeat ratios (Pinocchio's time over ours).
Targets (the issue): at least 3x for ``jacobian_time_variation`` and
``frame_acceleration``; the others are reported without a target. Writes
``results/benchmark_second_order.{md,json}`` atomically.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from ._io import write_text_atomic
from .bench import MIN_REPEATS, pair

__all__ = ["add_arguments", "main", "run"]

DEFAULT_ROBOTS = ("panda",)
BATCH = 10_000
TARGET = 3.0
#: quantity -> (reference, classical, target or None)
ROWS = {
    "jacobian_time_variation": ("world", False, TARGET),
    "frame_acceleration": ("world", False, TARGET),
    "frame_acceleration classical": ("local_world_aligned", True, None),
    "kinematic_hessian": ("world", False, None),
}


def _deepest_frame(robot) -> str:
    depth = robot.model.ancestors[robot.model.frame_node].sum(axis=1)
    return robot.frame_names[int(np.argmax(depth))]


def run(robots=DEFAULT_ROBOTS, batch: int = BATCH, repeats: int = MIN_REPEATS, seed: int = 0,
        progress=print) -> dict:
    from finite_screw import registry
    from finite_screw.settings import get_backend

    from .adapters.pinocchio_peer import PinocchioSecondOrder
    from .sampling import sample

    rows = []
    for name in robots:
        # Followers independent: Pinocchio's Hessian has no mimic model, and its loop then
        # times exactly the joints we time.
        robot = registry.load(name, mimic=False)
        frame = _deepest_frame(robot)
        peer = PinocchioSecondOrder(registry.urdf_path(name), robot)
        rng = np.random.default_rng(seed)
        Q = sample(list(robot.joint_types), robot.lower, robot.upper, batch, seed).Q
        V, A = rng.standard_normal((2, batch, robot.nv))
        Qp = np.array([peer.q(q) for q in Q])
        Vp, Ap = V @ peer.E.T, A @ peer.E.T
        loops = peer.native_loops(Qp, Vp, Ap, frame)
        for quantity, (ref, classical, need) in ROWS.items():
            if quantity.startswith("jacobian"):
                ours = lambda: robot.jacobian_time_variation(Q, V, frame, ref)  # noqa: E731
            elif quantity.startswith("frame"):
                ours = lambda: robot.frame_acceleration(Q, V, A, frame, ref, classical)  # noqa: E731
            else:
                ours = lambda: robot.kinematic_hessian(Q, frame, ref)  # noqa: E731
            p = pair(ours, batch, loops[quantity], batch, repeats)
            row = dict(robot=name, frame=frame, quantity=quantity, reference=ref, batch=batch,
                       ours_s=p["a_s"], pinocchio_s=p["b_s"], ratio=p["ratio"], repeats=p["repeats"],
                       target=need, status=("PASS" if p["ratio"] >= need else "MISS") if need else "info")
            rows.append(row)
            if progress:
                progress(f"  {row['status']:4s} {name} {quantity} ({ref}) batch {batch}: ours "
                         f"{row['ours_s'] * 1e6:.2f} us/config, Pinocchio {row['pinocchio_s'] * 1e6:.2f} us/config, "
                         f"ratio {row['ratio']:.2f}" + (f" (target >= {need:g})" if need else ""))
    return dict(rows=rows, backend=get_backend(), batch=batch, environment=_environment())


def _environment() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    def v(dist):
        try:
            return version(dist)
        except PackageNotFoundError:
            return None

    return {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
            "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
            "numpy": v("numpy"), "numba": v("numba"), "pin": v("pin"),
            "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def markdown(report: dict) -> str:
    lines = ["# Second-order kinematics: finite-screw vs Pinocchio's per-configuration loop", "",
             f"Batch {report['batch']}, backend {report['backend']}, the robot's deepest frame; pairs in "
             "alternating repeats, ratio = median over repeats of Pinocchio's time / ours (> 1: we are "
             "faster). Generated by `finite-screw bench --suites second-order`.", "",
             "| robot | quantity | reference | ours (us/config) | Pinocchio (us/config) | ratio | target | status |",
             "|---|---|---|---|---|---|---|---|"]
    for r in report["rows"]:
        lines.append(f"| {r['robot']} | {r['quantity']} | {r['reference']} | {r['ours_s'] * 1e6:.3f} | "
                     f"{r['pinocchio_s'] * 1e6:.3f} | {r['ratio']:.2f} | "
                     f"{'>= %g' % r['target'] if r['target'] else ''} | {r['status']} |")
    env = report["environment"]
    lines += ["", f"Machine: {env['machine']}, {env['cpus']} CPUs, load average {env['load_average']}; "
              f"numpy {env['numpy']}, numba {env['numba']}, pin {env['pin']}; {env['time']}."]
    return "\n".join(lines) + "\n"


def write(report: dict, out) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {"json": out / "benchmark_second_order.json", "md": out / "benchmark_second_order.md"}
    write_text_atomic(files["json"], json.dumps(report, indent=1) + "\n")
    write_text_atomic(files["md"], markdown(report))
    return files


def add_arguments(p: argparse.ArgumentParser) -> None:
    """This suite's options on ``finite-screw bench`` (beside --suites, --robots, --out)."""
    p.add_argument("--second-order-batch", type=int, default=None,
                   help=f"second-order suite: the batch size (default {BATCH})")
    p.add_argument("--second-order-repeats", type=int, default=None,
                   help=f"second-order suite: repeats per pair, at least (default {MIN_REPEATS})")


def main(args=None) -> int:
    """``args``: the ``finite-screw bench`` Namespace, or a list of strings."""
    if args is None or isinstance(args, (list, tuple)):
        p = argparse.ArgumentParser(prog="python -m finite_screw.validation.bench_second_order",
                                    description=__doc__.split("\n\n")[0])
        p.add_argument("--robots", default=None)
        p.add_argument("--out", default="results")
        add_arguments(p)
        args = p.parse_args(args)
    robots = tuple(r.strip() for r in (getattr(args, "robots", None) or ",".join(DEFAULT_ROBOTS)).split(",")
                   if r.strip())
    batch = getattr(args, "second_order_batch", None) or BATCH
    repeats = getattr(args, "second_order_repeats", None) or MIN_REPEATS
    if batch < 1 or repeats < 1 or not robots:
        print(f"second-order bench: batch and repeats must be >= 1 (got {batch}, {repeats})", file=sys.stderr)
        return 2
    report = run(robots, batch, repeats)
    files = write(report, getattr(args, "out", None) or "results")
    print("  wrote " + ", ".join(str(f) for f in files.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
