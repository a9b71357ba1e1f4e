"""A run's own records: evaluations.jsonl (each episode, normalised score), run.json (versions, git)."""

from __future__ import annotations

import json

import numpy as np

from sb3_prodvi.cli import main
from sb3_prodvi.experiments.runlog import evaluation_record, read_evaluations, trim_evaluations
from sb3_prodvi.scores import normalized_score

TINY = ["--steps", "300", "--learning-starts", "100", "--hidden-dim", "16", "--eval-freq", "150", "--eval-episodes", "2"]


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
        for r, returns in zip(records, npz["results"]):
            np.testing.assert_allclose(r["returns"], returns)
            assert len(r["returns"]) == 2 and r["reference"] == "deep_td3"
            assert r["normalized"] == float(normalized_score("Hopper-v5", np.mean(returns)))
    info = json.loads((out / "run.json").read_text())
    assert info["versions"]["torch"] and info["versions"]["stable-baselines3"] and info["python"]
    assert info["git_revision"] is None or len(info["git_revision"].split("+")[0]) == 40
    trim_evaluations(out, 150)
    assert [r["step"] for r in read_evaluations(out)] == [150]
