"""What SB3 gives for free keeps working: callbacks, evaluate_policy, progress bar, logging, n_envs."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_prodvi import ProDVISAC, ProDVITD3, make_env
from sb3_prodvi.common.normalize import find_normmethod
from tests.conftest import TINY


def tiny(cls, env, **kwargs):
    return cls(
        "MlpPolicy", env, learning_starts=100, buffer_size=5000, batch_size=32, policy_kwargs=dict(TINY), seed=0, **kwargs
    )


@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC])
def test_eval_callback_syncs_normmethod_statistics(cls, tmp_path):
    env = make_env("Pendulum-v1", seed=0)
    eval_env = make_env("Pendulum-v1", seed=1, training=False)
    cb = EvalCallback(eval_env, eval_freq=200, n_eval_episodes=2, log_path=str(tmp_path), best_model_save_path=str(tmp_path))
    model = tiny(cls, env)
    model.learn(400, callback=cb)
    train_norm, eval_norm = find_normmethod(env), find_normmethod(eval_env)
    assert train_norm.stats.n_accepted >= 1
    # statistics at the last evaluation (step 400) equal the training env's (no episode ended since)
    np.testing.assert_array_equal(eval_norm.obs_rms.mean, train_norm.obs_rms.mean)
    assert not eval_norm.training and eval_norm.stats.n_accepted == 0  # frozen: never updated itself
    evals = np.load(tmp_path / "evaluations.npz")
    assert list(evals["timesteps"]) == [200, 400] and evals["results"].shape == (2, 2)
    assert (tmp_path / "best_model.zip").exists()


def test_checkpoint_callback_and_tensorboard(tmp_path):
    env = make_env("Pendulum-v1", seed=0)
    model = tiny(ProDVITD3, env, tensorboard_log=str(tmp_path / "tb"))
    model.learn(
        300, callback=CheckpointCallback(save_freq=150, save_path=str(tmp_path / "ckpt")), tb_log_name="run", log_interval=1
    )
    assert sorted(p.name for p in (tmp_path / "ckpt").iterdir()) == ["rl_model_150_steps.zip", "rl_model_300_steps.zip"]
    loaded = ProDVITD3.load(tmp_path / "ckpt" / "rl_model_300_steps.zip", env=make_env("Pendulum-v1"))
    assert loaded.num_timesteps == 300
    events = list((tmp_path / "tb").rglob("events.out.tfevents*"))
    assert events, "no tensorboard event file"
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(events[0].parent))
    acc.Reload()
    assert {"train/critic_loss", "train/aux_loss", "train/value_loss"} <= set(acc.Tags()["scalars"])


def test_evaluate_policy_and_progress_bar(capsys):
    env = make_env("Pendulum-v1", seed=0)
    model = tiny(ProDVITD3, env)
    model.learn(200, progress_bar=True)
    mean, std = evaluate_policy(model, make_env("Pendulum-v1", seed=3, training=False), n_eval_episodes=2)
    assert np.isfinite(mean) and std >= 0


@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC])
def test_two_envs(cls):
    env = make_env("Pendulum-v1", n_envs=2, seed=0)
    model = tiny(cls, env)
    model.learn(400)
    assert model.replay_buffer.n_envs == 2 and model.replay_buffer.pos == 200
    assert model.n_updates > 0 and find_normmethod(env).stats.n_accepted >= 2


@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC])
def test_smoke_learn_hopper(cls):
    env = make_env("Hopper-v5", seed=0)
    model = tiny(cls, env)
    model.learn(300)
    assert model.n_updates == 200
    assert np.isfinite(model.logger.name_to_value["train/critic_loss"])
    action, _ = model.predict(env.reset(), deterministic=True)
    assert action.shape == (1, 3) and np.all(np.abs(action) <= 1)
