"""Helpers shared by the Deep-TD3 and Deep-SAC reference agents."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.type_aliases import GymEnv
from stable_baselines3.common.vec_env import VecEnv, unwrap_vec_normalize

from sb3_prodvi.envs import check_supported_spaces


def checked_env(env: GymEnv | str | None, verbose: int = 0) -> GymEnv | None:
    """Make ``env`` if it is an id, then check its spaces (a clear ``ValueError`` before SB3's asserts)."""
    if env is None:
        return None
    if isinstance(env, str):
        from stable_baselines3.common.base_class import maybe_make_env

        env = maybe_make_env(env, verbose)
    check_supported_spaces(env.observation_space, env.action_space)
    if isinstance(env, VecEnv) and unwrap_vec_normalize(env) is not None:
        warnings.warn(
            "Deep-TD3 / Deep-SAC are the paper's references without observation normalisation, but the "
            "env normalises observations; build it with make_env(env_id, normalize=False).",
            UserWarning,
            stacklevel=3,
        )
    return env


def gaussian_exploration_noise(action_space: spaces.Space | None, sigma: float | None) -> Any:
    """``N(0, sigma^2)`` per action dimension on SB3's [-1, 1] action scale, or ``None``."""
    if not sigma or action_space is None:
        return None
    dim = int(np.prod(action_space.shape))
    return NormalActionNoise(mean=np.zeros(dim), sigma=float(sigma) * np.ones(dim))
