"""Run the cross-validation: every robot x pair of systems x quantity.

:func:`run_validation` loads each robot into each system (a failure or a
skip is recorded, never fatal), draws the same configurations for all of
them, compares every pair of systems on every quantity, names outliers by
majority, and returns a :class:`Result` that ``validation.report`` turns into
files. :func:`assert_agrees` is the one-line conformance check for other
projects' CI. Robots run serially in this process, in ``jobs`` worker
processes, or on a Dask cluster (``validation.sweep``): the records are the
same either way, since each robot's samples depend only on the seed and its
name.

Mimic joints: a run is either

- ``independent`` (``mimic=False`` everywhere): every follower is its own
  DoF; every system can do this, so every pair is comparable; or
- ``followed`` (``mimic=True``): systems whose ``follows_mimic`` is true
  drive followers from their leaders; the others are skipped on a robot with
  mimic joints, with the reason.

``mimic="both"`` (the default) runs ``independent`` on every robot and adds
``followed`` on the robots that have mimic joints.

The quantity table (adding second-order quantities)
---------------------------------------------------
What is compared is data, not code: :data:`OUTPUTS` lists what a system is
asked to compute (``fk`` for all frames at once; ``jacobian_<reference>`` per
frame), each with the call, the expected shape and the fault check;
:data:`QUANTITIES` lists what is compared, each with the output it reads, its
metric ``(A, B) -> errors`` and its tolerance kind (``"fk"`` or
``"jacobian"``, see ``compare.TOLERANCE_CLASSES``). To add, say, ``J-dot``:

1. give the adapters a method (``jacobian_dot(Q, V, frame, reference)``) and
   document it in ``adapters.base``;
2. append an :class:`Output` whose ``supported`` checks
   ``hasattr(adapter, "jacobian_dot")`` (so a system without it is left out
   of that quantity only) and whose ``compute`` calls it (draw the ``V`` it
   needs from the seed in ``compute``, as ``sampling`` does for ``Q``);
3. append a :class:`Quantity` reading that output, with
   ``compare.jacobian_error`` as its metric and a tolerance kind (add a
   column to ``TOLERANCE_CLASSES`` if the precision differs).

Records, attribution, reports and sweeps pick the new rows up unchanged.
"""

from __future__ import annotations

import contextlib
import os
import platform
import sys
import tempfile
import time
import warnings
import zlib
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import numpy as np

from finite_screw.model import REFERENCES

from . import compare
from .adapters import (UnknownPeerError, Unsupported, adapter_class, file_format, q_width,
                       resolve, urdf_mimic_joints, v_width)
from .sampling import sample

__all__ = [
    "MIMIC_MODES",
    "OUTPUTS",
    "QUANTITIES",
    "Output",
    "Quantity",
    "Record",
    "Failure",
    "Skip",
    "Task",
    "RobotOutcome",
    "Result",
    "resolve_robots",
    "resolve_systems",
    "compare_robot",
    "run_validation",
    "assert_agrees",
    "environment",
]

MIMIC_MODES = ("independent", "followed")
_CHUNK = 256  # configurations per batch: bounds memory on big trees


# --------------------------------------------------------------------------
# The quantity table


@dataclass(frozen=True)
class Output:
    """Something a system computes: called per chunk of configurations.

    ``per_frame``: ``compute(adapter, Q, frame)`` once per frame (Jacobians);
    else ``compute(adapter, Q, frames)`` once for all frames (FK).
    ``shape(adapter, n, frames_or_frame)`` is what it must return; ``check``
    is ``compare.check_poses`` or ``compare.check_array``.
    """

    name: str
    per_frame: bool
    supported: Callable
    compute: Callable
    shape: Callable
    check: Callable


@dataclass(frozen=True)
class Quantity:
    """A compared number: ``metric(A, B)`` -> per-configuration errors.

    For an all-frames output the metric returns ``(N, F)`` (the harness
    keeps the worst frame); for a per-frame output ``(N,)``.
    """

    name: str
    output: str
    metric: Callable
    kind: str  # tolerance kind, a key of compare.TOLERANCE_CLASSES[...]


def _jacobian_output(reference: str) -> Output:
    return Output(
        name=f"jacobian_{reference}", per_frame=True,
        supported=lambda ad, r=reference: r in tuple(getattr(ad, "references", ())),
        compute=lambda ad, Q, frame, r=reference: ad.jacobian(Q, frame, r),
        shape=lambda ad, n, frame: (n, 6, _nv(ad)),
        check=lambda x, shape, frame, what: compare.check_array(x, shape, f"{what} at {frame!r}"))


