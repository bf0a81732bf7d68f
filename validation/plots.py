"""The figures of results/: agreement at a glance, and the benchmark's ratios.

    python -m finite_screw.validation.plots [--results results]

- ``agreement.png``: one cell per system pair (rows) and quantity (columns):
  the worst error over every robot and configuration, coloured by its ratio to
  the pair's tolerance (log scale; red from the tolerance up) and written in
  the cell.
- ``agreement_robots.png``: one cell per robot and pair: the worst ratio to
  tolerance over the quantities (grey: not compared; x: over tolerance).
- ``benchmark.png``: the core suite's ratio to Pinocchio against batch size
  for FK and the Jacobian (log axes, the targets drawn), and the speed-ups of
  the torch, second-order and IK rows against their targets.

Everything is drawn from the JSON files (``agreement.json``,
``benchmark*.json``), so ``summarize`` redraws the figures of the latest runs
and the harness's report calls :func:`write_agreement_figures` on its own
result. Files are written atomically (a temporary file, then a rename).
matplotlib is imported inside the functions (it comes with the validation
extra).
"""

from __future__ import annotations

import argparse
import io
import json
import math
import re
from pathlib import Path

from ._io import write_atomic

__all__ = ["AGREEMENT_FIGURES", "BENCHMARK_FIGURE", "agreement_figure", "agreement_robots_figure",
           "scoreboard_figure", "write_scoreboard_figure",
           "benchmark_figure", "core_series", "worst_cells", "write_agreement_figures", "write_benchmark_figure", "write_all"]

AGREEMENT_FIGURES = ("agreement.png", "agreement_robots.png")
BENCHMARK_FIGURE = "benchmark.png"

_QUANTITIES = {"fk_position": "FK position (m)", "fk_rotation": "FK rotation (rad)",
               "jacobian_world": "Jacobian\nworld", "jacobian_local": "Jacobian\nlocal",
               "jacobian_local_world_aligned": "Jacobian\nlocal_world_aligned"}
_SHORT = {"finite-screw": "fs", "pinocchio": "pin", "pytorch-kinematics": "pk", "mujoco": "mj", "drake": "drake"}
#: The colour scale of error / tolerance, in decades: at and above 10**_HI the cell is saturated red.
_LO, _HI = -8.0, 2.0
#: bench_ik.py states its target in its report: time per solved target >= 10x less than pytorch-kinematics'.
IK_TARGET = 10.0
_DPI = 110


# --------------------------------------------------------------------------
# helpers


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # no display; safe in CI
    import matplotlib.pyplot as plt

    return plt


def _float(x) -> float:
    """A JSON number, or the strings 'inf' / 'nan' the report writes for non-finite errors."""
    return float(x)


def _save(fig, path: Path) -> Path:
    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    plt.close(fig)
    return write_atomic(path, lambda f: f.write(buf.getvalue()), binary=True)


def _records(data: dict) -> list[dict]:
    return [r for r in data.get("records", []) if r.get("quantity") in _QUANTITIES]


def _pair_key(r: dict) -> tuple[str, str, str]:
    return r["a"], r["b"], r.get("mimic", "independent")


def _pairs(records: list[dict], systems) -> list[tuple[str, str, str]]:
    """The pairs in the harness's order of systems, finite-screw's first; followed-mimic rows after."""
    rank = {s: i for i, s in enumerate(systems)}
    keys = {_pair_key(r) for r in records}
    return sorted(keys, key=lambda k: (k[2] != "independent", rank.get(k[0], 99), rank.get(k[1], 99), k))


def _pair_label(key, short=False) -> str:
    a, b, mimic = key
    if short:
        a, b = _SHORT.get(a, a), _SHORT.get(b, b)
    return f"{a} vs {b}" + ("" if mimic == "independent" else " (mimic followed)" if not short else " (f)")


def _ratio(r: dict) -> float:
    err = _float(r["max_error"])
    if math.isnan(err):
        return math.inf
    return err / r["tolerance"]


def _decade(ratio: float) -> float:
    """log10 of error / tolerance, clipped to the colour scale (an exact 0 at its bottom)."""
    if ratio <= 0:
        return _LO
    if math.isinf(ratio):
        return _HI
    return min(max(math.log10(ratio), _LO), _HI)


def _cmap_norm():
    from matplotlib.colors import TwoSlopeNorm

    plt = _pyplot()
    # Green far below the tolerance, yellow approaching it, red from it up.
    return plt.get_cmap("RdYlGn_r"), TwoSlopeNorm(vmin=_LO, vcenter=0.0, vmax=_HI)


