"""Run an untrusted prior program: static gate, then isolated worker processes (docs/method.rst, 'Executing a prior').

A prior program is code written by a model; treat it like code from the internet. The
static gate (:func:`static_check`) refuses the obvious; the isolation is the sandbox:

* a separate worker per program, started with a clean environment (nothing inherited: no
  API keys; only the BLAS-thread and malloc settings of ``WORKER_ENV``), a fresh
  temporary working directory, rlimits (CPU, DATA, FSIZE 0, NOFILE, NPROC 0, CORE 0), one
  BLAS thread and, where the OS allows, an empty network namespace;
* when started as root the worker drops to ``nobody``; with Landlock it loses all filesystem
  access outside its scratch dir, TCP and signals to other processes;
* a wall-clock limit per request enforced by this (parent) process, which kills the
  worker's process group; every output is re-checked here.

``PriorSandbox.protections`` says which of these are active on the running machine.

Three parts: :class:`WorkerPool` owns the worker processes and their scratch dir;
:func:`run_chunks` spreads a batch over the pool as *chunks* (one worker request, at most
16 MiB of rows) and survives hangs and crashes; :class:`PriorSandbox` is the facade (gate,
probe, failure-rate verdict). Every limit comes from one
:class:`~sb3_prodvi.hyperparams.SandboxSettings`.

Usage::

    with PriorSandbox(prior.source, obs_dim=11, act_dim=3) as sb:
        res = sb.evaluate(obs, act)      # res.next_obs, res.ok, res.n_failed, res.errors
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
import weakref
from collections import deque
from typing import cast

import numpy as np

from sb3_prodvi.hyperparams import SANDBOX, SandboxSettings
from sb3_prodvi.sandbox.gate import GateResult, static_check
from sb3_prodvi.sandbox.inputs import sample_inputs
from sb3_prodvi.sandbox.process import (
    SLOTS,
    WorkerConfig,
    WorkerError,
    WorkerProcess,
    describe_protections,
    nobody_ids,
    wait_ready_fds,
)
from sb3_prodvi.sandbox.results import (
    EvalResult,
    PriorRejected,
    failure_report,
    format_worker_errors,
    summarise_errors,
)  # the one definition of the input distribution

__all__ = ["EvalResult", "PriorRejected", "PriorSandbox", "WorkerPool", "run_chunks", "summarise_errors"]

# batch results must equal per-sample ones up to floating-point reassociation
_BATCH_RTOL, _BATCH_ATOL = 1e-7, 1e-9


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


def probe_batched(sandbox: PriorSandbox, obs: np.ndarray, act: np.ndarray) -> bool:
    """Whether one call on the whole batch equals per-sample calls (one worker is enough; the
    pool starts only if per-sample mode is needed). Raises if every per-sample call fails."""
    single = sandbox.evaluate(obs, act, mode="sample", check=False, n_workers=1)
    if not single.ok.any():
        raise PriorRejected("the prior program fails on every probe input", failure_report(single))
    try:
        batch = sandbox.evaluate(obs, act, mode="batch", check=False, n_workers=1)
    except PriorRejected:
        return False
    return bool(
        batch.mode == "batch"
        and np.array_equal(batch.ok, single.ok)
        and np.allclose(batch.next_obs[single.ok], single.next_obs[single.ok], rtol=_BATCH_RTOL, atol=_BATCH_ATOL)
    )


def _checked_batch(obs, act, out, obs_dim: int, act_dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``obs``, ``act`` as C-contiguous float64 rows and the output array (``out`` checked or new)."""
    obs = np.ascontiguousarray(np.atleast_2d(obs), dtype=np.float64)
    act = np.ascontiguousarray(np.atleast_2d(act), dtype=np.float64)
    if obs.shape[1:] != (obs_dim,) or act.shape != (len(obs), act_dim):
        raise ValueError(f"expected obs (N, {obs_dim}) and act (N, {act_dim}), got {obs.shape} and {act.shape}")
    if out is None:
        return obs, act, np.empty((len(obs), obs_dim))  # every row is written or set to NaN
    if out.shape != (len(obs), obs_dim) or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float64 array of shape ({len(obs)}, {obs_dim})")
    return obs, act, out


