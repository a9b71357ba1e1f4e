"""``prodvi report``'s statistics (``experiments.report.aggregate``): IQM and stratified bootstrap CIs
against hand-computed cases and rliable, and the score-at-budget rule (no training)."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_prodvi.experiments.report import aggregate

REPS = 300


def test_iqm_of_a_two_task_four_run_matrix_is_the_mean_of_the_middle_four():
    scores = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [4.0, 40.0]])  # (runs, tasks)
    # sorted: 1 2 | 3 4 10 20 | 30 40 -> (3 + 4 + 10 + 20) / 4
    assert aggregate.iqm(scores) == pytest.approx(9.25)
    assert aggregate.mean(scores) == pytest.approx(13.75)
    est = aggregate.interval_estimates({"v": scores}, reps=REPS)["v"]
    assert est["iqm"].point == pytest.approx(9.25) and est["mean"].point == pytest.approx(13.75)


@pytest.mark.parametrize("shape", [(5, 1), (3, 2), (5, 3), (10, 7)])
def test_iqm_equals_rliable_aggregate_iqm(shape):
    from rliable import metrics

    scores = np.random.default_rng(sum(shape)).normal(size=shape)
    assert aggregate.iqm(scores) == pytest.approx(metrics.aggregate_iqm(scores), abs=1e-12)


def test_all_equal_scores_give_a_zero_width_ci_at_the_value():
    est = aggregate.interval_estimates({"v": np.full((5, 3), 0.7)}, reps=REPS)["v"]
    for e in est.values():
        assert (e.point, e.lo, e.hi) == pytest.approx((0.7, 0.7, 0.7))


def test_stratified_bootstrap_never_mixes_tasks():
    # task A all 0, task B all 1: every resample of runs within each task has mean exactly 0.5
    # (an unstratified bootstrap over the 6 cells would give a wide interval)
    scores = np.array([[0.0, 1.0]] * 3)
    est = aggregate.interval_estimates({"v": scores}, reps=REPS)["v"]
    assert (est["mean"].lo, est["mean"].hi) == (0.5, 0.5)
    assert (est["iqm"].lo, est["iqm"].hi) == (0.5, 0.5)


def test_two_runs_zero_and_one_give_the_full_unit_interval():
    # resampled means are 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4: the 2.5% and 97.5%
    # percentiles are 0 and 1
    est = aggregate.interval_estimates({"v": np.array([[0.0], [1.0]])}, ("mean",), reps=2000)["v"]["mean"]
    assert (est.point, est.lo, est.hi) == (0.5, 0.0, 1.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_skewed_mean_has_the_percentile_interval_of_its_exact_bootstrap_distribution(seed):
    # one task, runs {0, 0, 3}: a resample's mean is 0, 1, 2 or 3 with probabilities 8/27, 12/27,
    # 6/27, 1/27. Percentile 95% CI: the 2.5% and 97.5% quantiles, [0, 3] (P(3) = 3.7% > 2.5%);
    # the basic bootstrap would reflect them about the point 1, [-1, 2]. A 90% CI ends at 2
    # (P(3) < 5%). Of 10000 reps, about 370 +- 19 are 3: the upper ends need >= 251 (95%) and
    # <= 499 (90%), 6 sd away. The seeds are fixed (the code seeds numpy), so the test is deterministic.
    scores, reps = np.array([[0.0], [0.0], [3.0]]), 10_000
    est = aggregate.interval_estimates({"v": scores}, ("mean",), reps=reps, seed=seed)["v"]["mean"]
    assert (est.point, est.lo, est.hi) == (1.0, 0.0, 3.0)
    est90 = aggregate.interval_estimates({"v": scores}, ("mean",), reps=reps, seed=seed, confidence=0.9)["v"]["mean"]
    assert (est90.lo, est90.hi) == (0.0, 2.0)
    point, lo, hi = aggregate.curve_estimates(scores[..., None], "mean", reps=reps, seed=seed)
    assert (point[0], lo[0], hi[0]) == (1.0, 0.0, 3.0)


def test_ci_contains_the_point_estimate_and_a_fixed_seed_reproduces_it():
    rng = np.random.default_rng(3)
    scores = rng.normal(size=(5, 4))
    a = aggregate.interval_estimates({"v": scores, "w": scores + 1}, reps=REPS, seed=7)
    b = aggregate.interval_estimates({"v": scores}, reps=REPS, seed=7)  # other keys do not shift it
    c = aggregate.interval_estimates({"v": scores}, reps=REPS, seed=8)
    np.random.seed(5)
    expected = np.random.random()
    np.random.seed(5)
    aggregate.interval_estimates({"v": scores}, reps=REPS, seed=7)
    assert np.random.random() == expected  # the caller's global numpy state is left alone
    for m in aggregate.METRICS:
        e = a["v"][m]
        assert e.lo < e.point < e.hi
        assert e == b["v"][m]
    assert c["v"]["mean"] != a["v"]["mean"]


def test_curve_estimates_match_the_pointwise_aggregates():
    scores = np.arange(24, dtype=float).reshape(3, 2, 4)  # (runs, tasks, points)
    point, lo, hi = aggregate.curve_estimates(scores, "iqm", reps=REPS)
    for i in range(4):
        assert point[i] == pytest.approx(aggregate.iqm(scores[..., i]))
    assert np.all(lo <= point) and np.all(point <= hi)


def test_the_iqm_curve_is_the_iqm_at_each_point_not_the_mean():
    scores = np.array([[0.0, 1.0], [0.0, 2.0], [0.0, 3.0], [100.0, 40.0]])[:, None, :]  # (4 runs, 1 task, 2 points)
    point, lo, hi = aggregate.curve_estimates(scores, "iqm", reps=REPS)
    assert list(point) == [0.0, 2.5]  # middle two of 0 0 0 100 and of 1 2 3 40; the means are 25 and 11.5
    assert list(aggregate.curve_estimates(scores, "mean", reps=REPS)[0]) == [25.0, 11.5]
    assert np.all(lo <= point) and np.all(point <= hi)


def test_interval_estimates_reject_bad_input():
    with pytest.raises(ValueError, match="shape"):
        aggregate.interval_estimates({"v": np.ones(3)})
    with pytest.raises(ValueError, match="NaN"):
        aggregate.interval_estimates({"v": np.array([[np.nan, 1.0]])})


def test_score_at_budget_takes_the_largest_step_at_or_below_it():
    steps, scores = [10_000, 5_000, 20_000, 15_000], [2.0, 1.0, 4.0, 3.0]
    assert aggregate.score_at_budget(steps, scores, 12_500) == (10_000, 2.0)
    assert aggregate.score_at_budget(steps, scores, 15_000) == (15_000, 3.0)
    assert aggregate.score_at_budget(steps, scores, 1e9) == (20_000, 4.0)
    assert aggregate.score_at_budget(steps, scores, 4_999) is None
    assert aggregate.score_at_budget([5, 5], [1.0, 9.0], 5) == (5, 9.0)  # a repeated step keeps its last
    grid = aggregate.scores_on_grid(steps, scores, [0, 5_000, 19_999])
    assert np.isnan(grid[0]) and list(grid[1:]) == [1.0, 3.0]
