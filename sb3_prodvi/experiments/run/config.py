"""What defines a run and what its algorithm is built from.

:class:`TrainConfig` is a run's settings; its saved form (``out/config.json``, a sweep's
``asdict``) is read back with older revisions' names upgraded (:func:`read_config`,
:func:`train_config`), and a resume is held to it (:func:`check_same_config`: only
:data:`RESUMABLE_CHANGES` may differ; :func:`check_recorded_settings`: ``hyperparams.py`` unchanged).
The algorithm of a run is :func:`algorithm_class` built with :func:`model_kwargs` (a stored prior
loaded for ``--prior``). Used by :mod:`sb3_prodvi.experiments.run.train`, which names them all.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sb3_prodvi import registry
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
        self.steps = self.budget  # resolved once: a saved config names its steps

    @property
    def budget(self) -> int:
        """The env steps the run is planned for (``steps`` as an int; None: the task's default budget)."""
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


def check_same_config(saved: dict[str, Any], given: dict[str, Any], allowed: tuple[str, ...]) -> None:
    """A resumed run keeps its settings: every field but ``allowed`` must equal the saved one."""
    diffs = [
        f"{key}: saved {saved.get(key)!r}, given {value!r}"
        for key, value in given.items()
        if key not in allowed and json.loads(json.dumps(value, default=str)) != saved.get(key)
    ]
    if diffs:
        raise ValueError(
            "--resume continues the run as it was configured; pass the same settings "
            "(only --steps, --device and --sandbox-timeout may change): " + "; ".join(diffs)
        )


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
