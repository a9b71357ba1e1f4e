"""Prior distillation (SPEC §3.6–3.9, paper "Dynamics Prior Distillation" and Algorithm 1).

:func:`pretrain_from_prior` runs the prior program in the sandbox on random inputs
(:mod:`sb3_prodvi.distill.synthetic`), pretrains a copy of the model's state-action encoder and
decoder on ``MSE(d(f(o, a)), õ')`` with AdamW, and initialises the model's encoder with
``θ_init = α·θ̄ + (1 − α)·θ₀`` (:func:`shrink_and_perturb`). Choices:

* **Pretrained networks**: new :class:`StateActionEncoder` / :class:`ObservationDecoder` of the
  critic's shapes, initialised under ``torch.manual_seed(seed)`` inside a forked RNG, so the
  result depends only on the cache key and the caller's torch RNG is untouched.
* **Actions**: the prior gets ``a ~ U(low, high)`` in the env's units; the encoder gets the same
  action rescaled to [-1, 1], which is what the critic sees online (SB3 stores scaled actions).
* **Encoder only**: following Algorithm 1, only the encoder starts from ``θ_init``; the online
  decoder keeps its fresh initialisation. The pretrained decoder is kept in the cache (the probe
  study uses it). Online and target encoders both receive ``θ_init``.
* **Spectral norm**: parameters (``parametrizations.weight.original``, biases) are interpolated;
  the ``_u`` / ``_v`` buffers are power-iteration estimates, not parameters: the pretrained ones
  are kept, then :func:`pretrain_from_prior` runs a few power iterations on ``θ_init`` so the
  target critic (eval mode: no iterations) does not use stale estimates.
* **Cache**: the pre-shrink encoder+decoder state_dicts, keyed by :func:`cache_key` of what
  actually runs (:func:`~sb3_prodvi.distill.cache.pretraining_fields`), in
  ``cache_dir`` / ``$PRODVI_CACHE`` / ``~/.cache/sb3_prodvi/pretrained``; written atomically
  (temporary file + rename); an unreadable or mismatching file is ignored and rebuilt.
"""

from __future__ import annotations

import contextlib
import inspect
import os
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from torch import nn

from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder
from sb3_prodvi.distill.cache import cache_key, default_cache_dir, load_cached, pretraining_fields, save_cached
from sb3_prodvi.distill.config import DistillConfig
from sb3_prodvi.distill.synthetic import MAX_RAM_BYTES, SyntheticTransitions, scale_actions
from sb3_prodvi.hyperparams import PRODVI
from sb3_prodvi.sandbox import PriorSandbox

__all__ = ["DistillConfig", "PretrainReport", "apply_prior", "cache_key", "default_cache_dir",
           "pretrain_from_prior", "pretrain_state_action_modules", "shrink_and_perturb", "synthetic_loss"]

_POWER_ITERATIONS = 20  # refresh of the SN u/v estimates after shrink-and-perturb


@dataclass
class PretrainReport:
    """What :func:`pretrain_from_prior` did; :meth:`summary` is the json-able part."""

    n_requested: int
    n_used: int
    n_failed: int
    epochs: int
    final_loss: float  # mean MSE over the last epoch
    seconds: float
    cache_hit: bool
    cache_path: str | None
    alpha: float
    seed: int
    target_mean: list[float] = field(default_factory=list)
    target_std: list[float] = field(default_factory=list)
    n_constant_dims: int = 0
    in_memory: bool = True
    sandbox_mode: str = ""
    errors: list[str] = field(default_factory=list)

    @property
    def samples_per_second(self) -> float:
        """Pretraining throughput (samples x epochs per second); 0 on a cache hit."""
        return 0.0 if self.cache_hit else self.n_used * self.epochs / max(self.seconds, 1e-9)

    def summary(self) -> dict[str, Any]:
        data = asdict(self)
        data["target_mean_range"] = [min(self.target_mean, default=0.0), max(self.target_mean, default=0.0)]
        data["target_std_range"] = [min(self.target_std, default=0.0), max(self.target_std, default=0.0)]
        return data


