"""Two sweep drivers on one folder, and Ray shut down on every way out (issue 17, item 6).

Real parts only: ``prodvi sweep`` subprocesses, each with its own local Ray, tiny Pendulum runs;
the "other driver" of the deterministic test is a real process holding a run the way a sweep
worker does (its lock beside the run folder and a live heartbeat).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sb3_prodvi.experiments.sweep.driver import plan, run_sweep
from sb3_prodvi.experiments.sweep.errors import SweepRunsFailed

ray = pytest.importorskip("ray")

TINY = ["--steps", "200", "--learning-starts", "50", "--hidden-dim", "16", "--eval-freq", "100", "--eval-episodes", "1"]
SWEEP = ["--tasks", "Pendulum-v1", "--variants", "backbone", "--seeds", "1,2", *TINY, "--allow-mixed-revisions"]
ENV = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1", "RAY_ADDRESS": ""}

# the other driver's worker: lock the run as runlock.run_lock does, beat as runlock.heartbeat does, wait
HOLDER = """
import fcntl, json, os, socket, sys, threading, time
run = sys.argv[1]
fd = os.open(run + ".lock", os.O_RDWR | os.O_CREAT, 0o644)
fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
done = threading.Event()
def beat():
    while True:
        with open(run + ".running.tmp", "w") as f:
            json.dump({"host": socket.gethostname(), "pid": os.getpid(), "time": time.time()}, f)
        os.replace(run + ".running.tmp", run + ".running")
        if done.wait(5.0):
            return
beat_thread = threading.Thread(target=beat, daemon=True)
beat_thread.start()
deadline = time.time() + 30
while not os.path.exists(run + ".running") and beat_thread.is_alive() and time.time() < deadline:
    time.sleep(0.01)
if not os.path.exists(run + ".running"):
    sys.exit("the heartbeat was never written")
print("holding", flush=True)
try:
    sys.stdin.read()  # until the test closes stdin
finally:
    done.set()
    beat_thread.join()
    os.unlink(run + ".running")
"""


def _release(holder: subprocess.Popen) -> None:
    """Close the holder's stdin (it lets go of the run), killed if it has not exited within a minute."""
    holder.stdin.close()
    try:
        holder.wait(timeout=60)
    except subprocess.TimeoutExpired:
        holder.kill()
        holder.wait()
        raise


def sweep(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sb3_prodvi.cli", "sweep", "--out", str(out), *SWEEP, *extra],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=900,
    )


def test_a_run_held_by_another_driver_is_running_not_a_failure(tmp_path):
    out = tmp_path / "sweep"
    held = out / "runs" / "prodvi_td3" / "Pendulum-v1" / "backbone" / "seed1"
    held.parent.mkdir(parents=True)
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(held)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "holding"
        first = sweep(out)
        assert first.returncode == 0, first.stderr[-3000:]
        assert "1 done, 1 running, 0 partial (to resume), 0 left of 2 runs" in first.stdout
        assert "being trained by another driver" in first.stdout
        assert not held.exists()  # left to its holder: not started, not emptied
        assert json.loads((held.with_name("seed2") / "result.json").read_text())["steps"] == 200
    finally:
        _release(holder)
    second = sweep(out)  # the holder is gone (its lock with it): the run is this driver's now
    assert second.returncode == 0, second.stderr[-3000:]
    assert "2 done, 0 running, 0 partial (to resume), 0 left of 2 runs" in second.stdout


