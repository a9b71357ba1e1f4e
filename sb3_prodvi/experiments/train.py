"""One training run, the paper's protocol at any budget: train, evaluate periodically, report.

Used by ``prodvi train``. Everything a run produces goes to ``out/``: the model (also saved at
every evaluation, so a crash loses at most ``eval_freq`` steps), ``evaluations.npz`` (SB3's
EvalCallback format), monitor csvs, ``config.json`` and ``result.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prodvi.hyperparams import EVAL_EPISODES, EVAL_FREQ

ALGOS = ("prodvi_td3", "prodvi_sac", "deep_td3", "deep_sac")


def algorithm_class(name: str) -> type:
    """The algorithm class for a ``--algo`` name."""
    if name not in ALGOS:
        raise ValueError(f"unknown algorithm {name!r}; choose one of {', '.join(ALGOS)}")
    import sb3_prodvi

    return getattr(sb3_prodvi, {"prodvi_td3": "ProDVITD3", "prodvi_sac": "ProDVISAC", "deep_td3": "DeepTD3", "deep_sac": "DeepSAC"}[name])


@dataclass
class TrainConfig:
    """What defines a run; the rest are the paper's defaults from :mod:`sb3_prodvi.hyperparams`."""

    env_id: str
    algo: str = "prodvi_td3"
    steps: int = 1_000_000
    seed: int = 42
    aux: bool = True
    learning_starts: int | None = None  # None: paper default (25k)
    hidden_dim: int | None = None  # None: paper default (450)
    eval_freq: int = EVAL_FREQ
    eval_episodes: int = EVAL_EPISODES
    device: str = "auto"
    out: str | None = None
    prior_k: int | None = None  # distil shipped prior #k of env_id (ProDVI); None: no prior
    n_synthetic: int | None = None  # None: paper default (7M)
    alpha: float | None = None  # shrink-and-perturb; None: paper default (0.5)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)


def _model_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    kwargs: dict[str, Any] = dict(cfg.algo_kwargs)
    if cfg.learning_starts is not None:
        kwargs["learning_starts"] = cfg.learning_starts
    if cfg.hidden_dim is not None:
        policy_kwargs = dict(kwargs.get("policy_kwargs", {}))
        policy_kwargs["hidden_dim"] = cfg.hidden_dim
        if cfg.algo.startswith("prodvi"):
            policy_kwargs["z_dim"] = cfg.hidden_dim
        kwargs["policy_kwargs"] = policy_kwargs
    if cfg.algo.startswith("prodvi"):
        kwargs["aux"] = cfg.aux
    elif not cfg.aux:
        raise ValueError("--no-aux applies to prodvi_td3 / prodvi_sac only")
    kwargs.update(_prior_kwargs(cfg))
    return kwargs


def _prior_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """``prior=`` / ``prior_kwargs=`` for the algorithm from ``--prior K --synthetic N --alpha A``."""
    if cfg.prior_k is None:
        if cfg.n_synthetic is not None or cfg.alpha is not None:
            raise ValueError("--synthetic and --alpha apply only with --prior K")
        return {}
    if not cfg.algo.startswith("prodvi"):
        raise ValueError("--prior applies to prodvi_td3 / prodvi_sac only")
    from sb3_prodvi.prior.store import load_prior

    prior_kwargs: dict[str, Any] = {}
    if cfg.n_synthetic is not None:
        prior_kwargs["n_synthetic"] = cfg.n_synthetic
    if cfg.alpha is not None:
        prior_kwargs["alpha"] = cfg.alpha
    return {"prior": load_prior(cfg.env_id, cfg.prior_k), "prior_kwargs": prior_kwargs}


