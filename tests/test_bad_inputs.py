"""Every bad input is one clear line (exit 2) before anything starts (issue 17, item 5).

The same check (:func:`sb3_prodvi.experiments.run.validate.validate_config`) guards ``prodvi train``
and ``prodvi sweep``: a refused sweep starts no Ray and writes no ``sweep.json``.
"""

from __future__ import annotations

import json
import shutil

import pytest

from sb3_prodvi.cli import main
from sb3_prodvi.experiments.run.train import TrainConfig, run_training
from sb3_prodvi.experiments.sweep.driver import plan

TINY = ["--steps", "200", "--learning-starts", "50", "--hidden-dim", "16", "--eval-freq", "100", "--eval-episodes", "1"]
SWEEP = ["--tasks", "Pendulum-v1", "--variants", "backbone", "--seeds", "1", *TINY]


def refused(capsys, argv: list[str], *needles: str) -> str:
    """Run ``prodvi argv``: exit 2, one line on stderr naming the problem, nothing on stdout."""
    capsys.readouterr()
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and not captured.out.strip()
    errors = [line for line in captured.err.splitlines() if ": error: " in line]  # argparse adds usage lines first
    assert len(errors) == 1 and captured.err.rstrip().endswith(errors[0]), captured.err
    line = errors[0]
    assert line.startswith(f"prodvi {argv[0]}: error: "), line
    for needle in needles:
        assert needle in line, line
    return line


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "a_file"
    path.write_text("not a folder\n")
    return path


def test_train_refuses_bad_settings_before_anything_starts(capsys, tmp_path, a_file):
    refused(capsys, ["train", "Pendulum-v1", *TINY, "--out", str(a_file / "run")], f"{a_file} is a file, not a folder")
    refused(capsys, ["train", "Pendulum-v1", *TINY, "--out", str(a_file)], "is a file")
    refused(capsys, ["train", "Pendulum-v1", *TINY, "--seed", "-1"], "--seed", ">= 0")
    refused(capsys, ["train", "Pendulum-v1", *TINY, "--seed", str(2**32)], "--seed", "4294967295")
    refused(capsys, ["train", "Pendulum-v1", "--steps", "200", "--hidden-dim", "100000000"], "--hidden-dim 100000000")
    assert list(tmp_path.iterdir()) == [a_file]  # nothing made


def test_train_api_validates_the_config_before_out_is_made(tmp_path):
    out = tmp_path / "run"
    for bad in (
        {"seed": -1},
        {"hidden_dim": 10**8},
        {"learning_starts": -5},
        {"shrink_alpha": 5.0, "prior_k": 1},
        {"sandbox_timeout_s": 0.0},
        {"eval_episodes": 0},
        {"algo": "ppo"},
        {"env_id": "Nope-v1"},
    ):
        cfg = TrainConfig(**{"env_id": "Pendulum-v1", "steps": 200, "hidden_dim": 16, "out": str(out), **bad})
        with pytest.raises(ValueError):
            run_training(cfg, progress_bar=False)
        assert not out.exists(), bad


def test_output_folders_that_are_files_are_refused(capsys, a_file, tmp_path):
    refused(capsys, ["describe", "Pendulum-v1", "--out", str(a_file)], f"--out {a_file} is a file")
    refused(capsys, ["describe", "Pendulum-v1", "--out", str(a_file / "x")], "is a file, not a folder")
    refused(capsys, ["report", str(tmp_path), "--out", str(a_file)], f"--out {a_file} is a file")
    refused(capsys, ["sweep", "--out", str(a_file), *SWEEP], f"--out {a_file} is a file, not a sweep folder")
    refused(capsys, ["sweep", "--out", str(a_file), *SWEEP, "--status"], "is a file")