# --- shrink-and-perturb (the one implementation) ----------------------------------------------

def shrink_and_perturb(pretrained: nn.Module, fresh: nn.Module, alpha: float) -> dict[str, th.Tensor]:
    """``θ_init = α·θ̄ + (1 − α)·θ₀`` as a state_dict for a module shaped like ``pretrained``.

    ``fresh`` holds θ₀, a new draw from the network's own initialiser, of the same architecture.
    Parameters (for spectral-norm layers: ``parametrizations.weight.original``) are
    interpolated; buffers (the SN ``_u`` / ``_v`` power-iteration estimates) are the pretrained
    ones. Neither input is modified.
    """
    if not 0.0 <= float(alpha) <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    fresh_params = dict(fresh.named_parameters())
    pre_params = dict(pretrained.named_parameters())
    if fresh_params.keys() != pre_params.keys() or any(
            fresh_params[k].shape != p.shape for k, p in pre_params.items()):
        raise ValueError("shrink_and_perturb needs two modules of the same architecture")
    state = {k: v.detach().clone() for k, v in pretrained.state_dict().items()}
    with th.no_grad():
        for name, p in pre_params.items():
            state[name] = alpha * p.detach() + (1.0 - alpha) * fresh_params[name].detach().to(p.device)
    return state


def _refresh_spectral_norm(module: nn.Module, in_dim: int, device: th.device) -> None:
    """Run power iterations (train-mode forwards, no grad) so SN u/v match the weights."""
    was_training = module.training
    module.train()
    with th.no_grad():
        dummy = th.zeros(1, in_dim, device=device)
        for _ in range(_POWER_ITERATIONS):
            module.net(dummy)
    module.train(was_training)


# --- pretraining ---------------------------------------------------------------------------------

def _fresh_modules(obs_dim: int, act_dim: int, hidden_dim: int, z_dim: int,
                   seed: int | None) -> tuple[StateActionEncoder, ObservationDecoder]:
    ctx = th.random.fork_rng(devices=[]) if seed is not None else contextlib.nullcontext()
    with ctx:
        if seed is not None:
            th.manual_seed(seed)
        return StateActionEncoder(obs_dim, act_dim, hidden_dim, z_dim), ObservationDecoder(z_dim, obs_dim, hidden_dim)


def synthetic_loss(encoder: nn.Module, decoder: nn.Module, obs: np.ndarray, act: np.ndarray,
                   target: np.ndarray, batch_size: int = 4096) -> float:
    """Mean MSE of ``decoder(encoder(obs, act))`` vs ``target`` (numpy float32 arrays).

    ``act`` must be on the encoder's [-1, 1] scale. Used for held-out checks and the probe study.
    """
    device = next(encoder.parameters()).device
    total, n = 0.0, len(obs)
    with th.no_grad():
        for s in range(0, n, batch_size):
            o, a, t = (th.as_tensor(x[s:s + batch_size], device=device) for x in (obs, act, target))
            total += F.mse_loss(decoder(encoder(o, a)), t, reduction="sum").item() / t.shape[1]
    return total / max(1, n)


