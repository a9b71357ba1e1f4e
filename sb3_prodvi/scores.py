"""Reference scores and score normalisation (paper, Table "Reference scores"; docs/method.rst, 'Backbone').

Gym scores are reported normalised by a *deep* TD3 (or SAC) measured at 1M environment steps::

    Deep-TD3-Norm(x) = (x - random) / (Deep-TD3 - random)

DMControl scores are reported as raw episode returns (every task's maximum is 1000), so
:func:`normalized_score` on a ``dm_control/...`` id returns the returns unchanged (as float).
"""

from __future__ import annotations

import difflib
from typing import overload

import numpy as np
from numpy.typing import ArrayLike

from sb3_prodvi.hyperparams import is_dmc_id
from sb3_prodvi.registry import ALGORITHMS, TASKS, ReferenceScores

__all__ = ["REFERENCES", "REFERENCE_SCORES", "ReferenceScores", "normalized_score", "reference_scores"]


#: The paper's reference scores of each Gym task of the registry (Deep-TD3 / Deep-SAC at 1M steps).
REFERENCE_SCORES: dict[str, ReferenceScores] = {t.env_id: t.scores for t in TASKS if t.scores is not None}

#: the reference agents a score is normalised by: the registry's non-ProDVI algorithms (a ReferenceScores field each)
REFERENCES: tuple[str, ...] = tuple(spec.name for spec in ALGORITHMS if not spec.is_prodvi)


def reference_scores(env_id: str) -> ReferenceScores:
    """The random / Deep-TD3 / Deep-SAC scores of a Gym task.

    :raises ValueError: no reference scores for ``env_id`` (DMC ids have none: raw returns).
    """
    try:
        return REFERENCE_SCORES[env_id]
    except KeyError:
        close = difflib.get_close_matches(str(env_id), list(REFERENCE_SCORES), n=2, cutoff=0.6)
        hint = f" Did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise ValueError(
            f"No reference scores for {env_id!r}.{hint} Known: {', '.join(REFERENCE_SCORES)}; "
            "DeepMind Control ids ('dm_control/...') are scored by raw return."
        ) from None


@overload
def normalized_score(env_id: str, returns: float, reference: str = ...) -> float: ...
@overload
def normalized_score(env_id: str, returns: ArrayLike, reference: str = ...) -> np.ndarray: ...


def normalized_score(env_id: str, returns: ArrayLike, reference: str = "deep_td3") -> float | np.ndarray:
    """Normalise returns by the paper's reference scores: ``(x - random) / (ref - random)``.

    :param env_id: a Gym task of the paper (``"Hopper-v5"``, ...) or a DMC id.
    :param returns: a scalar or an array of episode returns.
    :param reference: ``"deep_td3"`` (main tables) or ``"deep_sac"`` (SAC table).
    :return: a float for a scalar input, else an array of the same shape. For a DeepMind
        Control id the returns come back unchanged (as floats): the paper reports DMC raw.
    :raises ValueError: unknown ``reference`` or ``env_id`` without reference scores.
    """
    if reference not in REFERENCES:
        raise ValueError(f"reference must be one of {', '.join(map(repr, REFERENCES))}, got {reference!r}")
    values = np.asarray(returns, dtype=np.float64)
    if is_dmc_id(env_id):
        normalized = values.copy()
    else:
        ref = reference_scores(env_id)
        normalized = (values - ref.random) / (getattr(ref, reference) - ref.random)
    return float(normalized) if normalized.ndim == 0 else normalized
