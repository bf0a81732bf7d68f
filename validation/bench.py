"""Time finite-screw's FK and Jacobians against Pinocchio and pytorch-kinematics.

    finite-screw bench [--robots panda,ur5,talos_full_v2,tiago_dual]
                       [--batch 1,10,100,1000,10000,100000]
                       [--quantities fk,jacobian] [--out results]
    python -m finite_screw.validation.bench ...           (the same options)

Writes ``benchmark.md``, ``benchmark.json`` and ``benchmark.png`` into
``--out``, each atomically (a temporary file, then ``os.replace``).

What is timed, per robot, quantity and batch size ``B`` (float64, CPU, the
same seeded configurations for every system, after at least 50 ms of warm-up calls):

``fk``: every link frame's pose.

- ``finite-screw (numba)``: ``Robot.forward_kinematics(Q, backend="numba")``,
  the ``(B, F, 4, 4)`` array; at ``B = 1`` one ``(nq,)`` vector per call (the
  lean path), in a Python loop over ``LOOP_MIN`` configurations.
- ``finite-screw (numpy)``: the same with ``backend="numpy"``.
- ``finite-screw (torch)``: ``TorchRobot(robot, float64, 'cpu').forward_kinematics``
  on a tensor, when ``finite_screw.torch_backend`` imports.
- ``pinocchio (fFK loop)``: a Python loop of ``framesForwardKinematics``
  extracting nothing; ``pinocchio (fFK + 1 pose)``: the same plus reading the
  end effector's ``data.oMf[fid].homogeneous``; ``pinocchio (fFK + all poses)``:
  plus copying every link frame's pose into a ``(B, F, 4, 4)`` array.
- ``pytorch-kinematics``: ``chain.forward_kinematics(th)`` on a float64 CPU
  tensor, all frames (its dict of transforms, not stacked: in its favour).
- ``finite-screw (numba, out=)``: the same with ``out=`` one ``(B, F, 4, 4)``
  array allocated once and reused (not at ``B = 1``).
- ``finite-screw (numba, plain stores)``: the same kernel called with
  ordinary stores at every size, not at ``B = 1``. The default picks
  streaming stores for results from ``_kernels.STREAM_MIN_BYTES`` (8 MiB) up
  to ``FRESH_PAGES_BYTES`` (32 MiB), and for an ``out=`` array of 8 MiB or more.
- ``write floor (np.empty + fill)``: no kinematics, only allocating the
  ``(B, F, 4, 4)`` float64 result and writing it (numpy's memset): the
  memory traffic every FK that returns this array pays, a floor for ours.

``jacobian``: the end effector's (``finite_screw.robots.info(name).end_effector``,
else the last link) Jacobian in ``local_world_aligned``, the one reference all
three have: ours (numba / numpy / torch), ``pinocchio (cFJ loop)``
(``computeFrameJacobian`` per configuration) and ``pytorch-kinematics``
(``SerialChain(chain, end_frame).jacobian``).

Each point is the median over repeats (``time.perf_counter``) of a timed
block of one or more calls, with the block at least ~2 ms and the repeats
chosen so that a point takes ~0.25 s (at least 3 repeats). The Python loops
(Pinocchio, and ours at B = 1) run over ``LOOP_MIN`` to ``LOOP_CAP``
configurations, and
pytorch-kinematics, the torch backend and the numpy path over at most
``BATCH_CAP``; beyond that the time per configuration of the capped run is
reported (flag ``scaled``), since a loop's time per configuration does not
depend on its length and theirs flattens well before. The compiled kernels
always run the full batch.

The summary checks issue #5's targets (``TARGETS``) with PASS/FAIL. Each
target is timed once more after the tables, ours and the peer in
alternating repeats, so that both see the same machine state (the speed-up
is the median of the per-repeat ratios); each timed block follows an untimed
call of the same system, so that neither pays for the caches the other just
evicted.

All robots load with ``mimic=False`` (followers are independent joints), so
that the three systems evaluate the same joints and configurations (the
pytorch-kinematics parser cannot follow mimic joints); talos_full_v2 then has
44 joints, tiago_dual 101. The machine (CPU model, cores, thread settings,
load average before and after), every version, the date and the seed are
recorded. Timings on a shared machine are noisy: compare ratios within one
run, not across runs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ._io import write_atomic, write_text_atomic

__all__ = ["DEFAULT_ROBOTS", "DEFAULT_BATCHES", "QUANTITIES", "TARGETS", "run", "main"]

DEFAULT_ROBOTS = ("panda", "ur5", "talos_full_v2", "tiago_dual")
DEFAULT_BATCHES = (1, 10, 100, 1000, 10000, 100000)
QUANTITIES = ("fk", "jacobian")
SEED = 0
#: Python loops time at most this many configurations (then scale per configuration).
LOOP_CAP = 2000
#: ... and at least this many (a loop's time per configuration does not depend on B).
LOOP_MIN = 256
#: pytorch-kinematics, the torch backend and the numpy path: at most this many.
BATCH_CAP = 10000
#: Each point aims at about this much wall time.
POINT_S = 0.25
REFERENCE = "local_world_aligned"
OURS = "finite-screw (numba)"
#: Not a kinematics system: ``np.empty((B, F, 4, 4)).fill(1.0)`` (memset),
#: what writing the FK result alone costs on this machine.
FLOOR = "write floor (np.empty + fill)"
#: Ours with ``out=``: one result array reused across calls (no allocation).
OURS_OUT = "finite-screw (numba, out=)"
#: Ours with ordinary stores at every batch size (no streaming stores).
OURS_PLAIN = "finite-screw (numba, plain stores)"

#: Issue #5's targets: (label, robot, quantity, batch, peer, minimum speed-up of ours).
TARGETS = (
    ("FK, all frames, batch 1e4: vs Pinocchio fFK loop", "panda", "fk", 10000, "pinocchio (fFK loop)", 3.0),
    ("FK, all frames, batch 1e4: vs pytorch-kinematics (CPU, float64)", "panda", "fk", 10000,
     "pytorch-kinematics", 50.0),
    ("Jacobian, one frame, batch 1e4: vs Pinocchio cFJ loop", "panda", "jacobian", 10000,
     "pinocchio (cFJ loop)", 3.0),
    ("FK latency, batch 1: vs Pinocchio fFK + one pose read", "panda", "fk", 1, "pinocchio (fFK + 1 pose)", 1.0),
)


# --------------------------------------------------------------------------
# Timing


#: Each point is warmed up for at least this long before it is timed.
WARM_S = 0.05


def _warm(fn, seconds: float = WARM_S) -> float:
    """Call ``fn`` for at least ``seconds`` (compilation, caches, the
    allocator, and the cores' clocks after the Python-only set-up before
    the first point); returns the time of the last call."""
    deadline = time.perf_counter() + seconds
    while True:
        t0 = time.perf_counter()
        fn()
        t1 = time.perf_counter()
        if t1 >= deadline:
            return max(t1 - t0, 1e-9)


def _time(fn, n_configs: int) -> dict:
    """Median seconds per call of ``fn()``, and per configuration."""
    once = _warm(fn)
    inner = max(1, int(2e-3 / once))  # a timed block of at least ~2 ms
    reps = int(min(25, max(3, POINT_S / (once * inner))))
    samples = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner)
    call = statistics.median(samples)
    return {"call_s": call, "per_config_s": call / n_configs, "repeats": reps, "calls_per_repeat": inner,
            "min_call_s": min(samples)}


def _time_pair(a, n_a: int, b, n_b: int, seconds: float | None = None) -> dict:
    """``a`` and ``b`` timed in alternation (so that both see the same machine
    state): medians of their time per configuration, and the median over
    repeats of ``b``'s time over ``a``'s (the speed-up of ``a``).

    Each timed block follows one untimed call of the same function: the
    other system's block has just evicted its caches (pytorch-kinematics
    allocates new tensors for every frame of every call), which no user of
    one library pays, and a block of calls to one system is what the tables
    time too."""
    calls = [max(1, int(2e-3 / _warm(fn))) for fn in (a, b)]
    per_a, per_b = [], []
    deadline = time.perf_counter() + (4 * POINT_S if seconds is None else seconds)
    while len(per_a) < 5 or (time.perf_counter() < deadline and len(per_a) < 101):
        for fn, inner, n, sink in ((a, calls[0], n_a, per_a), (b, calls[1], n_b, per_b)):
            fn()  # back to this system's warm state
            t0 = time.perf_counter()
            for _ in range(inner):
                fn()
            sink.append((time.perf_counter() - t0) / inner / n)
    return {"ours_s": statistics.median(per_a), "peer_s": statistics.median(per_b), "repeats": len(per_a),
            "speedup": statistics.median(pb / pa for pa, pb in zip(per_a, per_b))}


# --------------------------------------------------------------------------
# The systems of one robot


def _end_effector(name: str, robot) -> str:
    try:
        from finite_screw import robots

        ee = robots.info(name).end_effector
    except Exception:  # no registry entry, or no registry
        ee = None
    return ee if ee is not None else robot.frame_names[-1]


class _Systems:
    """Every system loaded on one robot, with ``(name, quantity) -> fn(B)``
    makers: ``fn(B)`` returns ``(callable, configurations it evaluates)``."""

    def __init__(self, name: str, path, Q: np.ndarray, robot, notes: list):
        self.name, self.Q, self.robot, self.notes = name, Q, robot, notes
        self.ee = _end_effector(name, robot)
        self.makers: dict = {}
        self._ours()
        self._pinocchio(path)
        self._pytorch_kinematics(path)
        self._torch_backend()

    def _note(self, what: str, exc: Exception) -> None:
        self.notes.append(f"{self.name}: {what} unavailable: {type(exc).__name__}: {exc}")

    def _ours(self):
        robot, Q, ee = self.robot, self.Q, self.ee
        rows = [np.ascontiguousarray(q) for q in Q[:LOOP_CAP]]

        from finite_screw import _kernels

        # At B = 1 each system's loop binds its function once (as Pinocchio's
        # below does) and ours passes no keyword when "auto" is that backend.
        default = _kernels.resolve("auto")

        def fk(backend, cap=None):
            def make(B):
                if B == 1:  # one configuration per call, as a user calls it in a loop
                    block, call = rows[:LOOP_MIN], robot.forward_kinematics

                    def loop():
                        if backend == default:
                            for q in block:
                                call(q)
                        else:
                            for q in block:
                                call(q, backend=backend)
                    return loop, len(block)
                n = B if cap is None else min(B, cap)
                Qb = np.ascontiguousarray(Q[:n])
                return (lambda: robot.forward_kinematics(Qb, backend=backend)), n
            return make

        def jac(backend, cap=None):
            def make(B):
                if B == 1:
                    block, call = rows[:LOOP_MIN], robot.jacobian

                    def loop():
                        if backend == default:
                            for q in block:
                                call(q, ee, REFERENCE)
                        else:
                            for q in block:
                                call(q, ee, REFERENCE, backend=backend)
                    return loop, len(block)
                n = B if cap is None else min(B, cap)
                Qb = np.ascontiguousarray(Q[:n])
                return (lambda: robot.jacobian(Qb, ee, REFERENCE, backend=backend)), n
            return make

        F = len(robot.frame_names)

        def fk_out(B):  # one result array, allocated once and reused by every call
            if B == 1:
                return None  # the lean path of one configuration allocates its (F, 4, 4)
            Qb, out = np.ascontiguousarray(Q[:B]), np.empty((B, F, 4, 4))
            return (lambda: robot.forward_kinematics(Qb, backend="numba", out=out)), B

        def fk_plain(B):  # the kernel with ordinary stores at every size (what STREAM_MIN_BYTES switches)
            if B == 1:
                return None
            compiled = _kernels.bind(robot, "numba")
            Qb, plan, P = np.ascontiguousarray(Q[:B]), compiled.plan_all, compiled.P
            kernel = compiled._fk_batch

            def call():
                out = np.empty((B, F, 4, 4))
                kernel(Qb, plan, P, out, 0)
                return out
            return call, B

        if _kernels.AVAILABLE:
            self.makers[(OURS, "fk")] = fk("numba")
            self.makers[(OURS_OUT, "fk")] = fk_out
            self.makers[(OURS_PLAIN, "fk")] = fk_plain
            self.makers[(OURS, "jacobian")] = jac("numba")
        else:
            self.notes.append("numba is not installed: no finite-screw (numba) timings")
        self.makers[("finite-screw (numpy)", "fk")] = fk("numpy", BATCH_CAP)
        self.makers[("finite-screw (numpy)", "jacobian")] = jac("numpy", BATCH_CAP)

        def floor(B):  # no kinematics: allocating and writing the (B, F, 4, 4) result alone
            return (lambda: np.empty((B, F, 4, 4)).fill(1.0)), B
        self.makers[(FLOOR, "fk")] = floor

    def _pinocchio(self, path):
        try:
            import pinocchio as pin

            from .adapters import PinocchioAdapter

            ad = PinocchioAdapter(path, mimic=False, joint_names=list(self.robot.joint_names))
        except Exception as exc:  # not installed, or its parser fails on this URDF
            self._note("pinocchio", exc)
            return
        model, data = ad.model, ad.data
        rows = [np.ascontiguousarray(q) for q in ad.pin_q(self.Q[:LOOP_CAP])]
        fids = [ad.frame_id(f) for f in self.robot.frame_names]
        fid_ee = ad.frame_id(self.ee)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        fFK, cFJ, oMf = pin.framesForwardKinematics, pin.computeFrameJacobian, data.oMf

        def loop(body):
            def make(B):
                block = rows[:min(max(B, LOOP_MIN), LOOP_CAP)]
                return (lambda: body(block)), len(block)
            return make

        def fk_only(block):
            for q in block:
                fFK(model, data, q)

        def fk_one_pose(block):
            for q in block:
                fFK(model, data, q)
                oMf[fid_ee].homogeneous

        def fk_all_poses(block):
            out = np.empty((len(block), len(fids), 4, 4))
            for n, q in enumerate(block):
                fFK(model, data, q)
                for k, fid in enumerate(fids):
                    out[n, k] = oMf[fid].homogeneous
            return out

        def jacobians(block):
            for q in block:
                cFJ(model, data, q, fid_ee, lwa)

        self.makers[("pinocchio (fFK loop)", "fk")] = loop(fk_only)
        self.makers[("pinocchio (fFK + 1 pose)", "fk")] = loop(fk_one_pose)
        self.makers[("pinocchio (fFK + all poses)", "fk")] = loop(fk_all_poses)
        self.makers[("pinocchio (cFJ loop)", "jacobian")] = loop(jacobians)

    def _pytorch_kinematics(self, path):
        try:
            import torch

            from .adapters import PytorchKinematicsAdapter

            ad = PytorchKinematicsAdapter(path, mimic=False, joint_names=list(self.robot.joint_names))
            serial, cols = ad._serial_chain(self.ee)
        except Exception as exc:
            self._note("pytorch-kinematics", exc)
            return
        chain, Q = ad.chain, self.Q

        def fk(B):
            n = min(B, BATCH_CAP)
            th = ad._native_th(Q[:n])

            def call():
                with torch.no_grad():
                    return chain.forward_kinematics(th)
            return call, n

        def jac(B):
            n = min(B, BATCH_CAP)
            th = torch.as_tensor(np.ascontiguousarray(Q[:n][:, cols]), dtype=torch.float64)

            def call():
                with torch.no_grad():
                    return serial.jacobian(th)
            return call, n

        self.makers[("pytorch-kinematics", "fk")] = fk
        self.makers[("pytorch-kinematics", "jacobian")] = jac

    def _torch_backend(self):
        try:
            import torch

            from finite_screw.torch_backend import TorchRobot

            tr = TorchRobot(self.robot, dtype=torch.float64, device="cpu")
        except Exception as exc:
            self._note("finite-screw (torch)", exc)
            return
        Q, ee = self.Q, self.ee

        def fk(B):
            n = min(B, BATCH_CAP)
            th = torch.as_tensor(Q[0] if B == 1 else Q[:n], dtype=torch.float64)

            def call():
                with torch.no_grad():
                    return tr.forward_kinematics(th)
            return call, n

        def jac(B):
            n = min(B, BATCH_CAP)
            th = torch.as_tensor(Q[0] if B == 1 else Q[:n], dtype=torch.float64)

            def call():
                with torch.no_grad():
                    return tr.jacobian(th, ee, REFERENCE)
            return call, n

        self.makers[("finite-screw (torch)", "fk")] = fk
        self.makers[("finite-screw (torch)", "jacobian")] = jac


# --------------------------------------------------------------------------
# The run


def _configurations(robot, n: int, seed: int) -> np.ndarray:
    from .sampling import sample

    return sample(robot.joint_types, robot.lower, robot.upper, n, seed).Q


def run(robots=DEFAULT_ROBOTS, batches=DEFAULT_BATCHES, quantities=QUANTITIES, seed: int = SEED,
        progress=print) -> dict:
    """Time every system; returns the ``benchmark.json`` content."""
    from finite_screw import Robot, robots as registry

    started = time.perf_counter()
    load_before = os.getloadavg()
    # numba compiles the kernels on their first import (~15-20 s) and caches
    # them on disk; later imports only load them.
    already = "finite_screw._kernels" in sys.modules
    t0 = time.perf_counter()
    from finite_screw import _kernels  # noqa: F401
    kernels_import_s = None if already else time.perf_counter() - t0
    results, notes, peaks = [], [], {}
    memo = {}  # (robot, system, quantity, configurations timed) -> timing: a capped run is timed once
    paired = {}  # target label -> the pair timed side by side
    for name in robots:
        path = registry.urdf_path(name)
        robot = Robot.from_urdf(str(path), mimic=False)
        Q = _configurations(robot, max(batches), seed)
        systems = _Systems(name, path, Q, robot, notes)
        for quantity in quantities:
            for (system, qty), make in systems.makers.items():
                if qty != quantity:
                    continue
                for B in batches:
                    made = make(B)
                    if made is None:  # not timed at this batch size
                        continue
                    call, n = made
                    key = (name, system, quantity, n, B == 1)
                    try:
                        t = memo[key] if key in memo else _time(call, n)
                    except Exception as exc:  # e.g. out of memory: recorded, not fatal
                        notes.append(f"{name} {quantity} {system} B={B}: {type(exc).__name__}: {exc}")
                        continue
                    finally:
                        del call
                    memo[key] = t
                    row = {"robot": name, "quantity": quantity, "system": system, "batch": B,
                           "timed_configs": n, "scaled": n != B, **t}
                    results.append(row)
                    progress(f"  {name:14s} {quantity:8s} B={B:<7d} {system:28s} "
                             f"{t['per_config_s'] * 1e6:10.3f} us/config")
        for label, robot_name, quantity, B, peer, need in TARGETS:  # side by side, alternating
            if robot_name != name or quantity not in quantities or B not in batches:
                continue
            if (OURS, quantity) not in systems.makers or (peer, quantity) not in systems.makers:
                continue
            (fa, na), (fb, nb) = systems.makers[(OURS, quantity)](B), systems.makers[(peer, quantity)](B)
            # A pytorch-kinematics call at B = 1e4 takes ~50-70 ms: a longer pair
            # for enough repeats (~40) that one lucky stretch does not set the median.
            paired[label] = _time_pair(fa, na, fb, nb, seconds=None if "pinocchio" in peer else 24 * POINT_S)
            del fa, fb
        peaks[name] = _peak_rss()
        del systems
    memory = _memory_check()
    env = _environment(seed, load_before, time.perf_counter() - started)
    env["kernels_import_s"] = kernels_import_s
    return {"environment": env, "results": results, "ratios": _ratios(results),
            "targets": _targets(results, paired), "memory": memory, "peak_rss_bytes_after_robot": peaks,
            "notes": notes, "robots": list(robots), "batches": list(batches),
            "quantities": list(quantities), "reference": REFERENCE,
            "caps": {"loop": LOOP_CAP, "batch": BATCH_CAP}}


def _peak_rss() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: kB


def _memory_check() -> dict:
    """What a batch of 1e6 does on tiago_dual (without allocating it)."""
    from finite_screw import _kernels, robots

    robot = robots.load("tiago_dual", mimic=False)
    q = np.broadcast_to(np.zeros(robot.nq), (1_000_000, robot.nq))  # a view: no memory
    try:
        robot.forward_kinematics(q)
        message = "no error"
    except Exception as exc:
        message = f"{type(exc).__name__}: {exc}"
    return {"case": "tiago_dual forward_kinematics, batch 1e6, all frames", "limit_bytes":
            _kernels.max_output_bytes(), "result": message}


def _ratios(results) -> list:
    """Per robot, quantity and batch: each peer's time over ours (> 1: ours is faster)."""
    ours = {(r["robot"], r["quantity"], r["batch"]): r["per_config_s"] for r in results if r["system"] == OURS}
    out = []
    for r in results:
        key = (r["robot"], r["quantity"], r["batch"])
        if r["system"] != OURS and key in ours:
            out.append({"robot": key[0], "quantity": key[1], "batch": key[2], "peer": r["system"],
                        "speedup": r["per_config_s"] / ours[key]})
    return out


