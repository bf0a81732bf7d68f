"""Second-order kinematics against Pinocchio on every example-robot-data robot.

``python -m finite_screw.validation.second_order --configs 1000 --out results``
writes ``results/second_order.{md,json}`` (atomically): for each robot, with
mimic joints independent and (where the URDF has them) followed, the worst
absolute difference from Pinocchio of

- ``jacobian_dot`` (``Robot.jacobian_time_variation`` vs
  computeJointJacobiansTimeVariation + getFrameJacobianTimeVariation),
- ``acceleration`` (``Robot.frame_acceleration`` vs forwardKinematics(q, v, a)
  + getFrameAcceleration),
- ``classical_acceleration`` (``classical=True`` vs getFrameClassicalAcceleration),
- ``hessian`` (``Robot.kinematic_hessian`` vs computeJointKinematicHessians +
  getFrameKinematicHessian, read through the documented index map of
  docs/second_order.md),

each in the three references, float64, target 1e-9. Configurations come from
the harness's sampler (zero pose, limits, half-turns, uniform); ``v`` and
``a`` are seeded normal draws.

Peers, per mode:

- ``pinocchio``: Pinocchio's model with every joint independent. With mimic
  joints followed, the follower's ``q, v, a`` are its leader's times the
  multiplier (plus the offset) and the results are pulled back by the chain
  rule (``J_ours = J_pin E``, ``J-dot_ours = J-dot_pin(E v) E``, ``H_ours =
  H_pin[:, E, E]``), which is exact for these linear maps.
- ``pinocchio-mimic`` (mimic followed only): Pinocchio's own mimic model
  (``mimic=True``). pin 4.1 has no kinematic Hessian for it ("does not support
  Joint Mimic"), and its LOCAL J-dot of frames below a follower disagrees with
  its own finite differences (the report shows both); the verdict uses
  ``pinocchio``.
- ``mujoco`` (followers independent, 1-DoF robots, ``--mujoco-configs``
  configurations): ``mj_jacDot`` at the frame origin against our
  ``local_world_aligned`` J-dot.
- ``drake`` (the same robots and configurations): ``CalcBiasSpatialAcceleration``
  (``J-dot v`` of the frame origin, world) against our ``local_world_aligned``
  ``J-dot @ v``.

The peers are the adapters' (``validation/adapters/``), which hold every call
into Pinocchio, MuJoCo and Drake: ``pinocchio_peer.PinocchioSecondOrder`` maps
joints by name, continuous joints to ``(cos, sin)``, planar joints to ``(x, y,
cos, sin)``, a free-flyer and a ball joint keep ``[x y z] qx qy qz qw``;
``mujoco_peer.MujocoJacobianDot`` and ``drake_peer.DrakeBiasAcceleration``.
Tests use them too (also importable from here).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ._io import write_text_atomic
from .adapters.drake_peer import DrakeBiasAcceleration
from .adapters.mujoco_peer import MujocoJacobianDot
from .adapters.pinocchio_peer import SECOND_ORDER_QUANTITIES as QUANTITIES
from .adapters.pinocchio_peer import PinocchioSecondOrder

__all__ = ["QUANTITIES", "PinocchioSecondOrder", "MujocoJacobianDot", "DrakeBiasAcceleration", "compare",
           "main", "run"]

REFERENCES = ("world", "local", "local_world_aligned")
TOLERANCE = 1e-9
#: Central differences (step 1e-6) of metre-sized robots' Jacobians are good to ~1e-9.
FD_TOLERANCE = 1e-6


def compare_drake(robot, peer: DrakeBiasAcceleration, Q, V, frames) -> dict:
    """Worst ``|J-dot_lwa v - Drake's bias|`` and where it is."""
    worst = {"error": 0.0, "frame": None, "config": None, "compared": 0}
    for f in frames:
        mine = robot.jacobian_time_variation(Q, V, f, "local_world_aligned") @ V[..., None]
        for n in range(len(Q)):
            theirs = peer.bias(Q[n], V[n], f)
            worst["compared"] += 1
            err = float(np.max(np.abs(mine[n, :, 0] - theirs)))
            if err > worst["error"] or worst["frame"] is None:
                worst.update(error=err, frame=f, config=n)
    return worst


