"""``load()`` / ``set_env()`` as a user of the constructor expects them, for ProDVI and Deep agents.

* An env id is built with ``make_env`` (NormMethod-normalised for ProDVI, raw for the Deep
  agents), as the constructors do, instead of SB3's plain ``gym.make``.
* Observation spaces that differ only in their float dtype match: ``make_env`` casts MuJoCo's
  float64 observations to float32, so a model saved before that cast, or on a hand-built float64
  env, still loads into today's env and the other way round. The model then takes the env's
  space (the replay buffer stores float32 either way).
"""

from __future__ import annotations

import json
import pathlib
import zipfile
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from sb3_prodvi.common.buffers import float32_space

__all__ = ["FlexibleLoadMixin", "same_but_float_dtype"]


def same_but_float_dtype(a: spaces.Space, b: spaces.Space) -> bool:
    """True if ``a`` and ``b`` are float Boxes that are equal once both are float32."""
    if not (isinstance(a, spaces.Box) and isinstance(b, spaces.Box)) or a.shape != b.shape:
        return False
    fa, fb = float32_space(a), float32_space(b)
    return fa.dtype == fb.dtype == np.float32 and np.array_equal(fa.low, fb.low) and np.array_equal(fa.high, fb.high)


def _saved_observation_space(path: Any, custom_objects: dict[str, Any] | None) -> spaces.Space | None:
    from stable_baselines3.common.save_util import json_to_data

    if not isinstance(path, (str, pathlib.Path)):
        return None  # a file object: leave it to SB3
    path = pathlib.Path(path)
    if not path.exists() and path.with_suffix(".zip").exists():
        path = path.with_suffix(".zip")
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data").decode())
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError):
        return None  # SB3's own load reports it
    space = json_to_data(json.dumps({"observation_space": data.get("observation_space")}), custom_objects)
    return space.get("observation_space")


def make_env_for(env: Any, normalize: bool) -> Any:
    """``make_env(env)`` for an id; anything else as is."""
    if isinstance(env, str):
        from sb3_prodvi.envs import make_env

        return make_env(env, normalize=normalize)
    return env


class FlexibleLoadMixin:
    """Place before SB3's algorithm class in the MRO (see the module docstring)."""

    normalizes_observations: ClassVar[bool] = True  # what make_env builds for an env id
    observation_space: spaces.Space

    @classmethod
    def load(cls, path: Any, env: Any = None, custom_objects: dict[str, Any] | None = None, **kwargs: Any):
        env = make_env_for(env, cls.normalizes_observations)
        if env is not None:
            saved = _saved_observation_space(path, custom_objects)
            if saved is not None and saved != env.observation_space and same_but_float_dtype(saved, env.observation_space):
                custom_objects = {**(custom_objects or {}), "observation_space": env.observation_space}
        return super().load(path, env=env, custom_objects=custom_objects, **kwargs)  # type: ignore[misc]

    def set_env(self, env: Any, force_reset: bool = True) -> None:
        env = make_env_for(env, self.normalizes_observations)
        if same_but_float_dtype(self.observation_space, env.observation_space):
            self.observation_space = env.observation_space
        super().set_env(env, force_reset=force_reset)  # type: ignore[misc]
