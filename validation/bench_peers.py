"""The "peers" bench suite: every system's FK and Jacobian, side by side.

    finite-screw bench --suites peers --robots panda,ur5 --peers pinocchio,mujoco,drake,my_fk:MyFK
    python -m finite_screw.validation.bench_peers --robots panda

Every system is timed on the same configurations (the harness's sampler,
seed 0) and, like the agreement tables, through the adapter protocol
(``validation.adapters.base``): ``fk(Q, frames)`` of every frame and
``jacobian(Q, end_effector, "local_world_aligned")``, the one reference every
built-in peer has. Third-party adapters (``module:Class``) are rows like ours.
Beside them, the libraries' own inner loops without any adapter work, as
each adapter's ``native_loops`` gives them: Pinocchio
``framesForwardKinematics`` / ``computeFrameJacobian``, MuJoCo
``mj_kinematics`` (+ ``mj_comPos`` + ``mj_jacBody``) and Drake
``SetPositions`` + ``EvalBodyPoseInWorld`` / ``CalcJacobianSpatialVelocity``; the
scoreboard's peers (docs/peers.md) each through its own batch API where it has one
(roboticstoolbox ``fkine`` over rows, urchin ``link_fk_batch``, mjx
``jit(vmap(kinematics))``), its per-configuration calls otherwise.

Timing: in every repeat each row's block is timed once, the rows in a rotated
order (alternating repeats, so drifts of a shared machine hit every row
alike), each after one untimed call. A row reports the median time per
configuration and the median over repeats of its ratio to finite-screw's
block of the same repeat (``> 1``: finite-screw is faster). Writes
``benchmark_peers.{md,json}`` atomically.
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform
import statistics
import sys
import time
import warnings
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ._io import write_text_atomic

__all__ = ["add_arguments", "main", "run", "DEFAULT_ROBOTS", "DEFAULT_PEERS"]

DEFAULT_ROBOTS = ("panda", "ur5", "talos_reduced")
#: ``all``: every installed built-in peer, the scoreboard's included (``adapters.installed_peers``).
DEFAULT_PEERS = ("all",)
CONFIGS = 64       # configurations per timed block
REPEATS = 9        # alternating repeats
REFERENCE = "local_world_aligned"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """This suite's options on ``finite-screw bench`` (beside --suites, --robots, --out)."""
    p.add_argument("--peers", default=None,
                   help="peers suite: systems to time beside finite-screw: names or "
                        "package.module:Class (default: " + ",".join(DEFAULT_PEERS) + ")")
    p.add_argument("--peers-repeats", default=None, type=int,
                   help=f"peers suite: alternating repeats (default {REPEATS})")


def _bench_robot(robot, path, specs, repeats, notes):
    from finite_screw import registry

    from .adapters import adapter_class
    from .sampling import sample

    adapters, joint_names = {}, None
    for spec in specs:
        try:
            cls = adapter_class(spec)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ad = cls(path, mimic=False, joint_names=joint_names)
        except Exception as exc:  # not installed, unsupported, or its parser fails here
            notes.append(f"{robot}: {spec} not timed ({type(exc).__name__}: {' '.join(str(exc).split())[:120]})")
            continue
        adapters[str(getattr(cls, "name", spec))] = ad
        joint_names = joint_names or list(ad.joint_names)
    if "finite-screw" not in adapters:
        return []
    fs = adapters["finite-screw"]
    frames = [f for f in fs.frame_names if all(f in a.frame_names for a in adapters.values())]
    try:
        ee = registry.end_effector(robot) or frames[-1]
    except Exception:
        ee = frames[-1]
    if ee not in frames:
        ee = frames[-1]
    Q = sample(fs.joint_types, fs.lower, fs.upper, CONFIGS, 0).Q

    # Adapters may remember their last batch (the harness asks for three references of one
    # Q in a row): each timed call alternates between two batches, so none is a cache hit.
    batches = itertools.cycle((Q, np.ascontiguousarray(Q[::-1])))

    blocks = {}  # (row, quantity) -> zero-argument callable timing one block
    for label, ad in adapters.items():
        blocks[f"{label} (adapter)", "fk"] = (lambda ad=ad: ad.fk(next(batches), frames))
        if REFERENCE in tuple(getattr(ad, "references", ())):
            blocks[f"{label} (adapter)", "jacobian"] = (lambda ad=ad: ad.jacobian(next(batches), ee, REFERENCE))
        try:
            # The library's own loop, for an adapter that offers one (``native_loops``).
            native = getattr(ad, "native_loops", None)
            for key, (prep, body) in (native(frames, ee) if native is not None else {}).items():
                P = prep(Q)
                blocks[key] = (lambda body=body, P=P: body(P))
        except Exception as exc:
            notes.append(f"{robot}: no native loop for {label} ({type(exc).__name__}: {exc})")
    ref = {"fk": "finite-screw (adapter)", "jacobian": "finite-screw (adapter)"}

    times = {key: [] for key in blocks}
    keys = list(blocks)
    for r in range(repeats):
        order = keys[r % len(keys):] + keys[:r % len(keys)]  # rotated: alternating repeats
        for key in order:
            fn = blocks[key]
            try:
                fn()  # untimed: warm caches, first-call costs
                t0 = time.perf_counter()
                fn()
                times[key].append((time.perf_counter() - t0) / CONFIGS)
            except Exception as exc:
                notes.append(f"{robot}: {key[0]} {key[1]} raised {type(exc).__name__}: {exc}")
                blocks.pop(key)
                keys.remove(key)
                times[key] = []
    rows = []
    for (label, quantity), ts in times.items():
        if not ts:
            continue
        base = times.get((ref[quantity], quantity), [])
        ratios = [t / b for t, b in zip(ts, base)] if len(base) == len(ts) else []
        rows.append({"robot": robot, "system": label, "quantity": quantity,
                     "frames": len(frames) if quantity == "fk" else 1,
                     "frame": ee if quantity == "jacobian" else "all",
                     "nv": fs.nv, "median_s_per_config": statistics.median(ts),
                     "ratio_to_finite_screw": statistics.median(ratios) if ratios else None,
                     "repeats": len(ts)})
    return rows


