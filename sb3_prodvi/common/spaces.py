"""What observation and action spaces ProDVI handles, checked before SB3's asserts or torch fail.

Here in ``common/`` (not in ``envs.py``) so that the algorithm layer checks an env without
reaching up to the module that builds envs; ``envs.py`` and the Deep agents import it from here.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.preprocessing import is_image_space

__all__ = ["SUPPORTED", "check_supported_spaces", "float32_observations", "float32_space", "validate_env_spaces"]

SUPPORTED = "ProDVI supports flat Box observations and Box actions"


def check_supported_spaces(observation_space: spaces.Space, action_space: spaces.Space) -> None:
    """Raise a ``ValueError`` unless the spaces are what ProDVI handles.

    Supported: a one-dimensional (flat) ``Box`` observation space that is not an image, and a
    ``Box`` action space with finite bounds (actions are tanh-squashed and rescaled).

    :raises ValueError: naming the offending space and what is supported.
    """
    if isinstance(observation_space, (spaces.Dict, spaces.Tuple)):
        raise ValueError(
            f"{SUPPORTED}; got a {type(observation_space).__name__} observation space {observation_space}. "
            "Flatten it first (gymnasium.wrappers.FlattenObservation); make_env does this for DMControl ids."
        )
    if not isinstance(observation_space, spaces.Box):
        raise ValueError(
            f"{SUPPORTED}; got a {type(observation_space).__name__} observation space {observation_space} "
            "(discrete observations are not supported)."
        )
    if is_image_space(observation_space, check_channels=False) or (
        len(observation_space.shape) == 3 and observation_space.dtype == np.uint8
    ):
        raise ValueError(
            f"{SUPPORTED}; got an image observation space {observation_space} (shape "
            f"{observation_space.shape}, dtype {observation_space.dtype}). Use a state-based task."
        )
    if len(observation_space.shape) != 1:
        raise ValueError(
            f"{SUPPORTED}; got a Box observation space of shape {observation_space.shape}. "
            "Wrap the env in gymnasium.wrappers.FlattenObservation."
        )
    if not isinstance(action_space, spaces.Box):
        raise ValueError(
            f"{SUPPORTED}; got a {type(action_space).__name__} action space {action_space} "
            "(discrete actions are not supported)."
        )
    bounded = np.all(np.isfinite(action_space.low)) and np.all(np.isfinite(action_space.high))
    if len(action_space.shape) != 1 or not bounded:
        raise ValueError(f"{SUPPORTED}; the action Box must be one-dimensional with finite bounds, got {action_space}.")


def validate_env_spaces(env: Any) -> Any:
    """``env`` (an env or VecEnv, or ``None``) after :func:`check_supported_spaces` of its spaces."""
    if env is not None:
        check_supported_spaces(env.observation_space, env.action_space)
    return env


def float32_space(space: spaces.Space) -> spaces.Space:
    """A floating-point ``Box`` as float32 (bounds cast, huge ones to +-inf); any other space as is."""
    if not (isinstance(space, spaces.Box) and np.issubdtype(space.dtype, np.floating)) or space.dtype == np.float32:
        return space
    with np.errstate(over="ignore"):
        return spaces.Box(space.low.astype(np.float32), space.high.astype(np.float32), dtype=np.float32)


def float32_observations(env: gym.Env) -> gym.Env:
    """Cast a floating-point Box observation space (MuJoCo's float64) to float32.

    SB3's replay buffer stores observations in the space's dtype: float64 doubles its memory
    (Humanoid-v5, 1M transitions, obs + next_obs: 5.6 GB instead of 2.8 GB) and buys nothing,
    since the networks compute in float32 anyway.
    """
    return env if float32_space(env.observation_space) is env.observation_space else _Float32Observation(env)


class _Float32Observation(gym.ObservationWrapper):
    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.observation_space = float32_space(env.observation_space)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return np.asarray(observation, dtype=np.float32)
