"""The ``finite-screw`` command, run in-process through ``main([...])``."""

from __future__ import annotations

import json
import sys
import types

import pytest

from finite_screw.cli import main
from finite_screw.validation.report import FILES


def test_validate_panda_exits_0_and_writes_the_four_files(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["validate", "--robots", "panda", "--configs", "8", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    data = json.loads((out / "agreement.json").read_text())
    pairs = {(r["a"], r["b"]) for r in data["records"]}
    assert len(pairs) == 10  # every pair of the five systems (the default: every built-in peer)
    assert data["environment"]["configs_per_robot"] == 8
    assert "validate --robots panda" in data["environment"]["command"]
    assert "finite-screw vs pinocchio" in capsys.readouterr().out


def test_an_impossible_tolerance_exits_1(tmp_path):
    args = ["validate", "--robots", "panda", "--configs", "4", "--peers", "pinocchio",
            "--fk-tol", "1e-300", "--jac-tol", "1e-300", "--out", str(tmp_path)]
    assert main(args) == 1
    md = (tmp_path / "agreement.md").read_text()
    assert "**disagrees**" in md


def test_unknown_robot_exits_2_before_writing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["validate", "--robots", "panda,no_such_robot", "--out", str(out)]) == 2
    assert "no_such_robot" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("argv", [["validate", "--configs", "many"],
                                  ["validate", "--mimic", "sometimes"],
                                  ["frobnicate"]])
def test_usage_errors_exit_2(argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


def test_unknown_peer_exits_2(tmp_path):
    assert main(["validate", "--robots", "panda", "--peers", "bullet",
                 "--out", str(tmp_path)]) == 2


def test_fk_prints_the_pose(capsys):
    assert main(["fk", "panda", "--frame", "panda_link0"]) == 0
    out = capsys.readouterr().out
    assert "panda_link0" in out and "xyz" in out
    assert main(["fk", "panda", "--q", "1", "2"]) == 2  # wrong number of values
    assert main(["fk", "panda", "--frame", "nope"]) == 2


def test_list_shows_the_registry(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].split() == ["name", "format", "family", "kind", "end_effector", "nq", "nv"]
    panda = next(line.split() for line in out.splitlines() if line.startswith("panda "))
    assert panda[1] == "urdf" and panda[4] == "panda_hand" and panda[5] == "8"  # the finger mimic followed


def test_bench_delegates_to_validation_bench(monkeypatch):
    seen = {}
    fake = types.ModuleType("finite_screw.validation.bench")
    fake.main = lambda args: seen.setdefault("args", args) and 0
    fake.add_arguments = lambda p: (p.add_argument("--batch"), p.add_argument("--quantities"))
    monkeypatch.setitem(sys.modules, "finite_screw.validation.bench", fake)
    import finite_screw.validation as validation

    monkeypatch.setattr(validation, "bench", fake, raising=False)
    assert main(["bench", "--suites", "core", "--robots", "panda", "--batch", "1,64", "--quantities", "fk",
                 "--out", "somewhere"]) == 0
    a = seen["args"]
    assert (a.robots, a.batch, a.quantities, a.out) == ("panda", "1,64", "fk", "somewhere")



# ---------------------------------------------------------------------- missing extras
# (the same commands on a real core-only install: tests/test_core_only.py)


def _raise_missing(name):
    def handler(args):
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    return handler


@pytest.mark.parametrize("module,extra", [("pinocchio", "validation"), ("matplotlib.pyplot", "validation"),
                                          ("numba", "fast"), ("torch", "torch")])
def test_a_missing_extra_prints_the_advice_and_exits_2(monkeypatch, capsys, module, extra):
    import finite_screw.cli as cli

    monkeypatch.setattr(cli, "_cmd_list", _raise_missing(module))
    assert main(["list"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("finite-screw list: ") and f"pip install 'finite-screw[{extra}]'" in err
    assert repr(module.split(".")[0]) in err


def test_a_missing_module_of_finite_screw_itself_is_a_bug_and_raises(monkeypatch):
    import finite_screw.cli as cli

    monkeypatch.setattr(cli, "_cmd_list", _raise_missing("finite_screw.nowhere"))
    with pytest.raises(ModuleNotFoundError):
        main(["list"])


def test_missing_robot_data_prints_the_advice_and_exits_2(monkeypatch, capsys):
    from finite_screw import robots

    monkeypatch.setenv(robots.ROBOTS_DIR_ENV, "/nonexistent/robots")
    for argv in (["list"], ["fk", "panda"]):
        assert main(argv) == 2
        assert "FINITE_SCREW_ROBOTS_DIR" in capsys.readouterr().err


def test_validate_checks_its_modules_before_any_work(monkeypatch, capsys, tmp_path):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "matplotlib" else real(name, *a))
    out = tmp_path / "out"
    assert main(["validate", "--robots", "panda", "--configs", "2", "--out", str(out)]) == 2
    assert "'matplotlib'" in capsys.readouterr().err
    assert not out.exists()


def test_validate_needs_one_installed_peer_not_all(monkeypatch, capsys):
    import importlib.util

    import finite_screw.cli as cli

    real = importlib.util.find_spec
    absent = {"pydrake", "mujoco"}
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name in absent else real(name, *a))
    args = cli.build_parser().parse_args(["validate", "--peers", "pinocchio,drake,mujoco"])
    assert cli._missing_modules(args) == []  # pinocchio is there: the harness records the others
    args = cli.build_parser().parse_args(["validate", "--peers", "drake,mujoco"])
    assert cli._missing_modules(args) == ["pydrake", "mujoco"]


def test_bench_skips_a_suite_that_is_not_there_and_refuses_one_that_cannot_import(monkeypatch, capsys):
    import finite_screw.cli as cli

    fake = types.ModuleType("fake_suite")
    fake.main = lambda args: 0
    fake.add_arguments = lambda p: None
    broken = ModuleNotFoundError("No module named 'pinocchio'", name="pinocchio")
    monkeypatch.setattr(cli, "_bench_modules", lambda: ({"core": fake}, {"peers": broken}))
    assert main(["bench", "--suites", "core,ik"]) == 0  # ik's module does not exist: skipped
    assert main(["bench", "--suites", "ik"]) == 2  # nothing left to run
    assert main(["bench", "--suites", "core,peers"]) == 2
    assert "pip install 'finite-screw[validation]'" in capsys.readouterr().err