def _train(encoder: nn.Module, decoder: nn.Module, data: SyntheticTransitions, *, epochs: int,
           batch_size: int, lr: float, weight_decay: float, seed: int, device: th.device,
           scale: tuple[np.ndarray, np.ndarray], progress: bool) -> float:
    """Epochs of AdamW on the MSE; chunk order and rows within a chunk shuffled per epoch."""
    from tqdm.auto import tqdm

    params = [*encoder.parameters(), *decoder.parameters()]
    optimizer = th.optim.AdamW(params, lr=lr, weight_decay=weight_decay, fused=True)  # same math, ~4x faster step
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))  # not the data's stream
    encoder.train(), decoder.train()
    bar = tqdm(total=data.n_used * epochs, disable=not progress, unit="sample", unit_scale=True,
               desc="ProDVI pretraining", dynamic_ncols=True)
    last_epoch_loss = float("nan")
    try:
        for epoch in range(epochs):
            loss_sum, n_batches = th.zeros((), device=device), 0
            for index in rng.permutation(data.n_chunks):
                obs, act, target = data.chunk(int(index))
                if len(obs) == 0:
                    continue
                o, a, t = (th.as_tensor(x, device=device)
                           for x in (obs, scale_actions(act, *scale), target))
                order = th.as_tensor(rng.permutation(len(o)), device=device)
                shown = 0  # rows of this chunk already counted on the bar
                for s in range(0, len(o), batch_size):
                    rows = order[s:s + batch_size]
                    loss = F.mse_loss(decoder(encoder(o[rows], a[rows])), t[rows])
                    optimizer.zero_grad(set_to_none=True)
                    loss.backward()
                    optimizer.step()
                    loss_sum += loss.detach()
                    n_batches += 1
                    if n_batches % 200 == 0:  # .item() syncs: not on every step
                        bar.update(min(len(o), s + batch_size) - shown)
                        shown = min(len(o), s + batch_size)
                        bar.set_postfix(epoch=epoch + 1, loss=f"{loss_sum.item() / n_batches:.4f}")
                bar.update(len(o) - shown)
                del obs, act, target, o, a, t, order  # release this chunk before the next is built
            last_epoch_loss = loss_sum.item() / max(1, n_batches)
            bar.set_postfix(epoch=epoch + 1, loss=f"{last_epoch_loss:.4f}")
    finally:
        bar.close()
    return last_epoch_loss


