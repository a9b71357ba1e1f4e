"""prodvi sweep: variants, the plan, the saved settings of a sweep folder and the progress view (no Ray)."""

from __future__ import annotations

import json
import os

import pytest
from _sweep_utils import TINY

from sb3_prodvi.experiments.sweep.driver import PRESETS, parse_variant, plan, status_table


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
