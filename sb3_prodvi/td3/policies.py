"""Policy of ProDVITD3: SB3's deterministic actor + the shared encoder-critic."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from sb3_prodvi.common.critic import EncoderCritic, EncoderCriticPolicyMixin
from sb3_prodvi.hyperparams import NETWORK


# the ignore below (misc): make_critic returns an EncoderCritic (ContinuousCritic's interface, not its class)
class ProDVITD3Policy(EncoderCriticPolicyMixin, TD3Policy):  # type: ignore[misc]
    """TD3 policy whose critic is the SN state-action encoder with twin value heads and a decoder.

    :param hidden_dim: width of every hidden layer (encoder, value heads, decoder; the actor too
        unless ``net_arch`` is given). Paper: 450.
    :param z_dim: size of the state-action embedding z_sa. Paper: 450.
    :param net_arch: actor hidden layers (default ``[hidden_dim, hidden_dim]``: 3 Linear, ReLU, tanh),
        a list or ``dict(pi=[...])``; a ``qf`` entry is refused (the critic is the encoder-critic).
    :param activation_fn: the actor's activation (a warning: the critic keeps the paper's).
    :param share_features_extractor: must be ``False`` (the observation encoder is the identity).

    Other parameters as in SB3's ``TD3Policy``; the optimiser defaults to AdamW (wd 1e-4).
    """

    algorithm_name = "ProDVITD3"  # what a saved file of this policy holds (load() names it when refusing)

    critic: EncoderCritic  # type: ignore[assignment]  # ContinuousCritic's interface, not its class
    critic_target: EncoderCritic  # type: ignore[assignment]  # as critic

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        hidden_dim: int = NETWORK.hidden_dim,
        z_dim: int = NETWORK.z_dim,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] | None = None,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
    ):
        self.hidden_dim, self.z_dim = int(hidden_dim), int(z_dim)
        net_arch, optimizer_class, optimizer_kwargs = self._encoder_critic_defaults(
            self.hidden_dim, net_arch, optimizer_class, optimizer_kwargs, n_critics, activation_fn, share_features_extractor
        )
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch,
            activation_fn=activation_fn,
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=features_extractor_kwargs,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            n_critics=n_critics,
            share_features_extractor=share_features_extractor,
        )


MlpPolicy = ProDVITD3Policy
