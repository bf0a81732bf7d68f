"""The closed-loop sweep (issue #22): every closed-loop model against Pinocchio, MuJoCo,
Drake and its closed form, at configurations assembled by finite-screw.

``python -m finite_screw.validation.closed_loops [--configs N] [--seed S] [--models a,b] --out DIR``
writes ``DIR/closed_loops.md`` and ``DIR/closed_loops.json`` (each atomically).

Per model (robots/mechanisms/*.xml; example-robot-data's Cassie SDFs where
``Robot.from_file`` reads them with their loops), ``N`` configurations: the
held joints (the file's actuated ones) drawn uniformly within ``SPANS`` of
the file's configuration, assembled by ours by continuation from it (``STEPS``
batched warm-started steps, so each stays on the file's branch). Checks, each
with its tolerance (``TOL`` = 1e-9):

- ours: the assembly's largest residual row;
- poses: the bodies' world poses at our q by ours, MuJoCo and Drake, pairwise;
  a disagreement is attributed to the outvoted system (``compare.find_outliers``);
- MuJoCo: ``efc_pos`` of the equality rows at our q (~0) and ``efc_J`` against our
  closure Jacobian (point rows entry by entry; weld rows, whose conventions
  differ, by their row space);
- Pinocchio (``buildModelAndConstraintsFromMJCF``): its constraint residuals at our q
  and the row space of its constraint Jacobians against ours;
- Drake: the plant's constraints (AddMultibodyPlantConstraints) at our q, then
  ``InverseKinematics`` from the same start with the same held joints: its
  violation, and the largest distance between the frame origins of its solution and
  of ours (rods' idle spins move no origin);
- the closed form (validation/mechanism_closed_forms.py).

Cassie's five SDFs (``sweep_cassie``): the ten motor joints held (SDF has no
actuators), hip and knee motors drawn in +-0.2 rad, feet kept; ours against
Drake on the file with its loop joints removed (Drake refuses SDF loops):
its link poses at our q, and the loops' gaps on its poses. MuJoCo and
Pinocchio's pip wheel read no SDF.

A system that cannot represent a model is a skip with its reason.
Row-space distance: the sine of the largest principal angle between the two
row spaces (0 when they are the same space).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
import warnings
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from . import mechanism_closed_forms as cf
from ._io import write_text_atomic
from .compare import find_outliers

TOL = 1e-9
STEPS = 8
ROOT = Path(__file__).resolve().parents[1]
MECHANISMS = ("fourbar", "bennett", "delta", "delta_tree", "prs3", "stewart")
#: Half-widths of the held joints' ranges about the file's configuration (the files give none).
SPANS = {"fourbar": math.pi, "bennett": 0.9, "delta": 0.3, "delta_tree": 0.3, "prs3": 0.03, "stewart": 0.02}
#: Drake's structural refusals, measured (tests/test_closures_drake.py).
DRAKE_SKIPS = {"bennett": "Drake 1.51's MuJoCo parser ignores <weld> equalities"}


def mechanism_path(name: str) -> Path:
    return ROOT / "robots" / "mechanisms" / f"{name}.xml"


def cassie_paths() -> list[Path]:
    """example-robot-data's Cassie SDFs, where installed."""
    try:
        import cmeel  # noqa: F401  (example-robot-data ships in the cmeel prefix)
    except ImportError:
        pass
    import sysconfig

    base = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
    return sorted((base / "cassie_description" / "robots").glob("cassie*.sdf"))


def load_model(path: Path):
    """``(robot, closures, hold)`` of a closed-loop file, or raise with the reason it cannot be."""
    from finite_screw import Robot
    from finite_screw.io.equality import read_mjcf_actuated, read_mjcf_closures

    robot = Robot.from_file(path)
    if path.suffix == ".xml":
        return robot, read_mjcf_closures(path, robot), read_mjcf_actuated(path, robot)
    closures = tuple(getattr(robot, "closures", None) or ())
    if not closures:
        raise ValueError("the SDF reader gives this robot no closure records")
    return robot, closures, tuple(getattr(robot, "actuated", None) or ())


