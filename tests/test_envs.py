"""make_env on real Gymnasium MuJoCo v5 tasks and the space checks."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_prodvi.common.normalize import NormMethodVecEnv
from sb3_prodvi.envs import check_supported_spaces, make_env
from sb3_prodvi.hyperparams import GYM

GYM_SPACES = {  # env id -> (obs dim, action dim)
    "Ant-v5": (105, 8),
    "HalfCheetah-v5": (17, 6),
    "Hopper-v5": (11, 3),
    "Humanoid-v5": (348, 17),
    "Walker2d-v5": (17, 6),
    "Pendulum-v1": (3, 1),
}


class _ImageObsEnv(gym.Env):
    """A tiny real env with an RGB image observation."""

    observation_space = spaces.Box(0, 255, shape=(8, 8, 3), dtype=np.uint8)
    action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


class _DictObsEnv(_ImageObsEnv):
    """A tiny real env with a goal-style Dict observation."""

    observation_space = spaces.Dict(
        {"observation": spaces.Box(-1.0, 1.0, shape=(3,)), "goal": spaces.Box(-1.0, 1.0, shape=(2,))}
    )


gym.register("ProDVITestImageObs-v0", entry_point=_ImageObsEnv, max_episode_steps=10)
gym.register("ProDVITestDictObs-v0", entry_point=_DictObsEnv, max_episode_steps=10)


@pytest.mark.parametrize("env_id", list(GYM_SPACES))
def test_spaces_and_wrappers(env_id):
    obs_dim, act_dim = GYM_SPACES[env_id]
    env = make_env(env_id, n_envs=2, seed=0)
    try:
        assert isinstance(env, NormMethodVecEnv)
        assert env.queue_size == GYM.norm_queue_size
        assert env.training
        assert isinstance(env.venv, DummyVecEnv) and env.num_envs == 2
        assert all(isinstance(e, Monitor) for e in env.venv.envs)
        assert env.observation_space.shape == (obs_dim,)
        assert env.action_space.shape == (act_dim,)
        obs = env.reset()
        assert obs.shape == (2, obs_dim)
        obs, rewards, _dones, _infos = env.step(np.stack([env.action_space.sample() for _ in range(2)]))
        assert obs.shape == (2, obs_dim) and rewards.shape == (2,) and np.isfinite(obs).all()
    finally:
        env.close()


def _rollout(env, n_steps=30):
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    observations = [env.reset()]
    for _ in range(n_steps):
        actions = rng.uniform(low, high, size=(env.num_envs, *low.shape)).astype(np.float32)
        observations.append(env.step(actions)[0])
    env.close()
    return np.stack(observations)


def test_seed_reproducibility():
    first = _rollout(make_env("Hopper-v5", n_envs=2, seed=3, normalize=False))
    second = _rollout(make_env("Hopper-v5", n_envs=2, seed=3, normalize=False))
    other = _rollout(make_env("Hopper-v5", n_envs=2, seed=4, normalize=False))
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first, other)
    assert not np.array_equal(first[0, 0], first[0, 1])  # sub-env i is seeded with seed + i


def test_eval_env_is_frozen_and_options():
    eval_env = make_env("Pendulum-v1", training=False, queue_size=7)
    assert isinstance(eval_env, NormMethodVecEnv) and not eval_env.training and eval_env.queue_size == 7
    eval_env.close()
    raw = make_env("Pendulum-v1", normalize=False)
    assert not isinstance(raw, NormMethodVecEnv) and isinstance(raw, DummyVecEnv)
    raw.close()


def test_monitor_dir(tmp_path):
    env = make_env("Pendulum-v1", n_envs=2, seed=0, monitor_dir=str(tmp_path))
    env.reset()
    for _ in range(200):  # Pendulum episodes are 200 steps
        env.step(np.zeros((2, 1), dtype=np.float32))
    env.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["0.monitor.csv", "1.monitor.csv"]


@pytest.mark.parametrize(
    ("env_id", "what"),
    [
        ("CartPole-v1", "Discrete action space"),
        ("FrozenLake-v1", "Discrete observation space"),
        ("ProDVITestImageObs-v0", "image observation space"),
        ("ProDVITestDictObs-v0", "Dict observation space"),
    ],
)
def test_unsupported_envs_raise(env_id, what):
    with pytest.raises(ValueError, match="ProDVI supports flat Box observations and Box actions") as info:
        make_env(env_id)
    assert what in str(info.value) and env_id in str(info.value)


def test_unknown_id_suggests_close_ids():
    with pytest.raises(ValueError, match=r"Unknown environment id 'Hoper-v5'.*Hopper-v5"):
        make_env("Hoper-v5")
    with pytest.raises(ValueError, match="n_envs"):
        make_env("Pendulum-v1", n_envs=0)


@pytest.mark.parametrize(
    ("obs_space", "act_space", "what"),
    [
        (spaces.Discrete(3), spaces.Box(-1, 1, (2,)), "Discrete observation"),
        (spaces.MultiDiscrete([2, 3]), spaces.Box(-1, 1, (2,)), "MultiDiscrete observation"),
        (spaces.MultiBinary(4), spaces.Box(-1, 1, (2,)), "MultiBinary observation"),
        (spaces.Tuple([spaces.Box(-1, 1, (2,))]), spaces.Box(-1, 1, (2,)), "Tuple observation"),
        (spaces.Box(0, 255, (3, 16, 16), np.uint8), spaces.Box(-1, 1, (2,)), "image observation"),
        (spaces.Box(-1, 1, (4, 5)), spaces.Box(-1, 1, (2,)), "FlattenObservation"),
        (spaces.Box(-1, 1, (4,)), spaces.Discrete(2), "Discrete action"),
        (spaces.Box(-1, 1, (4,)), spaces.MultiDiscrete([2, 2]), "MultiDiscrete action"),
        (spaces.Box(-1, 1, (4,)), spaces.Box(-np.inf, np.inf, (2,)), "finite bounds"),
    ],
)
def test_check_supported_spaces(obs_space, act_space, what):
    with pytest.raises(ValueError, match="ProDVI supports flat Box observations and Box actions") as info:
        check_supported_spaces(obs_space, act_space)
    assert what in str(info.value)


def test_check_supported_spaces_accepts_flat_box():
    check_supported_spaces(spaces.Box(-np.inf, np.inf, (17,), np.float64), spaces.Box(-1, 1, (6,), np.float32))


def test_action_repeat_stops_at_episode_end():
    """Pendulum is truncated after 200 frames: with repeat 3 the 67th agent step takes only 2."""
    env = make_env("Pendulum-v1", seed=0, action_repeat=3, normalize=False)
    env.reset()
    frames = []
    for _ in range(67):
        _, _, dones, infos = env.step(np.zeros((1, 1), dtype=np.float32))
        frames.append(infos[0]["frames"])
    env.close()
    assert frames == [3] * 66 + [2] and dones[0]
    assert infos[0]["episode"]["l"] == 67


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "dm_control/cartpole-swingup-v0"])
def test_make_env_runs_in_subprocesses(env_id):
    """SubprocVecEnv ships the per-env builders to worker processes (they must pickle): real
    subprocesses, with the same float32 observations and action repeat as in-process envs."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    pytest.importorskip("shimmy") if env_id.startswith("dm_control/") else None
    sub = make_env(env_id, n_envs=2, seed=0, normalize=False, action_repeat=2, vec_env_cls=SubprocVecEnv)
    local = make_env(env_id, n_envs=2, seed=0, normalize=False, action_repeat=2)
    try:
        first, same = sub.reset(), local.reset()
        assert first.dtype == np.float32 and np.array_equal(first, same)
        action = np.zeros((2, *sub.action_space.shape), np.float32)
        assert np.array_equal(sub.step(action)[0], local.step(action)[0])
    finally:
        sub.close()
        local.close()