def _colorbar(fig, im, ax, **kw):
    cb = fig.colorbar(im, ax=ax, **kw)
    ticks = list(range(int(_LO), int(_HI) + 1, 2))
    cb.set_ticks(ticks)
    cb.set_ticklabels([f"1e{t}" if t else "1 = tolerance" for t in ticks])
    cb.ax.axhline(0.0, color="black", lw=1.5)
    cb.set_label("worst error / tolerance")
    return cb


def _env_line(env: dict) -> str:
    versions = ", ".join(f"{k} {env[k]}" for k in ("pinocchio", "pytorch-kinematics", "mujoco", "drake")
                         if env.get(k))
    when = str(env.get("date_utc", ""))[:10]
    configs = env.get("configs_per_robot")
    return "; ".join(x for x in (f"{configs} configurations per robot (seed {env.get('seed')}, "
                                 f"{env.get('dtype', 'float64')})" if configs else "",
                                 versions, when) if x)


# --------------------------------------------------------------------------
# agreement


def worst_cells(data: dict) -> dict[tuple, dict]:
    """{((a, b, mimic), quantity): the record of the worst error / tolerance, plus ``over`` (how many
    records of the cell are over tolerance) and ``robots``}: what each cell of agreement.png shows."""
    cells: dict[tuple, dict] = {}
    for r in _records(data):
        key = (_pair_key(r), r["quantity"])
        cell = cells.get(key)
        if cell is None or _ratio(r) > _ratio(cell):
            cells[key] = dict(r, over=cell["over"] if cell else 0, robots=cell["robots"] if cell else set())
        cells[key]["over"] += not r["agrees"]
        cells[key]["robots"].add(r["robot"])
    return cells


def agreement_figure(data: dict):
    """The summary heatmap of an ``agreement.json``-shaped dict: pairs x quantities."""
    plt = _pyplot()
    records = _records(data)
    env = data.get("environment", {})
    systems = env.get("systems") or sorted({r["a"] for r in records} | {r["b"] for r in records})
    pairs = _pairs(records, systems)
    quantities = [q for q in _QUANTITIES if any(r["quantity"] == q for r in records)]
    cmap, norm = _cmap_norm()
    fig, ax = plt.subplots(figsize=(2.0 + 1.55 * max(len(quantities), 1) + 2.6, 1.3 + 0.5 * max(len(pairs), 1)))
    if not pairs:
        ax.text(0.5, 0.5, "no records", ha="center", va="center")
        ax.set_axis_off()
        return fig
    cells = worst_cells(data)
    grid = [[math.nan] * len(quantities) for _ in pairs]
    for i, key in enumerate(pairs):
        for j, q in enumerate(quantities):
            worst = cells.get((key, q))
            if worst is None:
                ax.text(j, i, "not\ncompared", ha="center", va="center", fontsize=7, color="0.45")
                continue
            grid[i][j] = _decade(_ratio(worst))
            err = _float(worst["max_error"])
            bad = worst["over"]
            text = ("0" if err == 0 else f"{err:.1e}") + ("" if not bad else f"\n{bad} over tol.")
            dark = abs(grid[i][j]) > 0.55 * (-_LO if grid[i][j] < 0 else _HI)
            ax.text(j, i, text, ha="center", va="center", fontsize=8.5,
                    color="white" if dark else "black", fontweight="bold" if bad else "normal")
    im = ax.imshow(grid, cmap=cmap, norm=norm, aspect="auto")
    ax.set_xticks(range(len(quantities)), [_QUANTITIES[q] for q in quantities], fontsize=8.5)
    ax.xaxis.tick_top()
    labels = []
    for key in pairs:
        rs = [r for r in records if _pair_key(r) == key]
        tol_fk = max((r["tolerance"] for r in rs if r["quantity"].startswith("fk")), default=None)
        tol_j = max((r["tolerance"] for r in rs if r["quantity"].startswith("jacobian")), default=None)
        tol = " / ".join(f"{t:.0e}" for t in (tol_fk, tol_j) if t is not None)
        labels.append(f"{_pair_label(key)}\n{len({r['robot'] for r in rs})} robots, tol. {tol}")
    ax.set_yticks(range(len(pairs)), labels, fontsize=8)
    ax.set_xticks([x - 0.5 for x in range(1, len(quantities))], minor=True)
    ax.set_yticks([y - 0.5 for y in range(1, len(pairs))], minor=True)
    ax.grid(which="minor", color="white", lw=2)
    ax.tick_params(which="both", length=0)
    _colorbar(fig, im, ax, fraction=0.05, pad=0.02)
    n_robots = len({r["robot"] for r in records})
    fig.suptitle(f"Agreement: the worst error over {n_robots} robots, per system pair and quantity",
                 fontsize=11, x=0.02, ha="left")
    fig.text(0.02, 0.01, "  ".join(x for x in (_env_line(env) + "." if env else "", "Tolerance: FK / Jacobian.",
                                                "Per robot: agreement_robots.png") if x),
             fontsize=7.5, color="0.3")
    fig.tight_layout(rect=(0, 0.03, 1, 0.97))
    return fig


