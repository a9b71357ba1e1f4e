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

Three parts: :class:`~sb3_prodvi.sandbox.worker_pool.WorkerPool` owns the worker processes and
their scratch dir; :func:`~sb3_prodvi.sandbox.chunks.run_chunks` spreads a batch over the pool as
*chunks* (one worker request, at most 16 MiB of rows) and survives hangs and crashes;
:class:`PriorSandbox`, here, is the facade (gate, probe, failure-rate verdict). Every limit
comes from one :class:`~sb3_prodvi.hyperparams.SandboxSettings`.

Usage::

    with PriorSandbox(prior.source, obs_dim=11, act_dim=3) as sb:
        res = sb.evaluate(obs, act)      # res.next_obs, res.ok, res.n_failed, res.errors
"""

from __future__ import annotations

import time

import numpy as np

from sb3_prodvi.hyperparams import SANDBOX, SandboxSettings
from sb3_prodvi.sandbox.chunks import run_chunks
from sb3_prodvi.sandbox.gate import GateResult, static_check
from sb3_prodvi.sandbox.inputs import sample_inputs  # the one definition of the input distribution
from sb3_prodvi.sandbox.results import EvalResult, PriorRejected, failure_report, summarise_errors
from sb3_prodvi.sandbox.worker_pool import WorkerPool, pool_size

__all__ = ["EvalResult", "PriorRejected", "PriorSandbox", "WorkerPool", "run_chunks", "summarise_errors"]

# batch results must equal per-sample ones up to floating-point reassociation
_BATCH_RTOL, _BATCH_ATOL = 1e-7, 1e-9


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
