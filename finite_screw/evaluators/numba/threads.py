"""A large FK batch on several threads: the calling thread and helper
threads (``finite_screw.settings.threads()`` in all; ``NumbaEvaluator(model,
threads=False)``: the caller alone) take chunks of whole lane blocks in
turn, each a call of the serial kernel on its rows, so the bits are the
serial call's. Plain Python threads, not numba's: an idle helper sleeps
(OpenMP's threads spin), and a descheduled thread holds the call up by a
small chunk, not by half the batch. The core benchmark's "large batch on
several threads" row measures it.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

from ...settings import threads
from .kernels import _call, _fk_part, _fk_serial
from .layout import _OK, LANES

#: FK results of at least this many bytes are split between threads (panda:
#: B >= about 5000; below it the split did not pay in the core benchmark) ...
SPLIT_MIN_BYTES = 8 * 2**20
#: ... which take chunks of at least this many configurations in turn (a
#: multiple of LANES: each chunk's lane blocks are the serial call's, hence its bits).
SPLIT_CHUNK = 8 * LANES

_helpers = None  # (pid, thread count, ThreadPoolExecutor or None, its threads): made on first use, again
_helpers_lock = threading.Lock()  # in a forked child or when the thread setting changes


def _helper_pool():
    """``(pool, n)``: the n helper threads (``settings.threads() - 1``; no pool
    for one thread). Idle helpers block on a queue, never spin."""
    global _helpers
    pid, total = os.getpid(), threads()
    if _helpers is None or _helpers[:2] != (pid, total):  # a fork leaves the parent's threads behind
        with _helpers_lock:
            if _helpers is None or _helpers[:2] != (pid, total):
                # A pool made for another thread count is dropped, not shut down: a call
                # running on it may still submit its chunks (its idle threads just block).
                n = total - 1
                _helpers = (pid, total,
                            ThreadPoolExecutor(n, thread_name_prefix="finite-screw-fk") if n > 0 else None, n)
    return _helpers[2:]


def _fk_split(Q, m, out, mode):
    """``_fk_serial(Q, m, out, mode)``, the same bits, computed
    by the calling thread and the helpers together. Each thread takes the
    next chunk until none is left: a share of what remains (``1 / (2
    threads)`` of it, at least ``SPLIT_CHUNK`` configurations, whole lane
    blocks), so chunks shrink towards the end and a descheduled thread holds
    the call up by a small chunk, not by half the batch. A helper
    that has not started when the caller runs out of chunks (busy with
    another call) is cancelled; one that has is waited for. Returns the worst
    status of any chunk; an exception in any thread is raised here."""
    pool, n = _helper_pool()
    if pool is None:
        return _call(_fk_serial, Q, m, out, mode)
    if not Q.flags.writeable:  # see _call: one copy for all chunks
        Q = Q.copy()
    B, share = Q.shape[0], 2 * (n + 1) * LANES
    taken = [0]  # configurations handed out so far
    lock = threading.Lock()

    def chunks():
        status = _OK
        while True:
            with lock:
                start = taken[0]
                stop = taken[0] = min(B, start + max(SPLIT_CHUNK, -(-(B - start) // share) * LANES))
            if start >= B:
                return status
            status = max(status, _fk_part(Q, start, stop, m, out, mode))

    helpers = [pool.submit(chunks) for _ in range(n)]
    status = _OK
    try:
        status = chunks()
    finally:
        with lock:  # after an exception here (an interrupt): no helper starts another chunk
            taken[0] = B
        for helper in helpers:
            if not helper.cancel():
                status = max(status, helper.result())
    return status

