"""Worst residual of every core property over many random finite screws.

    python -m finite_screw.validation.core_residuals --cases 100000 --seed 0 --out results

Each property of ``tests/test_group_axioms.py``, ``test_screw.py`` and
``test_algebra.py`` is measured on ``--cases`` random cases, drawn in a mix of
regimes (``tests/utils.py``): 40 % uniform, 20 % near the identity (1e-8),
30 % near a half-turn (pi - 1e-9 .. pi - 1e-4) and 10 % at exactly pi.
References are independent of the code under test (Rodrigues, scipy's expm
and quaternions, the paper's Eq. 3 / 13 / 14 in its own symbols, finite
differences). Properties only defined away from half-turns (quasi-vectors)
skip those cases; the "cases" column says how many were measured.

Writes ``<out>/core_residuals.md`` and ``<out>/core_residuals.json``
atomically (a temporary file in the same folder, then ``os.replace``).
Run from the repository root: the references live in ``tests/utils.py``.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import platform
import time
from pathlib import Path

import numpy as np

from . import references as U
from ._io import write_text_atomic

import finite_screw
from finite_screw import HALF_TURN_TOL, FiniteScrew, cross, rate_from_twist, triangle, twist_from_rate

EPS = np.finfo(float).eps
MIX = {"uniform": 0.4, "near_identity": 0.2, "near_half_turn": 0.3, "half_turn": 0.1}


# --------------------------------------------------------------------- sampling


def _mixed(rng: np.random.Generator, n: int) -> tuple[U.ScrewParams, np.ndarray]:
    """``n`` screw parameters in the regime mix, and the regime index of each."""
    counts = [int(round(n * f)) for f in MIX.values()]
    counts[0] += n - sum(counts)
    parts = [U.random_params(rng, (k,), r) for k, r in zip(counts, MIX)]
    labels = np.concatenate([np.full(k, i) for i, k in enumerate(counts)])
    params = U.ScrewParams(*(np.concatenate([getattr(p, f) for p in parts]) for f in U.ScrewParams._fields))
    return params, labels


def _norm(x):
    return np.linalg.norm(x, axis=-1)


def _mat_err(A, B):
    return np.abs(A - B).max(axis=(-1, -2))


def _expm_small(X, terms: int = 10):
    """Power series of the matrix exponential, for the ~1e-4 steps of finite differences."""
    out = np.broadcast_to(np.eye(4), X.shape).copy()
    term = out.copy()
    for k in range(1, terms):
        term = term @ X / k
        out = out + term
    return out


# --------------------------------------------------------------------- the properties


class Recorder:
    def __init__(self, labels: np.ndarray):
        self.labels = labels
        self.rows: list[dict] = []

    def add(self, name: str, eq: str, measure: str, residual, valid=None, labels=None):
        """Record the per-case ``residual`` (NaN-free); ``valid`` masks the cases measured."""
        residual = np.asarray(residual, float)
        labels = self.labels if labels is None else labels
        valid = np.ones(residual.shape, bool) if valid is None else np.asarray(valid, bool)
        row = {"property": name, "equation": eq, "measure": measure, "cases": int(valid.sum())}
        worst = {}
        for i, regime in enumerate(MIX):
            sel = valid & (labels == i)
            worst[regime] = float(residual[sel].max()) if sel.any() else None
        row["worst"] = float(residual[valid].max()) if valid.any() else None
        row["worst_by_regime"] = worst
        self.rows.append(row)


def measure(cases: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    N = cases
    pa, labels = _mixed(rng, N)
    pb, _ = _mixed(rng, N)
    pc, _ = _mixed(rng, N)
    rec = Recorder(labels)
    add = rec.add
    a, b, c = FiniteScrew.from_screw(*pa), FiniteScrew.from_screw(*pb), FiniteScrew.from_screw(*pc)
    Ta, Tb = U.rodrigues(*pa), U.rodrigues(*pb)
    eye = np.eye(4)
    quasi_ok = labels != 3  # the quasi-vector of Eq. 3 is finite (not exactly pi)
    Sa = U.eq3(pa.angle, pa.translation, pa.axis, pa.point)
    Sa_safe = np.where(quasi_ok[:, None], Sa, 0.0)

    def rel_rows(x, ref, valid):
        out = np.zeros(N)
        out[valid] = _norm(x[valid] - ref[valid]) / _norm(ref[valid])
        return out

    # ---- group axioms (a, b, c share the regime of each case)
    ab = a.then(b)
    T_ab = ab.as_matrix()
    add("closure: T(a△b) rigid", "13", "max |R^T R - I|, |det R - 1|, |last row - e4|", U.rigidity_error(T_ab))
    add("then vs T(b) @ T(a)", "8, 13", "max |ΔT|", _mat_err(T_ab, Tb @ Ta))
    left, right = ab.then(c).as_matrix(), a.then(b.then(c)).as_matrix()
    add("associativity (a△b)△c vs a△(b△c)", "21", "max |ΔT|", _mat_err(left, right))
    e = FiniteScrew.identity()
    err = np.maximum(_mat_err(a.then(e).as_matrix(), Ta), _mat_err(e.then(a).as_matrix(), Ta))
    add("identity a△0, 0△a vs T(a)", "27-28", "max |ΔT|", err)
    inv = a.inverse()
    err = np.maximum(_mat_err(a.then(inv).as_matrix(), eye), _mat_err(inv.then(a).as_matrix(), eye))
    add("inverse a△(-a), (-a)△a vs I", "28", "max |ΔT|", err)
    S_inv, m_inv = inv.vector_masked()
    add("inverse is -S (quasi-vector)", "28", "|ΔS| / |S|", rel_rows(S_inv, -Sa, ~m_inv), ~m_inv)

    # ---- Eq. 13 with the paper's symbols; cos(theta_12/2) from the quaternion product (Eq. 9)
    c1, s1 = np.cos(pa.angle / 2), np.sin(pa.angle / 2)
    c2, s2 = np.cos(pb.angle / 2), np.sin(pb.angle / 2)
    w12 = np.abs(c1 * c2 - s1 * s2 * np.sum(pa.axis * pb.axis, -1))
    with np.errstate(all="ignore"):
        S13 = U.eq13(pa.angle, pa.translation, pa.axis, pa.point, pb.angle, pb.translation, pb.axis, pb.point)
    S_ab, m_ab = ab.vector_masked()
    ok = quasi_ok & ~m_ab & (w12 > 1e-6)
    rel = rel_rows(S_ab, S13, ok)
    add("then vs Eq. 13 (|cos θ12/2| > 1e-3)", "13, 14", "|ΔS| / |S|", rel, ok & (w12 > 1e-3))
    add("then vs Eq. 13 (|cos θ12/2| > 1e-6)", "13, 14", "|ΔS| / |S| × |cos θ12/2| / eps", rel * w12 / EPS, ok)

    # ---- n-fold product
    screws, T_chain = [], np.broadcast_to(eye, (N, 4, 4))
    for p in (pa, pb, pc, pc._replace(axis=U.random_unit(rng, (N,))), pa._replace(axis=U.random_unit(rng, (N,)))):
        screws.append(FiniteScrew.from_screw(*p))
        T_chain = U.rodrigues(*p) @ T_chain
    add("triangle(S1..S5) vs T5 @ ... @ T1", "15, 34", "max |ΔT|", _mat_err(triangle(*screws).as_matrix(), T_chain))

    # ---- cross product on quasi-vectors (up to 4e9 near pi; residuals relative to the factors)
    x = Sa_safe
    y = np.where(quasi_ok[:, None], U.eq3(pb.angle, pb.translation, pb.axis, pb.point), 1.0)
    z = np.where(quasi_ok[:, None], U.eq3(pc.angle, pc.translation, pc.axis, pc.point), 1.0)
    x = np.where(quasi_ok[:, None], x, 1.0)
    k = rng.normal(size=N)[:, None]
    nx, ny, nz = _norm(x), _norm(y), _norm(z)
    bil = np.maximum(
        _norm(cross(x + y, z) - cross(x, z) - cross(y, z)) / ((nx + ny) * nz),
        _norm(cross(k * x, y) - k * cross(x, y)) / (np.abs(k[:, 0]) * nx * ny),
    )
    add("cross bilinear", "30-31", "|Δ| / ((|x|+|y|) |z|) / eps", bil / EPS, quasi_ok)
    add("cross antisymmetric", "32", "max |x×y + y×x|", np.abs(cross(x, y) + cross(y, x)).max(-1), quasi_ok)
    jac = cross(x, cross(y, z)) + cross(y, cross(z, x)) + cross(z, cross(x, y))
    add("cross Jacobi", "33", "|Σ| / (|x||y||z|) / eps", _norm(jac) / (nx * ny * nz) / EPS, quasi_ok)
    com = U.vee(U.hat(x) @ U.hat(y) - U.hat(y) @ U.hat(x))
    add("cross vs [hat x, hat y]", "14", "|Δ| / (|x||y|) / eps", _norm(cross(x, y) - com) / (nx * ny) / EPS, quasi_ok)

    # ---- derivative law at the identity (Eq. 25), 3 joints
    n = 3
    axis, point = U.random_unit(rng, (n, N)), rng.normal(size=(n, N, 3))
    thd, td = rng.normal(size=(n, N)), rng.normal(size=(n, N))
    ref = sum(
        np.concatenate([thd[j, :, None] * axis[j], thd[j, :, None] * np.cross(point[j], axis[j])], -1)
        + np.concatenate([np.zeros((N, 3)), td[j, :, None] * axis[j]], -1)
        for j in range(n)
    )

    def chain(e):
        joints = (FiniteScrew.from_screw(axis[j], point[j], e * thd[j], e * td[j]) for j in range(n))
        return triangle(*joints).vector

    h = 1e-6
    fd = (chain(h) - chain(-h)) / (2 * h)
    err = np.abs(fd - ref).max(-1)
    add("d/de (S1(e)△S2(e)△S3(e)) at 0 = Σ twists", "25", "max |Δ| (central difference, h = 1e-6)", err)

    # ---- twist_from_rate against differences of the pose (Eq. 3 backwards + Rodrigues)
    S_dot = rng.normal(size=(N, 6))
    hs = 1e-6 * (1 + _norm(Sa_safe))[:, None]
    dT = (U.quasi_to_matrix(Sa_safe + hs * S_dot) - U.quasi_to_matrix(Sa_safe - hs * S_dot)) / (2 * hs[..., None])
    with np.errstate(all="ignore"):  # S = 0 rows (the exact half-turns) are not measured
        fd = U.vee(dT @ U.rigid_inverse(U.quasi_to_matrix(Sa_safe)))
    xi = twist_from_rate(Sa_safe, S_dot)
    rel = np.where(quasi_ok, _norm(xi - fd) / _norm(fd), 0.0)
    add("twist_from_rate vs pose difference", "4-6, (c)", "|Δ| / |twist| (relative step 1e-6)", rel, quasi_ok)
    x6 = rng.normal(size=(N, 6))
    add("twist_from_rate(0, x) = x", "5-6", "max |Δ|", np.abs(twist_from_rate(np.zeros(6), x6) - x6).max(-1))
    n2 = 1 + np.sum(Sa_safe[:, :3] ** 2, -1) / 4  # 1 / cos^2(theta/2)
    back = rate_from_twist(Sa_safe, twist_from_rate(Sa_safe, S_dot))
    rel = _norm(back - S_dot) / _norm(S_dot) / (EPS * (1 + _norm(Sa_safe)))
    add("rate_from_twist(twist_from_rate(S_dot))", "(c)", "|Δ| / |S_dot| / (eps (1 + |S|))", rel, quasi_ok)
    back = twist_from_rate(Sa_safe, rate_from_twist(Sa_safe, x6))
    rel = _norm(back - x6) / _norm(x6)
    add("twist_from_rate(rate_from_twist(xi))", "(c)", "|Δ| / |xi|", rel, labels <= 1)
    add("twist_from_rate(rate_from_twist(xi)), scaled", "(c)", "|Δ| / |xi| / (eps n2)", rel / (EPS * n2), quasi_ok)
    # rate_from_twist against differences of the chart; not near pi, where
    # the chart itself is too ill-conditioned to difference.
    ok = labels <= 1
    S_r = np.where(ok[:, None], Sa, [1.0, 0, 0, 0, 0, 0])
    T0 = U.quasi_to_matrix(S_r)
    hr = (3e-5 / (1 + _norm(S_r)))[:, None]
    plus, minus = _expm_small(U.hat(hr * x6)) @ T0, _expm_small(U.hat(-hr * x6)) @ T0
    fd = (U.matrix_to_quasi(plus) - U.matrix_to_quasi(minus)) / (2 * hr)
    rel = _norm(rate_from_twist(S_r, x6) - fd) / _norm(fd)
    add("rate_from_twist vs chart difference", "(c)", "|Δ| / |rate| (relative step 3e-5)", rel, ok)

    # ---- exp / log / conversions
    xi = np.concatenate([pa.angle[:, None] * pa.axis, rng.normal(size=(N, 3))], -1)
    T_exp = U.expm_twist(xi)
    add("exp vs scipy expm(hat)", "(a)", "max |ΔT|", _mat_err(FiniteScrew.exp(xi).as_matrix(), T_exp))
    lg = a.log()
    # The displacement of the twist (w; v) for unit time, by its screw: angle |w|
    # about the axis through w x v / |w|^2, translation w.v / |w| along it.
    # (The tests use scipy's expm; here it would take 15 s per 1e5.)
    om, vv = lg[:, :3], lg[:, 3:]
    th = _norm(om)
    T_log = U.rodrigues(om, np.cross(om, vv) / th[:, None] ** 2, th, np.sum(om * vv, -1) / th)
    add("exp(log S) vs T(S), twist -> screw -> Rodrigues", "(a)", "max |ΔT|", _mat_err(T_log, Ta))
    err = np.abs(FiniteScrew.from_matrix(T_exp).log() - xi).max(-1)
    add("log(exp(xi)) vs xi (|w| < pi)", "(a)", "max |Δ|", err, labels != 3)
    add("|w| of log beyond pi", "(a)", "max(|w| - pi, 0) / eps", np.maximum(_norm(lg[:, :3]) - np.pi, 0) / EPS)
    add("as_matrix vs Rodrigues", "3, (a)", "max |ΔT|", _mat_err(a.as_matrix(), Ta))
    add("from_matrix -> as_matrix", "(a), (e)", "max |ΔT|", _mat_err(FiniteScrew.from_matrix(Ta).as_matrix(), Ta))
    fv = FiniteScrew.from_vector(Sa_safe)
    err = _mat_err(fv.as_matrix(), Ta) / (1e-16 + EPS * _norm(Sa_safe))
    add("from_vector(Eq. 3) -> as_matrix vs Rodrigues", "3", "max |ΔT| / (1e-16 + eps |S|)", err, quasi_ok)
    S_back, m = fv.vector_masked()
    add("from_vector -> vector", "3", "|ΔS| / |S|", rel_rows(S_back, Sa, quasi_ok & ~m), quasi_ok & ~m)
    S_a, m_a = a.vector_masked()
    add("from_screw -> vector vs Eq. 3", "3", "|ΔS| / |S|", rel_rows(S_a, Sa, quasi_ok & ~m_a), quasi_ok & ~m_a)
    mismatch = a.half_turn_mask() != (np.abs(np.cos(pa.angle / 2)) < HALF_TURN_TOL)
    add("half_turn_mask vs |cos θ/2| < HALF_TURN_TOL", "(e)", "mismatches (0/1 per case)", mismatch.astype(float))

    ax, pt, an, tr = a.screw_parameters()
    err = _mat_err(FiniteScrew.from_screw(ax, pt, an, tr).as_matrix(), Ta)
    add("screw_parameters -> from_screw", "3", "max |ΔT|", err)
    add("screw_parameters: |axis| - 1", "3", "abs", np.abs(_norm(ax) - 1))
    add("screw_parameters: point . axis", "3", "abs (closest point)", np.abs(np.sum(pt * ax, -1)))
    err = np.abs(pt - U.closest_point(pa.axis, pa.point)).max(-1)
    add("screw_parameters: point vs closest point (|θ| > 1e-6)", "3", "max |Δ|", err, np.abs(pa.angle) > 1e-6)
    add("screw_parameters: angle outside [0, pi]", "3", "0/1 per case", ((an < 0) | (an > np.pi)).astype(float))

    tw = rng.normal(size=(N, 6))
    X = Ta @ U.hat(tw) @ U.rigid_inverse(Ta)
    add("adjoint vs T hat(xi) T^-1", "(c)", "max |Δ|", np.abs(a.adjoint(tw) - U.vee(X)).max(-1))
    pts = rng.normal(size=(N, 3))
    ref = np.einsum("nij,nj->ni", Ta[:, :3, :3], pts) + Ta[:, :3, 3]
    add("apply vs T @ [x; 1]", "-", "max |Δ|", np.abs(a.apply(pts) - ref).max(-1))

    # ---- half-turns
    ph = U.random_params(rng, (N,), "half_turn")
    Th = U.rodrigues(*ph)
    prod = a.then(FiniteScrew.from_matrix(Th @ U.rigid_inverse(Ta)))
    add("a △ b landing on a half-turn vs Rodrigues", "(e)", "max |ΔT|", _mat_err(prod.as_matrix(), Th))
    near = ph._replace(angle=np.sign(ph.angle) * (np.pi - 1e-6))
    ref = U.eq3(near.angle, near.translation, near.axis, near.point)
    S_near = FiniteScrew.from_matrix(U.rodrigues(*near)).vector
    add("vector 1e-6 from pi vs Eq. 3, via from_matrix", "3, (e)", "|ΔS| / |S|", _norm(S_near - ref) / _norm(ref))
    return rec.rows


def precision_sweep(seed: int, n: int = 2000) -> list[dict]:
    """docs/conventions.md, Half-turns: pose error of a product approaching a half-turn, through
    the homogeneous ``then`` and through Eq. 13 in plain quasi-vectors."""
    rng = np.random.default_rng(seed + 1)
    out = []
    for gap in (1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 1e-14, 0.0):
        s, r1, r2 = U.random_unit(rng, (n,)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
        th1 = rng.uniform(0.3, 2.5, n)
        th2 = np.pi - gap - th1
        t1, t2 = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        T_ref = U.rodrigues(s, r2, th2, t2) @ U.rodrigues(s, r1, th1, t1)
        ours = FiniteScrew.from_screw(s, r1, th1, t1).then(FiniteScrew.from_screw(s, r2, th2, t2)).as_matrix()
        with np.errstate(all="ignore"):
            T13 = U.quasi_to_matrix(U.eq13(th1, t1, s, r1, th2, t2, s, r2))
        e13 = _mat_err(T13, T_ref)
        out.append(
            {
                "pi_minus_theta": gap,
                "homogeneous": float(_mat_err(ours, T_ref).max()),
                "eq13_quasi_vector": float(e13.max()) if np.all(np.isfinite(e13)) else None,
                "bound_4eps_over_gap": (4 * EPS / gap) if gap else None,
            }
        )
    return out


# --------------------------------------------------------------------- output


def _environment(cases: int, seed: int, seconds: float) -> dict:
    import scipy

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "finite_screw": finite_screw.__version__,
        "platform": platform.platform(),
        "seed": seed,
        "cases": cases,
        "regime_mix": MIX,
        "date_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "runtime_s": round(seconds, 1),
    }


def _fmt(x) -> str:
    if x is None:
        return "-"
    return "0" if x == 0 else f"{x:.2g}"


def _markdown(env: dict, rows: list[dict], sweep: list[dict]) -> str:
    lines = [
        "# Core residuals",
        "",
        "Worst residual of each property of the finite-screw core over random cases",
        "(`python -m finite_screw.validation.core_residuals`). References are independent of the",
        "code: Rodrigues' formula, scipy's `expm` and quaternions, the paper's Eq. 3/13/14",
        "in its own symbols, finite differences. `eps` = 2.2e-16.",
        "",
        "| property | Eq. | measure | cases | worst | " + " | ".join(MIX) + " |",
        "|---|---|---|---:|---:|" + "---:|" * len(MIX),
    ]
    cell = lambda text: str(text).replace("|", "\\|")  # noqa: E731 - a literal bar would end the cell
    for r in rows:
        by = " | ".join(_fmt(r["worst_by_regime"][k]) for k in MIX)
        name, eq, what = cell(r["property"]), r["equation"], cell(r["measure"])
        lines.append(f"| {name} | {eq} | {what} | {r['cases']} | {_fmt(r['worst'])} | {by} |")
    lines += [
        "",
        "## Products approaching a half-turn (docs/conventions.md, Half-turns and the homogeneous form)",
        "",
        "Two screws about parallel axes with angles summing to pi - gap; max |ΔT| vs",
        "Rodrigues over 2000 cases each.",
        "",
        "| pi - theta | homogeneous `then` | Eq. 13 in quasi-vectors | 4 eps / (pi - theta) |",
        "|---:|---:|---:|---:|",
    ]
    for s in sweep:
        lines.append(
            f"| {_fmt(s['pi_minus_theta'])} | {_fmt(s['homogeneous'])} | "
            f"{_fmt(s['eq13_quasi_vector']) if s['eq13_quasi_vector'] is not None else 'inf / nan'} | "
            f"{_fmt(s['bound_4eps_over_gap'])} |"
        )
    lines += ["", "## Reading the table", ""] + NOTES
    lines += ["", "## Environment", ""] + [f"- {k}: {v}" for k, v in env.items()] + [""]
    return "\n".join(lines)


NOTES = [
    "- Quasi-vector rows skip exact half-turns (`-`); `vector` rows also skip the entries",
    "  `half_turn_mask` flags (within ~2e-8 rad of pi).",
    "- `n2 = 1 + |a|^2/4 = 1/cos^2(θ/2)` and `|S| ~ 4/(pi - θ)` are the conditioning of the",
    "  quasi-vector chart near a half-turn (docs/conventions.md, Half-turns and the homogeneous form): rows divided by `eps n2` or",
    "  `eps |S|` are O(1) when the code is as exact as the chart allows. Rounding the rate",
    "  of a unit twist alone moves the twist by `~eps n2` (checked in exact arithmetic).",
    "- Finite-difference rows (Eq. 25, twist_from_rate, rate_from_twist) are bounded by the",
    "  difference's own truncation and rounding, not by the code.",
    "- `screw_parameters -> from_screw` near the identity: rotations with `|a| <= 1e-12`",
    "  are reported as pure translations (`_PURE_TRANSLATION`), a pose error of `|θ| |r|`.",
    "  The closest axis point is only compared for `|θ| > 1e-6`: at smaller angles the",
    "  axis is ill-determined (error ~ eps |b| / |a|).",
    "- `|w| of log beyond pi`: the norm of the rotation vector rounds a few ulps past pi at",
    "  exact half-turns.",
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=100000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("results"))
    args = ap.parse_args(argv)
    if args.cases < len(MIX):
        ap.error(f"--cases must be at least {len(MIX)}")
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = measure(args.cases, args.seed)
    sweep = precision_sweep(args.seed)
    env = _environment(args.cases, args.seed, time.perf_counter() - t0)
    payload = {"environment": env, "properties": rows, "half_turn_precision": sweep}
    write_text_atomic(args.out / "core_residuals.json", json.dumps(payload, indent=2) + "\n")
    write_text_atomic(args.out / "core_residuals.md", _markdown(env, rows, sweep))
    print(_markdown(env, rows, sweep))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
