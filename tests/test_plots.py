"""The figures of results/ (validation/plots.py): drawn from the JSON files, of a size a reader takes
in, written atomically, and showing what the records say."""

from __future__ import annotations

import json
import os
import shutil
import struct
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

from finite_screw.validation import plots, summarize  # noqa: E402

RESULTS = Path(__file__).resolve().parents[1] / "results"


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def _record(robot, a, b, quantity, error, tolerance, mimic="independent"):
    return {"robot": robot, "a": a, "b": b, "quantity": quantity, "configs": 8, "max_error": error,
            "median_error": error, "p99_error": error, "tolerance": tolerance, "agrees": float(error) <= tolerance,
            "outlier": None, "mimic": mimic, "worst_frame": "f", "worst_regime": "uniform"}


@pytest.fixture()
def synthetic():
    recs = [_record("r1", "finite-screw", "pinocchio", "fk_position", 1e-15, 1e-10),
            _record("r2", "finite-screw", "pinocchio", "fk_position", 3e-15, 1e-10),
            _record("r1", "finite-screw", "pinocchio", "jacobian_world", 0.0, 1e-9),
            _record("r1", "finite-screw", "mujoco", "fk_position", 2e-9, 1e-10),   # over tolerance
            _record("r2", "finite-screw", "mujoco", "fk_position", "inf", 1e-10),  # a NaN-returning peer
            _record("r1", "finite-screw", "pinocchio", "fk_rotation", 5e-16, 1e-10, mimic="followed")]
    return {"environment": {"systems": ["finite-screw", "pinocchio", "mujoco"], "date_utc": "2026-01-01",
                            "configs_per_robot": 8, "seed": 0, "dtype": "float64"}, "records": recs}


def test_the_cells_are_the_worst_record_of_each_pair_and_quantity(synthetic):
    cells = plots.worst_cells(synthetic)
    fs_pin = ("finite-screw", "pinocchio", "independent")
    assert cells[(fs_pin, "fk_position")]["max_error"] == 3e-15 and cells[(fs_pin, "fk_position")]["over"] == 0
    assert cells[(fs_pin, "fk_position")]["robots"] == {"r1", "r2"}
    assert cells[(fs_pin, "jacobian_world")]["max_error"] == 0.0
    mj = cells[(("finite-screw", "mujoco", "independent"), "fk_position")]
    assert mj["max_error"] == "inf" and mj["over"] == 2
    assert (("finite-screw", "pinocchio", "followed"), "fk_rotation") in cells
    assert len(cells) == 4


def test_agreement_figures_are_written_atomically_and_readably(synthetic, tmp_path):
    paths = plots.write_agreement_figures(synthetic, tmp_path)
    assert sorted(p.name for p in paths.values()) == sorted(plots.AGREEMENT_FIGURES)
    assert sorted(os.listdir(tmp_path)) == sorted(plots.AGREEMENT_FIGURES)  # no temp file left
    for p in paths.values():
        w, h = _png_size(p)
        assert 300 <= w <= 2000 and 200 <= h <= 2000, (p.name, w, h)


def test_a_failing_figure_leaves_the_old_file(synthetic, tmp_path, monkeypatch):
    target = tmp_path / "agreement.png"
    target.write_bytes(b"old, complete")
    import matplotlib.figure

    def boom(self, *a, **k):
        raise RuntimeError("savefig crashed")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", boom)
    with pytest.raises(RuntimeError):
        plots.write_agreement_figures(synthetic, tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["agreement.png"] and target.read_bytes() == b"old, complete"


def test_core_batches_are_read_from_the_rows():
    rows = [{"section": "small batches", "robot": "panda", "quantity": "fk", "batch": b, "b": "pinocchio fFK",
             "ratio": r, "need": 1.0, "status": "PASS"} for b, r in (("(nq,)", 1.9), ("(1, nq)", 2.0), ("(32, nq)", 6.0))]
    rows.append({"section": "batch 1e4", "robot": "panda", "quantity": "fk", "batch": 10000, "b": "pinocchio fFK",
                 "ratio": 5.0, "need": 3.0, "status": "PASS"})
    rows.append({"section": "batch 1e4", "robot": "panda", "quantity": "fk", "batch": 10000,
                 "b": "write floor (np.empty + fill)", "ratio": 1.7, "need": 2.0, "status": "PASS"})
    series = plots.core_series(rows)
    assert series == {("panda", "fk"): [(1.0, 1.9, True, 1.0, "PASS"), (1.0, 2.0, False, 1.0, "PASS"),
                                        (32.0, 6.0, False, 1.0, "PASS"), (10000.0, 5.0, False, 3.0, "PASS")]}


@pytest.mark.skipif(not (RESULTS / "agreement.json").is_file(), reason="no committed results")
def test_the_committed_results_give_figures_a_reader_takes_in(tmp_path):
    for name in ("agreement.json", "benchmark.json", "benchmark_second_order.json", "benchmark_ik.json"):
        if (RESULTS / name).is_file():
            shutil.copy(RESULTS / name, tmp_path / name)
    written = {p.name for p in plots.write_all(tmp_path)}
    assert set(plots.AGREEMENT_FIGURES) <= written
    w, h = _png_size(tmp_path / "agreement.png")
    assert w <= 1600 and h <= 1000, (w, h)  # was 1850 x 4500: one cell per pair and quantity now
    if (tmp_path / "benchmark.json").is_file():
        w, h = _png_size(tmp_path / plots.BENCHMARK_FIGURE)
        assert w <= 1800 and h <= 1000, (w, h)
    # The heatmap's cells against the JSON itself: the worst error of each pair's FK position.
    data = json.loads((tmp_path / "agreement.json").read_text())
    cells = plots.worst_cells(data)
    for (pair, quantity), cell in cells.items():
        errs = [float(r["max_error"]) / r["tolerance"] for r in data["records"]
                if (r["a"], r["b"], r["mimic"]) == pair and r["quantity"] == quantity]
        assert float(cell["max_error"]) / cell["tolerance"] == max(errs)


def test_summarize_draws_the_figures_and_writes_results_readme(tmp_path):
    for name in ("agreement.json", "benchmark.json", "benchmark.md"):
        if (RESULTS / name).is_file():
            shutil.copy(RESULTS / name, tmp_path / name)
    assert summarize.main(["--results", str(tmp_path)]) == 0
    text = (tmp_path / "README.md").read_text()
    if (tmp_path / "agreement.json").is_file():
        assert "![" in text and "(agreement.png)" in text and (tmp_path / "agreement.png").is_file()
        assert "Environment: run " in text  # the run's date, machine and versions
    if (tmp_path / "benchmark.json").is_file():
        assert "(benchmark.png)" in text and (tmp_path / "benchmark.png").is_file()
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]
