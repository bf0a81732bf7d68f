"""The closed-loops bench suite's structure (not its timings): registered on
``finite-screw bench``, its rows, its report files written atomically."""

from __future__ import annotations

import json

import numpy as np
import pytest

from finite_screw import cli
from finite_screw.validation import bench_closed_loops as bcl


def test_registered_as_a_bench_suite():
    assert cli.BENCH_SUITES["closed-loops"] == "bench_closed_loops"
    assert "closed-loops" in cli._bench_modules()[0]


def test_starts_hold_the_drawn_values_and_keep_the_rest():
    from finite_screw import Robot
    from finite_screw.validation.closed_loops import mechanism_path

    robot = Robot.from_file(mechanism_path("delta"))
    Q = bcl.starts(robot, ("hip1", "hip2", "hip3"), 5, 0.3, 0)
    held = [j.q_index for j in robot.joints if j.name.startswith("hip")]
    rest = np.setdiff1d(np.arange(robot.nq), held)
    assert Q.shape == (5, robot.nq) and np.all(Q[:, rest] == robot.neutral[rest])
    assert np.all(np.abs(Q[:, held] - robot.neutral[held]) <= 0.3)


def test_bench_rows_and_files(tmp_path):
    pytest.importorskip("pinocchio", reason="Pinocchio is a peer extra")
    pytest.importorskip("pydrake", reason="Drake is a peer extra")
    out = tmp_path / "res"
    argv = ["bench", "--suites", "closed-loops", "--robots", "fourbar,cassie_v2", "--out", str(out),
            "--cl-configs", "4", "--cl-pinocchio-configs", "2", "--cl-drake-configs", "2", "--cl-repeats", "1"]
    assert cli.main(argv) == 0
    report = json.loads((out / "benchmark_closed_loops.json").read_text())
    md = (out / "benchmark_closed_loops.md").read_text()
    rows = {(r["model"], r["peer"]): r for r in report["rows"]}
    for peer in ("pinocchio", "drake"):
        r = rows[("fourbar", peer)]
        assert r["configs"] == 4 and r["peer_configs"] == 2 and r["target"] == bcl.TARGETS[peer]
        assert r["ours_s"] > 0 and r["theirs_s"] > 0 and r["ratio"] > 0 and r["repeats"] >= 1
        assert r["status"] in ("met", "missed")
        assert r["ours_convergence"]["converged"] == 1.0 and r["ours_convergence"]["worst_residual"] <= 1e-12
    cassie = [r for r in report["rows"] if r["model"] == "cassie_v2"]
    # No peer assembles Cassie from its SDF: each peer's row says why, and ours is timed there.
    assert {r["peer"] for r in cassie} == {"pinocchio", "drake"} and all(r["status"] == "skip" for r in cassie)
    assert all(r["ours_s"] > 0 for r in cassie) and "4/4 closed" in cassie[0]["note"]
    assert md.startswith("# Benchmark: closed-loop assembly") and "| fourbar | pinocchio (fourbar) |" in md
    assert sorted(p.name for p in out.iterdir()) == ["benchmark_closed_loops.json", "benchmark_closed_loops.md"]
    assert report["environment"]["versions"]["numpy"] == np.__version__


def test_bad_counts_are_a_usage_error(tmp_path):
    assert bcl.main(["--cl-configs", "0", "--out", str(tmp_path)]) == 2
    assert not any(tmp_path.iterdir())