OUTPUTS: tuple[Output, ...] = (
    Output(name="fk", per_frame=False, supported=lambda ad: True,
           compute=lambda ad, Q, frames: ad.fk(Q, frames),
           shape=lambda ad, n, frames: (n, len(frames), 4, 4),
           check=lambda x, shape, frames, what: compare.check_poses(x, shape, frames, what)),
) + tuple(_jacobian_output(r) for r in REFERENCES)

QUANTITIES: tuple[Quantity, ...] = (
    Quantity("fk_position", "fk", compare.position_error, "fk"),
    Quantity("fk_rotation", "fk", compare.rotation_error, "fk"),
) + tuple(Quantity(f"jacobian_{r}", f"jacobian_{r}", compare.jacobian_error, "jacobian")
          for r in REFERENCES)


# --------------------------------------------------------------------------
# What a run produces


@dataclass(frozen=True)
class Record:
    """One robot x pair x quantity x mimic mode.

    The JSON report's schema; ``worst_frame`` and ``worst_regime`` locate
    the worst configuration, so a disagreement can be reproduced.
    ``outlier``: the system of the pair that the majority outvoted.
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
    """A system that failed on a robot, and at which stage.

    ``load``: its constructor raised. ``compute``: it raised while computing.
    ``fault``: it returned a wrong shape, a non-finite value or a non-rigid
    pose (attributed to it without a vote). ``crash``: the process running
    the robot died (every system of that robot is listed as ``*``).
    """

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
class Task:
    """One robot's share of a run: everything a worker needs, picklable."""

    robot: str
    path: str
    systems: tuple[str, ...]   # specs: finite-screw first
    mimic: str                 # 'independent', 'followed' or 'both'
    configs: int
    seed: int
    fk_tol: float
    jac_tol: float


@dataclass(frozen=True)
class RobotOutcome:
    robot: str
    records: tuple[Record, ...] = ()
    failures: tuple[Failure, ...] = ()
    skipped: tuple[Skip, ...] = ()
    notes: tuple[str, ...] = ()
    runtime_s: float = 0.0


