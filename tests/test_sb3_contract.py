"""SB3's off-policy contract, for the four algorithms: what SB3's own tests check of TD3 / SAC.

Modelled on SB3's tests (``test_run``, ``test_save_load``, ``test_predict``, ``test_callbacks``,
``test_train_eval_mode``, ``test_tensorboard``): every keyword of SB3's constructor is accepted
(honoured, or refused with a "... supports ..." ``ValueError``), and a model saves, loads,
predicts, runs callbacks, switches train/eval mode and logs to tensorboard under its own name.
"""

from __future__ import annotations

import inspect
import re
import warnings

import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.callbacks import (
    BaseCallback,
    CallbackList,
    CheckpointCallback,
    EvalCallback,
    EveryNTimesteps,
    StopTrainingOnMaxEpisodes,
)
from stable_baselines3.common.noise import ActionNoise

from sb3_prodvi import DeepSAC, DeepTD3, ProDVISAC, ProDVITD3, make_env

ALGOS = [ProDVITD3, ProDVISAC, DeepTD3, DeepSAC]
SB3_OF = {ProDVITD3: TD3, ProDVISAC: SAC, DeepTD3: TD3, DeepSAC: SAC}
# the only warnings an SB3 default may raise: ProDVI's documented differences from SB3
ALLOWED_WARNINGS = re.compile(r"tau=.* is ignored|target_update_interval=1 hard-copies")
# keywords whose value SB3 stores as an attribute of the same name, unchanged
PLAIN_ATTRIBUTES = {
    "learning_rate",
    "buffer_size",
    "learning_starts",
    "batch_size",
    "gamma",
    "gradient_steps",
    "optimize_memory_usage",
    "policy_delay",
    "target_policy_noise",
    "target_noise_clip",
    "ent_coef",
    "use_sde",
    "sde_sample_freq",
    "use_sde_at_warmup",
    "tensorboard_log",
    "verbose",
    "seed",
}


def is_deep(cls) -> bool:
    return cls in (DeepTD3, DeepSAC)


def env_for(cls, seed: int = 0, training: bool = True):
    """Pendulum as each algorithm expects it: NormMethod-normalised for ProDVI, raw for Deep."""
    if is_deep(cls):
        return make_env("Pendulum-v1", seed=seed, normalize=False)
    return make_env("Pendulum-v1", seed=seed, training=training)


def tiny(cls, env=None, **kwargs):
    """A tiny model; ``kwargs`` win over these test sizes."""
    settings = dict(
        learning_starts=100,
        buffer_size=2000,
        batch_size=32,
        seed=0,
        policy_kwargs=dict(hidden_dim=16) if is_deep(cls) else dict(hidden_dim=16, z_dim=16),
    )
    settings.update(kwargs)
    return cls("MlpPolicy", env_for(cls) if env is None else env, **settings)


def sb3_keywords(cls) -> list[tuple[str, object]]:
    params = inspect.signature(SB3_OF[cls].__init__).parameters.values()
    return [(p.name, p.default) for p in params if p.name not in ("self", "policy", "env", "_init_setup_model")]


CASES = [pytest.param(cls, name, default, id=f"{cls.__name__}-{name}") for cls in ALGOS for name, default in sb3_keywords(cls)]


@pytest.mark.parametrize("cls", ALGOS)
def test_signature_covers_sb3(cls):
    ours = inspect.signature(cls.__init__).parameters
    takes_kwargs = any(p.kind is p.VAR_KEYWORD for p in ours.values())
    missing = [name for name, _ in sb3_keywords(cls) if name not in ours]
    assert takes_kwargs or not missing, f"{cls.__name__} lacks SB3 keywords {missing}"