def _save_after_eval(path: Path) -> Any:
    """An SB3 callback that saves the model, for ``EvalCallback(callback_after_eval=...)``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class SaveModel(BaseCallback):
        def _on_step(self) -> bool:
            self.model.save(path)
            return True

    return SaveModel()


def run_training(cfg: TrainConfig, progress_bar: bool = True, verbose: int = 0) -> dict[str, Any]:
    """Train one agent and return ``{"final_return", "final_std", "normalized_score", ...}``."""
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

    from sb3_prodvi.envs import make_env
    from sb3_prodvi.scores import normalized_score, reference_scores

    if cfg.steps < 1:
        raise ValueError(f"--steps must be positive, got {cfg.steps}")
    cls = algorithm_class(cfg.algo)
    normalize = cfg.algo.startswith("prodvi")  # Deep-TD3/SAC are vanilla: no normaliser
    out = Path(cfg.out) if cfg.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(json.dumps(asdict(cfg), indent=2, default=str))
    env = make_env(cfg.env_id, seed=cfg.seed, normalize=normalize, monitor_dir=str(out / "monitor") if out else None)
    eval_env = make_env(cfg.env_id, seed=cfg.seed + 10_000, normalize=normalize, training=False)
    model = cls("MlpPolicy", env, seed=cfg.seed, device=cfg.device, verbose=verbose, **_model_kwargs(cfg))
    callback = EvalCallback(
        eval_env,
        eval_freq=max(1, min(cfg.eval_freq, cfg.steps)),
        n_eval_episodes=cfg.eval_episodes,
        deterministic=True,
        log_path=str(out) if out else None,
        best_model_save_path=str(out) if out else None,
        callback_after_eval=_save_after_eval(out / "model.zip") if out else None,
        verbose=0,
    )
    started = time.time()
    model.learn(cfg.steps, callback=callback, progress_bar=progress_bar)
    seconds = time.time() - started
    if out is not None:
        model.save(out / "model.zip")
    sync_envs_normalization(env, eval_env)
    mean, std = evaluate_policy(model, eval_env, n_eval_episodes=cfg.eval_episodes, deterministic=True)
    result: dict[str, Any] = {
        "env_id": cfg.env_id,
        "algo": cfg.algo,
        "seed": cfg.seed,
        "steps": cfg.steps,
        "final_return": float(mean),
        "final_std": float(std),
        "seconds": seconds,
        "steps_per_second": cfg.steps / max(seconds, 1e-9),
    }
    prior_info = getattr(model, "prior_info", None)
    if prior_info:
        report = prior_info["report"]
        result["prior"] = {"k": prior_info["k"], "content_hash": prior_info["content_hash"],
                           **{key: report[key] for key in ("n_used", "n_failed", "epochs", "alpha", "final_loss",
                                                           "seconds", "cache_hit", "cache_path")}}
    try:
        reference_scores(cfg.env_id)
        ref = "deep_sac" if cfg.algo.endswith("sac") else "deep_td3"
        result["normalized_score"] = float(normalized_score(cfg.env_id, mean, reference=ref))
        result["normalized_by"] = ref
    except ValueError:
        pass  # no reference scores for this env (e.g. Pendulum)
    if out is not None:
        (out / "result.json").write_text(json.dumps(result, indent=2))
    env.close()
    eval_env.close()
    return result


def train_from_args(args: argparse.Namespace) -> int:
    """``prodvi train``: run, then print the final evaluation return."""
    cfg = TrainConfig(
        env_id=args.env,
        algo=args.algo,
        steps=args.steps,
        seed=args.seed,
        aux=not args.no_aux,
        learning_starts=args.learning_starts,
        hidden_dim=args.hidden_dim,
        eval_freq=args.eval_freq or EVAL_FREQ,
        eval_episodes=args.eval_episodes,
        device=args.device,
        out=args.out,
        prior_k=getattr(args, "prior", None),
        n_synthetic=getattr(args, "synthetic", None),
        alpha=getattr(args, "alpha", None),
    )
    from sb3_prodvi.sandbox import PriorRejected

    try:
        result = run_training(cfg, progress_bar=True)
    except PriorRejected as exc:
        raise ValueError(f"prior #{cfg.prior_k} of {cfg.env_id} rejected: {exc}") from None
    if "prior" in result:
        p = result["prior"]
        print(f"prior #{p['k']}: {p['n_used']} synthetic transitions ({p['n_failed']} failed), "
              f"pretraining loss {p['final_loss']:.4f}, alpha {p['alpha']}"
              + (" (from the cache)" if p["cache_hit"] else f", {p['seconds']:.1f} s"))
    line = (
        f"{cfg.algo} on {cfg.env_id}, seed {cfg.seed}, {cfg.steps} steps "
        f"({result['steps_per_second']:.1f} steps/s): final evaluation return "
        f"{result['final_return']:.1f} +- {result['final_std']:.1f} over {cfg.eval_episodes} episodes"
    )
    if "normalized_score" in result:
        line += f", {result['normalized_by']}-normalised score {result['normalized_score']:.3f}"
    print(line)
    if cfg.out:
        print(f"model, evaluations and result.json in {cfg.out}")
    return 0 if np.isfinite(result["final_return"]) else 1
