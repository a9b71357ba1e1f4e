"""``load()`` / ``set_env()`` as a user of the constructor expects them, for ProDVI and Deep agents.

* An env id is built with the class's ``env_factory`` (``sb3_prodvi.make_env``, set by the
  algorithm classes above ``common/``: NormMethod-normalised for ProDVI, raw for the Deep
  agents), as the constructors do, instead of SB3's plain ``gym.make``.
* Observation spaces that differ only in their float dtype match: ``make_env`` casts MuJoCo's
  float64 observations to float32, so a model saved before that cast, or on a hand-built float64
  env, still loads into today's env and the other way round. The model then takes the env's
  space (the replay buffer stores float32 either way).
* A file is refused with one line when its saved policy is not this class's (a plain SB3 TD3
  zip given to ``ProDVITD3.load``, a ProDVI zip to ``DeepTD3.load``, ...): SB3 would load it
  silently and ``learn()`` fail deep inside. A missing file is named as the caller wrote it.
* ``replay_buffer_kwargs`` saved with LAP's old name ``alpha`` load as ``priority_exponent``.
* A setting saved with the model since some version (``settings_of_older_zips``: name -> the
  value older code trained with) is set to that value when an older zip lacks it, rather than
  to today's default.
* The settings that change the numbers (``recorded_attributes``: ``"LAP.priority_exponent"`` ->
  where the model holds it) are saved with the model as ``settings``. A loaded model that would
  run with another value than it was saved with (a default of ``hyperparams.py`` changed where
  the zip holds no number of its own) is refused with one line naming each such field;
  ``accept_changed_settings=True`` loads it with today's values (and names them in a warning).
  A keyword given to ``load`` is the caller's choice, never a difference. A zip saved before the
  record is loaded, with one warning that says so.

This is the one ``load`` in the MRO of every algorithm here. A mixin adds a step through the
hooks instead of a second ``load``: :meth:`FlexibleLoadMixin._load_env` (the env, built once
from an id and checked, before anything is read) and :meth:`LoadHooks._after_load` (the loaded
model, with the keywords given to ``load``).
"""

from __future__ import annotations

import json
import operator
import pathlib
import warnings
import zipfile
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from sb3_prodvi.common.buffers import LAPReplayBuffer
from sb3_prodvi.common.spaces import float32_space
from sb3_prodvi.hyperparams import settings_changes

__all__ = [
    "EnvFactory",
    "FlexibleLoadMixin",
    "LoadHooks",
    "check_saved_policy",
    "make_env_for",
    "model_file",
    "same_but_float_dtype",
]

#: ``factory(env_id, normalize=...)`` -> VecEnv: how an algorithm builds an env given by id.
EnvFactory = Callable[..., Any]


def same_but_float_dtype(a: spaces.Space, b: spaces.Space) -> bool:
    """True if ``a`` and ``b`` are float Boxes that are equal once both are float32."""
    if not (isinstance(a, spaces.Box) and isinstance(b, spaces.Box)) or a.shape != b.shape:
        return False
    fa, fb = float32_space(a), float32_space(b)
    if not (isinstance(fa, spaces.Box) and isinstance(fb, spaces.Box)):  # float32_space keeps a Box a Box
        return False
    return fa.dtype == fb.dtype == np.float32 and np.array_equal(fa.low, fb.low) and np.array_equal(fa.high, fb.high)


def model_file(path: Any) -> Any:
    """The file SB3's ``load`` opens for ``path``: ``path``, else ``path.zip`` (SB3's rule).
    A file object is returned as is.

    :raises FileNotFoundError: naming ``path`` as given (SB3 names its own ``path.zip.zip`` guess).
    """
    if not isinstance(path, (str, pathlib.Path)):
        return path
    given = pathlib.Path(path)
    for candidate in (given, pathlib.Path(f"{given}.zip")):
        if candidate.is_file():
            return candidate
    if given.is_dir():
        raise FileNotFoundError(f"{path} is a folder, not a saved model (.zip)")
    raise FileNotFoundError(f"{path}: no such model file" + ("" if given.suffix == ".zip" else f" (nor {path}.zip)"))


def _saved_data(path: Any) -> dict[str, Any] | None:
    """The JSON ``data`` of a saved model (values still serialised); None for a file object or a
    file SB3's own load will report."""
    if not isinstance(path, pathlib.Path):
        return None
    try:
        with zipfile.ZipFile(path) as archive:
            return dict(json.loads(archive.read("data").decode()))
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile):
        return None


def _saved_value(data: dict[str, Any] | None, key: str, custom_objects: dict[str, Any] | None) -> Any:
    from stable_baselines3.common.save_util import json_to_data

    if not data or key not in data:
        return None
    return json_to_data(json.dumps({key: data[key]}), custom_objects).get(key)


