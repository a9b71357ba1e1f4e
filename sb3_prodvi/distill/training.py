"""Pretraining a prior's state-action encoder and decoder (docs/method.rst, 'Distillation'; paper Algorithm 1).

The pre-shrink half of distillation, with no model involved: :func:`fresh_modules` draws the
networks, :func:`pretrain_state_action_modules` runs the prior program in the sandbox on random
inputs (:mod:`sb3_prodvi.distill.synthetic`) and trains encoder + decoder on
``MSE(d(f(o, a)), õ')`` with AdamW, and :func:`pretrained_modules` is the cache-or-train step
(shared with the probe study). :func:`synthetic_loss` is the held-out MSE.
:mod:`sb3_prodvi.distill.pretrain` puts the result into a model.

Choices:

* **Pretrained networks**: new :class:`StateActionEncoder` / :class:`ObservationDecoder` of the
  critic's shapes, initialised under ``torch.manual_seed(seed)`` inside a forked RNG, so the
  result depends only on the cache key and the caller's torch RNG is untouched.
* **Actions**: the prior gets ``a ~ U(low, high)`` in the env's units; the encoder gets the same
  action rescaled to [-1, 1], which is what the critic sees online (SB3 stores scaled actions).
* **Cache**: the pre-shrink encoder+decoder state_dicts, keyed by :func:`cache_key` of what
  actually runs (:func:`~sb3_prodvi.distill.cache.pretraining_fields`), in
  ``cache_dir`` / ``$PRODVI_CACHE`` / ``~/.cache/sb3_prodvi/pretrained``; written atomically
  (temporary file + rename); an unreadable or mismatching file is ignored and rebuilt.
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from torch import nn

from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder
from sb3_prodvi.distill.cache import cache_key, default_cache_dir, load_cached, pretraining_fields, save_cached
from sb3_prodvi.distill.config import DistillConfig
from sb3_prodvi.distill.report import PretrainReport
from sb3_prodvi.distill.synthetic import SyntheticTransitions, scale_actions
from sb3_prodvi.hyperparams import SANDBOX, SandboxSettings
from sb3_prodvi.sandbox import PriorSandbox

__all__ = ["fresh_modules", "pretrain_state_action_modules", "pretrained_modules", "synthetic_loss"]

_PAPER_CONFIG = DistillConfig()  # the paper's distillation (a frozen dataclass: safe as a default)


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
