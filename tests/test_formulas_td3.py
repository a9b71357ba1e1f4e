"""ProDVITD3.train(1) recomputed independently from a pre-step copy of the networks.

Real env (Hopper-v5: it terminates, so the batch has done = 1 rows), real LAP buffer, seeded tiny
networks. The test observes what the value update was given (``CriticInputs``) and what the step
left behind (weights, gradients, priorities, the logged actor loss); it replaces nothing.

Target (SPEC section 2): y = r + (1 - done) * gamma * min_i Q'_i(s', clip(pi'(s') + clip(eps, -c, c), -1, 1)),
eps ~ N(0, sigma^2) drawn from the model's own target-noise stream (reproduced by seeding it before
the step: ``train_one_update``).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from _formula_utils import CriticInputs, changed, grad_norm, params, pre_step_copy, train_one_update, warmed_up

from sb3_prodvi import ProDVITD3
from sb3_prodvi.common.critic import encoder_critic_loss

GAMMA = 0.5  # not the default: dropping gamma, or reading 0.99 from elsewhere, changes the target
SEED = 1234


def noise_draw(actions: th.Tensor) -> th.Tensor:
    """The standard-normal draw of ``train()``'s target noise: its stream seeded with SEED."""
    return th.randn(actions.shape, generator=th.Generator().manual_seed(SEED), dtype=actions.dtype)


def reference_target(pre, data, sigma: float, clip: float, gamma: float = GAMMA) -> th.Tensor:
    """The clipped double-Q target from the pre-step target networks, same noise draw."""
    with th.no_grad():
        noise = (noise_draw(data.actions) * sigma).clamp(-clip, clip)
        next_actions = (pre.actor_target(data.next_observations) + noise).clamp(-1.0, 1.0)
        q1, q2 = pre.critic_target(data.next_observations, next_actions)
        return data.rewards + (1.0 - data.dones) * gamma * th.min(q1, q2)


@pytest.fixture
def hopper():
    return warmed_up(ProDVITD3, "Hopper-v5", gamma=GAMMA)


def test_td3_target_uses_target_networks_clipped_noise_gamma_and_the_done_mask(hopper, monkeypatch):
    model = hopper
    pre = pre_step_copy(model)
    inputs = CriticInputs(monkeypatch)
    train_one_update(model, SEED)
    data, target_q = inputs.last
    expected = reference_target(pre, data, sigma=0.2, clip=0.5)
    np.testing.assert_allclose(target_q.numpy(), expected.numpy(), rtol=1e-5, atol=1e-5)

    # the batch can tell each ingredient apart (otherwise the comparison above proves nothing)
    with th.no_grad():
        nxt = data.next_observations
        assert (pre.actor(nxt) - pre.actor_target(nxt)).abs().max() > 1e-3  # online actor != target
        a = pre.actor_target(nxt)
        assert (th.min(*pre.critic(nxt, a)) - th.min(*pre.critic_target(nxt, a))).abs().max() > 1e-3
    assert (noise_draw(data.actions) * 0.2).abs().max() > 0.5  # the noise clip is active
    assert data.dones.sum() >= 1 and (1 - data.dones).sum() >= 1


def test_td3_target_noise_is_clipped_before_it_is_added(monkeypatch):
    model = warmed_up(ProDVITD3, "Hopper-v5", gamma=GAMMA, target_policy_noise=10.0, target_noise_clip=0.05)
    pre = pre_step_copy(model)
    inputs = CriticInputs(monkeypatch)
    train_one_update(model, SEED)
    data, target_q = inputs.last
    clipped = reference_target(pre, data, sigma=10.0, clip=0.05)
    unclipped = reference_target(pre, data, sigma=10.0, clip=np.inf)
    assert (clipped - unclipped).abs().max() > 1e-3
    np.testing.assert_allclose(target_q.numpy(), clipped.numpy(), rtol=1e-5, atol=1e-5)


def test_td3_target_of_a_terminal_transition_is_its_reward(hopper, monkeypatch):
    inputs = CriticInputs(monkeypatch)
    train_one_update(hopper, SEED)
    data, target_q = inputs.last
    done = data.dones[:, 0] == 1
    assert done.sum() >= 1, "no terminal transition in the Hopper batch"
    np.testing.assert_array_equal(target_q[done].numpy(), data.rewards[done].numpy())
    # and a non-terminal one bootstraps
    assert (target_q[~done] - data.rewards[~done]).abs().min() > 0


