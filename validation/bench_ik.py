"""The "ik" bench suite: batched IK (finite_screw.ik) vs pytorch-kinematics' PseudoInverseIK.

``finite-screw bench --suites ik [--robots panda,ur5] [--out results]``
writes ``benchmark_ik.md`` and ``benchmark_ik.json``.

Per robot (the serial chain from the root to its end effector): targets are
the end-effector poses (FK, float64) of configurations drawn uniformly
within the joint limits, so each is reachable. Both solvers get the same
targets, the same ``R`` starting configurations (``retry_configs`` shared by
every target), the same tolerances (1e-3 m, 1e-2 rad), the same iteration
cap, damping (``regularlization`` 1e-9, ``lm_damping`` 0.1) and ``lr`` 1,
and both stop a target at its first converged restart
(pytorch-kinematics: ``early_stopping_any_converged=True``). Everything else
is each solver's default: pytorch-kinematics stops a retry that has not
improved for 2 iterations and, after the loop, wraps and clamps to the
limits and runs 10 refinement iterations (so up to 60 steps); ours wraps or
clamps at every step. Two sizes:
``1`` (K single-target calls, one after the other) and ``1000`` targets in
one call.

Reported: success rate (targets with a converged restart, as each solver
reports it, and "verified": re-checked here with the float64 numpy FK and
the joint limits), median iterations (ours: the converged restart's steps;
pytorch-kinematics: its loop count for the call, the only count it keeps),
and time per solved target. "Verified" holds the limits to 1e-9: pytorch-kinematics
clamps to limits it rounded to float32 while parsing, so a solution of its at
a bound can lie ~1e-7 outside the file's limit and counts as unsolved
(measured: panda's joint 6 at 3.75250006 > 3.7525). Timings alternate the two solvers in repeats;
the ratio is the median of the per-repeat ratios (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ._io import write_text_atomic

DEFAULT_ROBOTS = ("panda", "ur5")
POS_TOL, ROT_TOL = 1e-3, 1e-2


def add_arguments(p: argparse.ArgumentParser) -> None:
    """This suite's options on ``finite-screw bench`` (beside --suites, --robots, --out)."""
    p.add_argument("--ik-restarts", type=int, default=8, help="ik suite: restarts per target (default 8)")
    p.add_argument("--ik-max-iterations", type=int, default=50, help="ik suite: iteration cap (default 50, "
                                                                     "pytorch-kinematics' default)")
    p.add_argument("--ik-singles", type=int, default=20, help="ik suite: single-target calls (default 20)")
    p.add_argument("--ik-batch", type=int, default=1000, help="ik suite: targets in the batched call (default 1000)")
    p.add_argument("--ik-repeats", type=int, default=3, help="ik suite: timed repeats per solver (default 3)")
    p.add_argument("--ik-seed", type=int, default=0, help="ik suite: random seed (default 0)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m finite_screw.validation.bench_ik", description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", default=None)
    p.add_argument("--out", default="results")
    add_arguments(p)
    return p


def _quiet_pk():
    """pytorch-kinematics' URDF parser prints every attribute it does not know."""
    import contextlib

    from pytorch_kinematics.urdf_parser_py.xml_reflection import core

    @contextlib.contextmanager
    def quiet():
        saved, core.on_error = core.on_error, (lambda message: None)
        try:
            yield
        finally:
            core.on_error = saved
    return quiet()


class _Case:
    """One robot's chains, targets and starts."""

    def __init__(self, name: str, restarts: int, n_targets: int, seed: int):
        import torch
        import pytorch_kinematics as pk

        import finite_screw.compat.pytorch_kinematics as fpk
        from finite_screw import robots

        path = robots.urdf_path(name)
        data = Path(path).read_bytes()
        self.name, self.end = name, robots.end_effector(name)
        if self.end is None:
            raise ValueError(f"robots: {name!r} has no default end effector")
        self.ours = fpk.build_serial_chain_from_urdf(data, self.end).to(dtype=torch.float64)
        with _quiet_pk(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.pk = pk.build_serial_chain_from_urdf(data, self.end).to(dtype=torch.float64)
        if self.ours.get_joint_parameter_names() != self.pk.get_joint_parameter_names():
            raise RuntimeError(f"{name}: the two serial chains have different joints")
        self.robot = self.ours.robot
        lo, hi = np.asarray(self.robot.lower), np.asarray(self.robot.upper)
        lo, hi = np.where(np.isfinite(lo), lo, -math.pi), np.where(np.isfinite(hi), hi, math.pi)
        rng = np.random.default_rng(seed)
        q_goal = lo + (hi - lo) * rng.random((n_targets, len(lo)))
        self.targets = self.robot.forward_kinematics(q_goal, [self.end], backend="numpy")[:, 0]
        self.starts = lo + (hi - lo) * rng.random((restarts, len(lo)))
        self.lo, self.hi = np.asarray(self.robot.lower), np.asarray(self.robot.upper)

    def verify(self, q_best: np.ndarray, claimed: np.ndarray, T: np.ndarray) -> np.ndarray:
        """Which claimed solutions really reach their target (float64 FK) within the limits."""
        from finite_screw.ik import pose_error

        Tq = self.robot.forward_kinematics(q_best, [self.end], backend="numpy")[:, 0]
        e = pose_error(Tq, T[:, :3, 3], T[:, :3, :3])
        ok = (np.linalg.norm(e[:, :3], axis=1) < POS_TOL) & (np.linalg.norm(e[:, 3:], axis=1) < ROT_TOL)
        inside = ((q_best >= self.lo - 1e-9) & (q_best <= self.hi + 1e-9)).all(1)
        return claimed & ok & inside


def _ours(case: _Case, T: np.ndarray, max_iterations: int):
    from finite_screw.ik import solve_ik

    t0 = time.perf_counter()
    r = solve_ik(case.robot, case.end, T, q_init=case.starts, max_iterations=max_iterations,
                 pos_tolerance=POS_TOL, rot_tolerance=ROT_TOL)
    dt = time.perf_counter() - t0
    best = r.best
    rows = np.arange(len(T))
    return dt, r.converged_any, r.q[rows, best], r.iterations[rows, best]


def _theirs(case: _Case, T: np.ndarray, max_iterations: int):
    import torch
    import pytorch_kinematics as pk

    ik = pk.PseudoInverseIK(case.pk, retry_configs=torch.as_tensor(case.starts), max_iterations=max_iterations,
                            pos_tolerance=POS_TOL, rot_tolerance=ROT_TOL, early_stopping_any_converged=True)
    t0 = time.perf_counter()
    sol = ik.solve(pk.Transform3d(matrix=torch.as_tensor(T)))
    dt = time.perf_counter() - t0
    conv = sol.converged.numpy()
    # Its best restart: a converged one with the smallest position error.
    score = sol.err_pos.numpy() + (~conv) * 1e30
    best = score.argmin(1)
    q = sol.solutions.numpy()[np.arange(len(T)), best]
    return dt, sol.converged_any.numpy(), q, np.full(len(T), int(sol.iterations))


def _run(case: _Case, solver, T_sets, max_iterations):
    """Each target set solved in its own call: (seconds, claimed, verified, iterations of verified)."""
    seconds, claimed, verified, iters = 0.0, [], [], []
    for T in T_sets:
        dt, conv, q, it = solver(case, T, max_iterations)
        seconds += dt
        ok = case.verify(q, conv, T)
        claimed.append(conv)
        verified.append(ok)
        iters.append(it[conv])
    return seconds, np.concatenate(claimed), np.concatenate(verified), np.concatenate(iters)


def _bench_robot(name: str, args) -> list[dict]:
    import torch

    torch.set_num_threads(max(1, torch.get_num_threads()))
    case = _Case(name, args.ik_restarts, max(args.ik_batch, args.ik_singles), args.ik_seed)
    rows = []
    sizes = (("1", [case.targets[k:k + 1] for k in range(args.ik_singles)]),
             (str(args.ik_batch), [case.targets[:args.ik_batch]]))
    for label, T_sets in sizes:
        # Warm-up (numba compilation, torch's first calls), untimed.
        for solver in (_ours, _theirs):
            solver(case, T_sets[0][:1], args.ik_max_iterations)
        results = {"ours": [], "pk": []}
        for _ in range(args.ik_repeats):
            for key, solver in (("ours", _ours), ("pk", _theirs)):
                results[key].append(_run(case, solver, T_sets, args.ik_max_iterations))
        n = sum(len(T) for T in T_sets)
        row = {"robot": name, "dof": case.ours.n_joints, "targets": label, "calls": len(T_sets), "problems": n,
               "restarts": args.ik_restarts, "max_iterations": args.ik_max_iterations}
        per_solved = {}
        for key, runs in results.items():
            sec = [r[0] for r in runs]
            claimed, verified, iters = runs[0][1], runs[0][2], runs[0][3]
            solved = max(int(verified.sum()), 1)
            per_solved[key] = [s / max(int(r[2].sum()), 1) for s, r in zip(sec, runs)]
            row[key] = {"success": float(claimed.mean()), "verified_success": float(verified.mean()),
                        "median_iterations": float(np.median(iters)) if len(iters) else None,
                        "seconds_median": float(np.median(sec)),
                        "seconds_per_solved_median": float(np.median(per_solved[key])), "solved": solved}
        ratios = [p / o for o, p in zip(per_solved["ours"], per_solved["pk"])]
        row["speedup_median"] = float(np.median(ratios))
        row["speedups"] = ratios
        rows.append(row)
        print(f"ik {name} targets={label}: ours {row['ours']['verified_success']:.3f} in "
              f"{row['ours']['seconds_per_solved_median'] * 1e3:.3f} ms/solved, pk {row['pk']['verified_success']:.3f}"
              f" in {row['pk']['seconds_per_solved_median'] * 1e3:.3f} ms/solved, x{row['speedup_median']:.1f}",
              flush=True)
    return rows


def _markdown(rows: list[dict], args) -> str:
    import platform

    import torch

    lines = [
        "# IK: finite_screw.ik vs pytorch-kinematics' PseudoInverseIK (CPU)",
        "",
        f"Generated by `finite-screw bench --suites ik` on {platform.machine()} ({platform.python_version()}, "
        f"torch {torch.__version__}, {torch.get_num_threads()} torch threads). Reachable targets (FK of random "
        f"configurations within the limits), {args.ik_restarts} shared starting configurations, tolerances "
        f"{POS_TOL} m / {ROT_TOL} rad, at most {args.ik_max_iterations} iterations, both stopping a target at its "
        "first converged restart, float64 both. Success: as the solver reports it / verified here with float64 FK "
        "and the joint limits. Iterations: ours per converged restart; pytorch-kinematics' is its loop count per "
        "call. Time per solved (verified) target, median of repeats; speed-up: median of per-repeat ratios.",
        "",
        "| robot | dof | targets | success ours | success pk | verified ours | verified pk | median it. ours "
        "| median it. pk | ms / solved ours | ms / solved pk | speed-up |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        o, p = r["ours"], r["pk"]
        it = lambda x: "-" if x is None else f"{x:g}"  # noqa: E731
        lines.append(
            f"| {r['robot']} | {r['dof']} | {r['targets']}{' x ' + str(r['calls']) + ' calls' if r['calls'] > 1 else ''}"
            f" | {o['success']:.3f} | {p['success']:.3f} | {o['verified_success']:.3f} | {p['verified_success']:.3f}"
            f" | {it(o['median_iterations'])} | {it(p['median_iterations'])}"
            f" | {o['seconds_per_solved_median'] * 1e3:.3f} | {p['seconds_per_solved_median'] * 1e3:.3f}"
            f" | {r['speedup_median']:.1f}x |")
    lines += ["", "Verified holds the file's limits to 1e-9; pytorch-kinematics clamps to float32-rounded limits, so "
              "a solution of its at a bound can be ~1e-7 outside and counts as unsolved.", "",
              "Target: success at least pytorch-kinematics', time per solved target >= 10x less.", ""]
    return "\n".join(lines)


def main(args=None) -> int:
    """``args``: the ``finite-screw bench`` Namespace, or a list of strings."""
    if args is None or isinstance(args, (list, tuple)):
        args = _parser().parse_args(args)
    for name, default in (("ik_restarts", 8), ("ik_max_iterations", 50), ("ik_singles", 20), ("ik_batch", 1000),
                          ("ik_repeats", 3), ("ik_seed", 0)):
        if getattr(args, name, None) is None:
            setattr(args, name, default)
    if min(args.ik_restarts, args.ik_singles, args.ik_batch, args.ik_repeats) < 1 or args.ik_max_iterations < 0:
        print("finite-screw bench: --ik-restarts, --ik-singles, --ik-batch and --ik-repeats must be >= 1",
              file=sys.stderr)
        return 2
    try:
        import pytorch_kinematics  # noqa: F401
        import torch  # noqa: F401
    except ImportError:
        print("finite-screw bench --suites ik needs torch and pytorch-kinematics: "
              "pip install 'finite-screw[validation]'", file=sys.stderr)
        return 2
    robots = [r.strip() for r in (getattr(args, "robots", None) or ",".join(DEFAULT_ROBOTS)).split(",") if r.strip()]
    rows = []
    for name in robots:
        rows += _bench_robot(name, args)
    out = Path(getattr(args, "out", "results"))
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "benchmark_ik.json", json.dumps({"rows": rows, "pos_tolerance": POS_TOL,
                                                             "rot_tolerance": ROT_TOL}, indent=1))
    write_text_atomic(out / "benchmark_ik.md", _markdown(rows, args))
    print(f"wrote {out / 'benchmark_ik.md'} and {out / 'benchmark_ik.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
