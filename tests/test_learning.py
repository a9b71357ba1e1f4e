"""ProDVITD3 learns Pendulum-v1 in a CPU minute, told apart from evaluation noise.

The trained and the untrained policy are scored on the SAME 10 evaluation episodes (two eval envs
with one seed, so the same initial states), and the test asks for what only learning gives: a
paired improvement far above the spread of untrained scores, and a swing-up on most episodes
(median return). An untrained or random policy scores about -1200 to -1500 on every episode; a
swing-up scores about -1 to -400. Checked at seeds 0-3 (``PRODVI_LEARNING_SEED=<seed>``).
"""

from __future__ import annotations

import os

import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_prodvi import ProDVITD3, make_env
from sb3_prodvi.common.normalize import sync_normalization

SEED = int(os.environ.get("PRODVI_LEARNING_SEED", "0"))
N_EVAL = 10


def episode_returns(model, train_env) -> np.ndarray:
    eval_env = make_env("Pendulum-v1", seed=1000 + SEED, training=False)  # same initial states each call
    sync_normalization(train_env, eval_env)
    returns, _ = evaluate_policy(model, eval_env, n_eval_episodes=N_EVAL, deterministic=True, return_episode_rewards=True)
    return np.asarray(returns)


def test_prodvi_td3_learns_pendulum():
    env = make_env("Pendulum-v1", seed=SEED)
    model = ProDVITD3(
        "MlpPolicy",
        env,
        learning_starts=1000,
        learning_rate=1e-3,
        buffer_size=5000,
        policy_kwargs=dict(hidden_dim=64, z_dim=64),
        seed=SEED,
    )
    untrained = episode_returns(model, env)
    model.learn(5000)
    trained = episode_returns(model, env)
    report = dict(untrained=untrained.round().tolist(), trained=trained.round().tolist())
    assert np.mean(trained - untrained) > 500, report  # paired: same episodes
    assert np.median(trained) > -500, report  # most episodes swing up
