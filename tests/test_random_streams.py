"""Each model owns its random streams (issue 17, item 4; sb3_prodvi/common/streams.py).

The TD3 family (ProDVITD3, DeepTD3) draws nothing from the process-wide streams while it trains:
two same-seed models trained alternately each equal a solo run, a stray global draw between
construction and ``learn()`` changes nothing, and ``save``/``load`` (model zip + replay buffer)
continues the streams. SAC samples its actions through ``torch.distributions`` on torch's global
generator: for ProDVISAC / DeepSAC only numpy and Python draws are tested to change nothing.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch as th

from sb3_prodvi import ProDVISAC, ProDVITD3, make_env
from sb3_prodvi.deep import DeepSAC, DeepTD3

TD3_FAMILY = [ProDVITD3, DeepTD3]
SAC_FAMILY = [ProDVISAC, DeepSAC]
CHUNK, CHUNKS = 60, 4  # 240 steps, updates from step 50


def _model(cls, env_id: str = "Pendulum-v1", seed: int = 3):
    deep = cls in (DeepTD3, DeepSAC)
    env = make_env(env_id, seed=seed, normalize=not deep)
    return cls(
        "MlpPolicy",
        env,
        learning_starts=50,
        buffer_size=1000,
        batch_size=32,
        seed=seed,
        device="cpu",
        policy_kwargs=dict(hidden_dim=16),
    )


def _learn(model, steps: int) -> None:
    model.learn(steps, reset_num_timesteps=model.num_timesteps == 0)


def _weights(model) -> dict[str, th.Tensor]:
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


def _assert_same(a: dict[str, th.Tensor], b: dict[str, th.Tensor]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert th.equal(a[k], b[k]), f"{k} differs"


def _stray_draws(torch_too: bool = True) -> None:
    np.random.rand()
    random.random()
    if torch_too:
        th.rand(1)


def _solo(cls, env_id: str = "Pendulum-v1") -> dict[str, th.Tensor]:
    model = _model(cls, env_id)
    for _ in range(CHUNKS):
        _learn(model, CHUNK)
    return _weights(model)


@pytest.mark.parametrize("cls", TD3_FAMILY, ids=["prodvi_td3", "deep_td3"])
def test_two_same_seed_models_trained_alternately_each_equal_a_solo_run(cls):
    solo = _solo(cls)
    a, b = _model(cls), _model(cls)
    for _ in range(CHUNKS):  # each chunk of one model runs between two chunks of the other
        _learn(a, CHUNK)
        _learn(b, CHUNK)
    _assert_same(_weights(a), solo)
    _assert_same(_weights(b), solo)


@pytest.mark.parametrize("cls", TD3_FAMILY, ids=["prodvi_td3", "deep_td3"])
def test_a_stray_global_draw_before_learn_changes_nothing(cls):
    clean = _model(cls)
    _learn(clean, CHUNK * CHUNKS)
    stray = _model(cls)
    _stray_draws()
    _learn(stray, CHUNK * CHUNKS)
    _assert_same(_weights(stray), _weights(clean))


def test_hopper_td3_with_stray_draws_between_chunks_equals_a_solo_run():
    solo = _solo(ProDVITD3, "Hopper-v5")
    model = _model(ProDVITD3, "Hopper-v5")
    for _ in range(CHUNKS):
        _stray_draws()
        _learn(model, CHUNK)
    _assert_same(_weights(model), solo)


@pytest.mark.parametrize("cls", SAC_FAMILY, ids=["prodvi_sac", "deep_sac"])
def test_sac_replay_sampling_ignores_stray_numpy_and_python_draws(cls):
    # torch's global generator stays shared: SAC's action sampling (torch.distributions) uses it
    th.manual_seed(11)
    clean = _model(cls)
    th.manual_seed(11)  # SB3 seeds torch at construction; the same state for both runs below
    _learn(clean, CHUNK * CHUNKS)
    th.manual_seed(11)
    stray = _model(cls)
    _stray_draws(torch_too=False)
    th.manual_seed(11)
    _learn(stray, CHUNK * CHUNKS)
    _assert_same(_weights(stray), _weights(clean))


@pytest.mark.parametrize("cls", [*TD3_FAMILY, ProDVISAC], ids=["prodvi_td3", "deep_td3", "prodvi_sac"])
def test_save_and_load_continue_the_streams(cls, tmp_path):
    import pickle

    import cloudpickle

    from sb3_prodvi.experiments.run.state import capture_vec_env, restore_vec_env

    first = _model(cls)
    _learn(first, 2 * CHUNK)
    first.save(tmp_path / "m.zip")
    first.save_replay_buffer(tmp_path / "b.pkl")
    env_state = cloudpickle.dumps(capture_vec_env(first.env))  # a copy, as a checkpoint writes it
    torch_state = th.get_rng_state()
    _learn(first, 2 * CHUNK)

    deep = cls is DeepTD3
    loaded = cls.load(tmp_path / "m.zip", env=make_env("Pendulum-v1", normalize=not deep), device="cpu", force_reset=False)
    loaded.load_replay_buffer(tmp_path / "b.pkl")
    restore_vec_env(loaded.env, pickle.loads(env_state))
    th.set_rng_state(torch_state)  # SAC's action sampling; unused by TD3 (load reseeds it anyway)
    _learn(loaded, 2 * CHUNK)
    _assert_same(_weights(loaded), _weights(first))
    assert loaded.replay_buffer.rng is loaded.random_streams.replay


@pytest.mark.filterwarnings("ignore:learning_starts=")
def test_warmup_actions_continue_across_save_and_load(tmp_path):
    model = _model(ProDVITD3)
    _learn(model, 20)  # inside the 50 warm-up steps
    model.save(tmp_path / "m.zip")
    loaded = ProDVITD3.load(tmp_path / "m.zip", env="Pendulum-v1", device="cpu")
    np.testing.assert_array_equal(
        [loaded.action_space.sample() for _ in range(5)], [model.action_space.sample() for _ in range(5)]
    )


def test_the_run_state_holds_the_model_streams():
    from sb3_prodvi.experiments.run.state import capture_rng, restore_rng

    model = _model(ProDVITD3)
    _learn(model, CHUNK)
    state = capture_rng(model)
    _learn(model, CHUNK)
    after = _weights(model)
    twin = _model(ProDVITD3)
    _learn(twin, CHUNK)
    twin.random_streams.replay.random(7)  # the twin's streams move on; the run state puts them back
    th.randn(3, generator=twin.random_streams.target_noise)
    restore_rng(state, twin)
    _learn(twin, CHUNK)
    _assert_same(_weights(twin), after)


def test_streams_are_independent_and_follow_the_seed():
    a, b, c = _model(ProDVITD3, seed=3), _model(ProDVITD3, seed=3), _model(ProDVITD3, seed=4)
    draws = [m.random_streams.replay.random(4) for m in (a, b, c)]
    np.testing.assert_array_equal(draws[0], draws[1])
    assert not np.array_equal(draws[0], draws[2])
    other = _model(ProDVITD3, seed=3)
    assert not np.array_equal(a.random_streams.exploration.random(4), other.random_streams.replay.random(4))
    assert a.action_noise.rng is a.random_streams.exploration and a.replay_buffer.rng is a.random_streams.replay
    a.set_random_seed(3)  # a fresh derivation: the streams start over
    np.testing.assert_array_equal(a.random_streams.replay.random(4), draws[1])
    assert a.replay_buffer.rng is a.random_streams.replay


def test_load_continues_the_streams_unless_given_a_seed(tmp_path):
    model = _model(ProDVITD3, seed=3)
    model.random_streams.replay.random(5)  # moved on from the seed's start
    model.save(tmp_path / "m.zip")
    kept = ProDVITD3.load(tmp_path / "m.zip", device="cpu")
    assert kept.random_streams.state()["replay"] == model.random_streams.state()["replay"]
    reseeded = ProDVITD3.load(tmp_path / "m.zip", device="cpu", seed=4)
    np.testing.assert_array_equal(
        reseeded.random_streams.replay.random(3), _model(ProDVITD3, seed=4).random_streams.replay.random(3)
    )
