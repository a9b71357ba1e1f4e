"""Architecture: layer counts, activations and spectral norm on exactly the paper's layers."""

from __future__ import annotations

import torch as th
from torch import nn
from torch.nn.utils import parametrize

from sb3_prodvi import ProDVISAC, ProDVITD3, make_env
from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder, ValueHead


def linear_layers(module: nn.Module) -> list[nn.Linear]:
    return [m for m in module.modules() if isinstance(m, nn.Linear)]


def sn_flags(module: nn.Module) -> list[bool]:
    return [parametrize.is_parametrized(m, "weight") for m in linear_layers(module)]


def test_encoder_head_decoder_structure():
    enc, head, dec = StateActionEncoder(11, 3, 16, 8), ValueHead(8, 16), ObservationDecoder(8, 11, 16)
    assert sn_flags(enc) == [False, True, True]  # SN on layers 2 and 3
    assert sn_flags(head) == [True, True, False]  # SN + ReLU on the first two
    assert sn_flags(dec) == [False, False]
    assert [type(m) for m in enc.net if not isinstance(m, nn.Linear)] == [nn.ELU] * 3
    assert [type(m) for m in head.net if not isinstance(m, nn.Linear)] == [nn.ReLU] * 2
    assert [type(m) for m in dec.net if not isinstance(m, nn.Linear)] == [nn.ELU]
    assert enc(th.zeros(5, 11), th.zeros(5, 3)).shape == (5, 8)
    assert dec(head.net[0](th.zeros(5, 8))[:, :8]).shape == (5, 11)


def test_paper_widths_by_default_and_configurable():
    env = make_env("Hopper-v5")
    model = ProDVITD3("MlpPolicy", env, buffer_size=1000, device="cpu")
    critic = model.critic
    assert [(m.in_features, m.out_features) for m in linear_layers(critic.encoder)] == [(14, 450), (450, 450), (450, 450)]
    head_layers = [(m.in_features, m.out_features) for m in linear_layers(critic.value_heads[0])]
    assert head_layers == [(450, 450), (450, 450), (450, 1)]
    assert [(m.in_features, m.out_features) for m in linear_layers(critic.decoder)] == [(450, 450), (450, 11)]
    actor = linear_layers(model.actor)
    assert [(m.in_features, m.out_features) for m in actor] == [(11, 450), (450, 450), (450, 3)]
    assert sn_flags(model.actor) == [False, False, False]
    assert isinstance(model.actor.mu[-1], nn.Tanh)
    assert isinstance(critic.optimizer, th.optim.AdamW) and isinstance(model.actor.optimizer, th.optim.AdamW)
    assert critic.optimizer.defaults["lr"] == 3e-4 and critic.optimizer.defaults["weight_decay"] == 1e-4

    small = ProDVISAC("MlpPolicy", env, buffer_size=1000, policy_kwargs=dict(hidden_dim=24, z_dim=12), device="cpu")
    assert [m.out_features for m in linear_layers(small.critic.encoder)] == [24, 24, 12]
    assert sn_flags(small.critic.encoder) == [False, True, True]
    assert [m.out_features for m in linear_layers(small.actor.latent_pi)] == [24, 24]


def test_twin_heads_share_one_encoder():
    model = ProDVITD3("MlpPolicy", make_env("Pendulum-v1"), buffer_size=100, policy_kwargs=dict(hidden_dim=16, z_dim=16))
    encoders = [m for m in model.critic.modules() if isinstance(m, StateActionEncoder)]
    assert len(encoders) == 1 and len(model.critic.value_heads) == 2
    model.critic.set_training_mode(False)  # no spectral-norm power iteration between the calls
    obs, act = th.randn(4, 3), th.rand(4, 1)
    q1, q2 = model.critic(obs, act)
    z = model.critic.embed(obs, act)
    th.testing.assert_close(q1, model.critic.value_heads[0](z))
    th.testing.assert_close(q2, model.critic.value_heads[1](z))
