"""The networks of the encoder-critic (paper appendix "Implementation Details", docs/method.rst, 'Backbone').

* ``StateActionEncoder``: (obs, action) -> z_sa; 3 Linear, ELU after each, SN on layers 2 and 3.
* ``ValueHead``: z_sa -> Q; 3 Linear, SN + ReLU on the first two.
* ``ObservationDecoder``: z_sa -> next normalised obs; 2 Linear, ELU after the first.

The actors are SB3's own (``stable_baselines3.td3.policies.Actor`` / ``sac.policies.Actor``)
with two hidden layers, which gives the paper's 3-Linear ReLU policy with a tanh squash.

Speed (issue 10): the modules keep torch's spectral-norm parametrisation (state_dict, power
iteration state), but ``forward`` runs each layer through :func:`linear_layer`, which folds
``1 / sigma`` into the matmul instead of materialising ``W / sigma`` and back-propagates through
sigma in closed form: the same math to float32 rounding, half of spectral norm's cost. The
plain ``module.net(x)`` is the reference path (tests compare the two).
"""

from __future__ import annotations

from typing import Any

import torch as th
import torch.nn.functional as F
from torch import nn
from torch.nn.utils import parametrize
from torch.nn.utils.parametrizations import spectral_norm

from sb3_prodvi.hyperparams import NETWORK


def _linear(in_dim: int, out_dim: int, sn: bool) -> nn.Module:
    layer = nn.Linear(in_dim, out_dim)
    return spectral_norm(layer) if sn else layer


class _SpectralLinear(th.autograd.Function):
    """``x (W / sigma)^T + b`` with ``sigma = u^T W v`` (u, v constants, as in torch's SN).

    Backward in closed form: ``dW = (G - <G, W / sigma> u v^T) / sigma`` with ``G = g^T x``, one
    rank-1 update instead of autograd's chain through the division and ``mv``. First order only
    (a gradient penalty's double backward raises); the traceable path below has all orders.
    """

    @staticmethod
    def forward(ctx, x, weight, bias, u, v):
        sigma = th.vdot(u, th.mv(weight, v)).item()
        ctx.save_for_backward(x, weight, u, v)
        ctx.inv_sigma = 1.0 / sigma
        return th.addmm(bias, x, weight.t(), alpha=ctx.inv_sigma)

    @staticmethod
    @th.autograd.function.once_differentiable  # 1/sigma is a host scalar here: refuse double backward
    def backward(ctx, grad):
        x, weight, u, v = ctx.saved_tensors
        inv = ctx.inv_sigma
        grad_x = grad_w = grad_b = None
        if ctx.needs_input_grad[0]:
            grad_x = th.mm(grad, weight).mul_(inv)
        if ctx.needs_input_grad[1]:
            grad_w = th.mm(grad.t(), x).mul_(inv)  # G / sigma
            grad_w.addr_(u, v, alpha=-th.vdot(grad_w.reshape(-1), weight.reshape(-1)).item() * inv)
        if ctx.needs_input_grad[2]:
            grad_b = grad.sum(0)
        return grad_x, grad_w, grad_b, None, None


def _power_step(sn: Any, weight: th.Tensor) -> None:
    """torch's ``_SpectralNorm._power_method`` without ``out=`` (traceable): u, then v, in place.

    ``sn`` is torch's private ``_SpectralNorm`` (``n_power_iterations``, ``eps``, buffers ``_u``, ``_v``)."""
    with th.no_grad():
        for _ in range(sn.n_power_iterations):
            sn._u.copy_(F.normalize(th.mv(weight, sn._v), dim=0, eps=sn.eps))
            sn._v.copy_(F.normalize(th.mv(weight.t(), sn._u), dim=0, eps=sn.eps))


def _spectral_linear_traceable(x: th.Tensor, weight: th.Tensor, bias: th.Tensor, u: th.Tensor, v: th.Tensor) -> th.Tensor:
    """``x (W / sigma)^T + b`` with sigma a tensor (no host sync): for compile and for GPUs.

    ``1 / sigma`` scales the matmul's output, not W, so inductor fuses it with the bias and the
    activation; autograd differentiates sigma = u^T W v as torch's parametrisation does.
    """
    sigma = th.vdot(u, th.mv(weight, v))
    return F.linear(x, weight) / sigma + bias


def linear_layer(x: th.Tensor, layer: nn.Linear) -> th.Tensor:
    """``layer(x)`` for a plain or spectral-normalised ``nn.Linear``: the same math, less work.

    A spectral-norm layer in train mode advances its power iteration in place, exactly as
    torch's parametrisation does at each forward; in eval mode it uses the stored u, v. Eager on
    the CPU, 1/sigma is a host scalar folded into ``addmm`` with a closed-form backward; under
    ``torch.compile`` and off the CPU sigma stays a tensor (no ``.item()`` sync, no graph break).
    """
    if not parametrize.is_parametrized(layer, "weight"):
        return F.linear(x, layer.weight, layer.bias)
    parametrizations: Any = layer.parametrizations  # a ModuleDict torch builds: weight[0] is the _SpectralNorm
    sn = parametrizations.weight[0]
    weight: th.Tensor = parametrizations.weight.original
    if sn.training:
        _power_step(sn, weight)
    # clones: a later forward's in-place power step must not touch what this backward needs
    u, v = sn._u.clone(), sn._v.clone()
    if th.compiler.is_compiling() or x.device.type != "cpu":
        return _spectral_linear_traceable(x, weight, layer.bias, u, v)
    return _SpectralLinear.apply(x, weight, layer.bias, u, v)


def run_sequential(net: nn.Sequential, x: th.Tensor) -> th.Tensor:
    """``net(x)`` with every Linear through :func:`linear_layer`."""
    for module in net:
        x = linear_layer(x, module) if isinstance(module, nn.Linear) else module(x)
    return x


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
        return run_sequential(self.net, th.cat([obs, action], dim=-1))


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
        return run_sequential(self.net, z)


class ObservationDecoder(nn.Module):
    """d_phi(z_sa): predicts the next normalised observation (the auxiliary task)."""

    def __init__(self, z_dim: int, obs_dim: int, hidden_dim: int = NETWORK.hidden_dim):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(z_dim, hidden_dim), nn.ELU(), nn.Linear(hidden_dim, obs_dim))

    def forward(self, z: th.Tensor) -> th.Tensor:
        return self.net(z)