def _targets(results, paired) -> list:
    """Each target's speed-up: from its side-by-side pair (the median of
    per-repeat ratios), else from the tables."""
    by = {(r["robot"], r["quantity"], r["batch"], r["system"]): r for r in results}
    out = []
    for label, robot, quantity, batch, peer, need in TARGETS:
        a, b = by.get((robot, quantity, batch, OURS)), by.get((robot, quantity, batch, peer))
        tables = None if a is None or b is None else b["per_config_s"] / a["per_config_s"]
        if label in paired:
            p = paired[label]
            row = {"ours_us": p["ours_s"] * 1e6, "peer_us": p["peer_s"] * 1e6, "speedup": p["speedup"],
                   "repeats": p["repeats"], "how": "side by side, alternating repeats"}
        elif tables is not None:
            row = {"ours_us": a["per_config_s"] * 1e6, "peer_us": b["per_config_s"] * 1e6,
                   "speedup": tables, "how": "from the tables"}
        else:
            out.append({"target": label, "need": need, "speedup": None, "status": "NOT RUN"})
            continue
        row["tables_speedup"] = tables
        out.append({"target": label, "need": need, **row, "status": "PASS" if row["speedup"] >= need else "FAIL"})
    return out


# --------------------------------------------------------------------------
# Environment


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "not installed"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _environment(seed: int, load_before, runtime_s: float) -> dict:
    threads = {}
    try:
        import numba

        threads["numba_threads"] = numba.get_num_threads()
        try:
            threads["numba_threading_layer"] = numba.threading_layer()
        except ValueError:  # no parallel region ran yet
            threads["numba_threading_layer"] = "not initialised"
    except ImportError:
        pass
    try:
        import torch

        threads["torch_threads"] = torch.get_num_threads()
    except ImportError:
        pass
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS",
                "FINITE_SCREW_BACKEND"):
        threads[var] = os.environ.get(var)
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = None
    return {
        "cpu": _cpu_model(), "logical_cores": os.cpu_count(), "usable_cores": affinity,
        "load_average_before": list(load_before), "load_average_after": list(os.getloadavg()),
        "threads": threads,
        "versions": {"python": platform.python_version(), "numpy": np.__version__,
                     "numba": _version("numba"), "llvmlite": _version("llvmlite"), "pin": _version("pin"),
                     "torch": _version("torch"), "pytorch-kinematics": _version("pytorch-kinematics"),
                     "example-robot-data": _version("example-robot-data"),
                     "finite-screw": _version("finite-screw")},
        "platform": platform.platform(), "dtype": "float64", "device": "cpu", "seed": seed,
        "date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv), "runtime_s": round(runtime_s, 1),
    }


