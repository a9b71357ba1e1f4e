"""prodvi sweep: variants, the plan, Ray local with tiny runs, resuming a sweep."""

from __future__ import annotations

import json
import os

import pytest

from sb3_prodvi.experiments.run.train import run_training
from sb3_prodvi.experiments.sweep.driver import PRESETS, parse_variant, plan, run_status, run_sweep, status_table

TINY = dict(learning_starts=100, hidden_dim=16, eval_freq=150, eval_episodes=1, n_synthetic=2000)


def test_variants_map_to_run_settings():
    assert parse_variant("noaux", "td3") == {"algo": "prodvi_td3", "aux": False, "prior_k": None}
    assert parse_variant("backbone+prodvi", "sac") == {"algo": "prodvi_sac", "aux": True, "prior_k": 1}
    assert parse_variant("noaux+prodvi#3", "td3")["prior_k"] == 3
    assert parse_variant("backbone+prodvi[n=3000000,shrink_alpha=0.8]", "td3") == {
        "algo": "prodvi_td3",
        "aux": True,
        "prior_k": 1,
        "n_synthetic": 3_000_000,
        "shrink_alpha": 0.8,
    }
    # older revisions' spelling (in their sweep.json): the same setting, so the same runs
    assert parse_variant("backbone+prodvi[n=3000000,alpha=0.8]", "td3") == parse_variant(
        "backbone+prodvi[n=3000000,shrink_alpha=0.8]", "td3"
    )
    assert parse_variant("deep", "sac")["algo"] == "deep_sac"
    for bad in ("backbone+prior", "deep+prodvi", "backbone+prodvi[beta=1]"):
        with pytest.raises(ValueError):
            parse_variant(bad, "td3")


def test_the_main_preset_is_the_papers_grid(tmp_path):
    specs = plan(tmp_path, **PRESETS["main"], seeds="42,99,123,520,668")
    assert len(specs) == 12 * 4 * 5
    steps = {s.config.env_id: s.config.steps for s in specs}
    assert steps["Hopper-v5"] == 1_000_000 and steps["dm_control/dog-run-v0"] == 500_000
    outs = {s.out for s in specs}
    assert len(outs) == len(specs)  # one folder per run
    sens = plan(tmp_path, **PRESETS["sensitivity"], seeds="42")
    assert {(s.config.n_synthetic, s.config.shrink_alpha) for s in sens} >= {(1_000_000, 1.0), (7_000_000, 0.2)}


def test_without_a_prior_distillation_settings_are_dropped(tmp_path):
    (spec,) = plan(
        tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=10, n_synthetic=5, shrink_alpha=0.2
    )
    assert spec.config.prior_k is None and spec.config.n_synthetic is None and spec.config.shrink_alpha is None


def test_ray_sweep_runs_skips_done_and_resumes_partial(tmp_path):
    ray = pytest.importorskip("ray")
    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone,backbone+prodvi", seeds="1,2", steps=300, **TINY)
    done, partial = specs[0], specs[1]
    run_training(done.config, progress_bar=False)  # finished before the sweep
    done_mtime = os.path.getmtime(done.out / "result.json")
    from dataclasses import replace

    run_training(replace(partial.config, steps=150), progress_bar=False)
    (partial.out / "result.json").unlink()  # as if killed after its checkpoint at step 150
    assert [run_status(s.out) for s in specs] == ["done", "partial", "pending", "pending"]
    assert "1 done, 0 running, 1 partial (to resume), 2 left of 4 runs" in status_table(specs)
    from sb3_prodvi.experiments.run.log import NUMERIC_PACKAGES, installed_versions, source_revision

    here = {"revision": source_revision(), "versions": installed_versions(NUMERIC_PACKAGES)}  # each worker checks
    try:
        counts = run_sweep(specs, progress=False, expect=here)
    finally:
        ray.shutdown()
    assert counts == {"done": 4, "running": 0, "partial": 0, "pending": 0}
    assert os.path.getmtime(done.out / "result.json") == done_mtime  # skipped
    assert "resuming the run" in partial.out.with_name(partial.out.name + ".log").read_text()
    for s in specs:
        result = json.loads((s.out / "result.json").read_text())
        assert result["steps"] == 300
        lines = (s.out / "evaluations.jsonl").read_text().splitlines()
        assert [json.loads(x)["step"] for x in lines] == [150, 300]
    prodvi_result = json.loads((specs[2].out / "result.json").read_text())
    assert prodvi_result["prior"]["k"] == 1


