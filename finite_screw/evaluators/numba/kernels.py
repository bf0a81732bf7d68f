"""The compiled FK and Jacobian kernels: one configuration in registers, and
lane blocks of ``LANES`` configurations stored lane-last (SIMD), over a
packed model array (``layout``). The math is the numpy reference's
(``finite_screw/evaluators/numpy/first_order.py``); the shortcuts that
change no value beyond rounding are listed in ``evaluator``'s docstring.
"""

from __future__ import annotations

import numpy as np
from numba import float64, int64

from ...model import FIXED
from .algebra import _expressed, _joint_product, _moved, _normalize, _pose, _product, _times_M
from .intrinsics import _store_fence, _stream_store
from .joints import _basis_twist, _is_one_dof, _multi_dof_h, _n_velocities, _one_dof, _one_dof_axis, _one_dof_lanes
from .layout import (_BLOCKS, _COL, _FRAME_MAJOR, _H_POLY, _H_REF, _K, _M, _MULT, _NODE, _NONFINITE, _NS,
                     _OFFSET, _OK, _PARENT, _POSE, _QI, _ROW, _SC, _SLOT, _STREAM, _VI, _XI, _KIND, LANES,
                     _jit, _jit_block, _kernel, _row, _unpack)

# ---------------------------------------------------------------------- one configuration, in registers


@_jit
def _scratch_one(N, L):
    """One configuration's screws (N rows and the identity, row N) and, in
    the rows after, each plan row's ``(cos, 2 sin)``: one allocation."""
    H = np.empty((N + 1 + L, 8))
    H[N, :] = 0.0
    H[N, 0] = 1.0
    return H, H[N + 1:]


@_jit
def _chain_one(q, plan, P, H, CS, poly):
    """``h_chain`` of every plan node for one configuration ``q (nq,)`` into
    the rows of H the plan names (not renormalised: ``evaluator``'s docstring); a
    status code. The same helpers in the same order as ``_chain_block``,
    hence the same bits."""
    for k in range(q.shape[0]):
        if not abs(q[k]) < np.inf:
            return _NONFINITE
    status = _OK
    # The joints' (cos, 2 sin) first: independent of each other, they then
    # stay off the chain's critical path (the products along the tree).
    for r in range(plan.shape[0]):
        i, kind = int(plan[r, _NODE]), int(plan[r, _KIND])
        if _is_one_dof(kind):
            x = P[i, _MULT] * q[int(plan[r, _QI])] + P[i, _OFFSET]
            CS[r, 0], CS[r, 1] = _one_dof(kind, x, poly)
    for r in range(plan.shape[0]):
        i, p, kind, k = int(plan[r, _NODE]), int(plan[r, _PARENT]), int(plan[r, _KIND]), int(plan[r, _QI])
        if kind == FIXED:  # identity △ parent = parent: kept in the parent's row
            continue
        if _is_one_dof(kind):
            xi = _one_dof_axis(kind, _row(P, i, _XI, 6))
            h = _joint_product(CS[r, 0], CS[r, 1], xi, _row(H, p, 0, 8))
        else:
            hj, st = _multi_dof_h(q, k, P, i, kind, poly)
            status = max(status, st)
            h = _product(hj, _row(H, p, 0, 8))
        H[i, 0], H[i, 1], H[i, 2], H[i, 3], H[i, 4], H[i, 5], H[i, 6], H[i, 7] = h
    return status


