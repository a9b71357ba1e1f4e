"""ProDVITD3 / ProDVISAC behaviour: target sync cadence, aux on/off, save/load, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_prodvi import ProDVISAC, ProDVITD3, make_env
from sb3_prodvi.common.critic import encoder_critic_loss
from sb3_prodvi.common.normalize import find_normmethod
from tests.conftest import TINY

ALGOS = [ProDVITD3, ProDVISAC]


def small_model(cls, env_id="Pendulum-v1", steps=150, **kwargs):
    env = make_env(env_id, seed=0)
    kwargs.setdefault("policy_kwargs", dict(TINY))
    model = cls("MlpPolicy", env, learning_starts=100, buffer_size=2000, batch_size=32, seed=0, **kwargs)
    model.learn(steps)
    return model


def params_equal(a: th.nn.Module, b: th.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return all(th.equal(sa[k], sb[k]) for k in sa)


def test_paper_defaults():
    model = ProDVITD3("MlpPolicy", make_env("Hopper-v5"), buffer_size=100)
    assert (model.learning_starts, model.batch_size, model.gamma) == (25_000, 256, 0.99)
    assert (model.policy_delay, model.target_policy_noise, model.target_noise_clip) == (2, 0.2, 0.5)
    assert model.target_update_interval == 250 and model.aux_coef == 10.0
    np.testing.assert_allclose(model.action_noise.sigma, 0.1)
    assert type(model.replay_buffer).__name__ == "LAPReplayBuffer"
    assert ProDVITD3("MlpPolicy", make_env("Hopper-v5"), buffer_size=100, aux=False).aux_coef == 0.0
    sac = ProDVISAC("MlpPolicy", make_env("Hopper-v5"), buffer_size=100)
    assert sac.action_noise is None and sac.target_update_interval == 250 and sac.log_ent_coef is not None


@pytest.mark.parametrize("cls", ALGOS)
def test_hard_target_sync_every_interval(cls):
    model = small_model(cls, target_update_interval=5)
    if model.n_updates % 5:  # up to the next copy: the count runs on from learn()
        model.train(gradient_steps=5 - model.n_updates % 5, batch_size=32)
    assert model.n_updates % 5 == 0 and params_equal(model.critic, model.critic_target)
    model.train(gradient_steps=4, batch_size=32)
    assert not params_equal(model.critic, model.critic_target)
    model.train(gradient_steps=1, batch_size=32)  # the 5th update copies
    assert params_equal(model.critic, model.critic_target)
    if cls is ProDVITD3:
        assert params_equal(model.actor, model.actor_target)
    model.train(gradient_steps=1, batch_size=32)
    assert not params_equal(model.critic, model.critic_target)


@pytest.mark.parametrize("cls", ALGOS)
def test_aux_loss_enters_the_critic_loss(cls):
    model = small_model(cls)
    data = model.replay_buffer.sample(64, env=model.get_vec_normalize_env())
    model.critic.set_training_mode(False)
    target = th.zeros(64, 1)
    with_aux = encoder_critic_loss(model.critic, data, target, aux_coef=10.0)
    without = encoder_critic_loss(model.critic, data, target, aux_coef=0.0)
    assert with_aux.aux > 0 and without.aux == 0
    th.testing.assert_close(with_aux.total, without.total + 10.0 * with_aux.aux)
    th.testing.assert_close(with_aux.value, without.value)


@pytest.mark.parametrize("cls", ALGOS)
def test_without_aux_the_decoder_is_not_trained(cls):
    model = small_model(cls, aux=False)
    before = {k: v.clone() for k, v in model.critic.decoder.state_dict().items()}
    encoder_before = {k: v.clone() for k, v in model.critic.encoder.state_dict().items()}
    model.train(gradient_steps=3, batch_size=32)
    assert all(th.equal(before[k], v) for k, v in model.critic.decoder.state_dict().items())
    assert not all(th.equal(encoder_before[k], v) for k, v in model.critic.encoder.state_dict().items())


@pytest.mark.parametrize("cls", ALGOS)
def test_priorities_follow_td_errors(cls):
    model = small_model(cls)
    buf = model.replay_buffer
    model.train(gradient_steps=1, batch_size=32)
    leaves = buf.last_sampled_leaves
    p = buf.tree.get(leaves)
    assert np.all(p >= 1.0) and buf.max_priority >= p.max() - 1e-9


@pytest.mark.parametrize("cls", ALGOS)
def test_save_load_is_exact(cls, tmp_path):
    model = small_model(cls, steps=250)
    path = tmp_path / "model.zip"
    model.save(path)
    env2 = make_env("Pendulum-v1", seed=5)
    loaded = cls.load(path, env=env2)
    src, dst = find_normmethod(model.env), find_normmethod(env2)
    np.testing.assert_array_equal(src.obs_rms.mean, dst.obs_rms.mean)
    np.testing.assert_array_equal(src.obs_rms.var, dst.obs_rms.var)
    assert dst.stats.n_accepted == src.stats.n_accepted and len(dst.stats.queue) == len(src.stats.queue)
    for name in ("critic", "critic_target", "actor"):
        assert params_equal(getattr(model, name), getattr(loaded, name)), name
    assert str(model.critic.optimizer.state_dict()) == str(loaded.critic.optimizer.state_dict())
    raw = np.random.default_rng(0).normal(size=(16, 3)).astype(np.float32)
    a1, _ = model.predict(src.normalize_obs(raw), deterministic=True)
    a2, _ = loaded.predict(dst.normalize_obs(raw), deterministic=True)
    np.testing.assert_array_equal(a1, a2)
    assert (loaded.aux_coef, loaded.target_update_interval) == (model.aux_coef, model.target_update_interval)
    before = loaded.n_updates
    loaded.learn(20, reset_num_timesteps=False)  # training continues after loading
    assert loaded.n_updates == before + 20


@pytest.mark.parametrize("cls", ALGOS)
def test_replay_buffer_priorities_survive_save_and_load(cls, tmp_path):
    model = small_model(cls, steps=200)
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    other = cls("MlpPolicy", make_env("Pendulum-v1"), buffer_size=2000, policy_kwargs=dict(TINY))
    other.load_replay_buffer(tmp_path / "buffer.pkl")
    np.testing.assert_array_equal(other.replay_buffer.priorities(), model.replay_buffer.priorities())
    assert other.replay_buffer.max_priority == model.replay_buffer.max_priority


def test_load_with_mismatched_env_is_a_value_error(tmp_path):
    model = small_model(ProDVITD3)
    model.save(tmp_path / "m.zip")
    with pytest.raises(ValueError, match="Observation spaces do not match"):
        ProDVITD3.load(tmp_path / "m.zip", env=make_env("Hopper-v5"))
    with pytest.raises(ValueError, match="supports flat Box"):
        ProDVITD3.load(tmp_path / "m.zip", env=DummyVecEnv([lambda: gym.make("CartPole-v1")]))


@pytest.mark.parametrize("cls", ALGOS)
@pytest.mark.parametrize(
    "make",
    [
        lambda: gym.make("CartPole-v1"),  # discrete actions
        lambda: gym.make("FrozenLake-v1"),  # discrete observations
        lambda: gym.wrappers.TransformObservation(
            gym.make("Pendulum-v1"), lambda o: {"x": o}, gym.spaces.Dict({"x": gym.make("Pendulum-v1").observation_space})
        ),
        lambda: gym.wrappers.TransformObservation(
            gym.make("Pendulum-v1"),
            lambda o: np.zeros((8, 8, 3), np.uint8),
            gym.spaces.Box(0, 255, (8, 8, 3), np.uint8),
        ),
    ],
    ids=["discrete-action", "discrete-obs", "dict-obs", "image-obs"],
)
def test_unsupported_envs_raise_value_error(cls, make):
    with pytest.raises(ValueError, match="supports"):
        cls("MlpPolicy", DummyVecEnv([make]))


def test_bad_arguments_raise_value_error():
    env = make_env("Pendulum-v1")
    with pytest.raises(ValueError, match="aux_coef"):
        ProDVITD3("MlpPolicy", env, aux_coef=-1.0)
    with pytest.raises(ValueError, match="n_critics"):
        ProDVITD3("MlpPolicy", env, policy_kwargs=dict(n_critics=3))
    with pytest.raises(ValueError, match="target_update_interval"):
        ProDVISAC("MlpPolicy", env, target_update_interval=0)
    with pytest.raises(ValueError, match="supports"):
        ProDVITD3("MlpPolicy", "CartPole-v1")


@pytest.mark.parametrize("cls", ALGOS)
def test_env_id_gets_normmethod_and_raw_env_warns(cls):
    model = cls("MlpPolicy", "Pendulum-v1", buffer_size=100, policy_kwargs=dict(TINY))
    assert find_normmethod(model.env) is not None and model.get_vec_normalize_env() is find_normmethod(model.env)
    with pytest.warns(UserWarning, match="NormMethodVecEnv"):
        cls("MlpPolicy", DummyVecEnv([lambda: gym.make("Pendulum-v1")]), buffer_size=100, policy_kwargs=dict(TINY))


class HugeTerminalObservation(gym.Wrapper):
    """Pendulum cut to 50-step episodes whose last observation is ~1e4: far outside +-10 sigma."""

    def __init__(self):
        super().__init__(gym.wrappers.TimeLimit(gym.make("Pendulum-v1").unwrapped, 50))
        self.terminal_obs: list[np.ndarray] = []

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            obs = (obs * 1e4).astype(np.float32)
            self.terminal_obs.append(obs)
        return obs, reward, terminated, truncated, info


@pytest.mark.parametrize("cls", ALGOS)
def test_replay_buffer_stores_the_exact_raw_terminal_observation(cls):
    from stable_baselines3.common.monitor import Monitor

    from sb3_prodvi.common.normalize import NormMethodVecEnv

    wrapped = HugeTerminalObservation()
    env = NormMethodVecEnv(DummyVecEnv([lambda: Monitor(wrapped)]), queue_size=5)
    model = cls("MlpPolicy", env, learning_starts=60, buffer_size=1000, batch_size=16, policy_kwargs=dict(TINY), seed=0)
    model.learn(300)
    buf = model.replay_buffer
    ends = np.flatnonzero(buf.timeouts[: buf.pos, 0])
    assert len(ends) == len(wrapped.terminal_obs) == 6
    for row, raw in zip(ends, wrapped.terminal_obs, strict=True):
        np.testing.assert_array_equal(buf.next_observations[row, 0], raw)  # not mu + 10 sigma


def test_set_env_after_save_keeps_the_live_statistics(tmp_path):
    model = small_model(ProDVITD3, steps=250)
    model.save(tmp_path / "m.zip")
    model.learn(450, reset_num_timesteps=False)  # more episodes after the save
    live = find_normmethod(model.env).get_statistics()
    assert model.normalizer_statistics is None
    new_env = make_env("Pendulum-v1", seed=9)
    model.set_env(new_env)
    assert find_normmethod(new_env).stats.n_accepted == 0  # no stale snapshot pushed into it
    assert live["n_accepted"] > 1


def test_partial_optimizer_kwargs_keep_the_paper_weight_decay():
    model = ProDVITD3(
        "MlpPolicy", make_env("Pendulum-v1"), buffer_size=100, policy_kwargs=dict(TINY, optimizer_kwargs={"eps": 1e-5})
    )
    assert model.critic.optimizer.defaults["weight_decay"] == 1e-4 and model.critic.optimizer.defaults["eps"] == 1e-5


def _trained_critic(cls, **kwargs) -> list[th.Tensor]:
    model = small_model(cls, steps=110, **kwargs)
    return [p.detach().clone() for p in model.critic.parameters()]


@pytest.mark.parametrize("cls", ALGOS)
def test_the_value_update_uses_the_models_huber_delta_and_grad_clip_norm(cls):
    """Each setting the constructor takes reaches the update: the same seed with another value
    trains other critic weights (a setting read from hyperparams inside the update would not)."""
    paper = _trained_critic(cls)
    for other in (dict(huber_delta=1e-3), dict(grad_clip_norm=1e-4)):
        assert any(not th.equal(a, b) for a, b in zip(paper, _trained_critic(cls, **other), strict=True)), other
    with pytest.raises(ValueError, match="huber_delta and grad_clip_norm must be > 0"):
        small_model(cls, steps=0, huber_delta=0.0)


def _rewrite_saved_data(path, edit) -> None:
    """Rewrite the ``data`` entry of a saved zip (as an older version of the package wrote it)."""
    import zipfile

    from stable_baselines3.common.save_util import data_to_json, json_to_data

    with zipfile.ZipFile(path) as archive:
        files = {name: archive.read(name) for name in archive.namelist()}
    data = json_to_data(files["data"].decode())
    edit(data)
    files["data"] = data_to_json(data).encode()
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in files.items():
            archive.writestr(name, content)


def test_settings_are_saved_and_a_zip_of_older_code_loads_with_what_it_ran(tmp_path):
    model = small_model(ProDVITD3, huber_delta=3.0, grad_clip_norm=7.0)
    model.save(tmp_path / "new.zip")
    loaded = ProDVITD3.load(tmp_path / "new.zip", env="Pendulum-v1")
    assert (loaded.huber_delta, loaded.grad_clip_norm) == (3.0, 7.0)
    assert loaded.get_vec_normalize_env().settings == model.get_vec_normalize_env().settings

    def as_before_issue_16(data):
        del data["huber_delta"], data["grad_clip_norm"], data["settings"]  # (settings: recorded since issue 34)
        stats = data["normalizer_statistics"]
        del stats["settings"]
        stats["clip_obs"] = 7.0
        data["prior_info"] = {
            "env_id": "Pendulum-v1",
            "k": 1,
            "kwargs": {"alpha": 0.5, "n_synthetic": 10},
            "report": {"alpha": 0.5, "n_used": 10},
        }

    _rewrite_saved_data(tmp_path / "new.zip", as_before_issue_16)
    old = ProDVITD3.load(tmp_path / "new.zip", env="Pendulum-v1")
    assert (old.huber_delta, old.grad_clip_norm) == (1.0, 20.0)  # what the code of then trained with
    norm = old.get_vec_normalize_env()
    assert norm.clip_obs == 7.0 and (norm.settings.clip_obs, norm.settings.iqr_factor) == (7.0, 1.5)
    assert old.prior_info["kwargs"]["alpha"] == 0.5  # loads as saved
    old.learn(20, reset_num_timesteps=False)


def test_a_zip_saved_with_laps_old_alpha_loads_with_it_as_the_exponent(tmp_path):
    """Before the rename, ``replay_buffer_kwargs=dict(alpha=...)`` set LAP's exponent; SB3 saved it with the model."""
    from sb3_prodvi.common.buffers import LAPReplayBuffer

    model = ProDVITD3(
        "MlpPolicy",
        make_env("Pendulum-v1"),
        learning_starts=10,
        buffer_size=100,
        replay_buffer_kwargs=dict(priority_exponent=0.6),
        policy_kwargs=dict(hidden_dim=16, z_dim=16),
    )
    model.save(tmp_path / "old")
    _rewrite_saved_data(tmp_path / "old.zip", lambda data: data.update(replay_buffer_kwargs={"alpha": 0.6}))
    loaded = ProDVITD3.load(tmp_path / "old.zip", env=make_env("Pendulum-v1"))
    assert isinstance(loaded.replay_buffer, LAPReplayBuffer) and loaded.replay_buffer.priority_exponent == 0.6
    assert loaded.replay_buffer_kwargs == {"priority_exponent": 0.6}
    with pytest.raises(TypeError, match="'alpha' is now 'priority_exponent'"):
        ProDVITD3(
            "MlpPolicy",
            make_env("Pendulum-v1"),
            buffer_size=100,
            replay_buffer_kwargs=dict(alpha=0.6),
            policy_kwargs=dict(hidden_dim=16, z_dim=16),
        )
