"""The settings of one distillation, as one object (STYLE.md: a component's settings travel
together). :func:`dataclasses.asdict` of a :class:`DistillConfig` is part of the pretraining
cache key (:func:`~sb3_prodvi.distill.cache.pretraining_fields`). Defaults from ``hyperparams.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sb3_prodvi import hyperparams
from sb3_prodvi.hyperparams import PRODVI, SYNTHETIC

__all__ = ["DistillConfig"]


@dataclass(frozen=True)
class DistillConfig:
    """What determines the pretrained encoder+decoder, besides the prior and the network shapes.

    :param n_synthetic: synthetic transitions N (paper: 7M).
    :param epochs: passes over the synthetic data.
    :param batch_size: rows per AdamW step.
    :param learning_rate: AdamW learning rate.
    :param weight_decay: AdamW weight decay.
    :param seed: seeds the synthetic inputs, the pretrained network's initialisation and the shuffling.
    :param obs_clip: synthetic observations and normalised targets are clipped to ``±obs_clip``;
        ``None`` (the default): derived, not a second number: :func:`~sb3_prodvi.distill.pretrain.distil_prior`
        takes the clip of the model's NormMethod env, else ``NORM.clip_obs`` (:meth:`with_clip`).
    :param chunk_bytes: float64 bytes of one *block* of synthetic data (sets the rows per block,
        :func:`~sb3_prodvi.distill.synthetic.block_rows_for`). The field keeps its old name: it is
        part of the pretraining cache key, so existing cache entries stay valid.
    :param max_ram_bytes: the float32 targets are kept between epochs when they fit in this;
        otherwise every epoch regenerates them through the sandbox.
    :raises ValueError: a count that is not a positive integer (seed: non-negative), or a rate
        that is not a finite number >= 0.
    """

    n_synthetic: int = PRODVI.n_synthetic
    epochs: int = PRODVI.epochs
    batch_size: int = PRODVI.batch_size
    learning_rate: float = PRODVI.learning_rate
    weight_decay: float = PRODVI.weight_decay
    seed: int = 0
    obs_clip: float | None = None
    chunk_bytes: int = SYNTHETIC.block_bytes
    max_ram_bytes: int = SYNTHETIC.max_ram_bytes

    def __post_init__(self) -> None:
        for name, least in (
            ("n_synthetic", 1),
            ("epochs", 1),
            ("batch_size", 1),
            ("seed", 0),
            ("chunk_bytes", 1),
            ("max_ram_bytes", 0),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
                raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
            object.__setattr__(self, name, int(value))
        for name in ("learning_rate", "weight_decay", "obs_clip"):
            value = getattr(self, name)
            if name == "obs_clip" and value is None:
                continue  # derived: with_clip()
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float, np.number))
                or not np.isfinite(value)
                or value < 0
            ):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
            object.__setattr__(self, name, float(value))

    def with_clip(self, clip_obs: float | None = None) -> DistillConfig:
        """This config with its clip decided: its own ``obs_clip``, else ``clip_obs`` (the model's
        normaliser's), else ``NORM.clip_obs``. The resolved config is the cache key."""
        if self.obs_clip is not None:
            return self
        return replace(self, obs_clip=float(hyperparams.NORM.clip_obs if clip_obs is None else clip_obs))

    @property
    def clip(self) -> float:
        """The clip this config distils at: ``obs_clip``, or ``NORM.clip_obs`` while it is undecided (:meth:`with_clip`)."""
        return float(hyperparams.NORM.clip_obs if self.obs_clip is None else self.obs_clip)
