"""The ``prodvi`` command line: ``train`` end to end at a tiny budget, and clear errors."""

from __future__ import annotations

import json

import numpy as np

from sb3_prodvi import ProDVITD3, make_env
from sb3_prodvi.cli import main


def test_train_prints_final_return_and_saves_everything(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["train", "Pendulum-v1", "--steps", "300", "--learning-starts", "100", "--hidden-dim", "16",
               "--eval-episodes", "1", "--eval-freq", "150", "--out", str(out), "--seed", "3"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "final evaluation return" in printed
    result = json.loads((out / "result.json").read_text())
    assert result["steps"] == 300 and np.isfinite(result["final_return"])
    assert f"{result['final_return']:.1f}" in printed
    evals = np.load(out / "evaluations.npz")
    assert list(evals["timesteps"]) == [150, 300]
    assert json.loads((out / "config.json").read_text())["seed"] == 3
    model = ProDVITD3.load(out / "model.zip", env=make_env("Pendulum-v1"))  # saved after every evaluation
    assert model.num_timesteps == 300
    assert list((out / "monitor").glob("*.monitor.csv"))


def test_train_reports_normalised_score_for_paper_tasks(tmp_path, capsys):
    rc = main(["train", "Hopper-v5", "--algo", "deep_td3", "--steps", "120", "--learning-starts", "60",
               "--hidden-dim", "16", "--eval-episodes", "1"])
    assert rc == 0
    assert "deep_td3-normalised score" in capsys.readouterr().out


def test_bad_input_is_one_line_not_a_traceback(capsys):
    assert main(["train", "Pendulum-v1", "--algo", "dqn", "--steps", "10"]) == 2
    err = capsys.readouterr().err
    assert "unknown algorithm 'dqn'" in err and "Traceback" not in err
    assert main(["train", "CartPole-v1", "--steps", "10"]) == 2
    assert "supports" in capsys.readouterr().err
    assert main(["train", "NoSuchEnv-v0", "--steps", "10"]) == 2
    assert main(["train", "Pendulum-v1", "--algo", "deep_td3", "--no-aux", "--steps", "10"]) == 2
