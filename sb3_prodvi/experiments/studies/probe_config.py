"""The settings of one probe study (:mod:`~sb3_prodvi.experiments.studies.probe`): one object for the
distillation, the two arms' training and the checkpoints where their losses are recorded."""

from __future__ import annotations

from dataclasses import dataclass

from sb3_prodvi.hyperparams import NETWORK, NORM, PRODVI, STUDY


@dataclass(frozen=True)
class ProbeConfig:
    """The settings of one probe study (defaults: the paper's, except the budgets).

    :param updates: gradient updates per arm (paper: 0.25M and 0.5M).
    :param checkpoints: update counts where losses are recorded (``updates`` is always added).
    :param n_synthetic: synthetic transitions of the distillation.
    :param distill_epochs: its epochs. :param hidden_dim, z_dim: the network widths.
    :param eval_batches: minibatches of the ``train`` metric. :param holdout_fraction: held-out share.
    """

    updates: int = STUDY.probe_updates
    checkpoints: tuple[int, ...] = ()
    n_synthetic: int = STUDY.probe_n_synthetic
    distill_epochs: int = PRODVI.epochs
    hidden_dim: int = NETWORK.hidden_dim
    z_dim: int = NETWORK.z_dim
    batch_size: int = PRODVI.batch_size
    learning_rate: float = PRODVI.learning_rate
    weight_decay: float = PRODVI.weight_decay
    obs_clip: float = NORM.clip_obs  # inputs and targets, and the distillation's synthetic data
    eval_batches: int = 10
    holdout_fraction: float = 0.1

    def points(self) -> list[int]:
        """Sorted checkpoints, with 0 and ``updates``, none beyond ``updates``."""
        return sorted({0, int(self.updates), *(int(c) for c in self.checkpoints if 0 <= c <= self.updates)})
