"""The encoder-critic shared by ProDVITD3 and ProDVISAC.

One :class:`StateActionEncoder` feeds two :class:`ValueHead` s (twin Q) and the
:class:`ObservationDecoder` (auxiliary next-observation prediction). The value loss is Huber on
both heads, the auxiliary loss ``aux_coef * MSE(decoder(z), next normalised obs)``, and the
per-sample ``max(|delta_1|, |delta_2|)`` is returned for the LAP priorities.
"""

from __future__ import annotations

import warnings
from typing import Any, NamedTuple

import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from torch import nn

from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder, ValueHead
from sb3_prodvi.hyperparams import NETWORK, OPTIM, VALUE


class EncoderCritic(BaseModel):
    """Twin value heads on one shared state-action encoder, plus the observation decoder.

    Exposes SB3's critic interface (``forward`` -> tuple of Q tensors, ``q1_forward``) so SB3
    code and callbacks that expect a ``ContinuousCritic`` keep working.
    """

    features_extractor: BaseFeaturesExtractor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        hidden_dim: int = NETWORK.hidden_dim,
        z_dim: int = NETWORK.z_dim,
        normalize_images: bool = True,
    ):
        super().__init__(
            observation_space, action_space, features_extractor=features_extractor, normalize_images=normalize_images
        )
        obs_dim = features_dim
        self.encoder = StateActionEncoder(obs_dim, get_action_dim(action_space), hidden_dim, z_dim)
        self.value_heads = nn.ModuleList([ValueHead(z_dim, hidden_dim) for _ in range(2)])
        self.decoder = ObservationDecoder(z_dim, obs_dim, hidden_dim)
        self.n_critics = 2

    def embed(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """z_sa for a batch of (normalised) observations and actions."""
        return self.encoder(self.extract_features(obs, self.features_extractor), actions)

    def q_from_embedding(self, z: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.value_heads[0](z), self.value_heads[1](z)

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.q_from_embedding(self.embed(obs, actions))

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return self.value_heads[0](self.embed(obs, actions))

    def mean_q(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Mean of the twin heads: what the actor maximises (as in TD7 / MR.Q)."""
        q1, q2 = self.forward(obs, actions)
        return 0.5 * (q1 + q2)

    def state_action_modules(self) -> dict[str, nn.Module]:
        """The parts that prior distillation pretrains (encoder + decoder)."""
        return {"encoder": self.encoder, "decoder": self.decoder}


class CriticLoss(NamedTuple):
    total: th.Tensor
    value: th.Tensor
    aux: th.Tensor
    td_abs: th.Tensor  # (batch,) max over the two heads, for LAP


def encoder_critic_loss(
    critic: EncoderCritic,
    data: ReplayBufferSamples,
    target_q: th.Tensor,
    aux_coef: float,
    huber_delta: float = VALUE.huber_delta,
) -> CriticLoss:
    """Huber (``huber_delta``) value loss on both heads + ``aux_coef`` * MSE of the decoded next normalised obs.

    The algorithms pass their own ``huber_delta`` (saved with the model); the default is the paper's."""
    z = critic.embed(data.observations, data.actions)
    q1, q2 = critic.q_from_embedding(z)
    value_loss = F.huber_loss(q1, target_q, delta=huber_delta) + F.huber_loss(q2, target_q, delta=huber_delta)
    if aux_coef > 0:
        aux_loss = F.mse_loss(critic.decoder(z), data.next_observations)
    else:
        aux_loss = th.zeros((), device=z.device)
    td_abs = th.max((q1 - target_q).abs(), (q2 - target_q).abs()).detach().reshape(-1)
    return CriticLoss(value_loss + aux_coef * aux_loss, value_loss.detach(), aux_loss.detach(), td_abs)


class EncoderCriticPolicyMixin:
    """Policy mixin (TD3Policy / SACPolicy) that builds an :class:`EncoderCritic` as the critic."""

    hidden_dim: int
    z_dim: int

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> EncoderCritic:
        kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)  # type: ignore[attr-defined]
        return EncoderCritic(
            observation_space=kwargs["observation_space"],
            action_space=kwargs["action_space"],
            features_extractor=kwargs["features_extractor"],
            features_dim=kwargs["features_dim"],
            hidden_dim=self.hidden_dim,
            z_dim=self.z_dim,
            normalize_images=kwargs["normalize_images"],
        ).to(self.device)  # type: ignore[attr-defined]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()  # type: ignore[misc]
        data.update(hidden_dim=self.hidden_dim, z_dim=self.z_dim)
        return data

    @staticmethod
    def _encoder_critic_defaults(
        hidden_dim: int,
        net_arch: Any,
        optimizer_class: Any,
        optimizer_kwargs: dict | None,
        n_critics: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        share_features_extractor: bool = False,
    ) -> tuple[Any, Any, dict]:
        """Paper defaults for the policy, and a clear error or warning for every SB3 policy argument
        that cannot reach the encoder-critic (whose layout is the paper's)."""
        if n_critics != 2:
            raise ValueError(f"the encoder-critic has exactly two value heads, got n_critics={n_critics}")
        a_list_for_both = net_arch is not None and not isinstance(net_arch, dict)  # SB3: actor and critic
        if isinstance(net_arch, dict):
            if set(net_arch) - {"pi"}:
                raise ValueError(
                    f"net_arch={net_arch}: only the actor's layers ('pi') can be set; the critic is the "
                    "encoder-critic (3-layer SN encoder, twin 3-layer heads, decoder), sized by "
                    "policy_kwargs hidden_dim and z_dim."
                )
            net_arch = net_arch.get("pi")
        if net_arch is None:
            net_arch = [hidden_dim, hidden_dim]  # actor: 3 Linear layers of the same width
        elif a_list_for_both:
            warnings.warn(
                f"net_arch={net_arch} sizes the actor only (SB3 would size the critic too); the encoder-critic "
                "is sized by policy_kwargs hidden_dim and z_dim.",
                UserWarning,
                stacklevel=4,
            )
        if activation_fn is not nn.ReLU:
            warnings.warn(
                f"activation_fn={activation_fn.__name__} applies to the actor only; the encoder-critic keeps "
                "the paper's activations (ELU in encoder and decoder, ReLU in the value heads).",
                UserWarning,
                stacklevel=4,
            )
        if share_features_extractor:
            raise ValueError(
                "share_features_extractor=True has no effect: the observation encoder is the identity "
                "(observations go straight into the state-action encoder), so there is nothing to share."
            )
        defaults: dict[str, Any] = {"weight_decay": OPTIM.weight_decay}
        if optimizer_class is None:
            optimizer_class = th.optim.AdamW
            # the fused kernel: the same AdamW to float rounding, ~4x faster than the per-tensor loop
            defaults["fused"] = True
        optimizer_kwargs = {**defaults, **(optimizer_kwargs or {})}
        return net_arch, optimizer_class, optimizer_kwargs