# what a saved SB3 policy class says the file is: (package, algorithm); the nearest base in its MRO
# wins. This package's policies say it themselves (``algorithm_name``, set on each policy class).
_SB3_ALGORITHM_OF_POLICY = {
    "stable_baselines3.td3.policies.TD3Policy": ("stable_baselines3", "TD3"),
    "stable_baselines3.sac.policies.SACPolicy": ("stable_baselines3", "SAC"),
    "stable_baselines3.dqn.policies.DQNPolicy": ("stable_baselines3", "DQN"),
    "stable_baselines3.common.policies.ActorCriticPolicy": ("stable_baselines3", "PPO"),
}


def _algorithm_of_policy(policy_class: type) -> tuple[str, str] | None:
    for c in policy_class.__mro__:
        if "algorithm_name" in vars(c):
            return "sb3_prodvi", vars(c)["algorithm_name"]
        owner = _SB3_ALGORITHM_OF_POLICY.get(f"{c.__module__}.{c.__qualname__}")
        if owner is not None:
            return owner
    return None


def check_saved_policy(cls: type, path: Any, data: dict[str, Any] | None, custom_objects: dict[str, Any] | None) -> None:
    """Refuse a file whose saved policy class is not ``cls``'s (``cls.policy_aliases["MlpPolicy"]``
    or a subclass of it), saying what the file holds and how to load it.

    A ``policy_class`` given in ``custom_objects`` replaces the saved one, as in SB3's load.
    """
    expected = getattr(cls, "policy_aliases", {}).get("MlpPolicy")
    saved = (custom_objects or {}).get("policy_class") or _saved_value(data, "policy_class", custom_objects)
    if expected is None or not isinstance(saved, type) or issubclass(saved, expected):
        return  # nothing to compare (SB3 reports an unreadable file itself)
    owner = _algorithm_of_policy(saved)
    if owner is None:
        raise ValueError(
            f"{path} holds a model with policy {saved.__module__}.{saved.__qualname__}, not a "
            f"{cls.__name__} one (policy {expected.__name__})"
        )
    package, algo = owner
    raise ValueError(
        f"{path} holds a {package} {algo} model (policy {saved.__name__}), not a {cls.__name__} one: "
        f"load it with {package}.{algo}.load"
    )


def make_env_for(env: Any, normalize: bool, env_factory: EnvFactory | None) -> Any:
    """``env_factory(env, normalize=normalize)`` for an id; anything else as is."""
    if not isinstance(env, str):
        return env
    if env_factory is None:
        raise ValueError(f"env={env!r} is an id, but no env_factory builds ids here: pass an env object")
    return env_factory(env, normalize=normalize)


def _plain(value: Any) -> Any:
    """A recorded value as JSON keeps it (numpy and torch scalars as Python numbers)."""
    return value.item() if hasattr(value, "item") else value


class LoadHooks:
    """The end of the :meth:`_after_load` chain (each mixin's step calls ``super()._after_load``)."""

    def _after_load(self, overrides: dict[str, Any]) -> None:
        """Called once on a model :meth:`FlexibleLoadMixin.load` built; ``overrides``: the keywords given to ``load``."""


