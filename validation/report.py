"""Write a :class:`~validation.harness.Result` as agreement.{md,csv,json,png}.

Every file is written atomically: into a temporary file in the output
folder, then ``os.replace``-d over the final name.  A reader (or a crash, or
an exception in a writer) never sees a half-written report; at worst an old
complete file stays in place.

``agreement.json`` is ``{"environment", "records", "load_failures",
"skipped", "notes"}``: records as :class:`~validation.harness.Record`
(``robot a b quantity configs max_error median_error p99_error tolerance
agrees outlier mimic``, plus ``worst_frame`` and ``worst_regime``), load
failures as ``robot system error`` plus ``mimic`` and ``stage`` ('load' or
'compute').  A non-finite error (a system returned NaN) is written as the
string ``"inf"``, keeping the file strict JSON.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, fields
from pathlib import Path

from . import plots
from ._io import write_atomic
from .harness import Record, Result

__all__ = ["write_atomic", "write_report", "markdown", "FILES"]

FILES = ("agreement.md", "agreement.csv", "agreement.json", "agreement.png", "agreement_robots.png")
_SHORT = {"fk_position": "FK position (m)", "fk_rotation": "FK rotation (rad)",
          "jacobian_world": "J world", "jacobian_local": "J local",
          "jacobian_local_world_aligned": "J local_world_aligned"}


def _num(x) -> str:
    if x is None:
        return ""
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return f"{x:.2e}" if isinstance(x, float) else str(x)


def _json_safe(obj):
    """Non-finite floats become the strings 'inf' / 'nan' (strict JSON)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def pairs_of(result: Result) -> list[tuple[str, str]]:
    """Every pair of the run's systems, in the order the harness compares them."""
    systems = result.systems
    seen = {(r.a, r.b) for r in result.records}
    ordered = [(a, b) for i, a in enumerate(systems) for b in systems[i + 1:]]
    return [p for p in ordered if p in seen] + sorted(seen - set(ordered))


def _quantities(result: Result) -> list[str]:
    from .harness import QUANTITIES

    names = [q.name for q in QUANTITIES]
    return names + sorted({r.quantity for r in result.records} - set(names))


def _one_line(text: str, limit: int = 160) -> str:
    text = " ".join(str(text).split()).replace("|", "\\|")
    return text if len(text) <= limit else text[:limit - 3] + "..."


# --------------------------------------------------------------------------
# Markdown


def _matrix(result: Result, kind: str) -> list[str]:
    """Systems x systems: worst max error over robots and quantities of ``kind``."""
    systems = result.systems
    lines = ["| | " + " | ".join(systems) + " |", "|---|" + "---|" * len(systems)]
    for a in systems:
        cells = []
        for b in systems:
            rs = [r for r in result.records if {r.a, r.b} == {a, b} and a != b
                  and r.quantity.startswith(kind)]
            if a == b:
                cells.append("-")
            elif not rs:
                cells.append("")
            else:
                w = max(rs, key=lambda r: r.max_error / r.tolerance)
                ok = sum(r.agrees for r in rs)
                cells.append(f"{_num(w.max_error)} ({ok}/{len(rs)})" + ("" if ok == len(rs) else " **x**"))
        lines.append(f"| **{a}** | " + " | ".join(cells) + " |")
    return lines