def compare_mujoco(robot, peer: MujocoJacobianDot, Q, V, frames) -> dict:
    """Worst ``|ours - mj_jacDot|`` (local_world_aligned J-dot) and where it is."""
    worst = {"error": 0.0, "frame": None, "config": None, "compared": 0}
    for f in frames:
        mine = robot.jacobian_time_variation(Q, V, f, "local_world_aligned")
        for n in range(len(Q)):
            theirs = peer.jacobian_dot(Q[n], V[n], f)
            if theirs is None:
                break
            worst["compared"] += 1
            err = float(np.max(np.abs(mine[n] - theirs))) if theirs.size else 0.0
            if err > worst["error"] or worst["frame"] is None:
                worst.update(error=err, frame=f, config=n)
    return worst


def ours(robot, Q, V, A, frame, reference, quantity, backend="auto"):
    """Our batched value of ``quantity``."""
    if quantity == "jacobian_dot":
        return robot.jacobian_time_variation(Q, V, frame, reference, backend=backend)
    if quantity == "acceleration":
        return robot.frame_acceleration(Q, V, A, frame, reference, backend=backend)
    if quantity == "classical_acceleration":
        return robot.frame_acceleration(Q, V, A, frame, reference, classical=True, backend=backend)
    return robot.kinematic_hessian(Q, frame, reference, backend=backend)


