"""`encoder_critic_loss` on a fixed batch, against an independent numpy reference.

Value loss = sum over the two heads of the batch-mean Huber (delta 1); ``td_abs`` = the max over
the heads of |Q_i - target|; aux = ``aux_coef`` * mean squared error of decoder(z) against the
NEXT normalised observation (SPEC section 2, "Decisions fixed after the first review").
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from sb3_prodvi import ProDVITD3, make_env
from sb3_prodvi.common.critic import encoder_critic_loss

BATCH = 64


def huber(x: np.ndarray) -> np.ndarray:
    """Huber with delta 1, written out (not torch's)."""
    a = np.abs(x)
    return np.where(a < 1.0, 0.5 * x**2, a - 0.5)


@pytest.fixture
def critic_and_batch():
    """A seeded tiny critic and a fixed batch whose obs and next obs differ, with |delta| up to ~5."""
    th.manual_seed(0)
    model = ProDVITD3(
        "MlpPolicy", make_env("Pendulum-v1", seed=0), buffer_size=1000, policy_kwargs=dict(hidden_dim=16, z_dim=16), seed=0
    )
    critic = model.critic
    critic.eval()  # spectral norm without the power-iteration step: repeated forwards are identical
    gen = th.Generator().manual_seed(1)
    obs = th.randn(BATCH, 3, generator=gen)
    next_obs = obs + 2.0 + th.randn(BATCH, 3, generator=gen)  # far from obs: the two aux targets differ
    actions = th.rand(BATCH, 1, generator=gen) * 2 - 1
    data = ReplayBufferSamples(obs, actions, next_obs, th.zeros(BATCH, 1), th.zeros(BATCH, 1), None)
    target_q = 4.0 * th.randn(BATCH, 1, generator=gen)  # many |delta| > 1: Huber and MSE differ
    return critic, data, target_q


def reference(critic, data, target_q):
    with th.no_grad():
        z = critic.encoder(data.observations, data.actions)
        q = np.stack([head(z).numpy()[:, 0] for head in critic.value_heads])  # (2, batch)
        decoded = critic.decoder(z).numpy()
    delta = q - target_q.numpy()[:, 0]
    value = huber(delta).mean(axis=1).sum()
    aux = ((decoded - data.next_observations.numpy()) ** 2).mean()
    return delta, value, aux


def test_value_loss_is_the_sum_over_heads_of_the_batch_mean_huber(critic_and_batch):
    critic, data, target_q = critic_and_batch
    delta, value, _ = reference(critic, data, target_q)
    assert (np.abs(delta) > 1).mean() > 0.3 and (np.abs(delta) < 1).mean() > 0.1  # both Huber branches
    mse = 0.5 * (delta**2).mean(axis=1).sum()
    assert abs(mse - value) > 0.1 * value  # the fixed batch tells Huber from (half-)MSE
    loss = encoder_critic_loss(critic, data, target_q, aux_coef=0.0)
    np.testing.assert_allclose(loss.value.item(), value, rtol=1e-5)
    np.testing.assert_allclose(loss.total.item(), value, rtol=1e-5)
    assert loss.aux.item() == 0.0


def test_td_abs_is_the_max_over_the_heads(critic_and_batch):
    critic, data, target_q = critic_and_batch
    delta, _, _ = reference(critic, data, target_q)
    td_abs = encoder_critic_loss(critic, data, target_q, aux_coef=10.0).td_abs
    assert td_abs.shape == (BATCH,)
    assert np.abs(np.abs(delta[0]) - np.abs(delta[1])).max() > 1e-3  # the heads disagree
    np.testing.assert_allclose(td_abs.numpy(), np.abs(delta).max(axis=0), rtol=1e-5, atol=1e-6)


def test_aux_loss_is_the_mse_against_the_next_observation(critic_and_batch):
    critic, data, target_q = critic_and_batch
    _, value, aux = reference(critic, data, target_q)
    with th.no_grad():
        decoded = critic.decoder(critic.encoder(data.observations, data.actions)).numpy()
    aux_current = ((decoded - data.observations.numpy()) ** 2).mean()
    assert abs(aux - aux_current) > 0.5  # the batch tells the next observation from the current one
    loss = encoder_critic_loss(critic, data, target_q, aux_coef=10.0)
    np.testing.assert_allclose(loss.aux.item(), aux, rtol=1e-5)
    np.testing.assert_allclose(loss.value.item(), value, rtol=1e-5)
    np.testing.assert_allclose(loss.total.item(), value + 10.0 * aux, rtol=1e-5)


def test_loss_gradient_reaches_encoder_heads_and_decoder(critic_and_batch):
    critic, data, target_q = critic_and_batch
    critic.zero_grad()
    encoder_critic_loss(critic, data, target_q, aux_coef=10.0).total.backward()
    for part in (critic.encoder, critic.value_heads[0], critic.value_heads[1], critic.decoder):
        assert sum(float(p.grad.abs().sum()) for p in part.parameters() if p.grad is not None) > 0