def markdown(result: Result) -> str:
    env = result.environment
    recs = result.records
    quantities = _quantities(result)
    pairs = pairs_of(result)
    lines = ["# finite-screw agreement report", ""]

    robots_done = sorted({r.robot for r in recs})
    named = result.outliers()
    if not recs:
        verdict = "no two systems were compared on any robot."
    elif result.ok:
        verdict = (f"every system present agrees on all {len(robots_done)} robots compared "
                   f"({len(recs)} records); no outlier, no fault.")
    else:
        bits = []
        fs_bad = [r for r in recs if "finite-screw" in (r.a, r.b) and not r.agrees]
        if fs_bad:
            against = sorted({r.b if r.a == "finite-screw" else r.a for r in fs_bad})
            bits.append(f"finite-screw **disagrees** with {', '.join(against)} on "
                        f"{len({r.robot for r in fs_bad})} robot(s)")
        if named:
            bits.append("outlier(s): " + ", ".join(f"**{s}**" for s in sorted(named)))
        faults = sorted({f.system for f in result.faults()})
        if faults:
            bits.append("fault(s) from " + ", ".join(f"**{s}**" for s in faults))
        bad = [r for r in recs if not r.agrees]
        if bad:
            w = max(bad, key=lambda r: r.max_error / r.tolerance)
            bits.append(f"{len(bad)} record(s) over tolerance; worst {w.robot} {w.a} vs {w.b} "
                        f"{w.quantity} ({w.mimic}) {w.max_error:.2e} > {w.tolerance:.0e}")
        verdict = "; ".join(bits) + "."
    fs_failed = sorted({f.robot for f in result.load_failures if f.system == "finite-screw"})
    if fs_failed:
        verdict += f" finite-screw could not load: {', '.join(fs_failed)}."
    lines += [f"**Verdict:** {verdict}", "", "## Verdict per system", "",
              "| system | tolerance class | verdict |", "|---|---|---|"]
    classes = dict(env.get("tolerance_classes", {}))
    for system, text in result.verdicts().items():
        lines.append(f"| {system} | {classes.get(system, '')} | {_one_line(text, 400)} |")
    lines += ["", "## Pair matrix", "",
              "Worst max error of each pair over every robot (worst relative to its tolerance), "
              "and (records within tolerance / records); **x**: some over tolerance.", "",
              "FK (position m, rotation rad):", ""] + _matrix(result, "fk") + [
              "", "Jacobians (every reference):", ""] + _matrix(result, "jacobian") + [""]

    lines += ["## Environment", "", "| | |", "|---|---|"]
    for k, v in env.items():
        if k != "tolerances":
            lines.append(f"| {k} | `{_one_line(v, 300)}` |")
    lines.append("")

    tol = env.get("tolerances", {})
    table = tol.get("classes", {})
    lines += ["## Tolerances", "",
              "Each system declares a tolerance class; a pair is held to the looser of its two.",
              "", "| class | FK (m, rad) | Jacobians | why |", "|---|---|---|---|",
              f"| float64 | {_num(table.get('float64', {}).get('fk', tol.get('float64 pairs, FK')))} | "
              f"{_num(table.get('float64', {}).get('jacobian', tol.get('float64 pairs, Jacobian')))} | "
              "parses and computes in float64 (set by `--fk-tol` / `--jac-tol`) |",
              f"| float32-parse | {_num(tol.get('pairs with pytorch-kinematics'))}"
              f" | {_num(tol.get('pairs with pytorch-kinematics'))} | rounds every URDF offset "
              "to float32 (u = 6e-8) before computing in float64 (pytorch-kinematics): ~10 joints "
              "x u x lever arms of ~2 m bound it near 1e-6; measured ~1e-7 (panda). Not scaled "
              "by the options. |",
              "",
              "Per configuration the error is the max over frames (FK: distance of the origins; "
              "rotation: geodesic angle of R_a^T R_b via atan2) or over frames and entries "
              "(Jacobians, rows (v; w)). Figures are max / median / p99 over configurations.",
              "",
              "**Mimic joints.** `independent`: every system treats mimic followers as their own "
              "DoF (every pair comparable). `followed`: the systems that can (finite-screw, "
              "Pinocchio) drive followers from their leaders; the others are skipped on robots "
              "with mimic joints (see Skipped).", ""]

    lines += ["## Summary per pair", "",
              "| pair | mimic | quantity | robots | agree | worst max error | at robot | tolerance |",
              "|---|---|---|---|---|---|---|---|"]
    for a, b in pairs:
        for mode in ("independent", "followed"):
            for q in quantities:
                rs = [r for r in recs if (r.a, r.b) == (a, b) and r.mimic == mode
                      and r.quantity == q]
                if not rs:
                    continue
                w = max(rs, key=lambda r: r.max_error)
                lines.append(f"| {a} vs {b} | {mode} | {q} | {len(rs)} | "
                             f"{sum(r.agrees for r in rs)} | {_num(w.max_error)} | {w.robot} | "
                             f"{_num(w.tolerance)} |")
    lines.append("")

    lines += ["## Per robot", "",
              "Max error per quantity (`-`: not supported by a system of the pair); "
              "a cell marked **x** is over tolerance.", "",
              "| robot | mimic | pair | configs | " + " | ".join(_SHORT.get(q, q) for q in quantities)
              + " | agrees | outlier |",
              "|---|---|---|---|" + "---|" * len(quantities) + "---|---|"]
    robots = sorted({r.robot for r in recs})
    for robot in robots:
        for mode in ("independent", "followed"):
            for a, b in pairs:
                rs = {r.quantity: r for r in recs if r.robot == robot and r.mimic == mode
                      and (r.a, r.b) == (a, b)}
                if not rs:
                    continue
                cells = []
                for q in quantities:
                    r = rs.get(q)
                    cells.append("-" if r is None else
                                 _num(r.max_error) + ("" if r.agrees else " **x**"))
                outliers = sorted({r.outlier for r in rs.values() if r.outlier})
                n = next(iter(rs.values())).configs
                lines.append(f"| {robot} | {mode} | {a} vs {b} | {n} | " + " | ".join(cells)
                             + f" | {'yes' if all(r.agrees for r in rs.values()) else 'NO'} | "
                             f"{', '.join(outliers)} |")
    lines.append("")

    lines += ["## Load failures", ""]
    if result.load_failures:
        lines += ["| robot | system | mimic | stage | error |", "|---|---|---|---|---|"]
        for f in result.load_failures:
            lines.append(f"| {f.robot} | {f.system} | {f.mimic} | {f.stage} | {_one_line(f.error)} |")
    else:
        lines.append("None.")
    lines.append("")

    lines += ["## Skipped", ""]
    if result.skipped:
        lines += ["| robot | system | mimic | reason |", "|---|---|---|---|"]
        for s in result.skipped:
            lines.append(f"| {s.robot} | {s.system} | {s.mimic} | {_one_line(s.reason)} |")
    else:
        lines.append("None.")
    lines.append("")

    lines += ["## Outliers", "",
              "With three or more systems, the largest group that agrees pairwise, when it is a "
              "strict majority and unique, is right; each system outside it is named. Faults "
              "(non-finite values, non-rigid poses, wrong shapes) are attributed without a vote "
              "(see Load failures, stage `fault`).", ""]
    out = sorted({(r.robot, r.mimic, r.quantity, r.outlier) for r in recs if r.outlier})
    if out:
        lines += ["| robot | mimic | quantity | outlier |", "|---|---|---|---|"]
        lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in out]
    else:
        lines.append("None.")
    lines.append("")

    if result.notes:
        lines += ["## Notes", ""] + [f"- {_one_line(n, 400)}" for n in result.notes] + [""]
    return "\n".join(lines)


# --------------------------------------------------------------------------
# CSV / JSON (the figures: validation/plots.py)


def _write_csv(result: Result, f) -> None:
    names = [fl.name for fl in fields(Record)]
    w = csv.DictWriter(f, fieldnames=names, lineterminator="\n")
    w.writeheader()
    for r in result.records:
        w.writerow(asdict(r))


def _write_json(result: Result, f) -> None:
    json.dump(_json_safe(result.to_dict()), f, indent=1, allow_nan=False)
    f.write("\n")


def write_report(result: Result, out_dir) -> dict[str, Path]:
    """Write the report's files (``FILES``) into ``out_dir`` (created if needed); the figures are
    validation/plots.py's, drawn from the same records as agreement.json."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    text = markdown(result)
    return {
        "md": write_atomic(out / "agreement.md", lambda f: f.write(text)),
        "csv": write_atomic(out / "agreement.csv", lambda f: _write_csv(result, f)),
        "json": write_atomic(out / "agreement.json", lambda f: _write_json(result, f)),
        **plots.write_agreement_figures(_json_safe(result.to_dict()), out),
    }
