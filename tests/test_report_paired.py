"""``prodvi report``'s paired statistics (``results/walker2d_250k/PLAN.md``, "Secondary statistics" and
"What will count as what"): each formula on a fixed small array against a hand computation, then a
whole report from hand-written run folders (no training)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sb3_prodvi.experiments.report import paired
from sb3_prodvi.experiments.report.aggregate import Estimate
from sb3_prodvi.experiments.report.build import build_report, load_runs, write_report

REPS = 300


# ---------------------------------------------------------------------------- the formulas


def test_the_window_mean_is_the_mean_of_the_last_evaluations_at_or_before_the_budget():
    steps = [50, 10, 20, 30, 40, 60]  # any order; 60 is past the budget
    scores = [5.0, 1.0, 2.0, 3.0, 40.0, 600.0]
    # at 50 the last three are at 30, 40, 50: (3 + 40 + 5) / 3; the one at 60 is not among them
    assert paired.window_mean(steps, scores, 50, 3) == pytest.approx(16.0)
    assert paired.window_mean(steps, scores, 49, 3) == pytest.approx((2.0 + 3.0 + 40.0) / 3)  # 50 is past 49
    assert paired.window_mean(steps, scores, 50, 1) == pytest.approx(5.0)  # the score at the budget
    assert paired.window_mean(steps, scores, 50, 5) == pytest.approx(51.0 / 5)
    assert paired.window_mean(steps, scores, 50, 6) is None  # only 5 evaluations up to 50
    with pytest.raises(ValueError, match="window must be >= 1"):
        paired.window_mean(steps, scores, 50, 0)
    with pytest.raises(ValueError, match="3 steps but 2 scores"):
        paired.window_mean([1, 2, 3], [1.0, 2.0], 3, 1)


def test_the_window_of_ten_at_250k_is_205k_to_250k():
    steps = np.arange(5_000, 300_001, 5_000)
    scores = steps / 1000.0  # 5, 10, ..., 300
    assert paired.window_mean(steps, scores, 250_000, 10) == pytest.approx(np.mean(np.arange(205, 251, 5)))


def test_the_auc_is_the_mean_of_every_evaluation_up_to_the_budget_not_the_trapezoid():
    steps, scores = [10, 20, 30, 40], [0.0, 0.0, 3.0, 100.0]
    # mean of 0, 0, 3 = 1 (the trapezoid over its width would be (0 + 1.5) / 2 = 0.75)
    assert paired.auc_mean(steps, scores, 30) == pytest.approx(1.0)
    assert paired.auc_mean(steps, scores, 35) == pytest.approx(1.0)
    assert paired.auc_mean(steps, scores, 40) == pytest.approx(103.0 / 4)
    assert paired.auc_mean(steps, scores, 9) is None


def test_paired_differences_pair_by_seed_variant_minus_base():
    variant = {99: 10.0, 42: 5.0, 7: 100.0}  # seed 7 has no base run
    base = {42: 1.0, 99: 12.0, 3: -50.0}  # seed 3 has no variant run
    seeds, diff = paired.paired_differences(variant, base)
    assert seeds == [42, 99] and diff.tolist() == [4.0, -2.0]


def test_the_mean_difference_has_the_percentile_interval_of_its_exact_bootstrap_distribution():
    # two pairs, differences 0 and 1: resampled means 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4
    assert tuple(paired.mean_estimate([0.0, 1.0], reps=2000)) == (0.5, 0.0, 1.0)
    # three pairs {0, 0, 3}: means 0, 1, 2, 3 with probabilities 8/27, 12/27, 6/27, 1/27 (3.7% > 2.5%)
    assert tuple(paired.mean_estimate([0.0, 0.0, 3.0], reps=10_000)) == (1.0, 0.0, 3.0)
    assert tuple(paired.mean_estimate([0.0, 0.0, 3.0], reps=10_000, confidence=0.9)) == (1.0, 0.0, 2.0)
    a, b = paired.mean_estimate([1.0, 5.0, 2.0, 8.0], reps=REPS), paired.mean_estimate([1.0, 5.0, 2.0, 8.0], reps=REPS)
    assert a == b and a.lo < a.point == 4.0 < a.hi  # seeded: the same CI twice


def _mann_whitney(x, y) -> float:
    """P(X > Y) counted over every pair of runs, a tie counting half."""
    return sum((xi > yi) + 0.5 * (xi == yi) for xi in x for yi in y) / (len(x) * len(y))


def test_probability_of_improvement_is_the_mann_whitney_count():
    x, y = [1.0, 2.0, 3.0, 3.0], [0.0, 3.0, 5.0]
    assert _mann_whitney(x, y) == pytest.approx(5 / 12)  # 1 + 1 + 1.5 + 1.5 of 12
    est = paired.improvement_probability(x, y, reps=REPS)
    assert est.point == pytest.approx(5 / 12) and est.lo <= est.point <= est.hi
    assert paired.improvement_probability(y, x, reps=REPS).point == pytest.approx(7 / 12)  # the other way round
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=5), rng.normal(0.5, size=5)
    assert paired.improvement_probability(x, y, reps=REPS).point == pytest.approx(_mann_whitney(x, y))
    # every variant run above every base run: every resample too
    assert tuple(paired.improvement_probability([5.0, 6.0], [1.0, 2.0, 3.0], reps=REPS)) == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="each set needs"):
        paired.improvement_probability([], [1.0])


def test_probability_of_improvement_resamples_each_set_on_its_own():
    # variant {1}, base {0, 2}: a resample of the base is {0, 0}, {0, 2} or {2, 2} (1/4, 1/2, 1/4), so P
    # is 1, 0.5 or 0: the 95% percentile interval is [0, 1] around 0.5
    assert tuple(paired.improvement_probability([1.0], [0.0, 2.0], reps=2000)) == (0.5, 0.0, 1.0)


def test_base_of_pairs_a_prodvi_variant_with_its_backbone():
    variants = [
        "noaux",
        "backbone",
        "backbone+prodvi",
        "backbone+prodvi#2",
        "backbone+prodvi[n=10,shrink_alpha=1]",
        "noaux+prodvi",
        "deep",
    ]
    assert [paired.base_of(v, variants) for v in variants] == [None, None, "backbone", "backbone", "backbone", "noaux", None]
    assert paired.base_of("noaux+prodvi", ["backbone", "noaux+prodvi"]) is None  # its base did not run


def test_half_the_papers_gap():
    assert paired.half_paper_gap("td3", "Hopper-v5", "backbone+prodvi", "backbone", 250_000) == {
        "variant": 2883.0,
        "base": 1550.0,
        "gap": 1333.0,
        "G": 666.5,
    }
    assert paired.half_paper_gap("td3", "Walker2d-v5", "backbone+prodvi", "backbone", 250_000)["G"] == 901.0  # PLAN
    assert paired.half_paper_gap("td3", "Hopper-v5", "backbone+prodvi", "backbone", 100_000) is None  # no cell
    assert paired.half_paper_gap("td3", "Hopper-v5", "backbone+prodvi", "backbone", 1.0) is None  # a fraction
    # Humanoid at 0.5M: the paper's +ProDVI is below its backbone (9039 < 9201): no gain to reproduce
    assert paired.half_paper_gap("td3", "Humanoid-v5", "backbone+prodvi", "backbone", 500_000) is None


@pytest.mark.parametrize(
    "window_diff, at_budget, outcome",
    [
        (Estimate(1000.0, 100.0, 1900.0), 50.0, paired.REPRODUCES),
        (Estimate(667.0, 1.0, 1300.0), 1.0, paired.REPRODUCES),  # mean exactly G: at least G
        (Estimate(1000.0, 100.0, 1900.0), -10.0, paired.INCONCLUSIVE),  # the score at the budget says the opposite
        (Estimate(1000.0, 100.0, 1900.0), 0.0, paired.INCONCLUSIVE),  # ... or nothing
        (Estimate(1000.0, 0.0, 1900.0), 50.0, paired.INCONCLUSIVE),  # CI reaches 0
        (Estimate(660.0, 100.0, 1900.0), 50.0, paired.INCONCLUSIVE),  # mean below G
        (Estimate(300.0, -200.0, 900.0), 50.0, paired.INCONCLUSIVE),
        (Estimate(300.0, -200.0, 666.0), 50.0, paired.AGAINST),  # the whole CI below G
        (Estimate(300.0, 100.0, 500.0), 50.0, paired.AGAINST),  # a gain, but ruled out at G
        (Estimate(300.0, -200.0, 667.0), 50.0, paired.INCONCLUSIVE),  # the CI touches G
    ],
)
def test_the_plans_decision_rule(window_diff, at_budget, outcome):
    got, why = paired.verdict(window_diff, at_budget, 667.0)
    assert got == outcome and "G = 667.0" in why


def _hopper_run(variant: str, seed: int, steps, scores):
    """A finished TD3 Hopper-v5 run planned for its last evaluation step, scoring ``scores`` at ``steps``."""
    from sb3_prodvi.experiments.report.runs import Run

    at = np.array(steps)
    return Run(
        f"{variant}/{seed}", "Hopper-v5", "prodvi_td3", variant, seed, int(at[-1]), True, at, np.array(scores, dtype=float)
    )


def test_the_probability_of_improvement_is_on_the_window_means_not_the_scores_at_the_budget():
    def run(variant, seed, scores):
        return _hopper_run(variant, seed, [10, 20, 30], scores)

    groups = {
        "backbone": {"Hopper-v5": [run("backbone", s, [5.0, 0.0, 100.0]) for s in (1, 2)]},
        "backbone+prodvi": {"Hopper-v5": [run("backbone+prodvi", s, [0.0, 80.0, 60.0]) for s in (1, 2)]},
    }
    (entry,), notes = paired.paired_table(groups, 30, window=2, reps=REPS)
    assert notes == [] and entry["seeds"] == [1, 2]
    assert entry["window_mean"]["diff"] == [20.0, 20.0]  # 70 - 50: the variant is ahead over the window
    assert entry["at_budget"]["diff"] == [-40.0, -40.0]  # 60 - 100: behind at the budget itself
    assert entry["auc"]["diff"] == pytest.approx([140 / 3 - 35] * 2)  # (0 + 80 + 60) / 3 - (5 + 0 + 100) / 3
    assert entry["p_improvement"]["point"] == 1.0


@pytest.mark.parametrize(
    "base_scores, variant_scores, window_diff, budget_diff, outcome, because",
    [
        # Δ window mean 650 < G rules the gain out; Δ at the budget (1000 >= G) alone would reproduce it
        ([0.0, 1000.0, 1000.0], [0.0, 1300.0, 2000.0], 650.0, 1000.0, paired.AGAINST, "the whole CI is below G"),
        # Δ window mean 1000 >= G, but Δ at the budget -1000: inconclusive (swapped, it would count against,
        # and the window's Δ in place of the budget's would reproduce)
        ([0.0, 1000.0, 3000.0], [0.0, 4000.0, 2000.0], 1000.0, -1000.0, paired.INCONCLUSIVE, "Δ at the budget -1000 <= 0"),
    ],
)
def test_the_report_decides_on_the_window_means_difference_and_checks_the_sign_at_the_budget(
    base_scores, variant_scores, window_diff, budget_diff, outcome, because
):
    # the PLAN: the CI and the G test are on the final-window means; the difference at the budget only needs to be > 0
    steps = [230_000, 240_000, 250_000]
    groups = {
        variant: {"Hopper-v5": [_hopper_run(variant, s, steps, np.add(scores, 100.0 * s)) for s in (1, 2)]}
        for variant, scores in (("backbone", base_scores), ("backbone+prodvi", variant_scores))
    }
    (entry,), _ = paired.paired_table(groups, 250_000, window=2, reps=REPS)
    assert entry["window_mean"]["diff"] == pytest.approx([window_diff] * 2)
    assert entry["at_budget"]["diff"] == pytest.approx([budget_diff] * 2)
    assert entry["paper"]["G"] == 666.5
    assert entry["verdict"]["outcome"] == outcome and because in entry["verdict"]["why"]
    assert f"Δ window mean {window_diff:+.0f} [{window_diff:+.0f}, {window_diff:+.0f}]" in entry["verdict"]["why"]


# ---------------------------------------------------------------------------- a results folder

STEPS = 250_000
EVALS = np.arange(5_000, STEPS + 1, 5_000)


def _write_run(root: Path, variant: str, seed: int, scores: np.ndarray, *, last: int = STEPS) -> None:
    """A Hopper-v5 run scoring ``scores[i]`` (raw return) at EVALS[i], up to ``last`` (finished if 250k)."""
    aux, prior_k = variant.startswith("backbone"), 1 if "+prodvi" in variant else None
    folder = root / variant / f"seed{seed}"
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(
        json.dumps({"env_id": "Hopper-v5", "algo": "prodvi_td3", "steps": STEPS, "seed": seed, "aux": aux, "prior_k": prior_k})
    )
    lines = [
        json.dumps({"step": int(s), "returns": [float(x) - 3.0, float(x) + 3.0]})
        for s, x in zip(EVALS, scores, strict=True)
        if s <= last
    ]
    (folder / "evaluations.jsonl").write_text("\n".join(lines) + "\n")
    if last == STEPS:
        (folder / "result.json").write_text(json.dumps({"steps": STEPS, "final_return": float(scores[-1])}))


def _ramp(seed_index: int) -> np.ndarray:
    return EVALS / 1000.0 + 100.0 * seed_index  # 5, 10, ..., 250 (+ 100 per seed)


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """backbone seeds 1-5 and +prodvi seeds 1-4 (seed 4 stopped at 150k): +prodvi is backbone + 500 after
    200k. noaux seeds 1-3 and noaux+prodvi seeds 1-3: + 1000 after 200k, and + 1000 more at 250k on seed 3."""
    root = tmp_path_factory.mktemp("paired")
    late = np.where(EVALS > 200_000, 1.0, 0.0)
    for i, seed in enumerate((1, 2, 3, 4, 5)):
        _write_run(root, "backbone", seed, _ramp(i))
    for i, seed in enumerate((1, 2, 3)):
        _write_run(root, "backbone+prodvi", seed, _ramp(i) + 500.0 * late)
        _write_run(root, "noaux", seed, _ramp(i))
        _write_run(root, "noaux+prodvi", seed, _ramp(i) + 1000.0 * late + 1000.0 * (EVALS == STEPS) * (seed == 3))
    _write_run(root, "backbone+prodvi", 4, _ramp(3) + 7.0, last=150_000)
    return root


@pytest.fixture(scope="module")
def report(results, tmp_path_factory):
    out = tmp_path_factory.mktemp("paired_report")
    md = write_report(results, out, budgets=[100_000, 250_000], reps=REPS)
    return md.read_text(), json.loads((out / "report.json").read_text()), out


def _entry(data, budget, variant):
    (sec,) = data["sections"]
    table = next(t for t in sec["budgets"] if t["budget"] == budget)
    return next(e for e in table["paired"] if e["variant"] == variant)


def test_the_report_pairs_the_seeds_both_variants_ran_to_the_budget(report):
    _, data, _ = report
    assert data["window"] == 10
    early, late = _entry(data, 100_000, "backbone+prodvi"), _entry(data, 250_000, "backbone+prodvi")
    assert early["base"] == "backbone" and early["seeds"] == [1, 2, 3, 4]  # seed 4 got to 100k, seed 5 has no pair
    assert late["seeds"] == [1, 2, 3] and late["n_pairs"] == 3  # seed 4 stopped at 150k
    # 100k: +prodvi == backbone except seed 4 (+7): every statistic's difference is 0, 0, 0, 7
    for key in ("at_budget", "window_mean", "auc"):
        assert early[key]["diff"] == pytest.approx([0.0, 0.0, 0.0, 7.0])
    assert early["window_mean"]["span"] == [55_000, 100_000]
    assert early["window_mean"]["base"] == pytest.approx([77.5, 177.5, 277.5, 377.5])  # mean of 55, ..., 100
    assert early["verdict"] is None and early["paper"] is None  # the paper has no 100k cell


def test_the_report_values_at_250k(report):
    _, data, _ = report
    e = _entry(data, 250_000, "backbone+prodvi")
    assert e["at_budget"]["diff"] == pytest.approx([500.0] * 3)
    assert e["window_mean"]["diff"] == pytest.approx([500.0] * 3) and e["window_mean"]["span"] == [205_000, 250_000]
    assert e["window_mean"]["base"] == pytest.approx([227.5, 327.5, 427.5])
    assert e["auc"]["diff"] == pytest.approx([100.0] * 3)  # 500 on 10 of the 50 evaluations
    assert e["auc"]["base"] == pytest.approx([127.5, 227.5, 327.5])  # mean of 5, 10, ..., 250
    # resampling pairs: every pair differs by the same, so the CI of the difference is that number,
    # while the base's own mean over seeds spreads
    assert e["window_mean"]["diff_mean"] == pytest.approx({"point": 500.0, "lo": 500.0, "hi": 500.0})
    assert e["window_mean"]["base_mean"]["hi"] - e["window_mean"]["base_mean"]["lo"] > 100
    assert e["auc"]["variant_mean"]["point"] == pytest.approx(327.5)
    assert e["p_improvement"] == {"point": 1.0, "lo": 1.0, "hi": 1.0}  # 727.5.. above every base 227.5..427.5
    # G = 666.5 (paper 2883 vs 1550): a CI of [500, 500] rules a gain of G out
    assert e["paper"]["G"] == 666.5 and e["verdict"]["outcome"] == paired.AGAINST
    noaux = _entry(data, 250_000, "noaux+prodvi")
    assert noaux["at_budget"]["diff"] == pytest.approx([1000.0, 1000.0, 2000.0])
    assert noaux["window_mean"]["diff"] == pytest.approx([1000.0, 1000.0, 1100.0])
    assert noaux["paper"]["G"] == pytest.approx((2372 - 1193) / 2)
    assert noaux["verdict"]["outcome"] == paired.REPRODUCES and noaux["verdict"]["rule"] == paired.PLAN


def test_the_report_markdown_and_plot_hold_the_paired_statistics(report):
    text, data, out = report
    assert "**Paired at 0.25M**: raw episode return" in text and "the last 10 evaluations (0.205M-0.25M)" in text
    assert (
        "| `Hopper-v5` | backbone+prodvi - backbone | 3 | +500 [+500, +500] | +500 [+500, +500] | +100 [+100, +100] "
        "| 1.00 [1.00, 1.00] |" in text
    )
    rows = [line for line in text.splitlines() if line.startswith("| `Hopper-v5` | backbone | 3 | ")]
    assert len(rows) == 1 and rows[0].startswith("| `Hopper-v5` | backbone | 3 | 350 [")  # 250, 350, 450 at 250k
    assert " | 328 [" in rows[0] and " | 228 [" in rows[0]  # window means 227.5 + 100 i; AUCs 127.5 + 100 i
    # 100k: differences 0, 0, 0, 7: a resample's mean is 7k/4 with k ~ Binomial(4, 1/4); P(k >= 3) = 5.1% > 2.5%,
    # P(k = 4) = 0.4%: the upper end is 5.25
    assert "| `Hopper-v5` | backbone+prodvi - backbone | 4 | +2 [+0, +5] |" in text
    assert f"decision rule declared in `{paired.PLAN}`" in text
    assert "- `Hopper-v5`, backbone+prodvi vs backbone (paper 2883 vs 1550, gap 1333): **counts against the gain**" in text
    assert "- `Hopper-v5`, noaux+prodvi vs noaux (paper 2372 vs 1193, gap 1179): **reproduces the gain**" in text
    assert text.count("Verdict by the decision rule") == 1  # 250k only: the paper has no 100k cell
    assert "plots/td3_gym_paired.png" in data["plots"] and (out / "plots" / "td3_gym_paired.png").stat().st_size > 5_000


def test_a_window_longer_than_the_runs_evaluations_gives_no_window_statistics(results):
    runs, _ = load_runs(results)
    (sec,) = build_report(runs, budgets=[100_000, 250_000], reps=REPS, curves=False, window=30)["sections"]
    early, late = (next(e for e in t["paired"] if e["variant"] == "backbone+prodvi") for t in sec["budgets"])
    assert early["window_mean"] is None and early["p_improvement"] is None and early["verdict"] is None
    assert early["at_budget"]["diff"] == pytest.approx([0.0, 0.0, 0.0, 7.0])  # the others still there
    assert late["window_mean"]["span"] == [105_000, 250_000]  # 30 evaluations: 105k, ..., 250k
    assert any("fewer than 30 evaluations at or before this budget" in n and "budget 0.1M" in n for n in sec["notes"])


def test_a_section_without_pairs_shows_nothing_new(tmp_path):
    for i, seed in enumerate((1, 2)):
        _write_run(tmp_path, "backbone", seed, _ramp(i))
    md = write_report(tmp_path, budgets=[250_000], reps=REPS)
    data = json.loads((md.parent / "report.json").read_text())
    assert data["sections"][0]["budgets"][0]["paired"] == []
    assert "**Paired at" not in md.read_text() and "plots/td3_gym_paired.png" not in data["plots"]


def test_cli_report_window(results, tmp_path, capsys):
    from sb3_prodvi.cli import main

    out = tmp_path / "rep"
    assert (
        main(["report", str(results), "--out", str(out), "--budgets", "250k", "--window", "2", "--reps", "50", "--no-plots"])
        == 0
    )
    data = json.loads((out / "report.json").read_text())
    e = next(e for e in data["sections"][0]["budgets"][0]["paired"] if e["variant"] == "backbone+prodvi")
    assert data["window"] == 2 and e["window"] == 2 and e["window_mean"]["span"] == [245_000, 250_000]
    assert main(["report", str(results), "--window", "0", "--no-plots"]) == 2
    assert "argument --window: must be positive, got 0" in capsys.readouterr().err
