"""DeepMind Control Suite tasks as flat-``Box`` Gymnasium environments (through shimmy).

``make_dmc_env("dm_control/dog-run-v0")`` builds, from the inside out:

1. shimmy's ``DmControlCompatibilityV0`` around ``dm_control.suite.load(domain, task)``
   (``gymnasium.make`` of the id shimmy registers, without Gymnasium's passive checker);
2. :class:`FlattenDMCObservation`: the dict observation becomes one ``float32`` vector;
3. :class:`DMCActionRepeat` (``DMC.action_repeat`` = 2): each agent action is applied for 2
   control steps ("frames"), rewards are summed, and the repeat stops early when the episode
   terminates or is truncated. A DMC episode is 1000 frames, i.e. 500 agent steps, and the
   paper's 500k agent steps are 1M frames.

Reset, seeding, spaces, rendering and closing go through shimmy. Stepping calls the
dm_control environment directly and converts only the last frame's observation: shimmy's
per-frame dict copies cost about as much as everything else in the wrapper stack together
(``benchmarks/bench_dmc.py``). Termination follows shimmy's rule: a last time step with
discount 0 is ``terminated``, any other last step ``truncated``.

Flattening order (stable, documented, shared with ``sb3_prodvi.prior.describe``): the keys in
the order of the dm_control task's ``observation_spec()`` (the order the task's
``get_observation`` fills its ``OrderedDict``; *not* the alphabetical order of shimmy's
``gymnasium.spaces.Dict``), each array flattened in C order; scalars take one slot.
:func:`dmc_observation_layout` returns that order as ``[(key, size), ...]``. For the paper's
domains it is:

* dog (223 dims): joint_angles 73, joint_velocites 73 (sic, dm_control's spelling),
  torso_pelvis_height 2, z_projection 9, torso_com_velocity 3, inertial_sensors 9,
  foot_forces 12, touch_sensors 4, actuator_state 38;
* humanoid (67 dims): joint_angles 21, head_height 1, extremities 12, torso_vertical 3,
  com_velocity 3, velocity 27.

dm_control returns ``float64`` arrays; the flat vector is ``float32`` (what the networks use),
which halves the replay buffer.
"""

from __future__ import annotations

import difflib
from functools import cache
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_prodvi._extras import require
from sb3_prodvi.hyperparams import DMC
from sb3_prodvi.registry import task_ids

#: The paper's DMControl tasks (dog and humanoid domains), from the registry.
PAPER_DMC_TASKS: tuple[str, ...] = task_ids("dmc", in_paper=True)


def _require_dmc() -> None:
    """Import shimmy and dm_control (which registers the ``dm_control/...`` ids) or name the extra."""
    require("dm_control", "dmc", "DeepMind Control tasks")
    require("shimmy", "dmc", "DeepMind Control tasks")


class ActionRepeat(gym.Wrapper):
    """Apply each action ``repeat`` times, summing rewards; stop early when the episode ends.

    The returned observation and ``info`` are those of the last inner step taken.
    ``info["frames"]`` counts the inner steps actually taken for this agent step.
    """

    def __init__(self, env: gym.Env, repeat: int = DMC.action_repeat):
        if int(repeat) < 1:
            raise ValueError(f"action repeat must be a positive integer, got {repeat!r}")
        super().__init__(env)
        self.repeat = int(repeat)

    def step(self, action):
        total_reward, frames = 0.0, 0
        for _ in range(self.repeat):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total_reward += float(reward)
            frames += 1
            if terminated or truncated:
                break
        info["frames"] = frames
        return obs, total_reward, terminated, truncated, info


def _observation_spec(env: gym.Env) -> Any:
    """The dm_control ``observation_spec()`` behind a shimmy environment."""
    dm_env = getattr(env.unwrapped, "_env", None)
    if dm_env is None or not hasattr(dm_env, "observation_spec"):
        raise ValueError(f"{env.unwrapped!r} is not a shimmy dm_control environment")
    return dm_env.observation_spec()


