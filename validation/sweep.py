"""Run one function over many tasks: in this process, in N worker processes, or on Dask.

:func:`run_tasks` is how the harness runs its robots (``fn`` is
``harness.compare_robot``, one task per robot). The three ways give the same
outcomes in the same (task) order, because each task is self-contained: it
carries its seed, its systems (as strings, resolved by the worker) and its
model path.

- ``jobs=0``: serially, in this process (no isolation: a segfault in a peer
  ends the run; what tests and ``assert_agrees`` use).
- ``jobs=N >= 1``: ``N`` worker processes (``spawn``), one task at a time
  each. A worker that dies (a peer's segfault, an abort, the OOM killer)
  becomes ``on_crash(task, why)``, a recorded failure, and a fresh worker
  takes the next task: an unknown crash never ends the sweep.
- ``scheduler="tcp://host:8786"``: an existing Dask distributed cluster
  (``pip install 'finite-screw[dask]'``). finite-screw and the peers (and any
  ``module:Class`` adapter) must be installed on its workers. A task whose
  worker dies is retried by Dask and then raises ``KilledWorker``: recorded
  through ``on_crash`` like any other exception of the task.

Progress advances as tasks finish, in whatever order: a tqdm bar on a terminal,
one stderr line per finished task otherwise (a log of ``make validate``).
"""

from __future__ import annotations

import multiprocessing as mp
import sys
import time
import traceback
from multiprocessing.connection import wait

__all__ = ["run_tasks"]


class _Lines:
    """Progress for a log (no terminal, or no tqdm): one stderr line per finished task."""

    def __init__(self, total: int):
        self.total, self.n, self.label = total, 0, ""

    def set_postfix_str(self, label: str) -> None:
        self.label = label

    def update(self) -> None:
        self.n += 1
        print(f"[{self.n}/{self.total}] {self.label} done", file=sys.stderr, flush=True)

    def close(self) -> None:
        pass


def _progress_bar(total: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return _Lines(total)
    return tqdm(total=total, unit="robot") if sys.stderr.isatty() else _Lines(total)


def run_tasks(tasks, fn, on_crash, *, jobs: int = 0, scheduler: str | None = None,
              progress: bool = False, timeout: float | None = None) -> list:
    """``[fn(t) for t in tasks]``, possibly in parallel; a crash gives ``on_crash(t, why)``.

    ``timeout`` (worker processes only): seconds one task may run, counted from
    when it is handed to a worker (a fresh worker's imports included); a worker
    past it is killed, the task recorded through ``on_crash``, and a fresh
    worker takes the next task.
    """
    tasks = list(tasks)
    if jobs < 0:
        raise ValueError(f"jobs must be >= 0, got {jobs}")
    bar = _progress_bar(len(tasks), progress)

    def done(task):
        if bar is not None:
            bar.set_postfix_str(getattr(task, "robot", ""))
            bar.update()

    try:
        if scheduler:
            return _dask(tasks, fn, on_crash, scheduler, done)
        if jobs == 0:
            out = []
            for task in tasks:
                out.append(fn(task))
                done(task)
            return out
        return _processes(tasks, fn, on_crash, jobs, done, timeout)
    finally:
        if bar is not None:
            bar.close()


# ------------------------------------------------------------------ worker processes


def _worker_main(conn, fn):
    """A worker: receive a task, send back ``("ok", result)`` or ``("error", traceback)``."""
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        try:
            conn.send(("ok", fn(task)))
        except BaseException:  # the task's own exception: report it, stay alive
            conn.send(("error", traceback.format_exc(limit=8)))


class _Worker:
    def __init__(self, ctx, fn):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, fn), daemon=True)
        self.proc.start()
        child.close()
        self.index = None  # the task it is running
        self.started = 0.0

    def stop(self):
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def _why(proc) -> str:
    code = proc.exitcode
    if code is not None and code < 0:
        import signal

        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"the worker process died ({name}) while running this robot"
    return f"the worker process exited with status {code} while running this robot"


def _processes(tasks, fn, on_crash, jobs, done, timeout=None):
    ctx = mp.get_context("spawn")  # no inherited threads or library state
    results = [None] * len(tasks)
    todo = list(range(len(tasks)))[::-1]
    workers = [_Worker(ctx, fn) for _ in range(min(jobs, len(tasks)))]

    def give(w):
        w.index = todo.pop() if todo else None
        if w.index is not None:
            w.started = time.monotonic()
            w.conn.send(tasks[w.index])

    try:
        for w in workers:
            give(w)
        while any(w.index is not None for w in workers):
            busy = {w.conn: w for w in workers if w.index is not None}
            ready = wait(list(busy), timeout=None if timeout is None else 1.0)
            if timeout is not None:
                for w in list(busy.values()):
                    if w.conn not in ready and time.monotonic() - w.started > timeout:
                        w.proc.kill()
                        w.proc.join()
                        i = w.index
                        results[i] = on_crash(tasks[i], f"the worker ran past --robot-timeout "
                                              f"({timeout:g} s) on this robot and was killed")
                        w.conn.close()
                        workers[workers.index(w)] = w = _Worker(ctx, fn)
                        done(tasks[i])
                        give(w)
            for conn in ready:
                w = busy[conn]
                i = w.index
                try:
                    status, value = conn.recv()
                    results[i] = value if status == "ok" else on_crash(
                        tasks[i], "the task raised: " + value.strip().splitlines()[-1])
                except (EOFError, OSError):  # the process died mid-task
                    w.proc.join(timeout=5)
                    results[i] = on_crash(tasks[i], _why(w.proc))
                    w.conn.close()
                    workers[workers.index(w)] = w = _Worker(ctx, fn)
                done(tasks[i])
                give(w)
    finally:
        for w in workers:
            w.stop()
    return results


# ------------------------------------------------------------------ Dask


def _dask(tasks, fn, on_crash, address, done):
    try:
        from distributed import Client, as_completed
    except ImportError as exc:
        raise ImportError("--scheduler needs Dask distributed: pip install 'finite-screw[dask]'") from exc
    results = [None] * len(tasks)
    with Client(address) as client:
        futures = {client.submit(fn, task, pure=False, key=f"finite-screw-{i}-{getattr(task, 'robot', i)}"): i
                   for i, task in enumerate(tasks)}
        for future in as_completed(futures):
            i = futures[future]
            try:
                results[i] = future.result()
            except Exception as exc:  # KilledWorker (a crash), or the task's own raise
                results[i] = on_crash(tasks[i], f"on the Dask cluster: {type(exc).__name__}: {exc}")
            done(tasks[i])
    return results
