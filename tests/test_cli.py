"""The ``prodvi`` command line: ``train`` end to end (and resumed) at a tiny budget, validation
before anything runs, help and version, ``generate`` defaults, ``--prior-path``."""

from __future__ import annotations

import argparse
import inspect
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from _chat_server import ANALYSIS, PROGRAM, FakeChatServer, generate_argv

from sb3_prodvi import ProDVITD3, __version__, make_env
from sb3_prodvi.cli import build_parser, main
from sb3_prodvi.common.normalize import find_normmethod
from sb3_prodvi.hyperparams import LLM, OPTIM, PROTOCOL, SANDBOX
from sb3_prodvi.prior.store import available_ks, load_prior, shipped_root

TINY = ["--learning-starts", "100", "--hidden-dim", "32", "--eval-episodes", "1", "--eval-freq", "100", "--seed", "3"]


def _saved(out):
    """The saved model (with its env, normaliser restored) and replay buffer of a run folder."""
    env = make_env("Pendulum-v1")
    model = ProDVITD3.load(out / "model.zip", env=env)
    model.load_replay_buffer(out / "replay_buffer.pkl")
    stats = find_normmethod(env).get_statistics()
    return model, stats["n_accepted"] + stats["n_excluded"]


def test_train_saves_everything_and_resume_continues_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "Pendulum-v1", "--steps", "400", *TINY, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "final evaluation return" in printed
    result = json.loads((out / "result.json").read_text())
    assert result["steps"] == 400 and np.isfinite(result["final_return"])
    assert f"{result['final_return']:.1f}" in printed
    evals = np.load(out / "evaluations.npz")
    assert list(evals["timesteps"]) == [100, 200, 300, 400]
    for step, rewards in zip(evals["timesteps"], evals["results"], strict=True):  # every evaluation is printed
        assert f"eval at step {step}: return {np.mean(rewards):.1f} +- {np.std(rewards):.1f} over 1 episodes" in printed
    assert json.loads((out / "config.json").read_text())["seed"] == 3
    assert list((out / "monitor").glob("*.monitor.csv")) and not list(out.glob(".*"))  # no temp files left
    model, episodes = _saved(out)
    assert model.num_timesteps == 400 and model.replay_buffer.size() == 400 and episodes == 2
    priorities = model.replay_buffer.priorities()[:400, 0]
    assert len(np.unique(priorities)) > 10  # the LAP priorities were saved, not reset to max

    # the same --out again is refused, and nothing in it is touched
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(["train", "Pendulum-v1", "--steps", "600", *TINY, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "is not empty" in err and "--resume" in err and "Traceback" not in err
    assert main(["train", "Pendulum-v1", "--steps", "600", *TINY, "--hidden-dim", "64", "--out", str(out), "--resume"]) == 2
    assert "hidden_dim: saved 32, given 64" in capsys.readouterr().err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before

    assert main(["train", "Pendulum-v1", "--steps", "600", *TINY, "--out", str(out), "--resume"]) == 0
    printed = capsys.readouterr().out
    assert "resuming the run" in printed and "at step 400 (400 transitions" in printed
    assert "eval at step 500" in printed and "eval at step 600" in printed and "eval at step 400" not in printed
    resumed = np.load(out / "evaluations.npz")
    assert list(resumed["timesteps"]) == [100, 200, 300, 400, 500, 600]
    np.testing.assert_array_equal(resumed["results"][:4], evals["results"])
    model, episodes = _saved(out)
    assert model.num_timesteps == 600 and model.replay_buffer.size() == 600
    assert episodes == 3  # the normaliser's episode history continued (a fresh one would hold 1)
    result = json.loads((out / "result.json").read_text())
    assert result["steps"] == 600 and result["resumed_from"] == 400
    assert (out / "monitor" / "resume-400" / "0.monitor.csv").is_file()
    assert len((out / "monitor" / "0.monitor.csv").read_text().splitlines()) == 2 + 2  # kept: 2 header lines + 2


def test_resume_after_a_kill(tmp_path):
    """SIGKILL a run at any moment after its second checkpoint: what is on disk resumes cleanly."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "sb3_prodvi.cli", "train", "Pendulum-v1", *TINY, "--out", str(out)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MUJOCO_GL": "disable"}
    proc = subprocess.Popen([*cmd, "--steps", "100000"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "evaluations.npz").is_file() and len(np.load(out / "evaluations.npz")["timesteps"]) >= 2:
                break
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait()
    saved = ProDVITD3.load(out / "model.zip", env=make_env("Pendulum-v1")).num_timesteps
    assert saved >= 100 and saved % 100 == 0
    assert main(["train", "Pendulum-v1", *TINY, "--out", str(out), "--steps", str(saved + 200), "--resume"]) == 0
    timesteps = list(np.load(out / "evaluations.npz")["timesteps"])
    assert timesteps == list(range(100, saved + 201, 100))  # no gap, no duplicate around the kill
    model, _ = _saved(out)
    assert model.num_timesteps == saved + 200 and model.replay_buffer.size() >= saved - 1 + 200


def test_resume_needs_a_saved_run(tmp_path, capsys):
    assert main(["train", "Pendulum-v1", "--steps", "10", "--resume"]) == 2
    assert "--resume needs --out" in capsys.readouterr().err
    assert main(["train", "Pendulum-v1", "--steps", "10", "--out", str(tmp_path), "--resume"]) == 2
    assert "holds no resumable run (missing config.json)" in capsys.readouterr().err


def test_checkpoint_write_is_atomic(tmp_path):
    from sb3_prodvi.experiments.run.checkpoint import atomic_write

    target = tmp_path / "model.zip"
    target.write_bytes(b"previous checkpoint")

    def killed_midway(path):
        path.write_bytes(b"half a ")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, killed_midway)
    assert target.read_bytes() == b"previous checkpoint" and [p.name for p in tmp_path.iterdir()] == ["model.zip"]
    atomic_write(target, lambda path: path.write_bytes(b"new"))
    assert target.read_bytes() == b"new"


def test_train_takes_the_env_as_an_option_too(tmp_path, capsys):
    """``prodvi train --env Hopper-v5``, as ``prodvi zoo train --env``; the README's positional form
    stays; both given must agree; neither is one line."""
    out = tmp_path / "run"
    assert main(["train", "--env", "Pendulum-v1", "--steps", "200", *TINY, "--out", str(out)]) == 0
    assert json.loads((out / "config.json").read_text())["env_id"] == "Pendulum-v1"
    args = build_parser().parse_args(["train", "Hopper-v5", "--prior", "1", "--env", "Hopper-v5"])
    assert (args.env, args.env_option, args.prior) == ("Hopper-v5", "Hopper-v5", 1)
    capsys.readouterr()
    assert main(["train", "Pendulum-v1", "--env", "Hopper-v5", "--steps", "10"]) == 2
    assert "the environment is given twice, 'Pendulum-v1' and --env 'Hopper-v5': give one" in capsys.readouterr().err
    assert main(["train", "--steps", "10"]) == 2
    assert "an environment id is needed: prodvi train Hopper-v5 (or --env Hopper-v5)" in capsys.readouterr().err


def test_resume_refuses_a_run_started_under_other_settings(tmp_path, capsys):
    """A run's config.json records the settings of hyperparams.py it computes with; --resume after a
    change of one is refused naming it (the checkpoint would go on with the old number, a fresh part
    of the run with the new), leaving the run as it was; a config.json without the record resumes."""
    from sb3_prodvi.hyperparams import LAP, settings_record

    out = tmp_path / "run"
    assert main(["train", "Pendulum-v1", "--steps", "200", *TINY, "--out", str(out)]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["settings"] == settings_record() and config["settings"]["LAP.priority_exponent"] == LAP.priority_exponent
    config["settings"]["LAP.priority_exponent"] = 0.6  # as if the run started when the default was 0.6
    (out / "config.json").write_text(json.dumps(config))
    capsys.readouterr()
    assert main(["train", "Pendulum-v1", "--steps", "300", *TINY, "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert (
        f"--resume: hyperparams.py changed since the run in {out} started (then -> now): "
        f"LAP.priority_exponent 0.6 -> {LAP.priority_exponent!r}; resume it with the code it started with"
    ) in err
    assert json.loads((out / "config.json").read_text())["settings"]["LAP.priority_exponent"] == 0.6  # untouched
    del config["settings"]  # an older revision's config.json
    (out / "config.json").write_text(json.dumps(config))
    with pytest.warns(UserWarning, match="predates the settings record"):
        assert main(["train", "Pendulum-v1", "--steps", "300", *TINY, "--out", str(out), "--resume"]) == 0
    assert json.loads((out / "config.json").read_text())["settings"] == settings_record()


def test_train_reports_normalised_score_for_paper_tasks(capsys):
    rc = main(
        [
            "train",
            "Hopper-v5",
            "--algo",
            "deep_td3",
            "--steps",
            "120",
            "--learning-starts",
            "60",
            "--hidden-dim",
            "16",
            "--eval-episodes",
            "1",
            "--eval-freq",
            "60",
        ]
    )
    assert rc == 0
    printed = capsys.readouterr().out
    assert "deep_td3-normalised score" in printed and "eval at step 60: return" in printed


@pytest.mark.parametrize(
    "args, where",
    [
        (["train", "Pendulum-v1", "--eval-episodes", "0"], "argument --eval-episodes: must be positive, got 0"),
        (["train", "Pendulum-v1", "--eval-freq", "-5"], "argument --eval-freq: must be positive, got -5"),
        (["train", "Pendulum-v1", "--hidden-dim", "0"], "argument --hidden-dim: must be positive"),
        (["train", "Pendulum-v1", "--hidden-dim", "1.5"], "argument --hidden-dim: expected an integer, got '1.5'"),
        (["train", "Pendulum-v1", "--learning-starts", "-1"], "argument --learning-starts: must be >= 0, got -1"),
        (["train", "Pendulum-v1", "--steps", "0"], "argument --steps: must be positive"),
        (["train", "Pendulum-v1", "--device", "gpu"], "argument --device: expected auto, cpu, cuda, cuda:N or mps"),
        (["train", "Pendulum-v1", "--algo", "dqn"], "argument --algo: invalid choice: 'dqn'"),
        (["train", "Pendulum-v1", "--shrink-alpha", "2"], "argument --shrink-alpha: must be in [0, 1]"),
        (["train", "Pendulum-v1", "--shrink-alpha", "nan"], "argument --shrink-alpha: must be in [0, 1], got nan"),
        (["train", "Pendulum-v1", "--shrink-alpha", "-0.1"], "argument --shrink-alpha: must be in [0, 1], got -0.1"),
        (["train", "Pendulum-v1", "--shrink-alpha", "half"], "argument --shrink-alpha: expected a number, got 'half'"),
        (["train", "Pendulum-v1", "--alpha", "0.5"], "--alpha is now --shrink-alpha"),
        (["train", "Pendulum-v1", "--sandbox-timeout", "0"], "argument --sandbox-timeout: must be positive"),
        (["check", "Hopper-v5", "--n", "0"], "argument --n: must be positive, got 0"),
        (["check", "Hopper-v5", "--k", "0"], "argument --k: must be positive"),
        (["generate", "Hopper-v5", "--model", "m", "--llm-timeout", "0"], "argument --llm-timeout: must be positive"),
        (
            ["generate", "Hopper-v5", "--model", "m", "--llm-timeout", "nan"],
            "argument --llm-timeout: must be positive, got nan",
        ),
        (["sweep", "--gpus-per-trial", "-1"], "argument --gpus-per-trial: must be >= 0, got -1"),
        (["sweep", "--gpus-per-trial", "nan"], "argument --gpus-per-trial: must be >= 0, got nan"),
        (["generate", "Hopper-v5", "--model", "m", "--timeout", "60"], "--timeout is now --llm-timeout"),
    ],
)
def test_bad_arguments_are_refused_before_anything_runs(args, where, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert where in err.strip().splitlines()[-1] and "Traceback" not in err


def test_unavailable_cuda_is_refused(capsys):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    assert main(["train", "Pendulum-v1", "--device", "cuda"]) == 2
    assert "argument --device: cuda: CUDA is not available on this machine" in capsys.readouterr().err


def test_bad_input_is_one_line_not_a_traceback(capsys):
    assert main(["train", "CartPole-v1", "--steps", "10"]) == 2
    assert "supports" in capsys.readouterr().err
    assert main(["train", "NoSuchEnv-v0", "--steps", "10"]) == 2
    assert main(["train", "Pendulum-v1", "--algo", "deep_td3", "--no-aux", "--steps", "10"]) == 2
    assert main(["train", "Pendulum-v1", "--prior-path", "x", "--steps", "10"]) == 2
    assert "apply only with --prior K" in capsys.readouterr().err


def test_help_shows_defaults_and_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"prodvi {__version__}"
    assert main(["train", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: prodvi_td3)" in text and "--resume" in text and "the task's paper budget" in text
    assert f"the paper's {OPTIM.learning_starts}" in text and "evaluate every --eval-freq steps" in text
    assert f"(default: {PROTOCOL.eval_freq})" in text and f"(default: {SANDBOX.sandbox_timeout_s})" in text
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "user priors root" in text
    # the description's "Subcommands:" block names every subcommand the parser has
    listed = {line.split()[0] for line in text.split("Subcommands:", 1)[1].split("\n\n", 1)[0].splitlines() if line.strip()}
    subparsers = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert listed == set(subparsers.choices)
    assert main(["generate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default: {LLM.llm_timeout_s})" in text and f"(default: {LLM.max_retries})" in text


def test_generate_defaults_to_the_user_root_that_train_and_check_search(tmp_path, monkeypatch, capsys):
    args = build_parser().parse_args(["generate", "Hopper-v5", "--model", "m"])
    assert (args.llm_timeout, args.max_retries, args.out) == (LLM.llm_timeout_s, LLM.max_retries, None)
    monkeypatch.setenv("PRODVI_PRIORS", str(tmp_path / "user"))
    monkeypatch.setenv("PRODVI_TEST_KEY", "sk-test")
    with FakeChatServer([(200, ANALYSIS, "stop"), (200, PROGRAM, "stop")]) as server:
        assert main(generate_argv("Hopper-v5", server)) == 0
    k = max(available_ks("Hopper-v5", shipped_root())) + 1  # numbered after the shipped Hopper priors
    folder = tmp_path / "user" / "Hopper-v5" / str(k)
    assert f"saved {folder}" in capsys.readouterr().out
    prior = load_prior("Hopper-v5", k=k)
    assert prior.path == folder and prior.source == PROGRAM
    assert (prior.meta["sampling"]["llm_timeout_s"], prior.meta["sampling"]["max_retries"]) == (
        LLM.llm_timeout_s,
        LLM.max_retries,
    )
    assert load_prior("Hopper-v5", k=1).path == shipped_root() / "Hopper-v5" / "1"
    assert main(["check", "Hopper-v5", "--k", str(k), "--n", "200"]) == 0
    assert capsys.readouterr().out.startswith(f"prior: {folder}")


def test_prior_path_is_the_root_searched(tmp_path, capsys):
    mine = tmp_path / "mine"
    shutil.copytree(shipped_root() / "Hopper-v5" / "1", mine / "Hopper-v5" / "7")
    assert main(["check", "Hopper-v5", "--k", "7", "--prior-path", str(mine), "--n", "200"]) == 0
    assert capsys.readouterr().out.startswith(f"prior: {mine / 'Hopper-v5' / '7'}")
    assert main(["check", "Hopper-v5", "--prior-path", str(mine), "--n", "200"]) == 2  # k=1 is not there
    assert f"no prior #1 for 'Hopper-v5' under {mine}; available: 7" in capsys.readouterr().err
    assert main(["train", "Hopper-v5", "--prior", "1", "--prior-path", str(tmp_path / "none"), "--steps", "10"]) == 2
    assert f"no priors for 'Hopper-v5' under {tmp_path / 'none' / 'Hopper-v5'}" in capsys.readouterr().err


def test_the_studies_defaults_are_the_study_settings():
    from sb3_prodvi.experiments.studies.accuracy import prior_accuracy
    from sb3_prodvi.experiments.studies.probe import ProbeConfig
    from sb3_prodvi.hyperparams import STUDY

    args = build_parser().parse_args(["study", "probe", "Hopper-v5"])
    assert (args.n, args.n_synthetic, args.updates, args.replay_steps) == (
        STUDY.accuracy_n,
        STUDY.probe_n_synthetic,
        STUDY.probe_updates,
        STUDY.probe_replay_steps,
    )
    assert (ProbeConfig().updates, ProbeConfig().n_synthetic) == (STUDY.probe_updates, STUDY.probe_n_synthetic)
    assert inspect.signature(prior_accuracy).parameters["n"].default == STUDY.accuracy_n
