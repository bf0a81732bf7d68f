"""The robot registry: names, paths, end-effectors, and finding example-robot-data."""

from __future__ import annotations

import importlib.metadata
import site
import sys
import types
import warnings
from pathlib import Path

import pytest

import finite_screw

from finite_screw import robots
from finite_screw.errors import InvalidInputError, NotFoundError, RobotNotFoundError, URDFError
from finite_screw.io.urdf import parse_urdf


def _has_erd() -> bool:
    try:
        robots.examples_robot_data_dir()
    except FileNotFoundError:
        return False
    return True


needs_erd = pytest.mark.skipif(not _has_erd(), reason="example-robot-data is not installed")


# --------------------------------------------------------------------------
# The table itself (no example-robot-data needed)
# --------------------------------------------------------------------------


def test_names_sorted_unique_lowercase():
    names = robots.names()
    assert names == sorted(set(names))
    assert len(names) == 69
    assert all(n == n.lower() and " " not in n for n in names)
    for expected in ("panda", "ur5", "ur3", "ur3_empty", "talos_full_v2", "tiago_dual", "pr2", "a1", "hector_quadrotor"):
        assert expected in names


def test_end_effector_choices():
    assert robots.end_effector("panda") == "panda_hand"
    assert robots.end_effector("ur5") == "tool0"
    assert robots.end_effector("kinova") == "j2s6s200_end_effector"
    assert robots.end_effector("pr2") == "r_gripper_tool_frame"
    assert robots.end_effector("a1") is None


def test_unknown_robot():
    with pytest.raises(RobotNotFoundError) as info:
        robots.end_effector("pandas")
    assert isinstance(info.value, KeyError)
    assert "panda" in str(info.value)  # the closest names are listed
    with pytest.raises(RobotNotFoundError):
        robots.urdf_path("nope")
    with pytest.raises(RobotNotFoundError):
        robots.info("nope")


def test_check_registry_is_clean():
    assert robots.check_registry() == []


# --------------------------------------------------------------------------
# The corpus packages' robots (MJCF and URDF; present when make corpus ran)
# --------------------------------------------------------------------------


def _installed(package: str) -> bool:
    try:
        robots.corpus_package_dir(package)
    except FileNotFoundError:
        return False
    return True


CORPUS = [n for n in robots.names(corpus=True) if n not in robots.names()]


def test_corpus_names_and_formats():
    assert CORPUS and CORPUS == sorted(CORPUS)
    prefixes = {"dm_control": "dmc_", "gymnasium": "gym_", "gymnasium_robotics": "gymr_", "robosuite": "rs_",
                "robosuite_models": "rsm_"}
    for name in CORPUS:
        e = robots.entry(name)
        assert name.startswith(prefixes[e["package"]]) and e["format"] in robots.FORMATS, name
    assert robots.entry("dmc_cheetah")["format"] == "mjcf" and robots.entry("rs_urdf_panda_arm")["format"] == "urdf"
    # names() keeps its meaning: the example-robot-data URDFs
    assert not set(CORPUS) & set(robots.names())


