"""rl-zoo3 entry point: ``prodvi zoo train|enjoy|record-video ...`` (or ``python -m sb3_prodvi.zoo``).

rl-zoo3 has no plugin mechanism, so :func:`register` adds what it needs before calling rl-zoo3's
own ``train`` / ``enjoy`` / ``record_video``, and every other flag passes through unchanged:

* the registry's algorithms (``prodvi_td3``, ``prodvi_sac``, ``deep_td3``, ``deep_sac``) in
  ``rl_zoo3.ALGOS``, and Optuna samplers for the ProDVI ones that propose only arguments these
  algorithms take (:func:`sample_prodvi_params`);
* an ``ExperimentManager`` subclass that understands two YAML keys of ours:

  - ``make_env: {normalize: true, queue_size: 200, ...}`` builds the train and eval envs with
    :func:`sb3_prodvi.make_env` (NormMethod, float32 observations, DMC flattening and action
    repeat); the eval env's normaliser is frozen (``training=False``) and synced from the
    training env by ``EvalCallback``. ``normalize: false`` gives the Deep agents' raw env.
  - ``prior: 1`` (the shipped or user prior #1 of the env) or ``prior: path/to/prior`` is loaded
    with :func:`~sb3_prodvi.prior.store.load_prior`; ``prior_kwargs`` go to the distillation.

* ``enjoy`` / ``record-video`` rebuild the env with ``make_env(training=False)`` from the saved
  ``config.yml`` and restore the normaliser statistics saved inside the loaded model's zip.

``train`` reads ``zoo_configs/<algo>.yml`` shipped with the package unless ``--conf-file`` is given.
As in rl-zoo3's own files, an entry holds only what differs from the algorithm's defaults for that
task (the defaults are the paper's, :mod:`sb3_prodvi.hyperparams`); an entry without
``n_timesteps`` runs the task's default budget (:func:`sb3_prodvi.registry.default_budget`).
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, cast

from sb3_prodvi import registry
from sb3_prodvi._extras import require

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

__all__ = ["ALGORITHMS", "convert_trial_params", "main", "register", "sample_prodvi_params", "trial_context"]

#: the rl-zoo3 names of our algorithms (the registry's), each with its zoo_configs/<name>.yml
ALGORITHMS: tuple[str, ...] = registry.algorithm_names()
DEFAULT_ALGO = registry.DEFAULT_ALGORITHM  # without --algo, as rl-zoo3 itself defaults to one
# rl-zoo3 keys that build envs its own way: refused next to `make_env`
_ENV_KEYS = ("normalize", "env_wrapper", "vec_env_wrapper", "frame_stack")

# Optuna runs trials in threads (n_jobs): what a trial's sampler proposes for the env (queue size)
# and what it must know of the YAML (prior) travel through this thread's state, not arguments
_trial = threading.local()


@contextlib.contextmanager
def trial_context(
    algo: str, *, prior: Any = None, prior_kwargs: dict[str, Any] | None = None, aux: bool = True
) -> Iterator[Any]:
    """What :func:`sample_prodvi_params` knows of the trial's YAML entry, for the length of one trial
    (the manager's ``objective`` enters it; tests enter it to call the sampler directly). The yielded
    object's ``env_overrides`` is what the sampler proposed for the env (the NormMethod queue size)."""
    _trial.context = {"algo": algo, "prior": prior, "aux": aux, "prior_kwargs": dict(prior_kwargs or {})}
    _trial.env_overrides = {}
    try:
        yield _trial
    finally:
        _trial.context, _trial.env_overrides = {}, {}


_loaded = threading.local()  # the model zip enjoy/record-video chose, for its normaliser statistics


def sample_prodvi_params(trial: Any, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """Optuna sampler for ProDVITD3 / ProDVISAC: only arguments they take (no ``tau``, no ``net_arch``).

    Proposes learning rate, batch size, aux coefficient, target-update interval, the NormMethod
    queue size (for the env), and for TD3 the policy delay and both noises; with a prior in the
    YAML, the shrink-and-perturb coefficient too.
    """
    context = getattr(_trial, "context", {})
    params: dict[str, Any] = {
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 1e-3, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [128, 256, 512]),
        "target_update_interval": trial.suggest_categorical("target_update_interval", [100, 250, 500, 1000]),
    }
    if context.get("aux", True):  # 'w/o Aux' has no aux coefficient to tune
        params["aux_coef"] = trial.suggest_float("aux_coef", 0.5, 20.0, log=True)
    if context.get("algo") in {spec.name for spec in registry.ALGORITHMS if spec.family == "td3"}:
        params["policy_delay"] = trial.suggest_categorical("policy_delay", [1, 2, 3])
        params["target_policy_noise"] = trial.suggest_float("target_policy_noise", 0.1, 0.4)
        params["exploration_noise"] = trial.suggest_float("exploration_noise", 0.05, 0.3)
    if context.get("prior") is not None:
        params["prior_kwargs"] = {
            **context.get("prior_kwargs", {}),
            "shrink_alpha": trial.suggest_categorical("shrink_alpha", [0.2, 0.5, 0.8, 1.0]),
        }
    _trial.env_overrides = {"queue_size": trial.suggest_categorical("queue_size", [50, 200, 400])}
    return params


def convert_trial_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """A finished trial's parameters as config keys (rl-zoo3's ``--trial-id`` path; the argument
    is named as in rl-zoo3's converters). rl-zoo3 replaces whole keys with these, so the shrink
    coefficient and the queue size travel as updates that the manager merges into the YAML's
    ``prior_kwargs`` and ``make_env``."""
    params = sampled_params
    out = {k: v for k, v in params.items() if k not in ("shrink_alpha", "queue_size")}
    if "shrink_alpha" in params:
        out[_PRIOR_KWARGS_UPDATE] = {"shrink_alpha": params["shrink_alpha"]}
    if "queue_size" in params:
        out[_MAKE_ENV_UPDATE] = {"queue_size": params["queue_size"]}
    return out


_PRIOR_KWARGS_UPDATE, _MAKE_ENV_UPDATE = "_prior_kwargs_update", "_make_env_update"


def _experiment_manager_class() -> type:
    from rl_zoo3.exp_manager import ExperimentManager

    class ProDVIExperimentManager(ExperimentManager):
        """rl-zoo3's manager plus the ``make_env`` and ``prior`` YAML keys (see the module docstring)."""

        make_env_kwargs: dict[str, Any] | None = None

        def read_hyperparameters(self):
            hyperparams, saved = super().read_hyperparameters()
            if "n_timesteps" not in hyperparams:  # rl-zoo3 needs one: the task's budget from the registry
                hyperparams["n_timesteps"] = saved["n_timesteps"] = registry.default_budget(self.env_name.gym_id)
            return hyperparams, saved

        def _preprocess_hyperparams(self, hyperparams: dict[str, Any]):
            hyperparams = dict(hyperparams)
            spec = hyperparams.pop("make_env", None)
            if _MAKE_ENV_UPDATE in hyperparams:
                spec = {**({} if spec in (None, True) else dict(spec)), **hyperparams.pop(_MAKE_ENV_UPDATE)}
            if _PRIOR_KWARGS_UPDATE in hyperparams:
                hyperparams["prior_kwargs"] = {
                    **(hyperparams.get("prior_kwargs") or {}),
                    **hyperparams.pop(_PRIOR_KWARGS_UPDATE),
                }
            if spec is not None:
                clash = [k for k in _ENV_KEYS if k in hyperparams]
                if clash:
                    raise ValueError(f"`make_env` builds the envs itself; remove {', '.join(clash)} from the config")
                self.make_env_kwargs = {} if spec is True else dict(spec)
            if hyperparams.get("prior") is not None:
                from sb3_prodvi.prior.store import load_prior

                ref = hyperparams["prior"]
                self.prior_ref = ref
                hyperparams["prior"] = load_prior(self.env_name.gym_id, k=ref) if isinstance(ref, int) else load_prior(ref)
            return super()._preprocess_hyperparams(hyperparams)

        def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False):
            if self.make_env_kwargs is None:
                return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)
            from sb3_prodvi.envs import make_env

            kwargs = {**self.make_env_kwargs, **getattr(_trial, "env_overrides", {})}
            return make_env(
                self.env_name.gym_id,
                n_envs=n_envs,
                seed=self.seed,
                training=not eval_env,  # the eval env's statistics are frozen; EvalCallback syncs them
                env_kwargs=self.eval_env_kwargs if eval_env else self.env_kwargs,
                vec_env_cls=cast("type[DummyVecEnv | SubprocVecEnv]", self.vec_env_class),  # rl-zoo3: one of the two
                monitor_dir=None if eval_env or no_log else self.save_path,
                **kwargs,
            )

        def objective(self, trial: Any) -> float:
            with trial_context(
                self.algo,
                prior=self._hyperparams.get("prior"),
                aux=self._hyperparams.get("aux", True),
                prior_kwargs=self._hyperparams.get("prior_kwargs"),
            ):
                return super().objective(trial)

    return ProDVIExperimentManager


