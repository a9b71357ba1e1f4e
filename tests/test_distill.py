"""Prior distillation: synthetic data, pretraining, shrink-and-perturb, cache, ``prior=``, CLI.

Real sandbox workers and the real shipped Hopper prior; tiny networks and datasets.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
import torch as th

from sb3_prodvi import ProDVISAC, ProDVITD3, load_prior, make_env, pretrain_from_prior
from sb3_prodvi.common.networks import StateActionEncoder
from sb3_prodvi.distill import DistillConfig
from sb3_prodvi.distill.pretrain import (
    cache_key,
    distil_prior,
    fresh_modules,
    pretrain_state_action_modules,
    shrink_and_perturb,
    synthetic_loss,
)
from sb3_prodvi.distill.synthetic import SyntheticTransitions, scale_actions, synthetic_inputs
from sb3_prodvi.hyperparams import SANDBOX
from sb3_prodvi.sandbox import PriorRejected, PriorSandbox
from tests.conftest import TINY

OBS, ACT = 11, 3
N = 20_000

# vectorised: an affine map with very different scales, a constant and a heavy-tailed dimension
SCALED = """
import numpy as np

def do_simulation(observation, action):
    o = np.asarray(observation, dtype=np.float64)
    a = np.asarray(action, dtype=np.float64)
    nxt = 100.0 + 50.0 * o
    nxt[..., 1] = np.exp(3.0 * o[..., 1])
    nxt[..., 2] = 7.0
    nxt[..., 3] = 1e-3 * o[..., 3] + a[..., 0]
    return nxt
"""

# per sample only (float() of a row fails on a batch); fails where observation[0] > 2.5 (~0.6%)
FAILS_SOMETIMES = """
def do_simulation(observation, action):
    if float(observation[0]) > 2.5:
        raise ValueError("leg out of range")
    return [float(v) * 0.5 + float(action[0]) for v in observation]
