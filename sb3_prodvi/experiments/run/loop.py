"""The training loop of one run in a local folder: :func:`train_in_folder`.

What :func:`sb3_prodvi.experiments.run.train.run_training` runs in ``out/`` (the layout:
:mod:`sb3_prodvi.experiments.run.train`; a run at a storage URL runs it in scratch): a resume
checked whole first, ``config.json`` and ``run.json`` recorded, the envs made, the model built or
restored from its checkpoint, SB3's ``EvalCallback`` and the checkpoint writer
(:mod:`sb3_prodvi.experiments.run.callbacks`), the learning, the final evaluation, the last
checkpoint and ``result.json``.
"""

from __future__ import annotations

import contextlib
import json
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, cast

import numpy as np

from sb3_prodvi import registry
from sb3_prodvi.experiments.run.atomic import atomic_text
from sb3_prodvi.experiments.run.config import (
    RESUMABLE_CHANGES,
    TrainConfig,
    algorithm_class,
    check_recorded_settings,
    check_same_config,
    model_kwargs,
    read_config,
)
from sb3_prodvi.experiments.run.log import normalized_return, run_revisions, write_run_info
from sb3_prodvi.hyperparams import settings_record

__all__ = ["train_in_folder"]


def train_in_folder(
    cfg: TrainConfig, out: Path | None, progress_bar: bool, verbose: int, resume: bool, on_checkpoint: Any = None
) -> dict[str, Any]:
    """:func:`run_training` in the local folder ``out``; ``on_checkpoint(step)`` after each checkpoint."""
    from sb3_prodvi.experiments.run import checkpoint as ckpt

    ckpt.check_out_dir(out, resume)
    found = _open_checkpoint_to_resume(cfg, out) if resume and out is not None else None  # resume: out given
    start = found.step if found is not None else 0
    _record_start(cfg, out, start, resume)
    with contextlib.ExitStack() as closing:
        env, eval_env = _make_envs(cfg, out, start, resume, closing)
        model = (
            _restore_model(cfg, env, eval_env, found, out, verbose)
            if found is not None
            else algorithm_class(cfg.algo)(
                "MlpPolicy", env, seed=cfg.seed, device=cfg.device, verbose=verbose, **model_kwargs(cfg)
            )
        )
        evaluation, checkpoint = _callbacks(cfg, out, eval_env, start, found, closing, on_checkpoint)
        seconds = _learn(model, cfg, out, start, resume, evaluation, checkpoint, progress_bar)
        mean, std = _final_evaluation(model, env, eval_env, evaluation, cfg, out)
        if out is not None and cfg.budget > start:  # after the final evaluation, so its history holds that one too
            ckpt.save_checkpoint(model, out, eval_env)  # committed with result.json by the caller (a URL --out)
        result = _result(cfg, model, mean, std, seconds, start, resume)
    if out is not None:
        atomic_text(out / "result.json", json.dumps(result, indent=2))
    return result


def _open_checkpoint_to_resume(cfg: TrainConfig, out: Path) -> Any:
    """Everything checked before anything in ``out/`` changes: a refused resume leaves the run as it was."""
    from sb3_prodvi.experiments.run import checkpoint as ckpt

    saved = read_config(out)
    check_same_config(saved, asdict(cfg), RESUMABLE_CHANGES)
    check_recorded_settings(out, saved.get("settings"))
    run_revisions(out)  # run.json, appended to below, readable (else one line naming it)
    found = ckpt.open_checkpoint(out)
    # a finished run extended to more steps is unfinished until its new end (a kill leaves it partial)
    (out / "result.json").unlink(missing_ok=True)
    return found


def _record_start(cfg: TrainConfig, out: Path | None, start: int, resume: bool) -> None:
    """``config.json`` and ``run.json`` (this start or resume, with its code revision)."""
    if out is None:
        return
    out.mkdir(parents=True, exist_ok=True)
    # the settings of hyperparams.py the run computes with, for --resume to compare (check_recorded_settings)
    atomic_text(out / "config.json", json.dumps({**asdict(cfg), "settings": settings_record()}, indent=2, default=str))
    write_run_info(out, resumed_from=start if resume else None)


def _make_envs(cfg: TrainConfig, out: Path | None, start: int, resume: bool, closing: contextlib.ExitStack) -> tuple[Any, Any]:
    """The training env (monitored in ``out/monitor/``, reseeded at a resume) and the frozen eval env."""
    from sb3_prodvi.envs import make_env

    normalize = registry.algorithm(cfg.algo).is_prodvi  # Deep-TD3/SAC are vanilla: no normaliser
    monitor = None if out is None else out / "monitor" / (f"resume-{start}" if resume else "")
    env = make_env(cfg.env_id, seed=cfg.seed + start, normalize=normalize, monitor_dir=str(monitor) if monitor else None)
    closing.callback(env.close)
    eval_env = make_env(cfg.env_id, seed=cfg.seed + 10_000, normalize=normalize, training=False)
    closing.callback(eval_env.close)
    return env, eval_env


def _restore_model(cfg: TrainConfig, env: Any, eval_env: Any, found: Any, out: Path | None, verbose: int) -> Any:
    """The checkpoint's model, replay buffer and run state (env state, random streams)."""
    from sb3_prodvi.experiments.run import checkpoint as ckpt

    # force_reset=False: the run goes on from the saved _last_obs, in the restored env state
    model: Any = algorithm_class(cfg.algo).load(
        found.path(ckpt.MODEL), env=env, device=cfg.device, verbose=verbose, force_reset=False
    )
    model.load_replay_buffer(found.path(ckpt.BUFFER))
    if not ckpt.restore_run_state(found, model, eval_env):
        model.set_random_seed(cfg.seed + found.step)  # no env state saved: a fresh episode, reseeded
        model._last_obs = None
    print(
        f"resuming the run in {out} at step {model.num_timesteps} "
        f"({model.replay_buffer.size()} transitions in the replay buffer)",
        flush=True,
    )
    return model


