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
import json
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from sb3_prodvi import registry
from sb3_prodvi.experiments.run.atomic import atomic_text
from sb3_prodvi.experiments.run.log import normalized_return, run_revisions, write_run_info
from sb3_prodvi.hyperparams import PROTOCOL, SANDBOX, settings_changes, settings_record

if TYPE_CHECKING:
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

# settings a resumed run may change (none of them changes what is trained); every other
# TrainConfig field must equal the saved one
RESUMABLE_CHANGES = ("steps", "device", "out", "sandbox_timeout_s")
#: TrainConfig fields renamed since older revisions (their config.json / sweep.json): old -> new
RENAMED_FIELDS = {"alpha": "shrink_alpha"}


def algorithm_class(name: str) -> type[OffPolicyAlgorithm]:
    """The algorithm class for a ``--algo`` name (the registry's public class name at the package root)."""
    import sb3_prodvi

    return getattr(sb3_prodvi, registry.algorithm(name).public_name)


@dataclass
class TrainConfig:
    """What defines a run; None and the defaults are the paper's (:mod:`sb3_prodvi.hyperparams`)."""

    env_id: str
    algo: str = registry.DEFAULT_ALGORITHM
    steps: int | None = None  # None: the task's default budget (registry: Gym 1M, DMC 500k)
    seed: int = PROTOCOL.seeds[0]
    aux: bool = True
    learning_starts: int | None = None  # None: OPTIM.learning_starts
    hidden_dim: int | None = None  # None: NETWORK.hidden_dim
    eval_freq: int = PROTOCOL.eval_freq
    eval_episodes: int = PROTOCOL.eval_episodes
    device: str = "auto"
    out: str | None = None
    prior_k: int | None = None  # distil stored prior #k of env_id (ProDVI); None: no prior
    prior_path: str | None = None  # priors root for prior_k; None: user root, then shipped priors
    n_synthetic: int | None = None  # None: PRODVI.n_synthetic
    shrink_alpha: float | None = None  # shrink-and-perturb coefficient; None: PRODVI.shrink_alpha
    sandbox_timeout_s: float = SANDBOX.sandbox_timeout_s  # wall clock of one sandbox request (changes no weights)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.steps is None:
            self.steps = registry.default_budget(self.env_id)

    @property
    def budget(self) -> int:
        """The env steps the run is planned for: ``steps``, which ``__post_init__`` has set (None: the task's budget)."""
        return registry.default_budget(self.env_id) if self.steps is None else self.steps


def upgrade_config(saved: dict[str, Any]) -> dict[str, Any]:
    """A saved run config (``config.json``, or ``sweep.json``'s settings) of an older revision in
    today's field names (:data:`RENAMED_FIELDS`); a new name already there wins."""
    upgraded = dict(saved)
    for old, new in RENAMED_FIELDS.items():
        if old in upgraded:
            value = upgraded.pop(old)
            upgraded.setdefault(new, value)
    return upgraded


def train_config(saved: dict[str, Any]) -> TrainConfig:
    """The :class:`TrainConfig` of a saved config (``config.json``'s content or a sweep's ``asdict``): older
    names upgraded (:func:`upgrade_config`); its ``settings`` record is not a field (a resume checks it
    against the run folder's own ``config.json``: :func:`check_recorded_settings`)."""
    fields = upgrade_config(saved)
    fields.pop("settings", None)
    return TrainConfig(**fields)


def read_config(out: Path) -> dict[str, Any]:
    """The saved ``out/config.json`` of a run (a dict of :class:`TrainConfig` fields, older
    revisions' names upgraded by :func:`upgrade_config`, and ``settings``: the
    :func:`~sb3_prodvi.hyperparams.settings_record` at the run's start, absent before issue 34).

    :raises ValueError: naming the file when it is not a JSON object.
    """
    path = Path(out) / "config.json"
    try:
        saved = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: not a run config ({type(err).__name__}: {err})") from None
    if not isinstance(saved, dict):
        raise ValueError(f"{path}: not a run config (a JSON object of TrainConfig fields), got {type(saved).__name__}")
    return upgrade_config(saved)