"""


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def tiny_td3(env_id: str = "Hopper-v5", **kwargs):
    return ProDVITD3("MlpPolicy", make_env(env_id), seed=5, learning_starts=50, policy_kwargs=dict(TINY), **kwargs)


def test_synthetic_inputs_have_the_documented_distributions():
    low, high = np.array([-2.0, 0.0, 0.5]), np.array([1.0, 3.0, 0.6])
    obs, act = synthetic_inputs(0, 0, 50_000, OBS, low, high, obs_clip=10.0)
    assert obs.shape == (50_000, OBS) and act.shape == (50_000, 3)
    assert np.abs(obs).max() <= 10.0
    assert np.allclose(obs.mean(0), 0.0, atol=0.03) and np.allclose(obs.std(0), 1.0, atol=0.03)
    assert np.all(act >= low) and np.all(act <= high)
    assert np.allclose(act.mean(0), (low + high) / 2, atol=0.03 * (high - low))
    assert np.allclose(act.std(0), (high - low) / np.sqrt(12), rtol=0.03)
    scaled = scale_actions(act, low, high)  # what the encoder sees: SB3's [-1, 1] action scale
    assert scaled.min() >= -1.0 and scaled.max() <= 1.0
    assert np.allclose(scale_actions(np.stack([low, high]), low, high), [[-1.0] * 3, [1.0] * 3])
    clipped, _ = synthetic_inputs(0, 0, 50_000, OBS, low, high, obs_clip=1.5)
    assert clipped.max() == 1.5 and clipped.min() == -1.5  # clipped, not resampled


def test_blocks_are_deterministic_bounded_and_normalised():
    with PriorSandbox(SCALED, OBS, ACT, settings=dataclasses.replace(SANDBOX, sandbox_timeout_s=10)) as sb:
        assert sb.batched
        data = SyntheticTransitions(sb, 10_000, seed=3, action_low=-np.ones(3), action_high=np.ones(3), block_rows=4096)
        again = SyntheticTransitions(
            sb, 10_000, seed=3, action_low=-np.ones(3), action_high=np.ones(3), block_rows=4096, max_ram_bytes=0
        )  # regenerates every block
        other = SyntheticTransitions(sb, 10_000, seed=4, action_low=-np.ones(3), action_high=np.ones(3), block_rows=4096)
        assert data.in_memory and not again.in_memory
        assert data.n_blocks == 3 and [data.block_size(i) for i in range(3)] == [4096, 4096, 1808]
        for i in range(3):
            assert all(np.array_equal(x, y) for x, y in zip(data.inputs(i), again.inputs(i), strict=True))
        assert not np.array_equal(data.inputs(0)[0], other.inputs(0)[0])
        assert not np.array_equal(data.inputs(0)[0], data.inputs(1)[0])

        stats = data.fit_statistics()
        assert again.fit_statistics().mean.tolist() == stats.mean.tolist()
        raw = np.concatenate([data.raw_block(i)[2] for i in range(3)])
        np.testing.assert_allclose(stats.mean, raw.mean(0), rtol=1e-10, atol=1e-10)
        expected_std = raw.std(0)
        expected_std[2] = 1.0  # the constant dimension is divided by 1
        np.testing.assert_allclose(stats.std, expected_std, rtol=1e-10)
        assert stats.n_constant == 1 and stats.count == 10_000

        unclipped = (raw - stats.mean) / stats.std
        keep = np.ones(OBS, bool)
        keep[2] = False
        np.testing.assert_allclose(unclipped[:, keep].mean(0), 0.0, atol=1e-9)
        np.testing.assert_allclose(unclipped[:, keep].std(0), 1.0, rtol=1e-9)
        targets = np.concatenate([data.block(i)[2] for i in range(3)])
        assert targets.dtype == np.float32 and np.abs(targets).max() <= 10.0
        assert targets[:, 1].max() == 10.0  # the heavy tail is clipped
        assert np.all(targets[:, 2] == 0.0)
        for i in range(3):  # regenerated blocks equal the kept ones (kept targets: float32 storage)
            (o1, a1, t1), (o2, a2, t2) = data.block(i), again.block(i)
            assert np.array_equal(o1, o2) and np.array_equal(a1, a2)
            np.testing.assert_allclose(t1, t2, rtol=0, atol=1e-5)


def test_failed_samples_are_dropped_and_counted():
    with PriorSandbox(FAILS_SOMETIMES, OBS, ACT, settings=dataclasses.replace(SANDBOX, sandbox_timeout_s=20)) as sb:
        assert not sb.batched
        data = SyntheticTransitions(sb, 6000, seed=0, action_low=-np.ones(3), action_high=np.ones(3))
        data.fit_statistics()
        expected_failures = int((data.inputs(0)[0][:, 0] > 2.5).sum())
        assert expected_failures > 0
        assert data.n_failed == expected_failures and data.n_used == 6000 - expected_failures
        obs, act, target = data.block(0)
        assert len(obs) == len(act) == len(target) == data.n_used
        assert obs[:, 0].max() <= 2.5 and np.isfinite(target).all()
        assert any("leg out of range" in e for e in data.errors)


def test_a_prior_failing_too_often_is_rejected(cache):
    src = FAILS_SOMETIMES.replace("> 2.5", "> 0.0")  # half the inputs
    prior = load_prior("Hopper-v5")
    prior.source = src
    with pytest.raises(PriorRejected, match="failed on"):
        pretrain_from_prior(tiny_td3(), prior, n_synthetic=2000, epochs=1, progress=False)


def test_pretraining_lowers_the_loss_on_held_out_synthetic_data():
    prior = load_prior("Hopper-v5")
    encoder, decoder, report = pretrain_state_action_modules(
        prior, 64, 64, DistillConfig(n_synthetic=N, epochs=2), progress=False
    )
    assert report.n_used == N and report.n_failed == 0 and np.isfinite(report.final_loss)
    untrained_encoder, untrained_decoder = fresh_modules(OBS, ACT, 64, 64, seed=0)  # the start point
    with PriorSandbox(prior.source, OBS, ACT) as sb:
        held_out = SyntheticTransitions(sb, 4096, seed=12345, action_low=prior.action_low, action_high=prior.action_high)
        held_out.fit_statistics()
        obs, act, target = held_out.block(0)
    trained = synthetic_loss(encoder, decoder, obs, act, target)
    untrained = synthetic_loss(untrained_encoder, untrained_decoder, obs, act, target)
    assert trained < 0.8 * untrained, (trained, untrained)


def test_shrink_and_perturb_is_exact_on_parameters_and_keeps_sn_buffers():
    th.manual_seed(0)
    pretrained = StateActionEncoder(OBS, ACT, 16, 8)
    fresh = StateActionEncoder(OBS, ACT, 16, 8)
    with th.no_grad():
        for buf in pretrained.buffers():
            buf.copy_(th.full_like(buf, 0.25))  # recognisable u/v estimates
    params = dict(pretrained.named_parameters())
    assert "net.2.parametrizations.weight.original" in params  # SN layers: the raw weight is the parameter
    before = {k: v.clone() for k, v in pretrained.state_dict().items()}
    for alpha in (1.0, 0.0, 0.5, 0.2):
        state = shrink_and_perturb(pretrained, fresh, shrink_alpha=alpha)
        assert state.keys() == pretrained.state_dict().keys()
        for name, p in params.items():
            expected = alpha * p.detach() + (1 - alpha) * dict(fresh.named_parameters())[name].detach()
            assert th.allclose(state[name], expected, atol=1e-7), (alpha, name)
        for name, _ in pretrained.named_buffers():
            assert th.equal(state[name], th.full_like(state[name], 0.25)), name
    assert all(th.equal(v, shrink_and_perturb(pretrained, fresh, 1.0)[k]) for k, v in params.items())
    assert all(th.equal(v, before[k]) for k, v in pretrained.state_dict().items())  # input untouched
    with pytest.raises(ValueError, match="shrink_alpha"):
        shrink_and_perturb(pretrained, fresh, 1.5)
    with pytest.raises(ValueError, match="same architecture"):
        shrink_and_perturb(pretrained, StateActionEncoder(OBS, ACT, 32, 8), 0.5)


@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC])
def test_prior_argument_initialises_online_and_target_encoders(cls, cache):
    prior = load_prior("Hopper-v5")
    kwargs = dict(seed=5, learning_starts=50, policy_kwargs=dict(TINY))
    model = cls(
        "MlpPolicy",
        make_env("Hopper-v5"),
        prior=prior,
        prior_kwargs=dict(n_synthetic=5000, epochs=1, shrink_alpha=1.0, progress=False),
        **kwargs,
    )
    plain = cls("MlpPolicy", make_env("Hopper-v5"), **kwargs)
    online, target = model.critic.encoder.state_dict(), model.critic_target.encoder.state_dict()
    assert all(th.equal(online[k], target[k]) for k in online)
    info = model.prior_info
    assert info["k"] == 1 and info["content_hash"] == prior.content_hash and info["kwargs"]["seed"] == 5
    assert info["report"]["n_used"] == 5000 and not info["report"]["cache_hit"]
    # shrink_alpha = 1: the encoder parameters are exactly the cached pretrained ones
    entry = th.load(info["report"]["cache_path"], weights_only=True)
    for name, p in model.critic.encoder.named_parameters():
        assert th.equal(p.detach(), entry["encoder"][name]), name
    assert not th.equal(online["net.0.weight"], plain.critic.encoder.state_dict()["net.0.weight"])
    # the decoder keeps its fresh initialisation (Algorithm 1 initialises the encoder only)
    for k, v in plain.critic.decoder.state_dict().items():
        assert th.equal(model.critic.decoder.state_dict()[k], v), k
    model.learn(60)  # trains as usual


def test_cache_hit_is_fast_and_identical_and_the_key_tracks_seed_and_n(cache):
    prior = load_prior("Hopper-v5")
    first_model = tiny_td3()
    th.manual_seed(0)
    first = pretrain_from_prior(first_model, prior, n_synthetic=N, epochs=1, progress=False)
    second_model = tiny_td3()
    th.manual_seed(0)  # the same θ₀ draw
    second = pretrain_from_prior(second_model, prior, n_synthetic=N, epochs=1, progress=False)
    assert not first.cache_hit and second.cache_hit and second.cache_path == first.cache_path
    assert second.final_loss == first.final_loss and second.n_used == first.n_used
    a, b = first_model.critic.encoder.state_dict(), second_model.critic.encoder.state_dict()
    assert all(th.equal(a[k], b[k]) for k in a)
    assert len(list(cache.glob("*.pt"))) == 1
    third = pretrain_from_prior(tiny_td3(), prior, n_synthetic=N, epochs=1, seed=1, progress=False)
    fourth = pretrain_from_prior(tiny_td3(), prior, n_synthetic=N // 2, epochs=1, progress=False)
    assert not third.cache_hit and not fourth.cache_hit
    assert len({first.cache_path, third.cache_path, fourth.cache_path}) == 3
    assert cache_key({"seed": 0}) != cache_key({"seed": 1})
    # a corrupt file is ignored (with a warning) and rebuilt
    with open(first.cache_path, "wb") as fh:
        fh.write(b"not a torch file")
    with pytest.warns(UserWarning, match="unusable pretraining cache"):
        rebuilt = pretrain_from_prior(tiny_td3(), prior, n_synthetic=N, epochs=1, progress=False)
    assert not rebuilt.cache_hit and rebuilt.final_loss == first.final_loss
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert pretrain_from_prior(tiny_td3(), prior, n_synthetic=N, epochs=1, progress=False).cache_hit


def test_bad_arguments_are_clear_value_errors(cache):
    prior = load_prior("Hopper-v5")
    pendulum = tiny_td3("Pendulum-v1")
    with pytest.raises(ValueError, match=r"obs_dim=11, act_dim=3 but the model's env has obs_dim=3, act_dim=1"):
        pretrain_from_prior(pendulum, prior, n_synthetic=100)
    with pytest.raises(ValueError, match="obs_dim=11"):
        tiny_td3("Pendulum-v1", prior=prior)
    model = tiny_td3()
    with pytest.raises(ValueError, match="shrink_alpha"):
        pretrain_from_prior(model, prior, n_synthetic=100, shrink_alpha=1.2)
    with pytest.raises(ValueError, match="'alpha' is now 'shrink_alpha'"):  # the old name, before anything runs
        pretrain_from_prior(model, prior, n_synthetic=100, alpha=0.5)
    with pytest.raises(ValueError, match="shrink_alpha"):
        distil_prior(model, prior, DistillConfig(n_synthetic=100), shrink_alpha=-0.1)
    with pytest.raises(ValueError, match="n_synthetic"):
        pretrain_from_prior(model, prior, n_synthetic=0)
    with pytest.raises(ValueError, match="epochs"):
        pretrain_from_prior(model, prior, n_synthetic=10, epochs="5")
    with pytest.raises(ValueError, match="seed"):
        pretrain_from_prior(model, prior, n_synthetic=10, seed=-1)
    with pytest.raises(ValueError, match="unknown prior_kwargs"):
        tiny_td3(prior=prior, prior_kwargs=dict(n_samples=10))
    with pytest.raises(ValueError, match="without a prior"):
        tiny_td3(prior_kwargs=dict(n_synthetic=10))
    with pytest.raises(ValueError, match="prior_kwargs 'alpha' is now 'shrink_alpha'"):
        tiny_td3(prior=prior, prior_kwargs=dict(alpha=0.5))
    with pytest.raises(ValueError, match="'sandbox_kwargs' is now 'sandbox'"):
        tiny_td3(prior=prior, prior_kwargs=dict(sandbox_kwargs={"timeout": 5}))


def test_save_and_load_keep_weights_and_prior_info(tmp_path, cache):
    model = tiny_td3(prior=load_prior("Hopper-v5"), prior_kwargs=dict(n_synthetic=5000, epochs=1, progress=False))
    model.save(tmp_path / "m.zip")
    loaded = ProDVITD3.load(tmp_path / "m.zip", env=make_env("Hopper-v5"))
    assert loaded.prior is None and loaded.prior_info == model.prior_info
    a, b = model.critic.encoder.state_dict(), loaded.critic.encoder.state_dict()
    assert all(th.equal(a[k], b[k]) for k in a)
    t = loaded.critic_target.encoder.state_dict()
    assert all(th.equal(a[k], t[k]) for k in a)


def test_cli_train_with_the_shipped_prior(tmp_path, capsys, cache):
    from sb3_prodvi.cli import main

    rc = main(
        [
            "train",
            "Hopper-v5",
            "--prior",
            "1",
            "--synthetic",
            str(N),
            "--shrink-alpha",
            "0.5",
            "--steps",
            "200",
            "--learning-starts",
            "100",
            "--hidden-dim",
            "16",
            "--eval-episodes",
            "1",
            "--sandbox-timeout",
            "45",
            "--out",
            str(tmp_path / "run"),
        ]
    )
    assert rc == 0
    printed = capsys.readouterr().out
    assert "final evaluation return" in printed and f"prior #1: {N} synthetic transitions" in printed
    model = ProDVITD3.load(tmp_path / "run" / "model.zip", env=make_env("Hopper-v5"))
    assert model.prior_info["kwargs"]["n_synthetic"] == N and model.prior_info["kwargs"]["shrink_alpha"] == 0.5
    assert model.prior_info["kwargs"]["sandbox"]["sandbox_timeout_s"] == 45.0  # the flag reached the sandbox's settings
    assert main(["train", "Hopper-v5", "--synthetic", "100", "--steps", "10"]) == 2
    assert "only with --prior" in capsys.readouterr().err
    assert main(["train", "Hopper-v5", "--algo", "deep_td3", "--prior", "1", "--steps", "10"]) == 2
    assert main(["train", "Hopper-v5", "--prior", "9", "--steps", "10"]) == 2
    assert "no prior #9" in capsys.readouterr().err


def test_synthetic_data_module_does_not_import_torch():
    import subprocess
    import sys

    code = "import sys, sb3_prodvi.distill.synthetic, sb3_prodvi.sandbox; assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=120)


def test_the_synthetic_clip_is_the_models_normmethod_clip(cache):
    """The synthetic data lives in the space the model's normaliser produces: a NormMethod env clipping at
    +-3 distils at +-3 (and into its own cache entry), without a second number to keep in step."""
    from sb3_prodvi.hyperparams import NORM

    clip3 = ProDVITD3(
        "MlpPolicy",
        make_env("Hopper-v5", norm_settings=dataclasses.replace(NORM, clip_obs=3.0)),
        seed=5,
        learning_starts=50,
        policy_kwargs=dict(TINY),
        prior=load_prior("Hopper-v5"),
        prior_kwargs=dict(n_synthetic=500, epochs=1),
    )
    default = tiny_td3(prior=load_prior("Hopper-v5"), prior_kwargs=dict(n_synthetic=500, epochs=1))
    assert clip3.prior_info["kwargs"]["obs_clip"] == 3.0 and default.prior_info["kwargs"]["obs_clip"] == NORM.clip_obs
    assert clip3.prior_info["report"]["cache_path"] != default.prior_info["report"]["cache_path"]
    explicit = tiny_td3(prior=load_prior("Hopper-v5"), prior_kwargs=dict(n_synthetic=500, epochs=1, obs_clip=2.0))
    assert explicit.prior_info["kwargs"]["obs_clip"] == 2.0


def test_distilling_by_hand_follows_the_clip_of_the_models_normaliser(cache):
    """``distil_prior`` and ``pretrain_from_prior`` called by hand on a model whose NormMethod env clips
    at +-3 distil at +-3 (the data lives in the space the normaliser makes), like ``prior=`` does; a
    config's own clip wins, and without a normaliser the clip is ``NORM.clip_obs``."""
    from sb3_prodvi.hyperparams import NORM

    def model_clipping_at(clip):
        return ProDVITD3(
            "MlpPolicy",
            make_env("Hopper-v5", norm_settings=dataclasses.replace(NORM, clip_obs=clip)),
            seed=5,
            learning_starts=50,
            policy_kwargs=dict(TINY),
        )

    by_keywords = model_clipping_at(3.0)
    pretrain_from_prior(by_keywords, load_prior("Hopper-v5"), n_synthetic=500, epochs=1, progress=False)
    assert by_keywords.prior_info["kwargs"]["obs_clip"] == 3.0
    by_config = model_clipping_at(3.0)
    distil_prior(by_config, load_prior("Hopper-v5"), DistillConfig(n_synthetic=500, epochs=1), progress=False)
    assert by_config.prior_info["kwargs"]["obs_clip"] == 3.0
    assert by_config.prior_info["report"]["cache_path"] == by_keywords.prior_info["report"]["cache_path"]
    own = model_clipping_at(3.0)
    distil_prior(own, load_prior("Hopper-v5"), DistillConfig(n_synthetic=500, epochs=1, obs_clip=2.0), progress=False)
    assert own.prior_info["kwargs"]["obs_clip"] == 2.0
    assert DistillConfig().obs_clip is None and DistillConfig().with_clip().obs_clip == NORM.clip_obs
    assert DistillConfig().with_clip(3.0).obs_clip == 3.0 and DistillConfig(obs_clip=2.0).with_clip(3.0).obs_clip == 2.0
