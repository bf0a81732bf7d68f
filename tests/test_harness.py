"""The cross-validation harness: metrics, sampler, attribution, files, peers.

Fast by design (a few seconds): the robots are hand-written URDFs, panda
at a handful of configurations, and each peer is loaded only where needed.
The all-robot sweep is marked ``sweep`` (``make validate``).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from finite_screw import robots
from finite_screw.validation import compare, harness, sampling
from finite_screw.validation.adapters import load_adapter
from finite_screw.validation.report import FILES, write_atomic, write_report

PLANAR_2R = str(robots.test_urdf_path("planar_2r"))

# A tree whose siblings are in *reverse* alphabetical order in the file, so
# Pinocchio (siblings sorted) and finite-screw / pytorch-kinematics (file
# order) number the joints differently; with a continuous joint (Pinocchio
# stores cos, sin) and a prismatic one.
TREE_URDF = """<?xml version="1.0"?>
<robot name="sibling_tree">
  <link name="base"/><link name="z_link"/><link name="a_link"/><link name="tip"/>
  <joint name="z_joint" type="continuous">
    <parent link="base"/><child link="z_link"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.4 -0.3 0.2"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="a_joint" type="prismatic">
    <parent link="base"/><child link="a_link"/>
    <origin xyz="-0.2 0 0.5" rpy="0 0.5 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.4" effort="1" velocity="1"/>
  </joint>
  <joint name="m_joint" type="revolute">
    <parent link="z_link"/><child link="tip"/>
    <origin xyz="0.7 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.5" upper="3.5" effort="1" velocity="1"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def tree_urdf(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "sibling_tree.urdf"
    path.write_text(TREE_URDF)
    return str(path)


# --------------------------------------------------------------------------
# Metrics


def rodrigues(axis, angle):
    """Independent rotation: R = I + sin(t) K + (1 - cos(t)) K^2."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def test_geodesic_angle_matches_rodrigues_from_tiny_to_half_turn():
    rng = np.random.default_rng(1)
    angles = np.concatenate([[1e-14, 1e-10, 1e-7, 0.3, 2.0, np.pi - 1e-6, np.pi],
                             rng.uniform(0, np.pi, 50)])
    for t in angles:
        Ra = rodrigues(rng.standard_normal(3), rng.uniform(-np.pi, np.pi))
        Rb = Ra @ rodrigues(rng.standard_normal(3), t)
        Ta, Tb = np.eye(4), np.eye(4)
        Ta[:3, :3], Tb[:3, :3] = Ra, Rb
        got = compare.rotation_error(Ta, Tb)
        # Relative accuracy even for tiny angles, where arccos(trace) gives 0.
        assert abs(got - t) <= 1e-15 + 1e-9 * t, (t, got)


def test_position_and_jacobian_errors():
    Ta, Tb = np.tile(np.eye(4), (2, 1, 1)), np.tile(np.eye(4), (2, 1, 1))
    Tb[1, :3, 3] = [3e-7, 4e-7, 0]
    assert np.allclose(compare.position_error(Ta, Tb), [0, 5e-7])
    Ja, Jb = np.zeros((2, 6, 3)), np.zeros((2, 6, 3))
    Jb[0, 4, 2] = -2e-9
    assert np.allclose(compare.jacobian_error(Ja, Jb), [2e-9, 0])


def test_summary_treats_nan_as_infinite_error():
    m = compare.summarize(np.array([1e-16, np.nan, 2e-16]))
    assert m.max_error == np.inf and m.worst_config == 1 and m.configs == 3


def test_tolerances_per_pair():
    tol = compare.Tolerances(fk=1e-12, jacobian=1e-11)
    assert tol.of("finite-screw", "pinocchio", "fk_rotation") == 1e-12
    assert tol.of("finite-screw", "pinocchio", "jacobian_local") == 1e-11
    # The float32-parsing peer keeps its own tolerance, not scaled.
    assert tol.of("pinocchio", "pytorch-kinematics", "fk_position") == compare.PK_TOL


# --------------------------------------------------------------------------
# Attribution


def _agreement(errors: dict, tol: compare.Tolerances, quantity: str):
    """Synthetic per-config error arrays -> {pair: agrees}, as the harness does."""
    return {frozenset(p): compare.summarize(e).max_error <= tol.of(*p, quantity)
            for p, e in errors.items()}


def test_attribution_names_the_system_that_disagrees_with_both_others():
    rng = np.random.default_rng(0)
    tiny, big = rng.uniform(0, 1e-15, 64), rng.uniform(0, 1e-3, 64)
    tol = compare.Tolerances()
    errors = {("finite-screw", "pinocchio"): big,
              ("finite-screw", "pytorch-kinematics"): tiny + 1e-7,
              ("pinocchio", "pytorch-kinematics"): big}
    blame = compare.attribute_outliers(_agreement(errors, tol, "fk_position"))
    assert blame[frozenset({"finite-screw", "pinocchio"})] == "pinocchio"
    assert blame[frozenset({"pinocchio", "pytorch-kinematics"})] == "pinocchio"
    assert blame[frozenset({"finite-screw", "pytorch-kinematics"})] is None


@pytest.mark.parametrize("pattern", [(True, True, True), (False, False, False),
                                     (True, False, True), (False, True, True)])
def test_attribution_blames_no_one_otherwise(pattern):
    pairs = [frozenset(p) for p in (("a", "b"), ("a", "c"), ("b", "c"))]
    blame = compare.attribute_outliers(dict(zip(pairs, pattern)))
    assert set(blame.values()) == {None}


def test_majority_names_the_outlier_among_five_systems():
    """The 1e-6 case: four float64 systems agree; the float32-parse peer agrees with
    everyone (its tolerance is 1e-5), the wrong one only with it."""
    systems = ["finite-screw", "pinocchio", "mujoco", "drake", "pytorch-kinematics", "wrong"]
    agrees = {frozenset((a, b)): not ("wrong" in (a, b) and "pytorch-kinematics" not in (a, b))
              for i, a in enumerate(systems) for b in systems[i + 1:]}
    assert compare.find_outliers(agrees) == {"wrong"}
    blame = compare.attribute_outliers(agrees)
    assert blame[frozenset(("finite-screw", "wrong"))] == "wrong"
    assert blame[frozenset(("pytorch-kinematics", "wrong"))] is None  # that pair agrees


def test_majority_is_not_a_tie():
    # a~b, c~d, nothing else: two groups of two among four, no strict majority.
    s = "abcd"
    agrees = {frozenset((x, y)): {x, y} in ({"a", "b"}, {"c", "d"})
              for i, x in enumerate(s) for y in s[i + 1:]}
    assert compare.find_outliers(agrees) == set()
    # a~b, b~c, a!~c: two majorities of two, ambiguous.
    agrees = {frozenset("ab"): True, frozenset("bc"): True, frozenset("ac"): False}
    assert compare.find_outliers(agrees) == set()


def test_tolerance_classes_are_the_looser_of_the_pair():
    tol = compare.Tolerances(classes=(("pk", "float32-parse"),))
    assert tol.of("mujoco", "drake", "fk_position") == compare.FK_TOL
    assert tol.of("mujoco", "drake", "jacobian_world") == compare.JAC_TOL
    assert tol.of("mujoco", "pk", "jacobian_world") == compare.PK_TOL
    assert compare.TOLERANCE_CLASSES["float64"] == {"fk": 1e-10, "jacobian": 1e-9}


@pytest.mark.parametrize("make, words", [
    (lambda T: T * np.nan, "non-finite"),
    (lambda T: T[..., :3, :], "shape"),
    (lambda T: T * np.where(np.eye(4) > 0, 0.5, 1.0), "not a rigid transform"),  # cos(q) I
])
def test_pose_checks(make, words):
    T = np.tile(np.eye(4), (2, 3, 1, 1))
    assert compare.check_poses(T, (2, 3, 4, 4), ["a", "b", "c"]) is None
    assert words in compare.check_poses(make(T), (2, 3, 4, 4), ["a", "b", "c"])


def test_attribution_needs_three_systems():
    blame = compare.attribute_outliers({frozenset({"a", "b"}): False})
    assert blame == {frozenset({"a", "b"}): None}


def test_harness_attributes_a_planted_fault():
    """A Pinocchio adapter shifted by 1 mm (a module:Class peer) is named as the outlier."""
    result = harness.run_validation([PLANAR_2R], configs=8, mimic="independent",
                                    peers=("third_party_adapters:ShiftedPinocchio",
                                           "pytorch-kinematics"))
    by = {(r.a, r.b, r.quantity): r for r in result.records}
    assert by["finite-screw", "pinocchio", "fk_position"].outlier == "pinocchio"
    assert by["pinocchio", "pytorch-kinematics", "fk_position"].outlier == "pinocchio"
    assert by["finite-screw", "pytorch-kinematics", "fk_position"].agrees
    assert by["finite-screw", "pinocchio", "fk_rotation"].outlier is None  # rotation is intact
    assert not result.finite_screw_agrees and not result.ok
    assert "outlier" in result.verdicts()["pinocchio"]


# --------------------------------------------------------------------------
# Sampler

TYPES = ["revolute", "continuous", "prismatic", "revolute", "prismatic", "floating"]
LOWER = np.array([-3.5, -np.inf, -0.2, 0.0, 0.0] + [-np.inf] * 7)
UPPER = np.array([3.5, np.inf, 0.3, 0.0, 0.0] + [np.inf] * 7)  # joints 3, 4: no limits


def test_sampler_is_reproducible_and_seeded():
    a = sampling.sample(TYPES, LOWER, UPPER, 200, seed=7)
    b = sampling.sample(TYPES, LOWER, UPPER, 200, seed=7)
    c = sampling.sample(TYPES, LOWER, UPPER, 200, seed=8)
    assert np.array_equal(a.Q, b.Q) and a.regimes == b.regimes
    assert not np.array_equal(a.Q, c.Q)


def test_sampler_regimes():
    s = sampling.sample(TYPES, LOWER, UPPER, 400, seed=0)
    regimes = np.array(s.regimes)
    assert set(regimes) == set(sampling.REGIMES) and regimes[0] == "zero"
    assert np.all(s.Q[0, :5] == 0) and np.array_equal(s.Q[0, 8:12], [0, 0, 0, 1])
    lo, hi = sampling.joint_ranges(TYPES, LOWER, UPPER)
    # Defaults: continuous and limitless revolute +-pi, limitless prismatic +-1 m.
    assert np.allclose(lo[:5], [-3.5, -np.pi, -0.2, -np.pi, -1.0])
    assert np.allclose(hi[:5], [3.5, np.pi, 0.3, np.pi, 1.0])
    inside = (s.Q[:, :5] >= lo[:5]) & (s.Q[:, :5] <= hi[:5])
    assert inside.all()
    lim = s.Q[regimes == "limits", :5]
    assert np.all((lim == lo[:5]) | (lim == hi[:5]))
    half = s.Q[regimes == "half_turn"]
    assert np.all(np.abs(half[:, 1]) == np.pi)  # continuous: exactly +-pi
    assert np.all(np.isin(half[:, 0], sampling.HALF_TURNS))  # its range reaches pi
    assert np.any(np.abs(half[:, 0]) < np.pi)  # near as well as at
    assert np.allclose(half[:, 11], 0)  # floating: a half-turn quaternion
    assert np.allclose(np.linalg.norm(s.Q[:, 8:12], axis=1), 1)


def test_sampler_keeps_half_turns_inside_a_short_range():
    s = sampling.sample(["revolute"], [-1.0], [1.0], 100, seed=0)
    assert np.all(np.abs(s.Q) <= 1.0)


# --------------------------------------------------------------------------
# Files


def test_atomic_write_leaves_nothing_behind_on_failure(tmp_path):
    target = tmp_path / "agreement.md"
    write_atomic(target, lambda f: f.write("old, complete"))

    def failing(f):
        f.write("half of a rep")
        raise RuntimeError("writer crashed")

    with pytest.raises(RuntimeError):
        write_atomic(target, failing)
    with pytest.raises(RuntimeError):
        write_atomic(tmp_path / "new.json", failing)
    assert sorted(os.listdir(tmp_path)) == ["agreement.md"]  # no temp file, no new.json
    assert target.read_text() == "old, complete"


@pytest.fixture(scope="module")
def tree_result(tree_urdf):
    return harness.run_validation([tree_urdf, PLANAR_2R], configs=16, seed=3)


def test_report_files_and_json_schema(tree_result, tmp_path):
    paths = write_report(tree_result, tmp_path / "out")
    assert sorted(p.name for p in paths.values()) == sorted(FILES)
    assert sorted(os.listdir(tmp_path / "out")) == sorted(FILES)
    data = json.loads((tmp_path / "out" / "agreement.json").read_text())
    assert {"environment", "records", "load_failures"} <= set(data)
    for key in ("python", "numpy", "pinocchio", "pytorch-kinematics", "torch", "finite-screw",
                "seed", "configs_per_robot", "dtype", "date_utc", "command", "runtime_s"):
        assert key in data["environment"], key
    need = {"robot", "a", "b", "quantity", "configs", "max_error", "median_error",
            "p99_error", "tolerance", "agrees", "outlier", "mimic"}
    assert data["records"] and all(need <= set(r) for r in data["records"])
    assert (tmp_path / "out" / "agreement.png").read_bytes()[:4] == b"\x89PNG"
    md = (tmp_path / "out" / "agreement.md").read_text()
    assert "## Tolerances" in md and "## Load failures" in md and "sibling_tree" in md


def test_sibling_order_continuous_and_prismatic_agree_across_all_three(tree_result, tree_urdf):
    pin = load_adapter("pinocchio", tree_urdf, mimic=False)
    fs = load_adapter("finite-screw", tree_urdf, mimic=False)
    assert fs.joint_names == ["z_joint", "m_joint", "a_joint"]  # file order, depth first
    assert [pin.model.names[i] for i in range(1, pin.model.njoints)] == [
        "a_joint", "z_joint", "m_joint"]  # siblings sorted: the orders really differ
    recs = [r for r in tree_result.records if r.robot == "sibling_tree"]
    assert {(r.a, r.b) for r in recs} == {("finite-screw", "pinocchio"),
                                          ("finite-screw", "pytorch-kinematics"),
                                          ("pinocchio", "pytorch-kinematics")}
    assert all(r.agrees for r in recs), [r for r in recs if not r.agrees]
    assert all(r.max_error < 1e-13 for r in recs if "pytorch-kinematics" not in (r.a, r.b))


def test_pinocchio_adapter_against_a_hand_computation():
    """planar_2r (links 1.0 and 0.8 about z): closed-form tool pose and Jacobian."""
    pin = load_adapter("pinocchio", PLANAR_2R, mimic=True)
    q = np.array([[0.3, -1.1], [np.pi - 1e-9, 2.5]])
    T = pin.fk(q, ["tool"])[:, 0]
    J = pin.jacobian(q, "tool", "local_world_aligned")
    for (q1, q2), Tk, Jk in zip(q, T, J):
        x = np.cos(q1) + 0.8 * np.cos(q1 + q2)
        y = np.sin(q1) + 0.8 * np.sin(q1 + q2)
        assert np.allclose(Tk[:3, 3], [x, y, 0], atol=1e-14)
        assert np.isclose(np.arctan2(Tk[1, 0], Tk[0, 0]),
                          np.angle(np.exp(1j * (q1 + q2))), atol=1e-14)
        expect = np.zeros((6, 2))
        expect[0] = [-y, -0.8 * np.sin(q1 + q2)]
        expect[1] = [x, 0.8 * np.cos(q1 + q2)]
        expect[5] = [1, 1]
        assert np.allclose(Jk, expect, atol=1e-14)


# --------------------------------------------------------------------------
# The peers on a real robot, and mimic joints


@pytest.fixture(scope="module")
def panda_result():
    return harness.run_validation("panda", configs=12, seed=0)


def test_pytorch_kinematics_really_differs_at_float32_level(panda_result):
    """The table can say no: pk's float32 parse shows as ~1e-8..1e-7, not 0."""
    for q in ("fk_position", "fk_rotation", "jacobian_local_world_aligned"):
        (r,) = [r for r in panda_result.pair("pinocchio", "pytorch-kinematics")
                if r.quantity == q and r.mimic == "independent"]
        assert 1e-9 < r.max_error < 1e-6, (q, r.max_error)
        assert r.agrees and r.tolerance == compare.PK_TOL
    for r in panda_result.pair("finite-screw", "pinocchio"):
        assert r.max_error < 1e-13 and r.agrees


def test_mimic_modes_are_explicit(panda_result):
    modes = {(r.a, r.b, r.mimic) for r in panda_result.records}
    assert ("finite-screw", "pinocchio", "followed") in modes
    assert ("finite-screw", "pytorch-kinematics", "independent") in modes
    assert not any(m == "followed" and "pytorch-kinematics" in (a, b) for a, b, m in modes)
    (skip,) = panda_result.skipped
    assert skip.system == "pytorch-kinematics" and skip.mimic == "followed"
    assert "mimic" in skip.reason


def test_pinocchio_mimic_follower_has_no_coordinate():
    urdf = robots.urdf_path("panda")
    followed = load_adapter("pinocchio", urdf, mimic=True)
    independent = load_adapter("pinocchio", urdf, mimic=False)
    assert "panda_finger_joint2" not in followed.joint_names
    assert "panda_finger_joint2" in independent.joint_names
    assert (followed.nq, independent.nq) == (8, 9)
    with pytest.raises(ValueError, match="cannot follow mimic"):
        load_adapter("pytorch-kinematics", urdf, mimic=True)


def test_a_load_failure_is_recorded_not_fatal(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='broken'><link name='a'/>")
    result = harness.run_validation([str(broken), PLANAR_2R], configs=4,
                                    peers=("pinocchio",))
    assert {f.system for f in result.load_failures if f.robot == "broken"} == {
        "finite-screw", "pinocchio"}
    assert any(r.robot == "planar_2r" for r in result.records)


def test_pinocchio_unknown_frame_raises():
    pin = load_adapter("pinocchio", PLANAR_2R, mimic=True)
    with pytest.raises(KeyError):
        pin.frame_id("no_such_link")


# --------------------------------------------------------------------------
# The conformance check


def test_assert_agrees_passes_and_fails():
    import finite_screw.validation

    result = finite_screw.validation.assert_agrees(PLANAR_2R, configs=8)
    assert result.finite_screw_agrees
    with pytest.raises(AssertionError, match="worst: planar_2r"):
        finite_screw.validation.assert_agrees(PLANAR_2R, configs=8, fk_tol=1e-300,
                                              jac_tol=1e-300)


def test_unknown_robot_name():
    with pytest.raises(KeyError, match="closest: panda"):
        harness.resolve_robots("pandas")


# --------------------------------------------------------------------------
# The sweep (make validate): every registered robot against Pinocchio


@pytest.mark.sweep
@pytest.mark.parametrize("name", robots.names())
def test_sweep_finite_screw_agrees_with_pinocchio(name):
    result = harness.run_validation([name], configs=256, peers=("pinocchio",))
    failed = {(f.system, f.mimic) for f in result.load_failures}
    if not result.records and {s for s, _ in failed} == {"finite-screw", "pinocchio"}:
        pytest.skip(f"neither system loads {name}")
    # finite-screw must load whatever Pinocchio loads, in each mimic mode.
    for system, mode in failed:
        assert system != "finite-screw" or ("pinocchio", mode) in failed, result.load_failures
    bad = result.disagreements()
    assert not bad, bad[:3]


def test_resolve_robots_takes_corpus_names():
    """A registry name of an MJCF model resolves to its file (not to a URDF path)."""
    from finite_screw import robots as registry

    name = "dmc_cheetah"
    try:
        path = registry.model_path(name)
    except (KeyError, FileNotFoundError):
        pytest.skip("the corpus packages are not installed (make corpus)")
    assert harness.resolve_robots(name) == [(name, str(path))]
    assert str(path).endswith(".xml")