# --------------------------------------------------------------------------
# Reports


def _us(x: float) -> str:
    return f"{x * 1e6:.3g}"


def markdown(report: dict) -> str:
    env = report["environment"]
    lines = ["# finite-screw benchmark", "",
             f"{env['date_utc']} on {env['cpu']} ({env['usable_cores']} usable cores, load average "
             f"{env['load_average_before'][0]:.2f} before, {env['load_average_after'][0]:.2f} after); "
             f"float64, CPU, seed {env['seed']}, runtime {env['runtime_s']} s.", "",
             "Threads: " + ", ".join(f"{k}={v}" for k, v in env["threads"].items()) + ".", "",
             "Kernels: " + ("already imported" if env.get("kernels_import_s") is None else
                            f"imported in {env['kernels_import_s']:.2f} s (compiled on a cold numba cache, "
                            "loaded from it otherwise)") + ".", "",
             "Versions: " + ", ".join(f"{k} {v}" for k, v in env["versions"].items()) + ".", "",
             "## Targets (issue #5)", "",
             "Each target is timed again after the tables, ours and the peer in alternating repeats, "
             "each timed block after one untimed call of the same system (the speed-up: the median of "
             "the per-repeat ratios; the times: medians). The table value of the same point is given "
             "beside it: the tables time each system in its own block, minutes apart, so their ratio "
             "also holds the machine's drift between the two.", "",
             "| target | ours (us/config) | peer (us/config) | speed-up | repeats | from the tables | needed | status |",
             "|---|---:|---:|---:|---:|---:|---:|---|"]
    for t in report["targets"]:
        if t["speedup"] is None:
            lines.append(f"| {t['target']} | | | | | | {t['need']:g}x | {t['status']} |")
        else:
            tables = f"{t['tables_speedup']:.2f}x" if t.get("tables_speedup") is not None else ""
            lines.append(f"| {t['target']} | {t['ours_us']:.3g} | {t['peer_us']:.3g} | "
                         f"{t['speedup']:.2f}x | {t.get('repeats', '')} | {tables} | {t['need']:g}x | {t['status']} |")
    per = {(r["robot"], r["quantity"], r["system"], r["batch"]): r["per_config_s"] for r in report["results"]}
    for label, robot, quantity, batch, peer, need in TARGETS:
        floor, peer_t = per.get((robot, quantity, FLOOR, batch)), per.get((robot, quantity, peer, batch))
        if floor and peer_t and quantity == "fk" and "pytorch" in peer:
            lines += ["", f"What bounds FK at batch {batch:g} on {robot}: writing the result alone "
                      f"({FLOOR}: no kinematics) takes {floor * 1e6:.3g} us/config in the tables, so no FK that "
                      f"returns this array can be more than {peer_t / floor:.0f}x faster than {peer} "
                      f"({peer_t * 1e6:.3g} us/config) on this machine in this run."]
    mem = report["memory"]
    lines += ["", f"Memory: {mem['case']} (limit {mem['limit_bytes']} bytes): {mem['result']}", "",
              "Peak resident memory after each robot: " + ", ".join(
                  f"{k} {v / 2**30:.2f} GiB" for k, v in report["peak_rss_bytes_after_robot"].items()) + ".", ""]
    results = report["results"]
    for robot in report["robots"]:
        for quantity in report["quantities"]:
            rows = [r for r in results if r["robot"] == robot and r["quantity"] == quantity]
            if not rows:
                continue
            systems = list(dict.fromkeys(r["system"] for r in rows))
            batches = sorted({r["batch"] for r in rows})
            by = {(r["system"], r["batch"]): r for r in rows}
            title = "FK, all link frames" if quantity == "fk" else f"Jacobian ({report['reference']})"
            lines += [f"## {robot}: {title}, us per configuration", "",
                      "| system | " + " | ".join(f"B={b}" for b in batches) + " |",
                      "|---|" + "---:|" * len(batches)]
            for s in systems:
                cells = []
                for b in batches:
                    r = by.get((s, b))
                    cells.append("" if r is None else _us(r["per_config_s"]) + ("*" if r["scaled"] else ""))
                lines.append(f"| {s} | " + " | ".join(cells) + " |")
            ours = {b: by[(OURS, b)]["per_config_s"] for b in batches if (OURS, b) in by}
            if ours:
                lines += ["", "Speed-up of finite-screw (numba) over each system (its time / ours):", "",
                          "| system | " + " | ".join(f"B={b}" for b in batches) + " |",
                          "|---|" + "---:|" * len(batches)]
                for s in systems:
                    if s == OURS:
                        continue
                    cells = [f"{by[(s, b)]['per_config_s'] / ours[b]:.3g}" if (s, b) in by and b in ours else ""
                             for b in batches]
                    lines.append(f"| {s} | " + " | ".join(cells) + " |")
            lines.append("")
    lines += ["`*`: timed on the first "
              f"{report['caps']['loop']} (Python loops) or {report['caps']['batch']} (batched peers, the "
              "numpy path) configurations and reported per configuration. Each point: the median of "
              "repeats of a timed block of >= 2 ms, after >= 50 ms of warm-up calls. At B=1 ours and the torch "
              "backend take one `(nq,)` vector per call, in a Python loop over configurations.", ""]
    if report["notes"]:
        lines += ["## Notes", ""] + [f"- {n}" for n in report["notes"]] + [""]
    return "\n".join(lines)


