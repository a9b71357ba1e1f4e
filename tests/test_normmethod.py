"""NormMethodVecEnv against an independent numpy reference on real MuJoCo episodes."""

from __future__ import annotations

import dataclasses
import pickle

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize, sync_envs_normalization

from sb3_prodvi.common.normalize import NormMethodVecEnv, is_abnormally_low, sync_normalization
from sb3_prodvi.hyperparams import NORM


class RecordEpisodes(gym.Wrapper):
    """Records every raw observation and reward per episode; every ``punish_every``-th episode's
    rewards are shifted down by ``penalty`` so the low-return exclusion rule must fire."""

    def __init__(self, env, punish_every: int = 0, penalty: float = 0.0):
        super().__init__(env)
        self.episodes: list[dict] = []
        self.punish_every, self.penalty = punish_every, penalty

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.episodes.append({"obs": [obs.astype(np.float64)], "ret": 0.0})
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        n = len(self.episodes)
        if self.punish_every and n % self.punish_every == 0:
            reward = reward - self.penalty
        self.episodes[-1]["obs"].append(obs.astype(np.float64))
        self.episodes[-1]["ret"] += reward
        return obs, reward, terminated, truncated, info


def reference_statistics(episodes: list[dict], queue_size: int, min_eps: int = 10, k: float = 1.5):
    """Straightforward re-derivation: weights beta^(n-1-i) over accepted episodes, Tukey fence on
    the previous ``queue_size`` returns (accepted or not)."""
    beta = 1 - 1 / queue_size
    accepted, returns = [], []
    for ep in episodes:
        obs = np.array(ep["obs"])
        queue = returns[-queue_size:]
        low = False
        if len(queue) >= min_eps:
            q1, q3 = np.percentile(queue, [25, 75])
            low = ep["ret"] < q1 - k * (q3 - q1)
        returns.append(ep["ret"])
        if not low:
            accepted.append((obs.mean(0), obs.var(0)))
    n = len(accepted)
    w = np.array([beta ** (n - 1 - i) for i in range(n)])
    w /= w.sum()
    means = np.array([m for m, _ in accepted])
    second = np.array([v + m**2 for m, v in accepted])
    mu = (w[:, None] * means).sum(0)
    var = (w[:, None] * second).sum(0) - mu**2
    return mu, var, n, len(episodes) - n


def run(env_id: str, steps: int, queue_size: int, punish_every: int = 0, penalty: float = 0.0, seed: int = 0):
    rec = RecordEpisodes(gym.make(env_id), punish_every, penalty)
    venv = NormMethodVecEnv(DummyVecEnv([lambda: rec]), queue_size=queue_size)
    venv.seed(seed)
    venv.action_space.seed(seed)
    venv.reset()
    for _ in range(steps):
        venv.step(np.array([venv.action_space.sample()]))
    finished = rec.episodes[:-1]  # the last episode is still running
    return venv, finished