def pretrain_state_action_modules(
    prior: Any, hidden_dim: int, z_dim: int, config: DistillConfig = DistillConfig(), *,
    device: th.device | str = "cpu", progress: bool = True, sandbox_kwargs: dict[str, Any] | None = None,
    encoder_action_bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[StateActionEncoder, ObservationDecoder, PretrainReport]:
    """Build the synthetic dataset of ``prior`` in the sandbox and pretrain encoder + decoder.

    No model and no cache: :func:`pretrain_from_prior` adds those. ``prior`` needs ``source``,
    ``obs_dim``, ``act_dim``, ``action_low`` and ``action_high`` (the bounds actions are drawn
    from); ``encoder_action_bounds`` are the bounds mapped to [-1, 1] for the encoder (default:
    the prior's). ``sandbox_kwargs`` go to :class:`~sb3_prodvi.sandbox.PriorSandbox`.
    """
    started = time.perf_counter()
    device = th.device(device)
    low, high = prior.action_low, prior.action_high
    scale = encoder_action_bounds or (low, high)
    encoder, decoder = _fresh_modules(prior.obs_dim, prior.act_dim, hidden_dim, z_dim, config.seed)
    encoder.to(device), decoder.to(device)
    with PriorSandbox(prior.source, prior.obs_dim, prior.act_dim, action_low=low, action_high=high,
                      **(sandbox_kwargs or {})) as sandbox:
        data = SyntheticTransitions(sandbox, config.n_synthetic, config.seed, low, high, obs_clip=config.obs_clip,
                                    chunk_bytes=config.chunk_bytes, max_ram_bytes=config.max_ram_bytes)
        from tqdm.auto import tqdm

        with tqdm(total=data.n, disable=not progress, unit="sample", unit_scale=True,
                  desc="ProDVI synthetic data", dynamic_ncols=True) as bar:
            stats = data.fit_statistics(progress=bar.update)
        final_loss = _train(encoder, decoder, data, epochs=config.epochs, batch_size=config.batch_size,
                            lr=config.learning_rate, weight_decay=config.weight_decay, seed=config.seed,
                            device=device, progress=progress,
                            scale=(np.asarray(scale[0], np.float64), np.asarray(scale[1], np.float64)))
    summary = stats.summary()
    report = PretrainReport(
        n_requested=data.n, n_used=data.n_used, n_failed=data.n_failed, epochs=config.epochs,
        final_loss=final_loss, seconds=time.perf_counter() - started, cache_hit=False, cache_path=None,
        alpha=1.0, seed=config.seed, target_mean=summary["mean"], target_std=summary["std"],
        n_constant_dims=stats.n_constant, in_memory=data.in_memory,
        sandbox_mode="/".join(sorted(data.modes)), errors=list(data.errors))
    return encoder, decoder, report


# --- the entry point -----------------------------------------------------------------------------

def _model_dims(model: Any) -> tuple[int, int, int, int]:
    """(obs_dim, act_dim, hidden_dim, z_dim) of a ProDVI model's encoder-critic."""
    critic = getattr(model, "critic", None)
    if critic is None or not hasattr(critic, "state_action_modules"):
        raise ValueError(f"pretrain_from_prior needs a ProDVITD3 / ProDVISAC model (an encoder-critic), "
                         f"got {type(model).__name__}")
    from stable_baselines3.common.preprocessing import get_action_dim, get_flattened_obs_dim

    obs_dim, act_dim = get_flattened_obs_dim(model.observation_space), get_action_dim(model.action_space)
    hidden_dim = int(getattr(model.policy, "hidden_dim", critic.decoder.net[0].out_features))
    z_dim = int(getattr(model.policy, "z_dim", critic.decoder.net[0].in_features))
    return obs_dim, act_dim, hidden_dim, z_dim


def pretrain_from_prior(
    model: Any, prior: Any, *, n_synthetic: int = PRODVI.n_synthetic, epochs: int = PRODVI.epochs,
    alpha: float = PRODVI.shrink_alpha, seed: int = 0, batch_size: int = PRODVI.batch_size,
    learning_rate: float = PRODVI.learning_rate, weight_decay: float = PRODVI.weight_decay,
    cache_dir: str | os.PathLike | None = None, use_cache: bool = True, progress: bool = True,
    sandbox_kwargs: dict[str, Any] | None = None, max_ram_bytes: int = MAX_RAM_BYTES,
) -> PretrainReport:
    """Distil ``prior`` into ``model``'s state-action encoder (SPEC §3.6–3.9, Algorithm 1).

    Pretrains (or loads from the cache) an encoder+decoder of the model's critic shapes on
    ``n_synthetic`` synthetic transitions for ``epochs`` epochs, then sets the online and target
    encoders to ``alpha * pretrained + (1 - alpha) * fresh``. The decoder stays as it is.
    Call it before training (the critic optimiser's moments are not reset). Sets
    ``model.prior_info`` (env id, k, content hash, the settings used, the report), which is
    saved with the model.

    :param prior: a :class:`~sb3_prodvi.prior.store.Prior` (``load_prior("Hopper-v5")``).
    :param seed: seeds the synthetic data, the pretrained network's initialisation and the
        shuffling (part of the cache key); θ₀ comes from the caller's torch RNG.
    :param cache_dir: default ``$PRODVI_CACHE`` or ``~/.cache/sb3_prodvi/pretrained``.
    :param sandbox_kwargs: passed to :class:`~sb3_prodvi.sandbox.PriorSandbox`
        (``timeout``, ``n_workers``, ``max_failure_rate``, ...).
    :param max_ram_bytes: keep the float32 targets in RAM up to this size (else regenerate them).
    :raises ValueError: dims of prior and model differ; alpha outside [0, 1]; n_synthetic,
        epochs or batch_size not positive. :class:`PriorRejected` when the prior fails too often.
    """
    obs_dim, act_dim, hidden_dim, z_dim = _model_dims(model)
    if (prior.obs_dim, prior.act_dim) != (obs_dim, act_dim):
        raise ValueError(f"prior {getattr(prior, 'env_id', '?')} #{getattr(prior, 'k', '?')} has obs_dim={prior.obs_dim}, "
                         f"act_dim={prior.act_dim} but the model's env has obs_dim={obs_dim}, act_dim={act_dim}")
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.number)) or not 0.0 <= float(alpha) <= 1.0:
        raise ValueError(f"alpha must be a number in [0, 1], got {alpha!r}")
    config = DistillConfig(n_synthetic=n_synthetic, epochs=epochs, batch_size=batch_size,
                           learning_rate=learning_rate, weight_decay=weight_decay, seed=seed,
                           max_ram_bytes=max_ram_bytes)
    space = model.action_space
    if not (np.allclose(space.low, prior.action_low) and np.allclose(space.high, prior.action_high)):
        warnings.warn(f"the prior's action bounds {prior.action_low}..{prior.action_high} differ from the "
                      f"env's {space.low}..{space.high}; sampling the prior's", stacklevel=2)
    device = model.device
    # keyed by what runs below: this source, these bounds (not the hash meta.json claims)
    fields = pretraining_fields(prior.source, getattr(prior, "description", ""), obs_dim, act_dim, hidden_dim,
                                z_dim, config, (prior.action_low, prior.action_high), (space.low, space.high),
                                sandbox_kwargs)
    path = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    path = path / f"{cache_key(fields)}.pt"

    started = time.perf_counter()
    encoder, decoder = _fresh_modules(obs_dim, act_dim, hidden_dim, z_dim, config.seed)
    encoder.to(device), decoder.to(device)
    for ours, theirs in ((encoder, model.critic.encoder), (decoder, model.critic.decoder)):
        if {k: v.shape for k, v in ours.state_dict().items()} != {k: v.shape for k, v in theirs.state_dict().items()}:
            raise ValueError(f"the model's {type(theirs).__name__} is not the standard architecture "
                             f"(hidden_dim={hidden_dim}, z_dim={z_dim}): cannot distil into it")
    cached = load_cached(path, fields, encoder, decoder) if use_cache else None
    if cached is not None:
        report = PretrainReport(**{**cached, "cache_hit": True, "cache_path": str(path)})
    else:
        encoder, decoder, report = pretrain_state_action_modules(
            prior, hidden_dim, z_dim, config, device=device, progress=progress, sandbox_kwargs=sandbox_kwargs,
            encoder_action_bounds=(space.low, space.high))
        if use_cache and save_cached(path, fields, encoder, decoder, asdict(report)):
            report.cache_path = str(path)

    critic, target = model.critic, model.critic_target
    fresh = StateActionEncoder(obs_dim, act_dim, hidden_dim, z_dim).to(device)  # θ₀, the caller's RNG
    critic.encoder.load_state_dict(shrink_and_perturb(encoder, fresh, float(alpha)))
    _refresh_spectral_norm(critic.encoder, obs_dim + act_dim, device)
    target.encoder.load_state_dict(critic.encoder.state_dict())
    report.alpha, report.seconds = float(alpha), time.perf_counter() - started
    settings = {**asdict(config), "alpha": float(alpha), "use_cache": bool(use_cache),
                "cache_dir": None if cache_dir is None else str(cache_dir),
                "sandbox_kwargs": dict(sandbox_kwargs or {})}
    model.prior_info = {"env_id": getattr(prior, "env_id", None), "k": getattr(prior, "k", None),
                        "content_hash": getattr(prior, "content_hash", None),
                        "program_sha256": fields["program_sha256"], "kwargs": settings,
                        "report": report.summary()}
    return report