@pytest.mark.parametrize("cls", ALGOS)
def test_load_takes_sb3s_arguments_in_sb3s_order(cls, tmp_path):
    """``load(path, env, device, custom_objects, ...)`` positionally, as SB3's (issue 34: the mixins took
    only ``path, env`` before ``**kwargs``, so a positional device was a TypeError)."""
    sb3 = [name for name in inspect.signature(SB3_OF[cls].load).parameters if name != "kwargs"]
    assert list(inspect.signature(cls.load).parameters)[: len(sb3)] == sb3
    tiny(cls).save(tmp_path / "m.zip")
    loaded = cls.load(tmp_path / "m.zip", env_for(cls), "cpu", {"learning_rate": 0.123})
    assert loaded.device.type == "cpu" and loaded.learning_rate == 0.123


@pytest.mark.parametrize(("cls", "name", "default"), CASES)
def test_every_sb3_keyword_accepted_with_its_sb3_default(cls, name, default):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = tiny(cls, **{name: default})
    # ResourceWarnings come from the garbage collector (files other tests left open), not from this call
    unexpected = [
        str(w.message)
        for w in caught
        if not issubclass(w.category, ResourceWarning) and not ALLOWED_WARNINGS.search(str(w.message))
    ]
    assert not unexpected, unexpected
    if name in PLAIN_ATTRIBUTES:
        assert getattr(model, name) == default, f"{name}={default!r} not honoured"


@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC])
def test_memory_optimised_buffer_is_refused_clearly(cls, tmp_path):
    with pytest.raises(ValueError, match="ProDVI supports optimize_memory_usage=False"):
        tiny(cls, optimize_memory_usage=True)
    tiny(cls).save(tmp_path / "m.zip")
    with pytest.raises(ValueError, match="ProDVI supports optimize_memory_usage=False"):
        cls.load(tmp_path / "m.zip", env=env_for(cls), optimize_memory_usage=True)


@pytest.mark.parametrize("cls", [DeepTD3, DeepSAC])
def test_deep_agents_honour_the_memory_optimised_buffer(cls):
    # SB3's own rule: that buffer cannot tell time limits apart, so timeouts must be off
    model = tiny(cls, optimize_memory_usage=True, replay_buffer_kwargs=dict(handle_timeout_termination=False))
    model.learn(250)
    assert model.replay_buffer.optimize_memory_usage and getattr(model.replay_buffer, "next_observations", None) is None


class CountingNoise(ActionNoise):
    """Zero noise that counts how often the algorithm draws it."""

    def __init__(self):
        super().__init__()
        self.calls = 0

    def __call__(self) -> np.ndarray:
        self.calls += 1
        return np.zeros(1)


@pytest.mark.parametrize("cls", ALGOS)
def test_action_noise_is_used_after_warmup(cls):
    noise = CountingNoise()
    model = tiny(cls, action_noise=noise)
    assert model.action_noise is noise
    model.learn(150)
    assert noise.calls == 50  # none during the 100 pure-uniform warm-up steps, one per step after


def test_prodvi_sac_honours_gsde():
    model = tiny(ProDVISAC, use_sde=True, sde_sample_freq=4, use_sde_at_warmup=True)
    assert model.actor.use_sde
    model.learn(150)
    obs = np.zeros((1, 3), dtype=np.float32)
    # gSDE: the exploration noise is a matrix held fixed between resets
    np.testing.assert_array_equal(model.predict(obs)[0], model.predict(obs)[0])
    model.actor.reset_noise()
    first = model.predict(obs)[0]
    model.actor.reset_noise()
    assert not np.array_equal(first, model.predict(obs)[0])


@pytest.mark.parametrize("cls", ALGOS)
def test_save_load_predict_and_continue(cls, tmp_path):
    env = env_for(cls)
    model = tiny(cls, env)
    model.learn(200)
    obs = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")

    loaded = cls.load(tmp_path / "model.zip", env=env)
    assert loaded.num_timesteps == 200
    for a, b in zip(model.policy.state_dict().values(), loaded.policy.state_dict().values(), strict=True):
        assert th.equal(a, b)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    assert loaded.replay_buffer.size() == model.replay_buffer.size() == 200
    loaded.learn(100, reset_num_timesteps=False)
    assert loaded.num_timesteps == 300