@_jit
def _write_one(P, plan, H, out):
    """One configuration's poses into ``out (K, 4, 4)``, plan slot by slot;
    nodes below fixed joints share a row: ``T(h)`` once for them all."""
    last = -1
    R, t = _pose((1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    for r in range(plan.shape[0]):
        s = int(plan[r, _SLOT])
        if s < 0:
            continue
        row = int(plan[r, _ROW])
        if row != last:
            R, t = _pose(_row(H, row, 0, 8))
            last = row
        Rf, p = _times_M(R, t, _row(P, int(plan[r, _NODE]), _M, 12))
        out[s, 0, 0], out[s, 0, 1], out[s, 0, 2], out[s, 0, 3] = Rf[0], Rf[1], Rf[2], p[0]
        out[s, 1, 0], out[s, 1, 1], out[s, 1, 2], out[s, 1, 3] = Rf[3], Rf[4], Rf[5], p[1]
        out[s, 2, 0], out[s, 2, 1], out[s, 2, 2], out[s, 2, 3] = Rf[6], Rf[7], Rf[8], p[2]
        out[s, 3, 0], out[s, 3, 1], out[s, 3, 2], out[s, 3, 3] = 0.0, 0.0, 0.0, 1.0


@_jit
def _set_column(out, v, col):
    """``out[:, v] = col`` for a 6-tuple, unrolled: a tuple indexed by a loop
    variable compiles to a copy into memory per access (it measured 1.6x on
    the one-configuration Jacobian)."""
    out[0, v], out[1, v], out[2, v], out[3, v], out[4, v], out[5, v] = col


@_jit
def _jacobian_path_one(q, P, plan, ref, poly, out, pose):
    """One configuration's Jacobian ``out (6, nv)`` of the plan's last node in
    one pass, in registers: a Jacobian's plan is the frame's path to the
    root (``make_plan`` of one node), so each row's parent is the chain so
    far, ``h``. Each column is written in world (the derivative law:
    ``mult Ad_{h_chain(parent)} xi``), then all are expressed in ``ref``
    once the frame's pose is known; that pose goes into ``pose (4, 4)``
    unless ``pose`` is empty (``(0, n)``). No scratch: nothing to allocate.
    A status code."""
    for k in range(q.shape[0]):
        if not abs(q[k]) < np.inf:
            return _NONFINITE
    status = _OK
    out[:, :] = 0.0
    h = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for r in range(plan.shape[0]):
        i, kind, k, v = int(plan[r, _NODE]), int(plan[r, _KIND]), int(plan[r, _QI]), int(plan[r, _VI])
        if kind == FIXED:  # identity △ parent = parent
            continue
        if _is_one_dof(kind):
            xi = _row(P, i, _XI, 6)
            m = P[i, _MULT]
            c, s2 = _one_dof(kind, m * q[k] + P[i, _OFFSET], poly)
            h_next = _joint_product(c, s2, _one_dof_axis(kind, xi), h)
            if v >= 0:
                R, t = _pose(h)
                tw = _moved(R, t, xi)
                # += : a mimic leader collects its followers (unrolled: see _set_column)
                out[0, v] += m * tw[3]
                out[1, v] += m * tw[4]
                out[2, v] += m * tw[5]
                out[3, v] += m * tw[0]
                out[4, v] += m * tw[1]
                out[5, v] += m * tw[2]
            h = h_next
            continue
        hj, st = _multi_dof_h(q, k, P, i, kind, poly)
        status = max(status, st)
        h = _product(hj, h)
        R, t = _pose(_normalize(_product(_row(P, i, _K, 8), h)))
        for j in range(_n_velocities(kind)):
            _set_column(out, v + j, _expressed(0, R, R, _basis_twist(kind, j, R, t)))
    if ref == 0 and pose.shape[0] == 0:
        return status
    R, t = _pose(h)
    Rf, pf = _times_M(R, t, _row(P, int(plan[plan.shape[0] - 1, _NODE]), _M, 12))
    if pose.shape[0] != 0:
        _write_matrix(pose, Rf, pf)
    if ref != 0:
        for v in range(out.shape[1]):
            _set_column(out, v, _expressed(ref, Rf, pf, (out[3, v], out[4, v], out[5, v],
                                                         out[0, v], out[1, v], out[2, v])))
    return status


@_jit
def _write_matrix(T, R, p):
    """``T (4, 4) = [R p; 0 0 0 1]`` (``R`` a row-major 9-tuple)."""
    T[0, 0], T[0, 1], T[0, 2], T[0, 3] = R[0], R[1], R[2], p[0]
    T[1, 0], T[1, 1], T[1, 2], T[1, 3] = R[3], R[4], R[5], p[1]
    T[2, 0], T[2, 1], T[2, 2], T[2, 3] = R[6], R[7], R[8], p[2]
    T[3, 0], T[3, 1], T[3, 2], T[3, 3] = 0.0, 0.0, 0.0, 1.0


# ---------------------------------------------------------------------- lanes of a block
# A block's scratch is lane-last: screw component k of node i in lane b is
# H[i, k LANES + b]; row e of S is S[e LANES + b]. A loop over the lanes
# indexes one node's row (a 1-D view) at a constant plus the lane, so LLVM
# sees rows at constant distances, no aliasing, and vectorizes it.


@_jit
def _lane(Hi, b):
    L = LANES
    return (Hi[b], Hi[L + b], Hi[2 * L + b], Hi[3 * L + b], Hi[4 * L + b], Hi[5 * L + b], Hi[6 * L + b],
            Hi[7 * L + b])


@_jit
def _set_lane(Hi, b, h):
    L = LANES
    Hi[b], Hi[L + b], Hi[2 * L + b], Hi[3 * L + b], Hi[4 * L + b], Hi[5 * L + b], Hi[6 * L + b], Hi[7 * L + b] = h


@_jit
def _set_pose(S, row, b, R, p, L):
    """Rows row .. row+11 of S (rows of L values): the 3x4 block [R p],
    row-major (row a constant)."""
    o = row * L
    S[o + b], S[o + L + b], S[o + 2 * L + b], S[o + 3 * L + b] = R[0], R[1], R[2], p[0]
    S[o + 4 * L + b], S[o + 5 * L + b], S[o + 6 * L + b], S[o + 7 * L + b] = R[3], R[4], R[5], p[1]
    S[o + 8 * L + b], S[o + 9 * L + b], S[o + 10 * L + b], S[o + 11 * L + b] = R[6], R[7], R[8], p[2]


@_jit
def _get_pose(S, row, b):
    L = LANES
    o = row * L
    R = (S[o + b], S[o + L + b], S[o + 2 * L + b], S[o + 4 * L + b], S[o + 5 * L + b], S[o + 6 * L + b],
         S[o + 8 * L + b], S[o + 9 * L + b], S[o + 10 * L + b])
    return R, (S[o + 3 * L + b], S[o + 7 * L + b], S[o + 11 * L + b])


@_jit
def _scratch_block(N):
    """A block's screws (N nodes and the identity, row N, lane-last), its
    scratch rows S and its q, lane-last (zeros: lanes past a short last
    block stay finite)."""
    H = np.empty((N + 1, 8 * LANES))
    for b in range(LANES):
        _set_lane(H[N], b, (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    return H, np.empty(_NS * LANES)


@_jit_block
def _multi_dof_lanes(Q, b0, nb, i, p, kind, k, P, H, poly):
    """A multi-DoF joint, one lane at a time (rare joints, not vectorized):
    ``h_chain = K G(q) K^-1 △ h_chain[parent]``. Returns a status code."""
    status = _OK
    for b in range(nb):
        h, s = _multi_dof_h(Q[b0 + b], k, P, i, kind, poly)
        status = max(status, s)
        _set_lane(H[i], b, _product(h, _lane(H[p], b)))
    return status


@_jit_block
def _chain_block(Q, b0, nb, plan, P, H, S, Qt, poly):
    """``h_chain`` of every plan node for configurations ``b0 .. b0+nb-1``
    (the numpy ``chain``): ``h_joint △ h_chain[parent]``, NOT renormalised
    (``evaluator``'s docstring: the norm is multiplicative, and ``_pose`` divides by
    it), into the rows of H the plan names (row N: the identity). Returns a
    status code."""
    nq = Q.shape[1]
    bad = 0
    for b in range(nb):  # the block's q, lane-last (contiguous loads below)
        for k in range(nq):
            Qt[k * LANES + b] = Q[b0 + b, k]
    for j in range(nq * LANES):
        bad += 0 if abs(Qt[j]) < np.inf else 1  # NaN fails the test too
    status = _NONFINITE if bad else _OK
    x = S[(_SC + 2) * LANES:(_SC + 3) * LANES]
    for r in range(plan.shape[0]):
        i, p, kind, k = int(plan[r, _NODE]), int(plan[r, _PARENT]), int(plan[r, _KIND]), int(plan[r, _QI])
        if kind == FIXED:  # identity △ parent = parent: kept in the parent's row
            continue
        Hi, Hp = H[i], H[p]
        if _is_one_dof(kind):
            m, off = P[i, _MULT], P[i, _OFFSET]
            xi = _one_dof_axis(kind, _row(P, i, _XI, 6))
            qk = Qt[k * LANES:(k + 1) * LANES]
            for b in range(nb):  # the joint value (a mimic follower maps its leader's)
                x[b] = m * qk[b] + off
            _one_dof_lanes(kind, x, nb, S, poly)
            for b in range(nb):
                c, s2 = S[_SC * LANES + b], S[(_SC + 1) * LANES + b]
                _set_lane(Hi, b, _joint_product(c, s2, xi, _lane(Hp, b)))
        else:
            status = max(status, _multi_dof_lanes(Q, b0, nb, i, p, kind, k, P, H, poly))
    return status


# ---------------------------------------------------------------------- FK and Jacobian of a range
# A block's FK poses T are lane-last too, in rows of _T_ROW values: LANES
# and one cache line more. The write loops read one configuration's poses,
# 12 values per frame, one from each row; at rows of LANES doubles (256
# bytes) those fall in a quarter of the sets of a 32 KiB 8-way L1 (128
# lines), so from 11 frames up (allegro_right's 21, talos_reduced's 60)
# each configuration evicted the next one's lines. 320 bytes spread them
# over all sets (allegro_right, batch 1e4: the write loop 1.5x, the FK
# call 1.3x faster).
_T_ROW = LANES + 8



@_jit
def _write_rows(flat, T, b0, nb, K, step_b, step_k):
    """A block's poses (lane-last in ``T``, rows of ``_T_ROW``) into ``out``'s rows: the 4x4
    matrix of configuration ``b``, slot ``k`` at ``flat[b * step_b + k *
    step_k]`` (``(K * 16, 16)`` batch-major, ``(16, B * 16)`` frame-major),
    in the order of ``out``'s memory (``evaluator``'s docstring, Output layout)."""
    if step_b < step_k:
        for slot in range(K):
            for b in range(nb):
                _write_pose(flat, (b0 + b) * step_b + slot * step_k, T, slot * 12 * _T_ROW + b)
    else:
        for b in range(nb):
            for slot in range(K):
                _write_pose(flat, (b0 + b) * step_b + slot * step_k, T, slot * 12 * _T_ROW + b)


@_jit
def _write_pose(flat, o, T, t):
    for e in range(12):
        flat[o + e] = T[t + e * _T_ROW]
    flat[o + 12], flat[o + 13], flat[o + 14], flat[o + 15] = 0.0, 0.0, 0.0, 1.0


@_jit
def _write_rows_streaming(flat, T, b0, nb, K, step_b, step_k):
    """``_write_rows`` with streaming stores (whole cache lines: each 4x4
    matrix is 16 contiguous doubles, two lines). A second loop on purpose:
    one loop testing a flag per store ran several times slower."""
    if step_b < step_k:
        for slot in range(K):
            for b in range(nb):
                _stream_pose(flat, (b0 + b) * step_b + slot * step_k, T, slot * 12 * _T_ROW + b)
    else:
        for b in range(nb):
            for slot in range(K):
                _stream_pose(flat, (b0 + b) * step_b + slot * step_k, T, slot * 12 * _T_ROW + b)


@_jit
def _stream_pose(flat, o, T, t):
    for e in range(12):
        _stream_store(flat, o + e, T[t + e * _T_ROW])
    _stream_store(flat, o + 12, 0.0)
    _stream_store(flat, o + 13, 0.0)
    _stream_store(flat, o + 14, 0.0)
    _stream_store(flat, o + 15, 1.0)


@_jit_block
def _fk_range(Q, start, stop, m, out, mode):
    """FK of configurations ``start .. stop-1`` into ``out (B, K, 4, 4)``: in
    lane blocks if ``mode & _BLOCKS`` (with streaming stores if ``mode &
    _STREAM``), else one configuration at a time, in registers. A status code."""
    P, plan = _unpack(m)
    N, L, poly = P.shape[0], plan.shape[0], m[0, _H_POLY] != 0.0
    status = _OK
    frame_major = (mode & _FRAME_MAJOR) != 0
    if (mode & _BLOCKS) == 0:
        H1, CS = _scratch_one(N, L)
        for b in range(start, stop):
            st = _chain_one(Q[b], plan, P, H1, CS, poly)
            status = max(status, st)
            if st != _NONFINITE:
                if frame_major:
                    _write_one(P, plan, H1, out[:, b])
                else:
                    _write_one(P, plan, H1, out[b])
        return status
    stream = (mode & _STREAM) != 0
    K = out.shape[0] if frame_major else out.shape[1]
    step_b, step_k = (16, out.shape[1] * 16) if frame_major else (K * 16, 16)
    T = np.empty(K * 12 * _T_ROW)  # a block's poses, lane-last
    flat = out.reshape(out.size)
    H, S = _scratch_block(N)
    Qt = np.zeros(Q.shape[1] * LANES)
    for b0 in range(start, stop, LANES):
        nb = min(LANES, stop - b0)
        status = max(status, _chain_block(Q, b0, nb, plan, P, H, S, Qt, poly))
        for r in range(L):
            slot = int(plan[r, _SLOT])
            if slot < 0:
                continue
            Mi = _row(P, int(plan[r, _NODE]), _M, 12)
            row, Ts = int(plan[r, _ROW]), T[slot * 12 * _T_ROW:(slot + 1) * 12 * _T_ROW]
            if row == N:  # below the root's fixed joints: T(identity) @ M = M, exactly
                for b in range(nb):
                    _set_pose(Ts, 0, b, Mi[0:3] + Mi[4:7] + Mi[8:11], (Mi[3], Mi[7], Mi[11]), _T_ROW)
                continue
            Hi = H[row]
            for b in range(nb):  # T_world_i = T(h_chain) @ M_i
                R, p = _pose(_lane(Hi, b))
                Rf, pf = _times_M(R, p, Mi)
                _set_pose(Ts, 0, b, Rf, pf, _T_ROW)
        if stream:
            _write_rows_streaming(flat, T, b0, nb, K, step_b, step_k)
        else:
            _write_rows(flat, T, b0, nb, K, step_b, step_k)
    if stream:
        _store_fence()
    return status


@_jit_block
def _multi_dof_columns(b0, nb, i, kind, v, ref, P, H, S, out):
    """Columns v.. of a multi-DoF joint, one lane at a time (rare): its local
    basis moved by the motion frame's pose ``T(K △ h_chain)``."""
    Kh = _row(P, i, _K, 8)
    Hi = H[i]
    for b in range(nb):
        R, t = _pose(_normalize(_product(Kh, _lane(Hi, b))))
        Rf, pf = _get_pose(S, _POSE, b)
        for j in range(_n_velocities(kind)):
            _set_column(out[b0 + b], v + j, _expressed(ref, Rf, pf, _basis_twist(kind, j, R, t)))


@_jit_block
def _jacobian_range(Q, start, stop, m, out, mode, pose):
    """Jacobian of the plan's last node for configurations ``start .. stop-1``
    into ``out (B, 6, nv)``, and the node's pose into ``pose (B, 4, 4)``
    unless ``pose`` is empty (``out[:0]``): the reference needs it anyway.
    In lane blocks if ``mode & _BLOCKS``; a status code."""
    P, plan = _unpack(m)
    N, L, poly, ref = P.shape[0], plan.shape[0], m[0, _H_POLY] != 0.0, int(m[0, _H_REF])
    status = _OK
    with_pose = pose.shape[0] != 0
    if (mode & _BLOCKS) == 0:
        for b in range(start, stop):
            status = max(status, _jacobian_path_one(Q[b], P, plan, ref, poly, out[b],
                                                    pose[b] if with_pose else out[b, :0]))
        return status
    H, S = _scratch_block(N)
    Qt = np.zeros(Q.shape[1] * LANES)
    f = int(plan[L - 1, _NODE])
    Mf = _row(P, f, _M, 12)
    for b0 in range(start, stop, LANES):
        nb = min(LANES, stop - b0)
        status = max(status, _chain_block(Q, b0, nb, plan, P, H, S, Qt, poly))
        Hf = H[int(plan[L - 1, _ROW])]
        for b in range(nb):  # the frame's pose, for the reference
            R, p = _pose(_lane(Hf, b))
            Rf, pf = _times_M(R, p, Mf)
            _set_pose(S, _POSE, b, Rf, pf, LANES)
        if with_pose:
            for b in range(nb):
                Rf, pf = _get_pose(S, _POSE, b)
                _write_matrix(pose[b0 + b], Rf, pf)
        out[b0:b0 + nb] = 0.0
        for r in range(L):
            i, p, kind, v = int(plan[r, _NODE]), int(plan[r, _PARENT]), int(plan[r, _KIND]), int(plan[r, _VI])
            if v < 0 or kind == FIXED:
                continue
            if not _is_one_dof(kind):
                _multi_dof_columns(b0, nb, i, kind, v, ref, P, H, S, out)
                continue
            Hp = H[p]  # the identity's row at the root
            mu = P[i, _MULT]
            xi = _row(P, i, _XI, 6)
            for b in range(nb):
                # The derivative law: Ad_{h_chain(parent)} xi, times the mimic multiplier.
                R, t = _pose(_lane(Hp, b))
                tw = _moved(R, t, xi)
                tw = (mu * tw[0], mu * tw[1], mu * tw[2], mu * tw[3], mu * tw[4], mu * tw[5])
                Rf, pf = _get_pose(S, _POSE, b)
                c0, c1, c2, c3, c4, c5 = _expressed(ref, Rf, pf, tw)  # unpacked: see _set_column
                o = _COL * LANES + b
                S[o], S[o + LANES], S[o + 2 * LANES] = c0, c1, c2
                S[o + 3 * LANES], S[o + 4 * LANES], S[o + 5 * LANES] = c3, c4, c5
            for b in range(nb):  # += : a mimic leader collects its followers
                for e in range(6):
                    out[b0 + b, e, v] += S[(_COL + e) * LANES + b]
    return status


# ---------------------------------------------------------------------- entry points
# One signature each (compiled once, when this module is first imported, and
# cached on disk): q of any layout, the rest C-contiguous float64 arrays,
# which the evaluator below guarantees.

_Q, _MODEL = float64[:, :], float64[:, ::1]  # q: any layout
_OUT_FK, _OUT_J = float64[:, :, :, ::1], float64[:, :, ::1]


@_kernel(int64(float64[:], _MODEL, float64[:, :, ::1]), nogil=False)  # q: any stride
def _fk_one(q, m, out):
    """One configuration ``q (nq,)`` -> ``out (K, 4, 4)``; a status code. The
    lean path: three arguments (each costs the dispatcher time to type)."""
    P, plan = _unpack(m)
    H, CS = _scratch_one(P.shape[0], plan.shape[0])
    status = _chain_one(q, plan, P, H, CS, m[0, _H_POLY] != 0.0)
    if status != _NONFINITE:
        _write_one(P, plan, H, out)
    return status


@_kernel(int64(float64[:], _MODEL, float64[:, ::1]), nogil=False)
def _jacobian_one(q, m, out):
    """One configuration's Jacobian ``out (6, nv)``; a status code."""
    P, plan = _unpack(m)
    return _jacobian_path_one(q, P, plan, int(m[0, _H_REF]), m[0, _H_POLY] != 0.0, out, out[:0])


@_kernel(int64(_Q, _MODEL, _OUT_FK, int64))
def _fk_serial(Q, m, out, mode):
    """``Q (B, nq)`` -> ``out (B, K, 4, 4)`` (``mode & _FRAME_MAJOR``: ``out
    (K, B, 4, 4)``) on the calling thread; a status code."""
    return _fk_range(Q, 0, Q.shape[0], m, out, mode)


@_kernel(int64(_Q, int64, int64, _MODEL, _OUT_FK, int64))
def _fk_part(Q, start, stop, m, out, mode):
    """``_fk_serial`` of configurations ``start .. stop-1`` only (``_fk_split``'s chunks)."""
    return _fk_range(Q, start, stop, m, out, mode)


@_kernel(int64(_Q, _MODEL, _OUT_J, int64))
def _jacobian_serial(Q, m, out, mode):
    """``Q (B, nq)`` -> ``out (B, 6, nv)`` on the calling thread; a status code."""
    return _jacobian_range(Q, 0, Q.shape[0], m, out, mode, out[:0])


@_kernel(int64(_Q, _MODEL, _OUT_J, float64[:, :, ::1], int64))
def _jacobian_pose_serial(Q, m, out, pose, mode):
    """``_jacobian_serial``, and the frame's pose into ``pose (B, 4, 4)``."""
    return _jacobian_range(Q, 0, Q.shape[0], m, out, mode, pose)


# The same two kernels as C callbacks, for the C call path of the lean calls
# (``_fastcall.c``): ``status = kernel(q, B, m, out)`` on raw pointers, every


def _call(kernel, q, *args):
    """``kernel(q, *args)``; a read-only ``q`` (a broadcast view, a model's
    read-only array) is copied first: the kernels are compiled for writeable
    arrays only (one signature each), and a copy costs nothing on the common path."""
    try:
        return kernel(q, *args)
    except TypeError:
        if q.flags.writeable:
            raise
        return kernel(q.copy(), *args)
