"""The optimised update (issue 10) does the same math as the plain one, to float32 tolerance.

The reference below is a frozen copy of ProDVITD3/ProDVISAC ``train()`` as it was before the
speed work: every network runs through its plain ``nn.Sequential`` (``module.net``), i.e. torch's
own spectral-norm parametrisation (power iteration + ``W / sigma`` at every train-mode forward,
also in the actor objective). Two models built from the same seed train 100 updates from the
same random streams (each model's own replay and target-noise streams, from the same seed; torch's
global generator for SAC's sampling), one with ``model.train`` and one with the reference; parameters, SN vectors,
targets and per-update losses must agree. A deliberately different reference (no power
iteration in the actor objective) must *not* agree: the check can fail.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
import torch as th
import torch.nn.functional as F

from sb3_prodvi import ProDVISAC, ProDVITD3, make_env
from sb3_prodvi.common.torch_steps import copy_into_target
from sb3_prodvi.hyperparams import VALUE

N_UPDATES = 100
RTOL, ATOL = 1e-4, 1e-5  # float32 after 100 AdamW steps
SIZES = dict(hidden_dim=64, z_dim=64)


def _model(cls, policy_kwargs: dict | None = None, **kwargs):
    model = cls(
        "MlpPolicy",
        make_env("Hopper-v5", seed=0),
        learning_starts=300,
        buffer_size=2000,
        batch_size=64,
        target_update_interval=40,
        policy_kwargs={**SIZES, **(policy_kwargs or {})},
        seed=0,
        device="cpu",
        **kwargs,
    )
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="learning_starts=")  # on purpose: no update yet
        model.learn(300)  # random steps only: buffer and NormMethod statistics
    return model


# --- frozen copy of today's update -------------------------------------------------------------


def _q(critic, obs, act):
    z = critic.encoder.net(th.cat([obs, act], dim=-1))
    return critic.value_heads[0].net(z), critic.value_heads[1].net(z), z


def _critic_step(model, data, target_q) -> float:
    critic = model.critic
    q1, q2, z = _q(critic, data.observations, data.actions)
    value = F.huber_loss(q1, target_q, delta=VALUE.huber_delta) + F.huber_loss(q2, target_q, delta=VALUE.huber_delta)
    aux = F.mse_loss(critic.decoder.net(z), data.next_observations) if model.aux_coef > 0 else th.zeros(())
    total = value + model.aux_coef * aux
    td_abs = th.max((q1 - target_q).abs(), (q2 - target_q).abs()).detach().reshape(-1)
    critic.optimizer.zero_grad()
    total.backward()
    for part in (critic.encoder, critic.value_heads, critic.decoder):
        th.nn.utils.clip_grad_norm_(part.parameters(), VALUE.grad_clip_norm)
    critic.optimizer.step()
    model.replay_buffer.update_priorities_from_td(td_abs)
    return total.item()


def _actor_pass_mode(model, power_iteration: bool):
    if not power_iteration:  # the mutant: eval-mode critic in the actor objective
        model.critic.set_training_mode(False)


def reference_td3(model, n: int, power_iteration_in_actor_pass: bool = True) -> list[float]:
    model.policy.set_training_mode(True)
    losses = []
    for step in range(1, n + 1):
        data = model.replay_buffer.sample(model.batch_size, env=model.get_vec_normalize_env())
        with th.no_grad():
            # the model's own target-noise stream, as train() draws it (common/streams.py)
            noise = th.randn(data.actions.shape, generator=model.random_streams.target_noise, dtype=data.actions.dtype)
            noise = (noise * model.target_policy_noise).clamp(-model.target_noise_clip, model.target_noise_clip)
            next_actions = (model.actor_target(data.next_observations) + noise).clamp(-1, 1)
            tq1, tq2, _ = _q(model.critic_target, data.next_observations, next_actions)
            target_q = data.rewards + (1 - data.dones) * model.gamma * th.min(tq1, tq2)
        losses.append(_critic_step(model, data, target_q))
        if step % model.policy_delay == 0:
            _actor_pass_mode(model, power_iteration_in_actor_pass)
            q1, q2, _ = _q(model.critic, data.observations, model.actor(data.observations))
            actor_loss = -(0.5 * (q1 + q2)).mean()
            model.actor.optimizer.zero_grad()
            actor_loss.backward(inputs=list(model.actor.parameters()))
            model.actor.optimizer.step()
            model.critic.set_training_mode(True)
            losses.append(actor_loss.item())
        if step % model.target_update_interval == 0:
            copy_into_target(model.critic, model.critic_target)
            copy_into_target(model.actor, model.actor_target)
    return losses


def reference_sac(model, n: int, power_iteration_in_actor_pass: bool = True) -> list[float]:
    model.policy.set_training_mode(True)
    losses = []
    for step in range(1, n + 1):
        data = model.replay_buffer.sample(model.batch_size, env=model.get_vec_normalize_env())
        actions_pi, log_prob = model.actor.action_log_prob(data.observations)
        log_prob = log_prob.reshape(-1, 1)
        ent_coef = th.exp(model.log_ent_coef.detach())
        ent_coef_loss = -(model.log_ent_coef * (log_prob + model.target_entropy).detach()).mean()
        model.ent_coef_optimizer.zero_grad()
        ent_coef_loss.backward()
        model.ent_coef_optimizer.step()
        with th.no_grad():
            next_actions, next_log_prob = model.actor.action_log_prob(data.next_observations)
            tq1, tq2, _ = _q(model.critic_target, data.next_observations, next_actions)
            next_q = th.min(tq1, tq2) - ent_coef * next_log_prob.reshape(-1, 1)
            target_q = data.rewards + (1 - data.dones) * model.gamma * next_q
        losses.append(_critic_step(model, data, target_q))
        _actor_pass_mode(model, power_iteration_in_actor_pass)
        q1, q2, _ = _q(model.critic, data.observations, actions_pi)
        actor_loss = (ent_coef * log_prob - th.min(q1, q2)).mean()
        model.actor.optimizer.zero_grad()
        actor_loss.backward(inputs=list(model.actor.parameters()))
        model.actor.optimizer.step()
        model.critic.set_training_mode(True)
        losses.append(actor_loss.item())
        if step % model.target_update_interval == 0:
            copy_into_target(model.critic, model.critic_target)
    return losses


REFERENCES = {ProDVITD3: reference_td3, ProDVISAC: reference_sac}


# --- running and comparing -------------------------------------------------------------------


def _seed(seed: int = 123) -> None:
    th.manual_seed(seed)  # SAC's action sampling; replay batches and TD3's target noise use each model's streams
    np.random.seed(seed)


def _logged_losses(model) -> list[float]:
    """The per-update losses ``train`` logged, in the reference's order."""
    values = model.logger.name_to_value
    return [values["train/critic_loss"], values["train/actor_loss"]]


