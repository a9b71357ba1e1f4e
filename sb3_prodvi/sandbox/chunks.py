"""A batch of rows spread over a :class:`~sb3_prodvi.sandbox.worker_pool.WorkerPool` as chunks.

:func:`run_chunks` cuts the batch into chunks (one worker request each), keeps two requests in
flight per worker, and survives hangs and crashes: a failed worker's oldest chunk becomes NaN
rows and one error line, its other chunks run again elsewhere, and after
``settings.stop_after_timeouts`` timeouts nothing more is sent.
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import cast

import numpy as np

from sb3_prodvi.sandbox.process import WorkerError, WorkerProcess, wait_ready_fds
from sb3_prodvi.sandbox.results import EvalResult, format_worker_errors
from sb3_prodvi.sandbox.worker_pool import WorkerPool

__all__ = ["run_chunks"]


def run_chunks(pool: WorkerPool, obs: np.ndarray, act: np.ndarray, mode: str, n_pool: int, next_obs: np.ndarray) -> EvalResult:
    """Spread row chunks over ``n_pool`` workers of ``pool``, two requests in flight per worker.

    A worker that fails (timeout, crash, protocol) loses its oldest chunk (NaN rows, one error
    line); its other chunks are run again elsewhere. After ``settings.stop_after_timeouts`` timeouts nothing more is sent.
    """
    n = len(obs)
    if mode == "batch":
        rows = pool.capacity
    else:  # several chunks per worker balance the load; a hang costs only one chunk
        rows = min(pool.capacity, max(pool.settings.min_sample_chunk_rows, math.ceil(n / (4 * n_pool))))
    pool.grow(n_pool)
    run = _ChunkRun(pool, obs, act, mode, n_pool, next_obs, deque((s, min(n, s + rows)) for s in range(0, n, rows)))
    while True:
        run.submit_round()
        flying = [w for w in pool.workers[:n_pool] if w is not None and w.in_flight]
        if not flying:
            break
        run.collect(flying)
    return run.result()


def _chunk(tag: object) -> tuple[int, int]:
    """The (start, end) rows of a request; run_chunks tags every request with them."""
    return cast(tuple[int, int], tag)


class _ChunkRun:
    """The state of one :func:`run_chunks` call: chunks to do, rows done, errors, timeouts."""

    def __init__(
        self,
        pool: WorkerPool,
        obs: np.ndarray,
        act: np.ndarray,
        mode: str,
        n_pool: int,
        next_obs: np.ndarray,
        todo: deque[tuple[int, int]],
    ) -> None:
        self.pool, self.obs, self.act, self.mode, self.n_pool, self.next_obs = pool, obs, act, mode, n_pool, next_obs
        self.todo = todo
        self.ok = np.zeros(len(obs), dtype=bool)
        self.errors: list[str] = []
        self.modes_used: set[str] = set()
        self.timeouts = 0

    def abandon(self, i: int, exc: WorkerError) -> None:
        """Worker i failed: its oldest chunk is to blame, the others are run again."""
        self.timeouts += exc.kind == "timeout"
        w = self.pool.workers[i]
        (s, e), *innocent = [_chunk(tag) for _, _, tag in (w.in_flight if w is not None else ())]
        self.next_obs[s:e] = np.nan
        self.errors.append(f"rows {s}-{e - 1}: {exc}")
        self.todo.extendleft(reversed(innocent))
        self.pool.drop(i)

    def submit_round(self) -> None:
        """Fill the free request slots of every worker, (re)starting idle ones."""
        workers, todo = self.pool.workers, self.todo
        for i in range(self.n_pool):
            w = workers[i]
            if not todo or self.timeouts >= self.pool.settings.stop_after_timeouts:
                break
            if w is not None and w.in_flight and self.pool.worn_out(w):
                continue  # drain it; it is replaced once idle
            if w is None or not w.in_flight:
                w = self.pool.worker(i)  # (re)start only while idle: nothing is lost
            while todo and w.has_free_slot:
                s, e = todo.popleft()
                try:
                    w.submit(self.obs[s:e], self.act[s:e], self.mode, tag=(s, e))
                except WorkerError as exc:
                    self.abandon(i, exc)
                    break

    def collect(self, flying: list[WorkerProcess]) -> None:
        """Wait for the first answer or deadline, then take every answer that is ready."""
        wait = max(0.0, min(w.deadline for w in flying) - time.monotonic())
        ready = set(wait_ready_fds([w.fileno() for w in flying], wait + 0.01))
        for w in flying:
            if w.fileno() not in ready and time.monotonic() < w.deadline:
                continue
            s, e = _chunk(w.in_flight[0][2])
            try:
                row_ok, reply = w.collect_into(self.next_obs[s:e])
            except WorkerError as exc:
                self.abandon(self.pool.workers.index(w), exc)
                continue
            self.modes_used.add(str(reply.get("mode")))
            self.ok[s:e] = row_ok
            if len(self.errors) < self.pool.settings.max_kept_errors:
                self.errors.extend(format_worker_errors(reply.get("errors"), s, self.pool.settings.max_kept_errors))

    def result(self) -> EvalResult:
        """NaN rows for the chunks never run, and the :class:`EvalResult`."""
        for s, e in self.todo:
            self.next_obs[s:e] = np.nan
        if self.todo:
            self.errors.append(
                f"{sum(e - s for s, e in self.todo)} rows not evaluated: the program timed out {self.timeouts} times"
            )
        mode_used = self.mode if self.modes_used <= {self.mode} else "/".join(sorted(self.modes_used))
        n, kept = len(self.obs), self.pool.settings.max_kept_errors
        return EvalResult(self.next_obs, self.ok, int(n - self.ok.sum()), self.errors[:kept], mode_used)
