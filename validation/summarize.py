"""Regenerate the README's results summary from the JSON files in results/.

    python -m finite_screw.validation.summarize [--results results] [--readme README.md]

The block between ``<!-- summary:start -->`` and ``<!-- summary:end -->`` is
rewritten; nothing in it is typed by hand. A missing results file leaves its
part out rather than inventing numbers.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ._io import write_text_atomic

START, END = "<!-- summary:start -->", "<!-- summary:end -->"


def _load(path: Path):
    return json.loads(path.read_text()) if path.exists() else None


def _agreement(data: dict) -> list[str]:
    env = data["environment"]
    records = data["records"]
    robots = sorted({r["robot"] for r in records})
    lines = [
        "### Agreement ([results/agreement.md](results/agreement.md))",
        "",
        f"{len(robots)} robots, {env['configs_per_robot']} configurations each (seed {env['seed']}, "
        f"{env['dtype']}), "
        + ", ".join(f"{k} {env[k]}" for k in ("pinocchio", "pytorch-kinematics", "mujoco", "drake") if env.get(k))
        + f", {env.get('execution', 'serial')}, {env['runtime_s']:.0f} s, {env['date_utc'][:10]}; "
        "`make validate` regenerates it.",
        "",
        *[f"- **{system}**: {verdict}" for system, verdict in data.get("verdicts", {}).items()],
        "",
        "| pair | mimic | robots | records within tolerance | worst FK position (m) | worst FK rotation (rad) | worst Jacobian | tolerance FK / Jacobian |",
        "|---|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        groups.setdefault((r["a"], r["b"], r["mimic"]), []).append(r)
    for (a, b, mimic), rs in sorted(groups.items()):
        def worst(prefix):
            vals = [r["max_error"] for r in rs if r["quantity"].startswith(prefix)]
            return f"{max(vals):.1e}" if vals else "-"

        tol_fk = max(r["tolerance"] for r in rs if r["quantity"].startswith("fk"))
        tol_j = [r["tolerance"] for r in rs if r["quantity"].startswith("jacobian")]
        ok = sum(r["agrees"] for r in rs)
        lines.append(
            f"| {a} vs {b} | {mimic} | {len({r['robot'] for r in rs})} | {ok}/{len(rs)} | "
            f"{worst('fk_position')} | {worst('fk_rotation')} | {worst('jacobian')} | "
            f"{tol_fk:.0e} / {max(tol_j):.0e} |"
        )
    fails: dict[tuple[str, str], list[str]] = {}
    for f in data.get("load_failures", []):
        fails.setdefault((f["system"], f.get("mimic", "")), []).append(f["robot"])
    if fails:
        lines.append("")
        lines.append("Load failures: " + "; ".join(
            f"{system} ({mimic}): {', '.join(sorted(set(rs)))}"
            for (system, mimic), rs in sorted(fails.items())) + ".")
    outliers = sorted({(r["robot"], r["outlier"]) for r in records if r.get("outlier")})
    if outliers:
        lines.append("")
        lines.append("Outliers named: " + ", ".join(f"{o} on {rb}" for rb, o in outliers) + ".")
    return lines


def _core(data: dict) -> list[str]:
    env = data["environment"]
    lines = [
        "### Group laws ([results/core_residuals.md](results/core_residuals.md))",
        "",
        f"Worst residual over {env['cases']} random finite screws per property (seed {env['seed']}, "
        f"{env['date_utc'][:10]}; `python -m finite_screw.validation.core_residuals`):",
        "",
        "| property | Eq. | measure | worst |",
        "|---|---|---|---|",
    ]
    for p in data["properties"]:
        cells = [p["property"], p["equation"], p["measure"]]
        cells = [c.replace("|", "\\|") for c in cells]
        lines.append(f"| {cells[0]} | {cells[1]} | {cells[2]} | {p['worst']:.2g} |")
    return lines


def _float32(data: dict) -> list[str]:
    rows = data.get("robots") or []
    if not rows:
        return []
    worst = {}
    for key in ("fk_position_m", "fk_rotation_rad", "jacobian"):
        worst[key] = max((r[base][key], r["robot"], base) for r in rows
                         for base in ("fixed_base", "floating_base") if base in r)
    fmt = lambda w: f"{w[0]:.1e} ({w[1]}, {w[2].replace('_', ' ')})"
    return [
        "### float32 ([results/float32_error.md](results/float32_error.md))",
        "",
        f"The torch backend in float32 against float64 over {len(rows)} robots "
        "(`python -m finite_screw.validation.float32_error`): worst FK position "
        f"{fmt(worst['fk_position_m'])} m, rotation {fmt(worst['fk_rotation_rad'])} rad, "
        f"Jacobian entry {fmt(worst['jacobian'])}; target {data.get('target_m', 1e-5):.0e} m.",
    ]


#: Result files whose own generated sections the summary carries verbatim:
#: (file, the headings whose sections are kept; None: the part above the first "## ").
_SECTIONS = (
    ("benchmark.md", ("## Small batches", "## Batch 1e4", "## Torch CPU")),
    ("benchmark_second_order.md", None),
    ("benchmark_ik.md", None),
    ("benchmark_peers.md", ("## FK", "## Jacobian")),
    ("corpus_agreement.md", None),
    ("second_order.md", None),
)


def _sections(path: Path, keep) -> list[str]:
    """The generated markdown of ``path``: its title as a link, then the part
    above its first ``## `` heading (``keep`` None) or the sections whose
    headings start with one of ``keep``. Headings move two levels down."""
    lines = path.read_text().splitlines()
    title = lines[0].lstrip("# ").strip() if lines and lines[0].startswith("# ") else path.stem
    out = [f"### {title} ([results/{path.name}](results/{path.name}))"]
    keeping = keep is None
    for line in lines[1:]:
        if line.startswith("## "):
            if keep is None:
                break
            keeping = line.startswith(tuple(keep))
            if keeping:
                out += ["", "#" + "#" * 3 + line[2:]]
            continue
        if keeping:
            out.append(line)
    while out and not out[-1].strip():
        out.pop()
    return out


def render(results: Path) -> str:
    parts: list[list[str]] = []
    for name, fn in [("agreement.json", _agreement), ("core_residuals.json", _core),
                     ("float32_error.json", _float32)]:
        data = _load(results / name)
        if data is not None:
            section = fn(data)
            if section:
                parts.append(section)
    for name, keep in _SECTIONS:
        if (results / name).exists():
            parts.append(_sections(results / name, keep))
    body = "\n\n".join("\n".join(p) for p in parts)
    return f"{START}\n## Latest results\n\n{body}\n{END}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results", type=Path)
    parser.add_argument("--readme", default="README.md", type=Path)
    args = parser.parse_args(argv)
    text = args.readme.read_text()
    if START not in text or END not in text:
        parser.error(f"{args.readme}: no {START} ... {END} block")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    new = head + render(args.results) + tail
    write_text_atomic(args.readme, new)
    print(f"updated {args.readme}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