def run_ours(model, n: int) -> list[float]:
    """``model.train`` one update at a time, so the logged losses are per update."""
    losses = []
    for _ in range(n):
        model.train(gradient_steps=1, batch_size=model.batch_size)
        critic_loss = model.logger.name_to_value["train/critic_loss"]
        losses.append(critic_loss)
        if "train/actor_loss" in model.logger.name_to_value:
            losses.append(model.logger.name_to_value["train/actor_loss"])
        model.logger.name_to_value.clear()
    return losses


def _state(model) -> dict[str, th.Tensor]:
    state = {f"policy.{k}": v.clone() for k, v in model.policy.state_dict().items()}
    if getattr(model, "log_ent_coef", None) is not None:
        state["log_ent_coef"] = model.log_ent_coef.detach().clone()
    return state


def _max_mismatch(a: dict[str, th.Tensor], b: dict[str, th.Tensor]) -> tuple[str, float]:
    """The worst entry by |a - b| / (ATOL + RTOL |b|) (> 1 means outside tolerance)."""
    worst = ("", 0.0)
    for k in a:
        err = ((a[k] - b[k]).abs() / (ATOL + RTOL * b[k].abs())).max().item()
        worst = max(worst, (k, err), key=lambda x: x[1])
    return worst


def _train_both(cls, compile_: bool = False, power_iteration_in_actor_pass: bool = True):
    ours = _model(cls, compile=compile_) if compile_ else _model(cls)
    ref = _model(cls, policy_kwargs=dict(optimizer_kwargs=dict(fused=False)))  # today's per-tensor AdamW loop
    assert ours.critic.optimizer.defaults["fused"] and not ref.critic.optimizer.defaults["fused"]
    start_ours, start_ref = _state(ours), _state(ref)
    assert all(th.equal(start_ours[k], start_ref[k]) for k in start_ref), "the two models must start equal"
    _seed()
    ref_losses = REFERENCES[cls](ref, N_UPDATES, power_iteration_in_actor_pass)
    _seed()
    our_losses = run_ours(ours, N_UPDATES)
    return ours, ref, our_losses, ref_losses