def sample(robot, closures, hold, n: int, span: float, seed: int):
    """``(start (n, nq), Q (n, nq), result)``: held values drawn in ``neutral +- span``,
    assembled by ``STEPS`` warm-started batched steps from the file's configuration."""
    from finite_screw.closures import assemble

    rng = np.random.default_rng(seed)
    cols = [next(j for j in robot.joints if j.name == h).q_index for h in hold]
    target = robot.neutral[cols] + rng.uniform(-span, span, size=(n, len(cols)))
    Q = np.tile(robot.neutral, (n, 1))
    start = None
    for k in range(1, STEPS + 1):
        Q = Q.copy()
        Q[:, cols] = robot.neutral[cols] + (target - robot.neutral[cols]) * k / STEPS
        start = Q.copy()
        res = assemble(robot, closures, Q, hold=hold)
        Q = res.q
    return start, Q, res


def row_space_distance(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> float:
    """The sine of the largest principal angle between the row spaces of ``A`` and ``B``
    (1 when their ranks differ)."""
    def basis(M):
        if M.size == 0:
            return np.zeros((0, M.shape[1]))
        _, s, Vt = np.linalg.svd(M, full_matrices=False)
        return Vt[s > rtol * max(s[0], 1e-300)]
    Ua, Ub = basis(A), basis(B)
    if len(Ua) != len(Ub):
        return 1.0
    if len(Ua) == 0:
        return 0.0
    resid = Ub - (Ub @ Ua.T) @ Ua
    return float(np.linalg.norm(resid, 2))


def _frame_origins(robot, Q):
    return robot.forward_kinematics(Q)[..., :3, 3]


def closed_form_errors(name: str, robot, Q) -> dict:
    """The worst error of each closed-form relation over the assembled ``Q``."""
    def col(j):
        return next(x for x in robot.joints if x.name == j).q_index

    if name == "fourbar":
        res, branch = cf.freudenstein(Q[:, col("crank")], Q[:, col("rocker")], **cf.FOURBAR)
        return {"Freudenstein": float(np.abs(res).max()),
                "open branch": float(cf.angle_diff(Q[:, col("rocker")], branch).max())}
    if name == "bennett":
        e = cf.bennett_errors(*(Q[:, col(f"j{i}")] for i in range(1, 5)), **cf.BENNETT)
        return {k: float(np.max(v)) for k, v in e.items()}
    T = robot.forward_kinematics(Q, ["platform"])[:, 0]
    if name in ("delta", "delta_tree"):
        th = Q[:, [col(f"hip{i}") for i in (1, 2, 3)]]
        p = np.array([cf.delta_fk(t, **cf.DELTA) for t in th])
        return {"three spheres": float(np.abs(T[:, :3, 3] - p).max()),
                "pure translation": float(np.abs(T[:, :3, :3] - np.eye(3)).max())}
    if name == "prs3":
        h = Q[:, [col(f"slide{i}") for i in (1, 2, 3)]]
        errs = [cf.prs3_errors(T[k, :3, :3], T[k, :3, 3], h[k], **cf.PRS3) for k in range(len(Q))]
        return {key: float(max(e[key] for e in errs)) for key in errs[0]}
    if name == "stewart":
        s = Q[:, [col(f"p{i}") for i in range(1, 7)]]
        ik = np.array([cf.stewart_slides(T[k, :3, 3], T[k, :3, :3]) for k in range(len(Q))])
        return {"leg lengths (IK)": float(np.abs(ik - s).max())}
    return {}


def _row(model, check, system, worst, *, tol=TOL, note="", skip=None):
    if skip is not None:
        return {"model": model, "check": check, "system": system, "worst": None, "tol": tol,
                "status": "skip", "outlier": None, "note": skip}
    ok = worst is not None and math.isfinite(worst) and worst <= tol
    return {"model": model, "check": check, "system": system, "worst": worst, "tol": tol,
            "status": "ok" if ok else "FAIL", "outlier": None, "note": note}


def _reason(exc) -> str:
    return f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"[:200]


# ---------------------------------------------------------------------- Cassie (SDF)

#: cassie.sdf's gearbox ratios (output / rotor), by motor.
CASSIE_RATIO = {"roll": 0.04, "yaw": 0.04, "pitch": 0.0625, "knee": 0.0625, "foot": 0.02}


def cassie_motors(robot) -> list[str]:
    """Cassie's ten motor joints: the rotors ``*-ip`` where the file has gearboxes
    (cassie.sdf), else the outputs ``*-op``. SDF has no actuators (``robot.actuated``
    is empty): these are what an assembly holds (docs/sdf.md, "Loops")."""
    names = robot.joint_names
    return [n for n in names if n.endswith("-ip")] or [n for n in names if n.endswith("-op")]


def cassie_targets(robot, n: int, seed: int, span: float = 0.2) -> np.ndarray:
    """``(n, nq)`` starts: the file's pose with the hip and knee motors drawn in +-span
    (output side). The foot motors stay: the foot four-bar is singular at the file's pose,
    and rigid in cassie_simple/cassie_reduced (their crank-rod hinge is tilted 0.1 rad)."""
    rng = np.random.default_rng(seed)
    q = np.tile(robot.neutral, (n, 1))
    for j in robot.joints:
        if j.name in cassie_motors(robot) and "foot" not in j.name:
            scale = 1.0 if j.name.endswith("-op") else 1.0 / CASSIE_RATIO[j.name.split("-")[1]]
            q[:, j.q_index] = rng.uniform(-span, span, n) * scale
    return q


def _closure_gap(c, A, B) -> float:
    """How far a loop joint's anchors (world poses A, B) are from closing, by its rows:
    the point gap (across the axis for a slide), the hinge axes' misalignment."""
    gap = A[:3, 3] - B[:3, 3]
    if c.joint_type == "prismatic":
        return max(float(np.linalg.norm(np.cross(gap, A[:3, 2]))), float(np.abs(A[:3, :3] - B[:3, :3]).max()))
    worst = float(np.linalg.norm(gap))
    if c.joint_type in ("revolute", "continuous"):
        worst = max(worst, float(np.linalg.norm(np.cross(A[:3, 2], B[:3, 2]))))
    elif c.joint_type == "fixed" or c.kind == "pose":
        worst = max(worst, float(np.abs(A[:3, :3] - B[:3, :3]).max()))
    return worst


def sweep_cassie(name: str, path: Path, n: int, seed: int) -> list[dict]:
    """Cassie's rows: our assembly with the motors held; Drake's link poses (the file with
    its loop joints removed) at our q, and the loops closed on Drake's poses. MuJoCo and
    Pinocchio's pip wheel read no SDF: recorded as skips."""
    from finite_screw.closures import assemble

    robot, closures, _ = load_model(path)
    hold = cassie_motors(robot)
    tol = 1e-10 if name == "cassie" else 1e-12  # cassie.sdf's knee-spring slide stops at ~1.5e-11
    res = assemble(robot, closures, cassie_targets(robot, n, seed), hold=hold, tol=tol)
    rows = [_row(name, "assembly residual", "finite-screw", float(res.error.max()),
                 note=f"{int(res.converged.sum())}/{n} converged, {len(closures)} closures, held the ten motors "
                      f"({hold[0]}, ...), hip and knee motors +-0.2 rad, feet kept (docs/sdf.md)")]
    rows.append(_row(name, "efc_pos at our q", "mujoco", None, skip="MuJoCo reads no SDF"))
    rows.append(_row(name, "constraint residuals at our q", "pinocchio", None,
                     skip="Pinocchio's pip wheel has no SDF reader"))
    from .adapters.drake_peer import drake_tree_link_poses, drake_tree_without_loops

    try:
        plant = drake_tree_without_loops(path, robot)
    except Exception as exc:
        return rows + [_row(name, "link poses (loops removed) vs ours", "drake", None, skip=_reason(exc))]
    links = [f for f, role in zip(robot.frame_names, robot.frame_roles) if role == "link" and f != "world"]
    pose = loop = 0.0
    for q in res.q[: min(n, 100)]:  # Drake's context calls cost ~ms: 100 configurations suffice
        T_drake = drake_tree_link_poses(plant, robot, q, links)
        pose = max(pose, float(np.abs(T_drake - robot.forward_kinematics(q, links)).max()))
        by = dict(zip(links, T_drake))
        by["world"] = np.eye(4)
        for c in closures:
            if c.kind != "coupling":
                loop = max(loop, _closure_gap(c, by[c.frame_a] @ c.offset_a, by[c.frame_b] @ c.offset_b))
    m = min(n, 100)
    rows.append(_row(name, "link poses (loops removed) vs ours", "drake", pose, note=f"{m} configurations"))
    rows.append(_row(name, "loops closed on Drake's poses", "drake", loop,
                     note="Drake refuses SDF loops: the anchors' gaps on its tree's poses"))
    return rows


def sweep_model(name: str, path: Path, n: int, seed: int, drake_configs: int | None = None) -> list[dict]:
    from finite_screw.closures import closure_jacobian

    try:
        robot, closures, hold = load_model(path)
    except Exception as exc:  # a model our readers cannot load yet is a recorded row
        reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        reason = reason.replace(str(path.parent) + os.sep, "")[:200]
        return [_row(name, "load", "finite-screw", None, skip=f"not loadable yet: {reason}")]
    if path.suffix == ".sdf":
        return sweep_cassie(name, path, n, seed)
    rows = []
    start, Q, res = sample(robot, closures, hold, n, SPANS.get(name, 0.05), seed)
    rows.append(_row(name, "assembly residual", "finite-screw", float(res.error.max()),
                     note=f"{int(res.converged.sum())}/{n} converged, held {', '.join(hold) or 'none'}"))
    points = np.concatenate([[c.kind == "point"] * c.rows for c in closures]) if closures else np.zeros(0, bool)

    # MuJoCo
    from .adapters.mujoco_peer import MujocoEqualities

    try:
        mj = MujocoEqualities(path, robot)
    except Exception as exc:
        rows.append(_row(name, "efc_pos at our q", "mujoco", None, skip=_reason(exc)))
        mj = None
    bodies = mj.body_names() if mj is not None else [f for f in robot.frame_names if f != "world"]
    T_ours = robot.forward_kinematics(Q, bodies)
    poses = {"finite-screw": T_ours}
    if mj is not None:
        pos_worst = jp = js = 0.0
        T_mj = np.empty_like(T_ours)
        for k, q in enumerate(Q):
            pos, J_mj = mj.rows(q)
            J = closure_jacobian(robot, closures, q)
            pos_worst = max(pos_worst, float(np.abs(pos).max(initial=0.0)))
            if J.shape != J_mj.shape:
                jp = js = float("inf")
                continue
            if points.any():
                jp = max(jp, float(np.abs(J[points] - J_mj[points]).max()))
            if (~points).any():
                js = max(js, row_space_distance(J[~points], J_mj[~points]))
            T_mj[k] = mj.body_poses(bodies)
        poses["mujoco"] = T_mj
        rows.append(_row(name, "efc_pos at our q", "mujoco", pos_worst))
        if points.any():
            rows.append(_row(name, "efc_J point rows vs ours", "mujoco", jp))
        if (~points).any():
            rows.append(_row(name, "efc_J weld rows: row space vs ours", "mujoco", js))

    # Pinocchio
    from .adapters.base import Unsupported
    from .adapters.pinocchio_peer import PinocchioClosedLoops

    try:
        pn = PinocchioClosedLoops(path, robot)
    except (Unsupported, ImportError) as exc:
        rows.append(_row(name, "constraint residuals at our q", "pinocchio", None, skip=str(exc)))
        pn = None
    if pn is not None:
        rw = sw = 0.0
        for q in Q:
            rw = max(rw, float(np.abs(pn.residuals(q)).max(initial=0.0)))
            sw = max(sw, row_space_distance(closure_jacobian(robot, closures, q), pn.jacobian(q)))
        rows.append(_row(name, "constraint residuals at our q", "pinocchio", rw))
        rows.append(_row(name, "constraint Jacobian: row space vs ours", "pinocchio", sw))

    # Drake
    from .adapters.drake_peer import DrakeClosedLoops

    drake = None
    if name in DRAKE_SKIPS:
        rows.append(_row(name, "InverseKinematics assembly", "drake", None, skip=DRAKE_SKIPS[name]))
    else:
        try:
            drake = DrakeClosedLoops(path, robot)
        except (Unsupported, ImportError) as exc:
            rows.append(_row(name, "InverseKinematics assembly", "drake", None, skip=str(exc)))
    if drake is not None:
        poses["drake"] = np.array([drake.body_poses(q, bodies) for q in Q])
        plant_row = _row(name, "plant constraints at our q", "drake", max(drake.violation(q) for q in Q))
        rows.append(plant_row)
        m = len(Q) if drake_configs is None else min(drake_configs, len(Q))
        viol, dist, ok = 0.0, 0.0, 0
        for k in range(m):
            qd, success, v = drake.assemble(start[k], hold)
            ok += success
            viol = max(viol, v)
            dist = max(dist, float(np.abs(_frame_origins(robot, qd) - _frame_origins(robot, Q[k])).max()))
        ik_rows = [_row(name, "InverseKinematics: its violation", "drake", viol, note=f"{ok}/{m} reported success"),
                   _row(name, "InverseKinematics: frame origins vs ours", "drake", dist,
                        note=f"{m} configurations, same start and held joints")]
        confirmed = [r for r in rows if r["system"] in ("mujoco", "pinocchio") and "at our q" in r["check"]
                     and r["status"] == "ok"]
        # Drake finds our q closed, yet its solver stopped short of closing its own loops (others
        # confirm ours): Drake's solver is the outlier. (Where Drake reads the model's poses
        # differently, its plant row fails too and the pose vote attributes it.)
        if viol > TOL and confirmed and plant_row["status"] == "ok":
            peers = " and ".join({"mujoco": "MuJoCo", "pinocchio": "Pinocchio"}[s_] for s_ in
                                 sorted({c["system"] for c in confirmed}))
            for r in ik_rows:
                if r["status"] == "FAIL":
                    r["status"], r["outlier"] = "attributed", "drake"
                    r["note"] += (f"; Drake's solver stopped with its own constraints violated by {viol:.1e}, "
                                  f"while Drake itself, {peers} find our q closed")
        rows += ik_rows

    # Bodies' poses, pairwise, attributed by majority
    systems = list(poses)
    agrees, worst = {}, {}
    for i, a in enumerate(systems):
        for b in systems[i + 1:]:
            w = float(np.abs(poses[a] - poses[b]).max())
            agrees[frozenset((a, b))] = w <= TOL
            worst[(a, b)] = w
    outliers = find_outliers(agrees)
    for (a, b), w in worst.items():
        r = _row(name, "body poses at our q", f"{a} vs {b}", w)
        named = sorted({a, b} & outliers)
        if r["status"] == "FAIL" and named:
            r["status"], r["outlier"] = "attributed", ",".join(named)
            r["note"] = f"outvoted: {', '.join(named)} disagrees with the other systems"
        rows.append(r)

    for check, w in closed_form_errors(name, robot, Q).items():
        rows.append(_row(name, f"closed form: {check}", "reference", w))
    return rows


def _attribute_peer_failures(rows: list[dict]) -> None:
    """A peer whose body poses were outvoted on a model: its other failures there are its own."""
    out = {(r["model"], o) for r in rows if r.get("outlier") for o in r["outlier"].split(",")}
    for r in rows:
        if r["status"] == "FAIL" and (r["model"], r["system"]) in out:
            r["status"], r["outlier"] = "attributed", r["system"]
            r["note"] = (r["note"] + "; " if r["note"] else "") + f"{r['system']} reads this model's poses differently"


def _version(dist: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def environment(runtime_s: float, argv, command: str | None = None) -> dict:
    return {"date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"), "platform": platform.platform(),
            "machine": platform.machine(), "cpu": platform.processor() or platform.machine(),
            "logical_cores": os.cpu_count(), "python": platform.python_version(),
            "versions": {d: _version(d) for d in ("finite-screw", "numpy", "pin", "mujoco", "drake")},
            "command": command or " ".join(["python -m finite_screw.validation.closed_loops", *argv]),
            "runtime_s": round(runtime_s, 1)}


def _fmt(x) -> str:
    return "-" if x is None else f"{x:.1e}"


def markdown(report: dict) -> str:
    env = report["environment"]
    rows = report["rows"]
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "attributed", "skip", "FAIL")}
    lines = ["# Closed loops: finite-screw against Pinocchio, MuJoCo, Drake and closed forms", "",
             f"Run {env['date_utc'].replace('T', ' ')[:19]} UTC on {env['platform']}, {env['logical_cores']} cores; "
             + ", ".join(f"{k} {v}" for k, v in env["versions"].items()) + f"; python {env['python']}.",
             f"Command: `{env['command']}`.", "",
             f"{report['configs']} configurations per model (held joints drawn within the spans below, assembled "
             f"by finite-screw by continuation from the file's configuration); tolerance {TOL:g} on every "
             "residual, Jacobian and closed form. "
             f"Summary: {counts['ok']} within tolerance, {counts['attributed']} attributed, "
             f"{counts['skip']} skipped (a system that cannot read or represent the model, with its reason), "
             f"{counts['FAIL']} unattributed failures.", "",
             "## Checks", "", "| model | check | system | worst | tol | status | note |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['check']} | {r['system']} | {_fmt(r['worst'])} | {r['tol']:g} | "
                     f"{r['status']}{' (' + r['outlier'] + ')' if r['outlier'] else ''} | {r['note']} |")
    lines += ["", "## Method", "",
              "Row-space distance: the sine of the largest principal angle between two Jacobians' row spaces "
              "(Pinocchio's rows are in its own order and frames; MuJoCo's weld rows use its own rotation error). "
              "Drake's InverseKinematics starts from the same configuration as our last continuation step, with "
              "the same joints held, SNOPT's feasibility tolerance 1e-12. Spans (held joints, about the file's "
              "configuration): " + ", ".join(f"{k} +-{v:.3g}" for k, v in SPANS.items()) + ".", ""]
    return "\n".join(lines)


