"""The prior's input distribution (docs/method.rst, 'Distillation'), shared by ``prodvi check`` and distillation.

``o ~ N(0, I)`` clipped to ``±obs_clip`` and ``a ~ U(low, high)``: one definition, used by
:meth:`~sb3_prodvi.sandbox.PriorSandbox.random_inputs` (probes, checks) and by
:mod:`sb3_prodvi.distill.synthetic` (the pretraining data). Numpy only.
"""

from __future__ import annotations

import numpy as np

from sb3_prodvi.hyperparams import NORM

__all__ = ["sample_inputs"]


def sample_inputs(
    rng: np.random.Generator,
    n_rows: int,
    obs_dim: int,
    action_low: np.ndarray,
    action_high: np.ndarray,
    obs_clip: float = NORM.clip_obs,
) -> tuple[np.ndarray, np.ndarray]:
    """The prior's input distribution (docs/method.rst, 'Distillation'): ``o ~ N(0, I)`` clipped to ``±obs_clip`` and
    ``a ~ U(low, high)``, as float64 arrays ``(n_rows, obs_dim)`` and ``(n_rows, act_dim)``."""
    obs = rng.standard_normal((n_rows, obs_dim))
    np.clip(obs, -obs_clip, obs_clip, out=obs)  # in place: no second (n_rows, obs_dim) array
    act = rng.uniform(action_low, action_high, size=(n_rows, len(action_low)))
    return obs, act
