"""Prior distillation (docs/method.rst, 'Distillation'; paper "Dynamics Prior Distillation" and Algorithm 1).

:func:`pretrain_from_prior` runs the prior program in the sandbox on random inputs
(:mod:`sb3_prodvi.distill.synthetic`), pretrains a copy of the model's state-action encoder and
decoder on ``MSE(d(f(o, a)), õ')`` with AdamW, and initialises the model's encoder with
``theta_init = alpha * theta_bar + (1 - alpha) * theta_0`` (:func:`shrink_and_perturb`, ``alpha = shrink_alpha``). The shape:

* :func:`distil_prior` (model, prior, :class:`DistillConfig`) is the one implementation;
  :func:`apply_prior` (what ``prior=`` / ``prior_kwargs=`` run) and :func:`pretrain_from_prior`
  (the same by keyword arguments) call it.
* :func:`pretrained_modules` is the cache-or-train step, shared with the probe study; below it
  :func:`pretrain_state_action_modules` trains (no cache, no model).

Choices:

* **Pretrained networks**: new :class:`StateActionEncoder` / :class:`ObservationDecoder` of the
  critic's shapes, initialised under ``torch.manual_seed(seed)`` inside a forked RNG, so the
  result depends only on the cache key and the caller's torch RNG is untouched.
* **Actions**: the prior gets ``a ~ U(low, high)`` in the env's units; the encoder gets the same
  action rescaled to [-1, 1], which is what the critic sees online (SB3 stores scaled actions).
* **Encoder only**: following Algorithm 1, only the encoder starts from ``theta_init``; the online
  decoder keeps its fresh initialisation. The pretrained decoder is kept in the cache (the probe
  study uses it). Online and target encoders both receive ``theta_init``.
* **Spectral norm**: parameters (``parametrizations.weight.original``, biases) are interpolated;
  the ``_u`` / ``_v`` buffers are power-iteration estimates, not parameters: the pretrained ones
  are kept, then :func:`pretrain_from_prior` runs a few power iterations on ``theta_init`` so the
  target critic (eval mode: no iterations) does not use stale estimates.
* **Cache**: the pre-shrink encoder+decoder state_dicts, keyed by :func:`cache_key` of what
  actually runs (:func:`~sb3_prodvi.distill.cache.pretraining_fields`), in
  ``cache_dir`` / ``$PRODVI_CACHE`` / ``~/.cache/sb3_prodvi/pretrained``; written atomically
  (temporary file + rename); an unreadable or mismatching file is ignored and rebuilt.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import time
import warnings
from dataclasses import asdict
from dataclasses import fields as dataclass_fields
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from torch import nn

from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder
from sb3_prodvi.common.normalize import find_normmethod
from sb3_prodvi.distill.cache import cache_key, default_cache_dir, load_cached, pretraining_fields, save_cached
from sb3_prodvi.distill.config import DistillConfig
from sb3_prodvi.distill.report import PretrainReport
from sb3_prodvi.distill.synthetic import SyntheticTransitions, scale_actions
from sb3_prodvi.hyperparams import PRODVI, SANDBOX, SYNTHETIC, SandboxSettings
from sb3_prodvi.sandbox import PriorSandbox

__all__ = [
    "DistillConfig",
    "PretrainReport",
    "apply_prior",
    "cache_key",
    "default_cache_dir",
    "distil_prior",
    "fresh_modules",
    "pretrain_from_prior",
    "pretrain_state_action_modules",
    "pretrained_modules",
    "shrink_and_perturb",
    "synthetic_loss",
]

_PAPER_CONFIG = DistillConfig()  # the paper's distillation (a frozen dataclass: safe as a default)
_POWER_ITERATIONS = 20  # refresh of the SN u/v estimates after shrink-and-perturb


# --- shrink-and-perturb (the one implementation) ----------------------------------------------


def shrink_and_perturb(pretrained: nn.Module, fresh: nn.Module, shrink_alpha: float) -> dict[str, th.Tensor]:
    """``theta_init = alpha * theta_bar + (1 - alpha) * theta_0`` (``alpha = shrink_alpha``) as a
    state_dict for a module shaped like ``pretrained``.

    ``fresh`` holds theta_0, a new draw from the network's own initialiser, of the same architecture.
    Parameters (for spectral-norm layers: ``parametrizations.weight.original``) are
    interpolated; buffers (the SN ``_u`` / ``_v`` power-iteration estimates) are the pretrained
    ones. Neither input is modified.
    """
    if not 0.0 <= float(shrink_alpha) <= 1.0:
        raise ValueError(f"shrink_alpha must be in [0, 1], got {shrink_alpha}")
    fresh_params = dict(fresh.named_parameters())
    pre_params = dict(pretrained.named_parameters())
    if fresh_params.keys() != pre_params.keys() or any(fresh_params[k].shape != p.shape for k, p in pre_params.items()):
        raise ValueError("shrink_and_perturb needs two modules of the same architecture")
    state = {k: v.detach().clone() for k, v in pretrained.state_dict().items()}
    with th.no_grad():
        for name, p in pre_params.items():
            state[name] = shrink_alpha * p.detach() + (1.0 - shrink_alpha) * fresh_params[name].detach().to(p.device)
    return state


def _refresh_spectral_norm(module: StateActionEncoder, in_dim: int, device: th.device) -> None:
    """Run power iterations (train-mode forwards, no grad) so SN u/v match the weights."""
    was_training = module.training
    module.train()
    with th.no_grad():
        dummy = th.zeros(1, in_dim, device=device)
        for _ in range(_POWER_ITERATIONS):
            module.net(dummy)
    module.train(was_training)


# --- pretraining ---------------------------------------------------------------------------------


def fresh_modules(
    obs_dim: int, act_dim: int, hidden_dim: int, z_dim: int, seed: int | None
) -> tuple[StateActionEncoder, ObservationDecoder]:
    """A new encoder + decoder pair; with a ``seed``, drawn under ``manual_seed(seed)`` in a forked
    torch RNG (the caller's is untouched), else from the caller's RNG."""
    ctx = th.random.fork_rng(devices=[]) if seed is not None else contextlib.nullcontext()
    with ctx:
        if seed is not None:
            th.manual_seed(seed)
        return StateActionEncoder(obs_dim, act_dim, hidden_dim, z_dim), ObservationDecoder(z_dim, obs_dim, hidden_dim)


def synthetic_loss(
    encoder: nn.Module, decoder: nn.Module, obs: np.ndarray, act: np.ndarray, target: np.ndarray, batch_size: int = 4096
) -> float:
    """Mean MSE of ``decoder(encoder(obs, act))`` vs ``target`` (numpy float32 arrays).

    ``act`` must be on the encoder's [-1, 1] scale. Used for held-out checks and the probe study.
    """
    device = next(encoder.parameters()).device
    total, n = 0.0, len(obs)
    with th.no_grad():
        for s in range(0, n, batch_size):
            o, a, t = (th.as_tensor(x[s : s + batch_size], device=device) for x in (obs, act, target))
            total += F.mse_loss(decoder(encoder(o, a)), t, reduction="sum").item() / t.shape[1]
    return total / max(1, n)


def _train(
    encoder: nn.Module,
    decoder: nn.Module,
    data: SyntheticTransitions,
    *,
    epochs: int,
    batch_size: int,
    lr: float,
    weight_decay: float,
    seed: int,
    device: th.device,
    scale: tuple[np.ndarray, np.ndarray],
    progress: bool,
) -> float:
    """Epochs of AdamW on the MSE; block order and rows within a block shuffled per epoch."""
    from tqdm.auto import tqdm

    params = [*encoder.parameters(), *decoder.parameters()]
    optimizer = th.optim.AdamW(params, lr=lr, weight_decay=weight_decay, fused=True)  # same math, ~4x faster step
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))  # not the data's stream
    encoder.train(), decoder.train()
    bar = tqdm(
        total=data.n_used * epochs,
        disable=not progress,
        unit="sample",
        unit_scale=True,
        desc="ProDVI pretraining",
        dynamic_ncols=True,
    )
    last_epoch_loss = float("nan")
    try:
        for epoch in range(epochs):
            loss_sum, n_batches = th.zeros((), device=device), 0
            for index in rng.permutation(data.n_blocks):
                obs, act, target = data.block(int(index))
                if len(obs) == 0:
                    continue
                o, a, t = (th.as_tensor(x, device=device) for x in (obs, scale_actions(act, *scale), target))
                order = th.as_tensor(rng.permutation(len(o)), device=device)
                shown = 0  # rows of this block already counted on the bar
                for s in range(0, len(o), batch_size):
                    rows = order[s : s + batch_size]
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
                del obs, act, target, o, a, t, order  # release this block before the next is built
            last_epoch_loss = loss_sum.item() / max(1, n_batches)
            bar.set_postfix(epoch=epoch + 1, loss=f"{last_epoch_loss:.4f}")
    finally:
        bar.close()
    return last_epoch_loss


def pretrain_state_action_modules(
    prior: Any,
    hidden_dim: int,
    z_dim: int,
    config: DistillConfig = _PAPER_CONFIG,
    *,
    device: th.device | str = "cpu",
    progress: bool = True,
    sandbox: SandboxSettings = SANDBOX,
    n_workers: int | None = None,
    encoder_action_bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[StateActionEncoder, ObservationDecoder, PretrainReport]:
    """Build the synthetic dataset of ``prior`` in the sandbox and pretrain encoder + decoder.

    No model and no cache: :func:`pretrained_modules` adds the cache, :func:`distil_prior` the
    model. ``prior`` needs ``source``, ``obs_dim``, ``act_dim``, ``action_low`` and
    ``action_high`` (the bounds actions are drawn from); ``encoder_action_bounds`` are the bounds
    mapped to [-1, 1] for the encoder (default: the prior's). ``sandbox`` and ``n_workers`` go to
    :class:`~sb3_prodvi.sandbox.PriorSandbox`.
    """
    started = time.perf_counter()
    config = config.with_clip()  # NORM.clip_obs unless the config says
    device = th.device(device)
    low, high = prior.action_low, prior.action_high
    scale = encoder_action_bounds or (low, high)
    encoder, decoder = fresh_modules(prior.obs_dim, prior.act_dim, hidden_dim, z_dim, config.seed)
    encoder.to(device), decoder.to(device)
    with PriorSandbox(
        prior.source, prior.obs_dim, prior.act_dim, settings=sandbox, action_low=low, action_high=high, n_workers=n_workers
    ) as box:
        data = SyntheticTransitions(
            box,
            config.n_synthetic,
            config.seed,
            low,
            high,
            obs_clip=config.clip,
            block_bytes=config.chunk_bytes,
            max_ram_bytes=config.max_ram_bytes,
        )
        from tqdm.auto import tqdm

        with tqdm(
            total=data.n,
            disable=not progress,
            unit="sample",
            unit_scale=True,
            desc="ProDVI synthetic data",
            dynamic_ncols=True,
        ) as bar:
            stats = data.fit_statistics(progress=bar.update)
        final_loss = _train(
            encoder,
            decoder,
            data,
            epochs=config.epochs,
            batch_size=config.batch_size,
            lr=config.learning_rate,
            weight_decay=config.weight_decay,
            seed=config.seed,
            device=device,
            progress=progress,
            scale=(np.asarray(scale[0], np.float64), np.asarray(scale[1], np.float64)),
        )
    summary = stats.summary()
    report = PretrainReport(
        n_requested=data.n,
        n_used=data.n_used,
        n_failed=data.n_failed,
        epochs=config.epochs,
        final_loss=final_loss,
        seconds=time.perf_counter() - started,
        cache_hit=False,
        cache_path=None,
        shrink_alpha=1.0,
        seed=config.seed,
        target_mean=summary["mean"],
        target_std=summary["std"],
        n_constant_dims=stats.n_constant,
        in_memory=data.in_memory,
        sandbox_mode="/".join(sorted(data.modes)),
        errors=list(data.errors),
    )
    return encoder, decoder, report


def pretrained_modules(
    prior: Any,
    hidden_dim: int,
    z_dim: int,
    config: DistillConfig,
    *,
    encoder_action_bounds: tuple[np.ndarray, np.ndarray],
    sandbox: SandboxSettings = SANDBOX,
    n_workers: int | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    progress: bool = True,
    device: th.device | str = "cpu",
) -> tuple[StateActionEncoder, ObservationDecoder, PretrainReport]:
    """The pre-shrink encoder + decoder of ``prior``: loaded from the cache, else pretrained
    (:func:`pretrain_state_action_modules`) and cached. ``report.cache_hit`` says which.

    Keyed by :func:`~sb3_prodvi.distill.cache.pretraining_fields` of what runs: this source,
    these widths, ``config``, the prior's action bounds and ``encoder_action_bounds`` (those the
    encoder maps to [-1, 1]: the env's). ``cache_dir`` defaults to ``$PRODVI_CACHE`` or
    ``~/.cache/sb3_prodvi/pretrained``. A ``config`` without ``obs_clip`` distils at ``NORM.clip_obs``.
    """
    config = config.with_clip()
    fields = pretraining_fields(
        prior.source,
        getattr(prior, "description", ""),
        prior.obs_dim,
        prior.act_dim,
        hidden_dim,
        z_dim,
        config,
        (prior.action_low, prior.action_high),
        encoder_action_bounds,
    )
    path = (Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()) / f"{cache_key(fields)}.pt"
    encoder, decoder = fresh_modules(prior.obs_dim, prior.act_dim, hidden_dim, z_dim, config.seed)
    encoder.to(device), decoder.to(device)
    cached = load_cached(path, fields, encoder, decoder) if use_cache else None
    if cached is not None:
        return encoder, decoder, PretrainReport.from_cache_entry(cached, path)
    encoder, decoder, report = pretrain_state_action_modules(
        prior,
        hidden_dim,
        z_dim,
        config,
        device=device,
        progress=progress,
        sandbox=sandbox,
        n_workers=n_workers,
        encoder_action_bounds=encoder_action_bounds,
    )
    if use_cache and save_cached(path, fields, encoder, decoder, asdict(report)):
        report.cache_path = str(path)
    return encoder, decoder, report


# --- into a model ---------------------------------------------------------------------------------


def _model_dims(model: Any) -> tuple[int, int, int, int]:
    """(obs_dim, act_dim, hidden_dim, z_dim) of a ProDVI model's encoder-critic."""
    critic = getattr(model, "critic", None)
    if critic is None or not hasattr(critic, "state_action_modules"):
        raise ValueError(
            f"pretrain_from_prior needs a ProDVITD3 / ProDVISAC model (an encoder-critic), got {type(model).__name__}"
        )
    from stable_baselines3.common.preprocessing import get_action_dim, get_flattened_obs_dim

    obs_dim, act_dim = get_flattened_obs_dim(model.observation_space), get_action_dim(model.action_space)
    hidden_dim = int(getattr(model.policy, "hidden_dim", critic.decoder.net[0].out_features))
    z_dim = int(getattr(model.policy, "z_dim", critic.decoder.net[0].in_features))
    return obs_dim, act_dim, hidden_dim, z_dim


def _check_distillable(model: Any, prior: Any, shrink_alpha: Any) -> tuple[int, int, int, int]:
    """The model's dims, after refusing a prior of other dims, a shrink_alpha outside [0, 1] and
    a critic that is not the standard architecture (before anything is pretrained)."""
    obs_dim, act_dim, hidden_dim, z_dim = dims = _model_dims(model)
    if (prior.obs_dim, prior.act_dim) != (obs_dim, act_dim):
        raise ValueError(
            f"prior {getattr(prior, 'env_id', '?')} #{getattr(prior, 'k', '?')} has obs_dim={prior.obs_dim}, "
            f"act_dim={prior.act_dim} but the model's env has obs_dim={obs_dim}, act_dim={act_dim}"
        )
    if (
        isinstance(shrink_alpha, bool)
        or not isinstance(shrink_alpha, (int, float, np.number))
        or not 0.0 <= float(shrink_alpha) <= 1.0
    ):
        raise ValueError(f"shrink_alpha must be a number in [0, 1], got {shrink_alpha!r}")
    standard = fresh_modules(obs_dim, act_dim, hidden_dim, z_dim, seed=0)  # seeded: the caller's RNG is untouched
    for ours, theirs in zip(standard, (model.critic.encoder, model.critic.decoder), strict=True):
        if {k: v.shape for k, v in ours.state_dict().items()} != {k: v.shape for k, v in theirs.state_dict().items()}:
            raise ValueError(
                f"the model's {type(theirs).__name__} is not the standard architecture "
                f"(hidden_dim={hidden_dim}, z_dim={z_dim}): cannot distil into it"
            )
    return dims


def distil_prior(
    model: Any,
    prior: Any,
    config: DistillConfig | None = None,
    *,
    shrink_alpha: float = PRODVI.shrink_alpha,
    sandbox: SandboxSettings = SANDBOX,
    n_workers: int | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    progress: bool = True,
) -> PretrainReport:
    """Distil ``prior`` into ``model``'s state-action encoder (docs/method.rst, 'Distillation'; Algorithm 1).

    Gets the pre-shrink encoder+decoder of the model's critic shapes (:func:`pretrained_modules`:
    the cache, else ``config.n_synthetic`` synthetic transitions for ``config.epochs`` epochs),
    then sets the online and target encoders to ``shrink_alpha * pretrained + (1 - shrink_alpha)
    * fresh``. The decoder stays as it is. Call it before training (the critic optimiser's moments
    are not reset). Sets ``model.prior_info`` (env id, k, content hash, the settings used, the
    report), which is saved with the model.

    :param prior: a :class:`~sb3_prodvi.prior.store.Prior` (``load_prior("Hopper-v5")``).
    :param config: what determines the pretrained weights (default ``DistillConfig()``, the paper's;
        its ``seed`` seeds the synthetic data, the pretrained network's initialisation and the
        shuffling); theta_0 comes from the caller's torch RNG. Without its own ``obs_clip`` the
        synthetic data is clipped as the model's NormMethod env clips (else ``NORM.clip_obs``).
    :param sandbox: the sandbox's settings (wall clock, memory, failure limit, ...), ``n_workers``
        its worker count; neither is part of the cache key.
    :raises ValueError: dims of prior and model differ; shrink_alpha outside [0, 1].
        :class:`PriorRejected` when the prior fails too often.
    """
    config = DistillConfig() if config is None else config
    if not isinstance(config, DistillConfig):
        raise TypeError(f"config must be a DistillConfig, got {type(config).__name__}")
    obs_dim, act_dim, hidden_dim, z_dim = _check_distillable(model, prior, shrink_alpha)
    norm = find_normmethod(model.env) if getattr(model, "env", None) is not None else None
    config = config.with_clip(None if norm is None else float(norm.clip_obs))  # the space the normaliser makes
    space = model.action_space
    if not (np.allclose(space.low, prior.action_low) and np.allclose(space.high, prior.action_high)):
        warnings.warn(
            f"the prior's action bounds {prior.action_low}..{prior.action_high} differ from the "
            f"env's {space.low}..{space.high}; sampling the prior's",
            stacklevel=2,
        )
    started, device = time.perf_counter(), model.device
    encoder, _, report = pretrained_modules(
        prior,
        hidden_dim,
        z_dim,
        config,
        encoder_action_bounds=(space.low, space.high),
        sandbox=sandbox,
        n_workers=n_workers,
        cache_dir=cache_dir,
        use_cache=use_cache,
        progress=progress,
        device=device,
    )

    critic, target = model.critic, model.critic_target
    fresh = StateActionEncoder(obs_dim, act_dim, hidden_dim, z_dim).to(device)  # theta_0, the caller's RNG
    critic.encoder.load_state_dict(shrink_and_perturb(encoder, fresh, float(shrink_alpha)))
    _refresh_spectral_norm(critic.encoder, obs_dim + act_dim, device)
    target.encoder.load_state_dict(critic.encoder.state_dict())
    report.shrink_alpha, report.seconds = float(shrink_alpha), time.perf_counter() - started
    settings = {
        **asdict(config),
        "shrink_alpha": float(shrink_alpha),
        "use_cache": bool(use_cache),
        "cache_dir": None if cache_dir is None else str(cache_dir),
        "sandbox": asdict(sandbox),
        "n_workers": n_workers,
    }
    model.prior_info = {
        "env_id": getattr(prior, "env_id", None),
        "k": getattr(prior, "k", None),
        "content_hash": getattr(prior, "content_hash", None),
        "program_sha256": hashlib.sha256(prior.source.encode("utf-8")).hexdigest(),
        "kwargs": settings,
        "report": report.summary(),
    }
    return report


def pretrain_from_prior(
    model: Any,
    prior: Any,
    *,
    n_synthetic: int = PRODVI.n_synthetic,
    epochs: int = PRODVI.epochs,
    shrink_alpha: float = PRODVI.shrink_alpha,
    seed: int = 0,
    batch_size: int = PRODVI.batch_size,
    learning_rate: float = PRODVI.learning_rate,
    weight_decay: float = PRODVI.weight_decay,
    max_ram_bytes: int = SYNTHETIC.max_ram_bytes,
    sandbox: SandboxSettings = SANDBOX,
    n_workers: int | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    progress: bool = True,
    alpha: float | None = None,
) -> PretrainReport:
    """:func:`distil_prior` by keyword arguments: the :class:`DistillConfig` fields and
    :func:`distil_prior`'s options by name (this signature is pinned by
    ``tests/test_formulas_distill.py``). Defaults are the paper's.

    :param alpha: the old name of ``shrink_alpha``, refused with a message that says so (as
        ``prior_kwargs``, ``--alpha`` and ``sweep.json`` refuse or upgrade it).
    :raises ValueError: as :func:`distil_prior`, a config field out of range, and ``alpha``.
    """
    if alpha is not None:
        raise ValueError(_RENAMED_PRIOR_KWARGS["alpha"])
    config = DistillConfig(
        n_synthetic=n_synthetic,
        epochs=epochs,
        batch_size=batch_size,
        learning_rate=learning_rate,
        weight_decay=weight_decay,
        seed=seed,
        max_ram_bytes=max_ram_bytes,
    )
    return distil_prior(
        model,
        prior,
        config,
        shrink_alpha=shrink_alpha,
        sandbox=sandbox,
        n_workers=n_workers,
        cache_dir=cache_dir,
        use_cache=use_cache,
        progress=progress,
    )


_RUN_OPTIONS = ("shrink_alpha", "sandbox", "n_workers", "cache_dir", "use_cache", "progress")
_RENAMED_PRIOR_KWARGS = {
    "alpha": "'alpha' is now 'shrink_alpha'",
    "sandbox_kwargs": "'sandbox_kwargs' is now 'sandbox' (a SandboxSettings) and 'n_workers'",
}


def apply_prior(model: Any, prior: Any, prior_kwargs: dict[str, Any] | None) -> dict[str, Any] | None:
    """What ``ProDVITD3(..., prior=, prior_kwargs=)`` runs after ``_setup_model``.

    ``prior_kwargs`` names :class:`DistillConfig` fields (``n_synthetic``, ``epochs``, ``seed``,
    ...) and :func:`distil_prior`'s options (``shrink_alpha``, ``sandbox``, ``n_workers``,
    ``cache_dir``, ``use_cache``, ``progress``). ``seed`` defaults to the model's seed (else 0),
    ``obs_clip`` to the clip of the model's NormMethod env (else ``NORM.clip_obs``; :func:`distil_prior`).
    Returns the ``prior_info`` dict saved with the model (see :func:`distil_prior`), or None
    without a prior.
    """
    kwargs = dict(prior_kwargs or {})
    if prior is None:
        if kwargs:
            raise ValueError(f"prior_kwargs {sorted(kwargs)} given without a prior")
        return None
    if not hasattr(prior, "source") or not hasattr(prior, "content_hash"):
        raise ValueError(f"prior must be a Prior from sb3_prodvi.load_prior(...), got {type(prior).__name__}")
    for old, message in _RENAMED_PRIOR_KWARGS.items():
        if old in kwargs:
            raise ValueError(f"prior_kwargs {message}")
    allowed = {f.name for f in dataclass_fields(DistillConfig)} | set(_RUN_OPTIONS)
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise ValueError(f"unknown prior_kwargs {unknown}; accepted: {', '.join(sorted(allowed))}")
    if kwargs.get("seed") is None:
        kwargs["seed"] = int(model.seed) if model.seed is not None and model.seed >= 0 else 0
    options = {name: kwargs.pop(name) for name in _RUN_OPTIONS if name in kwargs}
    distil_prior(model, prior, DistillConfig(**kwargs), **options)
    return model.prior_info
