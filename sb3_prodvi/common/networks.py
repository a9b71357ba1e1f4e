"""The networks of the encoder-critic (paper appendix "Implementation Details", SPEC section 2).

* ``StateActionEncoder``: (obs, action) -> z_sa; 3 Linear, ELU after each, SN on layers 2 and 3.
* ``ValueHead``: z_sa -> Q; 3 Linear, SN + ReLU on the first two.
* ``ObservationDecoder``: z_sa -> next normalised obs; 2 Linear, ELU after the first.

The actors are SB3's own (``stable_baselines3.td3.policies.Actor`` / ``sac.policies.Actor``)
with two hidden layers, which gives the paper's 3-Linear ReLU policy with a tanh squash.
"""

from __future__ import annotations

import torch as th
from torch import nn
from torch.nn.utils.parametrizations import spectral_norm

from sb3_prodvi.hyperparams import NETWORK


def _linear(in_dim: int, out_dim: int, sn: bool) -> nn.Module:
    layer = nn.Linear(in_dim, out_dim)
    return spectral_norm(layer) if sn else layer


class StateActionEncoder(nn.Module):
    """f_theta(o, a) = z_sa: the representation shared by both value heads and the decoder."""

    def __init__(self, obs_dim: int, action_dim: int, hidden_dim: int = NETWORK.hidden_dim, z_dim: int = NETWORK.z_dim):
        super().__init__()
        self.net = nn.Sequential(
            _linear(obs_dim + action_dim, hidden_dim, sn=False),
            nn.ELU(),
            _linear(hidden_dim, hidden_dim, sn=True),
            nn.ELU(),
            _linear(hidden_dim, z_dim, sn=True),
            nn.ELU(),
        )

    def forward(self, obs: th.Tensor, action: th.Tensor) -> th.Tensor:
        return self.net(th.cat([obs, action], dim=-1))


class ValueHead(nn.Module):
    """Q(z_sa): the long-term value predictor."""

    def __init__(self, z_dim: int = NETWORK.z_dim, hidden_dim: int = NETWORK.hidden_dim):
        super().__init__()
        self.net = nn.Sequential(
            _linear(z_dim, hidden_dim, sn=True),
            nn.ReLU(),
            _linear(hidden_dim, hidden_dim, sn=True),
            nn.ReLU(),
            nn.Linear(hidden_dim, 1),
        )

    def forward(self, z: th.Tensor) -> th.Tensor:
        return self.net(z)


class ObservationDecoder(nn.Module):
    """d_phi(z_sa): predicts the next normalised observation (the auxiliary task)."""

    def __init__(self, z_dim: int, obs_dim: int, hidden_dim: int = NETWORK.hidden_dim):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(z_dim, hidden_dim), nn.ELU(), nn.Linear(hidden_dim, obs_dim))

    def forward(self, z: th.Tensor) -> th.Tensor:
        return self.net(z)