@pytest.mark.parametrize("cls", ALGOS)
def test_predict_shapes_and_determinism(cls):
    env = env_for(cls)
    model = tiny(cls, env)
    single, state = model.predict(np.zeros(3, dtype=np.float32), deterministic=True)
    assert single.shape == (1,) and state is None
    batch = np.random.default_rng(1).normal(size=(7, 3)).astype(np.float32)
    actions, _ = model.predict(batch, deterministic=True)
    assert actions.shape == (7, 1) and np.all(np.abs(actions) <= 2.0)  # Pendulum's torque bounds
    np.testing.assert_array_equal(actions, model.predict(batch, deterministic=True)[0])
    assert model.predict(env.reset())[0].shape == (1, 1)


class StepCounter(BaseCallback):
    def __init__(self):
        super().__init__()
        self.steps = self.rollout_ends = 0
        self.started = self.ended = False

    def _on_training_start(self) -> None:
        self.started = True

    def _on_step(self) -> bool:
        self.steps += 1
        return True

    def _on_rollout_end(self) -> None:
        self.rollout_ends += 1

    def _on_training_end(self) -> None:
        self.ended = True


@pytest.mark.parametrize("cls", ALGOS)
def test_callbacks(cls, tmp_path):
    counter = StepCounter()
    callbacks = CallbackList(
        [
            counter,
            CheckpointCallback(save_freq=100, save_path=str(tmp_path / "ckpt")),
            EvalCallback(
                env_for(cls, seed=1, training=False),
                eval_freq=150,
                n_eval_episodes=1,
                log_path=str(tmp_path),
                best_model_save_path=str(tmp_path),
            ),
            EveryNTimesteps(n_steps=50, callback=CheckpointCallback(save_freq=1, save_path=str(tmp_path / "every"))),
            StopTrainingOnMaxEpisodes(max_episodes=1),  # Pendulum's episodes last 200 steps
        ]
    )
    model = tiny(cls)
    model.learn(1000, callback=callbacks)
    assert model.num_timesteps == 200
    # one rollout per step (train_freq=1); the stopped one at step 200 ends without on_rollout_end
    assert counter.started and counter.ended and counter.steps == 200 and counter.rollout_ends == 199
    assert sorted(p.name for p in (tmp_path / "ckpt").iterdir()) == ["rl_model_100_steps.zip", "rl_model_200_steps.zip"]
    assert len(list((tmp_path / "every").iterdir())) == 4
    assert list(np.load(tmp_path / "evaluations.npz")["timesteps"]) == [150]
    assert cls.load(tmp_path / "best_model.zip").num_timesteps == 150


@pytest.mark.parametrize("cls", ALGOS)
def test_train_and_eval_mode(cls):
    model = tiny(cls)
    model.learn(150)
    targets = [model.critic_target] + ([model.actor_target] if hasattr(model, "actor_target") else [])
    model.policy.set_training_mode(True)
    model.predict(np.zeros(3, dtype=np.float32))
    assert not model.actor.training and not model.critic.training  # predict runs in eval mode
    model.train(gradient_steps=2, batch_size=32)
    assert model.actor.training and model.critic.training
    assert not any(t.training for t in targets)  # targets never train (no spectral-norm power iteration)


@pytest.mark.parametrize("cls", ALGOS)
def test_tensorboard_logs_under_its_own_name(cls, tmp_path):
    model = tiny(cls, tensorboard_log=str(tmp_path))
    model.learn(150, log_interval=1)
    model.learn(150, log_interval=1)
    model.learn(150, tb_log_name="custom", log_interval=1)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"{cls.__name__}_1", f"{cls.__name__}_2", "custom_1"])
    assert list((tmp_path / f"{cls.__name__}_1").glob("events.out.tfevents*"))
