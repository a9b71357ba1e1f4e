"""A fixed-seed ProDVITD3 on Pendulum-v1 clearly beats its untrained self in a few CPU minutes."""

from __future__ import annotations

from stable_baselines3.common.evaluation import evaluate_policy

from sb3_prodvi import ProDVITD3, make_env
from sb3_prodvi.common.normalize import sync_normalization


def test_prodvi_td3_learns_pendulum():
    env = make_env("Pendulum-v1", seed=0)
    eval_env = make_env("Pendulum-v1", seed=123, training=False)
    model = ProDVITD3("MlpPolicy", env, learning_starts=1000, policy_kwargs=dict(hidden_dim=64, z_dim=64), seed=0)
    untrained, _ = evaluate_policy(model, eval_env, n_eval_episodes=5, deterministic=True)
    model.learn(5000)
    sync_normalization(env, eval_env)
    trained, _ = evaluate_policy(model, eval_env, n_eval_episodes=5, deterministic=True)
    # random/untrained Pendulum scores about -1200 to -1500; a learned swing-up is above -400
    assert trained > untrained + 400, (untrained, trained)
    assert trained > -700, (untrained, trained)