@dataclass(frozen=True)
class Result:
    environment: dict
    records: tuple[Record, ...]
    load_failures: tuple[Failure, ...]
    skipped: tuple[Skip, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def systems(self) -> list[str]:
        """Every system of the run, in the order given."""
        return list(self.environment.get("systems") or
                    dict.fromkeys([r.a for r in self.records] + [r.b for r in self.records]))

    def pair(self, a: str = "finite-screw", b: str = "pinocchio") -> list[Record]:
        return [r for r in self.records if {r.a, r.b} == {a, b}]

    def disagreements(self, a: str = "finite-screw", b: str = "pinocchio") -> list[Record]:
        return [r for r in self.pair(a, b) if not r.agrees]

    def compute_failures(self, systems=("finite-screw", "pinocchio")) -> list[Failure]:
        """Systems that loaded a robot and then raised or faulted while computing."""
        return [f for f in self.load_failures if f.stage != "load" and
                (f.system in systems or f.system == "*")]

    def outliers(self) -> dict[str, list[Record]]:
        """System -> the records that name it the outlier."""
        out: dict[str, list[Record]] = {}
        for r in self.records:
            for s in (r.outlier or "").split(","):
                if s:
                    out.setdefault(s, []).append(r)
        return out

    def faults(self) -> list[Failure]:
        return [f for f in self.load_failures if f.stage == "fault"]

    @property
    def finite_screw_agrees(self) -> bool:
        """finite-screw agrees with every float64 peer on every robot both load, and computed."""
        bad = [r for r in self.records if "finite-screw" in (r.a, r.b) and not r.agrees]
        return not bad and not self.compute_failures(("finite-screw",))

    @property
    def ok(self) -> bool:
        """The exit status 0 of ``finite-screw validate``: finite-screw agrees with
        every peer, no system is named an outlier and none returned a fault."""
        return self.finite_screw_agrees and not self.outliers() and not self.faults()

    def verdicts(self) -> dict[str, str]:
        """One line per system: agrees, outlier (where), faults, or not compared (why)."""
        out = {}
        named = self.outliers()
        for s in self.systems:
            recs = [r for r in self.records if s in (r.a, r.b)]
            robots = sorted({r.robot for r in recs})
            faults = [f for f in self.load_failures if f.system == s and f.stage in ("fault", "compute")]
            loads = [f for f in self.load_failures if f.system == s and f.stage == "load"]
            skips = [k for k in self.skipped if k.system == s]
            parts = []
            if s in named:
                where = sorted({(r.robot, r.quantity) for r in named[s]})
                parts.append(f"**outlier** on {len({w[0] for w in where})} robot(s): " + ", ".join(
                    f"{rb} {q}" for rb, q in where[:6]) + (" ..." if len(where) > 6 else ""))
            if faults:
                parts.append(f"**faults** on {len(faults)}: " + "; ".join(
                    f"{f.robot} ({f.stage}) {' '.join(f.error.split())[:100]}" for f in faults[:3]))
            if not parts:
                if recs:
                    bad = [r for r in recs if not r.agrees and not r.outlier]  # unexplained
                    parts.append(f"agrees with the majority on all {len(robots)} robot(s) compared"
                                 if not bad else f"{len(bad)} record(s) over tolerance, not attributed "
                                 "(no majority)")
                else:
                    parts.append("not compared")
            if loads:
                parts.append(f"{len(loads)} load failure(s)")
            if skips:
                parts.append(f"{len(skips)} skip(s)")
            out[s] = "; ".join(parts)
        return out

    def to_dict(self) -> dict:
        return {
            "environment": self.environment,
            "verdicts": self.verdicts(),
            "records": [asdict(r) for r in self.records],
            "load_failures": [asdict(f) for f in self.load_failures],
            "skipped": [asdict(s) for s in self.skipped],
            "notes": list(self.notes),
        }


# --------------------------------------------------------------------------
# Robots and systems


def resolve_robots(robots) -> list[tuple[str, str]]:
    """Names and model files -> ``[(label, path)]``.

    ``robots`` is ``"all"``, a comma-separated string or a list; each item is
    a registry name (``finite_screw.robots``) or a path to a URDF, MJCF or SDF
    file. An unknown name raises ``finite_screw.RobotNotFoundError`` (a
    ``KeyError``); a missing file ``FileNotFoundError``.
    """
    from finite_screw import registry

    if isinstance(robots, str):
        robots = registry.names() if robots == "all" else [r for r in robots.split(",") if r.strip()]
    out = []
    for item in robots:
        item = str(item).strip()
        if Path(item).suffix.lower() in (".urdf", ".xml", ".mjcf", ".sdf") or os.sep in item:
            if not Path(item).is_file():
                raise FileNotFoundError(f"no model file at {item!r}")
            out.append((Path(item).stem, str(item)))
        else:
            out.append((item, str(registry.model_path(item))))
    return out


def resolve_systems(peers) -> tuple[str, ...]:
    """``finite-screw`` plus the peers (names, entry points or ``module:Class``), checked.

    Raises :class:`~.adapters.UnknownPeerError` (a ValueError listing the known
    peers) for an unknown name or a ``module:Class`` that does not import.
    """
    from .adapters import expand_all  # ``all``: every installed built-in peer

    peers = expand_all(peers)
    specs = ["finite-screw"] + [resolve(p) for p in peers if str(p).strip() != "finite-screw"]
    return tuple(dict.fromkeys(specs))


def _label(spec: str) -> str:
    try:
        return str(getattr(adapter_class(spec), "name", spec))
    except ImportError:
        return spec  # a built-in whose library is missing: its load failure says so


def _tolerance_class(spec: str) -> str:
    try:
        return str(getattr(adapter_class(spec), "tolerance_class", "float64"))
    except ImportError:
        return "float64"


# --------------------------------------------------------------------------
# Environment


def _version(module: str, dist: str | None = None) -> str:
    try:
        from importlib.metadata import version

        return version(dist or module)
    except Exception:
        return "not installed"


def environment(*, seed, configs, mimic, command=None, runtime_s=None) -> dict:
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": _version("pinocchio", "pin"),
        "pytorch-kinematics": _version("pytorch_kinematics", "pytorch-kinematics"),
        "torch": _version("torch"),
        "mujoco": _version("mujoco"),
        "drake": _version("drake"),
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
# One robot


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


def _load(task, mode, out):
    """``{label: adapter}`` of the systems that load; skips and failures into ``out``."""
    records, failures, skipped, notes = out
    mimic = mode == "followed"
    fmt = None
    try:
        fmt = file_format(task.path)
    except ValueError:
        pass
    followers = urdf_mimic_joints(task.path) if fmt == "urdf" else {}
    adapters, joint_names = {}, None
    for spec in task.systems:
        label = spec
        caught, printed = [], []
        try:
            cls = adapter_class(spec)
            label = str(getattr(cls, "name", spec))
            if fmt is not None and fmt not in tuple(getattr(cls, "formats", ("urdf",))):
                skipped.append(Skip(task.robot, label, mode, f"reads {', '.join(cls.formats)}, "
                                    f"not {fmt}"))
                continue
            klass = getattr(cls, "tolerance_class", "float64")
            if klass not in compare.TOLERANCE_CLASSES:
                failures.append(Failure(task.robot, label, f"unknown tolerance_class {klass!r} "
                                        f"(one of {', '.join(compare.TOLERANCE_CLASSES)})", mode))
                continue
            if mimic and followers and not getattr(cls, "follows_mimic", True):
                skipped.append(Skip(task.robot, label, mode, f"cannot follow mimic joints "
                                    f"({len(followers)} in this URDF)"))
                continue
            # A parser's warnings (how it read an odd file), Python's or printed by
            # C/C++ code (MuJoCo, urdfdom), go into the report's notes instead of
            # scrolling past on the terminal.
            with warnings.catch_warnings(record=True) as caught, _native_output(printed):
                warnings.simplefilter("always")
                adapter = cls(task.path, mimic=mimic, joint_names=joint_names)
        except Unsupported as exc:
            skipped.append(Skip(task.robot, label, mode, str(exc)))
            continue
        except Exception as exc:  # any failure of a system is data, not a crash
            failures.append(Failure(task.robot, label, f"{type(exc).__name__}: {exc}", mode))
            continue
        finally:
            said = list(dict.fromkeys([str(w.message) for w in caught] + printed))
            for w in said[:_NOTES_PER_LOAD]:
                notes.append(f"{task.robot} ({mode}): {label} warned: {w}")
            if len(said) > _NOTES_PER_LOAD:
                notes.append(f"{task.robot} ({mode}): {label} warned {len(said) - _NOTES_PER_LOAD} "
                             "more time(s)")
        if joint_names is not None and list(adapter.joint_names) != list(joint_names):
            failures.append(Failure(task.robot, label, "its joint_names are not the canonical "
                                    "order it was given", mode))
            continue
        adapters[label] = adapter
        joint_names = joint_names or list(adapter.joint_names)  # the first one wins
    return adapters


_NOTES_PER_LOAD = 6  # warnings kept per robot x system x mode; the rest are counted


@contextlib.contextmanager
def _native_output(sink: list):
    """Collect the lines C/C++ code writes to file descriptors 1 and 2 meanwhile."""
    try:
        fds = (sys.stdout.fileno(), sys.stderr.fileno())
    except (AttributeError, OSError, ValueError):  # no real descriptors (some embedders)
        yield
        return
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = [os.dup(fd) for fd in fds]
    with tempfile.TemporaryFile() as tmp:
        for fd in fds:
            os.dup2(tmp.fileno(), fd)
        try:
            yield
        finally:
            for stream in (sys.stdout, sys.stderr):
                stream.flush()
            for fd, keep in zip(fds, saved):
                os.dup2(keep, fd)
                os.close(keep)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", errors="replace")
            sink.extend(" ".join(line.split()) for line in text.splitlines() if line.strip())


def _nv(adapter) -> int:
    """Width of v in the canonical layout, from the adapter's joint kinds."""
    return sum(v_width(t) for t in adapter.joint_types)


def _compare_mode(task, mode, out):
    records, failures, skipped, notes = out
    adapters = _load(task, mode, out)
    if len(adapters) < 2:
        return
    n = task.configs
    ref = next(iter(adapters.values()))  # finite-screw when it loaded
    # Compare the frames every system reports (normally all: each names its
    # frames after the file's links); note any left out.
    known = [set(a.frame_names) for a in adapters.values()]
    frames = [f for f in ref.frame_names if all(f in k for k in known)]
    for label, a in adapters.items():
        lost = sorted(set(a.frame_names) - set(frames))
        if lost:
            notes.append(f"{task.robot} ({mode}): {label} frames not compared: "
                         f"{', '.join(lost[:8])}{' ...' if len(lost) > 8 else ''}")
    lower = getattr(ref, "lower", None)
    upper = getattr(ref, "upper", None)
    width = sum(q_width(t) for t in ref.joint_types)
    lower = np.full(width, -np.inf) if lower is None else lower
    upper = np.full(width, np.inf) if upper is None else upper
    samples = sample(ref.joint_types, lower, upper, n, _robot_seed(task.seed, task.robot))

    tol = compare.Tolerances(fk=task.fk_tol, jacobian=task.jac_tol,
                             classes=tuple((k, getattr(a, "tolerance_class", "float64"))
                                           for k, a in adapters.items()))
    names = list(adapters)
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1:]]
    supports = {(s, o.name): bool(o.supported(ad)) for s, ad in adapters.items() for o in OUTPUTS}
    acc = {(a, b, q.name): _Accumulator(n) for a, b in pairs for q in QUANTITIES
           if supports[a, q.output] and supports[b, q.output]}
    broken = set()

    def call(system, output, Q, where):
        """One system's output, checked; a raise or a fault removes it from this robot."""
        if system in broken:
            return None
        ad = adapters[system]
        try:
            x = output.compute(ad, Q, where)
        except Exception as exc:
            broken.add(system)
            failures.append(Failure(task.robot, system, f"{type(exc).__name__}: {exc} "
                                    f"(while computing {output.name})", mode, "compute"))
            return None
        fault = output.check(x, output.shape(ad, Q.shape[0], where), where, output.name)
        if fault:
            broken.add(system)
            failures.append(Failure(task.robot, system, fault, mode, "fault"))
            return None
        return np.asarray(x, dtype=np.float64)

    for start in range(0, n, _CHUNK):
        rows = slice(start, min(start + _CHUNK, n))
        Q = samples.Q[rows]
        for output in OUTPUTS:
            quantities = [q for q in QUANTITIES if q.output == output.name]
            groups = [(f, f) for f in frames] if output.per_frame else [(frames, None)]
            for where, frame in groups:
                vals = {s: call(s, output, Q, where) for s in adapters if supports[s, output.name]}
                for a, b in pairs:
                    if vals.get(a) is None or vals.get(b) is None:
                        continue
                    for q in quantities:
                        if (a, b, q.name) not in acc:
                            continue
                        err = q.metric(vals[a], vals[b])
                        if frame is None:  # (N, F): one column per frame
                            for k, f in enumerate(frames):
                                acc[a, b, q.name].add(rows, err[:, k], f)
                        else:
                            acc[a, b, q.name].add(rows, err, frame)

    summary = {}
    for (a, b, q), ac in acc.items():
        if a in broken or b in broken:
            continue
        kind = next(x.kind for x in QUANTITIES if x.name == q)
        m = compare.summarize(ac.error)
        t = tol.of_kind(a, b, kind)
        summary[a, b, q] = (m, t, bool(m.max_error <= t), ac.frame[m.worst_config])
    for q in QUANTITIES:
        mine = {(a, b): s for (a, b, qq), s in summary.items() if qq == q.name}
        blame = compare.attribute_outliers({frozenset(p): s[2] for p, s in mine.items()})
        for (a, b), (m, t, ok, frame) in mine.items():
            records.append(Record(task.robot, a, b, q.name, m.configs, m.max_error, m.median_error,
                                  m.p99_error, t, ok, blame[frozenset((a, b))], mode,
                                  str(frame), samples.regimes[m.worst_config]))


