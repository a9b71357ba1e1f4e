"""A run's own records: evaluations.jsonl (each episode, normalised score), run.json (versions, git)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from sb3_prodvi.cli import main
from sb3_prodvi.experiments.run.log import evaluation_record, package_hash, read_evaluations, source_revision, trim_evaluations
from sb3_prodvi.scores import normalized_score

TINY = ["--steps", "300", "--learning-starts", "100", "--hidden-dim", "16", "--eval-freq", "150", "--eval-episodes", "2"]


REPO = Path(__file__).resolve().parents[1]


def _is_revision(rev: str) -> bool:
    """A git revision (40 hex, ``+dirty`` maybe) or, outside git, a content hash; never a version string."""
    return bool(re.fullmatch(r"[0-9a-f]{40}(\+dirty)?|sha256:[0-9a-f]{64}", rev))


def _copy_as_wheel(dest: Path) -> Path:
    """The package as a wheel installs it: ``sb3_prodvi/`` with the data inside ``_data/``, no git."""
    package = dest / "sb3_prodvi"
    import sb3_prodvi

    shutil.copytree(Path(sb3_prodvi.__file__).parent, package, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("priors", "prompts", "zoo_configs"):
        if not (package / "_data" / name).is_dir():  # a checkout keeps them at the top level
            shutil.copytree(REPO / name, package / "_data" / name, ignore=shutil.ignore_patterns("__pycache__"))
    return package


def test_a_tree_without_git_is_named_by_its_content(tmp_path):
    """A wheel, an sdist or a copy a cluster ships is named by a hash of its files, not by its version
    string; the hash is the same as the checkout's for the same files and changes with any of them."""
    package = _copy_as_wheel(tmp_path / "site")
    code = "from sb3_prodvi.experiments.run.log import source_revision; print(source_revision())"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PRODVI_SOURCE")}
    ran = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
        env={**env, "PYTHONPATH": str(package.parent)},
    )
    copied = ran.stdout.strip()
    assert copied.startswith("sha256:") and _is_revision(copied), copied
    assert copied == package_hash(package) == package_hash()  # the checkout's files, read where they live
    if not (REPO / ".git").exists():  # the suite itself run outside a checkout
        assert source_revision() == copied
    (package / "_data" / "prompts" / next(p.name for p in (package / "_data" / "prompts").glob("*.txt"))).write_text("x")
    assert package_hash(package) != copied  # a data file is part of the code
    (package / "__init__.py").write_text((package / "__init__.py").read_text() + "\n")
    assert source_revision(package.parent) == package_hash(package) not in (copied, "unknown")


def test_a_shipped_copy_takes_the_drivers_revision_only_when_its_content_matches(tmp_path, monkeypatch):
    package = _copy_as_wheel(tmp_path / "site")
    monkeypatch.setenv("PRODVI_SOURCE_REVISION", "a" * 40)
    monkeypatch.setenv("PRODVI_SOURCE_HASH", package_hash(package))
    assert source_revision(package.parent) == "a" * 40
    (package / "__init__.py").write_text((package / "__init__.py").read_text() + "\n")  # another node's edit
    assert source_revision(package.parent) == package_hash(package) != os.environ["PRODVI_SOURCE_HASH"]


def test_evaluation_record_normalises_paper_tasks_only():
    rec = evaluation_record(5000, [100.0, 300.0], [10, 20], "Hopper-v5", "prodvi_sac", 1.0)
    assert rec["mean"] == 200.0 and rec["std"] == 100.0 and rec["reference"] == "deep_sac"
    assert rec["normalized"] == float(normalized_score("Hopper-v5", 200.0, reference="deep_sac"))
    assert evaluation_record(1, [1.0], [1], "Pendulum-v1", "prodvi_td3", 0.0)["normalized"] is None


def test_a_run_logs_every_evaluation_and_its_provenance(tmp_path):
    out = tmp_path / "run"
    assert main(["train", "Hopper-v5", "--out", str(out), "--seed", "3", *TINY]) == 0
    records = read_evaluations(out)
    with np.load(out / "evaluations.npz") as npz:
        assert [r["step"] for r in records] == list(npz["timesteps"]) == [150, 300]
        for r, returns in zip(records, npz["results"], strict=True):
            np.testing.assert_allclose(r["returns"], returns)
            assert len(r["returns"]) == 2 and r["reference"] == "deep_td3"
            assert r["normalized"] == float(normalized_score("Hopper-v5", np.mean(returns)))
    info = json.loads((out / "run.json").read_text())
    assert info["versions"]["torch"] and info["versions"]["stable-baselines3"] and info["python"]
    assert info["versions"]["sb3-prodvi"]  # all of the stack, not only the packages a sweep pins
    assert _is_revision(info["git_revision"])
    trim_evaluations(out, 150)
    assert [r["step"] for r in read_evaluations(out)] == [150]


