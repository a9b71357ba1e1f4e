"""The synthetic transitions of prior distillation (docs/method.rst, 'Distillation'), in bounded memory.

``o ~ N(0, I)`` clipped to ``±obs_clip``, ``a ~ U(low, high)``, ``ô = g(o, a)`` computed only
through a :class:`~sb3_prodvi.sandbox.PriorSandbox` (the untrusted program never runs in
this process), and targets ``õ = clip((ô - mu) / sigma, ±obs_clip)`` with ``mu, sigma`` the per-dimension
mean and std of ``ô`` over the whole dataset.

Memory is bounded whatever N and the observation size:

* The dataset is a sequence of blocks (not the sandbox's "chunks": a block is handed to
  ``sandbox.evaluate``, which cuts it into 16 MiB requests) whose size is set in bytes: as many rows as make
  ``block_bytes`` (default ``SYNTHETIC.block_bytes``, 64 MiB) of float64 inputs and outputs, at most
  ``SYNTHETIC.max_block_rows``
  (Hopper: 262,144 rows; Humanoid, 348 dims: 11,766). A block's inputs are a pure function of
  ``(seed, block index)``. Each block is released before the next one is built, a block where
  every row succeeded is not copied, and normalisation works in place.
* Pass 1 streams every block through the prior once and merges float64 statistics block by
  block (Chan et al.'s parallel variance).
* When the float32 targets of the whole dataset fit in ``max_ram_bytes`` (default ``SYNTHETIC.max_ram_bytes``, 512 MiB;
  Hopper's 7M rows are 0.31 GB) pass 1 keeps only those (raw targets relative to the first
  block's mean, so precision follows their spread, not their offset), normalised once at the
  end in place; the inputs are regenerated from their seed when a block is read, which costs
  far less than training on it. Otherwise each training epoch regenerates a block and re-runs
  the prior on it (the sandbox evaluates ~1M rows/s batched, far faster than the pretraining
  consumes them). A prior that is not a pure function (e.g. draws random numbers) then gives
  slightly different targets per epoch.

Peak memory is therefore the process baseline + the sandbox workers + a few blocks +
at most ``max_ram_bytes``, the same at 7M rows as at 1M (``benchmarks/bench_prior.py --memory``).

Rows where the prior failed (``ok == False``) are dropped and counted; the sandbox itself
raises :class:`~sb3_prodvi.sandbox.PriorRejected` when a block's failure rate is above
its limit. This module imports numpy only (no torch).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_prodvi.hyperparams import NORM, SYNTHETIC
from sb3_prodvi.sandbox.inputs import sample_inputs

STD_FLOOR = 1e-6  # a target dimension with a smaller std is constant: divide by 1 instead

__all__ = [
    "STD_FLOOR",
    "SyntheticTransitions",
    "TargetStatistics",
    "block_rows_for",
    "sample_inputs",
    "scale_actions",
    "synthetic_inputs",
]


def block_rows_for(obs_dim: int, act_dim: int, block_bytes: int = SYNTHETIC.block_bytes) -> int:
    """Rows of a block: its float64 inputs and outputs fill ``block_bytes`` (at most ``SYNTHETIC.max_block_rows``)."""
    return int(max(1, min(SYNTHETIC.max_block_rows, int(block_bytes) // ((2 * int(obs_dim) + int(act_dim)) * 8))))


def synthetic_inputs(
    seed: int,
    index: int,
    n_rows: int,
    obs_dim: int,
    action_low: np.ndarray,
    action_high: np.ndarray,
    obs_clip: float = NORM.clip_obs,
) -> tuple[np.ndarray, np.ndarray]:
    """Inputs of block ``index``: :func:`sample_inputs`, a pure function of ``(seed, index)``."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))
    return sample_inputs(rng, n_rows, obs_dim, action_low, action_high, obs_clip)