def compare_robot(task: Task) -> RobotOutcome:
    """Every mode of one robot; never raises on a system (picklable in and out)."""
    t0 = time.perf_counter()
    out = ([], [], [], [])
    modes = ["independent"] if task.mimic == "both" else [task.mimic]
    if task.mimic == "both" and urdf_mimic_joints(task.path):
        modes.append("followed")
    for mode in modes:
        _compare_mode(task, mode, out)
    records, failures, skipped, notes = out
    return RobotOutcome(task.robot, tuple(records), tuple(failures), tuple(skipped), tuple(notes),
                        round(time.perf_counter() - t0, 3))


def crashed(task: Task, why: str) -> RobotOutcome:
    """The outcome of a robot whose process died: one failure for all its systems."""
    return RobotOutcome(task.robot, failures=(Failure(task.robot, "*", why, task.mimic, "crash"),))


# --------------------------------------------------------------------------
# The run


def run_validation(robots="all", configs: int = 1000, seed: int = 0,
                   peers=("pinocchio", "pytorch-kinematics"),
                   fk_tol: float = compare.FK_TOL, jac_tol: float = compare.JAC_TOL,
                   mimic: str = "both", progress: bool = False,
                   command: str | None = None, jobs: int = 0,
                   scheduler: str | None = None, robot_timeout: float | None = None) -> Result:
    """Compare finite-screw with ``peers`` on ``robots``; never raises on a peer.

    ``peers``: names, entry-point names or ``module:Class`` specs (see
    ``validation.adapters``); an unknown one raises ``UnknownPeerError``.
    ``fk_tol`` / ``jac_tol`` are the float64-class tolerances (see
    ``validation.compare``). ``mimic`` is ``'independent'``, ``'followed'`` or
    ``'both'``. ``jobs=0`` runs in this process; ``jobs >= 1`` in that many
    worker processes (a crash of one robot is a recorded failure, and so is a
    robot running past ``robot_timeout`` seconds); ``scheduler`` an address of
    a Dask cluster. All give the same records.
    """
    from . import sweep

    if mimic not in MIMIC_MODES + ("both",):
        raise ValueError(f"mimic must be 'independent', 'followed' or 'both', got {mimic!r}")
    if configs < 1:
        raise ValueError(f"configs must be >= 1, got {configs}")
    systems = resolve_systems(peers)
    labels = [_label(s) for s in systems]
    if len(set(labels)) != len(labels):
        raise UnknownPeerError(f"two peers report the same name: {labels}")
    todo = resolve_robots(robots)
    tasks = [Task(robot, str(path), systems, mimic, configs, seed, fk_tol, jac_tol)
             for robot, path in todo]

    t0 = time.perf_counter()
    outcomes = sweep.run_tasks(tasks, compare_robot, crashed, jobs=jobs, scheduler=scheduler,
                               progress=progress, timeout=robot_timeout)
    records = tuple(r for o in outcomes for r in o.records)
    failures = tuple(f for o in outcomes for f in o.failures)
    skipped = tuple(s for o in outcomes for s in o.skipped)
    notes = tuple(n for o in outcomes for n in o.notes)
    env = environment(seed=seed, configs=configs, mimic=mimic, command=command,
                      runtime_s=round(time.perf_counter() - t0, 2))
    env["peers"] = list(systems[1:])
    env["systems"] = labels
    env["tolerance_classes"] = {label: _tolerance_class(s) for label, s in zip(labels, systems)}
    env["execution"] = (f"dask {scheduler}" if scheduler else
                        f"{jobs} worker process(es)" if jobs else "in process")
    tol = compare.Tolerances(fk=fk_tol, jacobian=jac_tol)
    env["tolerances"] = {"float64 pairs, FK": fk_tol, "float64 pairs, Jacobian": jac_tol,
                         "pairs with pytorch-kinematics": tol.float32_peer,
                         "classes": tol.table()}
    return Result(env, records, failures, skipped, notes)


