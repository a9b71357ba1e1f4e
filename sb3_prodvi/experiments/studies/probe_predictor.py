"""The probe's two arms (:mod:`~sb3_prodvi.experiments.studies.probe`) and their training: the dynamics
predictor ``decoder(encoder(õ, a))`` from the distilled pair with its last decoder layer reset, the
same network from scratch, and AdamW on the MSE with the losses at each checkpoint."""

from __future__ import annotations

import copy
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
import torch.nn.functional as F
from torch import nn

from sb3_prodvi.experiments.studies.probe_config import ProbeConfig
from sb3_prodvi.hyperparams import STUDY

if TYPE_CHECKING:
    from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder


# --- networks ----------------------------------------------------------------------------------


def distilled_modules(
    prior: Any,
    action_bounds: tuple[np.ndarray, np.ndarray],
    config: ProbeConfig,
    seed: int,
    cache_dir: str | None = None,
    use_cache: bool = True,
    progress: bool = False,
) -> tuple[StateActionEncoder, ObservationDecoder, dict[str, Any]]:
    """The pre-shrink encoder + decoder distilled from ``prior`` by
    :func:`~sb3_prodvi.distill.pretrain.pretrained_modules`, the cache-or-train step of
    ``pretrain_from_prior`` (a model of these widths on an env with ``action_bounds`` shares the
    entry). Returns ``(encoder, decoder, report dict)``; ``report["cache_hit"]`` says whether it was loaded."""
    from sb3_prodvi.distill.config import DistillConfig
    from sb3_prodvi.distill.pretrain import pretrained_modules

    distill = DistillConfig(n_synthetic=config.n_synthetic, epochs=config.distill_epochs, seed=seed, obs_clip=config.obs_clip)
    encoder, decoder, report = pretrained_modules(
        prior,
        config.hidden_dim,
        config.z_dim,
        distill,
        encoder_action_bounds=action_bounds,
        cache_dir=cache_dir,
        use_cache=use_cache,
        progress=progress,
    )
    return encoder, decoder, asdict(report)


class Predictor(nn.Module):
    """``decoder(encoder(õ, a))``: the dynamics predictor of the probe."""

    def __init__(self, encoder: nn.Module, decoder: nn.Module):
        super().__init__()
        self.encoder, self.decoder = encoder, decoder

    def forward(self, obs: th.Tensor, act: th.Tensor) -> th.Tensor:
        return self.decoder(self.encoder(obs, act))


def _scratch_seed(seed: int) -> int:
    return int(np.random.SeedSequence([seed, 2]).generate_state(1)[0])


def _linear(layer: nn.Module) -> nn.Linear:
    """``layer``, which must be an ``nn.Linear`` (first and last layers of the encoder and decoder)."""
    if not isinstance(layer, nn.Linear):
        raise TypeError(f"expected an nn.Linear first/last layer, got {type(layer).__name__}")
    return layer


def probe_networks(encoder: StateActionEncoder, decoder: ObservationDecoder, seed: int) -> tuple[Predictor, Predictor]:
    """``(prior arm, scratch arm)`` from a distilled pair; the inputs are not modified.

    Scratch: a fresh init of the same architecture (seed derived from ``seed``). Prior arm: copies
    of the distilled encoder and decoder whose last decoder layer is the scratch one's."""
    from sb3_prodvi.distill.pretrain import fresh_modules

    first, dec_first, dec_last = _linear(encoder.net[0]), _linear(decoder.net[0]), _linear(decoder.net[-1])
    obs_act, obs_dim = first.in_features, dec_last.out_features
    hidden, z = dec_first.out_features, dec_first.in_features
    s_enc, s_dec = fresh_modules(obs_dim, obs_act - obs_dim, hidden, z, _scratch_seed(seed))
    p_enc, p_dec = copy.deepcopy(encoder).cpu(), copy.deepcopy(decoder).cpu()
    p_dec.net[-1].load_state_dict(s_dec.net[-1].state_dict())
    return Predictor(p_enc, p_dec), Predictor(s_enc, s_dec)


# --- training ----------------------------------------------------------------------------------


def _mse(net: Predictor, o: th.Tensor, a: th.Tensor, t: th.Tensor, rows: list[th.Tensor]) -> float:
    net.eval()
    with th.no_grad():
        total = sum(F.mse_loss(net(o[r], a[r]), t[r], reduction="sum").item() for r in rows)
    net.train()
    return total / (sum(len(r) for r in rows) * t.shape[1])


def train_predictor(
    net: Predictor, train: tuple[np.ndarray, ...], heldout: tuple[np.ndarray, ...], config: ProbeConfig, seed: int
) -> dict[str, list[float]]:
    """AdamW on the MSE for ``config.updates`` minibatches (drawn by ``seed``: the same sequence for
    every net given the same seed); ``{"train": [...], "heldout": [...]}`` at ``config.points()``."""
    o, a, t = (th.as_tensor(x) for x in train)
    ho, ha, ht = (th.as_tensor(x) for x in heldout)
    n, bs = len(o), config.batch_size
    eval_rng = np.random.default_rng(np.random.SeedSequence([seed, 4]))
    eval_rows = [th.as_tensor(eval_rng.integers(0, n, bs)) for _ in range(config.eval_batches)]
    held_rows = [th.arange(s, min(s + 4096, len(ho))) for s in range(0, min(len(ho), STUDY.probe_heldout_rows), 4096)]
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3]))
    optimizer = th.optim.AdamW(net.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    curve: dict[str, list[float]] = {"train": [], "heldout": []}
    done = 0
    net.train()
    for point in config.points():
        for _ in range(point - done):
            rows = th.as_tensor(rng.integers(0, n, bs))
            loss = F.mse_loss(net(o[rows], a[rows]), t[rows])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
        done = point
        curve["train"].append(_mse(net, o, a, t, eval_rows))
        curve["heldout"].append(_mse(net, ho, ha, ht, held_rows))
    return curve