def _callbacks(
    cfg: TrainConfig,
    out: Path | None,
    eval_env: Any,
    start: int,
    found: Any,
    closing: contextlib.ExitStack,
    on_checkpoint: Any = None,
) -> tuple[Any, Any]:
    """SB3's ``EvalCallback`` (on the evaluation grid, its history restored at a resume) and,
    with ``out``, the checkpoint writer."""
    from stable_baselines3.common.callbacks import EvalCallback

    from sb3_prodvi.experiments.run import checkpoint as ckpt
    from sb3_prodvi.experiments.run.callbacks import after_eval_callback, checkpoint_at_rollout_start

    # EvalCallback needs a log_path: out/<scratch>, moved into out/ after each evaluation, or a temporary one
    log_root = out / ckpt.EVAL_SCRATCH if out is not None else Path(closing.enter_context(tempfile.TemporaryDirectory()))
    checkpoint = checkpoint_at_rollout_start(out, eval_env, on_checkpoint) if out is not None else None
    evaluation = EvalCallback(
        eval_env,
        eval_freq=max(1, min(cfg.eval_freq, cfg.budget)),
        n_eval_episodes=cfg.eval_episodes,
        deterministic=True,
        log_path=str(log_root),
        best_model_save_path=str(log_root) if out else None,  # moved into out/ whole, after each evaluation
        callback_after_eval=after_eval_callback(out, cfg.env_id, cfg.algo, checkpoint),
        verbose=0,
    )
    evaluation.n_calls = start  # one env, one call per step: evaluations stay at multiples of eval_freq
    if found is not None:
        ckpt.restore_evaluations(evaluation, found)
    return evaluation, checkpoint


def _learn(
    model: Any,
    cfg: TrainConfig,
    out: Path | None,
    start: int,
    resume: bool,
    evaluation: Any,
    checkpoint: Any,
    progress_bar: bool,
) -> float:
    """Train from ``start`` to ``cfg.steps``; the seconds it took."""
    from sb3_prodvi.experiments.run import checkpoint as ckpt

    started = time.time()
    try:
        if cfg.budget > start:
            callbacks = [evaluation] if checkpoint is None else [evaluation, checkpoint]
            model.learn(cfg.budget - start, callback=callbacks, progress_bar=progress_bar, reset_num_timesteps=not resume)
        else:
            print(f"the run in {out} is already at step {start} (--steps {cfg.steps}): nothing to train")
    finally:
        scratch = out / ckpt.EVAL_SCRATCH if out is not None else None
        if scratch is not None and scratch.is_dir() and not any(scratch.iterdir()):
            scratch.rmdir()
    return time.time() - started


def _result(cfg: TrainConfig, model: Any, mean: float, std: float, seconds: float, start: int, resume: bool) -> dict[str, Any]:
    """What ``result.json`` holds: the final evaluation, the speed, the prior's distillation."""
    trained = max(cfg.budget - start, 0)
    result: dict[str, Any] = {
        "env_id": cfg.env_id,
        "algo": cfg.algo,
        "seed": cfg.seed,
        "steps": int(model.num_timesteps),
        "final_return": float(mean),
        "final_std": float(std),
        "seconds": seconds,
        "steps_per_second": trained / max(seconds, 1e-9),
    }
    if resume:
        result["resumed_from"] = start
    prior_info = getattr(model, "prior_info", None)
    if prior_info:
        report = dict(prior_info["report"])
        if "alpha" in report:  # a model saved by an older revision (its report says alpha)
            report.setdefault("shrink_alpha", report.pop("alpha"))
        result["prior"] = {
            "k": prior_info["k"],
            "content_hash": prior_info["content_hash"],
            **{
                key: report[key]
                for key in ("n_used", "n_failed", "epochs", "shrink_alpha", "final_loss", "seconds", "cache_hit", "cache_path")
            },
        }
    score, ref = normalized_return(cfg.env_id, cfg.algo, float(mean))
    if ref is not None:  # no reference scores for DMC or, e.g., Pendulum
        result["normalized_score"], result["normalized_by"] = score, ref
    return result


def _final_evaluation(
    model: Any, env: Any, eval_env: Any, callback: Any, cfg: TrainConfig, out: Path | None
) -> tuple[float, float]:
    """Mean and std of the return at the run's last step, for ``result.json``: the logged
    evaluation when the last one is at that step, else a new one (deterministic, on the frozen
    normaliser synced from the training env, as ``EvalCallback``'s), logged like the others."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

    from sb3_prodvi.experiments.run.callbacks import log_evaluation

    step = int(model.num_timesteps)
    if not (callback.evaluations_timesteps and callback.evaluations_timesteps[-1] == step):
        sync_envs_normalization(env, eval_env)
        episodes = evaluate_policy(
            model, eval_env, n_eval_episodes=cfg.eval_episodes, deterministic=True, return_episode_rewards=True
        )
        returns, lengths = cast(tuple[list[float], list[int]], episodes)  # return_episode_rewards: the per-episode lists
        callback.evaluations_timesteps.append(step)
        callback.evaluations_results.append(list(returns))
        callback.evaluations_length.append(list(lengths))
        if out is not None:
            log_evaluation(out, callback, cfg.env_id, cfg.algo)
    returns = callback.evaluations_results[-1]
    return float(np.mean(returns)), float(np.std(returns))