def assert_agrees(urdf_or_name, peers=("pinocchio",), configs: int = 64, seed: int = 0,
                  fk_tol: float = compare.FK_TOL, jac_tol: float = compare.JAC_TOL,
                  mimic: str = "both") -> Result:
    """Raise ``AssertionError`` unless finite-screw agrees with every peer.

    Fails on any disagreement of a pair with finite-screw, on any outlier or
    fault, on any failure of finite-screw to load or compute, and when a peer
    could not be compared at all. The message names the worst disagreement.
    Returns the Result.
    """
    robots = [urdf_or_name] if not isinstance(urdf_or_name, (list, tuple)) else urdf_or_name
    result = run_validation(robots, configs=configs, seed=seed, peers=peers,
                            fk_tol=fk_tol, jac_tol=jac_tol, mimic=mimic)
    problems = []
    bad = [r for r in result.records if ("finite-screw" in (r.a, r.b) or r.outlier) and not r.agrees]
    if bad:
        w = max(bad, key=lambda r: r.max_error / r.tolerance)
        problems.append(
            f"{len(bad)} disagreement(s); worst: {w.robot} {w.a} vs {w.b} {w.quantity} "
            f"({w.mimic}) max error {w.max_error:.3e} > tolerance {w.tolerance:.1e} "
            f"at frame {w.worst_frame!r} ({w.worst_regime} configuration)"
            + (f"; outlier: {w.outlier}" if w.outlier else ""))
    for f in result.load_failures:
        if f.system in ("finite-screw", "*") or f.stage == "fault":
            problems.append(f"{f.system} failed on {f.robot} ({f.mimic}, {f.stage}): {f.error}")
    for label in result.systems[1:]:
        if not any(label in (r.a, r.b) for r in result.records):
            why = [f.error for f in result.load_failures if f.system == label]
            why += [s.reason for s in result.skipped if s.system == label]
            problems.append(f"nothing compared with {label}: {'; '.join(why) or 'no records'}")
    if problems:
        raise AssertionError("finite-screw does not agree: " + " | ".join(problems))
    return result
