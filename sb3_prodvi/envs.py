"""Environment construction: ``make_env`` and the observation/action space check.

``make_env`` returns the vectorised, monitored, NormMethod-normalised environment every
ProDVI algorithm trains on:

Observations are float32 (MuJoCo's float64 is cast): the replay buffer stores the space's dtype.

* Gymnasium ids (the paper's MuJoCo ``-v5`` tasks, or any env with flat ``Box`` observations
  and bounded ``Box`` actions): ``gymnasium.make(env_id)``, no action repeat;
* DeepMind Control ids (``dm_control/<domain>-<task>-v0``, needs ``pip install
  'sb3-prodvi[dmc]'``): shimmy, action repeat 2, dict observation flattened in spec order
  (see :mod:`sb3_prodvi.dmc`).

Each sub-environment is wrapped in SB3's ``Monitor`` (outermost, so episode lengths and
returns are counted in agent steps), the vector env is a ``DummyVecEnv`` unless told otherwise,
and the whole is wrapped in :class:`~sb3_prodvi.common.normalize.NormMethodVecEnv` with the
domain's episode queue (Gym 200, DMC 400).
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from typing import Any

import gymnasium as gym
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

# sb3_prodvi.dmc imports dm_control / shimmy only when a DMC env is built.
from sb3_prodvi.common.spaces import check_supported_spaces, float32_observations
from sb3_prodvi.dmc import ActionRepeat, _check_dmc_id, _require_dmc, dmc_observation_layout, make_dmc_env
from sb3_prodvi.hyperparams import NORM, NormMethodSettings, domain_defaults, is_dmc_id
from sb3_prodvi.registry import task_ids

__all__ = [
    "PAPER_GYM_TASKS",
    "check_env_id",
    "check_supported_spaces",
    "dmc_observation_layout",
    "float32_observations",
    "make_env",
]

#: The paper's Gymnasium MuJoCo tasks.
PAPER_GYM_TASKS: tuple[str, ...] = task_ids("gym", in_paper=True)


def _check_gym_id(env_id: str) -> None:
    if not isinstance(env_id, str):
        raise ValueError(f"env_id must be a registered Gymnasium id (a str), got {env_id!r}")
    if env_id in gym.registry:
        return
    close = difflib.get_close_matches(env_id, list(gym.registry), n=3, cutoff=0.6)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    raise ValueError(
        f"Unknown environment id {env_id!r}.{hint} make_env accepts registered Gymnasium ids with Box "
        f"spaces (the paper's: {', '.join(PAPER_GYM_TASKS)}) and DeepMind Control ids such as "
        "'dm_control/dog-run-v0' (pip install 'sb3-prodvi[dmc]')."
    )


def check_env_id(env_id: str) -> None:
    """Refuse an id :func:`make_env` cannot build (unregistered, or DMC without the extra), with the
    closest registered ids; nothing is built."""
    if isinstance(env_id, str) and is_dmc_id(env_id):
        _require_dmc()  # shimmy registers the dm_control/ ids on import
        _check_dmc_id(env_id)
    else:
        _check_gym_id(env_id)


def _env_factory(env_id: str, action_repeat: int, env_kwargs: dict[str, Any]) -> Callable[[], gym.Env]:
    """A zero-argument builder of one (unmonitored) environment, picklable for SubprocVecEnv."""
    if is_dmc_id(env_id):
        return _DMCFactory(env_id, action_repeat, env_kwargs)
    return _GymFactory(env_id, action_repeat, env_kwargs)


class _GymFactory:
    def __init__(self, env_id: str, action_repeat: int, env_kwargs: dict[str, Any]):
        self.env_id, self.action_repeat, self.env_kwargs = env_id, action_repeat, env_kwargs

    def __call__(self) -> gym.Env:
        return float32_observations(self._make())

    def _make(self) -> gym.Env:
        env = gym.make(self.env_id, **self.env_kwargs)
        return ActionRepeat(env, self.action_repeat) if self.action_repeat != 1 else env


class _DMCFactory(_GymFactory):
    def _make(self) -> gym.Env:
        return make_dmc_env(self.env_id, self.action_repeat, self.env_kwargs)


def make_env(
    env_id: str,
    n_envs: int = 1,
    seed: int | None = None,
    *,
    normalize: bool = True,
    training: bool = True,
    queue_size: int | None = None,
    norm_settings: NormMethodSettings = NORM,
    env_kwargs: dict | None = None,
    vec_env_cls: type[DummyVecEnv | SubprocVecEnv] | None = None,
    monitor_dir: str | None = None,
    action_repeat: int | None = None,
) -> VecEnv:
    """Build the (NormMethod-normalised) vectorised environment for ``env_id``.

    :param env_id: a registered Gymnasium id with Box spaces (e.g. ``"Hopper-v5"``,
        ``"Pendulum-v1"``) or a DeepMind Control id (``"dm_control/dog-run-v0"``).
    :param n_envs: number of parallel sub-environments.
    :param seed: sub-environment ``i`` is reset with ``seed + i`` (and its action space seeded
        so); the same seed gives the same episodes.
    :param normalize: wrap in ``NormMethodVecEnv``; ``False`` returns the monitored VecEnv.
    :param training: ``False`` builds an evaluation env whose normaliser statistics are frozen
        (sync them from the training env, e.g. with ``sync_normalization``).
    :param queue_size: NormMethod episode queue ``|Q|``; ``None`` uses the domain default
        (Gym 200, DMC 400).
    :param norm_settings: NormMethod's settings (clip, exclusion rule); a model built on this env
        distils its prior at the same clip.
    :param env_kwargs: keyword arguments for ``gymnasium.make``.
    :param vec_env_cls: ``DummyVecEnv`` (default) or ``SubprocVecEnv``.
    :param monitor_dir: folder for the ``Monitor`` csv files (one per sub-env), none if ``None``.
    :param action_repeat: frames per agent step; ``None`` uses the domain default (Gym 1, DMC 2).
    :raises ValueError: unknown id, or unsupported observation/action spaces (see
        :func:`check_supported_spaces`).
    :raises MissingExtraError: a DMC id without the ``[dmc]`` extra installed.
    """
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    defaults = domain_defaults(env_id)
    repeat = defaults.action_repeat if action_repeat is None else int(action_repeat)
    if repeat < 1:
        raise ValueError(f"action_repeat must be >= 1, got {action_repeat}")
    check_env_id(env_id)

    venv = make_vec_env(
        _env_factory(env_id, repeat, dict(env_kwargs or {})),
        n_envs=n_envs,
        seed=seed,
        monitor_dir=monitor_dir,
        vec_env_cls=vec_env_cls,
    )
    try:
        check_supported_spaces(venv.observation_space, venv.action_space)
    except ValueError as exc:
        venv.close()
        raise ValueError(f"{env_id}: {exc}") from None
    if not normalize:
        return venv

    from sb3_prodvi.common.normalize import NormMethodVecEnv

    size = defaults.norm_queue_size if queue_size is None else int(queue_size)
    return NormMethodVecEnv(venv, queue_size=size, settings=norm_settings, training=training)