def scale_actions(act: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Env-unit actions -> SB3's [-1, 1] scale (what the critic is fed online), float32."""
    span = np.where(high > low, high - low, 1.0)
    return (2.0 * (act - low) / span - 1.0).astype(np.float32)


@dataclass
class TargetStatistics:
    """Per-dimension mean and std (population, floored) of the prior's outputs over the dataset."""

    count: int
    mean: np.ndarray
    std: np.ndarray
    n_constant: int = 0  # dimensions whose std was below STD_FLOOR (divided by 1)

    def normalise(self, next_obs: np.ndarray, clip: float = NORM.clip_obs, *, in_place: bool = False) -> np.ndarray:
        """``clip((x - mean) / std, ±clip)`` as float32; ``in_place`` reuses a float64 ``next_obs``
        as the scratch space (no temporary of its size)."""
        x = next_obs if in_place and next_obs.dtype == np.float64 else np.array(next_obs, np.float64)
        x -= self.mean
        x /= self.std
        np.clip(x, -clip, clip, out=x)
        return x.astype(np.float32)

    def summary(self) -> dict[str, Any]:
        """A small json-able account (lists of floats) for reports and saved models."""
        return {
            "count": int(self.count),
            "mean": [float(x) for x in self.mean],
            "std": [float(x) for x in self.std],
            "n_constant": int(self.n_constant),
        }


class _ChanAccumulator:
    """Streaming float64 mean / sum of squared deviations, merged block by block."""

    def __init__(self, dim: int) -> None:
        self.n, self.mean, self.m2 = 0, np.zeros(dim), np.zeros(dim)

    def add(self, x: np.ndarray) -> None:
        if len(x) == 0:
            return
        x = np.asarray(x, dtype=np.float64)
        n_b, mean_b = len(x), x.mean(axis=0)
        dev = x - mean_b
        dev *= dev
        m2_b = dev.sum(axis=0)
        del dev
        n = self.n + n_b
        delta = mean_b - self.mean
        self.mean = self.mean + delta * (n_b / n)
        self.m2 = self.m2 + m2_b + delta**2 * (self.n * n_b / n)
        self.n = n

    def statistics(self) -> TargetStatistics:
        std = np.sqrt(self.m2 / max(1, self.n))
        constant = ~np.isfinite(std) | (std < STD_FLOOR)
        return TargetStatistics(self.n, self.mean.copy(), np.where(constant, 1.0, std), int(constant.sum()))


class SyntheticTransitions:
    """The synthetic dataset as deterministic blocks evaluated by an open sandbox.

    ``sandbox`` is an entered :class:`~sb3_prodvi.sandbox.PriorSandbox` (kept open while the
    dataset is used when it regenerates blocks). Call :meth:`fit_statistics` once (pass 1),
    then :meth:`block` returns ``(obs, act, target)`` float32 arrays of one block, failed rows
    dropped, targets normalised and clipped. ``block_rows`` overrides the rows per block
    (default: :func:`block_rows_for` of ``block_bytes``); ``max_ram_bytes`` bounds the float32
    targets kept between epochs (larger datasets are regenerated every epoch).
    """

    def __init__(
        self,
        sandbox: Any,
        n: int,
        seed: int,
        action_low: np.ndarray,
        action_high: np.ndarray,
        *,
        obs_clip: float = NORM.clip_obs,
        block_bytes: int = SYNTHETIC.block_bytes,
        block_rows: int | None = None,
        max_ram_bytes: int = SYNTHETIC.max_ram_bytes,
    ) -> None:
        if int(n) < 1:
            raise ValueError(f"the number of synthetic transitions must be positive, got {n}")
        if int(seed) < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        self.sandbox, self.n, self.seed = sandbox, int(n), int(seed)
        self.obs_dim, self.act_dim = int(sandbox.obs_dim), int(sandbox.act_dim)
        if block_rows is None:
            block_rows = block_rows_for(self.obs_dim, self.act_dim, block_bytes)
        if int(block_rows) < 1:
            raise ValueError(f"block_rows must be positive, got {block_rows}")
        self.action_low = np.broadcast_to(np.asarray(action_low, np.float64), self.act_dim).copy()
        self.action_high = np.broadcast_to(np.asarray(action_high, np.float64), self.act_dim).copy()
        if not (
            np.all(np.isfinite(self.action_low))
            and np.all(np.isfinite(self.action_high))
            and np.all(self.action_low <= self.action_high)
        ):
            raise ValueError(f"action bounds must be finite with low <= high, got {self.action_low} and {self.action_high}")
        self.obs_clip, self.block_rows = float(obs_clip), int(block_rows)
        self.in_memory = self.n * self.obs_dim * 4 <= max_ram_bytes  # the float32 targets
        self.statistics: TargetStatistics | None = None
        self.rows_used: list[int] = []  # rows kept per block (pass 1)
        self.n_failed = 0
        self.errors: list[str] = []
        self.modes: set[str] = set()
        self._targets: list[np.ndarray] = []  # in memory: float32 targets per block
        self._ok: dict[int, np.ndarray] = {}  # in memory: the ok mask of blocks with failures

    @property
    def n_blocks(self) -> int:
        return math.ceil(self.n / self.block_rows)

    @property
    def n_used(self) -> int:
        return int(sum(self.rows_used))

    def block_size(self, index: int) -> int:
        """Rows generated for block ``index`` (before dropping failures)."""
        if not 0 <= index < self.n_blocks:
            raise IndexError(f"block {index} out of range 0..{self.n_blocks - 1}")
        return min(self.block_rows, self.n - index * self.block_rows)

    def inputs(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """The (obs, act) float64 inputs of block ``index``: the same on every call."""
        return synthetic_inputs(
            self.seed, index, self.block_size(index), self.obs_dim, self.action_low, self.action_high, self.obs_clip
        )

    def _evaluate(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Inputs, raw outputs ``ô`` and ok mask of block ``index``, all rows (no copy)."""
        obs, act = self.inputs(index)
        result = self.sandbox.evaluate(obs, act)  # raises PriorRejected above the failure limit
        self.modes.add(result.mode)
        if result.n_failed and len(self.errors) < 10:
            self.errors.extend(result.errors[: 10 - len(self.errors)])
        return obs, act, result.next_obs, result.ok

    def raw_block(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Inputs and the prior's raw outputs ``ô`` of block ``index``, failed rows dropped."""
        obs, act, next_obs, ok = self._evaluate(index)
        if ok.all():  # the usual case: no copies
            return obs, act, next_obs
        return obs[ok], act[ok], next_obs[ok]

    def fit_statistics(self, progress: Callable[[int], Any] | None = None) -> TargetStatistics:
        """Pass 1: run every block through the prior once and compute the target statistics.

        ``progress(rows)`` is called after each block. Keeps the float32 targets when ``in_memory``.
        """
        acc = _ChanAccumulator(self.obs_dim)
        offset: np.ndarray | None = None
        self.rows_used, self.n_failed, self._targets, self._ok = [], 0, [], {}
        for index in range(self.n_blocks):
            obs, act, next_obs, ok = self._evaluate(index)
            del obs, act  # regenerated from (seed, index) when read
            if not ok.all():
                next_obs = next_obs[ok]
                if self.in_memory:
                    self._ok[index] = ok
            acc.add(next_obs)
            self.rows_used.append(len(next_obs))
            self.n_failed += self.block_size(index) - len(next_obs)
            if self.in_memory:
                # float32 relative to the first block's mean: precision follows the spread, not the offset
                offset = next_obs.mean(axis=0) if offset is None or not np.isfinite(offset).all() else offset
                target = np.empty(next_obs.shape, np.float32)
                np.subtract(next_obs, offset, out=target, casting="same_kind")
                self._targets.append(target)
            del next_obs, ok  # before the next block is built
            if progress is not None:
                progress(self.block_size(index))
        if acc.n == 0:
            raise ValueError("the prior failed on every synthetic input: nothing to pretrain on")
        self.statistics = acc.statistics()
        if offset is not None:  # set with the first kept target (None: none kept)
            for target in self._targets:  # normalise the kept targets once, in place
                raw = target.astype(np.float64)
                raw += offset
                target[...] = self.statistics.normalise(raw, self.obs_clip, in_place=True)
        return self.statistics

    def block(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(obs, act, target)`` float32 of block ``index``; targets normalised and clipped."""
        if self.statistics is None:
            raise RuntimeError("call fit_statistics() before reading blocks")
        if self.in_memory:
            obs, act = self.inputs(index)
            if index in self._ok:
                obs, act = obs[self._ok[index]], act[self._ok[index]]
            return obs.astype(np.float32), act.astype(np.float32), self._targets[index]
        obs, act, next_obs = self.raw_block(index)  # regenerated from (seed, index)
        return (
            obs.astype(np.float32),
            act.astype(np.float32),
            self.statistics.normalise(next_obs, self.obs_clip, in_place=True),
        )

    # the names before blocks were called blocks (issue 16); tests/test_formulas_distill.py reads them
    n_chunks = n_blocks
    chunk = block
