"""The example adapter of docs/adapters.md ("Checking your own kinematics library"), run exactly
as printed (it moved there from the README).

The code is cut out of docs/adapters.md between its markers, written to ``my_fk.py``
and named by ``module:Class``, as a user would. Its reference is the other
float64 systems: it must agree with finite-screw and Pinocchio within the
float64 tolerances, and an error planted in it must make it the outlier.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from finite_screw.validation import harness

PAGE = Path(__file__).resolve().parents[1] / "docs" / "adapters.md"


@pytest.fixture(scope="module")
def my_fk(tmp_path_factory):
    text = PAGE.read_text()
    match = re.search(r"<!-- example-adapter:start -->\s*```python\n(.*?)```\s*<!-- example-adapter:end -->",
                      text, re.S)
    assert match, "docs/adapters.md lost its example adapter"
    code = match.group(1)
    assert 30 <= len(code.splitlines()) <= 60
    d = tmp_path_factory.mktemp("user")
    (d / "my_fk.py").write_text(code)
    sys.path.insert(0, str(d))
    try:
        yield code
    finally:
        sys.path.remove(str(d))
        sys.modules.pop("my_fk", None)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_the_readme_adapter_agrees_with_the_float64_systems(my_fk, robot):
    result = harness.run_validation(robot, configs=8, peers=("pinocchio", "my_fk:MyFK"))
    mine = [r for r in result.records if "my-fk" in (r.a, r.b)]
    assert {r.quantity for r in mine} == {"fk_position", "fk_rotation", "jacobian_local_world_aligned"}
    assert all(r.agrees and r.max_error < 1e-13 for r in mine), mine
    assert not [f for f in result.load_failures if f.system == "my-fk"]
    assert result.ok


def test_a_bug_in_the_readme_adapter_is_named(my_fk, monkeypatch):
    import my_fk as module

    real = module.rotation
    monkeypatch.setattr(module, "rotation", lambda axis, angle: real(axis, angle * (1 + 1e-7)))
    result = harness.run_validation("ur5", configs=8, peers=("pinocchio", "my_fk:MyFK"),
                                    mimic="independent")
    assert set(result.outliers()) == {"my-fk"} and not result.ok
