"""prodvi sweep over finished runs: a larger ``--steps`` extends them, ``--restart-unextendable`` reruns
those with no checkpoint from zero (keeping the finished folder beside), and a run of an older
revision resumes and reads as before."""

from __future__ import annotations

import json

import pytest
from _sweep_utils import TINY

from sb3_prodvi.experiments.run.train import run_training
from sb3_prodvi.experiments.sweep.driver import plan, run_status, status_table


def test_a_larger_steps_extends_finished_runs_instead_of_skipping_them(tmp_path):
    from dataclasses import replace

    from sb3_prodvi.experiments.sweep.driver import run_one

    (spec,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    run_training(spec.config, progress_bar=False)
    assert run_status(spec.out, 150) == "done"
    assert run_status(spec.out, 300) == "partial"  # finished at 150 with a checkpoint: resumable to 300
    result = run_one({**spec.config.__dict__, "steps": 300}, threads=1)
    assert result["steps"] == 300 and run_status(spec.out, 300) == "done"
    assert [json.loads(x)["step"] for x in (spec.out / "evaluations.jsonl").read_text().splitlines()] == [150, 300]
    _lose_checkpoints(spec.out)
    assert run_status(spec.out, 600) == "pending"
    with pytest.raises(
        RuntimeError, match="finished at fewer steps than 600 and has no checkpoint to extend; pass --restart-unextendable"
    ):
        run_one(replace(spec.config, steps=600).__dict__, threads=1)
    assert (spec.out / "evaluations.jsonl").is_file()  # its logs are kept


def _lose_checkpoints(run_dir):
    """Leave the logs only, as a run committed elsewhere or carried from a lost machine."""
    import shutil

    for name in ("model.zip", "replay_buffer.pkl", "checkpoint", "checkpoints"):
        path = run_dir / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)


def test_restart_unextendable_keeps_the_finished_run_beside_and_reruns_it_from_zero(tmp_path, capsys):
    from sb3_prodvi.cli import main
    from sb3_prodvi.experiments.report.runs import load_runs
    from sb3_prodvi.experiments.run.lock import run_lock
    from sb3_prodvi.experiments.sweep.driver import HELD_ELSEWHERE, run_one

    (spec,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    run_training(spec.config, progress_bar=False)
    _lose_checkpoints(spec.out)
    first = (spec.out / "evaluations.jsonl").read_text()
    spec.out.with_name("seed1.log").write_text("the first run's log\n")  # as a sweep worker writes it
    longer = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    with run_lock(spec.out):  # another driver's worker holds it: left to it, untouched
        assert run_one({**spec.config.__dict__, "steps": 300}, threads=1, restart_unextendable=True)[HELD_ELSEWHERE]
    assert (spec.out / "evaluations.jsonl").read_text() == first
    assert (
        "step 150 of 300, finished at 150 with no checkpoint to extend: --restart-unextendable reruns it "
        "from zero (its folder is kept as seed1.finished-150)"
    ) in status_table(longer)
    # --status with the flag previews it: nothing moves
    assert (
        main(
            [
                "sweep",
                "--out",
                str(tmp_path),
                "--tasks",
                "Hopper-v5",
                "--algo",
                "td3",
                "--variants",
                "backbone",
                "--seeds",
                "1",
                "--steps",
                "300",
                "--learning-starts",
                "100",
                "--hidden-dim",
                "16",
                "--eval-freq",
                "150",
                "--eval-episodes",
                "1",
                "--synthetic",
                "2000",
                "--status",
                "--restart-unextendable",
            ]
        )
        == 0
    )
    assert (
        "finished at 150 with no checkpoint to extend: this command without --status reruns it from zero (its "
        "folder is kept as seed1.finished-150)"
    ) in capsys.readouterr().out
    assert (spec.out / "evaluations.jsonl").read_text() == first and not spec.out.with_name("seed1.finished-150").exists()
    result = run_one({**spec.config.__dict__, "steps": 300}, threads=1, restart_unextendable=True)
    kept = spec.out.with_name("seed1.finished-150")
    assert (kept / "evaluations.jsonl").read_text() == first  # moved whole, not rewritten
    assert kept.with_name("seed1.finished-150.log").read_text() == "the first run's log\n"  # and its log
    assert "the first run's log" not in spec.out.with_name("seed1.log").read_text()  # the rerun's own
    assert json.loads((kept / "result.json").read_text())["steps"] == 150
    assert result["steps"] == 300 and run_status(spec.out, 300) == "done"
    evals = [json.loads(x) for x in (spec.out / "evaluations.jsonl").read_text().splitlines()]
    assert [e["step"] for e in evals] == [150, 300]
    assert evals[0]["returns"] == json.loads(first.splitlines()[0])["returns"]  # the same seed, from zero
    runs, notes = load_runs(tmp_path)  # the report keeps the longer run and names the kept one
    assert [r.steps for r in runs] == [300]
    assert any("seed1.finished-150" in n and "left out" in n for n in notes)
    _lose_checkpoints(spec.out)
    (spec.out.with_name("seed1.finished-300") / "mine").mkdir(parents=True)  # taken names: the next free one
    spec.out.with_name("seed1.finished-300-2").symlink_to(tmp_path / "gone")  # a dangling link is taken too
    even = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=450, **TINY)
    assert "its folder is kept as seed1.finished-300-3)" in status_table(even)
    run_one({**spec.config.__dict__, "steps": 450}, threads=1, restart_unextendable=True)
    assert json.loads((spec.out.with_name("seed1.finished-300-3") / "result.json").read_text())["steps"] == 300
    assert run_status(spec.out, 450) == "done" and kept.is_dir()
    assert (spec.out.with_name("seed1.finished-300") / "mine").is_dir()


