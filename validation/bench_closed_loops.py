"""The "closed-loops" bench suite (issue #22): batched assembly against a Pinocchio Newton
loop on its constraint models and against Drake's InverseKinematics, per configuration.

``finite-screw bench --suites closed-loops [--robots delta,delta_tree] [--out results]``
writes ``benchmark_closed_loops.md`` and ``benchmark_closed_loops.json``.

Per model, ``--cl-configs`` configurations (default 1000): the held (actuated)
joints drawn within ``closed_loops.SPANS`` of the file's configuration, every
other joint at its value there: the start. Ours assembles all of them in one
batched call (``finite_screw.closures.assemble``, tol 1e-12). Against:

- Pinocchio: a Newton loop per configuration on the constraint models of
  ``buildModelAndConstraintsFromMJCF`` (``PinocchioClosedLoops.newton``, its
  closed-chain examples' recipe, tol 1e-12). Pinocchio 4.1 reads only
  delta_tree.xml of the Delta's two files (the same mechanism), so its side of
  the Delta row is delta_tree, from the same held values. Timed on the first
  ``--cl-pinocchio-configs`` configurations (default 100): a per-configuration
  loop's cost per configuration does not depend on how many it runs.
- Drake: ``InverseKinematics`` + ``AddMultibodyPlantConstraints`` per
  configuration, the held joints fixed, SNOPT's feasibility tolerance 1e-12,
  timed on the first ``--cl-drake-configs`` (default 20).

Timings: ``bench.pair``: the two systems back to back in alternating
repeats, the ratio the median of the per-repeat ratios of time per
configuration. Convergence: the fraction of configurations each system
closed to its tolerance and its worst residual (Drake: the largest violation
of the plant's constraints), over the configurations it was timed on.
Targets: >= 10x the Pinocchio loop, >= 100x Drake, at equal or better convergence.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ._io import write_text_atomic

DEFAULT_ROBOTS = ("delta", "cassie")
#: The model each peer reads for a mechanism, where it cannot read ours.
PINOCCHIO_MODEL = {"delta": "delta_tree"}
TARGETS = {"pinocchio": 10.0, "drake": 100.0, "finite-screw, numpy algebra": 1.15}
TOL = 1e-12


def add_arguments(p: argparse.ArgumentParser) -> None:
    """This suite's options on ``finite-screw bench`` (beside --suites, --robots, --out)."""
    p.add_argument("--cl-configs", type=int, default=1000, help="closed-loops suite: configurations (default 1000)")
    p.add_argument("--cl-pinocchio-configs", type=int, default=100,
                   help="closed-loops suite: configurations the Pinocchio loop is timed on (default 100)")
    p.add_argument("--cl-drake-configs", type=int, default=20,
                   help="closed-loops suite: configurations Drake's InverseKinematics is timed on (default 20)")
    p.add_argument("--cl-repeats", type=int, default=5, help="closed-loops suite: timed repeats per pair (default 5)")
    p.add_argument("--cl-seed", type=int, default=0, help="closed-loops suite: random seed (default 0)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="finite-screw bench --suites closed-loops")
    p.add_argument("--robots", default=None)
    p.add_argument("--out", default="results")
    add_arguments(p)
    return p


def starts(robot, hold, n: int, span: float, seed: int) -> np.ndarray:
    """``(n, nq)``: the file's configuration with the held joints drawn within ``+- span``."""
    rng = np.random.default_rng(seed)
    cols = [next(j for j in robot.joints if j.name == h).q_index for h in hold]
    Q = np.tile(robot.neutral, (n, 1))
    Q[:, cols] += rng.uniform(-span, span, size=(n, len(cols)))
    return Q


def _transfer(src_robot, dst_robot, Q_src, hold):
    """The held values of ``Q_src`` placed in ``dst_robot``'s file configuration."""
    Q = np.tile(dst_robot.neutral, (len(Q_src), 1))
    for h in hold:
        a = next(j for j in src_robot.joints if j.name == h).q_index
        b = next(j for j in dst_robot.joints if j.name == h).q_index
        Q[:, b] = Q_src[:, a]
    return Q


def _convergence(converged, worst) -> dict:
    return {"converged": float(np.mean(converged)), "worst_residual": float(np.max(worst))}


def _not_worse(ours: dict, theirs: dict) -> bool:
    return ours["converged"] >= theirs["converged"] and (
        ours["worst_residual"] <= max(theirs["worst_residual"], TOL))


def bench_model(name: str, args) -> list[dict]:
    from finite_screw.closures import assemble

    from .bench import pair
    from .closed_loops import SPANS, load_model, mechanism_path

    path = mechanism_path(name) if not name.startswith("cassie") else None
    if path is None:
        from .closed_loops import cassie_paths

        path = next((p for p in cassie_paths() if p.stem == name), None)
    try:
        if path is None:
            raise FileNotFoundError(f"no model named {name!r}")
        robot, closures, hold = load_model(path)
    except Exception as exc:  # recorded, as the sweep does
        reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        if path is not None:
            reason = reason.replace(str(path.parent) + "/", "")
        return [{"model": name, "peer": "-", "status": "skip", "note": f"not loadable yet: {reason[:200]}"}]
    n = args.cl_configs
    if path.suffix == ".sdf":
        return bench_cassie(name, path, robot, closures, n, args)
    Q0 = starts(robot, hold, n, SPANS.get(name, 0.05), args.cl_seed)

    def ours():
        return assemble(robot, closures, Q0, hold=hold, tol=TOL)

    res = ours()
    ours_conv = _convergence(res.converged, res.error)
    rows = []

    # The compiled kernels (finite_screw/closures/compiled.py) against the numpy path they replace
    from finite_screw.closures import compiled as _compiled

    from .bench import EARNS

    if _compiled.in_use():
        def ours_numpy():
            _compiled.ENABLED = False
            try:
                return assemble(robot, closures, Q0, hold=hold, tol=TOL)
            finally:
                _compiled.ENABLED = True

        rn = ours_numpy()
        p = pair(ours, n, ours_numpy, n, repeats=args.cl_repeats)
        row = _timed_row(name, "finite-screw, numpy algebra", name, n, n, p, ours_conv,
                         _convergence(rn.converged, rn.error))
        row["target"] = EARNS
        row["status"] = "earns its place" if p["ratio"] >= EARNS else "does not earn its place"
        rows.append(row)

    # Pinocchio
    from .adapters.base import Unsupported

    pin_name = PINOCCHIO_MODEL.get(name, name)
    try:
        from .adapters.pinocchio_peer import PinocchioClosedLoops

        pin_path = mechanism_path(pin_name)
        pin_robot, pin_closures, _ = load_model(pin_path)
        pn = PinocchioClosedLoops(pin_path, pin_robot)
    except (Unsupported, ImportError, OSError) as exc:
        rows.append({"model": name, "peer": "pinocchio", "status": "skip", "note": str(exc)})
        pn = None
    if pn is not None:
        k = min(args.cl_pinocchio_configs, n)
        Qp = _transfer(robot, pin_robot, Q0[:k], hold)

        def theirs():
            return pn.newton(Qp, hold, tol=TOL)

        out, conv, _ = theirs()
        worst = np.array([np.abs(pn.residuals(q)).max() for q in out])
        pin_conv = _convergence(conv, worst)
        p = pair(ours, n, theirs, k, repeats=args.cl_repeats)
        rows.append(_timed_row(name, "pinocchio", pin_name, n, k, p, ours_conv, pin_conv))
        if pin_name != name:  # ours on the model Pinocchio reads, too: the same file on both sides
            Qs = _transfer(robot, pin_robot, Q0, hold)

            def ours_same():
                return assemble(pin_robot, pin_closures, Qs, hold=hold, tol=TOL)

            rs = ours_same()
            p = pair(ours_same, n, theirs, k, repeats=args.cl_repeats)
            rows.append(_timed_row(f"{name} (ours on {pin_name} too)", "pinocchio", pin_name, n, k, p,
                                   _convergence(rs.converged, rs.error), pin_conv))

    # Drake
    try:
        from .adapters.drake_peer import DrakeClosedLoops

        dk = DrakeClosedLoops(path, robot)
    except (Unsupported, ImportError) as exc:
        rows.append({"model": name, "peer": "drake", "status": "skip", "note": str(exc)})
        dk = None
    if dk is not None:
        k = min(args.cl_drake_configs, n)

        def drake():
            return [dk.assemble(q, hold, tol=TOL) for q in Q0[:k]]

        sols = drake()
        dk_conv = _convergence([s[1] and s[2] <= 1e-9 for s in sols], [s[2] for s in sols])
        p = pair(ours, n, drake, k, repeats=args.cl_repeats)
        rows.append(_timed_row(name, "drake", name, n, k, p, ours_conv, dk_conv))
    return rows


def bench_cassie(name, path, robot, closures, n, args) -> list[dict]:
    """Cassie (an SDF): ours times the batched assembly of ``n`` configurations with the ten
    motors held (validation/closed_loops.py: ``cassie_targets``); no peer can assemble it
    from this file, so the rows record ours and why each peer is absent."""
    import time

    from finite_screw.closures import assemble

    from .closed_loops import cassie_motors, cassie_targets

    hold = cassie_motors(robot)
    Q0 = cassie_targets(robot, n, args.cl_seed)
    tol = 1e-10 if name == "cassie" else TOL  # cassie.sdf's knee-spring slide stops at ~1.5e-11
    times = []
    for _ in range(max(1, args.cl_repeats)):
        t0 = time.perf_counter()
        res = assemble(robot, closures, Q0, hold=hold, tol=tol)
        times.append(time.perf_counter() - t0)
    per = float(np.median(times)) / n
    ours = (f"ours: {per * 1e6:.1f} us/config (median of {len(times)}), {int(res.converged.sum())}/{n} closed to "
            f"{tol:g} (worst {float(res.error.max()):.1e}), ten motors held, hip and knee motors +-0.2 rad")
    return [{"model": name, "peer": "pinocchio", "status": "skip",
             "note": f"Pinocchio's pip wheel has no SDF reader; {ours}", "ours_s": per},
            {"model": name, "peer": "drake", "status": "skip",
             "note": "Drake 1.51 refuses SDF loops (no plant, so no InverseKinematics on this file)", "ours_s": per}]


def _timed_row(model, peer, peer_model, n, k, p, ours_conv, their_conv) -> dict:
    ratio = p["ratio"]
    converge_ok = _not_worse(ours_conv, their_conv)
    return {"model": model, "peer": peer, "peer_model": peer_model, "configs": n, "peer_configs": k,
            "ours_s": p["a_s"], "theirs_s": p["b_s"], "ratio": ratio, "repeats": p["repeats"],
            "target": TARGETS[peer], "ours_convergence": ours_conv, "their_convergence": their_conv,
            "status": "met" if ratio >= TARGETS[peer] and converge_ok else "missed",
            "note": "" if converge_ok else "ours converged less well"}


def _us(s) -> str:
    return f"{s * 1e6:.1f}"


def markdown(report: dict) -> str:
    env = report["environment"]
    lines = ["# Benchmark: closed-loop assembly (finite-screw batched vs Pinocchio's loop and Drake's IK)", "",
             f"Run {env['date_utc'].replace('T', ' ')[:19]} UTC on {env['platform']}, {env['logical_cores']} cores "
             "(shared); " + ", ".join(f"{k} {v}" for k, v in env["versions"].items()) + ".",
             f"Command: `{report['command']}`.", "",
             "Ours assembles every configuration in one batched call; Pinocchio's Newton loop and Drake's "
             "InverseKinematics run once per configuration, timed on the first configurations "
             "(column 'timed on'). Time per configuration in microseconds; ratio = median over alternating "
             "repeats of theirs / ours (bench.pair). Targets: >= 10x Pinocchio, >= 100x Drake, at equal or "
             "better convergence (fraction closed to 1e-12; Drake: its constraints within 1e-9). The "
             "'finite-screw, numpy algebra' row times our assembly with numpy's LAPACK and array code in place of "
             "the compiled kernels of finite_screw/closures/compiled.py (they stay if they gain >= 1.15x).", "",
             "| model | peer (its model) | configs | timed on | ours us/config | theirs us/config | ratio | target "
             "| ours closed (worst) | theirs closed (worst) | status |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in report["rows"]:
        if r["status"] == "skip":
            lines.append(f"| {r['model']} | {r['peer']} | | | | | | | | | skip: {r['note']} |")
            continue
        oc, tc = r["ours_convergence"], r["their_convergence"]
        lines.append(f"| {r['model']} | {r['peer']} ({r['peer_model']}) | {r['configs']} | {r['peer_configs']} | "
                     f"{_us(r['ours_s'])} | {_us(r['theirs_s'])} | {r['ratio']:.1f}x | {r['target']:g}x | "
                     f"{oc['converged']:.0%} ({oc['worst_residual']:.1e}) | {tc['converged']:.0%} "
                     f"({tc['worst_residual']:.1e}) | {r['status']}{' - ' + r['note'] if r['note'] else ''} |")
    missed = [r for r in report["rows"] if r["status"] == "missed"]
    if missed:
        lines += ["", "Missed targets: " + "; ".join(
            f"{r['model']} vs {r['peer']}: {r['ratio']:.1f}x, {r['target'] / r['ratio']:.2f}x short of "
            f"{r['target']:g}x" + (f" ({r['note']})" if r["note"] else "") for r in missed) + ". "
            "Where Pinocchio reads another file of the same mechanism (delta_tree.xml for the Delta), the row "
            "'ours on ... too' times ours on that file as well: the same model on both sides."]
    return "\n".join(lines) + "\n"


def main(args=None) -> int:
    """``args``: the ``finite-screw bench`` Namespace, or a list of strings."""
    if args is None or isinstance(args, (list, tuple)):
        args = _parser().parse_args(args)
    for name, default in (("cl_configs", 1000), ("cl_pinocchio_configs", 100), ("cl_drake_configs", 20),
                          ("cl_repeats", 5), ("cl_seed", 0)):
        if getattr(args, name, None) is None:
            setattr(args, name, default)
    if min(args.cl_configs, args.cl_pinocchio_configs, args.cl_drake_configs, args.cl_repeats) < 1:
        print("finite-screw bench: --cl-configs, --cl-pinocchio-configs, --cl-drake-configs and --cl-repeats "
              "must be >= 1", file=sys.stderr)
        return 2
    from .closed_loops import environment

    robots = [r.strip() for r in (getattr(args, "robots", None) or ",".join(DEFAULT_ROBOTS)).split(",") if r.strip()]
    if "cassie" in robots:  # every Cassie file of example-robot-data
        from .closed_loops import cassie_paths

        i = robots.index("cassie")
        robots[i:i + 1] = [p.stem for p in cassie_paths()] or ["cassie"]
    t0 = time.perf_counter()
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in robots:
            rows += bench_model(name, args)
    argv = getattr(args, "argv", None)
    report = {"rows": rows, "tol": TOL, "targets": TARGETS,
              "command": "finite-screw " + " ".join(argv) if argv else "finite-screw bench --suites closed-loops",
              "environment": None}
    report["environment"] = environment(time.perf_counter() - t0, [], report["command"])
    out = Path(getattr(args, "out", "results"))
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "benchmark_closed_loops.json", json.dumps(report, indent=1, default=float) + "\n")
    write_text_atomic(out / "benchmark_closed_loops.md", markdown(report))
    print(f"wrote {out / 'benchmark_closed_loops.md'} and {out / 'benchmark_closed_loops.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
