"""The paper's per-task tables as package data, and ``prodvi report`` putting ours beside them
(hand-written run folders; cells checked by hand against the paper's LaTeX)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_report_rules import REPS, _run

from sb3_prodvi.experiments.report.build import build_report, load_runs, write_report
from sb3_prodvi.paper_results import PAPER_BUDGETS, paper_cell, paper_cells


def test_the_five_tables_are_complete_and_unique():
    cells = paper_cells()
    counts = {}
    for c in cells:
        counts[c.table] = counts.get(c.table, 0) + 1
        assert c.lo <= c.mean <= c.hi, c
        assert c.budget in PAPER_BUDGETS and c.family in ("td3", "sac")
    # tasks x budgets x variants: Gym 5 x 3 x 4, DMC 7 x 2 x 4, robustness x 2 priors
    assert counts == {
        "full_gym_result": 60,
        "full_dmc_result": 56,
        "sac_gym": 60,
        "robustness_gym_full": 30,
        "robustness_dmc_full": 28,
    }
    assert len({(c.family, c.env_id, c.variant, c.budget) for c in cells}) == len(cells)


@pytest.mark.parametrize(
    "key, expected",
    [
        (("td3", "Hopper-v5", "backbone", 250_000), (1550, 1060, 2040)),
        (("td3", "Hopper-v5", "backbone+prodvi", 250_000), (2883, 1574, 3364)),
        (("td3", "Hopper-v5", "noaux", 250_000), (1193, 880, 1660)),
        (("td3", "Hopper-v5", "noaux+prodvi", 250_000), (2372, 1693, 3091)),
        (("td3", "Walker2d-v5", "backbone", 250_000), (2199, 1590, 3181)),
        (("td3", "Walker2d-v5", "backbone+prodvi", 250_000), (4001, 3256, 4946)),
        (("td3", "Humanoid-v5", "noaux+prodvi", 1_000_000), (9986, 9585, 10369)),
        (("td3", "dm_control/dog-walk-v0", "backbone+prodvi", 250_000), (546, 451, 900)),
        (("td3", "dm_control/humanoid-walk-v0", "noaux", 500_000), (504, 481, 531)),
        (("sac", "Humanoid-v5", "backbone+prodvi", 250_000), (6769, 4342, 8400)),
        (("sac", "Ant-v5", "noaux", 1_000_000), (5733, 3992, 7425)),
        (("td3", "Hopper-v5", "backbone+prodvi#2", 250_000), (2239, 1435, 3042)),
        (("td3", "dm_control/dog-run-v0", "backbone+prodvi#3", 250_000), (161, 152, 170)),
    ],
)
def test_cells_as_printed_in_the_paper(key, expected):
    cell = paper_cell(*key)
    assert (cell.mean, cell.lo, cell.hi) == expected
    assert paper_cell("td3", "dm_control/dog-run-v0", "backbone", 1_000_000) is None  # DMC stops at 0.5M


def _hopper(root, variant_prior, seed, returns_at_250k):
    folder = _run(
        root,
        f"{variant_prior}/s{seed}",
        "Hopper-v5",
        250_000,
        {125_000: [returns_at_250k / 2], 250_000: [returns_at_250k, returns_at_250k]},
        seed=seed,
    )
    if variant_prior == "prodvi":
        config = json.loads((folder / "config.json").read_text())
        (folder / "config.json").write_text(json.dumps({**config, "prior_k": 1}))
    return folder


def test_the_report_puts_ours_beside_the_paper_and_says_whether_the_intervals_overlap(tmp_path):
    for seed, ret in zip((1, 2, 3), (1400.0, 1500.0, 1600.0), strict=True):  # inside the paper's [1060, 2040]
        _hopper(tmp_path, "backbone", seed, ret)
    for seed, ret in zip((1, 2, 3), (400.0, 500.0, 600.0), strict=True):  # far below the paper's [1574, 3364]
        _hopper(tmp_path, "prodvi", seed, ret)
    runs, _ = load_runs(tmp_path)
    report = build_report(runs, budgets=[125_000, 250_000], reps=REPS)
    (sec,) = report["sections"]
    table = next(t for t in sec["budgets"] if t["budget"] == 250_000)
    backbone, prodvi = table["per_task"]["Hopper-v5"]["backbone"], table["per_task"]["Hopper-v5"]["backbone+prodvi"]
    assert backbone["raw"]["point"] == pytest.approx(1500.0) and prodvi["raw"]["point"] == pytest.approx(500.0)
    assert backbone["paper"]["mean"] == 1550 and prodvi["paper"]["lo"] == 1574
    assert backbone["overlap"] is True and prodvi["overlap"] is False
    half = next(t for t in sec["budgets"] if t["budget"] != 250_000)
    assert "paper" not in half["per_task"]["Hopper-v5"]["backbone"]  # the paper has no cell there

    # the curve panels carry the paper's points in the section's units (Deep-TD3-normalised)
    from sb3_prodvi.scores import normalized_score

    pts = sec["curves"]["paper"]["Hopper-v5"]["backbone+prodvi"]
    assert [p["x"] for p in pts] == [250_000]
    assert pts[0]["point"] == pytest.approx(float(normalized_score("Hopper-v5", 2883.0, reference="deep_td3")))

    md = write_report(tmp_path, reps=REPS).read_text()
    assert "**Beside the paper at 0.25M**" in md
    rows = {
        line.split(" | ")[1]: line
        for line in md.splitlines()
        if line.startswith("| `Hopper-v5` | backbone") and line.endswith(("yes |", "**no** |"))
    }
    assert rows["backbone"].startswith("| `Hopper-v5` | backbone | 1500 [1400, ")  # bootstrap CI of 3 seeds
    assert rows["backbone"].endswith("| 3 | 1550 [1060, 2040] | yes |")
    assert rows["backbone+prodvi"].endswith("| 3 | 2883 [1574, 3364] | **no** |")
    assert (tmp_path / "report" / "plots" / "td3_gym_curves.png").is_file()


def test_a_shorter_sweep_shows_the_papers_first_budget_on_its_curves(tmp_path):
    _run(tmp_path, "b/s1", "Hopper-v5", 100_000, {50_000: [300.0], 100_000: [900.0]})
    runs, _ = load_runs(tmp_path)
    (sec,) = build_report(runs, reps=REPS)["sections"]
    assert [p["x"] for p in sec["curves"]["paper"]["Hopper-v5"]["backbone"]] == [250_000]
    assert all("paper" not in c for t in sec["budgets"] for c in t["per_task"].get("Hopper-v5", {}).values())
    assert np.isfinite(sec["curves"]["paper"]["Hopper-v5"]["backbone"][0]["lo"])


def test_touching_intervals_overlap_and_the_sac_family_gets_the_sac_table(tmp_path):
    """One seed: our CI is the point itself; at the paper's upper end exactly, the intervals touch."""
    _run(tmp_path, "sac/s1", "Hopper-v5", 250_000, {250_000: [2641.0]}, algo="prodvi_sac")  # SAC backbone [1466, 2641]
    _run(tmp_path, "td3/s1", "Hopper-v5", 250_000, {250_000: [2641.0]})  # TD3 backbone [1060, 2040]
    runs, _ = load_runs(tmp_path)
    by_family = {s["family"]: s for s in build_report(runs, reps=REPS)["sections"]}
    sac = by_family["sac"]["budgets"][0]["per_task"]["Hopper-v5"]["backbone"]
    td3 = by_family["td3"]["budgets"][0]["per_task"]["Hopper-v5"]["backbone"]
    assert sac["paper"]["mean"] == 1952 and sac["paper"]["table"] == "sac_gym" and sac["overlap"] is True
    assert td3["paper"]["mean"] == 1550 and td3["overlap"] is False
    md = write_report(tmp_path, reps=REPS, plots=False).read_text()
    assert "One seed has no interval" in md  # a one-run 'CI' is said to be a point


def test_no_one_seed_caveat_where_every_cell_has_seeds(tmp_path):
    for seed in (1, 2):
        _hopper(tmp_path, "backbone", seed, 1500.0)
    assert "One seed has no interval" not in write_report(tmp_path, reps=REPS, plots=False).read_text()


def test_include_short_runs_are_not_compared_with_the_paper(tmp_path):
    _run(tmp_path, "b/s1", "Hopper-v5", 250_000, {150_000: [900.0]}, finished=False)
    runs, _ = load_runs(tmp_path)
    (sec,) = build_report(runs, budgets=[250_000], reps=REPS, include_short=True)["sections"]
    cell = sec["budgets"][0]["per_task"]["Hopper-v5"]["backbone"]
    assert cell["short"] and "paper" not in cell