def agreement_robots_figure(data: dict):
    """Per robot and pair: the worst error / tolerance over the quantities; two columns of robots."""
    plt = _pyplot()
    records = _records(data)
    env = data.get("environment", {})
    systems = env.get("systems") or sorted({r["a"] for r in records} | {r["b"] for r in records})
    pairs = _pairs(records, systems)
    robots = sorted({r["robot"] for r in records})
    cmap, norm = _cmap_norm()
    cmap = cmap.with_extremes(bad="0.85")  # not compared
    columns = 2 if len(robots) > 36 else 1
    per = math.ceil(len(robots) / columns) if robots else 1
    fig, axes = plt.subplots(1, columns, figsize=(1.2 + columns * (2.2 + 0.3 * len(pairs)) + 1.6,
                                                  2.4 + 0.19 * per), squeeze=False)
    worst: dict[tuple, float] = {}
    bad: set[tuple] = set()
    for r in records:
        cell = (r["robot"], _pair_key(r))
        worst[cell] = max(worst.get(cell, -math.inf), _decade(_ratio(r)))
        if not r["agrees"]:
            bad.add(cell)
    im = None
    for c, ax in enumerate(axes[0]):
        rows = robots[c * per:(c + 1) * per]
        grid = [[worst.get((rb, key), math.nan) for key in pairs] for rb in rows]
        im = ax.imshow(grid, cmap=cmap, norm=norm, aspect="auto", interpolation="nearest")
        for i, rb in enumerate(rows):
            for j, key in enumerate(pairs):
                if (rb, key) in bad:
                    ax.text(j, i, "x", ha="center", va="center", fontsize=8, color="black", fontweight="bold")
        ax.set_yticks(range(len(rows)), rows, fontsize=7)
        ax.set_xticks(range(len(pairs)), [_pair_label(k, short=True) for k in pairs], fontsize=7,
                      rotation=60, ha="left", rotation_mode="anchor")
        ax.xaxis.tick_top()
        ax.set_xticks([x - 0.5 for x in range(1, len(pairs))], minor=True)
        ax.set_yticks([y - 0.5 for y in range(1, len(rows))], minor=True)
        ax.grid(which="minor", color="white", lw=0.8)
        ax.tick_params(which="both", length=0)
    fig.subplots_adjust(left=0.15, right=0.85, top=1 - 1.3 / fig.get_figheight(),
                        bottom=0.45 / fig.get_figheight(), wspace=0.55)
    if im is not None:
        _colorbar(fig, im, None, cax=fig.add_axes((0.89, 0.3, 0.012, 0.4)))
    names = ", ".join(f"{v} = {k}" for k, v in _SHORT.items() if k in systems)
    fig.suptitle("Worst error / tolerance per robot and pair (over FK and Jacobians)", fontsize=11,
                 x=0.02, ha="left")
    fig.text(0.02, 0.005, f"{names}; (f): mimic followed. Grey: not compared (load failure or skip); "
             "x: over tolerance.\n" + _env_line(env), fontsize=7, color="0.3")
    return fig


def write_agreement_figures(data: dict, out_dir) -> dict[str, Path]:
    """Write ``agreement.png`` and ``agreement_robots.png`` for ``data`` (agreement.json's shape)."""
    out = Path(out_dir)
    return {"png": _save(agreement_figure(data), out / AGREEMENT_FIGURES[0]),
            "png_robots": _save(agreement_robots_figure(data), out / AGREEMENT_FIGURES[1])}


# --------------------------------------------------------------------------
# benchmark


