"""The scoreboard: every installed kinematics library, its agreement and its speed, in one table.

    finite-screw validate --robots all --configs 200 --peers all --jobs 2 --out results/scoreboard
    python -m finite_screw.validation.scoreboard --out results [--sweep results/scoreboard]

Reads the all-peers sweep's ``agreement.json`` (``--sweep``, default
``OUT/scoreboard``) and writes ``OUT/scoreboard.md``, ``OUT/scoreboard.json`` and
``OUT/scoreboard.png`` atomically. Per library (docs/peers.md describes each):

- its version, the formats it reads, its Jacobian references (or "FK only"),
  whether it follows mimic joints, its tolerance class;
- the registry's URDFs it loaded out of those the sweep tried, and how many of those
  agree with the majority (no record names it the outlier, ``compare.attribute_outliers``);
- its worst FK (position, rotation) and Jacobian errors against finite-screw (and
  finite-screw's own against Pinocchio);
- every load failure, skip and disagreement, with its reason, and for a fault of the
  library the minimal file and the probe test that pin it (:data:`KNOWN_DEFECTS`);
- the speed of its fastest FK path on panda, at batch 1 and batch 1000, through its
  own loops (``native_loops``, validation/adapters/base.py) and its adapter, measured
  here in the same process as finite-screw's and Pinocchio's.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
import warnings
from datetime import datetime, timezone
from functools import lru_cache
from pathlib import Path

import numpy as np

from ._io import write_text_atomic
from .defects import KNOWN_DEFECTS, PITFALLS, attribute, attribute_load_failure

__all__ = ["DISTRIBUTIONS", "KNOWN_DEFECTS", "PITFALLS", "board", "corpus_rows", "speed", "render", "main"]

#: The distribution that carries each system (its version in the table).
DISTRIBUTIONS = {"finite-screw": "finite-screw", "pinocchio": "pin", "pytorch-kinematics": "pytorch_kinematics",
                 "mujoco": "mujoco", "drake": "drake", "pybullet": "pybullet",
                 "roboticstoolbox": "roboticstoolbox-python", "kinpy": "kinpy", "ikpy": "ikpy",
                 "yourdfpy": "yourdfpy", "urchin": "urchin", "pytransform3d": "pytransform3d",
                 "mjx": "mujoco-mjx"}

SPEED_ROBOT = "panda"
BATCHES = (1, 1000)


def _version(system: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(DISTRIBUTIONS.get(system, system))
    except PackageNotFoundError:
        return "not installed"


@lru_cache(maxsize=None)  # asked once per record, hundreds of records per robot
def _model_path(robot: str):
    from finite_screw import registry

    try:
        return registry.model_path(robot)
    except (KeyError, ValueError, FileNotFoundError):
        return None


def board(data: dict) -> list[dict]:
    """One row per system of an ``agreement.json``: what it loaded, agreed on, its worst
    errors against finite-screw, and its attributed failures, skips and disagreements."""
    from .adapters import adapter_class

    env, records = data.get("environment", {}), data.get("records", [])
    systems = env.get("systems") or sorted({r["a"] for r in records} | {r["b"] for r in records})
    robots = sorted({r["robot"] for r in records} | {f["robot"] for f in data.get("load_failures", [])}
                    | {s["robot"] for s in data.get("skipped", [])})
    rows = []
    for system in systems:
        try:
            cls = adapter_class(system)
        except ImportError:
            cls = None
        mine = [r for r in records if system in (r["a"], r["b"])]
        compared = {r["robot"] for r in mine}
        failures = [f for f in data.get("load_failures", []) if f["system"] == system]
        skips = [s for s in data.get("skipped", []) if s["system"] == system]
        outliers = [r for r in mine if r.get("outlier") == system]
        against = "pinocchio" if system == "finite-screw" else "finite-screw"
        vs = [r for r in mine if {r["a"], r["b"]} == {system, against}]

        def worst(prefix):
            errs = [float(r["max_error"]) for r in vs if r["quantity"].startswith(prefix)]
            return max(errs) if errs else None

        disagreements = []
        for r in outliers:
            text = f"{r['quantity']} {r.get('worst_frame')} {r.get('worst_regime')}"
            disagreements.append({"robot": r["robot"], "mimic": r.get("mimic"), "pair": f"{r['a']}-{r['b']}",
                                  "quantity": r["quantity"], "max_error": r["max_error"],
                                  "worst_frame": r.get("worst_frame"), "worst_regime": r.get("worst_regime"),
                                  "attribution": attribute(system, text, _model_path(r["robot"]))})
        rows.append({
            "system": system, "version": _version(system),
            "formats": list(getattr(cls, "formats", ())) if cls else [],
            "references": list(getattr(cls, "references", ())) if cls else [],
            "follows_mimic": bool(getattr(cls, "follows_mimic", False)) if cls else None,
            "tolerance_class": getattr(cls, "tolerance_class", "float64") if cls else None,
            "robots_tried": len(robots), "robots_loaded": len(compared),
            "robots_agreeing": len(compared - {r["robot"] for r in outliers}),
            "worst_against": against, "worst_fk_position": worst("fk_position"),
            "worst_fk_rotation": worst("fk_rotation"), "worst_jacobian": worst("jacobian"),
            "load_failures": [{**f, "attribution": attribute_load_failure(system, f.get("error", ""),
                                                                         _model_path(f["robot"]))} for f in failures],
            "skips": skips, "disagreements": disagreements,
        })
    return rows


def corpus_rows(corpus: dict) -> list[dict]:
    """Per library and format, the MJCF and SDF corpus (``corpus_agreement.json`` of
    ``python -m finite_screw.validation.corpus``): articulated files tried, loaded, agreeing
    (pose within the corpus tolerance of the others) and the worst pose error. The
    libraries that read URDF only have no row."""
    tol = float(corpus.get("pose_tol", 1e-10))
    mjcf = [x for x in corpus.get("mjcf", []) if x.get("status") != "not articulated"]
    sdf = corpus.get("sdf", [])

    def row(system, fmt, tried, loaded, agreeing, poses):
        poses = [float(p) for p in poses if p is not None]
        return {"system": system, "format": fmt, "tried": tried, "loaded": loaded, "compared": len(poses),
                "agreeing": agreeing, "worst_pose": max(poses) if poses else None}

    rows = []
    if mjcf:
        # The sweep reads a file with finite-screw only where MuJoCo compiles it (the others
        # miss mesh files, recorded in corpus_agreement.md).
        compiled = [x for x in mjcf if x["status"] != "not compiled by MuJoCo"]
        ours = [x for x in compiled if "pose" in x]
        rows.append(row("finite-screw", "mjcf", len(compiled), len(ours),
                        sum(x["status"] == "agrees" for x in ours), [x["pose"] for x in ours]))
        rows.append(row("mujoco", "mjcf", len(mjcf), len(compiled), sum(x["status"] == "agrees" for x in compiled),
                        [x.get("pose") for x in compiled]))
        for key, system in (("pinocchio", "pinocchio"), ("pytorch_kinematics", "pytorch-kinematics")):
            tried = [x[key] for x in mjcf if isinstance(x.get(key), dict)]
            ok = [t for t in tried if t.get("status") == "ok"]
            rows.append(row(system, "mjcf", len(tried), len(ok),
                            sum(t.get("pose") is not None and float(t["pose"]) <= tol for t in ok),
                            [t.get("pose") for t in ok]))
    if sdf:
        rows.append(row("finite-screw", "sdf", len(sdf), sum("nq" in x for x in sdf),
                        sum(x["status"] == "agrees" for x in sdf), [x.get("pose") for x in sdf]))
        parsed = [x for x in sdf if x["status"] != "not parsed by Drake"]
        rows.append(row("drake", "sdf", len(sdf), len(parsed), sum(x["status"] == "agrees" for x in parsed),
                        [x.get("pose") for x in parsed]))
    return rows


# ---------------------------------------------------------------------- speed


def _time(loop, P, repeats: int) -> float:
    loop(P)  # untimed: first-call costs (a JIT's compile, caches)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        loop(P)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def speed(systems, robot: str = SPEED_ROBOT, batches=BATCHES, repeats: int = 7) -> dict:
    """``{system: {batch: {"label", "s_per_batch", "vs_fs", "vs_pin"}}}``: each system's
    fastest FK path on ``robot`` (its native loops and its adapter's ``fk`` of every
    common frame) on the same configurations (the harness's sampler, seed 0). First
    each path is timed alone to pick the fastest per system and batch; then the picked
    paths are timed in ``repeats`` alternating rounds (each round every system once, in
    a rotated order): ``s_per_batch`` is the median over rounds, ``vs_fs`` / ``vs_pin``
    the medians of the per-round ratios to finite-screw's and Pinocchio's time of the
    same round (a block of calls lasting >= 2 ms). A system that does not load is
    absent, with its reason under ``"_notes"``."""
    from finite_screw import registry

    from .adapters import load_adapter
    from .sampling import sample

    path = registry.model_path(robot)
    fs = load_adapter("finite-screw", path, mimic=False)
    Q = sample(fs.joint_types, fs.lower, fs.upper, max(batches), 0).Q
    adapters, notes = {}, []
    for system in systems:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                adapters[system] = fs if system == "finite-screw" else load_adapter(
                    system, path, mimic=False, joint_names=list(fs.joint_names))
        except Exception as exc:
            notes.append(f"{system}: not timed ({type(exc).__name__}: {' '.join(str(exc).split())[:160]})")
    frames = [f for f in fs.frame_names if all(f in a.frame_names for a in adapters.values())]
    ee = registry.end_effector(robot) or frames[-1]
    out, picked = {}, {}  # picked[batch][system] = (loop, P, calls per timed block)
    for system, ad in adapters.items():
        loops = {f"{system} (adapter fk, {len(frames)} frames)": (lambda Q: Q, lambda P, ad=ad: ad.fk(P, frames))}
        try:
            for (label, quantity), pair in ad.native_loops(frames, ee).items():
                if quantity == "fk":
                    loops[label] = pair
        except Exception as exc:
            notes.append(f"{system}: no native loop ({type(exc).__name__}: {exc})")
        best = {}
        for label, (prepare, loop) in loops.items():
            for batch in batches:
                try:
                    P = prepare(np.ascontiguousarray(Q[:batch]))
                    t = _time(loop, P, 3 if batch < 100 else 1)
                except Exception as exc:
                    notes.append(f"{system}: {label} at batch {batch} raised {type(exc).__name__}: {exc}")
                    continue
                if batch not in best or t < best[batch]["s_per_batch"]:
                    best[batch] = {"label": label, "s_per_batch": t}
                    # calls per timed block: >= 2 ms, so a microsecond call is not timer noise
                    picked.setdefault(batch, {})[system] = (loop, P, max(1, int(2e-3 / max(t, 1e-9))))
        out[system] = best
    for batch, chosen in picked.items():  # the alternating rounds
        names = list(chosen)
        times = {n: [] for n in names}
        for r in range(repeats):
            for n in names[r % len(names):] + names[:r % len(names)]:
                loop, P, calls = chosen[n]
                t0 = time.perf_counter()
                for _ in range(calls):
                    loop(P)
                times[n].append((time.perf_counter() - t0) / calls)
        for n in names:
            row = out[n][batch]
            row["s_per_batch"] = statistics.median(times[n])
            for key, ref in (("vs_fs", "finite-screw"), ("vs_pin", "pinocchio")):
                if ref in times:
                    row[key] = statistics.median(t / b for t, b in zip(times[n], times[ref]))
    out["_notes"] = notes
    out["_robot"] = robot
    out["_frames"] = len(frames)
    return out


# ---------------------------------------------------------------------- report


def _e(x) -> str:
    return "-" if x is None else f"{float(x):.1e}"


def _t(x) -> str:
    if x is None:
        return "-"
    return f"{x * 1e6:.1f} µs" if x < 1e-3 else (f"{x * 1e3:.1f} ms" if x < 1 else f"{x:.2f} s")


def render(rows: list[dict], times: dict, env: dict, sweep_env: dict, corpus: list[dict] = ()) -> str:
    lines = ["# Scoreboard: every installed kinematics library against the others", "",
             f"Made by `python -m finite_screw.validation.scoreboard` on {env['date_utc']} "
             f"({env['machine']}; Python {env['python']}, numpy {env['numpy']}).",
             f"Agreement: `{sweep_env.get('command', 'finite-screw validate')}` "
             f"({sweep_env.get('date_utc', '?')[:19]}, {sweep_env.get('configs_per_robot', '?')} configurations "
             f"per robot, seed {sweep_env.get('seed', '?')}, {sweep_env.get('runtime_s', '?')} s, "
             f"{sweep_env.get('execution', '')}). Conventions and pitfalls of each library: "
             "[docs/peers.md](../docs/peers.md); the figure: [scoreboard.png](scoreboard.png).", "",
             "## The table", "",
             "A robot *agrees* when no record of it names the library the outlier (the majority vote of "
             "`compare.attribute_outliers`). Worst errors are against finite-screw (finite-screw's against "
             "Pinocchio), over every robot, frame, configuration and reference it reports. "
             f"FK speed: the fastest of the library's own FK loops and its adapter, on {times.get('_robot')} "
             f"({times.get('_frames')} frames), per batch: the median of alternating rounds (every library "
             "once a round); ratios are the medians of the per-round ratios to finite-screw's and Pinocchio's "
             "fastest path (> 1: the library is slower). A library's own loop computes FK into its own data "
             "and reads no pose out, while finite-screw's calls return every frame's pose (the core "
             "benchmark's Pinocchio row reads one pose a configuration: [benchmark.md](benchmark.md)). The "
             "machine is shared: trust the ratios over the times.", "",
             "| library | version | formats | Jacobians | mimic | tolerance | URDFs loaded | agreeing | "
             "worst FK pos (m) | worst FK rot (rad) | worst Jacobian | FK batch 1 | vs fs / pin | "
             "FK batch 1000 | vs fs / pin |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        t = times.get(r["system"], {})
        cells = []
        for b in BATCHES:
            x = t.get(b, {}).get("s_per_batch")
            vs_fs, vs_pin = t.get(b, {}).get("vs_fs"), t.get(b, {}).get("vs_pin")
            ratio = (f"{vs_fs:.2g} / {vs_pin:.2g}" if vs_fs and vs_pin else "-")
            cells += [_t(x), ratio]
        lines.append(f"| {r['system']} | {r['version']} | {', '.join(r['formats'])} | "
                     f"{', '.join(r['references']) if r['references'] else 'FK only'} | "
                     f"{'follows' if r['follows_mimic'] else 'no'} | {r['tolerance_class']} | "
                     f"{r['robots_loaded']}/{r['robots_tried']} | {r['robots_agreeing']}/{r['robots_loaded']} | "
                     f"{_e(r['worst_fk_position'])} | {_e(r['worst_fk_rotation'])} | {_e(r['worst_jacobian'])} | "
                     + " | ".join(cells) + " |")
    lines += ["", "## FK paths timed", "", "| library | batch | fastest path | time per batch |", "|---|---|---|---|"]
    for r in rows:
        for b in BATCHES:
            x = times.get(r["system"], {}).get(b)
            if x:
                lines.append(f"| {r['system']} | {b} | {x['label']} | {_t(x['s_per_batch'])} |")
    lines += ["", "## The MJCF and SDF corpus", ""]
    if corpus:
        lines += ["From `python -m finite_screw.validation.corpus` ([corpus_agreement.md](corpus_agreement.md), "
                  "which gives each file's verdict and each load failure's reason): the articulated files "
                  "of the corpus packages, example-robot-data's SDFs and robots/sdf/; *agreeing*: every "
                  "body's pose within the corpus tolerance of the others' (of the files *compared*: loaded by "
                  "another system too). The libraries not listed read URDF only.",
                  "", "| library | format | files | loaded | compared | agreeing | worst pose |",
                  "|---|---|---|---|---|---|---|"]
        lines += [f"| {c['system']} | {c['format'].upper()} | {c['tried']} | {c['loaded']} | {c['compared']} | "
                  f"{c['agreeing']} | "
                  f"{_e(c['worst_pose'])} |" for c in corpus]
    else:
        lines.append("No corpus sweep found (`python -m finite_screw.validation.corpus --out results`).")
    # Each defect once, with an id the disagreement lines cite.
    defects = {}
    for r in rows:
        for d in r["disagreements"]:
            a = d["attribution"]
            if a:
                entry = defects.setdefault((r["system"], a["reason"]), {"id": f"D{len(defects) + 1}", "a": a,
                                                                        "robots": set()})
                entry["robots"].add(d["robot"])
    lines += ["", "## Defects found", ""]
    if defects:
        lines += ["Each library defect that explains a disagreement below, once: its mechanism, the minimal "
                  "file that shows it and the probe test that pins it (validation/defects.py; docs/peers.md).",
                  "", "| id | library | defect | minimal file | probe | robots it explains |", "|---|---|---|---|---|---|"]
        for (system, _), e in defects.items():
            lines.append(f"| {e['id']} | {system} | {e['a']['reason']} | `{e['a']['file']}` | `{e['a']['probe']}` | "
                         f"{len(e['robots'])} |")
    else:
        lines.append("None.")
    lines += ["", "## Disagreements", "",
              "One line per library, robot and cause: the records (system pair x quantity) in which "
              "the majority vote names the library the outlier, and the worst of them.", ""]
    any_dis = False
    for r in rows:
        groups = {}
        for d in r["disagreements"]:
            a = d["attribution"]
            groups.setdefault((d["robot"], d["mimic"], a["reason"] if a else None), []).append(d)
        for (robot, mimic, reason), ds in groups.items():
            any_dis = True
            worst = max(ds, key=lambda d: float(d["max_error"]))
            why = f"defect {defects[r['system'], reason]['id']}" if reason else "**not attributed**"
            quantities = ", ".join(sorted({d["quantity"] for d in ds}))
            lines.append(f"- **{r['system']}** on {robot} ({mimic}): {len(ds)} record(s) ({quantities}); worst "
                         f"{worst['quantity']} {float(worst['max_error']):.1e} at {worst['worst_frame']} "
                         f"({worst['worst_regime']}): {why}.")
    if not any_dis:
        lines.append("None: every library agrees with the majority on every robot it loaded.")
    lines += ["", "## Load failures and skips", ""]
    any_fail = False
    for r in rows:
        causes = {}  # one line per library and cause
        for f in r["load_failures"]:
            a = f["attribution"]
            causes.setdefault(a["reason"] if a else " ".join(str(f["error"]).split()), []).append(f)
        for _, group in causes.items():
            any_fail = True
            a = group[0]["attribution"]
            if a is None:
                why = "**not attributed**"
            elif a.get("fault") == "file":
                why = f"the file's fault: {a['reason']}"
            else:
                why = f"{a['reason']}; minimal file `{a['file']}`, probe `{a['probe']}`"
            where = ", ".join(f"{f['robot']} ({f.get('mimic')})" for f in group)
            error = " ".join(str(group[0]["error"]).split())
            lines.append(f"- **{r['system']}** failed to load {where}: `{error[:200]}`: {why}.")
        reasons = {}
        for s in r["skips"]:
            reasons.setdefault(s["reason"], []).append(f"{s['robot']} ({s.get('mimic')})")
        for reason, where in reasons.items():
            any_fail = True
            lines.append(f"- **{r['system']}** skipped {len(where)}: {', '.join(where[:6])}"
                         f"{' ...' if len(where) > 6 else ''}: {reason}")
    if not any_fail:
        lines.append("None.")
    lines += ["", "## Pitfalls pinned by probes (not hit by this corpus, or handled by the adapter)", "",
              "| library | pitfall | minimal file | probes |", "|---|---|---|---|"]
    for system, (what, file, probe) in PITFALLS.items():
        lines.append(f"| {system} | {what} | `{file}` | `{probe}` |")
    if times.get("_notes"):
        lines += ["", "## Notes", ""] + [f"- {n}" for n in times["_notes"]]
    lines += ["", "## Environment", "", f"- machine: {env['machine']}", f"- date (UTC): {env['date_utc']}",
              "- versions: " + ", ".join(f"{r['system']} {r['version']}" for r in rows), ""]
    return "\n".join(lines)


def write(out, sweep=None, repeats: int = 7) -> dict:
    from .plots import write_scoreboard_figure

    out = Path(out)
    sweep = Path(sweep) if sweep else out / "scoreboard"
    data = json.loads((sweep / "agreement.json").read_text())
    out.mkdir(parents=True, exist_ok=True)
    corpus_file = out / "corpus_agreement.json"
    corpus = corpus_rows(json.loads(corpus_file.read_text())) if corpus_file.exists() else []
    rows = board(data)
    times = speed([r["system"] for r in rows], repeats=repeats)
    env = {"date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
           "machine": f"{platform.platform()}, {platform.processor() or platform.machine()}",
           "python": platform.python_version(), "numpy": np.__version__}
    result = {"environment": env, "sweep_environment": data.get("environment", {}), "rows": rows, "corpus": corpus,
              "speed": {k: ({str(b): v for b, v in t.items()} if isinstance(t, dict) else t)
                        for k, t in times.items()}}
    write_text_atomic(out / "scoreboard.json", json.dumps(result, indent=1, default=str))
    write_text_atomic(out / "scoreboard.md", render(rows, times, env, data.get("environment", {}), corpus))
    write_scoreboard_figure(result, out / "scoreboard.png")
    return result


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m finite_screw.validation.scoreboard", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="results", help="folder of scoreboard.{md,json,png}")
    p.add_argument("--sweep", default=None, help="folder of the all-peers sweep's agreement.json "
                                                 "(default OUT/scoreboard)")
    p.add_argument("--repeats", type=int, default=7, help="alternating rounds of the FK timing (every library once a round)")
    args = p.parse_args(argv)
    try:
        result = write(args.out, args.sweep, args.repeats)
    except FileNotFoundError as exc:
        print(f"scoreboard: no sweep to read ({exc}); run finite-screw validate --peers all first",
              file=sys.stderr)
        return 2
    bad = [d for r in result["rows"] for d in r["disagreements"] if not d["attribution"]]
    failed = [f for r in result["rows"] for f in r["load_failures"] if not f["attribution"]]
    print(f"scoreboard: {len(result['rows'])} systems -> {Path(args.out) / 'scoreboard.md'}"
          + (f"; {len(bad)} disagreement(s) not attributed" if bad else "")
          + (f"; {len(failed)} load failure(s) not attributed" if failed else ""))
    return 1 if bad or failed else 0


if __name__ == "__main__":
    sys.exit(main())
