"""The worker processes of one prior program (:class:`WorkerPool`) and how many to use.

:func:`chunk_capacity` is the rows of one chunk (one worker request, at most
``settings.chunk_bytes`` of rows); :class:`WorkerPool` starts the workers on demand in one
scratch dir, restarts a worker that died or is near its CPU budget, and records the isolation
of the first one; :func:`pool_size` is the workers a batch gets. :func:`~sb3_prodvi.sandbox.chunks.run_chunks`
spreads a batch over the pool; :class:`~sb3_prodvi.sandbox.pool.PriorSandbox` is the facade.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import weakref

from sb3_prodvi.hyperparams import SANDBOX, SandboxSettings
from sb3_prodvi.sandbox.isolation import describe_protections, nobody_ids
from sb3_prodvi.sandbox.process import SLOTS, WorkerConfig, WorkerError, WorkerProcess
from sb3_prodvi.sandbox.results import PriorRejected

__all__ = ["WorkerPool", "chunk_capacity", "pool_size"]


def chunk_capacity(obs_dim: int, act_dim: int, settings: SandboxSettings = SANDBOX) -> int:
    """Rows in one chunk (one worker request): obs, act and next_obs in ``settings.chunk_bytes``
    (at most ``settings.max_chunk_rows``)."""
    return int(max(1, min(settings.max_chunk_rows, settings.chunk_bytes // ((2 * obs_dim + act_dim) * 8 + 1))))


def _default_workers() -> int:
    try:
        return max(1, min(8, len(os.sched_getaffinity(0))))
    except AttributeError:
        return max(1, min(8, os.cpu_count() or 1))


class WorkerPool:
    """The worker processes of one program and their scratch dir, started on demand.

    ``workers[i]`` is worker ``i`` or ``None`` (not started, or dropped after a failure);
    :meth:`worker` (re)starts it. ``protections`` describes the isolation of the first worker.
    """

    def __init__(self, source: str, obs_dim: int, act_dim: int, settings: SandboxSettings) -> None:
        self.source, self.obs_dim, self.act_dim, self.settings = source, obs_dim, act_dim, settings
        self.capacity = chunk_capacity(obs_dim, act_dim, settings)
        self.protections: dict = {}
        # one list object for the lifetime of the pool, shared with the finalizer
        self.workers: list[WorkerProcess | None] = []
        self.scratch_dir: str | None = None

    def start(self) -> None:
        """Create the scratch dir and the first worker; load the program (may reject it)."""
        if self.workers:
            return
        self.scratch_dir = tempfile.mkdtemp(prefix="prodvi-sandbox-")
        # a pool dropped without close() still stops its workers and removes the dir
        self._finalizer = weakref.finalize(self, _release, self.workers, self.scratch_dir)
        if os.geteuid() == 0 and self.settings.privilege_drop:
            os.chown(self.scratch_dir, *nobody_ids())  # the worker's cwd, after the uid drop
        self.workers.append(None)
        self.worker(0)

    def close(self) -> None:
        """Stop every worker and remove the scratch dir. Safe to call twice."""
        if self.scratch_dir:
            self._finalizer()
            self.scratch_dir = None

    def grow(self, n: int) -> None:
        """Room for ``n`` workers (started lazily by :meth:`worker`)."""
        self.workers.extend([None] * (n - len(self.workers)))

    def worn_out(self, w: WorkerProcess) -> bool:
        """True when the worker's RLIMIT_CPU could be hit by the requests it may still get:
        it is then drained and replaced, rather than killed mid-request by SIGXCPU."""
        return w.cpu_seconds_used() + (SLOTS + 0.5) * self.settings.sandbox_timeout_s > w.cfg.cpu_seconds

    def worker(self, i: int) -> WorkerProcess:
        """Worker ``i``, started (or restarted after a kill / CPU budget) on demand."""
        w = self.workers[i]
        if w is not None and (w.proc is None or w.proc.poll() is not None or self.worn_out(w)):
            w.close()
            w = None
        if w is None:
            try:
                w = WorkerProcess(self._config())  # cleans up after itself if it fails
                try:
                    worker_report = w.wait_ready()
                except BaseException:
                    w.close()
                    raise
            except WorkerError as exc:
                raise PriorRejected("the prior program could not be loaded", str(exc)) from None
            self.workers[i] = w
            if not self.protections:
                self.protections = describe_protections(
                    worker_report,
                    timeout=self.settings.sandbox_timeout_s,
                    shm_sealed=w.shm_sealed,
                    restricted_builtins=self.settings.in_process_guards,
                    static_gate=self.settings.static_gate,
                )
        return w

    def drop(self, i: int) -> None:
        """Stop worker ``i`` (its answers in flight are lost); it restarts on demand."""
        w = self.workers[i]
        if w is not None:
            w.close()
        self.workers[i] = None

    def drop_busy(self) -> None:
        """Stop every worker with requests in flight (after an interrupted batch)."""
        for i, w in enumerate(self.workers):
            if w is not None and w.in_flight:
                self.drop(i)

    def _config(self) -> WorkerConfig:
        if self.scratch_dir is None:
            raise RuntimeError("WorkerPool.start() must run before a worker starts")
        s = self.settings
        return WorkerConfig(
            source=self.source,
            obs_dim=self.obs_dim,
            act_dim=self.act_dim,
            capacity=self.capacity,
            timeout=s.sandbox_timeout_s,
            memory_mb=s.memory_mb,
            scratch_dir=self.scratch_dir,
            guards=s.in_process_guards,
            drop_privileges=s.privilege_drop,
            landlock=s.landlock,
            startup_timeout=s.startup_timeout_s,
            max_open_files=s.max_open_files,
            max_message_bytes=s.max_message_bytes,
            max_request_errors=s.max_request_errors,
        )


def pool_size(
    n_workers: int | None, capacity: int, mode: str, n_rows: int, sample_rows: int = SANDBOX.min_sample_chunk_rows
) -> int:
    """Workers for ``n_rows``: at most ``n_workers`` (default CPUs), at most one per chunk
    (``capacity`` rows batched, at least ``sample_rows`` per sample)."""
    rows = capacity if mode == "batch" else sample_rows
    return max(1, min(n_workers or _default_workers(), math.ceil(n_rows / rows)))


def _release(workers: list, scratch: str) -> None:
    """Close every worker in ``workers`` (emptying it) and remove ``scratch``."""
    while workers:
        w = workers.pop()
        if w is not None:
            w.close()
    shutil.rmtree(scratch, ignore_errors=True)
