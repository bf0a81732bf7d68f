"""Run the cross-validation: every robot x pair of systems x quantity.

:func:`run_validation` loads each robot into each system (a failure is
recorded, not fatal), draws the same configurations for all of them,
compares FK and Jacobians pair by pair, and returns a :class:`Result` that
``validation.report`` turns into files.  :func:`assert_agrees` is the
one-line conformance check for other projects' CI.

Mimic joints: a run is either

- ``independent`` (``mimic=False`` everywhere): every follower is its own
  DoF; all three systems can do this, so all three pairs are comparable; or
- ``followed`` (``mimic=True``): finite-screw and Pinocchio drive followers
  from their leaders.  pytorch-kinematics cannot, so on a robot with mimic
  joints it is skipped, with the reason recorded.

``mimic="both"`` (the default) runs ``independent`` on every robot and adds
``followed`` on the robots that have mimic joints (on the others the two
runs are identical).
"""

from __future__ import annotations

import glob
import os
import platform
import sys
import time
import warnings
import zlib
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from . import compare
from .adapters import SYSTEMS, load_adapter, urdf_mimic_joints
from .sampling import sample

__all__ = [
    "MIMIC_MODES",
    "Record",
    "Failure",
    "Skip",
    "Result",
    "resolve_robots",
    "run_validation",
    "assert_agrees",
    "environment",
]

MIMIC_MODES = ("independent", "followed")
_REFERENCE_OF = {
    "jacobian_world": "world",
    "jacobian_local": "local",
    "jacobian_local_world_aligned": "local_world_aligned",
}
_CHUNK = 1024  # configurations per batch: bounds memory on big trees


@dataclass(frozen=True)
class Record:
    """One robot x pair x quantity x mimic mode.

    The JSON report's schema; ``worst_frame`` and ``worst_regime`` locate
    the worst configuration, so a disagreement can be reproduced.
    """

    robot: str
    a: str
    b: str
    quantity: str
    configs: int
    max_error: float
    median_error: float
    p99_error: float
    tolerance: float
    agrees: bool
    outlier: str | None
    mimic: str
    worst_frame: str       # where the max error occurred
    worst_regime: str      # sampler regime of the worst configuration


@dataclass(frozen=True)
class Failure:
    """A system that could not load a robot (stage 'load') or raised later."""

    robot: str
    system: str
    error: str
    mimic: str
    stage: str = "load"


@dataclass(frozen=True)
class Skip:
    """A comparison deliberately not made, and why."""

    robot: str
    system: str
    mimic: str
    reason: str


@dataclass(frozen=True)
class Result:
    environment: dict
    records: tuple[Record, ...]
    load_failures: tuple[Failure, ...]
    skipped: tuple[Skip, ...] = ()
    notes: tuple[str, ...] = ()

    def pair(self, a: str = "finite-screw", b: str = "pinocchio") -> list[Record]:
        return [r for r in self.records if {r.a, r.b} == {a, b}]

    def disagreements(self, a: str = "finite-screw", b: str = "pinocchio") -> list[Record]:
        return [r for r in self.pair(a, b) if not r.agrees]

    def compute_failures(self, systems=("finite-screw", "pinocchio")) -> list[Failure]:
        """Systems that loaded a robot and then raised while computing.

        One of finite-screw / Pinocchio raising means their agreement on that
        robot is unknown, so ``finite_screw_agrees`` is False.
        """
        return [f for f in self.load_failures if f.stage == "compute" and f.system in systems]

    @property
    def finite_screw_agrees(self) -> bool:
        """finite-screw agrees with Pinocchio on every robot both load."""
        return not self.disagreements() and not self.compute_failures()

    def to_dict(self) -> dict:
        return {
            "environment": self.environment,
            "records": [asdict(r) for r in self.records],
            "load_failures": [asdict(f) for f in self.load_failures],
            "skipped": [asdict(s) for s in self.skipped],
            "notes": list(self.notes),
        }


# --------------------------------------------------------------------------
# Robots


def _example_robot_data_dir() -> Path | None:
    for site in sys.path:
        d = Path(site) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if d.is_dir():
            return d
    return None