def _create_test_env(original):
    """rl-zoo3's ``create_test_env``, or ``make_env(training=False)`` for a config with ``make_env``."""

    def create_test_env(
        env_id: str,
        n_envs: int = 1,
        stats_path: str | None = None,
        seed: int = 0,
        log_dir: str | None = None,
        should_render: bool = True,
        hyperparams: dict[str, Any] | None = None,
        env_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ):
        spec = (hyperparams or {}).get("make_env")
        if spec is None:
            return original(
                env_id,
                n_envs=n_envs,
                stats_path=stats_path,
                seed=seed,
                log_dir=log_dir,
                should_render=should_render,
                hyperparams=hyperparams,
                env_kwargs=env_kwargs,
                **kwargs,
            )
        from sb3_prodvi.common.normalize import find_normmethod
        from sb3_prodvi.envs import make_env

        env_kwargs = dict(env_kwargs or {})
        if should_render and "render_mode" not in env_kwargs:
            env_kwargs["render_mode"] = "human"
        env = make_env(
            env_id,
            n_envs=n_envs,
            seed=seed,
            training=False,
            env_kwargs=env_kwargs,
            monitor_dir=log_dir,
            **({} if spec is True else dict(spec)),
        )
        norm, path = find_normmethod(env), getattr(_loaded, "model_path", None)
        if norm is not None and path is not None:
            from stable_baselines3.common.save_util import load_from_zip_file

            data, _, _ = load_from_zip_file(path, device="cpu")
            if data is not None and data.get("normalizer_statistics") is not None:
                norm.set_statistics(data["normalizer_statistics"])
        return env

    return create_test_env