@pytest.mark.parametrize("name", CORPUS)
def test_corpus_robot_loads_with_its_reader(name):
    e = robots.entry(name)
    if not _installed(e["package"]):
        with pytest.raises(finite_screw.RobotDataNotFoundError, match=r"pip install --no-deps"):
            robots.model_path(name)
        return
    info = robots.info(name)
    assert info.format == e["format"] and info.path.is_file() and info.package == e["package"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = robots.load(name)
    assert robot.nq >= 1
    if info.end_effector is not None:
        assert info.end_effector in robot.frame_names
    if info.format != "urdf":
        with pytest.raises(InvalidInputError, match="use robots.model_path"):
            robots.urdf_path(name)


# --------------------------------------------------------------------------
# Against the installed example-robot-data
# --------------------------------------------------------------------------


@needs_erd
def test_registry_covers_every_installed_urdf():
    root = robots.examples_robot_data_dir()
    installed = {p.relative_to(root) for p in root.rglob("*.urdf")}
    assert {robots.urdf_path(n).relative_to(root) for n in robots.names()} == installed


@needs_erd
def test_info():
    i = robots.info("panda")
    assert (i.name, i.end_effector, i.family, i.kind) == ("panda", "panda_hand", "panda", "arm")
    assert i.path == robots.urdf_path("panda") and i.path.is_file()
    with pytest.raises(AttributeError):
        i.kind = "legged"  # frozen
    for name in robots.names():
        assert robots.info(name).kind in robots.CATEGORIES


@needs_erd
def test_ur3_names():
    assert robots.urdf_path("ur3").name == "ur3_robot.urdf"
    with pytest.raises(URDFError, match="no <link>"):
        parse_urdf(robots.urdf_path("ur3_empty"))


@needs_erd
def test_end_effectors_are_links():
    # check_registry does this too; here the failure names the robot.
    for name in robots.names():
        ee = robots.end_effector(name)
        if ee is not None:
            assert ee in parse_urdf(robots.urdf_path(name)).links, name


# --------------------------------------------------------------------------
# Finding example-robot-data
# --------------------------------------------------------------------------


def test_env_override(tmp_path, monkeypatch):
    (tmp_path / "panda_description" / "urdf").mkdir(parents=True)
    fake = tmp_path / "panda_description" / "urdf" / "panda.urdf"
    fake.write_text('<robot name="p"><link name="a"/></robot>')
    monkeypatch.setenv(robots.ROBOTS_DIR_ENV, str(tmp_path))
    assert robots.examples_robot_data_dir() == tmp_path
    assert robots.urdf_path("panda") == fake
    with pytest.raises(FileNotFoundError, match="ur5_robot.urdf is missing"):
        robots.urdf_path("ur5")


def test_env_override_must_exist(tmp_path, monkeypatch):
    monkeypatch.setenv(robots.ROBOTS_DIR_ENV, str(tmp_path / "nope"))
    with pytest.raises(FileNotFoundError, match=robots.ROBOTS_DIR_ENV):
        robots.examples_robot_data_dir()


def test_not_installed(monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.delenv(robots.ROBOTS_DIR_ENV, raising=False)
    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    monkeypatch.setattr(sys, "path", [])
    monkeypatch.setattr(site, "getsitepackages", lambda: [])
    monkeypatch.setattr(site, "getusersitepackages", lambda: "/nonexistent")
    with pytest.raises(finite_screw.RobotDataNotFoundError, match=r"pip install 'finite-screw\[validation\]'"):
        robots.examples_robot_data_dir()
    # The table still checks out without the data.
    assert robots.check_registry() == []


@needs_erd
def test_found_through_sys_path(monkeypatch):
    # Without the distribution metadata, the sys.path scan finds it.
    real = robots.examples_robot_data_dir()
    site_packages = real.parents[3]

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.delenv(robots.ROBOTS_DIR_ENV, raising=False)
    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    monkeypatch.setattr(sys, "path", [str(site_packages)])
    assert robots.examples_robot_data_dir() == real


# --------------------------------------------------------------------------
# load() and the shipped test URDFs
# --------------------------------------------------------------------------


@needs_erd
def test_load_forwards_to_robot_from_urdf(monkeypatch):
    # A stand-in Robot, so this does not depend on finite_screw.robot.
    calls = []

    class Robot:
        @classmethod
        def from_urdf(cls, source, **kwargs):
            calls.append((source, kwargs))
            return "robot"

    monkeypatch.setitem(sys.modules, "finite_screw.robot", types.SimpleNamespace(Robot=Robot))
    assert robots.load("ur5", mimic=False, floating_base=True) == "robot"
    assert calls == [(robots.urdf_path("ur5"), {"mimic": False, "floating_base": True})]


def test_test_urdfs():
    assert robots.test_urdf_names() == ["planar_2r", "tree_all_types"]
    for name in robots.test_urdf_names():
        path = robots.test_urdf_path(name)
        assert isinstance(path, Path) and path.is_file()
        assert parse_urdf(path).name == name
    with pytest.raises(NotFoundError, match="planar_2r"):
        robots.test_urdf_path("planar_2")
    assert "planar_2r" not in robots.names()  # the registry is example-robot-data only


# --------------------------------------------------------------------------
# finite_screw.robots is finite_screw.registry under the user-facing name
# --------------------------------------------------------------------------


def test_robots_re_exports_the_registry():
    from finite_screw import registry

    assert robots.__all__ == registry.__all__
    for name in registry.__all__ + ["ERD", "FORMATS", "CORPUS_PACKAGES", "corpus_package_dir"]:
        assert getattr(robots, name) is getattr(registry, name), name
    # The robot categories are not the joint kinds (finite_screw.model.KINDS).
    assert "arm" in registry.CATEGORIES and not hasattr(registry, "KINDS")


def test_entry_is_a_copy_of_the_row():
    row = robots.entry("dmc_cheetah")
    assert (row["format"], row["package"]) == ("mjcf", "dm_control")
    row["format"] = "urdf"
    assert robots.entry("dmc_cheetah")["format"] == "mjcf"
    with pytest.raises(RobotNotFoundError, match="no_such_robot"):
        robots.entry("no_such_robot")


def test_mechanisms_load_with_their_loops():
    """The closed-loop table: every entry loads by name with its closures, its
    end effector is one of its frames, and the names are sorted and new."""
    mech = sorted(set(robots.names(mechanisms=True)) - set(robots.names()))
    assert mech == sorted(mech) and {"bennett", "cassie", "delta", "fourbar", "prs3", "stewart"} <= set(mech)
    assert not set(mech) & set(robots.names(corpus=True))
    for name in mech:
        robot = robots.load(name)
        assert robot.closures, name
        ee = robots.end_effector(name)
        assert ee is None or ee in robot.frame_names, (name, ee)
        assert robots.info(name).kind in robots.CATEGORIES
    assert robots.model_path("fourbar").is_file()  # shipped in finite_screw.robot_data