def apply_prior(model: Any, prior: Any, prior_kwargs: dict[str, Any] | None) -> dict[str, Any] | None:
    """What ``ProDVITD3(..., prior=, prior_kwargs=)`` runs after ``_setup_model``.

    Returns the ``prior_info`` dict saved with the model (env id, k, content hash, the settings
    used, report summary; see :func:`pretrain_from_prior`), or None without a prior. ``seed``
    defaults to the model's seed (else 0).
    """
    kwargs = dict(prior_kwargs or {})
    if prior is None:
        if kwargs:
            raise ValueError(f"prior_kwargs {sorted(kwargs)} given without a prior")
        return None
    if not hasattr(prior, "source") or not hasattr(prior, "content_hash"):
        raise ValueError(f"prior must be a Prior from sb3_prodvi.load_prior(...), got {type(prior).__name__}")
    allowed = set(inspect.signature(pretrain_from_prior).parameters) - {"model", "prior"}
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise ValueError(f"unknown prior_kwargs {unknown}; accepted: {', '.join(sorted(allowed))}")
    if kwargs.get("seed") is None:
        kwargs["seed"] = int(model.seed) if model.seed is not None and model.seed >= 0 else 0
    pretrain_from_prior(model, prior, **kwargs)
    return model.prior_info