def test_out_alone_reuses_the_saved_settings_and_the_command_line_wins(tmp_path, capsys):
    from sb3_prodvi.cli import main

    saved = {
        "tasks": "Hopper-v5,Walker2d-v5",
        "algo": "td3",
        "variants": "backbone",
        "seeds": "7",
        "steps": 20000,
        "learning_starts": 5000,
        "hidden_dim": None,
        "eval_freq": 5000,
        "eval_episodes": 10,
        "n_synthetic": None,
        "alpha": None,
        "device": "auto",
        "preset": None,
    }
    (tmp_path / "sweep.json").write_text(json.dumps(saved))
    assert main(["sweep", "--out", str(tmp_path), "--status"]) == 0
    out = capsys.readouterr().out
    assert "0 done, 0 running, 0 partial (to resume), 2 left of 2 runs" in out
    assert "Walker2d-v5 backbone seed 7: step 0 of 20000" in out
    assert main(["sweep", "--out", str(tmp_path), "--status", "--seeds", "7,8", "--steps", "300"]) == 0
    out = capsys.readouterr().out
    assert "0 done, 0 running, 0 partial (to resume), 4 left of 4 runs" in out and "seed 8: step 0 of 300" in out
    (tmp_path / "sweep.json").write_text("{not json")
    assert main(["sweep", "--out", str(tmp_path), "--status"]) == 2
    assert "is not a sweep settings file" in capsys.readouterr().err


def test_the_progress_view_shows_running_runs_by_their_heartbeat(tmp_path):
    import time

    from sb3_prodvi.experiments.run.lock import heartbeat, is_running

    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2", steps=300, **TINY)
    beat = specs[0].out.with_name("seed1.running")
    specs[0].out.parent.mkdir(parents=True)
    with heartbeat(beat, every=0.05):
        first = beat.stat().st_mtime
        time.sleep(0.3)
        assert beat.stat().st_mtime > first  # touched again while the body runs
        assert is_running(specs[0].out) and not is_running(specs[1].out)
        assert "0 done, 1 running, 0 partial (to resume), 1 left of 2 runs" in status_table(specs)
        assert "running  Hopper-v5 backbone seed 1" in status_table(specs)
    assert not beat.exists() and not is_running(specs[0].out)
    beat.write_text("{}")  # left behind by a killed worker: stale after a few missed beats
    os.utime(beat, (time.time() - 600, time.time() - 600))
    assert not is_running(specs[0].out)


def test_a_heartbeat_of_a_dead_process_on_this_host_is_not_running(tmp_path):
    import socket
    import subprocess
    import sys

    from sb3_prodvi.experiments.sweep.driver import is_running

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    run_dir = tmp_path / "seed1"
    beat = tmp_path / "seed1.running"
    beat.write_text(json.dumps({"host": socket.gethostname(), "pid": int(dead.stdout), "time": 0}))
    assert not is_running(run_dir)  # fresh file, but its worker is gone: a restarted sweep may resume it
    beat.write_text(json.dumps({"host": socket.gethostname(), "pid": os.getpid(), "time": 0}))
    assert is_running(run_dir)
    beat.write_text(json.dumps({"host": "another-node-of-the-cluster", "pid": 1, "time": 0}))
    assert is_running(run_dir)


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


def test_a_different_preset_on_a_saved_sweep_is_refused(tmp_path, capsys):
    from sb3_prodvi.cli import main

    assert main(["sweep", "--out", str(tmp_path), "--preset", "main", "--status"]) == 0
    (tmp_path / "sweep.json").write_text(json.dumps({"preset": "main", **PRESETS["main"], "seeds": "42"}))
    capsys.readouterr()
    assert main(["sweep", "--out", str(tmp_path), "--preset", "sac", "--status"]) == 2
    assert "holds preset 'main'; --preset sac needs another --out" in capsys.readouterr().err
    assert main(["sweep", "--out", str(tmp_path), "--status"]) == 0  # the saved preset, its grid
    assert "Hopper-v5 noaux seed 42" in capsys.readouterr().out


