"""Helpers shared by the Deep-TD3 and Deep-SAC reference agents."""

from __future__ import annotations

import warnings

from stable_baselines3.common.type_aliases import GymEnv
from stable_baselines3.common.vec_env import VecEnv, unwrap_vec_normalize

from sb3_prodvi.common.exploration import gaussian_exploration_noise
from sb3_prodvi.common.loading import make_env_for
from sb3_prodvi.common.spaces import SUPPORTED, validate_env_spaces
from sb3_prodvi.envs import make_env

__all__ = ["checked_env", "gaussian_exploration_noise"]


def checked_env(env: GymEnv | str | None, agent: str = "DeepTD3") -> GymEnv | None:
    """An id built with ``make_env(id, normalize=False)`` (float32 observations, DMC flattening),
    ``validate_env_spaces``, and a warning when the env normalises observations.

    :param agent: the class name an unsupported env's ``ValueError`` names ("DeepTD3 supports ...").
    """
    try:
        env = validate_env_spaces(make_env_for(env, False, make_env))
    except ValueError as exc:  # the shared space check speaks for ProDVI: name the agent actually built
        raise ValueError(str(exc).replace(SUPPORTED, SUPPORTED.replace("ProDVI", agent, 1))) from None
    if isinstance(env, VecEnv) and unwrap_vec_normalize(env) is not None:
        warnings.warn(
            "Deep-TD3 / Deep-SAC are the paper's references without observation normalisation, but the "
            "env normalises observations; build it with make_env(env_id, normalize=False).",
            UserWarning,
            stacklevel=3,
        )
    return env