def plot(report: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robots, quantities = report["robots"], report["quantities"]
    fig, axes = plt.subplots(len(robots), len(quantities), figsize=(6 * len(quantities), 3.6 * len(robots)),
                             squeeze=False)
    systems = list(dict.fromkeys(r["system"] for r in report["results"]))
    colors = {s: plt.cm.tab10(i % 10) for i, s in enumerate(systems)}
    for i, robot in enumerate(robots):
        for j, quantity in enumerate(quantities):
            ax = axes[i][j]
            for s in systems:
                rows = sorted((r for r in report["results"] if r["robot"] == robot and r["quantity"] == quantity
                               and r["system"] == s), key=lambda r: r["batch"])
                if rows:
                    ax.loglog([r["batch"] for r in rows], [r["per_config_s"] * 1e6 for r in rows], "o-",
                              color=colors[s], label=s, lw=2.5 if s == OURS else 1.2, ms=3)
            ax.set_title(f"{robot}: {'FK, all frames' if quantity == 'fk' else 'Jacobian, one frame'}")
            ax.set_xlabel("batch size")
            ax.set_ylabel("time per configuration (us)")
            ax.grid(True, which="both", alpha=0.3)
    legend = {}  # every system of every panel, once
    for ax in axes.flat:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, handle)
    fig.legend(list(legend.values()), list(legend), loc="upper center", ncol=min(4, len(legend)), fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.5 / (3.6 * len(robots))))
    try:
        write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=110), binary=True)
    finally:
        plt.close(fig)