def pick_frames(robot, k: int | None) -> list[str]:
    """Every frame (``k`` None), else ``k`` of them: the deepest first, then spread over the tree."""
    names = list(robot.frame_names)
    if k is None or k >= len(names):
        return names
    depth = robot.model.ancestors[robot.model.frame_node].sum(axis=1)
    deepest = [names[i] for i in np.argsort(-depth, kind="stable")]
    chosen = deepest[: max(1, k // 2)]
    rest = [n for n in names if n not in chosen]
    step = max(1, len(rest) // max(1, k - len(chosen)))
    chosen += rest[::step][: k - len(chosen)]
    return chosen


def compare(robot, peer: PinocchioSecondOrder, Q, V, A, frames, quantities=QUANTITIES, block: int = 100):
    """Worst ``|ours - peer|`` per ``(quantity, reference)`` and where it is."""
    worst = {}
    for start in range(0, len(Q), block):
        sl = slice(start, start + block)
        mine = {(qn, f, ref): ours(robot, Q[sl], V[sl], A[sl], f, ref, qn)
                for qn in quantities for f in frames for ref in REFERENCES}
        for n in range(len(Q[sl])):
            theirs = peer.evaluate(Q[start + n], V[start + n], A[start + n], frames, quantities)
            for key, value in theirs.items():
                err = float(np.max(np.abs(mine[key][n] - value))) if value.size else 0.0
                w = worst.setdefault((key[0], key[2]), {"error": 0.0, "frame": None, "config": None})
                if err > w["error"] or w["frame"] is None:
                    w.update(error=err, frame=key[1], config=start + n)
    return worst


def run(names=None, configs: int = 1000, seed: int = 0, frames: int | None = 8, progress=None,
        mujoco_configs: int = 100) -> dict:
    from finite_screw import registry
    from finite_screw.validation.sampling import sample

    names = registry.names() if names is None else list(names)
    rows = []
    for name in names:
        path = registry.urdf_path(name)
        for mimic in (False, True):
            t0 = time.perf_counter()
            try:
                robot = registry.load(name, mimic=mimic)
            except Exception as exc:  # noqa: BLE001 - a load failure is a row, not a crash
                rows.append(dict(robot=name, mimic=mimic, status="load-failure", why=f"finite-screw: {exc}"))
                continue
            if mimic and not robot.mimic:
                continue  # no mimic joints: the followed run is the independent one
            rng = np.random.default_rng([seed, sum(map(ord, name)), int(mimic)])
            Q = sample(list(robot.joint_types), robot.lower, robot.upper, configs, int(rng.integers(2**31))).Q
            V = rng.standard_normal((configs, robot.nv))
            A = rng.standard_normal((configs, robot.nv))
            chosen = pick_frames(robot, frames)
            peers = [("pinocchio", False)] + ([("pinocchio-mimic", True)] if mimic else [])
            for peer_name, native in peers:
                row = dict(robot=name, mimic=mimic, peer=peer_name, nq=robot.nq, nv=robot.nv,
                           frames=len(chosen), configs=configs)
                try:
                    peer = PinocchioSecondOrder(path, robot, native_mimic=native)
                except Exception as exc:  # noqa: BLE001
                    rows.append(dict(row, status="load-failure", why=f"pinocchio: {exc}"))
                    continue
                qs = QUANTITIES if not native else QUANTITIES[:3]  # no Hessian on Pinocchio's mimic model
                if peer.model.nv == 0:
                    # pin 4.1's computeJointJacobiansTimeVariation segfaults on a model without
                    # velocities (hector_quadrotor): the empty J-dot is not compared.
                    qs = tuple(q for q in qs if q != "jacobian_dot")
                    row["note"] = "nv = 0: J-dot not compared (Pinocchio segfaults on it)"
                try:
                    worst = compare(robot, peer, Q, V, A, chosen, qs)
                except Exception as exc:  # noqa: BLE001 - one robot's crash is a row: the sweep goes on
                    rows.append(dict(row, status="ERROR", why=f"{type(exc).__name__}: {exc}"))
                    if progress:
                        progress(rows[-1])
                    continue
                row["errors"] = {f"{q}/{r}": w for (q, r), w in sorted(worst.items())}
                bad = [k for k, w in row["errors"].items() if not w["error"] <= TOLERANCE]
                row["status"] = "PASS" if not bad else "FAIL"
                row["over_tolerance"] = bad
                # A disagreement in J-dot: is the peer consistent with its own Jacobian?
                row["peer_self_check"] = {}
                for key in bad:
                    quantity, ref = key.split("/")
                    w = row["errors"][key]
                    if quantity != "jacobian_dot":
                        continue
                    n, f = w["config"], w["frame"]
                    fd = peer.jacobian_dot_fd(Q[n], V[n], f, ref)
                    theirs = peer.evaluate(Q[n], V[n], A[n], [f], ("jacobian_dot",))["jacobian_dot", f, ref]
                    mine = robot.jacobian_time_variation(Q[n], V[n], f, ref)
                    row["peer_self_check"][key] = {"peer_vs_its_fd": float(np.max(np.abs(theirs - fd))),
                                                   "ours_vs_peer_fd": float(np.max(np.abs(mine - fd)))}
                checks = row["peer_self_check"]
                if bad and all(k in checks and checks[k]["peer_vs_its_fd"] > FD_TOLERANCE
                               and checks[k]["ours_vs_peer_fd"] < FD_TOLERANCE for k in bad):
                    row["status"] = "PEER-INCONSISTENT"  # the peer disagrees with its own Jacobian; we do not
                row["seconds"] = round(time.perf_counter() - t0, 2)
                rows.append(row)
                if progress:
                    progress(row)
            if not mimic and mujoco_configs:
                n = min(configs, mujoco_configs)
                for peer_name, make, cmp, key in (
                        ("mujoco", MujocoJacobianDot, compare_mujoco, "jacobian_dot/local_world_aligned"),
                        ("drake", DrakeBiasAcceleration, compare_drake, "bias_acceleration/local_world_aligned")):
                    row = dict(robot=name, mimic=mimic, peer=peer_name, nq=robot.nq, nv=robot.nv,
                               frames=len(chosen), configs=n)
                    try:
                        w = cmp(robot, make(path, robot), Q[:n], V[:n], chosen)
                    except Exception as exc:  # noqa: BLE001 - not loadable there: a row, not a crash
                        rows.append(dict(row, status="skipped", why=f"{peer_name}: {type(exc).__name__}: {exc}"))
                        continue
                    row["errors"] = {key: w}
                    row["over_tolerance"] = [] if w["error"] <= TOLERANCE else [key]
                    row["status"] = "PASS" if not row["over_tolerance"] else "FAIL"
                    rows.append(row)
                    if progress:
                        progress(row)
    return dict(configs=configs, seed=seed, frames_per_robot=frames, tolerance=TOLERANCE, rows=rows,
                worst=_worst(rows))


def _worst(rows) -> dict:
    """Worst error per ``peer/quantity/reference`` over all robots."""
    out = {}
    for r in rows:
        for key, w in r.get("errors", {}).items():
            k = f"{r['peer']}/{key}"
            if k not in out or w["error"] > out[k]["error"]:
                out[k] = dict(w, robot=r["robot"], mimic=r["mimic"])
    return out


def markdown(report: dict) -> str:
    lines = ["# Second-order kinematics vs Pinocchio", "",
             f"{report['configs']} configurations per robot and mode (seed {report['seed']}; zero pose, limits, "
             f"half-turns, uniform), up to {report['frames_per_robot']} frames each (the deepest first), three "
             f"references, float64; tolerance {report['tolerance']:g} (absolute). "
             "Generated by `python -m finite_screw.validation.second_order`.", "",
             "## Worst error per quantity", "", "| peer | quantity / reference | worst | robot (mimic) | frame |",
             "|---|---|---|---|---|"]
    for k, w in sorted(report["worst"].items()):
        peer, rest = k.split("/", 1)
        lines.append(f"| {peer} | {rest} | {w['error']:.2e} | {w['robot']} ({'followed' if w['mimic'] else 'independent'}) "
                     f"| {w['frame']} |")
    lines += ["", "## Per robot", "", "| robot | mimic | peer | status | worst | over tolerance |", "|---|---|---|---|---|---|"]
    for r in report["rows"]:
        mode = "followed" if r["mimic"] else "independent"
        if "errors" not in r:
            lines.append(f"| {r['robot']} | {mode} | {r.get('peer', '')} | {r['status']} | | {r.get('why', '')[:120]} |")
            continue
        worst = max((w["error"] for w in r["errors"].values()), default=0.0)
        checks = "; ".join(f"{k}: peer vs its own FD {c['peer_vs_its_fd']:.1e}, ours vs peer's FD "
                           f"{c['ours_vs_peer_fd']:.1e}" for k, c in r.get("peer_self_check", {}).items())
        note = f" {r['note']}" if r.get("note") else ""
        lines.append(f"| {r['robot']} | {mode} | {r['peer']} | {r['status']} | {worst:.1e} | "
                     f"{', '.join(r['over_tolerance'])}{' (' + checks + ')' if checks else ''}{note} |")
    return "\n".join(lines) + "\n"


def write(report: dict, out) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {"json": out / "second_order.json", "md": out / "second_order.md"}
    write_text_atomic(files["json"], json.dumps(report, indent=1) + "\n")
    write_text_atomic(files["md"], markdown(report))
    return files


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m finite_screw.validation.second_order",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", default=None, help="comma-separated registry names (default: every robot)")
    p.add_argument("--configs", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frames", type=int, default=8, help="frames per robot, the deepest first (0: every frame)")
    p.add_argument("--mujoco-configs", type=int, default=100,
                   help="configurations for the MuJoCo (mj_jacDot) and Drake (bias acceleration) peers (0: none)")
    p.add_argument("--out", default="results")
    args = p.parse_args(argv)
    names = None if not args.robots else [x.strip() for x in args.robots.split(",") if x.strip()]

    def progress(row):
        worst = max((w["error"] for w in row.get("errors", {}).values()), default=float("nan"))
        print(f"  {row['status']:5s} {row['robot']} ({'followed' if row['mimic'] else 'independent'}, "
              f"{row['peer']}): worst {worst:.1e}, {row.get('seconds', 0):.1f} s", flush=True)

    report = run(names, args.configs, args.seed, args.frames or None, progress, args.mujoco_configs)
    files = write(report, args.out)
    for k, w in sorted(report["worst"].items()):
        print(f"  worst {k}: {w['error']:.2e} ({w['robot']}, {w['frame']})")
    print("  wrote " + ", ".join(str(f) for f in files.values()))
    failed = [r for r in report["rows"] if r["status"] == "FAIL" and r.get("peer") in ("pinocchio", "mujoco", "drake")]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
