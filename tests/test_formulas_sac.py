"""ProDVISAC.train(1) recomputed independently from a pre-step copy of the networks.

Soft clipped double-Q target (SPEC: automatic entropy tuning, hard-copied critic target):
y = r + (1 - done) * gamma * (min_i Q'_i(s', a') - alpha * log pi(a'|s')), a' ~ pi(.|s'), with
alpha = exp(log_alpha) before this update's temperature step. Actor loss:
mean(alpha * log pi(a|s) - min_i Q_i(s, a)), a ~ pi(.|s), Q the critic after its step.
Hopper-v5 terminates, so the batch holds done = 1 rows. Torch is seeded before the step and the
reference draws the same policy samples in the same order (current obs first, then next obs).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from _formula_utils import CriticInputs, pre_step_copy, train_one_update, warmed_up

from sb3_prodvi import ProDVISAC

GAMMA = 0.5
SEED = 4321


@pytest.fixture
def hopper():
    return warmed_up(ProDVISAC, "Hopper-v5", gamma=GAMMA)


def policy_samples(pre, data):
    """The two policy draws of one SAC update, in train()'s order."""
    th.manual_seed(SEED)
    actions_pi, log_prob = pre.actor.action_log_prob(data.observations)
    with th.no_grad():
        next_actions, next_log_prob = pre.actor.action_log_prob(data.next_observations)
    return actions_pi, log_prob.reshape(-1, 1), next_actions, next_log_prob.reshape(-1, 1)


def test_sac_target_uses_the_target_critic_the_entropy_term_gamma_and_the_done_mask(hopper, monkeypatch):
    model = hopper
    pre = pre_step_copy(model)
    alpha = float(th.exp(model.log_ent_coef.detach()))
    inputs = CriticInputs(monkeypatch)
    train_one_update(model, SEED)
    data, target_q = inputs.last
    _, _, next_actions, next_log_prob = policy_samples(pre, data)
    with th.no_grad():
        next_q = th.min(*pre.critic_target(data.next_observations, next_actions))
        soft = next_q - alpha * next_log_prob
        expected = data.rewards + (1.0 - data.dones) * GAMMA * soft
        online = th.min(*pre.critic(data.next_observations, next_actions))
    np.testing.assert_allclose(target_q.numpy(), expected.numpy(), rtol=1e-5, atol=1e-5)
    # each ingredient changes the target on this batch
    assert (alpha * next_log_prob).abs().max() > 1e-2
    assert (online - next_q).abs().max() > 1e-3
    assert data.dones.sum() >= 1 and (1 - data.dones).sum() >= 1


def test_sac_target_of_a_terminal_transition_is_its_reward(hopper, monkeypatch):
    inputs = CriticInputs(monkeypatch)
    train_one_update(hopper, SEED)
    data, target_q = inputs.last
    done = data.dones[:, 0] == 1
    assert done.sum() >= 1, "no terminal transition in the Hopper batch"
    np.testing.assert_array_equal(target_q[done].numpy(), data.rewards[done].numpy())
    assert (target_q[~done] - data.rewards[~done]).abs().min() > 0


def test_sac_actor_loss_has_the_entropy_term_and_the_min_of_the_heads(hopper, monkeypatch):
    model = hopper
    pre = pre_step_copy(model)
    alpha = float(th.exp(model.log_ent_coef.detach()))
    inputs = CriticInputs(monkeypatch)
    train_one_update(model, SEED)
    data, _ = inputs.last
    actions_pi, log_prob, _, _ = policy_samples(pre, data)
    model.critic.eval()  # the critic after its step, with the spectral-norm vectors of its last forward
    q1, q2 = model.critic(data.observations, actions_pi)
    expected = (alpha * log_prob - th.min(q1, q2)).mean()
    assert abs((alpha * log_prob).mean().item()) > 1e-2
    np.testing.assert_allclose(model.logger.name_to_value["train/actor_loss"], expected.item(), rtol=1e-5, atol=1e-6)
    grads = th.autograd.grad(expected, list(pre.actor.parameters()))
    for g, p in zip(grads, model.actor.parameters(), strict=True):
        np.testing.assert_allclose(p.grad.numpy(), g.numpy(), rtol=1e-4, atol=1e-7)


def test_sac_temperature_steps_towards_the_target_entropy(hopper, monkeypatch):
    model = hopper
    pre = pre_step_copy(model)
    log_alpha = model.log_ent_coef.detach().clone().requires_grad_(True)
    inputs = CriticInputs(monkeypatch)
    train_one_update(model, SEED)
    data, _ = inputs.last
    _, log_prob, _, _ = policy_samples(pre, data)
    loss = -(log_alpha * (log_prob.detach() + model.target_entropy)).mean()
    (grad,) = th.autograd.grad(loss, [log_alpha])
    np.testing.assert_allclose(model.log_ent_coef.grad.numpy(), grad.numpy(), rtol=1e-5, atol=1e-7)
