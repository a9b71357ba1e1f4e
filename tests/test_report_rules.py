"""``prodvi report``'s rules on hand-written run folders: the budgets (absolute env steps as in the
paper, fractions as a fallback), runs that never got to a budget, duplicate runs, the score of
an evaluation, and malformed run folders (no training, no bootstrap to speak of)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from sb3_prodvi.cli import main
from sb3_prodvi.experiments.report.budgets import format_steps, parse_budgets, section_budgets
from sb3_prodvi.experiments.report.build import build_report, load_runs, write_report

REPS = 50
DOG = "dm_control/dog-run-v0"


def _run(
    root: Path,
    name: str,
    env_id: str,
    steps: int,
    evals: dict[int, list[float]],
    *,
    seed: int = 42,
    finished: bool = True,
    algo: str = "prodvi_td3",
) -> Path:
    """A run folder planned for ``steps`` with the episode returns ``evals[step]`` (raw returns)."""
    folder = root / name
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(
        json.dumps({"env_id": env_id, "algo": algo, "steps": steps, "seed": seed, "aux": True, "prior_k": None})
    )
    (folder / "evaluations.jsonl").write_text("".join(json.dumps({"step": s, "returns": r}) + "\n" for s, r in evals.items()))
    if finished:  # finished its planned steps
        (folder / "result.json").write_text(json.dumps({"steps": steps}))
    return folder


def _table(report, suite, label):
    sec = next(s for s in report["sections"] if s["suite"] == suite)
    return sec, next(t for t in sec["budgets"] if t["label"] == label)


# ---------------------------------------------------------------------------- budgets


def test_budgets_parse_as_env_steps_or_fractions():
    assert parse_budgets("250k,500k,1M") == (250_000, 500_000, 1_000_000)
    assert parse_budgets("20000, 2.5k,0.25,1") == (20_000, 2_500, 0.25, 1.0)  # <= 1: fractions
    assert parse_budgets([0.5, 1e6]) == (0.5, 1e6)
    for bad in ("", "0", "-1", "1.5", "abc", "3x"):
        with pytest.raises(ValueError, match="budget"):
            parse_budgets(bad)
    assert [format_steps(n) for n in (250_000, 500_000, 1_000_000, 125_000, 5_000, 12_500, 300)] == [
        "0.25M",
        "0.5M",
        "1M",
        "0.125M",
        "5k",
        "12.5k",
        "300",
    ]


def test_the_default_is_the_papers_steps_where_runs_reach_them_else_fractions():
    assert section_budgets(None, [1_000_000])[0] == (250_000, 500_000, 1_000_000)
    kept, rule = section_budgets(None, [500_000])
    assert kept == (250_000, 500_000) and "without 1M" in rule
    kept, rule = section_budgets(None, [20_000])
    assert kept == (0.25, 0.5, 1.0) and "fractions" in rule
    kept, rule = section_budgets((5_000, 0.5, 1e6), [20_000])
    assert kept == (5_000, 0.5) and "--budgets" in rule and "without 1M" in rule


@pytest.fixture(scope="module")
def paper_scale(tmp_path_factory) -> Path:
    """A Gym run of 1M steps and DMC runs of 500k, each evaluated at 125k, 250k, 500k (and 1M):
    raw return = the step in thousands, so every cell says which evaluation it used."""
    root = tmp_path_factory.mktemp("paper_scale")
    steps = (125_000, 250_000, 500_000)
    _run(root, "dmc/s42", DOG, 500_000, {s: [s / 1000] for s in steps})
    _run(root, "dmc/s99", DOG, 500_000, {s: [s / 1000] for s in steps}, seed=99)
    _run(root, "dmc/s123", DOG, 500_000, {5_000: [7.0]}, seed=123, finished=False)  # stopped at 5k
    _run(root, "gym/s42", "Hopper-v5", 1_000_000, {s: [s / 1000] for s in (*steps, 1_000_000)})
    return root


def test_dmc_is_scored_at_the_papers_absolute_steps(paper_scale):
    runs, _ = load_runs(paper_scale)
    report = build_report(runs, reps=REPS, curves=False)
    dmc, quarter = _table(report, "dmc", "0.25M")
    assert [t["label"] for t in dmc["budgets"]] == ["0.25M", "0.5M"]  # 500k runs: no 1M row
    assert "the paper's budgets" in dmc["budget_rule"] and "without 1M" in dmc["budget_rule"]
    # the 250k evaluation, not the 125k one (0.25 of 500k)
    assert quarter["per_task"][DOG]["backbone"]["mean"]["point"] == pytest.approx(250.0)
    assert quarter["per_task"][DOG]["backbone"]["steps"] == [250_000, 250_000]
    gym = next(s for s in report["sections"] if s["suite"] == "gym")
    assert [t["label"] for t in gym["budgets"]] == ["0.25M", "0.5M", "1M"]
    assert [t["per_task"]["Hopper-v5"]["backbone"]["steps"] for t in gym["budgets"]] == [[250_000], [500_000], [1_000_000]]


def test_explicit_budgets_and_the_markdown_labels(paper_scale, tmp_path, capsys):
    assert (
        main(["report", str(paper_scale), "--out", str(tmp_path), "--budgets", "125k,0.5,1M", "--reps", "20", "--no-plots"])
        == 0
    )
    data = json.loads((tmp_path / "report.json").read_text())
    dmc, half = _table(data, "dmc", "0.25M")  # 0.5 of the 500k runs
    assert [t["label"] for t in dmc["budgets"]] == ["0.125M", "0.25M"] and "without 1M" in dmc["budget_rule"]
    assert half["per_task"][DOG]["backbone"]["mean"]["point"] == pytest.approx(250.0)
    text = (tmp_path / "report.md").read_text()
    assert "| 0.125M | Mean | 125.0 [" in text and "**Per task at 0.25M**" in text
    assert main(["report", str(paper_scale), "--budgets", "1.5"]) == 2
    assert "budget" in capsys.readouterr().err


# ---------------------------------------------------------------------------- runs that never got there


def test_a_partial_run_is_left_out_beyond_its_last_evaluation(paper_scale, tmp_path):
    write_report(paper_scale, tmp_path, reps=REPS, plots=False)
    report = json.loads((tmp_path / "report.json").read_text())
    dmc, quarter = _table(report, "dmc", "0.25M")
    cell = quarter["per_task"][DOG]["backbone"]
    assert cell["seeds"] == [42, 99] and not cell["short"]  # not the run stopped at 5k
    assert quarter["aggregate"]["backbone"]["mean"]["point"] == pytest.approx(250.0)
    assert (
        "budgets 0.25M, 0.5M: `dmc/s123` (partial, last evaluation at 5k of 0.5M planned) never got there: "
        "left out" in dmc["notes"]
    )
    assert "`dmc/s123`" in (tmp_path / "report.md").read_text()


def test_include_short_keeps_the_last_evaluation_and_marks_it(paper_scale, tmp_path):
    write_report(paper_scale, tmp_path, reps=REPS, plots=False, include_short=True)
    report = json.loads((tmp_path / "report.json").read_text())
    dmc, quarter = _table(report, "dmc", "0.25M")
    cell = quarter["per_task"][DOG]["backbone"]
    assert cell["seeds"] == [42, 99, 123] and cell["short"] and cell["steps"] == [250_000, 250_000, 5_000]
    assert quarter["aggregate"]["backbone"]["mean"]["point"] == pytest.approx((250 + 250 + 7) / 3)
    assert any("`dmc/s123`" in n and "stands in (†)" in n for n in dmc["notes"])
    assert "] †" in (tmp_path / "report.md").read_text()


def test_a_run_planned_for_fewer_steps_is_left_out_of_a_longer_budget(tmp_path):
    _run(tmp_path, "long", "Hopper-v5", 1_000_000, {250_000: [100.0], 1_000_000: [900.0]})
    _run(tmp_path, "short", "Hopper-v5", 250_000, {250_000: [50.0]}, seed=99)  # finished at 250k
    runs, _ = load_runs(tmp_path)
    sec, full = _table(build_report(runs, reps=REPS, curves=False), "gym", "1M")
    assert full["per_task"]["Hopper-v5"]["backbone"]["seeds"] == [42]
    assert any("`short` (finished, planned for 0.25M steps) never got there: left out" in n for n in sec["notes"])
    _, quarter = _table(build_report(runs, reps=REPS, curves=False), "gym", "0.25M")
    assert quarter["per_task"]["Hopper-v5"]["backbone"]["seeds"] == [42, 99]


# ---------------------------------------------------------------------------- duplicates


def test_a_duplicate_run_counts_once_and_is_named(tmp_path):
    evals = {5_000: [1.0], 10_000: [2.0], 20_000: [3.0]}
    _run(tmp_path, "b/run", "Hopper-v5", 20_000, evals)
    shutil.copytree(tmp_path / "b/run", tmp_path / "a/copy")  # a copied run folder: same run, sorts first
    _run(tmp_path, "c/behind", "Hopper-v5", 20_000, {5_000: [1.0]}, finished=False)  # fewer evaluations
    runs, notes = load_runs(tmp_path)
    assert [r.path for r in runs] == ["a/copy"]  # the most evaluations; of the tie, the first path
    assert any("`b/run` (3 evaluations)" in n and "duplicate of `a/copy`" in n for n in notes)
    assert any("`c/behind` (1 evaluations)" in n for n in notes)
    assert not any("runs planned for" in n for n in notes)  # copies: same planned steps
    _run(tmp_path, "d/longer", "Hopper-v5", 40_000, {5_000: [1.0]}, finished=False)
    assert any("runs planned for 40k steps beside 20k: one is kept" in n for n in load_runs(tmp_path)[1])
    shutil.rmtree(tmp_path / "d")
    md = write_report(tmp_path, reps=REPS, plots=False)
    data = json.loads((md.parent / "report.json").read_text())
    assert data["sections"][0]["budgets"][-1]["per_task"]["Hopper-v5"]["backbone"]["n"] == 1
    text = md.read_text()
    assert "`b/run`" in text and "`c/behind`" in text


# ---------------------------------------------------------------------------- scores and malformed folders


def test_an_evaluation_scores_the_mean_of_its_episodes(tmp_path):
    _run(tmp_path, "r", "Pendulum-v1", 20_000, {5_000: [0.0, 0.0, 30.0], 10_000: [-10.0, 0.0, 100.0, 2.0]})
    (run,), _ = load_runs(tmp_path)
    assert list(run.scores) == [10.0, 23.0]  # medians would be 0 and 1


@pytest.mark.parametrize(
    "file, text, match",
    [
        ("config.json", "{not json", "not JSON"),
        ("config.json", "[1, 2]", "not a JSON object"),
        ("config.json", json.dumps({"env_id": "Hopper-v5", "algo": "prodvi_td3", "steps": "many", "seed": 1}), "ValueError"),
        ("evaluations.jsonl", '{"returns": [1.0]}\n{"step": 10, "returns": [1.0]}\n', "line 1 is not an evaluation"),
        ("evaluations.jsonl", '{"step": 5, "returns": [1.0]}\n[3]\n', "line 2 is not an evaluation"),
        ("evaluations.jsonl", '{"step": 5, "returns": ["a"]}\n', "line 1 is not an evaluation"),
        ("evaluations.jsonl", 'oops\n{"step": 5, "returns": [1.0]}\n', "line 1 is not JSON"),
    ],
)
def test_a_malformed_run_folder_is_an_error_naming_the_file(tmp_path, capsys, file, text, match):
    folder = _run(tmp_path, "runs/r", "Hopper-v5", 20_000, {5_000: [1.0]})
    (folder / file).write_text(text)
    with pytest.raises(ValueError, match=match) as err:
        load_runs(tmp_path)
    assert str(err.value).startswith(f"{folder / file}: ")
    assert main(["report", str(tmp_path), "--no-plots", "--reps", "10"]) == 2
    assert capsys.readouterr().err.startswith(f"prodvi report: error: {folder / file}: ")


def test_the_aggregate_learning_curve_is_the_iqm(tmp_path):
    for seed, (first, last) in zip((1, 2, 3, 4), ((0.0, 1.0), (0.0, 2.0), (0.0, 3.0), (100.0, 40.0)), strict=True):
        _run(tmp_path, f"s{seed}", "Pendulum-v1", 20_000, {10_000: [first], 20_000: [last]}, seed=seed)
    runs, _ = load_runs(tmp_path)
    curves = build_report(runs, reps=REPS)["sections"][0]["curves"]
    assert curves["aggregate_iqm"]["backbone"]["x"] == [0.5, 1.0]
    assert curves["aggregate_iqm"]["backbone"]["point"] == [0.0, 2.5]  # the means are 25 and 11.5
    assert curves["per_task"]["Pendulum-v1"]["backbone"]["point"] == [25.0, 11.5]  # per task: the mean


def test_a_variant_missing_a_task_at_a_budget_gets_no_aggregate_there(tmp_path):
    """An aggregate over fewer tasks than the other variants' would not be comparable."""
    for task in ("Hopper-v5", "Walker2d-v5"):
        _run(tmp_path, f"a/{task}", task, 20_000, {10_000: [500.0], 20_000: [900.0]})
    _run(tmp_path, "b/Hopper-v5", "Hopper-v5", 20_000, {10_000: [500.0], 20_000: [900.0]}, algo="prodvi_td3")
    b_walker = _run(tmp_path, "b/Walker2d-v5", "Walker2d-v5", 20_000, {10_000: [400.0]}, finished=False)
    for folder in (tmp_path / "b/Hopper-v5", b_walker):  # the second variant: without the aux loss
        cfg = json.loads((folder / "config.json").read_text())
        (folder / "config.json").write_text(json.dumps({**cfg, "aux": False}))
    report = build_report(load_runs(tmp_path)[0], reps=REPS, curves=False)
    sec, at_10k = _table(report, "gym", "10k")
    _, at_20k = _table(report, "gym", "20k")
    assert len(at_10k["aggregate"]) == 2  # both variants cover both tasks at 10k
    (variant,) = at_20k["aggregate"]  # the partial Walker2d run of the other never got to 20k
    assert at_20k["aggregate"][variant]["tasks"] == ["Hopper-v5", "Walker2d-v5"]
    assert any("no run scored on Walker2d-v5 at this budget: no aggregate" in n for n in sec["notes"])


