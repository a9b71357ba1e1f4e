"""The paired statistics of ``prodvi report``: the same seeds under a variant and its base.

A variant ``X+prodvi...`` (``backbone+prodvi``, ``noaux+prodvi#2``, ...) is paired with ``X`` on
the same task: a *pair* is one seed that both ran to the budget. Per task, pair and budget, in
raw episode return (the units of the paper's cells), as declared in
``results/walker2d_250k/PLAN.md`` ("Secondary statistics"):

* the **score at the budget** (:func:`sb3_prodvi.experiments.report.aggregate.score_at_budget`);
* the **final-window mean** (:func:`window_mean`): the mean of a run's last ``window`` evaluations
  at or before the budget, each the mean of its episodes;
* the **AUC** (:func:`auc_mean`): the mean of every evaluation score from the first one to the
  budget, i.e. the area under the curve divided by its width, in return units;
* each one's **paired difference** (variant - base, same seed; :func:`paired_differences`), its
  mean over pairs with a 95% percentile bootstrap CI that resamples pairs (:func:`mean_estimate`,
  rliable, as :mod:`sb3_prodvi.experiments.report.aggregate`), and each variant's mean over those seeds;
* the **probability of improvement** P(variant > base) on the final-window means
  (:func:`improvement_probability`): rliable's ``metrics.probability_of_improvement`` (a
  Mann-Whitney statistic over the two sets of runs, not paired) with rliable's bootstrap CI;
* the **verdict** (:func:`verdict`) of the PLAN's "What will count as what", where the paper has
  both cells: G is half the paper's gap at that task and budget.

Pure functions on numbers, then :func:`paired_table`, which takes a section's runs for
:mod:`sb3_prodvi.experiments.report.build`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sb3_prodvi.experiments.report import aggregate
from sb3_prodvi.experiments.report.aggregate import Estimate
from sb3_prodvi.experiments.report.budgets import budget_step
from sb3_prodvi.hyperparams import PROTOCOL

__all__ = [
    "PLAN",
    "auc_mean",
    "base_of",
    "half_paper_gap",
    "improvement_probability",
    "mean_estimate",
    "paired_differences",
    "paired_table",
    "verdict",
    "window_mean",
]

#: Where the statistics and the decision rule are declared.
PLAN = "results/walker2d_250k/PLAN.md"
REPRODUCES, AGAINST, INCONCLUSIVE = "reproduces the gain", "counts against the gain", "inconclusive"


def base_of(variant: str, variants: Sequence[str]) -> str | None:
    """The variant ``variant`` pairs with: ``X`` for ``X+prodvi...`` when ``X`` is among ``variants``."""
    base = variant.split("+prodvi", 1)[0]
    return base if base != variant and base in variants else None


def _up_to(steps: ArrayLike, scores: ArrayLike, step: float) -> np.ndarray:
    """The scores of the evaluations at or before ``step``, in step order."""
    at, values = np.asarray(steps), np.asarray(scores, dtype=np.float64)
    if at.shape != values.shape:
        raise ValueError(f"{at.size} steps but {values.size} scores")
    order = np.argsort(at, kind="stable")
    return values[order][at[order] <= step]


def window_mean(steps: ArrayLike, scores: ArrayLike, step: float, window: int) -> float | None:
    """The mean of the last ``window`` evaluations at or before ``step`` (at 250k with an evaluation
    every 5k and ``window`` 10: those at 205k, ..., 250k); None if fewer than ``window`` are."""
    if window < 1:
        raise ValueError(f"window must be >= 1 evaluation, got {window}")
    kept = _up_to(steps, scores, step)
    return float(np.mean(kept[-window:])) if len(kept) >= window else None


def auc_mean(steps: ArrayLike, scores: ArrayLike, step: float) -> float | None:
    """The mean of every evaluation from the first to ``step`` (5k, 10k, ..., 250k): the area under
    the learning curve divided by its width, in return units; None if no evaluation is at or before it."""
    kept = _up_to(steps, scores, step)
    return float(np.mean(kept)) if len(kept) else None


def paired_differences(variant: Mapping[int, float], base: Mapping[int, float]) -> tuple[list[int], np.ndarray]:
    """``(seeds, variant[seed] - base[seed])`` over the seeds both have, in seed order."""
    seeds = sorted(set(variant) & set(base))
    return seeds, np.array([variant[s] - base[s] for s in seeds], dtype=np.float64)


def mean_estimate(
    values: ArrayLike, reps: int = PROTOCOL.bootstrap_reps, seed: int = 0, confidence: float = PROTOCOL.confidence
) -> Estimate:
    """The mean of ``values`` (one per seed or per pair) with a percentile bootstrap CI resampling
    them: rliable's bootstrap of :func:`sb3_prodvi.experiments.report.aggregate.interval_estimates`."""
    matrix = np.asarray(values, dtype=np.float64).reshape(-1, 1)  # (runs or pairs, one task)
    return aggregate.interval_estimates({"x": matrix}, ("mean",), reps, seed, confidence)["x"]["mean"]