def _batch_size(batch) -> tuple[float | None, bool]:
    """(batch size, one unbatched configuration?) of a core row's ``batch`` ('(nq,)', '(32, nq)', 10000)."""
    if isinstance(batch, (int, float)):
        return float(batch), False
    text = str(batch)
    if text.startswith("(nq"):
        return 1.0, True
    m = re.match(r"\(?\s*(\d+)", text)
    return (float(m.group(1)), False) if m else (None, False)


def core_series(rows: list[dict]):
    """{(robot, quantity): [(batch, ratio, single?, need, status)]} of the rows against Pinocchio."""
    series: dict[tuple[str, str], list] = {}
    for r in rows:
        if r.get("section") not in ("small batches", "batch 1e4") or not str(r.get("b", "")).startswith("pinocchio"):
            continue
        n, single = _batch_size(r["batch"])
        if n is None:
            continue
        series.setdefault((r["robot"], r["quantity"]), []).append(
            (n, r["ratio"], single, r.get("need"), r.get("status")))
    return series


def _bars(core: dict | None, second: dict | None, ik: dict | None) -> list[dict]:
    """The speed-up rows: label, group, ratio, target (None: reported without one), status."""
    bars = []
    for r in (core or {}).get("rows", []):
        if r.get("section") == "torch" and "need" in r:
            bars.append({"group": "torch drop-in vs pytorch-kinematics (CPU, float64)",
                         "label": f"{r['robot']}: {r['quantity']}, batch {r['batch']}", "ratio": r["ratio"],
                         "target": r["need"], "status": r.get("status")})
    for r in (second or {}).get("rows", []):
        ref = r.get("reference", "")
        bars.append({"group": f"second order vs Pinocchio (batch {r.get('batch', '')})",
                     "label": f"{r['robot']}: {r['quantity']}" + (f" ({ref})" if ref and ref != "world" else ""),
                     "ratio": r["ratio"], "target": r.get("target"), "status": r.get("status")})
    for r in (ik or {}).get("rows", []):
        mode = (f"{r['calls']} calls of 1 target" if str(r.get("targets")) == "1"
                else f"{r['targets']} targets in one call")
        ratio = r.get("speedup_median")
        if ratio is None:
            continue
        ok = ratio >= IK_TARGET and r["ours"]["verified_success"] >= r["pk"]["verified_success"]
        bars.append({"group": "IK vs pytorch-kinematics' PseudoInverseIK (time per solved target)",
                     "label": f"{r['robot']}: {mode}", "ratio": ratio, "target": IK_TARGET,
                     "status": "PASS" if ok else "FAIL"})
    return bars