@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC], ids=["td3", "sac"])
def test_train_matches_the_plain_update_over_100_steps(cls):
    ours, ref, our_losses, ref_losses = _train_both(cls)
    np.testing.assert_allclose(our_losses, ref_losses, rtol=RTOL, atol=ATOL)
    name, err = _max_mismatch(_state(ours), _state(ref))
    assert err <= 1.0, f"{name} differs from the reference by {err:.2f} x tolerance"


@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC], ids=["td3", "sac"])
def test_the_comparison_detects_a_skipped_power_iteration(cls):
    # the optimisation the issue invites but the math forbids: the actor objective's SN forward
    # also advances u and v today; a reference without it must fall outside the tolerance
    ours, ref, _, _ = _train_both(cls, power_iteration_in_actor_pass=False)
    name, err = _max_mismatch(_state(ours), _state(ref))
    assert err > 10.0, f"a different update stayed within tolerance ({name}: {err:.2f})"


@pytest.mark.skipif(
    not os.environ.get("PRODVI_COMPILE_TESTS"), reason="compiling takes minutes on 2 cores: set PRODVI_COMPILE_TESTS=1"
)
@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC], ids=["td3", "sac"])
def test_compiled_train_matches_the_plain_update_over_100_steps(cls, monkeypatch):
    import contextlib

    import torch._dynamo

    from sb3_prodvi.common.algorithm import EncoderCriticAlgorithm

    torch._dynamo.reset()
    torch._dynamo.utils.counters.clear()
    # no silent fallback: a step that fails to compile, or breaks its graph, fails the test
    monkeypatch.setattr(EncoderCriticAlgorithm, "_compile_fallback", lambda self: contextlib.nullcontext())
    with warnings.catch_warnings(), torch._dynamo.config.patch(suppress_errors=False):
        warnings.filterwarnings("error", message="compile=True")  # a fallback to eager would be vacuous
        ours, ref, our_losses, ref_losses = _train_both(cls, compile_=True)
    steps = {ProDVITD3: {"_critic_loss", "_target_q", "_actor_objective"}, ProDVISAC: {"_critic_loss", "_target_q", "_min_q"}}
    assert ours.compile and set(ours._compiled_steps) == steps[cls]
    counters = torch._dynamo.utils.counters
    # one graph per step, built once: no graph breaks, no recompiles over the 100 updates
    assert counters["stats"]["unique_graphs"] == len(steps[cls]), dict(counters["stats"])
    assert not counters["graph_break"] and not counters["recompiles"], (
        dict(counters["graph_break"]),
        dict(counters["recompiles"]),
    )
    np.testing.assert_allclose(our_losses, ref_losses, rtol=RTOL, atol=ATOL)
    name, err = _max_mismatch(_state(ours), _state(ref))
    assert err <= 1.0, f"{name} differs from the reference by {err:.2f} x tolerance"