def test_lap_priorities_after_a_step_come_from_the_pre_step_critic(monkeypatch):
    # Pendulum: rewards down to -16, so most |delta| > 1 and the priorities are not all the min (1)
    model = warmed_up(ProDVITD3, "Pendulum-v1", gamma=GAMMA)
    pre = pre_step_copy(model)
    pre.set_training_mode(True)  # same spectral-norm power step as the online critic in train()
    inputs = CriticInputs(monkeypatch)
    before = model.replay_buffer.priorities().reshape(-1).copy()
    train_one_update(model, SEED)
    data, target_q = inputs.last
    leaves = model.replay_buffer.last_sampled_leaves
    with th.no_grad():
        q1, q2 = pre.critic(data.observations, data.actions)
    td = th.max((q1 - target_q).abs(), (q2 - target_q).abs()).reshape(-1)
    expected = td.clamp(min=1.0).pow(0.4).numpy()
    # a transition drawn twice has two targets (two noise draws): its last priority is kept
    last = {leaf: i for i, leaf in enumerate(leaves)}
    leaves, expected = np.array(list(last)), expected[list(last.values())]
    after = model.replay_buffer.priorities().reshape(-1)
    np.testing.assert_allclose(after[leaves], expected, rtol=1e-5)
    assert np.abs(after[leaves] - before[leaves]).max() > 1e-2  # the step did change them
    mean_td = (0.5 * ((q1 - target_q).abs() + (q2 - target_q).abs())).reshape(-1)
    assert np.abs(mean_td.clamp(min=1.0).pow(0.4).numpy() - td.clamp(min=1.0).pow(0.4).numpy()).max() > 1e-3
    untouched = np.setdiff1d(np.arange(model.replay_buffer.size()), leaves)
    np.testing.assert_array_equal(after[untouched], before[untouched])


def test_actor_is_updated_on_even_value_updates_only(hopper):
    model = hopper  # 3 updates done
    seen = []
    for _ in range(4):
        actor, critic = params(model.actor), params(model.critic)
        model.train(1, batch_size=model.batch_size)
        assert changed(critic, model.critic)
        seen.append((model.n_updates, changed(actor, model.actor)))
    assert seen == [(4, True), (5, False), (6, True), (7, False)]


def test_actor_maximises_the_mean_of_the_two_heads(hopper, monkeypatch):
    model = hopper  # the next update (4) is an actor update
    pre = pre_step_copy(model)
    inputs = CriticInputs(monkeypatch)
    train_one_update(model, SEED)
    data, _ = inputs.last
    # the actor loss uses the pre-step actor and the critic after its step; eval() reuses the
    # spectral-norm vectors of that critic's last forward, so this is the same function
    model.critic.eval()
    actions = pre.actor(data.observations)
    q1, q2 = model.critic(data.observations, actions)
    expected = -(0.5 * (q1 + q2)).mean()
    logged = model.logger.name_to_value["train/actor_loss"]
    assert abs(-q1.mean().item() - expected.item()) > 1e-4  # Q1 alone would differ
    np.testing.assert_allclose(logged, expected.item(), rtol=1e-5, atol=1e-6)
    grads = th.autograd.grad(expected, list(pre.actor.parameters()))
    for g, p in zip(grads, model.actor.parameters(), strict=True):
        np.testing.assert_allclose(p.grad.numpy(), g.numpy(), rtol=1e-4, atol=1e-7)


def test_gradient_norms_are_clipped_to_20_per_component_under_a_huge_loss(monkeypatch):
    model = warmed_up(ProDVITD3, "Pendulum-v1", gamma=GAMMA, n_updates=4)  # update 5: no actor step
    model.replay_buffer.rewards[:] = 1e6
    with th.no_grad():  # a known network whose loss gradients are far above 20 in every component
        for head in model.critic.value_heads:
            head.net[-1].weight.mul_(1e3)
        model.critic.decoder.net[-1].weight.mul_(1e3)
    pre = pre_step_copy(model)
    pre.set_training_mode(True)
    inputs = CriticInputs(monkeypatch)
    train_one_update(model, SEED)
    data, target_q = inputs.last
    assert target_q.min() > 1e5
    pre.critic.zero_grad()
    encoder_critic_loss(pre.critic, data, target_q, model.aux_coef).total.backward()
    for name in ("encoder", "value_heads", "decoder"):
        part, ref = getattr(model.critic, name), getattr(pre.critic, name)
        raw = grad_norm(ref)
        assert raw > 100, (name, raw)
        assert grad_norm(part) == pytest.approx(20.0, rel=1e-4), name  # clipped per component to 20
        for p, r in zip(part.parameters(), ref.parameters(), strict=True):  # same direction, scaled by 20 / raw
            np.testing.assert_allclose(p.grad.numpy(), r.grad.numpy() * 20.0 / raw, rtol=1e-3, atol=1e-6)
