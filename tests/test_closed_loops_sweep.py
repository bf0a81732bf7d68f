"""The closed-loop sweep (validation/closed_loops.py) on a few configurations of two
mechanisms, its row-space metric and closed forms against independent constructions,
its attribution and its atomic writes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from finite_screw.validation import closed_loops as cl
from finite_screw.validation import mechanism_closed_forms as cf


@pytest.fixture(scope="module")
def report():
    pytest.importorskip("mujoco", reason="MuJoCo is a peer extra")
    return cl.run(configs=2, seed=3, models=["fourbar", "delta_tree"])


def test_sweep_rows_are_within_tolerance_on_two_mechanisms(report):
    rows = report["rows"]
    assert report["ok"] and {r["model"] for r in rows} == {"fourbar", "delta_tree"}
    for r in rows:
        assert r["status"] in ("ok", "skip", "attributed"), r
        if r["status"] == "ok":
            assert 0 <= r["worst"] <= cl.TOL
        if r["status"] == "attributed":  # only a peer can be outvoted, never ours or a closed form
            assert r["outlier"] == r["system"] and r["system"] in ("pinocchio", "mujoco", "drake"), r
    for r in rows:  # ours and the closed forms: within tolerance, always
        if r["system"] in ("finite-screw", "reference"):
            assert r["status"] == "ok", r
    checks = {(r["model"], r["system"], r["check"]) for r in rows}
    for model in ("fourbar", "delta_tree"):
        assert (model, "finite-screw", "assembly residual") in checks
        assert (model, "mujoco", "efc_pos at our q") in checks
        assert (model, "mujoco", "efc_J point rows vs ours") in checks
        assert any(s == "reference" and m == model for m, s, _ in checks)  # a closed form
    assert ("fourbar", "reference", "closed form: Freudenstein") in checks
    assert ("delta_tree", "reference", "closed form: three spheres") in checks
    systems = {r["system"] for r in rows}
    if "pinocchio" in systems:  # Pinocchio reads both files (one tree each)
        assert ("delta_tree", "pinocchio", "constraint Jacobian: row space vs ours") in checks
    if "drake" in systems:
        assert ("delta_tree", "drake", "InverseKinematics: frame origins vs ours") in checks


def test_a_model_pinocchio_cannot_read_is_a_recorded_skip():
    pytest.importorskip("pinocchio", reason="Pinocchio is a peer extra")
    pytest.importorskip("mujoco", reason="MuJoCo is a peer extra")
    rows = cl.run(configs=1, seed=0, models=["prs3"])["rows"]
    skip = [r for r in rows if r["system"] == "pinocchio"]
    assert len(skip) == 1 and skip[0]["status"] == "skip" and "Pinocchio cannot read prs3.xml" in skip[0]["note"]


def test_row_space_distance_is_the_sine_of_the_largest_principal_angle():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, 7))
    M = rng.normal(size=(3, 3))  # rows mixed, reordered and scaled: the same space
    assert cl.row_space_distance(A, M @ A) < 1e-12
    # span{e1, e2} against span{e1, cos t e2 + sin t e3}: one principal angle t
    t = 0.3
    B1 = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0]])
    B2 = np.array([[1.0, 0, 0, 0], [0, math.cos(t), math.sin(t), 0]])
    assert abs(cl.row_space_distance(B1, B2) - math.sin(t)) < 1e-14
    assert cl.row_space_distance(B1, B1[:1]) == 1.0  # ranks differ


def test_freudenstein_against_a_four_bar_built_from_circles():
    """The closed form against the linkage's geometry: B on the crank circle, C where the
    coupler (b) and rocker (c) circles meet, th4 the rocker's direction from D."""
    a, b, c, d = (cf.FOURBAR[k] for k in "abcd")
    for th2 in np.linspace(0.1, 6.2, 13):
        B, D = a * np.array([math.cos(th2), math.sin(th2)]), np.array([d, 0.0])
        e = np.linalg.norm(D - B)
        x = (b * b - c * c + e * e) / (2 * e)
        u = (D - B) / e
        for sign in (1, -1):
            C = B + x * u + sign * math.sqrt(b * b - x * x) * np.array([-u[1], u[0]])
            th4 = math.atan2(C[1] - D[1], C[0] - D[0])
            assert abs(cf.freudenstein(th2, th4, a, b, c, d)[0]) < 1e-12
        # the open branch is one of the two
        _, branch = cf.freudenstein(th2, 0.0, a, b, c, d)
        assert abs(np.linalg.norm(D + c * np.array([math.cos(branch), math.sin(branch)]) - B) - b) < 1e-12


def test_delta_three_spheres_against_the_legs_lengths():
    p = cf.delta_fk([0.5, 0.3, 0.7], **cf.DELTA)
    Rb, La, Lf, rp = (cf.DELTA[k] for k in ("Rb", "La", "Lf", "rp"))
    for t, phi in zip([0.5, 0.3, 0.7], cf.PHI):
        u = np.array([math.cos(phi), math.sin(phi), 0.0])
        elbow = (Rb + La * math.cos(t)) * u + [0, 0, -La * math.sin(t)]
        assert abs(np.linalg.norm(p + rp * u - elbow) - Lf) < 1e-12  # each rod's length
    assert p[2] < 0  # the lower intersection


def test_stewart_slides_are_zero_at_home():
    np.testing.assert_allclose(cf.stewart_slides(cf.STEWART_HOME, np.eye(3)), 0, atol=1e-15)


def test_a_peer_outvoted_on_poses_owns_its_other_failures():
    rows = [cl._row("m", "body poses at our q", "finite-screw vs drake", 1.0),
            cl._row("m", "plant constraints at our q", "drake", 1.0),
            cl._row("m", "efc_pos at our q", "mujoco", 1.0)]
    rows[0]["status"], rows[0]["outlier"] = "attributed", "drake"
    cl._attribute_peer_failures(rows)
    assert rows[1]["status"] == "attributed" and rows[1]["outlier"] == "drake"
    assert rows[2]["status"] == "FAIL"  # nobody outvoted MuJoCo


def test_unloadable_models_are_recorded_rows(tmp_path):
    bad = tmp_path / "nope.sdf"
    bad.write_text("<sdf version='1.7'><model name='m'><link name='a'/></model></sdf>")
    rows = cl.sweep_model("nope", bad, 1, 0)
    assert len(rows) == 1 and rows[0]["status"] == "skip" and rows[0]["note"].startswith("not loadable yet")


def test_writes_are_atomic(tmp_path, monkeypatch):
    report = {"configs": 1, "seed": 0, "rows": [cl._row("m", "c", "s", 0.0)], "tol": cl.TOL, "ok": True,
              "runtime_s": 0.0, "environment": cl.environment(0.0, [])}
    cl.write(report, tmp_path)
    md, js = (tmp_path / "closed_loops.md").read_text(), json.loads((tmp_path / "closed_loops.json").read_text())
    assert md.startswith("# Closed loops") and js["rows"][0]["status"] == "ok"

    def broken(_):
        raise RuntimeError("half-way")

    monkeypatch.setattr(cl, "markdown", broken)
    with pytest.raises(RuntimeError):
        cl.write(report, tmp_path)
    assert (tmp_path / "closed_loops.md").read_text() == md  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["closed_loops.json", "closed_loops.md"]  # no temp files
