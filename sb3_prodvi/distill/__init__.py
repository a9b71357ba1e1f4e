"""Stage 3 of the prior pipeline: a prior program → pretrained encoder weights (docs/method.rst, 'Distillation').

* :mod:`~sb3_prodvi.distill.synthetic` — the synthetic transitions, made block by block
  through the sandbox in bounded memory (numpy only);
* :mod:`~sb3_prodvi.distill.training` — encoder+decoder pretraining on the synthetic data and
  :func:`pretrained_modules` (cache or train);
* :mod:`~sb3_prodvi.distill.pretrain` — into a model: :func:`shrink_and_perturb`,
  :func:`distil_prior` (from a :class:`DistillConfig`), :func:`pretrain_from_prior` (the same by
  keywords) and :func:`apply_prior` (what ``prior=`` runs);
* :mod:`~sb3_prodvi.distill.config` — :class:`DistillConfig`, the settings of one distillation;
* :mod:`~sb3_prodvi.distill.cache` — pretrained weights on disk, keyed by what actually ran.

Imports :mod:`sb3_prodvi.sandbox` and :mod:`sb3_prodvi.prior`, never the reverse.
"""

from __future__ import annotations

import importlib

_NAMES = {
    **dict.fromkeys(("cache_key", "default_cache_dir", "pretraining_fields"), "cache"),
    "DistillConfig": "config",
    "PretrainReport": "report",
    **dict.fromkeys(("apply_prior", "distil_prior", "pretrain_from_prior", "shrink_and_perturb"), "pretrain"),
    **dict.fromkeys(("fresh_modules", "pretrain_state_action_modules", "pretrained_modules", "synthetic_loss"), "training"),
    **dict.fromkeys(
        ("SyntheticTransitions", "TargetStatistics", "block_rows_for", "scale_actions", "synthetic_inputs"), "synthetic"
    ),
}

__all__ = sorted(_NAMES)


def __getattr__(name: str):
    # lazy, so that the numpy-only synthetic data (``sb3_prodvi.distill.synthetic``) imports
    # without torch; the names load from their module on first use
    if name in _NAMES:
        return getattr(importlib.import_module(f"sb3_prodvi.distill.{_NAMES[name]}"), name)
    raise AttributeError(f"module 'sb3_prodvi.distill' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_NAMES})