def test_result_json_reports_the_logged_evaluation_at_the_last_step(tmp_path):
    out = tmp_path / "run"
    assert main(["train", "Hopper-v5", "--out", str(out), "--seed", "3", *TINY]) == 0  # evaluations at 150, 300
    last = read_evaluations(out)[-1]
    result = json.loads((out / "result.json").read_text())
    assert last["step"] == result["steps"] == 300
    assert (result["final_return"], result["final_std"]) == (last["mean"], last["std"])


def _normaliser_state(norm) -> tuple:
    """What an episode seen by a training normaliser changes (accepted or excluded from the statistics)."""
    s = norm.get_statistics()
    return (
        s["first_moment"].tobytes(),
        s["second_moment"].tobytes(),
        s["weight"],
        len(s["queue"]),
        s["n_accepted"],
        s["n_excluded"],
        norm.obs_rms.mean.tobytes(),
        norm.obs_rms.var.tobytes(),
    )


def test_evaluations_are_deterministic_on_the_frozen_synced_normaliser(tmp_path, monkeypatch):
    """Every evaluation (EvalCallback's, and the final one at 300, off the 200-step grid) predicts
    deterministically and leaves the eval env's normaliser as it was synced from the training env;
    the final one is logged like the others, and result.json reports it."""
    from stable_baselines3.common import callbacks, evaluation

    from sb3_prodvi.common.normalize import find_normmethod
    from sb3_prodvi.experiments.run.train import TrainConfig, run_training

    real, calls = evaluation.evaluate_policy, []

    def spy(model, env, *args, **kwargs):
        norm, train_norm = find_normmethod(env), find_normmethod(model.get_env())
        before = _normaliser_state(norm)
        synced = np.array_equal(norm.obs_rms.mean, train_norm.obs_rms.mean) and np.array_equal(
            norm.obs_rms.var, train_norm.obs_rms.var
        )
        predict, flags = model.predict, []

        def recording_predict(*a, deterministic=False, **kw):
            flags.append(deterministic)
            return predict(*a, deterministic=deterministic, **kw)

        model.predict = recording_predict
        try:
            returned = real(model, env, *args, **kwargs)
        finally:
            del model.predict
        calls.append(
            {
                "step": model.num_timesteps,
                "flags": flags,
                "training": norm.training,
                "synced": synced,
                "frozen": _normaliser_state(norm) == before,
            }
        )
        return returned

    monkeypatch.setattr(callbacks, "evaluate_policy", spy)
    monkeypatch.setattr(evaluation, "evaluate_policy", spy)
    out = tmp_path / "run"
    cfg = TrainConfig(
        env_id="Hopper-v5",
        steps=300,
        seed=5,
        learning_starts=100,
        hidden_dim=16,
        eval_freq=200,
        eval_episodes=2,
        out=str(out),
        algo_kwargs={"buffer_size": 1000, "batch_size": 32},
    )
    result = run_training(cfg, progress_bar=False)
    assert [c["step"] for c in calls] == [200, 300]
    for c in calls:
        assert c["flags"] and all(f is True for f in c["flags"]), c["step"]
        assert c["training"] is False and c["synced"] and c["frozen"], c
    records = read_evaluations(out)
    with np.load(out / "evaluations.npz") as npz:
        assert [r["step"] for r in records] == list(npz["timesteps"]) == [200, 300]
        np.testing.assert_allclose(records[-1]["returns"], npz["results"][-1])
    assert (result["final_return"], result["final_std"]) == (records[-1]["mean"], records[-1]["std"])
    assert json.loads((out / "result.json").read_text())["final_return"] == records[-1]["mean"]


def test_the_heartbeat_and_its_staleness_are_run_protocol_settings():
    """The run lock's heartbeat period and how many missed beats make a run stale live in
    hyperparams.py (``PROTOCOL.heartbeat_s``, ``PROTOCOL.stale_after_beats``), not in lock.py."""
    import inspect

    from sb3_prodvi.experiments.run import lock
    from sb3_prodvi.hyperparams import PROTOCOL

    assert inspect.signature(lock.heartbeat).parameters["every"].default == PROTOCOL.heartbeat_s == 30.0
    assert inspect.signature(lock.is_running).parameters["stale_after"].default == 4 * PROTOCOL.heartbeat_s
    assert not hasattr(lock, "HEARTBEAT_SECONDS")
