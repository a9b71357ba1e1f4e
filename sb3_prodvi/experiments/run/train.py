"""One training run, the paper's protocol at any budget: train, evaluate periodically, report.

Used by ``prodvi train``. Everything a run produces goes to ``out/``: ``config.json``, monitor
csvs (``monitor/``; a resumed run adds ``monitor/resume-<step>/``), ``best_model.zip``,
``result.json`` (its ``final_return`` is the evaluation at the last step: the last logged one
when it is there, else one more, appended to the logs) and the checkpoint, written at every
evaluation and at the end as one unit (:mod:`sb3_prodvi.experiments.run.checkpoint`: a new folder with the model, replay
buffer, run state and evaluation history, switched to with one rename), so a kill at any moment
leaves the previous or the new checkpoint whole. ``resume=True`` checks the whole checkpoint
before anything changes, then continues the run up to its new ``steps`` total.
"""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prodvi import registry
from sb3_prodvi.experiments.run.config import (
    RENAMED_FIELDS,
    RESUMABLE_CHANGES,
    TrainConfig,
    algorithm_class,
    check_recorded_settings,
    model_kwargs,
    read_config,
    train_config,
    upgrade_config,
)
from sb3_prodvi.experiments.run.loop import train_in_folder
from sb3_prodvi.hyperparams import SANDBOX

# the run's settings and model (run/config.py) are named here too, where the callers import them
__all__ = [
    "RENAMED_FIELDS",
    "RESUMABLE_CHANGES",
    "TrainConfig",
    "algorithm_class",
    "check_recorded_settings",
    "model_kwargs",
    "read_config",
    "run_in_storage",
    "run_training",
    "train_config",
    "train_from_args",
    "upgrade_config",
]


def run_training(cfg: TrainConfig, progress_bar: bool = True, verbose: int = 0, resume: bool = False) -> dict[str, Any]:
    """Train one agent and return ``{"final_return", "final_std", "normalized_score", ...}``.

    Each evaluation is printed and, with ``cfg.out``, checkpointed (see the module docstring).
    A non-empty ``cfg.out`` is refused unless ``resume``; ``resume`` loads the model, replay
    buffer, normaliser statistics and evaluation history saved there and trains on to
    ``cfg.steps`` steps in total (every other setting must equal the saved ``config.json``).
    The envs are closed on every way out.
    """
    from sb3_prodvi.experiments.run.validate import validate_config

    validate_config(cfg)  # every setting, before anything is built or written
    from sb3_prodvi.experiments.run.storage import is_url

    if is_url(cfg.out):
        return run_in_storage(cfg, progress_bar, verbose, resume)
    return train_in_folder(cfg, Path(cfg.out) if cfg.out else None, progress_bar, verbose, resume)


def run_in_storage(
    cfg: TrainConfig,
    progress_bar: bool = False,
    verbose: int = 0,
    resume: bool = False,
    mirror: Any = None,
    capture_log: bool = False,
) -> dict[str, Any]:
    """A run at a storage URL (:mod:`sb3_prodvi.experiments.run.remote`): trained in scratch, each
    checkpoint and the end committed as one unit. ``mirror``: the caller's (a sweep worker's, with
    its lease); ``capture_log``: print into the run's ``train.log`` (committed with each unit)."""
    from sb3_prodvi.experiments.run import storage
    from sb3_prodvi.experiments.run.remote import RunMirror

    with contextlib.ExitStack() as stack:
        if mirror is None:  # `prodvi train --out URL`: the run's lease, as a sweep worker holds it
            store = storage.open_store(str(cfg.out))  # the probe: an unusable URL says so before any work
            lease = storage.acquire_lease(store)
            if lease is None:
                raise ValueError(
                    f"--out {cfg.out} is being trained by another process (its {storage.LEASE} is held "
                    "and unexpired); wait for it to finish, or choose another URL"
                )
            stack.callback(lease.release)
            mirror = RunMirror(str(cfg.out), lease=lease, probe=False)
        mirror.prepare(resume)
        if capture_log:
            stack.enter_context(contextlib.redirect_stdout(stack.enter_context(open(mirror.log, "a"))))
        result = train_in_folder(cfg, mirror.folder, progress_bar, verbose, resume, on_checkpoint=mirror.commit)
        print(f"committing the finished run to {cfg.out}", flush=True)
        mirror.commit(result["steps"])  # result.json in too: the run is done once this pointer is written
    mirror.clean()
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
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        device=args.device,
        out=args.out,
        prior_k=getattr(args, "prior", None),
        prior_path=getattr(args, "prior_path", None),
        n_synthetic=getattr(args, "synthetic", None),
        shrink_alpha=getattr(args, "shrink_alpha", None),
        sandbox_timeout_s=getattr(args, "sandbox_timeout", SANDBOX.sandbox_timeout_s),
        algo_kwargs={"compile": True} if getattr(args, "compile", False) else {},
    )
    if cfg.algo_kwargs and not registry.algorithm(cfg.algo).is_prodvi:
        raise ValueError("--compile applies to prodvi_td3 / prodvi_sac only")
    from sb3_prodvi.experiments.run.validate import validate_config
    from sb3_prodvi.sandbox import PriorRejected

    validate_config(cfg)  # before --restart empties anything (run_training checks again: the API's entry)

    if getattr(args, "restart", False):
        if getattr(args, "resume", False):
            raise ValueError("--restart starts the run again from step 0, --resume continues it: pass one")
        from sb3_prodvi.experiments.run.checkpoint import clear_unstarted_run
        from sb3_prodvi.experiments.run.storage import is_url

        if not is_url(cfg.out):  # in storage only a commit counts: a run that made none starts afresh anyway
            clear_unstarted_run(Path(cfg.out) if cfg.out else None)
    try:
        result = run_training(cfg, progress_bar=True, resume=getattr(args, "resume", False))
    except PriorRejected as exc:
        which = f"#{cfg.prior_k}" if cfg.prior_k is not None else f"in {cfg.prior_path}"
        raise ValueError(f"prior {which} of {cfg.env_id} rejected: {exc}") from None
    if "prior" in result:
        p = result["prior"]
        print(
            f"prior #{p['k']}: {p['n_used']} synthetic transitions ({p['n_failed']} failed), "
            f"pretraining loss {p['final_loss']:.4f}, shrink_alpha {p['shrink_alpha']}"
            + (" (from the cache)" if p["cache_hit"] else f", {p['seconds']:.1f} s")
        )
    line = (
        f"{cfg.algo} on {cfg.env_id}, seed {cfg.seed}, {result['steps']} steps "
        f"({result['steps_per_second']:.1f} steps/s): final evaluation return "
        f"{result['final_return']:.1f} +- {result['final_std']:.1f} over {cfg.eval_episodes} episodes"
    )
    if "normalized_score" in result:
        line += f", {result['normalized_by']}-normalised score {result['normalized_score']:.3f}"
    print(line)
    if cfg.out:
        print(f"model, evaluations and result.json in {cfg.out}")
    return 0 if np.isfinite(result["final_return"]) else 1