def benchmark_figure(core: dict | None, second: dict | None = None, ik: dict | None = None):
    """Left: ratio to Pinocchio against batch size (FK, Jacobian); right: the other suites' speed-ups."""
    plt = _pyplot()
    bars = _bars(core, second, ik)
    fig, (left, right) = plt.subplots(1, 2, figsize=(14, max(6.2, 2.2 + 0.28 * len(bars))),
                                      gridspec_kw={"width_ratios": [1, 1.05]})
    series = core_series((core or {}).get("rows", []))
    colors = {"fk": "tab:blue", "jacobian": "tab:orange"}
    markers = ["o", "s", "^", "D", "v", "P"]
    robots = sorted({rb for rb, _ in series})
    for (robot, quantity), pts in sorted(series.items()):
        m = markers[robots.index(robot) % len(markers)]
        c = colors.get(quantity, "tab:green")
        line = sorted((p for p in pts if not p[2]), key=lambda p: p[0])
        if line:
            left.plot([p[0] for p in line], [p[1] for p in line], marker=m, color=c, lw=1.6, ms=5,
                      label=f"{robot} {'FK (every frame)' if quantity == 'fk' else 'Jacobian (one frame)'}")
        for p in pts:
            if p[2]:
                left.plot([p[0] * 0.72], [p[1]], marker=m, mfc="white", color=c, ms=6, ls="none")
            if p[4] == "FAIL":
                left.plot([p[0] * (0.72 if p[2] else 1.0)], [p[1]], marker="x", color="red", ms=10, mew=2, ls="none")
    targets = sorted({(p[0], p[3]) for pts in series.values() for p in pts if p[3] is not None and not p[2]})
    if targets:
        # Each batch's target as a step through the batch sizes timed.
        xs = sorted({x for x, _ in targets})
        need = {x: max(t for xx, t in targets if xx == x) for x in xs}
        edges = [xs[0] * 0.6] + [math.sqrt(a * b) for a, b in zip(xs, xs[1:])] + [xs[-1] * 1.6]
        for k, x in enumerate(xs):
            left.hlines(need[x], edges[k], edges[k + 1], color="black", ls="--", lw=1.3,
                        label="target (ratio at least)" if k == 0 else None)
            if k and need[x] != need[xs[k - 1]]:
                left.vlines(edges[k], need[xs[k - 1]], need[x], color="black", ls="--", lw=1.3)
    left.set_xscale("log")
    left.set_yscale("log")
    if series:
        ys = [p[1] for pts in series.values() for p in pts] + [t for _, t in targets]
        left.set_ylim(min(ys) / 1.6, max(ys) * 1.6)
    left.xaxis.set_major_formatter(plt.FuncFormatter(lambda x, _: f"{x:g}"))
    left.yaxis.set_major_formatter(plt.FuncFormatter(lambda y, _: f"{y:g}x"))
    left.yaxis.set_minor_formatter(plt.FuncFormatter(
        lambda y, _: f"{y:g}x" if f"{y:.3g}"[0] in "25" else ""))
    left.set_xlabel("batch size (configurations per call)")
    left.set_ylabel("Pinocchio's time / ours  (> 1: finite-screw faster)")
    left.set_title("Core suite: finite-screw vs Pinocchio's loop", fontsize=10.5)
    left.grid(True, which="major", alpha=0.35)
    left.grid(True, which="minor", alpha=0.12)
    from matplotlib.lines import Line2D

    handles, _ = left.get_legend_handles_labels()
    handles.append(Line2D([], [], marker="o", mfc="white", color="0.3", ls="none", label="one q of shape (nq,)"))
    left.legend(handles=handles, fontsize=8, loc="upper left")

    if bars:
        y, ticks, labels, group_y = 0.0, [], [], []
        last = None
        for b in bars:
            if b["group"] != last:
                if last is not None:
                    y += 0.6
                group_y.append((y, b["group"]))
                y += 0.9
                last = b["group"]
            b["y"] = y
            ticks.append(y)
            labels.append(b["label"])
            y += 1.0
        color = {"PASS": "tab:green", "FAIL": "tab:red", "MISS": "tab:red"}
        # Bars start at 1x (parity) on the log axis: each is drawn from 1 to its ratio.
        right.barh([b["y"] for b in bars], [b["ratio"] - 1.0 for b in bars], height=0.7, left=1.0,
                   color=[color.get(b["status"], "0.65") for b in bars])
        hi = max([b["ratio"] for b in bars] + [b["target"] or 1 for b in bars])
        for b in bars:
            # Right of the bar and of its target line, which would strike a label between them.
            right.text(max(b["ratio"], b["target"] or 0) * 1.06, b["y"],
                       f"{b['ratio']:.1f}x" + ("" if b["target"] else "  (no target)"),
                       va="center", fontsize=8, bbox={"facecolor": "white", "edgecolor": "none", "pad": 0.6})
            if b["target"]:
                right.vlines(b["target"], b["y"] - 0.48, b["y"] + 0.48, color="black", lw=2.2, zorder=4)
        for gy, name in group_y:
            right.text(1.02, gy, name, fontsize=8.5, fontweight="bold", va="center")
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        handles = [Line2D([], [], color="black", lw=2.2, label="target (at least)"),
                   Patch(color="tab:green", label="meets its target"),
                   Patch(color="tab:red", label="misses its target"), Patch(color="0.65", label="no target")]
        right.legend(handles=handles, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=4,
                     frameon=False)
        right.set_xscale("log")
        right.set_xlim(1.0, hi * 3.0)
        right.set_yticks(ticks, labels, fontsize=8)
        right.set_ylim(y, -0.6)
        right.xaxis.set_major_formatter(plt.FuncFormatter(lambda x, _: f"{x:g}x"))
        right.set_xlabel("the peer's time / ours  (> 1: finite-screw faster)")
        right.grid(True, axis="x", which="major", alpha=0.35)
    else:
        right.set_axis_off()
    right.set_title("Other suites: speed-up against their targets", fontsize=10.5)
    env = (core or {}).get("environment", {})
    versions = env.get("versions", {})
    foot = "; ".join(x for x in (
        str(env.get("date_utc", ""))[:16].replace("T", " ") + (" UTC" if env.get("date_utc") else ""),
        f"{env.get('cpu', '')}, {env.get('usable_cores', '?')} usable cores" if env.get("cpu") else "",
        ", ".join(f"{k} {versions[k]}" for k in ("numpy", "numba", "pin", "torch", "pytorch-kinematics")
                  if k in versions),
        "ratios are medians of per-repeat ratios; on a shared machine compare ratios, not times") if x)
    fig.suptitle("Benchmark (make bench): ratios, not times", fontsize=11, x=0.02, ha="left")
    fig.text(0.02, 0.01, foot, fontsize=7.5, color="0.3")
    fig.tight_layout(rect=(0, 0.03, 1, 0.96))
    return fig


