"""Stage 3 of the prior pipeline: a prior program → pretrained encoder weights (SPEC §3.6–3.9).

* :mod:`~sb3_prodvi.distill.synthetic` — the synthetic transitions, made chunk by chunk
  through the sandbox in bounded memory (numpy only);
* :mod:`~sb3_prodvi.distill.pretrain` — encoder+decoder pretraining, :func:`shrink_and_perturb`,
  :func:`pretrain_from_prior` and :func:`apply_prior` (what ``prior=`` runs);
* :mod:`~sb3_prodvi.distill.cache` — pretrained weights on disk, keyed by what actually ran.

Imports :mod:`sb3_prodvi.sandbox` and :mod:`sb3_prodvi.prior`, never the reverse.
"""

from sb3_prodvi.distill.cache import cache_key, default_cache_dir
from sb3_prodvi.distill.pretrain import (
    PretrainReport, apply_prior, pretrain_from_prior, pretrain_state_action_modules, shrink_and_perturb,
    synthetic_loss,
)
from sb3_prodvi.distill.synthetic import SyntheticTransitions, TargetStatistics, scale_actions, synthetic_inputs

__all__ = [
    "PretrainReport", "SyntheticTransitions", "TargetStatistics", "apply_prior", "cache_key",
    "default_cache_dir", "pretrain_from_prior", "pretrain_state_action_modules", "scale_actions",
    "shrink_and_perturb", "synthetic_inputs", "synthetic_loss",
]
