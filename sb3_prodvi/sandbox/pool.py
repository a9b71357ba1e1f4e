"""Run an untrusted prior program: static gate, then isolated worker processes (SPEC §3.5).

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
from dataclasses import dataclass, field

import numpy as np

from sb3_prodvi.hyperparams import SANDBOX, SandboxSettings
from sb3_prodvi.sandbox.gate import GateResult, static_check
from sb3_prodvi.sandbox.inputs import sample_inputs  # the one definition of the input distribution
from sb3_prodvi.sandbox.process import (
    SLOTS, WorkerConfig, WorkerError, WorkerProcess, describe_protections, nobody_ids,
    wait_ready_fds,
)

__all__ = ["EvalResult", "PriorRejected", "PriorSandbox", "summarise_errors"]

MAX_KEPT_ERRORS = 10
_CHUNK_BYTES = 16 << 20  # shared memory per request slot; Hopper: the 65,536-row cap, Humanoid: 2.9k rows
_MAX_CHUNK_ROWS = 65_536
_STOP_AFTER_TIMEOUTS = 2  # a program that hangs twice is not given more chances
# batch results must equal per-sample ones up to floating-point reassociation
_BATCH_RTOL, _BATCH_ATOL = 1e-7, 1e-9


class PriorRejected(RuntimeError):
    """The prior cannot be used; ``report`` is a readable account of why."""

    def __init__(self, message: str, report: str = "", result: EvalResult | None = None) -> None:
        super().__init__(message if not report else f"{message}\n{report}")
        self.report = report or message
        self.result = result


@dataclass
class EvalResult:
    """Outputs of a batch: ``next_obs`` (N, obs_dim) float64 with NaN rows where ``ok`` is False."""

    next_obs: np.ndarray
    ok: np.ndarray
    n_failed: int
    errors: list[str] = field(default_factory=list)
    mode: str = "sample"
    seconds: float = 0.0

    @property
    def failure_rate(self) -> float:
        return self.n_failed / max(1, len(self.ok))


def _default_workers() -> int:
    try:
        return max(1, min(8, len(os.sched_getaffinity(0))))
    except AttributeError:
        return max(1, min(8, os.cpu_count() or 1))


class PriorSandbox:
    """Evaluates ``do_simulation(observation, action)`` of an untrusted program in workers.

    ``settings`` (:class:`~sb3_prodvi.hyperparams.SandboxSettings`) gives the wall clock per
    worker request (``sandbox_timeout_s``, one chunk of rows), each worker's ``memory_mb``, the
    ``max_failure_rate`` above which ``evaluate`` raises :class:`PriorRejected`, the probe's
    ``probe_size`` and the isolation switches (tests turn one off with ``dataclasses.replace``
    to reach the OS-level limit behind it). ``n_workers`` is the size of the worker pool
    (default: the CPUs; a batch is cut into chunks of ``capacity`` rows in batched mode, finer
    per sample). ``action_low``/``action_high`` bound the probe's random actions (default ±1).
    Not thread-safe: use one sandbox per thread.
    """

    def __init__(self, source: str, obs_dim: int, act_dim: int, *,
                 settings: SandboxSettings = SANDBOX, action_low: np.ndarray | None = None,
                 action_high: np.ndarray | None = None, n_workers: int | None = None) -> None:
        if obs_dim < 1 or act_dim < 1:
            raise ValueError(f"obs_dim and act_dim must be positive, got {obs_dim}, {act_dim}")
        if not isinstance(settings, SandboxSettings):
            raise TypeError(f"settings must be a SandboxSettings, got {type(settings).__name__}")
        self.source, self.obs_dim, self.act_dim = source, int(obs_dim), int(act_dim)
        self.settings = settings
        self.n_workers = n_workers
        self.gate = static_check(source) if settings.static_gate \
            else GateResult(True, ["static gate off (SandboxSettings.static_gate=False, test only)"])
        if not self.gate.ok:
            raise PriorRejected("the prior program failed the static gate", self.gate.format())
        low = -np.ones(act_dim) if action_low is None else np.asarray(action_low, np.float64)
        high = np.ones(act_dim) if action_high is None else np.asarray(action_high, np.float64)
        self.action_low, self.action_high = np.broadcast_to(low, act_dim), np.broadcast_to(high, act_dim)
        self.capacity = int(max(1, min(_MAX_CHUNK_ROWS, _CHUNK_BYTES // ((2 * obs_dim + act_dim) * 8 + 1))))
        self.batched: bool | None = None
        self.protections: dict = {}
        self.probe_errors: list[str] = []
        # one list object for the lifetime of the sandbox, shared with the finalizer
        self._workers_box: list[WorkerProcess | None] = []
        self._scratch: str | None = None

    @property
    def _workers(self) -> list[WorkerProcess | None]:
        return self._workers_box

    # --- lifecycle -------------------------------------------------------------------------
    def __enter__(self) -> PriorSandbox:
        try:
            self.start()
            self.probe()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def start(self) -> None:
        """Create the scratch dir and the first worker; load the program (may reject it)."""
        if self._workers:
            return
        self._scratch = tempfile.mkdtemp(prefix="prodvi-sandbox-")
        # a sandbox dropped without close() still stops its workers and removes the dir
        self._finalizer = weakref.finalize(self, _release, self._workers_box, self._scratch)
        if os.geteuid() == 0 and self.settings.privilege_drop:
            os.chown(self._scratch, *nobody_ids())  # the worker's cwd, after the uid drop
        self._workers.append(None)
        self._worker(0)

    def close(self) -> None:
        """Stop every worker and remove the scratch dir. Safe to call twice."""
        if self._scratch:
            self._finalizer()
            self._scratch = None

    def _worn_out(self, w: WorkerProcess) -> bool:
        """True when the worker's RLIMIT_CPU could be hit by the requests it may still get:
        it is then drained and replaced, rather than killed mid-request by SIGXCPU."""
        return w.cpu_seconds_used() + (SLOTS + 0.5) * self.settings.sandbox_timeout_s > w.cfg.cpu_seconds

    def _config(self) -> WorkerConfig:
        return WorkerConfig(
            source=self.source, obs_dim=self.obs_dim, act_dim=self.act_dim,
            capacity=self.capacity, timeout=self.settings.sandbox_timeout_s,
            memory_mb=self.settings.memory_mb, scratch_dir=self._scratch,
            guards=self.settings.in_process_guards, drop_privileges=self.settings.privilege_drop,
            landlock=self.settings.landlock,
        )

    def _worker(self, i: int) -> WorkerProcess:
        """Worker ``i``, started (or restarted after a kill / CPU budget) on demand."""
        w = self._workers[i]
        if w is not None and (w.proc.poll() is not None or self._worn_out(w)):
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
            self._workers[i] = w
            if not self.protections:
                self.protections = describe_protections(
                    worker_report, timeout=self.settings.sandbox_timeout_s, shm_sealed=w.shm_sealed,
                    restricted_builtins=self.settings.in_process_guards,
                    static_gate=self.settings.static_gate)
        return w

    # --- probing -----------------------------------------------------------------------------
    def random_inputs(self, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """o ~ N(0, I) clipped to ±10 and a ~ U(low, high), as in distillation (SPEC §3.6)."""
        return sample_inputs(np.random.default_rng(seed), n, self.obs_dim, self.action_low, self.action_high)

    def probe(self, obs: np.ndarray | None = None, act: np.ndarray | None = None) -> bool:
        """Decide ``batched``: one call on a whole batch must equal per-sample calls."""
        self.start()
        if obs is None or act is None:
            obs, act = self.random_inputs(min(self.settings.probe_size, self.capacity), seed=12345)
        # one worker is enough for a probe; the pool starts only if per-sample mode is needed
        single = self.evaluate(obs, act, mode="sample", check=False, _pool=1)
        self.probe_errors = list(single.errors)
        if not single.ok.any():
            raise PriorRejected("the prior program fails on every probe input",
                                self._failure_report(single))
        try:
            batch = self.evaluate(obs, act, mode="batch", check=False, _pool=1)
        except PriorRejected:
            batch = None
        self.batched = bool(
            batch is not None and batch.mode == "batch" and np.array_equal(batch.ok, single.ok)
            and np.allclose(batch.next_obs[single.ok], single.next_obs[single.ok],
                            rtol=_BATCH_RTOL, atol=_BATCH_ATOL)
        )
        return self.batched

    # --- evaluation ----------------------------------------------------------------------------
    def evaluate(self, obs: np.ndarray, act: np.ndarray, *, mode: str | None = None,
                 check: bool = True, out: np.ndarray | None = None,
                 _pool: int | None = None) -> EvalResult:
        """Next observations for rows of ``obs`` (N, obs_dim) and ``act`` (N, act_dim).

        ``mode`` forces "batch" or "sample" (default: what ``probe`` found). With ``check``,
        a failure rate above ``max_failure_rate`` raises :class:`PriorRejected`. ``out``, a
        C-contiguous float64 (N, obs_dim) array, receives the results (saves an allocation
        when a caller fills a dataset chunk by chunk); it becomes ``result.next_obs``.
        """
        obs = np.ascontiguousarray(np.atleast_2d(obs), dtype=np.float64)
        act = np.ascontiguousarray(np.atleast_2d(act), dtype=np.float64)
        if obs.shape[1:] != (self.obs_dim,) or act.shape != (len(obs), self.act_dim):
            raise ValueError(f"expected obs (N, {self.obs_dim}) and act (N, {self.act_dim}), "
                             f"got {obs.shape} and {act.shape}")
        if self.batched is None and mode is None:
            self.probe()
        mode = mode or ("batch" if self.batched else "sample")
        if mode not in ("batch", "sample"):
            raise ValueError(f"mode must be 'batch' or 'sample', got {mode!r}")
        if out is None:
            out = np.empty((len(obs), self.obs_dim))  # every row is written or set to NaN
        elif out.shape != (len(obs), self.obs_dim) or out.dtype != np.float64 \
                or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous float64 array of shape "
                             f"({len(obs)}, {self.obs_dim})")
        self.start()
        start = time.perf_counter()
        try:
            result = self._run_chunks(obs, act, mode, _pool or self._pool_size(mode, len(obs)), out)
        except BaseException:
            # interrupted (Ctrl-C, a worker that can no longer load): answers still in flight
            # would be read by the next call as its own, so those workers go
            self._drop_busy_workers()
            raise
        result.seconds = time.perf_counter() - start
        limit = self.settings.max_failure_rate
        if check and result.failure_rate > limit:
            raise PriorRejected(
                f"the prior failed on {result.failure_rate:.2%} of inputs "
                f"(limit {limit:.2%})", self._failure_report(result), result)
        return result

    def _drop_busy_workers(self) -> None:
        for i, w in enumerate(self._workers):
            if w is not None and w.in_flight:
                w.close()
                self._workers[i] = None

    def _pool_size(self, mode: str, n_rows: int) -> int:
        """Workers for ``n_rows``: at most ``n_workers`` (default CPUs), at most one per chunk."""
        rows = self.capacity if mode == "batch" else 16
        return max(1, min(self.n_workers or _default_workers(), math.ceil(n_rows / rows)))

    def _run_chunks(self, obs: np.ndarray, act: np.ndarray, mode: str, n_pool: int,
                    next_obs: np.ndarray) -> EvalResult:
        """Spread row chunks over ``n_pool`` workers, two requests in flight per worker."""
        n = len(obs)
        if mode == "batch":
            rows = self.capacity
        else:  # several chunks per worker balance the load; a hang costs only one chunk
            rows = min(self.capacity, max(16, math.ceil(n / (4 * n_pool))))
        todo = deque((s, min(n, s + rows)) for s in range(0, n, rows))
        while len(self._workers) < n_pool:
            self._workers.append(None)
        ok = np.zeros(n, dtype=bool)
        errors: list[str] = []
        modes_used: set[str] = set()
        timeouts = 0

        def abandon(i: int, exc: WorkerError) -> None:
            """Worker i failed: its oldest chunk is to blame, the others are run again."""
            nonlocal timeouts
            timeouts += exc.kind == "timeout"
            w = self._workers[i]
            (s, e), *innocent = [tag for _, _, tag in w.in_flight]
            next_obs[s:e] = np.nan
            errors.append(f"rows {s}-{e - 1}: {exc}")
            todo.extendleft(reversed(innocent))
            w.close()
            self._workers[i] = None

        while True:
            for i in range(n_pool):
                w = self._workers[i]
                if not todo or timeouts >= _STOP_AFTER_TIMEOUTS:
                    break
                if w is not None and w.in_flight and self._worn_out(w):
                    continue  # drain it; it is replaced once idle
                if w is None or not w.in_flight:
                    w = self._worker(i)  # (re)start only while idle: nothing is lost
                while todo and w.has_free_slot:
                    s, e = todo.popleft()
                    try:
                        w.submit(obs[s:e], act[s:e], mode, tag=(s, e))
                    except WorkerError as exc:
                        abandon(i, exc)
                        break
            flying = [w for w in self._workers[:n_pool] if w is not None and w.in_flight]
            if not flying:
                break
            wait = max(0.0, min(w.deadline for w in flying) - time.monotonic())
            ready = set(wait_ready_fds([w.fileno() for w in flying], wait + 0.01))
            for w in flying:
                if w.fileno() not in ready and time.monotonic() < w.deadline:
                    continue
                s, e = w.in_flight[0][2]
                try:
                    row_ok, reply = w.collect_into(next_obs[s:e])
                except WorkerError as exc:
                    abandon(self._workers.index(w), exc)
                    continue
                modes_used.add(str(reply.get("mode")))
                ok[s:e] = row_ok
                if len(errors) < MAX_KEPT_ERRORS:
                    errors.extend(_format_errors(reply.get("errors"), s))
        for s, e in todo:
            next_obs[s:e] = np.nan
        if todo:
            errors.append(f"{sum(e - s for s, e in todo)} rows not evaluated: the program timed "
                          f"out {timeouts} times")
        mode_used = mode if modes_used <= {mode} else "/".join(sorted(modes_used))
        return EvalResult(next_obs, ok, int(n - ok.sum()), errors[:MAX_KEPT_ERRORS], mode_used)

    def _failure_report(self, res: EvalResult) -> str:
        lines = [f"failed {res.n_failed} of {len(res.ok)} inputs ({res.failure_rate:.2%}); "
                 f"first errors:"]
        lines += [f"  {e}" for e in summarise_errors(res.errors)] or ["  (none recorded)"]
        return "\n".join(lines)


def _release(workers: list, scratch: str) -> None:
    """Close every worker in ``workers`` (emptying it) and remove ``scratch``."""
    while workers:
        w = workers.pop()
        if w is not None:
            w.close()
    shutil.rmtree(scratch, ignore_errors=True)


def summarise_errors(errors: list[str]) -> list[str]:
    """Group "sample i: message" lines by message: "message (samples 0, 1, 5)"."""
    groups: dict[str, list[str]] = {}
    for err in errors:
        where, sep, message = err.partition(": ")
        if sep and where.startswith("sample "):
            groups.setdefault(message, []).append(where[len("sample "):])
        else:
            groups.setdefault(err, [])
    return [f"{msg} (sample{'s' if len(rows) > 1 else ''} {', '.join(rows)})" if rows else msg
            for msg, rows in groups.items()]


def _format_errors(raw, offset: int) -> list[str]:
    """Worker error pairs ``[row, message]`` -> "sample <global row>: message" (sanitised)."""
    out: list[str] = []
    if not isinstance(raw, list):
        return out
    for item in raw[:MAX_KEPT_ERRORS]:
        if isinstance(item, list) and len(item) == 2 and isinstance(item[0], int):
            message = str(item[1])[:300]
            out.append(message if item[0] < 0 else f"sample {offset + item[0]}: {message}")
    return out

