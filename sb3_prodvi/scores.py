"""Reference scores and score normalisation (paper, Table "Reference scores"; SPEC section 2).

Gym scores are reported normalised by a *deep* TD3 (or SAC) measured at 1M environment steps::

    Deep-TD3-Norm(x) = (x - random) / (Deep-TD3 - random)

DMControl scores are reported as raw episode returns (every task's maximum is 1000), so
:func:`normalized_score` on a ``dm_control/...`` id returns the returns unchanged (as float).
"""

from __future__ import annotations

import difflib
from typing import NamedTuple, overload

import numpy as np
from numpy.typing import ArrayLike

from sb3_prodvi.hyperparams import is_dmc_id


class ReferenceScores(NamedTuple):
    """Average returns of a uniform-random policy and of the deep reference agents."""

    random: float
    deep_td3: float
    deep_sac: float


#: The paper's reference scores; Deep-TD3 / Deep-SAC measured at 1M environment steps.
REFERENCE_SCORES: dict[str, ReferenceScores] = {
    "Ant-v5": ReferenceScores(random=-0.6, deep_td3=3908.0, deep_sac=5979.0),
    "HalfCheetah-v5": ReferenceScores(random=-265.0, deep_td3=13528.0, deep_sac=14824.0),
    "Hopper-v5": ReferenceScores(random=25.1, deep_td3=3009.0, deep_sac=2926.0),
    "Humanoid-v5": ReferenceScores(random=92.2, deep_td3=2897.0, deep_sac=4958.0),
    "Walker2d-v5": ReferenceScores(random=5.1, deep_td3=4831.0, deep_sac=3640.0),
}

REFERENCES: tuple[str, ...] = ("deep_td3", "deep_sac")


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
