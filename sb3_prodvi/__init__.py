"""sb3-prodvi: Programmatic Dynamics Priors for Value Network Initialization on Stable-Baselines3.

Public names are imported lazily, so that ``sb3_prodvi.prior`` (describing, generating and
checking a prior) works without importing torch or the RL stack.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

from sb3_prodvi.registry import ALGORITHMS, AlgorithmSpec  # stdlib + hyperparams only: cheap


def _algorithm_module(spec: AlgorithmSpec) -> str:
    """Where an algorithm's class lives: the backbone by family, the Deep reference agents together."""
    return f"sb3_prodvi.{spec.family}" if spec.is_prodvi else "sb3_prodvi.deep"


# The one map from a public name to its module (the package's face); its algorithm names come
# from the registry.
_PUBLIC = {
    **{spec.public_name: _algorithm_module(spec) for spec in ALGORITHMS},
    "make_env": "sb3_prodvi.envs",
    "NormMethodVecEnv": "sb3_prodvi.common.normalize",
    "LAPReplayBuffer": "sb3_prodvi.common.buffers",
    "load_prior": "sb3_prodvi.prior.store",
    "pretrain_from_prior": "sb3_prodvi.distill",
    "distil_prior": "sb3_prodvi.distill",
    "DistillConfig": "sb3_prodvi.distill",
    "normalized_score": "sb3_prodvi.scores",
    "MissingExtraError": "sb3_prodvi._extras",  # raised when an optional dependency (an extra) is missing
}

__all__ = [*_PUBLIC, "__version__"]


def __getattr__(name: str):
    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'sb3_prodvi' has no attribute {name!r}")
