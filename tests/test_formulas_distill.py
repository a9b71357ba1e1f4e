"""Distillation formulas pinned against independent references (SPEC §3.6-3.8), on Pendulum's
shapes (obs 3, action 1 in [-2, 2]) with a tiny vectorised prior and real sandbox workers.

Each test turns red under a named hand mutation of ``sb3_prodvi/distill/training.py`` or ``pretrain.py``:
pretraining for a fixed number of epochs, AdamW's settings, the loss, the encoder's action scale,
the seeded start point, and θ₀ of shrink-and-perturb as a fresh draw (not the start point).
"""

from __future__ import annotations

from dataclasses import asdict
from types import SimpleNamespace

import numpy as np
import pytest
import torch as th

from sb3_prodvi import ProDVITD3, make_env, pretrain_from_prior
from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder
from sb3_prodvi.distill import DistillConfig
from sb3_prodvi.distill.pretrain import pretrain_state_action_modules
from sb3_prodvi.distill.synthetic import SyntheticTransitions
from sb3_prodvi.hyperparams import PRODVI
from sb3_prodvi.sandbox import PriorSandbox

OBS, ACT, HIDDEN, Z = 3, 1, 8, 8
LOW, HIGH = np.array([-2.0]), np.array([2.0])
N = 96  # one chunk, one batch: an epoch is exactly one AdamW step on the whole dataset

PROGRAM = """
import numpy as np

def do_simulation(observation, action):
    o = np.asarray(observation, dtype=np.float64)
    a = np.asarray(action, dtype=np.float64)
    return np.stack([o[..., 0] + 0.1 * a[..., 0], np.sin(o[..., 1]) * o[..., 2], o[..., 2] - a[..., 0]], axis=-1)
"""


def pendulum_prior():
    return SimpleNamespace(
        source=PROGRAM,
        obs_dim=OBS,
        act_dim=ACT,
        action_low=LOW,
        action_high=HIGH,
        description="",
        env_id="Pendulum-v1",
        k=1,
        content_hash="test",
    )


def synthetic_dataset(config: DistillConfig):
    """The dataset pretraining sees, built again from the same seed (obs, actions in env units, targets)."""
    with PriorSandbox(PROGRAM, OBS, ACT, action_low=LOW, action_high=HIGH) as sandbox:
        data = SyntheticTransitions(sandbox, config.n_synthetic, config.seed, LOW, HIGH, obs_clip=config.with_clip().obs_clip)
        assert data.n_chunks == 1
        data.fit_statistics()
        return data.chunk(0)


