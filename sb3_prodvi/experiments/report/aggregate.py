"""The statistics of ``prodvi report``: IQM, stratified bootstrap CIs and the score-at-budget rule.

Pure functions on numpy arrays (no files, no plots), following Agarwal et al. (2021), *Deep RL
at the Edge of the Statistical Precipice*, as the paper does:

* a score matrix has shape ``(n_runs, n_tasks)`` (rliable's layout), optionally ``(..., n_points)``
  for learning curves;
* ``iqm`` is the interquartile mean, the 25% trimmed mean over *all* runs x tasks;
* :func:`interval_estimates` gives percentile 95% CIs from a *stratified* bootstrap: runs are
  resampled with replacement within each task (the task set is fixed), via rliable's
  ``library.get_interval_estimates`` seeded with ``np.random.RandomState(seed)`` (and the global
  numpy seed, which rliable 1.2 actually draws from, restored afterwards). Every key gets a fresh
  seed, so a variant's CI does not depend on which other variants are in the report;
* the score of a run at a budget is its evaluation at the largest step <= the budget
  (:func:`score_at_budget`), the mean over that evaluation's episodes.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from sb3_prodvi._extras import require
from sb3_prodvi.hyperparams import PROTOCOL

__all__ = [
    "METRICS",
    "Estimate",
    "curve_estimates",
    "interval_estimates",
    "iqm",
    "mean",
    "score_at_budget",
    "scores_on_grid",
]


def _trimmed(values: np.ndarray) -> np.ndarray:
    """The 25% trimmed mean along axis 0, cutting ``int(0.25 * n)`` values at each end: what
    ``scipy.stats.trim_mean(..., 0.25)`` (and so rliable's ``aggregate_iqm``) computes, ~30x faster,
    which matters inside a bootstrap of thousands of replications."""
    n = values.shape[0]
    cut = int(0.25 * n)
    return np.mean(np.sort(values, axis=0)[cut : n - cut], axis=0)


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% of all entries (25% cut at each end)."""
    return float(_trimmed(np.asarray(scores, dtype=np.float64).ravel()))


def mean(scores: np.ndarray) -> float:
    """Mean over all entries (runs x tasks)."""
    return float(np.mean(np.asarray(scores, dtype=np.float64)))


#: The aggregate metrics of the report, in table order.
METRICS: tuple[str, ...] = ("mean", "iqm")


class Estimate(NamedTuple):
    """A point estimate and its confidence interval ``[lo, hi]``."""

    point: float
    lo: float
    hi: float

    def as_dict(self) -> dict[str, float]:
        """``{"point", "lo", "hi"}`` for report.json."""
        return self._asdict()


def _rliable():
    library = require("rliable.library", "plots", "bootstrap confidence intervals (prodvi report)")
    metrics = require("rliable.metrics", "plots", "bootstrap confidence intervals (prodvi report)")
    return library, metrics


def _bootstrap(
    scores: np.ndarray | list[np.ndarray], func, reps: int, seed: int, confidence: float
) -> tuple[np.ndarray, np.ndarray]:
    """rliable's stratified percentile bootstrap of ``func`` on one ``(runs, tasks, ...)`` array, or on
    a list of them, each resampled on its own (``func(*arrays)``: rliable's StratifiedIndependentBootstrap)."""
    library, _ = _rliable()
    # rliable 1.2's StratifiedBootstrap.update_indices draws the resampled run indices from the
    # *global* np.random (np.random.choice), ignoring random_state: seed the global state for the
    # call, and put the caller's state back afterwards.
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():  # arch 7 deprecates RandomState (rliable 1.2 still passes one)
            warnings.simplefilter("ignore", FutureWarning)
            points, intervals = library.get_interval_estimates(
                {"x": scores},
                func,
                method="percentile",
                task_bootstrap=False,
                reps=reps,
                confidence_interval_size=confidence,
                random_state=np.random.RandomState(seed),
            )
    finally:
        np.random.set_state(saved)
    return np.asarray(points["x"]), np.asarray(intervals["x"])


def _check_matrix(key: str, scores: np.ndarray) -> np.ndarray:
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim < 2 or scores.shape[0] < 1 or scores.shape[1] < 1:
        raise ValueError(f"{key!r}: scores must have shape (n_runs >= 1, n_tasks >= 1, ...), got {scores.shape}")
    if not np.all(np.isfinite(scores)):
        raise ValueError(f"{key!r}: scores contain NaN or inf")
    return scores


def interval_estimates(
    score_dict: Mapping[str, np.ndarray],
    metrics: Sequence[str] = METRICS,
    reps: int = PROTOCOL.bootstrap_reps,
    seed: int = 0,
    confidence: float = PROTOCOL.confidence,
) -> dict[str, dict[str, Estimate]]:
    """Aggregate mean / IQM with stratified bootstrap CIs for each key's ``(n_runs, n_tasks)`` matrix.

    :param score_dict: e.g. ``{variant: scores}``; every task of a matrix must have the same number
        of runs (use the common minimum, see :mod:`sb3_prodvi.experiments.report.build`).
    :param metrics: a subset of :data:`METRICS`.
    :param reps: bootstrap replications.
    :param seed: each key's bootstrap uses ``np.random.RandomState(seed)``.
    :param confidence: CI coverage.
    :return: ``{key: {metric: Estimate(point, lo, hi)}}``.
    """
    _, rl_metrics = _rliable()
    funcs = {"mean": rl_metrics.aggregate_mean, "iqm": iqm}  # iqm == rl_metrics.aggregate_iqm, faster
    unknown = [m for m in metrics if m not in funcs]
    if unknown:
        raise ValueError(f"unknown metrics {unknown}; known: {list(funcs)}")
    out: dict[str, dict[str, Estimate]] = {}
    for key, scores in score_dict.items():
        scores = _check_matrix(key, scores)
        points, cis = _bootstrap(scores, lambda x: np.array([funcs[m](x) for m in metrics]), reps, seed, confidence)
        out[key] = {m: Estimate(float(points[i]), float(cis[0, i]), float(cis[1, i])) for i, m in enumerate(metrics)}
    return out


def curve_estimates(
    scores: np.ndarray,
    metric: str = "iqm",
    reps: int = PROTOCOL.bootstrap_reps,
    seed: int = 0,
    confidence: float = PROTOCOL.confidence,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A learning curve with a CI band: ``metric`` over runs x tasks at each point.

    :param scores: ``(n_runs, n_tasks, n_points)``.
    :return: ``(point, lo, hi)``, each of length ``n_points``; the same stratified bootstrap as
        :func:`interval_estimates`, pointwise: rliable 1.2 draws the resampled runs independently
        for every (task, point) cell, so each point's band is its own CI (not a band of whole
        resampled curves).
    """
    scores = _check_matrix("curve", scores)
    if scores.ndim != 3:
        raise ValueError(f"curve scores must have shape (n_runs, n_tasks, n_points), got {scores.shape}")
    flat = {
        "mean": lambda x: np.mean(x.reshape(-1, x.shape[-1]), axis=0),
        "iqm": lambda x: _trimmed(x.reshape(-1, x.shape[-1])),
    }
    if metric not in flat:
        raise ValueError(f"unknown metric {metric!r}; known: {list(flat)}")
    points, cis = _bootstrap(scores, flat[metric], reps, seed, confidence)
    return points, cis[0], cis[1]


def score_at_budget(
    steps: Sequence[int] | np.ndarray, scores: Sequence[float] | np.ndarray, budget_step: float
) -> tuple[int, float] | None:
    """The evaluation at the largest step <= ``budget_step``: ``(step, score)``, or None if none is.

    :param steps: evaluation steps (any order; a repeated step keeps its last score).
    :param scores: each evaluation's score (mean over its episodes).
    """
    if len(steps) != len(scores):
        raise ValueError(f"{len(steps)} steps but {len(scores)} scores")
    best: tuple[int, float] | None = None
    for step, score in zip(steps, scores, strict=True):
        if step <= budget_step and (best is None or step >= best[0]):
            best = (int(step), float(score))
    return best


def scores_on_grid(
    steps: Sequence[int] | np.ndarray, scores: Sequence[float] | np.ndarray, grid: Sequence[float] | np.ndarray
) -> np.ndarray:
    """:func:`score_at_budget` at each grid step; NaN where no evaluation is at or before it."""
    out = np.full(len(grid), np.nan)
    for i, g in enumerate(grid):
        hit = score_at_budget(steps, scores, g)
        if hit is not None:
            out[i] = hit[1]
    return out
