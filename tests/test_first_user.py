"""What a first user hits: load() without an env or with an id, arguments that cannot reach the
encoder-critic, pure uniform warm-up, float32 replay storage (issue: hardening, items 1, 3-5)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.buffers import NStepReplayBuffer
from stable_baselines3.common.evaluation import evaluate_policy
from torch import nn

from sb3_prodvi import DeepSAC, DeepTD3, LAPReplayBuffer, ProDVISAC, ProDVITD3, make_env
from sb3_prodvi.common.normalize import find_normmethod

TINY = dict(hidden_dim=16, z_dim=16)
ALGOS = [ProDVITD3, ProDVISAC]


def _tiny(cls, env="Hopper-v5", **kwargs):
    kwargs = {"learning_starts": 50, "batch_size": 32, "policy_kwargs": dict(TINY), "seed": 0, **kwargs}
    return cls("MlpPolicy", env, **kwargs)


# --- 1. load() ------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", ALGOS)
def test_load_without_env_predicts_like_the_saved_model(cls, tmp_path):
    model = _tiny(cls).learn(120)
    model.save(tmp_path / "m.zip")
    loaded = cls.load(tmp_path / "m.zip")  # no env: prediction only (rl-zoo3's enjoy path)
    assert loaded.env is None
    obs = np.random.default_rng(0).normal(size=(5, 11)).astype(np.float32)
    np.testing.assert_allclose(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0], atol=1e-6
    )
    # the statistics wait for an env, then apply on set_env
    assert loaded.normalizer_statistics is not None
    env = make_env("Hopper-v5")
    loaded.set_env(env)
    np.testing.assert_array_equal(find_normmethod(env).obs_rms.mean, find_normmethod(model.env).obs_rms.mean)


@pytest.mark.parametrize("cls", ALGOS)
def test_load_with_an_env_id_builds_the_normalised_env_and_restores_statistics(cls, tmp_path):
    model = _tiny(cls).learn(150)
    model.save(tmp_path / "m.zip")
    trained = find_normmethod(model.env)
    assert trained.stats.n_accepted > 0  # at least one episode moved the statistics
    loaded = cls.load(tmp_path / "m.zip", env="Hopper-v5")
    norm = find_normmethod(loaded.env)
    assert norm is not None, "an id must give the NormMethod env, as the constructor does"
    np.testing.assert_array_equal(norm.obs_rms.mean, trained.obs_rms.mean)
    np.testing.assert_array_equal(norm.obs_rms.var, trained.obs_rms.var)
    mean, _ = evaluate_policy(loaded, loaded.env, n_eval_episodes=1)
    assert np.isfinite(mean)
    loaded.learn(60, reset_num_timesteps=False)  # and training goes on


# --- 3. no silently ignored arguments --------------------------------------------------------


@pytest.mark.parametrize("cls", ALGOS)
def test_a_qf_net_arch_is_refused(cls):
    with pytest.raises(ValueError, match="only the actor's layers"):
        _tiny(cls, policy_kwargs=dict(TINY, net_arch=dict(pi=[16, 16], qf=[64, 64])))


@pytest.mark.parametrize("cls", ALGOS)
def test_a_pi_only_net_arch_sets_the_actor(cls):
    model = _tiny(cls, policy_kwargs=dict(TINY, net_arch=dict(pi=[24, 8])))
    widths = [m.out_features for m in model.actor.modules() if isinstance(m, nn.Linear)]
    assert widths[:2] == [24, 8]


@pytest.mark.parametrize("cls", ALGOS)
def test_activation_fn_warns_that_it_applies_to_the_actor_only(cls):
    with pytest.warns(UserWarning, match="actor only"):
        model = _tiny(cls, policy_kwargs=dict(TINY, activation_fn=nn.Tanh))
    assert (
        any(isinstance(m, nn.Tanh) for m in model.actor.latent_pi.modules())
        if cls is ProDVISAC
        else any(isinstance(m, nn.Tanh) for m in list(model.actor.mu.modules())[:-1])
    )
    assert not any(isinstance(m, nn.Tanh) for m in model.critic.modules())


@pytest.mark.parametrize("cls", ALGOS)
def test_share_features_extractor_is_refused(cls):
    with pytest.raises(ValueError, match="share_features_extractor"):
        _tiny(cls, policy_kwargs=dict(TINY, share_features_extractor=True))


@pytest.mark.parametrize("cls", ALGOS)
def test_aux_off_with_an_aux_coef_warns_that_it_is_unused(cls):
    with pytest.warns(UserWarning, match="aux_coef=5.0 is not used"):
        model = _tiny(cls, aux=False, aux_coef=5.0)
    assert model.aux_coef == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        assert _tiny(cls, aux=False).aux_coef == 0.0


@pytest.mark.parametrize("cls", [*ALGOS, DeepTD3, DeepSAC])
def test_learning_starts_at_or_past_the_run_warns_no_update(cls):
    model = cls(
        "MlpPolicy",
        make_env("Hopper-v5", normalize=False) if cls in (DeepTD3, DeepSAC) else "Hopper-v5",
        learning_starts=100,
        batch_size=32,
        policy_kwargs=dict(TINY) if cls in ALGOS else None,
        seed=0,
    )
    with pytest.warns(UserWarning, match="no gradient update"):
        model.learn(100)
    assert model.n_updates == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        model.learn(50, reset_num_timesteps=False)  # 150 > 100: updates happen, no warning
    assert model.n_updates > 0


@pytest.mark.parametrize("cls", ALGOS)
def test_tau_warns_that_hard_copies_replace_polyak(cls):
    with pytest.warns(UserWarning, match="tau=0.005 is ignored"):
        _tiny(cls, tau=0.005)


@pytest.mark.parametrize("cls", ALGOS)
def test_target_update_interval_one_warns_about_its_meaning(cls):
    with pytest.warns(UserWarning, match="hard copies"):
        _tiny(cls, target_update_interval=1)


@pytest.mark.parametrize("cls", ALGOS)
@pytest.mark.parametrize(
    "kwargs",
    [
        dict(n_steps=3),
        dict(replay_buffer_class=NStepReplayBuffer, replay_buffer_kwargs=dict(n_steps=3, gamma=0.99)),
        dict(replay_buffer_kwargs=dict(n_steps=3)),
    ],
)
def test_n_step_replay_is_refused(cls, kwargs):
    with pytest.raises(ValueError, match="n-step returns are not supported"):
        _tiny(cls, **kwargs)


# --- 4. warm-up actions ------------------------------------------------------------------------


def _warmup_actions(model, n):
    model.learn(n)
    return model.replay_buffer.actions[:n, 0]


@pytest.mark.parametrize("cls", [ProDVITD3, DeepTD3])
def test_warmup_actions_are_pure_uniform(cls):
    env = "Hopper-v5" if cls is ProDVITD3 else make_env("Hopper-v5", normalize=False)
    model = cls(
        "MlpPolicy", env, learning_starts=1000, batch_size=32, seed=0, policy_kwargs=dict(TINY) if cls is ProDVITD3 else None
    )
    with pytest.warns(UserWarning, match="no gradient update"):
        actions = _warmup_actions(model, 1000)
    # noise added then clipped would put ~4% of entries at exactly +-1 (0.1 std near the bounds)
    assert np.mean(np.abs(actions) == 1.0) == 0.0
    # and the distribution is U(-1, 1): mean 0, variance 1/3, flat deciles
    assert abs(actions.mean()) < 0.04 and abs(actions.var() - 1 / 3) < 0.03
    hist, _ = np.histogram(actions, bins=10, range=(-1, 1))
    assert hist.min() > 0.8 * hist.mean()


def test_after_warmup_the_exploration_noise_applies():
    # Pendulum: no episode ends within 150 steps, so the normaliser is unchanged; gradient_steps=0
    # keeps the actor fixed, so each post-warm-up action is clip(actor(obs) + N(0, 0.1^2))
    model = _tiny(ProDVITD3, env="Pendulum-v1", learning_starts=50, gradient_steps=0, exploration_noise=0.1)
    model.learn(150)
    obs = find_normmethod(model.env).normalize_obs(model.replay_buffer.observations[50:150, 0])
    with th.no_grad():
        mu = model.actor(th.as_tensor(obs)).numpy()
    residual = model.replay_buffer.actions[50:150, 0] - mu
    inside = np.abs(model.replay_buffer.actions[50:150, 0]) < 1.0
    assert inside.sum() > 50
    assert 0.07 < residual[inside].std() < 0.13 and abs(residual[inside].mean()) < 0.04


# --- 5. replay memory ---------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ["Hopper-v5", "dm_control/dog-walk-v0"])
def test_make_env_gives_float32_observations(env_id):
    env = make_env(env_id)
    assert env.observation_space.dtype == np.float32
    assert env.reset().dtype == np.float32
    assert env.step(np.zeros((1, *env.action_space.shape), np.float32))[0].dtype == np.float32


@pytest.mark.parametrize("cls", ALGOS)
def test_the_replay_buffer_stores_float32_even_for_a_float64_env(cls):
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_prodvi.common.normalize import NormMethodVecEnv

    raw = NormMethodVecEnv(DummyVecEnv([lambda: gym.make("Hopper-v5")]))
    assert raw.observation_space.dtype == np.float64
    model = _tiny(cls, env=raw, buffer_size=1000)
    model.learn(60)
    assert isinstance(model.replay_buffer, LAPReplayBuffer)
    assert model.replay_buffer.observations.dtype == np.float32
    assert model.replay_buffer.next_observations.dtype == np.float32
    assert th.isfinite(model.replay_buffer.sample(8, env=model.get_vec_normalize_env()).observations).all()


# --- found by the review: load() keeps the constructor's rules, dtype-tolerant spaces ------------


def _raw_float64_env():
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_prodvi.common.normalize import NormMethodVecEnv

    return NormMethodVecEnv(DummyVecEnv([lambda: gym.make("Hopper-v5")]))


def test_load_keeps_a_wo_aux_model_without_aux(tmp_path):
    _tiny(ProDVITD3, aux=False).learn(60).save(tmp_path / "m.zip")
    with pytest.warns(UserWarning, match="aux_coef=10.0 is not used"):
        loaded = ProDVITD3.load(tmp_path / "m.zip", env="Hopper-v5", aux_coef=10.0)
    assert loaded.aux is False and loaded.aux_coef == 0.0


def test_load_refuses_n_step_and_applies_exploration_noise(tmp_path):
    _tiny(ProDVITD3).learn(60).save(tmp_path / "m.zip")
    with pytest.raises(ValueError, match="n-step returns are not supported"):
        ProDVITD3.load(tmp_path / "m.zip", env="Hopper-v5", replay_buffer_class=NStepReplayBuffer)
    loaded = ProDVITD3.load(tmp_path / "m.zip", env="Hopper-v5", exploration_noise=0.3)
    np.testing.assert_allclose(loaded.action_noise.sigma, 0.3)


def test_an_nstep_buffer_class_alone_is_refused():
    with pytest.raises(ValueError, match="n-step returns are not supported"):
        _tiny(ProDVITD3, replay_buffer_class=NStepReplayBuffer)


@pytest.mark.parametrize("cls", ALGOS)
def test_models_load_across_float32_and_float64_observation_spaces(cls, tmp_path):
    _tiny(cls, env=_raw_float64_env()).learn(60).save(tmp_path / "f64.zip")
    on_f32 = cls.load(tmp_path / "f64.zip", env="Hopper-v5")  # float64-trained into today's float32 env
    assert on_f32.observation_space.dtype == np.float32
    on_f32.learn(30, reset_num_timesteps=False)
    _tiny(cls).learn(60).save(tmp_path / "f32.zip")
    on_f64 = cls.load(tmp_path / "f32.zip", env=_raw_float64_env())
    on_f64.learn(30, reset_num_timesteps=False)
    on_f64.set_env(make_env("Hopper-v5"))
    with pytest.raises(ValueError, match="Observation spaces do not match"):  # a real mismatch still fails
        cls.load(tmp_path / "f32.zip", env="Walker2d-v5")


def test_a_net_arch_list_warns_that_it_sizes_the_actor_only():
    with pytest.warns(UserWarning, match="sizes the actor only"):
        model = _tiny(ProDVITD3, policy_kwargs=dict(TINY, net_arch=[24, 24]))
    assert model.critic.encoder is not None


def test_predict_without_an_env_warns_once(tmp_path):
    _tiny(ProDVISAC).learn(60).save(tmp_path / "m.zip")
    loaded = ProDVISAC.load(tmp_path / "m.zip")
    with pytest.warns(UserWarning, match="loaded without an env"):
        loaded.predict(np.zeros(11, np.float32))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        loaded.predict(np.zeros(11, np.float32))


@pytest.mark.parametrize("cls", [DeepTD3, DeepSAC])
def test_deep_agents_build_and_load_env_ids_with_make_env(cls, tmp_path):
    model = cls("MlpPolicy", "Hopper-v5", learning_starts=50, batch_size=32, seed=0, buffer_size=500)
    assert find_normmethod(model.env) is None and model.replay_buffer.observations.dtype == np.float32
    model.learn(60).save(tmp_path / "m.zip")
    loaded = cls.load(tmp_path / "m.zip", env="Hopper-v5")
    assert find_normmethod(loaded.env) is None and loaded.observation_space.dtype == np.float32


def test_make_env_casts_raw_and_terminal_observations_to_float32():
    env = make_env("Hopper-v5", normalize=False, seed=0)
    assert env.reset().dtype == np.float32
    for _ in range(500):
        obs, _, done, infos = env.step(np.ones((1, 3), np.float32))
        assert obs.dtype == np.float32
        if done[0]:
            assert infos[0]["terminal_observation"].dtype == np.float32
            break
    else:
        pytest.fail("a Hopper episode under full torque should end within 500 steps")