def reference_pretraining(config: DistillConfig, epochs: int):
    """Independent re-derivation: modules drawn under ``manual_seed(seed)``, actions mapped to
    [-1, 1] by the env's bounds, ``epochs`` full-batch AdamW steps on the mean squared error."""
    obs, act, target = synthetic_dataset(config)
    with th.random.fork_rng(devices=[]):
        th.manual_seed(config.seed)
        encoder, decoder = StateActionEncoder(OBS, ACT, HIDDEN, Z), ObservationDecoder(Z, OBS, HIDDEN)
    o, t = th.as_tensor(obs), th.as_tensor(target)
    a = th.as_tensor(2.0 * (act - LOW) / (HIGH - LOW) - 1.0, dtype=th.float32)
    params = [*encoder.parameters(), *decoder.parameters()]
    optimizer = th.optim.AdamW(params, lr=config.learning_rate, weight_decay=config.weight_decay)
    for _ in range(epochs):
        loss = ((decoder(encoder(o, a)) - t) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return encoder, decoder


def assert_same_parameters(module, reference, atol=2e-6):
    ref = dict(reference.named_parameters())
    for name, p in module.named_parameters():
        assert th.allclose(p.detach().cpu(), ref[name].detach(), atol=atol), name


def max_difference(module, reference) -> float:
    ref = dict(reference.named_parameters())
    return max((p.detach().cpu() - ref[n].detach()).abs().max().item() for n, p in module.named_parameters())


# large lr and wd so that a step, an epoch or the decay each move the weights visibly
CONFIG = DistillConfig(n_synthetic=N, epochs=3, batch_size=N, learning_rate=1e-2, weight_decay=0.5, seed=7)


def test_pretraining_runs_the_configured_epochs_of_adamw_on_the_mse():
    encoder, decoder, report = pretrain_state_action_modules(pendulum_prior(), HIDDEN, Z, CONFIG, progress=False)
    assert report.epochs == 3 and report.n_used == N
    ref_encoder, ref_decoder = reference_pretraining(CONFIG, epochs=3)
    assert_same_parameters(encoder, ref_encoder)
    assert_same_parameters(decoder, ref_decoder)
    one_epoch, _ = reference_pretraining(CONFIG, epochs=1)
    assert max_difference(encoder, one_epoch) > 1e-3  # the check tells 3 epochs from 1


def test_the_number_of_epochs_changes_the_result():
    two = pretrain_state_action_modules(
        pendulum_prior(), HIDDEN, Z, DistillConfig(**{**asdict(CONFIG), "epochs": 2}), progress=False
    )[0]
    ref_two, _ = reference_pretraining(CONFIG, epochs=2)
    assert_same_parameters(two, ref_two)


def test_shrink_and_perturb_mixes_the_pretrained_encoder_with_a_fresh_draw(tmp_path):
    """theta_init = alpha * theta_bar + (1 - alpha) * theta_0, theta_0 a new draw of the initialiser
    from the caller's torch RNG (SPEC §3.8) — not the pretraining's own (seeded) start point."""
    model = ProDVITD3(
        "MlpPolicy", make_env("Pendulum-v1"), learning_starts=50, seed=0, policy_kwargs=dict(hidden_dim=HIDDEN, z_dim=Z)
    )
    alpha = 0.25
    th.manual_seed(1234)
    report = pretrain_from_prior(
        model,
        pendulum_prior(),
        n_synthetic=N,
        epochs=1,
        batch_size=N,
        shrink_alpha=alpha,
        seed=CONFIG.seed,
        cache_dir=tmp_path,
        progress=False,
    )
    pretrained = th.load(report.cache_path, weights_only=True)["encoder"]  # θ̄, before shrinking
    th.manual_seed(1234)
    fresh = dict(StateActionEncoder(OBS, ACT, HIDDEN, Z).named_parameters())  # θ₀
    with th.random.fork_rng(devices=[]):
        th.manual_seed(CONFIG.seed)
        start = dict(StateActionEncoder(OBS, ACT, HIDDEN, Z).named_parameters())  # pretraining's start
    for name, p in model.critic.encoder.named_parameters():
        expected = alpha * pretrained[name] + (1 - alpha) * fresh[name].detach()
        assert th.allclose(p.detach(), expected, atol=1e-6), name
        assert th.equal(p.detach(), dict(model.critic_target.encoder.named_parameters())[name].detach())
    assert any(not th.equal(fresh[k], start[k]) for k in fresh)  # the two candidates for θ₀ differ


def test_distillation_defaults_are_the_papers():
    """SPEC §3.6-3.8: 7M transitions, ±10 clip, AdamW lr 3e-4 / wd 1e-4, batch 256, 5 epochs, alpha = 0.5."""
    assert asdict(DistillConfig().with_clip()) | {"chunk_bytes": 0, "max_ram_bytes": 0} == dict(
        n_synthetic=7_000_000,
        epochs=5,
        batch_size=256,
        learning_rate=3e-4,
        weight_decay=1e-4,
        seed=0,
        obs_clip=10.0,
        chunk_bytes=0,
        max_ram_bytes=0,
    )
    assert PRODVI.shrink_alpha == 0.5
    import inspect

    params = inspect.signature(pretrain_from_prior).parameters
    assert (params["shrink_alpha"].default, params["epochs"].default, params["n_synthetic"].default) == (0.5, 5, 7_000_000)


@pytest.mark.parametrize("epochs", [0, -1])
def test_epochs_must_be_positive(epochs):
    with pytest.raises(ValueError, match="epochs"):
        DistillConfig(epochs=epochs)