def model_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """The algorithm's constructor keywords of a run (besides policy, env, seed, device, verbose)."""
    is_prodvi = registry.algorithm(cfg.algo).is_prodvi
    kwargs: dict[str, Any] = dict(cfg.algo_kwargs)
    if cfg.learning_starts is not None:
        kwargs["learning_starts"] = cfg.learning_starts
    if cfg.hidden_dim is not None:
        policy_kwargs = dict(kwargs.get("policy_kwargs", {}))
        policy_kwargs["hidden_dim"] = cfg.hidden_dim
        if is_prodvi:
            policy_kwargs["z_dim"] = cfg.hidden_dim
        kwargs["policy_kwargs"] = policy_kwargs
    if is_prodvi:
        kwargs["aux"] = cfg.aux
    elif not cfg.aux:
        raise ValueError("--no-aux applies to prodvi_td3 / prodvi_sac only")
    kwargs.update(_prior_kwargs(cfg))
    return kwargs


def _prior_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """``prior=`` / ``prior_kwargs=`` for the algorithm from ``--prior K --synthetic N --shrink-alpha A``.

    ``--prior-path`` names a priors root (``DIR/<env>/<k>/``, with ``--prior K``) or one prior
    folder (``DIR/meta.json``; then ``--prior`` may be left out, and must be that prior's k if given).
    """
    from sb3_prodvi.prior.store import is_prior_folder, load_prior

    if cfg.prior_path is not None and is_prior_folder(cfg.prior_path):
        folder_k = load_prior(cfg.env_id, root=cfg.prior_path).k
        if cfg.prior_k is not None and cfg.prior_k != folder_k:
            raise ValueError(
                f"--prior-path {cfg.prior_path} is prior #{folder_k}, not #{cfg.prior_k}: "
                "drop --prior or pass the priors root instead"
            )
        cfg = replace(cfg, prior_k=folder_k)
    if cfg.prior_k is None:
        if cfg.n_synthetic is not None or cfg.shrink_alpha is not None or cfg.prior_path is not None:
            raise ValueError(
                "--synthetic, --shrink-alpha and --prior-path apply only with --prior K (then "
                "--prior-path DIR is a priors root holding DIR/<env>/<k>/) or with --prior-path DIR "
                "pointing at one prior folder (DIR/meta.json)"
            )
        return {}
    if not registry.algorithm(cfg.algo).is_prodvi:
        raise ValueError("--prior applies to prodvi_td3 / prodvi_sac only")
    prior_kwargs: dict[str, Any] = {"sandbox": replace(SANDBOX, sandbox_timeout_s=cfg.sandbox_timeout_s)}
    if cfg.n_synthetic is not None:
        prior_kwargs["n_synthetic"] = cfg.n_synthetic
    if cfg.shrink_alpha is not None:
        prior_kwargs["shrink_alpha"] = cfg.shrink_alpha
    return {"prior": load_prior(cfg.env_id, cfg.prior_k, root=cfg.prior_path), "prior_kwargs": prior_kwargs}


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
    return _run_training(cfg, Path(cfg.out) if cfg.out else None, progress_bar, verbose, resume)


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
        result = _run_training(cfg, mirror.folder, progress_bar, verbose, resume, on_checkpoint=mirror.commit)
        print(f"committing the finished run to {cfg.out}", flush=True)
        mirror.commit(result["steps"])  # result.json in too: the run is done once this pointer is written
    mirror.clean()
    return result


def _run_training(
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
    ckpt.check_same_config(saved, asdict(cfg), RESUMABLE_CHANGES)
    check_recorded_settings(out, saved.get("settings"))
    run_revisions(out)  # run.json, appended to below, readable (else one line naming it)
    found = ckpt.open_checkpoint(out)
    # a finished run extended to more steps is unfinished until its new end (a kill leaves it partial)
    (out / "result.json").unlink(missing_ok=True)
    return found


def check_recorded_settings(out: Path, saved: Any) -> None:
    """A resumed run goes on under the settings it started with (``config.json``'s ``settings``):
    a value of ``hyperparams.py`` changed since then is refused, naming each; a ``config.json`` of
    an older revision, without the record, resumes with one warning that says so."""
    if not isinstance(saved, dict):
        warnings.warn(
            f"--resume: {out}/config.json predates the settings record: the run goes on under today's "
            "hyperparams.py, unchecked",
            UserWarning,
            stacklevel=2,
        )
        return
    changed = settings_changes(saved, settings_record())
    if changed:
        raise ValueError(
            f"--resume: hyperparams.py changed since the run in {out} started (then -> now): "
            f"{'; '.join(changed)}; resume it with the code it started with (run.json names the "
            "revision) or start a new run"
        )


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
