"""Exploration as the paper (and TD3 / TD7) does it, for ProDVI and the Deep reference agents.

* **Warm-up**: the first ``learning_starts`` actions are pure ``U(low, high)``. SB3 adds the
  exploration noise to its uniform warm-up actions too, which piles mass on the bounds (about 4%
  of Hopper's warm-up action entries come out at exactly +-1); :class:`UniformWarmupMixin` turns
  the noise off until ``learning_starts``.
* **After warm-up**: ``N(0, sigma^2)`` per action dimension on SB3's [-1, 1] scale
  (:func:`gaussian_exploration_noise`), clipped to the bounds by SB3.
* A run whose ``learning_starts`` reaches its total steps makes no gradient update at all:
  :class:`UniformWarmupMixin` warns when ``learn()`` starts such a run.
* The noise draws from the model's own ``exploration`` stream, the warm-up actions from the
  action space's generator (:mod:`sb3_prodvi.common.streams`, which :class:`UniformWarmupMixin`
  brings in), not from numpy's process-wide generator.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from stable_baselines3.common.noise import ActionNoise

from sb3_prodvi.common.streams import GaussianActionNoise, RandomStreamsMixin

__all__ = ["GaussianActionNoise", "UniformWarmupMixin", "gaussian_exploration_noise"]


def gaussian_exploration_noise(action_space: Any, sigma: float | None) -> GaussianActionNoise | None:
    """``N(0, sigma^2)`` per action dimension on SB3's [-1, 1] action scale, or ``None``."""
    if not sigma or action_space is None:
        return None
    dim = int(np.prod(action_space.shape))
    return GaussianActionNoise(mean=np.zeros(dim), sigma=float(sigma) * np.ones(dim))


def _caller_stacklevel() -> int:
    """The ``stacklevel`` of the first frame outside SB3 and this package: the user's ``learn()``."""
    import inspect
    import os

    import stable_baselines3

    inside = (os.path.dirname(stable_baselines3.__file__), os.path.dirname(os.path.dirname(__file__)))
    frame, level = inspect.currentframe(), 0
    while frame is not None and frame.f_code.co_filename.startswith(inside):
        frame, level = frame.f_back, level + 1
    return max(level, 1)


class UniformWarmupMixin(RandomStreamsMixin):
    """Place before SB3's ``OffPolicyAlgorithm`` subclass in the MRO; brings the model's own
    random streams (:class:`~sb3_prodvi.common.streams.RandomStreamsMixin`) with it."""

    num_timesteps: int
    learning_starts: int
    use_sde: bool
    use_sde_at_warmup: bool
    _n_updates: int

    @property
    def n_updates(self) -> int:
        """Gradient updates made so far (none during the warm-up), as logged under ``train/n_updates``."""
        return int(self._n_updates)

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        warmup = self.num_timesteps < learning_starts and not (self.use_sde and self.use_sde_at_warmup)
        # SB3 samples U(low, high) during warm-up, then adds action_noise: keep it pure uniform
        return super()._sample_action(learning_starts, None if warmup else action_noise, n_envs)  # type: ignore[misc]

    def _setup_learn(self, total_timesteps: int, *args: Any, **kwargs: Any) -> tuple[int, Any]:
        total, callback = super()._setup_learn(total_timesteps, *args, **kwargs)
        # SB3 trains only once num_timesteps > learning_starts; `total` already counts earlier runs
        if self.learning_starts >= total:
            warnings.warn(
                f"learning_starts={self.learning_starts} >= the run's {total} total steps: every action "
                "is a uniform random warm-up action and no gradient update will happen. Lower "
                "learning_starts (paper: 25000 of 1M steps) or train longer.",
                UserWarning,
                stacklevel=_caller_stacklevel(),
            )
        return total, callback