def _remember_model_path(original):
    def get_model_path(*args: Any, **kwargs: Any):
        try:
            result = original(*args, **kwargs)
        except AssertionError as exc:  # rl-zoo3 asserts the experiment folder exists: a user error, one line
            raise FileNotFoundError(str(exc)) from None
        _loaded.model_path = result[1]  # (name_prefix, model_path, log_path)
        return result

    return get_model_path


def register() -> None:
    """Add the four algorithms, their samplers and the env handling to rl-zoo3 (idempotent)."""
    require("rl_zoo3", "zoo", "the rl-zoo3 entry point")
    import rl_zoo3
    import rl_zoo3.hyperparams_opt as opt
    import rl_zoo3.train
    import rl_zoo3.utils as utils

    import sb3_prodvi

    try:  # registers the dm_control/ ids with Gymnasium
        import shimmy  # noqa: F401
    except ImportError:
        pass
    for spec in registry.ALGORITHMS:
        rl_zoo3.ALGOS[spec.name] = getattr(sb3_prodvi, spec.public_name)
        if spec.is_prodvi:
            opt.HYPERPARAMS_SAMPLER[spec.name] = sample_prodvi_params
            opt.HYPERPARAMS_CONVERTER[spec.name] = convert_trial_params
    if getattr(utils.create_test_env, "__module__", "") != __name__:
        test_env = _create_test_env(utils.create_test_env)
        utils.create_test_env = rl_zoo3.create_test_env = test_env
        utils.get_model_path = _remember_model_path(utils.get_model_path)
    # rl-zoo3's train() looks the manager class up in its module: replacing it there is the hook
    rl_zoo3.train.ExperimentManager = _experiment_manager_class()  # type: ignore[misc, assignment]