def _registry():
    """``(names, urdf_path)`` from ``finite_screw.robots`` or a fallback.

    The fallback (every example-robot-data URDF by file stem) only serves
    while the registry module does not exist yet.
    """
    try:
        from finite_screw import robots as registry
    except ImportError:
        registry = None
    if registry is not None and hasattr(registry, "names"):
        return list(registry.names()), registry.urdf_path
    found = {}
    root = _example_robot_data_dir()
    if root is not None:
        for path in sorted(glob.glob(str(root / "**" / "*.urdf"), recursive=True)):
            found.setdefault(Path(path).stem, path)

    def urdf_path(name):
        from finite_screw import RobotNotFoundError

        if name not in found:
            raise RobotNotFoundError(name, found)
        return found[name]

    return list(found), urdf_path


def resolve_robots(robots) -> list[tuple[str, str]]:
    """Names and URDF paths -> ``[(label, path)]``.

    ``robots`` is ``"all"``, a comma-separated string or a list; each item is
    a registry name or a path to a URDF file.  An unknown name raises
    ``finite_screw.RobotNotFoundError`` (a ``KeyError``).
    """
    names, urdf_path = _registry()
    if isinstance(robots, str):
        robots = names if robots == "all" else [r for r in robots.split(",") if r.strip()]
    out = []
    for item in robots:
        item = str(item).strip()
        if item.endswith(".urdf") or os.sep in item or Path(item).is_file():
            if not Path(item).is_file():
                raise FileNotFoundError(f"no URDF file at {item!r}")
            out.append((Path(item).stem, str(item)))
        else:
            out.append((item, str(urdf_path(item))))
    return out


# --------------------------------------------------------------------------
# Environment


def _version(module: str, dist: str | None = None) -> str:
    try:
        from importlib.metadata import version

        return version(dist or module)
    except Exception:
        try:
            return getattr(__import__(module), "__version__", "unknown")
        except ImportError:
            return "not installed"


def environment(*, seed, configs, mimic, command=None, runtime_s=None) -> dict:
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": _version("pinocchio", "pin"),
        "pytorch-kinematics": _version("pytorch_kinematics", "pytorch-kinematics"),
        "torch": _version("torch"),
        "finite-screw": _version("finite_screw", "finite-screw"),
        "platform": platform.platform(),
        "seed": seed,
        "configs_per_robot": configs,
        "dtype": "float64",
        "mimic": mimic,
        "date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": command if command is not None else " ".join(sys.argv),
        "runtime_s": runtime_s,
    }


# --------------------------------------------------------------------------
# The comparison of one robot in one mimic mode


def _robot_seed(seed: int, robot: str) -> int:
    """A per-robot seed, so a robot's samples do not depend on the others."""
    return int(np.random.SeedSequence([seed, zlib.crc32(robot.encode())]).generate_state(1)[0])


@dataclass
class _Accumulator:
    """Per-configuration errors of one pair and quantity, max over frames."""

    n: int
    error: np.ndarray = field(init=False)
    frame: np.ndarray = field(init=False)

    def __post_init__(self):
        self.error = np.full(self.n, -np.inf)
        self.frame = np.full(self.n, "", dtype=object)

    def add(self, rows: slice, err: np.ndarray, frame: str) -> None:
        err = np.where(np.isnan(err), np.inf, err)
        better = err > self.error[rows]
        self.error[rows] = np.where(better, err, self.error[rows])
        self.frame[rows] = np.where(better, frame, self.frame[rows])


def _load(robot, path, systems, mimic_mode, failures, skipped, notes):
    mimic = mimic_mode == "followed"
    followers = urdf_mimic_joints(path)
    adapters, joint_names = {}, None
    for system in systems:
        if system == "pytorch-kinematics" and mimic and followers:
            skipped.append(Skip(robot, system, mimic_mode,
                                f"cannot follow mimic joints ({len(followers)} in this URDF)"))
            continue
        try:
            # A parser's warnings (e.g. how it read an odd URDF) go into the
            # report's notes instead of scrolling past on stderr.
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                adapter = load_adapter(system, path, mimic=mimic, joint_names=joint_names)
        except Exception as exc:  # any failure of a peer is data, not a crash
            failures.append(Failure(robot, system, f"{type(exc).__name__}: {exc}", mimic_mode))
            continue
        finally:
            for w in {str(w.message) for w in caught}:
                notes.append(f"{robot} ({mimic_mode}): {system} warned: {w}")
        adapters[system] = adapter
        joint_names = joint_names or adapter.joint_names  # the first one wins
    return adapters


