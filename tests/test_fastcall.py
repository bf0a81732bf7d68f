"""The compiled evaluator's small calls: the C call path (``_fastcall``) and
the Python one around numba's dispatcher (``fastcall=False``, and every
install built without a C compiler).

Both must give the numpy reference's numbers (to the 1e-13 of
tests/test_kernels.py) for one configuration ``(nq,)`` and small ``(B, nq)``
batches, and must hand every other call (another layout, dtype, shape,
``out=``, ``frames=``, keywords, bad input) to the general path unchanged:
the same result, or the same typed error, as the Python path. The C objects
must not leak references.
"""

from __future__ import annotations

import gc
import sys

import numpy as np
import pytest

from finite_screw import Robot, robots
from finite_screw.errors import FrameNotFoundError, InvalidInputError
from finite_screw.settings import numba_available

from robot_utils import random_tree_urdf, read_tree, sample_q, urdf_text

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed ('finite-screw[fast]')")

TOL = 1e-13
REFERENCES = ("world", "local", "local_world_aligned")
REGIMES = ("uniform", "special", "near_identity")
#: Small batches: one and two configurations, the last one-at-a-time size, the first lane-block size, more.
SHAPES = (None, 1, 2, 7, 8, 40)  # None: one configuration (nq,)
CASES = ("panda", "pr2", "a1:floating", "tree_all_types", "random_tree")

_CACHE: dict = {}


def _fastcall():
    try:
        from finite_screw.evaluators.numba import _fastcall
    except ImportError:
        return None
    return _fastcall


needs_c = pytest.mark.skipif(numba_available() and _fastcall() is None,
                             reason="the C extension was not built (no C compiler at install)")


def load(case: str):
    """``(robot, tree, {True: C path evaluator, False: Python path evaluator})``."""
    if case not in _CACHE:
        from finite_screw.evaluators.numba import NumbaEvaluator

        name, *flags = case.split(":")
        text = random_tree_urdf(seed=11, n_joints=12, mimic="any") if name == "random_tree" else urdf_text(name)
        robot = Robot.from_urdf(text, floating_base="floating" in flags)
        evs = {fast: NumbaEvaluator(robot.model, fastcall=fast) for fast in (True, False)}
        _CACHE[case] = (robot, read_tree(text), evs)
    return _CACHE[case]


def _q(robot, tree, B, regime, seed=0):
    Q = sample_q(robot, 1 if B is None else B, np.random.default_rng(seed), regime, tree)
    return np.ascontiguousarray(Q[0] if B is None else Q)


def test_the_default_evaluator_takes_the_c_path_when_built():
    robot, _, evs = load("panda")
    assert evs[True].fastcall is (_fastcall() is not None)
    assert evs[False].fastcall is False
    assert robot.evaluator("numba").fastcall is (_fastcall() is not None)