class FlexibleLoadMixin(LoadHooks):
    """Place before SB3's algorithm class in the MRO (see the module docstring)."""

    normalizes_observations: ClassVar[bool] = True  # what make_env builds for an env id
    env_factory: ClassVar[EnvFactory | None] = None  # set by the algorithm class (staticmethod(make_env))
    settings_of_older_zips: ClassVar[dict[str, Any]] = {}
    #: warnings the rebuilt model would repeat from its construction (``re`` patterns of the message)
    quiet_load_warnings: ClassVar[tuple[str, ...]] = ()
    #: the settings that change the numbers -> where the model holds the value it runs with
    #: (an attribute path; a path the model lacks is not recorded)
    recorded_attributes: ClassVar[dict[str, str]] = {
        "VALUE.gamma": "gamma",
        "OPTIM.batch_size": "batch_size",
        "OPTIM.buffer_size": "buffer_size",
        "OPTIM.learning_starts": "learning_starts",
        "TD3.policy_delay": "policy_delay",
        "TD3.target_policy_noise": "target_policy_noise",
        "TD3.target_noise_clip": "target_noise_clip",
    }
    observation_space: spaces.Space

    def _settings_record(self) -> dict[str, Any]:
        """The value of each :attr:`recorded_attributes` setting this model runs with."""
        record = {}
        for key, where in self.recorded_attributes.items():
            try:
                record[key] = _plain(operator.attrgetter(where)(self))
            except AttributeError:
                continue
        return record

    def save(self, path: Any, exclude: Any = None, include: Any = None) -> None:
        """SB3 ``save``; the settings record (:meth:`_settings_record`) is saved with the model as ``settings``."""
        self.settings = self._settings_record()
        super().save(path, exclude=exclude, include=include)  # type: ignore[misc]

    @classmethod
    def _load_env(cls, env: Any, overrides: dict[str, Any]) -> Any:
        """The env of ``load``: an id built once with the class's ``env_factory``, anything else as is."""
        return make_env_for(env, cls.normalizes_observations, cls.env_factory)

    @classmethod
    def load(
        cls,
        path: Any,
        env: Any = None,
        device: Any = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        accept_changed_settings: bool = False,
        **kwargs: Any,
    ) -> Any:
        """SB3 ``load`` (same parameters, in SB3's order) after checking the file holds this class's
        model (see the module docstring); ``env`` may be an id (built with ``make_env``).

        :param accept_changed_settings: load a model whose recorded settings this code would change
            (with today's values, named in a warning) instead of refusing it.
        :raises ValueError: the file holds another algorithm's model, or settings this code would change.
        """
        env = cls._load_env(env, kwargs)
        path = model_file(path)
        data = _saved_data(path)
        check_saved_policy(cls, path, data, custom_objects)
        if env is not None:
            saved = _saved_value(data, "observation_space", custom_objects)
            if saved is not None and saved != env.observation_space and same_but_float_dtype(saved, env.observation_space):
                custom_objects = {**(custom_objects or {}), "observation_space": env.observation_space}
        buffer_kwargs = _saved_value(data, "replay_buffer_kwargs", custom_objects)
        if isinstance(buffer_kwargs, dict) and "alpha" in buffer_kwargs:  # saved before LAP's alpha was renamed
            buffer_kwargs = {("priority_exponent" if k == "alpha" else k): v for k, v in buffer_kwargs.items()}
            custom_objects = {**(custom_objects or {}), "replay_buffer_kwargs": buffer_kwargs}
        other_buffer = kwargs.get("replay_buffer_class")
        if (
            isinstance(buffer_kwargs, dict)
            and other_buffer is not None
            and "replay_buffer_kwargs" not in kwargs
            and not (isinstance(other_buffer, type) and issubclass(other_buffer, LAPReplayBuffer))
        ):
            # another buffer class given to load: LAP's own settings, saved with the model, are not its keywords
            buffer_kwargs = {k: v for k, v in buffer_kwargs.items() if k not in ("priority_exponent", "min_priority")}
            custom_objects = {**(custom_objects or {}), "replay_buffer_kwargs": buffer_kwargs}
        with warnings.catch_warnings():
            for message in cls.quiet_load_warnings:
                warnings.filterwarnings("ignore", message=message)
            model = super().load(  # type: ignore[misc]
                path,
                env=env,
                device=device,
                custom_objects=custom_objects,
                print_system_info=print_system_info,
                force_reset=force_reset,
                **kwargs,
            )
        for name, value in cls.settings_of_older_zips.items():
            if data is not None and name not in data and name not in kwargs:
                setattr(model, name, value)
        model._after_load(kwargs)
        if data is not None:
            model._check_recorded_settings(path, _saved_value(data, "settings", None), kwargs, accept_changed_settings)
        return model

    def _check_recorded_settings(self, path: Any, saved: Any, overrides: dict[str, Any], accept: bool) -> None:
        """Refuse (or, with ``accept``, name) a setting the loaded model runs with but was not saved with."""
        if not isinstance(saved, dict):
            warnings.warn(
                f"{path} was saved before models recorded their settings: it loads with today's "
                "hyperparams.py wherever the file holds no value of its own",
                UserWarning,
                stacklevel=3,
            )
            return
        given = {name.removesuffix("_kwargs") for name in overrides} | set(overrides)
        now = {
            key: value
            for key, value in self._settings_record().items()
            if self.recorded_attributes.get(key, key).split(".")[0] not in given
        }
        changed = settings_changes(saved, now)
        if not changed:
            return
        listed = "; ".join(changed)
        if not accept:
            raise ValueError(
                f"{path} was saved with settings this code would change (saved -> now): {listed}. "
                "Pass them to load (e.g. replay_buffer_kwargs=...) or accept_changed_settings=True "
                "to load it with today's values"
            )
        warnings.warn(
            f"{path}: loaded with today's settings, not those it was saved with (saved -> now): {listed}",
            UserWarning,
            stacklevel=3,
        )

    def set_env(self, env: Any, force_reset: bool = True) -> None:
        env = make_env_for(env, self.normalizes_observations, self.env_factory)
        if same_but_float_dtype(self.observation_space, env.observation_space):
            self.observation_space = env.observation_space
        super().set_env(env, force_reset=force_reset)  # type: ignore[misc]