def write(report: dict, out) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {"md": out / "benchmark.md", "json": out / "benchmark.json", "png": out / "benchmark.png"}
    write_text_atomic(files["json"], json.dumps(report, indent=1) + "\n")
    write_text_atomic(files["md"], markdown(report))
    plot(report, files["png"])
    return files


# --------------------------------------------------------------------------
# Command line


def _split(text, default, cast=str):
    if text is None or text == "":
        return tuple(default)
    return tuple(cast(x.strip()) for x in str(text).split(",") if x.strip())


def add_arguments(p: argparse.ArgumentParser) -> None:
    """This suite's options on ``finite-screw bench`` (beside --suites, --robots, --out)."""
    p.add_argument("--batch", default=None, help="core suite: batch sizes (default: the suite's)")
    p.add_argument("--quantities", default=None, help="core suite: what to time (default: the suite's)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m finite_screw.validation.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", default=None)
    p.add_argument("--out", default="results")
    add_arguments(p)
    return p


def main(args=None) -> int:
    """``args``: the ``finite-screw bench`` Namespace (``robots``, ``batch``,
    ``quantities``: comma strings or None; ``out``), or a list of strings."""
    if args is None or isinstance(args, (list, tuple)):
        args = _parser().parse_args(args)
    robots = _split(getattr(args, "robots", None), DEFAULT_ROBOTS)
    batches = _split(getattr(args, "batch", None), DEFAULT_BATCHES, lambda x: int(float(x)))
    quantities = _split(getattr(args, "quantities", None), QUANTITIES)
    bad = [q for q in quantities if q not in QUANTITIES]
    if bad or not robots or not batches or min(batches) < 1:
        print(f"finite-screw bench: quantities must be among {QUANTITIES}, batches >= 1 "
              f"(got quantities {quantities}, batches {batches})", file=sys.stderr)
        return 2
    report = run(robots, batches, quantities)
    files = write(report, getattr(args, "out", "results") or "results")
    for t in report["targets"]:
        sp = "n/a" if t["speedup"] is None else f"{t['speedup']:.2f}x"
        print(f"  {t['status']:7s} {t['target']}: {sp} (need {t['need']:g}x)")
    print("  wrote " + ", ".join(str(p) for p in files.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