def _load(path: Path):
    return json.loads(path.read_text()) if path.is_file() else None


def write_benchmark_figure(results) -> Path | None:
    """``benchmark.png`` from results/benchmark.json (and the second-order and IK JSONs where present);
    None, writing nothing, when there is no benchmark JSON at all."""
    results = Path(results)
    core, second, ik = (_load(results / n) for n in
                        ("benchmark.json", "benchmark_second_order.json", "benchmark_ik.json"))
    if core is None and second is None and ik is None:
        return None
    return _save(benchmark_figure(core, second, ik), results / BENCHMARK_FIGURE)


# --------------------------------------------------------------------------
# the scoreboard (validation/scoreboard.py)


def scoreboard_figure(result: dict):
    """Two panels, one row per library: its worst FK position, FK rotation and Jacobian
    errors against finite-screw (log axis; the float64 tolerances drawn), and its fastest
    FK path's time per configuration at batch 1 and batch 1000 (log axis)."""
    plt = _pyplot()
    rows = result["rows"]
    names = [r["system"] for r in rows]
    y = list(range(len(rows)))[::-1]
    fig, (ax_err, ax_t) = plt.subplots(1, 2, figsize=(12, 0.45 * len(rows) + 2.2), sharey=True)
    floor = 1e-17  # an exact zero, drawn at the axis' floor
    for k, (key, label) in enumerate((("worst_fk_position", "FK position (m)"),
                                      ("worst_fk_rotation", "FK rotation (rad)"),
                                      ("worst_jacobian", "Jacobian"))):
        xs = [max(_float(r[key]), floor) if r[key] is not None else None for r in rows]
        ax_err.scatter([x for x in xs if x is not None], [yy + (k - 1) * 0.22 for yy, x in zip(y, xs) if x is not None],
                       marker="os^"[k], label=label, zorder=3)
    ax_err.axvline(1e-10, color="tab:red", ls="--", lw=1, label="float64 FK tolerance")
    ax_err.axvline(1e-9, color="tab:red", ls=":", lw=1, label="float64 Jacobian tolerance")
    ax_err.set_xscale("log")
    ax_err.set_xlabel("worst error against finite-screw (finite-screw: against Pinocchio)")
    ax_err.set_yticks(y, names)
    ax_err.legend(fontsize=7, loc="lower right")
    ax_err.grid(True, axis="x", alpha=0.3)
    speed = result.get("speed", {})
    for k, batch in enumerate(("1", "1000")):
        xs = [(speed.get(n, {}).get(batch) or {}).get("s_per_batch") for n in names]
        per = [x / int(batch) if x else None for x in xs]
        ax_t.barh([yy + (0.2 if k == 0 else -0.2) for yy, x in zip(y, per) if x],
                  [x for x in per if x], height=0.38, label=f"batch {batch}")
    ax_t.set_xscale("log")
    ax_t.set_xlabel(f"fastest FK path on {speed.get('_robot', 'panda')}: seconds per configuration")
    ax_t.legend(fontsize=7, loc="lower right")
    ax_t.grid(True, axis="x", alpha=0.3)
    env = result.get("sweep_environment", {})
    fig.suptitle("Scoreboard: agreement and FK speed of every installed library\n"
                 + _env_line(env), fontsize=9)
    fig.tight_layout()
    return fig


def write_scoreboard_figure(result: dict, path) -> Path:
    """``scoreboard.png`` (atomically) from :func:`~.scoreboard.write`'s result."""
    return _save(scoreboard_figure(result), Path(path))


def write_all(results) -> list[Path]:
    """Every figure whose JSON is in ``results``."""
    results = Path(results)
    written = []
    data = _load(results / "agreement.json")
    if data is not None:
        written += list(write_agreement_figures(data, results).values())
    bench = write_benchmark_figure(results)
    if bench is not None:
        written.append(bench)
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results", type=Path)
    args = parser.parse_args(argv)
    for path in write_all(args.results):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
