"""NormMethod: an episode-aware observation normaliser for online RL, as a VecEnv wrapper.

The rule (paper appendix "NormMethod", docs/method.rst, 'NormMethod'; AnonMethod's code is not public):

* Each finished episode contributes its observation mean ``m_e``, variance ``v_e`` and return
  ``R_e`` (observations are the reset observation, every later one and the terminal one).
* The last ``|Q|`` episodes' ``(m_e, v_e, R_e)`` are kept in a queue.
* An episode is folded into the statistics unless its return is *abnormally low*: once the
  queue holds at least ``min_episodes_for_exclusion`` episodes (10), ``R_e`` below Tukey's lower
  fence ``Q1 - iqr_factor * IQR`` (1.5) of the queued returns is left out. The episode still enters the
  queue, so a lasting drop in returns stops being an outlier after a while.
* Folding is an exponential moving average with ``beta = 1 - 1/|Q|`` of the first and second
  moments, bias-corrected like Adam (so the first accepted episode gives its own statistics,
  not a mix with the 0/1 prior):  ``mu = M1 / W``, ``sigma^2 = M2 / W - mu^2`` with
  ``M1 <- beta M1 + (1-beta) m_e``, ``M2 <- beta M2 + (1-beta)(v_e + m_e^2)``,
  ``W <- beta W + (1-beta)``. The variance is that of the EMA-weighted mixture of episodes,
  so it includes the spread *between* episodes.
* ``obs -> clip((obs - mu) / sqrt(sigma^2 + eps), -clip_obs, clip_obs)`` (10).

The numbers in brackets are the paper's, the fields of
:class:`~sb3_prodvi.hyperparams.NormMethodSettings` (``NORM``), which every piece here takes
explicitly. The saved statistics record the settings they ran with, so a model saved with other
settings (or before they were saved) normalises as it did when it was saved.

The wrapper subclasses SB3's ``VecNormalize`` (``norm_reward=False``) and keeps its statistics
in ``obs_rms``, so SB3's off-policy plumbing (raw observations in the replay buffer, batches
normalised at sample time through ``normalize_obs``) and ``sync_envs_normalization`` (used by
``EvalCallback``) work unchanged.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from typing import Any, cast

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sb3_prodvi.hyperparams import GYM, NORM, NormMethodSettings, refuse_renamed_keywords

# what statistics saved before they recorded their settings (issue 16) were produced with
SETTINGS_OF_OLDER_STATISTICS = NormMethodSettings(clip_obs=10.0, min_episodes_for_exclusion=10, iqr_factor=1.5, epsilon=1e-8)


def is_abnormally_low(episode_return: float, queued_returns: np.ndarray, settings: NormMethodSettings) -> bool:
    """NormMethod's exclusion rule: below Tukey's lower fence (``settings.iqr_factor``) of the
    queued returns, once they number ``settings.min_episodes_for_exclusion``."""
    if len(queued_returns) < settings.min_episodes_for_exclusion:
        return False
    q1, q3 = np.percentile(queued_returns, [25.0, 75.0])
    return bool(episode_return < q1 - settings.iqr_factor * (q3 - q1))


class EpisodeEMAStatistics:
    """Bias-corrected EMA of per-episode observation moments, plus the queue of recent episodes.

    :param settings: the exclusion rule's ``iqr_factor`` and ``min_episodes_for_exclusion``.
    """

    def __init__(self, shape: tuple[int, ...], queue_size: int, settings: NormMethodSettings = NORM):
        if queue_size < 1:
            raise ValueError(f"queue_size must be >= 1, got {queue_size}")
        self.settings = settings
        self.queue_size = queue_size
        self.beta = 1.0 - 1.0 / queue_size
        self.first_moment = np.zeros(shape, dtype=np.float64)
        self.second_moment = np.zeros(shape, dtype=np.float64)
        self.weight = 0.0  # 1 - beta^n after n accepted episodes
        self.queue: deque[tuple[np.ndarray, np.ndarray, float]] = deque(maxlen=queue_size)
        self.n_accepted = 0
        self.n_excluded = 0

    @property
    def mean(self) -> np.ndarray:
        return self.first_moment / self.weight if self.weight > 0 else np.zeros_like(self.first_moment)

    @property
    def var(self) -> np.ndarray:
        if self.weight == 0:
            return np.ones_like(self.second_moment)
        return np.maximum(self.second_moment / self.weight - self.mean**2, 0.0)

    def add_episode(self, ep_mean: np.ndarray, ep_var: np.ndarray, ep_return: float) -> bool:
        """Queue one finished episode; fold it into the EMA unless abnormally low. Returns accepted."""
        returns = np.array([r for _, _, r in self.queue], dtype=np.float64)
        accepted = not is_abnormally_low(ep_return, returns, self.settings)
        self.queue.append((ep_mean.copy(), ep_var.copy(), float(ep_return)))
        if accepted:
            b = self.beta
            self.first_moment = b * self.first_moment + (1 - b) * ep_mean
            self.second_moment = b * self.second_moment + (1 - b) * (ep_var + ep_mean**2)
            self.weight = b * self.weight + (1 - b)
            self.n_accepted += 1
        else:
            self.n_excluded += 1
        return accepted


class NormMethodVecEnv(VecNormalize):
    """Observation normaliser with episode-level EMA statistics that skip abnormally low returns.

    :param venv: the vectorised environment (flat ``Box`` observations only).
    :param queue_size: episode history ``|Q|`` (Gym 200, DMControl 400); EMA ``beta = 1 - 1/|Q|``.
    :param settings: :class:`~sb3_prodvi.hyperparams.NormMethodSettings`: normalised observations
        are clipped to ``[-clip_obs, clip_obs]``, ``epsilon`` in the std, the exclusion rule's
        ``iqr_factor`` and ``min_episodes_for_exclusion``. ``settings`` says what this env runs
        with; restored statistics (:meth:`set_statistics`) bring their own.
    :param training: update statistics from the episodes seen; ``False`` freezes them
        (evaluation envs, whose statistics are synced from the training env).
    """

    def __init__(
        self,
        venv: VecEnv,
        queue_size: int = GYM.norm_queue_size,
        settings: NormMethodSettings = NORM,
        training: bool = True,
        **renamed: Any,
    ):
        # the settings object replaced these keywords
        refuse_renamed_keywords(
            "NormMethodVecEnv",
            renamed,
            {
                name: f"is now a field of settings: settings=dataclasses.replace(NORM, {name}=...)"
                for name in NormMethodSettings.__dataclass_fields__
            },
        )
        if not isinstance(settings, NormMethodSettings):
            raise TypeError(f"settings must be a NormMethodSettings (hyperparams.NORM), got {type(settings).__name__}")
        space = venv.observation_space
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            raise ValueError(
                f"NormMethodVecEnv supports flat Box observation spaces, got {space}. "
                "Flatten dict observations first (make_env does this for DMControl)."
            )
        super().__init__(
            venv, training=training, norm_obs=True, norm_reward=False, clip_obs=settings.clip_obs, epsilon=settings.epsilon
        )
        self.stats = EpisodeEMAStatistics(space.shape, queue_size, settings)
        self._reset_episode_accumulators()
        self._raw_terminal: list[tuple[np.ndarray, np.ndarray]] = []  # (normalised, raw) of this step

    @property
    def queue_size(self) -> int:
        return self.stats.queue_size

    @property
    def settings(self) -> NormMethodSettings:
        """The NormMethod settings this normaliser runs with (those of restored statistics after
        :meth:`set_statistics`)."""
        return self.stats.settings

    @property
    def _rms(self) -> RunningMeanStd:
        """``obs_rms`` as the one ``RunningMeanStd`` it is here (flat Box observations; SB3's type
        also allows a dict of them)."""
        return cast(RunningMeanStd, self.obs_rms)

    def _reset_episode_accumulators(self) -> None:
        (dim,) = cast(spaces.Box, self.observation_space).shape  # a flat Box (checked in __init__)
        self._ep_count = np.zeros(self.num_envs, dtype=np.int64)
        self._ep_sum = np.zeros((self.num_envs, dim), dtype=np.float64)
        self._ep_sumsq = np.zeros((self.num_envs, dim), dtype=np.float64)
        self._ep_return = np.zeros(self.num_envs, dtype=np.float64)

    def _accumulate(self, env_idx: np.ndarray, obs: np.ndarray) -> None:
        obs = np.asarray(obs, dtype=np.float64)
        self._ep_count[env_idx] += 1
        self._ep_sum[env_idx] += obs
        self._ep_sumsq[env_idx] += obs**2

    def _finish_episode(self, i: int) -> None:
        n = max(self._ep_count[i], 1)
        ep_mean = self._ep_sum[i] / n
        ep_var = np.maximum(self._ep_sumsq[i] / n - ep_mean**2, 0.0)
        self.stats.add_episode(ep_mean, ep_var, self._ep_return[i])
        self._publish_statistics()
        self._ep_count[i] = 0
        self._ep_sum[i] = 0.0
        self._ep_sumsq[i] = 0.0
        self._ep_return[i] = 0.0

    def reset(self) -> np.ndarray:
        obs = cast(np.ndarray, self.venv.reset())  # flat Box observations (checked in __init__)
        self.old_obs = obs
        self.returns = np.zeros(self.num_envs)
        if self.training:
            self._reset_episode_accumulators()  # an interrupted episode is dropped, not folded in
            self._accumulate(np.arange(self.num_envs), obs)
        return self.normalize_obs(obs)

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        obs = cast(np.ndarray, obs)  # flat Box observations (checked in __init__)
        self.old_obs = obs
        self.old_reward = rewards
        self._raw_terminal = []
        if self.training:
            self._ep_return += rewards
            running = np.flatnonzero(~dones)
            self._accumulate(running, obs[running])
        for i in map(int, np.flatnonzero(dones)):
            raw_terminal = infos[i].get("terminal_observation")
            if self.training:
                if raw_terminal is not None:
                    self._accumulate(np.array([i]), raw_terminal[None])
                self._finish_episode(i)
                self._accumulate(np.array([i]), obs[i : i + 1])  # first obs of the next episode
            if raw_terminal is not None:
                normalized = self.normalize_obs(raw_terminal)
                # SB3 recovers the terminal obs with unnormalize_obs(), which cannot undo the clip:
                # remember the exact raw array for this step's terminal obs (see unnormalize_obs).
                self._raw_terminal.append((normalized, np.array(raw_terminal)))
                infos[i]["terminal_observation"] = normalized
        return self.normalize_obs(obs), rewards, dones, infos

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:  # type: ignore[override]
        """``clip((obs - mu) / sqrt(var + eps), -clip_obs, clip_obs)`` as float32 (a new array)."""
        return self._normalize_obs(obs, self._rms).astype(np.float32)  # no deepcopy needed: fresh array

    def unnormalize_obs(self, obs: np.ndarray) -> np.ndarray:  # type: ignore[override]
        """Inverse of ``normalize_obs``; exact for the terminal observations of the last step.

        SB3 copies ``infos[i]["terminal_observation"]`` into a row of its own array before calling
        this, so the match is by value (the float32 values survive that copy exactly)."""
        for normalized, raw in self._raw_terminal:
            if np.shape(obs) == normalized.shape and np.array_equal(obs, normalized):
                return raw.copy()
        return cast(np.ndarray, super().unnormalize_obs(obs))

    # --- statistics as plain data: saved with the model, synced to evaluation envs ---------------

    def get_statistics(self) -> dict[str, Any]:
        """Everything needed to reproduce the normaliser, as numpy arrays / floats."""
        s = self.stats
        return {
            "queue_size": s.queue_size,
            "first_moment": s.first_moment.copy(),
            "second_moment": s.second_moment.copy(),
            "weight": s.weight,
            "queue": [(m.copy(), v.copy(), r) for m, v, r in s.queue],
            "n_accepted": s.n_accepted,
            "n_excluded": s.n_excluded,
            "clip_obs": self.clip_obs,
            "epsilon": self.epsilon,
            "settings": dataclasses.asdict(s.settings),
        }

    def set_statistics(self, state: dict[str, Any]) -> None:
        """Restore statistics produced by :meth:`get_statistics` (e.g. from a saved model), with the
        settings they were produced with (statistics saved before they recorded them: their
        ``clip_obs`` and ``epsilon`` and :data:`SETTINGS_OF_OLDER_STATISTICS`' exclusion rule)."""
        if tuple(np.shape(state["first_moment"])) != self.observation_space.shape:
            raise ValueError(
                f"normaliser statistics are for observations of shape {np.shape(state['first_moment'])}, "
                f"this env has {self.observation_space.shape}"
            )
        saved = state.get("settings") or {
            **dataclasses.asdict(SETTINGS_OF_OLDER_STATISTICS),
            "clip_obs": state["clip_obs"],
            "epsilon": state["epsilon"],
        }
        s = EpisodeEMAStatistics(self.observation_space.shape, int(state["queue_size"]), NormMethodSettings(**saved))
        s.first_moment = np.array(state["first_moment"], dtype=np.float64)
        s.second_moment = np.array(state["second_moment"], dtype=np.float64)
        s.weight = float(state["weight"])
        s.queue.extend((np.array(m), np.array(v), float(r)) for m, v, r in state["queue"])
        s.n_accepted, s.n_excluded = int(state["n_accepted"]), int(state["n_excluded"])
        self.stats = s
        self.clip_obs, self.epsilon = s.settings.clip_obs, s.settings.epsilon
        self._publish_statistics()

    def _publish_statistics(self) -> None:
        """Copy the EMA statistics into ``obs_rms``: what ``normalize_obs`` and SB3's sync read."""
        self._rms.mean, self._rms.var = self.stats.mean, self.stats.var
        self._rms.count = float(self.stats.n_accepted)

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        if not hasattr(self.stats, "settings"):  # pickled before the statistics recorded their settings
            self.stats.settings = dataclasses.replace(
                SETTINGS_OF_OLDER_STATISTICS, clip_obs=float(self.clip_obs), epsilon=float(self.epsilon)
            )

    def set_venv(self, venv: VecEnv) -> None:
        super().set_venv(venv)
        self._reset_episode_accumulators()
        self._raw_terminal = []


def find_normmethod(env: VecEnv | None) -> NormMethodVecEnv | None:
    """The ``NormMethodVecEnv`` inside a stack of VecEnv wrappers, or ``None``."""
    while isinstance(env, VecEnvWrapper):
        if isinstance(env, NormMethodVecEnv):
            return env
        env = env.venv
    return None


def sync_normalization(train_env: VecEnv, eval_env: VecEnv) -> None:
    """Copy NormMethod statistics from a training env to an evaluation env (both wrapped)."""
    src, dst = find_normmethod(train_env), find_normmethod(eval_env)
    if src is None or dst is None:
        raise ValueError("sync_normalization needs a NormMethodVecEnv in both the training and the evaluation env")
    dst.set_statistics(src.get_statistics())