def test_failed_sweep_runs_exit_1_with_each_named(tmp_path, capsys, monkeypatch):
    from sb3_prodvi.cli import main
    from sb3_prodvi.experiments.sweep import driver as sweep
    from sb3_prodvi.experiments.sweep.errors import SweepRunsFailed

    def failing(*_args, **_kwargs):
        raise SweepRunsFailed("1 of 2 runs failed (rerun the same command to resume):\nruns/x: ValueError: boom")

    monkeypatch.setattr(sweep, "run_sweep", failing)
    assert (
        main(
            [
                "sweep",
                "--out",
                str(tmp_path),
                "--tasks",
                "Hopper-v5",
                "--seeds",
                "1",
                "--steps",
                "10",
                "--allow-mixed-revisions",
            ]
        )
        == 1
    )  # whatever state this checkout is in
    assert "runs/x: ValueError: boom" in capsys.readouterr().err


def test_source_revision_of_a_real_checkout(tmp_path):
    import subprocess

    from sb3_prodvi.experiments.run.log import source_revision

    def git(*args):
        return subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True, text=True).stdout

    git("init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    git("add", "a.py")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    head = git("rev-parse", "HEAD").strip()
    assert source_revision(tmp_path) == head
    (tmp_path / "new_untracked.txt").write_text("logs")  # untracked files (run logs) do not make it dirty
    assert source_revision(tmp_path) == head
    (tmp_path / "a.py").write_text("x = 2\n")
    assert source_revision(tmp_path) == head + "+dirty"


def test_a_sweep_runs_from_one_committed_revision(tmp_path):
    from sb3_prodvi.experiments.run.log import RUN_INFO
    from sb3_prodvi.experiments.sweep.driver import check_revision, read_sweep_file, write_sweep_file

    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    with pytest.raises(ValueError, match=r"uncommitted changes .*--allow-mixed-revisions"):
        check_revision(specs, {}, current="abc+dirty")
    assert check_revision(specs, {}, allow_mixed=True, current="abc+dirty") == "abc+dirty"
    assert check_revision(specs, {}, current="abc") == "abc"
    write_sweep_file(tmp_path, {"tasks": "Hopper-v5"}, "abc")
    saved = read_sweep_file(tmp_path)
    assert saved["revision"] == "abc" and saved["revisions"] == ["abc"]
    with pytest.raises(ValueError, match=r"started at revision abc, this source is def: .*git worktree add DIR abc"):
        check_revision(specs, saved, current="def")
    write_sweep_file(tmp_path, {"tasks": "Hopper-v5"}, check_revision(specs, saved, allow_mixed=True, current="def"))
    saved = read_sweep_file(tmp_path)
    assert saved["revision"] == "abc" and saved["revisions"] == ["abc", "def"]  # the first stays, both listed

    # a partial run that ran under another revision is refused even where sweep.json says nothing
    run_training(specs[0].config, progress_bar=False)
    info = json.loads((specs[0].out / RUN_INFO).read_text())
    info["git_revision"] = "old"
    (specs[0].out / RUN_INFO).write_text(json.dumps(info))
    longer = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    assert longer[0].status() == "partial"
    with pytest.raises(ValueError, match="ran under revision old, this source is abc"):
        check_revision(longer, {}, current="abc")


def test_the_report_lists_revisions_and_flags_a_mixed_sweep(tmp_path):
    from sb3_prodvi.experiments.report.build import write_report
    from sb3_prodvi.experiments.run.log import RUN_INFO

    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2", steps=150, **TINY)
    for spec, rev in zip(specs, ("aaa", "bbb"), strict=True):
        run_training(spec.config, progress_bar=False)
        info = json.loads((spec.out / RUN_INFO).read_text())
        (spec.out / RUN_INFO).write_text(json.dumps({**info, "git_revision": "aaa", "resumes": [{"git_revision": rev}]}))
    md = write_report(tmp_path, plots=False, reps=50).read_text()
    assert "**Mixed revisions**" in md and "| `aaa` | 2 |" in md and "| `bbb` | 1 |" in md
    info = json.loads((specs[1].out / RUN_INFO).read_text())
    (specs[1].out / RUN_INFO).write_text(json.dumps({**info, "resumes": [{"git_revision": "aaa"}]}))
    md = write_report(tmp_path, plots=False, reps=50).read_text()
    assert "All runs ran under one committed code revision." in md and "| `aaa` | 2 |" in md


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


@pytest.mark.timeout(1200)  # eight Ray tasks one after another: under a loaded machine, more than the default 600 s
def test_runs_start_seed_by_seed_with_their_variants_together(tmp_path):
    """One slot (each run reserves every CPU): the runs start in the sweep's order, seed 1's two
    variants, then seed 2's; given to Ray all at once, the prior runs waited behind every backbone
    run. noaux+prodvi and backbone+prodvi of a seed share one distillation (cache hits after it)."""
    ray = pytest.importorskip("ray")
    specs = plan(
        tmp_path,
        tasks="Hopper-v5",
        algo="td3",
        variants="backbone,noaux+prodvi,backbone+prodvi",
        seeds="2,1",
        steps=150,
        **TINY,
    )
    try:
        counts = run_sweep(specs, progress=False, cpus_per_trial=os.cpu_count())
    finally:
        ray.shutdown()
    assert counts["done"] == 6

    def first_eval(s):
        return json.loads((s.out / "evaluations.jsonl").read_text().splitlines()[0])["wall_time"]

    order = [(s.config.seed, s.variant) for s in sorted(specs, key=first_eval)]
    assert order == [
        (1, "backbone"),
        (1, "noaux+prodvi"),
        (1, "backbone+prodvi"),
        (2, "backbone"),
        (2, "noaux+prodvi"),
        (2, "backbone+prodvi"),
    ]
    for seed in (1, 2):
        hits = [
            json.loads((s.out / "result.json").read_text())["prior"]["cache_hit"]
            for s in specs
            if s.config.seed == seed and s.config.prior_k is not None
        ]
        assert hits == [True, True]  # both runs found the one distillation the sweep made for the seed


class _CountingRay:
    """Real Ray, seen from the driver: records how many tasks are in flight at each wait, and can
    grow the cluster's CPUs by ``joins`` after the first count (as when nodes join) and report a
    first wait that times out (as a cluster's 60 s wait with nothing finished)."""

    def __init__(self, ray, joins: float = 0.0):
        self._ray, self._joins, self.in_flight, self.timeouts, self.counts = ray, joins, [], [], 0

    def __getattr__(self, name):
        return getattr(self._ray, name)

    def cluster_resources(self):
        self.counts += 1
        resources = dict(self._ray.cluster_resources())
        resources["CPU"] = resources.get("CPU", 0) + (self._joins if self.counts > 1 else 0)
        return resources

    def wait(self, refs, num_returns=1, timeout=None):
        self.in_flight.append(len(refs))
        self.timeouts.append(timeout)
        if len(self.timeouts) == 1 and timeout is not None:
            return [], list(refs)  # nothing finished within the timeout
        return self._ray.wait(refs, num_returns=num_returns, timeout=timeout)


@pytest.mark.timeout(1200)  # five Ray tasks one after another: under a loaded machine, near the default 600 s
def test_on_a_cluster_one_task_more_than_the_slots_waits_and_joined_nodes_are_used(tmp_path, monkeypatch):
    """``lookahead`` 1 (``--address``): Ray's queue holds one task more than the slots, so that an
    autoscaler sees the demand; a wait that times out counts the slots again, and more CPUs add a
    slot. Locally (``lookahead`` 0) only a free slot gets a task."""
    ray = pytest.importorskip("ray")
    from sb3_prodvi.experiments.sweep.driver import _run_on_ray

    specs = plan(tmp_path / "local", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2", steps=150, **TINY)
    cluster = plan(tmp_path / "cluster", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2,3", steps=150, **TINY)
    monkeypatch.setenv("RAY_memory_monitor_refresh_ms", "0")  # its kills are the machine's load, not the sweep's
    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)  # Ray's CPUs: logical
    try:
        local = _CountingRay(ray)
        assert _run_on_ray(local, specs, len(specs), 1.0, 0.0, progress=False) == ([], set())
        grown = _CountingRay(ray, joins=1.0)  # one slot, then a node joins: two
        assert _run_on_ray(grown, cluster, len(cluster), 1.0, 0.0, progress=False, lookahead=1) == ([], set())
    finally:
        ray.shutdown()
    assert max(local.in_flight) == 1 and set(local.timeouts) == {None}
    assert grown.timeouts[0] == 60.0 and grown.in_flight[:2] == [2, 3]  # 1 slot + 1; counted again: 2 slots + 1
    assert all(run_status(s.out) == "done" for s in specs + cluster)
