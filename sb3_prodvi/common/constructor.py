"""What the constructors of ProDVITD3 and ProDVISAC settle before SB3's: the env they run on (an id
becomes a NormMethod-wrapped env), the paper's defaults for the SB3 arguments left unset, and the
SB3 options ProDVI refuses (the memory-optimised buffer)."""

from __future__ import annotations

import warnings
from typing import Any

from stable_baselines3.common.vec_env import VecEnv

from sb3_prodvi.common.buffers import LAPReplayBuffer
from sb3_prodvi.common.loading import EnvFactory, make_env_for
from sb3_prodvi.common.normalize import find_normmethod
from sb3_prodvi.common.spaces import validate_env_spaces
from sb3_prodvi.hyperparams import OPTIM

__all__ = [
    "encoder_critic_constructor_defaults",
    "env_id_of",
    "prepare_normalized_env",
    "refuse_memory_optimized_buffer",
]


def prepare_normalized_env(env: Any, env_factory: EnvFactory | None) -> Any:
    """Env for a ProDVI algorithm: an id becomes ``env_factory(id, normalize=True)`` (the
    algorithm's ``make_env``: NormMethod-wrapped); any other env is checked, with a warning when
    no NormMethodVecEnv normalises its observations."""
    if isinstance(env, str):
        return make_env_for(env, True, env_factory)
    env = validate_env_spaces(env)
    if env is not None and find_normmethod(env) is None:
        warnings.warn(
            "ProDVI expects observations normalised by NormMethodVecEnv (the aux targets and the "
            "prior's synthetic data live in that space); build the env with sb3_prodvi.make_env(env_id).",
            UserWarning,
            stacklevel=3,
        )
    return env


def env_id_of(env: VecEnv | None) -> str | None:
    """The registered id of the first sub-environment, if it has one."""
    if env is None:
        return None
    try:
        spec = env.get_attr("spec", indices=[0])[0]
        return spec.id if spec is not None else None
    except (AttributeError, IndexError):
        return None


def encoder_critic_constructor_defaults(
    replay_buffer_class: type | None, learning_starts: int | None, learning_rate: Any
) -> tuple[type, int, Any]:
    """Paper defaults for SB3 constructor arguments that the user left unset."""
    return (
        replay_buffer_class or LAPReplayBuffer,
        OPTIM.learning_starts if learning_starts is None else learning_starts,
        OPTIM.learning_rate if learning_rate is None else learning_rate,
    )


def refuse_memory_optimized_buffer(optimize_memory_usage: bool) -> None:
    """SB3's ``optimize_memory_usage=True`` is refused with a clear error (``False`` is accepted).

    The memory-optimised buffer keeps one observation array and reads a transition's next
    observation from the following slot, which the next episode's first observation overwrites at
    every episode end: the auxiliary decoder's target (and, at a time limit, the bootstrap) would
    be the wrong observation. ``LAPReplayBuffer`` has no such mode either.
    """
    if optimize_memory_usage:
        raise ValueError(
            "ProDVI supports optimize_memory_usage=False only: the memory-optimised replay buffer overwrites "
            "each episode's last next observation with the next episode's first one, the auxiliary decoder's "
            "target; LAPReplayBuffer stores observations and next observations as float32 instead."
        )
