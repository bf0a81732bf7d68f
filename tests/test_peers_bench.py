"""The "peers" bench suite writes one row per system and quantity (structure only: speed
is measured by `make bench`, never asserted by a test)."""

from __future__ import annotations

import json

from finite_screw import robots
from finite_screw.validation import bench_peers

PLANAR_2R = str(robots.test_urdf_path("planar_2r"))


def test_peers_suite_times_every_system_on_the_same_configurations(tmp_path):
    out = tmp_path / "out"
    status = bench_peers.main(["--robots", PLANAR_2R, "--peers",
                               "pinocchio,mujoco,third_party_adapters:OffsetJoint",
                               "--peers-repeats", "2", "--out", str(out)])
    assert status == 0
    assert sorted(p.name for p in out.iterdir()) == ["benchmark_peers.json", "benchmark_peers.md"]
    data = json.loads((out / "benchmark_peers.json").read_text())
    rows = {(r["system"], r["quantity"]): r for r in data["rows"]}
    for system in ("finite-screw (adapter)", "pinocchio (adapter)", "mujoco (adapter)",
                   "offset-joint (adapter)", "pinocchio (fFK loop)", "mujoco (mj_kinematics loop)",
                   "mujoco (mj_kinematics + mj_jacBody loop)"):
        assert any(s == system for s, _ in rows), system
    assert rows["finite-screw (adapter)", "fk"]["ratio_to_finite_screw"] == 1.0
    assert all(r["repeats"] == 2 and r["median_s_per_config"] > 0 for r in data["rows"])
    assert "## FK (every frame)" in (out / "benchmark_peers.md").read_text()


def test_unknown_peer_exits_2(tmp_path, capsys):
    assert bench_peers.main(["--robots", PLANAR_2R, "--peers", "bullet", "--out", str(tmp_path)]) == 2
    assert "known peers" in capsys.readouterr().err
