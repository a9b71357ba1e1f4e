"""A checkpoint is one unit: a kill at every boundary of its save resumes exactly, and a damaged
or disagreeing checkpoint is refused with one line before anything in the run folder changes
(issue: reliability)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from sb3_prodvi.experiments.run import checkpoint as ckpt

TINY = [
    "Pendulum-v1",
    "--learning-starts",
    "60",
    "--hidden-dim",
    "16",
    "--eval-episodes",
    "1",
    "--eval-freq",
    "60",
    "--seed",
    "5",
    "--steps",
    "240",
]


def _train(out, *extra, kill_at=None):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MUJOCO_GL": "disable"}
    env.pop("PRODVI_FAULT_KILL_AT", None)
    if kill_at:
        env["PRODVI_FAULT_KILL_AT"] = kill_at
    return subprocess.run(
        [sys.executable, "-m", "sb3_prodvi.cli", "train", *TINY, "--out", str(out), *extra],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _outcome(out):
    """What the run ended with: its evaluations, the final model's weights, the buffer's transitions."""
    import numpy as np

    from sb3_prodvi import ProDVITD3

    evals = [(r["step"], r["returns"]) for r in map(json.loads, (out / "evaluations.jsonl").read_text().splitlines())]
    model = ProDVITD3.load(out / "model.zip", device="cpu")
    model.load_replay_buffer(out / "replay_buffer.pkl")
    weights = {k: v.numpy().copy() for k, v in model.policy.state_dict().items()}
    buf = model.replay_buffer
    return evals, weights, np.asarray(buf.observations[: buf.size()]).copy()


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "run"
    done = _train(out)
    assert done.returncode == 0, done.stderr
    return _outcome(out)


@pytest.mark.parametrize("boundary", ckpt.BOUNDARIES)
def test_a_kill_at_each_boundary_of_the_save_resumes_as_the_uninterrupted_run(tmp_path, boundary, uninterrupted):
    import numpy as np

    out = tmp_path / "run"
    killed = _train(out, kill_at=f"{boundary}@2")  # the second save: a checkpoint to fall back on exists
    assert killed.returncode == -9, killed.stderr
    resumed = _train(out, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    evals, weights, observations = _outcome(out)
    assert [s for s, _ in evals] == [s for s, _ in uninterrupted[0]] == [60, 120, 180, 240]
    for (_, a), (_, b) in zip(evals, uninterrupted[0], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-6)
    assert weights.keys() == uninterrupted[1].keys()
    for k in weights:
        np.testing.assert_allclose(weights[k], uninterrupted[1][k], rtol=1e-5, atol=1e-6, err_msg=k)
    np.testing.assert_array_equal(observations, uninterrupted[2])
    assert len(list((out / ckpt.FOLDERS).iterdir())) == 1 and not list(out.glob(".*.tmp"))  # leftovers removed


@pytest.fixture(scope="module")
def _finished_once(tmp_path_factory):
    out = tmp_path_factory.mktemp("finished") / "run"
    assert _train(out).returncode == 0
    return out


@pytest.fixture
def finished(tmp_path, _finished_once):
    """A finished run of its own (a copy of one trained once: the tests damage it), its links kept as links."""
    import shutil

    out = tmp_path / "run"
    shutil.copytree(_finished_once, out, symlinks=True)
    return out


def _snapshot(out):
    return {str(p.relative_to(out)): (p.stat().st_mtime_ns, p.stat().st_size) for p in out.rglob("*") if p.is_file()}


@pytest.mark.parametrize("name", [ckpt.BUFFER, ckpt.STATE, ckpt.MODEL, ckpt.EVALUATIONS, ckpt.MANIFEST])
def test_a_damaged_checkpoint_file_is_named_and_nothing_changes(finished, name):
    path = finished / ckpt.CURRENT / name
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    before = _snapshot(finished)
    done = _train(finished, "--steps", "300", "--resume")
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1 and name in done.stderr and "error:" in done.stderr
    assert _snapshot(finished) == before  # result.json, config.json, run.json, monitor/: untouched


def test_an_evaluation_log_that_disagrees_with_the_checkpoint_is_refused(finished):
    log = finished / "evaluations.jsonl"
    log.write_text("".join(log.read_text().splitlines(keepends=True)[1:]))  # the step-60 line lost
    done = _train(finished, "--steps", "300", "--resume")
    assert done.returncode == 2 and "evaluations.jsonl: evaluations at steps [120, 180, 240]" in done.stderr


@pytest.fixture(scope="module")
def shorter(tmp_path_factory):
    other = tmp_path_factory.mktemp("other") / "run"
    assert _train(other, "--steps", "120").returncode == 0
    return other


@pytest.mark.parametrize("name, says", [(ckpt.MODEL, "step 120"), (ckpt.STATE, "step 120"), (ckpt.BUFFER, "transitions 120")])
def test_a_checkpoint_file_of_another_step_is_refused(finished, shorter, name, says):
    """A manifest rewritten to match swapped files still names the disagreement (step, not hash)."""
    folder = (finished / ckpt.CURRENT).resolve()
    (folder / name).write_bytes(((shorter / ckpt.CURRENT).resolve() / name).read_bytes())
    manifest = json.loads((folder / ckpt.MANIFEST).read_text())
    manifest["files"][name] = {"bytes": (folder / name).stat().st_size, "sha256": ckpt.file_sha256(folder / name)}
    (folder / ckpt.MANIFEST).write_text(json.dumps(manifest))
    done = _train(finished, "--steps", "300", "--resume")
    assert done.returncode == 2 and f"{name}: {says}, but manifest.json says 240" in done.stderr


def test_a_finished_run_off_the_evaluation_grid_extends(tmp_path):
    """The end-of-run checkpoint holds the final evaluation (step 250, not a multiple of 60)."""
    out = tmp_path / "run"
    assert _train(out, "--steps", "250").returncode == 0
    done = _train(out, "--steps", "300", "--resume")
    assert done.returncode == 0, done.stderr
    steps = [json.loads(x)["step"] for x in (out / "evaluations.jsonl").read_text().splitlines()]
    assert steps == [60, 120, 180, 240, 250, 300]


def test_a_checkpoint_without_its_link_is_named_never_deleted(finished):
    import shutil

    from sb3_prodvi.experiments.sweep.driver import run_status

    folder = (finished / ckpt.CURRENT).resolve()
    (finished / ckpt.CURRENT).unlink()  # what a copy that skips links leaves
    (finished / "result.json").unlink()
    assert run_status(finished, 240) == "partial"  # a sweep resumes (and is refused), never rmtree's it
    done = _train(finished, "--steps", "300", "--resume")
    assert done.returncode == 2 and f"missing, but {folder} holds a checkpoint" in done.stderr
    again = _train(finished, "--restart")
    assert again.returncode == 2 and "holds a checkpoint" in again.stderr and (folder / ckpt.MANIFEST).is_file()

    # copied with its links followed: a real folder where the link was
    shutil.copytree(folder, finished / ckpt.CURRENT)
    done = _train(finished, "--steps", "300", "--resume")
    assert done.returncode == 2 and "a folder, not the link" in done.stderr


def test_a_checkpoint_of_another_run_is_refused(finished, shorter, tmp_path):
    import shutil

    alien = tmp_path / "alien"
    shutil.copytree(finished, alien, symlinks=True)
    config = json.loads((alien / "config.json").read_text())
    (alien / "config.json").write_text(json.dumps({**config, "seed": 6}))
    done = _train(alien, "--seed", "6", "--resume")
    assert done.returncode == 2 and "a checkpoint of another run" in done.stderr


def test_an_old_layout_checkpoint_is_refused_with_what_it_is(tmp_path):
    out = tmp_path / "run"
    assert _train(out, "--steps", "120").returncode == 0
    folder = (out / ckpt.CURRENT).resolve()
    for name in ckpt.LINKED:
        (out / name).unlink()
        (out / name).write_bytes((folder / name).read_bytes())
    (out / ckpt.CURRENT).unlink()
    import shutil

    shutil.rmtree(out / ckpt.FOLDERS)  # the old layout: the files in out/ itself, no folder, no manifest
    done = _train(out, "--resume")
    assert done.returncode == 2 and "older layout" in done.stderr


def test_a_run_killed_before_its_first_checkpoint_restarts_with_restart(tmp_path, uninterrupted):
    out = tmp_path / "run"
    assert _train(out, kill_at="start@1").returncode == -9  # evaluated at step 60, killed before checkpointing it
    assert (out / "evaluations.jsonl").is_file() and not (out / ckpt.CURRENT).exists()
    before = _snapshot(out)
    refused = _train(out, "--resume")
    assert refused.returncode == 2 and "no checkpoint yet" in refused.stderr and "--restart" in refused.stderr
    assert _snapshot(out) == before
    both = _train(out, "--resume", "--restart")
    assert both.returncode == 2 and "pass one" in both.stderr
    restarted = _train(out, "--restart")
    assert restarted.returncode == 0, restarted.stderr
    assert _outcome(out)[0] == uninterrupted[0]  # the same run as one never killed
    again = _train(out, "--restart")  # now it has a checkpoint: refused, nothing lost
    assert again.returncode == 2 and "holds a checkpoint; --resume continues it" in again.stderr