def test_restart_unextendable_refuses_a_symlinked_run_folder_and_moves_nothing(tmp_path):
    from sb3_prodvi.experiments.sweep.driver import run_one

    (spec,) = plan(tmp_path / "sweep", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=200, **TINY)
    (tmp_path / "scratch").mkdir()
    (tmp_path / "scratch" / "result.json").write_text(json.dumps({"steps": 100}))
    spec.out.parent.mkdir(parents=True)
    spec.out.symlink_to(tmp_path / "scratch")
    with pytest.raises(RuntimeError, match="is a symlink; --restart-unextendable moves run folders, not links"):
        run_one(spec.config.__dict__, threads=1, restart_unextendable=True)
    assert spec.out.is_symlink() and sorted(p.name for p in spec.out.parent.iterdir()) == ["seed1", "seed1.lock"]


def test_a_worker_side_refusal_tells_the_sweep_to_rerun_with_the_flag(tmp_path):
    """A run that became unextendable after the CLI looked (or run_sweep called from Python): the
    worker refuses it, and the sweep's error says what a rerun of it needs, not only "rerun"."""
    from sb3_prodvi.experiments.sweep.driver import failed_message, run_one
    from sb3_prodvi.experiments.sweep.grid import unextendable_steps
    from sb3_prodvi.experiments.sweep.schedule import failure_line as _failure

    (spec,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=200, **TINY)
    spec.out.mkdir(parents=True)
    (spec.out / "result.json").write_text(json.dumps({"steps": 100}))  # finished at 100, no checkpoint
    assert (unextendable_steps(spec.out, 200), unextendable_steps(spec.out, 100)) == (100, None)  # None: done
    with pytest.raises(RuntimeError) as refused:
        run_one(spec.config.__dict__, threads=1)
    assert sorted(p.name for p in spec.out.iterdir()) == ["result.json"]  # nothing moved or removed
    lines = [_failure(spec.out, refused.value), f"{tmp_path}/other: ValueError: boom"]
    message = failed_message(lines, 3)
    assert message.startswith(
        "2 of 3 runs failed (rerun the same command to resume; a run that names --restart-unextendable needs that flag):\n"
    )
    assert message.splitlines()[1:] == lines and "pass --restart-unextendable" in lines[0]
    assert failed_message(lines[1:], 3) == f"1 of 3 runs failed (rerun the same command to resume):\n{lines[1]}"


def test_a_run_of_an_older_revision_resumes_and_reads_as_before(tmp_path):
    """Its config.json says alpha (now shrink_alpha) and has no sandbox_timeout_s: resume, the
    sweep's worker and the report read it as the same settings."""
    from dataclasses import replace

    from sb3_prodvi.experiments.report.runs import load_run
    from sb3_prodvi.experiments.sweep.driver import run_one

    (spec,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    run_training(spec.config, progress_bar=False)
    config = json.loads((spec.out / "config.json").read_text())
    config["alpha"] = config.pop("shrink_alpha")
    del config["sandbox_timeout_s"]
    (spec.out / "config.json").write_text(json.dumps(config))
    assert load_run(spec.out).variant == "backbone"
    result = run_one({**config, "steps": 300}, threads=1)  # the worker upgrades the old names too
    assert result["steps"] == 300 and result["resumed_from"] == 150
    assert "alpha" not in json.loads((spec.out / "config.json").read_text())  # rewritten in today's names
    with pytest.raises(ValueError, match=r"shrink_alpha: saved None, given 0\.5"):
        run_training(replace(spec.config, steps=450, shrink_alpha=0.5), progress_bar=False, resume=True)
    # the sandbox's clock changes no weights: a resumed run may change it
    result = run_training(replace(spec.config, steps=450, sandbox_timeout_s=5.0), progress_bar=False, resume=True)
    assert result["steps"] == 450