def run(robots=DEFAULT_ROBOTS, peers=DEFAULT_PEERS, repeats: int = REPEATS) -> dict:
    from .harness import environment, resolve_robots, resolve_systems

    specs = resolve_systems(peers)
    started = time.perf_counter()
    rows, notes = [], []
    for robot, path in resolve_robots(list(robots)):
        rows += _bench_robot(robot, path, specs, repeats, notes)
    env = environment(seed=0, configs=CONFIGS, mimic="independent")
    env.update(repeats=repeats, runtime_s=round(time.perf_counter() - started, 2),
               systems=list(specs), machine=platform.machine())
    return {"environment": env, "rows": rows, "notes": notes,
            "date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}


def markdown(report: dict) -> str:
    env = report["environment"]
    lines = ["# Peers benchmark: FK and Jacobians of every system, side by side", "",
             f"{env['configs_per_robot']} configurations per block, {env['repeats']} alternating "
             f"repeats, seed 0; {env['date_utc']}; `{env['command']}`; runtime {env['runtime_s']} s.",
             "", "Rows named `(adapter)` are timed through the adapter protocol (what the agreement "
             "tables call: every frame's pose; the end effector's `local_world_aligned` Jacobian), "
             "the others are the library's own loop without conversions (a peer's FK loop computes into "
             "its own data and reads no pose out; finite-screw's calls return every frame's pose). "
             "`ratio` is the median over "
             "repeats of (row / finite-screw (adapter)) in the same repeat: > 1 means finite-screw "
             "is faster. The machine is shared: trust ratios over absolute times.", ""]
    for quantity in ("fk", "jacobian"):
        rs = [r for r in report["rows"] if r["quantity"] == quantity]
        if not rs:
            continue
        lines += [f"## {'FK (every frame)' if quantity == 'fk' else 'Jacobian (end effector)'}", "",
                  "| robot | system | frames | µs per configuration | ratio to finite-screw |",
                  "|---|---|---|---|---|"]
        for r in rs:
            ratio = "" if r["ratio_to_finite_screw"] is None else f"{r['ratio_to_finite_screw']:.2f}"
            lines.append(f"| {r['robot']} | {r['system']} | {r['frames']} | "
                         f"{r['median_s_per_config'] * 1e6:.1f} | {ratio} |")
        lines.append("")
    if report["notes"]:
        lines += ["## Notes", ""] + [f"- {n}" for n in report["notes"]] + [""]
    lines += ["## Environment", "", "| | |", "|---|---|"]
    lines += [f"| {k} | `{v}` |" for k, v in env.items()] + [""]
    return "\n".join(lines)


def write(report: dict, out_dir) -> dict:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return {"md": write_text_atomic(out / "benchmark_peers.md", markdown(report)),
            "json": write_text_atomic(out / "benchmark_peers.json",
                                      json.dumps(report, indent=1, allow_nan=False) + "\n")}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m finite_screw.validation.bench_peers",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", default=None)
    p.add_argument("--out", default="results")
    add_arguments(p)
    return p


def main(args=None) -> int:
    """``args``: the ``finite-screw bench`` Namespace, or a list of strings."""
    from .adapters import UnknownPeerError

    if args is None or isinstance(args, (list, tuple)):
        args = _parser().parse_args(args)
    robots = [r for r in (getattr(args, "robots", None) or ",".join(DEFAULT_ROBOTS)).split(",") if r]
    peers = [p for p in (getattr(args, "peers", None) or ",".join(DEFAULT_PEERS)).split(",") if p]
    repeats = getattr(args, "peers_repeats", None) or REPEATS
    if repeats < 1:
        print("finite-screw bench: --peers-repeats must be >= 1", file=sys.stderr)
        return 2
    try:
        report = run(robots, peers, repeats)
    except (UnknownPeerError, KeyError, FileNotFoundError) as exc:
        print(f"finite-screw bench: {exc}", file=sys.stderr)
        return 2
    files = write(report, getattr(args, "out", "results") or "results")
    for r in report["rows"]:
        ratio = r["ratio_to_finite_screw"]
        print(f"  {r['robot']} {r['quantity']:8s} {r['system']:45s} "
              f"{r['median_s_per_config'] * 1e6:9.1f} us/config"
              + (f"  ratio {ratio:.2f}" if ratio is not None else ""))
    print("  wrote " + ", ".join(str(p) for p in files.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
