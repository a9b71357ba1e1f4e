"""prodvi study accuracy: per-transition errors, the copy baseline, real transitions."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sb3_prodvi.cli import main
from sb3_prodvi.experiments.studies.accuracy import (
    collect_random_transitions,
    fit_linear,
    fit_seed,
    format_headline,
    linear_predict,
    prediction_errors,
    prior_accuracy,
)
from sb3_prodvi.prior.describe import describe
from sb3_prodvi.prior.store import save_prior


def test_prediction_errors_by_hand():
    true = np.array([[1.0, 0.0, 2.0], [2.0, 0.0, 4.0]])
    pred = np.array([[2.0, 0.5, 2.0], [2.0, 0.0, 0.0]])
    std = true.std(axis=0)  # [0.5, 0, 1]: the constant dim is left out of std_mse
    errs = prediction_errors(pred, true, std)
    np.testing.assert_allclose(errs["mse"], [(1 + 0.25 + 0) / 3, (0 + 0 + 16) / 3])
    np.testing.assert_allclose(errs["mape"], [(1 / 1 + 0.5 / 1e-3 + 0) / 3, (0 + 0 + 4 / 4) / 3])
    np.testing.assert_allclose(errs["std_mse"], [((1 / 0.5) ** 2 + 0) / 2, (0 + (4 / 1) ** 2) / 2])


def test_summaries_are_mean_std_and_the_25_percent_trimmed_mean():
    # copy baseline on 1-dim obs 0 -> next obs 1..7, 100: per-transition MSE 1 4 9 16 25 36 49 10000.
    # IQM of 8 values cuts 2 at each end: (9 + 16 + 25 + 36) / 4 = 21.5 (a 10% trim cuts none: 1267.5)
    nxt = np.array([1.0, 2, 3, 4, 5, 6, 7, 100])[:, None]
    mse = nxt[:, 0] ** 2
    (row,) = prior_accuracy("Hopper-v5", ks=(), data=(np.zeros_like(nxt), np.zeros((8, 3)), nxt))
    assert row.name == "copy baseline" and row.n == 8
    assert row.mse == pytest.approx((10140 / 8, float(np.std(mse)), 21.5))
    assert row.mape == pytest.approx((1.0, 0.0, 1.0))  # |0 - x| / |x|


def test_transitions_are_real_and_keep_terminal_observations():
    obs, act, nxt = collect_random_transitions("Hopper-v5", 300, seed=0)
    assert obs.shape == nxt.shape == (300, 11) and act.shape == (300, 3)
    assert np.all(np.abs(act) <= 1)
    same = np.all(nxt[:-1] == obs[1:], axis=1)
    # random Hopper episodes end within 300 steps: there next_obs is the terminal obs, not the reset one
    assert 0 < np.sum(~same) < 50
    assert np.mean(same) > 0.8


def _copy_prior(root, k=1):
    desc = describe("Hopper-v5")
    source = "import numpy as np\n\n\ndef do_simulation(observation, action):\n    return np.array(observation, dtype=float)\n"
    save_prior(
        "Hopper-v5",
        k=k,
        source=source,
        description=desc.source,
        analysis="copy\n",
        obs_dim=11,
        act_dim=3,
        action_low=desc.action_low,
        action_high=desc.action_high,
        model="none (test)",
        root=root,
    )


def test_a_copy_program_scores_exactly_the_copy_baseline(tmp_path):
    _copy_prior(tmp_path)
    data = collect_random_transitions("Hopper-v5", 200, seed=1)
    baseline, prior = prior_accuracy("Hopper-v5", ks=(1,), root=str(tmp_path), data=data)
    assert baseline.name == "copy baseline" and prior.name == "prior #1" and prior.n_failed == 0
    assert prior.mse == pytest.approx(baseline.mse) and prior.std_mse == pytest.approx(baseline.std_mse)
    assert baseline.mse[0] > 0


def test_the_shipped_prior_beats_the_copy_baseline_on_hopper():
    baseline, linear, prior1 = prior_accuracy("Hopper-v5", ks=(1,), n=500, seed=0)
    assert prior1.std_mse[0] < baseline.std_mse[0] and linear.name == "linear baseline"


def test_study_accuracy_command_writes_table_and_numbers(tmp_path, capsys):
    _copy_prior(tmp_path / "priors")
    out = tmp_path / "acc"
    assert (
        main(
            [
                "study",
                "accuracy",
                "Hopper-v5",
                "--k",
                "1",
                "--n",
                "100",
                "--prior-path",
                str(tmp_path / "priors"),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "copy baseline" in capsys.readouterr().out
    saved = json.loads(out.with_suffix(".json").read_text())
    assert [r["name"] for r in saved["rows"]] == ["copy baseline", "linear baseline", "prior #1"]
    assert saved["command"].startswith("prodvi study accuracy Hopper-v5 --k 1 --n 100 --seed 0")
    assert saved["versions"]["mujoco"] and saved["transitions_sha256"]["Hopper-v5"] == saved["rows"][0]["data_sha256"]
    md = out.with_suffix(".md").read_text()
    assert "| Hopper-v5 | prior #1 |" in md and "| env | copy baseline | linear baseline | prior #1 |" in md


def test_the_table_shows_mean_std_and_iqm_of_each_metric():
    from sb3_prodvi.experiments.studies.accuracy import AccuracyRow, format_table

    row = AccuracyRow("Hopper-v5", "prior #1", 10, 1, mse=(1.0, 2.0, 3.0), mape=(7.0, 8.0, 9.0), std_mse=(4.0, 5.0, 6.0))
    header, rule, line = format_table([row]).splitlines()
    assert header.count("mean | std | IQM") == 3 and header.index("std units") < header.index("raw") < header.index("MAPE")
    assert len(rule.split("|")) == len(header.split("|"))
    assert line == "| Hopper-v5 | prior #1 | 10 | 1 | 4 | 5 | 6 | 1 | 2 | 3 | 7 | 8 | 9 |"


def test_two_runs_with_the_same_seed_give_the_same_digits():
    # HalfCheetah-v5 is the env whose committed numbers once failed to reproduce (a MuJoCo update);
    # 1003 steps cross its 1000-step time limit and a reset. Prior #2 exercises the sandbox too.
    a = prior_accuracy("HalfCheetah-v5", ks=(2,), n=1003, seed=0)
    b = prior_accuracy("HalfCheetah-v5", ks=(2,), n=1003, seed=0)
    assert [r.summary() for r in a] == [r.summary() for r in b]  # exact equality, every field
    assert [r.name for r in a] == ["copy baseline", "linear baseline", "prior #2"]
    assert a[0].data_sha256 and a[1].fit_sha256 not in ("", a[0].data_sha256)
    c = prior_accuracy("HalfCheetah-v5", ks=(), n=1003, seed=1)
    assert c[0].data_sha256 != a[0].data_sha256 and c[0].std_mse != a[0].std_mse


def test_linear_baseline_fits_an_exact_linear_map_to_zero_error():
    rng = np.random.default_rng(0)
    w = rng.normal(size=(4 + 2 + 1, 4))

    def make(m):
        o, u = rng.normal(size=(m, 4)), rng.uniform(-1, 1, (m, 2))
        return o, u, np.concatenate([o, u, np.ones((m, 1))], 1) @ w

    fit, held_out = make(50), make(30)
    np.testing.assert_allclose(fit_linear(*fit), w, atol=1e-10)
    rows = prior_accuracy("Hopper-v5", ks=(), data=held_out, fit_data=fit)
    assert [r.name for r in rows] == ["copy baseline", "linear baseline"]
    assert rows[1].std_mse[0] < 1e-20 < rows[0].std_mse[0]
    # by hand: 1-dim obs, next = 2 obs - act + 3 fitted from 3 points
    w1 = fit_linear(np.array([[0.0], [1], [2]]), np.array([[0.0], [1], [0]]), np.array([[3.0], [4], [7]]))
    np.testing.assert_allclose(w1, [[2], [-1], [3]], atol=1e-12)
    np.testing.assert_allclose(linear_predict(w1, np.array([[5.0]]), np.array([[1.0]])), [[12.0]])


def test_the_linear_fit_set_is_other_real_transitions():
    n = 400
    obs, act, nxt = collect_random_transitions("Hopper-v5", n, seed=0)
    fobs, fact, fnxt = collect_random_transitions("Hopper-v5", n, seed=fit_seed(0))

    def rows(*xs):
        return {np.concatenate(r).tobytes() for r in zip(*xs, strict=True)}

    assert not rows(obs, act) & rows(fobs, fact)  # disjoint: no (obs, action) is in both
    # what prior_accuracy reports is the fit on that disjoint set
    (copy, linear) = prior_accuracy("Hopper-v5", ks=(), n=n, seed=0)
    w = fit_linear(fobs, fact, fnxt)
    expect = prior_accuracy("Hopper-v5", ks=(), data=(obs, act, nxt), fit_data=(fobs, fact, fnxt))[1]
    assert linear.summary() == expect.summary()
    errs = prediction_errors(linear_predict(w, obs, act), nxt, nxt.std(axis=0))
    assert linear.std_mse[0] == pytest.approx(float(np.mean(errs["std_mse"])))
    assert linear.std_mse[0] < copy.std_mse[0]


def test_the_headline_puts_the_predictors_side_by_side():
    from sb3_prodvi.experiments.studies.accuracy import AccuracyRow

    rows = [
        AccuracyRow("E", name, 10, 0, (0.0,) * 3, (0.0,) * 3, (v, 0.0, 0.0))
        for name, v in (("copy baseline", 1.0), ("linear baseline", 0.2), ("prior #1", 0.1), ("prior #2", 0.5))
    ]
    header, _, line = format_headline(rows).splitlines()
    assert header == "| env | copy baseline | linear baseline | prior #1 | prior #2 | priors worse than linear |"
    assert line == "| E | 1 | 0.2 | 0.1 | 0.5 | 1 of 2 |"