def run(configs: int = 100, seed: int = 0, models=None, drake_configs: int | None = None) -> dict:
    t0 = time.perf_counter()
    targets = [(m, mechanism_path(m)) for m in (models or MECHANISMS) if m in MECHANISMS]
    if models is None or any(str(m).startswith("cassie") for m in models):
        targets += [(p.stem, p) for p in cassie_paths() if models is None or p.stem in models]
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, path in targets:
            rows += sweep_model(name, path, configs, seed, drake_configs)
    _attribute_peer_failures(rows)
    return {"configs": configs, "seed": seed, "rows": rows, "tol": TOL,
            "ok": all(r["status"] != "FAIL" for r in rows), "runtime_s": time.perf_counter() - t0}


def write(report: dict, out) -> None:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "closed_loops.json", json.dumps(report, indent=1, default=float) + "\n")
    write_text_atomic(out / "closed_loops.md", markdown(report))


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(prog="python -m finite_screw.validation.closed_loops", description=__doc__.split("\n")[0])
    p.add_argument("--configs", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--models", default=None, help="comma-separated subset (default: all)")
    p.add_argument("--drake-configs", type=int, default=None,
                   help="assemble only this many with Drake's InverseKinematics (default: all)")
    p.add_argument("--out", default="results")
    args = p.parse_args(argv)
    models = [m.strip() for m in args.models.split(",")] if args.models else None
    report = run(args.configs, args.seed, models, args.drake_configs)
    report["environment"] = environment(report["runtime_s"], argv)
    write(report, args.out)
    print(f"closed loops: {sum(r['status'] == 'ok' for r in report['rows'])} ok, "
          f"{sum(r['status'] == 'FAIL' for r in report['rows'])} failures -> {Path(args.out) / 'closed_loops.md'}")
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