class PriorSandbox:
    """Evaluates ``do_simulation(observation, action)`` of an untrusted program in workers.

    ``settings`` (:class:`~sb3_prodvi.hyperparams.SandboxSettings`) gives the wall clock per
    worker request (``sandbox_timeout_s``, one chunk of rows), each worker's ``memory_mb``, the
    ``max_failure_rate`` above which ``evaluate`` raises :class:`PriorRejected`, the probe's
    ``probe_size`` and the isolation switches (tests turn one off with ``dataclasses.replace``
    to reach the OS-level limit behind it). ``n_workers`` is the size of the worker pool
    (default: the CPUs). ``action_low``/``action_high`` bound the probe's random actions
    (default ±1). ``worker_pids`` and ``scratch_dir`` are there to watch the isolation from
    outside. Not thread-safe: use one sandbox per thread.
    """

    def __init__(
        self,
        source: str,
        obs_dim: int,
        act_dim: int,
        *,
        settings: SandboxSettings = SANDBOX,
        action_low: np.ndarray | None = None,
        action_high: np.ndarray | None = None,
        n_workers: int | None = None,
    ) -> None:
        if obs_dim < 1 or act_dim < 1:
            raise ValueError(f"obs_dim and act_dim must be positive, got {obs_dim}, {act_dim}")
        if not isinstance(settings, SandboxSettings):
            raise TypeError(f"settings must be a SandboxSettings, got {type(settings).__name__}")
        self.source, self.obs_dim, self.act_dim = source, int(obs_dim), int(act_dim)
        self.settings, self.n_workers = settings, n_workers
        self.batched: bool | None = None
        self.gate = (
            static_check(source, settings.max_source_chars)
            if settings.static_gate
            else GateResult(True, ["static gate off (SandboxSettings.static_gate=False, test only)"])
        )
        if not self.gate.ok:
            raise PriorRejected("the prior program failed the static gate", self.gate.format())
        low = -np.ones(act_dim) if action_low is None else np.asarray(action_low, np.float64)
        high = np.ones(act_dim) if action_high is None else np.asarray(action_high, np.float64)
        self.action_low, self.action_high = np.broadcast_to(low, act_dim), np.broadcast_to(high, act_dim)
        self._pool = WorkerPool(source, self.obs_dim, self.act_dim, settings)
        self.capacity = self._pool.capacity  # rows of one chunk in batched mode

    def __enter__(self) -> PriorSandbox:
        try:
            self.probe()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def close(self) -> None:
        """Stop every worker and remove the scratch dir. Safe to call twice."""
        self._pool.close()

    @property
    def protections(self) -> dict:
        """The isolation measures active for this program's workers (empty before the first)."""
        return self._pool.protections

    @property
    def worker_pids(self) -> list[int]:
        """Process ids of the running workers (empty before the first starts and after ``close``).

        The documented seam through which tests watch the pool from outside (how many workers
        run, that none is left after ``close``); read-only, not for steering the pool.
        """
        return [w.proc.pid for w in self._pool.workers if w is not None and w.proc is not None]

    @property
    def scratch_dir(self) -> str | None:
        """The workers' temporary working directory (None before the pool starts and after ``close``).

        The documented seam through which tests watch the isolation from outside (it exists while
        the sandbox is open and is removed on ``close``); read-only.
        """
        return self._pool.scratch_dir

    def random_inputs(self, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """o ~ N(0, I) clipped to ±``NORM.clip_obs`` and a ~ U(low, high), as in distillation
        (docs/method.rst, 'Distillation')."""
        return sample_inputs(np.random.default_rng(seed), n, self.obs_dim, self.action_low, self.action_high)

    def probe(self, obs: np.ndarray | None = None, act: np.ndarray | None = None) -> bool:
        """Start the pool and decide ``batched``: one call on a batch must equal per-sample calls."""
        self._pool.start()
        if obs is None or act is None:
            obs, act = self.random_inputs(min(self.settings.probe_size, self.capacity), seed=12345)
        self.batched = probe_batched(self, obs, act)
        return self.batched

    def evaluate(
        self,
        obs: np.ndarray,
        act: np.ndarray,
        *,
        mode: str | None = None,
        check: bool = True,
        out: np.ndarray | None = None,
        n_workers: int | None = None,
    ) -> EvalResult:
        """Next observations for rows of ``obs`` (N, obs_dim) and ``act`` (N, act_dim).

        ``mode`` forces "batch" or "sample" (default: what ``probe`` found). With ``check``, a
        failure rate above ``settings.max_failure_rate`` raises :class:`PriorRejected`. ``out``,
        a C-contiguous float64 (N, obs_dim) array, receives the results (saves an allocation when
        a caller fills a dataset chunk by chunk). ``n_workers`` caps the pool for this call.
        """
        obs, act, out = _checked_batch(obs, act, out, self.obs_dim, self.act_dim)
        if self.batched is None and mode is None:
            self.probe()
        mode = mode or ("batch" if self.batched else "sample")
        if mode not in ("batch", "sample"):
            raise ValueError(f"mode must be 'batch' or 'sample', got {mode!r}")
        self._pool.start()
        n_pool = pool_size(n_workers or self.n_workers, self.capacity, mode, len(obs), self.settings.min_sample_chunk_rows)
        start = time.perf_counter()
        try:
            result = run_chunks(self._pool, obs, act, mode, n_pool, out)
        except BaseException:
            # interrupted (Ctrl-C, a worker that can no longer load): answers still in flight
            # would be read by the next call as its own, so those workers go
            self._pool.drop_busy()
            raise
        result.seconds = time.perf_counter() - start
        limit = self.settings.max_failure_rate
        if check and result.failure_rate > limit:
            raise PriorRejected(
                f"the prior failed on {result.failure_rate:.2%} of inputs (limit {limit:.2%})", failure_report(result), result
            )
        return result


def _release(workers: list, scratch: str) -> None:
    """Close every worker in ``workers`` (emptying it) and remove ``scratch``."""
    while workers:
        w = workers.pop()
        if w is not None:
            w.close()
    shutil.rmtree(scratch, ignore_errors=True)
