"""prodvi study probe: replay normalisation, the reset of the last decoder layer, the scratch arm,
and the whole study on tiny budgets (real env, real sandbox, real Deep-TD3)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

from sb3_prodvi.cli import main
from sb3_prodvi.distill.pretrain import fresh_modules
from sb3_prodvi.experiments.studies.probe import (
    ProbeConfig,
    bootstrap_ci,
    distilled_modules,
    normalise_transitions,
    probe_networks,
    replay_transitions,
    train_predictor,
)
from sb3_prodvi.prior.store import load_prior

TINY = ProbeConfig(updates=50, checkpoints=(10,), n_synthetic=2000, hidden_dim=16, z_dim=16)


def _state(module) -> dict[str, th.Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def _equal(a, b) -> bool:
    return a.keys() == b.keys() and all(th.equal(a[k], b[k]) for k in a)


def _differ_everywhere(a, b) -> bool:
    return all(not th.equal(a[k], b[k]) for k in a if a[k].numel() > 1 and "_u" not in k and "_v" not in k)


def test_normalisation_uses_the_replay_mean_std_and_clips_at_10():
    obs_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
    act_space = spaces.Box(-2.0, 2.0, (2,), np.float32)
    buffer = ReplayBuffer(400, obs_space, act_space, device="cpu", n_envs=2)  # 200 rows per env, 150 used
    rng = np.random.default_rng(0)
    obs = rng.normal([1.0, -5.0, 3.0], [2.0, 0.5, 0.0], size=(150, 2, 3)).astype(np.float32)
    obs[7, 1, 0] = 1e4  # an outlier, ~sqrt(299) std away: clipped after normalisation
    nxt = obs + 0.1
    act = rng.uniform(-1, 1, size=(150, 2, 2)).astype(np.float32)  # SB3 stores scaled actions
    for i in range(150):
        buffer.add(obs[i], nxt[i], act[i], np.zeros(2), np.zeros(2), [{}, {}])
    o, a, n = replay_transitions(buffer)
    assert o.shape == (300, 3) and a.shape == (300, 2) and n.shape == (300, 3)
    np.testing.assert_array_equal(o, obs.reshape(300, 3))
    no, na, nn_, stats = normalise_transitions(o, a, n)
    mean, std = obs.reshape(300, 3).astype(np.float64).mean(0), obs.reshape(300, 3).astype(np.float64).std(0)
    std[2] = 1.0  # the constant dim: std 0 counts as 1
    np.testing.assert_allclose(stats["mean"], mean, rtol=1e-6)
    np.testing.assert_allclose(stats["std"], std, rtol=1e-6)
    expect_o = np.clip((o - mean) / std, -10, 10)
    expect_n = np.clip((n - mean) / std, -10, 10)  # targets by the same (observation) statistics
    np.testing.assert_allclose(no, expect_o, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(nn_, expect_n, rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(na, a)  # actions untouched
    assert np.abs(no).max() <= 10 and np.abs(nn_).max() <= 10
    assert no[15, 0] == 10.0 and nn_[15, 0] == 10.0  # row 7 of env 1 after flattening
    assert np.sum(np.abs(no) == 10) == 1
    assert no.dtype == nn_.dtype == np.float32


def test_replay_transitions_needs_next_observations():
    space = spaces.Box(-1.0, 1.0, (2,), np.float32)
    buffer = ReplayBuffer(10, space, space, device="cpu", optimize_memory_usage=True, handle_timeout_termination=False)
    with pytest.raises(ValueError, match="optimize_memory_usage"):
        replay_transitions(buffer)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return str(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def distilled(cache):
    prior = load_prior("Hopper-v5")
    bounds = (-np.ones(3, np.float32), np.ones(3, np.float32))  # Hopper's, as the env's action space has them
    encoder, decoder, report = distilled_modules(prior, bounds, TINY, seed=7, cache_dir=cache)
    return prior, bounds, cache, encoder, decoder, report


def test_distilled_modules_come_from_the_cache_the_second_time(distilled):
    prior, bounds, cache, encoder, decoder, report = distilled
    assert not report["cache_hit"] and report["cache_path"] and report["n_used"] == 2000
    enc2, dec2, report2 = distilled_modules(prior, bounds, TINY, seed=7, cache_dir=cache)
    assert report2["cache_hit"] and report2["cache_path"] == report["cache_path"]
    assert _equal(_state(enc2), _state(encoder)) and _equal(_state(dec2), _state(decoder))
    init_enc, _ = fresh_modules(11, 3, 16, 16, 7)
    assert _differ_everywhere(_state(encoder), _state(init_enc))  # it was trained


def test_reset_reinitialises_only_the_last_decoder_layer(distilled):
    *_, encoder, decoder, _ = distilled
    enc_before, dec_before = _state(encoder), _state(decoder)
    prior_net, scratch_net = probe_networks(encoder, decoder, seed=7)
    assert _equal(_state(encoder), enc_before) and _equal(_state(decoder), dec_before)  # inputs untouched
    assert _equal(_state(prior_net.encoder), enc_before)  # the whole encoder, SN vectors included
    assert _equal(_state(prior_net.decoder.net[0]), _state(decoder.net[0]))  # first decoder layer kept
    last, distilled_last = _state(prior_net.decoder.net[2]), _state(decoder.net[2])
    assert _differ_everywhere(last, distilled_last)  # the last one reset ...
    assert _equal(last, _state(scratch_net.decoder.net[2]))  # ... to the scratch arm's fresh init
    bound = 1 / math.sqrt(16)  # nn.Linear's default init range for fan_in 16
    assert float(last["weight"].abs().max()) <= bound and float(last["bias"].abs().max()) <= bound
    assert prior_net.encoder is not encoder and prior_net.decoder.net[0].weight is not decoder.net[0].weight


def test_scratch_is_a_fresh_init_of_the_same_shapes(distilled):
    *_, encoder, decoder, _ = distilled
    _, scratch = probe_networks(encoder, decoder, seed=7)
    _, scratch_again = probe_networks(encoder, decoder, seed=7)
    _, scratch_other = probe_networks(encoder, decoder, seed=8)
    distilled_state = {
        **{f"encoder.{k}": v for k, v in _state(encoder).items()},
        **{f"decoder.{k}": v for k, v in _state(decoder).items()},
    }
    s = _state(scratch)
    assert {k: v.shape for k, v in s.items()} == {k: v.shape for k, v in distilled_state.items()}
    assert _differ_everywhere(s, distilled_state)
    init_enc, _init_dec = fresh_modules(11, 3, 16, 16, 7)  # not the distillation's own starting point
    assert _differ_everywhere(_state(scratch.encoder), _state(init_enc))
    assert _equal(s, _state(scratch_again)) and _differ_everywhere(s, _state(scratch_other))


def test_training_reduces_the_loss_and_both_arms_see_the_same_batches():
    rng = np.random.default_rng(0)
    o = rng.normal(size=(2000, 11)).astype(np.float32)
    a = rng.uniform(-1, 1, size=(2000, 3)).astype(np.float32)
    t = (0.9 * o + 0.1 * np.tile(a, (1, 4))[:, :11]).astype(np.float32)
    cfg = ProbeConfig(updates=150, checkpoints=(50,), hidden_dim=32, z_dim=32)
    enc, dec = fresh_modules(11, 3, 32, 32, 0)
    net1, net2 = probe_networks(enc, dec, seed=3)
    twin, _ = probe_networks(enc, dec, seed=3)
    curve1 = train_predictor(net1, (o[:1800], a[:1800], t[:1800]), (o[1800:], a[1800:], t[1800:]), cfg, seed=5)
    curve_twin = train_predictor(twin, (o[:1800], a[:1800], t[:1800]), (o[1800:], a[1800:], t[1800:]), cfg, seed=5)
    assert cfg.points() == [0, 50, 150] and len(curve1["train"]) == len(curve1["heldout"]) == 3
    assert curve1["train"][-1] < 0.7 * curve1["train"][0] and curve1["heldout"][-1] < 0.7 * curve1["heldout"][0]
    assert curve1 == curve_twin  # same seed: same minibatches, same result
    assert net2 is not net1


def test_bootstrap_ci_by_hand():
    assert bootstrap_ci(np.array([2.0, 2.0, 2.0])) == (2.0, 2.0, 2.0)
    m, lo, hi = bootstrap_ci(np.array([1.0, 2.0, 3.0, 4.0, 10.0]))
    assert m == pytest.approx(4.0) and 1.0 < lo < m < hi < 10.0
    m, lo, hi = bootstrap_ci(np.array([0.0, 1.0]), reps=20_000)
    assert (lo, hi) == (0.0, 1.0)  # resampled means of two points: 0, 0.5 or 1


def test_study_probe_command_on_tiny_budgets(tmp_path, cache, distilled, capsys):
    out, replay = tmp_path / "probe", tmp_path / "replay.pkl"
    # seed 7 shares the fixture's cache entry (the key of an env with Hopper's action bounds)
    common = [
        "study",
        "probe",
        "Hopper-v5",
        "--seeds",
        "7",
        "8",
        "--n-synthetic",
        "2000",
        "--updates",
        "50",
        "--checkpoints",
        "10",
        "--hidden-dim",
        "16",
        "--cache-dir",
        cache,
    ]
    assert (
        main([*common, "--replay-steps", "300", "--learning-starts", "275", "--save-replay", str(replay), "--out", str(out)])
        == 0
    )
    assert replay.is_file()
    data = json.loads(out.with_suffix(".json").read_text())
    assert data["command"].startswith("prodvi study probe Hopper-v5 --k 1 --seeds 7 8")
    (result,) = data["results"]
    assert result["points"] == [0, 10, 50] and result["data"]["n_transitions"] == 300
    assert [r["seed"] for r in result["runs"]] == [7, 8]
    assert [r["distill"]["cache_hit"] for r in result["runs"]] == [True, False]
    for metric in ("train", "heldout"):
        for row in result["aggregate"][metric]:
            for arm in ("prior", "scratch"):
                m, lo, hi = row[arm]
                assert all(math.isfinite(x) for x in (m, lo, hi)) and lo <= m <= hi and m > 0
    md = out.with_suffix(".md").read_text()
    assert md.startswith("Command: `prodvi study probe Hopper-v5") and "| held-out split | 50 |" in md
    # the saved buffer replaces the agent; the distillations come from the cache
    assert main([*common, "--replay", str(replay), "--out", str(out)]) == 0
    again = json.loads(out.with_suffix(".json").read_text())["results"][0]
    assert all(r["distill"]["cache_hit"] for r in again["runs"])
    assert again["aggregate"] == result["aggregate"]  # same data, seeds and inits: same numbers
    assert "--replay" in json.loads(out.with_suffix(".json").read_text())["command"]
    capsys.readouterr()
