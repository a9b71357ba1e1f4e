"""Policies of the Deep-TD3 / Deep-SAC reference agents (paper appendix "Environment Details").

Vanilla TD3 / SAC networks made deeper: each value network has 5 Linear layers with spectral
normalisation on layers 2-4 and ReLU between layers; the actor keeps TD3's / SAC's depth
(3 Linear layers). Every hidden layer of value and actor networks has 450 units
(``NETWORK.hidden_dim``).

Widths are configurable through ``policy_kwargs``: either ``hidden_dim=64`` (actor
``[64, 64]``, value ``[64] * 4``) or an explicit ``net_arch=dict(pi=[...], qf=[...])``.
Spectral normalisation goes on every value-network Linear layer except the first and the last
(layers 2-4 of the default 5).
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy
from torch import nn
from torch.nn.utils.parametrizations import spectral_norm

from sb3_prodvi.hyperparams import NETWORK

#: Hidden layers of a Deep-TD3/SAC network: 2 for the actor (3 Linear), 4 for a value net (5 Linear).
ACTOR_HIDDEN_LAYERS = 2
VALUE_HIDDEN_LAYERS = 4


def deep_net_arch(
    net_arch: list[int] | dict[str, list[int]] | None = None, hidden_dim: int | None = None
) -> dict[str, list[int]]:
    """Resolve the actor / value architecture: explicit ``net_arch`` or uniform ``hidden_dim``.

    :raises ValueError: both given, or a malformed ``net_arch``.
    """
    if net_arch is not None and hidden_dim is not None:
        raise ValueError("give either net_arch or hidden_dim in policy_kwargs, not both")
    if net_arch is None:
        width = NETWORK.hidden_dim if hidden_dim is None else int(hidden_dim)
        if width < 1:
            raise ValueError(f"hidden_dim must be a positive integer, got {hidden_dim!r}")
        return {"pi": [width] * ACTOR_HIDDEN_LAYERS, "qf": [width] * VALUE_HIDDEN_LAYERS}
    if isinstance(net_arch, (list, tuple)):
        net_arch = {"pi": list(net_arch), "qf": list(net_arch)}
    if not isinstance(net_arch, dict) or set(net_arch) != {"pi", "qf"}:
        raise ValueError(f"net_arch must be a list of ints or dict(pi=[...], qf=[...]), got {net_arch!r}")
    resolved = {key: [int(w) for w in widths] for key, widths in net_arch.items()}
    if any(w < 1 for widths in resolved.values() for w in widths):
        raise ValueError(f"net_arch widths must be positive integers, got {net_arch!r}")
    return resolved


def spectral_norm_mlp(input_dim: int, hidden: list[int], activation_fn: type[nn.Module] = nn.ReLU) -> nn.Sequential:
    """``input_dim -> hidden... -> 1`` with ``activation_fn`` after each hidden layer and
    spectral normalisation on every Linear layer but the first and the last."""
    dims = [input_dim, *hidden, 1]
    n_linear = len(dims) - 1
    layers: list[nn.Module] = []
    for i in range(n_linear):
        linear: nn.Module = nn.Linear(dims[i], dims[i + 1])
        if 0 < i < n_linear - 1:
            linear = spectral_norm(linear)
        layers.append(linear)
        if i < n_linear - 1:
            layers.append(activation_fn())
    return nn.Sequential(*layers)


def running_stats_and_sn_vectors(module: nn.Module) -> list[th.Tensor]:
    """Batch-norm running statistics and spectral-norm power-iteration vectors of ``module``.

    SB3 hard-copies the tensors it finds with ``"running_"`` into the target networks; the
    spectral-norm ``_u`` / ``_v`` buffers need the same, because target networks run in eval
    mode, where spectral norm does no power iteration: without the copy the target would
    normalise by a stale estimate of the largest singular value.
    """
    return [tensor for name, tensor in module.state_dict().items() if "running_" in name or name.endswith(("._u", "._v"))]


class SpectralNormContinuousCritic(ContinuousCritic):
    """SB3's ``ContinuousCritic`` whose Q-networks are :func:`spectral_norm_mlp` (5 Linear by default)."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        n_critics: int = 2,
        share_features_extractor: bool = True,
    ):
        # The parent builds tiny placeholder heads (net_arch=[]) that are replaced below.
        super().__init__(
            observation_space,
            action_space,
            [],
            features_extractor,
            features_dim,
            activation_fn=activation_fn,
            normalize_images=normalize_images,
            n_critics=n_critics,
            share_features_extractor=share_features_extractor,
        )
        self.net_arch = list(net_arch)
        input_dim = features_dim + get_action_dim(self.action_space)
        self.q_networks = []
        for idx in range(n_critics):
            q_net = spectral_norm_mlp(input_dim, self.net_arch, activation_fn)
            self.add_module(f"qf{idx}", q_net)  # replaces the placeholder of the same name
            self.q_networks.append(q_net)


class _DeepPolicyMixin:
    """Shared by both Deep policies: the uniform-width ``hidden_dim`` option and the SN critic."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        hidden_dim: int | None = None,
        **kwargs: Any,
    ):
        super().__init__(observation_space, action_space, lr_schedule, deep_net_arch(net_arch, hidden_dim), **kwargs)  # type: ignore[call-arg]

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)  # type: ignore[attr-defined]
        return SpectralNormContinuousCritic(**critic_kwargs).to(self.device)  # type: ignore[attr-defined]


class DeepTD3Policy(_DeepPolicyMixin, TD3Policy):
    """TD3 policy with the Deep-TD3 networks: actor ``[450, 450]``, value nets ``[450] * 4`` with SN.

    :param hidden_dim: uniform width of every hidden layer (alternative to ``net_arch``).

    Other arguments as SB3's ``TD3Policy``.
    """

    algorithm_name = "DeepTD3"  # what a saved file of this policy holds (load() names it when refusing)


class DeepSACPolicy(_DeepPolicyMixin, SACPolicy):
    """SAC policy with the Deep-SAC networks: actor ``[450, 450]``, value nets ``[450] * 4`` with SN.

    :param hidden_dim: uniform width of every hidden layer (alternative to ``net_arch``).

    Other arguments as SB3's ``SACPolicy``.
    """

    algorithm_name = "DeepSAC"  # what a saved file of this policy holds (load() names it when refusing)