def test_zoo_enjoy_with_a_missing_folder(capsys, tmp_path):
    pytest.importorskip("rl_zoo3")
    refused(
        capsys,
        ["zoo", "enjoy", "--algo", "prodvi_td3", "--env", "Pendulum-v1", "-f", str(tmp_path / "missing")],
        f"-f {tmp_path / 'missing'}: no such folder",
    )


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--shrink-alpha", "5"], "--shrink-alpha"),
        (["--alpha", "0.5"], "--alpha is now --shrink-alpha"),
        (["--learning-starts", "-5"], "--learning-starts"),
        (["--seeds", "abc"], "'abc' is not an integer seed"),
        (["--seeds", "1,-3"], "seed -3 is outside"),
        (["--cpus-per-trial", "-1"], "--cpus-per-trial"),
        (["--cpus-per-trial", "4096"], "--cpus-per-trial 4096: this machine has"),
        (["--gpus-per-trial", "-1"], "--gpus-per-trial"),
        (["--hidden-dim", "100000000"], "--hidden-dim 100000000"),
        (["--tasks", "Nope-v1"], "Unknown environment id 'Nope-v1'"),
        (["--variants", "backbone+prodvi[shrink_alpha=5]"], "shrink_alpha=5 must be in [0, 1]"),
        (["--variants", "backbone+prodvi[n=abc]"], "n='abc' is not a number"),
    ],
)
def test_sweep_refuses_before_ray_or_sweep_json(capsys, tmp_path, extra, needle):
    out = tmp_path / "sweep"
    refused(capsys, ["sweep", "--out", str(out), *SWEEP, *extra], needle)
    assert not out.exists()  # no sweep.json, no run folder
    ray = pytest.importorskip("ray")
    assert not ray.is_initialized()


def test_cuda_on_a_machine_without_it(capsys, tmp_path):
    torch = pytest.importorskip("torch")
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    refused(capsys, ["train", "Pendulum-v1", *TINY, "--device", "cuda"], "CUDA is not available")
    out = tmp_path / "sweep"
    refused(capsys, ["sweep", "--out", str(out), *SWEEP, "--device", "cuda"], "--device cuda: CUDA is not available")
    # on a cluster the workers may have GPUs, but a run that reserves none sees none
    refused(
        capsys, ["sweep", "--out", str(out), *SWEEP, "--device", "cuda", "--address", "127.0.0.1:1"], "--gpus-per-trial > 0"
    )
    assert not out.exists()


def test_sweep_json_with_a_bad_setting_is_refused_by_the_same_check(capsys, tmp_path):
    saved = {
        "tasks": "Pendulum-v1",
        "algo": "td3",
        "variants": "backbone+prodvi",
        "seeds": "1",
        "steps": 200,
        "learning_starts": -5,
        "hidden_dim": 16,
        "eval_freq": 100,
        "eval_episodes": 1,
        "n_synthetic": None,
        "alpha": None,
        "device": "auto",
        "preset": None,
    }
    (tmp_path / "sweep.json").write_text(json.dumps(saved))
    refused(capsys, ["sweep", "--out", str(tmp_path), "--status"], "--learning-starts -5")
    with pytest.raises(ValueError, match=r"--shrink-alpha 5"):
        plan(tmp_path, tasks="Pendulum-v1", algo="td3", variants="backbone+prodvi", seeds="1", shrink_alpha=5)
    saved.update(learning_starts=100, alpha=5)  # an older revision's sweep.json: alpha is shrink_alpha
    (tmp_path / "sweep.json").write_text(json.dumps(saved))
    refused(capsys, ["sweep", "--out", str(tmp_path), "--status"], "--shrink-alpha 5")


def test_damaged_config_and_evaluations_name_the_file(capsys, tmp_path):
    out = tmp_path / "run"
    assert main(["train", "Pendulum-v1", *TINY, "--out", str(out)]) == 0
    good = {name: (out / name).read_text() for name in ("config.json", "evaluations.jsonl", "run.json")}
    resume = ["train", "Pendulum-v1", *TINY, "--steps", "300", "--out", str(out), "--resume"]
    damage = [
        ("config.json", '{"env_id": ', "config.json: not a run config"),
        ("config.json", "[1, 2]\n", "config.json: not a run config"),
        ("evaluations.jsonl", good["evaluations.jsonl"] + "garbage\n", "evaluations.jsonl: line 3 is not JSON"),
        ("evaluations.jsonl", '{"mean": 3}\n', "evaluations.jsonl: line 1 is not an evaluation record"),
        ("run.json", "{", "run.json: not a run info file"),
    ]
    for name, text, needle in damage:
        (out / name).write_text(text)
        assert str(out / name) in refused(capsys, resume, needle)
        (out / name).write_text(good[name])
        assert (out / "result.json").is_file()  # the finished run still counts as done
    shutil.rmtree(out)
