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

Tree rows (``--ik-trees``, issue #23; docs/ik.md): several frames at once against Pinocchio's damped
least-squares loop (``PinocchioAdapter.dls_ik``, the frames stacked) at the same targets, per-target
starts, tolerances and iteration cap: talos_reduced with a floating base (both soles and both gripper
bases as full poses), allegro_right (its four fingertips as positions; 8 restarts and one start),
panda with panda_joint1 held. pytorch-kinematics cannot express them (a recorded "not expressible").
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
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
    p.add_argument("--ik-trees", default=None, help="ik suite: tree rows vs Pinocchio's DLS loop, comma-separated "
                                                   "(default talos_reduced,allegro_right,panda; 'none' for none)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m finite_screw.validation.bench_ik", description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", default=None)
    p.add_argument("--out", default="results")
    add_arguments(p)
    return p


class _Case:
    """One robot's chains, targets and starts."""

    def __init__(self, name: str, restarts: int, n_targets: int, seed: int):
        import torch

        import finite_screw.compat.pytorch_kinematics as fpk
        from finite_screw import registry

        from .adapters.pytorch_kinematics_peer import serial_chain_from_urdf

        path = registry.urdf_path(name)
        data = Path(path).read_bytes()
        self.name, self.end = name, registry.end_effector(name)
        if self.end is None:
            raise ValueError(f"robots: {name!r} has no default end effector")
        self.ours = fpk.build_serial_chain_from_urdf(data, self.end).to(dtype=torch.float64)
        self.pk = serial_chain_from_urdf(data, self.end)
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
    from .adapters.pytorch_kinematics_peer import pseudo_inverse_ik

    solve = pseudo_inverse_ik(case.pk, case.starts, max_iterations=max_iterations, pos_tolerance=POS_TOL,
                              rot_tolerance=ROT_TOL)
    t0 = time.perf_counter()
    converged_any, conv, err_pos, solutions, iterations = solve(T)
    dt = time.perf_counter() - t0
    # Its best restart: a converged one with the smallest position error.
    score = err_pos + (~conv) * 1e30
    best = score.argmin(1)
    q = solutions[np.arange(len(T)), best]
    return dt, converged_any, q, np.full(len(T), iterations)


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


# ---------------------------------------------------------------------------
# Trees (issue #23): several frames at once, against Pinocchio's damped least-squares loop
# ---------------------------------------------------------------------------

#: robot -> (floating_base, frames, "pose"/"position", targets, restart counts, iteration cap, our options).
#: Our options: several stacked full poses want a constant damping (measured on talos: lm_damping 0.1 stops
#: at 0.78 success, 0 with damping 1e-4 reaches 0.99); the fingertips' positions converge with the defaults,
#: and from one start limits_first lifts allegro 0.89 -> 0.90 (it costs talos: 0.99 -> 0.95); patience 20
#: stops the restarts stuck in a local minimum early (measured: the same 0.90, 3x fewer iterations; on talos
#: patience 10 keeps 0.99 at 15% less CPU time).
#: A held joint (panda): targets from configurations with it at its held value, starts with it there too.
TREE_CASES = {
    "talos_reduced": (True, ("left_sole_link", "right_sole_link", "gripper_left_base_link", "gripper_right_base_link"),
                      "pose", 100, (8,), 300, dict(damping=1e-4, lm_damping=0.0, patience=10)),
    "allegro_right": (False, ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"), "position", 200,
                      (8, 1), 300, dict(limits_first=True, patience=20)),
    "panda": (False, ("panda_hand",), "pose", 100, (8,), 300, dict(fixed=("panda_joint1",))),
}
HELD_VALUE = 0.3  # rad: panda_joint1's held value in the panda row
PIN_DAMPING = 1e-4  # the Pinocchio loop's damping (its documentation's loop, its damping argument)


def _tree_q(robot, n: int, rng, base: bool) -> np.ndarray:
    """1-DoF joints uniform within the limits; a floating base at a random position in [-1, 1]^3 and a uniform
    random orientation (targets), or at neutral (starts: the step carries it to wherever the targets are)."""
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    lo, hi = np.where(np.isfinite(lo), lo, -math.pi), np.where(np.isfinite(hi), hi, math.pi)
    q = lo + (hi - lo) * rng.random((n, robot.nq))
    for j in robot.joints:
        if j.type == "floating":
            u = rng.normal(size=(n, 4))
            pose = np.concatenate([rng.uniform(-1, 1, (n, 3)), u / np.linalg.norm(u, axis=1, keepdims=True)], 1)
            q[:, j.q_slice] = pose if base else np.asarray(robot.neutral)[j.q_slice]
    return q


def _tree_verify(robot, frames, targets, q, claimed) -> np.ndarray:
    """Claimed solutions that reach every frame's target (float64 numpy FK) inside the 1-DoF limits."""
    from finite_screw.ik import pose_error

    T = robot.forward_kinematics(q, list(frames), backend="numpy")
    ok = np.ones(len(q), bool)
    for k in range(len(frames)):
        if targets.shape[-1] == 3:
            ok &= np.linalg.norm(T[:, k, :3, 3] - targets[:, k], axis=1) < POS_TOL
        else:
            e = pose_error(T[:, k], targets[:, k, :3, 3], targets[:, k, :3, :3])
            ok &= (np.linalg.norm(e[:, :3], axis=1) < POS_TOL) & (np.linalg.norm(e[:, 3:], axis=1) < ROT_TOL)
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    return claimed & ok & ((q >= lo - 1e-9) & (q <= hi + 1e-9)).all(1)


def _bench_tree(name: str, args) -> list[dict]:
    from finite_screw import robots
    from finite_screw.ik import solve_ik

    from .adapters.pinocchio_peer import PinocchioAdapter

    floating, frames, kind, n, restart_counts, cap, options = TREE_CASES[name]
    robot = robots.load(name, floating_base=floating)
    peer = PinocchioAdapter(robots.urdf_path(name), mimic=True, joint_names=robot.joint_names, floating_base=floating)
    rng = np.random.default_rng(args.ik_seed)
    fixed = tuple(options.get("fixed", ()))
    held = [j.q_index for j in robot.joints if j.name in fixed]
    q_goal = _tree_q(robot, n, rng, True)
    q_goal[:, held] = HELD_VALUE
    T = robot.forward_kinematics(q_goal, list(frames), backend="numpy")
    targets = T if kind == "pose" else T[:, :, :3, 3]
    rows = []
    for R in restart_counts:
        starts = _tree_q(robot, n * R, rng, False).reshape(n, R, robot.nq)  # per target, shared by both solvers
        starts[..., held] = HELD_VALUE
        solve_ik(robot, frames, targets[:1], q_init=starts[:1], max_iterations=2, **options)  # warm-up (numba)
        runs = {"ours": [], "pinocchio": []}
        for _ in range(args.ik_repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            r = solve_ik(robot, frames, targets, q_init=starts, max_iterations=cap, pos_tolerance=POS_TOL,
                         rot_tolerance=ROT_TOL, **options)
            dt, cpu = time.perf_counter() - t0, time.process_time() - c0
            best = r.best
            q = r.q[np.arange(n), best]
            runs["ours"].append((dt, r.converged_any, q, r.iterations[np.arange(n), best], cpu))
            t0, c0 = time.perf_counter(), time.process_time()
            conv, q_pin, it_pin = peer.dls_ik(frames, targets, starts, max_iterations=cap, pos_tolerance=POS_TOL,
                                              rot_tolerance=ROT_TOL, damping=PIN_DAMPING, fixed=fixed)
            dt, cpu = time.perf_counter() - t0, time.process_time() - c0
            first = np.where(conv.any(1), conv.argmax(1), 0)
            runs["pinocchio"].append((dt, conv.any(1), q_pin[np.arange(n), first], it_pin[np.arange(n), first], cpu))
        row = {"robot": name, "floating_base": floating, "frames": list(frames), "kind": kind, "targets": n,
               "fixed": list(fixed), "held_exactly": bool((runs["ours"][0][2][:, held] == HELD_VALUE).all()),
               "restarts": R, "max_iterations": cap, "our_options": options, "pinocchio_damping": PIN_DAMPING}
        per_solved = {}
        for key, rs in runs.items():
            dt, claimed, q, its, _ = rs[0]
            ok = _tree_verify(robot, frames, targets, q, claimed) & (q[:, held] == HELD_VALUE).all(1)
            sec = [x[0] for x in rs]
            per_solved[key] = [s / max(int(ok.sum()), 1) for s in sec]
            row[key] = {"success": float(claimed.mean()), "verified_success": float(ok.mean()),
                        "median_iterations": float(np.median(its[ok])) if ok.any() else None,
                        "seconds_median": float(np.median(sec)),
                        "cpu_seconds_median": float(np.median([x[4] for x in rs])),
                        "seconds_per_solved_median": float(np.median(per_solved[key]))}
        ratios = [p / o for o, p in zip(per_solved["ours"], per_solved["pinocchio"])]
        row["speedup_median"], row["speedups"] = float(np.median(ratios)), ratios
        # CPU time too: on a shared machine it varies less than the wall clock (per solved target, as above).
        row["cpu_speedup_median"] = float(np.median(
            [(p[4] / max(row["pinocchio"]["verified_success"], 1e-12)) / (o[4] / max(row["ours"]["verified_success"],
                                                                                       1e-12))
             for o, p in zip(runs["ours"], runs["pinocchio"])]))
        row["pytorch_kinematics"] = ("not expressible: its PseudoInverseIK takes a SerialChain and one end frame "
                                     "(no trees, no several frames, no floating base)")
        rows.append(row)
        print(f"ik tree {name} R={R}: ours {row['ours']['verified_success']:.3f} in "
              f"{row['ours']['seconds_median']:.3f} s, pinocchio loop {row['pinocchio']['verified_success']:.3f} in "
              f"{row['pinocchio']['seconds_median']:.3f} s, x{row['speedup_median']:.1f} "
              f"(CPU time x{row['cpu_speedup_median']:.1f})", flush=True)
    return rows


def _tree_markdown(rows: list[dict]) -> list[str]:
    if not rows:
        return []
    lines = [
        "## Trees: several frames at once, vs Pinocchio's damped least-squares loop",
        "",
        "Pinocchio: the loop of its documentation (log6 error, -Jlog6 J rows, v = -J^T (J J^T + damping I)^-1 e, "
        "integrate), the frames' rows stacked, 1-DoF joints clamped to their limits, restarts one after the other "
        "stopping at the first converged one (`PinocchioAdapter.dls_ik`). Both get the same targets (FK of random "
        "configurations; a floating base at a random pose), the same per-target starts (a floating base at "
        "neutral), tolerances and iteration cap. Verified: every frame re-checked with float64 FK and the joint "
        "limits. Time per verified solved target, median of repeats.",
        "",
        "| robot | frames | targets | restarts | verified ours | verified Pinocchio loop | median it. ours | "
        "median it. Pinocchio | ms / solved ours | ms / solved Pinocchio | speed-up | speed-up (CPU time) "
        "| pytorch-kinematics |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    it = lambda x: "-" if x is None else f"{x:g}"  # noqa: E731
    for r in rows:
        o, p = r["ours"], r["pinocchio"]
        lines.append(
            f"| {r['robot']}{' (floating base)' if r['floating_base'] else ''}"
            f"{' (' + ', '.join(r['fixed']) + ' held)' if r.get('fixed') else ''} | {len(r['frames'])} {r['kind']}"
            f"{'s' if len(r['frames']) > 1 else ''} "
            f"| {r['targets']} | {r['restarts']} | {o['verified_success']:.3f} | {p['verified_success']:.3f} "
            f"| {it(o['median_iterations'])} | {it(p['median_iterations'])} "
            f"| {o['seconds_per_solved_median'] * 1e3:.3f} | {p['seconds_per_solved_median'] * 1e3:.3f} "
            f"| {r['speedup_median']:.1f}x | {r['cpu_speedup_median']:.1f}x | not expressible |")
    lines += ["", "pytorch-kinematics' PseudoInverseIK takes a SerialChain and one end frame: trees, several frames "
              "and floating bases are not expressible there (the drop-in's PseudoInverseIK takes `frames=`).", ""]
    return lines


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
    from .adapters.pytorch_kinematics_peer import installed

    if not installed():
        print("finite-screw bench --suites ik needs torch and pytorch-kinematics: "
              "pip install 'finite-screw[validation]'", file=sys.stderr)
        return 2
    robots = [r.strip() for r in (getattr(args, "robots", None) or ",".join(DEFAULT_ROBOTS)).split(",") if r.strip()]
    rows = []
    for name in robots:
        rows += _bench_robot(name, args)
    trees = getattr(args, "ik_trees", None) or ",".join(TREE_CASES)
    tree_rows = []
    for name in ([] if trees.strip() == "none" else [t.strip() for t in trees.split(",") if t.strip()]):
        if name not in TREE_CASES:
            print(f"finite-screw bench: --ik-trees: unknown tree case {name!r} (known: {', '.join(TREE_CASES)})",
                  file=sys.stderr)
            return 2
        tree_rows += _bench_tree(name, args)
    out = Path(getattr(args, "out", "results"))
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "benchmark_ik.json", json.dumps({"rows": rows, "tree_rows": tree_rows,
                                                             "pos_tolerance": POS_TOL, "rot_tolerance": ROT_TOL},
                                                            indent=1))
    write_text_atomic(out / "benchmark_ik.md", _markdown(rows, args) + "\n".join(_tree_markdown(tree_rows)))
    print(f"wrote {out / 'benchmark_ik.md'} and {out / 'benchmark_ik.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