@pytest.mark.parametrize("queue_size", [5, 200])
def test_statistics_match_numpy_reference_hopper(queue_size):
    venv, episodes = run("Hopper-v5", 1500, queue_size)
    assert len(episodes) > 20
    mu, var, n_acc, n_exc = reference_statistics(episodes, queue_size)
    np.testing.assert_allclose(venv.obs_rms.mean, mu, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(venv.obs_rms.var, var, rtol=1e-5, atol=1e-9)
    assert (venv.stats.n_accepted, venv.stats.n_excluded) == (n_acc, n_exc)


def test_abnormally_low_returns_are_excluded():
    venv, episodes = run("Hopper-v5", 2000, queue_size=50, punish_every=4, penalty=50.0)
    mu, var, _n_acc, n_exc = reference_statistics(episodes, 50)
    assert n_exc >= 5 and venv.stats.n_excluded == n_exc
    np.testing.assert_allclose(venv.obs_rms.mean, mu, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(venv.obs_rms.var, var, rtol=1e-5, atol=1e-9)


def test_exclusion_rule():
    queue = np.arange(20, dtype=float)  # Q1 = 4.75, Q3 = 14.25, fence = 4.75 - 14.25 = -9.5
    assert is_abnormally_low(-9.6, queue, NORM) and not is_abnormally_low(-9.4, queue, NORM)
    assert not is_abnormally_low(-1e9, queue[:9], NORM)  # too few episodes to judge
    # the rule reads the settings it is given: a wider fence, an earlier start
    wide = dataclasses.replace(NORM, iqr_factor=2.0)  # fence 4.75 - 2 * 9.5 = -14.25
    assert not is_abnormally_low(-9.6, queue, wide) and is_abnormally_low(-14.3, queue, wide)
    assert is_abnormally_low(-1e9, queue[:9], dataclasses.replace(NORM, min_episodes_for_exclusion=5))


def test_normalisation_formula_and_clip():
    venv, _ = run("Hopper-v5", 600, 200)
    raw = np.random.default_rng(0).normal(size=(7, 11)) * 50
    expected = np.clip((raw - venv.obs_rms.mean) / np.sqrt(venv.obs_rms.var + venv.epsilon), -10, 10)
    np.testing.assert_allclose(venv.normalize_obs(raw), expected, rtol=1e-5)
    assert np.abs(venv.normalize_obs(raw)).max() == pytest.approx(10.0)


def test_the_clip_and_the_exclusion_rule_come_from_the_settings_given():
    narrow = dataclasses.replace(NORM, clip_obs=5.0)
    venv = NormMethodVecEnv(DummyVecEnv([lambda: gym.make("Hopper-v5")]), queue_size=200, settings=narrow)
    assert venv.settings == narrow and venv.clip_obs == 5.0 and venv.stats.settings == narrow
    venv.seed(0)
    venv.reset()
    for _ in range(300):
        venv.step(np.array([venv.action_space.sample()]))
    raw = np.random.default_rng(0).normal(size=(7, 11)) * 50
    assert np.abs(venv.normalize_obs(raw)).max() == pytest.approx(5.0)
    with pytest.raises(TypeError, match="NormMethodSettings"):
        NormMethodVecEnv(DummyVecEnv([lambda: gym.make("Hopper-v5")]), settings={"clip_obs": 5.0})


def test_statistics_restore_the_settings_they_were_saved_with():
    """Saved statistics carry their settings: an env built with other ones normalises as the saved
    one did; statistics saved before they carried them (clip_obs and epsilon only) restore the
    exclusion rule that code ran (1.5 IQR, 10 episodes)."""
    saved_with = dataclasses.replace(NORM, clip_obs=3.0, iqr_factor=2.5, min_episodes_for_exclusion=4)
    venv, _ = run("Hopper-v5", 600, 200)
    state = venv.get_statistics()
    state["settings"] = dataclasses.asdict(saved_with)
    other = NormMethodVecEnv(DummyVecEnv([lambda: gym.make("Hopper-v5")]), training=False)
    other.set_statistics(state)
    assert other.settings == saved_with and other.clip_obs == 3.0
    assert np.abs(other.normalize_obs(np.full((1, 11), 1e6))).max() == pytest.approx(3.0)
    old = {k: v for k, v in state.items() if k != "settings"} | {"clip_obs": 7.0}
    other.set_statistics(old)
    assert other.settings == dataclasses.replace(NORM, clip_obs=7.0, iqr_factor=1.5, min_episodes_for_exclusion=10)
    assert other.clip_obs == 7.0


def test_a_pickled_env_of_older_code_keeps_its_clip():
    venv = NormMethodVecEnv(DummyVecEnv([lambda: gym.make("Hopper-v5")]), settings=dataclasses.replace(NORM, clip_obs=6.0))
    venv.seed(0)
    venv.reset()
    del venv.stats.settings  # as pickled before the statistics recorded their settings
    state = venv.__getstate__()
    restored = NormMethodVecEnv.__new__(NormMethodVecEnv)
    restored.__setstate__(pickle.loads(pickle.dumps(state)))
    assert restored.settings.clip_obs == 6.0 and restored.settings.iqr_factor == 1.5


def test_frozen_statistics_do_not_move_and_obs_are_still_normalised():
    venv, _ = run("Hopper-v5", 600, 200)
    mean, var, n = venv.obs_rms.mean.copy(), venv.obs_rms.var.copy(), venv.stats.n_accepted
    venv.training = False
    for _ in range(400):
        obs, *_ = venv.step(np.array([venv.action_space.sample()]))
    np.testing.assert_array_equal(venv.obs_rms.mean, mean)
    np.testing.assert_array_equal(venv.obs_rms.var, var)
    assert venv.stats.n_accepted == n
    np.testing.assert_allclose(obs, venv.normalize_obs(venv.get_original_obs()), rtol=1e-6)


def test_terminal_observation_is_recovered_exactly_despite_clipping():
    rec = RecordEpisodes(gym.make("Hopper-v5"))
    venv = NormMethodVecEnv(DummyVecEnv([lambda: rec]), queue_size=5)
    venv.seed(0)
    venv.reset()
    seen = 0
    for _ in range(800):
        _, _, dones, infos = venv.step(np.array([venv.action_space.sample()]))
        if dones[0]:
            ended = rec.episodes[-2]["obs"][-1]
            term = infos[0]["terminal_observation"]
            assert np.abs(term).max() <= 10.0  # what the agent sees is normalised and clipped
            np.testing.assert_array_equal(venv.unnormalize_obs(term), ended.astype(term.dtype) if False else ended)
            seen += 1
    assert seen > 5


def test_multi_env_episodes_are_tracked_per_env():
    recs = [RecordEpisodes(gym.make("Hopper-v5")) for _ in range(2)]
    venv = NormMethodVecEnv(DummyVecEnv([lambda r=r: r for r in recs]), queue_size=200)
    venv.seed(3)
    venv.reset()
    for _ in range(700):
        venv.step(np.stack([venv.action_space.sample() for _ in range(2)]))
    assert venv.stats.n_accepted + venv.stats.n_excluded == sum(len(r.episodes) - 1 for r in recs)
    assert np.all(np.isfinite(venv.obs_rms.var))


def test_statistics_round_trip_and_sync_to_eval_env():
    venv, _ = run("Hopper-v5", 600, 200)
    ev = NormMethodVecEnv(DummyVecEnv([lambda: gym.make("Hopper-v5")]), training=False)
    sync_normalization(venv, ev)
    np.testing.assert_array_equal(ev.obs_rms.mean, venv.obs_rms.mean)
    ev2 = NormMethodVecEnv(DummyVecEnv([lambda: gym.make("Hopper-v5")]), training=False)
    sync_envs_normalization(venv, ev2)  # SB3's own sync, as EvalCallback does
    raw = np.ones((1, 11))
    np.testing.assert_array_equal(ev2.normalize_obs(raw), venv.normalize_obs(raw))
    with pytest.raises(ValueError, match="NormMethodVecEnv"):
        sync_normalization(venv, DummyVecEnv([lambda: gym.make("Hopper-v5")]))
    assert isinstance(venv, VecNormalize)


def test_rejects_unsupported_observation_space():
    with pytest.raises(ValueError, match="flat Box"):
        NormMethodVecEnv(DummyVecEnv([lambda: gym.make("CartPole-v1")]).__class__([lambda: gym.make("FrozenLake-v1")]))


class LogFinishedEpisodes(RecordEpisodes):
    """Appends each *finished* episode (terminated or truncated) to a log shared by all envs, in
    the order episodes end; an episode cut short by a reset of the VecEnv is never logged."""

    def __init__(self, env, log: list):
        super().__init__(env)
        self.log = log

    def reset(self, **kwargs):
        if self.episodes and self.episodes[-1].get("done"):
            self.log.append(self.episodes[-1])
        return super().reset(**kwargs)

    def step(self, action):
        out = super().step(action)
        self.episodes[-1]["done"] = bool(out[2] or out[3])
        return out


def test_episodes_of_several_envs_and_an_interrupting_reset_match_the_reference():
    """Per-env accumulators, folded in the order episodes end; ``reset()`` drops running episodes."""
    log: list = []
    recs = [LogFinishedEpisodes(gym.make("Hopper-v5"), log) for _ in range(3)]
    venv = NormMethodVecEnv(DummyVecEnv([lambda r=r: r for r in recs]), queue_size=20)
    venv.seed(5)
    venv.action_space.seed(5)
    venv.reset()
    for step in range(900):
        if step == 450:
            venv.reset()  # interrupts the three running episodes: none of them may be folded in
        venv.step(np.stack([venv.action_space.sample() for _ in recs]))
    for rec in recs:  # the episodes still running now are not finished either
        rec.episodes[-1]["done"] = False
    assert len(log) > 30 and venv.stats.n_accepted + venv.stats.n_excluded == len(log)
    mu, var, n_acc, n_exc = reference_statistics(log, 20)
    np.testing.assert_allclose(venv.obs_rms.mean, mu, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(venv.obs_rms.var, var, rtol=1e-5, atol=1e-9)
    assert (venv.stats.n_accepted, venv.stats.n_excluded) == (n_acc, n_exc)


def test_the_keywords_that_became_settings_fields_are_named_in_the_error():
    venv = DummyVecEnv([lambda: gym.make("Pendulum-v1")])
    with pytest.raises(TypeError, match=r"'clip_obs' is now a field of settings: settings=dataclasses.replace\(NORM"):
        NormMethodVecEnv(venv, clip_obs=5.0)
    with pytest.raises(TypeError, match="'epsilon' is now a field of settings"):
        NormMethodVecEnv(venv, epsilon=1e-6)
    with pytest.raises(TypeError, match="'bogus' is not an argument"):
        NormMethodVecEnv(venv, bogus=1)
    assert NormMethodVecEnv(venv, settings=dataclasses.replace(NORM, clip_obs=5.0)).clip_obs == 5.0


class ConstantFeature(gym.ObservationWrapper):
    """Hopper with one more observation feature, constant at a large value (a sensor's offset)."""

    VALUE = float(np.float32(35123.457))

    def __init__(self, env):
        super().__init__(env)
        low, high = env.observation_space.low, env.observation_space.high
        self.observation_space = gym.spaces.Box(np.append(low, -np.inf), np.append(high, np.inf), dtype=np.float64)

    def observation(self, observation):
        return np.append(observation, self.VALUE)


def test_a_constant_large_feature_normalises_to_zero_not_nan():
    """E[x^2] - E[x]^2 of a constant near 3.5e4 rounds to about -3e-6 in float64, below -epsilon: the
    variance floor at 0 keeps sqrt(var + eps) real, so the feature normalises to about 0, not NaN."""
    env = gym.wrappers.TimeLimit(ConstantFeature(gym.make("Hopper-v5")), max_episode_steps=20)
    venv = NormMethodVecEnv(DummyVecEnv([lambda: env]), queue_size=200)
    venv.seed(0)
    venv.action_space.seed(0)
    venv.reset()
    for _ in range(60 * 20):  # 60 episodes: the EMA's rounding error accumulates
        obs, *_ = venv.step(np.array([venv.action_space.sample()]))
    assert venv.stats.n_accepted >= 50
    raw_var = venv.stats.second_moment[-1] / venv.stats.weight - venv.stats.mean[-1] ** 2
    assert raw_var < -venv.epsilon  # the case the floor exists for, reached with real episodes
    assert venv.obs_rms.var[-1] == 0.0
    assert np.isfinite(obs).all() and abs(obs[0, -1]) < 1e-3  # (x - mean) / sqrt(eps): the mean's rounding only
