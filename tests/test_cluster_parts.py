"""The parts of a sweep on a cluster that need no cluster (tests/test_cluster.py starts one).

A run on a node with a local ``--out`` (:func:`sb3_prodvi.experiments.sweep.shipped.run_shipped`, the function
a node's task runs) with real tiny training runs on this machine's disk; the revision of a tree without git;
a heartbeat written on another host; the cluster tests' skip where ``unshare`` is refused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import pytest

from sb3_prodvi.experiments.run.checkpoint import has_checkpoint
from sb3_prodvi.experiments.sweep import shipped
from sb3_prodvi.experiments.sweep.driver import HELD_ELSEWHERE, plan, run_one

TINY = dict(learning_starts=100, hidden_dim=16, eval_freq=100, eval_episodes=1)


def test_a_node_that_does_not_see_out_sends_the_logs_back_and_keeps_no_checkpoint(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_SCRATCH", str(tmp_path / "scratch"))
    (spec,) = plan(tmp_path / "sweep", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    unseen = (str(tmp_path / "sweep" / ".node-check-elsewhere"), "x")  # the driver's token, not on this 'node'
    answer = shipped.run_shipped(run_one, HELD_ELSEWHERE, unseen, asdict(spec.config), 1)
    assert {"seed1/result.json", "seed1/evaluations.jsonl", "seed1/run.json", "seed1/config.json"} <= set(answer["files"])
    assert answer["result"]["final_return"] is not None
    assert not spec.out.exists()  # the node wrote nothing where it thought the driver's folder was
    scratch = shipped._scratch(str(spec.out))
    assert (scratch / "result.json").is_file()
    assert not (scratch / "checkpoints").exists() and not os.path.lexists(scratch / "checkpoint")  # freed
    assert not os.path.lexists(scratch / "replay_buffer.pkl")
    # Ray retries a task whose answer never reached the driver: the run is done on the node, its logs come again
    again = shipped.run_shipped(run_one, HELD_ELSEWHERE, unseen, asdict(spec.config), 1)
    assert again["files"] == answer["files"] and again["result"] == answer["result"]


def test_a_node_that_sees_out_trains_there_and_sends_nothing_back(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_SCRATCH", str(tmp_path / "scratch"))
    (spec,) = plan(tmp_path / "sweep", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="2", steps=300, **TINY)
    with shipped.node_check_file(tmp_path / "sweep") as check:
        answer = shipped.run_shipped(run_one, HELD_ELSEWHERE, check, asdict(spec.config), 1)
        assert os.path.isfile(check[0])
    assert not os.path.exists(check[0])  # the token lives as long as the sweep
    assert answer["files"] == {}
    assert (spec.out / "result.json").is_file() and has_checkpoint(spec.out)  # its checkpoint stays, extendable
    assert not (tmp_path / "scratch").exists()


def test_a_sweep_started_from_a_tree_without_git_says_how_to_resume_it():
    """A wheel's revision is a hash of its files: the refusal names no worktree that cannot bring it back."""
    from sb3_prodvi.experiments.sweep.record import check_revision

    with pytest.raises(ValueError, match=r"started at revision sha256:aa, .*install the sweep's files again") as err:
        check_revision([], {"revision": "sha256:aa"}, current="sha256:bb")
    assert "git worktree" not in str(err.value)
    assert check_revision([], {"revision": "sha256:aa"}, current="sha256:aa") == "sha256:aa"


def test_a_heartbeat_from_another_host_counts_only_while_it_beats(tmp_path):
    """Ray retries a dead node's run on another node at once, while the dead worker's last heartbeat is
    still fresh: the retry takes the run over unless that heartbeat beats again (a live worker's does)."""
    import socket
    import threading

    from sb3_prodvi.experiments.run.lock import beat_file, is_running
    from sb3_prodvi.experiments.sweep.cluster import beats_on

    run = tmp_path / "seed1"
    beat = beat_file(run)

    def write(host: str, pid: int = 1) -> None:
        beat.write_text(json.dumps({"host": host, "pid": pid, "time": time.time()}))

    write("a-node-that-died")
    assert is_running(run)  # fresh: on this alone the retry would leave its own run to a dead node
    assert not beats_on(run, period=0.4)
    stop = threading.Event()

    def keep_beating() -> None:
        while not stop.wait(0.1):
            write("a-live-node")

    beater = threading.Thread(target=keep_beating)
    beater.start()
    try:
        assert beats_on(run, period=0.4)
    finally:
        stop.set()
        beater.join()
    write(socket.gethostname(), os.getpid())  # this host: the process is looked at, no wait
    assert beats_on(run, period=1000.0)
    beat.unlink()
    assert not beats_on(run, period=1000.0)


def test_where_unshare_is_refused_the_cluster_tests_skip_saying_why(tmp_path):
    """No ``unshare`` on the PATH: tests/test_cluster.py's tests are skipped, and pytest's summary line says why."""
    env = {**os.environ, "PATH": str(tmp_path)}  # an empty folder: no unshare, no mount
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-n0", "-k", "nothing_listens", str(Path(__file__).parent / "test_cluster.py")],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "1 skipped" in proc.stdout, proc.stdout[-3000:]
    assert "SKIPPED" in proc.stdout and "no worker node without the driver's disk: unshare is not available" in proc.stdout