def test_a_finished_run_counts_up_to_its_planned_steps(tmp_path):
    """Finished at 20k with its last evaluation at 15k: it reached 20k (a partial one did not)."""
    _run(tmp_path, "done", "Hopper-v5", 20_000, {5_000: [100.0], 15_000: [700.0]})
    _run(tmp_path, "cut", "Hopper-v5", 20_000, {5_000: [100.0], 15_000: [700.0]}, seed=99, finished=False)
    sec, full = _table(build_report(load_runs(tmp_path)[0], reps=REPS, curves=False), "gym", "20k")
    assert full["per_task"]["Hopper-v5"]["backbone"]["seeds"] == [42]
    assert any("`cut` (partial, last evaluation at 15k of 20k planned) never got there" in n for n in sec["notes"])


def test_a_fraction_of_runs_planned_for_different_steps_is_labelled_as_a_fraction():
    from sb3_prodvi.experiments.report.budgets import budget_label

    assert budget_label(0.25, [20_000, 40_000]) == "25% of planned steps"
    assert budget_label(0.29, [20_000, 40_000]) == "29% of planned steps"  # not 0.29: float rounding
    assert budget_label(0.125, [20_000, 40_000]) == "0.125 of planned steps"
    assert budget_label(0.25, [20_000, 20_000]) == "5k" and budget_label(250_000, [20_000, 40_000]) == "0.25M"


def test_a_result_json_that_disagrees_with_its_log_is_named(tmp_path, capsys):
    folder = _run(tmp_path, "r", "Hopper-v5", 200, {100: [10.0], 200: [20.0, 30.0]})
    (folder / "result.json").write_text(json.dumps({"steps": 200, "final_return": 25.0}))
    load_runs(tmp_path)  # the log's evaluation at step 200: mean 25
    (folder / "result.json").write_text(json.dumps({"steps": 100, "final_return": 10.0}))
    load_runs(tmp_path)  # checked at the result's own step (an extended run logs later ones)
    (folder / "result.json").write_text(json.dumps({"steps": 200, "final_return": 25.5}))
    with pytest.raises(
        ValueError,
        match=r"result.json: final_return 25.5 at step 200 disagrees with "
        r"evaluations.jsonl \(25.0\)",
    ):
        load_runs(tmp_path)
    assert main(["report", str(tmp_path), "--no-plots"]) == 2
    assert "result.json: final_return 25.5" in capsys.readouterr().err