def test_two_drivers_on_one_folder_both_succeed_and_train_each_run_once(tmp_path):
    out = tmp_path / "sweep"
    drivers = [
        subprocess.Popen(
            [sys.executable, "-m", "sb3_prodvi.cli", "sweep", "--out", str(out), *SWEEP],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        for _ in range(2)
    ]
    results = [d.communicate(timeout=900) for d in drivers]
    for driver, (_stdout, stderr) in zip(drivers, results, strict=True):
        assert driver.returncode == 0, stderr[-3000:]
    status = subprocess.run(
        [sys.executable, "-m", "sb3_prodvi.cli", "sweep", "--out", str(out), "--status"],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=300,
    )
    assert "2 done, 0 running, 0 partial (to resume), 0 left of 2 runs" in status.stdout, status.stderr[-2000:]
    for seed in (1, 2):
        run = out / "runs" / "prodvi_td3" / "Pendulum-v1" / "backbone" / f"seed{seed}"
        assert "resumes" not in json.loads((run / "run.json").read_text())  # trained once, start to end
        assert [json.loads(line)["step"] for line in (run / "evaluations.jsonl").read_text().splitlines()] == [100, 200]
        assert not run.with_name(f"seed{seed}.running").exists()


def _failing_specs(tmp_path: Path) -> list:
    """One run whose worker raises: finished at fewer steps than planned, with no checkpoint to extend."""
    specs = plan(
        tmp_path,
        tasks="Pendulum-v1",
        algo="td3",
        variants="backbone",
        seeds="1",
        steps=200,
        learning_starts=50,
        hidden_dim=16,
        eval_freq=100,
        eval_episodes=1,
    )
    specs[0].out.mkdir(parents=True)
    (specs[0].out / "result.json").write_text(json.dumps({"steps": 100}))
    return specs


def test_ray_is_shut_down_on_every_way_out(tmp_path):
    assert not ray.is_initialized()
    with pytest.raises(SweepRunsFailed, match="finished at fewer steps"):
        run_sweep(_failing_specs(tmp_path / "a"), progress=False, cpus_per_trial=1)
    assert not ray.is_initialized()  # the failure path
    specs = plan(
        tmp_path / "b",
        tasks="Pendulum-v1",
        algo="td3",
        variants="backbone",
        seeds="1",
        steps=200,
        learning_starts=50,
        hidden_dim=16,
        eval_freq=100,
        eval_episodes=1,
    )
    assert run_sweep(specs, progress=False)["done"] == 1
    assert not ray.is_initialized()  # the success path
    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:  # a Ray the caller started is the caller's: left running
        with pytest.raises(SweepRunsFailed):
            run_sweep(_failing_specs(tmp_path / "c"), progress=False)
        assert ray.is_initialized()
    finally:
        ray.shutdown()


def test_the_cli_flag_restart_unextendable_reaches_the_ray_worker(tmp_path, capsys):
    from sb3_prodvi.cli import main

    (spec,) = _failing_specs(tmp_path)  # finished at 100 of 200, no checkpoint
    argv = [
        "sweep",
        "--out",
        str(tmp_path),
        "--tasks",
        "Pendulum-v1",
        "--variants",
        "backbone",
        "--seeds",
        "1",
        *TINY,
        "--allow-mixed-revisions",
    ]
    assert main(argv) == 2  # refused before Ray starts, the run named with the way out
    err = capsys.readouterr().err
    assert f"{spec.out} (finished at 100 of 200)" in err and "Pass --restart-unextendable" in err
    assert not ray.is_initialized()
    assert main([*argv, "--restart-unextendable"]) == 0
    assert json.loads((spec.out.with_name("seed1.finished-100") / "result.json").read_text()) == {"steps": 100}
    assert json.loads((spec.out / "result.json").read_text())["steps"] == 200
    assert "1 done, 0 running, 0 partial (to resume), 0 left of 1 runs" in capsys.readouterr().out


def test_the_lock_turns_a_second_worker_away_until_the_first_is_done(tmp_path):
    from sb3_prodvi.experiments.run.lock import lock_file, run_lock

    run = tmp_path / "seed1"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(run)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "holding"
        with run_lock(run) as held:
            assert held is False
    finally:
        _release(holder)
    with run_lock(run) as held:  # the holder's exit dropped its lock
        assert held is True
    assert lock_file(run).is_file()  # stays: removing it would let two processes lock different files


def _broken_prior_root(tmp_path: Path) -> Path:
    """A priors root whose Hopper-v5 #1 is sealed (its hash matches) but raises on every input."""
    import shutil

    from sb3_prodvi.prior.store import content_hash, shipped_root

    folder = tmp_path / "priors" / "Hopper-v5" / "1"
    shutil.copytree(shipped_root() / "Hopper-v5" / "1", folder)
    source = "def do_simulation(observation, action):\n    raise ValueError('this prior always fails')\n"
    (folder / "prior.py").write_text(source)
    meta = json.loads((folder / "meta.json").read_text())
    meta["content_hash"] = content_hash((folder / "description.py").read_text(), (folder / "analysis.md").read_text(), source)
    (folder / "meta.json").write_text(json.dumps(meta))
    return folder.parent.parent


def test_a_failed_distillation_fails_each_run_that_needs_it_by_name(tmp_path):
    """Both prior runs of the seed wait for its one distillation; it fails in the sandbox, so each is
    named with the sandbox's reason, and the sweep ends there (no run was left to wait for)."""
    specs = plan(
        tmp_path / "sweep",
        tasks="Hopper-v5",
        algo="td3",
        variants="noaux+prodvi,backbone+prodvi",
        seeds="1",
        steps=150,
        learning_starts=100,
        hidden_dim=16,
        eval_freq=150,
        eval_episodes=1,
        n_synthetic=2000,
        prior_path=str(_broken_prior_root(tmp_path)),
    )
    with pytest.raises(SweepRunsFailed) as failure:
        run_sweep(specs, progress=False, cpus_per_trial=1)
    lines = str(failure.value).splitlines()
    assert lines[0].startswith("2 of 2 runs failed")
    assert [line.split(": ")[0] for line in lines[1:]] == [str(s.out) for s in specs]
    for line in lines[1:]:  # the sandbox's reason: the prior's own error and the inputs it failed on
        assert re.search(r": RayTaskError\(PriorRejected\): .*ValueError: this prior always fails \(samples 0, 1,", line), line
    assert not ray.is_initialized() and not any(s.out.exists() for s in specs)