class FlattenDMCObservation(gym.ObservationWrapper):
    """Flatten a dm_control dict observation into one ``float32`` vector in spec order.

    See the module docstring for the order. Every entry must be a non-image numeric array;
    pixel observations are rejected with a ``ValueError``. The action space (``float64`` in
    dm_control) is presented as the same bounds in ``float32``, like Gymnasium's MuJoCo tasks.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        spec = _observation_spec(env)
        if not isinstance(spec, dict):  # OrderedDict included
            raise ValueError(f"expected a dict observation spec from dm_control, got {type(spec).__name__}")
        layout = []
        for key, array_spec in spec.items():
            shape = tuple(array_spec.shape)
            if len(shape) >= 3 or np.dtype(array_spec.dtype) == np.uint8:
                raise ValueError(
                    f"dm_control observation {key!r} has shape {shape} and dtype {array_spec.dtype} "
                    "(an image?). ProDVI supports flat Box observations and Box actions: "
                    "use proprioceptive (state) DMC tasks."
                )
            layout.append((key, int(np.prod(shape, dtype=np.int64))))
        self.layout: list[tuple[str, int]] = layout
        self._keys = [key for key, _ in layout]
        dim = sum(size for _, size in layout)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        inner_actions = env.action_space
        if isinstance(inner_actions, spaces.Box) and inner_actions.dtype != np.float32:
            self.action_space = spaces.Box(
                inner_actions.low.astype(np.float32), inner_actions.high.astype(np.float32), dtype=np.float32
            )

    def observation(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        # ravel keeps C order; concatenate casts float64 -> float32 once into the output.
        return np.concatenate([np.ravel(observation[key]) for key in self._keys], dtype=np.float32)


class DMCActionRepeat(ActionRepeat):
    """:class:`ActionRepeat` for a :class:`FlattenDMCObservation`-wrapped shimmy env, stepping
    dm_control directly (see the module docstring). ``info`` holds ``frames`` and
    ``timestep.discount`` of the last frame.

    With ``render_mode="human"`` it falls back to stepping through shimmy, which renders.
    """

    def __init__(self, env: gym.Env, repeat: int = DMC.action_repeat):
        super().__init__(env, repeat)
        flatten = env
        while not isinstance(flatten, FlattenDMCObservation):
            if not isinstance(flatten, gym.Wrapper):
                raise ValueError("DMCActionRepeat must wrap a FlattenDMCObservation-wrapped shimmy env")
            flatten = flatten.env
        self._flatten = flatten
        self._dm_env = cast(Any, env.unwrapped)._env  # shimmy's DmControlCompatibilityV0 holds the dm_env
        self._direct = getattr(env.unwrapped, "render_mode", None) != "human"

    def step(self, action):
        if not self._direct:
            return super().step(action)
        total_reward, frames = 0.0, 0
        for _ in range(self.repeat):
            timestep = self._dm_env.step(action)
            total_reward += float(timestep.reward or 0.0)
            frames += 1
            if timestep.last():
                break
        done = timestep.last()
        terminated = bool(done and timestep.discount == 0)
        truncated = bool(done and not terminated)
        info = {"frames": frames, "timestep.discount": float(timestep.discount)}
        return self._flatten.observation(timestep.observation), total_reward, terminated, truncated, info


def _check_dmc_id(env_id: str) -> None:
    if env_id not in gym.registry:
        known = [k for k in gym.registry if k.startswith("dm_control/")]
        close = difflib.get_close_matches(env_id, known, n=3, cutoff=0.6)
        hint = f" Did you mean {', '.join(close)}?" if close else ""
        raise ValueError(
            f"Unknown DeepMind Control id {env_id!r}.{hint} Ids look like 'dm_control/<domain>-<task>-v0'; "
            f"the paper's tasks are {', '.join(PAPER_DMC_TASKS)}."
        )


def make_dmc_env(
    env_id: str,
    action_repeat: int = DMC.action_repeat,
    env_kwargs: dict[str, Any] | None = None,
) -> gym.Env:
    """One DMC environment: shimmy + :class:`FlattenDMCObservation` + :class:`DMCActionRepeat`.

    :param env_id: a shimmy id, e.g. ``"dm_control/dog-run-v0"``.
    :param action_repeat: frames per agent step (paper: 2).
    :param env_kwargs: passed to ``gymnasium.make`` (shimmy accepts ``task_kwargs``,
        ``environment_kwargs``, ``render_mode``, ...).
    :raises MissingExtraError: shimmy or dm_control is not installed (``pip install 'sb3-prodvi[dmc]'``).
    :raises ValueError: unknown id or pixel observations.
    """
    _require_dmc()
    _check_dmc_id(env_id)
    kwargs = {"disable_env_checker": True, **(env_kwargs or {})}
    env = FlattenDMCObservation(gym.make(env_id, **kwargs))
    return DMCActionRepeat(env, action_repeat)


@cache
def _cached_layout(env_id: str) -> tuple[tuple[str, int], ...]:
    env = make_dmc_env(env_id, action_repeat=1)
    try:
        return tuple(env.get_wrapper_attr("layout"))
    finally:
        env.close()


def dmc_observation_layout(env_id: str) -> list[tuple[str, int]]:
    """The flattening order of a DMC task's observation: ``[(key, size), ...]``.

    The sizes sum to the flat observation dimension of :func:`make_dmc_env` / ``make_env``.
    ``dmc_observation_layout("dm_control/humanoid-run-v0")[:2] == [("joint_angles", 21),
    ("head_height", 1)]``.
    """
    return list(_cached_layout(env_id))
