"""The public adapter protocol: third-party adapters are treated exactly like ours.

Adapters from tests/third_party_adapters.py are named by ``module:Class`` (or
through a patched entry-point group) as a user would name theirs. Each fault
they plant must be recorded against them by name, and the sweep must go on.
"""

from __future__ import annotations

import json
import sys

import pytest

from finite_screw import robots
from finite_screw.cli import main
from finite_screw.validation import adapters, harness
from finite_screw.validation.adapters import UnknownPeerError

PLANAR_2R = str(robots.test_urdf_path("planar_2r"))
TREE = str(robots.test_urdf_path("tree_all_types"))
TP = "third_party_adapters"


def test_known_systems_and_specs():
    known = adapters.known_systems()
    assert list(known)[:5] == ["finite-screw", "pinocchio", "pytorch-kinematics", "mujoco", "drake"]
    assert adapters.resolve(f"{TP}:OffsetJoint") == f"{TP}:OffsetJoint"
    with pytest.raises(UnknownPeerError, match="known peers: finite-screw, pinocchio"):
        adapters.resolve("bullet")
    with pytest.raises(UnknownPeerError, match="cannot import"):
        adapters.resolve("no_such_package.adapter:Thing")
    with pytest.raises(UnknownPeerError, match="has no 'Nope'"):
        adapters.resolve(f"{TP}:Nope")
    assert issubclass(UnknownPeerError, ValueError)


def test_entry_point_group_names_a_peer(monkeypatch):
    monkeypatch.setattr(adapters, "_entry_points", lambda: {"my-fk": f"{TP}:OffsetJoint"})
    assert "my-fk" in adapters.known_systems()
    result = harness.run_validation([PLANAR_2R], configs=6, peers=("pinocchio", "my-fk"),
                                    mimic="independent")
    assert "offset-joint" in result.systems


@pytest.mark.parametrize("argv_peers", ["bullet", "nomodule.sub:Class"])
def test_cli_unknown_peer_exits_2_listing_the_known(argv_peers, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["validate", "--robots", PLANAR_2R, "--peers", argv_peers, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "known peers" in err and "mujoco" in err and "drake" in err
    assert not out.exists()


def test_wrong_third_party_adapter_is_the_outlier_and_exits_1(tmp_path, capsys):
    """One joint offset by 1e-6 rad: four float64 systems outvote it, by name.

    Run through the default worker process (--jobs 1), so the module:Class spec
    is resolved in another process, as on a cluster.
    """
    out = tmp_path / "out"
    status = main(["validate", "--robots", PLANAR_2R, "--configs", "8", "--mimic", "independent",
                   "--peers", f"pinocchio,mujoco,drake,{TP}:OffsetJoint", "--out", str(out)])
    assert status == 1
    data = json.loads((out / "agreement.json").read_text())
    blamed = {r["outlier"] for r in data["records"] if r["outlier"]}
    assert blamed == {"offset-joint"}
    assert "outlier" in data["verdicts"]["offset-joint"]
    for system in ("finite-screw", "pinocchio", "mujoco", "drake"):
        assert data["verdicts"][system].startswith("agrees"), data["verdicts"]
    md = (out / "agreement.md").read_text()
    assert md.index("## Verdict per system") < md.index("## Pair matrix") < md.index("## Environment")
    assert "**offset-joint**" in md


def test_a_correct_third_party_adapter_agrees(tmp_path):
    from finite_screw.validation.adapters import FiniteScrewAdapter

    class Mine(FiniteScrewAdapter):  # a float64 copy: must pass like any float64 peer
        name = "mine"

    sys.modules[__name__].Mine = Mine
    result = harness.run_validation([TREE], configs=8, peers=("pinocchio", f"{__name__}:Mine"))
    assert result.ok and result.pair("finite-screw", "mine")


@pytest.mark.parametrize("cls, stage, words", [
    ("Raises", "compute", "no Jacobian today"),
    ("WrongShape", "fault", "shape"),
    ("ReturnsNaN", "fault", "non-finite"),
    ("NotRigid", "fault", "not a rigid transform"),
])
def test_faults_are_recorded_against_the_system_and_the_run_goes_on(cls, stage, words):
    result = harness.run_validation([PLANAR_2R, TREE], configs=5, mimic="independent",
                                    peers=("pinocchio", f"{TP}:{cls}"))
    label = adapters.adapter_class(f"{TP}:{cls}").name
    mine = [f for f in result.load_failures if f.system == label]
    assert {f.robot for f in mine} == {"planar_2r", "tree_all_types"}
    assert all(f.stage == stage and words in f.error for f in mine), mine
    # The others are still compared on both robots, and agree.
    assert {r.robot for r in result.pair("finite-screw", "pinocchio")} == {"planar_2r",
                                                                        "tree_all_types"}
    assert all(r.agrees for r in result.pair("finite-screw", "pinocchio"))
    assert not any(label in (r.a, r.b) for r in result.records if r.quantity.startswith(
        "jacobian") or stage == "fault")
    if stage == "fault":
        assert not result.ok and "faults" in result.verdicts()[label]


def test_an_unknown_tolerance_class_is_a_load_failure():
    result = harness.run_validation([PLANAR_2R], configs=3, peers=("pinocchio", f"{TP}:BadClass"))
    (f,) = [f for f in result.load_failures if f.system == "bad-class"]
    assert "float16" in f.error and "float64" in f.error and result.pair("finite-screw", "pinocchio")


def test_unsupported_format_is_a_skip_with_its_reason():
    result = harness.run_validation([PLANAR_2R], configs=3, peers=(f"{TP}:Unsupported2R",))
    (skip,) = [s for s in result.skipped if s.system == "picky"]
    assert "reads sdf, not urdf" in skip.reason


def test_missing_peer_package_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco -> ImportError
    with pytest.raises(ImportError, match=r"pip install 'finite-screw\[validation\]'"):
        adapters.load_adapter("mujoco", PLANAR_2R, mimic=False)
    result = harness.run_validation([PLANAR_2R], configs=3, peers=("pinocchio", "mujoco"))
    (f,) = [f for f in result.load_failures if f.system == "mujoco"]
    assert "finite-screw[validation]" in f.error and result.pair("finite-screw", "pinocchio")
