"""Prior distillation into a model (docs/method.rst, 'Distillation'; paper "Dynamics Prior Distillation" and Algorithm 1).

:func:`pretrain_from_prior` runs the prior program in the sandbox on random inputs
(:mod:`sb3_prodvi.distill.synthetic`), pretrains a copy of the model's state-action encoder and
decoder on ``MSE(d(f(o, a)), õ')`` with AdamW (:mod:`sb3_prodvi.distill.training`), and initialises
the model's encoder with ``theta_init = alpha * theta_bar + (1 - alpha) * theta_0``
(:func:`shrink_and_perturb`, ``alpha = shrink_alpha``). The shape:

* :func:`distil_prior` (model, prior, :class:`DistillConfig`) is the one implementation;
  :func:`apply_prior` (what ``prior=`` / ``prior_kwargs=`` run) and :func:`pretrain_from_prior`
  (the same by keyword arguments) call it.
* :func:`~sb3_prodvi.distill.training.pretrained_modules` is the cache-or-train step, shared with
  the probe study; below it :func:`~sb3_prodvi.distill.training.pretrain_state_action_modules`
  trains (no cache, no model). Both are re-exported here, with :func:`fresh_modules` and
  :func:`synthetic_loss`; the pretraining choices (networks, actions, cache) are described in
  :mod:`sb3_prodvi.distill.training`.

Choices:

* **Encoder only**: following Algorithm 1, only the encoder starts from ``theta_init``; the online
  decoder keeps its fresh initialisation. The pretrained decoder is kept in the cache (the probe
  study uses it). Online and target encoders both receive ``theta_init``.
* **Spectral norm**: parameters (``parametrizations.weight.original``, biases) are interpolated;
  the ``_u`` / ``_v`` buffers are power-iteration estimates, not parameters: the pretrained ones
  are kept, then :func:`pretrain_from_prior` runs a few power iterations on ``theta_init`` so the
  target critic (eval mode: no iterations) does not use stale estimates.
"""

from __future__ import annotations

import hashlib
import os
import time
import warnings
from dataclasses import asdict
from dataclasses import fields as dataclass_fields
from typing import Any

import numpy as np
import torch as th
from torch import nn

from sb3_prodvi.common.networks import StateActionEncoder
from sb3_prodvi.common.normalize import find_normmethod
from sb3_prodvi.distill.cache import cache_key, default_cache_dir
from sb3_prodvi.distill.config import DistillConfig
from sb3_prodvi.distill.report import PretrainReport
from sb3_prodvi.distill.training import fresh_modules, pretrain_state_action_modules, pretrained_modules, synthetic_loss
from sb3_prodvi.hyperparams import PRODVI, SANDBOX, SYNTHETIC, SandboxSettings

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