def improvement_probability(
    variant: ArrayLike,
    base: ArrayLike,
    reps: int = PROTOCOL.bootstrap_reps,
    seed: int = 0,
    confidence: float = PROTOCOL.confidence,
) -> Estimate:
    """P(variant > base): rliable's ``metrics.probability_of_improvement`` on one task's runs (ties
    count half), with rliable's percentile bootstrap CI resampling each set of runs on its own."""
    x = np.asarray(variant, dtype=np.float64).reshape(-1, 1)
    y = np.asarray(base, dtype=np.float64).reshape(-1, 1)
    if not (x.size and y.size and np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("probability of improvement: each set needs >= 1 finite score")
    _, rl_metrics = aggregate._rliable()
    points, cis = aggregate._bootstrap(
        [x, y], lambda a, b: np.array([rl_metrics.probability_of_improvement(a, b)]), reps, seed, confidence
    )
    return Estimate(float(np.ravel(points)[0]), float(cis[0, 0]), float(cis[1, 0]))


def half_paper_gap(family: str, task: str, variant: str, base: str, budget: float) -> dict[str, float] | None:
    """``{"variant", "base", "gap", "G"}`` from the paper's cells (mean raw returns) of the two
    variants, G = gap / 2; None where the paper lacks either cell or shows no gain (gap <= 0)."""
    from sb3_prodvi.paper_results import paper_cell

    if budget <= 1:
        return None
    cells = paper_cell(family, task, variant, budget), paper_cell(family, task, base, budget)
    if cells[0] is None or cells[1] is None or cells[0].mean <= cells[1].mean:
        return None
    gap = cells[0].mean - cells[1].mean
    return {"variant": cells[0].mean, "base": cells[1].mean, "gap": gap, "G": gap / 2}


def verdict(window_diff: Estimate, budget_diff: float, G: float) -> tuple[str, str]:
    """``(outcome, why)`` by the PLAN's rule on the paired difference of the final-window means
    (``window_diff``: mean and 95% CI) and that of the scores at the budget (``budget_diff``):

    * reproduces the gain: CI lower end > 0, mean >= G, and ``budget_diff`` > 0;
    * counts against it: the CI's upper end < G (a gain of G or more is ruled out);
    * inconclusive: anything else.
    """
    ci = f"Δ window mean {window_diff.point:+.0f} [{window_diff.lo:+.0f}, {window_diff.hi:+.0f}], G = {G:.1f}"
    if window_diff.lo > 0 and window_diff.point >= G and budget_diff > 0:
        return REPRODUCES, f"{ci}: CI above 0, mean >= G, Δ at the budget {budget_diff:+.0f} > 0"
    if window_diff.hi < G:
        return AGAINST, f"{ci}: the whole CI is below G"
    fails = [
        why
        for bad, why in (
            (window_diff.lo <= 0, "CI reaches 0"),
            (window_diff.point < G, "mean < G"),
            (budget_diff <= 0, f"Δ at the budget {budget_diff:+.0f} <= 0"),
        )
        if bad
    ]
    return INCONCLUSIVE, f"{ci}: {', '.join(fails)}, and the CI reaches G"


def _stat(variant: Mapping[int, float], base: Mapping[int, float], reps: int, seed: int) -> dict[str, Any]:
    """Per-seed values of both variants, their paired differences, and each one's mean with a CI."""
    seeds, diff = paired_differences(variant, base)
    return {
        "base": [base[s] for s in seeds],
        "variant": [variant[s] for s in seeds],
        "diff": diff.tolist(),
        "base_mean": mean_estimate([base[s] for s in seeds], reps, seed).as_dict(),
        "variant_mean": mean_estimate([variant[s] for s in seeds], reps, seed).as_dict(),
        "diff_mean": mean_estimate(diff, reps, seed).as_dict(),
    }


def _per_seed(runs: list, budget: float, window: int) -> tuple[dict[str, dict[int, float]], dict[int, tuple[int, int]]]:
    """``{stat: {seed: value}}`` in raw returns for the runs that got to ``budget``, and each seed's window span."""
    out: dict[str, dict[int, float]] = {"at_budget": {}, "window_mean": {}, "auc": {}}
    spans = {}
    for r in runs:
        step = budget_step(budget, r.steps)
        hit = aggregate.score_at_budget(r.eval_steps, r.scores, step)
        auc = auc_mean(r.eval_steps, r.scores, step)
        if hit is None or auc is None or r.reached < step:
            continue
        out["at_budget"][r.seed], out["auc"][r.seed] = hit[1], auc
        w = window_mean(r.eval_steps, r.scores, step, window)
        if w is not None:
            out["window_mean"][r.seed] = w
            kept = np.sort(r.eval_steps[r.eval_steps <= step])[-window:]
            spans[r.seed] = (int(kept[0]), int(kept[-1]))
    return out, spans


def paired_table(
    groups: Mapping[str, Mapping[str, list]],
    budget: float,
    window: int = PROTOCOL.final_window,
    reps: int = PROTOCOL.bootstrap_reps,
    seed: int = 0,
) -> tuple[list[dict[str, Any]], list[str]]:
    """The paired statistics of one section at one budget, and notes.

    :param groups: ``{variant: {task: runs}}`` (:class:`sb3_prodvi.experiments.report.runs.Run`).
    :return: one entry per (task, variant with a base) that has a pair, for ``report.json``.
    """
    entries, notes = [], []
    for variant, tasks in groups.items():
        base = base_of(variant, list(groups))
        if base is None:
            continue
        for task, runs in tasks.items():
            if task not in groups[base]:
                continue
            ours, spans = _per_seed(runs, budget, window)
            theirs, base_spans = _per_seed(groups[base][task], budget, window)
            seeds = sorted(set(ours["at_budget"]) & set(theirs["at_budget"]))
            if not seeds:
                continue
            entry: dict[str, Any] = {
                "task": task,
                "variant": variant,
                "base": base,
                "seeds": seeds,
                "n_pairs": len(seeds),
                "window": window,
                "window_mean": None,
                "p_improvement": None,
                "paper": None,
                "verdict": None,
            }
            for key in ("at_budget", "auc"):
                entry[key] = _stat(ours[key], theirs[key], reps, seed)
            short = [s for s in seeds if s not in ours["window_mean"] or s not in theirs["window_mean"]]
            if short:  # all pairs or none: a window statistic over fewer pairs would not be the others'
                notes.append(
                    f"{variant} vs {base} on {task}: seed(s) {', '.join(map(str, short))} have fewer than "
                    f"{window} evaluations at or before this budget: no final-window statistics (--window)"
                )
                entries.append(entry)
                continue
            entry["window_mean"] = _stat(ours["window_mean"], theirs["window_mean"], reps, seed)
            every = [spans[s] for s in seeds] + [base_spans[s] for s in seeds]
            entry["window_mean"]["span"] = [min(a for a, _ in every), max(b for _, b in every)]
            entry["p_improvement"] = improvement_probability(
                entry["window_mean"]["variant"], entry["window_mean"]["base"], reps, seed
            ).as_dict()
            paper = half_paper_gap(runs[0].family, task, variant, base, budget)
            if paper is not None:
                outcome, why = verdict(
                    Estimate(**entry["window_mean"]["diff_mean"]), entry["at_budget"]["diff_mean"]["point"], paper["G"]
                )
                entry["paper"], entry["verdict"] = paper, {"outcome": outcome, "why": why, "rule": PLAN}
            entries.append(entry)
    return entries, notes