def _compare_robot(robot, path, systems, mimic_mode, n, seed, tol, out):
    records, failures, skipped, notes = out
    adapters = _load(robot, path, systems, mimic_mode, failures, skipped, notes)
    if len(adapters) < 2:
        return
    ref = next(iter(adapters.values()))  # finite-screw when it loaded
    # Compare the links every system reports (normally all of them: each
    # one names its frames after the URDF links); note any left out.
    known = [set(a.frame_names) for a in adapters.values()]
    frames = [f for f in ref.frame_names if all(f in k for k in known)]
    for a in adapters.values():
        lost = sorted(set(a.frame_names) - set(frames))
        if lost:
            notes.append(f"{robot} ({mimic_mode}): {a.name} frames not compared: "
                         f"{', '.join(lost[:8])}{' ...' if len(lost) > 8 else ''}")
    samples = sample(ref.joint_types, ref.lower, ref.upper, n, _robot_seed(seed, robot))

    names = list(adapters)
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1:]]
    acc = {}
    for a, b in pairs:
        for q in compare.QUANTITIES:
            ref_name = _REFERENCE_OF.get(q)
            if ref_name is None or (ref_name in adapters[a].references
                                    and ref_name in adapters[b].references):
                acc[a, b, q] = _Accumulator(n)
    broken = set()

    def run(system, what, fn):
        """Call one system; a raise removes it from this robot (recorded)."""
        if system in broken:
            return None
        try:
            return fn()
        except Exception as exc:
            broken.add(system)
            failures.append(Failure(robot, system, f"{type(exc).__name__}: {exc} "
                                    f"(while computing {what})", mimic_mode, "compute"))
            return None

    for start in range(0, n, _CHUNK):
        rows = slice(start, min(start + _CHUNK, n))
        Q = samples.Q[rows]
        T = {s: run(s, "fk", lambda ad=ad: ad.fk(Q, frames)) for s, ad in adapters.items()}
        for a, b in pairs:
            if T[a] is None or T[b] is None:
                continue
            for q, err in (("fk_position", compare.position_error(T[a], T[b])),
                           ("fk_rotation", compare.rotation_error(T[a], T[b]))):
                for k, frame in enumerate(frames):
                    acc[a, b, q].add(rows, err[:, k], frame)
        for q, reference in _REFERENCE_OF.items():
            for frame in frames:
                J = {s: run(s, q, lambda ad=ad: ad.jacobian(Q, frame, reference))
                     for s, ad in adapters.items() if reference in ad.references}
                for a, b in pairs:
                    if (a, b, q) in acc and J.get(a) is not None and J.get(b) is not None:
                        acc[a, b, q].add(rows, compare.jacobian_error(J[a], J[b]), frame)

    summary = {}
    for (a, b, q), ac in acc.items():
        if a not in broken and b not in broken:
            m = compare.summarize(ac.error)
            t = tol.of(a, b, q)
            summary[a, b, q] = (m, t, bool(m.max_error <= t), ac.frame[m.worst_config])
    for q in compare.QUANTITIES:
        mine = {(a, b): s for (a, b, qq), s in summary.items() if qq == q}
        blame = compare.attribute_outliers({frozenset(p): s[2] for p, s in mine.items()})
        for (a, b), (m, t, ok, frame) in mine.items():
            records.append(Record(robot, a, b, q, m.configs, m.max_error, m.median_error,
                                  m.p99_error, t, ok, blame[frozenset((a, b))], mimic_mode,
                                  str(frame), samples.regimes[m.worst_config]))


