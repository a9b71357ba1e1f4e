"""A run stopped at a checkpoint and resumed ends exactly as the uninterrupted run (issue: experiments)."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
import torch as th

from sb3_prodvi.experiments.run.train import TrainConfig, run_training


def _cfg(out, algo, steps):
    return TrainConfig(
        env_id="Hopper-v5",
        algo=algo,
        steps=steps,
        seed=7,
        learning_starts=100,
        hidden_dim=16,
        eval_freq=150,
        eval_episodes=2,
        out=str(out),
        algo_kwargs={"buffer_size": 1000, "batch_size": 32},
    )


def _params(path, cls):
    return {k: v.clone() for k, v in cls.load(path, device="cpu").policy.state_dict().items()}


@pytest.mark.parametrize("algo", ["prodvi_td3", "prodvi_sac", "deep_td3"])
def test_a_resumed_run_equals_the_uninterrupted_one(tmp_path, algo):
    from sb3_prodvi.experiments.run.train import algorithm_class

    full, part = tmp_path / "full", tmp_path / "part"
    run_training(_cfg(full, algo, 600), progress_bar=False)
    run_training(_cfg(part, algo, 300), progress_bar=False)  # stops after its checkpoint at step 300
    run_training(_cfg(part, algo, 600), progress_bar=False, resume=True)

    evals = [[json.loads(x) for x in (d / "evaluations.jsonl").read_text().splitlines()] for d in (full, part)]
    assert [e["step"] for e in evals[0]] == [e["step"] for e in evals[1]] == [150, 300, 450, 600]
    for a, b in zip(*evals, strict=True):
        np.testing.assert_allclose(a["returns"], b["returns"], rtol=1e-6)
    cls = algorithm_class(algo)
    pa, pb = _params(full / "model.zip", cls), _params(part / "model.zip", cls)
    assert pa.keys() == pb.keys()
    for k in pa:
        th.testing.assert_close(pa[k], pb[k], rtol=1e-5, atol=1e-6, msg=k)
    bufs = [pickle.loads((d / "replay_buffer.pkl").read_bytes()) for d in (full, part)]
    np.testing.assert_array_equal(bufs[0].observations, bufs[1].observations)
    np.testing.assert_array_equal(bufs[0].actions, bufs[1].actions)
    if hasattr(bufs[0], "tree"):
        np.testing.assert_allclose(bufs[0].tree.nodes, bufs[1].tree.nodes, rtol=1e-5)
    results = [json.loads((d / "result.json").read_text()) for d in (full, part)]
    assert results[0]["final_return"] == pytest.approx(results[1]["final_return"], rel=1e-6)


def test_env_state_restores_across_a_subclassed_layer():
    """rl-zoo3 patches TimeLimit into a subclass once imported: a run checkpointed before still resumes."""
    import gymnasium as gym
    from gymnasium.wrappers import TimeLimit

    from sb3_prodvi import make_env
    from sb3_prodvi.experiments.run.state import capture_vec_env, restore_vec_env

    class PatchedTimeLimit(TimeLimit):
        pass

    def patched(venv):
        layer = venv.envs[0]
        while not isinstance(layer.env, TimeLimit):
            layer = layer.env
        layer.env.__class__ = PatchedTimeLimit
        return venv

    a = make_env("Hopper-v5", seed=0, normalize=False)
    a.reset()
    for _ in range(5):
        a.step(np.zeros((1, 3), np.float32))
    b = patched(make_env("Hopper-v5", seed=1, normalize=False))
    import cloudpickle

    assert restore_vec_env(b, pickle.loads(cloudpickle.dumps(capture_vec_env(a))))  # as a checkpoint does
    act = np.full((1, 3), 0.5, np.float32)
    np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])
    with pytest.raises(ValueError, match="different wrapper stack"):
        restore_vec_env(make_env("Hopper-v5", normalize=False), capture_vec_env(make_env("Hopper-v5")))
    del gym
