"""Helpers for the formula tests: a small model with a real replay buffer, and an observer that
records what the value update was given (the batch and the target), changing nothing."""

from __future__ import annotations

import copy
import inspect
import sys

import torch as th
from torch import nn

from sb3_prodvi import make_env
from sb3_prodvi.common.critic import encoder_critic_loss

SMALL = dict(hidden_dim=16, z_dim=16)


def warmed_up(cls, env_id: str, *, seed: int = 0, n_random: int = 400, n_updates: int = 3, **kwargs):
    """``cls`` on ``make_env(env_id)`` after ``n_random`` uniform warm-up steps and ``n_updates``
    value updates by ``learn`` (so the online networks already differ from the targets)."""
    kwargs = dict(dict(learning_rate=1e-3, batch_size=256, buffer_size=5_000), **kwargs)
    model = cls(
        "MlpPolicy", make_env(env_id, seed=seed), learning_starts=n_random, policy_kwargs=dict(SMALL), seed=seed, **kwargs
    )
    model.learn(n_random + n_updates)  # SB3 updates once per step after learning_starts
    assert model.n_updates == n_updates
    return model


def pre_step_copy(model) -> nn.Module:
    """A deep copy of the policy (actor, critic and their targets) as it is before ``train``."""
    return copy.deepcopy(model.policy)


class CriticInputs:
    """Wraps ``encoder_critic_loss`` wherever the package imported it and records each call's
    batch and ``target_q``; the original function still computes the loss."""

    def __init__(self, monkeypatch):
        self.calls: list[tuple] = []
        signature = inspect.signature(encoder_critic_loss)

        def recording(*args, **kwargs):
            bound = signature.bind(*args, **kwargs)
            self.calls.append((bound.arguments["data"], bound.arguments["target_q"].detach().clone()))
            return encoder_critic_loss(*args, **kwargs)

        patched = 0
        for name, module in list(sys.modules.items()):
            if name.startswith("sb3_prodvi") and getattr(module, "encoder_critic_loss", None) is encoder_critic_loss:
                if name != "sb3_prodvi.common.critic":
                    monkeypatch.setattr(module, "encoder_critic_loss", recording)
                    patched += 1
        assert patched, "no package module calls encoder_critic_loss: re-read the tree"

    @property
    def last(self):
        assert self.calls, "train() made no value update"
        return self.calls[-1]


def train_one_update(model, seed: int) -> None:
    """One value update with torch (SAC's policy samples) and the model's own target-noise stream
    (TD3, ``model.random_streams.target_noise``) seeded just before it."""
    th.manual_seed(seed)
    model.random_streams.target_noise.manual_seed(seed)
    model.train(1, batch_size=model.batch_size)


def params(module: nn.Module) -> list[th.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def changed(before: list[th.Tensor], module: nn.Module) -> bool:
    return any(not th.equal(b, p) for b, p in zip(before, module.parameters(), strict=True))


def grad_norm(module: nn.Module) -> float:
    return float(th.norm(th.stack([p.grad.norm() for p in module.parameters() if p.grad is not None])))
