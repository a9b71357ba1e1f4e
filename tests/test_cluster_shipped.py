"""A run on a cluster node with a local ``--out`` (:func:`sb3_prodvi.experiments.sweep.cluster.run_shipped`),
without Ray: the function a node's task runs, on this machine's disk, with real tiny training runs."""

from __future__ import annotations

import os
from dataclasses import asdict

from sb3_prodvi.experiments.run.checkpoint import has_checkpoint
from sb3_prodvi.experiments.sweep import cluster
from sb3_prodvi.experiments.sweep.driver import HELD_ELSEWHERE, plan, run_one

TINY = dict(learning_starts=100, hidden_dim=16, eval_freq=100, eval_episodes=1)


def test_a_node_that_does_not_see_out_sends_the_logs_back_and_keeps_no_checkpoint(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_SCRATCH", str(tmp_path / "scratch"))
    (spec,) = plan(tmp_path / "sweep", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    unseen = (str(tmp_path / "sweep" / ".node-check-elsewhere"), "x")  # the driver's token, not on this 'node'
    answer = cluster.run_shipped(run_one, HELD_ELSEWHERE, unseen, asdict(spec.config), 1)
    assert {"seed1/result.json", "seed1/evaluations.jsonl", "seed1/run.json", "seed1/config.json"} <= set(answer["files"])
    assert answer["result"]["final_return"] is not None
    assert not spec.out.exists()  # the node wrote nothing where it thought the driver's folder was
    scratch = cluster._scratch(str(spec.out))
    assert (scratch / "result.json").is_file()
    assert not (scratch / "checkpoints").exists() and not os.path.lexists(scratch / "checkpoint")  # freed
    assert not os.path.lexists(scratch / "replay_buffer.pkl")
    # Ray retries a task whose answer never reached the driver: the run is done on the node, its logs come again
    again = cluster.run_shipped(run_one, HELD_ELSEWHERE, unseen, asdict(spec.config), 1)
    assert again["files"] == answer["files"] and again["result"] == answer["result"]


def test_a_node_that_sees_out_trains_there_and_sends_nothing_back(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_SCRATCH", str(tmp_path / "scratch"))
    (spec,) = plan(tmp_path / "sweep", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="2", steps=300, **TINY)
    with cluster.node_check_file(tmp_path / "sweep") as check:
        answer = cluster.run_shipped(run_one, HELD_ELSEWHERE, check, asdict(spec.config), 1)
        assert os.path.isfile(check[0])
    assert not os.path.exists(check[0])  # the token lives as long as the sweep
    assert answer["files"] == {}
    assert (spec.out / "result.json").is_file() and has_checkpoint(spec.out)  # its checkpoint stays, extendable
    assert not (tmp_path / "scratch").exists()