@pytest.mark.parametrize("path", ["eager_cpu", "traceable"])
def test_spectral_linear_matches_the_parametrisation_in_value_and_gradient(path, monkeypatch):
    """Both SN paths of ``linear_layer``: the eager CPU one (host 1/sigma, closed-form backward) and
    the one compile and GPUs take (sigma a tensor, autograd)."""
    from torch import nn
    from torch.nn.utils.parametrizations import spectral_norm

    from sb3_prodvi.common.networks import linear_layer

    if path == "traceable":
        monkeypatch.setattr(th.compiler, "is_compiling", lambda: True)
    th.manual_seed(0)
    fast, plain = spectral_norm(nn.Linear(7, 5)).double(), spectral_norm(nn.Linear(7, 5)).double()
    plain.load_state_dict(fast.state_dict())
    x = th.randn(4, 7, dtype=th.float64, requires_grad=True)
    y_fast, y_plain = linear_layer(x, fast), plain(x)  # train mode: one power step each
    th.testing.assert_close(y_fast, y_plain)
    for name in ("_u", "_v"):
        fast_sn, plain_sn = fast.parametrizations.weight[0], plain.parametrizations.weight[0]
        th.testing.assert_close(getattr(fast_sn, name), getattr(plain_sn, name))
    g = th.randn_like(y_fast)
    grads_fast = th.autograd.grad(y_fast, [x, *fast.parameters()], g)
    grads_plain = th.autograd.grad(y_plain, [x, *plain.parameters()], g)
    for a, b in zip(grads_fast, grads_plain, strict=True):
        th.testing.assert_close(a, b)


def test_spectral_linear_keeps_its_own_u_v_across_forwards_before_one_backward():
    """Two train-mode forwards (two power steps) then one backward, as a GAN-style loop does: each
    backward must use the u, v of its own forward (the clones), as torch's parametrisation does."""
    from torch import nn
    from torch.nn.utils.parametrizations import spectral_norm

    from sb3_prodvi.common.networks import linear_layer

    th.manual_seed(1)
    fast, plain = spectral_norm(nn.Linear(6, 4)).double(), spectral_norm(nn.Linear(6, 4)).double()
    plain.load_state_dict(fast.state_dict())
    x1, x2 = th.randn(3, 6, dtype=th.float64), th.randn(5, 6, dtype=th.float64)
    loss_fast = (linear_layer(x1, fast) ** 2).sum() + (linear_layer(x2, fast) ** 3).sum()
    loss_plain = (plain(x1) ** 2).sum() + (plain(x2) ** 3).sum()
    grads_of_fast = th.autograd.grad(loss_fast, list(fast.parameters()))
    for a, b in zip(grads_of_fast, th.autograd.grad(loss_plain, list(plain.parameters())), strict=True):
        th.testing.assert_close(a, b)


def test_spectral_linear_refuses_a_double_backward_instead_of_dropping_terms():
    from torch import nn
    from torch.nn.utils.parametrizations import spectral_norm

    from sb3_prodvi.common.networks import linear_layer

    layer = spectral_norm(nn.Linear(4, 3)).double().eval()
    x = th.randn(2, 4, dtype=th.float64, requires_grad=True)
    (g,) = th.autograd.grad((linear_layer(x, layer) ** 2).sum(), x, create_graph=True)
    with pytest.raises(RuntimeError, match=r"once_differentiable|differentiate twice"):
        g.pow(2).sum().backward()


def test_compile_falls_back_to_eager_with_a_warning_where_unavailable(monkeypatch):
    import sb3_prodvi.common.algorithm as algorithm

    monkeypatch.setattr(algorithm, "compile_available", lambda: "no compiler on this test machine")
    with pytest.warns(UserWarning, match="compile=True: no compiler on this test machine"):
        model = ProDVITD3(
            "MlpPolicy",
            make_env("Hopper-v5", seed=0),
            learning_starts=50,
            buffer_size=500,
            batch_size=16,
            policy_kwargs=dict(SIZES),
            compile=True,
            seed=0,
        )
    model.learn(60)  # trains eagerly
    assert model.compile is False
