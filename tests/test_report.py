"""``prodvi report``: variant names, normalisation, partial runs, and a whole report from a
hand-written results folder (no training); its statistics: tests/test_report_aggregate.py."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sb3_prodvi.experiments.report.build import derive_variant, load_runs, write_report
from sb3_prodvi.scores import REFERENCE_SCORES

REPS = 300


# ---------------------------------------------------------------------------- variants


@pytest.mark.parametrize(
    "config, variant",
    [
        ({"algo": "deep_td3", "aux": False, "prior_k": None}, "deep"),
        ({"algo": "prodvi_td3", "aux": False, "prior_k": None}, "noaux"),
        ({"algo": "prodvi_td3", "aux": False, "prior_k": 1}, "noaux+prodvi"),
        ({"algo": "prodvi_sac", "aux": True, "prior_k": None}, "backbone"),
        ({"algo": "prodvi_sac", "aux": True, "prior_k": 1}, "backbone+prodvi"),
        ({"algo": "prodvi_td3", "aux": True, "prior_k": 3}, "backbone+prodvi#3"),
        ({"algo": "prodvi_td3", "aux": True, "prior_k": 1, "variant": "backbone+prodvi#2"}, "backbone+prodvi#2"),
        (
            {"algo": "prodvi_td3", "aux": True, "prior_k": 1, "n_synthetic": 1_000_000, "shrink_alpha": 1.0},
            "backbone+prodvi[n=1000000,shrink_alpha=1]",
        ),
        (
            {"algo": "prodvi_td3", "aux": False, "prior_k": 2, "n_synthetic": None, "shrink_alpha": 0.2},
            "noaux+prodvi#2[shrink_alpha=0.2]",
        ),
        # a config of an older revision says alpha: the same setting, the same variant
        (
            {"algo": "prodvi_td3", "aux": False, "prior_k": 2, "n_synthetic": None, "alpha": 0.2},
            "noaux+prodvi#2[shrink_alpha=0.2]",
        ),
        ({"algo": "prodvi_td3", "aux": True, "prior_k": None, "n_synthetic": 5}, "backbone"),  # no prior: no settings
    ],
)
def test_variant_from_config(config, variant):
    assert derive_variant(config) == variant


# ---------------------------------------------------------------------------- a results folder

STEPS, EVALS = 20_000, (5_000, 10_000, 15_000, 20_000)


def _raw(env_id: str, ref: str, score: float) -> float:
    """The return whose normalised score is ``score`` (raw returns outside the Gym tasks)."""
    r = REFERENCE_SCORES.get(env_id)
    return score if r is None else r.random + score * (getattr(r, ref) - r.random)


def _write_run(
    root: Path,
    name: str,
    env_id: str,
    algo: str,
    seed: int,
    finals: list[float],
    *,
    aux=True,
    prior_k=None,
    variant=None,
    finished=True,
    ref="deep_td3",
) -> None:
    """A run whose score at EVALS[i] is ``finals[i]`` (normalised on Gym, raw elsewhere); two
    episodes per evaluation, spread around that score, and a misleading extra key."""
    folder = root / name
    folder.mkdir(parents=True)
    cfg = {"env_id": env_id, "algo": algo, "steps": STEPS, "seed": seed, "aux": aux, "prior_k": prior_k}
    if variant:
        cfg["variant"] = variant
    (folder / "config.json").write_text(json.dumps(cfg))
    lines = []
    for step, s in zip(EVALS, finals, strict=False):  # a partial run has fewer finals than EVALS
        x = _raw(env_id, ref, s)
        lines.append(json.dumps({"step": step, "returns": [x - 5.0, x + 5.0], "mean": x, "normalized": 123.0}))
    (folder / "evaluations.jsonl").write_text("\n".join(lines) + "\n")
    if finished:  # as train.py writes it: the planned steps and the evaluation there
        (folder / "result.json").write_text(json.dumps({"steps": STEPS, "final_return": x}))


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("results")
    td3 = dict(algo="prodvi_td3")
    # TD3 gym, backbone: Hopper 3 seeds, Walker2d 2 seeds (common minimum 2)
    for seed, f in zip((42, 99, 123), (0.2, 0.4, 0.6), strict=True):
        _write_run(root, f"gym/hopper/backbone/s{seed}", "Hopper-v5", seed=seed, finals=[0, 0.1, 0.1, f], **td3)
    for seed, f in zip((42, 99), (0.1, 0.9), strict=True):
        _write_run(root, f"gym/walker/backbone/s{seed}", "Walker2d-v5", seed=seed, finals=[0, 0, 0.05, f], **td3)
    # TD3 gym, backbone+prodvi: a partial Walker2d run that stopped at 10k
    for seed in (42, 99):
        _write_run(root, f"gym/hopper/prodvi/s{seed}", "Hopper-v5", seed=seed, finals=[0.3] * 4, prior_k=1, **td3)
    _write_run(root, "gym/walker/prodvi/s42", "Walker2d-v5", seed=42, finals=[0.5] * 4, prior_k=1, **td3)
    _write_run(root, "gym/walker/prodvi/s99", "Walker2d-v5", seed=99, finals=[0.7, 0.7], prior_k=1, finished=False, **td3)
    _write_run(root, "gym/hopper/deep/s42", "Hopper-v5", algo="deep_td3", seed=42, finals=[1.0] * 4, aux=False)
    # SAC: the same Hopper return scores by Deep-SAC; a DMC task and Pendulum raw
    _write_run(root, "sac/hopper/s42", "Hopper-v5", algo="prodvi_sac", seed=42, finals=[0.5] * 4, ref="deep_sac")
    _write_run(
        root,
        "sac/cartpole/s42",
        "dm_control/cartpole-swingup-v0",
        algo="prodvi_sac",
        seed=42,
        finals=[100, 200, 300, 400],
        variant="backbone+prodvi#2",
    )
    _write_run(root, "other/pendulum/s42", "Pendulum-v1", algo="prodvi_td3", seed=42, finals=[-900, -500, -300, -150])
    (root / "empty").mkdir()
    (root / "empty" / "config.json").write_text(
        json.dumps({"env_id": "Hopper-v5", "algo": "prodvi_td3", "steps": STEPS, "seed": 1, "aux": True, "prior_k": None})
    )
    return root


def test_runs_load_with_their_variant_partial_flag_and_normalisation(results):
    runs, notes = load_runs(results)
    assert len(runs) == 13 and any("empty" in n for n in notes)
    by_path = {r.path: r for r in runs}
    partial = by_path["gym/walker/prodvi/s99"]
    assert not partial.finished and partial.variant == "backbone+prodvi" and partial.last_step == 10_000
    assert partial.at_budget(20_000) == (10_000, pytest.approx(0.7), True)  # its last evaluation: short
    assert partial.at_budget(10_000)[2] is False  # it did reach 10k
    assert by_path["gym/walker/prodvi/s42"].at_budget(20_000)[2] is False  # finished: reached its 20k
    ref = REFERENCE_SCORES["Hopper-v5"]
    sac = by_path["sac/hopper/s42"]
    assert sac.at_budget(20_000)[1] == pytest.approx(0.5)
    assert sac.scores[-1] == pytest.approx(ref.random + 0.5 * (ref.deep_sac - ref.random))  # mean of the episodes
    assert by_path["sac/cartpole/s42"].variant == "backbone+prodvi#2"
    assert by_path["sac/cartpole/s42"].at_budget(5_000)[1] == 100.0  # DMC: raw
    assert by_path["other/pendulum/s42"].suite == "other"


@pytest.fixture(scope="module")
def report(results):
    md = write_report(results, reps=REPS, seed=0, plots=False)  # plots: test_report_plots (one section, faster)
    return md, json.loads((md.parent / "report.json").read_text())


def _section(report, family, suite):
    return next(s for s in report["sections"] if (s["family"], s["suite"]) == (family, suite))


def test_report_files_exist(report):
    md, data = report
    assert md == md.parent / "report.md" and md.parent.name == "report" and (md.parent / "report.json").is_file()
    assert {(s["family"], s["suite"]) for s in data["sections"]} == {
        ("td3", "gym"),
        ("td3", "other"),
        ("sac", "gym"),
        ("sac", "dmc"),
    }


def test_report_plots(results, tmp_path):
    md = write_report(results / "gym", tmp_path, reps=REPS)  # the TD3 gym runs only
    data = json.loads((tmp_path / "report.json").read_text())
    # paired: Hopper backbone+prodvi seeds 42, 99 beside backbone (tests/test_report_paired.py)
    names = ("td3_gym_curves.png", "td3_gym_aggregate_iqm.png", "td3_gym_intervals.png", "td3_gym_paired.png")
    assert sorted(data["plots"]) == sorted(f"plots/{n}" for n in names)
    for name in names:
        assert (tmp_path / "plots" / name).stat().st_size > 5_000
        assert f"(plots/{name})" in md.read_text()
    curves = data["sections"][0]["curves"]
    # the partial Walker2d run stops at 10k: that variant's curve stops there, the others go on to 20k
    assert curves["per_task"]["Walker2d-v5"]["backbone+prodvi"]["x"] == [5_000, 10_000]
    # while each seed's own curve goes on to its own last evaluation, in the same units
    seeds = {r["seed"]: r for r in curves["per_task"]["Walker2d-v5"]["backbone+prodvi"]["runs"]}
    assert {s: r["x"][-1] for s, r in seeds.items()} == {42: 20_000, 99: 10_000}
    assert seeds[42]["y"] == pytest.approx([0.5] * 4) and seeds[99]["y"] == pytest.approx([0.7, 0.7])
    assert "runs" not in curves["aggregate_iqm"]["backbone"]
    assert curves["per_task"]["Walker2d-v5"]["backbone"]["x"][-1] == 20_000
    assert curves["per_task"]["Hopper-v5"]["backbone"]["point"] == pytest.approx([0, 0.1, 0.1, 0.4])
    assert curves["aggregate_iqm"]["backbone"]["x"] == [0.25, 0.5, 0.75, 1.0]
    assert "deep" in curves["per_task"]["Hopper-v5"] and "deep" not in curves["aggregate_iqm"]  # one task of two


def test_report_aggregates_use_the_common_minimum_of_seeds(report):
    _md, data = report
    gym = _section(data, "td3", "gym")
    assert gym["variants"] == ["backbone", "backbone+prodvi", "deep"]
    full = next(t for t in gym["budgets"] if t["budget"] == 1.0)
    bb = full["aggregate"]["backbone"]
    # Hopper seeds 42, 99 (0.2, 0.4) and Walker2d (0.1, 0.9): mean 0.4; IQM of 0.1 .2 .4 .9 = 0.3
    assert bb["runs_per_task"] == 2 and bb["seeds"]["Hopper-v5"] == [42, 99]
    assert bb["mean"]["point"] == pytest.approx(0.4) and bb["iqm"]["point"] == pytest.approx(0.3)
    assert bb["mean"]["lo"] <= 0.4 <= bb["mean"]["hi"] and not bb["short"]
    assert any("common minimum" in n and "backbone" in n for n in gym["notes"])
    # the per-task table keeps every seed: Hopper (0.2 + 0.4 + 0.6) / 3
    hop = full["per_task"]["Hopper-v5"]["backbone"]
    assert hop["n"] == 3 and hop["mean"]["point"] == pytest.approx(0.4)
    # at 0.5 of 20k the 10k evaluation counts: Hopper 0.1 everywhere
    half = next(t for t in gym["budgets"] if t["budget"] == 0.5)
    assert half["per_task"]["Hopper-v5"]["backbone"]["mean"] == pytest.approx({"point": 0.1, "lo": 0.1, "hi": 0.1})
    # backbone+prodvi at 20k: the partial Walker2d run (last evaluation at 10k) is left out, so the
    # common minimum is 1: Hopper seed 42 (0.3) and Walker2d seed 42 (0.5)
    pv = full["aggregate"]["backbone+prodvi"]
    assert pv["mean"]["point"] == pytest.approx(0.4) and pv["runs_per_task"] == 1 and not pv["short"]
    assert full["per_task"]["Walker2d-v5"]["backbone+prodvi"]["seeds"] == [42]
    assert half["aggregate"]["backbone+prodvi"]["mean"]["point"] == pytest.approx(0.45)  # it reached 10k
    assert (
        "budget 20k: `gym/walker/prodvi/s99` (partial, last evaluation at 10k of 20k planned) never got there: "
        "left out" in gym["notes"]
    )


def test_report_normalises_by_the_family_reference_and_keeps_dmc_raw(report):
    _, data = report
    sac = next(t for t in _section(data, "sac", "gym")["budgets"] if t["budget"] == 1.0)
    assert sac["per_task"]["Hopper-v5"]["backbone"]["mean"]["point"] == pytest.approx(0.5)
    dmc = _section(data, "sac", "dmc")
    assert dmc["score"] == "raw return" and _section(data, "sac", "gym")["score"] == "Deep-SAC-normalised score"
    quarter = next(t for t in dmc["budgets"] if t["label"] == "5k")
    assert quarter["aggregate"]["backbone+prodvi#2"]["mean"]["point"] == pytest.approx(100.0)
    other = next(t for t in _section(data, "td3", "other")["budgets"] if t["budget"] == 0.5)
    assert other["per_task"]["Pendulum-v1"]["backbone"]["mean"]["point"] == pytest.approx(-500.0)


def test_report_markdown_holds_the_tables(report):
    md, _ = report
    text = md.read_text()
    assert "## TD3 · Gym (MuJoCo -v5) — Deep-TD3-normalised score" in text
    assert "## SAC · DMC — raw return" in text
    assert "| env steps | metric | backbone | backbone+prodvi | deep |" in text
    assert "| 5k | Mean | 0.000 [0.000, 0.000] | 0.450 [" in text  # 0.25 of 20k: all backbone runs at 0
    assert "| 10k | Mean | 0.050 [0.050, 0.050] |" in text
    assert "|  | tasks x runs | 2 x 2 | 2 x 1 | - |" in text  # deep: one task of two
    assert "**Per task at 20k**" in text and "] †" not in text  # no run counts at a budget it never got to
    assert "fractions 0.25, 0.5, 1 of each run's planned steps" in text
    assert "| `gym/walker/prodvi/s99` | `Walker2d-v5` | backbone+prodvi | 99 | 10000 | 20000 |" in text
    assert "common minimum" in text and "## Plots" not in text


def test_cli_report_writes_to_out(results, tmp_path, capsys):
    from sb3_prodvi.cli import main

    out = tmp_path / "rep"
    assert main(["report", str(results), "--out", str(out), "--budgets", "0.5,1", "--reps", "50", "--no-plots"]) == 0
    data = json.loads((out / "report.json").read_text())
    assert data["budgets"] == [0.5, 1.0] and data["reps"] == 50 and data["plots"] == []
    assert str(out / "report.md") in capsys.readouterr().out


def test_a_half_written_last_line_is_dropped_and_a_bad_config_is_named(tmp_path):
    _write_run(tmp_path, "a", "Hopper-v5", algo="prodvi_td3", seed=1, finals=[0.1, 0.2], finished=False)
    with open(tmp_path / "a" / "evaluations.jsonl", "a") as f:
        f.write('{"step": 15000, "retu')  # killed mid-write
    runs, _ = load_runs(tmp_path)
    assert runs[0].last_step == 10_000 and not runs[0].finished
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "config.json").write_text(json.dumps({"env_id": "Hopper-v5", "algo": "ppo", "steps": 1, "seed": 0}))
    with pytest.raises(ValueError, match="unknown algo 'ppo'"):
        load_runs(tmp_path)


def test_a_finished_run_being_extended_is_partial_until_its_new_end(tmp_path):
    """A run that finished at 10k and is now planned for 20k (a sweep extended by a larger --steps)
    keeps its 10k ``result.json`` in a copy of its logs: it is partial, and is not scored at a budget
    past its last evaluation with that evaluation; the sweep reads the same file the same way."""
    from sb3_prodvi.experiments.sweep.grid import run_status

    hopper = dict(env_id="Hopper-v5", algo="prodvi_td3", finished=False)
    _write_run(tmp_path, "extended", seed=1, finals=[0.1, 0.2, 0.3], **hopper)
    _write_run(tmp_path, "just_resumed", seed=3, finals=[0.1, 0.2, 0.3], **hopper)  # finished at 15k, extended
    _write_run(tmp_path, "no_steps", seed=4, finals=[0.1, 0.2, 0.3, 0.4], **hopper)
    _write_run(tmp_path, "done", seed=2, finals=[0.1, 0.2, 0.3, 0.4], **{**hopper, "finished": True})
    for name, step, score in (("extended", 10_000, 0.2), ("just_resumed", 15_000, 0.3)):
        result = {"steps": step, "final_return": _raw("Hopper-v5", "deep_td3", score)}
        (tmp_path / name / "result.json").write_text(json.dumps(result))
    (tmp_path / "no_steps" / "result.json").write_text("{}")  # records no steps: counts as 0
    runs, _ = load_runs(tmp_path)
    by_seed = {r.seed: r for r in runs}
    assert [by_seed[k].finished for k in (1, 2, 3, 4)] == [False, True, False, False]
    assert [run_status(tmp_path / r.path, 20_000) == "done" for r in runs] == [r.finished for r in runs]
    extended = by_seed[1]
    assert extended.reached == 15_000 and by_seed[3].at_budget(20_000) == (15_000, pytest.approx(0.3), True)
    assert extended.at_budget(20_000) == (15_000, pytest.approx(0.3), True)  # its last evaluation: short
    assert extended.at_budget(10_000) == (10_000, pytest.approx(0.2), False)
    md = write_report(tmp_path, budgets=[10_000, 20_000], reps=REPS, plots=False)
    section = json.loads((md.parent / "report.json").read_text())["sections"][0]
    seeds = [b["per_task"]["Hopper-v5"]["backbone"]["seeds"] for b in section["budgets"]]
    assert seeds == [[1, 2, 3, 4], [2, 4]]  # 20k: the runs evaluated there, not 1 and 3 with an earlier one
    assert "`extended` (partial, last evaluation at 15k of 20k planned) never got there" in md.read_text()