def run_validation(robots="all", configs: int = 1000, seed: int = 0,
                   peers=("pinocchio", "pytorch-kinematics"),
                   fk_tol: float = compare.FK_TOL, jac_tol: float = compare.JAC_TOL,
                   mimic: str = "both", progress: bool = False,
                   command: str | None = None) -> Result:
    """Compare finite-screw with ``peers`` on ``robots``; never raises on a peer.

    ``fk_tol`` / ``jac_tol`` are the float64-pair tolerances; pairs with
    pytorch-kinematics keep ``compare.PK_TOL`` (see ``validation.compare``).
    ``mimic`` is ``'independent'``, ``'followed'`` or ``'both'``.
    """
    if mimic not in MIMIC_MODES + ("both",):
        raise ValueError(f"mimic must be 'independent', 'followed' or 'both', got {mimic!r}")
    if configs < 1:
        raise ValueError(f"configs must be >= 1, got {configs}")
    peers = tuple(peers)
    for p in peers:
        if p not in SYSTEMS or p == "finite-screw":
            raise ValueError(f"unknown peer {p!r}; choose from {SYSTEMS[1:]}")
    systems = ("finite-screw",) + tuple(p for p in SYSTEMS[1:] if p in peers)
    tol = compare.Tolerances(fk=fk_tol, jacobian=jac_tol)
    todo = resolve_robots(robots)

    t0 = time.perf_counter()
    out = ([], [], [], [])
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), unit="robot", disable=not sys.stderr.isatty())
        except ImportError:
            bar = None
    for robot, path in todo:
        if bar is not None:
            bar.set_postfix_str(robot)
        modes = ["independent"] if mimic == "both" else [mimic]
        if mimic == "both" and urdf_mimic_joints(path):
            modes.append("followed")
        for mode in modes:
            _compare_robot(robot, path, systems, mode, configs, seed, tol, out)
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    records, failures, skipped, notes = out
    env = environment(seed=seed, configs=configs, mimic=mimic, command=command,
                      runtime_s=round(time.perf_counter() - t0, 2))
    env["peers"] = list(peers)
    env["tolerances"] = {"float64 pairs, FK": fk_tol, "float64 pairs, Jacobian": jac_tol,
                         "pairs with pytorch-kinematics": tol.float32_peer}
    return Result(env, tuple(records), tuple(failures), tuple(skipped), tuple(notes))


def assert_agrees(urdf_or_name, peers=("pinocchio",), configs: int = 64, seed: int = 0,
                  fk_tol: float = compare.FK_TOL, jac_tol: float = compare.JAC_TOL,
                  mimic: str = "both") -> Result:
    """Raise ``AssertionError`` unless finite-screw agrees with every peer.

    Fails on any disagreement of a pair with finite-screw, on any failure of
    finite-screw to load or compute, and when a peer could not be compared at
    all.  The message names the worst disagreement.  Returns the Result.
    """
    robots = [urdf_or_name] if not isinstance(urdf_or_name, (list, tuple)) else urdf_or_name
    result = run_validation(robots, configs=configs, seed=seed, peers=peers,
                            fk_tol=fk_tol, jac_tol=jac_tol, mimic=mimic)
    problems = []
    bad = [r for r in result.records if "finite-screw" in (r.a, r.b) and not r.agrees]
    if bad:
        w = max(bad, key=lambda r: r.max_error / r.tolerance)
        problems.append(
            f"{len(bad)} disagreement(s); worst: {w.robot} {w.a} vs {w.b} {w.quantity} "
            f"({w.mimic}) max error {w.max_error:.3e} > tolerance {w.tolerance:.1e} "
            f"at frame {w.worst_frame!r} ({w.worst_regime} configuration)")
    for f in result.load_failures:
        if f.system == "finite-screw":
            problems.append(f"finite-screw failed on {f.robot} ({f.mimic}, {f.stage}): {f.error}")
    for peer in peers:
        if not any(peer in (r.a, r.b) for r in result.records):
            why = [f.error for f in result.load_failures if f.system == peer]
            why += [s.reason for s in result.skipped if s.system == peer]
            problems.append(f"nothing compared with {peer}: {'; '.join(why) or 'no records'}")
    if problems:
        raise AssertionError("finite-screw does not agree: " + " | ".join(problems))
    return result