def _default_conf(args: list[str]) -> list[str]:
    """``--conf-file`` pointing at the shipped ``zoo_configs/<algo>.yml`` unless one is given."""
    if any(a in ("-conf", "--conf-file") or a.startswith("--conf-file=") for a in args):
        return args
    algo = DEFAULT_ALGO
    for i, a in enumerate(args):
        if a == "--algo" and i + 1 < len(args):
            algo = args[i + 1]
        elif a.startswith("--algo="):
            algo = a.split("=", 1)[1]
    if algo not in ALGORITHMS:
        return args  # rl-zoo3's own algorithms keep rl-zoo3's default configs
    from sb3_prodvi._data import data_dir

    extra = [] if any(a == "--algo" or a.startswith("--algo=") for a in args) else ["--algo", algo]
    return [*extra, *args, "--conf-file", str(data_dir("zoo_configs") / f"{algo}.yml")]


def _check_folder(args: list[str]) -> None:
    """``enjoy`` / ``record-video``: refuse a missing ``-f/--folder`` (rl-zoo3's default
    ``rl-trained-agents``) in one line, before rl-zoo3 asserts on it."""
    import os

    folder = "rl-trained-agents"
    for i, a in enumerate(args):
        if a in ("-f", "--folder") and i + 1 < len(args):
            folder = args[i + 1]
        elif a.startswith("--folder="):
            folder = a.split("=", 1)[1]
    if not os.path.isdir(folder):
        raise FileNotFoundError(
            f"-f {folder}: no such folder of trained agents (rl-zoo3's --folder, holding <algo>/<env>_<id>/)"
        )


def main(argv: list[str] | None = None) -> int:
    """``train|enjoy|record-video`` followed by rl-zoo3's own flags."""
    argv = list(sys.argv[1:] if argv is None else argv)
    commands = ("train", "enjoy", "record-video")
    if not argv or argv[0] not in commands:
        print(f"usage: prodvi zoo {{{','.join(commands)}}} [rl-zoo3 flags ...]\n\n{__doc__}", file=sys.stderr)
        return 2
    command, rest = argv[0], argv[1:]
    if command != "train" and not {"-h", "--help"} & set(rest):
        _check_folder(rest)
    register()
    if command == "train":
        rest = _default_conf(rest)
    elif not any(a == "--algo" or a.startswith("--algo=") for a in rest):
        rest = ["--algo", DEFAULT_ALGO, *rest]
    old_argv = sys.argv
    sys.argv = [f"prodvi zoo {command}", *rest]
    try:
        if command == "train":
            import rl_zoo3.train

            rl_zoo3.train.train()
        elif command == "enjoy":
            import rl_zoo3.enjoy

            rl_zoo3.enjoy.create_test_env = rl_zoo3.utils.create_test_env
            rl_zoo3.enjoy.get_model_path = rl_zoo3.utils.get_model_path
            from sb3_prodvi.common.algorithm import EncoderCriticAlgorithm

            EncoderCriticAlgorithm.warn_predict_without_env = False  # enjoy's env is normalised (create_test_env)
            try:
                rl_zoo3.enjoy.enjoy()
            finally:
                EncoderCriticAlgorithm.warn_predict_without_env = True
        else:
            import runpy

            runpy.run_module("rl_zoo3.record_video", run_name="__main__")
    finally:
        sys.argv = old_argv
    return 0


if __name__ == "__main__":
    sys.exit(main())