@pytest.mark.parametrize("fast", [True, False], ids=["c", "python"])
@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("B", SHAPES, ids=lambda B: "one" if B is None else f"B{B}")
@pytest.mark.parametrize("case", CASES)
def test_small_calls_agree_with_numpy(case, B, regime, fast):
    robot, tree, evs = load(case)
    ev = evs[fast]
    q = _q(robot, tree, B, regime)
    T = ev.forward_kinematics(q)
    T_ref = robot.forward_kinematics(q, backend="numpy")
    assert T.shape == T_ref.shape and T.dtype == np.float64 and T.flags.c_contiguous
    assert np.abs(T - T_ref).max(initial=0.0) <= TOL
    for frame in (robot.frame_names[-1], robot.frame_names[len(robot.frame_names) // 2]):
        for reference in REFERENCES:
            J = ev.jacobian(q, frame, reference)
            J_ref = robot.jacobian(q, frame, reference, backend="numpy")
            assert J.shape == J_ref.shape and J.flags.c_contiguous
            assert np.abs(J - J_ref).max(initial=0.0) <= TOL, (frame, reference)


def test_each_call_returns_a_new_array():
    robot, tree, evs = load("panda")
    q = _q(robot, tree, None, "uniform")
    for ev in evs.values():
        a, b = ev.forward_kinematics(q), ev.forward_kinematics(q)
        assert a is not b and not np.shares_memory(a, b) and np.array_equal(a, b)
        a, b = ev.jacobian(q, "panda_hand"), ev.jacobian(q, "panda_hand")
        assert a is not b and not np.shares_memory(a, b) and np.array_equal(a, b)


def _inputs(robot, tree):
    """Inputs the lean paths do not take, each handed to the general path."""
    Q = _q(robot, tree, 5, "uniform")
    strided = np.zeros((5, 2 * robot.nq))
    strided[:, ::2] = Q
    wide = np.zeros(2 * robot.nq)
    wide[::2] = Q[0]
    read_only = Q.copy()
    read_only.setflags(write=False)
    return {
        "fortran": np.asfortranarray(Q), "strided": strided[:, ::2], "strided_one": wide[::2],
        "float32": Q.astype(np.float32), "big_endian": Q.astype(">f8"), "list": Q.tolist(),
        "list_one": Q[0].tolist(), "batch_3d": Q[:4].reshape(2, 2, robot.nq), "read_only": read_only,
        "broadcast": np.broadcast_to(Q[0], (5, robot.nq)), "large": _q(robot, tree, 3000, "uniform"),
        "empty_batch": np.zeros((0, robot.nq)),
    }


@pytest.mark.parametrize("fast", [True, False], ids=["c", "python"])
@pytest.mark.parametrize("case", ["panda", "tree_all_types"])
def test_other_inputs_take_the_general_path(case, fast):
    robot, tree, evs = load(case)
    ev = evs[fast]
    frame = robot.frame_names[-1]
    for label, q in _inputs(robot, tree).items():
        q64 = np.asarray(q, dtype=np.float64)
        T = ev.forward_kinematics(q)
        assert T.shape == q64.shape[:-1] + (len(robot.frame_names), 4, 4), label
        assert np.abs(T - robot.forward_kinematics(q64, backend="numpy")).max(initial=0.0) <= TOL, label
        J = ev.jacobian(q, frame, "local")
        assert np.abs(J - robot.jacobian(q64, frame, "local", backend="numpy")).max(initial=0.0) <= TOL, label


@pytest.mark.parametrize("fast", [True, False], ids=["c", "python"])
def test_every_call_form(fast):
    """Keywords, ``frames=``, ``out=`` and defaults, as the evaluator interface takes them."""
    robot, tree, evs = load("panda")
    ev = evs[fast]
    q = _q(robot, tree, None, "uniform")
    T_ref = robot.forward_kinematics(q, backend="numpy")
    J_world = robot.jacobian(q, "panda_hand", "world", backend="numpy")
    J_lwa = robot.jacobian(q, "panda_hand", "local_world_aligned", backend="numpy")
    some = ["panda_hand", "panda_link3", "panda_hand"]
    close = lambda a, b: np.abs(a - b).max() <= TOL  # noqa: E731
    assert close(ev.forward_kinematics(q, None), T_ref)
    assert close(ev.forward_kinematics(q, frames=None), T_ref)
    assert close(ev.forward_kinematics(q, None, None), T_ref)
    assert close(ev.forward_kinematics(q=q), T_ref)
    out = np.empty_like(T_ref)
    assert ev.forward_kinematics(q, out=out) is out and close(out, T_ref)
    idx = [robot.frame_index(f) for f in some]
    assert close(ev.forward_kinematics(q, some), T_ref[idx])
    assert close(ev.forward_kinematics(q, tuple(some)), T_ref[idx])
    assert close(ev.jacobian(q, "panda_hand"), J_world)
    assert close(ev.jacobian(q, frame="panda_hand"), J_world)
    assert close(ev.jacobian(q, "panda_hand", reference="local_world_aligned"), J_lwa)
    assert close(ev.jacobian(q, reference="local_world_aligned", frame="panda_hand"), J_lwa)
    assert close(ev.jacobian(q, robot.frame_index("panda_hand"), "local_world_aligned"), J_lwa)
    out = np.empty((6, robot.nv))
    assert ev.jacobian(q, "panda_hand", "world", out) is out and close(out, J_world)
    assert ev.jacobian(q, "panda_hand", out=out) is out and close(out, J_world)


class _CountingArray(np.ndarray):
    """An ``out=`` array that counts comparisons by value (``==``, ``!=``):
    for a plain array each one is elementwise over the whole array."""

    compared = 0

    def __eq__(self, other):
        type(self).compared += 1
        return super().__eq__(other)

    def __ne__(self, other):
        type(self).compared += 1
        return super().__ne__(other)

    __hash__ = None


@pytest.mark.parametrize("level", ["evaluator", "robot"])
def test_an_out_array_is_never_compared_by_value(level):
    """A call's own arguments are told from their defaults by identity (and
    ``backend`` by str equality), never by ``==``: on an ``out=`` array that
    is an elementwise comparison of the whole result, on every call."""
    robot, tree, evs = load("panda")
    r = Robot.from_urdf(urdf_text("panda"))
    r.evaluator("auto")  # binds the Robot-level calls
    Q = _q(robot, tree, 40, "uniform")
    T_ref = robot.forward_kinematics(Q, backend="numpy")
    J_ref = robot.jacobian(Q, "panda_hand", "world", backend="numpy")
    _CountingArray.compared = 0
    out_T = np.empty(T_ref.shape).view(_CountingArray)
    out_J = np.empty(J_ref.shape).view(_CountingArray)
    if level == "evaluator":
        ev = evs[True]
        calls = [lambda: ev.forward_kinematics(Q, None, out_T), lambda: ev.forward_kinematics(Q, out=out_T),
                 lambda: ev.jacobian(Q, "panda_hand", "world", out_J), lambda: ev.jacobian(Q, "panda_hand", out=out_J)]
    else:
        calls = [lambda: r.forward_kinematics(Q, out=out_T), lambda: r.forward_kinematics(Q, None, out=out_T),
                 lambda: r.jacobian(Q, "panda_hand", out=out_J),
                 lambda: r.jacobian(Q, "panda_hand", "world", backend="auto", out=out_J)]
    for call in calls:
        res = call()
        ref = T_ref if res is out_T else J_ref
        assert res is out_T or res is out_J
        assert np.abs(np.asarray(res) - ref).max() <= TOL
    assert _CountingArray.compared == 0


def _error(call):
    """``(type, message)`` of what ``call`` raises; a wrong call's TypeError
    without the function's name (the C path passes it to a method, the
    Python path's closure has another name)."""
    try:
        call()
    except TypeError as exc:
        return TypeError, str(exc).split("() ", 1)[-1]
    except Exception as exc:  # noqa: BLE001 - compared as they are
        return type(exc), str(exc)
    return None


def test_bad_calls_raise_what_the_python_path_raises():
    robot, tree, evs = load("tree_all_types")
    q = _q(robot, tree, None, "uniform")
    nan = q.copy()
    nan[1] = np.nan
    inf_batch = np.stack([q, q])
    inf_batch[1, 0] = np.inf
    zero_quaternion = q.copy()
    quaternions = [j.q_slice for j in robot.joints if j.type in ("floating", "ball")]
    assert quaternions
    for s in quaternions:  # (qx qy qz qw) last in the joint's block
        zero_quaternion[s.stop - 4:s.stop] = 0.0
    frame = robot.frame_names[-1]
    calls = {
        "nan": lambda ev: ev.forward_kinematics(nan),
        "inf_batch": lambda ev: ev.jacobian(inf_batch, frame),
        "nan_jacobian": lambda ev: ev.jacobian(nan, frame, "local"),
        "zero_quaternion": lambda ev: ev.forward_kinematics(zero_quaternion),
        "wrong_length": lambda ev: ev.forward_kinematics(q[:-1]),
        "wrong_length_batch": lambda ev: ev.jacobian(np.zeros((2, robot.nq + 1)), frame),
        "scalar": lambda ev: ev.forward_kinematics(np.float64(1.0)),
        "text": lambda ev: ev.forward_kinematics("q"),
        "unknown_frame": lambda ev: ev.jacobian(q, "nope"),
        "frame_index": lambda ev: ev.jacobian(q, 10_000),
        "unhashable_frame": lambda ev: ev.jacobian(q, [frame]),
        "bad_reference": lambda ev: ev.jacobian(q, frame, "body"),
        "missing_frame": lambda ev: ev.jacobian(q),
        "no_q": lambda ev: ev.forward_kinematics(),
        "unknown_keyword": lambda ev: ev.forward_kinematics(q, frame=frame),
        "twice": lambda ev: ev.jacobian(q, frame, frame=frame),
        "too_many": lambda ev: ev.jacobian(q, frame, "world", None, 1),
        "fk_too_many": lambda ev: ev.forward_kinematics(q, None, None, 1),
        "bad_out": lambda ev: ev.jacobian(q, frame, out=np.empty((5, 5))),
    }
    for label, call in calls.items():
        got_c, got_python = _error(lambda: call(evs[True])), _error(lambda: call(evs[False]))
        assert got_c is not None, label
        assert got_c == got_python, (label, got_c, got_python)
    assert _error(lambda: calls["nan"](evs[True]))[0] is InvalidInputError
    assert _error(lambda: calls["unknown_frame"](evs[True]))[0] is FrameNotFoundError


@needs_c
def test_no_reference_leaks():
    """Refcounts of what a call touches are unchanged after many calls of
    every path through the C objects (a leak in _fastcall.c would show)."""
    robot, tree, evs = load("panda")
    ev = evs[True]
    q, Q2, Q40 = (_q(robot, tree, B, "uniform") for B in (None, 2, 40))
    nan = q.copy()
    nan[0] = np.nan
    frame, reference = "panda_hand", "local_world_aligned"

    def calls():
        ev.forward_kinematics(q)
        ev.forward_kinematics(Q40)
        ev.forward_kinematics(q, None, None)
        ev.jacobian(q, frame, reference)
        ev.jacobian(Q2, frame, reference=reference)
        ev.jacobian(Q40, frame, reference)
        ev.jacobian(q.tolist(), frame, reference)
        for bad in (lambda: ev.forward_kinematics(nan), lambda: ev.jacobian(q, [frame])):
            with pytest.raises((InvalidInputError, FrameNotFoundError)):
                bad()

    calls()  # plans built
    # The cyclic collector, freeing other tests' garbage mid-count, would move
    # shared objects' counts (an interned frame name's): off while counting.
    gc.collect()
    gc.disable()
    try:
        _count_rounds(calls, q, Q2, Q40, nan, frame, reference, ev)
    finally:
        gc.enable()


def _count_rounds(calls, q, Q2, Q40, nan, frame, reference, ev):
    watched = [q, Q2, Q40, nan, frame, reference, ev.forward_kinematics, ev.jacobian, ev._all,
               ev._jacobian_plans[(frame, reference)][1]]
    before, none_before = [sys.getrefcount(x) for x in watched], sys.getrefcount(None)
    rounds = 200
    for _ in range(rounds):
        calls()
    after = [sys.getrefcount(x) for x in watched]
    assert after == before
    # None's count moves with everything else in the process; a leak of it per call would add >= rounds.
    assert abs(sys.getrefcount(None) - none_before) < rounds


@needs_c
def test_the_c_objects_refuse_bad_arguments():
    fc = _fastcall()
    m = np.zeros((3, 36))
    with pytest.raises(ValueError, match="m:"):
        fc.Kernel(1, m.astype(np.float32), 1, (6, 1), 8, 8)
    with pytest.raises(ValueError, match="m:"):
        fc.Kernel(1, np.asfortranarray(np.zeros((3, 36)))[:, ::2], 1, (6, 1), 8, 8)
    with pytest.raises(ValueError, match="address"):
        fc.Kernel(0, m, 1, (6, 1), 8, 8)
    with pytest.raises(ValueError, match="out_shape"):
        fc.Kernel(1, m, 1, (6, -1), 8, 8)
    with pytest.raises(TypeError):
        fc.Kernel(1, [[0.0]], 1, (6, 1), 8, 8)


# --------------------------------------------------------------------------
# Robot's own entry: forward_kinematics / jacobian of the default backend


def _robot_forms(robot, q):
    """Every way of calling Robot.forward_kinematics / jacobian: ``{label: call(obj)}``,
    ``obj`` a robot of the same model (its default evaluator with or without the C call path)."""
    def on(obj, name):
        return getattr(obj, name)

    f, R = "panda_hand", "local_world_aligned"
    return {
        "fk": lambda o: on(o, "forward_kinematics")(q),
        "fk_frames": lambda o: on(o, "forward_kinematics")(q, ["panda_hand", "panda_link2"]),
        "fk_frames_none_kw": lambda o: on(o, "forward_kinematics")(q, frames=None),
        "fk_auto": lambda o: on(o, "forward_kinematics")(q, backend="auto"),
        "fk_numpy": lambda o: on(o, "forward_kinematics")(q, backend="numpy"),
        "fk_out": lambda o: on(o, "forward_kinematics")(q, out=np.empty((len(robot.frame_names), 4, 4))),
        "fk_q_kw": lambda o: on(o, "forward_kinematics")(q=q),
        "jac": lambda o: on(o, "jacobian")(q, f),
        "jac_ref": lambda o: on(o, "jacobian")(q, f, R),
        "jac_ref_kw": lambda o: on(o, "jacobian")(q, f, reference=R),
        "jac_all_kw": lambda o: on(o, "jacobian")(reference=R, frame=f, q=q, backend="auto"),
        "jac_numba": lambda o: on(o, "jacobian")(q, f, R, backend="numba"),
        "jac_out": lambda o: on(o, "jacobian")(q, f, out=np.empty((6, robot.nv))),
        "batch": lambda o: on(o, "jacobian")(np.stack([q, q]), f, R),
        # wrong calls: the same TypeError / typed error as the method
        "fk_positional_backend": lambda o: on(o, "forward_kinematics")(q, None, "auto"),
        "jac_positional_backend": lambda o: on(o, "jacobian")(q, f, R, "auto"),
        "jac_bad_backend": lambda o: on(o, "jacobian")(q, f, backend="torch"),
        "jac_unknown_kw": lambda o: on(o, "jacobian")(q, f, refrence=R),
        "jac_unknown_frame": lambda o: on(o, "jacobian")(q, "nope"),
        "jac_nan": lambda o: on(o, "jacobian")(np.full(robot.nq, np.nan), f),
        "fk_nan": lambda o: on(o, "forward_kinematics")(np.full(robot.nq, np.nan)),
    }


def _outcome(call):
    try:
        return "ok", call()
    except Exception as exc:  # noqa: BLE001 - compared as they are
        return type(exc), str(exc)


def test_robot_methods_are_never_rebound():
    """The code that runs for a call is the class's method: a Robot has no
    instance dict to shadow it in, before or after its first call."""
    robot = Robot.from_urdf(robots.urdf_path("panda"))
    q = _q(robot, read_tree(robots.urdf_path("panda").read_text()), None, "uniform")
    robot.forward_kinematics(q)
    robot.jacobian(q, "panda_hand")
    assert not hasattr(robot, "__dict__")
    for name in ("forward_kinematics", "jacobian", "jacobian_and_pose", "kinematic_hessian"):
        assert getattr(robot, name).__func__ is getattr(Robot, name)
    ev = robot.evaluator("numba")
    for name in ("forward_kinematics", "jacobian"):
        assert getattr(ev, name).__func__ is getattr(type(ev), name)


def test_robot_calls_behave_as_the_python_path():
    """Every form of call, through a Robot whose default evaluator takes the C
    call path, gives what the Python path (``fastcall=False``) gives: the same
    numbers, or the same typed error with the same message."""
    from finite_screw.evaluators.numba import NumbaEvaluator

    robot = Robot.from_urdf(robots.urdf_path("panda"))
    plain = Robot(robot.model)
    plain._evaluators["auto"] = plain._evaluators["numba"] = NumbaEvaluator(robot.model, fastcall=False)
    q = _q(robot, read_tree(robots.urdf_path("panda").read_text()), None, "uniform")
    for label, call in _robot_forms(robot, q).items():
        got, want = _outcome(lambda: call(robot)), _outcome(lambda: call(plain))
        assert got[0] == want[0], (label, got, want)
        if got[0] == "ok":
            assert np.abs(got[1] - want[1]).max() <= TOL, label
        else:
            assert got[1] == want[1], label


def test_robot_calls_agree_with_numpy_and_survive_pickling():
    import pickle

    robot = Robot.from_urdf(robots.urdf_path("panda"))
    Q = _q(robot, read_tree(robots.urdf_path("panda").read_text()), 3, "special")
    for r in (robot, pickle.loads(pickle.dumps(robot))):
        for q in (Q[0], Q[:1], Q):
            assert np.abs(r.forward_kinematics(q) - r.forward_kinematics(q, backend="numpy")).max() <= TOL
            for reference in REFERENCES:
                J = r.jacobian(q, "panda_link5", reference)
                assert np.abs(J - r.jacobian(q, "panda_link5", reference, backend="numpy")).max() <= TOL


def test_a_subclass_keeps_its_overrides():
    class Logged(Robot):
        def jacobian(self, q, frame, reference="world", *, backend="auto", out=None):
            self.seen.append(frame)
            return super().jacobian(q, frame, reference, backend=backend, out=out)

    robot = Logged.from_urdf(robots.urdf_path("panda"))
    robot.seen = []
    q = np.zeros(robot.nq)
    robot.forward_kinematics(q)
    robot.jacobian(q, "panda_hand")
    robot.jacobian(q, "panda_hand")
    assert robot.seen == ["panda_hand", "panda_hand"]
    assert "jacobian" not in robot.__dict__ and "forward_kinematics" not in robot.__dict__  # only "seen"


def test_robot_calls_introspect_as_the_methods():
    """``help()``, ``inspect.signature`` and ``iter_chunks`` (which reads ``__self__``) see the methods."""
    import inspect

    robot = Robot.from_urdf(robots.urdf_path("panda"))
    robot.forward_kinematics(np.zeros(robot.nq))
    for name in ("forward_kinematics", "jacobian"):
        call, method = getattr(robot, name), getattr(Robot, name).__get__(robot)
        assert call.__self__ is robot
        assert call.__doc__ == method.__doc__ and call.__name__ == method.__name__
        assert inspect.signature(call) == inspect.signature(method)
